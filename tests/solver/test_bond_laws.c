/* Bond laws against closed forms (paper Eqs. 2-12, Figure 7). The law functions are driven
 * with prescribed kinematic increments, so every expected value is an exact formula. */
#include "test_util.h"

#include "bond_registry.h"
#include "laws/bond_dispatch.h"
#include "uhpc/core.h"
#include "uhpc/scene.h"

#include <math.h>
#include <string.h>

static uhpc_bond_material binder(void)
{
    uhpc_scene s;
    memset(&s, 0, sizeof s);
    uhpc_scene_default_materials(&s);
    return s.bmat[UHPC_BOND_BINDER]; /* Table 4 */
}

static uhpc_bond_params params(const uhpc_bond_material *m)
{
    uhpc_bond_params p;
    assert_int_equal(uhpc_bond_params_make(m, 1, &p), 0);
    return p;
}

static void fresh(uhpc_bond_state *s, const uhpc_bond_params *p, double d)
{
    uhpc_bond_state_init(s, d, v3_make(0, 0, 1), p->sigma_yield);
}

/* Figure 7b / Eq. 4: monotonic pull follows E eps up to eps_y, then sigma_y - alpha E (eps -
 * eps_y); the cap reaches 0 at eps_y + sigma_y / (alpha E) and the bond breaks there. */
static void test_tension_branches(void **st)
{
    (void)st;
    uhpc_bond_material m = binder();
    uhpc_bond_params p = params(&m);
    uhpc_bond_state s;
    fresh(&s, &p, 0.48e-3);
    double E = p.E, sy = p.sigma_yield, a = p.alpha, ey = sy / E;
    double e0 = ey + sy / (a * E);
    double h = ey / 997.0; /* not a divisor of eps_y: the crossing step is checked too */
    uhpc_bond_kin k;
    memset(&k, 0, sizeof k);
    k.n = v3_make(0, 0, 1);
    k.deps_n = h;
    int broke_at = -1, yielded_at = -1;
    for (int i = 1; i < 100000; i++) {
        int ev = uhpc_bond_rheological_step(&p, 3, 3, &k, &s);
        double eps = i * h;
        if (ev & UHPC_EV_YIELD)
            yielded_at = i;
        if (ev & UHPC_EV_BROKE) {
            broke_at = i;
            assert_int_equal(s.break_mode, UHPC_BREAK_SOFTENED);
            /* first step at or beyond eps_0 */
            assert_true(eps >= e0 - 1e-12 * e0 && (i - 1) * h < e0);
            break;
        }
        double expect = eps <= ey ? E * eps : sy - a * E * (eps - ey);
        assert_true(fabs(s.sigma - expect) <= 1e-9 * sy);
        assert_true(s.d == 0.48e-3); /* softening is not fatigue: no diameter change */
    }
    assert_true(broke_at > 0);
    assert_int_equal(yielded_at, (int)floor(ey / h) + 1);
}

/* Unloading from the softening branch is elastic, reloading returns to the cap, further
 * loading softens on from there; compression is elastic without limit and never damages. */
static void test_unload_reload_compression(void **st)
{
    (void)st;
    uhpc_bond_material m = binder();
    uhpc_bond_params p = params(&m);
    uhpc_bond_state s;
    fresh(&s, &p, 0.48e-3);
    double E = p.E, sy = p.sigma_yield, a = p.alpha, ey = sy / E;
    uhpc_bond_kin k;
    memset(&k, 0, sizeof k);
    /* one big step to eps_y, then into softening until the cap is 0.5 sigma_y */
    k.deps_n = ey;
    uhpc_bond_rheological_step(&p, 3, 3, &k, &s);
    assert_true(fabs(s.sigma - sy) < 1e-9 * sy);
    k.deps_n = 0.5 * sy / (a * E);
    uhpc_bond_rheological_step(&p, 3, 3, &k, &s);
    assert_true(fabs(s.cap - 0.5 * sy) < 1e-9 * sy);
    assert_true(fabs(s.sigma - 0.5 * sy) < 1e-9 * sy);
    /* elastic unloading by 0.3 sigma_y / E */
    k.deps_n = -0.3 * sy / E;
    uhpc_bond_rheological_step(&p, 3, 3, &k, &s);
    assert_true(fabs(s.sigma - 0.2 * sy) < 1e-9 * sy);
    assert_true(fabs(s.cap - 0.5 * sy) < 1e-9 * sy);
    /* reload elastically to the cap */
    k.deps_n = 0.3 * sy / E;
    uhpc_bond_rheological_step(&p, 3, 3, &k, &s);
    assert_true(fabs(s.sigma - 0.5 * sy) < 1e-9 * sy);
    /* further tension softens from the cap: 0.1 sigma_y / (alpha E) more lowers it by 0.1 */
    k.deps_n = 0.1 * sy / (a * E);
    uhpc_bond_rheological_step(&p, 3, 3, &k, &s);
    assert_true(fabs(s.sigma - 0.4 * sy) < 1e-9 * sy);
    /* compression far beyond the tensile strength: elastic, no damage */
    fresh(&s, &p, 0.48e-3);
    k.deps_n = -1e-3;
    for (int i = 1; i <= 2000; i++) {
        int ev = uhpc_bond_rheological_step(&p, 3, 3, &k, &s);
        assert_int_equal(ev, 0);
        assert_true(fabs(s.sigma - E * (-1e-3 * i)) <= 1e-9 * E * 1e-3 * i);
    }
    assert_true(s.sigma < -10 * p.sigma_max);
    assert_true(s.d == 0.48e-3);
    assert_int_equal(s.flags & UHPC_BF_BROKEN, 0);
}

