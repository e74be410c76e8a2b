/* The simulation state: one structure of arrays that the CPU loop and the CUDA backend share
 * (the GPU mirrors these arrays one to one). All SI units, double precision. 3-vectors are
 * stored interleaved (x0 y0 z0 x1 ...). */
#ifndef UHPC_SOLVER_STATE_H
#define UHPC_SOLVER_STATE_H

#include "laws/bond_state.h"
#include "laws/platen_control.h"
#include "uhpc/scene.h"

#include <stddef.h>
#include <stdint.h>

/* Reductions over fixed blocks of this many elements, summed in block order, so sums do not
 * depend on the number of threads (CPU) or blocks (GPU). */
#define UHPC_REDUCE_BLOCK 1024

typedef struct {
    /* ---- particles ---- */
    size_t np;
    double *x, *v, *w; /* [3np] position, velocity, angular velocity */
    double *f, *t;     /* [3np] total force and torque of the last force evaluation */
    double *R;         /* [np] radius */
    double *inv_m;     /* [np] 1 / mass */
    double *inv_I;     /* [np] 1 / moment of inertia (solid sphere 2/5 m R^2) */
    double *m;         /* [np] mass */
    uint8_t *phase;    /* [np] UHPC_PHASE_* */
    double *wall_ft;   /* [6np] Mindlin tangential history: bottom (0..2), top (3..5) */
    double *wall_f;    /* [6np] force of bottom / top platen on the particle (last step) */
    double *wall_e;    /* [np] stored Hertz-Mindlin energy of the particle's wall contacts */
    double *x_ref;     /* [3np] positions at the last neighbour-list build (skin check) */
    double pE[UHPC_NPHASES], pnu[UHPC_NPHASES], pmu[UHPC_NPHASES]; /* wall contact per phase */
    double c_kn[UHPC_NPHASES][UHPC_NPHASES]; /* pair normal stiffness 2 k1 k2 / (k1 + k2) */
    double c_ks[UHPC_NPHASES][UHPC_NPHASES]; /* pair tangential stiffness */
    double c_mu[UHPC_NPHASES][UHPC_NPHASES]; /* pair friction: min of the two phases */

    /* ---- bonds ---- */
    size_t nb;
    int32_t *bi, *bj;                            /* [nb] particles, bi < bj */
    uint8_t *btype;                              /* [nb] UHPC_BOND_* */
    double *L_init, *d_init, *delta_n, *delta_s; /* [nb] from the scene */
    uhpc_bond_state *bs;                         /* [nb] */
    double *bond_fi; /* [3nb] force on i of the last step (j gets -bond_fi) */
    double *bond_ti; /* [3nb] torque on i */
    double *bond_tj; /* [3nb] torque on j */
    double *bond_e;  /* [nb] stored elastic energy */
    uhpc_bond_params bpar[UHPC_NBONDTYPES];
    /* CSR incidence particle -> bond ends: entries are 2*bond + side (0: particle is i,
     * 1: particle is j), sorted by bond index within each particle (deterministic gather) */
    int32_t *b_off; /* [np+1] */
    int32_t *b_idx; /* [2nb] */

    /* ---- contacts: Verlet list of pairs within R_i + R_j + skin, sorted by (i, j) ---- */
    size_t nc, nc_cap;
    int32_t *ci, *cj;           /* [nc] */
    double *c_ft;               /* [3nc] tangential force history (force on j) */
    double *c_fi, *c_ti, *c_tj; /* [3nc] outputs like the bond ones */
    double *c_e;                /* [nc] stored energy */
    int32_t *c_off;             /* [np+1] CSR particle -> pair ends (2*pair + side) */
    int32_t *c_idx;             /* [2nc] */
    double skin;                /* Verlet skin [m] */

    /* ---- platens and global ---- */
    uhpc_platen pl;
    double dt;            /* time step [s] */
    long long step;       /* steps done; time = step * dt */
    double H0;            /* initial specimen height z_top0 - z_bot [m] */
    double area;          /* specimen cross-section [m^2] */
    double damping;       /* local non-viscous damping coefficient (0 = off) */
    double wall_cd;       /* platen contact dashpot factor (uhpc_hertz_wall_damping; 0 = off) */
    long long n_rebuilds; /* neighbour-list builds so far */
    int borrowed; /* 1: the read-only per-particle and per-bond arrays belong to the scene */
    double t_neighbours, t_forces; /* seconds uhpc_sim_init spent in its neighbour build and its
                                      force evaluation at t = 0 (uhpc_run's timing) */
    int out_f32; /* GPU backend only: bond and contact outputs in float (gpu_outputs, docs/gpu.md);
                    the CPU path is double throughout */
    int gpu_atomic; /* GPU backend only: forces summed with atomics instead of the CSR gather
                       (gpu_forces = "atomic", docs/gpu.md); not bit-reproducible */
} uhpc_sim;

