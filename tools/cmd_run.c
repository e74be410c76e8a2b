/* uhpc run SCENE.h5 --out RESULTS.h5 [--protocol static|fatigue] [--params FILE]
 *          [--set KEY=VALUE]... [--reference STATIC.h5] [--threads N] [--resume CHECKPOINT]
 *          [--device cpu|gpu|auto] [--json] [--verbose] [--quiet] */
#include "cli.h"
#include "uhpc/solver.h"

#include <getopt.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *run_help =
    "usage: uhpc run SCENE.h5 --out RESULTS.h5 [--protocol static|fatigue] [--params FILE]\n"
    "                [--set KEY=VALUE]... [--reference STATIC.h5] [--threads N]\n"
    "                [--resume CHECKPOINT]\n"
    "                [--device cpu|gpu|auto] [--json] [--verbose] [--quiet]\n\n"
    "Bonded-particle DEM of the scene between two platens (paper Section 5):\n"
    "  static   strain-controlled compression until failure: stress-strain curve, Young's\n"
    "           modulus (secant 10-40 % of strength, and tangent), strength, breakage strain\n"
    "  fatigue  force-controlled triangular cycles between S_l and S_u times a reference\n"
    "           strength: cycles to failure\n\n"
    "--out FILE         the results file (HDF5, docs/formats.md); scratch files and the\n"
    "                   checkpoint go to FILE.run/ (required)\n"
    "--protocol P       static (default) or fatigue\n"
    "--params FILE      JSON parameters (materials, protocol settings, dt, output; SI units;\n"
    "                   docs/run.md), given once; default: the scene's materials and built-in\n"
    "                   settings\n"
    "--set KEY=VALUE    override one parameter by its dotted key over --params (repeatable,\n"
    "                   later wins), e.g. --set bond.binder.sigma_max=1.4e7 --set "
    "fatigue.s_upper=0.8\n"
    "--reference FILE   fatigue: the results file of a static run of the same specimen; its\n"
    "                   strength is the reference (overrides fatigue.reference_strength_pa and\n"
    "                   fatigue.reference_results of --params)\n"
    "--threads N        CPU threads (default: the parameter file's threads, else\n"
    "                   OMP_NUM_THREADS or all cores)\n"
    "--resume CKPT      continue a run from its checkpoint (FILE.run/checkpoint.h5) with the\n"
    "                   checkpoint's parameters\n"
    "--device D         cpu, gpu (needs the CUDA build) or auto (default: gpu when available)\n"
    "--json             print a JSON summary on stdout (with \"timing\": seconds per phase)\n"
    "--verbose          print where the wall time went (read, validate, init, upload, first\n"
    "                   neighbour build, first advance, results) on stderr at the end\n"
    "--quiet            no progress output\n\n"
    "Ctrl-C writes a checkpoint to FILE.run/ and exits with status 130 (continue with "
    "--resume).\n\n"
    "example: uhpc scene lattice --out lat.h5 --specimen cylinder:2.4,4.8 &&\n"
    "         uhpc run lat.h5 --out static.h5 --json\n";

