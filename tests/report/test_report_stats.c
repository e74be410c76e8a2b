/* Statistics against values computed by hand (closed forms noted next to each number). */
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/report.h"

#include <math.h>

/* t_{0.975} with 2 degrees of freedom: the t(2) quantile is (2p-1)/sqrt(2p(1-p)) */
static double t975_df2(void)
{
    return 0.95 / sqrt(2 * 0.975 * 0.025);
}

static void hand_set(void **state)
{
    (void)state;
    /* x = 1..4, y = 1,3,2,4: xbar = ybar = 2.5, Sxx = Syy = 5, Sxy = 4 -> b = 0.8, a = 0.5,
     * r = 0.8, residuals -0.3, 0.9, -0.9, 0.3 -> SSE = 1.8, s^2 = 0.9, SE(b) = sqrt(0.18) */
    const double x[4] = {1, 2, 3, 4}, y[4] = {1, 3, 2, 4};
    uhpc_linfit f;
    assert_int_equal(uhpc_linfit_compute(x, y, 4, 0.95, &f), 0);
    assert_true(f.ok);
    assert_true(fabs(f.c1 - 0.8) < 1e-12);
    assert_true(fabs(f.c0 - 0.5) < 1e-12);
    assert_true(fabs(f.sumsq - 1.8) < 1e-12);
    assert_true(fabs(f.s - sqrt(0.9)) < 1e-12);
    assert_true(fabs(f.cov11 - 0.18) < 1e-12);
    assert_true(fabs(f.t_crit - t975_df2()) < 1e-9);
    assert_true(fabs(f.c1_lo - (0.8 - t975_df2() * sqrt(0.18))) < 1e-9);
    assert_true(fabs(f.c1_hi - (0.8 + t975_df2() * sqrt(0.18))) < 1e-9);
    assert_true(fabs(f.pearson_r - 0.8) < 1e-12);
    /* exact permutation p (n = 4 <= UHPC_EXACT_P_MAX_N): Sxy = sum i p(i) - 25 over the 24
     * orderings p of y; observed 29 - 25 = 4. |Sxy| >= 4: sum 30 (identity), 29 (three adjacent
     * swaps) and their mirrors 20, 21 -> 8 / 24 = 1/3 (the t-test would say 0.2) */
    assert_true(f.p_exact);
    assert_true(fabs(f.pearson_p - 1.0 / 3.0) < 1e-12);
    /* ranks equal the values -> rho = r = 0.8, same permutation p */
    assert_true(fabs(f.spearman_rho - 0.8) < 1e-12);
    assert_true(fabs(f.spearman_p - 1.0 / 3.0) < 1e-12);
    /* t = 0.8 sqrt(2 / 0.36) = 1.8856; t(2) tail: Q = 1/2 - t / (2 sqrt(2 + t^2)) = 0.1 */
    assert_true(fabs(uhpc_corr_pvalue(0.8, 4) - 0.2) < 1e-9);
    /* Fisher z: tanh(atanh(0.8) -+ 1.959964 / sqrt(n - 3)) */
    assert_true(fabs(f.r_lo - tanh(atanh(0.8) - 1.959963984540054)) < 1e-9);
    assert_true(fabs(f.r_hi - tanh(atanh(0.8) + 1.959963984540054)) < 1e-9);
    /* band of the mean: s^2 (1/n + (x - xbar)^2 / Sxx); at x = 2.5: 0.9/4; at x = 1: 0.63 */
    double yh, lo, hi;
    uhpc_linfit_band(&f, 2.5, &yh, &lo, &hi);
    assert_true(fabs(yh - 2.5) < 1e-12);
    assert_true(fabs(hi - yh - t975_df2() * sqrt(0.225)) < 1e-9);
    assert_true(fabs(yh - lo - t975_df2() * sqrt(0.225)) < 1e-9);
    uhpc_linfit_band(&f, 1.0, &yh, &lo, &hi);
    assert_true(fabs(yh - 1.3) < 1e-12);
    assert_true(fabs(hi - yh - t975_df2() * sqrt(0.63)) < 1e-9);
}

