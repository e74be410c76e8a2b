/* Mesh reading/checking (CGAL), point-in-mesh and voxelization against analytic volumes. */
#include "meshgen.h"
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/geometry.h"

#include <gsl/gsl_rng.h>
#include <string.h>

static const uhpc_mesh_opts MM = {1e-3, 0}, M1 = {1.0, 0};

static uhpc_mesh from(const tmesh *t, const uhpc_mesh_opts *o)
{
    uhpc_mesh m;
    int rc = uhpc_mesh_from_triangles("test", t->v, t->nv, t->f, t->nf, o, &m);
    if (rc)
        fprintf(stderr, "%s\n", uhpc_error_message());
    assert_int_equal(rc, 0);
    return m;
}

/* voxelized volume on a grid of edge h covering the mesh bounding box */
static double vox_volume(const uhpc_mesh *m, double h)
{
    uhpc_voxel_grid g;
    g.h = h;
    for (int k = 0; k < 3; k++) {
        g.origin[k] = m->lo[k] - 2 * h;
        g.n[k] = (int)ceil((m->hi[k] - m->lo[k]) / h) + 4;
    }
    uint8_t *vox = calloc((size_t)g.n[0] * g.n[1] * g.n[2], 1);
    size_t cnt = 0;
    assert_int_equal(uhpc_mesh_voxelize(m, NULL, &g, vox, 1, &cnt), 0);
    size_t check = 0;
    for (size_t i = 0; i < (size_t)g.n[0] * g.n[1] * g.n[2]; i++)
        check += vox[i];
    assert_int_equal(check, cnt);
    free(vox);
    return cnt * h * h * h;
}

static void test_analytic_volumes(void **st)
{
    (void)st;
    /* cube 2 x 3 x 4, offset so that voxel centres are not on the faces */
    tmesh c = tm_box(0.013, -0.21, 0.37, 2.013, 2.79, 4.37);
    uhpc_mesh m = from(&c, &M1);
    assert_true(fabs(m.volume - 24.0) < 1e-12);
    assert_true(fabs(vox_volume(&m, 0.02) - 24.0) / 24.0 < 0.01);
    uhpc_mesh_free(&m);
    tm_free(&c);
    /* sphere R = 1 (icosphere level 5: 20480 faces); analytic 4/3 pi R^3 */
    tmesh s = tm_sphere(1.0, 5);
    m = from(&s, &M1);
    double va = 4.0 / 3.0 * M_PI;
    assert_true(fabs(m.volume - tm_volume(&s)) < 1e-9);
    assert_true(fabs(m.volume - va) / va < 0.002);
    double vv = vox_volume(&m, 0.02);
    assert_true(fabs(vv - va) / va < 0.01);
    for (int k = 0; k < 3; k++)
        assert_true(fabs(m.centroid[k]) < 1e-9);
    assert_true(fabs(m.eq_diameter - 2.0) < 0.01);
    uhpc_mesh_free(&m);
    tm_free(&s);
    /* non-convex torus R = 2, r = 0.7; analytic 2 pi^2 R r^2 */
    tmesh t = tm_torus(2.0, 0.7, 256, 128);
    m = from(&t, &M1);
    va = 2 * M_PI * M_PI * 2.0 * 0.49;
    assert_true(fabs(m.volume - va) / va < 0.002);
    vv = vox_volume(&m, 0.02);
    assert_true(fabs(vv - va) / va < 0.01);
    uhpc_mesh_free(&m);
    tm_free(&t);
}

/* the voxelizer must agree with CGAL's Side_of_triangle_mesh at every voxel centre */
static void test_voxelize_matches_cgal(void **st)
{
    (void)st;
    tmesh t = tm_torus(2.0, 0.7, 96, 48);
    uhpc_mesh m = from(&t, &M1);
    /* a rotated, scaled, shifted copy: exercises the affine map */
    double a = 0.3, T[12] = {1.5 * cos(a), -1.5 * sin(a), 0,    1.5 * sin(a), 1.5 * cos(a), 0, 0, 0,
                             1.5,          0.1,           -0.2, 0.05};
    uhpc_voxel_grid g = {{-5, -5, -1.5}, 0.1, {100, 100, 30}};
    size_t nt = 100 * 100 * 30, cnt = 0;
    uint8_t *vox = calloc(nt, 1), *in = malloc(nt);
    double *pts = malloc(3 * nt * sizeof(double)), Ti[12];
    assert_int_equal(uhpc_mesh_voxelize(&m, T, &g, vox, 1, &cnt), 0);
    assert_int_equal(uhpc_affine_invert(T, Ti), 0);
    for (size_t id = 0; id < nt; id++) {
        size_t i = id % 100, j = (id / 100) % 100, k = id / 10000;
        double x[3] = {g.origin[0] + (i + 0.5) * g.h, g.origin[1] + (j + 0.5) * g.h,
                       g.origin[2] + (k + 0.5) * g.h};
        uhpc_affine_apply(Ti, x, pts + 3 * id);
    }
    assert_int_equal(uhpc_mesh_contains(&m, pts, nt, in), 0);
    size_t diff = 0;
    for (size_t id = 0; id < nt; id++)
        diff += vox[id] != in[id];
    assert_true(cnt > 10000);
    assert_int_equal(diff, 0);
    free(vox);
    free(in);
    free(pts);
    uhpc_mesh_free(&m);
    tm_free(&t);
}

