/* Copies of a scene for other codes (docs/export.md), each written atomically:
 *  - particles and bonds: a LAMMPS data file (SI units, atom style "hybrid sphere bond", or
 *    bpm/sphere with bpm != 0) and a VTK XML unstructured grid (.vtu) (core/export.c);
 *  - the placed grains of a packed scene as surface meshes: binary STL or .vtu
 *    (geometry/grains_export.c; it reads the grain library, so it lives in uhpc_geometry). */
#ifndef UHPC_EXPORT_H
#define UHPC_EXPORT_H

#include "uhpc/geometry.h"
#include "uhpc/scene.h"

int uhpc_export_lammps(const uhpc_scene *s, const char *path, int bpm);
int uhpc_export_vtu(const uhpc_scene *s, const char *path);

enum { UHPC_GRAINS_STL = 0, UHPC_GRAINS_VTU = 1 };
typedef struct {
    size_t grains, meshes, triangles;
    double volume; /* sum of the grains' stored volumes [m^3] */
} uhpc_grains_export_info;
/* Write the grains recorded in scene's /grains (uhpc pack) posed in the specimen, in metres:
 * each grain's library mesh mapped by its stored transform. The meshes are read from `meshes`
 * (files or directories, as for uhpc pack; nmeshes == 0: the files recorded in /grains) with the
 * options o (units, repair) and matched to the recorded ones by SHA-256 and shell; a recorded
 * mesh not found, or found with another volume, is an error. STL: binary, one closed shell per
 * grain in grain order. VTU: triangles grain by grain, cell fields "grain" (the index in
 * /grains, = /particles/grain) and "mesh" (the library index). info (optional): counts. */
int uhpc_export_grains(const char *scene, const char *const *meshes, size_t nmeshes,
                       const uhpc_mesh_opts *o, const char *out, int format,
                       uhpc_grains_export_info *info);

#endif
