/* CUDA versions of the two heavy imaging steps (issue: GPU imaging), behind the same library
 * calls as the CPU code (uhpc_nlm, uhpc_bandpass dispatch here for --device gpu|auto).
 *
 * NLM: one thread per pixel; the pixel's (2s+1)^2 - 1 search offsets are visited directly and
 * each patch distance is summed over the same box as the CPU path (FIJI: the 2n x 2n box
 * x-n+1 .. x+n; IPOL: the (2n+1)^2 box), from a shared-memory tile of the reflect-padded image.
 * The weight formulas, the centre weight (largest weight found) and the final normalisation are
 * the CPU's; only the summation order of the distances differs (the CPU uses running box sums),
 * so results agree to float rounding, far inside one grey level. Images larger than the GPU
 * memory budget are processed in horizontal bands with a halo of s + n rows: each output pixel
 * depends only on its neighbourhood, so banding gives identical results.
 *
 * Band-pass: cuFFT single-precision R2C/C2R with the CPU's mirrored padding, separable filter
 * and untouched DC term. */
extern "C" {
#include "uhpc/core.h"
#include "uhpc/imaging.h"
}

#include <cuda_runtime.h>
#include <cufft.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define BX 32
#define BY 8

__device__ __forceinline__ long d_reflect(long i, long n)
{
    long p = 2 * n;
    i %= p;
    if (i < 0)
        i += p;
    return i < n ? i : p - 1 - i;
}

/* padded band: rows y0 - R .. y0 + bh + R of the image, columns -R .. W + R, reflected */
__global__ void k_pad(const float *img, long W, long H, long y0, int R, int bh, float *P, long pw)
{
    long i = blockIdx.x * (long)blockDim.x + threadIdx.x;
    long j = blockIdx.y * (long)blockDim.y + threadIdx.y;
    if (i >= pw || j >= bh + 2 * R)
        return;
    long sy = d_reflect(y0 - R + j, H), sx = d_reflect(i - R, W);
    P[j * pw + i] = img[sy * W + sx];
}

typedef struct {
    int n, s, R, bs, k0, ipol;
    float h2, c, inv;
} nlm_k;

__device__ __forceinline__ float nlm_weight(float D, const nlm_k &c)
{
    float d = D - c.c;
    d = d > 0 ? d : 0;
    if (c.ipol)
        return expf(-d * c.inv);
    /* FIJI keeps integer weights round(1000 w); the factor 1000 cancels in the mean */
    return (float)(int)(1000.0f * c.h2 / (c.h2 + d) + 0.5f);
}

__global__ void k_nlm(const float *P, long pw, long W, int bh, nlm_k c, float *out)
{
    extern __shared__ float T[];
    const int R = c.R, tw = BX + 2 * R, th = BY + 2 * R;
    const long x0 = (long)blockIdx.x * BX, yb0 = (long)blockIdx.y * BY;
    /* cooperative load of the tile (padded coordinates start at (x0, yb0)) */
    for (int q = threadIdx.y * BX + threadIdx.x; q < tw * th; q += BX * BY) {
        int ty = q / tw, tx = q % tw;
        long gx = x0 + tx, gy = yb0 + ty;
        T[q] = (gx < pw && gy < bh + 2 * R) ? P[gy * pw + gx] : 0.0f;
    }
    __syncthreads();
    long x = x0 + threadIdx.x, y = yb0 + threadIdx.y;
    if (x >= W || y >= bh)
        return;
    const int cx = threadIdx.x + R, cy = threadIdx.y + R;
    float acc = 0, wsum = 0, wmax = 0;
    for (int dy = -c.s; dy <= c.s; dy++)
        for (int dx = -c.s; dx <= c.s; dx++) {
            if (dx == 0 && dy == 0)
                continue;
            float D = 0;
            for (int ky = 0; ky < c.bs; ky++) {
                const float *a = T + (cy + c.k0 + ky) * tw + cx + c.k0;
                const float *b = a + dy * tw + dx;
                for (int kx = 0; kx < c.bs; kx++) {
                    float t = a[kx] - b[kx];
                    D += t * t;
                }
            }
            float w = nlm_weight(D, c);
            acc += w * T[(cy + dy) * tw + cx + dx];
            wsum += w;
            wmax = w > wmax ? w : wmax;
        }
    float v = T[cy * tw + cx];
    float tot = wsum + wmax;
    out[y * W + x] = tot > 1e-30f ? (acc + wmax * v) / tot : v;
}

