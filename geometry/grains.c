/* Grain grading, placement (random sequential addition on a voxel occupancy grid, largest first)
 * and particle classification (exact point-in-mesh). Choices: docs/model.md. */
#include "geom_internal.h"
#include "uhpc/core.h"

#include <errno.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---------------------------------------------------------------- grading */

static int grading_check(uhpc_grading *g, const char *what)
{
    if (g->n < 2)
        return uhpc_error_set(UHPC_EINVAL, "%s: a grading needs at least two sieve sizes", what);
    for (int i = 0; i < g->n; i++) {
        if (!(g->size[i] > 0) || !isfinite(g->size[i]))
            return uhpc_error_set(UHPC_ERANGE, "%s: sieve size %g mm must be > 0", what,
                                  g->size[i] * 1e3);
        if (i && !(g->size[i] > g->size[i - 1]))
            return uhpc_error_set(UHPC_ERANGE, "%s: sieve sizes must increase (%g mm after %g mm)",
                                  what, g->size[i] * 1e3, g->size[i - 1] * 1e3);
        if (i && g->passing[i] < g->passing[i - 1])
            return uhpc_error_set(UHPC_ERANGE,
                                  "%s: passing fraction must not decrease (%g at %g mm after %g)",
                                  what, g->passing[i], g->size[i] * 1e3, g->passing[i - 1]);
    }
    double p0 = g->passing[0], p1 = g->passing[g->n - 1];
    if (!(p1 > p0))
        return uhpc_error_set(UHPC_ERANGE, "%s: passing fraction does not grow over the sieves",
                              what);
    /* material finer than the smallest sieve is not represented: rescale to 0..1 */
    for (int i = 0; i < g->n; i++)
        g->passing[i] = (g->passing[i] - p0) / (p1 - p0);
    return 0;
}

int uhpc_grading_parse(const char *text, uhpc_grading *g)
{
    memset(g, 0, sizeof *g);
    double a, b;
    char tail;
    if (!strncmp(text, "fuller:", 7)) {
        /* Fuller-Thompson: passing (d / MAX)^N, sampled on 32 geometric steps (the curve is
         * linear between them); rescaled to 0 at MIN like any table */
        double nexp;
        if (sscanf(text + 7, "%lf,%lf,%lf%c", &nexp, &a, &b, &tail) != 3 || !(nexp > 0) ||
            !(a > 0) || !(b > a))
            return uhpc_error_set(UHPC_EINVAL,
                                  "grading \"%s\": expected fuller:N,MIN,MAX (N > 0, 0 < MIN < "
                                  "MAX, mm)",
                                  text);
        g->n = 33;
        for (int i = 0; i < g->n; i++) {
            double d = a * pow(b / a, i / 32.0);
            g->size[i] = d * 1e-3;
            g->passing[i] = pow(d / b, nexp);
        }
        g->size[g->n - 1] = b * 1e-3;
        g->passing[g->n - 1] = 1;
        return grading_check(g, text);
    }
    if (!strncmp(text, "sieve:", 6) || !strncmp(text, "linear:", 7)) {
        const char *nums = text + (text[0] == 's' ? 6 : 7);
        if (sscanf(nums, "%lf,%lf%c", &a, &b, &tail) != 2)
            return uhpc_error_set(
                UHPC_EINVAL, "grading \"%s\": expected sieve:MIN,MAX or linear:MIN,MAX (mm)", text);
        g->n = 2;
        g->size[0] = a * 1e-3;
        g->size[1] = b * 1e-3;
        g->passing[0] = 0;
        g->passing[1] = 1;
        return grading_check(g, text);
    }
    if (!strncmp(text, "table:", 6)) {
        const char *path = text + 6;
        FILE *f = fopen(path, "r");
        if (!f)
            return uhpc_error_set(errno == ENOENT ? UHPC_ENOTFOUND : UHPC_EIO,
                                  "%s: cannot open grading table", path);
        char line[512];
        int lineno = 0, pct = 0;
        while (fgets(line, sizeof line, f)) {
            lineno++;
            char *s = line;
            while (*s == ' ' || *s == '\t')
                s++;
            if (*s == '#' || *s == '\n' || *s == '\r' || *s == 0)
                continue;
            if (sscanf(s, "%lf , %lf", &a, &b) != 2) {
                if (g->n == 0 && lineno == 1)
                    continue; /* header */
                fclose(f);
                return uhpc_error_set(UHPC_EFORMAT,
                                      "%s: line %d: expected \"size_mm,passing\" (two numbers)",
                                      path, lineno);
            }
            if (g->n == UHPC_GRADING_MAX) {
                fclose(f);
                return uhpc_error_set(UHPC_ETOOBIG, "%s: more than %d sieve rows", path,
                                      UHPC_GRADING_MAX);
            }
            if (b > 1.0)
                pct = 1;
            g->size[g->n] = a * 1e-3;
            g->passing[g->n] = b;
            g->n++;
        }
        fclose(f);
        if (pct)
            for (int i = 0; i < g->n; i++)
                g->passing[i] *= 0.01;
        return grading_check(g, path);
    }
    return uhpc_error_set(UHPC_EINVAL,
                          "grading \"%s\": expected sieve:MIN,MAX, linear:MIN,MAX, "
                          "fuller:N,MIN,MAX or table:FILE",
                          text);
}

/* Draw a grain size from the number distribution that belongs to the volume grading: within a
 * segment the volume density is uniform in size, so the number density is proportional to
 * s^-3 (grain volume pi s^3 / 6). seg_lo..seg_hi restrict the segments used. */
static double draw_size(const uhpc_grading *g, gsl_rng *r, int seg_lo, int seg_hi, double cap)
{
    double w[UHPC_GRADING_MAX], tot = 0;
    for (int k = seg_lo; k < seg_hi; k++) {
        double a = g->size[k], b = g->size[k + 1], dp = g->passing[k + 1] - g->passing[k];
        w[k] = dp / (b - a) * 0.5 * (1.0 / (a * a) - 1.0 / (b * b));
        tot += w[k];
    }
    double u = gsl_rng_uniform(r) * tot;
    int k = seg_lo;
    for (; k < seg_hi - 1; k++) {
        if (u < w[k])
            break;
        u -= w[k];
    }
    double a = g->size[k], b = fmin(g->size[k + 1], fmax(cap, a)), v = gsl_rng_uniform(r);
    double ia = 1.0 / (a * a), ib = 1.0 / (b * b);
    return 1.0 / sqrt(ia - v * (ia - ib));
}

