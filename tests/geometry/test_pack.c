/* Packing, grain placement, classification, bonds, binder field and the whole specimen. */
#include "meshgen.h"
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/geometry.h"
#include "uhpc/h5util.h"

#include <gsl/gsl_rng.h>
#include <string.h>
#include <tiffio.h>
#ifdef _OPENMP
#include <omp.h>
#endif

static const uhpc_mesh_opts M1 = {1.0, 0}, MM = {1e-3, 0};

/* ---- bond types on a hand-built two-grain case ----
 * 5 x 5 x 5 simple-cubic lattice of spacing d; grain A (a box) holds the x-layers 0 and 1,
 * grain B (another box) the layer 2, layers 3 and 4 are binder. With a creation distance of
 * 0.2 d only the face neighbours (surface gap 0) bond (face diagonals have gap 0.414 d).
 * By hand: x-bonds between layers, 25 per layer pair: 0-1 aggregate (A-A), 1-2 ITZ (A-B, two
 * grains), 2-3 ITZ (B-binder), 3-4 binder; in-layer bonds, 2 * 5 * 4 = 40 per layer: layers 0, 1
 * aggregate (80), layer 2 aggregate (40), layers 3, 4 binder (80).
 * Totals: binder 25 + 80 = 105, ITZ 25 + 25 = 50, aggregate 25 + 80 + 40 = 145. */
static void test_bond_types_two_grains(void **st)
{
    (void)st;
    const double d = 0.48e-3;
    uhpc_scene s;
    assert_int_equal(uhpc_scene_alloc(&s, 125, 0), 0);
    for (int k = 0; k < 5; k++)
        for (int j = 0; j < 5; j++)
            for (int i = 0; i < 5; i++) {
                size_t p = (size_t)(k * 5 + j) * 5 + i;
                s.pos[3 * p] = i * d;
                s.pos[3 * p + 1] = j * d;
                s.pos[3 * p + 2] = k * d;
                s.radius[p] = 0.5 * d;
            }
    s.z_bottom = -0.5 * d;
    s.z_top = 4.5 * d;
    tmesh box = tm_box(0, 0, 0, 1, 1, 1);
    uhpc_mesh unit;
    assert_int_equal(uhpc_mesh_from_triangles("unit box", box.v, box.nv, box.f, box.nf, &M1, &unit),
                     0);
    /* A: x in [-0.5, 1.5] d, B: x in [1.5, 2.5] d (touching A), y, z in [-0.5, 4.5] d */
    uhpc_grain g[2];
    memset(g, 0, sizeof g);
    double x0[2] = {-0.5 * d, 1.5 * d}, x1[2] = {1.5 * d, 2.5 * d};
    for (int q = 0; q < 2; q++) {
        double sx = x1[q] - x0[q], sy = 5 * d;
        double T[12] = {sx, 0, 0, 0, sy, 0, 0, 0, sy, x0[q], -0.5 * d, -0.5 * d};
        memcpy(g[q].T, T, sizeof T);
        assert_int_equal(uhpc_affine_invert(T, g[q].Tinv), 0);
        g[q].lo[0] = x0[q];
        g[q].hi[0] = x1[q];
        g[q].lo[1] = g[q].lo[2] = -0.5 * d;
        g[q].hi[1] = g[q].hi[2] = 4.5 * d;
    }
    size_t amb = 99;
    assert_int_equal(uhpc_classify_particles(&s, &unit, g, 2, &amb), 0);
    assert_int_equal(amb, 0);
    for (size_t p = 0; p < 125; p++) {
        int i = (int)(p % 5);
        assert_int_equal(s.phase[p], i <= 2 ? UHPC_PHASE_AGGREGATE : UHPC_PHASE_BINDER);
        assert_int_equal(s.grain[p], i <= 1 ? 0 : i == 2 ? 1 : -1);
    }
    assert_int_equal(uhpc_bonds_build(&s, 0.2 * d, 0.8), 0);
    size_t n[3] = {0, 0, 0};
    for (size_t b = 0; b < s.nb; b++) {
        n[s.btype[b]]++;
        assert_true(s.bi[b] < s.bj[b]);
        if (b)
            assert_true(s.bi[b] > s.bi[b - 1] || (s.bi[b] == s.bi[b - 1] && s.bj[b] > s.bj[b - 1]));
        assert_true(fabs(s.L_init[b] - d) < 1e-15);
        assert_true(fabs(s.d_init[b] - 0.8 * d) < 1e-15);
        assert_true(s.delta_n[b] == s.bmat[s.btype[b]].delta_n);
    }
    assert_int_equal(s.nb, 300);
    assert_int_equal(n[UHPC_BOND_BINDER], 105);
    assert_int_equal(n[UHPC_BOND_ITZ], 50);
    assert_int_equal(n[UHPC_BOND_AGGREGATE], 145);
    /* a larger distance adds the face diagonals (gap 0.414 d) but not the body diagonals (0.732 d):
     * per pair of adjacent layers along an axis, 4 (n - 1) (n - 1) ... counted by brute force */
    assert_int_equal(uhpc_bonds_build(&s, 0.5 * d, 1.0), 0);
    size_t brute = 0;
    for (size_t a = 0; a < 125; a++)
        for (size_t b = a + 1; b < 125; b++) {
            double dx = s.pos[3 * a] - s.pos[3 * b], dy = s.pos[3 * a + 1] - s.pos[3 * b + 1],
                   dz = s.pos[3 * a + 2] - s.pos[3 * b + 2];
            brute += sqrt(dx * dx + dy * dy + dz * dz) - d < 0.5 * d;
        }
    /* face diagonals: 3 orientations x 5 layers x 2 x 4 x 4 = 480, plus 300 face bonds */
    assert_int_equal(brute, 780);
    assert_int_equal(s.nb, brute);
    assert_int_equal(uhpc_bonds_build(&s, 0.2 * d, 1.5), -1); /* ratio > 1 refused */
    uhpc_mesh_free(&unit);
    tm_free(&box);
    uhpc_scene_free(&s);
}

