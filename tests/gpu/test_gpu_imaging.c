/* GPU imaging (issue: GPU imaging): CUDA NLM (both weight modes) and cuFFT band-pass equal the
 * CPU results within one grey level on every pixel (8-bit) on random images, a synthetic BSE
 * image and the real BSE images of ../shared/data/bse-cem3dmg; banded processing (small GPU
 * memory budget) equals the single-band result exactly. Skipped (77) without a CUDA device. */
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/imaging.h"

#include <math.h>
#include <string.h>

static double max_grey_diff(const uhpc_image *a, const uhpc_image *b)
{
    double m = 0;
    for (size_t i = 0; i < a->width * a->height; i++) {
        double d = fabs(rint(a->data[i]) - rint(b->data[i]));
        m = d > m || isnan(d) ? (isnan(d) ? INFINITY : d) : m;
    }
    return m;
}

static void check_nlm(const uhpc_image *img, uhpc_nlm_mode mode, const char *what)
{
    uhpc_nlm_params p;
    uhpc_nlm_defaults(&p);
    p.mode = mode;
    p.sigma = 20;
    uhpc_image c, g;
    p.device = UHPC_DEVICE_CPU;
    assert_int_equal(uhpc_nlm(img, &c, &p), 0);
    p.device = UHPC_DEVICE_GPU;
    double t0 = uhpc_now();
    assert_int_equal(uhpc_nlm(img, &g, &p), 0);
    double t1 = uhpc_now();
    double d = max_grey_diff(&c, &g), mf = 0;
    for (size_t i = 0; i < img->width * img->height; i++)
        mf = fmax(mf, fabs(c.data[i] - g.data[i]));
    printf("nlm %-5s %-22s %zux%zu: max |cpu - gpu| %.3g (float), %.0f grey levels; gpu %.3f s\n",
           mode == UHPC_NLM_FIJI ? "fiji" : "ipol", what, img->width, img->height, mf, d, t1 - t0);
    assert_true(d <= 1.0);
    /* banded: a budget that forces several bands gives the same pixels */
    char budget[64];
    snprintf(budget, sizeof budget, "%zu", img->width * img->height * 4 * 3 / 2 + (1u << 20));
    setenv("UHPC_GPU_MEM_BUDGET", budget, 1);
    uhpc_image b;
    assert_int_equal(uhpc_nlm(img, &b, &p), 0);
    unsetenv("UHPC_GPU_MEM_BUDGET");
    assert_memory_equal(b.data, g.data, sizeof(float) * img->width * img->height);
    uhpc_image_free(&b);
    uhpc_image_free(&c);
    uhpc_image_free(&g);
}

static void check_bandpass(const uhpc_image *img, const char *what)
{
    uhpc_bandpass_params p;
    uhpc_bandpass_defaults(&p);
    uhpc_image c, g;
    p.device = UHPC_DEVICE_CPU;
    assert_int_equal(uhpc_bandpass(img, &c, &p), 0);
    p.device = UHPC_DEVICE_GPU;
    assert_int_equal(uhpc_bandpass(img, &g, &p), 0);
    size_t n = img->width * img->height;
    uint16_t *qc = malloc(2 * n), *qg = malloc(2 * n);
    double lo, hi;
    assert_int_equal(uhpc_quantize(&c, qc, 8, 1, 1.0, &lo, &hi), 0);
    assert_int_equal(uhpc_quantize(&g, qg, 8, 1, 1.0, &lo, &hi), 0);
    int md = 0;
    double mf = 0;
    for (size_t i = 0; i < n; i++) {
        int d = abs((int)qc[i] - (int)qg[i]);
        md = d > md ? d : md;
        mf = fmax(mf, fabs(c.data[i] - g.data[i]));
    }
    printf("bandpass %-22s %zux%zu: max |cpu - gpu| %.3g (float), %d grey levels after autoscale\n",
           what, img->width, img->height, mf, md);
    assert_true(md <= 1);
    free(qc);
    free(qg);
    uhpc_image_free(&c);
    uhpc_image_free(&g);
}

static void test_gpu_imaging(void **st)
{
    (void)st;
    if (!uhpc_imaging_gpu_available()) {
        uhpc_nlm_params p;
        uhpc_nlm_defaults(&p);
        p.device = UHPC_DEVICE_GPU;
        uhpc_image img, o;
        uhpc_image_alloc(&img, 16, 16, 8);
        uhpc_error_clear();
        assert_int_equal(uhpc_nlm(&img, &o, &p), -1); /* refused with a message */
        fprintf(stderr, "SKIP: no CUDA device: %s\n", uhpc_error_message());
        uhpc_image_free(&img);
        exit(77);
    }
    /* random image */
    uhpc_image r;
    assert_int_equal(uhpc_image_alloc(&r, 301, 203, 8), 0);
    uint64_t s = 12345;
    for (size_t i = 0; i < r.width * r.height; i++) {
        s = s * 6364136223846793005ULL + 1442695040888963407ULL;
        r.data[i] = (float)((s >> 33) % 256);
    }
    check_nlm(&r, UHPC_NLM_FIJI, "random");
    check_nlm(&r, UHPC_NLM_IPOL, "random");
    check_bandpass(&r, "random");
    uhpc_image_free(&r);
    /* synthetic BSE image */
    uhpc_synthetic_params sp;
    uhpc_synthetic_defaults(&sp);
    sp.width = 640;
    sp.height = 480;
    double fr[UHPC_SEG_NPHASES];
    assert_int_equal(uhpc_image_synthetic(&sp, &r, NULL, fr), 0);
    check_nlm(&r, UHPC_NLM_FIJI, "synthetic");
    check_nlm(&r, UHPC_NLM_IPOL, "synthetic");
    check_bandpass(&r, "synthetic");
    uhpc_image_free(&r);
    /* real BSE images */
    const char *names[] = {"SampleA.bmp", "SampleB.bmp", "SampleC.bmp"};
    for (int k = 0; k < 3; k++) {
        char path[4096], rel[128];
        snprintf(rel, sizeof rel, "data/bse-cem3dmg/%s", names[k]);
        if (!tu_shared(path, sizeof path, rel))
            continue;
        assert_int_equal(uhpc_image_read(path, &r), 0);
        check_nlm(&r, UHPC_NLM_FIJI, names[k]);
        check_bandpass(&r, names[k]);
        uhpc_image_free(&r);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_gpu_imaging)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
