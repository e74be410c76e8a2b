/* uhpc report runs: many fatigue runs -> S-N points and mean curve against an experimental band
 * (paper Fig. 10b) and a lifetime table like Table 5 (mean and sd per material and delta). */
#include "html.h"
#include "plot.h"
#include "uhpc/core.h"
#include "uhpc/h5util.h"
#include "uhpc/report.h"

#include <ftw.h>
#include <sys/stat.h>
#include <gsl/gsl_statistics_double.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

typedef struct {
    char file[1024];
    char material[64];
    double delta, s_upper, s_lower;
    long cycles_to_failure, failed, max_cycles, last_cycle;
    double N; /* failure cycle, or cycles reached for a runout */
} runrec;

typedef struct {
    char material[64];
    double delta;
    size_t n, nfail, nrun;
    double mean, sd, nmin, nmax, runout_at;
    char display[64];
    int have_ref;
    double ref_mean, ref_sd, ref_lower;
    char ref_display[64];
} tgroup;

typedef struct {
    int have, points;
    size_t n;
    double *s, *N;          /* points mode */
    size_t nl;              /* levels */
    double *ls, *llo, *lhi; /* band per S level */
    char path[1024];
} band;

/* ---- directory scan (no manifest) ---- */
static char **scan_list;
static size_t scan_n, scan_cap;

static int scan_cb(const char *p, const struct stat *sb, int flag, struct FTW *ftw)
{
    (void)sb;
    (void)ftw;
    size_t L = strlen(p);
    if (flag != FTW_F || L < 3 || strcmp(p + L - 3, ".h5"))
        return 0;
    if (scan_n == scan_cap) {
        size_t nc = scan_cap ? 2 * scan_cap : 64;
        char **nl = realloc(scan_list, nc * sizeof *nl);
        if (!nl)
            return 1;
        scan_list = nl;
        scan_cap = nc;
    }
    scan_list[scan_n] = strdup(p);
    if (!scan_list[scan_n])
        return 1;
    scan_n++;
    return 0;
}

