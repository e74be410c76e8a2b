/* uhpc stitch outputs: stitch.json (positions, links with correlations and residuals, dropped
 * links, timings) and a FIJI TileConfiguration.registered.txt in mosaic.tif coordinates. */
#ifndef _DEFAULT_SOURCE
#define _DEFAULT_SOURCE /* realpath */
#endif
#include "stitch_private.h"
#include "uhpc/core.h"

#include <jansson.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static json_t *jnum(double v)
{
    return isfinite(v) ? json_real(v) : json_null();
}

static const char *link_status_name(uhpc_stitch_link_status s)
{
    return s == UHPC_LINK_OK ? "ok" : s == UHPC_LINK_DROPPED ? "dropped" : "rejected";
}

static const char *blend_name(uhpc_stitch_blend b)
{
    return b == UHPC_BLEND_LINEAR ? "linear" : b == UHPC_BLEND_AVERAGE ? "average" : "fiji";
}

char *uhpc_stitch_json(const uhpc_tileset *ts, const uhpc_stitch_params *p,
                       const uhpc_stitch_result *r)
{
    json_t *o = json_object();
    json_object_set_new(o, "source", json_string(ts->source));
    json_object_set_new(o, "version", json_string(uhpc_version()));
    json_t *in = json_object();
    json_object_set_new(in, "tiles", json_integer((json_int_t)ts->n));
    json_object_set_new(in, "tile_width", json_integer((json_int_t)ts->width));
    json_object_set_new(in, "tile_height", json_integer((json_int_t)ts->height));
    json_object_set_new(in, "bits", json_integer(ts->bits));
    if (ts->rows > 0) {
        json_object_set_new(in, "rows", json_integer(ts->rows));
        json_object_set_new(in, "cols", json_integer(ts->cols));
    }
    json_object_set_new(o, "input", in);
    json_t *par = json_object();
    json_object_set_new(par, "threshold", json_real(p->threshold));
    json_object_set_new(par, "peaks", json_integer(p->peaks));
    json_object_set_new(par, "subpixel", json_boolean(p->subpixel));
    json_object_set_new(par, "min_overlap", json_real(p->min_overlap));
    json_object_set_new(par, "max_shift", json_real(p->max_shift));
    json_object_set_new(par, "rel_threshold", json_real(p->rel_threshold));
    json_object_set_new(par, "abs_threshold", json_real(p->abs_threshold));
    json_object_set_new(par, "blend", json_string(blend_name(p->blend)));
    json_object_set_new(par, "blend_fraction", json_real(p->blend_fraction));
    json_object_set_new(par, "interpolate", json_boolean(p->interpolate));
    json_object_set_new(o, "parameters", par);
    json_t *m = json_object();
    json_object_set_new(m, "width", json_integer((json_int_t)r->width));
    json_object_set_new(m, "height", json_integer((json_int_t)r->height));
    json_object_set_new(m, "bits", json_integer(r->bits));
    json_object_set_new(m, "pixel_size_um",
                        r->pixel_size_um > 0 ? json_real(r->pixel_size_um) : json_null());
    json_object_set_new(m, "full_width", json_integer((json_int_t)r->full_width));
    json_object_set_new(m, "full_height", json_integer((json_int_t)r->full_height));
    json_object_set_new(m, "crop",
                        json_pack("[I,I,I,I]", (json_int_t)r->crop_x, (json_int_t)r->crop_y,
                                  (json_int_t)r->width, (json_int_t)r->height));
    json_object_set_new(o, "mosaic", m);
    json_t *pl = json_object();
    json_object_set_new(pl, "links", json_integer((json_int_t)r->nlinks));
    json_object_set_new(pl, "rejected", json_integer((json_int_t)r->nrejected));
    json_object_set_new(pl, "dropped", json_integer((json_int_t)r->ndropped));
    json_object_set_new(pl, "components", json_integer(r->ncomponents));
    json_object_set_new(pl, "rounds", json_integer(r->rounds));
    json_object_set_new(pl, "residual_mean_px", jnum(r->residual_mean));
    json_object_set_new(pl, "residual_max_px", jnum(r->residual_max));
    size_t nlay = 0;
    for (size_t i = 0; i < r->n; i++)
        nlay += r->placed_by_layout[i] != 0;
    json_object_set_new(pl, "placed_by_layout", json_integer((json_int_t)nlay));
    json_object_set_new(o, "placement", pl);
    json_t *tiles = json_array();
    for (size_t i = 0; i < ts->n && i < r->n; i++) {
        const uhpc_stitch_tile *t = &ts->tile[i];
        json_t *j = json_object();
        json_object_set_new(j, "file", json_string(t->path));
        json_object_set_new(j, "index", json_integer(t->index));
        if (t->row >= 0) {
            json_object_set_new(j, "row", json_integer(t->row));
            json_object_set_new(j, "col", json_integer(t->col));
        }
        json_object_set_new(j, "x", jnum(r->x[i]));
        json_object_set_new(j, "y", jnum(r->y[i]));
        json_object_set_new(j, "approx_x", jnum(t->x0));
        json_object_set_new(j, "approx_y", jnum(t->y0));
        json_object_set_new(j, "component", json_integer(r->component[i]));
        json_object_set_new(j, "placed_by_layout", json_boolean(r->placed_by_layout[i]));
        json_array_append_new(tiles, j);
    }
    json_object_set_new(o, "tiles", tiles);
    json_t *links = json_array(), *dropped = json_array();
    for (size_t l = 0; l < r->nlinks; l++) {
        const uhpc_stitch_link *L = &r->link[l];
        json_t *j = json_object();
        json_object_set_new(j, "a", json_integer((json_int_t)L->a));
        json_object_set_new(j, "b", json_integer((json_int_t)L->b));
        json_object_set_new(j, "status", json_string(link_status_name(L->status)));
        json_object_set_new(j, "r", jnum(L->r));
        json_object_set_new(j, "phase_peak", jnum(L->r_phase));
        json_object_set_new(j, "peak_rank", json_integer(L->peak_rank));
        json_object_set_new(j, "overlap_px", json_integer((json_int_t)L->overlap_px));
        json_object_set_new(j, "approx_dx", jnum(L->nominal[0]));
        json_object_set_new(j, "approx_dy", jnum(L->nominal[1]));
        json_object_set_new(j, "dx", jnum(L->shift[0]));
        json_object_set_new(j, "dy", jnum(L->shift[1]));
        json_object_set_new(j, "residual_px", jnum(L->residual));
        if (L->status == UHPC_LINK_DROPPED) {
            json_object_set_new(j, "drop_round", json_integer(L->drop_round));
            json_object_set_new(j, "residual_when_dropped_px", jnum(L->residual_dropped));
            json_array_append_new(dropped, json_integer((json_int_t)l));
        }
        json_array_append_new(links, j);
    }
    json_object_set_new(o, "links", links);
    json_object_set_new(o, "dropped_links", dropped);
    json_t *tm = json_object(), *pk = json_object();
    for (int k = 0; k < UHPC_STITCH_NTIMES; k++) {
        json_object_set_new(tm, uhpc_stitch_time_names[k], json_real(r->timings_s[k]));
        json_object_set_new(pk, uhpc_stitch_time_names[k],
                            json_real((double)r->peak_bytes[k] / 1048576.0));
    }
    json_object_set_new(o, "timings_s", tm);
    json_object_set_new(o, "working_set_mib", pk);
    char *s = json_dumps(o, JSON_INDENT(2) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(10));
    json_decref(o);
    if (!s)
        uhpc_error_set(UHPC_ENOMEM, "stitch: out of memory for stitch.json");
    return s;
}

