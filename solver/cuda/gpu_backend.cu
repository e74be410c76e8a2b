/* CUDA backend of the bonded-particle solver.
 *
 * The physics is NOT written here: every kernel calls the same host/device law headers as the
 * CPU loop (solver/laws/*.h, UHPC_HD). This file only mirrors the phases of solver/cpu_loop.c
 * kernel for kernel:
 *   1 kick + drift, 2 platen control (one thread, laws/platen_control.h), 3 displacement check
 *   and, when it fires, a full neighbour-list rebuild on the device (cell list, per-particle
 *   sorted pair lists, history carry, CSR incidence), 4 bonds, 5 contacts, 6 gather + walls +
 *   damping + second half-kick, 7 platen-force reduction and per-step accumulators.
 * The whole time loop stays on the GPU: the host launches a CUDA graph of several steps and reads
 * back one small struct of reductions per advance(); the rebuild kernels are the body of a
 * conditional graph node that the device-side displacement check sets (outside graphs they run
 * every step and return at once unless the check set the rebuild flag), so no host decision
 * (and no stall) is needed per step.
 *
 * Reproducibility: pair lists are sorted by (i, j) and the gather sums in the CSR order of the
 * CPU path; all reductions use fixed trees (no floating-point atomics), so a GPU run is
 * deterministic (except with gpu_forces = "atomic", whose per-particle sums are atomics). Built
 * with --fmad=false (see CMake) so that the arithmetic matches the CPU path operation for
 * operation; remaining differences come from the platen-force reduction order and libm vs CUDA math
 * functions (sqrt is exact in both; pow is used only in Eq. 7/10). */
extern "C" {
#include "../backend.h"
#include "../laws/bond_dispatch.h"
#include "../laws/contact_hertz_mindlin.h"
#include "../laws/contact_linear.h"
#include "../laws/platen_control.h"
#include "uhpc/core.h"
}
#include "warp_sums.cuh"

#include <cuda_runtime.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define TPB 256
#ifndef UHPC_GPU_BOND_MINB_DEFAULT
#define UHPC_GPU_BOND_MINB_DEFAULT 1
#endif
#ifndef UHPC_GPU_BOND_TPB_DEFAULT
#define UHPC_GPU_BOND_TPB_DEFAULT 64
#endif
#define NBLK(n) ((unsigned)(((n) + TPB - 1) / TPB))
/* kernels that usually have nothing to do (rebuild chain, idle contact slots) use a bounded
 * grid and a grid-stride loop so that their launch costs the same whatever the system size */
#define GRID(n) (NBLK(n) < 1024u ? (NBLK(n) ? NBLK(n) : 1u) : 1024u)
#define FOR_EACH(i, n)                                                                             \
    for (size_t i = blockIdx.x * (size_t)blockDim.x + threadIdx.x; i < (size_t)(n);                \
         i += (size_t)gridDim.x * blockDim.x)

__constant__ uhpc_bond_params c_bpar[UHPC_NBONDTYPES];

/* Device bond state (the host keeps uhpc_bond_state records; the law functions still work on one
 * such record, loaded into registers). Structure of arrays: component k of bond b is
 * bh[k * nb + b], so a warp's load of one component is one coalesced transaction instead of 32
 * strided 112-byte records. Hot components (read and written every step): sigma, tau[3], Mt,
 * Mb[3]; warm (read every step, written only when Eqs. 4, 7, 10 change them): d, cap; the flags
 * live in their own int32 array and are written only when they change; the break mode and the
 * fatigue counters (bcnt) are written only on events. Not stored at all:
 *  - the bond axis of the previous step: the kinematics recomputes it from the positions and
 *    mid-step velocities it reads anyway (laws/bond_common.h), so neither a per-bond axis nor
 *    per-particle previous positions are kept (48 B per bond gathered and
 *    24 B per particle stored fewer per step than with previous positions);
 *  - the previous step's sigma and tau (no law reads them);
 *  - the per-bond stored energy, which only the end-of-advance reduction and downloads need:
 *    it is recomputed there from the state with the same uhpc_bond_energy(). */
enum { BH_SIG = 0, BH_TAU = 1, BH_MT = 4, BH_MB = 5, BH_D = 8, BH_CAP = 9, BH_N = 10 };

/* Device particle records (the host keeps separate arrays). Particle i's position, velocity,
 * angular velocity, radius, inverse mass and inverse inertia are P[PS i + PX ...]: 96 bytes, three
 * whole 32-byte sectors. The bond and contact kernels read x, v, w and R of both ends of each
 * pair: as separate arrays that was ten 8-byte loads per end, as a record it is five 16-byte
 * loads. Measured against the arrays (docs/benchmarks.md): the bond kernel 358 ->
 * 322 us per paper-scale step, 1.07x steps/s in double, 1.12x with float sums (H200), though the
 * L2 sectors it reads hardly change (25.6 M -> 25.0 M): it issues fewer instructions (142.4 M ->
 * 139.6 M a step) and keeps L2 busier (75 -> 83 % of its throughput). */
enum { PX = 0, PV = 3, PW = 6, PR = 9, PIM = 10, PII = 11, PS = 12 };

/* x, v, w and R of particle i: five 16-byte loads (the record is 32-byte aligned) */
__device__ __forceinline__ void prec_load(const double *__restrict__ P, size_t i, uhpc_v3 *x,
                                          uhpc_v3 *v, uhpc_v3 *w, double *R)
{
    const double2 *q = (const double2 *)(P + PS * i);
    double2 a = q[0], b = q[1], c = q[2], d = q[3], e = q[4];
    *x = v3_make(a.x, a.y, b.x);
    *v = v3_make(b.y, c.x, c.y);
    *w = v3_make(d.x, d.y, e.x);
    *R = e.y;
}
/* x, v and w of particle i into its record: four 16-byte stores and one of 8 bytes */
__device__ __forceinline__ void prec_store(double *__restrict__ P, size_t i, uhpc_v3 x, uhpc_v3 v,
                                           uhpc_v3 w)
{
    double2 *q = (double2 *)(P + PS * i);
    q[0] = make_double2(x.x, x.y);
    q[1] = make_double2(x.z, v.x);
    q[2] = make_double2(v.y, v.z);
    q[3] = make_double2(w.x, w.y);
    P[PS * i + PW + 2] = w.z;
}

__host__ __device__ __forceinline__ void bh_load(const double *__restrict__ bh, size_t nb, size_t b,
                                                 uhpc_bond_state *s)
{
    s->sigma = bh[BH_SIG * nb + b];
    for (int k = 0; k < 3; k++) {
        s->tau[k] = bh[(BH_TAU + k) * nb + b];
        s->Mb[k] = bh[(BH_MB + k) * nb + b];
    }
    s->Mt = bh[BH_MT * nb + b];
    s->d = bh[BH_D * nb + b];
    s->cap = bh[BH_CAP * nb + b];
}

/* device-side scalars: platen, counters, per-step accumulators */
typedef struct {
    uhpc_platen pl;
    long long step;
    unsigned long long maxd2_bits;
    int rebuild;
    int overflow;
    int fused; /* the last k_gather did the next step's kick and drift */
    long long n_rebuilds;
    unsigned long long nc;
    unsigned long long nc_new;
    double zt0, zb0, Ft0, Fb0;
    double strain_min, strain_max, stress_min, stress_max, imb_max, work;
} dglob;

/* end-of-advance reductions */
typedef struct {
    double ke, ee;
    long long broken[UHPC_NBONDTYPES];
    long long fat_n, fat_s;
} dred;

typedef struct {
    uhpc_sim *host;
    size_t np, nb, cap;
    /* particles */
    double *P; /* [PS np] particle records (PX, PV, ...) */
    double *f, *t, *m, *wall_ft, *wall_f, *wall_e, *x_ref;
    uint8_t *phase;
    /* bonds */
    int32_t *bi, *bj, *b_off, *b_idx;
    uint8_t *btype;
    double *L_init, *delta_n, *delta_s;
    double *bh;    /* [BH_N nb] bond state, structure of arrays (see BH_*) */
    int32_t *bfl;  /* [nb] bond flags */
    int32_t *bcnt; /* [3 nb] break mode, tensile and shear fatigue events (written on events) */
    void *bo;      /* [9 nb] per-bond outputs: torque on i, force on i, torque on j (OT) */
    /* contacts (current) */
    int32_t *ci, *cj, *offi, *c_off, *c_idx;
    double *c_ft, *c_e;
    void *co; /* [9 cap] torque on i, force on i, torque on j (OT) */
    /* rebuild scratch */
    int32_t *ci2, *cj2, *offi2, *pc, *jcount, *jfill, *tot;
    double *c_ft2;
    int32_t *cid, *ccount, *cstart, *cfill, *order;
    /* cell grid */
    double lo[3], cell;
    int n[3];
    size_t ncell;
    /* reductions */
    double *part_t, *part_b, *part_ke, *part_ee;
    long long *part_cnt; /* [nblk_b * (3 + 2)] */
    dglob *g;
    dred *red, *h_red; /* device / pinned host */
    dglob *h_g;
    cudaStream_t st, st2, st3; /* st2: capture of the conditional rebuild body; st3: contacts */
    cudaGraphExec_t graph, graph_out; /* graph_steps steps; the same, the last writing outputs */
    int graph_steps;
    double dt, skin, damping, H0, area;
    int atomic;    /* 1: forces into per-particle accumulators (uhpc_sim.gpu_atomic), else gather */
    int bond_minb; /* __launch_bounds__ variant of k_bonds (>= 3: 3, else none) */
    int fuse;      /* k_gather does the next step's kick and drift (UHPC_GPU_FUSE, default 1) */
    int dedup;     /* atomic variant: j ends summed per warp first (key_sum; UHPC_GPU_DEDUP) */
    void *acc;     /* atomic variant: per-particle sums, [6 np] double or [8 np] float (acc_add) */
    int f32;       /* 1: outputs bo, co (and acc) in float (uhpc_sim.out_f32), else double */
    size_t soa;    /* double accumulators as six component arrays of this length (UHPC_GPU_SOA,
                      default on), 0: [f | t] per particle */
    int overlap;   /* contacts concurrent with the bonds (UHPC_GPU_OVERLAP, default on) */
    cudaEvent_t ev_fork, ev_join; /* the contacts' branch (overlap) */
    int cond;     /* graphs skip the rebuild chain through a conditional node (UHPC_GPU_COND) */
    int bond_tpb; /* block size of k_bonds, k_bonds_acc (UHPC_GPU_BOND_TPB: 32, 64, ..., TPB) */
} gpu_impl;

/* Element type OT of the bond and contact outputs. They make a round trip through DRAM every
 * step, from the force kernels to the gather (per bond and per contact 72 B written and 2 x 48 B
 * read in double: 806 of the 1,780 MB a step moves at paper scale, docs/benchmarks.md), so
 * gpu_outputs = "float" halves that. Only these per-step transients are rounded: the state, the
 * kinematics, the laws and the particle sums stay double. The parity test measures the error it
 * brings. */
template <typename OT> __device__ __forceinline__ void out_store(OT *o, uhpc_v3 a)
{
    o[0] = (OT)a.x;
    o[1] = (OT)a.y;
    o[2] = (OT)a.z;
}
/* one bond's or contact's record [ti | fi | tj]: the gather reads one contiguous 48-byte run per
 * end */
template <typename OT>
__device__ __forceinline__ void out_record(OT *o, uhpc_v3 ti, uhpc_v3 fi, uhpc_v3 tj)
{
    out_store(o, ti);
    out_store(o + 3, fi);
    out_store(o + 6, tj);
}
template <typename OT> __device__ __forceinline__ uhpc_v3 out_load(const OT *o)
{
    return v3_make((double)o[0], (double)o[1], (double)o[2]);
}

/* ------------------------------------------------------------------ step kernels */

/* One particle's position, velocities, force and torque in registers: k_gather hands them from
 * the second half-kick to the fused kick and drift of the next step without a round trip through
 * memory (stores of 3-double records are partial-sector writes, which fill L2's bandwidth:
 * docs/benchmarks.md). */
typedef struct {
    uhpc_v3 x, v, w, f, t;
} pstate;

/* Velocity Verlet half-kick of p's velocities by its force and torque, the CPU loop's
 * operations (v += dt/2 f/m, w += dt/2 t/I per component); im, iI: inverse mass and inertia.
 * Both half-kicks of a step use it: the second in walls_kick, the next step's first in
 * kick_drift_one. */
__device__ __forceinline__ void half_kick(double dt, double im, double iI, pstate *p)
{
    double h = 0.5 * dt, *vc = &p->v.x, *wc = &p->w.x, *fc = &p->f.x, *tc = &p->t.x;
    for (int k = 0; k < 3; k++) {
        vc[k] += h * fc[k] * im;
        wc[k] += h * tc[k] * iI;
    }
}

