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

/* Sanitizer builds (Debug, ~20x slower) use smaller images (and one of the three real images for
 * the phase sanity checks) so the suite stays within its time budget; the assertions are the
 * same. */
#if defined(__SANITIZE_ADDRESS__)
#define SYN_SIZE 640
#define SYN_SCALE 1.5
#define SYN_LARGE 250
#define REAL_CROP 400
#define REAL_SANITY_IMAGES 1
#else
#define REAL_SANITY_IMAGES 3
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

static int has_warning(const uhpc_segment_result *r, const char *part)
{
    for (int k = 0; k < r->nwarnings; k++)
        if (strstr(r->warning[k], part))
            return 1;
    return 0;
}

/* x of Eq. 1 from the truth map over the pixels with ok[i] != 0 (all when ok is NULL) */
static double truth_ratio(const uint8_t *truth, const uint8_t *ok, size_t n)
{
    uint64_t c[UHPC_SEG_NPHASES] = {0}, all = 0;
    for (size_t i = 0; i < n; i++)
        if (!ok || ok[i])
            c[truth[i]]++, all++;
    return (double)c[UHPC_SEG_CLINKER] / (double)(all - c[UHPC_SEG_AGGREGATE]);
}

static void synthetic_image(size_t size, int bits, uint64_t seed, uhpc_image *img, uint8_t **truth)
{
    uhpc_synthetic_params sp;
    uhpc_synthetic_defaults(&sp);
    sp.width = sp.height = size;
    sp.seed = seed;
    sp.bits = bits;
    sp.gradient = 40;
    *truth = malloc(size * size);
    assert_non_null(*truth);
    double fr[UHPC_SEG_NPHASES];
    assert_int_equal(uhpc_image_synthetic(&sp, img, *truth, fr), 0);
}

/* Without --bandpass and --sigma the limits follow the image: 0.625 x the side, 20 grey levels of
 * 8 bit x 257 in 16 bit; the paper's 3:5000 on a 1024 px image is flagged. */
static void test_defaults_follow_image(void **st)
{
    (void)st;
    uhpc_image img;
    uint8_t *truth;
    synthetic_image(SYN_SIZE, 16, 7, &img, &truth);
    const double tx = truth_ratio(truth, NULL, img.width * img.height);
    uhpc_segment_params p;
    uhpc_segment_defaults(&p);
    uhpc_segment_result r;
    assert_int_equal(uhpc_segment(&img, &p, &r), 0);
    fprintf(stderr,
            "defaults, %d px 16-bit: x = %.5f, truth %.5f (error %+.5f), L = %g, sigma %g\n",
            SYN_SIZE, r.clinker_ratio, tx, r.clinker_ratio - tx, r.filter_large, r.sigma);
    assert_true(fabs(r.filter_large - 0.625 * SYN_SIZE) < 1e-9);
    assert_true(fabs(r.filter_small - 3) < 1e-12);
    assert_true(fabs(r.sigma - 20 * 257) < 1e-9);
    assert_true(fabs(r.clinker_ratio - tx) < 0.005);
    assert_int_equal(r.nwarnings, 0); /* four well separated synthetic phases: no sanity warning */
    /* the shapes measured from the pipeline's component map equal those from the labels alone */
    uhpc_particle_shape *sh = malloc((r.ps.n + 1) * sizeof *sh);
    assert_non_null(sh);
    assert_int_equal(uhpc_particles_shape(r.labels, r.width, r.height, &r.ps, sh), 0);
    assert_true(r.ps.n > 100);
    for (size_t i = 0; i < r.ps.n; i++) {
        assert_true(sh[i].perimeter == r.shape[i].perimeter);
        assert_true(sh[i].feret == r.shape[i].feret);
        assert_true(sh[i].min_feret == r.shape[i].min_feret);
        assert_true(sh[i].aspect_ratio == r.shape[i].aspect_ratio);
        assert_int_equal(sh[i].on_edge, r.shape[i].on_edge);
    }
    free(sh);
    uhpc_segment_result_free(&r);
    /* too many clusters for four phases: a cluster split off one phase is flagged */
    p.clusters = 6;
    uhpc_segment_default_phases(6, p.phase_of);
    assert_int_equal(uhpc_segment(&img, &p, &r), 0);
    for (int k = 0; k < r.nwarnings; k++)
        fprintf(stderr, "  K = 6: %s\n", r.warning[k]);
    assert_true(has_warning(&r, "overlap") || has_warning(&r, "holds only"));
    uhpc_segment_result_free(&r);
    /* the paper's exact settings */
    uhpc_segment_defaults(&p);
    uhpc_segment_paper(&p);
    assert_int_equal(uhpc_segment(&img, &p, &r), 0);
    assert_true(fabs(r.filter_large - 5000) < 1e-12);
    assert_true(fabs(r.sigma - 20) < 1e-12);
    assert_true(has_warning(&r, "large limit 5000 px exceeds the image"));
    uhpc_segment_result_free(&r);
    uhpc_image_free(&img);
    free(truth);
}

