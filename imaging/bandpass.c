/* FFT band-pass with ImageJ "Process > FFT > Bandpass Filter" semantics (paper Section 3.2, step 2:
 * "Band-pass filter with lower and upper limits of 3 and 5000 pixels ... to suppress brightness
 * gradients").
 *
 * ImageJ pads the image by mirrored tiling to the smallest power of two N >= 1.5 max(w, h), centres
 * it, and multiplies frequency (kx, ky) (distances min(k, N - k)) by
 *     (1 - exp(-r^2 (2L/N)^2)) exp(-r^2 (2S/N)^2),   r^2 = kx^2 + ky^2,
 * leaving the DC term untouched, then crops the centre. FFTW (single precision, real-to-complex,
 * threaded plans) does the transforms; single precision halves the memory of the N x N buffer
 * (1.07 GB for an 8000 x 8000 image) at a relative error far below one 16-bit grey level. */
#include "uhpc/core.h"
#include "uhpc/imaging.h"
#include "gpu_private.h"

#include <fftw3.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#ifdef _OPENMP
#include <omp.h>
#endif

void uhpc_bandpass_defaults(uhpc_bandpass_params *p)
{
    memset(p, 0, sizeof *p);
    p->filter_large = 5000;
    p->filter_small = 3;
    p->autoscale = 1;
    p->saturation_pct = 1.0;
    p->device = UHPC_DEVICE_AUTO;
}

size_t uhpc_bandpass_pad_size(size_t w, size_t h)
{
    size_t m = w > h ? w : h, n = 2;
    while ((double)n < 1.5 * (double)m)
        n *= 2;
    return n;
}

size_t uhpc_bandpass_work_bytes(size_t w, size_t h)
{
    size_t n = uhpc_bandpass_pad_size(w, h);
    return n * 2 * (n / 2 + 1) * sizeof(float);
}

static int fftw_threads_ready;

int uhpc_bandpass(const uhpc_image *in, uhpc_image *out, const uhpc_bandpass_params *p)
{
    if (!(p->filter_small >= 0) || !(p->filter_large > 0) || !isfinite(p->filter_large))
        return uhpc_error_set(UHPC_ERANGE,
                              "band-pass limits %g:%g px: need 0 <= small and large > 0",
                              p->filter_small, p->filter_large);
    if (p->filter_small >= p->filter_large)
        return uhpc_error_set(UHPC_ERANGE, "band-pass limits %g:%g px: small must be below large",
                              p->filter_small, p->filter_large);
    uhpc_device dev;
    if (uhpc_device_resolve(p->device, "bandpass", &dev))
        return -1;
    if (dev == UHPC_DEVICE_GPU) {
        if (uhpc_bandpass_gpu(in, out, p) == 0)
            return 0;
        if (uhpc_error_code() != UHPC_ETOOBIG)
            return -1;
        /* The band-pass is one global FFT of the padded image: unlike the NLM (local, done in
         * bands with a halo) it cannot be split into tiles with identical results, so an FFT
         * beyond the GPU memory budget runs here on the CPU, which is the reference result. */
        uhpc_note("band-pass: %s; running it on the CPU instead", uhpc_error_message());
        uhpc_error_clear();
    }
    const size_t W = in->width, H = in->height, N = uhpc_bandpass_pad_size(W, H);
    const size_t NC = N / 2 + 1, stride = 2 * NC; /* in-place r2c row stride in floats */
    float *buf = fftwf_malloc(sizeof(float) * N * stride);
    float *fx = malloc(sizeof(float) * 2 * N);
    if (!buf || !fx) {
        fftwf_free(buf);
        free(fx);
        return uhpc_error_set(UHPC_ENOMEM,
                              "band-pass: out of memory for the %zu x %zu FFT (%.2f GiB)", N, N,
                              uhpc_bandpass_work_bytes(W, H) / 1073741824.0);
    }
    int nth = 1;
#ifdef _OPENMP
    nth = omp_get_max_threads();
#endif
#pragma omp critical(uhpc_fftw_plan)
    {
        if (!fftw_threads_ready) {
            fftwf_init_threads();
            fftw_threads_ready = 1;
        }
    }
    fftwf_plan fwd, inv;
#pragma omp critical(uhpc_fftw_plan)
    {
        fftwf_plan_with_nthreads(nth);
        fwd = fftwf_plan_dft_r2c_2d((int)N, (int)N, buf, (fftwf_complex *)buf, FFTW_ESTIMATE);
        inv = fftwf_plan_dft_c2r_2d((int)N, (int)N, (fftwf_complex *)buf, buf, FFTW_ESTIMATE);
    }
    if (!fwd || !inv) {
        fftwf_free(buf);
        free(fx);
        return uhpc_error_set(UHPC_EINTERNAL,
                              "band-pass: FFTW could not plan a %zu x %zu transform", N, N);
    }
    /* mirrored tiling, image centred at (ox, oy) as ImageJ's tileMirrored/fitRect */
    const long ox = lround((double)(N - W) / 2.0), oy = lround((double)(N - H) / 2.0);
    uint32_t *xmap = malloc(sizeof(uint32_t) * N);
    if (!xmap) {
        fftwf_free(buf);
        free(fx);
        return uhpc_error_set(UHPC_ENOMEM, "band-pass: out of memory");
    }
    for (size_t i = 0; i < N; i++)
        xmap[i] = (uint32_t)uhpc_reflect((long)i - ox, (long)W);
#pragma omp parallel for schedule(static)
    for (size_t j = 0; j < N; j++) {
        const float *src = in->data + (size_t)uhpc_reflect((long)j - oy, (long)H) * W;
        float *dst = buf + j * stride;
        for (size_t i = 0; i < N; i++)
            dst[i] = src[xmap[i]];
    }
    free(xmap);
    fftwf_execute(fwd);
    /* The filter is separable: exp(-r^2 a) = exp(-kx^2 a) exp(-ky^2 a). */
    const double sl = pow(2.0 * p->filter_large / (double)N, 2),
                 ss = pow(2.0 * p->filter_small / (double)N, 2);
    float *gl = fx, *gs = fx + N;
    for (size_t k = 0; k < N; k++) {
        double f = (double)(k <= N / 2 ? k : N - k);
        gl[k] = (float)exp(-f * f * sl);
        gs[k] = (float)exp(-f * f * ss);
    }
    const float norm = 1.0f / ((float)N * (float)N);
#pragma omp parallel for schedule(static)
    for (size_t ky = 0; ky < N; ky++) {
        fftwf_complex *row = (fftwf_complex *)(buf + ky * stride);
        for (size_t kx = 0; kx < NC; kx++) {
            float f = (1.0f - gl[ky] * gl[kx]) * gs[ky] * gs[kx];
            if (kx == 0 && ky == 0)
                f = 1.0f; /* ImageJ leaves the mean untouched */
            row[kx][0] *= f * norm;
            row[kx][1] *= f * norm;
        }
    }
    fftwf_execute(inv);
#pragma omp critical(uhpc_fftw_plan)
    {
        fftwf_destroy_plan(fwd);
        fftwf_destroy_plan(inv);
    }
    free(fx);
    if (out != in) {
        if (uhpc_image_alloc(out, W, H, in->bits)) {
            fftwf_free(buf);
            return -1;
        }
        out->pixel_size_um = in->pixel_size_um;
    }
#pragma omp parallel for schedule(static)
    for (size_t y = 0; y < H; y++)
        memcpy(out->data + y * W, buf + (size_t)(y + oy) * stride + ox, W * sizeof(float));
    fftwf_free(buf);
    return 0;
}

