/* Private solver declarations: parameters, driver state, checkpoint and results I/O. */
#ifndef UHPC_SOLVER_INTERNAL_H
#define UHPC_SOLVER_INTERNAL_H

#include "backend.h"
#include "state.h"
#include "uhpc/scene.h"
#include "uhpc/core.h"
#include "uhpc/solver.h"

#include "uhpc/config.h"
#include <jansson.h>

#define UHPC_MAX_SNAP_REQ 64

typedef struct {
    /* integration */
    double dt;                 /* 0 = dt_safety * dt_critical */
    double dt_safety;          /* fraction of the critical step used when dt = 0 */
    double damping;            /* local non-viscous damping (0 = off) */
    double platen_restitution; /* restitution of the particle-platen contact (1 = undamped) */
    double skin_ratio;         /* Verlet skin / mean particle diameter */
    int threads;               /* OpenMP threads, 0 = default */
    int break_at_zero_cap;
    char gpu_outputs[UHPC_CFG_STRLEN]; /* "double" | "float": GPU bond/contact outputs */
    char gpu_forces[UHPC_CFG_STRLEN];  /* "gather" | "atomic": GPU force accumulation; "" =
                                          by `deterministic` */
    int deterministic; /* GPU: 1 the bit-identical gather, 0 atomic sums, -1 not given (gather) */
    /* readings of the paper's bond law (key "model", docs/model.md "Readings") */
    char model_name[UHPC_CFG_STRLEN];  /* a named set of the readings below, "" = none */
    double stress_scale;               /* factor on sigma_max, tau_max, sigma_yield */
    double yield_scale;                /* further factor on sigma_yield alone */
    char softening[UHPC_CFG_STRLEN];   /* Eq. 4 after yield: cap | persistent | plastic_strain */
    char shrink[UHPC_CFG_STRLEN];      /* Eqs. 7, 10: keep_stress | keep_force */
    char damage_base[UHPC_CFG_STRLEN]; /* Eqs. 7, 10: current | initial */
    char events[UHPC_CFG_STRLEN];      /* Eqs. 5-6, 8-9: every_crossing | once_per_cycle */
    double rearm;                      /* once_per_cycle: re-arm below rearm x the fatigue level */
    int softening_id, shrink_id, damage_base_id, events_id; /* the strings resolved */
    char material[UHPC_CFG_STRLEN]; /* name for reports; "" = "uhpc" or "binder" by the scene */
    /* static protocol */
    double st_speed;         /* top platen speed [m/s] */
    double st_stop_fraction; /* stop after the peak once stress < fraction * peak */
    double st_max_strain;    /* stop at this strain at the latest */
    double st_min_strain;    /* the post-peak stop rule applies only beyond this strain */
    double st_max_steps;     /* 0 = unlimited */
    /* fatigue protocol */
    double s_upper, s_lower;
    double ref_strength;               /* [Pa]; 0 = take it from ref_results */
    char ref_results[UHPC_CFG_STRLEN]; /* static results.h5 giving strength (and modulus) */
    char ref_mode[UHPC_CFG_STRLEN];    /* "given" (ref_strength / ref_results) | "static": run
                                          the static test of the same specimen first */
    double cycle_period;               /* simulated cycle duration [s] */
    char control[UHPC_CFG_STRLEN];     /* "servo" (force servo on a triangular target) |
                                          "reversal" (constant speed, reversed at the limits) */
    int max_cycles;
    double ctrl_tau;            /* controller time constant / cycle period */
    double stiffness_est;       /* specimen modulus estimate [Pa]; 0 = from ref or bonds */
    double v_max;               /* platen speed limit [m/s] */
    double fail_force_fraction; /* failure when the cycle's peak force < this * upper target */
    double fail_strain_factor;  /* failure when strain_max > factor * strain_max of cycle 1 */
    double fail_strain;         /* failure when strain exceeds this absolute value */
    /* output */
    int output_every; /* steps per timeseries row (0 = automatic) */
    int snap_cycles[UHPC_MAX_SNAP_REQ];
    int n_snap_cycles;
    int snap_fractions;        /* keep snapshots at N = 1 and N/N_f = 0.3, 0.6, 0.9 */
    int peak_snapshots;        /* static: keep a snapshot at the running peak */
    int max_rolling;           /* rolling snapshots kept while N_f is unknown */
    int checkpoint_every;      /* cycles (fatigue) or timeseries rows (static); 0 = off */
    double checkpoint_minutes; /* wall-clock interval; 0 = off */
    int keep_checkpoint;       /* keep the last checkpoint after a successful run */
    int record_wall_time;      /* false: /summary wall_seconds = NaN, for byte-identical reruns */
    char checkpoint_path[UHPC_CFG_STRLEN]; /* default <out>.run/checkpoint.h5 */
} uhpc_params;

