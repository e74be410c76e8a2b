/* Test fixture: writes a results.h5 by docs/formats.md (results) (v1) with known values, so that the
 * report tests do not depend on the solver. */
#ifndef UHPC_TEST_REPORT_FIXTURE_H
#define UHPC_TEST_REPORT_FIXTURE_H

typedef struct {
    int cycles;           /* completed cycles C (default 50) */
    int failed;           /* 1: failure at cycle `cycles`; 0: runout */
    int max_cycles;       /* default 300 */
    double s_upper;       /* default 0.8 */
    const char *material; /* root attribute "material" (NULL: not written) */
    double delta;         /* root attribute "delta" (NaN: not written) */
    const char *omit;     /* full dataset path not to write, e.g. "/cycles/strain_max" */
    int snapshots;        /* 1: write the snapshots (default) */
    int nx, ny, nz; /* lattice size (default FX_NX x FX_NY x FX_NZ), for benchmarks */
    int static_run;       /* 1: protocol "static": no /cycles, one snapshot "static_peak" */
} fx_opts;

void fx_defaults(fx_opts *o);
int fx_write_results(const char *path, const fx_opts *o);

/* Known values of the fixture */
#define FX_NX 6
#define FX_NY 6
#define FX_NZ 12
#define FX_SPACING 0.5e-3
#define FX_NBONDS_BINDER 1000
#define FX_NBONDS_ITZ 500
#define FX_NBONDS_AGG 200
#define FX_STRESS_MEAN_MPA 80.0
#define FX_LOOP_ROWS 20
/* fixture strain_max(N) = 2e-3 + 1e-5 N, strain_min(N) = 0.5e-3 + 1.2e-5 N (loop narrows);
 * stress 80 / 5 MPa; broken per cycle: binder 4 at N = 1 then 1, ITZ 10 at N = 1 then 3,
 * aggregate 0. Snapshots at N = 1, 5, 15, 30, 45 with n_over_nf = N / C (NaN at N = 5);
 * binder sigma_zz = -(80 +- amp) MPa alternating, amp = 5, 7, 10, 15, 20 MPa; aggregate
 * particles -300 MPa. */
double fx_strain_max(int N);
double fx_strain_min(int N);
double fx_amp_mpa(int snap_cycle);
/* number of binder particles in the lattice */
int fx_n_binder(void);

#endif
