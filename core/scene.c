/* Scene (specimen) HDF5 reader/writer; layout in docs/formats.md. */
#include "uhpc/scene.h"
#include "uhpc/core.h"
#include "uhpc/h5util.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

const char *const uhpc_phase_names[UHPC_NPHASES] = {"binder", "aggregate"};
const char *const uhpc_bond_type_names[UHPC_NBONDTYPES] = {"binder", "itz", "aggregate"};

void uhpc_scene_default_materials(uhpc_scene *s)
{
    /* Table 4. Density: not given in the paper; binder from Table 1's mix without sand
     * (1378.1 kg in 0.6342 m^3 -> 2173 kg/m^3), aggregate quartz 2650 kg/m^3 (Table 1). */
    s->pmat[UHPC_PHASE_BINDER] = (uhpc_particle_material){
        .E = 87.26e9, .nu = 0.19, .density = 2173.0, .kn = 8.47e6, .ks = 8.47e6, .mu_sl = 0.45};
    s->pmat[UHPC_PHASE_AGGREGATE] = (uhpc_particle_material){
        .E = 30.00e9, .nu = 0.135, .density = 2650.0, .kn = 8.47e6, .ks = 8.47e6, .mu_sl = 0.45};
    uhpc_bond_material b = {.E_b = 10e9,
                            .nu_b = 0.19,
                            .sigma_max = 1.08e9,
                            .tau_max = 2.81e9,
                            .sigma_yield = 84e6,
                            .alpha = 0.35,
                            .ratio_sigma_fat = 0.80,
                            .ratio_tau_fat = 0.80,
                            .delta_n = 3.0,
                            .delta_s = 3.0,
                            /* compression fatigue, used only by the law
                             * rheological_compression (not in the paper, docs/model.md) */
                            .ratio_sigma_cfat = UHPC_DEFAULT_RATIO_SIGMA_CFAT,
                            .delta_c = UHPC_DEFAULT_DELTA_C};
    snprintf(b.law, sizeof b.law, "rheological");
    s->bmat[UHPC_BOND_BINDER] = b;
    s->bmat[UHPC_BOND_ITZ] = b; /* Section 5.4: ITZ parameters assumed equal to binder */
    uhpc_bond_material a = {.E_b = 40e9,
                            .nu_b = 0.135,
                            .sigma_max = INFINITY,
                            .tau_max = INFINITY,
                            .sigma_yield = INFINITY,
                            .alpha = 0.0,
                            .ratio_sigma_fat = 1.0,
                            .ratio_tau_fat = 1.0,
                            .delta_n = 0,
                            .delta_s = 0,
                            .ratio_sigma_cfat = UHPC_DEFAULT_RATIO_SIGMA_CFAT,
                            .delta_c = UHPC_DEFAULT_DELTA_C};
    snprintf(a.law, sizeof a.law, "elastic"); /* Section 5.4: aggregate bonds purely elastic */
    s->bmat[UHPC_BOND_AGGREGATE] = a;
}

int uhpc_scene_alloc(uhpc_scene *s, size_t np, size_t nb)
{
    memset(s, 0, sizeof *s);
    s->np = np;
    s->nb = nb;
    s->pos = uhpc_calloc(3 * np, sizeof(double), "particle positions");
    s->radius = uhpc_calloc(np, sizeof(double), "particle radii");
    s->phase = uhpc_calloc(np, 1, "particle phases");
    s->grain = uhpc_calloc(np, sizeof(int32_t), "particle grains");
    s->clinker = uhpc_calloc(np, sizeof(double), "particle clinker ratios");
    if (!s->pos || !s->radius || !s->phase || !s->grain || !s->clinker)
        goto fail;
    for (size_t i = 0; i < np; i++) {
        s->grain[i] = -1;
        s->clinker[i] = NAN;
    }
    if (uhpc_scene_resize_bonds(s, nb))
        goto fail;
    uhpc_scene_default_materials(s);
    snprintf(s->created_by, sizeof s->created_by, "uhpc %s (%s)", uhpc_version(),
             uhpc_git_revision());
    snprintf(s->inputs_sha256, sizeof s->inputs_sha256, "{}");
    return 0;
fail:
    uhpc_scene_free(s);
    return -1;
}

