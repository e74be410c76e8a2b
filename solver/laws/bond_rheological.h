/* Bond law "rheological": the paper's fatigue bond model (Section 5.2, Figure 7, Eqs. 2-12).
 *  - compression (Figure 7a): elastic, never damaged;
 *  - tension (Figure 7b): elastic up to a cap (initially sigma_ten,yield); loading beyond the cap
 *    softens with slope -alpha E_b (Eq. 4), i.e. the cap moves down and sigma sits on it;
 *    unloading/reloading below the cap are elastic; a cap of 0 means no tensile capacity left
 *    (the reading UHPC_SOFTEN_CAP; p->softening selects the others);
 *  - fatigue in the elastic range: a down-crossing of sigma_ten,fatigue from below the yield
 *    limit (Eqs. 5-6) shrinks the diameter by (1 - 10^-delta_n) (Eq. 7), the same in shear with
 *    |tau|, tau_s,fatigue and delta_s (Eqs. 8-10). The factor applies to the current diameter so
 *    that repeated events compound, or to d_init as printed (p->damage_base); p->shrink says
 *    what the reduction does to the stored stresses, p->events which crossings count
 *    (docs/model.md, "Readings");
 *  - breakage by Eq. 11 or Eq. 12 with the current diameter. */
#ifndef UHPC_LAWS_BOND_RHEOLOGICAL_H
#define UHPC_LAWS_BOND_RHEOLOGICAL_H

#include "bond_state.h"

/* One step; delta_n, delta_s are the bond's own damaging factors (scene arrays). Returns event
 * bits UHPC_EV_*. */
UHPC_HD int uhpc_bond_rheological_step(const uhpc_bond_params *p, double delta_n, double delta_s,
                                       const uhpc_bond_kin *k, uhpc_bond_state *s)
{
    if (s->flags & UHPC_BF_BROKEN)
        return 0;
    int ev = 0;
    double I = uhpc_bond_I(s->d), J = uhpc_bond_J(s->d);
    double sp = s->sigma;
    double tp = sqrt(s->tau[0] * s->tau[0] + s->tau[1] * s->tau[1] + s->tau[2] * s->tau[2]);
    s->sigma_prev = sp;
    s->tau_prev = tp;

    /* Eqs. 2-3: elastic trial. Eq. 4: on first yield the part of a tensile increment beyond the
     * cap (initially sigma_ten,yield) softens with slope -alpha E_b; what a yielded bond does
     * next is the reading p->softening (laws/bond_state.h, docs/model.md "Readings"). */
    double trial = sp + p->E * k->deps_n;
    int plastic = 0;
    if (k->deps_n > 0 && p->softening == UHPC_SOFTEN_PERSISTENT && (s->flags & UHPC_BF_YIELDED) &&
        trial > 0) {
        /* the softening persists: the tensile part of the increment follows -alpha E_b */
        double base = sp > 0 ? sp : 0;
        double sig = base - p->alpha * (trial - base);
        plastic = 1;
        if (sig < 0)
            sig = 0;
        s->cap = sig;
        s->sigma = sig;
    } else if ((k->deps_n > 0 || p->softening == UHPC_SOFTEN_PLASTIC_STRAIN) && trial > s->cap) {
        /* plastic_strain corrects any stress above the cap, as a total-strain law does: after a
         * plastic step the stress sits alpha^2 x above the new cap */
        plastic = 1;
        if (!(s->flags & UHPC_BF_YIELDED))
            ev |= UHPC_EV_YIELD;
        s->flags |= UHPC_BF_YIELDED;
        double sig, cap;
        if (p->softening == UHPC_SOFTEN_PLASTIC_STRAIN) {
            /* plastic strain d_eps_p = x (1 + alpha) / E_b for an excess x over the cap; the
             * cap sigma_yield - alpha E_b eps_p falls by alpha (1 + alpha) x and the stress
             * E_b (eps - eps_p) ends at cap - alpha x */
            double x = trial - s->cap;
            sig = s->cap - p->alpha * x;
            cap = s->cap - p->alpha * (1.0 + p->alpha) * x;
        } else {
            /* the cap falls by alpha times the elastic stress the excess would have produced */
            double excess = trial - (sp > s->cap ? sp : s->cap);
            cap = s->cap - p->alpha * excess;
            sig = cap;
        }
        if (cap < 0)
            cap = 0;
        if (sig < 0)
            sig = 0;
        s->cap = cap;
        s->sigma = sig;
    } else {
        s->sigma = trial;
    }
    s->tau[0] -= p->G * k->dgam.x;
    s->tau[1] -= p->G * k->dgam.y;
    s->tau[2] -= p->G * k->dgam.z;
    s->Mt -= p->G * J * k->dkap_n;
    s->Mb[0] -= p->E * I * k->dkap_t.x;
    s->Mb[1] -= p->E * I * k->dkap_t.y;
    s->Mb[2] -= p->E * I * k->dkap_t.z;

    /* Eqs. 5-7: tensile fatigue event on a down-crossing of sigma_fat in the elastic range; a
     * stress drop on the softening branch is plastic, not fatigue ("Fatigue damage occurs in the
     * elastic range and thus is separated from plastic deformation", Section 5.2) */
    const int once = p->events == UHPC_EVENTS_ONCE_PER_CYCLE;
    if (!plastic && sp > p->sigma_fat && sp < p->sigma_yield && s->sigma < p->sigma_fat &&
        !(once && (s->flags & UHPC_BF_SPENT_N))) {
        uhpc_bond_fatigue_shrink(p, delta_n, delta_s, UHPC_BF_DAMAGED_N, s);
        s->n_fat_n++;
        ev |= UHPC_EV_FATIGUE_N;
        if (once)
            s->flags |= UHPC_BF_SPENT_N;
    }
    if (once && s->sigma < p->rearm * p->sigma_fat)
        s->flags &= ~UHPC_BF_SPENT_N;
    /* Eqs. 8-10: the same in shear with |tau| */
    double tc = sqrt(s->tau[0] * s->tau[0] + s->tau[1] * s->tau[1] + s->tau[2] * s->tau[2]);
    if (tp > p->tau_fat && tp < p->tau_max && tc < p->tau_fat &&
        !(once && (s->flags & UHPC_BF_SPENT_S))) {
        uhpc_bond_fatigue_shrink(p, delta_n, delta_s, UHPC_BF_DAMAGED_S, s);
        s->n_fat_s++;
        ev |= UHPC_EV_FATIGUE_S;
        if (once)
            s->flags |= UHPC_BF_SPENT_S;
    }
    if (once && tc < p->rearm * p->tau_fat)
        s->flags &= ~UHPC_BF_SPENT_S;

    int br = uhpc_bond_break_check(p, s);
    if (!br && p->break_at_zero_cap && (s->flags & UHPC_BF_YIELDED) && s->cap <= 0)
        br = UHPC_BREAK_SOFTENED;
    if (br) {
        s->flags |= UHPC_BF_BROKEN;
        s->break_mode = br;
        ev |= UHPC_EV_BROKE;
    }
    return ev;
}

