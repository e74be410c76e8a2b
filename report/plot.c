/* Plotting layer on cairo: see plot.h. */
#include "plot.h"
#include "uhpc/core.h"

#include <cairo-svg.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const prgb PLOT_BLACK = {0, 0, 0, 1};
const prgb PLOT_GREY = {0.45, 0.45, 0.45, 1};
const prgb PLOT_LIGHTGREY = {0.85, 0.85, 0.85, 1};
const prgb PLOT_WHITE = {1, 1, 1, 1};

prgb plot_color(int k)
{
    static const double c[][3] = {
        {0.000, 0.447, 0.698}, {0.835, 0.369, 0.000}, {0.000, 0.620, 0.451}, {0.800, 0.475, 0.655},
        {0.902, 0.624, 0.000}, {0.337, 0.706, 0.914}, {0.941, 0.894, 0.259}, {0.000, 0.000, 0.000}};
    int i = ((k % 8) + 8) % 8;
    prgb r = {c[i][0], c[i][1], c[i][2], 1};
    return r;
}

prgb plot_cmap(double t)
{
    /* viridis sampled at 9 points (matplotlib's table), linearly interpolated */
    static const double v[9][3] = {
        {0.267, 0.005, 0.329}, {0.279, 0.175, 0.483}, {0.230, 0.322, 0.546},
        {0.173, 0.449, 0.558}, {0.128, 0.567, 0.551}, {0.153, 0.680, 0.510},
        {0.365, 0.785, 0.387}, {0.678, 0.864, 0.190}, {0.993, 0.906, 0.144}};
    if (!isfinite(t))
        t = 0;
    t = t < 0 ? 0 : t > 1 ? 1 : t;
    double s = t * 8;
    int i = (int)floor(s);
    if (i >= 8)
        i = 7;
    double f = s - i;
    prgb r = {v[i][0] + f * (v[i + 1][0] - v[i][0]), v[i][1] + f * (v[i + 1][1] - v[i][1]),
              v[i][2] + f * (v[i + 1][2] - v[i][2]), 1};
    return r;
}

static void setc(cairo_t *cr, prgb c)
{
    cairo_set_source_rgba(cr, c.r, c.g, c.b, c.a);
}

/* ---- output ---- */

typedef struct {
    unsigned char *d;
    size_t n, cap;
    int bad;
} membuf;

static cairo_status_t mem_write(void *closure, const unsigned char *data, unsigned int len)
{
    membuf *m = closure;
    if (m->n + len > m->cap) {
        size_t nc = m->cap ? m->cap : 65536;
        while (nc < m->n + len)
            nc *= 2;
        unsigned char *nd = realloc(m->d, nc);
        if (!nd) {
            m->bad = 1;
            return CAIRO_STATUS_WRITE_ERROR;
        }
        m->d = nd;
        m->cap = nc;
    }
    memcpy(m->d + m->n, data, len);
    m->n += len;
    return CAIRO_STATUS_SUCCESS;
}

int plot_write(const char *dir, const char *name, int w, int h, plot_draw_fn fn, void *ctx,
               unsigned char **png, size_t *png_n)
{
    char path[4096];
    membuf mp = {0}, ms = {0};
    cairo_surface_t *s = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, w, h);
    cairo_t *cr = cairo_create(s);
    fn(cr, w, h, ctx);
    cairo_status_t st = cairo_status(cr);
    cairo_destroy(cr);
    if (st == CAIRO_STATUS_SUCCESS)
        st = cairo_surface_write_to_png_stream(s, mem_write, &mp);
    cairo_surface_destroy(s);
    if (st != CAIRO_STATUS_SUCCESS || mp.bad) {
        free(mp.d);
        return uhpc_error_set(UHPC_EINTERNAL, "figure %s: cairo PNG rendering failed: %s", name,
                              cairo_status_to_string(st));
    }
    s = cairo_svg_surface_create_for_stream(mem_write, &ms, w, h);
    cr = cairo_create(s);
    fn(cr, w, h, ctx);
    st = cairo_status(cr);
    cairo_destroy(cr);
    cairo_surface_finish(s);
    if (st == CAIRO_STATUS_SUCCESS)
        st = cairo_surface_status(s);
    cairo_surface_destroy(s);
    if (st != CAIRO_STATUS_SUCCESS || ms.bad) {
        free(mp.d);
        free(ms.d);
        return uhpc_error_set(UHPC_EINTERNAL, "figure %s: cairo SVG rendering failed: %s", name,
                              cairo_status_to_string(st));
    }
    snprintf(path, sizeof path, "%s/%s.png", dir, name);
    int rc = uhpc_write_file_atomic(path, mp.d, mp.n);
    snprintf(path, sizeof path, "%s/%s.svg", dir, name);
    if (!rc)
        rc = uhpc_write_file_atomic(path, ms.d, ms.n);
    free(ms.d);
    if (!rc && png) {
        *png = mp.d;
        *png_n = mp.n;
    } else {
        free(mp.d);
    }
    return rc;
}

