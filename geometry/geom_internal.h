/* Private helpers shared by the geometry sources (not part of the public API). */
#ifndef UHPC_GEOM_INTERNAL_H
#define UHPC_GEOM_INTERNAL_H

#include "uhpc/geometry.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Centroid, bounding box and equivalent diameter from the vertex/face arrays (C side). */
void uhpc_mesh_finish(uhpc_mesh *m);

/* Stream seeds: one independent GSL generator per stage, derived from the user seed with
 * splitmix64 so that stages do not share random numbers (changing one stage's consumption does
 * not shift another's). */
enum { UHPC_STREAM_GRAINS = 1, UHPC_STREAM_PACK = 2, UHPC_STREAM_CLINKER = 3 };
uint64_t uhpc_stream_seed(uint64_t seed, int stream);

/* Peak resident set size of this process [kB] (getrusage). */
size_t uhpc_peak_rss_kb(void);

#ifdef __cplusplus
}
#endif
#endif
