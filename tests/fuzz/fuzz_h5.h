/* Structure-aware HDF5 mutation for the scene and checkpoint targets. The fuzz input is not a
 * file but a recipe: a sequence of 8-byte operations applied with the HDF5 API to a copy of a
 * valid uhpc file, so every mutated file is well-formed HDF5 and the reader under test (not
 * libhdf5's parser) meets attributes and datasets of the wrong type, rank, shape or value.
 *
 * operation bytes: [op, object, type, rank/count, a, b, c, d]
 *   object  index into the file's attributes (ops 0-4) or datasets (ops 5-9), modulo their count
 *   op 0    attribute -> array of `count` elements of `type`, filled with value `a`
 *   op 1    attribute -> scalar of `type` with value `a`
 *   op 2    attribute -> fixed string of (count % 64) bytes, padding `type` % 3 (NULLTERM,
 *           NULLPAD, SPACEPAD), bytes a..d repeated
 *   op 3    attribute -> variable-length string of the same bytes
 *   op 4    attribute deleted
 *   op 5    dataset -> `type`, rank (count % 7), dims from a..d (each % 9, or the old first dim
 *           when 255), filled with value `b`; `c` odd or over 64 Ki elements: created but never
 *           written
 *   op 6    dataset element (a | b << 8) % n set to value `c` (kept type and shape)
 *   op 7    dataset deleted
 *   op 8    dataset first dimension changed by (int8_t)a, values kept where they fit (over
 *           64 Ki elements: declared, not written)
 *   op 9    every element of the dataset set to value `a`
 *   ops 6, 8 and 9 leave a dataset of over 64 Ki elements (never written) as it is
 * Values index a table of edge cases (0, +-1, NaN, +-inf, 1e308, 1e-320, 2^31, 2^40, 2^63, ...). */
#ifndef UHPC_FUZZ_H5_H
#define UHPC_FUZZ_H5_H
#include <hdf5.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define FH_MAX 512
/* datasets of more elements are declared but never written, read back or rewritten: the reader
 * must refuse them from their shape, and moving their megabytes would time the harness */
#define FH_MAX_WRITE 65536

typedef struct {
    char obj[256], name[64]; /* attribute: owner object path and name; dataset: path */
} fh_item;

static fh_item fh_attrs[FH_MAX], fh_dsets[FH_MAX];
static size_t fh_nattrs, fh_ndsets;

static herr_t fh_attr_cb(hid_t loc, const char *name, const H5A_info_t *ai, void *op)
{
    (void)loc;
    (void)ai;
    if (fh_nattrs < FH_MAX) {
        snprintf(fh_attrs[fh_nattrs].obj, sizeof fh_attrs[0].obj, "%s", (const char *)op);
        snprintf(fh_attrs[fh_nattrs].name, sizeof fh_attrs[0].name, "%s", name);
        fh_nattrs++;
    }
    return 0;
}

static herr_t fh_visit_cb(hid_t o, const char *name, const H5O_info_t *info, void *op)
{
    (void)op;
    char path[256];
    snprintf(path, sizeof path, "/%s", strcmp(name, ".") ? name : "");
    hid_t h = H5Oopen(o, name, H5P_DEFAULT);
    if (h >= 0) {
        H5Aiterate2(h, H5_INDEX_NAME, H5_ITER_INC, NULL, fh_attr_cb, path);
        H5Oclose(h);
    }
    if (info->type == H5O_TYPE_DATASET && fh_ndsets < FH_MAX)
        snprintf(fh_dsets[fh_ndsets++].obj, sizeof fh_dsets[0].obj, "%s", path);
    return 0;
}

/* Every H5Fopen allocates a metadata cache of about 1 MB from HDF5's free list for its size; over
 * the default per-list limit it goes back to malloc at H5Fclose, and under ASan each open then
 * maps, faults in and zeroes fresh pages (half of an execution's time). Unlimited free lists keep
 * the block for the next open; what HDF5 reads and checks is unchanged. */
static void fh_init(void)
{
    H5set_free_list_limits(-1, -1, -1, -1, -1, -1);
}

/* the attributes and datasets of the valid file, in a fixed order */
static int fh_index(const char *file)
{
    hid_t f = H5Fopen(file, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0)
        return -1;
    fh_nattrs = fh_ndsets = 0;
    herr_t rc = H5Ovisit2(f, H5_INDEX_NAME, H5_ITER_INC, fh_visit_cb, NULL, H5O_INFO_BASIC);
    H5Fclose(f);
    return rc < 0 ? -1 : 0;
}

static hid_t fh_type(uint8_t t)
{
    const hid_t T[] = {H5T_NATIVE_DOUBLE, H5T_NATIVE_FLOAT, H5T_NATIVE_INT8,   H5T_NATIVE_UINT8,
                       H5T_NATIVE_INT16,  H5T_NATIVE_INT32, H5T_NATIVE_UINT32, H5T_NATIVE_LLONG,
                       H5T_NATIVE_ULLONG, H5T_STD_I32BE,    H5T_IEEE_F64BE,    H5T_NATIVE_HBOOL};
    return T[t % (sizeof T / sizeof T[0])];
}

