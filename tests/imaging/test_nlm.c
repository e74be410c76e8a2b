/* NLM against a brute-force reference (direct patch sums, every offset evaluated on its own, double
 * precision), both weight formulas; parameter table; Immerkaer estimate on pure noise. */
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/imaging.h"

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <string.h>

static double px(const uhpc_image *im, long x, long y)
{
    return im->data[uhpc_reflect(y, (long)im->height) * (long)im->width +
                    uhpc_reflect(x, (long)im->width)];
}

/* Direct definition: for every pixel and every offset in the (2s+1)^2 window except the centre,
 * D = sum over the (2n+1)^2 patch of squared differences; weight from D; the centre gets the
 * largest weight. */
static void nlm_brute(const uhpc_image *in, double *out, int n, int s, double sigma, double h,
                      int ipol)
{
    const double N = (2 * n + 1) * (2 * n + 1), c = 2 * sigma * sigma * N;
    for (long y = 0; y < (long)in->height; y++)
        for (long x = 0; x < (long)in->width; x++) {
            double acc = 0, ws = 0, wm = 0;
            for (int dy = -s; dy <= s; dy++)
                for (int dx = -s; dx <= s; dx++) {
                    if (!dx && !dy)
                        continue;
                    double D = 0;
                    int k0 = ipol ? -n : -n + 1; /* FIJI: 2n x 2n box x-n+1 .. x+n */
                    for (int ky = k0; ky <= n; ky++)
                        for (int kx = k0; kx <= n; kx++) {
                            double t = px(in, x + kx, y + ky) - px(in, x + dx + kx, y + dy + ky);
                            D += t * t;
                        }
                    double e = D - c > 0 ? D - c : 0;
                    double w =
                        ipol ? exp(-e / (h * h * N)) : floor(1000 * h * h / (h * h + e) + 0.5);
                    acc += w * px(in, x + dx, y + dy);
                    ws += w;
                    wm = w > wm ? w : wm;
                }
            acc += wm * px(in, x, y);
            ws += wm;
            out[y * in->width + x] = ws > 1e-30 ? acc / ws : px(in, x, y);
        }
}

static void make_test_image(uhpc_image *im, size_t w, size_t h, unsigned seed)
{
    assert_int_equal(uhpc_image_alloc(im, w, h, 8), 0);
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(r, seed);
    for (size_t y = 0; y < h; y++)
        for (size_t x = 0; x < w; x++) {
            double v = (x > w / 3 ? 160 : 60) + (hypot(x - 0.7 * w, y - 0.4 * h) < 5 ? 60 : 0);
            im->data[y * w + x] = (float)(v + gsl_ran_gaussian(r, 20));
        }
    gsl_rng_free(r);
}

static void check_mode(uhpc_nlm_mode mode, int n, int s, size_t w, size_t h)
{
    uhpc_image in, out;
    make_test_image(&in, w, h, 7u + (unsigned)mode * 13u + (unsigned)n);
    uhpc_nlm_params p;
    uhpc_nlm_defaults(&p);
    p.sigma = 20;
    p.mode = mode;
    p.patch_radius = n;
    p.search_radius = s;
    p.h = mode == UHPC_NLM_IPOL ? 0.4 * 20 * 3 : 0.4 * 20; /* ipol: larger h so weights matter */
    assert_int_equal(uhpc_nlm(&in, &out, &p), 0);
    double *ref = malloc(sizeof(double) * w * h);
    nlm_brute(&in, ref, n, s, p.sigma, p.h, mode == UHPC_NLM_IPOL);
    double maxerr = 0, maxchange = 0;
    size_t nbad = 0;
    for (size_t i = 0; i < w * h; i++) {
        double e = fabs(out.data[i] - ref[i]);
        maxerr = e > maxerr ? e : maxerr;
        nbad += e > 5e-3;
        double c = fabs(ref[i] - in.data[i]);
        maxchange = c > maxchange ? c : maxchange;
    }
    fprintf(stderr, "mode %d n=%d s=%d %zux%zu: max |fast - brute| = %.3g (max change %.3g)\n",
            mode, n, s, w, h, maxerr, maxchange);
    assert_true(maxchange > 5); /* the filter did something */
    /* float running sums vs double; in FIJI mode a weight whose 1000 w lies within rounding noise
     * of a half-integer may round the other way, which moves that one pixel by <= 0.001 |dI| / sum
     * w */
    fprintf(stderr, "  pixels off by > 5e-3: %zu of %zu\n", nbad, w * h);
    assert_true(maxerr < (mode == UHPC_NLM_IPOL ? 5e-3 : 0.2));
    assert_true(nbad <= w * h / 1000);
    free(ref);
    uhpc_image_free(&in);
    uhpc_image_free(&out);
}

