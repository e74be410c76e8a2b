/* uhpc campaign plan|run|task|status|collect|submit: many runs from one campaign file
 * (docs/campaign.md). All work is in the campaign library (include/uhpc/campaign.h). */
#include "cli.h"
#include "uhpc/campaign.h"
#include "uhpc/solver.h"

#include <errno.h>
#include <getopt.h>
#include <jansson.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

static const char *campaign_help =
    "usage: uhpc campaign plan FILE --out DIR\n"
    "       uhpc campaign run DIR [--jobs N] [--device cpu|gpu|auto] [--threads N]\n"
    "                         [--retry-failed]\n"
    "       uhpc campaign task DIR INDEX [--device cpu|gpu|auto] [--threads N] [--retry-failed]\n"
    "       uhpc campaign status DIR [--json]\n"
    "       uhpc campaign collect DIR --out TABLE.csv\n"
    "       uhpc campaign submit DIR [--partition P] [--gpus-per-task G] [--time T]\n"
    "                            [--max-parallel M] [--sbatch-arg ARG]... [--no-submit]\n"
    "                            [--retry-failed]\n\n"
    "plan     expand a campaign file (base scene, parameters, axes, protocol) into task\n"
    "         folders named by the SHA-256 of their inputs and DIR/campaign.json\n"
    "run      run the tasks that are not done, N at a time (default 1), with checkpoints;\n"
    "         run again after an interruption to resume; a failed task stays failed\n"
    "         (exit status and message in its failed.json) unless --retry-failed\n"
    "task     run one task (idempotent: done -> exit 0; a checkpoint -> resume)\n"
    "status   tasks done / running / pending / failed (failed ones: exit status, log and\n"
    "         its last line), from the task folders (no Slurm accounting needed)\n"
    "collect  one CSV row per task: axis values, modulus, strength, strain at peak, N_f or\n"
    "         run-out, cycles, wall time, device (a runs manifest for uhpc report runs)\n"
    "submit   write DIR/slurm/array.sbatch (a Slurm job array of `campaign task`) and sbatch it\n\n"
    "options:\n"
    "  --out DIR|FILE       plan: the campaign folder to create; collect: the CSV table to write\n"
    "  --jobs N             run: tasks at a time, 1 .. 4096 (default 1)\n"
    "  --device cpu|gpu|auto  run, task: where every run goes (default auto: gpu when\n"
    "                       available; uhpc run --device)\n"
    "  --threads N          run, task: CPU threads of every run (default: the campaign\n"
    "                       parameters' \"threads\", 0 there = all cores); with --jobs N on C\n"
    "                       cores, C/N\n"
    "  --retry-failed       run, task, submit: run the failed tasks again\n"
    "  --partition P        submit: Slurm partition (default: none, the site's default)\n"
    "  --gpus-per-task G    submit: GPUs per array element, 0 .. 64 (default 0: CPU tasks;\n"
    "                       > 0: the elements run with --device gpu)\n"
    "  --time T             submit: Slurm time limit per element, e.g. 04:00:00 (default: none)\n"
    "  --max-parallel M     submit: at most M elements at a time (%M of --array; default 0:\n"
    "                       no limit)\n"
    "  --sbatch-arg ARG     submit: one more #SBATCH line, e.g. --sbatch-arg=--account=proj\n"
    "                       (repeatable)\n"
    "  --no-submit          submit: write the script, do not call sbatch\n"
    "  --json               plan, status: print JSON on stdout\n"
    "  --quiet              no progress lines\n\n"
    "example: uhpc campaign plan table5.json --out t5 && uhpc campaign run t5 --jobs 2 &&\n"
    "         uhpc campaign collect t5 --out t5/table.csv\n";