/* Eqs. 5-7: cycling sigma between 0.5 and 0.9 sigma_y crosses sigma_fat = 0.8 sigma_y downward
 * once per cycle: d shrinks by (1 - 10^-delta_n) each time, compounding, and the moments scale
 * by f^4. Cycling in compression never shrinks the bond. */
static void test_fatigue_normal(void **st)
{
    (void)st;
    uhpc_bond_material m = binder();
    uhpc_bond_params p = params(&m);
    uhpc_bond_state s;
    double d0 = 0.48e-3, dn = 2.0, f = 1 - pow(10, -dn);
    fresh(&s, &p, d0);
    s.Mb[0] = 1e-3;
    double E = p.E, sy = p.sigma_yield;
    uhpc_bond_kin k;
    memset(&k, 0, sizeof k);
    k.deps_n = 0.5 * sy / E;
    uhpc_bond_rheological_step(&p, dn, 3, &k, &s);
    int ncyc = 12, nsub = 37, events = 0; /* 37: no step lands exactly on sigma_fat */
    double h = 0.4 * sy / E / nsub;
    for (int c = 0; c < ncyc; c++) {
        for (int dir = 1; dir >= -1; dir -= 2)
            for (int i = 0; i < nsub; i++) {
                double before = s.sigma, dbefore = s.d;
                k.deps_n = dir * h;
                int ev = uhpc_bond_rheological_step(&p, dn, 3, &k, &s);
                int crossing = before > p.sigma_fat && s.sigma < p.sigma_fat;
                assert_int_equal(!!(ev & UHPC_EV_FATIGUE_N), crossing);
                if (crossing) {
                    events++;
                    assert_true(fabs(s.d - dbefore * f) <= 1e-15 * d0);
                } else {
                    assert_true(s.d == dbefore);
                }
            }
    }
    assert_int_equal(events, ncyc);
    assert_int_equal(s.n_fat_n, ncyc);
    assert_true(fabs(s.d - d0 * pow(f, ncyc)) < 1e-12 * d0);
    /* d shrank, stress state kept, stored moment scaled with the 4th power */
    assert_true(fabs(s.Mb[0] - 1e-3 * pow(f, 4 * ncyc)) < 1e-12);
    /* compression cycles between -0.9 and -0.1 sigma_y: nothing happens */
    fresh(&s, &p, d0);
    for (int c = 0; c < ncyc; c++)
        for (int dir = -1; dir <= 1; dir += 2)
            for (int i = 0; i < nsub; i++) {
                k.deps_n = dir * 0.9 * sy / E / nsub;
                assert_int_equal(uhpc_bond_rheological_step(&p, dn, 3, &k, &s), 0);
            }
    assert_true(s.d == d0);
    assert_int_equal(s.n_fat_n, 0);
    /* a down-crossing that starts above the yield limit is plasticity, not fatigue (Eq. 5) */
    fresh(&s, &p, d0);
    k.deps_n = 2 * sy / E; /* onto the softening branch: sigma = cap < sigma_y */
    uhpc_bond_rheological_step(&p, dn, 3, &k, &s);
    assert_true(s.sigma < sy);
}

