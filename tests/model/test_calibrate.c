/* calibrate: targets file checks, free-parameter table, and the fit machinery (linearisation
 * + trust-region refinement) on a closed-form static response standing in for the runs. */
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/model.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static void write(const char *name, const char *text, char *path, size_t n)
{
    tu_path(path, n, name);
    FILE *f = fopen(path, "w");
    fputs(text, f);
    fclose(f);
}

static void test_targets(void **st)
{
    (void)st;
    char p[512];
    uhpc_calib_targets t;
    uhpc_error_clear();
    write("tg_ok.json",
          "{\"n_specimens\": 3, \"targets\": {\"youngs_modulus_pa\": {\"mean\": 36e9, \"sd\": "
          "1.6e9}, \"strength_pa\": {\"mean\": 172e6, \"sd\": 1.6e6}}}",
          p, sizeof p);
    assert_int_equal(uhpc_calib_targets_load(p, &t), 0);
    assert_true(t.have[0] && t.have[1] && !t.have[2]);
    assert_true(t.mean[0] == 36e9 && t.sd[1] == 1.6e6);
    write("tg_neg.json",
          "{\"n_specimens\": 3, \"targets\": {\"youngs_modulus_pa\": {\"mean\": -36e9, \"sd\": "
          "1e9}}}",
          p, sizeof p);
    assert_int_equal(uhpc_calib_targets_load(p, &t), -1);
    assert_int_equal(uhpc_error_code(), UHPC_ERANGE);
    assert_non_null(strstr(uhpc_error_message(), "targets.youngs_modulus_pa.mean"));
    uhpc_error_clear();
    write("tg_nosd.json", "{\"n_specimens\": 3, \"targets\": {\"strength_pa\": {\"mean\": 172e6}}}",
          p, sizeof p);
    assert_int_equal(uhpc_calib_targets_load(p, &t), -1);
    assert_int_equal(uhpc_error_code(), UHPC_EKEY);
    assert_non_null(strstr(uhpc_error_message(), "targets.strength_pa.sd"));
    uhpc_error_clear();
    write("tg_few.json",
          "{\"n_specimens\": 1, \"targets\": {\"youngs_modulus_pa\": {\"mean\": 36e9, \"sd\": "
          "1e9}, \"strength_pa\": {\"mean\": 172e6, \"sd\": 1e6}}}",
          p, sizeof p);
    assert_int_equal(uhpc_calib_targets_load(p, &t), 0);
    uhpc_calib_free f;
    assert_int_equal(uhpc_calib_free_parse("E_b,tau_max", &f), 0);
    assert_int_equal(uhpc_calib_check(&t, &f, p), -1);
    assert_non_null(strstr(uhpc_error_message(), "fewer than the 2 free parameters"));
    uhpc_error_clear();
    assert_int_equal(uhpc_calib_free_parse("E_b,bogus", &f), -1);
    assert_non_null(strstr(uhpc_error_message(), "\"bogus\""));
    uhpc_error_clear();
    assert_int_equal(uhpc_calib_free_parse("E_b,E_b", &f), -1);
    uhpc_error_clear();
}

static void test_free_table(void **st)
{
    (void)st;
    uhpc_scene s;
    memset(&s, 0, sizeof s);
    uhpc_scene_default_materials(&s);
    uhpc_calib_free f;
    assert_int_equal(uhpc_calib_free_parse("E_b,E_b_aggregate,sigma_max", &f), 0);
    uhpc_calib_set(&f, 0, s.bmat, 20e9);
    uhpc_calib_set(&f, 1, s.bmat, 50e9);
    uhpc_calib_set(&f, 2, s.bmat, 50e6); /* below the yield limit 84 MPa: yield follows */
    assert_true(s.bmat[UHPC_BOND_BINDER].E_b == 20e9 && s.bmat[UHPC_BOND_ITZ].E_b == 20e9);
    assert_true(s.bmat[UHPC_BOND_AGGREGATE].E_b == 50e9);
    assert_true(s.bmat[UHPC_BOND_ITZ].sigma_max == 50e6);
    assert_true(s.bmat[UHPC_BOND_BINDER].sigma_yield == 50e6);
    assert_true(uhpc_calib_get(&f, 0, s.bmat) == 20e9);
}

