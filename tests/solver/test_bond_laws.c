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
    uhpc_bond_state_init(s, d, p->sigma_yield);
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
               {"sigma_yield", &m.sigma_yield, -2e9},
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

/* ---- rheological_compression (not in the paper): compression fatigue on top of the paper's law */

static uhpc_bond_material binder_cfat(double ratio, double delta_c)
{
    uhpc_bond_material m = binder();
    snprintf(m.law, sizeof m.law, "rheological_compression");
    m.ratio_sigma_cfat = ratio;
    m.delta_c = delta_c;
    return m;
}

/* Cycling sigma between -1.3 and -0.4 sigma_c,fat (straddling it) crosses the level on each
 * unloading: d_k = d0 (1 - 10^-delta_c)^k exactly, moments scaled by f^4, one event per cycle
 * and none while loading; a peak that stays below the level gives no event. */
static void test_compression_fatigue_cycles(void **st)
{
    (void)st;
    uhpc_bond_material m = binder_cfat(0.5, 1.5);
    assert_int_equal(uhpc_bond_material_check(&m, "p.json", "bond.binder"), 0);
    uhpc_bond_params p = params(&m);
    assert_int_equal(p.law, UHPC_BOND_LAW_RHEOLOGICAL_COMPRESSION);
    double sc = 0.5 * m.sigma_max, E = p.E, dc = 1.5, f = 1 - pow(10, -dc), d0 = 0.48e-3;
    assert_true(p.sigma_cfat == sc);
    uhpc_bond_state s;
    fresh(&s, &p, d0);
    s.Mt = 2e-3;
    uhpc_bond_kin k;
    memset(&k, 0, sizeof k);
    k.deps_n = -0.4 * sc / E;
    assert_int_equal(uhpc_bond_law_step(&p, 3, 3, &k, &s), 0);
    int ncyc = 9, nsub = 37, events = 0; /* 37: no step lands exactly on the level */
    double h = 0.9 * sc / E / nsub;
    for (int c = 0; c < ncyc; c++)
        for (int dir = -1; dir <= 1; dir += 2) /* load (more compression), then unload */
            for (int i = 0; i < nsub; i++) {
                double before = s.sigma, dbefore = s.d;
                k.deps_n = dir * h;
                int ev = uhpc_bond_law_step(&p, 3, 3, &k, &s);
                int crossing = -before > sc && -s.sigma < sc;
                assert_int_equal(!!(ev & UHPC_EV_FATIGUE_C), crossing);
                assert_int_equal(ev & (UHPC_EV_FATIGUE_N | UHPC_EV_FATIGUE_S | UHPC_EV_BROKE), 0);
                if (crossing) {
                    assert_int_equal(dir, 1);
                    events++;
                    assert_true(fabs(s.d - dbefore * f) <= 1e-15 * d0);
                } else {
                    assert_true(s.d == dbefore);
                }
            }
    assert_int_equal(events, ncyc);
    assert_int_equal(s.n_fat_n, ncyc); /* the normal-direction counter */
    assert_int_equal(s.n_fat_s, 0);
    assert_true(fabs(s.d - d0 * pow(f, ncyc)) < 1e-12 * d0);
    assert_true(fabs(s.Mt - 2e-3 * pow(f, 4 * ncyc)) < 1e-14);
    /* peak just below the level: cycling between -0.99 and -0.1 sigma_c,fat does nothing */
    fresh(&s, &p, d0);
    k.deps_n = -0.1 * sc / E;
    uhpc_bond_law_step(&p, 3, 3, &k, &s);
    for (int c = 0; c < ncyc; c++)
        for (int dir = -1; dir <= 1; dir += 2)
            for (int i = 0; i < nsub; i++) {
                k.deps_n = dir * 0.89 * sc / E / nsub;
                assert_int_equal(uhpc_bond_law_step(&p, 3, 3, &k, &s), 0);
            }
    assert_true(s.sigma < 0 && -s.sigma < sc);
    assert_true(s.d == d0);
    assert_int_equal(s.n_fat_n, 0);
    /* one unloading step from beyond the level straight into tension is one event */
    fresh(&s, &p, d0);
    k.deps_n = -1.2 * sc / E;
    uhpc_bond_law_step(&p, 3, 3, &k, &s);
    k.deps_n = 1.25 * sc / E;
    int ev = uhpc_bond_law_step(&p, 3, 3, &k, &s);
    assert_true(ev & UHPC_EV_FATIGUE_C);
    assert_true(fabs(s.d - d0 * f) <= 1e-15 * d0);
}

/* One step of reproducible random increments (xorshift *x): mean-reverting walks around the
 * state of a (stationary sd ~35 MPa in sigma, ~0.2 GPa in |tau| with the walks' materials) so
 * that sigma visits tension (fatigue level 67 MPa, yield 84 MPa) and compression. */
