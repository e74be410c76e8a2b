/* Shape measures from a component map that is already at hand (uhpc_segment's particle step),
 * without labelling the image again: rec[i] is the record of component comp[i] of map (ncomp
 * components, as uhpc_particles_find numbers them). */
#ifndef UHPC_PARTICLES_PRIVATE_H
#define UHPC_PARTICLES_PRIVATE_H
#include "uhpc/imaging.h"

int uhpc_particles_shape_map(const uint32_t *map, size_t ncomp, size_t width, size_t height,
                             const uhpc_particle *rec, const uint32_t *comp, size_t n,
                             uhpc_particle_shape *out);

#endif