/* ---- text ---- */

double plot_font(double w, double h)
{
    double m = w < h ? w : h;
    return 13.0 * m / 520.0;
}

void plot_background(cairo_t *cr, double w, double h)
{
    cairo_set_source_rgb(cr, 1, 1, 1);
    cairo_rectangle(cr, 0, 0, w, h);
    cairo_fill(cr);
    cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
}

void plot_text(cairo_t *cr, double x, double y, const char *s, double size, double ax, double ay,
               double angle)
{
    cairo_save(cr);
    cairo_set_font_size(cr, size);
    cairo_text_extents_t e;
    cairo_font_extents_t fe;
    cairo_text_extents(cr, s, &e);
    cairo_font_extents(cr, &fe);
    cairo_translate(cr, x, y);
    cairo_rotate(cr, angle);
    /* vertical anchoring on the font's ascent so that labels of a row line up */
    double hgt = fe.ascent * 0.8;
    cairo_move_to(cr, -ax * e.x_advance, -ay * hgt + hgt);
    cairo_show_text(cr, s);
    cairo_restore(cr);
}

void plot_title(cairo_t *cr, double w, double y, const char *s, double size)
{
    cairo_save(cr);
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
    plot_text(cr, w / 2, y, s, size, 0.5, 0, 0);
    cairo_restore(cr);
}

/* "10" with a superscript exponent, anchored like plot_text */
/* "m x 10^k" with a superscript exponent ("10^k" for m = 1): every label of a log axis in one
 * form, so 500, 10^3, 2000 reads 5 x 10^2, 10^3, 2 x 10^3 */
static void text_pow10(cairo_t *cr, double x, double y, int m, int k, double size, double ax,
                       double ay)
{
    char ex[16], base[32];
    snprintf(ex, sizeof ex, "%d", k);
    if (m == 1)
        snprintf(base, sizeof base, "10");
    else
        snprintf(base, sizeof base, "%d\u00d710", m);
    cairo_save(cr);
    cairo_set_font_size(cr, size);
    cairo_text_extents_t e1, e2;
    cairo_font_extents_t fe;
    cairo_text_extents(cr, base, &e1);
    cairo_font_extents(cr, &fe);
    cairo_set_font_size(cr, size * 0.7);
    cairo_text_extents(cr, ex, &e2);
    double wtot = e1.x_advance + e2.x_advance, hgt = fe.ascent * 0.8;
    double bx = x - ax * wtot, by = y - ay * hgt + hgt;
    cairo_set_font_size(cr, size);
    cairo_move_to(cr, bx, by);
    cairo_show_text(cr, base);
    cairo_set_font_size(cr, size * 0.7);
    cairo_move_to(cr, bx + e1.x_advance, by - 0.45 * size);
    cairo_show_text(cr, ex);
    cairo_restore(cr);
}

/* ---- ranges ---- */

void prange_init(prange *r, int log)
{
    r->lo = INFINITY;
    r->hi = -INFINITY;
    r->log = log;
}

void prange_add1(prange *r, double v)
{
    if (!isfinite(v) || (r->log && v <= 0))
        return;
    if (v < r->lo)
        r->lo = v;
    if (v > r->hi)
        r->hi = v;
}

void prange_add(prange *r, const double *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        prange_add1(r, v[i]);
}

void prange_final(const prange *r, double pad, double *lo, double *hi)
{
    double a = r->lo, b = r->hi;
    if (!(a <= b)) {
        a = r->log ? 1 : 0;
        b = r->log ? 10 : 1;
    }
    if (r->log) {
        double la = log10(a), lb = log10(b);
        if (lb - la < 1e-9) {
            la -= 0.5;
            lb += 0.5;
        }
        double p = pad * (lb - la);
        *lo = pow(10, la - p);
        *hi = pow(10, lb + p);
    } else {
        if (b - a <= 1e-300 + 1e-12 * fabs(a)) {
            double d = a != 0 ? 0.1 * fabs(a) : 1;
            a -= d;
            b += d;
        }
        double p = pad * (b - a);
        *lo = a - p;
        *hi = b + p;
    }
}

