/* Image input/output: libtiff (8/16-bit grey, striped or tiled, BigTIFF, any page), libjpeg,
 * libpng and stb_image (BMP). Colour images whose three channels are equal are grey; others are an
 * error. The pixel size comes from the SEM vendors' private TIFF tags (FEI/Thermo Fisher, Zeiss)
 * before the resolution tags; a resolution in dots per inch of print or screen (below 2540 dpi) is
 * no pixel size and is only reported. */
#include "uhpc/core.h"
#include "uhpc/imaging.h"

#include <errno.h>
#include <math.h>
#include <png.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <tiffio.h>
#include <zlib.h>

#include <jpeglib.h>

#include <stb/stb_image.h>

int uhpc_image_alloc(uhpc_image *img, size_t width, size_t height, int bits)
{
    memset(img, 0, sizeof *img);
    if (width == 0 || height == 0)
        return uhpc_error_set(UHPC_EINVAL, "image size %zu x %zu is empty", width, height);
    if (width > SIZE_MAX / sizeof(float) / height)
        return uhpc_error_set(UHPC_ETOOBIG, "image size %zu x %zu overflows memory", width, height);
    img->data = malloc(width * height * sizeof(float));
    if (!img->data)
        return uhpc_error_set(UHPC_ENOMEM, "out of memory for a %zu x %zu image (%.1f MiB)", width,
                              height, width * (double)height * 4 / 1048576.0);
    img->width = width;
    img->height = height;
    img->bits = bits;
    return 0;
}

void uhpc_image_free(uhpc_image *img)
{
    if (img) {
        free(img->data);
        img->data = NULL;
    }
}

/* ---- libtiff error capture: libtiff reports through a global handler; keep the first message
 * so that the error we raise can name the file and libtiff's reason. ---- */
static _Thread_local char tiff_msg[512];

static void tiff_error_handler(const char *module, const char *fmt, va_list ap)
{
    if (tiff_msg[0])
        return;
    char m[400];
    vsnprintf(m, sizeof m, fmt, ap);
    snprintf(tiff_msg, sizeof tiff_msg, "%s%s%s", module ? module : "", module ? ": " : "", m);
}

static void tiff_quiet(void)
{
    tiff_msg[0] = 0;
    TIFFSetErrorHandler(tiff_error_handler);
    TIFFSetWarningHandler(NULL);
}

static const char *tiff_reason(void)
{
    return tiff_msg[0] ? tiff_msg : "libtiff gave no reason";
}

typedef enum { FMT_UNKNOWN, FMT_TIFF, FMT_PNG, FMT_BMP, FMT_JPEG, FMT_MISSING } img_format;

static img_format sniff(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return FMT_MISSING;
    unsigned char m[8] = {0};
    size_t n = fread(m, 1, 8, f);
    fclose(f);
    if (n >= 4 && ((m[0] == 'I' && m[1] == 'I' && (m[2] == 42 || m[2] == 43) && m[3] == 0) ||
                   (m[0] == 'M' && m[1] == 'M' && m[2] == 0 && (m[3] == 42 || m[3] == 43))))
        return FMT_TIFF;
    if (n >= 8 && !png_sig_cmp(m, 0, 8))
        return FMT_PNG;
    if (n >= 2 && m[0] == 'B' && m[1] == 'M')
        return FMT_BMP;
    if (n >= 3 && m[0] == 0xff && m[1] == 0xd8 && m[2] == 0xff)
        return FMT_JPEG;
    return FMT_UNKNOWN;
}

/* A file cannot decode to more bytes than its codec's best compression ratio allows (deflate at
 * most 1032:1, LZW 4096 bytes per 9-bit code, PackBits 128 bytes per 2, none 1:1), so a header
 * declaring more pixels than that is corrupt or truncated and is refused before any allocation:
 * a 54-byte BMP or a few-byte TIFF header may otherwise declare gigabytes. */
static int declared_size_check(const char *path, const char *kind, double w, double h,
                               double bytes_px, double ratio)
{
    struct stat st;
    if (stat(path, &st) != 0)
        return 0; /* the reader reports the open error */
    double need = w * h * bytes_px, room = (double)st.st_size * ratio + 4096;
    if (need > room)
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: %s header declares %.0f x %.0f pixels (%.0f bytes of samples), "
                              "more than the file's %lld bytes can hold; the file is truncated "
                              "or corrupt",
                              path, kind, w, h, need, (long long)st.st_size);
    return 0;
}

static int open_error(const char *path, img_format f)
{
    if (f == FMT_MISSING) {
        int e = errno;
        return uhpc_error_set(e == ENOENT ? UHPC_ENOTFOUND : UHPC_EIO, "%s: cannot open: %s", path,
                              strerror(e));
    }
    return uhpc_error_set(
        UHPC_EFORMAT, "%s: not a TIFF, JPEG, PNG or BMP image (unrecognised file signature)", path);
}

/* A resolution in dots per inch gives pixels of 25400 / dpi um. Below 2540 dpi (pixels above
 * 10 um) it is the print or screen setting (72, 96, 300 dpi) that image software writes whatever
 * the magnification, not a size on the specimen: not used, reported for a warning. */
#define DPI_PHYSICAL_MIN 2540.0

static double dpi_pixel_size(double dpi, uhpc_image_info *info)
{
    if (dpi >= DPI_PHYSICAL_MIN)
        return 25400.0 / dpi;
    if (info)
        info->dpi = dpi;
    return 0;
}

/* Text of a private TIFF tag (libtiff keeps tags it does not know as anonymous fields: a count and
 * the bytes), NULs turned into line ends; 0 when the tag is absent. */
static int tiff_tag_text(TIFF *t, uint32_t tag, char *buf, size_t cap)
{
    const TIFFField *f = TIFFFindField(t, tag, TIFF_ANY);
    if (!f)
        return 0;
    const void *d = NULL;
    size_t n = 0;
    if (TIFFFieldPassCount(f)) {
        if (TIFFFieldReadCount(f) == TIFF_VARIABLE2) {
            uint32_t c = 0;
            if (!TIFFGetField(t, tag, &c, &d))
                return 0;
            n = c;
        } else {
            uint16_t c = 0;
            if (!TIFFGetField(t, tag, &c, &d))
                return 0;
            n = c;
        }
    } else {
        if (TIFFFieldDataType(f) != TIFF_ASCII || !TIFFGetField(t, tag, &d) || !d)
            return 0;
        n = strlen(d);
    }
    if (!d || n == 0)
        return 0;
    if (n > cap - 1)
        n = cap - 1;
    memcpy(buf, d, n);
    for (size_t i = 0; i < n; i++)
        if (!buf[i])
            buf[i] = '\n';
    buf[n] = 0;
    return 1;
}

