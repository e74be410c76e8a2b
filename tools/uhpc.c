/* uhpc: git-style front end. Option parsing and printing only; the work is in the libraries. */
#include "cli.h"
#include "uhpc/h5util.h"
#include "uhpc/solver.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static const uhpc_command commands[] = {
#define X(name, summary) {#name, uhpc_cmd_##name, summary},
#include "commands.def"
#undef X
};
#define NCMD (sizeof commands / sizeof commands[0])

int uhpc_cli_fail(const char *cmd)
{
    int code = uhpc_error_code();
    fprintf(stderr, "uhpc %s: error: %s\n", cmd, uhpc_error_message());
    return uhpc_status_exit_code(code ? code : UHPC_EINTERNAL);
}

int uhpc_cli_usage_error(const char *cmd, const char *fmt, ...)
{
    va_list ap;
    fprintf(stderr, "uhpc %s: error: ", cmd);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fprintf(stderr, " (try: uhpc %s --help)\n", cmd);
    return 2;
}

int uhpc_cli_double(const char *opt, const char *s, double *v)
{
    char *end;
    *v = strtod(s, &end);
    if (end == s || *end)
        return uhpc_error_set(UHPC_EINVAL, "option %s: \"%s\" is not a number", opt, s);
    /* no option takes NaN or an infinity: they would reach integer casts and loop bounds */
    if (!isfinite(*v))
        return uhpc_error_set(UHPC_EINVAL, "option %s: \"%s\" is not a finite number", opt, s);
    return 0;
}

int uhpc_cli_long(const char *opt, const char *s, long *v)
{
    char *end;
    errno = 0;
    *v = strtol(s, &end, 10);
    if (end == s || *end)
        return uhpc_error_set(UHPC_EINVAL, "option %s: \"%s\" is not an integer", opt, s);
    if (errno == ERANGE)
        return uhpc_error_set(UHPC_EINVAL, "option %s: \"%s\" is too large", opt, s);
    return 0;
}

int uhpc_cli_double_in(const char *opt, const char *s, double lo, int lo_open, double hi,
                       const char *unit, double *v)
{
    if (uhpc_cli_double(opt, s, v))
        return -1;
    if (*v > hi || (lo_open ? !(*v > lo) : *v < lo))
        return uhpc_error_set(UHPC_EINVAL, "option %s: %s is out of range: expected %s%g .. %g%s%s",
                              opt, s, lo_open ? "> " : "", lo, hi, *unit ? " " : "", unit);
    return 0;
}

int uhpc_cli_long_in(const char *opt, const char *s, long lo, long hi, long *v)
{
    if (uhpc_cli_long(opt, s, v))
        return -1;
    if (*v < lo || *v > hi)
        return uhpc_error_set(UHPC_EINVAL, "option %s: %s is out of range: expected %ld .. %ld",
                              opt, s, lo, hi);
    return 0;
}

int uhpc_cli_threads(const char *opt, const char *s, int *threads)
{
    long n, cores = sysconf(_SC_NPROCESSORS_ONLN);
    const char *force = getenv("UHPC_FORCE_THREADS");
    if (cores < 1)
        cores = 1;
    if (uhpc_cli_long_in(opt, s, 1, 4096, &n))
        return -1;
    if (n > cores && !(force && !strcmp(force, "1")))
        return uhpc_error_set(UHPC_EINVAL,
                              "option %s: %ld threads on a machine with %ld cores: expected 1 .. "
                              "%ld (set UHPC_FORCE_THREADS=1 to go beyond)",
                              opt, n, cores, cores);
    *threads = (int)n;
    return 0;
}

int uhpc_cli_device(const char *opt, const char *s, int *dev)
{
    if (!strcmp(s, "cpu"))
        *dev = UHPC_DEVICE_CPU;
    else if (!strcmp(s, "gpu"))
        *dev = UHPC_DEVICE_GPU;
    else if (!strcmp(s, "auto"))
        *dev = UHPC_DEVICE_AUTO;
    else
        return uhpc_error_set(UHPC_EINVAL, "option %s: \"%s\": expected cpu, gpu or auto", opt, s);
    return 0;
}

int uhpc_cli_device_opt(const char *cmd, const char *arg, int *dev)
{
    if (uhpc_cli_device("--device", arg, dev))
        return uhpc_cli_usage_error(cmd, "%s", uhpc_error_message());
    return UHPC_CLI_NEXT;
}

