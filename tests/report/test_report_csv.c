/* Strict CSV reader: quoting, column order, error messages naming line and column. */
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/report.h"

#include <math.h>
#include <string.h>

static int parse(const char *s, uhpc_csv *t)
{
    uhpc_error_clear();
    return uhpc_csv_parse(s, strlen(s), "t.csv", t);
}

static void good_file(void **state)
{
    (void)state;
    uhpc_csv t;
    const char *s = "# comment before the header\n"
                    "cycles_to_failure,material,specimen\r\n"
                    "120, UHPC ,\"U-1, left\"\r\n"
                    "\n"
                    "3e3,\"bin\"\"der\",\"multi\nline\"\n"
                    "7,x,last";
    assert_int_equal(parse(s, &t), 0);
    assert_int_equal(t.ncols, 3);
    assert_int_equal(t.nrows, 3);
    int cs = uhpc_csv_col(&t, "specimen", 1), cm = uhpc_csv_col(&t, "material", 1);
    int cn = uhpc_csv_col(&t, "cycles_to_failure", 1);
    assert_int_equal(cn, 0);
    assert_int_equal(cm, 1);
    assert_int_equal(cs, 2);
    assert_string_equal(uhpc_csv_cell(&t, 0, cs), "U-1, left");
    assert_string_equal(uhpc_csv_cell(&t, 0, cm), "UHPC");
    assert_string_equal(uhpc_csv_cell(&t, 1, cm), "bin\"der");
    assert_string_equal(uhpc_csv_cell(&t, 1, cs), "multi\nline");
    assert_int_equal(t.line[0], 3);
    assert_int_equal(t.line[1], 5);
    assert_int_equal(t.line[2], 7);
    double v;
    long l;
    assert_int_equal(uhpc_csv_double(&t, 1, cn, &v), 0);
    assert_true(v == 3000.0);
    assert_int_equal(uhpc_csv_long(&t, 1, cn, &l), 0);
    assert_int_equal(l, 3000);
    assert_int_equal(uhpc_csv_col(&t, "runout", 0), -1);
    assert_int_equal(uhpc_error_code(), UHPC_OK); /* optional column: no error */
    assert_int_equal(uhpc_csv_col(&t, "runout", 1), -1);
    assert_int_equal(uhpc_error_code(), UHPC_EKEY);
    assert_non_null(strstr(uhpc_error_message(), "runout"));
    uhpc_csv_free(&t);
}

static void bad_value_names_line_and_column(void **state)
{
    (void)state;
    uhpc_csv t;
    assert_int_equal(parse("a,clinker_ratio\n1,0.1\n2,zero\n", &t), 0);
    double v;
    assert_int_equal(uhpc_csv_double(&t, 1, 1, &v), -1);
    const char *m = uhpc_error_message();
    assert_non_null(strstr(m, "t.csv"));
    assert_non_null(strstr(m, "line 3"));
    assert_non_null(strstr(m, "clinker_ratio"));
    assert_non_null(strstr(m, "zero"));
    uhpc_csv_free(&t);
    uhpc_error_clear();
    assert_int_equal(parse("a,b\n1,1e999\n", &t), 0);
    assert_int_equal(uhpc_csv_double(&t, 0, 1, &v), -1); /* overflow is not a finite number */
    uhpc_csv_free(&t);
}

static void structural_errors(void **state)
{
    (void)state;
    uhpc_csv t;
    assert_int_equal(parse("a,b\n1,2\n3\n", &t), -1);
    assert_int_equal(uhpc_error_code(), UHPC_EFORMAT);
    assert_non_null(strstr(uhpc_error_message(), "line 3"));
    assert_int_equal(parse("a,a\n1,2\n", &t), -1);
    assert_non_null(strstr(uhpc_error_message(), "twice"));
    assert_int_equal(parse("a,b\n\"open,2\n", &t), -1);
    assert_non_null(strstr(uhpc_error_message(), "unterminated"));
    assert_int_equal(parse("", &t), -1);
    assert_non_null(strstr(uhpc_error_message(), "header"));
    assert_int_equal(parse("a,,c\n", &t), -1);
    assert_int_equal(parse("a,b\n1,x\"y\n", &t), -1);
    uhpc_error_clear();
    assert_int_equal(uhpc_csv_read("/nonexistent/x.csv", &t), -1);
    assert_int_equal(uhpc_error_code(), UHPC_ENOTFOUND);
    uhpc_error_clear();
}

static void real_sn_data(void **state)
{
    (void)state;
    char p[4096];
    if (!tu_shared(p, sizeof p, "data/fatigue-rwth-confatmod/c80_constant_amplitude_sn.csv"))
        skip();
    uhpc_csv t;
    uhpc_error_clear();
    assert_int_equal(uhpc_csv_read(p, &t), 0);
    assert_int_equal(t.nrows, 12);
    int cs = uhpc_csv_col(&t, "Smax", 1), cn = uhpc_csv_col(&t, "cycles_to_failure", 1);
    assert_true(cs >= 0 && cn >= 0);
    /* PROVENANCE.txt: the mean life of the six tests at Smax = 0.85 is 6009.8 */
    double sum = 0, s, n;
    int k = 0;
    for (size_t i = 0; i < t.nrows; i++) {
        assert_int_equal(uhpc_csv_double(&t, i, cs, &s), 0);
        assert_int_equal(uhpc_csv_double(&t, i, cn, &n), 0);
        if (s == 0.85) {
            sum += n;
            k++;
        }
    }
    assert_int_equal(k, 6);
    assert_true(fabs(sum / k - 6009.8) < 0.1);
    uhpc_csv_free(&t);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(good_file),
        cmocka_unit_test(bad_value_names_line_and_column),
        cmocka_unit_test(structural_errors),
        cmocka_unit_test(real_sn_data),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
