/* Correlation statistics through GSL: least squares, Student-t intervals, Pearson, Spearman,
 * and a censored-normal (Tobit) maximum-likelihood line for runouts. */
#include "uhpc/core.h"
#include "uhpc/report.h"

#include <gsl/gsl_blas.h>
#include <gsl/gsl_cdf.h>
#include <gsl/gsl_fit.h>
#include <gsl/gsl_math.h>
#include <gsl/gsl_multimin.h>
#include <gsl/gsl_sf_erf.h>
#include <gsl/gsl_statistics_double.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

double uhpc_corr_pvalue(double r, size_t n)
{
    if (n < 3 || !isfinite(r))
        return NAN;
    if (fabs(r) >= 1.0)
        return 0.0;
    double df = (double)n - 2.0;
    double t = fabs(r) * sqrt(df / (1.0 - r * r));
    return 2.0 * gsl_cdf_tdist_Q(t, df);
}

/* Midranks (ties share the mean of their ranks), as Spearman's rho uses them */
static void midranks(const double *v, size_t n, double *rk)
{
    for (size_t i = 0; i < n; i++) {
        double less = 0, equal = 0;
        for (size_t j = 0; j < n; j++)
            less += v[j] < v[i], equal += v[j] == v[i];
        rk[i] = less + 0.5 * (equal + 1);
    }
}

double uhpc_corr_perm_pvalue(const double *x, const double *y, size_t n)
{
    if (n < 2 || n > UHPC_EXACT_P_MAX_N)
        return NAN;
    /* r is proportional to S = sum xc_i yc_p(i) over the permutations p of y (means and variances
     * do not change), so count |S_p| >= |S_obs| over all n! permutations (Heap's algorithm, one
     * swap and an O(1) update of S per permutation) */
    double xm = 0, ym = 0, xc[UHPC_EXACT_P_MAX_N], yc[UHPC_EXACT_P_MAX_N];
    for (size_t i = 0; i < n; i++)
        xm += x[i], ym += y[i];
    xm /= (double)n, ym /= (double)n;
    double S = 0, scale = 0;
    for (size_t i = 0; i < n; i++) {
        xc[i] = x[i] - xm, yc[i] = y[i] - ym;
        S += xc[i] * yc[i];
        scale += fabs(xc[i] * yc[i]);
    }
    double thr = fabs(S) - 1e-9 * (scale > 0 ? scale : 1);
    unsigned long long count = fabs(S) >= thr, total = 1;
    size_t c[UHPC_EXACT_P_MAX_N] = {0};
    size_t i = 1;
    while (i < n) {
        if (c[i] < i) {
            size_t j = (i % 2 == 0) ? 0 : c[i];
            S += (xc[j] - xc[i]) * (yc[i] - yc[j]);
            double t = yc[i];
            yc[i] = yc[j];
            yc[j] = t;
            total++;
            count += fabs(S) >= thr;
            c[i]++;
            i = 1;
        } else {
            c[i] = 0;
            i++;
        }
    }
    return (double)count / (double)total;
}

