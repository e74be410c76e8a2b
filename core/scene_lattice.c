/* Regular bonded lattice specimens: exact geometry for analytic tests of the solver. */
#include "uhpc/core.h"
#include "uhpc/scene.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

int uhpc_scene_lattice(uhpc_scene *s, const uhpc_lattice_spec *sp)
{
    memset(s, 0, sizeof *s);
    double d = sp->diameter;
    if (!(d > 0) || !(sp->bond_ratio > 0) || sp->bond_ratio > 1)
        return uhpc_error_set(UHPC_ERANGE,
                              "lattice: diameter %g must be > 0 and bond ratio %g in (0, 1]", d,
                              sp->bond_ratio);
    double X = sp->shape == UHPC_SPECIMEN_CYLINDER ? sp->dims[0] : sp->dims[0];
    double Y = sp->shape == UHPC_SPECIMEN_CYLINDER ? sp->dims[0] : sp->dims[1];
    double Z = sp->shape == UHPC_SPECIMEN_CYLINDER ? sp->dims[1] : sp->dims[2];
    if (!(X >= d) || !(Y >= d) || !(Z >= d))
        return uhpc_error_set(UHPC_ERANGE,
                              "lattice: specimen %g x %g x %g m is smaller than one "
                              "particle of diameter %g m",
                              X, Y, Z, d);
    long nx = (long)floor(X / d + 1e-9), ny = (long)floor(Y / d + 1e-9),
         nz = (long)floor(Z / d + 1e-9);
    if ((double)nx * ny * nz > 5e7)
        return uhpc_error_set(UHPC_ETOOBIG, "lattice: %ld x %ld x %ld particles is too many", nx,
                              ny, nz);
    long *idx = malloc(sizeof(long) * nx * ny * nz);
    if (!idx)
        return uhpc_error_set(UHPC_ENOMEM, "lattice: out of memory");
    size_t np = 0;
    double cx = 0.5 * (nx - 1) * d, cy = 0.5 * (ny - 1) * d;
    double R = 0.5 * sp->dims[0];
    for (long k = 0; k < nz; k++)
        for (long j = 0; j < ny; j++)
            for (long i = 0; i < nx; i++) {
                long id = (k * ny + j) * nx + i;
                double x = i * d - cx, y = j * d - cy;
                int inside = 1;
                if (sp->shape == UHPC_SPECIMEN_CYLINDER)
                    inside = sqrt(x * x + y * y) + 0.5 * d <= R + 1e-12;
                idx[id] = inside ? (long)np++ : -1;
            }
    size_t nb = 0;
    for (long k = 0; k < nz; k++)
        for (long j = 0; j < ny; j++)
            for (long i = 0; i < nx; i++) {
                long id = (k * ny + j) * nx + i;
                if (idx[id] < 0)
                    continue;
                nb += (i + 1 < nx && idx[id + 1] >= 0) + (j + 1 < ny && idx[id + nx] >= 0) +
                      (k + 1 < nz && idx[id + nx * ny] >= 0);
            }
    if (uhpc_scene_alloc(s, np, nb)) {
        free(idx);
        return -1;
    }
    size_t b = 0;
    for (long k = 0; k < nz; k++)
        for (long j = 0; j < ny; j++)
            for (long i = 0; i < nx; i++) {
                long id = (k * ny + j) * nx + i;
                long p = idx[id];
                if (p < 0)
                    continue;
                s->pos[3 * p] = i * d - cx;
                s->pos[3 * p + 1] = j * d - cy;
                s->pos[3 * p + 2] = (k + 0.5) * d;
                s->radius[p] = 0.5 * d;
                long nbr[3] = {i + 1 < nx ? idx[id + 1] : -1, j + 1 < ny ? idx[id + nx] : -1,
                               k + 1 < nz ? idx[id + nx * ny] : -1};
                for (int q = 0; q < 3; q++)
                    if (nbr[q] >= 0) {
                        s->bi[b] = (int32_t)p;
                        s->bj[b] = (int32_t)nbr[q];
                        s->btype[b] = UHPC_BOND_BINDER;
                        s->d_init[b] = sp->bond_ratio * d;
                        s->L_init[b] = d;
                        s->delta_n[b] = s->bmat[UHPC_BOND_BINDER].delta_n;
                        s->delta_s[b] = s->bmat[UHPC_BOND_BINDER].delta_s;
                        b++;
                    }
            }
    free(idx);
    s->shape = sp->shape;
    memcpy(s->dims, sp->dims, sizeof s->dims);
    if (sp->shape == UHPC_SPECIMEN_CYLINDER)
        s->dims[2] = 0;
    s->z_bottom = 0;
    s->z_top = nz * d;
    return 0;
}

int uhpc_specimen_parse(const char *text, int *shape, double dims[3])
{
    double a = 0, b = 0, c = 0;
    char tail;
    dims[0] = dims[1] = dims[2] = 0;
    if (sscanf(text, "cylinder:%lf,%lf%c", &a, &b, &tail) == 2) {
        if (!(a > 0) || !(b > 0) || !(a <= 1e6) || !(b <= 1e6))
            return uhpc_error_set(
                UHPC_ERANGE, "specimen \"%s\": diameter and height must be > 0 .. 1e6 mm", text);
        *shape = UHPC_SPECIMEN_CYLINDER;
        dims[0] = a * 1e-3;
        dims[1] = b * 1e-3;
        return 0;
    }
    if (sscanf(text, "prism:%lf,%lf,%lf%c", &a, &b, &c, &tail) == 3) {
        if (!(a > 0) || !(b > 0) || !(c > 0) || !(a <= 1e6) || !(b <= 1e6) || !(c <= 1e6))
            return uhpc_error_set(UHPC_ERANGE, "specimen \"%s\": all edges must be > 0 .. 1e6 mm",
                                  text);
        *shape = UHPC_SPECIMEN_PRISM;
        dims[0] = a * 1e-3;
        dims[1] = b * 1e-3;
        dims[2] = c * 1e-3;
        return 0;
    }
    return uhpc_error_set(
        UHPC_EINVAL, "specimen \"%s\": expected cylinder:D,H or prism:X,Y,Z (millimetres)", text);
}