void uhpc_params_defaults(uhpc_params *p, int protocol);
/* Load the file (may be NULL), apply material overrides to the scene copy, check everything
 * (material laws, per-bond delta factors). Messages name the file and key. */
int uhpc_params_load(uhpc_params *p, uhpc_scene *sc, const char *path, const char *scene_path);
/* Apply model.stress_scale / model.yield_scale to the materials (once, after all overrides). */
void uhpc_params_scale_materials(const uhpc_params *p, uhpc_scene *sc);
/* Validate scene materials (used for scenes without a params file too). */
int uhpc_materials_check(const uhpc_scene *sc, const char *file);

/* ---- growable result tables ---- */
typedef struct {
    size_t n, cap;
    double *time, *strain, *stress, *ft, *fb, *ke, *ee;
    int32_t *cycle;
    long long *br[3], *fat;
} uhpc_ts;

typedef struct {
    size_t n, cap;
    int32_t *cycle;
    double *smax, *smin, *pmax, *pmin, *stiff, *diss, *keee, *imb;
    double *keee_pk, *imb_pk; /* at the upper load (the half-cycle row) */
    long long *fat, *br[3];
} uhpc_cyc;

typedef struct {
    char name[64];   /* group name in results */
    char file[4096]; /* scratch file */
    long long cycle;
    double time, stress, strain;
    int kind; /* 0 rolling, 1 requested, 2 static peak */
} uhpc_snapinfo;

/* driver state: everything needed to continue a run bit for bit */
typedef struct {
    int protocol;
    uhpc_ts ts;
    uhpc_cyc cyc;
    uhpc_snapinfo *snaps;
    size_t nsnaps, snapcap;
    long long rolling_interval;
    /* static */
    double peak_stress, peak_strain;
    long long peak_row;
    int done;
    /* fatigue: running cycle accumulators */
    long long cur_cycle;
    double c_smax, c_smin, c_pmax, c_pmin, c_work, c_keee, c_imb;
    double c_keee_pk, c_imb_pk; /* quasi-static indicators at this cycle's upper load */
    long long c_fat0, c_br0[3];
    double strain_max_first;
    long long n_f;
    int failed;
    double F_lo, F_hi, ref_strength, ref_modulus;
    long long steps_cycle, steps_ramp;
    int output_every;
    double dt_crit, dt_safety;
    long long rows_since_ckpt;
} uhpc_driver;

void uhpc_driver_free(uhpc_driver *d);
int uhpc_ts_push(uhpc_ts *t, const uhpc_reductions *r, int cycle);
int uhpc_cyc_grow(uhpc_cyc *c);

/* snapshot of the current state to a scratch HDF5 file */
int uhpc_snapshot_write(const uhpc_sim *s, const char *file, const uhpc_snapinfo *info);

/* checkpoint */
#define UHPC_PARAMS_JSON_MAX                                                                       \
    (16u << 20) /* characters of the parameters copy a checkpoint holds                            \
                 */
int uhpc_checkpoint_write(const char *path, const uhpc_sim *s, const uhpc_driver *d,
                          const char *scene_sha, const char *params_json);
int uhpc_checkpoint_read(const char *path, uhpc_sim *s, uhpc_driver *d, char scene_sha[65],
                         char **params_json);

