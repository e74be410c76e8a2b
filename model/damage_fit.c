/* damage-map fit: from measured (clinker ratio, cycles to failure) pairs to the affine mapping
 * clinker -> delta (paper Section 6: more unhydrated clinker, smaller induced damage, longer
 * life). For each specimen the damaging factor that reproduces its lifetime is found by fatigue
 * simulations, bracketing and bisection in log10 N; the (x, delta) pairs then give the mapping
 * and its covariance (uhpc_damage_mapping_fit). Lifetimes of one specimen class (material and
 * load levels) at one delta are the same simulation, so evaluations are cached per class. */
#include "uhpc/core.h"
#include "uhpc/model.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    double delta, logN;
    int runout;
} lifept;

typedef struct {
    lifept *p;
    int n, cap;
} lifecache;

static int life_eval(const uhpc_damage_fit_problem *pb, lifecache *cache, int cls, double delta,
                     double *logN, int *runout, int *nsim)
{
    lifecache *c = &cache[cls];
    for (int k = 0; k < c->n; k++)
        if (c->p[k].delta == delta) {
            *logN = c->p[k].logN;
            *runout = c->p[k].runout;
            return 0;
        }
    if (pb->life(pb->life_ctx, cls, delta, logN, runout))
        return -1;
    (*nsim)++;
    if (c->n == c->cap) {
        int cap = c->cap ? 2 * c->cap : 16;
        void *q = realloc(c->p, cap * sizeof *c->p);
        if (!q)
            return uhpc_error_set(UHPC_ENOMEM, "damage-map fit: out of memory");
        c->p = q;
        c->cap = cap;
    }
    c->p[c->n++] = (lifept){delta, *logN, *runout};
    if (!pb->quiet)
        uhpc_note("damage-map fit: class %d, delta %.4g -> %s%.4g cycles", cls, delta,
                  *runout ? ">" : "", pow(10, *logN));
    return 0;
}

int uhpc_damage_fit(const uhpc_damage_fit_problem *pb, uhpc_damage_fit_result *res)
{
    memset(res, 0, sizeof *res);
    const int n = pb->n;
    if (n < 2)
        return uhpc_error_set(UHPC_EINVAL,
                              "damage-map fit: %d specimen%s, need at least 2 for the 2 mapping "
                              "parameters",
                              n, n == 1 ? "" : "s");
    if (!(pb->delta_lo > 0 && pb->delta_hi > pb->delta_lo))
        return uhpc_error_set(UHPC_ERANGE, "damage-map fit: delta range [%g, %g] is empty",
                              pb->delta_lo, pb->delta_hi);
    lifecache *cache = calloc(pb->n_classes, sizeof *cache);
    res->spec = calloc(n, sizeof *res->spec);
    double *x = malloc(n * sizeof *x), *d = malloc(n * sizeof *d);
    int rc = 0;
    if (!cache || !res->spec || !x || !d) {
        rc = uhpc_error_set(UHPC_ENOMEM, "damage-map fit: out of memory");
        goto out;
    }
    const double tolN = pb->tol_log10N > 0 ? pb->tol_log10N : 0.01;
    const double tolD = pb->tol_delta > 0 ? pb->tol_delta : 0.01;
    int used = 0;
    for (int i = 0; i < n && !rc; i++) {
        uhpc_damage_fit_spec *sr = &res->spec[i];
        int cls = pb->cls[i];
        double target = log10(pb->cycles[i]);
        sr->x = pb->x[i];
        sr->log10N_measured = target;
        double a = pb->delta_lo, b = pb->delta_hi, fa, fb;
        int ra, rb;
        if (life_eval(pb, cache, cls, a, &fa, &ra, &res->n_sim) ||
            life_eval(pb, cache, cls, b, &fb, &rb, &res->n_sim)) {
            rc = -1;
            break;
        }
        if (pb->runout && pb->runout[i]) {
            /* a runout only bounds delta from below: not a point for the fit */
            sr->status = UHPC_DFIT_RUNOUT;
            sr->delta = NAN;
            continue;
        }
        /* the life grows with delta (smaller damage per event, Eq. 7): bracket check */
        if (target <= fa) {
            sr->status = UHPC_DFIT_BELOW;
            sr->delta = a;
            sr->log10N_sim = fa;
            continue;
        }
        if (target >= fb && !rb) {
            sr->status = UHPC_DFIT_ABOVE;
            sr->delta = b;
            sr->log10N_sim = fb;
            continue;
        }
        /* bisection on delta; a runout end counts as "too long" */
        int it = 0;
        while (b - a > tolD && it++ < 60) {
            double m = 0.5 * (a + b), fm;
            int rm;
            if (life_eval(pb, cache, cls, m, &fm, &rm, &res->n_sim)) {
                rc = -1;
                break;
            }
            if (!rm && fabs(fm - target) < tolN) {
                a = b = m;
                fa = fb = fm;
                rb = 0;
                break;
            }
            if (rm || fm > target)
                b = m, fb = fm, rb = rm;
            else
                a = m, fa = fm;
        }
        if (rc)
            break;
        /* linear interpolation of log N between the bracket ends (N is an integer count, so
         * the life is a step function of delta; the interpolation picks the middle of the
         * step that contains the measured value) */
        double dl = a;
        if (b > a && !rb && fb > fa)
            dl = a + (b - a) * (target - fa) / (fb - fa);
        else if (b > a)
            dl = 0.5 * (a + b);
        sr->delta = dl;
        sr->delta_lo = a;
        sr->delta_hi = b;
        sr->log10N_sim = fa + (fb - fa) * (b > a ? (dl - a) / (b - a) : 0);
        sr->status = UHPC_DFIT_OK;
        x[used] = pb->x[i];
        d[used] = dl;
        used++;
    }
    if (!rc) {
        res->n_used = used;
        if (used < 2)
            rc = uhpc_error_set(UHPC_EINVAL,
                                "damage-map fit: only %d specimen%s inside the simulated life "
                                "range (delta %g..%g); need 2 (see the per-specimen status)",
                                used, used == 1 ? "" : "s", pb->delta_lo, pb->delta_hi);
    }
    if (!rc) {
        res->mapping = pb->start;
        rc = uhpc_damage_mapping_fit(x, d, NULL, used, &res->mapping);
        if (!rc && res->mapping.k < 0) {
            /* Section 6 makes the mapping non-decreasing; a negative slope is reported, the
             * saved mapping clamps it to 0 (the mapping file refuses k < 0) */
            res->slope_negative = 1;
        }
        double ss = 0;
        for (int i = 0; i < used; i++) {
            double r = d[i] - (res->mapping.delta0 + res->mapping.k * (x[i] - res->mapping.x_ref));
            ss += r * r;
        }
        res->rmse_delta = sqrt(ss / used);
    }
out:
    if (cache) {
        for (int c = 0; c < pb->n_classes; c++)
            free(cache[c].p);
        free(cache);
    }
    free(x);
    free(d);
    if (rc) {
        free(res->spec);
        res->spec = NULL;
    }
    return rc;
}

