/* uhpc scene info FILE [--json] | uhpc scene lattice --out FILE [options] */
#include "cli.h"
#include "uhpc/scene.h"

#include <getopt.h>
#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *scene_help =
    "usage: uhpc scene info SCENE.h5 [--json]\n"
    "       uhpc scene lattice --out SCENE.h5 [--specimen cylinder:D,H|prism:X,Y,Z]\n"
    "                          [--particle-diameter D] [--bond-ratio R]\n\n"
    "info     counts of particles per phase and bonds per type, specimen shape and size\n"
    "         (--json: also the platen positions and the program that wrote the file)\n"
    "lattice  a simple-cubic bonded lattice (binder phase) for analytic checks\n\n"
    "--out FILE              the scene file to write (HDF5; required for lattice)\n"
    "--specimen S            cylinder:D,H or prism:X,Y,Z in mm (default cylinder:4.8,9.6)\n"
    "--particle-diameter D   particle diameter and lattice spacing in mm (default 0.48)\n"
    "--bond-ratio R          bond diameter / particle diameter (default 1)\n"
    "--json                  print the summary as JSON on stdout\n"
    "--quiet                 no progress output\n\n"
    "example: uhpc scene lattice --out lat.h5 --specimen cylinder:4.8,9.6 && uhpc scene info "
    "lat.h5\n";

static json_t *scene_summary(const uhpc_scene *s, const char *path)
{
    size_t nph[UHPC_NPHASES] = {0}, nbt[UHPC_NBONDTYPES] = {0};
    for (size_t i = 0; i < s->np; i++)
        nph[s->phase[i]]++;
    for (size_t b = 0; b < s->nb; b++)
        nbt[s->btype[b]]++;
    json_t *o = json_object(), *p = json_object(), *b = json_object();
    json_object_set_new(o, "file", json_string(path));
    json_object_set_new(o, "particles", p);
    json_object_set_new(o, "bonds", b);
    for (int k = 0; k < UHPC_NPHASES; k++)
        json_object_set_new(p, uhpc_phase_names[k], json_integer((json_int_t)nph[k]));
    for (int k = 0; k < UHPC_NBONDTYPES; k++)
        json_object_set_new(b, uhpc_bond_type_names[k], json_integer((json_int_t)nbt[k]));
    json_object_set_new(o, "specimen",
                        json_pack("{s:s,s:[f,f,f],s:f,s:f}", "shape",
                                  s->shape == UHPC_SPECIMEN_CYLINDER ? "cylinder" : "prism",
                                  "dims_m", s->dims[0], s->dims[1], s->dims[2], "z_bottom_m",
                                  s->z_bottom, "z_top_m", s->z_top));
    json_object_set_new(o, "created_by", json_string(s->created_by));
    return o;
}

int uhpc_cmd_scene(int argc, char **argv)
{
    const char *cmd = "scene";
    if (argc < 2 || !strcmp(argv[1], "--help") || !strcmp(argv[1], "-h")) {
        fputs(scene_help, argc < 2 ? stderr : stdout);
        fputs(UHPC_CLI_HELP_FOOTER, argc < 2 ? stderr : stdout);
        return argc < 2 ? 2 : 0;
    }
    const char *sub = argv[1];
    int json = 0;
    const char *out = NULL, *spec = "cylinder:4.8,9.6";
    double dmm = 0.48, ratio = 1.0;
    static const struct option opts[] = {{"json", no_argument, 0, 'j'},
                                         {"out", required_argument, 0, 'o'},
                                         {"specimen", required_argument, 0, 's'},
                                         {"particle-diameter", required_argument, 0, 'd'},
                                         {"bond-ratio", required_argument, 0, 'r'},
                                         {"quiet", no_argument, 0, 'q'},
                                         {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    optind = 2;
    int c;
    while ((c = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'o':
            out = optarg;
            break;
        case 's':
            spec = optarg;
            break;
        case 'd':
            if (uhpc_cli_double_in("--particle-diameter", optarg, 0, 1, 1e3, "mm", &dmm))
                return uhpc_cli_fail(cmd);
            break;
        case 'r':
            if (uhpc_cli_double_in("--bond-ratio", optarg, 0, 1, 1, "", &ratio))
                return uhpc_cli_fail(cmd);
            break;
        default: {
            int r = uhpc_cli_tail_opt(cmd, scene_help, c, &json);
            if (r != UHPC_CLI_NEXT)
                return r;
        }
        }
    }
    uhpc_scene s;
    if (!strcmp(sub, "info")) {
        if (optind >= argc)
            return uhpc_cli_usage_error(cmd, "info needs a scene file");
        if (uhpc_scene_read(&s, argv[optind]))
            return uhpc_cli_fail(cmd);
        json_t *o = scene_summary(&s, argv[optind]);
        if (json) {
            char *t = json_dumps(o, JSON_INDENT(2) | JSON_PRESERVE_ORDER);
            puts(t);
            free(t);
        } else {
            /* the counts of the JSON summary, so that text and --json cannot differ */
            json_t *pp = json_object_get(o, "particles"), *bb = json_object_get(o, "bonds");
#define N_(obj, key) ((long long)json_integer_value(json_object_get(obj, key)))
            printf("%s: %zu particles (%lld binder, %lld aggregate), %zu bonds (%lld binder, %lld "
                   "ITZ, %lld aggregate), ",
                   argv[optind], s.np, N_(pp, "binder"), N_(pp, "aggregate"), s.nb,
                   N_(bb, "binder"), N_(bb, "itz"), N_(bb, "aggregate"));
#undef N_
            if (s.shape == UHPC_SPECIMEN_CYLINDER)
                printf("cylinder %.4g x %.4g mm\n", s.dims[0] * 1e3, s.dims[1] * 1e3);
            else
                printf("prism %.4g x %.4g x %.4g mm\n", s.dims[0] * 1e3, s.dims[1] * 1e3,
                       s.dims[2] * 1e3);
        }
        json_decref(o);
        uhpc_scene_free(&s);
        return 0;
    }
    if (!strcmp(sub, "lattice")) {
        if (!out)
            return uhpc_cli_usage_error(cmd, "lattice needs --out FILE");
        uhpc_lattice_spec ls = {.diameter = dmm * 1e-3, .bond_ratio = ratio};
        if (uhpc_specimen_parse(spec, &ls.shape, ls.dims) || uhpc_scene_lattice(&s, &ls))
            return uhpc_cli_fail(cmd);
        snprintf(s.command_line, sizeof s.command_line,
                 "uhpc scene lattice --specimen %s "
                 "--particle-diameter %g --bond-ratio %g",
                 spec, dmm, ratio);
        int rc = uhpc_scene_write(&s, out);
        if (!rc) {
            if (json) {
                json_t *o = scene_summary(&s, out);
                char *t = json_dumps(o, JSON_INDENT(2) | JSON_PRESERVE_ORDER);
                puts(t);
                free(t);
                json_decref(o);
            } else if (!uhpc_quiet)
                printf("%s: %zu particles, %zu bonds\n", out, s.np, s.nb);
        }
        uhpc_scene_free(&s);
        return rc ? uhpc_cli_fail(cmd) : 0;
    }
    return uhpc_cli_usage_error(cmd, "unknown subcommand \"%s\"", sub);
}
