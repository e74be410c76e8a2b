/* model: links between measurements and model parameters — clinker ratio -> damaging factors
 * (damage-map), calibration against static tests, and the model-vs-measurement loop. */
#ifndef UHPC_MODEL_H
#define UHPC_MODEL_H

#include "uhpc/scene.h"

/* Monotone clinker -> damaging-factor mapping (paper Section 6: more unhydrated clinker, smaller
 * induced damage, i.e. larger delta). delta(x) = clamp(delta0 + k (x - x_ref), delta_min,
 * delta_max), the same for delta_n and delta_s unless k_s/delta0_s are given. */
typedef struct {
    double delta0, k, x_ref;      /* normal (Eq. 7) */
    double delta0_s, k_s;         /* shear (Eq. 10); NaN = same as normal */
    double delta_min, delta_max;  /* clamp bounds, delta_min > 0 */
    double cov[2][2];             /* covariance of (delta0, k) from the fit, NaN if unknown */
    int include_itz;              /* 1: ITZ bonds take delta from their binder particle */
} uhpc_damage_mapping;

void uhpc_damage_mapping_default(uhpc_damage_mapping *m);
int uhpc_damage_mapping_load(const char *path, uhpc_damage_mapping *m);
int uhpc_damage_mapping_save(const char *path, const uhpc_damage_mapping *m);
double uhpc_damage_mapping_eval(const uhpc_damage_mapping *m, double x, int shear);

/* Clinker ratio source: a number ("0.12"), segment.json ("clinker_ratio") or segment.csv
 * (mean of the clinker_ratio column). */
int uhpc_clinker_source(const char *text, double *x);

typedef struct {
    size_t bonds_set[UHPC_NBONDTYPES];
    double delta_n_min, delta_n_max, delta_n_mean;
    size_t particles_without_field; /* binder particles that used the global ratio */
} uhpc_damage_map_stats;

/* Write per-bond delta_n/delta_s into the scene. Binder-binder bonds use the mean local clinker
 * ratio of their two particles (scene.clinker), ITZ bonds that of their binder particle (when
 * include_itz); particles without a local value (NaN) use x_global (NaN x_global with such a
 * particle is an error). Aggregate bonds are elastic (Table 4) and are left alone. */
int uhpc_damage_map_apply(uhpc_scene *s, const uhpc_damage_mapping *m, double x_global,
                          uhpc_damage_map_stats *st);

/* Fit an affine mapping to (x_i, delta_i) pairs by weighted least squares (GSL);
 * w may be NULL. Sets delta0, k (x_ref = mean x) and cov. */
int uhpc_damage_mapping_fit(const double *x, const double *delta, const double *w, size_t n,
                            uhpc_damage_mapping *m);

/* ---------------------------------------------------------------- small specimens ----
 * A random bonded network of equal spheres in a prism (random sequential addition, flat end
 * layers, bonds to all neighbours within bond_cutoff diameters) with optional aggregate grains:
 * the small, seedable specimens that calibrate and loop run (model/specimen.c says why a
 * regular lattice is not enough). Axis z, platens at z = 0 and z = dims[2], Table 4 materials. */
typedef struct {
    double dims[3];            /* prism X, Y, Z [m] */
    double diameter;           /* particle diameter [m] (default 0.48 mm, Table 4) */
    double bond_cutoff;        /* bond search distance / diameter, 1..2 (default 1.5) */
    double bond_ratio;         /* bond diameter / particle diameter, (0, 1] */
    double aggregate_fraction; /* fraction of particles in aggregate grains, 0..0.9 */
    double grain_radius;       /* grain radius [m] */
    int attempts;              /* insertion attempts per particle volume (saturation) */
    uint64_t seed;
} uhpc_specimen_spec;

void uhpc_specimen_spec_default(uhpc_specimen_spec *sp);
int uhpc_specimen_make(const uhpc_specimen_spec *sp, uhpc_scene *s);

/* ---------------------------------------------------------------- direct stiffness ----
 * Linear-elastic network of the scene (paper Section 5.4, "direct stiffness method"): bonds as
 * 6-DOF parallel-bond elements, touching pairs as linear contact springs (compression only),
 * rigid bonded platens. model/dsm.c gives the element. Used for calibrate's initial estimate. */
typedef struct {
    double strain;   /* imposed macroscopic strain (compressive positive) */
    int contacts;    /* 1: touching bonded pairs add the contact springs k_n, k_s */
    double tol;      /* GMRES relative residual */
    int max_iter;    /* GMRES iterations */
} uhpc_dsm_opts;

typedef struct {
    double modulus_pa, stress_pa, strain, force_n;
    size_t ndof, n_bottom, n_top, n_contacts, n_contacts_active;
    int iterations, passes;
    double residual;
    /* per bond, per unit macroscopic compressive stress [Pa/Pa]: normal stress (tension +),
     * Eq. 12 left side (normal + bending), Eq. 11 left side (shear + torsion) */
    double *bond_normal, *bond_tension, *bond_shear;
} uhpc_dsm_result;

void uhpc_dsm_opts_default(uhpc_dsm_opts *o);
int uhpc_dsm_solve(const uhpc_scene *s, const uhpc_dsm_opts *o, uhpc_dsm_result *r);
void uhpc_dsm_result_free(uhpc_dsm_result *r);
/* Macroscopic stress at which a fraction of the breakable bonds reach their elastic limit
 * (sigma_ten,yield in tension+bending, tau_max in shear+torsion): the linearised strength. */
double uhpc_dsm_strength(const uhpc_scene *s, const uhpc_dsm_result *r, double fraction);

#endif
