/* uhpc stitch, fusion: every mosaic pixel is the weighted mean of the tiles covering it, sampled
 * bilinearly at the sub-pixel positions; the weights fall off towards each tile's border (FIJI's
 * "Linear Blending": per axis a ramp over fraction/2 of the tile size, multiplied, then shaped by
 * (cos((1 - m) pi) + 1) / 2; paper ref. [28]). The mosaic is produced in bands of rows, so that
 * only one band and the tiles crossing it are in memory, and written as TIFF strips (tiled BigTIFF
 * for mosaics beyond classic TIFF). */
#include "stitch_private.h"
#include "uhpc/core.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <tiffio.h>

/* Blending weight of a tile pixel at local coordinate l along an axis of S pixels: FIJI's
 * computeWeight distance max(1, min(l + 1, S - 1 - l)) over round(fraction / 2 * (S - 1)). */
static inline double ramp(double l, size_t S, double blend_px)
{
    double d = fmin(l + 1, (double)S - 1 - l);
    if (d < 1)
        d = 1;
    return d < blend_px ? d / blend_px : 1;
}

static inline double weight(const uhpc_stitch_params *p, double lx, double ly, size_t W, size_t H,
                            double bx, double by)
{
    if (p->blend == UHPC_BLEND_AVERAGE)
        return 1;
    double m = ramp(lx, W, bx) * ramp(ly, H, by);
    if (p->blend == UHPC_BLEND_LINEAR)
        return m > 1e-5 ? m : 1e-5;
    if (m >= 1)
        return 1;
    double w = (cos((1 - m) * M_PI) + 1) / 2;
    return w > 1e-5 ? w : 1e-5; /* FIJI: inside a tile the weight is never 0 */
}

int stitch_fuse_rows(stitch_cache *c, const uhpc_stitch_params *p, const uhpc_stitch_result *r,
                     size_t y0, size_t rows, float *out, float *wsum)
{
    const uhpc_tileset *ts = c->ts;
    const size_t W = ts->width, H = ts->height, MW = r->width;
    const double bx = fmax(1.0, floor(p->blend_fraction * 0.5 * (double)(W - 1) + 0.5));
    const double by = fmax(1.0, floor(p->blend_fraction * 0.5 * (double)(H - 1) + 0.5));
    /* tiles crossing the band: load; tiles wholly above it: free (bands go top to bottom) */
    size_t *act = malloc((ts->n + 1) * sizeof *act), na = 0;
    if (!act)
        return uhpc_error_set(UHPC_ENOMEM, "stitch: out of memory");
    for (size_t i = 0; i < ts->n; i++) {
        double top = r->y[i], bottom = r->y[i] + (double)(H - 1);
        if (bottom < (double)y0) {
            stitch_cache_release(c, i);
            continue;
        }
        if (top > (double)(y0 + rows - 1) || r->x[i] + (double)(W - 1) < 0 ||
            r->x[i] > (double)(MW - 1))
            continue;
        if (stitch_cache_get(c, i)) {
            free(act);
            return -1;
        }
        act[na++] = i;
    }
    memset(out, 0, rows * MW * sizeof *out);
    memset(wsum, 0, rows * MW * sizeof *wsum);
#pragma omp parallel for schedule(dynamic, 4) num_threads(stitch_threads(p))
    for (size_t j = 0; j < rows; j++) {
        const double Y = (double)(y0 + j);
        float *o = out + j * MW, *ws = wsum + j * MW;
        for (size_t k = 0; k < na; k++) {
            size_t i = act[k];
            double ly = Y - r->y[i];
            if (ly < 0 || ly > (double)(H - 1))
                continue;
            const uint16_t *px = c->tile[i].px;
            long iy = (long)floor(ly);
            double fy = ly - (double)iy;
            if (iy >= (long)H - 1)
                iy = (long)H - 2, fy = 1;
            double xa = ceil(r->x[i]), xb = floor(r->x[i] + (double)(W - 1));
            long X0 = xa > 0 ? (long)xa : 0, X1 = xb < (double)(MW - 1) ? (long)xb : (long)MW - 1;
            const uint16_t *r0 = px + (size_t)iy * W, *r1 = r0 + W;
            for (long X = X0; X <= X1; X++) {
                double lx = (double)X - r->x[i];
                long ix = (long)floor(lx);
                double fx = lx - (double)ix;
                if (ix >= (long)W - 1)
                    ix = (long)W - 2, fx = 1;
                if (ix < 0)
                    ix = 0, fx = 0;
                double v = (1 - fy) * ((1 - fx) * r0[ix] + fx * r0[ix + 1]) +
                           fy * ((1 - fx) * r1[ix] + fx * r1[ix + 1]);
                double w = weight(p, lx, ly, W, H, bx, by);
                o[X] += (float)(w * v);
                ws[X] += (float)w;
            }
        }
        for (size_t X = 0; X < MW; X++)
            o[X] = ws[X] > 0 ? o[X] / ws[X] : 0;
    }
    free(act);
    return 0;
}

