/* pipeline: the image-to-model chain as cached stages (docs/pipeline.md).
 * Each stage writes its own folder under the output directory and a manifest
 * (.uhpc-stage.json) holding a key = SHA-256 over the stage's parameters, the content hashes
 * of its input files and the keys of the stages it depends on. A stage whose key is unchanged
 * and whose outputs exist is not run again. */
#ifndef UHPC_PIPELINE_H
#define UHPC_PIPELINE_H

#include <jansson.h>
#include <stdio.h>

typedef struct {
    const char *uhpc_exe;  /* the uhpc binary that runs each stage's command */
    const char *out_dir;   /* output directory (overrides the config's "output") */
    const char *force[16]; /* stages to re-run even when up to date */
    int nforce;
    int quiet;   /* no per-stage lines, no summary table */
    int verbose; /* the stages' own output (progress, notes) on stderr as well as in log.txt */
} uhpc_pipeline_opts;

/* Runs the chain; *summary (may be NULL) receives {"stages": [{name, status, seconds, result,
 * warnings}], ...}. Unless quiet, prints one line per stage on stderr (time and key result) and
 * the stage's warning lines. */
int uhpc_pipeline_run(const char *config_path, const uhpc_pipeline_opts *o, json_t **summary);

/* ---- building blocks (exposed for tests) ---- */
typedef struct {
    char name[32];
    char dir[4096]; /* out_dir/name */
    char key[65];
    json_t *outputs; /* array of paths relative to dir */
} uhpc_stage;

/* Key of a stage: params (canonical JSON), input files (content hashes) and upstream keys. */
int uhpc_stage_key(const char *name, const json_t *params, const char *const *inputs, int ninputs,
                   const char *const *upstream, int nup, char key[65]);
/* 1 when dir/.uhpc-stage.json records `key` and every listed output exists. */
int uhpc_stage_up_to_date(const char *dir, const char *key);
int uhpc_stage_write_manifest(const char *dir, const char *key, const json_t *outputs,
                              double seconds);
/* Run uhpc_exe with args (NULL-terminated), stdout/stderr appended to log (and copied to stderr
 * when echo); returns the exit status (or -1 with the error set when it could not be started). */
int uhpc_spawn(const char *exe, char *const args[], const char *log_path, int echo);
/* The same; without echo and with stderr a terminal, a line "uhpc pipeline: STATUS  N s  <the
 * child's latest output line>" redrawn every second while the child runs, erased at its end
 * (status NULL: none). */
int uhpc_spawn_status(const char *exe, char *const args[], const char *log_path, int echo,
                      const char *status);
/* Print the summary's stages as a table (stage, status, seconds, result) on f. */
void uhpc_pipeline_print_table(FILE *f, const json_t *summary);

#endif
