/* The accuracy target at the paper's mosaic size: synthetic BSE images of 8000 x 8000 px, 8- and
 * 16-bit, with a brightness gradient, segmented with the default options (band-pass large limit
 * 0.625 x the side = 5000 px, sigma 20 grey levels of 8 bit scaled to the depth) recover the
 * clinker ratio x of Eq. 1 within 0.005 of the truth map's. About 1.5 GiB and 1-2 minutes an
 * image on 2 cores: label "long", outside the default suite. */
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/imaging.h"

#include <math.h>

#define SIDE 8000

static void run(int bits, uint64_t seed, double gradient)
{
    uhpc_synthetic_params sp;
    uhpc_synthetic_defaults(&sp); /* the generator's own grain sizes and noise (sigma 20) */
    sp.width = sp.height = SIDE;
    sp.bits = bits;
    sp.seed = seed;
    sp.gradient = gradient;
    uhpc_image img;
    double fr[UHPC_SEG_NPHASES];
    assert_int_equal(uhpc_image_synthetic(&sp, &img, NULL, fr), 0);
    const double truth = fr[UHPC_SEG_CLINKER] / (1 - fr[UHPC_SEG_AGGREGATE]);
    uhpc_segment_params p;
    uhpc_segment_defaults(&p);
    uhpc_segment_result r;
    assert_int_equal(uhpc_segment(&img, &p, &r), 0);
    fprintf(stderr,
            "%d px %d-bit, seed %llu, gradient %g: x = %.5f, truth %.5f (error %+.5f), L = %g px, "
            "sigma %g; fractions %.4f %.4f %.4f %.4f (truth %.4f %.4f %.4f %.4f)\n",
            SIDE, bits, (unsigned long long)seed, gradient, r.clinker_ratio, truth,
            r.clinker_ratio - truth, r.filter_large, r.sigma, r.area_fraction[0],
            r.area_fraction[1], r.area_fraction[2], r.area_fraction[3], fr[0], fr[1], fr[2], fr[3]);
    assert_true(fabs(r.filter_large - 5000) < 1e-9);
    assert_true(fabs(r.sigma - (bits == 16 ? 5140 : 20)) < 1e-9);
    assert_true(fabs(r.clinker_ratio - truth) <= 0.005);
    /* each phase is found, not only the ratio: fractions within 0.01 of the truth map's */
    for (int k = 0; k < UHPC_SEG_NPHASES; k++)
        assert_true(fabs(r.area_fraction[k] - fr[k]) < 0.01);
    assert_int_equal(r.nwarnings, 0);
    uhpc_segment_result_free(&r);
    uhpc_image_free(&img);
}

static void test_8000_8bit(void **st)
{
    (void)st;
    run(8, 3, 40);
}

static void test_8000_16bit(void **st)
{
    (void)st;
    run(16, 3, 40);
}

int main(void)
{
    uhpc_quiet = 1;
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_8000_8bit),
                                       cmocka_unit_test(test_8000_16bit)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
