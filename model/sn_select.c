/* Forward selection of missing terms in the censored S-N regression (include/uhpc/stats.h), the
 * residual analysis of `uhpc loop` (docs/loop.md, "Statistics").
 *
 * Candidates, rebuilt every round from the frame's columns and the current model:
 *   numeric column x:   x (pooled); x@material=m for every material m (an effect within one
 *                       material); x:s_max (with x when x is not yet in the model: the
 *                       interaction is not tested without its main effect); hinge(x, c) with the
 *                       threshold c profiled (maximum likelihood between the 0.2 and 0.8
 *                       quantiles; c counts as a parameter);
 *   categorical g:      g (treatment contrasts); g:s_max with g;
 *   material itself when not declared; s_max: s_max@material=m and hinge(s_max, c).
 * Test: likelihood ratio against the current model in its small-sample F form (df = added
 * coefficients, + 1 for a fitted threshold), weighted Holm step-down over the round's candidates.
 * Weights: every column carries the same weight; half of it is on its pooled term, half shared
 * by its structured forms. Why: a column offers up to four structured forms and one pooled term;
 * unweighted, the simplest and most common effect (pooled, linear) paid for every form tried,
 * and a factor column with two forms was favoured over a numeric one with six.
 * Level: round r is tested at alpha 2^-r (uhpc_sn_round_alpha): the levels sum to less than
 * alpha, so alpha bounds the chance of adding any term without effect over the whole selection.
 * Why: at alpha in every round, a term without effect entered after the true one, or instead of
 * it, in 55 of 1600 one-effect blind runs (docs/loop.md).
 * Two at once (pair_search): when no single candidate is accepted, pairs of main effects are
 * tested jointly at the next round's level (masking by correlated covariates).
 * Accepted: of the candidates with Holm p below the round's level and effect size >=
 * min_effect, the one with the smallest p. Effect size: the standard deviation over the specimens
 * of the change in fitted log10 N that the candidate brings (refit with it minus the current fit).
 * Why a minimum: with many specimens a term can be significant and still move lives by a few
 * percent, which no fatigue test series resolves (its scatter is 0.1 to 0.5 log10 cycles); 0.05
 * log10 cycles (a factor 1.12 in life) is the default. */
#include "uhpc/core.h"
#include "uhpc/model.h"
#include "uhpc/stats.h"

#include <gsl/gsl_cdf.h>
#include <gsl/gsl_sort.h>
#include <gsl/gsl_statistics_double.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define MAXCAND 512
#define UHPC_SN_MAXNODE 256

void uhpc_sn_select_opts_default(uhpc_sn_select_opts *o)
{
    o->alpha = 0.05;
    o->min_effect = 0.05;
    o->max_terms = 6;
    o->pairs = 1;
    o->hinge_grid = 0; /* 0: profiled (every data value, then golden section) */
    o->material = "material";
    o->s_max = "s_max";
}

double uhpc_sn_round_alpha(double alpha, int round)
{
    return ldexp(alpha, -round);
}

void uhpc_sn_select_free(uhpc_sn_select_result *r)
{
    free(r->last);
    memset(r, 0, sizeof *r);
}

static int same_term(const uhpc_sn_term *a, const uhpc_sn_term *b)
{
    if (a->kind != b->kind || a->a != b->a)
        return 0;
    switch (a->kind) {
    case UHPC_SN_INTER:
        return a->b == b->b;
    case UHPC_SN_WITHIN:
        return a->b == b->b && a->level == b->level;
    case UHPC_SN_HINGE:
        return 1; /* one threshold per column */
    default:
        return 1;
    }
}

static int has_term(const uhpc_sn_term *t, int nt, const uhpc_sn_term *q)
{
    for (int k = 0; k < nt; k++)
        if (same_term(&t[k], q))
            return 1;
    /* a:b and b:a are one term */
    if (q->kind == UHPC_SN_INTER) {
        uhpc_sn_term r = *q;
        r.a = q->b;
        r.b = q->a;
        for (int k = 0; k < nt; k++)
            if (same_term(&t[k], &r))
                return 1;
    }
    return 0;
}

