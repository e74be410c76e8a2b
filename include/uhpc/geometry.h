/* uhpc geometry: three-phase UHPC specimens (paper Section 5.4, Figure 9).
 *
 * Pipeline of `uhpc pack` (docs/pack.md, docs/model.md):
 *   1. grain library: triangle meshes (STL/OFF/PLY/OBJ) read and checked through CGAL;
 *   2. grains drawn from the library, scaled to a grading, rotated uniformly at random and placed
 *      without overlap, largest first, until the target aggregate volume fraction is reached
 *      (overlap tested on a voxel occupancy grid);
 *   3. equal (or size-distributed) spheres packed densely in the specimen (FIRE minimisation of
 *      the harmonic overlap energy on a Verlet list);
 *   4. a particle is aggregate when its centre lies inside a grain (CGAL Side_of_triangle_mesh);
 *   5. bonds between pairs whose surface gap is below the bond-creation distance, typed binder,
 *      ITZ or aggregate;
 *   6. optional binder property field (local clinker ratio).
 * All lengths in metres (SI, like uhpc/scene.h); the CLI converts from millimetres. */
#ifndef UHPC_GEOMETRY_H
#define UHPC_GEOMETRY_H

#include <stddef.h>
#include <stdint.h>

#include "uhpc/scene.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---------------------------------------------------------------- triangle meshes */

typedef struct {
    double unit;      /* metres per file unit: 1 (m), 1e-3 (mm, default), 1e-6 (um) */
    int repair;       /* 1: remove degenerate faces and self-intersections instead of refusing */
    int force;        /* 1: accept a repair that changes the volume by more than 1 % */
    int split_shells; /* 1: a file of several shells gives one mesh per shell (else refused) */
} uhpc_mesh_opts;

/* A closed, manifold, outward-oriented triangle mesh (after the checks of uhpc_mesh_load). */
typedef struct {
    char path[1024];
    size_t nv, nf;
    double *v;          /* [3*nv] vertex coordinates [m] */
    int32_t *f;         /* [3*nf] vertex indices, counter-clockwise seen from outside */
    double volume;      /* [m^3] */
    double area;        /* [m^2] */
    double centroid[3]; /* volume centroid [m] */
    double lo[3], hi[3];
    double eq_diameter; /* equivalent-sphere diameter (6 V / pi)^(1/3) [m] */
    /* what the loader changed (reported, never silent) */
    int reversed;           /* inside-out input: all faces reversed */
    int reoriented;         /* inconsistent face orientation made consistent */
    size_t merged_vertices; /* duplicate vertices merged (STL stores each triangle separately) */
    size_t degenerate_removed;
    int self_intersections_repaired;
    double repair_volume_change; /* relative volume change of the self-intersection repair */
    int shell, shells;           /* shell index in its file (1-based; 0: the whole file), count */
    void *impl;                  /* CGAL surface mesh + AABB tree (geometry/cgal_mesh.cpp) */
} uhpc_mesh;

int uhpc_mesh_units_parse(const char *text, double *unit);
/* Read a mesh file (extension .stl binary or ASCII, .off, .ply, .obj) through CGAL and check it:
 * non-empty, finite coordinates, no degenerate faces, manifold, closed, no self-intersections
 * (these two refused unless o->repair), consistently oriented (fixed) and outward (fixed by
 * reversing all faces). Errors name the file and what is wrong. */
int uhpc_mesh_load(const char *path, const uhpc_mesh_opts *o, uhpc_mesh *m);
/* The same for a file of one or (with o->split_shells) several shells: *out = *n meshes
 * (free each with uhpc_mesh_free, then the array with free). */
int uhpc_mesh_load_shells(const char *path, const uhpc_mesh_opts *o, uhpc_mesh **out, size_t *n);
/* The same checks on a triangle soup given in memory (coordinates already in metres). */
int uhpc_mesh_from_triangles(const char *what, const double *v, size_t nv, const int32_t *f,
                             size_t nf, const uhpc_mesh_opts *o, uhpc_mesh *m);
