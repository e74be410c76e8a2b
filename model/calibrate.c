/* Static calibration (paper Section 5.4): bond parameters fitted to the measured Young's
 * modulus, strength and breakage strain of uniaxial compression tests (Table 2).
 *   1. initial estimate by linearisation: the direct stiffness method (model/dsm.c) gives the
 *      network modulus as a function of E_b (solved for the target by a secant iteration) and
 *      the bond stresses per unit macroscopic stress, whose distribution gives the stress at
 *      which a fraction of the bonds reaches its elastic limit (linear in the strengths);
 *   2. refinement: GSL nonlinear least squares (trust region, Levenberg-Marquardt) on the
 *      residuals (simulated - measured) / sd, over log-parameters, each residual evaluation the
 *      mean of real static runs on every specimen (seeds). */
#include "uhpc/config.h"
#include "uhpc/core.h"
#include "uhpc/model.h"

#include <gsl/gsl_blas.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_multifit_nlinear.h>
#include <gsl/gsl_vector.h>
#include <jansson.h>
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *const uhpc_calib_target_names[UHPC_NTGT] = {"youngs_modulus_pa", "strength_pa",
                                                        "breakage_strain"};

/* ---------------------------------------------------------------- targets file ---- */

/* Plausible ranges of the targets' means, in SI, for cementitious materials and anything a
 * bonded-particle model of them could mean, and the narrower usual range used to guess which
 * unit a value outside was written in (a modulus of 36 is 36 GPa, a strength of 172 is
 * 172 MPa, a strain of 5.33 is 5.33 per mille). */
static const struct {
    double lo, hi, usual_lo, usual_hi;
} tgt_range[UHPC_NTGT] = {
    {1e8, 1e12, 1e9, 2e11},   /* Young's modulus [Pa]: 0.1-1000 GPa; usual 1-200 GPa */
    {1e5, 1e10, 1e6, 1e9},    /* strength [Pa]: 0.1 MPa-10 GPa; usual 1-1000 MPa */
    {1e-5, 0.2, 1e-4, 0.05}}; /* breakage strain [-]: 0.001-20 %; usual 0.01-5 % */

static int plausible(const char *path, const char *k, int q, double mv, double sv)
{
    if (mv < tgt_range[q].lo || mv > tgt_range[q].hi) {
        static const char *const pa_units[] = {"kPa", "MPa", "GPa"};
        static const double pa_f[] = {1e3, 1e6, 1e9};
        static const char *const st_units[] = {"%", "per mille"};
        static const double st_f[] = {1e-2, 1e-3};
        char hint[160] = "";
        int n = q == UHPC_TGT_STRAIN ? 2 : 3;
        for (int u = 0; u < n; u++) {
            double f = q == UHPC_TGT_STRAIN ? st_f[u] : pa_f[u];
            double v = mv * f;
            if (v >= tgt_range[q].usual_lo && v <= tgt_range[q].usual_hi) {
                snprintf(hint, sizeof hint, "; if it is in %s, write %g (the file is in SI: %s)",
                         q == UHPC_TGT_STRAIN ? st_units[u] : pa_units[u], v,
                         q == UHPC_TGT_STRAIN ? "strain as a fraction" : "Pa");
                break;
            }
        }
        return uhpc_error_set(UHPC_ERANGE,
                              "%s: key \"targets.%s.mean\" = %g is implausible for a %s "
                              "(expected %g to %g%s)%s",
                              path, k, mv,
                              q == 0   ? "Young's modulus in Pa"
                              : q == 1 ? "compressive strength in Pa"
                                       : "breakage strain (a fraction, not %)",
                              tgt_range[q].lo, tgt_range[q].hi, q == UHPC_TGT_STRAIN ? "" : " Pa",
                              hint);
    }
    /* the sd is in the mean's unit: a coefficient of variation outside 1e-4..1 is a unit
     * mismatch between the two (e.g. a mean in Pa and an sd in MPa) */
    if (sv / mv < 1e-4 || sv / mv > 1)
        return uhpc_error_set(UHPC_ERANGE,
                              "%s: key \"targets.%s.sd\" = %g is %.3g times the mean %g: the sd "
                              "must be in the unit of the mean (coefficient of variation 1e-4 to "
                              "1 expected)",
                              path, k, sv, sv / mv, mv);
    return 0;
}

