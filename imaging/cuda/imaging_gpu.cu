/* CUDA versions of the segmentation steps, behind the same library calls as the CPU
 * code (uhpc_nlm, uhpc_bandpass dispatch here for --device gpu|auto), plus the device-resident
 * pipeline of gpu_private.h that keeps the image on the GPU from NLM to particle analysis.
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
 * and untouched DC term. Plans and FFT buffers are cached per size (made early by
 * uhpc_imaging_gpu_warmup, in a thread that overlaps the TIFF read).
 *
 * Quantize: the CPU's float and double operations one for one (explicit __fsub_rn / __dmul_rn /
 * __dadd_rn, so nvcc cannot fuse them), the same 2^20-bin percentile histogram and the same
 * range code (uhpc_quantize_range_from_hist): identical grey levels for identical input.
 *
 * Particle analysis: 8-connected components by union-find label equivalence (Playne & Hawick,
 * IEEE TPDS 29 (2018) 1217): every pixel starts as its own set, each pixel merges with its W, NW,
 * N and NE neighbours of equal label, always linking the larger root under the smaller (atomicMin),
 * so a component's root is its smallest pixel index, i.e. its first pixel in raster order. An
 * exclusive scan (CUB) over the root flags numbers the components in that order, which is the
 * CPU's numbering; per-component sums (area, sum of x and y as exact 64-bit integers, bounding
 * box) use atomics flushed once per run of equal labels within a row segment. */
extern "C" {
#include "uhpc/core.h"
#include "uhpc/imaging.h"
#include "../gpu_private.h"
}

#include <cub/cub.cuh>
#include <cuda_runtime.h>
#include <cufft.h>
#include <math.h>
#include <pthread.h>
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

/* ---- context warm-up, device availability, cached cuFFT plans ---- */
static pthread_t warm_thread;
static int warm_running, gpu_avail = -1;
static double warm_seconds;
static size_t warm_w, warm_h;

typedef struct {
    long N;
    cufftHandle fwd, inv;
    float *buf;
    cufftComplex *F;
} fft_cache;
static fft_cache fc;
static pthread_mutex_t fc_mutex = PTHREAD_MUTEX_INITIALIZER;

static void fft_cache_drop(void)
{
    if (fc.N) {
        cufftDestroy(fc.fwd);
        cufftDestroy(fc.inv);
        cudaFree(fc.buf);
        cudaFree(fc.F);
    }
    memset(&fc, 0, sizeof fc);
}

/* plans and buffers for an N x N transform; call with fc_mutex held */
static int fft_cache_get(long N)
{
    if (fc.N == N)
        return 0;
    fft_cache_drop();
    const long NC = N / 2 + 1;
    cudaError_t e;
    if ((e = cudaMalloc(&fc.buf, sizeof(float) * N * N)) != cudaSuccess ||
        (e = cudaMalloc(&fc.F, sizeof(cufftComplex) * N * NC)) != cudaSuccess) {
        cudaFree(fc.buf);
        memset(&fc, 0, sizeof fc);
        return cuda_fail("allocation for the band-pass FFT", e);
    }
    if (cufftPlan2d(&fc.fwd, (int)N, (int)N, CUFFT_R2C) != CUFFT_SUCCESS) {
        cudaFree(fc.buf);
        cudaFree(fc.F);
        memset(&fc, 0, sizeof fc);
        return uhpc_error_set(UHPC_EDEVICE, "cuFFT: cannot plan a %ld x %ld transform", N, N);
    }
    if (cufftPlan2d(&fc.inv, (int)N, (int)N, CUFFT_C2R) != CUFFT_SUCCESS) {
        cufftDestroy(fc.fwd);
        cudaFree(fc.buf);
        cudaFree(fc.F);
        memset(&fc, 0, sizeof fc);
        return uhpc_error_set(UHPC_EDEVICE, "cuFFT: cannot plan a %ld x %ld transform", N, N);
    }
    fc.N = N;
    return 0;
}

static void *warm_main(void *arg)
{
    (void)arg;
    double t = uhpc_now();
    int n = 0;
    gpu_avail = cudaGetDeviceCount(&n) == cudaSuccess && n > 0;
    if (gpu_avail && cudaFree(0) == cudaSuccess && warm_w && warm_h) {
        /* plans, buffers and one execution: the first launch loads cuFFT's kernels */
        long N = (long)uhpc_bandpass_pad_size(warm_w, warm_h);
        pthread_mutex_lock(&fc_mutex);
        if (fft_cache_get(N) == 0) {
            cudaMemset(fc.buf, 0, sizeof(float) * N * N);
            cufftExecR2C(fc.fwd, fc.buf, fc.F);
            cufftExecC2R(fc.inv, fc.F, fc.buf);
            cudaDeviceSynchronize();
        }
        uhpc_error_clear(); /* a failure here shows again, with its message, where it matters */
        pthread_mutex_unlock(&fc_mutex);
    }
    cudaGetLastError();
    warm_seconds = uhpc_now() - t;
    return NULL;
}

extern "C" void uhpc_imaging_gpu_warmup(size_t width, size_t height)
{
    if (warm_running)
        return;
    warm_w = width;
    warm_h = height;
    warm_running = pthread_create(&warm_thread, NULL, warm_main, NULL) == 0;
}

extern "C" double uhpc_imaging_gpu_warmup_wait(void)
{
    if (!warm_running)
        return 0;
    pthread_join(warm_thread, NULL);
    warm_running = 0;
    return warm_seconds;
}

extern "C" int uhpc_imaging_gpu_available(void)
{
    uhpc_imaging_gpu_warmup_wait();
    if (gpu_avail < 0) {
        int n = 0;
        gpu_avail = cudaGetDeviceCount(&n) == cudaSuccess && n > 0;
    }
    return gpu_avail;
}