/* Eqs. 8-10: the same in shear with |tau| against tau_fat = ratio_tau_fat * tau_max. */
static void test_fatigue_shear(void **st)
{
    (void)st;
    uhpc_bond_material m = binder();
    uhpc_bond_params p = params(&m);
    uhpc_bond_state s;
    double d0 = 0.48e-3, ds = 1.5, f = 1 - pow(10, -ds);
    fresh(&s, &p, d0);
    double G = p.G, tm = p.tau_max;
    uhpc_bond_kin k;
    memset(&k, 0, sizeof k);
    k.n = v3_make(0, 0, 1);
    /* tau = -G gamma along x: drive gamma to -0.5 tau_max / G (tau = +0.5 tau_max) */
    k.dgam = v3_make(-0.5 * tm / G, 0, 0);
    uhpc_bond_rheological_step(&p, 3, ds, &k, &s);
    int ncyc = 7, nsub = 25, events = 0;
    for (int c = 0; c < ncyc; c++)
        for (int dir = 1; dir >= -1; dir -= 2)
            for (int i = 0; i < nsub; i++) {
                double before = fabs(s.tau[0]);
                k.dgam = v3_make(-dir * 0.4 * tm / G / nsub, 0, 0);
                int ev = uhpc_bond_rheological_step(&p, 3, ds, &k, &s);
                int crossing = before > p.tau_fat && fabs(s.tau[0]) < p.tau_fat;
                assert_int_equal(!!(ev & UHPC_EV_FATIGUE_S), crossing);
                assert_int_equal(ev & UHPC_EV_FATIGUE_N, 0);
                events += crossing;
            }
    assert_int_equal(events, ncyc);
    assert_int_equal(s.n_fat_s, ncyc);
    assert_true(fabs(s.d - d0 * pow(f, ncyc)) < 1e-12 * d0);
    assert_int_equal(s.flags & UHPC_BF_BROKEN, 0);
}

/* Eq. 12 through the full evaluator: particle j spins about x at w, i is fixed, the bond (axis z)
 * bends with dM_b = -E_b I w dt / L per step; it breaks at the first step where
 * sigma + |M_b| d / (2 I) > sigma_max, i.e. k* = floor((sigma_max - sigma0) 2 L / (E d w dt)) + 1.
 */
static void run_bending(double sigma0, double dfac)
{
    uhpc_bond_material m = binder();
    uhpc_bond_params p = params(&m);
    double R = 0.24e-3, L = 2 * R, d = dfac * 2 * R, w = 50.0, dt = 1e-8;
    uhpc_bond_state s;
    fresh(&s, &p, d);
    s.sigma = sigma0;
    long long expect = (long long)floor((p.sigma_max - sigma0) * 2 * L / (p.E * d * w * dt)) + 1;
    uhpc_v3 xi = v3_make(0, 0, 0), xj = v3_make(0, 0, L), zero = v3_zero();
    uhpc_v3 fi, ti, tj;
    double e;
    long long broke = -1;
    for (long long k = 1; k < 10 * expect; k++) {
        int ev = uhpc_bond_evaluate(&p, 3, 3, L, xi, xj, zero, zero, zero, v3_make(w, 0, 0), R, R,
                                    dt, &s, &fi, &ti, &tj, &e);
        if (ev & UHPC_EV_BROKE) {
            broke = k;
            break;
        }
        /* moment on j opposes its rotation and grows linearly */
        assert_true(fabs(s.Mb[0] + p.E * uhpc_bond_I(d) * w * dt / L * k) <
                    1e-9 * p.E * uhpc_bond_I(d) * w * dt / L * k);
    }
    assert_int_equal(s.break_mode, UHPC_BREAK_NORMAL);
    assert_true(llabs(broke - expect) <= 1);
    /* a broken bond transmits nothing */
    uhpc_bond_evaluate(&p, 3, 3, L, xi, xj, zero, zero, zero, v3_make(w, 0, 0), R, R, dt, &s, &fi,
                       &ti, &tj, &e);
    assert_true(v3_norm(fi) == 0 && v3_norm(tj) == 0 && e == 0);
}

static void test_bending_breakage(void **st)
{
    (void)st;
    run_bending(0, 1.0);
    run_bending(0, 0.5);    /* current diameter in Eq. 12 */
    run_bending(50e6, 1.0); /* a tensile pre-stress breaks earlier */
}

/* Rigid rotation of a pre-sheared bonded pair: the stored shear rotates with the bond (no
 * spurious change of magnitude, stays tangential). */