/* ---- packing: brute-force checks of overlap, walls, density and contacts ---- */
static void test_packing(void **st)
{
    (void)st;
    for (int shape = 0; shape < 2; shape++) {
        uhpc_sphere_pack_spec ps = {.shape = shape,
                                    .diameter = 0.48e-3,
                                    .spread = shape ? 0.2 : 0,
                                    .density = 0.57,
                                    .max_overlap = 1e-3,
                                    .max_iter = 20000,
                                    .seed = 7};
        if (shape == UHPC_SPECIMEN_CYLINDER) {
            ps.dims[0] = 6e-3;
            ps.dims[1] = 6e-3;
        } else {
            ps.dims[0] = 5e-3;
            ps.dims[1] = 4e-3;
            ps.dims[2] = 6e-3;
        }
        uhpc_sphere_pack p;
        uhpc_error_clear();
        int rc = uhpc_sphere_pack_run(&ps, &p);
        if (rc)
            fprintf(stderr, "%s\n", uhpc_error_message());
        assert_int_equal(rc, 0);
        double V = uhpc_specimen_volume(shape, ps.dims), vs = 0, d = ps.diameter;
        double mx = 0;
        size_t contacts = 0;
        for (size_t i = 0; i < p.n; i++) {
            vs += 4.0 / 3.0 * M_PI * pow(p.radius[i], 3);
            const double *x = p.pos + 3 * i;
            double ri = p.radius[i];
            if (shape == UHPC_SPECIMEN_CYLINDER)
                mx = fmax(mx, sqrt(x[0] * x[0] + x[1] * x[1]) + ri - 0.5 * ps.dims[0]);
            else {
                mx = fmax(mx, fabs(x[0]) + ri - 0.5 * ps.dims[0]);
                mx = fmax(mx, fabs(x[1]) + ri - 0.5 * ps.dims[1]);
            }
            mx = fmax(mx, ri - x[2]);
            mx = fmax(mx, x[2] + ri - (shape ? ps.dims[2] : ps.dims[1]));
            for (size_t j = i + 1; j < p.n; j++) {
                const double *y = p.pos + 3 * j;
                double g = sqrt((x[0] - y[0]) * (x[0] - y[0]) + (x[1] - y[1]) * (x[1] - y[1]) +
                                (x[2] - y[2]) * (x[2] - y[2])) -
                           ri - p.radius[j];
                mx = fmax(mx, -g);
                contacts += g < 1e-3 * d;
            }
        }
        assert_true(mx <= 1e-3 * d * (1 + 1e-9));
        assert_true(fabs(mx / d - p.max_overlap) < 1e-9);
        /* equal spheres: only the count rounds; with a spread the drawn radii scatter the volume */
        assert_true(fabs(vs / V - 0.57) < (ps.spread > 0 ? 0.02 : 1e-3));
        assert_true(fabs(vs / V - p.density) < 1e-9);
        assert_true(fabs(2.0 * contacts / p.n - p.coordination) < 1e-9);
        assert_true(p.coordination > 3.0); /* a jammed-ish packing, not a gas */
        if (shape == UHPC_SPECIMEN_PRISM) {
            double rmin = 1, rmax = 0;
            for (size_t i = 0; i < p.n; i++) {
                rmin = fmin(rmin, p.radius[i]);
                rmax = fmax(rmax, p.radius[i]);
            }
            assert_true(rmin >= 0.5 * d * 0.8 - 1e-15 && rmax <= 0.5 * d * 1.2 + 1e-15);
            assert_true(rmax - rmin > 0.15 * d); /* the spread is really there */
        }
        uhpc_sphere_pack_free(&p);
    }
    /* impossible density is refused with a message */
    uhpc_sphere_pack_spec bad = {.shape = 0,
                                 .dims = {6e-3, 6e-3, 0},
                                 .diameter = 0.48e-3,
                                 .density = 0.7,
                                 .max_overlap = 1e-3,
                                 .seed = 1};
    uhpc_sphere_pack p;
    uhpc_error_clear();
    assert_int_equal(uhpc_sphere_pack_run(&bad, &p), -1);
    assert_int_equal(uhpc_error_code(), UHPC_ERANGE);
}

static uhpc_mesh *bundled(size_t *n)
{
    const char *src = getenv("UHPC_SOURCE");
    char dir[1024];
    snprintf(dir, sizeof dir, "%s/data/grains", src ? src : ".");
    const char *paths[1] = {dir};
    uhpc_mesh *lib = NULL;
    uhpc_error_clear();
    int rc = uhpc_mesh_library_load(paths, 1, &MM, &lib, n);
    if (rc)
        fprintf(stderr, "%s\n", uhpc_error_message());
    assert_int_equal(rc, 0);
    assert_int_equal(*n, 3);
    return lib;
}

