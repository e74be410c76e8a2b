/* The scene: a bonded-particle specimen (particles, bonds, platens, materials, provenance).
 * Stored as HDF5 (docs/formats.md, format "uhpc-scene", version UHPC_SCENE_FORMAT_VERSION).
 * All quantities in SI units (m, Pa, kg/m^3, s). */
#ifndef UHPC_SCENE_H
#define UHPC_SCENE_H

#include <stddef.h>
#include <stdint.h>

#define UHPC_SCENE_FORMAT_VERSION 1

enum { UHPC_PHASE_BINDER = 0, UHPC_PHASE_AGGREGATE = 1, UHPC_NPHASES = 2 };
enum { UHPC_BOND_BINDER = 0, UHPC_BOND_ITZ = 1, UHPC_BOND_AGGREGATE = 2, UHPC_NBONDTYPES = 3 };
enum { UHPC_SPECIMEN_CYLINDER = 0, UHPC_SPECIMEN_PRISM = 1 };

extern const char *const uhpc_phase_names[UHPC_NPHASES];        /* "binder", "aggregate" */
extern const char *const uhpc_bond_type_names[UHPC_NBONDTYPES]; /* "binder", "itz", "aggregate" */

/* Particle material (one per phase): contact law parameters, paper Table 4. */
typedef struct {
    double E;       /* particle Young's modulus [Pa] (Hertz-Mindlin wall contact) */
    double nu;      /* Poisson's ratio [-] */
    double density; /* [kg/m^3] */
    double kn, ks;  /* interparticle linear normal / tangential stiffness [N/m] */
    double mu_sl;   /* interparticle (and wall) sliding friction [-] */
} uhpc_particle_material;

/* Defaults of the compression-fatigue parameters (also used for scenes written before they
 * existed): docs/model.md, "compression fatigue (not in the paper)". */
#define UHPC_DEFAULT_RATIO_SIGMA_CFAT 1.0
#define UHPC_DEFAULT_DELTA_C 3.0

/* Bond material (one per bond type): paper Table 4 and Eqs. 2-12. */
typedef struct {
    char law[32];           /* bond-law registry name ("rheological", "elastic", ...) */
    double E_b;             /* bond Young's modulus [Pa] */
    double nu_b;            /* bond Poisson's ratio [-], G_b = E_b / (2 (1 + nu_b)) */
    double sigma_max;       /* normal (tensile) strength [Pa], INFINITY = unbreakable */
    double tau_max;         /* shear strength [Pa], INFINITY = unbreakable */
    double sigma_yield;     /* tensile yield limit sigma_ten,yield [Pa] */
    double alpha;           /* weakening factor of the softening branch, Eq. 4 [-] */
    double ratio_sigma_fat; /* sigma_ten,fatigue / sigma_ten,yield [-] */
    double ratio_tau_fat;   /* tau_s,fatigue / tau_max [-] */
    double delta_n;         /* default damaging factor, Eq. 7 [-] */
    double delta_s;         /* default damaging factor, Eq. 10 [-] */
    /* compression fatigue (law "rheological_compression" only; NOT in the paper, docs/model.md):
     * level sigma_c,fatigue = ratio_sigma_cfat * sigma_max, diameter factor 1 - 10^-delta_c */
    double ratio_sigma_cfat; /* [-] */
    double delta_c;          /* [-] */
} uhpc_bond_material;

