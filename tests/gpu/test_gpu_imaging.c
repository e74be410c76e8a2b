/* GPU imaging: CUDA NLM (both weight modes) and cuFFT band-pass equal the CPU results
 * within one grey level on every pixel (8-bit) on random images, a synthetic BSE image and the
 * real BSE images of ../shared/data/bse-cem3dmg; banded processing (small GPU memory budget)
 * equals the single-band result exactly. GPU quantize and GPU connected components equal the CPU
 * exactly (every grey level, every particle record, the component map), and the device-resident
 * pipeline equals the CPU pipeline exactly when NLM and band-pass are off (the same float input),
 * and within the NLM/band-pass tolerance when on. 16-bit images have the same tolerance, one grey
 * level of 65535 (the float sums' relative error, ~1e-6 of the range, is a few hundredths of a
 * 16-bit level, so only rounding at a level boundary differs). Skipped (77) without a CUDA
 * device. */
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/imaging.h"

#include <math.h>
#include <stdlib.h>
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
    p.sigma = img->bits == 16 ? 20.0 * 257 : 20; /* the same noise in 16-bit units */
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
    printf("nlm %-5s %-22s %zux%zu %2d-bit: max |cpu - gpu| %.3g (float), %.0f grey levels; gpu "
           "%.3f s\n",
           mode == UHPC_NLM_FIJI ? "fiji" : "ipol", what, img->width, img->height, img->bits, mf, d,
           t1 - t0);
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
    int bits = img->bits == 16 ? 16 : 8;
    assert_int_equal(uhpc_quantize(&c, qc, bits, 1, 1.0, &lo, &hi), 0);
    assert_int_equal(uhpc_quantize(&g, qg, bits, 1, 1.0, &lo, &hi), 0);
    int md = 0;
    double mf = 0;
    for (size_t i = 0; i < n; i++) {
        int d = abs((int)qc[i] - (int)qg[i]);
        md = d > md ? d : md;
        mf = fmax(mf, fabs(c.data[i] - g.data[i]));
    }
    printf("bandpass %-22s %zux%zu %2d-bit: max |cpu - gpu| %.3g (float), %d grey levels after "
           "autoscale\n",
           what, img->width, img->height, bits, mf, md);
    assert_true(md <= 1);
    free(qc);
    free(qg);
    uhpc_image_free(&c);
    uhpc_image_free(&g);
}

