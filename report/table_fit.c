/* Tables that fit the page: every <table> of a report is measured with cairo in the page's font
 * (DejaVu Sans, 16 px, headers bold, 8 px padding each side) and, when its one-line width runs
 * past the page, given fixed column widths: first the slack of each column between its longest
 * word and its one-line text is shared out, then the font is shrunk (down to 70 %), and only
 * when even that cannot hold the longest words are words broken. The layout is computed here,
 * so that tests can assert on it rather than on a browser's pixels. */
#include "html.h"
#include "uhpc/core.h"

#include <cairo.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FIT_FONT_PX 16.0
#define FIT_PAD_PX 17.0 /* padding 8 + 8 and one border */
#define FIT_MIN_SCALE 0.7
/* measured widths are increased by this factor: browsers' text shaping differs slightly */
#define FIT_MARGIN 1.04

typedef struct {
    cairo_surface_t *sf;
    cairo_t *cr;
} measurer;

static int measurer_open(measurer *m)
{
    m->sf = cairo_image_surface_create(CAIRO_FORMAT_A8, 1, 1);
    m->cr = cairo_create(m->sf);
    if (cairo_status(m->cr) != CAIRO_STATUS_SUCCESS) {
        cairo_destroy(m->cr);
        cairo_surface_destroy(m->sf);
        return uhpc_error_set(UHPC_ENOMEM, "report: cannot create a cairo context to measure text");
    }
    return 0;
}

static void measurer_close(measurer *m)
{
    cairo_destroy(m->cr);
    cairo_surface_destroy(m->sf);
}