typedef struct {
    const uhpc_sn_frame *f;
    const double *offset;
    const uhpc_sn_term *cur;
    int ncur;
    const uhpc_sn_fit *fit0;
} ctx;

/* fit current + candidate terms; fills the candidate's statistics; 0 = tested, 1 = not
 * identifiable on these data */
static int try_cand(const ctx *c, uhpc_sn_cand *cd, int extra_df, uhpc_sn_fit *fit)
{
    uhpc_sn_term t[UHPC_SN_MAXTERM + 2];
    if (c->ncur + cd->nterm > UHPC_SN_MAXTERM)
        return 1;
    if (c->ncur)
        memcpy(t, c->cur, c->ncur * sizeof *t);
    memcpy(t + c->ncur, cd->term, cd->nterm * sizeof *t);
    int nt = c->ncur + cd->nterm;
    if (uhpc_sn_fit_terms(c->f, t, nt, NULL, c->offset, fit) || !fit->converged) {
        uhpc_error_clear();
        return 1;
    }
    cd->df = fit->p - c->fit0->p + extra_df;
    cd->lr = 2 * (fit->loglik - c->fit0->loglik);
    int nf = fit->n - fit->n_cens, p1 = fit->p + extra_df;
    /* at least three failures beyond the parameters: the test needs residual degrees of freedom */
    if (nf - p1 - 1 < 3)
        return 1;
    cd->p_raw = uhpc_sn_lr_p_small(c->fit0->loglik, fit->loglik, cd->df, nf, p1 + 1);
    /* effect size: standard deviation over the specimens of the change in fitted log10 N
     * (with the candidate minus without: invariant to centring and to the parameterisation);
     * estimate: the candidate's largest-|z| coefficient */
    double *X;
    int p;
    if (uhpc_sn_design(c->f, t, nt, &X, &p, NULL, NULL)) {
        uhpc_error_clear();
        return 1;
    }
    double s1 = 0, s2 = 0;
    int p0 = c->fit0->p;
    for (int i = 0; i < c->f->n; i++) {
        double d = 0;
        for (int j = 0; j < p; j++)
            d += X[(size_t)i * p + j] * (fit->beta[j] - (j < p0 ? c->fit0->beta[j] : 0));
        s1 += d;
        s2 += d * d;
    }
    free(X);
    double m1 = s1 / c->f->n;
    cd->effect = sqrt(fmax(0, s2 / c->f->n - m1 * m1));
    int jb = fit->p - 1;
    for (int j = c->fit0->p; j < fit->p; j++)
        if (fabs(fit->beta[j] / fit->se[j]) > fabs(fit->beta[jb] / fit->se[jb]))
            jb = j;
    double zc = gsl_cdf_ugaussian_Pinv(0.975);
    cd->estimate = fit->beta[jb];
    cd->se = fit->se[jb];
    cd->ci_lo = cd->estimate - zc * cd->se;
    cd->ci_hi = cd->estimate + zc * cd->se;
    return 0;
}

static void add_cand(uhpc_sn_cand *list, int *n, const uhpc_sn_frame *f, const char *column,
                     const uhpc_sn_term *a, const uhpc_sn_term *b)
{
    if (*n >= MAXCAND)
        return;
    uhpc_sn_cand *c = &list[(*n)++];
    memset(c, 0, sizeof *c);
    c->term[0] = *a;
    c->nterm = 1;
    if (b)
        c->term[c->nterm++] = *b;
    snprintf(c->column, sizeof c->column, "%s", column);
    uhpc_sn_term_name(f, &c->term[c->nterm - 1], c->name, sizeof c->name);
    if (c->nterm == 2) {
        char n0[128];
        uhpc_sn_term_name(f, &c->term[0], n0, sizeof n0);
        char full[300];
        snprintf(full, sizeof full, "%s + %s", n0, c->name);
        snprintf(c->name, sizeof c->name, "%.127s", full);
    }
}