/* ---- TIFF output: classic TIFF in strips where it fits (4 GiB), which plain ImageJ opens
 * (ImageJ reads neither tiles nor BigTIFF); tiled BigTIFF beyond, for Bio-Formats, libtiff,
 * QuPath. ---- */
#define MOSAIC_ROWS_PER_STRIP 16 /* divides the band height (a multiple of 16) */
static _Thread_local char tiff_msg[512];

static void tiff_err(const char *module, const char *fmt, va_list ap)
{
    if (tiff_msg[0])
        return;
    char m[400];
    vsnprintf(m, sizeof m, fmt, ap);
    snprintf(tiff_msg, sizeof tiff_msg, "%s%s%s", module ? module : "", module ? ": " : "", m);
}

static inline double clampq(double v, double maxv)
{
    v = floor(v + 0.5);
    return v < 0 ? 0 : v > maxv ? maxv : v;
}

int uhpc_stitch_fuse_tiff(const char *path, const uhpc_tileset *ts, const uhpc_stitch_params *p,
                          uhpc_stitch_result *r)
{
    double t0 = uhpc_now();
    const size_t T = p->tiff_tile ? p->tiff_tile : 512, MW = r->width, MH = r->height;
    if (T % 16 || T > 8192)
        return uhpc_error_set(UHPC_EINVAL,
                              "stitch: TIFF tile size %zu must be a multiple of 16 "
                              "up to 8192",
                              T);
    const int bits = ts->bits == 16 ? 16 : 8, bps = bits / 8;
    const double maxv = bits == 16 ? 65535 : 255;
    /* auto: classic below 3.5e9 bytes of pixels, which leaves room for the strip tables and
     * compression that does not pay within the 4 GiB offsets */
    const int big = p->bigtiff > 0 || (p->bigtiff < 0 && (double)MW * (double)MH * bps > 3.5e9);
    if (!big && (double)MW * (double)MH * bps > 4.0e9)
        return uhpc_error_set(UHPC_ETOOBIG,
                              "%s: a %zu x %zu mosaic needs BigTIFF (classic TIFF is limited to "
                              "4 GiB)",
                              path, MW, MH);
    if (MW > UINT32_MAX || MH > UINT32_MAX)
        return uhpc_error_set(UHPC_ETOOBIG, "%s: mosaic %zu x %zu too large for TIFF", path, MW,
                              MH);
    uhpc_out o;
    if (uhpc_out_begin(&o, path))
        return -1;
    stitch_cache c;
    float *band = NULL, *wsum = NULL;
    unsigned char *tb = NULL;
    TIFF *t = NULL;
    int rc = -1;
    if (stitch_cache_init(&c, ts))
        goto fail;
    band = malloc(T * MW * sizeof *band);
    wsum = malloc(T * MW * sizeof *wsum);
    tb = malloc(big ? T * T * (size_t)bps : MOSAIC_ROWS_PER_STRIP * MW * (size_t)bps);
    if (!band || !wsum || !tb) {
        uhpc_error_set(UHPC_ENOMEM, "%s: out of memory for a %zu x %zu fusion band", path, MW, T);
        goto fail;
    }
    tiff_msg[0] = 0;
    TIFFSetErrorHandler(tiff_err);
    TIFFSetWarningHandler(NULL);
    t = TIFFOpen(o.tmp_path, big ? "w8" : "w");
    if (!t) {
        uhpc_error_set(UHPC_EIO, "%s: cannot create TIFF: %s", path, tiff_msg);
        goto fail;
    }
    TIFFSetField(t, TIFFTAG_IMAGEWIDTH, (uint32_t)MW);
    TIFFSetField(t, TIFFTAG_IMAGELENGTH, (uint32_t)MH);
    TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, (uint16_t)bits);
    TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, (uint16_t)1);
    TIFFSetField(t, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
    TIFFSetField(t, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
    TIFFSetField(t, TIFFTAG_SAMPLEFORMAT, SAMPLEFORMAT_UINT);
    if (big) {
        TIFFSetField(t, TIFFTAG_TILEWIDTH, (uint32_t)T);
        TIFFSetField(t, TIFFTAG_TILELENGTH, (uint32_t)T);
    } else
        TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, (uint32_t)MOSAIC_ROWS_PER_STRIP);
    if (TIFFIsCODECConfigured(COMPRESSION_ADOBE_DEFLATE)) {
        TIFFSetField(t, TIFFTAG_COMPRESSION, COMPRESSION_ADOBE_DEFLATE);
        TIFFSetField(t, TIFFTAG_PREDICTOR, PREDICTOR_HORIZONTAL);
    }
    TIFFSetField(t, TIFFTAG_SOFTWARE, "uhpc stitch");
    if (r->pixel_size_um > 0) {
        TIFFSetField(t, TIFFTAG_RESOLUTIONUNIT, RESUNIT_CENTIMETER);
        TIFFSetField(t, TIFFTAG_XRESOLUTION, (float)(10000.0 / r->pixel_size_um));
        TIFFSetField(t, TIFFTAG_YRESOLUTION, (float)(10000.0 / r->pixel_size_um));
    }
    uhpc_progress prog;
    uhpc_progress_start(&prog, "stitch: fusing", (double)MH, uhpc_quiet);
    for (size_t y0 = 0; y0 < MH; y0 += T) {
        if (uhpc_interrupted()) {
            uhpc_error_set(UHPC_EINTERRUPTED, "stitch: interrupted during fusion");
            goto fail;
        }
        size_t rows = MH - y0 < T ? MH - y0 : T;
        if (stitch_fuse_rows(&c, p, r, y0, rows, band, wsum))
            goto fail;
        for (size_t j0 = 0; !big && j0 < rows; j0 += MOSAIC_ROWS_PER_STRIP) {
            size_t sr = rows - j0 < MOSAIC_ROWS_PER_STRIP ? rows - j0 : MOSAIC_ROWS_PER_STRIP;
            for (size_t k = 0; k < sr * MW; k++) {
                double v = clampq(band[j0 * MW + k], maxv);
                if (bits == 8)
                    tb[k] = (uint8_t)v;
                else
                    ((uint16_t *)tb)[k] = (uint16_t)v;
            }
            uint32_t strip = (uint32_t)((y0 + j0) / MOSAIC_ROWS_PER_STRIP);
            if (TIFFWriteEncodedStrip(t, strip, tb, (tmsize_t)(sr * MW * (size_t)bps)) < 0) {
                uhpc_error_set(UHPC_EIO, "%s: write failed at row %zu: %s", path, y0 + j0,
                               tiff_msg[0] ? tiff_msg : "libtiff gave no reason");
                goto fail;
            }
        }
        for (size_t x0 = 0; big && x0 < MW; x0 += T) {
            memset(tb, 0, T * T * (size_t)bps);
            size_t cols = MW - x0 < T ? MW - x0 : T;
            for (size_t j = 0; j < rows; j++)
                for (size_t i = 0; i < cols; i++) {
                    double v = clampq(band[j * MW + x0 + i], maxv);
                    if (bits == 8)
                        tb[j * T + i] = (uint8_t)v;
                    else
                        ((uint16_t *)tb)[j * T + i] = (uint16_t)v;
                }
            if (TIFFWriteTile(t, tb, (uint32_t)x0, (uint32_t)y0, 0, 0) < 0) {
                uhpc_error_set(UHPC_EIO, "%s: write failed at tile %zu,%zu: %s", path, x0, y0,
                               tiff_msg[0] ? tiff_msg : "libtiff gave no reason");
                goto fail;
            }
        }
        uhpc_progress_update(&prog, (double)(y0 + rows));
    }
    uhpc_progress_finish(&prog);
    if (!TIFFFlush(t)) {
        uhpc_error_set(UHPC_EIO, "%s: write failed: %s", path, tiff_msg);
        goto fail;
    }
    TIFFClose(t);
    t = NULL;
    if (uhpc_out_commit(&o))
        goto fail;
    rc = 0;
fail:
    if (t)
        TIFFClose(t);
    if (rc)
        uhpc_out_abort(&o);
    r->peak_bytes[UHPC_STITCH_T_FUSE] =
        c.peak + 2 * T * MW * sizeof(float) +
        (big ? T * T * (size_t)bps : MOSAIC_ROWS_PER_STRIP * MW * (size_t)bps);
    stitch_cache_free(&c);
    free(band);
    free(wsum);
    free(tb);
    r->timings_s[UHPC_STITCH_T_FUSE] = uhpc_now() - t0;
    return rc;
}