static int cuda_fail(const char *what, cudaError_t e)
{
    return uhpc_error_set(UHPC_EDEVICE, "CUDA %s: %s", what, cudaGetErrorString(e));
}

extern "C" int uhpc_imaging_gpu_available(void)
{
    int n = 0;
    return cudaGetDeviceCount(&n) == cudaSuccess && n > 0;
}

/* GPU memory budget for the imaging kernels (bytes): UHPC_GPU_MEM_BUDGET or 80 % of free. */
static size_t gpu_budget(void)
{
    const char *e = getenv("UHPC_GPU_MEM_BUDGET");
    if (e)
        return (size_t)strtod(e, NULL);
    size_t fr = 0, tot = 0;
    if (cudaMemGetInfo(&fr, &tot) != cudaSuccess)
        return 0;
    return (size_t)(0.8 * (double)fr);
}

/* p: resolved parameters (patch/search radius, h set). */
extern "C" int uhpc_nlm_gpu(const uhpc_image *in, uhpc_image *out, const uhpc_nlm_params *p)
{
    nlm_k c;
    c.n = p->patch_radius;
    c.s = p->search_radius;
    c.R = c.n + c.s;
    int N = (2 * c.n + 1) * (2 * c.n + 1);
    if (p->mode == UHPC_NLM_FIJI) {
        c.bs = 2 * c.n;
        c.k0 = -c.n + 1;
    } else {
        c.bs = 2 * c.n + 1;
        c.k0 = -c.n;
    }
    c.h2 = (float)(p->h * p->h);
    const double se = p->sigma * p->smoothing;
    c.c = (float)(2.0 * se * se * N);
    c.inv = (float)(1.0 / (p->h * p->h * N));
    c.ipol = p->mode == UHPC_NLM_IPOL;
    const long W = (long)in->width, H = (long)in->height, R = c.R, pw = W + 2 * R;
    size_t shmem = sizeof(float) * (BX + 2 * R) * (BY + 2 * R);
    if (shmem > 96 * 1024)
        return uhpc_error_set(UHPC_ERANGE, "GPU NLM: patch+search radius %ld too large for the "
                                           "shared-memory tile; use --device cpu",
                              R);
    if (shmem > 48 * 1024)
        cudaFuncSetAttribute(k_nlm, cudaFuncAttributeMaxDynamicSharedMemorySize, (int)shmem);
    /* band height from the budget: input image + padded band + output band */
    size_t budget = gpu_budget();
    size_t img_bytes = sizeof(float) * (size_t)W * H;
    if (budget <= img_bytes + sizeof(float) * (size_t)pw * (2 * R + 64) * 2)
        return uhpc_error_set(UHPC_ETOOBIG, "GPU NLM: %zu x %zu image does not fit the GPU memory "
                                            "budget (%zu bytes)",
                              in->width, in->height, budget);
    long bh = (long)((budget - img_bytes) / (sizeof(float) * (size_t)(pw + W))) - 2 * R;
    if (bh > H)
        bh = H;
    bh = bh / BY * BY;
    if (bh < BY)
        bh = BY;
    float *d_img = NULL, *d_P = NULL, *d_out = NULL;
    cudaError_t e;
    if ((e = cudaMalloc(&d_img, img_bytes)) != cudaSuccess ||
        (e = cudaMalloc(&d_P, sizeof(float) * pw * (bh + 2 * R))) != cudaSuccess ||
        (e = cudaMalloc(&d_out, sizeof(float) * W * bh)) != cudaSuccess) {
        cudaFree(d_img);
        cudaFree(d_P);
        return cuda_fail("allocation for NLM", e);
    }
    int rc = 0;
    if ((e = cudaMemcpy(d_img, in->data, img_bytes, cudaMemcpyHostToDevice)) != cudaSuccess) {
        rc = cuda_fail("upload", e);
        goto done;
    }
    for (long y0 = 0; y0 < H; y0 += bh) {
        int h = (int)(H - y0 < bh ? H - y0 : bh);
        dim3 pb(32, 8), pg((unsigned)((pw + 31) / 32), (unsigned)((h + 2 * R + 7) / 8));
        k_pad<<<pg, pb>>>(d_img, W, H, y0, (int)R, h, d_P, pw);
        dim3 g((unsigned)((W + BX - 1) / BX), (unsigned)((h + BY - 1) / BY));
        k_nlm<<<g, dim3(BX, BY), shmem>>>(d_P, pw, W, h, c, d_out);
        if ((e = cudaGetLastError()) != cudaSuccess ||
            (e = cudaMemcpy(out->data + (size_t)y0 * W, d_out, sizeof(float) * W * h,
                            cudaMemcpyDeviceToHost)) != cudaSuccess) {
            rc = cuda_fail("NLM kernel", e);
            goto done;
        }
    }
done:
    cudaFree(d_img);
    cudaFree(d_P);
    cudaFree(d_out);
    return rc;
}

