/* uhpc loop: fit the declared model to measured fatigue lives, study the residuals, trace a
 * pattern to a missing effect, add it as physics, refit, compare out-of-sample errors.
 *
 * Declared model (docs/loop.md): log10 N_i = R_m(delta(x_i), S_max,i) + o [m_i = uhpc] (+ c),
 * delta(x) = clamp(delta0 + k (x - x_mean)) the damage map (Section 6), R_m the life response of
 * material m: log10 cycles to failure of real uhpc runs over a design in (delta, S_max),
 * multilinear interpolation. An effect adds one parameter beta; its intensity z_i(beta,
 * covariate_i) is a further response dimension tabulated by runs of the changed model. */
#include "uhpc/core.h"
#include "uhpc/model.h"
#include "uhpc/report.h"

#include <gsl/gsl_blas.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_multifit_nlinear.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <gsl/gsl_sort.h>
#include <gsl/gsl_statistics_double.h>
#include <gsl/gsl_vector.h>
#include <jansson.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ---------------------------------------------------------------- measured data ---- */

static const char *const required_cols[] = {"specimen", "material", "clinker_ratio",
                                            "s_max",    "s_min",    "cycles_to_failure"};

void uhpc_loop_data_free(uhpc_loop_data *d)
{
    for (int i = 0; i < d->n; i++)
        free(d->id[i]);
    free(d->id);
    free(d->mat);
    free(d->x);
    free(d->smax);
    free(d->smin);
    free(d->y);
    free(d->runout);
    for (int c = 0; c < d->ncov; c++)
        free(d->cov[c]);
    memset(d, 0, sizeof *d);
}

static int is_empty(const char *s)
{
    while (*s == ' ')
        s++;
    return !*s;
}

int uhpc_loop_data_read(const char *path, uhpc_loop_data *d)
{
    memset(d, 0, sizeof *d);
    uhpc_csv t;
    if (uhpc_csv_read(path, &t))
        return -1;
    int col[6];
    for (int k = 0; k < 6; k++) {
        col[k] = uhpc_csv_col(&t, required_cols[k], 1);
        if (col[k] < 0) {
            uhpc_csv_free(&t);
            return -1;
        }
    }
    int cro = uhpc_csv_col(&t, "runout", 0);
    snprintf(d->path, sizeof d->path, "%s", path);
    size_t n = t.nrows;
    d->id = calloc(n ? n : 1, sizeof *d->id);
    d->mat = calloc(n ? n : 1, sizeof *d->mat);
    d->x = calloc(n ? n : 1, sizeof *d->x);
    d->smax = calloc(n ? n : 1, sizeof *d->smax);
    d->smin = calloc(n ? n : 1, sizeof *d->smin);
    d->y = calloc(n ? n : 1, sizeof *d->y);
    d->runout = calloc(n ? n : 1, sizeof *d->runout);
    if (!d->id || !d->mat || !d->x || !d->smax || !d->smin || !d->y || !d->runout) {
        uhpc_csv_free(&t);
        uhpc_loop_data_free(d);
        return uhpc_error_set(UHPC_ENOMEM, "loop: out of memory");
    }
    /* candidate covariates: every other column; numeric check below */
    int cand[UHPC_LOOP_MAXCOV], ncand = 0;
    for (size_t c = 0; c < t.ncols; c++) {
        int req = 0;
        for (int k = 0; k < 6; k++)
            req |= (int)c == col[k];
        if (req || (int)c == cro || ncand >= UHPC_LOOP_MAXCOV)
            continue;
        cand[ncand++] = (int)c;
    }
    /* the clinker column may be empty throughout (not measured): the mapping slope is then
     * not identifiable; a partly empty column is an error like any missing value */
    int xempty = 1;
    for (size_t i = 0; i < n; i++)
        xempty &= is_empty(uhpc_csv_cell(&t, i, col[2]));
    d->x_missing = n > 0 && xempty;
    /* a candidate column is numeric when every non-empty cell parses; empty throughout =
     * missing (reported as not testable); non-numeric columns are not candidates */
    char bad[4096] = "";
    int nbad = 0;
    for (size_t i = 0; i < n; i++) {
        char why[256] = "";
        const char *m = uhpc_csv_cell(&t, i, col[1]);
        d->id[i] = strdup(uhpc_csv_cell(&t, i, col[0]));
        if (!strcmp(m, "binder"))
            d->mat[i] = 0;
        else if (!strcmp(m, "uhpc"))
            d->mat[i] = 1;
        else
            snprintf(why, sizeof why, "material \"%s\" is not binder or uhpc", m);
        double v[6] = {0};
        for (int k = 2; k < 6 && !why[0]; k++) {
            const char *cell = uhpc_csv_cell(&t, i, col[k]);
            if (k == 2 && d->x_missing) {
                v[k] = NAN;
                continue;
            }
            char *e;
            v[k] = strtod(cell, &e);
            if (is_empty(cell))
                snprintf(why, sizeof why, "missing value in column %s", required_cols[k]);
            else if (*e || !isfinite(v[k]))
                snprintf(why, sizeof why, "column %s = \"%s\" is not a number", required_cols[k],
                         cell);
        }
        if (!why[0]) {
            if (!d->x_missing && !(v[2] >= 0 && v[2] <= 1))
                snprintf(why, sizeof why, "clinker_ratio %g outside 0..1", v[2]);
            else if (!(v[5] > 0))
                snprintf(why, sizeof why, "cycles_to_failure %g must be positive", v[5]);
            else if (!(v[4] < v[3]))
                snprintf(why, sizeof why, "s_min %g >= s_max %g", v[4], v[3]);
            else if (!(v[3] > 0 && v[3] <= 1.5))
                snprintf(why, sizeof why, "s_max %g outside (0, 1.5]", v[3]);
        }
        long ro = 0;
        if (!why[0] && cro >= 0) {
            const char *cell = uhpc_csv_cell(&t, i, cro);
            char *e;
            ro = strtol(cell, &e, 10);
            if (is_empty(cell) || *e || (ro != 0 && ro != 1))
                snprintf(why, sizeof why, "runout = \"%s\" must be 0 or 1", cell);
        }
        if (why[0]) {
            if (nbad < 12) {
                size_t l = strlen(bad);
                snprintf(bad + l, sizeof bad - l, "%s  line %ld: %s", nbad ? "\n" : "", t.line[i],
                         why);
            }
            nbad++;
            continue;
        }
        d->x[i] = v[2];
        d->smax[i] = v[3];
        d->smin[i] = v[4];
        d->y[i] = log10(v[5]);
        d->runout[i] = (int)ro;
    }
    if (nbad) {
        uhpc_csv_free(&t);
        int nn = (int)n;
        d->n = nn;
        uhpc_loop_data_free(d);
        return uhpc_error_set(UHPC_EFORMAT, "%s: %d bad row%s:\n%s%s", path, nbad,
                              nbad == 1 ? "" : "s", bad, nbad > 12 ? "\n  ..." : "");
    }
    d->n = (int)n;
    for (int c = 0; c < ncand; c++) {
        int numeric = 1, empty = 1, partial = 0;
        for (size_t i = 0; i < n; i++) {
            const char *cell = uhpc_csv_cell(&t, i, cand[c]);
            if (is_empty(cell)) {
                partial = 1;
                continue;
            }
            empty = 0;
            char *e;
            double v = strtod(cell, &e);
            if (*e || !isfinite(v))
                numeric = 0;
        }
        const char *name = t.names[cand[c]];
        if (!numeric) {
            snprintf(d->skipped[d->nskipped].name, 64, "%s", name);
            snprintf(d->skipped[d->nskipped++].why, 128, "not numeric");
            continue;
        }
        if (empty) {
            snprintf(d->skipped[d->nskipped].name, 64, "%s", name);
            snprintf(d->skipped[d->nskipped++].why, 128, "empty (not measured)");
            continue;
        }
        if (partial) {
            /* a covariate with holes: refuse like a missing required value */
            for (size_t i = 0; i < n; i++)
                if (is_empty(uhpc_csv_cell(&t, i, cand[c]))) {
                    long line = t.line[i];
                    uhpc_csv_free(&t);
                    uhpc_loop_data_free(d);
                    return uhpc_error_set(UHPC_EFORMAT,
                                          "%s: line %ld: missing value in column %s (a covariate "
                                          "must be given for every specimen or for none)",
                                          path, line, name);
                }
        }
        double *v = malloc(n * sizeof *v);
        if (!v) {
            uhpc_csv_free(&t);
            uhpc_loop_data_free(d);
            return uhpc_error_set(UHPC_ENOMEM, "loop: out of memory");
        }
        for (size_t i = 0; i < n; i++)
            v[i] = strtod(uhpc_csv_cell(&t, i, cand[c]), NULL);
        snprintf(d->cov_name[d->ncov], sizeof d->cov_name[0], "%s", name);
        d->cov[d->ncov++] = v;
    }
    uhpc_csv_free(&t);
    if (d->n < 1)
        return uhpc_error_set(UHPC_EFORMAT, "%s: no data rows", path);
    return 0;
}

