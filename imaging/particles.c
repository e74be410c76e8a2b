/* Particle analysis: 8-connected components of equal label (paper Section 3.2, step 4: "particle
 * analysis (10 pixels or larger) to exclude negligibly small particles"). Two-pass union-find over
 * the raster; components are numbered in raster order of their first pixel, so the result is
 * deterministic. */
#include "uhpc/core.h"
#include "uhpc/imaging.h"
#include "particles_private.h"

#include <math.h>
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

/* ---- shape measures (FIJI's Analyze Particles: Perimeter, Circ., Feret, MinFeret, AR) ---- */

/* Outer outline of component c (pixel-edge polygon, inside on the right going round; y down),
 * traced from the top-left corner of its raster-first pixel (sx, sy), always a turning vertex,
 * with the 8-connected rule:
 * at each vertex, left pixel ahead inside -> turn left, else right pixel ahead inside ->
 * straight, else turn right. Appends the turning vertices to (vx, vy). */
static int trace_outline(const uint32_t *map, size_t W, size_t H, uint32_t c, long sx, long sy,
                         long **vx, long **vy, size_t *nv, size_t *cap)
{
    static const int DX[4] = {1, 0, -1, 0}, DY[4] = {0, 1, 0, -1}; /* E, S, W, N */
    /* pixel offsets (relative to the vertex) to the left and right of the edge ahead */
    static const int LX[4] = {0, 0, -1, -1}, LY[4] = {-1, 0, 0, -1};
    static const int RX[4] = {0, -1, -1, 0}, RY[4] = {0, 0, -1, -1};
#define INSIDE(X, Y)                                                                               \
    ((X) >= 0 && (Y) >= 0 && (X) < (long)W && (Y) < (long)H &&                                     \
     map[(size_t)(Y)*W + (size_t)(X)] == c)
    long x = sx, y = sy;
    int d = 0;
    *nv = 0;
    do {
        int nd;
        if (INSIDE(x + LX[d], y + LY[d]))
            nd = (d + 3) & 3;
        else if (INSIDE(x + RX[d], y + RY[d]))
            nd = d;
        else
            nd = (d + 1) & 3;
        if (nd != d || (x == sx && y == sy)) {
            if (*nv == *cap) {
                size_t nc = *cap ? 2 * *cap : 256;
                long *a = realloc(*vx, nc * sizeof *a),
                     *b = a ? realloc(*vy, nc * sizeof *b) : NULL;
                if (a)
                    *vx = a;
                if (!a || !b)
                    return uhpc_error_set(UHPC_ENOMEM, "particle outline: out of memory");
                *vy = b;
                *cap = nc;
            }
            (*vx)[*nv] = x, (*vy)[*nv] = y;
            (*nv)++;
        }
        d = nd;
        x += DX[d], y += DY[d];
    } while (!(x == sx && y == sy)); /* the start corner is passed once: its pixels above and to
                                      * the left are outside */
#undef INSIDE
    return 0;
}

/* ImageJ PolygonRoi.getTracedPerimeter: sum of the sides minus (2 - sqrt 2) per corner, a corner
 * being every vertex after a side longer than 1 and every other one along a staircase */
static double traced_perimeter(const long *xp, const long *yp, size_t n)
{
    long sumdx = 0, sumdy = 0, ncorners = 0;
    long dx1 = xp[0] - xp[n - 1], dy1 = yp[0] - yp[n - 1];
    long side1 = labs(dx1) + labs(dy1);
    int corner = 0;
    for (size_t i = 0; i < n; i++) {
        size_t ni = i + 1 == n ? 0 : i + 1;
        long dx2 = xp[ni] - xp[i], dy2 = yp[ni] - yp[i];
        sumdx += labs(dx1);
        sumdy += labs(dy1);
        long side2 = labs(dx2) + labs(dy2);
        if (side1 > 1 || !corner) {
            corner = 1;
            ncorners++;
        } else
            corner = 0;
        dx1 = dx2, dy1 = dy2, side1 = side2;
    }
    return (double)(sumdx + sumdy) - (double)ncorners * (2.0 - sqrt(2.0));
}

static long cross3(const long *o, const long *a, const long *b)
{
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
}

static int cmp_pt(const void *a, const void *b)
{
    const long *p = a, *q = b;
    return p[0] != q[0] ? (p[0] > q[0]) - (p[0] < q[0]) : (p[1] > q[1]) - (p[1] < q[1]);
}

/* Feret (largest distance between outline vertices) and MinFeret (smallest caliper width, over
 * the convex hull's edges) of the vertices pts[2 n] (sorted in place). */
static void feret(long *pts, size_t n, long *hull, double *out_max, double *out_min)
{
    qsort(pts, n, 2 * sizeof(long), cmp_pt);
    size_t k = 0;
    for (size_t i = 0; i < n; i++) { /* Andrew's monotone chain */
        while (k >= 2 && cross3(hull + 2 * (k - 2), hull + 2 * (k - 1), pts + 2 * i) <= 0)
            k--;
        hull[2 * k] = pts[2 * i], hull[2 * k + 1] = pts[2 * i + 1], k++;
    }
    for (size_t i = n - 1, t = k + 1; i-- > 0;) {
        while (k >= t && cross3(hull + 2 * (k - 2), hull + 2 * (k - 1), pts + 2 * i) <= 0)
            k--;
        hull[2 * k] = pts[2 * i], hull[2 * k + 1] = pts[2 * i + 1], k++;
    }
    if (k > 1)
        k--; /* the last point repeats the first */
    double dmax = 0, wmin = INFINITY;
    for (size_t i = 0; i < k; i++)
        for (size_t j = i + 1; j < k; j++) {
            double dx = (double)(hull[2 * j] - hull[2 * i]),
                   dy = (double)(hull[2 * j + 1] - hull[2 * i + 1]);
            dmax = fmax(dmax, dx * dx + dy * dy);
        }
    for (size_t i = 0; i < k; i++) {
        const long *a = hull + 2 * i, *b = hull + 2 * ((i + 1) % k);
        double ex = (double)(b[0] - a[0]), ey = (double)(b[1] - a[1]), el = hypot(ex, ey), w = 0;
        if (el == 0)
            continue;
        for (size_t j = 0; j < k; j++)
            w = fmax(
                w, fabs(ex * (double)(hull[2 * j + 1] - a[1]) - ey * (double)(hull[2 * j] - a[0])) /
                       el);
        wmin = fmin(wmin, w);
    }
    *out_max = sqrt(dmax);
    *out_min = isfinite(wmin) ? wmin : 0;
}

