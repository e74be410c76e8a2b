/* uhpc report correlation: specimen lifetime against the relative content of unhydrated clinker
 * (paper Section 3.3, Eq. 1 and Figure 3), per material. */
#include "html.h"
#include "plot.h"
#include "uhpc/core.h"
#include "uhpc/report.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void uhpc_report_opts_default(uhpc_report_opts *o)
{
    o->level = 0.95;
    o->min_n = 10;
    o->width = 800;
    o->height = 560;
    o->quiet = 0;
}

typedef struct {
    char name[128];
    size_t n, nfail, nrun;
    double *x, *y; /* all points: x clinker ratio, y log10 N */
    int *cens;
    double *xf, *yf; /* failures only */
    uhpc_linfit fit;
    uhpc_tobit tob;
    int have_tobit;
} matgroup;

typedef struct {
    matgroup *g;
    size_t ng;
    double level;
    const char *title;
} corr_fig;

static void draw_corr(cairo_t *cr, double w, double h, void *ctx)
{
    corr_fig *F = ctx;
    plot_background(cr, w, h);
    double fs = plot_font(w, h);
    pax a;
    pax_init(&a, cr, 6.2 * fs, 2.6 * fs, w - 1.5 * fs, h - 3.6 * fs, fs);
    prange rx, ry;
    prange_init(&rx, 0);
    prange_init(&ry, 1);
    for (size_t k = 0; k < F->ng; k++)
        for (size_t i = 0; i < F->g[k].n; i++) {
            prange_add1(&rx, F->g[k].x[i]);
            prange_add1(&ry, pow(10, F->g[k].y[i]));
        }
    double x0, x1, y0, y1;
    prange_final(&rx, 0.06, &x0, &x1);
    prange_final(&ry, 0.08, &y0, &y1);
    pax_set(&a, x0, x1, 0, y0, y1, 1);
    /* bands first so that points stay on top */
    for (size_t k = 0; k < F->ng; k++) {
        matgroup *g = &F->g[k];
        if (!g->fit.ok)
            continue;
        double lo = INFINITY, hi = -INFINITY;
        for (size_t i = 0; i < g->nfail; i++) {
            lo = fmin(lo, g->xf[i]);
            hi = fmax(hi, g->xf[i]);
        }
        enum { NB = 61 };
        double bx[NB], byl[NB], byh[NB], bym[NB];
        for (int i = 0; i < NB; i++) {
            double yh, yl, yu;
            bx[i] = lo + (hi - lo) * i / (NB - 1.0);
            uhpc_linfit_band(&g->fit, bx[i], &yh, &yl, &yu);
            bym[i] = pow(10, yh);
            byl[i] = pow(10, yl);
            byh[i] = pow(10, yu);
        }
        prgb c = plot_color((int)k);
        prgb cb = c;
        cb.a = 0.18;
        pax_band(&a, bx, byl, byh, NB, cb);
        pax_line(&a, bx, bym, NB, c, 2.0, 0);
        if (g->have_tobit && g->tob.ok) {
            for (size_t i = 0; i < g->n; i++) {
                lo = fmin(lo, g->x[i]);
                hi = fmax(hi, g->x[i]);
            }
            double tx[2] = {lo, hi},
                   ty[2] = {pow(10, g->tob.a + g->tob.b * lo), pow(10, g->tob.a + g->tob.b * hi)};
            pax_line(&a, tx, ty, 2, c, 1.6, 1);
        }
    }
    for (size_t k = 0; k < F->ng; k++) {
        matgroup *g = &F->g[k];
        prgb c = plot_color((int)k);
        for (size_t i = 0; i < g->n; i++) {
            double N = pow(10, g->y[i]);
            if (g->cens[i]) {
                /* runout: hollow triangle pointing up (the true lifetime is larger) */
                pax_clip(&a);
                pax_marker1(cr, pax_px(&a, g->x[i]), pax_py(&a, N), PM_TRIANGLE, 0.8 * fs, c, 0);
                pax_unclip(&a);
            } else {
                pax_markers(&a, &g->x[i], &N, 1, PM_CIRCLE, 0.75 * fs, c, 1);
            }
        }
    }
    pax_axes(&a, "relative content of unhydrated clinker x = A_clinker / A_binder [-]",
             "cycles to failure N");
    plot_title(cr, w, 0.6 * fs, F->title, 1.05 * fs);
    plegend e[32];
    char labs[32][160];
    size_t ne = 0;
    int any_run = 0, any_tob = 0;
    for (size_t k = 0; k < F->ng && ne < 24; k++) {
        snprintf(labs[ne], sizeof labs[ne], "%s (n = %zu)", F->g[k].name, F->g[k].nfail);
        e[ne] = (plegend){labs[ne], PL_MARKER | (F->g[k].fit.ok ? PL_LINE : 0), plot_color((int)k),
                          PM_CIRCLE};
        ne++;
        any_run |= F->g[k].nrun > 0;
        any_tob |= F->g[k].have_tobit && F->g[k].tob.ok;
    }
    /* one swatch per band, in its material's colour: a grey swatch would label no band drawn */
    for (size_t k = 0; k < F->ng && ne < 28; k++) {
        if (!F->g[k].fit.ok)
            continue;
        prgb cb = plot_color((int)k);
        cb.a = 0.18;
        snprintf(labs[ne], sizeof labs[ne], "%s: %.0f %% confidence band of the mean", F->g[k].name,
                 100 * F->level);
        e[ne] = (plegend){labs[ne], PL_BAND, cb, 0};
        ne++;
    }
    if (any_run)
        e[ne++] = (plegend){"runout (censored)", PL_MARKER | PL_HOLLOW, PLOT_GREY, PM_TRIANGLE};
    if (any_tob)
        e[ne++] = (plegend){"censored ML fit", PL_LINE | PL_DASHED, PLOT_GREY, 0};
    /* place the legend where it hides the fewest specimens */
    size_t np = 0;
    for (size_t k = 0; k < F->ng; k++)
        np += F->g[k].n;
    double *px = malloc((np + 1) * sizeof *px), *py = malloc((np + 1) * sizeof *py);
    int corner = 0;
    if (px && py) {
        size_t q = 0;
        for (size_t k = 0; k < F->ng; k++)
            for (size_t i = 0; i < F->g[k].n; i++, q++) {
                px[q] = F->g[k].x[i];
                py[q] = pow(10, F->g[k].y[i]);
            }
        corner = pax_legend_corner(&a, e, ne, px, py, np);
    }
    free(px);
    free(py);
    pax_legend(&a, e, ne, corner);
}

