/* model: links between measurements and model parameters — clinker ratio -> damaging factors
 * (damage-map), calibration against static tests, and the model-vs-measurement loop. */
#ifndef UHPC_MODEL_H
#define UHPC_MODEL_H

#include "uhpc/stats.h"
#include "uhpc/scene.h"
#include "uhpc/solver.h"

/* Monotone clinker -> damaging-factor mapping (paper Section 6: more unhydrated clinker, smaller
 * induced damage, i.e. larger delta). delta(x) = clamp(delta0 + k (x - x_ref), delta_min,
 * delta_max), the same for delta_n and delta_s unless k_s/delta0_s are given. */
typedef struct {
    double delta0, k, x_ref;     /* normal (Eq. 7) */
    double delta0_s, k_s;        /* shear (Eq. 10); NaN = same as normal */
    double delta_min, delta_max; /* clamp bounds, delta_min > 0 */
    double cov[2][2];            /* covariance of (delta0, k) from the fit, NaN if unknown */
    int include_itz;             /* 1: ITZ bonds take delta from their binder particle */
} uhpc_damage_mapping;

void uhpc_damage_mapping_default(uhpc_damage_mapping *m);
int uhpc_damage_mapping_load(const char *path, uhpc_damage_mapping *m);
int uhpc_damage_mapping_save(const char *path, const uhpc_damage_mapping *m);
/* The same with an informative "fit" object (a json_t *, consumed) stored with the mapping. */
int uhpc_damage_mapping_save_fit(const char *path, const uhpc_damage_mapping *m, void *fit);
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

/* Pack settings file (--pack; model/packfile.c lists the keys): the generator settings and the
 * seeds, one specimen per seed. */
#define UHPC_PACK_MAXSEEDS 32
typedef struct {
    uhpc_specimen_spec spec;
    double uhpc_aggregate_fraction; /* for material "uhpc" where both are built (0.35) */
    uint64_t seeds[UHPC_PACK_MAXSEEDS];
    int nseeds;
} uhpc_packfile;
void uhpc_packfile_default(uhpc_packfile *pf);
int uhpc_packfile_load(const char *path, uhpc_packfile *pf);
/* One scene per seed with the given aggregate fraction. */
int uhpc_packfile_scenes(const uhpc_packfile *pf, double aggregate_fraction, uhpc_scene *out,
                         int max);
int uhpc_specimen_make(const uhpc_specimen_spec *sp, uhpc_scene *s);

/* ---------------------------------------------------------------- direct stiffness ----
 * Linear-elastic network of the scene (paper Section 5.4, "direct stiffness method"): bonds as
 * 6-DOF parallel-bond elements, touching pairs as linear contact springs (compression only),
 * rigid bonded platens. model/dsm.c gives the element. Used for calibrate's initial estimate. */
