/* uhpc pipeline CONFIG [--out DIR] [--force STAGE]... [--threads N] [--verbose] [--json]
 * [--quiet] */
#include "cli.h"
#include "uhpc/pipeline.h"

#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static const char *help =
    "usage: uhpc pipeline CONFIG.json [--out DIR] [--force STAGE]... [--threads N] [--verbose]\n"
    "                     [--json] [--quiet]\n\n"
    "Runs the image-to-model chain: [stitch ->] segment -> correlation -> pack -> damage_map ->\n"
    "run -> report, each stage in its own folder under DIR. A stage whose inputs (by content hash) "
    "and\n"
    "parameters are unchanged is not run again; --force STAGE (or all) re-runs one. A failed\n"
    "stage stops the chain and leaves earlier results intact. Fields: docs/pipeline.md.\n\n"
    "--out DIR      output folder, one sub-folder per stage (default: the configuration's\n"
    "               \"output\", else out/NAME with NAME the configuration's \"name\")\n"
    "--force STAGE  run STAGE (segment, correlation, pack, damage_map, run, report, stitch)\n"
    "               even when up to date; all = every stage; repeatable\n"
    "--threads N    worker threads of every stage (default: OMP_NUM_THREADS or all cores;\n"
    "               a run stage's own \"threads\" key wins)\n"
    "--verbose      show each stage's own output (progress, notes) as it runs; it always goes\n"
    "               to the stage folder's log.txt\n"
    "--json         print the summary (output paths, mean clinker ratio, stages with time,\n"
    "               result and warnings) on stdout instead of the table\n"
    "--quiet        no per-stage lines on stderr (the final table on stdout stays)\n\n"
    "Output: per stage one line on stderr with its time and key result (clinker ratio per\n"
    "image, correlation per material, particles and bonds, delta range, N_f or strength)\n"
    "followed by the warning lines of its log, then a table of all stages on stdout. On a\n"
    "terminal, while a stage runs: a status line with its seconds and latest output line.\n\n"
    "example: uhpc pipeline data/example/pipeline.json --out out/example\n";

int uhpc_cmd_pipeline(int argc, char **argv)
{
    const char *cmd = "pipeline";
    static const struct option opts[] = {
        {"out", required_argument, 0, 'o'}, {"force", required_argument, 0, 'f'},
        {"json", no_argument, 0, 'j'},      {"quiet", no_argument, 0, 'q'},
        {"verbose", no_argument, 0, 'v'},   {"threads", required_argument, 0, 'R'},
        {"help", no_argument, 0, 'h'},      {0, 0, 0, 0}};
    uhpc_pipeline_opts o = {0};
    int json = 0, c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'o':
            o.out_dir = optarg;
            break;
        case 'f':
            if (o.nforce < 16)
                o.force[o.nforce++] = optarg;
            break;
        case 'v':
            o.verbose = 1;
            break;
        case 'R': {
            /* the stages are child processes of this executable: they inherit the variable */
            int t, status = uhpc_cli_threads_opt(cmd, optarg, &t);
            if (status != UHPC_CLI_NEXT)
                return status;
            char v[16];
            snprintf(v, sizeof v, "%d", t);
            setenv("OMP_NUM_THREADS", v, 1);
            break;
        }
        default: {
            int r = uhpc_cli_tail_opt(cmd, help, c, &json);
            if (r != UHPC_CLI_NEXT)
                return r;
        }
        }
    }
    o.quiet = uhpc_quiet;
    if (optind >= argc)
        return uhpc_cli_usage_error(cmd, "missing CONFIG.json");
    static char exe[4096];
    ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
    if (n <= 0)
        return uhpc_error_set(UHPC_EINTERNAL, "cannot find the uhpc executable"),
               uhpc_cli_fail(cmd);
    exe[n] = 0;
    o.uhpc_exe = exe;
    json_t *sum = NULL;
    int rc = uhpc_pipeline_run(argv[optind], &o, &sum);
    if (json && sum) {
        char *t = json_dumps(sum, JSON_INDENT(2) | JSON_PRESERVE_ORDER);
        puts(t);
        free(t);
    }
    if (rc) {
        if (!json && sum && json_array_size(json_object_get(sum, "stages")))
            uhpc_pipeline_print_table(stdout, sum);
        json_decref(sum);
        return uhpc_cli_fail(cmd);
    }
    if (!json) {
        uhpc_pipeline_print_table(stdout, sum);
        printf("report: %s\ncorrelation: %s\n", json_string_value(json_object_get(sum, "report")),
               json_string_value(json_object_get(sum, "correlation_report")));
    }
    json_decref(sum);
    return 0;
}