static int status_print(const char *dir, int json)
{
    uhpc_campaign_counts c;
    json_t *tasks = NULL;
    json_t *slurm = NULL;
    if (uhpc_campaign_status(dir, &c, &tasks) || uhpc_campaign_slurm_status(dir, &slurm)) {
        if (tasks)
            json_decref(tasks);
        return uhpc_cli_fail("campaign");
    }
    if (json) {
        json_t *o =
            json_pack("{s:s,s:I,s:I,s:I,s:I,s:I,s:I,s:o}", "campaign", dir, "tasks",
                      (json_int_t)c.n, "done", (json_int_t)c.done, "running", (json_int_t)c.running,
                      "pending", (json_int_t)c.pending, "failed", (json_int_t)c.failed, "resumable",
                      (json_int_t)c.resumable, "task_states", tasks);
        json_object_set_new(o, "slurm", slurm ? slurm : json_null());
        char *t = json_dumps(o, JSON_INDENT(2) | JSON_PRESERVE_ORDER);
        puts(t);
        free(t);
        json_decref(o);
        return 0;
    }
    printf("%s: %zu tasks: %zu done, %zu running, %zu pending (%zu with a checkpoint), %zu "
           "failed\n",
           dir, c.n, c.done, c.running, c.pending, c.resumable, c.failed);
    if (slurm) {
        printf("  slurm job %s (%s):", json_string_value(json_object_get(slurm, "job_id")),
               json_string_value(json_object_get(slurm, "source")));
        const char *k;
        json_t *v;
        int any = 0;
        json_object_foreach(json_object_get(slurm, "states"), k, v)
        {
            printf("%s %lld %s", any ? "," : "", (long long)json_integer_value(v), k);
            any = 1;
        }
        printf("%s\n", any ? "" : " no array tasks queued");
        json_decref(slurm);
    }
    size_t i;
    json_t *t;
    json_array_foreach(tasks, i, t)
    {
        if (strcmp(json_string_value(json_object_get(t, "state")), "failed"))
            continue;
        printf("  task %lld (%s) failed in %s, exit status %lld: %s\n    log: %s\n    last log "
               "line: %s\n",
               (long long)json_integer_value(json_object_get(t, "index")),
               json_string_value(json_object_get(t, "dir")),
               json_string_value(json_object_get(t, "stage")) ?: "?",
               (long long)json_integer_value(json_object_get(t, "exit_status")),
               json_string_value(json_object_get(t, "error")) ?: "?",
               json_string_value(json_object_get(t, "log")),
               json_string_value(json_object_get(t, "log_tail")) ?: "");
    }
    json_decref(tasks);
    return 0;
}

