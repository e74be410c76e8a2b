/* Dense random sphere packing in a cylinder or prism.
 *
 * Algorithm (docs/model-geometry.md): N spheres are put at uniformly random positions in the
 * container (centres at least one radius from the walls), heavily overlapping, and the harmonic
 * overlap energy  E = sum_pairs (ri + rj - |xi - xj|)_+^2 / 2 + sum_walls (overlap)_+^2 / 2  is
 * minimised with FIRE 2.0 (Bitzek et al. 2006; Guenole et al. 2020, semi-implicit Euler, half-step
 * back-off on uphill motion) until the largest remaining overlap is below max_overlap * d. Below
 * the jamming density (~0.64 for equal frictionless spheres, less with walls) the energy goes to
 * zero, so the result is an overlap-free (to the tolerance) random packing at exactly the
 * requested density. Forces are gathered per particle over a Verlet list built on a cell grid;
 * every reduction is summed in fixed blocks, so results are bit-identical for any thread count. */
#include "geom_internal.h"
#include "uhpc/core.h"

#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define BLOCK 1024

typedef struct {
    int shape;
    double R;          /* cylinder radius */
    double hx, hy, H;  /* prism half-widths, height */
} container;

typedef struct {
    size_t n;
    double *x, *r;
    double cw[3];     /* cell edge per axis (>= largest cut-off) */
    double lo[3];
    int nc[3];
    size_t *cstart, *cidx, *cell;
    size_t *nstart;   /* [n+1] Verlet list offsets */
    int32_t *nbr;
    size_t ncap;
    double skin;
    double *xref;
} vlist;

static double cdist(const container *c, const double *x, double r, double *f)
{
    /* wall forces on one particle; returns its largest wall overlap */
    double m = 0, d;
    if (c->shape == UHPC_SPECIMEN_CYLINDER) {
        double rho = sqrt(x[0] * x[0] + x[1] * x[1]);
        d = rho + r - c->R;
        if (d > 0 && rho > 0) {
            f[0] -= d * x[0] / rho;
            f[1] -= d * x[1] / rho;
            m = d;
        }
    } else {
        d = x[0] + r - c->hx;
        if (d > 0) {
            f[0] -= d;
            m = fmax(m, d);
        }
        d = r - c->hx - x[0];
        if (d > 0) {
            f[0] += d;
            m = fmax(m, d);
        }
        d = x[1] + r - c->hy;
        if (d > 0) {
            f[1] -= d;
            m = fmax(m, d);
        }
        d = r - c->hy - x[1];
        if (d > 0) {
            f[1] += d;
            m = fmax(m, d);
        }
    }
    d = r - x[2];
    if (d > 0) {
        f[2] += d;
        m = fmax(m, d);
    }
    d = x[2] + r - c->H;
    if (d > 0) {
        f[2] -= d;
        m = fmax(m, d);
    }
    return m;
}

static size_t cell_of(const vlist *L, const double *x)
{
    int q[3];
    for (int k = 0; k < 3; k++) {
        q[k] = (int)floor((x[k] - L->lo[k]) / L->cw[k]);
        q[k] = q[k] < 0 ? 0 : q[k] >= L->nc[k] ? L->nc[k] - 1 : q[k];
    }
    return ((size_t)q[2] * L->nc[1] + q[1]) * L->nc[0] + q[0];
}