int uhpc_stitch_fuse_image(const uhpc_tileset *ts, const uhpc_stitch_params *p,
                           uhpc_stitch_result *r, uhpc_image *out)
{
    double t0 = uhpc_now();
    memset(out, 0, sizeof *out);
    const size_t T = p->tiff_tile ? p->tiff_tile : 512;
    if (uhpc_image_alloc(out, r->width, r->height, ts->bits))
        return -1;
    out->pixel_size_um = r->pixel_size_um;
    stitch_cache c;
    float *wsum = malloc(T * r->width * sizeof *wsum);
    if (!wsum || stitch_cache_init(&c, ts)) {
        free(wsum);
        uhpc_image_free(out);
        return uhpc_error_set(UHPC_ENOMEM, "stitch: out of memory for the fusion");
    }
    const double maxv = ts->bits == 16 ? 65535 : 255;
    int rc = 0;
    for (size_t y0 = 0; y0 < r->height && !rc; y0 += T) {
        size_t rows = r->height - y0 < T ? r->height - y0 : T;
        float *band = out->data + y0 * r->width;
        rc = stitch_fuse_rows(&c, p, r, y0, rows, band, wsum);
        /* the same integers mosaic.tif holds, so that segmenting either gives the same result */
        for (size_t k = 0; !rc && k < rows * r->width; k++)
            band[k] = (float)clampq(band[k], maxv);
    }
    r->peak_bytes[UHPC_STITCH_T_FUSE] =
        c.peak + T * r->width * sizeof(float) + r->width * r->height * sizeof(float);
    stitch_cache_free(&c);
    free(wsum);
    if (rc)
        uhpc_image_free(out);
    r->timings_s[UHPC_STITCH_T_FUSE] = uhpc_now() - t0;
    return rc;
}

