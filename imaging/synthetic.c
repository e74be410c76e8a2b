/* Synthetic BSE-like images with known phase areas: irregular aggregate, clinker and pore grains in
 * a hydrated matrix, a smooth brightness gradient (the imperfectly plan-parallel surface the
 * paper's band-pass removes) and Gaussian noise. Used by the tests (known clinker ratio), the
 * benchmark and the bundled example (free of licence problems, unlike the real micrographs). */
#include "uhpc/core.h"
#include "uhpc/imaging.h"

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

void uhpc_synthetic_defaults(uhpc_synthetic_params *p)
{
    memset(p, 0, sizeof *p);
    p->width = p->height = 1024;
    p->seed = 1;
    p->bits = 8;
    p->level[UHPC_SEG_PORE] = 35;
    p->level[UHPC_SEG_AGGREGATE] = 95;
    p->level[UHPC_SEG_MATRIX] = 150;
    p->level[UHPC_SEG_CLINKER] = 205;
    p->target[UHPC_SEG_PORE] = 0.02;
    p->target[UHPC_SEG_AGGREGATE] = 0.30;
    p->target[UHPC_SEG_CLINKER] = 0.10;
    p->scale = 1.5;
    p->noise_sigma = 20;
    p->gradient = 30;
}

typedef struct {
    double r0, a3, a5, p3, p5;
} grain;

static double grain_r(const grain *g, double th)
{
    return g->r0 * (1 + g->a3 * cos(3 * th + g->p3) + g->a5 * cos(5 * th + g->p5));
}

/* Try to place one grain of `phase` at a random spot where it and a gap around it lie in matrix. */
static size_t place(uint8_t *lab, size_t W, size_t H, gsl_rng *rng, uint8_t phase, double rmin,
                    double rmax, double gap)
{
    grain g = {rmin + (rmax - rmin) * gsl_rng_uniform(rng), 0.12 * gsl_rng_uniform(rng),
               0.06 * gsl_rng_uniform(rng), 2 * M_PI * gsl_rng_uniform(rng),
               2 * M_PI * gsl_rng_uniform(rng)};
    double cx = gsl_rng_uniform(rng) * (double)W, cy = gsl_rng_uniform(rng) * (double)H;
    double ext = g.r0 * 1.2 + gap;
    long x0 = (long)floor(cx - ext), x1 = (long)ceil(cx + ext);
    long y0 = (long)floor(cy - ext), y1 = (long)ceil(cy + ext);
    for (int pass = 0; pass < 2; pass++) {
        size_t area = 0;
        for (long y = y0; y <= y1; y++)
            for (long x = x0; x <= x1; x++) {
                if (x < 0 || y < 0 || x >= (long)W || y >= (long)H)
                    continue;
                double dx = x + 0.5 - cx, dy = y + 0.5 - cy, d = hypot(dx, dy);
                double r = grain_r(&g, atan2(dy, dx));
                if (pass == 0) {
                    if (d <= r + gap && lab[(size_t)y * W + x] != UHPC_SEG_MATRIX)
                        return 0;
                } else if (d <= r) {
                    lab[(size_t)y * W + x] = phase;
                    area++;
                }
            }
        if (pass == 1)
            return area;
    }
    return 0;
}

