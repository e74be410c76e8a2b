/* A small bonded specimen under force-controlled cyclic compression fails by fatigue: the
 * maximum strain rises and the secant stiffness falls over the cycles (Figure 1a, 10a). */
#include "solver_tu.h"

#include "laws/platen_control.h"

#include <sys/stat.h>
#include <unistd.h>

/* a bonded lattice of nx x ny x nz particles written as TAG_scene.h5, results path TAG_results.h5
 */
static void lattice_files(int nx, int ny, int nz, const char *tag, char scene[4096], char out[4096])
{
    uhpc_scene s;
    tu_lattice(&s, nx, ny, nz, 0.48e-3, 0.05, 0.85);
    char name[256];
    snprintf(name, sizeof name, "%s_scene.h5", tag);
    tu_path(scene, 4096, name);
    snprintf(name, sizeof name, "%s_results.h5", tag);
    tu_path(out, 4096, name);
    assert_int_equal(uhpc_scene_write(&s, scene), 0);
    uhpc_scene_free(&s);
}

static void test_fatigue_fails(void **state)
{
    (void)state;
    char scene[4096], out[4096];
    lattice_files(3, 3, 6, "fat", scene, out);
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

/* MUSEN's force-dependent platen: constant speed, reversed on the step after the measured force
 * reaches the upper load (compressing) or the lower load (retracting), one count a reversal. */
static void test_reversal_law(void **state)
{
    (void)state;
    uhpc_platen p;
    memset(&p, 0, sizeof p);
    p.mode = UHPC_PLATEN_REVERSAL;
    p.speed = 0.5;
    p.F_lo = 10, p.F_hi = 100;
    p.z_top = 1e-2;
    const double dt = 1e-6;
    /* a force path that rises past F_hi, falls past F_lo and rises again */
    const double F[] = {0, 50, 99, 100, 120, 100, 50, 11, 10, 5, 50, 99};
    const double v_after[] = {-0.5, -0.5, -0.5, 0.5, 0.5, 0.5, 0.5, 0.5, -0.5, -0.5, -0.5, -0.5};
    const long long rev_after[] = {0, 0, 0, 1, 1, 1, 1, 1, 2, 2, 2, 2};
    double z = p.z_top;
    for (size_t k = 0; k < sizeof F / sizeof F[0]; k++) {
        p.F_top = F[k];
        uhpc_platen_advance(&p, (long long)k, dt);
        assert_true(p.v_top == v_after[k]);
        assert_int_equal(p.n_rev, rev_after[k]);
        z += v_after[k] * dt;
        assert_true(fabs(p.z_top - z) < 1e-15);
        assert_int_equal(uhpc_platen_cycle(&p, (long long)k), rev_after[k] / 2 + 1);
    }
}

/* A run under fatigue.control "reversal" cycles between the loads: every cycle's peak stress is
 * at or just above S_u times the reference strength and its lowest stress at or below S_l's,
 * and the cycles take about the nominal period (the speed is set from it and the modulus). */
static void test_reversal_run(void **state)
{
    (void)state;
    char scene[4096], out[4096];
    lattice_files(3, 3, 6, "rev", scene, out);
    const char *params = "{\"damping\": 0.3,"
                         " \"fatigue\": {\"reference_strength_pa\": 40e6, \"cycle_period_s\": 4e-5,"
                         "  \"max_cycles\": 4, \"control\": \"reversal\"},"
                         " \"output\": {\"output_every\": 20, \"checkpoint_every\": 0}}";
    uhpc_run_summary sum;
    assert_int_equal(tu_run(scene, out, params, UHPC_PROTOCOL_FATIGUE, NULL, &sum), 0);
    double *pmax, *pmin, *t, *cyc;
    long long n = tu_read(out, "cycles/stress_max_pa", &pmax);
    assert_int_equal(tu_read(out, "cycles/stress_min_pa", &pmin), n);
    long long nt = tu_read(out, "timeseries/time_s", &t);
    assert_int_equal(tu_read(out, "timeseries/cycle", &cyc), nt);
    assert_int_equal(n, 4);
    assert_false(sum.failed);
    for (long long i = 0; i < n; i++) {
        fprintf(stderr, "cycle %lld: stress %.4g .. %.4g MPa\n", i + 1, pmin[i] * 1e-6,
                pmax[i] * 1e-6);
        assert_true(pmax[i] >= 0.99 * 32e6 && pmax[i] < 1.15 * 32e6);
        if (i > 0) /* cycle 1 starts from zero load */
            assert_true(pmin[i] <= 1.01 * 2e6 && pmin[i] > -1e6);
    }
    /* cycles 2 and 3 last the stated period within 30 % (the speed is retuned to the measured
     * secant after the first loading and after every cycle) */
    double t_start[6] = {0};
    for (long long k = 1; k < nt; k++)
        if (cyc[k] != cyc[k - 1] && cyc[k] < 6)
            t_start[(int)cyc[k]] = t[k];
    for (int c = 2; c <= 4; c++) {
        double len = t_start[c + 1 > 4 ? 4 : c + 1] - t_start[c];
        if (c < 4) {
            fprintf(stderr, "cycle %d lasts %.3g s\n", c, len);
            assert_true(len > 0.7 * 4e-5 && len < 1.3 * 4e-5);
        }
    }
    free(pmax), free(pmin), free(t), free(cyc);
}

/* a fatigue run of the lattice with progress shown and sent to SINK (uhpc_quiet restored) */
static int run_with_progress(const char *scene, const char *out, const char *params,
                             uhpc_progress_sink sink, void *ctx, double interval_s,
                             uhpc_run_summary *sum)
{
    char pp[4200];
    snprintf(pp, sizeof pp, "%s.params.json", out);
    tu_write_text(pp, params);
    uhpc_progress_set_sink(sink, ctx);
    uhpc_run_opts o = {.scene_path = scene,
                       .out_path = out,
                       .params_path = pp,
                       .protocol = UHPC_PROTOCOL_FATIGUE,
                       .device = UHPC_DEVICE_CPU,
                       .quiet = 0,
                       .command_line = "test",
                       .progress_interval_s = interval_s};
    uhpc_quiet = 0;
    int rc = uhpc_run(&o, sum);
    uhpc_progress_set_sink(NULL, NULL);
    uhpc_quiet = 1;
    return rc;
}

/* the fatigue progress moves within a cycle, not once per cycle (a CPU cycle can take minutes):
 * a sink sees fractional cycle counts during the first cycles */
typedef struct {
    int fractional, calls;
} prog_seen;
static void prog_sink(void *ctx, const char *label, double done, double total, double elapsed)
{
    (void)total, (void)elapsed;
    prog_seen *p = ctx;
    if (strcmp(label, "fatigue cycles"))
        return;
    p->calls++;
    if (done > 0 && done < 2 && done != floor(done))
        p->fractional++;
}

static void test_progress_within_cycle(void **state)
{
    (void)state;
    char scene[4096], out[4096];
    lattice_files(2, 2, 4, "prog", scene, out);
    const char *params = "{\"damping\": 0.3,"
                         " \"fatigue\": {\"reference_strength_pa\": 40e6, \"cycle_period_s\": 4e-5,"
                         "  \"max_cycles\": 2},"
                         " \"output\": {\"output_every\": 20, \"checkpoint_every\": 0}}";
    prog_seen seen = {0, 0};
    uhpc_run_summary sum;
    assert_int_equal(run_with_progress(scene, out, params, prog_sink, &seen, 0, &sum), 0);
    fprintf(stderr, "progress: %d calls, %d within a cycle\n", seen.calls, seen.fractional);
    assert_true(seen.fractional >= 10);
}

/* Progress inside an advance (CPU): with rows of 1000 steps and a progress interval far below a
 * step's time, the bar gets an update after nearly every step, and the results equal those of
 * the same run without progress (the ticks only read the state). */
typedef struct {
    int calls, backwards;
    double last;
} tick_count;
static void tick_sink(void *ctx, const char *label, double done, double total, double elapsed)
{
    (void)total, (void)elapsed;
    tick_count *t = ctx;
    if (strcmp(label, "fatigue cycles"))
        return;
    t->calls++;
    if (done < t->last)
        t->backwards++;
    t->last = done;
}

static void test_progress_within_advance(void **state)
{
    (void)state;
    char scene[4096], out[4096], quiet_out[4200];
    lattice_files(2, 2, 4, "tick", scene, out);
    snprintf(quiet_out, sizeof quiet_out, "%s.quiet.h5", out);
    const char *params = "{\"damping\": 0.3,"
                         " \"fatigue\": {\"reference_strength_pa\": 40e6, \"cycle_period_s\": 4e-5,"
                         "  \"max_cycles\": 2},"
                         " \"output\": {\"output_every\": 1000, \"checkpoint_every\": 0}}";
    uhpc_run_summary sq, st;
    assert_int_equal(tu_run(scene, quiet_out, params, UHPC_PROTOCOL_FATIGUE, NULL, &sq), 0);
    tick_count seen = {0, 0, 0};
    assert_int_equal(run_with_progress(scene, out, params, tick_sink, &seen, 1e-12, &st), 0);
    long long rows = (st.steps + 999) / 1000;
    fprintf(stderr, "progress within advances: %d updates over %lld steps in %lld rows\n",
            seen.calls, st.steps, rows);
    assert_true(seen.calls > st.steps / 2);
    assert_true(seen.calls > 10 * rows);
    assert_int_equal(seen.backwards, 0);
    assert_int_equal(st.steps, sq.steps);
    assert_int_equal(st.cycles_done, sq.cycles_done);
    const char *names[] = {"timeseries/strain",      "timeseries/stress_pa",
                           "timeseries/force_top_n", "timeseries/kinetic_energy_j",
                           "cycles/strain_max",      "cycles/stress_min_pa"};
    for (size_t k = 0; k < sizeof names / sizeof *names; k++) {
        double *a, *b;
        long long na = tu_read(out, names[k], &a), nb = tu_read(quiet_out, names[k], &b);
        assert_int_equal(na, nb);
        assert_true(na > 0);
        assert_memory_equal(a, b, (size_t)na * sizeof(double));
        free(a), free(b);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_fatigue_fails),
                                       cmocka_unit_test(test_reference_from_static),
                                       cmocka_unit_test(test_reversal_law),
                                       cmocka_unit_test(test_reversal_run),
                                       cmocka_unit_test(test_progress_within_cycle),
                                       cmocka_unit_test(test_progress_within_advance)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
