/* uhpc campaign task / run / status: one task through uhpc_run() with checkpoints, the local
 * runner (child processes, N at a time) and the per-task states. A task's state lives in its
 * folder: done.json (finished), failed.json (the error and the log), <stage>.h5.run/ (a
 * checkpoint to resume from) and the lock file (flock, held while it runs). */
#include "campaign_internal.h"
#include "uhpc/config.h"
#include "uhpc/core.h"
#include "uhpc/solver.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

/* ---- manifest ---- */

int uhpc_cmanifest_load(const char *dir, uhpc_cmanifest *m)
{
    memset(m, 0, sizeof *m);
    snprintf(m->dir, sizeof m->dir, "%s", dir);
    snprintf(m->path, sizeof m->path, "%s/campaign.json", dir);
    if (!uhpc_file_exists(m->path))
        return uhpc_error_set(UHPC_ENOTFOUND,
                              "%s: no campaign.json (make one with uhpc campaign plan FILE --out "
                              "%s)",
                              dir, dir);
    if (uhpc_cfg_load(m->path, &m->root))
        return -1;
    const char *fmt = json_string_value(json_object_get(m->root, "format"));
    json_t *v = json_object_get(m->root, "format_version");
    m->tasks = json_object_get(m->root, "tasks");
    m->axis_keys = json_object_get(m->root, "axes");
    if (!fmt || strcmp(fmt, UHPC_CAMPAIGN_FORMAT) || !json_is_integer(v) ||
        !json_is_array(m->tasks) || !json_is_array(m->axis_keys)) {
        uhpc_cmanifest_free(m);
        return uhpc_error_set(UHPC_EFORMAT, "%s: not a uhpc campaign manifest", m->path);
    }
    if (json_integer_value(v) != UHPC_CAMPAIGN_FORMAT_VERSION) {
        uhpc_error_set(UHPC_EFORMAT, "%s: format_version %lld, this uhpc reads %d", m->path,
                       (long long)json_integer_value(v), UHPC_CAMPAIGN_FORMAT_VERSION);
        uhpc_cmanifest_free(m);
        return -1;
    }
    m->n = json_array_size(m->tasks);
    for (size_t i = 0; i < m->n; i++) {
        const json_t *t = json_array_get(m->tasks, i);
        int p;
        if (!uhpc_ctask_str(t, "id") || !uhpc_ctask_str(t, "dir") || !uhpc_ctask_str(t, "scene") ||
            !uhpc_ctask_str(t, "protocol") ||
            uhpc_campaign_protocol_parse(uhpc_ctask_str(t, "protocol"), &p) ||
            !json_is_object(json_object_get(t, "axes"))) {
            uhpc_error_set(UHPC_EFORMAT, "%s: task %zu is malformed", m->path, i);
            uhpc_cmanifest_free(m);
            return -1;
        }
    }
    return 0;
}

void uhpc_cmanifest_free(uhpc_cmanifest *m)
{
    if (m->root)
        json_decref(m->root);
    m->root = NULL;
}

const char *uhpc_ctask_str(const json_t *t, const char *key)
{
    return json_string_value(json_object_get(t, key));
}

int uhpc_ctask_protocol(const json_t *t)
{
    int p = 0;
    uhpc_campaign_protocol_parse(uhpc_ctask_str(t, "protocol"), &p);
    return p;
}

void uhpc_ctask_path(const uhpc_cmanifest *m, const json_t *t, const char *name, char *out,
                     size_t n)
{
    snprintf(out, n, "%s/%s%s%s", m->dir, uhpc_ctask_str(t, "dir"), name[0] ? "/" : "", name);
}

/* ---- one task ---- */

static int write_json_file(const char *path, json_t *j)
{
    char *t = json_dumps(j, JSON_INDENT(1) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(17));
    json_decref(j);
    if (!t)
        return uhpc_error_set(UHPC_ENOMEM, "out of memory");
    int rc = uhpc_write_file_atomic(path, t, strlen(t));
    free(t);
    return rc;
}