void uhpc_mesh_free(uhpc_mesh *m);

/* Load every mesh named: a directory contributes its *.stl, *.off, *.ply, *.obj files in sorted
 * order. *lib is an array of *n meshes. */
int uhpc_mesh_library_load(const char *const *paths, size_t npaths, const uhpc_mesh_opts *o,
                           uhpc_mesh **lib, size_t *n);
void uhpc_mesh_library_free(uhpc_mesh *lib, size_t n);

/* Exact point classification with CGAL Side_of_triangle_mesh on the mesh's AABB tree:
 * inside[i] = 1 when pts[3i..3i+2] is inside or on the surface, else 0. */
int uhpc_mesh_contains(const uhpc_mesh *m, const double *pts, size_t n, uint8_t *inside);

/* Affine map x' = R x + t stored as T[0..8] = R (row-major), T[9..11] = t. */
void uhpc_affine_apply(const double T[12], const double x[3], double y[3]);
int uhpc_affine_invert(const double T[12], double Ti[12]); /* -1 (no error set) if singular */
void uhpc_affine_compose(const double A[12], const double B[12], double AB[12]); /* A(B(x)) */
/* Do two meshes, each under its affine map (NULL: identity), intersect (surfaces cross or touch,
 * or one contains the other)? a's triangles mapped into b's frame are tested exactly against b's
 * AABB tree (CGAL Epick predicates), containment with Side_of_triangle_mesh; *result = 1 or 0. */
int uhpc_mesh_do_intersect(const uhpc_mesh *a, const double Ta[12], const uhpc_mesh *b,
                           const double Tb[12], int *result);

/* ---------------------------------------------------------------- voxelization */

typedef struct {
    double origin[3]; /* corner of voxel (0,0,0) [m] */
    double h;         /* voxel edge [m] */
    int n[3];         /* voxels per axis */
} uhpc_voxel_grid;

/* Set vox[(k*n1 + j)*n0 + i] = value for every voxel whose centre lies inside mesh m mapped by T
 * (NULL: identity). Scanline parity (winding number of z-rays through the voxel centres) with a
 * watertight edge rule. *count (optional) = number of voxels set. */
int uhpc_mesh_voxelize(const uhpc_mesh *m, const double T[12], const uhpc_voxel_grid *g,
                       uint8_t *vox, uint8_t value, size_t *count);

/* ---------------------------------------------------------------- grading and grains */

#define UHPC_GRADING_MAX 64
/* Grading curve: sieve sizes (increasing, m) and the volume (= mass) fraction passing each. The
 * first point passes 0, the last 1; between points the passing fraction is linear in size. */
typedef struct {
    int n;
    double size[UHPC_GRADING_MAX];
    double passing[UHPC_GRADING_MAX];
} uhpc_grading;

/* "sieve:A,B" (mm, linear passing curve from A to B) or "table:FILE" (CSV "size_mm,passing"
 * with passing in percent or fraction, header optional). */
int uhpc_grading_parse(const char *text, uhpc_grading *g);

/* How grains meet the specimen surface. CAST: every grain lies inside the specimen (the wall
 * effect of a cast specimen: the outer layer is binder-rich). CUT: the specimen is cut from a
 * larger body (sawn and ground, like the paper's test cylinders): grains are placed in the
 * specimen grown by the largest grain and clipped by its surface (particles outside a grain's
 * clipped part are binder), so the aggregate share is the same at the surface as in the core. */
enum { UHPC_SURFACE_CAST = 0, UHPC_SURFACE_CUT = 1 };
int uhpc_surface_parse(const char *text, int *surface);

