/* Backend interface between the protocol driver and the time loop. The CPU backend
 * (solver/cpu_loop.c) works in place on the host uhpc_sim; a GPU backend uploads it at init,
 * advances on the device and downloads on request (for snapshots and checkpoints). */
#ifndef UHPC_SOLVER_BACKEND_H
#define UHPC_SOLVER_BACKEND_H

#include "state.h"

typedef struct uhpc_backend uhpc_backend;
struct uhpc_backend {
    const char *name; /* "cpu", "gpu" */
    void *impl;
    /* take over the host state (upload for a device backend) */
    int (*init)(uhpc_backend *b, uhpc_sim *s);
    /* advance nsteps steps; fill the reductions (min/max/work over these steps, the rest at
     * the end). Must give the same result for any split of a run into advances at the same
     * boundaries. */
    int (*advance)(uhpc_backend *b, long long nsteps, uhpc_reductions *r);
    /* make the host state current (no-op on the CPU) */
    int (*download)(uhpc_backend *b, uhpc_sim *s);
    /* read / replace the platen state (controller retuning between cycles) */
    int (*get_platen)(uhpc_backend *b, uhpc_platen *p);
    int (*set_platen)(uhpc_backend *b, const uhpc_platen *p);
    void (*destroy)(uhpc_backend *b);
    /* Optional, for progress only: the CPU backend calls tick(tick_ctx, done, nsteps) inside an
     * advance after every tick_steps steps (0: never; read at every step, so the callback may
     * retune it), never after the last step. A tick must not change the state: the advance
     * boundaries and its reductions are those without it. A device backend ignores it (its
     * advances are short). */
    void (*tick)(void *ctx, long long done, long long nsteps);
    void *tick_ctx;
    long long tick_steps;
};

int uhpc_backend_cpu(uhpc_backend *b);
/* GPU backend: provided by the CUDA path; solver/gpu_stub.c returns an error without it. */
int uhpc_backend_gpu(uhpc_backend *b);
int uhpc_gpu_available(void);
/* create the device context ahead of uhpc_backend_gpu (thread-safe; a no-op without a GPU) */
void uhpc_gpu_prewarm(void);

#endif
