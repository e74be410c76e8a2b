/* uhpc loop statistics on a closed-form life response standing in for the runs: data with one
 * undeclared effect (porosity weakening) must name it, lower the cross-validated error and
 * recover its parameter; data without an effect must give effect none and after == baseline.
 * Also the measured-data reader's row checks. */
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/model.h"

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <string.h>

/* log10 N = 1 + 0.6 delta - 4 (S - 0.8) - 0.4 [uhpc] - 2 z [porosity] + 1.5 z [threshold]
 *           - 10 z (S - 0.7) [compression: a steeper S-N curve, the pattern real runs with
 *           the law rheological_compression show (docs/loop.md)] */
static int life(void *ctx, int mat, double delta, double s_max, double s_min, int eff, double z,
                double *lg, int *ro)
{
    int *calls = ctx;
    (*calls)++;
    (void)s_min;
    double v = 1 + 0.6 * delta - 4 * (s_max - 0.8) - 0.4 * mat;
    if (eff == UHPC_EFFECT_POROSITY)
        v -= 2 * z;
    if (eff == UHPC_EFFECT_FREQUENCY || eff == UHPC_EFFECT_THERMAL)
        v += 1.5 * z;
    if (eff == UHPC_EFFECT_WEAK_ITZ && mat == 1)
        v -= 1.0 * z;
    if (eff == UHPC_EFFECT_COMPRESSION)
        v -= 10 * z * (s_max - 0.7);
    *lg = v;
    *ro = 0;
    return 0;
}

static void make_csv(const char *path, int with_effect, unsigned long seed)
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(r, seed);
    FILE *f = fopen(path, "w");
    fprintf(f, "specimen,material,clinker_ratio,s_max,s_min,cycles_to_failure,pore_fraction,"
               "age_days,frequency_hz,operator\n");
    const double S[3] = {0.75, 0.8, 0.85};
    for (int i = 0; i < 40; i++) {
        int mat = i % 2;
        double x = 0.05 + 0.2 * gsl_rng_uniform(r);
        double s = S[i % 3];
        double phi = 0.2 * gsl_rng_uniform(r);
        double delta = 2 + 6 * (x - 0.15);
        double lg = 1 + 0.6 * delta - 4 * (s - 0.8) - 0.4 * mat;
        if (with_effect == 1)
            lg -= 2 * (1.5 * phi); /* beta = 1.5 */
        if (with_effect == 2)
            lg -= 10 * 0.3 * (s - 0.7); /* compression, beta = 0.3 */
        lg += gsl_ran_gaussian(r, 0.08);
        fprintf(f, "s%02d,%s,%.5f,%.2f,0.05,%.1f,%.4f,%d,1,%s\n", i, mat ? "uhpc" : "binder", x, s,
                pow(10, lg), phi, 28 + (int)(60 * gsl_rng_uniform(r)), i % 3 ? "a" : "b");
    }
    fclose(f);
    gsl_rng_free(r);
}

static void run_loop(const char *csv, uhpc_loop_data *d, uhpc_loop_result *res, int *calls)
{
    uhpc_error_clear();
    assert_int_equal(uhpc_loop_data_read(csv, d), 0);
    uhpc_loop_opts o;
    memset(&o, 0, sizeof o);
    o.alpha = 0.05;
    o.n_perm = 999;
    o.seed = 3;
    double dl[6] = {0.5, 1.5, 2.5, 3.5, 4.5, 5.5};
    memcpy(o.delta_levels, dl, sizeof dl);
    o.n_delta = 6;
    o.life = life;
    o.life_ctx = calls;
    o.quiet = 1;
    assert_int_equal(uhpc_loop_run(d, &o, res), 0);
}

/* index of the residual-test candidate for a covariate, -1 if absent */
static int cand_index(const uhpc_loop_result *r, const char *covariate)
{
    for (int k = 0; k < r->ncand; k++)
        if (!strcmp(r->cand[k].covariate, covariate))
            return k;
    return -1;
}

static void test_finds_porosity(void **st)
{
    (void)st;
    char p[512];
    tu_path(p, sizeof p, "loop_effect.csv");
    make_csv(p, 1, 7);
    uhpc_loop_data d;
    uhpc_loop_result r;
    int calls = 0;
    run_loop(p, &d, &r, &calls);
    /* the non-numeric column is no candidate; the constant frequency cannot be tested */
    int found_freq = 0;
    for (int k = 0; k < r.nuntested; k++)
        found_freq |= !strcmp(r.untested[k].name, "frequency_hz");
    assert_true(found_freq);
    int pore = cand_index(&r, "pore_fraction");
    assert_true(pore >= 0 && r.cand[pore].significant);
    assert_int_equal(r.effect, UHPC_EFFECT_POROSITY);
    assert_false(r.after_is_baseline);
    assert_true(r.after.cv_rmse < 0.7 * r.baseline.cv_rmse);
    double beta = r.after.pval[r.after.npar - 1];
    assert_true(fabs(beta - 1.5) < 0.25);
    assert_true(r.after.rmse < 0.12); /* back to the added scatter 0.08 */
    uhpc_loop_result_free(&r);
    uhpc_loop_data_free(&d);
}

