/* Band-pass against a direct reference: mirrored padding, naive O(N^4) DFT, the ImageJ filter
 * factor, inverse DFT, crop; plus the analytic response to a constant, the padded size and
 * autoscale percentiles. */
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/imaging.h"

#include <complex.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static void dft2(double complex *a, size_t N, int inverse)
{
    double complex *t = malloc(sizeof *t * N * N);
    double sg = inverse ? 1 : -1;
    for (size_t u = 0; u < N; u++)
        for (size_t v = 0; v < N; v++) {
            double complex s = 0;
            for (size_t y = 0; y < N; y++)
                for (size_t x = 0; x < N; x++)
                    s += a[y * N + x] * cexp(sg * 2 * M_PI * I * ((double)(u * y + v * x) / N));
            t[u * N + v] = inverse ? s / (double)(N * N) : s;
        }
    memcpy(a, t, sizeof *t * N * N);
    free(t);
}

static void test_naive_dft(void **st)
{
    (void)st;
    const size_t W = 10, H = 7;
    uhpc_image in, out;
    assert_int_equal(uhpc_image_alloc(&in, W, H, 8), 0);
    for (size_t y = 0; y < H; y++)
        for (size_t x = 0; x < W; x++)
            in.data[y * W + x] = (float)(50 + 30 * sin(0.9 * x) + 20 * cos(1.7 * y) + (x * y) % 7);
    uhpc_bandpass_params p;
    uhpc_bandpass_defaults(&p);
    p.filter_large = 6;
    p.filter_small = 1.5;
    p.autoscale = 0;
    assert_int_equal(uhpc_bandpass(&in, &out, &p), 0);
    const size_t N = uhpc_bandpass_pad_size(W, H);
    assert_int_equal(N, 16);
    const long ox = 3, oy = 5; /* round((16 - 10) / 2), round((16 - 7) / 2) = round(4.5) */
    double complex *a = malloc(sizeof *a * N * N);
    for (size_t y = 0; y < N; y++)
        for (size_t x = 0; x < N; x++) {
            /* mirrored tiling by hand: period 2W, second half flipped */
            long sx = ((long)x - ox) % (2 * (long)W), sy = ((long)y - oy) % (2 * (long)H);
            if (sx < 0)
                sx += 2 * W;
            if (sy < 0)
                sy += 2 * H;
            if (sx >= (long)W)
                sx = 2 * W - 1 - sx;
            if (sy >= (long)H)
                sy = 2 * H - 1 - sy;
            a[y * N + x] = in.data[sy * W + sx];
        }
    dft2(a, N, 0);
    const double sl = pow(2 * p.filter_large / N, 2), ss = pow(2 * p.filter_small / N, 2);
    for (size_t u = 0; u < N; u++)
        for (size_t v = 0; v < N; v++) {
            double fu = u <= N / 2 ? u : N - u, fv = v <= N / 2 ? v : N - v, r2 = fu * fu + fv * fv;
            double f = (1 - exp(-r2 * sl)) * exp(-r2 * ss);
            if (!u && !v)
                f = 1;
            a[u * N + v] *= f;
        }
    dft2(a, N, 1);
    double maxerr = 0, maxdev = 0;
    for (size_t y = 0; y < H; y++)
        for (size_t x = 0; x < W; x++) {
            double ref = creal(a[(y + oy) * N + x + ox]);
            maxerr = fmax(maxerr, fabs(ref - out.data[y * W + x]));
            maxdev = fmax(maxdev, fabs(ref - in.data[y * W + x]));
        }
    fprintf(stderr, "band-pass vs naive DFT: max error %.3g (filter changed values by %.3g)\n",
            maxerr, maxdev);
    assert_true(maxdev > 5);
    assert_true(maxerr < 1e-3);
    free(a);
    uhpc_image_free(&out);
    /* in place gives the same */
    uhpc_image cp;
    assert_int_equal(uhpc_image_alloc(&cp, W, H, 8), 0);
    memcpy(cp.data, in.data, sizeof(float) * W * H);
    assert_int_equal(uhpc_bandpass(&cp, &cp, &p), 0);
    assert_int_equal(uhpc_bandpass(&in, &out, &p), 0);
    for (size_t i = 0; i < W * H; i++)
        assert_true(fabs(cp.data[i] - out.data[i]) < 1e-5);
    uhpc_image_free(&cp);
    uhpc_image_free(&out);
    uhpc_image_free(&in);
}

static void test_constant_and_sizes(void **st)
{
    (void)st;
    assert_int_equal(uhpc_bandpass_pad_size(8000, 8000), 16384);
    assert_int_equal(uhpc_bandpass_pad_size(800, 600), 2048);
    assert_int_equal(uhpc_bandpass_pad_size(100, 30), 256); /* 150 -> 256 */
    assert_int_equal(uhpc_bandpass_pad_size(128, 10), 256); /* 192 -> 256 */
    assert_int_equal(uhpc_bandpass_work_bytes(8000, 8000), (size_t)16384 * 16386 * 4);
    uhpc_image in, out;
    assert_int_equal(uhpc_image_alloc(&in, 33, 20, 8), 0);
    for (size_t i = 0; i < 33 * 20; i++)
        in.data[i] = 123.0f;
    uhpc_bandpass_params p;
    uhpc_bandpass_defaults(&p);
    assert_int_equal(uhpc_bandpass(&in, &out, &p), 0); /* only DC: untouched */
    for (size_t i = 0; i < 33 * 20; i++)
        assert_true(fabs(out.data[i] - 123.0) < 1e-3);
    uhpc_image_free(&out);
    p.filter_small = 10;
    p.filter_large = 5;
    assert_int_equal(uhpc_bandpass(&in, &out, &p), -1);
    assert_int_equal(uhpc_error_code(), UHPC_ERANGE);
    uhpc_error_clear();
    uhpc_image_free(&in);
}

static void test_quantize(void **st)
{
    (void)st;
    uhpc_image im;
    assert_int_equal(uhpc_image_alloc(&im, 1000, 1, 8), 0);
    for (size_t i = 0; i < 1000; i++)
        im.data[i] = (float)((i * 7919) % 1000); /* a permutation of 0..999 */
    uint16_t q[1000];
    double lo, hi;
    assert_int_equal(uhpc_quantize(&im, q, 8, 1, 1.0, &lo, &hi), 0);
    assert_true(lo == 5 && hi == 994); /* 0.5 % = 5 values saturate at each end */
    for (size_t i = 0; i < 1000; i++) {
        double v = im.data[i], e = (v - 5) * 255.0 / 989.0;
        e = floor(e + 0.5);
        e = e < 0 ? 0 : e > 255 ? 255 : e;
        assert_int_equal(q[i], (int)e);
    }
    uhpc_image_free(&im);
    /* histogram path (> 65536 values): percentiles within one fine bin */
    assert_int_equal(uhpc_image_alloc(&im, 400, 400, 16), 0);
    for (size_t i = 0; i < 160000; i++)
        im.data[i] = (float)(i % 160000) * 0.25f;
    uint16_t *q2 = malloc(sizeof(uint16_t) * 160000);
    assert_int_equal(uhpc_quantize(&im, q2, 16, 1, 1.0, &lo, &hi), 0);
    double step = 40000.0 / (1 << 20);
    assert_true(fabs(lo - 800 * 0.25) < 2 * step + 0.25);
    assert_true(fabs(hi - (160000 - 801) * 0.25) < 2 * step + 0.25);
    free(q2);
    uhpc_image_free(&im);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_naive_dft),
                                       cmocka_unit_test(test_constant_and_sizes),
                                       cmocka_unit_test(test_quantize)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