/* one hinge at the threshold in h, tested with the threshold counted as a parameter */
static int hinge_try(const ctx *c, const uhpc_sn_frame *f, const char *column,
                     const uhpc_sn_term *h, uhpc_sn_cand *cd, uhpc_sn_fit *fit)
{
    int nn = 0;
    add_cand(cd, &nn, f, column, h, NULL);
    return try_cand(c, cd, 1, fit);
}

/* the column's pooled linear term (or a factor's main effect) */
static int is_pooled(const uhpc_sn_cand *c)
{
    return c->nterm == 1 && c->term[0].kind == UHPC_SN_MAIN;
}

/* one round: candidates tested against the current model, Holm-corrected */
static int round_test(const ctx *c, const uhpc_sn_select_opts *o, uhpc_sn_cand *list, int *nout,
                      double alpha_r)
{
    const uhpc_sn_frame *f = c->f;
    int n = 0;
    int cs = o->s_max ? uhpc_sn_frame_col(f, o->s_max) : -1;
    int cm = o->material ? uhpc_sn_frame_col(f, o->material) : -1;
    if (cs >= 0 && f->col[cs].categorical)
        cs = -1;
    if (cm >= 0 && (!f->col[cm].categorical || f->col[cm].nlev < 2))
        cm = -1;
    uhpc_sn_fit *fit = malloc(sizeof *fit), *best = malloc(sizeof *best);
    double *v = malloc(f->n * sizeof *v);
    if (!fit || !best || !v) {
        free(fit);
        free(best);
        free(v);
        return uhpc_error_set(UHPC_ENOMEM, "statistics: out of memory");
    }
    uhpc_sn_cand *pend = malloc(MAXCAND * sizeof *pend);
    int np = 0;
    for (int k = 0; k < f->ncol; k++) {
        const uhpc_sn_col *col = &f->col[k];
        uhpc_sn_term m = {UHPC_SN_MAIN, k, 0, 0, 0};
        int main_in = has_term(c->cur, c->ncur, &m);
        if (!main_in)
            add_cand(pend, &np, f, col->name, &m, NULL);
        if (!col->categorical) {
            /* with x in the model and two materials, x@m=first and x@m=second are the same
             * model: test one */
            int l0 = main_in && cm >= 0 && f->col[cm].nlev == 2 ? 1 : 0;
            if (cm >= 0)
                for (int l = l0; l < f->col[cm].nlev; l++) {
                    uhpc_sn_term w = {UHPC_SN_WITHIN, k, cm, l, 0};
                    if (!has_term(c->cur, c->ncur, &w))
                        add_cand(pend, &np, f, col->name, &w, NULL);
                }
        }
        if (cs >= 0 && k != cs && k != cm) {
            uhpc_sn_term x = {UHPC_SN_INTER, k, cs, 0, 0};
            if (!has_term(c->cur, c->ncur, &x))
                add_cand(pend, &np, f, col->name, main_in ? &x : &m, main_in ? NULL : &x);
        }
    }
    /* test the fixed-form candidates */
    for (int q = 0; q < np && n < MAXCAND; q++)
        if (!try_cand(c, &pend[q], 0, fit))
            list[n++] = pend[q];
    /* thresholds: the breakpoint profiled per numeric column (the hinge with the largest
     * likelihood), between the 0.2 and 0.8 quantiles and with at least three specimens on each
     * side: first over the data values in that range (the profile is smooth between them), then
     * refined by golden section between the best one's neighbours */
    for (int k = 0; k < f->ncol && n < MAXCAND; k++) {
        const uhpc_sn_col *col = &f->col[k];
        uhpc_sn_term h = {UHPC_SN_HINGE, k, 0, 0, 0};
        if (col->categorical || has_term(c->cur, c->ncur, &h))
            continue;
        memcpy(v, col->v, f->n * sizeof *v);
        gsl_sort(v, 1, f->n);
        double lo = gsl_stats_quantile_from_sorted_data(v, 1, f->n, 0.2);
        double hi = gsl_stats_quantile_from_sorted_data(v, 1, f->n, 0.8);
        if (f->n >= 6)
            lo = fmax(lo, v[2]), hi = fmin(hi, v[f->n - 4]);
        if (!(hi > lo))
            continue;
        /* nodes: lo, the data values strictly inside (lo, hi), hi */
        double node[UHPC_SN_MAXNODE];
        int nn = 0;
        node[nn++] = lo;
        for (int i = 0; i < f->n && nn < UHPC_SN_MAXNODE - 1; i++)
            if (v[i] > lo && v[i] < hi && v[i] > node[nn - 1])
                node[nn++] = v[i];
        node[nn++] = hi;
        if (o->hinge_grid > 0 && o->hinge_grid < nn) {
            /* a coarser grid asked for: evenly spaced quantiles (the earlier behaviour) */
            nn = 0;
            for (int g = 0; g < o->hinge_grid; g++) {
                double qq = o->hinge_grid > 1 ? 0.2 + 0.6 * g / (o->hinge_grid - 1.0) : 0.5;
                double th = gsl_stats_quantile_from_sorted_data(v, 1, f->n, qq);
                if (!nn || th > node[nn - 1])
                    node[nn++] = th;
            }
        }
        uhpc_sn_cand bestc;
        int have = 0, kbest = -1;
        for (int g = 0; g < nn; g++) {
            h.c = node[g];
            uhpc_sn_cand cd;
            if (hinge_try(c, f, col->name, &h, &cd, fit))
                continue;
            if (!have || cd.lr > bestc.lr) {
                bestc = cd;
                have = 1;
                kbest = g;
            }
        }
        if (!have)
            continue;
        if (o->hinge_grid <= 0 || o->hinge_grid >= nn) {
            /* golden section on [node[kbest-1], node[kbest+1]] */
            double a = node[kbest > 0 ? kbest - 1 : 0],
                   b = node[kbest < nn - 1 ? kbest + 1 : nn - 1];
            const double gr = 0.6180339887498949;
            for (int it = 0; it < 16 && b - a > 1e-9 * (fabs(a) + fabs(b) + 1e-300); it++) {
                double x1 = b - gr * (b - a), x2 = a + gr * (b - a);
                uhpc_sn_cand c1, c2;
                h.c = x1;
                int bad1 = hinge_try(c, f, col->name, &h, &c1, fit);
                h.c = x2;
                int bad2 = hinge_try(c, f, col->name, &h, &c2, fit);
                if (bad1 && bad2)
                    break;
                double l1 = bad1 ? -INFINITY : c1.lr, l2 = bad2 ? -INFINITY : c2.lr;
                if (l1 >= l2) {
                    b = x2;
                    if (l1 > bestc.lr)
                        bestc = c1;
                } else {
                    a = x1;
                    if (l2 > bestc.lr)
                        bestc = c2;
                }
            }
        }
        list[n++] = bestc;
    }
    free(pend);
    free(fit);
    free(best);
    free(v);
    /* Holm step-down over the n tests */
    int *ord = malloc((n ? n : 1) * sizeof *ord);
    if (!ord)
        return uhpc_error_set(UHPC_ENOMEM, "statistics: out of memory");
    for (int q = 0; q < n; q++)
        ord[q] = q;
    /* weights: every column carries weight 1; with both kinds present, half of it goes to the
     * column's pooled linear term and half is shared by its structured forms (within one
     * material, with S_max, threshold) */
    double *w = malloc((n ? n : 1) * sizeof *w);
    if (!w) {
        free(ord);
        return uhpc_error_set(UHPC_ENOMEM, "statistics: out of memory");
    }
    double wsum = 0;
    for (int q = 0; q < n; q++) {
        int pooled = 0, structured = 0;
        for (int u = 0; u < n; u++)
            if (!strcmp(list[u].column, list[q].column))
                is_pooled(&list[u]) ? pooled++ : structured++;
        double share = pooled && structured ? 0.5 : 1.0;
        w[q] = share / (is_pooled(&list[q]) ? pooled : structured);
        wsum += w[q];
    }
    /* order by p / w */
    for (int a = 1; a < n; a++) {
        int t = ord[a], b = a;
        while (b > 0 && list[ord[b - 1]].p_raw / w[ord[b - 1]] > list[t].p_raw / w[t]) {
            ord[b] = ord[b - 1];
            b--;
        }
        ord[b] = t;
    }
    double run = 0, rem = wsum;
    for (int r = 0; r < n; r++) {
        uhpc_sn_cand *cd = &list[ord[r]];
        run = fmax(run, fmin(1.0, rem / w[ord[r]] * cd->p_raw));
        rem -= w[ord[r]];
        cd->p_holm = run;
        cd->significant = cd->p_holm < alpha_r;
        cd->large_enough = cd->effect >= o->min_effect;
    }
    free(w);
    free(ord);
    *nout = n;
    return 0;
}