/* GPU memory left for the imaging kernels (bytes) once `used` bytes are allocated:
 * UHPC_GPU_MEM_BUDGET (a total, for tests and shared GPUs) less used, or 80 % of free memory. */
static size_t gpu_budget_after(size_t used)
{
    const char *e = getenv("UHPC_GPU_MEM_BUDGET");
    if (e) {
        double b = strtod(e, NULL);
        return b > (double)used ? (size_t)(b - (double)used) : 0;
    }
    size_t fr = 0, tot = 0;
    if (cudaMemGetInfo(&fr, &tot) != cudaSuccess)
        return 0;
    return (size_t)(0.8 * (double)fr);
}

/* ---- NLM ---- */
static void nlm_setup(const uhpc_nlm_params *p, nlm_k *c)
{
    c->n = p->patch_radius;
    c->s = p->search_radius;
    c->R = c->n + c->s;
    int N = (2 * c->n + 1) * (2 * c->n + 1);
    if (p->mode == UHPC_NLM_FIJI) {
        c->bs = 2 * c->n;
        c->k0 = -c->n + 1;
    } else {
        c->bs = 2 * c->n + 1;
        c->k0 = -c->n;
    }
    c->h2 = (float)(p->h * p->h);
    const double se = p->sigma * p->smoothing;
    c->c = (float)(2.0 * se * se * N);
    c->inv = (float)(1.0 / (p->h * p->h * N));
    c->ipol = p->mode == UHPC_NLM_IPOL;
}

/* NLM of the device image d_img (W x H) in bands; each band goes to d_out (a full W x H device
 * image) when given, else it is downloaded into host_out. */
static int nlm_core(const float *d_img, long W, long H, const uhpc_nlm_params *p, float *d_out,
                    float *host_out, size_t used)
{
    nlm_k c;
    nlm_setup(p, &c);
    const long R = c.R, pw = W + 2 * R;
    size_t shmem = sizeof(float) * (BX + 2 * R) * (BY + 2 * R);
    if (shmem > 96 * 1024)
        return uhpc_error_set(UHPC_ERANGE,
                              "GPU NLM: patch+search radius %ld too large for the "
                              "shared-memory tile; use --device cpu",
                              R);
    if (shmem > 48 * 1024)
        cudaFuncSetAttribute(k_nlm, cudaFuncAttributeMaxDynamicSharedMemorySize, (int)shmem);
    /* band height from the budget (the input image and a full output are already allocated) */
    size_t budget = gpu_budget_after(used);
    size_t per_row = sizeof(float) * (size_t)(pw + (d_out ? 0 : W));
    if (budget <= per_row * (2 * R + 64))
        return uhpc_error_set(UHPC_ETOOBIG,
                              "GPU NLM: %ld x %ld image does not fit the GPU memory "
                              "budget (%zu bytes)",
                              W, H, budget);
    long bh = (long)(budget / per_row) - 2 * R;
    if (bh > H)
        bh = H;
    bh = bh / BY * BY;
    if (bh < BY)
        bh = BY;
    float *d_P = NULL, *d_band = NULL;
    cudaError_t e;
    if ((e = cudaMalloc(&d_P, sizeof(float) * pw * (bh + 2 * R))) != cudaSuccess ||
        (!d_out && (e = cudaMalloc(&d_band, sizeof(float) * W * bh)) != cudaSuccess)) {
        cudaFree(d_P);
        return cuda_fail("allocation for NLM", e);
    }
    int rc = 0;
    for (long y0 = 0; y0 < H && !rc; y0 += bh) {
        int h = (int)(H - y0 < bh ? H - y0 : bh);
        float *o = d_out ? d_out + (size_t)y0 * W : d_band;
        dim3 pb(32, 8), pg((unsigned)((pw + 31) / 32), (unsigned)((h + 2 * R + 7) / 8));
        k_pad<<<pg, pb>>>(d_img, W, H, y0, (int)R, h, d_P, pw);
        dim3 g((unsigned)((W + BX - 1) / BX), (unsigned)((h + BY - 1) / BY));
        k_nlm<<<g, dim3(BX, BY), shmem>>>(d_P, pw, W, h, c, o);
        if ((e = cudaGetLastError()) != cudaSuccess)
            rc = cuda_fail("NLM kernel", e);
        else if (!d_out && (e = cudaMemcpy(host_out + (size_t)y0 * W, d_band, sizeof(float) * W * h,
                                           cudaMemcpyDeviceToHost)) != cudaSuccess)
            rc = cuda_fail("NLM download", e);
    }
    if (!rc && (e = cudaDeviceSynchronize()) != cudaSuccess)
        rc = cuda_fail("NLM kernel", e);
    cudaFree(d_P);
    cudaFree(d_band);
    return rc;
}