/* First half-kick and drift of particle i (velocity Verlet) in p, and the squared displacement
 * since the last list build (skin criterion); the caller stores the new x, v, w. One copy of the
 * arithmetic for k_kick_drift and the fused end of k_gather. */
__device__ __forceinline__ double kick_drift_one(size_t i, double dt, pstate *p, double im,
                                                 double iI, const double *x_ref)
{
    double d2 = 0, *xc = &p->x.x, *vc = &p->v.x;
    half_kick(dt, im, iI, p);
    for (int k = 0; k < 3; k++) {
        xc[k] = xc[k] + dt * vc[k];
        double e = xc[k] - x_ref[3 * i + k];
        d2 += e * e;
    }
    return d2;
}

/* the warp's largest d2 into g->maxd2_bits; every lane of the warp calls it */
__device__ __forceinline__ void max_d2(double d2, dglob *g)
{
    /* non-negative doubles order like their bit patterns; NaN sorts above +inf */
    unsigned long long b = (unsigned long long)__double_as_longlong(d2);
    for (int o = 16; o > 0; o >>= 1) {
        unsigned long long q = __shfl_down_sync(0xffffffffu, b, o);
        b = q > b ? q : b;
    }
    if ((threadIdx.x & 31) == 0)
        atomicMax(&g->maxd2_bits, b);
}

/* Nothing to do when the previous step's k_gather did this step's kick and drift already
 * (g->fused, every step of an advance but the first) */
__global__ void k_kick_drift(size_t np, double dt, double *P, const double *f, const double *t,
                             const double *x_ref, dglob *g)
{
    if (g->fused)
        return;
    size_t i = blockIdx.x * (size_t)blockDim.x + threadIdx.x;
    double d2 = 0;
    if (i < np) {
        const double *q = P + PS * i;
        pstate p = {v3_load(q + PX), v3_load(q + PV), v3_load(q + PW), v3_load(f + 3 * i),
                    v3_load(t + 3 * i)};
        d2 = kick_drift_one(i, dt, &p, q[PIM], q[PII], x_ref);
        prec_store(P, i, p.x, p.v, p.w);
    }
    max_d2(d2, g);
}

/* Platen control of the step (laws/platen_control.h) and the skin decision from the largest
 * displacement the kick and drift found. One thread. cond: the rebuild chain of this step is the
 * body of a graph's conditional node with handle h, which the decision sets. */
__device__ __forceinline__ void platen_decide(dglob *g, double dt, double lim, int cond,
                                              cudaGraphConditionalHandle h)
{
    g->zt0 = g->pl.z_top;
    g->zb0 = g->pl.z_bot;
    g->Ft0 = g->pl.F_top;
    g->Fb0 = g->pl.F_bot;
    g->fused = 0; /* k_kick_drift, which reads it, has run */
    uhpc_platen_advance(&g->pl, g->step, dt);
    double d2 = __longlong_as_double((long long)g->maxd2_bits);
    g->rebuild = (d2 > lim || isnan(d2)) ? 1 : 0;
    g->maxd2_bits = 0; /* for the next kick and drift */
    if (cond)
        cudaGraphSetConditional(h, g->rebuild);
}

__global__ void k_platen_decide(dglob *g, double dt, double lim, int cond,
                                cudaGraphConditionalHandle h)
{
    platen_decide(g, dt, lim, cond, h);
}

/* ---- rebuild (each returns at once unless g->rebuild) ---- */

__global__ void k_zero_i32(const dglob *g, int32_t *a, size_t n)
{
    if (!g->rebuild)
        return;
    FOR_EACH(i, n)
    a[i] = 0;
}

__device__ __forceinline__ int cell_coord(double c, double lo, double cell, int n)
{
    long q = (long)floor((c - lo) / cell);
    return (int)(q < 0 ? 0 : (q >= n ? n - 1 : q));
}

__global__ void k_cell_assign(const dglob *g, size_t np, const double *x, double lo0, double lo1,
                              double lo2, double cell, int n0, int n1, int n2, int32_t *cid,
                              int32_t *ccount)
{
    if (!g->rebuild)
        return;
    size_t i = blockIdx.x * (size_t)blockDim.x + threadIdx.x;
    if (i >= np)
        return;
    /* clamping to the grid never loses a pair: it is monotone and non-expansive per axis */
    int a = cell_coord(x[PS * i], lo0, cell, n0), b = cell_coord(x[PS * i + 1], lo1, cell, n1),
        c = cell_coord(x[PS * i + 2], lo2, cell, n2);
    int id = (c * n1 + b) * n0 + a;
    cid[i] = id;
    atomicAdd(&ccount[id], 1);
}

/* Exclusive scan of n counts by one block (only on rebuild steps; deterministic). out[n] = total.
 * copy (may be NULL) receives the same offsets. */
__global__ void k_scan1(const dglob *g, const int32_t *in, int32_t *out, int32_t *copy, size_t n,
                        unsigned long long *total)
{
    if (!g->rebuild)
        return;
    __shared__ long long part[1024];
    size_t per = (n + blockDim.x - 1) / blockDim.x;
    size_t a = threadIdx.x * per, b = a + per < n ? a + per : n;
    long long s = 0;
    for (size_t i = a; i < b; i++)
        s += in[i];
    part[threadIdx.x] = s;
    __syncthreads();
    if (threadIdx.x == 0) {
        long long acc = 0;
        for (unsigned k = 0; k < blockDim.x; k++) {
            long long v = part[k];
            part[k] = acc;
            acc += v;
        }
        out[n] = (int32_t)acc;
        if (copy)
            copy[n] = (int32_t)acc;
        if (total)
            *total = (unsigned long long)acc;
    }
    __syncthreads();
    long long acc = part[threadIdx.x];
    for (size_t i = a; i < b; i++) {
        out[i] = (int32_t)acc;
        if (copy)
            copy[i] = (int32_t)acc;
        acc += in[i];
    }
}

__global__ void k_cell_fill(const dglob *g, size_t np, const int32_t *cid, int32_t *cfill,
                            int32_t *order)
{
    if (!g->rebuild)
        return;
    size_t i = blockIdx.x * (size_t)blockDim.x + threadIdx.x;
    if (i >= np)
        return;
    int pos = atomicAdd(&cfill[cid[i]], 1);
    order[pos] = (int32_t)i;
}

/* pairs (i < j) with |x_j - x_i| < R_i + R_j + skin, exactly the CPU criterion. x, R: the
 * particle records' position and radius fields (stride PS), as in k_cell_assign and
 * k_commit_particles. */
template <bool FILL>
__device__ int scan_neighbours(size_t i, const double *x, const double *R, double skin,
                               const int32_t *cid, const int32_t *cstart, const int32_t *order,
                               int n0, int n1, int n2, int32_t *outj)
{
    int id = cid[i];
    int c0 = id % n0, c1 = (id / n0) % n1, c2 = id / (n0 * n1);
    int cnt = 0;
    double xi0 = x[PS * i], xi1 = x[PS * i + 1], xi2 = x[PS * i + 2], Ri = R[PS * i];
    for (int dz = -1; dz <= 1; dz++)
        for (int dy = -1; dy <= 1; dy++)
            for (int dx = -1; dx <= 1; dx++) {
                int a = c0 + dx, b = c1 + dy, c = c2 + dz;
                if (a < 0 || b < 0 || c < 0 || a >= n0 || b >= n1 || c >= n2)
                    continue;
                int cc = (c * n1 + b) * n0 + a;
                for (int q = cstart[cc]; q < cstart[cc + 1]; q++) {
                    int32_t j = order[q];
                    if ((size_t)j <= i)
                        continue;
                    double e0 = x[PS * j] - xi0, e1 = x[PS * j + 1] - xi1, e2 = x[PS * j + 2] - xi2;
                    double d2 = 0;
                    d2 += e0 * e0;
                    d2 += e1 * e1;
                    d2 += e2 * e2;
                    double r = Ri + R[PS * j] + skin;
                    if (d2 < r * r) {
                        if (FILL)
                            outj[cnt] = j;
                        cnt++;
                    }
                }
            }
    return cnt;
}

__global__ void k_count_pairs(const dglob *g, size_t np, const double *x, const double *R,
                              double skin, const int32_t *cid, const int32_t *cstart,
                              const int32_t *order, int n0, int n1, int n2, int32_t *pc)
{
    if (!g->rebuild)
        return;
    size_t i = blockIdx.x * (size_t)blockDim.x + threadIdx.x;
    if (i >= np)
        return;
    pc[i] = scan_neighbours<false>(i, x, R, skin, cid, cstart, order, n0, n1, n2, NULL);
}

__global__ void k_check_cap(dglob *g, size_t cap)
{
    if (!g->rebuild)
        return;
    if (g->nc_new > cap) {
        g->overflow = 1;
        g->rebuild = 0; /* keep the old list; the host reports the overflow after the advance */
    }
}

__global__ void k_fill_pairs(const dglob *g, size_t np, const double *x, const double *R,
                             double skin, const int32_t *cid, const int32_t *cstart,
                             const int32_t *order, int n0, int n1, int n2, const int32_t *offi2,
                             int32_t *ci2, int32_t *cj2, double *c_ft2, const int32_t *offi,
                             const int32_t *cj, const double *c_ft, int32_t *jcount)
{
    if (!g->rebuild)
        return;
    size_t i = blockIdx.x * (size_t)blockDim.x + threadIdx.x;
    if (i >= np)
        return;
    int32_t *seg = cj2 + offi2[i];
    int nt = scan_neighbours<true>(i, x, R, skin, cid, cstart, order, n0, n1, n2, seg);
    for (int a = 1; a < nt; a++) { /* insertion sort: lists are short */
        int32_t v = seg[a];
        int b = a - 1;
        while (b >= 0 && seg[b] > v) {
            seg[b + 1] = seg[b];
            b--;
        }
        seg[b + 1] = v;
    }
    int o0 = offi[i], o1 = offi[i + 1];
    for (int a = 0; a < nt; a++) {
        size_t c = (size_t)offi2[i] + a;
        int32_t j = seg[a];
        ci2[c] = (int32_t)i;
        /* carry the tangential history of a pair that was already in the list */
        int lo = o0, hi = o1;
        while (lo < hi) {
            int mid = (lo + hi) >> 1;
            if (cj[mid] < j)
                lo = mid + 1;
            else
                hi = mid;
        }
        if (lo < o1 && cj[lo] == j) {
            c_ft2[3 * c] = c_ft[3 * lo];
            c_ft2[3 * c + 1] = c_ft[3 * lo + 1];
            c_ft2[3 * c + 2] = c_ft[3 * lo + 2];
        } else {
            c_ft2[3 * c] = c_ft2[3 * c + 1] = c_ft2[3 * c + 2] = 0;
        }
        atomicAdd(&jcount[j], 1);
    }
}

__global__ void k_csr_tot(const dglob *g, size_t np, const int32_t *jcount, const int32_t *pc,
                          int32_t *tot)
{
    if (!g->rebuild)
        return;
    size_t p = blockIdx.x * (size_t)blockDim.x + threadIdx.x;
    if (p < np)
        tot[p] = jcount[p] + pc[p];
}

__global__ void k_csr_fill_j(const dglob *g, const int32_t *cj2, const int32_t *c_off,
                             int32_t *jfill, int32_t *c_idx)
{
    if (!g->rebuild)
        return;
    FOR_EACH(c, g->nc_new)
    {
        int32_t p = cj2[c];
        int slot = atomicAdd(&jfill[p], 1);
        c_idx[c_off[p] + slot] = (int32_t)(2 * c + 1);
    }
}

/* per particle: j-side entries (pairs with i < p, hence earlier in the sorted list) sorted by
 * pair index, then the contiguous i-side range: the CPU's fill order exactly */
__global__ void k_csr_finish(const dglob *g, size_t np, const int32_t *c_off, const int32_t *jcount,
                             const int32_t *offi2, int32_t *c_idx)
{
    if (!g->rebuild)
        return;
    size_t p = blockIdx.x * (size_t)blockDim.x + threadIdx.x;
    if (p >= np)
        return;
    int32_t *seg = c_idx + c_off[p];
    int nj = jcount[p];
    for (int a = 1; a < nj; a++) {
        int32_t v = seg[a];
        int b = a - 1;
        while (b >= 0 && seg[b] > v) {
            seg[b + 1] = seg[b];
            b--;
        }
        seg[b + 1] = v;
    }
    for (int32_t c = offi2[p]; c < offi2[p + 1]; c++)
        seg[nj + (c - offi2[p])] = 2 * c;
}

