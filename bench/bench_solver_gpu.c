/* GPU solver benchmark. One command on the GPU machine:
 *   bench_solver_gpu [--scene SCENE.h5 | --lattice NX] [--steps N] [--cpu-steps N]
 *                    [--only gather|gather-f32|atomic|atomic-f32]
 * Times the CPU backend (all host threads) and the GPU backend in its two force-accumulation
 * variants (CSR gather, gpu_forces = "atomic"), each with double and float outputs
 * (gpu_outputs = "float"), on the same scene in the same run, counts the bytes each step must
 * move, and compares the achieved bandwidth with the measured device-to-device copy. */
#include "uhpc/core.h"
#include "uhpc/scene.h"

#include "../solver/backend.h"
#include "../solver/state.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

double uhpc_gpu_copy_bandwidth(size_t bytes, int reps);
const char *uhpc_gpu_name(void);

static int setup(uhpc_sim *s, const uhpc_scene *sc)
{
    if (uhpc_sim_init(s, sc, sc->dt > 0 ? sc->dt : 4e-9, 0.05 * 2 * sc->radius[0], 0.0, 1))
        return -1;
    /* compress at a constant speed so bonds load, contacts form and lists are rebuilt */
    s->pl.mode = UHPC_PLATEN_VELOCITY;
    s->pl.speed = 0.02;
    return 0;
}

/* f32: bond and contact outputs in float (uhpc_sim.out_f32); atomic: uhpc_sim.gpu_atomic */
static double run(const char *backend, const uhpc_scene *sc, long steps, int f32, int atomic,
                  uhpc_reductions *r)
{
    uhpc_sim s;
    uhpc_backend b;
    if (setup(&s, sc))
        return -1;
    s.out_f32 = f32;
    s.gpu_atomic = atomic;
    int rc = !strcmp(backend, "cpu") ? uhpc_backend_cpu(&b) : uhpc_backend_gpu(&b);
    if (rc || b.init(&b, &s)) {
        uhpc_sim_free(&s);
        return -1;
    }
    long warm = steps / 10 > 0 ? steps / 10 : 1;
    if (b.advance(&b, warm, r))
        return -1;
    double t0 = uhpc_now();
    long done = 0;
    while (done < steps) {
        long k = steps - done < 1000 ? steps - done : 1000;
        if (b.advance(&b, k, r))
            return -1;
        done += k;
    }
    double el = uhpc_now() - t0;
    b.destroy(&b);
    uhpc_sim_free(&s);
    return steps / el;
}

/* one line of the table: steps/s, bond updates/s, ratio to the CPU run (0 without one) */
static void row(const char *name, double sps, double nb, double cpu)
{
    printf("  %-22s %12.1f %16.3e %12.2f\n", name, sps, sps * nb, cpu > 0 ? sps / cpu : 0);
}

