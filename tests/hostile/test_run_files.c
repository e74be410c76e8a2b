/* What a run may touch on disk: only its own run folder (<out>.run/) and the files it creates.
 * Before these checks, output.checkpoint_path naming an existing file overwrote and then removed
 * it (exit 0); --resume removed any file a checkpoint named as a snapshot, inside or outside the
 * run folder; resuming worked only from the original working directory; and two runs with one
 * --out shared <out>.run/ without a lock. */
#include "hostile/h5mutate.h"
#include "solver/solver_tu.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

static char g_dir[1024], g_scene[1200];

static const char *k_params =
    "{\"damping\": 0.3, \"bond\": {\"binder\": {\"sigma_yield\": 6e6, \"sigma_max\": 60e6,"
    " \"ratio_sigma_fat\": 0.7, \"delta_n\": 1.0, \"delta_s\": 1.0}},"
    " \"fatigue\": {\"reference_strength_pa\": 40e6, \"cycle_period_s\": 4e-5, \"max_cycles\": 3},"
    " \"output\": {\"output_every\": 100, \"checkpoint_every\": 2, \"keep_checkpoint\": %s%s}}";

static int setup(void **st)
{
    (void)st;
    snprintf(g_dir, sizeof g_dir, "%s/runfiles", tu_tmpdir());
    mkdir(g_dir, 0755);
    snprintf(g_scene, sizeof g_scene, "%s/scene.h5", g_dir);
    uhpc_scene s;
    tu_lattice(&s, 3, 3, 6, 0.48e-3, 0.05, 0.85);
    int rc = uhpc_scene_write(&s, g_scene);
    uhpc_scene_free(&s);
    uhpc_h5_quiet();
    return rc;
}

static void write_text(const char *p, const char *t)
{
    FILE *f = fopen(p, "w");
    assert_non_null(f);
    fputs(t, f);
    fclose(f);
}

static int same_text(const char *p, const char *t)
{
    char *d;
    size_t n;
    if (uhpc_read_file(p, &d, &n))
        return 0;
    int ok = n == strlen(t) && memcmp(d, t, n) == 0;
    free(d);
    return ok;
}

static void test_checkpoint_path_not_a_checkpoint(void **st)
{
    (void)st;
    char precious[1100], out[1100], params[2048], extra[1300];
    snprintf(precious, sizeof precious, "%s/precious.txt", g_dir);
    snprintf(out, sizeof out, "%s/cp_out.h5", g_dir);
    write_text(precious, "user data\n");
    unlink(out);
    snprintf(extra, sizeof extra, ", \"checkpoint_path\": \"%s\"", precious);
    snprintf(params, sizeof params, k_params, "false", extra);
    uhpc_run_summary sum;
    assert_int_not_equal(tu_run(g_scene, out, params, UHPC_PROTOCOL_FATIGUE, NULL, &sum), 0);
    assert_int_equal(uhpc_status_exit_code(uhpc_error_code()), 2);
    assert_non_null(strstr(uhpc_error_message(), precious));
    assert_non_null(strstr(uhpc_error_message(), "not a checkpoint"));
    assert_true(same_text(precious, "user data\n"));
    assert_false(uhpc_file_exists(out));
    char rd[1200];
    snprintf(rd, sizeof rd, "%s.run", out);
    assert_false(uhpc_file_exists(rd));
}

/* a checkpoint written in one working directory resumes from another; a snapshot entry that
 * names a file outside the run folder is never removed */