static void physical_name(const char *column, char *out, int size)
{
    out[0] = 0;
    for (int e = 1; e < UHPC_NEFFECTS; e++)
        if (uhpc_effect_tied(e, column)) {
            snprintf(out, size, "%s", uhpc_effects[e].name);
            return;
        }
}

/* Two main effects at once, tried when no single candidate is accepted: two covariates whose
 * drawn values are correlated can cancel each other's effect when each is tested alone
 * (masking). Every pair of main effects not in the model is fitted jointly; a pair is accepted
 * when its joint LR test and each member's test given the other are all below the level
 * alpha_r / (number of pairs) (Bonferroni over the pairs) and each member's effect size given
 * the other reaches min_effect. Requiring both conditional tests keeps a true effect from
 * carrying a passenger. The caller spends a round's level on this search. Fills a and b (the
 * members as tested given the other; p_raw their conditional p, p_holm the Bonferroni-adjusted
 * larger of joint and conditional p); 1 = a pair accepted, 0 = none, -1 = error. */
static int pair_search(const ctx *c, const uhpc_sn_select_opts *o, double alpha_r, uhpc_sn_cand *a,
                       uhpc_sn_cand *b, int *npairs)
{
    const uhpc_sn_frame *f = c->f;
    int cs = o->s_max ? uhpc_sn_frame_col(f, o->s_max) : -1;
    int cm = o->material ? uhpc_sn_frame_col(f, o->material) : -1;
    int col[UHPC_SN_MAXCOL], m = 0;
    for (int k = 0; k < f->ncol; k++) {
        uhpc_sn_term t = {UHPC_SN_MAIN, k, 0, 0, 0};
        if (k != cs && k != cm && !has_term(c->cur, c->ncur, &t))
            col[m++] = k;
    }
    *npairs = m * (m - 1) / 2;
    if (*npairs < 1 || c->ncur + 2 > UHPC_SN_MAXTERM)
        return 0;
    uhpc_sn_fit *fit = malloc(3 * sizeof *fit);
    if (!fit)
        return uhpc_error_set(UHPC_ENOMEM, "statistics: out of memory");
    uhpc_sn_term t[UHPC_SN_MAXTERM + 2];
    memcpy(t, c->cur, c->ncur * sizeof *t);
    double bestp = INFINITY;
    int found = 0;
    for (int i = 0; i < m; i++)
        for (int j = i + 1; j < m; j++) {
            uhpc_sn_term ti = {UHPC_SN_MAIN, col[i], 0, 0, 0}, tj = {UHPC_SN_MAIN, col[j], 0, 0, 0};
            t[c->ncur] = ti;
            t[c->ncur + 1] = tj;
            if (uhpc_sn_fit_terms(f, t, c->ncur + 2, NULL, c->offset, &fit[0]) ||
                !fit[0].converged) {
                uhpc_error_clear();
                continue;
            }
            int nf = fit[0].n - fit[0].n_cens;
            if (nf - fit[0].p - 2 < 3)
                continue;
            double pj = uhpc_sn_lr_p_small(c->fit0->loglik, fit[0].loglik, fit[0].p - c->fit0->p,
                                           nf, fit[0].p + 1);
            if (!(pj * *npairs < alpha_r) || pj >= bestp)
                continue;
            /* each member given the other: the current model + the other one is the null */
            uhpc_sn_cand cd[2];
            int ok = 1;
            for (int q = 0; q < 2 && ok; q++) {
                uhpc_sn_term other = q ? ti : tj, self = q ? tj : ti;
                uhpc_sn_term t1[UHPC_SN_MAXTERM + 1];
                memcpy(t1, c->cur, c->ncur * sizeof *t1);
                t1[c->ncur] = other;
                if (uhpc_sn_fit_terms(f, t1, c->ncur + 1, NULL, c->offset, &fit[1]) ||
                    !fit[1].converged) {
                    uhpc_error_clear();
                    ok = 0;
                    break;
                }
                ctx c1 = {f, c->offset, t1, c->ncur + 1, &fit[1]};
                int nn = 0;
                add_cand(&cd[q], &nn, f, f->col[self.a].name, &self, NULL);
                if (try_cand(&c1, &cd[q], 0, &fit[2]) || !(cd[q].p_raw * *npairs < alpha_r) ||
                    cd[q].effect < o->min_effect)
                    ok = 0;
            }
            if (!ok)
                continue;
            for (int q = 0; q < 2; q++) {
                cd[q].p_holm = fmin(1, *npairs * fmax(pj, cd[q].p_raw));
                cd[q].significant = cd[q].large_enough = 1;
            }
            *a = cd[0];
            *b = cd[1];
            bestp = pj;
            found = 1;
        }
    free(fit);
    return found;
}