static int cmp_str(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

/* 1 when the file carries format = "uhpc-results" (no error set otherwise) */
static int is_results_file(const char *p)
{
    uhpc_h5_quiet();
    hid_t f = H5Fopen(p, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0)
        return 0;
    char fmt[64] = "";
    int ok = H5Aexists(f, "format") > 0 &&
             uhpc_h5_get_attr_string(f, "format", fmt, sizeof fmt, p) == 0 &&
             strcmp(fmt, "uhpc-results") == 0;
    uhpc_error_clear();
    H5Fclose(f);
    return ok;
}

static int load_run(const char *file, const char *mat, double delta, runrec *rr, json_t *warn,
                    int *skip)
{
    uhpc_results r;
    *skip = 0;
    if (uhpc_results_read(file, &r))
        return -1;
    if (strcmp(r.protocol, "fatigue")) {
        char m[1200];
        snprintf(m, sizeof m, "%s: static run, not part of the S-N data", file);
        json_array_append_new(warn, json_string(m));
        uhpc_results_free(&r);
        *skip = 1;
        return 0;
    }
    memset(rr, 0, sizeof *rr);
    snprintf(rr->file, sizeof rr->file, "%s", file);
    if (mat) {
        snprintf(rr->material, sizeof rr->material, "%s", mat);
        rr->delta = delta;
    } else {
        if (!r.material[0] || !isfinite(r.delta)) {
            uhpc_error_set(UHPC_EFORMAT,
                           "%s: no runs.csv manifest and the file lacks root attribute %s "
                           "(give the runs a runs.csv with columns results, material, delta)",
                           file, !r.material[0] ? "material" : "delta");
            uhpc_results_free(&r);
            return -1;
        }
        snprintf(rr->material, sizeof rr->material, "%s", r.material);
        rr->delta = r.delta;
    }
    rr->s_upper = r.s_upper;
    rr->s_lower = r.s_lower;
    rr->cycles_to_failure = r.cycles_to_failure;
    rr->failed = r.failed && r.cycles_to_failure > 0;
    rr->max_cycles = r.max_cycles;
    rr->last_cycle = r.C ? r.cycle[r.C - 1] : 0;
    rr->N = rr->failed ? (double)r.cycles_to_failure
                       : (double)(r.max_cycles > 0 ? r.max_cycles : rr->last_cycle);
    uhpc_results_free(&r);
    return 0;
}

static int read_band(const char *p, band *b)
{
    uhpc_csv t;
    memset(b, 0, sizeof *b);
    if (uhpc_csv_read(p, &t))
        return -1;
    snprintf(b->path, sizeof b->path, "%s", p);
    int cs = uhpc_csv_col(&t, "Smax", 1);
    int cn = uhpc_csv_col(&t, "cycles_to_failure", 0);
    int cl = uhpc_csv_col(&t, "N_low", 0), ch = uhpc_csv_col(&t, "N_high", 0);
    int rc = -1;
    if (cs < 0)
        goto done;
    if (cn < 0 && (cl < 0 || ch < 0)) {
        uhpc_error_set(UHPC_EKEY,
                       "%s: an S-N band needs column cycles_to_failure (points) or columns "
                       "N_low and N_high (a band), next to Smax",
                       p);
        goto done;
    }
    if (t.nrows == 0) {
        uhpc_error_set(UHPC_EFORMAT, "%s: no rows below the header", p);
        goto done;
    }
    b->points = cn >= 0;
    b->n = t.nrows;
    b->s = calloc(t.nrows, sizeof *b->s);
    b->N = calloc(t.nrows, sizeof *b->N);
    b->ls = calloc(t.nrows, sizeof *b->ls);
    b->llo = calloc(t.nrows, sizeof *b->llo);
    b->lhi = calloc(t.nrows, sizeof *b->lhi);
    if (!b->s || !b->N || !b->ls || !b->llo || !b->lhi) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory");
        goto done;
    }
    for (size_t i = 0; i < t.nrows; i++) {
        double s, lo, hi;
        if (uhpc_csv_double(&t, i, cs, &s))
            goto done;
        if (!(s > 0 && s <= 1.5)) {
            uhpc_error_set(UHPC_ERANGE, "%s: line %ld, column Smax: %g, expected (0, 1.5]", p,
                           t.line[i], s);
            goto done;
        }
        if (b->points) {
            if (uhpc_csv_double(&t, i, cn, &lo))
                goto done;
            hi = lo;
        } else if (uhpc_csv_double(&t, i, cl, &lo) || uhpc_csv_double(&t, i, ch, &hi)) {
            goto done;
        }
        if (!(lo >= 1) || !(hi >= lo)) {
            uhpc_error_set(UHPC_ERANGE, "%s: line %ld: cycles %g..%g, expected 1 <= low <= high", p,
                           t.line[i], lo, hi);
            goto done;
        }
        b->s[i] = s;
        b->N[i] = lo;
        /* band per S level: the range of the data at that level */
        size_t k;
        for (k = 0; k < b->nl; k++)
            if (fabs(b->ls[k] - s) < 1e-9)
                break;
        if (k == b->nl) {
            b->ls[k] = s;
            b->llo[k] = lo;
            b->lhi[k] = hi;
            b->nl++;
        } else {
            b->llo[k] = fmin(b->llo[k], lo);
            b->lhi[k] = fmax(b->lhi[k], hi);
        }
    }
    /* sort levels by S (insertion sort: a handful of levels) */
    for (size_t i = 1; i < b->nl; i++)
        for (size_t j = i; j > 0 && b->ls[j - 1] > b->ls[j]; j--) {
            double *v[3] = {b->ls, b->llo, b->lhi};
            for (int q = 0; q < 3; q++) {
                double x = v[q][j];
                v[q][j] = v[q][j - 1];
                v[q][j - 1] = x;
            }
        }
    b->have = 1;
    rc = 0;
done:
    uhpc_csv_free(&t);
    return rc;
}

static void band_free(band *b)
{
    free(b->s);
    free(b->N);
    free(b->ls);
    free(b->llo);
    free(b->lhi);
}

typedef struct {
    runrec *runs;
    size_t nr;
    tgroup *g;
    size_t ng;
    band *b;
} sn_fig;

static int group_of(const sn_fig *F, const runrec *r)
{
    for (size_t k = 0; k < F->ng; k++)
        if (!strcmp(F->g[k].material, r->material) && F->g[k].delta == r->delta)
            return (int)k;
    return 0;
}

