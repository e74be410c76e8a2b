/* Private: the CPU step phases, shared by the backend and by uhpc_sim_init (initial forces). */
#ifndef UHPC_SOLVER_CPU_LOOP_H
#define UHPC_SOLVER_CPU_LOOP_H

#include "state.h"

/* Bond forces, contact forces, wall forces + gather (no kick). Returns F_top, F_bot. */
void uhpc_cpu_forces(uhpc_sim *s, double *F_top, double *F_bot);
/* Number of threads used by the CPU loop (OpenMP), 1 without OpenMP. */
int uhpc_cpu_threads(void);
void uhpc_cpu_set_threads(int n);

#endif
