/* Contact laws against closed forms: linear spring pair (static and head-on collision) and a
 * sphere on a Hertz-Mindlin platen (static force and the Hertz impact duration). */
#include "test_util.h"

#include "backend.h"
#include "laws/contact_hertz_mindlin.h"
#include "laws/contact_linear.h"
#include "state.h"
#include "uhpc/core.h"
#include "uhpc/scene.h"

#include <math.h>
#include <string.h>

static void test_linear_static(void **st)
{
    (void)st;
    double R = 0.24e-3, kn = 8.47e6, ks = 5e6, mu = 0.45, ov = 1e-6, dt = 1e-9;
    double ft[3] = {0, 0, 0}, e;
    uhpc_v3 fi, ti, tj, z = v3_zero();
    int c = uhpc_contact_linear(z, v3_make(2 * R - ov, 0, 0), z, z, z, z, R, R, kn, ks, mu, dt, ft,
                                &fi, &ti, &tj, &e);
    assert_int_equal(c, 1);
    assert_true(fabs(fi.x + kn * ov) < 1e-12 * kn * ov); /* i pushed away from j */
    assert_true(fabs(e - 0.5 * kn * ov * ov) < 1e-12 * e);
    /* tangential: j slides along y at v; the spring force on j is -ks v dt per step until the
     * Coulomb limit mu kn ov */
    double v = 1e-3;
    uhpc_v3 vj = v3_make(0, v, 0);
    int n_slip = (int)ceil(mu * kn * ov / (ks * v * dt));
    for (int k = 1; k <= 2 * n_slip; k++) {
        uhpc_contact_linear(z, v3_make(2 * R - ov, 0, 0), z, vj, z, z, R, R, kn, ks, mu, dt, ft,
                            &fi, &ti, &tj, &e);
        double expect = fmin(ks * v * dt * k, mu * kn * ov);
        assert_true(fabs(-ft[1] - expect) < 1e-9 * mu * kn * ov);
        /* force on i is the opposite of the force on j */
        assert_true(fabs(fi.y - expect) < 1e-9 * mu * kn * ov);
        /* moment arm: torque on i = r_i n x (-F_t), r_i = R - ov/2 */
        assert_true(fabs(ti.z - (R - 0.5 * ov) * expect) < 1e-9 * R * mu * kn * ov);
    }
    /* separated: no force, history cleared */
    c = uhpc_contact_linear(z, v3_make(2 * R + 1e-9, 0, 0), z, z, z, z, R, R, kn, ks, mu, dt, ft,
                            &fi, &ti, &tj, &e);
    assert_int_equal(c, 0);
    assert_true(ft[1] == 0 && v3_norm(fi) == 0);
    /* springs in series for different particle stiffnesses */
    assert_true(fabs(uhpc_pair_stiffness(2e6, 6e6) - 3e6) < 1e-6);
    assert_true(uhpc_pair_stiffness(8.47e6, 8.47e6) == 8.47e6);
}

static void test_hertz_static(void **st)
{
    (void)st;
    double R = 0.24e-3, E = 87.26e9, nu = 0.19, mu = 0.45, dt = 1e-9, ov = 2e-7;
    double ft[3] = {0, 0, 0}, e;
    uhpc_v3 f, t;
    /* bottom platen at z = 0, sphere centre at R - ov */
    int c = uhpc_contact_hertz_mindlin_wall(v3_make(0, 0, R - ov), v3_zero(), v3_zero(), R, E, nu,
                                            mu, dt, 0.0, 1.0, 0.0, 0.0, 0.0, ft, &f, &t, &e);
    assert_int_equal(c, 1);
    double Es = E / (1 - nu * nu);
    double fn = 4.0 / 3.0 * Es * sqrt(R) * pow(ov, 1.5);
    assert_true(fabs(f.z - fn) < 1e-12 * fn);
    assert_true(fabs(e - 8.0 / 15.0 * Es * sqrt(R) * pow(ov, 2.5)) < 1e-12 * e);
    /* Mindlin: one tangential step at v gives k_t v dt with k_t = 8 G* sqrt(R ov) */
    double v = 1e-2, G = E / (2 * (1 + nu)), kt = 8 * G / (2 - nu) * sqrt(R * ov);
    memset(ft, 0, sizeof ft);
    uhpc_contact_hertz_mindlin_wall(v3_make(0, 0, R - ov), v3_make(v, 0, 0), v3_zero(), R, E, nu,
                                    mu, dt, 0.0, 1.0, 0.0, 0.0, 0.0, ft, &f, &t, &e);
    assert_true(fabs(f.x + kt * v * dt) < 1e-12 * kt * v * dt);
    /* top platen moving down onto the particle: normal along -z */
    memset(ft, 0, sizeof ft);
    uhpc_contact_hertz_mindlin_wall(v3_make(0, 0, 1e-3 - R + ov), v3_zero(), v3_zero(), R, E, nu,
                                    mu, dt, 1e-3, -1.0, -0.1, 0.0, 0.0, ft, &f, &t, &e);
    assert_true(fabs(f.z + fn) < 1e-9 * fn);
}

/* A scene of np free particles between far platens (or a near bottom platen). */
static void make_scene(uhpc_scene *s, int np)
{
    assert_int_equal(uhpc_scene_alloc(s, (size_t)np, 0), 0);
    s->shape = UHPC_SPECIMEN_PRISM;
    s->dims[0] = s->dims[1] = s->dims[2] = 1e-2;
    s->z_bottom = -1;
    s->z_top = 1;
    for (int i = 0; i < np; i++)
        s->radius[i] = 0.24e-3;
}