/* A zero border (a stitched mosaic's uncovered edge, a data bar) is excluded by value, by a mask
 * or by a region of interest: fractions and x are over the analysed pixels only. */
static void test_mask(void **st)
{
    (void)st;
    uhpc_image img;
    uint8_t *truth;
    synthetic_image(SYN_SIZE, 8, 11, &img, &truth);
    const size_t W = img.width, H = img.height, n = W * H, bx = W / 10, by = H / 8;
    uint8_t *ok = malloc(n);
    assert_non_null(ok);
    for (size_t y = 0; y < H; y++)
        for (size_t x = 0; x < W; x++) {
            ok[y * W + x] = x >= bx && y >= by;
            if (!ok[y * W + x])
                img.data[y * W + x] = 0;
        }
    const double tx = truth_ratio(truth, ok, n);
    uhpc_segment_params p;
    uhpc_segment_result r;
    /* unmasked: the border is a phase of its own and x is off */
    uhpc_segment_defaults(&p);
    assert_int_equal(uhpc_segment(&img, &p, &r), 0);
    const double x_unmasked = r.clinker_ratio, pore_unmasked = r.area_fraction[UHPC_SEG_PORE];
    uhpc_segment_result_free(&r);
    /* the mask */
    p.mask = ok;
    assert_int_equal(uhpc_segment(&img, &p, &r), 0);
    const double x_mask = r.clinker_ratio;
    fprintf(stderr,
            "zero border (%.1f %% of the image): unmasked x %.5f, pore %.4f; with mask x %.5f, "
            "pore %.4f; truth x %.5f\n",
            100.0 * (double)(n - (W - bx) * (H - by)) / (double)n, x_unmasked, pore_unmasked,
            x_mask, r.area_fraction[UHPC_SEG_PORE], tx);
    /* unmasked, the border is counted as pore */
    assert_true(pore_unmasked > 0.15);
    assert_true(r.area_fraction[UHPC_SEG_PORE] < 0.05);
    assert_true(fabs(x_mask - tx) < 0.005);
    assert_int_equal(r.analysed_px, (W - bx) * (H - by));
    assert_int_equal(r.labels[0], UHPC_SEG_EXCLUDED);
    assert_true(r.labels[H * W - 1] < UHPC_SEG_NPHASES);
    double sum = 0;
    for (int k = 0; k < UHPC_SEG_NPHASES; k++)
        sum += r.area_fraction[k];
    assert_true(fabs(sum - 1) < 1e-12);
    uint64_t hs = 0;
    for (size_t v = 0; v < r.nbins; v++)
        hs += r.hist[v];
    assert_int_equal(hs, r.analysed_px); /* k-means saw the analysed pixels only */
    for (size_t c = 0; c < r.ps.n; c++)
        assert_true(r.ps.p[c].phase < UHPC_SEG_NPHASES && r.ps.p[c].phase != UHPC_SEG_MATRIX);
    uhpc_segment_result_free(&r);
    /* the same area as a region of interest: the same pixels analysed, the same answer */
    p.mask = NULL;
    p.roi[0] = (long)bx, p.roi[1] = (long)by, p.roi[2] = (long)(W - bx), p.roi[3] = (long)(H - by);
    assert_int_equal(uhpc_segment(&img, &p, &r), 0);
    assert_true(r.clinker_ratio == x_mask);
    uhpc_segment_result_free(&r);
    /* by value: the border and any interior 0 */
    memset(p.roi, 0, sizeof p.roi);
    p.exclude_value_set = 1;
    p.exclude_value = 0;
    assert_int_equal(uhpc_segment(&img, &p, &r), 0);
    assert_true(fabs(r.clinker_ratio - tx) < 0.005);
    assert_true(r.analysed_px <= (W - bx) * (H - by));
    uhpc_segment_result_free(&r);
    /* bad region: outside the image */
    p.exclude_value_set = 0;
    p.roi[0] = 10, p.roi[1] = 10, p.roi[2] = (long)W, p.roi[3] = 20;
    uhpc_error_clear();
    assert_int_equal(uhpc_segment(&img, &p, &r), -1);
    assert_non_null(strstr(uhpc_error_message(), "--roi 10,10"));
    uhpc_error_clear();
    free(ok);
    free(truth);
    uhpc_image_free(&img);
}

/* Real cement paste (../shared/data/bse-cem3dmg): true pores are rare and form no cluster, so the
 * darkest cluster is hydrated matrix. The sanity check says so; following its advice (map it as
 * matrix) the clinker fraction agrees between K = 3 and K = 4 within 0.03. */
