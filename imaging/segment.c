/* The segmentation pipeline of paper Section 3.2 and the clinker ratio of Eq. 1:
 *   NLM denoising -> band-pass -> autoscale -> exact k-means on the histogram -> phases ->
 *   particle analysis (small particles dropped) -> area fractions and x = A_clinker / (A - A_agg).
 */
#include "uhpc/core.h"
#include "uhpc/imaging.h"
#include "gpu_private.h"
#include "particles_private.h"

#include <jansson.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#ifdef _OPENMP
#include <omp.h>
#endif

const char *const uhpc_seg_phase_names[UHPC_SEG_NPHASES] = {"pore", "aggregate", "matrix",
                                                            "clinker"};
/* phase sanity limits: pores and cracks above 30 % of a polished concrete or paste section are
 * implausible; a cluster under 0.5 % is noise or a few outlier grains; neighbouring clusters
 * closer than 3.5 pooled sd are one peak split in two (a Gaussian split at its mean gives 2.7) */
#define UHPC_SEG_PORE_PLAUSIBLE 0.30
#define UHPC_SEG_TINY_CLUSTER 0.005
#define UHPC_SEG_MIN_SEPARATION 3.5

const char *const uhpc_seg_time_names[UHPC_SEG_NTIMES] = {
    "sigma_estimate", "nlm", "bandpass", "quantize", "kmeans", "particles", "upload"};

void uhpc_segment_default_phases(int k, uint8_t *ph)
{
    for (int i = 0; i < k && i < UHPC_KMEANS_MAX; i++)
        ph[i] = UHPC_SEG_AGGREGATE;
    if (k == 1) {
        ph[0] = UHPC_SEG_MATRIX;
        return;
    }
    ph[k - 1] = UHPC_SEG_CLINKER;
    ph[k - 2] = UHPC_SEG_MATRIX;
    if (k >= 3)
        ph[0] = UHPC_SEG_PORE;
}

void uhpc_segment_defaults(uhpc_segment_params *p)
{
    memset(p, 0, sizeof *p);
    p->do_nlm = 1;
    uhpc_nlm_defaults(&p->nlm);
    p->do_bandpass = 1;
    uhpc_bandpass_defaults(&p->bandpass);
    p->clusters = 4;
    uhpc_segment_default_phases(4, p->phase_of);
    p->min_particle_px = 10;
    p->png_level = 1;
    /* the paper's sigma and large limit are for 8-bit 8000 px mosaics: by default both follow the
     * image (resolved in uhpc_segment) */
    p->nlm.sigma = 0;
    p->bandpass.filter_large = 0;
    p->large_fraction = UHPC_SEG_LARGE_FRACTION;
}

void uhpc_segment_paper(uhpc_segment_params *p)
{
    p->nlm.sigma = UHPC_SEG_PAPER_SIGMA;
    p->sigma_auto = 0;
    p->bandpass.filter_small = UHPC_SEG_PAPER_SMALL;
    p->bandpass.filter_large = UHPC_SEG_PAPER_LARGE;
}

static void warn(uhpc_segment_result *r, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));
static void warn(uhpc_segment_result *r, const char *fmt, ...)
{
    if (r->nwarnings >= UHPC_SEG_MAX_WARNINGS)
        return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(r->warning[r->nwarnings++], sizeof r->warning[0], fmt, ap);
    va_end(ap);
}

int uhpc_segment_parse_phases(const char *s, int k, uint8_t *ph)
{
    char buf[512];
    snprintf(buf, sizeof buf, "%s", s);
    int n = 0;
    for (char *save = NULL, *t = strtok_r(buf, ",", &save); t; t = strtok_r(NULL, ",", &save)) {
        int f = -1;
        for (int q = 0; q < UHPC_SEG_NPHASES; q++)
            if (!strcmp(t, uhpc_seg_phase_names[q]))
                f = q;
        if (f < 0)
            return uhpc_error_set(
                UHPC_EINVAL, "--phases: \"%s\" is not a phase (pore, aggregate, matrix, clinker)",
                t);
        if (n >= k || n >= UHPC_KMEANS_MAX)
            return uhpc_error_set(UHPC_EINVAL, "--phases \"%s\": more names than the %d clusters",
                                  s, k);
        ph[n++] = (uint8_t)f;
    }
    if (n != k)
        return uhpc_error_set(UHPC_EINVAL, "--phases \"%s\": %d names for %d clusters", s, n, k);
    return 0;
}

int uhpc_parse_size(const char *s, size_t *bytes)
{
    char *end;
    double v = strtod(s, &end);
    double m = 1;
    if (end == s || !(v >= 0))
        return uhpc_error_set(UHPC_EINVAL, "memory size \"%s\": expected a number with K, M or G",
                              s);
    switch (*end) {
    case 'k':
    case 'K':
        m = 1024.0, end++;
        break;
    case 'm':
    case 'M':
        m = 1048576.0, end++;
        break;
    case 'g':
    case 'G':
        m = 1073741824.0, end++;
        break;
    case 't':
    case 'T':
        m = 1099511627776.0, end++;
        break;
    }
    if (*end == 'i')
        end++;
    if (*end == 'B' || *end == 'b')
        end++;
    if (*end)
        return uhpc_error_set(UHPC_EINVAL, "memory size \"%s\": expected a number with K, M or G",
                              s);
    /* 2^60 bytes bounds any real machine and keeps the cast to size_t defined */
    if (!(v * m <= 1152921504606846976.0))
        return uhpc_error_set(UHPC_EINVAL, "memory size \"%s\": at most 1 EiB (2^60 bytes)", s);
    *bytes = (size_t)(v * m);
    return 0;
}

size_t uhpc_memory_default_budget(void)
{
    const char *e = getenv("UHPC_MEMORY_BUDGET");
    size_t b;
    if (e && *e && uhpc_parse_size(e, &b) == 0)
        return b;
    uhpc_error_clear();
    long pages = sysconf(_SC_PHYS_PAGES), psz = sysconf(_SC_PAGESIZE);
    if (pages <= 0 || psz <= 0)
        return (size_t)8 << 30;
    return (size_t)((double)pages * (double)psz * 0.8);
}

size_t uhpc_segment_memory_estimate(size_t W, size_t H, const uhpc_segment_params *p)
{
    double n = (double)W * (double)H;
    double base = 4 * n; /* input image, kept for the overlay */
    if (p->mask || p->roi[2] > 0 || p->exclude_value_set)
        base += 5 * n; /* analysed-area map + the input with excluded pixels filled */
    if (p->save & UHPC_SEG_SAVE_DENOISED)
        base += 4 * n;
    if (p->save & UHPC_SEG_SAVE_BANDPASSED)
        base += 4 * n;
    double nlm = p->do_nlm ? base + 4 * n : 0;
    double bp = base + 4 * n + (p->do_bandpass ? (double)uhpc_bandpass_work_bytes(W, H) : 0);
    double q = base + 4 * n + 2 * n;
    double part = base + 2 * n + n + 4 * n + 2 * n + 8 * n; /* grey, labels, map, union-find,
                                                               hist of particles (worst case) */
    double m = nlm > bp ? nlm : bp;
    m = m > q ? m : q;
    m = m > part ? m : part;
    m += 64.0 * 1048576.0;
    return m > (double)SIZE_MAX ? SIZE_MAX : (size_t)m;
}

