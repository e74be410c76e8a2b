/* uhpc campaign submit: a Slurm job array over the campaign's tasks, each task one array element
 * running `uhpc campaign task DIR INDEX` (idempotent; resumes from its checkpoint after a
 * preemption or requeue). */
#include "campaign_internal.h"
#include "uhpc/core.h"

#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* single-quoted for the shell */
static void shq(char *o, size_t n, const char *s)
{
    size_t k = 0;
    if (n < 3)
        return;
    o[k++] = '\'';
    for (; *s && k + 5 < n; s++) {
        if (*s == '\'') {
            memcpy(o + k, "'\\''", 4);
            k += 4;
        } else {
            o[k++] = *s;
        }
    }
    o[k++] = '\'';
    o[k] = 0;
}

int uhpc_campaign_sbatch(const char *dir, const uhpc_campaign_slurm_opts *o, char *path,
                         size_t pathlen)
{
    uhpc_cmanifest m;
    if (uhpc_cmanifest_load(dir, &m))
        return -1;
    int rc = -1;
    char *buf = NULL, *arr = NULL;
    char adir[PATH_MAX], exe[PATH_MAX], q1[2 * PATH_MAX], q2[2 * PATH_MAX], sd[PATH_MAX + 16];
    if (!realpath(dir, adir)) {
        uhpc_error_set(UHPC_ENOTFOUND, "%s: no such directory", dir);
        goto out;
    }
    if (o && o->exe)
        snprintf(exe, sizeof exe, "%s", o->exe);
    else {
        ssize_t k = readlink("/proc/self/exe", exe, sizeof exe - 1);
        snprintf(exe + (k > 0 ? k : 0), sizeof exe - (size_t)(k > 0 ? k : 0), "%s",
                 k > 0 ? "" : "uhpc");
    }
    /* the array lists the tasks that are not done (done ones would exit at once anyway) */
    uhpc_campaign_counts c;
    json_t *tasks = NULL;
    if (uhpc_campaign_status(dir, &c, &tasks))
        goto out;
    size_t cap = 16 * (m.n + 1), len = 0, npend = 0, nfailed = 0;
    arr = calloc(cap, 1);
    if (!arr) {
        json_decref(tasks);
        uhpc_error_set(UHPC_ENOMEM, "out of memory");
        goto out;
    }
    for (size_t i = 0; i < m.n; i++) {
        const char *st = json_string_value(json_object_get(json_array_get(tasks, i), "state"));
        if (!strcmp(st, "done") || (!strcmp(st, "failed") && !(o && o->retry_failed))) {
            nfailed += !strcmp(st, "failed");
            continue;
        }
        len += (size_t)snprintf(arr + len, cap - len, "%s%zu", npend ? "," : "", i);
        npend++;
    }
    json_decref(tasks);
    if (npend == m.n && m.n > 0)
        snprintf(arr, cap, "0-%zu", m.n - 1);
    if (npend == 0) {
        if (nfailed)
            uhpc_error_set(UHPC_EINVAL,
                           "%s: every task is done or failed (%zu failed; --retry-failed submits "
                           "them again); nothing to submit",
                           dir, nfailed);
        else
            uhpc_error_set(UHPC_EINVAL, "%s: every task is done; nothing to submit", dir);
        goto out;
    }
    snprintf(sd, sizeof sd, "%s/slurm", adir);
    if (uhpc_mkdir_p(sd))
        goto out;
    size_t bcap = 8192 + strlen(arr) + (o ? (size_t)o->nextra * 1024 : 0);
    buf = malloc(bcap);
    if (!buf) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory");
        goto out;
    }
    const char *name = json_string_value(json_object_get(m.root, "name"));
    size_t n = 0;
    n += (size_t)snprintf(buf + n, bcap - n,
                          "#!/bin/bash\n"
                          "# written by uhpc campaign submit (docs/campaign.md): one array "
                          "element per task\n"
                          "#SBATCH --job-name=uhpc-%s\n"
                          "#SBATCH --array=%s",
                          name && name[0] ? name : "campaign", arr);
    if (o && o->max_parallel > 0)
        n += (size_t)snprintf(buf + n, bcap - n, "%%%d", o->max_parallel);
    n += (size_t)snprintf(buf + n, bcap - n,
                          "\n#SBATCH --output=%s/task-%%a.out\n"
                          "#SBATCH --ntasks=1\n"
                          "#SBATCH --requeue\n"
                          "# SIGTERM two minutes before the time limit: the task checkpoints\n"
                          "#SBATCH --signal=B:TERM@120\n",
                          sd);
    if (o && o->partition)
        n += (size_t)snprintf(buf + n, bcap - n, "#SBATCH --partition=%s\n", o->partition);
    if (o && o->gpus_per_task > 0)
        n += (size_t)snprintf(buf + n, bcap - n, "#SBATCH --gpus-per-task=%d\n", o->gpus_per_task);
    if (o && o->time)
        n += (size_t)snprintf(buf + n, bcap - n, "#SBATCH --time=%s\n", o->time);
    for (int k = 0; o && k < o->nextra; k++)
        n += (size_t)snprintf(buf + n, bcap - n, "#SBATCH %s\n", o->extra[k]);
    shq(q1, sizeof q1, exe);
    shq(q2, sizeof q2, adir);
    /* exec: the task is the batch step's process, so Slurm's SIGTERM reaches it directly */
    n += (size_t)snprintf(buf + n, bcap - n,
                          "exec %s campaign task %s \"$SLURM_ARRAY_TASK_ID\" --device %s%s\n", q1,
                          q2, o && o->gpus_per_task > 0 ? "gpu" : "cpu",
                          o && o->retry_failed ? " --retry-failed" : "");
    if (n >= bcap) {
        uhpc_error_set(UHPC_ERANGE, "%s: the sbatch script is too long", dir);
        goto out;
    }
    snprintf(path, pathlen, "%s/array.sbatch", sd);
    if (uhpc_write_file_atomic(path, buf, n))
        goto out;
    rc = 0;
