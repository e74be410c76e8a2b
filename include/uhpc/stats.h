/* uhpc statistics: censored log-normal S-N regression and the forward selection of missing
 * terms that `uhpc loop` runs on its residuals (model/sn_regression.c, model/sn_select.c,
 * docs/loop.md "Statistics").
 *
 * Model: log10 N_i = offset_i + x_i' beta + sigma eps_i, eps_i ~ N(0, 1), i.e. a log-normal life
 * (R's survreg(Surv(log10 N, failed) ~ ..., dist = "gaussian")). A run-out is right-censored:
 * it contributes log P(log10 N > y_i) = log Q((y_i - mu_i) / sigma) to the likelihood instead of
 * the density. Fitted by maximum likelihood in (beta, log sigma); standard errors from the
 * inverse of the observed information (the analytic Hessian of -log L at the optimum).
 *
 * Design matrices are built from named terms over a data frame of numeric and categorical
 * columns: main effects (categorical: treatment contrasts against the first level in sorted
 * order), interactions a:b, a numeric term within one level of a categorical column
 * (x * [g = level]) and thresholds (hinge max(0, x - c)). All functions return 0 / -1 with the
 * uhpc error set. */
#ifndef UHPC_STATS_H
#define UHPC_STATS_H

#ifdef __cplusplus
extern "C" {
#endif

#define UHPC_SN_MAXCOL 48 /* columns of a frame */
#define UHPC_SN_MAXLEV 24 /* levels of a categorical column */
#define UHPC_SN_MAXP 40   /* regression coefficients (design columns) */
#define UHPC_SN_MAXTERM 24

/* ---------------------------------------------------------------- data frame ---- */
typedef struct {
    char name[64];
    char why[160];
} uhpc_sn_note;

typedef struct {
    char name[64];
    int categorical;
    double *v; /* numeric values [n] (NULL when categorical) */
    int *code; /* categorical: level index [n] */
    int nlev;
    char lev[UHPC_SN_MAXLEV][48]; /* level names, sorted; lev[0] is the reference */
} uhpc_sn_col;

typedef struct {
    char path[1024];
    int n;
    double *y; /* log10 cycles [n] */
    int *cens; /* 1: run-out (life > 10^y), 0: failure */
    char **id; /* specimen names [n] (row numbers when the file has no specimen column) */
    int ncol;
    uhpc_sn_col col[UHPC_SN_MAXCOL];
    int nskipped;
    uhpc_sn_note skipped[UHPC_SN_MAXCOL]; /* columns that are not candidates, and why */
} uhpc_sn_frame;

/* Read a CSV of one row per specimen: `cycles_to_failure` (> 0; also `N`), optional `runout`
 * (0/1), optional `specimen`; every other column becomes a numeric column when all its cells
 * parse as numbers, else a categorical one. Columns `Smax` / `Smin` are read as s_max / s_min.
 * Empty, constant and identifier-like (all values distinct strings) columns are skipped with a
 * note; a partly empty column is an error naming the line. */
int uhpc_sn_frame_read(const char *path, uhpc_sn_frame *f);
/* Build a frame in memory (tests, the loop): n rows, y and cens copied; then add columns. */
int uhpc_sn_frame_init(uhpc_sn_frame *f, int n, const double *log10N, const int *cens);
int uhpc_sn_frame_add_num(uhpc_sn_frame *f, const char *name, const double *v);
int uhpc_sn_frame_add_cat(uhpc_sn_frame *f, const char *name, const char *const *v);
void uhpc_sn_frame_free(uhpc_sn_frame *f);
/* column index by name, -1 when absent */
int uhpc_sn_frame_col(const uhpc_sn_frame *f, const char *name);

/* ---------------------------------------------------------------- terms ---- */
enum {
    UHPC_SN_MAIN,   /* column a (numeric: one column; categorical: nlev - 1 dummies) */
    UHPC_SN_INTER,  /* a:b, products of a's and b's design columns */
    UHPC_SN_WITHIN, /* numeric a times [categorical b = level] */
    UHPC_SN_HINGE   /* max(0, a - c), numeric a */
};
typedef struct {
    int kind, a, b, level;
    double c;
} uhpc_sn_term;

/* "x", "a:b", "x@g=level", "hinge(x,c)"; errors name the text and the frame's columns. */
int uhpc_sn_term_parse(const uhpc_sn_frame *f, const char *text, uhpc_sn_term *t);
/* the term's name in the same syntax */
void uhpc_sn_term_name(const uhpc_sn_frame *f, const uhpc_sn_term *t, char *buf, int size);
/* number of design columns of a term */
int uhpc_sn_term_width(const uhpc_sn_frame *f, const uhpc_sn_term *t);

/* ---------------------------------------------------------------- fit ---- */
typedef struct {
    int n, n_cens, p;          /* specimens used, of which run-outs; coefficients */
    double beta[UHPC_SN_MAXP]; /* beta[0] = intercept */
    double se[UHPC_SN_MAXP];
    char name[UHPC_SN_MAXP][96]; /* coefficient names ("(Intercept)", "s_max", "materialuhpc") */
    int term_of[UHPC_SN_MAXP];   /* term index of each coefficient (-1: intercept) */
    double log_sigma, se_log_sigma, sigma;
    double loglik;
    double cov[(UHPC_SN_MAXP + 1) * (UHPC_SN_MAXP + 1)]; /* of (beta, log sigma), row-major */
    int converged, iterations;
} uhpc_sn_fit;

/* Censored fit on a design matrix X [n x p] (row-major, column 0 the intercept's 1s): use[i]
 * (NULL: all) selects the rows, offset (NULL: 0) is a known part of the mean. Fails with
 * UHPC_EINVAL when the design is not of full rank or fewer than p + 1 failures are used. */
int uhpc_sn_censreg(const double *X, const double *y, const int *cens, const double *offset,
                    const int *use, int n, int p, uhpc_sn_fit *fit);
/* Design matrix of intercept + terms (allocated, free()); *p its width; names optional. */
int uhpc_sn_design(const uhpc_sn_frame *f, const uhpc_sn_term *t, int nt, double **X, int *p,
                   char (*names)[96], int *term_of);
/* Fit intercept + terms on the frame. */
int uhpc_sn_fit_terms(const uhpc_sn_frame *f, const uhpc_sn_term *t, int nt, const int *use,
                      const double *offset, uhpc_sn_fit *fit);
/* Log-likelihood of given parameters (the function the fit maximises). */
double uhpc_sn_loglik(const double *X, const double *y, const int *cens, const double *offset,
                      const int *use, int n, int p, const double *beta, double log_sigma);
/* Likelihood-ratio test of nested fits: p = P(chi2_df > 2 (ll1 - ll0)). */
double uhpc_sn_lr_p(double ll0, double ll1, int df);
/* Its small-sample form, used by the selection: the LR statistic turned into the F statistic
 * (exp(LR / n) - 1) (n - k) / df, k the larger model's coefficients, p from F(df, n - k). Exact
 * for uncensored Gaussian linear models (the LR is then n log(RSS0 / RSS1)); with run-outs n is
 * the number of failures. q = k + 1 (sigma counted). */
double uhpc_sn_lr_p_small(double ll0, double ll1, int df, int n, int q);
/* Leave-one-out over the failures: refit without specimen i, predict it; RMSE of log10 N.
 * pred (optional, [n]) receives the out-of-sample predictions (NaN for run-outs). */
int uhpc_sn_loo(const uhpc_sn_frame *f, const uhpc_sn_term *t, int nt, const double *offset,
                double *rmse, double *pred);

/* ---------------------------------------------------------------- forward selection ---- */
typedef struct {
    double alpha;         /* family-wise level of the whole selection (0.05; round r: 2^-r of it) */
    double min_effect;    /* minimum effect size, log10 cycles (0.1, see sn_select.c) */
    int max_terms;        /* most terms added (6) */
    int pairs;            /* 1 (default): two main effects at once when no single one enters */
    int hinge_grid;       /* 0 (default): the threshold profiled; k > 0: k quantiles 0.2-0.8 */
    const char *material; /* categorical column that names the material ("material") */
    const char *s_max;    /* the load column ("s_max") */
} uhpc_sn_select_opts;
void uhpc_sn_select_opts_default(uhpc_sn_select_opts *o);

typedef struct {
    uhpc_sn_term term[2]; /* an interaction candidate brings its main effect when absent */
    int nterm, df;
    char name[128];
    char column[64];                   /* the data column it is about */
    double lr, p_raw, p_holm, effect;  /* effect: log10-cycle spread of the term's contribution */
    double estimate, se, ci_lo, ci_hi; /* the candidate's last coefficient, Wald 95 % CI */
    int significant, large_enough;
} uhpc_sn_cand;

typedef struct {
    uhpc_sn_cand cand; /* the candidate as tested when accepted */
    char physical[64]; /* catalogue effect (model/effects.c) when one matches the column */
    double ll_before, ll_after;
} uhpc_sn_step;

typedef struct {
    int nbase, nterm;
    uhpc_sn_term term[UHPC_SN_MAXTERM]; /* declared terms first, then the accepted ones */
    uhpc_sn_fit before, after;
    double cv_before, cv_after; /* LOO RMSE of log10 N on failures */
    int nstep;
    uhpc_sn_step step[UHPC_SN_MAXTERM];
    int nlast; /* candidates tested in the last round (nothing accepted): what was not found */
    uhpc_sn_cand *last;
    int ntested_total; /* LR tests over all rounds */
    int rounds;
    double alpha_last; /* family-wise level of the last round (uhpc_sn_round_alpha) */
} uhpc_sn_select_result;

/* Family-wise level of round r = 1, 2, ...: alpha 2^-r. The rounds' levels sum to less than
 * alpha, so the chance of adding any term without effect over the whole selection is below alpha
 * (Bonferroni over the rounds, Holm within each). */
double uhpc_sn_round_alpha(double alpha, int round);
/* Forward selection from the declared terms base[0..nbase) (offset: optional known part of the
 * mean, e.g. the simulation model's prediction). Each round: every candidate built from the
 * frame's columns is fitted and tested by LR against the current model; Holm over the round's
 * candidates (weighted: each column carries the same weight, half on its pooled term and half
 * shared by its structured forms); the candidate with the smallest p is accepted when its Holm p
 * is below the round's level (uhpc_sn_round_alpha) and its effect size >= min_effect; refit and
 * repeat until none is accepted. */
int uhpc_sn_select(const uhpc_sn_frame *f, const uhpc_sn_term *base, int nbase,
                   const double *offset, const uhpc_sn_select_opts *o, uhpc_sn_select_result *r);
void uhpc_sn_select_free(uhpc_sn_select_result *r);
/* The loop's declared terms when none are given: s_max (required), the material column when it
 * has two or more levels, clinker_ratio when present (the project's chain clinker ratio ->
 * damage -> life). Errors name the frame's file when s_max is missing. */
int uhpc_sn_declared_default(const uhpc_sn_frame *f, const uhpc_sn_select_opts *o, uhpc_sn_term *t,
                             int *nt);

#ifdef __cplusplus
}
#endif
#endif
