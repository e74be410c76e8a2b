/* The readings of the paper's bond law (docs/model.md, "Readings") against closed forms and
 * against an independent total-strain formulation: Eq. 4 after yield (cap, persistent,
 * plastic_strain), what a diameter reduction keeps (keep_stress, keep_force) and which
 * diameter Eqs. 7 and 10 multiply (current, initial). */
#include "test_util.h"

#include "bond_registry.h"
#include "laws/bond_dispatch.h"
#include "uhpc/core.h"
#include "uhpc/scene.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static uhpc_bond_params table4(int softening, int shrink, int damage_base)
{
    uhpc_scene s;
    memset(&s, 0, sizeof s);
    uhpc_scene_default_materials(&s);
    uhpc_bond_params p;
    assert_int_equal(uhpc_bond_params_make(&s.bmat[UHPC_BOND_BINDER], 1, &p), 0);
    p.softening = softening;
    p.shrink = shrink;
    p.damage_base = damage_base;
    return p;
}

static int pull(const uhpc_bond_params *p, uhpc_bond_state *s, double deps)
{
    uhpc_bond_kin k;
    memset(&k, 0, sizeof k);
    k.n = v3_make(0, 0, 1);
    k.deps_n = deps;
    return uhpc_bond_rheological_step(p, 3, 3, &k, s);
}

/* persistent: after the first yield every tensile increment of a bond in tension softens, so an
 * unload-reload cycle that the cap reading returns elastically to the cap ratchets down and the
 * bond breaks in the second cycle. */
static void test_persistent_softening(void **st)
{
    (void)st;
    uhpc_bond_params p = table4(UHPC_SOFTEN_PERSISTENT, 0, 0);
    double E = p.E, sy = p.sigma_yield, a = p.alpha, ey = sy / E;
    uhpc_bond_state s;
    uhpc_bond_state_init(&s, 0.48e-3, sy);
    pull(&p, &s, ey);
    assert_true(fabs(s.sigma - sy) < 1e-9 * sy);
    assert_int_equal(pull(&p, &s, 0.5 * sy / (a * E)) & UHPC_EV_YIELD, UHPC_EV_YIELD);
    assert_true(fabs(s.sigma - 0.5 * sy) < 1e-9 * sy);
    pull(&p, &s, -0.3 * sy / E); /* unloading is elastic */
    assert_true(fabs(s.sigma - 0.2 * sy) < 1e-9 * sy);
    pull(&p, &s, 0.3 * sy / E); /* reloading in tension softens: 0.2 - 0.3 alpha */
    assert_true(fabs(s.sigma - (0.2 - 0.3 * a) * sy) < 1e-9 * sy);
    assert_int_equal(s.flags & UHPC_BF_BROKEN, 0);
    pull(&p, &s, -0.3 * sy / E); /* into compression: elastic */
    assert_true(fabs(s.sigma - (-0.1 - 0.3 * a) * sy) < 1e-9 * sy);
    /* back into tension: the part above zero softens from zero, so nothing is left */
    int ev = pull(&p, &s, 0.3 * sy / E);
    assert_true(ev & UHPC_EV_BROKE);
    assert_int_equal(s.break_mode, UHPC_BREAK_SOFTENED);

    /* the same path under the cap reading returns to the cap and stays intact */
    uhpc_bond_params q = table4(UHPC_SOFTEN_CAP, 0, 0);
    uhpc_bond_state_init(&s, 0.48e-3, sy);
    pull(&q, &s, ey);
    pull(&q, &s, 0.5 * sy / (a * E));
    for (int c = 0; c < 3; c++) {
        pull(&q, &s, -0.3 * sy / E);
        pull(&q, &s, 0.3 * sy / E);
        assert_true(fabs(s.sigma - 0.5 * sy) < 1e-9 * sy);
    }
    assert_int_equal(s.flags & UHPC_BF_BROKEN, 0);
}

