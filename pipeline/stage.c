/* Stage caching and subprocess execution for the pipeline. */
#include "uhpc/core.h"
#include "uhpc/pipeline.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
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

int uhpc_spawn(const char *exe, char *const args[], const char *log_path, int echo)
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
    /* the stage's whole output goes to its log, and with echo to our stderr as it comes */
    char buf[4096];
    for (;;) {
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
    }
    close(pp[0]);
    close(fd);
    int status;
    while (waitpid(pid, &status, 0) < 0)
        if (errno != EINTR)
            return uhpc_error_set(UHPC_EINTERNAL, "waitpid failed: %s", strerror(errno));
    if (WIFEXITED(status))
        return WEXITSTATUS(status);
    return 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}
