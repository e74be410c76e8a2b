/* Censored log-normal S-N regression against R's survreg (tests/stats/ref/make_ref.R wrote the
 * data sets and survreg_ref.csv): coefficients, standard errors, Log(scale) and log-likelihood
 * to 1e-5 relative on a set with run-outs, one with factors (string columns) and one with
 * interactions and a threshold; the LR test p-value against R's anova; the reader's errors.
 * Against statsmodels (make_ref_statsmodels.py wrote statsmodels_ref.csv): OLS on a set without
 * run-outs (coefficients, standard errors, log-likelihood, PRESS LOO error, nested F tests) and
 * the censored likelihood maximised by statsmodels' GenericLikelihoodModel. */
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/report.h"
#include "uhpc/stats.h"

#include <math.h>
#include <string.h>

static const char *src(void)
{
    const char *s = getenv("UHPC_SOURCE");
    return s ? s : ".";
}

/* reference value of set/index from survreg_ref.csv */
static double ref(const char *set, int index, int want_se)
{
    char p[1200];
    snprintf(p, sizeof p, "%s/tests/stats/ref/survreg_ref.csv", src());
    uhpc_csv t;
    assert_int_equal(uhpc_csv_read(p, &t), 0);
    int cs = uhpc_csv_col(&t, "set", 1), ci = uhpc_csv_col(&t, "index", 1);
    int cv = uhpc_csv_col(&t, want_se ? "se" : "estimate", 1);
    double v = NAN;
    for (size_t i = 0; i < t.nrows; i++)
        if (!strcmp(uhpc_csv_cell(&t, i, cs), set) && atoi(uhpc_csv_cell(&t, i, ci)) == index)
            v = strtod(uhpc_csv_cell(&t, i, cv), NULL);
    uhpc_csv_free(&t);
    assert_true(isfinite(v));
    return v;
}

static double worst; /* largest relative deviation from R, printed at the end */

static void near(double got, double want, const char *what)
{
    double tol = 1e-5 * fmax(fabs(want), 1e-3);
    worst = fmax(worst, fabs(got - want) / fmax(fabs(want), 1e-3));
    if (!(fabs(got - want) <= tol))
        fail_msg("%s: got %.10g, R %.10g", what, got, want);
}

static void check_set(const char *set, const char *const *terms, int nt, int runouts)
{
    char p[1200];
    snprintf(p, sizeof p, "%s/tests/stats/ref/%s.csv", src(), set);
    uhpc_sn_frame f;
    assert_int_equal(uhpc_sn_frame_read(p, &f), 0);
    int nc = 0;
    for (int i = 0; i < f.n; i++)
        nc += f.cens[i];
    assert_int_equal(nc, runouts);
    uhpc_sn_term t[8];
    for (int k = 0; k < nt; k++)
        assert_int_equal(uhpc_sn_term_parse(&f, terms[k], &t[k]), 0);
    uhpc_sn_fit fit;
    assert_int_equal(uhpc_sn_fit_terms(&f, t, nt, NULL, NULL, &fit), 0);
    assert_true(fit.converged);
    for (int j = 0; j < fit.p; j++) {
        char w[160];
        snprintf(w, sizeof w, "%s %s estimate", set, fit.name[j]);
        near(fit.beta[j], ref(set, j, 0), w);
        snprintf(w, sizeof w, "%s %s se", set, fit.name[j]);
        near(fit.se[j], ref(set, j, 1), w);
    }
    near(fit.log_sigma, ref(set, fit.p, 0), "Log(scale)");
    near(fit.se_log_sigma, ref(set, fit.p, 1), "se Log(scale)");
    near(fit.loglik, ref(set, -1, 0), "loglik");
    uhpc_sn_frame_free(&f);
}

static void t_runouts(void **s)
{
    (void)s;
    const char *terms[] = {"s_max"};
    check_set("runouts", terms, 1, 3);
}