/* A placed grain: template mesh, scale, rotation, position. world = T(template coordinates). */
typedef struct {
    int tmpl;     /* index into the mesh library */
    double scale; /* size / template eq_diameter */
    double size;  /* equivalent-sphere diameter after scaling [m] */
    double q[4];  /* unit quaternion (w, x, y, z) of the rotation */
    double T[12]; /* template -> world */
    double Tinv[12];
    double volume;        /* exact mesh volume after scaling [m^3] */
    double voxel_volume;  /* volume of its voxels on the placement grid [m^3] */
    double inside_volume; /* the part inside the specimen [m^3]: volume, or with
                           * UHPC_SURFACE_CUT volume x its voxels inside / all its voxels */
    double lo[3], hi[3];  /* world bounding box */
} uhpc_grain;

typedef struct {
    int shape;       /* UHPC_SPECIMEN_* */
    double dims[3];  /* m (cylinder D, H; prism X, Y, Z) */
    double fraction; /* target aggregate volume fraction (0..1) */
    uhpc_grading grading;
    double voxel;     /* occupancy-grid voxel edge [m] */
    double gap;       /* minimum gap between grains (to the voxel size) and to the wall
                       * (exact) [m]; 0: grains may touch but never overlap */
    int attempts;     /* random positions tried per grain before giving up on it */
    int max_failures; /* grains allowed to fail in a row before the attempt stops */
    int restarts;     /* placement attempts after a jammed or drifted one (0: none) */
    int allow_drift;  /* accept a grading KS distance above UHPC_GRADING_KS_ERROR */
    int surface;      /* UHPC_SURFACE_CAST (default) or UHPC_SURFACE_CUT */
    uint64_t seed;
} uhpc_grain_spec;

/* Grading tolerance: KS distance between the placed and the requested volume grading, beyond
 * uhpc_grading_ks_floor, above which pack warns, and above which it fails unless the drift is
 * allowed. */
#define UHPC_GRADING_KS_WARN 0.03
#define UHPC_GRADING_KS_ERROR 0.08

typedef struct {
    uhpc_grain *g;
    size_t n;
    double target;         /* requested fraction */
    double reached;        /* sum of the grains' exact volumes inside the specimen / its volume */
    double voxel_fraction; /* grain voxels / specimen volume (check of the voxelization) */
    size_t drawn, failed;  /* grains drawn from the grading, grains that found no place */
    size_t tries;          /* positions tested in total */
    size_t exact_tests;    /* CGAL mesh-mesh tests of voxel-adjacent grains */
    size_t exact_rejected; /* candidates those tests rejected */
    size_t resized;        /* cut surface: grains resized to their actual inside share */
    size_t *per_template;  /* [nlib] grains placed per library mesh */
    double ks;             /* KS distance of the placed volume grading to the requested one */
    int restarts;          /* attempts discarded before this one (jammed or drifted) */
} uhpc_grain_set;

/* Requested volume fraction passing size x [m]. */
double uhpc_grading_passing(const uhpc_grading *g, double x);
/* Volume fraction of the grains whose size is <= x. */
double uhpc_grains_passing(const uhpc_grain *grains, size_t n, double x);
/* Half the largest grain's share of the grains' volume: no set of these grains follows a
 * continuous curve more closely (KS). The tolerances apply to KS minus this floor. */
double uhpc_grading_ks_floor(const uhpc_grain *grains, size_t n);
/* Kolmogorov-Smirnov distance between the grains' volume grading and the requested curve. */
double uhpc_grading_ks(const uhpc_grading *g, const uhpc_grain *grains, size_t n);

/* Place grains (largest first, sizes tracking the grading, random sequential addition on the
 * voxel grid; a jammed attempt is restarted). Fails with UHPC_ERANGE, naming the fraction
 * reached, when the target cannot be reached, or the grading KS distance when it exceeds
 * UHPC_GRADING_KS_ERROR without allow_drift. */
int uhpc_grains_place(const uhpc_grain_spec *sp, const uhpc_mesh *lib, size_t nlib,
                      uhpc_grain_set *out);
void uhpc_grain_set_free(uhpc_grain_set *gs);
/* Build the affine maps of a grain from its template, scale, quaternion and centre position. */
void uhpc_grain_transform(uhpc_grain *g, const uhpc_mesh *tmpl, const double centre[3]);

