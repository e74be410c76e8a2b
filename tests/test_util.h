/* Helpers for unit tests: temp paths and the shared data folder. */
#ifndef UHPC_TEST_UTIL_H
#define UHPC_TEST_UTIL_H
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdio.h>
#include <stdlib.h>
#include <cmocka.h>

static inline const char *tu_tmpdir(void)
{
    const char *t = getenv("UHPC_TMP");
    return t ? t : "/tmp";
}
static inline void tu_path(char *buf, size_t n, const char *name)
{
    snprintf(buf, n, "%s/%s", tu_tmpdir(), name);
}
/* Path into ../shared/data; returns 0 (and prints a skip reason) when absent. */
static inline int tu_shared(char *buf, size_t n, const char *rel)
{
    const char *s = getenv("UHPC_SHARED");
    snprintf(buf, n, "%s/%s", s ? s : "../shared", rel);
    FILE *f = fopen(buf, "rb");
    if (!f) {
        fprintf(stderr, "SKIP: shared data %s not present\n", buf);
        return 0;
    }
    fclose(f);
    return 1;
}
#endif
