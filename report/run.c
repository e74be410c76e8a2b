/* uhpc report run: one results.h5 -> hysteresis loops (paper Figs. 1a, 10a), strain and secant
 * stiffness against N and N/N_f, broken-bond ratio per bond type (Fig. 12b), binder particle
 * stress distributions (Fig. 12a) and cross-section stress maps (Fig. 11) at N = 1 and
 * N/N_f = 0.3, 0.6, 0.9. */
#include "html.h"
#include "plot.h"
#include "uhpc/core.h"
#include "uhpc/report.h"
#include "uhpc/scene.h"
#include "uhpc/solver.h"

#include <gsl/gsl_sort.h>
#include <gsl/gsl_statistics_double.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define MAXSTAGE 4
#define NBINS 40

typedef struct {
    char label[64]; /* "N = 1", "N/N_f = 0.3" */
    double target;  /* target N/N_f (NaN for N = 1) */
    int snap;       /* index into r->snap */
    double nnf;     /* actual N/N_f of the snapshot */
    uhpc_snapshot data;
    double *s; /* binder compressive stress -sigma_zz [MPa] */
    size_t ns;
    double mean, sd, median, p05, p95, smin, smax;
    double hist[NBINS]; /* probability density [1/MPa] */
    size_t n_section;
} stage;

typedef struct {
    stage *st;
    int nst;
    double edges[NBINS + 1];
    double vmin, vmax;    /* colour range of the maps [MPa] */
    double yc, half, rad; /* section plane y = yc, half thickness, drawn radius [m] */
    double xr[2], zr[2];  /* extent of the drawn section [m] */
} stage_fig;