static void draw_sn(cairo_t *cr, double w, double h, void *ctx)
{
    sn_fig *F = ctx;
    plot_background(cr, w, h);
    double fs = plot_font(w, h);
    pax a;
    pax_init(&a, cr, 6.2 * fs, 2.6 * fs, w - 1.5 * fs, h - 3.6 * fs, fs);
    prange rx, ry;
    prange_init(&rx, 1);
    prange_init(&ry, 0);
    for (size_t i = 0; i < F->nr; i++) {
        prange_add1(&rx, F->runs[i].N);
        prange_add1(&ry, F->runs[i].s_upper);
    }
    if (F->b && F->b->have) {
        prange_add(&rx, F->b->llo, F->b->nl);
        prange_add(&rx, F->b->lhi, F->b->nl);
        prange_add(&ry, F->b->ls, F->b->nl);
    }
    double x0, x1, y0, y1;
    prange_final(&rx, 0.05, &x0, &x1);
    prange_final(&ry, 0.1, &y0, &y1);
    pax_set(&a, x0, x1, 1, y0, y1, 0);
    plegend e[24];
    char labs[24][128];
    size_t ne = 0;
    if (F->b && F->b->have) {
        band *b = F->b;
        pax_clip(&a);
        cairo_set_source_rgba(cr, 0.55, 0.55, 0.55, 0.28);
        double hh = 0.35 * fs; /* a single level is drawn as a bar of this half height */
        if (b->nl == 1) {
            double px0 = pax_px(&a, b->llo[0]), px1 = pax_px(&a, b->lhi[0]);
            cairo_rectangle(cr, px0 - 2, pax_py(&a, b->ls[0]) - hh, px1 - px0 + 4, 2 * hh);
        } else {
            for (size_t k = 0; k < b->nl; k++) {
                double px = pax_px(&a, b->llo[k]), py = pax_py(&a, b->ls[k]);
                if (k == 0)
                    cairo_move_to(cr, px, py);
                else
                    cairo_line_to(cr, px, py);
            }
            for (size_t k = b->nl; k-- > 0;)
                cairo_line_to(cr, pax_px(&a, b->lhi[k]), pax_py(&a, b->ls[k]));
            cairo_close_path(cr);
        }
        cairo_fill(cr);
        pax_unclip(&a);
        if (b->points)
            pax_markers(&a, b->N, b->s, b->n, PM_CROSS, 0.55 * fs, PLOT_GREY, 0);
        e[ne++] = (plegend){"experimental range", PL_BAND, {0.55, 0.55, 0.55, 0.35}, 0};
        if (b->points)
            e[ne++] = (plegend){"experiments", PL_MARKER, PLOT_GREY, PM_CROSS};
    }
    for (size_t k = 0; k < F->ng && ne < 20; k++) {
        prgb c = plot_color((int)k);
        /* mean curve: mean log10 N of the failures per S level (geometric mean) */
        double ms[16], mN[16];
        size_t nm = 0;
        for (size_t i = 0; i < F->nr; i++) {
            const runrec *r = &F->runs[i];
            if (group_of(F, r) != (int)k || !r->failed)
                continue;
            size_t q;
            for (q = 0; q < nm; q++)
                if (fabs(ms[q] - r->s_upper) < 1e-9)
                    break;
            if (q == nm && nm < 16) {
                ms[nm] = r->s_upper;
                mN[nm] = 0;
                nm++;
            }
        }
        for (size_t q = 0; q < nm; q++) {
            double sum = 0;
            int cnt = 0;
            for (size_t i = 0; i < F->nr; i++) {
                const runrec *r = &F->runs[i];
                if (group_of(F, r) == (int)k && r->failed && fabs(r->s_upper - ms[q]) < 1e-9) {
                    sum += log10(r->N);
                    cnt++;
                }
            }
            mN[q] = pow(10, sum / cnt);
        }
        for (size_t i = 1; i < nm; i++)
            for (size_t j = i; j > 0 && ms[j - 1] > ms[j]; j--) {
                double t = ms[j];
                ms[j] = ms[j - 1];
                ms[j - 1] = t;
                t = mN[j];
                mN[j] = mN[j - 1];
                mN[j - 1] = t;
            }
        if (nm > 1)
            pax_line(&a, mN, ms, nm, c, 2.2, 0);
        pax_markers(&a, mN, ms, nm, PM_DIAMOND, 1.3 * fs, c, 1);
        for (size_t i = 0; i < F->nr; i++) {
            const runrec *r = &F->runs[i];
            if (group_of(F, r) != (int)k)
                continue;
            pax_markers(&a, &r->N, &r->s_upper, 1, r->failed ? PM_CIRCLE : PM_TRIANGLE, 0.75 * fs,
                        c, r->failed);
        }
        snprintf(labs[ne], sizeof labs[ne], "%s, delta = %g (mean: diamond)", F->g[k].material,
                 F->g[k].delta);
        e[ne] = (plegend){labs[ne], PL_MARKER | (nm > 1 ? PL_LINE : 0), c, PM_CIRCLE};
        ne++;
    }
    int any_run = 0;
    for (size_t i = 0; i < F->nr; i++)
        any_run |= !F->runs[i].failed;
    if (any_run)
        e[ne++] = (plegend){"runout (no failure)", PL_MARKER | PL_HOLLOW, PLOT_GREY, PM_TRIANGLE};
    pax_axes(&a, "cycles to failure N", "upper stress level S_max = sigma_max / f_c [-]");
    plot_title(cr, w, 0.6 * fs,
               "S-N data of the simulations against experiments (cf. paper "
               "Fig. 10b)",
               1.05 * fs);
    /* legend where it hides the fewest points (runs, experiments, band corners) */
    size_t np = F->nr + (F->b && F->b->have ? F->b->n + 2 * F->b->nl : 0), q = 0;
    double *px = malloc((np + 1) * sizeof *px), *py = malloc((np + 1) * sizeof *py);
    int corner = 3;
    if (px && py) {
        for (size_t i = 0; i < F->nr; i++, q++) {
            px[q] = F->runs[i].N;
            py[q] = F->runs[i].s_upper;
        }
        if (F->b && F->b->have) {
            for (size_t i = 0; i < F->b->n; i++, q++) {
                px[q] = F->b->N[i];
                py[q] = F->b->s[i];
            }
            for (size_t i = 0; i < F->b->nl; i++) {
                px[q] = F->b->llo[i];
                py[q++] = F->b->ls[i];
                px[q] = F->b->lhi[i];
                py[q++] = F->b->ls[i];
            }
        }
        corner = pax_legend_corner(&a, e, ne, px, py, q);
    }
    free(px);
    free(py);
    pax_legend(&a, e, ne, corner);
}