static void test_phase_sanity_real(void **st)
{
    (void)st;
    const char *names[3] = {"SampleA.bmp", "SampleB.bmp", "SampleC.bmp"};
    int ran = 0;
    for (int i = 0; i < REAL_SANITY_IMAGES; i++) {
        char rel[256], path[4096];
        snprintf(rel, sizeof rel, "data/bse-cem3dmg/%s", names[i]);
        if (!tu_shared(path, sizeof path, rel))
            continue;
        ran++;
        uhpc_image img;
        assert_int_equal(uhpc_image_read(path, &img), 0);
        uhpc_segment_params p;
        uhpc_segment_result r;
        /* the concrete mapping on a paste declared without aggregate */
        uhpc_segment_defaults(&p);
        p.no_aggregate = 1;
        assert_int_equal(uhpc_segment(&img, &p, &r), 0);
        for (int k = 0; k < r.nwarnings; k++)
            fprintf(stderr, "%s K = 4: %s\n", names[i], r.warning[k]);
        assert_true(r.area_fraction[UHPC_SEG_PORE] > 0.3);
        assert_true(has_warning(&r, "pore cluster holds"));
        assert_true(has_warning(&r, "material declared without aggregate"));
        uhpc_segment_result_free(&r);
        /* the advice followed, K = 3 and K = 4 */
        double clk[2];
        for (int k = 3; k <= 4; k++) {
            uhpc_segment_defaults(&p);
            p.no_aggregate = 1;
            p.clusters = k;
            assert_int_equal(uhpc_segment_parse_phases(k == 3 ? "matrix,matrix,clinker"
                                                              : "matrix,matrix,matrix,clinker",
                                                       k, p.phase_of),
                             0);
            assert_int_equal(uhpc_segment(&img, &p, &r), 0);
            for (int w = 0; w < r.nwarnings; w++)
                fprintf(stderr, "%s K = %d (advice): %s\n", names[i], k, r.warning[w]);
            assert_false(has_warning(&r, "pore cluster holds"));
            assert_false(has_warning(&r, "without aggregate"));
            clk[k - 3] = r.area_fraction[UHPC_SEG_CLINKER];
            uhpc_segment_result_free(&r);
        }
        fprintf(stderr, "%s: clinker fraction K = 3 %.4f, K = 4 %.4f\n", names[i], clk[0], clk[1]);
        assert_true(fabs(clk[0] - clk[1]) < 0.03);
        uhpc_image_free(&img);
    }
    if (!ran) {
        fprintf(stderr, "notice: ../shared/data/bse-cem3dmg absent, real-image checks skipped\n");
        skip();
    }
}

/* The same micrograph in 16 bit (x 257) gives the same answer with the default sigma, which
 * follows the depth (20 grey levels of 8 bit were 20 of 65535: hardly any denoising). */
static void test_real_16bit(void **st)
{
    (void)st;
    char path[4096];
    if (!tu_shared(path, sizeof path, "data/bse-cem3dmg/SampleA.bmp")) {
        fprintf(stderr, "notice: ../shared/data/bse-cem3dmg absent, 16-bit check skipped\n");
        skip();
    }
    uhpc_image a, b;
    assert_int_equal(uhpc_image_read(path, &a), 0);
#if REAL_CROP
    for (size_t y = 0; y < REAL_CROP; y++)
        memmove(a.data + y * REAL_CROP, a.data + y * a.width, REAL_CROP * sizeof(float));
    a.width = a.height = REAL_CROP;
#endif
    assert_int_equal(uhpc_image_alloc(&b, a.width, a.height, 16), 0);
    for (size_t i = 0; i < a.width * a.height; i++)
        b.data[i] = a.data[i] * 257;
    uhpc_segment_params p;
    uhpc_segment_defaults(&p);
    uhpc_segment_result r8, r16;
    assert_int_equal(uhpc_segment(&a, &p, &r8), 0);
    assert_int_equal(uhpc_segment(&b, &p, &r16), 0);
    fprintf(stderr, "SampleA: x = %.4f in 8 bit, %.4f in 16 bit (sigma %g / %g)\n",
            r8.clinker_ratio, r16.clinker_ratio, r8.sigma, r16.sigma);
    assert_true(fabs(r8.clinker_ratio - r16.clinker_ratio) < 0.005);
    uhpc_segment_result_free(&r8);
    uhpc_segment_result_free(&r16);
    uhpc_image_free(&a);
    uhpc_image_free(&b);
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
        cmocka_unit_test(test_real_bse),       cmocka_unit_test(test_defaults_follow_image),
        cmocka_unit_test(test_mask),           cmocka_unit_test(test_phase_sanity_real),
        cmocka_unit_test(test_real_16bit),     cmocka_unit_test(test_errors)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
