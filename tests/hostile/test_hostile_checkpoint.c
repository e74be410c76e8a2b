/* Hostile checkpoints: a valid fatigue checkpoint is copied and one object rewritten per case;
 * resuming from it must fail with exit status 2 and a message naming the checkpoint and the
 * object, and write no results. Before the checked reading layer and the checkpoint validation
 * these cases crashed (SIGSEGV on array attributes, SIGABRT on params_json, SIGFPE on
 * steps_cycle / rolling_interval / platen_i[2] = 0), hung (output_every 0 or 2^40, step -1e12,
 * dt 1e-320), or resumed with exit 0 from nonsense (break_mode 99, a contact with i == j,
 * F_hi NaN, protocol 7, n_f -5, platen mode 99). */
#include "hostile/hostile.h"
#include "solver/solver_tu.h"

#include <fcntl.h>
#include <math.h>
#include <unistd.h>

static char g_scene[1024], g_ck[1024], g_bad[1024], g_out[1024];

static int setup(void **st)
{
    (void)st;
    uhpc_scene s;
    tu_lattice(&s, 3, 3, 6, 0.48e-3, 0.05, 0.85);
    snprintf(g_scene, sizeof g_scene, "%s/hck_scene.h5", tu_tmpdir());
    snprintf(g_ck, sizeof g_ck, "%s/hck.ckpt.h5", tu_tmpdir());
    snprintf(g_bad, sizeof g_bad, "%s/hck_bad.ckpt.h5", tu_tmpdir());
    snprintf(g_out, sizeof g_out, "%s/hck_out.h5", tu_tmpdir());
    if (uhpc_scene_write(&s, g_scene))
        return -1;
    uhpc_scene_free(&s);
    unlink(g_ck);
    char params[2048], a[1100];
    snprintf(params, sizeof params,
             "{\"damping\": 0.3, \"bond\": {\"binder\": {\"sigma_yield\": 6e6, \"sigma_max\": 60e6,"
             " \"ratio_sigma_fat\": 0.7, \"delta_n\": 1.0, \"delta_s\": 1.0}},"
             " \"fatigue\": {\"reference_strength_pa\": 40e6, \"cycle_period_s\": 4e-5,"
             " \"max_cycles\": 3},"
             " \"output\": {\"output_every\": 100, \"checkpoint_every\": 2,"
             " \"keep_checkpoint\": true, \"checkpoint_path\": \"%s\"}}",
             g_ck);
    snprintf(a, sizeof a, "%s/hck_a.h5", tu_tmpdir());
    uhpc_run_summary sum;
    if (tu_run(g_scene, a, params, UHPC_PROTOCOL_FATIGUE, NULL, &sum) || !uhpc_file_exists(g_ck))
        return -1;
    uhpc_h5_quiet();
    return 0;
}

static void expect_refused(const char *n1, const char *n2)
{
    unlink(g_out);
    uhpc_run_summary sum;
    int rc = tu_run(g_scene, g_out, NULL, UHPC_PROTOCOL_FATIGUE, g_bad, &sum);
    assert_int_not_equal(rc, 0);
    hm_expect_message(g_bad, n1, n2);
    assert_false(uhpc_file_exists(g_out));
}

static void fresh(void)
{
    hm_copy_file(g_ck, g_bad);
}

static void test_valid_copy_resumes(void **st)
{
    (void)st;
    fresh();
    unlink(g_out);
    uhpc_run_summary sum;
    assert_int_equal(tu_run(g_scene, g_out, NULL, UHPC_PROTOCOL_FATIGUE, g_bad, &sum), 0);
}

