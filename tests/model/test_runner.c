/* runner: the content-hash cache of run results returns an earlier run's summary for the same
 * scene and parameters, runs again when either changes, survives a new runner on the same
 * cache folder, and treats a damaged cache file as a miss. The loop's design points computed
 * by two workers at once give the numbers of the points computed one after the other, with
 * one file set per run, and a worker's error is the caller's. Real runs of a ~70-particle
 * specimen (about a second each). */
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/model.h"
#include "uhpc/solver.h"

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void test_cache(void **st)
{
    (void)st;
    uhpc_specimen_spec sp;
    uhpc_specimen_spec_default(&sp);
    sp.dims[0] = sp.dims[1] = 1.92e-3;
    sp.dims[2] = 3.84e-3;
    sp.seed = 1;
    uhpc_scene s;
    assert_int_equal(uhpc_specimen_make(&sp, &s), 0);
    char runs[512], cache[512];
    tu_path(runs, sizeof runs, "runner_runs");
    tu_path(cache, sizeof cache, "runner_cache");
    char cmd[1200];
    snprintf(cmd, sizeof cmd, "rm -rf '%s' '%s'", runs, cache);
    assert_int_equal(system(cmd), 0);
    uhpc_runner r;
    assert_int_equal(uhpc_runner_init(&r, runs, NULL, 0), 0);
    snprintf(r.cache_dir, sizeof r.cache_dir, "%s", cache);
    uhpc_run_summary a, b;
    uhpc_error_clear();
    assert_int_equal(uhpc_runner_static(&r, &s, &a), 0);
    assert_true(r.nruns == 1 && r.cache_hits == 0);
    assert_true(a.strength_pa > 0 && a.youngs_modulus_pa > 0);
    /* the same run again: from the cache, identical numbers */
    assert_int_equal(uhpc_runner_static(&r, &s, &b), 0);
    assert_true(r.nruns == 1 && r.cache_hits == 1);
    assert_true(b.strength_pa == a.strength_pa && b.youngs_modulus_pa == a.youngs_modulus_pa &&
                b.breakage_strain == a.breakage_strain && b.steps == a.steps &&
                b.n_particles == a.n_particles && b.n_bonds[0] == a.n_bonds[0]);
    /* provenance does not change the run */
    snprintf(s.command_line, sizeof s.command_line, "another command");
    assert_int_equal(uhpc_runner_static(&r, &s, &b), 0);
    assert_true(r.nruns == 1 && r.cache_hits == 2);
    /* another bond modulus: a new run, another result */
    s.bmat[0].E_b *= 1.5;
    s.bmat[1].E_b *= 1.5;
    assert_int_equal(uhpc_runner_static(&r, &s, &b), 0);
    assert_true(r.nruns == 2 && r.cache_hits == 2);
    assert_true(b.youngs_modulus_pa > a.youngs_modulus_pa * 1.1);
    s.bmat[0].E_b /= 1.5;
    s.bmat[1].E_b /= 1.5;
    uhpc_runner_free(&r);
    /* a new runner (another process) on the same folder reuses the first run; other base
     * parameters are another run */
    assert_int_equal(uhpc_runner_init(&r, runs, NULL, 0), 0);
    snprintf(r.cache_dir, sizeof r.cache_dir, "%s", cache);
    assert_int_equal(uhpc_runner_static(&r, &s, &b), 0);
    assert_true(r.nruns == 0 && r.cache_hits == 1);
    assert_true(b.strength_pa == a.strength_pa);
    char pp[512];
    tu_path(pp, sizeof pp, "runner_params.json");
    FILE *f = fopen(pp, "w");
    fputs("{\"damping\": 0.25}", f);
    fclose(f);
    uhpc_runner r2;
    assert_int_equal(uhpc_runner_init(&r2, runs, pp, 0), 0);
    snprintf(r2.cache_dir, sizeof r2.cache_dir, "%s", cache);
    assert_int_equal(uhpc_runner_static(&r2, &s, &b), 0);
    assert_true(r2.nruns == 1 && r2.cache_hits == 0);
    uhpc_runner_free(&r2);
    /* damaged cache files: a miss, the run is repeated and the entry rewritten */
    snprintf(cmd, sizeof cmd, "for f in '%s'/*.json; do echo 'not json' > \"$f\"; done", cache);
    assert_int_equal(system(cmd), 0);
    assert_int_equal(uhpc_runner_static(&r, &s, &b), 0);
    assert_true(r.nruns == 1 && r.cache_hits == 1);
    assert_true(b.strength_pa == a.strength_pa);
    assert_int_equal(uhpc_runner_static(&r, &s, &b), 0);
    assert_true(r.nruns == 1 && r.cache_hits == 2);
    uhpc_runner_free(&r);
    uhpc_scene_free(&s);
}