/* ---- grains: target reached, no overlap (independent voxel and point checks), inside ---- */
static void test_grain_placement(void **st)
{
    (void)st;
    size_t nlib;
    uhpc_mesh *lib = bundled(&nlib);
    uhpc_grain_spec gs = {.shape = UHPC_SPECIMEN_PRISM,
                          .dims = {6e-3, 5e-3, 7e-3},
                          .fraction = 0.30,
                          .voxel = 0.1e-3,
                          .gap = 0,
                          .attempts = 3000,
                          .max_failures = 200,
                          .seed = 3};
    assert_int_equal(uhpc_grading_parse("sieve:0.8,1.6", &gs.grading), 0);
    uhpc_grain_set set;
    uhpc_error_clear();
    int rc = uhpc_grains_place(&gs, lib, nlib, &set);
    if (rc)
        fprintf(stderr, "%s\n", uhpc_error_message());
    assert_int_equal(rc, 0);
    double V = 6e-3 * 5e-3 * 7e-3, sum = 0;
    for (size_t i = 0; i < set.n; i++) {
        const uhpc_grain *g = &set.g[i];
        sum += g->volume;
        assert_true(g->size >= 0.8e-3 * (1 - 1e-9) && g->size <= 1.6e-3 * (1 + 1e-9));
        if (i)
            assert_true(g->size <= set.g[i - 1].size); /* largest first */
        /* every vertex inside the prism */
        const uhpc_mesh *t = &lib[g->tmpl];
        for (size_t v = 0; v < t->nv; v++) {
            double y[3];
            uhpc_affine_apply(g->T, t->v + 3 * v, y);
            assert_true(fabs(y[0]) <= 3e-3 && fabs(y[1]) <= 2.5e-3 && y[2] >= 0 && y[2] <= 7e-3);
        }
        /* the scaled volume is the equivalent-sphere volume of the drawn size */
        assert_true(fabs(g->volume - M_PI / 6 * pow(g->size, 3)) / g->volume < 1e-9);
    }
    assert_true(fabs(sum / V - set.reached) < 1e-12);
    assert_true(set.reached > 0.30 - 0.01 && set.reached < 0.30 + 0.01);
    /* the placed volume grading follows the linear curve: largest difference on a fine size
     * grid, within half the largest grain's share plus the warning tolerance */
    {
        double ks = 0, vmax = 0;
        for (size_t i = 0; i < set.n; i++)
            vmax = fmax(vmax, set.g[i].volume);
        for (int k = 0; k <= 800; k++) {
            double x = 0.8e-3 + 0.8e-3 * k / 800.0, below = 0;
            for (size_t i = 0; i < set.n; i++)
                below += set.g[i].size <= x ? set.g[i].volume : 0;
            ks = fmax(ks, fabs(below / sum - (x - 0.8e-3) / 0.8e-3));
        }
        assert_true(ks <= 0.5 * vmax / sum + UHPC_GRADING_KS_ERROR);
        assert_true(set.ks >= ks - 1e-9); /* the exact supremum is at least the sampled one */
    }
    /* no point lies in two grains: fine voxelization of every grain (on its own part of a
     * common lattice) into a counting grid */
    const double hf = 0.025e-3, org[3] = {-3e-3, -2.5e-3, 0};
    const int N0 = 240, N1 = 200, N2 = 280;
    size_t nt = (size_t)N0 * N1 * N2;
    uint8_t *cnt = calloc(nt, 1);
    for (size_t i = 0; i < set.n; i++) {
        uhpc_voxel_grid vg;
        int i0[3];
        vg.h = hf;
        for (int k = 0; k < 3; k++) {
            i0[k] = (int)floor((set.g[i].lo[k] - org[k]) / hf) - 1;
            i0[k] = i0[k] < 0 ? 0 : i0[k];
            vg.origin[k] = org[k] + i0[k] * hf;
            vg.n[k] = (int)ceil((set.g[i].hi[k] - vg.origin[k]) / hf) + 1;
        }
        vg.n[0] = vg.n[0] + i0[0] > N0 ? N0 - i0[0] : vg.n[0];
        vg.n[1] = vg.n[1] + i0[1] > N1 ? N1 - i0[1] : vg.n[1];
        vg.n[2] = vg.n[2] + i0[2] > N2 ? N2 - i0[2] : vg.n[2];
        size_t nl = (size_t)vg.n[0] * vg.n[1] * vg.n[2];
        uint8_t *one = calloc(nl, 1);
        assert_int_equal(uhpc_mesh_voxelize(&lib[set.g[i].tmpl], set.g[i].T, &vg, one, 1, NULL), 0);
        for (int c = 0; c < vg.n[2]; c++)
            for (int b2 = 0; b2 < vg.n[1]; b2++)
                for (int a2 = 0; a2 < vg.n[0]; a2++)
                    cnt[((size_t)(c + i0[2]) * N1 + (b2 + i0[1])) * N0 + (a2 + i0[0])] +=
                        one[((size_t)c * vg.n[1] + b2) * vg.n[0] + a2];
        free(one);
    }
    size_t twice = 0, filled = 0;
    for (size_t k = 0; k < nt; k++) {
        twice += cnt[k] > 1;
        filled += cnt[k] > 0;
    }
    assert_int_equal(twice, 0);
    double vf = filled * pow(hf, 3) / V;
    assert_true(fabs(vf - set.reached) < 0.01);
    free(cnt);
    /* an impossible target fails clearly */
    uhpc_grain_set s2;
    gs.fraction = 0.6;
    gs.max_failures = 20; /* fail sooner: the scan over all positions makes each failure costly */
    uhpc_error_clear();
    assert_int_equal(uhpc_grains_place(&gs, lib, nlib, &s2), -1);
    assert_int_equal(uhpc_error_code(), UHPC_ERANGE);
    assert_non_null(strstr(uhpc_error_message(), "reached"));
    uhpc_grain_set_free(&set);
    uhpc_mesh_library_free(lib, nlib);
}

/* The table4 preset's grains (4.5-6.5 mm in a 13 x 26 mm cylinder) jam at random: with one
 * library mesh, a fraction of 0.31 and seed 1 the first attempt stops short, a restart reaches
 * the fraction. */
static void test_grain_restart(void **st)
{
    (void)st;
    size_t nlib;
    uhpc_mesh *lib = bundled(&nlib);
    uhpc_grain_spec gs = {.shape = UHPC_SPECIMEN_CYLINDER,
                          .dims = {13e-3, 26e-3},
                          .fraction = 0.31,
                          .voxel = 0.12e-3,
                          .attempts = 30000,
                          .max_failures = 20,
                          .restarts = 8,
                          .seed = 1};
    assert_int_equal(uhpc_grading_parse("sieve:4.5,6.5", &gs.grading), 0);
    uhpc_grain_set set;
    uhpc_error_clear();
    int rc = uhpc_grains_place(&gs, lib, 1, &set);
    if (rc)
        fprintf(stderr, "%s\n", uhpc_error_message());
    assert_int_equal(rc, 0);
    assert_true(set.restarts >= 1);
    /* within half the smallest grain's volume of the target */
    double V = M_PI / 4 * 13e-3 * 13e-3 * 26e-3, vmin = M_PI / 6 * pow(4.5e-3, 3);
    assert_true(fabs(set.reached - 0.31) <= 0.5 * vmin / V + 1e-12);
    uhpc_grain_set_free(&set);
    /* without restarts the same seed fails, naming the attempts */
    gs.restarts = 0;
    uhpc_error_clear();
    assert_int_equal(uhpc_grains_place(&gs, lib, 1, &set), -1);
    assert_non_null(strstr(uhpc_error_message(), "in each of 1 attempts"));
    /* seed 2 reaches the fraction, but with failed grains made up by the finest: refused for
     * the grading unless the drift is allowed */
    gs.seed = 2;
    uhpc_error_clear();
    assert_int_equal(uhpc_grains_place(&gs, lib, 1, &set), -1);
    assert_non_null(strstr(uhpc_error_message(), "deviate from the requested grading by KS"));
    gs.allow_drift = 1;
    assert_int_equal(uhpc_grains_place(&gs, lib, 1, &set), 0);
    assert_true(set.ks - uhpc_grading_ks_floor(set.g, set.n) > UHPC_GRADING_KS_ERROR);
    uhpc_grain_set_free(&set);
    uhpc_mesh_library_free(lib, nlib);
}

