/* Hostile scene files: each case rewrites one object of a valid scene the way another writer
 * (h5py, a buggy tool, an attacker) could, and checks the reader refuses it with UHPC_EFORMAT
 * (exit 2) and a message naming the object, or reads it correctly. Before the checked HDF5
 * reading layer, the array attributes and rank-5 datasets overflowed fixed buffers (SIGSEGV),
 * and the unallocated 2^27-row dataset was allocated (1.6 GB) before any check. */
#include "hostile/hostile.h"
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/h5util.h"
#include "uhpc/scene.h"

#include <math.h>
#include <string.h>
#include <unistd.h>

static char g_path[512];

/* the small lattice every test here starts from */
static void small_lattice(uhpc_scene *s)
{
    uhpc_lattice_spec ls = {.shape = UHPC_SPECIMEN_PRISM,
                            .dims = {2e-3, 1.5e-3, 3e-3},
                            .diameter = 0.5e-3,
                            .bond_ratio = 0.8};
    assert_int_equal(uhpc_scene_lattice(s, &ls), 0);
}

static void fresh_scene(void)
{
    uhpc_scene s;
    small_lattice(&s);
    tu_path(g_path, sizeof g_path, "hostile_scene.h5");
    assert_int_equal(uhpc_scene_write(&s, g_path), 0);
    uhpc_scene_free(&s);
    uhpc_h5_quiet();
}

/* read must fail with EFORMAT and a message containing every needle; the scene is left empty */
static void expect_refused(const char *n1, const char *n2)
{
    uhpc_scene r;
    uhpc_error_clear();
    int rc = uhpc_scene_read(&r, g_path);
    if (rc == 0)
        uhpc_scene_free(&r);
    assert_int_equal(rc, -1);
    hm_expect_message(g_path, n1, n2);
    assert_null(r.pos); /* nothing kept, nothing leaked */
    assert_null(r.bi);
}

static void test_array_attributes(void **st)
{
    (void)st;
    hid_t cs = H5Tcopy(H5T_C_S1);
    H5Tset_size(cs, 8);
    struct {
        const char *obj, *name;
        hid_t type;
    } c[] = {
        {"/", "format_version", H5T_NATIVE_LLONG},
        {"/", "format", cs},
        {"/specimen", "shape", cs},
        {"/specimen", "z_top", H5T_NATIVE_DOUBLE},
        {"/specimen", "dt", H5T_NATIVE_DOUBLE},
        {"/materials/particle_binder", "E", H5T_NATIVE_DOUBLE},
        {"/materials/bond_itz", "law", cs},
        {"/provenance", "command_line", cs},
        {"/provenance", "seed", H5T_NATIVE_LLONG},
    };
    for (size_t i = 0; i < sizeof c / sizeof c[0]; i++) {
        fresh_scene();
        assert_int_equal(hm_attr_array(g_path, c[i].obj, c[i].name, c[i].type, 200), 0);
        expect_refused(c[i].name, "shape 200");
    }
    H5Tclose(cs);
}

static void test_wrong_type_attributes(void **st)
{
    (void)st;
    fresh_scene();
    assert_int_equal(hm_attr_double(g_path, "/", "format_version", 1.0), 0);
    expect_refused("/format_version", "float");
    fresh_scene();
    assert_int_equal(hm_attr_int(g_path, "/specimen", "shape", 7), 0);
    expect_refused("/specimen/shape", "integer");
}

