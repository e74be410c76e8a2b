/* HTML / JSON / CSV output helpers: see html.h. */
#include "html.h"
#include "uhpc/core.h"

#include <math.h>
#include <openssl/evp.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int sb_reserve(sbuf *b, size_t extra)
{
    if (b->bad)
        return -1;
    if (b->n + extra + 1 <= b->cap)
        return 0;
    size_t nc = b->cap ? b->cap : 4096;
    while (nc < b->n + extra + 1)
        nc *= 2;
    char *ns = realloc(b->s, nc);
    if (!ns) {
        b->bad = 1;
        return -1;
    }
    b->s = ns;
    b->cap = nc;
    return 0;
}

void sb_printf(sbuf *b, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int k = vsnprintf(NULL, 0, fmt, ap);
    va_end(ap);
    if (k < 0 || sb_reserve(b, (size_t)k))
        return;
    va_start(ap, fmt);
    vsnprintf(b->s + b->n, (size_t)k + 1, fmt, ap);
    va_end(ap);
    b->n += (size_t)k;
}

void sb_puts(sbuf *b, const char *s)
{
    size_t k = strlen(s);
    if (sb_reserve(b, k))
        return;
    memcpy(b->s + b->n, s, k + 1);
    b->n += k;
}

void sb_esc(sbuf *b, const char *s)
{
    for (; *s; s++) {
        switch (*s) {
        case '<':
            sb_puts(b, "&lt;");
            break;
        case '>':
            sb_puts(b, "&gt;");
            break;
        case '&':
            sb_puts(b, "&amp;");
            break;
        case '"':
            sb_puts(b, "&quot;");
            break;
        default: {
            char c[2] = {*s, 0};
            sb_puts(b, c);
        }
        }
    }
}

void sb_csv(sbuf *b, const char *s)
{
    if (!strpbrk(s, ",\"\n\r")) {
        sb_puts(b, s);
        return;
    }
    sb_puts(b, "\"");
    for (; *s; s++) {
        char c[3] = {*s, 0, 0};
        if (*s == '"')
            c[1] = '"';
        sb_puts(b, c);
    }
    sb_puts(b, "\"");
}

void sb_csvf(sbuf *b, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    for (const char *p = fmt; *p; p++) {
        if (*p != '%') {
            char c[2] = {*p, 0};
            sb_puts(b, c);
        } else if (!strncmp(p, "%.17g", 5)) {
            double v = va_arg(ap, double);
            if (isfinite(v))
                sb_printf(b, "%.17g", v);
            p += 4;
        } else if (!strncmp(p, "%zu", 3)) {
            sb_printf(b, "%zu", va_arg(ap, size_t));
            p += 2;
        } else if (!strncmp(p, "%ld", 3)) {
            sb_printf(b, "%ld", va_arg(ap, long));
            p += 2;
        } else if (!strncmp(p, "%d", 2)) {
            sb_printf(b, "%d", va_arg(ap, int));
            p += 1;
        } else if (!strncmp(p, "%s", 2)) {
            sb_puts(b, va_arg(ap, const char *));
            p += 1;
        } else {
            b->bad = 1; /* unsupported conversion: a programming error, caught by tests */
            break;
        }
    }
    va_end(ap);
}

void sb_free(sbuf *b)
{
    free(b->s);
    memset(b, 0, sizeof *b);
}

int sb_write(sbuf *b, const char *path)
{
    if (b->bad)
        return uhpc_error_set(UHPC_ENOMEM, "%s: out of memory building the file", path);
    return uhpc_write_file_atomic(path, b->s ? b->s : "", b->n);
}

json_t *jnum(double v)
{
    return isfinite(v) ? json_real(v + 0.0) : json_null(); /* + 0.0: no -0 */
}

json_t *json_path(json_t *root, const char *path)
{
    char buf[512];
    snprintf(buf, sizeof buf, "%s", path);
    json_t *cur = root;
    for (char *save = NULL, *tok = strtok_r(buf, "/", &save); tok && cur;
         tok = strtok_r(NULL, "/", &save)) {
        if (json_is_object(cur))
            cur = json_object_get(cur, tok);
        else if (json_is_array(cur))
            cur = json_array_get(cur, (size_t)strtoul(tok, NULL, 10));
        else
            cur = NULL;
    }
    return cur;
}

