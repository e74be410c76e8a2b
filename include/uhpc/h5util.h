/* Small HDF5 helpers shared by the scene, results and checkpoint writers. Every helper sets the
 * uhpc error (with file and dataset name) on failure. */
#ifndef UHPC_H5UTIL_H
#define UHPC_H5UTIL_H

#include <hdf5.h>
#include <stddef.h>
#include <stdint.h>

/* Silence HDF5's own error stack printing (we report errors ourselves). */
void uhpc_h5_quiet(void);
/* Create (truncate) an HDF5 file whose objects record no timestamps; groups made with
 * uhpc_h5_group and datasets with uhpc_h5_write record none either, so identical contents give
 * identical files. */
hid_t uhpc_h5_create(const char *path);
hid_t uhpc_h5_group(hid_t loc, const char *name, const char *file);

/* Datasets: rank 1 (cols == 0) or rank 2 [rows x cols]. type: H5T_NATIVE_DOUBLE, ... */
int uhpc_h5_write(hid_t loc, const char *name, hid_t type, size_t rows, size_t cols,
                  const void *data, const char *file);
/* Read a dataset whose size must be rows x cols (cols == 0: rank 1). */
int uhpc_h5_read(hid_t loc, const char *name, hid_t type, size_t rows, size_t cols, void *data,
                 const char *file);
/* Number of rows of a dataset; -1 (error set) when missing. */
long long uhpc_h5_rows(hid_t loc, const char *name, const char *file);
int uhpc_h5_exists(hid_t loc, const char *name);

int uhpc_h5_attr_double(hid_t loc, const char *name, double v, const char *file);
int uhpc_h5_attr_int(hid_t loc, const char *name, long long v, const char *file);
int uhpc_h5_attr_string(hid_t loc, const char *name, const char *v, const char *file);
int uhpc_h5_get_attr_double(hid_t loc, const char *name, double *v, const char *file);
int uhpc_h5_get_attr_int(hid_t loc, const char *name, long long *v, const char *file);
int uhpc_h5_get_attr_string(hid_t loc, const char *name, char *buf, size_t n, const char *file);

#endif
