/* XDMF 3 companions of the scene and results files, written for ParaView's default Xdmf3 reader
 * and for meshio (layout: docs/formats.md, "XDMF views"). One grid holds one two-node Polyline
 * cell per particle, (i, i) (cells 0 .. np-1), followed by one per bond, (i, j) (cells
 * np .. np+nb-1); bond fields are cell fields padded over the particle cells. Why not Polyvertex
 * cells in a Mixed topology: the Xdmf3 library reads a Mixed Polyvertex as "1 1 i" (type, node
 * count, node) and meshio as "1 i", so no Mixed array opens in both. */
#ifndef UHPC_XDMF_H
#define UHPC_XDMF_H

#include <hdf5.h>
#include <stddef.h>
#include <stdint.h>

/* Polyline connectivity, (np + nb) x 2 int32: (i, i) per particle, then (i, j) per bond. */
int uhpc_xdmf_write_topology(hid_t loc, const char *name, size_t np, size_t nb, const int32_t *bi,
                             const int32_t *bj, const char *file);
/* A bond field over all np + nb cells: particle cells get `pad`. */
int uhpc_xdmf_write_cells_i32(hid_t loc, const char *name, size_t np, size_t nb, const int32_t *v,
                              int32_t pad, const char *file);
int uhpc_xdmf_write_cells_u8(hid_t loc, const char *name, size_t np, size_t nb, const uint8_t *v,
                             const char *file); /* stored as int32, particle cells -1 */
int uhpc_xdmf_write_cells_f64(hid_t loc, const char *name, size_t np, size_t nb, const double *v,
                              const char *file); /* particle cells NaN */

/* How the .xmf at xmf_path names the HDF5 file h5_path: its base name when both lie in one
 * directory, else its absolute path, so the view resolves from any working directory. */
int uhpc_xdmf_h5_ref(char *out, size_t n, const char *h5_path, const char *xmf_path);

/* Growing text buffer for the XML. */
typedef struct {
    char *s;
    size_t n, cap;
    int oom;
} uhpc_strbuf;
void uhpc_sb_printf(uhpc_strbuf *b, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
void uhpc_sb_free(uhpc_strbuf *b);

/* XDMF fragments: an HDF5 DataItem of `dims` ("N" or "N 3") and an Attribute around it. type is
 * "Float 8", "Int 4" or "UChar 1". */
void uhpc_xdmf_attr(uhpc_strbuf *b, const char *indent, const char *name, const char *atype,
                    const char *center, const char *dims, const char *type, const char *h5ref,
                    const char *dset);

#endif