static void test_resume_elsewhere_removes_nothing_foreign(void **st)
{
    (void)st;
    char sub[1100], params[2048], cwd[4096];
    assert_non_null(getcwd(cwd, sizeof cwd));
    snprintf(sub, sizeof sub, "%s/sub", g_dir);
    mkdir(sub, 0755);
    assert_int_equal(chdir(g_dir), 0);
    snprintf(params, sizeof params, k_params, "true", "");
    uhpc_run_summary sum;
    unlink("rel_a.h5.run/checkpoint.h5");
    assert_int_equal(tu_run("scene.h5", "rel_a.h5", params, UHPC_PROTOCOL_FATIGUE, NULL, &sum), 0);
    assert_true(uhpc_file_exists("rel_a.h5.run/checkpoint.h5"));
    /* resume from the sub folder, by a relative path */
    assert_int_equal(chdir(sub), 0);
    unlink("rel_b.h5");
    assert_int_equal(tu_run("../scene.h5", "rel_b.h5", NULL, UHPC_PROTOCOL_FATIGUE,
                            "../rel_a.h5.run/checkpoint.h5", &sum),
                     0);
    assert_true(uhpc_file_exists("rel_b.h5"));
    /* the checkpoint's first snapshot entry now names a user's file outside the run folder (a
     * copy of a real snapshot, named like one) and its parameters no longer keep the checkpoint:
     * the run's clean-up at the end must leave that file alone */
    char ck[1100], victim[1100];
    snprintf(ck, sizeof ck, "%s/rel_a.h5.run/checkpoint.h5", g_dir);
    snprintf(victim, sizeof victim, "%s/snap_victim_1.h5", sub);
    hid_t f = H5Fopen(ck, H5F_ACC_RDWR, H5P_DEFAULT);
    assert_true(f >= 0);
    hid_t ds = H5Dopen2(f, "driver/snap_files", H5P_DEFAULT);
    assert_true(ds >= 0);
    hid_t sp = H5Dget_space(ds);
    hsize_t d[2];
    H5Sget_simple_extent_dims(sp, d, NULL);
    char *files = calloc(d[0] * d[1], 1);
    assert_true(H5Dread(ds, H5T_NATIVE_CHAR, H5S_ALL, H5S_ALL, H5P_DEFAULT, files) >= 0);
    char first[4096], src[8200];
    memcpy(first, files, 4096);
    snprintf(src, sizeof src, "%s/rel_a.h5.run/%s", g_dir,
             strrchr(first, '/') ? strrchr(first, '/') + 1 : first);
    char *data;
    size_t n;
    assert_int_equal(uhpc_read_file(src, &data, &n), 0);
    FILE *vf = fopen(victim, "wb");
    fwrite(data, 1, n, vf);
    fclose(vf);
    free(data);
    memset(files, 0, 4096);
    snprintf(files, 4096, "%s", victim);
    assert_true(H5Dwrite(ds, H5T_NATIVE_CHAR, H5S_ALL, H5S_ALL, H5P_DEFAULT, files) >= 0);
    free(files);
    H5Sclose(sp);
    H5Dclose(ds);
    char *pj = NULL;
    assert_int_equal(uhpc_h5_get_attr_string_alloc(f, "params_json", 1 << 20, &pj, ck), 0);
    /* the stored parameters are compact JSON: "keep_checkpoint":true */
    const char *key = "\"keep_checkpoint\":true";
    char *kp = strstr(pj, key);
    assert_non_null(kp);
    size_t np = strlen(pj) + 2;
    char *pj2 = malloc(np);
    snprintf(pj2, np, "%.*s\"keep_checkpoint\":false%s", (int)(kp - pj), pj, kp + strlen(key));
    H5Fclose(f);
    assert_int_equal(hm_attr_vlen_str(ck, "/", "params_json", pj2), 0);
    free(pj2);
    free(pj);
    unlink("rel_c.h5");
    int rc = tu_run("../scene.h5", "rel_c.h5", NULL, UHPC_PROTOCOL_FATIGUE, ck, &sum);
    assert_int_equal(rc, 0);
    assert_true(uhpc_file_exists(victim));
    /* the resumed checkpoint lies in another run's folder: not this run's to remove */
    assert_true(uhpc_file_exists(ck));
    assert_int_equal(chdir(cwd), 0);
}

static void test_two_runs_one_out(void **st)
{
    (void)st;
    char out[1100], rd[1200], lk[1300], params[2048];
    snprintf(out, sizeof out, "%s/locked.h5", g_dir);
    snprintf(rd, sizeof rd, "%s.run", out);
    snprintf(lk, sizeof lk, "%s/lock", rd);
    unlink(out);
    mkdir(rd, 0755);
    int fd = open(lk, O_RDWR | O_CREAT, 0644);
    assert_true(fd >= 0);
    assert_int_equal(flock(fd, LOCK_EX | LOCK_NB), 0); /* the "other run" */
    snprintf(params, sizeof params, k_params, "false", "");
    uhpc_run_summary sum;
    assert_int_not_equal(tu_run(g_scene, out, params, UHPC_PROTOCOL_FATIGUE, NULL, &sum), 0);
    assert_non_null(strstr(uhpc_error_message(), "another uhpc run"));
    assert_non_null(strstr(uhpc_error_message(), lk));
    assert_false(uhpc_file_exists(out));
    assert_true(uhpc_file_exists(lk)); /* the holder's lock is left alone */
    close(fd);
    /* once released, the run goes ahead and cleans its folder up */
    assert_int_equal(tu_run(g_scene, out, params, UHPC_PROTOCOL_FATIGUE, NULL, &sum), 0);
    assert_true(uhpc_file_exists(out));
    assert_false(uhpc_file_exists(rd));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_checkpoint_path_not_a_checkpoint),
        cmocka_unit_test(test_resume_elsewhere_removes_nothing_foreign),
        cmocka_unit_test(test_two_runs_one_out),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