__global__ void k_commit_pairs(const dglob *g, const int32_t *ci2, const int32_t *cj2,
                               const double *c_ft2, int32_t *ci, int32_t *cj, double *c_ft)
{
    if (!g->rebuild)
        return;
    FOR_EACH(c, g->nc_new)
    {
        ci[c] = ci2[c];
        cj[c] = cj2[c];
        c_ft[3 * c] = c_ft2[3 * c];
        c_ft[3 * c + 1] = c_ft2[3 * c + 1];
        c_ft[3 * c + 2] = c_ft2[3 * c + 2];
    }
}

__global__ void k_commit_particles(const dglob *g, size_t np, const int32_t *offi2, int32_t *offi,
                                   const double *x, double *x_ref)
{
    if (!g->rebuild)
        return;
    size_t p = blockIdx.x * (size_t)blockDim.x + threadIdx.x;
    if (p <= np)
        offi[p] = offi2[p];
    if (p < np)
        for (int k = 0; k < 3; k++)
            x_ref[3 * p + k] = x[PS * p + k];
}

__global__ void k_rebuild_done(dglob *g)
{
    if (!g->rebuild)
        return;
    g->nc = g->nc_new;
    g->n_rebuilds++;
}

/* ---- forces ---- */

/* One bond's step: the state is loaded, evaluated by the law (bond_dispatch.h) and written back;
 * returns 0 (forces zero) for a broken bond. Shared by the two force-accumulation variants. */
__device__ __forceinline__ int
bond_update(size_t nb, size_t b, int32_t i, int32_t j, double dt, const uint8_t *__restrict__ btype,
            const double *__restrict__ delta_n, const double *__restrict__ delta_s,
            const double *__restrict__ L_init, const double *__restrict__ P,
            double *__restrict__ bh, int32_t *__restrict__ bfl, int32_t *__restrict__ bcnt,
            uhpc_v3 *fi, uhpc_v3 *ti, uhpc_v3 *tj)
{
    /* every load is issued before the broken-bond test: waiting for the flags first would
     * serialise two memory latencies for the few percent of bonds that are broken */
    int32_t fl = bfl[b];
    uhpc_bond_state s;
    bh_load(bh, nb, b, &s);
    uhpc_v3 xi, xj, vi, vj, wi, wj;
    double Ri, Rj;
    prec_load(P, i, &xi, &vi, &wi, &Ri);
    prec_load(P, j, &xj, &vj, &wj, &Rj);
    if (fl & UHPC_BF_BROKEN) {
        *fi = *ti = *tj = v3_zero();
        return 0;
    }
    double d0 = s.d, cap0 = s.cap;
    s.flags = fl;
    s.break_mode = UHPC_BREAK_NONE;
    s.n_fat_n = s.n_fat_s = 0; /* the law increments; the sums are added below */
    double energy;             /* dead: the compiler drops uhpc_bond_energy() here (see BH_*) */
    const uhpc_bond_params *BP = &c_bpar[btype[b]];
    /* the damaging factors only where Eq. 7 or 10 can use them this step (laws' needs_delta);
     * 0 stands in for the others, which the law does not read */
    int need = uhpc_bond_needs_delta(BP, &s);
    double dn = need & 1 ? delta_n[b] : 0, ds = need & 2 ? delta_s[b] : 0;
    uhpc_bond_evaluate(BP, dn, ds, L_init[b], xi, xj, vi, vj, wi, wj, Ri, Rj, dt, &s, fi, ti, tj,
                       &energy);
    bh[BH_SIG * nb + b] = s.sigma;
    for (int k = 0; k < 3; k++) {
        bh[(BH_TAU + k) * nb + b] = s.tau[k];
        bh[(BH_MB + k) * nb + b] = s.Mb[k];
    }
    bh[BH_MT * nb + b] = s.Mt;
    if (s.d != d0)
        bh[BH_D * nb + b] = s.d;
    if (s.cap != cap0)
        bh[BH_CAP * nb + b] = s.cap;
    if (s.flags != fl)
        bfl[b] = s.flags;
    if (s.break_mode)
        bcnt[b] = s.break_mode;
    if (s.n_fat_n)
        bcnt[nb + b] += s.n_fat_n;
    if (s.n_fat_s)
        bcnt[2 * nb + b] += s.n_fat_s;
    return 1;
}

/* Gather variant. One thread per bond. MINB: minimum resident blocks per multiprocessor for
 * __launch_bounds__ (caps the registers so that more warps hide the latency of the particle
 * gathers); selected at run time (UHPC_GPU_BOND_MINB), the benchmark times the variants. */
template <int MINB, typename OT>
__global__ void __launch_bounds__(TPB, MINB)
    k_bonds(size_t nb, double dt, const int32_t *__restrict__ bi, const int32_t *__restrict__ bj,
            const uint8_t *__restrict__ btype, const double *__restrict__ delta_n,
            const double *__restrict__ delta_s, const double *__restrict__ L_init,
            const double *__restrict__ P, double *__restrict__ bh, int32_t *__restrict__ bfl,
            int32_t *__restrict__ bcnt, OT *__restrict__ bo)
{
    size_t b = blockIdx.x * (size_t)blockDim.x + threadIdx.x;
    if (b >= nb)
        return;
    uhpc_v3 fi, ti, tj;
    /* a broken bond's outputs were written as zeros in the step it broke (and at upload) */
    if (!bond_update(nb, b, bi[b], bj[b], dt, btype, delta_n, delta_s, L_init, P, bh, bfl, bcnt,
                     &fi, &ti, &tj))
        return;
    out_record(bo + 9 * b, ti, fi, tj);
}

/* ---- atomic variant (gpu_forces = "atomic"): no per-step outputs, no gather ----
 * The gather variant passes every bond's and contact's forces through DRAM (72 B written and
 * 2 x 52 B read per bond in double, 806 of the 1,780 MB a step moves at paper scale). Here the
 * force kernels add them straight into per-particle accumulators (48 B per particle: 16 MB at
 * paper scale, resident in the 50 MB L2), so that traffic becomes L2 atomics. Bonds are sorted by
 * i and contacts by (i, j), so the i ends of a warp's 32 bonds fall on ~3.8 particles: a
 * segmented warp sum leaves one set of atomics per particle and warp for them (instead of one
 * per bond); the j ends (~21.4 distinct per warp) can be summed per key first (dedup, off by
 * default: measured slower with the component arrays).
 * The atomics are what this variant pays for (bench_atomics: 343 us per paper-scale step for
 * six double atomics per j end, 239 us with the key sums, 115 us as float vector atomics,
 * against 29 us for the rest of the accumulation; docs/benchmarks.md). The first scatter (12
 * double atomics per bond, contacts still gathered) was 10 % slower than the gather (963 vs
 * 1,072 steps/s). The atomics make the summation order, hence the last bits, vary from run to
 * run: the parity test bounds the difference instead of expecting equal bits. */

/* read the sums and leave zeros for the next step */
__device__ __forceinline__ void acc_take(double *a, size_t soa, size_t i, uhpc_v3 *f, uhpc_v3 *t)
{
    if (soa) { /* component arrays of length soa (acc_add_soa) */
        double *p = a + i;
        *f = v3_make(p[0], p[soa], p[2 * soa]);
        *t = v3_make(p[3 * soa], p[4 * soa], p[5 * soa]);
        for (int k = 0; k < 6; k++)
            p[k * soa] = 0;
        return;
    }
    /* 48 B per particle at a 16-byte boundary: three 16-byte loads and stores */
    double2 *p = (double2 *)(a + 6 * i), q0 = p[0], q1 = p[1], q2 = p[2];
    *f = v3_make(q0.x, q0.y, q1.x);
    *t = v3_make(q1.y, q2.x, q2.y);
    p[0] = p[1] = p[2] = make_double2(0, 0);
}
__device__ __forceinline__ void acc_take(float *a, size_t, size_t i, uhpc_v3 *f, uhpc_v3 *t)
{
    float4 *p = (float4 *)(a + 8 * i), q0 = p[0], q1 = p[1];
    *f = v3_make(q0.x, q0.y, q0.z);
    *t = v3_make(q0.w, q1.x, q1.y);
    p[0] = p[1] = make_float4(0, 0, 0, 0);
}
__device__ __forceinline__ int v3_nonzero(uhpc_v3 a)
{
    return a.x != 0 || a.y != 0 || a.z != 0;
}
/* one end's sums into the accumulators: double in either layout (soa: the component arrays'
 * length, 0: [f | t] per particle), float always [f | t] (vector atomics) */
__device__ __forceinline__ void acc_put(double *a, size_t soa, int32_t i, uhpc_v3 f, uhpc_v3 t)
{
    if (soa)
        acc_add_soa(a, soa, i, f, t);
    else
        acc_add(a, i, f, t);
}
__device__ __forceinline__ void acc_put(float *a, size_t, int32_t i, uhpc_v3 f, uhpc_v3 t)
{
    acc_add(a, i, f, t);
}

/* the forces of one bond or contact into the accumulators: i ends per warp segment, j ends per
 * key when dedup, else one by one; lanes without an element pass key -1 and zeros. All lanes of
 * the warp call it. */
template <typename OT>
__device__ __forceinline__ void acc_pair(OT *acc, size_t soa, int32_t i, int32_t j, uhpc_v3 fi,
                                         uhpc_v3 ti, uhpc_v3 tj, int dedup)
{
    uhpc_v3 fs = fi, ts = ti, fj = v3_scale(fi, -1.0);
    int head = seg_sum(i, &fs, &ts);
    /* a zero adds nothing: a broken bond or a contact pair not touching costs no atomics */
    if (head && i >= 0 && (v3_nonzero(fs) || v3_nonzero(ts)))
        acc_put(acc, soa, i, fs, ts);
    /* dedup (warp-uniform): a warp's 32 bonds have ~21 distinct j ends at paper scale */
    if (dedup && !key_sum(j, &fj, &tj))
        return;
    if (j >= 0 && (v3_nonzero(fj) || v3_nonzero(tj)))
        acc_put(acc, soa, j, fj, tj);
}

/* One thread per bond; bo != NULL (the last step of an advance) also writes the outputs that
 * downloads and checkpoints carry, zeros for broken bonds. */
template <int MINB, typename OT>
__global__ void __launch_bounds__(TPB, MINB)
    k_bonds_acc(size_t nb, double dt, const int32_t *__restrict__ bi,
                const int32_t *__restrict__ bj, const uint8_t *__restrict__ btype,
                const double *__restrict__ delta_n, const double *__restrict__ delta_s,
                const double *__restrict__ L_init, const double *__restrict__ P,
                double *__restrict__ bh, int32_t *__restrict__ bfl, int32_t *__restrict__ bcnt,
                OT *__restrict__ bo, OT *__restrict__ acc, int dedup, size_t soa)
{
    size_t b = blockIdx.x * (size_t)blockDim.x + threadIdx.x;
    uhpc_v3 fi = v3_zero(), ti = v3_zero(), tj = v3_zero();
    int32_t i = -1, j = -1;
    if (b < nb) {
        i = bi[b];
        j = bj[b];
        bond_update(nb, b, i, j, dt, btype, delta_n, delta_s, L_init, P, bh, bfl, bcnt, &fi, &ti,
                    &tj);
        if (bo)
            out_record(bo + 9 * b, ti, fi, tj);
    }
    acc_pair(acc, soa, i, j, fi, ti, tj, dedup);
}

typedef struct {
    double kn[UHPC_NPHASES][UHPC_NPHASES], ks[UHPC_NPHASES][UHPC_NPHASES],
        mu[UHPC_NPHASES][UHPC_NPHASES];
    double pE[UHPC_NPHASES], pnu[UHPC_NPHASES], pmu[UHPC_NPHASES];
    double wall_cd; /* platen dashpot factor, uhpc_hertz_wall_damping */
} contact_tab;
__constant__ contact_tab c_ct;

/* a history of 3 (contacts) or 6 (walls) doubles written back only where the law changed it:
 * most pairs in the list do not touch and keep a zero history, and the stores, not the loads,
 * are what fills L2 (docs/benchmarks.md) */
template <int N> __device__ __forceinline__ void store_changed(double *dst, const double *h)
{
    int ch = 0;
    for (int k = 0; k < N; k++)
        ch |= h[k] != dst[k];
    if (ch)
        for (int k = 0; k < N; k++)
            dst[k] = h[k];
}

/* one contact pair's step (laws/contact_linear.h); c_e: the pair energies, NULL on the steps
 * whose energies nothing reads (all but the last of an advance) */
