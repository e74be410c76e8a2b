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

#endif
