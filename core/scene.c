/* Scene (specimen) HDF5 reader/writer; layout in docs/formats.md. */
#include "uhpc/scene.h"
#include "uhpc/core.h"
#include "uhpc/h5util.h"
#include "uhpc/xdmf.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>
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

/* fill = 0: every array is written right after (the reader), so it is neither zeroed nor
 * preset; untouched pages then cost nothing until the reader's first write */
static int scene_alloc(uhpc_scene *s, size_t np, size_t nb, int fill)
{
    memset(s, 0, sizeof *s);
    s->np = np;
    s->nb = nb;
    if (fill) {
        s->pos = uhpc_calloc(3 * np, sizeof(double), "particle positions");
        s->radius = uhpc_calloc(np, sizeof(double), "particle radii");
        s->phase = uhpc_calloc(np, 1, "particle phases");
    } else {
        s->pos = uhpc_malloc(3 * np * sizeof(double), "particle positions");
        s->radius = uhpc_malloc(np * sizeof(double), "particle radii");
        s->phase = uhpc_malloc(np, "particle phases");
    }
    s->grain = uhpc_malloc((np ? np : 1) * sizeof(int32_t), "particle grains");
    s->clinker = uhpc_malloc((np ? np : 1) * sizeof(double), "particle clinker ratios");
    if (!s->pos || !s->radius || !s->phase || !s->grain || !s->clinker)
        goto fail;
    if (fill)
        for (size_t i = 0; i < np; i++) {
            s->grain[i] = -1;
            s->clinker[i] = NAN;
        }
    if (fill) {
        if (uhpc_scene_resize_bonds(s, nb))
            goto fail;
    } else {
        size_t n = nb ? nb : 1;
        s->bi = uhpc_malloc(n * sizeof(int32_t), "bonds");
        s->bj = uhpc_malloc(n * sizeof(int32_t), "bonds");
        s->btype = uhpc_malloc(n, "bonds");
        s->d_init = uhpc_malloc(n * sizeof(double), "bonds");
        s->L_init = uhpc_malloc(n * sizeof(double), "bonds");
        s->delta_n = uhpc_malloc(n * sizeof(double), "bonds");
        s->delta_s = uhpc_malloc(n * sizeof(double), "bonds");
        if (!s->bi || !s->bj || !s->btype || !s->d_init || !s->L_init || !s->delta_n || !s->delta_s)
            goto fail;
    }
    uhpc_scene_default_materials(s);
    snprintf(s->created_by, sizeof s->created_by, "uhpc %s (%s)", uhpc_version(),
             uhpc_git_revision());
    snprintf(s->inputs_sha256, sizeof s->inputs_sha256, "{}");
    return 0;
fail:
    uhpc_scene_free(s);
    return -1;
}