static json_t *summary_json(const uhpc_run_summary *s, const char *out)
{
    json_t *o = json_object();
    json_object_set_new(o, "results", json_string(out));
    json_object_set_new(o, "protocol",
                        json_string(s->protocol == UHPC_PROTOCOL_FATIGUE ? "fatigue" : "static"));
    json_object_set_new(o, "device", json_string(s->device == UHPC_DEVICE_GPU ? "gpu" : "cpu"));
    json_object_set_new(o, "n_particles", json_integer((json_int_t)s->n_particles));
    json_object_set_new(o, "n_bonds",
                        json_pack("{s:I,s:I,s:I}", "binder", (json_int_t)s->n_bonds[0], "itz",
                                  (json_int_t)s->n_bonds[1], "aggregate",
                                  (json_int_t)s->n_bonds[2]));
    json_object_set_new(o, "dt_s", json_real(s->dt));
    json_object_set_new(o, "dt_critical_s", json_real(s->dt_critical));
    json_object_set_new(o, "dt_safety", json_real(s->dt_safety));
    json_object_set_new(o, "steps", json_integer(s->steps));
    json_object_set_new(o, "wall_seconds", json_real(s->wall_seconds));
#define NUM(v) (isfinite(v) ? json_real(v) : json_null())
    if (s->protocol == UHPC_PROTOCOL_STATIC) {
        json_object_set_new(o, "youngs_modulus_pa", NUM(s->youngs_modulus_pa));
        json_object_set_new(o, "tangent_modulus_pa", NUM(s->tangent_modulus_pa));
        json_object_set_new(o, "strength_pa", NUM(s->strength_pa));
        json_object_set_new(o, "breakage_strain", NUM(s->breakage_strain));
    } else {
        json_object_set_new(o, "cycles_to_failure", json_integer(s->cycles_to_failure));
        json_object_set_new(o, "failed", json_boolean(s->failed));
        json_object_set_new(o, "cycles_done", json_integer(s->cycles_done));
        json_object_set_new(o, "reference_strength_pa", NUM(s->reference_strength_pa));
        json_object_set_new(o, "s_upper", json_real(s->s_upper));
        json_object_set_new(o, "s_lower", json_real(s->s_lower));
        json_object_set_new(o, "cycle_period_s", json_real(s->cycle_period_s));
        json_object_set_new(o, "wave_transit_s", json_real(s->wave_transit_s));
        json_object_set_new(o, "ke_over_elastic_at_peak_worst", NUM(s->qs_keee_peak));
        json_object_set_new(o, "force_imbalance_at_peak_worst", NUM(s->qs_imb_peak));
        json_object_set_new(o, "quasi_static_worst_cycle", json_integer(s->qs_worst_cycle));
    }
#undef NUM
    const uhpc_run_timing *t = &s->timing;
    json_t *tj = json_object();
    /* in the order of the run; docs/run.md "Timing" */
    const struct {
        const char *k;
        double v;
    } ph[] = {{"read_s", t->read_s},
              {"validate_s", t->validate_s},
              {"hash_s", t->hash_s},
              {"init_s", t->init_s},
              {"neighbours_s", t->neighbours_s},
              {"forces_s", t->forces_s},
              {"dt_critical_s", t->dt_critical_s},
              {"device_init_s", t->device_init_s},
              {"first_advance_s", t->first_advance_s},
              {"loop_s", t->loop_s},
              {"download_s", t->download_s},
              {"results_s", t->results_s}};
    for (size_t k = 0; k < sizeof ph / sizeof ph[0]; k++)
        json_object_set_new(tj, ph[k].k, json_real(ph[k].v));
    json_object_set_new(tj, "first_advance_steps", json_integer(t->first_advance_steps));
    json_object_set_new(tj, "startup_s", json_real(t->startup_s));
    json_object_set_new(tj, "total_s", json_real(t->total_s));
    json_object_set_new(o, "timing", tj);
    return o;
}

static void print_timing(const uhpc_run_timing *t)
{
    fprintf(stderr,
            "uhpc run: timing [s]: read %.3f, validate %.3f, hash %.3f, init %.3f, "
            "neighbours %.3f, forces %.3f, dt_critical %.3f, device init %.3f; first advance "
            "%.3f (%lld steps), start-up %.3f; loop %.3f, download %.3f, results %.3f; "
            "total %.3f\n",
            t->read_s, t->validate_s, t->hash_s, t->init_s, t->neighbours_s, t->forces_s,
            t->dt_critical_s, t->device_init_s, t->first_advance_s, t->first_advance_steps,
            t->startup_s, t->loop_s, t->download_s, t->results_s, t->total_s);
}

