/* results.h5 fixture writer (see fixture.h). */
#include "fixture.h"
#include "uhpc/core.h"
#include "uhpc/h5util.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

void fx_defaults(fx_opts *o)
{
    memset(o, 0, sizeof *o);
    o->cycles = 50;
    o->failed = 1;
    o->max_cycles = 300;
    o->s_upper = 0.8;
    o->delta = NAN;
    o->snapshots = 1;
    o->nx = FX_NX;
    o->ny = FX_NY;
    o->nz = FX_NZ;
}

double fx_strain_max(int N)
{
    return 2e-3 + 1e-5 * N;
}

double fx_strain_min(int N)
{
    return 0.5e-3 + 1.2e-5 * N;
}

double fx_amp_mpa(int c)
{
    switch (c) {
    case 1:
        return 5;
    case 5:
        return 7;
    case 15:
        return 10;
    case 30:
        return 15;
    default:
        return 20;
    }
}

static int gnx = FX_NX, gnz = FX_NZ;

static int is_aggregate(int ix, int iy, int iz)
{
    (void)iy;
    /* a block in the middle of the x-z plane: 2 x 6 x 4 in the default 6 x 6 x 12 lattice */
    return ix >= gnx / 3 && ix < gnx - gnx / 3 && iz >= gnz / 3 && iz < gnz - gnz / 3;
}

int fx_n_binder(void)
{
    int n = 0;
    for (int iz = 0; iz < FX_NZ; iz++)
        for (int iy = 0; iy < FX_NY; iy++)
            for (int ix = 0; ix < FX_NX; ix++)
                n += !is_aggregate(ix, iy, iz);
    return n;
}

static int wr(hid_t f, const char *name, hid_t type, size_t rows, size_t cols, const void *d,
              const fx_opts *o, const char *path)
{
    if (o->omit && !strcmp(o->omit, name))
        return 0;
    return uhpc_h5_write(f, name, type, rows, cols, d, path);
}

