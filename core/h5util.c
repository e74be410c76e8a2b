#include "uhpc/h5util.h"
#include "uhpc/core.h"

#include <errno.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

void uhpc_h5_quiet(void)
{
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
}

const char *uhpc_h5_io_reason(void)
{
    /* HDF5 reports a failed write() through its error stack; errno still tells why */
    if (errno == ENOSPC || errno == EDQUOT || errno == EIO || errno == EFBIG || errno == EROFS)
        return strerror(errno);
    return "HDF5 write error";
}

int uhpc_h5_close_file(hid_t f, const char *file, int report)
{
    if (f < 0)
        return 0;
    errno = 0;
    if (H5Fclose(f) < 0) {
        if (report)
            uhpc_error_set(UHPC_EIO, "%s: cannot finish writing the file: %s", file,
                           uhpc_h5_io_reason());
        return -1;
    }
    return 0;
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
        uhpc_error_set(UHPC_EIO, "%s: cannot create or open group /%s: %s", file, name,
                       uhpc_h5_io_reason());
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
    errno = 0;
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
        rc = uhpc_error_set(UHPC_EIO, "%s: cannot write dataset %s: %s", file, name,
                            uhpc_h5_io_reason());
    /* a chunked dataset's data may reach the file only when it is closed */
    if (ds >= 0 && H5Dclose(ds) < 0 && rc == 0)
        rc = uhpc_error_set(UHPC_EIO, "%s: cannot write dataset %s: %s", file, name,
                            uhpc_h5_io_reason());
    H5Pclose(dcpl);
    H5Sclose(sp);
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
        rc = uhpc_error_set(UHPC_EIO, "%s: cannot write attribute %s: %s", file, name,
                            uhpc_h5_io_reason());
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

/* ---------------- checked reads ----------------
 * Every read states the type class, rank and shape it expects. A file is untrusted: the rank is
 * asked for before any dims array is filled, declared sizes are checked against UHPC_H5_MAX_ROWS
 * and against the storage the file really holds before the caller allocates, and anything else
 * is a UHPC_EFORMAT error naming the file, the object and what was found. */

static const char *class_name(H5T_class_t c)
{
    switch (c) {
    case H5T_INTEGER:
        return "integer";
    case H5T_FLOAT:
        return "float";
    case H5T_STRING:
        return "string";
    case H5T_COMPOUND:
        return "compound";
    case H5T_ENUM:
        return "enum";
    case H5T_ARRAY:
        return "array-typed";
    case H5T_VLEN:
        return "variable-length";
    case H5T_BITFIELD:
        return "bitfield";
    case H5T_OPAQUE:
        return "opaque";
    case H5T_REFERENCE:
        return "reference";
    default:
        return "unknown-typed";
    }
}

/* "/group/name" for messages; loc may be a file or a group */
static void obj_path(hid_t loc, const char *name, char *buf, size_t n)
{
    char base[512] = "";
    ssize_t k = H5Iget_name(loc, base, sizeof base);
    if (k <= 0 || strcmp(base, "/") == 0)
        base[0] = 0;
    snprintf(buf, n, "%s%s%s", base, name[0] == '/' ? "" : "/", name);
}

/* "scalar", "rank 6", "shape 16", "shape 16x3" */
static void shape_text(hid_t sp, char *buf, size_t n)
{
    H5S_class_t sc = H5Sget_simple_extent_type(sp);
    if (sc == H5S_SCALAR) {
        snprintf(buf, n, "scalar");
        return;
    }
    if (sc == H5S_NULL) {
        snprintf(buf, n, "empty (null dataspace)");
        return;
    }
    int rank = H5Sget_simple_extent_ndims(sp);
    if (rank < 1 || rank > UHPC_H5_MAX_RANK) {
        snprintf(buf, n, "rank %d", rank);
        return;
    }
    hsize_t d[UHPC_H5_MAX_RANK];
    H5Sget_simple_extent_dims(sp, d, NULL);
    int o = snprintf(buf, n, "shape ");
    for (int i = 0; i < rank && o > 0 && (size_t)o < n; i++)
        o += snprintf(buf + o, n - (size_t)o, "%s%llu", i ? "x" : "", (unsigned long long)d[i]);
}

/* the file's type class must be convertible to the memory type without loss of meaning:
 * integers into integers, integers or floats into floats */
static int class_ok(hid_t ft, hid_t mem)
{
    H5T_class_t fc = H5Tget_class(ft), mc = H5Tget_class(mem);
    if (mc == H5T_INTEGER)
        return fc == H5T_INTEGER;
    if (mc == H5T_FLOAT)
        return fc == H5T_INTEGER || fc == H5T_FLOAT;
    return 0;
}

/* does the file hold storage for every element (no silent fill values, no external files)? */
static int storage_ok(hid_t ds, hsize_t npoints, const char *file, const char *what)
{
    if (npoints == 0)
        return 0;
    hid_t dcpl = H5Dget_create_plist(ds);
    if (dcpl < 0)
        return uhpc_error_set(UHPC_EFORMAT, "%s: dataset %s: cannot read its layout", file, what);
    int rc = 0;
    H5D_layout_t lay = H5Pget_layout(dcpl);
    if (H5Pget_external_count(dcpl) > 0) {
        rc = uhpc_error_set(UHPC_EFORMAT, "%s: dataset %s is stored in external files, refused",
                            file, what);
    } else if (lay == H5D_CONTIGUOUS || lay == H5D_CHUNKED) {
        hid_t ft = H5Dget_type(ds);
        size_t es = H5Tget_size(ft);
        H5Tclose(ft);
        hsize_t have = H5Dget_storage_size(ds);
        /* deflate, the only compressor a uhpc file uses, shrinks at most 1032:1 (zeros) */
        hsize_t ratio = lay == H5D_CHUNKED && H5Pget_nfilters(dcpl) > 0 ? 1100 : 1;
        if (es == 0 || (have <= ~(hsize_t)0 / ratio && (have * ratio) / es < npoints))
            rc = uhpc_error_set(UHPC_EFORMAT,
                                "%s: dataset %s declares %llu elements but the file holds %llu "
                                "bytes of them",
                                file, what, (unsigned long long)npoints, (unsigned long long)have);
    } else if (lay != H5D_COMPACT) {
        rc = uhpc_error_set(UHPC_EFORMAT, "%s: dataset %s has an unsupported layout", file, what);
    }
    H5Pclose(dcpl);
    return rc;
}

/* open name, check rank (cols == 0: 1, else 2), second dimension, type class, row limit and
 * storage; returns the open dataset and its row count */
static hid_t ds_open_checked(hid_t loc, const char *name, hid_t mem, size_t cols,
                             unsigned long long max_rows, unsigned long long *rows,
                             const char *file)
{
    char what[600];
    obj_path(loc, name, what, sizeof what);
    if (H5Lexists(loc, name, H5P_DEFAULT) <= 0) {
        uhpc_error_set(UHPC_EFORMAT, "%s: missing dataset %s", file, what);
        return -1;
    }
    H5O_info_t oi;
    if (H5Oget_info_by_name(loc, name, &oi, H5P_DEFAULT) < 0 || oi.type != H5O_TYPE_DATASET) {
        uhpc_error_set(UHPC_EFORMAT, "%s: %s is not a dataset", file, what);
        return -1;
    }
    hid_t ds = H5Dopen2(loc, name, H5P_DEFAULT);
    if (ds < 0) {
        uhpc_error_set(UHPC_EFORMAT, "%s: cannot open dataset %s", file, what);
        return -1;
    }
    hid_t sp = H5Dget_space(ds), ft = H5Dget_type(ds);
    int want = cols ? 2 : 1;
    char got[96];
    shape_text(sp, got, sizeof got);
    int rank = H5Sget_simple_extent_type(sp) == H5S_SIMPLE ? H5Sget_simple_extent_ndims(sp) : 0;
    hsize_t d[2] = {0, 0};
    int bad = 0;
    if (rank != want) {
        bad = 1;
    } else {
        H5Sget_simple_extent_dims(sp, d, NULL); /* rank <= 2 checked above */
        bad = cols && d[1] != cols;
    }
    if (bad) {
        if (cols)
            uhpc_error_set(UHPC_EFORMAT, "%s: dataset %s has %s, expected shape Nx%zu", file, what,
                           got, cols);
        else
            uhpc_error_set(UHPC_EFORMAT, "%s: dataset %s has %s, expected shape N (rank 1)", file,
                           what, got);
    } else if (!class_ok(ft, mem)) {
        bad = 1;
        uhpc_error_set(UHPC_EFORMAT, "%s: dataset %s is %s, expected %s", file, what,
                       class_name(H5Tget_class(ft)),
                       H5Tget_class(mem) == H5T_INTEGER ? "integer" : "numeric");
    } else if (d[0] > max_rows) {
        bad = 1;
        uhpc_error_set(UHPC_EFORMAT, "%s: dataset %s declares %llu rows, more than the limit %llu",
                       file, what, (unsigned long long)d[0], max_rows);
    } else if (storage_ok(ds, d[0] * (cols ? cols : 1), file, what)) {
        bad = 1;
    }
    H5Tclose(ft);
    H5Sclose(sp);
    if (bad) {
        H5Dclose(ds);
        return -1;
    }
    *rows = d[0];
    return ds;
}

long long uhpc_h5_rows(hid_t loc, const char *name, hid_t type, size_t cols, const char *file)
{
    unsigned long long rows = 0;
    hid_t ds = ds_open_checked(loc, name, type, cols, UHPC_H5_MAX_ROWS, &rows, file);
    if (ds < 0)
        return -1;
    H5Dclose(ds);
    return (long long)rows;
}

/* Whole-dataset read of a chunked, deflated dataset with the chunks inflated in parallel
 * straight into data: H5Dread inflates one chunk after another on one core, most of the read
 * time of a paper-scale scene. Only the plain case (file type = memory type, rows split into
 * chunks of whole rows, deflate as the only filter or none, every chunk stored) takes this path.
 * Returns 0 when data holds the dataset, 1 for anything else (H5Dread then reads it whole again,
 * and reports a damaged file its own way). */
static int read_chunks_parallel(hid_t ds, hid_t type, size_t rows, size_t cols, void *data)
{
    size_t w = cols ? cols : 1, esize = H5Tget_size(type);
    if (esize == 0 || rows * w * esize < ((size_t)4 << 20))
        return 1;
    hid_t dcpl = H5Dget_create_plist(ds), ft = H5Dget_type(ds);
    int rc = 1, deflate = 0;
    hsize_t cd[2] = {0, 0};
    unsigned char **raw = NULL;
    size_t *rsize = NULL;
    uint32_t *mask = NULL;
    if (dcpl < 0 || ft < 0 || H5Tequal(ft, type) <= 0 || H5Pget_layout(dcpl) != H5D_CHUNKED ||
        H5Pget_chunk(dcpl, 2, cd) != (cols ? 2 : 1) || (cols && cd[1] != cols) || cd[0] == 0)
        goto done;
    int nf = H5Pget_nfilters(dcpl);
    if (nf == 1) {
        unsigned flags = 0, cv[8];
        size_t ncv = 8;
        if (H5Pget_filter2(dcpl, 0, &flags, &ncv, cv, 0, NULL, NULL) != H5Z_FILTER_DEFLATE)
            goto done;
        deflate = 1;
    } else if (nf != 0) {
        goto done;
    }
    const size_t crow = (size_t)cd[0], cbytes = crow * w * esize;
    if (cbytes > ((size_t)64 << 20))
        goto done;
    const size_t nch = (rows + crow - 1) / crow, batch = 64;
    const hsize_t bound = compressBound((uLong)cbytes);
    raw = calloc(batch, sizeof *raw);
    rsize = calloc(batch, sizeof *rsize);
    mask = calloc(batch, sizeof *mask);
    if (!raw || !rsize || !mask)
        goto done;
    int bad = 0;
    for (size_t c0 = 0; c0 < nch && !bad; c0 += batch) {
        size_t nb = nch - c0 < batch ? nch - c0 : batch;
        /* HDF5 is not thread-safe: the raw chunks are read one by one, inflated in parallel */
        for (size_t k = 0; k < nb && !bad; k++) {
            hsize_t off[2] = {(hsize_t)((c0 + k) * crow), 0}, sz = 0;
            bad = H5Dget_chunk_storage_size(ds, off, &sz) < 0 || sz == 0 || sz > bound ||
                  !(raw[k] = malloc((size_t)sz)) ||
                  H5Dread_chunk(ds, H5P_DEFAULT, off, &mask[k], raw[k]) < 0;
            rsize[k] = (size_t)sz;
        }
        if (!bad) {
#pragma omp parallel for schedule(dynamic, 1) reduction(| : bad)
            for (size_t k = 0; k < nb; k++) {
                size_t r0 = (c0 + k) * crow, nrow = rows - r0 < crow ? rows - r0 : crow;
                unsigned char *dst = (unsigned char *)data + r0 * w * esize;
                unsigned char *out = nrow == crow ? dst : malloc(cbytes); /* last: partial */
                int b = !out;
                if (!b && deflate && !(mask[k] & 1u)) {
                    uLongf got = (uLongf)cbytes;
                    b = uncompress(out, &got, raw[k], (uLong)rsize[k]) != Z_OK || got != cbytes;
                } else if (!b) {
                    b = rsize[k] != cbytes;
                    if (!b)
                        memcpy(out, raw[k], cbytes);
                }
                if (out && out != dst) {
                    if (!b)
                        memcpy(dst, out, nrow * w * esize);
                    free(out);
                }
                bad |= b;
            }
        }
        for (size_t k = 0; k < nb; k++) {
            free(raw[k]);
            raw[k] = NULL;
        }
    }
    rc = bad;
done:
    free(raw);
    free(rsize);
    free(mask);
    if (ft >= 0)
        H5Tclose(ft);
    if (dcpl >= 0)
        H5Pclose(dcpl);
    return rc;
}

int uhpc_h5_read(hid_t loc, const char *name, hid_t type, size_t rows, size_t cols, void *data,
                 const char *file)
{
    unsigned long long have = 0;
    hid_t ds = ds_open_checked(loc, name, type, cols, UHPC_H5_MAX_ROWS, &have, file);
    if (ds < 0)
        return -1;
    int rc = 0;
    char what[600];
    obj_path(loc, name, what, sizeof what);
    if (have != rows)
        rc = uhpc_error_set(UHPC_EFORMAT, "%s: dataset %s has %llu rows, expected %zu", file, what,
                            have, rows);
    else if (rows > 0 && read_chunks_parallel(ds, type, rows, cols, data) &&
             H5Dread(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
        rc = uhpc_error_set(UHPC_EFORMAT, "%s: cannot read dataset %s", file, what);
    H5Dclose(ds);
    return rc;
}

/* open attribute name of loc and check it holds one element of an accepted class */
static hid_t attr_open_checked(hid_t loc, const char *name, hid_t mem, const char *expect,
                               const char *file)
{
    char what[600];
    obj_path(loc, name, what, sizeof what);
    if (H5Aexists(loc, name) <= 0) {
        uhpc_error_set(UHPC_EFORMAT, "%s: missing attribute %s", file, what);
        return -1;
    }
    hid_t a = H5Aopen(loc, name, H5P_DEFAULT);
    if (a < 0) {
        uhpc_error_set(UHPC_EFORMAT, "%s: cannot open attribute %s", file, what);
        return -1;
    }
    hid_t sp = H5Aget_space(a), ft = H5Aget_type(a);
    H5S_class_t sc = H5Sget_simple_extent_type(sp);
    /* a scalar, or the one-element array some writers make of a scalar */
    int one = sc == H5S_SCALAR || (sc == H5S_SIMPLE && H5Sget_simple_extent_ndims(sp) == 1 &&
                                   H5Sget_simple_extent_npoints(sp) == 1);
    H5T_class_t fc = H5Tget_class(ft);
    int type_ok = mem >= 0 ? class_ok(ft, mem) : fc == H5T_STRING;
    if (!one || !type_ok) {
        char got[96];
        shape_text(sp, got, sizeof got);
        uhpc_error_set(UHPC_EFORMAT, "%s: attribute %s is %s %s, expected a scalar %s", file, what,
                       class_name(fc), got, expect);
        H5Aclose(a);
        a = -1;
    }
    H5Tclose(ft);
    H5Sclose(sp);
    return a;
}

static int attr_read(hid_t loc, const char *name, hid_t type, void *v, const char *file)
{
    hid_t a = attr_open_checked(loc, name, type,
                                H5Tget_class(type) == H5T_INTEGER ? "integer" : "number", file);
    if (a < 0)
        return -1;
    int rc = 0;
    if (H5Aread(a, type, v) < 0) {
        char what[600];
        obj_path(loc, name, what, sizeof what);
        rc = uhpc_error_set(UHPC_EFORMAT, "%s: cannot read attribute %s", file, what);
    }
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

int uhpc_h5_get_attr_string_alloc(hid_t loc, const char *name, size_t max_len, char **out,
                                  const char *file)
{
    *out = NULL;
    hid_t a = attr_open_checked(loc, name, -1, "string", file);
    if (a < 0)
        return -1;
    char what[600];
    obj_path(loc, name, what, sizeof what);
    hid_t ft = H5Aget_type(a);
    hid_t mt = H5Tcopy(H5T_C_S1);
    H5Tset_cset(mt, H5Tget_cset(ft));
    char *s = NULL;
    int rc = 0;
    if (H5Tis_variable_str(ft) > 0) {
        char *vs = NULL;
        H5Tset_size(mt, H5T_VARIABLE);
        if (H5Aread(a, mt, &vs) < 0) {
            rc = uhpc_error_set(UHPC_EFORMAT, "%s: cannot read attribute %s", file, what);
        } else {
            size_t n = vs ? strlen(vs) : 0;
            if (n > max_len)
                rc = uhpc_error_set(UHPC_EFORMAT,
                                    "%s: attribute %s is a string of %zu characters, at most %zu "
                                    "allowed",
                                    file, what, n, max_len);
            else if (!(s = uhpc_malloc(n + 1, "string attribute")))
                rc = -1;
            else
                memcpy(s, vs ? vs : "", n + 1);
        }
        if (vs)
            H5free_memory(vs);
    } else {
        size_t sz = H5Tget_size(ft);
        /* fixed strings carry their padding in the type: a NUL-terminated memory type one byte
         * longer keeps the last character of NUL- and space-padded strings */
        if (sz > max_len + 1) {
            /* the declared width may be padding: read at most the limit's worth plus one */
            if (sz > UHPC_H5_MAX_STRING)
                rc = uhpc_error_set(UHPC_EFORMAT,
                                    "%s: attribute %s is a fixed string of %zu bytes, at most %zu "
                                    "allowed",
                                    file, what, sz, max_len);
        }
        if (rc == 0 && !(s = uhpc_calloc(sz + 2, 1, "string attribute")))
            rc = -1;
        if (rc == 0) {
            H5Tset_size(mt, sz + 1);
            H5Tset_strpad(mt, H5T_STR_NULLTERM);
            if (H5Aread(a, mt, s) < 0)
                rc = uhpc_error_set(UHPC_EFORMAT, "%s: cannot read attribute %s", file, what);
            else if (strlen(s) > max_len)
                rc = uhpc_error_set(UHPC_EFORMAT,
                                    "%s: attribute %s is a string of %zu characters, at most %zu "
                                    "allowed",
                                    file, what, strlen(s), max_len);
        }
    }
    H5Tclose(mt);
    H5Tclose(ft);
    H5Aclose(a);
    if (rc) {
        free(s);
        return -1;
    }
    *out = s;
    return 0;
}

int uhpc_h5_get_attr_string(hid_t loc, const char *name, char *buf, size_t n, const char *file)
{
    char *s = NULL;
    if (n == 0 || uhpc_h5_get_attr_string_alloc(loc, name, n - 1, &s, file))
        return -1;
    memcpy(buf, s, strlen(s) + 1);
    free(s);
    return 0;
}