static int finest_segment(const uhpc_grading *g)
{
    for (int k = 0; k < g->n - 1; k++)
        if (g->passing[k + 1] > g->passing[k])
            return k;
    return 0;
}

/* requested volume fraction passing size x (linear between the sieves) */
double uhpc_grading_passing(const uhpc_grading *g, double x)
{
    if (x <= g->size[0])
        return g->passing[0];
    for (int k = 0; k < g->n - 1; k++)
        if (x <= g->size[k + 1])
            return g->passing[k] + (g->passing[k + 1] - g->passing[k]) * (x - g->size[k]) /
                                       (g->size[k + 1] - g->size[k]);
    return g->passing[g->n - 1];
}

/* The size s whose retained fraction 1 - P(s) equals (volume above it + half its own volume) /
 * target: f(s) = (1 - P(s)) Vt - above - v(s) share(s) / 2 falls strictly with s, so bisection
 * finds it. share > 0 is the grain's known inside share; otherwise, with a cut surface, the
 * expected one (grown_volume), else 1. */
static double grown_volume(int shape, const double d[3], double r);
static double tracked_size(const uhpc_grading *g, double Vt, double above,
                           const uhpc_grain_spec *cut, double V, double share)
{
    double a = g->size[0], b = g->size[g->n - 1];
    /* with a cut surface, volumes count inside the specimen: a grain's expected share there */
#define SHARE(x)                                                                                   \
    (share > 0 ? share : cut ? V / grown_volume(cut->shape, cut->dims, 0.5 * (x)) : 1.0)
#define F(x) ((1 - uhpc_grading_passing(g, x)) * Vt - above - M_PI / 12 * (x) * (x) * (x)*SHARE(x))
    if (F(a) <= 0)
        return a;
    for (int it = 0; it < 60; it++) {
        double m = 0.5 * (a + b);
        if (F(m) > 0)
            a = m;
        else
            b = m;
    }
#undef F
#undef SHARE
    return 0.5 * (a + b);
}

/* a grain's weight in the grading: its volume inside the specimen (= its volume unless a cut
 * surface clips it; grains built by hand may leave inside_volume 0) */
static double gweight(const uhpc_grain *g)
{
    return g->inside_volume > 0 ? g->inside_volume : g->volume;
}

static int cmp_size(const void *a, const void *b)
{
    const uhpc_grain *x = a, *y = b;
    return (x->size > y->size) - (x->size < y->size);
}

/* Largest difference between the volume grading of the grains and the requested curve (the
 * Kolmogorov-Smirnov distance): the achieved curve is a step function, so the supremum lies at a
 * step, just below or at a grain size. */
double uhpc_grading_ks(const uhpc_grading *g, const uhpc_grain *grains, size_t n)
{
    if (n == 0)
        return 1;
    uhpc_grain *s = malloc(n * sizeof *s);
    if (!s)
        return INFINITY;
    memcpy(s, grains, n * sizeof *s);
    qsort(s, n, sizeof *s, cmp_size);
    double tot = 0, cum = 0, ks = 0;
    for (size_t i = 0; i < n; i++)
        tot += gweight(&s[i]);
    for (size_t i = 0; i < n; i++) {
        double p = uhpc_grading_passing(g, s[i].size);
        ks = fmax(ks, fabs(cum / tot - p));
        cum += gweight(&s[i]);
        ks = fmax(ks, fabs(cum / tot - p));
    }
    free(s);
    return ks;
}

double uhpc_grading_ks_floor(const uhpc_grain *grains, size_t n)
{
    double tot = 0, mx = 0;
    for (size_t i = 0; i < n; i++) {
        tot += gweight(&grains[i]);
        mx = fmax(mx, gweight(&grains[i]));
    }
    return tot > 0 ? 0.5 * mx / tot : 0;
}

double uhpc_grains_passing(const uhpc_grain *grains, size_t n, double x)
{
    double tot = 0, below = 0;
    for (size_t i = 0; i < n; i++) {
        tot += gweight(&grains[i]);
        if (grains[i].size <= x)
            below += gweight(&grains[i]);
    }
    return tot > 0 ? below / tot : 0;
}

/* ---------------------------------------------------------------- specimen geometry */

double uhpc_specimen_volume(int shape, const double dims[3])
{
    if (shape == UHPC_SPECIMEN_CYLINDER)
        return M_PI * 0.25 * dims[0] * dims[0] * dims[1];
    return dims[0] * dims[1] * dims[2];
}

/* Specimen bounding box: cylinder axis on z through (0, 0), base at z = 0; prism centred in x/y. */
static void specimen_box(int shape, const double d[3], double lo[3], double hi[3])
{
    double X = d[0], Y = shape == UHPC_SPECIMEN_CYLINDER ? d[0] : d[1],
           Z = shape == UHPC_SPECIMEN_CYLINDER ? d[1] : d[2];
    lo[0] = -0.5 * X;
    hi[0] = 0.5 * X;
    lo[1] = -0.5 * Y;
    hi[1] = 0.5 * Y;
    lo[2] = 0;
    hi[2] = Z;
}

/* distance of a point inside the specimen to its boundary (negative outside) */
static double wall_distance(int shape, const double d[3], const double x[3])
{
    double lo[3], hi[3];
    specimen_box(shape, d, lo, hi);
    double dz = fmin(x[2] - lo[2], hi[2] - x[2]);
    if (shape == UHPC_SPECIMEN_CYLINDER)
        return fmin(dz, 0.5 * d[0] - sqrt(x[0] * x[0] + x[1] * x[1]));
    return fmin(dz, fmin(fmin(x[0] - lo[0], hi[0] - x[0]), fmin(x[1] - lo[1], hi[1] - x[1])));
}

int uhpc_surface_parse(const char *text, int *surface)
{
    if (!strcmp(text, "cast") || !strcmp(text, "wall"))
        *surface = UHPC_SURFACE_CAST;
    else if (!strcmp(text, "cut"))
        *surface = UHPC_SURFACE_CUT;
    else
        return uhpc_error_set(UHPC_EINVAL, "--surface %s: expected cast or cut", text);
    return 0;
}

