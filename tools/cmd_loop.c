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
    "usage: uhpc loop MEASURED.csv --out DIR [--curves DIR] [--response FILE] [--alpha A]\n"
    "                 [--pack FILE] [--params BASE.json] [--delta-levels L1,L2,...]\n"
    "                 [--offset] [--permutations N] [--seed S] [--check N] [--no-runs]\n"
    "                 [--device cpu|gpu|auto] [--keep-runs] [--json] [--quiet]\n\n"
    "Closes the loop between the model and measured fatigue lives (docs/loop.md): fits the\n"
    "declared chain clinker ratio -> delta (damage map) -> BPM fatigue life, with the life\n"
    "response built from real uhpc runs over a small design (delta x S_max x material) and\n"
    "interpolated; tests the log10-cycle residuals against every candidate covariate, material,\n"
    "load level and fitted value (Spearman rank correlation, permutation p-value, Holm\n"
    "correction); for a significant pattern adds the catalogue effect tied to it as physics\n"
    "(response rebuilt from runs of the changed model), refits, and keeps it only when the\n"
    "leave-one-out error falls. No significant pattern: effect null, after = baseline.\n\n"
    "MEASURED.csv   specimen, material (uhpc|binder), clinker_ratio (may be empty throughout),\n"
    "               s_max, s_min, cycles_to_failure; optional runout, pore_fraction,\n"
    "               aggregate_fraction, frequency_hz, clinker_grain_um, age_days, temperature_c\n"
    "               and any numeric column (a candidate covariate)\n"
    "--out DIR      output folder (created; required)\n"
    "--alpha A      significance level of the residual tests after Holm's correction\n"
    "               (default 0.05)\n"
    "--permutations N  permutations of each test's p-value, 99..1000000 (default 4999)\n"
    "--seed S       random seed of the permutations (default 1)\n"
    "--curves DIR   per-specimen strain histories DIR/<specimen>.csv (cycle, strain_max,\n"
    "               strain_min): their mid-life strain rate becomes a candidate covariate\n"
    "--response F   response design points to reuse (uhpc-loop-response JSON); the points run\n"
    "               now are added and F is rewritten\n"
    "--pack FILE    specimen settings and seeds for the runs (default 2.4 x 2.4 x 4.8 mm, seed 1)\n"
    "--params FILE  base run parameters (default data/model/small_specimen_params.json when\n"
    "               found); \"bond\" entries set the bond materials\n"
    "--delta-levels design levels of delta (default 1,1.5,2,2.5,3,3.5)\n"
    "--offset       free global log10-life offset (data at another scale than the runs); with\n"
    "               a constant clinker ratio delta0 is then held at the design centre\n"
    "--check N      fresh runs at off-grid design points to check the interpolation (default 2)\n"
    "--device D     cpu, gpu or auto (default: gpu when available): where every run goes\n"
    "               (uhpc run --device)\n"
    "--no-runs      use only --response (error if a needed point is missing)\n"
    "--keep-runs    keep every run's scene, parameters and results under DIR/runs/\n"
    "--json         print loop.json on stdout\n"
    "--quiet        no progress output\n\n"
    "Outputs in DIR: loop.json, residuals.csv, response.json, loop.html, residual figures.\n\n"
    "example: uhpc loop measured.csv --out loop/ --alpha 0.05\n";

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