/* p: resolved parameters (patch/search radius, h set). */
extern "C" int uhpc_nlm_gpu(const uhpc_image *in, uhpc_image *out, const uhpc_nlm_params *p)
{
    uhpc_imaging_gpu_warmup_wait();
    const long W = (long)in->width, H = (long)in->height;
    size_t img_bytes = sizeof(float) * (size_t)W * H;
    float *d_img = NULL;
    cudaError_t e;
    if ((e = cudaMalloc(&d_img, img_bytes)) != cudaSuccess)
        return cuda_fail("allocation for NLM", e);
    int rc = 0;
    if ((e = cudaMemcpy(d_img, in->data, img_bytes, cudaMemcpyHostToDevice)) != cudaSuccess)
        rc = cuda_fail("upload", e);
    else
        rc = nlm_core(d_img, W, H, p, NULL, out->data, img_bytes);
    cudaFree(d_img);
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

/* band-pass of the device image d_in into d_out (may alias) with the cached plans */
static int bandpass_core(const float *d_in, float *d_out, long W, long H,
                         const uhpc_bandpass_params *p)
{
    const long N = (long)uhpc_bandpass_pad_size((size_t)W, (size_t)H), NC = N / 2 + 1;
    float *g = (float *)malloc(sizeof(float) * 2 * N), *d_g = NULL;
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
    int rc = 0;
    cudaError_t e;
    pthread_mutex_lock(&fc_mutex);
    if (fc.N != N) {
        size_t need = sizeof(float) * (size_t)N * N + sizeof(cufftComplex) * (size_t)N * NC;
        if (need > gpu_budget_after(0)) {
            rc = uhpc_error_set(UHPC_ETOOBIG,
                                "GPU band-pass: the %ld x %ld FFT needs %.2f GiB, more than the "
                                "GPU memory budget",
                                N, N, need / 1073741824.0);
            goto done;
        }
    }
    if (fft_cache_get(N)) {
        rc = -1;
        goto done;
    }
    if ((e = cudaMalloc(&d_g, sizeof(float) * 2 * N)) != cudaSuccess ||
        (e = cudaMemcpy(d_g, g, sizeof(float) * 2 * N, cudaMemcpyHostToDevice)) != cudaSuccess) {
        rc = cuda_fail("band-pass filter upload", e);
        goto done;
    }
    k_tile_mirror<<<dim3((unsigned)((N + 31) / 32), (unsigned)((N + 7) / 8)), b>>>(d_in, W, H, N,
                                                                                   ox, oy, fc.buf);
    if (cufftExecR2C(fc.fwd, fc.buf, fc.F) != CUFFT_SUCCESS) {
        rc = uhpc_error_set(UHPC_EDEVICE, "cuFFT forward transform failed");
        goto done;
    }
    k_filter<<<dim3((unsigned)((NC + 31) / 32), (unsigned)((N + 7) / 8)), b>>>(
        fc.F, N, NC, d_g, d_g + N, 1.0f / ((float)N * (float)N));
    if (cufftExecC2R(fc.inv, fc.F, fc.buf) != CUFFT_SUCCESS) {
        rc = uhpc_error_set(UHPC_EDEVICE, "cuFFT inverse transform failed");
        goto done;
    }
    k_crop<<<dim3((unsigned)((W + 31) / 32), (unsigned)((H + 7) / 8)), b>>>(fc.buf, N, W, H, ox, oy,
                                                                            d_out);
    if ((e = cudaDeviceSynchronize()) != cudaSuccess || (e = cudaGetLastError()) != cudaSuccess)
        rc = cuda_fail("band-pass kernels", e);
done:
    pthread_mutex_unlock(&fc_mutex);
    cudaFree(d_g);
    free(g);
    return rc;
}

extern "C" int uhpc_bandpass_gpu(const uhpc_image *in, uhpc_image *out,
                                 const uhpc_bandpass_params *p)
{
    uhpc_imaging_gpu_warmup_wait();
    const long W = (long)in->width, H = (long)in->height;
    const size_t bytes = sizeof(float) * (size_t)W * H;
    float *d_img = NULL;
    cudaError_t e;
    if ((e = cudaMalloc(&d_img, bytes)) != cudaSuccess)
        return cuda_fail("allocation for the band-pass", e);
    int rc = 0;
    if ((e = cudaMemcpy(d_img, in->data, bytes, cudaMemcpyHostToDevice)) != cudaSuccess)
        rc = cuda_fail("band-pass upload", e);
    if (!rc)
        rc = bandpass_core(d_img, d_img, W, H, p);
    if (!rc && out != in) {
        if (uhpc_image_alloc(out, in->width, in->height, in->bits))
            rc = -1;
        else
            out->pixel_size_um = in->pixel_size_um;
    }
    if (!rc && (e = cudaMemcpy(out->data, d_img, bytes, cudaMemcpyDeviceToHost)) != cudaSuccess)
        rc = cuda_fail("band-pass download", e);
    cudaFree(d_img);
    return rc;
}

/* ---- quantize ---- */
__global__ void k_hist_range(const float *v, size_t n, float mn, double scale,
                             unsigned long long *h)
{
    for (size_t i = blockIdx.x * (size_t)blockDim.x + threadIdx.x; i < n;
         i += (size_t)gridDim.x * blockDim.x) {
        /* CPU: (size_t)((v - mn) * scale) with a float difference, a double product */
        float d = __fsub_rn(v[i], mn);
        atomicAdd(h + (size_t)__dmul_rn((double)d, scale), 1ULL);
    }
}

__global__ void k_quantize(const float *v, size_t n, double off, double f, double maxv, uint16_t *q)
{
    for (size_t i = blockIdx.x * (size_t)blockDim.x + threadIdx.x; i < n;
         i += (size_t)gridDim.x * blockDim.x) {
        double x = floor(__dadd_rn(__dmul_rn(__dsub_rn((double)v[i], off), f), 0.5));
        q[i] = (uint16_t)(x < 0 ? 0 : x > maxv ? maxv : x);
    }
}

/* grey-level histogram: shared-memory bins for 8 bit, global atomics for 16 bit */
__global__ void k_hist_grey(const uint16_t *q, size_t n, unsigned long long *h, int nbins)
{
    __shared__ unsigned int sh[256];
    const int small = nbins <= 256;
    if (small)
        for (int k = threadIdx.x; k < 256; k += blockDim.x)
            sh[k] = 0;
    __syncthreads();
    for (size_t i = blockIdx.x * (size_t)blockDim.x + threadIdx.x; i < n;
         i += (size_t)gridDim.x * blockDim.x) {
        if (small)
            atomicAdd(sh + (q[i] & 255), 1u);
        else
            atomicAdd(h + q[i], 1ULL);
    }
    __syncthreads();
    if (small)
        for (int k = threadIdx.x; k < 256; k += blockDim.x)
            if (sh[k])
                atomicAdd(h + k, (unsigned long long)sh[k]);
}

static unsigned grid_for(size_t n)
{
    size_t g = (n + 255) / 256;
    return (unsigned)(g > 65536 ? 65536 : g < 1 ? 1 : g);
}

/* uhpc_quantize of the device image d_in (n values) into d_q */
static int quantize_core(const float *d_in, size_t W, size_t H, uint16_t *d_q, int bits,
                         int autoscale, double sat_pct, double *lo_out, double *hi_out)
{
    const size_t n = W * H;
    const double maxv = bits == 16 ? 65535.0 : 255.0;
    double lo = 0, hi = maxv;
    cudaError_t e;
    int rc = 0;
    void *tmp = NULL;
    float *d_mm = NULL;
    unsigned long long *d_h = NULL;
    uint64_t *h = NULL;
    if (autoscale) {
        if (!(sat_pct >= 0) || sat_pct >= 100)
            return uhpc_error_set(UHPC_ERANGE, "saturation %g %%: must be in [0, 100)", sat_pct);
        if (n <= UHPC_QUANT_SORT_MAX) {
            /* exact ranks by sorting, as the CPU: small images go through the CPU code */
            uhpc_image im;
            memset(&im, 0, sizeof im);
            uint16_t *q = (uint16_t *)malloc(sizeof(uint16_t) * n);
            if (!q || uhpc_image_alloc(&im, W, H, bits)) {
                free(q);
                return uhpc_error_set(UHPC_ENOMEM, "out of memory in autoscale");
            }
            if ((e = cudaMemcpy(im.data, d_in, sizeof(float) * n, cudaMemcpyDeviceToHost)) !=
                cudaSuccess)
                rc = cuda_fail("quantize download", e);
            else if (uhpc_quantize(&im, q, bits, autoscale, sat_pct, lo_out, hi_out))
                rc = -1;
            else if ((e = cudaMemcpy(d_q, q, sizeof(uint16_t) * n, cudaMemcpyHostToDevice)) !=
                     cudaSuccess)
                rc = cuda_fail("quantize upload", e);
            free(q);
            uhpc_image_free(&im);
            return rc;
        }
        size_t tb = 0, tb2 = 0;
        cub::DeviceReduce::Min(NULL, tb, d_in, (float *)NULL, (long long)n);
        cub::DeviceReduce::Max(NULL, tb2, d_in, (float *)NULL, (long long)n);
        tb = tb > tb2 ? tb : tb2;
        float mm[2];
        if ((e = cudaMalloc(&tmp, tb)) != cudaSuccess ||
            (e = cudaMalloc(&d_mm, 2 * sizeof(float))) != cudaSuccess) {
            rc = cuda_fail("allocation for quantize", e);
            goto done;
        }
        cub::DeviceReduce::Min(tmp, tb, d_in, d_mm, (long long)n);
        cub::DeviceReduce::Max(tmp, tb, d_in, d_mm + 1, (long long)n);
        if ((e = cudaMemcpy(mm, d_mm, sizeof mm, cudaMemcpyDeviceToHost)) != cudaSuccess) {
            rc = cuda_fail("quantize min/max", e);
            goto done;
        }
        const float mn = mm[0], mx = mm[1];
        lo = mn;
        hi = mx;
        if (mx > mn && sat_pct > 0) {
            const size_t NB = UHPC_QUANT_NB;
            double scale = (NB - 1) / (double)(mx - mn);
            h = (uint64_t *)malloc(sizeof(uint64_t) * NB);
            if (!h) {
                rc = uhpc_error_set(UHPC_ENOMEM, "out of memory in autoscale");
                goto done;
            }
            if ((e = cudaMalloc(&d_h, sizeof(unsigned long long) * NB)) != cudaSuccess ||
                (e = cudaMemset(d_h, 0, sizeof(unsigned long long) * NB)) != cudaSuccess) {
                rc = cuda_fail("allocation for the autoscale histogram", e);
                goto done;
            }
            k_hist_range<<<grid_for(n), 256>>>(d_in, n, mn, scale, d_h);
            if ((e = cudaMemcpy(h, d_h, sizeof(uint64_t) * NB, cudaMemcpyDeviceToHost)) !=
                cudaSuccess) {
                rc = cuda_fail("autoscale histogram", e);
                goto done;
            }
            uhpc_quantize_range_from_hist(h, n, sat_pct, mn, scale, &lo, &hi);
        }
        if (!(hi > lo))
            hi = lo + 1;
    }
    if (lo_out)
        *lo_out = lo;
    if (hi_out)
        *hi_out = hi;
    {
        const double f = autoscale ? maxv / (hi - lo) : 1.0, off = autoscale ? lo : 0.0;
        k_quantize<<<grid_for(n), 256>>>(d_in, n, off, f, maxv, d_q);
        if ((e = cudaDeviceSynchronize()) != cudaSuccess || (e = cudaGetLastError()) != cudaSuccess)
            rc = cuda_fail("quantize kernel", e);
    }
done:
    cudaFree(tmp);
    cudaFree(d_mm);
    cudaFree(d_h);
    free(h);
    return rc;
}

extern "C" int uhpc_quantize_gpu(const uhpc_image *in, uint16_t *q, int bits, int autoscale,
                                 double sat_pct, double *lo, double *hi)
{
    uhpc_imaging_gpu_warmup_wait();
    const size_t n = in->width * in->height;
    float *d_in = NULL;
    uint16_t *d_q = NULL;
    cudaError_t e;
    int rc = 0;
    if ((e = cudaMalloc(&d_in, sizeof(float) * n)) != cudaSuccess ||
        (e = cudaMalloc(&d_q, sizeof(uint16_t) * n)) != cudaSuccess)
        rc = cuda_fail("allocation for quantize", e);
    else if ((e = cudaMemcpy(d_in, in->data, sizeof(float) * n, cudaMemcpyHostToDevice)) !=
             cudaSuccess)
        rc = cuda_fail("quantize upload", e);
    if (!rc)
        rc = quantize_core(d_in, in->width, in->height, d_q, bits, autoscale, sat_pct, lo, hi);
    if (!rc &&
        (e = cudaMemcpy(q, d_q, sizeof(uint16_t) * n, cudaMemcpyDeviceToHost)) != cudaSuccess)
        rc = cuda_fail("quantize download", e);
    cudaFree(d_in);
    cudaFree(d_q);
    return rc;
}

/* ---- connected components ---- */
__device__ __forceinline__ uint32_t uf_find(const uint32_t *L, uint32_t a)
{
    uint32_t p = __ldcg(L + a); /* L2, not a possibly stale L1 line */
    while (p != a) {
        a = p;
        p = __ldcg(L + a);
    }
    return a;
}

/* link the larger root under the smaller; atomicMin returns the true parent, so a root that
 * another thread changed meanwhile is detected and the merge retried from there */
__device__ void uf_merge(uint32_t *L, uint32_t a, uint32_t b)
{
    for (;;) {
        a = uf_find(L, a);
        b = uf_find(L, b);
        if (a == b)
            return;
        if (a < b) {
            uint32_t old = atomicMin(L + b, a);
            if (old == b)
                return;
            b = old;
        } else {
            uint32_t old = atomicMin(L + a, b);
            if (old == a)
                return;
            a = old;
        }
    }
}

__global__ void k_cc_init(uint32_t *L, size_t n)
{
    for (size_t i = blockIdx.x * (size_t)blockDim.x + threadIdx.x; i < n;
         i += (size_t)gridDim.x * blockDim.x)
        L[i] = (uint32_t)i;
}

__global__ void k_cc_merge(const uint8_t *lab, long W, long H, uint32_t *L)
{
    long x = blockIdx.x * (long)blockDim.x + threadIdx.x;
    long y = blockIdx.y * (long)blockDim.y + threadIdx.y;
    if (x >= W || y >= H)
        return;
    size_t i = (size_t)y * W + x;
    uint8_t v = lab[i];
    if (x > 0 && lab[i - 1] == v)
        uf_merge(L, (uint32_t)i, (uint32_t)(i - 1));
    if (y > 0) {
        size_t u = i - W;
        if (x > 0 && lab[u - 1] == v)
            uf_merge(L, (uint32_t)i, (uint32_t)(u - 1));
        if (lab[u] == v)
            uf_merge(L, (uint32_t)i, (uint32_t)u);
        if (x + 1 < W && lab[u + 1] == v)
            uf_merge(L, (uint32_t)i, (uint32_t)(u + 1));
    }
}

/* root of every pixel, and the root flags for the scan */
__global__ void k_cc_flatten(uint32_t *L, size_t n, uint32_t *flag)
{
    for (size_t i = blockIdx.x * (size_t)blockDim.x + threadIdx.x; i < n;
         i += (size_t)gridDim.x * blockDim.x) {
        uint32_t r = uf_find(L, (uint32_t)i);
        L[i] = r;
        flag[i] = r == (uint32_t)i;
    }
}

/* component index per pixel (idx = exclusive scan of the flags) and each component's phase */
__global__ void k_cc_number(uint32_t *L, size_t n, const uint32_t *idx, const uint8_t *lab,
                            uint8_t *phase)
{
    for (size_t i = blockIdx.x * (size_t)blockDim.x + threadIdx.x; i < n;
         i += (size_t)gridDim.x * blockDim.x) {
        uint32_t r = L[i];
        if (r == (uint32_t)i)
            phase[idx[i]] = lab[i];
        L[i] = idx[r];
    }
}

typedef struct {
    unsigned long long *area, *sx, *sy;
    uint32_t *x0, *y0, *x1, *y1;
    uint8_t *phase;
} cc_stats;

#define SEG 64
__device__ void cc_flush(const cc_stats &s, uint32_t c, unsigned long long cnt,
                         unsigned long long sx, uint32_t xa, uint32_t xb, uint32_t y)
{
    atomicAdd(s.area + c, cnt);
    atomicAdd(s.sx + c, sx);
    atomicAdd(s.sy + c, cnt * y);
    atomicMin(s.x0 + c, xa);
    atomicMax(s.x1 + c, xb);
    atomicMin(s.y0 + c, y);
    atomicMax(s.y1 + c, y);
}

/* per-component sums: one thread per SEG pixels of a row, one flush per run of a component */
__global__ void k_cc_stats(const uint32_t *C, long W, long H, cc_stats s)
{
    long nseg = (W + SEG - 1) / SEG;
    long t = blockIdx.x * (long)blockDim.x + threadIdx.x;
    if (t >= nseg * H)
        return;
    long y = t / nseg, xs = (t % nseg) * SEG, xe = xs + SEG < W ? xs + SEG : W;
    const uint32_t *row = C + (size_t)y * W;
    uint32_t cur = row[xs], xa = (uint32_t)xs;
    unsigned long long cnt = 0, sx = 0;
    for (long x = xs; x < xe; x++) {
        uint32_t c = row[x];
        if (c != cur) {
            cc_flush(s, cur, cnt, sx, xa, (uint32_t)x - 1, (uint32_t)y);
            cur = c;
            cnt = 0;
            sx = 0;
            xa = (uint32_t)x;
        }
        cnt++;
        sx += (unsigned long long)x;
    }
    cc_flush(s, cur, cnt, sx, xa, (uint32_t)xe - 1, (uint32_t)y);
}

/* particle filter of segment.c on the device: pixels of a dropped component become matrix;
 * count[0..3] the final pixels per phase, count[4] the dropped pixels */
__global__ void k_cc_drop(const uint32_t *C, uint8_t *lab, size_t n, const uint8_t *drop,
                          unsigned long long *count)
{
    __shared__ unsigned int sc[5];
    if (threadIdx.x < 5)
        sc[threadIdx.x] = 0;
    __syncthreads();
    unsigned int loc[5] = {0, 0, 0, 0, 0};
    for (size_t i = blockIdx.x * (size_t)blockDim.x + threadIdx.x; i < n;
         i += (size_t)gridDim.x * blockDim.x) {
        uint8_t v = lab[i];
        if (drop[C[i]]) {
            v = UHPC_SEG_MATRIX;
            lab[i] = v;
            loc[4]++;
        }
        loc[v & 3]++;
    }
    for (int k = 0; k < 5; k++)
        if (loc[k])
            atomicAdd(sc + k, loc[k]);
    __syncthreads();
    if (threadIdx.x < 5 && sc[threadIdx.x])
        atomicAdd(count + threadIdx.x, (unsigned long long)sc[threadIdx.x]);
}

__global__ void k_cc_dropflag(const cc_stats s, size_t nc, double min_px, uint8_t *drop)
{
    for (size_t c = blockIdx.x * (size_t)blockDim.x + threadIdx.x; c < nc;
         c += (size_t)gridDim.x * blockDim.x)
        drop[c] = s.phase[c] != UHPC_SEG_MATRIX && (double)s.area[c] < min_px;
}

typedef struct {
    uint32_t *L; /* component index per pixel */
    size_t nc;
    cc_stats s;
    void *mem; /* the stats arrays */
} cc_result;

static void cc_free(cc_result *r)
{
    cudaFree(r->L);
    cudaFree(r->mem);
    memset(r, 0, sizeof *r);
}

/* components of the device labels d_lab (W x H) with their sums */
static int cc_core(const uint8_t *d_lab, long W, long H, cc_result *r)
{
    memset(r, 0, sizeof *r);
    const size_t n = (size_t)W * H;
    if ((double)W * H >= 4294967295.0)
        return uhpc_error_set(UHPC_ETOOBIG, "particle analysis: %ld x %ld pixels exceeds 2^32", W,
                              H);
    uint32_t *flag = NULL, *idx = NULL;
    void *tmp = NULL;
    size_t tb = 0;
    cudaError_t e;
    int rc = 0;
    if ((e = cudaMalloc(&r->L, sizeof(uint32_t) * n)) != cudaSuccess ||
        (e = cudaMalloc(&flag, sizeof(uint32_t) * n)) != cudaSuccess ||
        (e = cudaMalloc(&idx, sizeof(uint32_t) * n)) != cudaSuccess) {
        rc = cuda_fail("allocation for particle analysis", e);
        goto done;
    }
    k_cc_init<<<grid_for(n), 256>>>(r->L, n);
    k_cc_merge<<<dim3((unsigned)((W + 31) / 32), (unsigned)((H + 7) / 8)), dim3(32, 8)>>>(d_lab, W,
                                                                                          H, r->L);
    k_cc_flatten<<<grid_for(n), 256>>>(r->L, n, flag);
    cub::DeviceScan::ExclusiveSum(NULL, tb, flag, idx, (long long)n);
    if ((e = cudaMalloc(&tmp, tb)) != cudaSuccess) {
        rc = cuda_fail("allocation for the component scan", e);
        goto done;
    }
    cub::DeviceScan::ExclusiveSum(tmp, tb, flag, idx, (long long)n);
    {
        uint32_t last[2];
        if ((e = cudaMemcpy(last, idx + n - 1, 4, cudaMemcpyDeviceToHost)) != cudaSuccess ||
            (e = cudaMemcpy(last + 1, flag + n - 1, 4, cudaMemcpyDeviceToHost)) != cudaSuccess) {
            rc = cuda_fail("component labelling", e);
            goto done;
        }
        r->nc = (size_t)last[0] + last[1];
    }
    {
        const size_t nc = r->nc ? r->nc : 1;
        const size_t bytes = nc * (3 * sizeof(unsigned long long) + 4 * sizeof(uint32_t) + 1);
        if ((e = cudaMalloc(&r->mem, bytes)) != cudaSuccess) {
            rc = cuda_fail("allocation for the particle records", e);
            goto done;
        }
        char *m = (char *)r->mem;
        r->s.area = (unsigned long long *)m;
        r->s.sx = r->s.area + nc;
        r->s.sy = r->s.sx + nc;
        r->s.x0 = (uint32_t *)(r->s.sy + nc);
        r->s.y0 = r->s.x0 + nc;
        r->s.x1 = r->s.y0 + nc;
        r->s.y1 = r->s.x1 + nc;
        r->s.phase = (uint8_t *)(r->s.y1 + nc);
        cudaMemset(r->s.area, 0, 3 * sizeof(unsigned long long) * nc);
        cudaMemset(r->s.x0, 0xff, 2 * sizeof(uint32_t) * nc);
        cudaMemset(r->s.x1, 0, 2 * sizeof(uint32_t) * nc);
    }
    k_cc_number<<<grid_for(n), 256>>>(r->L, n, idx, d_lab, r->s.phase);
    {
        long nt = (W + SEG - 1) / SEG * H;
        k_cc_stats<<<(unsigned)((nt + 255) / 256), 256>>>(r->L, W, H, r->s);
    }
    if ((e = cudaDeviceSynchronize()) != cudaSuccess || (e = cudaGetLastError()) != cudaSuccess)
        rc = cuda_fail("particle analysis kernels", e);
done:
    cudaFree(flag);
    cudaFree(idx);
    cudaFree(tmp);
    if (rc)
        cc_free(r);
    return rc;
}

/* download the records of components [0, nc) into uhpc_particle (the CPU's centroid arithmetic:
 * exact integer sums divided by the area in double) */
static int cc_download(const cc_result *r, uhpc_particle **out)
{
    const size_t nc = r->nc, m = nc ? nc : 1;
    uhpc_particle *p = (uhpc_particle *)calloc(m, sizeof *p);
    char *h = (char *)malloc(m * (3 * sizeof(unsigned long long) + 4 * sizeof(uint32_t) + 1));
    if (!p || !h) {
        free(p);
        free(h);
        return uhpc_error_set(UHPC_ENOMEM, "particle analysis: out of memory for %zu particles",
                              nc);
    }
    cudaError_t e =
        cudaMemcpy(h, r->mem, m * (3 * sizeof(unsigned long long) + 4 * sizeof(uint32_t) + 1),
                   cudaMemcpyDeviceToHost);
    if (e != cudaSuccess) {
        free(p);
        free(h);
        return cuda_fail("particle record download", e);
    }
    const unsigned long long *area = (const unsigned long long *)h, *sx = area + m, *sy = sx + m;
    const uint32_t *x0 = (const uint32_t *)(sy + m), *y0 = x0 + m, *x1 = y0 + m, *y1 = x1 + m;
    const uint8_t *ph = (const uint8_t *)(y1 + m);
    for (size_t c = 0; c < nc; c++) {
        p[c].phase = ph[c];
        p[c].area = area[c];
        p[c].cx = (double)sx[c] / (double)area[c];
        p[c].cy = (double)sy[c] / (double)area[c];
        p[c].x0 = x0[c];
        p[c].y0 = y0[c];
        p[c].x1 = x1[c];
        p[c].y1 = y1[c];
    }
    free(h);
    *out = p;
    return 0;
}

extern "C" int uhpc_particles_find_gpu(const uint8_t *lab, size_t W, size_t H,
                                       uhpc_particle_set *ps, int keep_map)
{
    uhpc_imaging_gpu_warmup_wait();
    memset(ps, 0, sizeof *ps);
    const size_t n = W * H;
    uint8_t *d_lab = NULL;
    cc_result cr;
    memset(&cr, 0, sizeof cr);
    cudaError_t e;
    int rc = 0;
    if ((e = cudaMalloc(&d_lab, n)) != cudaSuccess ||
        (e = cudaMemcpy(d_lab, lab, n, cudaMemcpyHostToDevice)) != cudaSuccess) {
        cudaFree(d_lab);
        return cuda_fail("particle analysis upload", e);
    }
    if (cc_core(d_lab, (long)W, (long)H, &cr) || cc_download(&cr, &ps->p))
        rc = -1;
    else {
        ps->n = cr.nc;
        if (keep_map) {
            ps->map = (uint32_t *)malloc(sizeof(uint32_t) * (n ? n : 1));
            if (!ps->map)
                rc = uhpc_error_set(UHPC_ENOMEM, "particle analysis: out of memory");
            else if ((e = cudaMemcpy(ps->map, cr.L, sizeof(uint32_t) * n,
                                     cudaMemcpyDeviceToHost)) != cudaSuccess)
                rc = cuda_fail("particle map download", e);
        }
    }
    if (rc)
        uhpc_particles_free(ps);
    cc_free(&cr);
    cudaFree(d_lab);
    return rc;
}

/* ---- the device-resident pipeline (gpu_private.h) ---- */
struct uhpc_gpu_seg {
    long W, H;
    float *work;
    uint16_t *grey;
    uint8_t *lab;
};

extern "C" int uhpc_gpu_seg_fits(size_t W, size_t H, const uhpc_segment_params *p,
                                 const uhpc_nlm_params *nlm)
{
    if (!uhpc_imaging_gpu_available())
        return 0;
    const double n = (double)W * H;
    double need = 0;
    if (p->do_nlm) {
        double R = nlm->patch_radius + nlm->search_radius;
        need = 8 * n + 4.0 * (W + 2 * R) * (2 * R + 64);
    }
    if (p->do_bandpass) {
        double N = (double)uhpc_bandpass_pad_size(W, H);
        double fft = fc.N == (long)N ? 0 : 4 * N * N + 8 * N * (N / 2 + 1) * 2; /* + cuFFT work */
        need = fmax(need, 4 * n + fft);
    }
    need = fmax(need, 4 * n + 2 * n + 2 * 2 * 1048576.0 * 8); /* quantize */
    need = fmax(need, n + 12 * n + 41 * n + 64 * 1048576.0);  /* components (worst case) */
    return need <= (double)gpu_budget_after(0);
}

extern "C" int uhpc_gpu_seg_begin(const uhpc_image *img, uhpc_gpu_seg **out)
{
    uhpc_imaging_gpu_warmup_wait();
    *out = NULL;
    uhpc_gpu_seg *g = (uhpc_gpu_seg *)calloc(1, sizeof *g);
    if (!g)
        return uhpc_error_set(UHPC_ENOMEM, "out of memory");
    g->W = (long)img->width;
    g->H = (long)img->height;
    const size_t bytes = sizeof(float) * img->width * img->height;
    cudaError_t e;
    if ((e = cudaMalloc(&g->work, bytes)) != cudaSuccess ||
        (e = cudaMemcpy(g->work, img->data, bytes, cudaMemcpyHostToDevice)) != cudaSuccess) {
        uhpc_gpu_seg_end(g);
        return cuda_fail("image upload", e);
    }
    *out = g;
    return 0;
}

extern "C" int uhpc_gpu_seg_nlm(uhpc_gpu_seg *g, const uhpc_nlm_params *p)
{
    const size_t bytes = sizeof(float) * (size_t)g->W * g->H;
    float *o = NULL;
    cudaError_t e;
    if ((e = cudaMalloc(&o, bytes)) != cudaSuccess)
        return cuda_fail("allocation for NLM", e);
    if (nlm_core(g->work, g->W, g->H, p, o, NULL, 2 * bytes)) {
        cudaFree(o);
        return -1;
    }
    cudaFree(g->work);
    g->work = o;
    return 0;
}

extern "C" int uhpc_gpu_seg_bandpass(uhpc_gpu_seg *g, const uhpc_bandpass_params *p)
{
    return bandpass_core(g->work, g->work, g->W, g->H, p);
}

extern "C" int uhpc_gpu_seg_quantize(uhpc_gpu_seg *g, int bits, int autoscale, double sat_pct,
                                     double *lo, double *hi, uint64_t *hist, size_t nbins,
                                     uint16_t *grey)
{
    const size_t n = (size_t)g->W * g->H;
    cudaError_t e;
    if ((e = cudaMalloc(&g->grey, sizeof(uint16_t) * n)) != cudaSuccess)
        return cuda_fail("allocation for quantize", e);
    if (quantize_core(g->work, (size_t)g->W, (size_t)g->H, g->grey, bits, autoscale, sat_pct, lo,
                      hi))
        return -1;
    cudaFree(g->work);
    g->work = NULL;
    unsigned long long *d_h = NULL;
    int rc = 0;
    if ((e = cudaMalloc(&d_h, sizeof(unsigned long long) * nbins)) != cudaSuccess ||
        (e = cudaMemset(d_h, 0, sizeof(unsigned long long) * nbins)) != cudaSuccess)
        rc = cuda_fail("allocation for the histogram", e);
    if (!rc) {
        k_hist_grey<<<grid_for(n) < 1024 ? grid_for(n) : 1024, 256>>>(g->grey, n, d_h, (int)nbins);
        if ((e = cudaMemcpy(hist, d_h, sizeof(uint64_t) * nbins, cudaMemcpyDeviceToHost)) !=
                cudaSuccess ||
            (grey && (e = cudaMemcpy(grey, g->grey, sizeof(uint16_t) * n,
                                     cudaMemcpyDeviceToHost)) != cudaSuccess))
            rc = cuda_fail("histogram download", e);
    }
    cudaFree(d_h);
    return rc;
}

__global__ void k_classify(const uint16_t *q, size_t n, const uint8_t *lut, uint8_t *lab)
{
    for (size_t i = blockIdx.x * (size_t)blockDim.x + threadIdx.x; i < n;
         i += (size_t)gridDim.x * blockDim.x)
        lab[i] = lut[q[i]];
}

extern "C" int uhpc_gpu_seg_classify(uhpc_gpu_seg *g, const uint8_t *lut, size_t nlut)
{
    const size_t n = (size_t)g->W * g->H;
    uint8_t *d_lut = NULL;
    cudaError_t e;
    int rc = 0;
    if ((e = cudaMalloc(&g->lab, n)) != cudaSuccess ||
        (e = cudaMalloc(&d_lut, 65536)) != cudaSuccess ||
        (e = cudaMemset(d_lut, UHPC_SEG_MATRIX, 65536)) != cudaSuccess ||
        (e = cudaMemcpy(d_lut, lut, nlut, cudaMemcpyHostToDevice)) != cudaSuccess)
        rc = cuda_fail("classification", e);
    if (!rc) {
        k_classify<<<grid_for(n), 256>>>(g->grey, n, d_lut, g->lab);
        if ((e = cudaDeviceSynchronize()) != cudaSuccess || (e = cudaGetLastError()) != cudaSuccess)
            rc = cuda_fail("classification kernel", e);
    }
    cudaFree(d_lut);
    cudaFree(g->grey);
    g->grey = NULL;
    return rc;
}

extern "C" int uhpc_gpu_seg_particles(uhpc_gpu_seg *g, double min_px, uhpc_particle_set *kept,
                                      uint64_t *dropped_px, uint64_t count[UHPC_SEG_NPHASES],
                                      uint8_t *labels)
{
    memset(kept, 0, sizeof *kept);
    const size_t n = (size_t)g->W * g->H;
    cc_result cr;
    uint8_t *d_drop = NULL;
    unsigned long long *d_cnt = NULL, cnt[5];
    uhpc_particle *all = NULL;
    cudaError_t e;
    int rc = 0;
    if (cc_core(g->lab, g->W, g->H, &cr))
        return -1;
    if ((e = cudaMalloc(&d_drop, cr.nc ? cr.nc : 1)) != cudaSuccess ||
        (e = cudaMalloc(&d_cnt, sizeof cnt)) != cudaSuccess ||
        (e = cudaMemset(d_cnt, 0, sizeof cnt)) != cudaSuccess) {
        rc = cuda_fail("allocation for the particle filter", e);
        goto done;
    }
    k_cc_dropflag<<<grid_for(cr.nc), 256>>>(cr.s, cr.nc, min_px, d_drop);
    k_cc_drop<<<grid_for(n) < 2048 ? grid_for(n) : 2048, 256>>>(cr.L, g->lab, n, d_drop, d_cnt);
    if ((e = cudaMemcpy(cnt, d_cnt, sizeof cnt, cudaMemcpyDeviceToHost)) != cudaSuccess ||
        (e = cudaMemcpy(labels, g->lab, n, cudaMemcpyDeviceToHost)) != cudaSuccess) {
        rc = cuda_fail("particle filter", e);
        goto done;
    }
    for (int k = 0; k < UHPC_SEG_NPHASES; k++)
        count[k] = cnt[k];
    *dropped_px = cnt[4];
    if (cc_download(&cr, &all)) {
        rc = -1;
        goto done;
    }
    {
        /* segment.c's list: non-matrix particles of at least min_px, in component order */
        size_t k = 0;
        for (size_t c = 0; c < cr.nc; c++)
            if (all[c].phase != UHPC_SEG_MATRIX && !((double)all[c].area < min_px))
                all[k++] = all[c];
        kept->p = all;
        kept->n = k;
        all = NULL;
    }
done:
    free(all);
    cudaFree(d_drop);
    cudaFree(d_cnt);
    cc_free(&cr);
    return rc;
}

extern "C" void uhpc_gpu_seg_end(uhpc_gpu_seg *g)
{
    if (!g)
        return;
    cudaFree(g->work);
    cudaFree(g->grey);
    cudaFree(g->lab);
    free(g);
}