/* Row Y of the coverage: 1 where stitch_fuse_rows gives a weight (inside [x, x + W - 1] x
 * [y, y + H - 1] of a tile), 0 where it leaves the uncovered value 0. */
static void coverage_row(const uhpc_tileset *ts, const uhpc_stitch_result *r, size_t Y,
                         uint8_t *row, uint8_t on)
{
    const size_t W = ts->width, H = ts->height, MW = r->width;
    memset(row, 0, MW);
    for (size_t i = 0; i < ts->n; i++) {
        double ly = (double)Y - r->y[i];
        if (ly < 0 || ly > (double)(H - 1))
            continue;
        double xa = ceil(r->x[i]), xb = floor(r->x[i] + (double)(W - 1));
        long X0 = xa > 0 ? (long)xa : 0, X1 = xb < (double)(MW - 1) ? (long)xb : (long)MW - 1;
        if (X1 >= X0)
            memset(row + X0, on, (size_t)(X1 - X0 + 1));
    }
}

void uhpc_stitch_coverage(const uhpc_tileset *ts, const uhpc_stitch_result *r, uint8_t *mask)
{
#pragma omp parallel for schedule(static)
    for (size_t Y = 0; Y < r->height; Y++)
        coverage_row(ts, r, Y, mask + Y * r->width, 1);
}

