/* uhpc campaign: many runs from one campaign file (docs/campaign.md). A campaign file (JSON, field
 * tables) names a base scene, base parameters, axes and a protocol; plan expands it into task
 * folders named by the SHA-256 of their inputs and a manifest DIR/campaign.json; run executes the
 * pending tasks N at a time with checkpoints; status counts them; collect writes one table row per
 * task from the results files. */
#ifndef UHPC_CAMPAIGN_H
#define UHPC_CAMPAIGN_H

#include <jansson.h>
#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

enum { UHPC_CAMPAIGN_STATIC = 0, UHPC_CAMPAIGN_FATIGUE = 1, UHPC_CAMPAIGN_STATIC_THEN_FATIGUE = 2 };

/* Expand FILE into DIR (created; an existing plan is replaced, task folders whose inputs are
 * unchanged are kept with their results). *ntasks gets the task count. */
int uhpc_campaign_plan(const char *file, const char *dir, size_t *ntasks);

/* Per-task state, from the files in the task folder (and the task lock). */
enum {
    UHPC_TASK_PENDING = 0, /* not started, or interrupted (then `resumable` is set) */
    UHPC_TASK_RUNNING = 1, /* its lock is held by a process */
    UHPC_TASK_DONE = 2,
    UHPC_TASK_FAILED = 3
};
typedef struct {
    size_t n, pending, running, done, failed, resumable;
} uhpc_campaign_counts;

/* Counts, and (when tasks != NULL) a JSON array: {index, id, dir, state, resumable, log}, and for
 * a failed task also {stage, error, exit_status, log_tail} (log_tail: the last line of its log).
 * The states come from the task folders alone (done.json, failed.json, the lock), whether the
 * tasks ran here or under Slurm: no Slurm accounting is needed. */
int uhpc_campaign_status(const char *dir, uhpc_campaign_counts *c, json_t **tasks);

typedef struct {
    int jobs;         /* tasks at a time (>= 1) */
    int device;       /* UHPC_DEVICE_* of uhpc/solver.h */
    int threads;      /* CPU threads of every run (0: the parameters' "threads") */
    int quiet;        /* no progress lines on stderr */
    int retry_failed; /* run failed tasks again (default: leave them failed) */
    const char *exe;  /* the uhpc executable (for pack recipes); NULL = /proc/self/exe */
} uhpc_campaign_run_opts;

/* Run every task that is neither done nor failed (failed ones too with retry_failed), jobs at a
 * time, each in a child process (its output in tasks/ID/log.txt). A task that fails gets
 * failed.json (stage, message, exit status; also for a task process killed by a signal) and is
 * not run again unless retry_failed; the other tasks go on. SIGINT/SIGTERM: the running tasks
 * checkpoint, then -1 with UHPC_EINTERRUPTED. Returns -1 with UHPC_EINTERNAL when any task of
 * the campaign is failed at the end (c tells how many). */
int uhpc_campaign_run(const char *dir, const uhpc_campaign_run_opts *o, uhpc_campaign_counts *c);

/* Run one task in this process (idempotent: done -> 0 at once; a checkpoint -> resume; failed
 * earlier -> -1 with UHPC_EINTERNAL unless o->retry_failed; its lock held by another process ->
 * -1 with UHPC_EINVAL). Output goes to the task's log.txt. */
int uhpc_campaign_task(const char *dir, size_t index, const uhpc_campaign_run_opts *o);

/* One CSV row per task: axis values, then the results (docs/campaign.md, collect). The table is
 * also a runs manifest for `uhpc report runs` (columns results, material, delta). */
int uhpc_campaign_collect(const char *dir, const char *out_csv, size_t *nrows);

typedef struct {
    const char *partition;    /* NULL: none */
    int gpus_per_task;        /* 0: CPU tasks */
    const char *time;         /* Slurm --time, NULL: none */
    int max_parallel;         /* %M of --array; 0: no limit */
    const char *const *extra; /* further #SBATCH lines' arguments */
    int nextra;
    const char *exe;  /* uhpc executable written into the script; NULL = /proc/self/exe */
    int retry_failed; /* include the failed tasks (their elements run with --retry-failed) */
} uhpc_campaign_slurm_opts;

/* Write DIR/slurm/array.sbatch (a job array over the tasks that are not done, nor failed unless
 * retry_failed; each element `uhpc campaign task DIR I`). */
int uhpc_campaign_sbatch(const char *dir, const uhpc_campaign_slurm_opts *o, char *path,
                         size_t pathlen);

/* The Slurm view of a submitted campaign (DIR/slurm/job_id): {job_id, source, states: {STATE:
 * count}}, from sacct when accounting answers, else from squeue (queued and running array
 * tasks only), source "none" when neither runs. *out = NULL when the campaign was never
 * submitted. */
int uhpc_campaign_slurm_status(const char *dir, json_t **out);

#ifdef __cplusplus
}
#endif
#endif