/* Volume of the specimen grown by r on every side (a prism's rounded edges taken square): a
 * grain of equivalent radius r whose centre is uniform in it has, on average, the share
 * V / grown_volume(r) of its volume inside the specimen (Fubini). */
static double grown_volume(int shape, const double d[3], double r)
{
    if (shape == UHPC_SPECIMEN_CYLINDER)
        return M_PI * 0.25 * (d[0] + 2 * r) * (d[0] + 2 * r) * (d[1] + 2 * r);
    return (d[0] + 2 * r) * (d[1] + 2 * r) * (d[2] + 2 * r);
}

/* ---------------------------------------------------------------- grains */

static void quat_random(gsl_rng *r, double q[4])
{
    /* Shoemake's uniform random rotation */
    double u1 = gsl_rng_uniform(r), u2 = gsl_rng_uniform(r), u3 = gsl_rng_uniform(r);
    double a = sqrt(1 - u1), b = sqrt(u1);
    q[0] = b * cos(2 * M_PI * u3);
    q[1] = a * sin(2 * M_PI * u2);
    q[2] = a * cos(2 * M_PI * u2);
    q[3] = b * sin(2 * M_PI * u3);
}

static void quat_matrix(const double q[4], double R[9])
{
    double w = q[0], x = q[1], y = q[2], z = q[3];
    R[0] = 1 - 2 * (y * y + z * z);
    R[1] = 2 * (x * y - w * z);
    R[2] = 2 * (x * z + w * y);
    R[3] = 2 * (x * y + w * z);
    R[4] = 1 - 2 * (x * x + z * z);
    R[5] = 2 * (y * z - w * x);
    R[6] = 2 * (x * z - w * y);
    R[7] = 2 * (y * z + w * x);
    R[8] = 1 - 2 * (x * x + y * y);
}

void uhpc_grain_transform(uhpc_grain *g, const uhpc_mesh *t, const double c[3])
{
    /* world = c + s R (x - centroid): the template centroid lands on c */
    double R[9];
    quat_matrix(g->q, R);
    double s = g->scale;
    for (int i = 0; i < 9; i++)
        g->T[i] = s * R[i];
    for (int r = 0; r < 3; r++) {
        g->T[9 + r] = c[r] - (g->T[3 * r] * t->centroid[0] + g->T[3 * r + 1] * t->centroid[1] +
                              g->T[3 * r + 2] * t->centroid[2]);
        for (int k = 0; k < 3; k++)
            g->Tinv[3 * r + k] = R[3 * k + r] / s; /* R^T / s */
    }
    for (int r = 0; r < 3; r++)
        g->Tinv[9 + r] = t->centroid[r] - (g->Tinv[3 * r] * c[0] + g->Tinv[3 * r + 1] * c[1] +
                                           g->Tinv[3 * r + 2] * c[2]);
    for (int k = 0; k < 3; k++) {
        g->lo[k] = INFINITY;
        g->hi[k] = -INFINITY;
    }
    for (size_t i = 0; i < t->nv; i++) {
        double y[3];
        uhpc_affine_apply(g->T, t->v + 3 * i, y);
        for (int k = 0; k < 3; k++) {
            g->lo[k] = fmin(g->lo[k], y[k]);
            g->hi[k] = fmax(g->hi[k], y[k]);
        }
    }
    g->volume = s * s * s * t->volume;
}

void uhpc_grain_set_free(uhpc_grain_set *gs)
{
    free(gs->g);
    free(gs->per_template);
    memset(gs, 0, sizeof *gs);
}

/* A candidate grain voxelized on a local grid aligned with the global one. */
typedef struct {
    int n[3];      /* local grid (bounding box + ring + margin) */
    int off[3];    /* lattice index of local voxel (0,0,0) relative to the grain's lattice point */
    uint8_t *mask; /* 1 interior, 1 + k: ring layer k (1..layers) */
    size_t alloc;
    int64_t *in_off; /* interior voxels, boundary first: offsets in the global grid */
    int64_t *ring_off;
    uint8_t *ring_layer;
    size_t nin, nring, off_alloc;
    double *w; /* [3 nv] vertices relative to the grain centre (exact wall test) */
    size_t walloc;
} local_vox;

static void local_free(local_vox *lv)
{
    free(lv->mask);
    free(lv->in_off);
    free(lv->ring_off);
    free(lv->ring_layer);
    free(lv->w);
}

