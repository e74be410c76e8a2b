/* Direct-stiffness (linearisation) benchmark for uhpc calibrate's initial estimate:
 *   bench_dsm --scene SCENE.h5 [--tol T ...]
 * Solves the scene's linear network once per GMRES tolerance and prints the time, iterations,
 * residual, network modulus and the linearised strength, so that the tolerance's effect on the
 * estimate and the cost can be read side by side (docs/benchmarks.md). */
#include "uhpc/core.h"
#include "uhpc/model.h"
#include "uhpc/scene.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int main(int argc, char **argv)
{
    const char *scene = NULL;
    double tols[16];
    int nt = 0;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--scene") && i + 1 < argc)
            scene = argv[++i];
        else if (!strcmp(argv[i], "--tol") && i + 1 < argc && nt < 16)
            tols[nt++] = atof(argv[++i]);
    }
    if (!scene) {
        fprintf(stderr, "usage: bench_dsm --scene SCENE.h5 [--tol T ...]\n");
        return 2;
    }
    if (!nt)
        tols[nt++] = 1e-10;
    uhpc_scene sc;
    if (uhpc_scene_read(&sc, scene)) {
        fprintf(stderr, "bench_dsm: %s\n", uhpc_error_message());
        return 2;
    }
    printf("bench_dsm: %s, %zu particles, %zu bonds\n", scene, sc.np, sc.nb);
    printf("  %-8s %9s %7s %6s %10s %12s %14s\n", "tol", "seconds", "iters", "passes", "residual",
           "modulus GPa", "strength MPa");
    for (int k = 0; k < nt; k++) {
        uhpc_dsm_opts o;
        uhpc_dsm_opts_default(&o);
        o.tol = tols[k];
        uhpc_dsm_result r;
        memset(&r, 0, sizeof r);
        double t0 = uhpc_now();
        int rc = uhpc_dsm_solve(&sc, &o, &r);
        double t1 = uhpc_now();
        if (rc) {
            printf("  %-8.0e %9.1f failed: %s\n", tols[k], t1 - t0, uhpc_error_message());
            continue;
        }
        printf("  %-8.0e %9.1f %7d %6d %10.2e %12.3f %14.2f\n", tols[k], t1 - t0, r.iterations,
               r.passes, r.residual, r.modulus_pa / 1e9,
               uhpc_dsm_strength_limit(&sc, &r, 0.05, UHPC_DSM_LIMIT_BREAK) / 1e6);
        fflush(stdout);
        uhpc_dsm_result_free(&r);
    }
    uhpc_scene_free(&sc);
    return 0;
}
