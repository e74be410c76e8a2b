/* Solver throughput on simple-cubic lattice cubes of ~5k, ~50k and ~327k particles (the paper's
 * scene has 326,812): steps/s, particle and bond updates/s, and the exponent b of
 * time/step ~ N^b from a log-log least-squares fit (gsl_fit_linear).
 * usage: bench_solver [threads] [steps_scale]   (default 2 threads, scale 1) */
#include "backend.h"
#include "cpu_loop.h"
#include "state.h"
#include "uhpc/core.h"
#include "uhpc/scene.h"

#include <gsl/gsl_fit.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

int main(int argc, char **argv)
{
    int threads = argc > 1 ? atoi(argv[1]) : 2;
    double scale = argc > 2 ? atof(argv[2]) : 1.0;
    uhpc_cpu_set_threads(threads);
    const int edge[3] = {17, 37, 69};
    const int steps[3] = {400, 60, 12};
    double lx[3], ly[3];
    printf("threads %d\n%10s %10s %8s %12s %14s %14s\n", uhpc_cpu_threads(), "particles", "bonds",
           "steps", "steps/s", "particle-upd/s", "bond-upd/s");
    for (int q = 0; q < 3; q++) {
        double d = 0.48e-3;
        uhpc_lattice_spec sp = {.shape = UHPC_SPECIMEN_PRISM,
                                .dims = {edge[q] * d, edge[q] * d, edge[q] * d},
                                .diameter = d,
                                .bond_ratio = 1.0};
        uhpc_scene s;
        uhpc_sim sim;
        if (uhpc_scene_lattice(&s, &sp) || uhpc_sim_init(&sim, &s, 0, 0.1 * d, 0, 1)) {
            fprintf(stderr, "bench: %s\n", uhpc_error_message());
            return 1;
        }
        sim.dt = 0.25 * uhpc_sim_dt_critical(&sim);
        sim.pl.mode = UHPC_PLATEN_VELOCITY; /* compress so that bonds and contacts carry load */
        sim.pl.speed = 0.1;
        uhpc_backend be;
        uhpc_backend_cpu(&be);
        be.init(&be, &sim);
        uhpc_reductions r;
        be.advance(&be, 2, &r); /* warm-up */
        int n = (int)(steps[q] * scale);
        n = n < 1 ? 1 : n;
        double t0 = uhpc_now();
        if (be.advance(&be, n, &r)) {
            fprintf(stderr, "bench: %s\n", uhpc_error_message());
            return 1;
        }
        double t = uhpc_now() - t0;
        printf("%10zu %10zu %8d %12.1f %14.4g %14.4g\n", s.np, s.nb, n, n / t, n * s.np / t,
               n * s.nb / t);
        lx[q] = log((double)s.np);
        ly[q] = log(t / n);
        be.destroy(&be);
        uhpc_sim_free(&sim);
        uhpc_scene_free(&s);
    }
    double c0, c1, cov00, cov01, cov11, ss;
    gsl_fit_linear(lx, 1, ly, 1, 3, &c0, &c1, &cov00, &cov01, &cov11, &ss);
    printf("scaling exponent b (time/step ~ N^b): %.3f\n", c1);
    return 0;
}