/* ---- axes ---- */

void pax_init(pax *a, cairo_t *cr, double x0, double y0, double x1, double y1, double font)
{
    memset(a, 0, sizeof *a);
    a->cr = cr;
    a->x0 = x0;
    a->y0 = y0;
    a->x1 = x1;
    a->y1 = y1;
    a->font = font;
    a->xmin = a->ymin = 0;
    a->xmax = a->ymax = 1;
}

void pax_set(pax *a, double xmin, double xmax, int xlog, double ymin, double ymax, int ylog)
{
    a->xmin = xmin;
    a->xmax = xmax;
    a->xlog = xlog;
    a->ymin = ymin;
    a->ymax = ymax;
    a->ylog = ylog;
}

static double tr(double v, int lg)
{
    return lg ? log10(v) : v;
}

double pax_px(const pax *a, double x)
{
    double t =
        (tr(x, a->xlog) - tr(a->xmin, a->xlog)) / (tr(a->xmax, a->xlog) - tr(a->xmin, a->xlog));
    return a->x0 + t * (a->x1 - a->x0);
}

double pax_py(const pax *a, double y)
{
    double t =
        (tr(y, a->ylog) - tr(a->ymin, a->ylog)) / (tr(a->ymax, a->ylog) - tr(a->ymin, a->ylog));
    return a->y1 - t * (a->y1 - a->y0);
}

static double nice_step(double span, int target)
{
    double raw = span / target;
    double mag = pow(10, floor(log10(raw)));
    double nrm = raw / mag;
    double s = nrm < 1.5 ? 1 : nrm < 3 ? 2 : nrm < 7 ? 5 : 10;
    return s * mag;
}

static void fmt_tick(char *buf, size_t n, double v, double step)
{
    if (fabs(v) < 1e-12 * step)
        v = 0;
    double av = fabs(v);
    if (v == 0 || (av >= 1e-3 && av < 1e6)) {
        int dec = (int)ceil(-log10(step) - 1e-9);
        if (dec < 0)
            dec = 0;
        snprintf(buf, n, "%.*f", dec, v);
    } else {
        snprintf(buf, n, "%.3g", v);
    }
}

/* ticks of one axis: calls back with (value, major, label or NULL, mantissa m and exponent k of
 * a log label m x 10^k, or k = -9999) */
typedef void (*tick_fn)(pax *a, double v, int major, const char *label, int mant, int p10, void *u);

static void each_tick(pax *a, double lo, double hi, int lg, int target, tick_fn fn, void *u)
{
    char lab[64];
    if (!lg) {
        double st = nice_step(hi - lo, target);
        double mst = st / (st / pow(10, floor(log10(st))) == 2 ? 4 : 5);
        for (double v = ceil(lo / mst - 1e-9) * mst; v <= hi + 1e-9 * st; v += mst) {
            double q = v / st;
            int major = fabs(q - round(q)) < 1e-6;
            if (major) {
                fmt_tick(lab, sizeof lab, round(q) * st, st);
                fn(a, v, 1, lab, 1, -9999, u);
            } else {
                fn(a, v, 0, NULL, 1, -9999, u);
            }
        }
        return;
    }
    plogtick t[512];
    int nt = plot_log_ticks(lo, hi, t, 512);
    for (int i = 0; i < nt; i++)
        fn(a, t[i].v, t[i].major, t[i].exp != -9999 ? "" : NULL, t[i].mant, t[i].exp, u);
}