/* plastic_strain equals a total-strain law with a plastic strain eps_p (sigma = E (eps -
 * eps_p), limit sigma_y - alpha E eps_p, eps_p += (sigma - limit)(1 + alpha) / E when the
 * stress exceeds the limit) on a random tensile strain path. */
static void test_plastic_strain_equals_total_strain_law(void **st)
{
    (void)st;
    uhpc_bond_params p = table4(UHPC_SOFTEN_PLASTIC_STRAIN, 0, 0);
    p.break_at_zero_cap = 0;
    double E = p.E, sy = p.sigma_yield, a = p.alpha, ey = sy / E;
    uhpc_bond_state s;
    uhpc_bond_state_init(&s, 0.48e-3, sy);
    double eps = 0, eps_p = 0;
    srand(7);
    int plastic_steps = 0;
    for (int i = 0; i < 4000; i++) {
        /* drift upward with reversals of up to a quarter of the yield strain */
        double de = ey * (0.02 + 0.25 * ((double)rand() / RAND_MAX - 0.55));
        if (eps + de - eps_p < 0) /* the reference is the tensile branch only */
            de = -(eps - eps_p) * 0.5;
        eps += de;
        double sig = E * (eps - eps_p), lim = sy - eps_p * E * a;
        if (sig > lim) {
            eps_p += (sig - lim) * (1 + a) / E;
            sig = E * (eps - eps_p);
            plastic_steps++;
        }
        if (sig < 0 || sy - eps_p * E * a <= 0)
            break; /* softened out */
        pull(&p, &s, de);
        if (fabs(s.sigma - sig) > 1e-9 * sy)
            fail_msg("step %d: sigma %.12g, total-strain law %.12g", i, s.sigma, sig);
        assert_true(fabs(s.cap - (sy - eps_p * E * a)) <= 1e-9 * sy);
    }
    assert_true(plastic_steps > 20); /* the path did exercise the plastic branch */
}

/* keep_force: the force sigma A and the moments survive a reduction, the stresses rise by 1/f^2
 * and the fibre stress M d / (2 I) by 1/f^3; keep_stress keeps sigma and tau and the curvature. */
static void test_shrink_readings(void **st)
{
    (void)st;
    double f = 0.9, d0 = 0.48e-3;
    uhpc_bond_state s;
    uhpc_bond_state_init(&s, d0, 1e7);
    s.sigma = 3e6;
    s.tau[0] = 1e6;
    s.Mb[1] = 2e-4;
    s.Mt = 1e-4;
    double F0 = s.sigma * uhpc_bond_area(d0), fib0 = s.Mb[1] * d0 / (2 * uhpc_bond_I(d0));
    uhpc_bond_shrink(&s, f, UHPC_SHRINK_KEEP_FORCE);
    assert_true(fabs(s.d - f * d0) < 1e-18);
    assert_true(fabs(s.sigma * uhpc_bond_area(s.d) - F0) < 1e-12 * fabs(F0));
    assert_true(fabs(s.tau[0] - 1e6 / (f * f)) < 1e-6);
    assert_true(s.Mb[1] == 2e-4 && s.Mt == 1e-4);
    double fib = s.Mb[1] * s.d / (2 * uhpc_bond_I(s.d));
    assert_true(fabs(fib - fib0 / (f * f * f)) < 1e-9 * fib0);

    uhpc_bond_state_init(&s, d0, 1e7);
    s.sigma = 3e6;
    s.Mb[1] = 2e-4;
    uhpc_bond_shrink(&s, f, UHPC_SHRINK_KEEP_STRESS);
    assert_true(s.sigma == 3e6);
    assert_true(fabs(s.Mb[1] - 2e-4 * f * f * f * f) < 1e-18);

    /* keep_moment: stresses and moments kept, the fibre stress rises by 1/f^3 */
    uhpc_bond_state_init(&s, d0, 1e7);
    s.sigma = 3e6;
    s.Mb[1] = 2e-4;
    uhpc_bond_shrink(&s, f, UHPC_SHRINK_KEEP_MOMENT);
    assert_true(s.sigma == 3e6 && s.Mb[1] == 2e-4);
    fib = s.Mb[1] * s.d / (2 * uhpc_bond_I(s.d));
    assert_true(fabs(fib - fib0 / (f * f * f)) < 1e-9 * fib0);
}