/* FIJI's format with the registered positions. FIJI resolves names relative to the configuration's
 * folder, which is the output folder here, so the tiles are named by absolute path. */
static char *registered_config(const uhpc_tileset *ts, const uhpc_stitch_result *r)
{
    size_t cap = 256 + ts->n * 4200, n = 0;
    char *s = malloc(cap);
    if (!s) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory");
        return NULL;
    }
    n += (size_t)snprintf(s + n, cap - n,
                          "# Define the number of dimensions we are working on\ndim = 2\n\n"
                          "# Define the image coordinates (uhpc stitch, mosaic.tif pixels)\n");
    for (size_t i = 0; i < ts->n; i++) {
        char abs[PATH_MAX];
        const char *name = realpath(ts->tile[i].path, abs) ? abs : ts->tile[i].path;
        n += (size_t)snprintf(s + n, cap - n, "%s; ; (%.6f, %.6f)\n", name, r->x[i], r->y[i]);
    }
    return s;
}

int uhpc_stitch_write(const char *dir, const uhpc_tileset *ts, const uhpc_stitch_params *p,
                      uhpc_stitch_result *r, uhpc_pathlist *written)
{
    char path[4200];
    snprintf(path, sizeof path, "%s/mosaic.tif", dir);
    if (uhpc_stitch_fuse_tiff(path, ts, p, r) || uhpc_pathlist_add(written, path))
        return -1;
    snprintf(path, sizeof path, "%s/coverage.tif", dir);
    if (uhpc_stitch_write_coverage(path, ts, r) || uhpc_pathlist_add(written, path))
        return -1;
    snprintf(path, sizeof path, "%s/TileConfiguration.registered.txt", dir);
    char *cfg = registered_config(ts, r);
    if (!cfg)
        return -1;
    int rc = uhpc_write_file_atomic(path, cfg, strlen(cfg));
    free(cfg);
    if (rc || uhpc_pathlist_add(written, path))
        return -1;
    snprintf(path, sizeof path, "%s/stitch.json", dir);
    char *js = uhpc_stitch_json(ts, p, r);
    if (!js)
        return -1;
    size_t len = strlen(js);
    js[len] = '\n'; /* json_dumps leaves room only for the NUL; write it as the final newline */
    rc = uhpc_write_file_atomic(path, js, len + 1);
    free(js);
    if (rc || uhpc_pathlist_add(written, path))
        return -1;
    return 0;
}