int uhpc_cli_threads_opt(const char *cmd, const char *arg, int *threads)
{
    if (uhpc_cli_threads("--threads", arg, threads))
        return uhpc_cli_usage_error(cmd, "%s", uhpc_error_message());
    return UHPC_CLI_NEXT;
}

int uhpc_cli_common_opt(const char *cmd, const char *help, int c, const char *arg,
                        uhpc_cli_common *o)
{
    switch (c) {
    case 'o':
        o->out = arg;
        break;
    case 'p':
        o->pack = arg;
        break;
    case 'P':
        o->params = arg;
        break;
    case 'w':
        o->work = arg;
        break;
    case 'T':
        if (uhpc_cli_double("--tol-delta", arg, &o->tol_delta) ||
            !(o->tol_delta > 0 && o->tol_delta < 1))
            return uhpc_cli_usage_error(cmd, "--tol-delta must be in (0, 1)");
        break;
    case 'D':
        return uhpc_cli_device_opt(cmd, arg, &o->device);
    case 'k':
        o->keep = 1;
        break;
    case 'R': {
        long n;
        if (uhpc_cli_long("--threads", arg, &n) || n < 1 || n > 4096)
            return uhpc_cli_usage_error(cmd, "--threads \"%s\": expected 1 to 4096", arg);
        o->threads = (int)n;
        break;
    }
    default:
        return uhpc_cli_tail_opt(cmd, help, c, &o->json);
    }
    return UHPC_CLI_NEXT;
}

int uhpc_cli_tail_opt(const char *cmd, const char *help, int c, int *json)
{
    switch (c) {
    case 'j':
        *json = 1;
        return UHPC_CLI_NEXT;
    case 'q':
        uhpc_quiet = 1;
        return UHPC_CLI_NEXT;
    case 'h':
        fputs(help, stdout);
        fputs(UHPC_CLI_HELP_FOOTER, stdout);
        return 0;
    default:
        return uhpc_cli_usage_error(cmd, "bad option");
    }
}

static void print_version(void)
{
    printf("uhpc %s (git %s, CUDA %s)\n", uhpc_version(), uhpc_git_revision(),
           uhpc_have_cuda() ? "built in" : "not built");
}

static void usage(FILE *f)
{
    fprintf(f,
            "usage: uhpc [--version] [--help] <command> [options]\n\n"
            "Fatigue of ultra-high-performance concrete: from BSE-SEM images and micro-CT grain\n"
            "meshes to bonded-particle fatigue simulations (Rybczynski et al., Materials 2021).\n\n"
            "commands:\n");
    for (size_t i = 0; i < NCMD; i++) {
        char name[32];
        snprintf(name, sizeof name, "%s", commands[i].name);
        for (char *p = name; *p; p++)
            if (*p == '_')
                *p = '-';
        fprintf(f, "  %-12s %s\n", name, commands[i].summary);
    }
    fprintf(f, "\nRun 'uhpc <command> --help' for a command's options and an example.\n%s",
            UHPC_CLI_HELP_FOOTER);
}

int main(int argc, char **argv)
{
    /* every file is closed (and its close checked) by the code that wrote it; HDF5's own
     * clean-up at exit would close again a file whose close failed (disk full) and crash */
    H5dont_atexit();
    if (argc < 2) {
        usage(stderr);
        return 2;
    }
    const char *c = argv[1];
    if (!strcmp(c, "--help") || !strcmp(c, "-h") || !strcmp(c, "help")) {
        usage(stdout);
        return 0;
    }
    if (!strcmp(c, "--version")) {
        print_version();
        return 0;
    }
    char name[64];
    snprintf(name, sizeof name, "%s", c);
    for (char *p = name; *p; p++)
        if (*p == '-')
            *p = '_';
    for (size_t i = 0; i < NCMD; i++)
        if (!strcmp(commands[i].name, name)) {
            /* --version is the same for every command and sub-command */
            for (int k = 2; k < argc && strcmp(argv[k], "--"); k++)
                if (!strcmp(argv[k], "--version")) {
                    print_version();
                    return 0;
                }
            uhpc_install_signal_handlers();
            return commands[i].main(argc - 1, argv + 1);
        }
    fprintf(stderr, "uhpc: error: unknown command \"%s\" (see uhpc --help)\n", c);
    return 2;
}
