/* Dense random sphere packing in a cylinder or prism.
 *
 * Algorithm (docs/model.md): N spheres are put at uniformly random positions in the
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
    double R;         /* cylinder radius */
    double hx, hy, H; /* prism half-widths, height */
} container;

typedef struct {
    size_t n;
    double *x, *r, *v; /* [3n], [n], [3n]: kept in cell order, re-sorted at every list build */
    double cw[3];      /* cell edge per axis (>= largest cut-off) */
    double lo[3];
    int nc[3];
    size_t *cstart, *cell, *perm;
    double *scratch; /* [4n] */
    int32_t *nbr;    /* [n * maxn] neighbours of particle i from i * maxn */
    int32_t *nn;     /* [n] neighbour counts */
    int maxn;
    double skin;
    double *xref;
    double *xr; /* [4n] x, y, z, r together: one cache line per neighbour */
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

/* permute a[n * w] into cell order (perm[new] = old) through the scratch buffer */
static void permute(double *a, int w, const size_t *perm, size_t n, double *tmp)
{
    for (size_t t = 0; t < n; t++)
        memcpy(tmp + (size_t)w * t, a + (size_t)w * perm[t], (size_t)w * sizeof(double));
    memcpy(a, tmp, (size_t)w * n * sizeof(double));
}

/* Sort particles by cell (counting sort: stable, so deterministic) and rebuild the Verlet lists:
 * all pairs closer than ri + rj + skin. */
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
    size_t *fill = malloc(ncell * sizeof(size_t));
    if (!fill)
        return uhpc_error_set(UHPC_ENOMEM, "out of memory building the neighbour list");
    memcpy(fill, L->cstart, ncell * sizeof(size_t));
    for (size_t i = 0; i < n; i++)
        L->perm[fill[L->cell[i]]++] = i;
    free(fill);
    permute(L->x, 3, L->perm, n, L->scratch);
    permute(L->r, 1, L->perm, n, L->scratch);
    permute(L->v, 3, L->perm, n, L->scratch);
    for (size_t i = 0; i < n; i++) {
        memcpy(L->xr + 4 * i, L->x + 3 * i, 3 * sizeof(double));
        L->xr[4 * i + 3] = L->r[i];
    }
    for (;;) {
        int over = 0;
        const int maxn = L->maxn;
#pragma omp parallel for schedule(dynamic, 1024) reduction(| : over) if (n >= uhpc_par_min())
        for (size_t i = 0; i < n; i++) {
            const double *xi = L->xr + 4 * i;
            size_t c = cell_of(L, xi);
            int q[3] = {(int)(c % L->nc[0]), (int)((c / L->nc[0]) % L->nc[1]),
                        (int)(c / ((size_t)L->nc[0] * L->nc[1]))};
            int cnt = 0;
            int32_t *out = L->nbr + i * (size_t)maxn;
            for (int dz = -1; dz <= 1; dz++) {
                int z = q[2] + dz;
                if (z < 0 || z >= L->nc[2])
                    continue;
                for (int dy = -1; dy <= 1; dy++) {
                    int y = q[1] + dy;
                    if (y < 0 || y >= L->nc[1])
                        continue;
                    int x0 = q[0] > 0 ? q[0] - 1 : 0, x1 = q[0] + 1 < L->nc[0] ? q[0] + 1 : q[0];
                    size_t row = ((size_t)z * L->nc[1] + y) * L->nc[0];
                    /* cells x0..x1 of a row are contiguous in the sorted order */
                    for (size_t j = L->cstart[row + x0]; j < L->cstart[row + x1 + 1]; j++) {
                        if (j == i)
                            continue;
                        const double *xj = L->xr + 4 * j;
                        double ddx = xi[0] - xj[0], ddy = xi[1] - xj[1], ddz = xi[2] - xj[2];
                        double cut = xi[3] + xj[3] + L->skin;
                        if (ddx * ddx + ddy * ddy + ddz * ddz < cut * cut) {
                            if (cnt < maxn)
                                out[cnt] = (int32_t)j;
                            cnt++;
                        }
                    }
                }
            }
            if (cnt > maxn)
                over = 1;
            L->nn[i] = cnt > maxn ? maxn : cnt;
        }
        if (!over)
            break;
        /* a particle had more neighbours than the stride: widen it and redo */
        free(L->nbr);
        L->maxn *= 2;
        L->nbr = malloc(n * (size_t)L->maxn * sizeof(int32_t));
        if (!L->nbr)
            return uhpc_error_set(UHPC_ENOMEM, "out of memory for %zu x %d neighbour entries", n,
                                  L->maxn);
    }
    memcpy(L->xref, L->x, 3 * n * sizeof(double));
    return 0;
}

/* Forces into f, fused with the per-block reductions FIRE needs: largest overlap, F.F, v.v and
 * v.F (block partial sums are added in block order, so the totals do not depend on threads). */
