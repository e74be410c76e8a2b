/* Particle-particle contact: linear elastic normal spring k_n on the overlap, incremental
 * tangential spring k_s with stored tangential force, Coulomb sliding limit mu_sl (Section 5.3:
 * "For the interparticle model, a linear elastic formulation was used"). Applied to every
 * touching pair, bonded or not (Section 5.2). */
#ifndef UHPC_LAWS_CONTACT_LINEAR_H
#define UHPC_LAWS_CONTACT_LINEAR_H

#include "vec3.h"

/* Pair stiffness from the two particles' stiffnesses: springs in series, 2 k1 k2 / (k1 + k2)
 * (equals k when both are equal, as in Table 4). */
UHPC_HD double uhpc_pair_stiffness(double k1, double k2)
{
    return (k1 + k2 > 0) ? 2.0 * k1 * k2 / (k1 + k2) : 0.0;
}

/* Carry a stored tangential vector onto the tangent plane of the new normal keeping its length
 * (contacts store no old normal; the projection is the usual DEM choice). */
UHPC_HD uhpc_v3 uhpc_tangential_carry(uhpc_v3 ft, uhpc_v3 n)
{
    double m0 = v3_norm2(ft);
    if (m0 == 0)
        return ft;
    uhpc_v3 t = v3_tangential(ft, n);
    double m1 = v3_norm2(t);
    return m1 > 0 ? v3_scale(t, sqrt(m0 / m1)) : v3_zero();
}

/* Evaluate one pair. ft[3] is the stored tangential force on j (history, in/out). Returns 1 when
 * the particles overlap. Outputs force on i, torques on i and j, stored elastic energy. */
UHPC_HD int uhpc_contact_linear(uhpc_v3 xi, uhpc_v3 xj, uhpc_v3 vi, uhpc_v3 vj, uhpc_v3 wi,
                                uhpc_v3 wj, double Ri, double Rj, double kn, double ks, double mu,
                                double dt, double *ft, uhpc_v3 *fi, uhpc_v3 *ti, uhpc_v3 *tj,
                                double *energy)
{
    uhpc_v3 dx = v3_sub(xj, xi);
    double dist = v3_norm(dx);
    double ov = Ri + Rj - dist;
    if (!(ov > 0) || dist <= 0) {
        ft[0] = ft[1] = ft[2] = 0;
        *fi = *ti = *tj = v3_zero();
        *energy = 0;
        return 0;
    }
    uhpc_v3 n = v3_scale(dx, 1.0 / dist);
    double fn = kn * ov; /* repulsive: on j along +n */
    /* contact point in the middle of the overlap */
    double ri = Ri - 0.5 * ov, rj = Rj - 0.5 * ov;
    uhpc_v3 vci = v3_add(vi, v3_cross(wi, v3_scale(n, ri)));
    uhpc_v3 vcj = v3_add(vj, v3_cross(wj, v3_scale(n, -rj)));
    uhpc_v3 vrel = v3_sub(vcj, vci);
    uhpc_v3 vt = v3_tangential(vrel, n);
    uhpc_v3 t = uhpc_tangential_carry(v3_load(ft), n);
    t = v3_axpy(t, -ks * dt, vt);
    double tm = v3_norm(t), lim = mu * fn;
    if (tm > lim)
        t = v3_scale(t, lim / tm); /* Coulomb sliding */
    v3_store(ft, t);
    *fi = v3_sub(v3_scale(n, -fn), t);
    uhpc_v3 nxt = v3_cross(n, t);
    *ti = v3_scale(nxt, -ri);
    *tj = v3_scale(nxt, -rj);
    *energy = 0.5 * kn * ov * ov + (ks > 0 ? 0.5 * v3_norm2(t) / ks : 0.0);
    return 1;
}

#endif
