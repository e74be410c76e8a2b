/* One bond update, whatever the law: kinematics (shared), the law's stress update (switch on the
 * law id), forces/moments and energy. The CPU loop and the CUDA kernel call exactly this. */
#ifndef UHPC_LAWS_BOND_DISPATCH_H
#define UHPC_LAWS_BOND_DISPATCH_H

#include "bond_common.h"
#include "bond_elastic.h"
#include "bond_rheological.h"
#include "bond_rheological_compression.h"

UHPC_HD int uhpc_bond_law_step(const uhpc_bond_params *p, double delta_n, double delta_s,
                               const uhpc_bond_kin *k, uhpc_bond_state *s)
{
    switch (p->law) {
    case UHPC_BOND_LAW_RHEOLOGICAL:
        return uhpc_bond_rheological_step(p, delta_n, delta_s, k, s);
    case UHPC_BOND_LAW_RHEOLOGICAL_COMPRESSION:
        return uhpc_bond_rheological_compression_step(p, delta_n, delta_s, k, s);
    case UHPC_BOND_LAW_ELASTIC:
    default:
        return uhpc_bond_elastic_step(p, k, s);
    }
}

/* uhpc_bond_rheological_needs_delta for any law; the compression-fatigue law's own events use
 * its level's factor (cfat_factor), not the per-bond delta_n */
UHPC_HD int uhpc_bond_needs_delta(const uhpc_bond_params *p, const uhpc_bond_state *s)
{
    switch (p->law) {
    case UHPC_BOND_LAW_RHEOLOGICAL:
    case UHPC_BOND_LAW_RHEOLOGICAL_COMPRESSION:
        return uhpc_bond_rheological_needs_delta(p, s);
    case UHPC_BOND_LAW_ELASTIC:
    default:
        return 0;
    }
}

/* Full per-bond evaluation: returns event bits; writes force on i, torques on i and j, and the
 * stored elastic energy. A broken bond returns zeros. */
UHPC_HD int uhpc_bond_evaluate(const uhpc_bond_params *p, double delta_n, double delta_s,
                               double L_init, uhpc_v3 xi, uhpc_v3 xj, uhpc_v3 vi, uhpc_v3 vj,
                               uhpc_v3 wi, uhpc_v3 wj, double Ri, double Rj, double dt,
                               uhpc_bond_state *s, uhpc_v3 *fi, uhpc_v3 *ti, uhpc_v3 *tj,
                               double *energy)
{
    if (s->flags & UHPC_BF_BROKEN) {
        *fi = *ti = *tj = v3_zero();
        *energy = 0;
        return 0;
    }
    uhpc_bond_kin k;
    uhpc_bond_kinematics(xi, xj, vi, vj, wi, wj, Ri, Rj, L_init, dt, s, &k);
    int ev = uhpc_bond_law_step(p, delta_n, delta_s, &k, s);
    uhpc_bond_forces(s, &k, fi, ti, tj);
    *energy = uhpc_bond_energy(p, s, L_init);
    return ev;
}

#endif
