/* uhpc export SCENE.h5 --out FILE [--format lammps|lammps-bpm|vtu] */
#include "cli.h"
#include "uhpc/export.h"
#include "uhpc/scene.h"

#include <getopt.h>
#include <stdio.h>
#include <string.h>

static const char *export_help =
    "usage: uhpc export SCENE.h5 --out FILE [--format lammps|lammps-bpm|vtu]\n\n"
    "Write the scene's particles and bonds as ASCII for other codes (docs/export.md).\n\n"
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

int uhpc_cmd_export(int argc, char **argv)
{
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
