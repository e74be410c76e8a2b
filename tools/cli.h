/* Shared pieces of the thin CLI: the command table, error printing and the options several
 * commands share. No work happens here. */
#ifndef UHPC_TOOLS_CLI_H
#define UHPC_TOOLS_CLI_H

#include "uhpc/core.h"

typedef struct {
    const char *name;
    int (*main)(int argc, char **argv);
    const char *summary;
} uhpc_command;

/* Print "uhpc <cmd>: error: <message>" and return the exit status (2 bad input, 1 internal). */
int uhpc_cli_fail(const char *cmd);
/* Print a usage error ("uhpc <cmd>: error: ...; try uhpc <cmd> --help") and return 2. */
int uhpc_cli_usage_error(const char *cmd, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));
/* Parse a double option value; on failure sets the error naming the option. */
int uhpc_cli_double(const char *opt, const char *s, double *v);
int uhpc_cli_long(const char *opt, const char *s, long *v);
/* The same with a range: lo (or > lo when lo_open) .. hi; the error names option, value, range */
int uhpc_cli_double_in(const char *opt, const char *s, double lo, int lo_open, double hi,
                       const char *unit, double *v);
int uhpc_cli_long_in(const char *opt, const char *s, long lo, long hi, long *v);
/* A thread count: 1 .. the machine's online cores, more only with UHPC_FORCE_THREADS=1 */
int uhpc_cli_threads(const char *opt, const char *s, int *threads);
/* "cpu" | "gpu" | "auto" -> UHPC_DEVICE_* */
int uhpc_cli_device(const char *opt, const char *s, int *dev);
/* --device D and --threads N in a command's option switch, the same for every command that
 * computes: *dev gets UHPC_DEVICE_* (uhpc_cli_device), *threads 1 .. the machine's cores
 * (uhpc_cli_threads). Return UHPC_CLI_NEXT, or 2 after the usage error naming the option. */
int uhpc_cli_device_opt(const char *cmd, const char *arg, int *dev);
int uhpc_cli_threads_opt(const char *cmd, const char *arg, int *threads);

/* The options several commands share, as data: what they set (--quiet sets uhpc_quiet), its
 * defaults, and one getopt_long table entry each. A command lists those it takes in its table,
 * keeps their characters out of its own switch and passes every other character to
 * uhpc_cli_common_opt. */
typedef struct {
    const char *out, *pack, *params, *work; /* NULL when not given */
    double tol_delta;                       /* --tol-delta D, in (0, 1); default 0.01 */
    int device;                             /* --device cpu|gpu|auto; default auto */
    int keep;                               /* --keep-runs */
    int threads;                            /* --threads N, 1..4096; 0 = not given */
    int json;                               /* --json */
} uhpc_cli_common;
/* clang-format off */
#define UHPC_CLI_COMMON_INIT   {.tol_delta = 0.01, .device = UHPC_DEVICE_AUTO}
#define UHPC_CLI_OPT_OUT       {"out", required_argument, 0, 'o'}
#define UHPC_CLI_OPT_PACK      {"pack", required_argument, 0, 'p'}
#define UHPC_CLI_OPT_PARAMS    {"params", required_argument, 0, 'P'}
#define UHPC_CLI_OPT_WORK      {"work", required_argument, 0, 'w'}
#define UHPC_CLI_OPT_TOL_DELTA {"tol-delta", required_argument, 0, 'T'}
#define UHPC_CLI_OPT_DEVICE    {"device", required_argument, 0, 'D'}
#define UHPC_CLI_OPT_KEEP_RUNS {"keep-runs", no_argument, 0, 'k'}
#define UHPC_CLI_OPT_THREADS   {"threads", required_argument, 0, 'R'}
/* --json, --quiet, --help and the table's end */
#define UHPC_CLI_OPTS_END      {"json", no_argument, 0, 'j'}, {"quiet", no_argument, 0, 'q'}, \
                               {"help", no_argument, 0, 'h'}, {0, 0, 0, 0}
/* clang-format on */

/* Printed after every command's --help text. */
#define UHPC_CLI_HELP_FOOTER                                                                       \
    "\nEvery command: --help (this text), --version (uhpc's version). Exit status: 0 done, 2 "     \
    "bad\n"                                                                                        \
    "input (nothing written), 1 internal error.\n"

/* uhpc_cli_common_opt took the option: parsing goes on. */
#define UHPC_CLI_NEXT (-1)
/* One option character c (argument arg) of a getopt_long loop that the command's own switch
 * does not handle: a shared option is stored in *o (a bad value: usage error naming the
 * option); 'h' prints help to stdout; anything else is a usage error "bad option". Returns
 * UHPC_CLI_NEXT, or the exit status the command returns now (0 after --help, 2). */
int uhpc_cli_common_opt(const char *cmd, const char *help, int c, const char *arg,
                        uhpc_cli_common *o);

/* The end of every command's option switch: 'j' sets *json, 'q' sets uhpc_quiet, 'h' prints
 * help to stdout (exit status 0), anything else is the usage error "bad option" (2). Returns
 * UHPC_CLI_NEXT or the exit status the command returns now. Commands whose own letters differ
 * from uhpc_cli_common's call this one instead of uhpc_cli_common_opt. */
int uhpc_cli_tail_opt(const char *cmd, const char *help, int c, int *json);

/* The command table: one X(name, summary) line per command in tools/commands.def, in the order
 * of the method (images -> specimen -> simulation -> reports). */
#define X(name, summary) int uhpc_cmd_##name(int argc, char **argv);
#include "commands.def"
#undef X

#endif