/* Closed-form stand-in for the static runs of specimen i: E = 0.3 E_b (1 + 0.01 i),
 * strength = 0.9 tau_max^0.8 * 1e1.6 (sublinear), breakage strain = strength / E * 1.2. */
static int fake(void *ctx, int i, const uhpc_bond_material bm[3], double out[UHPC_NTGT])
{
    (void)ctx;
    double E = 0.3 * bm[0].E_b * (1 + 0.01 * i);
    double S = 0.9 * pow(bm[0].tau_max, 0.8) * pow(10, 1.6);
    out[0] = E;
    out[1] = S;
    out[2] = 1.2 * S / E;
    return 0;
}

static void test_refinement_recovers(void **st)
{
    (void)st;
    uhpc_scene s[2];
    uhpc_specimen_spec sp;
    uhpc_specimen_spec_default(&sp);
    for (int i = 0; i < 2; i++) {
        sp.seed = 11 + i;
        assert_int_equal(uhpc_specimen_make(&sp, &s[i]), 0);
        s[i].bmat[0].E_b = s[i].bmat[1].E_b = 25e9;
        s[i].bmat[0].tau_max = s[i].bmat[1].tau_max = 90e6;
    }
    /* targets from the true parameters E_b = 40 GPa, tau_max = 150 MPa */
    uhpc_bond_material truth[3];
    memcpy(truth, s[0].bmat, sizeof truth);
    truth[0].E_b = truth[1].E_b = 40e9;
    truth[0].tau_max = truth[1].tau_max = 150e6;
    double a[3], b[3];
    fake(NULL, 0, truth, a);
    fake(NULL, 1, truth, b);
    uhpc_calib_problem pb;
    memset(&pb, 0, sizeof pb);
    pb.targets.n_specimens = 3;
    for (int q = 0; q < 3; q++) {
        pb.targets.have[q] = 1;
        pb.targets.mean[q] = 0.5 * (a[q] + b[q]);
        pb.targets.sd[q] = 0.01 * pb.targets.mean[q];
    }
    assert_int_equal(uhpc_calib_free_parse("E_b,tau_max", &pb.free), 0);
    const uhpc_scene *ptr[2] = {&s[0], &s[1]};
    pb.scenes = ptr;
    pb.n_scenes = 2;
    pb.eval = fake;
    pb.linearize = 1;
    pb.strength_fraction = 0.05;
    pb.strength_limit = UHPC_DSM_LIMIT_BREAK;
    pb.max_iter = 30;
    pb.quiet = 1;
    uhpc_calib_result r;
    uhpc_error_clear();
    assert_int_equal(uhpc_calibrate(&pb, &r), 0);
    double Eb = uhpc_calib_get(&pb.free, 0, r.bm_after);
    double tau = uhpc_calib_get(&pb.free, 1, r.bm_after);
    assert_true(fabs(Eb / 40e9 - 1) < 0.01);
    assert_true(fabs(tau / 150e6 - 1) < 0.01);
    assert_true(r.cost_after < 1e-2 * r.cost_before);
    /* the linearisation moved the start toward the targets in the DSM model */
    assert_true(fabs(r.lin_modulus_after / pb.targets.mean[0] - 1) < 1e-3);
    uhpc_calib_result_free(&r);
    for (int i = 0; i < 2; i++)
        uhpc_scene_free(&s[i]);
}