/* initial: d_new = d_init (1 - 10^-delta) as printed: a repeated event of the same mode leaves
 * the diameter, an event of the other mode with the larger damage takes it to that mode's
 * value; current compounds. */
static void test_damage_base(void **st)
{
    (void)st;
    double d0 = 1e-3, dn = 2, ds = 1, fn = 0.99, fs = 0.9;
    uhpc_bond_params p = table4(0, 0, UHPC_DAMAGE_INITIAL);
    uhpc_bond_state s;
    uhpc_bond_state_init(&s, d0, 1e7);
    uhpc_bond_fatigue_shrink(&p, dn, ds, UHPC_BF_DAMAGED_N, &s);
    assert_true(fabs(s.d - d0 * fn) < 1e-15);
    uhpc_bond_fatigue_shrink(&p, dn, ds, UHPC_BF_DAMAGED_N, &s);
    assert_true(fabs(s.d - d0 * fn) < 1e-15);
    uhpc_bond_fatigue_shrink(&p, dn, ds, UHPC_BF_DAMAGED_S, &s);
    assert_true(fabs(s.d - d0 * fs) < 1e-15);
    uhpc_bond_fatigue_shrink(&p, dn, ds, UHPC_BF_DAMAGED_N, &s);
    assert_true(fabs(s.d - d0 * fs) < 1e-15);
    /* the needs_delta hint asks for both factors under this reading */
    s.sigma = 2 * p.sigma_fat;
    assert_int_equal(uhpc_bond_rheological_needs_delta(&p, &s), 3);

    uhpc_bond_params q = table4(0, 0, UHPC_DAMAGE_CURRENT);
    uhpc_bond_state_init(&s, d0, 1e7);
    for (int i = 0; i < 3; i++)
        uhpc_bond_fatigue_shrink(&q, dn, ds, UHPC_BF_DAMAGED_N, &s);
    uhpc_bond_fatigue_shrink(&q, dn, ds, UHPC_BF_DAMAGED_S, &s);
    assert_true(fabs(s.d - d0 * fn * fn * fn * fs) < 1e-15);
    s.sigma = 2 * q.sigma_fat;
    assert_int_equal(uhpc_bond_rheological_needs_delta(&q, &s), 1);
}

/* Through the law: 12 elastic cycles across sigma_fat with delta_n = 2 give 12 events; the
 * diameter is d0 0.99^12 (current) or d0 0.99 (initial). */
/* events: a stress that dithers across sigma_fat (vibration around the level within one load
 * excursion) is one event per dither as printed (every_crossing) and one event in all under
 * once_per_cycle, until the stress falls below rearm x sigma_fat; then the next excursion counts
 * again. Shear the same with |tau|. */