__device__ __forceinline__ void contact_update(size_t c, int32_t i, int32_t j, double dt,
                                               const uint8_t *phase, const double *__restrict__ P,
                                               double *c_ft, double *c_e, uhpc_v3 *fi, uhpc_v3 *ti,
                                               uhpc_v3 *tj)
{
    int pi = phase[i], pj = phase[j];
    double ft[3] = {c_ft[3 * c], c_ft[3 * c + 1], c_ft[3 * c + 2]}, e, Ri, Rj;
    uhpc_v3 xi, xj, vi, vj, wi, wj;
    prec_load(P, i, &xi, &vi, &wi, &Ri);
    prec_load(P, j, &xj, &vj, &wj, &Rj);
    uhpc_contact_linear(xi, xj, vi, vj, wi, wj, Ri, Rj, c_ct.kn[pi][pj], c_ct.ks[pi][pj],
                        c_ct.mu[pi][pj], dt, ft, fi, ti, tj, &e);
    store_changed<3>(c_ft + 3 * c, ft);
    if (c_e)
        c_e[c] = e;
}

template <typename OT>
__global__ void k_contacts(const dglob *g, double dt, const int32_t *ci, const int32_t *cj,
                           const uint8_t *phase, const double *__restrict__ P, double *c_ft, OT *co,
                           double *c_e)
{
    FOR_EACH(c, g->nc)
    {
        uhpc_v3 fi, ti, tj;
        contact_update(c, ci[c], cj[c], dt, phase, P, c_ft, c_e, &fi, &ti, &tj);
        out_record(co + 9 * c, ti, fi, tj);
    }
}

/* Atomic variant of k_contacts. The grid-stride loop steps whole warps (c - lane is the warp's
 * first slot) so that every lane reaches the warp sums in acc_pair. */
template <typename OT>
__global__ void k_contacts_acc(const dglob *g, double dt, const int32_t *ci, const int32_t *cj,
                               const uint8_t *phase, const double *__restrict__ P, double *c_ft,
                               OT *co, double *c_e, OT *acc, int dedup, size_t soa)
{
    size_t nc = g->nc, lane = threadIdx.x & 31;
    for (size_t c = blockIdx.x * (size_t)blockDim.x + threadIdx.x; c - lane < nc;
         c += (size_t)gridDim.x * blockDim.x) {
        uhpc_v3 fi = v3_zero(), ti = v3_zero(), tj = v3_zero();
        int32_t i = -1, j = -1;
        if (c < nc) {
            i = ci[c], j = cj[c];
            contact_update(c, i, j, dt, phase, P, c_ft, c_e, &fi, &ti, &tj);
            if (co)
                out_record(co + 9 * c, ti, fi, tj);
        }
        acc_pair(acc, soa, i, j, fi, ti, tj, dedup);
    }
}

__device__ double block_sum(double v, double *sh)
{
    sh[threadIdx.x] = v;
    __syncthreads();
    for (unsigned o = blockDim.x / 2; o > 0; o >>= 1) {
        if (threadIdx.x < o)
            sh[threadIdx.x] += sh[threadIdx.x + o];
        __syncthreads();
    }
    double r = sh[0];
    __syncthreads();
    return r;
}

/* An end's contribution to its particle's sums, without a branch: the j end (e odd) adds -F, the
 * same bits as the CPU's f - F (IEEE a - b is a + (-b)), and its own torque at offset 6. Without
 * the branch the compiler can issue the loads of several entries before their sums (the unrolled
 * loops below); the sums themselves stay in CSR order, so the bits are the CPU's. */
template <typename OT>
__device__ __forceinline__ void gather_end(const OT *__restrict__ out, int32_t e, uhpc_v3 *fs,
                                           uhpc_v3 *ts)
{
    const OT *o = out + 9 * (size_t)(e >> 1);
    double sg = (e & 1) ? -1.0 : 1.0;
    uhpc_v3 F = out_load(o + 3), T = out_load(o + ((e & 1) ? 6 : 0));
    *fs = v3_add(*fs, v3_scale(F, sg));
    *ts = v3_add(*ts, T);
}

/* Per particle, after its sums fs, ts: the two platen contacts, local damping, the second
 * half-kick (the CPU's phase_gather, operation for operation), into *p; returns the particle's
 * platen force contributions in *sb, *st. wr: also store the wall forces and energies, which
 * only downloads and the end-of-advance reductions read (the last step of an advance). */
__device__ __forceinline__ void
walls_kick(size_t i, uhpc_v3 fs, uhpc_v3 ts, double dt, double alpha, const dglob *__restrict__ g,
           const uint8_t *__restrict__ phase, const double *__restrict__ P,
           double *__restrict__ wall_ft, double *__restrict__ wall_f, double *__restrict__ wall_e,
           int wr, pstate *p, double *sb, double *st, double *Rp, double *im, double *iI)
{
    uhpc_v3 xi, vi, wi;
    double Ri;
    prec_load(P, i, &xi, &vi, &wi, &Ri);
    double2 mI = ((const double2 *)(P + PS * i))[5]; /* inverse mass and inertia */
    *Rp = Ri;
    *im = mI.x;
    *iI = mI.y;
    int ph = phase[i];
    double e0, e1, ft[6];
    for (int k = 0; k < 6; k++)
        ft[k] = wall_ft[6 * i + k];
    uhpc_v3 fw0, tw0, fw1, tw1;
    uhpc_contact_hertz_mindlin_wall(xi, vi, wi, Ri, c_ct.pE[ph], c_ct.pnu[ph], c_ct.pmu[ph], dt,
                                    g->pl.z_bot, 1.0, 0.0, c_ct.wall_cd, mI.x, ft, &fw0, &tw0,
                                    &e0);
    uhpc_contact_hertz_mindlin_wall(xi, vi, wi, Ri, c_ct.pE[ph], c_ct.pnu[ph], c_ct.pmu[ph], dt,
                                    g->pl.z_top, -1.0, g->pl.v_top, c_ct.wall_cd, mI.x, ft + 3,
                                    &fw1, &tw1, &e1);
    store_changed<6>(wall_ft + 6 * i, ft);
    if (wr) {
        v3_store(wall_f + 6 * i, fw0);
        v3_store(wall_f + 6 * i + 3, fw1);
        wall_e[i] = e0 + e1;
    }
    fs = v3_add(fs, v3_add(fw0, fw1));
    ts = v3_add(ts, v3_add(tw0, tw1));
    *sb = fw0.z;
    *st = -fw1.z;
    double *fc = &fs.x, *tc = &ts.x, *vc = &vi.x, *wc = &wi.x;
    if (alpha > 0) {
        for (int k = 0; k < 3; k++) {
            fc[k] -= alpha * fabs(fc[k]) * (vc[k] > 0 ? 1.0 : (vc[k] < 0 ? -1.0 : 0.0));
            tc[k] -= alpha * fabs(tc[k]) * (wc[k] > 0 ? 1.0 : (wc[k] < 0 ? -1.0 : 0.0));
        }
    }
    *p = pstate{xi, vi, wi, fs, ts};
    half_kick(dt, *im, *iI, p);
}

/* CSR sums of one particle's bond and contact ends, in the CPU path's order */
template <typename OT>
__device__ __forceinline__ void
csr_sums(size_t i, const int32_t *__restrict__ b_off, const int32_t *__restrict__ b_idx,
         const OT *__restrict__ bo, const int32_t *__restrict__ c_off,
         const int32_t *__restrict__ c_idx, const OT *__restrict__ co, uhpc_v3 *fs, uhpc_v3 *ts)
{
    *fs = v3_zero(), *ts = v3_zero();
    int32_t q1 = b_off[i + 1];
#pragma unroll 4
    for (int32_t q = b_off[i]; q < q1; q++)
        gather_end(bo, b_idx[q], fs, ts);
    q1 = c_off[i + 1];
#pragma unroll 4
    for (int32_t q = c_off[i]; q < q1; q++)
        gather_end(co, c_idx[q], fs, ts);
}

/* One thread per particle, sums and walls in one kernel. The wall contacts make it register-heavy
 * (96 registers when the split below was measured, 120 with the fused kick and drift in the
 * atomic variant: two 256-thread blocks per multiprocessor, a quarter of the warps it could
 * hold). Splitting the CSR sums into a 40-register kernel of their own (three times the warps)
 * was measured slower (834 vs 1,052 steps/s at paper scale, docs/benchmarks.md): with more
 * particles in flight the second read of each bond's outputs no longer hit in L2 (hit rate 51 %
 * -> 33 %, DRAM reads 558 -> 1,019 MB per step, Nsight Compute). acc != NULL (atomic variant):
 * the sums come from the accumulators instead of the CSR lists. */
template <typename OT>
__global__ void k_gather(size_t np, double dt, double alpha, dglob *__restrict__ g,
                         const int32_t *__restrict__ b_off, const int32_t *__restrict__ b_idx,
                         const OT *__restrict__ bo, const int32_t *__restrict__ c_off,
                         const int32_t *__restrict__ c_idx, const OT *__restrict__ co,
                         const uint8_t *__restrict__ phase, double *__restrict__ P,
                         double *__restrict__ f, double *__restrict__ t,
                         double *__restrict__ wall_ft, double *__restrict__ wall_f,
                         double *__restrict__ wall_e, double *part_t, double *part_b, OT *acc,
                         size_t soa, int fuse, int last, const double *__restrict__ x_ref)
{
    __shared__ double sh[TPB];
    /* the fused kick's records of the block, staged so that each warp stores its 32 records as
     * one contiguous run of 3 kB: whole 32-byte sectors, where each lane's own 16-byte stores
     * would write every sector in two halves (a partial write each: 2.9 M sectors written per
     * step against 1.9 M with the old arrays, Nsight Compute) */
    __shared__ double2 rec[6 * TPB];
    size_t i = blockIdx.x * (size_t)blockDim.x + threadIdx.x;
    double st = 0, sb = 0, d2 = 0;
    pstate p;
    double Ri = 0, im = 0, iI = 0;
    if (i < np) {
        uhpc_v3 fs, ts;
        if (acc)
            acc_take(acc, soa, i, &fs, &ts);
        else
            csr_sums(i, b_off, b_idx, bo, c_off, c_idx, co, &fs, &ts);
        walls_kick(i, fs, ts, dt, alpha, g, phase, P, wall_ft, wall_f, wall_e, last, &p, &sb, &st,
                   &Ri, &im, &iI);
        /* fuse (warp-uniform): the next step's first half-kick and drift here, from the
         * registers (k_kick_drift then returns at once); the same operations in the same order,
         * so the bits do not change. Force, torque and the half-step velocities are then stored
         * by nobody: the next kick is this one, and a download follows only a step that does not
         * fuse. */
        if (fuse)
            d2 = kick_drift_one(i, dt, &p, im, iI, x_ref);
        else {
            v3_store(f + 3 * i, p.f);
            v3_store(t + 3 * i, p.t);
            v3_store(P + PS * i + PV, p.v);
            v3_store(P + PS * i + PW, p.w);
        }
    }
    if (fuse) {
        unsigned lane = threadIdx.x & 31;
        double2 *wr = rec + 6 * (threadIdx.x - lane);
        size_t i0 = i - lane, n = np > i0 ? np - i0 : 0;
        if (i < np) {
            double2 *q = wr + 6 * lane;
            q[0] = make_double2(p.x.x, p.x.y);
            q[1] = make_double2(p.x.z, p.v.x);
            q[2] = make_double2(p.v.y, p.v.z);
            q[3] = make_double2(p.w.x, p.w.y);
            q[4] = make_double2(p.w.z, Ri);
            q[5] = make_double2(im, iI);
        }
        __syncwarp();
        double2 *dst = (double2 *)(P + PS * i0);
        for (unsigned e = lane; e < 6 * 32 && e < 6 * n; e += 32)
            dst[e] = wr[e];
        max_d2(d2, g);
        if (blockIdx.x == 0 && threadIdx.x == 0)
            g->fused = 1;
    }
    double a = block_sum(st, sh), b = block_sum(sb, sh);
    if (threadIdx.x == 0) {
        part_t[blockIdx.x] = a;
        part_b[blockIdx.x] = b;
    }
}

/* End of a step: platen forces and the per-advance accumulators. next: the following step's
 * kick and drift were fused into this step's k_gather, so its platen control and skin decision
 * (platen_decide, with the following step's cond and h) run here too, one launch fewer. */