int json_write(json_t *root, const char *path)
{
    char *t = json_dumps(root, JSON_INDENT(2) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(15));
    if (!t)
        return uhpc_error_set(UHPC_ENOMEM, "%s: cannot serialise JSON", path);
    size_t n = strlen(t);
    t[n] = 0;
    char *t2 = realloc(t, n + 2);
    if (t2) {
        t = t2;
        t[n++] = '\n';
        t[n] = 0;
    }
    int rc = uhpc_write_file_atomic(path, t, n);
    free(t);
    return rc;
}

void html_begin(sbuf *b, const char *title)
{
    sb_puts(b, "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>");
    sb_esc(b, title);
    sb_puts(b, "</title>\n<style>\n"
               "body{font-family:'DejaVu Sans',Helvetica,Arial,sans-serif;max-width:1100px;"
               "margin:2em auto;padding:0 1em;color:#222}\n"
               "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;"
               "padding:3px 8px;text-align:right}th{background:#eee}td.l,th.l{text-align:left}\n"
               "figure{margin:1.5em 0}figure img{max-width:100%;border:1px solid #ddd}\n"
               "figcaption{font-size:90%;color:#444}\n"
               ".warn{background:#fff3cd;border:1px solid #e0c060;padding:.5em 1em;margin:.5em 0}\n"
               "code{background:#f4f4f4;padding:0 3px}\n"
               "</style>\n</head>\n<body>\n<h1>");
    sb_esc(b, title);
    sb_puts(b, "</h1>\n");
}

void html_figure(sbuf *b, const unsigned char *png, size_t n, const char *svg_name,
                 const char *caption)
{
    sb_puts(b, "<figure>\n<img alt=\"");
    sb_esc(b, caption);
    sb_puts(b, "\" src=\"data:image/png;base64,");
    if (png && n) {
        /* EVP_EncodeBlock writes 4 chars per 3 bytes plus a NUL, no line breaks */
        size_t need = 4 * ((n + 2) / 3);
        if (sb_reserve(b, need) == 0) {
            EVP_EncodeBlock((unsigned char *)b->s + b->n, png, (int)n);
            b->n += need;
            b->s[b->n] = 0;
        }
    }
    sb_puts(b, "\">\n<figcaption>");
    sb_esc(b, caption);
    if (svg_name) {
        sb_puts(b, " (<a href=\"");
        sb_esc(b, svg_name);
        sb_puts(b, "\">SVG</a>)");
    }
    sb_puts(b, "</figcaption>\n</figure>\n");
}

void html_num(sbuf *b, json_t *root, const char *path)
{
    json_t *v = json_path(root, path);
    sb_puts(b, "<td data-key=\"");
    sb_esc(b, path);
    sb_puts(b, "\">");
    if (json_is_integer(v))
        sb_printf(b, "%lld", (long long)json_integer_value(v));
    else if (json_is_real(v))
        sb_printf(b, "%.6g", json_real_value(v) + 0.0); /* + 0.0: no "-0" */
    else
        sb_puts(b, "n/a");
    sb_puts(b, "</td>");
}

void html_numf(sbuf *b, json_t *root, const char *fmt, ...)
{
    char path[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(path, sizeof path, fmt, ap);
    va_end(ap);
    html_num(b, root, path);
}

void html_warning(sbuf *b, const char *text)
{
    sb_puts(b, "<p class=\"warn\">");
    sb_esc(b, text);
    sb_puts(b, "</p>\n");
}

void html_end(sbuf *b, json_t *root)
{
    if (html_fit_tables(b, HTML_PAGE_PX))
        b->bad = 1;
    char *t = json_dumps(root, JSON_COMPACT | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(15));
    sb_puts(b, "<script type=\"application/json\" id=\"uhpc-data\">\n");
    if (t) {
        /* "</" cannot appear inside a script element */
        for (char *p = t; *p; p++) {
            if (p[0] == '<' && p[1] == '/')
                sb_puts(b, "<\\");
            else {
                char c[2] = {*p, 0};
                sb_puts(b, c);
            }
        }
        free(t);
    }
    sb_puts(b, "\n</script>\n<p style=\"font-size:80%;color:#666\">Generated by uhpc ");
    sb_esc(b, uhpc_version());
    sb_puts(b, " (git ");
    sb_esc(b, uhpc_git_revision());
    sb_puts(b, ").</p>\n</body>\n</html>\n");
}
