/* Image input: TIFF (striped, tiled, BigTIFF, multi-page, 16-bit, min-is-white, resolution tags),
 * PNG (8/16-bit grey, RGB with equal channels), and the errors for truncated, unreadable,
 * zero-size, float and colour files; the memory budget; JPEG, pages, SEM vendor pixel-size tags,
 * dpi-only resolutions, strips beyond the end of the file and images too small to segment. */
#include "imaging/image_fixtures.h"
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/imaging.h"

#include <math.h>
#include <png.h>
#include <stdlib.h>
#include <string.h>
#include <tiffio.h>
#include <unistd.h>

static float pattern(size_t x, size_t y, int bits)
{
    return (float)(((x * 37 + y * 11) % 251) * (bits == 16 ? 257 : 1) + (bits == 16 ? x % 3 : 0));
}

/* write a TIFF with libtiff directly (the reader is then not checked against its own writer) */
static void write_tiff(const char *path, size_t W, size_t H, int bits, int tiled, int big,
                       int pages, uint16_t photo, uint16_t fmt, int spp)
{
    TIFF *t = TIFFOpen(path, big ? "w8" : "w");
    assert_non_null(t);
    for (int pg = 0; pg < pages; pg++) {
        TIFFSetField(t, TIFFTAG_IMAGEWIDTH, (uint32_t)W);
        TIFFSetField(t, TIFFTAG_IMAGELENGTH, (uint32_t)H);
        TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, (uint16_t)bits);
        TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, (uint16_t)spp);
        TIFFSetField(t, TIFFTAG_PHOTOMETRIC, photo);
        TIFFSetField(t, TIFFTAG_SAMPLEFORMAT, fmt);
        TIFFSetField(t, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
        TIFFSetField(t, TIFFTAG_XRESOLUTION, 25400.0f / 0.7f);
        TIFFSetField(t, TIFFTAG_YRESOLUTION, 25400.0f / 0.7f);
        TIFFSetField(t, TIFFTAG_RESOLUTIONUNIT, RESUNIT_INCH);
        size_t bps = (size_t)bits / 8 * spp;
        if (tiled) {
            TIFFSetField(t, TIFFTAG_TILEWIDTH, 16);
            TIFFSetField(t, TIFFTAG_TILELENGTH, 16);
            unsigned char *buf = calloc(16 * 16, bps);
            for (size_t ty = 0; ty < H; ty += 16)
                for (size_t tx = 0; tx < W; tx += 16) {
                    memset(buf, 0, 16 * 16 * bps);
                    for (size_t y = 0; y < 16 && ty + y < H; y++)
                        for (size_t x = 0; x < 16 && tx + x < W; x++)
                            for (int c = 0; c < spp; c++) {
                                float v = pattern(tx + x, ty + y, bits) + (float)pg;
                                size_t o = (y * 16 + x) * spp + c;
                                if (bits == 8)
                                    buf[o] = (unsigned char)v;
                                else if (bits == 16)
                                    ((uint16_t *)buf)[o] = (uint16_t)v;
                                else
                                    ((float *)buf)[o] = v;
                            }
                    TIFFWriteTile(t, buf, (uint32_t)tx, (uint32_t)ty, 0, 0);
                }
            free(buf);
        } else {
            TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, 5);
            unsigned char *row = calloc(W, bps);
            for (size_t y = 0; y < H; y++) {
                for (size_t x = 0; x < W; x++)
                    for (int c = 0; c < spp; c++) {
                        float v = pattern(x, y, bits) + (float)pg + (spp == 3 && c == 1 && x == 3);
                        size_t o = x * spp + c;
                        if (bits == 8)
                            row[o] = (unsigned char)v;
                        else if (bits == 16)
                            ((uint16_t *)row)[o] = (uint16_t)v;
                        else
                            ((float *)row)[o] = v;
                    }
                TIFFWriteScanline(t, row, (uint32_t)y, 0);
            }
            free(row);
        }
        TIFFWriteDirectory(t);
    }
    TIFFClose(t);
}

