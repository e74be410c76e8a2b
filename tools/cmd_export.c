/* uhpc export SCENE.h5 --out FILE [--format lammps|lammps-bpm|vtu]
 * uhpc export grains SCENE.h5 --out FILE.stl|FILE.vtu [--meshes DIR|FILE]... */
#include "cli.h"
#include "uhpc/export.h"
#include "uhpc/geometry.h"
#include "uhpc/scene.h"

#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *export_help =
    "usage: uhpc export SCENE.h5 --out FILE [--format lammps|lammps-bpm|vtu]\n"
    "       uhpc export grains SCENE.h5 --out FILE.stl|FILE.vtu [--meshes DIR|FILE]...\n\n"
    "Write the scene's particles and bonds as ASCII for other codes (docs/export.md);\n"
    "`uhpc export grains --help` for the placed grains as surface meshes.\n\n"
    "--out FILE        the file to write\n"
    "--format F        lammps: LAMMPS data file, atom_style hybrid sphere bond, units si\n"
    "                  (atoms with diameter and density, bonds typed binder/itz/aggregate);\n"
    "                  lammps-bpm: the same for atom_style bpm/sphere (LAMMPS BPM package);\n"
    "                  vtu: VTK XML unstructured grid (vertex per particle, line per bond)\n"
    "                  default: from --out's extension (.data, .lmp: lammps; .vtu: vtu)\n"
    "--quiet           no progress output\n\n"
    "example: uhpc export small.h5 --out small.data && uhpc export small.h5 --out small.vtu\n";

static int ends_with(const char *s, const char *suf)
{
    size_t n = strlen(s), m = strlen(suf);
    return n >= m && !strcmp(s + n - m, suf);
}

static const char *grains_help =
    "usage: uhpc export grains SCENE.h5 --out FILE.stl|FILE.vtu [--meshes DIR|FILE]...\n\n"
    "Write the grains placed by uhpc pack (the scene's /grains) as surface meshes in the\n"
    "specimen, in metres: each grain's library mesh under its stored scale, rotation and\n"
    "position (docs/export.md).\n\n"
    "--out FILE        the file to write\n"
    "--format F        stl: binary STL, one closed shell per grain, in grain order;\n"
    "                  vtu: VTK XML unstructured grid of triangles, cell fields grain (index\n"
    "                  in /grains, = the particles' grain) and mesh (library index)\n"
    "                  default: from --out's extension (.stl, .vtu)\n"
    "--meshes DIR|FILE the grain library the scene was packed with (repeatable); default: the\n"
    "                  mesh files recorded in the scene; each recorded mesh is found by its\n"
    "                  SHA-256\n"
    "--mesh-units U    m|mm|um, units of the mesh files as given to uhpc pack (default mm)\n"
    "--repair, --force as given to uhpc pack\n"
    "--quiet           no summary line\n\n"
    "example: uhpc export grains s.h5 --meshes data/grains --out s-grains.stl\n";