static void random_kin(unsigned long long *x, const uhpc_bond_state *a, const uhpc_bond_params *p,
                       uhpc_bond_kin *k)
{
    double u[6];
    for (int q = 0; q < 6; q++) {
        *x ^= *x << 13, *x ^= *x >> 7, *x ^= *x << 17;
        u[q] = (double)(*x >> 11) / 9007199254740992.0 - 0.5;
    }
    memset(k, 0, sizeof *k);
    k->n = v3_make(0, 0, 1);
    k->deps_n = 2.4e-3 * u[0] - 0.02 * a->sigma / p->E;
    k->dgam = v3_make(3.3e-2 * u[1] + 0.02 * a->tau[0] / p->G,
                      3.3e-2 * u[2] + 0.02 * a->tau[1] / p->G, 0);
    k->dkap_t = v3_make(1e-2 * u[3], 1e-2 * u[4], 0);
    k->dkap_n = 1e-2 * u[5];
}

/* Away from the compressive level the law is the paper's rheological law: on random increments
 * (tension with softening and tensile fatigue events, shear fatigue, bending, compression below
 * the level) every state field equals uhpc_bond_rheological_step's, step by step; with a level
 * inside the range the two agree up to the first compression event and differ from it on. */
static void test_compression_law_equals_rheological(void **st)
{
    (void)st;
    for (int pass = 0; pass < 2; pass++) {
        uhpc_bond_material mr = binder();
        mr.sigma_max = 0.3e9;
        mr.tau_max = 1e9;
        mr.ratio_tau_fat = 0.5;
        uhpc_bond_material mc = mr;
        snprintf(mc.law, sizeof mc.law, "rheological_compression");
        mc.ratio_sigma_cfat = pass == 0 ? 100 : 0.2; /* 30 GPa: never reached; 60 MPa: reached */
        mc.delta_c = 2;
        uhpc_bond_params pr = params(&mr), pc = params(&mc);
        uhpc_bond_state a, b;
        memset(&a, 0, sizeof a);
        memset(&b, 0, sizeof b);
        fresh(&a, &pr, 0.48e-3);
        fresh(&b, &pc, 0.48e-3);
        unsigned long long x = 88172645463325252ULL; /* xorshift: reproducible increments */
        int steps = 0, first_c = -1, nfn = 0, nfs = 0, nyield = 0;
        double smin = 0;
        for (int i = 0; i < 20000 && !(a.flags & UHPC_BF_BROKEN); i++) {
            uhpc_bond_kin k;
            random_kin(&x, &a, &pr, &k);
            int er = uhpc_bond_rheological_step(&pr, 2, 2.5, &k, &a);
            int ec = uhpc_bond_law_step(&pc, 2, 2.5, &k, &b);
            nfn += !!(er & UHPC_EV_FATIGUE_N);
            nfs += !!(er & UHPC_EV_FATIGUE_S);
            nyield += !!(er & UHPC_EV_YIELD);
            smin = fmin(smin, a.sigma);
            if (first_c < 0 && (ec & UHPC_EV_FATIGUE_C))
                first_c = i;
            if (first_c < 0) {
                assert_int_equal(er, ec);
                assert_memory_equal(&a, &b, sizeof a);
            }
            steps++;
        }
        /* the walk exercised tensile and shear fatigue, softening and compression */
        if (steps <= 1000 || nfn < 3 || nfs < 3 || nyield != 1 || !(smin < -50e6))
            fail_msg("pass %d: %d steps, fatigue %d normal %d shear, %d yield, sigma >= %g, break "
                     "mode %d",
                     pass, steps, nfn, nfs, nyield, smin, a.break_mode);
        if (pass == 0) {
            assert_int_equal(first_c, -1);
        } else {
            assert_true(first_c > 0);
            assert_true(b.d < a.d || (a.flags & UHPC_BF_BROKEN) != (b.flags & UHPC_BF_BROKEN));
        }
    }
}

static void test_compression_parameter_checks(void **st)
{
    (void)st;
    uhpc_bond_material m = binder_cfat(1.0, 2.0);
    assert_int_equal(uhpc_bond_material_check(&m, "p.json", "bond.itz"), 0);
    struct {
        const char *key;
        double *field;
        double value;
    } bad[] = {{"ratio_sigma_cfat", &m.ratio_sigma_cfat, 0},
               {"ratio_sigma_cfat", &m.ratio_sigma_cfat, 101},
               {"delta_c", &m.delta_c, 0},
               {"delta_c", &m.delta_c, INFINITY},
               {"sigma_max", &m.sigma_max, INFINITY},
               {"delta_n", &m.delta_n, -1}}; /* the rheological checks apply too */
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        uhpc_bond_material keep = m;
        *bad[i].field = bad[i].value;
        uhpc_error_clear();
        assert_int_equal(uhpc_bond_material_check(&m, "p.json", "bond.itz"), -1);
        const char *msg = uhpc_error_message();
        if (!strstr(msg, "\"rheological_compression\"") || !strstr(msg, bad[i].key) ||
            !strstr(msg, "bond.itz"))
            fail_msg("message \"%s\" lacks the law or the key %s", msg, bad[i].key);
        assert_int_equal(uhpc_status_exit_code(uhpc_error_code()), 2);
        m = keep;
    }
    /* the same values are fine for the paper's law, which does not use them */
    m.ratio_sigma_cfat = 0;
    m.delta_c = 0;
    snprintf(m.law, sizeof m.law, "rheological");
    assert_int_equal(uhpc_bond_material_check(&m, "p.json", "bond.itz"), 0);
    assert_non_null(uhpc_bond_law_find("rheological_compression"));
    assert_int_equal(uhpc_bond_law_find("rheological_compression")->id,
                     UHPC_BOND_LAW_RHEOLOGICAL_COMPRESSION);
}