static void test_target_units(void **st)
{
    (void)st;
    char p[512];
    uhpc_calib_targets t;
    uhpc_error_clear();
    /* a strength in MPa written as Pa */
    write("tg_u1.json",
          "{\"n_specimens\": 3, \"targets\": {\"strength_pa\": {\"mean\": 172, \"sd\": 1.63}}}", p,
          sizeof p);
    assert_int_equal(uhpc_calib_targets_load(p, &t), -1);
    assert_int_equal(uhpc_error_code(), UHPC_ERANGE);
    assert_non_null(
        strstr(uhpc_error_message(), "\"targets.strength_pa.mean\" = 172 is implausible"));
    assert_non_null(strstr(uhpc_error_message(), "if it is in MPa, write 1.72e+08"));
    assert_non_null(strstr(uhpc_error_message(), "tg_u1.json"));
    uhpc_error_clear();
    /* a modulus in GPa */
    write("tg_u2.json",
          "{\"n_specimens\": 3, \"targets\": {\"youngs_modulus_pa\": {\"mean\": 36, \"sd\": 1}}}",
          p, sizeof p);
    assert_int_equal(uhpc_calib_targets_load(p, &t), -1);
    assert_non_null(strstr(uhpc_error_message(), "if it is in GPa, write 3.6e+10"));
    uhpc_error_clear();
    /* a strain in per mille and one in % */
    write(
        "tg_u3.json",
        "{\"n_specimens\": 3, \"targets\": {\"breakage_strain\": {\"mean\": 5.33, \"sd\": 0.29}}}",
        p, sizeof p);
    assert_int_equal(uhpc_calib_targets_load(p, &t), -1);
    assert_non_null(strstr(uhpc_error_message(), "if it is in per mille, write 0.00533"));
    uhpc_error_clear();
    write("tg_u4.json",
          "{\"n_specimens\": 3, \"targets\": {\"breakage_strain\": {\"mean\": 0.533, \"sd\": "
          "0.029}}}",
          p, sizeof p);
    assert_int_equal(uhpc_calib_targets_load(p, &t), -1);
    assert_non_null(strstr(uhpc_error_message(), "if it is in %, write 0.00533"));
    uhpc_error_clear();
    /* the sd in MPa beside a mean in Pa */
    write("tg_u5.json",
          "{\"n_specimens\": 3, \"targets\": {\"strength_pa\": {\"mean\": 172e6, \"sd\": 1.63}}}",
          p, sizeof p);
    assert_int_equal(uhpc_calib_targets_load(p, &t), -1);
    assert_non_null(strstr(uhpc_error_message(), "\"targets.strength_pa.sd\" = 1.63 is"));
    uhpc_error_clear();
    /* the bundled Table 2 files pass */
    const char *src = getenv("UHPC_SOURCE");
    assert_non_null(src);
    snprintf(p, sizeof p, "%s/data/calibration/table2_binder.json", src);
    assert_int_equal(uhpc_calib_targets_load(p, &t), 0);
    snprintf(p, sizeof p, "%s/data/calibration/table2_uhpc.json", src);
    assert_int_equal(uhpc_calib_targets_load(p, &t), 0);
}

/* Residuals exactly linear in x = log(theta): forward differences are exact, the least-squares
 * solution and its covariance have closed forms. Specimen i shifts the modulus by -/+ 0.5 GPa
 * (seed scatter: simulated sd 0.5 sqrt(2) GPa over two specimens). */
#define LX(v, v0) log((v) / (v0))
static int lin_mock(void *ctx, int i, const uhpc_bond_material bm[3], double out[UHPC_NTGT])
{
    (void)ctx;
    double a = LX(bm[0].E_b, 30e9), b = LX(bm[0].tau_max, 100e6);
    out[0] = 1e9 * (30 + 8 * a) + (i ? 0.5e9 : -0.5e9);
    out[1] = 1e6 * (150 + 10 * a + 40 * b);
    out[2] = 1e-3 * (5 - 1 * a + 2 * b);
    return 0;
}

