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
/* Close a file being written; its data reaches the disk here, so the result is checked: -1 (and,
 * when report, an error naming the file and errno's reason, e.g. "No space left on device"). */
int uhpc_h5_close_file(hid_t f, const char *file, int report);
/* strerror(errno) after a failed HDF5 write when errno tells a reason, else a generic text */
const char *uhpc_h5_io_reason(void);

/* Datasets: rank 1 (cols == 0) or rank 2 [rows x cols]. type: H5T_NATIVE_DOUBLE, ... */
int uhpc_h5_write(hid_t loc, const char *name, hid_t type, size_t rows, size_t cols,
                  const void *data, const char *file);
/* ---- checked reads (files are untrusted) ----
 * Each read states what it expects: the memory type (its class: integer types accept only
 * integer data, double accepts integer or float data), the rank (cols == 0: rank 1 [rows], else
 * rank 2 [rows x cols]) and the row count. The rank is checked before any dims array is filled,
 * row counts against UHPC_H5_MAX_ROWS and against the storage the file really holds (no
 * fill-value datasets, no external files). Anything else is UHPC_EFORMAT naming the file, the
 * object's path and what was found. */
#define UHPC_H5_MAX_RANK 4
#define UHPC_H5_MAX_ROWS 2147483647ULL /* particle and bond indices are int32 */
#define UHPC_H5_MAX_STRING (64u << 20) /* bytes of one fixed-length string attribute */
/* Read a dataset whose size must be rows x cols (cols == 0: rank 1). */
int uhpc_h5_read(hid_t loc, const char *name, hid_t type, size_t rows, size_t cols, void *data,
                 const char *file);
/* Rows of a dataset of memory type `type` and cols columns (0: rank 1), checked as above;
 * -1 (error set) when missing or not of that kind. */
long long uhpc_h5_rows(hid_t loc, const char *name, hid_t type, size_t cols, const char *file);
int uhpc_h5_exists(hid_t loc, const char *name);

int uhpc_h5_attr_double(hid_t loc, const char *name, double v, const char *file);
int uhpc_h5_attr_int(hid_t loc, const char *name, long long v, const char *file);
int uhpc_h5_attr_string(hid_t loc, const char *name, const char *v, const char *file);
/* Attributes: one element (a scalar, or a one-element rank-1 array); double accepts integer or
 * float data, int only integer data. */
int uhpc_h5_get_attr_double(hid_t loc, const char *name, double *v, const char *file);
int uhpc_h5_get_attr_int(hid_t loc, const char *name, long long *v, const char *file);
/* A string attribute, fixed-length (any padding) or variable-length, into buf of n bytes; a
 * longer string is an error, never truncated. */
int uhpc_h5_get_attr_string(hid_t loc, const char *name, char *buf, size_t n, const char *file);
/* The same into a new string of at most max_len characters (free() it). */
int uhpc_h5_get_attr_string_alloc(hid_t loc, const char *name, size_t max_len, char **out,
                                  const char *file);

#endif
