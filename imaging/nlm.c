/* Non-local means denoising (paper Section 3.2, step 1: "Non-local means denoising (sigma = 20)").
 *
 * Why our own code: the paper used FIJI's "Non-local Means Denoise" plugin (v1.4.6), whose
 * parameter table (patch/search size and h from sigma, after Buades, Coll & Morel, IPOL 2011), its
 * rational weight h^2 / (h^2 + max(D - 2 sigma^2 N, 0)) and the centre pixel weighted with the
 * largest weight found are not what OpenCV or other libraries implement. Reproducing the paper
 * requires these exact semantics, so the filter is written here.
 *
 * Speed: for each search offset d the patch distances D(p, p + d) of all pixels are box sums of the
 * squared difference image, computed with running sums (the summed-area-table formulation), so the
 * cost per pixel and offset does not depend on the patch size. D(p, p + d) = D(p + d, p), so only
 * half of the offsets are evaluated and each distance feeds both pixels. The image is processed in
 * independent tiles (cache-sized; threads take tiles), which makes the result independent of the
 * thread count. Boundaries: symmetric mirror padding. */
#include "uhpc/core.h"
#include "uhpc/imaging.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#define NLM_TILE 128

void uhpc_nlm_defaults(uhpc_nlm_params *p)
{
    memset(p, 0, sizeof *p);
    p->sigma = 20;
    p->smoothing = 1;
    p->mode = UHPC_NLM_FIJI;
    p->patch_radius = -1;
    p->search_radius = -1;
    p->h = 0;
    p->device = UHPC_DEVICE_AUTO;
}

int uhpc_nlm_resolve(uhpc_nlm_params *p, int bits)
{
    if (!(p->sigma > 0) || !isfinite(p->sigma))
        return uhpc_error_set(UHPC_ERANGE, "NLM sigma = %g: must be > 0", p->sigma);
    if (!(p->smoothing > 0) || !isfinite(p->smoothing))
        return uhpc_error_set(UHPC_ERANGE, "NLM smoothing factor = %g: must be > 0", p->smoothing);
    /* The IPOL grey-level table is stated for 8-bit noise levels; a 16-bit image with the same
     * relative noise (sigma x 257) must get the same patch and window, so index by 8-bit units. */
    double s8 = p->sigma * p->smoothing * 255.0 / (bits == 16 ? 65535.0 : 255.0);
    int pr, sr;
    double f;
    if (s8 <= 15)
        pr = 1, sr = 10, f = 0.40;
    else if (s8 <= 30)
        pr = 2, sr = 10, f = 0.40;
    else if (s8 <= 45)
        pr = 3, sr = 17, f = 0.35;
    else if (s8 <= 75)
        pr = 4, sr = 17, f = 0.35;
    else
        pr = 5, sr = 17, f = 0.30;
    if (p->patch_radius < 0)
        p->patch_radius = pr;
    if (p->search_radius < 0)
        p->search_radius = sr;
    if (!(p->h > 0))
        p->h = f * p->sigma * p->smoothing;
    if (p->mode == UHPC_NLM_FIJI && p->patch_radius < 1)
        return uhpc_error_set(UHPC_ERANGE, "NLM patch radius %d: FIJI mode needs >= 1",
                              p->patch_radius);
    if (p->patch_radius > 64 || p->search_radius < 1 || p->search_radius > 128)
        return uhpc_error_set(UHPC_ERANGE,
                              "NLM patch radius %d / search radius %d out of range (0..64, 1..128)",
                              p->patch_radius, p->search_radius);
    return 0;
}

typedef struct {
    int n, s, R;      /* patch radius, search radius, halo = s + n */
    int bs, k0;       /* patch box: bs x bs pixels starting at offset k0 from the pixel */
    float h2, c, inv; /* h^2, 2 sigma^2 N, 1 / (h^2 N) */
    int ipol;
} nlm_cfg;

typedef struct {
    float *P;   /* padded input tile, (T + 2R)^2 */
    float *dsq; /* squared differences */
    float *cs;  /* column box sums */
    float *E;   /* distances, then weights */
    float *acc, *wsum, *wmax;
    int pw; /* row stride of P */
} nlm_buf;

static int buf_alloc(nlm_buf *b, const nlm_cfg *c)
{
    memset(b, 0, sizeof *b);
    int T = NLM_TILE;
    b->pw = T + 2 * c->R;
    size_t big = (size_t)(T + 2 * c->s + 2 * c->n) * (size_t)(T + 2 * c->s + 2 * c->n);
    b->P = malloc(sizeof(float) * (size_t)b->pw * b->pw);
    b->dsq = malloc(sizeof(float) * big);
    b->cs = malloc(sizeof(float) * big);
    b->E = malloc(sizeof(float) * big);
    b->acc = malloc(sizeof(float) * T * T);
    b->wsum = malloc(sizeof(float) * T * T);
    b->wmax = malloc(sizeof(float) * T * T);
    return b->P && b->dsq && b->cs && b->E && b->acc && b->wsum && b->wmax ? 0 : -1;
}

