/* Hostile results files: the report fixture's results.h5 with one object rewritten. Before the
 * checked reading layer an array `protocol` aborted (SIGABRT) and an array snapshot `cycle`
 * overflowed a long (SIGSEGV); the value checks refuse counts and cycles the report code would
 * index with. */
#include "hostile/hostile.h"
#include "report/fixture.h"
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/h5util.h"
#include "uhpc/report.h"

#include <string.h>

static char g_path[512];

static void fresh(void)
{
    fx_opts o;
    fx_defaults(&o);
    tu_path(g_path, sizeof g_path, "hostile_results.h5");
    assert_int_equal(fx_write_results(g_path, &o), 0);
    uhpc_h5_quiet();
}

static void expect_refused(const char *n1, const char *n2)
{
    uhpc_results r;
    uhpc_error_clear();
    int rc = uhpc_results_read(g_path, &r);
    if (rc == 0)
        uhpc_results_free(&r);
    assert_int_equal(rc, -1);
    hm_expect_message(g_path, n1, n2);
}

static void test_results_arrays(void **st)
{
    (void)st;
    fresh();
    uhpc_results r;
    uhpc_error_clear();
    assert_int_equal(uhpc_results_read(g_path, &r), 0);
    uhpc_results_free(&r);
    hid_t cs = H5Tcopy(H5T_C_S1);
    H5Tset_size(cs, 8);
    fresh();
    assert_int_equal(hm_attr_array(g_path, "/", "protocol", cs, 200), 0);
    expect_refused("/protocol", "shape 200");
    fresh();
    assert_int_equal(
        hm_attr_array(g_path, "/snapshots/cycle_000005", "cycle", H5T_NATIVE_LLONG, 200), 0);
    expect_refused("/snapshots/cycle_000005/cycle", "shape 200");
    fresh();
    assert_int_equal(hm_attr_array(g_path, "/summary", "n_particles", H5T_NATIVE_DOUBLE, 3), 0);
    expect_refused("/summary/n_particles", "float shape 3");
    H5Tclose(cs);
    hsize_t d5[5] = {4, 1, 1, 1, 1};
    fresh();
    assert_int_equal(hm_dataset(g_path, "timeseries/time_s", H5T_NATIVE_DOUBLE, 5, d5, 1), 0);
    expect_refused("/timeseries/time_s", "rank 5");
}

static void test_results_values(void **st)
{
    (void)st;
    fresh();
    assert_int_equal(hm_attr_int(g_path, "/snapshots/cycle_000005", "cycle", -3), 0);
    expect_refused("/snapshots/cycle_000005 cycle -3", NULL);
    fresh();
    assert_int_equal(hm_attr_int(g_path, "/summary", "n_particles", -1), 0);
    expect_refused("n_particles = -1", NULL);
    fresh();
    assert_int_equal(hm_attr_int(g_path, "/summary", "failed", 7), 0);
    expect_refused("failed = 7", NULL);
    fresh();
    assert_int_equal(hm_set_double(g_path, "cycles/cycle", 2, 0), 0);
    expect_refused("/cycles row 2", NULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_results_arrays),
        cmocka_unit_test(test_results_values),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