__global__ void k_finish(dglob *g, const double *part_t, const double *part_b, unsigned nblk,
                         double H0, double area, int next, double dt, double lim, int cond,
                         cudaGraphConditionalHandle h)
{
    __shared__ double sh[TPB];
    double a = 0, b = 0;
    for (unsigned k = threadIdx.x; k < nblk; k += blockDim.x) {
        a += part_t[k];
        b += part_b[k];
    }
    double Ft = block_sum(a, sh), Fb = block_sum(b, sh);
    if (threadIdx.x)
        return;
    g->pl.F_top = Ft;
    g->pl.F_bot = Fb;
    g->step++;
    double strain = (H0 - (g->pl.z_top - g->pl.z_bot)) / H0, stress = Ft / area;
    g->strain_min = fmin(g->strain_min, strain);
    g->strain_max = fmax(g->strain_max, strain);
    g->stress_min = fmin(g->stress_min, stress);
    g->stress_max = fmax(g->stress_max, stress);
    double fm = fmax(fabs(Ft), fabs(Fb));
    if (fm > 0)
        g->imb_max = fmax(g->imb_max, fabs(Ft - Fb) / fm);
    g->work +=
        0.5 * (g->Ft0 + Ft) * (g->zt0 - g->pl.z_top) + 0.5 * (g->Fb0 + Fb) * (g->pl.z_bot - g->zb0);
    if (next)
        platen_decide(g, dt, lim, cond, h);
}

__global__ void k_reset_acc(dglob *g)
{
    g->strain_min = g->stress_min = INFINITY;
    g->strain_max = g->stress_max = -INFINITY;
    g->imb_max = 0;
    g->work = 0;
}

/* ---- end-of-advance reductions (fixed trees) ---- */

__global__ void k_red_particles(size_t np, const double *P, const double *m, const double *wall_e,
                                double *part_ke, double *part_ee)
{
    __shared__ double sh[TPB];
    size_t i = blockIdx.x * (size_t)blockDim.x + threadIdx.x;
    double ke = 0, ee = 0;
    if (i < np) {
        const double *vi = P + PS * i + PV, *wi = P + PS * i + PW;
        ke = 0.5 * m[i] * (vi[0] * vi[0] + vi[1] * vi[1] + vi[2] * vi[2]) +
             0.5 / P[PS * i + PII] * (wi[0] * wi[0] + wi[1] * wi[1] + wi[2] * wi[2]);
        ee = wall_e[i];
    }
    double a = block_sum(ke, sh), b = block_sum(ee, sh);
    if (!threadIdx.x) {
        part_ke[blockIdx.x] = a;
        part_ee[blockIdx.x] = b;
    }
}

__global__ void k_red_sum(const double *in, size_t n, double *out)
{
    __shared__ double sh[TPB];
    double a = 0;
    for (size_t k = threadIdx.x; k < n; k += blockDim.x)
        a += in[k];
    a = block_sum(a, sh);
    if (!threadIdx.x)
        *out += a;
}

__global__ void k_red_energy(const double *e, const unsigned long long *pn, size_t n_static,
                             double *part)
{
    __shared__ double sh[TPB];
    size_t n = pn ? (size_t)*pn : n_static;
    size_t i = blockIdx.x * (size_t)blockDim.x + threadIdx.x;
    double a = i < n ? e[i] : 0;
    a = block_sum(a, sh);
    if (!threadIdx.x)
        part[blockIdx.x] = a;
}

__global__ void k_red_bonds(size_t nb, const int32_t *bfl, const int32_t *bcnt,
                            const uint8_t *btype, unsigned long long *cnt)
{
    size_t b = blockIdx.x * (size_t)blockDim.x + threadIdx.x;
    if (b >= nb)
        return;
    if (bfl[b] & UHPC_BF_BROKEN)
        atomicAdd(&cnt[btype[b]], 1ULL);
    if (bcnt[nb + b])
        atomicAdd(&cnt[3], (unsigned long long)bcnt[nb + b]);
    if (bcnt[2 * nb + b])
        atomicAdd(&cnt[4], (unsigned long long)bcnt[2 * nb + b]);
}

/* stored bond energy from the state (the step kernel does not write it, see BH_*); e: per-bond
 * values (downloads) or NULL, part: per-block sums (reductions) or NULL */
__global__ void k_bond_energy(size_t nb, const double *bh, const int32_t *bfl, const uint8_t *btype,
                              const double *L_init, double *e, double *part)
{
    __shared__ double sh[TPB];
    size_t b = blockIdx.x * (size_t)blockDim.x + threadIdx.x;
    double en = 0;
    if (b < nb) {
        uhpc_bond_state s;
        bh_load(bh, nb, b, &s);
        s.flags = bfl[b];
        en = uhpc_bond_energy(&c_bpar[btype[b]], &s, L_init[b]);
        if (e)
            e[b] = en;
    }
    if (part) {
        en = block_sum(en, sh);
        if (!threadIdx.x)
            part[blockIdx.x] = en;
    }
}

/* ------------------------------------------------------------------ host side */

/* bonds, contacts and the gather with outputs of type OT; last: the last step of an advance,
 * which must leave the outputs bo, co current for a download (every step does in the gather
 * variant, which passes the forces through them) and whose gather must not start the next step
 * (velocities at the full step for the reductions and downloads) */
template <typename OT> static void enqueue_forces(gpu_impl *G, int last)
{
    int out = !G->atomic || last;
    size_t np = G->np, nb = G->nb;
    cudaStream_t s = G->st;
    OT *bo = (OT *)G->bo, *co = (OT *)G->co, *acc = G->atomic ? (OT *)G->acc : NULL;
    /* overlap: the contacts on a second stream (a parallel branch of the graph), concurrent
     * with the bonds; both only read the particles, and they write disjoint outputs or add into
     * the accumulators atomically */
    cudaStream_t cs = s;
    if (G->overlap) {
        cs = G->st3;
        cudaEventRecord(G->ev_fork, s);
        cudaStreamWaitEvent(cs, G->ev_fork, 0);
    }
    if (acc) {
#define BONDS_ACC_ARGS                                                                             \
    nb, G->dt, G->bi, G->bj, G->btype, G->delta_n, G->delta_s, G->L_init, G->P, G->bh, G->bfl,     \
        G->bcnt, out ? bo : NULL, acc, G->dedup, G->soa
        if (nb && G->bond_minb >= 3)
            k_bonds_acc<3, OT><<<NBLK(nb), TPB, 0, s>>>(BONDS_ACC_ARGS);
        else if (nb) /* smaller blocks fit the register file better (G->bond_tpb) */
            k_bonds_acc<1, OT>
                <<<(unsigned)((nb + G->bond_tpb - 1) / G->bond_tpb), G->bond_tpb, 0, s>>>(
                    BONDS_ACC_ARGS);
#undef BONDS_ACC_ARGS
        k_contacts_acc<OT><<<GRID(G->cap), TPB, 0, cs>>>(
            G->g, G->dt, G->ci, G->cj, G->phase, G->P, G->c_ft, out ? co : NULL,
            last ? G->c_e : NULL, acc, G->dedup, G->soa);
    } else {
        if (nb) {
#define BONDS_ARGS                                                                                 \
    nb, G->dt, G->bi, G->bj, G->btype, G->delta_n, G->delta_s, G->L_init, G->P, G->bh, G->bfl,     \
        G->bcnt, bo
            if (G->bond_minb >= 3)
                k_bonds<3, OT><<<NBLK(nb), TPB, 0, s>>>(BONDS_ARGS);
            else
                k_bonds<1, OT>
                    <<<(unsigned)((nb + G->bond_tpb - 1) / G->bond_tpb), G->bond_tpb, 0, s>>>(
                        BONDS_ARGS);
#undef BONDS_ARGS
        }
        /* a grid bounded at 1024 blocks (grid-stride): one thread per contact slot measured no
         * faster (151 vs 142 us per step at paper scale, Nsight Compute) */
        k_contacts<OT><<<GRID(G->cap), TPB, 0, cs>>>(G->g, G->dt, G->ci, G->cj, G->phase, G->P,
                                                     G->c_ft, co, last ? G->c_e : NULL);
    }
    if (cs != s) {
        cudaEventRecord(G->ev_join, cs);
        cudaStreamWaitEvent(s, G->ev_join, 0);
    }
    k_gather<OT><<<NBLK(np), TPB, 0, s>>>(np, G->dt, G->damping, G->g, G->b_off, G->b_idx, bo,
                                          G->c_off, G->c_idx, co, G->phase, G->P, G->f, G->t,
                                          G->wall_ft, G->wall_f, G->wall_e, G->part_t, G->part_b,
                                          acc, G->soa, G->fuse && !last, last, G->x_ref);
}

/* the neighbour-list rebuild chain on stream s; every kernel returns at once unless the skin
 * check set g->rebuild (so outside a graph's conditional node the chain is a row of no-ops) */
static void enqueue_rebuild(gpu_impl *G, cudaStream_t s)
{
    size_t np = G->np, cap = G->cap;
    dglob *g = G->g;
    k_zero_i32<<<GRID(G->ncell + 1), TPB, 0, s>>>(g, G->ccount, G->ncell + 1);
    k_zero_i32<<<GRID(np + 1), TPB, 0, s>>>(g, G->jcount, np + 1);
    k_zero_i32<<<GRID(np + 1), TPB, 0, s>>>(g, G->jfill, np + 1);
    k_cell_assign<<<NBLK(np), TPB, 0, s>>>(g, np, G->P + PX, G->lo[0], G->lo[1], G->lo[2], G->cell,
                                           G->n[0], G->n[1], G->n[2], G->cid, G->ccount);
    k_scan1<<<1, 1024, 0, s>>>(g, G->ccount, G->cstart, G->cfill, G->ncell, NULL);
    k_cell_fill<<<NBLK(np), TPB, 0, s>>>(g, np, G->cid, G->cfill, G->order);
    k_count_pairs<<<NBLK(np), TPB, 0, s>>>(g, np, G->P + PX, G->P + PR, G->skin, G->cid, G->cstart,
                                           G->order, G->n[0], G->n[1], G->n[2], G->pc);
    k_scan1<<<1, 1024, 0, s>>>(g, G->pc, G->offi2, NULL, np, &g->nc_new);
    k_check_cap<<<1, 1, 0, s>>>(g, cap);
    k_fill_pairs<<<NBLK(np), TPB, 0, s>>>(g, np, G->P + PX, G->P + PR, G->skin, G->cid, G->cstart,
                                          G->order, G->n[0], G->n[1], G->n[2], G->offi2, G->ci2,
                                          G->cj2, G->c_ft2, G->offi, G->cj, G->c_ft, G->jcount);
    k_csr_tot<<<NBLK(np), TPB, 0, s>>>(g, np, G->jcount, G->pc, G->tot);
    k_scan1<<<1, 1024, 0, s>>>(g, G->tot, G->c_off, NULL, np, NULL);
    k_csr_fill_j<<<GRID(cap), TPB, 0, s>>>(g, G->cj2, G->c_off, G->jfill, G->c_idx);
    k_csr_finish<<<NBLK(np), TPB, 0, s>>>(g, np, G->c_off, G->jcount, G->offi2, G->c_idx);
    k_commit_pairs<<<GRID(cap), TPB, 0, s>>>(g, G->ci2, G->cj2, G->c_ft2, G->ci, G->cj, G->c_ft);
    k_commit_particles<<<NBLK(np + 1), TPB, 0, s>>>(g, np, G->offi2, G->offi, G->P + PX, G->x_ref);
    k_rebuild_done<<<1, 1, 0, s>>>(g);
}

/* How one step is enqueued. Outside a graph: {1, 0, 0, ...}. */
typedef struct {
    int kick; /* the step starts with k_kick_drift (a no-op when the previous k_gather fused it, a
                 run-time flag) and k_platen_decide; 0: the previous step's k_finish did the
                 platen control and the decision and the kick and drift are known to be fused */
    int next; /* this step's k_finish does the next step's platen control and decision */
    int cond; /* graph capture: the rebuild chain is the body of a conditional node */
    cudaGraphConditionalHandle h, h_next; /* this step's and the next step's handles (cond) */
} step_ctl;

/* The rebuild chain as the body of a conditional (if) node of the graph being captured on G->st:
 * a graph launch skips its 17 kernels on the steps without a rebuild instead of launching them as
 * no-ops (measured in docs/benchmarks.md). The kernels keep their own g->rebuild checks, which
 * matter outside graphs and after k_check_cap clears the flag. */