int fx_write_results(const char *path, const fx_opts *o)
{
    uhpc_h5_quiet();
    hid_t f = H5Fcreate(path, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    if (f < 0)
        return uhpc_error_set(UHPC_EIO, "%s: cannot create", path);
    int rc = 0;
    rc |= uhpc_h5_attr_string(f, "format", "uhpc-results", path);
    rc |= uhpc_h5_attr_int(f, "format_version", 1, path);
    rc |= uhpc_h5_attr_string(f, "protocol", o->static_run ? "static" : "fatigue", path);
    rc |= uhpc_h5_attr_string(f, "scene", "fixture-scene.h5", path);
    rc |= uhpc_h5_attr_string(f, "device", "cpu", path);
    rc |= uhpc_h5_attr_double(f, "dt_s", 4e-9, path);
    if (o->material)
        rc |= uhpc_h5_attr_string(f, "material", o->material, path);
    if (isfinite(o->delta))
        rc |= uhpc_h5_attr_double(f, "delta", o->delta, path);

    int C = o->cycles, K = FX_LOOP_ROWS;
    size_t T = (size_t)C * K;
    double *t = calloc(T, 8), *e = calloc(T, 8), *s = calloc(T, 8), *z = calloc(T, 8);
    int32_t *cy = calloc(T, 4);
    int64_t *zi = calloc(T, 8);
    for (int n = 1; n <= C; n++)
        for (int k = 0; k < K; k++) {
            size_t i = (size_t)(n - 1) * K + k;
            /* triangular load: up in the first half, down in the second */
            double ph = k < K / 2 ? (double)k / (K / 2) : (double)(K - k) / (K / 2);
            t[i] = n - 1 + (double)k / K;
            s[i] = 5e6 + ph * 75e6;
            e[i] = fx_strain_min(n) + ph * (fx_strain_max(n) - fx_strain_min(n));
            cy[i] = n;
        }
    hid_t g = uhpc_h5_group(f, "timeseries", path);
    H5Gclose(g);
    rc |= wr(f, "/timeseries/time_s", H5T_NATIVE_DOUBLE, T, 0, t, o, path);
    rc |= wr(f, "/timeseries/strain", H5T_NATIVE_DOUBLE, T, 0, e, o, path);
    rc |= wr(f, "/timeseries/stress_pa", H5T_NATIVE_DOUBLE, T, 0, s, o, path);
    rc |= wr(f, "/timeseries/force_top_n", H5T_NATIVE_DOUBLE, T, 0, z, o, path);
    rc |= wr(f, "/timeseries/force_bottom_n", H5T_NATIVE_DOUBLE, T, 0, z, o, path);
    rc |= wr(f, "/timeseries/kinetic_energy_j", H5T_NATIVE_DOUBLE, T, 0, z, o, path);
    rc |= wr(f, "/timeseries/elastic_energy_j", H5T_NATIVE_DOUBLE, T, 0, z, o, path);
    rc |= wr(f, "/timeseries/cycle", H5T_NATIVE_INT32, T, 0, cy, o, path);
    rc |= wr(f, "/timeseries/broken_binder", H5T_NATIVE_INT64, T, 0, zi, o, path);
    rc |= wr(f, "/timeseries/broken_itz", H5T_NATIVE_INT64, T, 0, zi, o, path);
    rc |= wr(f, "/timeseries/broken_aggregate", H5T_NATIVE_INT64, T, 0, zi, o, path);
    rc |= wr(f, "/timeseries/fatigue_events", H5T_NATIVE_INT64, T, 0, zi, o, path);
    free(t);
    free(e);
    free(s);
    free(z);
    free(cy);
    free(zi);

    size_t Cz = (size_t)C;
    int32_t *cc = calloc(Cz, 4);
    double *emax = calloc(Cz, 8), *emin = calloc(Cz, 8), *smax = calloc(Cz, 8),
           *smin = calloc(Cz, 8), *sec = calloc(Cz, 8), *zd = calloc(Cz, 8);
    int64_t *bb = calloc(Cz, 8), *bi = calloc(Cz, 8), *ba = calloc(Cz, 8);
    for (int n = 1; n <= C; n++) {
        int i = n - 1;
        cc[i] = n;
        emax[i] = fx_strain_max(n);
        emin[i] = fx_strain_min(n);
        smax[i] = 80e6;
        smin[i] = 5e6;
        sec[i] = (smax[i] - smin[i]) / (emax[i] - emin[i]);
        bb[i] = n == 1 ? 4 : 1;
        bi[i] = n == 1 ? 10 : 3;
        ba[i] = 0;
    }
    g = o->static_run ? -1 : uhpc_h5_group(f, "cycles", path);
    if (g >= 0)
        H5Gclose(g);
    if (!o->static_run)
        rc |= wr(f, "/cycles/cycle", H5T_NATIVE_INT32, Cz, 0, cc, o, path);
    if (!o->static_run)
        rc |= wr(f, "/cycles/strain_max", H5T_NATIVE_DOUBLE, Cz, 0, emax, o, path);
    if (!o->static_run)
        rc |= wr(f, "/cycles/strain_min", H5T_NATIVE_DOUBLE, Cz, 0, emin, o, path);
    if (!o->static_run)
        rc |= wr(f, "/cycles/stress_max_pa", H5T_NATIVE_DOUBLE, Cz, 0, smax, o, path);
    if (!o->static_run)
        rc |= wr(f, "/cycles/stress_min_pa", H5T_NATIVE_DOUBLE, Cz, 0, smin, o, path);
    if (!o->static_run)
        rc |= wr(f, "/cycles/secant_stiffness_pa", H5T_NATIVE_DOUBLE, Cz, 0, sec, o, path);
    if (!o->static_run)
        rc |= wr(f, "/cycles/dissipated_energy_j", H5T_NATIVE_DOUBLE, Cz, 0, zd, o, path);
    if (!o->static_run)
        rc |= wr(f, "/cycles/fatigue_events", H5T_NATIVE_INT64, Cz, 0, bb, o, path);
    if (!o->static_run)
        rc |= wr(f, "/cycles/broken_binder", H5T_NATIVE_INT64, Cz, 0, bb, o, path);
    if (!o->static_run)
        rc |= wr(f, "/cycles/broken_itz", H5T_NATIVE_INT64, Cz, 0, bi, o, path);
    if (!o->static_run)
        rc |= wr(f, "/cycles/broken_aggregate", H5T_NATIVE_INT64, Cz, 0, ba, o, path);
    if (!o->static_run)
        rc |= wr(f, "/cycles/ke_over_elastic_max", H5T_NATIVE_DOUBLE, Cz, 0, zd, o, path);
    if (!o->static_run)
        rc |= wr(f, "/cycles/force_imbalance_max", H5T_NATIVE_DOUBLE, Cz, 0, zd, o, path);
    free(cc);
    free(emax);
    free(emin);
    free(smax);
    free(smin);
    free(sec);
    free(zd);
    free(bb);
    free(bi);
    free(ba);

    if (o->snapshots) {
        gnx = o->nx;
        gnz = o->nz;
        size_t np = (size_t)o->nx * o->ny * o->nz, nb = 3 * np;
        double *pos = calloc(3 * np, 8), *st = calloc(9 * np, 8), *bd = calloc(nb, 8);
        uint8_t *ph = calloc(np, 1), *bbk = calloc(nb, 1), *bt = calloc(nb, 1);
        const int snc[5] = {1, 5, 15, 30, 45};
        for (int q = 0; q < (o->static_run ? 1 : 5) && snc[q] <= C; q++) {
            int c = snc[q];
            size_t i = 0, jb = 0;
            for (int iz = 0; iz < o->nz; iz++)
                for (int iy = 0; iy < o->ny; iy++)
                    for (int ix = 0; ix < o->nx; ix++, i++) {
                        pos[3 * i] = (ix + 0.5) * FX_SPACING;
                        pos[3 * i + 1] = (iy + 0.5) * FX_SPACING;
                        pos[3 * i + 2] = (iz + 0.5) * FX_SPACING;
                        int agg = is_aggregate(ix, iy, iz);
                        ph[i] = (uint8_t)agg;
                        memset(&st[9 * i], 0, 9 * sizeof *st);
                        if (agg) {
                            st[9 * i + 8] = -300e6;
                        } else {
                            double sgn = (jb++ % 2) ? -1 : 1;
                            st[9 * i + 8] = -(FX_STRESS_MEAN_MPA + sgn * fx_amp_mpa(c)) * 1e6;
                        }
                    }
            for (size_t b = 0; b < nb; b++) {
                bd[b] = FX_SPACING;
                bt[b] = (uint8_t)(b % 3);
            }
            char name[64], ds[128];
            if (o->static_run)
                snprintf(name, sizeof name, "snapshots/static_peak");
            else
                snprintf(name, sizeof name, "snapshots/cycle_%06d", c);
            hid_t sg = uhpc_h5_group(f, "snapshots", path);
            H5Gclose(sg);
            sg = uhpc_h5_group(f, name, path);
            rc |= uhpc_h5_attr_int(sg, "cycle", c, path);
            rc |= uhpc_h5_attr_double(sg, "n_over_nf", c == 5 ? NAN : (double)c / C, path);
            rc |= uhpc_h5_attr_double(sg, "time_s", c - 0.5, path);
            rc |= uhpc_h5_attr_double(sg, "stress_pa", 80e6, path);
            rc |= uhpc_h5_attr_double(sg, "strain", fx_strain_max(c), path);
            H5Gclose(sg);
            snprintf(ds, sizeof ds, "/%s/position", name);
            rc |= wr(f, ds, H5T_NATIVE_DOUBLE, np, 3, pos, o, path);
            snprintf(ds, sizeof ds, "/%s/stress_tensor", name);
            rc |= wr(f, ds, H5T_NATIVE_DOUBLE, np, 9, st, o, path);
            snprintf(ds, sizeof ds, "/%s/phase", name);
            rc |= wr(f, ds, H5T_NATIVE_UINT8, np, 0, ph, o, path);
            snprintf(ds, sizeof ds, "/%s/bond_diameter", name);
            rc |= wr(f, ds, H5T_NATIVE_DOUBLE, nb, 0, bd, o, path);
            snprintf(ds, sizeof ds, "/%s/bond_broken", name);
            rc |= wr(f, ds, H5T_NATIVE_UINT8, nb, 0, bbk, o, path);
            snprintf(ds, sizeof ds, "/%s/bond_type", name);
            rc |= wr(f, ds, H5T_NATIVE_UINT8, nb, 0, bt, o, path);
        }
        free(pos);
        free(st);
        free(bd);
        free(ph);
        free(bbk);
        free(bt);
    }

    g = uhpc_h5_group(f, "summary", path);
    rc |= uhpc_h5_attr_int(g, "n_particles", (long long)o->nx * o->ny * o->nz, path);
    rc |= uhpc_h5_attr_int(g, "n_bonds_binder", FX_NBONDS_BINDER, path);
    rc |= uhpc_h5_attr_int(g, "n_bonds_itz", FX_NBONDS_ITZ, path);
    rc |= uhpc_h5_attr_int(g, "n_bonds_aggregate", FX_NBONDS_AGG, path);
    if (o->static_run) {
        rc |= uhpc_h5_attr_double(g, "youngs_modulus_pa", 45e9, path);
        rc |= uhpc_h5_attr_double(g, "tangent_modulus_pa", 44e9, path);
        rc |= uhpc_h5_attr_double(g, "strength_pa", 190e6, path);
        rc |= uhpc_h5_attr_double(g, "breakage_strain", 4.7e-3, path);
        H5Gclose(g);
        H5Fclose(f);
        return rc ? -1 : 0;
    }
    rc |= uhpc_h5_attr_int(g, "cycles_to_failure", o->failed ? C : -1, path);
    rc |= uhpc_h5_attr_int(g, "failed", o->failed, path);
    rc |= uhpc_h5_attr_double(g, "s_upper", o->s_upper, path);
    rc |= uhpc_h5_attr_double(g, "s_lower", 0.05, path);
    rc |= uhpc_h5_attr_double(g, "reference_strength_pa", 100e6, path);
    rc |= uhpc_h5_attr_double(g, "cycle_period_s", 1.0, path);
    rc |= uhpc_h5_attr_int(g, "max_cycles", o->max_cycles, path);
    H5Gclose(g);
    H5Fclose(f);
    return rc ? -1 : 0;
}