/* Write the placed grains as the group /grains of an open scene file (an hid_t, see
 * uhpc_scene_write_ext): the library meshes (file, SHA-256, shell) and per grain its mesh,
 * scale, size, rotation, centre, exact volume, voxel volume and aggregate particle count (from
 * s->grain). docs/formats.md. */
int uhpc_grains_write_h5(int64_t file, const char *path, const uhpc_grain_set *gs,
                         const uhpc_scene *s, const uhpc_mesh *lib, size_t nlib);

/* Mark particles whose centre lies inside a grain as aggregate (phase 1, grain index), the rest
 * binder. *ambiguous (optional) = particles found inside two grains (kept in the first). */
int uhpc_classify_particles(uhpc_scene *s, const uhpc_mesh *lib, const uhpc_grain *g, size_t ng,
                            size_t *ambiguous);

/* ---------------------------------------------------------------- dense sphere packing */

typedef struct {
    int shape;
    double dims[3];     /* m */
    double diameter;    /* mean particle diameter [m] */
    double spread;      /* diameters uniform in [d (1 - spread), d (1 + spread)], 0 = equal */
    double density;     /* target solid fraction, used when nparticles == 0 */
    size_t nparticles;  /* exact particle count (overrides density) */
    double max_overlap; /* convergence: largest overlap / diameter */
    int max_iter;
    uint64_t seed;
} uhpc_sphere_pack_spec;

typedef struct {
    size_t n;
    double *pos;                      /* [3n] m */
    double *radius;                   /* [n] m */
    double density;                   /* solid volume / container volume */
    double max_overlap, mean_overlap; /* / mean diameter, particle pairs and walls */
    double coordination;              /* mean contacts (surface gap < 1e-3 d) per particle */
    int iterations, rebuilds;
} uhpc_sphere_pack;

int uhpc_sphere_pack_run(const uhpc_sphere_pack_spec *sp, uhpc_sphere_pack *out);
void uhpc_sphere_pack_free(uhpc_sphere_pack *p);
double uhpc_specimen_volume(int shape, const double dims[3]);

/* ---------------------------------------------------------------- bonds */

/* Bonds between all pairs with surface gap |xi - xj| - ri - rj < gap (m), sorted by (i, j);
 * type from the phases and grains (same grain: aggregate; binder-aggregate or two different
 * grains: ITZ; else binder); d_init = ratio * min(di, dj), L_init = centre distance,
 * delta_n/delta_s from s->bmat. Replaces the scene's bonds. */
int uhpc_bonds_build(uhpc_scene *s, double gap, double ratio);

/* ---------------------------------------------------------------- binder property field */

enum { UHPC_CLINKER_NONE = 0, UHPC_CLINKER_CONST, UHPC_CLINKER_IMAGE, UHPC_CLINKER_GRF };
enum { UHPC_CLINKER_EXTRUDE = 0, UHPC_CLINKER_PATCHES = 1 };

typedef struct {
    int mode;
    double value;          /* CONST */
    char image[1024];      /* IMAGE: 8-bit label TIFF (labels 0..3, 3 = clinker) */
    int image_mode;        /* UHPC_CLINKER_EXTRUDE or UHPC_CLINKER_PATCHES */
    double patch;          /* PATCHES: patch edge [m] */
    double mean, sd, corr; /* GRF: mean, standard deviation, correlation length [m] */
} uhpc_clinker_spec;

/* "const:V" | "image:FILE" | "image:FILE,extrude" | "image:FILE,patches:P_MM" |
 * "grf:MEAN,SD,CORR_MM" */
int uhpc_clinker_parse(const char *text, uhpc_clinker_spec *c);
/* Fill s->clinker for binder particles (aggregate particles keep NaN). */
int uhpc_clinker_apply(uhpc_scene *s, const uhpc_clinker_spec *c, uint64_t seed);

/* ---------------------------------------------------------------- the whole specimen */

