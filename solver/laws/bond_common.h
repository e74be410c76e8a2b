/* Kinematics, forces and stored energy shared by every bond law (Potyondy & Cundall parallel
 * bond, paper Section 5.2 and ref. [13]). A law only turns the increments of uhpc_bond_kin into
 * new stresses/moments; everything geometric lives here, once. */
#ifndef UHPC_LAWS_BOND_COMMON_H
#define UHPC_LAWS_BOND_COMMON_H

#include "bond_state.h"
#include "vec3.h"

/* Compute the step's increments and carry the stored shear stress and bending moment along with
 * the bond: first the rotation that takes the old axis onto the new one, then the mean spin of
 * the two particles about the axis. Without this a rigidly rotating bonded pair would build up
 * spurious shear (objectivity). Velocities are the mid-step ones (velocity Verlet), so the sum
 * of the increments equals the change of the centre distance to second order. */
UHPC_HD void uhpc_bond_kinematics(uhpc_v3 xi, uhpc_v3 xj, uhpc_v3 vi, uhpc_v3 vj, uhpc_v3 wi,
                                  uhpc_v3 wj, double Ri, double Rj, double L_init, double dt,
                                  uhpc_bond_state *s, uhpc_bond_kin *k)
{
    uhpc_v3 dx = v3_sub(xj, xi);
    double dist = v3_norm(dx);
    uhpc_v3 n = v3_scale(dx, 1.0 / dist);
    /* The previous step's axis: the drift moved both ends by dt times these mid-step
     * velocities, so dx - dt (vj - vi) is the previous centre difference (exact in exact
     * arithmetic; rounding leaves the positions' last bit). Recomputed rather than stored per bond
     * so that neither path keeps a per-bond axis or previous positions (docs/model.md,
     * "Previous bond axis"). */
    uhpc_v3 dx0 = v3_sub(dx, v3_scale(v3_sub(vj, vi), dt));
    uhpc_v3 n0 = v3_scale(dx0, 1.0 / v3_norm(dx0));
    uhpc_v3 tau = v3_rotate_onto(v3_load(s->tau), n0, n);
    uhpc_v3 mb = v3_rotate_onto(v3_load(s->Mb), n0, n);
    double spin = 0.5 * v3_dot(v3_add(wi, wj), n) * dt;
    tau = v3_tangential(v3_rotate_about(tau, n, spin), n);
    mb = v3_tangential(v3_rotate_about(mb, n, spin), n);
    v3_store(s->tau, tau);
    v3_store(s->Mb, mb);

    /* Relative motion is projected on the mid-step axis (n0 + n)/|n0 + n|: the velocities are
     * mid-step ones, and with the end-of-step axis a rigid rotation would show a spurious
     * elongation of order (w dt)^2 per step; with the mid-step axis it is exactly zero. The
     * tangential increments are then carried onto the new axis. Lever arms: the contact plane
     * splits the centre distance in the ratio of the radii, so a rigid rotation of the pair gives
     * zero relative velocity there. */
    uhpc_v3 nm = v3_add(n0, n);
    double nml = v3_norm(nm);
    nm = nml > 0 ? v3_scale(nm, 1.0 / nml) : n;
    double ri = dist * Ri / (Ri + Rj), rj = dist * Rj / (Ri + Rj);
    uhpc_v3 vci = v3_add(vi, v3_cross(wi, v3_scale(nm, ri)));
    uhpc_v3 vcj = v3_add(vj, v3_cross(wj, v3_scale(nm, -rj)));
    uhpc_v3 vrel = v3_sub(vcj, vci);
    double vn = v3_dot(vrel, nm);
    uhpc_v3 wrel = v3_sub(wj, wi);
    double wn = v3_dot(wrel, nm);
    double s_l = dt / L_init;
    k->n = n;
    k->dist = dist;
    k->ri = ri;
    k->rj = rj;
    k->deps_n = vn * s_l;                           /* Eq. 2 */
    k->dgam = v3_scale(v3_axpy(vrel, -vn, n), s_l); /* tangential part */
    k->dkap_n = wn * s_l;
    k->dkap_t = v3_scale(v3_axpy(wrel, -wn, n), s_l);
}

/* Forces and moments of an intact bond: normal force sigma A(d) n on i (tension pulls i toward
 * j), shear force tau A(d) on j, and the bond moments on j; each particle gets the opposite of
 * the other's force and moment plus the moment arm of the shear force at the contact plane. */
UHPC_HD void uhpc_bond_forces(const uhpc_bond_state *s, const uhpc_bond_kin *k, uhpc_v3 *fi,
                              uhpc_v3 *ti, uhpc_v3 *tj)
{
    if (s->flags & UHPC_BF_BROKEN) {
        *fi = *ti = *tj = v3_zero();
        return;
    }
    double A = uhpc_bond_area(s->d);
    uhpc_v3 fs = v3_scale(v3_load(s->tau), A);        /* shear force on j */
    uhpc_v3 m = v3_axpy(v3_load(s->Mb), s->Mt, k->n); /* bond moment on j */
    *fi = v3_sub(v3_scale(k->n, s->sigma * A), fs);
    /* force on i is -fs at +ri n: ri n x (-fs); on j +fs at -rj n: -rj n x fs */
    uhpc_v3 nxf = v3_cross(k->n, fs);
    *ti = v3_sub(v3_scale(nxf, -k->ri), m);
    *tj = v3_add(v3_scale(nxf, -k->rj), m);
}

/* Elastic energy stored in the bond (normal, shear, bending, torsion springs of length L_init). */
UHPC_HD double uhpc_bond_energy(const uhpc_bond_params *p, const uhpc_bond_state *s, double L_init)
{
    if (s->flags & UHPC_BF_BROKEN)
        return 0;
    double d = s->d, A = uhpc_bond_area(d), I = uhpc_bond_I(d), J = uhpc_bond_J(d);
    double t2 = s->tau[0] * s->tau[0] + s->tau[1] * s->tau[1] + s->tau[2] * s->tau[2];
    double m2 = s->Mb[0] * s->Mb[0] + s->Mb[1] * s->Mb[1] + s->Mb[2] * s->Mb[2];
    return 0.5 * L_init *
           (A * s->sigma * s->sigma / p->E + A * t2 / p->G + m2 / (p->E * I) +
            s->Mt * s->Mt / (p->G * J));
}

/* Linearised stiffnesses of a bond (for the critical time step): normal E A / L, shear G A / L,
 * bending E I / L, torsion G J / L. */
UHPC_HD void uhpc_bond_stiffness(const uhpc_bond_params *p, double d, double L_init, double *kn,
                                 double *ks, double *kb, double *kt)
{
    *kn = p->E * uhpc_bond_area(d) / L_init;
    *ks = p->G * uhpc_bond_area(d) / L_init;
    *kb = p->E * uhpc_bond_I(d) / L_init;
    *kt = p->G * uhpc_bond_J(d) / L_init;
}

#endif
