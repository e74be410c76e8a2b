/* Private pieces of uhpc stitch shared by imaging/stitch_*.c. */
#ifndef UHPC_STITCH_PRIVATE_H
#define UHPC_STITCH_PRIVATE_H

#include "uhpc/imaging.h"

#include <stddef.h>
#include <stdint.h>

/* A tile held as 16-bit integers (tiles are 8/16-bit grey: exact, and half the memory of float). */
typedef struct {
    uint16_t *px;
    size_t w, h;
} stitch_pix;

/* Lazy tile store: a tile is read on first use and freed when release() says nobody needs it.
 * bytes / peak track what it holds (for the peak_bytes report). */
typedef struct {
    const uhpc_tileset *ts;
    stitch_pix *tile;
    size_t bytes, peak;
} stitch_cache;

int stitch_cache_init(stitch_cache *c, const uhpc_tileset *ts);
/* Read tile i if not loaded (check its size against the set). Not thread-safe: call from one
 * thread. */
int stitch_cache_get(stitch_cache *c, size_t i);
void stitch_cache_release(stitch_cache *c, size_t i);
void stitch_cache_free(stitch_cache *c);

/* Threads for an OpenMP region: p->threads or all. */
int stitch_threads(const uhpc_stitch_params *p);

/* Pair registration on 16-bit or float tiles through one accessor. */
typedef struct {
    const float *f;
    const uint16_t *u;
    size_t w, h;
} stitch_view;

int stitch_pair_view(const stitch_view *a, const stitch_view *b, const double nominal[2],
                     const uhpc_stitch_params *p, uhpc_stitch_link *link);

/* Mosaic geometry from the solved positions (in the approximate frame): bounding box, crop. */
int stitch_geometry(const uhpc_tileset *ts, const uhpc_stitch_params *p, uhpc_stitch_result *r,
                    const double *xs, const double *ys);

/* Fuse mosaic rows [y0, y0 + rows) into out (width r->width); the cache holds tiles that cross
 * rows at or after y0 and frees those that ended above. */
int stitch_fuse_rows(stitch_cache *c, const uhpc_stitch_params *p, const uhpc_stitch_result *r,
                     size_t y0, size_t rows, float *out, float *wsum);

double stitch_hann_taper(size_t i, size_t n, size_t taper);

#endif