const double *uhpc_loop_cov(const uhpc_loop_data *d, const char *name)
{
    for (int c = 0; c < d->ncov; c++)
        if (!strcmp(d->cov_name[c], name))
            return d->cov[c];
    return NULL;
}

/* ---------------------------------------------------------------- response ---- */

static int resp_find(const uhpc_loop_response *r, int mat, int eff, double delta, double s,
                     double z)
{
    for (int k = 0; k < r->n; k++) {
        const uhpc_loop_point *p = &r->p[k];
        if (p->mat == mat && p->effect == eff && fabs(p->delta - delta) < 1e-9 &&
            fabs(p->s_max - s) < 1e-9 && fabs(p->z - z) < 1e-9)
            return k;
    }
    return -1;
}

static int resp_add(uhpc_loop_response *r, const uhpc_loop_point *p)
{
    if (r->n == r->cap) {
        int cap = r->cap ? 2 * r->cap : 64;
        void *q = realloc(r->p, cap * sizeof *r->p);
        if (!q)
            return uhpc_error_set(UHPC_ENOMEM, "loop: out of memory");
        r->p = q;
        r->cap = cap;
    }
    r->p[r->n++] = *p;
    return 0;
}

void uhpc_loop_response_free(uhpc_loop_response *r)
{
    free(r->p);
    memset(r, 0, sizeof *r);
}

/* Compute the grid points of (materials present) x delta x S x z(effect) not yet known: one
 * call of o->life_many for all of them when it is set (the points are independent runs), else
 * o->life point by point; added to the response in grid order either way. */
