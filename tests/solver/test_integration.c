/* Time integration of a free bonded cluster: energy conservation without damping (elastic bonds,
 * elastic contacts, no sliding), linear and angular momentum conservation, and bit-identical
 * results for any number of OpenMP threads and with or without progress ticks. */
#include "solver_tu.h"

#include "backend.h"
#include "cpu_loop.h"
#include "laws/vec3.h"
#include "state.h"

#include <string.h>

/* Elastic bonds everywhere, no friction limit, platens far away, random initial motion. */
static void free_cluster(uhpc_sim *sim, int n, double vscale, double dt_frac)
{
    uhpc_scene s;
    tu_lattice(&s, n, n, n, 0.48e-3, 0, 1);
    for (int k = 0; k < UHPC_NBONDTYPES; k++) {
        snprintf(s.bmat[k].law, sizeof s.bmat[k].law, "elastic");
        s.bmat[k].sigma_max = s.bmat[k].tau_max = INFINITY;
    }
    s.pmat[0].mu_sl = 1e6;
    /* bonded neighbours touch at rest (L_init = R_i + R_j) and open and close while they vibrate;
     * an opening contact drops its stored tangential spring energy, so the energy test runs
     * with k_s = 0 (the normal contact spring is position-based and conservative) */
    s.pmat[0].ks = 0;
    s.z_bottom = -1;
    s.z_top = 1;
    assert_int_equal(uhpc_sim_init(sim, &s, 0, 0.05e-3, 0, 1), 0);
    sim->dt = dt_frac * uhpc_sim_dt_critical(sim);
    uint64_t seed = 7;
    for (size_t i = 0; i < 3 * sim->np; i++) {
        sim->v[i] = vscale * tu_rand(&seed);
        sim->w[i] = vscale / 0.24e-3 * tu_rand(&seed);
    }
    uhpc_scene_free(&s);
}

static void momenta(const uhpc_sim *s, uhpc_v3 *P, uhpc_v3 *L)
{
    *P = *L = v3_zero();
    for (size_t i = 0; i < s->np; i++) {
        uhpc_v3 p = v3_scale(v3_load(s->v + 3 * i), s->m[i]);
        *P = v3_add(*P, p);
        *L = v3_add(*L, v3_add(v3_cross(v3_load(s->x + 3 * i), p),
                               v3_scale(v3_load(s->w + 3 * i), 1.0 / s->inv_I[i])));
    }
}

/* Stated tolerance: total energy within 0.2 % of its initial value over 1e5 steps at 0.1 of the
 * critical step (measured 5.5e-4; 5.3e-3 at 0.25: the error scales with dt^2, no drift). */
static void test_energy_momentum(void **st)
{
    (void)st;
    uhpc_sim sim;
    free_cluster(&sim, 3, 0.05, 0.1);
    uhpc_backend be;
    uhpc_backend_cpu(&be);
    assert_int_equal(be.init(&be, &sim), 0);
    uhpc_reductions r;
    uhpc_sim_reduce(&sim, &r);
    double E0 = r.ke + r.ee, dmax = 0;
    uhpc_v3 P0, L0;
    momenta(&sim, &P0, &L0);
    double pscale = 0, lscale = 0;
    for (size_t i = 0; i < sim.np; i++) {
        pscale += sim.m[i] * v3_norm(v3_load(sim.v + 3 * i));
        lscale += sim.m[i] * v3_norm(v3_load(sim.v + 3 * i)) * 2e-3 +
                  v3_norm(v3_load(sim.w + 3 * i)) / sim.inv_I[i];
    }
    for (int c = 0; c < 100; c++) {
        assert_int_equal(be.advance(&be, 1000, &r), 0);
        double E = r.ke + r.ee;
        dmax = fmax(dmax, fabs(E - E0) / E0);
    }
    fprintf(stderr, "energy: max relative deviation %.3g over 1e5 steps (E0 = %.4g J)\n", dmax, E0);
    assert_true(dmax < 2e-3);
    uhpc_v3 P, L;
    momenta(&sim, &P, &L);
    fprintf(stderr, "momentum: |dP|/scale %.3g, |dL|/scale %.3g\n", v3_norm(v3_sub(P, P0)) / pscale,
            v3_norm(v3_sub(L, L0)) / lscale);
    assert_true(v3_norm(v3_sub(P, P0)) < 1e-12 * pscale);
    assert_true(v3_norm(v3_sub(L, L0)) < 1e-6 * lscale);
    be.destroy(&be);
    uhpc_sim_free(&sim);
}

