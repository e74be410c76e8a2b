/* Checkpoint / resume: a run resumed from a checkpoint written part-way gives results that are
 * bit-identical to the uninterrupted run (CPU path), for both protocols, and from a checkpoint
 * in format version 1 (which stored a bond axis) as well. */
#include "solver_tu.h"

static void compare(const char *a, const char *b, const char *name)
{
    double *x, *y;
    long long n = tu_read(a, name, &x), m = tu_read(b, name, &y);
    assert_int_equal(n, m);
    assert_memory_equal(x, y, (size_t)n * sizeof(double));
    free(x), free(y);
}

/* The checkpoint rewritten as format version 1 wrote it: 15 doubles per bond state, the bond
 * axis last. The axis is set to NaN: a reader that used it would spoil the resumed run. */
static void to_version_1(const char *ck)
{
    uhpc_h5_quiet();
    hid_t f = H5Fopen(ck, H5F_ACC_RDWR, H5P_DEFAULT);
    assert_true(f >= 0);
    hid_t ds = H5Dopen2(f, "sim/bond_state_d", H5P_DEFAULT);
    assert_true(ds >= 0);
    hid_t sp = H5Dget_space(ds);
    hsize_t dims[2];
    assert_int_equal(H5Sget_simple_extent_dims(sp, dims, NULL), 2);
    assert_int_equal(dims[1], 12);
    double *v2 = malloc(dims[0] * 12 * sizeof(double)), *v1 = malloc(dims[0] * 15 * sizeof(double));
    assert_true(H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v2) >= 0);
    H5Sclose(sp);
    H5Dclose(ds);
    for (hsize_t b = 0; b < dims[0]; b++) {
        memcpy(v1 + 15 * b, v2 + 12 * b, 12 * sizeof(double));
        v1[15 * b + 12] = v1[15 * b + 13] = v1[15 * b + 14] = NAN;
    }
    assert_true(H5Ldelete(f, "sim/bond_state_d", H5P_DEFAULT) >= 0);
    hid_t g = H5Gopen2(f, "sim", H5P_DEFAULT);
    assert_true(g >= 0);
    assert_int_equal(uhpc_h5_write(g, "bond_state_d", H5T_NATIVE_DOUBLE, dims[0], 15, v1, ck), 0);
    /* versions 1 and 2 stored three platen integers (no reversal count) */
    long long pi[4];
    ds = H5Dopen2(f, "sim/platen_i", H5P_DEFAULT);
    assert_true(ds >= 0);
    assert_true(H5Dread(ds, H5T_NATIVE_LLONG, H5S_ALL, H5S_ALL, H5P_DEFAULT, pi) >= 0);
    H5Dclose(ds);
    assert_true(H5Ldelete(f, "sim/platen_i", H5P_DEFAULT) >= 0);
    assert_int_equal(uhpc_h5_write(g, "platen_i", H5T_NATIVE_LLONG, 3, 0, pi, ck), 0);
    H5Gclose(g);
    assert_true(H5Adelete(f, "format_version") >= 0);
    assert_int_equal(uhpc_h5_attr_int(f, "format_version", 1, ck), 0);
    H5Fclose(f);
    free(v1), free(v2);
}

static void run_pair(int protocol, const char *params_full, const char *tag, const char **names,
                     int nn, void (*mangle)(const char *ck))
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
    fprintf(stderr, "%s: run A: failed %d, N_f %lld, cycles %lld\n", tag, sa.failed,
            sa.cycles_to_failure, sa.cycles_done);
    assert_true(uhpc_file_exists(ck));
    if (mangle)
        mangle(ck);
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

static void resume_fatigue_ctl(const char *tag, const char *control, double delta,
                               void (*mangle)(const char *ck))
{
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
    char fmt[2048];
    snprintf(fmt, sizeof fmt,
             "{\"damping\": 0.3, \"bond\": {\"binder\": {\"sigma_yield\": 6e6, \"sigma_max\": 60e6,"
             " \"ratio_sigma_fat\": 0.7, \"delta_n\": %g, \"delta_s\": %g}},"
             " \"fatigue\": {\"reference_strength_pa\": 40e6, \"cycle_period_s\": 4e-5,"
             " \"max_cycles\": 4, \"control\": \"%s\"},"
             " \"output\": {\"output_every\": 100, \"checkpoint_every\": 2,"
             " \"keep_checkpoint\": true, \"checkpoint_path\": \"%%s\"}}",
             delta, delta, control);
    run_pair(UHPC_PROTOCOL_FATIGUE, fmt, tag, names, (int)(sizeof names / sizeof names[0]), mangle);
}