int uhpc_scene_resize_bonds(uhpc_scene *s, size_t nb)
{
    size_t old = s->bi ? s->nb : 0;
#define RZ(field, type)                                                                            \
    do {                                                                                           \
        void *p = realloc(s->field, (nb ? nb : 1) * sizeof(type));                                 \
        if (!p)                                                                                    \
            return uhpc_error_set(UHPC_ENOMEM, "cannot allocate %zu bonds", nb);                   \
        s->field = p;                                                                              \
        if (nb > old)                                                                              \
            memset((type *)s->field + old, 0, (nb - old) * sizeof(type));                          \
    } while (0)
    RZ(bi, int32_t);
    RZ(bj, int32_t);
    RZ(btype, uint8_t);
    RZ(d_init, double);
    RZ(L_init, double);
    RZ(delta_n, double);
    RZ(delta_s, double);
#undef RZ
    s->nb = nb;
    return 0;
}

void uhpc_scene_free(uhpc_scene *s)
{
    free(s->pos);
    free(s->radius);
    free(s->phase);
    free(s->grain);
    free(s->clinker);
    free(s->bi);
    free(s->bj);
    free(s->btype);
    free(s->d_init);
    free(s->L_init);
    free(s->delta_n);
    free(s->delta_s);
    memset(s, 0, sizeof *s);
}

double uhpc_scene_cross_section(const uhpc_scene *s)
{
    if (s->shape == UHPC_SPECIMEN_CYLINDER)
        return M_PI * 0.25 * s->dims[0] * s->dims[0];
    return s->dims[0] * s->dims[1];
}

int uhpc_scene_validate(const uhpc_scene *s, const char *what)
{
    for (size_t i = 0; i < s->np; i++) {
        if (!(s->radius[i] > 0) || !isfinite(s->radius[i]))
            return uhpc_error_set(UHPC_EFORMAT, "%s: particle %zu has radius %g, expected > 0",
                                  what, i, s->radius[i]);
        for (int k = 0; k < 3; k++)
            if (!isfinite(s->pos[3 * i + k]))
                return uhpc_error_set(UHPC_EFORMAT, "%s: particle %zu has a non-finite position",
                                      what, i);
        if (s->phase[i] >= UHPC_NPHASES)
            return uhpc_error_set(UHPC_EFORMAT, "%s: particle %zu has phase %d, expected 0..%d",
                                  what, i, s->phase[i], UHPC_NPHASES - 1);
    }
    for (size_t b = 0; b < s->nb; b++) {
        if (s->bi[b] < 0 || s->bj[b] < 0 || (size_t)s->bi[b] >= s->np ||
            (size_t)s->bj[b] >= s->np || s->bi[b] == s->bj[b])
            return uhpc_error_set(UHPC_EFORMAT,
                                  "%s: bond %zu joins particles %d and %d, expected two distinct "
                                  "indices in 0..%zu",
                                  what, b, s->bi[b], s->bj[b], s->np ? s->np - 1 : 0);
        if (s->btype[b] >= UHPC_NBONDTYPES)
            return uhpc_error_set(UHPC_EFORMAT, "%s: bond %zu has type %d, expected 0..%d", what,
                                  b, s->btype[b], UHPC_NBONDTYPES - 1);
        if (!(s->d_init[b] > 0) || !(s->L_init[b] > 0))
            return uhpc_error_set(UHPC_EFORMAT,
                                  "%s: bond %zu has diameter %g and length %g, expected > 0", what,
                                  b, s->d_init[b], s->L_init[b]);
    }
    if (!(s->z_top > s->z_bottom))
        return uhpc_error_set(UHPC_EFORMAT, "%s: top platen z=%g is not above bottom platen z=%g",
                              what, s->z_top, s->z_bottom);
    return 0;
}

/* ---- materials as attributes: one table so writer and reader cannot drift apart ---- */
typedef struct {
    const char *name;
    size_t off;
    const char *unit;
    /* 1: may be absent (added after format version 1 scenes were written); reading keeps the
     * value `def` then, which leaves the law that uses it unused-by-default */
    int optional;
    double def;
} mat_attr;

