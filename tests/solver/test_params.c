/* Bad parameters are refused before anything is written, with a message naming file and key:
 * negative stiffness, delta <= 0, an unknown reading of the bond law, dt above the critical
 * step, unknown keys, unknown bond law, fatigue without a reference strength. */
#include "solver_tu.h"

#include <sys/stat.h>

static char scene[1024];

static int setup(void **st)
{
    (void)st;
    uhpc_scene s;
    tu_lattice(&s, 2, 2, 3, 0.48e-3, 0, 1);
    snprintf(scene, sizeof scene, "%s/params_scene.h5", tu_tmpdir());
    assert_int_equal(uhpc_scene_write(&s, scene), 0);
    uhpc_scene_free(&s);
    return 0;
}

static void refused(const char *json, int protocol, const char *needle1, const char *needle2)
{
    char out[1200], rundir[1300];
    snprintf(out, sizeof out, "%s/params_bad.h5", tu_tmpdir());
    snprintf(rundir, sizeof rundir, "%s.run", out);
    unlink(out);
    uhpc_run_summary sum;
    assert_int_equal(tu_run(scene, out, json, protocol, NULL, &sum), -1);
    const char *msg = uhpc_error_message();
    assert_int_equal(uhpc_status_exit_code(uhpc_error_code()), 2);
    assert_non_null(strstr(msg, "params_bad.h5.params.json"));
    if (!strstr(msg, needle1) || (needle2 && !strstr(msg, needle2)))
        fail_msg("message \"%s\" lacks \"%s\" / \"%s\"", msg, needle1, needle2 ? needle2 : "");
    struct stat sb;
    assert_int_not_equal(stat(out, &sb), 0);    /* no results file */
    assert_int_not_equal(stat(rundir, &sb), 0); /* no scratch directory */
}

static void test_bad_parameters(void **st)
{
    (void)st;
    refused("{\"particle\": {\"binder\": {\"kn\": -1e6}}}", 0, "particle.binder.kn",
            "negative stiffness");
    refused("{\"bond\": {\"binder\": {\"E_b\": -10e9}}}", 0, "bond.binder.E_b", "rheological");
    refused("{\"bond\": {\"itz\": {\"delta_n\": 0}}}", 0, "bond.itz.delta_n", "rheological");
    /* compression fatigue keys: range of the table and the law's own check name the law */
    refused("{\"bond\": {\"binder\": {\"law\": \"rheological_compression\", \"delta_c\": 0}}}", 0,
            "bond.binder.delta_c", "rheological_compression");
    refused("{\"bond\": {\"itz\": {\"ratio_sigma_cfat\": 250}}}", 0, "bond.itz.ratio_sigma_cfat",
            "rheological_compression");
    refused("{\"bond\": {\"binder\": {\"law\": \"rheological_compression\", \"sigma_max\": "
            "\"inf\"}}}",
            0, "bond.binder.sigma_max", "rheological_compression");
    refused("{\"bond\": {\"binder\": {\"delta_s\": -1}}}", 0, "delta_s", NULL);
    refused("{\"bond\": {\"binder\": {\"sigma_yield\": -2e9}}}", 0, "sigma_yield", NULL);
    refused("{\"model\": {\"softening\": \"ratchet\"}}", 0, "model.softening", "\"persistent\"");
    refused("{\"model\": {\"shrink\": \"keep\"}}", 0, "model.shrink", "\"keep_force\"");
    refused("{\"model\": {\"damage_base\": \"init\"}}", 0, "model.damage_base", "\"initial\"");
    refused("{\"model\": {\"events\": \"once\"}}", 0, "model.events", "\"once_per_cycle\"");
    refused("{\"model\": {\"rearm\": 1.5}}", 0, "model.rearm", NULL);
    refused("{\"model\": {\"stress_scale\": 0}}", 0, "model.stress_scale", NULL);
    refused("{\"model\": {\"name\": \"rybczynski\"}}", 0, "model.name", "\"rybczynski2021\"");
    refused("{\"fatigue\": {\"reference_strength\": \"own\"}}", 1, "fatigue.reference_strength",
            "\"static\"");
    refused("{\"deterministic\": true, \"gpu_forces\": \"atomic\"}", 0, "\"deterministic\" = true",
            "gpu_forces \"gather\"");
    refused("{\"fatigue\": {\"control\": \"musen\", \"reference_strength_pa\": 1e8}}", 1,
            "fatigue.control", "\"reversal\"");
    refused("{\"bond\": {\"binder\": {\"law\": \"plastic\"}}}", 0, "bond.binder.law",
            "elastic, rheological");
    refused("{\"dt\": 1e-6}", 0, "\"dt\"", "critical");
    refused("{\"dtt\": 1e-9}", 0, "unknown key \"dtt\"", NULL);
    refused("{\"static\": {\"platen_speed\": -1}}", 0, "static.platen_speed", NULL);
    refused("{}", 1, "reference_strength_pa", NULL);
    refused("{\"fatigue\": {\"s_lower\": 0.9, \"s_upper\": 0.8, \"reference_strength_pa\": 1e8}}",
            1, "fatigue.s_lower", NULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_bad_parameters)};
    return cmocka_run_group_tests(tests, setup, NULL);
}
