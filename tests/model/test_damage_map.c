/* damage-map: clamp, per-bond assignment from the binder property field, affine fit. */
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/model.h"

#include <math.h>
#include <string.h>

static void test_eval_clamp(void **st)
{
    (void)st;
    uhpc_damage_mapping m;
    uhpc_damage_mapping_default(&m);
    m.delta0 = 4;
    m.k = 20;
    m.x_ref = 0.1;
    m.delta_min = 1;
    m.delta_max = 8;
    assert_true(fabs(uhpc_damage_mapping_eval(&m, 0.15, 0) - 5.0) < 1e-12);
    assert_true(uhpc_damage_mapping_eval(&m, 1.0, 0) == 8.0);
    assert_true(uhpc_damage_mapping_eval(&m, 0.0, 0) == 2.0);
    assert_true(uhpc_damage_mapping_eval(&m, -1.0, 0) == 1.0);
    m.delta0_s = 6;
    assert_true(fabs(uhpc_damage_mapping_eval(&m, 0.1, 1) - 6.0) < 1e-12);
}

/* Hand-built scene: particles 0,1 binder (x = 0.1, 0.3), 2 aggregate, 3 binder without field.
 * bonds: 0-1 binder, 1-2 ITZ, 2-3 ITZ, and one aggregate bond 2-2' (particle 4 aggregate). */
static void test_apply(void **st)
{
    (void)st;
    uhpc_scene s;
    assert_int_equal(uhpc_scene_alloc(&s, 5, 4), 0);
    for (int i = 0; i < 5; i++) {
        s.radius[i] = 1e-4;
        s.pos[3 * i] = 2e-4 * i;
    }
    s.z_top = 1e-3;
    s.phase[2] = s.phase[4] = UHPC_PHASE_AGGREGATE;
    s.clinker[0] = 0.1;
    s.clinker[1] = 0.3;
    int bi[4] = {0, 1, 2, 2}, bj[4] = {1, 2, 3, 4}, bt[4] = {0, 1, 1, 2};
    for (int b = 0; b < 4; b++) {
        s.bi[b] = bi[b];
        s.bj[b] = bj[b];
        s.btype[b] = (uint8_t)bt[b];
        s.d_init[b] = s.L_init[b] = 2e-4;
        s.delta_n[b] = s.delta_s[b] = 3;
    }
    uhpc_damage_mapping m;
    uhpc_damage_mapping_default(&m);
    m.delta0 = 3;
    m.k = 10;
    m.x_ref = 0.2;
    uhpc_damage_map_stats ds;
    uhpc_error_clear();
    /* particle 3 has no field and no global ratio: refused */
    assert_int_equal(uhpc_damage_map_apply(&s, &m, NAN, &ds), -1);
    uhpc_error_clear();
    assert_int_equal(uhpc_damage_map_apply(&s, &m, 0.4, &ds), 0);
    assert_true(fabs(s.delta_n[0] - 3.0) < 1e-12); /* mean x 0.2 -> 3 */
    assert_true(fabs(s.delta_n[1] - 4.0) < 1e-12); /* binder end x 0.3 -> 4 */
    assert_true(fabs(s.delta_n[2] - 5.0) < 1e-12); /* global 0.4 -> 5 */
    assert_true(s.delta_n[3] == 3.0);              /* aggregate bond untouched */
    assert_int_equal(ds.bonds_set[UHPC_BOND_BINDER], 1);
    assert_int_equal(ds.bonds_set[UHPC_BOND_ITZ], 2);
    assert_int_equal(ds.particles_without_field, 1);
    uhpc_scene_free(&s);
}

static void test_fit_and_file(void **st)
{
    (void)st;
    double x[5] = {0.05, 0.1, 0.15, 0.2, 0.3}, d[5];
    for (int i = 0; i < 5; i++)
        d[i] = 2.0 + 15.0 * x[i]; /* known affine mapping */
    uhpc_damage_mapping m;
    uhpc_damage_mapping_default(&m);
    uhpc_error_clear();
    assert_int_equal(uhpc_damage_mapping_fit(x, d, NULL, 5, &m), 0);
    assert_true(fabs(m.k - 15.0) < 1e-9);
    assert_true(fabs(uhpc_damage_mapping_eval(&m, 0.25, 0) - (2.0 + 15.0 * 0.25)) < 1e-9);
    assert_int_equal(uhpc_damage_mapping_fit(x, d, NULL, 1, &m), -1);
    uhpc_error_clear();
    char p[512];
    tu_path(p, sizeof p, "mapping.json");
    assert_int_equal(uhpc_damage_mapping_save(p, &m), 0);
    uhpc_damage_mapping r;
    assert_int_equal(uhpc_damage_mapping_load(p, &r), 0);
    assert_true(fabs(r.k - m.k) < 1e-9 && fabs(r.delta0 - m.delta0) < 1e-9);
    FILE *f = fopen(p, "w");
    fputs("{\"delta0\": 3, \"k\": -2}", f); /* decreasing: violates Section 6 monotonicity */
    fclose(f);
    assert_int_equal(uhpc_damage_mapping_load(p, &r), -1);
    assert_int_equal(uhpc_error_code(), UHPC_ERANGE);
    assert_non_null(strstr(uhpc_error_message(), "\"k\""));
    uhpc_error_clear();
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_eval_clamp),
                                       cmocka_unit_test(test_apply),
                                       cmocka_unit_test(test_fit_and_file)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