/* A length with its unit at s ("2.233 nm", "1.5 \xb5m"), in um; 0 when unreadable. */
static double length_um(const char *s)
{
    char *e;
    double v = strtod(s, &e);
    if (e == s || !(v > 0) || !isfinite(v))
        return 0;
    while (*e == ' ' || *e == '\t')
        e++;
    if (!strncmp(e, "pm", 2))
        return v * 1e-6;
    if (!strncmp(e, "nm", 2))
        return v * 1e-3;
    if (!strncmp(e, "um", 2) || !strncmp(e, "\xc2\xb5m", 3) || !strncmp(e, "\xb5m", 2) ||
        !strncmp(e, "\xce\xbcm", 3) || !strncmp(e, "micron", 6))
        return v;
    if (!strncmp(e, "mm", 2))
        return v * 1e3;
    return 0;
}

/* Pixel size from the SEM vendors' tags: FEI/Thermo Fisher (34680 FEI_SFEG, 34682 FEI_HELIOS:
 * INI text whose [Scan] section has PixelWidth in metres) and Zeiss SmartSEM (34118 CZ_SEM:
 * "Image Pixel Size = 2.233 nm"). */
static double vendor_pixel_size_um(TIFF *t, char *source, size_t source_len)
{
    enum { CAP = 65536 };
    char *txt = malloc(CAP);
    double um = 0;
    if (!txt)
        return 0;
    static const uint32_t fei[] = {34682, 34680};
    for (int k = 0; k < 2 && !um; k++) {
        if (!tiff_tag_text(t, fei[k], txt, CAP))
            continue;
        const char *sc = strstr(txt, "[Scan]");
        const char *pw = strstr(sc ? sc : txt, "PixelWidth=");
        if (!pw)
            pw = strstr(txt, "PixelWidth=");
        if (pw) {
            char *e;
            double v = strtod(pw + 11, &e);
            if (e != pw + 11 && v > 0 && v < 1) {
                snprintf(source, source_len, "fei");
                um = v * 1e6;
            }
        }
    }
    if (!um && tiff_tag_text(t, 34118, txt, CAP)) {
        const char *keys[] = {"Image Pixel Size", "Pixel Size"};
        for (int k = 0; k < 2; k++) {
            const char *q = strstr(txt, keys[k]);
            if (!q)
                continue;
            q += strlen(keys[k]);
            while (*q == ' ' || *q == '=' || *q == ':')
                q++;
            double v = length_um(q);
            if (v > 0) {
                snprintf(source, source_len, "zeiss");
                um = v;
                break;
            }
        }
    }
    free(txt);
    return um;
}

/* Pixel size from TIFF tags: the vendors' tags, else XResolution per ResolutionUnit (cm; inch
 * only as a physical resolution, see DPI_PHYSICAL_MIN) or, for ImageJ files with no unit, the
 * "unit=" entry of ImageDescription. */
static double tiff_pixel_size_um(TIFF *t, uhpc_image_info *info)
{
    char src[16] = "";
    double v = vendor_pixel_size_um(t, src, sizeof src);
    if (v > 0) {
        if (info)
            snprintf(info->pixel_size_source, sizeof info->pixel_size_source, "%s", src);
        return v;
    }
    float xres = 0;
    uint16_t unit = RESUNIT_INCH;
    if (!TIFFGetField(t, TIFFTAG_XRESOLUTION, &xres) || !(xres > 0))
        return 0;
    TIFFGetFieldDefaulted(t, TIFFTAG_RESOLUTIONUNIT, &unit);
    if (unit == RESUNIT_INCH || unit == RESUNIT_CENTIMETER) {
        v = unit == RESUNIT_INCH ? dpi_pixel_size(xres, info) : 10000.0 / xres;
        if (v > 0 && info)
            snprintf(info->pixel_size_source, sizeof info->pixel_size_source, "resolution");
        return v;
    }
    char *desc = NULL;
    if (TIFFGetField(t, TIFFTAG_IMAGEDESCRIPTION, &desc) && desc) {
        const char *u = strstr(desc, "unit=");
        if (u) {
            u += 5;
            double f = 0;
            if (!strncmp(u, "micron", 6) || !strncmp(u, "um", 2) || !strncmp(u, "\xc2\xb5m", 3) ||
                !strncmp(u, "\\u00B5m", 7))
                f = 1;
            else if (!strncmp(u, "nm", 2))
                f = 1e-3;
            else if (!strncmp(u, "mm", 2))
                f = 1e3;
            if (f > 0) {
                if (info)
                    snprintf(info->pixel_size_source, sizeof info->pixel_size_source, "imagej");
                return f / xres;
            }
        }
    }
    return 0;
}

typedef struct {
    uint32_t w, h;
    uint16_t bps, spp, fmt, photo, planar;
    uint16_t *cmap[3];
} tiff_hdr;