int uhpc_segment_check_memory(const char *path, size_t W, size_t H, const uhpc_segment_params *p)
{
    size_t need = uhpc_segment_memory_estimate(W, H, p);
    size_t budget = p->memory_budget ? p->memory_budget : uhpc_memory_default_budget();
    if (need > budget)
        return uhpc_error_set(UHPC_ETOOBIG,
                              "%s: %zu x %zu pixels needs about %.2f GiB for segmentation, more "
                              "than the memory budget of %.2f GiB (raise it with --memory-budget, "
                              "or crop the image)",
                              path, W, H, need / 1073741824.0, budget / 1073741824.0);
    return 0;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double quantile(const double *s, size_t n, double q)
{
    if (!n)
        return 0;
    double pos = q * (double)(n - 1);
    size_t i = (size_t)floor(pos);
    double f = pos - (double)i;
    return i + 1 < n ? s[i] * (1 - f) + s[i + 1] * f : s[i];
}

/* k-means on the histogram and the grey level -> phase table */
static int kmeans_lut(const uhpc_segment_params *p, uhpc_segment_result *r, uint8_t *lut)
{
    if (uhpc_kmeans_hist(r->hist, r->nbins, p->clusters, &r->km))
        return -1;
    memset(lut, UHPC_SEG_MATRIX, 65536);
    for (int q = 0; q < p->clusters; q++)
        for (uint32_t v = r->km.first[q]; v <= r->km.last[q]; v++)
            lut[v] = p->phase_of[q];
    return 0;
}

/* per-phase count, area and equivalent-diameter statistics of the kept particles */
static int phase_stats(uhpc_segment_result *r)
{
    size_t kept = r->ps.n;
    double *d = malloc(sizeof(double) * (kept ? kept : 1));
    if (!d)
        return uhpc_error_set(UHPC_ENOMEM, "out of memory in particle analysis");
    for (int ph = 0; ph < UHPC_SEG_NPHASES; ph++) {
        size_t m = 0;
        uint64_t area = 0;
        double sum = 0, circ = 0, fer = 0, ar = 0;
        for (size_t c = 0; c < kept; c++)
            if (r->ps.p[c].phase == ph) {
                if (r->shape)
                    circ += r->shape[c].circularity, fer += r->shape[c].feret,
                        ar += r->shape[c].aspect_ratio;
                d[m] = sqrt(4.0 * (double)r->ps.p[c].area / M_PI);
                sum += d[m++];
                area += r->ps.p[c].area;
            }
        qsort(d, m, sizeof(double), cmp_double);
        uhpc_phase_particles *pp = &r->particles[ph];
        pp->count = m;
        pp->area_px = area;
        pp->mean_equiv_diameter_px = m ? sum / (double)m : 0;
        pp->mean_circularity = m ? circ / (double)m : 0;
        pp->mean_feret_px = m ? fer / (double)m : 0;
        pp->mean_aspect_ratio = m ? ar / (double)m : 0;
        pp->d10 = quantile(d, m, 0.1);
        pp->d50 = quantile(d, m, 0.5);
        pp->d90 = quantile(d, m, 0.9);
    }
    free(d);
    return 0;
}

/* shapes of the kept particles, then the list and its statistics without the particles on the
 * edge (exclude_edges) or above the maximum size */
static int finish_particles(const uhpc_segment_params *p, uhpc_segment_result *r)
{
    if (!r->shape) { /* the CPU path measured them from its component map already */
        r->shape = malloc((r->ps.n ? r->ps.n : 1) * sizeof *r->shape);
        if (!r->shape)
            return uhpc_error_set(UHPC_ENOMEM, "out of memory for particle shapes");
        if (uhpc_particles_shape(r->labels, r->width, r->height, &r->ps, r->shape))
            return -1;
    }
    size_t k = 0;
    for (size_t i = 0; i < r->ps.n; i++) {
        if ((p->exclude_edges && r->shape[i].on_edge) ||
            (p->max_particle_px > 0 && (double)r->ps.p[i].area > p->max_particle_px)) {
            r->unlisted_particles++;
            continue;
        }
        r->ps.p[k] = r->ps.p[i];
        r->shape[k++] = r->shape[i];
    }
    r->ps.n = k;
    return phase_stats(r);
}

/* area fractions and Eq. 1 from the final pixel count per phase */
static void fractions(uhpc_segment_result *r, const uint64_t *cnt)
{
    const uint64_t n = r->analysed_px;
    for (int ph = 0; ph < UHPC_SEG_NPHASES; ph++)
        r->area_fraction[ph] = (double)cnt[ph] / (double)n;
    uint64_t binder = n - cnt[UHPC_SEG_AGGREGATE];
    r->clinker_ratio = binder ? (double)cnt[UHPC_SEG_CLINKER] / (double)binder : NAN;
}

/* malloc and touch the pages on all cores: a download into fresh pages would otherwise fault
 * them in one at a time on one thread */
static void *alloc_touched(size_t bytes)
{
    unsigned char *b = malloc(bytes ? bytes : 1);
    if (!b)
        return NULL;
    const size_t chunk = (size_t)1 << 20, nc = (bytes + chunk - 1) / chunk;
#pragma omp parallel for schedule(static)
    for (size_t c = 0; c < nc; c++)
        memset(b + c * chunk, 0, c + 1 < nc ? chunk : bytes - c * chunk);
    return b;
}

static void step(const uhpc_segment_params *p, const char *name)
{
    if (p->on_step)
        p->on_step(p->on_step_ctx, name);
}

/* The device-resident pipeline (gpu_private.h): same steps, same CPU k-means, same outputs. */
static int segment_gpu(const uhpc_image *img, const uhpc_segment_params *p, uhpc_segment_result *r)
{
    const size_t n = img->width * img->height;
    uhpc_gpu_seg *g = NULL;
    r->device = UHPC_DEVICE_GPU;
    double t = uhpc_now();
    if (uhpc_gpu_seg_begin(img, &g))
        goto fail;
    r->timings_s[UHPC_SEG_T_UPLOAD] = uhpc_now() - t;
    if (p->do_nlm) {
        step(p, "nlm");
        t = uhpc_now();
        if (uhpc_gpu_seg_nlm(g, &r->nlm))
            goto fail;
        r->timings_s[UHPC_SEG_T_NLM] = uhpc_now() - t;
    }
    if (p->do_bandpass) {
        step(p, "band-pass");
        t = uhpc_now();
        if (uhpc_gpu_seg_bandpass(g, &p->bandpass))
            goto fail;
        r->timings_s[UHPC_SEG_T_BANDPASS] = uhpc_now() - t;
    }
    step(p, "quantize");
    t = uhpc_now();
    r->grey = alloc_touched(sizeof(uint16_t) * n);
    r->hist = calloc(r->nbins, sizeof(uint64_t));
    r->labels = alloc_touched(n);
    if (!r->grey || !r->hist || !r->labels) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory for the segmented image");
        goto fail;
    }
    if (uhpc_gpu_seg_quantize(g, img->bits, p->bandpass.autoscale, p->bandpass.saturation_pct,
                              &r->lo, &r->hi, r->hist, r->nbins, r->grey))
        goto fail;
    r->timings_s[UHPC_SEG_T_QUANTIZE] = uhpc_now() - t;
    step(p, "k-means");
    t = uhpc_now();
    {
        uint8_t lut[65536];
        if (kmeans_lut(p, r, lut) || uhpc_gpu_seg_classify(g, lut, r->nbins))
            goto fail;
    }
    r->timings_s[UHPC_SEG_T_KMEANS] = uhpc_now() - t;
    step(p, "particles");
    t = uhpc_now();
    uint64_t cnt[UHPC_SEG_NPHASES] = {0};
    if (uhpc_gpu_seg_particles(g, r->min_particle_px, &r->ps, &r->dropped_px, cnt, r->labels) ||
        finish_particles(p, r))
        goto fail;
    r->timings_s[UHPC_SEG_T_PARTICLES] = uhpc_now() - t;
    uhpc_gpu_seg_end(g);
    fractions(r, cnt);
    return 0;
fail:
    uhpc_gpu_seg_end(g);
    uhpc_segment_result_free(r);
    return -1;
}

