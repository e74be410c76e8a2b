/* uhpc loop MEASURED.csv --out DIR [--curves DIR] [--response FILE] [--alpha 0.05] */
#include "cli.h"
#include "uhpc/model.h"
#include "uhpc/report.h"

#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static const char *help =
    "usage: uhpc loop MEASURED.csv --out DIR [--terms T1,T2,...] [--alpha A] [--min-effect E]\n"
    "                 [--max-terms K] [--json] [--quiet]\n"
    "       uhpc loop MEASURED.csv --out DIR --model [--curves DIR] [--response FILE]\n"
    "                 [--pack FILE] [--params BASE.json] [--delta-levels L1,L2,...] [--offset]\n"
    "                 [--no-transfer] [--permutations N] [--seed S] [--check N] [--no-runs]\n"
    "                 [--device cpu|gpu|auto] [--threads N] [--jobs N] [--keep-runs]\n"
    "                 [--run-cache DIR]\n"
    "                 [statistics options]\n\n"
    "Closes the loop between a model and measured fatigue lives (docs/loop.md). Baseline: the\n"
    "censored Basquin regression log10 N = b0 + b1 S_max + declared terms, run-outs\n"
    "right-censored, maximum likelihood. Its residuals are searched for missing terms: every\n"
    "other column (numeric and categorical), pooled and within each material, interactions\n"
    "with S_max, thresholds; likelihood-ratio tests with Holm's correction each round, a\n"
    "minimum effect size; the best term is added, the model refitted and the residuals\n"
    "retested until nothing is accepted. Errors before / after: leave-one-out RMSE of log10 N\n"
    "on failures and the censored log-likelihood.\n"
    "--model also fits the simulation-model baseline (real uhpc runs over a design, slow) and\n"
    "reports it beside the statistical one; effects are searched on the better of the two.\n\n"
    "MEASURED.csv   one row per specimen: cycles_to_failure (or N), s_max (or Smax); optional\n"
    "               runout (0/1), specimen, material, clinker_ratio and any other column\n"
    "               (numbers: numeric covariate; text: a factor). --model needs the columns\n"
    "               specimen, material (uhpc|binder), clinker_ratio, s_max, s_min.\n"
    "--out DIR      output folder (created; required): loop.json, residuals.csv, loop.html\n"
    "--terms LIST   declared terms (default: s_max when it varies, material when it has 2+\n"
    "               levels, clinker_ratio when present); syntax x, a:b, x@g=level, hinge(x,c)\n"
    "--alpha A      family-wise level of the selection, alpha 2^-r in round r (default 0.05)\n"
    "--min-effect E minimum effect size: sd of the change in fitted log10 N (default 0.05)\n"
    "--max-terms K  at most K terms added, 0 .. 12 (default 6)\n"
    "--json         print loop.json on stdout\n"
    "--quiet        no progress output\n"
    "--model        fit the simulation-model baseline as well (outputs in DIR/model/); the\n"
    "               options below apply to it only:\n"
    "--curves DIR   per-specimen strain histories DIR/<specimen>.csv (cycle, strain_max,\n"
    "               strain_min): their mid-life strain rate becomes a candidate covariate\n"
    "--response F   response design points to reuse (uhpc-loop-response JSON); the points run\n"
    "               now are added and F is rewritten\n"
    "--pack FILE    specimen settings and seeds for the runs (default 2.4 x 2.4 x 4.8 mm, seed 1)\n"
    "--params FILE  base run parameters (default data/model/small_specimen_params.json of the\n"
    "               source tree, found from the executable's location; error when not found)\n"
    "--delta-levels design levels of delta (default 1,1.5,2,2.5,3,3.5)\n"
    "--offset       free global log10-life offset (data at another scale than the runs)\n"
    "--no-transfer  fit the model without the transfer log10 N = a + o [uhpc] + b log10 N_sim\n"
    "               (default: a and b fitted, reported with standard errors)\n"
    "--permutations N  permutations of the model residuals' Spearman tests, 99 .. 1000000\n"
    "               (default 4999)\n"
    "--seed S       seed of those permutations, >= 0 (default 1)\n"
    "--check N      fresh runs at off-grid design points to check the interpolation (default 2)\n"
    "--device D     cpu, gpu or auto (default: gpu when available): where every run goes\n"
    "               (uhpc run --device)\n"
    "--threads N    CPU threads of every run (default: the --params file's \"threads\", 1 in\n"
    "               small_specimen_params.json)\n"
    "--jobs N       design points run at once, each in its own process, 1 .. 1024 (default: the\n"
    "               machine's cores); only for one-thread CPU runs (else one after the other)\n"
    "--keep-runs    keep the runs' scene, parameter and results files (DIR/model/runs)\n"
    "--no-runs      use only --response (error if a needed point is missing)\n"
    "--run-cache DIR  results of earlier runs by content hash (scene, parameters, protocol,\n"
    "               device, uhpc version): a run already in DIR is not repeated; new runs are\n"
    "               added (default: no cache)\n\n"
    "Outputs in DIR: loop.json, residuals.csv, loop.html (with --model also DIR/model/).\n\n"
    "example: uhpc loop measured.csv --out loop/\n";

