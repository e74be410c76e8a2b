/* Platen motion: fixed bottom platen, top platen either strain-controlled (constant speed),
 * force-controlled along a triangular target (the paper's fatigue protocol: triangular load
 * between S_l and S_u of the static strength, paper_tables.json "fatigue_test_protocol"), or
 * moved at a constant speed that reverses whenever the measured force reaches the upper or the
 * lower load (MUSEN's force-dependent wall motion, the code the paper ran). Time is counted in
 * integer steps so the target is reproducible bit for bit on resume. */
#ifndef UHPC_LAWS_PLATEN_CONTROL_H
#define UHPC_LAWS_PLATEN_CONTROL_H

#include "hd.h"
#include <math.h>

enum {
    UHPC_PLATEN_FIXED = 0,
    UHPC_PLATEN_VELOCITY = 1,
    UHPC_PLATEN_FORCE = 2,
    UHPC_PLATEN_REVERSAL = 3
};

typedef struct {
    int mode;              /* UHPC_PLATEN_* for the top platen; the bottom platen never moves */
    double z_bot;          /* bottom plane [m] */
    double z_top;          /* top plane [m] */
    double z_top0;         /* top plane at step 0 [m] */
    double v_top;          /* current top velocity [m/s] (negative = compressing) */
    double speed;          /* VELOCITY: compression speed [m/s] */
    double F_lo, F_hi;     /* FORCE: target range, compressive positive [N] */
    long long steps_ramp;  /* FORCE: steps of the initial ramp 0 -> F_lo */
    long long steps_cycle; /* FORCE: steps per load cycle */
    double k_est;          /* FORCE: specimen stiffness estimate [N/m] (feed-forward and gain) */
    double tau_c;          /* FORCE: controller time constant [s] */
    double v_max;          /* FORCE: speed limit [m/s] */
    double F_top;          /* last measured top force, compressive positive [N] */
    double F_bot;          /* last measured bottom force, compressive positive [N] */
    long long n_rev;       /* REVERSAL: reversals so far (odd: at or after an upper reversal) */
} uhpc_platen;

/* Triangular target at step `step`: ramp 0 -> F_lo over steps_ramp, then cycles that rise
 * linearly from F_lo to F_hi in the first half and fall back in the second half. Writes the
 * target force and its time derivative. */
UHPC_HD void uhpc_platen_target(const uhpc_platen *p, long long step, double dt, double *F,
                                double *dFdt)
{
    if (step < p->steps_ramp) {
        double rate = p->F_lo / ((double)p->steps_ramp * dt);
        *F = rate * (double)step * dt;
        *dFdt = rate;
        return;
    }
    long long s = (step - p->steps_ramp) % p->steps_cycle;
    long long half = p->steps_cycle / 2;
    double rate = (p->F_hi - p->F_lo) / ((double)half * dt);
    if (s < half) {
        *F = p->F_lo + rate * (double)s * dt;
        *dFdt = rate;
    } else {
        *F = p->F_hi - rate * (double)(s - half) * dt;
        *dFdt = -rate;
    }
}

/* 1-based load cycle that step `step` belongs to (0 during the ramp). */
UHPC_HD long long uhpc_platen_cycle(const uhpc_platen *p, long long step)
{
    if (p->mode == UHPC_PLATEN_REVERSAL)
        return p->n_rev / 2 + 1;
    if (p->mode != UHPC_PLATEN_FORCE || step < p->steps_ramp)
        return 0;
    return (step - p->steps_ramp) / p->steps_cycle + 1;
}

/* Move the top platen for the step that ends at step+1. FORCE mode: velocity servo with
 * feed-forward of the target rate and proportional correction of the force error over tau_c,
 * both converted to a displacement rate by the stiffness estimate, limited to v_max. */
UHPC_HD void uhpc_platen_advance(uhpc_platen *p, long long step, double dt)
{
    if (p->mode == UHPC_PLATEN_VELOCITY) {
        p->v_top = -p->speed;
        p->z_top = p->z_top0 - p->speed * (double)(step + 1) * dt;
    } else if (p->mode == UHPC_PLATEN_FORCE) {
        double F, dF;
        uhpc_platen_target(p, step + 1, dt, &F, &dF);
        double v = -(dF + (F - p->F_top) / p->tau_c) / p->k_est;
        if (v > p->v_max)
            v = p->v_max;
        if (v < -p->v_max)
            v = -p->v_max;
        p->v_top = v;
        p->z_top += v * dt;
    } else if (p->mode == UHPC_PLATEN_REVERSAL) {
        /* F_top is the force of the step just computed: the platen turns on the step after the
         * limit is reached, as a wall whose motion is switched by a force criterion does */
        if (p->v_top == 0)
            p->v_top = -p->speed;
        if (p->v_top < 0 && p->F_top >= p->F_hi) {
            p->v_top = p->speed;
            p->n_rev++;
        } else if (p->v_top > 0 && p->F_top <= p->F_lo) {
            p->v_top = -p->speed;
            p->n_rev++;
        }
        p->z_top += p->v_top * dt;
    } else {
        p->v_top = 0;
    }
}

#endif
