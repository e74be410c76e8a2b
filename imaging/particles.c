/* Particle analysis: 8-connected components of equal label (paper Section 3.2, step 4: "particle
 * analysis (10 pixels or larger) to exclude negligibly small particles"). Two-pass union-find over
 * the raster; components are numbered in raster order of their first pixel, so the result is
 * deterministic. */
#include "uhpc/core.h"
#include "uhpc/imaging.h"

#include <stdlib.h>
#include <string.h>

static uint32_t uf_find(uint32_t *par, uint32_t a)
{
    while (par[a] != a) {
        par[a] = par[par[a]];
        a = par[a];
    }
    return a;
}

static void uf_union(uint32_t *par, uint32_t a, uint32_t b)
{
    a = uf_find(par, a);
    b = uf_find(par, b);
    if (a < b)
        par[b] = a;
    else if (b < a)
        par[a] = b;
}

int uhpc_particles_find(const uint8_t *lab, size_t W, size_t H, uhpc_particle_set *ps, int keep_map)
{
    memset(ps, 0, sizeof *ps);
    if ((double)W * H >= 4294967295.0)
        return uhpc_error_set(UHPC_ETOOBIG, "particle analysis: %zu x %zu pixels exceeds 2^32", W,
                              H);
    uint32_t *map = malloc(sizeof(uint32_t) * W * H);
    size_t cap = 1 << 16, np = 0;
    uint32_t *par = malloc(sizeof(uint32_t) * cap);
    if (!map || !par) {
        free(map);
        free(par);
        return uhpc_error_set(UHPC_ENOMEM, "particle analysis: out of memory (%zu x %zu)", W, H);
    }
    /* pass 1: provisional labels; neighbours already visited: W, NW, N, NE */
    for (size_t y = 0; y < H; y++) {
        const uint8_t *r = lab + y * W, *u = y ? r - W : NULL;
        uint32_t *m = map + y * W, *mu = y ? m - W : NULL;
        for (size_t x = 0; x < W; x++) {
            uint8_t v = r[x];
            uint32_t l = UINT32_MAX;
            if (x && r[x - 1] == v)
                l = m[x - 1];
            if (u) {
                if (x && u[x - 1] == v) {
                    if (l == UINT32_MAX)
                        l = mu[x - 1];
                    else
                        uf_union(par, l, mu[x - 1]);
                }
                if (u[x] == v) {
                    if (l == UINT32_MAX)
                        l = mu[x];
                    else
                        uf_union(par, l, mu[x]);
                }
                if (x + 1 < W && u[x + 1] == v) {
                    if (l == UINT32_MAX)
                        l = mu[x + 1];
                    else
                        uf_union(par, l, mu[x + 1]);
                }
            }
            if (l == UINT32_MAX) {
                if (np == cap) {
                    cap *= 2;
                    uint32_t *np2 = realloc(par, sizeof(uint32_t) * cap);
                    if (!np2) {
                        free(map);
                        free(par);
                        return uhpc_error_set(UHPC_ENOMEM, "particle analysis: out of memory");
                    }
                    par = np2;
                }
                par[np] = (uint32_t)np;
                l = (uint32_t)np++;
            }
            m[x] = l;
        }
    }
    /* compact: roots in increasing order = raster order of first pixel (a root is always the
     * smallest provisional label of its set) */
    for (size_t i = 0; i < np; i++)
        par[i] = uf_find(par, (uint32_t)i);
    size_t nc = 0;
    for (size_t i = 0; i < np; i++) {
        uint32_t r = par[i]; /* r <= i; par[r] already holds r's compact index when r < i */
        par[i] = r == i ? (uint32_t)nc++ : par[r];
    }
    uhpc_particle *p = calloc(nc ? nc : 1, sizeof *p);
    double *sx = calloc(nc ? nc : 1, sizeof(double)), *sy = calloc(nc ? nc : 1, sizeof(double));
    if (!p || !sx || !sy) {
        free(map), free(par), free(p), free(sx), free(sy);
        return uhpc_error_set(UHPC_ENOMEM, "particle analysis: out of memory for %zu particles",
                              nc);
    }
    for (size_t c = 0; c < nc; c++) {
        p[c].x0 = p[c].y0 = UINT32_MAX;
    }
    for (size_t y = 0; y < H; y++)
        for (size_t x = 0; x < W; x++) {
            uint32_t c = par[map[y * W + x]];
            map[y * W + x] = c;
            uhpc_particle *q = p + c;
            if (!q->area)
                q->phase = lab[y * W + x];
            q->area++;
            sx[c] += (double)x;
            sy[c] += (double)y;
            if (x < q->x0)
                q->x0 = (uint32_t)x;
            if (x > q->x1)
                q->x1 = (uint32_t)x;
            if (y < q->y0)
                q->y0 = (uint32_t)y;
            if (y > q->y1)
                q->y1 = (uint32_t)y;
        }
    for (size_t c = 0; c < nc; c++) {
        p[c].cx = sx[c] / (double)p[c].area;
        p[c].cy = sy[c] / (double)p[c].area;
    }
    free(sx);
    free(sy);
    free(par);
    ps->p = p;
    ps->n = nc;
    if (keep_map)
        ps->map = map;
    else
        free(map);
    return 0;
}

void uhpc_particles_free(uhpc_particle_set *ps)
{
    if (!ps)
        return;
    free(ps->p);
    free(ps->map);
    memset(ps, 0, sizeof *ps);
}