int uhpc_cmd_run(int argc, char **argv)
{
    const char *cmd = "run";
    uhpc_run_opts o = {.protocol = -1, .device = UHPC_DEVICE_AUTO};
    int json = 0, verbose = 0;
    const char *sets[256];
    int nsets = 0, reference = 0;
    static const struct option opts[] = {{"out", required_argument, 0, 'o'},
                                         {"protocol", required_argument, 0, 'p'},
                                         {"params", required_argument, 0, 'P'},
                                         {"set", required_argument, 0, 'S'},
                                         {"resume", required_argument, 0, 'r'},
                                         {"device", required_argument, 0, 'd'},
                                         {"reference", required_argument, 0, 'R'},
                                         {"threads", required_argument, 0, 't'},
                                         {"json", no_argument, 0, 'j'},
                                         {"verbose", no_argument, 0, 'v'},
                                         {"quiet", no_argument, 0, 'q'},
                                         {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    optind = 1;
    int c;
    while ((c = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'o':
            o.out_path = optarg;
            break;
        case 'p':
            if (!strcmp(optarg, "static"))
                o.protocol = UHPC_PROTOCOL_STATIC;
            else if (!strcmp(optarg, "fatigue"))
                o.protocol = UHPC_PROTOCOL_FATIGUE;
            else
                return uhpc_cli_usage_error(cmd, "--protocol \"%s\": expected static or fatigue",
                                            optarg);
            break;
        case 'P':
            if (o.params_path)
                return uhpc_cli_usage_error(cmd,
                                            "--params given twice (\"%s\" and \"%s\"): give one "
                                            "file and override single keys with --set KEY=VALUE",
                                            o.params_path, optarg);
            o.params_path = optarg;
            break;
        case 'S':
            if (!strchr(optarg, '=') || optarg[0] == '=')
                return uhpc_cli_usage_error(cmd, "--set \"%s\": expected KEY=VALUE", optarg);
            if (nsets == (int)(sizeof sets / sizeof sets[0]))
                return uhpc_cli_usage_error(cmd, "more than %d --set options", nsets);
            sets[nsets++] = optarg;
            break;
        case 'r':
            o.resume_path = optarg;
            break;
        case 'v':
            verbose = 1;
            break;
        case 'd':
            if (uhpc_cli_device("--device", optarg, &o.device))
                return uhpc_cli_usage_error(cmd, "%s", uhpc_error_message());
            break;
        case 'R': {
            /* the same as --set fatigue.reference_results=FILE */
            static char ref[4200];
            if (nsets == (int)(sizeof sets / sizeof sets[0]))
                return uhpc_cli_usage_error(cmd, "more than %d --set options", nsets);
            snprintf(ref, sizeof ref, "fatigue.reference_results=%s", optarg);
            sets[nsets++] = ref;
            reference = 1;
            break;
        }
        case 't': {
            long n;
            if (uhpc_cli_long("--threads", optarg, &n) || n < 1 || n > 4096)
                return uhpc_cli_usage_error(cmd, "--threads \"%s\": expected 1 to 4096", optarg);
            o.threads = (int)n;
            break;
        }
        default: {
            int r = uhpc_cli_tail_opt(cmd, run_help, c, &json);
            if (r != UHPC_CLI_NEXT)
                return r;
        }
        }
    }
    o.quiet = uhpc_quiet;
    o.sets = sets;
    o.nsets = nsets;
    if (reference && o.protocol != UHPC_PROTOCOL_FATIGUE && !o.resume_path)
        return uhpc_cli_usage_error(cmd, "--reference is for --protocol fatigue");
    if (optind >= argc)
        return uhpc_cli_usage_error(cmd, "a scene file is required");
    if (optind + 1 < argc)
        return uhpc_cli_usage_error(cmd, "unexpected argument \"%s\"", argv[optind + 1]);
    if (!o.out_path)
        return uhpc_cli_usage_error(cmd, "--out RESULTS.h5 is required");
    o.scene_path = argv[optind];
    char cl[4096] = "uhpc";
    for (int i = 0; i < argc; i++) {
        strncat(cl, " ", sizeof cl - strlen(cl) - 1);
        strncat(cl, argv[i], sizeof cl - strlen(cl) - 1);
    }
    o.command_line = cl;
    uhpc_install_signal_handlers();
    uhpc_run_summary s;
    if (uhpc_run(&o, &s)) {
        int code = uhpc_error_code();
        int rc = uhpc_cli_fail(cmd);
        return code == UHPC_EINTERRUPTED ? 130 : rc;
    }
    /* on stderr even with --quiet: a run that was not quasi-static is a result to distrust */
    if (s.protocol == UHPC_PROTOCOL_FATIGUE &&
        (s.qs_keee_peak > UHPC_QUASI_STATIC_LIMIT || s.qs_imb_peak > UHPC_QUASI_STATIC_LIMIT))
        fprintf(stderr,
                "uhpc run: warning: not quasi-static: at the upper load kinetic / elastic energy "
                "reached %.3g and the top / bottom force imbalance %.3g (worst in cycle %lld; "
                "limit %.2g); the cycle period %.3g s is %.1f wave transits: lengthen "
                "fatigue.cycle_period_s\n",
                s.qs_keee_peak, s.qs_imb_peak, s.qs_worst_cycle, UHPC_QUASI_STATIC_LIMIT,
                s.cycle_period_s, s.cycle_period_s / s.wave_transit_s);
    if (verbose)
        print_timing(&s.timing);
    if (json) {
        json_t *j = summary_json(&s, o.out_path);
        char *t = json_dumps(j, JSON_INDENT(2) | JSON_PRESERVE_ORDER);
        puts(t);
        free(t);
        json_decref(j);
    } else if (!uhpc_quiet) {
        if (s.protocol == UHPC_PROTOCOL_STATIC)
            printf("%s: E = %.4g GPa (tangent %.4g GPa), strength %.4g MPa at strain %.4g\n",
                   o.out_path, s.youngs_modulus_pa * 1e-9, s.tangent_modulus_pa * 1e-9,
                   s.strength_pa * 1e-6, s.breakage_strain);
        else
            printf("%s: %s after %lld cycles\n", o.out_path, s.failed ? "failed" : "runout",
                   s.failed ? s.cycles_to_failure : s.cycles_done);
    }
    return 0;
}