/* The default base parameters of the model runs: data/model/small_specimen_params.json of the
 * source tree, looked up in $UHPC_SOURCE, then next to the executable (build trees inside the
 * sources: <src>/build/tools/uhpc), then in the source tree the executable was built from.
 * Never relative to the working directory: a run from elsewhere must not lose its parameters. */
static int default_params(char *out, size_t n)
{
    const char *rel = "data/model/small_specimen_params.json";
    char tried[2048] = "";
    const char *src = getenv("UHPC_SOURCE");
    if (src) {
        snprintf(out, n, "%s/%s", src, rel);
        if (uhpc_file_exists(out))
            return 0;
        snprintf(tried, sizeof tried, "%s", out);
    }
    char exe[1024];
    ssize_t k = readlink("/proc/self/exe", exe, sizeof exe - 1);
    if (k > 0) {
        exe[k] = 0;
        char *sl = strrchr(exe, '/');
        if (sl)
            *sl = 0;
        static const char *const up[] = {"..", "../..", "../share/uhpc"};
        for (int q = 0; q < 3; q++) {
            snprintf(out, n, "%s/%s/%s", exe, up[q], rel);
            if (uhpc_file_exists(out))
                return 0;
            size_t l = strlen(tried);
            snprintf(tried + l, sizeof tried - l, "%s%s", l ? ", " : "", out);
        }
    }
#ifdef UHPC_SOURCE_DIR
    snprintf(out, n, "%s/%s", UHPC_SOURCE_DIR, rel);
    if (uhpc_file_exists(out))
        return 0;
    size_t l = strlen(tried);
    snprintf(tried + l, sizeof tried - l, "%s%s", l ? ", " : "", out);
#endif
    return uhpc_error_set(UHPC_ENOTFOUND,
                          "default model parameters %s not found (looked for %s): pass --params "
                          "FILE",
                          rel, tried);
}

/* mid-life strain rate of one curve: least-squares slope of strain_max against N / N_f over
 * 0.2 <= N / N_f <= 0.8 (the secondary, stable branch of the fatigue strain curve) */
static int curve_rate(const char *path, double *rate)
{
    uhpc_csv t;
    if (uhpc_csv_read(path, &t))
        return -1;
    int cc = uhpc_csv_col(&t, "cycle", 1), cm = uhpc_csv_col(&t, "strain_max", 1);
    if (cc < 0 || cm < 0 || t.nrows < 3) {
        uhpc_csv_free(&t);
        return cc < 0 || cm < 0 ? -1 : uhpc_error_set(UHPC_EFORMAT, "%s: fewer than 3 rows", path);
    }
    double *c = malloc(t.nrows * sizeof *c), *e = malloc(t.nrows * sizeof *e);
    double cmax = 0;
    int rc = 0;
    for (size_t i = 0; i < t.nrows && !rc; i++) {
        rc = uhpc_csv_double(&t, i, cc, &c[i]) || uhpc_csv_double(&t, i, cm, &e[i]);
        cmax = fmax(cmax, c[i]);
    }
    size_t q = 0;
    for (size_t i = 0; i < t.nrows && !rc; i++)
        if (c[i] >= 0.2 * cmax && c[i] <= 0.8 * cmax) {
            c[q] = c[i] / cmax;
            e[q] = e[i];
            q++;
        }
    uhpc_linfit f;
    if (!rc && q >= 3 && !uhpc_linfit_compute(c, e, q, 0.95, &f) && f.ok)
        *rate = f.c1;
    else if (!rc)
        rc = uhpc_error_set(UHPC_EFORMAT, "%s: fewer than 3 points in 0.2..0.8 N_f", path);
    free(c);
    free(e);
    uhpc_csv_free(&t);
    return rc ? -1 : 0;
}

