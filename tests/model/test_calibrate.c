/* calibrate: targets file checks, free-parameter table, and the fit machinery (linearisation
 * + trust-region refinement) on a closed-form static response standing in for the runs. */
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/model.h"

#include <math.h>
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

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_targets),
                                       cmocka_unit_test(test_free_table),
                                       cmocka_unit_test(test_refinement_recovers)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
