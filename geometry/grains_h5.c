/* The placed grains in the scene file (/grains): which library mesh, how scaled, rotated and
 * placed, so that a specimen's aggregate can be shown, exported or re-checked without re-running
 * the placement. Layout: docs/formats.md. */
#include "geom_internal.h"
#include "uhpc/core.h"
#include "uhpc/h5util.h"

#include <jansson.h>
#include <stdlib.h>
#include <string.h>

int uhpc_grains_write_h5(int64_t file, const char *path, const uhpc_grain_set *gs,
                         const uhpc_scene *s, const uhpc_mesh *lib, size_t nlib)
{
    hid_t f = (hid_t)file, g = -1;
    size_t n = gs ? gs->n : 0;
    int32_t *tmpl = calloc(n ? n : 1, sizeof *tmpl), *np = calloc(n ? n : 1, sizeof *np);
    double *scale = malloc((n ? n : 1) * sizeof(double)),
           *size = malloc((n ? n : 1) * sizeof(double));
    double *vol = malloc((n ? n : 1) * sizeof(double)),
           *vvol = malloc((n ? n : 1) * sizeof(double));
    double *q = malloc(4 * (n ? n : 1) * sizeof(double)),
           *c = malloc(3 * (n ? n : 1) * sizeof(double));
    double *T = malloc(12 * (n ? n : 1) * sizeof(double));
    json_t *meshes = json_array();
    char *mtxt = NULL;
    int rc = -1;
    if (!tmpl || !np || !scale || !size || !vol || !vvol || !q || !c || !T || !meshes) {
        uhpc_error_set(UHPC_ENOMEM, "%s: out of memory writing the grains", path);
        goto done;
    }
    for (size_t i = 0; i < n; i++) {
        const uhpc_grain *gr = &gs->g[i];
        const uhpc_mesh *t = &lib[gr->tmpl];
        tmpl[i] = gr->tmpl;
        scale[i] = gr->scale;
        size[i] = gr->size;
        vol[i] = gr->volume;
        vvol[i] = gr->voxel_volume;
        memcpy(q + 4 * i, gr->q, 4 * sizeof(double));
        memcpy(T + 12 * i, gr->T, 12 * sizeof(double));
        uhpc_affine_apply(gr->T, t->centroid, c + 3 * i); /* the template centroid's place */
    }
    for (size_t p = 0; s && p < s->np; p++)
        if (s->phase[p] == UHPC_PHASE_AGGREGATE && s->grain[p] >= 0 && (size_t)s->grain[p] < n)
            np[s->grain[p]]++;
    for (size_t k = 0; k < nlib; k++) {
        char hex[65] = "";
        if (uhpc_sha256_file(lib[k].path, hex))
            goto done;
        json_array_append_new(meshes,
                              json_pack("{s:s,s:i,s:s,s:f,s:f}", "file", lib[k].path, "shell",
                                        lib[k].shell, "sha256", hex, "volume_m3", lib[k].volume,
                                        "eq_diameter_m", lib[k].eq_diameter));
    }
    mtxt = json_dumps(meshes, JSON_COMPACT | JSON_REAL_PRECISION(17));
    if (!mtxt) {
        uhpc_error_set(UHPC_ENOMEM, "%s: out of memory writing the grains", path);
        goto done;
    }
    if ((g = uhpc_h5_group(f, "grains", path)) < 0)
        goto done;
    if (uhpc_h5_attr_int(g, "count", (long long)n, path) ||
        uhpc_h5_attr_string(g, "meshes", mtxt, path) ||
        uhpc_h5_attr_string(g, "transform_convention",
                            "world = T[0:9] (row-major 3x3) * template + T[9:12]; "
                            "T[0:9] = scale * R(rotation)",
                            path) ||
        uhpc_h5_write(g, "mesh", H5T_NATIVE_INT32, n, 0, tmpl, path) ||
        uhpc_h5_write(g, "scale", H5T_NATIVE_DOUBLE, n, 0, scale, path) ||
        uhpc_h5_write(g, "size", H5T_NATIVE_DOUBLE, n, 0, size, path) ||
        uhpc_h5_write(g, "rotation", H5T_NATIVE_DOUBLE, n, 4, q, path) ||
        uhpc_h5_write(g, "position", H5T_NATIVE_DOUBLE, n, 3, c, path) ||
        uhpc_h5_write(g, "transform", H5T_NATIVE_DOUBLE, n, 12, T, path) ||
        uhpc_h5_write(g, "volume", H5T_NATIVE_DOUBLE, n, 0, vol, path) ||
        uhpc_h5_write(g, "voxel_volume", H5T_NATIVE_DOUBLE, n, 0, vvol, path) ||
        uhpc_h5_write(g, "particles", H5T_NATIVE_INT32, n, 0, np, path))
        goto done;
    rc = 0;
done:
    if (g >= 0)
        H5Gclose(g);
    json_decref(meshes);
    free(mtxt);
    free(tmpl), free(np), free(scale), free(size), free(vol), free(vvol), free(q), free(c), free(T);
    return rc;
}
