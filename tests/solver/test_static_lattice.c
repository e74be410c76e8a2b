/* Static compression of simple-cubic bonded lattices (uhpc_scene_lattice) against the lattice's
 * closed form. A column of n_z particles has n_z - 1 bond+contact springs k = E_b A_b / d + k_n
 * in series with two Hertz platen contacts, so with rigid platens E = k n_z / ((n_z - 1) d) and
 * for n_z -> infinity E_inf = pi/4 r^2 E_b + k_n / d (r = bond/particle diameter). */
#include "solver_tu.h"

/* Closed-form secant modulus (10-40 % of the final stress sf) of n_z-particle columns of
 * spacing d: n_z - 1 linear springs k plus two Hertz platen contacts F = 4/3 E* sqrt(R) w^1.5
 * per column (column load F = sigma d^2), strain = (H0 - H) / (n_z d). */
static double eps_closed(double sig, int nz, double d, double k, double Es)
{
    double F = sig * d * d, R = 0.5 * d;
    return ((nz - 1) * F / k + 2 * pow(3 * F / (4 * Es * sqrt(R)), 2.0 / 3.0)) / (nz * d);
}
static double E_closed(double sf, int nz, double d, double k, double Es)
{
    return 0.3 * sf / (eps_closed(0.4 * sf, nz, d, k, Es) - eps_closed(0.1 * sf, nz, d, k, Es));
}

static double last_strength;

static double run_modulus(int n, int nz, double d, double kn, double Eb, double Ep, double speed,
                          const char *tag)
{
    uhpc_scene s;
    tu_lattice(&s, n, n, nz, d, 0, 1);
    char scene[4096], out[4096], params[1024];
    snprintf(scene, sizeof scene, "%s/lat_%s.h5", tu_tmpdir(), tag);
    snprintf(out, sizeof out, "%s/lat_%s_res.h5", tu_tmpdir(), tag);
    assert_int_equal(uhpc_scene_write(&s, scene), 0);
    uhpc_scene_free(&s);
    snprintf(params, sizeof params,
             "{\"damping\": 0.3, \"particle\": {\"binder\": {\"kn\": %.17g, \"E\": %.17g}},"
             " \"bond\": {\"binder\": {\"E_b\": %.17g}},"
             " \"static\": {\"platen_speed\": %g, \"max_strain\": 0.0015},"
             " \"output\": {\"output_every\": 20}}",
             kn, Ep, Eb, speed);
    uhpc_run_summary sum;
    assert_int_equal(tu_run(scene, out, params, UHPC_PROTOCOL_STATIC, NULL, &sum), 0);
    last_strength = sum.strength_pa;
    return sum.youngs_modulus_pa;
}

/* Refinement in height (H/d = 4, 8, 16 particles, Table 4 stiffnesses, Hertz platens of the
 * particle's modulus, same strain rate): the platen compliance and the discrete n_z/(n_z - 1)
 * end effect vanish, so the error against E_inf shrinks. */
static void test_convergence(void **st)
{
    (void)st;
    double d = 0.48e-3, Eb = 10e9, kn = 8.47e6, Einf = M_PI / 4 * Eb + kn / d;
    double err[3];
    int ns[3] = {4, 8, 16};
    for (int q = 0; q < 3; q++) {
        char tag[16];
        snprintf(tag, sizeof tag, "conv%d", ns[q]);
        double E = run_modulus(2, ns[q], d, kn, Eb, 87.26e9, 25.0 * ns[q] * d, tag);
        double Ep =
            E_closed(last_strength, ns[q], d, M_PI / 4 * Eb * d + kn, 87.26e9 / (1 - 0.19 * 0.19));
        err[q] = fabs(E - Einf) / Einf;
        fprintf(stderr,
                "n_z = %d: E = %.4g GPa, closed form with Hertz platens %.4g GPa, E_inf = %.4g "
                "GPa, error vs E_inf %.3g\n",
                ns[q], E * 1e-9, Ep * 1e-9, Einf * 1e-9, err[q]);
        assert_true(fabs(E - Ep) / Ep < 0.06);
    }
    assert_true(err[1] < err[0]);
    assert_true(err[2] < err[1]);
}

/* Without contact springs and with stiff platens the modulus is proportional to E_b and matches
 * the closed form k n_z / ((n_z - 1) d) with k = E_b pi d / 4. */
static void test_linear_in_Eb(void **st)
{
    (void)st;
    double d = 0.48e-3;
    int n = 3, nz = 6;
    double E1 = run_modulus(n, nz, d, 0, 10e9, 5e12, 0.05, "eb1");
    double E2 = run_modulus(n, nz, d, 0, 20e9, 5e12, 0.05, "eb2");
    double s1 = last_strength; /* of the second run */
    double Es = 5e12 / (1 - 0.19 * 0.19);
    double rigid = 10e9 * M_PI * d / 4 * nz / ((nz - 1) * d);
    double C1 = E_closed(s1 / 2, nz, d, M_PI / 4 * 10e9 * d, Es);
    double C2 = E_closed(s1, nz, d, M_PI / 4 * 20e9 * d, Es);
    fprintf(stderr,
            "E(E_b) = %.4g GPa (closed %.4g), E(2 E_b) = %.4g GPa (closed %.4g), ratio %.4f, "
            "rigid-platen closed form %.4g GPa\n",
            E1 * 1e-9, C1 * 1e-9, E2 * 1e-9, C2 * 1e-9, E2 / E1, rigid * 1e-9);
    assert_true(fabs(E1 / C1 - 1) < 0.03);
    assert_true(fabs(E2 / C2 - 1) < 0.03);
    assert_true(fabs(E2 / E1 - 2) < 0.15);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_convergence),
                                       cmocka_unit_test(test_linear_in_Eb)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