int uhpc_linfit_compute(const double *x, const double *y, size_t n, double level, uhpc_linfit *f)
{
    memset(f, 0, sizeof *f);
    f->n = n;
    double nan = NAN;
    f->c0 = f->c1 = f->cov00 = f->cov01 = f->cov11 = f->sumsq = f->s = f->t_crit = nan;
    f->c1_lo = f->c1_hi = f->pearson_r = f->pearson_p = f->r_lo = f->r_hi = nan;
    f->spearman_rho = f->spearman_p = f->xmean = nan;
    if (!(level > 0 && level < 1))
        return uhpc_error_set(UHPC_ERANGE, "confidence level %g must be in (0, 1)", level);
    if (n < 3)
        return 0;
    f->xmean = gsl_stats_mean(x, 1, n);
    double sxx = 0;
    for (size_t i = 0; i < n; i++)
        sxx += (x[i] - f->xmean) * (x[i] - f->xmean);
    if (!(sxx > 0))
        return 0;
    gsl_fit_linear(x, 1, y, 1, n, &f->c0, &f->c1, &f->cov00, &f->cov01, &f->cov11, &f->sumsq);
    double df = (double)n - 2.0;
    f->s = sqrt(f->sumsq / df);
    f->t_crit = gsl_cdf_tdist_Pinv(0.5 + 0.5 * level, df);
    double se = sqrt(f->cov11);
    f->c1_lo = f->c1 - f->t_crit * se;
    f->c1_hi = f->c1 + f->t_crit * se;
    double syy = 0;
    for (size_t i = 0; i < n; i++)
        syy += (y[i] - gsl_stats_mean(y, 1, n)) * (y[i] - gsl_stats_mean(y, 1, n));
    if (syy > 0) {
        f->pearson_r = gsl_stats_correlation(x, 1, y, 1, n);
        /* rounding can push a perfect correlation a hair past 1 */
        if (f->pearson_r > 1)
            f->pearson_r = 1;
        if (f->pearson_r < -1)
            f->pearson_r = -1;
        f->p_exact = n <= UHPC_EXACT_P_MAX_N;
        f->pearson_p =
            f->p_exact ? uhpc_corr_perm_pvalue(x, y, n) : uhpc_corr_pvalue(f->pearson_r, n);
        double *work = malloc(2 * n * sizeof *work);
        if (!work)
            return uhpc_error_set(UHPC_ENOMEM, "out of memory (Spearman work space)");
        f->spearman_rho = gsl_stats_spearman(x, 1, y, 1, n, work);
        free(work);
        if (f->spearman_rho > 1)
            f->spearman_rho = 1;
        if (f->spearman_rho < -1)
            f->spearman_rho = -1;
        /* small n: the exact permutation distribution of rho (the t-approximation of
         * scipy.stats.spearmanr gives p = 0 for n = 3 and rho = 1, where the exact p is 1/3);
         * larger n: the t-approximation */
        if (f->p_exact) {
            double *rx = malloc(2 * n * sizeof *rx);
            if (!rx)
                return uhpc_error_set(UHPC_ENOMEM, "out of memory (Spearman ranks)");
            midranks(x, n, rx);
            midranks(y, n, rx + n);
            f->spearman_p = uhpc_corr_perm_pvalue(rx, rx + n, n);
            free(rx);
        } else {
            f->spearman_p = uhpc_corr_pvalue(f->spearman_rho, n);
        }
        if (n > 3 && fabs(f->pearson_r) < 1) {
            double z = atanh(f->pearson_r), zc = gsl_cdf_ugaussian_Pinv(0.5 + 0.5 * level);
            double sz = 1.0 / sqrt((double)n - 3.0);
            f->r_lo = tanh(z - zc * sz);
            f->r_hi = tanh(z + zc * sz);
        } else if (n > 3) {
            f->r_lo = f->r_hi = f->pearson_r;
        }
    } else {
        /* y constant: slope 0 exactly, no correlation defined */
        f->pearson_r = f->spearman_rho = NAN;
    }
    f->ok = 1;
    return 0;
}

void uhpc_linfit_band(const uhpc_linfit *f, double x, double *yhat, double *lo, double *hi)
{
    *yhat = f->c0 + f->c1 * x;
    double v = f->cov00 + 2 * x * f->cov01 + x * x * f->cov11;
    double h = f->t_crit * sqrt(v > 0 ? v : 0);
    *lo = *yhat - h;
    *hi = *yhat + h;
}

/* ---- censored-normal maximum likelihood ---- */

typedef struct {
    const double *x, *y;
    const int *c;
    size_t n;
} tobit_data;

/* log of the upper normal tail Q(z) = P(Z > z), accurate far into the tail */
static double log_q(double z)
{
    return gsl_sf_log_erfc(z / M_SQRT2) - M_LN2;
}