int uhpc_stitch_write_coverage(const char *path, const uhpc_tileset *ts,
                               const uhpc_stitch_result *r)
{
    const size_t MW = r->width, MH = r->height;
    uhpc_out o;
    if (uhpc_out_begin(&o, path))
        return -1;
    uint8_t *row = malloc(MW ? MW : 1);
    tiff_msg[0] = 0;
    TIFFSetErrorHandler(tiff_err);
    TIFFSetWarningHandler(NULL);
    TIFF *t = row ? TIFFOpen(o.tmp_path, (double)MW * (double)MH > 3.5e9 ? "w8" : "w") : NULL;
    if (!t) {
        free(row);
        uhpc_out_abort(&o);
        return row ? uhpc_error_set(UHPC_EIO, "%s: cannot create TIFF: %s", path, tiff_msg)
                   : uhpc_error_set(UHPC_ENOMEM, "%s: out of memory", path);
    }
    TIFFSetField(t, TIFFTAG_IMAGEWIDTH, (uint32_t)MW);
    TIFFSetField(t, TIFFTAG_IMAGELENGTH, (uint32_t)MH);
    TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, (uint16_t)8);
    TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, (uint16_t)1);
    TIFFSetField(t, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
    TIFFSetField(t, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
    if (TIFFIsCODECConfigured(COMPRESSION_ADOBE_DEFLATE))
        TIFFSetField(t, TIFFTAG_COMPRESSION, COMPRESSION_ADOBE_DEFLATE);
    TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, (uint32_t)64);
    TIFFSetField(t, TIFFTAG_SOFTWARE, "uhpc stitch");
    if (r->pixel_size_um > 0) {
        TIFFSetField(t, TIFFTAG_RESOLUTIONUNIT, RESUNIT_CENTIMETER);
        TIFFSetField(t, TIFFTAG_XRESOLUTION, (float)(10000.0 / r->pixel_size_um));
        TIFFSetField(t, TIFFTAG_YRESOLUTION, (float)(10000.0 / r->pixel_size_um));
    }
    int rc = 0;
    for (size_t Y = 0; Y < MH && !rc; Y++) {
        coverage_row(ts, r, Y, row, 255);
        if (TIFFWriteScanline(t, row, (uint32_t)Y, 0) < 0)
            rc = uhpc_error_set(UHPC_EIO, "%s: write failed: %s", path, tiff_msg);
    }
    TIFFClose(t);
    free(row);
    if (rc) {
        uhpc_out_abort(&o);
        return -1;
    }
    return uhpc_out_commit(&o);
}

int uhpc_stitch_mosaic_to_image(const uhpc_tileset *ts, const uhpc_stitch_params *p,
                                uhpc_image *out, uhpc_stitch_result *res)
{
    uhpc_stitch_result local;
    uhpc_stitch_result *r = res ? res : &local;
    memset(r, 0, sizeof *r);
    int rc = uhpc_stitch_register(ts, p, r) || uhpc_stitch_place(ts, p, r) ||
                     uhpc_stitch_fuse_image(ts, p, r, out)
                 ? -1
                 : 0;
    if (!res || rc)
        uhpc_stitch_result_free(r);
    return rc;
}

size_t uhpc_stitch_memory_estimate(const uhpc_tileset *ts, const uhpc_stitch_params *p)
{
    /* registration: about two rows of tiles (cols + 2 for a grid) as 16-bit + FFT work;
     * fusion: the tiles crossing a band (up to two rows) + the band (value and weight) */
    size_t per_tile = ts->width * ts->height * sizeof(uint16_t);
    size_t cols = ts->cols > 0 ? (size_t)ts->cols : (ts->n < 16 ? ts->n : 16);
    size_t T = p->tiff_tile ? p->tiff_tile : 512;
    double mosaic_w = (double)cols * (double)ts->width;
    size_t reg =
        (cols + 2) * per_tile + (size_t)stitch_threads(p) * ts->width * ts->height * 24 / 5;
    size_t fuse = 2 * cols * per_tile + (size_t)(2 * T * mosaic_w * sizeof(float));
    return reg > fuse ? reg : fuse;
}

void uhpc_stitch_result_free(uhpc_stitch_result *r)
{
    if (!r)
        return;
    free(r->x);
    free(r->y);
    free(r->component);
    free(r->placed_by_layout);
    free(r->link);
    memset(r, 0, sizeof *r);
}
