/* The placed grains in the scene file (/grains): which library mesh, how scaled, rotated and
 * placed, so that a specimen's aggregate can be shown, exported or re-checked without re-running
 * the placement. Layout: docs/formats.md. */
#include "geom_internal.h"
#include "uhpc/core.h"
#include "uhpc/h5util.h"

#include <stdio.h>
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
           *vvol = malloc((n ? n : 1) * sizeof(double)),
           *ivol = malloc((n ? n : 1) * sizeof(double));
    double *q = malloc(4 * (n ? n : 1) * sizeof(double)),
           *c = malloc(3 * (n ? n : 1) * sizeof(double));
    double *T = malloc(12 * (n ? n : 1) * sizeof(double));
    /* the library as datasets (an attribute is limited to 64 kB, a large library is not) */
    size_t nm = nlib ? nlib : 1;
    char *files = calloc(nm, 1024), *sha = calloc(nm, 65);
    int32_t *shell = calloc(nm, sizeof *shell);
    double *mvol = calloc(nm, sizeof *mvol), *meq = calloc(nm, sizeof *meq);
    hid_t tf = H5Tcopy(H5T_C_S1), th = H5Tcopy(H5T_C_S1);
    int rc = -1;
    if (tf < 0 || th < 0 || H5Tset_size(tf, 1024) < 0 || H5Tset_size(th, 65) < 0) {
        uhpc_error_set(UHPC_EIO, "%s: cannot create HDF5 string types", path);
        goto done;
    }
    if (!tmpl || !np || !scale || !size || !vol || !vvol || !ivol || !q || !c || !T || !files ||
        !sha || !shell || !mvol || !meq) {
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
        ivol[i] = gr->inside_volume > 0 ? gr->inside_volume : gr->volume;
        memcpy(q + 4 * i, gr->q, 4 * sizeof(double));
        memcpy(T + 12 * i, gr->T, 12 * sizeof(double));
        uhpc_affine_apply(gr->T, t->centroid, c + 3 * i); /* the template centroid's place */
    }
    for (size_t p = 0; s && p < s->np; p++)
        if (s->phase[p] == UHPC_PHASE_AGGREGATE && s->grain[p] >= 0 && (size_t)s->grain[p] < n)
            np[s->grain[p]]++;
    for (size_t k = 0; k < nlib; k++) {
        if (uhpc_sha256_file(lib[k].path, sha + 65 * k))
            goto done;
        snprintf(files + 1024 * k, 1024, "%s", lib[k].path);
        shell[k] = lib[k].shell;
        mvol[k] = lib[k].volume;
        meq[k] = lib[k].eq_diameter;
    }
    if ((g = uhpc_h5_group(f, "grains", path)) < 0)
        goto done;
    if (uhpc_h5_attr_int(g, "count", (long long)n, path) ||
        uhpc_h5_write(g, "mesh_file", tf, nlib, 0, files, path) ||
        uhpc_h5_write(g, "mesh_sha256", th, nlib, 0, sha, path) ||
        uhpc_h5_write(g, "mesh_shell", H5T_NATIVE_INT32, nlib, 0, shell, path) ||
        uhpc_h5_write(g, "mesh_volume", H5T_NATIVE_DOUBLE, nlib, 0, mvol, path) ||
        uhpc_h5_write(g, "mesh_eq_diameter", H5T_NATIVE_DOUBLE, nlib, 0, meq, path) ||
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
        uhpc_h5_write(g, "inside_volume", H5T_NATIVE_DOUBLE, n, 0, ivol, path) ||
        uhpc_h5_write(g, "particles", H5T_NATIVE_INT32, n, 0, np, path))
        goto done;
    rc = 0;
done:
    if (g >= 0)
        H5Gclose(g);
    if (tf >= 0)
        H5Tclose(tf);
    if (th >= 0)
        H5Tclose(th);
    free(files), free(sha), free(shell), free(mvol), free(meq);
    free(tmpl), free(np), free(scale), free(size), free(vol), free(vvol), free(ivol), free(q),
        free(c), free(T);
    return rc;
}
