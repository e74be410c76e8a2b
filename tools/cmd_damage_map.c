/* uhpc damage-map SCENE.h5 --clinker X|segment.json|segment.csv --mapping FILE --out SCENE2.h5 */
#include "cli.h"
#include "uhpc/model.h"

#include <getopt.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *help =
    "usage: uhpc damage-map SCENE.h5 --out SCENE2.h5 [--clinker X|segment.json|segment.csv]\n"
    "                       [--mapping MAPPING.json] [--json] [--quiet]\n\n"
    "Writes per-bond damaging factors delta_n, delta_s (Eqs. 7, 10) into a copy of the scene from\n"
    "clinker ratios: binder bonds use the mean local ratio of their two particles (the scene's\n"
    "binder property field from uhpc pack), ITZ bonds their binder particle's; particles without a\n"
    "local ratio use --clinker. Aggregate bonds stay elastic. The mapping is affine and clamped:\n"
    "delta(x) = clamp(delta0 + k (x - x_ref), delta_min, delta_max) (docs/damage-map.md).\n\n"
    "example: uhpc damage-map scene.h5 --clinker seg/segment.json --mapping map.json --out s2.h5\n";

int uhpc_cmd_damage_map(int argc, char **argv)
{
    const char *cmd = "damage-map";
    static const struct option opts[] = {{"clinker", required_argument, 0, 'c'},
                                         {"mapping", required_argument, 0, 'm'},
                                         {"out", required_argument, 0, 'o'},
                                         {"json", no_argument, 0, 'j'},
                                         {"quiet", no_argument, 0, 'q'},
                                         {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    const char *clinker = NULL, *mapping = NULL, *out = NULL;
    int json = 0, c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'c':
            clinker = optarg;
            break;
        case 'm':
            mapping = optarg;
            break;
        case 'o':
            out = optarg;
            break;
        case 'j':
            json = 1;
            break;
        case 'q':
            uhpc_quiet = 1;
            break;
        case 'h':
            fputs(help, stdout);
            return 0;
        default:
            return uhpc_cli_usage_error(cmd, "bad option");
        }
    }
    if (optind >= argc)
        return uhpc_cli_usage_error(cmd, "missing SCENE.h5");
    if (!out)
        return uhpc_cli_usage_error(cmd, "missing --out SCENE2.h5");
    const char *in = argv[optind];
    uhpc_damage_mapping m;
    uhpc_damage_mapping_default(&m);
    double x = NAN;
    if (mapping && uhpc_damage_mapping_load(mapping, &m))
        return uhpc_cli_fail(cmd);
    if (clinker && uhpc_clinker_source(clinker, &x))
        return uhpc_cli_fail(cmd);
    uhpc_scene s;
    if (uhpc_scene_read(&s, in))
        return uhpc_cli_fail(cmd);
    uhpc_damage_map_stats st;
    if (uhpc_damage_map_apply(&s, &m, x, &st)) {
        uhpc_scene_free(&s);
        return uhpc_cli_fail(cmd);
    }
    size_t len = strlen(s.command_line);
    snprintf(s.command_line + len, sizeof s.command_line - len, " | uhpc damage-map %s%s%s", in,
             clinker ? " --clinker " : "", clinker ? clinker : "");
    int rc = uhpc_scene_write(&s, out);
    uhpc_scene_free(&s);
    if (rc)
        return uhpc_cli_fail(cmd);
    if (json) {
        json_t *o = json_pack("{s:s,s:f,s:{s:I,s:I},s:f,s:f,s:f,s:I}", "scene", out,
                              "clinker_ratio_global", isnan(x) ? -1.0 : x, "bonds_set", "binder",
                              (json_int_t)st.bonds_set[UHPC_BOND_BINDER], "itz",
                              (json_int_t)st.bonds_set[UHPC_BOND_ITZ], "delta_n_min",
                              st.delta_n_min, "delta_n_max", st.delta_n_max, "delta_n_mean",
                              st.delta_n_mean, "particles_without_field",
                              (json_int_t)st.particles_without_field);
        char *t = json_dumps(o, JSON_INDENT(2) | JSON_PRESERVE_ORDER);
        puts(t);
        free(t);
        json_decref(o);
    } else if (!uhpc_quiet) {
        printf("%s: delta_n set on %zu binder and %zu ITZ bonds (%.3g .. %.3g, mean %.3g)\n", out,
               st.bonds_set[0], st.bonds_set[1], st.delta_n_min, st.delta_n_max, st.delta_n_mean);
    }
    return 0;
}