/* point-in-mesh on a non-convex shape, against the analytic torus */
static void test_point_in_torus(void **st)
{
    (void)st;
    tmesh t = tm_torus(2.0, 0.7, 128, 64);
    uhpc_mesh m = from(&t, &M1);
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    enum { N = 20000 };
    double *p = malloc(3 * N * sizeof(double));
    uint8_t *in = malloc(N);
    for (int i = 0; i < N; i++)
        for (int k = 0; k < 3; k++)
            p[3 * i + k] = (gsl_rng_uniform(r) * 2 - 1) * (k < 2 ? 3.0 : 1.0);
    assert_int_equal(uhpc_mesh_contains(&m, p, N, in), 0);
    int checked = 0, centre_hole = 0;
    for (int i = 0; i < N; i++) {
        double rho = sqrt(p[3 * i] * p[3 * i] + p[3 * i + 1] * p[3 * i + 1]);
        double dist = sqrt((rho - 2) * (rho - 2) + p[3 * i + 2] * p[3 * i + 2]) - 0.7;
        if (fabs(dist) < 0.01) /* within the tessellation error of the surface */
            continue;
        checked++;
        assert_int_equal(in[i], dist < 0);
        if (rho < 1.0 && in[i] == 0)
            centre_hole++; /* the hole of the torus is outside: non-convexity exercised */
    }
    assert_true(checked > 19000);
    assert_true(centre_hole > 100);
    free(p);
    free(in);
    gsl_rng_free(r);
    uhpc_mesh_free(&m);
    tm_free(&t);
}

/* every supported file format gives the same mesh; units are applied */
static void test_file_formats(void **st)
{
    (void)st;
    tmesh s = tm_sphere(1.0, 3); /* radius 1 mm */
    double vref = tm_volume(&s) * 1e-9;
    const char *names[] = {"sph.off", "sph_ascii.stl", "sph_bin.stl", "sph.obj", "sph.ply"};
    for (int k = 0; k < 5; k++) {
        char path[1024];
        tu_path(path, sizeof path, names[k]);
        int w = k == 0   ? tm_write_off(&s, path)
                : k == 1 ? tm_write_stl_ascii(&s, path)
                : k == 2 ? tm_write_stl_binary(&s, path, -1)
                : k == 3 ? tm_write_obj(&s, path)
                         : tm_write_ply(&s, path);
        assert_int_equal(w, 0);
        uhpc_mesh m;
        int rc = uhpc_mesh_load(path, &MM, &m);
        if (rc)
            fprintf(stderr, "%s\n", uhpc_error_message());
        assert_int_equal(rc, 0);
        assert_int_equal(m.nf, s.nf);
        assert_int_equal(m.nv, s.nv); /* STL corners merged back into shared vertices */
        double tolr = k == 1 || k == 2 ? 1e-6 : 1e-12; /* STL: float / 9 digits */
        assert_true(fabs(m.volume - vref) / vref < tolr);
        assert_false(m.reversed);
        uhpc_mesh_free(&m);
        remove(path);
    }
    /* um units: 1000 um = 1 mm */
    char path[1024];
    tu_path(path, sizeof path, "sph_um.off");
    tmesh big = tm_sphere(1000.0, 2);
    tm_write_off(&big, path);
    uhpc_mesh m;
    uhpc_mesh_opts um = {1e-6, 0};
    assert_int_equal(uhpc_mesh_load(path, &um, &m), 0);
    assert_true(fabs(m.volume - tm_volume(&big) * 1e-18) / m.volume < 1e-12);
    uhpc_mesh_free(&m);
    remove(path);
    tm_free(&big);
    tm_free(&s);
}