static void lin_problem(uhpc_calib_problem *pb, uhpc_scene s[2], const uhpc_scene *ptr[2], int ntgt)
{
    memset(pb, 0, sizeof *pb);
    for (int i = 0; i < 2; i++) {
        memset(&s[i], 0, sizeof s[i]);
        uhpc_scene_default_materials(&s[i]);
        s[i].bmat[0].E_b = s[i].bmat[1].E_b = 30e9;
        s[i].bmat[0].tau_max = s[i].bmat[1].tau_max = 100e6;
        ptr[i] = &s[i];
    }
    pb->targets.n_specimens = 3;
    const double mean[3] = {34e9, 170e6, 5.9e-3}, sd[3] = {1e9, 5e6, 0.2e-3};
    for (int q = 0; q < ntgt; q++) {
        pb->targets.have[q] = 1;
        pb->targets.mean[q] = mean[q];
        pb->targets.sd[q] = sd[q];
    }
    assert_int_equal(uhpc_calib_free_parse("E_b,tau_max", &pb->free), 0);
    pb->scenes = ptr;
    pb->n_scenes = 2;
    pb->eval = lin_mock;
    pb->max_iter = 20;
    pb->quiet = 1;
}

/* 2x2 inverse */
static void inv2(const double a[2][2], double r[2][2])
{
    double d = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    r[0][0] = a[1][1] / d, r[1][1] = a[0][0] / d;
    r[0][1] = -a[0][1] / d, r[1][0] = -a[1][0] / d;
}

static void test_standard_errors(void **st)
{
    (void)st;
    uhpc_scene s[2];
    const uhpc_scene *ptr[2];
    uhpc_calib_problem pb;
    lin_problem(&pb, s, ptr, 3);
    uhpc_calib_result r;
    uhpc_error_clear();
    assert_int_equal(uhpc_calibrate(&pb, &r), 0);
    /* closed form: J rows d((sim - t) / sd) / d(a, b) */
    const double J[3][2] = {{8, 0}, {10.0 / 5, 40.0 / 5}, {-1.0 / 0.2, 2.0 / 0.2}};
    const double r0[3] = {(30 - 34) / 1.0, (150 - 170) / 5.0, (5 - 5.9) / 0.2};
    double A[2][2] = {{0}}, Ai[2][2], g[2] = {0};
    for (int k = 0; k < 2; k++) {
        for (int l = 0; l < 2; l++)
            for (int i = 0; i < 3; i++)
                A[k][l] += J[i][k] * J[i][l];
        for (int i = 0; i < 3; i++)
            g[k] += J[i][k] * r0[i];
    }
    inv2(A, Ai);
    double x[2] = {-(Ai[0][0] * g[0] + Ai[0][1] * g[1]), -(Ai[1][0] * g[0] + Ai[1][1] * g[1])};
    double rss = 0;
    for (int i = 0; i < 3; i++) {
        double ri = r0[i] + J[i][0] * x[0] + J[i][1] * x[1];
        rss += ri * ri;
    }
    assert_true(fabs(log(uhpc_calib_get(&pb.free, 0, r.bm_after) / 30e9) - x[0]) < 1e-6);
    assert_true(fabs(log(uhpc_calib_get(&pb.free, 1, r.bm_after) / 100e6) - x[1]) < 1e-6);
    assert_int_equal(r.dof, 1);
    assert_true(r.converged);
    assert_true(r.status == UHPC_CALIB_SMALL_STEP || r.status == UHPC_CALIB_SMALL_GRADIENT);
    assert_true(fabs(r.rss / rss - 1) < 1e-6);
    for (int i = 0; i < 3; i++)
        for (int k = 0; k < 2; k++)
            assert_true(fabs(r.jac[i][k] - J[i][k]) < 1e-6 * fabs(J[0][0]));
    /* cov = s^2 A^-1 + A^-1 J' V J A^-1, V = diag(v_E, 0, 0), v_E = (0.5 sqrt 2 / 1)^2 / 2 */
    double B[2][3], C[2][2], Ct[2][2];
    for (int k = 0; k < 2; k++)
        for (int i = 0; i < 3; i++)
            B[k][i] = Ai[k][0] * J[i][0] + Ai[k][1] * J[i][1];
    const double vseed[3] = {0.25, 0, 0};
    for (int k = 0; k < 2; k++)
        for (int l = 0; l < 2; l++) {
            C[k][l] = rss * Ai[k][l];
            Ct[k][l] = 0;
            for (int i = 0; i < 3; i++) {
                C[k][l] += B[k][i] * B[l][i] * vseed[i];
                Ct[k][l] += B[k][i] * B[l][i] * (vseed[i] + 1.0 / 3);
            }
        }
    assert_true(r.have_se && r.have_se_targets);
    for (int k = 0; k < 2; k++) {
        assert_true(fabs(r.se_log[k] / sqrt(C[k][k]) - 1) < 1e-6);
        assert_true(fabs(r.se_targets_log[k] / sqrt(Ct[k][k]) - 1) < 1e-6);
        double th = uhpc_calib_get(&pb.free, k, r.bm_after);
        assert_true(fabs(r.se[k] / (th * sqrt(C[k][k])) - 1) < 1e-6);
    }
    assert_true(fabs(r.corr[0][1] - C[0][1] / sqrt(C[0][0] * C[1][1])) < 1e-6);
    assert_true(fabs(r.corr[0][0] - 1) < 1e-12);
    uhpc_calib_result_free(&r);

    /* two targets for two parameters: exact fit, warned, no residual-variance SEs */
    lin_problem(&pb, s, ptr, 2);
    assert_int_equal(uhpc_calibrate(&pb, &r), 0);
    assert_int_equal(r.dof, 0);
    assert_false(r.have_se);
    assert_true(r.have_se_targets);
    assert_true(r.n_warn >= 1);
    assert_non_null(strstr(r.warn[0], "zero degrees of freedom"));
    /* se_targets = J^-1 V J^-T with V = diag(1/3 + 0.25, 1/3) */
    double J2[2][2] = {{8, 0}, {2, 8}}, J2i[2][2];
    inv2(J2, J2i);
    double v2[2] = {1.0 / 3 + 0.25, 1.0 / 3};
    for (int k = 0; k < 2; k++) {
        double c = J2i[k][0] * J2i[k][0] * v2[0] + J2i[k][1] * J2i[k][1] * v2[1];
        assert_true(fabs(r.se_targets_log[k] / sqrt(c) - 1) < 1e-6);
    }
    uhpc_calib_result_free(&r);
}