/* Autoscale and quantise over the analysed pixels only (a uncovered mosaic border or a data bar
 * would otherwise take the saturated tails); excluded pixels get grey level 0. */
static int quantize_valid(const uhpc_image *w, const uint8_t *valid, uint64_t nv, uint16_t *grey,
                          const uhpc_segment_params *p, double *lo, double *hi)
{
    const size_t n = w->width * w->height;
    uhpc_image t = {.width = (size_t)nv, .height = 1, .bits = w->bits};
    t.data = malloc(sizeof(float) * (size_t)nv);
    uint16_t *tq = malloc(sizeof(uint16_t) * (size_t)nv);
    if (!t.data || !tq) {
        free(t.data);
        free(tq);
        return uhpc_error_set(UHPC_ENOMEM, "out of memory in autoscale");
    }
    for (size_t i = 0, k = 0; i < n; i++)
        if (valid[i])
            t.data[k++] = w->data[i];
    int rc =
        uhpc_quantize(&t, tq, w->bits, p->bandpass.autoscale, p->bandpass.saturation_pct, lo, hi);
    for (size_t i = 0, k = 0; !rc && i < n; i++)
        grey[i] = valid[i] ? tq[k++] : 0;
    free(t.data);
    free(tq);
    return rc;
}

/* Within-cluster standard deviation of cluster q from the histogram. */
static double cluster_sd(const uhpc_segment_result *r, int q)
{
    double s = 0, c = r->km.center[q];
    for (uint32_t v = r->km.first[q]; v <= r->km.last[q]; v++)
        s += (double)r->hist[v] * ((double)v - c) * ((double)v - c);
    return r->km.count[q] ? sqrt(s / (double)r->km.count[q]) : 0;
}

/* The clusters against what the phase mapping claims; each finding is a warning with its numbers
 * and a remedy (the answer stays as computed). */
static void phase_sanity(const uhpc_segment_params *p, uhpc_segment_result *r)
{
    const int K = r->km.k;
    const double nv = (double)r->analysed_px, maxv = r->nbins - 1.0;
    char ph[UHPC_KMEANS_MAX * 12] = "";
    for (int q = 0; q < K; q++)
        snprintf(ph + strlen(ph), sizeof ph - strlen(ph), "%s%s", q ? "," : "",
                 uhpc_seg_phase_names[p->phase_of[q]]);
    /* the current mapping with one phase replaced by matrix, as the remedy to type */
    char alt[2][UHPC_KMEANS_MAX * 12] = {"", ""};
    for (int q = 0; q < K; q++)
        for (int a = 0; a < 2; a++) {
            int f = p->phase_of[q];
            if (f == (a ? UHPC_SEG_AGGREGATE : UHPC_SEG_PORE))
                f = UHPC_SEG_MATRIX;
            snprintf(alt[a] + strlen(alt[a]), sizeof alt[a] - strlen(alt[a]), "%s%s", q ? "," : "",
                     uhpc_seg_phase_names[f]);
        }
    double pore = 0;
    for (int q = 0; q < K; q++)
        if (p->phase_of[q] == UHPC_SEG_PORE)
            pore += (double)r->km.count[q] / nv;
    if (pore > UHPC_SEG_PORE_PLAUSIBLE)
        warn(r,
             "the pore cluster holds %.1f %% of the analysed area, more than the %.0f %% pores and "
             "cracks plausibly take: the darkest cluster is probably hydrated matrix (rare pores "
             "form no cluster of their own); map it as matrix: --clusters %d --phases %s",
             100 * pore, 100 * UHPC_SEG_PORE_PLAUSIBLE, K, alt[0]);
    if (p->no_aggregate)
        for (int q = 0; q < K; q++)
            if (p->phase_of[q] == UHPC_SEG_AGGREGATE) {
                warn(r,
                     "cluster %d (centre %.0f, %.1f %% of the area) is mapped to aggregate in a "
                     "material declared without aggregate: --clusters %d --phases %s",
                     q + 1, r->km.center[q], 100.0 * (double)r->km.count[q] / nv, K, alt[1]);
                break;
            }
    for (int q = 0; q < K; q++)
        if ((double)r->km.count[q] < UHPC_SEG_TINY_CLUSTER * nv)
            warn(r,
                 "cluster %d (%s, centre %.0f) holds only %.2f %% of the analysed area: too many "
                 "clusters for this image; try --clusters %d with a matching --phases",
                 q + 1, uhpc_seg_phase_names[p->phase_of[q]], r->km.center[q],
                 100.0 * (double)r->km.count[q] / nv, K - 1);
    /* Two neighbouring clusters that are halves of one grey-level peak: k-means splits a single
     * Gaussian at its mean into halves 1.6 sd apart with 0.6 sd each (separation 2.7); distinct
     * phases lie several sd apart. */
    for (int q = 0; q + 1 < K; q++) {
        if (p->phase_of[q] == p->phase_of[q + 1])
            continue;
        double s0 = cluster_sd(r, q), s1 = cluster_sd(r, q + 1);
        double sep = (r->km.center[q + 1] - r->km.center[q]) / sqrt(0.5 * (s0 * s0 + s1 * s1));
        if (sep < UHPC_SEG_MIN_SEPARATION)
            warn(r,
                 "clusters %d (%s, centre %.0f, sd %.1f) and %d (%s, centre %.0f, sd %.1f) "
                 "overlap (separation %.2f sd of %.0f grey levels, distinct phases give more "
                 "than %.1f): they are probably one phase split in two; try --clusters %d or map "
                 "both to the same phase with --phases (now %s)",
                 q + 1, uhpc_seg_phase_names[p->phase_of[q]], r->km.center[q], s0, q + 2,
                 uhpc_seg_phase_names[p->phase_of[q + 1]], r->km.center[q + 1], s1, sep, maxv,
                 UHPC_SEG_MIN_SEPARATION, K - 1, ph);
    }
}