static double fh_value(uint8_t v)
{
    const double V[] = {0,         1,       -1,     0.5,    NAN,          INFINITY,
                        -INFINITY, 1e308,   -1e308, 1e-320, 2147483648.0, 1099511627776.0,
                        9.3e18,    -9.3e18, 255,    256,    65536,        3,
                        1e-12,     2e-3,    7,      99,     1e15,         -1e12};
    return V[v % (sizeof V / sizeof V[0])];
}

/* n elements of type t holding v, converted by HDF5 (out-of-range values clip as HDF5 does) */
static void *fh_fill(hid_t t, size_t n, double v)
{
    size_t sz = H5Tget_size(t);
    double *d = malloc((n ? n : 1) * sizeof *d);
    void *buf = calloc(n ? n : 1, sz > sizeof(double) ? sz : sizeof(double));
    if (!d || !buf) {
        free(d);
        free(buf);
        return NULL;
    }
    for (size_t i = 0; i < n; i++)
        d[i] = v;
    memcpy(buf, d, n * sizeof *d);
    H5Tconvert(H5T_NATIVE_DOUBLE, t, n, buf, NULL, H5P_DEFAULT);
    free(d);
    return buf;
}

static void fh_attr_replace(hid_t f, const fh_item *it, hid_t type, hid_t space, const void *buf)
{
    hid_t o = H5Oopen(f, it->obj, H5P_DEFAULT);
    if (o < 0)
        return;
    if (H5Aexists(o, it->name) > 0)
        H5Adelete(o, it->name);
    hid_t a = H5Acreate2(o, it->name, type, space, H5P_DEFAULT, H5P_DEFAULT);
    if (a >= 0) {
        H5Awrite(a, type, buf);
        H5Aclose(a);
    }
    H5Oclose(o);
}

/* the dataset's values as doubles (NULL when not numeric) and its shape */
static double *fh_read_all(hid_t f, const char *path, int *rank, hsize_t dims[8], size_t *n)
{
    hid_t ds = H5Dopen2(f, path, H5P_DEFAULT);
    if (ds < 0)
        return NULL;
    hid_t sp = H5Dget_space(ds), t = H5Dget_type(ds);
    double *v = NULL;
    *rank = H5Sget_simple_extent_ndims(sp);
    if (*rank >= 0 && *rank <= 8 && H5Tget_class(t) != H5T_STRING &&
        H5Tget_class(t) != H5T_COMPOUND) {
        H5Sget_simple_extent_dims(sp, dims, NULL);
        *n = (size_t)H5Sget_simple_extent_npoints(sp);
        if (*n <= FH_MAX_WRITE) {
            v = calloc(*n ? *n : 1, sizeof *v);
            if (v && H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v) < 0) {
                free(v);
                v = NULL;
            }
        }
    }
    H5Tclose(t);
    H5Sclose(sp);
    H5Dclose(ds);
    return v;
}

static void fh_dset_create(hid_t f, const char *path, hid_t type, int rank, const hsize_t *dims,
                           const double *v, size_t nv, int write)
{
    if (H5Lexists(f, path, H5P_DEFAULT) > 0)
        H5Ldelete(f, path, H5P_DEFAULT);
    hid_t sp = rank ? H5Screate_simple(rank, dims, NULL) : H5Screate(H5S_SCALAR);
    hid_t ds = H5Dcreate2(f, path, type, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (ds >= 0 && write) {
        size_t n = (size_t)H5Sget_simple_extent_npoints(sp);
        double *d = calloc(n ? n : 1, sizeof *d);
        if (d) {
            for (size_t i = 0; i < n && v; i++)
                d[i] = nv ? v[i % nv] : 0;
            H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, d);
            free(d);
        }
    }
    if (ds >= 0)
        H5Dclose(ds);
    H5Sclose(sp);
}

