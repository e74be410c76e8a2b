/* Binder property field: a local clinker ratio per binder particle (constant, from a label image,
 * or a Gaussian random field). The damage-mapping stage turns it into per-bond damaging factors
 * (paper Section 6: more unhydrated clinker -> higher fatigue resistance). */
#include "geom_internal.h"
#include "uhpc/core.h"

#include <fftw3.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <tiffio.h>

#define CLINKER_LABEL 3

int uhpc_clinker_parse(const char *text, uhpc_clinker_spec *c)
{
    memset(c, 0, sizeof *c);
    char tail;
    if (!strncmp(text, "const:", 6)) {
        if (sscanf(text + 6, "%lf%c", &c->value, &tail) != 1)
            return uhpc_error_set(UHPC_EINVAL, "clinker field \"%s\": expected const:VALUE", text);
        if (!(c->value >= 0 && c->value <= 1))
            return uhpc_error_set(UHPC_ERANGE, "clinker field \"%s\": ratio must be in [0, 1]",
                                  text);
        c->mode = UHPC_CLINKER_CONST;
        return 0;
    }
    if (!strncmp(text, "grf:", 4)) {
        double corr;
        if (sscanf(text + 4, "%lf,%lf,%lf%c", &c->mean, &c->sd, &corr, &tail) != 3)
            return uhpc_error_set(
                UHPC_EINVAL, "clinker field \"%s\": expected grf:MEAN,SD,CORRELATION_MM", text);
        if (!(c->mean >= 0 && c->mean <= 1) || !(c->sd >= 0) || !(corr > 0))
            return uhpc_error_set(UHPC_ERANGE,
                                  "clinker field \"%s\": need 0 <= MEAN <= 1, SD >= 0 and "
                                  "CORRELATION_MM > 0",
                                  text);
        c->corr = corr * 1e-3;
        c->mode = UHPC_CLINKER_GRF;
        return 0;
    }
    if (!strncmp(text, "image:", 6)) {
        const char *p = text + 6, *comma = strrchr(p, ',');
        size_t len = strlen(p);
        c->image_mode = UHPC_CLINKER_EXTRUDE;
        const char *opt = NULL;
        if (comma && (!strcmp(comma + 1, "extrude") || !strncmp(comma + 1, "patches", 7))) {
            len = (size_t)(comma - p);
            opt = comma + 1;
        }
        if (len == 0 || len >= sizeof c->image)
            return uhpc_error_set(UHPC_EINVAL, "clinker field \"%s\": expected image:FILE[,...]",
                                  text);
        memcpy(c->image, p, len);
        c->image[len] = 0;
        if (opt && !strncmp(opt, "patches", 7)) {
            double pm = 2.0;
            if (opt[7] == ':' && (sscanf(opt + 8, "%lf%c", &pm, &tail) != 1 || !(pm > 0)))
                return uhpc_error_set(UHPC_EINVAL,
                                      "clinker field \"%s\": expected patches:EDGE_MM with "
                                      "EDGE_MM > 0",
                                      text);
            if (opt[7] != ':' && opt[7] != 0)
                return uhpc_error_set(UHPC_EINVAL,
                                      "clinker field \"%s\": expected patches or "
                                      "patches:EDGE_MM",
                                      text);
            c->image_mode = UHPC_CLINKER_PATCHES;
            c->patch = pm * 1e-3;
        }
        c->mode = UHPC_CLINKER_IMAGE;
        return 0;
    }
    return uhpc_error_set(UHPC_EINVAL,
                          "clinker field \"%s\": expected const:V, image:FILE[,extrude|,patches"
                          "[:MM]] or grf:MEAN,SD,CORR_MM",
                          text);
}

static void tiff_quiet(const char *m, const char *f, va_list ap)
{
    (void)m;
    (void)f;
    (void)ap;
}

/* 8-bit single-channel label TIFF (uhpc segment's labels.tif) -> w x h bytes, labels 0..3 and
 * 255 outside the analysed area (not clinker). */