static void t_factor(void **s)
{
    (void)s;
    const char *terms[] = {"s_max", "material", "curing"};
    check_set("factor", terms, 3, 9);
    /* LR test of curing (2 df) against R's anova */
    char p[1200];
    snprintf(p, sizeof p, "%s/tests/stats/ref/factor.csv", src());
    uhpc_sn_frame f;
    assert_int_equal(uhpc_sn_frame_read(p, &f), 0);
    int cc = uhpc_sn_frame_col(&f, "curing");
    assert_true(cc >= 0 && f.col[cc].categorical && f.col[cc].nlev == 3);
    assert_string_equal(f.col[cc].lev[0], "air");
    uhpc_sn_term t[3];
    for (int k = 0; k < 3; k++)
        assert_int_equal(uhpc_sn_term_parse(&f, terms[k], &t[k]), 0);
    uhpc_sn_fit f0, f1;
    assert_int_equal(uhpc_sn_fit_terms(&f, t, 2, NULL, NULL, &f0), 0);
    assert_int_equal(uhpc_sn_fit_terms(&f, t, 3, NULL, NULL, &f1), 0);
    near(uhpc_sn_lr_p(f0.loglik, f1.loglik, 2), ref("factor", -2, 0), "LR p curing");
    uhpc_sn_frame_free(&f);
}

static void t_interaction(void **s)
{
    (void)s;
    const char *terms[] = {"s_max",
                           "material",
                           "clinker_ratio",
                           "hinge(pore_fraction,0.05)",
                           "clinker_ratio:s_max",
                           "s_max:material"};
    check_set("interaction", terms, 6, 7);
}

/* an offset is a known part of the mean: fitting y - o without offset = fitting y with it */
static void t_offset_and_loo(void **s)
{
    (void)s;
    char p[1200];
    snprintf(p, sizeof p, "%s/tests/stats/ref/runouts.csv", src());
    uhpc_sn_frame f;
    assert_int_equal(uhpc_sn_frame_read(p, &f), 0);
    uhpc_sn_term t;
    assert_int_equal(uhpc_sn_term_parse(&f, "s_max", &t), 0);
    double *o = malloc(f.n * sizeof *o);
    int c = uhpc_sn_frame_col(&f, "s_max");
    for (int i = 0; i < f.n; i++)
        o[i] = -10 * f.col[c].v[i];
    uhpc_sn_fit a;
    assert_int_equal(uhpc_sn_fit_terms(&f, &t, 1, NULL, o, &a), 0);
    near(a.beta[1], ref("runouts", 1, 0) + 10, "slope with offset");
    near(a.loglik, ref("runouts", -1, 0), "loglik with offset");
    /* LOO RMSE: bounded below by the in-sample residual scale's order, finite, and larger than
     * the fit's sigma times 0.5 (an out-of-sample error cannot be far below the noise) */
    double rmse, pred[64];
    assert_int_equal(uhpc_sn_loo(&f, &t, 1, NULL, &rmse, pred), 0);
    assert_true(rmse > 0.5 * a.sigma && rmse < 2 * a.sigma);
    for (int i = 0; i < f.n; i++)
        assert_true(f.cens[i] ? isnan(pred[i]) : isfinite(pred[i]));
    free(o);
    uhpc_sn_frame_free(&f);
}

/* value of set/quantity/name from statsmodels_ref.csv (make_ref_statsmodels.py) */
static double smref(const char *set, const char *quantity, const char *name)
{
    char p[1200];
    snprintf(p, sizeof p, "%s/tests/stats/ref/statsmodels_ref.csv", src());
    uhpc_csv t;
    assert_int_equal(uhpc_csv_read(p, &t), 0);
    int cs = uhpc_csv_col(&t, "set", 1), cq = uhpc_csv_col(&t, "quantity", 1);
    int cn = uhpc_csv_col(&t, "name", 1), cv = uhpc_csv_col(&t, "value", 1);
    double v = NAN;
    for (size_t i = 0; i < t.nrows; i++)
        if (!strcmp(uhpc_csv_cell(&t, i, cs), set) && !strcmp(uhpc_csv_cell(&t, i, cq), quantity) &&
            !strcmp(uhpc_csv_cell(&t, i, cn), name))
            v = strtod(uhpc_csv_cell(&t, i, cv), NULL);
    uhpc_csv_free(&t);
    if (!isfinite(v))
        fail_msg("statsmodels_ref.csv: no %s / %s / %s", set, quantity, name);
    return v;
}

static double worst_sm, worst_ols; /* largest relative deviation from statsmodels */

static void near_sm(double got, double want, double rel, const char *what)
{
    double d = fabs(got - want) / fmax(fabs(want), 1e-3);
    worst_sm = fmax(worst_sm, d);
    if (!(d <= rel))
        fail_msg("%s: got %.10g, statsmodels %.10g", what, got, want);
}