/* icosphere (k subdivisions) whose vertex 0 is moved 5 % outside the vertex of distance rank
 * 6 * far from it: the faces around it fold over their neighbours (a self-intersection) */
static tmesh folded_sphere(int k, int far)
{
    tmesh s = tm_sphere(1.0, k);
    double th = 0, *d = malloc(s.nv * sizeof *d);
    for (size_t i = 0; i < s.nv; i++) {
        double dx = s.v[3 * i] - s.v[0], dy = s.v[3 * i + 1] - s.v[1], dz = s.v[3 * i + 2] - s.v[2];
        d[i] = dx * dx + dy * dy + dz * dz;
    }
    size_t best = 0;
    for (int r = 0; r < 6 * far; r++) {
        double bd = 1e9;
        for (size_t i = 1; i < s.nv; i++)
            if (d[i] > th && d[i] < bd)
                bd = d[i], best = i;
        th = bd;
    }
    for (int c = 0; c < 3; c++)
        s.v[c] = 1.05 * s.v[3 * best + c];
    free(d);
    return s;
}

static int expect_load_error(const char *path, const uhpc_mesh_opts *o, const char *needle)
{
    uhpc_mesh m;
    uhpc_error_clear();
    int rc = uhpc_mesh_load(path, o, &m);
    if (rc == 0) {
        uhpc_mesh_free(&m);
        fprintf(stderr, "%s: loaded, expected an error containing \"%s\"\n", path, needle);
        return 0;
    }
    if (!strstr(uhpc_error_message(), needle) || !strstr(uhpc_error_message(), path)) {
        fprintf(stderr, "message \"%s\" lacks \"%s\" or the path\n", uhpc_error_message(), needle);
        return 0;
    }
    assert_int_equal(uhpc_status_exit_code(uhpc_error_code()), 2);
    return 1;
}

