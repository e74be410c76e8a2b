/* uhpc stitch pairwise registration: tiles cut at known sub-pixel offsets (Keys cubic sampling of
 * a smoothed synthetic BSE image, independent of the code under test) with noise and brightness
 * offsets must be registered to < 0.5 px; featureless overlaps must be rejected. */
#include "stitch_tu.h"
#include "test_util.h"

#include <stdio.h>

static uhpc_image src;

static int setup(void **state)
{
    (void)state;
    return tu_source(1100, 1100, 7, &src);
}

static int teardown(void **state)
{
    (void)state;
    uhpc_image_free(&src);
    return 0;
}

/* Register n random pairs: b at a + nominal + jitter; returns max / rms error. */
static void run_pairs(int vertical, int n, double jitter, double noise, double *maxe, double *rms,
                      int *rejected)
{
    uhpc_stitch_params p;
    uhpc_stitch_defaults(&p);
    tu_rng rng = {vertical ? 11 : 5};
    const size_t T = 384;
    const double nominal[2] = {vertical ? 0 : 0.8 * T, vertical ? 0.8 * T : 0};
    double se = 0;
    *maxe = 0;
    *rejected = 0;
    for (int k = 0; k < n; k++) {
        double ax = 40 + 20 * tu_uniform(&rng), ay = 40 + 20 * tu_uniform(&rng);
        double ex = jitter * (2 * tu_uniform(&rng) - 1), ey = jitter * (2 * tu_uniform(&rng) - 1);
        double bx = ax + nominal[0] + ex, by = ay + nominal[1] + ey;
        uhpc_image a, b;
        tu_cut(&src, ax, ay, T, T, noise, 20 * (2 * tu_uniform(&rng) - 1), &rng, &a);
        tu_cut(&src, bx, by, T, T, noise, 20 * (2 * tu_uniform(&rng) - 1), &rng, &b);
        uhpc_stitch_link l;
        assert_int_equal(uhpc_stitch_pair(&a, &b, nominal, &p, &l), 0);
        if (getenv("TU_DEBUG"))
            fprintf(stderr, "found %.3f %.3f true %.3f %.3f r %.3f rank %d\n", l.shift[0],
                    l.shift[1], bx - ax, by - ay, l.r, l.peak_rank);
        if (l.status != UHPC_LINK_OK) {
            (*rejected)++;
        } else {
            double e = hypot(l.shift[0] - (bx - ax), l.shift[1] - (by - ay));
            se += e * e;
            if (e > *maxe)
                *maxe = e;
            assert_true(l.r > 0.5);
        }
        uhpc_image_free(&a);
        uhpc_image_free(&b);
    }
    *rms = sqrt(se / (n - *rejected));
}

static void test_pair_subpixel_horizontal(void **state)
{
    (void)state;
    double maxe, rms;
    int rej;
    run_pairs(0, 24, 30, 8, &maxe, &rms, &rej);
    fprintf(stderr, "horizontal pairs, jitter 30 px, noise 8: max error %.3f px, rms %.3f px\n",
            maxe, rms);
    /* required: 0.5 px; reached (measured): max 0.06 px, rms 0.03 px */
    assert_int_equal(rej, 0);
    assert_true(maxe < 0.15);
    assert_true(rms < 0.08);
}

static void test_pair_subpixel_vertical(void **state)
{
    (void)state;
    double maxe, rms;
    int rej;
    run_pairs(1, 24, 30, 8, &maxe, &rms, &rej);
    fprintf(stderr, "vertical pairs, jitter 30 px, noise 8: max error %.3f px, rms %.3f px\n", maxe,
            rms);
    /* required: 0.5 px; reached (measured): max 0.06 px, rms 0.03 px */
    assert_int_equal(rej, 0);
    assert_true(maxe < 0.15);
    assert_true(rms < 0.08);
}

static void test_pair_noise_free(void **state)
{
    (void)state;
    double maxe, rms;
    int rej;
    run_pairs(0, 12, 5, 0, &maxe, &rms, &rej);
    fprintf(stderr, "noise-free pairs: max error %.3f px, rms %.3f px\n", maxe, rms);
    assert_int_equal(rej, 0);
    assert_true(maxe < 0.05);
}

