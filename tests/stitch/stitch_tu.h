/* Test helpers for uhpc stitch: tiles cut from a source image at known sub-pixel positions.
 * The sampler here (Keys cubic convolution, a = -0.5) is independent of the stitcher's bilinear
 * fusion, and the source is Gaussian-smoothed first so that sub-pixel sampling is accurate. */
#ifndef UHPC_STITCH_TU_H
#define UHPC_STITCH_TU_H

#include "uhpc/core.h"
#include "uhpc/imaging.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    uint64_t s;
} tu_rng;

static inline double tu_uniform(tu_rng *r) /* [0, 1) (splitmix64) */
{
    uint64_t z = (r->s += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    z ^= z >> 31;
    return (double)(z >> 11) / 9007199254740992.0;
}

static inline double tu_gauss(tu_rng *r)
{
    double u = tu_uniform(r), v = tu_uniform(r);
    return sqrt(-2 * log(u > 1e-300 ? u : 1e-300)) * cos(2 * M_PI * v);
}

/* Separable Gaussian blur (mirror boundaries), in place. */
static inline void tu_blur(uhpc_image *img, double sigma)
{
    int R = (int)ceil(3 * sigma);
    double *k = malloc((size_t)(2 * R + 1) * sizeof *k), s = 0;
    for (int i = -R; i <= R; i++)
        s += k[i + R] = exp(-0.5 * i * i / (sigma * sigma));
    for (int i = 0; i <= 2 * R; i++)
        k[i] /= s;
    size_t W = img->width, H = img->height;
    float *tmp = malloc(W * H * sizeof *tmp);
    for (size_t y = 0; y < H; y++)
        for (size_t x = 0; x < W; x++) {
            double a = 0;
            for (int i = -R; i <= R; i++)
                a += k[i + R] * img->data[y * W + (size_t)uhpc_reflect((long)x + i, (long)W)];
            tmp[y * W + x] = (float)a;
        }
    for (size_t y = 0; y < H; y++)
        for (size_t x = 0; x < W; x++) {
            double a = 0;
            for (int i = -R; i <= R; i++)
                a += k[i + R] * tmp[(size_t)uhpc_reflect((long)y + i, (long)H) * W + x];
            img->data[y * W + x] = (float)a;
        }
    free(tmp);
    free(k);
}

static inline double tu_keys(double t)
{
    t = fabs(t);
    if (t < 1)
        return (1.5 * t - 2.5) * t * t + 1;
    if (t < 2)
        return ((-0.5 * t + 2.5) * t - 4) * t + 2;
    return 0;
}

/* Source value at real position (x, y) (pixel centres at integers), Keys cubic. */
static inline double tu_sample(const uhpc_image *s, double x, double y)
{
    long ix = (long)floor(x), iy = (long)floor(y);
    double fx = x - (double)ix, fy = y - (double)iy, v = 0;
    if (ix >= 1 && iy >= 1 && ix + 2 < (long)s->width && iy + 2 < (long)s->height) {
        double wx[4], wy[4];
        for (int i = 0; i < 4; i++)
            wx[i] = tu_keys(i - 1 - fx), wy[i] = tu_keys(i - 1 - fy);
        const float *p = s->data + (size_t)(iy - 1) * s->width + (size_t)(ix - 1);
        for (int j = 0; j < 4; j++, p += s->width)
            v += wy[j] * (wx[0] * p[0] + wx[1] * p[1] + wx[2] * p[2] + wx[3] * p[3]);
        return v;
    }
    for (int j = -1; j <= 2; j++) {
        double wy = tu_keys(j - fy), row = 0;
        long yy = uhpc_reflect(iy + j, (long)s->height);
        for (int i = -1; i <= 2; i++)
            row += tu_keys(i - fx) *
                   s->data[(size_t)yy * s->width + (size_t)uhpc_reflect(ix + i, (long)s->width)];
        v += wy * row;
    }
    return v;
}

/* Tile of w x h whose pixel (0, 0) is the source at (x0, y0); noise sigma and brightness
 * offset in grey levels; values rounded and clamped to 8 bits. */
static inline void tu_cut(const uhpc_image *s, double x0, double y0, size_t w, size_t h,
                          double noise, double offset, tu_rng *rng, uhpc_image *t)
{
    uhpc_image_alloc(t, w, h, 8);
    for (size_t y = 0; y < h; y++)
        for (size_t x = 0; x < w; x++) {
            double v = tu_sample(s, x0 + (double)x, y0 + (double)y) + offset;
            if (noise > 0)
                v += noise * tu_gauss(rng);
            v = floor(v + 0.5);
            t->data[y * w + x] = (float)(v < 0 ? 0 : v > 255 ? 255 : v);
        }
}

/* Smoothed synthetic BSE source (uhpc_image_synthetic without its own noise). */
static inline int tu_source(size_t w, size_t h, uint64_t seed, uhpc_image *src)
{
    uhpc_synthetic_params sp;
    uhpc_synthetic_defaults(&sp);
    sp.width = w;
    sp.height = h;
    sp.seed = seed;
    sp.noise_sigma = 0;
    sp.gradient = 10;
    if (uhpc_image_synthetic(&sp, src, NULL, NULL))
        return -1;
    tu_blur(src, 1.2);
    return 0;
}

#endif