/* An S-N curve steeper than the declared model's: residuals follow s_max (and the fitted life);
 * the only catalogue entry tied to that is compression_fatigue, which must be named, pay for
 * itself out of sample and recover beta = 0.3. */
static void test_finds_compression(void **st)
{
    (void)st;
    char p[512];
    tu_path(p, sizeof p, "loop_compression.csv");
    make_csv(p, 2, 5);
    uhpc_loop_data d;
    uhpc_loop_result r;
    int calls = 0;
    run_loop(p, &d, &r, &calls);
    int ks = cand_index(&r, "s_max");
    assert_true(ks >= 0 && r.cand[ks].significant);
    assert_int_equal(r.effect, UHPC_EFFECT_COMPRESSION);
    assert_false(r.after_is_baseline);
    assert_true(r.after.cv_rmse < 0.7 * r.baseline.cv_rmse);
    assert_string_equal(r.after.pname[r.after.npar - 1], "beta_compression");
    double beta = r.after.pval[r.after.npar - 1];
    assert_true(fabs(beta - 0.3) < 0.05);
    assert_true(r.after.rmse < 0.12);
    /* the porosity candidate was tested and is not what the loop added */
    for (int t = 0; t < r.ntrial; t++)
        assert_int_not_equal(r.trial[t].effect, UHPC_EFFECT_POROSITY);
    uhpc_loop_result_free(&r);
    uhpc_loop_data_free(&d);
}

static void test_no_effect(void **st)
{
    (void)st;
    char p[512];
    tu_path(p, sizeof p, "loop_none.csv");
    make_csv(p, 0, 11);
    uhpc_loop_data d;
    uhpc_loop_result r;
    int calls = 0;
    run_loop(p, &d, &r, &calls);
    assert_int_equal(r.effect, 0);
    assert_true(r.after_is_baseline);
    assert_true(r.after.rmse == r.baseline.rmse && r.after.cv_rmse == r.baseline.cv_rmse);
    for (int k = 0; k < r.ncand; k++)
        assert_false(r.cand[k].significant);
    /* the declared model recovers the damage map: delta(x) = 2 + 6 (x - 0.15) */
    double d0 = r.baseline.pval[0], k = r.baseline.pval[1];
    assert_true(fabs(k - 6) < 1.0);
    assert_true(fabs(d0 + k * (0.15 - r.baseline.x_ref) - 2) < 0.1);
    uhpc_loop_result_free(&r);
    uhpc_loop_data_free(&d);
}

static void test_bad_rows(void **st)
{
    (void)st;
    char p[512];
    tu_path(p, sizeof p, "loop_bad.csv");
    FILE *f = fopen(p, "w");
    fputs("specimen,material,clinker_ratio,s_max,s_min,cycles_to_failure\n"
          "a,uhpc,0.1,0.8,0.05,100\n"
          "b,uhpc,,0.8,0.05,100\n"
          "c,binder,0.1,0.8,0.05,-5\n"
          "d,binder,0.1,0.5,0.6,100\n"
          "e,concrete,0.1,0.8,0.05,100\n",
          f);
    fclose(f);
    uhpc_loop_data d;
    uhpc_error_clear();
    assert_int_equal(uhpc_loop_data_read(p, &d), -1);
    const char *m = uhpc_error_message();
    assert_non_null(strstr(m, "4 bad rows"));
    assert_non_null(strstr(m, "line 3: missing value in column clinker_ratio"));
    assert_non_null(strstr(m, "line 4: cycles_to_failure -5 must be positive"));
    assert_non_null(strstr(m, "line 5: s_min 0.6 >= s_max 0.5"));
    assert_non_null(strstr(m, "line 6: material \"concrete\""));
    uhpc_error_clear();
    /* two specimens for three parameters (delta0, k, material offset) */
    f = fopen(p, "w");
    fputs("specimen,material,clinker_ratio,s_max,s_min,cycles_to_failure\n"
          "a,uhpc,0.1,0.8,0.05,100\nb,binder,0.2,0.8,0.05,300\n",
          f);
    fclose(f);
    assert_int_equal(uhpc_loop_data_read(p, &d), 0);
    uhpc_loop_opts o;
    memset(&o, 0, sizeof o);
    o.alpha = 0.05;
    o.n_perm = 99;
    double dl[2] = {1, 3};
    memcpy(o.delta_levels, dl, sizeof dl);
    o.n_delta = 2;
    int calls = 0;
    o.life = life;
    o.life_ctx = &calls;
    o.quiet = 1;
    uhpc_loop_result r;
    assert_int_equal(uhpc_loop_run(&d, &o, &r), -1);
    assert_non_null(strstr(uhpc_error_message(), "refusing to fit"));
    assert_int_equal(calls, 0); /* refused before any run */
    uhpc_error_clear();
    uhpc_loop_result_free(&r);
    uhpc_loop_data_free(&d);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_finds_porosity), cmocka_unit_test(test_finds_compression),
        cmocka_unit_test(test_no_effect), cmocka_unit_test(test_bad_rows)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