static void test_dataset_shapes(void **st)
{
    (void)st;
    hsize_t d5[5] = {16, 1, 1, 1, 1};
    fresh_scene();
    assert_int_equal(hm_dataset(g_path, "particles/radius", H5T_NATIVE_DOUBLE, 5, d5, 1), 0);
    expect_refused("/particles/radius", "rank 5");
    fresh_scene();
    hsize_t d3[3] = {72, 3, 2};
    assert_int_equal(hm_dataset(g_path, "particles/position", H5T_NATIVE_DOUBLE, 3, d3, 1), 0);
    expect_refused("/particles/position", "shape 72x3x2");
    fresh_scene();
    hsize_t d1[1] = {72};
    assert_int_equal(hm_dataset(g_path, "particles/position", H5T_NATIVE_DOUBLE, 1, d1, 1), 0);
    expect_refused("/particles/position", "expected shape Nx3");
    fresh_scene();
    hsize_t db[1] = {162};
    assert_int_equal(hm_dataset(g_path, "bonds/i", H5T_NATIVE_DOUBLE, 1, db, 1), 0);
    expect_refused("/bonds/i", "float");
    /* sizes the file does not hold are refused before anything is allocated */
    fresh_scene();
    hsize_t huge[1] = {1ULL << 27};
    assert_int_equal(hm_dataset(g_path, "particles/radius", H5T_NATIVE_DOUBLE, 1, huge, 0), 0);
    expect_refused("/particles/radius", "declares 134217728");
    fresh_scene();
    hsize_t over[1] = {1ULL << 40};
    assert_int_equal(hm_dataset(g_path, "bonds/i", H5T_NATIVE_INT32, 1, over, 0), 0);
    expect_refused("/bonds/i", "limit");
}

static void test_strings_of_any_padding(void **st)
{
    (void)st;
    /* h5py's np.bytes_("prism") is NUL-padded with no terminator: all 5 characters count */
    H5T_str_t pads[] = {H5T_STR_NULLPAD, H5T_STR_SPACEPAD, H5T_STR_NULLTERM};
    for (int k = 0; k < 3; k++) {
        fresh_scene();
        assert_int_equal(hm_attr_fixed_str(g_path, "/specimen", "shape", "prism", pads[k]), 0);
        assert_int_equal(hm_attr_fixed_str(g_path, "/", "format", "uhpc-scene", pads[k]), 0);
        uhpc_scene r;
        uhpc_error_clear();
        assert_int_equal(uhpc_scene_read(&r, g_path), 0);
        assert_int_equal(r.shape, UHPC_SPECIMEN_PRISM);
        uhpc_scene_free(&r);
    }
    /* variable-length UTF-8 strings (h5py's str) read the same */
    fresh_scene();
    assert_int_equal(hm_attr_vlen_str(g_path, "/specimen", "shape", "prism"), 0);
    assert_int_equal(hm_attr_vlen_str(g_path, "/materials/bond_binder", "law", "elastic"), 0);
    uhpc_scene r;
    uhpc_error_clear();
    assert_int_equal(uhpc_scene_read(&r, g_path), 0);
    assert_int_equal(r.shape, UHPC_SPECIMEN_PRISM);
    assert_string_equal(r.bmat[UHPC_BOND_BINDER].law, "elastic");
    uhpc_scene_free(&r);
    /* a string longer than its storage is refused, not truncated */
    fresh_scene();
    char longlaw[100];
    memset(longlaw, 'x', sizeof longlaw - 1);
    longlaw[sizeof longlaw - 1] = 0;
    assert_int_equal(hm_attr_vlen_str(g_path, "/materials/bond_binder", "law", longlaw), 0);
    expect_refused("/materials/bond_binder/law", "99 characters");
}

/* values a scene must not hold; before the validation table these ran with exit 0 (or, for
 * positions 1e308 and radius 1e-300, hit undefined float-to-integer casts in the cell list) */
