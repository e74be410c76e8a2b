/* The placed grains of a scene as surface meshes (include/uhpc/export.h, docs/export.md): each
 * grain's library mesh, read again from its file and identified by the SHA-256 stored in
 * /grains, mapped by the grain's stored transform. Binary STL (one closed shell per grain) or VTK
 * XML unstructured grid (triangles, grain by grain, with the grain index as a cell field). */
#include "uhpc/core.h"
#include "uhpc/export.h"
#include "uhpc/geometry.h"
#include "uhpc/h5util.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* /grains as stored by uhpc_grains_write_h5 (only what the export needs) */
typedef struct {
    size_t n, nlib;
    char *file;     /* [nlib][1024] */
    char *sha;      /* [nlib][65] */
    int32_t *shell; /* [nlib] */
    double *mvol;   /* [nlib] m^3 */
    int32_t *mesh;  /* [n] */
    double *T;      /* [12 n] */
    double *volume; /* [n] m^3 */
} grains_h5;

static void grains_h5_free(grains_h5 *g)
{
    free(g->file), free(g->sha), free(g->shell), free(g->mvol), free(g->mesh), free(g->T),
        free(g->volume);
    memset(g, 0, sizeof *g);
}

/* a rank-1 fixed-length string dataset of rows x len bytes (HDF5 converts any padding) */
static int read_strings(hid_t g, const char *name, size_t rows, size_t len, char *buf,
                        const char *path)
{
    hid_t d = -1, sp = -1, ft = -1, mt = -1;
    int rc = -1;
    hsize_t dims[1] = {0};
    if ((d = H5Dopen2(g, name, H5P_DEFAULT)) < 0) {
        uhpc_error_set(UHPC_EFORMAT, "%s: /grains/%s missing", path, name);
        goto done;
    }
    sp = H5Dget_space(d);
    ft = H5Dget_type(d);
    if (sp < 0 || ft < 0 || H5Tget_class(ft) != H5T_STRING || H5Tis_variable_str(ft) > 0 ||
        H5Sget_simple_extent_ndims(sp) != 1 || H5Sget_simple_extent_dims(sp, dims, NULL) != 1 ||
        dims[0] != rows || H5Tget_size(ft) > len) {
        uhpc_error_set(UHPC_EFORMAT,
                       "%s: /grains/%s: expected %zu fixed-length strings of at most %zu bytes",
                       path, name, rows, len);
        goto done;
    }
    mt = H5Tcopy(H5T_C_S1);
    if (mt < 0 || H5Tset_size(mt, len) < 0 || H5Tset_strpad(mt, H5T_STR_NULLTERM) < 0 ||
        (rows && H5Dread(d, mt, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf) < 0)) {
        uhpc_error_set(UHPC_EFORMAT, "%s: /grains/%s: cannot read", path, name);
        goto done;
    }
    for (size_t k = 0; k < rows; k++)
        buf[k * len + len - 1] = 0;
    rc = 0;
done:
    if (mt >= 0)
        H5Tclose(mt);
    if (ft >= 0)
        H5Tclose(ft);
    if (sp >= 0)
        H5Sclose(sp);
    if (d >= 0)
        H5Dclose(d);
    return rc;
}