typedef struct {
    double mx, ff, vv, vf;
    int moved;
} blk;

static void forces(const vlist *L, const container *c, const double *v, double *f, blk *bk,
                   size_t nblk)
{
    const double *xr = L->xr;
#pragma omp parallel for schedule(dynamic, 1) if (L->n >= uhpc_par_min())
    for (size_t b = 0; b < nblk; b++) {
        size_t i0 = b * BLOCK, i1 = i0 + BLOCK < L->n ? i0 + BLOCK : L->n;
        double mx = 0, ff = 0, vv = 0, vf = 0;
        for (size_t i = i0; i < i1; i++) {
            const double *xi = xr + 4 * i;
            double fi[3] = {0, 0, 0}, ri = xi[3];
            const int32_t *nb = L->nbr + i * (size_t)L->maxn;
            for (int t = 0; t < L->nn[i]; t++) {
                const double *xj = xr + 4 * (size_t)nb[t];
                double dx = xi[0] - xj[0], dy = xi[1] - xj[1], dz = xi[2] - xj[2];
                double sr = ri + xj[3];
                double d2 = dx * dx + dy * dy + dz * dz;
                if (d2 >= sr * sr)
                    continue;
                double d = sqrt(d2), ov = sr - d;
                if (d > 0) {
                    double k = ov / d;
                    fi[0] += k * dx;
                    fi[1] += k * dy;
                    fi[2] += k * dz;
                }
                mx = ov > mx ? ov : mx;
            }
            double w = cdist(c, xi, ri, fi);
            mx = w > mx ? w : mx;
            const double *vi = v + 3 * i;
            for (int k = 0; k < 3; k++) {
                f[3 * i + k] = fi[k];
                ff += fi[k] * fi[k];
                vv += vi[k] * vi[k];
                vf += vi[k] * fi[k];
            }
        }
        bk[b].mx = mx;
        bk[b].ff = ff;
        bk[b].vv = vv;
        bk[b].vf = vf;
    }
}

/* FIRE 2.0 step for all particles (optionally after the half-step back-off), velocity mixing,
 * displacement cap, and the Verlet-list displacement check, in one pass. */