static void buf_free(nlm_buf *b)
{
    free(b->P);
    free(b->dsq);
    free(b->cs);
    free(b->E);
    free(b->acc);
    free(b->wsum);
    free(b->wmax);
}

/* Accumulate one row of weights w (already offset to the row's first pixel) for the pixels of one
 * tile row: acc += w v, wsum += w, wmax = max(wmax, w). */
static inline void acc_row(float *restrict acc, float *restrict ws, float *restrict wm,
                           const float *restrict w, const float *restrict v, int tw)
{
#pragma omp simd
    for (int x = 0; x < tw; x++) {
        float a = w[x];
        acc[x] += a * v[x];
        ws[x] += a;
        wm[x] = wm[x] > a ? wm[x] : a;
    }
}

/* One search offset (dx, dy) with dy > 0, or dy == 0 and dx > 0, for a tw x th tile whose padded
 * input is in b->P. Distances are needed at every tile pixel p (forward: D(p, p+d)) and at p - d
 * (backward: D(p-d, p) = weight of offset -d at p). The distance rows are produced one at a time
 * (squared differences in a ring of bs rows, running column sums, row box sums) and used at once
 * for both directions, so all work buffers stay in L1. */
__attribute__((target_clones("avx512f", "avx2", "default"))) static void
nlm_offset(nlm_buf *b, const nlm_cfg *c, int tw, int th, int dx, int dy)
{
    const int R = c->R, pw = b->pw, m = c->bs - 1, k0 = c->k0, bs = c->bs;
    const int xa = dx > 0 ? -dx : 0; /* E region in tile coordinates: [xa, xa + ew) x [-dy, th) */
    const int ya = -dy;
    const int ew = tw + abs(dx), eh = th + dy;
    const int dw = ew + m; /* squared-difference row width incl. patch halo */
    float *restrict ring = b->dsq, *restrict cs = b->cs, *restrict er = b->E;
    const float *restrict P = b->P;
    const float h2 = c->h2, cc = c->c, inv = c->inv;
    /* squared differences of distance-region row j (j = 0 .. eh - 1 + m) into ring slot j % bs */
#define DSQ_ROW(j)                                                                                 \
    do {                                                                                           \
        const float *restrict a_ = P + (size_t)(ya + k0 + (j) + R) * pw + (xa + k0 + R);           \
        const float *restrict q_ = a_ + (size_t)dy * pw + dx;                                      \
        float *restrict o_ = ring + (size_t)((j) % bs) * dw;                                       \
        for (int i = 0; i < dw; i++) {                                                             \
            float t_ = a_[i] - q_[i];                                                              \
            o_[i] = t_ * t_;                                                                       \
        }                                                                                          \
    } while (0)
    for (int i = 0; i < dw; i++)
        cs[i] = 0;
    for (int j = 0; j <= m; j++) {
        DSQ_ROW(j);
        const float *restrict r = ring + (size_t)(j % bs) * dw;
        for (int i = 0; i < dw; i++)
            cs[i] += r[i];
    }
    for (int r = 0; r < eh; r++) {
        if (r > 0) { /* slide the column sums down one row: drop row r-1, add row r+m */
            float *restrict old = ring + (size_t)((r - 1) % bs) * dw;
            for (int i = 0; i < dw; i++)
                cs[i] -= old[i];
            DSQ_ROW(r + m);
            for (int i = 0; i < dw; i++)
                cs[i] += old[i];
        }
        /* row box sums: the direct sum of m + 1 shifted rows vectorises and beats a running sum
         * (a serial dependency chain) for boxes up to 8 wide; wider boxes use the running sum, so
         * the cost per pixel stays bounded for every patch size */
        if (m <= 7) {
            for (int i = 0; i < ew; i++)
                er[i] = cs[i];
            for (int k = 1; k <= m; k++)
                for (int i = 0; i < ew; i++)
                    er[i] += cs[i + k];
        } else {
            float s0 = 0;
            for (int i = 0; i <= m; i++)
                s0 += cs[i];
            er[0] = s0;
            for (int i = 1; i < ew; i++) {
                s0 += cs[i + m] - cs[i - 1];
                er[i] = s0;
            }
        }
        if (c->ipol) {
            for (int i = 0; i < ew; i++) {
                float d = er[i] - cc;
                er[i] = expf(-(d > 0 ? d : 0) * inv);
            }
        } else {
            /* FIJI stores weights as integers round(1000 w), so weights below 0.0005 vanish; the
             * common factor 1000 cancels in the weighted mean. Values are >= 0: trunc = floor. */
            for (int i = 0; i < ew; i++) {
                float d = er[i] - cc;
                er[i] = (float)(int)(1000.0f * h2 / (h2 + (d > 0 ? d : 0)) + 0.5f);
            }
        }
        /* distance row r belongs to region row y = r + ya: forward weight of pixel (x, y) for
         * y = r + ya >= 0, backward weight of pixel (x, y + dy) for y + dy < th */
        int y = r + ya;
        if (y >= 0)
            acc_row(b->acc + (size_t)y * NLM_TILE, b->wsum + (size_t)y * NLM_TILE,
                    b->wmax + (size_t)y * NLM_TILE, er - xa, P + (size_t)(y + R + dy) * pw + R + dx,
                    tw);
        int yb = y + dy;
        if (yb < th)
            acc_row(b->acc + (size_t)yb * NLM_TILE, b->wsum + (size_t)yb * NLM_TILE,
                    b->wmax + (size_t)yb * NLM_TILE, er + (dx > 0 ? 0 : -dx),
                    P + (size_t)(yb + R - dy) * pw + R - dx, tw);
    }
#undef DSQ_ROW
}

