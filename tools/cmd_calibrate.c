/* uhpc calibrate static --targets FILE (--scene SCENE.h5 ... | --pack FILE) --free LIST --out DIR
 */
#include "cli.h"
#include "uhpc/model.h"

#include <getopt.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *help =
    "usage: uhpc calibrate static --targets FILE (--scene SCENE.h5 [--scene ...] | --pack FILE)\n"
    "                             --free E_b,sigma_max,... --out DIR [--params BASE.json]\n"
    "                             [--max-iter N] [--strength-fraction F] [--no-linearize]\n"
    "                             [--strength-limit break|yield] [--device cpu|gpu|auto]\n"
    "                             [--threads N] [--keep-runs] [--json] [--quiet]\n\n"
    "Fits bond parameters to the mean Young's modulus, strength and breakage strain of static\n"
    "compression tests (paper Section 5.4, Table 2): an initial estimate by linearisation (direct\n"
    "stiffness method: network modulus and bond stress distribution at the elastic limit), then\n"
    "nonlinear least squares over real static runs (uhpc run), each evaluation the mean over the\n"
    "specimens (one per --scene, or one per seed of --pack).\n\n"
    "--targets FILE      uhpc-calibration-targets JSON (data/calibration/table2_binder.json,\n"
    "                    table2_uhpc.json: paper Table 2)\n"
    "--scene FILE        a specimen (repeat for several); its bond materials are the start\n"
    "--pack FILE         small random specimens: JSON {dims_mm, diameter_mm, bond_cutoff,\n"
    "                    aggregate_fraction, grain_radius_mm, seeds} (docs/calibrate.md)\n"
    "--free LIST         E_b, sigma_max, tau_max, sigma_yield, alpha (binder = ITZ), E_b_binder,\n"
    "                    E_b_itz, E_b_aggregate, sigma_max_itz, tau_max_itz, sigma_yield_itz\n"
    "--params FILE       base run parameters (uhpc run format) merged over the small-specimen\n"
    "                    defaults; the calibrated file is this plus the fitted bond materials\n"
    "--max-iter N        refinement iterations (default 6; 0 = linearisation only)\n"
    "--strength-fraction F  fraction of bonds at their elastic limit that defines the\n"
    "                    linearised strength (default 0.05)\n"
    "--strength-limit L  break (sigma_max, tau_max: Eqs. 11-12; default) or yield\n"
    "                    (sigma_ten,yield, the end of the elastic range)\n"
    "--no-linearize      skip the linearisation: start from the --scene / --params bond values\n"
    "--out DIR           output folder (created; required)\n"
    "--device D          cpu, gpu or auto (default: gpu when available): where every run goes\n"
    "                    (uhpc run --device)\n"
    "--threads N         CPU threads of every run (default 1: the small-specimen defaults'\n"
    "                    \"threads\", or the --params file's)\n"
    "--keep-runs         keep every run's scene, parameters and results under DIR/runs/\n"
    "--json              print calibration.json on stdout\n"
    "--quiet             no progress output\n\n"
    "Outputs in DIR: calibration.json (per target measured / simulated before, initial, after /\n"
    "errors; parameters with standard errors and bounds; fit: converged, status and reason,\n"
    "degrees of freedom, correlations, Jacobian, warnings), calibrated_params.json (uhpc run\n"
    "--params file), calibration.csv, evaluations.csv, specimens/ (the scenes used).\n"
    "Finite differences: relative step 4 % on each parameter. Parameters stay within physical\n"
    "bounds (E_b 0.1-1000 GPa, strengths 0.01 MPa-100 GPa, alpha 0.001-10); target means must\n"
    "be plausible in SI units (docs/calibrate.md).\n\n"
    "example: uhpc calibrate static --targets data/calibration/table2_binder.json \\\n"
    "           --pack pack.json --free E_b,sigma_max,tau_max --out calib/\n";

static json_t *bmat_json(const uhpc_bond_material *m)
{
    json_t *o = json_object();
    json_object_set_new(o, "law", json_string(m->law));
    const char *names[] = {"E_b",         "nu_b",  "sigma_max",       "tau_max",
                           "sigma_yield", "alpha", "ratio_sigma_fat", "ratio_tau_fat"};
    double v[] = {m->E_b,         m->nu_b,  m->sigma_max,       m->tau_max,
                  m->sigma_yield, m->alpha, m->ratio_sigma_fat, m->ratio_tau_fat};
    for (int k = 0; k < 8; k++)
        json_object_set_new(o, names[k], isfinite(v[k]) ? json_real(v[k]) : json_string("inf"));
    return o;
}

