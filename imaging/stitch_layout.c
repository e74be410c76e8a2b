/* uhpc stitch input: grid layouts (row-by-row, column-by-column, serpentine from any corner) and
 * FIJI TileConfiguration.txt files, turned into a tile set whose every tile has been probed.
 * The layout vocabulary follows FIJI's Grid/Collection stitching (paper ref. [28]); the paper's
 * acquisition is a serpentine with 20 % overlap in x and y (Section 3.2). */
#ifndef _GNU_SOURCE
#define _GNU_SOURCE /* strverscmp: natural order of numbered tile names */
#endif
#include "stitch_private.h"
#include "uhpc/core.h"

#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

void uhpc_stitch_layout_defaults(uhpc_stitch_layout *l)
{
    memset(l, 0, sizeof *l);
    l->order = UHPC_STITCH_SNAKE_ROWS;
    l->start = UHPC_STITCH_TOP_LEFT;
    l->overlap_x = l->overlap_y = 0.2;
}

int uhpc_stitch_parse_grid(const char *s, int *rows, int *cols)
{
    int r = 0, c = 0, n = 0;
    if (!s || sscanf(s, "%dx%d%n", &r, &c, &n) != 2 || s[n] || r < 1 || c < 1 || r > 10000 ||
        c > 10000 || (long)r * c > 1000000)
        return uhpc_error_set(UHPC_EINVAL,
                              "grid \"%s\": expected ROWSxCOLS with positive counts (e.g. 7x7)",
                              s ? s : "");
    *rows = r;
    *cols = c;
    return 0;
}

static const char *const order_names[] = {"row", "column", "snake-row", "snake-column"};
static const char *const corner_names[] = {"top-left", "top-right", "bottom-left", "bottom-right"};

const char *uhpc_stitch_order_name(uhpc_stitch_order o)
{
    return (unsigned)o < 4 ? order_names[o] : "?";
}

const char *uhpc_stitch_corner_name(uhpc_stitch_corner c)
{
    return (unsigned)c < 4 ? corner_names[c] : "?";
}

int uhpc_stitch_parse_order(const char *s, uhpc_stitch_order *o)
{
    static const struct {
        const char *name;
        uhpc_stitch_order o;
    } t[] = {{"row", UHPC_STITCH_ROW_BY_ROW},
             {"rows", UHPC_STITCH_ROW_BY_ROW},
             {"row-by-row", UHPC_STITCH_ROW_BY_ROW},
             {"column", UHPC_STITCH_COLUMN_BY_COLUMN},
             {"columns", UHPC_STITCH_COLUMN_BY_COLUMN},
             {"column-by-column", UHPC_STITCH_COLUMN_BY_COLUMN},
             {"snake-row", UHPC_STITCH_SNAKE_ROWS},
             {"snake-rows", UHPC_STITCH_SNAKE_ROWS},
             {"snake", UHPC_STITCH_SNAKE_ROWS},
             {"serpentine", UHPC_STITCH_SNAKE_ROWS},
             {"snake-column", UHPC_STITCH_SNAKE_COLUMNS},
             {"snake-columns", UHPC_STITCH_SNAKE_COLUMNS}};
    for (size_t i = 0; s && i < sizeof t / sizeof t[0]; i++)
        if (!strcasecmp(s, t[i].name)) {
            *o = t[i].o;
            return 0;
        }
    return uhpc_error_set(
        UHPC_EINVAL, "order \"%s\": expected row, column, snake-row or snake-column", s ? s : "");
}