/* Which damaging factors the next step can use (bit 0: delta_n, bit 1: delta_s), from the state
 * before it: a tensile event needs the stress above sigma_ten,fatigue (Eqs. 5-6), a shear event
 * |tau| above tau_s,fatigue (Eq. 8), the same comparisons as uhpc_bond_rheological_step's. The
 * GPU kernel reads a bond's factors only then (16 B per bond and step fewer, docs/gpu.md). */
UHPC_HD int uhpc_bond_rheological_needs_delta(const uhpc_bond_params *p, const uhpc_bond_state *s)
{
    double tp = sqrt(s->tau[0] * s->tau[0] + s->tau[1] * s->tau[1] + s->tau[2] * s->tau[2]);
    int need = (s->sigma > p->sigma_fat ? 1 : 0) | (tp > p->tau_fat ? 2 : 0);
    /* reductions relative to d_init need both modes' factors */
    return need && p->damage_base == UHPC_DAMAGE_INITIAL ? 3 : need;
}

/* Parameter check (host): 0 = fine, else *key / *why describe the first problem. */
UHPC_HD int uhpc_bond_rheological_check(const uhpc_bond_material *m, const char **key,
                                        const char **why)
{
    if (!(m->E_b > 0) || isinf(m->E_b)) {
        *key = "E_b";
        *why = "must be a finite stiffness > 0";
        return 1;
    }
    if (!(m->nu_b > -1.0 && m->nu_b < 0.5)) {
        *key = "nu_b";
        *why = "must be in (-1, 0.5)";
        return 1;
    }
    if (!(m->sigma_max > 0)) {
        *key = "sigma_max";
        *why = "must be > 0";
        return 1;
    }
    if (!(m->tau_max > 0)) {
        *key = "tau_max";
        *why = "must be > 0";
        return 1;
    }
    if (!(m->sigma_yield > 0) || isinf(m->sigma_yield)) {
        *key = "sigma_yield";
        *why = "must be finite and > 0";
        return 1;
    }
    if (!(m->alpha > 0) || isinf(m->alpha)) {
        *key = "alpha";
        *why = "weakening factor must be finite and > 0 (Eq. 4)";
        return 1;
    }
    if (!(m->ratio_sigma_fat > 0 && m->ratio_sigma_fat <= 1)) {
        *key = "ratio_sigma_fat";
        *why = "must be in (0, 1] (sigma_ten,fatigue / sigma_ten,yield)";
        return 1;
    }
    if (!(m->ratio_tau_fat > 0 && m->ratio_tau_fat <= 1)) {
        *key = "ratio_tau_fat";
        *why = "must be in (0, 1] (tau_s,fatigue / tau_max)";
        return 1;
    }
    if (isinf(m->tau_max)) {
        *key = "tau_max";
        *why = "must be finite for the rheological law (tau_s,fatigue = ratio * tau_max, Eq. 8)";
        return 1;
    }
    if (!(m->delta_n > 0) || isinf(m->delta_n)) {
        *key = "delta_n";
        *why = "damaging factor must be finite and > 0 (Eq. 7)";
        return 1;
    }
    if (!(m->delta_s > 0) || isinf(m->delta_s)) {
        *key = "delta_s";
        *why = "damaging factor must be finite and > 0 (Eq. 10)";
        return 1;
    }
    return 0;
}

#endif
