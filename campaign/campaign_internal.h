/* Private declarations of the campaign module: the manifest DIR/campaign.json as read back. */
#ifndef UHPC_CAMPAIGN_INTERNAL_H
#define UHPC_CAMPAIGN_INTERNAL_H

#include "uhpc/campaign.h"

#include <jansson.h>
#include <stddef.h>

#define UHPC_CAMPAIGN_FORMAT "uhpc-campaign"
#define UHPC_CAMPAIGN_FORMAT_VERSION 1

typedef struct {
    char path[4096];   /* DIR/campaign.json */
    char dir[4096];    /* DIR */
    json_t *root;      /* the manifest */
    json_t *tasks;     /* borrowed: root.tasks */
    json_t *axis_keys; /* borrowed: root.axes (array of strings) */
    size_t n;
} uhpc_cmanifest;

/* Read and check DIR/campaign.json (messages name it). */
int uhpc_cmanifest_load(const char *dir, uhpc_cmanifest *m);
void uhpc_cmanifest_free(uhpc_cmanifest *m);
/* Task fields (no checks beyond what load did) */
const char *uhpc_ctask_str(const json_t *t, const char *key);
int uhpc_ctask_protocol(const json_t *t);
/* DIR/<task dir>/<name> */
void uhpc_ctask_path(const uhpc_cmanifest *m, const json_t *t, const char *name, char *out,
                     size_t n);

/* protocol names: "static", "fatigue", "static-then-fatigue" */
const char *uhpc_campaign_protocol_name(int protocol);
int uhpc_campaign_protocol_parse(const char *text, int *protocol);

#endif