/* An image smaller than the NLM patch (2 n + 1 px; without NLM, UHPC_SEG_MIN_SIDE) has no
 * patch to compare and no phases to find: refused rather than segmented into nothing. */
static int too_small(size_t W, size_t H, const uhpc_nlm_params *nlm)
{
    const size_t min_side = nlm ? (size_t)(2 * nlm->patch_radius + 1) : UHPC_SEG_MIN_SIDE;
    if (W >= min_side && H >= min_side && W >= UHPC_SEG_MIN_SIDE && H >= UHPC_SEG_MIN_SIDE)
        return 0;
    return uhpc_error_set(UHPC_EINVAL,
                          "image of %zu x %zu px is too small: %s needs at least %zu x %zu px", W,
                          H, nlm ? "the NLM patch" : "segmentation",
                          min_side > UHPC_SEG_MIN_SIDE ? min_side : UHPC_SEG_MIN_SIDE,
                          min_side > UHPC_SEG_MIN_SIDE ? min_side : UHPC_SEG_MIN_SIDE);
}

int uhpc_segment(const uhpc_image *img, const uhpc_segment_params *p_in, uhpc_segment_result *r)
{
    memset(r, 0, sizeof *r);
    const size_t W = img->width, H = img->height, n = W * H;
    uhpc_image work = {0}, filled = {0};
    uint8_t *valid = NULL;
    uhpc_segment_params pp = *p_in;
    const uhpc_segment_params *p = &pp;
    if (W == 0 || H == 0)
        return uhpc_error_set(UHPC_EINVAL, "image has zero size");
    if (p->clusters < 2 || p->clusters > UHPC_KMEANS_MAX)
        return uhpc_error_set(UHPC_ERANGE, "--clusters %d: expected 2..%d", p->clusters,
                              UHPC_KMEANS_MAX);
    if (!(p->min_particle_px >= 0))
        return uhpc_error_set(UHPC_ERANGE, "--min-particle %g: must be >= 0", p->min_particle_px);
    if (uhpc_segment_check_memory("image", W, H, p))
        return -1;
    {
        /* the patch of the sigma given (or the default's, before an automatic estimate) */
        uhpc_nlm_params q = p->nlm;
        if (q.sigma == 0 || p->sigma_auto)
            q.sigma = UHPC_SEG_PAPER_SIGMA * (img->bits == 16 ? 257.0 : 1.0);
        if (p->do_nlm && uhpc_nlm_resolve(&q, img->bits) == 0 ? too_small(W, H, &q)
                                                              : too_small(W, H, NULL))
            return -1;
    }
#ifdef _OPENMP
    if (p->threads > 0)
        omp_set_num_threads(p->threads);
#endif
    r->width = W;
    r->height = H;
    r->bits = img->bits;
    r->analysed_px = n;
    r->pixel_size_um = p->pixel_size_um > 0 ? p->pixel_size_um : img->pixel_size_um;
    snprintf(r->pixel_size_source, sizeof r->pixel_size_source, "%s",
             p->pixel_size_um > 0 ? "option" : img->pixel_size_source);
    r->page = img->page;
    if (!(p->pixel_size_um > 0) && img->dpi > 0)
        warn(r,
             "its resolution of %.0f dpi is a print or screen setting, not a pixel size; the "
             "pixel size is unknown (give --pixel-size-um for sizes in um)",
             img->dpi);
    r->min_particle_px = p->min_particle_px;
    if (p->min_particle_um2 > 0) {
        if (!(r->pixel_size_um > 0))
            return uhpc_error_set(UHPC_EINVAL,
                                  "--min-particle %g um2 needs the pixel size (TIFF resolution "
                                  "tags or --pixel-size-um)",
                                  p->min_particle_um2);
        r->min_particle_px = p->min_particle_um2 / (r->pixel_size_um * r->pixel_size_um);
    }
    if (p->max_particle_um2 > 0) {
        if (!(r->pixel_size_um > 0))
            return uhpc_error_set(UHPC_EINVAL,
                                  "--max-particle %g um2 needs the pixel size (TIFF resolution "
                                  "tags or --pixel-size-um)",
                                  p->max_particle_um2);
        pp.max_particle_px = p->max_particle_um2 / (r->pixel_size_um * r->pixel_size_um);
    }
    /* defaults that follow the image: the paper's 5000 px of 8000 (Section 3.2) as a fraction of
     * the longer side, its 20 grey levels of 8 bit scaled to the depth */
    const double side = (double)(W > H ? W : H), maxv = img->bits == 16 ? 65535.0 : 255.0;
    if (p->do_bandpass) {
        if (pp.bandpass.filter_large == 0) {
            if (!(pp.large_fraction > 0 && pp.large_fraction <= 4))
                return uhpc_error_set(UHPC_ERANGE, "band-pass large fraction %g: expected (0, 4]",
                                      pp.large_fraction);
            pp.bandpass.filter_large = pp.large_fraction * side;
        } else if (pp.bandpass.filter_large > side)
            warn(r,
                 "band-pass large limit %g px exceeds the image (%.0f px): a brightness gradient "
                 "across the image is kept; without --bandpass the limit follows the image "
                 "(%g x %.0f = %.0f px; the paper's 3:5000 is for 8000 px mosaics)",
                 pp.bandpass.filter_large, side, pp.large_fraction, side, pp.large_fraction * side);
        if (pp.bandpass.filter_small > side)
            warn(r, "band-pass small limit %g px exceeds the image (%.0f px)",
                 pp.bandpass.filter_small, side);
        if (!(pp.bandpass.filter_large > pp.bandpass.filter_small))
            return uhpc_error_set(UHPC_ERANGE,
                                  "band-pass limits %g:%g px: the large must exceed the small",
                                  pp.bandpass.filter_small, pp.bandpass.filter_large);
        r->filter_small = pp.bandpass.filter_small;
        r->filter_large = pp.bandpass.filter_large;
    }
    if (pp.nlm.sigma == 0)
        pp.nlm.sigma = UHPC_SEG_PAPER_SIGMA * maxv / 255.0;
    /* the analysed area */
    if (p->roi[2] || p->roi[3]) {
        if (p->roi[0] < 0 || p->roi[1] < 0 || p->roi[2] <= 0 || p->roi[3] <= 0 ||
            (size_t)(p->roi[0] + p->roi[2]) > W || (size_t)(p->roi[1] + p->roi[3]) > H)
            return uhpc_error_set(UHPC_ERANGE,
                                  "--roi %ld,%ld,%ld,%ld: expected x,y,w,h inside the %zu x %zu "
                                  "image",
                                  p->roi[0], p->roi[1], p->roi[2], p->roi[3], W, H);
    }
    if (p->mask || p->roi[2] > 0 || p->exclude_value_set) {
        valid = malloc(n);
        if (!valid)
            return uhpc_error_set(UHPC_ENOMEM, "out of memory for the mask");
        uint64_t nv = 0;
        double sum = 0;
        for (size_t y = 0; y < H; y++)
            for (size_t x = 0; x < W; x++) {
                size_t i = y * W + x;
                int v = !p->mask || p->mask[i];
                if (v && p->roi[2] > 0)
                    v = (long)x >= p->roi[0] && (long)x < p->roi[0] + p->roi[2] &&
                        (long)y >= p->roi[1] && (long)y < p->roi[1] + p->roi[3];
                if (v && p->exclude_value_set)
                    v = img->data[i] != (float)p->exclude_value;
                valid[i] = (uint8_t)v;
                nv += (uint64_t)v;
                sum += v ? img->data[i] : 0;
            }
        r->analysed_px = nv;
        if (nv < (uint64_t)p->clusters) {
            uhpc_error_set(UHPC_EINVAL,
                           "the analysed area (--mask, --roi, --exclude-value) leaves %llu of %zu "
                           "pixels, fewer than the %d clusters",
                           (unsigned long long)nv, n, p->clusters);
            goto fail;
        }
        if (nv < n) {
            /* excluded pixels take the mean of the analysed ones, so that the band-pass sees no
             * step at the edge of the analysed area */
            if (uhpc_image_alloc(&filled, W, H, img->bits))
                goto fail;
            filled.pixel_size_um = img->pixel_size_um;
            const float mean = (float)(sum / (double)nv);
            for (size_t i = 0; i < n; i++)
                filled.data[i] = valid[i] ? img->data[i] : mean;
        } else {
            free(valid);
            valid = NULL;
        }
    }
    const uhpc_image *src = filled.data ? &filled : img;
    double t = uhpc_now();
    /* step 1: NLM parameters (sigma estimated on the CPU: one pass, all cores) */
    r->nlm = p->nlm;
    r->sigma = p->nlm.sigma;
    r->pad_size = uhpc_bandpass_pad_size(W, H);
    if (p->do_nlm) {
        if (p->sigma_auto) {
            step(p, "sigma");
            if (uhpc_noise_sigma_immerkaer(src, &r->sigma))
                goto fail;
            if (!(r->sigma > 0)) {
                uhpc_error_set(UHPC_EINVAL,
                               "automatic noise estimate gave sigma = %g (a noise-free image?); "
                               "give --sigma",
                               r->sigma);
                goto fail;
            }
            r->nlm.sigma = r->sigma;
        }
        r->timings_s[UHPC_SEG_T_SIGMA] = uhpc_now() - t;
        if (uhpc_nlm_resolve(&r->nlm, img->bits))
            goto fail;
    }
    if (p->do_nlm && too_small(W, H, &r->nlm))
        goto fail;
    r->nbins = img->bits == 16 ? 65536 : 256;
    /* The device-resident pipeline when every enabled step asks for the GPU and its buffers fit
     * (and neither a mask nor intermediate images are wanted); otherwise step by step (NLM /
     * band-pass on their own device, the rest on the CPU). */
    uhpc_device dn = UHPC_DEVICE_GPU, db = UHPC_DEVICE_GPU;
    if ((p->do_nlm && uhpc_device_resolve(p->nlm.device, "nlm", &dn)) ||
        ((p->do_bandpass || !p->do_nlm) &&
         uhpc_device_resolve(p->bandpass.device, p->do_bandpass ? "bandpass" : "segment", &db)))
        goto fail;
    if (dn == UHPC_DEVICE_GPU && db == UHPC_DEVICE_GPU && !valid && !p->save &&
        uhpc_gpu_seg_fits(W, H, p, &r->nlm)) {
        if (segment_gpu(img, p, r))
            return -1;
        phase_sanity(p, r);
        return 0;
    }
    r->device = UHPC_DEVICE_CPU;
    if (p->do_nlm) {
        step(p, "nlm");
        t = uhpc_now();
        if (uhpc_nlm(src, &work, &r->nlm))
            goto fail;
        r->timings_s[UHPC_SEG_T_NLM] = uhpc_now() - t;
        if (dn == UHPC_DEVICE_GPU)
            r->device = UHPC_DEVICE_GPU;
    } else {
        if (uhpc_image_alloc(&work, W, H, img->bits))
            goto fail;
        memcpy(work.data, src->data, sizeof(float) * n);
    }
    uhpc_image_free(&filled);
    work.pixel_size_um = r->pixel_size_um;
    if ((p->save & UHPC_SEG_SAVE_DENOISED)) {
        if (uhpc_image_alloc(&r->denoised, W, H, img->bits))
            goto fail;
        memcpy(r->denoised.data, work.data, sizeof(float) * n);
        r->denoised.pixel_size_um = r->pixel_size_um;
    }
    /* step 2: band-pass (in place) */
    if (p->do_bandpass) {
        step(p, "band-pass");
        t = uhpc_now();
        if (uhpc_bandpass(&work, &work, &p->bandpass))
            goto fail;
        r->timings_s[UHPC_SEG_T_BANDPASS] = uhpc_now() - t;
        if (db == UHPC_DEVICE_GPU)
            r->device = UHPC_DEVICE_GPU;
    }
    if ((p->save & UHPC_SEG_SAVE_BANDPASSED)) {
        if (uhpc_image_alloc(&r->bandpassed, W, H, img->bits))
            goto fail;
        memcpy(r->bandpassed.data, work.data, sizeof(float) * n);
        r->bandpassed.pixel_size_um = r->pixel_size_um;
    }
    /* autoscale to integer grey levels, as ImageJ's 8/16-bit result */
    step(p, "quantize");
    t = uhpc_now();
    r->grey = malloc(sizeof(uint16_t) * n);
    r->hist = calloc(r->nbins, sizeof(uint64_t));
    r->labels = malloc(n);
    if (!r->grey || !r->hist || !r->labels) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory for the segmented image");
        goto fail;
    }
    if (valid ? quantize_valid(&work, valid, r->analysed_px, r->grey, p, &r->lo, &r->hi)
              : uhpc_quantize(&work, r->grey, img->bits, p->bandpass.autoscale,
                              p->bandpass.saturation_pct, &r->lo, &r->hi))
        goto fail;
    uhpc_image_free(&work);
    for (size_t i = 0; i < n; i++)
        if (!valid || valid[i])
            r->hist[r->grey[i]]++;
    r->timings_s[UHPC_SEG_T_QUANTIZE] = uhpc_now() - t;
    /* step 3: k-means, clusters darkest to brightest -> phases */
    step(p, "k-means");
    t = uhpc_now();
    {
        uint8_t lut[65536];
        if (kmeans_lut(p, r, lut))
            goto fail;
#pragma omp parallel for schedule(static)
        for (size_t i = 0; i < n; i++)
            r->labels[i] = !valid || valid[i] ? lut[r->grey[i]] : UHPC_SEG_EXCLUDED;
    }
    r->timings_s[UHPC_SEG_T_KMEANS] = uhpc_now() - t;
    phase_sanity(p, r);
    free(valid);
    valid = NULL;
    /* step 4: particle analysis; non-matrix particles below the minimum are noise and count as
     * matrix (the binder of Eq. 1); the excluded area is no particle */
    step(p, "particles");
    t = uhpc_now();
    {
        uhpc_particle_set all;
        if (uhpc_particles_find(r->labels, W, H, &all, 1))
            goto fail;
        size_t kept = 0;
        uint8_t *drop = calloc(all.n ? all.n : 1, 1);
        uint32_t *comp = malloc((all.n ? all.n : 1) * sizeof *comp);
        if (!drop || !comp) {
            free(drop);
            free(comp);
            uhpc_particles_free(&all);
            uhpc_error_set(UHPC_ENOMEM, "out of memory in particle analysis");
            goto fail;
        }
        for (size_t c = 0; c < all.n; c++) {
            if (all.p[c].phase == UHPC_SEG_MATRIX || all.p[c].phase == UHPC_SEG_EXCLUDED)
                continue;
            if ((double)all.p[c].area < r->min_particle_px)
                drop[c] = 1;
            else {
                comp[kept] = (uint32_t)c;
                all.p[kept++] = all.p[c];
            }
        }
        for (size_t i = 0; i < n; i++)
            if (drop[all.map[i]]) {
                r->labels[i] = UHPC_SEG_MATRIX;
                r->dropped_px++;
            }
        free(drop);
        /* shapes from the component map (the dropped components are no longer asked for) */
        r->shape = malloc((kept ? kept : 1) * sizeof *r->shape);
        if (!r->shape ||
            uhpc_particles_shape_map(all.map, all.n, W, H, all.p, comp, kept, r->shape)) {
            if (!r->shape)
                uhpc_error_set(UHPC_ENOMEM, "out of memory for particle shapes");
            free(comp);
            uhpc_particles_free(&all);
            goto fail;
        }
        free(comp);
        free(all.map);
        all.map = NULL;
        all.n = kept;
        r->ps = all;
        if (finish_particles(p, r))
            goto fail;
    }
    r->timings_s[UHPC_SEG_T_PARTICLES] = uhpc_now() - t;
    /* step 5: area fractions and Eq. 1 over the analysed area */
    {
        uint64_t cnt[UHPC_SEG_NPHASES] = {0};
        for (size_t i = 0; i < n; i++)
            if (r->labels[i] < UHPC_SEG_NPHASES)
                cnt[r->labels[i]]++;
        fractions(r, cnt);
    }
    return 0;