static void test_objectivity_and_balance(void **st)
{
    (void)st;
    uhpc_bond_material m = binder();
    uhpc_bond_params p = params(&m);
    double R = 0.24e-3, L = 2 * R, w = 1000.0, dt = 1e-7;
    uhpc_bond_state s;
    fresh(&s, &p, 2 * R);
    s.tau[0] = 1e6;
    s.sigma = 2e6;
    int n = 5000;
    for (int k = 1; k <= n; k++) {
        double th = w * dt * k, th0 = w * dt * (k - 1);
        /* pair rotating about y through the origin (centre of i); mid-step (chord) velocities
         * as velocity Verlet has them: x_k = x_(k-1) + v dt */
        uhpc_v3 xj = v3_make(L * sin(th), 0, L * cos(th));
        uhpc_v3 vj = v3_scale(v3_sub(xj, v3_make(L * sin(th0), 0, L * cos(th0))), 1.0 / dt);
        uhpc_v3 wv = v3_make(0, w, 0), fi, ti, tj;
        double e;
        uhpc_bond_evaluate(&p, 3, 3, L, v3_zero(), xj, v3_zero(), vj, wv, wv, R, R, dt, &s, &fi,
                           &ti, &tj, &e);
    }
    double th = w * dt * n;
    /* x rotated about y by th: (cos th, 0, -sin th) */
    assert_true(fabs(s.tau[0] - 1e6 * cos(th)) < 1e-6 * 1e6);
    assert_true(fabs(s.tau[2] + 1e6 * sin(th)) < 1e-6 * 1e6);
    double tn = s.tau[0] * sin(th) + s.tau[2] * cos(th);
    assert_true(fabs(tn) < 1e-9 * 1e6);
    assert_true(fabs(s.sigma - 2e6) < 1e-6 * 2e6);

    /* force and moment balance for an arbitrary state: f_i + f_j = 0 and
     * x_i x f_i + x_j x f_j + t_i + t_j = 0 */
    uhpc_bond_state q;
    fresh(&q, &p, 0.4e-3);
    q.sigma = 3e6;
    q.tau[0] = 1e6, q.tau[1] = -2e6, q.tau[2] = 0.5e6;
    q.Mt = 1e-4;
    q.Mb[0] = -2e-4, q.Mb[1] = 1e-4, q.Mb[2] = 3e-4;
    uhpc_v3 xi = v3_make(1e-3, 2e-3, -1e-3), xj = v3_make(1.3e-3, 2.2e-3, -0.7e-3);
    uhpc_bond_kin kk;
    uhpc_bond_kinematics(xi, xj, v3_zero(), v3_zero(), v3_zero(), v3_zero(), 0.2e-3, 0.3e-3, 4.7e-4,
                         dt, &q, &kk);
    uhpc_v3 fi, ti, tj;
    uhpc_bond_forces(&q, &kk, &fi, &ti, &tj);
    uhpc_v3 lsum = v3_add(v3_add(v3_cross(xi, fi), v3_cross(xj, v3_scale(fi, -1))), v3_add(ti, tj));
    assert_true(v3_norm(lsum) < 1e-12 * v3_norm(fi) * 1e-3);
}

static void test_parameter_checks(void **st)
{
    (void)st;
    uhpc_bond_material m = binder();
    assert_int_equal(uhpc_bond_material_check(&m, "p.json", "bond.binder"), 0);
    struct {
        const char *key;
        double *field;
        double value;
    } bad[] = {{"E_b", &m.E_b, -1e9},
               {"delta_n", &m.delta_n, 0},
               {"delta_s", &m.delta_s, -2},
               {"sigma_yield", &m.sigma_yield, 2e9},
               {"ratio_sigma_fat", &m.ratio_sigma_fat, 1.5},
               {"ratio_tau_fat", &m.ratio_tau_fat, 0}};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        uhpc_bond_material keep = m;
        *bad[i].field = bad[i].value;
        uhpc_error_clear();
        assert_int_equal(uhpc_bond_material_check(&m, "p.json", "bond.binder"), -1);
        const char *msg = uhpc_error_message();
        assert_non_null(strstr(msg, "rheological"));
        assert_non_null(strstr(msg, bad[i].key));
        assert_non_null(strstr(msg, "p.json"));
        assert_int_equal(uhpc_status_exit_code(uhpc_error_code()), 2);
        m = keep;
    }
    snprintf(m.law, sizeof m.law, "plastic");
    uhpc_error_clear();
    assert_int_equal(uhpc_bond_material_check(&m, "p.json", "bond.binder"), -1);
    assert_non_null(strstr(uhpc_error_message(), "elastic, rheological"));
    assert_non_null(uhpc_bond_law_find("elastic"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_tension_branches), cmocka_unit_test(test_unload_reload_compression),
        cmocka_unit_test(test_fatigue_normal),   cmocka_unit_test(test_fatigue_shear),
        cmocka_unit_test(test_bending_breakage), cmocka_unit_test(test_objectivity_and_balance),
        cmocka_unit_test(test_parameter_checks)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
