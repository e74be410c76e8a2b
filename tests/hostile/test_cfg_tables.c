/* Every key of every JSON field table round-trips into its own storage and nothing else: each
 * key alone (required flags cleared) is applied to a zeroed destination followed by guard bytes;
 * the value must land at the field's offset, every other byte must stay as it was, and a string
 * one character longer than its storage must be refused with a message naming the key. Before
 * the tables knew each string's storage, the pack file's "generator" was written 256 bytes into
 * a 40-byte struct of doubles, and the calibration materials' "delta_n"/"delta_s" (ignored keys)
 * wrote a double over the bond law's name. */
#include "test_util.h"
#include "uhpc/config.h"
#include "uhpc/core.h"
#include "uhpc/model.h"

#include <math.h>
#include <string.h>

#define GUARD 64

static size_t width(const uhpc_cfg_field *f)
{
    switch (f->type) {
    case UHPC_CFG_DOUBLE:
        return sizeof(double);
    case UHPC_CFG_INT:
    case UHPC_CFG_BOOL:
        return sizeof(int);
    case UHPC_CFG_STRING:
        return f->size;
    default:
        return 0;
    }
}

static double pick(const uhpc_cfg_field *f, int integer)
{
    double lo = f->lo, hi = f->hi, v;
    if (isfinite(lo) && isfinite(hi))
        v = lo + 0.5 * (hi - lo);
    else if (isfinite(lo))
        v = lo + 1.5;
    else if (isfinite(hi))
        v = hi - 1.5;
    else
        v = 1.25;
    if (integer) {
        v = floor(v);
        if (v < lo || (f->lo_open && v <= lo))
            v = floor(lo) + 1;
    }
    return v;
}

static void check_table(const uhpc_cfg_table *t)
{
    /* no two fields share storage */
    for (size_t a = 0; a < t->nfields; a++)
        for (size_t b = a + 1; b < t->nfields; b++) {
            const uhpc_cfg_field *x = &t->fields[a], *y = &t->fields[b];
            size_t wx = width(x), wy = width(y);
            int overlap = wx && wy && x->offset < y->offset + wy && y->offset < x->offset + wx;
            if (overlap)
                fprintf(stderr, "%s: keys %s and %s share storage at offsets %zu and %zu\n",
                        t->name, x->key, y->key, x->offset, y->offset);
            assert_false(overlap);
        }
    for (size_t k = 0; k < t->nfields; k++) {
        uhpc_cfg_field f = t->fields[k];
        size_t w = width(&f);
        if (w == 0)
            continue; /* OBJECT / ARRAY: checked by the caller */
        f.required = 0;
        assert_true(f.offset + w <= t->dst_size);
        unsigned char *dst = malloc(t->dst_size + GUARD), *ref = malloc(t->dst_size + GUARD);
        memset(dst, 0, t->dst_size);
        memset(dst + t->dst_size, 0xA5, GUARD);
        memcpy(ref, dst, t->dst_size + GUARD);
        json_t *o = json_object();
        char *s = NULL;
        double v = 0;
        if (f.type == UHPC_CFG_DOUBLE || f.type == UHPC_CFG_INT) {
            v = pick(&f, f.type == UHPC_CFG_INT);
            json_object_set_new(
                o, f.key, f.type == UHPC_CFG_INT ? json_integer((json_int_t)v) : json_real(v));
        } else if (f.type == UHPC_CFG_BOOL) {
            json_object_set_new(o, f.key, json_true());
        } else {
            s = malloc(f.size + 1);
            memset(s, 'x', f.size);
            s[f.size - 1] = 0; /* the longest string that fits */
            json_object_set_new(o, f.key, json_string(s));
        }
        uhpc_error_clear();
        int rc = uhpc_cfg_apply(o, "t.json", "w", &f, 1, dst);
        if (rc)
            fprintf(stderr, "%s.%s: %s\n", t->name, f.key, uhpc_error_message());
        assert_int_equal(rc, 0);
        if (f.type == UHPC_CFG_DOUBLE) {
            double got;
            memcpy(&got, dst + f.offset, sizeof got);
            assert_true(got == v);
        } else if (f.type == UHPC_CFG_INT || f.type == UHPC_CFG_BOOL) {
            int got;
            memcpy(&got, dst + f.offset, sizeof got);
            assert_int_equal(got, f.type == UHPC_CFG_BOOL ? 1 : (int)v);
        } else {
            assert_string_equal((char *)dst + f.offset, s);
        }
        /* nothing written outside the field */
        for (size_t b = 0; b < t->dst_size + GUARD; b++)
            if (b < f.offset || b >= f.offset + w) {
                if (dst[b] != ref[b])
                    fprintf(stderr, "%s.%s wrote byte %zu (offset %zu, width %zu, struct %zu)\n",
                            t->name, f.key, b, f.offset, w, t->dst_size);
                assert_int_equal(dst[b], ref[b]);
            }
        if (f.type == UHPC_CFG_STRING) {
            /* one character more than the storage holds: refused, named, nothing written */
            s = realloc(s, f.size + 2);
            memset(s, 'y', f.size);
            s[f.size] = 0;
            json_object_set_new(o, f.key, json_string(s));
            memcpy(ref, dst, t->dst_size + GUARD);
            uhpc_error_clear();
            assert_int_equal(uhpc_cfg_apply(o, "t.json", "w", &f, 1, dst), -1);
            assert_int_equal(uhpc_status_exit_code(uhpc_error_code()), 2);
            assert_non_null(strstr(uhpc_error_message(), f.key));
            assert_non_null(strstr(uhpc_error_message(), "at most"));
            assert_memory_equal(dst, ref, t->dst_size + GUARD);
        }
        json_decref(o);
        free(s);
        free(dst);
        free(ref);
    }
}

