/* The whole pipeline: synthetic images with known phase areas (noise sigma 20, smooth brightness
 * gradient) recover the clinker ratio of Eq. 1 within 0.005; the real BSE micrographs of
 * ../shared/data/bse-cem3dmg run through; outputs are written. */
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/imaging.h"

#include <jansson.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

/* Sanitizer builds (Debug, ~20x slower) use smaller images so the suite stays within its time
 * budget; the assertions are the same. */
#if defined(__SANITIZE_ADDRESS__)
#define SYN_SIZE 640
#define SYN_SCALE 1.5
#define SYN_LARGE 250
#define REAL_CROP 400
#else
#define SYN_SIZE 1024
#define SYN_SCALE 2.0
#define SYN_LARGE 300
#define REAL_CROP 0
#endif

static void run_synthetic(uint64_t seed, int bits)
{
    uhpc_synthetic_params sp;
    uhpc_synthetic_defaults(&sp);
    sp.width = sp.height = SYN_SIZE;
    sp.seed = seed;
    sp.bits = bits;
    sp.scale = SYN_SCALE;
    sp.noise_sigma = 20; /* 8-bit units; x 257 in 16-bit */
    sp.gradient = 40;
    uhpc_image img;
    double fr[UHPC_SEG_NPHASES];
    assert_int_equal(uhpc_image_synthetic(&sp, &img, NULL, fr), 0);
    const double truth = fr[UHPC_SEG_CLINKER] / (1 - fr[UHPC_SEG_AGGREGATE]);
    uhpc_segment_params p;
    uhpc_segment_defaults(&p);
    p.nlm.sigma = 20 * (bits == 16 ? 257 : 1);
    p.bandpass.filter_large = SYN_LARGE; /* the paper's 5000 px is for 8000 px mosaics */
    uhpc_segment_result r;
    assert_int_equal(uhpc_segment(&img, &p, &r), 0);
    fprintf(stderr,
            "seed %llu, %d-bit: x = %.5f, truth %.5f (error %+.5f); fractions %.4f %.4f "
            "%.4f %.4f (truth %.4f %.4f %.4f %.4f)\n",
            (unsigned long long)seed, bits, r.clinker_ratio, truth, r.clinker_ratio - truth,
            r.area_fraction[0], r.area_fraction[1], r.area_fraction[2], r.area_fraction[3], fr[0],
            fr[1], fr[2], fr[3]);
    assert_true(fabs(r.clinker_ratio - truth) < 0.005);
    double sum = 0;
    for (int k = 0; k < UHPC_SEG_NPHASES; k++)
        sum += r.area_fraction[k];
    assert_true(fabs(sum - 1) < 1e-12);
    for (int q = 1; q < r.km.k; q++)
        assert_true(r.km.center[q] > r.km.center[q - 1]);
    /* the gradient matters: without the band-pass the matrix splits or the ratio drifts */
    uhpc_segment_result_free(&r);
    uhpc_image_free(&img);
}

static void test_synthetic_8bit(void **st)
{
    (void)st;
    run_synthetic(1, 8);
}

static void test_synthetic_16bit(void **st)
{
    (void)st;
    run_synthetic(3, 16);
}