static int resp_build(uhpc_loop_response *r, const uhpc_loop_opts *o, const int *mats, int nm,
                      int eff)
{
    const uhpc_effect_def *E = &uhpc_effects[eff];
    uhpc_loop_point *todo = NULL;
    int nt = 0, rc = -1;
    for (int a = 0; a < nm; a++)
        for (int i = 0; i < r->nd; i++)
            for (int j = 0; j < r->ns; j++)
                for (int q = 0; q < E->nz; q++) {
                    double z = eff ? E->z[q] : 0;
                    int ee = z == 0 ? 0 : eff; /* z = 0 is the declared model */
                    /* weak_itz does nothing to binder: the z = 0 values serve */
                    if (eff == UHPC_EFFECT_WEAK_ITZ && mats[a] == 0)
                        ee = 0, z = 0;
                    if (resp_find(r, mats[a], ee, r->delta[i], r->s[j], z) >= 0)
                        continue;
                    int dup = 0; /* the binder's weak_itz points repeat the z = 0 one */
                    for (int k = 0; k < nt && !dup; k++)
                        dup = todo[k].mat == mats[a] && todo[k].effect == ee &&
                              todo[k].delta == r->delta[i] && todo[k].s_max == r->s[j] &&
                              todo[k].z == z;
                    if (dup)
                        continue;
                    if (!o->life) {
                        uhpc_error_set(UHPC_EINVAL,
                                       "loop: the response file lacks the point material %s, "
                                       "effect %s, delta %g, s_max %g, z %g and no runs are "
                                       "allowed",
                                       mats[a] ? "uhpc" : "binder", uhpc_effects[ee].name,
                                       r->delta[i], r->s[j], z);
                        goto out;
                    }
                    void *t = realloc(todo, (nt + 1) * sizeof *todo);
                    if (!t) {
                        uhpc_error_set(UHPC_ENOMEM, "loop: out of memory");
                        goto out;
                    }
                    todo = t;
                    todo[nt++] =
                        (uhpc_loop_point){mats[a], ee, r->delta[i], r->s[j], r->s_min, z, 0, 0};
                }
    int many = o->life_many && nt > 1;
    if (many && o->life_many(o->life_ctx, todo, nt))
        goto out;
    for (int k = 0; k < nt; k++) {
        uhpc_loop_point *p = &todo[k];
        if (!many && o->life(o->life_ctx, p->mat, p->delta, p->s_max, p->s_min, p->effect, p->z,
                             &p->log10N, &p->runout))
            goto out;
        r->n_computed++;
        if (resp_add(r, p))
            goto out;
        if (!o->quiet)
            uhpc_note("loop: response %s %s delta %.3g S %.3g z %.3g -> %s%.4g cycles",
                      p->mat ? "uhpc" : "binder", uhpc_effects[p->effect].name, p->delta, p->s_max,
                      p->z, p->runout ? ">" : "", pow(10, p->log10N));
    }
    rc = 0;
out:
    free(todo);
    return rc;
}

static double resp_val(const uhpc_loop_response *r, int mat, int eff, double delta, double s,
                       double z)
{
    if (eff == UHPC_EFFECT_WEAK_ITZ && mat == 0)
        eff = 0, z = 0;
    int k = resp_find(r, mat, z == 0 ? 0 : eff, delta, s, z);
    return k >= 0 ? r->p[k].log10N : NAN;
}

/* bracketing index and weight on a sorted level list, clamped at the ends */
static void bracket(const double *lv, int n, double v, int *i, double *w)
{
    if (n == 1 || v <= lv[0]) {
        *i = 0;
        *w = 0;
        return;
    }
    if (v >= lv[n - 1]) {
        *i = n - 2;
        *w = 1;
        return;
    }
    int k = 0;
    while (k < n - 2 && v > lv[k + 1])
        k++;
    *i = k;
    *w = (v - lv[k]) / (lv[k + 1] - lv[k]);
}

double uhpc_loop_response_eval(const uhpc_loop_response *r, int mat, int eff, double delta,
                               double s, double z)
{
    int id, is, iz = 0;
    double wd, ws, wz = 0;
    bracket(r->delta, r->nd, delta, &id, &wd);
    bracket(r->s, r->ns, s, &is, &ws);
    const uhpc_effect_def *E = &uhpc_effects[eff];
    int nz = eff ? E->nz : 1;
    if (eff)
        bracket(E->z, nz, z, &iz, &wz);
    double v = 0;
    for (int a = 0; a < 2; a++) {
        if (r->nd == 1 && a)
            continue;
        for (int b = 0; b < 2; b++) {
            if (r->ns == 1 && b)
                continue;
            for (int c = 0; c < 2; c++) {
                if (nz == 1 && c)
                    continue;
                double w = (r->nd == 1 ? 1 : (a ? wd : 1 - wd)) *
                           (r->ns == 1 ? 1 : (b ? ws : 1 - ws)) * (nz == 1 ? 1 : (c ? wz : 1 - wz));
                if (w == 0)
                    continue;
                double zz = eff ? E->z[iz + c] : 0;
                v += w * resp_val(r, mat, eff, r->delta[id + a], r->s[is + b], zz);
            }
        }
    }
    return v;
}

int uhpc_loop_response_save(const uhpc_loop_response *r, const char *path)
{
    json_t *o = json_object();
    json_object_set_new(o, "format", json_string("uhpc-loop-response"));
    json_object_set_new(o, "format_version", json_integer(1));
    json_object_set_new(o, "s_min", json_real(r->s_min));
    json_t *pts = json_array();
    for (int k = 0; k < r->n; k++) {
        const uhpc_loop_point *p = &r->p[k];
        json_array_append_new(pts, json_pack("{s:s,s:s,s:f,s:f,s:f,s:f,s:f,s:b}", "material",
                                             p->mat ? "uhpc" : "binder", "effect",
                                             uhpc_effects[p->effect].name, "delta", p->delta,
                                             "s_max", p->s_max, "s_min", p->s_min, "z", p->z,
                                             "log10_cycles", p->log10N, "runout", p->runout));
    }
    json_object_set_new(o, "points", pts);
    char *t = json_dumps(o, JSON_INDENT(1) | JSON_REAL_PRECISION(12));
    json_decref(o);
    int rc = uhpc_write_file_atomic(path, t, strlen(t));
    free(t);
    return rc;
}