int plot_log_ticks(double lo, double hi, plogtick *t, int max)
{
    int n = 0;
    if (!(lo > 0) || !(hi >= lo))
        return 0;
    int k0 = (int)floor(log10(lo)), k1 = (int)ceil(log10(hi));
    int ndec = 0;
    for (int k = k0; k <= k1; k++)
        if (pow(10, k) >= lo * (1 - 1e-9) && pow(10, k) <= hi * (1 + 1e-9))
            ndec++;
    int stride = 1 + (k1 - k0) / 10; /* label every stride-th decade on very wide ranges */
    for (int k = k0; k <= k1 && n < max; k++) {
        for (int m = 1; m <= 9 && n < max; m++) {
            double v = m * pow(10, k);
            if (v < lo * (1 - 1e-9) || v > hi * (1 + 1e-9))
                continue;
            /* labels at 1, 2, 5 x 10^k while fewer than two decades show, else at 10^k */
            if (m == 1)
                t[n++] = (plogtick){v, 1, 1, (k % stride) == 0 ? k : -9999};
            else if (ndec < 2 && (m == 2 || m == 5))
                t[n++] = (plogtick){v, 1, m, k};
            else if (k1 - k0 <= 12)
                t[n++] = (plogtick){v, 0, 1, -9999};
        }
    }
    return n;
}

static void xtick(pax *a, double v, int major, const char *label, int mant, int p10, void *u)
{
    (void)u;
    cairo_t *cr = a->cr;
    double px = pax_px(a, v);
    if (major) {
        cairo_set_source_rgb(cr, 0.9, 0.9, 0.9);
        cairo_set_line_width(cr, 1);
        cairo_move_to(cr, px, a->y0);
        cairo_line_to(cr, px, a->y1);
        cairo_stroke(cr);
    }
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_set_line_width(cr, 1);
    cairo_move_to(cr, px, a->y1);
    cairo_line_to(cr, px, a->y1 - (major ? 6 : 3) * a->font / 13);
    cairo_stroke(cr);
    if (p10 != -9999)
        text_pow10(cr, px, a->y1 + 0.5 * a->font, mant, p10, 0.85 * a->font, 0.5, 0);
    else if (label)
        plot_text(cr, px, a->y1 + 0.5 * a->font, label, 0.85 * a->font, 0.5, 0, 0);
}

static void ytick(pax *a, double v, int major, const char *label, int mant, int p10, void *u)
{
    (void)u;
    cairo_t *cr = a->cr;
    double py = pax_py(a, v);
    if (major) {
        cairo_set_source_rgb(cr, 0.9, 0.9, 0.9);
        cairo_set_line_width(cr, 1);
        cairo_move_to(cr, a->x0, py);
        cairo_line_to(cr, a->x1, py);
        cairo_stroke(cr);
    }
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_set_line_width(cr, 1);
    cairo_move_to(cr, a->x0, py);
    cairo_line_to(cr, a->x0 + (major ? 6 : 3) * a->font / 13, py);
    cairo_stroke(cr);
    if (p10 != -9999)
        text_pow10(cr, a->x0 - 0.4 * a->font, py, mant, p10, 0.85 * a->font, 1, 0.5);
    else if (label)
        plot_text(cr, a->x0 - 0.4 * a->font, py, label, 0.85 * a->font, 1, 0.5, 0);
}

void pax_axes(pax *a, const char *xlabel, const char *ylabel)
{
    cairo_t *cr = a->cr;
    cairo_save(cr);
    int xt = (a->x1 - a->x0) / (6 * a->font) > 6 ? 6 : 4;
    each_tick(a, a->xmin, a->xmax, a->xlog, xt, xtick, NULL);
    each_tick(a, a->ymin, a->ymax, a->ylog, 5, ytick, NULL);
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_set_line_width(cr, 1.2);
    cairo_rectangle(cr, a->x0, a->y0, a->x1 - a->x0, a->y1 - a->y0);
    cairo_stroke(cr);
    if (xlabel)
        plot_text(cr, 0.5 * (a->x0 + a->x1), a->y1 + 2.0 * a->font, xlabel, a->font, 0.5, 0, 0);
    if (ylabel)
        plot_text(cr, a->x0 - 4.6 * a->font, 0.5 * (a->y0 + a->y1), ylabel, a->font, 0.5, 0,
                  -M_PI / 2);
    cairo_restore(cr);
}

void pax_clip(pax *a)
{
    cairo_save(a->cr);
    cairo_rectangle(a->cr, a->x0, a->y0, a->x1 - a->x0, a->y1 - a->y0);
    cairo_clip(a->cr);
}

void pax_unclip(pax *a)
{
    cairo_restore(a->cr);
}

static int drawable(const pax *a, double x, double y)
{
    return isfinite(x) && isfinite(y) && (!a->xlog || x > 0) && (!a->ylog || y > 0);
}