static int tiff_header(TIFF *t, const char *path, tiff_hdr *hd)
{
    memset(hd, 0, sizeof *hd);
    TIFFGetField(t, TIFFTAG_IMAGEWIDTH, &hd->w);
    TIFFGetField(t, TIFFTAG_IMAGELENGTH, &hd->h);
    TIFFGetFieldDefaulted(t, TIFFTAG_BITSPERSAMPLE, &hd->bps);
    TIFFGetFieldDefaulted(t, TIFFTAG_SAMPLESPERPIXEL, &hd->spp);
    TIFFGetFieldDefaulted(t, TIFFTAG_SAMPLEFORMAT, &hd->fmt);
    TIFFGetFieldDefaulted(t, TIFFTAG_PLANARCONFIG, &hd->planar);
    if (!TIFFGetField(t, TIFFTAG_PHOTOMETRIC, &hd->photo))
        hd->photo = hd->spp >= 3 ? PHOTOMETRIC_RGB : PHOTOMETRIC_MINISBLACK;
    if (hd->w == 0 || hd->h == 0)
        return uhpc_error_set(UHPC_EFORMAT, "%s: image has zero size (%u x %u)", path, hd->w,
                              hd->h);
    if (hd->fmt == SAMPLEFORMAT_IEEEFP)
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: %u-bit floating-point data is not supported; expected 8- or "
                              "16-bit unsigned grey (convert the image first)",
                              path, hd->bps);
    if (hd->fmt != SAMPLEFORMAT_UINT)
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: signed or complex sample format %u is not supported; expected "
                              "8- or 16-bit unsigned grey",
                              path, hd->fmt);
    if (hd->bps != 8 && hd->bps != 16)
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: %u bits per sample is not supported; expected 8 or 16", path,
                              hd->bps);
    if (hd->photo == PHOTOMETRIC_PALETTE) {
        if (!TIFFGetField(t, TIFFTAG_COLORMAP, &hd->cmap[0], &hd->cmap[1], &hd->cmap[2]))
            return uhpc_error_set(UHPC_EFORMAT, "%s: palette image without a colour map", path);
        for (size_t i = 0; i < ((size_t)1 << hd->bps); i++)
            if (hd->cmap[0][i] != hd->cmap[1][i] || hd->cmap[1][i] != hd->cmap[2][i])
                return uhpc_error_set(UHPC_EFORMAT,
                                      "%s: colour palette image; expected greyscale (palette "
                                      "entry %zu is not grey)",
                                      path, i);
    } else if (hd->photo == PHOTOMETRIC_RGB) {
        if (hd->spp < 3)
            return uhpc_error_set(UHPC_EFORMAT, "%s: RGB image with %u samples per pixel", path,
                                  hd->spp);
    } else if (hd->photo != PHOTOMETRIC_MINISBLACK && hd->photo != PHOTOMETRIC_MINISWHITE) {
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: photometric interpretation %u (colour) is not supported; "
                              "expected greyscale",
                              path, hd->photo);
    }
    if (hd->spp > 1 && hd->planar != PLANARCONFIG_CONTIG && hd->photo == PHOTOMETRIC_RGB)
        return uhpc_error_set(
            UHPC_EFORMAT, "%s: planar (separate) RGB is not supported; expected greyscale", path);
    uint16_t comp = COMPRESSION_NONE;
    TIFFGetFieldDefaulted(t, TIFFTAG_COMPRESSION, &comp);
    double ratio = comp == COMPRESSION_NONE       ? 1
                   : comp == COMPRESSION_PACKBITS ? 64
                   : comp == COMPRESSION_LZW      ? 4096 * 8 / 9.0
                   : comp == COMPRESSION_ADOBE_DEFLATE || comp == COMPRESSION_DEFLATE ? 1032
                                                                                      : 65536;
    double spp = hd->spp ? hd->spp : 1;
    if (declared_size_check(path, "TIFF", hd->w, hd->h, spp * hd->bps / 8.0, ratio))
        return -1;
    return 0;
}

/* Convert one decoded row of samples to grey floats; rgb rows must have equal channels. */
static int tiff_row(const tiff_hdr *hd, const unsigned char *src, size_t n, float *dst,
                    const char *path, size_t y)
{
    int ch = hd->planar == PLANARCONFIG_CONTIG ? hd->spp : 1;
    double maxv = hd->bps == 8 ? 255 : 65535;
    if (hd->photo == PHOTOMETRIC_MINISBLACK && ch == 1) { /* the common case, vectorised */
        if (hd->bps == 8)
            for (size_t x = 0; x < n; x++)
                dst[x] = (float)src[x];
        else
            for (size_t x = 0; x < n; x++)
                dst[x] = (float)((const uint16_t *)src)[x];
        return 0;
    }
    for (size_t x = 0; x < n; x++) {
        unsigned v[3];
        for (int c = 0; c < (hd->photo == PHOTOMETRIC_RGB ? 3 : 1); c++)
            v[c] = hd->bps == 8 ? src[x * ch + c] : ((const uint16_t *)src)[x * ch + c];
        if (hd->photo == PHOTOMETRIC_RGB && (v[0] != v[1] || v[1] != v[2]))
            return uhpc_error_set(UHPC_EFORMAT,
                                  "%s: colour image (pixel %zu,%zu has R,G,B = %u,%u,%u); expected "
                                  "greyscale or RGB with three equal channels",
                                  path, x, y, v[0], v[1], v[2]);
        double g = v[0];
        if (hd->photo == PHOTOMETRIC_PALETTE)
            g = hd->bps == 8 ? hd->cmap[0][v[0]] / 257.0 : hd->cmap[0][v[0]];
        else if (hd->photo == PHOTOMETRIC_MINISWHITE)
            g = maxv - g;
        dst[x] = (float)g;
    }
    return 0;
}

/* Every strip or tile inside the file: a cut file is named as such (libtiff would report a read
 * of a negative byte count as a huge unsigned one). */
static int tiff_check_extent(TIFF *t, const char *path)
{
    struct stat st;
    if (stat(path, &st) != 0)
        return 0;
    const uint64_t fsize = (uint64_t)st.st_size;
    const int tiled = TIFFIsTiled(t);
    const uint32_t n = tiled ? TIFFNumberOfTiles(t) : TIFFNumberOfStrips(t);
    uint32_t rps = 0;
    if (!tiled)
        TIFFGetFieldDefaulted(t, TIFFTAG_ROWSPERSTRIP, &rps);
    for (uint32_t k = 0; k < n; k++) {
        uint64_t off = TIFFGetStrileOffset(t, k), cnt = TIFFGetStrileByteCount(t, k);
        if (cnt == 0 || (off <= fsize && cnt <= fsize - off))
            continue;
        if (tiled)
            return uhpc_error_set(UHPC_EFORMAT,
                                  "%s: truncated file: tile %u of %u lies at bytes %llu..%llu, "
                                  "but the file has %llu bytes",
                                  path, k, n, (unsigned long long)off,
                                  (unsigned long long)(off + cnt - 1), (unsigned long long)fsize);
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: truncated file: the strip of rows %llu.. (strip %u of %u) lies "
                              "at bytes %llu..%llu, but the file has %llu bytes",
                              path, (unsigned long long)k * rps, k, n, (unsigned long long)off,
                              (unsigned long long)(off + cnt - 1), (unsigned long long)fsize);
    }
    return 0;
}