int uhpc_loop_response_load(uhpc_loop_response *r, const char *path)
{
    json_error_t je;
    json_t *o = json_load_file(path, 0, &je);
    if (!o)
        return uhpc_error_set(uhpc_file_exists(path) ? UHPC_EFORMAT : UHPC_ENOTFOUND, "%s:%d: %s",
                              path, je.line, je.text);
    int rc = 0;
    json_t *f = json_object_get(o, "format");
    json_t *pts = json_object_get(o, "points");
    if (!json_is_string(f) || strcmp(json_string_value(f), "uhpc-loop-response") ||
        !json_is_array(pts)) {
        json_decref(o);
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: not a uhpc-loop-response file (keys format, points)", path);
    }
    size_t i;
    json_t *v;
    json_array_foreach(pts, i, v)
    {
        const char *m = NULL, *e = NULL;
        uhpc_loop_point p;
        memset(&p, 0, sizeof p);
        if (json_unpack(v, "{s:s,s:s,s:F,s:F,s:F,s:F,s:F,s:b}", "material", &m, "effect", &e,
                        "delta", &p.delta, "s_max", &p.s_max, "s_min", &p.s_min, "z", &p.z,
                        "log10_cycles", &p.log10N, "runout", &p.runout)) {
            rc = uhpc_error_set(UHPC_EFORMAT, "%s: points[%zu] lacks a key or has a wrong type",
                                path, i);
            break;
        }
        p.mat = !strcmp(m, "uhpc");
        p.effect = -1;
        for (int k = 0; k < UHPC_NEFFECTS; k++)
            if (!strcmp(e, uhpc_effects[k].name))
                p.effect = k;
        if (p.effect < 0) {
            rc = uhpc_error_set(UHPC_EFORMAT, "%s: points[%zu]: unknown effect \"%s\"", path, i, e);
            break;
        }
        /* only points at the run's s_min serve (the response is tabulated at one s_min) */
        if (fabs(p.s_min - r->s_min) > 1e-9)
            continue;
        if (resp_find(r, p.mat, p.effect, p.delta, p.s_max, p.z) < 0 && resp_add(r, &p)) {
            rc = -1;
            break;
        }
        r->n_loaded++;
    }
    json_decref(o);
    return rc;
}

/* ---------------------------------------------------------------- model and fit ---- */

/* P_BETA last: the effect's parameter is the last one exported */
enum { P_D0, P_K, P_MAT, P_OFF, P_SCALE, P_BETA, P_N };

typedef struct {
    const uhpc_loop_data *d;
    const uhpc_loop_response *r;
    const int *use; /* specimens in the fit (1) */
    int eff;
    int idx[P_N]; /* parameter -> position in theta, -1 = not free */
    double fixed[P_N];
    double xmean, dlo, dhi;
    const double *cov; /* effect covariate */
    double cref;       /* its reference value */
} model;

static double effect_z(const model *m, int i, double beta)
{
    switch (m->eff) {
    case UHPC_EFFECT_POROSITY:
        return beta * (m->cov ? m->cov[i] : 0);
    case UHPC_EFFECT_WEAK_ITZ:
        return m->d->mat[i] ? beta : 0;
    case UHPC_EFFECT_FREQUENCY:
        return m->cov && m->cov[i] > 0 && m->cref > 0 ? beta * log10(m->cov[i] / m->cref) : 0;
    case UHPC_EFFECT_THERMAL:
        return m->cov ? -beta * (m->cov[i] - m->cref) / 10.0 : 0;
    case UHPC_EFFECT_COMPRESSION:
        return beta; /* a property of the bonds; the load levels enter through the runs */
    default:
        return 0;
    }
}

static double par(const model *m, const double *th, int k)
{
    return m->idx[k] >= 0 ? th[m->idx[k]] : m->fixed[k];
}

static double predict(const model *m, const double *th, int i)
{
    double delta =
        par(m, th, P_D0) + par(m, th, P_K) * (m->d->x_missing ? 0 : m->d->x[i] - m->xmean);
    delta = fmin(m->dhi, fmax(m->dlo, delta));
    double z = effect_z(m, i, par(m, th, P_BETA));
    double v = uhpc_loop_response_eval(m->r, m->d->mat[i], m->eff, delta, m->d->smax[i], z);
    return par(m, th, P_SCALE) * v + par(m, th, P_OFF) + (m->d->mat[i] ? par(m, th, P_MAT) : 0);
}

static int fit_f(const gsl_vector *x, void *data, gsl_vector *f)
{
    const model *m = data;
    size_t r = 0;
    for (int i = 0; i < m->d->n; i++)
        if (m->use[i])
            gsl_vector_set(f, r++, m->d->y[i] - predict(m, x->data, i));
    return GSL_SUCCESS;
}

/* Least squares over theta from several starts (the response is piecewise linear with flat
 * clamped ends, so one start can stall on a plateau); returns the best theta and its SSE. */