static int enqueue_rebuild_if(gpu_impl *G, cudaGraphConditionalHandle h)
{
    cudaStreamCaptureStatus cs;
    cudaGraph_t cg;
    const cudaGraphNode_t *deps;
    size_t nd;
    if (cudaStreamGetCaptureInfo(G->st, &cs, NULL, &cg, &deps, NULL, &nd) != cudaSuccess ||
        cs != cudaStreamCaptureStatusActive)
        return -1;
    cudaGraphNodeParams p = {cudaGraphNodeTypeConditional}; /* the rest zero */
    p.conditional.handle = h;
    p.conditional.type = cudaGraphCondTypeIf;
    p.conditional.size = 1;
    cudaGraphNode_t node;
    if (cudaGraphAddNode(&node, cg, deps, NULL, nd, &p) != cudaSuccess ||
        cudaStreamUpdateCaptureDependencies(G->st, &node, NULL, 1,
                                            cudaStreamSetCaptureDependencies) != cudaSuccess)
        return -1;
    cudaGraph_t body = p.conditional.phGraph_out[0];
    if (cudaStreamBeginCaptureToGraph(G->st2, body, NULL, NULL, 0,
                                      cudaStreamCaptureModeThreadLocal) != cudaSuccess)
        return -1;
    enqueue_rebuild(G, G->st2);
    return cudaStreamEndCapture(G->st2, &body) == cudaSuccess ? 0 : -1;
}

static int enqueue_step(gpu_impl *G, int last, const step_ctl *c)
{
    size_t np = G->np;
    cudaStream_t s = G->st;
    dglob *g = G->g;
    double lim = 0.25 * G->skin * G->skin;
    if (c->kick) {
        k_kick_drift<<<NBLK(np), TPB, 0, s>>>(np, G->dt, G->P, G->f, G->t, G->x_ref, g);
        k_platen_decide<<<1, 1, 0, s>>>(g, G->dt, lim, c->cond, c->h);
    }
    if (c->cond) {
        if (enqueue_rebuild_if(G, c->h))
            return -1;
    } else
        enqueue_rebuild(G, s);
    /* forces */
    if (G->f32)
        enqueue_forces<float>(G, last);
    else
        enqueue_forces<double>(G, last);
    k_finish<<<1, TPB, 0, s>>>(g, G->part_t, G->part_b, NBLK(np), G->H0, G->area, c->next, G->dt,
                               lim, c->cond, c->h_next);
    return 0;
}

template <typename T> static int dalloc(T **p, size_t n, const char *what)
{
    cudaError_t e = cudaMalloc((void **)p, (n ? n : 1) * sizeof(T));
    if (e != cudaSuccess)
        return uhpc_error_set(UHPC_EDEVICE, "CUDA: cannot allocate %zu x %zu bytes for %s: %s", n,
                              sizeof(T), what, cudaGetErrorString(e));
    return 0;
}
template <typename T> static int up(T *d, const T *h, size_t n)
{
    if (!n)
        return 0;
    cudaError_t e = cudaMemcpy(d, h, n * sizeof(T), cudaMemcpyHostToDevice);
    if (e != cudaSuccess)
        return uhpc_error_set(UHPC_EDEVICE, "CUDA upload: %s", cudaGetErrorString(e));
    return 0;
}
template <typename T> static int down(T *h, const T *d, size_t n)
{
    if (!n)
        return 0;
    cudaError_t e = cudaMemcpy(h, d, n * sizeof(T), cudaMemcpyDeviceToHost);
    if (e != cudaSuccess)
        return uhpc_error_set(UHPC_EDEVICE, "CUDA download: %s", cudaGetErrorString(e));
    return 0;
}

/* One field of n components of the particle records (offset off) from / into a host array of
 * n-component records: a strided copy, no staging. */
static int up_rec(gpu_impl *G, int off, const double *h, int n)
{
    if (!G->np)
        return 0;
    cudaError_t e = cudaMemcpy2D(G->P + off, PS * sizeof(double), h, n * sizeof(double),
                                 n * sizeof(double), G->np, cudaMemcpyHostToDevice);
    if (e != cudaSuccess)
        return uhpc_error_set(UHPC_EDEVICE, "CUDA upload: %s", cudaGetErrorString(e));
    return 0;
}
static int down_rec(gpu_impl *G, double *h, int off, int n)
{
    if (!G->np)
        return 0;
    cudaError_t e = cudaMemcpy2D(h, n * sizeof(double), G->P + off, PS * sizeof(double),
                                 n * sizeof(double), G->np, cudaMemcpyDeviceToHost);
    if (e != cudaSuccess)
        return uhpc_error_set(UHPC_EDEVICE, "CUDA download: %s", cudaGetErrorString(e));
    return 0;
}

/* Outputs between the host's double staging and the device array of type OT (G->f32) */
static int dalloc_out(gpu_impl *G, void **p, size_t n, const char *what)
{
    return G->f32 ? dalloc((float **)p, n, what) : dalloc((double **)p, n, what);
}
static int up_outputs(gpu_impl *G, void *d, const double *o, size_t n)
{
    if (!G->f32)
        return up((double *)d, o, n);
    float *h = (float *)malloc((n + 1) * sizeof(float));
    if (!h)
        return uhpc_error_set(UHPC_ENOMEM, "out of memory uploading %zu outputs", n);
    for (size_t k = 0; k < n; k++)
        h[k] = (float)o[k];
    int rc = up((float *)d, h, n);
    free(h);
    return rc;
}
static int down_outputs(gpu_impl *G, double *o, const void *d, size_t n)
{
    if (!G->f32)
        return down(o, (const double *)d, n);
    float *h = (float *)malloc((n + 1) * sizeof(float));
    if (!h)
        return uhpc_error_set(UHPC_ENOMEM, "out of memory downloading %zu outputs", n);
    int rc = down(h, (const float *)d, n);
    for (size_t k = 0; !rc && k < n; k++)
        o[k] = h[k];
    free(h);
    return rc;
}

/* The outputs' device layout, [ti | fi | tj] per bond or contact, from and into the host's three
 * 3-vector arrays. */
static void outputs_pack(double *o, const double *ti, const double *fi, const double *tj, size_t n)
{
    for (size_t q = 0; q < n; q++)
        for (int k = 0; k < 3; k++) {
            o[9 * q + k] = ti[3 * q + k];
            o[9 * q + 3 + k] = fi[3 * q + k];
            o[9 * q + 6 + k] = tj[3 * q + k];
        }
}
static void outputs_unpack(const double *o, double *ti, double *fi, double *tj, size_t n)
{
    for (size_t q = 0; q < n; q++)
        for (int k = 0; k < 3; k++) {
            ti[3 * q + k] = o[9 * q + k];
            fi[3 * q + k] = o[9 * q + 3 + k];
            tj[3 * q + k] = o[9 * q + 6 + k];
        }
}

/* Host records <-> the device layout (BH_*). Runs at init and download only. */
static int upload_bonds(gpu_impl *G, const uhpc_sim *s)
{
    size_t nb = G->nb;
    double *h = (double *)malloc((BH_N * nb + 9 * nb + 1) * sizeof(double)), *o = h + BH_N * nb;
    int32_t *fl = (int32_t *)malloc((4 * nb + 1) * sizeof(int32_t)), *cnt = fl + nb;
    int rc = -1;
    if (!h || !fl) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory uploading %zu bonds", nb);
        goto done;
    }
    for (size_t b = 0; b < nb; b++) {
        const uhpc_bond_state *q = &s->bs[b];
        h[BH_SIG * nb + b] = q->sigma;
        for (int k = 0; k < 3; k++) {
            h[(BH_TAU + k) * nb + b] = q->tau[k];
            h[(BH_MB + k) * nb + b] = q->Mb[k];
        }
        h[BH_MT * nb + b] = q->Mt;
        h[BH_D * nb + b] = q->d;
        h[BH_CAP * nb + b] = q->cap;
        fl[b] = q->flags;
        cnt[b] = q->break_mode;
        cnt[nb + b] = q->n_fat_n;
        cnt[2 * nb + b] = q->n_fat_s;
    }
    /* the kernel never writes a broken bond's outputs again: they must be zero */
    outputs_pack(o, s->bond_ti, s->bond_fi, s->bond_tj, nb);
    for (size_t b = 0; b < nb; b++)
        if (fl[b] & UHPC_BF_BROKEN)
            memset(o + 9 * b, 0, 9 * sizeof(double));
    rc = (up(G->bh, h, BH_N * nb) || up_outputs(G, G->bo, o, 9 * nb) || up(G->bfl, fl, nb) ||
          up(G->bcnt, cnt, 3 * nb))
             ? -1
             : 0;
done:
    free(h);
    free(fl);
    return rc;
}

/* s->x must already hold the downloaded positions (the axis of intact bonds comes from them) */
static int download_bonds(gpu_impl *G, uhpc_sim *s)
{
    size_t nb = G->nb;
    double *h = (double *)malloc((BH_N * nb + 9 * nb + 1) * sizeof(double)), *o = h + BH_N * nb;
    int32_t *fl = (int32_t *)malloc((4 * nb + 1) * sizeof(int32_t)), *cnt = fl + nb;
    int rc = -1;
    if (!h || !fl) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory downloading %zu bonds", nb);
        goto done;
    }
    if (down(h, G->bh, BH_N * nb) || down_outputs(G, o, G->bo, 9 * nb) || down(fl, G->bfl, nb) ||
        down(cnt, G->bcnt, 3 * nb))
        goto done;
    for (size_t b = 0; b < nb; b++) {
        uhpc_bond_state *q = &s->bs[b];
        bh_load(h, nb, b, q);
        q->flags = fl[b];
        q->break_mode = cnt[b];
        q->n_fat_n = cnt[nb + b];
        q->n_fat_s = cnt[2 * nb + b];
        s->bond_e[b] = uhpc_bond_energy(&s->bpar[s->btype[b]], q, s->L_init[b]);
    }
    outputs_unpack(o, s->bond_ti, s->bond_fi, s->bond_tj, nb);
    rc = 0;
done:
    free(h);
    free(fl);
    return rc;
}

static int upload_contact_outputs(gpu_impl *G, const uhpc_sim *s)
{
    size_t nc = s->nc;
    double *o = (double *)malloc((9 * nc + 1) * sizeof(double));
    if (!o)
        return uhpc_error_set(UHPC_ENOMEM, "out of memory uploading %zu contacts", nc);
    outputs_pack(o, s->c_ti, s->c_fi, s->c_tj, nc);
    int rc = up_outputs(G, G->co, o, 9 * nc);
    free(o);
    return rc;
}

static int download_contact_outputs(gpu_impl *G, uhpc_sim *s, size_t nc)
{
    double *o = (double *)malloc((9 * nc + 1) * sizeof(double));
    if (!o)
        return uhpc_error_set(UHPC_ENOMEM, "out of memory downloading %zu contacts", nc);
    int rc = down_outputs(G, o, G->co, 9 * nc);
    if (!rc)
        outputs_unpack(o, s->c_ti, s->c_fi, s->c_tj, nc);
    free(o);
    return rc;
}

static void gpu_free_all(gpu_impl *G)
{
    void *ptrs[] = {G->P,      G->f,      G->t,       G->m,       G->wall_ft,  G->wall_f,
                    G->wall_e, G->x_ref,  G->phase,   G->bi,      G->bj,       G->b_off,
                    G->b_idx,  G->btype,  G->L_init,  G->delta_n, G->delta_s,  G->bh,
                    G->bfl,    G->bcnt,   G->bo,      G->ci,      G->cj,       G->offi,
                    G->c_off,  G->c_idx,  G->c_ft,    G->co,      G->c_e,      G->ci2,
                    G->cj2,    G->offi2,  G->pc,      G->jcount,  G->jfill,    G->tot,
                    G->c_ft2,  G->cid,    G->ccount,  G->cstart,  G->cfill,    G->order,
                    G->part_t, G->part_b, G->part_ke, G->part_ee, G->part_cnt, G->g,
                    G->red,    G->acc};
    for (size_t k = 0; k < sizeof ptrs / sizeof ptrs[0]; k++)
        if (ptrs[k])
            cudaFree(ptrs[k]);
    if (G->h_red)
        cudaFreeHost(G->h_red);
    if (G->h_g)
        cudaFreeHost(G->h_g);
    if (G->graph)
        cudaGraphExecDestroy(G->graph);
    if (G->graph_out)
        cudaGraphExecDestroy(G->graph_out);
    cudaStream_t sts[] = {G->st, G->st2, G->st3};
    for (size_t k = 0; k < sizeof sts / sizeof sts[0]; k++)
        if (sts[k])
            cudaStreamDestroy(sts[k]);
    cudaEvent_t evs[] = {G->ev_fork, G->ev_join};
    for (size_t k = 0; k < sizeof evs / sizeof evs[0]; k++)
        if (evs[k])
            cudaEventDestroy(evs[k]);
}

static int gpu_upload_platen(gpu_impl *G, const uhpc_platen *p)
{
    /* the platen is the first member of dglob */
    cudaError_t e = cudaMemcpy(&G->g->pl, p, sizeof *p, cudaMemcpyHostToDevice);
    if (e != cudaSuccess)
        return uhpc_error_set(UHPC_EDEVICE, "CUDA: platen upload: %s", cudaGetErrorString(e));
    return 0;
}