/* every finite-difference evaluation is theta_k (1 + h) of an evaluated point, one parameter at
 * a time: count such pairs per parameter */
static int step_pairs(const uhpc_calib_problem *pb, const uhpc_calib_result *r, int k, double h)
{
    int n = 0;
    for (int e = 0; e < r->n_evals; e++)
        for (int g = 0; g < r->n_evals; g++) {
            double ratio = uhpc_calib_get(&pb->free, k, r->evals[g].bm) /
                           uhpc_calib_get(&pb->free, k, r->evals[e].bm);
            double other = uhpc_calib_get(&pb->free, 1 - k, r->evals[g].bm) /
                           uhpc_calib_get(&pb->free, 1 - k, r->evals[e].bm);
            if (fabs(ratio - (1 + h)) < 1e-9 && fabs(other - 1) < 1e-12)
                n++;
        }
    return n;
}

static void test_fd_step(void **st)
{
    (void)st;
    uhpc_scene s[2];
    const uhpc_scene *ptr[2];
    uhpc_calib_problem pb;
    const double hs[2] = {0.04, 0.1};
    for (int q = 0; q < 2; q++) {
        lin_problem(&pb, s, ptr, 3);
        pb.fd_step = q ? hs[q] : 0; /* 0: the default, documented as 4 % */
        uhpc_calib_result r;
        assert_int_equal(uhpc_calibrate(&pb, &r), 0);
        assert_true(fabs(r.fd_step - hs[q]) < 1e-15);
        for (int k = 0; k < 2; k++) {
            assert_true(step_pairs(&pb, &r, k, hs[q]) >= 1);
            /* GSL's own step, h |log theta|, would be a factor exp(0.04 * 24.1) = 2.6 on E_b */
            assert_int_equal(step_pairs(&pb, &r, k, exp(hs[q] * fabs(log(30e9))) - 1), 0);
        }
        /* no evaluation is more than the steps away from the path: all within a factor 2 of the
         * solution (the problem's solution is within 50 % of the start) */
        for (int e = 0; e < r.n_evals; e++)
            for (int k = 0; k < 2; k++) {
                double v = uhpc_calib_get(&pb.free, k, r.evals[e].bm) /
                           uhpc_calib_get(&pb.free, k, r.bm_after);
                assert_true(v > 0.5 && v < 2);
            }
        uhpc_calib_result_free(&r);
    }
}

