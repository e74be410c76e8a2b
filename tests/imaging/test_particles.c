/* Particle analysis: the labelled cement image of labels-nmhsa (test-only data, docs/data.md)
 * against an independent flood fill, and hand-made patterns whose 8-connected counts are known. */
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/imaging.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* independent reference: explicit-stack flood fill, 8-neighbourhood */
static size_t flood_count(const uint8_t *lab, size_t W, size_t H, uint8_t want, size_t min_area,
                          uint64_t *area_sum)
{
    uint8_t *seen = calloc(W * H, 1);
    size_t *stack = malloc(sizeof(size_t) * W * H), count = 0;
    *area_sum = 0;
    for (size_t s = 0; s < W * H; s++) {
        if (seen[s] || lab[s] != want)
            continue;
        size_t top = 0, area = 0;
        stack[top++] = s;
        seen[s] = 1;
        while (top) {
            size_t p = stack[--top];
            area++;
            long x = (long)(p % W), y = (long)(p / W);
            for (int dy = -1; dy <= 1; dy++)
                for (int dx = -1; dx <= 1; dx++) {
                    long nx = x + dx, ny = y + dy;
                    if (nx < 0 || ny < 0 || nx >= (long)W || ny >= (long)H)
                        continue;
                    size_t q = (size_t)ny * W + (size_t)nx;
                    if (!seen[q] && lab[q] == want) {
                        seen[q] = 1;
                        stack[top++] = q;
                    }
                }
        }
        if (area >= min_area) {
            count++;
            *area_sum += area;
        }
    }
    free(seen);
    free(stack);
    return count;
}

static void test_nmhsa(void **st)
{
    (void)st;
    char path[4096];
    if (!tu_shared(path, sizeof path, "data/labels-nmhsa/cement_128x128_labels.csv"))
        skip();
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    uint8_t lab[128 * 128];
    size_t n = 0;
    int v;
    while (n < 128 * 128 && fscanf(f, "%d%*[,\n\r]", &v) == 1)
        lab[n++] = (uint8_t)v;
    fclose(f);
    assert_int_equal(n, 128 * 128);
    /* phase fractions stated in PROVENANCE.txt: pores 0.1562, portlandite 0.1165, clinker 0.0486,
     * C-S-H 0.6786 */
    const double frac[5] = {0, 0.1562, 0.1165, 0.0486, 0.6786};
    for (int L = 1; L <= 4; L++) {
        size_t c = 0;
        for (size_t i = 0; i < n; i++)
            c += lab[i] == L;
        assert_true(fabs(c / 16384.0 - frac[L]) < 6e-5);
    }
    uhpc_particle_set ps;
    assert_int_equal(uhpc_particles_find(lab, 128, 128, &ps, 1), 0);
    for (int L = 1; L <= 4; L++)
        for (size_t minA = 1; minA <= 10; minA += 9) {
            uint64_t ref_area, area = 0;
            size_t ref = flood_count(lab, 128, 128, (uint8_t)L, minA, &ref_area), cnt = 0;
            for (size_t c = 0; c < ps.n; c++)
                if (ps.p[c].phase == L && ps.p[c].area >= minA)
                    cnt++, area += ps.p[c].area;
            fprintf(stderr, "label %d, area >= %zu: %zu particles (flood fill %zu)\n", L, minA, cnt,
                    ref);
            assert_int_equal(cnt, ref);
            assert_int_equal(area, ref_area);
        }
    /* the map is consistent with the particle table */
    uint64_t *a = calloc(ps.n, sizeof *a);
    for (size_t i = 0; i < n; i++) {
        assert_true(ps.map[i] < ps.n);
        assert_int_equal(ps.p[ps.map[i]].phase, lab[i]);
        a[ps.map[i]]++;
    }
    for (size_t c = 0; c < ps.n; c++)
        assert_int_equal(a[c], ps.p[c].area);
    free(a);
    uhpc_particles_free(&ps);
}

static void test_patterns(void **st)
{
    (void)st;
    /* 6 x 5: diagonal touch joins (8-connectivity); a ring around a hole; isolated pixel */
    const char *rows[5] = {"1.1..1", ".1...1", "1....1", "..111.", "..1.1."};
    uint8_t lab[30];
    for (int y = 0; y < 5; y++)
        for (int x = 0; x < 6; x++)
            lab[y * 6 + x] = rows[y][x] == '1';
    uhpc_particle_set ps;
    assert_int_equal(uhpc_particles_find(lab, 6, 5, &ps, 0), 0);
    size_t ones = 0, zeros = 0;
    for (size_t c = 0; c < ps.n; c++)
        *(ps.p[c].phase ? &ones : &zeros) += 1;
    /* ones: {(0,0),(2,0),(1,1),(0,2)} joined diagonally through (1,1); {(5,0),(5,1),(5,2),(4,3),
     * (3,3),(2,3),(2,4),(4,4)} joined through (5,2)-(4,3). zeros: the background (its (1,0) joins
     * diagonally) and the enclosed pixel (3,4), all of whose neighbours are ones */
    assert_int_equal(ones, 2);
    assert_int_equal(zeros, 2);
    assert_null(ps.map);
    for (size_t c = 0; c < ps.n; c++)
        if (ps.p[c].phase && ps.p[c].x0 == 0) {
            assert_int_equal(ps.p[c].area, 4);
            assert_true(fabs(ps.p[c].cx - 0.75) < 1e-12 && fabs(ps.p[c].cy - 0.75) < 1e-12);
        }
    uhpc_particles_free(&ps);
}

