/* Report output helpers (private): growing string buffer, self-contained HTML with embedded PNGs
 * (base64 through OpenSSL's EVP_EncodeBlock), numbers in HTML tables bound to JSON paths so the
 * HTML always shows what the JSON holds, and atomic JSON/CSV/HTML writing. */
#ifndef UHPC_REPORT_HTML_H
#define UHPC_REPORT_HTML_H

#include <jansson.h>
#include <stddef.h>

typedef struct {
    char *s;
    size_t n, cap;
    int bad;
} sbuf;

void sb_printf(sbuf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
void sb_puts(sbuf *b, const char *s);
void sb_esc(sbuf *b, const char *s); /* HTML-escaped text */
void sb_csv(sbuf *b, const char *s); /* CSV field, quoted when needed */
void sb_free(sbuf *b);
/* printf for CSV rows: supports %.17g (non-finite values become empty fields), %zu, %ld, %d,
 * %s; nothing else. */
void sb_csvf(sbuf *b, const char *fmt, ...);
/* Write the buffer atomically; an allocation failure during building becomes UHPC_ENOMEM. */
int sb_write(sbuf *b, const char *path);

/* JSON number or null for non-finite values (JSON has no NaN). */
json_t *jnum(double v);
/* Look up "a/b/0/c" in a JSON tree; NULL when absent. */
json_t *json_path(json_t *root, const char *path);
int json_write(json_t *root, const char *path);

void html_begin(sbuf *b, const char *title);
/* <figure> with the PNG inlined as data URI, a caption and a link to the SVG file */
void html_figure(sbuf *b, const unsigned char *png, size_t n, const char *svg_name,
                 const char *caption);
/* <td data-key="path">number</td> taking the value from the JSON tree (%.6g; integers exact;
 * "n/a" for null). */
void html_num(sbuf *b, json_t *root, const char *path);
/* like html_num with a printf-built path */
void html_numf(sbuf *b, json_t *root, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
void html_warning(sbuf *b, const char *text);
/* Embed the JSON (<script type="application/json" id="uhpc-data">) and close the document; the
 * tables are laid out to fit HTML_PAGE_PX first (html_fit_tables). */
void html_end(sbuf *b, json_t *root);

/* ---- tables that fit the page (table_fit.c) ---- */
#define HTML_PAGE_PX 1100.0 /* the body's max-width in html_begin's style */
#define HTML_TABLE_MAX_COLS 32
typedef struct {
    size_t offset; /* of "<table" in the HTML */
    size_t rows;
    int ncols;
    /* per column at the full font size: one-line text and longest word (split at spaces), px */
    double natural_px[HTML_TABLE_MAX_COLS], word_px[HTML_TABLE_MAX_COLS];
    double col_px[HTML_TABLE_MAX_COLS]; /* laid-out column widths with padding and border */
    double width_px;                    /* the laid-out table, at most the page */
    double natural_width_px;            /* the table with every cell on one line */
    double font_scale;                  /* 1 = 16 px; down to 0.7 when the words need it */
    int fits_naturally;                 /* on one line per cell within the page: left as is */
    int broken;                         /* words broken: even 0.7 cannot hold the longest */
} html_table_layout;
/* Measure every <table> of html with cairo (DejaVu Sans 16 px, <th> bold) and lay it out for a
 * page of page_px: up to max layouts into out, their count in *n. */
int html_table_layouts(const char *html, double page_px, html_table_layout *out, size_t max,
                       size_t *n);
/* Give each table that runs past the page its layout (fixed column widths, font scale). */
int html_fit_tables(sbuf *b, double page_px);

#endif