static int grains_h5_read(const char *path, grains_h5 *gr)
{
    memset(gr, 0, sizeof *gr);
    if (!uhpc_file_exists(path))
        return uhpc_error_set(UHPC_ENOTFOUND, "%s: no such file", path);
    uhpc_h5_quiet();
    if (H5Fis_hdf5(path) <= 0)
        return uhpc_error_set(UHPC_EFORMAT, "%s: not an HDF5 file", path);
    hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT), g = -1;
    if (f < 0)
        return uhpc_error_set(UHPC_EFORMAT, "%s: cannot open HDF5 file", path);
    char fmt[64] = "";
    int rc = -1;
    if (uhpc_h5_get_attr_string(f, "format", fmt, sizeof fmt, path))
        goto done;
    if (strcmp(fmt, "uhpc-scene")) {
        uhpc_error_set(UHPC_EFORMAT, "%s: format \"%s\", expected uhpc-scene", path, fmt);
        goto done;
    }
    if (!uhpc_h5_exists(f, "grains")) {
        uhpc_error_set(UHPC_EFORMAT,
                       "%s: no /grains in this scene (only uhpc pack with grain meshes records the "
                       "placed grains)",
                       path);
        goto done;
    }
    if ((g = H5Gopen2(f, "grains", H5P_DEFAULT)) < 0) {
        uhpc_error_set(UHPC_EFORMAT, "%s: /grains is not a group", path);
        goto done;
    }
    long long n = uhpc_h5_rows(g, "mesh", H5T_NATIVE_INT32, 0, path),
              nl = uhpc_h5_rows(g, "mesh_volume", H5T_NATIVE_DOUBLE, 0, path);
    if (n < 0 || nl < 0)
        goto done;
    gr->n = (size_t)n;
    gr->nlib = (size_t)nl;
    size_t n1 = n ? (size_t)n : 1, l1 = nl ? (size_t)nl : 1;
    gr->file = uhpc_calloc(l1, 1024, "grain mesh names");
    gr->sha = uhpc_calloc(l1, 65, "grain mesh hashes");
    gr->shell = uhpc_calloc(l1, sizeof *gr->shell, "grain mesh shells");
    gr->mvol = uhpc_calloc(l1, sizeof *gr->mvol, "grain mesh volumes");
    gr->mesh = uhpc_calloc(n1, sizeof *gr->mesh, "grain meshes");
    gr->T = uhpc_calloc(12 * n1, sizeof *gr->T, "grain transforms");
    gr->volume = uhpc_calloc(n1, sizeof *gr->volume, "grain volumes");
    if (!gr->file || !gr->sha || !gr->shell || !gr->mvol || !gr->mesh || !gr->T || !gr->volume)
        goto done;
    if (read_strings(g, "mesh_file", gr->nlib, 1024, gr->file, path) ||
        read_strings(g, "mesh_sha256", gr->nlib, 65, gr->sha, path) ||
        uhpc_h5_read(g, "mesh_shell", H5T_NATIVE_INT32, gr->nlib, 0, gr->shell, path) ||
        uhpc_h5_read(g, "mesh_volume", H5T_NATIVE_DOUBLE, gr->nlib, 0, gr->mvol, path) ||
        uhpc_h5_read(g, "mesh", H5T_NATIVE_INT32, gr->n, 0, gr->mesh, path) ||
        uhpc_h5_read(g, "transform", H5T_NATIVE_DOUBLE, gr->n, 12, gr->T, path) ||
        uhpc_h5_read(g, "volume", H5T_NATIVE_DOUBLE, gr->n, 0, gr->volume, path))
        goto done;
    for (size_t i = 0; i < gr->n; i++) {
        if (gr->mesh[i] < 0 || (size_t)gr->mesh[i] >= gr->nlib) {
            uhpc_error_set(UHPC_EFORMAT, "%s: /grains/mesh[%zu] = %d, expected 0 .. %zu", path, i,
                           (int)gr->mesh[i], gr->nlib - 1);
            goto done;
        }
        /* a pose is a finite scale x rotation: positive determinant, so faces stay outward */
        const double *t = gr->T + 12 * i;
        double det = t[0] * (t[4] * t[8] - t[5] * t[7]) - t[1] * (t[3] * t[8] - t[5] * t[6]) +
                     t[2] * (t[3] * t[7] - t[4] * t[6]);
        int finite = 1;
        for (int k = 0; k < 12; k++)
            finite = finite && isfinite(t[k]);
        if (!finite || !(det > 0)) {
            uhpc_error_set(UHPC_EFORMAT,
                           "%s: /grains/transform[%zu]: expected finite values with a positive "
                           "determinant",
                           path, i);
            goto done;
        }
    }
    rc = 0;
done:
    if (g >= 0)
        H5Gclose(g);
    H5Fclose(f);
    if (rc)
        grains_h5_free(gr);
    return rc;
}

/* the meshes to pose: those named (else the stored file names), each stored library mesh matched
 * by its file's SHA-256 and shell; map[k] = index into *lib of stored mesh k */