static int tiff_read(const char *path, int page, uhpc_image *img, uhpc_image_info *info)
{
    tiff_quiet();
    TIFF *t = TIFFOpen(path, "r");
    if (!t)
        return uhpc_error_set(UHPC_EFORMAT, "%s: unreadable TIFF (damaged or cut short?): %s", path,
                              tiff_reason());
    tiff_hdr hd;
    unsigned char *buf = NULL;
    const int pages = (int)TIFFNumberOfDirectories(t);
    if (page >= pages) {
        uhpc_error_set(UHPC_ERANGE, "%s: page %d asked for, but the file has %d page%s (0..%d)",
                       path, page, pages, pages == 1 ? "" : "s", pages - 1);
        goto fail;
    }
    if (page > 0 && !TIFFSetDirectory(t, (tdir_t)page)) {
        uhpc_error_set(UHPC_EFORMAT, "%s: unreadable page %d: %s", path, page, tiff_reason());
        goto fail;
    }
    if (tiff_header(t, path, &hd))
        goto fail;
    if (info) {
        info->width = hd.w;
        info->height = hd.h;
        info->bits = hd.bps;
        info->pixel_size_um = tiff_pixel_size_um(t, info);
        snprintf(info->format, sizeof info->format, "tiff");
        info->pages = pages;
        info->page = page;
    }
    if (!img) {
        TIFFClose(t);
        return 0;
    }
    if (tiff_check_extent(t, path) || uhpc_image_alloc(img, hd.w, hd.h, hd.bps))
        goto fail;
    {
        uhpc_image_info pi;
        memset(&pi, 0, sizeof pi);
        img->pixel_size_um = tiff_pixel_size_um(t, &pi);
        img->dpi = pi.dpi;
        memcpy(img->pixel_size_source, pi.pixel_size_source, sizeof img->pixel_size_source);
        img->page = page;
    }
    if (TIFFIsTiled(t)) {
        uint32_t tw = 0, th = 0;
        TIFFGetField(t, TIFFTAG_TILEWIDTH, &tw);
        TIFFGetField(t, TIFFTAG_TILELENGTH, &th);
        tmsize_t ts = TIFFTileSize(t);
        if (tw == 0 || th == 0 || ts <= 0) {
            uhpc_error_set(UHPC_EFORMAT, "%s: bad tile geometry", path);
            goto fail;
        }
        /* tile sides are multiples of 16 (TIFF 6.0, section 15), so a tile past the image
         * rounded up to 16 pixels is padding only; the header size check bounds the image, not
         * the tile buffer (a 5 x 6 image of 16 x 8208 tiles of 64257 samples asked 8.4 GB) */
        const uint64_t wpad = ((uint64_t)hd.w + 15) / 16 * 16,
                       hpad = ((uint64_t)hd.h + 15) / 16 * 16;
        if (tw > wpad || th > hpad) {
            uhpc_error_set(UHPC_EFORMAT,
                           "%s: tiles of %u x %u pixels for an image of %u x %u; expected tiles "
                           "no larger than the image rounded up to 16 pixels",
                           path, tw, th, hd.w, hd.h);
            goto fail;
        }
        buf = malloc((size_t)ts);
        if (!buf) {
            uhpc_error_set(UHPC_ENOMEM, "%s: out of memory for a tile", path);
            goto fail;
        }
        size_t rowb = (size_t)ts / th;
        for (uint32_t ty = 0; ty < hd.h; ty += th)
            for (uint32_t tx = 0; tx < hd.w; tx += tw) {
                if (TIFFReadTile(t, buf, tx, ty, 0, 0) < 0) {
                    uhpc_error_set(UHPC_EFORMAT, "%s: truncated or corrupt tile at %u,%u: %s", path,
                                   tx, ty, tiff_reason());
                    goto fail;
                }
                for (uint32_t r = 0; r < th && ty + r < hd.h; r++) {
                    size_t n = tw < hd.w - tx ? tw : hd.w - tx;
                    if (tiff_row(&hd, buf + r * rowb, n, img->data + (size_t)(ty + r) * hd.w + tx,
                                 path, ty + r))
                        goto fail;
                }
            }
    } else {
        uint32_t rps = hd.h;
        TIFFGetFieldDefaulted(t, TIFFTAG_ROWSPERSTRIP, &rps);
        if (rps == 0 || rps > hd.h)
            rps = hd.h;
        tmsize_t ss = TIFFStripSize(t);
        size_t rowb = (size_t)TIFFScanlineSize(t);
        if (ss <= 0 || rowb == 0) {
            uhpc_error_set(UHPC_EFORMAT, "%s: bad strip geometry", path);
            goto fail;
        }
        /* Strips are decoded in parallel, one libtiff handle per thread (a TIFF handle is not
         * thread-safe; separate handles on one file are): deflate decoding of a 64 Mpx mosaic
         * is otherwise most of the read. The first failing strip in file order is reported. */
        const uint32_t ns = (hd.h + rps - 1) / rps;
        uint32_t bad = UINT32_MAX;
        int bad_code = 0;
        char bad_msg[1024] = "";
#pragma omp parallel if (ns >= 8)
        {
            tiff_msg[0] = 0;
            TIFF *tt = TIFFOpen(path, "r");
            if (tt && page > 0 && !TIFFSetDirectory(tt, (tdir_t)page)) {
                TIFFClose(tt);
                tt = NULL;
            }
            unsigned char *b = malloc((size_t)ss);
#pragma omp for schedule(dynamic, 8)
            for (uint32_t s = 0; s < ns; s++) {
                uint32_t y = s * rps, rows = rps < hd.h - y ? rps : hd.h - y;
                int err = 0;
                if (!tt || !b)
                    err = uhpc_error_set(tt ? UHPC_ENOMEM : UHPC_EFORMAT,
                                         "%s: %s while reading the strips in parallel", path,
                                         tt ? "out of memory" : tiff_reason());
                tmsize_t want = (tmsize_t)(rows * rowb);
                tmsize_t got =
                    err ? 0 : TIFFReadEncodedStrip(tt, TIFFComputeStrip(tt, y, 0), b, want);
                if (!err && got < want)
                    err = uhpc_error_set(
                        UHPC_EFORMAT, "%s: truncated or corrupt data in the strip at row %u (%s)",
                        path, y, got < 0 ? tiff_reason() : "short strip");
                for (uint32_t r = 0; r < rows && !err; r++)
                    err = tiff_row(&hd, b + r * rowb, hd.w, img->data + (size_t)(y + r) * hd.w,
                                   path, y + r);
                if (err) {
#pragma omp critical(uhpc_tiff_read_error)
                    if (s < bad) {
                        bad = s;
                        bad_code = uhpc_error_code();
                        snprintf(bad_msg, sizeof bad_msg, "%s", uhpc_error_message());
                    }
                }
            }
            free(b);
            if (tt)
                TIFFClose(tt);
        }
        if (bad != UINT32_MAX) {
            uhpc_error_set(bad_code, "%s", bad_msg);
            goto fail;
        }
    }
    free(buf);
    TIFFClose(t);
    return 0;
fail:
    free(buf);
    if (img)
        uhpc_image_free(img);
    TIFFClose(t);
    return -1;
}