static matgroup *find_group(matgroup **g, size_t *ng, size_t *cap, const char *name)
{
    for (size_t k = 0; k < *ng; k++)
        if (!strcmp((*g)[k].name, name))
            return &(*g)[k];
    if (*ng == *cap) {
        size_t nc = *cap ? 2 * *cap : 8;
        matgroup *n2 = realloc(*g, nc * sizeof *n2);
        if (!n2)
            return NULL;
        *g = n2;
        *cap = nc;
    }
    matgroup *m = &(*g)[(*ng)++];
    memset(m, 0, sizeof *m);
    snprintf(m->name, sizeof m->name, "%s", name);
    return m;
}

static json_t *fit_json(const matgroup *g, double level)
{
    const uhpc_linfit *f = &g->fit;
    json_t *o = json_object();
    json_object_set_new(o, "n", json_integer((json_int_t)f->n));
    json_object_set_new(o, "ok", json_boolean(f->ok));
    json_object_set_new(o, "intercept", jnum(f->c0));
    json_object_set_new(o, "slope", jnum(f->c1));
    json_object_set_new(o, "slope_se", jnum(f->ok ? sqrt(f->cov11) : NAN));
    json_object_set_new(o, "slope_ci_low", jnum(f->c1_lo));
    json_object_set_new(o, "slope_ci_high", jnum(f->c1_hi));
    json_object_set_new(o, "t_critical", jnum(f->t_crit));
    json_object_set_new(o, "residual_sd", jnum(f->s));
    json_object_set_new(o, "cov00", jnum(f->cov00));
    json_object_set_new(o, "cov01", jnum(f->cov01));
    json_object_set_new(o, "cov11", jnum(f->cov11));
    json_object_set_new(o, "level", json_real(level));
    return o;
}

