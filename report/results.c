/* results.h5 reader: exactly the layout of docs/formats.md (results) (format "uhpc-results", v1).
 */
#include "uhpc/core.h"
#include "uhpc/h5util.h"
#include "uhpc/report.h"

#include <gsl/gsl_statistics_double.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static int need_group(hid_t f, const char *g, const char *path)
{
    if (H5Lexists(f, g, H5P_DEFAULT) <= 0)
        return uhpc_error_set(UHPC_EFORMAT, "%s: missing group %s", path, g);
    return 0;
}

/* read a rank-1 dataset of length n (n == (size_t)-1: learn it) into a new array */
static int read1(hid_t f, const char *name, hid_t type, size_t esz, size_t *n, void **out,
                 const char *path)
{
    long long rows = uhpc_h5_rows(f, name, type, 0, path);
    if (rows < 0)
        return -1;
    if (*n != (size_t)-1 && (size_t)rows != *n)
        return uhpc_error_set(UHPC_EFORMAT, "%s: dataset %s has %lld rows, expected %zu", path,
                              name, rows, *n);
    *n = (size_t)rows;
    *out = calloc(rows ? (size_t)rows : 1, esz);
    if (!*out)
        return uhpc_error_set(UHPC_ENOMEM, "%s: out of memory reading %s", path, name);
    return uhpc_h5_read(f, name, type, (size_t)rows, 0, *out, path);
}

/* an optional per-cycle double series: NaN-filled when the file predates it */
static int read_opt(hid_t f, const char *name, size_t n, double **out, const char *path)
{
    if (H5Lexists(f, name, H5P_DEFAULT) > 0) {
        size_t m = n;
        return read1(f, name, H5T_NATIVE_DOUBLE, 8, &m, (void **)out, path);
    }
    *out = malloc((n ? n : 1) * sizeof **out);
    if (!*out)
        return uhpc_error_set(UHPC_ENOMEM, "%s: out of memory reading %s", path, name);
    for (size_t i = 0; i < n; i++)
        (*out)[i] = NAN;
    return 0;
}

static int attr_long(hid_t loc, const char *grp, const char *name, long *v, const char *path)
{
    long long x;
    if (H5Aexists(loc, name) <= 0)
        return uhpc_error_set(UHPC_EFORMAT, "%s: missing attribute %s/%s", path, grp, name);
    if (uhpc_h5_get_attr_int(loc, name, &x, path))
        return -1;
    *v = (long)x;
    return 0;
}

static int attr_dbl(hid_t loc, const char *grp, const char *name, double *v, const char *path)
{
    if (H5Aexists(loc, name) <= 0)
        return uhpc_error_set(UHPC_EFORMAT, "%s: missing attribute %s/%s", path, grp, name);
    return uhpc_h5_get_attr_double(loc, name, v, path);
}

void uhpc_results_free(uhpc_results *r)
{
    free(r->time_s);
    free(r->strain);
    free(r->stress_pa);
    free(r->ts_cycle);
    free(r->cycle);
    free(r->strain_max);
    free(r->strain_min);
    free(r->stress_max_pa);
    free(r->stress_min_pa);
    free(r->secant_pa);
    for (int k = 0; k < 3; k++)
        free(r->broken[k]);
    free(r->keee_pk);
    free(r->imb_pk);
    free(r->keee_max);
    free(r->imb_max);
    free(r->snap);
    memset(r, 0, sizeof *r);
}

static int cmp_snap(const void *a, const void *b)
{
    const uhpc_snapshot_info *x = a, *y = b;
    return (x->cycle > y->cycle) - (x->cycle < y->cycle);
}

/* ranges of the results fields the report code counts, indexes or divides with
 * (docs/formats.md, results validation) */
static int results_validate(const uhpc_results *r, const char *path)
{
    if (r->n_particles < 1 || r->n_bonds[0] < 0 || r->n_bonds[1] < 0 || r->n_bonds[2] < 0)
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: /summary counts n_particles = %ld, n_bonds = %ld, %ld, %ld, "
                              "expected >= 1 particle and >= 0 bonds",
                              path, r->n_particles, r->n_bonds[0], r->n_bonds[1], r->n_bonds[2]);
    int fatigue = !strcmp(r->protocol, "fatigue");
    if (fatigue && (r->failed < 0 || r->failed > 1 || r->cycles_to_failure < -1 ||
                    r->max_cycles < 0 || r->cycles_to_failure > r->max_cycles))
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: /summary failed = %ld, cycles_to_failure = %ld, max_cycles = "
                              "%ld, expected 0 or 1, -1 .. max_cycles, >= 0",
                              path, r->failed, r->cycles_to_failure, r->max_cycles);
    for (size_t i = 0; i < r->T; i++)
        if (r->ts_cycle[i] < 0 || !isfinite(r->time_s[i]))
            return uhpc_error_set(UHPC_EFORMAT,
                                  "%s: /timeseries row %zu has cycle %d and time %g, expected a "
                                  "cycle >= 0 and a finite time",
                                  path, i, r->ts_cycle[i], r->time_s[i]);
    for (size_t i = 0; i < r->C; i++)
        if (r->cycle[i] < 1 || r->broken[0][i] < 0 || r->broken[1][i] < 0 || r->broken[2][i] < 0)
            return uhpc_error_set(UHPC_EFORMAT,
                                  "%s: /cycles row %zu has cycle %d, expected >= 1 and broken "
                                  "counts >= 0",
                                  path, i, r->cycle[i]);
    for (size_t k = 0; k < r->nsnap; k++)
        if (r->snap[k].cycle < 0)
            return uhpc_error_set(UHPC_EFORMAT, "%s: /snapshots/%s cycle %ld, expected >= 0", path,
                                  r->snap[k].name, r->snap[k].cycle);
    return 0;
}