int uhpc_calib_targets_load(const char *path, uhpc_calib_targets *t)
{
    memset(t, 0, sizeof *t);
    json_t *root;
    if (uhpc_cfg_load(path, &root))
        return -1;
    int rc = 0;
    const char *k;
    json_t *v;
    json_object_foreach(root, k, v)
    {
        if (strcmp(k, "format") && strcmp(k, "format_version") && strcmp(k, "material") &&
            strcmp(k, "source") && strcmp(k, "license") && strcmp(k, "n_specimens") &&
            strcmp(k, "targets") && strcmp(k, "note")) {
            rc = uhpc_error_set(UHPC_EKEY,
                                "%s: unknown key \"%s\" (allowed: format, format_version, "
                                "material, source, license, note, n_specimens, targets)",
                                path, k);
            goto out;
        }
    }
    json_t *fmt = json_object_get(root, "format");
    if (fmt &&
        (!json_is_string(fmt) || strcmp(json_string_value(fmt), "uhpc-calibration-targets") != 0)) {
        rc = uhpc_error_set(UHPC_EFORMAT, "%s: key \"format\" must be \"uhpc-calibration-targets\"",
                            path);
        goto out;
    }
    json_t *mat = json_object_get(root, "material");
    snprintf(t->material, sizeof t->material, "%s",
             json_is_string(mat) ? json_string_value(mat) : "");
    json_t *src = json_object_get(root, "source");
    snprintf(t->source, sizeof t->source, "%s", json_is_string(src) ? json_string_value(src) : "");
    json_t *ns = json_object_get(root, "n_specimens");
    if (!json_is_integer(ns) || json_integer_value(ns) < 1) {
        rc = uhpc_error_set(UHPC_EKEY,
                            "%s: key \"n_specimens\" (number of tested specimens behind the "
                            "means) must be an integer >= 1",
                            path);
        goto out;
    }
    t->n_specimens = (int)json_integer_value(ns);
    json_t *tg = json_object_get(root, "targets");
    if (!json_is_object(tg) || !json_object_size(tg)) {
        rc = uhpc_error_set(UHPC_EKEY, "%s: key \"targets\" must be a non-empty object", path);
        goto out;
    }
    json_object_foreach(tg, k, v)
    {
        int q = -1;
        for (int a = 0; a < UHPC_NTGT; a++)
            if (!strcmp(k, uhpc_calib_target_names[a]))
                q = a;
        if (q < 0) {
            rc = uhpc_error_set(UHPC_EKEY,
                                "%s: unknown target \"targets.%s\" (known: youngs_modulus_pa, "
                                "strength_pa, breakage_strain)",
                                path, k);
            goto out;
        }
        json_t *m = json_object_get(v, "mean"), *sd = json_object_get(v, "sd");
        if (!json_is_object(v) || !json_is_number(m)) {
            rc = uhpc_error_set(UHPC_EKEY, "%s: key \"targets.%s.mean\" must be a number", path, k);
            goto out;
        }
        if (!json_is_number(sd)) {
            rc = uhpc_error_set(UHPC_EKEY,
                                "%s: key \"targets.%s.sd\" is missing: every target needs the "
                                "standard deviation of its specimens (it weights the residual)",
                                path, k);
            goto out;
        }
        double mv = json_number_value(m), sv = json_number_value(sd);
        if (!(mv > 0) || !isfinite(mv)) {
            rc = uhpc_error_set(UHPC_ERANGE,
                                "%s: key \"targets.%s.mean\" = %g must be finite and > 0 (a %s "
                                "cannot be negative or zero)",
                                path, k, mv,
                                q == 0   ? "Young's modulus"
                                : q == 1 ? "compressive strength"
                                         : "breakage strain");
            goto out;
        }
        if (!(sv > 0) || !isfinite(sv)) {
            rc = uhpc_error_set(
                UHPC_ERANGE, "%s: key \"targets.%s.sd\" = %g must be finite and > 0", path, k, sv);
            goto out;
        }
        if (plausible(path, k, q, mv, sv)) {
            rc = -1;
            goto out;
        }
        t->have[q] = 1;
        t->mean[q] = mv;
        t->sd[q] = sv;
    }
out:
    json_decref(root);
    return rc;
}

/* ---------------------------------------------------------------- free parameters ---- */

typedef struct {
    const char *name;
    size_t off;     /* offset in uhpc_bond_material */
    unsigned types; /* bit mask of bond types it sets */
    double lo, hi;  /* physical bounds (docs/calibrate.md) */
} pdef;

#define BM(f) offsetof(uhpc_bond_material, f)
#define BI ((1u << UHPC_BOND_BINDER) | (1u << UHPC_BOND_ITZ))
/* Without a suffix a parameter sets binder and ITZ together (Section 5.4: "parameters of ITZ
 * and binder bonds were assumed to be equal"); _binder / _itz / _aggregate set one type. */
/* Bounds: a bond modulus of 0.1-1000 GPa spans soft binders to diamond; strengths of 0.01 MPa
 * to 100 GPa span fresh paste to the ideal strength of solids; the softening factor alpha of
 * Eq. 4 is a ratio of slopes, 1e-3 to 10. A fit that wants more has the wrong targets or the
 * wrong model. */
#define EB 1e8, 1e12
#define ST 1e4, 1e11
static const pdef pdefs[] = {
    {"E_b", BM(E_b), BI, EB},
    {"sigma_max", BM(sigma_max), BI, ST},
    {"tau_max", BM(tau_max), BI, ST},
    {"sigma_yield", BM(sigma_yield), BI, ST},
    {"alpha", BM(alpha), BI, 1e-3, 10},
    {"E_b_binder", BM(E_b), 1u << UHPC_BOND_BINDER, EB},
    {"E_b_itz", BM(E_b), 1u << UHPC_BOND_ITZ, EB},
    {"E_b_aggregate", BM(E_b), 1u << UHPC_BOND_AGGREGATE, EB},
    {"sigma_max_itz", BM(sigma_max), 1u << UHPC_BOND_ITZ, ST},
    {"tau_max_itz", BM(tau_max), 1u << UHPC_BOND_ITZ, ST},
    {"sigma_yield_itz", BM(sigma_yield), 1u << UHPC_BOND_ITZ, ST},
};
#undef EB
#undef ST
#undef BM
#undef BI
#define NPDEF (sizeof pdefs / sizeof pdefs[0])

