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
    UHPC_CFG_STRING, /* char[UHPC_CFG_STRLEN] */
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
} uhpc_cfg_field;

/* Parse a JSON file; syntax errors name file, line and column. */
int uhpc_cfg_load(const char *path, json_t **root);
/* Check obj against the table and store values into dst. `where` is the key path for messages
 * (e.g. "bond.binder"); `file` the file name. */
int uhpc_cfg_apply(const json_t *obj, const char *file, const char *where,
                   const uhpc_cfg_field *fields, size_t nfields, void *dst);
/* Fetch a nested object by key; missing is allowed (returns NULL) unless required. */
int uhpc_cfg_object(const json_t *obj, const char *file, const char *where, const char *key,
                    int required, const json_t **out);

#endif
