/* libFuzzer target: JSON text through jansson and uhpc_cfg_apply (core/config.c) with a table of
 * every field type, strings of three storage sizes, open and closed ranges and infinities, into
 * a destination followed by guard bytes that must stay untouched. */
#include "uhpc/config.h"
#include "uhpc/core.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    double d, dinf;
    int i, b;
    char s1[2], s32[32], s256[256];
} dst_t;

static const uhpc_cfg_field fields[] = {
    {"d", UHPC_CFG_DOUBLE, 0, 0, 1e3, 1, offsetof(dst_t, d), "m", ""},
    {"dinf", UHPC_CFG_DOUBLE, 0, -INFINITY, INFINITY, 0, offsetof(dst_t, dinf), "", ""},
    {"i", UHPC_CFG_INT, 0, -5, INFINITY, 0, offsetof(dst_t, i), "", ""},
    {"b", UHPC_CFG_BOOL, 0, 0, 1, 0, offsetof(dst_t, b), "", ""},
    {"s1", UHPC_CFG_STRING, 0, 0, 0, 0, offsetof(dst_t, s1), "", "", UHPC_CFG_SIZE(dst_t, s1)},
    {"s32", UHPC_CFG_STRING, 1, 0, 0, 0, offsetof(dst_t, s32), "", "", UHPC_CFG_SIZE(dst_t, s32)},
    {"s256", UHPC_CFG_STRING, 0, 0, 0, 0, offsetof(dst_t, s256), "", "",
     UHPC_CFG_SIZE(dst_t, s256)},
    {"obj", UHPC_CFG_OBJECT, 0, 0, 0, 0, 0, "", ""},
    {"arr", UHPC_CFG_ARRAY, 0, 0, 0, 0, 0, "", ""},
};

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    json_error_t je;
    json_t *root = json_loadb((const char *)data, size, JSON_REJECT_DUPLICATES, &je);
    if (!root)
        return 0;
    struct {
        dst_t d;
        unsigned char guard[64];
    } buf;
    memset(&buf, 0, sizeof buf);
    memset(buf.guard, 0xA5, sizeof buf.guard);
    uhpc_error_clear();
    const json_t *obj = NULL;
    if (json_is_object(root) && uhpc_cfg_apply(root, "fuzz.json", "", fields,
                                               sizeof fields / sizeof fields[0], &buf.d) == 0) {
        if (strlen(buf.d.s1) >= sizeof buf.d.s1 || strlen(buf.d.s32) >= sizeof buf.d.s32 ||
            strlen(buf.d.s256) >= sizeof buf.d.s256 ||
            (json_object_get(root, "d") && !(buf.d.d > 0 && buf.d.d <= 1e3)) || buf.d.i < -5)
            abort();
        (void)uhpc_cfg_object(root, "fuzz.json", "", "obj", 0, &obj);
    }
    for (size_t k = 0; k < sizeof buf.guard; k++)
        if (buf.guard[k] != 0xA5)
            abort();
    json_decref(root);
    return 0;
}