static int match_meshes(const char *scene, const grains_h5 *gr, const char *const *paths,
                        size_t npaths, const uhpc_mesh_opts *o, uhpc_mesh **lib, size_t *nlib,
                        size_t *map)
{
    uhpc_mesh_opts mo = *o;
    const char **own = NULL;
    char(*hex)[65] = NULL;
    int rc = -1;
    *lib = NULL;
    *nlib = 0;
    /* only the meshes some grain uses are needed */
    char *used = calloc(gr->nlib ? gr->nlib : 1, 1);
    if (!used)
        return uhpc_error_set(UHPC_ENOMEM, "out of memory");
    for (size_t i = 0; i < gr->n; i++)
        used[gr->mesh[i]] = 1;
    for (size_t k = 0; k < gr->nlib; k++)
        if (gr->shell[k] > 0)
            mo.split_shells = 1; /* packed with --split-shells */
    if (!npaths) {
        /* the files as recorded, each once (shells of one file share it) */
        own = calloc(gr->nlib ? gr->nlib : 1, sizeof *own);
        if (!own) {
            uhpc_error_set(UHPC_ENOMEM, "out of memory");
            goto done;
        }
        for (size_t k = 0; k < gr->nlib; k++) {
            const char *fk = gr->file + 1024 * k;
            if (!used[k])
                continue;
            size_t j = 0;
            while (j < npaths && strcmp(own[j], fk))
                j++;
            if (j < npaths)
                continue;
            if (!uhpc_file_exists(fk)) {
                uhpc_error_set(UHPC_ENOTFOUND,
                               "%s: grain mesh file %s recorded in the scene is missing; give "
                               "the grain library with --meshes",
                               scene, fk);
                goto done;
            }
            own[npaths++] = fk;
        }
        paths = own;
    }
    if (npaths && uhpc_mesh_library_load(paths, npaths, &mo, lib, nlib))
        goto done;
    hex = calloc(*nlib ? *nlib : 1, sizeof *hex);
    if (!hex) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory");
        goto done;
    }
    for (size_t i = 0; i < *nlib; i++) {
        /* shells of one file: hash it once */
        if (i && !strcmp((*lib)[i].path, (*lib)[i - 1].path))
            memcpy(hex[i], hex[i - 1], 65);
        else if (uhpc_sha256_file((*lib)[i].path, hex[i]))
            goto done;
    }
    for (size_t k = 0; k < gr->nlib; k++) {
        const char *want = gr->sha + 65 * k;
        if (!used[k])
            continue;
        size_t i = 0;
        while (i < *nlib && (strcmp(hex[i], want) || (*lib)[i].shell != gr->shell[k]))
            i++;
        if (i == *nlib) {
            uhpc_error_set(UHPC_ENOTFOUND,
                           "%s: grain mesh %zu (%s%s, SHA-256 %.12s...) is not among the meshes "
                           "given (%zu loaded); pass the library the scene was packed with to "
                           "--meshes",
                           scene, k, gr->file + 1024 * k, gr->shell[k] ? ", a shell" : "", want,
                           *nlib);
            goto done;
        }
        /* the same file read in other units, or repaired differently, is another solid */
        double v = (*lib)[i].volume, w = gr->mvol[k];
        if (!(fabs(v - w) <= 1e-9 * fabs(w))) {
            uhpc_error_set(UHPC_EFORMAT,
                           "%s: mesh volume %.9g m^3 as read now, %.9g m^3 recorded in %s (other "
                           "--mesh-units or --repair than at packing?)",
                           (*lib)[i].path, v, w, scene);
            goto done;
        }
        map[k] = i;
    }
    rc = 0;
done:
    free(used);
    free(own);
    free(hex);
    if (rc && *lib) {
        uhpc_mesh_library_free(*lib, *nlib);
        *lib = NULL;
        *nlib = 0;
    }
    return rc;
}

/* ---- writers ---- */

static void put_u32(unsigned char *p, uint32_t v)
{
    p[0] = v & 255, p[1] = (v >> 8) & 255, p[2] = (v >> 16) & 255, p[3] = v >> 24;
}

static void put_f32(unsigned char *p, double d)
{
    float x = (float)d;
    uint32_t u;
    memcpy(&u, &x, 4);
    put_u32(p, u); /* little-endian whatever the host */
}

static int write_stl(FILE *f, const char *scene, const grains_h5 *gr, const uhpc_mesh *lib,
                     const size_t *map)
{
    unsigned char head[84] = {0};
    /* never "solid ...": readers take such a header for ASCII STL */
    snprintf((char *)head, 80, "uhpc grains of %.40s, metres", scene);
    size_t nt = 0;
    for (size_t i = 0; i < gr->n; i++)
        nt += lib[map[gr->mesh[i]]].nf;
    put_u32(head + 80, (uint32_t)nt);
    fwrite(head, 1, 84, f);
    for (size_t i = 0; i < gr->n; i++) {
        const uhpc_mesh *m = &lib[map[gr->mesh[i]]];
        const double *T = gr->T + 12 * i;
        for (size_t t = 0; t < m->nf; t++) {
            double y[3][3];
            for (int c = 0; c < 3; c++)
                uhpc_affine_apply(T, m->v + 3 * (size_t)m->f[3 * t + c], y[c]);
            double a[3], b[3], nrm[3];
            for (int k = 0; k < 3; k++)
                a[k] = y[1][k] - y[0][k], b[k] = y[2][k] - y[0][k];
            nrm[0] = a[1] * b[2] - a[2] * b[1];
            nrm[1] = a[2] * b[0] - a[0] * b[2];
            nrm[2] = a[0] * b[1] - a[1] * b[0];
            double l = sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
            unsigned char rec[50] = {0};
            for (int k = 0; k < 3; k++)
                put_f32(rec + 4 * k, l > 0 ? nrm[k] / l : 0);
            for (int c = 0; c < 3; c++)
                for (int k = 0; k < 3; k++)
                    put_f32(rec + 12 + 12 * c + 4 * k, y[c][k]);
            fwrite(rec, 1, 50, f);
        }
    }
    return 0;
}

