/* uhpc stitch end to end: a 3 x 4 grid of 512 px tiles (20 % overlap) cut from a smoothed synthetic
 * BSE image at known sub-pixel positions with up to 30 px jitter, written as TIFF files in
 * serpentine order; one tile featureless, one overlap corrupted with correctly textured but shifted
 * content (a wrong link that correlates well). Checks: positions within 0.5 px RMS of the truth,
 * the featureless tile placed from the layout and reported, the wrong link dropped, the mosaic
 * equal to the source in the interior (noise-free: to interpolation accuracy; noisy: within the
 * noise), serpentine and row-by-row files giving the identical mosaic, TileConfiguration input,
 * the TIFF output (classic in strips by default, tiled BigTIFF on request, pixel size, equal to
 * the in-memory mosaic), the crop, and the
 * real BSE image SampleA cut into tiles (skipped when ../shared is absent). */
#include "stitch_tu.h"
#include "test_util.h"

#include <stdio.h>
#include <sys/stat.h>
#include <tiffio.h>
#include <unistd.h>

#define ROWS 3
#define COLS 4
#define NT (ROWS * COLS)
#define TS 512
#define BLANK 7   /* tile (1, 3) in row-major order */
#define CORRUPT 6 /* tile (1, 2): its overlap with tile (1, 1) is shifted content */

static uhpc_image src;
static double tx[NT], ty[NT]; /* true positions (row-major) in source pixels */
static char dir_full[512], dir_clean[512], dir_clean_rows[512], dir_noisy[512];

static void write_set(const char *dir, uhpc_stitch_order order, double noise, double offsets,
                      int defects, uint64_t seed)
{
    mkdir(dir, 0755);
    uhpc_stitch_layout l;
    uhpc_stitch_layout_defaults(&l);
    l.rows = ROWS;
    l.cols = COLS;
    l.order = order;
    tu_rng rng = {seed};
    for (int k = 0; k < NT; k++) {
        int r, c;
        uhpc_stitch_grid_cell(&l, k, &r, &c);
        int i = r * COLS + c;
        uhpc_image t;
        tu_cut(&src, tx[i], ty[i], TS, TS, noise, offsets * (2 * tu_uniform(&rng) - 1), &rng, &t);
        if (defects && i == BLANK)
            for (size_t q = 0; q < (size_t)TS * TS; q++)
                t.data[q] = (float)floor(140 + noise * tu_gauss(&rng) + 0.5);
        if (defects && i == CORRUPT) {
            /* the strip tile (1, 1) overlaps shows the source shifted by (13, -9) px */
            size_t w = (size_t)ceil(TS - (tx[CORRUPT] - tx[CORRUPT - 1])) + 2;
            for (size_t y = 0; y < TS; y++)
                for (size_t x = 0; x < w; x++) {
                    double v = tu_sample(&src, tx[i] + (double)x + 13, ty[i] + (double)y - 9) +
                               noise * tu_gauss(&rng);
                    v = floor(v + 0.5);
                    t.data[y * TS + x] = (float)(v < 0 ? 0 : v > 255 ? 255 : v);
                }
        }
        char path[1024];
        /* row-major names would sort like the cells; acquisition-order names test the layout */
        snprintf(path, sizeof path, "%s/tile_%d.tif", dir, k + 1);
        assert_int_equal(uhpc_image_write_tiff(path, &t), 0);
        uhpc_image_free(&t);
    }
}