int uhpc_stitch_parse_corner(const char *s, uhpc_stitch_corner *c)
{
    static const struct {
        const char *name;
        uhpc_stitch_corner c;
    } t[] = {{"top-left", UHPC_STITCH_TOP_LEFT},         {"tl", UHPC_STITCH_TOP_LEFT},
             {"top-right", UHPC_STITCH_TOP_RIGHT},       {"tr", UHPC_STITCH_TOP_RIGHT},
             {"bottom-left", UHPC_STITCH_BOTTOM_LEFT},   {"bl", UHPC_STITCH_BOTTOM_LEFT},
             {"bottom-right", UHPC_STITCH_BOTTOM_RIGHT}, {"br", UHPC_STITCH_BOTTOM_RIGHT}};
    for (size_t i = 0; s && i < sizeof t / sizeof t[0]; i++)
        if (!strcasecmp(s, t[i].name)) {
            *c = t[i].c;
            return 0;
        }
    return uhpc_error_set(UHPC_EINVAL,
                          "start corner \"%s\": expected top-left, top-right, bottom-left or "
                          "bottom-right",
                          s ? s : "");
}

void uhpc_stitch_grid_cell(const uhpc_stitch_layout *l, int k, int *row, int *col)
{
    int r, c;
    switch (l->order) {
    case UHPC_STITCH_COLUMN_BY_COLUMN:
        c = k / l->rows, r = k % l->rows;
        break;
    case UHPC_STITCH_SNAKE_ROWS:
        r = k / l->cols, c = k % l->cols;
        if (r % 2)
            c = l->cols - 1 - c;
        break;
    case UHPC_STITCH_SNAKE_COLUMNS:
        c = k / l->rows, r = k % l->rows;
        if (c % 2)
            r = l->rows - 1 - r;
        break;
    default:
        r = k / l->cols, c = k % l->cols;
        break;
    }
    /* a start on the right / at the bottom mirrors the walk */
    if (l->start == UHPC_STITCH_TOP_RIGHT || l->start == UHPC_STITCH_BOTTOM_RIGHT)
        c = l->cols - 1 - c;
    if (l->start == UHPC_STITCH_BOTTOM_LEFT || l->start == UHPC_STITCH_BOTTOM_RIGHT)
        r = l->rows - 1 - r;
    *row = r;
    *col = c;
}

void uhpc_tileset_free(uhpc_tileset *ts)
{
    if (ts) {
        free(ts->tile);
        memset(ts, 0, sizeof *ts);
    }
}

/* Probe every tile: exists, readable grey 8/16-bit, all the same size and depth. */
static int probe_all(uhpc_tileset *ts)
{
    double ps = -1;
    for (size_t i = 0; i < ts->n; i++) {
        uhpc_image_info info;
        if (uhpc_image_probe(ts->tile[i].path, &info))
            return -1;
        if (i == 0) {
            ts->width = info.width;
            ts->height = info.height;
            ts->bits = info.bits;
            ps = info.pixel_size_um;
        } else if (info.width != ts->width || info.height != ts->height) {
            return uhpc_error_set(UHPC_EFORMAT,
                                  "%s: tile is %zu x %zu px but %s is %zu x %zu; all tiles must "
                                  "have the same size",
                                  ts->tile[i].path, info.width, info.height, ts->tile[0].path,
                                  ts->width, ts->height);
        } else if (info.bits != ts->bits) {
            return uhpc_error_set(UHPC_EFORMAT,
                                  "%s: tile is %d-bit but %s is %d-bit; all tiles must have the "
                                  "same depth",
                                  ts->tile[i].path, info.bits, ts->tile[0].path, ts->bits);
        } else if (fabs(info.pixel_size_um - ps) > 1e-6 * fabs(ps)) {
            ps = 0; /* unequal pixel sizes: unknown unless given */
        }
    }
    ts->pixel_size_um = ps > 0 ? ps : 0;
    if (ts->width < 16 || ts->height < 16)
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: tiles of %zu x %zu px are too small to stitch "
                              "(at least 16 x 16)",
                              ts->tile[0].path, ts->width, ts->height);
    return 0;
}

static int check_layout(const uhpc_stitch_layout *l)
{
    if (l->rows < 1 || l->cols < 1)
        return uhpc_error_set(UHPC_EINVAL,
                              "layout: grid %d x %d must have at least one row and "
                              "one column",
                              l->rows, l->cols);
    if (!(l->overlap_x >= 0 && l->overlap_x < 1) || !(l->overlap_y >= 0 && l->overlap_y < 1))
        return uhpc_error_set(UHPC_ERANGE,
                              "layout: overlap %g,%g out of range; expected a fraction in [0, 1)",
                              l->overlap_x, l->overlap_y);
    if ((unsigned)l->order > 3 || (unsigned)l->start > 3)
        return uhpc_error_set(UHPC_EINVAL, "layout: unknown order or start corner");
    return 0;
}

