#include "uhpc/h5util.h"
#include "uhpc/core.h"

#include <stdlib.h>
#include <string.h>

void uhpc_h5_quiet(void)
{
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
}

/* Object headers carry no access/modification times (HDF5 records them by default), and link
 * creation order is not tracked (the default, kept explicit): identical contents then give
 * identical bytes. */
hid_t uhpc_h5_create(const char *path)
{
    hid_t fcpl = H5Pcreate(H5P_FILE_CREATE);
    H5Pset_obj_track_times(fcpl, 0); /* the root group */
    H5Pset_link_creation_order(fcpl, 0);
    hid_t f = H5Fcreate(path, H5F_ACC_TRUNC, fcpl, H5P_DEFAULT);
    H5Pclose(fcpl);
    return f;
}

hid_t uhpc_h5_group(hid_t loc, const char *name, const char *file)
{
    hid_t g;
    if (H5Lexists(loc, name, H5P_DEFAULT) > 0)
        g = H5Gopen2(loc, name, H5P_DEFAULT);
    else {
        hid_t gcpl = H5Pcreate(H5P_GROUP_CREATE);
        H5Pset_obj_track_times(gcpl, 0);
        H5Pset_link_creation_order(gcpl, 0);
        g = H5Gcreate2(loc, name, H5P_DEFAULT, gcpl, H5P_DEFAULT);
        H5Pclose(gcpl);
    }
    if (g < 0)
        uhpc_error_set(UHPC_EIO, "%s: cannot create or open group /%s", file, name);
    return g;
}

int uhpc_h5_exists(hid_t loc, const char *name)
{
    return H5Lexists(loc, name, H5P_DEFAULT) > 0;
}