/* Reductions returned by one advance of K steps. Forces are compressive positive. */
typedef struct {
    long long step;      /* steps done after the advance */
    double time;         /* step * dt */
    double F_top, F_bot; /* platen forces at the end */
    double z_top, z_bot;
    double strain, stress; /* (H0 - H) / H0 and F_top / area at the end */
    double ke;             /* kinetic energy (translation + rotation) at the end [J] */
    double ee;             /* stored elastic energy (bonds + contacts + walls) at the end [J] */
    double strain_min, strain_max, stress_min, stress_max; /* over the K steps */
    double imbalance_max; /* max |F_top - F_bot| / max(|F_top|, |F_bot|) over the K steps */
    double work;          /* platen work on the specimen over the K steps [J] (trapezoid) */
    long long broken[UHPC_NBONDTYPES]; /* cumulative broken bonds per bond type */
    long long fatigue_events;          /* cumulative fatigue events (Eqs. 7 and 10) */
    long long fatigue_n, fatigue_s;
    long long rebuilds; /* cumulative neighbour-list builds */
} uhpc_reductions;

/* Build the state from a scene (materials already merged with the parameter overrides),
 * bond laws resolved by uhpc_bond_registry. skin in metres. Allocates everything. */
int uhpc_sim_init(uhpc_sim *s, const uhpc_scene *sc, double dt, double skin, double damping,
                  int break_at_zero_cap);
/* The same, but the arrays the time loop only reads (R, phase, bi, bj, btype, L_init, d_init,
 * delta_n, delta_s) point into the scene instead of being copied: sc must stay unchanged and
 * outlive s (uhpc_run: a paper-scale scene's 150 MB of bond arrays are not copied). */
int uhpc_sim_init_borrow(uhpc_sim *s, const uhpc_scene *sc, double dt, double skin, double damping,
                         int break_at_zero_cap);
void uhpc_sim_free(uhpc_sim *s);
/* Critical time step estimate (Gershgorin bound on the largest eigenfrequency of the bonded
 * and contact stiffness; see docs/model.md). */
double uhpc_sim_dt_critical(const uhpc_sim *s);
/* Per-particle stress tensors sigma_ij = (1/V) sum r_i f_j over the particle's bonds, contacts
 * and wall contacts of the last step (tension positive). out: [9np] row-major. */
void uhpc_sim_stress_tensors(const uhpc_sim *s, double *out);
/* Rebuild the Verlet list (cell list), carrying tangential histories of surviving pairs. */
int uhpc_sim_rebuild_neighbours(uhpc_sim *s);
/* Rebuild the contact CSR incidence from the current pair list. */
int uhpc_sim_contact_csr(uhpc_sim *s);
/* Fill the reductions that depend only on the state (forces, energies, counters). */
void uhpc_sim_reduce(const uhpc_sim *s, uhpc_reductions *r);

#endif