static int cmp_tile_cell(const void *a, const void *b)
{
    const uhpc_stitch_tile *p = a, *q = b;
    if (p->row != q->row)
        return p->row < q->row ? -1 : 1;
    return p->col < q->col ? -1 : p->col > q->col;
}

int uhpc_tileset_from_paths(uhpc_tileset *ts, const uhpc_stitch_layout *l, const char *const *paths,
                            size_t n)
{
    memset(ts, 0, sizeof *ts);
    if (check_layout(l))
        return -1;
    size_t want = (size_t)l->rows * (size_t)l->cols;
    if (n != want)
        return uhpc_error_set(UHPC_EINVAL, "layout %dx%d needs %zu tiles but %zu were given",
                              l->rows, l->cols, want, n);
    ts->tile = uhpc_calloc(n, sizeof *ts->tile, "tile list");
    if (!ts->tile)
        return -1;
    ts->n = n;
    ts->rows = l->rows;
    ts->cols = l->cols;
    for (size_t k = 0; k < n; k++) {
        uhpc_stitch_tile *t = &ts->tile[k];
        if (strlen(paths[k]) >= sizeof t->path) {
            uhpc_tileset_free(ts);
            return uhpc_error_set(UHPC_EINVAL, "tile path too long: %.80s...", paths[k]);
        }
        snprintf(t->path, sizeof t->path, "%s", paths[k]);
        t->index = (int)k;
        uhpc_stitch_grid_cell(l, (int)k, &t->row, &t->col);
    }
    if (probe_all(ts)) {
        uhpc_tileset_free(ts);
        return -1;
    }
    /* nominal positions from the overlap (FIJI: step = (1 - overlap) * tile size) */
    for (size_t k = 0; k < n; k++) {
        ts->tile[k].x0 = ts->tile[k].col * (1.0 - l->overlap_x) * (double)ts->width;
        ts->tile[k].y0 = ts->tile[k].row * (1.0 - l->overlap_y) * (double)ts->height;
    }
    qsort(ts->tile, n, sizeof *ts->tile, cmp_tile_cell);
    return 0;
}

static int has_image_ext(const char *n)
{
    const char *e = strrchr(n, '.');
    return e && (!strcasecmp(e, ".tif") || !strcasecmp(e, ".tiff") || !strcasecmp(e, ".png") ||
                 !strcasecmp(e, ".bmp") || !strcasecmp(e, ".jpg") || !strcasecmp(e, ".jpeg"));
}

static int cmp_natural(const void *a, const void *b)
{
    return strverscmp(*(char *const *)a, *(char *const *)b);
}

/* Expand a FIJI file-name pattern: the first "{i...}" becomes the index, zero-padded to the count
 * of i's. */
static int expand_pattern(const char *pattern, long index, char *out, size_t n)
{
    const char *b = strchr(pattern, '{');
    const char *e = b ? strchr(b, '}') : NULL;
    size_t w = e ? (size_t)(e - b - 1) : 0;
    for (size_t k = 0; b && k < w; k++)
        if (b[1 + k] != 'i')
            w = 0;
    if (!b || !e || w == 0)
        return uhpc_error_set(UHPC_EINVAL,
                              "file pattern \"%s\": expected one {i}, {ii}, {iii}... for the tile "
                              "index",
                              pattern);
    int len = snprintf(out, n, "%.*s%0*ld%s", (int)(b - pattern), pattern, (int)w, index, e + 1);
    if (len < 0 || (size_t)len >= n)
        return uhpc_error_set(UHPC_EINVAL, "file pattern \"%s\": name too long", pattern);
    return 0;
}