static int fit_model(const model *m, int np, const double *start, double *best, double *sse)
{
    int nuse = 0;
    for (int i = 0; i < m->d->n; i++)
        nuse += m->use[i];
    if (nuse < np)
        return uhpc_error_set(UHPC_EINVAL, "loop: %d specimens for %d parameters: refusing to fit",
                              nuse, np);
    gsl_multifit_nlinear_parameters fp = gsl_multifit_nlinear_default_parameters();
    fp.h_df = 1e-4;
    gsl_multifit_nlinear_fdf fdf = {fit_f, NULL, NULL, (size_t)nuse, (size_t)np, (void *)m,
                                    0,     0,    0};
    gsl_set_error_handler_off();
    *sse = INFINITY;
    double span = m->dhi - m->dlo;
    /* compression_fatigue's response is flat in beta below the level that first damages a bond
     * and steep above it (docs/model.md), so a start at beta = 0 has no gradient: beta starts
     * at every design level as well */
    const uhpc_effect_def *ed = &uhpc_effects[m->eff];
    int nbs = m->eff == UHPC_EFFECT_COMPRESSION && m->idx[P_BETA] >= 0 ? ed->nz : 1;
    for (int s = 0; s < 5 * nbs; s++) {
        int sd = s % 5, sb = s / 5;
        gsl_multifit_nlinear_workspace *w =
            gsl_multifit_nlinear_alloc(gsl_multifit_nlinear_trust, &fp, nuse, np);
        gsl_vector *x0 = gsl_vector_alloc(np);
        if (!w || !x0) {
            if (w)
                gsl_multifit_nlinear_free(w);
            if (x0)
                gsl_vector_free(x0);
            return uhpc_error_set(UHPC_ENOMEM, "loop: out of memory");
        }
        for (int k = 0; k < np; k++)
            x0->data[k] = start[k];
        /* starts spread over the delta range (only when delta0 is free: else one is enough) */
        if (sd > 0 && m->idx[P_D0] < 0) {
            gsl_multifit_nlinear_free(w);
            gsl_vector_free(x0);
            continue;
        }
        if (sd > 0)
            x0->data[m->idx[P_D0]] = m->dlo + span * (sd - 0.5) / 4.0;
        if (nbs > 1 && sb > 0)
            x0->data[m->idx[P_BETA]] = ed->z[sb];
        int info;
        if (gsl_multifit_nlinear_init(x0, &fdf, w) == GSL_SUCCESS)
            gsl_multifit_nlinear_driver(200, 1e-10, 1e-10, 0, NULL, NULL, &info, w);
        gsl_vector *xr = gsl_multifit_nlinear_position(w);
        double c = 0;
        gsl_blas_ddot(gsl_multifit_nlinear_residual(w), gsl_multifit_nlinear_residual(w), &c);
        /* the residual vector may belong to a rejected trial: recompute at the position */
        gsl_vector *fv = gsl_vector_alloc(nuse);
        fit_f(xr, (void *)m, fv);
        gsl_blas_ddot(fv, fv, &c);
        gsl_vector_free(fv);
        if (c < *sse) {
            *sse = c;
            for (int k = 0; k < np; k++)
                best[k] = xr->data[k];
        }
        gsl_multifit_nlinear_free(w);
        gsl_vector_free(x0);
    }
    return 0;
}

/* Standard errors of the least-squares parameters: s^2 (J'J)^-1, s^2 = SSE / (n - np), J the
 * Jacobian of the prediction by central differences (the response is piecewise linear: a
 * parameter on a clamped plateau has a zero column and no standard error, NaN) */
static void param_se(const model *m, int np, const double *th, double sse, int n, double *se)
{
    for (int k = 0; k < 8; k++)
        se[k] = NAN;
    if (n <= np)
        return;
    gsl_matrix *J = gsl_matrix_calloc(n, np), *A = gsl_matrix_alloc(np, np);
    if (!J || !A)
        goto out;
    double t[P_N];
    for (int k = 0; k < np; k++) {
        memcpy(t, th, sizeof t);
        double h = 1e-4 * fmax(1, fabs(th[k]));
        for (int i = 0, r = 0; i < m->d->n; i++) {
            if (!m->use[i])
                continue;
            t[k] = th[k] + h;
            double up = predict(m, t, i);
            t[k] = th[k] - h;
            gsl_matrix_set(J, r++, k, (up - predict(m, t, i)) / (2 * h));
        }
    }
    gsl_blas_dgemm(CblasTrans, CblasNoTrans, 1, J, J, 0, A);
    gsl_set_error_handler_off();
    if (gsl_linalg_cholesky_decomp1(A) || gsl_linalg_cholesky_invert(A))
        goto out;
    for (int k = 0; k < np; k++)
        se[k] = sqrt(sse / (n - np) * gsl_matrix_get(A, k, k));
out:
    gsl_matrix_free(J);
    gsl_matrix_free(A);
}

static int fit_and_score(model *m, int np, const double *start, uhpc_loop_fit *out)
{
    double th[P_N];
    double sse;
    if (fit_model(m, np, start, th, &sse))
        return -1;
    int n = 0;
    for (int i = 0; i < m->d->n; i++)
        n += m->use[i];
    out->np = np;
    memcpy(out->theta, th, sizeof th);
    out->rmse = sqrt(sse / n);
    param_se(m, np, th, sse, n, out->pse);
    for (int i = 0; i < m->d->n; i++) {
        out->fitted[i] = predict(m, th, i);
        out->resid[i] = m->d->y[i] - out->fitted[i];
    }
    /* leave-one-out: refit without i from the full fit, predict i */
    int *use = malloc(m->d->n * sizeof *use);
    if (!use)
        return uhpc_error_set(UHPC_ENOMEM, "loop: out of memory");
    memcpy(use, m->use, m->d->n * sizeof *use);
    const int *keep = m->use;
    m->use = use;
    double cv = 0;
    int ncv = 0, rc = 0;
    for (int i = 0; i < m->d->n && !rc; i++) {
        if (!keep[i])
            continue;
        use[i] = 0;
        double ti[P_N], si;
        rc = fit_model(m, np, th, ti, &si);
        if (!rc) {
            double e = m->d->y[i] - predict(m, ti, i);
            out->loo[i] = e;
            cv += e * e;
            ncv++;
        }
        use[i] = 1;
    }
    m->use = keep;
    free(use);
    if (rc)
        return -1;
    out->cv_rmse = sqrt(cv / ncv);
    return 0;
}

