/* Direct stiffness method against closed forms on the simple-cubic lattice of
 * uhpc_scene_lattice, and the random specimen generator's invariants. */
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/model.h"

#include <math.h>
#include <string.h>

/* Lattice nx x ny x nz, spacing d, bond diameter r d, rigid platens glued to the end layers.
 * Under u_z = -strain H on the top layer every column is a chain of nz - 1 axial springs of
 * stiffness k = E_b A_b / d (+ the contact spring k_n where the particles touch); lateral bonds
 * stay unstrained (no Poisson coupling in the cubic lattice), so the column force is
 * k Delta / (nz - 1) and, with H = nz d and cross-section nx ny d^2,
 *   E = k nz / ((nz - 1) d)   ->  E_b A_b / d^2 = E_b pi r^2 / 4 for nz -> infinity. */
static void lattice_case(int nx, int nz, double r, int contacts)
{
    const double d = 0.48e-3;
    uhpc_lattice_spec sp = {UHPC_SPECIMEN_PRISM, {nx * d, nx * d, nz * d}, d, r};
    uhpc_scene s;
    uhpc_error_clear();
    assert_int_equal(uhpc_scene_lattice(&s, &sp), 0);
    uhpc_dsm_opts o;
    uhpc_dsm_opts_default(&o);
    o.contacts = contacts;
    uhpc_dsm_result res;
    assert_int_equal(uhpc_dsm_solve(&s, &o, &res), 0);
    const double Eb = s.bmat[UHPC_BOND_BINDER].E_b;
    const double Ab = M_PI * 0.25 * (r * d) * (r * d);
    const double k = Eb * Ab / d;
    const double kc = contacts ? s.pmat[0].kn : 0.0; /* equal phases: 2 k k / (k + k) = k */
    const double E = (k + kc) * nz / ((nz - 1) * d);
    assert_true(fabs(res.modulus_pa - E) < 1e-7 * E);
    assert_int_equal(res.n_bottom, (size_t)(nx * nx));
    assert_int_equal(res.n_top, (size_t)(nx * nx));
    /* axial bonds carry the column force share k / (k + kc) of sigma d^2, in compression */
    double want = -(d * d) * k / (k + kc) / Ab;
    for (size_t b = 0; b < s.nb; b++) {
        const double *xi = s.pos + 3 * s.bi[b], *xj = s.pos + 3 * s.bj[b];
        int axial = fabs(xj[2] - xi[2]) > 0.5 * d;
        if (axial)
            assert_true(fabs(res.bond_normal[b] - want) < 1e-6 * fabs(want));
        else
            assert_true(fabs(res.bond_normal[b]) < 1e-6 * fabs(want));
        assert_true(res.bond_shear[b] < 1e-6 * fabs(want));
    }
    /* no bond in tension or shear: no elastic limit in axial compression of the lattice */
    assert_true(isinf(uhpc_dsm_strength(&s, &res, 0.01)));
    uhpc_dsm_result_free(&res);
    uhpc_scene_free(&s);
}

static void test_lattice_closed_form(void **st)
{
    (void)st;
    lattice_case(3, 6, 1.0, 0);
    lattice_case(3, 6, 0.6, 1);
    lattice_case(2, 12, 0.8, 0);
}

/* The long-column limit E -> E_b A_b / d^2 of the brief's formula. */
static void test_lattice_limit(void **st)
{
    (void)st;
    const double d = 0.48e-3;
    uhpc_lattice_spec sp = {UHPC_SPECIMEN_PRISM, {2 * d, 2 * d, 60 * d}, d, 1.0};
    uhpc_scene s;
    assert_int_equal(uhpc_scene_lattice(&s, &sp), 0);
    uhpc_dsm_opts o;
    uhpc_dsm_opts_default(&o);
    o.contacts = 0;
    uhpc_dsm_result res;
    assert_int_equal(uhpc_dsm_solve(&s, &o, &res), 0);
    double lim = s.bmat[0].E_b * M_PI / 4;
    assert_true(fabs(res.modulus_pa / lim - 60.0 / 59.0) < 1e-7);
    uhpc_dsm_result_free(&res);
    uhpc_scene_free(&s);
}

/* Random network: bond stresses scale with the strengths, the linearised strength scales
 * linearly with sigma_yield and tau_max together, and the modulus linearly with E_b when no
 * contact is present (K is linear in E_b). */
static void test_random_scaling(void **st)
{
    (void)st;
    uhpc_specimen_spec sp;
    uhpc_specimen_spec_default(&sp);
    sp.seed = 7;
    uhpc_scene s;
    assert_int_equal(uhpc_specimen_make(&sp, &s), 0);
    assert_true(s.np > 50 && s.nb > s.np);
    for (size_t b = 0; b < s.nb; b++) {
        assert_true(s.L_init[b] >= sp.diameter * (1 - 1e-12));
        assert_true(s.L_init[b] <= sp.bond_cutoff * sp.diameter * (1 + 1e-12));
    }
    uhpc_dsm_opts o;
    uhpc_dsm_opts_default(&o);
    uhpc_dsm_result r1, r2;
    assert_int_equal(uhpc_dsm_solve(&s, &o, &r1), 0);
    double S1 = uhpc_dsm_strength(&s, &r1, 0.05);
    for (int t = 0; t < 2; t++) {
        s.bmat[t].E_b *= 2;
        s.bmat[t].sigma_yield *= 3;
        s.bmat[t].tau_max *= 3;
    }
    assert_int_equal(uhpc_dsm_solve(&s, &o, &r2), 0);
    double S2 = uhpc_dsm_strength(&s, &r2, 0.05);
    assert_true(r1.n_contacts == 0); /* RSA: no two particles closer than one diameter */
    assert_true(fabs(r2.modulus_pa / r1.modulus_pa - 2.0) < 1e-6);
    assert_true(isfinite(S1) && fabs(S2 / S1 - 3.0) < 1e-6);
    uhpc_dsm_result_free(&r1);
    uhpc_dsm_result_free(&r2);
    uhpc_scene_free(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_lattice_closed_form),
                                       cmocka_unit_test(test_lattice_limit),
                                       cmocka_unit_test(test_random_scaling)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