static int read_labels(const char *path, uint8_t **img, int *w, int *h)
{
    *img = NULL;
    FILE *probe = fopen(path, "rb");
    if (!probe)
        return uhpc_error_set(UHPC_ENOTFOUND, "%s: no such file", path);
    fclose(probe);
    TIFFSetErrorHandler(tiff_quiet);
    TIFFSetWarningHandler(tiff_quiet);
    TIFF *t = TIFFOpen(path, "r");
    if (!t)
        return uhpc_error_set(UHPC_EFORMAT, "%s: not a readable TIFF file", path);
    uint32_t W = 0, H = 0;
    uint16_t bps = 0, spp = 1, planar = PLANARCONFIG_CONTIG;
    TIFFGetField(t, TIFFTAG_IMAGEWIDTH, &W);
    TIFFGetField(t, TIFFTAG_IMAGELENGTH, &H);
    TIFFGetField(t, TIFFTAG_BITSPERSAMPLE, &bps);
    TIFFGetFieldDefaulted(t, TIFFTAG_SAMPLESPERPIXEL, &spp);
    TIFFGetFieldDefaulted(t, TIFFTAG_PLANARCONFIG, &planar);
    if (bps != 8 || spp != 1 || W == 0 || H == 0) {
        TIFFClose(t);
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: %u x %u, %u bits x %u samples; expected an 8-bit single-channel "
                              "label image",
                              path, W, H, bps, spp);
    }
    uint8_t *p = malloc((size_t)W * H);
    if (!p) {
        TIFFClose(t);
        return uhpc_error_set(UHPC_ENOMEM, "%s: out of memory for %u x %u labels", path, W, H);
    }
    for (uint32_t row = 0; row < H; row++)
        if (TIFFReadScanline(t, p + (size_t)row * W, row, 0) < 0) {
            TIFFClose(t);
            free(p);
            return uhpc_error_set(UHPC_EFORMAT, "%s: cannot read row %u", path, row);
        }
    TIFFClose(t);
    for (size_t i = 0; i < (size_t)W * H; i++)
        if (p[i] > 3 && p[i] != 255) { /* 255: outside uhpc segment's analysed area */
            uhpc_error_set(UHPC_EFORMAT,
                           "%s: pixel (%zu, %zu) has label %d; expected labels 0..3 (3 = clinker) "
                           "or 255 (not analysed)",
                           path, i % W, i / W, p[i]);
            free(p);
            return -1;
        }
    *img = p;
    *w = (int)W;
    *h = (int)H;
    return 0;
}

/* Clinker fraction of the pixels whose centres fall in the disc of radius rp (pixels) around
 * (u, v) (pixel coordinates, periodic when wrap); the pixel under the centre when none does. */
static double footprint(const uint8_t *img, int w, int h, double u, double v, double ru, double rv,
                        int wrap)
{
    int i0 = (int)floor(u - ru), i1 = (int)ceil(u + ru), j0 = (int)floor(v - rv),
        j1 = (int)ceil(v + rv);
    size_t in = 0, cl = 0;
    for (int j = j0; j <= j1; j++)
        for (int i = i0; i <= i1; i++) {
            double du = (i + 0.5 - u) / ru, dv = (j + 0.5 - v) / rv;
            if (du * du + dv * dv > 1)
                continue;
            int ii = i, jj = j;
            if (wrap) {
                ii = ((ii % w) + w) % w;
                jj = ((jj % h) + h) % h;
            } else if (ii < 0 || jj < 0 || ii >= w || jj >= h)
                continue;
            in++;
            cl += img[(size_t)jj * w + ii] == CLINKER_LABEL;
        }
    if (in)
        return (double)cl / in;
    int ii = (int)floor(u), jj = (int)floor(v);
    if (wrap) {
        ii = ((ii % w) + w) % w;
        jj = ((jj % h) + h) % h;
    }
    ii = ii < 0 ? 0 : ii >= w ? w - 1 : ii;
    jj = jj < 0 ? 0 : jj >= h ? h - 1 : jj;
    return img[(size_t)jj * w + ii] == CLINKER_LABEL;
}

static void box_xy(const uhpc_scene *s, double lo[3], double hi[3])
{
    double X = s->dims[0], Y = s->shape == UHPC_SPECIMEN_CYLINDER ? s->dims[0] : s->dims[1];
    lo[0] = -0.5 * X;
    hi[0] = 0.5 * X;
    lo[1] = -0.5 * Y;
    hi[1] = 0.5 * Y;
    lo[2] = s->z_bottom;
    hi[2] = s->z_top;
}