static int grain_voxelize(const uhpc_mesh *t, uhpc_grain *g, const double sub[3], double h,
                          int layers, const int gn[3], local_vox *lv)
{
    /* centre at the sub-voxel offset `sub` from a lattice point */
    uhpc_grain_transform(g, t, sub);
    int lo[3], n[3];
    for (int k = 0; k < 3; k++) {
        lo[k] = (int)floor(g->lo[k] / h) - layers - 1;
        n[k] = (int)ceil(g->hi[k] / h) + layers + 1 - lo[k];
    }
    size_t nt = (size_t)n[0] * n[1] * n[2];
    if (nt > lv->alloc) {
        free(lv->mask);
        lv->mask = malloc(nt);
        lv->alloc = lv->mask ? nt : 0;
        if (!lv->mask)
            return uhpc_error_set(UHPC_ENOMEM, "out of memory voxelizing a grain (%zu voxels)", nt);
    }
    if (t->nv > lv->walloc) {
        free(lv->w);
        lv->w = malloc(3 * t->nv * sizeof(double));
        lv->walloc = lv->w ? t->nv : 0;
        if (!lv->w)
            return uhpc_error_set(UHPC_ENOMEM, "out of memory voxelizing a grain");
    }
    for (size_t i = 0; i < t->nv; i++) {
        uhpc_affine_apply(g->T, t->v + 3 * i, lv->w + 3 * i);
        for (int k = 0; k < 3; k++)
            lv->w[3 * i + k] -= sub[k];
    }
    memset(lv->mask, 0, nt);
    uhpc_voxel_grid vg = {{lo[0] * h, lo[1] * h, lo[2] * h}, h, {n[0], n[1], n[2]}};
    if (uhpc_mesh_voxelize(t, g->T, &vg, lv->mask, 1, NULL))
        return -1;
    memcpy(lv->n, n, sizeof n);
    memcpy(lv->off, lo, sizeof lo);
    const size_t sx = 1, sy = (size_t)n[0], sz = (size_t)n[0] * n[1];
    /* ring layers: Chebyshev dilation, one layer at a time (separable max filter per layer) */
    for (int layer = 1; layer <= layers; layer++) {
        uint8_t tag = (uint8_t)(1 + layer);
        for (int pass = 0; pass < 3; pass++) {
            size_t st = pass == 0 ? sx : pass == 1 ? sy : sz;
            for (size_t id = st; id + st < nt; id++)
                if (lv->mask[id] == 0 && ((lv->mask[id - st] && lv->mask[id - st] != 255) ||
                                          (lv->mask[id + st] && lv->mask[id + st] != 255)))
                    lv->mask[id] = 255; /* provisional: must not grow further in this pass */
            for (size_t id = 0; id < nt; id++)
                if (lv->mask[id] == 255)
                    lv->mask[id] = tag;
        }
    }
    size_t nin = 0, nring = 0;
    for (size_t id = 0; id < nt; id++) {
        nin += lv->mask[id] == 1;
        nring += lv->mask[id] > 1;
    }
    if (nin + nring > lv->off_alloc) {
        free(lv->in_off);
        free(lv->ring_off);
        free(lv->ring_layer);
        lv->off_alloc = nin + nring;
        lv->in_off = malloc(lv->off_alloc * sizeof(int64_t));
        lv->ring_off = malloc(lv->off_alloc * sizeof(int64_t));
        lv->ring_layer = malloc(lv->off_alloc);
        if (!lv->in_off || !lv->ring_off || !lv->ring_layer) {
            lv->off_alloc = 0;
            return uhpc_error_set(UHPC_ENOMEM, "out of memory voxelizing a grain");
        }
    }
    /* interior voxels with a non-interior 6-neighbour first: they collide first */
    size_t ib = 0;
    for (int pass = 0; pass < 2; pass++)
        for (size_t id = 0; id < nt; id++) {
            if (lv->mask[id] != 1)
                continue;
            int bnd = lv->mask[id - sx] != 1 || lv->mask[id + sx] != 1 || lv->mask[id - sy] != 1 ||
                      lv->mask[id + sy] != 1 || lv->mask[id - sz] != 1 || lv->mask[id + sz] != 1;
            if (bnd != (pass == 0))
                continue;
            size_t lk = id / sz, lj = (id % sz) / sy, li = id % sy;
            lv->in_off[ib++] = ((int64_t)lk * gn[1] + (int64_t)lj) * gn[0] + (int64_t)li;
        }
    size_t ir = 0;
    for (size_t id = 0; id < nt; id++)
        if (lv->mask[id] > 1) {
            size_t lk = id / sz, lj = (id % sz) / sy, li = id % sy;
            lv->ring_off[ir] = ((int64_t)lk * gn[1] + (int64_t)lj) * gn[0] + (int64_t)li;
            lv->ring_layer[ir++] = (uint8_t)(lv->mask[id] - 1);
        }
    lv->nin = nin;
    lv->nring = nring;
    return 0;
}

/* Exact wall test: a closed surface whose vertices all lie in the (convex) specimen shrunk by
 * `gap` lies inside it, because every triangle is the convex hull of its corners. */
static int inside_walls(int shape, const double dims[3], const local_vox *lv, size_t nv,
                        const double c[3], double gap)
{
    for (size_t i = 0; i < nv; i++) {
        double x[3] = {c[0] + lv->w[3 * i], c[1] + lv->w[3 * i + 1], c[2] + lv->w[3 * i + 2]};
        if (wall_distance(shape, dims, x) < gap)
            return 0;
    }
    return 1;
}

/* What a position test needs of the placement in progress. */
typedef struct {
    const uhpc_grain_spec *sp;
    const uhpc_mesh *lib;
    uhpc_grain_set *out;
    const int32_t *lab;
    int n[3];
    double blo[3], h;
    int layers, cut;
    int32_t *nbrs;
    size_t nbr_cap;
} place_ctx;

/* Is the voxelized candidate lv (local grid at global index base, centroid c, size s) free:
 * no interior voxel on another grain, the inner ring layers clear, inside the walls (cast) or
 * partly inside the specimen with its centroid within s/2 of it (cut), and no exact mesh
 * intersection with the grains its outer ring touches? 1 free (nspec: its interior voxels
 * inside the specimen), 0 not, -1 error. */
static int pos_free(place_ctx *X, const local_vox *lv, const uhpc_mesh *tm, const uhpc_grain *gg,
                    int64_t base, const double c[3], double s, size_t *nspec_out)
{
    const int32_t *lab = X->lab;
    const int *n = X->n;
    const double *blo = X->blo, h = X->h;
    const uhpc_grain_spec *sp = X->sp;
    uhpc_grain_set *out = X->out;
    /* cut: the centroid within half its size of the specimen (cheap, so first) */
    if (X->cut && wall_distance(sp->shape, sp->dims, c) < -0.5 * s)
        return 0;
    for (size_t cc = 0; cc < lv->nin; cc++)
        if (lab[base + lv->in_off[cc]] != 0)
            return 0;
    /* inner ring layers keep the clearance; the outer one lists the neighbours */
    size_t nn = 0;
    for (size_t cc = 0; cc < lv->nring; cc++) {
        int32_t q = lab[base + lv->ring_off[cc]];
        if (q <= 0)
            continue;
        if (lv->ring_layer[cc] < X->layers)
            return 0;
        int dup = 0;
        for (size_t u = 0; u < nn && !dup; u++)
            dup = X->nbrs[u] == q - 1;
        if (dup)
            continue;
        if (nn == X->nbr_cap) {
            size_t cap2 = X->nbr_cap ? 2 * X->nbr_cap : 64;
            int32_t *nb2 = realloc(X->nbrs, cap2 * sizeof *X->nbrs);
            if (!nb2)
                return uhpc_error_set(UHPC_ENOMEM, "out of memory placing grains");
            X->nbrs = nb2;
            X->nbr_cap = cap2;
        }
        X->nbrs[nn++] = q - 1;
    }
    size_t nspec = lv->nin;
    if (X->cut) {
        /* some of it inside */
        nspec = 0;
        for (size_t cc = 0; cc < lv->nin; cc++) {
            int64_t id = base + lv->in_off[cc];
            int64_t ii = id % n[0], jj = (id / n[0]) % n[1], kk = id / ((int64_t)n[0] * n[1]);
            double x[3] = {blo[0] + (ii + 0.5) * h, blo[1] + (jj + 0.5) * h,
                           blo[2] + (kk + 0.5) * h};
            nspec += wall_distance(sp->shape, sp->dims, x) >= 0;
        }
        if (nspec == 0)
            return 0;
    } else if (!inside_walls(sp->shape, sp->dims, lv, tm->nv, c, sp->gap))
        return 0;
    /* exact test against the grains the voxel ring touches (CGAL) */
    uhpc_grain cand = *gg;
    uhpc_grain_transform(&cand, tm, c);
    for (size_t u = 0; u < nn; u++) {
        const uhpc_grain *o = &out->g[X->nbrs[u]];
        int x = 0;
        if (uhpc_mesh_do_intersect(tm, cand.T, &X->lib[o->tmpl], o->T, &x))
            return -1;
        out->exact_tests++;
        if (x) {
            out->exact_rejected++;
            return 0;
        }
    }
    *nspec_out = nspec;
    return 1;
}