int uhpc_cmd_loop(int argc, char **argv)
{
    const char *cmd = "loop";
    static const struct option opts[] = {UHPC_CLI_OPT_OUT,
                                         {"curves", required_argument, 0, 'c'},
                                         {"response", required_argument, 0, 'r'},
                                         {"alpha", required_argument, 0, 'a'},
                                         UHPC_CLI_OPT_PACK,
                                         UHPC_CLI_OPT_PARAMS,
                                         {"delta-levels", required_argument, 0, 'd'},
                                         {"offset", no_argument, 0, 'O'},
                                         {"permutations", required_argument, 0, 'n'},
                                         {"seed", required_argument, 0, 's'},
                                         {"check", required_argument, 0, 'C'},
                                         {"no-runs", no_argument, 0, 'N'},
                                         UHPC_CLI_OPT_DEVICE,
                                         UHPC_CLI_OPT_KEEP_RUNS,
                                         UHPC_CLI_OPTS_END};
    const char *curves = NULL, *response = NULL;
    uhpc_cli_common co = UHPC_CLI_COMMON_INIT;
    uhpc_loop_opts o;
    memset(&o, 0, sizeof o);
    o.alpha = 0.05;
    o.n_perm = 4999;
    o.seed = 1;
    double dl[] = {1, 1.5, 2, 2.5, 3, 3.5};
    memcpy(o.delta_levels, dl, sizeof dl);
    o.n_delta = 6;
    long nperm = o.n_perm, seed = 1, ncheck = 2;
    int noruns = 0, c, status;
    optind = 1;
    while ((c = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'c':
            curves = optarg;
            break;
        case 'r':
            response = optarg;
            break;
        case 'a':
            if (uhpc_cli_double("--alpha", optarg, &o.alpha) || !(o.alpha > 0 && o.alpha < 1))
                return uhpc_cli_usage_error(cmd, "--alpha must be in (0, 1)");
            break;
        case 'd': {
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
            break;
        case 'n':
            if (uhpc_cli_long("--permutations", optarg, &nperm) || nperm < 99 || nperm > 1000000)
                return uhpc_cli_usage_error(cmd, "--permutations must be 99..1000000");
            break;
        case 's':
            if (uhpc_cli_long("--seed", optarg, &seed) || seed < 0)
                return uhpc_cli_usage_error(cmd, "--seed must be >= 0");
            break;
        case 'C':
            if (uhpc_cli_long("--check", optarg, &ncheck) || ncheck < 0 || ncheck > 8)
                return uhpc_cli_usage_error(cmd, "--check must be 0..8");
            break;
        case 'N':
            noruns = 1;
            break;
        default:
            if ((status = uhpc_cli_common_opt(cmd, help, c, optarg, &co)) != UHPC_CLI_NEXT)
                return status;
        }
    }
    if (optind >= argc)
        return uhpc_cli_usage_error(cmd, "missing MEASURED.csv");
    if (!co.out)
        return uhpc_cli_usage_error(cmd, "missing --out DIR");
    if (noruns && !response)
        return uhpc_cli_usage_error(cmd, "--no-runs needs --response FILE");
    o.n_perm = (int)nperm;
    o.seed = (uint64_t)seed;
    o.quiet = uhpc_quiet;
    /* default base parameters: the small-specimen set shipped with the sources */
    char defp[1200];
    if (!co.params) {
        const char *src = getenv("UHPC_SOURCE");
        snprintf(defp, sizeof defp, "%s/data/model/small_specimen_params.json", src ? src : ".");
        if (uhpc_file_exists(defp))
            co.params = defp;
    }
    uhpc_loop_data d;
    if (uhpc_loop_data_read(argv[optind], &d))
        return uhpc_cli_fail(cmd);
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
                    return uhpc_cli_fail(cmd);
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
    int rc = 1;
    char wdir[1400];
    snprintf(wdir, sizeof wdir, "%s/runs", co.out);
    uhpc_packfile pf;
    uhpc_runner runner;
    memset(&runner, 0, sizeof runner);
    uhpc_loop_runs_ctx lc;
    memset(&lc, 0, sizeof lc);
    uhpc_scene scenes[2][UHPC_PACK_MAXSEEDS];
    int built[2] = {0, 0};
    uhpc_loop_result res;
    memset(&res, 0, sizeof res);
    if (co.pack) {
        if (uhpc_packfile_load(co.pack, &pf))
            goto fail;
    } else {
        uhpc_packfile_default(&pf);
        pf.nseeds = 1;
    }
    if (uhpc_runner_init(&runner, wdir, co.params, co.keep))
        goto fail;
    runner.device = co.device;
    uhpc_bond_material bm[3];
    {
        uhpc_scene tmp;
        memset(&tmp, 0, sizeof tmp);
        uhpc_scene_default_materials(&tmp);
        memcpy(bm, tmp.bmat, sizeof bm);
    }
    if (uhpc_runner_take_materials(&runner, bm, co.params ? co.params : ""))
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
        o.life = uhpc_loop_life_runs;
        o.life_ctx = &lc;
    }
    o.response_in = response;
    uhpc_install_signal_handlers();
    if (uhpc_loop_run(&d, &o, &res))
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
    x.run_seconds = runner.seconds;
    x.specimens_per_point = pf.nseeds;
    snprintf(x.specimen, sizeof x.specimen,
             "random bonded network %.3g x %.3g x %.3g mm, particle %.3g mm, seeds %d; uhpc "
             "aggregate fraction %.2f",
             pf.spec.dims[0] * 1e3, pf.spec.dims[1] * 1e3, pf.spec.dims[2] * 1e3,
             pf.spec.diameter * 1e3, pf.nseeds, pf.uhpc_aggregate_fraction);
    if (uhpc_loop_write(co.out, &d, &o, &res, &x))
        goto fail;
    if (response && uhpc_loop_response_save(&res.response, response))
        goto fail;
    if (!co.keep)
        rmdir(wdir);
    if (co.json) {
        char p[1400];
        snprintf(p, sizeof p, "%s/loop.json", co.out);
        char *t;
        if (!uhpc_read_file(p, &t, NULL)) {
            fputs(t, stdout);
            free(t);
        }
    } else if (!uhpc_quiet) {
        printf("baseline: rmse %.4g, LOO %.4g log10 cycles\n", res.baseline.rmse,
               res.baseline.cv_rmse);
        for (int k = 0; k < res.ncand; k++)
            printf("  %-20s rho %+.3f  p %.4g  Holm %.4g%s\n", res.cand[k].covariate,
                   res.cand[k].rho, res.cand[k].p, res.cand[k].p_holm,
                   res.cand[k].significant ? "  *" : "");
        if (res.effect)
            printf("effect: %s (%s = %.4g); after: rmse %.4g, LOO %.4g\n",
                   uhpc_effects[res.effect].name, uhpc_effects[res.effect].param,
                   res.after.pval[res.after.npar - 1], res.after.rmse, res.after.cv_rmse);
        else
            printf("effect: none (after = baseline)\n");
        printf("%ld runs (%.1f s); %s/loop.json, %s/loop.html\n", runner.nruns, runner.seconds,
               co.out, co.out);
    }
    rc = 0;
    goto done;
fail:
    rc = uhpc_cli_fail(cmd);
    rmdir(wdir); /* empty unless --keep-runs; the outputs are written last */
    rmdir(co.out);
done:
    uhpc_loop_result_free(&res);
    uhpc_runner_free(&runner);
    for (int m = 0; m < 2; m++)
        if (built[m])
            for (int k = 0; k < pf.nseeds; k++)
                uhpc_scene_free(&scenes[m][k]);
    uhpc_loop_data_free(&d);
    return rc;
}
