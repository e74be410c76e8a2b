/* overlay.png (libpng) and histogram.png (cairo). */
#include "uhpc/core.h"
#include "uhpc/imaging.h"

#include <cairo.h>
#include <math.h>
#include <png.h>
#include <stdlib.h>
#include <string.h>

/* phase tint colours (matrix is left untinted so the micrograph shows through) */
static const double tint[UHPC_SEG_NPHASES][4] = {
    {0.10, 0.30, 1.00, 0.60}, /* pore: blue */
    {0.15, 0.80, 0.25, 0.45}, /* aggregate: green */
    {0.00, 0.00, 0.00, 0.00}, /* matrix */
    {1.00, 0.20, 0.15, 0.60}, /* clinker: red */
};

/* outside the analysed area: darkened */
static const double excluded_tint[4] = {0.0, 0.0, 0.0, 0.65};

int uhpc_write_overlay_png(const char *path, const uhpc_image *img, const uint8_t *labels,
                           size_t max_side, int zlib_level)
{
    const size_t W = img->width, H = img->height, m = W > H ? W : H;
    const size_t f = max_side && m > max_side ? (m + max_side - 1) / max_side : 1;
    const size_t ow = (W + f - 1) / f, oh = (H + f - 1) / f;
    const double gs = 1.0 / (img->bits == 16 ? 65535.0 : 255.0);
    unsigned char *rgb = malloc(ow * oh * 3);
    if (!rgb)
        return uhpc_error_set(UHPC_ENOMEM, "%s: out of memory", path);
#pragma omp parallel for schedule(static)
    for (size_t oy = 0; oy < oh; oy++)
        for (size_t ox = 0; ox < ow; ox++) {
            double c[3] = {0, 0, 0};
            size_t cnt = 0;
            for (size_t y = oy * f; y < (oy + 1) * f && y < H; y++)
                for (size_t x = ox * f; x < (ox + 1) * f && x < W; x++) {
                    double g = img->data[y * W + x] * gs;
                    g = g < 0 ? 0 : g > 1 ? 1 : g;
                    const uint8_t l = labels[y * W + x];
                    const double *t = l < 4 ? tint[l] : excluded_tint;
                    for (int k = 0; k < 3; k++)
                        c[k] += g * (1 - t[3]) + t[k] * t[3];
                    cnt++;
                }
            for (int k = 0; k < 3; k++)
                rgb[(oy * ow + ox) * 3 + k] = (unsigned char)lround(255.0 * c[k] / (double)cnt);
        }
    uhpc_out o;
    if (uhpc_out_begin(&o, path)) {
        free(rgb);
        return -1;
    }
    FILE *fp = fopen(o.tmp_path, "wb");
    png_structp p = fp ? png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL) : NULL;
    png_infop pi = p ? png_create_info_struct(p) : NULL;
    if (!pi) {
        if (p)
            png_destroy_write_struct(&p, NULL);
        if (fp)
            fclose(fp);
        free(rgb);
        uhpc_out_abort(&o);
        return uhpc_error_set(UHPC_EIO, "%s: cannot create PNG", path);
    }
    if (setjmp(png_jmpbuf(p))) {
        png_destroy_write_struct(&p, &pi);
        fclose(fp);
        free(rgb);
        uhpc_out_abort(&o);
        return uhpc_error_set(UHPC_EIO, "%s: PNG write failed", path);
    }
    png_init_io(p, fp);
    /* The overlay is a lossless preview: the level trades file size for time only. Measured on
     * a noisy 2000 x 2000 overlay (docs/benchmarks.md): libpng's default (level 6, adaptive row
     * filters) 1.27 s / 7.6 MB, level 1 0.32 s / 6.6 MB, level 1 without row filters 0.22 s /
     * 6.0 MB: the micrograph's noise defeats PNG's prediction filters, so none are used. */
    png_set_compression_level(p, zlib_level < 0 ? 6 : zlib_level > 9 ? 9 : zlib_level);
    png_set_filter(p, PNG_FILTER_TYPE_BASE, PNG_FILTER_NONE);
    png_set_IHDR(p, pi, (png_uint_32)ow, (png_uint_32)oh, 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(p, pi);
    for (size_t y = 0; y < oh; y++)
        png_write_row(p, rgb + y * ow * 3);
    png_write_end(p, pi);
    png_destroy_write_struct(&p, &pi);
    free(rgb);
    if (fclose(fp)) {
        uhpc_out_abort(&o);
        return uhpc_error_set(UHPC_EIO, "%s: write failed", path);
    }
    return uhpc_out_commit(&o);
}

