/* Core: status list, error ownership, config tables, atomic output, scene round trip. */
#include "test_util.h"
#include "uhpc/config.h"
#include "uhpc/core.h"
#include "uhpc/h5util.h"
#include "uhpc/scene.h"

#include <fcntl.h>
#include <hdf5.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static void test_status_codes(void **st)
{
    (void)st;
    assert_string_equal(uhpc_strerror(UHPC_OK), "success");
    assert_int_equal(uhpc_status_exit_code(UHPC_EKEY), 2);
    assert_int_equal(uhpc_status_exit_code(UHPC_ENOTFOUND), 2);
    assert_int_equal(uhpc_status_exit_code(UHPC_EIO), 1);
    assert_int_equal(uhpc_status_exit_code(UHPC_ENOMEM), 1);
    assert_string_equal(uhpc_status_name(UHPC_ERANGE), "UHPC_ERANGE");
    assert_string_equal(uhpc_strerror(999), "unknown status");
}

static void test_first_error_wins(void **st)
{
    (void)st;
    uhpc_error_clear();
    assert_int_equal(uhpc_error_set(UHPC_EKEY, "inner %d", 1), -1);
    uhpc_error_set(UHPC_EIO, "outer");
    assert_int_equal(uhpc_error_code(), UHPC_EKEY);
    assert_string_equal(uhpc_error_message(), "inner 1");
    uhpc_error_clear();
    assert_int_equal(uhpc_error_code(), UHPC_OK);
}

typedef struct {
    double E;
    int n;
    int flag;
    char name[UHPC_CFG_STRLEN];
} cfg_t;

static const uhpc_cfg_field fields[] = {
    {"E", UHPC_CFG_DOUBLE, 1, 0, INFINITY, 1, offsetof(cfg_t, E), "Pa", "modulus"},
    {"n", UHPC_CFG_INT, 0, 1, 10, 0, offsetof(cfg_t, n), "", "count"},
    {"flag", UHPC_CFG_BOOL, 0, 0, 1, 0, offsetof(cfg_t, flag), "", ""},
    {"name", UHPC_CFG_STRING, 0, 0, 0, 0, offsetof(cfg_t, name), "", "",
     UHPC_CFG_SIZE(cfg_t, name)},
};

static int apply_text(const char *text, cfg_t *c)
{
    json_error_t je;
    json_t *j = json_loads(text, 0, &je);
    assert_non_null(j);
    uhpc_error_clear();
    int rc = uhpc_cfg_apply(j, "p.json", "bond", fields, 4, c);
    json_decref(j);
    return rc;
}

static void test_config_table(void **st)
{
    (void)st;
    cfg_t c = {0};
    assert_int_equal(apply_text("{\"E\": 1e9, \"n\": 3, \"flag\": true, \"name\": \"x\"}", &c), 0);
    assert_true(c.E == 1e9 && c.n == 3 && c.flag == 1 && !strcmp(c.name, "x"));
    assert_int_equal(apply_text("{\"E\": \"inf\"}", &c), 0);
    assert_true(isinf(c.E));
    assert_int_equal(apply_text("{\"E\": 1, \"bogus\": 2}", &c), -1);
    assert_int_equal(uhpc_error_code(), UHPC_EKEY);
    assert_non_null(strstr(uhpc_error_message(), "unknown key \"bond.bogus\""));
    assert_non_null(strstr(uhpc_error_message(), "p.json"));
    assert_int_equal(apply_text("{\"E\": -5}", &c), -1);
    assert_int_equal(uhpc_error_code(), UHPC_ERANGE);
    assert_non_null(strstr(uhpc_error_message(), "bond.E"));
    assert_int_equal(apply_text("{\"E\": 0}", &c), -1); /* lo_open: must be > 0 */
    assert_int_equal(apply_text("{\"n\": 3}", &c), -1);
    assert_non_null(strstr(uhpc_error_message(), "missing required key \"bond.E\""));
    assert_int_equal(apply_text("{\"E\": \"big\"}", &c), -1);
    assert_non_null(strstr(uhpc_error_message(), "must be a number"));
    assert_int_equal(apply_text("{\"E\": 1, \"n\": 2.5}", &c), -1);
    assert_non_null(strstr(uhpc_error_message(), "must be an integer"));
}