static void fh_apply(hid_t f, const uint8_t *o)
{
    uint8_t op = o[0] % 10;
    if (op <= 4) {
        if (!fh_nattrs)
            return;
        const fh_item *it = &fh_attrs[o[1] % fh_nattrs];
        hid_t type = fh_type(o[2]);
        if (op == 0 || op == 1) {
            hsize_t n = op == 0 ? (hsize_t)o[3] : 1;
            hid_t sp = op == 0 ? H5Screate_simple(1, &n, NULL) : H5Screate(H5S_SCALAR);
            void *buf = fh_fill(type, (size_t)n, fh_value(o[4]));
            if (buf)
                fh_attr_replace(f, it, type, sp, buf);
            free(buf);
            H5Sclose(sp);
        } else if (op == 2 || op == 3) {
            char s[72];
            size_t len = o[3] % 64;
            for (size_t i = 0; i < len; i++)
                s[i] = (char)o[4 + i % 4];
            s[len] = 0;
            hid_t st = H5Tcopy(H5T_C_S1), sp = H5Screate(H5S_SCALAR);
            if (op == 2) {
                const H5T_str_t pad[3] = {H5T_STR_NULLTERM, H5T_STR_NULLPAD, H5T_STR_SPACEPAD};
                H5Tset_size(st, len ? len : 1);
                H5Tset_strpad(st, pad[o[2] % 3]);
                fh_attr_replace(f, it, st, sp, s);
            } else {
                const char *p = s;
                H5Tset_size(st, H5T_VARIABLE);
                fh_attr_replace(f, it, st, sp, &p);
            }
            H5Tclose(st);
            H5Sclose(sp);
        } else {
            hid_t h = H5Oopen(f, it->obj, H5P_DEFAULT);
            if (h >= 0) {
                H5Adelete(h, it->name);
                H5Oclose(h);
            }
        }
        return;
    }
    if (!fh_ndsets)
        return;
    const char *path = fh_dsets[o[1] % fh_ndsets].obj;
    int rank = 0;
    hsize_t dims[8] = {0};
    size_t n = 0;
    double *v = fh_read_all(f, path, &rank, dims, &n);
    if (op == 5) {
        int r = o[3] % 7;
        hsize_t nd[8];
        for (int k = 0; k < r; k++) {
            uint8_t b = k < 4 ? o[4 + k] : o[4];
            nd[k] = b == 255 ? (rank ? dims[0] : 1) : (hsize_t)(b % 9);
        }
        double fill = fh_value(o[5]), total = 1;
        for (int k = 0; k < r; k++)
            total *= (double)nd[k];
        fh_dset_create(f, path, fh_type(o[2]), r, nd, v && o[5] % 2 ? v : &fill,
                       v && o[5] % 2 ? n : 1, !(o[6] & 1) && total <= FH_MAX_WRITE);
    } else if (op == 6 && v && n) {
        v[(o[4] | o[5] << 8) % n] = fh_value(o[6]);
        hid_t ds = H5Dopen2(f, path, H5P_DEFAULT);
        if (ds >= 0) {
            H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v);
            H5Dclose(ds);
        }
    } else if (op == 7) {
        H5Ldelete(f, path, H5P_DEFAULT);
    } else if (op == 8 && v && rank >= 1) {
        hid_t ds = H5Dopen2(f, path, H5P_DEFAULT);
        hid_t t = ds >= 0 ? H5Dget_type(ds) : -1;
        if (ds >= 0)
            H5Dclose(ds);
        long long d0 = (long long)dims[0] + (int8_t)o[4];
        if (t >= 0 && d0 >= 0) {
            double total = (double)d0;
            for (int k = 1; k < rank; k++)
                total *= (double)dims[k];
            dims[0] = (hsize_t)d0;
            fh_dset_create(f, path, t, rank, dims, v, n, total <= FH_MAX_WRITE);
        }
        if (t >= 0)
            H5Tclose(t);
    } else if (op == 9 && v) {
        for (size_t i = 0; i < n; i++)
            v[i] = fh_value(o[4]);
        hid_t ds = H5Dopen2(f, path, H5P_DEFAULT);
        if (ds >= 0) {
            H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v);
            H5Dclose(ds);
        }
    }
    free(v);
}

/* apply the recipe (at most 16 operations) to a copy of base[0..nbase) held in memory (HDF5's core
 * driver, no backing store) and write the mutated file image to path, which the reader under test
 * then opens as any file: one file write per execution, and no open of the base from disk */
static int fh_mutate(const char *path, const unsigned char *base, size_t nbase, const uint8_t *rec,
                     size_t nrec)
{
    hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
    if (fapl < 0)
        return -1;
    hid_t f = -1;
    if (H5Pset_fapl_core(fapl, 1 << 16, 0) >= 0 &&
        H5Pset_file_image(fapl, (void *)base, nbase) >= 0)
        f = H5Fopen("fuzz-image.h5", H5F_ACC_RDWR, fapl);
    H5Pclose(fapl);
    if (f < 0)
        return -1;
    for (size_t k = 0; k + 8 <= nrec && k < 16 * 8; k += 8)
        fh_apply(f, rec + k);
    /* H5Fget_file_image does not flush the raw-data sieve buffer: without this the last
     * dataset writes would be missing from the image */
    H5Fflush(f, H5F_SCOPE_GLOBAL);
    ssize_t n = H5Fget_file_image(f, NULL, 0);
    void *img = n > 0 ? malloc((size_t)n) : NULL;
    int ok = img && H5Fget_file_image(f, img, (size_t)n) == n;
    H5Fclose(f);
    FILE *fp = ok ? fopen(path, "wb") : NULL;
    ok = fp && fwrite(img, 1, (size_t)n, fp) == (size_t)n;
    if (fp && fclose(fp))
        ok = 0;
    free(img);
    return ok ? 0 : -1;
}
#endif
