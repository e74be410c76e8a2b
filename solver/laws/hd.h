/* Host/device qualifier for the physics laws: every function in solver/laws/ is compiled both by
 * the C compiler for the CPU loop and by nvcc for the CUDA kernels, so the laws are written once
 * (HOOMD-blue evaluator style). Rules for these headers: no malloc, no globals, no libc beyond
 * math.h, plain structs of doubles. */
#ifndef UHPC_LAWS_HD_H
#define UHPC_LAWS_HD_H

#if defined(__CUDACC__)
#define UHPC_HD static inline __host__ __device__
#else
#define UHPC_HD static inline
#endif

#define UHPC_PI 3.14159265358979323846

#endif