static void fire_update(vlist *L, const double *f, int reset, double dt, double alpha, double mix,
                        double cap, blk *bk, size_t nblk)
{
    double *x = L->x, *xr = L->xr, *v = L->v;
    const double half2 = 0.25 * L->skin * L->skin;
#pragma omp parallel for schedule(dynamic, 1) if (L->n >= uhpc_par_min())
    for (size_t b = 0; b < nblk; b++) {
        size_t i0 = b * BLOCK, i1 = i0 + BLOCK < L->n ? i0 + BLOCK : L->n;
        int moved = 0;
        for (size_t i = i0; i < i1; i++) {
            double *vi = v + 3 * i, *xi = x + 3 * i;
            const double *fi = f + 3 * i;
            double s2 = 0;
            for (int k = 0; k < 3; k++) {
                if (reset) {
                    xi[k] -= 0.5 * dt * vi[k];
                    vi[k] = 0;
                }
                vi[k] = (1 - alpha) * (vi[k] + dt * fi[k]) + mix * fi[k];
                s2 += vi[k] * vi[k];
            }
            if (s2 > cap * cap) {
                double sc = cap / sqrt(s2);
                for (int k = 0; k < 3; k++)
                    vi[k] *= sc;
            }
            double m2 = 0;
            for (int k = 0; k < 3; k++) {
                xi[k] += dt * vi[k];
                xr[4 * i + k] = xi[k];
                double e = xi[k] - L->xref[3 * i + k];
                m2 += e * e;
            }
            moved |= m2 > half2;
        }
        bk[b].moved = moved;
    }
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
    free(L->cell);
    free(L->perm);
    free(L->scratch);
    free(L->nbr);
    free(L->nn);
    free(L->xref);
    free(L->xr);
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
    blk *bk = malloc(nblk * sizeof *bk);
    vlist L = {0};
    int rc = -1;
    if (!rng || !x || !r || !v || !f || !bk) {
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
    L.v = v;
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
    L.maxn = 32;
    L.cstart = malloc((ncell + 1) * sizeof(size_t));
    L.cell = malloc(n * sizeof(size_t));
    L.perm = malloc(n * sizeof(size_t));
    L.scratch = malloc(4 * n * sizeof(double));
    L.nbr = malloc(n * (size_t)L.maxn * sizeof(int32_t));
    L.nn = malloc(n * sizeof(int32_t));
    L.xref = malloc(3 * n * sizeof(double));
    L.xr = malloc(4 * n * sizeof(double));
    if (!L.cstart || !L.cell || !L.perm || !L.scratch || !L.nbr || !L.nn || !L.xref || !L.xr) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory for the neighbour lists of %zu particles", n);
        goto done;
    }
    if (vlist_build(&L))
        goto done;
    /* FIRE 2.0 (k = m = 1; time in units of sqrt(m/k), independent of the length unit) */
    const double dt0 = 0.05, dtmax = 0.5, dtmin = 0.001, finc = 1.1, fdec = 0.5, a0 = 0.1,
                 fa = 0.99;
    const int ndelay = 5;
    double dt = dt0, alpha = a0, tol = sp->max_overlap * d;
    int trace = getenv("UHPC_PACK_TRACE") != NULL;
    double tforce = 0, tbuild = 0;
    int npos = 0, it = 0, maxit = sp->max_iter > 0 ? sp->max_iter : 20000;
    double mx = INFINITY, best = INFINITY, best_prev = INFINITY;
    uhpc_progress pr;
    /* progress: the largest overlap's way down to the tolerance on a log scale (FIRE shrinks it
     * roughly geometrically), so that the ETA follows the convergence, not max_iter */
    uhpc_progress_start(&pr, "packing", 1, uhpc_quiet);
    double mx0 = -1;
    for (it = 0; it < maxit; it++) {
        double tf0 = uhpc_now();
        forces(&L, &c, L.v, f, bk, nblk);
        tforce += uhpc_now() - tf0;
        double ff = 0, vv = 0, P = 0;
        mx = 0;
        for (size_t b = 0; b < nblk; b++) {
            mx = fmax(mx, bk[b].mx);
            ff += bk[b].ff;
            vv += bk[b].vv;
            P += bk[b].vf;
        }
        if (mx < tol)
            break;
        /* jammed: the largest overlap stopped shrinking (over 2500 iterations by less than 10 %):
         * more iterations will not help, so stop early with the same message */
        best = fmin(best, mx);
        if (it > 0 && it % 2500 == 0) {
            if (best > 0.9 * best_prev)
                break;
            best_prev = best;
        }
        if (trace && it % 25 == 0)
            fprintf(stderr, "fire %d max_overlap %.4g d dt %.3g alpha %.3g\n", it, mx / d, dt,
                    alpha);
        if (uhpc_interrupted()) {
            uhpc_error_set(UHPC_EINTERRUPTED, "packing interrupted");
            goto done;
        }
        int reset = 0;
        if (P > 0) {
            if (++npos > ndelay) {
                dt = fmin(dt * finc, dtmax);
                alpha *= fa;
            }
        } else {
            npos = 0;
            dt = fmax(dt * fdec, dtmin);
            alpha = a0;
            reset = 1;
        }
        /* |v + dt F|^2 of the semi-implicit Euler velocity, for the FIRE mixing term */
        double v2 = reset ? dt * dt * ff : vv + 2 * dt * P + dt * dt * ff;
        double mix = ff > 0 ? alpha * sqrt(fmax(v2, 0) / ff) : 0;
        /* a step never moves a particle by more than a quarter skin: keeps the list valid */
        fire_update(&L, f, reset, dt, alpha, mix, 0.25 * L.skin / dt, bk, nblk);
        int need = 0;
        for (size_t b = 0; b < nblk; b++)
            need |= bk[b].moved;
        if (need) {
            double tb0 = uhpc_now();
            if (vlist_build(&L))
                goto done;
            tbuild += uhpc_now() - tb0;
            out->rebuilds++;
        }
        if ((it & 63) == 0) {
            if (mx0 < 0)
                mx0 = mx;
            uhpc_progress_update(&pr, mx0 > tol && mx < mx0 ? log(mx0 / mx) / log(mx0 / tol) : 0);
        }
    }
    uhpc_progress_finish(&pr);
    if (trace)
        fprintf(stderr, "fire: %d iterations, forces %.2f s, %d list builds %.2f s\n", it, tforce,
                out->rebuilds, tbuild);
    out->iterations = it;
    out->max_overlap = mx / d;
    if (!(mx < tol)) {
        uhpc_error_set(UHPC_ERANGE,
                       "packing did not converge: largest overlap %.3g d after %d iterations "
                       "(tolerance %.3g d) at density %.4f; the packing jams near the walls of "
                       "small specimens: lower --packing-density (or raise --max-iter)",
                       mx / d, it, sp->max_overlap, n * (M_PI / 6 * ed3) / V);
        goto done;
    }
    /* final order: by cell of the final positions (vlist_build sorts), then statistics */
    if (vlist_build(&L))
        goto done;
    double sumov = 0, vs = 0;
    size_t contacts = 0, npairov = 0;
    for (size_t i = 0; i < n; i++) {
        vs += M_PI / 6 * 8 * r[i] * r[i] * r[i];
        for (int t = 0; t < L.nn[i]; t++) {
            size_t j = (size_t)L.nbr[i * (size_t)L.maxn + t];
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
    free(bk);
    if (rng)
        gsl_rng_free(rng);
    return rc;
}