/* ---------------------------------------------------------------- residual tests ---- */

static double spearman(const double *a, const double *b, int n, double *work)
{
    return gsl_stats_spearman(a, 1, b, 1, n, work);
}

/* two-sided permutation p-value of Spearman's rho: (1 + #{|rho*| >= |rho|}) / (B + 1) */
static double perm_p(const double *e, const double *c, int n, int B, gsl_rng *rng, double *rho)
{
    double *w = malloc(2 * n * sizeof *w), *cp = malloc(n * sizeof *cp);
    if (!w || !cp) {
        free(w);
        free(cp);
        return NAN;
    }
    *rho = spearman(e, c, n, w);
    memcpy(cp, c, n * sizeof *cp);
    int hits = 0;
    for (int b = 0; b < B; b++) {
        gsl_ran_shuffle(rng, cp, n, sizeof *cp);
        double r = spearman(e, cp, n, w);
        if (fabs(r) >= fabs(*rho) - 1e-12)
            hits++;
    }
    free(w);
    free(cp);
    return (1.0 + hits) / (B + 1.0);
}

static int is_constant(const double *v, const int *use, int n)
{
    double first = NAN;
    for (int i = 0; i < n; i++) {
        if (!use[i])
            continue;
        if (isnan(first))
            first = v[i];
        else if (fabs(v[i] - first) > 1e-12 * fmax(1, fabs(first)))
            return 0;
    }
    return 1;
}

static int analyse(const uhpc_loop_data *d, const int *use, const uhpc_loop_fit *fit,
                   const uhpc_loop_opts *o, uhpc_loop_result *res)
{
    int n = 0;
    for (int i = 0; i < d->n; i++)
        n += use[i];
    double *e = malloc(n * sizeof *e), *c = malloc(n * sizeof *c);
    double *mat = malloc(d->n * sizeof *mat), *fv = malloc(d->n * sizeof *fv);
    if (!e || !c || !mat || !fv) {
        free(e);
        free(c);
        free(mat);
        free(fv);
        return uhpc_error_set(UHPC_ENOMEM, "loop: out of memory");
    }
    for (int i = 0; i < d->n; i++) {
        mat[i] = d->mat[i];
        fv[i] = fit->fitted[i];
    }
    /* candidate list: material, load levels, fitted value, then every covariate column */
    struct {
        const char *name;
        const double *v;
    } cand[UHPC_LOOP_MAXCOV + 4];
    int nc = 0;
    cand[nc].name = "material", cand[nc++].v = mat;
    cand[nc].name = "s_max", cand[nc++].v = d->smax;
    cand[nc].name = "s_min", cand[nc++].v = d->smin;
    cand[nc].name = "fitted", cand[nc++].v = fv;
    if (!d->x_missing) {
        cand[nc].name = "clinker_ratio", cand[nc++].v = d->x; /* in the model: a check */
    }
    for (int k = 0; k < d->ncov; k++)
        cand[nc].name = d->cov_name[k], cand[nc++].v = d->cov[k];
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, (unsigned long)o->seed);
    res->ncand = 0;
    res->nuntested = 0;
    for (int k = 0; k < nc; k++) {
        if (is_constant(cand[k].v, use, d->n)) {
            snprintf(res->untested[res->nuntested].name, 64, "%s", cand[k].name);
            snprintf(res->untested[res->nuntested++].why, 128, "constant over the specimens");
            continue;
        }
        int q = 0;
        for (int i = 0; i < d->n; i++)
            if (use[i]) {
                e[q] = fit->resid[i];
                c[q++] = cand[k].v[i];
            }
        uhpc_loop_candidate *cd = &res->cand[res->ncand++];
        memset(cd, 0, sizeof *cd);
        snprintf(cd->covariate, sizeof cd->covariate, "%s", cand[k].name);
        cd->p = perm_p(e, c, n, o->n_perm, rng, &cd->rho);
        cd->n = n;
    }
    gsl_rng_free(rng);
    /* Holm-Bonferroni over the candidates tested */
    int m = res->ncand;
    int order[UHPC_LOOP_MAXCOV + 8];
    for (int k = 0; k < m; k++)
        order[k] = k;
    for (int a = 1; a < m; a++) {
        int t = order[a], b = a;
        while (b > 0 && res->cand[order[b - 1]].p > res->cand[t].p) {
            order[b] = order[b - 1];
            b--;
        }
        order[b] = t;
    }
    double run = 0;
    for (int r = 0; r < m; r++) {
        uhpc_loop_candidate *cd = &res->cand[order[r]];
        double adj = fmin(1.0, (m - r) * cd->p);
        run = fmax(run, adj);
        cd->p_holm = run;
        cd->significant = cd->p_holm < o->alpha;
    }
    free(e);
    free(c);
    free(mat);
    free(fv);
    return 0;
}

/* ---------------------------------------------------------------- the loop ---- */

