/* The whole specimen: grains, packing, phases, bonds, binder field; presets and the report. */
#include "geom_internal.h"
#include "uhpc/core.h"

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void uhpc_pack_defaults(uhpc_pack_spec *sp)
{
    memset(sp, 0, sizeof *sp);
    sp->shape = UHPC_SPECIMEN_CYLINDER;
    sp->dims[0] = 8e-3;
    sp->dims[1] = 16e-3;
    sp->fraction = 0.3658; /* Table 1: quartz sand 36.58 vol-% */
    uhpc_grading_parse("sieve:1,2.5", &sp->grading);
    sp->diameter = 0.48e-3; /* Table 4 */
    sp->spread = 0;
    sp->density = 0.58;
    sp->max_overlap = 1e-3;
    sp->max_iter = 20000;
    sp->bond_gap = 0.355e-3; /* ~22 bonds per particle, as Table 4's counts imply */
    sp->bond_ratio = 1.0;    /* Table 4: bond diameter = particle diameter */
    sp->voxel = 0;
    sp->grain_gap = 0;
    sp->attempts = 3000;
    sp->restarts = 8;
    sp->clinker.mode = UHPC_CLINKER_NONE;
    sp->seed = 1;
    snprintf(sp->preset, sizeof sp->preset, "none");
}

/* The presets: cylinders of Table 4's 0.48 mm particles, bond diameter = particle diameter
 * (Table 4), bond-creation gap 0.355 mm (~22 bonds per particle, as Table 4's counts imply). */
static const struct {
    const char *name, *grading;
    double D, H;       /* cylinder [m] */
    double density;    /* packing density (0: keep the default) */
    double fraction;   /* aggregate volume fraction */
    size_t nparticles; /* exact particle count (0: from the density) */
    int attempts;      /* placement tries per grain (0: keep the default) */
    int surface;       /* UHPC_SURFACE_* */
} presets[] = {
    /* paper: Table 4's 208,125 binder + 118,687 aggregate particles; 2,053,425 binder, 554,082
     * ITZ and 1,031,387 aggregate bonds. Geometry, grading and bond distance are our choice (the
     * paper does not give them): docs/model.md explains the fit. The surface is cut, as the
     * paper's cylinders were sawn and ground (Section 2): with grains kept inside, the
     * binder-rich outer layer held too few binder bonds and the aggregate particles too many.
     * The grading sets the grains' surface per volume, hence the ITZ count; the fraction, the
     * aggregate particle count. Counts per seed: docs/pack.md. */
    {"paper", "sieve:2.8,10", 27.2e-3, 54.4e-3, 0, 0.3634, 326812, 0, UHPC_SURFACE_CUT},
    /* small: a few thousand particles in seconds, for examples and smoke tests */
    {"small", "sieve:1,2.5", 8e-3, 12e-3, 0.58, 0.3658, 0, 0, UHPC_SURFACE_CAST},
    /* table4: Table 4's bond mix (binder / ITZ / aggregate bonds 56.4 / 15.2 / 28.4 %) at a tenth
     * of the paper's particle count: the ITZ share falls with the grains' size relative to the
     * particles, so the grains stay large (4.5-6.5 mm) in a 13 x 26 mm cylinder, and grains of
     * half the cylinder's radius need many placement tries. Counts per seed: docs/pack.md. Its
     * binder twin is the same with --aggregate-fraction 0. */
    {"table4", "sieve:4.5,6.5", 13e-3, 26e-3, 0.58, 0.30, 0, 30000, UHPC_SURFACE_CAST},
};

int uhpc_pack_preset(uhpc_pack_spec *sp, const char *name)
{
    for (size_t k = 0; k < sizeof presets / sizeof presets[0]; k++) {
        if (strcmp(name, presets[k].name))
            continue;
        sp->shape = UHPC_SPECIMEN_CYLINDER;
        sp->dims[0] = presets[k].D;
        sp->dims[1] = presets[k].H;
        sp->nparticles = presets[k].nparticles;
        if (presets[k].density > 0)
            sp->density = presets[k].density;
        sp->fraction = presets[k].fraction;
        uhpc_grading_parse(presets[k].grading, &sp->grading);
        sp->diameter = 0.48e-3;
        sp->bond_gap = 0.355e-3;
        sp->bond_ratio = 1.0;
        if (presets[k].attempts > 0)
            sp->attempts = presets[k].attempts;
        sp->surface = presets[k].surface;
        snprintf(sp->preset, sizeof sp->preset, "%s", name);
        return 0;
    }
    return uhpc_error_set(UHPC_EINVAL, "preset \"%s\": expected paper, small or table4", name);
}