static int setup(void **state)
{
    (void)state;
    if (tu_source(1820, 1400, 21, &src))
        return -1;
    tu_rng rng = {77};
    for (int i = 0; i < NT; i++) {
        int r = i / COLS, c = i % COLS;
        tx[i] = 40 + c * 0.8 * TS + 30 * (2 * tu_uniform(&rng) - 1);
        ty[i] = 35 + r * 0.8 * TS + 30 * (2 * tu_uniform(&rng) - 1);
    }
    tu_path(dir_full, sizeof dir_full, "stitch_full");
    tu_path(dir_clean, sizeof dir_clean, "stitch_clean");
    tu_path(dir_clean_rows, sizeof dir_clean_rows, "stitch_clean_rows");
    tu_path(dir_noisy, sizeof dir_noisy, "stitch_noisy");
    write_set(dir_full, UHPC_STITCH_SNAKE_ROWS, 6, 15, 1, 1);
    write_set(dir_clean, UHPC_STITCH_SNAKE_ROWS, 0, 0, 0, 2);
    write_set(dir_clean_rows, UHPC_STITCH_ROW_BY_ROW, 0, 0, 0, 2);
    write_set(dir_noisy, UHPC_STITCH_SNAKE_ROWS, 6, 0, 0, 3);
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    uhpc_image_free(&src);
    return 0;
}

static void load(const char *dir, uhpc_stitch_order order, uhpc_tileset *ts)
{
    uhpc_stitch_layout l;
    uhpc_stitch_layout_defaults(&l);
    l.rows = ROWS;
    l.cols = COLS;
    l.order = order;
    int rc = uhpc_tileset_from_dir(ts, &l, dir, NULL, 1);
    if (rc)
        fprintf(stderr, "%s\n", uhpc_error_message());
    assert_int_equal(rc, 0);
    assert_int_equal(ts->n, NT);
}

/* RMS distance to the truth after removing the common translation c (source = mosaic + c). */
static double rms_error(const uhpc_stitch_result *r, const int *skip, double *cx, double *cy)
{
    double ox = 0, oy = 0, s = 0;
    int m = 0;
    for (int i = 0; i < NT; i++)
        if (!skip || !skip[i])
            ox += tx[i] - r->x[i], oy += ty[i] - r->y[i], m++;
    ox /= m, oy /= m;
    for (int i = 0; i < NT; i++)
        if (!skip || !skip[i]) {
            double dx = tx[i] - r->x[i] - ox, dy = ty[i] - r->y[i] - oy;
            s += dx * dx + dy * dy;
        }
    if (cx)
        *cx = ox, *cy = oy;
    return sqrt(s / m);
}

static const uhpc_stitch_link *find_link(const uhpc_stitch_result *r, size_t a, size_t b)
{
    for (size_t l = 0; l < r->nlinks; l++)
        if (r->link[l].a == a && r->link[l].b == b)
            return &r->link[l];
    return NULL;
}