static void check_pattern(const uhpc_image *im, size_t W, size_t H, int bits, int inv)
{
    assert_int_equal(im->width, W);
    assert_int_equal(im->height, H);
    assert_int_equal(im->bits, bits);
    double maxv = bits == 16 ? 65535 : 255;
    for (size_t y = 0; y < H; y++)
        for (size_t x = 0; x < W; x++) {
            double e = pattern(x, y, bits);
            assert_true(im->data[y * W + x] == (float)(inv ? maxv - e : e));
        }
}

static void test_tiff_variants(void **st)
{
    (void)st;
    char p[4096];
    tu_path(p, sizeof p, "io_v.tif");
    struct {
        int bits, tiled, big, pages;
    } v[] = {{8, 0, 0, 1}, {16, 0, 0, 1}, {8, 1, 0, 1}, {16, 1, 1, 1}, {8, 0, 1, 3}, {16, 1, 0, 2}};
    for (size_t i = 0; i < sizeof v / sizeof v[0]; i++) {
        write_tiff(p, 37, 21, v[i].bits, v[i].tiled, v[i].big, v[i].pages, PHOTOMETRIC_MINISBLACK,
                   SAMPLEFORMAT_UINT, 1);
        uhpc_image im;
        assert_int_equal(uhpc_image_read(p, &im), 0);
        check_pattern(&im, 37, 21, v[i].bits, 0); /* page 0 */
        assert_true(fabs(im.pixel_size_um - 0.7) < 1e-5);
        uhpc_image_info info;
        assert_int_equal(uhpc_image_probe(p, &info), 0);
        assert_int_equal(info.pages, v[i].pages);
        uhpc_image_free(&im);
    }
    write_tiff(p, 37, 21, 8, 0, 0, 1, PHOTOMETRIC_MINISWHITE, SAMPLEFORMAT_UINT, 1);
    uhpc_image im;
    assert_int_equal(uhpc_image_read(p, &im), 0);
    check_pattern(&im, 37, 21, 8, 1);
    uhpc_image_free(&im);
    /* our writer round trip, pixel size through the centimetre unit */
    assert_int_equal(uhpc_image_alloc(&im, 30, 20, 16), 0);
    for (size_t i = 0; i < 600; i++)
        im.data[i] = (float)(i * 100);
    im.pixel_size_um = 0.35;
    tu_path(p, sizeof p, "io_rt.tif");
    assert_int_equal(uhpc_image_write_tiff(p, &im), 0);
    uhpc_image im2;
    assert_int_equal(uhpc_image_read(p, &im2), 0);
    assert_int_equal(im2.bits, 16);
    assert_true(fabs(im2.pixel_size_um - 0.35) < 1e-5);
    assert_memory_equal(im.data, im2.data, 600 * sizeof(float));
    uhpc_image_free(&im);
    uhpc_image_free(&im2);
}

static void expect_error(const char *path, int code, const char *needle)
{
    uhpc_image im;
    uhpc_error_clear();
    assert_int_equal(uhpc_image_read(path, &im), -1);
    fprintf(stderr, "expected error: %s\n", uhpc_error_message());
    assert_int_equal(uhpc_error_code(), code);
    assert_non_null(strstr(uhpc_error_message(), path));
    if (needle)
        assert_non_null(strstr(uhpc_error_message(), needle));
    assert_null(im.data);
    uhpc_error_clear();
}

