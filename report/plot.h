/* A small plotting layer on top of cairo (private to the report module): axes with linear and
 * log ticks, lines, markers, confidence bands, step histograms, a colour map and colour bar.
 * cairo does all rasterising; a figure is drawn by a callback rendered once on a PNG image
 * surface and once on an SVG surface. */
#ifndef UHPC_REPORT_PLOT_H
#define UHPC_REPORT_PLOT_H

#include <cairo.h>
#include <stddef.h>

typedef struct {
    double r, g, b, a;
} prgb;

/* Qualitative palette (Okabe-Ito, colour-blind safe) */
prgb plot_color(int k);
/* Sequential colour map (viridis), t in [0, 1] */
prgb plot_cmap(double t);
extern const prgb PLOT_BLACK, PLOT_GREY, PLOT_LIGHTGREY, PLOT_WHITE;

typedef struct {
    cairo_t *cr;
    double x0, y0, x1, y1; /* frame in device units: left, top, right, bottom */
    double xmin, xmax, ymin, ymax;
    int xlog, ylog;
    double font; /* base font size in device units */
} pax;

typedef void (*plot_draw_fn)(cairo_t *cr, double w, double h, void *ctx);

/* Render into dir/name.png and dir/name.svg (atomic); *png / *png_n receive the PNG bytes
 * (malloc'd, for embedding) when png != NULL. */
int plot_write(const char *dir, const char *name, int w, int h, plot_draw_fn fn, void *ctx,
               unsigned char **png, size_t *png_n);

void plot_background(cairo_t *cr, double w, double h);
double plot_font(double w, double h);
/* Text anchored at (x, y): ax, ay in [0, 1] (0 = left/top, 0.5 = centre, 1 = right/bottom) */
void plot_text(cairo_t *cr, double x, double y, const char *s, double size, double ax, double ay,
               double angle);
void plot_title(cairo_t *cr, double w, double y, const char *s, double size);

/* Data range accumulator; ignores non-finite values (and values <= 0 when log). */
typedef struct {
    double lo, hi;
    int log;
} prange;
void prange_init(prange *r, int log);
void prange_add(prange *r, const double *v, size_t n);
void prange_add1(prange *r, double v);
/* Padded, never-empty range */
void prange_final(const prange *r, double pad, double *lo, double *hi);

void pax_init(pax *a, cairo_t *cr, double x0, double y0, double x1, double y1, double font);
void pax_set(pax *a, double xmin, double xmax, int xlog, double ymin, double ymax, int ylog);
double pax_px(const pax *a, double x);
double pax_py(const pax *a, double y);
/* Frame, grid, ticks, tick labels, axis labels. */
void pax_axes(pax *a, const char *xlabel, const char *ylabel);
void pax_clip(pax *a);
void pax_unclip(pax *a);
void pax_line(pax *a, const double *x, const double *y, size_t n, prgb c, double lw, int dashed);
enum { PM_CIRCLE, PM_SQUARE, PM_TRIANGLE, PM_DIAMOND, PM_CROSS };
void pax_markers(pax *a, const double *x, const double *y, size_t n, int shape, double size, prgb c,
                 int filled);
void pax_marker1(cairo_t *cr, double px, double py, int shape, double size, prgb c, int filled);
/* Filled band between lo(x) and hi(x) */
void pax_band(pax *a, const double *x, const double *lo, const double *hi, size_t n, prgb c);
/* Step outline of a histogram: nb bins between edges[0..nb], heights h[0..nb-1] */
void pax_steps(pax *a, const double *edges, const double *h, size_t nb, prgb c, double lw);

/* Legend: entries drawn top-to-bottom in a box anchored at a frame corner
 * (corner: 0 top-left, 1 top-right, 2 bottom-left, 3 bottom-right). */
enum { PL_LINE = 1, PL_MARKER = 2, PL_BAND = 4, PL_DASHED = 8, PL_HOLLOW = 16 };
typedef struct {
    const char *label;
    int kind; /* PL_* bits */
    prgb c;
    int shape;
} plegend;
void pax_legend(pax *a, const plegend *e, size_t n, int corner);
/* The corner whose legend box would cover the fewest of the np points. */
int pax_legend_corner(pax *a, const plegend *e, size_t n, const double *x, const double *y,
                      size_t np);

/* Vertical colour bar at (x0, y0)-(x1, y1) from vmin (bottom) to vmax (top). */
void plot_colorbar(cairo_t *cr, double x0, double y0, double x1, double y1, double vmin,
                   double vmax, const char *label, double font);

/* A generic x-y figure: several series (lines and/or markers), auto ranges, legend. */
typedef struct {
    const double *x, *y;
    size_t n;
    prgb c;
    const char *label; /* NULL: not in the legend */
    int line, marker;  /* draw a line / markers (PM_* shape in marker - 1) */
    int dashed;
    double lw;
} xyser;

typedef struct {
    const char *title, *xlabel, *ylabel;
    int xlog, ylog;
    const xyser *s;
    size_t ns;
    int legend_corner;             /* -1: automatic */
    double xmin, xmax, ymin, ymax; /* NaN: automatic */
} xyfig;

void plot_xy(cairo_t *cr, double w, double h, void *xyfig_ctx);

/* Ticks of a log axis over [lo, hi]: every decade, and 2 and 5 x 10^k while fewer than two
 * decades show; labelled ones carry mant x 10^exp (exp = -9999: no label). Returns the count. */
typedef struct {
    double v;
    int major, mant, exp;
} plogtick;
int plot_log_ticks(double lo, double hi, plogtick *t, int max);

#endif
