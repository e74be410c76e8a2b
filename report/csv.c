/* Strict CSV reader (RFC 4180 quoting) with named columns. Hand-written because the Debian
 * archive has no maintained C CSV library that reports errors by line and column the way every
 * uhpc input must (libcsv is unmaintained upstream and not in Debian 12). */
#include "uhpc/core.h"
#include "uhpc/report.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    char **v;
    size_t n, cap;
} strvec;

static int sv_push(strvec *s, char *str)
{
    if (s->n == s->cap) {
        size_t nc = s->cap ? 2 * s->cap : 64;
        char **nv = realloc(s->v, nc * sizeof *nv);
        if (!nv) {
            free(str);
            return uhpc_error_set(UHPC_ENOMEM, "out of memory reading CSV");
        }
        s->v = nv;
        s->cap = nc;
    }
    s->v[s->n++] = str;
    return 0;
}

static void sv_free(strvec *s)
{
    for (size_t i = 0; i < s->n; i++)
        free(s->v[i]);
    free(s->v);
    memset(s, 0, sizeof *s);
}

/* Parse one record starting at *pos; fields appended to out. Returns 1 when a record was read,
 * 0 at end of input, -1 on error. *line is advanced over the newlines consumed. */
static int read_record(const char *t, size_t n, size_t *pos, long *line, const char *path,
                       strvec *out)
{
    size_t p = *pos;
    if (p >= n)
        return 0;
    long start_line = *line;
    char *buf = NULL;
    size_t blen = 0, bcap = 0;
    for (;;) {
        int quoted = 0;
        blen = 0;
        if (p < n && t[p] == '"') {
            quoted = 1;
            p++;
            for (;;) {
                if (p >= n) {
                    free(buf);
                    return uhpc_error_set(UHPC_EFORMAT, "%s: line %ld: unterminated quoted field",
                                          path, start_line);
                }
                char c = t[p++];
                if (c == '"') {
                    if (p < n && t[p] == '"') {
                        p++;
                    } else {
                        break;
                    }
                } else if (c == '\n') {
                    (*line)++;
                }
                if (blen + 2 > bcap) {
                    bcap = bcap ? 2 * bcap : 64;
                    char *nb = realloc(buf, bcap);
                    if (!nb) {
                        free(buf);
                        return uhpc_error_set(UHPC_ENOMEM, "out of memory reading CSV");
                    }
                    buf = nb;
                }
                buf[blen++] = c;
            }
        } else {
            while (p < n && t[p] != ',' && t[p] != '\n' && t[p] != '\r') {
                if (t[p] == '"') {
                    free(buf);
                    return uhpc_error_set(
                        UHPC_EFORMAT, "%s: line %ld: quote inside an unquoted field", path, *line);
                }
                if (blen + 2 > bcap) {
                    bcap = bcap ? 2 * bcap : 64;
                    char *nb = realloc(buf, bcap);
                    if (!nb) {
                        free(buf);
                        return uhpc_error_set(UHPC_ENOMEM, "out of memory reading CSV");
                    }
                    buf = nb;
                }
                buf[blen++] = t[p++];
            }
        }
        /* trim surrounding blanks of unquoted fields ("1, 2" is common in hand-typed files) */
        size_t b0 = 0, b1 = blen;
        if (!quoted) {
            while (b0 < b1 && (buf[b0] == ' ' || buf[b0] == '\t'))
                b0++;
            while (b1 > b0 && (buf[b1 - 1] == ' ' || buf[b1 - 1] == '\t'))
                b1--;
        }
        char *f = malloc(b1 - b0 + 1);
        if (!f) {
            free(buf);
            return uhpc_error_set(UHPC_ENOMEM, "out of memory reading CSV");
        }
        if (b1 > b0)
            memcpy(f, buf + b0, b1 - b0);
        f[b1 - b0] = 0;
        if (sv_push(out, f)) {
            free(buf);
            return -1;
        }
        if (p < n && t[p] == ',') {
            p++;
            continue;
        }
        if (p < n && t[p] == '\r')
            p++;
        if (p < n && t[p] == '\n') {
            p++;
            (*line)++;
        } else if (p < n) {
            free(buf);
            return uhpc_error_set(
                UHPC_EFORMAT, "%s: line %ld: unexpected character after quoted field", path, *line);
        }
        break;
    }
    free(buf);
    *pos = p;
    return 1;
}

static int is_blank_record(const strvec *r, size_t from)
{
    return r->n - from == 1 && r->v[from][0] == 0;
}