out:
    free(buf);
    free(arr);
    uhpc_cmanifest_free(&m);
    return rc;
}

/* one command's output lines "ID|STATE" counted by state; -1 when it could not run */
static int count_states(const char *cmdline, json_t *states)
{
    FILE *p = popen(cmdline, "r");
    if (!p)
        return -1;
    char line[512];
    int n = 0;
    while (fgets(line, sizeof line, p)) {
        char *bar = strchr(line, '|');
        if (!bar)
            continue;
        char *st = bar + 1;
        st[strcspn(st, " \n+")] = 0;
        /* sacct lists the batch step (ID.batch) beside its job: count jobs only */
        *bar = 0;
        if (strchr(line, '.') || !*st)
            continue;
        json_t *c = json_object_get(states, st);
        json_object_set_new(states, st, json_integer(c ? json_integer_value(c) + 1 : 1));
        n++;
    }
    int rc = pclose(p);
    return rc == 0 ? n : -1;
}

int uhpc_campaign_slurm_status(const char *dir, json_t **out)
{
    *out = NULL;
    char jp[PATH_MAX + 32], id[128] = "";
    snprintf(jp, sizeof jp, "%s/slurm/job_id", dir);
    FILE *f = fopen(jp, "r");
    if (!f)
        return 0; /* never submitted */
    int ok = fgets(id, sizeof id, f) != NULL;
    fclose(f);
    id[strcspn(id, "\n")] = 0;
    for (const char *c = id; ok && *c; c++)
        ok = (*c >= '0' && *c <= '9') || *c == '_';
    if (!ok || !id[0])
        return uhpc_error_set(UHPC_EFORMAT, "%s: expected a Slurm job id", jp);
    json_t *o = json_object(), *states = json_object();
    json_object_set_new(o, "job_id", json_string(id));
    json_object_set_new(o, "states", states);
    char cmd[512];
    /* sacct knows finished jobs too, but only with accounting; squeue the queued ones */
    snprintf(cmd, sizeof cmd, "sacct -n -P -X -j %s -o JobID,State 2>/dev/null", id);
    const char *src = "sacct";
    if (count_states(cmd, states) <= 0) {
        json_object_clear(states);
        snprintf(cmd, sizeof cmd, "squeue -h -r -j %s -o '%%i|%%T' 2>/dev/null", id);
        src = count_states(cmd, states) >= 0 ? "squeue" : "none";
        if (!strcmp(src, "none"))
            json_object_clear(states);
    }
    json_object_set_new(o, "source", json_string(src));
    *out = o;
    return 0;
}