void uhpc_pack_report_free(uhpc_pack_report *r)
{
    uhpc_grain_set_free(&r->grains);
    uhpc_sphere_pack_free(&r->pack);
}

/* Particle numbering along a Z-order (Morton) curve of cells one diameter wide. The solver's
 * bond list is sorted by particle, and each step reads every bond's outputs from both of its
 * particles: when particles that are close in space are close in number, those reads can hit
 * the GPU's L2 cache. The packer's own order (by cell, rows in x) keeps neighbours in z a whole
 * layer of cells apart, yet those reads hit in L2 already: measured, this numbering is no faster
 * (ratio 0.996 at paper scale, docs/benchmarks.md "Particle order"), so it is an option. */
static uint64_t morton_spread(uint64_t v)
{
    v &= 0x1fffff; /* 21 bits per axis */
    v = (v | v << 32) & 0x1f00000000ffffULL;
    v = (v | v << 16) & 0x1f0000ff0000ffULL;
    v = (v | v << 8) & 0x100f00f00f00f00fULL;
    v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
    v = (v | v << 2) & 0x1249249249249249ULL;
    return v;
}

uint64_t uhpc_morton_key(uint64_t cx, uint64_t cy, uint64_t cz)
{
    return morton_spread(cx) | morton_spread(cy) << 1 | morton_spread(cz) << 2;
}

typedef struct {
    uint64_t key;
    size_t idx;
} morton_rec;

static int cmp_morton(const void *a, const void *b)
{
    const morton_rec *x = a, *y = b;
    if (x->key != y->key)
        return x->key < y->key ? -1 : 1;
    return x->idx < y->idx ? -1 : (x->idx > y->idx); /* ties by index: deterministic */
}

static int order_morton(double *pos, double *radius, size_t n, double cell)
{
    if (n < 2)
        return 0;
    double lo[3] = {INFINITY, INFINITY, INFINITY};
    for (size_t i = 0; i < n; i++)
        for (int k = 0; k < 3; k++)
            lo[k] = fmin(lo[k], pos[3 * i + k]);
    morton_rec *r = malloc(n * sizeof *r);
    double *p2 = malloc(3 * n * sizeof *p2), *r2 = malloc(n * sizeof *r2);
    if (!r || !p2 || !r2) {
        free(r), free(p2), free(r2);
        return uhpc_error_set(UHPC_ENOMEM, "pack: no memory to order %zu particles", n);
    }
    for (size_t i = 0; i < n; i++) {
        uint64_t c[3];
        for (int k = 0; k < 3; k++)
            c[k] = (uint64_t)((pos[3 * i + k] - lo[k]) / cell);
        r[i].key = uhpc_morton_key(c[0], c[1], c[2]);
        r[i].idx = i;
    }
    qsort(r, n, sizeof *r, cmp_morton);
    for (size_t i = 0; i < n; i++) {
        memcpy(p2 + 3 * i, pos + 3 * r[i].idx, 3 * sizeof *p2);
        r2[i] = radius[r[i].idx];
    }
    memcpy(pos, p2, 3 * n * sizeof *p2);
    memcpy(radius, r2, n * sizeof *r2);
    free(r), free(p2), free(r2);
    return 0;
}

/* The occupancy voxel: a quarter of the particle diameter, or of the finest grain size when
 * that is smaller. A grain one voxel across passes the voxel test wherever it overlaps its
 * neighbours by less than a voxel, and each such candidate costs exact mesh-mesh tests: the
 * 0.125-0.5 mm sand of Table 1 did not finish in 600 s with 0.12 mm voxels, and takes 33 s of
 * CPU with 0.031 mm ones (docs/pack.md, "Fine gradings"). */
static double pack_voxel(const uhpc_pack_spec *sp)
{
    if (sp->voxel > 0)
        return sp->voxel;
    double d = sp->diameter;
    if (sp->fraction > 0 && sp->grading.n > 0)
        d = fmin(d, sp->grading.size[0]);
    return 0.25 * d;
}