static void test_grading(void **st)
{
    (void)st;
    uhpc_grading g;
    assert_int_equal(uhpc_grading_parse("sieve:0.125,0.5", &g), 0);
    assert_int_equal(g.n, 2);
    assert_true(fabs(g.size[0] - 0.125e-3) < 1e-18 && fabs(g.size[1] - 0.5e-3) < 1e-18);
    /* KS of two grains of 1 and 2 mm against sieve:1,2: volume shares 1/9 and 8/9; just below
     * 2 mm the placed curve passes 1/9 and the request 1 */
    {
        uhpc_grading g12;
        assert_int_equal(uhpc_grading_parse("sieve:1,2", &g12), 0);
        uhpc_grain two[2] = {{.size = 2e-3, .volume = M_PI / 6 * 8e-9},
                             {.size = 1e-3, .volume = M_PI / 6 * 1e-9}};
        assert_true(fabs(uhpc_grading_ks(&g12, two, 2) - 8.0 / 9.0) < 1e-12);
        assert_true(fabs(uhpc_grading_ks_floor(two, 2) - 4.0 / 9.0) < 1e-12);
        assert_true(fabs(uhpc_grains_passing(two, 2, 1.5e-3) - 1.0 / 9.0) < 1e-12);
        assert_true(fabs(uhpc_grading_passing(&g12, 1.25e-3) - 0.25) < 1e-12);
    }
    char path[1024];
    tu_path(path, sizeof path, "grading.csv");
    FILE *f = fopen(path, "w");
    fprintf(f, "size_mm,passing_percent\n0.125,5\n0.25,30\n0.5,100\n");
    fclose(f);
    char spec[1100];
    snprintf(spec, sizeof spec, "table:%s", path);
    assert_int_equal(uhpc_grading_parse(spec, &g), 0);
    assert_int_equal(g.n, 3);
    /* rescaled: below the finest sieve is not represented */
    assert_true(fabs(g.passing[0]) < 1e-15 && fabs(g.passing[1] - 25.0 / 95.0) < 1e-12 &&
                fabs(g.passing[2] - 1) < 1e-15);
    f = fopen(path, "w");
    fprintf(f, "0.5,100\n0.25,30\n");
    fclose(f);
    uhpc_error_clear();
    assert_int_equal(uhpc_grading_parse(spec, &g), -1);
    assert_non_null(strstr(uhpc_error_message(), "increase"));
    remove(path);
    /* Fuller with exponent 0.5 from 1 to 4 mm: passing (sqrt(d/4) - 1/2) / (1 - 1/2) */
    assert_int_equal(uhpc_grading_parse("fuller:0.5,1,4", &g), 0);
    assert_true(fabs(uhpc_grading_passing(&g, 2e-3) - (sqrt(0.5) - 0.5) / 0.5) < 1e-12);
    assert_true(fabs(uhpc_grading_passing(&g, 3e-3) - (sqrt(0.75) - 0.5) / 0.5) < 2e-3);
    assert_true(fabs(uhpc_grading_passing(&g, 4e-3) - 1) < 1e-15);
    assert_int_equal(uhpc_grading_parse("linear:1,2", &g), 0);
    assert_true(fabs(uhpc_grading_passing(&g, 1.25e-3) - 0.25) < 1e-12);
    uhpc_error_clear();
    assert_int_equal(uhpc_grading_parse("fuller:0.5,4,1", &g), -1);
    assert_non_null(strstr(uhpc_error_message(), "fuller:N,MIN,MAX"));
    assert_int_equal(uhpc_grading_parse("sieve:2,1", &g), -1);
    assert_int_equal(uhpc_grading_parse("bogus", &g), -1);
}

/* ---- binder property field ---- */
static void write_labels(const char *path, int w, int h)
{
    TIFF *t = TIFFOpen(path, "w");
    assert_non_null(t);
    TIFFSetField(t, TIFFTAG_IMAGEWIDTH, w);
    TIFFSetField(t, TIFFTAG_IMAGELENGTH, h);
    TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, 8);
    TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, 1);
    TIFFSetField(t, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
    TIFFSetField(t, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
    TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, h);
    uint8_t *row = malloc(w);
    for (int j = 0; j < h; j++) {
        for (int i = 0; i < w; i++)
            row[i] = i < w / 2 ? 3 : (i % 3); /* left half clinker, right half labels 0..2 */
        TIFFWriteScanline(t, row, j, 0);
    }
    free(row);
    TIFFClose(t);
}