int uhpc_results_read(const char *path, uhpc_results *r)
{
    memset(r, 0, sizeof *r);
    snprintf(r->path, sizeof r->path, "%s", path);
    r->delta = NAN;
    if (!uhpc_file_exists(path))
        return uhpc_error_set(UHPC_ENOTFOUND, "%s: no such file", path);
    uhpc_h5_quiet();
    hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0)
        return uhpc_error_set(UHPC_EFORMAT, "%s: not an HDF5 file", path);
    hid_t g = -1;
    char fmt[64] = "";
    long ver = 0;
    if (H5Aexists(f, "format") <= 0) {
        uhpc_error_set(UHPC_EFORMAT, "%s: missing root attribute format (expected uhpc-results)",
                       path);
        goto fail;
    }
    if (uhpc_h5_get_attr_string(f, "format", fmt, sizeof fmt, path))
        goto fail;
    if (strcmp(fmt, "uhpc-results")) {
        uhpc_error_set(UHPC_EFORMAT, "%s: root attribute format is \"%s\", expected uhpc-results",
                       path, fmt);
        goto fail;
    }
    if (attr_long(f, "", "format_version", &ver, path))
        goto fail;
    if (ver != 1) {
        uhpc_error_set(UHPC_EFORMAT, "%s: format_version %ld, this uhpc reads version 1", path,
                       ver);
        goto fail;
    }
    if (H5Aexists(f, "protocol") <= 0) {
        uhpc_error_set(UHPC_EFORMAT, "%s: missing root attribute protocol", path);
        goto fail;
    }
    if (uhpc_h5_get_attr_string(f, "protocol", r->protocol, sizeof r->protocol, path))
        goto fail;
    int fatigue = !strcmp(r->protocol, "fatigue");
    if (!fatigue && strcmp(r->protocol, "static")) {
        uhpc_error_set(UHPC_EFORMAT, "%s: protocol \"%s\", expected static or fatigue", path,
                       r->protocol);
        goto fail;
    }
    if (H5Aexists(f, "device") > 0 &&
        uhpc_h5_get_attr_string(f, "device", r->device, sizeof r->device, path))
        goto fail;
    /* optional run labels for `report runs` (not in docs/formats.md (results) v1; see
     * docs/report.md) */
    if (H5Aexists(f, "material") > 0 &&
        uhpc_h5_get_attr_string(f, "material", r->material, sizeof r->material, path))
        goto fail;
    if (H5Aexists(f, "delta") > 0 && uhpc_h5_get_attr_double(f, "delta", &r->delta, path))
        goto fail;

    if (need_group(f, "/timeseries", path))
        goto fail;
    r->T = (size_t)-1;
    if (read1(f, "/timeseries/time_s", H5T_NATIVE_DOUBLE, 8, &r->T, (void **)&r->time_s, path) ||
        read1(f, "/timeseries/strain", H5T_NATIVE_DOUBLE, 8, &r->T, (void **)&r->strain, path) ||
        read1(f, "/timeseries/stress_pa", H5T_NATIVE_DOUBLE, 8, &r->T, (void **)&r->stress_pa,
              path) ||
        read1(f, "/timeseries/cycle", H5T_NATIVE_INT32, 4, &r->T, (void **)&r->ts_cycle, path))
        goto fail;

    if (need_group(f, "/summary", path))
        goto fail;
    g = H5Gopen2(f, "/summary", H5P_DEFAULT);
    if (attr_long(g, "/summary", "n_particles", &r->n_particles, path) ||
        attr_long(g, "/summary", "n_bonds_binder", &r->n_bonds[0], path) ||
        attr_long(g, "/summary", "n_bonds_itz", &r->n_bonds[1], path) ||
        attr_long(g, "/summary", "n_bonds_aggregate", &r->n_bonds[2], path))
        goto fail;
    r->s_upper = r->s_lower = r->reference_strength_pa = r->strength_pa = r->youngs_modulus_pa =
        NAN;
    if (fatigue) {
        if (attr_long(g, "/summary", "cycles_to_failure", &r->cycles_to_failure, path) ||
            attr_long(g, "/summary", "failed", &r->failed, path) ||
            attr_long(g, "/summary", "max_cycles", &r->max_cycles, path) ||
            attr_dbl(g, "/summary", "s_upper", &r->s_upper, path) ||
            attr_dbl(g, "/summary", "s_lower", &r->s_lower, path) ||
            attr_dbl(g, "/summary", "reference_strength_pa", &r->reference_strength_pa, path))
            goto fail;
        r->cycle_period_s = r->wave_transit_s = NAN;
        if ((H5Aexists(g, "cycle_period_s") > 0 &&
             attr_dbl(g, "/summary", "cycle_period_s", &r->cycle_period_s, path)) ||
            (H5Aexists(g, "wave_transit_s") > 0 &&
             attr_dbl(g, "/summary", "wave_transit_s", &r->wave_transit_s, path)))
            goto fail;
    } else {
        if (attr_dbl(g, "/summary", "strength_pa", &r->strength_pa, path) ||
            attr_dbl(g, "/summary", "youngs_modulus_pa", &r->youngs_modulus_pa, path))
            goto fail;
    }
    H5Gclose(g);
    g = -1;

    if (fatigue) {
        if (need_group(f, "/cycles", path))
            goto fail;
        r->C = (size_t)-1;
        if (read1(f, "/cycles/cycle", H5T_NATIVE_INT32, 4, &r->C, (void **)&r->cycle, path) ||
            read1(f, "/cycles/strain_max", H5T_NATIVE_DOUBLE, 8, &r->C, (void **)&r->strain_max,
                  path) ||
            read1(f, "/cycles/strain_min", H5T_NATIVE_DOUBLE, 8, &r->C, (void **)&r->strain_min,
                  path) ||
            read1(f, "/cycles/stress_max_pa", H5T_NATIVE_DOUBLE, 8, &r->C,
                  (void **)&r->stress_max_pa, path) ||
            read1(f, "/cycles/stress_min_pa", H5T_NATIVE_DOUBLE, 8, &r->C,
                  (void **)&r->stress_min_pa, path) ||
            read1(f, "/cycles/secant_stiffness_pa", H5T_NATIVE_DOUBLE, 8, &r->C,
                  (void **)&r->secant_pa, path) ||
            read1(f, "/cycles/broken_binder", H5T_NATIVE_INT64, 8, &r->C, (void **)&r->broken[0],
                  path) ||
            read1(f, "/cycles/broken_itz", H5T_NATIVE_INT64, 8, &r->C, (void **)&r->broken[1],
                  path) ||
            read1(f, "/cycles/broken_aggregate", H5T_NATIVE_INT64, 8, &r->C, (void **)&r->broken[2],
                  path) ||
            read_opt(f, "/cycles/ke_over_elastic_at_peak", r->C, &r->keee_pk, path) ||
            read_opt(f, "/cycles/force_imbalance_at_peak", r->C, &r->imb_pk, path) ||
            read_opt(f, "/cycles/ke_over_elastic_max", r->C, &r->keee_max, path) ||
            read_opt(f, "/cycles/force_imbalance_max", r->C, &r->imb_max, path))
            goto fail;
    }

    /* snapshots: metadata only; particle data is read on demand */
    if (H5Lexists(f, "/snapshots", H5P_DEFAULT) > 0) {
        g = H5Gopen2(f, "/snapshots", H5P_DEFAULT);
        H5G_info_t gi;
        if (g < 0 || H5Gget_info(g, &gi) < 0) {
            uhpc_error_set(UHPC_EFORMAT, "%s: cannot read group /snapshots", path);
            goto fail;
        }
        r->snap = calloc(gi.nlinks ? gi.nlinks : 1, sizeof *r->snap);
        if (!r->snap) {
            uhpc_error_set(UHPC_ENOMEM, "out of memory");
            goto fail;
        }
        for (hsize_t i = 0; i < gi.nlinks; i++) {
            uhpc_snapshot_info *s = &r->snap[r->nsnap];
            if (H5Lget_name_by_idx(g, ".", H5_INDEX_NAME, H5_ITER_INC, i, s->name, sizeof s->name,
                                   H5P_DEFAULT) < 0)
                continue;
            hid_t ob = H5Oopen(g, s->name, H5P_DEFAULT);
            int is_group = ob >= 0 && H5Iget_type(ob) == H5I_GROUP;
            if (ob >= 0)
                H5Oclose(ob);
            if (!is_group)
                continue;
            char grp[128];
            snprintf(grp, sizeof grp, "/snapshots/%s", s->name);
            hid_t sg = H5Gopen2(g, s->name, H5P_DEFAULT);
            int bad = attr_long(sg, grp, "cycle", &s->cycle, path) ||
                      attr_dbl(sg, grp, "n_over_nf", &s->n_over_nf, path) ||
                      attr_dbl(sg, grp, "time_s", &s->time_s, path) ||
                      attr_dbl(sg, grp, "stress_pa", &s->stress_pa, path) ||
                      attr_dbl(sg, grp, "strain", &s->strain, path);
            char dsn[200];
            snprintf(dsn, sizeof dsn, "%s/position", grp);
            long long np = bad ? -1 : uhpc_h5_rows(f, dsn, H5T_NATIVE_DOUBLE, 3, path);
            snprintf(dsn, sizeof dsn, "%s/bond_diameter", grp);
            long long nb = np < 0 ? -1 : uhpc_h5_rows(f, dsn, H5T_NATIVE_DOUBLE, 0, path);
            H5Gclose(sg);
            if (bad || np < 0 || nb < 0)
                goto fail;
            s->np = (size_t)np;
            s->nb = (size_t)nb;
            r->nsnap++;
        }
        H5Gclose(g);
        g = -1;
        qsort(r->snap, r->nsnap, sizeof *r->snap, cmp_snap);
    }
    H5Fclose(f);
    f = -1;
    if (results_validate(r, path))
        goto fail;
    return 0;