static void test_grid_defects(void **state)
{
    (void)state;
    uhpc_tileset ts;
    load(dir_full, UHPC_STITCH_SNAKE_ROWS, &ts);
    /* canonical order is row-major by cell whatever the acquisition order */
    for (int i = 0; i < NT; i++) {
        assert_int_equal(ts.tile[i].row, i / COLS);
        assert_int_equal(ts.tile[i].col, i % COLS);
    }
    uhpc_stitch_params p;
    uhpc_stitch_defaults(&p);
    uhpc_stitch_result r;
    memset(&r, 0, sizeof r);
    assert_int_equal(uhpc_stitch_register(&ts, &p, &r), 0);
    assert_int_equal(r.nlinks, 17); /* 3 x 3 horizontal + 2 x 4 vertical neighbours */
    assert_int_equal(uhpc_stitch_place(&ts, &p, &r), 0);
    for (size_t l = 0; getenv("TU_DEBUG") && l < r.nlinks; l++)
        fprintf(stderr, "link %zu-%zu r %.3f status %d residual %.3f dropped %.3f\n", r.link[l].a,
                r.link[l].b, r.link[l].r, r.link[l].status, r.link[l].residual,
                r.link[l].residual_dropped);
    /* the featureless tile's four links are rejected, it is placed from the layout */
    size_t rejected = 0;
    for (size_t l = 0; l < r.nlinks; l++) {
        int blank = r.link[l].a == BLANK || r.link[l].b == BLANK;
        if (blank) {
            assert_int_equal(r.link[l].status, UHPC_LINK_REJECTED);
            assert_true(r.link[l].r < 0.3);
        }
        rejected += r.link[l].status == UHPC_LINK_REJECTED;
    }
    assert_int_equal(rejected, 3); /* (1, 3) has three neighbours */
    assert_int_equal(r.nrejected, 3);
    for (int i = 0; i < NT; i++)
        assert_int_equal(r.placed_by_layout[i], i == BLANK);
    /* the wrong link correlates well but is dropped by the global optimisation */
    const uhpc_stitch_link *bad = find_link(&r, CORRUPT - 1, CORRUPT);
    assert_non_null(bad);
    assert_true(bad->r > 0.5);
    assert_int_equal(bad->status, UHPC_LINK_DROPPED);
    assert_int_equal(r.ndropped, 1);
    int skip[NT] = {0};
    skip[BLANK] = 1;
    double rms = rms_error(&r, skip, NULL, NULL);
    fprintf(stderr,
            "grid with defects: position rms %.3f px (12 tiles less the blank one), "
            "residual mean %.3f max %.3f px\n",
            rms, r.residual_mean, r.residual_max);
    assert_true(rms < 0.5);
    assert_true(rms < 0.15); /* reached: see docs/stitch.md */
    /* the blank tile lies within the jitter of where the truth puts it */
    double cx, cy;
    rms_error(&r, skip, &cx, &cy);
    assert_true(hypot(r.x[BLANK] + cx - tx[BLANK], r.y[BLANK] + cy - ty[BLANK]) < 2 * 30 * M_SQRT2);
    char *js = uhpc_stitch_json(&ts, &p, &r);
    assert_non_null(js);
    assert_non_null(strstr(js, "\"dropped_links\""));
    assert_non_null(strstr(js, "\"placed_by_layout\": true"));
    free(js);
    uhpc_stitch_result_free(&r);
    uhpc_tileset_free(&ts);
}

/* mosaic minus the source sampled at the same place, over the interior (70 px from the mosaic
 * edges: with +-30 px jitter the bounding box is not covered everywhere near its edges); returns
 * rms, *bias the mean difference */
static double mosaic_vs_source(const uhpc_image *m, const uhpc_stitch_result *r, double *bias)
{
    double cx, cy;
    rms_error(r, NULL, &cx, &cy);
    double s = 0, s2 = 0;
    size_t n = 0;
    for (size_t y = 70; y + 70 < m->height; y += 2)
        for (size_t x = 70; x + 70 < m->width; x += 2) {
            double sx = (double)x + cx, sy = (double)y + cy;
            if (sx < 4 || sy < 4 || sx > (double)src.width - 5 || sy > (double)src.height - 5)
                continue;
            double d = m->data[y * m->width + x] - tu_sample(&src, sx, sy);
            s += d, s2 += d * d, n++;
        }
    *bias = s / (double)n;
    if (getenv("TU_DEBUG"))
        for (size_t by = 0; by + 128 <= m->height; by += 128) {
            for (size_t bx = 0; bx + 128 <= m->width; bx += 128) {
                double e = 0;
                for (size_t y = by; y < by + 128; y++)
                    for (size_t x = bx; x < bx + 128; x++) {
                        double d = m->data[y * m->width + x] -
                                   tu_sample(&src, (double)x + cx, (double)y + cy);
                        e += d * d;
                    }
                fprintf(stderr, "%5.1f", sqrt(e / 16384));
            }
            fprintf(stderr, "\n");
        }
    return sqrt(s2 / (double)n);
}