static int cmp_dbl(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void draw_hist(cairo_t *cr, double w, double h, void *ctx)
{
    stage_fig *F = ctx;
    plot_background(cr, w, h);
    double fs = plot_font(w, h);
    pax a;
    pax_init(&a, cr, 6.2 * fs, 2.6 * fs, w - 1.5 * fs, h - 3.6 * fs, fs);
    double hmax = 0;
    for (int k = 0; k < F->nst; k++)
        for (int i = 0; i < NBINS; i++)
            hmax = fmax(hmax, F->st[k].hist[i]);
    pax_set(&a, F->edges[0], F->edges[NBINS], 0, 0, hmax > 0 ? 1.1 * hmax : 1, 0);
    plegend e[MAXSTAGE];
    for (int k = 0; k < F->nst; k++) {
        prgb c = plot_cmap(F->nst > 1 ? (double)k / (F->nst - 1) * 0.85 : 0);
        pax_steps(&a, F->edges, F->st[k].hist, NBINS, c, 2.0);
        e[k] = (plegend){F->st[k].label, PL_LINE, c, 0};
    }
    pax_axes(&a, "compressive particle stress -sigma_zz (loading direction) [MPa]",
             "probability density [1/MPa]");
    plot_title(cr, w, 0.6 * fs, "Binder particle stress distributions (cf. paper Fig. 12a)",
               1.05 * fs);
    pax_legend(&a, e, (size_t)F->nst, 1);
}

static void draw_map(cairo_t *cr, double w, double h, void *ctx)
{
    stage_fig *F = ctx;
    plot_background(cr, w, h);
    double fs = plot_font(w, h) * 0.9;
    int n = F->nst > 0 ? F->nst : 1;
    double cbw = 7.5 * fs, top = 3.0 * fs, bot = 3.4 * fs, left = 4.2 * fs, gap = 1.2 * fs;
    double pw = (w - left - cbw - gap * (n - 1)) / n, ph = h - top - bot;
    /* equal aspect: fit the section's x-z extent into each panel */
    double ex = F->xr[1] - F->xr[0], ez = F->zr[1] - F->zr[0];
    if (!(ex > 0) || !(ez > 0))
        ex = ez = 1;
    double sc = fmin(pw / ex, ph / ez);
    for (int k = 0; k < F->nst; k++) {
        stage *S = &F->st[k];
        double px0 = left + k * (pw + gap), cx = px0 + 0.5 * pw, cy = top + 0.5 * ph;
        pax a;
        pax_init(&a, cr, cx - 0.5 * sc * ex, cy - 0.5 * sc * ez, cx + 0.5 * sc * ex,
                 cy + 0.5 * sc * ez, fs);
        pax_set(&a, F->xr[0] * 1e3, F->xr[1] * 1e3, 0, F->zr[0] * 1e3, F->zr[1] * 1e3, 0);
        pax_clip(&a);
        double rpx = fmax(0.6, F->rad * sc);
        for (size_t i = 0; i < S->data.np; i++) {
            const double *p = &S->data.pos[3 * i];
            if (fabs(p[1] - F->yc) > F->half)
                continue;
            prgb c;
            if (S->data.phase[i] == UHPC_PHASE_BINDER)
                c = plot_cmap((-S->data.szz[i] * 1e-6 - F->vmin) / (F->vmax - F->vmin));
            else
                c = PLOT_LIGHTGREY;
            cairo_set_source_rgb(cr, c.r, c.g, c.b);
            cairo_new_sub_path(cr);
            cairo_arc(cr, pax_px(&a, p[0] * 1e3), pax_py(&a, p[2] * 1e3), rpx, 0, 2 * M_PI);
            cairo_fill(cr);
        }
        pax_unclip(&a);
        pax_axes(&a, k == 0 ? "x [mm]" : NULL, NULL);
        if (k == 0) {
            cairo_set_source_rgb(cr, 0, 0, 0);
            plot_text(cr, a.x0 - 3.0 * fs, 0.5 * (a.y0 + a.y1), "z [mm]", fs, 0.5, 0, -M_PI / 2);
        }
        cairo_set_source_rgb(cr, 0, 0, 0);
        plot_text(cr, 0.5 * (a.x0 + a.x1), a.y0 - 1.6 * fs, S->label, fs, 0.5, 0, 0);
    }
    plot_colorbar(cr, w - cbw + 0.8 * fs, top, w - cbw + 2.0 * fs, top + ph, F->vmin, F->vmax,
                  "-sigma_zz of binder particles [MPa]", fs);
}

/* Percentile of sorted data by linear interpolation (gsl_stats_quantile_from_sorted_data) */
static double pct(const double *s, size_t n, double q)
{
    return n ? gsl_stats_quantile_from_sorted_data(s, 1, n, q) : NAN;
}

/* choose the snapshots closest to N = 1 and to the N/N_f targets; N_f is `nf` */
static int pick_stages(const uhpc_results *r, double nf, stage *st)
{
    int n = 0;
    if (!strcmp(r->protocol, "static")) {
        for (size_t i = 0; i < r->nsnap && n < MAXSTAGE; i++) {
            st[n].snap = (int)i;
            st[n].target = NAN;
            st[n].nnf = NAN;
            snprintf(st[n].label, sizeof st[n].label, "%s", r->snap[i].name);
            n++;
        }
        return n;
    }
    const double targets[MAXSTAGE] = {NAN, 0.3, 0.6, 0.9};
    for (int t = 0; t < MAXSTAGE; t++) {
        int best = -1;
        double bd = INFINITY;
        for (size_t i = 0; i < r->nsnap; i++) {
            const uhpc_snapshot_info *s = &r->snap[i];
            if (s->cycle < 1)
                continue;
            double q = isfinite(s->n_over_nf) ? s->n_over_nf : s->cycle / nf;
            double d = isnan(targets[t]) ? fabs((double)s->cycle - 1.0) : fabs(q - targets[t]);
            if (d < bd) {
                bd = d;
                best = (int)i;
            }
        }
        if (best < 0)
            break;
        int dup = 0;
        for (int k = 0; k < n; k++)
            dup |= st[k].snap == best;
        if (dup)
            continue;
        const uhpc_snapshot_info *s = &r->snap[best];
        st[n].snap = best;
        st[n].target = targets[t];
        st[n].nnf = isfinite(s->n_over_nf) ? s->n_over_nf : s->cycle / nf;
        if (isnan(targets[t]))
            snprintf(st[n].label, sizeof st[n].label, "N = %ld", s->cycle);
        else
            snprintf(st[n].label, sizeof st[n].label, "N/N_f = %.2f (N = %ld)", st[n].nnf,
                     s->cycle);
        n++;
    }
    return n;
}

int uhpc_report_run(const char *path, const char *out_dir, const uhpc_report_opts *o)
{
    uhpc_results r;
    stage st[MAXSTAGE];
    memset(st, 0, sizeof st);
    int nst = 0, rc = -1;
    json_t *root = NULL;
    sbuf html = {0}, csv = {0};
    double *nn = NULL, *emax = NULL, *emin = NULL, *kgpa = NULL, *ratio[3] = {0}, *ncyc = NULL;
    double *pooled = NULL;
    double *hx = NULL, *hy = NULL;
    enum { NFIG = 8 };
    unsigned char *png[NFIG] = {0};
    size_t pngn[NFIG] = {0};
    const char *fname[NFIG] = {0}, *fcap[NFIG] = {0};
    int nfig = 0;
    char buf[4096];

    if (uhpc_results_read(path, &r))
        return -1;
    int fatigue = !strcmp(r.protocol, "fatigue");
    json_t *warn = json_array();
    /* N_f: the failure cycle, or for a runout the last completed cycle (then N/N_f reads as
     * N/N_max and the report says so) */
    double nf = NAN;
    const char *nf_basis = "none";
    if (fatigue) {
        if (r.failed && r.cycles_to_failure > 0) {
            nf = (double)r.cycles_to_failure;
            nf_basis = "cycles_to_failure";
        } else if (r.C > 0) {
            nf = (double)r.cycle[r.C - 1];
            nf_basis = "last completed cycle (runout)";
            json_array_append_new(warn, json_string("runout: no failure within the run; N/N_f "
                                                    "is N divided by the last completed cycle"));
        }
        if (r.C == 0)
            json_array_append_new(warn, json_string("no completed load cycle in /cycles"));
    }

    /* ---- stages: read the snapshots and reduce ---- */
    nst = pick_stages(&r, isfinite(nf) ? nf : 1.0, st);
    if (nst == 0)
        json_array_append_new(warn, json_string("no snapshots: no stress distributions or maps"));
    size_t npool = 0;
    for (int k = 0; k < nst; k++) {
        stage *S = &st[k];
        if (uhpc_snapshot_read(path, r.snap[S->snap].name, &S->data))
            goto fail;
        S->s = malloc((S->data.np + 1) * sizeof *S->s);
        if (!S->s) {
            uhpc_error_set(UHPC_ENOMEM, "out of memory");
            goto fail;
        }
        for (size_t i = 0; i < S->data.np; i++)
            if (S->data.phase[i] == UHPC_PHASE_BINDER && isfinite(S->data.szz[i]))
                S->s[S->ns++] = -S->data.szz[i] * 1e-6; /* compression positive, MPa */
        gsl_sort(S->s, 1, S->ns);
        S->mean = S->ns ? gsl_stats_mean(S->s, 1, S->ns) : NAN;
        S->sd = S->ns > 1 ? gsl_stats_sd(S->s, 1, S->ns) : NAN;
        S->median = pct(S->s, S->ns, 0.5);
        S->p05 = pct(S->s, S->ns, 0.05);
        S->p95 = pct(S->s, S->ns, 0.95);
        S->smin = S->ns ? S->s[0] : NAN;
        S->smax = S->ns ? S->s[S->ns - 1] : NAN;
        npool += S->ns;
    }
    stage_fig SF = {st, nst, {0}, 0, 1, 0, 0, 0, {0, 1}, {0, 1}};
    if (nst > 0) {
        pooled = malloc((npool + 1) * sizeof *pooled);
        if (!pooled) {
            uhpc_error_set(UHPC_ENOMEM, "out of memory");
            goto fail;
        }
        size_t q = 0;
        for (int k = 0; k < nst; k++) {
            memcpy(pooled + q, st[k].s, st[k].ns * sizeof *pooled);
            q += st[k].ns;
        }
        qsort(pooled, q, sizeof *pooled, cmp_dbl);
        /* common bins and colour range from the pooled 0.5-99.5 % range: one outlier
         * particle must not squeeze all distributions into a single bin */
        double lo = pct(pooled, q, 0.005), hi = pct(pooled, q, 0.995);
        if (!(hi > lo)) {
            lo = q ? pooled[0] - 1 : -1;
            hi = q ? pooled[q - 1] + 1 : 1;
        }
        for (int i = 0; i <= NBINS; i++)
            SF.edges[i] = lo + (hi - lo) * i / NBINS;
        SF.vmin = pct(pooled, q, 0.01);
        SF.vmax = pct(pooled, q, 0.99);
        if (!(SF.vmax > SF.vmin)) {
            SF.vmin = lo;
            SF.vmax = hi;
        }
        double bw = (hi - lo) / NBINS;
        for (int k = 0; k < nst; k++) {
            stage *S = &st[k];
            for (size_t i = 0; i < S->ns; i++) {
                int b = (int)floor((S->s[i] - lo) / bw);
                if (b >= 0 && b < NBINS)
                    S->hist[b] += 1.0;
                else if (S->s[i] == hi)
                    S->hist[NBINS - 1] += 1.0;
            }
            for (int b = 0; b < NBINS; b++)
                S->hist[b] = S->ns ? S->hist[b] / (S->ns * bw) : 0;
        }
        /* section: the y mid-plane of the first stage, one particle layer thick */
        uhpc_snapshot *d0 = &st[0].data;
        double ymin = INFINITY, ymax = -INFINITY;
        SF.xr[0] = SF.zr[0] = INFINITY;
        SF.xr[1] = SF.zr[1] = -INFINITY;
        for (size_t i = 0; i < d0->np; i++) {
            ymin = fmin(ymin, d0->pos[3 * i + 1]);
            ymax = fmax(ymax, d0->pos[3 * i + 1]);
            SF.xr[0] = fmin(SF.xr[0], d0->pos[3 * i]);
            SF.xr[1] = fmax(SF.xr[1], d0->pos[3 * i]);
            SF.zr[0] = fmin(SF.zr[0], d0->pos[3 * i + 2]);
            SF.zr[1] = fmax(SF.zr[1], d0->pos[3 * i + 2]);
        }
        double dia = d0->bond_diameter_median;
        if (!(dia > 0) && d0->np > 0)
            dia = (ymax - ymin + 1e-12) / fmax(1.0, cbrt((double)d0->np));
        /* the plane through the particle layer nearest the centre: a slab of one diameter
         * then holds exactly one layer of a regular packing instead of two half layers */
        double ymid = 0.5 * (ymin + ymax), bestd = INFINITY;
        SF.yc = ymid;
        for (size_t i = 0; i < d0->np; i++)
            if (fabs(d0->pos[3 * i + 1] - ymid) < bestd) {
                bestd = fabs(d0->pos[3 * i + 1] - ymid);
                SF.yc = d0->pos[3 * i + 1];
            }
        SF.half = 0.5 * dia;
        SF.rad = 0.5 * dia;
        SF.xr[0] -= SF.rad;
        SF.xr[1] += SF.rad;
        SF.zr[0] -= SF.rad;
        SF.zr[1] += SF.rad;
        for (int k = 0; k < nst; k++)
            for (size_t i = 0; i < st[k].data.np; i++)
                st[k].n_section += fabs(st[k].data.pos[3 * i + 1] - SF.yc) <= SF.half;
    }

    /* ---- per-cycle series ---- */
    size_t C = r.C;
    nn = calloc(C + 1, sizeof *nn);
    ncyc = calloc(C + 1, sizeof *ncyc);
    emax = calloc(C + 1, sizeof *emax);
    emin = calloc(C + 1, sizeof *emin);
    kgpa = calloc(C + 1, sizeof *kgpa);
    for (int t = 0; t < 3; t++)
        ratio[t] = calloc(C + 1, sizeof *ratio[t]);
    if (!nn || !ncyc || !emax || !emin || !kgpa || !ratio[0] || !ratio[1] || !ratio[2]) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory");
        goto fail;
    }
    long long cum[3] = {0, 0, 0};
    for (size_t i = 0; i < C; i++) {
        ncyc[i] = r.cycle[i];
        nn[i] = r.cycle[i] / nf;
        emax[i] = r.strain_max[i] * 1e3;
        emin[i] = r.strain_min[i] * 1e3;
        kgpa[i] = r.secant_pa[i] * 1e-9;
        for (int t = 0; t < 3; t++) {
            cum[t] += r.broken[t][i];
            ratio[t][i] = r.n_bonds[t] > 0 ? 100.0 * (double)cum[t] / (double)r.n_bonds[t] : NAN;
        }
    }

    /* ---- JSON ---- */
    root = json_object();
    char sha[65] = "";
    uhpc_sha256_file(path, sha);
    json_object_set_new(root, "report", json_string("run"));
    json_object_set_new(root, "input", json_string(path));
    json_object_set_new(root, "input_sha256", json_string(sha));
    json_object_set_new(root, "protocol", json_string(r.protocol));
    json_t *sm = json_object();
    json_object_set_new(root, "summary", sm);
    json_object_set_new(sm, "n_particles", json_integer(r.n_particles));
    json_object_set_new(sm, "n_bonds_binder", json_integer(r.n_bonds[0]));
    json_object_set_new(sm, "n_bonds_itz", json_integer(r.n_bonds[1]));
    json_object_set_new(sm, "n_bonds_aggregate", json_integer(r.n_bonds[2]));
    if (fatigue) {
        json_object_set_new(sm, "cycles_to_failure", json_integer(r.cycles_to_failure));
        json_object_set_new(sm, "failed", json_integer(r.failed));
        json_object_set_new(sm, "max_cycles", json_integer(r.max_cycles));
        json_object_set_new(sm, "s_upper", jnum(r.s_upper));
        json_object_set_new(sm, "s_lower", jnum(r.s_lower));
        json_object_set_new(sm, "reference_strength_mpa", jnum(r.reference_strength_pa * 1e-6));
        json_object_set_new(sm, "n_f_used", jnum(nf));
        json_object_set_new(sm, "n_f_basis", json_string(nf_basis));
        json_object_set_new(sm, "cycles_completed", json_integer((json_int_t)C));
        if (C > 0) {
            json_object_set_new(sm, "strain_max_first_permille", jnum(emax[0]));
            json_object_set_new(sm, "strain_max_last_permille", jnum(emax[C - 1]));
            json_object_set_new(sm, "strain_min_first_permille", jnum(emin[0]));
            json_object_set_new(sm, "strain_min_last_permille", jnum(emin[C - 1]));
            json_object_set_new(sm, "secant_stiffness_first_gpa", jnum(kgpa[0]));
            json_object_set_new(sm, "secant_stiffness_last_gpa", jnum(kgpa[C - 1]));
            json_object_set_new(sm, "stiffness_loss_percent",
                                jnum(100.0 * (1.0 - kgpa[C - 1] / kgpa[0])));
            json_object_set_new(sm, "broken_ratio_binder_percent", jnum(ratio[0][C - 1]));
            json_object_set_new(sm, "broken_ratio_itz_percent", jnum(ratio[1][C - 1]));
            json_object_set_new(sm, "broken_ratio_aggregate_percent", jnum(ratio[2][C - 1]));
        }
        /* quasi-static indicators: worst over the cycles before the failure cycle, whose
         * collapse is dynamic by definition (all cycles of a runout or a cycle-1 failure) */
        size_t cq = C;
        if (r.failed && C > 1 && r.cycle[C - 1] == r.cycles_to_failure)
            cq--;
        double wk = NAN, wi = NAN, wkm = NAN, wim = NAN;
        long ck = 0, ci = 0;
        for (size_t i = 0; i < cq; i++) {
            if (isfinite(r.keee_pk[i]) && !(r.keee_pk[i] <= wk))
                wk = r.keee_pk[i], ck = r.cycle[i];
            if (isfinite(r.imb_pk[i]) && !(r.imb_pk[i] <= wi))
                wi = r.imb_pk[i], ci = r.cycle[i];
            if (isfinite(r.keee_max[i]) && !(r.keee_max[i] <= wkm))
                wkm = r.keee_max[i];
            if (isfinite(r.imb_max[i]) && !(r.imb_max[i] <= wim))
                wim = r.imb_max[i];
        }
        json_object_set_new(sm, "cycle_period_s", jnum(r.cycle_period_s));
        json_object_set_new(sm, "cycle_period_wave_transits",
                            jnum(r.cycle_period_s / r.wave_transit_s));
        json_object_set_new(sm, "ke_over_elastic_at_peak_worst", jnum(wk));
        json_object_set_new(sm, "ke_over_elastic_at_peak_worst_cycle", json_integer(ck));
        json_object_set_new(sm, "force_imbalance_at_peak_worst", jnum(wi));
        json_object_set_new(sm, "force_imbalance_at_peak_worst_cycle", json_integer(ci));
        json_object_set_new(sm, "ke_over_elastic_cycle_max_worst", jnum(wkm));
        json_object_set_new(sm, "force_imbalance_cycle_max_worst", jnum(wim));
        json_object_set_new(sm, "quasi_static_limit", jnum(UHPC_QUASI_STATIC_LIMIT));
        if (C > 0 && isnan(wk) && isnan(wi))
            json_array_append_new(warn, json_string("no quasi-static indicators at the upper load "
                                                    "in /cycles (results written before they "
                                                    "were recorded)"));
        if (wk > UHPC_QUASI_STATIC_LIMIT || wi > UHPC_QUASI_STATIC_LIMIT) {
            snprintf(buf, sizeof buf,
                     "not quasi-static: at the upper load the kinetic / elastic energy ratio "
                     "reached %.3g (cycle %ld) and the top / bottom force imbalance %.3g "
                     "(cycle %ld), above the %.0f %% limit; the cycle period is %.1f wave "
                     "transits of the specimen: lengthen fatigue.cycle_period_s",
                     wk, ck, wi, ci, 100 * UHPC_QUASI_STATIC_LIMIT,
                     r.cycle_period_s / r.wave_transit_s);
            json_array_append_new(warn, json_string(buf));
        }
    } else {
        json_object_set_new(sm, "strength_mpa", jnum(r.strength_pa * 1e-6));
        json_object_set_new(sm, "youngs_modulus_gpa", jnum(r.youngs_modulus_pa * 1e-9));
    }
    json_t *sj = json_array();
    json_object_set_new(root, "stages", sj);
    for (int k = 0; k < nst; k++) {
        stage *S = &st[k];
        json_t *x = json_object();
        json_array_append_new(sj, x);
        json_object_set_new(x, "label", json_string(S->label));
        json_object_set_new(x, "target_n_over_nf", jnum(S->target));
        json_object_set_new(x, "snapshot", json_string(r.snap[S->snap].name));
        json_object_set_new(x, "cycle", json_integer(r.snap[S->snap].cycle));
        json_object_set_new(x, "n_over_nf", jnum(S->nnf));
        json_object_set_new(x, "n_binder_particles", json_integer((json_int_t)S->ns));
        json_object_set_new(x, "mean_mpa", jnum(S->mean));
        json_object_set_new(x, "sd_mpa", jnum(S->sd));
        json_object_set_new(x, "median_mpa", jnum(S->median));
        json_object_set_new(x, "p05_mpa", jnum(S->p05));
        json_object_set_new(x, "p95_mpa", jnum(S->p95));
        json_object_set_new(x, "min_mpa", jnum(S->smin));
        json_object_set_new(x, "max_mpa", jnum(S->smax));
        json_object_set_new(x, "n_particles_in_section", json_integer((json_int_t)S->n_section));
    }
    if (nst > 0)
        json_object_set_new(root, "section",
                            json_pack("{s:s,s:o,s:o}", "plane",
                                      "x-z section through the particle layer nearest the y centre",
                                      "y_m", jnum(SF.yc), "half_thickness_m", jnum(SF.half)));
    json_object_set_new(root, "stress_sign",
                        json_string("compression positive: values are -sigma_zz of binder "
                                    "particles (stress_tensor[8]) in MPa"));
    json_object_set_new(root, "warnings", warn);

    /* ---- outputs ---- */
    if (uhpc_mkdir_p(out_dir))
        goto fail;
    /* hysteresis loops / stress-strain curve */
    {
        enum { MAXL = 9 };
        xyser ser[MAXL + 1];
        char lab[MAXL][48];
        size_t ns = 0;
        hx = malloc((r.T + 1) * sizeof *hx);
        hy = malloc((r.T + 1) * sizeof *hy);
        if (!hx || !hy) {
            uhpc_error_set(UHPC_ENOMEM, "out of memory");
            goto fail;
        }
        for (size_t i = 0; i < r.T; i++) {
            hx[i] = r.strain[i] * 1e3;
            hy[i] = r.stress_pa[i] * 1e-6;
        }
        ser[ns++] = (xyser){hx,
                            hy,
                            r.T,
                            fatigue ? PLOT_LIGHTGREY : plot_color(0),
                            fatigue ? "all cycles" : "stress-strain",
                            1,
                            0,
                            0,
                            1.0};
        int lastc = 0;
        for (size_t i = 0; i < r.T; i++)
            lastc = r.ts_cycle[i] > lastc ? r.ts_cycle[i] : lastc;
        if (fatigue && lastc >= 1) {
            /* up to MAXL loops, log-spaced in N from the first to the last recorded cycle */
            int chosen[MAXL], nc = 0;
            for (int q = 0; q < MAXL; q++) {
                int c = (int)lround(pow((double)lastc, q / (MAXL - 1.0)));
                if (nc == 0 || c > chosen[nc - 1])
                    chosen[nc++] = c;
            }
            for (int q = 0; q < nc; q++) {
                size_t i0 = r.T, i1 = 0;
                for (size_t i = 0; i < r.T; i++)
                    if (r.ts_cycle[i] == chosen[q]) {
                        if (i0 == r.T)
                            i0 = i;
                        i1 = i;
                    }
                if (i0 == r.T)
                    continue;
                snprintf(lab[q], sizeof lab[q], "N = %d", chosen[q]);
                ser[ns++] = (xyser){
                    hx + i0, hy + i0, i1 - i0 + 1, plot_cmap(nc > 1 ? 0.9 * q / (nc - 1.0) : 0),
                    lab[q],  1,       0,           0,
                    1.8};
            }
        }
        xyfig F = {fatigue ? "Stress-strain hysteresis loops (cf. paper Figs. 1a, 10a)"
                           : "Stress-strain curve",
                   "strain (compression positive) [per mille]",
                   "stress (compression positive) [MPa]",
                   0,
                   0,
                   ser,
                   ns,
                   -1,
                   NAN,
                   NAN,
                   NAN,
                   NAN};
        fname[nfig] = "hysteresis";
        fcap[nfig] = fatigue ? "Stress-strain hysteresis loops" : "Stress-strain curve";
        if (plot_write(out_dir, fname[nfig], o->width, o->height, plot_xy, &F, &png[nfig],
                       &pngn[nfig]))
            goto fail;
        nfig++;
    }
    if (fatigue && C > 0) {
        const char *nnf_lab = r.failed ? "N / N_f" : "N / N_max (runout)";
        int mk = C <= 60; /* markers only while they stay distinguishable */
        xyser s2[2] = {
            {ncyc, emax, C, plot_color(1), "maximum strain", 1, mk * (1 + PM_CIRCLE), 0, 1.8},
            {ncyc, emin, C, plot_color(0), "minimum strain", 1, mk * (1 + PM_SQUARE), 0, 1.8}};
        xyfig F = {"Maximum and minimum strain per cycle",
                   "load cycle N",
                   "strain [per mille]",
                   0,
                   0,
                   s2,
                   2,
                   -1,
                   NAN,
                   NAN,
                   NAN,
                   NAN};
        fname[nfig] = "strain_n";
        fcap[nfig] = "Maximum and minimum strain against N";
        if (plot_write(out_dir, fname[nfig], o->width, o->height, plot_xy, &F, &png[nfig],
                       &pngn[nfig]))
            goto fail;
        nfig++;
        s2[0].x = s2[1].x = nn;
        F.xlabel = nnf_lab;
        F.title = "Maximum and minimum strain against relative lifetime";
        fname[nfig] = "strain_nnf";
        fcap[nfig] = "Maximum and minimum strain against N/N_f";
        if (plot_write(out_dir, fname[nfig], o->width, o->height, plot_xy, &F, &png[nfig],
                       &pngn[nfig]))
            goto fail;
        nfig++;
        xyser s1[1] = {
            {ncyc, kgpa, C, plot_color(2), "secant stiffness", 1, mk * (1 + PM_CIRCLE), 0, 1.8}};
        xyfig K = {"Secant stiffness per cycle",
                   "load cycle N",
                   "secant stiffness (stress range / strain range) [GPa]",
                   0,
                   0,
                   s1,
                   1,
                   -1,
                   NAN,
                   NAN,
                   NAN,
                   NAN};
        fname[nfig] = "stiffness_n";
        fcap[nfig] = "Secant stiffness against N";
        if (plot_write(out_dir, fname[nfig], o->width, o->height, plot_xy, &K, &png[nfig],
                       &pngn[nfig]))
            goto fail;
        nfig++;
        s1[0].x = nn;
        K.xlabel = nnf_lab;
        K.title = "Secant stiffness against relative lifetime";
        fname[nfig] = "stiffness_nnf";
        fcap[nfig] = "Secant stiffness against N/N_f";
        if (plot_write(out_dir, fname[nfig], o->width, o->height, plot_xy, &K, &png[nfig],
                       &pngn[nfig]))
            goto fail;
        nfig++;
        xyser sb[3];
        size_t nb = 0;
        const int shapes[3] = {PM_CIRCLE, PM_TRIANGLE, PM_SQUARE};
        static const char *const blab[3] = {"binder", "ITZ", "aggregate"};
        for (int t = 0; t < 3; t++)
            if (r.n_bonds[t] > 0)
                sb[nb++] = (xyser){
                    ncyc, ratio[t], C, plot_color(t), blab[t], 1, mk * (1 + shapes[t]), 0, 1.8};
        xyfig B = {"Broken-bond ratio per bond type (cf. paper Fig. 12b)",
                   "load cycle N",
                   "broken bonds / initial bonds of the type [%]",
                   0,
                   0,
                   sb,
                   nb,
                   -1,
                   NAN,
                   NAN,
                   0,
                   NAN};
        fname[nfig] = "broken_bonds";
        fcap[nfig] = "Cumulative broken-bond ratio per bond type against N";
        if (plot_write(out_dir, fname[nfig], o->width, o->height, plot_xy, &B, &png[nfig],
                       &pngn[nfig]))
            goto fail;
        nfig++;
    }
    if (nst > 0) {
        fname[nfig] = "stress_hist";
        fcap[nfig] = "Distributions of binder particle stress in the loading direction";
        if (plot_write(out_dir, fname[nfig], o->width, o->height, draw_hist, &SF, &png[nfig],
                       &pngn[nfig]))
            goto fail;
        nfig++;
        fname[nfig] = "stress_map";
        fcap[nfig] = "Binder particle stress in the loading direction on the x-z mid-plane "
                     "section (aggregate particles grey; cf. paper Fig. 11)";
        int mw = (int)(o->height * 0.45 * nst + o->height * 0.35);
        if (mw < o->width)
            mw = o->width;
        if (plot_write(out_dir, fname[nfig], mw, o->height, draw_map, &SF, &png[nfig], &pngn[nfig]))
            goto fail;
        nfig++;
    }
    json_t *fj = json_array();
    for (int k = 0; k < nfig; k++) {
        snprintf(buf, sizeof buf, "%s.png", fname[k]);
        json_array_append_new(fj, json_string(buf));
        snprintf(buf, sizeof buf, "%s.svg", fname[k]);
        json_array_append_new(fj, json_string(buf));
    }
    json_object_set_new(root, "figures", fj);

    /* CSV: per cycle, per stage, histograms */
    if (fatigue) {
        sb_puts(&csv, "cycle,n_over_nf,strain_max,strain_min,stress_max_pa,stress_min_pa,"
                      "secant_stiffness_pa,broken_ratio_binder,broken_ratio_itz,"
                      "broken_ratio_aggregate,ke_over_elastic_at_peak,force_imbalance_at_peak,"
                      "ke_over_elastic_cycle_max,force_imbalance_cycle_max\n");
        for (size_t i = 0; i < C; i++)
            sb_csvf(&csv,
                    "%d,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,"
                    "%.17g\n",
                    r.cycle[i], nn[i], r.strain_max[i], r.strain_min[i], r.stress_max_pa[i],
                    r.stress_min_pa[i], r.secant_pa[i], ratio[0][i] / 100, ratio[1][i] / 100,
                    ratio[2][i] / 100, r.keee_pk[i], r.imb_pk[i], r.keee_max[i], r.imb_max[i]);
        snprintf(buf, sizeof buf, "%s/cycles.csv", out_dir);
        if (sb_write(&csv, buf))
            goto fail;
        sb_free(&csv);
    }
    sb_puts(&csv, "stage,snapshot,cycle,n_over_nf,n_binder_particles,mean_mpa,sd_mpa,median_mpa,"
                  "p05_mpa,p95_mpa,min_mpa,max_mpa\n");
    for (int k = 0; k < nst; k++) {
        sb_csv(&csv, st[k].label);
        sb_csvf(&csv, ",%s,%ld,%.17g,%zu,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                r.snap[st[k].snap].name, r.snap[st[k].snap].cycle, st[k].nnf, st[k].ns, st[k].mean,
                st[k].sd, st[k].median, st[k].p05, st[k].p95, st[k].smin, st[k].smax);
    }
    snprintf(buf, sizeof buf, "%s/stress_stages.csv", out_dir);
    if (sb_write(&csv, buf))
        goto fail;
    sb_free(&csv);
    if (nst > 0) {
        sb_puts(&csv, "bin_low_mpa,bin_high_mpa");
        for (int k = 0; k < nst; k++) {
            sb_puts(&csv, ",");
            snprintf(buf, sizeof buf, "density_%s", r.snap[st[k].snap].name);
            sb_csv(&csv, buf);
        }
        sb_puts(&csv, "\n");
        for (int b = 0; b < NBINS; b++) {
            sb_csvf(&csv, "%.17g,%.17g", SF.edges[b], SF.edges[b + 1]);
            for (int k = 0; k < nst; k++)
                sb_csvf(&csv, ",%.17g", st[k].hist[b]);
            sb_puts(&csv, "\n");
        }
        snprintf(buf, sizeof buf, "%s/stress_hist.csv", out_dir);
        if (sb_write(&csv, buf))
            goto fail;
    }
    snprintf(buf, sizeof buf, "%s/run.json", out_dir);
    if (json_write(root, buf))
        goto fail;

    /* HTML */
    html_begin(&html, "uhpc report: fatigue run");
    sb_puts(&html, "<p>Input: <code>");
    sb_esc(&html, path);
    sb_printf(&html, "</code> (sha256 %s), protocol <b>%s</b>.</p>\n", sha, r.protocol);
    for (size_t i = 0; i < json_array_size(warn); i++)
        html_warning(&html, json_string_value(json_array_get(warn, i)));
    sb_puts(&html, "<h2>Summary</h2>\n<table>\n");
    const char *sk[] = {"n_particles",
                        "n_bonds_binder",
                        "n_bonds_itz",
                        "n_bonds_aggregate",
                        "cycles_to_failure",
                        "failed",
                        "max_cycles",
                        "s_upper",
                        "s_lower",
                        "reference_strength_mpa",
                        "n_f_used",
                        "cycles_completed",
                        "strain_max_first_permille",
                        "strain_max_last_permille",
                        "strain_min_first_permille",
                        "strain_min_last_permille",
                        "secant_stiffness_first_gpa",
                        "secant_stiffness_last_gpa",
                        "stiffness_loss_percent",
                        "broken_ratio_binder_percent",
                        "broken_ratio_itz_percent",
                        "broken_ratio_aggregate_percent",
                        "cycle_period_s",
                        "cycle_period_wave_transits",
                        "ke_over_elastic_at_peak_worst",
                        "ke_over_elastic_at_peak_worst_cycle",
                        "force_imbalance_at_peak_worst",
                        "force_imbalance_at_peak_worst_cycle",
                        "ke_over_elastic_cycle_max_worst",
                        "force_imbalance_cycle_max_worst",
                        "strength_mpa",
                        "youngs_modulus_gpa"};
    for (size_t q = 0; q < sizeof sk / sizeof *sk; q++) {
        if (!json_object_get(sm, sk[q]))
            continue;
        sb_printf(&html, "<tr><th class=\"l\">%s</th>", sk[q]);
        /* flags and the runout sentinel in words, not as raw -1 / 0 */
        json_int_t iv = json_integer_value(json_object_get(sm, sk[q]));
        if (!strcmp(sk[q], "failed"))
            sb_printf(&html, "<td data-flag=\"summary/failed\">%s</td>", iv ? "yes" : "no");
        else if (!strcmp(sk[q], "cycles_to_failure") && iv < 0)
            sb_puts(&html, "<td data-flag=\"summary/cycles_to_failure\">none (runout)</td>");
        else
            html_numf(&html, root, "summary/%s", sk[q]);
        sb_puts(&html, "</tr>\n");
    }
    sb_puts(&html, "</table>\n");
    if (nst > 0) {
        sb_puts(&html, "<h2>Binder particle stress in the loading direction (MPa, compression "
                       "positive)</h2>\n<table>\n<tr><th class=\"l\">stage</th><th>cycle</th>"
                       "<th>N/N_f</th><th>n</th><th>mean</th><th>sd</th><th>median</th>"
                       "<th>5 %</th><th>95 %</th><th>min</th><th>max</th></tr>\n");
        for (int k = 0; k < nst; k++) {
            sb_puts(&html, "<tr><td class=\"l\">");
            sb_esc(&html, st[k].label);
            sb_puts(&html, "</td>");
            const char *kk[] = {"cycle",    "n_over_nf", "n_binder_particles",
                                "mean_mpa", "sd_mpa",    "median_mpa",
                                "p05_mpa",  "p95_mpa",   "min_mpa",
                                "max_mpa"};
            for (size_t q = 0; q < sizeof kk / sizeof *kk; q++)
                html_numf(&html, root, "stages/%d/%s", k, kk[q]);
            sb_puts(&html, "</tr>\n");
        }
        sb_puts(&html, "</table>\n");
    }
    sb_puts(&html, "<h2>Figures</h2>\n");
    for (int k = 0; k < nfig; k++) {
        snprintf(buf, sizeof buf, "%s.svg", fname[k]);
        html_figure(&html, png[k], pngn[k], buf, fcap[k]);
    }
    html_end(&html, root);
    snprintf(buf, sizeof buf, "%s/run.html", out_dir);
    if (sb_write(&html, buf))
        goto fail;
    if (!o->quiet)
        for (size_t i = 0; i < json_array_size(warn); i++)
            uhpc_note("warning: %s", json_string_value(json_array_get(warn, i)));
    rc = 0;
fail:
    for (int k = 0; k < MAXSTAGE; k++) {
        uhpc_snapshot_free(&st[k].data);
        free(st[k].s);
    }
    for (int k = 0; k < NFIG; k++)
        free(png[k]);
    free(nn);
    free(ncyc);
    free(emax);
    free(emin);
    free(kgpa);
    for (int t = 0; t < 3; t++)
        free(ratio[t]);
    free(pooled);
    free(hx);
    free(hy);
    if (!root)
        json_decref(warn);
    json_decref(root);
    sb_free(&html);
    sb_free(&csv);
    uhpc_results_free(&r);
    return rc;
}
