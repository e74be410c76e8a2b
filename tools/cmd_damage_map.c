/* uhpc damage-map SCENE.h5 --clinker X|segment.json|segment.csv --mapping FILE --out SCENE2.h5 */
#include "cli.h"
#include "uhpc/model.h"
#include "uhpc/report.h"

#include <getopt.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static const char *help =
    "usage: uhpc damage-map SCENE.h5 --out SCENE2.h5 [--clinker X|segment.json|segment.csv]\n"
    "                       [--mapping MAPPING.json] [--json] [--quiet]\n\n"
    "Writes per-bond damaging factors delta_n, delta_s (Eqs. 7, 10) into a copy of the scene from\n"
    "clinker ratios: binder bonds use the mean local ratio of their two particles (the scene's\n"
    "binder property field from uhpc pack), ITZ bonds their binder particle's; particles without "
    "a\n"
    "local ratio use --clinker. Aggregate bonds stay elastic. The mapping is affine and clamped:\n"
    "delta(x) = clamp(delta0 + k (x - x_ref), delta_min, delta_max) (docs/damage-map.md).\n\n"
    "--out FILE       the new scene file (HDF5; required)\n"
    "--clinker X      clinker ratio of particles without a local one: a number in [0, 1], or\n"
    "                 the clinker_ratio of a uhpc segment segment.json or the mean of a\n"
    "                 segment.csv (default: none; a scene with such particles then needs it)\n"
    "--mapping FILE   mapping JSON (docs/damage-map.md; default delta = 3 everywhere, Table 4)\n"
    "--json           print a JSON summary (bonds set, delta range) on stdout\n"
    "--quiet          no progress output\n\n"
    "       uhpc damage-map fit SPECIMENS.csv --out MAPPING.json ... (uhpc damage-map fit "
    "--help)\n\n"
    "example: uhpc damage-map scene.h5 --clinker seg/segment.json --mapping map.json --out s2.h5\n";

static const char *fit_help =
    "usage: uhpc damage-map fit SPECIMENS.csv --out MAPPING.json [--pack FILE] [--params "
    "BASE.json]\n"
    "                           [--delta-range LO,HI] [--tol-delta D] [--s-upper S]\n"
    "                           [--s-lower S] [--work DIR] [--device cpu|gpu|auto]\n"
    "                           [--threads N] [--keep-runs] [--json] [--quiet]\n\n"
    "Calibrates the clinker -> delta mapping from measured lifetimes (paper Section 6): for each\n"
    "specimen, fatigue simulations (uhpc run, small random specimens of its material) find the\n"
    "damaging factor delta = delta_n = delta_s that reproduces its cycles to failure, by\n"
    "bracketing in [LO, HI] and bisection in log10 N; then an affine mapping with covariance is\n"
    "fitted to the (clinker ratio, delta) pairs. Specimens of one material and load level share\n"
    "their simulations (cached), runouts and lifetimes outside the bracket are reported, not\n"
    "fitted.\n\n"
    "SPECIMENS.csv  columns specimen, material (binder|uhpc), clinker_ratio, cycles_to_failure;\n"
    "               optional runout (0/1), s_max, s_min (default --s-upper/--s-lower)\n"
    "--pack FILE    specimen settings and seeds (docs/calibrate.md; default 2.4 x 2.4 x 4.8 mm,\n"
    "               seeds 1 and 2); binder specimens get no aggregate, uhpc ones\n"
    "               uhpc_aggregate_fraction (default 0.35)\n"
    "--params FILE  base run parameters; its \"bond\" entries set the bond materials\n"
    "--out FILE     the fitted mapping (JSON, the --mapping format of uhpc damage-map; required)\n"
    "--delta-range LO,HI  bracket of delta, 0 < LO < HI (default 0.5,12 = the mapping's\n"
    "               clamp range)\n"
    "--tol-delta D  bisection stops at this bracket width (default 0.01)\n"
    "--s-upper S    upper load level / static strength of specimens without s_max (default 0.8)\n"
    "--s-lower S    lower load level of specimens without s_min (default 0.05)\n"
    "--work DIR     run directory (default MAPPING.json.runs, removed unless --keep-runs)\n"
    "--device D     cpu, gpu or auto (default: gpu when available): where every run goes\n"
    "               (uhpc run --device)\n"
    "--threads N    CPU threads of every run (default: the --params file's \"threads\", else 1)\n"
    "--keep-runs    keep the run directory\n"
    "--json         print the fitted mapping on stdout\n"
    "--quiet        no progress output\n\n"
    "example: uhpc damage-map fit specimens.csv --pack pack.json --params small.json --out "
    "map.json\n";