static void setup_model(model *m, const uhpc_loop_data *d, const uhpc_loop_response *r,
                        const int *use, const uhpc_loop_opts *o, int eff, int *np)
{
    memset(m, 0, sizeof *m);
    m->d = d;
    m->r = r;
    m->use = use;
    m->eff = eff;
    m->dlo = r->delta[0];
    m->dhi = r->delta[r->nd - 1];
    double xs = 0;
    int nx = 0, mats[2] = {0, 0};
    for (int i = 0; i < d->n; i++)
        if (use[i]) {
            if (!d->x_missing)
                xs += d->x[i], nx++;
            mats[d->mat[i]] = 1;
        }
    m->xmean = nx ? xs / nx : 0;
    int k = 0;
    for (int q = 0; q < P_N; q++)
        m->idx[q] = -1;
    int xvar = !d->x_missing && !is_constant(d->x, use, d->n);
    /* with a free offset and no clinker variation delta0 only shifts the life like the
     * offset does: hold it at the design centre */
    if (!((o->offset || o->transfer) && !xvar))
        m->idx[P_D0] = k++;
    m->fixed[P_D0] = 0.5 * (m->dlo + m->dhi);
    if (xvar)
        m->idx[P_K] = k++;
    if (mats[0] && mats[1])
        m->idx[P_MAT] = k++;
    if (o->offset || o->transfer)
        m->idx[P_OFF] = k++;
    m->fixed[P_SCALE] = 1;
    if (o->transfer)
        m->idx[P_SCALE] = k++;
    if (eff) {
        m->idx[P_BETA] = k++;
        m->cov = uhpc_loop_cov(d, uhpc_effects[eff].covariate);
        if (m->cov) {
            /* reference: the median covariate value */
            double *t = malloc(d->n * sizeof *t);
            int q = 0;
            for (int i = 0; i < d->n; i++)
                if (use[i])
                    t[q++] = m->cov[i];
            gsl_sort(t, 1, q);
            m->cref = gsl_stats_median_from_sorted_data(t, 1, q);
            free(t);
        }
    }
    *np = k;
}

static void start_theta(const model *m, double *th)
{
    if (m->idx[P_D0] >= 0)
        th[m->idx[P_D0]] = 0.5 * (m->dlo + m->dhi);
    if (m->idx[P_K] >= 0)
        th[m->idx[P_K]] = 0;
    if (m->idx[P_MAT] >= 0)
        th[m->idx[P_MAT]] = 0;
    if (m->idx[P_OFF] >= 0)
        th[m->idx[P_OFF]] = 0;
    if (m->idx[P_SCALE] >= 0)
        th[m->idx[P_SCALE]] = 1;
    if (m->idx[P_BETA] >= 0)
        th[m->idx[P_BETA]] = 0;
}

static const char *const pnames[P_N] = {
    "delta0", "k", "material_offset_uhpc", "log10_life_offset", "transfer_slope", "beta"};

static void export_params(const model *m, const uhpc_loop_fit *f, uhpc_loop_fit *out)
{
    out->npar = 0;
    for (int q = 0; q < P_N; q++) {
        if (m->idx[q] < 0)
            continue;
        const char *nm = q == P_BETA ? uhpc_effects[m->eff].param : pnames[q];
        snprintf(out->pname[out->npar], sizeof out->pname[0], "%s", nm);
        out->pse[out->npar] = f->pse[m->idx[q]];
        out->pval[out->npar++] = f->theta[m->idx[q]];
    }
    out->x_ref = m->xmean;
    out->cov_ref = m->cref;
}