static json_t *jnum_or_null(double v)
{
    return isfinite(v) ? json_real(v) : json_null();
}

static int write_text(const char *path, json_t *o)
{
    char *t = json_dumps(o, JSON_INDENT(2) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(10));
    if (!t)
        return uhpc_error_set(UHPC_ENOMEM, "out of memory");
    size_t n = strlen(t);
    t = realloc(t, n + 2);
    t[n] = '\n';
    t[n + 1] = 0;
    int rc = uhpc_write_file_atomic(path, t, n + 1);
    free(t);
    return rc;
}

int uhpc_cmd_calibrate(int argc, char **argv)
{
    const char *cmd = "calibrate";
    if (argc < 2 ||
        (strcmp(argv[1], "static") && strcmp(argv[1], "--help") && strcmp(argv[1], "-h")))
        return uhpc_cli_usage_error(cmd, "expected the mode \"static\" (uhpc calibrate static "
                                         "--help)");
    if (strcmp(argv[1], "static")) {
        fputs(help, stdout);
        fputs(UHPC_CLI_HELP_FOOTER, stdout);
        return 0;
    }
    argc--;
    argv++;
    static const struct option opts[] = {{"targets", required_argument, 0, 't'},
                                         {"scene", required_argument, 0, 's'},
                                         UHPC_CLI_OPT_PACK,
                                         {"free", required_argument, 0, 'f'},
                                         UHPC_CLI_OPT_OUT,
                                         UHPC_CLI_OPT_PARAMS,
                                         {"max-iter", required_argument, 0, 'i'},
                                         {"strength-fraction", required_argument, 0, 'F'},
                                         {"no-linearize", no_argument, 0, 'L'},
                                         {"strength-limit", required_argument, 0, 'S'},
                                         UHPC_CLI_OPT_KEEP_RUNS,
                                         UHPC_CLI_OPT_DEVICE,
                                         UHPC_CLI_OPT_THREADS,
                                         UHPC_CLI_OPTS_END};
    const char *targets = NULL, *freelist = NULL;
    const char *scenes[UHPC_CALIB_MAXSPEC];
    uhpc_cli_common co = UHPC_CLI_COMMON_INIT;
    int nsc = 0, lin = 1, c, status;
    long max_iter = 6;
    double frac = 0.05;
    int slimit = UHPC_DSM_LIMIT_BREAK;
    optind = 1;
    while ((c = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 't':
            targets = optarg;
            break;
        case 's':
            if (nsc >= UHPC_CALIB_MAXSPEC)
                return uhpc_cli_usage_error(cmd, "at most %d --scene", UHPC_CALIB_MAXSPEC);
            scenes[nsc++] = optarg;
            break;
        case 'f':
            freelist = optarg;
            break;
        case 'i':
            if (uhpc_cli_long("--max-iter", optarg, &max_iter) || max_iter < 0 || max_iter > 100)
                return uhpc_cli_usage_error(cmd, "--max-iter must be 0..100");
            break;
        case 'F':
            if (uhpc_cli_double("--strength-fraction", optarg, &frac) || !(frac > 0 && frac <= 1))
                return uhpc_cli_usage_error(cmd, "--strength-fraction must be in (0, 1]");
            break;
        case 'L':
            lin = 0;
            break;
        case 'S':
            if (!strcmp(optarg, "break"))
                slimit = UHPC_DSM_LIMIT_BREAK;
            else if (!strcmp(optarg, "yield"))
                slimit = UHPC_DSM_LIMIT_YIELD;
            else
                return uhpc_cli_usage_error(cmd, "--strength-limit must be break or yield");
            break;
        default:
            if ((status = uhpc_cli_common_opt(cmd, help, c, optarg, &co)) != UHPC_CLI_NEXT)
                return status;
        }
    }
    if (!targets)
        return uhpc_cli_usage_error(cmd, "missing --targets FILE");
    if (!freelist)
        return uhpc_cli_usage_error(cmd, "missing --free LIST");
    if (!co.out)
        return uhpc_cli_usage_error(cmd, "missing --out DIR");
    if ((nsc > 0) == (co.pack != NULL))
        return uhpc_cli_usage_error(cmd, "give either --scene (one or more) or --pack");

    /* every input is checked before anything is written */
    uhpc_calib_problem pb;
    memset(&pb, 0, sizeof pb);
    if (uhpc_calib_targets_load(targets, &pb.targets) ||
        uhpc_calib_free_parse(freelist, &pb.free) ||
        uhpc_calib_check(&pb.targets, &pb.free, targets))
        return uhpc_cli_fail(cmd);
    uhpc_scene sc[UHPC_CALIB_MAXSPEC];
    uhpc_specimen_spec spec;
    uhpc_specimen_spec_default(&spec);
    int n = 0;
    if (co.pack) {
        uhpc_packfile pf;
        if (uhpc_packfile_load(co.pack, &pf) ||
            uhpc_packfile_scenes(&pf, pf.spec.aggregate_fraction, sc, UHPC_CALIB_MAXSPEC))
            return uhpc_cli_fail(cmd);
        n = pf.nseeds;
        spec = pf.spec;
    } else {
        for (; n < nsc; n++)
            if (uhpc_scene_read(&sc[n], scenes[n])) {
                for (int q = 0; q < n; q++)
                    uhpc_scene_free(&sc[q]);
                return uhpc_cli_fail(cmd);
            }
    }
    int rc = 1;
    char path[1400];
    uhpc_runner runner;
    memset(&runner, 0, sizeof runner);
    uhpc_calib_result res;
    memset(&res, 0, sizeof res);
    snprintf(path, sizeof path, "%s/runs", co.out);
    if (uhpc_runner_init(&runner, path, co.params, co.keep)) {
        rc = uhpc_cli_fail(cmd);
        goto done;
    }
    runner.device = co.device;
    runner.threads = co.threads;
    /* starting bond materials: the first specimen's (a pack gets Table 4) with the --params
     * file's "bond" entries over them, the same for all specimens */
    if (uhpc_runner_take_materials(&runner, sc[0].bmat, co.params ? co.params : "")) {
        rc = uhpc_cli_fail(cmd);
        goto done;
    }
    for (int i = 1; i < n; i++)
        memcpy(sc[i].bmat, sc[0].bmat, sizeof sc[0].bmat);
    if (uhpc_calib_check_start(&pb.free, sc[0].bmat,
                               co.params ? co.params : (nsc ? scenes[0] : co.pack))) {
        rc = uhpc_cli_fail(cmd);
        goto done;
    }
    const uhpc_scene *ptrs[UHPC_CALIB_MAXSPEC];
    for (int i = 0; i < n; i++)
        ptrs[i] = &sc[i];
    pb.scenes = ptrs;
    pb.n_scenes = n;
    pb.runner = &runner;
    pb.linearize = lin;
    pb.strength_fraction = frac;
    pb.strength_limit = slimit;
    pb.max_iter = (int)max_iter;
    pb.quiet = uhpc_quiet;
    uhpc_install_signal_handlers();
    if (uhpc_mkdir_p(co.out)) {
        rc = uhpc_cli_fail(cmd);
        goto done;
    }
    snprintf(path, sizeof path, "%s/specimens", co.out);
    if (uhpc_mkdir_p(path)) {
        rc = uhpc_cli_fail(cmd);
        goto done;
    }
    for (int i = 0; i < n; i++) {
        snprintf(path, sizeof path, "%s/specimens/specimen_%02d.h5", co.out, i);
        if (uhpc_scene_write(&sc[i], path)) {
            rc = uhpc_cli_fail(cmd);
            goto done;
        }
    }
    double t0 = uhpc_now();
    if (uhpc_calibrate(&pb, &res)) {
        rc = uhpc_cli_fail(cmd);
        goto done;
    }
    double wall = uhpc_now() - t0;

    /* calibration.json */
    json_t *o = json_object();
    json_object_set_new(o, "format", json_string("uhpc-calibration"));
    json_object_set_new(o, "format_version", json_integer(1));
    json_object_set_new(o, "targets_file", json_string(targets));
    json_object_set_new(o, "material", json_string(pb.targets.material));
    json_object_set_new(o, "source", json_string(pb.targets.source));
    json_object_set_new(o, "n_specimens_measured", json_integer(pb.targets.n_specimens));
    json_object_set_new(o, "n_specimens_simulated", json_integer(n));
    if (co.pack) {
        json_t *ps =
            json_pack("{s:s,s:[f,f,f],s:f,s:f,s:f,s:I,s:I}", "generator", "random-network",
                      "dims_mm", spec.dims[0] * 1e3, spec.dims[1] * 1e3, spec.dims[2] * 1e3,
                      "diameter_mm", spec.diameter * 1e3, "bond_cutoff", spec.bond_cutoff,
                      "aggregate_fraction", spec.aggregate_fraction, "particles_first",
                      (json_int_t)sc[0].np, "bonds_first", (json_int_t)sc[0].nb);
        json_object_set_new(o, "pack", ps);
    }
    json_t *fr = json_array();
    for (int k = 0; k < pb.free.n; k++)
        json_array_append_new(fr, json_string(uhpc_calib_free_name(&pb.free, k)));
    json_object_set_new(o, "free", fr);
    json_t *tg = json_array();
    for (int a = 0; a < UHPC_NTGT; a++) {
        if (!pb.targets.have[a])
            continue;
        double m = pb.targets.mean[a], sd = pb.targets.sd[a];
        json_t *e = json_object();
        json_object_set_new(e, "name", json_string(uhpc_calib_target_names[a]));
        json_object_set_new(e, "measured", jnum_or_null(m));
        json_object_set_new(e, "measured_sd", jnum_or_null(sd));
        json_object_set_new(e, "simulated_before", jnum_or_null(res.sim_before[a]));
        json_object_set_new(e, "simulated_initial_estimate", jnum_or_null(res.sim_initial[a]));
        json_object_set_new(e, "simulated_after", jnum_or_null(res.sim_after[a]));
        json_object_set_new(e, "simulated_after_sd", jnum_or_null(res.sd_after[a]));
        json_object_set_new(e, "error_before", jnum_or_null((res.sim_before[a] - m) / m));
        json_object_set_new(e, "error_after", jnum_or_null((res.sim_after[a] - m) / m));
        json_object_set_new(e, "error_before_sd", jnum_or_null((res.sim_before[a] - m) / sd));
        json_object_set_new(e, "error_after_sd", jnum_or_null((res.sim_after[a] - m) / sd));
        json_array_append_new(tg, e);
    }
    json_object_set_new(o, "targets", tg);
    json_t *pr = json_array();
    for (int k = 0; k < pb.free.n; k++) {
        double lo, hi;
        uhpc_calib_bounds(&pb.free, k, &lo, &hi);
        json_array_append_new(
            pr,
            json_pack("{s:s,s:o,s:o,s:o,s:o,s:o,s:o,s:o,s:[f,f]}", "name",
                      uhpc_calib_free_name(&pb.free, k), "before",
                      jnum_or_null(uhpc_calib_get(&pb.free, k, res.bm_before)), "initial_estimate",
                      jnum_or_null(uhpc_calib_get(&pb.free, k, res.bm_initial)), "after",
                      jnum_or_null(uhpc_calib_get(&pb.free, k, res.bm_after)), "se",
                      res.have_se ? jnum_or_null(res.se[k]) : json_null(), "relative_se",
                      res.have_se ? jnum_or_null(res.se_log[k]) : json_null(), "se_from_targets",
                      res.have_se_targets ? jnum_or_null(res.se_targets[k]) : json_null(),
                      "relative_se_from_targets",
                      res.have_se_targets ? jnum_or_null(res.se_targets_log[k]) : json_null(),
                      "bounds", lo, hi));
    }
    json_object_set_new(o, "parameters", pr);
    json_t *cr = json_array(), *crt = json_array(), *jac = json_array();
    for (int k = 0; k < pb.free.n; k++) {
        json_t *row = json_array(), *rowt = json_array();
        for (int l = 0; l < pb.free.n; l++) {
            json_array_append_new(row, res.have_se ? jnum_or_null(res.corr[k][l]) : json_null());
            json_array_append_new(rowt, res.have_se_targets ? jnum_or_null(res.corr_targets[k][l])
                                                            : json_null());
        }
        json_array_append_new(cr, row);
        json_array_append_new(crt, rowt);
    }
    for (int i = 0; i < res.n_residuals && (res.have_se || res.have_se_targets); i++) {
        json_t *row = json_array();
        for (int l = 0; l < pb.free.n; l++)
            json_array_append_new(row, jnum_or_null(res.jac[i][l]));
        json_array_append_new(jac, row);
    }
    json_t *wa = json_array();
    for (int w = 0; w < res.n_warn; w++)
        json_array_append_new(wa, json_string(res.warn[w]));
    json_object_set_new(o, "fit",
                        json_pack("{s:b,s:s,s:s,s:i,s:i,s:i,s:f,s:o,s:o,s:o,s:o,s:o,s:s,s:o}",
                                  "converged", res.converged, "status",
                                  uhpc_calib_status_names[res.status], "reason", res.reason,
                                  "residuals", res.n_residuals, "free_parameters", pb.free.n,
                                  "degrees_of_freedom", res.dof, "fd_relative_step", res.fd_step,
                                  "rss", jnum_or_null(res.have_se_targets ? res.rss : NAN),
                                  "residual_variance", jnum_or_null(res.residual_variance),
                                  "correlation", cr, "correlation_from_targets", crt,
                                  "jacobian_dlog", jac, "se_note", res.se_note, "warnings", wa));
    json_object_set_new(o, "linearization",
                        json_pack("{s:o,s:o,s:o,s:o,s:f,s:s,s:I}", "dsm_modulus_before_pa",
                                  jnum_or_null(res.lin_modulus_before), "dsm_strength_before_pa",
                                  jnum_or_null(res.lin_strength_before), "dsm_modulus_after_pa",
                                  jnum_or_null(res.lin_modulus_after), "dsm_strength_after_pa",
                                  jnum_or_null(res.lin_strength_after), "strength_fraction", frac,
                                  "strength_limit", slimit ? "break" : "yield", "dsm_solves",
                                  (json_int_t)res.n_dsm));
    json_object_set_new(o, "cost_before", jnum_or_null(res.cost_before));
    json_object_set_new(o, "cost_after", jnum_or_null(res.cost_after));
    json_object_set_new(o, "iterations", json_integer(res.iterations));
    json_object_set_new(o, "evaluations", json_integer(res.n_evals));
    json_object_set_new(o, "runs", json_integer(res.n_runs));
    json_object_set_new(o, "run_seconds", json_real(runner.seconds));
    json_object_set_new(o, "wall_seconds", json_real(wall));
    json_object_set_new(o, "calibrated_params", json_string("calibrated_params.json"));

    /* calibrated_params.json: base run parameters + fitted bond materials */
    json_t *cp = json_deep_copy((json_t *)runner.base);
    json_t *bond = json_object();
    for (int t = 0; t < UHPC_NBONDTYPES; t++)
        json_object_set_new(bond, uhpc_bond_type_names[t], bmat_json(&res.bm_after[t]));
    json_object_set_new(cp, "bond", bond);
    snprintf(path, sizeof path, "%s/calibrated_params.json", co.out);
    int wrc = write_text(path, cp);
    json_decref(cp);
    snprintf(path, sizeof path, "%s/calibration.json", co.out);
    if (!wrc)
        wrc = write_text(path, o);
    /* calibration.csv (per target) and evaluations.csv (every evaluation) */
    if (!wrc) {
        char *buf = NULL;
        size_t len = 0;
        FILE *m = open_memstream(&buf, &len);
        fprintf(m, "target,measured,measured_sd,simulated_before,simulated_initial_estimate,"
                   "simulated_after,error_before,error_after\n");
        for (int a = 0; a < UHPC_NTGT; a++)
            if (pb.targets.have[a]) {
                double mm = pb.targets.mean[a];
                fprintf(m, "%s,%.10g,%.10g,%.10g,%.10g,%.10g,%.6g,%.6g\n",
                        uhpc_calib_target_names[a], mm, pb.targets.sd[a], res.sim_before[a],
                        res.sim_initial[a], res.sim_after[a], (res.sim_before[a] - mm) / mm,
                        (res.sim_after[a] - mm) / mm);
            }
        fclose(m);
        snprintf(path, sizeof path, "%s/calibration.csv", co.out);
        wrc = uhpc_write_file_atomic(path, buf, len);
        free(buf);
    }
    if (!wrc) {
        char *buf = NULL;
        size_t len = 0;
        FILE *m = open_memstream(&buf, &len);
        fprintf(m, "evaluation");
        for (int k = 0; k < pb.free.n; k++)
            fprintf(m, ",%s", uhpc_calib_free_name(&pb.free, k));
        fprintf(m, ",youngs_modulus_pa,strength_pa,breakage_strain,cost\n");
        for (int e = 0; e < res.n_evals; e++) {
            fprintf(m, "%d", e);
            for (int k = 0; k < pb.free.n; k++)
                fprintf(m, ",%.10g", uhpc_calib_get(&pb.free, k, res.evals[e].bm));
            fprintf(m, ",%.10g,%.10g,%.10g,%.6g\n", res.evals[e].mean[0], res.evals[e].mean[1],
                    res.evals[e].mean[2], res.evals[e].cost);
        }
        fclose(m);
        snprintf(path, sizeof path, "%s/evaluations.csv", co.out);
        wrc = uhpc_write_file_atomic(path, buf, len);
        free(buf);
    }
    if (wrc) {
        json_decref(o);
        rc = uhpc_cli_fail(cmd);
        goto done;
    }
    if (uhpc_quiet)
        for (int w = 0; w < res.n_warn; w++)
            fprintf(stderr, "uhpc calibrate: warning: %s\n", res.warn[w]);
    if (co.json) {
        char *t = json_dumps(o, JSON_INDENT(2) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(10));
        puts(t);
        free(t);
    } else if (!uhpc_quiet) {
        printf("%-18s %12s %12s %12s %12s %9s %9s\n", "target", "measured", "before", "initial",
               "after", "err bef", "err aft");
        for (int a = 0; a < UHPC_NTGT; a++)
            if (pb.targets.have[a]) {
                double mm = pb.targets.mean[a];
                printf("%-18s %12.5g %12.5g %12.5g %12.5g %8.1f%% %8.1f%%\n",
                       uhpc_calib_target_names[a], mm, res.sim_before[a], res.sim_initial[a],
                       res.sim_after[a], 100 * (res.sim_before[a] - mm) / mm,
                       100 * (res.sim_after[a] - mm) / mm);
            }
        printf("%-18s %12s %12s %12s %10s %10s\n", "parameter", "before", "initial", "after", "se",
               "se targets");
        for (int k = 0; k < pb.free.n; k++) {
            char a[32] = "-", b[32] = "-";
            if (res.have_se)
                snprintf(a, sizeof a, "%.3g", res.se[k]);
            if (res.have_se_targets)
                snprintf(b, sizeof b, "%.3g", res.se_targets[k]);
            printf("%-18s %12.5g %12.5g %12.5g %10s %10s\n", uhpc_calib_free_name(&pb.free, k),
                   uhpc_calib_get(&pb.free, k, res.bm_before),
                   uhpc_calib_get(&pb.free, k, res.bm_initial),
                   uhpc_calib_get(&pb.free, k, res.bm_after), a, b);
        }
        if (res.have_se && pb.free.n > 1) {
            printf("correlation (se):");
            for (int k = 0; k < pb.free.n; k++)
                for (int l = k + 1; l < pb.free.n; l++)
                    printf("  %s/%s %.3f", uhpc_calib_free_name(&pb.free, k),
                           uhpc_calib_free_name(&pb.free, l), res.corr[k][l]);
            printf("\n");
        }
        printf("fit: %s; %d degrees of freedom%s%s\n", res.reason, res.dof,
               res.se_note[0] ? "; " : "", res.se_note);
        printf("%d evaluations, %d runs (%.1f s of runs), %s/calibrated_params.json\n", res.n_evals,
               res.n_runs, runner.seconds, co.out);
    }
    json_decref(o);
    rc = 0;
done:
    uhpc_calib_result_free(&res);
    uhpc_runner_free(&runner);
    for (int i = 0; i < n; i++)
        uhpc_scene_free(&sc[i]);
    return rc;
}
