/* Checkpoint / resume: a run resumed from a checkpoint written part-way gives results that are
 * bit-identical to the uninterrupted run (CPU path), for both protocols. */
#include "solver_tu.h"

static void compare(const char *a, const char *b, const char *name)
{
    double *x, *y;
    long long n = tu_read(a, name, &x), m = tu_read(b, name, &y);
    assert_int_equal(n, m);
    assert_memory_equal(x, y, (size_t)n * sizeof(double));
    free(x), free(y);
}

static void run_pair(int protocol, const char *params_full, const char *tag, const char **names,
                     int nn)
{
    uhpc_scene s;
    tu_lattice(&s, 3, 3, 6, 0.48e-3, 0.05, 0.85);
    char scene[1024], a[1024], b[1024], ck[1024], params[4096];
    snprintf(scene, sizeof scene, "%s/ck_%s_scene.h5", tu_tmpdir(), tag);
    snprintf(a, sizeof a, "%s/ck_%s_a.h5", tu_tmpdir(), tag);
    snprintf(b, sizeof b, "%s/ck_%s_b.h5", tu_tmpdir(), tag);
    snprintf(ck, sizeof ck, "%s/ck_%s.ckpt.h5", tu_tmpdir(), tag);
    assert_int_equal(uhpc_scene_write(&s, scene), 0);
    uhpc_scene_free(&s);
    unlink(ck);
    /* run A keeps its last checkpoint (written part-way through) */
    snprintf(params, sizeof params, params_full, ck);
    uhpc_run_summary sa, sb;
    assert_int_equal(tu_run(scene, a, params, protocol, NULL, &sa), 0);
    assert_true(uhpc_file_exists(ck));
    /* run B continues from that checkpoint to the end */
    assert_int_equal(tu_run(scene, b, NULL, protocol, ck, &sb), 0);
    for (int k = 0; k < nn; k++)
        compare(a, b, names[k]);
    assert_int_equal(sa.steps, sb.steps);
    if (protocol == UHPC_PROTOCOL_FATIGUE) {
        assert_int_equal(sa.cycles_to_failure, sb.cycles_to_failure);
    } else {
        assert_memory_equal(&sa.youngs_modulus_pa, &sb.youngs_modulus_pa, sizeof(double));
        assert_memory_equal(&sa.strength_pa, &sb.strength_pa, sizeof(double));
    }
}

static void test_resume_fatigue(void **st)
{
    (void)st;
    const char *names[] = {"timeseries/time_s",
                           "timeseries/strain",
                           "timeseries/stress_pa",
                           "timeseries/kinetic_energy_j",
                           "timeseries/elastic_energy_j",
                           "timeseries/fatigue_events",
                           "cycles/strain_max",
                           "cycles/secant_stiffness_pa",
                           "cycles/dissipated_energy_j",
                           "snapshots/cycle_000001/position",
                           "snapshots/cycle_000001/stress_tensor"};
    run_pair(
        UHPC_PROTOCOL_FATIGUE,
        "{\"damping\": 0.3, \"bond\": {\"binder\": {\"sigma_yield\": 6e6, \"sigma_max\": 60e6,"
        " \"ratio_sigma_fat\": 0.7, \"delta_n\": 1.0, \"delta_s\": 1.0}},"
        " \"fatigue\": {\"reference_strength_pa\": 40e6, \"cycle_period_s\": 4e-5,"
        " \"max_cycles\": 4},"
        " \"output\": {\"output_every\": 100, \"checkpoint_every\": 2, \"keep_checkpoint\": true,"
        " \"checkpoint_path\": \"%s\"}}",
        "fat", names, (int)(sizeof names / sizeof names[0]));
}

static void test_resume_static(void **st)
{
    (void)st;
    const char *names[] = {"timeseries/strain", "timeseries/stress_pa", "timeseries/force_bottom_n",
                           "timeseries/broken_binder", "snapshots/static_peak/position"};
    run_pair(
        UHPC_PROTOCOL_STATIC,
        "{\"damping\": 0.2, \"static\": {\"platen_speed\": 0.5, \"max_strain\": 0.003},"
        " \"output\": {\"output_every\": 50, \"checkpoint_every\": 7, \"keep_checkpoint\": true,"
        " \"checkpoint_path\": \"%s\"}}",
        "st", names, (int)(sizeof names / sizeof names[0]));
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_resume_fatigue),
                                       cmocka_unit_test(test_resume_static)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