fail:
    free(valid);
    uhpc_image_free(&filled);
    uhpc_image_free(&work);
    uhpc_segment_result_free(r);
    return -1;
}

void uhpc_segment_result_free(uhpc_segment_result *r)
{
    if (!r)
        return;
    free(r->labels);
    free(r->grey);
    free(r->hist);
    uhpc_particles_free(&r->ps);
    uhpc_image_free(&r->denoised);
    free(r->shape);
    r->shape = NULL;
    uhpc_image_free(&r->bandpassed);
    r->labels = NULL;
    r->grey = NULL;
    r->hist = NULL;
}

/* ---- output ---- */
int uhpc_pathlist_add(uhpc_pathlist *l, const char *path)
{
    if (!l)
        return 0;
    if (l->n == l->cap) {
        size_t c = l->cap ? 2 * l->cap : 16;
        void *np = realloc(l->path, c * sizeof *l->path);
        if (!np)
            return uhpc_error_set(UHPC_ENOMEM, "out of memory");
        l->path = np;
        l->cap = c;
    }
    snprintf(l->path[l->n++], sizeof l->path[0], "%s", path);
    return 0;
}

void uhpc_pathlist_free(uhpc_pathlist *l)
{
    if (l) {
        free(l->path);
        memset(l, 0, sizeof *l);
    }
}