void uhpc_damage_fit_result_free(uhpc_damage_fit_result *r)
{
    free(r->spec);
    r->spec = NULL;
}

/* ---------------------------------------------------------------- real life function ---- */

int uhpc_life_runs(void *ctx, int cls, double delta, double *log10N, int *runout)
{
    uhpc_life_runs_ctx *c = ctx;
    const uhpc_life_class *lc = &c->classes[cls];
    double sum = 0;
    int ro = 0;
    for (int k = 0; k < lc->n_scenes; k++) {
        uhpc_scene *s = lc->scenes[k];
        /* the reference strength: the static strength of this specimen (Section 6: "80% and
         * 5% of the static strength of each simulated cylinder"), once per specimen */
        if (!(lc->ref_strength[k] > 0)) {
            uhpc_run_summary st;
            if (uhpc_runner_static(c->runner, s, &st))
                return -1;
            if (!(st.strength_pa > 0))
                return uhpc_error_set(UHPC_EINTERNAL, "static run of a specimen gave no strength");
            ((uhpc_life_class *)lc)->ref_strength[k] = st.strength_pa;
        }
        double *dn = malloc(s->nb * sizeof *dn), *ds = malloc(s->nb * sizeof *ds);
        if (!dn || !ds) {
            free(dn);
            free(ds);
            return uhpc_error_set(UHPC_ENOMEM, "out of memory");
        }
        memcpy(dn, s->delta_n, s->nb * sizeof *dn);
        memcpy(ds, s->delta_s, s->nb * sizeof *ds);
        for (size_t b = 0; b < s->nb; b++)
            if (s->btype[b] != UHPC_BOND_AGGREGATE) /* aggregate bonds are elastic (Table 4) */
                s->delta_n[b] = s->delta_s[b] = delta;
        uhpc_run_summary f;
        int rc =
            uhpc_runner_fatigue(c->runner, s, lc->ref_strength[k], lc->s_upper, lc->s_lower, &f);
        memcpy(s->delta_n, dn, s->nb * sizeof *dn);
        memcpy(s->delta_s, ds, s->nb * sizeof *ds);
        free(dn);
        free(ds);
        if (rc)
            return -1;
        long long N = f.cycles_to_failure > 0 ? f.cycles_to_failure : f.cycles_done;
        if (f.cycles_to_failure < 0)
            ro = 1;
        sum += log10((double)(N > 0 ? N : 1));
    }
    *log10N = sum / lc->n_scenes;
    *runout = ro;
    return 0;
}
