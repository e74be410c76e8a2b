/* runner: the content-hash cache of run results returns an earlier run's summary for the same
 * scene and parameters, runs again when either changes, survives a new runner on the same
 * cache folder, and treats a damaged cache file as a miss. Real static runs of a ~70-particle
 * specimen (about a second each). */
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/model.h"
#include "uhpc/solver.h"

#include <math.h>
#include <stdio.h>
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

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_cache)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