static void test_real_bse(void **st)
{
    (void)st;
    const char *names[3] = {"SampleA.bmp", "SampleB.bmp", "SampleC.bmp"};
    int ran = 0;
    for (int i = 0; i < 3; i++) {
        char rel[256], path[4096];
        snprintf(rel, sizeof rel, "data/bse-cem3dmg/%s", names[i]);
        if (!tu_shared(path, sizeof path, rel))
            continue;
        ran++;
        uhpc_image img;
        assert_int_equal(uhpc_image_read(path, &img), 0);
#if REAL_CROP
        if (img.width > REAL_CROP && img.height > REAL_CROP) {
            for (size_t y = 0; y < REAL_CROP; y++)
                memmove(img.data + y * REAL_CROP, img.data + y * img.width,
                        REAL_CROP * sizeof(float));
            img.width = img.height = REAL_CROP;
        }
#endif
        uhpc_segment_params p;
        uhpc_segment_defaults(&p);
        uhpc_segment_result r;
        assert_int_equal(uhpc_segment(&img, &p, &r), 0);
        double sum = 0;
        for (int k = 0; k < UHPC_SEG_NPHASES; k++) {
            sum += r.area_fraction[k];
            assert_true(r.area_fraction[k] >= 0);
        }
        for (int q = 1; q < r.km.k; q++)
            assert_true(r.km.center[q] > r.km.center[q - 1]);
        fprintf(
            stderr, "%s: x = %.4f, fractions %.4f %.4f %.4f %.4f, centres %.1f %.1f %.1f %.1f\n",
            names[i], r.clinker_ratio, r.area_fraction[0], r.area_fraction[1], r.area_fraction[2],
            r.area_fraction[3], r.km.center[0], r.km.center[1], r.km.center[2], r.km.center[3]);
        assert_true(fabs(sum - 1) < 1e-12);
        /* cement paste: unhydrated clinker is a minor but present phase of the binder */
        assert_true(r.clinker_ratio > 0.01 && r.clinker_ratio < 0.6);
        char dir[4096];
        snprintf(dir, sizeof dir, "%s/seg_%d", tu_tmpdir(), i);
        assert_int_equal(uhpc_mkdir_p(dir), 0);
        uhpc_pathlist wr = {0};
        assert_int_equal(uhpc_segment_write(dir, path, &img, &p, &r, &wr), 0);
        assert_int_equal(wr.n, 5);
        struct stat sb;
        char f[4200];
        snprintf(f, sizeof f, "%s/overlay.png", dir);
        assert_int_equal(stat(f, &sb), 0);
        assert_true(sb.st_size > 1000);
        snprintf(f, sizeof f, "%s/labels.tif", dir);
        uint8_t *lab;
        size_t w, h;
        assert_int_equal(uhpc_labels_read_tiff(f, &lab, &w, &h), 0);
        assert_memory_equal(lab, r.labels, w * h);
        free(lab);
        snprintf(f, sizeof f, "%s/segment.json", dir);
        json_error_t je;
        json_t *o = json_load_file(f, 0, &je);
        assert_non_null(o);
        const char *keys[] = {"image",         "width",         "height",          "pixel_size_um",
                              "area_fraction", "clinker_ratio", "cluster_centers", "particles",
                              "parameters",    "timings_s"};
        for (size_t k = 0; k < sizeof keys / sizeof keys[0]; k++)
            assert_non_null(json_object_get(o, keys[k]));
        assert_true(json_is_null(json_object_get(o, "pixel_size_um")));
        assert_non_null(json_object_get(json_object_get(o, "particles"), "clinker"));
        json_decref(o);
        uhpc_pathlist_free(&wr);
        uhpc_segment_result_free(&r);
        uhpc_image_free(&img);
    }
    if (!ran)
        skip();
}

static void test_errors(void **st)
{
    (void)st;
    uhpc_image img;
    assert_int_equal(uhpc_image_alloc(&img, 64, 64, 8), 0);
    for (size_t i = 0; i < 64 * 64; i++)
        img.data[i] = (float)(i % 3); /* only 3 grey levels */
    uhpc_segment_params p;
    uhpc_segment_defaults(&p);
    p.do_nlm = 0;
    p.do_bandpass = 0;
    p.bandpass.autoscale = 0;
    uhpc_segment_result r;
    uhpc_error_clear();
    assert_int_equal(uhpc_segment(&img, &p, &r), -1);
    assert_non_null(strstr(uhpc_error_message(), "distinct grey levels"));
    uhpc_error_clear();
    uhpc_segment_defaults(&p);
    p.nlm.sigma = -1;
    assert_int_equal(uhpc_segment(&img, &p, &r), -1);
    assert_int_equal(uhpc_error_code(), UHPC_ERANGE);
    uhpc_error_clear();
    uhpc_segment_defaults(&p);
    p.min_particle_um2 = 5; /* no pixel size known */
    assert_int_equal(uhpc_segment(&img, &p, &r), -1);
    assert_int_equal(uhpc_error_code(), UHPC_EINVAL);
    uhpc_error_clear();
    uhpc_image_free(&img);
}

int main(void)
{
    uhpc_quiet = 1;
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_synthetic_8bit), cmocka_unit_test(test_synthetic_16bit),
        cmocka_unit_test(test_real_bse), cmocka_unit_test(test_errors)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