static void test_clinker(void **st)
{
    (void)st;
    uhpc_lattice_spec ls = {.shape = UHPC_SPECIMEN_PRISM,
                            .dims = {8e-3, 8e-3, 8e-3},
                            .diameter = 0.4e-3,
                            .bond_ratio = 1};
    uhpc_scene s;
    assert_int_equal(uhpc_scene_lattice(&s, &ls), 0);
    s.phase[0] = UHPC_PHASE_AGGREGATE;
    uhpc_clinker_spec c;
    assert_int_equal(uhpc_clinker_parse("const:0.3", &c), 0);
    assert_int_equal(uhpc_clinker_apply(&s, &c, 1), 0);
    assert_true(isnan(s.clinker[0]));
    assert_true(s.clinker[1] == 0.3);
    /* label image, extruded: clinker = 1 on the left half, 0 on the right */
    char path[1024], spec[1200];
    tu_path(path, sizeof path, "labels.tif");
    write_labels(path, 64, 48);
    snprintf(spec, sizeof spec, "image:%s", path);
    assert_int_equal(uhpc_clinker_parse(spec, &c), 0);
    assert_int_equal(c.image_mode, UHPC_CLINKER_EXTRUDE);
    assert_int_equal(uhpc_clinker_apply(&s, &c, 1), 0);
    size_t left = 0, right = 0;
    for (size_t i = 1; i < s.np; i++) {
        double x = s.pos[3 * i];
        if (x < -s.radius[i]) {
            assert_true(s.clinker[i] == 1.0);
            left++;
        } else if (x > s.radius[i]) {
            assert_true(s.clinker[i] == 0.0);
            right++;
        } else
            assert_true(s.clinker[i] >= 0 && s.clinker[i] <= 1);
    }
    assert_true(left > 100 && right > 100);
    /* patches: mean clinker ratio equals the image's clinker fraction (1/2) statistically */
    snprintf(spec, sizeof spec, "image:%s,patches:1", path);
    assert_int_equal(uhpc_clinker_parse(spec, &c), 0);
    assert_int_equal(c.image_mode, UHPC_CLINKER_PATCHES);
    assert_int_equal(uhpc_clinker_apply(&s, &c, 5), 0);
    double sum = 0;
    for (size_t i = 1; i < s.np; i++)
        sum += s.clinker[i];
    assert_true(fabs(sum / (s.np - 1) - 0.5) < 0.1);
    /* labels outside 0..3 are refused */
    TIFF *t = TIFFOpen(path, "w");
    TIFFSetField(t, TIFFTAG_IMAGEWIDTH, 4);
    TIFFSetField(t, TIFFTAG_IMAGELENGTH, 1);
    TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, 8);
    TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, 1);
    TIFFSetField(t, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
    uint8_t row[4] = {0, 1, 7, 3};
    TIFFWriteScanline(t, row, 0, 0);
    TIFFClose(t);
    uhpc_error_clear();
    assert_int_equal(uhpc_clinker_apply(&s, &c, 5), -1);
    assert_non_null(strstr(uhpc_error_message(), "label 7"));
    remove(path);
    /* Gaussian random field: mean, sd and correlation exp(-r^2 / L^2) */
    assert_int_equal(uhpc_clinker_parse("grf:0.5,0.1,1.0", &c), 0);
    assert_int_equal(uhpc_clinker_apply(&s, &c, 11), 0);
    double m = 0, q = 0;
    size_t nn = 0;
    for (size_t i = 1; i < s.np; i++) {
        m += s.clinker[i];
        q += s.clinker[i] * s.clinker[i];
        nn++;
    }
    m /= nn;
    double sd = sqrt(q / nn - m * m);
    /* 8 mm / 1 mm: ~500 correlation volumes, so the sample mean scatters by ~0.1/sqrt(500) */
    assert_true(fabs(m - 0.5) < 0.03);
    assert_true(fabs(sd - 0.1) < 0.025);
    /* correlation of neighbours 0.4 mm apart (exp(-0.16) = 0.85) vs 2.4 mm apart (~0) */
    double c1 = 0, c6 = 0;
    size_t n1 = 0, n6 = 0;
    for (size_t i = 1; i + 6 < s.np; i++) {
        if (fabs(s.pos[3 * (i + 1) + 1] - s.pos[3 * i + 1]) < 1e-12 &&
            fabs(s.pos[3 * (i + 1)] - s.pos[3 * i] - 0.4e-3) < 1e-9) {
            c1 += (s.clinker[i] - m) * (s.clinker[i + 1] - m);
            n1++;
        }
        if (fabs(s.pos[3 * (i + 6) + 1] - s.pos[3 * i + 1]) < 1e-12 &&
            fabs(s.pos[3 * (i + 6)] - s.pos[3 * i] - 2.4e-3) < 1e-9) {
            c6 += (s.clinker[i] - m) * (s.clinker[i + 6] - m);
            n6++;
        }
    }
    double r1 = c1 / n1 / (sd * sd), r6 = c6 / n6 / (sd * sd);
    assert_true(r1 > 0.7 && r1 < 0.95);
    assert_true(fabs(r6) < 0.15);
    assert_int_equal(uhpc_clinker_parse("grf:0.5,-1,1", &c), -1);
    assert_int_equal(uhpc_clinker_parse("const:2", &c), -1);
    uhpc_scene_free(&s);
}

/* ---- the whole specimen: same seed -> bit-identical scene, any thread count ---- */
static void build_small_order(uhpc_scene *s, uhpc_pack_report *r, uint64_t seed,
                              const uhpc_mesh *lib, size_t nlib, int order)
{
    uhpc_pack_spec sp;
    uhpc_pack_defaults(&sp);
    assert_int_equal(uhpc_pack_preset(&sp, "small"), 0);
    sp.order = order;
    sp.dims[0] = 6e-3; /* smaller than the preset: keeps the ASan run short */
    sp.dims[1] = 8e-3;
    sp.fraction = 0.30;
    sp.seed = seed;
    assert_int_equal(uhpc_clinker_parse("grf:0.4,0.1,1.5", &sp.clinker), 0);
    uhpc_error_clear();
    int rc = uhpc_pack_build(&sp, lib, nlib, s, r);
    if (rc)
        fprintf(stderr, "%s\n", uhpc_error_message());
    assert_int_equal(rc, 0);
}

static void build_small(uhpc_scene *s, uhpc_pack_report *r, uint64_t seed, const uhpc_mesh *lib,
                        size_t nlib)
{
    build_small_order(s, r, seed, lib, nlib, UHPC_PACK_ORDER_MORTON);
}

static int same_scene(const uhpc_scene *a, const uhpc_scene *b)
{
    if (a->np != b->np || a->nb != b->nb)
        return 0;
    size_t np = a->np, nb = a->nb;
    return !memcmp(a->pos, b->pos, 3 * np * sizeof(double)) &&
           !memcmp(a->radius, b->radius, np * sizeof(double)) && !memcmp(a->phase, b->phase, np) &&
           !memcmp(a->grain, b->grain, np * sizeof(int32_t)) &&
           !memcmp(a->clinker, b->clinker, np * sizeof(double)) && !memcmp(a->bi, b->bi, nb * 4) &&
           !memcmp(a->bj, b->bj, nb * 4) && !memcmp(a->btype, b->btype, nb) &&
           !memcmp(a->d_init, b->d_init, nb * 8) && !memcmp(a->L_init, b->L_init, nb * 8) &&
           a->z_bottom == b->z_bottom && a->z_top == b->z_top;
}

