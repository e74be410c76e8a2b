/* A program outside the uhpc tree, built against an installed uhpc: makes a 16-particle lattice,
 * writes it with its XDMF view, runs a static test on it and prints the version and strength. */
#include <uhpc/core.h>
#include <uhpc/scene.h>
#include <uhpc/solver.h>

#include <stdio.h>

int main(int argc, char **argv)
{
    if (argc != 3) {
        fprintf(stderr, "usage: consumer DIR PARAMS.json\n");
        return 2;
    }
    char scene[4096], xmf[4096], res[4096];
    snprintf(scene, sizeof scene, "%s/lat.h5", argv[1]);
    snprintf(xmf, sizeof xmf, "%s/lat.xmf", argv[1]);
    snprintf(res, sizeof res, "%s/res.h5", argv[1]);
    uhpc_scene s;
    uhpc_lattice_spec ls = {.shape = UHPC_SPECIMEN_PRISM,
                            .dims = {0.96e-3, 0.96e-3, 1.92e-3},
                            .diameter = 0.48e-3,
                            .bond_ratio = 1.0};
    if (uhpc_scene_lattice(&s, &ls) || uhpc_scene_write(&s, scene) ||
        uhpc_scene_write_xdmf(&s, scene, xmf)) {
        fprintf(stderr, "consumer: %s\n", uhpc_error_message());
        return 1;
    }
    size_t np = s.np, nb = s.nb;
    uhpc_scene_free(&s);
    uhpc_run_opts o = {.scene_path = scene,
                       .out_path = res,
                       .params_path = argv[2],
                       .protocol = UHPC_PROTOCOL_STATIC,
                       .device = UHPC_DEVICE_CPU,
                       .quiet = 1,
                       .command_line = "consumer"};
    uhpc_run_summary sum;
    if (uhpc_run(&o, &sum)) {
        fprintf(stderr, "consumer: %s\n", uhpc_error_message());
        return 1;
    }
    printf("version %s particles %zu bonds %zu strength_pa %.6g\n", uhpc_version(), np, nb,
           sum.strength_pa);
    return 0;
}