double uhpc_tobit_loglik(const double *x, const double *y, const int *censored, size_t n, double a,
                         double b, double sigma)
{
    double ll = 0;
    for (size_t i = 0; i < n; i++) {
        double z = (y[i] - a - b * x[i]) / sigma;
        if (censored && censored[i])
            ll += log_q(z);
        else
            ll += -0.5 * z * z - log(sigma) - 0.5 * log(2 * M_PI);
    }
    return ll;
}

/* parameters p = (a, b, ln sigma); minimise -log L */
static double tobit_f(const gsl_vector *p, void *vd)
{
    const tobit_data *d = vd;
    double a = gsl_vector_get(p, 0), b = gsl_vector_get(p, 1), s = exp(gsl_vector_get(p, 2));
    return -uhpc_tobit_loglik(d->x, d->y, d->c, d->n, a, b, s);
}

static void tobit_df(const gsl_vector *p, void *vd, gsl_vector *g)
{
    const tobit_data *d = vd;
    double a = gsl_vector_get(p, 0), b = gsl_vector_get(p, 1), ls = gsl_vector_get(p, 2);
    double s = exp(ls);
    double ga = 0, gb = 0, gl = 0;
    for (size_t i = 0; i < d->n; i++) {
        double z = (d->y[i] - a - b * d->x[i]) / s;
        /* d(log term)/dz; dz/da = -1/s, dz/db = -x/s, dz/dln s = -z */
        double dz, extra = 0;
        if (d->c[i]) {
            /* d log Q / dz = -phi(z) / Q(z) (inverse Mills ratio), in logs for the far tail */
            dz = -exp(-0.5 * z * z - 0.5 * log(2 * M_PI) - log_q(z));
        } else {
            dz = -z;
            extra = -1.0; /* from -log s */
        }
        ga += dz * (-1.0 / s);
        gb += dz * (-d->x[i] / s);
        gl += dz * (-z) + extra;
    }
    gsl_vector_set(g, 0, -ga);
    gsl_vector_set(g, 1, -gb);
    gsl_vector_set(g, 2, -gl);
}

static void tobit_fdf(const gsl_vector *p, void *vd, double *f, gsl_vector *g)
{
    *f = tobit_f(p, vd);
    tobit_df(p, vd, g);
}