typedef struct {
    double strain; /* imposed macroscopic strain (compressive positive) */
    int contacts;  /* 1: touching bonded pairs add the contact springs k_n, k_s */
    double tol;    /* relative residual of the linear solve (CG) */
    int max_iter;  /* CG iterations per active-set pass */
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
enum { UHPC_DSM_LIMIT_YIELD = 0, UHPC_DSM_LIMIT_BREAK = 1 };
/* The same with the tensile limit chosen: yield (elastic limit) or sigma_max (breakage). */
double uhpc_dsm_strength_limit(const uhpc_scene *s, const uhpc_dsm_result *r, double fraction,
                               int limit);

/* ---------------------------------------------------------------- real runs ----
 * Every objective evaluation of calibrate and every design point of the loop's response is a
 * real uhpc_run() on a scene written to `dir` (run_NNNNNN_{scene,params,results}; removed after
 * the run unless keep). Base parameters: model/runner.c's small-specimen defaults merged with
 * an optional --params file. */
typedef struct {
    char dir[1024];
    void *base; /* json_t */
    int keep;
    int device;  /* UHPC_DEVICE_* of every run (default CPU; set after uhpc_runner_init) */
    int threads; /* CPU threads of every run (0: the base parameters' "threads", default 1) */
    long nruns;
    long next_id; /* number of the next run's files (run_NNNNNN_*): unique among parallel runs */
    double seconds;
    /* content-hash cache of run results ("" = off): a run whose scene content, merged
     * parameters, protocol, device and uhpc version/revision hash equal an earlier one's
     * returns that run's summary from cache_dir/<sha256>.json without running */
    char cache_dir[1024];
    long cache_hits;
} uhpc_runner;

int uhpc_runner_init(uhpc_runner *r, const char *dir, const char *base_params, int keep);
void uhpc_runner_free(uhpc_runner *r);
/* Move the base parameters' "bond" materials into bm (and out of the run parameters). */
int uhpc_runner_take_materials(uhpc_runner *r, uhpc_bond_material bm[3], const char *file);
int uhpc_runner_static(uhpc_runner *r, const uhpc_scene *s, uhpc_run_summary *sum);
/* fatigue between s_lower and s_upper of ref_strength (Pa) */
int uhpc_runner_fatigue(uhpc_runner *r, const uhpc_scene *s, double ref_strength, double s_upper,
                        double s_lower, uhpc_run_summary *sum);

/* ---------------------------------------------------------------- calibrate static ----
 * Targets (JSON "uhpc-calibration-targets", docs/calibrate.md): mean and sd of the Young's
 * modulus, strength and breakage strain of n_specimens tests. */
enum { UHPC_TGT_MODULUS = 0, UHPC_TGT_STRENGTH = 1, UHPC_TGT_STRAIN = 2, UHPC_NTGT = 3 };
extern const char *const uhpc_calib_target_names[UHPC_NTGT];
#define UHPC_CALIB_MAXFREE 8
#define UHPC_CALIB_MAXSPEC 32

typedef struct {
    char material[64];
    char source[1024];
    int n_specimens;
    int have[UHPC_NTGT];
    double mean[UHPC_NTGT], sd[UHPC_NTGT]; /* SI: Pa, Pa, strain [-] */
} uhpc_calib_targets;

int uhpc_calib_targets_load(const char *path, uhpc_calib_targets *t);

/* Free parameters by name: E_b, sigma_max, tau_max, sigma_yield, alpha (binder and ITZ
 * together, Section 5.4), E_b_binder, E_b_itz, E_b_aggregate, sigma_max_itz, tau_max_itz,
 * sigma_yield_itz. */
typedef struct {
    int n;
    int id[UHPC_CALIB_MAXFREE];
} uhpc_calib_free;

int uhpc_calib_free_parse(const char *list, uhpc_calib_free *f);
const char *uhpc_calib_free_name(const uhpc_calib_free *f, int k);
double uhpc_calib_get(const uhpc_calib_free *f, int k, const uhpc_bond_material bm[3]);
void uhpc_calib_set(const uhpc_calib_free *f, int k, uhpc_bond_material bm[3], double v);
/* Refuses fits with fewer specimens or target quantities than free parameters. */
int uhpc_calib_check(const uhpc_calib_targets *t, const uhpc_calib_free *f, const char *path);
/* Physical bounds of free parameter k (docs/calibrate.md): a fit never leaves them. */
void uhpc_calib_bounds(const uhpc_calib_free *f, int k, double *lo, double *hi);
/* Refuses starting values outside the bounds; `where` names their origin in the message. */
int uhpc_calib_check_start(const uhpc_calib_free *f, const uhpc_bond_material bm[3],
                           const char *where);

/* Response of specimen i with bond materials bm: out = {E, strength, breakage strain}. NULL in
 * the problem = real static runs through the runner (tests pass closed-form responses). */
typedef int (*uhpc_static_response_fn)(void *ctx, int i, const uhpc_bond_material bm[3],
                                       double out[UHPC_NTGT]);

typedef struct {
    uhpc_calib_targets targets;
    uhpc_calib_free free;
    const uhpc_scene *const *scenes; /* specimens (their bmat are the starting materials) */
    int n_scenes;
    uhpc_runner *runner;
    uhpc_static_response_fn eval;
    void *eval_ctx;
    int linearize;            /* 1: initial estimate by the direct stiffness method */
    double strength_fraction; /* bond fraction at its limit = linearised strength */
    int strength_limit;       /* UHPC_DSM_LIMIT_YIELD or _BREAK (default) */
    int max_iter;             /* refinement iterations (0: linearisation only) */
    double fd_step; /* relative finite-difference step: theta -> theta (1 + fd_step) (0.04) */
    int quiet;
} uhpc_calib_problem;

typedef struct {
    uhpc_bond_material bm[3];
    double mean[UHPC_NTGT], sd[UHPC_NTGT];
    double cost; /* sum of ((mean - target) / sd)^2 over the targets */
} uhpc_calib_eval;

/* How the refinement ended; the first three are converged. */
enum {
    UHPC_CALIB_SMALL_STEP = 0, /* GSL test: relative step below 1e-3 */
    UHPC_CALIB_SMALL_GRADIENT, /* GSL test: scaled gradient below 1e-4 */
    UHPC_CALIB_WITHIN_SCATTER, /* cost below 0.25 per target (a quarter sd each) */
    UHPC_CALIB_MAX_ITER,       /* --max-iter reached first */
    UHPC_CALIB_NO_PROGRESS,    /* the trust region found no lower cost */
    UHPC_CALIB_AT_BOUND,       /* a parameter ended on its physical bound */
    UHPC_CALIB_SOLVER_ERROR,   /* GSL failed */
    UHPC_CALIB_NOT_REFINED,    /* max_iter = 0 */
    UHPC_CALIB_NSTATUS
};
extern const char *const uhpc_calib_status_names[UHPC_CALIB_NSTATUS];
#define UHPC_CALIB_MAXWARN 8

typedef struct {
    uhpc_bond_material bm_before[3], bm_initial[3], bm_after[3];
    /* status of the refinement and statistics at the solution (bm_after) */
    int converged, status;
    char reason[256];
    int n_residuals, dof; /* targets, targets - free parameters */
    double fd_step;       /* relative step used */
    /* Jacobian of the residuals (sim - measured) / sd by log(theta) at the solution */
    double jac[UHPC_NTGT][UHPC_CALIB_MAXFREE];
    double rss, residual_variance; /* sum of squared residuals, rss / dof (NaN at dof 0) */
    /* cov(log theta) = s^2 (J'J)^-1 + (J'J)^-1 J' V_seed J (J'J)^-1 with s^2 the residual
     * variance and V_seed the variance of the simulated means over the specimens; se = theta *
     * sqrt(diag) (delta method). Only with dof > 0. */
    int have_se;
    double se_log[UHPC_CALIB_MAXFREE], se[UHPC_CALIB_MAXFREE];
    double corr[UHPC_CALIB_MAXFREE][UHPC_CALIB_MAXFREE];
    /* the same propagated from the targets' standard errors sd / sqrt(n_specimens) and V_seed
     * instead of the residual variance (defined at dof 0 too) */
    int have_se_targets;
    double se_targets_log[UHPC_CALIB_MAXFREE], se_targets[UHPC_CALIB_MAXFREE];
    double corr_targets[UHPC_CALIB_MAXFREE][UHPC_CALIB_MAXFREE];
    char se_note[256]; /* why an estimate is missing */
    int n_warn;
    char warn[UHPC_CALIB_MAXWARN][320];
    double sim_before[UHPC_NTGT], sim_initial[UHPC_NTGT], sim_after[UHPC_NTGT];
    double sd_before[UHPC_NTGT], sd_initial[UHPC_NTGT], sd_after[UHPC_NTGT];
    double lin_modulus_before, lin_strength_before, lin_modulus_after, lin_strength_after;
    double lin_strength_scale; /* factor applied to the free strength parameters */
    double cost_before, cost_after;
    int iterations, n_runs, n_dsm;
    int n_evals, cap_evals;
    uhpc_calib_eval *evals;
} uhpc_calib_result;

int uhpc_calibrate(const uhpc_calib_problem *pb, uhpc_calib_result *res);
void uhpc_calib_result_free(uhpc_calib_result *r);

/* ---------------------------------------------------------------- damage-map fit ----
 * Life of specimen class cls (material, load levels) at damaging factor delta = delta_n =
 * delta_s on the binder and ITZ bonds: log10 of the cycles to failure, runout = 1 when the run
 * reached its cycle limit (log10N is then that of the cycles done). */
typedef int (*uhpc_life_fn)(void *ctx, int cls, double delta, double *log10N, int *runout);

enum { UHPC_DFIT_OK = 0, UHPC_DFIT_BELOW = 1, UHPC_DFIT_ABOVE = 2, UHPC_DFIT_RUNOUT = 3 };

typedef struct {
    int n;                /* specimens */
    const double *x;      /* clinker ratio */
    const double *cycles; /* measured cycles to failure */
    const int *runout;    /* may be NULL */
    const int *cls;       /* class index per specimen, 0..n_classes-1 */
    int n_classes;
    uhpc_life_fn life;
    void *life_ctx;
    double delta_lo, delta_hi; /* bracket (the mapping's clamp range is a natural choice) */
    double tol_log10N;         /* stop when |log10 N_sim - log10 N| is below (default 0.01) */
    double tol_delta;          /* or the bracket is narrower (default 0.01) */
    uhpc_damage_mapping start; /* clamp bounds, include_itz, shear settings of the result */
    int quiet;
} uhpc_damage_fit_problem;

typedef struct {
    double x, delta, delta_lo, delta_hi, log10N_measured, log10N_sim;
    int status; /* UHPC_DFIT_* */
} uhpc_damage_fit_spec;

typedef struct {
    uhpc_damage_mapping mapping; /* fitted delta0, k, x_ref, cov */
    uhpc_damage_fit_spec *spec;  /* [n] */
    int n_used, n_sim, slope_negative;
    double rmse_delta;
} uhpc_damage_fit_result;

int uhpc_damage_fit(const uhpc_damage_fit_problem *pb, uhpc_damage_fit_result *res);
void uhpc_damage_fit_result_free(uhpc_damage_fit_result *r);

/* Real life function: a class is a set of specimen scenes (seeds) and load levels; each call
 * runs a static test per scene once (reference strength) and a fatigue run per scene, and
 * returns the mean log10 N. */
typedef struct {
    uhpc_scene **scenes;
    int n_scenes;
    double *ref_strength; /* [n_scenes], 0 = not yet measured */
    double s_upper, s_lower;
} uhpc_life_class;

typedef struct {
    uhpc_runner *runner;
    uhpc_life_class *classes;
    int n_classes;
} uhpc_life_runs_ctx;

int uhpc_life_runs(void *ctx, int cls, double delta, double *log10N, int *runout);

/* ---------------------------------------------------------------- effect catalogue ----
 * Physical changes of the model with one parameter each (model/effects.c describes them). */
enum {
    UHPC_EFFECT_NONE = 0,
    UHPC_EFFECT_POROSITY = 1,
    UHPC_EFFECT_WEAK_ITZ = 2,
    UHPC_EFFECT_FREQUENCY = 3,
    UHPC_EFFECT_THERMAL = 4,
    UHPC_EFFECT_COMPRESSION = 5,
    UHPC_NEFFECTS = 6
};
/* compression_fatigue: response levels of beta = sigma_max / sigma_c,fatigue and the fixed
 * damaging factor of a compressive event (docs/loop.md says how they were chosen) */
#define UHPC_EFFECT_CFAT_LEVELS                                                                    \
    {                                                                                              \
        0, 0.2, 0.25, 0.27, 0.29, 0.32, 0.4                                                        \
    }
#define UHPC_EFFECT_CFAT_NLEVELS 7
#define UHPC_EFFECT_CFAT_DELTA_C 1.0
typedef struct {
    const char *name, *covariate, *param, *description;
    double z[8]; /* response design levels of the intensity z */
    int nz;
    int available;
} uhpc_effect_def;
extern const uhpc_effect_def uhpc_effects[UHPC_NEFFECTS];
/* 1 when a residual pattern in `covariate` points at effect e */
int uhpc_effect_tied(int e, const char *covariate);
/* Change the scene (bond materials, diameters) by effect e at intensity z. */
int uhpc_effect_apply(uhpc_scene *s, int e, double z);

/* ---------------------------------------------------------------- loop ---- */
#define UHPC_LOOP_MAXCOV 24

typedef struct {
    char name[64], why[128];
} uhpc_loop_note;

typedef struct {
    char path[1024];
    int n;
    char **id;
    int *mat;                    /* 0 binder, 1 uhpc */
    double *x, *smax, *smin, *y; /* y = log10 cycles */
    int *runout;
    int x_missing; /* clinker_ratio column empty throughout */
    int ncov;
    char cov_name[UHPC_LOOP_MAXCOV][64];
    double *cov[UHPC_LOOP_MAXCOV];
    int nskipped;
    uhpc_loop_note skipped[UHPC_LOOP_MAXCOV];
} uhpc_loop_data;

/* Reads MEASURED.csv; bad rows (missing values, non-positive cycles, s_min >= s_max, unknown
 * material) are reported by line in one error. */
int uhpc_loop_data_read(const char *path, uhpc_loop_data *d);
void uhpc_loop_data_free(uhpc_loop_data *d);
const double *uhpc_loop_cov(const uhpc_loop_data *d, const char *name);

typedef struct {
    int mat, effect;
    double delta, s_max, s_min, z;
    double log10N;
    int runout;
} uhpc_loop_point;

typedef struct {
    int nd, ns;
    double delta[16], s[3], s_min;
    int n, cap, n_computed, n_loaded;
    uhpc_loop_point *p;
} uhpc_loop_response;

double uhpc_loop_response_eval(const uhpc_loop_response *r, int mat, int eff, double delta,
                               double s, double z);
int uhpc_loop_response_save(const uhpc_loop_response *r, const char *path);
int uhpc_loop_response_load(uhpc_loop_response *r, const char *path);
void uhpc_loop_response_free(uhpc_loop_response *r);

/* One design point: log10 cycles to failure of material at delta, load levels, effect at
 * intensity z (real runs in uhpc loop, closed forms in the unit tests). */
typedef int (*uhpc_loop_life_fn)(void *ctx, int material, double delta, double s_max, double s_min,
                                 int effect, double z, double *log10N, int *runout);
/* Several design points at once (p[k].log10N and p[k].runout filled from the other fields);
 * optional: when set, the points missing from the response are computed through it, in one
 * call per design (baseline or effect), and must equal what life gives point by point. */
typedef int (*uhpc_loop_life_many_fn)(void *ctx, uhpc_loop_point *p, int n);

typedef struct {
    double alpha;
    int n_perm;
    uint64_t seed;
    double delta_levels[16];
    int n_delta;
    int offset;   /* free global log10-life offset (data at another scale than the runs) */
    int transfer; /* log10 N = a + o [uhpc] + b R: intercept a and slope b on the simulated life */
    uhpc_loop_life_fn life;
    uhpc_loop_life_many_fn life_many; /* NULL: life point by point */
    void *life_ctx;
    const char *response_in; /* response file to start from (may be NULL or absent) */
    int quiet;
} uhpc_loop_opts;

typedef struct {
    int np, n_par_free, npar;
    double theta[8];
    char pname[8][32];
    double pval[8];
    double pse[8]; /* standard errors from the Jacobian, s^2 (J'J)^-1 (NaN: not determined) */
    double x_ref, cov_ref;
    double rmse, cv_rmse;
    double *fitted, *resid, *loo; /* [n] each */
} uhpc_loop_fit;

typedef struct {
    char covariate[64];
    double rho, p, p_holm;
    int n, significant, visited;
} uhpc_loop_candidate;

typedef struct {
    int effect, done;
    char covariate[64];
    double p;
    char note[256];
    uhpc_loop_fit fit;
} uhpc_loop_trial;

typedef struct {
    int n_used, n_runouts;
    int *use;
    uhpc_loop_response response;
    uhpc_loop_fit baseline, after;
    int ncand;
    uhpc_loop_candidate cand[UHPC_LOOP_MAXCOV + 8];
    int nuntested;
    uhpc_loop_note untested[UHPC_LOOP_MAXCOV + 8];
    int ntrial;
    uhpc_loop_trial trial[UHPC_NEFFECTS];
    int effect, effect_trial, after_is_baseline;
} uhpc_loop_result;

int uhpc_loop_run(const uhpc_loop_data *d, const uhpc_loop_opts *o, uhpc_loop_result *r);
void uhpc_loop_result_free(uhpc_loop_result *r);

/* Real runs for the response: scenes per material (seeds); reference strengths measured once
 * per scene on the unchanged specimen. jobs: design points computed at once by
 * uhpc_loop_life_runs_many, each in its own process (0 or 1: one after the other). */
typedef struct {
    uhpc_runner *runner;
    uhpc_scene *scenes[2][UHPC_PACK_MAXSEEDS];
    int n[2];
    double ref[2][UHPC_PACK_MAXSEEDS];
    int jobs;
} uhpc_loop_runs_ctx;
int uhpc_loop_life_runs(void *ctx, int material, double delta, double s_max, double s_min,
                        int effect, double z, double *log10N, int *runout);
/* The same for n points, up to ctx->jobs at a time in forked worker processes (CPU runs: each
 * run is deterministic, so the results are those of the sequential calls; the runner's run
 * count, seconds and cache hits are summed over the workers). The static reference runs are
 * made first, in the calling process. An error in a worker stops new points; the first
 * worker's message is the error. */
int uhpc_loop_life_runs_many(void *ctx, uhpc_loop_point *p, int n);

/* What the command adds to loop.json: run counts, the check of the response against fresh
 * runs, notes. */
typedef struct {
    long runs;
    long cached_runs; /* runs served by the runner's content-hash cache */
    double run_seconds;
    int specimens_per_point;
    char specimen[256];
    int n_check;
    struct {
        int mat, runout;
        double delta, s_max, interp, run;
    } check[8];
    double check_rms;
    char curves_note[256];
} uhpc_loop_extra;

/* loop.json, residuals.csv, response.json, loop.html + residual figures (PNG, SVG) in dir. */
int uhpc_loop_write(const char *dir, const uhpc_loop_data *d, const uhpc_loop_opts *o,
                    const uhpc_loop_result *r, const uhpc_loop_extra *x);

/* ---------------------------------------------------------------- loop, statistics ----
 * The statistical loop (model/loop_stats.c): censored Basquin baseline + declared terms, forward
 * selection of missing terms (include/uhpc/stats.h), and the simulation-model baseline beside it
 * when it was fitted. */
typedef struct {
    int have;             /* the simulation-model baseline was fitted (uhpc loop --model) */
    double rmse, cv_rmse; /* its in-sample and leave-one-out RMSE of log10 N on failures */
    int n_used;           /* failures it was fitted on */
    const double *fitted; /* [n] its prediction of log10 N per specimen (the frame's rows) */
    char warning[512];    /* measured lives outside what the simulated response can reach */
    int npar;             /* its fitted parameters with standard errors (0: not given) */
    char pname[8][32];
    double pval[8], pse[8];
} uhpc_loop_model_ref;

typedef struct {
    uhpc_sn_select_result stat;    /* selection on the statistical baseline */
    uhpc_sn_select_result onmodel; /* selection with the model prediction as offset */
    const uhpc_sn_select_result
        *sel; /* the one reported (stat, or onmodel when the model is better) */
    int searched_on_model;
    double *fit_before, *loo_before, *fit_after, *loo_after; /* [n] each */
    double cv_check;
} uhpc_loop_stats_result;

/* Comma-separated terms ("s_max,material,hinge(pore_fraction,0.05)"). */
int uhpc_loop_parse_terms(const uhpc_sn_frame *f, const char *list, uhpc_sn_term *t, int *nt);
/* Select on the statistical baseline; when m has a model baseline with a lower LOO error,
 * select again on it (its prediction as offset) and report that one. */
int uhpc_loop_stats_run(const uhpc_sn_frame *f, const uhpc_sn_term *base, int nbase,
                        const uhpc_sn_select_opts *o, const uhpc_loop_model_ref *m,
                        uhpc_loop_stats_result *r);
void uhpc_loop_stats_free(uhpc_loop_stats_result *r);
/* loop.json, residuals.csv, loop.html in dir. */
int uhpc_loop_stats_write(const char *dir, const uhpc_sn_frame *f, const uhpc_sn_select_opts *o,
                          const uhpc_loop_stats_result *r, const uhpc_loop_model_ref *m);

#endif