int uhpc_tileset_from_dir(uhpc_tileset *ts, const uhpc_stitch_layout *l, const char *dir,
                          const char *pattern, int first_index)
{
    memset(ts, 0, sizeof *ts);
    if (check_layout(l))
        return -1;
    struct stat st;
    if (stat(dir, &st) != 0)
        return uhpc_error_set(errno == ENOENT ? UHPC_ENOTFOUND : UHPC_EIO, "%s: cannot open: %s",
                              dir, strerror(errno));
    if (!S_ISDIR(st.st_mode))
        return uhpc_error_set(UHPC_EINVAL,
                              "%s: not a directory (a tile set is a directory of "
                              "tiles plus --grid, or a TileConfiguration.txt)",
                              dir);
    size_t want = (size_t)l->rows * (size_t)l->cols, m = 0, cap = 0;
    char **names = NULL;
    int rc = -1;
    if (pattern) {
        names = uhpc_calloc(want, sizeof *names, "tile list");
        if (!names)
            return -1;
        for (size_t k = 0; k < want; k++, m++) {
            char name[4096], path[8192];
            if (expand_pattern(pattern, first_index + (long)k, name, sizeof name))
                goto done;
            snprintf(path, sizeof path, "%s/%s", dir, name);
            if (stat(path, &st) != 0) {
                uhpc_error_set(UHPC_ENOTFOUND,
                               "%s: tile %zu of the %dx%d grid is missing (pattern \"%s\", "
                               "first index %d)",
                               path, k + 1, l->rows, l->cols, pattern, first_index);
                goto done;
            }
            names[k] = strdup(path);
            if (!names[k]) {
                uhpc_error_set(UHPC_ENOMEM, "out of memory");
                goto done;
            }
        }
    } else {
        DIR *d = opendir(dir);
        if (!d)
            return uhpc_error_set(UHPC_EIO, "%s: cannot list: %s", dir, strerror(errno));
        struct dirent *e;
        while ((e = readdir(d))) {
            if (e->d_name[0] == '.' || !has_image_ext(e->d_name))
                continue;
            if (m == cap) {
                cap = cap ? 2 * cap : 64;
                char **nn = realloc(names, cap * sizeof *names);
                if (!nn) {
                    closedir(d);
                    uhpc_error_set(UHPC_ENOMEM, "out of memory");
                    goto done;
                }
                names = nn;
            }
            size_t len = strlen(dir) + strlen(e->d_name) + 2;
            names[m] = malloc(len);
            if (!names[m]) {
                closedir(d);
                uhpc_error_set(UHPC_ENOMEM, "out of memory");
                goto done;
            }
            snprintf(names[m++], len, "%s/%s", dir, e->d_name);
        }
        closedir(d);
        if (m)
            qsort(names, m, sizeof *names, cmp_natural);
        if (m != want) {
            uhpc_error_set(
                UHPC_EINVAL,
                "%s: holds %zu tile image%s (.tif/.tiff/.jpg/.jpeg/.png/.bmp) but the %dx%d grid "
                "needs %zu%s",
                dir, m, m == 1 ? "" : "s", l->rows, l->cols, want,
                m < want ? " (missing tiles?)" : "");
            goto done;
        }
    }
    rc = uhpc_tileset_from_paths(ts, l, (const char *const *)names, m);
    if (!rc)
        snprintf(ts->source, sizeof ts->source, "%s", dir);
done:
    for (size_t k = 0; k < m; k++)
        free(names[k]);
    free(names);
    return rc;
}

static char *trim(char *s)
{
    while (isspace((unsigned char)*s))
        s++;
    size_t n = strlen(s);
    while (n && isspace((unsigned char)s[n - 1]))
        s[--n] = 0;
    return s;
}