int uhpc_particles_shape_map(const uint32_t *map, size_t ncomp, size_t W, size_t H,
                             const uhpc_particle *rec, const uint32_t *comp, size_t n,
                             uhpc_particle_shape *out)
{
    int rc = -1;
    size_t cap = 0, nv = 0;
    uint32_t *kidx = malloc((ncomp ? ncomp : 1) * sizeof *kidx);
    double *mom = calloc(n ? 3 * n : 1, sizeof *mom); /* sxx, syy, sxy per particle */
    long *vx = NULL, *vy = NULL, *pts = NULL, *hull = NULL;
    if (!kidx || !mom) {
        uhpc_error_set(UHPC_ENOMEM, "particle shapes: out of memory");
        goto done;
    }
    for (size_t c = 0; c < ncomp; c++)
        kidx[c] = UINT32_MAX;
    for (size_t i = 0; i < n; i++)
        kidx[comp[i]] = (uint32_t)i;
    for (size_t y = 0; y < H; y++)
        for (size_t x = 0; x < W; x++) {
            uint32_t k = kidx[map[y * W + x]];
            if (k == UINT32_MAX)
                continue;
            double dx = (double)x - rec[k].cx, dy = (double)y - rec[k].cy;
            mom[3 * k] += dx * dx, mom[3 * k + 1] += dy * dy, mom[3 * k + 2] += dx * dy;
        }
    for (size_t i = 0; i < n; i++) {
        const uhpc_particle *q = rec + i;
        uhpc_particle_shape *s = out + i;
        long sy = q->y0, sx = q->x0;
        while (map[(size_t)sy * W + (size_t)sx] != comp[i])
            sx++;
        if (trace_outline(map, W, H, comp[i], sx, sy, &vx, &vy, &nv, &cap))
            goto done;
        s->perimeter = traced_perimeter(vx, vy, nv);
        double circ = 4 * M_PI * (double)q->area / (s->perimeter * s->perimeter);
        s->circularity = circ > 1 ? 1 : circ;
        long *np = realloc(pts, 2 * nv * sizeof *pts),
             *nh = np ? realloc(hull, 2 * (nv + 1) * sizeof *nh) : NULL;
        if (np)
            pts = np;
        if (!np || !nh) {
            uhpc_error_set(UHPC_ENOMEM, "particle shapes: out of memory");
            goto done;
        }
        hull = nh;
        for (size_t k = 0; k < nv; k++)
            pts[2 * k] = vx[k], pts[2 * k + 1] = vy[k];
        feret(pts, nv, hull, &s->feret, &s->min_feret);
        /* ImageJ's EllipseFitter: second moments with the 1/12 of a unit pixel added */
        double a = (double)q->area, xx = mom[3 * i] / a + 1.0 / 12,
               yy = mom[3 * i + 1] / a + 1.0 / 12, xy = mom[3 * i + 2] / a;
        double tr = 0.5 * (xx + yy), dd = sqrt(0.25 * (xx - yy) * (xx - yy) + xy * xy);
        s->aspect_ratio = sqrt((tr + dd) / (tr - dd));
        s->on_edge = q->x0 == 0 || q->y0 == 0 || q->x1 + 1 == W || q->y1 + 1 == H;
    }
    rc = 0;
done:
    free(kidx);
    free(mom);
    free(vx);
    free(vy);
    free(pts);
    free(hull);
    return rc;
}

int uhpc_particles_shape(const uint8_t *labels, size_t W, size_t H, const uhpc_particle_set *ps,
                         uhpc_particle_shape *out)
{
    uhpc_particle_set all;
    if (uhpc_particles_find(labels, W, H, &all, 1))
        return -1;
    int rc = -1;
    uint32_t *of = malloc((ps->n ? ps->n : 1) * sizeof *of);
    if (!of) {
        uhpc_error_set(UHPC_ENOMEM, "particle shapes: out of memory");
        goto done;
    }
    /* both lists are in raster order of the first pixel: match the records one by one */
    for (size_t i = 0, j = 0; i < ps->n; i++, j++) {
        const uhpc_particle *a = ps->p + i;
        while (j < all.n &&
               !(all.p[j].area == a->area && all.p[j].phase == a->phase && all.p[j].x0 == a->x0 &&
                 all.p[j].y0 == a->y0 && all.p[j].x1 == a->x1 && all.p[j].y1 == a->y1))
            j++;
        if (j == all.n) {
            uhpc_error_set(UHPC_EINVAL,
                           "particle shapes: particle %zu is no component of the labels", i);
            goto done;
        }
        of[i] = (uint32_t)j;
    }
    rc = uhpc_particles_shape_map(all.map, all.n, W, H, ps->p, of, ps->n, out);
done:
    free(of);
    uhpc_particles_free(&all);
    return rc;
}