/* uhpc_bond_needs_delta is a necessary condition: on a random walk with tensile and shear
 * fatigue events, a bond given NaN for every factor the helper says the step cannot use ends
 * every step with the same bits as one given the real factors (a NaN that reached Eq. 7 or 10
 * would poison the diameter). */
static void test_needs_delta(void **st)
{
    (void)st;
    for (int law = 0; law < 2; law++) {
        uhpc_bond_material m = binder();
        m.sigma_max = 0.3e9;
        m.tau_max = 1e9;
        m.ratio_tau_fat = 0.5;
        if (law) {
            snprintf(m.law, sizeof m.law, "rheological_compression");
            m.ratio_sigma_cfat = 0.2;
            m.delta_c = 2;
        }
        uhpc_bond_params p = params(&m);
        uhpc_bond_state a, b;
        memset(&a, 0, sizeof a);
        memset(&b, 0, sizeof b);
        fresh(&a, &p, 0.48e-3);
        fresh(&b, &p, 0.48e-3);
        unsigned long long x = 2463534242ULL;
        int nfn = 0, nfs = 0, skipped_n = 0, skipped_s = 0;
        for (int i = 0; i < 20000 && !(a.flags & UHPC_BF_BROKEN); i++) {
            uhpc_bond_kin k;
            random_kin(&x, &a, &p, &k);
            int need = uhpc_bond_needs_delta(&p, &b);
            skipped_n += !(need & 1), skipped_s += !(need & 2);
            int ea = uhpc_bond_law_step(&p, 2, 2.5, &k, &a);
            int eb = uhpc_bond_law_step(&p, need & 1 ? 2 : NAN, need & 2 ? 2.5 : NAN, &k, &b);
            nfn += !!(ea & UHPC_EV_FATIGUE_N), nfs += !!(ea & UHPC_EV_FATIGUE_S);
            assert_int_equal(ea, eb);
            assert_memory_equal(&a, &b, sizeof a);
        }
        /* the walk had events of both kinds and steps where each factor was not read */
        if (nfn < 3 || nfs < 3 || skipped_n < 100 || skipped_s < 100)
            fail_msg("law %d: %d normal, %d shear events; factors skipped %d / %d steps", law, nfn,
                     nfs, skipped_n, skipped_s);
    }
}

/* v3_sincos (laws/vec3.h): the small-angle polynomials agree with libm's sin and cos to 1 ulp
 * over the range they serve (|phi| < 2^-10, log-spaced down to 1e-300 and both signs, and at
 * the switch itself), and larger angles are libm's own values. */
static void test_sincos_small_angles(void **st)
{
    (void)st;
    int n = 0;
    for (double a = 1e-300; a < 0x1p-10; a *= 1.0137) {
        for (int sg = -1; sg <= 1; sg += 2) {
            double phi = sg * a, s, c;
            v3_sincos(phi, &s, &c);
            assert_true(fabs(s - sin(phi)) <= nextafter(fabs(sin(phi)), INFINITY) - fabs(sin(phi)));
            assert_true(fabs(c - cos(phi)) <= 1.0 - nextafter(1.0, 0.0));
            n++;
        }
    }
    assert_true(n > 80000);
    double phi = nextafter(0x1p-10, 0.0), s, c;
    v3_sincos(phi, &s, &c);
    assert_true(fabs(s - sin(phi)) <= 2.2e-16 * phi && fabs(c - cos(phi)) <= 1.2e-16);
    for (phi = 0x1p-10; phi < 7; phi *= 1.7) {
        v3_sincos(phi, &s, &c);
        assert_true(s == sin(phi) && c == cos(phi));
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_tension_branches),
                                       cmocka_unit_test(test_unload_reload_compression),
                                       cmocka_unit_test(test_fatigue_normal),
                                       cmocka_unit_test(test_fatigue_shear),
                                       cmocka_unit_test(test_bending_breakage),
                                       cmocka_unit_test(test_objectivity_and_balance),
                                       cmocka_unit_test(test_parameter_checks),
                                       cmocka_unit_test(test_compression_fatigue_cycles),
                                       cmocka_unit_test(test_compression_law_equals_rheological),
                                       cmocka_unit_test(test_compression_parameter_checks),
                                       cmocka_unit_test(test_needs_delta),
                                       cmocka_unit_test(test_sincos_small_angles)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