int uhpc_tileset_from_config(uhpc_tileset *ts, const char *config_path)
{
    memset(ts, 0, sizeof *ts);
    char *text = NULL;
    size_t len;
    if (uhpc_read_file(config_path, &text, &len))
        return -1;
    char base[4096];
    snprintf(base, sizeof base, "%s", config_path);
    char *slash = strrchr(base, '/');
    if (slash)
        *slash = 0;
    else
        snprintf(base, sizeof base, ".");
    size_t cap = 0;
    int dim = 0, lineno = 0;
    for (char *line = text, *next; line; line = next) {
        next = strchr(line, '\n');
        if (next)
            *next++ = 0;
        lineno++;
        char *l = trim(line);
        if (!*l || *l == '#')
            continue;
        if (!strncasecmp(l, "dim", 3) && strchr(l, '=') && !strchr(l, ';')) {
            if (sscanf(strchr(l, '=') + 1, "%d", &dim) != 1 || dim != 2) {
                uhpc_error_set(UHPC_EFORMAT,
                               "%s:%d: \"%s\": only 2-D tile configurations (dim = 2) are "
                               "supported",
                               config_path, lineno, l);
                goto fail;
            }
            continue;
        }
        if (!strncasecmp(l, "multiseries", 11)) {
            uhpc_error_set(UHPC_EFORMAT,
                           "%s:%d: multi-series files are not supported; list one image per "
                           "tile",
                           config_path, lineno);
            goto fail;
        }
        char *s1 = strchr(l, ';'), *s2 = s1 ? strchr(s1 + 1, ';') : NULL;
        if (!s1 || !s2) {
            uhpc_error_set(UHPC_EFORMAT,
                           "%s:%d: expected \"file; ; (x, y)\" or \"dim = 2\", got \"%.60s\"",
                           config_path, lineno, l);
            goto fail;
        }
        *s1 = 0;
        char *name = trim(l), *coord = trim(s2 + 1);
        double x, y;
        int n = 0;
        if (sscanf(coord, "( %lf , %lf )%n", &x, &y, &n) != 2 || coord[n] || !isfinite(x) ||
            !isfinite(y)) {
            uhpc_error_set(UHPC_EFORMAT,
                           "%s:%d: coordinates \"%s\" of %s: expected \"(x, y)\" with two finite "
                           "numbers",
                           config_path, lineno, coord, name);
            goto fail;
        }
        if (!*name) {
            uhpc_error_set(UHPC_EFORMAT, "%s:%d: empty file name", config_path, lineno);
            goto fail;
        }
        if (ts->n == cap) {
            cap = cap ? 2 * cap : 64;
            void *nt = realloc(ts->tile, cap * sizeof *ts->tile);
            if (!nt) {
                uhpc_error_set(UHPC_ENOMEM, "out of memory");
                goto fail;
            }
            ts->tile = nt;
        }
        uhpc_stitch_tile *t = &ts->tile[ts->n];
        memset(t, 0, sizeof *t);
        int pl = name[0] == '/' ? snprintf(t->path, sizeof t->path, "%s", name)
                                : snprintf(t->path, sizeof t->path, "%s/%s", base, name);
        if (pl < 0 || (size_t)pl >= sizeof t->path) {
            uhpc_error_set(UHPC_EINVAL, "%s:%d: tile path too long", config_path, lineno);
            goto fail;
        }
        t->index = (int)ts->n;
        t->row = t->col = -1;
        t->x0 = x;
        t->y0 = y;
        ts->n++;
    }
    if (ts->n == 0) {
        uhpc_error_set(UHPC_EFORMAT, "%s: no tiles listed (expected lines \"file; ; (x, y)\")",
                       config_path);
        goto fail;
    }
    for (size_t i = 0; i < ts->n; i++)
        for (size_t j = i + 1; j < ts->n; j++)
            if (!strcmp(ts->tile[i].path, ts->tile[j].path)) {
                uhpc_error_set(UHPC_EFORMAT, "%s: tile %s is listed twice", config_path,
                               ts->tile[i].path);
                goto fail;
            }
    if (probe_all(ts))
        goto fail;
    snprintf(ts->source, sizeof ts->source, "%s", config_path);
    free(text);
    return 0;
fail:
    free(text);
    uhpc_tileset_free(ts);
    return -1;
}
