/* uhpc_export_grains: a packed scene's grains written as binary STL and read back with the
 * project's own mesh reader (CGAL, one shell per grain): every shell encloses the volume stored
 * in /grains/volume and lies where /grains/position says. Bad input (no /grains, a library
 * without the recorded meshes) fails naming the file and leaves no output. */
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/export.h"
#include "uhpc/geometry.h"
#include "uhpc/h5util.h"

#include <math.h>
#include <stdint.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static const uhpc_mesh_opts MM = {.unit = 1e-3};

static const char *grains_dir(char *buf, size_t n)
{
    const char *src = getenv("UHPC_SOURCE");
    snprintf(buf, n, "%s/data/grains", src ? src : ".");
    return buf;
}

struct gctx {
    const uhpc_pack_report *r;
    const uhpc_scene *s;
    const uhpc_mesh *lib;
    size_t nlib;
};
static int gwrite(int64_t f, void *ctx, const char *path)
{
    const struct gctx *c = ctx;
    return uhpc_grains_write_h5(f, path, &c->r->grains, c->s, c->lib, c->nlib);
}

/* a small packed cylinder with its /grains; *ng = grains placed */
static void pack_small(const char *path, int surface, size_t *ng)
{
    char dir[1024];
    const char *paths[1] = {grains_dir(dir, sizeof dir)};
    uhpc_mesh *lib = NULL;
    size_t nlib = 0;
    uhpc_error_clear();
    assert_int_equal(uhpc_mesh_library_load(paths, 1, &MM, &lib, &nlib), 0);
    uhpc_pack_spec sp;
    uhpc_pack_defaults(&sp);
    assert_int_equal(uhpc_pack_preset(&sp, "small"), 0);
    sp.dims[0] = 6e-3;
    sp.dims[1] = 8e-3;
    sp.fraction = 0.30;
    sp.surface = surface;
    sp.seed = 5;
    uhpc_scene s;
    uhpc_pack_report r;
    int rc = uhpc_pack_build(&sp, lib, nlib, &s, &r);
    if (rc)
        fprintf(stderr, "%s\n", uhpc_error_message());
    assert_int_equal(rc, 0);
    struct gctx c = {&r, &s, lib, nlib};
    assert_int_equal(uhpc_scene_write_ext(&s, path, gwrite, &c), 0);
    *ng = r.grains.n;
    uhpc_pack_report_free(&r);
    uhpc_scene_free(&s);
    uhpc_mesh_library_free(lib, nlib);
}

static void read_grains(const char *path, size_t n, double *vol, double *pos)
{
    hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    assert_true(f >= 0);
    assert_int_equal(uhpc_h5_read(f, "grains/volume", H5T_NATIVE_DOUBLE, n, 0, vol, path), 0);
    assert_int_equal(uhpc_h5_read(f, "grains/position", H5T_NATIVE_DOUBLE, n, 3, pos, path), 0);
    H5Fclose(f);
}

static void check_stl(int surface, const char *tag)
{
    char scene[1024], stl[1024], dir[1024], name[64];
    snprintf(name, sizeof name, "ge_%s.h5", tag);
    tu_path(scene, sizeof scene, name);
    snprintf(name, sizeof name, "ge_%s.stl", tag);
    tu_path(stl, sizeof stl, name);
    size_t n = 0;
    pack_small(scene, surface, &n);
    assert_true(n >= 5);
    const char *meshes[1] = {grains_dir(dir, sizeof dir)};
    uhpc_grains_export_info info;
    uhpc_error_clear();
    int rc = uhpc_export_grains(scene, meshes, 1, &MM, stl, UHPC_GRAINS_STL, &info);
    if (rc)
        fprintf(stderr, "%s\n", uhpc_error_message());
    assert_int_equal(rc, 0);
    assert_int_equal(info.grains, n);
    double *vol = malloc(n * sizeof *vol), *pos = malloc(3 * n * sizeof *pos);
    read_grains(scene, n, vol, pos);
    /* the STL is metres: read it as such, each shell a mesh of its own */
    uhpc_mesh_opts m1 = {.unit = 1.0, .split_shells = 1};
    uhpc_mesh *sh = NULL;
    size_t ns = 0;
    rc = uhpc_mesh_load_shells(stl, &m1, &sh, &ns);
    if (rc)
        fprintf(stderr, "%s\n", uhpc_error_message());
    assert_int_equal(rc, 0);
    assert_int_equal(ns, n);
    /* shells come in the reader's order: each is the grain whose centroid it holds */
    int *used = calloc(n, sizeof *used);
    double worst = 0;
    size_t tri = 0;
    for (size_t k = 0; k < ns; k++) {
        size_t best = 0;
        double dbest = INFINITY;
        for (size_t i = 0; i < n; i++) {
            double d =
                hypot(hypot(sh[k].centroid[0] - pos[3 * i], sh[k].centroid[1] - pos[3 * i + 1]),
                      sh[k].centroid[2] - pos[3 * i + 2]);
            if (d < dbest)
                dbest = d, best = i;
        }
        assert_false(used[best]);
        used[best] = 1;
        assert_true(dbest < 1e-6 * cbrt(vol[best]) + 1e-9);
        double rel = fabs(sh[k].volume - vol[best]) / vol[best];
        worst = fmax(worst, rel);
        assert_true(rel <= 1e-6);
        tri += sh[k].nf;
        uhpc_mesh_free(&sh[k]);
    }
    assert_int_equal(tri, info.triangles);
    printf("%s: %zu grains, largest relative volume difference %.3g\n", tag, n, worst);
    free(sh);
    free(used);
    free(vol);
    free(pos);
}