/* /grains in the scene: read back and checked against the placement and the particle phases */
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

static void test_grains_in_scene(void **st)
{
    (void)st;
    size_t nlib;
    uhpc_mesh *lib = bundled(&nlib);
    uhpc_scene s;
    uhpc_pack_report r;
    build_small_order(&s, &r, 2, lib, nlib, UHPC_PACK_ORDER_CELL);
    char path[1024];
    tu_path(path, sizeof path, "grains_scene.h5");
    struct gctx c = {&r, &s, lib, nlib};
    assert_int_equal(uhpc_scene_write_ext(&s, path, gwrite, &c), 0);
    size_t n = r.grains.n;
    assert_true(n > 10);
    hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    assert_true(f >= 0);
    hid_t g = H5Gopen(f, "grains", H5P_DEFAULT);
    assert_true(g >= 0);
    long long cnt = 0;
    assert_int_equal(uhpc_h5_get_attr_int(g, "count", &cnt, path), 0);
    assert_int_equal(cnt, (long long)n);
    {
        char *files = malloc(nlib * 1024), *sha = malloc(nlib * 65), hex[65];
        hid_t tf = H5Tcopy(H5T_C_S1), th = H5Tcopy(H5T_C_S1);
        H5Tset_size(tf, 1024);
        H5Tset_size(th, 65);
        /* string datasets: read with HDF5 directly (uhpc's checked reader takes numbers) */
        hid_t d1 = H5Dopen2(g, "mesh_file", H5P_DEFAULT),
              d2 = H5Dopen2(g, "mesh_sha256", H5P_DEFAULT);
        assert_true(d1 >= 0 && d2 >= 0);
        assert_true(H5Dread(d1, tf, H5S_ALL, H5S_ALL, H5P_DEFAULT, files) >= 0);
        assert_true(H5Dread(d2, th, H5S_ALL, H5S_ALL, H5P_DEFAULT, sha) >= 0);
        H5Dclose(d1);
        H5Dclose(d2);
        for (size_t k = 0; k < nlib; k++) {
            assert_string_equal(files + 1024 * k, lib[k].path);
            assert_int_equal(uhpc_sha256_file(lib[k].path, hex), 0);
            assert_string_equal(sha + 65 * k, hex);
        }
        H5Tclose(tf), H5Tclose(th);
        free(files), free(sha);
    }
    int32_t *mi = malloc(n * 4), *np = malloc(n * 4);
    double *size = malloc(n * 8), *vol = malloc(n * 8), *pos = malloc(3 * n * 8),
           *T = malloc(12 * n * 8), *q = malloc(4 * n * 8), *vv = malloc(n * 8);
    assert_int_equal(uhpc_h5_read(g, "mesh", H5T_NATIVE_INT32, n, 0, mi, path), 0);
    assert_int_equal(uhpc_h5_read(g, "particles", H5T_NATIVE_INT32, n, 0, np, path), 0);
    assert_int_equal(uhpc_h5_read(g, "size", H5T_NATIVE_DOUBLE, n, 0, size, path), 0);
    assert_int_equal(uhpc_h5_read(g, "volume", H5T_NATIVE_DOUBLE, n, 0, vol, path), 0);
    assert_int_equal(uhpc_h5_read(g, "voxel_volume", H5T_NATIVE_DOUBLE, n, 0, vv, path), 0);
    assert_int_equal(uhpc_h5_read(g, "position", H5T_NATIVE_DOUBLE, n, 3, pos, path), 0);
    assert_int_equal(uhpc_h5_read(g, "transform", H5T_NATIVE_DOUBLE, n, 12, T, path), 0);
    assert_int_equal(uhpc_h5_read(g, "rotation", H5T_NATIVE_DOUBLE, n, 4, q, path), 0);
    H5Gclose(g);
    H5Fclose(f);
    /* particles per grain counted here from the phases */
    size_t *mine = calloc(n, sizeof *mine), agg = 0;
    for (size_t i = 0; i < s.np; i++)
        if (s.phase[i] == UHPC_PHASE_AGGREGATE) {
            mine[s.grain[i]]++;
            agg++;
        }
    size_t sum = 0;
    double vvsum = 0, V = M_PI / 4 * 6e-3 * 6e-3 * 8e-3;
    for (size_t k = 0; k < n; k++) {
        assert_int_equal((size_t)np[k], mine[k]);
        sum += np[k];
        assert_true(mi[k] >= 0 && (size_t)mi[k] < nlib);
        assert_true(fabs(vol[k] - M_PI / 6 * pow(size[k], 3)) < 1e-9 * vol[k]);
        assert_true(fabs(q[4 * k] * q[4 * k] + q[4 * k + 1] * q[4 * k + 1] +
                         q[4 * k + 2] * q[4 * k + 2] + q[4 * k + 3] * q[4 * k + 3] - 1) < 1e-12);
        /* the stored pose maps the template onto the grain: its volume scales by det(T) and
         * every vertex lands inside the cylinder */
        const double *t = T + 12 * k;
        double det = t[0] * (t[4] * t[8] - t[5] * t[7]) - t[1] * (t[3] * t[8] - t[5] * t[6]) +
                     t[2] * (t[3] * t[7] - t[4] * t[6]);
        assert_true(fabs(det * lib[mi[k]].volume - vol[k]) < 1e-9 * vol[k]);
        for (size_t v = 0; v < lib[mi[k]].nv; v++) {
            double y[3];
            uhpc_affine_apply(t, lib[mi[k]].v + 3 * v, y);
            assert_true(hypot(y[0], y[1]) <= 3e-3 * (1 + 1e-9) && y[2] >= -1e-12 && y[2] <= 8e-3);
        }
        /* the position is the image of the template's centroid */
        double x[3];
        uhpc_affine_apply(t, lib[mi[k]].centroid, x);
        for (int d = 0; d < 3; d++)
            assert_true(fabs(x[d] - pos[3 * k + d]) < 1e-15);
        vvsum += vv[k];
    }
    assert_int_equal(sum, agg);
    assert_true(fabs(vvsum / V - r.grains.voxel_fraction) < 1e-9);
    assert_true(fabs(vvsum / V - r.grains.reached) < 0.02);
    free(mine), free(mi), free(np), free(size), free(vol), free(pos), free(T), free(q), free(vv);
    remove(path);
    uhpc_scene_free(&s);
    uhpc_pack_report_free(&r);
    uhpc_mesh_library_free(lib, nlib);
}