static const mat_attr pmat_attrs[] = {
    {"E", offsetof(uhpc_particle_material, E), "Pa"},
    {"nu", offsetof(uhpc_particle_material, nu), "1"},
    {"density", offsetof(uhpc_particle_material, density), "kg/m^3"},
    {"kn", offsetof(uhpc_particle_material, kn), "N/m"},
    {"ks", offsetof(uhpc_particle_material, ks), "N/m"},
    {"mu_sl", offsetof(uhpc_particle_material, mu_sl), "1"},
};
static const mat_attr bmat_attrs[] = {
    {"E_b", offsetof(uhpc_bond_material, E_b), "Pa"},
    {"nu_b", offsetof(uhpc_bond_material, nu_b), "1"},
    {"sigma_max", offsetof(uhpc_bond_material, sigma_max), "Pa"},
    {"tau_max", offsetof(uhpc_bond_material, tau_max), "Pa"},
    {"sigma_yield", offsetof(uhpc_bond_material, sigma_yield), "Pa"},
    {"alpha", offsetof(uhpc_bond_material, alpha), "1"},
    {"ratio_sigma_fat", offsetof(uhpc_bond_material, ratio_sigma_fat), "1"},
    {"ratio_tau_fat", offsetof(uhpc_bond_material, ratio_tau_fat), "1"},
    {"delta_n", offsetof(uhpc_bond_material, delta_n), "1"},
    {"delta_s", offsetof(uhpc_bond_material, delta_s), "1"},
    {"ratio_sigma_cfat", offsetof(uhpc_bond_material, ratio_sigma_cfat), "1", 1,
     UHPC_DEFAULT_RATIO_SIGMA_CFAT},
    {"delta_c", offsetof(uhpc_bond_material, delta_c), "1", 1, UHPC_DEFAULT_DELTA_C},
};
#define NA(a) (sizeof(a) / sizeof((a)[0]))

static int write_mat(hid_t g, const void *m, const mat_attr *t, size_t n, const char *file)
{
    char units[1024] = "";
    for (size_t i = 0; i < n; i++) {
        if (uhpc_h5_attr_double(g, t[i].name, *(const double *)((const char *)m + t[i].off), file))
            return -1;
        char one[64];
        snprintf(one, sizeof one, "%s%s=%s", i ? " " : "", t[i].name, t[i].unit);
        strncat(units, one, sizeof units - strlen(units) - 1);
    }
    return uhpc_h5_attr_string(g, "units", units, file);
}

static int read_mat(hid_t g, void *m, const mat_attr *t, size_t n, const char *file)
{
    for (size_t i = 0; i < n; i++) {
        double *v = (double *)((char *)m + t[i].off);
        if (t[i].optional && H5Aexists(g, t[i].name) <= 0) {
            *v = t[i].def;
            continue;
        }
        if (uhpc_h5_get_attr_double(g, t[i].name, v, file))
            return -1;
    }
    return 0;
}

int uhpc_scene_write(const uhpc_scene *s, const char *path)
{
    return uhpc_scene_write_ext(s, path, NULL, NULL);
}