static void test_bad_meshes(void **st)
{
    (void)st;
    char path[1024];
    /* open: a cube without its top two triangles */
    tmesh c = tm_box(0, 0, 0, 1, 1, 1);
    tmesh open = c;
    open.nf = 10;
    open.f = malloc(30 * sizeof(int32_t));
    memcpy(open.f, c.f, 6 * sizeof(int32_t));
    memcpy(open.f + 6, c.f + 12, 24 * sizeof(int32_t));
    open.v = malloc(24 * sizeof(double));
    memcpy(open.v, c.v, 24 * sizeof(double));
    tu_path(path, sizeof path, "open.off");
    tm_write_off(&open, path);
    assert_true(expect_load_error(path, &MM, "open"));
    remove(path);
    tm_free(&open);
    /* inside-out: documented repair = faces reversed, positive volume */
    tmesh inv = tm_box(0, 0, 0, 1, 2, 3);
    for (size_t t = 0; t < inv.nf; t++) {
        int32_t x = inv.f[3 * t + 1];
        inv.f[3 * t + 1] = inv.f[3 * t + 2];
        inv.f[3 * t + 2] = x;
    }
    assert_true(tm_volume(&inv) < 0);
    tu_path(path, sizeof path, "inside_out.off");
    tm_write_off(&inv, path);
    uhpc_mesh m;
    assert_int_equal(uhpc_mesh_load(path, &M1, &m), 0);
    assert_true(m.reversed);
    assert_true(fabs(m.volume - 6.0) < 1e-12);
    uhpc_mesh_free(&m);
    remove(path);
    tm_free(&inv);
    /* inconsistent orientation: one face flipped -> made consistent (and outward) */
    tmesh one = tm_box(0, 0, 0, 1, 1, 1);
    int32_t x = one.f[1];
    one.f[1] = one.f[2];
    one.f[2] = x;
    tu_path(path, sizeof path, "one_flipped.off");
    tm_write_off(&one, path);
    assert_int_equal(uhpc_mesh_load(path, &M1, &m), 0);
    assert_true(m.reoriented);
    assert_true(fabs(m.volume - 1.0) < 1e-12);
    uhpc_mesh_free(&m);
    remove(path);
    tm_free(&one);
    /* two overlapping cubes in one file are two shells: refused naming the count; with
     * split_shells each is a mesh of its own (unit volume) */
    tmesh a = tm_box(0, 0, 0, 1, 1, 1), b = tm_box(0.5, 0.5, 0.5, 1.5, 1.5, 1.5);
    tmesh two = {16, 24, malloc(48 * sizeof(double)), malloc(72 * sizeof(int32_t))};
    memcpy(two.v, a.v, 24 * sizeof(double));
    memcpy(two.v + 24, b.v, 24 * sizeof(double));
    memcpy(two.f, a.f, 36 * sizeof(int32_t));
    for (int i = 0; i < 36; i++)
        two.f[36 + i] = b.f[i] + 8;
    tu_path(path, sizeof path, "twoshells.off");
    tm_write_off(&two, path);
    assert_true(expect_load_error(path, &M1, "mesh has 2 shells"));
    {
        uhpc_mesh_opts sp = {1.0, 0, 0, 1};
        uhpc_mesh *ms;
        size_t nms;
        assert_int_equal(uhpc_mesh_load_shells(path, &sp, &ms, &nms), 0);
        assert_int_equal(nms, 2);
        for (size_t i = 0; i < nms; i++) {
            assert_true(fabs(ms[i].volume - 1.0) < 1e-12);
            assert_int_equal(ms[i].shell, (int)i + 1);
            uhpc_mesh_free(&ms[i]);
        }
        free(ms);
    }
    remove(path);
    tm_free(&two);
    /* self-intersecting, one shell: a cube whose corner (1,1,1) is pushed through the bottom
     * face; refused, and beyond what CGAL's repair can fix */
    tmesh pc = tm_box(0, 0, 0, 1, 1, 1);
    pc.v[18] = 0.6, pc.v[19] = 0.6, pc.v[20] = -0.3;
    tu_path(path, sizeof path, "selfx.off");
    tm_write_off(&pc, path);
    assert_true(expect_load_error(path, &M1, "self-intersects"));
    uhpc_mesh_opts rep = {1.0, 1, 0, 0}, repf = {1.0, 1, 1, 0};
    assert_true(expect_load_error(path, &rep, "CGAL could not repair it"));
    remove(path);
    tm_free(&pc);
    /* icospheres with one vertex moved 5 % outside another's place, folding the surface over
     * itself: CGAL's repair changes the enclosed volume by +2.7 % (refused without force) and
     * -0.4 % (accepted); the change reported is the input's enclosed volume against the
     * repaired mesh's */
    for (int c = 0; c < 2; c++) {
        tmesh sph = folded_sphere(c == 0 ? 1 : 2, c == 0 ? 2 : 4);
        double v_in = fabs(tm_volume(&sph));
        tu_path(path, sizeof path, "fold.off");
        tm_write_off(&sph, path);
        assert_true(expect_load_error(path, &M1, "self-intersects"));
        uhpc_error_clear();
        int r1 = uhpc_mesh_load(path, &rep, &m);
        if (c == 0) {
            assert_int_equal(r1, -1);
            assert_non_null(strstr(uhpc_error_message(), "changes the volume by +"));
            assert_non_null(strstr(uhpc_error_message(), "--force"));
        } else {
            assert_int_equal(r1, 0);
            uhpc_mesh_free(&m);
        }
        assert_int_equal(uhpc_mesh_load(path, &repf, &m), 0);
        assert_true(m.self_intersections_repaired);
        assert_true(fabs(m.repair_volume_change - (m.volume - v_in) / v_in) < 1e-9);
        assert_true(c == 0 ? m.repair_volume_change > 0.01 : fabs(m.repair_volume_change) < 0.01);
        uhpc_mesh_free(&m);
        remove(path);
        tm_free(&sph);
    }
    /* non-manifold: the two cubes sharing only the edge x = 1, y = 1 */
    tmesh e = tm_box(1, 1, 0, 2, 2, 1);
    tmesh nm = {16, 24, malloc(48 * sizeof(double)), malloc(72 * sizeof(int32_t))};
    memcpy(nm.v, a.v, 24 * sizeof(double));
    memcpy(nm.v + 24, e.v, 24 * sizeof(double));
    memcpy(nm.f, a.f, 36 * sizeof(int32_t));
    for (int i = 0; i < 36; i++)
        nm.f[36 + i] = e.f[i] + 8;
    tu_path(path, sizeof path, "nonmanifold.off");
    tm_write_off(&nm, path);
    assert_true(expect_load_error(path, &M1, "not manifold"));
    remove(path);
    tm_free(&nm);
    tm_free(&e);
    tm_free(&a);
    tm_free(&b);
    /* empty file, and a file with no faces */
    tu_path(path, sizeof path, "empty.stl");
    FILE *f = fopen(path, "w");
    fclose(f);
    assert_true(expect_load_error(path, &MM, "empty"));
    remove(path);
    tu_path(path, sizeof path, "nofaces.off");
    f = fopen(path, "w");
    fprintf(f, "OFF\n0 0 0\n");
    fclose(f);
    assert_true(expect_load_error(path, &MM, "empty"));
    remove(path);
    /* NaN coordinate in a binary STL */
    tu_path(path, sizeof path, "nan.stl");
    tm_write_stl_binary(&c, path, 3);
    assert_true(expect_load_error(path, &MM, "NaN"));
    remove(path);
    /* degenerate (zero-area, collinear) face: refused with a message naming it */
    tu_path(path, sizeof path, "degenerate.off");
    FILE *o = fopen(path, "w");
    fprintf(o, "OFF\n4 4 0\n0 0 0\n1 0 0\n2 0 0\n0 1 0\n3 0 1 2\n3 0 2 3\n3 0 3 1\n3 1 3 2\n");
    fclose(o);
    assert_true(expect_load_error(path, &MM, "degenerate"));
    remove(path);
    tm_free(&c);
    /* not a mesh */
    tu_path(path, sizeof path, "garbage.off");
    o = fopen(path, "w");
    fprintf(o, "this is not a mesh\n");
    fclose(o);
    assert_true(expect_load_error(path, &MM, "parse"));
    remove(path);
    assert_true(expect_load_error("/nonexistent/x.stl", &MM, "no such file"));
}