/* Without run-outs the censored ML fit is least squares: the coefficients, the log-likelihood,
 * the LOO residuals (PRESS) and the nested F tests equal statsmodels' OLS; the ML standard
 * errors are OLS's times sqrt((n - p) / n). */
static void t_statsmodels_ols(void **s)
{
    (void)s;
    char p[1200];
    snprintf(p, sizeof p, "%s/tests/stats/ref/blind_covariate_1000.csv", src());
    uhpc_sn_frame f;
    assert_int_equal(uhpc_sn_frame_read(p, &f), 0);
    const char *names[] = {"s_max", "material", "clinker_ratio", "pore_fraction", "curing_regime"};
    uhpc_sn_term t[5];
    for (int k = 0; k < 5; k++)
        assert_int_equal(uhpc_sn_term_parse(&f, names[k], &t[k]), 0);
    uhpc_sn_fit fit, f0;
    assert_int_equal(uhpc_sn_fit_terms(&f, t, 5, NULL, NULL, &fit), 0);
    assert_true(fit.converged && fit.n_cens == 0 && fit.p == 7);
    double k = sqrt((fit.n - fit.p) / (double)fit.n);
    for (int j = 0; j < fit.p; j++) {
        char w[160];
        snprintf(w, sizeof w, "OLS %s", fit.name[j]);
        near_sm(fit.beta[j], smref("ols_covariate", "estimate", fit.name[j]), 1e-7, w);
        near_sm(fit.se[j], k * smref("ols_covariate", "se_ols", fit.name[j]), 1e-6, w);
    }
    near_sm(fit.loglik, smref("ols_covariate", "loglik", ""), 1e-8, "OLS loglik");
    near_sm(fit.sigma * fit.sigma / (k * k), smref("ols_covariate", "scale", ""), 1e-6,
            "OLS scale");
    double rmse;
    assert_int_equal(uhpc_sn_loo(&f, t, 5, NULL, &rmse, NULL), 0);
    near_sm(rmse, smref("ols_covariate", "loo_rmse", ""), 1e-6, "LOO RMSE (PRESS)");
    /* the selection's small-sample LR form is the exact F test: drop pore_fraction (1 df) and
     * curing_regime (2 df) */
    uhpc_sn_term t0[4] = {t[0], t[1], t[2], t[4]};
    assert_int_equal(uhpc_sn_fit_terms(&f, t0, 4, NULL, NULL, &f0), 0);
    near_sm(uhpc_sn_lr_p_small(f0.loglik, fit.loglik, 1, fit.n, fit.p + 1),
            smref("ols_covariate", "f_test_p", "pore_fraction"), 1e-5, "F test pore_fraction");
    assert_int_equal(uhpc_sn_fit_terms(&f, t, 4, NULL, NULL, &f0), 0);
    near_sm(uhpc_sn_lr_p_small(f0.loglik, fit.loglik, 2, fit.n, fit.p + 1),
            smref("ols_covariate", "f_test_p", "curing_regime"), 1e-7, "F test curing_regime");
    worst_ols = worst_sm;
    uhpc_sn_frame_free(&f);
}

/* With run-outs: statsmodels' GenericLikelihoodModel maximising the same censored likelihood by
 * its own optimiser, standard errors from its numerical Hessian (hence 1e-4 on them). */
static void t_statsmodels_censored(void **s)
{
    (void)s;
    const char *sets[2] = {"runouts", "factor"};
    const char *terms[2][3] = {{"s_max"}, {"s_max", "material", "curing"}};
    int nt[2] = {1, 3};
    for (int q = 0; q < 2; q++) {
        char p[1200], set[64];
        snprintf(p, sizeof p, "%s/tests/stats/ref/%s.csv", src(), sets[q]);
        snprintf(set, sizeof set, "cens_%s", sets[q]);
        uhpc_sn_frame f;
        assert_int_equal(uhpc_sn_frame_read(p, &f), 0);
        uhpc_sn_term t[3];
        for (int k = 0; k < nt[q]; k++)
            assert_int_equal(uhpc_sn_term_parse(&f, terms[q][k], &t[k]), 0);
        uhpc_sn_fit fit;
        assert_int_equal(uhpc_sn_fit_terms(&f, t, nt[q], NULL, NULL, &fit), 0);
        assert_true(fit.converged && fit.n_cens > 0);
        for (int j = 0; j < fit.p; j++) {
            near_sm(fit.beta[j], smref(set, "estimate", fit.name[j]), 1e-7, fit.name[j]);
            near_sm(fit.se[j], smref(set, "se", fit.name[j]), 1e-4, fit.name[j]);
        }
        near_sm(fit.log_sigma, smref(set, "estimate", "Log(scale)"), 1e-7, "Log(scale)");
        near_sm(fit.se_log_sigma, smref(set, "se", "Log(scale)"), 1e-4, "se Log(scale)");
        near_sm(fit.loglik, smref(set, "loglik", ""), 1e-9, "loglik");
        uhpc_sn_frame_free(&f);
    }
}

