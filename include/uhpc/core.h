/* uhpc core: status codes, error messages, atomic output files, hashing, progress.
 *
 * Error convention (used by every module):
 *   - a function that can fail returns 0 on success and -1 on failure;
 *   - the function that *finds* the problem calls uhpc_error_set() once with the file,
 *     record/key and what was expected; callers only propagate -1;
 *   - the CLI prints "uhpc <command>: error: <message>" and exits with
 *     uhpc_status_exit_code() (2 for bad input, 1 for internal failures). */
#ifndef UHPC_CORE_H
#define UHPC_CORE_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#ifdef __cplusplus
extern "C" {
#endif

/* X(name, is_input_error, text): the one list of status codes. */
#define UHPC_STATUS_LIST(X)                                                                        \
    X(UHPC_OK, 0, "success")                                                                       \
    X(UHPC_EINVAL, 1, "invalid argument")                                                          \
    X(UHPC_ENOTFOUND, 1, "file not found")                                                         \
    X(UHPC_EFORMAT, 1, "malformed or unsupported file")                                            \
    X(UHPC_EKEY, 1, "unknown, missing or mistyped key")                                            \
    X(UHPC_ERANGE, 1, "value out of range")                                                        \
    X(UHPC_ETOOBIG, 1, "input too large for available memory")                                     \
    X(UHPC_EIO, 0, "input/output error")                                                           \
    X(UHPC_ENOMEM, 0, "out of memory")                                                             \
    X(UHPC_EDEVICE, 0, "GPU device error")                                                         \
    X(UHPC_EINTERRUPTED, 0, "interrupted")                                                         \
    X(UHPC_EINTERNAL, 0, "internal error")

typedef enum {
#define UHPC_X_ENUM(name, in, text) name,
    UHPC_STATUS_LIST(UHPC_X_ENUM)
#undef UHPC_X_ENUM
        UHPC_STATUS_COUNT
} uhpc_status;

const char *uhpc_strerror(int status);
const char *uhpc_status_name(int status);
/* 2 for errors caused by the input (bad file, option, key, value), 1 otherwise, 0 for UHPC_OK */
int uhpc_status_exit_code(int status);

/* Record an error. The first message set since the last uhpc_error_clear() wins, so the
 * place that found the problem owns the message. Always returns -1 for `return
 * uhpc_error_set(...)`. */
int uhpc_error_set(int status, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
int uhpc_error_code(void);
const char *uhpc_error_message(void);
void uhpc_error_clear(void);

/* Allocation helpers that set UHPC_ENOMEM (with `what` in the message) on failure. */
void *uhpc_calloc(size_t n, size_t size, const char *what);
void *uhpc_malloc(size_t size, const char *what);
/* Ask for transparent huge pages over a large block not yet touched (uhpc_calloc and
 * uhpc_malloc do it for blocks of 8 MiB and more): fewer page faults on first touch. */
void uhpc_mem_advise_huge(void *p, size_t bytes);

/* ---- atomic output ----
 * uhpc_out_begin() reserves "<dir>/.<name>.tmp.<pid>.<k>" next to the final path and registers it,
 * so that it is removed on failure, on exit and on SIGINT/SIGTERM; uhpc_out_commit() renames it
 * over the final path. A killed run therefore never leaves a partial file under the final name. */
typedef struct {
    char final_path[4096];
    char tmp_path[4096];
    int active;
} uhpc_out;

int uhpc_out_begin(uhpc_out *o, const char *final_path);
int uhpc_out_commit(uhpc_out *o);
void uhpc_out_abort(uhpc_out *o);
/* Write a whole buffer atomically. */
int uhpc_write_file_atomic(const char *path, const void *data, size_t n);
/* Read a whole file (NUL-terminated); sets UHPC_ENOTFOUND/UHPC_EIO naming the path. */
int uhpc_read_file(const char *path, char **data, size_t *n);
/* mkdir -p; error names the path */
int uhpc_mkdir_p(const char *path);
int uhpc_file_exists(const char *path);

/* SHA-256 (OpenSSL) of a file as 64 hex chars + NUL. */
int uhpc_sha256_file(const char *path, char hex[65]);
void uhpc_sha256_buf(const void *data, size_t n, char hex[65]);

/* ---- version ---- */
const char *uhpc_version(void);      /* e.g. "0.1.0" */
const char *uhpc_git_revision(void); /* short hash, "unknown" outside git */
int uhpc_have_cuda(void);            /* 1 when the CUDA path was compiled in */

/* ---- progress ----
 * A bar with rate and ETA when stderr is a terminal, plain periodic lines otherwise, nothing
 * with quiet set. */
typedef struct {
    const char *label;
    double total;
    double t0, last;
    int tty, quiet;
    /* total is a limit the work may stop before (fatigue.max_cycles, static.max_strain): the ETA
     * is not the time the work will take, so it is printed as "N s to the limit". Set after
     * uhpc_progress_start. */
    int total_is_limit;
} uhpc_progress;

void uhpc_progress_start(uhpc_progress *p, const char *label, double total, int quiet);
/* A sink for the progress of library loops: while set, uhpc_progress_start (done = 0) and every
 * uhpc_progress_update call it, unthrottled, instead of printing (not with quiet), with the
 * label, done, total and the seconds since the start, so that a command words its lines in its
 * own units; NULL restores the built-in output. */
typedef void (*uhpc_progress_sink)(void *ctx, const char *label, double done, double total,
                                   double elapsed_s);
void uhpc_progress_set_sink(uhpc_progress_sink fn, void *ctx);
void uhpc_progress_update(uhpc_progress *p, double done);
void uhpc_progress_finish(uhpc_progress *p);
double uhpc_now(void); /* monotonic seconds */

/* Global verbosity for library messages (progress, notes). */
extern int uhpc_quiet;
void uhpc_note(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

/* SIGINT/SIGTERM handling: after uhpc_install_signal_handlers(), uhpc_interrupted() becomes 1 on a
 * signal so that long loops can checkpoint and stop; a second signal exits at once (temp files are
 * still removed). */
void uhpc_install_signal_handlers(void);
int uhpc_interrupted(void);

#ifdef __cplusplus
}
#endif
#endif