void pax_line(pax *a, const double *x, const double *y, size_t n, prgb c, double lw, int dashed)
{
    cairo_t *cr = a->cr;
    pax_clip(a);
    setc(cr, c);
    cairo_set_line_width(cr, lw);
    cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
    if (dashed) {
        double d[2] = {6 * lw, 4 * lw};
        cairo_set_dash(cr, d, 2, 0);
    }
    int pen = 0;
    for (size_t i = 0; i < n; i++) {
        if (!drawable(a, x[i], y[i])) {
            pen = 0;
            continue;
        }
        if (pen)
            cairo_line_to(cr, pax_px(a, x[i]), pax_py(a, y[i]));
        else
            cairo_move_to(cr, pax_px(a, x[i]), pax_py(a, y[i]));
        pen = 1;
    }
    cairo_stroke(cr);
    pax_unclip(a);
}

void pax_marker1(cairo_t *cr, double px, double py, int shape, double size, prgb c, int filled)
{
    double r = 0.5 * size;
    switch (shape) {
    case PM_SQUARE:
        cairo_rectangle(cr, px - r, py - r, 2 * r, 2 * r);
        break;
    case PM_TRIANGLE:
        cairo_move_to(cr, px, py - 1.15 * r);
        cairo_line_to(cr, px + r, py + 0.75 * r);
        cairo_line_to(cr, px - r, py + 0.75 * r);
        cairo_close_path(cr);
        break;
    case PM_DIAMOND:
        cairo_move_to(cr, px, py - 1.2 * r);
        cairo_line_to(cr, px + r, py);
        cairo_line_to(cr, px, py + 1.2 * r);
        cairo_line_to(cr, px - r, py);
        cairo_close_path(cr);
        break;
    case PM_CROSS:
        cairo_move_to(cr, px - r, py - r);
        cairo_line_to(cr, px + r, py + r);
        cairo_move_to(cr, px + r, py - r);
        cairo_line_to(cr, px - r, py + r);
        filled = 0;
        break;
    default:
        cairo_new_sub_path(cr);
        cairo_arc(cr, px, py, r, 0, 2 * M_PI);
        break;
    }
    if (filled) {
        setc(cr, c);
        cairo_fill_preserve(cr);
        cairo_set_source_rgba(cr, 0, 0, 0, 0.6);
        cairo_set_line_width(cr, 0.8);
        cairo_stroke(cr);
    } else {
        cairo_set_source_rgb(cr, 1, 1, 1);
        if (shape != PM_CROSS)
            cairo_fill_preserve(cr);
        setc(cr, c);
        cairo_set_line_width(cr, 1.6);
        cairo_stroke(cr);
    }
}

void pax_markers(pax *a, const double *x, const double *y, size_t n, int shape, double size, prgb c,
                 int filled)
{
    pax_clip(a);
    for (size_t i = 0; i < n; i++)
        if (drawable(a, x[i], y[i]))
            pax_marker1(a->cr, pax_px(a, x[i]), pax_py(a, y[i]), shape, size, c, filled);
    pax_unclip(a);
}

void pax_band(pax *a, const double *x, const double *lo, const double *hi, size_t n, prgb c)
{
    cairo_t *cr = a->cr;
    pax_clip(a);
    setc(cr, c);
    int started = 0;
    for (size_t i = 0; i < n; i++) {
        if (!drawable(a, x[i], hi[i]))
            continue;
        if (started)
            cairo_line_to(cr, pax_px(a, x[i]), pax_py(a, hi[i]));
        else
            cairo_move_to(cr, pax_px(a, x[i]), pax_py(a, hi[i]));
        started = 1;
    }
    for (size_t k = n; k-- > 0;)
        if (drawable(a, x[k], lo[k]))
            cairo_line_to(cr, pax_px(a, x[k]), pax_py(a, lo[k]));
    cairo_close_path(cr);
    cairo_fill(cr);
    pax_unclip(a);
}

void pax_steps(pax *a, const double *edges, const double *h, size_t nb, prgb c, double lw)
{
    cairo_t *cr = a->cr;
    pax_clip(a);
    setc(cr, c);
    cairo_set_line_width(cr, lw);
    cairo_move_to(cr, pax_px(a, edges[0]), pax_py(a, a->ylog ? a->ymin : 0));
    for (size_t i = 0; i < nb; i++) {
        cairo_line_to(cr, pax_px(a, edges[i]), pax_py(a, h[i]));
        cairo_line_to(cr, pax_px(a, edges[i + 1]), pax_py(a, h[i]));
    }
    cairo_line_to(cr, pax_px(a, edges[nb]), pax_py(a, a->ylog ? a->ymin : 0));
    cairo_stroke(cr);
    pax_unclip(a);
}