static const char *self_exe(const char *exe, char *buf, size_t n)
{
    if (exe)
        return exe;
    ssize_t k = readlink("/proc/self/exe", buf, n - 1);
    if (k <= 0)
        return "uhpc";
    buf[k] = 0;
    return buf;
}

/* uhpc pack ARGS --seed S --out ABS, run from the campaign file's folder (relative paths in the
 * recipe are relative to the campaign file) */
static int build_pack_scene(const uhpc_cmanifest *m, const json_t *t, const char *out,
                            const uhpc_campaign_run_opts *o)
{
    const json_t *pk = json_object_get(t, "pack");
    const json_t *args = json_object_get(pk, "args");
    size_t na = json_array_size(args);
    char **argv = calloc(na + 7, sizeof *argv);
    char eb[PATH_MAX], seed[32];
    if (!argv)
        return uhpc_error_set(UHPC_ENOMEM, "out of memory");
    snprintf(seed, sizeof seed, "%lld", (long long)json_integer_value(json_object_get(pk, "seed")));
    size_t k = 0;
    argv[k++] = (char *)self_exe(o ? o->exe : NULL, eb, sizeof eb);
    argv[k++] = "pack";
    for (size_t i = 0; i < na; i++)
        argv[k++] = (char *)json_string_value(json_array_get(args, i));
    argv[k++] = "--seed";
    argv[k++] = seed;
    argv[k++] = "--out";
    argv[k++] = (char *)out;
    argv[k] = NULL;
    const char *src = json_string_value(json_object_get(m->root, "source_dir"));
    signal(SIGCHLD, SIG_DFL);
    fflush(NULL);
    pid_t pid = fork();
    if (pid < 0) {
        free(argv);
        return uhpc_error_set(UHPC_EIO, "fork: %s", strerror(errno));
    }
    if (pid == 0) {
        if (src && chdir(src) != 0)
            _exit(127);
        execv(argv[0], argv);
        _exit(127);
    }
    free(argv);
    int st = 0;
    while (waitpid(pid, &st, 0) < 0 && errno == EINTR)
        ;
    if (uhpc_interrupted())
        return uhpc_error_set(UHPC_EINTERRUPTED, "interrupted while packing %s", out);
    if (!WIFEXITED(st) || WEXITSTATUS(st) != 0)
        return uhpc_error_set(UHPC_EINTERNAL, "uhpc pack for %s failed (status %d; see the log)",
                              out, WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st));
    return 0;
}

/* The scene of a pack recipe and seed is shared by every task with them (DIR/scenes/pack-*.h5):
 * the first task to need it builds it while holding its lock file, the others wait for it and
 * find it made. An interrupt while waiting returns UHPC_EINTERRUPTED. */
