/* uhpc report: statistics, figures (PNG + SVG through cairo), self-contained HTML, JSON and CSV
 * for the two kinds of evidence the paper publishes:
 *   - the clinker-content vs lifetime correlation of real specimens (paper Section 3.3, Figure 3);
 *   - bonded-particle fatigue runs (results.h5, Figures 10-12 and Table 5).
 * Also the strict CSV reader shared with other commands (uhpc loop).
 * All outputs are written atomically (core.h). Functions return 0 / -1 (uhpc error set). */
#ifndef UHPC_REPORT_H
#define UHPC_REPORT_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ---------------------------------------------------------------- strict CSV reader ----
 * RFC 4180 fields (quotes, "" escapes, CRLF), one header row naming the columns (any order),
 * blank lines ignored, lines starting with '#' before the header are comments. Every data row
 * must have as many fields as the header. Errors name the file, the line and the column. */
typedef struct {
    char path[1024];
    size_t ncols, nrows;
    char **names; /* [ncols] */
    char **cells; /* [nrows * ncols], row-major, never NULL (empty string for empty fields) */
    long *line;   /* [nrows] 1-based line number of each row in the file */
} uhpc_csv;

int uhpc_csv_read(const char *path, uhpc_csv *t);
/* Parse a CSV held in memory; `path` is only used in messages. */
int uhpc_csv_parse(const char *text, size_t n, const char *path, uhpc_csv *t);
void uhpc_csv_free(uhpc_csv *t);
/* Column index by exact name; -1 when absent (error UHPC_EKEY set only if required). */
int uhpc_csv_col(const uhpc_csv *t, const char *name, int required);
const char *uhpc_csv_cell(const uhpc_csv *t, size_t row, int col);
/* Typed cells; the error names file, line, column and the offending text. */
int uhpc_csv_double(const uhpc_csv *t, size_t row, int col, double *v);
int uhpc_csv_long(const uhpc_csv *t, size_t row, int col, long *v);

/* ---------------------------------------------------------------- statistics ----
 * Least-squares line y = c0 + c1 x with GSL (gsl_fit_linear), the slope's Student-t confidence
 * interval, Pearson r (Fisher-z CI) and Spearman rho. Two-sided p-values: for n <=
 * UHPC_EXACT_P_MAX_N the exact permutation p (all n! orderings of y), else the t-test (Pearson)
 * and the t-approximation (Spearman). */
#define UHPC_EXACT_P_MAX_N 10
typedef struct {
    size_t n;
    int ok;                     /* 0 when n < 3 or x is constant: nothing below is meaningful */
    double c0, c1;              /* intercept, slope */
    double cov00, cov01, cov11; /* parameter covariance (residual variance with n - 2 dof) */
    double sumsq;               /* residual sum of squares */
    double s;                   /* residual standard deviation sqrt(sumsq / (n - 2)) */
    double t_crit;              /* t_{1 - alpha/2, n-2} */
    double c1_lo, c1_hi;        /* slope confidence interval */
    double pearson_r, pearson_p;
    double r_lo, r_hi; /* Fisher-z confidence interval of r (NaN when n <= 3) */
    double spearman_rho, spearman_p;
    int p_exact; /* 1: both p-values are exact permutation p-values */
    double xmean;
} uhpc_linfit;

/* level: confidence level, e.g. 0.95 */
int uhpc_linfit_compute(const double *x, const double *y, size_t n, double level, uhpc_linfit *f);
/* Confidence band of the mean response at x: yhat +- t sqrt(cov00 + 2 x cov01 + x^2 cov11). */
void uhpc_linfit_band(const uhpc_linfit *f, double x, double *yhat, double *lo, double *hi);
/* Two-sided p-value of a correlation coefficient r from n pairs (t = r sqrt((n-2)/(1-r^2))). */
double uhpc_corr_pvalue(double r, size_t n);
/* Exact two-sided permutation p-value of the correlation of x and y (share of the n! orderings
 * of y whose |r| reaches the observed one); NaN when n < 2 or n > UHPC_EXACT_P_MAX_N. */
double uhpc_corr_perm_pvalue(const double *x, const double *y, size_t n);

/* Censored-normal (Tobit type I, right-censored) maximum-likelihood line:
 *   y_i = a + b x_i + e_i, e_i ~ N(0, sigma^2); failures contribute the density, runouts
 *   (censored[i] = 1, y_i = log10 of the cycles reached) contribute P(Y > y_i).
 * Maximised with GSL's BFGS (gsl_multimin_fdfminimizer_vector_bfgs2) over (a, b, ln sigma),
 * standard errors from the inverse of the numerical Hessian of -log L (Wald intervals). */