int uhpc_scene_write_ext(const uhpc_scene *s, const char *path,
                         int (*extra)(int64_t file, void *ctx, const char *path), void *ctx)
{
    if (uhpc_scene_validate(s, path))
        return -1;
    uhpc_h5_quiet();
    uhpc_out o;
    if (uhpc_out_begin(&o, path))
        return -1;
    hid_t f = H5Fcreate(o.tmp_path, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    hid_t g = -1, m = -1, mg = -1;
    if (f < 0) {
        uhpc_error_set(UHPC_EIO, "%s: cannot create HDF5 file", path);
        goto fail;
    }
    if (uhpc_h5_attr_string(f, "format", "uhpc-scene", path) ||
        uhpc_h5_attr_int(f, "format_version", UHPC_SCENE_FORMAT_VERSION, path) ||
        uhpc_h5_attr_string(f, "units", "SI (m, Pa, kg/m^3, s)", path))
        goto fail;
    if ((g = uhpc_h5_group(f, "particles", path)) < 0)
        goto fail;
    if (uhpc_h5_write(g, "position", H5T_NATIVE_DOUBLE, s->np, 3, s->pos, path) ||
        uhpc_h5_write(g, "radius", H5T_NATIVE_DOUBLE, s->np, 0, s->radius, path) ||
        uhpc_h5_write(g, "phase", H5T_NATIVE_UINT8, s->np, 0, s->phase, path) ||
        uhpc_h5_write(g, "grain", H5T_NATIVE_INT32, s->np, 0, s->grain, path) ||
        uhpc_h5_write(g, "clinker_ratio", H5T_NATIVE_DOUBLE, s->np, 0, s->clinker, path) ||
        uhpc_h5_attr_string(g, "phase_names", "0=binder 1=aggregate", path))
        goto fail;
    H5Gclose(g);
    if ((g = uhpc_h5_group(f, "bonds", path)) < 0)
        goto fail;
    if (uhpc_h5_write(g, "i", H5T_NATIVE_INT32, s->nb, 0, s->bi, path) ||
        uhpc_h5_write(g, "j", H5T_NATIVE_INT32, s->nb, 0, s->bj, path) ||
        uhpc_h5_write(g, "type", H5T_NATIVE_UINT8, s->nb, 0, s->btype, path) ||
        uhpc_h5_write(g, "d_init", H5T_NATIVE_DOUBLE, s->nb, 0, s->d_init, path) ||
        uhpc_h5_write(g, "L_init", H5T_NATIVE_DOUBLE, s->nb, 0, s->L_init, path) ||
        uhpc_h5_write(g, "delta_n", H5T_NATIVE_DOUBLE, s->nb, 0, s->delta_n, path) ||
        uhpc_h5_write(g, "delta_s", H5T_NATIVE_DOUBLE, s->nb, 0, s->delta_s, path) ||
        uhpc_h5_attr_string(g, "type_names", "0=binder 1=itz 2=aggregate", path))
        goto fail;
    H5Gclose(g);
    if ((g = uhpc_h5_group(f, "specimen", path)) < 0)
        goto fail;
    if (uhpc_h5_attr_string(g, "shape", s->shape == UHPC_SPECIMEN_CYLINDER ? "cylinder" : "prism",
                            path) ||
        uhpc_h5_write(g, "dims", H5T_NATIVE_DOUBLE, 3, 0, s->dims, path) ||
        uhpc_h5_attr_double(g, "z_bottom", s->z_bottom, path) ||
        uhpc_h5_attr_double(g, "z_top", s->z_top, path) ||
        uhpc_h5_attr_double(g, "dt", s->dt, path))
        goto fail;
    H5Gclose(g);
    g = -1;
    if ((m = uhpc_h5_group(f, "materials", path)) < 0)
        goto fail;
    for (int p = 0; p < UHPC_NPHASES; p++) {
        char name[64];
        snprintf(name, sizeof name, "particle_%s", uhpc_phase_names[p]);
        if ((mg = uhpc_h5_group(m, name, path)) < 0 ||
            write_mat(mg, &s->pmat[p], pmat_attrs, NA(pmat_attrs), path))
            goto fail;
        H5Gclose(mg);
        mg = -1;
    }
    for (int b = 0; b < UHPC_NBONDTYPES; b++) {
        char name[64];
        snprintf(name, sizeof name, "bond_%s", uhpc_bond_type_names[b]);
        if ((mg = uhpc_h5_group(m, name, path)) < 0 ||
            write_mat(mg, &s->bmat[b], bmat_attrs, NA(bmat_attrs), path) ||
            uhpc_h5_attr_string(mg, "law", s->bmat[b].law, path))
            goto fail;
        H5Gclose(mg);
        mg = -1;
    }
    H5Gclose(m);
    m = -1;
    if ((g = uhpc_h5_group(f, "provenance", path)) < 0)
        goto fail;
    if (uhpc_h5_attr_string(g, "command_line", s->command_line, path) ||
        uhpc_h5_attr_int(g, "seed", (long long)s->seed, path) ||
        uhpc_h5_attr_string(g, "inputs_sha256", s->inputs_sha256, path) ||
        uhpc_h5_attr_string(g, "uhpc_version", s->created_by[0] ? s->created_by : uhpc_version(),
                            path))
        goto fail;
    H5Gclose(g);
    g = -1;
    if (extra && extra((int64_t)f, ctx, path))
        goto fail;
    if (H5Fclose(f) < 0) {
        f = -1;
        uhpc_error_set(UHPC_EIO, "%s: cannot close HDF5 file", path);
        goto fail;
    }
    return uhpc_out_commit(&o);
fail:
    if (mg >= 0)
        H5Gclose(mg);
    if (m >= 0)
        H5Gclose(m);
    if (g >= 0)
        H5Gclose(g);
    if (f >= 0)
        H5Fclose(f);
    uhpc_out_abort(&o);
    return -1;
}

int uhpc_scene_read(uhpc_scene *s, const char *path)
{
    memset(s, 0, sizeof *s);
    if (!uhpc_file_exists(path))
        return uhpc_error_set(UHPC_ENOTFOUND, "%s: no such file", path);
    uhpc_h5_quiet();
    if (H5Fis_hdf5(path) <= 0)
        return uhpc_error_set(UHPC_EFORMAT, "%s: not an HDF5 file", path);
    hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT), g = -1, m = -1;
    if (f < 0)
        return uhpc_error_set(UHPC_EFORMAT, "%s: cannot open HDF5 file", path);
    char fmt[64] = "";
    long long ver = 0;
    if (uhpc_h5_get_attr_string(f, "format", fmt, sizeof fmt, path) ||
        uhpc_h5_get_attr_int(f, "format_version", &ver, path))
        goto fail;
    if (strcmp(fmt, "uhpc-scene") != 0 || ver != UHPC_SCENE_FORMAT_VERSION) {
        uhpc_error_set(UHPC_EFORMAT, "%s: format \"%s\" version %lld, expected uhpc-scene version %d",
                       path, fmt, ver, UHPC_SCENE_FORMAT_VERSION);
        goto fail;
    }
    long long np = uhpc_h5_rows(f, "particles/radius", path);
    long long nb = uhpc_h5_rows(f, "bonds/i", path);
    if (np < 0 || nb < 0)
        goto fail;
    if (uhpc_scene_alloc(s, (size_t)np, (size_t)nb))
        goto fail;
    if (uhpc_h5_read(f, "particles/position", H5T_NATIVE_DOUBLE, np, 3, s->pos, path) ||
        uhpc_h5_read(f, "particles/radius", H5T_NATIVE_DOUBLE, np, 0, s->radius, path) ||
        uhpc_h5_read(f, "particles/phase", H5T_NATIVE_UINT8, np, 0, s->phase, path) ||
        uhpc_h5_read(f, "particles/grain", H5T_NATIVE_INT32, np, 0, s->grain, path) ||
        uhpc_h5_read(f, "particles/clinker_ratio", H5T_NATIVE_DOUBLE, np, 0, s->clinker, path) ||
        uhpc_h5_read(f, "bonds/i", H5T_NATIVE_INT32, nb, 0, s->bi, path) ||
        uhpc_h5_read(f, "bonds/j", H5T_NATIVE_INT32, nb, 0, s->bj, path) ||
        uhpc_h5_read(f, "bonds/type", H5T_NATIVE_UINT8, nb, 0, s->btype, path) ||
        uhpc_h5_read(f, "bonds/d_init", H5T_NATIVE_DOUBLE, nb, 0, s->d_init, path) ||
        uhpc_h5_read(f, "bonds/L_init", H5T_NATIVE_DOUBLE, nb, 0, s->L_init, path) ||
        uhpc_h5_read(f, "bonds/delta_n", H5T_NATIVE_DOUBLE, nb, 0, s->delta_n, path) ||
        uhpc_h5_read(f, "bonds/delta_s", H5T_NATIVE_DOUBLE, nb, 0, s->delta_s, path) ||
        uhpc_h5_read(f, "specimen/dims", H5T_NATIVE_DOUBLE, 3, 0, s->dims, path))
        goto fail;
    if ((g = H5Gopen2(f, "specimen", H5P_DEFAULT)) < 0) {
        uhpc_error_set(UHPC_EFORMAT, "%s: missing group /specimen", path);
        goto fail;
    }
    char shape[32];
    if (uhpc_h5_get_attr_string(g, "shape", shape, sizeof shape, path) ||
        uhpc_h5_get_attr_double(g, "z_bottom", &s->z_bottom, path) ||
        uhpc_h5_get_attr_double(g, "z_top", &s->z_top, path) ||
        uhpc_h5_get_attr_double(g, "dt", &s->dt, path))
        goto fail;
    if (strcmp(shape, "cylinder") == 0)
        s->shape = UHPC_SPECIMEN_CYLINDER;
    else if (strcmp(shape, "prism") == 0)
        s->shape = UHPC_SPECIMEN_PRISM;
    else {
        uhpc_error_set(UHPC_EFORMAT, "%s: /specimen shape \"%s\", expected cylinder or prism",
                       path, shape);
        goto fail;
    }
    H5Gclose(g);
    g = -1;
    for (int p = 0; p < UHPC_NPHASES; p++) {
        char name[64];
        snprintf(name, sizeof name, "materials/particle_%s", uhpc_phase_names[p]);
        if ((m = H5Gopen2(f, name, H5P_DEFAULT)) < 0) {
            uhpc_error_set(UHPC_EFORMAT, "%s: missing group /%s", path, name);
            goto fail;
        }
        if (read_mat(m, &s->pmat[p], pmat_attrs, NA(pmat_attrs), path))
            goto fail;
        H5Gclose(m);
        m = -1;
    }
    for (int b = 0; b < UHPC_NBONDTYPES; b++) {
        char name[64];
        snprintf(name, sizeof name, "materials/bond_%s", uhpc_bond_type_names[b]);
        if ((m = H5Gopen2(f, name, H5P_DEFAULT)) < 0) {
            uhpc_error_set(UHPC_EFORMAT, "%s: missing group /%s", path, name);
            goto fail;
        }
        if (read_mat(m, &s->bmat[b], bmat_attrs, NA(bmat_attrs), path) ||
            uhpc_h5_get_attr_string(m, "law", s->bmat[b].law, sizeof s->bmat[b].law, path))
            goto fail;
        H5Gclose(m);
        m = -1;
    }
    if ((g = H5Gopen2(f, "provenance", H5P_DEFAULT)) >= 0) {
        long long seed = 0;
        uhpc_h5_get_attr_string(g, "command_line", s->command_line, sizeof s->command_line, path);
        uhpc_h5_get_attr_int(g, "seed", &seed, path);
        uhpc_h5_get_attr_string(g, "inputs_sha256", s->inputs_sha256, sizeof s->inputs_sha256,
                                path);
        uhpc_h5_get_attr_string(g, "uhpc_version", s->created_by, sizeof s->created_by, path);
        s->seed = (uint64_t)seed;
        H5Gclose(g);
        g = -1;
        uhpc_error_clear(); /* provenance is informative; a missing field is not an error */
    }
    H5Fclose(f);
    return uhpc_scene_validate(s, path);
fail:
    if (m >= 0)
        H5Gclose(m);
    if (g >= 0)
        H5Gclose(g);
    H5Fclose(f);
    uhpc_scene_free(s);
    return -1;
}

