/* Helpers for the solver tests: lattice scenes, parameter files, reading results. */
#ifndef UHPC_SOLVER_TU_H
#define UHPC_SOLVER_TU_H

#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/h5util.h"
#include "uhpc/scene.h"
#include "uhpc/solver.h"

#include <hdf5.h>
#include <math.h>
#include <stdint.h>
#include <string.h>
#include <unistd.h>

/* Deterministic uniform numbers in [-1, 1) (a 64-bit LCG; the tests need reproducibility, not
 * statistical quality). */
static inline double tu_rand(uint64_t *s)
{
    *s = *s * 6364136223846793005ULL + 1442695040888963407ULL;
    return (double)(*s >> 11) / 4503599627370496.0 - 1.0;
}

/* Prism lattice of nx x ny x nz particles of diameter d [m]. jitter > 0 moves every particle by
 * up to jitter*d per axis, shrinks the radii to rfrac*d/2 and sets L_init to the new distances
 * so that the bonds start stress-free. */
static inline void tu_lattice(uhpc_scene *s, int nx, int ny, int nz, double d, double jitter,
                              double rfrac)
{
    uhpc_lattice_spec sp = {.shape = UHPC_SPECIMEN_PRISM,
                            .dims = {nx * d, ny * d, nz * d},
                            .diameter = d,
                            .bond_ratio = 1.0};
    assert_int_equal(uhpc_scene_lattice(s, &sp), 0);
    if (jitter > 0) {
        uint64_t seed = 12345;
        for (size_t i = 0; i < s->np; i++) {
            for (int k = 0; k < 3; k++)
                s->pos[3 * i + k] += jitter * d * tu_rand(&seed);
            s->radius[i] = 0.5 * rfrac * d;
        }
        double zmin = INFINITY, zmax = -INFINITY;
        for (size_t i = 0; i < s->np; i++) {
            zmin = fmin(zmin, s->pos[3 * i + 2] - s->radius[i]);
            zmax = fmax(zmax, s->pos[3 * i + 2] + s->radius[i]);
        }
        s->z_bottom = zmin;
        s->z_top = zmax;
        for (size_t b = 0; b < s->nb; b++) {
            double L = 0;
            for (int k = 0; k < 3; k++) {
                double e = s->pos[3 * s->bj[b] + k] - s->pos[3 * s->bi[b] + k];
                L += e * e;
            }
            s->L_init[b] = sqrt(L);
            s->d_init[b] = rfrac * d;
        }
    }
}

static inline void tu_write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
}

/* Run a protocol on a scene file with a params JSON text (NULL = none). */
static inline int tu_run(const char *scene, const char *out, const char *params_json, int protocol,
                         const char *resume, uhpc_run_summary *sum)
{
    char pp[4200];
    if (params_json) {
        snprintf(pp, sizeof pp, "%s.params.json", out);
        tu_write_text(pp, params_json);
    }
    uhpc_run_opts o = {.scene_path = scene,
                       .out_path = out,
                       .params_path = params_json ? pp : NULL,
                       .resume_path = resume,
                       .protocol = protocol,
                       .device = UHPC_DEVICE_CPU,
                       .quiet = 1,
                       .command_line = "test"};
    uhpc_quiet = 1;
    uhpc_error_clear();
    int rc = uhpc_run(&o, sum);
    if (rc)
        fprintf(stderr, "uhpc_run: %s\n", uhpc_error_message());
    return rc;
}

/* Read a whole dataset (any rank) converted to double; returns the element count. */
static inline long long tu_read(const char *file, const char *name, double **out)
{
    uhpc_h5_quiet();
    hid_t f = H5Fopen(file, H5F_ACC_RDONLY, H5P_DEFAULT);
    assert_true(f >= 0);
    hid_t ds = H5Dopen2(f, name, H5P_DEFAULT);
    if (ds < 0)
        fprintf(stderr, "%s: no dataset %s\n", file, name);
    assert_true(ds >= 0);
    hid_t sp = H5Dget_space(ds);
    long long n = (long long)H5Sget_simple_extent_npoints(sp);
    *out = malloc((size_t)(n + 1) * sizeof(double));
    assert_true(H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, *out) >= 0);
    H5Sclose(sp);
    H5Dclose(ds);
    H5Fclose(f);
    return n;
}

#endif