static double run_collision(uhpc_sim *sim, double dt, int *steps_in_contact, int is_wall)
{
    uhpc_backend be;
    uhpc_backend_cpu(&be);
    assert_int_equal(be.init(&be, sim), 0);
    uhpc_reductions r;
    int in = 0, was = 0;
    for (int k = 0; k < 200000; k++) {
        assert_int_equal(be.advance(&be, 1, &r), 0);
        int touching = is_wall ? sim->wall_e[0] > 0 : (sim->nc > 0 && sim->c_e[0] > 0);
        if (touching)
            in++, was = 1;
        if (was && !touching)
            break;
    }
    be.destroy(&be);
    *steps_in_contact = in;
    (void)dt;
    return 0;
}

/* Head-on collision of two equal spheres on the linear spring: contact lasts pi sqrt(m_eff/k)
 * (m_eff = m/2) and the relative velocity reverses (elastic). */
static void test_linear_collision(void **st)
{
    (void)st;
    uhpc_scene s;
    make_scene(&s, 2);
    double R = 0.24e-3, v0 = 0.1;
    s.pos[0] = -R - 1e-7;
    s.pos[3] = R + 1e-7;
    s.pmat[0].ks = 0;
    uhpc_sim sim;
    assert_int_equal(uhpc_sim_init(&sim, &s, 1e-10, 0.1 * R, 0, 1), 0);
    sim.v[0] = v0, sim.v[3] = -v0;
    double m = sim.m[0], k = sim.c_kn[0][0];
    double tc = M_PI * sqrt(0.5 * m / k);
    sim.dt = tc / 2000;
    int n;
    run_collision(&sim, sim.dt, &n, 0);
    assert_true(fabs(n * sim.dt - tc) < 2e-3 * tc);
    assert_true(fabs(sim.v[0] + v0) < 1e-4 * v0);
    assert_true(fabs(sim.v[3] - v0) < 1e-4 * v0);
    uhpc_sim_free(&sim);
    uhpc_scene_free(&s);
}

/* Sphere dropped on the bottom platen at v0: Hertz contact duration
 * t_c = 2.8683 (m^2 / (R E*^2 v0))^(1/5) for F = 4/3 E* sqrt(R) delta^1.5, rebound at v0. */
static void test_hertz_impact(void **st)
{
    (void)st;
    uhpc_scene s;
    make_scene(&s, 1);
    double R = 0.24e-3, v0 = 0.2;
    s.z_bottom = 0;
    s.pos[2] = R + 1e-7;
    uhpc_sim sim;
    assert_int_equal(uhpc_sim_init(&sim, &s, 1e-10, 0.1 * R, 0, 1), 0);
    sim.v[2] = -v0;
    double m = sim.m[0], E = s.pmat[0].E, nu = s.pmat[0].nu, Es = E / (1 - nu * nu);
    double tc = 2.8683 * pow(m * m / (R * Es * Es * v0), 0.2);
    sim.dt = tc / 4000;
    int n;
    run_collision(&sim, sim.dt, &n, 1);
    assert_true(fabs(n * sim.dt - tc) < 3e-3 * tc);
    assert_true(fabs(sim.v[2] - v0) < 1e-3 * v0);
    uhpc_sim_free(&sim);
    uhpc_scene_free(&s);
}

/* The same drop with the platen dashpot of a restitution coefficient e. The dashpot of the Hertz
 * law grows with delta^(1/4) like the stiffness, so the rebound speed over the impact speed does
 * not depend on the impact speed; with the damping ratio of the linear spring-dashpot that the
 * EDEM / MUSEN form uses it comes out at or above e, by less than 0.1 for e >= 0.3 (0.902,
 * 0.632, 0.397 for e = 0.9, 0.6, 0.3; docs/model.md). */
static void test_hertz_restitution(void **st)
{
    (void)st;
    assert_true(uhpc_hertz_wall_damping(1.0) == 0);
    const double es[] = {0.9, 0.6, 0.3}, v0s[] = {0.05, 0.5};
    for (int a = 0; a < 3; a++) {
        double cor0 = 0;
        for (int b = 0; b < 2; b++) {
            uhpc_scene s;
            make_scene(&s, 1);
            double R = 0.24e-3, v0 = v0s[b];
            s.z_bottom = 0;
            s.pos[2] = R + 1e-7;
            uhpc_sim sim;
            assert_int_equal(uhpc_sim_init(&sim, &s, 1e-10, 0.1 * R, 0, 1), 0);
            sim.v[2] = -v0;
            sim.wall_cd = uhpc_hertz_wall_damping(es[a]);
            double m = sim.m[0], E = s.pmat[0].E, nu = s.pmat[0].nu, Es = E / (1 - nu * nu);
            sim.dt = 2.8683 * pow(m * m / (R * Es * Es * v0), 0.2) / 4000;
            int n;
            run_collision(&sim, sim.dt, &n, 1);
            double cor = sim.v[2] / v0;
            printf("e %.2f  v0 %.2f m/s: rebound / impact %.4f\n", es[a], v0, cor);
            assert_true(cor >= es[a] && cor < es[a] + 0.1);
            if (b == 0)
                cor0 = cor;
            else
                assert_true(fabs(cor - cor0) < 1e-3);
            uhpc_sim_free(&sim);
            uhpc_scene_free(&s);
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_linear_static), cmocka_unit_test(test_hertz_static),
        cmocka_unit_test(test_linear_collision), cmocka_unit_test(test_hertz_impact),
        cmocka_unit_test(test_hertz_restitution)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