/* a featureless tile (constant + noise) correlates with nothing */
static void test_pair_featureless(void **state)
{
    (void)state;
    uhpc_stitch_params p;
    uhpc_stitch_defaults(&p);
    tu_rng rng = {3};
    uhpc_image a, b;
    tu_cut(&src, 50, 50, 384, 384, 8, 0, &rng, &a);
    uhpc_image_alloc(&b, 384, 384, 8);
    for (size_t i = 0; i < 384 * 384; i++)
        b.data[i] = (float)floor(128 + 8 * tu_gauss(&rng) + 0.5);
    const double nominal[2] = {307.2, 0};
    uhpc_stitch_link l;
    assert_int_equal(uhpc_stitch_pair(&a, &b, nominal, &p, &l), 0);
    fprintf(stderr, "featureless pair: r = %.3f\n", l.r);
    assert_int_equal(l.status, UHPC_LINK_REJECTED);
    assert_true(l.r < 0.3);
    /* an exactly constant tile has no variance: r = 0, rejected */
    for (size_t i = 0; i < 384 * 384; i++)
        b.data[i] = 100;
    assert_int_equal(uhpc_stitch_pair(&a, &b, nominal, &p, &l), 0);
    assert_int_equal(l.status, UHPC_LINK_REJECTED);
    assert_true(fabs(l.r) < 1e-9);
    uhpc_image_free(&a);
    uhpc_image_free(&b);
}

/* tiles that do not overlap at the nominal offset give a rejected link, not an error */
static void test_pair_no_overlap(void **state)
{
    (void)state;
    uhpc_stitch_params p;
    uhpc_stitch_defaults(&p);
    tu_rng rng = {4};
    uhpc_image a, b;
    tu_cut(&src, 50, 50, 64, 64, 0, 0, &rng, &a);
    tu_cut(&src, 200, 50, 64, 64, 0, 0, &rng, &b);
    const double nominal[2] = {150, 0};
    uhpc_stitch_link l;
    assert_int_equal(uhpc_stitch_pair(&a, &b, nominal, &p, &l), 0);
    assert_int_equal(l.status, UHPC_LINK_REJECTED);
    assert_true(isnan(l.shift[0]));
    uhpc_image_free(&a);
    uhpc_image_free(&b);
}

/* a larger error than half the crop: the peak wraps around and the NCC must pick p - N */
static void test_pair_wraparound(void **state)
{
    (void)state;
    uhpc_stitch_params p;
    uhpc_stitch_defaults(&p);
    tu_rng rng = {9};
    const size_t T = 400;
    uhpc_image a, b;
    /* nominal overlap 160 px wide (crop 160), true shift 70 px further left: |e| > 160 / 2 */
    double ax = 60.25, ay = 80.5, bx = ax + 240 - 70.4, by = ay + 12.3;
    tu_cut(&src, ax, ay, T, T, 4, 0, &rng, &a);
    tu_cut(&src, bx, by, T, T, 4, 0, &rng, &b);
    const double nominal[2] = {240, 0};
    uhpc_stitch_link l;
    assert_int_equal(uhpc_stitch_pair(&a, &b, nominal, &p, &l), 0);
    fprintf(stderr, "wrap-around: found (%.3f, %.3f), true (%.3f, %.3f)\n", l.shift[0], l.shift[1],
            bx - ax, by - ay);
    assert_int_equal(l.status, UHPC_LINK_OK);
    assert_true(fabs(l.shift[0] - (bx - ax)) < 0.5);
    assert_true(fabs(l.shift[1] - (by - ay)) < 0.5);
    /* the default search radius (160 px, the overlap's narrow side) admits it; 50 px does not */
    p.max_shift = 50;
    assert_int_equal(uhpc_stitch_pair(&a, &b, nominal, &p, &l), 0);
    assert_false(l.status == UHPC_LINK_OK && fabs(l.shift[0] - (bx - ax)) < 0.5);
    uhpc_image_free(&a);
    uhpc_image_free(&b);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pair_subpixel_horizontal),
        cmocka_unit_test(test_pair_subpixel_vertical),
        cmocka_unit_test(test_pair_noise_free),
        cmocka_unit_test(test_pair_featureless),
        cmocka_unit_test(test_pair_no_overlap),
        cmocka_unit_test(test_pair_wraparound),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