static int gpu_init_impl(uhpc_backend *b, uhpc_sim *s)
{
    gpu_impl *G = (gpu_impl *)calloc(1, sizeof *G);
    if (!G)
        return uhpc_error_set(UHPC_ENOMEM, "out of memory");
    b->impl = G;
    G->host = s;
    size_t np = s->np, nb = s->nb;
    G->np = np;
    G->nb = nb;
    G->dt = s->dt;
    G->skin = s->skin;
    G->damping = s->damping;
    G->H0 = s->H0;
    G->area = s->area;
    G->f32 = s->out_f32;
    /* contact capacity: generous, the list of a dense packing with a small skin has <= ~14
     * pairs per particle; an overflow is reported, never silently truncated */
    G->cap = 4 * s->nc > 16 * np ? 4 * s->nc : 16 * np + 64;
    size_t cap = G->cap;
    /* fixed cell grid over the initial box with a margin; particles leaving it are clamped into
     * the edge cells (correct, only slower) */
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY},
           rmax = 0;
    for (size_t i = 0; i < np; i++) {
        for (int k = 0; k < 3; k++) {
            lo[k] = fmin(lo[k], s->x[3 * i + k]);
            hi[k] = fmax(hi[k], s->x[3 * i + k]);
        }
        rmax = fmax(rmax, s->R[i]);
    }
    if (!np)
        lo[0] = lo[1] = lo[2] = hi[0] = hi[1] = hi[2] = 0;
    G->cell = 2 * rmax + s->skin;
    if (!(G->cell > 0))
        G->cell = 1;
    for (;;) {
        double tot = 1;
        for (int k = 0; k < 3; k++) {
            double ext = hi[k] - lo[k], m = 0.1 * ext + 2 * G->cell;
            G->lo[k] = lo[k] - m;
            G->n[k] = (int)floor((ext + 2 * m) / G->cell) + 1;
            tot *= G->n[k];
        }
        if (tot <= 8.0 * (double)np + 64)
            break;
        G->cell *= 1.5;
    }
    G->ncell = (size_t)G->n[0] * G->n[1] * G->n[2];
    unsigned nblk = NBLK(np);
    /* settings first, so that a bad one is refused before any stream or array is made */
    const char *bt = getenv("UHPC_GPU_BOND_TPB");
    /* measured (docs/benchmarks.md): at 104-110 registers a thread the register
     * file holds 18 warps of the bond kernels per multiprocessor but only two 8-warp blocks of
     * 256; blocks of 64 keep 18 resident (1.03-1.04x atomic, H200) */
    G->bond_tpb = bt ? atoi(bt) : UHPC_GPU_BOND_TPB_DEFAULT;
    if (G->bond_tpb < 32 || G->bond_tpb > TPB || G->bond_tpb % 32)
        return uhpc_error_set(UHPC_EINVAL,
                              "UHPC_GPU_BOND_TPB=%s: expected a multiple of 32 from "
                              "32 to %d",
                              bt, TPB);
    if (cudaStreamCreateWithFlags(&G->st, cudaStreamNonBlocking) != cudaSuccess ||
        cudaStreamCreateWithFlags(&G->st2, cudaStreamNonBlocking) != cudaSuccess ||
        cudaStreamCreateWithFlags(&G->st3, cudaStreamNonBlocking) != cudaSuccess ||
        cudaEventCreateWithFlags(&G->ev_fork, cudaEventDisableTiming) != cudaSuccess ||
        cudaEventCreateWithFlags(&G->ev_join, cudaEventDisableTiming) != cudaSuccess)
        return uhpc_error_set(UHPC_EDEVICE, "CUDA: cannot create a stream (no usable GPU?)");
    if (dalloc(&G->P, PS * np, "particle records") || dalloc(&G->f, 3 * np, "f") ||
        dalloc(&G->t, 3 * np, "t") || dalloc(&G->m, np, "m") ||
        dalloc(&G->wall_ft, 6 * np, "wall_ft") || dalloc(&G->wall_f, 6 * np, "wall_f") ||
        dalloc(&G->wall_e, np, "wall_e") || dalloc(&G->x_ref, 3 * np, "x_ref") ||
        dalloc(&G->phase, np, "phase") || dalloc(&G->bi, nb, "bi") || dalloc(&G->bj, nb, "bj") ||
        dalloc(&G->b_off, np + 1, "b_off") || dalloc(&G->b_idx, 2 * nb, "b_idx") ||
        dalloc(&G->btype, nb, "btype") || dalloc(&G->L_init, nb, "L_init") ||
        dalloc(&G->delta_n, nb, "delta_n") || dalloc(&G->delta_s, nb, "delta_s") ||
        dalloc(&G->bh, BH_N * nb, "bond states") || dalloc(&G->bfl, nb, "bond flags") ||
        dalloc(&G->bcnt, 3 * nb, "bond counters") ||
        dalloc_out(G, &G->bo, 9 * nb, "bond outputs") || dalloc(&G->ci, cap, "ci") ||
        dalloc(&G->cj, cap, "cj") || dalloc(&G->offi, np + 1, "offi") ||
        dalloc(&G->c_off, np + 1, "c_off") || dalloc(&G->c_idx, 2 * cap, "c_idx") ||
        dalloc(&G->c_ft, 3 * cap, "c_ft") || dalloc_out(G, &G->co, 9 * cap, "contact outputs") ||
        dalloc(&G->c_e, cap, "c_e") || dalloc(&G->ci2, cap, "ci2") || dalloc(&G->cj2, cap, "cj2") ||
        dalloc(&G->offi2, np + 1, "offi2") || dalloc(&G->pc, np + 1, "pc") ||
        dalloc(&G->jcount, np + 1, "jcount") || dalloc(&G->jfill, np + 1, "jfill") ||
        dalloc(&G->tot, np + 1, "tot") || dalloc(&G->c_ft2, 3 * cap, "c_ft2") ||
        dalloc(&G->cid, np, "cid") || dalloc(&G->ccount, G->ncell + 1, "ccount") ||
        dalloc(&G->cstart, G->ncell + 1, "cstart") || dalloc(&G->cfill, G->ncell + 1, "cfill") ||
        dalloc(&G->order, np, "order") || dalloc(&G->part_t, nblk, "part_t") ||
        dalloc(&G->part_b, nblk, "part_b") ||
        dalloc(&G->part_ke, nblk + NBLK(nb) + NBLK(cap), "part") ||
        dalloc(&G->part_ee, nblk + NBLK(nb) + NBLK(cap), "part") ||
        dalloc(&G->part_cnt, 8, "counters") || dalloc(&G->g, 1, "globals") ||
        dalloc(&G->red, 1, "reductions"))
        return -1;
    G->atomic = s->gpu_atomic;
    const char *fu = getenv("UHPC_GPU_FUSE");
    G->fuse = fu ? atoi(fu) != 0 : 1;
    const char *dd = getenv("UHPC_GPU_DEDUP");
    /* measured (docs/benchmarks.md): the key sums paid with six double atomics per end into
     * [f | t] records (1.11x), but not into the component arrays with the bond
     * kernels in blocks of 64 (0.98-0.99x), nor with float vector atomics */
    G->dedup = dd ? atoi(dd) == 1 : 0;
    const char *so = getenv("UHPC_GPU_SOA");
    /* measured (docs/benchmarks.md): 1.05x atomic double, the lanes of a warp
     * that add to particles a few indices apart sharing sectors of a component array */
    G->soa = (so ? atoi(so) != 0 : 1) && !G->f32 ? np : 0;
    const char *ov = getenv("UHPC_GPU_OVERLAP");
    /* measured (docs/benchmarks.md): 1.02x gather and atomic double, 1.01x
     * atomic float; the gather's bits are unchanged (the two branches write disjoint outputs) */
    G->overlap = ov ? atoi(ov) != 0 : 1;
    const char *mb = getenv("UHPC_GPU_BOND_MINB");
    G->bond_minb = mb ? atoi(mb) : UHPC_GPU_BOND_MINB_DEFAULT;
    if (G->atomic) {
        size_t n = (G->f32 ? 8 * sizeof(float) : 6 * sizeof(double)) * (np ? np : 1);
        if (cudaMalloc(&G->acc, n) != cudaSuccess || cudaMemset(G->acc, 0, n) != cudaSuccess)
            return uhpc_error_set(UHPC_EDEVICE,
                                  "CUDA: cannot allocate %zu bytes for the force "
                                  "accumulators",
                                  n);
    }
    if (cudaMallocHost((void **)&G->h_red, sizeof(dred)) != cudaSuccess ||
        cudaMallocHost((void **)&G->h_g, sizeof(dglob)) != cudaSuccess)
        return uhpc_error_set(UHPC_EDEVICE, "CUDA: cannot allocate pinned host memory");
    /* contacts: per-particle start of the i-range in the sorted list */
    int32_t *offi = (int32_t *)calloc(np + 1, sizeof(int32_t));
    if (!offi)
        return uhpc_error_set(UHPC_ENOMEM, "out of memory");
    for (size_t c = 0; c < s->nc; c++)
        offi[s->ci[c] + 1]++;
    for (size_t i = 0; i < np; i++)
        offi[i + 1] += offi[i];
    int rc = up_rec(G, PX, s->x, 3) || up_rec(G, PV, s->v, 3) || up_rec(G, PW, s->w, 3) ||
             up_rec(G, PR, s->R, 1) || up_rec(G, PIM, s->inv_m, 1) || up_rec(G, PII, s->inv_I, 1) ||
             up(G->f, s->f, 3 * np) || up(G->t, s->t, 3 * np) || up(G->m, s->m, np) ||
             up(G->wall_ft, s->wall_ft, 6 * np) || up(G->wall_f, s->wall_f, 6 * np) ||
             up(G->wall_e, s->wall_e, np) || up(G->x_ref, s->x_ref, 3 * np) ||
             up(G->phase, s->phase, np) || up(G->bi, s->bi, nb) || up(G->bj, s->bj, nb) ||
             up(G->b_off, s->b_off, np + 1) || up(G->b_idx, s->b_idx, 2 * nb) ||
             up(G->btype, s->btype, nb) || up(G->L_init, s->L_init, nb) ||
             up(G->delta_n, s->delta_n, nb) || up(G->delta_s, s->delta_s, nb) ||
             upload_bonds(G, s) || upload_contact_outputs(G, s) || up(G->ci, s->ci, s->nc) ||
             up(G->cj, s->cj, s->nc) || up(G->offi, offi, np + 1) ||
             up(G->c_off, s->c_off, np + 1) || up(G->c_idx, s->c_idx, 2 * s->nc) ||
             up(G->c_ft, s->c_ft, 3 * s->nc) || up(G->c_e, s->c_e, s->nc);
    free(offi);
    if (rc)
        return -1;
    dglob hg;
    memset(&hg, 0, sizeof hg);
    hg.pl = s->pl;
    hg.step = s->step;
    hg.n_rebuilds = s->n_rebuilds;
    hg.nc = s->nc;
    if (up(G->g, &hg, 1))
        return -1;
    contact_tab ct;
    memcpy(ct.kn, s->c_kn, sizeof ct.kn);
    memcpy(ct.ks, s->c_ks, sizeof ct.ks);
    memcpy(ct.mu, s->c_mu, sizeof ct.mu);
    memcpy(ct.pE, s->pE, sizeof ct.pE);
    memcpy(ct.pnu, s->pnu, sizeof ct.pnu);
    memcpy(ct.pmu, s->pmu, sizeof ct.pmu);
    ct.wall_cd = s->wall_cd;
    if (cudaMemcpyToSymbol(c_ct, &ct, sizeof ct) != cudaSuccess ||
        cudaMemcpyToSymbol(c_bpar, s->bpar, sizeof s->bpar) != cudaSuccess)
        return uhpc_error_set(UHPC_EDEVICE, "CUDA: cannot set constants");
    /* one CUDA graph of several steps: launch overhead per kernel drops to ~1 us */
    const char *gs = getenv("UHPC_GPU_GRAPH_STEPS");
    G->graph_steps = gs ? atoi(gs) : 20;
    /* conditional graph nodes need a CUDA 12.4 driver; UHPC_GPU_COND=0 keeps the no-op chain */
    int drv = 0;
    const char *cv = getenv("UHPC_GPU_COND");
    G->cond = (cv ? atoi(cv) != 0 : 1) && cudaDriverGetVersion(&drv) == cudaSuccess && drv >= 12040;
    for (int v = 0; G->graph_steps > 0 && v < 2; v++) {
        int n = G->graph_steps, bad = 0;
        cudaGraph_t graph;
        cudaGraphConditionalHandle *h =
            (cudaGraphConditionalHandle *)calloc((size_t)n + 1, sizeof *h);
        if (!h)
            return uhpc_error_set(UHPC_ENOMEM, "out of memory");
        if (cudaStreamBeginCapture(G->st, cudaStreamCaptureModeThreadLocal) != cudaSuccess) {
            free(h);
            return uhpc_error_set(UHPC_EDEVICE, "CUDA: graph capture failed");
        }
        if (G->cond) {
            cudaStreamCaptureStatus cs;
            cudaGraph_t cg;
            bad = cudaStreamGetCaptureInfo(G->st, &cs, NULL, &cg) != cudaSuccess;
            for (int k = 0; !bad && k < n; k++)
                bad = cudaGraphConditionalHandleCreate(&h[k], cg, 0, 0) != cudaSuccess;
        }
        for (int k = 0; !bad && k < n; k++) {
            int last = v && k == n - 1;
            /* the first step of a graph may follow a launch that fused its kick or the start of
             * an advance that did not: k_kick_drift decides at run time; inside the graph each
             * step's kick and drift are fused into the previous k_gather */
            step_ctl c = {k == 0 || !G->fuse, G->fuse && k < n - 1, G->cond, h[k], h[k + 1]};
            bad = enqueue_step(G, last, &c);
        }
        free(h);
        /* the captured graph is destroyed also when the capture or the instantiation failed */
        cudaError_t ec = cudaStreamEndCapture(G->st, &graph);
        int ok = !bad && ec == cudaSuccess &&
                 cudaGraphInstantiate(v ? &G->graph_out : &G->graph, graph, 0) == cudaSuccess;
        if (ec == cudaSuccess)
            cudaGraphDestroy(graph);
        if (!ok)
            return uhpc_error_set(UHPC_EDEVICE, "CUDA: graph capture or instantiation failed");
    }
    cudaError_t e = cudaDeviceSynchronize();
    if (e != cudaSuccess)
        return uhpc_error_set(UHPC_EDEVICE, "CUDA init: %s", cudaGetErrorString(e));
    return 0;
}