static json_t *jnum(double v)
{
    return isfinite(v) ? json_real(v) : json_null();
}

char *uhpc_segment_json(const char *image_path, const uhpc_segment_params *p,
                        const uhpc_segment_result *r)
{
    json_t *o = json_object();
    json_object_set_new(o, "image", json_string(image_path));
    json_object_set_new(o, "width", json_integer((json_int_t)r->width));
    json_object_set_new(o, "height", json_integer((json_int_t)r->height));
    json_object_set_new(o, "bits", json_integer(r->bits));
    json_object_set_new(o, "pixel_size_um",
                        r->pixel_size_um > 0 ? json_real(r->pixel_size_um) : json_null());
    json_object_set_new(o, "pixel_size_source",
                        r->pixel_size_um > 0 && r->pixel_size_source[0]
                            ? json_string(r->pixel_size_source)
                            : json_null());
    json_object_set_new(o, "page", json_integer(r->page));
    json_t *af = json_object();
    for (int ph = 0; ph < UHPC_SEG_NPHASES; ph++)
        json_object_set_new(af, uhpc_seg_phase_names[ph], json_real(r->area_fraction[ph]));
    json_object_set_new(o, "area_fraction", af);
    json_object_set_new(o, "analysed_px", json_integer((json_int_t)r->analysed_px));
    json_object_set_new(o, "excluded_px",
                        json_integer((json_int_t)(r->width * r->height - r->analysed_px)));
    json_object_set_new(o, "clinker_ratio", jnum(r->clinker_ratio));
    json_t *cc = json_array(), *lv = json_array(), *cp = json_array(), *cn = json_array();
    for (int q = 0; q < r->km.k; q++) {
        json_array_append_new(cc, json_real(r->km.center[q]));
        json_array_append_new(
            lv, json_pack("[I,I]", (json_int_t)r->km.first[q], (json_int_t)r->km.last[q]));
        json_array_append_new(cp, json_string(uhpc_seg_phase_names[p->phase_of[q]]));
        json_array_append_new(cn, json_integer((json_int_t)r->km.count[q]));
    }
    json_object_set_new(o, "cluster_centers", cc);
    json_object_set_new(o, "cluster_levels", lv);
    json_object_set_new(o, "cluster_phases", cp);
    json_object_set_new(o, "cluster_pixels", cn);
    json_t *wa = json_array();
    for (int k = 0; k < r->nwarnings; k++)
        json_array_append_new(wa, json_string(r->warning[k]));
    json_object_set_new(o, "warnings", wa);
    json_t *pa = json_object();
    for (int ph = 0; ph < UHPC_SEG_NPHASES; ph++) {
        if (ph == UHPC_SEG_MATRIX)
            continue;
        const uhpc_phase_particles *pp = &r->particles[ph];
        json_t *e = json_pack("{s:I,s:f,s:f,s:f,s:f,s:I}", "count", (json_int_t)pp->count,
                              "mean_equiv_diameter_px", pp->mean_equiv_diameter_px,
                              "d10_equiv_diameter_px", pp->d10, "d50_equiv_diameter_px", pp->d50,
                              "d90_equiv_diameter_px", pp->d90, "area_px", (json_int_t)pp->area_px);
        json_object_set_new(e, "mean_circularity", json_real(pp->mean_circularity));
        json_object_set_new(e, "mean_feret_px", json_real(pp->mean_feret_px));
        json_object_set_new(e, "mean_aspect_ratio", json_real(pp->mean_aspect_ratio));
        if (r->pixel_size_um > 0)
            json_object_set_new(e, "mean_equiv_diameter_um",
                                json_real(pp->mean_equiv_diameter_px * r->pixel_size_um));
        json_object_set_new(pa, uhpc_seg_phase_names[ph], e);
    }
    json_object_set_new(pa, "dropped_px", json_integer((json_int_t)r->dropped_px));
    json_object_set_new(pa, "unlisted", json_integer((json_int_t)r->unlisted_particles));
    json_object_set_new(o, "particles", pa);
    json_t *pr = json_object();
    json_object_set_new(pr, "nlm", json_boolean(p->do_nlm));
    if (p->do_nlm) {
        json_object_set_new(pr, "sigma", json_real(r->sigma));
        json_object_set_new(pr, "sigma_source",
                            json_string(p->sigma_auto       ? "immerkaer"
                                        : p->nlm.sigma == 0 ? "default (20 grey levels of 8 bit "
                                                              "scaled to the depth)"
                                                            : "given"));
        json_object_set_new(pr, "nlm_mode",
                            json_string(r->nlm.mode == UHPC_NLM_IPOL ? "ipol" : "fiji"));
        json_object_set_new(pr, "nlm_patch", json_integer(2 * r->nlm.patch_radius + 1));
        json_object_set_new(pr, "nlm_search", json_integer(2 * r->nlm.search_radius + 1));
        json_object_set_new(pr, "nlm_h", json_real(r->nlm.h));
        json_object_set_new(pr, "nlm_smoothing", json_real(r->nlm.smoothing));
    }
    json_object_set_new(pr, "bandpass", json_boolean(p->do_bandpass));
    if (p->do_bandpass) {
        json_object_set_new(pr, "bandpass_small_px", json_real(r->filter_small));
        json_object_set_new(pr, "bandpass_large_px", json_real(r->filter_large));
        json_object_set_new(pr, "bandpass_large_source",
                            json_string(p->bandpass.filter_large == 0 ? "image size" : "given"));
        if (p->bandpass.filter_large == 0)
            json_object_set_new(pr, "bandpass_large_fraction", json_real(p->large_fraction));
        json_object_set_new(pr, "bandpass_fft_size", json_integer((json_int_t)r->pad_size));
    }
    json_object_set_new(pr, "autoscale", json_boolean(p->bandpass.autoscale));
    json_object_set_new(pr, "saturation_pct", json_real(p->bandpass.saturation_pct));
    json_object_set_new(pr, "autoscale_range", json_pack("[f,f]", r->lo, r->hi));
    json_object_set_new(pr, "clusters", json_integer(p->clusters));
    json_object_set_new(pr, "material", json_string(p->no_aggregate ? "paste" : "concrete"));
    json_t *mk = json_object();
    if (p->mask)
        json_object_set_new(mk, "mask", json_true());
    if (p->roi[2] > 0)
        json_object_set_new(mk, "roi",
                            json_pack("[I,I,I,I]", (json_int_t)p->roi[0], (json_int_t)p->roi[1],
                                      (json_int_t)p->roi[2], (json_int_t)p->roi[3]));
    if (p->exclude_value_set)
        json_object_set_new(mk, "exclude_value", json_real(p->exclude_value));
    json_object_set_new(pr, "mask", mk);
    json_object_set_new(pr, "min_particle_px", json_real(r->min_particle_px));
    if (p->min_particle_um2 > 0)
        json_object_set_new(pr, "min_particle_um2", json_real(p->min_particle_um2));
    json_object_set_new(pr, "connectivity", json_integer(8));
    json_object_set_new(pr, "exclude_edges", json_boolean(p->exclude_edges));
    if (p->max_particle_px > 0)
        json_object_set_new(pr, "max_particle_px", json_real(p->max_particle_px));
    json_object_set_new(pr, "device", json_string(uhpc_device_name(r->device)));
    json_object_set_new(pr, "png_level", json_integer(p->png_level));
    int th = 1;
#ifdef _OPENMP
    th = omp_get_max_threads();
#endif
    json_object_set_new(pr, "threads", json_integer(th));
    json_object_set_new(o, "parameters", pr);
    json_t *tm = json_object();
    double tot = 0;
    for (int k = 0; k < UHPC_SEG_NTIMES; k++) {
        json_object_set_new(tm, uhpc_seg_time_names[k], json_real(r->timings_s[k]));
        tot += r->timings_s[k];
    }
    json_object_set_new(tm, "total", json_real(tot));
    json_object_set_new(o, "timings_s", tm);
    /* outside the steps: what a user waits for besides them (0 = not measured by this caller) */
    json_t *io = json_object();
    double wtot = 0;
    for (int k = 0; k < 4; k++)
        wtot += r->write_s[k];
    json_object_set_new(io, "read_s", json_real(r->read_s));
    json_object_set_new(io, "gpu_init_s", json_real(r->gpu_init_s));
    json_object_set_new(io, "gpu_wait_s", json_real(r->gpu_wait_s));
    json_object_set_new(io, "write_s", json_real(wtot));
    json_object_set_new(io, "write_labels_tif_s", json_real(r->write_s[0]));
    json_object_set_new(io, "write_overlay_png_s", json_real(r->write_s[1]));
    json_object_set_new(io, "write_histogram_png_s", json_real(r->write_s[2]));
    json_object_set_new(io, "write_particles_csv_s", json_real(r->write_s[3]));
    json_object_set_new(o, "timing", io);
    json_object_set_new(o, "uhpc_version", json_string(uhpc_version()));
    json_object_set_new(o, "git", json_string(uhpc_git_revision()));
    char *s = json_dumps(o, JSON_INDENT(2) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(10));
    json_decref(o);
    return s;
}