static void test_mosaic_equals_source(void **state)
{
    (void)state;
    uhpc_stitch_params p;
    uhpc_stitch_defaults(&p);
    const char *dirs[2] = {dir_clean, dir_noisy};
    const double noise[2] = {0, 6};
    for (int k = 0; k < 2; k++) {
        uhpc_tileset ts;
        load(dirs[k], UHPC_STITCH_SNAKE_ROWS, &ts);
        uhpc_stitch_result r;
        uhpc_image m;
        assert_int_equal(uhpc_stitch_mosaic_to_image(&ts, &p, &m, &r), 0);
        assert_int_equal(r.nrejected + r.ndropped, 0);
        double bias, rms = mosaic_vs_source(&m, &r, &bias);
        double prms = rms_error(&r, NULL, NULL, NULL);
        fprintf(stderr,
                "noise %.0f: positions rms %.3f px; mosaic - source rms %.3f, bias %.3f "
                "grey levels\n",
                noise[k], prms, rms, bias);
        assert_true(prms < 0.15);
        assert_true(fabs(bias) < 0.3);
        /* noise-free: interpolation and rounding only; noisy: at most the tiles' noise (blending
         * and bilinear sampling average it down) */
        assert_true(rms < (noise[k] > 0 ? noise[k] : 1.0));
        assert_int_equal(m.width, r.width);
        assert_true(fabs((double)m.width - (3 * 0.8 * TS + TS)) < 40);
        uhpc_image_free(&m);
        uhpc_stitch_result_free(&r);
        uhpc_tileset_free(&ts);
    }
}

static void test_serpentine_equals_row_by_row(void **state)
{
    (void)state;
    uhpc_stitch_params p;
    uhpc_stitch_defaults(&p);
    uhpc_tileset a, b;
    load(dir_clean, UHPC_STITCH_SNAKE_ROWS, &a);
    load(dir_clean_rows, UHPC_STITCH_ROW_BY_ROW, &b);
    /* the files differ: the second serpentine row is reversed */
    assert_string_not_equal(a.tile[COLS].path, b.tile[COLS].path);
    uhpc_stitch_result ra, rb;
    uhpc_image ma, mb;
    assert_int_equal(uhpc_stitch_mosaic_to_image(&a, &p, &ma, &ra), 0);
    assert_int_equal(uhpc_stitch_mosaic_to_image(&b, &p, &mb, &rb), 0);
    assert_int_equal(ma.width, mb.width);
    assert_int_equal(ma.height, mb.height);
    assert_memory_equal(ma.data, mb.data, ma.width * ma.height * sizeof(float));
    for (int i = 0; i < NT; i++)
        assert_true(ra.x[i] == rb.x[i] && ra.y[i] == rb.y[i]);
    /* a wrong order on the same files scrambles the grid: refused as a wrong layout */
    uhpc_tileset c;
    uhpc_stitch_layout l;
    uhpc_stitch_layout_defaults(&l);
    l.rows = ROWS;
    l.cols = COLS;
    l.order = UHPC_STITCH_COLUMN_BY_COLUMN;
    assert_int_equal(uhpc_tileset_from_dir(&c, &l, dir_clean, NULL, 1), 0);
    uhpc_stitch_result rc;
    uhpc_image mc;
    uhpc_error_clear();
    assert_int_equal(uhpc_stitch_mosaic_to_image(&c, &p, &mc, &rc), -1);
    assert_int_equal(uhpc_error_code(), UHPC_EINVAL);
    assert_non_null(strstr(uhpc_error_message(), "layout is probably wrong"));
    uhpc_image_free(&ma);
    uhpc_image_free(&mb);
    uhpc_stitch_result_free(&ra);
    uhpc_stitch_result_free(&rb);
    uhpc_tileset_free(&a);
    uhpc_tileset_free(&b);
    uhpc_tileset_free(&c);
}