int uhpc_cmd_campaign(int argc, char **argv)
{
    const char *cmd = "campaign";
    if (argc < 2 || !strcmp(argv[1], "--help") || !strcmp(argv[1], "-h")) {
        fputs(campaign_help, argc < 2 ? stderr : stdout);
        fputs(UHPC_CLI_HELP_FOOTER, argc < 2 ? stderr : stdout);
        return argc < 2 ? 2 : 0;
    }
    const char *sub = argv[1];
    if (strcmp(sub, "plan") && strcmp(sub, "run") && strcmp(sub, "task") && strcmp(sub, "status") &&
        strcmp(sub, "collect") && strcmp(sub, "submit"))
        return uhpc_cli_usage_error(cmd,
                                    "unknown subcommand \"%s\" (expected plan, run, task, status, "
                                    "collect or submit)",
                                    sub);
    const char *out = NULL, *partition = NULL, *time_ = NULL;
    long jobs = 1, gpus = 0, maxpar = 0;
    int json = 0, device = UHPC_DEVICE_AUTO, no_submit = 0, retry = 0, threads = 0;
    const char *extra[64];
    int nextra = 0;
    static const struct option opts[] = {{"out", required_argument, 0, 'o'},
                                         {"jobs", required_argument, 0, 'J'},
                                         {"device", required_argument, 0, 'd'},
                                         {"partition", required_argument, 0, 'p'},
                                         {"gpus-per-task", required_argument, 0, 'g'},
                                         {"time", required_argument, 0, 't'},
                                         {"max-parallel", required_argument, 0, 'm'},
                                         {"sbatch-arg", required_argument, 0, 'a'},
                                         {"no-submit", no_argument, 0, 'n'},
                                         {"retry-failed", no_argument, 0, 'r'},
                                         {"threads", required_argument, 0, 'T'},
                                         {"json", no_argument, 0, 'j'},
                                         {"quiet", no_argument, 0, 'q'},
                                         {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    optind = 1;
    int c, status;
    /* getopt_long sees the subcommand's arguments only */
    argc--, argv++;
    while ((c = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'o':
            out = optarg;
            break;
        case 'J':
            if (uhpc_cli_long("--jobs", optarg, &jobs) || jobs < 1 || jobs > 4096)
                return uhpc_cli_usage_error(cmd, "--jobs \"%s\": expected an integer 1 .. 4096",
                                            optarg);
            break;
        case 'd':
            if ((status = uhpc_cli_device_opt(cmd, optarg, &device)) != UHPC_CLI_NEXT)
                return status;
            break;
        case 'p':
            partition = optarg;
            break;
        case 'g':
            if (uhpc_cli_long("--gpus-per-task", optarg, &gpus) || gpus < 0 || gpus > 64)
                return uhpc_cli_usage_error(
                    cmd, "--gpus-per-task \"%s\": expected an integer 0 .. 64", optarg);
            break;
        case 't':
            time_ = optarg;
            break;
        case 'm':
            if (uhpc_cli_long("--max-parallel", optarg, &maxpar) || maxpar < 0 || maxpar > 1000000)
                return uhpc_cli_usage_error(cmd, "--max-parallel \"%s\": expected an integer >= 0",
                                            optarg);
            break;
        case 'a':
            if (nextra == 64)
                return uhpc_cli_usage_error(cmd, "more than 64 --sbatch-arg options");
            extra[nextra++] = optarg;
            break;
        case 'n':
            no_submit = 1;
            break;
        case 'r':
            retry = 1;
            break;
        case 'T':
            if ((status = uhpc_cli_threads_opt(cmd, optarg, &threads)) != UHPC_CLI_NEXT)
                return status;
            break;
        default: {
            int r = uhpc_cli_tail_opt(cmd, campaign_help, c, &json);
            if (r != UHPC_CLI_NEXT)
                return r;
        }
        }
    }
    int npos = argc - optind;
    char **pos = argv + optind;
    int want = !strcmp(sub, "task") ? 2 : 1;
    if (npos < want)
        return uhpc_cli_usage_error(cmd, "campaign %s needs %s", sub,
                                    !strcmp(sub, "plan")   ? "a campaign FILE"
                                    : !strcmp(sub, "task") ? "DIR and INDEX"
                                                           : "a campaign DIR");
    if (npos > want)
        return uhpc_cli_usage_error(cmd, "unexpected argument \"%s\"", pos[want]);
    uhpc_campaign_run_opts ro = {.jobs = (int)jobs,
                                 .device = device,
                                 .threads = threads,
                                 .quiet = uhpc_quiet,
                                 .retry_failed = retry};

    if (!strcmp(sub, "plan")) {
        if (!out)
            return uhpc_cli_usage_error(cmd, "campaign plan needs --out DIR");
        size_t n;
        double t0 = uhpc_now();
        if (uhpc_campaign_plan(pos[0], out, &n))
            return uhpc_cli_fail(cmd);
        if (json)
            printf("{\"campaign\": \"%s\", \"tasks\": %zu, \"seconds\": %.3f}\n", out, n,
                   uhpc_now() - t0);
        else if (!uhpc_quiet)
            printf("%s: %zu tasks planned in %s\n", pos[0], n, out);
        return 0;
    }
    if (!strcmp(sub, "run")) {
        uhpc_campaign_counts cc;
        uhpc_install_signal_handlers();
        if (uhpc_campaign_run(pos[0], &ro, &cc)) {
            int code = uhpc_error_code();
            int rc = uhpc_cli_fail(cmd);
            return code == UHPC_EINTERRUPTED ? 130 : rc;
        }
        if (!uhpc_quiet)
            printf("%s: %zu tasks done\n", pos[0], cc.done);
        return 0;
    }
    if (!strcmp(sub, "task")) {
        long idx;
        if (uhpc_cli_long("INDEX", pos[1], &idx) || idx < 0)
            return uhpc_cli_usage_error(cmd, "INDEX \"%s\": expected an integer >= 0", pos[1]);
        uhpc_install_signal_handlers();
        if (uhpc_campaign_task(pos[0], (size_t)idx, &ro)) {
            int code = uhpc_error_code();
            int rc = uhpc_cli_fail(cmd);
            return code == UHPC_EINTERRUPTED ? 130 : rc;
        }
        return 0;
    }
    if (!strcmp(sub, "status"))
        return status_print(pos[0], json);
    if (!strcmp(sub, "collect")) {
        if (!out)
            return uhpc_cli_usage_error(cmd, "campaign collect needs --out TABLE.csv");
        size_t n;
        if (uhpc_campaign_collect(pos[0], out, &n))
            return uhpc_cli_fail(cmd);
        if (!uhpc_quiet)
            printf("%s: %zu rows\n", out, n);
        return 0;
    }
    /* submit */
    uhpc_campaign_slurm_opts so = {.partition = partition,
                                   .gpus_per_task = (int)gpus,
                                   .time = time_,
                                   .max_parallel = (int)maxpar,
                                   .extra = extra,
                                   .nextra = nextra,
                                   .retry_failed = retry};
    char path[4200];
    if (uhpc_campaign_sbatch(pos[0], &so, path, sizeof path))
        return uhpc_cli_fail(cmd);
    if (no_submit) {
        if (!uhpc_quiet)
            printf("%s written (not submitted)\n", path);
        return 0;
    }
    char jp[4300];
    snprintf(jp, sizeof jp, "%s", path);
    char *sl = strrchr(jp, '/');
    snprintf(sl + 1, sizeof jp - (size_t)(sl + 1 - jp), "job_id");
    int fd[2];
    if (pipe(fd) != 0) {
        uhpc_error_set(UHPC_EIO, "pipe: %s", strerror(errno));
        return uhpc_cli_fail(cmd);
    }
    signal(SIGCHLD, SIG_DFL);
    fflush(NULL);
    pid_t pid = fork();
    if (pid == 0) {
        dup2(fd[1], 1);
        close(fd[0]);
        close(fd[1]);
        execlp("sbatch", "sbatch", "--parsable", path, (char *)NULL);
        fprintf(stderr, "sbatch: %s\n", strerror(errno));
        _exit(127);
    }
    close(fd[1]);
    char id[256] = "";
    ssize_t k = read(fd[0], id, sizeof id - 1);
    close(fd[0]);
    int st = 0;
    waitpid(pid, &st, 0);
    if (!WIFEXITED(st) || WEXITSTATUS(st) != 0 || k <= 0) {
        uhpc_error_set(WIFEXITED(st) && WEXITSTATUS(st) == 127 ? UHPC_EINVAL : UHPC_EIO,
                       "sbatch %s failed (status %d); the script is written: submit it where "
                       "Slurm runs, or pass --no-submit",
                       path, WIFEXITED(st) ? WEXITSTATUS(st) : -1);
        return uhpc_cli_fail(cmd);
    }
    id[k] = 0;
    id[strcspn(id, ";\n")] = 0;
    char line[300];
    int n = snprintf(line, sizeof line, "%s\n", id);
    if (uhpc_write_file_atomic(jp, line, (size_t)n))
        return uhpc_cli_fail(cmd);
    if (!uhpc_quiet)
        printf("%s: submitted as job %s\n", path, id);
    return 0;
}
