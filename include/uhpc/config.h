/* Parameter and configuration files: JSON read with jansson, checked against field tables.
 * A table lists every allowed key with its type, range and unit, so that unknown keys, wrong
 * types, missing required keys and out-of-range values are all errors naming the key and file. */
#ifndef UHPC_CONFIG_H
#define UHPC_CONFIG_H

#include <jansson.h>
#include <stddef.h>

typedef enum {
    UHPC_CFG_DOUBLE, /* double; JSON number, or the string "inf" when hi is INFINITY */
    UHPC_CFG_INT,    /* int */
    UHPC_CFG_BOOL,   /* int 0/1 */
    UHPC_CFG_STRING, /* char[size]: the field's `size` is its storage (UHPC_CFG_SIZE) */
    UHPC_CFG_OBJECT, /* allowed key, checked by the caller (nested table) */
    UHPC_CFG_ARRAY   /* allowed key, checked by the caller */
} uhpc_cfg_type;

#define UHPC_CFG_STRLEN 256

typedef struct {
    const char *key;
    uhpc_cfg_type type;
    int required;
    double lo, hi; /* allowed range for numbers */
    int lo_open;   /* 1: value must be > lo instead of >= lo */
    size_t offset; /* offsetof() in the destination struct; ignored for OBJECT/ARRAY */
    const char *unit;
    const char *help;
    size_t size; /* STRING: bytes of storage at offset (terminator included); 0 is a table bug */
} uhpc_cfg_field;

/* storage size of a struct member, for the `size` of a STRING field */
#define UHPC_CFG_SIZE(type, member) sizeof(((type *)0)->member)

/* A field table with the size of the struct it fills: modules list theirs so that one test can
 * check every key of every table round-trips into its own storage and nothing beyond it. */
typedef struct {
    const char *name; /* file kind and key path, e.g. "params.output" */
    const uhpc_cfg_field *fields;
    size_t nfields;
    size_t dst_size; /* sizeof the destination struct */
} uhpc_cfg_table;

/* Parse a JSON file; syntax errors name file, line and column. */
int uhpc_cfg_load(const char *path, json_t **root);
/* Check obj against the table and store values into dst. `where` is the key path for messages
 * (e.g. "bond.binder"); `file` the file name. */
int uhpc_cfg_apply(const json_t *obj, const char *file, const char *where,
                   const uhpc_cfg_field *fields, size_t nfields, void *dst);
/* Fetch a nested object by key; missing is allowed (returns NULL) unless required. */
int uhpc_cfg_object(const json_t *obj, const char *file, const char *where, const char *key,
                    int required, const json_t **out);

/* Set the dotted key KEY ("bond.binder.sigma_max") in obj, creating the objects on the way, to
 * the value of TEXT: its JSON value when it parses as one (1.4e7, true, "text", [1, 2]), else
 * TEXT itself as a string. `what` names the origin in messages ("--set"). The value is not
 * checked here: the field tables of the file it is merged into do that. */
int uhpc_cfg_set_dotted(json_t *obj, const char *key, const char *text, const char *what);
/* The same with a JSON value (the reference is stolen, also on failure). */
int uhpc_cfg_set_dotted_value(json_t *obj, const char *key, json_t *value, const char *what);
/* The same for "KEY=VALUE". */
int uhpc_cfg_set_assignment(json_t *obj, const char *assignment, const char *what);
/* Deep merge: objects merge key by key (recursively), any other value of src replaces dst's. */
int uhpc_cfg_merge(json_t *dst, const json_t *src);
/* The scalar fields of a table (numbers, booleans, strings) read from src as a JSON object;
 * OBJECT and ARRAY fields are left to the caller. Infinite doubles are written as "inf". */
json_t *uhpc_cfg_dump(const uhpc_cfg_field *fields, size_t nfields, const void *src);
/* The field tables of each module (model/packfile.c, model/damage_map.c, model/runner.c,
 * pipeline/pipeline.c, solver/params.c), listed for the table tests. */
const uhpc_cfg_table *uhpc_packfile_cfg_tables(size_t *n);
const uhpc_cfg_table *uhpc_damage_map_cfg_tables(size_t *n);
const uhpc_cfg_table *uhpc_runner_cfg_tables(size_t *n);
const uhpc_cfg_table *uhpc_pipeline_cfg_tables(size_t *n);
const uhpc_cfg_table *uhpc_params_cfg_tables(size_t *n);

#endif