static void nlm_tile(const uhpc_image *in, float *out, const nlm_cfg *c, nlm_buf *b, size_t x0,
                     size_t y0, int tw, int th)
{
    const int R = c->R, pw = b->pw;
    const long W = (long)in->width, H = (long)in->height;
    for (int j = 0; j < th + 2 * R; j++) {
        long sy = uhpc_reflect((long)y0 - R + j, H);
        const float *src = in->data + (size_t)sy * in->width;
        float *dst = b->P + (size_t)j * pw;
        for (int i = 0; i < tw + 2 * R; i++) {
            long sx = (long)x0 - R + i;
            dst[i] = src[sx >= 0 && sx < W ? sx : uhpc_reflect(sx, W)];
        }
    }
    for (int y = 0; y < th; y++)
        for (int x = 0; x < tw; x++) {
            b->acc[y * NLM_TILE + x] = 0;
            b->wsum[y * NLM_TILE + x] = 0;
            b->wmax[y * NLM_TILE + x] = 0;
        }
    for (int dy = 0; dy <= c->s; dy++)
        for (int dx = -c->s; dx <= c->s; dx++) {
            if (dy == 0 && dx <= 0)
                continue;
            nlm_offset(b, c, tw, th, dx, dy);
        }
    for (int y = 0; y < th; y++)
        for (int x = 0; x < tw; x++) {
            float v = b->P[(size_t)(y + R) * pw + x + R];
            float wm = b->wmax[y * NLM_TILE + x];
            float tot = b->wsum[y * NLM_TILE + x] + wm;
            out[(y0 + y) * in->width + x0 + x] =
                tot > 1e-30f ? (b->acc[y * NLM_TILE + x] + wm * v) / tot : v;
        }
}

static int nlm_cpu(const uhpc_image *in, uhpc_image *out, const uhpc_nlm_params *p)
{
    nlm_cfg c;
    c.n = p->patch_radius;
    c.s = p->search_radius;
    c.R = c.n + c.s;
    int N = (2 * c.n + 1) * (2 * c.n + 1);
    if (p->mode == UHPC_NLM_FIJI) {
        /* FIJI reads the patch sum from its summed-area table at corners (x +- n, y +- n): a
         * 2n x 2n box over x-n+1 .. x+n, while the offset 2 sigma^2 N keeps N = (2n+1)^2 */
        c.bs = 2 * c.n;
        c.k0 = -c.n + 1;
    } else {
        c.bs = 2 * c.n + 1;
        c.k0 = -c.n;
    }
    c.h2 = (float)(p->h * p->h);
    const double se = p->sigma * p->smoothing; /* FIJI: the smoothing factor scales sigma */
    c.c = (float)(2.0 * se * se * N);
    c.inv = (float)(1.0 / (p->h * p->h * N));
    c.ipol = p->mode == UHPC_NLM_IPOL;
    size_t ntx = (in->width + NLM_TILE - 1) / NLM_TILE,
           nty = (in->height + NLM_TILE - 1) / NLM_TILE;
    long ntiles = (long)(ntx * nty);
    int failed = 0, stop = 0;
    long done = 0;
    uhpc_progress pr;
    uhpc_progress_start(&pr, "nlm", (double)ntiles, uhpc_quiet);
#pragma omp parallel
    {
        nlm_buf b;
        int ok = buf_alloc(&b, &c) == 0;
        if (!ok) {
#pragma omp atomic write
            failed = 1;
        }
#pragma omp for schedule(dynamic, 1)
        for (long t = 0; t < ntiles; t++) {
            int halt;
#pragma omp atomic read
            halt = stop;
            if (!ok || halt)
                continue;
            if (uhpc_interrupted()) {
#pragma omp atomic write
                stop = 1;
                continue;
            }
            size_t tx = (size_t)t % ntx, ty = (size_t)t / ntx;
            size_t x0 = tx * NLM_TILE, y0 = ty * NLM_TILE;
            int tw = (int)(in->width - x0 < NLM_TILE ? in->width - x0 : NLM_TILE);
            int th = (int)(in->height - y0 < NLM_TILE ? in->height - y0 : NLM_TILE);
            nlm_tile(in, out->data, &c, &b, x0, y0, tw, th);
            long d;
#pragma omp atomic capture
            d = ++done;
#ifdef _OPENMP
            if (omp_get_thread_num() == 0)
#endif
                uhpc_progress_update(&pr, (double)d);
        }
        buf_free(&b);
    }
    uhpc_progress_finish(&pr);
    if (failed)
        return uhpc_error_set(UHPC_ENOMEM, "out of memory for NLM tile buffers");
    if (stop)
        return uhpc_error_set(UHPC_EINTERRUPTED, "NLM interrupted");
    return 0;
}