int uhpc_csv_parse(const char *text, size_t n, const char *path, uhpc_csv *t)
{
    memset(t, 0, sizeof *t);
    snprintf(t->path, sizeof t->path, "%s", path);
    size_t pos = 0;
    long line = 1;
    if (n >= 3 && (unsigned char)text[0] == 0xEF && (unsigned char)text[1] == 0xBB &&
        (unsigned char)text[2] == 0xBF)
        pos = 3;
    strvec hdr = {0}, cells = {0};
    long *lines = NULL;
    size_t lcap = 0;
    /* header: first non-blank, non-comment record */
    for (;;) {
        while (pos < n && text[pos] == '#') {
            while (pos < n && text[pos] != '\n')
                pos++;
            if (pos < n) {
                pos++;
                line++;
            }
        }
        int r = read_record(text, n, &pos, &line, path, &hdr);
        if (r < 0)
            goto fail;
        if (r == 0) {
            uhpc_error_set(UHPC_EFORMAT, "%s: empty file, expected a header row", path);
            goto fail;
        }
        if (!is_blank_record(&hdr, 0))
            break;
        sv_free(&hdr);
    }
    for (size_t i = 0; i < hdr.n; i++) {
        if (!hdr.v[i][0]) {
            uhpc_error_set(UHPC_EFORMAT, "%s: header column %zu has no name", path, i + 1);
            goto fail;
        }
        for (size_t j = 0; j < i; j++)
            if (!strcmp(hdr.v[i], hdr.v[j])) {
                uhpc_error_set(UHPC_EFORMAT, "%s: header names column \"%s\" twice", path,
                               hdr.v[i]);
                goto fail;
            }
    }
    for (;;) {
        long rec_line = line;
        size_t before = cells.n;
        int r = read_record(text, n, &pos, &line, path, &cells);
        if (r < 0)
            goto fail;
        if (r == 0)
            break;
        if (is_blank_record(&cells, before)) {
            free(cells.v[--cells.n]);
            continue;
        }
        if (cells.n - before != hdr.n) {
            uhpc_error_set(UHPC_EFORMAT, "%s: line %ld: %zu fields, the header has %zu", path,
                           rec_line, cells.n - before, hdr.n);
            goto fail;
        }
        size_t row = before / hdr.n;
        if (row >= lcap) {
            lcap = lcap ? 2 * lcap : 64;
            long *nl = realloc(lines, lcap * sizeof *nl);
            if (!nl) {
                uhpc_error_set(UHPC_ENOMEM, "out of memory reading CSV");
                goto fail;
            }
            lines = nl;
        }
        lines[row] = rec_line;
    }
    t->ncols = hdr.n;
    t->names = hdr.v;
    t->nrows = hdr.n ? cells.n / hdr.n : 0;
    t->cells = cells.v;
    t->line = lines;
    return 0;
fail:
    sv_free(&hdr);
    sv_free(&cells);
    free(lines);
    return -1;
}

int uhpc_csv_read(const char *path, uhpc_csv *t)
{
    char *data;
    size_t n;
    memset(t, 0, sizeof *t);
    if (uhpc_read_file(path, &data, &n))
        return -1;
    int rc = uhpc_csv_parse(data, n, path, t);
    free(data);
    return rc;
}

void uhpc_csv_free(uhpc_csv *t)
{
    for (size_t i = 0; i < t->ncols; i++)
        free(t->names[i]);
    for (size_t i = 0; i < t->nrows * t->ncols; i++)
        free(t->cells[i]);
    free(t->names);
    free(t->cells);
    free(t->line);
    memset(t, 0, sizeof *t);
}

int uhpc_csv_col(const uhpc_csv *t, const char *name, int required)
{
    for (size_t i = 0; i < t->ncols; i++)
        if (!strcmp(t->names[i], name))
            return (int)i;
    if (required)
        uhpc_error_set(UHPC_EKEY, "%s: missing column \"%s\"", t->path, name);
    return -1;
}

const char *uhpc_csv_cell(const uhpc_csv *t, size_t row, int col)
{
    return t->cells[row * t->ncols + (size_t)col];
}

int uhpc_csv_double(const uhpc_csv *t, size_t row, int col, double *v)
{
    const char *s = uhpc_csv_cell(t, row, col);
    char *end;
    errno = 0;
    *v = strtod(s, &end);
    if (!*s || *end || errno == ERANGE || !isfinite(*v))
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: line %ld, column %s: \"%s\" is not a finite number", t->path,
                              t->line[row], t->names[col], s);
    return 0;
}

int uhpc_csv_long(const uhpc_csv *t, size_t row, int col, long *v)
{
    const char *s = uhpc_csv_cell(t, row, col);
    char *end;
    errno = 0;
    *v = strtol(s, &end, 10);
    if (!*s || *end || errno == ERANGE) {
        /* accept integral values written as floats ("1e6", "300.0") */
        double d = strtod(s, &end);
        if (*s && !*end && isfinite(d) && d == floor(d) && fabs(d) < 9e15) {
            *v = (long)d;
            return 0;
        }
        return uhpc_error_set(UHPC_EFORMAT, "%s: line %ld, column %s: \"%s\" is not an integer",
                              t->path, t->line[row], t->names[col], s);
    }
    return 0;
}