static void test_tiff_errors(void **st)
{
    (void)st;
    char p[4096];
    tu_path(p, sizeof p, "io_float.tif");
    write_tiff(p, 20, 10, 32, 0, 0, 1, PHOTOMETRIC_MINISBLACK, SAMPLEFORMAT_IEEEFP, 1);
    expect_error(p, UHPC_EFORMAT, "floating-point");
    tu_path(p, sizeof p, "io_rgb.tif");
    write_tiff(p, 20, 10, 8, 0, 0, 1, PHOTOMETRIC_RGB, SAMPLEFORMAT_UINT, 3);
    expect_error(p, UHPC_EFORMAT, "colour");
    /* truncated: cut a striped file in the middle of its pixel data */
    tu_path(p, sizeof p, "io_trunc.tif");
    FILE *f;
    {
        /* 10 strips of 10 rows; the file is then cut in the middle of strip 5 */
        TIFF *t = TIFFOpen(p, "w");
        TIFFSetField(t, TIFFTAG_IMAGEWIDTH, 200);
        TIFFSetField(t, TIFFTAG_IMAGELENGTH, 100);
        TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, 8);
        TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, 1);
        TIFFSetField(t, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
        TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, 10);
        unsigned char row[200];
        for (int y = 0; y < 100; y++) {
            memset(row, y, sizeof row);
            TIFFWriteScanline(t, row, (uint32_t)y, 0);
        }
        TIFFClose(t);
        t = TIFFOpen(p, "r");
        uint64_t *off = NULL;
        TIFFGetField(t, TIFFTAG_STRIPOFFSETS, &off);
        uint64_t last = off[TIFFNumberOfStrips(t) - 1];
        uint64_t first = off[0];
        TIFFClose(t);
        assert_true(last > first);
        if (truncate(p, (off_t)(first + 5 * 200 * 10 + 100)) != 0)
            fail();
    }
    expect_error(p, UHPC_EFORMAT, "TIFF"); /* cut inside the directory (libtiff writes it last) */
    /* cut inside the pixel data: a hand-made file with the directory first, one 20 x 10 strip of
     * 200 bytes declared, 120 present */
    tu_path(p, sizeof p, "io_trunc2.tif");
    f = fopen(p, "wb");
    static const unsigned char hdr[] = {
        'I',  'I',  42, 0, 8, 0, 0,  0, 8,   0, 0x00, 0x01,
        3,    0,    1,  0, 0, 0, 20, 0, 0,   0,          /* ImageWidth = 20 */
        0x01, 0x01, 3,  0, 1, 0, 0,  0, 10,  0, 0,    0, /* ImageLength = 10 */
        0x02, 0x01, 3,  0, 1, 0, 0,  0, 8,   0, 0,    0, /* BitsPerSample = 8 */
        0x03, 0x01, 3,  0, 1, 0, 0,  0, 1,   0, 0,    0, /* Compression = none */
        0x06, 0x01, 3,  0, 1, 0, 0,  0, 1,   0, 0,    0, /* Photometric = min-is-black */
        0x11, 0x01, 4,  0, 1, 0, 0,  0, 110, 0, 0,    0, /* StripOffsets = 110 */
        0x16, 0x01, 3,  0, 1, 0, 0,  0, 10,  0, 0,    0, /* RowsPerStrip = 10 */
        0x17, 0x01, 4,  0, 1, 0, 0,  0, 200, 0, 0,    0, /* StripByteCounts = 200 */
        0,    0,    0,  0};
    fwrite(hdr, 1, sizeof hdr, f);
    for (int i = 0; i < 110 - (int)sizeof hdr + 120; i++)
        fputc(i & 0xff, f);
    fclose(f);
    expect_error(p, UHPC_EFORMAT, "truncated");
    /* unreadable: garbage after a TIFF signature */
    tu_path(p, sizeof p, "io_garbage.tif");
    f = fopen(p, "wb");
    static const char junk[] = "II*\0\xff\xff\xff\x7f garbage";
    fwrite(junk, 1, sizeof junk - 1, f);
    fclose(f);
    expect_error(p, UHPC_EFORMAT, "TIFF");
    /* not an image at all */
    tu_path(p, sizeof p, "io_text.tif");
    f = fopen(p, "wb");
    fputs("hello\n", f);
    fclose(f);
    expect_error(p, UHPC_EFORMAT, "not a TIFF");
    /* zero size: a hand-made IFD with ImageWidth = 0 */
    tu_path(p, sizeof p, "io_zero.tif");
    f = fopen(p, "wb");
    static const unsigned char zero[] = {
        'I',  'I',  42, 0, 8, 0, 0, 0,              /* header, IFD at 8 */
        6,    0,                                    /* 6 entries */
        0x00, 0x01, 3,  0, 1, 0, 0, 0, 0,  0, 0, 0, /* ImageWidth = 0 */
        0x01, 0x01, 3,  0, 1, 0, 0, 0, 10, 0, 0, 0, /* ImageLength = 10 */
        0x02, 0x01, 3,  0, 1, 0, 0, 0, 8,  0, 0, 0, /* BitsPerSample = 8 */
        0x06, 0x01, 3,  0, 1, 0, 0, 0, 1,  0, 0, 0, /* Photometric = 1 */
        0x11, 0x01, 4,  0, 1, 0, 0, 0, 86, 0, 0, 0, /* StripOffsets */
        0x17, 0x01, 4,  0, 1, 0, 0, 0, 0,  0, 0, 0, /* StripByteCounts = 0 */
        0,    0,    0,  0};
    fwrite(zero, 1, sizeof zero, f);
    fclose(f);
    expect_error(p, UHPC_EFORMAT, NULL);
    tu_path(p, sizeof p, "io_missing.tif");
    unlink(p);
    expect_error(p, UHPC_ENOTFOUND, NULL);
}

