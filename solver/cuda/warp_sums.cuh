/* The atomic force accumulation of gpu_backend.cu (gpu_forces = "atomic"), shared with
 * bench/bench_atomics.cu, which times it: the per-particle accumulator atomics, and warp-level
 * sums of per-lane 3-vector pairs by key, so that lanes whose values go to the same particle are
 * summed in registers first and one set of atomics per particle and warp reaches L2 instead of
 * one per lane. */
#ifndef UHPC_CUDA_WARP_SUMS_CUH
#define UHPC_CUDA_WARP_SUMS_CUH

extern "C" {
#include "../laws/vec3.h"
}
#include <stdint.h>

__device__ __forceinline__ uhpc_v3 v3_shfl(uhpc_v3 a, int src)
{
    const unsigned all = 0xffffffffu;
    return v3_make(__shfl_sync(all, a.x, src), __shfl_sync(all, a.y, src),
                   __shfl_sync(all, a.z, src));
}

/* Accumulator of particle i: double [f | t] (48 B), or float [fx fy fz tx | ty tz - -] (32 B,
 * two vector atomics: sm_90 has float4 and float2 atomicAdd on global memory) */
__device__ __forceinline__ void acc_add(double *a, int32_t i, uhpc_v3 f, uhpc_v3 t)
{
    double *p = a + 6 * (size_t)i;
    atomicAdd(p, f.x), atomicAdd(p + 1, f.y), atomicAdd(p + 2, f.z);
    atomicAdd(p + 3, t.x), atomicAdd(p + 4, t.y), atomicAdd(p + 5, t.z);
}
/* The same with each component in an array of its own (component k of particle i at
 * a[k n + i]): lanes that add to particles a few indices apart then share 32-byte sectors */
__device__ __forceinline__ void acc_add_soa(double *a, size_t n, int32_t i, uhpc_v3 f, uhpc_v3 t)
{
    double *p = a + (size_t)i;
    atomicAdd(p, f.x), atomicAdd(p + n, f.y), atomicAdd(p + 2 * n, f.z);
    atomicAdd(p + 3 * n, t.x), atomicAdd(p + 4 * n, t.y), atomicAdd(p + 5 * n, t.z);
}
__device__ __forceinline__ void acc_add(float *a, int32_t i, uhpc_v3 f, uhpc_v3 t)
{
    float4 *p = (float4 *)(a + 8 * (size_t)i);
    atomicAdd(p, make_float4((float)f.x, (float)f.y, (float)f.z, (float)t.x));
    atomicAdd((float2 *)(p + 1), make_float2((float)t.y, (float)t.z));
}
/* Suffix sums of (a, b) over the lanes of this warp that share this lane's key, for keys that
 * are contiguous in lane order: log2(32) shuffle steps, after which the first lane of each run
 * holds the run's sum. Returns 1 on that lane. Every lane of the warp must call it. */
__device__ __forceinline__ int seg_sum(int32_t key, uhpc_v3 *a, uhpc_v3 *b)
{
    const unsigned all = 0xffffffffu;
    unsigned lane = threadIdx.x & 31;
    for (int o = 1; o < 32; o <<= 1) {
        int32_t ko = __shfl_down_sync(all, key, o);
        uhpc_v3 ao = v3_make(__shfl_down_sync(all, a->x, o), __shfl_down_sync(all, a->y, o),
                             __shfl_down_sync(all, a->z, o));
        uhpc_v3 bo = v3_make(__shfl_down_sync(all, b->x, o), __shfl_down_sync(all, b->y, o),
                             __shfl_down_sync(all, b->z, o));
        if (lane + o < 32 && ko == key) {
            *a = v3_add(*a, ao);
            *b = v3_add(*b, bo);
        }
    }
    int32_t kp = __shfl_up_sync(all, key, 1);
    return lane == 0 || kp != key;
}

/* The same for keys in any order (the j ends of bonds sorted by i): __match_any_sync finds the
 * lanes of each key and its lowest lane adds the others' values in lane order. Returns 1 on that
 * lane. Every lane of the warp must call it. */
__device__ __forceinline__ int key_sum(int32_t key, uhpc_v3 *a, uhpc_v3 *b)
{
    const unsigned all = 0xffffffffu;
    unsigned lane = threadIdx.x & 31, grp = __match_any_sync(all, key);
    unsigned leader = __ffs(grp) - 1, others = lane == leader ? grp & ~(1u << lane) : 0;
    int n = __popc(others), nmax = __reduce_max_sync(all, (unsigned)n);
    for (int k = 0; k < nmax; k++) {
        int src = others ? __ffs(others) - 1 : lane;
        others &= others - 1;
        uhpc_v3 ao = v3_shfl(*a, src), bo = v3_shfl(*b, src);
        if (k < n) {
            *a = v3_add(*a, ao);
            *b = v3_add(*b, bo);
        }
    }
    return lane == leader;
}

#endif