/* One placement attempt with the random stream of `attempt`. Returns 0 when the target fraction
 * was reached, 1 when it was not (no error set; out keeps the fraction reached), -1 on error. */
static int place_attempt(const uhpc_grain_spec *sp, const uhpc_mesh *lib, size_t nlib,
                         uhpc_grain_set *out, unsigned attempt)
{
    memset(out, 0, sizeof *out);
    out->target = sp->fraction;
    double V = uhpc_specimen_volume(sp->shape, sp->dims);
    if (sp->fraction <= 0)
        return 0;
    if (!(sp->fraction < 0.74))
        return uhpc_error_set(UHPC_ERANGE,
                              "aggregate fraction %g is not possible (no packing of grains "
                              "exceeds ~0.74); expected 0 <= fraction < 0.74",
                              sp->fraction);
    if (nlib == 0)
        return uhpc_error_set(UHPC_EINVAL, "aggregate fraction %g needs grain meshes (--meshes)",
                              sp->fraction);
    const uhpc_grading *gr = &sp->grading;
    double h = sp->voxel;
    if (!(h > 0))
        return uhpc_error_set(UHPC_ERANGE, "voxel size %g must be > 0", h);
    if (!(sp->gap >= 0))
        return uhpc_error_set(UHPC_ERANGE, "grain gap %g must be >= 0", sp->gap);
    double blo[3], bhi[3];
    specimen_box(sp->shape, sp->dims, blo, bhi);
    const int cut = sp->surface == UHPC_SURFACE_CUT;
    double slo[3], shi[3]; /* the specimen's own box (blo, bhi grow with a cut surface) */
    specimen_box(sp->shape, sp->dims, slo, shi);
    double smin = gr->size[0], smax = gr->size[gr->n - 1];
    double mind = fmin(bhi[0] - blo[0], fmin(bhi[1] - blo[1], bhi[2] - blo[2]));
    if (smin >= mind)
        return uhpc_error_set(UHPC_ERANGE,
                              "the finest grains (%g mm) do not fit in the specimen (smallest "
                              "dimension %g mm)",
                              smin * 1e3, mind * 1e3);
    if (smin < 3 * h)
        uhpc_note("grains down to %.3g mm are resolved by only %.1f voxels of %.3g mm", smin * 1e3,
                  smin / h, h * 1e3);
    /* ring layers: the outermost finds the neighbours to test exactly; the inner ones (only with
     * a gap) must be free of other grains */
    int layers = 1 + (int)ceil(sp->gap / h - 1e-9);
    /* cut surface: the grid grows by the largest grain's reach from its centroid (largest
     * vertex distance / equivalent diameter over the library) so that a grain whose centroid
     * lies outside the specimen by up to half its size still fits */
    if (cut) {
        double rho = 0.5;
        for (size_t t = 0; t < nlib; t++)
            for (size_t i = 0; i < lib[t].nv; i++) {
                const double *x = lib[t].v + 3 * i;
                double d2 = 0;
                for (int k = 0; k < 3; k++)
                    d2 += (x[k] - lib[t].centroid[k]) * (x[k] - lib[t].centroid[k]);
                rho = fmax(rho, sqrt(d2) / lib[t].eq_diameter);
            }
        double margin = (rho + 0.5) * smax + (layers + 2) * h;
        for (int k = 0; k < 3; k++) {
            blo[k] -= margin;
            bhi[k] += margin;
        }
    }
    int n[3];
    for (int k = 0; k < 3; k++)
        n[k] = (int)ceil((bhi[k] - blo[k]) / h);
    size_t ng = (size_t)n[0] * n[1] * n[2];
    if ((double)ng > 1.5e9)
        return uhpc_error_set(UHPC_ETOOBIG,
                              "occupancy grid of %d x %d x %d voxels is too large; use a larger "
                              "voxel size",
                              n[0], n[1], n[2]);
    /* label grid: -1 outside the specimen, 0 free, g + 1 interior of grain g */
    int32_t *lab = malloc(ng * sizeof(int32_t));
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    local_vox lv = {0};
    size_t cap = 1024;
    out->g = malloc(cap * sizeof *out->g);
    out->per_template = calloc(nlib, sizeof(size_t));
    local_vox lv2 = {0};
    place_ctx X = {.sp = sp,
                   .lib = lib,
                   .out = out,
                   .lab = lab,
                   .n = {n[0], n[1], n[2]},
                   .blo = {blo[0], blo[1], blo[2]},
                   .h = h,
                   .layers = layers,
                   .cut = cut};
    const size_t scan_budget = 2000000;
    int rc = -1;
    if (!lab || !r || !out->g || !out->per_template) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory for the grain label grid (%zu voxels)", ng);
        goto done;
    }
    /* attempt 0 uses the seed's own stream; restarts use independent ones */
    gsl_rng_set(r, (unsigned long)uhpc_stream_seed(sp->seed + attempt * 0x9E3779B97F4A7C15ULL,
                                                   UHPC_STREAM_GRAINS));
    for (int k = 0; k < n[2]; k++)
        for (int j = 0; j < n[1]; j++)
            for (int i = 0; i < n[0]; i++) {
                double x[3] = {blo[0] + (i + 0.5) * h, blo[1] + (j + 0.5) * h,
                               blo[2] + (k + 0.5) * h};
                lab[((size_t)k * n[1] + j) * n[0] + i] =
                    cut || wall_distance(sp->shape, sp->dims, x) >= sp->gap ? 0 : -1;
            }
    /* Sizes follow the requested curve, largest first: each grain's size is the one whose
     * retained volume fraction is the midpoint of the grain's own step (tracked_size), so the
     * placed grading stays within half a grain's volume share of the request whatever the seed.
     * A grain that finds no place still advances the curve (its class is not retried at smaller
     * sizes, which would bias the grading); the fill grains of the finest segment make up its
     * volume and the grading check afterwards reports the drift. */
    double Vt = sp->fraction * V, tracked = 0;
    /* cut surface: the grading and the target count the grains' volume inside the specimen
     * (in a body the specimen is cut from, the grading of the grain volume at any point is the
     * requested one); a grain's inside share is predicted before it is placed (grown_volume)
     * and the tracked volume corrected by its actual share once it is */
    const double Vtrack = Vt;
    out->drawn = 0;
    double placed = 0;
    double vmin = M_PI / 6 * smin * smin * smin, tol = fmax(0.5 * vmin, 1e-3 * Vt);
    int fine = finest_segment(gr);
    int fails_in_row = 0;
    double last = INFINITY;
    uhpc_progress pr;
    {
        /* the expected number of grains (number density of the volume grading, draw_size) */
        double ng_exp = 0;
        for (int k = 0; k + 1 < gr->n; k++) {
            double a = gr->size[k], b = gr->size[k + 1], dp = gr->passing[k + 1] - gr->passing[k];
            ng_exp += Vt * dp / (b - a) * 6 / M_PI * 0.5 * (1 / (a * a) - 1 / (b * b));
        }
        if (ng_exp > 5000 && !attempt)
            uhpc_note("grains: about %.0f grains of %.3g-%.3g mm to place on a grid of %d x %d x "
                      "%d voxels of %.3g mm (progress in mm^3 of grain volume)",
                      ng_exp, smin * 1e3, smax * 1e3, n[0], n[1], n[2], h * 1e3);
    }
    uhpc_progress_start(&pr, "grains", Vt * 1e9, uhpc_quiet);
    while (placed < Vt - tol) {
        double s;
        int fill = Vtrack - tracked < 0.5 * vmin;
        if (fails_in_row >= sp->max_failures)
            break;
        if (!fill)
            s = tracked_size(gr, Vtrack, tracked, cut ? sp : NULL, V, 0);
        else /* fill grains: finest segment, never larger than the grains before */
            s = draw_size(gr, r, fine, fine + 1, last);
        out->drawn++;
        last = s;
        double vs = M_PI / 6 * s * s * s;
        double vin = cut ? vs * V / grown_volume(sp->shape, sp->dims, 0.5 * s) : vs;
        if (!fill)
            tracked += vin;
        if (placed + vin > Vt + 0.5 * vin)
            continue; /* would overshoot the target by more than half of itself */
        if (uhpc_interrupted()) {
            uhpc_error_set(UHPC_EINTERRUPTED, "grain placement interrupted");
            goto done;
        }
        uhpc_grain gg = {0};
        gg.tmpl = (int)gsl_rng_uniform_int(r, nlib);
        gg.scale = s / lib[gg.tmpl].eq_diameter;
        gg.size = s;
        const uhpc_mesh *tm = &lib[gg.tmpl];
        int ok = 0;
        double centre[3], sub_ok[3] = {0, 0, 0};
        int64_t base_ok = 0, lat[3] = {0, 0, 0};
        size_t nin_spec = 0;
        /* a grain that finds no place in three rotations (the last with a scan of every
         * position) tries the other library meshes before it counts as failed: one shape may
         * fit a hole another does not, and a failure costs the grading */
        for (int rot = 0; rot < 3 * (int)nlib && !ok; rot++) {
            if (rot && rot % 3 == 0) {
                gg.tmpl = (gg.tmpl + 1) % (int)nlib;
                gg.scale = s / lib[gg.tmpl].eq_diameter;
                tm = &lib[gg.tmpl];
            }
            quat_random(r, gg.q);
            double sub[3] = {gsl_rng_uniform(r) * h, gsl_rng_uniform(r) * h,
                             gsl_rng_uniform(r) * h};
            if (grain_voxelize(tm, &gg, sub, h, layers, n, &lv))
                goto done;
            /* admissible lattice offsets K: the local grid must lie inside the global grid */
            int kmin[3], kmax[3];
            size_t span[3], npos = 1;
            for (int k = 0; k < 3; k++) {
                kmin[k] = -lv.off[k];
                kmax[k] = n[k] - (lv.off[k] + lv.n[k]);
                if (cut) {
                    /* only centroids within s/2 of the specimen's box can be admitted */
                    int lo = (int)ceil((slo[k] - 0.5 * s - sub[k] - blo[k]) / h),
                        hi = (int)floor((shi[k] + 0.5 * s - sub[k] - blo[k]) / h);
                    kmin[k] = kmin[k] > lo ? kmin[k] : lo;
                    kmax[k] = kmax[k] < hi ? kmax[k] : hi;
                }
                span[k] = kmax[k] >= kmin[k] ? (size_t)(kmax[k] - kmin[k] + 1) : 0;
                npos *= span[k];
            }
            if (npos == 0)
                continue;
            /* random positions first; for the last rotation also a systematic scan of every
             * lattice position (from a random start, up to a budget), so that a hole that
             * exists is found even late in the filling */
            size_t per = (size_t)(sp->attempts / 3 + 1);
            size_t nscan = rot % 3 == 2 ? (npos < scan_budget ? npos : scan_budget) : 0;
            size_t p0 = (size_t)(gsl_rng_uniform(r) * (double)npos) % npos;
            for (size_t a = 0; a < per + nscan && !ok; a++) {
                size_t K[3];
                if (a < per) {
                    for (int k = 0; k < 3; k++)
                        K[k] = (size_t)gsl_rng_uniform_int(r, (unsigned long)span[k]);
                } else {
                    size_t pp = (p0 + a - per) % npos;
                    K[0] = pp % span[0];
                    K[1] = (pp / span[0]) % span[1];
                    K[2] = pp / (span[0] * span[1]);
                }
                out->tries++;
                int64_t base = ((int64_t)(K[2] + kmin[2] + lv.off[2]) * n[1] +
                                (int64_t)(K[1] + kmin[1] + lv.off[1])) *
                                   n[0] +
                               (int64_t)(K[0] + kmin[0] + lv.off[0]);
                double c[3];
                for (int k = 0; k < 3; k++)
                    c[k] = blo[k] + ((double)K[k] + kmin[k]) * h + sub[k];
                size_t nspec = 0;
                int fr = pos_free(&X, &lv, tm, &gg, base, c, s, &nspec);
                if (fr < 0)
                    goto done;
                if (!fr)
                    continue;
                ok = 1;
                nin_spec = nspec;
                base_ok = base;
                for (int k = 0; k < 3; k++) {
                    lat[k] = (int64_t)K[k] + kmin[k];
                    sub_ok[k] = sub[k];
                }
                memcpy(centre, c, sizeof c);
            }
        }
        if (!ok) {
            out->failed++;
            fails_in_row++;
            continue;
        }
        /* cut surface: the grain's inside share is known once it has a place, and it is far
         * from the expected one (a grain is wholly inside or clipped). The size that centres
         * the grain's step on the curve with its actual share (tracked_size) is tried at the
         * same centroid and rotation (twice: the share moves with the size); the grain keeps
         * its size where the resized one does not fit. Without this the largest grains, wholly
         * inside at about twice their expected share, set the grading's KS distance. */
        for (int it = 0; cut && !fill && it < 2; it++) {
            double s1 =
                tracked_size(gr, Vtrack, tracked - vin, NULL, V, (double)nin_spec / (double)lv.nin);
            if (fabs(s1 - s) < 1e-3 * s)
                break;
            uhpc_grain g1 = gg;
            g1.scale = s1 / tm->eq_diameter;
            g1.size = s1;
            if (grain_voxelize(tm, &g1, sub_ok, h, layers, n, &lv2))
                goto done;
            int inside = 1;
            for (int k = 0; k < 3; k++)
                inside &= lat[k] + lv2.off[k] >= 0 && lat[k] + lv2.off[k] + lv2.n[k] <= n[k];
            if (!inside)
                break;
            int64_t base2 = ((lat[2] + lv2.off[2]) * n[1] + (lat[1] + lv2.off[1])) * n[0] +
                            (lat[0] + lv2.off[0]);
            size_t nspec2 = 0;
            int fr = pos_free(&X, &lv2, tm, &g1, base2, centre, s1, &nspec2);
            if (fr < 0)
                goto done;
            if (!fr)
                break;
            local_vox tmp = lv;
            lv = lv2;
            lv2 = tmp;
            gg = g1;
            s = last = s1;
            base_ok = base2;
            nin_spec = nspec2;
            out->resized++;
        }
        for (size_t cc = 0; cc < lv.nin; cc++)
            lab[base_ok + lv.in_off[cc]] = (int32_t)out->n + 1;
        fails_in_row = 0;
        uhpc_grain_transform(&gg, tm, centre);
        if (out->n == cap) {
            cap *= 2;
            uhpc_grain *g2 = realloc(out->g, cap * sizeof *out->g);
            if (!g2) {
                uhpc_error_set(UHPC_ENOMEM, "out of memory storing grains");
                goto done;
            }
            out->g = g2;
        }
        if (out->n >= INT32_MAX - 1) {
            uhpc_error_set(UHPC_ETOOBIG, "more than 2^31 grains");
            goto done;
        }
        gg.voxel_volume = (double)lv.nin * h * h * h;
        gg.inside_volume = cut ? gg.volume * (double)nin_spec / (double)lv.nin : gg.volume;
        out->g[out->n++] = gg;
        out->per_template[gg.tmpl]++;
        out->voxel_fraction += (double)nin_spec * h * h * h / V;
        placed += gg.inside_volume;
        if (cut && !fill)
            tracked += gg.inside_volume - vin;
        uhpc_progress_update(&pr, placed * 1e9);
    }
    uhpc_progress_finish(&pr);
    out->reached = placed / V;
    rc = placed < Vt - tol ? 1 : 0;