int uhpc_scene_write_xdmf(const uhpc_scene *s, const char *h5path, const char *xdmf_path)
{
    /* XDMF points at datasets in the HDF5 file by name relative to the .xmf location */
    const char *base = strrchr(h5path, '/');
    base = base ? base + 1 : h5path;
    char buf[4096];
    int n = snprintf(
        buf, sizeof buf,
        "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n <Domain>\n  <Grid Name=\"particles\" "
        "GridType=\"Uniform\">\n   <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"%zu\"/>\n"
        "   <Geometry GeometryType=\"XYZ\">\n    <DataItem Dimensions=\"%zu 3\" NumberType=\"Float\" "
        "Precision=\"8\" Format=\"HDF\">%s:/particles/position</DataItem>\n   </Geometry>\n"
        "   <Attribute Name=\"radius\" AttributeType=\"Scalar\" Center=\"Node\">\n    <DataItem "
        "Dimensions=\"%zu\" NumberType=\"Float\" Precision=\"8\" "
        "Format=\"HDF\">%s:/particles/radius</DataItem>\n   </Attribute>\n"
        "   <Attribute Name=\"phase\" AttributeType=\"Scalar\" Center=\"Node\">\n    <DataItem "
        "Dimensions=\"%zu\" NumberType=\"UChar\" Precision=\"1\" "
        "Format=\"HDF\">%s:/particles/phase</DataItem>\n   </Attribute>\n"
        "   <Attribute Name=\"grain\" AttributeType=\"Scalar\" Center=\"Node\">\n    <DataItem "
        "Dimensions=\"%zu\" NumberType=\"Int\" Precision=\"4\" "
        "Format=\"HDF\">%s:/particles/grain</DataItem>\n   </Attribute>\n"
        "  </Grid>\n </Domain>\n</Xdmf>\n",
        s->np, s->np, base, s->np, base, s->np, base, s->np, base);
    return uhpc_write_file_atomic(xdmf_path, buf, (size_t)n);
}