static void legend_box(pax *a, const plegend *e, size_t n, int corner, double *bx, double *by,
                       double *bw, double *bh)
{
    cairo_t *cr = a->cr;
    double fs = 0.85 * a->font, row = 1.45 * fs, sw = 2.2 * fs, wmax = 0;
    cairo_save(cr);
    cairo_set_font_size(cr, fs);
    for (size_t i = 0; i < n; i++) {
        cairo_text_extents_t te;
        cairo_text_extents(cr, e[i].label, &te);
        if (te.x_advance > wmax)
            wmax = te.x_advance;
    }
    cairo_restore(cr);
    *bw = sw + 0.8 * fs + wmax + 1.2 * fs;
    *bh = n * row + 0.6 * fs;
    double m = 0.6 * a->font;
    *bx = (corner & 1) ? a->x1 - m - *bw : a->x0 + m;
    *by = (corner & 2) ? a->y1 - m - *bh : a->y0 + m;
}

int pax_legend_corner(pax *a, const plegend *e, size_t n, const double *x, const double *y,
                      size_t np)
{
    int best = 0;
    size_t bestc = (size_t)-1;
    for (int c = 0; c < 4; c++) {
        double bx, by, bw, bh;
        legend_box(a, e, n, c, &bx, &by, &bw, &bh);
        size_t cnt = 0;
        for (size_t i = 0; i < np; i++) {
            if (!isfinite(x[i]) || !isfinite(y[i]) || (a->xlog && x[i] <= 0) ||
                (a->ylog && y[i] <= 0))
                continue;
            double px = pax_px(a, x[i]), py = pax_py(a, y[i]);
            cnt += px >= bx - 8 && px <= bx + bw + 8 && py >= by - 8 && py <= by + bh + 8;
        }
        if (cnt < bestc) {
            bestc = cnt;
            best = c;
        }
    }
    return best;
}

void pax_legend(pax *a, const plegend *e, size_t n, int corner)
{
    if (!n)
        return;
    cairo_t *cr = a->cr;
    cairo_save(cr);
    double fs = 0.85 * a->font, row = 1.45 * fs, sw = 2.2 * fs;
    double bx, by, bw, bh;
    legend_box(a, e, n, corner, &bx, &by, &bw, &bh);
    cairo_set_font_size(cr, fs);
    cairo_set_source_rgba(cr, 1, 1, 1, 0.85);
    cairo_rectangle(cr, bx, by, bw, bh);
    cairo_fill_preserve(cr);
    cairo_set_source_rgb(cr, 0.6, 0.6, 0.6);
    cairo_set_line_width(cr, 0.8);
    cairo_stroke(cr);
    for (size_t i = 0; i < n; i++) {
        double cy = by + 0.3 * fs + (i + 0.5) * row, sx = bx + 0.6 * fs;
        if (e[i].kind & PL_BAND) {
            setc(cr, e[i].c);
            cairo_rectangle(cr, sx, cy - 0.4 * fs, sw, 0.8 * fs);
            cairo_fill(cr);
        }
        if (e[i].kind & PL_LINE) {
            cairo_save(cr);
            setc(cr, e[i].c);
            cairo_set_line_width(cr, 2);
            if (e[i].kind & PL_DASHED) {
                double d[2] = {5, 3};
                cairo_set_dash(cr, d, 2, 0);
            }
            cairo_move_to(cr, sx, cy);
            cairo_line_to(cr, sx + sw, cy);
            cairo_stroke(cr);
            cairo_restore(cr);
        }
        if (e[i].kind & PL_MARKER)
            pax_marker1(cr, sx + 0.5 * sw, cy, e[i].shape, 0.75 * fs, e[i].c,
                        !(e[i].kind & PL_HOLLOW));
        cairo_set_source_rgb(cr, 0, 0, 0);
        plot_text(cr, sx + sw + 0.6 * fs, cy, e[i].label, fs, 0, 0.5, 0);
    }
    cairo_restore(cr);
}

