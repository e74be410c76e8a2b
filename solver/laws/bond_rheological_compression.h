/* Bond law "rheological_compression": the paper's rheological law (Section 5.2, Figure 7,
 * Eqs. 2-12, laws/bond_rheological.h, called, not copied) plus fatigue damage in compression,
 * which the paper's law does not have ("Note that bonds do not break or undergo any damage
 * during pure compression", Section 5.3; Figure 7a is purely elastic). NOT IN THE PAPER:
 * docs/model.md, "compression fatigue (not in the paper)".
 *
 * Compression fatigue event, the same form as Eqs. 5-7 with the magnitude of a compressive
 * stress: when the previous step's stress was compressive beyond the compressive fatigue level
 * and the current one is above it (an unloading down-crossing of |sigma|),
 *     sigma_prev < 0,  -sigma_prev > sigma_c,fat,  -sigma_cur < sigma_c,fat,
 * the diameter shrinks by (1 - 10^-delta_c) (the form of Eq. 7), applied to the current
 * diameter like the tensile and shear events, so that events compound. sigma_c,fat =
 * ratio_sigma_cfat * sigma_max: the bond has no compressive strength of its own (compression is
 * elastic without limit), so the level is a multiple of its normal strength, which keeps it
 * proportional to the other strengths when those are calibrated or weakened. There is no upper
 * bound like sigma_prev < sigma_yield (Eq. 5): compression never yields in Figure 7a. The event
 * is counted in n_fat_n (the normal-direction counter, tensile and compressive events together)
 * and flagged UHPC_EV_FATIGUE_C; the breakage check (Eqs. 11-12) is repeated with the reduced
 * diameter, as the rheological law checks after its own events. */
#ifndef UHPC_LAWS_BOND_RHEOLOGICAL_COMPRESSION_H
#define UHPC_LAWS_BOND_RHEOLOGICAL_COMPRESSION_H

#include "bond_rheological.h"

UHPC_HD int uhpc_bond_rheological_compression_step(const uhpc_bond_params *p, double delta_n,
                                                   double delta_s, const uhpc_bond_kin *k,
                                                   uhpc_bond_state *s)
{
    if (s->flags & UHPC_BF_BROKEN)
        return 0;
    int ev = uhpc_bond_rheological_step(p, delta_n, delta_s, k, s);
    if (s->flags & UHPC_BF_BROKEN)
        return ev;
    /* the rheological step stored the stress before its update in sigma_prev */
    double sp = s->sigma_prev, sc = s->sigma;
    if (sp < 0 && -sp > p->sigma_cfat && -sc < p->sigma_cfat) {
        uhpc_bond_shrink(s, p->cfat_factor, p->shrink);
        s->n_fat_n++;
        ev |= UHPC_EV_FATIGUE_C;
        int br = uhpc_bond_break_check(p, s);
        if (br) {
            s->flags |= UHPC_BF_BROKEN;
            s->break_mode = br;
            ev |= UHPC_EV_BROKE;
        }
    }
    return ev;
}

/* Parameter check (host): the rheological law's checks, then the compression ones. */
UHPC_HD int uhpc_bond_rheological_compression_check(const uhpc_bond_material *m, const char **key,
                                                    const char **why)
{
    if (uhpc_bond_rheological_check(m, key, why))
        return 1;
    if (!(m->sigma_max > 0) || isinf(m->sigma_max)) {
        *key = "sigma_max";
        *why = "must be finite and > 0 (the compressive fatigue level is ratio_sigma_cfat * "
               "sigma_max)";
        return 1;
    }
    if (!(m->ratio_sigma_cfat > 0 && m->ratio_sigma_cfat <= 100)) {
        *key = "ratio_sigma_cfat";
        *why = "must be in (0, 100] (sigma_c,fatigue / sigma_max; compression never breaks a "
               "bond, so values above 1 are allowed)";
        return 1;
    }
    if (!(m->delta_c > 0) || isinf(m->delta_c)) {
        *key = "delta_c";
        *why = "compressive damaging factor must be finite and > 0 (d_new = d (1 - 10^-delta_c), "
               "the form of Eq. 7)";
        return 1;
    }
    return 0;
}

#endif