static void run_all(const uhpc_cfg_table *(*get)(size_t *))
{
    size_t n = 0;
    const uhpc_cfg_table *t = get(&n);
    assert_true(n > 0);
    for (size_t i = 0; i < n; i++) {
        fprintf(stderr, "table %s: %zu keys\n", t[i].name, t[i].nfields);
        check_table(&t[i]);
    }
}

static void test_packfile(void **st)
{
    (void)st;
    run_all(uhpc_packfile_cfg_tables);
}
static void test_damage_map(void **st)
{
    (void)st;
    run_all(uhpc_damage_map_cfg_tables);
}
static void test_runner(void **st)
{
    (void)st;
    run_all(uhpc_runner_cfg_tables);
}
static void test_pipeline(void **st)
{
    (void)st;
    run_all(uhpc_pipeline_cfg_tables);
}
static void test_params(void **st)
{
    (void)st;
    run_all(uhpc_params_cfg_tables);
}

/* an INT key beyond int: refused, not truncated */
static void test_int_overflow(void **st)
{
    (void)st;
    uhpc_cfg_field f = {"n", UHPC_CFG_INT, 0, 0, INFINITY, 0, 0, "", "", 0};
    int dst = 7;
    json_t *o = json_pack("{sI}", "n", (json_int_t)1 << 40);
    uhpc_error_clear();
    assert_int_equal(uhpc_cfg_apply(o, "t.json", "", &f, 1, &dst), -1);
    assert_non_null(strstr(uhpc_error_message(), "does not fit"));
    assert_int_equal(dst, 7);
    json_decref(o);
}

/* the pack file's "generator" has its own storage: a 40-character value is refused with a
 * message, and "random-network" after diameter_mm leaves diameter_mm and bond_cutoff intact */
static void test_packfile_generator(void **st)
{
    (void)st;
    char p[512];
    tu_path(p, sizeof p, "gen_pack.json");
    FILE *f = fopen(p, "w");
    fprintf(f, "{\"diameter_mm\": 0.5, \"bond_cutoff\": 1.4, \"generator\": \"random-network\","
               " \"seeds\": [1]}");
    fclose(f);
    uhpc_packfile pf;
    uhpc_error_clear();
    assert_int_equal(uhpc_packfile_load(p, &pf), 0);
    assert_true(pf.spec.diameter == 0.5e-3);
    assert_true(pf.spec.bond_cutoff == 1.4);
    f = fopen(p, "w");
    fprintf(f, "{\"generator\": \"%s\", \"seeds\": [1]}",
            "0123456789012345678901234567890123456789");
    fclose(f);
    uhpc_error_clear();
    assert_int_equal(uhpc_packfile_load(p, &pf), -1);
    assert_int_equal(uhpc_status_exit_code(uhpc_error_code()), 2);
    assert_non_null(strstr(uhpc_error_message(), "generator"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_packfile),
        cmocka_unit_test(test_damage_map),
        cmocka_unit_test(test_runner),
        cmocka_unit_test(test_pipeline),
        cmocka_unit_test(test_params),
        cmocka_unit_test(test_int_overflow),
        cmocka_unit_test(test_packfile_generator),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