static int apply_image(uhpc_scene *s, const uhpc_clinker_spec *c, gsl_rng *r)
{
    uint8_t *img = NULL;
    int w = 0, h = 0;
    if (read_labels(c->image, &img, &w, &h))
        return -1;
    double lo[3], hi[3];
    box_xy(s, lo, hi);
    if (c->image_mode == UHPC_CLINKER_EXTRUDE) {
        /* the image is stretched over the cross-section's bounding square and extruded along
         * z; image row 0 is the top edge (largest y) */
        double sx = w / (hi[0] - lo[0]), sy = h / (hi[1] - lo[1]);
        for (size_t i = 0; i < s->np; i++) {
            if (s->phase[i] != UHPC_PHASE_BINDER)
                continue;
            double u = (s->pos[3 * i] - lo[0]) * sx, v = (hi[1] - s->pos[3 * i + 1]) * sy;
            s->clinker[i] = footprint(img, w, h, u, v, s->radius[i] * sx, s->radius[i] * sy, 0);
        }
        free(img);
        return 0;
    }
    /* patches: cubes of edge P; each shows the whole image (pixel size P / w) shifted by a random
     * periodic offset and turned by one of the 8 square symmetries */
    double P = c->patch;
    int np[3];
    for (int k = 0; k < 3; k++)
        np[k] = (int)floor((hi[k] - lo[k]) / P) + 1;
    size_t npatch = (size_t)np[0] * np[1] * np[2];
    double *ofs = malloc(npatch * 2 * sizeof(double));
    int *sym = malloc(npatch * sizeof(int));
    if (!ofs || !sym) {
        free(img);
        free(ofs);
        free(sym);
        return uhpc_error_set(UHPC_ENOMEM, "out of memory for %zu clinker patches", npatch);
    }
    for (size_t p = 0; p < npatch; p++) {
        ofs[2 * p] = gsl_rng_uniform(r) * w;
        ofs[2 * p + 1] = gsl_rng_uniform(r) * h;
        sym[p] = (int)gsl_rng_uniform_int(r, 8);
    }
    double sc = w / P;
    for (size_t i = 0; i < s->np; i++) {
        if (s->phase[i] != UHPC_PHASE_BINDER)
            continue;
        int q[3];
        double loc[3];
        for (int k = 0; k < 3; k++) {
            q[k] = (int)floor((s->pos[3 * i + k] - lo[k]) / P);
            q[k] = q[k] < 0 ? 0 : q[k] >= np[k] ? np[k] - 1 : q[k];
            loc[k] = (s->pos[3 * i + k] - lo[k] - q[k] * P) / P; /* 0..1 inside the patch */
        }
        size_t p = ((size_t)q[2] * np[1] + q[1]) * np[0] + q[0];
        double a = loc[0], b = loc[1], t;
        if (sym[p] & 4) /* mirror */
            a = 1 - a;
        for (int k = 0; k < (sym[p] & 3); k++) { /* quarter turns */
            t = a;
            a = 1 - b;
            b = t;
        }
        double u = a * w + ofs[2 * p], v = b * w + ofs[2 * p + 1];
        s->clinker[i] = footprint(img, w, h, u, v, s->radius[i] * sc, s->radius[i] * sc, 1);
    }
    free(ofs);
    free(sym);
    free(img);
    return 0;
}

/* Gaussian random field with covariance sd^2 exp(-r^2 / corr^2): white noise on a periodic grid
 * (padded by 3 correlation lengths, so the wrap-around adds no correlation inside the specimen)
 * convolved by FFT with the kernel exp(-2 r^2 / corr^2), whose self-convolution has that shape;
 * the discrete kernel is normalised to unit energy so the field has unit variance exactly. */