int uhpc_pack_build(const uhpc_pack_spec *sp, const uhpc_mesh *lib, size_t nlib, uhpc_scene *s,
                    uhpc_pack_report *r)
{
    memset(r, 0, sizeof *r);
    memset(s, 0, sizeof *s);
    double t0 = uhpc_now(), t;
    if (!(sp->fraction >= 0 && sp->fraction < 1))
        return uhpc_error_set(UHPC_ERANGE, "aggregate fraction %g: expected 0 <= F < 1",
                              sp->fraction);
    if (!(sp->diameter > 0))
        return uhpc_error_set(UHPC_ERANGE, "particle diameter %g must be > 0", sp->diameter);
    /* grains first: a target that cannot be reached fails before the expensive packing */
    uhpc_grain_spec gs = {.shape = sp->shape,
                          .fraction = sp->fraction,
                          .grading = sp->grading,
                          .voxel = pack_voxel(sp),
                          .gap = sp->grain_gap,
                          .attempts = sp->attempts > 0 ? sp->attempts : 3000,
                          .max_failures = 20,
                          .restarts = sp->restarts,
                          .allow_drift = sp->allow_drift,
                          .surface = sp->surface,
                          .seed = sp->seed};
    memcpy(gs.dims, sp->dims, sizeof gs.dims);
    if (uhpc_grains_place(&gs, lib, nlib, &r->grains))
        return -1;
    t = uhpc_now();
    r->t_grains = t - t0;
    r->rss_grains_kb = uhpc_peak_rss_kb();
    uhpc_note("grains: %zu placed, aggregate fraction %.4f (target %.4f), grading KS %.3f, "
              "%d restarts, %.1f s",
              r->grains.n, r->grains.reached, sp->fraction, r->grains.ks, r->grains.restarts,
              r->t_grains);
    double floor_ks = uhpc_grading_ks_floor(r->grains.g, r->grains.n);
    if (sp->fraction > 0 && r->grains.ks - floor_ks > UHPC_GRADING_KS_WARN)
        fprintf(stderr,
                "uhpc pack: warning: the placed grains deviate from the requested grading by KS "
                "%.3f, %.3f more than %zu grains must (half the largest grain's volume share, "
                "%.3f; warning above %.2f more)\n",
                r->grains.ks, r->grains.ks - floor_ks, r->grains.n, floor_ks, UHPC_GRADING_KS_WARN);

    uhpc_sphere_pack_spec ps = {.shape = sp->shape,
                                .diameter = sp->diameter,
                                .spread = sp->spread,
                                .density = sp->density,
                                .nparticles = sp->nparticles,
                                .max_overlap = sp->max_overlap,
                                .max_iter = sp->max_iter,
                                .seed = sp->seed};
    memcpy(ps.dims, sp->dims, sizeof ps.dims);
    if (uhpc_sphere_pack_run(&ps, &r->pack))
        goto fail;
    double t1 = uhpc_now();
    r->t_pack = t1 - t;
    r->rss_pack_kb = uhpc_peak_rss_kb();
    uhpc_note("packing: %zu particles, density %.4f, largest overlap %.2g d, %d iterations, "
              "%.1f s",
              r->pack.n, r->pack.density, r->pack.max_overlap, r->pack.iterations, r->t_pack);

    if (uhpc_scene_alloc(s, r->pack.n, 0))
        goto fail;
    memcpy(s->pos, r->pack.pos, 3 * r->pack.n * sizeof(double));
    memcpy(s->radius, r->pack.radius, r->pack.n * sizeof(double));
    uhpc_sphere_pack_free(&r->pack); /* statistics stay in r->pack */
    r->pack.n = s->np;
    /* before phases and bonds, so that both are built in the final numbering */
    if (sp->order == UHPC_PACK_ORDER_MORTON && order_morton(s->pos, s->radius, s->np, sp->diameter))
        goto fail;
    s->shape = sp->shape;
    memcpy(s->dims, sp->dims, sizeof s->dims);
    if (s->shape == UHPC_SPECIMEN_CYLINDER)
        s->dims[2] = 0;
    /* platens touch the packing */
    s->z_bottom = INFINITY;
    s->z_top = -INFINITY;
    for (size_t i = 0; i < s->np; i++) {
        s->z_bottom = fmin(s->z_bottom, s->pos[3 * i + 2] - s->radius[i]);
        s->z_top = fmax(s->z_top, s->pos[3 * i + 2] + s->radius[i]);
    }
    s->seed = sp->seed;
    if (!strcmp(sp->preset, "paper"))
        s->dt = 4.0e-9; /* Table 4 */

    t = uhpc_now();
    if (uhpc_classify_particles(s, lib, r->grains.g, r->grains.n, &r->ambiguous))
        goto fail;
    t1 = uhpc_now();
    r->t_classify = t1 - t;
    r->rss_classify_kb = uhpc_peak_rss_kb();

    if (uhpc_bonds_build(s, sp->bond_gap, sp->bond_ratio))
        goto fail;
    t = uhpc_now();
    r->t_bonds = t - t1;
    r->rss_bonds_kb = uhpc_peak_rss_kb();

    if (uhpc_clinker_apply(s, &sp->clinker, sp->seed))
        goto fail;
    t1 = uhpc_now();
    r->t_clinker = t1 - t;
    r->rss_clinker_kb = uhpc_peak_rss_kb();

    for (size_t i = 0; i < s->np; i++)
        r->np[s->phase[i]]++;
    size_t inc[UHPC_NPHASES] = {0};
    for (size_t b = 0; b < s->nb; b++) {
        r->nb[s->btype[b]]++;
        inc[s->phase[s->bi[b]]]++;
        inc[s->phase[s->bj[b]]]++;
    }
    for (int p = 0; p < UHPC_NPHASES; p++)
        r->coord_phase[p] = r->np[p] ? (double)inc[p] / r->np[p] : 0;
    r->coord_bonds = s->np ? 2.0 * s->nb / s->np : 0;
    /* the outer ring: as wide as the finest grains, where a cast specimen's wall keeps them out */
    r->ring_width = fmax(sp->grading.size[0], 2 * sp->diameter);
    uhpc_pack_surface_profile(s, r->ring_width, 0, NULL, NULL, &r->core_share, &r->outer_share);
    r->particle_fraction = s->np ? (double)r->np[UHPC_PHASE_AGGREGATE] / s->np : 0;
    r->t_total = uhpc_now() - t0;
    r->peak_rss_kb = uhpc_peak_rss_kb();
    return 0;
fail:
    uhpc_scene_free(s);
    uhpc_pack_report_free(r);
    return -1;
}

