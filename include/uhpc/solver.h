/* uhpc solver: bonded-particle DEM (paper Section 5) with the rheological fatigue bond law,
 * static (strain-controlled) and fatigue (force-controlled) compression protocols, checkpoints.
 * Plain C; no CUDA types. docs/run.md describes the command, docs/model.md the physics. */
#ifndef UHPC_SOLVER_H
#define UHPC_SOLVER_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

enum { UHPC_PROTOCOL_STATIC = 0, UHPC_PROTOCOL_FATIGUE = 1 };
enum { UHPC_DEVICE_CPU = 0, UHPC_DEVICE_GPU = 1, UHPC_DEVICE_AUTO = 2 };

typedef struct {
    const char *scene_path;  /* input scene (uhpc-scene HDF5) */
    const char *out_path;    /* results.h5 (docs/formats: RESULTS_FORMAT) */
    const char *params_path; /* JSON parameter file or NULL (docs/run.md lists the keys) */
    const char *resume_path; /* checkpoint to continue from, or NULL */
    int protocol;            /* UHPC_PROTOCOL_* (ignored on resume: the checkpoint's) */
    int device;              /* UHPC_DEVICE_* */
    int quiet;
    const char *command_line; /* stored in the results */
    /* overrides of the parameter file (uhpc run --reference, --threads); recorded in the
     * checkpoint's parameters (a resumed run keeps them). NULL / 0: the file's values */
    const char *reference_results; /* fatigue.reference_results (static results.h5) */
    int threads;                   /* threads (OpenMP) */
} uhpc_run_opts;

typedef struct {
    int protocol;
    int device; /* UHPC_DEVICE_CPU or _GPU actually used */
    size_t n_particles, n_bonds[3];
    double dt, dt_critical, dt_safety;
    long long steps;
    double wall_seconds;
    /* static */
    double youngs_modulus_pa, tangent_modulus_pa, strength_pa, breakage_strain;
    /* fatigue */
    long long cycles_to_failure; /* -1 = runout */
    int failed;
    long long cycles_done;
    double reference_strength_pa, s_upper, s_lower, cycle_period_s;
    double wave_transit_s; /* H / sqrt(E / rho): longitudinal wave transit time of the specimen */
    /* interruption */
    int interrupted;            /* 1: stopped by SIGINT, checkpoint written */
    char checkpoint_path[4096]; /* last checkpoint written (empty if none) */
} uhpc_run_summary;

/* Run a protocol; writes out_path atomically. Returns 0, or -1 with the uhpc error set.
 * An interrupted run returns -1 with UHPC_EINTERRUPTED after writing a checkpoint. */
int uhpc_run(const uhpc_run_opts *o, uhpc_run_summary *sum);

#ifdef __cplusplus
}
#endif
#endif
