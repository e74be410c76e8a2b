/* Shared pieces of the thin CLI: the command table and error printing. No work happens here. */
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
/* "cpu" | "gpu" | "auto" -> UHPC_DEVICE_* */
int uhpc_cli_device(const char *opt, const char *s, int *dev);

/* The command table: one X(name, summary) line per command in tools/commands.def, in the order
 * of the method (images -> specimen -> simulation -> reports). */
#define X(name, summary) int uhpc_cmd_##name(int argc, char **argv);
#include "commands.def"
#undef X

#endif