static void test_array_attributes(void **st)
{
    (void)st;
    hid_t cs = H5Tcopy(H5T_C_S1);
    H5Tset_size(cs, 8);
    struct {
        const char *obj, *name;
        hid_t type;
    } c[] = {
        {"/", "format_version", H5T_NATIVE_LLONG},
        {"/sim", "np", H5T_NATIVE_LLONG},
        {"/", "scene_sha256", cs},
        {"/", "params_json", cs},
        {"/driver", "steps_cycle", H5T_NATIVE_LLONG},
        {"/sim", "dt", H5T_NATIVE_DOUBLE},
    };
    for (size_t i = 0; i < sizeof c / sizeof c[0]; i++) {
        fresh();
        assert_int_equal(hm_attr_array(g_bad, c[i].obj, c[i].name, c[i].type, 200), 0);
        expect_refused(c[i].name, "shape 200");
    }
    H5Tclose(cs);
}

static void test_divisors_and_loops(void **st)
{
    (void)st;
    struct {
        const char *obj, *name;
        long long v;
        const char *needle;
    } c[] = {
        {"/driver", "steps_cycle", 0, "steps_cycle"},
        {"/driver", "rolling_interval", 0, "rolling_interval"},
        {"/driver", "output_every", 0, "output_every"},
        {"/driver", "output_every", 1LL << 40, "output_every"},
        {"/driver", "protocol", 7, "protocol"},
        {"/driver", "n_f", -5, "n_f"},
        {"/sim", "step", -1000000000000LL, "step"},
        {"/sim", "nc", 1LL << 40, "nc"},
    };
    for (size_t i = 0; i < sizeof c / sizeof c[0]; i++) {
        fresh();
        assert_int_equal(hm_attr_int(g_bad, c[i].obj, c[i].name, c[i].v), 0);
        expect_refused(c[i].needle, NULL);
    }
    fresh();
    assert_int_equal(hm_attr_double(g_bad, "/sim", "dt", 1e-320), 0);
    expect_refused("dt", "1e-15");
    fresh();
    assert_int_equal(hm_attr_double(g_bad, "/driver", "F_hi", NAN), 0);
    expect_refused("F_hi", "finite");
}

static void test_bad_values(void **st)
{
    (void)st;
    fresh();
    assert_int_equal(hm_set_double(g_bad, "sim/platen_i", 2, 0), 0); /* steps_cycle */
    expect_refused("platen_i", "steps_cycle = 0");
    fresh();
    assert_int_equal(hm_set_double(g_bad, "sim/platen_i", 0, 99), 0); /* mode */
    expect_refused("platen_i", "mode");
    fresh();
    assert_int_equal(hm_set_double(g_bad, "sim/bond_state_i", 1, 99), 0); /* bond 0 break_mode */
    expect_refused("bond_state_i row 0", "break mode");
    fresh();
    assert_int_equal(hm_set_double(g_bad, "sim/ci", 0, 1), 0);
    assert_int_equal(hm_set_double(g_bad, "sim/cj", 0, 1), 0);
    expect_refused("contact 0", "distinct");
    fresh();
    assert_int_equal(hm_set_double(g_bad, "sim/x", 4, 1e308), 0);
    expect_refused("/sim/x row 1", "1000 m");
    fresh();
    assert_int_equal(hm_set_double(g_bad, "sim/v", 0, NAN), 0);
    expect_refused("/sim/v row 0", "finite");
    /* an empty snapshot entry resolved to the checkpoint's folder, and the resumed run then
     * failed copying it with exit 1 and a message naming neither file (found by fuzz_checkpoint) */
    fresh();
    assert_int_equal(hm_set_double(g_bad, "driver/snap_files", 0, 0), 0);
    expect_refused("snap_files[0] is empty", NULL);
    fresh();
    hsize_t d5[5] = {4, 1, 1, 1, 1};
    assert_int_equal(hm_dataset(g_bad, "driver/ts_time", H5T_NATIVE_DOUBLE, 5, d5, 1), 0);
    expect_refused("/driver/ts_time", "rank 5");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_valid_copy_resumes),
        cmocka_unit_test(test_array_attributes),
        cmocka_unit_test(test_divisors_and_loops),
        cmocka_unit_test(test_bad_values),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