static void perfect_set(void **state)
{
    (void)state;
    /* log10 N = 1 + 10 x exactly */
    const double x[4] = {0.1, 0.2, 0.3, 0.4}, y[4] = {2, 3, 4, 5};
    uhpc_linfit f;
    assert_int_equal(uhpc_linfit_compute(x, y, 4, 0.95, &f), 0);
    assert_true(f.ok);
    assert_true(fabs(f.c1 - 10) < 1e-9);
    assert_true(fabs(f.c0 - 1) < 1e-9);
    assert_true(fabs(f.pearson_r - 1) < 1e-12);
    /* only the identity and the reversal reach |r| = 1: 2 / 4! */
    assert_true(fabs(f.pearson_p - 1.0 / 12.0) < 1e-12);
    assert_true(fabs(f.spearman_rho - 1) < 1e-12);
    assert_true(fabs(f.spearman_p - 1.0 / 12.0) < 1e-12);
    assert_true(f.c1_hi - f.c1_lo < 1e-6);
    /* perfectly anti-correlated */
    const double yn[4] = {5, 4, 3, 2};
    assert_int_equal(uhpc_linfit_compute(x, yn, 4, 0.95, &f), 0);
    assert_true(fabs(f.pearson_r + 1) < 1e-12);
    assert_true(fabs(f.spearman_rho + 1) < 1e-12);
    assert_true(fabs(f.c1 + 10) < 1e-9);
}

static void uncorrelated_set(void **state)
{
    (void)state;
    /* x = 1..5, y = 2,4,1,4,2: dx = -2..2, dy = -0.6,1.4,-1.6,1.4,-0.6 -> Sxy = 0; y ranks
     * 2.5,4.5,1,4.5,2.5 are symmetric too -> rho = 0; t = 0 -> p = 1 */
    const double x[5] = {1, 2, 3, 4, 5}, y[5] = {2, 4, 1, 4, 2};
    uhpc_linfit f;
    assert_int_equal(uhpc_linfit_compute(x, y, 5, 0.95, &f), 0);
    assert_true(f.ok);
    assert_true(fabs(f.c1) < 1e-12);
    assert_true(fabs(f.c0 - 2.6) < 1e-12);
    assert_true(fabs(f.pearson_r) < 1e-12);
    assert_true(fabs(f.pearson_p - 1) < 1e-9);
    assert_true(fabs(f.spearman_rho) < 1e-12);
    assert_true(fabs(f.spearman_p - 1) < 1e-9);
    assert_true(f.c1_lo < 0 && f.c1_hi > 0);
}

static void ties_and_small(void **state)
{
    (void)state;
    /* y ranks with a tie: 1, 2.5, 2.5, 4, 5 -> rho = 9.5 / sqrt(10 * 9.5) */
    const double x[5] = {1, 2, 3, 4, 5}, y[5] = {1, 2, 2, 3, 5};
    uhpc_linfit f;
    assert_int_equal(uhpc_linfit_compute(x, y, 5, 0.95, &f), 0);
    assert_true(fabs(f.spearman_rho - 9.5 / sqrt(95.0)) < 1e-12);
    /* n = 3 ranked perfectly: 2 of the 3! orderings reach |rho| = 1 -> p = 1/3 */
    const double x3[3] = {0.08, 0.12, 0.17}, y3[3] = {4.1, 4.6, 5.3};
    assert_int_equal(uhpc_linfit_compute(x3, y3, 3, 0.95, &f), 0);
    assert_true(fabs(f.spearman_rho - 1) < 1e-12);
    assert_true(fabs(f.spearman_p - 1.0 / 3.0) < 1e-12);
    assert_true(isnan(f.r_lo) && isnan(f.r_hi));
    /* above UHPC_EXACT_P_MAX_N the t-approximations: y = x^2 is monotone -> rho = 1, p = 0 */
    double x11[11], y11[11];
    for (int i = 0; i < 11; i++)
        x11[i] = i + 1, y11[i] = (i + 1) * (i + 1);
    assert_int_equal(uhpc_linfit_compute(x11, y11, 11, 0.95, &f), 0);
    assert_false(f.p_exact);
    assert_true(fabs(f.spearman_p) < 1e-12);
    assert_true(fabs(f.pearson_p - uhpc_corr_pvalue(f.pearson_r, 11)) < 1e-15);
    /* n = 3, r = 0.5: t = 1/sqrt(3), t(1) is Cauchy: p = 1 - 2 atan(t) / pi = 2/3 */
    assert_true(fabs(uhpc_corr_pvalue(0.5, 3) - 2.0 / 3.0) < 1e-9);
    /* too few points / constant x: no fit, no error */
    assert_int_equal(uhpc_linfit_compute(x, y, 2, 0.95, &f), 0);
    assert_false(f.ok);
    const double xc[4] = {1, 1, 1, 1};
    assert_int_equal(uhpc_linfit_compute(xc, y, 4, 0.95, &f), 0);
    assert_false(f.ok);
    assert_int_equal(uhpc_linfit_compute(x, y, 5, 1.5, &f), -1);
    assert_int_equal(uhpc_error_code(), UHPC_ERANGE);
    uhpc_error_clear();
}

