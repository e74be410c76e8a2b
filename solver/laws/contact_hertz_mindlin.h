/* Particle-platen contact: Hertz normal force and Mindlin (no-slip) tangential stiffness against
 * a rigid plane, Coulomb sliding (Section 5.3: "the Hertz-Mindlin model was chosen for the
 * particle-wall contact"). With a rigid wall the effective moduli reduce to the particle's:
 *   F_n = 4/3 E* sqrt(R) delta^1.5,  E* = E / (1 - nu^2);
 *   k_t = 8 G* sqrt(R delta),         G* = G / (2 - nu),  G = E / (2 (1 + nu)).
 * Optional viscous damping from a coefficient of restitution e, in the form of the Hertz-Mindlin
 * wall contacts of EDEM and MUSEN (Tsuji et al. 1992 with the damping ratio of a linear
 * spring-dashpot; unlike MUSEN's, the normal total is kept >= 0 and the tangential total within
 * the Coulomb limit, so that the dashpot never pulls a particle onto the platen):
 *   F_n,d = -2 sqrt(5/6) beta sqrt(S_n m) v_n,  F_t,d = -2 sqrt(5/6) beta sqrt(S_t m) v_t,
 *   beta = -ln e / sqrt(ln^2 e + pi^2),  S_n = 2 E* sqrt(R delta),  S_t = k_t,
 * with the particle mass m (a rigid wall). */
#ifndef UHPC_LAWS_CONTACT_HERTZ_MINDLIN_H
#define UHPC_LAWS_CONTACT_HERTZ_MINDLIN_H

#include "contact_linear.h" /* uhpc_tangential_carry */
#include "vec3.h"

/* 2 sqrt(5/6) beta of the restitution coefficient e in (0, 1]: 0 for e = 1 (no damping). */
UHPC_HD double uhpc_hertz_wall_damping(double e)
{
    if (!(e < 1))
        return 0;
    double le = log(e);
    return 2.0 * sqrt(5.0 / 6.0) * (-le) / sqrt(le * le + 9.869604401089358) /* pi^2 */;
}

/* Wall plane z = wall_z with unit normal (0, 0, nz) pointing into the specimen (+1 bottom
 * platen, -1 top platen), moving with velocity (0, 0, wall_vz). ft[3] is the stored tangential
 * force on the particle (in/out); cd = uhpc_hertz_wall_damping(e), inv_m the particle's inverse
 * mass (read only when cd > 0). Returns 1 in contact; outputs force and torque on the particle
 * and the stored elastic energy. */
UHPC_HD int uhpc_contact_hertz_mindlin_wall(uhpc_v3 x, uhpc_v3 v, uhpc_v3 w, double R, double E,
                                            double nu, double mu, double dt, double wall_z,
                                            double nz, double wall_vz, double cd, double inv_m,
                                            double *ft, uhpc_v3 *f, uhpc_v3 *t, double *energy)
{
    double gap = nz * (x.z - wall_z);
    double ov = R - gap;
    if (!(ov > 0)) {
        ft[0] = ft[1] = ft[2] = 0;
        *f = *t = v3_zero();
        *energy = 0;
        return 0;
    }
    uhpc_v3 n = v3_make(0, 0, nz);
    double Es = E / (1.0 - nu * nu);
    double G = E / (2.0 * (1.0 + nu)), Gs = G / (2.0 - nu);
    double sq = sqrt(R * ov);
    double fn = 4.0 / 3.0 * Es * sq * ov; /* sqrt(R) ov^1.5 */
    double kt = 8.0 * Gs * sq;
    uhpc_v3 r = v3_scale(n, -(gap > 0 ? gap : 0)); /* centre -> contact point on the plane */
    uhpc_v3 vc = v3_add(v, v3_cross(w, r));
    vc.z -= wall_vz;
    uhpc_v3 vt = v3_tangential(vc, n);
    uhpc_v3 tf = uhpc_tangential_carry(v3_load(ft), n);
    tf = v3_axpy(tf, -kt * dt, vt);
    double tm = v3_norm(tf), lim = mu * fn;
    if (tm > lim)
        tf = v3_scale(tf, lim / tm);
    v3_store(ft, tf);
    *energy = 8.0 / 15.0 * Es * sq * ov * ov + (kt > 0 ? 0.5 * v3_norm2(tf) / kt : 0.0);
    if (cd > 0) {
        /* the dashpots act on top of the stored spring forces and are not stored; a normal
         * force that the dashpot would make attractive (separating fast) is cut at zero, and
         * the tangential total obeys the same Coulomb limit */
        double sm = sqrt(2.0 * Es * sq / inv_m), tm_ = sqrt(kt / inv_m);
        double fnd = fn - cd * sm * v3_dot(vc, n);
        fn = fnd > 0 ? fnd : 0;
        tf = v3_axpy(tf, -cd * tm_, vt);
        double tt = v3_norm(tf), lt = mu * fn;
        if (tt > lt) /* lt >= 0, so tt > 0 here */
            tf = v3_scale(tf, lt / tt);
    }
    *f = v3_axpy(tf, fn, n);
    *t = v3_cross(r, tf);
    return 1;
}

/* Normal stiffness dF_n/d(delta) = 2 E* sqrt(R delta), for the time-step estimate. */
UHPC_HD double uhpc_hertz_wall_stiffness(double R, double E, double nu, double delta)
{
    return 2.0 * E / (1.0 - nu * nu) * sqrt(R * delta);
}

#endif