int uhpc_calib_free_parse(const char *list, uhpc_calib_free *f)
{
    memset(f, 0, sizeof *f);
    char buf[512];
    snprintf(buf, sizeof buf, "%s", list);
    char *save = NULL;
    for (char *tok = strtok_r(buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        while (*tok == ' ')
            tok++;
        int q = -1;
        for (size_t a = 0; a < NPDEF; a++)
            if (!strcmp(tok, pdefs[a].name))
                q = (int)a;
        if (q < 0) {
            char known[512] = "";
            for (size_t a = 0; a < NPDEF; a++) {
                strncat(known, a ? ", " : "", sizeof known - strlen(known) - 1);
                strncat(known, pdefs[a].name, sizeof known - strlen(known) - 1);
            }
            return uhpc_error_set(UHPC_EINVAL, "--free: unknown parameter \"%s\" (known: %s)", tok,
                                  known);
        }
        for (int a = 0; a < f->n; a++)
            if (f->id[a] == q)
                return uhpc_error_set(UHPC_EINVAL, "--free: parameter \"%s\" given twice", tok);
        if (f->n >= UHPC_CALIB_MAXFREE)
            return uhpc_error_set(UHPC_EINVAL, "--free: at most %d parameters", UHPC_CALIB_MAXFREE);
        f->id[f->n++] = q;
    }
    if (!f->n)
        return uhpc_error_set(UHPC_EINVAL, "--free: no parameter given");
    return 0;
}

const char *uhpc_calib_free_name(const uhpc_calib_free *f, int k)
{
    return pdefs[f->id[k]].name;
}

static double *pfield(uhpc_bond_material *m, const pdef *d)
{
    return (double *)((char *)m + d->off);
}

/* value of free parameter k: that of the first bond type it sets */
double uhpc_calib_get(const uhpc_calib_free *f, int k, const uhpc_bond_material bm[3])
{
    const pdef *d = &pdefs[f->id[k]];
    for (int t = 0; t < UHPC_NBONDTYPES; t++)
        if (d->types & (1u << t))
            return *pfield((uhpc_bond_material *)&bm[t], d);
    return NAN;
}

void uhpc_calib_set(const uhpc_calib_free *f, int k, uhpc_bond_material bm[3], double v)
{
    const pdef *d = &pdefs[f->id[k]];
    for (int t = 0; t < UHPC_NBONDTYPES; t++)
        if (d->types & (1u << t)) {
            *pfield(&bm[t], d) = v;
            /* keep the law's constraint sigma_yield <= sigma_max when only one of them moves */
            if (d->off == offsetof(uhpc_bond_material, sigma_max) && bm[t].sigma_yield > v)
                bm[t].sigma_yield = v;
            if (d->off == offsetof(uhpc_bond_material, sigma_yield) && v > bm[t].sigma_max)
                bm[t].sigma_yield = bm[t].sigma_max;
        }
}

void uhpc_calib_bounds(const uhpc_calib_free *f, int k, double *lo, double *hi)
{
    *lo = pdefs[f->id[k]].lo;
    *hi = pdefs[f->id[k]].hi;
}

/* value and unit for messages: Pa parameters in GPa or MPa, ratios as they are */
static void fmt_param(char *b, size_t n, const pdef *d, double v)
{
    if (d->off == offsetof(uhpc_bond_material, E_b))
        snprintf(b, n, "%g GPa", v * 1e-9);
    else if (d->off == offsetof(uhpc_bond_material, alpha))
        snprintf(b, n, "%g", v);
    else
        snprintf(b, n, "%g MPa", v * 1e-6);
}

int uhpc_calib_check_start(const uhpc_calib_free *f, const uhpc_bond_material bm[3],
                           const char *where)
{
    for (int k = 0; k < f->n; k++) {
        const pdef *d = &pdefs[f->id[k]];
        double v = uhpc_calib_get(f, k, bm);
        if (!(v >= d->lo && v <= d->hi)) {
            char a[64], lo[64], hi[64];
            fmt_param(a, sizeof a, d, v);
            fmt_param(lo, sizeof lo, d, d->lo);
            fmt_param(hi, sizeof hi, d, d->hi);
            return uhpc_error_set(UHPC_ERANGE,
                                  "%s: starting value of free parameter %s = %s is outside its "
                                  "physical bounds [%s, %s]",
                                  where, d->name, a, lo, hi);
        }
    }
    return 0;
}

int uhpc_calib_check(const uhpc_calib_targets *t, const uhpc_calib_free *f, const char *path)
{
    int nt = 0;
    for (int a = 0; a < UHPC_NTGT; a++)
        nt += t->have[a];
    if (t->n_specimens < f->n)
        return uhpc_error_set(UHPC_EINVAL,
                              "%s: %d specimen%s behind the targets, fewer than the %d free "
                              "parameters: the fit would be underdetermined",
                              path, t->n_specimens, t->n_specimens == 1 ? "" : "s", f->n);
    if (nt < f->n)
        return uhpc_error_set(UHPC_EINVAL,
                              "%s: %d target quantit%s for %d free parameters: the fit would be "
                              "underdetermined",
                              path, nt, nt == 1 ? "y" : "ies", f->n);
    return 0;
}

/* ---------------------------------------------------------------- evaluations ---- */

typedef struct {
    const uhpc_calib_problem *pb;
    uhpc_calib_result *res;
    uhpc_bond_material base[3];
    int fail;
} fitctx;

/* The same materials to 1e-12 relative: log/exp round trips of the fit change the last bits,
 * which must not cost a new set of runs. */
static int bm_same(const uhpc_bond_material a[3], const uhpc_bond_material b[3])
{
    size_t o = offsetof(uhpc_bond_material, E_b);
    size_t n = (sizeof(uhpc_bond_material) - o) / sizeof(double);
    for (int t = 0; t < 3; t++) {
        if (strcmp(a[t].law, b[t].law))
            return 0;
        const double *x = (const double *)((const char *)&a[t] + o);
        const double *y = (const double *)((const char *)&b[t] + o);
        for (size_t i = 0; i < n; i++)
            if (x[i] != y[i] && !(fabs(x[i] - y[i]) <= 1e-12 * fabs(x[i])))
                return 0;
    }
    return 1;
}

/* Mean over the specimens of the static response with the bond materials bm. */
static int evaluate(const uhpc_calib_problem *pb, uhpc_calib_result *res,
                    const uhpc_bond_material bm[3], double out[UHPC_NTGT], double sd[UHPC_NTGT])
{
    /* cache: the same parameters give the same deterministic runs */
    for (int e = 0; e < res->n_evals; e++) {
        if (bm_same(res->evals[e].bm, bm)) {
            memcpy(out, res->evals[e].mean, sizeof(double) * UHPC_NTGT);
            if (sd)
                memcpy(sd, res->evals[e].sd, sizeof(double) * UHPC_NTGT);
            return 0;
        }
    }
    double v[UHPC_CALIB_MAXSPEC][UHPC_NTGT];
    for (int i = 0; i < pb->n_scenes; i++) {
        if (pb->eval) {
            if (pb->eval(pb->eval_ctx, i, bm, v[i]))
                return -1;
        } else {
            uhpc_scene *s = (uhpc_scene *)pb->scenes[i];
            uhpc_bond_material keep[3];
            memcpy(keep, s->bmat, sizeof keep);
            memcpy(s->bmat, bm, sizeof keep);
            uhpc_run_summary sum;
            int rc = uhpc_runner_static(pb->runner, s, &sum);
            memcpy(s->bmat, keep, sizeof keep);
            if (rc)
                return -1;
            v[i][UHPC_TGT_MODULUS] = sum.youngs_modulus_pa;
            v[i][UHPC_TGT_STRENGTH] = sum.strength_pa;
            v[i][UHPC_TGT_STRAIN] = sum.breakage_strain;
        }
        res->n_runs++;
    }
    if (res->n_evals == res->cap_evals) {
        int cap = res->cap_evals ? 2 * res->cap_evals : 32;
        void *p = realloc(res->evals, cap * sizeof *res->evals);
        if (!p)
            return uhpc_error_set(UHPC_ENOMEM, "calibrate: out of memory");
        res->evals = p;
        res->cap_evals = cap;
    }
    uhpc_calib_eval *ev = &res->evals[res->n_evals++];
    memset(ev, 0, sizeof *ev);
    memcpy(ev->bm, bm, sizeof ev->bm);
    for (int a = 0; a < UHPC_NTGT; a++) {
        double m = 0, q = 0;
        int n = 0;
        for (int i = 0; i < pb->n_scenes; i++)
            if (isfinite(v[i][a])) {
                m += v[i][a];
                n++;
            }
        m = n ? m / n : NAN;
        for (int i = 0; i < pb->n_scenes; i++)
            if (isfinite(v[i][a]))
                q += (v[i][a] - m) * (v[i][a] - m);
        ev->mean[a] = m;
        ev->sd[a] = n > 1 ? sqrt(q / (n - 1)) : NAN;
        out[a] = m;
        if (sd)
            sd[a] = ev->sd[a];
    }
    ev->cost = 0;
    for (int a = 0; a < UHPC_NTGT; a++)
        if (pb->targets.have[a]) {
            double r = (ev->mean[a] - pb->targets.mean[a]) / pb->targets.sd[a];
            ev->cost += isfinite(r) ? r * r : 1e30;
        }
    if (!pb->quiet)
        uhpc_note("calibrate: evaluation %d (%d runs so far): E %.4g GPa, strength %.4g MPa, "
                  "breakage strain %.4g %%, cost %.4g",
                  res->n_evals, res->n_runs, ev->mean[0] * 1e-9, ev->mean[1] * 1e-6,
                  ev->mean[2] * 100, ev->cost);
    return 0;
}

/* ---------------------------------------------------------------- linearisation ---- */

/* Mean DSM modulus and linearised strength over the specimens with the materials bm. */
static int dsm_eval(const uhpc_calib_problem *pb, const uhpc_bond_material bm[3], double *E,
                    double *S)
{
    double se = 0, ss = 0;
    int ns = 0;
    for (int i = 0; i < pb->n_scenes; i++) {
        uhpc_scene *s = (uhpc_scene *)pb->scenes[i];
        uhpc_bond_material keep[3];
        memcpy(keep, s->bmat, sizeof keep);
        memcpy(s->bmat, bm, sizeof keep);
        uhpc_dsm_opts o;
        uhpc_dsm_opts_default(&o);
        uhpc_dsm_result r;
        int rc = uhpc_dsm_solve(s, &o, &r);
        if (!rc) {
            se += r.modulus_pa;
            double st = uhpc_dsm_strength_limit(s, &r, pb->strength_fraction, pb->strength_limit);
            if (isfinite(st)) {
                ss += st;
                ns++;
            }
            uhpc_dsm_result_free(&r);
        }
        memcpy(s->bmat, keep, sizeof keep);
        if (rc)
            return -1;
    }
    *E = se / pb->n_scenes;
    *S = ns ? ss / ns : NAN;
    return 0;
}

static int linearize(const uhpc_calib_problem *pb, uhpc_calib_result *res, uhpc_bond_material bm[3])
{
    const uhpc_calib_free *f = &pb->free;
    const uhpc_calib_targets *t = &pb->targets;
    double E0, S0;
    if (dsm_eval(pb, bm, &E0, &S0))
        return -1;
    res->lin_modulus_before = E0;
    res->lin_strength_before = S0;
    res->n_dsm++;
    /* modulus: secant iteration on the stiffness parameters (E_b*) that are free; the network
     * modulus is linear in them without contacts and close to it with */
    int kE[UHPC_CALIB_MAXFREE], nE = 0;
    for (int k = 0; k < f->n; k++)
        if (!strncmp(uhpc_calib_free_name(f, k), "E_b", 3))
            kE[nE++] = k;
    if (t->have[UHPC_TGT_MODULUS] && nE) {
        double c0 = 1.0, e0 = E0, c1 = t->mean[UHPC_TGT_MODULUS] / E0, e1 = NAN;
        uhpc_bond_material b0[3];
        memcpy(b0, bm, sizeof b0);
        for (int it = 0; it < 8; it++) {
            uhpc_bond_material b1[3];
            memcpy(b1, b0, sizeof b1);
            for (int q = 0; q < nE; q++)
                uhpc_calib_set(f, kE[q], b1, uhpc_calib_get(f, kE[q], b0) * c1);
            double s1;
            if (dsm_eval(pb, b1, &e1, &s1))
                return -1;
            res->n_dsm++;
            if (fabs(e1 / t->mean[UHPC_TGT_MODULUS] - 1) < 1e-6 || e1 == e0)
                break;
            double c2 = c1 + (t->mean[UHPC_TGT_MODULUS] - e1) * (c1 - c0) / (e1 - e0);
            if (!(c2 > 0))
                c2 = 0.5 * c1;
            c0 = c1, e0 = e1, c1 = c2;
        }
        for (int q = 0; q < nE; q++)
            uhpc_calib_set(f, kE[q], bm, uhpc_calib_get(f, kE[q], b0) * c1);
    }
    /* strength: the bond stresses per unit macroscopic stress do not depend on the strengths,
     * so one solve gives the linearised strength for any scaling c of the free strength
     * parameters; c is found by bisection in log c (the fixed ones may cap it) */
    int kS[UHPC_CALIB_MAXFREE], nS = 0;
    for (int k = 0; k < f->n; k++) {
        const char *nm = uhpc_calib_free_name(f, k);
        if (!strncmp(nm, "sigma_", 6) || !strncmp(nm, "tau_", 4))
            kS[nS++] = k;
    }
    double E1, S1;
    if (dsm_eval(pb, bm, &E1, &S1))
        return -1;
    res->n_dsm++;
    if (t->have[UHPC_TGT_STRENGTH] && nS) {
        uhpc_dsm_result *dr = calloc(pb->n_scenes, sizeof *dr);
        if (!dr)
            return uhpc_error_set(UHPC_ENOMEM, "calibrate: out of memory");
        int rc = 0;
        for (int i = 0; i < pb->n_scenes && !rc; i++) {
            uhpc_scene *s = (uhpc_scene *)pb->scenes[i];
            uhpc_bond_material keep[3];
            memcpy(keep, s->bmat, sizeof keep);
            memcpy(s->bmat, bm, sizeof keep);
            uhpc_dsm_opts o;
            uhpc_dsm_opts_default(&o);
            rc = uhpc_dsm_solve(s, &o, &dr[i]);
            memcpy(s->bmat, keep, sizeof keep);
        }
        double lo = log(1e-2), hi = log(1e2), c = 0;
        for (int it = 0; !rc && it < 60; it++) {
            c = 0.5 * (lo + hi);
            uhpc_bond_material b1[3];
            memcpy(b1, bm, sizeof b1);
            for (int pass = 0; pass < 2; pass++) /* yield before max keeps yield <= max */
                for (int q = 0; q < nS; q++) {
                    int is_max = strstr(uhpc_calib_free_name(f, kS[q]), "_max") != NULL;
                    if (is_max == (pass == 1))
                        uhpc_calib_set(f, kS[q], b1, uhpc_calib_get(f, kS[q], bm) * exp(c));
                }
            double ss = 0;
            int ns = 0;
            for (int i = 0; i < pb->n_scenes; i++) {
                uhpc_scene *s = (uhpc_scene *)pb->scenes[i];
                uhpc_bond_material keep[3];
                memcpy(keep, s->bmat, sizeof keep);
                memcpy(s->bmat, b1, sizeof keep);
                double v =
                    uhpc_dsm_strength_limit(s, &dr[i], pb->strength_fraction, pb->strength_limit);
                memcpy(s->bmat, keep, sizeof keep);
                if (isfinite(v)) {
                    ss += v;
                    ns++;
                }
            }
            double Sc = ns ? ss / ns : INFINITY;
            if (Sc < t->mean[UHPC_TGT_STRENGTH])
                lo = c;
            else
                hi = c;
        }
        for (int i = 0; i < pb->n_scenes; i++)
            uhpc_dsm_result_free(&dr[i]);
        free(dr);
        if (rc)
            return -1;
        for (int pass = 0; pass < 2; pass++)
            for (int q = 0; q < nS; q++) {
                int is_max = strstr(uhpc_calib_free_name(f, kS[q]), "_max") != NULL;
                if (is_max == (pass == 1))
                    uhpc_calib_set(f, kS[q], bm, uhpc_calib_get(f, kS[q], bm) * exp(c));
            }
        res->lin_strength_scale = exp(c);
        if (dsm_eval(pb, bm, &E1, &S1))
            return -1;
        res->n_dsm++;
    }
    res->lin_modulus_after = E1;
    res->lin_strength_after = S1;
    return 0;
}

/* ---------------------------------------------------------------- refinement ---- */

const char *const uhpc_calib_status_names[UHPC_CALIB_NSTATUS] = {
    "small_step",  "small_gradient", "within_scatter", "max_iterations",
    "no_progress", "at_bound",       "solver_error",   "not_refined"};

static void warnf(uhpc_calib_result *res, int quiet, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static void warnf(uhpc_calib_result *res, int quiet, const char *fmt, ...)
{
    if (res->n_warn >= UHPC_CALIB_MAXWARN)
        return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(res->warn[res->n_warn], sizeof res->warn[0], fmt, ap);
    va_end(ap);
    if (!quiet)
        uhpc_note("calibrate: warning: %s", res->warn[res->n_warn]);
    res->n_warn++;
}

static double clampd(double v, double lo, double hi)
{
    return v < lo ? lo : v > hi ? hi : v;
}

/* The fit runs over x = log(theta); a parameter outside its bounds is evaluated on the bound
 * (the objective is flat beyond it, so the trust region turns back). */
static void apply_theta(const uhpc_calib_free *f, const double *x, const uhpc_bond_material base[3],
                        uhpc_bond_material bm[3])
{
    memcpy(bm, base, sizeof(uhpc_bond_material) * 3);
    for (int k = 0; k < f->n; k++) {
        const pdef *d = &pdefs[f->id[k]];
        uhpc_calib_set(f, k, bm, clampd(exp(x[k]), d->lo, d->hi));
    }
}

static int residuals(fitctx *c, const double *x, double *r)
{
    const uhpc_calib_problem *pb = c->pb;
    uhpc_bond_material bm[3];
    apply_theta(&pb->free, x, c->base, bm);
    double out[UHPC_NTGT];
    if (c->fail || uhpc_interrupted() || evaluate(pb, c->res, bm, out, NULL)) {
        c->fail = 1;
        return -1;
    }
    int q = 0;
    for (int a = 0; a < UHPC_NTGT; a++)
        if (pb->targets.have[a]) {
            double v = (out[a] - pb->targets.mean[a]) / pb->targets.sd[a];
            r[q++] = isfinite(v) ? v : 1e6;
        }
    return 0;
}

static double fd_step(const uhpc_calib_problem *pb)
{
    return pb->fd_step > 0 ? pb->fd_step : 0.04;
}

/* Forward differences with the relative step h on the parameter itself: theta_k -> theta_k
 * (1 + h), i.e. log(1 + h) in x (backward, theta_k / (1 + h), on the upper bound). GSL's own
 * difference scales its step by |x_k|, which in log-parameters is a factor e^(h |log theta|)
 * (2.6 for E_b = 30 GPa at h = 0.04), far from the documented step. */
static int jacobian(fitctx *c, const double *x, const double *r0, double J[][UHPC_CALIB_MAXFREE])
{
    const uhpc_calib_problem *pb = c->pb;
    double h = log1p(fd_step(pb)), xp[UHPC_CALIB_MAXFREE], r1[UHPC_NTGT];
    int nres = 0;
    for (int a = 0; a < UHPC_NTGT; a++)
        nres += pb->targets.have[a];
    for (int k = 0; k < pb->free.n; k++) {
        memcpy(xp, x, sizeof(double) * pb->free.n);
        const pdef *d = &pdefs[pb->free.id[k]];
        double dx = exp(x[k] + h) > d->hi ? -h : h;
        xp[k] = x[k] + dx;
        if (residuals(c, xp, r1))
            return -1;
        for (int q = 0; q < nres; q++)
            J[q][k] = (r1[q] - r0[q]) / dx;
    }
    return 0;
}

static int resid_f(const gsl_vector *x, void *data, gsl_vector *fv)
{
    fitctx *c = data;
    double xv[UHPC_CALIB_MAXFREE], r[UHPC_NTGT];
    for (size_t k = 0; k < x->size; k++)
        xv[k] = gsl_vector_get(x, k);
    if (residuals(c, xv, r))
        return GSL_EBADFUNC;
    for (size_t q = 0; q < fv->size; q++)
        gsl_vector_set(fv, q, r[q]);
    return GSL_SUCCESS;
}

static int resid_df(const gsl_vector *x, void *data, gsl_matrix *Jm)
{
    fitctx *c = data;
    double xv[UHPC_CALIB_MAXFREE], r[UHPC_NTGT], J[UHPC_NTGT][UHPC_CALIB_MAXFREE];
    for (size_t k = 0; k < x->size; k++)
        xv[k] = gsl_vector_get(x, k);
    if (residuals(c, xv, r) || jacobian(c, xv, r, J))
        return GSL_EBADFUNC;
    for (size_t q = 0; q < Jm->size1; q++)
        for (size_t k = 0; k < Jm->size2; k++)
            gsl_matrix_set(Jm, q, k, J[q][k]);
    return GSL_SUCCESS;
}

/* cov into se (delta method: se(theta) = theta se(log theta)) and correlations */
static void cov_out(int p, const gsl_matrix *C, const double *theta, double *se_log, double *se,
                    double corr[][UHPC_CALIB_MAXFREE])
{
    for (int k = 0; k < p; k++) {
        se_log[k] = sqrt(gsl_matrix_get(C, k, k));
        se[k] = theta[k] * se_log[k];
    }
    for (int k = 0; k < p; k++)
        for (int l = 0; l < p; l++)
            corr[k][l] = gsl_matrix_get(C, k, l) / (se_log[k] * se_log[l]);
}

/* Standard errors at the solution from the Jacobian (see uhpc_calib_result). */
static int statistics(fitctx *c, uhpc_calib_result *res, const double *x)
{
    const uhpc_calib_problem *pb = c->pb;
    int p = pb->free.n, n = res->n_residuals;
    double r0[UHPC_NTGT], theta[UHPC_CALIB_MAXFREE];
    if (residuals(c, x, r0) || jacobian(c, x, r0, res->jac))
        return -1;
    for (int k = 0; k < p; k++)
        theta[k] = exp(x[k]);
    res->rss = 0;
    for (int q = 0; q < n; q++)
        res->rss += r0[q] * r0[q];
    res->residual_variance = res->dof > 0 ? res->rss / res->dof : NAN;
    /* variances in residual units: the simulated mean over n_scenes specimens has variance
     * sd_sim^2 / n_scenes (unknown with one specimen: 0), the measured mean sd^2 / n_specimens */
    double vseed[UHPC_NTGT] = {0}, vtgt[UHPC_NTGT];
    int q = 0;
    for (int a = 0; a < UHPC_NTGT; a++)
        if (pb->targets.have[a]) {
            double sdm = res->sd_after[a] / pb->targets.sd[a];
            vseed[q] = pb->n_scenes > 1 && isfinite(sdm) ? sdm * sdm / pb->n_scenes : 0;
            vtgt[q] = 1.0 / pb->targets.n_specimens;
            q++;
        }
    gsl_matrix *A = gsl_matrix_calloc(p, p), *B = gsl_matrix_calloc(p, n),
               *C = gsl_matrix_calloc(p, p);
    if (!A || !B || !C) {
        gsl_matrix_free(A), gsl_matrix_free(B), gsl_matrix_free(C);
        return uhpc_error_set(UHPC_ENOMEM, "calibrate: out of memory");
    }
    for (int k = 0; k < p; k++)
        for (int l = 0; l < p; l++) {
            double v = 0;
            for (int i = 0; i < n; i++)
                v += res->jac[i][k] * res->jac[i][l];
            gsl_matrix_set(A, k, l, v);
        }
    double rcond = 0;
    gsl_vector *wk = gsl_vector_alloc(3 * p);
    int ok = wk && gsl_linalg_cholesky_decomp1(A) == GSL_SUCCESS &&
             gsl_linalg_cholesky_rcond(A, &rcond, wk) == GSL_SUCCESS && rcond > 1e-12 &&
             gsl_linalg_cholesky_invert(A) == GSL_SUCCESS;
    if (wk)
        gsl_vector_free(wk);
    if (!ok) {
        snprintf(res->se_note, sizeof res->se_note,
                 "J'J is singular at the solution (reciprocal condition %.2g): the targets do "
                 "not determine the free parameters separately",
                 rcond);
        warnf(res, pb->quiet, "%s; no standard errors", res->se_note);
    } else {
        /* B = (J'J)^-1 J' */
        for (int k = 0; k < p; k++)
            for (int i = 0; i < n; i++) {
                double v = 0;
                for (int l = 0; l < p; l++)
                    v += gsl_matrix_get(A, k, l) * res->jac[i][l];
                gsl_matrix_set(B, k, i, v);
            }
        /* propagated: B diag(vtgt + vseed) B' */
        for (int pass = 0; pass < 2; pass++) {
            if (pass == 1 && res->dof <= 0)
                break;
            for (int k = 0; k < p; k++)
                for (int l = 0; l < p; l++) {
                    double v = pass ? res->residual_variance * gsl_matrix_get(A, k, l) : 0;
                    for (int i = 0; i < n; i++)
                        v += gsl_matrix_get(B, k, i) * gsl_matrix_get(B, l, i) *
                             ((pass ? 0 : vtgt[i]) + vseed[i]);
                    gsl_matrix_set(C, k, l, v);
                }
            if (pass == 0) {
                cov_out(p, C, theta, res->se_targets_log, res->se_targets, res->corr_targets);
                res->have_se_targets = 1;
            } else {
                cov_out(p, C, theta, res->se_log, res->se, res->corr);
                res->have_se = 1;
            }
        }
        if (res->dof <= 0)
            snprintf(res->se_note, sizeof res->se_note,
                     "%d targets for %d free parameters: an exact fit, no residual variance and "
                     "no standard errors from it (se_from_targets propagates the targets' sd)",
                     n, p);
    }
    gsl_matrix_free(A), gsl_matrix_free(B), gsl_matrix_free(C);
    return 0;
}

int uhpc_calibrate(const uhpc_calib_problem *pb, uhpc_calib_result *res)
{
    memset(res, 0, sizeof *res);
    const uhpc_calib_free *f = &pb->free;
    if (pb->n_scenes < 1 || pb->n_scenes > UHPC_CALIB_MAXSPEC)
        return uhpc_error_set(UHPC_EINVAL, "calibrate: 1..%d specimens, got %d", UHPC_CALIB_MAXSPEC,
                              pb->n_scenes);
    memcpy(res->bm_before, pb->scenes[0]->bmat, sizeof res->bm_before);
    if (uhpc_calib_check_start(f, res->bm_before, "calibrate"))
        return -1;
    size_t nres = 0;
    for (int a = 0; a < UHPC_NTGT; a++)
        nres += pb->targets.have[a];
    res->n_residuals = (int)nres;
    res->dof = (int)nres - f->n;
    res->fd_step = fd_step(pb);
    res->status = UHPC_CALIB_NOT_REFINED;
    snprintf(res->reason, sizeof res->reason, "no refinement (max_iter = 0)");
    if (res->dof == 0)
        warnf(res, pb->quiet,
              "%zu targets for %d free parameters: zero degrees of freedom, an exact fit that "
              "cannot show misfit; no standard errors from the residuals",
              nres, f->n);
    /* before: the materials as given */
    if (evaluate(pb, res, res->bm_before, res->sim_before, res->sd_before))
        return -1;
    /* 1. linearisation */
    memcpy(res->bm_initial, res->bm_before, sizeof res->bm_initial);
    if (pb->linearize) {
        if (linearize(pb, res, res->bm_initial))
            return -1;
        for (int k = 0; k < f->n; k++) {
            const pdef *d = &pdefs[f->id[k]];
            double v = uhpc_calib_get(f, k, res->bm_initial);
            if (!(v >= d->lo && v <= d->hi)) {
                char a[64], b[64];
                fmt_param(a, sizeof a, d, v);
                fmt_param(b, sizeof b, d, clampd(v, d->lo, d->hi));
                warnf(res, pb->quiet,
                      "the linearisation gives %s = %s, outside its physical bounds: clamped to "
                      "%s",
                      d->name, a, b);
                uhpc_calib_set(f, k, res->bm_initial, clampd(v, d->lo, d->hi));
            }
        }
        if (evaluate(pb, res, res->bm_initial, res->sim_initial, res->sd_initial))
            return -1;
    } else {
        memcpy(res->sim_initial, res->sim_before, sizeof res->sim_initial);
        memcpy(res->sd_initial, res->sd_before, sizeof res->sd_initial);
    }
    /* 2. refinement over real runs */
    fitctx c = {pb, res, {{{0}}}, 0};
    memcpy(c.base, res->bm_initial, sizeof c.base);
    int rc = 0;
    if (pb->max_iter > 0) {
        gsl_multifit_nlinear_parameters fp = gsl_multifit_nlinear_default_parameters();
        gsl_multifit_nlinear_fdf fdf = {resid_f, resid_df, NULL, nres, (size_t)f->n, &c, 0, 0, 0};
        gsl_multifit_nlinear_workspace *w =
            gsl_multifit_nlinear_alloc(gsl_multifit_nlinear_trust, &fp, nres, f->n);
        gsl_vector *x0 = gsl_vector_alloc(f->n);
        if (!w || !x0) {
            if (w)
                gsl_multifit_nlinear_free(w);
            if (x0)
                gsl_vector_free(x0);
            return uhpc_error_set(UHPC_ENOMEM, "calibrate: out of memory");
        }
        for (int k = 0; k < f->n; k++)
            gsl_vector_set(x0, k, log(uhpc_calib_get(f, k, res->bm_initial)));
        gsl_set_error_handler_off();
        int st = gsl_multifit_nlinear_init(x0, &fdf, w);
        if (st != GSL_SUCCESS) {
            res->status = UHPC_CALIB_SOLVER_ERROR;
            snprintf(res->reason, sizeof res->reason, "GSL init failed: %s", gsl_strerror(st));
        } else {
            res->status = UHPC_CALIB_MAX_ITER;
            snprintf(res->reason, sizeof res->reason,
                     "not converged: %d iterations (--max-iter) without meeting the step, "
                     "gradient or scatter test",
                     pb->max_iter);
            int info = 0;
            for (int it = 0; it < pb->max_iter && !c.fail; it++) {
                st = gsl_multifit_nlinear_iterate(w);
                res->iterations = it + 1;
                if (st != GSL_SUCCESS && st != GSL_ENOPROG) {
                    res->status = UHPC_CALIB_SOLVER_ERROR;
                    snprintf(res->reason, sizeof res->reason, "GSL iteration failed: %s",
                             gsl_strerror(st));
                    break;
                }
                if (gsl_multifit_nlinear_test(1e-3, 1e-4, 0.0, &info, w) == GSL_SUCCESS) {
                    res->status = info == 1 ? UHPC_CALIB_SMALL_STEP : UHPC_CALIB_SMALL_GRADIENT;
                    snprintf(res->reason, sizeof res->reason,
                             info == 1 ? "converged: relative step below 1e-3"
                                       : "converged: scaled gradient below 1e-4");
                    break;
                }
                /* a cost below 0.25 sd^2 per target is within the measurement scatter */
                double cost = 0;
                gsl_blas_ddot(gsl_multifit_nlinear_residual(w), gsl_multifit_nlinear_residual(w),
                              &cost);
                if (cost < 0.25 * (double)nres) {
                    res->status = UHPC_CALIB_WITHIN_SCATTER;
                    snprintf(res->reason, sizeof res->reason,
                             "converged: cost %.3g below 0.25 per target (within a quarter sd "
                             "of every target)",
                             cost);
                    break;
                }
                if (st == GSL_ENOPROG && it == pb->max_iter - 1) {
                    res->status = UHPC_CALIB_NO_PROGRESS;
                    snprintf(res->reason, sizeof res->reason,
                             "not converged: the last trust-region step found no lower cost");
                }
            }
        }
        gsl_multifit_nlinear_free(w);
        gsl_vector_free(x0);
        if (c.fail)
            rc = -1;
    }
    if (rc)
        return -1;
    /* after: the best parameters of every evaluation (the trust-region path may end on a
     * rejected step) */
    int best = 0;
    for (int e = 1; e < res->n_evals; e++)
        if (res->evals[e].cost < res->evals[best].cost)
            best = e;
    memcpy(res->bm_after, res->evals[best].bm, sizeof res->bm_after);
    memcpy(res->sim_after, res->evals[best].mean, sizeof res->sim_after);
    memcpy(res->sd_after, res->evals[best].sd, sizeof res->sd_after);
    res->cost_before = res->evals[0].cost;
    res->cost_after = res->evals[best].cost;
    for (int k = 0; k < f->n; k++) {
        const pdef *d = &pdefs[f->id[k]];
        double v = uhpc_calib_get(f, k, res->bm_after);
        if (v <= d->lo * (1 + 1e-12) || v >= d->hi * (1 - 1e-12)) {
            char a[64];
            fmt_param(a, sizeof a, d, v);
            res->status = UHPC_CALIB_AT_BOUND;
            snprintf(res->reason, sizeof res->reason,
                     "not converged: %s ended on its physical bound %s (the targets want a value "
                     "beyond it)",
                     d->name, a);
            warnf(res, pb->quiet, "%s", res->reason);
        }
    }
    res->converged = res->status <= UHPC_CALIB_WITHIN_SCATTER;
    if (pb->max_iter > 0 && res->status != UHPC_CALIB_AT_BOUND &&
        res->status != UHPC_CALIB_SOLVER_ERROR) {
        /* x of the best evaluation: the parameters as the fit set them (the others come from
         * c.base, so apply_theta(x) reproduces bm_after and the cache serves the runs) */
        double x[UHPC_CALIB_MAXFREE];
        for (int k = 0; k < f->n; k++)
            x[k] = log(uhpc_calib_get(f, k, res->bm_after));
        if (statistics(&c, res, x))
            return -1;
    } else if (!res->se_note[0]) {
        snprintf(res->se_note, sizeof res->se_note, "no standard errors: %s", res->reason);
    }
    if (!res->converged && res->status != UHPC_CALIB_AT_BOUND &&
        res->status != UHPC_CALIB_NOT_REFINED)
        warnf(res, pb->quiet, "%s", res->reason);
    return 0;
}

void uhpc_calib_result_free(uhpc_calib_result *r)
{
    free(r->evals);
    r->evals = NULL;
}
