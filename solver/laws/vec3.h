/* Small 3-vector type for the laws (a double3 that both C and CUDA understand). */
#ifndef UHPC_LAWS_VEC3_H
#define UHPC_LAWS_VEC3_H

#include "hd.h"
#include <math.h>

typedef struct {
    double x, y, z;
} uhpc_v3;

UHPC_HD uhpc_v3 v3_make(double x, double y, double z)
{
    uhpc_v3 r = {x, y, z};
    return r;
}
UHPC_HD uhpc_v3 v3_load(const double *p)
{
    return v3_make(p[0], p[1], p[2]);
}
UHPC_HD void v3_store(double *p, uhpc_v3 a)
{
    p[0] = a.x;
    p[1] = a.y;
    p[2] = a.z;
}
UHPC_HD uhpc_v3 v3_add(uhpc_v3 a, uhpc_v3 b)
{
    return v3_make(a.x + b.x, a.y + b.y, a.z + b.z);
}
UHPC_HD uhpc_v3 v3_sub(uhpc_v3 a, uhpc_v3 b)
{
    return v3_make(a.x - b.x, a.y - b.y, a.z - b.z);
}
UHPC_HD uhpc_v3 v3_scale(uhpc_v3 a, double s)
{
    return v3_make(a.x * s, a.y * s, a.z * s);
}
/* a + s b */
UHPC_HD uhpc_v3 v3_axpy(uhpc_v3 a, double s, uhpc_v3 b)
{
    return v3_make(a.x + s * b.x, a.y + s * b.y, a.z + s * b.z);
}
UHPC_HD double v3_dot(uhpc_v3 a, uhpc_v3 b)
{
    return a.x * b.x + a.y * b.y + a.z * b.z;
}
UHPC_HD uhpc_v3 v3_cross(uhpc_v3 a, uhpc_v3 b)
{
    return v3_make(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
UHPC_HD double v3_norm2(uhpc_v3 a)
{
    return v3_dot(a, a);
}
UHPC_HD double v3_norm(uhpc_v3 a)
{
    return sqrt(v3_dot(a, a));
}
UHPC_HD uhpc_v3 v3_zero(void)
{
    return v3_make(0, 0, 0);
}
/* component of a normal to the unit vector n */
UHPC_HD uhpc_v3 v3_tangential(uhpc_v3 a, uhpc_v3 n)
{
    return v3_axpy(a, -v3_dot(a, n), n);
}
/* Rotate a vector by the rotation that takes unit vector n0 onto unit vector n1 (Rodrigues with
 * the unnormalised axis k = n0 x n1: (1 - cos)/sin^2 = 1/(1 + cos), so no division by a small
 * sine is needed). Used to carry stored shear vectors along with a rotating bond or contact. */
UHPC_HD uhpc_v3 v3_rotate_onto(uhpc_v3 v, uhpc_v3 n0, uhpc_v3 n1)
{
    uhpc_v3 k = v3_cross(n0, n1);
    double c = v3_dot(n0, n1);
    if (c <= -0.999999)
        return v; /* axis flipped within one step: cannot happen physically; leave v unchanged */
    return v3_add(v3_add(v3_scale(v, c), v3_cross(k, v)), v3_scale(k, v3_dot(k, v) / (1.0 + c)));
}
/* sin and cos of phi. The bonds turn their stored vectors by the particles' mean spin each step
 * (laws/bond_common.h), an angle of order w dt ~ 1e-6 rad. There the Taylor polynomials to phi^5
 * and phi^4 leave out terms below 2^-69 of the result (|phi| < 2^-10) and agree with libm to one
 * ulp (test_bond_laws), in a few multiplications instead of the argument reduction and full-range
 * polynomials of sin and cos: 1.04x steps/s of the whole GPU step at paper scale (H200,
 * docs/benchmarks.md). Larger angles go to libm / CUDA. One function for the CPU
 * and the GPU, so both round the same. */
UHPC_HD void v3_sincos(double phi, double *s, double *c)
{
    if (fabs(phi) < 0x1p-10) {
        double p2 = phi * phi;
        *s = phi + phi * p2 * (-1.0 / 6.0 + p2 * (1.0 / 120.0));
        *c = 1.0 + p2 * (-0.5 + p2 * (1.0 / 24.0));
        return;
    }
    *s = sin(phi);
    *c = cos(phi);
}
/* Rotate v about the unit axis n by angle phi. */
UHPC_HD uhpc_v3 v3_rotate_about(uhpc_v3 v, uhpc_v3 n, double phi)
{
    double c, s;
    v3_sincos(phi, &s, &c);
    return v3_add(v3_add(v3_scale(v, c), v3_scale(v3_cross(n, v), s)),
                  v3_scale(n, v3_dot(n, v) * (1.0 - c)));
}

#endif