/* count the files dir/run_*_scene.h5 */
static int count_scenes(const char *dir)
{
    char cmd[1200];
    snprintf(cmd, sizeof cmd, "ls '%s' | grep -c '^run_.*_scene.h5$'", dir);
    FILE *f = popen(cmd, "r");
    int n = -1;
    if (f && fscanf(f, "%d", &n) != 1)
        n = -1;
    if (f)
        pclose(f);
    return n;
}

static void test_life_many(void **st)
{
    (void)st;
    uhpc_packfile pf;
    uhpc_packfile_default(&pf);
    pf.nseeds = 1;
    pf.spec.dims[0] = pf.spec.dims[1] = 1.92e-3;
    pf.spec.dims[2] = 3.84e-3;
    uhpc_scene sc[UHPC_PACK_MAXSEEDS];
    assert_int_equal(uhpc_packfile_scenes(&pf, 0.0, sc, UHPC_PACK_MAXSEEDS), 0);
    enum { NP = 4 };
    uhpc_loop_point a[NP], b[NP];
    for (int k = 0; k < NP; k++)
        a[k] = (uhpc_loop_point){0, 0, k < 2 ? 1.5 : 2.5, k % 2 ? 0.9 : 0.8, 0.05, 0, -1, -1};
    memcpy(b, a, sizeof b);
    char dir[2][512];
    tu_path(dir[0], sizeof dir[0], "runner_many_seq");
    tu_path(dir[1], sizeof dir[1], "runner_many_par");
    char cmd[1200];
    snprintf(cmd, sizeof cmd, "rm -rf '%s' '%s'", dir[0], dir[1]);
    assert_int_equal(system(cmd), 0);
    uhpc_runner r[2];
    uhpc_loop_runs_ctx c[2];
    /* the loop's small-specimen parameters, its bond materials in the scene (as uhpc loop) */
    const char *src = getenv("UHPC_SOURCE");
    char base[1024], par[512];
    snprintf(base, sizeof base, "%s/data/model/small_specimen_params.json", src ? src : ".");
    json_t *pj = json_load_file(base, 0, NULL);
    assert_non_null(pj);
    /* run-outs stop at 20 cycles: the test stays short */
    json_object_set_new(json_object_get(pj, "fatigue"), "max_cycles", json_integer(20));
    tu_path(par, sizeof par, "runner_many_params.json");
    assert_int_equal(json_dump_file(pj, par, 0), 0);
    json_decref(pj);
    for (int q = 0; q < 2; q++) {
        assert_int_equal(uhpc_runner_init(&r[q], dir[q], par, 1), 0);
        assert_int_equal(uhpc_runner_take_materials(&r[q], sc[0].bmat, par), 0);
        memset(&c[q], 0, sizeof c[q]);
        c[q].runner = &r[q];
        c[q].scenes[0][0] = &sc[0];
        c[q].n[0] = 1;
        c[q].jobs = q ? 2 : 1;
    }
    uhpc_error_clear();
    assert_int_equal(uhpc_loop_life_runs_many(&c[0], a, NP), 0);
    assert_int_equal(uhpc_loop_life_runs_many(&c[1], b, NP), 0);
    for (int k = 0; k < NP; k++) {
        assert_true(a[k].log10N >= 0 && (a[k].runout == 0 || a[k].runout == 1));
        assert_true(b[k].log10N == a[k].log10N && b[k].runout == a[k].runout);
    }
    /* the two delta levels give different lives: the points are not all one run */
    assert_true(a[0].log10N != a[2].log10N || a[1].log10N != a[3].log10N);
    /* one static run and one fatigue run per point, each with its own files (--keep-runs) */
    assert_true(r[0].nruns == 1 + NP && r[1].nruns == 1 + NP);
    assert_int_equal(count_scenes(dir[0]), 1 + NP);
    assert_int_equal(count_scenes(dir[1]), 1 + NP);
    assert_true(r[1].seconds > 0 && c[1].ref[0][0] == c[0].ref[0][0]);
    /* a worker's error (S_max below S_min: refused by the run's parameter check) */
    uhpc_loop_point e[2] = {a[0], a[0]};
    e[1].s_max = 0.04;
    e[1].delta = 2.0;
    uhpc_error_clear();
    assert_int_equal(uhpc_loop_life_runs_many(&c[1], e, 2), -1);
    assert_non_null(strstr(uhpc_error_message(), "must be below fatigue.s_upper"));
    uhpc_error_clear();
    for (int q = 0; q < 2; q++)
        uhpc_runner_free(&r[q]);
    uhpc_scene_free(&sc[0]);
    snprintf(cmd, sizeof cmd, "rm -rf '%s' '%s'", dir[0], dir[1]);
    assert_int_equal(system(cmd), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_cache),
                                       cmocka_unit_test(test_life_many)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