/* ---- PNG (libpng classic API: no gamma conversion, 16-bit kept) ---- */
typedef struct {
    char msg[256];
} png_err_ctx;

static void png_error_fn(png_structp p, png_const_charp m)
{
    png_err_ctx *c = png_get_error_ptr(p);
    snprintf(c->msg, sizeof c->msg, "%s", m);
    png_longjmp(p, 1);
}

static void png_warn_fn(png_structp p, png_const_charp m)
{
    (void)p;
    (void)m;
}

static int png_read(const char *path, uhpc_image *img, uhpc_image_info *info)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return open_error(path, FMT_MISSING);
    png_err_ctx ec = {{0}};
    png_structp p = png_create_read_struct(PNG_LIBPNG_VER_STRING, &ec, png_error_fn, png_warn_fn);
    png_infop pi = p ? png_create_info_struct(p) : NULL;
    unsigned char *volatile buf = NULL;
    png_bytep *volatile rows = NULL;
    if (!pi) {
        png_destroy_read_struct(&p, NULL, NULL);
        fclose(f);
        return uhpc_error_set(UHPC_ENOMEM, "%s: out of memory for libpng", path);
    }
    if (setjmp(png_jmpbuf(p))) {
        uhpc_error_set(UHPC_EFORMAT, "%s: unreadable PNG: %s", path, ec.msg);
        goto fail;
    }
    png_init_io(p, f);
    png_read_info(p, pi);
    png_uint_32 w = png_get_image_width(p, pi), h = png_get_image_height(p, pi);
    int ct = png_get_color_type(p, pi), bd = png_get_bit_depth(p, pi);
    if (w == 0 || h == 0) {
        uhpc_error_set(UHPC_EFORMAT, "%s: image has zero size", path);
        goto fail;
    }
    if (declared_size_check(path, "PNG", w, h, png_get_channels(p, pi) * bd / 8.0, 1032))
        goto fail;
    if (ct == PNG_COLOR_TYPE_PALETTE)
        png_set_palette_to_rgb(p);
    if (ct == PNG_COLOR_TYPE_GRAY && bd < 8)
        png_set_expand_gray_1_2_4_to_8(p);
    if (ct & PNG_COLOR_MASK_ALPHA)
        png_set_strip_alpha(p);
    if (bd == 16)
        png_set_swap(p);
    png_set_interlace_handling(p);
    png_read_update_info(p, pi);
    int ch = png_get_channels(p, pi);
    int bits = png_get_bit_depth(p, pi) == 16 ? 16 : 8;
    if (info) {
        info->width = w;
        info->height = h;
        info->bits = bits;
        info->pixel_size_um = 0;
        png_uint_32 rx, ry;
        int ut;
        if (png_get_pHYs(p, pi, &rx, &ry, &ut) && ut == PNG_RESOLUTION_METER && rx > 0) {
            info->pixel_size_um = 1e6 / rx;
            snprintf(info->pixel_size_source, sizeof info->pixel_size_source, "resolution");
        }
        snprintf(info->format, sizeof info->format, "png");
        info->pages = 1;
    }
    if (!img) {
        png_destroy_read_struct(&p, &pi, NULL);
        fclose(f);
        return 0;
    }
    size_t rowb = png_get_rowbytes(p, pi);
    buf = malloc(rowb * h);
    rows = malloc(sizeof(png_bytep) * h);
    if (!buf || !rows) {
        uhpc_error_set(UHPC_ENOMEM, "%s: out of memory decoding a %u x %u PNG", path, w, h);
        goto fail;
    }
    for (png_uint_32 y = 0; y < h; y++)
        rows[y] = buf + y * rowb;
    png_read_image(p, rows);
    if (uhpc_image_alloc(img, w, h, bits))
        goto fail;
    {
        png_uint_32 rx, ry;
        int ut;
        if (png_get_pHYs(p, pi, &rx, &ry, &ut) && ut == PNG_RESOLUTION_METER && rx > 0) {
            img->pixel_size_um = 1e6 / rx;
            snprintf(img->pixel_size_source, sizeof img->pixel_size_source, "resolution");
        }
    }
    for (png_uint_32 y = 0; y < h; y++)
        for (png_uint_32 x = 0; x < w; x++) {
            unsigned v[3];
            for (int c = 0; c < (ch >= 3 ? 3 : 1); c++)
                v[c] = bits == 8 ? rows[y][x * ch + c] : ((uint16_t *)rows[y])[x * ch + c];
            if (ch >= 3 && (v[0] != v[1] || v[1] != v[2])) {
                uhpc_error_set(UHPC_EFORMAT,
                               "%s: colour image (pixel %u,%u has R,G,B = %u,%u,%u); expected "
                               "greyscale or RGB with three equal channels",
                               path, x, y, v[0], v[1], v[2]);
                uhpc_image_free(img);
                goto fail;
            }
            img->data[(size_t)y * w + x] = (float)v[0];
        }
    png_destroy_read_struct(&p, &pi, NULL);
    free(rows);
    free(buf);
    fclose(f);
    return 0;
fail:
    png_destroy_read_struct(&p, &pi, NULL);
    free(rows);
    free(buf);
    fclose(f);
    return -1;
}

/* ---- BMP via stb_image (8-bit per channel) ---- */
/* stb_image reads uncompressed BMP only and zero-fills what a truncated file lacks, so the pixel
 * array the header declares (rows padded to 4 bytes, from the data offset) must be in the file. */