static int read_reference(const char *p, tgroup *g, size_t ng)
{
    uhpc_csv t;
    if (uhpc_csv_read(p, &t))
        return -1;
    int cm = uhpc_csv_col(&t, "material", 1), cd = uhpc_csv_col(&t, "delta", 1);
    int cmean = uhpc_csv_col(&t, "mean_cycles", 1), csd = uhpc_csv_col(&t, "sd_cycles", 1);
    int clb = uhpc_csv_col(&t, "lower_bound_cycles", 1);
    int rc = -1;
    if (cm < 0 || cd < 0 || cmean < 0 || csd < 0 || clb < 0)
        goto done;
    for (size_t i = 0; i < t.nrows; i++) {
        double d, mean = NAN, sd = NAN, lb = NAN;
        if (uhpc_csv_double(&t, i, cd, &d))
            goto done;
        if (*uhpc_csv_cell(&t, i, cmean) && uhpc_csv_double(&t, i, cmean, &mean))
            goto done;
        if (*uhpc_csv_cell(&t, i, csd) && uhpc_csv_double(&t, i, csd, &sd))
            goto done;
        if (*uhpc_csv_cell(&t, i, clb) && uhpc_csv_double(&t, i, clb, &lb))
            goto done;
        for (size_t k = 0; k < ng; k++) {
            if (strcasecmp(g[k].material, uhpc_csv_cell(&t, i, cm)) || g[k].delta != d)
                continue;
            g[k].have_ref = 1;
            g[k].ref_mean = mean;
            g[k].ref_sd = sd;
            g[k].ref_lower = lb;
            if (isfinite(mean))
                snprintf(g[k].ref_display, sizeof g[k].ref_display, "%.0f ± %.0f", mean, sd);
            else
                snprintf(g[k].ref_display, sizeof g[k].ref_display, ">%.0f", lb);
        }
    }
    rc = 0;
done:
    uhpc_csv_free(&t);
    return rc;
}