static void test_same_seed(void **st)
{
    (void)st;
    size_t nlib;
    uhpc_mesh *lib = bundled(&nlib);
    uhpc_scene a, b, c;
    uhpc_pack_report ra, rb, rc;
#ifdef _OPENMP
    omp_set_num_threads(1);
#endif
    build_small(&a, &ra, 42, lib, nlib);
#ifdef _OPENMP
    omp_set_num_threads(2);
#endif
    setenv("UHPC_PAR_MIN", "0", 1); /* read once, before the first parallel loop below */
    build_small(&b, &rb, 42, lib, nlib);
    build_small(&c, &rc, 43, lib, nlib);
    assert_true(same_scene(&a, &b));
    assert_false(same_scene(&a, &c));
    /* the report agrees with the scene it describes */
    size_t nag = 0;
    for (size_t i = 0; i < a.np; i++) {
        nag += a.phase[i] == UHPC_PHASE_AGGREGATE;
        assert_true(a.phase[i] == UHPC_PHASE_AGGREGATE ? a.grain[i] >= 0 && isnan(a.clinker[i])
                                                       : a.grain[i] == -1 && a.clinker[i] >= 0);
    }
    assert_int_equal(nag, ra.np[UHPC_PHASE_AGGREGATE]);
    assert_true(nag > 0.2 * a.np && nag < 0.4 * a.np);
    assert_true(ra.nb[0] + ra.nb[1] + ra.nb[2] == a.nb);
    /* platens touch the packing */
    double zb = INFINITY, zt = -INFINITY;
    for (size_t i = 0; i < a.np; i++) {
        zb = fmin(zb, a.pos[3 * i + 2] - a.radius[i]);
        zt = fmax(zt, a.pos[3 * i + 2] + a.radius[i]);
    }
    assert_true(a.z_bottom == zb && a.z_top == zt);
    /* write and read back: the file holds the same scene */
    char path[1024];
    tu_path(path, sizeof path, "small.h5");
    assert_int_equal(uhpc_scene_write(&a, path), 0);
    uhpc_scene back;
    assert_int_equal(uhpc_scene_read(&back, path), 0);
    assert_true(same_scene(&a, &back));
    uhpc_scene_free(&back);
    remove(path);
    char *js = uhpc_pack_report_json(&(uhpc_pack_spec){0}, &ra, &a, lib, nlib, path, 0);
    assert_non_null(js);
    assert_non_null(strstr(js, "\"fraction_reached\""));
    free(js);
    uhpc_scene_free(&a);
    uhpc_scene_free(&b);
    uhpc_scene_free(&c);
    uhpc_pack_report_free(&ra);
    uhpc_pack_report_free(&rb);
    uhpc_pack_report_free(&rc);
    uhpc_mesh_library_free(lib, nlib);
}

static int cmp_pos(const void *a, const void *b)
{
    const double *x = a, *y = b;
    for (int k = 0; k < 3; k++)
        if (x[k] != y[k])
            return x[k] < y[k] ? -1 : 1;
    return 0;
}

static double mean_index_gap(const uhpc_scene *s)
{
    double m = 0;
    for (size_t b = 0; b < s->nb; b++)
        m += fabs((double)s->bi[b] - (double)s->bj[b]);
    return m / (double)s->nb;
}

/* ---- particle numbering: the Z-order curve is a renumbering of the same specimen: the same
 * particles, phases and bond counts ---- */
static void test_order(void **st)
{
    (void)st;
    size_t nlib;
    uhpc_mesh *lib = bundled(&nlib);
    uhpc_scene m, c;
    uhpc_pack_report rm, rc;
    build_small_order(&m, &rm, 7, lib, nlib, UHPC_PACK_ORDER_MORTON);
    build_small_order(&c, &rc, 7, lib, nlib, UHPC_PACK_ORDER_CELL);
    assert_int_equal(m.np, c.np);
    assert_int_equal(m.nb, c.nb);
    for (int k = 0; k < UHPC_NBONDTYPES; k++)
        assert_int_equal(rm.nb[k], rc.nb[k]);
    for (int p = 0; p < UHPC_NPHASES; p++)
        assert_int_equal(rm.np[p], rc.np[p]);
    assert_false(!memcmp(m.pos, c.pos, 3 * m.np * sizeof(double))); /* renumbered */
    double *pm = malloc(3 * m.np * sizeof(double)), *pc = malloc(3 * c.np * sizeof(double));
    memcpy(pm, m.pos, 3 * m.np * sizeof(double));
    memcpy(pc, c.pos, 3 * c.np * sizeof(double));
    qsort(pm, m.np, 3 * sizeof(double), cmp_pos);
    qsort(pc, c.np, 3 * sizeof(double), cmp_pos);
    assert_memory_equal(pm, pc, 3 * m.np * sizeof(double)); /* the same particles */
    /* which order the GPU prefers is measured (docs/benchmarks.md), not asserted here */
    printf("mean |i - j| over bonds: morton %.1f, cell %.1f (%zu particles)\n", mean_index_gap(&m),
           mean_index_gap(&c), m.np);
    free(pm);
    free(pc);
    uhpc_scene_free(&m);
    uhpc_scene_free(&c);
    uhpc_pack_report_free(&rm);
    uhpc_pack_report_free(&rc);
    uhpc_mesh_library_free(lib, nlib);
}

/* ---- how grains meet the surface: cast keeps them inside (binder-rich outer ring), cut
 * clips them (the same aggregate share in the outer ring as in the core) ---- */
