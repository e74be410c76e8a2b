/* usage: image_fixtures DIR
 * Writes the input files of tests/imaging/cli_image_input.sh into DIR: a 256 x 256 synthetic BSE
 * image as grey.jpg, greyrgb.jpg (the grey image saved as colour), colour.jpg, trunc.jpg (cut in
 * half), dpi.jpg (JFIF 96 dpi); pages.tif (3 pages: the image, then two test patterns), fei.tif
 * (96 dpi and an FEI tag with PixelWidth 2.5e-07 m), zeiss.tif (Zeiss tag, 125 nm), dpi.tif
 * (219 dpi only), tiny.tif (2 x 2) and trunc.tif (a strip cut short). */
#include "imaging/image_fixtures.h"
#include "uhpc/core.h"

#include <sys/stat.h>

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: image_fixtures DIR\n");
        return 2;
    }
    const char *d = argv[1];
    char p[4096];
    uhpc_synthetic_params sp;
    uhpc_synthetic_defaults(&sp);
    sp.width = sp.height = 256;
    sp.seed = 3;
    uhpc_image img, tiny;
    if (uhpc_image_synthetic(&sp, &img, NULL, NULL) || fx_pattern_image(&tiny, 2, 2)) {
        fprintf(stderr, "image_fixtures: %s\n", uhpc_error_message());
        return 1;
    }
    int bad = 0;
#define OUT(name) (snprintf(p, sizeof p, "%s/%s", d, name), p)
    bad |= fx_write_jpeg(OUT("grey.jpg"), &img, 0, 0, 0);
    bad |= fx_write_jpeg(OUT("greyrgb.jpg"), &img, 1, 0, 0);
    bad |= fx_write_jpeg(OUT("colour.jpg"), &img, 2, 0, 0);
    bad |= fx_write_jpeg(OUT("dpi.jpg"), &img, 0, 96, 1);
    bad |= fx_write_jpeg(OUT("trunc.jpg"), &img, 0, 0, 0);
    struct stat st;
    bad |= stat(p, &st) || fx_truncate(p, (long)st.st_size / 2);
    fx_tiff_opts o = {0};
    o.pages = 3;
    bad |= fx_write_tiff(OUT("pages.tif"), &img, &o);
    fx_tiff_opts fei = {0};
    fei.dpi = 96;
    fei.fei = "[User]\r\nDate=01/02/2024\r\n[Scan]\r\nInternalScan=1\r\nPixelWidth=2.5e-07\r\n"
              "PixelHeight=2.5e-07\r\n";
    bad |= fx_write_tiff(OUT("fei.tif"), &img, &fei);
    fx_tiff_opts zs = {0};
    zs.zeiss = "DP_DETECTOR\r\nSignal A = QBSD\r\nAP_PIXEL_SIZE\r\nPixel Size = 125.0 nm\r\n";
    bad |= fx_write_tiff(OUT("zeiss.tif"), &img, &zs);
    fx_tiff_opts dpi = {0};
    dpi.dpi = 219;
    bad |= fx_write_tiff(OUT("dpi.tif"), &img, &dpi);
    fx_tiff_opts one = {0};
    bad |= fx_write_tiff(OUT("tiny.tif"), &tiny, &one);
    bad |= fx_write_truncated_strip_tiff(OUT("trunc.tif"));
    uhpc_image_free(&img);
    uhpc_image_free(&tiny);
    if (bad)
        fprintf(stderr, "image_fixtures: could not write the files into %s\n", d);
    return bad ? 1 : 0;
}