static int bmp_size_check(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return 0; /* stb_image reports it */
    unsigned char h[54] = {0};
    size_t n = fread(h, 1, sizeof h, f);
    fclose(f);
    uint32_t hsize = h[14] | h[15] << 8 | h[16] << 16 | (uint32_t)h[17] << 24;
    if (n < 26 || (hsize != 12 && n < 32))
        return uhpc_error_set(UHPC_EFORMAT, "%s: truncated BMP header (%zu bytes)", path, n);
    double w, hh, bpp, off = h[10] | h[11] << 8 | h[12] << 16 | (uint32_t)h[13] << 24;
    uint32_t comp = 0;
    if (hsize == 12) { /* OS/2 header: 16-bit sizes */
        w = h[18] | h[19] << 8;
        hh = h[20] | h[21] << 8;
        bpp = h[24] | h[25] << 8;
    } else {
        w = (int32_t)(h[18] | h[19] << 8 | h[20] << 16 | (uint32_t)h[21] << 24);
        hh = fabs((double)(int32_t)(h[22] | h[23] << 8 | h[24] << 16 | (uint32_t)h[25] << 24));
        bpp = h[28] | h[29] << 8;
        comp = h[30] | h[31] << 8 | h[32] << 16 | (uint32_t)h[33] << 24;
    }
    if (bpp != 1 && bpp != 4 && bpp != 8 && bpp != 16 && bpp != 24 && bpp != 32)
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: BMP of %.0f bits per pixel; expected 1, 4, 8, 16, 24 or 32",
                              path, bpp);
    if (comp == 1 || comp == 2 || !(w > 0) || !(hh > 0))
        return 0; /* compressed or empty: stb_image refuses it with its reason */
    struct stat st;
    if (stat(path, &st) != 0)
        return 0;
    double need = off + ceil(w * bpp / 32) * 4 * hh;
    if (need > (double)st.st_size)
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: truncated BMP: the header declares %.0f x %.0f pixels at %.0f "
                              "bits (%.0f bytes with the header) but the file has %lld bytes",
                              path, w, hh, bpp, need, (long long)st.st_size);
    return 0;
}

static int bmp_read(const char *path, uhpc_image *img, uhpc_image_info *info)
{
    int w, h, ch;
    if (!stbi_info(path, &w, &h, &ch))
        return uhpc_error_set(UHPC_EFORMAT, "%s: unreadable BMP: %s", path, stbi_failure_reason());
    if (w <= 0 || h <= 0)
        return uhpc_error_set(UHPC_EFORMAT, "%s: image has zero size", path);
    if (bmp_size_check(path))
        return -1;
    if (info) {
        info->width = (size_t)w;
        info->height = (size_t)h;
        info->bits = 8;
        info->pixel_size_um = 0;
        snprintf(info->format, sizeof info->format, "bmp");
        info->pages = 1;
    }
    if (!img)
        return 0;
    unsigned char *d = stbi_load(path, &w, &h, &ch, 0);
    if (!d)
        return uhpc_error_set(UHPC_EFORMAT, "%s: unreadable or truncated BMP: %s", path,
                              stbi_failure_reason());
    if (uhpc_image_alloc(img, (size_t)w, (size_t)h, 8)) {
        stbi_image_free(d);
        return -1;
    }
    for (size_t i = 0; i < (size_t)w * (size_t)h; i++) {
        const unsigned char *px = d + i * (size_t)ch;
        if (ch >= 3 && (px[0] != px[1] || px[1] != px[2])) {
            uhpc_error_set(UHPC_EFORMAT,
                           "%s: colour image (pixel %zu,%zu has R,G,B = %u,%u,%u); expected "
                           "greyscale or RGB with three equal channels",
                           path, i % (size_t)w, i / (size_t)w, px[0], px[1], px[2]);
            stbi_image_free(d);
            uhpc_image_free(img);
            return -1;
        }
        img->data[i] = px[0];
    }
    stbi_image_free(d);
    return 0;
}

/* ---- JPEG (libjpeg): grey, or colour whose chroma is neutral (a grey image saved as colour).
 * libjpeg's warnings (a truncated file, corrupt data) are errors: it would otherwise fill the
 * missing rows with grey and return an image. ---- */
typedef struct {
    struct jpeg_error_mgr pub;
    jmp_buf jb;
    char msg[JMSG_LENGTH_MAX];
} jpeg_err;

static void jpeg_error_exit(j_common_ptr c)
{
    jpeg_err *e = (jpeg_err *)c->err;
    if (!e->msg[0])
        (*c->err->format_message)(c, e->msg);
    longjmp(e->jb, 1);
}

static void jpeg_emit(j_common_ptr c, int level)
{
    if (level < 0)
        jpeg_error_exit(c);
}

/* chroma of a grey image is 128 up to rounding in the colour conversion and the DCT */
#define JPEG_GREY_TOL 2

static int jpeg_decode(const char *path, uhpc_image *img, uhpc_image_info *info)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return open_error(path, FMT_MISSING);
    struct jpeg_decompress_struct ci;
    jpeg_err je;
    memset(&je, 0, sizeof je);
    ci.err = jpeg_std_error(&je.pub);
    je.pub.error_exit = jpeg_error_exit;
    je.pub.emit_message = jpeg_emit;
    unsigned char *volatile row = NULL;
    volatile int have_img = 0;
    if (setjmp(je.jb)) {
        uhpc_error_set(UHPC_EFORMAT, "%s: unreadable or truncated JPEG: %s", path, je.msg);
        goto fail;
    }
    jpeg_create_decompress(&ci);
    jpeg_stdio_src(&ci, f);
    jpeg_read_header(&ci, TRUE);
    if (ci.image_width == 0 || ci.image_height == 0) {
        uhpc_error_set(UHPC_EFORMAT, "%s: image has zero size", path);
        goto fail;
    }
    if (ci.jpeg_color_space == JCS_GRAYSCALE)
        ci.out_color_space = JCS_GRAYSCALE;
    else if (ci.jpeg_color_space == JCS_YCbCr)
        ci.out_color_space = JCS_YCbCr;
    else if (ci.jpeg_color_space == JCS_RGB)
        ci.out_color_space = JCS_RGB;
    else {
        uhpc_error_set(UHPC_EFORMAT, "%s: CMYK/YCCK JPEG is not supported; expected greyscale",
                       path);
        goto fail;
    }
    double ps = 0;
    {
        memset(info, 0, sizeof *info);
        info->width = ci.image_width;
        info->height = ci.image_height;
        info->bits = 8;
        snprintf(info->format, sizeof info->format, "jpeg");
        info->pages = 1;
    }
    if (ci.saw_JFIF_marker && ci.X_density > 0) {
        if (ci.density_unit == 2)
            ps = 10000.0 / ci.X_density;
        else if (ci.density_unit == 1)
            ps = dpi_pixel_size(ci.X_density, info);
        if (ps > 0)
            snprintf(info->pixel_size_source, sizeof info->pixel_size_source, "resolution");
    }
    info->pixel_size_um = ps;
    if (!img) {
        jpeg_destroy_decompress(&ci);
        fclose(f);
        return 0;
    }
    jpeg_start_decompress(&ci);
    const size_t W = ci.output_width, H = ci.output_height, ch = (size_t)ci.output_components;
    row = malloc(W * ch);
    if (!row || uhpc_image_alloc(img, W, H, 8)) {
        if (!row)
            uhpc_error_set(UHPC_ENOMEM, "%s: out of memory decoding a %zu x %zu JPEG", path, W, H);
        goto fail;
    }
    have_img = 1;
    img->pixel_size_um = ps;
    img->dpi = info->dpi;
    memcpy(img->pixel_size_source, info->pixel_size_source, sizeof img->pixel_size_source);
    while (ci.output_scanline < ci.output_height) {
        size_t y = ci.output_scanline;
        JSAMPROW rp = row;
        jpeg_read_scanlines(&ci, &rp, 1);
        for (size_t x = 0; x < W; x++) {
            const unsigned char *px = row + x * ch;
            int v = px[0];
            if (ch == 3) {
                int d1 = ci.out_color_space == JCS_YCbCr ? px[1] - 128 : px[1] - px[0];
                int d2 = ci.out_color_space == JCS_YCbCr ? px[2] - 128 : px[2] - px[0];
                if (abs(d1) > JPEG_GREY_TOL || abs(d2) > JPEG_GREY_TOL) {
                    uhpc_error_set(UHPC_EFORMAT,
                                   "%s: colour JPEG (pixel %zu,%zu is not grey); expected "
                                   "greyscale",
                                   path, x, y);
                    goto fail;
                }
                if (ci.out_color_space == JCS_RGB)
                    v = (px[0] + px[1] + px[2] + 1) / 3;
            }
            img->data[y * W + x] = (float)v;
        }
    }
    jpeg_finish_decompress(&ci);
    jpeg_destroy_decompress(&ci);
    free(row);
    fclose(f);
    return 0;