typedef struct {
    /* particles */
    size_t np;
    double *pos;     /* [3*np] m */
    double *radius;  /* [np] m */
    uint8_t *phase;  /* [np] UHPC_PHASE_* */
    int32_t *grain;  /* [np] grain index for aggregate particles, -1 for binder */
    double *clinker; /* [np] local clinker ratio of binder particles, NaN where unknown */
    /* bonds */
    size_t nb;
    int32_t *bi, *bj; /* [nb] particle indices, bi < bj */
    uint8_t *btype;   /* [nb] UHPC_BOND_* */
    double *d_init;   /* [nb] initial bond diameter [m] */
    double *L_init;   /* [nb] initial bond length (centre distance) [m] */
    double *delta_n;  /* [nb] per-bond damaging factor (normal), Eq. 7 */
    double *delta_s;  /* [nb] per-bond damaging factor (shear), Eq. 10 */
    /* specimen and platens */
    int shape;       /* UHPC_SPECIMEN_* */
    double dims[3];  /* cylinder: D, H, 0; prism: X, Y, Z [m]; axis is z */
    double z_bottom; /* bottom platen plane [m] */
    double z_top;    /* top platen plane [m] */
    double dt;       /* time step [s]; 0 = solver estimates it */
    uhpc_particle_material pmat[UHPC_NPHASES];
    uhpc_bond_material bmat[UHPC_NBONDTYPES];
    /* provenance */
    char command_line[2048];
    uint64_t seed;
    char inputs_sha256[8192]; /* JSON object {path: sha256} */
    char created_by[128];
} uhpc_scene;

/* Paper Table 4 values (particle density is not in the paper: see docs/model.md). */
void uhpc_scene_default_materials(uhpc_scene *s);
/* Allocate arrays for np particles and nb bonds (zeroed; clinker = NaN, grain = -1). */
int uhpc_scene_alloc(uhpc_scene *s, size_t np, size_t nb);
/* Shrink/grow the bond arrays to nb entries (keeps the first min(nb, old) entries). */
int uhpc_scene_resize_bonds(uhpc_scene *s, size_t nb);
void uhpc_scene_free(uhpc_scene *s);
/* Consistency checks (indices in range, positive radii and diameters, finite positions). */
int uhpc_scene_validate(const uhpc_scene *s, const char *what);
/* Cross-section area of the specimen normal to z [m^2]. */
double uhpc_scene_cross_section(const uhpc_scene *s);

int uhpc_scene_write(const uhpc_scene *s, const char *path);
/* The same, with extra(file, ctx, path) called on the open HDF5 file (an hid_t) before it is
 * closed and renamed, so that a writer of further groups (uhpc pack: /grains) stays within the
 * one atomic write; extra returns 0 or -1 with the error set. */
int uhpc_scene_write_ext(const uhpc_scene *s, const char *path,
                         int (*extra)(int64_t file, void *ctx, const char *path), void *ctx);
/* Read and validate (uhpc_scene_validate). */
int uhpc_scene_read(uhpc_scene *s, const char *path);
/* Read without uhpc_scene_validate, for a caller that validates next (uhpc run times the two
 * apart); a scene used without that check may hold out-of-range indices. */
int uhpc_scene_read_unchecked(uhpc_scene *s, const char *path);
/* XDMF companion so ParaView opens the particles (coloured by phase) directly. */
int uhpc_scene_write_xdmf(const uhpc_scene *s, const char *h5path, const char *xdmf_path);

/* A regular bonded lattice (simple cubic, spacing = particle diameter, bonds to the 6 face
 * neighbours, so every bond has L_init = diameter) clipped to a cylinder or prism. Binder phase
 * everywhere; used by solver tests and by the direct-stiffness check. Platens touch the
 * outermost particles. */
typedef struct {
    int shape;         /* UHPC_SPECIMEN_* */
    double dims[3];    /* cylinder D, H; prism X, Y, Z [m] */
    double diameter;   /* particle diameter [m] */
    double bond_ratio; /* bond diameter / particle diameter (0 < r <= 1) */
} uhpc_lattice_spec;

/* Parse "cylinder:D,H" or "prism:X,Y,Z" (millimetres, as on the command line) into metres. */
int uhpc_specimen_parse(const char *text, int *shape, double dims[3]);

int uhpc_scene_lattice(uhpc_scene *s, const uhpc_lattice_spec *spec);

#endif