static int cmp_float(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

void uhpc_quantize_range_from_hist(const uint64_t *h, size_t n, double sat_pct, float mn,
                                   double scale, double *lo, double *hi)
{
    const size_t NB = UHPC_QUANT_NB;
    uint64_t lim = (uint64_t)floor(n * sat_pct / 200.0), c = 0;
    size_t a = 0, b = NB - 1;
    for (; a < NB; a++) {
        c += h[a];
        if (c > lim)
            break;
    }
    c = 0;
    for (; b > 0; b--) {
        c += h[b];
        if (c > lim)
            break;
    }
    *lo = mn + a / scale;
    *hi = mn + (b + 1) / scale;
}

int uhpc_quantize(const uhpc_image *in, uint16_t *q, int bits, int autoscale, double sat_pct,
                  double *lo_out, double *hi_out)
{
    const size_t n = in->width * in->height;
    const double maxv = bits == 16 ? 65535.0 : 255.0;
    double lo = 0, hi = maxv;
    if (autoscale) {
        if (!(sat_pct >= 0) || sat_pct >= 100)
            return uhpc_error_set(UHPC_ERANGE, "saturation %g %%: must be in [0, 100)", sat_pct);
        /* ImageJ's ContrastEnhancer.stretchHistogram: saturated/2 percent per tail. Percentiles
         * from a fine histogram between min and max (exact ranks would need a full sort of 64 Mpx).
         */
        float mn = in->data[0], mx = in->data[0];
        for (size_t i = 1; i < n; i++) {
            mn = in->data[i] < mn ? in->data[i] : mn;
            mx = in->data[i] > mx ? in->data[i] : mx;
        }
        lo = mn;
        hi = mx;
        if (mx > mn && sat_pct > 0) {
            if (n <= UHPC_QUANT_SORT_MAX) {
                float *s = malloc(sizeof(float) * n);
                if (!s)
                    return uhpc_error_set(UHPC_ENOMEM, "out of memory in autoscale");
                memcpy(s, in->data, sizeof(float) * n);
                qsort(s, n, sizeof(float), cmp_float);
                size_t k = (size_t)floor(n * sat_pct / 200.0);
                lo = s[k];
                hi = s[n - 1 - k];
                free(s);
            } else {
                enum { NB = UHPC_QUANT_NB };
                uint64_t *h = calloc(NB, sizeof(uint64_t));
                if (!h)
                    return uhpc_error_set(UHPC_ENOMEM, "out of memory in autoscale");
                double scale = (NB - 1) / (double)(mx - mn);
                for (size_t i = 0; i < n; i++)
                    h[(size_t)((in->data[i] - mn) * scale)]++;
                uhpc_quantize_range_from_hist(h, n, sat_pct, mn, scale, &lo, &hi);
                free(h);
            }
        }
        if (!(hi > lo))
            hi = lo + 1;
    }
    if (lo_out)
        *lo_out = lo;
    if (hi_out)
        *hi_out = hi;
    const double f = autoscale ? maxv / (hi - lo) : 1.0, off = autoscale ? lo : 0.0;
#pragma omp parallel for schedule(static)
    for (size_t i = 0; i < n; i++) {
        double v = floor((in->data[i] - off) * f + 0.5);
        q[i] = (uint16_t)(v < 0 ? 0 : v > maxv ? maxv : v);
    }
    return 0;
}