static void write_png(const char *path, size_t W, size_t H, int bits, int ct, int colour)
{
    FILE *f = fopen(path, "wb");
    png_structp p = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
    png_infop pi = png_create_info_struct(p);
    png_init_io(p, f);
    png_set_IHDR(p, pi, (png_uint_32)W, (png_uint_32)H, bits, ct, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(p, pi);
    if (bits == 16)
        png_set_swap(p);
    int ch = ct == PNG_COLOR_TYPE_RGB ? 3 : 1;
    unsigned char *row = malloc(W * ch * (bits / 8));
    for (size_t y = 0; y < H; y++) {
        for (size_t x = 0; x < W; x++)
            for (int c = 0; c < ch; c++) {
                unsigned v = (unsigned)pattern(x, y, bits) + (colour && c == 2 && x == 5 && y == 2);
                if (bits == 8)
                    row[x * ch + c] = (unsigned char)v;
                else
                    ((uint16_t *)row)[x * ch + c] = (uint16_t)v;
            }
        png_write_row(p, row);
    }
    png_write_end(p, pi);
    png_destroy_write_struct(&p, &pi);
    fclose(f);
    free(row);
}

static void test_png(void **st)
{
    (void)st;
    char p[4096];
    tu_path(p, sizeof p, "io.png");
    uhpc_image im;
    write_png(p, 23, 17, 8, PNG_COLOR_TYPE_GRAY, 0);
    assert_int_equal(uhpc_image_read(p, &im), 0);
    check_pattern(&im, 23, 17, 8, 0);
    uhpc_image_free(&im);
    write_png(p, 23, 17, 16, PNG_COLOR_TYPE_GRAY, 0);
    assert_int_equal(uhpc_image_read(p, &im), 0);
    check_pattern(&im, 23, 17, 16, 0);
    uhpc_image_free(&im);
    write_png(p, 23, 17, 8, PNG_COLOR_TYPE_RGB, 0);
    assert_int_equal(uhpc_image_read(p, &im), 0);
    check_pattern(&im, 23, 17, 8, 0);
    uhpc_image_free(&im);
    write_png(p, 23, 17, 8, PNG_COLOR_TYPE_RGB, 1);
    expect_error(p, UHPC_EFORMAT, "pixel 5,2");
}

static void test_bmp_real(void **st)
{
    (void)st;
    char p[4096];
    if (!tu_shared(p, sizeof p, "data/bse-cem3dmg/SampleB.bmp"))
        skip();
    uhpc_image im;
    assert_int_equal(uhpc_image_read(p, &im), 0);
    assert_int_equal(im.bits, 8);
    assert_true(im.width > 100 && im.height > 100);
    uhpc_image_free(&im);
}

static void test_memory_budget(void **st)
{
    (void)st;
    uhpc_segment_params sp;
    uhpc_segment_defaults(&sp);
    size_t need = uhpc_segment_memory_estimate(8000, 8000, &sp);
    /* the band-pass buffer alone is 16384 x 16386 floats */
    assert_true(need > (size_t)16384 * 16386 * 4);
    sp.memory_budget = need - 1;
    uhpc_error_clear();
    assert_int_equal(uhpc_segment_check_memory("big.tif", 8000, 8000, &sp), -1);
    assert_int_equal(uhpc_error_code(), UHPC_ETOOBIG);
    assert_non_null(strstr(uhpc_error_message(), "big.tif"));
    assert_non_null(strstr(uhpc_error_message(), "GiB"));
    uhpc_error_clear();
    sp.memory_budget = need;
    assert_int_equal(uhpc_segment_check_memory("big.tif", 8000, 8000, &sp), 0);
    size_t b;
    assert_int_equal(uhpc_parse_size("1.5G", &b), 0);
    assert_int_equal(b, (size_t)(1.5 * 1073741824.0));
    assert_int_equal(uhpc_parse_size("12x", &b), -1);
    uhpc_error_clear();
}

/* JPEG: grey within the compression's few grey levels; the grey image saved as colour the same;
 * colour, truncated and multi-page requests refused; JFIF density per cm is a pixel size, 96 dpi
 * is not */
static void test_jpeg(void **st)
{
    (void)st;
    char p[4096];
    uhpc_image src, im;
    assert_int_equal(fx_pattern_image(&src, 64, 48), 0);
    for (int colour = 0; colour < 2; colour++) {
        tu_path(p, sizeof p, "io_grey.jpg");
        assert_int_equal(fx_write_jpeg(p, &src, colour, 0, 0), 0);
        assert_int_equal(uhpc_image_read(p, &im), 0);
        assert_int_equal(im.width, 64);
        assert_int_equal(im.height, 48);
        assert_int_equal(im.bits, 8);
        double maxd = 0, sum = 0;
        for (size_t i = 0; i < 64 * 48; i++) {
            double d = fabs(im.data[i] - src.data[i]);
            maxd = d > maxd ? d : maxd;
            sum += d;
        }
        /* quality 95 on steps of 50 grey levels: ringing of a few levels at the steps */
        assert_true(sum / (64 * 48) < 2.0);
        assert_true(maxd < 20);
        assert_true(im.pixel_size_um == 0);
        uhpc_image_free(&im);
    }
    uhpc_image_info info;
    tu_path(p, sizeof p, "io_cm.jpg");
    assert_int_equal(fx_write_jpeg(p, &src, 0, 20000, 2), 0); /* 20000 dots per cm = 0.5 um */
    assert_int_equal(uhpc_image_probe(p, &info), 0);
    assert_string_equal(info.format, "jpeg");
    assert_true(fabs(info.pixel_size_um - 0.5) < 1e-9);
    assert_true(info.dpi == 0);
    tu_path(p, sizeof p, "io_dpi.jpg");
    assert_int_equal(fx_write_jpeg(p, &src, 0, 96, 1), 0);
    assert_int_equal(uhpc_image_probe(p, &info), 0);
    assert_true(info.pixel_size_um == 0);
    assert_true(info.dpi == 96);
    uhpc_error_clear();
    assert_int_equal(uhpc_image_read_page(p, 1, &im), -1);
    assert_int_equal(uhpc_error_code(), UHPC_ERANGE);
    assert_non_null(strstr(uhpc_error_message(), "one page"));
    uhpc_error_clear();
    tu_path(p, sizeof p, "io_colour.jpg");
    assert_int_equal(fx_write_jpeg(p, &src, 2, 0, 0), 0);
    expect_error(p, UHPC_EFORMAT, "colour JPEG");
    tu_path(p, sizeof p, "io_cut.jpg");
    assert_int_equal(fx_write_jpeg(p, &src, 0, 0, 0), 0);
    FILE *f = fopen(p, "rb");
    fseek(f, 0, SEEK_END);
    long len = ftell(f);
    fclose(f);
    assert_int_equal(fx_truncate(p, len / 2), 0);
    expect_error(p, UHPC_EFORMAT, "truncated JPEG");
    uhpc_image_free(&src);
}

/* pages: each page read as written, a page beyond the file refused with the count; the SEM
 * vendors' pixel-size tags win over a 96 dpi resolution, which alone is no pixel size; a strip
 * beyond the end of the file is named with the file's size */
static void test_pages_and_tags(void **st)
{
    (void)st;
    char p[4096];
    uhpc_image src, im;
    uhpc_image_info info;
    assert_int_equal(fx_pattern_image(&src, 40, 30), 0);
    tu_path(p, sizeof p, "io_pages.tif");
    fx_tiff_opts o = {0};
    o.pages = 3;
    assert_int_equal(fx_write_tiff(p, &src, &o), 0);
    for (int pg = 0; pg < 3; pg++) {
        assert_int_equal(uhpc_image_probe_page(p, pg, &info), 0);
        assert_int_equal(info.pages, 3);
        assert_int_equal(info.page, pg);
        assert_int_equal(uhpc_image_read_page(p, pg, &im), 0);
        for (size_t y = 0; y < 30; y++)
            for (size_t x = 0; x < 40; x++)
                assert_true(im.data[y * 40 + x] == (float)fx_pattern(x, y, pg));
        uhpc_image_free(&im);
    }
    uhpc_error_clear();
    assert_int_equal(uhpc_image_read_page(p, 3, &im), -1);
    assert_int_equal(uhpc_error_code(), UHPC_ERANGE);
    assert_non_null(strstr(uhpc_error_message(), "the file has 3 pages (0..2)"));
    assert_null(im.data);
    uhpc_error_clear();
    struct {
        const char *name, *fei, *zeiss, *source;
        double dpi, um, dpi_left;
    } v[] = {
        {"io_fei.tif", "[User]\r\nUser=x\r\n[Scan]\r\nPixelWidth=1.234e-08\r\n", NULL, "fei", 96,
         0.01234, 0},
        {"io_zeiss.tif", NULL, "AP_PIXEL_SIZE\r\nPixel Size = 2.5 \xb5m\r\n", "zeiss", 0, 2.5, 0},
        {"io_zeiss_nm.tif", NULL, "AP_IMAGE_PIXEL_SIZE\r\nImage Pixel Size = 350 nm\r\n", "zeiss",
         72, 0.35, 0},
        {"io_dpi.tif", NULL, NULL, "", 219, 0, 219},
        {"io_hidpi.tif", NULL, NULL, "resolution", 25400 / 0.7, 0.7, 0},
    };
    for (size_t k = 0; k < sizeof v / sizeof v[0]; k++) {
        fx_tiff_opts t = {0};
        t.fei = v[k].fei;
        t.zeiss = v[k].zeiss;
        t.dpi = v[k].dpi;
        tu_path(p, sizeof p, v[k].name);
        assert_int_equal(fx_write_tiff(p, &src, &t), 0);
        assert_int_equal(uhpc_image_probe(p, &info), 0);
        fprintf(stderr, "%s: pixel %g um from \"%s\", dpi %g\n", v[k].name, info.pixel_size_um,
                info.pixel_size_source, info.dpi);
        assert_true(fabs(info.pixel_size_um - v[k].um) < 1e-6 * (v[k].um + 1e-3));
        assert_string_equal(info.pixel_size_source, v[k].source);
        assert_true(fabs(info.dpi - v[k].dpi_left) < 1e-3);
        assert_int_equal(uhpc_image_read(p, &im), 0);
        assert_true(fabs(im.pixel_size_um - v[k].um) < 1e-6 * (v[k].um + 1e-3));
        uhpc_image_free(&im);
    }
    tu_path(p, sizeof p, "io_beyond.tif");
    assert_int_equal(fx_write_truncated_strip_tiff(p), 0);
    expect_error(p, UHPC_EFORMAT,
                 "truncated file: the strip of rows 0.. (strip 0 of 1) lies at "
                 "bytes 110..309, but the file has 230 bytes");
    uhpc_image_free(&src);
}

/* uhpc_segment refuses an image smaller than the NLM patch (or than 3 x 3 without NLM) */
static void test_tiny(void **st)
{
    (void)st;
    uhpc_image im;
    uhpc_segment_params sp;
    uhpc_segment_defaults(&sp);
    uhpc_segment_result r;
    assert_int_equal(fx_pattern_image(&im, 4, 40), 0);
    uhpc_error_clear();
    assert_int_equal(uhpc_segment(&im, &sp, &r), -1);
    assert_non_null(strstr(uhpc_error_message(), "4 x 40 px is too small: the NLM patch needs"));
    uhpc_error_clear();
    uhpc_image_free(&im);
    assert_int_equal(fx_pattern_image(&im, 2, 2), 0);
    sp.do_nlm = 0;
    assert_int_equal(uhpc_segment(&im, &sp, &r), -1);
    assert_non_null(strstr(uhpc_error_message(), "segmentation needs at least 3 x 3 px"));
    uhpc_error_clear();
    uhpc_image_free(&im);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_tiff_variants),
                                       cmocka_unit_test(test_tiff_errors),
                                       cmocka_unit_test(test_png),
                                       cmocka_unit_test(test_bmp_real),
                                       cmocka_unit_test(test_memory_budget),
                                       cmocka_unit_test(test_jpeg),
                                       cmocka_unit_test(test_pages_and_tags),
                                       cmocka_unit_test(test_tiny)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