/* one CSV line per particle; lines are formatted in parallel chunks (an 8000 x 8000 image has
 * 10^5 or more particles) and written in order */
static size_t particle_line(char *b, size_t cap, const uhpc_particle *q,
                            const uhpc_particle_shape *s, double px_um)
{
    double d = sqrt(4.0 * (double)q->area / M_PI);
    int k = snprintf(b, cap, "%s,%llu,%.4f,%.3f,%.3f,%u,%u,%u,%u,%.4f,%.4f,%.4f,%.4f,%.4f,%d",
                     uhpc_seg_phase_names[q->phase], (unsigned long long)q->area, d, q->cx, q->cy,
                     q->x0, q->y0, q->x1, q->y1, s->perimeter, s->circularity, s->feret,
                     s->min_feret, s->aspect_ratio, s->on_edge);
    if (px_um > 0)
        k += snprintf(b + k, cap - (size_t)k, ",%.6g,%.6g,%.6g,%.6g", q->area * px_um * px_um,
                      d * px_um, s->perimeter * px_um, s->feret * px_um);
    b[k++] = '\n';
    return (size_t)k;
}

static int write_particles_csv(const char *path, const uhpc_segment_result *r)
{
    /* LINE bounds the longest possible line (u64 area, u32 box, shapes, %.6g um fields: < 280
     * chars) */
    enum { CHUNK = 1024, LINE = 320, GROUP = 128 };
    uhpc_out o;
    if (uhpc_out_begin(&o, path))
        return -1;
    FILE *f = fopen(o.tmp_path, "w");
    if (!f) {
        uhpc_out_abort(&o);
        return uhpc_error_set(UHPC_EIO, "%s: cannot create", path);
    }
    int um = r->pixel_size_um > 0;
    fprintf(f,
            "phase,area_px,equiv_diameter_px,cx_px,cy_px,x0,y0,x1,y1,perimeter_px,circularity,"
            "feret_px,min_feret_px,aspect_ratio,on_edge%s\n",
            um ? ",area_um2,equiv_diameter_um,perimeter_um,feret_um" : "");
    const size_t nch = (r->ps.n + CHUNK - 1) / CHUNK;
    char *buf = malloc((size_t)CHUNK * LINE * GROUP);
    size_t len[GROUP];
    int bad = !buf;
    for (size_t g0 = 0; g0 < nch && !bad; g0 += GROUP) {
        size_t ng = nch - g0 < GROUP ? nch - g0 : GROUP;
#pragma omp parallel for schedule(dynamic, 1)
        for (size_t c = 0; c < ng; c++) {
            char *b = buf + c * (size_t)CHUNK * LINE;
            size_t m = 0;
            for (size_t i = (g0 + c) * CHUNK; i < r->ps.n && i < (g0 + c + 1) * CHUNK; i++)
                m += particle_line(b + m, LINE, r->ps.p + i, r->shape + i, r->pixel_size_um);
            len[c] = m;
        }
        for (size_t c = 0; c < ng && !bad; c++)
            bad = fwrite(buf + c * (size_t)CHUNK * LINE, 1, len[c], f) != len[c];
    }
    int nomem = !buf;
    free(buf);
    if (fclose(f) || bad) {
        uhpc_out_abort(&o);
        return uhpc_error_set(nomem ? UHPC_ENOMEM : UHPC_EIO, "%s: write failed", path);
    }
    return uhpc_out_commit(&o);
}