static void test_fiji_brute(void **st)
{
    (void)st;
    check_mode(UHPC_NLM_FIJI, 1, 4, 37, 29);
    check_mode(UHPC_NLM_FIJI, 2, 5, 150, 140); /* spans several 128-px tiles */
    check_mode(UHPC_NLM_FIJI, 3, 2, 9, 7);     /* window larger than the image: reflection */
}

static void test_ipol_brute(void **st)
{
    (void)st;
    check_mode(UHPC_NLM_IPOL, 1, 3, 41, 33);
    check_mode(UHPC_NLM_IPOL, 2, 5, 133, 131);
}

static void test_table(void **st)
{
    (void)st;
    struct {
        double sigma;
        int bits, n, s;
        double f;
    } t[] = {{10, 8, 1, 10, 0.40}, {20, 8, 2, 10, 0.40}, {40, 8, 3, 17, 0.35},
             {60, 8, 4, 17, 0.35}, {90, 8, 5, 17, 0.30}, {20 * 257, 16, 2, 10, 0.40}};
    for (size_t i = 0; i < sizeof t / sizeof t[0]; i++) {
        uhpc_nlm_params p;
        uhpc_nlm_defaults(&p);
        p.sigma = t[i].sigma;
        assert_int_equal(uhpc_nlm_resolve(&p, t[i].bits), 0);
        assert_int_equal(p.patch_radius, t[i].n);
        assert_int_equal(p.search_radius, t[i].s);
        assert_true(fabs(p.h - t[i].f * t[i].sigma) < 1e-9);
    }
    uhpc_nlm_params p;
    uhpc_nlm_defaults(&p);
    p.sigma = 20; /* FIJI: smoothing 2 makes sigma 40 for the table and h */
    p.smoothing = 2;
    assert_int_equal(uhpc_nlm_resolve(&p, 8), 0);
    assert_int_equal(p.patch_radius, 3);
    assert_int_equal(p.search_radius, 17);
    assert_true(fabs(p.h - 0.35 * 40) < 1e-9);
    uhpc_nlm_defaults(&p);
    p.sigma = 0;
    assert_int_equal(uhpc_nlm_resolve(&p, 8), -1);
    assert_int_equal(uhpc_error_code(), UHPC_ERANGE);
    uhpc_error_clear();
    p.sigma = -3;
    assert_int_equal(uhpc_nlm_resolve(&p, 8), -1);
    uhpc_error_clear();
}

static void test_immerkaer(void **st)
{
    (void)st;
    uhpc_image im;
    assert_int_equal(uhpc_image_alloc(&im, 400, 300, 8), 0);
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(r, 3);
    for (size_t i = 0; i < 400 * 300; i++) /* smooth ramp + noise: the mask cancels the ramp */
        im.data[i] = (float)(100 + 0.1 * (double)(i % 400) + gsl_ran_gaussian(r, 12));
    gsl_rng_free(r);
    double s;
    assert_int_equal(uhpc_noise_sigma_immerkaer(&im, &s), 0);
    fprintf(stderr, "Immerkaer estimate %.3f for sigma 12\n", s);
    assert_true(fabs(s - 12) < 0.3);
    uhpc_image_free(&im);
}

static void test_device(void **st)
{
    (void)st;
    uhpc_device d;
    assert_int_equal(uhpc_device_resolve(UHPC_DEVICE_AUTO, "nlm", &d), 0);
    assert_int_equal(d, UHPC_DEVICE_CPU);
    assert_int_equal(uhpc_device_resolve(UHPC_DEVICE_GPU, "nlm", &d), -1);
    assert_non_null(strstr(uhpc_error_message(), "gpu"));
    uhpc_error_clear();
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fiji_brute), cmocka_unit_test(test_ipol_brute),
        cmocka_unit_test(test_table),      cmocka_unit_test(test_immerkaer),
        cmocka_unit_test(test_device),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