int uhpc_tobit_fit(const double *x, const double *y, const int *censored, size_t n, double level,
                   uhpc_tobit *t)
{
    memset(t, 0, sizeof *t);
    t->n = n;
    t->a = t->b = t->sigma = t->se_a = t->se_b = t->b_lo = t->b_hi = t->loglik = NAN;
    for (size_t i = 0; i < n; i++)
        t->n_censored += censored[i] != 0;
    /* three parameters need at least three exact failures for a bounded likelihood */
    if (n - t->n_censored < 3)
        return 0;
    /* start: ordinary least squares treating every point as exact */
    double c0, c1, c00, c01, c11, ss;
    gsl_fit_linear(x, 1, y, 1, n, &c0, &c1, &c00, &c01, &c11, &ss);
    double s0 = sqrt(ss / (double)n);
    if (!(s0 > 1e-6))
        s0 = 1e-3 + 0.1 * gsl_stats_sd(y, 1, n);
    if (!(s0 > 0) || !isfinite(c1))
        return 0;
    /* centre x: decorrelates intercept and slope, which the BFGS line searches need when the
     * clinker ratios span a narrow range far from 0 */
    double xm = gsl_stats_mean(x, 1, n);
    double *xc = malloc(n * sizeof *xc);
    if (!xc)
        return uhpc_error_set(UHPC_ENOMEM, "out of memory (censored fit)");
    for (size_t i = 0; i < n; i++)
        xc[i] = x[i] - xm;
    c0 += c1 * xm;
    tobit_data d = {xc, y, censored, n};
    gsl_multimin_function_fdf fn = {tobit_f, tobit_df, tobit_fdf, 3, &d};
    gsl_vector *p = gsl_vector_alloc(3);
    gsl_vector_set(p, 0, c0);
    gsl_vector_set(p, 1, c1);
    gsl_vector_set(p, 2, log(s0));
    gsl_multimin_fdfminimizer *m =
        gsl_multimin_fdfminimizer_alloc(gsl_multimin_fdfminimizer_vector_bfgs2, 3);
    if (!p || !m) {
        free(xc);
        gsl_vector_free(p);
        gsl_multimin_fdfminimizer_free(m);
        return uhpc_error_set(UHPC_ENOMEM, "out of memory (censored fit)");
    }
    gsl_multimin_fdfminimizer_set(m, &fn, p, 0.1 * s0, 0.1);
    int status = GSL_CONTINUE, it = 0;
    while (status == GSL_CONTINUE && it < 1000) {
        it++;
        if (gsl_multimin_fdfminimizer_iterate(m))
            break; /* no further progress possible: judged by the gradient below */
        status = gsl_multimin_test_gradient(m->gradient, 1e-8);
    }
    t->iterations = it;
    t->converged = status == GSL_SUCCESS || gsl_blas_dnrm2(m->gradient) < 1e-6;
    double ac = gsl_vector_get(m->x, 0);
    t->b = gsl_vector_get(m->x, 1);
    t->a = ac - t->b * xm;
    t->sigma = exp(gsl_vector_get(m->x, 2));
    t->loglik = -m->f;
    /* observed information: central differences of the analytic gradient */
    double H[3][3];
    gsl_vector *q = gsl_vector_alloc(3), *g1 = gsl_vector_alloc(3), *g2 = gsl_vector_alloc(3);
    for (int j = 0; j < 3; j++) {
        double h = 1e-5 * fmax(1.0, fabs(gsl_vector_get(m->x, j)));
        gsl_vector_memcpy(q, m->x);
        gsl_vector_set(q, j, gsl_vector_get(m->x, j) + h);
        tobit_df(q, &d, g1);
        gsl_vector_set(q, j, gsl_vector_get(m->x, j) - h);
        tobit_df(q, &d, g2);
        for (int k = 0; k < 3; k++)
            H[k][j] = (gsl_vector_get(g1, k) - gsl_vector_get(g2, k)) / (2 * h);
    }
    gsl_vector_free(q);
    gsl_vector_free(g1);
    gsl_vector_free(g2);
    gsl_multimin_fdfminimizer_free(m);
    gsl_vector_free(p);
    free(xc);
    /* symmetrise and invert the 3x3 (cofactors; the Hessian is tiny and SPD at a maximum) */
    for (int j = 0; j < 3; j++)
        for (int k = j + 1; k < 3; k++)
            H[j][k] = H[k][j] = 0.5 * (H[j][k] + H[k][j]);
    double det = H[0][0] * (H[1][1] * H[2][2] - H[1][2] * H[2][1]) -
                 H[0][1] * (H[1][0] * H[2][2] - H[1][2] * H[2][0]) +
                 H[0][2] * (H[1][0] * H[2][1] - H[1][1] * H[2][0]);
    if (det > 0 && isfinite(det)) {
        double inv00 = (H[1][1] * H[2][2] - H[1][2] * H[2][1]) / det;
        double inv11 = (H[0][0] * H[2][2] - H[0][2] * H[2][0]) / det;
        double inv01 = -(H[0][1] * H[2][2] - H[0][2] * H[2][1]) / det;
        /* back to the uncentred intercept a = a_c - b xm */
        double va = inv00 - 2 * xm * inv01 + xm * xm * inv11;
        if (va > 0 && inv11 > 0) {
            t->se_a = sqrt(va);
            t->se_b = sqrt(inv11);
            double zc = gsl_cdf_ugaussian_Pinv(0.5 + 0.5 * level);
            t->b_lo = t->b - zc * t->se_b;
            t->b_hi = t->b + zc * t->se_b;
        }
    }
    t->ok = isfinite(t->a) && isfinite(t->b) && t->sigma > 0;
    return 0;
}
