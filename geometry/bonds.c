/* Solid bonds between near particles (paper Section 5.4: binder, ITZ and aggregate bonds). */
#include "geom_internal.h"
#include "uhpc/core.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static int bond_type(const uhpc_scene *s, size_t i, size_t j)
{
    int ai = s->phase[i] == UHPC_PHASE_AGGREGATE, aj = s->phase[j] == UHPC_PHASE_AGGREGATE;
    if (!ai && !aj)
        return UHPC_BOND_BINDER;
    if (ai && aj && s->grain[i] == s->grain[j])
        return UHPC_BOND_AGGREGATE;
    /* binder-aggregate, or two different grains touching through the matrix */
    return UHPC_BOND_ITZ;
}

static int cmp_i32(const void *a, const void *b)
{
    int32_t x = *(const int32_t *)a, y = *(const int32_t *)b;
    return (x > y) - (x < y);
}

int uhpc_bonds_build(uhpc_scene *s, double gap, double ratio)
{
    if (!(gap >= 0) || !isfinite(gap))
        return uhpc_error_set(UHPC_ERANGE, "bond-creation distance %g must be >= 0", gap);
    if (!(ratio > 0 && ratio <= 1))
        return uhpc_error_set(UHPC_ERANGE,
                              "bond ratio %g: expected 0 < ratio <= 1 (the bond diameter cannot "
                              "exceed the smaller particle, Section 5.2)",
                              ratio);
    size_t n = s->np;
    if (n > INT32_MAX)
        return uhpc_error_set(UHPC_ETOOBIG, "%zu particles exceed the int32 bond indices", n);
    if (n == 0)
        return uhpc_scene_resize_bonds(s, 0);
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    double rmax = 0;
    for (size_t i = 0; i < n; i++) {
        for (int k = 0; k < 3; k++) {
            lo[k] = fmin(lo[k], s->pos[3 * i + k]);
            hi[k] = fmax(hi[k], s->pos[3 * i + k]);
        }
        rmax = fmax(rmax, s->radius[i]);
    }
    double cut = 2 * rmax + gap;
    int nc[3];
    double cw[3];
    for (int k = 0; k < 3; k++) {
        nc[k] = (int)floor((hi[k] - lo[k]) / cut);
        if (nc[k] < 1)
            nc[k] = 1;
        if (nc[k] > 2048)
            nc[k] = 2048;
        cw[k] = (hi[k] - lo[k]) / nc[k];
        if (!(cw[k] > 0))
            cw[k] = cut;
    }
    size_t ncell = (size_t)nc[0] * nc[1] * nc[2];
    size_t *cstart = calloc(ncell + 1, sizeof(size_t)), *cidx = malloc(n * sizeof(size_t));
    size_t *cell = malloc(n * sizeof(size_t)), *bstart = malloc((n + 1) * sizeof(size_t));
    int rc = -1;
    if (!cstart || !cidx || !cell || !bstart) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory building bonds for %zu particles", n);
        goto done;
    }
    for (size_t i = 0; i < n; i++) {
        int q[3];
        for (int k = 0; k < 3; k++) {
            q[k] = (int)floor((s->pos[3 * i + k] - lo[k]) / cw[k]);
            q[k] = q[k] < 0 ? 0 : q[k] >= nc[k] ? nc[k] - 1 : q[k];
        }
        cell[i] = ((size_t)q[2] * nc[1] + q[1]) * nc[0] + q[0];
        cstart[cell[i] + 1]++;
    }
    for (size_t c = 0; c < ncell; c++)
        cstart[c + 1] += cstart[c];
    {
        size_t *fill = malloc(ncell * sizeof(size_t));
        if (!fill) {
            uhpc_error_set(UHPC_ENOMEM, "out of memory building bonds");
            goto done;
        }
        memcpy(fill, cstart, ncell * sizeof(size_t));
        for (size_t i = 0; i < n; i++)
            cidx[fill[cell[i]]++] = i;
        free(fill);
    }
    /* pass 0 counts the partners j > i of every i, pass 1 writes them (sorted by j) */
    for (int pass = 0; pass < 2; pass++) {
#pragma omp parallel for schedule(dynamic, 256)
        for (size_t i = 0; i < n; i++) {
            const double *xi = s->pos + 3 * i;
            size_t c = cell[i];
            int q[3] = {(int)(c % nc[0]), (int)((c / nc[0]) % nc[1]),
                        (int)(c / ((size_t)nc[0] * nc[1]))};
            size_t cnt = 0, o = pass ? bstart[i] : 0;
            for (int dz = -1; dz <= 1; dz++) {
                int z = q[2] + dz;
                if (z < 0 || z >= nc[2])
                    continue;
                for (int dy = -1; dy <= 1; dy++) {
                    int y = q[1] + dy;
                    if (y < 0 || y >= nc[1])
                        continue;
                    for (int dx = -1; dx <= 1; dx++) {
                        int xx = q[0] + dx;
                        if (xx < 0 || xx >= nc[0])
                            continue;
                        size_t cc = ((size_t)z * nc[1] + y) * nc[0] + xx;
                        for (size_t t = cstart[cc]; t < cstart[cc + 1]; t++) {
                            size_t j = cidx[t];
                            if (j <= i)
                                continue;
                            const double *xj = s->pos + 3 * j;
                            double ax = xi[0] - xj[0], ay = xi[1] - xj[1], az = xi[2] - xj[2];
                            double lim = s->radius[i] + s->radius[j] + gap;
                            double d2 = ax * ax + ay * ay + az * az;
                            if (d2 < lim * lim) {
                                if (pass)
                                    s->bj[o + cnt] = (int32_t)j;
                                cnt++;
                            }
                        }
                    }
                }
            }
            if (pass) {
                qsort(s->bj + o, cnt, sizeof(int32_t), cmp_i32);
                for (size_t t = 0; t < cnt; t++) {
                    size_t b = o + t, j = (size_t)s->bj[b];
                    const double *xj = s->pos + 3 * j;
                    double ax = xi[0] - xj[0], ay = xi[1] - xj[1], az = xi[2] - xj[2];
                    int ty = bond_type(s, i, j);
                    s->bi[b] = (int32_t)i;
                    s->btype[b] = (uint8_t)ty;
                    s->L_init[b] = sqrt(ax * ax + ay * ay + az * az);
                    s->d_init[b] = ratio * 2 * fmin(s->radius[i], s->radius[j]);
                    s->delta_n[b] = s->bmat[ty].delta_n;
                    s->delta_s[b] = s->bmat[ty].delta_s;
                }
            } else
                bstart[i + 1] = cnt;
        }
        if (!pass) {
            bstart[0] = 0;
            for (size_t i = 0; i < n; i++)
                bstart[i + 1] += bstart[i];
            if (uhpc_scene_resize_bonds(s, bstart[n]))
                goto done;
        }
    }
    rc = 0;
done:
    free(cstart);
    free(cidx);
    free(cell);
    free(bstart);
    return rc;
}