/* independent log-likelihood (libm erfc) */
static double ll_ref(const double *x, const double *y, const int *c, size_t n, double a, double b,
                     double s)
{
    double ll = 0;
    for (size_t i = 0; i < n; i++) {
        double z = (y[i] - a - b * x[i]) / s;
        ll += c[i] ? log(0.5 * erfc(z / sqrt(2.0))) : -0.5 * z * z - log(s) - 0.5 * log(2 * M_PI);
    }
    return ll;
}

static void tobit_uncensored_is_ols(void **state)
{
    (void)state;
    const double x[4] = {1, 2, 3, 4}, y[4] = {1, 3, 2, 4};
    const int c[4] = {0, 0, 0, 0};
    uhpc_tobit t;
    assert_int_equal(uhpc_tobit_fit(x, y, c, 4, 0.95, &t), 0);
    assert_true(t.ok && t.converged);
    /* normal ML = least squares; sigma_ML^2 = SSE / n = 0.45; SE(b)^2 = sigma^2 / Sxx = 0.09 */
    assert_true(fabs(t.b - 0.8) < 1e-6);
    assert_true(fabs(t.a - 0.5) < 1e-6);
    assert_true(fabs(t.sigma - sqrt(0.45)) < 1e-6);
    assert_true(fabs(t.se_b - 0.3) < 1e-4);
}

static void tobit_censored_is_max(void **state)
{
    (void)state;
    /* two runouts at high x stopped below where the failure trend would put them */
    const double x[7] = {0.08, 0.10, 0.11, 0.12, 0.13, 0.15, 0.16};
    const double y[7] = {3.08, 3.40, 3.28, 3.49, 3.90, 4.00, 4.00};
    const int c[7] = {0, 0, 0, 0, 0, 1, 1};
    uhpc_tobit t;
    assert_int_equal(uhpc_tobit_fit(x, y, c, 7, 0.95, &t), 0);
    assert_true(t.ok && t.converged);
    assert_int_equal(t.n_censored, 2);
    /* the library likelihood equals the independent one */
    assert_true(fabs(uhpc_tobit_loglik(x, y, c, 7, 1.0, 20.0, 0.2) -
                     ll_ref(x, y, c, 7, 1.0, 20.0, 0.2)) < 1e-9);
    double l0 = ll_ref(x, y, c, 7, t.a, t.b, t.sigma);
    assert_true(fabs(l0 - t.loglik) < 1e-9);
    /* a maximum: zero gradient by central differences, lower likelihood all around */
    double p[3] = {t.a, t.b, t.sigma}, h[3] = {1e-5, 1e-4, 1e-6};
    for (int k = 0; k < 3; k++) {
        double q1[3] = {p[0], p[1], p[2]}, q2[3] = {p[0], p[1], p[2]};
        q1[k] += h[k];
        q2[k] -= h[k];
        double g =
            (ll_ref(x, y, c, 7, q1[0], q1[1], q1[2]) - ll_ref(x, y, c, 7, q2[0], q2[1], q2[2])) /
            (2 * h[k]);
        assert_true(fabs(g) < 1e-3 * (k == 1 ? 10 : 1));
        for (int sgn = -1; sgn <= 1; sgn += 2) {
            double q[3] = {p[0], p[1], p[2]};
            q[k] += sgn * 1e3 * h[k];
            assert_true(ll_ref(x, y, c, 7, q[0], q[1], q[2]) < l0);
        }
    }
    assert_true(t.b_lo < t.b && t.b < t.b_hi);
    /* fewer than three failures: no fit */
    const int c2[7] = {0, 0, 1, 1, 1, 1, 1};
    assert_int_equal(uhpc_tobit_fit(x, y, c2, 7, 0.95, &t), 0);
    assert_false(t.ok);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(hand_set),
        cmocka_unit_test(perfect_set),
        cmocka_unit_test(uncorrelated_set),
        cmocka_unit_test(ties_and_small),
        cmocka_unit_test(tobit_uncensored_is_ols),
        cmocka_unit_test(tobit_censored_is_max),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