static int fit_main(int argc, char **argv)
{
    const char *cmd = "damage-map fit";
    static const struct option opts[] = {UHPC_CLI_OPT_OUT,
                                         UHPC_CLI_OPT_PACK,
                                         UHPC_CLI_OPT_PARAMS,
                                         {"delta-range", required_argument, 0, 'r'},
                                         {"s-upper", required_argument, 0, 'u'},
                                         {"s-lower", required_argument, 0, 'l'},
                                         UHPC_CLI_OPT_WORK,
                                         UHPC_CLI_OPT_TOL_DELTA,
                                         UHPC_CLI_OPT_DEVICE,
                                         UHPC_CLI_OPT_THREADS,
                                         UHPC_CLI_OPT_KEEP_RUNS,
                                         UHPC_CLI_OPTS_END};
    uhpc_cli_common co = UHPC_CLI_COMMON_INIT;
    double dlo = 0.5, dhi = 12, su = 0.8, sl = 0.05;
    int c, status;
    optind = 1;
    while ((c = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'r':
            if (sscanf(optarg, "%lf,%lf", &dlo, &dhi) != 2 || !(dlo > 0) || !(dhi > dlo))
                return uhpc_cli_usage_error(cmd, "--delta-range must be LO,HI with 0 < LO < HI");
            break;
        case 'u':
            if (uhpc_cli_double("--s-upper", optarg, &su) || !(su > 0 && su <= 1.5))
                return uhpc_cli_usage_error(cmd, "--s-upper must be in (0, 1.5]");
            break;
        case 'l':
            if (uhpc_cli_double("--s-lower", optarg, &sl) || !(sl >= 0 && sl < 1.5))
                return uhpc_cli_usage_error(cmd, "--s-lower must be in [0, 1.5)");
            break;
        default:
            if ((status = uhpc_cli_common_opt(cmd, fit_help, c, optarg, &co)) != UHPC_CLI_NEXT)
                return status;
        }
    }
    if (optind >= argc)
        return uhpc_cli_usage_error(cmd, "missing SPECIMENS.csv");
    if (!co.out)
        return uhpc_cli_usage_error(cmd, "missing --out MAPPING.json");
    const char *csv = argv[optind];
    /* read and check everything before any run or output */
    uhpc_csv t;
    if (uhpc_csv_read(csv, &t))
        return uhpc_cli_fail(cmd);
    int rc = 1;
    int n = (int)t.nrows;
    double *x = calloc(n ? n : 1, sizeof *x), *N = calloc(n ? n : 1, sizeof *N);
    double *smax = calloc(n ? n : 1, sizeof *smax), *smin = calloc(n ? n : 1, sizeof *smin);
    int *ro = calloc(n ? n : 1, sizeof *ro), *cls = calloc(n ? n : 1, sizeof *cls);
    int *mat = calloc(n ? n : 1, sizeof *mat);
    uhpc_life_class classes[64];
    int ncls = 0;
    uhpc_scene scenes[2][UHPC_PACK_MAXSEEDS];
    int have_sc[2] = {0, 0};
    uhpc_packfile pf;
    uhpc_runner runner;
    memset(&runner, 0, sizeof runner);
    uhpc_damage_fit_result res;
    memset(&res, 0, sizeof res);
    char wdir[1200];
    if (!x || !N || !smax || !smin || !ro || !cls || !mat) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory");
        rc = uhpc_cli_fail(cmd);
        goto done;
    }
    int cm = uhpc_csv_col(&t, "material", 1), cx = uhpc_csv_col(&t, "clinker_ratio", 1);
    int cn = uhpc_csv_col(&t, "cycles_to_failure", 1);
    int cs = uhpc_csv_col(&t, "specimen", 1);
    if (cm < 0 || cx < 0 || cn < 0 || cs < 0) {
        rc = uhpc_cli_fail(cmd);
        goto done;
    }
    int cr = uhpc_csv_col(&t, "runout", 0), cu = uhpc_csv_col(&t, "s_max", 0),
        cl = uhpc_csv_col(&t, "s_min", 0);
    for (int i = 0; i < n; i++) {
        const char *m = uhpc_csv_cell(&t, i, cm);
        mat[i] = !strcmp(m, "binder") ? 0 : !strcmp(m, "uhpc") ? 1 : -1;
        if (mat[i] < 0) {
            uhpc_error_set(UHPC_EFORMAT,
                           "%s:%ld: column material = \"%s\": expected binder or uhpc", csv,
                           t.line[i], m);
            rc = uhpc_cli_fail(cmd);
            goto done;
        }
        long r = 0;
        if (uhpc_csv_double(&t, i, cx, &x[i]) || uhpc_csv_double(&t, i, cn, &N[i]) ||
            (cr >= 0 && uhpc_csv_long(&t, i, cr, &r))) {
            rc = uhpc_cli_fail(cmd);
            goto done;
        }
        smax[i] = su, smin[i] = sl;
        if ((cu >= 0 && uhpc_csv_double(&t, i, cu, &smax[i])) ||
            (cl >= 0 && uhpc_csv_double(&t, i, cl, &smin[i]))) {
            rc = uhpc_cli_fail(cmd);
            goto done;
        }
        if (!(x[i] >= 0 && x[i] <= 1) || !(N[i] >= 1) || (r != 0 && r != 1) ||
            !(smin[i] < smax[i]) || !(smax[i] > 0)) {
            uhpc_error_set(UHPC_ERANGE,
                           "%s:%ld: clinker_ratio must be in 0..1, cycles_to_failure >= 1, runout "
                           "0 or 1, s_min < s_max (got %g, %g, %ld, %g, %g)",
                           csv, t.line[i], x[i], N[i], r, smin[i], smax[i]);
            rc = uhpc_cli_fail(cmd);
            goto done;
        }
        ro[i] = (int)r;
        int k = -1;
        for (int q = 0; q < ncls; q++)
            if (classes[q].s_upper == smax[i] && classes[q].s_lower == smin[i] &&
                classes[q].n_scenes == mat[i])
                k = q;
        if (k < 0) {
            if (ncls == 64) {
                uhpc_error_set(UHPC_ETOOBIG, "%s: more than 64 (material, load) classes", csv);
                rc = uhpc_cli_fail(cmd);
                goto done;
            }
            k = ncls++;
            /* n_scenes holds the material until the scenes exist */
            classes[k] = (uhpc_life_class){NULL, mat[i], NULL, smax[i], smin[i]};
        }
        cls[i] = k;
    }
    if (co.pack) {
        if (uhpc_packfile_load(co.pack, &pf)) {
            rc = uhpc_cli_fail(cmd);
            goto done;
        }
    } else {
        uhpc_packfile_default(&pf);
    }
    snprintf(wdir, sizeof wdir, "%s", co.work ? co.work : co.out);
    if (!co.work)
        strncat(wdir, ".runs", sizeof wdir - strlen(wdir) - 1);
    if (uhpc_runner_init(&runner, wdir, co.params, co.keep)) {
        rc = uhpc_cli_fail(cmd);
        goto done;
    }
    runner.device = co.device;
    runner.threads = co.threads;
    uhpc_bond_material bm[3];
    {
        uhpc_scene tmp;
        memset(&tmp, 0, sizeof tmp);
        uhpc_scene_default_materials(&tmp);
        memcpy(bm, tmp.bmat, sizeof bm);
    }
    if (uhpc_runner_take_materials(&runner, bm, co.params ? co.params : "")) {
        rc = uhpc_cli_fail(cmd);
        goto done;
    }
    for (int m = 0; m < 2; m++) {
        int used = 0;
        for (int i = 0; i < n; i++)
            used |= mat[i] == m;
        if (!used)
            continue;
        if (uhpc_packfile_scenes(&pf, m ? pf.uhpc_aggregate_fraction : 0.0, scenes[m],
                                 UHPC_PACK_MAXSEEDS)) {
            rc = uhpc_cli_fail(cmd);
            goto done;
        }
        have_sc[m] = 1;
        for (int k = 0; k < pf.nseeds; k++)
            memcpy(scenes[m][k].bmat, bm, sizeof bm);
    }
    uhpc_scene *ptr[2][UHPC_PACK_MAXSEEDS];
    double refs[64][UHPC_PACK_MAXSEEDS];
    memset(refs, 0, sizeof refs);
    for (int q = 0; q < ncls; q++) {
        int m = classes[q].n_scenes;
        for (int k = 0; k < pf.nseeds; k++)
            ptr[m][k] = &scenes[m][k];
        classes[q].scenes = ptr[m];
        classes[q].n_scenes = pf.nseeds;
        classes[q].ref_strength = refs[q];
    }
    uhpc_life_runs_ctx lctx = {&runner, classes, ncls};
    uhpc_damage_fit_problem pb;
    memset(&pb, 0, sizeof pb);
    pb.n = n;
    pb.x = x;
    pb.cycles = N;
    pb.runout = ro;
    pb.cls = cls;
    pb.n_classes = ncls;
    pb.life = uhpc_life_runs;
    pb.life_ctx = &lctx;
    pb.delta_lo = dlo;
    pb.delta_hi = dhi;
    pb.tol_delta = co.tol_delta;
    uhpc_damage_mapping_default(&pb.start);
    pb.start.delta_min = dlo;
    pb.start.delta_max = dhi;
    pb.quiet = uhpc_quiet;
    uhpc_install_signal_handlers();
    if (uhpc_damage_fit(&pb, &res)) {
        rc = uhpc_cli_fail(cmd);
        goto done;
    }
    uhpc_damage_mapping mp = res.mapping;
    if (mp.k < 0)
        mp.k = 0; /* Section 6: non-decreasing (reported in fit.slope_fitted) */
    static const char *st_names[] = {"ok", "below_range", "above_range", "runout"};
    json_t *fit = json_object();
    json_object_set_new(fit, "specimens_csv", json_string(csv));
    json_object_set_new(fit, "n_specimens", json_integer(n));
    json_object_set_new(fit, "n_used", json_integer(res.n_used));
    json_object_set_new(fit, "fatigue_simulations", json_integer(res.n_sim));
    json_object_set_new(fit, "runs", json_integer(runner.nruns));
    json_object_set_new(fit, "run_seconds", json_real(runner.seconds));
    json_object_set_new(fit, "slope_fitted", json_real(res.mapping.k));
    json_object_set_new(fit, "rmse_delta", json_real(res.rmse_delta));
    json_object_set_new(fit, "sd_delta0", json_real(sqrt(res.mapping.cov[0][0])));
    json_object_set_new(fit, "sd_k", json_real(sqrt(res.mapping.cov[1][1])));
    json_object_set_new(fit, "delta_range", json_pack("[f,f]", dlo, dhi));
    json_object_set_new(fit, "specimens_per_class", json_integer(pf.nseeds));
    json_t *sa = json_array();
    for (int i = 0; i < n; i++) {
        const uhpc_damage_fit_spec *r = &res.spec[i];
        json_t *e = json_object();
        json_object_set_new(e, "specimen", json_string(uhpc_csv_cell(&t, i, cs)));
        json_object_set_new(e, "material", json_string(mat[i] ? "uhpc" : "binder"));
        json_object_set_new(e, "clinker_ratio", json_real(x[i]));
        json_object_set_new(e, "cycles_measured", json_real(N[i]));
        json_object_set_new(e, "delta", isfinite(r->delta) ? json_real(r->delta) : json_null());
        json_object_set_new(e, "cycles_simulated",
                            isfinite(r->log10N_sim) && r->status != UHPC_DFIT_RUNOUT
                                ? json_real(pow(10, r->log10N_sim))
                                : json_null());
        json_object_set_new(e, "status", json_string(st_names[r->status]));
        json_array_append_new(sa, e);
    }
    json_object_set_new(fit, "specimens", sa);
    char *txt = json_dumps(fit, JSON_INDENT(2) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(8));
    if (uhpc_damage_mapping_save_fit(co.out, &mp, fit)) {
        free(txt);
        rc = uhpc_cli_fail(cmd);
        goto done;
    }
    if (co.json) {
        puts(txt);
    } else if (!uhpc_quiet) {
        printf("%s: delta(x) = %.4g + %.4g (x - %.4g), sd %.3g / %.3g, from %d of %d specimens "
               "(%d fatigue simulations, %ld runs, %.1f s)\n",
               co.out, mp.delta0, mp.k, mp.x_ref, sqrt(res.mapping.cov[0][0]),
               sqrt(res.mapping.cov[1][1]), res.n_used, n, res.n_sim, runner.nruns, runner.seconds);
    }
    free(txt);
    rc = 0;
