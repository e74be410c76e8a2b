/* Progress reporting, version strings and signal handling. */
#define _POSIX_C_SOURCE 200809L
#include "uhpc/core.h"

#include <signal.h>
#include <stdarg.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#ifndef UHPC_VERSION
#define UHPC_VERSION "0.0.0"
#endif
#ifdef UHPC_HAVE_GITREV_H
#include "uhpc_gitrev.h" /* written at build time by cmake/uhpc_gitrev.cmake */
#endif
#ifndef UHPC_GIT_REV
#define UHPC_GIT_REV "unknown"
#endif

int uhpc_quiet = 0;

const char *uhpc_version(void)
{
    return UHPC_VERSION;
}
const char *uhpc_git_revision(void)
{
    return UHPC_GIT_REV;
}
int uhpc_have_cuda(void)
{
#ifdef UHPC_HAVE_CUDA
    return 1;
#else
    return 0;
#endif
}

double uhpc_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

void uhpc_note(const char *fmt, ...)
{
    if (uhpc_quiet)
        return;
    va_list ap;
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
}

static uhpc_progress_sink sink;
static void *sink_ctx;

void uhpc_progress_set_sink(uhpc_progress_sink fn, void *ctx)
{
    sink = fn;
    sink_ctx = ctx;
}

void uhpc_progress_start(uhpc_progress *p, const char *label, double total, int quiet)
{
    memset(p, 0, sizeof *p);
    p->label = label;
    p->total = total;
    p->t0 = p->last = uhpc_now();
    p->tty = isatty(2);
    p->quiet = quiet || uhpc_quiet;
    if (sink && !p->quiet)
        sink(sink_ctx, label, 0, total, 0);
}

void uhpc_progress_update(uhpc_progress *p, double done)
{
    if (p->quiet)
        return;
    double t = uhpc_now();
    if (sink) {
        sink(sink_ctx, p->label, done, p->total, t - p->t0);
        return;
    }
    /* terminals: redraw at most 10 times a second; logs: one line every 10 s */
    if (t - p->last < (p->tty ? 0.1 : 10.0))
        return;
    p->last = t;
    double el = t - p->t0, rate = el > 0 ? done / el : 0;
    double eta_s = (rate > 0 && p->total > done) ? (p->total - done) / rate : 0;
    double frac = p->total > 0 ? done / p->total : 0;
    if (frac > 1)
        frac = 1;
    /* a limit the work may stop before (a failure ends a fatigue run long before
     * fatigue.max_cycles): the time left at this rate is the time to the limit, not an ETA */
    char eta[48];
    snprintf(eta, sizeof eta, p->total_is_limit ? "%.0fs to the limit" : "ETA %.0fs", eta_s);
    /* counts (cycles, tiles) as integers; a fractional total (the static protocol's strain, a
     * cycle in progress) to 3 digits, or a strain of 0.006 of 0.012 would read "0/0" */
    int whole = done == (double)(long long)done && p->total == (double)(long long)p->total;
    char of[48];
    snprintf(of, sizeof of, whole ? "%.0f/%.0f" : "%.3g/%.3g", done, p->total);
    if (p->tty) {
        char bar[21];
        int n = (int)(frac * 20);
        for (int i = 0; i < 20; i++)
            bar[i] = i < n ? '#' : '.';
        bar[20] = 0;
        fprintf(stderr, "\r%s [%s] %s %.3g/s, %s ", p->label, bar, of, rate, eta);
    } else {
        fprintf(stderr, "%s: %s (%.1f%%) %.3g/s, %s%s\n", p->label, of, 100 * frac, rate, eta,
                p->total_is_limit ? " (it stops sooner on a failure)" : "");
    }
}

void uhpc_progress_finish(uhpc_progress *p)
{
    if (p->quiet || sink)
        return;
    if (p->tty)
        fputc('\n', stderr);
}

static volatile sig_atomic_t interrupted;
void uhpc__remove_pending_files(void);

static void on_signal(int sig)
{
    if (interrupted) {
        uhpc__remove_pending_files();
        signal(sig, SIG_DFL);
        raise(sig);
        return;
    }
    interrupted = 1;
}

void uhpc_install_signal_handlers(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
}

int uhpc_interrupted(void)
{
    return interrupted;
}
