/* XDMF 3 helpers shared by the scene and results writers (include/uhpc/xdmf.h). */
#include "uhpc/xdmf.h"
#include "uhpc/core.h"
#include "uhpc/h5util.h"

#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int uhpc_xdmf_write_topology(hid_t loc, const char *name, size_t np, size_t nb, const int32_t *bi,
                             const int32_t *bj, const char *file)
{
    int32_t *t = malloc((2 * (np + nb) + 1) * sizeof *t);
    if (!t)
        return uhpc_error_set(UHPC_ENOMEM, "%s: out of memory for the XDMF topology", file);
    for (size_t i = 0; i < np; i++)
        t[2 * i] = t[2 * i + 1] = (int32_t)i;
    for (size_t b = 0; b < nb; b++)
        t[2 * (np + b)] = bi[b], t[2 * (np + b) + 1] = bj[b];
    int rc = uhpc_h5_write(loc, name, H5T_NATIVE_INT32, np + nb, 2, t, file);
    free(t);
    return rc;
}

/* A cell array of np vertex cells then nb bond cells (the topology's order), the vertex cells
 * set to `pad` (esz bytes); the caller fills the bond cells and hands it to write_cells. */
static void *padded_cells(size_t np, size_t nb, size_t esz, const void *pad, const char *name,
                          const char *file)
{
    unsigned char *c = malloc((np + nb + 1) * esz);
    if (!c) {
        uhpc_error_set(UHPC_ENOMEM, "%s: out of memory for %s", file, name);
        return NULL;
    }
    for (size_t i = 0; i < np; i++)
        memcpy(c + i * esz, pad, esz);
    return c;
}

static int write_cells(hid_t loc, const char *name, hid_t type, size_t n, void *c, const char *file)
{
    int rc = uhpc_h5_write(loc, name, type, n, 0, c, file);
    free(c);
    return rc;
}

/* the bond cells copied from v, whose elements have the cell type's size */
static int write_cells_copy(hid_t loc, const char *name, hid_t type, size_t np, size_t nb,
                            size_t esz, const void *pad, const void *v, const char *file)
{
    unsigned char *c = padded_cells(np, nb, esz, pad, name, file);
    if (!c)
        return -1;
    if (nb)
        memcpy(c + np * esz, v, nb * esz);
    return write_cells(loc, name, type, np + nb, c, file);
}

int uhpc_xdmf_write_cells_i32(hid_t loc, const char *name, size_t np, size_t nb, const int32_t *v,
                              int32_t pad, const char *file)
{
    return write_cells_copy(loc, name, H5T_NATIVE_INT32, np, nb, sizeof *v, &pad, v, file);
}

int uhpc_xdmf_write_cells_u8(hid_t loc, const char *name, size_t np, size_t nb, const uint8_t *v,
                             const char *file)
{
    const int32_t pad = -1;
    int32_t *c = padded_cells(np, nb, sizeof *c, &pad, name, file);
    if (!c)
        return -1;
    for (size_t b = 0; b < nb; b++)
        c[np + b] = v[b];
    return write_cells(loc, name, H5T_NATIVE_INT32, np + nb, c, file);
}

int uhpc_xdmf_write_cells_f64(hid_t loc, const char *name, size_t np, size_t nb, const double *v,
                              const char *file)
{
    const double pad = NAN;
    return write_cells_copy(loc, name, H5T_NATIVE_DOUBLE, np, nb, sizeof *v, &pad, v, file);
}

/* realpath of the directory holding `path` */
static int dir_of(char *out, size_t n, const char *path)
{
    char d[PATH_MAX];
    snprintf(d, sizeof d, "%s", path);
    char *sl = strrchr(d, '/');
    if (!sl)
        snprintf(d, sizeof d, ".");
    else if (sl == d)
        d[1] = 0;
    else
        *sl = 0;
    char r[PATH_MAX];
    if (!realpath(d, r))
        return uhpc_error_set(UHPC_ENOTFOUND, "%s: directory %s does not exist", path, d);
    snprintf(out, n, "%s", r);
    return 0;
}

int uhpc_xdmf_h5_ref(char *out, size_t n, const char *h5_path, const char *xmf_path)
{
    char dh[PATH_MAX], dx[PATH_MAX];
    if (dir_of(dh, sizeof dh, h5_path) || dir_of(dx, sizeof dx, xmf_path))
        return -1;
    const char *base = strrchr(h5_path, '/');
    base = base ? base + 1 : h5_path;
    if (strcmp(dh, dx) == 0)
        snprintf(out, n, "%s", base);
    else
        snprintf(out, n, "%s%s%s", dh, strcmp(dh, "/") ? "/" : "", base);
    return 0;
}

void uhpc_sb_printf(uhpc_strbuf *b, const char *fmt, ...)
{
    if (b->oom)
        return;
    for (;;) {
        va_list ap;
        va_start(ap, fmt);
        int k = vsnprintf(b->s ? b->s + b->n : NULL, b->s ? b->cap - b->n : 0, fmt, ap);
        va_end(ap);
        if (k < 0) {
            b->oom = 1;
            return;
        }
        if (b->s && b->n + (size_t)k < b->cap) {
            b->n += (size_t)k;
            return;
        }
        size_t cap = b->cap ? b->cap : 4096;
        while (cap <= b->n + (size_t)k)
            cap *= 2;
        char *s = realloc(b->s, cap);
        if (!s) {
            b->oom = 1;
            return;
        }
        b->s = s, b->cap = cap;
    }
}

void uhpc_sb_free(uhpc_strbuf *b)
{
    free(b->s);
    memset(b, 0, sizeof *b);
}

void uhpc_xdmf_attr(uhpc_strbuf *b, const char *ind, const char *name, const char *atype,
                    const char *center, const char *dims, const char *type, const char *h5ref,
                    const char *dset)
{
    char nt[16];
    int prec = 0;
    sscanf(type, "%15s %d", nt, &prec);
    uhpc_sb_printf(b,
                   "%s<Attribute Name=\"%s\" AttributeType=\"%s\" Center=\"%s\">\n"
                   "%s <DataItem Dimensions=\"%s\" NumberType=\"%s\" Precision=\"%d\" "
                   "Format=\"HDF\">%s:%s</DataItem>\n%s</Attribute>\n",
                   ind, name, atype, center, ind, dims, nt, prec, h5ref, dset, ind);
}
