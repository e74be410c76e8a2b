/* Scene -> LAMMPS data file and VTK XML unstructured grid (include/uhpc/export.h). */
#include "uhpc/export.h"
#include "uhpc/core.h"

#include <math.h>
#include <stdio.h>

/* open the temporary of an atomic output for text */
static FILE *begin(uhpc_out *o, const char *path)
{
    if (uhpc_out_begin(o, path))
        return NULL;
    FILE *f = fopen(o->tmp_path, "w");
    if (!f) {
        uhpc_error_set(UHPC_EIO, "%s: cannot write", path);
        uhpc_out_abort(o);
    }
    return f;
}

static int finish(uhpc_out *o, FILE *f, const char *path)
{
    int bad = ferror(f);
    if (fclose(f) || bad) {
        uhpc_out_abort(o);
        return uhpc_error_set(UHPC_EIO, "%s: write failed", path);
    }
    return uhpc_out_commit(o);
}

int uhpc_export_lammps(const uhpc_scene *s, const char *path, int bpm)
{
    uhpc_out o;
    FILE *f = begin(&o, path);
    if (!f)
        return -1;
    /* box: the particles' extent; platens are the caller's (LAMMPS walls at z_bottom, z_top) */
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (size_t i = 0; i < s->np; i++)
        for (int k = 0; k < 3; k++) {
            lo[k] = fmin(lo[k], s->pos[3 * i + k] - s->radius[i]);
            hi[k] = fmax(hi[k], s->pos[3 * i + k] + s->radius[i]);
        }
    if (!s->np)
        lo[0] = lo[1] = lo[2] = 0, hi[0] = hi[1] = hi[2] = 1;
    const char *style = bpm ? "bpm/sphere" : "hybrid sphere bond";
    fprintf(f,
            "LAMMPS data file from uhpc (atom_style %s, units si; atom types 1 binder 2 "
            "aggregate; bond types 1 binder 2 itz 3 aggregate; platens z = %.17g %.17g)\n\n",
            style, s->z_bottom, s->z_top);
    fprintf(f, "%zu atoms\n%zu bonds\n%d atom types\n%d bond types\n\n", s->np, s->nb, UHPC_NPHASES,
            UHPC_NBONDTYPES);
    const char *ax[3] = {"x", "y", "z"};
    for (int k = 0; k < 3; k++)
        fprintf(f, "%.17g %.17g %slo %shi\n", lo[k], hi[k], ax[k], ax[k]);
    /* Atoms columns. bpm/sphere: atom-ID molecule-ID atom-type diameter density x y z; hybrid
     * sphere bond: atom-ID atom-type x y z, then sphere's diameter density, then bond's
     * molecule-ID. One molecule: the specimen. */
    fprintf(f, "\nAtoms # %s\n\n", bpm ? "bpm/sphere" : "hybrid");
    for (size_t i = 0; i < s->np; i++) {
        const double *x = s->pos + 3 * i, d = 2 * s->radius[i];
        const double rho = s->pmat[s->phase[i]].density;
        if (bpm)
            fprintf(f, "%zu 1 %d %.17g %.17g %.17g %.17g %.17g\n", i + 1, s->phase[i] + 1, d, rho,
                    x[0], x[1], x[2]);
        else
            fprintf(f, "%zu %d %.17g %.17g %.17g %.17g %.17g 1\n", i + 1, s->phase[i] + 1, x[0],
                    x[1], x[2], d, rho);
    }
    if (s->nb) {
        fprintf(f, "\nBonds\n\n");
        for (size_t b = 0; b < s->nb; b++)
            fprintf(f, "%zu %d %d %d\n", b + 1, s->btype[b] + 1, s->bi[b] + 1, s->bj[b] + 1);
    }
    return finish(&o, f, path);
}

static void darray(FILE *f, const char *name, const char *type, size_t pad, const double *v,
                   size_t n)
{
    fprintf(f, "    <DataArray type=\"%s\" Name=\"%s\" format=\"ascii\">\n", type, name);
    for (size_t i = 0; i < pad; i++)
        fputs("nan\n", f);
    for (size_t i = 0; i < n; i++)
        fprintf(f, "%.17g\n", v[i]);
    fputs("    </DataArray>\n", f);
}

int uhpc_export_vtu(const uhpc_scene *s, const char *path)
{
    uhpc_out o;
    FILE *f = begin(&o, path);
    if (!f)
        return -1;
    size_t np = s->np, nb = s->nb;
    fprintf(f,
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" "
            "byte_order=\"LittleEndian\" header_type=\"UInt64\">\n <UnstructuredGrid>\n"
            "  <Piece NumberOfPoints=\"%zu\" NumberOfCells=\"%zu\">\n   <PointData>\n",
            np, np + nb);
    darray(f, "radius", "Float64", 0, s->radius, np);
    fputs("    <DataArray type=\"UInt8\" Name=\"phase\" format=\"ascii\">\n", f);
    for (size_t i = 0; i < np; i++)
        fprintf(f, "%d\n", s->phase[i]);
    fputs("    </DataArray>\n    <DataArray type=\"Int32\" Name=\"grain\" format=\"ascii\">\n", f);
    for (size_t i = 0; i < np; i++)
        fprintf(f, "%d\n", (int)s->grain[i]);
    fputs("    </DataArray>\n", f);
    darray(f, "clinker_ratio", "Float64", 0, s->clinker, np);
    /* cells: one vertex per particle, then one line per bond (as in the XDMF view, bond fields
     * hold -1 / NaN on the particle cells) */
    fputs("   </PointData>\n   <CellData>\n"
          "    <DataArray type=\"Int32\" Name=\"bond_type\" format=\"ascii\">\n",
          f);
    for (size_t i = 0; i < np; i++)
        fputs("-1\n", f);
    for (size_t b = 0; b < nb; b++)
        fprintf(f, "%d\n", s->btype[b]);
    fputs("    </DataArray>\n", f);
    darray(f, "bond_d_init", "Float64", np, s->d_init, nb);
    fputs("   </CellData>\n   <Points>\n"
          "    <DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n",
          f);
    for (size_t i = 0; i < np; i++)
        fprintf(f, "%.17g %.17g %.17g\n", s->pos[3 * i], s->pos[3 * i + 1], s->pos[3 * i + 2]);
    fputs("    </DataArray>\n   </Points>\n   <Cells>\n"
          "    <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n",
          f);
    for (size_t i = 0; i < np; i++)
        fprintf(f, "%zu\n", i);
    for (size_t b = 0; b < nb; b++)
        fprintf(f, "%d %d\n", s->bi[b], s->bj[b]);
    fputs("    </DataArray>\n    <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n",
          f);
    for (size_t i = 0; i < np; i++)
        fprintf(f, "%zu\n", i + 1);
    for (size_t b = 0; b < nb; b++)
        fprintf(f, "%zu\n", np + 2 * (b + 1));
    fputs("    </DataArray>\n    <DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n", f);
    for (size_t i = 0; i < np; i++)
        fputs("1\n", f); /* VTK_VERTEX */
    for (size_t b = 0; b < nb; b++)
        fputs("3\n", f); /* VTK_LINE */
    fputs("    </DataArray>\n   </Cells>\n  </Piece>\n </UnstructuredGrid>\n</VTKFile>\n", f);
    return finish(&o, f, path);
}
