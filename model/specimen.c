/* Small random bonded specimens for calibration and the loop's response design.
 *
 * Why not uhpc_scene_lattice: in a simple-cubic lattice loaded along a lattice axis the axial
 * bond columns carry the load in pure compression, and the rheological law never damages or
 * breaks a bond in compression (Section 5.2), so the specimen has neither a strength nor a
 * fatigue life (measured: no peak up to 15 % strain, also with jitter and face diagonals).
 * A random isotropic network fails the way the paper's pack does, through tilted bonds in
 * shear, bending and lateral tension. The network here is a random sequential addition of
 * equal spheres (no two closer than one diameter, i.e. no initial overlap and no preload),
 * bonded to every neighbour within bond_cutoff diameters, like the bond search radius of a
 * packing. The two end layers are placed on the end planes first so that the platens meet
 * flat faces (a rough face would give a spurious seating peak). Aggregate grains are spherical
 * regions whose particles become aggregate (Section 5.4: binder-binder, binder-aggregate = ITZ,
 * aggregate-aggregate bonds). Not a substitute for uhpc pack at paper scale: a few hundred
 * particles so that one static run takes seconds on one core. */
#include "uhpc/core.h"
#include "uhpc/model.h"

#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

void uhpc_specimen_spec_default(uhpc_specimen_spec *sp)
{
    memset(sp, 0, sizeof *sp);
    sp->dims[0] = sp->dims[1] = 2.4e-3;
    sp->dims[2] = 4.8e-3;
    sp->diameter = 0.48e-3; /* Table 4 particle diameter */
    sp->bond_cutoff = 1.5;
    sp->bond_ratio = 1.0;
    sp->aggregate_fraction = 0.0;
    sp->grain_radius = 0.6e-3;
    sp->attempts = 200;
    sp->seed = 1;
}

/* uniform cell grid of cell size >= the search distance, for neighbour queries */
typedef struct {
    int n[3];
    double h, lo[3];
    int *head, *next; /* linked lists per cell */
} cgrid;

static int cgrid_init(cgrid *g, const double lo[3], const double hi[3], double h, size_t cap)
{
    size_t cells = 1;
    for (int a = 0; a < 3; a++) {
        g->lo[a] = lo[a];
        g->n[a] = (int)floor((hi[a] - lo[a]) / h) + 1;
        cells *= (size_t)g->n[a];
    }
    g->h = h;
    g->head = malloc(cells * sizeof *g->head);
    g->next = malloc(cap * sizeof *g->next);
    if (!g->head || !g->next) {
        free(g->head);
        free(g->next);
        return uhpc_error_set(UHPC_ENOMEM, "specimen: out of memory");
    }
    for (size_t c = 0; c < cells; c++)
        g->head[c] = -1;
    return 0;
}

static int cgrid_cell(const cgrid *g, const double *x, int c[3])
{
    for (int a = 0; a < 3; a++) {
        c[a] = (int)floor((x[a] - g->lo[a]) / g->h);
        if (c[a] < 0)
            c[a] = 0;
        if (c[a] >= g->n[a])
            c[a] = g->n[a] - 1;
    }
    return (c[2] * g->n[1] + c[1]) * g->n[0] + c[0];
}

static void cgrid_add(cgrid *g, const double *pos, int i)
{
    int c[3];
    int id = cgrid_cell(g, pos + 3 * i, c);
    g->next[i] = g->head[id];
    g->head[id] = i;
}

/* 1 when some particle lies closer than dmin to x */
static int cgrid_blocked(const cgrid *g, const double *pos, const double *x, double dmin)
{
    int c[3];
    cgrid_cell(g, x, c);
    double d2 = dmin * dmin;
    for (int k = c[2] - 1; k <= c[2] + 1; k++)
        for (int j = c[1] - 1; j <= c[1] + 1; j++)
            for (int i = c[0] - 1; i <= c[0] + 1; i++) {
                if (i < 0 || j < 0 || k < 0 || i >= g->n[0] || j >= g->n[1] || k >= g->n[2])
                    continue;
                for (int p = g->head[(k * g->n[1] + j) * g->n[0] + i]; p >= 0; p = g->next[p]) {
                    const double *y = pos + 3 * p;
                    double dx = x[0] - y[0], dy = x[1] - y[1], dz = x[2] - y[2];
                    if (dx * dx + dy * dy + dz * dz < d2)
                        return 1;
                }
            }
    return 0;
}