int uhpc_write_histogram_png(const char *path, const uint64_t *hist, size_t nbins,
                             const uhpc_kmeans1d *km, const uint8_t *phase_of)
{
    const int PW = 900, PH = 440, L = 70, R = 20, T = 30, B = 60;
    const double pw = PW - L - R, ph = PH - T - B;
    /* display bins: at most 256 (16-bit histograms are summed in groups) */
    const size_t g = nbins > 256 ? nbins / 256 : 1, nb = nbins / g;
    double *v = calloc(nb, sizeof(double));
    if (!v)
        return uhpc_error_set(UHPC_ENOMEM, "%s: out of memory", path);
    double vmax = 0;
    for (size_t b = 0; b < nbins; b++)
        v[b / g] += (double)hist[b];
    for (size_t b = 0; b < nb; b++)
        vmax = v[b] > vmax ? v[b] : vmax;
    cairo_surface_t *s = cairo_image_surface_create(CAIRO_FORMAT_RGB24, PW, PH);
    cairo_t *cr = cairo_create(s);
    cairo_set_source_rgb(cr, 1, 1, 1);
    cairo_paint(cr);
    const double xs = pw / (double)nbins;
    /* cluster bands */
    for (int q = 0; q < km->k; q++) {
        const double *t = tint[phase_of[q] & 3];
        if (t[3] > 0)
            cairo_set_source_rgba(cr, t[0], t[1], t[2], 0.12);
        else
            cairo_set_source_rgba(cr, 0.5, 0.5, 0.5, 0.08);
        cairo_rectangle(cr, L + km->first[q] * xs, T, (km->last[q] + 1.0 - km->first[q]) * xs, ph);
        cairo_fill(cr);
    }
    cairo_set_source_rgb(cr, 0.2, 0.2, 0.25);
    for (size_t b = 0; b < nb; b++) {
        double hgt = vmax > 0 ? v[b] / vmax * ph : 0;
        cairo_rectangle(cr, L + (double)(b * g) * xs, T + ph - hgt, (double)g * xs, hgt);
    }
    cairo_fill(cr);
    /* boundaries and centres */
    cairo_set_line_width(cr, 1.5);
    for (int q = 0; q + 1 < km->k; q++) {
        double x = L + (km->last[q] + 1.0) * xs;
        cairo_set_source_rgb(cr, 0.85, 0.1, 0.1);
        cairo_move_to(cr, x, T);
        cairo_line_to(cr, x, T + ph);
        cairo_stroke(cr);
    }
    cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr, 12);
    for (int q = 0; q < km->k; q++) {
        double x = L + (km->center[q] + 0.5) * xs;
        cairo_set_source_rgb(cr, 0, 0, 0);
        cairo_move_to(cr, x, T + ph);
        cairo_line_to(cr, x - 5, T + ph + 9);
        cairo_line_to(cr, x + 5, T + ph + 9);
        cairo_close_path(cr);
        cairo_fill(cr);
        char lab[64];
        snprintf(lab, sizeof lab, "%s", uhpc_seg_phase_names[phase_of[q] & 3]);
        cairo_text_extents_t te;
        cairo_text_extents(cr, lab, &te);
        cairo_move_to(cr, x - te.width / 2, T - 10);
        cairo_show_text(cr, lab);
    }
    /* axes */
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_set_line_width(cr, 1);
    cairo_rectangle(cr, L, T, pw, ph);
    cairo_stroke(cr);
    for (int k = 0; k <= 4; k++) {
        double lv = (double)(nbins - 1) * k / 4.0;
        char lab[32];
        snprintf(lab, sizeof lab, "%.0f", lv);
        cairo_move_to(cr, L + (lv + 0.5) * xs - 10, T + ph + 24);
        cairo_show_text(cr, lab);
    }
    cairo_move_to(cr, L + pw / 2 - 120, PH - 12);
    cairo_show_text(cr, "grey level after band-pass and autoscale");
    char ml[64];
    snprintf(ml, sizeof ml, "max %.3g px", vmax);
    cairo_move_to(cr, 4, T + 12);
    cairo_show_text(cr, ml);
    cairo_destroy(cr);
    free(v);
    uhpc_out o;
    if (uhpc_out_begin(&o, path)) {
        cairo_surface_destroy(s);
        return -1;
    }
    cairo_status_t st = cairo_surface_write_to_png(s, o.tmp_path);
    cairo_surface_destroy(s);
    if (st != CAIRO_STATUS_SUCCESS) {
        uhpc_out_abort(&o);
        return uhpc_error_set(UHPC_EIO, "%s: cannot write PNG: %s", path,
                              cairo_status_to_string(st));
    }
    return uhpc_out_commit(&o);
}