static int gpu_init(uhpc_backend *b, uhpc_sim *s)
{
    if (gpu_init_impl(b, s) == 0)
        return 0;
    gpu_impl *G = (gpu_impl *)b->impl;
    if (G) {
        gpu_free_all(G);
        free(G);
    }
    b->impl = NULL;
    return -1;
}

static int gpu_advance(uhpc_backend *b, long long nsteps, uhpc_reductions *r)
{
    gpu_impl *G = (gpu_impl *)b->impl;
    size_t np = G->np, nb = G->nb;
    cudaStream_t s = G->st;
    unsigned nblk = NBLK(np), nbb = NBLK(nb), nbc = NBLK(G->cap);
    k_reset_acc<<<1, 1, 0, s>>>(G->g);
    long long done = 0;
    /* the last step of an advance leaves the outputs current for a download and does not start
     * the next step (graph_out) */
    while (G->graph_steps > 0 && nsteps - done > G->graph_steps) {
        cudaGraphLaunch(G->graph, s);
        done += G->graph_steps;
    }
    if (G->graph_steps > 0 && nsteps - done == G->graph_steps) {
        cudaGraphLaunch(G->graph_out, s);
        done += G->graph_steps;
    }
    step_ctl one = {1, 0, 0, 0, 0};
    for (; done < nsteps; done++)
        enqueue_step(G, done == nsteps - 1, &one);
    /* reductions for the end of the advance */
    cudaMemsetAsync(G->red, 0, sizeof(dred), s);
    cudaMemsetAsync(G->part_cnt, 0, 8 * sizeof(long long), s);
    k_red_particles<<<nblk, TPB, 0, s>>>(np, G->P, G->m, G->wall_e, G->part_ke, G->part_ee);
    k_red_sum<<<1, TPB, 0, s>>>(G->part_ke, nblk, &G->red->ke);
    k_red_sum<<<1, TPB, 0, s>>>(G->part_ee, nblk, &G->red->ee);
    if (nb) {
        k_bond_energy<<<nbb, TPB, 0, s>>>(nb, G->bh, G->bfl, G->btype, G->L_init, NULL, G->part_ee);
        k_red_sum<<<1, TPB, 0, s>>>(G->part_ee, nbb, &G->red->ee);
        k_red_bonds<<<nbb, TPB, 0, s>>>(nb, G->bfl, G->bcnt, G->btype,
                                        (unsigned long long *)G->part_cnt);
    }
    k_red_energy<<<nbc, TPB, 0, s>>>(G->c_e, &G->g->nc, 0, G->part_ee);
    k_red_sum<<<1, TPB, 0, s>>>(G->part_ee, nbc, &G->red->ee);
    cudaMemcpyAsync(G->h_red, G->red, sizeof(dred), cudaMemcpyDeviceToHost, s);
    cudaMemcpyAsync(G->h_g, G->g, sizeof(dglob), cudaMemcpyDeviceToHost, s);
    long long cnt[8];
    cudaMemcpyAsync(cnt, G->part_cnt, sizeof cnt, cudaMemcpyDeviceToHost, s);
    cudaError_t e = cudaStreamSynchronize(s);
    if (e != cudaSuccess)
        return uhpc_error_set(UHPC_EDEVICE, "CUDA advance: %s", cudaGetErrorString(e));
    const dglob *g = G->h_g;
    if (g->overflow)
        return uhpc_error_set(UHPC_EINTERNAL,
                              "GPU contact list overflow (%llu pairs, capacity %zu); the specimen "
                              "has broken up far beyond what the run can follow",
                              g->nc_new, G->cap);
    memset(r, 0, sizeof *r);
    r->step = g->step;
    r->time = (double)g->step * G->dt;
    r->F_top = g->pl.F_top;
    r->F_bot = g->pl.F_bot;
    r->z_top = g->pl.z_top;
    r->z_bot = g->pl.z_bot;
    r->strain = (G->H0 - (g->pl.z_top - g->pl.z_bot)) / G->H0;
    r->stress = g->pl.F_top / G->area;
    r->ke = G->h_red->ke;
    r->ee = G->h_red->ee;
    r->strain_min = g->strain_min;
    r->strain_max = g->strain_max;
    r->stress_min = g->stress_min;
    r->stress_max = g->stress_max;
    r->imbalance_max = g->imb_max;
    r->work = g->work;
    for (int k = 0; k < UHPC_NBONDTYPES; k++)
        r->broken[k] = cnt[k];
    r->fatigue_n = cnt[3];
    r->fatigue_s = cnt[4];
    r->fatigue_events = cnt[3] + cnt[4];
    r->rebuilds = g->n_rebuilds;
    /* keep the host's view of the platen current for the protocol driver */
    G->host->pl = g->pl;
    G->host->step = g->step;
    if (!isfinite(r->ke) || !isfinite(r->F_top))
        return uhpc_error_set(UHPC_EINTERNAL,
                              "the run became unstable at step %lld (non-finite energy or force): "
                              "reduce dt or the platen speed",
                              g->step);
    return 0;
}

static int gpu_download(uhpc_backend *b, uhpc_sim *s)
{
    gpu_impl *G = (gpu_impl *)b->impl;
    size_t np = G->np;
    dglob hg;
    if (down(&hg, G->g, 1))
        return -1;
    size_t nc = (size_t)hg.nc;
    if (nc > s->nc_cap || !s->ci) {
        size_t cap = nc + 16;
#define RE(field, n, type)                                                                         \
    do {                                                                                           \
        void *p_ = realloc(s->field, (n) * sizeof(type));                                          \
        if (!p_)                                                                                   \
            return uhpc_error_set(UHPC_ENOMEM, "out of memory downloading contacts");              \
        s->field = (type *)p_;                                                                     \
    } while (0)
        RE(ci, cap, int32_t);
        RE(cj, cap, int32_t);
        RE(c_ft, 3 * cap, double);
        RE(c_fi, 3 * cap, double);
        RE(c_ti, 3 * cap, double);
        RE(c_tj, 3 * cap, double);
        RE(c_e, cap, double);
        s->nc_cap = cap;
    }
    {
        void *p1 = realloc(s->c_idx, (2 * nc + 1) * sizeof(int32_t));
        if (!p1)
            return uhpc_error_set(UHPC_ENOMEM, "out of memory downloading contacts");
        s->c_idx = (int32_t *)p1;
    }
#undef RE
    s->nc = nc;
    if (down_rec(G, s->x, PX, 3) || down_rec(G, s->v, PV, 3) || down_rec(G, s->w, PW, 3) ||
        down(s->f, G->f, 3 * np) || down(s->t, G->t, 3 * np) ||
        down(s->wall_ft, G->wall_ft, 6 * np) || down(s->wall_f, G->wall_f, 6 * np) ||
        down(s->wall_e, G->wall_e, np) || down(s->x_ref, G->x_ref, 3 * np) ||
        download_bonds(G, s) || down(s->ci, G->ci, nc) || down(s->cj, G->cj, nc) ||
        down(s->c_off, G->c_off, np + 1) || down(s->c_idx, G->c_idx, 2 * nc) ||
        down(s->c_ft, G->c_ft, 3 * nc) || download_contact_outputs(G, s, nc) ||
        down(s->c_e, G->c_e, nc))
        return -1;
    s->pl = hg.pl;
    s->step = hg.step;
    s->n_rebuilds = hg.n_rebuilds;
    return 0;
}

static int gpu_get_platen(uhpc_backend *b, uhpc_platen *p)
{
    gpu_impl *G = (gpu_impl *)b->impl;
    cudaError_t e = cudaMemcpy(p, &G->g->pl, sizeof *p, cudaMemcpyDeviceToHost);
    if (e != cudaSuccess)
        return uhpc_error_set(UHPC_EDEVICE, "CUDA: platen download: %s", cudaGetErrorString(e));
    return 0;
}

static int gpu_set_platen(uhpc_backend *b, const uhpc_platen *p)
{
    gpu_impl *G = (gpu_impl *)b->impl;
    G->host->pl = *p;
    return gpu_upload_platen(G, p);
}

static void gpu_destroy(uhpc_backend *b)
{
    gpu_impl *G = (gpu_impl *)b->impl;
    if (G) {
        gpu_free_all(G);
        free(G);
    }
    b->impl = NULL;
}

/* Creates the CUDA context (cudaFree(0) is the idiom), which takes most of a second on an H100;
 * uhpc_run calls it on a thread while the host reads and checks the scene. */
extern "C" void uhpc_gpu_prewarm(void)
{
    int n = 0;
    if (cudaGetDeviceCount(&n) == cudaSuccess && n > 0)
        cudaFree(0);
}

extern "C" int uhpc_gpu_available(void)
{
    int n = 0;
    if (cudaGetDeviceCount(&n) != cudaSuccess)
        return 0;
    return n > 0;
}

extern "C" int uhpc_backend_gpu(uhpc_backend *b)
{
    memset(b, 0, sizeof *b);
    if (!uhpc_gpu_available())
        return uhpc_error_set(UHPC_EINVAL,
                              "--device gpu: no CUDA device is available on this machine");
    b->name = "gpu";
    b->init = gpu_init;
    b->advance = gpu_advance;
    b->download = gpu_download;
    b->get_platen = gpu_get_platen;
    b->set_platen = gpu_set_platen;
    b->destroy = gpu_destroy;
    return 0;
}

/* Device-to-device copy bandwidth (bytes read + written per second), the floor reference of the
 * benchmark; -1 on error. */
extern "C" double uhpc_gpu_copy_bandwidth(size_t bytes, int reps)
{
    void *a = NULL, *b = NULL;
    if (cudaMalloc(&a, bytes) != cudaSuccess || cudaMalloc(&b, bytes) != cudaSuccess) {
        cudaFree(a);
        return -1;
    }
    cudaMemset(a, 1, bytes);
    cudaMemcpy(b, a, bytes, cudaMemcpyDeviceToDevice);
    cudaEvent_t e0, e1;
    cudaEventCreate(&e0);
    cudaEventCreate(&e1);
    cudaEventRecord(e0);
    for (int k = 0; k < reps; k++)
        cudaMemcpy(b, a, bytes, cudaMemcpyDeviceToDevice);
    cudaEventRecord(e1);
    cudaEventSynchronize(e1);
    float ms = 0;
    cudaEventElapsedTime(&ms, e0, e1);
    cudaFree(a);
    cudaFree(b);
    cudaEventDestroy(e0);
    cudaEventDestroy(e1);
    return 2.0 * (double)bytes * reps / (ms * 1e-3);
}

extern "C" const char *uhpc_gpu_name(void)
{
    static cudaDeviceProp p;
    if (cudaGetDeviceProperties(&p, 0) != cudaSuccess)
        return "unknown";
    return p.name;
}