/* advance width of UTF-8 text at FIT_FONT_PX */
static double text_px(measurer *m, const char *s, int bold)
{
    if (!*s)
        return 0;
    cairo_select_font_face(m->cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL,
                           bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(m->cr, FIT_FONT_PX);
    cairo_text_extents_t e;
    cairo_text_extents(m->cr, s, &e);
    return e.x_advance * FIT_MARGIN;
}

/* the visible text of a cell: tags removed, the entities the reports write decoded */
static void cell_text(const char *a, const char *b, char *out, size_t cap)
{
    static const struct {
        const char *ent, *txt;
    } ents[] = {{"&amp;", "&"},
                {"&lt;", "<"},
                {"&gt;", ">"},
                {"&quot;", "\""},
                {"&#39;", "'"},
                {"&nbsp;", " "},
                {"&le;", "\xe2\x89\xa4"},
                {"&ge;", "\xe2\x89\xa5"},
                {"&plusmn;", "\xc2\xb1"},
                {"&minus;", "-"},
                {"&times;", "x"}};
    size_t n = 0;
    for (const char *p = a; p < b && n + 4 < cap;) {
        if (*p == '<') {
            const char *q = memchr(p, '>', (size_t)(b - p));
            p = q ? q + 1 : b;
            continue;
        }
        if (*p == '&') {
            size_t k;
            for (k = 0; k < sizeof ents / sizeof ents[0]; k++) {
                size_t l = strlen(ents[k].ent);
                if ((size_t)(b - p) >= l && !strncmp(p, ents[k].ent, l)) {
                    size_t t = strlen(ents[k].txt);
                    memcpy(out + n, ents[k].txt, t);
                    n += t;
                    p += l;
                    break;
                }
            }
            if (k < sizeof ents / sizeof ents[0])
                continue;
        }
        out[n++] = *p == '\n' || *p == '\t' ? ' ' : *p;
        p++;
    }
    out[n] = 0;
}

/* one-line width and longest word (split at spaces) of a cell */
static void cell_measure(measurer *m, const char *text, int bold, double *line, double *word)
{
    *line = text_px(m, text, bold);
    *word = 0;
    char w[4096];
    const char *p = text;
    while (*p) {
        while (*p == ' ')
            p++;
        size_t l = strcspn(p, " ");
        if (!l)
            break;
        snprintf(w, sizeof w, "%.*s", (int)(l < sizeof w - 1 ? l : sizeof w - 1), p);
        double x = text_px(m, w, bold);
        *word = x > *word ? x : *word;
        p += l;
    }
}

/* Lay out one table given each column's one-line and longest-word widths at full size */
static void fit(html_table_layout *L, double page_px)
{
    const int nc = L->ncols;
    double smax = 0, smin = 0;
    for (int c = 0; c < nc; c++) {
        smax += L->natural_px[c];
        smin += L->word_px[c];
    }
    const double avail = page_px - nc * FIT_PAD_PX - 1;
    L->natural_width_px = smax + nc * FIT_PAD_PX + 1;
    double s = 1, k = 1;
    L->broken = 0;
    if (smax > avail) {
        if (smin > avail)
            s = fmax(FIT_MIN_SCALE, avail / smin);
        if (s * smax <= avail)
            k = 1;
        else if (s * smin <= avail)
            k = (avail - s * smin) / (s * (smax - smin));
        else
            k = 0, L->broken = 1;
    }
    L->font_scale = s;
    L->width_px = 1;
    for (int c = 0; c < nc; c++) {
        double w = s * (L->word_px[c] + k * (L->natural_px[c] - L->word_px[c]));
        if (L->broken) /* no room for the words even at the smallest font: shares of the page */
            w = avail * L->word_px[c] / smin;
        L->col_px[c] = w + FIT_PAD_PX;
        L->width_px += L->col_px[c];
    }
    L->fits_naturally = smax <= avail;
}

static const char *find_ci(const char *h, const char *end, const char *needle)
{
    size_t l = strlen(needle);
    for (const char *p = h; p + l <= end; p++)
        if (!strncmp(p, needle, l))
            return p;
    return NULL;
}

int html_table_layouts(const char *html, double page_px, html_table_layout *out, size_t max,
                       size_t *n)
{
    measurer m;
    *n = 0;
    if (measurer_open(&m))
        return -1;
    char *text = malloc(65536);
    if (!text) {
        measurer_close(&m);
        return uhpc_error_set(UHPC_ENOMEM, "report: out of memory measuring tables");
    }
    for (const char *t = strstr(html, "<table"); t && *n < max; t = strstr(t + 6, "<table")) {
        const char *te = strstr(t, "</table>");
        if (!te)
            break;
        html_table_layout *L = &out[*n];
        memset(L, 0, sizeof *L);
        L->offset = (size_t)(t - html);
        for (const char *r = find_ci(t, te, "<tr"); r; r = find_ci(r + 3, te, "<tr")) {
            const char *re = find_ci(r, te, "</tr>");
            if (!re)
                re = te;
            int col = 0;
            for (const char *c = r + 3; c < re;) {
                const char *td = find_ci(c, re, "<td"), *th = find_ci(c, re, "<th");
                const char *cs = td && (!th || td < th) ? td : th;
                if (!cs)
                    break;
                int bold = cs == th;
                const char *gt = memchr(cs, '>', (size_t)(re - cs));
                if (!gt)
                    break;
                int span = 1;
                const char *sp = find_ci(cs, gt, "colspan=\"");
                if (sp)
                    span = atoi(sp + 9) > 0 ? atoi(sp + 9) : 1;
                const char *ce = find_ci(gt, re, bold ? "</th>" : "</td>");
                if (!ce)
                    ce = re;
                cell_text(gt + 1, ce, text, 65536);
                double line, word;
                cell_measure(&m, text, bold, &line, &word);
                /* a spanning cell asks each spanned column for its share */
                for (int q = 0; q < span && col + q < HTML_TABLE_MAX_COLS; q++) {
                    L->natural_px[col + q] = fmax(L->natural_px[col + q], line / span);
                    L->word_px[col + q] = fmax(L->word_px[col + q], word / span);
                }
                col += span;
                c = ce + 5;
            }
            if (col > L->ncols)
                L->ncols = col > HTML_TABLE_MAX_COLS ? HTML_TABLE_MAX_COLS : col;
            L->rows++;
            r = re;
        }
        fit(L, page_px);
        (*n)++;
        t = te;
    }
    free(text);
    measurer_close(&m);
    return 0;
}

int html_fit_tables(sbuf *b, double page_px)
{
    if (b->bad || !b->s)
        return 0;
    enum { MAXT = 64 };
    html_table_layout *L = malloc(MAXT * sizeof *L);
    size_t n = 0;
    if (!L || html_table_layouts(b->s, page_px, L, MAXT, &n)) {
        free(L);
        return L ? -1 : uhpc_error_set(UHPC_ENOMEM, "report: out of memory laying out tables");
    }
    sbuf o = {0};
    size_t pos = 0;
    for (size_t k = 0; k < n; k++) {
        if (L[k].fits_naturally)
            continue;
        /* "<table" + its attributes up to '>' are replaced by the fixed layout */
        const char *t = b->s + L[k].offset, *gt = strchr(t, '>');
        sb_printf(&o, "%.*s", (int)(t - (b->s + pos)), b->s + pos);
        sb_printf(&o,
                  "<table style=\"table-layout:fixed;width:%.0fpx;font-size:%.0f%%%s\">"
                  "<colgroup>",
                  ceil(L[k].width_px), 100 * L[k].font_scale,
                  L[k].broken ? ";overflow-wrap:anywhere" : "");
        for (int c = 0; c < L[k].ncols; c++)
            sb_printf(&o, "<col style=\"width:%.0fpx\">", floor(L[k].col_px[c]));
        sb_puts(&o, "</colgroup>");
        pos = (size_t)(gt + 1 - b->s);
    }
    free(L);
    if (!o.s) /* every table fits as it is */
        return 0;
    sb_puts(&o, b->s + pos);
    if (o.bad) {
        sb_free(&o);
        return uhpc_error_set(UHPC_ENOMEM, "report: out of memory laying out tables");
    }
    sb_free(b);
    *b = o;
    return 0;
}