static int vlist_build(vlist *L)
{
    size_t n = L->n, ncell = (size_t)L->nc[0] * L->nc[1] * L->nc[2];
    memset(L->cstart, 0, (ncell + 1) * sizeof(size_t));
    for (size_t i = 0; i < n; i++) {
        L->cell[i] = cell_of(L, L->x + 3 * i);
        L->cstart[L->cell[i] + 1]++;
    }
    for (size_t c = 0; c < ncell; c++)
        L->cstart[c + 1] += L->cstart[c];
    /* counting sort keeps particle order within a cell, so the lists are deterministic */
    size_t *fill = malloc(ncell * sizeof(size_t));
    if (!fill)
        return uhpc_error_set(UHPC_ENOMEM, "out of memory building the neighbour list");
    memcpy(fill, L->cstart, ncell * sizeof(size_t));
    for (size_t i = 0; i < n; i++)
        L->cidx[fill[L->cell[i]]++] = i;
    free(fill);
    for (int pass = 0; pass < 2; pass++) {
#pragma omp parallel for schedule(static)
        for (size_t i = 0; i < n; i++) {
            const double *xi = L->x + 3 * i;
            size_t c = L->cell[i];
            int q[3] = {(int)(c % L->nc[0]), (int)((c / L->nc[0]) % L->nc[1]),
                        (int)(c / ((size_t)L->nc[0] * L->nc[1]))};
            size_t cnt = 0, o = pass ? L->nstart[i] : 0;
            for (int dz = -1; dz <= 1; dz++) {
                int z = q[2] + dz;
                if (z < 0 || z >= L->nc[2])
                    continue;
                for (int dy = -1; dy <= 1; dy++) {
                    int y = q[1] + dy;
                    if (y < 0 || y >= L->nc[1])
                        continue;
                    for (int dx = -1; dx <= 1; dx++) {
                        int xx = q[0] + dx;
                        if (xx < 0 || xx >= L->nc[0])
                            continue;
                        size_t cc = ((size_t)z * L->nc[1] + y) * L->nc[0] + xx;
                        for (size_t t = L->cstart[cc]; t < L->cstart[cc + 1]; t++) {
                            size_t j = L->cidx[t];
                            if (j == i)
                                continue;
                            const double *xj = L->x + 3 * j;
                            double ddx = xi[0] - xj[0], ddy = xi[1] - xj[1], ddz = xi[2] - xj[2];
                            double cut = L->r[i] + L->r[j] + L->skin;
                            if (ddx * ddx + ddy * ddy + ddz * ddz < cut * cut) {
                                if (pass)
                                    L->nbr[o + cnt] = (int32_t)j;
                                cnt++;
                            }
                        }
                    }
                }
            }
            if (!pass)
                L->nstart[i + 1] = cnt;
        }
        if (!pass) {
            L->nstart[0] = 0;
            for (size_t i = 0; i < n; i++)
                L->nstart[i + 1] += L->nstart[i];
            size_t need = L->nstart[n];
            if (need > L->ncap) {
                free(L->nbr);
                L->ncap = need + need / 4 + 16;
                L->nbr = malloc(L->ncap * sizeof(int32_t));
                if (!L->nbr) {
                    L->ncap = 0;
                    return uhpc_error_set(UHPC_ENOMEM,
                                          "out of memory for %zu neighbour entries", need);
                }
            }
        }
    }
    memcpy(L->xref, L->x, 3 * n * sizeof(double));
    return 0;
}

/* Forces into f; per-block maximum and sum of overlaps into bmax/bsum (particle pairs counted
 * once per particle, walls once). */
static void forces(const vlist *L, const container *c, double *f, double *bmax, double *bsum,
                   size_t nblk)
{
#pragma omp parallel for schedule(static)
    for (size_t b = 0; b < nblk; b++) {
        size_t i0 = b * BLOCK, i1 = i0 + BLOCK < L->n ? i0 + BLOCK : L->n;
        double mx = 0, sm = 0;
        for (size_t i = i0; i < i1; i++) {
            const double *xi = L->x + 3 * i;
            double fi[3] = {0, 0, 0}, ri = L->r[i];
            for (size_t t = L->nstart[i]; t < L->nstart[i + 1]; t++) {
                size_t j = (size_t)L->nbr[t];
                const double *xj = L->x + 3 * j;
                double dx = xi[0] - xj[0], dy = xi[1] - xj[1], dz = xi[2] - xj[2];
                double s = ri + L->r[j];
                double d2 = dx * dx + dy * dy + dz * dz;
                if (d2 >= s * s)
                    continue;
                double d = sqrt(d2), ov = s - d;
                if (d > 0) {
                    double k = ov / d;
                    fi[0] += k * dx;
                    fi[1] += k * dy;
                    fi[2] += k * dz;
                }
                mx = fmax(mx, ov);
                sm += 0.5 * ov;
            }
            double w = cdist(c, xi, ri, fi);
            mx = fmax(mx, w);
            sm += w;
            f[3 * i] = fi[0];
            f[3 * i + 1] = fi[1];
            f[3 * i + 2] = fi[2];
        }
        bmax[b] = mx;
        bsum[b] = sm;
    }
}