int uhpc_segment_write(const char *dir, const char *image_path, const uhpc_image *img,
                       const uhpc_segment_params *p, uhpc_segment_result *r, uhpc_pathlist *written)
{
    char path[4096];
    double t = uhpc_now();
    snprintf(path, sizeof path, "%s/labels.tif", dir);
    if (uhpc_labels_write_tiff(path, r->labels, r->width, r->height, r->pixel_size_um) ||
        uhpc_pathlist_add(written, path))
        return -1;
    r->write_s[0] = uhpc_now() - t;
    t = uhpc_now();
    snprintf(path, sizeof path, "%s/overlay.png", dir);
    if (uhpc_write_overlay_png(path, img, r->labels, 2048, p->png_level) ||
        uhpc_pathlist_add(written, path))
        return -1;
    r->write_s[1] = uhpc_now() - t;
    t = uhpc_now();
    snprintf(path, sizeof path, "%s/histogram.png", dir);
    if (uhpc_write_histogram_png(path, r->hist, r->nbins, &r->km, p->phase_of) ||
        uhpc_pathlist_add(written, path))
        return -1;
    r->write_s[2] = uhpc_now() - t;
    t = uhpc_now();
    snprintf(path, sizeof path, "%s/particles.csv", dir);
    if (write_particles_csv(path, r) || uhpc_pathlist_add(written, path))
        return -1;
    r->write_s[3] = uhpc_now() - t;
    /* intermediate images on request, float (denoised, bandpassed) or the integer grey levels
     * k-means saw (quantized), each with the pixel size */
    if (r->denoised.data) {
        snprintf(path, sizeof path, "%s/denoised.tif", dir);
        if (uhpc_image_write_tiff_float(path, &r->denoised) || uhpc_pathlist_add(written, path))
            return -1;
    }
    if (r->bandpassed.data) {
        snprintf(path, sizeof path, "%s/bandpassed.tif", dir);
        if (uhpc_image_write_tiff_float(path, &r->bandpassed) || uhpc_pathlist_add(written, path))
            return -1;
    }
    if ((p->save & UHPC_SEG_SAVE_QUANTIZED) && r->grey) {
        uhpc_image q = {0};
        if (uhpc_image_alloc(&q, r->width, r->height, r->bits))
            return -1;
        q.pixel_size_um = r->pixel_size_um;
        for (size_t i = 0; i < r->width * r->height; i++)
            q.data[i] = r->grey[i];
        snprintf(path, sizeof path, "%s/quantized.tif", dir);
        int qrc = uhpc_image_write_tiff(path, &q);
        uhpc_image_free(&q);
        if (qrc || uhpc_pathlist_add(written, path))
            return -1;
    }
    char *js = uhpc_segment_json(image_path, p, r);
    if (!js)
        return uhpc_error_set(UHPC_ENOMEM, "out of memory for segment.json");
    snprintf(path, sizeof path, "%s/segment.json", dir);
    size_t len = strlen(js);
    js = realloc(js, len + 2);
    js[len] = '\n';
    int rc = uhpc_write_file_atomic(path, js, len + 1);
    free(js);
    if (rc || uhpc_pathlist_add(written, path))
        return -1;
    return 0;
}