fail:
    jpeg_destroy_decompress(&ci);
    free(row);
    if (have_img)
        uhpc_image_free(img);
    fclose(f);
    return -1;
}

/* the header's facts (dpi, pixel size source) also when only the pixels are asked for */
static int jpeg_read(const char *path, uhpc_image *img, uhpc_image_info *info)
{
    uhpc_image_info local;
    return jpeg_decode(path, img, info ? info : &local);
}

static int one_page(const char *path, const char *what, int page)
{
    if (page > 0)
        return uhpc_error_set(UHPC_ERANGE, "%s: page %d asked for, but a %s file has one page (0)",
                              path, page, what);
    return 0;
}

int uhpc_image_probe_page(const char *path, int page, uhpc_image_info *info)
{
    memset(info, 0, sizeof *info);
    if (page < 0)
        return uhpc_error_set(UHPC_ERANGE, "%s: page %d: expected >= 0", path, page);
    img_format f = sniff(path);
    switch (f) {
    case FMT_TIFF:
        return tiff_read(path, page, NULL, info);
    case FMT_PNG:
        return one_page(path, "PNG", page) ? -1 : png_read(path, NULL, info);
    case FMT_BMP:
        return one_page(path, "BMP", page) ? -1 : bmp_read(path, NULL, info);
    case FMT_JPEG:
        return one_page(path, "JPEG", page) ? -1 : jpeg_read(path, NULL, info);
    default:
        return open_error(path, f);
    }
}

int uhpc_image_read_page(const char *path, int page, uhpc_image *img)
{
    memset(img, 0, sizeof *img);
    if (page < 0)
        return uhpc_error_set(UHPC_ERANGE, "%s: page %d: expected >= 0", path, page);
    img_format f = sniff(path);
    switch (f) {
    case FMT_TIFF:
        return tiff_read(path, page, img, NULL);
    case FMT_PNG:
        return one_page(path, "PNG", page) ? -1 : png_read(path, img, NULL);
    case FMT_BMP:
        return one_page(path, "BMP", page) ? -1 : bmp_read(path, img, NULL);
    case FMT_JPEG:
        return one_page(path, "JPEG", page) ? -1 : jpeg_read(path, img, NULL);
    default:
        return open_error(path, f);
    }
}

int uhpc_image_probe(const char *path, uhpc_image_info *info)
{
    return uhpc_image_probe_page(path, 0, info);
}

int uhpc_image_read(const char *path, uhpc_image *img)
{
    return uhpc_image_read_page(path, 0, img);
}

/* ---- TIFF writers ---- */
static TIFF *tiff_create(const char *tmp, const char *path, size_t w, size_t h, int bits,
                         double pixel_size_um)
{
    tiff_quiet();
    int big = (double)w * h * (bits / 8) > 3.5e9;
    TIFF *t = TIFFOpen(tmp, big ? "w8" : "w");
    if (!t) {
        uhpc_error_set(UHPC_EIO, "%s: cannot create TIFF: %s", path, tiff_reason());
        return NULL;
    }
    TIFFSetField(t, TIFFTAG_IMAGEWIDTH, (uint32_t)w);
    TIFFSetField(t, TIFFTAG_IMAGELENGTH, (uint32_t)h);
    TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, (uint16_t)bits);
    TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, (uint16_t)1);
    TIFFSetField(t, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
    TIFFSetField(t, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
    TIFFSetField(t, TIFFTAG_SAMPLEFORMAT, SAMPLEFORMAT_UINT);
    if (TIFFIsCODECConfigured(COMPRESSION_ADOBE_DEFLATE)) {
        TIFFSetField(t, TIFFTAG_COMPRESSION, COMPRESSION_ADOBE_DEFLATE);
        TIFFSetField(t, TIFFTAG_PREDICTOR, PREDICTOR_HORIZONTAL);
    }
    TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, TIFFDefaultStripSize(t, 0));
    TIFFSetField(t, TIFFTAG_SOFTWARE, "uhpc");
    if (pixel_size_um > 0) {
        TIFFSetField(t, TIFFTAG_RESOLUTIONUNIT, RESUNIT_CENTIMETER);
        TIFFSetField(t, TIFFTAG_XRESOLUTION, (float)(10000.0 / pixel_size_um));
        TIFFSetField(t, TIFFTAG_YRESOLUTION, (float)(10000.0 / pixel_size_um));
    }
    return t;
}

