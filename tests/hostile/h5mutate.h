/* Hostile-file helpers for tests: rewrite one attribute or dataset of a valid uhpc HDF5 file the
 * way a careless or malicious writer could (arrays for scalars, rank-5 datasets, strings of any
 * padding, sizes the file does not hold). Each returns 0 on success. */
#ifndef UHPC_TEST_H5MUTATE_H
#define UHPC_TEST_H5MUTATE_H
#include <hdf5.h>
#include <stdlib.h>
#include <string.h>

static inline hid_t hm_open(const char *file, const char *obj)
{
    hid_t f = H5Fopen(file, H5F_ACC_RDWR, H5P_DEFAULT);
    if (f < 0)
        return -1;
    hid_t o = H5Oopen(f, obj, H5P_DEFAULT);
    H5Fclose(f); /* the object keeps the file open until it is closed */
    return o;
}

/* attribute `name` of `obj` replaced by an n-element array of `type` (filled with `fill` bytes) */
static inline int hm_attr_array(const char *file, const char *obj, const char *name, hid_t type,
                                hsize_t n)
{
    hid_t o = hm_open(file, obj);
    if (o < 0)
        return -1;
    if (H5Aexists(o, name) > 0)
        H5Adelete(o, name);
    hid_t sp = H5Screate_simple(1, &n, NULL);
    hid_t a = H5Acreate2(o, name, type, sp, H5P_DEFAULT, H5P_DEFAULT);
    size_t bytes = (size_t)n * H5Tget_size(type);
    char *buf = calloc(bytes + 1, 1);
    memset(buf, 'A', bytes);
    int rc = (a < 0 || H5Awrite(a, type, buf) < 0) ? -1 : 0;
    free(buf);
    if (a >= 0)
        H5Aclose(a);
    H5Sclose(sp);
    H5Oclose(o);
    return rc;
}

/* a scalar attribute of any type with the given bytes */
static inline int hm_attr_scalar(const char *file, const char *obj, const char *name, hid_t type,
                                 const void *v)
{
    hid_t o = hm_open(file, obj);
    if (o < 0)
        return -1;
    if (H5Aexists(o, name) > 0)
        H5Adelete(o, name);
    hid_t sp = H5Screate(H5S_SCALAR);
    hid_t a = H5Acreate2(o, name, type, sp, H5P_DEFAULT, H5P_DEFAULT);
    int rc = (a < 0 || H5Awrite(a, type, v) < 0) ? -1 : 0;
    if (a >= 0)
        H5Aclose(a);
    H5Sclose(sp);
    H5Oclose(o);
    return rc;
}

static inline int hm_attr_double(const char *file, const char *obj, const char *name, double v)
{
    return hm_attr_scalar(file, obj, name, H5T_NATIVE_DOUBLE, &v);
}

static inline int hm_attr_int(const char *file, const char *obj, const char *name, long long v)
{
    return hm_attr_scalar(file, obj, name, H5T_NATIVE_LLONG, &v);
}

/* a fixed-length string attribute of exactly strlen(v) bytes with the given padding (h5py's
 * np.bytes_ writes H5T_STR_NULLPAD) */
static inline int hm_attr_fixed_str(const char *file, const char *obj, const char *name,
                                    const char *v, H5T_str_t pad)
{
    hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, strlen(v) ? strlen(v) : 1);
    H5Tset_strpad(t, pad);
    int rc = hm_attr_scalar(file, obj, name, t, v);
    H5Tclose(t);
    return rc;
}

/* a variable-length UTF-8 string attribute (what h5py writes for a Python str) */
static inline int hm_attr_vlen_str(const char *file, const char *obj, const char *name,
                                   const char *v)
{
    hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, H5T_VARIABLE);
    H5Tset_cset(t, H5T_CSET_UTF8);
    int rc = hm_attr_scalar(file, obj, name, t, &v);
    H5Tclose(t);
    return rc;
}

/* dataset `path` replaced by one of the given rank and dims; `alloc` 0 leaves it unwritten
 * (a declared size the file does not hold) */
static inline int hm_dataset(const char *file, const char *path, hid_t type, int rank,
                             const hsize_t *dims, int alloc)
{
    hid_t f = H5Fopen(file, H5F_ACC_RDWR, H5P_DEFAULT);
    if (f < 0)
        return -1;
    if (H5Lexists(f, path, H5P_DEFAULT) > 0)
        H5Ldelete(f, path, H5P_DEFAULT);
    hid_t sp = H5Screate_simple(rank, dims, NULL);
    hid_t ds = H5Dcreate2(f, path, type, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    int rc = ds < 0 ? -1 : 0;
    if (ds >= 0 && alloc) {
        hsize_t n = H5Sget_simple_extent_npoints(sp);
        void *buf = calloc((size_t)n + 1, H5Tget_size(type));
        if (H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf) < 0)
            rc = -1;
        free(buf);
    }
    if (ds >= 0)
        H5Dclose(ds);
    H5Sclose(sp);
    H5Fclose(f);
    return rc;
}

/* overwrite element k of a numeric dataset with v (converted to the dataset's type) */
static inline int hm_set_double(const char *file, const char *path, hsize_t k, double v)
{
    hid_t f = H5Fopen(file, H5F_ACC_RDWR, H5P_DEFAULT);
    if (f < 0)
        return -1;
    hid_t ds = H5Dopen2(f, path, H5P_DEFAULT);
    int rc = -1;
    if (ds >= 0) {
        hid_t sp = H5Dget_space(ds);
        int rank = H5Sget_simple_extent_ndims(sp);
        hsize_t start[2] = {0, 0}, cnt[2] = {1, 1}, d[2] = {0, 0};
        H5Sget_simple_extent_dims(sp, d, NULL);
        if (rank == 1)
            start[0] = k;
        else
            start[0] = k / d[1], start[1] = k % d[1];
        H5Sselect_hyperslab(sp, H5S_SELECT_SET, start, NULL, cnt, NULL);
        hid_t ms = H5Screate_simple(1, cnt, NULL);
        rc = H5Dwrite(ds, H5T_NATIVE_DOUBLE, ms, sp, H5P_DEFAULT, &v) < 0 ? -1 : 0;
        H5Sclose(ms);
        H5Sclose(sp);
        H5Dclose(ds);
    }
    H5Fclose(f);
    return rc;
}
#endif