static int export_grains(int argc, char **argv)
{
    const char *cmd = "export grains", *out = NULL, *fmt = NULL;
    int json = 0, c, rc = 2;
    uhpc_mesh_opts mo = {.unit = 1e-3};
    const char **mpaths = calloc((size_t)argc + 1, sizeof *mpaths);
    size_t nm = 0;
    if (!mpaths)
        return uhpc_error_set(UHPC_ENOMEM, "out of memory"), uhpc_cli_fail(cmd);
    static const struct option opts[] = {{"out", required_argument, 0, 'o'},
                                         {"format", required_argument, 0, 'f'},
                                         {"meshes", required_argument, 0, 'm'},
                                         {"mesh-units", required_argument, 0, 'u'},
                                         {"repair", no_argument, 0, 'R'},
                                         {"force", no_argument, 0, 'F'},
                                         {"quiet", no_argument, 0, 'q'},
                                         {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    optind = 1;
    while ((c = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'o':
            out = optarg;
            break;
        case 'f':
            fmt = optarg;
            break;
        case 'm':
            mpaths[nm++] = optarg;
            break;
        case 'u':
            if (uhpc_mesh_units_parse(optarg, &mo.unit)) {
                rc = uhpc_cli_fail(cmd);
                goto done;
            }
            break;
        case 'R':
            mo.repair = 1;
            break;
        case 'F':
            mo.force = 1;
            break;
        default: {
            int r = uhpc_cli_tail_opt(cmd, grains_help, c, &json);
            if (r != UHPC_CLI_NEXT) {
                rc = r;
                goto done;
            }
        }
        }
    }
    if (optind != argc - 1) {
        rc = uhpc_cli_usage_error(cmd, "expected one scene file");
        goto done;
    }
    if (!out) {
        rc = uhpc_cli_usage_error(cmd, "--out FILE is required");
        goto done;
    }
    if (!fmt)
        fmt = ends_with(out, ".stl") || ends_with(out, ".STL") ? "stl"
              : ends_with(out, ".vtu")                         ? "vtu"
                                                               : NULL;
    if (!fmt) {
        rc = uhpc_cli_usage_error(
            cmd, "%s: cannot tell the format from the extension; give --format stl or vtu", out);
        goto done;
    }
    if (strcmp(fmt, "stl") && strcmp(fmt, "vtu")) {
        rc = uhpc_cli_usage_error(cmd, "--format \"%s\": expected stl or vtu", fmt);
        goto done;
    }
    uhpc_grains_export_info info;
    if (uhpc_export_grains(argv[optind], mpaths, nm, &mo, out,
                           strcmp(fmt, "stl") ? UHPC_GRAINS_VTU : UHPC_GRAINS_STL, &info)) {
        rc = uhpc_cli_fail(cmd);
        goto done;
    }
    if (!uhpc_quiet)
        printf("%s: %zu grains, %zu triangles, %.6g mm^3 (%s)\n", out, info.grains, info.triangles,
               info.volume * 1e9, fmt);
    rc = 0;
done:
    free(mpaths);
    return rc;
}

int uhpc_cmd_export(int argc, char **argv)
{
    if (argc > 1 && !strcmp(argv[1], "grains"))
        return export_grains(argc - 1, argv + 1);
    const char *cmd = "export", *out = NULL, *fmt = NULL;
    int json = 0;
    static const struct option opts[] = {{"out", required_argument, 0, 'o'},
                                         {"format", required_argument, 0, 'f'},
                                         {"quiet", no_argument, 0, 'q'},
                                         {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    int c;
    while ((c = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'o':
            out = optarg;
            break;
        case 'f':
            fmt = optarg;
            break;
        default: {
            int r = uhpc_cli_tail_opt(cmd, export_help, c, &json);
            if (r != UHPC_CLI_NEXT)
                return r;
        }
        }
    }
    if (optind != argc - 1)
        return uhpc_cli_usage_error(cmd, "expected one scene file");
    if (!out)
        return uhpc_cli_usage_error(cmd, "--out FILE is required");
    if (!fmt)
        fmt = ends_with(out, ".vtu")                              ? "vtu"
              : ends_with(out, ".data") || ends_with(out, ".lmp") ? "lammps"
                                                                  : NULL;
    if (!fmt)
        return uhpc_cli_usage_error(cmd,
                                    "%s: cannot tell the format from the extension; give "
                                    "--format lammps, lammps-bpm or vtu",
                                    out);
    if (strcmp(fmt, "lammps") && strcmp(fmt, "lammps-bpm") && strcmp(fmt, "vtu"))
        return uhpc_cli_usage_error(cmd, "--format \"%s\": expected lammps, lammps-bpm or vtu",
                                    fmt);
    uhpc_scene s;
    if (uhpc_scene_read(&s, argv[optind]))
        return uhpc_cli_fail(cmd);
    int rc = !strcmp(fmt, "vtu") ? uhpc_export_vtu(&s, out)
                                 : uhpc_export_lammps(&s, out, !strcmp(fmt, "lammps-bpm"));
    if (!rc && !uhpc_quiet)
        printf("%s: %zu particles, %zu bonds (%s)\n", out, s.np, s.nb, fmt);
    uhpc_scene_free(&s);
    return rc ? uhpc_cli_fail(cmd) : 0;
}