/* Labels: deflate strips of 64 rows compressed in parallel with zlib (compress2 makes exactly
 * the zlib stream libtiff's Adobe Deflate codec stores per strip) and stored in order with
 * TIFFWriteRawStrip; no predictor (labels are runs, which deflate handles). Without the deflate
 * codec: uncompressed scanlines. */
int uhpc_labels_write_tiff(const char *path, const uint8_t *labels, size_t w, size_t h,
                           double pixel_size_um)
{
    enum { RPS = 64, GROUP = 256 };
    uhpc_out o;
    if (uhpc_out_begin(&o, path))
        return -1;
    TIFF *t = tiff_create(o.tmp_path, path, w, h, 8, pixel_size_um);
    if (!t) {
        uhpc_out_abort(&o);
        return -1;
    }
    int deflate = TIFFIsCODECConfigured(COMPRESSION_ADOBE_DEFLATE);
    if (deflate) {
        TIFFSetField(t, TIFFTAG_PREDICTOR, PREDICTOR_NONE);
        TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, (uint32_t)RPS);
    }
    int bad = 0, nomem = 0;
    if (!deflate) {
        for (size_t y = 0; y < h && !bad; y++)
            bad = TIFFWriteScanline(t, (void *)(labels + y * w), (uint32_t)y, 0) < 0;
    } else {
        const size_t ns = (h + RPS - 1) / RPS, raw = (size_t)RPS * w;
        const uLong cap = compressBound((uLong)raw);
        unsigned char *z = malloc((size_t)cap * GROUP);
        uLongf zl[GROUP];
        nomem = bad = !z;
        for (size_t g0 = 0; g0 < ns && !bad; g0 += GROUP) {
            size_t ng = ns - g0 < GROUP ? ns - g0 : GROUP;
            int zerr = 0;
#pragma omp parallel for schedule(dynamic, 1) reduction(| : zerr)
            for (size_t k = 0; k < ng; k++) {
                size_t y = (g0 + k) * RPS, rows = RPS < h - y ? RPS : h - y;
                zl[k] = cap;
                zerr |= compress2(z + k * cap, &zl[k], labels + y * w, (uLong)(rows * w),
                                  Z_DEFAULT_COMPRESSION) != Z_OK;
            }
            bad = zerr;
            for (size_t k = 0; k < ng && !bad; k++)
                bad = TIFFWriteRawStrip(t, (uint32_t)(g0 + k), z + k * cap, (tmsize_t)zl[k]) < 0;
        }
        free(z);
    }
    if (bad) {
        TIFFClose(t);
        uhpc_out_abort(&o);
        return nomem ? uhpc_error_set(UHPC_ENOMEM, "%s: out of memory", path)
                     : uhpc_error_set(UHPC_EIO, "%s: write failed: %s", path, tiff_reason());
    }
    TIFFClose(t);
    return uhpc_out_commit(&o);
}

int uhpc_image_write_tiff(const char *path, const uhpc_image *img)
{
    uhpc_out o;
    if (uhpc_out_begin(&o, path))
        return -1;
    int bits = img->bits == 16 ? 16 : 8;
    double maxv = bits == 16 ? 65535 : 255;
    TIFF *t = tiff_create(o.tmp_path, path, img->width, img->height, bits, img->pixel_size_um);
    if (!t) {
        uhpc_out_abort(&o);
        return -1;
    }
    void *row = malloc(img->width * (size_t)(bits / 8));
    if (!row) {
        TIFFClose(t);
        uhpc_out_abort(&o);
        return uhpc_error_set(UHPC_ENOMEM, "%s: out of memory", path);
    }
    for (size_t y = 0; y < img->height; y++) {
        const float *s = img->data + y * img->width;
        for (size_t x = 0; x < img->width; x++) {
            double v = floor(s[x] + 0.5);
            v = v < 0 ? 0 : v > maxv ? maxv : v;
            if (bits == 8)
                ((uint8_t *)row)[x] = (uint8_t)v;
            else
                ((uint16_t *)row)[x] = (uint16_t)v;
        }
        if (TIFFWriteScanline(t, row, (uint32_t)y, 0) < 0) {
            free(row);
            TIFFClose(t);
            uhpc_out_abort(&o);
            return uhpc_error_set(UHPC_EIO, "%s: write failed: %s", path, tiff_reason());
        }
    }
    free(row);
    TIFFClose(t);
    return uhpc_out_commit(&o);
}

int uhpc_image_write_tiff_float(const char *path, const uhpc_image *img)
{
    uhpc_out o;
    if (uhpc_out_begin(&o, path))
        return -1;
    TIFF *t = tiff_create(o.tmp_path, path, img->width, img->height, 32, img->pixel_size_um);
    if (!t) {
        uhpc_out_abort(&o);
        return -1;
    }
    TIFFSetField(t, TIFFTAG_SAMPLEFORMAT, SAMPLEFORMAT_IEEEFP);
    /* the horizontal predictor is for integers; floating-point data takes none (or predictor 3,
     * which ImageJ does not read) */
    if (TIFFIsCODECConfigured(COMPRESSION_ADOBE_DEFLATE))
        TIFFSetField(t, TIFFTAG_PREDICTOR, PREDICTOR_NONE);
    for (size_t y = 0; y < img->height; y++)
        if (TIFFWriteScanline(t, img->data + y * img->width, (uint32_t)y, 0) < 0) {
            TIFFClose(t);
            uhpc_out_abort(&o);
            return uhpc_error_set(UHPC_EIO, "%s: write failed: %s", path, tiff_reason());
        }
    TIFFClose(t);
    return uhpc_out_commit(&o);
}

int uhpc_labels_read_tiff(const char *path, uint8_t **labels, size_t *width, size_t *height)
{
    uhpc_image img;
    *labels = NULL;
    if (uhpc_image_read(path, &img))
        return -1;
    if (img.bits != 8) {
        uhpc_image_free(&img);
        return uhpc_error_set(UHPC_EFORMAT, "%s: label image must be 8-bit", path);
    }
    size_t n = img.width * img.height;
    *labels = malloc(n);
    if (!*labels) {
        uhpc_image_free(&img);
        return uhpc_error_set(UHPC_ENOMEM, "%s: out of memory", path);
    }
    for (size_t i = 0; i < n; i++)
        (*labels)[i] = (uint8_t)img.data[i];
    *width = img.width;
    *height = img.height;
    uhpc_image_free(&img);
    return 0;
}