done:
    free(X.nbrs);
    free(lab);
    local_free(&lv);
    local_free(&lv2);
    if (r)
        gsl_rng_free(r);
    if (rc < 0)
        uhpc_grain_set_free(out);
    return rc;
}

int uhpc_grains_place(const uhpc_grain_spec *sp, const uhpc_mesh *lib, size_t nlib,
                      uhpc_grain_set *out)
{
    /* Random sequential addition of grains half the specimen's radius jams at random: which
     * seeds reach the target depends on where the first grains landed. A jammed attempt is
     * discarded and the placement restarted with an independent stream (a sample of the same
     * process, conditioned on reaching the target and the grading tolerance). */
    int restarts = sp->restarts > 0 ? sp->restarts : 0;
    double best_reached = 0, best_ks = INFINITY;
    size_t best_n = 0, best_failed = 0;
    for (int a = 0; a <= restarts; a++) {
        int rc = place_attempt(sp, lib, nlib, out, (unsigned)a);
        if (rc < 0)
            return -1;
        if (sp->fraction <= 0)
            return 0;
        out->ks = uhpc_grading_ks(&sp->grading, out->g, out->n);
        out->restarts = a;
        double excess = out->ks - uhpc_grading_ks_floor(out->g, out->n);
        if (rc == 0 && (excess <= UHPC_GRADING_KS_ERROR || sp->allow_drift))
            return 0;
        if (rc == 0 ? excess < best_ks : best_ks == INFINITY && out->reached > best_reached) {
            best_reached = out->reached;
            best_ks = rc == 0 ? excess : INFINITY;
            best_n = out->n;
            best_failed = out->failed;
        }
        if (!uhpc_quiet && a < restarts)
            uhpc_note("grains: attempt %d %s (fraction %.4f, KS %.3f); restarting", a + 1,
                      rc ? "jammed" : "drifted from the grading", out->reached, out->ks);
        uhpc_grain_set_free(out);
    }
    out->target = sp->fraction;
    out->reached = best_reached;
    if (best_ks < INFINITY)
        return uhpc_error_set(UHPC_ERANGE,
                              "aggregate placement: the grains placed deviate from the requested "
                              "grading by KS %.3f more than their number must (> %.2f) in each "
                              "of %d attempts; use "
                              "--allow-grading-drift, a finer grading or a larger specimen",
                              best_ks, UHPC_GRADING_KS_ERROR, restarts + 1);
    return uhpc_error_set(UHPC_ERANGE,
                          "aggregate placement reached a volume fraction of only %.4f of the "
                          "requested %.4f (%zu grains placed, %zu found no free place) in each "
                          "of %d attempts; lower --aggregate-fraction, use a finer grading or a "
                          "larger specimen",
                          best_reached, sp->fraction, best_n, best_failed, restarts + 1);
}