/* The simulation-model baseline (real runs; outputs in mdir): fitted values per row. */
static const char *run_cache; /* --run-cache DIR */
static long jobs;             /* --jobs N (0: the machine's cores) */

static int model_baseline(const char *csv, const char *mdir, uhpc_cli_common *co, uhpc_loop_opts *o,
                          const char *curves, const char *response, int noruns, long ncheck,
                          int nrows, uhpc_loop_model_ref *mref, double *fitted)
{
    uhpc_loop_data d;
    if (uhpc_loop_data_read(csv, &d))
        return -1;
    uhpc_loop_extra x;
    memset(&x, 0, sizeof x);
    /* curves: a candidate covariate only when every specimen has one */
    if (curves) {
        double *rate = malloc(d.n * sizeof *rate);
        int have = 0;
        for (int i = 0; i < d.n; i++) {
            char p[1400];
            snprintf(p, sizeof p, "%s/%s.csv", curves, d.id[i]);
            rate[i] = NAN;
            if (uhpc_file_exists(p)) {
                if (curve_rate(p, &rate[i])) {
                    free(rate);
                    uhpc_loop_data_free(&d);
                    return -1;
                }
                have++;
            }
        }
        if (have == d.n && d.ncov < UHPC_LOOP_MAXCOV) {
            snprintf(d.cov_name[d.ncov], sizeof d.cov_name[0], "curve_strain_rate");
            d.cov[d.ncov++] = rate;
        } else {
            snprintf(x.curves_note, sizeof x.curves_note,
                     "strain histories for %d of %d specimens in %s: not tested", have, d.n,
                     curves);
            free(rate);
        }
    }
    int rc = -1;
    char wdir[1400];
    snprintf(wdir, sizeof wdir, "%s/runs", mdir);
    uhpc_packfile pf;
    uhpc_runner runner;
    memset(&runner, 0, sizeof runner);
    uhpc_loop_runs_ctx lc;
    memset(&lc, 0, sizeof lc);
    uhpc_scene scenes[2][UHPC_PACK_MAXSEEDS];
    int built[2] = {0, 0};
    uhpc_loop_result res;
    memset(&res, 0, sizeof res);
    if (co->pack) {
        if (uhpc_packfile_load(co->pack, &pf))
            goto fail;
    } else {
        uhpc_packfile_default(&pf);
        pf.nseeds = 1;
    }
    if (uhpc_runner_init(&runner, wdir, co->params, co->keep))
        goto fail;
    runner.device = co->device;
    if (run_cache)
        snprintf(runner.cache_dir, sizeof runner.cache_dir, "%s", run_cache);
    runner.threads = co->threads;
    uhpc_bond_material bm[3];
    {
        uhpc_scene tmp;
        memset(&tmp, 0, sizeof tmp);
        uhpc_scene_default_materials(&tmp);
        memcpy(bm, tmp.bmat, sizeof bm);
    }
    if (uhpc_runner_take_materials(&runner, bm, co->params ? co->params : ""))
        goto fail;
    if (!noruns) {
        for (int m = 0; m < 2; m++) {
            int used = 0;
            for (int i = 0; i < d.n; i++)
                used |= d.mat[i] == m;
            if (!used)
                continue;
            if (uhpc_packfile_scenes(&pf, m ? pf.uhpc_aggregate_fraction : 0.0, scenes[m],
                                     UHPC_PACK_MAXSEEDS))
                goto fail;
            built[m] = 1;
            lc.n[m] = pf.nseeds;
            for (int k = 0; k < pf.nseeds; k++) {
                memcpy(scenes[m][k].bmat, bm, sizeof bm);
                lc.scenes[m][k] = &scenes[m][k];
            }
        }
        lc.runner = &runner;
        lc.jobs = (int)(jobs > 0 ? jobs : sysconf(_SC_NPROCESSORS_ONLN));
        o->life = uhpc_loop_life_runs;
        o->life_many = uhpc_loop_life_runs_many;
        o->life_ctx = &lc;
    }
    o->response_in = response;
    uhpc_install_signal_handlers();
    if (uhpc_loop_run(&d, o, &res))
        goto fail;
    /* check the interpolation against fresh runs at off-grid points (midpoints in delta at
     * the data's load levels) */
    if (!noruns && ncheck > 0) {
        double ss = 0;
        for (int k = 0; k < ncheck; k++) {
            int m = built[0] ? 0 : 1;
            if (k % 2 && built[1])
                m = 1;
            const uhpc_loop_response *R = &res.response;
            int id = (int)((k * 2 + 1) % (R->nd - 1));
            double dd = 0.5 * (R->delta[id] + R->delta[id + 1]);
            double sm = R->s[k % R->ns];
            double lg;
            int ro;
            if (uhpc_loop_life_runs(&lc, m, dd, sm, R->s_min, 0, 0, &lg, &ro))
                goto fail;
            x.check[k].mat = m;
            x.check[k].delta = dd;
            x.check[k].s_max = sm;
            x.check[k].interp = uhpc_loop_response_eval(R, m, 0, dd, sm, 0);
            x.check[k].run = lg;
            x.check[k].runout = ro;
            ss += (lg - x.check[k].interp) * (lg - x.check[k].interp);
        }
        x.n_check = (int)ncheck;
        x.check_rms = sqrt(ss / ncheck);
    }
    x.runs = runner.nruns;
    x.cached_runs = runner.cache_hits;
    x.run_seconds = runner.seconds;
    x.specimens_per_point = pf.nseeds;
    snprintf(x.specimen, sizeof x.specimen,
             "random bonded network %.3g x %.3g x %.3g mm, particle %.3g mm, seeds %d; uhpc "
             "aggregate fraction %.2f",
             pf.spec.dims[0] * 1e3, pf.spec.dims[1] * 1e3, pf.spec.dims[2] * 1e3,
             pf.spec.diameter * 1e3, pf.nseeds, pf.uhpc_aggregate_fraction);
    if (uhpc_loop_write(mdir, &d, o, &res, &x))
        goto fail;
    if (response && uhpc_loop_response_save(&res.response, response))
        goto fail;
    if (!co->keep)
        rmdir(wdir);
    if (d.n != nrows) {
        rc = uhpc_error_set(UHPC_EINTERNAL, "loop: %d rows for the model, %d for the statistics",
                            d.n, nrows);
        goto fail;
    }
    /* lives outside the simulated range: the response (plus the fitted offsets) bounds what the
     * model can predict; a measured failure beyond it is extrapolated by clamping */
    {
        double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY}, off = 0, moff = 0,
               b = 1;
        for (int k = 0; k < res.response.n; k++) {
            const uhpc_loop_point *pt = &res.response.p[k];
            if (pt->effect)
                continue;
            lo[pt->mat] = fmin(lo[pt->mat], pt->log10N);
            hi[pt->mat] = fmax(hi[pt->mat], pt->log10N);
        }
        for (int q = 0; q < res.baseline.npar; q++) {
            if (!strcmp(res.baseline.pname[q], "log10_life_offset"))
                off = res.baseline.pval[q];
            if (!strcmp(res.baseline.pname[q], "material_offset_uhpc"))
                moff = res.baseline.pval[q];
            if (!strcmp(res.baseline.pname[q], "transfer_slope"))
                b = res.baseline.pval[q];
        }
        int out = 0, nf = 0;
        for (int i = 0; i < d.n; i++) {
            if (d.runout[i])
                continue;
            nf++;
            double sh = off + (d.mat[i] ? moff : 0);
            double a = b * lo[d.mat[i]] + sh, z = b * hi[d.mat[i]] + sh;
            out += d.y[i] < fmin(a, z) - 1e-9 || d.y[i] > fmax(a, z) + 1e-9;
        }
        if (out) {
            snprintf(mref->warning, sizeof mref->warning,
                     "%d of %d measured failures lie outside the life range the simulated "
                     "response reaches (with the fitted offsets): the model baseline clamps them",
                     out, nf);
            uhpc_note("loop: warning: %s", mref->warning);
        }
    }
    mref->have = 1;
    mref->rmse = res.baseline.rmse;
    mref->cv_rmse = res.baseline.cv_rmse;
    mref->n_used = res.n_used;
    mref->npar = res.baseline.npar;
    memcpy(mref->pname, res.baseline.pname, sizeof mref->pname);
    memcpy(mref->pval, res.baseline.pval, sizeof mref->pval);
    memcpy(mref->pse, res.baseline.pse, sizeof mref->pse);
    memcpy(fitted, res.baseline.fitted, d.n * sizeof *fitted);
    if (!uhpc_quiet) {
        printf("model baseline: rmse %.4g, LOO %.4g log10 cycles (%ld runs, %.1f s, %ld from the "
               "run cache); %s/loop.json\n",
               res.baseline.rmse, res.baseline.cv_rmse, runner.nruns, runner.seconds,
               runner.cache_hits, mdir);
    }
    rc = 0;
    goto done;