int uhpc_scene_alloc(uhpc_scene *s, size_t np, size_t nb)
{
    return scene_alloc(s, np, nb, 1);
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

/* ---- validation: one table of per-element ranges, documented in docs/formats.md ---- */
typedef struct {
    const char *name; /* dataset path */
    size_t off;       /* offsetof the array pointer in uhpc_scene */
    int per_bond;     /* 0: np elements, 1: nb elements */
    int width;        /* values per element */
    double lo, hi;    /* allowed closed range */
    int lo_open;      /* 1: value must be > lo */
    int nan_ok;       /* 1: NaN means "unknown" and is allowed */
    const char *unit;
} scene_range;

/* Positions and sizes are bounded so that the solver's cell-list casts (position / cell size
 * to an integer) stay defined: a specimen of at most 1 km with particles of at least 1 nm. */
static const scene_range scene_ranges[] = {
    {"/particles/position", offsetof(uhpc_scene, pos), 0, 3, -1e3, 1e3, 0, 0, "m"},
    {"/particles/radius", offsetof(uhpc_scene, radius), 0, 1, 1e-9, 1.0, 0, 0, "m"},
    {"/particles/clinker_ratio", offsetof(uhpc_scene, clinker), 0, 1, 0.0, 1.0, 0, 1, ""},
    {"/bonds/d_init", offsetof(uhpc_scene, d_init), 1, 1, 0.0, 2.0, 1, 0, "m"},
    {"/bonds/L_init", offsetof(uhpc_scene, L_init), 1, 1, 0.0, 2e3, 1, 0, "m"},
    {"/bonds/delta_n", offsetof(uhpc_scene, delta_n), 1, 1, 0.0, 1e3, 0, 0, ""},
    {"/bonds/delta_s", offsetof(uhpc_scene, delta_s), 1, 1, 0.0, 1e3, 0, 0, ""},
};

static int range_bad(double v, double lo, double hi, int lo_open, int nan_ok)
{
    if (isnan(v))
        return !nan_ok;
    return v > hi || (lo_open ? !(v > lo) : v < lo);
}

static int cmp_i32(const void *a, const void *b)
{
    const int32_t x = *(const int32_t *)a, y = *(const int32_t *)b;
    return x < y ? -1 : x > y;
}

/* The checks below scan millions of elements: each loop finds the first offending index (a
 * min-reduction, so the message names the same element whatever the thread count) and the
 * message is then built from that element alone. */
static size_t first_range_bad(const double *v, size_t n, const scene_range *r)
{
    size_t first = SIZE_MAX;
#pragma omp parallel for schedule(static) reduction(min : first)
    for (size_t i = 0; i < n; i++)
        if (range_bad(v[i], r->lo, r->hi, r->lo_open, r->nan_ok) && i < first)
            first = i;
    return first;
}

/* Two bonds joining the same pair: the bonds are bucketed by their first particle (a counting
 * sort, O(nb)); within a bucket a per-particle stamp finds a repeated second particle. Reports
 * the smallest repeated pair (i, j). Needs the indices checked already (0 <= bi < bj < np). */
static int duplicate_bonds(const uhpc_scene *s, const char *what)
{
    size_t np = s->np, nb = s->nb;
    int32_t *off = uhpc_calloc(np + 1, sizeof(int32_t), "the duplicate-bond check");
    int32_t *col = uhpc_malloc(nb * sizeof(int32_t), "the duplicate-bond check");
    int32_t *mark = uhpc_malloc(np * sizeof(int32_t), "the duplicate-bond check");
    int rc = -1;
    if (!off || !col || !mark)
        goto done;
    for (size_t b = 0; b < nb; b++)
        off[s->bi[b] + 1]++;
    for (size_t i = 0; i < np; i++)
        off[i + 1] += off[i];
    for (size_t b = 0; b < nb; b++) /* off[i] runs to the end of bucket i ... */
        col[off[s->bi[b]]++] = s->bj[b];
    for (size_t i = np; i > 0; i--) /* ... and back to its start */
        off[i] = off[i - 1];
    off[0] = 0;
    for (size_t j = 0; j < np; j++)
        mark[j] = -1;
    for (size_t i = 0; i < np; i++) {
        int dup = 0;
        for (int32_t q = off[i]; q < off[i + 1]; q++) {
            dup |= mark[col[q]] == (int32_t)i;
            mark[col[q]] = (int32_t)i;
        }
        if (dup) {
            int32_t *c = col + off[i];
            size_t n = (size_t)(off[i + 1] - off[i]);
            qsort(c, n, sizeof *c, cmp_i32);
            for (size_t q = 1; q < n; q++)
                if (c[q] == c[q - 1]) {
                    uhpc_error_set(UHPC_EFORMAT, "%s: particles %zu and %d are bonded twice", what,
                                   i, c[q]);
                    goto done;
                }
        }
    }
    rc = 0;
done:
    free(off);
    free(col);
    free(mark);
    return rc;
}

int uhpc_scene_validate(const uhpc_scene *s, const char *what)
{
    if (s->np == 0)
        return uhpc_error_set(UHPC_EFORMAT, "%s: the scene has no particles", what);
    if (s->np > INT32_MAX || s->nb > INT32_MAX)
        return uhpc_error_set(UHPC_EFORMAT, "%s: %zu particles and %zu bonds, at most %d each",
                              what, s->np, s->nb, INT32_MAX);
    for (size_t t = 0; t < sizeof scene_ranges / sizeof scene_ranges[0]; t++) {
        const scene_range *r = &scene_ranges[t];
        const double *v = *(double *const *)((const char *)s + r->off);
        size_t n = (r->per_bond ? s->nb : s->np) * (size_t)r->width;
        size_t i = first_range_bad(v, n, r);
        if (i != SIZE_MAX)
            return uhpc_error_set(
                UHPC_EFORMAT, "%s: %s[%zu] = %g is out of range: expected %s%g .. %g%s%s%s", what,
                r->name, i / (size_t)r->width, v[i], r->lo_open ? "> " : "", r->lo, r->hi,
                *r->unit ? " " : "", r->unit, r->nan_ok ? " or NaN" : "");
    }
    size_t first = SIZE_MAX;
#pragma omp parallel for schedule(static) reduction(min : first)
    for (size_t i = 0; i < s->np; i++)
        if ((s->phase[i] >= UHPC_NPHASES || s->grain[i] < -1) && i < first)
            first = i;
    if (first != SIZE_MAX) {
        size_t i = first;
        if (s->phase[i] >= UHPC_NPHASES)
            return uhpc_error_set(UHPC_EFORMAT, "%s: particle %zu has phase %d, expected 0..%d",
                                  what, i, s->phase[i], UHPC_NPHASES - 1);
        return uhpc_error_set(UHPC_EFORMAT, "%s: particle %zu has grain %d, expected >= -1", what,
                              i, s->grain[i]);
    }
    const long long np = (long long)s->np;
#pragma omp parallel for schedule(static) reduction(min : first)
    for (size_t b = 0; b < s->nb; b++)
        if ((s->bi[b] < 0 || s->bj[b] < 0 || s->bi[b] >= np || s->bj[b] >= np ||
             s->bi[b] >= s->bj[b] || s->btype[b] >= UHPC_NBONDTYPES) &&
            b < first)
            first = b;
    if (first != SIZE_MAX) {
        size_t b = first;
        if (s->bi[b] < 0 || s->bj[b] < 0 || s->bi[b] >= np || s->bj[b] >= np ||
            s->bi[b] >= s->bj[b])
            return uhpc_error_set(UHPC_EFORMAT,
                                  "%s: bond %zu joins particles %d and %d, expected indices "
                                  "i < j in 0..%zu",
                                  what, b, s->bi[b], s->bj[b], s->np - 1);
        return uhpc_error_set(UHPC_EFORMAT, "%s: bond %zu has type %d, expected 0..%d", what, b,
                              s->btype[b], UHPC_NBONDTYPES - 1);
    }
    if (s->nb > 1 && duplicate_bonds(s, what))
        return -1;
    if (s->shape != UHPC_SPECIMEN_CYLINDER && s->shape != UHPC_SPECIMEN_PRISM)
        return uhpc_error_set(UHPC_EFORMAT, "%s: specimen shape %d, expected cylinder or prism",
                              what, s->shape);
    int nd = s->shape == UHPC_SPECIMEN_CYLINDER ? 2 : 3;
    for (int k = 0; k < nd; k++)
        if (range_bad(s->dims[k], 0.0, 1e3, 1, 0))
            return uhpc_error_set(UHPC_EFORMAT,
                                  "%s: /specimen/dims[%d] = %g is out of range: expected > 0 .. "
                                  "1000 m",
                                  what, k, s->dims[k]);
    if (!isfinite(s->z_bottom) || !isfinite(s->z_top) || fabs(s->z_bottom) > 1e3 ||
        fabs(s->z_top) > 1e3)
        return uhpc_error_set(
            UHPC_EFORMAT, "%s: platens z_bottom = %g, z_top = %g, expected finite, |z| <= 1000 m",
            what, s->z_bottom, s->z_top);
    if (!(s->z_top > s->z_bottom))
        return uhpc_error_set(UHPC_EFORMAT, "%s: top platen z=%g is not above bottom platen z=%g",
                              what, s->z_top, s->z_bottom);
    if (range_bad(s->dt, 0.0, 1.0, 0, 0) || (s->dt > 0 && s->dt < 1e-15))
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: /specimen dt = %g s, expected 0 (estimate) or 1e-15 .. 1 s",
                              what, s->dt);
    for (int p = 0; p < UHPC_NPHASES; p++) {
        const uhpc_particle_material *m = &s->pmat[p];
        const double v[6] = {m->E, m->nu, m->density, m->kn, m->ks, m->mu_sl};
        static const char *nm[6] = {"E", "nu", "density", "kn", "ks", "mu_sl"};
        for (int k = 0; k < 6; k++)
            if (!isfinite(v[k]) || v[k] < 0 || (k == 1 && v[k] >= 0.5) ||
                (k != 1 && k != 5 && v[k] == 0))
                return uhpc_error_set(UHPC_EFORMAT,
                                      "%s: /materials/particle_%s %s = %g, expected finite and %s",
                                      what, uhpc_phase_names[p], nm[k], v[k],
                                      k == 1   ? "0 .. < 0.5"
                                      : k == 5 ? ">= 0"
                                               : "> 0");
    }
    for (int b = 0; b < UHPC_NBONDTYPES; b++) {
        const uhpc_bond_material *m = &s->bmat[b];
        const double v[12] = {m->E_b,         m->nu_b,    m->sigma_max,        m->tau_max,
                              m->sigma_yield, m->alpha,   m->ratio_sigma_fat,  m->ratio_tau_fat,
                              m->delta_n,     m->delta_s, m->ratio_sigma_cfat, m->delta_c};
        static const char *nm[12] = {"E_b",         "nu_b",    "sigma_max",        "tau_max",
                                     "sigma_yield", "alpha",   "ratio_sigma_fat",  "ratio_tau_fat",
                                     "delta_n",     "delta_s", "ratio_sigma_cfat", "delta_c"};
        for (int k = 0; k < 12; k++) {
            /* strengths may be inf (unbreakable); everything else finite */
            int inf_ok = k >= 2 && k <= 4;
            if (isnan(v[k]) || v[k] < 0 || (!inf_ok && isinf(v[k])) || (k == 0 && v[k] == 0))
                return uhpc_error_set(UHPC_EFORMAT, "%s: /materials/bond_%s %s = %g, expected %s",
                                      what, uhpc_bond_type_names[b], nm[k], v[k],
                                      k == 0   ? "finite and > 0"
                                      : inf_ok ? ">= 0 or inf"
                                               : "finite and >= 0");
        }
    }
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
    hid_t f = uhpc_h5_create(o.tmp_path);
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
    /* cells of the XDMF view (include/uhpc/xdmf.h): particles, then bonds */
    if ((g = uhpc_h5_group(f, "xdmf", path)) < 0)
        goto fail;
    if (uhpc_xdmf_write_topology(g, "topology", s->np, s->nb, s->bi, s->bj, path) ||
        uhpc_xdmf_write_cells_u8(g, "bond_type", s->np, s->nb, s->btype, path) ||
        uhpc_xdmf_write_cells_f64(g, "bond_d_init", s->np, s->nb, s->d_init, path))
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
    if (uhpc_scene_read_unchecked(s, path))
        return -1;
    if (uhpc_scene_validate(s, path)) {
        uhpc_scene_free(s);
        return -1;
    }
    return 0;
}