/* the micro-CT grains voxelize to their index.csv mesh volumes within 2 % */
static void test_vcctl_volumes(void **st)
{
    (void)st;
    char idx[1024], dir[1024];
    if (!tu_shared(idx, sizeof idx, "data/grains-vcctl/index.csv")) {
        skip();
        return;
    }
    snprintf(dir, sizeof dir, "%.*s", (int)(strrchr(idx, '/') - idx), idx);
    FILE *f = fopen(idx, "r");
    char line[2048];
    int n = 0;
    assert_non_null(fgets(line, sizeof line, f)); /* header */
    while (fgets(line, sizeof line, f)) {
        char name[256];
        char *c1 = strchr(line, ',');
        assert_non_null(c1);
        snprintf(name, sizeof name, "%.*s", (int)(c1 - line), line);
        char *c2 = strchr(c1 + 1, ',');
        double vref = atof(c2 + 1) * 1e-9; /* mesh_volume_mm3 */
        char path[2048];
        snprintf(path, sizeof path, "%s/%s", dir, name);
        uhpc_mesh m;
        int rc = uhpc_mesh_load(path, &MM, &m);
        if (rc)
            fprintf(stderr, "%s\n", uhpc_error_message());
        assert_int_equal(rc, 0);
        assert_false(m.reversed);
        /* the exact mesh volume agrees with the table to its printed 6 decimals */
        assert_true(fabs(m.volume - vref) < 1e-15 + 1e-6 * 1e-9);
        double vv = vox_volume(&m, m.eq_diameter / 40);
        if (fabs(vv - vref) / vref >= 0.02)
            fprintf(stderr, "%s: voxel volume %g vs %g\n", name, vv, vref);
        assert_true(fabs(vv - vref) / vref < 0.02);
        uhpc_mesh_free(&m);
        n++;
    }
    fclose(f);
    assert_true(n >= 20);
}

/* Independent inside test for a star-shaped grain: p is inside when the ray from the centroid
 * through p leaves the surface beyond p (Moeller-Trumbore ray/triangle intersection). */