fail:
    rc = -1;
    rmdir(wdir); /* empty unless --keep-runs; the outputs are written last */
done:
    uhpc_loop_result_free(&res);
    uhpc_runner_free(&runner);
    for (int m2 = 0; m2 < 2; m2++)
        if (built[m2])
            for (int k = 0; k < pf.nseeds; k++)
                uhpc_scene_free(&scenes[m2][k]);
    uhpc_loop_data_free(&d);
    return rc;
}

int uhpc_cmd_loop(int argc, char **argv)
{
    const char *cmd = "loop";
    static const struct option opts[] = {UHPC_CLI_OPT_OUT,
                                         {"terms", required_argument, 0, 't'},
                                         {"alpha", required_argument, 0, 'a'},
                                         {"min-effect", required_argument, 0, 'e'},
                                         {"max-terms", required_argument, 0, 'K'},
                                         {"model", no_argument, 0, 'M'},
                                         {"curves", required_argument, 0, 'c'},
                                         {"response", required_argument, 0, 'r'},
                                         UHPC_CLI_OPT_PACK,
                                         UHPC_CLI_OPT_PARAMS,
                                         {"delta-levels", required_argument, 0, 'd'},
                                         {"offset", no_argument, 0, 'O'},
                                         {"no-transfer", no_argument, 0, 'X'},
                                         {"permutations", required_argument, 0, 'n'},
                                         {"seed", required_argument, 0, 's'},
                                         {"check", required_argument, 0, 'C'},
                                         {"no-runs", no_argument, 0, 'N'},
                                         {"run-cache", required_argument, 0, 1001},
                                         {"jobs", required_argument, 0, 1002},
                                         UHPC_CLI_OPT_DEVICE,
                                         UHPC_CLI_OPT_THREADS,
                                         UHPC_CLI_OPT_KEEP_RUNS,
                                         UHPC_CLI_OPTS_END};
    const char *curves = NULL, *response = NULL, *terms = NULL, *model_only = NULL;
    uhpc_cli_common co = UHPC_CLI_COMMON_INIT;
    uhpc_loop_opts o;
    memset(&o, 0, sizeof o);
    o.alpha = 0.05;
    o.n_perm = 4999;
    o.seed = 1;
    double dl[] = {1, 1.5, 2, 2.5, 3, 3.5};
    memcpy(o.delta_levels, dl, sizeof dl);
    o.n_delta = 6;
    o.transfer = 1;
    uhpc_sn_select_opts so;
    uhpc_sn_select_opts_default(&so);
    long nperm = o.n_perm, seed = 1, ncheck = 2, maxt = so.max_terms;
    int noruns = 0, use_model = 0, c, status;
    optind = 1;
    while ((c = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 't':
            terms = optarg;
            break;
        case 'a':
            if (uhpc_cli_double("--alpha", optarg, &so.alpha) || !(so.alpha > 0 && so.alpha < 1))
                return uhpc_cli_usage_error(cmd, "--alpha must be in (0, 1)");
            o.alpha = so.alpha;
            break;
        case 'e':
            if (uhpc_cli_double("--min-effect", optarg, &so.min_effect) ||
                !(so.min_effect >= 0 && so.min_effect < 10))
                return uhpc_cli_usage_error(cmd, "--min-effect must be in [0, 10) log10 cycles");
            break;
        case 'K':
            if (uhpc_cli_long("--max-terms", optarg, &maxt) || maxt < 0 || maxt > 12)
                return uhpc_cli_usage_error(cmd, "--max-terms must be 0..12");
            so.max_terms = (int)maxt;
            break;
        case 'M':
            use_model = 1;
            break;
        case 'c':
            curves = optarg;
            model_only = "--curves";
            break;
        case 'r':
            response = optarg;
            model_only = "--response";
            break;
        case 'd': {
            model_only = "--delta-levels";
            o.n_delta = 0;
            char buf[512];
            snprintf(buf, sizeof buf, "%s", optarg);
            char *save = NULL;
            for (char *t = strtok_r(buf, ",", &save); t; t = strtok_r(NULL, ",", &save)) {
                char *e;
                double v = strtod(t, &e);
                if (*e || !(v > 0) || o.n_delta >= 16 ||
                    (o.n_delta && !(v > o.delta_levels[o.n_delta - 1])))
                    return uhpc_cli_usage_error(cmd, "--delta-levels: up to 16 increasing "
                                                     "positive numbers");
                o.delta_levels[o.n_delta++] = v;
            }
            if (o.n_delta < 2)
                return uhpc_cli_usage_error(cmd, "--delta-levels: at least 2 levels");
            break;
        }
        case 'O':
            o.offset = 1;
            model_only = "--offset";
            break;
        case 'X':
            o.transfer = 0;
            model_only = "--no-transfer";
            break;
        case 'n':
            model_only = "--permutations";
            if (uhpc_cli_long("--permutations", optarg, &nperm) || nperm < 99 || nperm > 1000000)
                return uhpc_cli_usage_error(cmd, "--permutations must be 99..1000000");
            break;
        case 's':
            model_only = "--seed";
            if (uhpc_cli_long("--seed", optarg, &seed) || seed < 0)
                return uhpc_cli_usage_error(cmd, "--seed must be >= 0");
            break;
        case 'C':
            model_only = "--check";
            if (uhpc_cli_long("--check", optarg, &ncheck) || ncheck < 0 || ncheck > 8)
                return uhpc_cli_usage_error(cmd, "--check must be 0..8");
            break;
        case 'N':
            model_only = "--no-runs";
            noruns = 1;
            break;
        case 1001: /* --run-cache ('R' is the shared --threads) */
            model_only = "--run-cache";
            run_cache = optarg;
            break;
        case 1002:
            model_only = "--jobs";
            if (uhpc_cli_long("--jobs", optarg, &jobs) || jobs < 1 || jobs > 1024)
                return uhpc_cli_usage_error(cmd, "--jobs must be 1..1024");
            break;
        default:
            if ((status = uhpc_cli_common_opt(cmd, help, c, optarg, &co)) != UHPC_CLI_NEXT)
                return status;
            if (c == 'p' || c == 'P' || c == 'D' || c == 'k')
                model_only = c == 'p'   ? "--pack"
                             : c == 'P' ? "--params"
                             : c == 'D' ? "--device"
                                        : "--keep-runs";
        }
    }
    if (optind >= argc)
        return uhpc_cli_usage_error(cmd, "missing MEASURED.csv");
    if (!co.out)
        return uhpc_cli_usage_error(cmd, "missing --out DIR");
    if (model_only && !use_model)
        return uhpc_cli_usage_error(cmd, "%s applies to the simulation-model baseline: add --model",
                                    model_only);
    if (noruns && !response)
        return uhpc_cli_usage_error(cmd, "--no-runs needs --response FILE");
    if (jobs > 1 && (co.threads > 1 || co.device == UHPC_DEVICE_GPU))
        return uhpc_cli_usage_error(cmd,
                                    "--jobs %ld runs one-thread CPU runs side by side: not with %s",
                                    jobs, co.threads > 1 ? "--threads > 1" : "--device gpu");
    o.n_perm = (int)nperm;
    o.seed = (uint64_t)seed;
    o.quiet = uhpc_quiet;
    const char *csv = argv[optind];
    uhpc_sn_frame f;
    if (uhpc_sn_frame_read(csv, &f))
        return uhpc_cli_fail(cmd);
    uhpc_sn_term base[UHPC_SN_MAXTERM];
    int nb = 0, rc = 1, made_dir = !uhpc_file_exists(co.out);
    uhpc_loop_model_ref m;
    memset(&m, 0, sizeof m);
    double *fitted = NULL;
    uhpc_loop_stats_result r;
    memset(&r, 0, sizeof r);
    char defp[1400], mdir[1400];
    if (terms ? uhpc_loop_parse_terms(&f, terms, base, &nb)
              : uhpc_sn_declared_default(&f, &so, base, &nb))
        goto fail;
    if (use_model) {
        if (!co.params) {
            if (default_params(defp, sizeof defp))
                goto fail;
            co.params = defp;
        }
        fitted = malloc(f.n * sizeof *fitted);
        snprintf(mdir, sizeof mdir, "%s/model", co.out);
        if (!fitted || uhpc_mkdir_p(mdir) ||
            model_baseline(csv, mdir, &co, &o, curves, response, noruns, ncheck, f.n, &m, fitted))
            goto fail;
        m.fitted = fitted;
    }
    if (uhpc_loop_stats_run(&f, base, nb, &so, &m, &r) ||
        uhpc_loop_stats_write(co.out, &f, &so, &r, &m))
        goto fail;
    if (co.json) {
        char p[1400];
        snprintf(p, sizeof p, "%s/loop.json", co.out);
        char *t;
        if (!uhpc_read_file(p, &t, NULL)) {
            fputs(t, stdout);
            free(t);
        }
    } else if (!uhpc_quiet) {
        const uhpc_sn_select_result *s = r.sel;
        printf("n = %d (%d run-outs); baseline: censored Basquin + declared terms, LOO %.4g, "
               "log L %.4f\n",
               f.n, r.stat.before.n_cens, r.stat.cv_before, r.stat.before.loglik);
        if (m.have)
            printf("model baseline: LOO %.4g (%s)\n", m.cv_rmse,
                   r.searched_on_model ? "better: effects searched on it"
                                       : "worse than the statistical baseline");
        for (int k = 0; k < s->nstep; k++) {
            const uhpc_sn_cand *cd = &s->step[k].cand;
            printf("  + %-34s %-20s est %+.4g [%+.4g, %+.4g]  Holm p %.3g  effect sd %.3g\n",
                   cd->name, s->step[k].physical[0] ? s->step[k].physical : "statistical term",
                   cd->estimate, cd->ci_lo, cd->ci_hi, cd->p_holm, cd->effect);
        }
        if (!s->nstep)
            printf("  no term added (%d LR tests; none with Holm p < %g and effect sd >= %g)\n",
                   s->ntested_total, s->alpha_last, so.min_effect);
        printf("after: LOO %.4g, log L %.4f; %s/loop.json, %s/loop.html\n", s->cv_after,
               s->after.loglik, co.out, co.out);
    }
    rc = 0;
    goto done;
fail:
    rc = uhpc_cli_fail(cmd);
    if (use_model)
        rmdir(mdir);
    if (made_dir)
        rmdir(co.out);
done:
    uhpc_loop_stats_free(&r);
    free(fitted);
    uhpc_sn_frame_free(&f);
    return rc;
}