static void test_stl_cast(void **st)
{
    (void)st;
    check_stl(UHPC_SURFACE_CAST, "cast");
}

/* cut: grains cross the specimen surface; the export holds them whole */
static void test_stl_cut(void **st)
{
    (void)st;
    check_stl(UHPC_SURFACE_CUT, "cut");
}

static int exists(const char *p)
{
    struct stat s;
    return stat(p, &s) == 0;
}

static void test_bad_input(void **st)
{
    (void)st;
    char scene[1024], plain[1024], out[1024], one[1024], dir[1024], src[1200];
    tu_path(scene, sizeof scene, "ge_cast.h5"); /* from test_stl_cast */
    tu_path(plain, sizeof plain, "ge_plain.h5");
    tu_path(out, sizeof out, "ge_bad.stl");
    unlink(out);
    const char *meshes[1] = {grains_dir(dir, sizeof dir)};
    /* a scene without /grains */
    uhpc_scene s;
    assert_int_equal(uhpc_scene_alloc(&s, 1, 0), 0);
    uhpc_scene_default_materials(&s);
    s.radius[0] = 1e-4;
    s.pos[2] = 0.5e-3;
    s.dims[0] = s.dims[1] = 1e-3;
    s.z_top = 1e-3;
    uhpc_error_clear();
    int rc = uhpc_scene_write(&s, plain);
    if (rc)
        fprintf(stderr, "%s\n", uhpc_error_message());
    assert_int_equal(rc, 0);
    uhpc_scene_free(&s);
    uhpc_error_clear();
    assert_int_equal(uhpc_export_grains(plain, meshes, 1, &MM, out, UHPC_GRAINS_STL, NULL), -1);
    assert_non_null(strstr(uhpc_error_message(), plain));
    assert_non_null(strstr(uhpc_error_message(), "no /grains"));
    assert_false(exists(out));
    /* a library lacking two of the three recorded meshes */
    tu_path(one, sizeof one, "ge_one");
    mkdir(one, 0755);
    snprintf(src, sizeof src, "%s/MA118C-5-fine-anm-00019.stl", dir);
    char dst[1200], *data = NULL;
    size_t nbytes = 0;
    snprintf(dst, sizeof dst, "%s/MA118C-5-fine-anm-00019.stl", one);
    assert_int_equal(uhpc_read_file(src, &data, &nbytes), 0);
    assert_int_equal(uhpc_write_file_atomic(dst, data, nbytes), 0);
    free(data);
    const char *few[1] = {one};
    uhpc_error_clear();
    assert_int_equal(uhpc_export_grains(scene, few, 1, &MM, out, UHPC_GRAINS_VTU, NULL), -1);
    assert_int_equal(uhpc_error_code(), UHPC_ENOTFOUND);
    assert_non_null(strstr(uhpc_error_message(), scene));
    assert_non_null(strstr(uhpc_error_message(), "is not among the meshes given"));
    assert_false(exists(out));
    /* the right files in other units: another solid, refused */
    uhpc_mesh_opts um = {.unit = 1e-6};
    uhpc_error_clear();
    assert_int_equal(uhpc_export_grains(scene, meshes, 1, &um, out, UHPC_GRAINS_STL, NULL), -1);
    assert_non_null(strstr(uhpc_error_message(), "--mesh-units"));
    assert_false(exists(out));
}

int main(void)
{
    uhpc_quiet = 1;
    const struct CMUnitTest t[] = {cmocka_unit_test(test_stl_cast), cmocka_unit_test(test_stl_cut),
                                   cmocka_unit_test(test_bad_input)};
    return cmocka_run_group_tests(t, NULL, NULL);
}