int uhpc_specimen_make(const uhpc_specimen_spec *sp, uhpc_scene *s)
{
    memset(s, 0, sizeof *s);
    const double D = sp->diameter, X = sp->dims[0], Y = sp->dims[1], Z = sp->dims[2];
    if (!(D > 0) || !(X >= 2 * D) || !(Y >= 2 * D) || !(Z >= 2 * D))
        return uhpc_error_set(UHPC_ERANGE,
                              "specimen: prism %g x %g x %g m must be at least two particle "
                              "diameters (%g m) along every edge",
                              X, Y, Z, D);
    if (X * Y * Z / (D * D * D) > 2e5)
        return uhpc_error_set(UHPC_ETOOBIG,
                              "specimen: %g x %g x %g m with %g m particles is beyond the small "
                              "specimens this generator is for (use uhpc pack)",
                              X, Y, Z, D);
    if (!(sp->bond_cutoff >= 1.0 && sp->bond_cutoff <= 2.0) ||
        !(sp->bond_ratio > 0 && sp->bond_ratio <= 1) ||
        !(sp->aggregate_fraction >= 0 && sp->aggregate_fraction < 0.9) ||
        !(sp->grain_radius >= 0.5 * D) || sp->attempts < 1)
        return uhpc_error_set(UHPC_ERANGE,
                              "specimen: bond cutoff %g must be in [1, 2] diameters, bond ratio %g "
                              "in (0, 1], aggregate fraction %g in [0, 0.9), grain radius %g m >= "
                              "half a diameter, attempts %d >= 1",
                              sp->bond_cutoff, sp->bond_ratio, sp->aggregate_fraction,
                              sp->grain_radius, sp->attempts);
    const double r = 0.5 * D;
    /* random sequential addition: at most the random-close-packing count of sites */
    size_t cap = (size_t)(0.75 * X * Y * Z / (D * D * D) * 6 / M_PI) + 64;
    double *pos = malloc(3 * cap * sizeof *pos);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    cgrid g = {{0, 0, 0}, 0, {0, 0, 0}, NULL, NULL};
    double lo[3] = {-0.5 * X, -0.5 * Y, 0}, hi[3] = {0.5 * X, 0.5 * Y, Z};
    if (!pos || !rng || cgrid_init(&g, lo, hi, sp->bond_cutoff * D, cap)) {
        free(pos);
        if (rng)
            gsl_rng_free(rng);
        return uhpc_error_code() ? -1 : uhpc_error_set(UHPC_ENOMEM, "specimen: out of memory");
    }
    gsl_rng_set(rng, (unsigned long)sp->seed);
    size_t np = 0;
    /* phase 0, 1: the two end layers (centres on z = r and z = Z - r); phase 2: the volume */
    for (int phase = 0; phase < 3; phase++) {
        double area_or_vol = phase < 2 ? (X - D) * (Y - D) : (X - D) * (Y - D) * (Z - 2 * D);
        long tries = (long)(sp->attempts * area_or_vol / (phase < 2 ? D * D : D * D * D)) + 100;
        for (long t = 0; t < tries && np < cap; t++) {
            double x[3] = {lo[0] + r + (X - D) * gsl_rng_uniform(rng),
                           lo[1] + r + (Y - D) * gsl_rng_uniform(rng), 0};
            x[2] = phase == 0 ? r : phase == 1 ? Z - r : r + (Z - 2 * D) * gsl_rng_uniform(rng);
            if (cgrid_blocked(&g, pos, x, D))
                continue;
            memcpy(pos + 3 * np, x, sizeof x);
            cgrid_add(&g, pos, (int)np);
            np++;
        }
    }
    /* grains: random centres inside the specimen until the aggregate particle fraction is
     * reached */
    uint8_t *phase = calloc(np, 1);
    int32_t *grain = malloc(np * sizeof *grain);
    if (!phase || !grain) {
        free(phase);
        free(grain);
        free(pos);
        free(g.head);
        free(g.next);
        gsl_rng_free(rng);
        return uhpc_error_set(UHPC_ENOMEM, "specimen: out of memory");
    }
    for (size_t i = 0; i < np; i++)
        grain[i] = -1;
    size_t nagg = 0, target = (size_t)llround(sp->aggregate_fraction * (double)np);
    int ng = 0;
    for (int t = 0; nagg < target && t < 100000; t++) {
        double c[3] = {lo[0] + X * gsl_rng_uniform(rng), lo[1] + Y * gsl_rng_uniform(rng),
                       Z * gsl_rng_uniform(rng)};
        size_t added = 0;
        for (size_t i = 0; i < np && nagg < target; i++) {
            double dx = pos[3 * i] - c[0], dy = pos[3 * i + 1] - c[1], dz = pos[3 * i + 2] - c[2];
            if (phase[i] == UHPC_PHASE_BINDER &&
                dx * dx + dy * dy + dz * dz <= sp->grain_radius * sp->grain_radius) {
                phase[i] = UHPC_PHASE_AGGREGATE;
                grain[i] = ng;
                nagg++;
                added++;
            }
        }
        if (added)
            ng++;
    }
    gsl_rng_free(rng);
    /* bonds to every neighbour within the cutoff (two passes: count, then fill) */
    size_t nb = 0;
    int32_t *bi = NULL, *bj = NULL;
    double cut2 = sp->bond_cutoff * D * sp->bond_cutoff * D;
    for (int pass = 0; pass < 2; pass++) {
        size_t b = 0;
        for (size_t i = 0; i < np; i++) {
            int c[3];
            cgrid_cell(&g, pos + 3 * i, c);
            for (int k = c[2] - 1; k <= c[2] + 1; k++)
                for (int j = c[1] - 1; j <= c[1] + 1; j++)
                    for (int q = c[0] - 1; q <= c[0] + 1; q++) {
                        if (q < 0 || j < 0 || k < 0 || q >= g.n[0] || j >= g.n[1] || k >= g.n[2])
                            continue;
                        for (int p = g.head[(k * g.n[1] + j) * g.n[0] + q]; p >= 0; p = g.next[p]) {
                            if ((size_t)p <= i)
                                continue;
                            const double *a = pos + 3 * i, *e = pos + 3 * p;
                            double dx = a[0] - e[0], dy = a[1] - e[1], dz = a[2] - e[2];
                            if (dx * dx + dy * dy + dz * dz > cut2)
                                continue;
                            if (pass) {
                                bi[b] = (int32_t)i;
                                bj[b] = (int32_t)p;
                            }
                            b++;
                        }
                    }
        }
        if (!pass) {
            nb = b;
            bi = malloc((nb ? nb : 1) * sizeof *bi);
            bj = malloc((nb ? nb : 1) * sizeof *bj);
            if (!bi || !bj)
                break;
        }
    }
    free(g.head);
    free(g.next);
    int rc = (!bi || !bj) ? uhpc_error_set(UHPC_ENOMEM, "specimen: out of memory")
                          : uhpc_scene_alloc(s, np, nb);
    if (!rc) {
        memcpy(s->pos, pos, 3 * np * sizeof *pos);
        memcpy(s->phase, phase, np);
        memcpy(s->grain, grain, np * sizeof *grain);
        for (size_t i = 0; i < np; i++)
            s->radius[i] = r;
        for (size_t b = 0; b < nb; b++) {
            int i = bi[b], j = bj[b];
            int ai = phase[i] == UHPC_PHASE_AGGREGATE, aj = phase[j] == UHPC_PHASE_AGGREGATE;
            int t = UHPC_BOND_BINDER;
            if (ai && aj && grain[i] == grain[j])
                t = UHPC_BOND_AGGREGATE;
            else if (ai || aj)
                t = UHPC_BOND_ITZ; /* binder-aggregate, or two different grains */
            const double *a = pos + 3 * i, *e = pos + 3 * j;
            double dx = a[0] - e[0], dy = a[1] - e[1], dz = a[2] - e[2];
            s->bi[b] = i;
            s->bj[b] = j;
            s->btype[b] = (uint8_t)t;
            s->d_init[b] = sp->bond_ratio * D; /* a bond never exceeds the particle diameter */
            s->L_init[b] = sqrt(dx * dx + dy * dy + dz * dz);
            s->delta_n[b] = s->bmat[t].delta_n;
            s->delta_s[b] = s->bmat[t].delta_s;
        }
        s->shape = UHPC_SPECIMEN_PRISM;
        s->dims[0] = X;
        s->dims[1] = Y;
        s->dims[2] = Z;
        s->z_bottom = 0;
        s->z_top = Z;
        s->seed = sp->seed;
        snprintf(s->created_by, sizeof s->created_by,
                 "uhpc model specimen (random sequential addition, bonded network)");
        snprintf(s->inputs_sha256, sizeof s->inputs_sha256, "{}");
    }
    free(bi);
    free(bj);
    free(pos);
    free(phase);
    free(grain);
    return rc;
}
