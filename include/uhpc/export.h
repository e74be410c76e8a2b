/* ASCII copies of a scene for other codes (docs/export.md): a LAMMPS data file (SI units, atom
 * style "hybrid sphere bond", or bpm/sphere with bpm != 0) and a VTK XML unstructured grid
 * (.vtu). Written atomically. */
#ifndef UHPC_EXPORT_H
#define UHPC_EXPORT_H

#include "uhpc/scene.h"

int uhpc_export_lammps(const uhpc_scene *s, const char *path, int bpm);
int uhpc_export_vtu(const uhpc_scene *s, const char *path);

#endif