int uhpc_report_correlation(const char *csv_path, const char *out_dir, const uhpc_report_opts *o)
{
    uhpc_csv t;
    matgroup *g = NULL;
    size_t ng = 0, gcap = 0;
    json_t *root = NULL;
    sbuf html = {0}, csv = {0}, bcsv = {0};
    unsigned char *png = NULL;
    size_t png_n = 0;
    int rc = -1;
    if (uhpc_csv_read(csv_path, &t))
        return -1;
    int c_spec = uhpc_csv_col(&t, "specimen", 1), c_mat = uhpc_csv_col(&t, "material", 1);
    int c_x = uhpc_csv_col(&t, "clinker_ratio", 1), c_n = uhpc_csv_col(&t, "cycles_to_failure", 1);
    int c_run = uhpc_csv_col(&t, "runout", 0);
    if (c_spec < 0 || c_mat < 0 || c_x < 0 || c_n < 0)
        goto fail;
    if (t.nrows == 0) {
        uhpc_error_set(UHPC_EFORMAT, "%s: no specimen rows below the header", csv_path);
        goto fail;
    }
    /* pass 1: validate and count per material */
    for (size_t r = 0; r < t.nrows; r++) {
        double x, N;
        long run = 0;
        if (uhpc_csv_double(&t, r, c_x, &x) || uhpc_csv_double(&t, r, c_n, &N))
            goto fail;
        if (c_run >= 0 && uhpc_csv_long(&t, r, c_run, &run))
            goto fail;
        if (!(x >= 0 && x <= 1)) {
            uhpc_error_set(UHPC_ERANGE, "%s: line %ld, column clinker_ratio: %g is outside [0, 1]",
                           csv_path, t.line[r], x);
            goto fail;
        }
        if (!(N >= 1)) {
            uhpc_error_set(UHPC_ERANGE, "%s: line %ld, column cycles_to_failure: %g, expected >= 1",
                           csv_path, t.line[r], N);
            goto fail;
        }
        if (run != 0 && run != 1) {
            uhpc_error_set(UHPC_ERANGE, "%s: line %ld, column runout: %ld, expected 0 or 1",
                           csv_path, t.line[r], run);
            goto fail;
        }
        const char *mat = uhpc_csv_cell(&t, r, c_mat);
        if (!*mat) {
            uhpc_error_set(UHPC_EFORMAT, "%s: line %ld, column material: empty", csv_path,
                           t.line[r]);
            goto fail;
        }
        matgroup *m = find_group(&g, &ng, &gcap, mat);
        if (!m) {
            uhpc_error_set(UHPC_ENOMEM, "out of memory");
            goto fail;
        }
        m->n++;
    }
    for (size_t k = 0; k < ng; k++) {
        matgroup *m = &g[k];
        m->x = calloc(m->n, sizeof *m->x);
        m->y = calloc(m->n, sizeof *m->y);
        m->cens = calloc(m->n, sizeof *m->cens);
        m->xf = calloc(m->n, sizeof *m->xf);
        m->yf = calloc(m->n, sizeof *m->yf);
        if (!m->x || !m->y || !m->cens || !m->xf || !m->yf) {
            uhpc_error_set(UHPC_ENOMEM, "out of memory");
            goto fail;
        }
        m->n = 0;
    }
    for (size_t r = 0; r < t.nrows; r++) {
        double x, N;
        long run = 0;
        uhpc_csv_double(&t, r, c_x, &x);
        uhpc_csv_double(&t, r, c_n, &N);
        if (c_run >= 0)
            uhpc_csv_long(&t, r, c_run, &run);
        matgroup *m = find_group(&g, &ng, &gcap, uhpc_csv_cell(&t, r, c_mat));
        m->x[m->n] = x;
        m->y[m->n] = log10(N);
        m->cens[m->n] = (int)run;
        m->n++;
        if (run) {
            m->nrun++;
        } else {
            m->xf[m->nfail] = x;
            m->yf[m->nfail] = log10(N);
            m->nfail++;
        }
    }
    /* statistics */
    root = json_object();
    char sha[65] = "";
    uhpc_sha256_file(csv_path, sha);
    json_object_set_new(root, "report", json_string("correlation"));
    json_object_set_new(root, "input", json_string(csv_path));
    json_object_set_new(root, "input_sha256", json_string(sha));
    json_object_set_new(root, "level", json_real(o->level));
    json_object_set_new(root, "min_n", json_integer(o->min_n));
    json_object_set_new(root, "model",
                        json_string("log10(N) = intercept + slope * clinker_ratio; OLS on "
                                    "failures only; censored: right-censored normal ML (Tobit) "
                                    "on failures and runouts"));
    json_t *mats = json_array(), *allw = json_array();
    json_object_set_new(root, "materials", mats);
    json_object_set_new(root, "warnings", allw);
    for (size_t k = 0; k < ng; k++) {
        matgroup *m = &g[k];
        if (uhpc_linfit_compute(m->xf, m->yf, m->nfail, o->level, &m->fit))
            goto fail;
        if (m->nrun > 0) {
            m->have_tobit = 1;
            if (uhpc_tobit_fit(m->x, m->y, m->cens, m->n, o->level, &m->tob))
                goto fail;
        }
        json_t *mj = json_object(), *w = json_array();
        json_array_append_new(mats, mj);
        json_object_set_new(mj, "material", json_string(m->name));
        json_object_set_new(mj, "n_specimens", json_integer((json_int_t)m->n));
        json_object_set_new(mj, "n_failures", json_integer((json_int_t)m->nfail));
        json_object_set_new(mj, "n_runouts", json_integer((json_int_t)m->nrun));
        json_object_set_new(mj, "ols", fit_json(m, o->level));
        const char *pm = m->fit.p_exact ? "exact permutation" : "t-approximation";
        const char *ci_note =
            m->nfail <= 3 ? "omitted: the Fisher-z interval needs n > 3 (its variance is 1/(n-3))"
            : fabs(m->fit.pearson_r) >= 1 ? "degenerate: |r| = 1"
                                          : "Fisher z";
        json_object_set_new(mj, "pearson",
                            json_pack("{s:i,s:o,s:o,s:s,s:o,s:o,s:s}", "n", (int)m->nfail, "r",
                                      jnum(m->fit.pearson_r), "p", jnum(m->fit.pearson_p),
                                      "p_method", m->fit.p_exact ? pm : "t-test", "r_ci_low",
                                      jnum(m->fit.r_lo), "r_ci_high", jnum(m->fit.r_hi),
                                      "r_ci_method", ci_note));
        json_object_set_new(mj, "spearman",
                            json_pack("{s:i,s:o,s:o,s:s}", "n", (int)m->nfail, "rho",
                                      jnum(m->fit.spearman_rho), "p", jnum(m->fit.spearman_p),
                                      "p_method", pm));
        if (m->have_tobit) {
            uhpc_tobit *tb = &m->tob;
            json_object_set_new(mj, "censored",
                                json_pack("{s:b,s:b,s:i,s:i,s:o,s:o,s:o,s:o,s:o,s:o,s:o,s:o,s:i}",
                                          "ok", tb->ok, "converged", tb->converged, "n", (int)tb->n,
                                          "n_censored", (int)tb->n_censored, "intercept",
                                          jnum(tb->a), "slope", jnum(tb->b), "sigma",
                                          jnum(tb->sigma), "intercept_se", jnum(tb->se_a),
                                          "slope_se", jnum(tb->se_b), "slope_ci_low",
                                          jnum(tb->b_lo), "slope_ci_high", jnum(tb->b_hi), "loglik",
                                          jnum(tb->loglik), "iterations", tb->iterations));
        } else {
            json_object_set_new(mj, "censored", json_null());
        }
        char msg[512];
#define WARN(...)                                                                                  \
    do {                                                                                           \
        snprintf(msg, sizeof msg, __VA_ARGS__);                                                    \
        json_array_append_new(w, json_string(msg));                                                \
        json_array_append_new(allw, json_string(msg));                                             \
    } while (0)
        if (!m->fit.ok)
            WARN("%s: %zu failures%s: no line can be fitted (need at least 3 with distinct "
                 "clinker ratios)",
                 m->name, m->nfail, m->nrun ? " (runouts excluded)" : "");
        else if ((long)m->nfail < o->min_n && m->nfail <= 3)
            WARN("%s: n = %zu failures is too small to conclude anything about a correlation "
                 "(fewer than %ld); no interval of r: the Fisher-z interval needs n > 3",
                 m->name, m->nfail, o->min_n);
        else if ((long)m->nfail < o->min_n)
            WARN("%s: n = %zu failures is too small to conclude anything about a correlation "
                 "(fewer than %ld); the %.0f %% interval of r is [%.3g, %.3g]",
                 m->name, m->nfail, o->min_n, 100 * o->level, m->fit.r_lo, m->fit.r_hi);
        if (m->fit.ok && isfinite(m->fit.pearson_p) && m->fit.pearson_p >= 1 - o->level)
            WARN("%s: the Pearson correlation is not significant (n = %zu, %s p = %.3g >= %.3g)",
                 m->name, m->nfail, m->fit.p_exact ? "exact permutation" : "t-test",
                 m->fit.pearson_p, 1 - o->level);
        if (m->nrun)
            WARN("%s: %zu runout(s) are censored: excluded from the least-squares fit and the "
                 "correlation coefficients, included in the censored ML fit",
                 m->name, m->nrun);
        if (m->have_tobit && m->tob.ok && !m->tob.converged)
            WARN("%s: the censored ML fit did not converge within %d iterations", m->name,
                 m->tob.iterations);
        if (m->have_tobit && !m->tob.ok)
            WARN("%s: the censored ML fit needs at least 3 failures", m->name);
#undef WARN
        json_object_set_new(mj, "warnings", w);
    }
    json_t *specs = json_array();
    json_object_set_new(root, "specimens", specs);
    for (size_t r = 0; r < t.nrows; r++) {
        double x, N;
        long run = 0;
        uhpc_csv_double(&t, r, c_x, &x);
        uhpc_csv_double(&t, r, c_n, &N);
        if (c_run >= 0)
            uhpc_csv_long(&t, r, c_run, &run);
        json_array_append_new(specs, json_pack("{s:s,s:s,s:f,s:f,s:b}", "specimen",
                                               uhpc_csv_cell(&t, r, c_spec), "material",
                                               uhpc_csv_cell(&t, r, c_mat), "clinker_ratio", x,
                                               "cycles_to_failure", N, "runout", (int)run));
    }

    /* outputs: only now that the input is known to be good */
    if (uhpc_mkdir_p(out_dir))
        goto fail;
    char path[4096];
    corr_fig F = {g, ng, o->level, "Lifetime vs. unhydrated clinker content (cf. paper Fig. 3)"};
    if (plot_write(out_dir, "correlation", o->width, o->height, draw_corr, &F, &png, &png_n))
        goto fail;
    json_object_set_new(root, "figures", json_pack("[s,s]", "correlation.png", "correlation.svg"));

    sb_puts(&csv, "material,n_specimens,n_failures,n_runouts,intercept,slope,slope_se,"
                  "slope_ci_low,slope_ci_high,pearson_r,pearson_p,spearman_rho,spearman_p,"
                  "censored_intercept,censored_slope,censored_sigma,censored_slope_ci_low,"
                  "censored_slope_ci_high\n");
    sb_puts(&bcsv, "material,clinker_ratio,log10_N_fit,log10_N_low,log10_N_high\n");
    for (size_t k = 0; k < ng; k++) {
        matgroup *m = &g[k];
        sb_csv(&csv, m->name);
        const uhpc_linfit *f = &m->fit;
        const uhpc_tobit *tb = &m->tob;
        int ht = m->have_tobit && tb->ok;
        sb_csvf(&csv, ",%zu,%zu,%zu,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g", m->n,
                m->nfail, m->nrun, f->c0, f->c1, f->ok ? sqrt(f->cov11) : NAN, f->c1_lo, f->c1_hi,
                f->pearson_r, f->pearson_p, f->spearman_rho, f->spearman_p);
        sb_csvf(&csv, ",%.17g,%.17g,%.17g,%.17g,%.17g\n", ht ? tb->a : NAN, ht ? tb->b : NAN,
                ht ? tb->sigma : NAN, ht ? tb->b_lo : NAN, ht ? tb->b_hi : NAN);
        if (f->ok) {
            double lo = INFINITY, hi = -INFINITY;
            for (size_t i = 0; i < m->nfail; i++) {
                lo = fmin(lo, m->xf[i]);
                hi = fmax(hi, m->xf[i]);
            }
            for (int i = 0; i <= 20; i++) {
                double x = lo + (hi - lo) * i / 20.0, yh, yl, yu;
                uhpc_linfit_band(f, x, &yh, &yl, &yu);
                sb_csv(&bcsv, m->name);
                sb_csvf(&bcsv, ",%.17g,%.17g,%.17g,%.17g\n", x, yh, yl, yu);
            }
        }
    }
    snprintf(path, sizeof path, "%s/correlation.csv", out_dir);
    if (sb_write(&csv, path))
        goto fail;
    snprintf(path, sizeof path, "%s/correlation_band.csv", out_dir);
    if (sb_write(&bcsv, path))
        goto fail;
    snprintf(path, sizeof path, "%s/correlation.json", out_dir);
    if (json_write(root, path))
        goto fail;

    html_begin(&html, "uhpc report: lifetime vs. unhydrated clinker content");
    sb_puts(&html, "<p>Input: <code>");
    sb_esc(&html, csv_path);
    sb_printf(&html,
              "</code> (sha256 %s). Model: log<sub>10</sub> N = a + b&middot;x with x the "
              "relative content of unhydrated clinker in the binder (paper Eq. 1), fitted "
              "per material by least squares on the failed specimens; %.0f %% confidence "
              "band of the mean. Runouts are right-censored: shown as hollow triangles, "
              "left out of the least-squares fit and the correlation coefficients, and "
              "used in a censored-normal maximum-likelihood (Tobit) fit.</p>\n",
              sha, 100 * o->level);
    json_t *aw = json_object_get(root, "warnings");
    for (size_t i = 0; i < json_array_size(aw); i++)
        html_warning(&html, json_string_value(json_array_get(aw, i)));
    html_figure(&html, png, png_n, "correlation.svg",
                "Cycles to failure against clinker ratio, per material, with least-squares "
                "line and confidence band");
    sb_puts(&html, "<h2>Least squares on failures</h2>\n<table>\n<tr><th class=\"l\">material"
                   "</th><th>n failed</th><th>n runout</th><th>intercept a</th><th>slope b</th>"
                   "<th>SE(b)</th><th>b CI low</th><th>b CI high</th></tr>\n");
    for (size_t k = 0; k < ng; k++) {
        sb_puts(&html, "<tr><td class=\"l\">");
        sb_esc(&html, g[k].name);
        sb_puts(&html, "</td>");
        const char *keys[] = {"n_failures",   "n_runouts",        "ols/intercept",    "ols/slope",
                              "ols/slope_se", "ols/slope_ci_low", "ols/slope_ci_high"};
        for (size_t q = 0; q < sizeof keys / sizeof *keys; q++)
            html_numf(&html, root, "materials/%zu/%s", k, keys[q]);
        sb_puts(&html, "</tr>\n");
    }
    sb_printf(&html,
              "</table>\n<h2>Correlation on failures</h2>\n<p>Two-sided p-values: exact "
              "permutation p (all n! orderings) for n &le; %d, else the t-test (Pearson) and "
              "the t-approximation (Spearman). The %.0f %% interval of r is Fisher's z, defined "
              "for n &gt; 3.</p>\n<table>\n<tr><th class=\"l\">material</th><th>n</th>"
              "<th>Pearson r</th><th>p</th><th class=\"l\">p method</th><th>r CI low</th>"
              "<th>r CI high</th><th>Spearman &rho;</th><th>p</th></tr>\n",
              UHPC_EXACT_P_MAX_N, 100 * o->level);
    for (size_t k = 0; k < ng; k++) {
        sb_puts(&html, "<tr><td class=\"l\">");
        sb_esc(&html, g[k].name);
        sb_puts(&html, "</td>");
        html_numf(&html, root, "materials/%zu/pearson/n", k);
        html_numf(&html, root, "materials/%zu/pearson/r", k);
        html_numf(&html, root, "materials/%zu/pearson/p", k);
        sb_puts(&html, "<td class=\"l\">");
        sb_esc(&html, json_string_value(json_object_get(
                          json_object_get(json_array_get(mats, k), "pearson"), "p_method")));
        sb_puts(&html, "</td>");
        if (g[k].nfail <= 3) {
            sb_puts(&html, "<td colspan=\"2\" class=\"l\">none: n &le; 3</td>");
        } else {
            html_numf(&html, root, "materials/%zu/pearson/r_ci_low", k);
            html_numf(&html, root, "materials/%zu/pearson/r_ci_high", k);
        }
        html_numf(&html, root, "materials/%zu/spearman/rho", k);
        html_numf(&html, root, "materials/%zu/spearman/p", k);
        sb_puts(&html, "</tr>\n");
    }
    sb_puts(&html, "</table>\n<h2>Censored (Tobit) maximum likelihood</h2>\n");
    int any = 0;
    for (size_t k = 0; k < ng; k++)
        any |= g[k].have_tobit;
    if (!any) {
        sb_puts(&html, "<p>No runouts: the censored fit coincides with least squares.</p>\n");
    } else {
        sb_puts(&html, "<table>\n<tr><th class=\"l\">material</th><th>n</th><th>n censored</th>"
                       "<th>intercept a</th><th>slope b</th><th>SE(b)</th><th>b CI low</th>"
                       "<th>b CI high</th><th>&sigma;</th><th>log L</th></tr>\n");
        for (size_t k = 0; k < ng; k++) {
            if (!g[k].have_tobit)
                continue;
            sb_puts(&html, "<tr><td class=\"l\">");
            sb_esc(&html, g[k].name);
            sb_puts(&html, "</td>");
            const char *keys[] = {"n",        "n_censored",   "intercept",     "slope",
                                  "slope_se", "slope_ci_low", "slope_ci_high", "sigma",
                                  "loglik"};
            for (size_t q = 0; q < sizeof keys / sizeof *keys; q++)
                html_numf(&html, root, "materials/%zu/censored/%s", k, keys[q]);
            sb_puts(&html, "</tr>\n");
        }
        sb_puts(&html, "</table>\n");
    }
    sb_puts(&html, "<h2>Specimens</h2>\n<table>\n<tr><th class=\"l\">specimen</th>"
                   "<th class=\"l\">material</th><th>clinker ratio</th><th>cycles</th>"
                   "<th class=\"l\">status</th></tr>\n");
    for (size_t r = 0; r < json_array_size(specs); r++) {
        json_t *s = json_array_get(specs, r);
        sb_puts(&html, "<tr><td class=\"l\">");
        sb_esc(&html, json_string_value(json_object_get(s, "specimen")));
        sb_puts(&html, "</td><td class=\"l\">");
        sb_esc(&html, json_string_value(json_object_get(s, "material")));
        sb_puts(&html, "</td>");
        html_numf(&html, root, "specimens/%zu/clinker_ratio", r);
        html_numf(&html, root, "specimens/%zu/cycles_to_failure", r);
        sb_printf(&html, "<td class=\"l\">%s</td></tr>\n",
                  json_is_true(json_object_get(s, "runout")) ? "runout" : "failed");
    }
    sb_puts(&html, "</table>\n<p>Files: <code>correlation.json</code>, <code>correlation.csv"
                   "</code>, <code>correlation_band.csv</code>, <code>correlation.png</code>, "
                   "<code>correlation.svg</code>.</p>\n");
    html_end(&html, root);
    snprintf(path, sizeof path, "%s/correlation.html", out_dir);
    if (sb_write(&html, path))
        goto fail;
    if (!o->quiet)
        for (size_t i = 0; i < json_array_size(aw); i++)
            uhpc_note("warning: %s", json_string_value(json_array_get(aw, i)));
    rc = 0;
fail:
    for (size_t k = 0; k < ng; k++) {
        free(g[k].x);
        free(g[k].y);
        free(g[k].cens);
        free(g[k].xf);
        free(g[k].yf);
    }
    free(g);
    free(png);
    json_decref(root);
    sb_free(&html);
    sb_free(&csv);
    sb_free(&bcsv);
    uhpc_csv_free(&t);
    return rc;
}