static void test_tile_configuration(void **state)
{
    (void)state;
    uhpc_tileset g;
    load(dir_clean, UHPC_STITCH_SNAKE_ROWS, &g);
    char cfg[1024];
    snprintf(cfg, sizeof cfg, "%s/TileConfiguration.txt", dir_clean);
    FILE *f = fopen(cfg, "w");
    assert_non_null(f);
    fprintf(f, "# Define the number of dimensions we are working on\ndim = 2\n\n"
               "# Define the image coordinates\n");
    for (int i = 0; i < NT; i++) {
        const char *base = strrchr(g.tile[i].path, '/') + 1;
        fprintf(f, "%s; ; (%.1f, %.1f)\n", base, g.tile[i].x0, g.tile[i].y0);
    }
    fclose(f);
    uhpc_tileset c;
    assert_int_equal(uhpc_tileset_from_config(&c, cfg), 0);
    assert_int_equal(c.n, NT);
    assert_int_equal(c.tile[0].row, -1);
    uhpc_stitch_params p;
    uhpc_stitch_defaults(&p);
    uhpc_stitch_result rg, rc;
    uhpc_image mg, mc;
    assert_int_equal(uhpc_stitch_mosaic_to_image(&g, &p, &mg, &rg), 0);
    assert_int_equal(uhpc_stitch_mosaic_to_image(&c, &p, &mc, &rc), 0);
    assert_int_equal(rc.nlinks, rg.nlinks);
    for (int i = 0; i < NT; i++)
        assert_true(fabs(rg.x[i] - rc.x[i]) < 1e-6 && fabs(rg.y[i] - rc.y[i]) < 1e-6);
    uhpc_image_free(&mg);
    uhpc_image_free(&mc);
    uhpc_stitch_result_free(&rg);
    uhpc_stitch_result_free(&rc);
    uhpc_tileset_free(&g);
    uhpc_tileset_free(&c);
    unlink(cfg);
}

static void test_tiff_output_and_crop(void **state)
{
    (void)state;
    uhpc_tileset ts;
    load(dir_noisy, UHPC_STITCH_SNAKE_ROWS, &ts);
    uhpc_stitch_params p;
    uhpc_stitch_defaults(&p);
    p.pixel_size_um = 0.7;
    p.tiff_tile = 64; /* many bands: the banded path is what is tested */
    uhpc_stitch_result r;
    uhpc_image m;
    assert_int_equal(uhpc_stitch_mosaic_to_image(&ts, &p, &m, &r), 0);
    char path[1024];
    tu_path(path, sizeof path, "stitch_mosaic.tif");
    assert_int_equal(uhpc_stitch_fuse_tiff(path, &ts, &p, &r), 0);
    /* fusion held a band and the tiles crossing it, far less than the mosaic */
    size_t mosaic_bytes = r.width * r.height * sizeof(float);
    fprintf(stderr, "fusion working set %.1f MiB for a %.1f MiB float mosaic\n",
            r.peak_bytes[UHPC_STITCH_T_FUSE] / 1048576.0, mosaic_bytes / 1048576.0);
    assert_true(r.peak_bytes[UHPC_STITCH_T_FUSE] < mosaic_bytes);
    uhpc_image back;
    assert_int_equal(uhpc_image_read(path, &back), 0);
    assert_int_equal(back.width, m.width);
    assert_int_equal(back.height, m.height);
    assert_int_equal(back.bits, 8);
    assert_true(fabs(back.pixel_size_um - 0.7) < 1e-4);
    assert_memory_equal(back.data, m.data, m.width * m.height * sizeof(float));
    /* the default mosaic is what plain ImageJ opens: classic TIFF (no BigTIFF) in strips */
    TIFF *t = TIFFOpen(path, "r");
    assert_non_null(t);
    assert_false(TIFFIsTiled(t));
    assert_false(TIFFIsBigTIFF(t));
    uint32_t rps = 0;
    assert_true(TIFFGetField(t, TIFFTAG_ROWSPERSTRIP, &rps));
    assert_true(rps > 0 && rps < r.height);
    TIFFClose(t);
    uhpc_image_free(&back);
    /* --bigtiff: tiled BigTIFF, the same pixels */
    uhpc_stitch_params pb = p;
    pb.bigtiff = 1;
    tu_path(path, sizeof path, "stitch_mosaic_big.tif");
    assert_int_equal(uhpc_stitch_fuse_tiff(path, &ts, &pb, &r), 0);
    assert_int_equal(uhpc_image_read(path, &back), 0);
    assert_memory_equal(back.data, m.data, m.width * m.height * sizeof(float));
    t = TIFFOpen(path, "r");
    assert_non_null(t);
    assert_true(TIFFIsTiled(t));
    assert_true(TIFFIsBigTIFF(t));
    TIFFClose(t);
    uhpc_image_free(&back);
    /* crop: exactly the same pixels as the sub-rectangle of the uncropped mosaic */
    uhpc_stitch_params pc = p;
    pc.crop[0] = 100, pc.crop[1] = 50, pc.crop[2] = 800, pc.crop[3] = 600;
    uhpc_stitch_result rc;
    uhpc_image mc;
    assert_int_equal(uhpc_stitch_mosaic_to_image(&ts, &pc, &mc, &rc), 0);
    assert_int_equal(mc.width, 800);
    assert_int_equal(mc.height, 600);
    for (size_t y = 0; y < 600; y++)
        assert_memory_equal(mc.data + y * 800, m.data + (y + 50) * m.width + 100,
                            800 * sizeof(float));
    assert_true(fabs(rc.x[0] - (r.x[0] - 100)) < 1e-9);
    /* a crop outside the mosaic is refused */
    pc.crop[2] = (long)r.width;
    uhpc_stitch_result rbad;
    uhpc_image mbad;
    uhpc_error_clear();
    assert_int_equal(uhpc_stitch_mosaic_to_image(&ts, &pc, &mbad, &rbad), -1);
    assert_int_equal(uhpc_error_code(), UHPC_ERANGE);
    uhpc_image_free(&mc);
    uhpc_stitch_result_free(&rc);
    uhpc_image_free(&m);
    uhpc_stitch_result_free(&r);
    uhpc_tileset_free(&ts);
    unlink(path);
}

