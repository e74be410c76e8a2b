/* uhpc report correlation SPECIMENS.csv | run RESULTS.h5 | runs DIR  --out DIR [options] */
#include "cli.h"
#include "uhpc/report.h"

#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *report_help =
    "usage: uhpc report correlation SPECIMENS.csv --out DIR [--level P] [--min-n N]\n"
    "       uhpc report run RESULTS.h5 --out DIR\n"
    "       uhpc report runs DIR|TABLE.csv --out DIR [--band CSV] [--reference CSV]\n"
    "common: [--size WxH] [--json] [--quiet]\n\n"
    "correlation  lifetime (log axis) against the relative unhydrated clinker content per\n"
    "             material (paper Fig. 3): least-squares fit of log10 N with confidence band,\n"
    "             slope CI, Pearson and Spearman with p-values; runouts (runout = 1) are\n"
    "             censored (excluded from least squares, used by a censored ML fit).\n"
    "             CSV columns: specimen, material, clinker_ratio, cycles_to_failure[, runout]\n"
    "run          one results.h5: hysteresis loops, max/min strain and secant stiffness vs N and\n"
    "             N/N_f, broken-bond ratio per bond type, binder particle stress distributions\n"
    "             and cross-section maps at N = 1 and N/N_f = 0.3, 0.6, 0.9 (Figs. 10-12)\n"
    "runs         many runs (DIR/runs.csv or TABLE.csv, e.g. from uhpc campaign collect: columns\n"
    "             results, material, delta; or results files with root attributes material,\n"
    "             delta): S-N points and mean curve against the\n"
    "             experimental band (--band CSV: Smax + cycles_to_failure, or Smax + N_low +\n"
    "             N_high), and a Table-5-like lifetime table (--reference: paper values,\n"
    "             data/paper/table5_lifetime.csv)\n\n"
    "options:\n"
    "  --out DIR        output directory (created; files are written atomically)\n"
    "  --level P        correlation: confidence level, in (0.5, 1) (default 0.95)\n"
    "  --min-n N        correlation: warn when a material has fewer failures than N, >= 3 (default "
    "10)\n"
    "  --band CSV       runs: the experimental S-N band (Smax + cycles_to_failure, or Smax +\n"
    "                   N_low + N_high; default: none drawn)\n"
    "  --reference CSV  runs: paper lifetimes for the Table-5-like table, e.g.\n"
    "                   data/paper/table5_lifetime.csv (default: none)\n"
    "  --size WxH       figure size in pixels (default 800x560)\n"
    "  --json           print the report's JSON summary path list to stdout\n"
    "  --quiet          no progress output\n\n"
    "outputs: PNG + SVG figures, an HTML report with the PNGs embedded, JSON and CSV numbers.\n"
    "example: uhpc report correlation specimens.csv --out rep/ && xdg-open rep/correlation.html\n";

int uhpc_cmd_report(int argc, char **argv)
{
    const char *cmd = "report";
    if (argc < 2 || !strcmp(argv[1], "--help") || !strcmp(argv[1], "-h")) {
        fputs(report_help, argc < 2 ? stderr : stdout);
        fputs(UHPC_CLI_HELP_FOOTER, argc < 2 ? stderr : stdout);
        return argc < 2 ? 2 : 0;
    }
    const char *sub = argv[1];
    const char *out = NULL, *band = NULL, *ref = NULL;
    int json = 0;
    uhpc_report_opts o;
    uhpc_report_opts_default(&o);
    static const struct option opts[] = {{"out", required_argument, 0, 'o'},
                                         {"band", required_argument, 0, 'b'},
                                         {"reference", required_argument, 0, 'r'},
                                         {"level", required_argument, 0, 'l'},
                                         {"min-n", required_argument, 0, 'n'},
                                         {"size", required_argument, 0, 's'},
                                         {"json", no_argument, 0, 'j'},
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
        case 'b':
            band = optarg;
            break;
        case 'r':
            ref = optarg;
            break;
        case 'l':
            if (uhpc_cli_double("--level", optarg, &o.level))
                return uhpc_cli_fail(cmd);
            if (!(o.level > 0.5 && o.level < 1))
                return uhpc_cli_usage_error(cmd, "--level %g must be in (0.5, 1)", o.level);
            break;
        case 'n':
            if (uhpc_cli_long("--min-n", optarg, &o.min_n))
                return uhpc_cli_fail(cmd);
            if (o.min_n < 3)
                return uhpc_cli_usage_error(cmd, "--min-n must be at least 3");
            break;
        case 's': {
            int w, h;
            char tail;
            if (sscanf(optarg, "%dx%d%c", &w, &h, &tail) != 2 || w < 200 || h < 150 || w > 8000 ||
                h > 8000)
                return uhpc_cli_usage_error(cmd,
                                            "--size \"%s\": expected WxH, 200x150 to "
                                            "8000x8000",
                                            optarg);
            o.width = w;
            o.height = h;
            break;
        }
        default: {
            int r = uhpc_cli_tail_opt(cmd, report_help, c, &json);
            if (r != UHPC_CLI_NEXT)
                return r;
        }
        }
    }
    o.quiet = uhpc_quiet;
    if (optind >= argc)
        return uhpc_cli_usage_error(cmd, "%s needs an input", sub);
    if (optind + 1 < argc)
        return uhpc_cli_usage_error(cmd, "unexpected argument \"%s\"", argv[optind + 1]);
    if (!out)
        return uhpc_cli_usage_error(cmd, "--out DIR is required");
    const char *in = argv[optind];
    int rc;
    const char *main_file;
    if (!strcmp(sub, "correlation")) {
        if (band || ref)
            return uhpc_cli_usage_error(cmd, "--band/--reference belong to report runs");
        rc = uhpc_report_correlation(in, out, &o);
        main_file = "correlation";
    } else if (!strcmp(sub, "run")) {
        if (band || ref)
            return uhpc_cli_usage_error(cmd, "--band/--reference belong to report runs");
        rc = uhpc_report_run(in, out, &o);
        main_file = "run";
    } else if (!strcmp(sub, "runs")) {
        rc = uhpc_report_runs(in, out, band, ref, &o);
        main_file = "runs";
    } else {
        return uhpc_cli_usage_error(cmd, "unknown subcommand \"%s\"", sub);
    }
    if (rc)
        return uhpc_cli_fail(cmd);
    if (json)
        printf("{\"html\": \"%s/%s.html\", \"json\": \"%s/%s.json\"}\n", out, main_file, out,
               main_file);
    else if (!uhpc_quiet)
        printf("%s/%s.html\n", out, main_file);
    return 0;
}
