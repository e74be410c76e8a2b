/* Bond law "elastic": linear elastic parallel bond, no softening, no fatigue damage. Used for
 * aggregate-aggregate bonds (Section 5.4: "a purely elastic model was used for the aggregate
 * bonds"). It breaks by Eqs. 11-12 only when finite strengths are given; Table 4's aggregate
 * strengths are infinite, so aggregate bonds are unbreakable. */
#ifndef UHPC_LAWS_BOND_ELASTIC_H
#define UHPC_LAWS_BOND_ELASTIC_H

#include "bond_state.h"

/* One step: Eqs. 2-3 for the normal stress, the shear stress likewise with G_b, the moments from
 * the relative rotation (dM_b = -E_b I w_rel,t dt / L, dM_t = -G_b J w_rel,n dt / L). Returns
 * event bits (UHPC_EV_BROKE). */
UHPC_HD int uhpc_bond_elastic_step(const uhpc_bond_params *p, const uhpc_bond_kin *k,
                                   uhpc_bond_state *s)
{
    if (s->flags & UHPC_BF_BROKEN)
        return 0;
    double I = uhpc_bond_I(s->d), J = uhpc_bond_J(s->d);
    s->sigma_prev = s->sigma;
    s->tau_prev = sqrt(s->tau[0] * s->tau[0] + s->tau[1] * s->tau[1] + s->tau[2] * s->tau[2]);
    s->sigma += p->E * k->deps_n;
    s->tau[0] -= p->G * k->dgam.x;
    s->tau[1] -= p->G * k->dgam.y;
    s->tau[2] -= p->G * k->dgam.z;
    s->Mt -= p->G * J * k->dkap_n;
    s->Mb[0] -= p->E * I * k->dkap_t.x;
    s->Mb[1] -= p->E * I * k->dkap_t.y;
    s->Mb[2] -= p->E * I * k->dkap_t.z;
    int br = uhpc_bond_break_check(p, s);
    if (br) {
        s->flags |= UHPC_BF_BROKEN;
        s->break_mode = br;
        return UHPC_EV_BROKE;
    }
    return 0;
}

/* Parameter check (host): returns 0, or 1 with *key naming the offending field and *why the
 * expectation. The registry turns this into a message naming the law, file and key. */
UHPC_HD int uhpc_bond_elastic_check(const uhpc_bond_material *m, const char **key, const char **why)
{
    double E_b = m->E_b, nu_b = m->nu_b, sigma_max = m->sigma_max, tau_max = m->tau_max;
    if (!(E_b > 0) || isinf(E_b)) {
        *key = "E_b";
        *why = "must be a finite stiffness > 0";
        return 1;
    }
    if (!(nu_b > -1.0 && nu_b < 0.5)) {
        *key = "nu_b";
        *why = "must be in (-1, 0.5)";
        return 1;
    }
    if (!(sigma_max > 0)) {
        *key = "sigma_max";
        *why = "must be > 0 (\"inf\" for unbreakable)";
        return 1;
    }
    if (!(tau_max > 0)) {
        *key = "tau_max";
        *why = "must be > 0 (\"inf\" for unbreakable)";
        return 1;
    }
    return 0;
}

#endif