static void write(const char *path, const char *text)
{
    FILE *fp = fopen(path, "w");
    assert_non_null(fp);
    fputs(text, fp);
    fclose(fp);
}

static void t_reader_errors(void **s)
{
    (void)s;
    char p[1200];
    uhpc_sn_frame f;
    tu_path(p, sizeof p, "sn_bad1.csv");
    write(p, "specimen,s_max,cycles_to_failure\nA,0.8,100\nB,0.7,-5\n");
    uhpc_error_clear();
    assert_int_equal(uhpc_sn_frame_read(p, &f), -1);
    assert_non_null(strstr(uhpc_error_message(), "line 3"));
    assert_non_null(strstr(uhpc_error_message(), "positive"));
    tu_path(p, sizeof p, "sn_bad2.csv");
    write(p, "specimen,s_max,cycles_to_failure,age\nA,0.8,100,3\nB,0.7,500,\n");
    uhpc_error_clear();
    assert_int_equal(uhpc_sn_frame_read(p, &f), -1);
    assert_non_null(strstr(uhpc_error_message(), "line 3: missing value in column age"));
    tu_path(p, sizeof p, "sn_bad3.csv");
    write(p, "s_max,cycles_to_failure,runout\n0.8,100,2\n");
    uhpc_error_clear();
    assert_int_equal(uhpc_sn_frame_read(p, &f), -1);
    assert_non_null(strstr(uhpc_error_message(), "runout"));
    tu_path(p, sizeof p, "sn_bad4.csv");
    write(p, "s_max,life\n0.8,100\n");
    uhpc_error_clear();
    assert_int_equal(uhpc_sn_frame_read(p, &f), -1);
    assert_non_null(strstr(uhpc_error_message(), "cycles_to_failure"));
    /* skipped columns: empty, constant, identifier */
    tu_path(p, sizeof p, "sn_ok.csv");
    write(p, "specimen,Smax,Smin,cycles_to_failure,note,lab\nA,0.8,0.2,100,,x\nB,0.7,0.2,900,,y\n"
             "C,0.75,0.2,300,,x\n");
    uhpc_error_clear();
    assert_int_equal(uhpc_sn_frame_read(p, &f), 0);
    assert_true(uhpc_sn_frame_col(&f, "s_max") >= 0);
    assert_int_equal(uhpc_sn_frame_col(&f, "s_min"), -1);
    assert_int_equal(f.nskipped, 3);
    assert_int_equal(uhpc_sn_frame_col(&f, "lab"), -1); /* 2 levels of 3 rows: > n / 2 */
    uhpc_sn_term t;
    uhpc_error_clear();
    assert_int_equal(uhpc_sn_term_parse(&f, "s_max:age", &t), -1);
    assert_non_null(strstr(uhpc_error_message(), "no column \"age\""));
    uhpc_sn_frame_free(&f);
    uhpc_error_clear();
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(t_runouts),
        cmocka_unit_test(t_factor),
        cmocka_unit_test(t_interaction),
        cmocka_unit_test(t_offset_and_loo),
        cmocka_unit_test(t_reader_errors),
        cmocka_unit_test(t_statsmodels_ols),
        cmocka_unit_test(t_statsmodels_censored),
    };
    int rc = cmocka_run_group_tests(tests, NULL, NULL);
    printf("largest relative deviation from R survreg: %.2g; from statsmodels: OLS %.2g, "
           "censored %.2g\n",
           worst, worst_ols, worst_sm);
    return rc;
}