int main(int argc, char **argv)
{
    const char *scene = NULL;
    int nx = 40;
    long steps = 2000, cpu_steps = 50;
    const char *only = NULL; /* one GPU variant and no table (for a profiler) */
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--scene") && i + 1 < argc)
            scene = argv[++i];
        else if (!strcmp(argv[i], "--lattice") && i + 1 < argc)
            nx = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--steps") && i + 1 < argc)
            steps = atol(argv[++i]);
        else if (!strcmp(argv[i], "--cpu-steps") && i + 1 < argc)
            cpu_steps = atol(argv[++i]);
        else if (!strcmp(argv[i], "--only") && i + 1 < argc)
            only = argv[++i];
        else {
            fprintf(stderr, "bench_solver_gpu: unknown or incomplete option '%s'\n", argv[i]);
            return 2;
        }
    }
    uhpc_scene sc;
    if (scene) {
        if (uhpc_scene_read(&sc, scene)) {
            fprintf(stderr, "bench: %s\n", uhpc_error_message());
            return 2;
        }
    } else {
        uhpc_lattice_spec ls = {.shape = UHPC_SPECIMEN_PRISM,
                                .dims = {nx * 0.48e-3, nx * 0.48e-3, nx * 0.48e-3},
                                .diameter = 0.48e-3,
                                .bond_ratio = 1.0};
        if (uhpc_scene_lattice(&sc, &ls))
            return 2;
    }
    uhpc_reductions r;
    if (only) {
        int f32 = strstr(only, "f32") != NULL, atomic = !strncmp(only, "atomic", 6);
        double sps = run("gpu", &sc, steps, f32, atomic, &r);
        printf("bench: %s %.1f steps/s\n", only, sps);
        uhpc_scene_free(&sc);
        return sps > 0 ? 0 : 1;
    }
    double cpu = cpu_steps > 0 ? run("cpu", &sc, cpu_steps, 0, 0, &r) : 0;
    /* the variants, each a run of its own on the same scene; env: settings for that run only */
    static const struct {
        const char *name;
        int f32, atomic;
        const char *env[2][2];
    } var[] = {
        {"gpu gather (CSR)", 0, 0, {{NULL}}},
        {"gpu gather, no fuse", 0, 0, {{"UHPC_GPU_FUSE", "0"}}}, /* kick-drift kernel of its own */
        {"gpu gather, no cond", 0, 0, {{"UHPC_GPU_COND", "0"}}}, /* rebuild chain as no-ops */
        {"gpu gather, minb 3", 0, 0, {{"UHPC_GPU_BOND_MINB", "3"}}},
        {"gpu gather, f32 out", 1, 0, {{NULL}}},
        {"gpu atomic", 0, 1, {{NULL}}},
        {"gpu atomic, f32", 1, 1, {{NULL}}},
        /* the j-end warp sums (default off: measured slower) */
        {"gpu atomic, dedup", 0, 1, {{"UHPC_GPU_DEDUP", "1"}}},
        {"gpu atomic f32 dedup", 1, 1, {{"UHPC_GPU_DEDUP", "1"}}},
        {"gpu atomic, no cond", 0, 1, {{"UHPC_GPU_COND", "0"}}},
        {"gpu atomic, minb 3", 0, 1, {{"UHPC_GPU_BOND_MINB", "3"}}},
        {"gpu atomic, no overlap", 0, 1, {{"UHPC_GPU_OVERLAP", "0"}}}, /* contacts after bonds */
        {"gpu atomic, no soa", 0, 1, {{"UHPC_GPU_SOA", "0"}}}, /* [f | t] accumulator records */
        {"gpu atomic f32 no ovl", 1, 1, {{"UHPC_GPU_OVERLAP", "0"}}},
        {"gpu gather, no overlap", 0, 0, {{"UHPC_GPU_OVERLAP", "0"}}},
        /* block size of the bond kernels (default 64) */
        {"gpu atomic, bond tpb 256", 0, 1, {{"UHPC_GPU_BOND_TPB", "256"}}},
        {"gpu atomic, bond tpb 128", 0, 1, {{"UHPC_GPU_BOND_TPB", "128"}}},
        {"gpu atomic, bond tpb 32", 0, 1, {{"UHPC_GPU_BOND_TPB", "32"}}},
        {"gpu atomic f32 tpb 256", 1, 1, {{"UHPC_GPU_BOND_TPB", "256"}}},
        {"gpu gather, bond tpb 256", 0, 0, {{"UHPC_GPU_BOND_TPB", "256"}}},
    };
    enum { NV = sizeof var / sizeof var[0] };
    double sps[NV];
    for (int k = 0; k < NV; k++) {
        for (int e = 0; e < 2 && var[k].env[e][0]; e++)
            setenv(var[k].env[e][0], var[k].env[e][1], 1);
        sps[k] = run("gpu", &sc, steps, var[k].f32, var[k].atomic, &r);
        for (int e = 0; e < 2 && var[k].env[e][0]; e++)
            unsetenv(var[k].env[e][0]);
        if (sps[k] < 0) {
            fprintf(stderr, "bench: %s: %s\n", var[k].name, uhpc_error_message());
            return 1;
        }
    }
    /* the rows the summary below compares */
    double gat = sps[0], gat3 = sps[3], gatf = sps[4], ato = sps[5], atof = sps[6];
    long long nc = 0;
    {
        /* contacts at the end of the gather run are what the next runs see too */
        uhpc_sim s;
        setup(&s, &sc);
        nc = (long long)s.nc;
        uhpc_sim_free(&s);
    }
    double np = (double)sc.np, nb = (double)sc.nb;
    /* Bytes that must move per step in the gather variant, each array element once (the layout
     * of solver/cuda/gpu_backend.cu, BH_*). Not counted: the particle data each bond and contact
     * reads for its two ends (x, v, w, R), which mostly hit in L2. */
    double per_bond = 8 + 1 + 24 + 4 /* ids, type, delta_n/delta_s/L_init, flags */
                      + 80 + 64      /* state: 10 doubles read, 8 written (d, cap on events) */
                      + 72;          /* outputs [ti | fi | tj] */
    double per_bond_gather = 2 * (4 + 48); /* two ends: index + force + torque */
    /* ids, history r+w (written only where it changed: at most), outputs, gather; the pair
     * energies are written only on the last step of an advance */
    double per_contact = 8 + 48 + 72 + 2 * (4 + 48);
    /* per particle and step within an advance, the kick and drift fused into the gather (the
     * state handed over in registers): CSR offsets 16, the particle record (x, v, w, R, 1/m,
     * 1/I: 96 B) read and written whole 192, x_ref 24, phase 1, wall histories read 48 (written
     * only where they changed); force, torque, wall forces and energies are stored only on the
     * last step; no previous positions (the bond kinematics recomputes the previous axis,
     * laws/bond_common.h) */
    double per_particle = 16 + 192 + 24 + 1 + 48;
    double bytes = nb * (per_bond + per_bond_gather) + (double)nc * per_contact + np * per_particle;
    /* float outputs: 36 of the 72 B written per bond and contact, 24 of the 48 B read per end */
    double bytes_f = bytes - (nb + (double)nc) * (36 + 2 * 24);
    /* atomic variant: no outputs, no CSR gather; each particle's accumulator is read and zeroed
     * (48 B each way in double, 32 B in float) instead of its CSR offsets (16 B); the atomics
     * themselves work in L2 (the accumulators are 16 MB at paper scale) */
    double bytes_a = nb * (per_bond - 72) + (double)nc * (8 + 48) + np * (per_particle - 16);
    double bytes_ad = bytes_a + np * 96, bytes_af = bytes_a + np * 64;
    double bw = uhpc_gpu_copy_bandwidth((size_t)1 << 30, 20);
    printf("bench: %s, %.0f particles, %.0f bonds, %lld contacts (%.2f bonds/particle)\n",
           uhpc_gpu_name(), np, nb, nc, nb / np);
    printf("  %-22s %12s %16s %12s\n", "variant", "steps/s", "bond updates/s", "vs CPU");
    if (cpu > 0)
        row("cpu (host threads)", cpu, nb, cpu);
    for (int k = 0; k < NV; k++)
        row(var[k].name, sps[k], nb, cpu);
    printf("  bytes per bond per step counted: %.0f; per contact %.0f; per particle %.0f; bytes "
           "per step %.3e\n",
           per_bond + per_bond_gather, per_contact, per_particle, bytes);
    double best = gat > gat3 ? gat : gat3;
    printf("  achieved bandwidth (best gather) %.0f GB/s vs device-to-device copy %.0f GB/s "
           "(%.0f%%); copy-bandwidth floor %.0f steps/s\n",
           bytes * best / 1e9, bw / 1e9, 100 * bytes * best / bw, bw / bytes);
    printf("  float outputs: bytes per step %.3e, achieved %.0f GB/s (%.0f%%), copy-bandwidth "
           "floor %.0f steps/s; %.3fx the double gather\n",
           bytes_f, bytes_f * gatf / 1e9, 100 * bytes_f * gatf / bw, bw / bytes_f, gatf / gat);
    printf("  atomic: bytes per step %.3e, achieved %.0f GB/s (%.0f%%), copy-bandwidth floor %.0f "
           "steps/s; %.3fx the double gather\n",
           bytes_ad, bytes_ad * ato / 1e9, 100 * bytes_ad * ato / bw, bw / bytes_ad, ato / gat);
    printf("  atomic, f32: bytes per step %.3e, achieved %.0f GB/s (%.0f%%), copy-bandwidth floor "
           "%.0f steps/s; %.3fx the double gather\n",
           bytes_af, bytes_af * atof / 1e9, 100 * bytes_af * atof / bw, bw / bytes_af, atof / gat);
    uhpc_scene_free(&sc);
    return 0;
}
