/* L2 atomic throughput with the bond list's own address pattern. The atomic
 * force accumulation (gpu_forces = "atomic") measured L2-bound at paper scale: Nsight Compute
 * put k_bonds_acc at 76 % of L2 throughput and 38 % of DRAM (docs/benchmarks.md). This times
 * only the accumulation part of that kernel (one thread per bond of a scene, 3-vector force and
 * torque to both ends, no law) in the ways it could be done, in one run:
 *   none        the loads and the values, no atomics (the floor of this kernel)
 *   seg only    none + the i-end warp sums (seg_sum), no atomics
 *   f64 noseg   6 double atomics per end, no warp sums (the plain scatter)
 *   f64         i ends summed per warp segment (seg_sum), 6 double atomics per j end (the
 *               solver's atomic variant without UHPC_GPU_DEDUP)
 *   f64 dedup   the j ends summed per key in the warp first (key_sum), then 6 double atomics
 *   f64 soa     f64 dedup into six component arrays (acc_add_soa) instead of [f | t] records
 *   u64 fixed   as f64, but 64-bit integer atomics of fixed-point values
 *   f32 vec     as f64 with float4 + float2 atomics (gpu_outputs = "float")
 *   f32 dedup   f32 vec with key_sum on the j ends
 * Usage: bench_atomics --scene SCENE.h5 [--reps N] */
extern "C" {
#include "uhpc/core.h"
#include "uhpc/scene.h"
}
#include "../solver/cuda/warp_sums.cuh"

#include <cuda_runtime.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { NONE, SEG, F64_NOSEG, F64, F64_DEDUP, F64_SOA, U64, F32, F32_DEDUP, NVAR };
static const char *names[NVAR] = {"none",    "seg only",  "f64 noseg", "f64",      "f64 dedup",
                                  "f64 soa", "u64 fixed", "f32 vec",   "f32 dedup"};

__device__ __forceinline__ unsigned long long fx(double v)
{
    return (unsigned long long)__double2ll_rn(v * 0x1p40);
}
__device__ __forceinline__ void add6u(unsigned long long *a, int32_t p, uhpc_v3 f, uhpc_v3 t)
{
    unsigned long long *q = a + 6 * (size_t)p;
    atomicAdd(q, fx(f.x)), atomicAdd(q + 1, fx(f.y)), atomicAdd(q + 2, fx(f.z));
    atomicAdd(q + 3, fx(t.x)), atomicAdd(q + 4, fx(t.y)), atomicAdd(q + 5, fx(t.z));
}
template <int V>
__global__ void k_acc(size_t nb, size_t np, const int32_t *bi, const int32_t *bj, const double *x,
                      void *acc, int *sink)
{
    size_t b = blockIdx.x * (size_t)blockDim.x + threadIdx.x;
    int32_t i = -1, j = -1;
    uhpc_v3 f = v3_zero(), ti = v3_zero(), tj = v3_zero();
    if (b < nb) {
        i = bi[b], j = bj[b];
        /* values that depend on both ends' data, like a law's */
        uhpc_v3 d = v3_sub(v3_load(x + 3 * j), v3_load(x + 3 * i));
        f = v3_scale(d, 1e3);
        ti = v3_make(d.y, d.z, d.x);
        tj = v3_make(d.z, d.x, d.y);
    }
    if (V == NONE) {
        if (b < nb && f.x == 1.2345e300)
            *sink = 1;
        return;
    }
    if (V == F64_NOSEG) {
        if (i >= 0) {
            acc_add((double *)acc, i, f, ti);
            acc_add((double *)acc, j, v3_scale(f, -1.0), tj);
        }
        return;
    }
    uhpc_v3 fs = f, ts = ti;
    int head = seg_sum(i, &fs, &ts);
    if (V == SEG) {
        if (head && i >= 0 && fs.x == 1.2345e300 && ts.y == 1.0)
            *sink = 1;
        return;
    }
    uhpc_v3 fj = v3_scale(f, -1.0), tjs = tj;
    int jl = 1;
    if (V == F64_DEDUP || V == F64_SOA || V == F32_DEDUP)
        jl = key_sum(j, &fj, &tjs);
    if (V == F64 || V == F64_DEDUP) {
        if (head && i >= 0)
            acc_add((double *)acc, i, fs, ts);
        if (jl && j >= 0)
            acc_add((double *)acc, j, fj, tjs);
    } else if (V == F64_SOA) {
        if (head && i >= 0)
            acc_add_soa((double *)acc, np, i, fs, ts);
        if (jl && j >= 0)
            acc_add_soa((double *)acc, np, j, fj, tjs);
    } else if (V == U64) {
        if (head && i >= 0)
            add6u((unsigned long long *)acc, i, fs, ts);
        if (j >= 0)
            add6u((unsigned long long *)acc, j, fj, tjs);
    } else {
        if (head && i >= 0)
            acc_add((float *)acc, i, fs, ts);
        if (jl && j >= 0)
            acc_add((float *)acc, j, fj, tjs);
    }
}