int uhpc_scene_read_unchecked(uhpc_scene *s, const char *path)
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
        uhpc_error_set(UHPC_EFORMAT,
                       "%s: format \"%s\" version %lld, expected uhpc-scene version %d", path, fmt,
                       ver, UHPC_SCENE_FORMAT_VERSION);
        goto fail;
    }
    long long np = uhpc_h5_rows(f, "particles/radius", H5T_NATIVE_DOUBLE, 0, path);
    long long nb = uhpc_h5_rows(f, "bonds/i", H5T_NATIVE_INT32, 0, path);
    if (np < 0 || nb < 0)
        goto fail;
    if (scene_alloc(s, (size_t)np, (size_t)nb, 0))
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
        uhpc_error_set(UHPC_EFORMAT, "%s: /specimen shape \"%s\", expected cylinder or prism", path,
                       shape);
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
    /* provenance is informative: a missing attribute is allowed, a malformed one is not */
    if (H5Lexists(f, "provenance", H5P_DEFAULT) > 0 &&
        (g = H5Gopen2(f, "provenance", H5P_DEFAULT)) >= 0) {
        long long seed = 0;
        if ((H5Aexists(g, "command_line") > 0 &&
             uhpc_h5_get_attr_string(g, "command_line", s->command_line, sizeof s->command_line,
                                     path)) ||
            (H5Aexists(g, "seed") > 0 && uhpc_h5_get_attr_int(g, "seed", &seed, path)) ||
            (H5Aexists(g, "inputs_sha256") > 0 &&
             uhpc_h5_get_attr_string(g, "inputs_sha256", s->inputs_sha256, sizeof s->inputs_sha256,
                                     path)) ||
            (H5Aexists(g, "uhpc_version") > 0 &&
             uhpc_h5_get_attr_string(g, "uhpc_version", s->created_by, sizeof s->created_by, path)))
            goto fail;
        s->seed = (uint64_t)seed;
        H5Gclose(g);
        g = -1;
    }
    H5Fclose(f);
    return 0;