/* ---- band-pass ---- */

__global__ void k_tile_mirror(const float *img, long W, long H, long N, long ox, long oy,
                              float *buf)
{
    long i = blockIdx.x * (long)blockDim.x + threadIdx.x;
    long j = blockIdx.y * (long)blockDim.y + threadIdx.y;
    if (i >= N || j >= N)
        return;
    buf[j * N + i] = img[d_reflect(j - oy, H) * W + d_reflect(i - ox, W)];
}

__global__ void k_filter(cufftComplex *F, long N, long NC, const float *gl, const float *gs,
                         float norm)
{
    long kx = blockIdx.x * (long)blockDim.x + threadIdx.x;
    long ky = blockIdx.y * (long)blockDim.y + threadIdx.y;
    if (kx >= NC || ky >= N)
        return;
    float f = (1.0f - gl[ky] * gl[kx]) * gs[ky] * gs[kx];
    if (kx == 0 && ky == 0)
        f = 1.0f; /* ImageJ leaves the mean untouched */
    cufftComplex v = F[ky * NC + kx];
    v.x *= f * norm;
    v.y *= f * norm;
    F[ky * NC + kx] = v;
}

__global__ void k_crop(const float *buf, long N, long W, long H, long ox, long oy, float *out)
{
    long i = blockIdx.x * (long)blockDim.x + threadIdx.x;
    long j = blockIdx.y * (long)blockDim.y + threadIdx.y;
    if (i >= W || j >= H)
        return;
    out[j * W + i] = buf[(j + oy) * N + i + ox];
}