int uhpc_sn_select(const uhpc_sn_frame *f, const uhpc_sn_term *base, int nbase,
                   const double *offset, const uhpc_sn_select_opts *o, uhpc_sn_select_result *r)
{
    memset(r, 0, sizeof *r);
    if (nbase > UHPC_SN_MAXTERM)
        return uhpc_error_set(UHPC_EINVAL, "statistics: %d declared terms (at most %d)", nbase,
                              UHPC_SN_MAXTERM);
    if (nbase)
        memcpy(r->term, base, nbase * sizeof *base);
    r->nbase = r->nterm = nbase;
    if (uhpc_sn_fit_terms(f, r->term, r->nterm, NULL, offset, &r->before))
        return -1;
    if (!r->before.converged)
        return uhpc_error_set(UHPC_EINVAL,
                              "%s: the declared model's likelihood has no finite maximum (a level "
                              "or range of a declared term with run-outs only?)",
                              f->path[0] ? f->path : "statistics");
    if (uhpc_sn_loo(f, r->term, r->nterm, offset, &r->cv_before, NULL))
        return -1;
    uhpc_sn_cand *list = malloc(MAXCAND * sizeof *list);
    if (!list)
        return uhpc_error_set(UHPC_ENOMEM, "statistics: out of memory");
    r->after = r->before;
    for (;;) {
        ctx c = {f, offset, r->term, r->nterm, &r->after};
        int n = 0;
        double alpha_r = uhpc_sn_round_alpha(o->alpha, r->rounds + 1);
        r->alpha_last = alpha_r;
        if (round_test(&c, o, list, &n, alpha_r)) {
            free(list);
            return -1;
        }
        r->rounds++;
        r->ntested_total += n;
        int kb = -1;
        for (int q = 0; q < n; q++)
            if (list[q].significant && list[q].large_enough &&
                (kb < 0 || list[q].p_raw < list[kb].p_raw ||
                 (list[q].p_raw == list[kb].p_raw && list[q].lr > list[kb].lr)))
                kb = q;
        if (kb < 0 && o->pairs && r->nstep + 2 <= o->max_terms) {
            /* no single term: two at once, at the next round's level */
            uhpc_sn_cand pa, pb;
            int npairs;
            double alpha_p = uhpc_sn_round_alpha(o->alpha, r->rounds + 1);
            int got = pair_search(&c, o, alpha_p, &pa, &pb, &npairs);
            if (got < 0) {
                free(list);
                return -1;
            }
            r->rounds++;
            r->ntested_total += npairs;
            if (got) {
                r->alpha_last = alpha_p;
                uhpc_sn_cand pc[2] = {pa, pb};
                for (int q = 0; q < 2; q++) {
                    uhpc_sn_step *s = &r->step[r->nstep++];
                    s->cand = pc[q];
                    physical_name(pc[q].column, s->physical, sizeof s->physical);
                    s->ll_before = r->after.loglik;
                    r->term[r->nterm++] = pc[q].term[0];
                    if (uhpc_sn_fit_terms(f, r->term, r->nterm, NULL, offset, &r->after)) {
                        free(list);
                        return -1;
                    }
                    s->ll_after = r->after.loglik;
                }
                continue;
            }
        }
        if (kb < 0 || r->nstep >= o->max_terms || r->nterm + list[kb].nterm > UHPC_SN_MAXTERM) {
            /* what was not found: the last round's tests */
            r->last = list;
            r->nlast = n;
            break;
        }
        uhpc_sn_step *s = &r->step[r->nstep++];
        s->cand = list[kb];
        physical_name(list[kb].column, s->physical, sizeof s->physical);
        s->ll_before = r->after.loglik;
        for (int k = 0; k < list[kb].nterm; k++)
            r->term[r->nterm++] = list[kb].term[k];
        if (uhpc_sn_fit_terms(f, r->term, r->nterm, NULL, offset, &r->after)) {
            free(list);
            return -1;
        }
        s->ll_after = r->after.loglik;
    }
    if (uhpc_sn_loo(f, r->term, r->nterm, offset, &r->cv_after, NULL))
        return -1;
    return 0;
}