/* distance of a particle centre to the lateral surface */
static double lateral_distance(const uhpc_scene *s, const double *x)
{
    if (s->shape == UHPC_SPECIMEN_CYLINDER)
        return 0.5 * s->dims[0] - sqrt(x[0] * x[0] + x[1] * x[1]);
    return fmin(fmin(0.5 * s->dims[0] - x[0], x[0] + 0.5 * s->dims[0]),
                fmin(0.5 * s->dims[1] - x[1], x[1] + 0.5 * s->dims[1]));
}

void uhpc_pack_surface_profile(const uhpc_scene *s, double w, int nring, double *share,
                               size_t *count, double *core, double *outer)
{
    size_t n[2] = {0, 0}, a[2] = {0, 0};
    for (int k = 0; k < nring; k++) {
        if (share)
            share[k] = 0;
        if (count)
            count[k] = 0;
    }
    for (size_t i = 0; i < s->np; i++) {
        double d = lateral_distance(s, s->pos + 3 * i);
        int agg = s->phase[i] == UHPC_PHASE_AGGREGATE, o = d < w;
        n[o]++;
        a[o] += agg;
        if (nring > 0 && share && count) {
            int k = d < 0 ? 0 : d / w >= nring ? nring - 1 : (int)(d / w);
            count[k]++;
            share[k] += agg;
        }
    }
    for (int k = 0; k < nring && share && count; k++)
        share[k] = count[k] ? share[k] / (double)count[k] : 0;
    if (core)
        *core = n[0] ? (double)a[0] / n[0] : 0;
    if (outer)
        *outer = n[1] ? (double)a[1] / n[1] : 0;
}

static json_t *mm3(const double v[3])
{
    return json_pack("[f,f,f]", v[0] * 1e3, v[1] * 1e3, v[2] * 1e3);
}