fail:
    if (m >= 0)
        H5Gclose(m);
    if (g >= 0)
        H5Gclose(g);
    if (f >= 0)
        H5Fclose(f);
    uhpc_scene_free(s);
    return -1;
}

int uhpc_scene_write_xdmf(const uhpc_scene *s, const char *h5path, const char *xdmf_path)
{
    char ref[4200], np[32], np3[40], nc[32];
    if (uhpc_xdmf_h5_ref(ref, sizeof ref, h5path, xdmf_path))
        return -1;
    snprintf(np, sizeof np, "%zu", s->np);
    snprintf(np3, sizeof np3, "%zu 3", s->np);
    snprintf(nc, sizeof nc, "%zu", s->np + s->nb);
    uhpc_strbuf b = {0};
    uhpc_sb_printf(&b,
                   "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n <Domain>\n"
                   "  <Grid Name=\"scene\" GridType=\"Uniform\">\n"
                   "   <Topology TopologyType=\"Polyline\" NodesPerElement=\"2\" "
                   "NumberOfElements=\"%s\">\n"
                   "    <DataItem Dimensions=\"%s 2\" NumberType=\"Int\" Precision=\"4\" "
                   "Format=\"HDF\">%s:/xdmf/topology</DataItem>\n   </Topology>\n"
                   "   <Geometry GeometryType=\"XYZ\">\n"
                   "    <DataItem Dimensions=\"%s\" NumberType=\"Float\" Precision=\"8\" "
                   "Format=\"HDF\">%s:/particles/position</DataItem>\n   </Geometry>\n",
                   nc, nc, ref, np3, ref);
    const char *I = "   ";
    uhpc_xdmf_attr(&b, I, "radius", "Scalar", "Node", np, "Float 8", ref, "/particles/radius");
    uhpc_xdmf_attr(&b, I, "phase", "Scalar", "Node", np, "UChar 1", ref, "/particles/phase");
    uhpc_xdmf_attr(&b, I, "grain", "Scalar", "Node", np, "Int 4", ref, "/particles/grain");
    uhpc_xdmf_attr(&b, I, "clinker_ratio", "Scalar", "Node", np, "Float 8", ref,
                   "/particles/clinker_ratio");
    uhpc_xdmf_attr(&b, I, "bond_type", "Scalar", "Cell", nc, "Int 4", ref, "/xdmf/bond_type");
    uhpc_xdmf_attr(&b, I, "bond_d_init", "Scalar", "Cell", nc, "Float 8", ref, "/xdmf/bond_d_init");
    uhpc_sb_printf(&b, "  </Grid>\n </Domain>\n</Xdmf>\n");
    int rc = b.oom ? uhpc_error_set(UHPC_ENOMEM, "%s: out of memory", xdmf_path)
                   : uhpc_write_file_atomic(xdmf_path, b.s, b.n);
    uhpc_sb_free(&b);
    return rc;
}