static int shared_pack_scene(const uhpc_cmanifest *m, const json_t *t, const char *out,
                             const uhpc_campaign_run_opts *o)
{
    char d[PATH_MAX + 16], lk[PATH_MAX + 32];
    snprintf(d, sizeof d, "%s", out);
    char *sl = strrchr(d, '/');
    if (sl)
        *sl = 0;
    if (sl && uhpc_mkdir_p(d))
        return -1;
    snprintf(lk, sizeof lk, "%s.lock", out);
    int fd = open(lk, O_CREAT | O_RDWR | O_CLOEXEC, 0644);
    if (fd < 0)
        return uhpc_error_set(UHPC_EIO, "%s: %s", lk, strerror(errno));
    int said = 0;
    while (flock(fd, LOCK_EX | LOCK_NB) != 0) {
        if (uhpc_interrupted()) {
            close(fd);
            return uhpc_error_set(UHPC_EINTERRUPTED, "interrupted while waiting for %s", out);
        }
        if (!said++)
            fprintf(stderr, "uhpc campaign: waiting for another task to pack %s\n", out);
        struct timespec ts = {0, 200 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    int rc = uhpc_file_exists(out) ? 0 : build_pack_scene(m, t, out, o);
    close(fd); /* releases the lock */
    return rc;
}

int uhpc_campaign_task(const char *dir, size_t index, const uhpc_campaign_run_opts *o)
{
    uhpc_cmanifest m;
    if (uhpc_cmanifest_load(dir, &m))
        return -1;
    int rc = -1, lockfd = -1, logfd = -1, cwd = -1, out1 = -1, out2 = -1;
    char td[PATH_MAX], p[PATH_MAX + 64], logrel[PATH_MAX];
    json_t *stages = NULL;
    const char *stage = "setup";
    if (index >= m.n) {
        uhpc_error_set(UHPC_EINVAL, "%s: task %zu: the campaign has %zu tasks (0 .. %zu)", m.path,
                       index, m.n, m.n ? m.n - 1 : 0);
        goto out;
    }
    const json_t *t = json_array_get(m.tasks, index);
    uhpc_ctask_path(&m, t, "", td, sizeof td);
    snprintf(logrel, sizeof logrel, "%s/log.txt", uhpc_ctask_str(t, "dir"));
    if (uhpc_mkdir_p(td))
        goto out;
    snprintf(p, sizeof p, "%s/lock", td);
    lockfd = open(p, O_CREAT | O_RDWR | O_CLOEXEC, 0644);
    if (lockfd < 0) {
        uhpc_error_set(UHPC_EIO, "%s: %s", p, strerror(errno));
        goto out;
    }
    if (flock(lockfd, LOCK_EX | LOCK_NB) != 0) {
        uhpc_error_set(UHPC_EINVAL, "task %zu (%s) is running in another process (lock %s)", index,
                       uhpc_ctask_str(t, "dir"), p);
        goto out;
    }
    snprintf(p, sizeof p, "%s/done.json", td);
    if (uhpc_file_exists(p)) { /* idempotent */
        rc = 0;
        goto out;
    }
    snprintf(p, sizeof p, "%s/failed.json", td);
    if (uhpc_file_exists(p)) {
        /* a failure is kept until asked: a deterministic one would only fail again */
        if (!(o && o->retry_failed)) {
            json_error_t je;
            json_t *f = json_load_file(p, 0, &je);
            const char *fs = f ? json_string_value(json_object_get(f, "stage")) : NULL;
            const char *fe = f ? json_string_value(json_object_get(f, "error")) : NULL;
            uhpc_error_set(UHPC_EINTERNAL,
                           "task %zu (%s) failed earlier in %s: %s (log %s/%s); --retry-failed "
                           "runs it again",
                           index, uhpc_ctask_str(t, "dir"), fs ? fs : "?", fe ? fe : "?", dir,
                           logrel);
            if (f)
                json_decref(f);
            goto out;
        }
        unlink(p);
    }

    /* the task's output goes to its log; the run works inside the task folder so that the
     * paths it stores (reference results, checkpoints) stay valid when DIR moves */
    snprintf(p, sizeof p, "%s/log.txt", td);
    fflush(stdout), fflush(stderr);
    logfd = open(p, O_CREAT | O_WRONLY | O_APPEND | O_CLOEXEC, 0644);
    cwd = open(".", O_RDONLY | O_CLOEXEC);
    if (logfd < 0 || cwd < 0) {
        uhpc_error_set(UHPC_EIO, "%s: %s", logfd < 0 ? p : ".", strerror(errno));
        goto out;
    }
    out1 = dup(1), out2 = dup(2);
    dup2(logfd, 1), dup2(logfd, 2);
    if (chdir(td) != 0) {
        uhpc_error_set(UHPC_EIO, "%s: %s", td, strerror(errno));
        goto out;
    }
    char host[256] = "";
    gethostname(host, sizeof host - 1);
    fprintf(stderr, "uhpc campaign task %zu (%s): start, pid %ld on %s\n", index,
            uhpc_ctask_str(t, "id"), (long)getpid(), host);

    const char *scene = uhpc_ctask_str(t, "scene");
    if (json_object_get(t, "pack") && !uhpc_file_exists(scene)) {
        stage = "pack";
        char abs[PATH_MAX + 16];
        char rp[PATH_MAX];
        if (!realpath(".", rp)) {
            uhpc_error_set(UHPC_EIO, "%s: %s", td, strerror(errno));
            goto fail;
        }
        snprintf(abs, sizeof abs, "%s/%s", rp, scene);
        if (shared_pack_scene(&m, t, abs, o))
            goto fail;
    }
    int proto = uhpc_ctask_protocol(t);
    stages = json_array();
    for (int s = 0; s < 2; s++) {
        if ((s == 0 && proto == UHPC_CAMPAIGN_FATIGUE) || (s == 1 && proto == UHPC_CAMPAIGN_STATIC))
            continue;
        stage = s == 0 ? "static" : "fatigue";
        char outp[32], ck[64], cl[PATH_MAX + 128];
        snprintf(outp, sizeof outp, "%s.h5", stage);
        snprintf(ck, sizeof ck, "%s.h5.run/checkpoint.h5", stage);
        if (uhpc_file_exists(outp)) {
            json_array_append_new(
                stages, json_pack("{s:s,s:s,s:b}", "stage", stage, "results", outp, "earlier", 1));
            continue;
        }
        const char *sets[1] = {"fatigue.reference_results=static.h5"};
        uhpc_run_opts ro = {.scene_path = scene,
                            .out_path = outp,
                            .protocol = s,
                            .device = o ? o->device : UHPC_DEVICE_AUTO,
                            .threads = o ? o->threads : 0,
                            /* the run's progress goes to the task's log (one line every 10 s,
                             * also inside long advances): how a user watches a task */
                            .quiet = o ? o->quiet : 1,
                            .command_line = cl};
        int resume = uhpc_file_exists(ck);
        if (resume) {
            ro.resume_path = ck;
        } else {
            ro.params_path = "params.json";
            if (s == 1 && proto == UHPC_CAMPAIGN_STATIC_THEN_FATIGUE)
                ro.sets = sets, ro.nsets = 1;
        }
        snprintf(cl, sizeof cl, "uhpc campaign task %s %zu (%s%s)", dir, index, stage,
                 resume ? ", resumed" : "");
        fprintf(stderr, "uhpc campaign task %zu: %s%s\n", index, stage,
                resume ? " (resumed from its checkpoint)" : "");
        uhpc_run_summary sum;
        if (uhpc_run(&ro, &sum))
            goto fail;
        json_array_append_new(stages,
                              json_pack("{s:s,s:s,s:s,s:f}", "stage", stage, "results", outp,
                                        "device", sum.device == UHPC_DEVICE_GPU ? "gpu" : "cpu",
                                        "wall_seconds", sum.wall_seconds));
    }
    json_t *done = json_pack("{s:s,s:I,s:O}", "id", uhpc_ctask_str(t, "id"), "index",
                             (json_int_t)index, "stages", stages);
    if (write_json_file("done.json", done))
        goto fail;
    fprintf(stderr, "uhpc campaign task %zu: done\n", index);
    rc = 0;
    goto out;
fail:
    if (uhpc_error_code() != UHPC_EINTERRUPTED) {
        fprintf(stderr, "uhpc campaign task %zu: %s failed: %s\n", index, stage,
                uhpc_error_message());
        json_t *f =
            json_pack("{s:s,s:I,s:s,s:s,s:s,s:i}", "id", uhpc_ctask_str(t, "id"), "index",
                      (json_int_t)index, "stage", stage, "error", uhpc_error_message(), "log",
                      logrel, "exit_status", uhpc_status_exit_code(uhpc_error_code()));
        write_json_file("failed.json", f); /* the first error set stays the message */
    } else {
        fprintf(stderr, "uhpc campaign task %zu: %s interrupted: %s\n", index, stage,
                uhpc_error_message());
    }
out:
    fflush(stdout), fflush(stderr);
    if (cwd >= 0) {
        if (fchdir(cwd) != 0)
            rc = -1;
        close(cwd);
    }
    if (out1 >= 0)
        dup2(out1, 1), close(out1);
    if (out2 >= 0)
        dup2(out2, 2), close(out2);
    if (logfd >= 0)
        close(logfd);
    if (lockfd >= 0)
        close(lockfd); /* releases the flock */
    if (stages)
        json_decref(stages);
    uhpc_cmanifest_free(&m);
    return rc;
}

/* ---- status ---- */

static int task_state(const uhpc_cmanifest *m, const json_t *t, int *resumable, json_t **failed)
{
    char p[PATH_MAX + 64];
    *resumable = 0;
    *failed = NULL;
    uhpc_ctask_path(m, t, "done.json", p, sizeof p);
    if (uhpc_file_exists(p))
        return UHPC_TASK_DONE;
    uhpc_ctask_path(m, t, "lock", p, sizeof p);
    int fd = open(p, O_RDWR | O_CLOEXEC);
    if (fd >= 0) {
        int busy = flock(fd, LOCK_EX | LOCK_NB) != 0;
        close(fd);
        if (busy)
            return UHPC_TASK_RUNNING;
    }
    static const char *const partial[] = {"static.h5.run/checkpoint.h5",
                                          "fatigue.h5.run/checkpoint.h5", "static.h5"};
    for (int k = 0; k < 3; k++) {
        uhpc_ctask_path(m, t, partial[k], p, sizeof p);
        *resumable |= uhpc_file_exists(p);
    }
    uhpc_ctask_path(m, t, "failed.json", p, sizeof p);
    if (uhpc_file_exists(p)) {
        json_error_t je;
        *failed = json_load_file(p, 0, &je);
        return UHPC_TASK_FAILED;
    }
    return UHPC_TASK_PENDING;
}

/* the last non-empty line of a log (its final message), "" when there is none */
static void log_tail(const char *path, char *out, size_t n)
{
    out[0] = 0;
    FILE *f = fopen(path, "rb");
    if (!f)
        return;
    char buf[4096];
    long len = 0;
    if (fseek(f, 0, SEEK_END) == 0 && (len = ftell(f)) > 0) {
        long from = len > (long)sizeof buf - 1 ? len - (long)sizeof buf + 1 : 0;
        if (fseek(f, from, SEEK_SET) == 0) {
            size_t k = fread(buf, 1, sizeof buf - 1, f);
            buf[k] = 0;
            while (k > 0 && (buf[k - 1] == '\n' || buf[k - 1] == '\r'))
                buf[--k] = 0;
            char *nl = strrchr(buf, '\n');
            snprintf(out, n, "%s", nl ? nl + 1 : buf);
        }
    }
    fclose(f);
}

static const char *state_name(int s)
{
    static const char *const n[] = {"pending", "running", "done", "failed"};
    return n[s];
}

int uhpc_campaign_status(const char *dir, uhpc_campaign_counts *c, json_t **tasks)
{
    uhpc_cmanifest m;
    memset(c, 0, sizeof *c);
    if (tasks)
        *tasks = NULL;
    if (uhpc_cmanifest_load(dir, &m))
        return -1;
    json_t *arr = tasks ? json_array() : NULL;
    c->n = m.n;
    for (size_t i = 0; i < m.n; i++) {
        const json_t *t = json_array_get(m.tasks, i);
        int res;
        json_t *f;
        int s = task_state(&m, t, &res, &f);
        c->pending += s == UHPC_TASK_PENDING;
        c->running += s == UHPC_TASK_RUNNING;
        c->done += s == UHPC_TASK_DONE;
        c->failed += s == UHPC_TASK_FAILED;
        c->resumable += res && s != UHPC_TASK_DONE;
        if (arr) {
            json_t *o = json_pack("{s:I,s:s,s:s,s:s,s:b}", "index", (json_int_t)i, "id",
                                  uhpc_ctask_str(t, "id"), "dir", uhpc_ctask_str(t, "dir"), "state",
                                  state_name(s), "resumable", res);
            char lp[PATH_MAX];
            snprintf(lp, sizeof lp, "%s/%s/log.txt", dir, uhpc_ctask_str(t, "dir"));
            json_object_set_new(o, "log", json_string(lp));
            if (f) {
                char tail[1024];
                log_tail(lp, tail, sizeof tail);
                json_object_set(o, "stage", json_object_get(f, "stage"));
                json_object_set(o, "error", json_object_get(f, "error"));
                json_t *es = json_object_get(f, "exit_status");
                json_object_set_new(o, "exit_status",
                                    json_integer(json_is_integer(es) ? json_integer_value(es) : 1));
                json_object_set_new(o, "log_tail", json_string(tail));
            }
            json_array_append_new(arr, o);
        }
        if (f)
            json_decref(f);
    }
    if (tasks)
        *tasks = arr;
    uhpc_cmanifest_free(&m);
    return 0;
}

/* ---- local runner ---- */

typedef struct {
    pid_t pid;
    size_t index;
    double t0;
} child;

/* A task process that ended badly without writing failed.json (killed by a signal, or failed
 * before its log was open): record it, so that the task counts as failed, not pending. */
static void record_crash(const uhpc_cmanifest *m, const json_t *t, size_t index, const int *st)
{
    char p[PATH_MAX + 64], msg[256], logrel[PATH_MAX];
    uhpc_ctask_path(m, t, "failed.json", p, sizeof p);
    if (uhpc_file_exists(p))
        return;
    int code = WIFEXITED(*st) ? WEXITSTATUS(*st) : 128 + WTERMSIG(*st);
    if (WIFSIGNALED(*st))
        snprintf(msg, sizeof msg, "the task process was killed by signal %d (%s)", WTERMSIG(*st),
                 strsignal(WTERMSIG(*st)));
    else
        snprintf(msg, sizeof msg,
                 "the task process exited with status %d before writing its result (its message "
                 "is on the runner's error output)",
                 code);
    snprintf(logrel, sizeof logrel, "%s/log.txt", uhpc_ctask_str(t, "dir"));
    uhpc_ctask_path(m, t, "", p, sizeof p);
    if (uhpc_mkdir_p(p))
        return;
    uhpc_ctask_path(m, t, "failed.json", p, sizeof p);
    json_t *f = json_pack("{s:s,s:I,s:s,s:s,s:s,s:i}", "id", uhpc_ctask_str(t, "id"), "index",
                          (json_int_t)index, "stage", "process", "error", msg, "log", logrel,
                          "exit_status", code);
    uhpc_error_clear();
    write_json_file(p, f);
    uhpc_error_clear(); /* a failure to record it is not the campaign's error */
    /* the message also ends the task's log, where status looks for the last line */
    uhpc_ctask_path(m, t, "log.txt", p, sizeof p);
    FILE *lf = fopen(p, "a");
    if (lf) {
        fprintf(lf, "uhpc campaign: task %zu: %s\n", index, msg);
        fclose(lf);
    }
}

int uhpc_campaign_run(const char *dir, const uhpc_campaign_run_opts *o, uhpc_campaign_counts *c)
{
    uhpc_cmanifest m;
    memset(c, 0, sizeof *c);
    if (uhpc_cmanifest_load(dir, &m))
        return -1;
    int jobs = o && o->jobs > 0 ? o->jobs : 1;
    size_t *todo = calloc(m.n + 1, sizeof *todo), ntodo = 0, next = 0;
    child *ch = calloc((size_t)jobs, sizeof *ch);
    int nrun = 0, forwarded = 0, rc = -1;
    size_t nok = 0, nfail = 0, nbusy = 0, nint = 0, nskip = 0;
    int retry = o && o->retry_failed;
    if (!todo || !ch) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory");
        goto out;
    }
    for (size_t i = 0; i < m.n; i++) {
        int res;
        json_t *f;
        int s = task_state(&m, json_array_get(m.tasks, i), &res, &f);
        if (f)
            json_decref(f);
        if (s == UHPC_TASK_FAILED && !retry)
            nskip++;
        else if (s != UHPC_TASK_DONE)
            todo[ntodo++] = i;
    }
    if (o && !o->quiet)
        uhpc_note("uhpc campaign run: %zu tasks, %zu done, %zu to run, %d at a time", m.n,
                  m.n - ntodo - nskip, ntodo, jobs);
    if (o && !o->quiet && nskip)
        uhpc_note("uhpc campaign run: %zu failed tasks not run again (uhpc campaign status %s "
                  "names them; --retry-failed runs them)",
                  nskip, dir);
    uhpc_install_signal_handlers();
    /* an inherited SIGCHLD = SIG_IGN (some test drivers and shells) would reap the children
     * before waitpid() sees them */
    signal(SIGCHLD, SIG_DFL);
    pid_t parent = getpid();
    while ((next < ntodo && !uhpc_interrupted()) || nrun > 0) {
        if (uhpc_interrupted() && !forwarded) {
            /* the children are in their own process groups (a terminal's Ctrl-C reaches only
             * this runner): each gets one SIGTERM, checkpoints and exits */
            for (int k = 0; k < jobs; k++)
                if (ch[k].pid > 0)
                    kill(ch[k].pid, SIGTERM);
            forwarded = 1;
        }
        while (!uhpc_interrupted() && nrun < jobs && next < ntodo) {
            int slot = 0;
            while (ch[slot].pid > 0)
                slot++;
            size_t idx = todo[next++];
            fflush(NULL);
            pid_t pid = fork();
            if (pid < 0) {
                uhpc_error_set(UHPC_EIO, "fork: %s", strerror(errno));
                goto out;
            }
            if (pid == 0) {
                setpgid(0, 0);
                /* a killed runner takes its tasks down with a checkpoint */
                prctl(PR_SET_PDEATHSIG, SIGTERM);
                if (getppid() != parent)
                    _exit(3);
                uhpc_error_clear();
                int r = uhpc_campaign_task(dir, idx, o);
                int code = 0;
                if (r)
                    code = uhpc_error_code() == UHPC_EINTERRUPTED ? 3
                           : uhpc_error_code() == UHPC_EINVAL     ? 4
                                                                  : 1;
                if (r && code != 3)
                    fprintf(stderr, "uhpc campaign: task %zu: %s\n", idx, uhpc_error_message());
                fflush(NULL);
                _exit(code);
            }
            ch[slot] = (child){pid, idx, uhpc_now()};
            nrun++;
        }
        int st;
        pid_t w = waitpid(-1, &st, WNOHANG);
        if (w < 0 && errno == ECHILD) {
            uhpc_error_set(UHPC_EINTERNAL, "the task processes vanished (reaped elsewhere)");
            goto out;
        }
        if (w <= 0) {
            struct timespec ts = {0, 20 * 1000 * 1000};
            nanosleep(&ts, NULL);
            continue;
        }
        int k = 0;
        while (k < jobs && ch[k].pid != w)
            k++;
        if (k == jobs)
            continue;
        int code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
        const json_t *t = json_array_get(m.tasks, ch[k].index);
        const char *what = code == 0   ? "done"
                           : code == 3 ? "interrupted (checkpoint kept)"
                           : code == 4 ? "running elsewhere, skipped"
                                       : "FAILED";
        nok += code == 0, nint += code == 3, nbusy += code == 4;
        nfail += code != 0 && code != 3 && code != 4;
        if (code != 0 && code != 3 && code != 4 && !uhpc_interrupted())
            record_crash(&m, t, ch[k].index, &st);
        if (o && !o->quiet)
            uhpc_note("uhpc campaign: task %zu (%s) %s after %.1f s (%zu/%zu finished)",
                      ch[k].index, uhpc_ctask_str(t, "dir"), what, uhpc_now() - ch[k].t0,
                      nok + nfail, ntodo);
        ch[k].pid = 0;
        nrun--;
    }
    if (uhpc_campaign_status(dir, c, NULL))
        goto out;
    if (uhpc_interrupted()) {
        uhpc_error_set(UHPC_EINTERRUPTED,
                       "interrupted: %zu tasks done, %zu stopped with a checkpoint; run again to "
                       "resume",
                       c->done, nint);
        goto out;
    }
    if (c->failed) {
        uhpc_error_set(UHPC_EINTERNAL,
                       "%zu of %zu tasks failed (%zu in this run; uhpc campaign status %s names "
                       "their logs; --retry-failed runs them again)",
                       c->failed, c->n, nfail, dir);
        goto out;
    }
    rc = 0;
out:
    free(todo);
    free(ch);
    uhpc_cmanifest_free(&m);
    return rc;
}