/* ---------------------------------------------------------------- classification */

int uhpc_classify_particles(uhpc_scene *s, const uhpc_mesh *lib, const uhpc_grain *g, size_t ng,
                            size_t *ambiguous)
{
    size_t amb = 0;
    for (size_t i = 0; i < s->np; i++) {
        s->phase[i] = UHPC_PHASE_BINDER;
        s->grain[i] = -1;
    }
    if (ambiguous)
        *ambiguous = 0;
    if (ng == 0 || s->np == 0)
        return 0;
    /* particles binned on a cell grid so that each grain visits only its bounding box */
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    double rmax = 0;
    for (size_t i = 0; i < s->np; i++) {
        for (int k = 0; k < 3; k++) {
            lo[k] = fmin(lo[k], s->pos[3 * i + k]);
            hi[k] = fmax(hi[k], s->pos[3 * i + k]);
        }
        rmax = fmax(rmax, s->radius[i]);
    }
    double c = fmax(2 * rmax, 1e-12);
    int n[3];
    for (int k = 0; k < 3; k++) {
        n[k] = (int)floor((hi[k] - lo[k]) / c) + 1;
        if (n[k] > 4096) {
            c = (hi[k] - lo[k]) / 4095.0;
            k = -1; /* restart with the coarser cell */
        }
    }
    size_t nc = (size_t)n[0] * n[1] * n[2];
    size_t *start = calloc(nc + 1, sizeof(size_t));
    size_t *idx = malloc(s->np * sizeof(size_t));
    size_t *cell = malloc(s->np * sizeof(size_t));
    double *pts = NULL;
    uint8_t *in = NULL;
    size_t *cand = NULL, ccap = 0;
    int rc = -1;
    if (!start || !idx || !cell) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory classifying %zu particles", s->np);
        goto done;
    }
    for (size_t i = 0; i < s->np; i++) {
        int q[3];
        for (int k = 0; k < 3; k++) {
            q[k] = (int)((s->pos[3 * i + k] - lo[k]) / c);
            q[k] = q[k] < 0 ? 0 : q[k] >= n[k] ? n[k] - 1 : q[k];
        }
        cell[i] = ((size_t)q[2] * n[1] + q[1]) * n[0] + q[0];
        start[cell[i] + 1]++;
    }
    for (size_t k = 0; k < nc; k++)
        start[k + 1] += start[k];
    {
        size_t *fill = malloc(nc * sizeof(size_t));
        if (!fill) {
            uhpc_error_set(UHPC_ENOMEM, "out of memory classifying particles");
            goto done;
        }
        memcpy(fill, start, nc * sizeof(size_t));
        for (size_t i = 0; i < s->np; i++)
            idx[fill[cell[i]]++] = i;
        free(fill);
    }
    for (size_t gi = 0; gi < ng; gi++) {
        int q0[3], q1[3];
        for (int k = 0; k < 3; k++) {
            q0[k] = (int)floor((g[gi].lo[k] - lo[k]) / c);
            q1[k] = (int)floor((g[gi].hi[k] - lo[k]) / c);
            q0[k] = q0[k] < 0 ? 0 : q0[k];
            q1[k] = q1[k] >= n[k] ? n[k] - 1 : q1[k];
        }
        size_t m = 0;
        for (int a = q0[2]; a <= q1[2]; a++)
            for (int b = q0[1]; b <= q1[1]; b++)
                for (int d = q0[0]; d <= q1[0]; d++) {
                    size_t cc = ((size_t)a * n[1] + b) * n[0] + d;
                    for (size_t t = start[cc]; t < start[cc + 1]; t++) {
                        size_t i = idx[t];
                        const double *x = s->pos + 3 * i;
                        if (x[0] < g[gi].lo[0] || x[0] > g[gi].hi[0] || x[1] < g[gi].lo[1] ||
                            x[1] > g[gi].hi[1] || x[2] < g[gi].lo[2] || x[2] > g[gi].hi[2])
                            continue;
                        if (m == ccap) {
                            ccap = ccap ? 2 * ccap : 4096;
                            size_t *c2 = realloc(cand, ccap * sizeof *cand);
                            double *p2 = realloc(pts, 3 * ccap * sizeof *pts);
                            uint8_t *i2 = realloc(in, ccap);
                            if (c2)
                                cand = c2;
                            if (p2)
                                pts = p2;
                            if (i2)
                                in = i2;
                            if (!c2 || !p2 || !i2) {
                                uhpc_error_set(UHPC_ENOMEM, "out of memory classifying");
                                goto done;
                            }
                        }
                        cand[m] = i;
                        uhpc_affine_apply(g[gi].Tinv, x, pts + 3 * m);
                        m++;
                    }
                }
        if (m == 0)
            continue;
        if (uhpc_mesh_contains(&lib[g[gi].tmpl], pts, m, in))
            goto done;
        for (size_t t = 0; t < m; t++) {
            if (!in[t])
                continue;
            size_t i = cand[t];
            if (s->phase[i] == UHPC_PHASE_AGGREGATE) {
                amb++;
                continue;
            }
            s->phase[i] = UHPC_PHASE_AGGREGATE;
            s->grain[i] = (int32_t)gi;
        }
    }
    if (ambiguous)
        *ambiguous = amb;
    rc = 0;
done:
    free(start);
    free(idx);
    free(cell);
    free(pts);
    free(in);
    free(cand);
    return rc;
}