extern "C" int uhpc_bandpass_gpu(const uhpc_image *in, uhpc_image *out,
                                 const uhpc_bandpass_params *p)
{
    const long W = (long)in->width, H = (long)in->height;
    const long N = (long)uhpc_bandpass_pad_size(in->width, in->height), NC = N / 2 + 1;
    size_t need = sizeof(float) * (size_t)N * N + sizeof(cufftComplex) * (size_t)N * NC +
                  2 * sizeof(float) * (size_t)W * H;
    if (need > gpu_budget())
        return uhpc_error_set(UHPC_ETOOBIG,
                              "GPU band-pass: the %ld x %ld FFT needs %.2f GiB, more than the GPU "
                              "memory budget; use --device cpu",
                              N, N, need / 1073741824.0);
    float *d_img = NULL, *d_buf = NULL, *d_g = NULL;
    cufftComplex *d_F = NULL;
    cufftHandle fwd = 0, inv = 0;
    int have_fwd = 0, have_inv = 0, rc = 0;
    cudaError_t e;
    float *g = (float *)malloc(sizeof(float) * 2 * N);
    if (!g)
        return uhpc_error_set(UHPC_ENOMEM, "band-pass: out of memory");
    const double sl = pow(2.0 * p->filter_large / (double)N, 2),
                 ss = pow(2.0 * p->filter_small / (double)N, 2);
    for (long k = 0; k < N; k++) {
        double f = (double)(k <= N / 2 ? k : N - k);
        g[k] = (float)exp(-f * f * sl);
        g[N + k] = (float)exp(-f * f * ss);
    }
    const long ox = lround((double)(N - W) / 2.0), oy = lround((double)(N - H) / 2.0);
    dim3 b(32, 8);
    if ((e = cudaMalloc(&d_img, sizeof(float) * W * H)) != cudaSuccess ||
        (e = cudaMalloc(&d_buf, sizeof(float) * N * N)) != cudaSuccess ||
        (e = cudaMalloc(&d_F, sizeof(cufftComplex) * N * NC)) != cudaSuccess ||
        (e = cudaMalloc(&d_g, sizeof(float) * 2 * N)) != cudaSuccess) {
        rc = cuda_fail("allocation for the band-pass", e);
        goto done;
    }
    if (cufftPlan2d(&fwd, (int)N, (int)N, CUFFT_R2C) != CUFFT_SUCCESS) {
        rc = uhpc_error_set(UHPC_EDEVICE, "cuFFT: cannot plan a %ld x %ld transform", N, N);
        goto done;
    }
    have_fwd = 1;
    if (cufftPlan2d(&inv, (int)N, (int)N, CUFFT_C2R) != CUFFT_SUCCESS) {
        rc = uhpc_error_set(UHPC_EDEVICE, "cuFFT: cannot plan a %ld x %ld transform", N, N);
        goto done;
    }
    have_inv = 1;
    cudaMemcpy(d_img, in->data, sizeof(float) * W * H, cudaMemcpyHostToDevice);
    cudaMemcpy(d_g, g, sizeof(float) * 2 * N, cudaMemcpyHostToDevice);
    k_tile_mirror<<<dim3((unsigned)((N + 31) / 32), (unsigned)((N + 7) / 8)), b>>>(d_img, W, H, N,
                                                                                  ox, oy, d_buf);
    if (cufftExecR2C(fwd, d_buf, d_F) != CUFFT_SUCCESS) {
        rc = uhpc_error_set(UHPC_EDEVICE, "cuFFT forward transform failed");
        goto done;
    }
    k_filter<<<dim3((unsigned)((NC + 31) / 32), (unsigned)((N + 7) / 8)), b>>>(
        d_F, N, NC, d_g, d_g + N, 1.0f / ((float)N * (float)N));
    if (cufftExecC2R(inv, d_F, d_buf) != CUFFT_SUCCESS) {
        rc = uhpc_error_set(UHPC_EDEVICE, "cuFFT inverse transform failed");
        goto done;
    }
    if (out != in) {
        if (uhpc_image_alloc(out, in->width, in->height, in->bits)) {
            rc = -1;
            goto done;
        }
        out->pixel_size_um = in->pixel_size_um;
    }
    k_crop<<<dim3((unsigned)((W + 31) / 32), (unsigned)((H + 7) / 8)), b>>>(d_buf, N, W, H, ox, oy,
                                                                           d_img);
    if ((e = cudaMemcpy(out->data, d_img, sizeof(float) * W * H, cudaMemcpyDeviceToHost)) !=
        cudaSuccess)
        rc = cuda_fail("band-pass download", e);
done:
    if (have_fwd)
        cufftDestroy(fwd);
    if (have_inv)
        cufftDestroy(inv);
    cudaFree(d_img);
    cudaFree(d_buf);
    cudaFree(d_F);
    cudaFree(d_g);
    free(g);
    return rc;
}
