/* Test images written with libtiff and libjpeg directly (so that the reader is not checked against
 * its own writer): JPEG (grey, grey saved as colour, colour, truncated), multi-page TIFF, SEM
 * vendor pixel-size tags (FEI/Thermo Fisher, Zeiss), a dpi-only resolution, a tiny image and a
 * truncated strip. Shared by test_io.c and image_fixtures.c (the CLI test's generator). */
#ifndef UHPC_TEST_IMAGE_FIXTURES_H
#define UHPC_TEST_IMAGE_FIXTURES_H

#include "uhpc/imaging.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <tiffio.h>
#include <unistd.h>

#include <jpeglib.h> /* after stdio.h, which it needs */

/* grey value of a smooth test pattern (JPEG keeps it within a few grey levels) */
static inline unsigned fx_pattern(size_t x, size_t y, int page)
{
    return (unsigned)(40 + ((x / 8 + y / 8 + (size_t)page) % 4) * 50);
}

/* 8-bit JPEG: colour 0 = one grey component, 1 = the grey image as YCbCr colour, 2 = a colour
 * image (a red square); returns 0 on success */
static inline int fx_write_jpeg(const char *path, const uhpc_image *img, int colour,
                                double dots_per_unit, int unit)
{
    FILE *f = fopen(path, "wb");
    if (!f)
        return -1;
    struct jpeg_compress_struct ci;
    struct jpeg_error_mgr je;
    ci.err = jpeg_std_error(&je);
    jpeg_create_compress(&ci);
    jpeg_stdio_dest(&ci, f);
    ci.image_width = (JDIMENSION)img->width;
    ci.image_height = (JDIMENSION)img->height;
    ci.input_components = colour ? 3 : 1;
    ci.in_color_space = colour ? JCS_RGB : JCS_GRAYSCALE;
    jpeg_set_defaults(&ci);
    jpeg_set_quality(&ci, 95, TRUE);
    if (dots_per_unit > 0) {
        ci.write_JFIF_header = TRUE;
        ci.density_unit = (UINT8)unit;
        ci.X_density = ci.Y_density = (UINT16)(dots_per_unit + 0.5);
    }
    jpeg_start_compress(&ci, TRUE);
    unsigned char *row = malloc(img->width * 3);
    for (size_t y = 0; y < img->height; y++) {
        for (size_t x = 0; x < img->width; x++) {
            float v = img->data[y * img->width + x];
            unsigned char g = (unsigned char)(v < 0 ? 0 : v > 255 ? 255 : v);
            if (!colour)
                row[x] = g;
            else {
                int red = colour == 2 && x < img->width / 2 && y < img->height / 2;
                row[3 * x] = red ? 220 : g;
                row[3 * x + 1] = red ? 30 : g;
                row[3 * x + 2] = red ? 30 : g;
            }
        }
        JSAMPROW rp = row;
        jpeg_write_scanlines(&ci, &rp, 1);
    }
    jpeg_finish_compress(&ci);
    jpeg_destroy_compress(&ci);
    free(row);
    return fclose(f) ? -1 : 0;
}

/* the private tags of the SEM vendors, declared so that libtiff writes them */
static const TIFFFieldInfo fx_vendor_fields[] = {
    {34682, TIFF_VARIABLE2, TIFF_VARIABLE2, TIFF_ASCII, FIELD_CUSTOM, 1, 1, "FEI_HELIOS"},
    {34118, TIFF_VARIABLE2, TIFF_VARIABLE2, TIFF_BYTE, FIELD_CUSTOM, 1, 1, "CZ_SEM"},
};

typedef struct {
    int pages;             /* pages written (page k: fx_pattern with page k; page 0: img) */
    double dpi;            /* > 0: XResolution in dots per inch */
    const char *fei;       /* text of tag 34682 (FEI/Thermo Fisher) or NULL */
    const char *zeiss;     /* text of tag 34118 (Zeiss) or NULL */
    size_t rows_per_strip; /* 0: 8 */
} fx_tiff_opts;

/* 8-bit grey TIFF of img (page 0; further pages the pattern) with the options' tags */
static inline int fx_write_tiff(const char *path, const uhpc_image *img, const fx_tiff_opts *o)
{
    TIFF *t = TIFFOpen(path, "w");
    if (!t)
        return -1;
    TIFFMergeFieldInfo(t, fx_vendor_fields, 2);
    const size_t W = img->width, H = img->height;
    unsigned char *row = malloc(W);
    for (int pg = 0; pg < (o->pages > 0 ? o->pages : 1); pg++) {
        TIFFSetField(t, TIFFTAG_IMAGEWIDTH, (uint32_t)W);
        TIFFSetField(t, TIFFTAG_IMAGELENGTH, (uint32_t)H);
        TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, (uint16_t)8);
        TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, (uint16_t)1);
        TIFFSetField(t, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
        TIFFSetField(t, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
        TIFFSetField(t, TIFFTAG_ROWSPERSTRIP,
                     (uint32_t)(o->rows_per_strip ? o->rows_per_strip : 8));
        if (o->dpi > 0) {
            TIFFSetField(t, TIFFTAG_XRESOLUTION, (float)o->dpi);
            TIFFSetField(t, TIFFTAG_YRESOLUTION, (float)o->dpi);
            TIFFSetField(t, TIFFTAG_RESOLUTIONUNIT, RESUNIT_INCH);
        }
        if (o->fei)
            TIFFSetField(t, 34682, (uint32_t)strlen(o->fei) + 1, o->fei);
        if (o->zeiss)
            TIFFSetField(t, 34118, (uint32_t)strlen(o->zeiss) + 1, o->zeiss);
        for (size_t y = 0; y < H; y++) {
            for (size_t x = 0; x < W; x++) {
                float v = pg == 0 ? img->data[y * W + x] : (float)fx_pattern(x, y, pg);
                row[x] = (unsigned char)(v < 0 ? 0 : v > 255 ? 255 : v);
            }
            TIFFWriteScanline(t, row, (uint32_t)y, 0);
        }
        TIFFWriteDirectory(t);
    }
    free(row);
    TIFFClose(t);
    return 0;
}

/* a W x H image of the pattern (page 0) */
static inline int fx_pattern_image(uhpc_image *img, size_t W, size_t H)
{
    if (uhpc_image_alloc(img, W, H, 8))
        return -1;
    for (size_t y = 0; y < H; y++)
        for (size_t x = 0; x < W; x++)
            img->data[y * W + x] = (float)fx_pattern(x, y, 0);
    return 0;
}

/* cut a file to keep bytes (a truncated download or copy) */
static inline int fx_truncate(const char *path, long keep)
{
    return truncate(path, (off_t)keep);
}

/* A 20 x 10 8-bit TIFF whose directory comes first and whose one strip of 200 bytes is cut
 * after 120: libtiff opens it, the strip read comes up short. */
static inline int fx_write_truncated_strip_tiff(const char *path)
{
    FILE *f = fopen(path, "wb");
    if (!f)
        return -1;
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
    return fclose(f) ? -1 : 0;
}

#endif