static void test_event_counting(void **st)
{
    (void)st;
    for (int once = 0; once < 2; once++) {
        uhpc_bond_params p = table4(UHPC_SOFTEN_CAP, UHPC_SHRINK_KEEP_STRESS, 0);
        p.events = once ? UHPC_EVENTS_ONCE_PER_CYCLE : UHPC_EVENTS_EVERY_CROSSING;
        p.rearm = 0.5;
        double E = p.E, sf = p.sigma_fat;
        uhpc_bond_state s;
        uhpc_bond_state_init(&s, 0.48e-3, p.sigma_yield);
        pull(&p, &s, 1.02 * sf / E); /* just above the level */
        int n = 0;
        for (int k = 0; k < 5; k++) { /* five dithers of +-4 % around the level */
            n += (pull(&p, &s, -0.04 * sf / E) & UHPC_EV_FATIGUE_N) != 0;
            n += (pull(&p, &s, 0.04 * sf / E) & UHPC_EV_FATIGUE_N) != 0;
        }
        assert_int_equal(n, once ? 1 : 5);
        assert_int_equal(s.n_fat_n, once ? 1 : 5);
        /* unloading to 0.6 sf does not re-arm (above rearm 0.5), reloading does not count */
        double cur = s.sigma;
        pull(&p, &s, (0.6 * sf - cur) / E);
        pull(&p, &s, (1.02 * sf - s.sigma) / E);
        assert_int_equal(pull(&p, &s, -0.04 * sf / E) & UHPC_EV_FATIGUE_N,
                         once ? 0 : UHPC_EV_FATIGUE_N);
        /* unloading to 0.4 sf re-arms: the next excursion counts in both readings */
        pull(&p, &s, (0.4 * sf - s.sigma) / E);
        assert_int_equal(s.flags & UHPC_BF_SPENT_N, 0);
        pull(&p, &s, (1.02 * sf - s.sigma) / E);
        assert_int_equal(pull(&p, &s, -0.04 * sf / E) & UHPC_EV_FATIGUE_N, UHPC_EV_FATIGUE_N);
    }
    /* shear: a tangential dither across tau_fat */
    for (int once = 0; once < 2; once++) {
        uhpc_bond_params p = table4(UHPC_SOFTEN_CAP, UHPC_SHRINK_KEEP_STRESS, 0);
        p.events = once ? UHPC_EVENTS_ONCE_PER_CYCLE : UHPC_EVENTS_EVERY_CROSSING;
        p.rearm = 0.5;
        uhpc_bond_state s;
        uhpc_bond_state_init(&s, 0.48e-3, p.sigma_yield);
        uhpc_bond_kin k;
        memset(&k, 0, sizeof k);
        k.n = v3_make(0, 0, 1);
        k.dgam = v3_make(-1.02 * p.tau_fat / p.G, 0, 0); /* tau = -G dgam */
        uhpc_bond_rheological_step(&p, 3, 3, &k, &s);
        int n = 0;
        for (int j = 0; j < 5; j++) {
            k.dgam = v3_make(0.04 * p.tau_fat / p.G, 0, 0);
            n += (uhpc_bond_rheological_step(&p, 3, 3, &k, &s) & UHPC_EV_FATIGUE_S) != 0;
            k.dgam = v3_make(-0.04 * p.tau_fat / p.G, 0, 0);
            n += (uhpc_bond_rheological_step(&p, 3, 3, &k, &s) & UHPC_EV_FATIGUE_S) != 0;
        }
        assert_int_equal(n, once ? 1 : 5);
    }
}

static void test_cycles_through_law(void **st)
{
    (void)st;
    for (int base = 0; base < 2; base++) {
        uhpc_bond_params p = table4(0, 0, base);
        double E = p.E, sy = p.sigma_yield, d0 = 0.48e-3;
        uhpc_bond_state s;
        uhpc_bond_state_init(&s, d0, sy);
        uhpc_bond_kin k;
        memset(&k, 0, sizeof k);
        k.deps_n = 0.5 * sy / E;
        uhpc_bond_rheological_step(&p, 2, 3, &k, &s);
        double h = 0.4 * sy / E / 37;
        for (int c = 0; c < 12; c++)
            for (int dir = 1; dir >= -1; dir -= 2)
                for (int i = 0; i < 37; i++) {
                    k.deps_n = dir * h;
                    uhpc_bond_rheological_step(&p, 2, 3, &k, &s);
                }
        assert_int_equal(s.n_fat_n, 12);
        double expect = base == UHPC_DAMAGE_INITIAL ? d0 * 0.99 : d0 * pow(0.99, 12);
        assert_true(fabs(s.d - expect) < 1e-12 * d0);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_persistent_softening),
        cmocka_unit_test(test_plastic_strain_equals_total_strain_law),
        cmocka_unit_test(test_shrink_readings),
        cmocka_unit_test(test_damage_base),
        cmocka_unit_test(test_cycles_through_law),
        cmocka_unit_test(test_event_counting)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