static void test_config_file_errors(void **st)
{
    (void)st;
    char p[512];
    tu_path(p, sizeof p, "bad.json");
    FILE *f = fopen(p, "w");
    fputs("{\n  \"a\": 1,\n  \"b\": \n}\n", f);
    fclose(f);
    json_t *r;
    uhpc_error_clear();
    assert_int_equal(uhpc_cfg_load(p, &r), -1);
    assert_int_equal(uhpc_error_code(), UHPC_EFORMAT);
    assert_non_null(strstr(uhpc_error_message(), "bad.json:4:"));
    uhpc_error_clear();
    assert_int_equal(uhpc_cfg_load("/nonexistent/x.json", &r), -1);
    assert_int_equal(uhpc_error_code(), UHPC_ENOTFOUND);
}

static void test_atomic_output(void **st)
{
    (void)st;
    char p[512];
    tu_path(p, sizeof p, "atomic.txt");
    unlink(p);
    uhpc_out o;
    uhpc_error_clear();
    assert_int_equal(uhpc_out_begin(&o, p), 0);
    FILE *f = fopen(o.tmp_path, "w");
    fputs("partial", f);
    fclose(f);
    assert_false(uhpc_file_exists(p)); /* nothing under the final name until commit */
    uhpc_out_abort(&o);
    assert_false(uhpc_file_exists(o.tmp_path));
    assert_false(uhpc_file_exists(p));
    assert_int_equal(uhpc_write_file_atomic(p, "hello", 5), 0);
    char *d;
    size_t n;
    assert_int_equal(uhpc_read_file(p, &d, &n), 0);
    assert_int_equal(n, 5);
    assert_string_equal(d, "hello");
    free(d);
    char hex[65];
    uhpc_sha256_buf("abc", 3, hex);
    /* FIPS 180-2 test vector */
    assert_string_equal(hex, "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

static void test_scene_roundtrip(void **st)
{
    (void)st;
    uhpc_scene s, r;
    uhpc_lattice_spec ls = {.shape = UHPC_SPECIMEN_PRISM,
                            .dims = {2e-3, 1.5e-3, 3e-3},
                            .diameter = 0.5e-3,
                            .bond_ratio = 0.8};
    uhpc_error_clear();
    assert_int_equal(uhpc_scene_lattice(&s, &ls), 0);
    /* 4 x 3 x 6 simple cubic: bonds = 3*3*6 + 4*2*6 + 4*3*5 */
    assert_int_equal(s.np, 72);
    assert_int_equal(s.nb, 54 + 48 + 60);
    s.clinker[3] = 0.25;
    s.delta_n[5] = 6.0;
    snprintf(s.command_line, sizeof s.command_line, "test");
    s.seed = 42;
    char p[512];
    tu_path(p, sizeof p, "scene.h5");
    assert_int_equal(uhpc_scene_write(&s, p), 0);
    assert_int_equal(uhpc_scene_read(&r, p), 0);
    assert_int_equal(r.np, s.np);
    assert_int_equal(r.nb, s.nb);
    assert_memory_equal(r.pos, s.pos, 3 * s.np * sizeof(double));
    assert_memory_equal(r.bi, s.bi, s.nb * sizeof(int32_t));
    assert_true(r.clinker[3] == 0.25 && isnan(r.clinker[4]));
    assert_true(r.delta_n[5] == 6.0);
    assert_true(isinf(r.bmat[UHPC_BOND_AGGREGATE].sigma_max));
    assert_string_equal(r.bmat[UHPC_BOND_BINDER].law, "rheological");
    assert_true(r.pmat[UHPC_PHASE_BINDER].E == 87.26e9);
    assert_true(r.bmat[UHPC_BOND_ITZ].ratio_sigma_cfat == UHPC_DEFAULT_RATIO_SIGMA_CFAT);
    uhpc_scene_free(&r);
    /* compression-fatigue fields round-trip; a scene written before they existed (attributes
     * absent) reads with the defaults */
    snprintf(s.bmat[UHPC_BOND_BINDER].law, sizeof s.bmat[0].law, "rheological_compression");
    s.bmat[UHPC_BOND_BINDER].ratio_sigma_cfat = 2.5;
    s.bmat[UHPC_BOND_BINDER].delta_c = 1.25;
    assert_int_equal(uhpc_scene_write(&s, p), 0);
    assert_int_equal(uhpc_scene_read(&r, p), 0);
    assert_string_equal(r.bmat[UHPC_BOND_BINDER].law, "rheological_compression");
    assert_true(r.bmat[UHPC_BOND_BINDER].ratio_sigma_cfat == 2.5);
    assert_true(r.bmat[UHPC_BOND_BINDER].delta_c == 1.25);
    uhpc_scene_free(&r);
    hid_t f = H5Fopen(p, H5F_ACC_RDWR, H5P_DEFAULT);
    assert_true(f >= 0);
    for (int b = 0; b < UHPC_NBONDTYPES; b++) {
        char g[64];
        snprintf(g, sizeof g, "materials/bond_%s", uhpc_bond_type_names[b]);
        assert_true(H5Adelete_by_name(f, g, "ratio_sigma_cfat", H5P_DEFAULT) >= 0);
        assert_true(H5Adelete_by_name(f, g, "delta_c", H5P_DEFAULT) >= 0);
    }
    H5Fclose(f);
    assert_int_equal(uhpc_scene_read(&r, p), 0);
    assert_true(r.bmat[UHPC_BOND_BINDER].ratio_sigma_cfat == UHPC_DEFAULT_RATIO_SIGMA_CFAT);
    assert_true(r.bmat[UHPC_BOND_BINDER].delta_c == UHPC_DEFAULT_DELTA_C);
    assert_true(r.bmat[UHPC_BOND_BINDER].sigma_yield == s.bmat[UHPC_BOND_BINDER].sigma_yield);
    assert_int_equal(r.seed, 42);
    assert_string_equal(r.command_line, "test");
    assert_int_equal(r.shape, UHPC_SPECIMEN_PRISM);
    uhpc_scene_free(&r);
    /* a bad scene is refused and leaves no file */
    s.bj[0] = (int32_t)s.np + 5;
    char q[512];
    tu_path(q, sizeof q, "bad_scene.h5");
    unlink(q);
    uhpc_error_clear();
    assert_int_equal(uhpc_scene_write(&s, q), -1);
    assert_int_equal(uhpc_error_code(), UHPC_EFORMAT);
    assert_false(uhpc_file_exists(q));
    uhpc_scene_free(&s);
    /* a non-HDF5 file */
    uhpc_error_clear();
    assert_int_equal(uhpc_scene_read(&r, "/etc/hostname"), -1);
    assert_int_equal(uhpc_error_code(), UHPC_EFORMAT);
}

/* Large chunked datasets (the scene's bond arrays): uhpc_h5_read inflates their chunks in
 * parallel; the values must be the written ones for a partial last chunk, a chunk stored
 * without its filter, a filter pipeline it leaves to H5Dread (shuffle), and a corrupt chunk
 * must be refused. */
static void test_h5_large_reads(void **st)
{
    (void)st;
    char p[512];
    tu_path(p, sizeof p, "large.h5");
    const size_t rows = 300001, n1 = 2000001; /* 5 chunks of 65536 rows and a partial one */
    double *a = malloc(rows * 3 * sizeof *a), *b = malloc(rows * 3 * sizeof *b);
    int32_t *ia = malloc(n1 * sizeof *ia), *ib = malloc(n1 * sizeof *ib);
    assert_non_null(a), assert_non_null(b), assert_non_null(ia), assert_non_null(ib);
    uint64_t x = 88172645463325252ull; /* xorshift: incompressible doubles */
    for (size_t k = 0; k < 3 * rows; k++) {
        x ^= x << 13, x ^= x >> 7, x ^= x << 17;
        a[k] = k % 5 == 0 ? (double)k : (double)(x >> 11) * 0x1p-53;
    }
    for (size_t k = 0; k < n1; k++)
        ia[k] = (int32_t)(k * 7 % 1000);
    uhpc_h5_quiet();
    hid_t f = H5Fcreate(p, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    assert_true(f >= 0);
    assert_int_equal(uhpc_h5_write(f, "a", H5T_NATIVE_DOUBLE, rows, 3, a, p), 0);
    assert_int_equal(uhpc_h5_write(f, "ia", H5T_NATIVE_INT32, n1, 0, ia, p), 0);
    hsize_t dims[1] = {n1}, ch[1] = {65536};
    hid_t sp = H5Screate_simple(1, dims, NULL), dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_chunk(dcpl, 1, ch);
    H5Pset_shuffle(dcpl);
    H5Pset_deflate(dcpl, 1);
    hid_t ds = H5Dcreate2(f, "shuffled", H5T_NATIVE_INT32, sp, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    assert_int_equal(H5Dwrite(ds, H5T_NATIVE_INT32, H5S_ALL, H5S_ALL, H5P_DEFAULT, ia), 0);
    H5Dclose(ds);
    H5Pclose(dcpl);
    /* "ia" chunk 1 stored raw (filter mask bit 0: deflate skipped), as HDF5 does when the
     * optional deflate filter cannot shrink a chunk */
    ds = H5Dopen2(f, "ia", H5P_DEFAULT);
    hsize_t off[1] = {65536};
    assert_int_equal(H5Dwrite_chunk(ds, H5P_DEFAULT, 1, off, 65536 * 4, ia + 65536), 0);
    H5Dclose(ds);
    H5Sclose(sp);
    H5Fclose(f);
    f = H5Fopen(p, H5F_ACC_RDONLY, H5P_DEFAULT);
    memset(b, 0, rows * 3 * sizeof *b);
    assert_int_equal(uhpc_h5_read(f, "a", H5T_NATIVE_DOUBLE, rows, 3, b, p), 0);
    assert_memory_equal(a, b, rows * 3 * sizeof *a);
    memset(ib, 0, n1 * sizeof *ib);
    assert_int_equal(uhpc_h5_read(f, "ia", H5T_NATIVE_INT32, n1, 0, ib, p), 0);
    assert_memory_equal(ia, ib, n1 * sizeof *ia);
    memset(ib, 0, n1 * sizeof *ib);
    assert_int_equal(uhpc_h5_read(f, "shuffled", H5T_NATIVE_INT32, n1, 0, ib, p), 0);
    assert_memory_equal(ia, ib, n1 * sizeof *ia);
    H5Fclose(f);
    /* a chunk that does not inflate */
    f = H5Fopen(p, H5F_ACC_RDWR, H5P_DEFAULT);
    ds = H5Dopen2(f, "a", H5P_DEFAULT);
    hsize_t off2[2] = {131072, 0};
    unsigned char junk[4096];
    memset(junk, 0x5a, sizeof junk);
    assert_int_equal(H5Dwrite_chunk(ds, H5P_DEFAULT, 0, off2, sizeof junk, junk), 0);
    H5Dclose(ds);
    H5Fclose(f);
    f = H5Fopen(p, H5F_ACC_RDONLY, H5P_DEFAULT);
    uhpc_error_clear();
    assert_int_equal(uhpc_h5_read(f, "a", H5T_NATIVE_DOUBLE, rows, 3, b, p), -1);
    assert_int_equal(uhpc_error_code(), UHPC_EFORMAT);
    assert_non_null(strstr(uhpc_error_message(), "cannot read dataset /a"));
    H5Fclose(f);
    unlink(p);
    free(a), free(b), free(ia), free(ib);
}

/* the log lines of progress: a limit the work may stop before (fatigue.max_cycles) gives the
 * time to the limit, worded as such, not an ETA; a plain total gives an ETA */
static void test_progress_lines(void **st)
{
    (void)st;
    char path[512];
    snprintf(path, sizeof path, "%s/progress.txt", tu_tmpdir());
    fflush(stderr);
    int saved = dup(2), fd = open(path, O_CREAT | O_TRUNC | O_WRONLY, 0644);
    assert_true(saved >= 0 && fd >= 0);
    dup2(fd, 2);
    close(fd);
    uhpc_progress a, b;
    uhpc_progress_start(&a, "fatigue cycles", 30, 0);
    a.total_is_limit = 1;
    a.tty = 0;
    a.t0 -= 10, a.last -= 10; /* 10 s of work done: a log line is due */
    uhpc_progress_update(&a, 2.5);
    uhpc_progress_start(&b, "tiles", 8, 0);
    b.tty = 0;
    b.t0 -= 10, b.last -= 10;
    uhpc_progress_update(&b, 2);
    fflush(stderr);
    dup2(saved, 2);
    close(saved);
    char *txt = NULL;
    size_t len = 0;
    assert_int_equal(uhpc_read_file(path, &txt, &len), 0);
    /* 2.5 cycles in 10 s: 0.25/s, 27.5 cycles = 110 s to the limit; 2 tiles in 10 s: 30 s */
    if (!strstr(txt, "fatigue cycles: 2.5/30 (8.3%) 0.25/s, 110s to the limit (it stops sooner "
                     "on a failure)\n") ||
        !strstr(txt, "tiles: 2/8 (25.0%) 0.2/s, ETA 30s\n") || strstr(txt, "ETA 110"))
        fail_msg("progress lines:\n%s", txt);
    free(txt);
    unlink(path);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_status_codes),   cmocka_unit_test(test_first_error_wins),
        cmocka_unit_test(test_config_table),   cmocka_unit_test(test_config_file_errors),
        cmocka_unit_test(test_atomic_output),  cmocka_unit_test(test_scene_roundtrip),
        cmocka_unit_test(test_h5_large_reads), cmocka_unit_test(test_progress_lines),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
