/* uhpc solver: bonded-particle DEM (paper Section 5) with the rheological fatigue bond law,
 * static (strain-controlled) and fatigue (force-controlled) compression protocols, checkpoints.
 * Plain C; no CUDA types. docs/run.md describes the command, docs/model.md the physics. */
#ifndef UHPC_SOLVER_H
#define UHPC_SOLVER_H

#include <jansson.h>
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
    const char *const *sets;  /* "KEY=VALUE" overrides merged over params_path (--set), or NULL */
    int nsets;
    int threads; /* OpenMP threads for this run (0: the parameters' "threads"); not stored */
    /* wall seconds between progress updates inside one advance of the CPU backend (0: 0.25);
     * changes no result */
    double progress_interval_s;
} uhpc_run_opts;

/* Where the wall time of uhpc_run went, in seconds of a monotonic clock (docs/run.md "Timing").
 * The phases follow one another and do not overlap, so they sum to at most total_s; what is
 * left is parameter handling, the run folder and bookkeeping between the phases. */
typedef struct {
    double read_s;          /* scene file read (HDF5 into the scene arrays) */
    double validate_s;      /* scene checks (ranges, indices, duplicate bonds) */
    double hash_s;          /* sha256 of the scene file (checkpoints and results name it) */
    double init_s;          /* simulation state from the scene (masses, bond state, incidence) */
    double neighbours_s;    /* the first neighbour-list build (host cell list) */
    double forces_s;        /* the force evaluation at t = 0 (host) */
    double dt_critical_s;   /* the critical time step (Gershgorin bound) */
    double device_init_s;   /* backend start: context (the part not hidden behind the host
                             * work), upload and device set-up on the GPU */
    double first_advance_s; /* the first advance of first_advance_steps steps */
    long long first_advance_steps;
    double startup_s;  /* from the start of uhpc_run to the end of the first advance */
    double loop_s;     /* the rest of the protocol loop after the first advance */
    double download_s; /* final device -> host copy (0 on the CPU) */
    double results_s;  /* writing the results file */
    double total_s;    /* the whole of uhpc_run */
} uhpc_run_timing;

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
    /* quasi-static indicators, worst over the cycles before the failure cycle (all cycles of a
     * runout or of a cycle-1 failure): kinetic / elastic energy and |F_top - F_bot| /
     * max(|F_top|, |F_bot|) at the upper load, and their maxima over the whole cycle */
    double qs_keee_peak, qs_imb_peak, qs_keee_max, qs_imb_max;
    long long qs_worst_cycle; /* cycle of the worst value at the upper load (0: no cycle) */
    /* interruption */
    int interrupted;            /* 1: stopped by SIGINT, checkpoint written */
    char checkpoint_path[4096]; /* last checkpoint written (empty if none) */
    uhpc_run_timing timing;
} uhpc_run_summary;

/* Limit on the quasi-static indicators at the upper load above which uhpc run and uhpc report
 * run warn. */
#define UHPC_QUASI_STATIC_LIMIT 0.05

/* Run a protocol; writes out_path atomically. Returns 0, or -1 with the uhpc error set.
 * An interrupted run returns -1 with UHPC_EINTERRUPTED after writing a checkpoint. */
int uhpc_run(const uhpc_run_opts *o, uhpc_run_summary *sum);

/* The run's parameter object: the JSON file params_path (NULL: {}) with the "KEY=VALUE"
 * overrides merged in (dotted keys, later ones win; docs/run.md "--set"). New reference, or NULL
 * with the error set. Keys are checked by uhpc_params_check / uhpc_run, not here. */
json_t *uhpc_params_compose(const char *params_path, const char *const *sets, int nsets);
/* Check a parameter object as uhpc run would (field tables, material laws, per-bond delta factors
 * of the scene); `label` names it in messages. Referenced files (fatigue.reference_results) are
 * not opened. */
int uhpc_params_check(const char *scene_path, const json_t *params, const char *label,
                      int protocol);

#ifdef __cplusplus
}
#endif
#endif