int uhpc_image_synthetic(const uhpc_synthetic_params *p, uhpc_image *img, uint8_t *truth,
                         double fraction[UHPC_SEG_NPHASES])
{
    memset(img, 0, sizeof *img);
    if (p->width < 16 || p->height < 16 || p->width > 65536 || p->height > 65536)
        return uhpc_error_set(UHPC_EINVAL,
                              "synthetic image %zu x %zu: expected 16 .. 65536 pixels a side",
                              p->width, p->height);
    /* parameters reach integer pixel values: finite and bounded (docs/segment.md) */
    if (!(p->noise_sigma >= 0 && p->noise_sigma <= 255) || !(fabs(p->gradient) <= 255) ||
        !(p->scale >= 0 && p->scale <= 1e4))
        return uhpc_error_set(UHPC_EINVAL,
                              "synthetic image: noise %g, gradient %g, scale %g: expected noise "
                              "0 .. 255, |gradient| <= 255, scale 0 .. 1e4",
                              p->noise_sigma, p->gradient, p->scale);
    if (p->bits != 8 && p->bits != 16)
        return uhpc_error_set(UHPC_EINVAL, "synthetic image: bits %d, expected 8 or 16", p->bits);
    const size_t W = p->width, H = p->height, n = W * H;
    uint8_t *lab = truth ? truth : malloc(n);
    if (!lab)
        return uhpc_error_set(UHPC_ENOMEM, "synthetic image: out of memory");
    memset(lab, UHPC_SEG_MATRIX, n);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, (unsigned long)p->seed);
    const double s = p->scale > 0 ? p->scale : 1;
    struct {
        uint8_t phase;
        double rmin, rmax, gap;
    } kinds[3] = {{UHPC_SEG_AGGREGATE, 12 * s, 30 * s, 4 * s},
                  {UHPC_SEG_CLINKER, 3.5 * s, 10 * s, 3 * s},
                  {UHPC_SEG_PORE, 5 * s, 10 * s, 3 * s}};
    for (int k = 0; k < 3; k++) {
        double want = p->target[kinds[k].phase] * (double)n, have = 0;
        size_t fails = 0;
        while (have < want && fails < 20000) {
            size_t a =
                place(lab, W, H, rng, kinds[k].phase, kinds[k].rmin, kinds[k].rmax, kinds[k].gap);
            if (a)
                have += (double)a, fails = 0;
            else
                fails++;
        }
    }
    if (uhpc_image_alloc(img, W, H, p->bits)) {
        gsl_rng_free(rng);
        if (!truth)
            free(lab);
        return -1;
    }
    const double unit = p->bits == 16 ? 257.0 : 1.0, maxv = p->bits == 16 ? 65535.0 : 255.0;
    /* smooth gradient: a tilted plane plus a gentle bowl, scaled to peak-to-peak `gradient` */
    double gmin = 1e300, gmax = -1e300;
#define GRAD(u, v)                                                                                 \
    (0.6 * (u) + 0.4 * (v) + 0.5 * ((u)-0.3) * ((u)-0.3) + 0.3 * ((v)-0.6) * ((v)-0.6))
    for (size_t y = 0; y < H; y += (H - 1 > 64 ? (H - 1) / 64 : 1))
        for (size_t x = 0; x < W; x += (W - 1 > 64 ? (W - 1) / 64 : 1)) {
            double g = GRAD(x / (double)(W - 1), y / (double)(H - 1));
            gmin = g < gmin ? g : gmin;
            gmax = g > gmax ? g : gmax;
        }
    const double gs = gmax > gmin ? p->gradient / (gmax - gmin) : 0;
    for (size_t y = 0; y < H; y++)
        for (size_t x = 0; x < W; x++) {
            double g = (GRAD(x / (double)(W - 1), y / (double)(H - 1)) - (gmin + gmax) / 2) * gs;
            double v =
                p->level[lab[y * W + x]] + g + gsl_ran_gaussian_ziggurat(rng, p->noise_sigma);
            v = floor(v * unit + 0.5);
            img->data[y * W + x] = (float)(v < 0 ? 0 : v > maxv ? maxv : v);
        }
#undef GRAD
    gsl_rng_free(rng);
    if (fraction) {
        uint64_t cnt[UHPC_SEG_NPHASES] = {0};
        for (size_t i = 0; i < n; i++)
            cnt[lab[i]]++;
        for (int k = 0; k < UHPC_SEG_NPHASES; k++)
            fraction[k] = (double)cnt[k] / (double)n;
    }
    if (!truth)
        free(lab);
    return 0;
}