static void test_values_out_of_range(void **st)
{
    (void)st;
    struct {
        const char *ds;
        hsize_t k;
        double v;
        const char *n1, *n2;
    } c[] = {
        {"specimen/dims", 0, NAN, "/specimen/dims[0]", "> 0"},
        {"specimen/dims", 1, 0.0, "/specimen/dims[1]", "> 0"},
        {"specimen/dims", 2, -1e-3, "/specimen/dims[2]", "> 0"},
        {"specimen/dims", 2, INFINITY, "/specimen/dims[2]", "1000 m"},
        {"bonds/L_init", 3, INFINITY, "/bonds/L_init[3]", "out of range"},
        {"bonds/d_init", 3, 0.0, "/bonds/d_init[3]", "out of range"},
        {"particles/clinker_ratio", 2, INFINITY, "/particles/clinker_ratio[2]", "or NaN"},
        {"particles/radius", 7, 1e-300, "/particles/radius[7]", "1e-09"},
        {"particles/position", 5, 1e308, "/particles/position[1]", "1000"},
        {"particles/phase", 4, 9, "particle 4 has phase 9", NULL},
        {"bonds/type", 4, 7, "bond 4 has type 7", NULL},
        {"bonds/i", 0, 5, "bond 0 joins particles 5 and 1", "i < j"},
    };
    for (size_t i = 0; i < sizeof c / sizeof c[0]; i++) {
        fresh_scene();
        assert_int_equal(hm_set_double(g_path, c[i].ds, c[i].k, c[i].v), 0);
        expect_refused(c[i].n1, c[i].n2);
    }
    /* the same pair bonded twice: the lattice's bond 0 joins particles 0 and 1 */
    fresh_scene();
    assert_int_equal(hm_set_double(g_path, "bonds/i", 1, 0), 0);
    assert_int_equal(hm_set_double(g_path, "bonds/j", 1, 1), 0);
    expect_refused("particles 0 and 1 are bonded twice", NULL);
    fresh_scene();
    assert_int_equal(hm_attr_double(g_path, "/materials/bond_binder", "E_b", NAN), 0);
    expect_refused("/materials/bond_binder E_b", "finite");
    fresh_scene();
    assert_int_equal(hm_attr_double(g_path, "/specimen", "dt", 1e-320), 0);
    expect_refused("dt", "1e-15");
    /* a scene without particles */
    uhpc_scene e;
    memset(&e, 0, sizeof e);
    e.z_top = 1;
    uhpc_error_clear();
    assert_int_equal(uhpc_scene_validate(&e, "empty"), -1);
    assert_non_null(strstr(uhpc_error_message(), "no particles"));
}

/* several repeated pairs: the message names the smallest (i, j), whatever the bond order */
static void test_duplicate_pairs(void **st)
{
    (void)st;
    uhpc_scene s;
    small_lattice(&s);
    assert_int_equal(uhpc_scene_validate(&s, "lat"), 0);
    size_t nb = s.nb;
    assert_true(nb > 10);
    /* two bonds of one particle p: (p, ja) and (p, jb) with ja < jb */
    int32_t p = -1, ja = -1, jb = -1;
    for (size_t a = 0; a < nb && p < 0; a++)
        for (size_t b = 0; b < nb; b++)
            if (b != a && s.bi[a] == s.bi[b] && s.bj[a] < s.bj[b]) {
                p = s.bi[a], ja = s.bj[a], jb = s.bj[b];
                break;
            }
    assert_true(p >= 0);
    /* the last two bonds repeat (p, jb) then (p, ja): (p, ja) is the smaller pair */
    s.bi[nb - 2] = p, s.bj[nb - 2] = jb;
    s.bi[nb - 1] = p, s.bj[nb - 1] = ja;
    char want[128];
    snprintf(want, sizeof want, "lat: particles %d and %d are bonded twice", p, ja);
    uhpc_error_clear();
    assert_int_equal(uhpc_scene_validate(&s, "lat"), -1);
    fprintf(stderr, "  refused: %s\n", uhpc_error_message());
    assert_string_equal(uhpc_error_message(), want);
    uhpc_scene_free(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_array_attributes),    cmocka_unit_test(test_wrong_type_attributes),
        cmocka_unit_test(test_dataset_shapes),      cmocka_unit_test(test_strings_of_any_padding),
        cmocka_unit_test(test_values_out_of_range), cmocka_unit_test(test_duplicate_pairs),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