static int star_inside(const uhpc_mesh *m, const double c[3], const double p[3])
{
    double d[3] = {p[0] - c[0], p[1] - c[1], p[2] - c[2]};
    double best = INFINITY;
    for (size_t t = 0; t < m->nf; t++) {
        const double *a = m->v + 3 * m->f[3 * t], *b = m->v + 3 * m->f[3 * t + 1],
                     *e = m->v + 3 * m->f[3 * t + 2];
        double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
        double e2[3] = {e[0] - a[0], e[1] - a[1], e[2] - a[2]};
        double h[3] = {d[1] * e2[2] - d[2] * e2[1], d[2] * e2[0] - d[0] * e2[2],
                       d[0] * e2[1] - d[1] * e2[0]};
        double det = e1[0] * h[0] + e1[1] * h[1] + e1[2] * h[2];
        if (fabs(det) < 1e-30)
            continue;
        double s[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        double u = (s[0] * h[0] + s[1] * h[1] + s[2] * h[2]) / det;
        if (u < 0 || u > 1)
            continue;
        double q[3] = {s[1] * e1[2] - s[2] * e1[1], s[2] * e1[0] - s[0] * e1[2],
                       s[0] * e1[1] - s[1] * e1[0]};
        double v = (d[0] * q[0] + d[1] * q[1] + d[2] * q[2]) / det;
        if (v < 0 || u + v > 1)
            continue;
        double tt = (e2[0] * q[0] + e2[1] * q[1] + e2[2] * q[2]) / det;
        if (tt > 0 && tt < best)
            best = tt;
    }
    return best > 1.0;
}

static void test_point_in_grain(void **st)
{
    (void)st;
    char path[1024];
    if (!tu_shared(path, sizeof path, "data/grains-vcctl/MA118C-5-fine-anm-00105.stl")) {
        skip();
        return;
    }
    uhpc_mesh m;
    assert_int_equal(uhpc_mesh_load(path, &MM, &m), 0);
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    enum { N = 3000 };
    double *p = malloc(3 * N * sizeof(double));
    uint8_t *in = malloc(N);
    for (int i = 0; i < N; i++)
        for (int k = 0; k < 3; k++)
            p[3 * i + k] = m.lo[k] + gsl_rng_uniform(r) * (m.hi[k] - m.lo[k]);
    assert_int_equal(uhpc_mesh_contains(&m, p, N, in), 0);
    int nin = 0;
    for (int i = 0; i < N; i++) {
        assert_int_equal(in[i], star_inside(&m, m.centroid, p + 3 * i));
        nin += in[i];
    }
    assert_true(nin > N / 10 && nin < N - N / 10);
    free(p);
    free(in);
    gsl_rng_free(r);
    uhpc_mesh_free(&m);
}

/* exact mesh-mesh intersection under affine maps, against boxes whose overlap is known */
static void test_do_intersect(void **st)
{
    (void)st;
    tmesh c = tm_box(0, 0, 0, 1, 1, 1);
    tmesh s = tm_sphere(0.5, 2);
    uhpc_mesh a = from(&c, &M1), b = from(&s, &M1);
    double I[12] = {1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};
    double T[12];
    memcpy(T, I, sizeof T);
    int x;
    struct {
        double tx, scale;
        int expect;
    } cases[] = {{0.5, 1, 1},   /* sphere centred in the cube: surfaces cross */
                 {0.5, 0.5, 1}, /* small sphere inside the cube: containment */
                 {2.0, 1, 0},   /* far apart */
                 {1.52, 1, 0},  /* just apart (gap 0.02) */
                 {1.45, 1, 1}}; /* just overlapping */
    for (int k = 0; k < 5; k++) {
        memcpy(T, I, sizeof T);
        for (int i = 0; i < 9; i += 4)
            T[i] = cases[k].scale;
        T[9] = cases[k].tx;
        T[10] = T[11] = 0.5;
        assert_int_equal(uhpc_mesh_do_intersect(&a, NULL, &b, T, &x), 0);
        assert_int_equal(x, cases[k].expect);
        assert_int_equal(uhpc_mesh_do_intersect(&b, T, &a, NULL, &x), 0);
        assert_int_equal(x, cases[k].expect);
    }
    /* big cube around the small sphere the other way round (containment of the second) */
    double big[12] = {4, 0, 0, 0, 4, 0, 0, 0, 4, -1.5, -1.5, -1.5};
    memcpy(T, I, sizeof T);
    T[9] = T[10] = T[11] = 0.5;
    assert_int_equal(uhpc_mesh_do_intersect(&a, big, &b, T, &x), 0);
    assert_int_equal(x, 1);
    uhpc_mesh_free(&a);
    uhpc_mesh_free(&b);
    tm_free(&c);
    tm_free(&s);
}

int main(int argc, char **argv)
{
    uhpc_quiet = 1;
    if (argc > 1) /* run one test by name */
        cmocka_set_test_filter(argv[1]);
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_analytic_volumes), cmocka_unit_test(test_voxelize_matches_cgal),
        cmocka_unit_test(test_point_in_torus),   cmocka_unit_test(test_file_formats),
        cmocka_unit_test(test_bad_meshes),       cmocka_unit_test(test_vcctl_volumes),
        cmocka_unit_test(test_point_in_grain),   cmocka_unit_test(test_do_intersect),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