static int apply_grf(uhpc_scene *s, const uhpc_clinker_spec *c, gsl_rng *r)
{
    double lo[3], hi[3], L = c->corr;
    box_xy(s, lo, hi);
    double pad = 3 * L, ext[3], vol = 1;
    for (int k = 0; k < 3; k++) {
        lo[k] -= pad;
        ext[k] = hi[k] - lo[k] + pad;
        vol *= ext[k];
    }
    double hg = fmax(L / 4, cbrt(vol / (double)(1 << 24)));
    if (hg > L / 1.5)
        return uhpc_error_set(UHPC_ETOOBIG,
                              "clinker random field: correlation length %g mm is too small for "
                              "this specimen (grid would exceed 2^24 points at %g mm spacing)",
                              L * 1e3, L / 1.5 * 1e3);
    int n[3];
    for (int k = 0; k < 3; k++)
        n[k] = (int)ceil(ext[k] / hg) + 1;
    size_t N = (size_t)n[0] * n[1] * n[2], nh = (size_t)n[0] * n[1] * (n[2] / 2 + 1);
    double *noise = fftw_alloc_real(N), *ker = fftw_alloc_real(N);
    fftw_complex *Fn = fftw_alloc_complex(nh), *Fk = fftw_alloc_complex(nh);
    int rc = -1;
    if (!noise || !ker || !Fn || !Fk) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory for the clinker random field (%zu points)", N);
        goto done;
    }
    /* row-major n[0] x n[1] x n[2] (x slowest) */
    double e2 = 0;
    for (int i = 0; i < n[0]; i++)
        for (int j = 0; j < n[1]; j++)
            for (int k = 0; k < n[2]; k++) {
                double dx = (i <= n[0] / 2 ? i : i - n[0]) * hg;
                double dy = (j <= n[1] / 2 ? j : j - n[1]) * hg;
                double dz = (k <= n[2] / 2 ? k : k - n[2]) * hg;
                double v = exp(-2 * (dx * dx + dy * dy + dz * dz) / (L * L));
                ker[((size_t)i * n[1] + j) * n[2] + k] = v;
                e2 += v * v;
            }
    for (size_t t = 0; t < N; t++) {
        ker[t] /= sqrt(e2);
        noise[t] = gsl_ran_gaussian_ziggurat(r, 1.0);
    }
    fftw_plan pn = fftw_plan_dft_r2c_3d(n[0], n[1], n[2], noise, Fn, FFTW_ESTIMATE);
    fftw_plan pk = fftw_plan_dft_r2c_3d(n[0], n[1], n[2], ker, Fk, FFTW_ESTIMATE);
    fftw_plan pb = fftw_plan_dft_c2r_3d(n[0], n[1], n[2], Fn, noise, FFTW_ESTIMATE);
    if (!pn || !pk || !pb) {
        uhpc_error_set(UHPC_EINTERNAL, "FFTW could not plan a %d x %d x %d transform", n[0], n[1],
                       n[2]);
        goto done;
    }
    fftw_execute(pn);
    fftw_execute(pk);
    for (size_t t = 0; t < nh; t++) {
        double a = Fn[t][0], b = Fn[t][1], cc = Fk[t][0], d = Fk[t][1];
        Fn[t][0] = (a * cc - b * d) / N;
        Fn[t][1] = (a * d + b * cc) / N;
    }
    fftw_execute(pb);
    fftw_destroy_plan(pn);
    fftw_destroy_plan(pk);
    fftw_destroy_plan(pb);
    for (size_t i = 0; i < s->np; i++) {
        if (s->phase[i] != UHPC_PHASE_BINDER)
            continue;
        /* trilinear interpolation of the grid field */
        double g[3], w[3];
        int q[3];
        for (int k = 0; k < 3; k++) {
            g[k] = (s->pos[3 * i + k] - lo[k]) / hg;
            q[k] = (int)floor(g[k]);
            q[k] = q[k] < 0 ? 0 : q[k] > n[k] - 2 ? n[k] - 2 : q[k];
            w[k] = g[k] - q[k];
        }
        double f = 0;
        for (int a = 0; a < 2; a++)
            for (int b = 0; b < 2; b++)
                for (int e = 0; e < 2; e++)
                    f += (a ? w[0] : 1 - w[0]) * (b ? w[1] : 1 - w[1]) * (e ? w[2] : 1 - w[2]) *
                         noise[((size_t)(q[0] + a) * n[1] + (q[1] + b)) * n[2] + (q[2] + e)];
        double val = c->mean + c->sd * f;
        s->clinker[i] = val < 0 ? 0 : val > 1 ? 1 : val; /* a ratio: clipped to [0, 1] */
    }
    rc = 0;
done:
    fftw_free(noise);
    fftw_free(ker);
    fftw_free(Fn);
    fftw_free(Fk);
    return rc;
}

int uhpc_clinker_apply(uhpc_scene *s, const uhpc_clinker_spec *c, uint64_t seed)
{
    for (size_t i = 0; i < s->np; i++)
        s->clinker[i] = NAN;
    if (c->mode == UHPC_CLINKER_NONE)
        return 0;
    if (c->mode == UHPC_CLINKER_CONST) {
        for (size_t i = 0; i < s->np; i++)
            if (s->phase[i] == UHPC_PHASE_BINDER)
                s->clinker[i] = c->value;
        return 0;
    }
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    if (!r)
        return uhpc_error_set(UHPC_ENOMEM, "out of memory");
    gsl_rng_set(r, (unsigned long)uhpc_stream_seed(seed, UHPC_STREAM_CLINKER));
    int rc = c->mode == UHPC_CLINKER_IMAGE ? apply_image(s, c, r) : apply_grf(s, c, r);
    gsl_rng_free(r);
    return rc;
}