int uhpc_nlm(const uhpc_image *in, uhpc_image *out, const uhpc_nlm_params *params)
{
    memset(out, 0, sizeof *out);
    uhpc_nlm_params p = *params;
    if (uhpc_nlm_resolve(&p, in->bits))
        return -1;
    uhpc_device dev = UHPC_DEVICE_CPU;
    if (uhpc_device_resolve(p.device, "nlm", &dev))
        return -1;
    if (uhpc_image_alloc(out, in->width, in->height, in->bits))
        return -1;
    out->pixel_size_um = in->pixel_size_um;
    if (dev == UHPC_DEVICE_GPU ? uhpc_nlm_gpu(in, out, &p) : nlm_cpu(in, out, &p)) {
        uhpc_image_free(out);
        return -1;
    }
    return 0;
}

int uhpc_noise_sigma_immerkaer(const uhpc_image *img, double *sigma)
{
    /* Immerkaer, "Fast noise variance estimation", CVIU 64 (1996): the Laplacian-difference mask
     * M = [1 -2 1; -2 4 -2; 1 -2 1] cancels smooth structure; sigma = sqrt(pi/2) / (6 (W-2)(H-2))
     * * sum |I * M|. */
    size_t W = img->width, H = img->height;
    if (W < 3 || H < 3)
        return uhpc_error_set(
            UHPC_EINVAL, "noise estimate needs an image of at least 3 x 3 pixels (got %zu x %zu)",
            W, H);
    double total = 0;
#pragma omp parallel for reduction(+ : total) schedule(static)
    for (size_t y = 1; y < H - 1; y++) {
        const float *a = img->data + (y - 1) * W, *b = a + W, *c = b + W;
        double s = 0;
        for (size_t x = 1; x < W - 1; x++) {
            double v = a[x - 1] - 2.0 * a[x] + a[x + 1] - 2.0 * (b[x - 1] - 2.0 * b[x] + b[x + 1]) +
                       c[x - 1] - 2.0 * c[x] + c[x + 1];
            s += fabs(v);
        }
        total += s;
    }
    *sigma = sqrt(M_PI / 2.0) * total / (6.0 * (double)(W - 2) * (double)(H - 2));
    return 0;
}

/* ---- device selection ---- */
int uhpc_device_parse(const char *s, uhpc_device *d)
{
    if (!strcmp(s, "cpu"))
        *d = UHPC_DEVICE_CPU;
    else if (!strcmp(s, "gpu"))
        *d = UHPC_DEVICE_GPU;
    else if (!strcmp(s, "auto"))
        *d = UHPC_DEVICE_AUTO;
    else
        return uhpc_error_set(UHPC_EINVAL, "--device \"%s\": expected cpu, gpu or auto", s);
    return 0;
}

const char *uhpc_device_name(uhpc_device d)
{
    return d == UHPC_DEVICE_GPU ? "gpu" : d == UHPC_DEVICE_CPU ? "cpu" : "auto";
}

int uhpc_device_resolve(uhpc_device req, const char *what, uhpc_device *out)
{
    /* AUTO picks the GPU when the CUDA kernels are built in and a device is present */
    int gpu = uhpc_have_cuda() && uhpc_imaging_gpu_available();
    if (req == UHPC_DEVICE_GPU && !gpu)
        return uhpc_error_set(UHPC_EINVAL,
                              "--device gpu: no GPU for %s (%s); use --device cpu or auto", what,
                              uhpc_have_cuda() ? "no CUDA device is available"
                                               : "built without CUDA");
    *out = (req == UHPC_DEVICE_CPU || !gpu) ? UHPC_DEVICE_CPU : UHPC_DEVICE_GPU;
    return 0;
}