int uhpc_loop_run(const uhpc_loop_data *d, const uhpc_loop_opts *o, uhpc_loop_result *res)
{
    memset(res, 0, sizeof *res);
    const int n = d->n;
    int *use = calloc(n, sizeof *use);
    res->baseline.fitted = calloc(4 * n, sizeof(double));
    res->after.fitted = calloc(4 * n, sizeof(double));
    if (!use || !res->baseline.fitted || !res->after.fitted) {
        free(use);
        return uhpc_error_set(UHPC_ENOMEM, "loop: out of memory");
    }
    res->baseline.resid = res->baseline.fitted + n;
    res->baseline.loo = res->baseline.fitted + 2 * n;
    res->after.resid = res->after.fitted + n;
    res->after.loo = res->after.fitted + 2 * n;
    int nm = 0, mats[2], have[2] = {0, 0};
    for (int i = 0; i < n; i++) {
        /* runouts bound the life from below only: reported, not fitted */
        use[i] = !d->runout[i];
        res->n_used += use[i];
        if (use[i])
            have[d->mat[i]] = 1;
    }
    res->n_runouts = n - res->n_used;
    for (int m = 0; m < 2; m++)
        if (have[m])
            mats[nm++] = m;
    /* response design: delta levels, S levels from the data, one s_min (the median) */
    uhpc_loop_response *r = &res->response;
    r->nd = o->n_delta;
    memcpy(r->delta, o->delta_levels, sizeof(double) * o->n_delta);
    double *sv = malloc(n * sizeof *sv);
    int q = 0;
    for (int i = 0; i < n; i++)
        if (use[i])
            sv[q++] = d->smax[i];
    gsl_sort(sv, 1, q);
    int nu = 0;
    double uniq[64];
    for (int i = 0; i < q; i++)
        if (!nu || sv[i] - uniq[nu - 1] > 1e-9) {
            if (nu < 64)
                uniq[nu++] = sv[i];
        }
    if (nu <= 3) {
        r->ns = nu;
        memcpy(r->s, uniq, nu * sizeof *uniq);
    } else {
        r->ns = 3;
        r->s[0] = uniq[0];
        r->s[1] = 0.5 * (uniq[0] + uniq[nu - 1]);
        r->s[2] = uniq[nu - 1];
    }
    for (int i = 0, k = 0; i < n; i++)
        if (use[i])
            sv[k++] = d->smin[i];
    gsl_sort(sv, 1, q);
    r->s_min = q ? gsl_stats_median_from_sorted_data(sv, 1, q) : 0.05;
    free(sv);
    int rc = 0;
    /* baseline model: refuse before any run when the data cannot determine it */
    model mb;
    int np;
    setup_model(&mb, d, r, use, o, 0, &np);
    res->baseline.n_par_free = np;
    if (res->n_used < np + 1) {
        rc = uhpc_error_set(UHPC_EINVAL,
                            "loop: %d specimens with a failure for %d parameters (+1 for the "
                            "residual analysis): refusing to fit",
                            res->n_used, np);
        goto out;
    }
    if (o->response_in && uhpc_file_exists(o->response_in))
        rc = uhpc_loop_response_load(r, o->response_in);
    if (!rc)
        rc = resp_build(r, o, mats, nm, 0);
    if (rc)
        goto out;
    double th0[P_N] = {0};
    start_theta(&mb, th0);
    if (fit_and_score(&mb, np, th0, &res->baseline))
        goto fail;
    export_params(&mb, &res->baseline, &res->baseline);
    if (analyse(d, use, &res->baseline, o, res))
        goto fail;
    /* effects tied to significant candidates, best p first */
    res->effect = 0;
    res->after_is_baseline = 1;
    int tried[UHPC_NEFFECTS] = {0};
    double best_cv = res->baseline.cv_rmse;
    for (int pass = 0; pass < res->ncand; pass++) {
        int kbest = -1;
        for (int k = 0; k < res->ncand; k++)
            if (res->cand[k].significant && !res->cand[k].visited &&
                (kbest < 0 || res->cand[k].p < res->cand[kbest].p))
                kbest = k;
        if (kbest < 0)
            break;
        res->cand[kbest].visited = 1;
        for (int e = 1; e < UHPC_NEFFECTS; e++) {
            if (tried[e] || !uhpc_effect_tied(e, res->cand[kbest].covariate))
                continue;
            tried[e] = 1;
            uhpc_loop_trial *tr = &res->trial[res->ntrial++];
            memset(tr, 0, sizeof *tr);
            tr->effect = e;
            memcpy(tr->covariate, res->cand[kbest].covariate, sizeof tr->covariate);
            tr->p = res->cand[kbest].p_holm;
            if (!uhpc_effects[e].available) {
                snprintf(tr->note, sizeof tr->note, "not available: %s",
                         uhpc_effects[e].description);
                continue;
            }
            if (e != UHPC_EFFECT_WEAK_ITZ && e != UHPC_EFFECT_COMPRESSION &&
                !uhpc_loop_cov(d, uhpc_effects[e].covariate)) {
                snprintf(tr->note, sizeof tr->note, "needs the covariate column %s",
                         uhpc_effects[e].covariate);
                continue;
            }
            if (e == UHPC_EFFECT_WEAK_ITZ && !(have[0] && have[1]) &&
                !uhpc_loop_cov(d, "aggregate_fraction")) {
                snprintf(tr->note, sizeof tr->note, "needs both materials");
                continue;
            }
            if (resp_build(r, o, mats, nm, e)) {
                if (o->life)
                    goto fail;
                /* no runs allowed (--no-runs): the baseline stands, the effect is not tried */
                uhpc_error_clear();
                snprintf(tr->note, sizeof tr->note,
                         "not tried: the response lacks the effect's points and no runs are "
                         "allowed");
                continue;
            }
            model me;
            int npe;
            setup_model(&me, d, r, use, o, e, &npe);
            double th[P_N] = {0};
            start_theta(&me, th);
            /* start from the baseline values where the parameters coincide */
            for (int p = 0; p < P_N; p++)
                if (me.idx[p] >= 0 && mb.idx[p] >= 0)
                    th[me.idx[p]] = res->baseline.theta[mb.idx[p]];
            uhpc_loop_fit *f = &tr->fit;
            f->fitted = calloc(3 * n, sizeof(double));
            if (!f->fitted) {
                rc = uhpc_error_set(UHPC_ENOMEM, "loop: out of memory");
                goto out;
            }
            f->resid = f->fitted + n;
            f->loo = f->fitted + 2 * n;
            if (res->n_used < npe + 1) {
                snprintf(tr->note, sizeof tr->note, "too few specimens for %d parameters", npe);
                continue;
            }
            if (fit_and_score(&me, npe, th, f))
                goto fail;
            f->n_par_free = npe;
            export_params(&me, f, f);
            tr->done = 1;
            /* the effect must pay for its parameter out of sample (by more than round-off: a
             * fit that stays at the declared model, e.g. beta = 0, is not an effect) */
            if (f->cv_rmse < best_cv * (1 - 1e-6)) {
                best_cv = f->cv_rmse;
                res->effect = e;
                res->effect_trial = res->ntrial - 1;
            }
        }
    }
    if (res->effect) {
        uhpc_loop_fit *f = &res->trial[res->effect_trial].fit;
        res->after_is_baseline = 0;
        double *keepf = res->after.fitted;
        res->after = *f;
        res->after.fitted = keepf;
        res->after.resid = keepf + n;
        res->after.loo = keepf + 2 * n;
        memcpy(res->after.fitted, f->fitted, n * sizeof(double));
        memcpy(res->after.resid, f->resid, n * sizeof(double));
        memcpy(res->after.loo, f->loo, n * sizeof(double));
    } else {
        double *keepf = res->after.fitted;
        res->after = res->baseline;
        res->after.fitted = keepf;
        res->after.resid = keepf + n;
        res->after.loo = keepf + 2 * n;
        memcpy(res->after.fitted, res->baseline.fitted, 3 * n * sizeof(double));
    }
    res->use = use;
    use = NULL;
    goto out;
fail:
    rc = -1;
out:
    free(use);
    return rc;
}

void uhpc_loop_result_free(uhpc_loop_result *r)
{
    free(r->baseline.fitted);
    free(r->after.fitted);
    for (int t = 0; t < r->ntrial; t++)
        free(r->trial[t].fit.fitted);
    free(r->use);
    uhpc_loop_response_free(&r->response);
    memset(r, 0, sizeof *r);
}