void plot_colorbar(cairo_t *cr, double x0, double y0, double x1, double y1, double vmin,
                   double vmax, const char *label, double font)
{
    cairo_save(cr);
    cairo_pattern_t *g = cairo_pattern_create_linear(0, y1, 0, y0);
    for (int i = 0; i <= 16; i++) {
        prgb c = plot_cmap(i / 16.0);
        cairo_pattern_add_color_stop_rgb(g, i / 16.0, c.r, c.g, c.b);
    }
    cairo_rectangle(cr, x0, y0, x1 - x0, y1 - y0);
    cairo_set_source(cr, g);
    cairo_fill_preserve(cr);
    cairo_pattern_destroy(g);
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_set_line_width(cr, 1);
    cairo_stroke(cr);
    pax a;
    pax_init(&a, cr, x0, y0, x1, y1, font);
    pax_set(&a, 0, 1, 0, vmin, vmax, 0);
    double st = nice_step(vmax - vmin, 5);
    char lab[64];
    for (double v = ceil(vmin / st - 1e-9) * st; v <= vmax + 1e-9 * st; v += st) {
        double py = pax_py(&a, v);
        cairo_move_to(cr, x1, py);
        cairo_line_to(cr, x1 + 4, py);
        cairo_stroke(cr);
        fmt_tick(lab, sizeof lab, v, st);
        plot_text(cr, x1 + 6, py, lab, 0.85 * font, 0, 0.5, 0);
    }
    if (label)
        plot_text(cr, x1 + 4.5 * font, 0.5 * (y0 + y1), label, font, 0.5, 0, -M_PI / 2);
    cairo_restore(cr);
}

void plot_xy(cairo_t *cr, double w, double h, void *ctx)
{
    const xyfig *F = ctx;
    plot_background(cr, w, h);
    double fs = plot_font(w, h);
    pax a;
    pax_init(&a, cr, 6.2 * fs, 2.6 * fs, w - 1.5 * fs, h - 3.6 * fs, fs);
    prange rx, ry;
    prange_init(&rx, F->xlog);
    prange_init(&ry, F->ylog);
    for (size_t k = 0; k < F->ns; k++) {
        prange_add(&rx, F->s[k].x, F->s[k].n);
        prange_add(&ry, F->s[k].y, F->s[k].n);
    }
    double x0, x1, y0, y1;
    prange_final(&rx, 0.03, &x0, &x1);
    prange_final(&ry, 0.06, &y0, &y1);
    if (isfinite(F->xmin))
        x0 = F->xmin;
    if (isfinite(F->xmax))
        x1 = F->xmax;
    if (isfinite(F->ymin))
        y0 = F->ymin;
    if (isfinite(F->ymax))
        y1 = F->ymax;
    pax_set(&a, x0, x1, F->xlog, y0, y1, F->ylog);
    plegend e[24];
    size_t ne = 0;
    for (size_t k = 0; k < F->ns; k++) {
        const xyser *s = &F->s[k];
        if (s->line)
            pax_line(&a, s->x, s->y, s->n, s->c, s->lw > 0 ? s->lw : 1.8, s->dashed);
        if (s->marker)
            pax_markers(&a, s->x, s->y, s->n, s->marker - 1, 0.6 * fs, s->c, 1);
        if (s->label && ne < 24)
            e[ne++] = (plegend){s->label,
                                (s->line ? PL_LINE : 0) | (s->marker ? PL_MARKER : 0) |
                                    (s->dashed ? PL_DASHED : 0),
                                s->c, s->marker ? s->marker - 1 : 0};
    }
    pax_axes(&a, F->xlabel, F->ylabel);
    if (F->title)
        plot_title(cr, w, 0.6 * fs, F->title, 1.05 * fs);
    int corner = F->legend_corner;
    if (corner < 0) {
        size_t np = 0;
        for (size_t k = 0; k < F->ns; k++)
            np += F->s[k].n;
        double *px = malloc((np + 1) * sizeof *px), *py = malloc((np + 1) * sizeof *py);
        corner = 0;
        if (px && py) {
            size_t q = 0;
            for (size_t k = 0; k < F->ns; k++) {
                memcpy(px + q, F->s[k].x, F->s[k].n * sizeof *px);
                memcpy(py + q, F->s[k].y, F->s[k].n * sizeof *py);
                q += F->s[k].n;
            }
            corner = pax_legend_corner(&a, e, ne, px, py, np);
        }
        free(px);
        free(py);
    }
    pax_legend(&a, e, ne, corner);
}