fail:
    if (g >= 0)
        H5Gclose(g);
    if (f >= 0)
        H5Fclose(f);
    uhpc_results_free(r);
    return -1;
}

void uhpc_snapshot_free(uhpc_snapshot *s)
{
    free(s->pos);
    free(s->szz);
    free(s->phase);
    memset(s, 0, sizeof *s);
}

int uhpc_snapshot_read(const char *path, const char *name, uhpc_snapshot *s)
{
    memset(s, 0, sizeof *s);
    s->bond_diameter_median = NAN;
    uhpc_h5_quiet();
    hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0)
        return uhpc_error_set(UHPC_EFORMAT, "%s: cannot open as HDF5", path);
    char grp[160], ds[256];
    snprintf(grp, sizeof grp, "/snapshots/%s", name);
    double *st = NULL, *bd = NULL;
    int rc = -1;
    if (need_group(f, grp, path))
        goto done;
    snprintf(ds, sizeof ds, "%s/position", grp);
    long long np = uhpc_h5_rows(f, ds, H5T_NATIVE_DOUBLE, 3, path);
    if (np < 0)
        goto done;
    s->np = (size_t)np;
    s->pos = calloc(3 * s->np + 1, sizeof *s->pos);
    s->szz = calloc(s->np + 1, sizeof *s->szz);
    s->phase = calloc(s->np + 1, 1);
    st = calloc(9 * s->np + 1, sizeof *st);
    if (!s->pos || !s->szz || !s->phase || !st) {
        uhpc_error_set(UHPC_ENOMEM, "%s: out of memory reading snapshot %s", path, name);
        goto done;
    }
    if (uhpc_h5_read(f, ds, H5T_NATIVE_DOUBLE, s->np, 3, s->pos, path))
        goto done;
    snprintf(ds, sizeof ds, "%s/stress_tensor", grp);
    if (uhpc_h5_read(f, ds, H5T_NATIVE_DOUBLE, s->np, 9, st, path))
        goto done;
    snprintf(ds, sizeof ds, "%s/phase", grp);
    if (uhpc_h5_read(f, ds, H5T_NATIVE_UINT8, s->np, 0, s->phase, path))
        goto done;
    for (size_t i = 0; i < s->np; i++)
        s->szz[i] = st[9 * i + 8]; /* sigma_zz: loading direction is z */
    snprintf(ds, sizeof ds, "%s/bond_diameter", grp);
    long long nb = uhpc_h5_rows(f, ds, H5T_NATIVE_DOUBLE, 0, path);
    if (nb < 0)
        goto done;
    if (nb > 0) {
        bd = calloc((size_t)nb, sizeof *bd);
        if (!bd) {
            uhpc_error_set(UHPC_ENOMEM, "%s: out of memory", path);
            goto done;
        }
        if (uhpc_h5_read(f, ds, H5T_NATIVE_DOUBLE, (size_t)nb, 0, bd, path))
            goto done;
        /* selection, not a sort: millions of bonds per snapshot at paper scale */
        s->bond_diameter_median = gsl_stats_median(bd, 1, (size_t)nb);
    }
    rc = 0;
done:
    free(st);
    free(bd);
    H5Fclose(f);
    if (rc)
        uhpc_snapshot_free(s);
    return rc;
}