typedef struct {
    int shape;
    double dims[3];
    double fraction; /* aggregate volume fraction (default 0.3658, Table 1) */
    uhpc_grading grading;
    double diameter, spread, density;
    size_t nparticles;
    double max_overlap;
    int max_iter;
    double bond_gap;   /* bond-creation distance (surface gap) [m] */
    double bond_ratio; /* d_init / smaller particle diameter */
    double voxel;      /* 0: diameter / 4 */
    double grain_gap;
    int attempts;
    int restarts;    /* placement restarts after a jammed attempt (default 8) */
    int allow_drift; /* --allow-grading-drift */
    int surface;     /* UHPC_SURFACE_CAST or _CUT (--surface) */
    uhpc_clinker_spec clinker;
    uint64_t seed;
    char preset[32];
    int order; /* particle numbering: UHPC_PACK_ORDER_CELL (the packer's, default) or _MORTON */
} uhpc_pack_spec;

enum { UHPC_PACK_ORDER_CELL = 0, UHPC_PACK_ORDER_MORTON = 1 };
/* Z-order (Morton) key of a cell (cx, cy, cz), 21 bits per axis: the particle numbering of
 * UHPC_PACK_ORDER_MORTON (bench_bond_order uses it for bond orders). */
uint64_t uhpc_morton_key(uint64_t cx, uint64_t cy, uint64_t cz);

typedef struct {
    size_t np[UHPC_NPHASES];
    size_t nb[UHPC_NBONDTYPES];
    double coord_phase[UHPC_NPHASES]; /* mean bonds per particle of each phase */
    double coord_bonds;               /* 2 nb / np */
    uhpc_sphere_pack pack;            /* statistics only (arrays moved into the scene) */
    uhpc_grain_set grains;            /* placed grains (owned; freed by uhpc_pack_report_free) */
    double particle_fraction;         /* aggregate particles / all particles */
    size_t ambiguous;
    /* aggregate share of the particles within ring_width of the lateral surface (outer) and
     * farther in (core); uhpc_pack_surface_profile */
    double ring_width, core_share, outer_share;
    double t_grains, t_pack, t_classify, t_bonds, t_clinker, t_total; /* s */
    size_t peak_rss_kb;
    /* peak resident memory reached by the end of each stage [kB] (getrusage maxrss) */
    size_t rss_grains_kb, rss_pack_kb, rss_classify_kb, rss_bonds_kb, rss_clinker_kb;
} uhpc_pack_report;

void uhpc_pack_defaults(uhpc_pack_spec *sp);
/* "paper" (Table 4 counts) or "small" (a few thousand particles, seconds). */
int uhpc_pack_preset(uhpc_pack_spec *sp, const char *name);
int uhpc_pack_build(const uhpc_pack_spec *sp, const uhpc_mesh *lib, size_t nlib, uhpc_scene *s,
                    uhpc_pack_report *r);
void uhpc_pack_report_free(uhpc_pack_report *r);
/* Aggregate share of the particles by distance from the specimen's lateral surface (cylinder:
 * R - r; prism: the nearest side face): share[k] (k < nring) over distances [k w, (k+1) w), the
 * last ring open inwards; count[k] particles in it (both arrays or neither). *core / *outer
 * (optional): the share farther than w / within w. */
void uhpc_pack_surface_profile(const uhpc_scene *s, double w, int nring, double *share,
                               size_t *count, double *core, double *outer);
/* pack.json text (malloc'd; NULL on out-of-memory): counts per phase and bond type, fractions,
 * packing density, coordination, grains used, seed, timings (t_write added by the caller). */
char *uhpc_pack_report_json(const uhpc_pack_spec *sp, const uhpc_pack_report *r,
                            const uhpc_scene *s, const uhpc_mesh *lib, size_t nlib,
                            const char *scene_path, double t_write);

/* ---------------------------------------------------------------- random numbers */

/* splitmix64: derives independent stream seeds from the user seed (one per stage). */
uint64_t uhpc_splitmix64(uint64_t *state);

#ifdef __cplusplus
}
#endif
#endif
