#include "uhpc/core.h"

#include <stdarg.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>

static _Thread_local int err_code;
static _Thread_local char err_msg[2048];

static const char *const status_text[] = {
#define UHPC_X_TEXT(name, in, text) text,
    UHPC_STATUS_LIST(UHPC_X_TEXT)
#undef UHPC_X_TEXT
};
static const char *const status_names[] = {
#define UHPC_X_NAME(name, in, text) #name,
    UHPC_STATUS_LIST(UHPC_X_NAME)
#undef UHPC_X_NAME
};
static const int status_input[] = {
#define UHPC_X_IN(name, in, text) in,
    UHPC_STATUS_LIST(UHPC_X_IN)
#undef UHPC_X_IN
};

const char *uhpc_strerror(int s)
{
    if (s < 0 || s >= UHPC_STATUS_COUNT)
        return "unknown status";
    return status_text[s];
}

const char *uhpc_status_name(int s)
{
    if (s < 0 || s >= UHPC_STATUS_COUNT)
        return "UHPC_E?";
    return status_names[s];
}

int uhpc_status_exit_code(int s)
{
    if (s == UHPC_OK)
        return 0;
    if (s < 0 || s >= UHPC_STATUS_COUNT)
        return 1;
    return status_input[s] ? 2 : 1;
}

int uhpc_error_set(int status, const char *fmt, ...)
{
    if (err_code != UHPC_OK)
        return -1; /* the first finder owns the message */
    err_code = status == UHPC_OK ? UHPC_EINTERNAL : status;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err_msg, sizeof err_msg, fmt, ap);
    va_end(ap);
    return -1;
}

int uhpc_error_code(void)
{
    return err_code;
}

const char *uhpc_error_message(void)
{
    if (err_code == UHPC_OK)
        return "no error";
    return err_msg[0] ? err_msg : uhpc_strerror(err_code);
}

void uhpc_error_clear(void)
{
    err_code = UHPC_OK;
    err_msg[0] = 0;
}

void uhpc_mem_advise_huge(void *p, size_t bytes)
{
#ifdef MADV_HUGEPAGE
    /* A paper-scale run touches over a gigabyte of fresh memory at start-up; with 4 KiB pages
     * that is ~300 000 page faults, the larger part of the start-up time on a virtual machine.
     * Transparent huge pages (where the kernel offers them "madvise"-only) cut that 512-fold.
     * Only the 2 MiB-aligned inside of the block is advised: its edges may share pages with
     * other allocations. A refusal changes nothing but the speed. */
    const uintptr_t huge = (uintptr_t)2 << 20;
    if (!p || bytes < 4 * huge)
        return;
    uintptr_t a = ((uintptr_t)p + huge - 1) & ~(huge - 1), e = ((uintptr_t)p + bytes) & ~(huge - 1);
    if (e > a)
        madvise((void *)a, e - a, MADV_HUGEPAGE);
#else
    (void)p;
    (void)bytes;
#endif
}

void *uhpc_calloc(size_t n, size_t size, const char *what)
{
    void *p = calloc(n ? n : 1, size ? size : 1);
    if (!p)
        uhpc_error_set(UHPC_ENOMEM, "cannot allocate %zu x %zu bytes for %s", n, size, what);
    else
        uhpc_mem_advise_huge(p, n * size);
    return p;
}

void *uhpc_malloc(size_t size, const char *what)
{
    void *p = malloc(size ? size : 1);
    if (!p)
        uhpc_error_set(UHPC_ENOMEM, "cannot allocate %zu bytes for %s", size, what);
    else
        uhpc_mem_advise_huge(p, size);
    return p;
}
