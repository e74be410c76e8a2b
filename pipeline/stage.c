/* Stage caching and subprocess execution for the pipeline. */
#include "uhpc/core.h"
#include "uhpc/pipeline.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/wait.h>
#include <unistd.h>

int uhpc_stage_key(const char *name, const json_t *params, const char *const *inputs, int ninputs,
                   const char *const *upstream, int nup, char key[65])
{
    /* canonical form: sorted keys, compact, so reordering a config does not re-run a stage */
    json_t *o = json_object();
    json_object_set_new(o, "stage", json_string(name));
    json_object_set(o, "params", params ? (json_t *)params : json_null());
    json_t *in = json_array();
    for (int i = 0; i < ninputs; i++) {
        char hex[65];
        if (uhpc_sha256_file(inputs[i], hex)) {
            json_decref(in);
            json_decref(o);
            return -1;
        }
        json_array_append_new(in, json_string(hex));
    }
    json_object_set_new(o, "inputs", in);
    json_t *up = json_array();
    for (int i = 0; i < nup; i++)
        json_array_append_new(up, json_string(upstream[i]));
    json_object_set_new(o, "upstream", up);
    char *t = json_dumps(o, JSON_SORT_KEYS | JSON_COMPACT);
    json_decref(o);
    uhpc_sha256_buf(t, strlen(t), key);
    free(t);
    return 0;
}

int uhpc_stage_up_to_date(const char *dir, const char *key)
{
    char p[4200];
    snprintf(p, sizeof p, "%s/.uhpc-stage.json", dir);
    json_error_t je;
    json_t *m = json_load_file(p, 0, &je);
    if (!m)
        return 0;
    int ok = 0;
    const char *k = json_string_value(json_object_get(m, "key"));
    if (k && !strcmp(k, key)) {
        ok = 1;
        size_t i;
        json_t *v;
        json_array_foreach(json_object_get(m, "outputs"), i, v)
        {
            char q[4200];
            snprintf(q, sizeof q, "%s/%s", dir, json_string_value(v));
            if (!uhpc_file_exists(q))
                ok = 0;
        }
    }
    json_decref(m);
    return ok;
}

int uhpc_stage_write_manifest(const char *dir, const char *key, const json_t *outputs,
                              double seconds)
{
    json_t *m =
        json_pack("{s:s,s:i,s:s,s:O,s:f,s:s}", "format", "uhpc-stage", "format_version", 1, "key",
                  key, "outputs", outputs, "seconds", seconds, "uhpc_version", uhpc_version());
    char *t = json_dumps(m, JSON_INDENT(2) | JSON_PRESERVE_ORDER);
    json_decref(m);
    char p[4200];
    snprintf(p, sizeof p, "%s/.uhpc-stage.json", dir);
    int rc = uhpc_write_file_atomic(p, t, strlen(t));
    free(t);
    return rc;
}

/* the child's latest complete output line (a progress line, a note), for the status line */
typedef struct {
    char cur[160], last[160];
    size_t n;
} line_keeper;

static void keep_lines(line_keeper *k, const char *buf, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        if (buf[i] == '\n' || buf[i] == '\r') {
            if (k->n) {
                memcpy(k->last, k->cur, k->n);
                k->last[k->n] = 0;
                k->n = 0;
            }
        } else if (k->n + 1 < sizeof k->cur) {
            k->cur[k->n++] = buf[i];
        }
    }
}

int uhpc_spawn_status(const char *exe, char *const args[], const char *log_path, int echo,
                      const char *status)
{
    int fd = open(log_path, O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd < 0)
        return uhpc_error_set(UHPC_EIO, "%s: cannot open log: %s", log_path, strerror(errno));
    /* the command line goes into the log first, so every stage folder says how it was made */
    dprintf(fd, "$ %s", exe);
    for (int i = 1; args[i]; i++)
        dprintf(fd, " %s", args[i]);
    dprintf(fd, "\n");
    int pp[2];
    if (pipe(pp) != 0) {
        close(fd);
        return uhpc_error_set(UHPC_EINTERNAL, "cannot create a pipe: %s", strerror(errno));
    }
    pid_t pid = fork();
    if (pid < 0) {
        close(fd);
        close(pp[0]);
        close(pp[1]);
        return uhpc_error_set(UHPC_EINTERNAL, "cannot fork: %s", strerror(errno));
    }
    if (pid == 0) {
        dup2(pp[1], 1);
        dup2(pp[1], 2);
        close(pp[0]);
        close(pp[1]);
        close(fd);
        execv(exe, args);
        _exit(127);
    }
    close(pp[1]);
    /* the stage's whole output goes to its log, and with echo to our stderr as it comes; without
     * echo on a terminal, a status line (elapsed seconds, the stage's latest line: its progress
     * every 10 s) redrawn every second, so that a long stage does not look stalled */
    int bar = !echo && status && isatty(2);
    char buf[4096];
    line_keeper lk = {.n = 0};
    double t0 = uhpc_now(), drawn = -1;
    for (;;) {
        if (bar) {
            struct pollfd pf = {.fd = pp[0], .events = POLLIN};
            int pr = poll(&pf, 1, 1000);
            if (pr < 0 && errno != EINTR)
                break;
            double t = uhpc_now();
            if (drawn < 0 || t - drawn >= 1.0) {
                /* one row of the terminal, or the erase would leave the wrapped rest behind */
                struct winsize ws;
                int cols = ioctl(2, TIOCGWINSZ, &ws) == 0 && ws.ws_col > 0 ? ws.ws_col : 80;
                char head[96];
                int hl =
                    snprintf(head, sizeof head, "uhpc pipeline: %-11s %7.0f s  ", status, t - t0);
                int room = cols - 1 - hl;
                fprintf(stderr, "\r\033[K%.*s%.*s", cols - 1, head, room > 0 ? room : 0, lk.last);
                drawn = t;
            }
            if (pr <= 0)
                continue;
        }
        ssize_t n = read(pp[0], buf, sizeof buf);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            break;
        for (ssize_t off = 0; off < n;) {
            ssize_t w = write(fd, buf + off, (size_t)(n - off));
            if (w <= 0)
                break;
            off += w;
        }
        if (echo)
            fwrite(buf, 1, (size_t)n, stderr);
        if (bar)
            keep_lines(&lk, buf, (size_t)n);
    }
    if (bar)
        fputs("\r\033[K", stderr);
    close(pp[0]);
    close(fd);
    int st;
    while (waitpid(pid, &st, 0) < 0)
        if (errno != EINTR)
            return uhpc_error_set(UHPC_EINTERNAL, "waitpid failed: %s", strerror(errno));
    if (WIFEXITED(st))
        return WEXITSTATUS(st);
    return 128 + (WIFSIGNALED(st) ? WTERMSIG(st) : 0);
}

int uhpc_spawn(const char *exe, char *const args[], const char *log_path, int echo)
{
    return uhpc_spawn_status(exe, args, log_path, echo, NULL);
}