/* Deterministic dot products: per-block partial sums, added in block order. */
static double bdot(const double *a, const double *b, size_t n3, double *part, size_t nblk)
{
#pragma omp parallel for schedule(static)
    for (size_t k = 0; k < nblk; k++) {
        size_t i0 = k * 3 * BLOCK, i1 = i0 + 3 * BLOCK < n3 ? i0 + 3 * BLOCK : n3;
        double s = 0;
        for (size_t i = i0; i < i1; i++)
            s += a[i] * b[i];
        part[k] = s;
    }
    double s = 0;
    for (size_t k = 0; k < nblk; k++)
        s += part[k];
    return s;
}

void uhpc_sphere_pack_free(uhpc_sphere_pack *p)
{
    free(p->pos);
    free(p->radius);
    p->pos = p->radius = NULL;
    p->n = 0;
}

static void vlist_free(vlist *L)
{
    free(L->cstart);
    free(L->cidx);
    free(L->cell);
    free(L->nstart);
    free(L->nbr);
    free(L->xref);
}

int uhpc_sphere_pack_run(const uhpc_sphere_pack_spec *sp, uhpc_sphere_pack *out)
{
    memset(out, 0, sizeof *out);
    double d = sp->diameter, s = sp->spread;
    if (!(d > 0))
        return uhpc_error_set(UHPC_ERANGE, "particle diameter %g must be > 0", d);
    if (!(s >= 0 && s < 1))
        return uhpc_error_set(UHPC_ERANGE, "particle size spread %g must be in [0, 1)", s);
    container c = {.shape = sp->shape};
    double V = uhpc_specimen_volume(sp->shape, sp->dims);
    if (sp->shape == UHPC_SPECIMEN_CYLINDER) {
        c.R = 0.5 * sp->dims[0];
        c.H = sp->dims[1];
    } else {
        c.hx = 0.5 * sp->dims[0];
        c.hy = 0.5 * sp->dims[1];
        c.H = sp->dims[2];
    }
    double dmax = d * (1 + s), dmin = d * (1 - s);
    double mind = sp->shape == UHPC_SPECIMEN_CYLINDER ? fmin(2 * c.R, c.H)
                                                       : fmin(2 * c.hx, fmin(2 * c.hy, c.H));
    if (mind < 2 * dmax)
        return uhpc_error_set(UHPC_ERANGE,
                              "specimen (smallest dimension %g mm) must be at least two particle "
                              "diameters (%g mm) across",
                              mind * 1e3, dmax * 1e3);
    /* E[d^3] of the uniform diameter distribution on [dmin, dmax] */
    double ed3 = s > 0 ? (pow(dmax, 4) - pow(dmin, 4)) / (4 * (dmax - dmin)) : d * d * d;
    size_t n = sp->nparticles;
    if (!n) {
        if (!(sp->density > 0 && sp->density < 0.66))
            return uhpc_error_set(UHPC_ERANGE,
                                  "packing density %g: expected 0 < density < 0.66 (random close "
                                  "packing of equal spheres is ~0.64)",
                                  sp->density);
        n = (size_t)llround(sp->density * V / (M_PI / 6 * ed3));
    }
    if (n < 1 || n > 200000000)
        return uhpc_error_set(UHPC_ERANGE, "%zu particles: expected 1 .. 2e8", n);
    if (n * (M_PI / 6 * ed3) / V > 0.66)
        return uhpc_error_set(UHPC_ERANGE,
                              "%zu particles of %g mm fill %.3f of the specimen; a random packing "
                              "cannot exceed ~0.64",
                              n, d * 1e3, n * (M_PI / 6 * ed3) / V);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    double *x = malloc(3 * n * sizeof(double)), *r = malloc(n * sizeof(double));
    double *v = calloc(3 * n, sizeof(double)), *f = malloc(3 * n * sizeof(double));
    size_t nblk = (n + BLOCK - 1) / BLOCK;
    double *bmax = malloc(nblk * sizeof(double)), *bsum = malloc(nblk * sizeof(double));
    vlist L = {0};
    int rc = -1;
    if (!rng || !x || !r || !v || !f || !bmax || !bsum) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory packing %zu particles", n);
        goto done;
    }
    gsl_rng_set(rng, (unsigned long)uhpc_stream_seed(sp->seed, UHPC_STREAM_PACK));
    for (size_t i = 0; i < n; i++) {
        r[i] = 0.5 * (s > 0 ? dmin + (dmax - dmin) * gsl_rng_uniform(rng) : d);
        double *p = x + 3 * i;
        if (sp->shape == UHPC_SPECIMEN_CYLINDER) {
            double rho = (c.R - r[i]) * sqrt(gsl_rng_uniform(rng));
            double th = 2 * M_PI * gsl_rng_uniform(rng);
            p[0] = rho * cos(th);
            p[1] = rho * sin(th);
        } else {
            p[0] = (2 * gsl_rng_uniform(rng) - 1) * (c.hx - r[i]);
            p[1] = (2 * gsl_rng_uniform(rng) - 1) * (c.hy - r[i]);
        }
        p[2] = r[i] + (c.H - 2 * r[i]) * gsl_rng_uniform(rng);
    }
    L.n = n;
    L.x = x;
    L.r = r;
    L.skin = 0.15 * d;
    double cut = dmax + L.skin;
    double lo[3] = {-(c.shape == UHPC_SPECIMEN_CYLINDER ? c.R : c.hx),
                    -(c.shape == UHPC_SPECIMEN_CYLINDER ? c.R : c.hy), 0};
    double hi[3] = {-lo[0], -lo[1], c.H};
    for (int k = 0; k < 3; k++) {
        /* cells at least one cut-off wide, so the 27 surrounding cells hold every neighbour */
        L.lo[k] = lo[k];
        L.nc[k] = (int)floor((hi[k] - lo[k]) / cut);
        if (L.nc[k] < 1)
            L.nc[k] = 1;
        L.cw[k] = (hi[k] - lo[k]) / L.nc[k];
    }
    size_t ncell = (size_t)L.nc[0] * L.nc[1] * L.nc[2];
    L.cstart = malloc((ncell + 1) * sizeof(size_t));
    L.cidx = malloc(n * sizeof(size_t));
    L.cell = malloc(n * sizeof(size_t));
    L.nstart = malloc((n + 1) * sizeof(size_t));
    L.xref = malloc(3 * n * sizeof(double));
    if (!L.cstart || !L.cidx || !L.cell || !L.nstart || !L.xref) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory for the cell grid");
        goto done;
    }
    /* spatial order (cell by cell) keeps neighbours close in memory */
    if (vlist_build(&L))
        goto done;
    {
        double *x2 = malloc(3 * n * sizeof(double)), *r2 = malloc(n * sizeof(double));
        if (!x2 || !r2) {
            free(x2);
            free(r2);
            uhpc_error_set(UHPC_ENOMEM, "out of memory sorting particles");
            goto done;
        }
        for (size_t t = 0; t < n; t++) {
            size_t i = L.cidx[t];
            memcpy(x2 + 3 * t, x + 3 * i, 3 * sizeof(double));
            r2[t] = r[i];
        }
        free(x);
        free(r);
        x = L.x = x2;
        r = L.r = r2;
    }
    if (vlist_build(&L))
        goto done;
    /* FIRE 2.0 (k = m = 1; time in units of sqrt(m/k), independent of the length unit) */
    const double dt0 = 0.05, dtmax = 0.5, dtmin = 0.001, finc = 1.1, fdec = 0.5, a0 = 0.1,
                 fa = 0.99;
    const int ndelay = 5;
    double dt = dt0, alpha = a0, tol = sp->max_overlap * d;
    int trace = getenv("UHPC_PACK_TRACE") != NULL;
    int npos = 0, it = 0, maxit = sp->max_iter > 0 ? sp->max_iter : 20000;
    double mx = INFINITY, half2 = 0.25 * L.skin * L.skin;
    uhpc_progress pr;
    uhpc_progress_start(&pr, "packing", maxit, uhpc_quiet);
    for (it = 0; it < maxit; it++) {
        forces(&L, &c, f, bmax, bsum, nblk);
        mx = 0;
        for (size_t b = 0; b < nblk; b++)
            mx = fmax(mx, bmax[b]);
        if (mx < tol)
            break;
        if (trace && it % 25 == 0)
            fprintf(stderr, "fire %d max_overlap %.4g d dt %.3g alpha %.3g\n", it, mx / d, dt,
                    alpha);
        if (uhpc_interrupted()) {
            uhpc_error_set(UHPC_EINTERRUPTED, "packing interrupted");
            goto done;
        }
        double P = bdot(f, v, 3 * n, bsum, nblk);
        if (P > 0) {
            if (++npos > ndelay) {
                dt = fmin(dt * finc, dtmax);
                alpha *= fa;
            }
        } else {
            npos = 0;
            dt = fmax(dt * fdec, dtmin);
            alpha = a0;
#pragma omp parallel for schedule(static)
            for (size_t k = 0; k < 3 * n; k++) {
                x[k] -= 0.5 * dt * v[k];
                v[k] = 0;
            }
        }
#pragma omp parallel for schedule(static)
        for (size_t k = 0; k < 3 * n; k++)
            v[k] += dt * f[k];
        double vn = sqrt(bdot(v, v, 3 * n, bsum, nblk)), fn = sqrt(bdot(f, f, 3 * n, bsum, nblk));
        double mix = fn > 0 ? alpha * vn / fn : 0;
        /* a step never moves a particle by more than a quarter skin: keeps the list valid */
        double cap = 0.25 * L.skin / dt;
#pragma omp parallel for schedule(static)
        for (size_t i = 0; i < n; i++) {
            double *vi = v + 3 * i;
            const double *fi = f + 3 * i;
            double sp2 = 0;
            for (int k = 0; k < 3; k++) {
                vi[k] = (1 - alpha) * vi[k] + mix * fi[k];
                sp2 += vi[k] * vi[k];
            }
            if (sp2 > cap * cap) {
                double sc = cap / sqrt(sp2);
                for (int k = 0; k < 3; k++)
                    vi[k] *= sc;
            }
            for (int k = 0; k < 3; k++)
                x[3 * i + k] += dt * vi[k];
        }
        /* rebuild when some particle moved more than half the skin since the last build */
        int need = 0;
#pragma omp parallel for schedule(static) reduction(| : need)
        for (size_t i = 0; i < n; i++) {
            double a = x[3 * i] - L.xref[3 * i], b = x[3 * i + 1] - L.xref[3 * i + 1],
                   e = x[3 * i + 2] - L.xref[3 * i + 2];
            if (a * a + b * b + e * e > half2)
                need = 1;
        }
        if (need) {
            if (vlist_build(&L))
                goto done;
            out->rebuilds++;
        }
        if ((it & 63) == 0)
            uhpc_progress_update(&pr, it);
    }
    uhpc_progress_finish(&pr);
    out->iterations = it;
    out->max_overlap = mx / d;
    if (!(mx < tol)) {
        uhpc_error_set(UHPC_ERANGE,
                       "packing did not converge: largest overlap %.3g d after %d iterations "
                       "(tolerance %.3g d); lower the packing density or raise --max-iter",
                       mx / d, it, sp->max_overlap);
        goto done;
    }
    /* final order by cell of the final positions, then statistics */
    if (vlist_build(&L))
        goto done;
    {
        double *x2 = malloc(3 * n * sizeof(double)), *r2 = malloc(n * sizeof(double));
        if (!x2 || !r2) {
            free(x2);
            free(r2);
            uhpc_error_set(UHPC_ENOMEM, "out of memory sorting particles");
            goto done;
        }
        for (size_t t = 0; t < n; t++) {
            size_t i = L.cidx[t];
            memcpy(x2 + 3 * t, x + 3 * i, 3 * sizeof(double));
            r2[t] = r[i];
        }
        free(x);
        free(r);
        x = L.x = x2;
        r = L.r = r2;
    }
    if (vlist_build(&L))
        goto done;
    double sumov = 0, vs = 0;
    size_t contacts = 0, npairov = 0;
    for (size_t i = 0; i < n; i++) {
        vs += M_PI / 6 * 8 * r[i] * r[i] * r[i];
        for (size_t t = L.nstart[i]; t < L.nstart[i + 1]; t++) {
            size_t j = (size_t)L.nbr[t];
            if (j <= i)
                continue;
            double dx = x[3 * i] - x[3 * j], dy = x[3 * i + 1] - x[3 * j + 1],
                   dz = x[3 * i + 2] - x[3 * j + 2];
            double gap = sqrt(dx * dx + dy * dy + dz * dz) - r[i] - r[j];
            if (gap < 1e-3 * d)
                contacts++;
            if (gap < 0) {
                sumov -= gap;
                npairov++;
            }
        }
    }
    out->n = n;
    out->pos = x;
    out->radius = r;
    x = r = NULL;
    out->density = vs / V;
    out->coordination = 2.0 * contacts / n;
    out->mean_overlap = npairov ? sumov / npairov / d : 0;
    rc = 0;
done:
    vlist_free(&L);
    free(x);
    free(r);
    free(v);
    free(f);
    free(bmax);
    free(bsum);
    if (rng)
        gsl_rng_free(rng);
    return rc;
}