char *uhpc_pack_report_json(const uhpc_pack_spec *sp, const uhpc_pack_report *r,
                            const uhpc_scene *s, const uhpc_mesh *lib, size_t nlib,
                            const char *scene_path, double t_write)
{
    json_t *o = json_object();
    json_object_set_new(o, "format", json_string("uhpc-pack-report"));
    json_object_set_new(o, "format_version", json_integer(1));
    json_object_set_new(o, "scene", json_string(scene_path ? scene_path : ""));
    json_object_set_new(o, "preset", json_string(sp->preset));
    json_object_set_new(o, "seed", json_integer((json_int_t)sp->seed));
    double V = uhpc_specimen_volume(sp->shape, sp->dims);
    json_t *spec = json_object();
    json_object_set_new(spec, "shape",
                        json_string(sp->shape == UHPC_SPECIMEN_CYLINDER ? "cylinder" : "prism"));
    json_object_set_new(spec, "dims_mm", mm3(s->dims));
    json_object_set_new(spec, "volume_mm3", json_real(V * 1e9));
    json_object_set_new(spec, "z_bottom_mm", json_real(s->z_bottom * 1e3));
    json_object_set_new(spec, "z_top_mm", json_real(s->z_top * 1e3));
    json_object_set_new(o, "specimen", spec);

    json_t *p = json_object();
    json_object_set_new(p, "total", json_integer((json_int_t)s->np));
    json_object_set_new(p, "binder", json_integer((json_int_t)r->np[UHPC_PHASE_BINDER]));
    json_object_set_new(p, "aggregate", json_integer((json_int_t)r->np[UHPC_PHASE_AGGREGATE]));
    json_object_set_new(p, "diameter_mm", json_real(sp->diameter * 1e3));
    json_object_set_new(p, "diameter_spread", json_real(sp->spread));
    json_object_set_new(p, "aggregate_particle_fraction", json_real(r->particle_fraction));
    json_object_set_new(o, "particles", p);

    json_t *b = json_object();
    json_object_set_new(b, "total", json_integer((json_int_t)s->nb));
    for (int k = 0; k < UHPC_NBONDTYPES; k++)
        json_object_set_new(b, uhpc_bond_type_names[k], json_integer((json_int_t)r->nb[k]));
    json_object_set_new(b, "creation_distance_mm", json_real(sp->bond_gap * 1e3));
    json_object_set_new(b, "bond_ratio", json_real(sp->bond_ratio));
    json_object_set_new(o, "bonds", b);

    json_t *c = json_object();
    json_object_set_new(c, "bonds_per_particle", json_real(r->coord_bonds));
    json_object_set_new(c, "bonds_per_binder_particle",
                        json_real(r->coord_phase[UHPC_PHASE_BINDER]));
    json_object_set_new(c, "bonds_per_aggregate_particle",
                        json_real(r->coord_phase[UHPC_PHASE_AGGREGATE]));
    json_object_set_new(c, "contacts_per_particle", json_real(r->pack.coordination));
    json_object_set_new(o, "coordination", c);

    json_t *k = json_object();
    json_object_set_new(k, "algorithm",
                        json_string("random start + FIRE 2.0 minimisation of the harmonic "
                                    "overlap energy (Verlet list on a cell grid)"));
    json_object_set_new(k, "density", json_real(r->pack.density));
    json_object_set_new(k, "max_overlap_per_diameter", json_real(r->pack.max_overlap));
    json_object_set_new(k, "mean_overlap_per_diameter", json_real(r->pack.mean_overlap));
    json_object_set_new(k, "overlap_tolerance_per_diameter", json_real(sp->max_overlap));
    json_object_set_new(k, "iterations", json_integer(r->pack.iterations));
    json_object_set_new(k, "list_rebuilds", json_integer(r->pack.rebuilds));
    json_object_set_new(k, "particle_order",
                        json_string(sp->order == UHPC_PACK_ORDER_CELL ? "cell" : "morton"));
    json_object_set_new(o, "packing", k);

    json_t *a = json_object();
    json_object_set_new(a, "target_fraction", json_real(sp->fraction));
    json_object_set_new(a, "fraction_reached", json_real(r->grains.reached));
    json_object_set_new(a, "voxel_fraction", json_real(r->grains.voxel_fraction));
    json_object_set_new(a, "grains_placed", json_integer((json_int_t)r->grains.n));
    json_object_set_new(a, "grains_drawn", json_integer((json_int_t)r->grains.drawn));
    json_object_set_new(a, "grains_without_place", json_integer((json_int_t)r->grains.failed));
    json_object_set_new(a, "positions_tried", json_integer((json_int_t)r->grains.tries));
    json_object_set_new(a, "exact_mesh_tests", json_integer((json_int_t)r->grains.exact_tests));
    json_object_set_new(a, "exact_mesh_rejections",
                        json_integer((json_int_t)r->grains.exact_rejected));
    json_object_set_new(a, "grains_resized_to_inside_share",
                        json_integer((json_int_t)r->grains.resized));
    json_object_set_new(a, "voxel_mm", json_real(pack_voxel(sp) * 1e3));
    json_object_set_new(a, "particles_in_two_grains", json_integer((json_int_t)r->ambiguous));
    json_object_set_new(a, "surface",
                        json_string(sp->surface == UHPC_SURFACE_CUT ? "cut" : "cast"));
    {
        /* aggregate share of the particles by distance from the lateral surface */
        json_t *prof = json_object();
        double w = r->ring_width;
        double half =
            0.5 * (s->shape == UHPC_SPECIMEN_CYLINDER ? s->dims[0] : fmin(s->dims[0], s->dims[1]));
        int nring = w > 0 ? (int)ceil(half / w - 1e-9) : 0;
        nring = nring < 1 ? 1 : nring > 64 ? 64 : nring;
        double share[64];
        size_t count[64];
        uhpc_pack_surface_profile(s, w, nring, share, count, NULL, NULL);
        json_object_set_new(prof, "ring_width_mm", json_real(w * 1e3));
        json_object_set_new(prof, "core_aggregate_share", json_real(r->core_share));
        json_object_set_new(prof, "outer_aggregate_share", json_real(r->outer_share));
        json_t *rings = json_array();
        for (int k = 0; k < nring; k++)
            json_array_append_new(rings,
                                  json_pack("{s:[f,f],s:I,s:f}", "depth_mm", k * w * 1e3,
                                            (k + 1 < nring ? (k + 1) * w : half) * 1e3, "particles",
                                            (json_int_t)count[k], "aggregate_share", share[k]));
        json_object_set_new(prof, "rings", rings);
        json_object_set_new(a, "surface_profile", prof);
    }
    json_t *gr = json_array();
    for (int i = 0; i < sp->grading.n; i++)
        json_array_append_new(
            gr, json_pack("[f,f]", sp->grading.size[i] * 1e3, sp->grading.passing[i]));
    json_object_set_new(a, "grading_mm_passing", gr);
    /* achieved grading: passing at the sieves and at quarter points between them */
    json_t *ach = json_array();
    for (int i = 0; i < sp->grading.n; i++)
        for (int q = 0; q < (i + 1 < sp->grading.n ? 4 : 1); q++) {
            double x = sp->grading.size[i];
            if (q)
                x += 0.25 * q * (sp->grading.size[i + 1] - x);
            json_array_append_new(ach, json_pack("{s:f,s:f,s:f}", "size_mm", x * 1e3, "requested",
                                                 uhpc_grading_passing(&sp->grading, x), "achieved",
                                                 uhpc_grains_passing(r->grains.g, r->grains.n, x)));
        }
    json_object_set_new(a, "grading_achieved", ach);
    json_object_set_new(a, "grading_ks", json_real(r->grains.n ? r->grains.ks : 0));
    json_object_set_new(a, "grading_ks_floor",
                        json_real(uhpc_grading_ks_floor(r->grains.g, r->grains.n)));
    json_object_set_new(a, "grading_ks_warn", json_real(UHPC_GRADING_KS_WARN));
    json_object_set_new(a, "grading_ks_error", json_real(UHPC_GRADING_KS_ERROR));
    json_object_set_new(a, "grading_drift_allowed", json_boolean(sp->allow_drift));
    json_object_set_new(a, "placement_restarts", json_integer(r->grains.restarts));
    double smin = INFINITY, smax = 0;
    for (size_t i = 0; i < r->grains.n; i++) {
        smin = fmin(smin, r->grains.g[i].size);
        smax = fmax(smax, r->grains.g[i].size);
    }
    json_object_set_new(a, "grain_size_range_mm",
                        r->grains.n ? json_pack("[f,f]", smin * 1e3, smax * 1e3) : json_array());
    json_t *used = json_array();
    for (size_t i = 0; i < nlib; i++) {
        json_t *m = json_object();
        json_object_set_new(m, "file", json_string(lib[i].path));
        json_object_set_new(
            m, "placed",
            json_integer(r->grains.per_template ? (json_int_t)r->grains.per_template[i] : 0));
        json_object_set_new(m, "volume_mm3", json_real(lib[i].volume * 1e9));
        json_object_set_new(m, "eq_diameter_mm", json_real(lib[i].eq_diameter * 1e3));
        json_object_set_new(m, "faces", json_integer((json_int_t)lib[i].nf));
        json_object_set_new(m, "reversed", json_boolean(lib[i].reversed));
        json_object_set_new(m, "reoriented", json_boolean(lib[i].reoriented));
        json_object_set_new(m, "degenerate_faces_removed",
                            json_integer((json_int_t)lib[i].degenerate_removed));
        json_object_set_new(m, "self_intersections_repaired",
                            json_boolean(lib[i].self_intersections_repaired));
        json_object_set_new(m, "repair_volume_change", json_real(lib[i].repair_volume_change));
        if (lib[i].shells > 1)
            json_object_set_new(m, "shell", json_pack("[i,i]", lib[i].shell, lib[i].shells));
        json_array_append_new(used, m);
    }
    json_object_set_new(a, "grains_used", used);
    json_object_set_new(o, "aggregate", a);

    json_t *cl = json_object();
    const char *modes[] = {"none", "const", "image", "grf"};
    json_object_set_new(cl, "mode", json_string(modes[sp->clinker.mode]));
    if (sp->clinker.mode == UHPC_CLINKER_CONST)
        json_object_set_new(cl, "value", json_real(sp->clinker.value));
    if (sp->clinker.mode == UHPC_CLINKER_IMAGE) {
        json_object_set_new(cl, "image", json_string(sp->clinker.image));
        json_object_set_new(
            cl, "mapping",
            json_string(sp->clinker.image_mode == UHPC_CLINKER_PATCHES ? "patches" : "extrude"));
        if (sp->clinker.image_mode == UHPC_CLINKER_PATCHES)
            json_object_set_new(cl, "patch_mm", json_real(sp->clinker.patch * 1e3));
    }
    if (sp->clinker.mode == UHPC_CLINKER_GRF) {
        json_object_set_new(cl, "mean", json_real(sp->clinker.mean));
        json_object_set_new(cl, "sd", json_real(sp->clinker.sd));
        json_object_set_new(cl, "correlation_length_mm", json_real(sp->clinker.corr * 1e3));
    }
    if (sp->clinker.mode != UHPC_CLINKER_NONE) {
        double sum = 0, sq = 0;
        size_t nn = 0;
        for (size_t i = 0; i < s->np; i++)
            if (s->phase[i] == UHPC_PHASE_BINDER && !isnan(s->clinker[i])) {
                sum += s->clinker[i];
                sq += s->clinker[i] * s->clinker[i];
                nn++;
            }
        double mean = nn ? sum / nn : 0;
        json_object_set_new(cl, "binder_mean", json_real(mean));
        json_object_set_new(
            cl, "binder_sd",
            json_real(nn > 1 ? sqrt(fmax(0, (sq - nn * mean * mean) / (nn - 1))) : 0));
    }
    json_object_set_new(o, "clinker", cl);

    json_t *tm = json_object();
    json_object_set_new(tm, "grains", json_real(r->t_grains));
    json_object_set_new(tm, "packing", json_real(r->t_pack));
    json_object_set_new(tm, "classify", json_real(r->t_classify));
    json_object_set_new(tm, "bonds", json_real(r->t_bonds));
    json_object_set_new(tm, "clinker", json_real(r->t_clinker));
    json_object_set_new(tm, "write", json_real(t_write));
    json_object_set_new(tm, "total", json_real(r->t_total + t_write));
    json_object_set_new(o, "timings_s", tm);
    json_object_set_new(o, "peak_rss_mb", json_real(r->peak_rss_kb / 1024.0));
    json_t *mem = json_object();
    json_object_set_new(mem, "grains", json_real(r->rss_grains_kb / 1024.0));
    json_object_set_new(mem, "packing", json_real(r->rss_pack_kb / 1024.0));
    json_object_set_new(mem, "classify", json_real(r->rss_classify_kb / 1024.0));
    json_object_set_new(mem, "bonds", json_real(r->rss_bonds_kb / 1024.0));
    json_object_set_new(mem, "clinker", json_real(r->rss_clinker_kb / 1024.0));
    json_object_set_new(o, "peak_rss_mb_after_stage", mem);
    char *txt = json_dumps(o, JSON_INDENT(2) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(10));
    json_decref(o);
    return txt;
}