/* Same run with 1 and 2 threads on a system large enough for the parallel loops. */
static void test_thread_determinism(void **st)
{
    (void)st;
    uhpc_sim a, b;
    free_cluster(&a, 21, 0.5, 0.25);
    free_cluster(&b, 21, 0.5, 0.25);
    assert_true(a.np > 8192);
    uhpc_backend be;
    uhpc_reductions ra, rb;
    int nt = uhpc_cpu_threads();
    uhpc_cpu_set_threads(1);
    uhpc_backend_cpu(&be);
    be.init(&be, &a);
    assert_int_equal(be.advance(&be, 10, &ra), 0);
    be.destroy(&be);
    uhpc_cpu_set_threads(2);
    be.init(&be, &b);
    assert_int_equal(be.advance(&be, 10, &rb), 0);
    be.destroy(&be);
    uhpc_cpu_set_threads(nt);
    assert_memory_equal(a.x, b.x, 3 * a.np * sizeof(double));
    assert_memory_equal(a.v, b.v, 3 * a.np * sizeof(double));
    assert_memory_equal(a.w, b.w, 3 * a.np * sizeof(double));
    assert_memory_equal(a.bs, b.bs, a.nb * sizeof(uhpc_bond_state));
    assert_true(ra.ke == rb.ke && ra.ee == rb.ee);
    uhpc_sim_free(&a);
    uhpc_sim_free(&b);
}

/* The progress tick: called inside one advance every tick_steps steps, never after its last
 * step, with a retuned interval taking effect; the state and the reductions equal those of the
 * same advance without it. */
typedef struct {
    int calls, bad;
    long long last;
} tick_seen;
static void count_tick(void *ctx, long long done, long long nsteps)
{
    tick_seen *t = ctx;
    t->calls++;
    if (done <= t->last || done >= nsteps)
        t->bad++;
    t->last = done;
}
static void switch_tick(void *ctx, long long done, long long nsteps)
{
    uhpc_backend *be = ctx;
    (void)done, (void)nsteps;
    be->tick_steps = 100; /* the next tick 100 steps later */
}

static void test_progress_tick(void **st)
{
    (void)st;
    uhpc_sim a, b;
    free_cluster(&a, 4, 0.5, 0.25);
    free_cluster(&b, 4, 0.5, 0.25);
    uhpc_backend be;
    uhpc_reductions ra, rb;
    uhpc_backend_cpu(&be);
    assert_null(be.tick); /* off unless a caller sets it */
    be.init(&be, &a);
    tick_seen seen = {0, 0, 0};
    be.tick = count_tick;
    be.tick_ctx = &seen;
    be.tick_steps = 7;
    assert_int_equal(be.advance(&be, 1000, &ra), 0);
    /* 7, 14, ..., 994: 142 ticks, none at step 1000 */
    assert_int_equal(seen.calls, 142);
    assert_int_equal(seen.bad, 0);
    assert_int_equal(seen.last, 994);
    seen.last = 0;
    seen.calls = 0;
    assert_int_equal(be.advance(&be, 7, &ra), 0); /* exactly tick_steps: no tick */
    assert_int_equal(seen.calls, 0);
    be.tick = switch_tick;
    be.tick_ctx = &be;
    be.tick_steps = 1;
    assert_int_equal(be.advance(&be, 993, &ra), 0); /* a retune takes effect at once */
    assert_int_equal(be.tick_steps, 100);
    be.destroy(&be);
    uhpc_backend_cpu(&be);
    be.init(&be, &b);
    assert_int_equal(be.advance(&be, 1000, &rb), 0);
    assert_int_equal(be.advance(&be, 7, &rb), 0);
    assert_int_equal(be.advance(&be, 993, &rb), 0);
    be.destroy(&be);
    assert_int_equal(a.step, 2000);
    assert_memory_equal(a.x, b.x, 3 * a.np * sizeof(double));
    assert_memory_equal(a.v, b.v, 3 * a.np * sizeof(double));
    assert_memory_equal(a.w, b.w, 3 * a.np * sizeof(double));
    assert_memory_equal(a.bs, b.bs, a.nb * sizeof(uhpc_bond_state));
    assert_memory_equal(&ra, &rb, sizeof ra);
    uhpc_sim_free(&a);
    uhpc_sim_free(&b);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_energy_momentum),
                                       cmocka_unit_test(test_thread_determinism),
                                       cmocka_unit_test(test_progress_tick)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