/* 16-bit tiles (the 8-bit clean set x 257): same positions (NCC is scale invariant), mosaic
 * x 257 within the 8-bit rounding, 16-bit TIFF output */
static void test_16bit(void **state)
{
    (void)state;
    uhpc_tileset t8;
    load(dir_clean, UHPC_STITCH_SNAKE_ROWS, &t8);
    char dir16[512];
    tu_path(dir16, sizeof dir16, "stitch_clean16");
    mkdir(dir16, 0755);
    for (int i = 0; i < NT; i++) {
        uhpc_image a;
        assert_int_equal(uhpc_image_read(t8.tile[i].path, &a), 0);
        for (size_t q = 0; q < a.width * a.height; q++)
            a.data[q] *= 257;
        a.bits = 16;
        char p16[1024];
        snprintf(p16, sizeof p16, "%s/%s", dir16, strrchr(t8.tile[i].path, '/') + 1);
        assert_int_equal(uhpc_image_write_tiff(p16, &a), 0);
        uhpc_image_free(&a);
    }
    uhpc_tileset t16;
    load(dir16, UHPC_STITCH_SNAKE_ROWS, &t16);
    assert_int_equal(t16.bits, 16);
    uhpc_stitch_params p;
    uhpc_stitch_defaults(&p);
    uhpc_stitch_result r8, r16;
    uhpc_image m8, m16;
    assert_int_equal(uhpc_stitch_mosaic_to_image(&t8, &p, &m8, &r8), 0);
    assert_int_equal(uhpc_stitch_mosaic_to_image(&t16, &p, &m16, &r16), 0);
    assert_int_equal(m16.bits, 16);
    for (int i = 0; i < NT; i++)
        assert_true(fabs(r8.x[i] - r16.x[i]) < 1e-6 && fabs(r8.y[i] - r16.y[i]) < 1e-6);
    double mx = 0;
    for (size_t q = 0; q < m8.width * m8.height; q++)
        mx = fmax(mx, fabs(m16.data[q] - 257.0 * m8.data[q]));
    assert_true(mx <= 0.5 * 257 + 0.5);
    char path[1024];
    tu_path(path, sizeof path, "stitch_mosaic16.tif");
    assert_int_equal(uhpc_stitch_fuse_tiff(path, &t16, &p, &r16), 0);
    uhpc_image back;
    assert_int_equal(uhpc_image_read(path, &back), 0);
    assert_int_equal(back.bits, 16);
    assert_memory_equal(back.data, m16.data, m16.width * m16.height * sizeof(float));
    unlink(path);
    uhpc_image_free(&back);
    uhpc_image_free(&m8);
    uhpc_image_free(&m16);
    uhpc_stitch_result_free(&r8);
    uhpc_stitch_result_free(&r16);
    uhpc_tileset_free(&t8);
    uhpc_tileset_free(&t16);
}