/* the shape of the single particle of phase 1 in lab */
static uhpc_particle_shape shape_of(const uint8_t *lab, size_t W, size_t H, uhpc_particle *rec)
{
    uhpc_particle_set all, one = {0};
    assert_int_equal(uhpc_particles_find(lab, W, H, &all, 0), 0);
    for (size_t i = 0; i < all.n; i++)
        if (all.p[i].phase == 1) {
            assert_null(one.p);
            one.p = all.p + i;
            one.n = 1;
        }
    assert_non_null(one.p);
    uhpc_particle_shape s;
    assert_int_equal(uhpc_particles_shape(lab, W, H, &one, &s), 0);
    if (rec)
        *rec = *one.p;
    uhpc_particles_free(&all);
    return s;
}

/* Shapes with values known by hand: ImageJ's traced perimeter is the outline length minus
 * (2 - sqrt 2) per corner (a rectangle has 4, a single pixel 2), Feret the longest vertex
 * distance, MinFeret the narrow width, AR from the second moments ((a^2 - 1)/12 + 1/12 = a^2/12
 * per side a of a rectangle). */
static void test_shapes(void **st)
{
    (void)st;
    enum { W = 64, H = 48 };
    uint8_t lab[W * H];
    const double c = 2 - sqrt(2.0);
    /* one pixel */
    memset(lab, 0, sizeof lab);
    lab[10 * W + 10] = 1;
    uhpc_particle_shape s = shape_of(lab, W, H, NULL);
    assert_true(fabs(s.perimeter - (4 - 2 * c)) < 1e-9);
    assert_true(fabs(s.feret - sqrt(2.0)) < 1e-9);
    assert_true(fabs(s.min_feret - 1) < 1e-9);
    assert_true(fabs(s.aspect_ratio - 1) < 1e-9);
    assert_true(s.circularity == 1); /* 4 pi / 2.83^2 > 1 is capped */
    assert_int_equal(s.on_edge, 0);
    /* a 10 x 5 rectangle, and the same with a hole (the outline excludes holes) */
    memset(lab, 0, sizeof lab);
    for (int y = 20; y < 25; y++)
        for (int x = 30; x < 40; x++)
            lab[y * W + x] = 1;
    s = shape_of(lab, W, H, NULL);
    assert_true(fabs(s.perimeter - (30 - 4 * c)) < 1e-9);
    assert_true(fabs(s.feret - sqrt(125.0)) < 1e-9);
    assert_true(fabs(s.min_feret - 5) < 1e-9);
    assert_true(fabs(s.aspect_ratio - 2) < 1e-9);
    assert_true(fabs(s.circularity - 4 * M_PI * 50 / ((30 - 4 * c) * (30 - 4 * c))) < 1e-9);
    lab[22 * W + 34] = 0;
    uhpc_particle_shape sh = shape_of(lab, W, H, NULL);
    assert_true(fabs(sh.perimeter - s.perimeter) < 1e-9);
    /* a diagonal line of 6 pixels is one 8-connected particle from corner (0,0) to (6,6) */
    memset(lab, 0, sizeof lab);
    for (int k = 0; k < 6; k++)
        lab[(5 + k) * W + 5 + k] = 1;
    s = shape_of(lab, W, H, NULL);
    assert_true(fabs(s.feret - 6 * sqrt(2.0)) < 1e-9);
    assert_true(fabs(s.min_feret - sqrt(2.0)) < 1e-9);
    /* a disc of radius 15 touching the left border */
    memset(lab, 0, sizeof lab);
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++)
            if ((x - 14.5) * (x - 14.5) + (y - 24.5) * (y - 24.5) <= 15 * 15)
                lab[y * W + x] = 1;
    uhpc_particle rec;
    s = shape_of(lab, W, H, &rec);
    fprintf(stderr,
            "disc r = 15: area %llu, perimeter %.3f, circularity %.4f, Feret %.3f, "
            "MinFeret %.3f, AR %.4f\n",
            (unsigned long long)rec.area, s.perimeter, s.circularity, s.feret, s.min_feret,
            s.aspect_ratio);
    assert_int_equal(s.on_edge, 1);
    assert_true(fabs(s.aspect_ratio - 1) < 0.01);
    assert_true(s.feret >= 30 && s.feret < 31.5);
    assert_true(s.min_feret >= 29.5 && s.min_feret <= 30);
    /* the traced polygon follows the staircase: ImageJ's estimate is a few % above 2 pi r */
    assert_true(s.perimeter > 2 * M_PI * 15 && s.perimeter < 1.06 * 2 * M_PI * 15);
    assert_true(s.circularity > 0.9 && s.circularity <= 1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_nmhsa),
                                       cmocka_unit_test(test_patterns),
                                       cmocka_unit_test(test_shapes)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