int uhpc_report_runs(const char *runs_dir, const char *out_dir, const char *band_csv,
                     const char *reference_csv, const uhpc_report_opts *o)
{
    runrec *runs = NULL;
    size_t nr = 0;
    tgroup *g = NULL;
    size_t ng = 0;
    band b = {0};
    json_t *root = NULL, *warn = json_array();
    sbuf html = {0}, csv = {0};
    unsigned char *png = NULL;
    size_t png_n = 0;
    int rc = -1;
    char path[4096], manifest[4096];
    uhpc_csv man = {0};
    int have_man = 0;
    scan_list = NULL;
    scan_n = scan_cap = 0;

    snprintf(manifest, sizeof manifest, "%s/runs.csv", runs_dir);
    if (!uhpc_file_exists(runs_dir)) {
        uhpc_error_set(UHPC_ENOTFOUND, "%s: no such directory", runs_dir);
        goto fail;
    }
    /* a table given directly (e.g. from uhpc campaign collect): results relative to its folder */
    struct stat rst;
    char base_dir[4096];
    snprintf(base_dir, sizeof base_dir, "%s", runs_dir);
    if (stat(runs_dir, &rst) == 0 && S_ISREG(rst.st_mode)) {
        snprintf(manifest, sizeof manifest, "%s", runs_dir);
        char *sl = strrchr(base_dir, '/');
        if (sl)
            *sl = 0;
        else
            snprintf(base_dir, sizeof base_dir, ".");
        if (!base_dir[0])
            snprintf(base_dir, sizeof base_dir, "/");
    }
    if (uhpc_file_exists(manifest)) {
        have_man = 1;
        if (uhpc_csv_read(manifest, &man))
            goto fail;
        int cr = uhpc_csv_col(&man, "results", 1), cm = uhpc_csv_col(&man, "material", 1);
        int cd = uhpc_csv_col(&man, "delta", 1);
        if (cr < 0 || cm < 0 || cd < 0)
            goto fail;
        runs = calloc(man.nrows + 1, sizeof *runs);
        if (!runs) {
            uhpc_error_set(UHPC_ENOMEM, "out of memory");
            goto fail;
        }
        for (size_t i = 0; i < man.nrows; i++) {
            double d;
            const char *f = uhpc_csv_cell(&man, i, cr), *m = uhpc_csv_cell(&man, i, cm);
            int cst = uhpc_csv_col(&man, "state", 0);
            if (!*f && cst >= 0 && strcmp(uhpc_csv_cell(&man, i, cst), "done")) {
                /* a campaign table's unfinished task */
                char w[256];
                snprintf(w, sizeof w, "%s: line %ld: task not done (state %s), skipped", manifest,
                         man.line[i], uhpc_csv_cell(&man, i, cst));
                json_array_append_new(warn, json_string(w));
                continue;
            }
            if (!*f || !*m) {
                uhpc_error_set(UHPC_EFORMAT, "%s: line %ld: empty %s", manifest, man.line[i],
                               !*f ? "results" : "material");
                goto fail;
            }
            if (uhpc_csv_double(&man, i, cd, &d))
                goto fail;
            if (f[0] == '/')
                snprintf(path, sizeof path, "%s", f);
            else
                snprintf(path, sizeof path, "%s/%s", base_dir, f);
            int skip;
            if (load_run(path, m, d, &runs[nr], warn, &skip))
                goto fail;
            nr += !skip;
        }
    } else {
        if (nftw(runs_dir, scan_cb, 16, FTW_PHYS) != 0) {
            uhpc_error_set(UHPC_EIO, "%s: cannot scan the directory", runs_dir);
            goto fail;
        }
        qsort(scan_list, scan_n, sizeof *scan_list, cmp_str);
        runs = calloc(scan_n + 1, sizeof *runs);
        if (!runs) {
            uhpc_error_set(UHPC_ENOMEM, "out of memory");
            goto fail;
        }
        for (size_t i = 0; i < scan_n; i++) {
            if (!is_results_file(scan_list[i]))
                continue;
            int skip;
            if (load_run(scan_list[i], NULL, 0, &runs[nr], warn, &skip))
                goto fail;
            nr += !skip;
        }
    }
    if (nr == 0) {
        uhpc_error_set(UHPC_ENOTFOUND, "%s: no fatigue results files found (%s)", runs_dir,
                       have_man ? "runs.csv lists none" : "searched *.h5 below it");
        goto fail;
    }
    if (band_csv && read_band(band_csv, &b))
        goto fail;

    /* Table 5: groups by material (first appearance), then delta ascending */
    g = calloc(nr, sizeof *g);
    if (!g) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory");
        goto fail;
    }
    for (size_t i = 0; i < nr; i++) {
        size_t k;
        for (k = 0; k < ng; k++)
            if (!strcmp(g[k].material, runs[i].material) && g[k].delta == runs[i].delta)
                break;
        if (k == ng) {
            /* insert after the last group of the same material with a smaller delta */
            size_t pos = ng;
            int seen = 0;
            for (size_t q = 0; q < ng; q++)
                if (!strcmp(g[q].material, runs[i].material)) {
                    seen = 1;
                    pos = q + 1;
                    if (g[q].delta > runs[i].delta) {
                        pos = q;
                        break;
                    }
                }
            if (!seen)
                pos = ng;
            memmove(&g[pos + 1], &g[pos], (ng - pos) * sizeof *g);
            memset(&g[pos], 0, sizeof *g);
            snprintf(g[pos].material, sizeof g[pos].material, "%s", runs[i].material);
            g[pos].delta = runs[i].delta;
            ng++;
        }
    }
    for (size_t k = 0; k < ng; k++) {
        tgroup *G = &g[k];
        double v[4096];
        size_t nv = 0;
        G->nmin = INFINITY;
        G->nmax = -INFINITY;
        G->runout_at = NAN;
        for (size_t i = 0; i < nr; i++) {
            if (strcmp(runs[i].material, G->material) || runs[i].delta != G->delta)
                continue;
            G->n++;
            if (runs[i].failed) {
                G->nfail++;
                if (nv < 4096)
                    v[nv++] = runs[i].N;
                G->nmin = fmin(G->nmin, runs[i].N);
                G->nmax = fmax(G->nmax, runs[i].N);
            } else {
                G->nrun++;
                G->runout_at = isfinite(G->runout_at) ? fmin(G->runout_at, runs[i].N) : runs[i].N;
            }
        }
        G->mean = nv ? gsl_stats_mean(v, 1, nv) : NAN;
        G->sd = nv > 1 ? gsl_stats_sd(v, 1, nv) : NAN;
        if (!nv) {
            G->nmin = G->nmax = NAN;
            snprintf(G->display, sizeof G->display, ">%.0f", G->runout_at);
        } else if (G->nrun) {
            snprintf(G->display, sizeof G->display, "%.0f ± %.0f of %zu failed (%zu >%.0f)",
                     G->mean, isfinite(G->sd) ? G->sd : 0, G->nfail, G->nrun, G->runout_at);
        } else if (nv > 1) {
            snprintf(G->display, sizeof G->display, "%.0f ± %.0f", G->mean, G->sd);
        } else {
            snprintf(G->display, sizeof G->display, "%.0f (n = 1)", G->mean);
        }
        G->ref_mean = G->ref_sd = G->ref_lower = NAN;
    }
    if (reference_csv && read_reference(reference_csv, g, ng))
        goto fail;

    /* JSON */
    root = json_object();
    json_object_set_new(root, "report", json_string("runs"));
    json_object_set_new(root, "runs_dir", json_string(runs_dir));
    json_object_set_new(
        root, "labels_from",
        json_string(have_man ? "runs.csv manifest" : "root attributes material and delta"));
    json_t *rj = json_array(), *tj = json_array();
    json_object_set_new(root, "runs", rj);
    for (size_t i = 0; i < nr; i++)
        json_array_append_new(
            rj, json_pack("{s:s,s:s,s:o,s:o,s:o,s:I,s:b,s:I,s:I,s:o}", "file", runs[i].file,
                          "material", runs[i].material, "delta", jnum(runs[i].delta), "s_upper",
                          jnum(runs[i].s_upper), "s_lower", jnum(runs[i].s_lower),
                          "cycles_to_failure", (json_int_t)runs[i].cycles_to_failure, "failed",
                          (int)runs[i].failed, "max_cycles", (json_int_t)runs[i].max_cycles,
                          "last_cycle", (json_int_t)runs[i].last_cycle, "N", jnum(runs[i].N)));
    json_object_set_new(root, "lifetime_table", tj);
    for (size_t k = 0; k < ng; k++) {
        tgroup *G = &g[k];
        json_t *x = json_pack("{s:s,s:o,s:I,s:I,s:I,s:o,s:o,s:o,s:o,s:o,s:s}", "material",
                              G->material, "delta", jnum(G->delta), "n", (json_int_t)G->n,
                              "n_failed", (json_int_t)G->nfail, "n_runout", (json_int_t)G->nrun,
                              "mean_cycles", jnum(G->mean), "sd_cycles", jnum(G->sd), "min_cycles",
                              jnum(G->nmin), "max_cycles", jnum(G->nmax), "runout_at_cycles",
                              jnum(G->runout_at), "display", G->display);
        if (G->have_ref)
            json_object_set_new(x, "reference",
                                json_pack("{s:o,s:o,s:o,s:s}", "mean_cycles", jnum(G->ref_mean),
                                          "sd_cycles", jnum(G->ref_sd), "lower_bound_cycles",
                                          jnum(G->ref_lower), "display", G->ref_display));
        else
            json_object_set_new(x, "reference", json_null());
        json_array_append_new(tj, x);
        if (G->nfail < 3) {
            char m[256];
            snprintf(m, sizeof m, "%s, delta = %g: %zu failed run(s); a mean and sd need more",
                     G->material, G->delta, G->nfail);
            json_array_append_new(warn, json_string(m));
        }
    }
    if (b.have)
        json_object_set_new(root, "band",
                            json_pack("{s:s,s:s,s:I,s:I}", "file", b.path, "mode",
                                      b.points ? "points" : "band", "n_rows", (json_int_t)b.n,
                                      "n_levels", (json_int_t)b.nl));
    else
        json_object_set_new(root, "band", json_null());
    json_object_set_new(root, "reference",
                        reference_csv ? json_string(reference_csv) : json_null());
    json_object_set_new(root, "warnings", warn);
    warn = NULL;

    if (uhpc_mkdir_p(out_dir))
        goto fail;
    sn_fig F = {runs, nr, g, ng, &b};
    if (plot_write(out_dir, "sn", o->width, o->height, draw_sn, &F, &png, &png_n))
        goto fail;
    json_object_set_new(root, "figures", json_pack("[s,s]", "sn.png", "sn.svg"));

    sb_puts(&csv, "material,delta,n,n_failed,n_runout,mean_cycles,sd_cycles,min_cycles,"
                  "max_cycles,runout_at_cycles,display,reference_mean_cycles,reference_sd_cycles,"
                  "reference_lower_bound_cycles\n");
    for (size_t k = 0; k < ng; k++) {
        tgroup *G = &g[k];
        sb_csv(&csv, G->material);
        sb_csvf(&csv, ",%.17g,%zu,%zu,%zu,%.17g,%.17g,%.17g,%.17g,%.17g,", G->delta, G->n, G->nfail,
                G->nrun, G->mean, G->sd, G->nmin, G->nmax, G->runout_at);
        sb_csv(&csv, G->display);
        sb_csvf(&csv, ",%.17g,%.17g,%.17g\n", G->have_ref ? G->ref_mean : NAN,
                G->have_ref ? G->ref_sd : NAN, G->have_ref ? G->ref_lower : NAN);
    }
    snprintf(path, sizeof path, "%s/lifetime_table.csv", out_dir);
    if (sb_write(&csv, path))
        goto fail;
    sb_free(&csv);
    sb_puts(&csv, "file,material,delta,s_upper,s_lower,cycles_to_failure,failed,max_cycles,N\n");
    for (size_t i = 0; i < nr; i++) {
        sb_csv(&csv, runs[i].file);
        sb_puts(&csv, ",");
        sb_csv(&csv, runs[i].material);
        sb_csvf(&csv, ",%.17g,%.17g,%.17g,%ld,%ld,%ld,%.17g\n", runs[i].delta, runs[i].s_upper,
                runs[i].s_lower, runs[i].cycles_to_failure, runs[i].failed, runs[i].max_cycles,
                runs[i].N);
    }
    snprintf(path, sizeof path, "%s/run_list.csv", out_dir);
    if (sb_write(&csv, path))
        goto fail;
    snprintf(path, sizeof path, "%s/runs.json", out_dir);
    if (json_write(root, path))
        goto fail;

    html_begin(&html, "uhpc report: fatigue lifetimes of many runs");
    sb_puts(&html, "<p>Runs below <code>");
    sb_esc(&html, runs_dir);
    sb_printf(&html, "</code>; material and delta from the %s.</p>\n",
              have_man ? "runs.csv manifest" : "root attributes material and delta");
    json_t *aw = json_object_get(root, "warnings");
    for (size_t i = 0; i < json_array_size(aw); i++)
        html_warning(&html, json_string_value(json_array_get(aw, i)));
    sb_puts(&html, "<h2>Lifetime (cf. paper Table 5)</h2>\n<p>Mean and sample standard "
                   "deviation of the cycles to failure of the failed runs; &gt;N: no failure "
                   "within N cycles.</p>\n<table>\n<tr><th class=\"l\">material</th>"
                   "<th>&delta;<sub>n</sub> = &delta;<sub>s</sub></th><th>n</th><th>failed</th>"
                   "<th>runouts</th><th>mean N</th><th>sd N</th><th>min</th><th>max</th>"
                   "<th class=\"l\">as in Table 5</th><th>paper mean</th><th>paper sd</th>"
                   "<th>paper &gt;N</th></tr>\n");
    for (size_t k = 0; k < ng; k++) {
        sb_puts(&html, "<tr><td class=\"l\">");
        sb_esc(&html, g[k].material);
        sb_puts(&html, "</td>");
        const char *kk[] = {"delta",       "n",         "n_failed",   "n_runout",
                            "mean_cycles", "sd_cycles", "min_cycles", "max_cycles"};
        for (size_t q = 0; q < sizeof kk / sizeof *kk; q++)
            html_numf(&html, root, "lifetime_table/%zu/%s", k, kk[q]);
        sb_puts(&html, "<td class=\"l\">");
        sb_esc(&html, g[k].display);
        sb_puts(&html, "</td>");
        html_numf(&html, root, "lifetime_table/%zu/reference/mean_cycles", k);
        html_numf(&html, root, "lifetime_table/%zu/reference/sd_cycles", k);
        html_numf(&html, root, "lifetime_table/%zu/reference/lower_bound_cycles", k);
        sb_puts(&html, "</tr>\n");
    }
    sb_puts(&html, "</table>\n");
    html_figure(&html, png, png_n, "sn.svg",
                "S-N points of the runs (filled: failure, hollow triangles: runouts), mean "
                "(geometric) per stress level, and the experimental range");
    sb_puts(&html, "<h2>Runs</h2>\n<table>\n<tr><th class=\"l\">file</th><th class=\"l\">"
                   "material</th><th>delta</th><th>S_u</th><th>S_l</th><th>N</th><th>failed</th>"
                   "</tr>\n");
    for (size_t i = 0; i < nr; i++) {
        sb_puts(&html, "<tr><td class=\"l\">");
        sb_esc(&html, runs[i].file);
        sb_puts(&html, "</td><td class=\"l\">");
        sb_esc(&html, runs[i].material);
        sb_puts(&html, "</td>");
        html_numf(&html, root, "runs/%zu/delta", i);
        html_numf(&html, root, "runs/%zu/s_upper", i);
        html_numf(&html, root, "runs/%zu/s_lower", i);
        html_numf(&html, root, "runs/%zu/N", i);
        sb_printf(&html, "<td>%s</td></tr>\n", runs[i].failed ? "yes" : "runout");
    }
    sb_puts(&html, "</table>\n");
    html_end(&html, root);
    snprintf(path, sizeof path, "%s/runs.html", out_dir);
    if (sb_write(&html, path))
        goto fail;
    rc = 0;
fail:
    for (size_t i = 0; i < scan_n; i++)
        free(scan_list[i]);
    free(scan_list);
    scan_list = NULL;
    scan_n = scan_cap = 0;
    if (have_man)
        uhpc_csv_free(&man);
    free(runs);
    free(g);
    band_free(&b);
    free(png);
    json_decref(root);
    json_decref(warn);
    sb_free(&html);
    sb_free(&csv);
    return rc;
}