/* results */
typedef struct {
    const char *out_path, *scene_path, *scene_sha, *command_line, *device;
    const uhpc_params *p;
    const char *params_json; /* the parameters as given (file merged with --set) */
} uhpc_results_ctx;
int uhpc_results_write(const uhpc_results_ctx *c, const uhpc_sim *s, const uhpc_driver *d,
                       const uhpc_run_summary *sum, const uhpc_scene *sc);

/* Apply a parsed parameter object (from a file, or the copy stored in a checkpoint). */
int uhpc_params_apply(uhpc_params *p, uhpc_scene *sc, const json_t *root, const char *file,
                      const char *scene_path);
/* The --set overrides as one object (uhpc_cfg_set_assignment); NULL with the error set. */
json_t *uhpc_params_sets(const char *const *sets, int nsets);
/* The full parameter set after defaults (root, static, fatigue, output keys of docs/run.md) and
 * the materials after overrides ({"particle": {...}, "bond": {...}}), for the results file. */
json_t *uhpc_params_to_json(const uhpc_params *p);
json_t *uhpc_materials_to_json(const uhpc_scene *sc);

#endif

/* ---- run context shared by the protocols (solver/run.c) ---- */
typedef struct uhpc_runctx_ {
    const uhpc_run_opts *o;
    uhpc_params p;
    uhpc_scene sc;
    uhpc_sim sim;
    uhpc_backend be;
    int be_ready;
    uhpc_driver d;
    char scene_sha[65];
    char *params_json;
    char rundir[3800];
    char ckpt[4096];
    double t_last_ckpt;
    char (*pending)[4096]; /* scratch files to delete after the next checkpoint */
    size_t npending, pendcap;
    uhpc_run_summary *sum;
    int resumed;
    int lock_fd;     /* flock'ed <out>.run/lock, -1 when not held */
    int ckpt_owned;  /* 1: this run may remove c->ckpt (in its run folder, or created by it) */
    int rundir_made; /* 1: this run created <out>.run */
    double t0;       /* uhpc_now() at the start of uhpc_run */
    int advanced;    /* 1 after the first advance */
    /* progress inside an advance (uhpc_run_progress_attach) */
    uhpc_progress *tick_pr;
    double (*tick_value)(const struct uhpc_runctx_ *c);
    double tick_t; /* uhpc_now() at the start of the advance or the last tick */
} uhpc_runctx;

/* c->be.advance, timing the first call of the run (uhpc_run_timing) */
int uhpc_run_advance(uhpc_runctx *c, long long nsteps, uhpc_reductions *r);
int uhpc_run_checkpoint(uhpc_runctx *c);
/* Move pr inside the advances too (CPU backend): every progress_interval_s of wall time (the
 * number of steps between ticks follows the measured step time) pr gets value(c), read from the
 * host state, which the CPU backend keeps current. Only reads the state: no result changes.
 * Detach before pr goes out of scope. */
void uhpc_run_progress_attach(uhpc_runctx *c, uhpc_progress *pr,
                              double (*value)(const uhpc_runctx *c));
void uhpc_run_progress_detach(uhpc_runctx *c);
/* after each chunk: SIGINT (-> checkpoint, UHPC_EINTERRUPTED) and wall-clock checkpoints */
int uhpc_run_poll(uhpc_runctx *c);
/* snapshot of the current state; kind 0 rolling, 1 requested, 2 static peak */
int uhpc_run_snapshot(uhpc_runctx *c, const char *name, long long cycle, const uhpc_reductions *r,
                      int kind);
void uhpc_run_drop_snapshot(uhpc_runctx *c, size_t k);

int uhpc_protocol_static_setup(uhpc_runctx *c);
int uhpc_protocol_static_loop(uhpc_runctx *c);
int uhpc_protocol_fatigue_setup(uhpc_runctx *c);
int uhpc_protocol_fatigue_loop(uhpc_runctx *c);
/* secant (10-40 %) and tangent (fit over 40-60 %) moduli, strength and breakage strain from a
 * stress-strain table (rows up to the peak) */
void uhpc_static_moduli(const double *strain, const double *stress, size_t n, double *E_sec,
                        double *E_tan, double *strength, double *eps_peak);