int uhpc_sn_declared_default(const uhpc_sn_frame *f, const uhpc_sn_select_opts *o, uhpc_sn_term *t,
                             int *nt)
{
    *nt = 0;
    int cs = uhpc_sn_frame_col(f, o->s_max);
    /* data at one load level (the column read but constant) have no S-N slope to fit: the
     * baseline is then the level's mean life plus the other declared terms */
    int one_level = 0;
    for (int k = 0; cs < 0 && k < f->nskipped; k++)
        one_level |= !strcmp(f->skipped[k].name, o->s_max) &&
                     !strcmp(f->skipped[k].why, "constant over the specimens");
    if (!one_level && (cs < 0 || f->col[cs].categorical))
        return uhpc_error_set(UHPC_EKEY, "%s: no numeric column %s (or Smax) that varies", f->path,
                              o->s_max);
    if (cs >= 0)
        t[(*nt)++] = (uhpc_sn_term){UHPC_SN_MAIN, cs, 0, 0, 0};
    int cm = o->material ? uhpc_sn_frame_col(f, o->material) : -1;
    if (cm >= 0 && f->col[cm].categorical && f->col[cm].nlev >= 2)
        t[(*nt)++] = (uhpc_sn_term){UHPC_SN_MAIN, cm, 0, 0, 0};
    int cx = uhpc_sn_frame_col(f, "clinker_ratio");
    if (cx >= 0 && !f->col[cx].categorical)
        t[(*nt)++] = (uhpc_sn_term){UHPC_SN_MAIN, cx, 0, 0, 0};
    return 0;
}