/* modulus 1e-3 E_b: a target of 36 GPa needs E_b = 36 TPa */
static int soft_mock(void *ctx, int i, const uhpc_bond_material bm[3], double out[UHPC_NTGT])
{
    (void)ctx, (void)i;
    out[0] = 1e-3 * bm[0].E_b;
    out[1] = 1.5 * bm[0].tau_max;
    out[2] = 5e-3;
    return 0;
}

static void test_status_and_bounds(void **st)
{
    (void)st;
    uhpc_scene s[2];
    const uhpc_scene *ptr[2];
    uhpc_calib_problem pb;
    uhpc_calib_result r;
    /* one iteration from far away: not converged, reason max iterations, warned */
    lin_problem(&pb, s, ptr, 3);
    pb.eval = fake;
    pb.max_iter = 1;
    assert_int_equal(uhpc_calibrate(&pb, &r), 0);
    assert_false(r.converged);
    assert_int_equal(r.status, UHPC_CALIB_MAX_ITER);
    assert_non_null(strstr(r.reason, "not converged"));
    assert_true(r.n_warn >= 1);
    uhpc_calib_result_free(&r);
    /* no refinement: status says so, no SEs */
    pb.max_iter = 0;
    assert_int_equal(uhpc_calibrate(&pb, &r), 0);
    assert_int_equal(r.status, UHPC_CALIB_NOT_REFINED);
    assert_false(r.converged || r.have_se || r.have_se_targets);
    uhpc_calib_result_free(&r);
    /* the targets want E_b beyond 1000 GPa: the fit stops on the bound and says so */
    lin_problem(&pb, s, ptr, 2);
    pb.targets.mean[0] = 36e9;
    pb.targets.mean[1] = 150e6;
    pb.eval = soft_mock;
    assert_int_equal(uhpc_calibrate(&pb, &r), 0);
    assert_int_equal(r.status, UHPC_CALIB_AT_BOUND);
    assert_false(r.converged);
    assert_true(uhpc_calib_get(&pb.free, 0, r.bm_after) == 1e12);
    int seen = 0;
    for (int w = 0; w < r.n_warn; w++)
        seen |= strstr(r.warn[w], "E_b ended on its physical bound 1000 GPa") != NULL;
    assert_true(seen);
    for (int e = 0; e < r.n_evals; e++)
        assert_true(uhpc_calib_get(&pb.free, 0, r.evals[e].bm) <= 1e12);
    uhpc_calib_result_free(&r);
    /* a start outside the bounds is refused */
    s[0].bmat[0].E_b = s[0].bmat[1].E_b = 5.69e12;
    uhpc_error_clear();
    assert_int_equal(uhpc_calibrate(&pb, &r), -1);
    assert_int_equal(uhpc_error_code(), UHPC_ERANGE);
    assert_non_null(strstr(uhpc_error_message(), "E_b = 5690 GPa is outside its physical bounds "
                                                 "[0.1 GPa, 1000 GPa]"));
    uhpc_calib_result_free(&r);
    uhpc_error_clear();
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_targets),
                                       cmocka_unit_test(test_free_table),
                                       cmocka_unit_test(test_refinement_recovers),
                                       cmocka_unit_test(test_target_units),
                                       cmocka_unit_test(test_standard_errors),
                                       cmocka_unit_test(test_fd_step),
                                       cmocka_unit_test(test_status_and_bounds)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