static void resume_fatigue(const char *tag, void (*mangle)(const char *ck))
{
    resume_fatigue_ctl(tag, "servo", 1.0, mangle);
}

/* the force-reversal platen resumes bit-identically too: the reversal count and the count the
 * loop has handled travel in the checkpoint (a smaller crack per event than the servo case, so
 * that the specimen lives past the checkpoint of cycle 2) */
static void test_resume_reversal(void **st)
{
    (void)st;
    resume_fatigue_ctl("rev", "reversal", 2.0, NULL);
}

static void test_resume_fatigue(void **st)
{
    (void)st;
    resume_fatigue("fat", NULL);
}

static void test_resume_version_1(void **st)
{
    (void)st;
    resume_fatigue("v1", to_version_1);
}

/* a format version this build does not know: a clear error naming the file, nothing resumed */
static void test_unknown_version(void **st)
{
    (void)st;
    char ck[1024];
    snprintf(ck, sizeof ck, "%s/ck_v1.ckpt.h5", tu_tmpdir());
    assert_true(uhpc_file_exists(ck)); /* left by test_resume_version_1 */
    hid_t f = H5Fopen(ck, H5F_ACC_RDWR, H5P_DEFAULT);
    assert_true(f >= 0);
    assert_true(H5Adelete(f, "format_version") >= 0);
    assert_int_equal(uhpc_h5_attr_int(f, "format_version", 4, ck), 0);
    H5Fclose(f);
    char scene[1024], out[1024];
    snprintf(scene, sizeof scene, "%s/ck_v1_scene.h5", tu_tmpdir());
    snprintf(out, sizeof out, "%s/ck_v4_out.h5", tu_tmpdir());
    unlink(out);
    uhpc_run_summary sr;
    assert_int_not_equal(tu_run(scene, out, NULL, UHPC_PROTOCOL_FATIGUE, ck, &sr), 0);
    assert_int_equal(uhpc_error_code(), UHPC_EFORMAT);
    assert_non_null(strstr(uhpc_error_message(), "format_version 4, expected 1, 2 or 3"));
    assert_non_null(strstr(uhpc_error_message(), ck));
    assert_false(uhpc_file_exists(out));
}

/* resuming a fatigue checkpoint as a static run: refused, the message names the checkpoint
 * (found by fuzz_checkpoint: it named neither file), nothing written */
static void test_resume_wrong_protocol(void **st)
{
    (void)st;
    char ck[1024], scene[1024], out[1024];
    snprintf(ck, sizeof ck, "%s/ck_fat.ckpt.h5", tu_tmpdir());
    snprintf(scene, sizeof scene, "%s/ck_fat_scene.h5", tu_tmpdir());
    snprintf(out, sizeof out, "%s/ck_fat_wrong.h5", tu_tmpdir());
    assert_true(uhpc_file_exists(ck)); /* kept by test_resume_fatigue */
    unlink(out);
    uhpc_run_summary sr;
    assert_int_not_equal(tu_run(scene, out, NULL, UHPC_PROTOCOL_STATIC, ck, &sr), 0);
    assert_non_null(strstr(uhpc_error_message(), ck));
    assert_non_null(strstr(uhpc_error_message(), "differs from the checkpoint's (fatigue)"));
    assert_false(uhpc_file_exists(out));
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
        "st", names, (int)(sizeof names / sizeof names[0]), NULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_resume_fatigue),        cmocka_unit_test(test_resume_reversal),
        cmocka_unit_test(test_resume_version_1),      cmocka_unit_test(test_unknown_version),
        cmocka_unit_test(test_resume_wrong_protocol), cmocka_unit_test(test_resume_static)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
