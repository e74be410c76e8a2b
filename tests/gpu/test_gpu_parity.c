/* CPU/GPU parity: the same random bonded system advanced 1000 steps on
 * both backends agrees in positions, velocities and bond states to 1e-9 relative; with the GPU's
 * bond and contact outputs in float the error is printed and bounded. Runs on a
 * machine with a CUDA device; elsewhere it is skipped (exit 77) after checking that the GPU
 * backend refuses cleanly. */
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/scene.h"

#include "../../solver/backend.h"
#include "../../solver/state.h"

#include <math.h>
#include <string.h>

static uint64_t rng = 0x9e3779b97f4a7c15ULL;
static double urand(void) /* splitmix64 -> [0,1) */
{
    uint64_t z = (rng += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    z ^= z >> 31;
    return (double)(z >> 11) / 9007199254740992.0;
}

static double maxrel(const double *a, const double *b, size_t n, double scale)
{
    double m = 0;
    for (size_t i = 0; i < n; i++) {
        double e = fabs(a[i] - b[i]) / (fabs(a[i]) + scale);
        if (e > m || isnan(e))
            m = isnan(e) ? INFINITY : e;
    }
    return m;
}

static int make_system(uhpc_scene *sc, uhpc_sim *s, int nx)
{
    uhpc_lattice_spec ls = {.shape = UHPC_SPECIMEN_PRISM,
                            .dims = {nx * 0.48e-3, nx * 0.48e-3, 2 * nx * 0.48e-3},
                            .diameter = 0.48e-3,
                            .bond_ratio = 1.0};
    if (uhpc_scene_lattice(sc, &ls))
        return -1;
    /* a lower yield limit so that yield, softening and fatigue events happen within the run */
    sc->bmat[UHPC_BOND_BINDER].sigma_yield = 30e6;
    /* every third bond follows the compression-fatigue law (laws/bond_rheological_compression.h)
     * with a low compressive level, so that its events happen on both devices too */
    sc->bmat[UHPC_BOND_ITZ] = sc->bmat[UHPC_BOND_BINDER];
    snprintf(sc->bmat[UHPC_BOND_ITZ].law, sizeof sc->bmat[UHPC_BOND_ITZ].law, "%s",
             "rheological_compression");
    sc->bmat[UHPC_BOND_ITZ].ratio_sigma_cfat = 20e6 / sc->bmat[UHPC_BOND_ITZ].sigma_max;
    sc->bmat[UHPC_BOND_ITZ].delta_c = 2.0;
    for (size_t b = 0; b < sc->nb; b += 3)
        sc->btype[b] = UHPC_BOND_ITZ;
    for (size_t i = 0; i < sc->np; i++)
        for (int k = 0; k < 3; k++)
            sc->pos[3 * i + k] += 2e-6 * (urand() - 0.5);
    /* a small skin (4 um) so that the 1000 steps include several neighbour-list rebuilds */
    if (uhpc_sim_init(s, sc, 5e-9, 0.004e-3, 0.0, 1))
        return -1;
    return 0;
}

/* Differences between the CPU run and a GPU run of the same system after 1000 steps. */
typedef struct {
    double ex, ev, ew, es, ed, est, eo, ct; /* max relative: x, v, w, sigma, d, the rest of the
                                               state, outputs and energies, c_ft */
    long flag_diff, fat, fat_gpu, fat_c, broken;
    uhpc_reductions ra, rb;
    int same_pairs; /* identical contact lists */
} parity;

/* f32: the GPU's bond and contact outputs in float (gpu_outputs = "float"); atomic: forces
 * summed with atomics (gpu_forces = "atomic") */
static void run_parity(int f32, int atomic, parity *P)
{
    uhpc_scene sc;
    uhpc_sim a, b;
    uhpc_error_clear();
    rng = 0x9e3779b97f4a7c15ULL;
    uint64_t seed = rng;
    assert_int_equal(make_system(&sc, &a, 10), 0);
    rng = seed;
    uhpc_scene sc2;
    assert_int_equal(make_system(&sc2, &b, 10), 0);
    b.out_f32 = f32;
    b.gpu_atomic = atomic;
    /* the same random velocities and a compressing top platen on both */
    for (size_t i = 0; i < a.np; i++)
        for (int k = 0; k < 3; k++) {
            double v = 1.5 * (urand() - 0.5), w = 3000 * (urand() - 0.5);
            a.v[3 * i + k] = b.v[3 * i + k] = v;
            a.w[3 * i + k] = b.w[3 * i + k] = w;
        }
    a.pl.mode = b.pl.mode = UHPC_PLATEN_VELOCITY;
    a.pl.speed = b.pl.speed = 0.05;
    uhpc_backend cpu, gpu;
    assert_int_equal(uhpc_backend_cpu(&cpu), 0);
    assert_int_equal(cpu.init(&cpu, &a), 0);
    if (!uhpc_gpu_available()) {
        assert_int_equal(uhpc_backend_gpu(&gpu), -1);
        fprintf(stderr, "SKIP: no CUDA device here; the GPU backend refused cleanly: %s\n",
                uhpc_error_message());
        uhpc_error_clear();
        cpu.destroy(&cpu);
        uhpc_sim_free(&a);
        uhpc_sim_free(&b);
        uhpc_scene_free(&sc);
        uhpc_scene_free(&sc2);
        exit(77);
    }
    assert_int_equal(uhpc_backend_gpu(&gpu), 0);
    assert_int_equal(gpu.init(&gpu, &b), 0);
    uhpc_reductions ra, rb;
    /* 1000 steps in advances of mixed lengths: whole CUDA graphs of 20 steps, the graph whose
     * last step writes the outputs, and steps enqueued one by one (1, 37, 63, 99) */
    static const int chunk[] = {100, 37, 63, 100, 1, 99, 100, 100, 200, 200};
    enum { NCH = sizeof chunk / sizeof chunk[0] };
    double t0 = uhpc_now();
    for (int k = 0; k < NCH; k++)
        assert_int_equal(cpu.advance(&cpu, chunk[k], &ra), 0);
    double t1 = uhpc_now();
    for (int k = 0; k < NCH; k++)
        assert_int_equal(gpu.advance(&gpu, chunk[k], &rb), 0);
    double t2 = uhpc_now();
    assert_int_equal(gpu.download(&gpu, &b), 0);
    size_t np = a.np, nb = a.nb;
    memset(P, 0, sizeof *P);
    P->ex = maxrel(a.x, b.x, 3 * np, 1e-3);
    P->ev = maxrel(a.v, b.v, 3 * np, 1e-3);
    P->ew = maxrel(a.w, b.w, 3 * np, 1.0);
    double es = 0, ed = 0, est = 0, eo = 0; /* est: the rest of the state; eo: outputs, energy */
    for (size_t q = 0; q < nb; q++) {
        const uhpc_bond_state *p = &a.bs[q], *r = &b.bs[q];
        double e1 = fabs(p->sigma - r->sigma) / (fabs(p->sigma) + 1e6);
        double e2 = fabs(p->d - r->d) / p->d;
        es = fmax(es, e1);
        ed = fmax(ed, e2);
        /* the GPU stores the state in another layout and recomputes the stored energy
         * (solver/cuda/gpu_backend.cu, BH_*): all of it must come back equal */
        double m3 = fabs(p->Mt) + fabs(p->Mb[0]) + fabs(p->Mb[1]) + fabs(p->Mb[2]) + 1e-9;
        for (int k = 0; k < 3; k++) {
            est = fmax(est, fabs(p->tau[k] - r->tau[k]) / (fabs(p->tau[k]) + 1e6));
            est = fmax(est, fabs(p->Mb[k] - r->Mb[k]) / m3);
            eo = fmax(eo, fabs(a.bond_fi[3 * q + k] - b.bond_fi[3 * q + k]) /
                              (fabs(a.bond_fi[3 * q + k]) + 1e-6));
            eo = fmax(eo, fabs(a.bond_tj[3 * q + k] - b.bond_tj[3 * q + k]) /
                              (fabs(a.bond_tj[3 * q + k]) + 1e-9));
        }
        est = fmax(est, fabs(p->Mt - r->Mt) / m3);
        est = fmax(est, fabs(p->cap - r->cap) / (fabs(p->cap) + 1e6));
        eo = fmax(eo, fabs(a.bond_e[q] - b.bond_e[q]) / (fabs(a.bond_e[q]) + 1e-12));
        if (isnan(eo))
            eo = INFINITY;
        if (isnan(est))
            est = INFINITY;
        P->flag_diff += p->flags != r->flags || p->n_fat_n != r->n_fat_n ||
                        p->n_fat_s != r->n_fat_s || p->break_mode != r->break_mode;
        P->fat += p->n_fat_n + p->n_fat_s;
        P->fat_gpu += r->n_fat_n + r->n_fat_s;
        P->fat_c += a.btype[q] == UHPC_BOND_ITZ ? p->n_fat_n : 0;
        P->broken += (p->flags & UHPC_BF_BROKEN) != 0;
    }
    P->es = es, P->ed = ed, P->est = est, P->eo = eo;
    P->ra = ra, P->rb = rb;
    P->same_pairs = a.nc == b.nc && !memcmp(a.ci, b.ci, a.nc * sizeof(int32_t)) &&
                    !memcmp(a.cj, b.cj, a.nc * sizeof(int32_t));
    P->ct = P->same_pairs ? maxrel(a.c_ft, b.c_ft, 3 * a.nc, 1e-6) : INFINITY;
    const char *tag = atomic ? (f32 ? "parity (atomic, float)" : "parity (atomic)")
                             : (f32 ? "parity (float outputs)" : "parity");
    printf("%s: %zu particles, %zu bonds, %lld CPU / %lld GPU neighbour rebuilds, %ld fatigue "
           "events CPU / %ld GPU (%ld normal events on compression-law bonds), %ld broken bonds\n",
           tag, np, nb, ra.rebuilds, rb.rebuilds, P->fat, P->fat_gpu, P->fat_c, P->broken);
    printf("%s: max relative difference after 1000 steps: x %.2e  v %.2e  w %.2e  sigma %.2e  "
           "d %.2e  bond flags differing %ld\n",
           tag, P->ex, P->ev, P->ew, es, ed, P->flag_diff);
    printf("%s: tau, moments, cap, axis %.2e; bond outputs and energies %.2e; contact histories "
           "%.2e; stored energy cpu %.17g gpu %.17g\n",
           tag, est, eo, P->ct, ra.ee, rb.ee);
    printf("%s: F_top cpu %.17g gpu %.17g; time cpu %.3f s gpu %.3f s\n", tag, ra.F_top, rb.F_top,
           t1 - t0, t2 - t1);
    cpu.destroy(&cpu);
    gpu.destroy(&gpu);
    uhpc_sim_free(&a);
    uhpc_sim_free(&b);
    uhpc_scene_free(&sc);
    uhpc_scene_free(&sc2);
}

/* double outputs (default): the GPU repeats the CPU's arithmetic, so 1e-9 relative (the required
 * bound) everywhere; in practice the bits agree */
static void test_parity(void **st)
{
    (void)st;
    parity P;
    run_parity(0, 0, &P);
    assert_true(P.ra.rebuilds > 0 && P.ra.rebuilds == P.rb.rebuilds);
    assert_true(P.fat > 0); /* the run exercised Eqs. 5-7 */
    assert_true(P.ex < 1e-9 && P.ev < 1e-9 && P.ew < 1e-9 && P.es < 1e-9 && P.ed < 1e-9);
    assert_true(P.est < 1e-9 && P.eo < 1e-9);
    assert_true(fabs(P.ra.ee - P.rb.ee) <= 1e-9 * fabs(P.ra.ee));
    assert_true(fabs(P.ra.ke - P.rb.ke) <= 1e-9 * fabs(P.ra.ke));
    assert_int_equal(P.flag_diff, 0);
    assert_true(P.same_pairs);
    assert_true(P.ct < 1e-9);
}

/* float outputs: every force and torque is rounded to 24 bits (2^-24 = 6e-8) once per step before
 * the double sums. The error is shown, not hidden: these bounds hold what a device run measured
 * (H100, docs/gpu.md "Accuracy against the CPU") with headroom, and say
 * where it goes. The net force on a particle is a small difference of its bonds' forces, so its
 * rounding error is far above 6e-8 and the velocities integrate it: v and w differ by ~1e-4
 * (measured 8.4e-5, 1.5e-4), above 1e-5 and above the 1e-9 required of the default path, which
 * is why float is not the default. Positions stay close (1.2e-11: relative to the position,
 * and the velocity error is integrated once more over only 1,000 steps of 5e-9 s), the bond
 * stresses too (3.7e-7), and the fatigue events, stored energy and platen force. */
static void test_parity_float_outputs(void **st)
{
    (void)st;
    parity P;
    run_parity(1, 0, &P);
    assert_true(P.fat > 0);
    assert_true(P.ex > 0); /* the float path really ran */
    assert_true(P.ex < 1e-9 && P.es < 1e-5);
    assert_true(P.ev < 1e-3 && P.ew < 1e-3);
    assert_true(labs(P.fat - P.fat_gpu) <= 0.02 * P.fat);
    assert_true(fabs(P.ra.ee - P.rb.ee) <= 1e-5 * fabs(P.ra.ee));
    assert_true(fabs(P.ra.F_top - P.rb.F_top) <= 1e-6 * fabs(P.ra.F_top));
}

/* atomic forces in double: the same arithmetic per bond, but each particle's sum is added in
 * the order the atomics arrive, which differs from the CPU's CSR order and from run to run.
 * Measured on the device (H100, docs/gpu.md "Accuracy against the CPU") after
 * 1,000 steps: positions 6.0e-15, bond normal stress 3.4e-10, the rest of the bond state
 * 2.5e-10, diameters 0: the required 1e-9 for positions and bond states holds, and is asserted.
 * The velocities (1.4e-8), angular velocities (2.6e-8), the last step's outputs (1.1e-7) and
 * the contact histories (7.4e-8) differ more than one rounding per sum and step would leave:
 * the run amplifies last-bit differences (a contact's Coulomb limit switches stick to slip on
 * them). Their bounds hold the measured levels with headroom; fatigue events and flags were
 * equal. The gather stays the default because it is bit-identical. */
static void test_parity_atomic(void **st)
{
    (void)st;
    parity P;
    run_parity(0, 1, &P);
    assert_true(P.ra.rebuilds > 0 && P.ra.rebuilds == P.rb.rebuilds);
    assert_true(P.fat > 0);
    assert_true(P.ex < 1e-9 && P.es < 1e-9 && P.ed < 1e-9 && P.est < 1e-9);
    assert_true(P.ev < 1e-6 && P.ew < 1e-6 && P.eo < 1e-5);
    assert_true(fabs(P.ra.ee - P.rb.ee) <= 1e-9 * fabs(P.ra.ee));
    assert_true(fabs(P.ra.F_top - P.rb.F_top) <= 1e-9 * fabs(P.ra.F_top));
    assert_int_equal(P.flag_diff, 0);
    assert_int_equal(P.fat, P.fat_gpu);
    assert_true(P.same_pairs);
    assert_true(P.ct < 1e-5);
}

/* atomic forces summed in float (gpu_forces = "atomic" with gpu_outputs = "float"): each
 * particle's sum itself is float. Measured (same run as above): positions 4.1e-11, velocities
 * 6.9e-5, angular velocities 4.7e-4 (3x the float outputs' 1.5e-4), bond normal stress 5.1e-7,
 * the rest of the state 1.0e-6, outputs 2.8e-3, contact histories 2.7e-4; fatigue events
 * equal. Bounded like the float outputs', except the angular velocities: the order of the float
 * atomics varies from run to run, and so does their error, with a long tail. Thirteen runs
 * (H100 and H200, docs/gpu.md) measured 2.2e-4 to 1.30e-3
 * (2.20, 2.35, 2.75, 3.01, 3.01, 4.23, 4.54, 4.85, 5.95, 7.05, 7.99, 12.3, 13.0 x 1e-4), so a
 * bound of 1e-3 would fail two of them; the bound is 5e-3. */
static void test_parity_atomic_float(void **st)
{
    (void)st;
    parity P;
    run_parity(1, 1, &P);
    assert_true(P.fat > 0);
    assert_true(P.ex > 0);
    assert_true(P.ex < 1e-9 && P.es < 1e-5);
    assert_true(P.ev < 1e-3 && P.ew < 5e-3);
    assert_true(labs(P.fat - P.fat_gpu) <= 0.02 * P.fat);
    assert_true(fabs(P.ra.ee - P.rb.ee) <= 1e-5 * fabs(P.ra.ee));
    assert_true(fabs(P.ra.F_top - P.rb.F_top) <= 1e-6 * fabs(P.ra.F_top));
}

/* A bad block size for the bond kernels (UHPC_GPU_BOND_TPB) is refused at init with a message
 * that names the variable, and leaves no backend behind; a good one runs. */
static void test_bad_bond_tpb(void **st)
{
    (void)st;
    uhpc_scene sc;
    uhpc_sim s;
    uhpc_error_clear();
    rng = 0x9e3779b97f4a7c15ULL;
    assert_int_equal(make_system(&sc, &s, 4), 0);
    uhpc_backend gpu;
    if (!uhpc_gpu_available()) {
        fprintf(stderr, "SKIP: no CUDA device here\n");
        uhpc_sim_free(&s);
        uhpc_scene_free(&sc);
        exit(77);
    }
    static const char *bad[] = {"48", "16", "512", "x"};
    for (int k = 0; k < 4; k++) {
        setenv("UHPC_GPU_BOND_TPB", bad[k], 1);
        assert_int_equal(uhpc_backend_gpu(&gpu), 0);
        assert_int_equal(gpu.init(&gpu, &s), -1);
        assert_non_null(strstr(uhpc_error_message(), "UHPC_GPU_BOND_TPB"));
        assert_null(gpu.impl);
        uhpc_error_clear();
    }
    setenv("UHPC_GPU_BOND_TPB", "128", 1);
    uhpc_reductions r;
    assert_int_equal(uhpc_backend_gpu(&gpu), 0);
    assert_int_equal(gpu.init(&gpu, &s), 0);
    assert_int_equal(gpu.advance(&gpu, 10, &r), 0);
    gpu.destroy(&gpu);
    unsetenv("UHPC_GPU_BOND_TPB");
    uhpc_sim_free(&s);
    uhpc_scene_free(&sc);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_parity), cmocka_unit_test(test_parity_float_outputs),
        cmocka_unit_test(test_parity_atomic), cmocka_unit_test(test_parity_atomic_float),
        cmocka_unit_test(test_bad_bond_tpb)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