int uhpc_h5_write(hid_t loc, const char *name, hid_t type, size_t rows, size_t cols,
                  const void *data, const char *file)
{
    hsize_t dims[2] = {rows, cols};
    int rank = cols ? 2 : 1;
    hid_t sp = H5Screate_simple(rank, dims, NULL);
    hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_obj_track_times(dcpl, 0);
    /* chunked + deflate for large arrays keeps scenes of millions of bonds small on disk */
    if (rows >= 4096) {
        hsize_t ch[2] = {rows < 65536 ? rows : 65536, cols ? cols : 1};
        H5Pset_chunk(dcpl, rank, ch);
        H5Pset_deflate(dcpl, 1);
    }
    hid_t ds = H5Dcreate2(loc, name, type, sp, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    int rc = 0;
    if (ds < 0 || (rows > 0 && H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0))
        rc = uhpc_error_set(UHPC_EIO, "%s: cannot write dataset %s", file, name);
    if (ds >= 0)
        H5Dclose(ds);
    H5Pclose(dcpl);
    H5Sclose(sp);
    return rc;
}

long long uhpc_h5_rows(hid_t loc, const char *name, const char *file)
{
    if (!uhpc_h5_exists(loc, name)) {
        uhpc_error_set(UHPC_EFORMAT, "%s: missing dataset %s", file, name);
        return -1;
    }
    hid_t ds = H5Dopen2(loc, name, H5P_DEFAULT);
    if (ds < 0) {
        uhpc_error_set(UHPC_EFORMAT, "%s: cannot open dataset %s", file, name);
        return -1;
    }
    hid_t sp = H5Dget_space(ds);
    hsize_t dims[4] = {0};
    int rank = H5Sget_simple_extent_dims(sp, dims, NULL);
    H5Sclose(sp);
    H5Dclose(ds);
    if (rank < 1) {
        uhpc_error_set(UHPC_EFORMAT, "%s: dataset %s is scalar, expected an array", file, name);
        return -1;
    }
    return (long long)dims[0];
}

int uhpc_h5_read(hid_t loc, const char *name, hid_t type, size_t rows, size_t cols, void *data,
                 const char *file)
{
    if (!uhpc_h5_exists(loc, name))
        return uhpc_error_set(UHPC_EFORMAT, "%s: missing dataset %s", file, name);
    hid_t ds = H5Dopen2(loc, name, H5P_DEFAULT);
    if (ds < 0)
        return uhpc_error_set(UHPC_EFORMAT, "%s: cannot open dataset %s", file, name);
    hid_t sp = H5Dget_space(ds);
    hsize_t dims[4] = {0};
    int rank = H5Sget_simple_extent_dims(sp, dims, NULL);
    H5Sclose(sp);
    int want = cols ? 2 : 1;
    int rc = 0;
    if (rank != want || dims[0] != rows || (cols && dims[1] != cols))
        rc = uhpc_error_set(UHPC_EFORMAT, "%s: dataset %s has shape %llu%s%llu, expected %zu%s%zu",
                            file, name, (unsigned long long)dims[0], rank > 1 ? "x" : "",
                            rank > 1 ? (unsigned long long)dims[1] : 0ULL, rows, cols ? "x" : "",
                            cols);
    else if (rows > 0 && H5Dread(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
        rc = uhpc_error_set(UHPC_EFORMAT, "%s: cannot read dataset %s", file, name);
    H5Dclose(ds);
    return rc;
}

static int attr_write(hid_t loc, const char *name, hid_t type, const void *v, const char *file)
{
    if (H5Aexists(loc, name) > 0)
        H5Adelete(loc, name);
    hid_t sp = H5Screate(H5S_SCALAR);
    hid_t a = H5Acreate2(loc, name, type, sp, H5P_DEFAULT, H5P_DEFAULT);
    int rc = 0;
    if (a < 0 || H5Awrite(a, type, v) < 0)
        rc = uhpc_error_set(UHPC_EIO, "%s: cannot write attribute %s", file, name);
    if (a >= 0)
        H5Aclose(a);
    H5Sclose(sp);
    return rc;
}

int uhpc_h5_attr_double(hid_t loc, const char *name, double v, const char *file)
{
    return attr_write(loc, name, H5T_NATIVE_DOUBLE, &v, file);
}

int uhpc_h5_attr_int(hid_t loc, const char *name, long long v, const char *file)
{
    return attr_write(loc, name, H5T_NATIVE_LLONG, &v, file);
}

int uhpc_h5_attr_string(hid_t loc, const char *name, const char *v, const char *file)
{
    hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, strlen(v) + 1);
    H5Tset_strpad(t, H5T_STR_NULLTERM);
    int rc = attr_write(loc, name, t, v, file);
    H5Tclose(t);
    return rc;
}

static int attr_read(hid_t loc, const char *name, hid_t type, void *v, const char *file)
{
    if (H5Aexists(loc, name) <= 0)
        return uhpc_error_set(UHPC_EFORMAT, "%s: missing attribute %s", file, name);
    hid_t a = H5Aopen(loc, name, H5P_DEFAULT);
    int rc = 0;
    if (a < 0 || H5Aread(a, type, v) < 0)
        rc = uhpc_error_set(UHPC_EFORMAT, "%s: cannot read attribute %s", file, name);
    if (a >= 0)
        H5Aclose(a);
    return rc;
}

int uhpc_h5_get_attr_double(hid_t loc, const char *name, double *v, const char *file)
{
    return attr_read(loc, name, H5T_NATIVE_DOUBLE, v, file);
}

int uhpc_h5_get_attr_int(hid_t loc, const char *name, long long *v, const char *file)
{
    return attr_read(loc, name, H5T_NATIVE_LLONG, v, file);
}

int uhpc_h5_get_attr_string(hid_t loc, const char *name, char *buf, size_t n, const char *file)
{
    if (H5Aexists(loc, name) <= 0)
        return uhpc_error_set(UHPC_EFORMAT, "%s: missing attribute %s", file, name);
    hid_t a = H5Aopen(loc, name, H5P_DEFAULT);
    hid_t ft = H5Aget_type(a);
    size_t sz = H5Tget_size(ft);
    int rc = 0;
    if (H5Tget_class(ft) != H5T_STRING || H5Tis_variable_str(ft) > 0) {
        rc = uhpc_error_set(UHPC_EFORMAT, "%s: attribute %s is not a fixed-length string", file,
                            name);
    } else {
        char *tmp = calloc(sz + 1, 1);
        hid_t mt = H5Tcopy(H5T_C_S1);
        H5Tset_size(mt, sz);
        if (H5Aread(a, mt, tmp) < 0)
            rc = uhpc_error_set(UHPC_EFORMAT, "%s: cannot read attribute %s", file, name);
        else
            snprintf(buf, n, "%s", tmp);
        H5Tclose(mt);
        free(tmp);
    }
    H5Tclose(ft);
    H5Aclose(a);
    return rc;
}