/* the real BSE micrograph (800 x 800) cut into 3 x 3 tiles of 320 px, 30 % overlap */
static void test_real_bse(void **state)
{
    (void)state;
    char path[1024];
    if (!tu_shared(path, sizeof path, "data/bse-cem3dmg/SampleA.bmp")) {
        skip();
        return;
    }
    uhpc_image real;
    assert_int_equal(uhpc_image_read(path, &real), 0);
    const size_t T = 320;
    const double step = 0.7 * T;
    char dir[512];
    tu_path(dir, sizeof dir, "stitch_real");
    mkdir(dir, 0755);
    double rx[9], ry[9];
    tu_rng rng = {5};
    for (int i = 0; i < 9; i++) {
        rx[i] = 16 + (i % 3) * step + 15 * (2 * tu_uniform(&rng) - 1);
        ry[i] = 16 + (i / 3) * step + 15 * (2 * tu_uniform(&rng) - 1);
        uhpc_image t;
        tu_cut(&real, rx[i], ry[i], T, T, 4, 0, &rng, &t);
        char tp[1024];
        snprintf(tp, sizeof tp, "%s/real_%02d.tif", dir, i + 1);
        assert_int_equal(uhpc_image_write_tiff(tp, &t), 0);
        uhpc_image_free(&t);
    }
    uhpc_stitch_layout l;
    uhpc_stitch_layout_defaults(&l);
    l.rows = l.cols = 3;
    l.order = UHPC_STITCH_ROW_BY_ROW;
    l.overlap_x = l.overlap_y = 0.3;
    uhpc_tileset ts;
    assert_int_equal(uhpc_tileset_from_dir(&ts, &l, dir, "real_{ii}.tif", 1), 0);
    uhpc_stitch_params p;
    uhpc_stitch_defaults(&p);
    uhpc_stitch_result r;
    memset(&r, 0, sizeof r);
    assert_int_equal(uhpc_stitch_register(&ts, &p, &r), 0);
    assert_int_equal(uhpc_stitch_place(&ts, &p, &r), 0);
    double ox = 0, oy = 0, s = 0;
    for (int i = 0; i < 9; i++)
        ox += rx[i] - r.x[i], oy += ry[i] - r.y[i];
    ox /= 9, oy /= 9;
    for (int i = 0; i < 9; i++)
        s += pow(rx[i] - r.x[i] - ox, 2) + pow(ry[i] - r.y[i] - oy, 2);
    double rms = sqrt(s / 9);
    fprintf(stderr,
            "real BSE SampleA, 3 x 3 tiles: position rms %.3f px, %zu of %zu links "
            "rejected, %zu dropped\n",
            rms, r.nrejected, r.nlinks, r.ndropped);
    assert_int_equal(r.nrejected, 0);
    assert_true(rms < 0.5);
    uhpc_stitch_result_free(&r);
    uhpc_tileset_free(&ts);
    uhpc_image_free(&real);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_grid_defects),
        cmocka_unit_test(test_mosaic_equals_source),
        cmocka_unit_test(test_serpentine_equals_row_by_row),
        cmocka_unit_test(test_tile_configuration),
        cmocka_unit_test(test_tiff_output_and_crop),
        cmocka_unit_test(test_16bit),
        cmocka_unit_test(test_real_bse),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