template <int V>
static float time_one(size_t nb, size_t np, const int32_t *bi, const int32_t *bj, const double *x,
                      void *acc, int *sink, int reps)
{
    unsigned nblk = (unsigned)((nb + 255) / 256);
    k_acc<V><<<nblk, 256>>>(nb, np, bi, bj, x, acc, sink);
    cudaEvent_t e0, e1;
    cudaEventCreate(&e0);
    cudaEventCreate(&e1);
    cudaEventRecord(e0);
    for (int r = 0; r < reps; r++)
        k_acc<V><<<nblk, 256>>>(nb, np, bi, bj, x, acc, sink);
    cudaEventRecord(e1);
    cudaEventSynchronize(e1);
    float ms = 0;
    cudaEventElapsedTime(&ms, e0, e1);
    cudaEventDestroy(e0);
    cudaEventDestroy(e1);
    return 1e3f * ms / reps; /* us per pass */
}

int main(int argc, char **argv)
{
    const char *scene = NULL;
    int reps = 50;
    for (int a = 1; a < argc; a++) {
        if (!strcmp(argv[a], "--scene") && a + 1 < argc)
            scene = argv[++a];
        else if (!strcmp(argv[a], "--reps") && a + 1 < argc)
            reps = atoi(argv[++a]);
        else {
            fprintf(stderr, "bench_atomics: unknown or incomplete option '%s'\n", argv[a]);
            return 2;
        }
    }
    uhpc_scene sc;
    if (!scene || uhpc_scene_read(&sc, scene)) {
        fprintf(stderr, "bench_atomics: %s\n", scene ? uhpc_error_message() : "--scene needed");
        return 2;
    }
    size_t np = sc.np, nb = sc.nb;
    int32_t *bi, *bj;
    double *x;
    void *acc;
    int *sink;
    if (cudaMalloc(&bi, nb * 4) || cudaMalloc(&bj, nb * 4) || cudaMalloc(&x, 24 * np) ||
        cudaMalloc(&acc, 48 * np) || cudaMalloc(&sink, 4)) {
        fprintf(stderr, "bench_atomics: cannot allocate device memory\n");
        return 1;
    }
    cudaMemcpy(bi, sc.bi, nb * 4, cudaMemcpyHostToDevice);
    cudaMemcpy(bj, sc.bj, nb * 4, cudaMemcpyHostToDevice);
    cudaMemcpy(x, sc.pos, 24 * np, cudaMemcpyHostToDevice);
    cudaMemset(acc, 0, 48 * np);
    float t[NVAR];
    t[NONE] = time_one<NONE>(nb, np, bi, bj, x, acc, sink, reps);
    t[SEG] = time_one<SEG>(nb, np, bi, bj, x, acc, sink, reps);
    t[F64_NOSEG] = time_one<F64_NOSEG>(nb, np, bi, bj, x, acc, sink, reps);
    t[F64] = time_one<F64>(nb, np, bi, bj, x, acc, sink, reps);
    t[F64_DEDUP] = time_one<F64_DEDUP>(nb, np, bi, bj, x, acc, sink, reps);
    t[F64_SOA] = time_one<F64_SOA>(nb, np, bi, bj, x, acc, sink, reps);
    t[U64] = time_one<U64>(nb, np, bi, bj, x, acc, sink, reps);
    t[F32] = time_one<F32>(nb, np, bi, bj, x, acc, sink, reps);
    t[F32_DEDUP] = time_one<F32_DEDUP>(nb, np, bi, bj, x, acc, sink, reps);
    cudaError_t e = cudaDeviceSynchronize();
    if (e != cudaSuccess) {
        fprintf(stderr, "bench_atomics: %s\n", cudaGetErrorString(e));
        return 1;
    }
    printf("bench_atomics: %zu particles, %zu bonds, %d passes each\n", np, nb, reps);
    printf("  %-12s %12s %12s\n", "variant", "us per pass", "vs f64");
    for (int v = 0; v < NVAR; v++)
        printf("  %-12s %12.1f %12.2f\n", names[v], t[v], t[v] / t[F64]);
    uhpc_scene_free(&sc);
    return 0;
}