done:
    if (!co.keep && runner.base)
        rmdir(wdir);
    uhpc_damage_fit_result_free(&res);
    uhpc_runner_free(&runner);
    for (int m = 0; m < 2; m++)
        if (have_sc[m])
            for (int k = 0; k < pf.nseeds; k++)
                uhpc_scene_free(&scenes[m][k]);
    uhpc_csv_free(&t);
    free(x);
    free(N);
    free(smax);
    free(smin);
    free(ro);
    free(cls);
    free(mat);
    return rc;
}

int uhpc_cmd_damage_map(int argc, char **argv)
{
    if (argc > 1 && !strcmp(argv[1], "fit"))
        return fit_main(argc - 1, argv + 1);

    const char *cmd = "damage-map";
    static const struct option opts[] = {{"clinker", required_argument, 0, 'c'},
                                         {"mapping", required_argument, 0, 'm'},
                                         UHPC_CLI_OPT_OUT,
                                         UHPC_CLI_OPTS_END};
    const char *clinker = NULL, *mapping = NULL;
    uhpc_cli_common co = UHPC_CLI_COMMON_INIT;
    int c, status;
    optind = 1;
    while ((c = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'c':
            clinker = optarg;
            break;
        case 'm':
            mapping = optarg;
            break;
        default:
            if ((status = uhpc_cli_common_opt(cmd, help, c, optarg, &co)) != UHPC_CLI_NEXT)
                return status;
        }
    }
    if (optind >= argc)
        return uhpc_cli_usage_error(cmd, "missing SCENE.h5");
    if (!co.out)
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
    int rc = uhpc_scene_write(&s, co.out);
    uhpc_scene_free(&s);
    if (rc)
        return uhpc_cli_fail(cmd);
    if (co.json) {
        json_t *o = json_pack(
            "{s:s,s:f,s:{s:I,s:I},s:f,s:f,s:f,s:I}", "scene", co.out, "clinker_ratio_global",
            isnan(x) ? -1.0 : x, "bonds_set", "binder", (json_int_t)st.bonds_set[UHPC_BOND_BINDER],
            "itz", (json_int_t)st.bonds_set[UHPC_BOND_ITZ], "delta_n_min", st.delta_n_min,
            "delta_n_max", st.delta_n_max, "delta_n_mean", st.delta_n_mean,
            "particles_without_field", (json_int_t)st.particles_without_field);
        char *t = json_dumps(o, JSON_INDENT(2) | JSON_PRESERVE_ORDER);
        puts(t);
        free(t);
        json_decref(o);
    } else if (!uhpc_quiet) {
        printf("%s: delta_n set on %zu binder and %zu ITZ bonds (%.3g .. %.3g, mean %.3g)\n",
               co.out, st.bonds_set[0], st.bonds_set[1], st.delta_n_min, st.delta_n_max,
               st.delta_n_mean);
    }
    return 0;
}
