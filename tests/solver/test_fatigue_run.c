/* A small bonded specimen under force-controlled cyclic compression fails by fatigue: the
 * maximum strain rises and the secant stiffness falls over the cycles (Figure 1a, 10a). */
#include "solver_tu.h"

#include <sys/stat.h>
#include <unistd.h>

static void test_fatigue_fails(void **state)
{
    (void)state;
    uhpc_scene s;
    tu_lattice(&s, 3, 3, 6, 0.48e-3, 0.05, 0.85);
    char scene[4096], out[4096];
    tu_path(scene, sizeof scene, "fat_scene.h5");
    tu_path(out, sizeof out, "fat_results.h5");
    assert_int_equal(uhpc_scene_write(&s, scene), 0);
    uhpc_scene_free(&s);
    const char *params = getenv("TU_FAT_PARAMS");
    if (!params)
        params = "{\"damping\": 0.3,"
                 " \"bond\": {\"binder\": {\"sigma_yield\": 6e6, \"sigma_max\": 60e6,"
                 "  \"ratio_sigma_fat\": 0.7, \"delta_n\": 1.0, \"delta_s\": 1.0}},"
                 " \"fatigue\": {\"reference_strength_pa\": 40e6, \"cycle_period_s\": 4e-5,"
                 "  \"max_cycles\": 30},"
                 " \"output\": {\"output_every\": 100, \"checkpoint_every\": 0}}";
    uhpc_run_summary sum;
    assert_int_equal(tu_run(scene, out, params, UHPC_PROTOCOL_FATIGUE, NULL, &sum), 0);
    double *smax, *stiff, *fat, *br;
    long long n = tu_read(out, "cycles/strain_max", &smax);
    tu_read(out, "cycles/secant_stiffness_pa", &stiff);
    tu_read(out, "cycles/fatigue_events", &fat);
    tu_read(out, "cycles/broken_binder", &br);
    for (long long i = 0; i < n; i++)
        fprintf(stderr, "cycle %lld: strain_max %.5g stiffness %.4g GPa events %.0f broken %.0f\n",
                i + 1, smax[i], stiff[i] * 1e-9, fat[i], br[i]);
    fprintf(stderr, "failed %d N_f %lld\n", sum.failed, sum.cycles_to_failure);
    assert_true(sum.failed);
    assert_true(sum.cycles_to_failure >= 3);
    assert_true(n >= 2);
    /* strain rising over the cycles, stiffness of the last cycle below the early ones (cycle 1
     * includes the seating of the platens, so compare with the stiffest of cycles 1-2), and the
     * damage came with fatigue events */
    double fat_total = 0;
    for (long long i = 0; i < n; i++)
        fat_total += fat[i];
    assert_true(smax[n - 1] > smax[0]);
    assert_true(stiff[n - 1] < fmax(stiff[0], stiff[1]));
    assert_true(fat_total > 0);
    free(smax), free(stiff), free(fat), free(br);
}

/* fatigue.reference_strength = "static": one command runs the static test of the same specimen
 * into <out>.static.h5 and cycles at S_u / S_l of its strength (Section 6); a second run reuses
 * the static file; the mode cannot be combined with a given strength. */
static void test_reference_from_static(void **state)
{
    (void)state;
    uhpc_scene s;
    tu_lattice(&s, 2, 2, 4, 0.48e-3, 0.05, 0.85);
    char scene[4096], out[4096], st[4200], ref[4096];
    tu_path(scene, sizeof scene, "fatref_scene.h5");
    tu_path(out, sizeof out, "fatref_results.h5");
    tu_path(ref, sizeof ref, "fatref_static.h5");
    snprintf(st, sizeof st, "%s.static.h5", out);
    unlink(st);
    assert_int_equal(uhpc_scene_write(&s, scene), 0);
    uhpc_scene_free(&s);
    const char *mat = "{\"damping\": 0.3, \"bond\": {\"binder\": {\"sigma_yield\": 6e6, "
                      "\"sigma_max\": 60e6, \"delta_n\": 1.0, \"delta_s\": 1.0}},";
    char pf[2048], ps[2048];
    snprintf(pf, sizeof pf,
             "%s \"fatigue\": {\"reference_strength\": \"static\", \"cycle_period_s\": 4e-5, "
             "\"max_cycles\": 2}, \"output\": {\"output_every\": 100, \"checkpoint_every\": "
             "0}}",
             mat);
    snprintf(ps, sizeof ps, "%s \"output\": {\"output_every\": 100}}", mat);
    uhpc_run_summary sref, sum;
    assert_int_equal(tu_run(scene, ref, ps, UHPC_PROTOCOL_STATIC, NULL, &sref), 0);
    assert_true(sref.strength_pa > 0);
    assert_int_equal(tu_run(scene, out, pf, UHPC_PROTOCOL_FATIGUE, NULL, &sum), 0);
    assert_true(uhpc_file_exists(st));
    /* the same static test: the same strength to the last bit */
    assert_true(sum.reference_strength_pa == sref.strength_pa);
    struct stat b1, b2;
    assert_int_equal(stat(st, &b1), 0);
    assert_int_equal(tu_run(scene, out, pf, UHPC_PROTOCOL_FATIGUE, NULL, &sum), 0);
    assert_int_equal(stat(st, &b2), 0);
    assert_true(b1.st_mtime == b2.st_mtime && b1.st_ino == b2.st_ino); /* reused */
    assert_true(sum.reference_strength_pa == sref.strength_pa);
    char bad[2048];
    snprintf(bad, sizeof bad,
             "{\"fatigue\": {\"reference_strength\": \"static\", \"reference_strength_pa\": "
             "1e8}}");
    assert_int_equal(tu_run(scene, out, bad, UHPC_PROTOCOL_FATIGUE, NULL, &sum), -1);
    assert_non_null(strstr(uhpc_error_message(), "fatigue.reference_strength"));
    assert_int_equal(uhpc_status_exit_code(uhpc_error_code()), 2);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_fatigue_fails),
                                       cmocka_unit_test(test_reference_from_static)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