typedef struct {
    size_t n, n_censored;
    int ok, converged;
    double a, b, sigma;
    double se_a, se_b;
    double b_lo, b_hi; /* Wald interval with the normal quantile at `level` */
    double loglik;
    int iterations;
} uhpc_tobit;

int uhpc_tobit_fit(const double *x, const double *y, const int *censored, size_t n, double level,
                   uhpc_tobit *t);
/* Log-likelihood of (a, b, sigma), exposed for tests. */
double uhpc_tobit_loglik(const double *x, const double *y, const int *censored, size_t n, double a,
                         double b, double sigma);

/* ---------------------------------------------------------------- results.h5 reader ----
 * Exactly the layout of docs/formats.md (results) (format "uhpc-results", version 1). A dataset or
 * attribute the report needs that is absent gives UHPC_EFORMAT naming it. */
typedef struct {
    char name[64];
    long cycle;
    double n_over_nf, time_s, stress_pa, strain;
    size_t np, nb;
} uhpc_snapshot_info;

typedef struct {
    char path[1024];
    char protocol[16]; /* "static" | "fatigue" */
    char device[16];
    char material[64]; /* optional root attribute "material" ("" when absent) */
    double delta;      /* optional root attribute "delta" (NaN when absent) */
    /* /timeseries */
    size_t T;
    double *time_s, *strain, *stress_pa;
    int32_t *ts_cycle;
    /* /cycles (fatigue) */
    size_t C;
    int32_t *cycle;
    double *strain_max, *strain_min, *stress_max_pa, *stress_min_pa, *secant_pa;
    int64_t *broken[3]; /* per cycle, binder / itz / aggregate */
    /* quasi-static indicators per cycle (NaN where the file predates them): kinetic / elastic
     * energy and top / bottom force imbalance at the upper load and their cycle maxima */
    double *keee_pk, *imb_pk, *keee_max, *imb_max;
    /* /summary */
    long n_particles, n_bonds[3];
    long cycles_to_failure, failed, max_cycles; /* fatigue */
    double s_upper, s_lower, reference_strength_pa;
    double cycle_period_s, wave_transit_s; /* NaN when absent */
    double strength_pa, youngs_modulus_pa; /* static */
    /* /snapshots */
    size_t nsnap;
    uhpc_snapshot_info *snap;
} uhpc_results;

int uhpc_results_read(const char *path, uhpc_results *r);
void uhpc_results_free(uhpc_results *r);

/* One snapshot's particle data: positions [3 np], sigma_zz [np], phase [np]. */
typedef struct {
    size_t np;
    double *pos, *szz;
    uint8_t *phase;
    double bond_diameter_median; /* NaN when the snapshot has no bonds */
} uhpc_snapshot;

int uhpc_snapshot_read(const char *path, const char *name, uhpc_snapshot *s);
void uhpc_snapshot_free(uhpc_snapshot *s);

/* ---------------------------------------------------------------- reports ---- */
typedef struct {
    double level;      /* confidence level, default 0.95 */
    long min_n;        /* fewer failures than this per material -> "too few to conclude" warning */
    int width, height; /* pixel size of the main figure */
    int quiet;
} uhpc_report_opts;

void uhpc_report_opts_default(uhpc_report_opts *o);

/* SPECIMENS.csv: specimen, material, clinker_ratio, cycles_to_failure [, runout (0/1)].
 * Writes correlation.{png,svg,json,csv} and correlation.html into out_dir. */
int uhpc_report_correlation(const char *csv_path, const char *out_dir, const uhpc_report_opts *o);

/* One results.h5: figures, run.json, cycles.csv, stress_stages.csv, run.html. */
int uhpc_report_run(const char *results_path, const char *out_dir, const uhpc_report_opts *o);

/* Many runs: the runs.csv manifest in runs_dir (columns results, material, delta) or, without
 * it, every results file below runs_dir carrying root attributes material and delta.
 * band_csv (may be NULL): experimental S-N data (columns Smax + cycles_to_failure: points, or
 * Smax + N_low + N_high: a band). reference_csv (may be NULL): Table-5-like reference lifetimes
 * (data/paper/table5_lifetime.csv). Writes sn.{png,svg}, lifetime_table.csv, runs.csv, runs.json,
 * runs.html. */
int uhpc_report_runs(const char *runs_dir, const char *out_dir, const char *band_csv,
                     const char *reference_csv, const uhpc_report_opts *o);

#ifdef __cplusplus
}
#endif
#endif