/* uniform random grey levels 0 .. levels - 1 (a 64-bit LCG, so every run sees the same image) */
static void fill_random(uhpc_image *img, uint64_t *s, unsigned levels)
{
    for (size_t i = 0; i < img->width * img->height; i++) {
        *s = *s * 6364136223846793005ULL + 1442695040888963407ULL;
        img->data[i] = (float)((*s >> 33) % levels);
    }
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
    fill_random(&r, &s, 256);
    check_nlm(&r, UHPC_NLM_FIJI, "random");
    check_nlm(&r, UHPC_NLM_IPOL, "random");
    check_bandpass(&r, "random");
    uhpc_image_free(&r);
    /* random 16-bit image */
    assert_int_equal(uhpc_image_alloc(&r, 263, 181, 16), 0);
    fill_random(&r, &s, 65536);
    check_nlm(&r, UHPC_NLM_FIJI, "random");
    check_nlm(&r, UHPC_NLM_IPOL, "random");
    check_bandpass(&r, "random");
    uhpc_image_free(&r);
    /* a band-pass FFT beyond the GPU memory budget runs on the CPU (a global FFT cannot be split
     * into tiles with identical results): with a 1-byte budget and an FFT size not planned yet,
     * --device gpu must give the CPU's pixels exactly */
    {
        uhpc_image q, c, g;
        assert_int_equal(uhpc_image_alloc(&q, 97, 61, 8), 0);
        fill_random(&q, &s, 256);
        uhpc_bandpass_params bp;
        uhpc_bandpass_defaults(&bp);
        bp.device = UHPC_DEVICE_CPU;
        assert_int_equal(uhpc_bandpass(&q, &c, &bp), 0);
        setenv("UHPC_GPU_MEM_BUDGET", "1", 1);
        bp.device = UHPC_DEVICE_GPU;
        assert_int_equal(uhpc_bandpass(&q, &g, &bp), 0);
        unsetenv("UHPC_GPU_MEM_BUDGET");
        assert_memory_equal(c.data, g.data, sizeof(float) * q.width * q.height);
        printf("bandpass beyond the GPU budget 97x61: CPU fallback, identical\n");
        uhpc_image_free(&q);
        uhpc_image_free(&c);
        uhpc_image_free(&g);
    }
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

static uint64_t rng(uint64_t *s)
{
    *s = *s * 6364136223846793005ULL + 1442695040888963407ULL;
    return *s >> 33;
}

/* every record and the map of the GPU components equal the CPU's */
static void check_particles(const uint8_t *lab, size_t W, size_t H, const char *what)
{
    uhpc_particle_set c, g;
    assert_int_equal(uhpc_particles_find(lab, W, H, &c, 1), 0);
    double t0 = uhpc_now();
    assert_int_equal(uhpc_particles_find_gpu(lab, W, H, &g, 1), 0);
    double t1 = uhpc_now();
    printf("particles %-22s %zux%zu: %zu components cpu, %zu gpu; gpu %.3f s\n", what, W, H, c.n,
           g.n, t1 - t0);
    assert_int_equal(c.n, g.n);
    for (size_t k = 0; k < c.n; k++) {
        const uhpc_particle *a = c.p + k, *b = g.p + k;
        if (a->phase != b->phase || a->area != b->area || a->cx != b->cx || a->cy != b->cy ||
            a->x0 != b->x0 || a->y0 != b->y0 || a->x1 != b->x1 || a->y1 != b->y1)
            fail_msg("%s: particle %zu differs: cpu phase %u area %llu c (%.17g, %.17g) box "
                     "%u,%u-%u,%u; gpu phase %u area %llu c (%.17g, %.17g) box %u,%u-%u,%u",
                     what, k, a->phase, (unsigned long long)a->area, a->cx, a->cy, a->x0, a->y0,
                     a->x1, a->y1, b->phase, (unsigned long long)b->area, b->cx, b->cy, b->x0,
                     b->y0, b->x1, b->y1);
    }
    assert_memory_equal(c.map, g.map, sizeof(uint32_t) * W * H);
    uhpc_particles_free(&c);
    uhpc_particles_free(&g);
}

static void test_gpu_particles(void **st)
{
    (void)st;
    if (!uhpc_imaging_gpu_available())
        skip();
    uint64_t s = 777;
    /* i.i.d. random labels: many tiny components touching along edges and diagonals */
    const size_t dims[][2] = {{257, 193}, {1, 500}, {500, 1}, {2, 2}, {1031, 517}};
    for (int q = 0; q < 5; q++) {
        size_t W = dims[q][0], H = dims[q][1];
        uint8_t *lab = malloc(W * H);
        for (int levels = 2; levels <= 4; levels += 2) {
            for (size_t i = 0; i < W * H; i++)
                lab[i] = (uint8_t)(rng(&s) % (uint64_t)levels);
            check_particles(lab, W, H, levels == 2 ? "random 2 labels" : "random 4 labels");
        }
        free(lab);
    }
    /* diagonal stripes, checkerboard and spirals-like runs: long chains only 8-connected */
    {
        size_t W = 300, H = 211;
        uint8_t *lab = malloc(W * H);
        for (size_t y = 0; y < H; y++)
            for (size_t x = 0; x < W; x++)
                lab[y * W + x] = (uint8_t)((x + y) % 2);
        check_particles(lab, W, H, "checkerboard");
        for (size_t y = 0; y < H; y++)
            for (size_t x = 0; x < W; x++)
                lab[y * W + x] = (uint8_t)(((x + 3 * y) / 2) % 3 == 0 ? 3 : (x * y) % 7 == 0);
        check_particles(lab, W, H, "diagonal stripes");
        /* blobs: random discs on matrix, touching each other */
        memset(lab, UHPC_SEG_MATRIX, W * H);
        for (int k = 0; k < 150; k++) {
            long cx = (long)(rng(&s) % W), cy = (long)(rng(&s) % H), r = 1 + (long)(rng(&s) % 9);
            uint8_t v = (uint8_t)(rng(&s) % 4);
            for (long y = cy - r; y <= cy + r; y++)
                for (long x = cx - r; x <= cx + r; x++)
                    if (x >= 0 && y >= 0 && x < (long)W && y < (long)H &&
                        (x - cx) * (x - cx) + (y - cy) * (y - cy) <= r * r)
                        lab[y * W + x] = v;
        }
        check_particles(lab, W, H, "discs");
        free(lab);
    }
    /* the phases of a segmented synthetic image */
    {
        uhpc_synthetic_params sp;
        uhpc_synthetic_defaults(&sp);
        sp.width = 1200;
        sp.height = 900;
        uhpc_image img;
        double fr[UHPC_SEG_NPHASES];
        uint8_t *truth = malloc(sp.width * sp.height);
        assert_int_equal(uhpc_image_synthetic(&sp, &img, truth, fr), 0);
        check_particles(truth, sp.width, sp.height, "synthetic truth");
        uhpc_segment_params p;
        uhpc_segment_defaults(&p);
        p.nlm.device = p.bandpass.device = UHPC_DEVICE_CPU;
        p.bandpass.filter_large = 300;
        uhpc_segment_result r;
        p.min_particle_px = 0; /* keep every particle: the labels are the raw phases */
        assert_int_equal(uhpc_segment(&img, &p, &r), 0);
        check_particles(r.labels, sp.width, sp.height, "synthetic segmented");
        uhpc_segment_result_free(&r);
        uhpc_image_free(&img);
        free(truth);
    }
}

static void check_quantize(const uhpc_image *img, int bits, int autoscale, double sat,
                           const char *what)
{
    size_t n = img->width * img->height;
    uint16_t *qc = malloc(2 * n), *qg = malloc(2 * n);
    double lc = -1, hc = -1, lg = -2, hg = -2;
    assert_int_equal(uhpc_quantize(img, qc, bits, autoscale, sat, &lc, &hc), 0);
    assert_int_equal(uhpc_quantize_gpu(img, qg, bits, autoscale, sat, &lg, &hg), 0);
    size_t diff = 0;
    for (size_t i = 0; i < n; i++)
        diff += qc[i] != qg[i];
    printf("quantize %-22s %zux%zu %d-bit autoscale %d sat %g: range cpu [%.9g, %.9g] gpu "
           "[%.9g, %.9g], %zu pixels differ\n",
           what, img->width, img->height, bits, autoscale, sat, lc, hc, lg, hg, diff);
    assert_true(lc == lg && hc == hg);
    assert_int_equal(diff, 0);
    free(qc);
    free(qg);
}

static void test_gpu_quantize(void **st)
{
    (void)st;
    if (!uhpc_imaging_gpu_available())
        skip();
    uint64_t s = 99;
    const size_t dims[][2] = {{400, 300}, {200, 100}}; /* histogram path, exact-sort path */
    for (int q = 0; q < 2; q++) {
        uhpc_image img;
        assert_int_equal(uhpc_image_alloc(&img, dims[q][0], dims[q][1], 8), 0);
        /* band-passed-like values: real numbers around the mean, with heavy tails */
        for (size_t i = 0; i < img.width * img.height; i++) {
            double u = (double)(rng(&s) % 1000000) / 1e6;
            img.data[i] = (float)(120.0 + 60.0 * tan(3.0 * (u - 0.5)) / tan(1.5) +
                                  (double)(rng(&s) % 1000) * 1e-3);
        }
        check_quantize(&img, 8, 1, 1.0, "random");
        check_quantize(&img, 16, 1, 1.0, "random");
        check_quantize(&img, 8, 1, 0.0, "random");
        check_quantize(&img, 8, 0, 1.0, "random");
        check_quantize(&img, 8, 1, 7.5, "random");
        uhpc_image_free(&img);
    }
    /* the band-passed synthetic image */
    uhpc_synthetic_params sp;
    uhpc_synthetic_defaults(&sp);
    sp.width = 640;
    sp.height = 480;
    uhpc_image img, bp;
    double fr[UHPC_SEG_NPHASES];
    assert_int_equal(uhpc_image_synthetic(&sp, &img, NULL, fr), 0);
    uhpc_bandpass_params bpp;
    uhpc_bandpass_defaults(&bpp);
    bpp.device = UHPC_DEVICE_CPU;
    assert_int_equal(uhpc_bandpass(&img, &bp, &bpp), 0);
    check_quantize(&bp, 8, 1, 1.0, "synthetic band-passed");
    uhpc_image_free(&bp);
    uhpc_image_free(&img);
}

static void run_pipeline(const uhpc_image *img, int steps_on, uhpc_device dev,
                         uhpc_segment_result *r)
{
    uhpc_segment_params p;
    uhpc_segment_defaults(&p);
    p.do_nlm = p.do_bandpass = steps_on;
    p.bandpass.filter_large = 300;
    p.nlm.device = p.bandpass.device = dev;
    assert_int_equal(uhpc_segment(img, &p, r), 0);
    assert_int_equal(r->device, dev);
}

static void test_gpu_pipeline(void **st)
{
    (void)st;
    if (!uhpc_imaging_gpu_available())
        skip();
    uhpc_synthetic_params sp;
    uhpc_synthetic_defaults(&sp);
    sp.width = 1024;
    sp.height = 768;
    uhpc_image img;
    double fr[UHPC_SEG_NPHASES];
    assert_int_equal(uhpc_image_synthetic(&sp, &img, NULL, fr), 0);
    const size_t n = sp.width * sp.height;
    for (int on = 0; on <= 1; on++) {
        uhpc_segment_result c, g;
        run_pipeline(&img, on, UHPC_DEVICE_CPU, &c);
        run_pipeline(&img, on, UHPC_DEVICE_GPU, &g);
        size_t dl = 0;
        for (size_t i = 0; i < n; i++)
            dl += c.labels[i] != g.labels[i];
        printf("pipeline nlm+bandpass %s: clinker ratio cpu %.8f gpu %.8f, %zu of %zu labels "
               "differ, particles cpu %zu gpu %zu, dropped px %llu / %llu\n",
               on ? "on " : "off", c.clinker_ratio, g.clinker_ratio, dl, n, c.ps.n, g.ps.n,
               (unsigned long long)c.dropped_px, (unsigned long long)g.dropped_px);
        if (!on) {
            /* identical float input to quantize: everything must be identical */
            assert_int_equal(dl, 0);
            assert_memory_equal(c.grey, g.grey, 2 * n);
            assert_memory_equal(c.hist, g.hist, sizeof(uint64_t) * c.nbins);
            assert_true(c.lo == g.lo && c.hi == g.hi);
            assert_int_equal(c.ps.n, g.ps.n);
            for (size_t k = 0; k < c.ps.n; k++) {
                const uhpc_particle *a = c.ps.p + k, *b = g.ps.p + k;
                assert_true(a->phase == b->phase && a->area == b->area && a->cx == b->cx &&
                            a->cy == b->cy && a->x0 == b->x0 && a->y0 == b->y0 && a->x1 == b->x1 &&
                            a->y1 == b->y1);
            }
            assert_int_equal(c.dropped_px, g.dropped_px);
            for (int k = 0; k < UHPC_SEG_NPHASES; k++) {
                assert_true(c.area_fraction[k] == g.area_fraction[k]);
                assert_int_equal(c.particles[k].count, g.particles[k].count);
                assert_true(c.particles[k].d50 == g.particles[k].d50);
            }
            assert_true(c.clinker_ratio == g.clinker_ratio);
        } else {
            /* NLM / band-pass differ by float rounding: a few pixels move across a threshold */
            assert_true(dl < n / 1000);
            assert_true(fabs(c.clinker_ratio - g.clinker_ratio) < 1e-3);
        }
        uhpc_segment_result_free(&c);
        uhpc_segment_result_free(&g);
    }
    uhpc_image_free(&img);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_gpu_imaging), cmocka_unit_test(test_gpu_quantize),
        cmocka_unit_test(test_gpu_particles), cmocka_unit_test(test_gpu_pipeline)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