/* base64 of one VTK "binary" DataArray, streamed: a UInt64 byte count, then the data, encoded
 * as one stream (as VTK and meshio write it) */
typedef struct {
    FILE *f;
    unsigned char buf[3];
    int nbuf;
} b64;

static void b64_group(b64 *e, int k)
{
    static const char tab[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    const unsigned char *b = e->buf;
    char o[4] = {tab[b[0] >> 2], tab[((b[0] & 3) << 4) | (b[1] >> 4)],
                 tab[((b[1] & 15) << 2) | (b[2] >> 6)], tab[b[2] & 63]};
    if (k < 3)
        o[3] = '=';
    if (k < 2)
        o[2] = '=';
    fwrite(o, 1, 4, e->f);
    e->nbuf = 0;
}

static void b64_put(b64 *e, const void *data, size_t n)
{
    const unsigned char *p = data;
    for (size_t i = 0; i < n; i++) {
        e->buf[e->nbuf++] = p[i];
        if (e->nbuf == 3)
            b64_group(e, 3);
    }
}

static void b64_end(b64 *e)
{
    if (e->nbuf) {
        int k = e->nbuf;
        for (int i = k; i < 3; i++)
            e->buf[i] = 0;
        b64_group(e, k);
    }
    fputc('\n', e->f);
}

static void b64_begin(b64 *e, FILE *f, uint64_t bytes)
{
    e->f = f;
    e->nbuf = 0;
    unsigned char h[8];
    for (int k = 0; k < 8; k++)
        h[k] = (unsigned char)(bytes >> (8 * k));
    b64_put(e, h, 8);
}

static void le_bytes(void *dst, const void *src, size_t size)
{
    /* VTK byte_order="LittleEndian": swap on a big-endian host */
    const uint16_t one = 1;
    if (*(const unsigned char *)&one)
        memcpy(dst, src, size);
    else
        for (size_t k = 0; k < size; k++)
            ((unsigned char *)dst)[k] = ((const unsigned char *)src)[size - 1 - k];
}

static void b64_f64(b64 *e, double v)
{
    unsigned char b[8];
    le_bytes(b, &v, 8);
    b64_put(e, b, 8);
}

static void b64_i64(b64 *e, int64_t v)
{
    unsigned char b[8];
    le_bytes(b, &v, 8);
    b64_put(e, b, 8);
}

static void b64_i32(b64 *e, int32_t v)
{
    unsigned char b[4];
    le_bytes(b, &v, 4);
    b64_put(e, b, 4);
}

static int write_vtu(FILE *f, const grains_h5 *gr, const uhpc_mesh *lib, const size_t *map)
{
    size_t np = 0, nc = 0;
    for (size_t i = 0; i < gr->n; i++) {
        np += lib[map[gr->mesh[i]]].nv;
        nc += lib[map[gr->mesh[i]]].nf;
    }
    /* one Piece: the triangles grain by grain (meshio 5.0 keeps only the last of several
     * Pieces) */
    fprintf(f,
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" "
            "byte_order=\"LittleEndian\" header_type=\"UInt64\">\n <UnstructuredGrid>\n"
            "  <Piece NumberOfPoints=\"%zu\" NumberOfCells=\"%zu\">\n   <CellData>\n",
            np, nc);
    b64 e;
    const char *names[2] = {"grain", "mesh"};
    for (int a = 0; a < 2; a++) {
        fprintf(f, "    <DataArray type=\"Int32\" Name=\"%s\" format=\"binary\">\n", names[a]);
        b64_begin(&e, f, 4 * (uint64_t)nc);
        for (size_t i = 0; i < gr->n; i++)
            for (size_t t = 0; t < lib[map[gr->mesh[i]]].nf; t++)
                b64_i32(&e, a ? gr->mesh[i] : (int32_t)i);
        b64_end(&e);
        fputs("    </DataArray>\n", f);
    }
    fputs("   </CellData>\n   <Points>\n    <DataArray type=\"Float64\" NumberOfComponents=\"3\" "
          "format=\"binary\">\n",
          f);
    b64_begin(&e, f, 24 * (uint64_t)np);
    for (size_t i = 0; i < gr->n; i++) {
        const uhpc_mesh *m = &lib[map[gr->mesh[i]]];
        for (size_t v = 0; v < m->nv; v++) {
            double y[3];
            uhpc_affine_apply(gr->T + 12 * i, m->v + 3 * v, y);
            for (int k = 0; k < 3; k++)
                b64_f64(&e, y[k]);
        }
    }
    b64_end(&e);
    fputs("    </DataArray>\n   </Points>\n   <Cells>\n"
          "    <DataArray type=\"Int64\" Name=\"connectivity\" format=\"binary\">\n",
          f);
    b64_begin(&e, f, 24 * (uint64_t)nc);
    size_t base = 0;
    for (size_t i = 0; i < gr->n; i++) {
        const uhpc_mesh *m = &lib[map[gr->mesh[i]]];
        for (size_t t = 0; t < 3 * m->nf; t++)
            b64_i64(&e, (int64_t)(base + (size_t)m->f[t]));
        base += m->nv;
    }
    b64_end(&e);
    fputs("    </DataArray>\n    <DataArray type=\"Int64\" Name=\"offsets\" format=\"binary\">\n",
          f);
    b64_begin(&e, f, 8 * (uint64_t)nc);
    for (size_t c = 0; c < nc; c++)
        b64_i64(&e, 3 * (int64_t)(c + 1));
    b64_end(&e);
    fputs("    </DataArray>\n    <DataArray type=\"UInt8\" Name=\"types\" format=\"binary\">\n", f);
    b64_begin(&e, f, (uint64_t)nc);
    const unsigned char tri = 5; /* VTK_TRIANGLE */
    for (size_t c = 0; c < nc; c++)
        b64_put(&e, &tri, 1);
    b64_end(&e);
    fputs("    </DataArray>\n   </Cells>\n  </Piece>\n </UnstructuredGrid>\n</VTKFile>\n", f);
    return 0;
}

int uhpc_export_grains(const char *scene, const char *const *meshes, size_t nmeshes,
                       const uhpc_mesh_opts *o, const char *out, int format,
                       uhpc_grains_export_info *info)
{
    grains_h5 gr;
    uhpc_mesh *lib = NULL;
    size_t nlib = 0, *map = NULL;
    uhpc_out uo = {0};
    FILE *f = NULL;
    int rc = -1;
    if (format != UHPC_GRAINS_STL && format != UHPC_GRAINS_VTU)
        return uhpc_error_set(UHPC_EINVAL, "grain export format %d: expected STL or VTU", format);
    if (grains_h5_read(scene, &gr))
        return -1;
    map = calloc(gr.nlib ? gr.nlib : 1, sizeof *map);
    if (!map) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory");
        goto done;
    }
    if (match_meshes(scene, &gr, meshes, nmeshes, o, &lib, &nlib, map))
        goto done;
    size_t nt = 0;
    double vsum = 0;
    for (size_t i = 0; i < gr.n; i++) {
        nt += lib[map[gr.mesh[i]]].nf;
        vsum += gr.volume[i];
    }
    if (format == UHPC_GRAINS_STL && nt > UINT32_MAX) {
        uhpc_error_set(UHPC_ETOOBIG, "%s: %zu triangles, more than a binary STL holds (2^32 - 1)",
                       out, nt);
        goto done;
    }
    if (uhpc_out_begin(&uo, out))
        goto done;
    if (!(f = fopen(uo.tmp_path, "wb"))) {
        uhpc_error_set(UHPC_EIO, "%s: cannot write", out);
        goto done;
    }
    if (format == UHPC_GRAINS_STL)
        write_stl(f, scene, &gr, lib, map);
    else
        write_vtu(f, &gr, lib, map);
    int bad = ferror(f);
    if (fclose(f) || bad) {
        f = NULL;
        uhpc_error_set(UHPC_EIO, "%s: write failed", out);
        goto done;
    }
    f = NULL;
    if (uhpc_out_commit(&uo))
        goto done;
    if (info) {
        info->grains = gr.n;
        info->meshes = gr.nlib;
        info->triangles = nt;
        info->volume = vsum;
    }
    rc = 0;
done:
    if (f)
        fclose(f);
    if (rc)
        uhpc_out_abort(&uo);
    uhpc_mesh_library_free(lib, nlib);
    free(map);
    grains_h5_free(&gr);
    return rc;
}