static void build_surface(uhpc_scene *s, uhpc_pack_report *r, int surface, const uhpc_mesh *lib,
                          size_t nlib)
{
    uhpc_pack_spec sp;
    uhpc_pack_defaults(&sp);
    assert_int_equal(uhpc_pack_preset(&sp, "small"), 0);
    sp.surface = surface;
    sp.seed = 3;
    uhpc_error_clear();
    int rc = uhpc_pack_build(&sp, lib, nlib, s, r);
    if (rc)
        fprintf(stderr, "%s\n", uhpc_error_message());
    assert_int_equal(rc, 0);
}

/* KS distance of the grains' inside-volume grading to linear passing from a to b [m], by hand:
 * sizes sorted by insertion, the step function compared on both sides of every step */
static double ks_by_hand(const uhpc_grain *g, size_t n, double a, double b, double *floor_out)
{
    size_t *o = malloc(n * sizeof *o);
    assert_non_null(o);
    double tot = 0, vmax = 0;
    for (size_t i = 0; i < n; i++) {
        o[i] = i;
        tot += g[i].inside_volume;
        vmax = fmax(vmax, g[i].inside_volume);
        for (size_t k = i; k > 0 && g[o[k - 1]].size > g[o[k]].size; k--) {
            size_t t = o[k];
            o[k] = o[k - 1];
            o[k - 1] = t;
        }
    }
    double cum = 0, ks = 0;
    for (size_t i = 0; i < n; i++) {
        double p = fmin(1, fmax(0, (g[o[i]].size - a) / (b - a)));
        ks = fmax(ks, fabs(cum / tot - p));
        cum += g[o[i]].inside_volume;
        ks = fmax(ks, fabs(cum / tot - p));
    }
    free(o);
    *floor_out = 0.5 * vmax / tot;
    return ks;
}

static void test_surface(void **st)
{
    (void)st;
    size_t nlib;
    uhpc_mesh *lib = bundled(&nlib);
    double R = 4e-3, H = 12e-3, V = M_PI * R * R * H;
    double share[2][2];
    for (int cut = 0; cut < 2; cut++) {
        uhpc_scene s;
        uhpc_pack_report r;
        build_surface(&s, &r, cut ? UHPC_SURFACE_CUT : UHPC_SURFACE_CAST, lib, nlib);
        /* the shares by hand from the particles: within 1 mm (the finest grain) of the mantle */
        size_t n[2] = {0, 0}, a[2] = {0, 0};
        for (size_t i = 0; i < s.np; i++) {
            const double *x = s.pos + 3 * i;
            int o = R - sqrt(x[0] * x[0] + x[1] * x[1]) < 1e-3;
            n[o]++;
            a[o] += s.phase[i] == UHPC_PHASE_AGGREGATE;
        }
        share[cut][0] = (double)a[0] / n[0];
        share[cut][1] = (double)a[1] / n[1];
        assert_true(fabs(r.core_share - share[cut][0]) < 1e-12);
        assert_true(fabs(r.outer_share - share[cut][1]) < 1e-12);
        /* grains: inside volumes add up to the fraction reached; cut grains cross the mantle */
        double in = 0;
        size_t crossing = 0, clipped = 0;
        for (size_t g = 0; g < r.grains.n; g++) {
            const uhpc_grain *gg = &r.grains.g[g];
            in += gg->inside_volume;
            assert_true(gg->inside_volume > 0 && gg->inside_volume <= gg->volume * (1 + 1e-12));
            clipped += gg->inside_volume < gg->volume;
            double rmax = fmax(fmax(fabs(gg->lo[0]), fabs(gg->hi[0])),
                               fmax(fabs(gg->lo[1]), fabs(gg->hi[1])));
            crossing += rmax > R * 1.05 || gg->lo[2] < -0.05 * R || gg->hi[2] > H + 0.05 * R;
        }
        assert_true(fabs(in / V - r.grains.reached) < 1e-9);
        assert_true(fabs(r.grains.reached - 0.3658) < 0.01);
        if (cut) {
            assert_true(clipped >= 10 && crossing >= 10);
            /* the clipped volume is what classifies particles: the particle share follows it */
            assert_true(fabs(r.particle_fraction - r.grains.reached) < 0.03);
            /* grains resized to their actual inside share keep the grading at its floor (half
             * the largest grain's share) */
            assert_true(r.grains.resized > 0);
            double fl, ks = ks_by_hand(r.grains.g, r.grains.n, 1e-3, 2.5e-3, &fl);
            assert_true(ks < fl + 0.005);
            assert_true(fabs(ks - r.grains.ks) < 1e-9);
        } else
            assert_true(clipped == 0 && crossing == 0);
        assert_true(r.grains.ks - uhpc_grading_ks_floor(r.grains.g, r.grains.n) <
                    UHPC_GRADING_KS_WARN);
        uhpc_scene_free(&s);
        uhpc_pack_report_free(&r);
    }
    /* cast: the wall keeps grains out of the outer ring; cut: the ring is like the core */
    assert_true(share[0][1] < 0.75 * share[0][0]);
    assert_true(share[1][1] > 0.85 * share[1][0] && share[1][1] < 1.15 * share[1][0]);
    int sf = -1;
    assert_int_equal(uhpc_surface_parse("cut", &sf), 0);
    assert_int_equal(sf, UHPC_SURFACE_CUT);
    assert_int_equal(uhpc_surface_parse("cast", &sf), 0);
    assert_int_equal(sf, UHPC_SURFACE_CAST);
    uhpc_error_clear();
    assert_int_equal(uhpc_surface_parse("sawn", &sf), -1);
    assert_non_null(strstr(uhpc_error_message(), "--surface sawn: expected cast or cut"));
    uhpc_mesh_library_free(lib, nlib);
}

int main(int argc, char **argv)
{
    uhpc_quiet = 1;
    if (argc > 1) /* run one test by name */
        cmocka_set_test_filter(argv[1]);
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bond_types_two_grains),
        cmocka_unit_test(test_packing),
        cmocka_unit_test(test_grain_placement),
        cmocka_unit_test(test_grain_restart),
        cmocka_unit_test(test_grading),
        cmocka_unit_test(test_clinker),
        cmocka_unit_test(test_grains_in_scene),
        cmocka_unit_test(test_same_seed),
        cmocka_unit_test(test_order),
        cmocka_unit_test(test_surface),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
