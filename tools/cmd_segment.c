/* uhpc segment IMAGE|DIR... --out DIR [options]   (paper Section 3.2, Eq. 1)
 * uhpc segment --synthetic OUT.tif [--size WxH] ...  (test / example images with known phases) */
#include "cli.h"
#include "uhpc/imaging.h"

#include <dirent.h>
#include <errno.h>
#include <getopt.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

static const char *segment_help =
    "usage: uhpc segment IMAGE|DIR... --out DIR [options]\n"
    "       uhpc segment --synthetic OUT.tif [--size WxH] [--seed N] [--bits 8|16]\n"
    "                    [--noise S] [--gradient G] [--scale F] [--fractions P,A,C]\n"
    "       uhpc segment --tiles DIR --grid RxC [--order O] [--start C] [--overlap F]\n"
    "                    [--pattern P [--first-index N]] [--stitch-crop X,Y,W,H] --out DIR\n"
    "                    (a tile set: stitched in memory as uhpc stitch does, then segmented;\n"
    "                    the uncovered border of the mosaic is left out of the analysis)\n\n"
    "Segments BSE-SEM images of polished concrete sections into pore/crack, aggregate, hydrated\n"
    "matrix and unhydrated clinker (paper Section 3.2) and reports the relative clinker content "
    "of\n"
    "the binder x = A_clinker / (A - A_aggregate) (Eq. 1). Steps: non-local means denoising, FFT\n"
    "band-pass (ImageJ semantics), exact k-means on the grey-level histogram, 8-connected "
    "particle\n"
    "analysis (small particles count as matrix), area fractions.\n\n"
    "input: 8/16-bit grey TIFF (striped/tiled, BigTIFF, any page), JPEG, PNG, BMP; RGB with\n"
    "equal channels is grey. A directory means all *.tif/*.tiff/*.jpg/*.jpeg/*.png/*.bmp in it\n"
    "(batch). Several images write one sub-folder each plus DIR/segment.csv. The pixel size is\n"
    "read from FEI/Thermo Fisher and Zeiss SEM tags, else the resolution tags; a resolution in\n"
    "dpi below 2540 (print or screen) is no pixel size and is ignored with a warning.\n\n"
    "options:\n"
    "  --out DIR              output folder (created; required): segment.json, labels.tif,\n"
    "                         overlay.png, histogram.png, particles.csv\n"
    "  --sigma S|auto         noise sigma in the image's grey units (default 20 grey levels of\n"
    "                         8 bit scaled to the depth: 5140 in 16-bit); auto = Immerkaer\n"
    "  --nlm fiji|ipol|off    NLM weight: FIJI plugin (default), IPOL exponential, or no "
    "denoising\n"
    "  --smoothing F          NLM smoothing factor, multiplies h (default 1)\n"
    "  --bandpass S:L|off     remove structures below S and above L px (default 3 and 0.625 x\n"
    "                         the longer image side: the paper's 5000 of 8000 px)\n"
    "  --paper                the paper's exact settings: sigma 20, band-pass 3:5000 px\n"
    "  --mask FILE            analyse only the nonzero pixels of FILE (same size as the image)\n"
    "  --roi X,Y,W,H          analyse only this rectangle (px)\n"
    "  --exclude-value V      leave pixels of input value V out (e.g. 0 for a black border)\n"
    "  --material concrete|paste  paste: no aggregate (default phases pore,matrix...,clinker;\n"
    "                         an aggregate cluster warns)\n"
    "  --save LIST            also write denoised,bandpassed (float TIFF), quantized (the grey\n"
    "                         levels k-means sees); labels.tif is always written; or all\n"
    "  --no-autoscale         do not stretch the band-passed image to the full grey range\n"
    "  --saturation PCT       autoscale saturation, total percent (default 1 = 0.5 % per tail)\n"
    "  --clusters K           k-means clusters (default 4)\n"
    "  --phases LIST          phase of each cluster, darkest first (default for 4:\n"
    "                         pore,aggregate,matrix,clinker)\n"
    "  --min-particle N[px|um2]  drop smaller particles (default 10 px; um2 needs the pixel size)\n"
    "  --exclude-edges        particles touching the border are not listed (still in the\n"
    "                         fractions)\n"
    "  --max-particle N[px|um2]  larger particles are not listed (still in the fractions)\n"
    "  --pixel-size-um P      pixel size in um (overrides the SEM and resolution tags)\n"
    "  --page N               page of a multi-page TIFF, 0 = the first (default 0; a note says\n"
    "                         when a file has more)\n"
    "  --device cpu|gpu|auto  where the steps run (default auto: gpu when available); gpu keeps\n"
    "                         the image on the GPU from NLM to particle analysis (k-means stays\n"
    "                         on the CPU)\n"
    "  --png-level N          zlib level of overlay.png, 0..9 (default 1: fast; 9 smallest)\n"
    "  --threads N            worker threads, 1 .. the machine's cores (default: all cores)\n"
    "  --memory-budget SIZE   refuse images needing more (default 80 % of RAM; e.g. 4G)\n"
    "  --json                 print segment.json (an array in batch mode) on stdout\n"
    "  --quiet                no progress output (the step lines with elapsed time on stderr)\n"
    "\n"
    "synthetic images (--synthetic OUT.tif writes a BSE-like test image with known phase areas\n"
    "and OUT.truth.json beside it; nothing is segmented):\n"
    "  --synthetic FILE       the TIFF to write\n"
    "  --size WxH             image size in px, 16 .. 65536 a side (default 1024x1024)\n"
    "  --seed N               random seed (default 1); same seed, same image\n"
    "  --bits 8|16            grey depth (default 8)\n"
    "  --noise S              Gaussian noise sigma, 0 .. 255 grey levels of 8 bit (default 20)\n"
    "  --gradient G           peak-to-peak brightness gradient, -255 .. 255 grey levels of 8 bit\n"
    "                         (default 30)\n"
    "  --scale F              feature size multiplier, > 0 (default 1.5: aggregate radii\n"
    "                         18..45 px)\n"
    "  --fractions P,A,C      target area fractions of pore, aggregate and clinker, each >= 0,\n"
    "                         summing below 1 (default 0.02,0.30,0.10; the rest is matrix)\n"
    "\n"
    "tile sets (--tiles DIR or TileConfiguration.txt: stitched in memory as uhpc stitch does,\n"
    "docs/stitch.md; OUTDIR also gets stitch.json):\n"
    "  --tiles DIR|FILE       folder of the tiles, or a FIJI TileConfiguration.txt\n"
    "  --grid RxC             rows x columns (required for a folder)\n"
    "  --order O              row | column | snake-row | snake-column (default snake-row)\n"
    "  --start C              corner of the first tile: top-left (default), top-right,\n"
    "                         bottom-left, bottom-right\n"
    "  --overlap F[,FY]       overlap fraction of the tile size in x (and y) (default 0.2)\n"
    "  --pattern P            tile file names, {i}/{ii}/{iii}... = zero-padded index\n"
    "  --first-index N        index of the first tile for --pattern (default 1)\n"
    "  --stitch-crop X,Y,W,H  keep this rectangle of the mosaic, px (uhpc stitch --crop;\n"
    "                         default: the whole mosaic)\n\n"
    "example:\n"
    "  uhpc segment --synthetic example.tif --size 1024x1024 --seed 1\n"
    "  uhpc segment example.tif --out seg --bandpass 3:300 && cat seg/segment.json\n";

typedef struct {
    uhpc_pathlist files;
    char dirs[64][4096];
    int ndirs;
} cleanup;

static void cleanup_run(cleanup *c)
{
    for (size_t i = c->files.n; i-- > 0;)
        unlink(c->files.path[i]);
    for (int i = c->ndirs; i-- > 0;)
        rmdir(c->dirs[i]);
}

static int make_dir(cleanup *c, const char *d)
{
    struct stat st;
    if (stat(d, &st) == 0) {
        if (!S_ISDIR(st.st_mode))
            return uhpc_error_set(UHPC_EINVAL, "--out %s: exists and is not a directory", d);
        return 0;
    }
    if (uhpc_mkdir_p(d))
        return -1;
    if (c->ndirs < 64)
        snprintf(c->dirs[c->ndirs++], sizeof c->dirs[0], "%s", d);
    return 0;
}

static int has_image_ext(const char *n)
{
    const char *e = strrchr(n, '.');
    return e && (!strcasecmp(e, ".tif") || !strcasecmp(e, ".tiff") || !strcasecmp(e, ".png") ||
                 !strcasecmp(e, ".bmp") || !strcasecmp(e, ".jpg") || !strcasecmp(e, ".jpeg"));
}

/* progress of long runs: a line on stderr as each step starts, with the time since the image's
 * start (--quiet: none) */
typedef struct {
    const char *image;
    double t0;
} step_ctx;

static void step_line(void *ctx, const char *step)
{
    const step_ctx *c = ctx;
    if (!uhpc_quiet)
        fprintf(stderr, "uhpc segment: %s: %s (%.1f s elapsed)\n", c->image, step,
                uhpc_now() - c->t0);
}

static int cmp_str(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

/* Expand directories into their image files (sorted). */
static int collect(char **args, int nargs, char ***list, size_t *n)
{
    size_t cap = 16, m = 0;
    char **l = malloc(cap * sizeof *l);
    if (!l)
        return uhpc_error_set(UHPC_ENOMEM, "out of memory");
    for (int i = 0; i < nargs; i++) {
        struct stat st;
        if (stat(args[i], &st) != 0) {
            for (size_t k = 0; k < m; k++)
                free(l[k]);
            free(l);
            return uhpc_error_set(errno == ENOENT ? UHPC_ENOTFOUND : UHPC_EIO,
                                  "%s: cannot open: %s", args[i], strerror(errno));
        }
        size_t first = m;
        if (S_ISDIR(st.st_mode)) {
            DIR *d = opendir(args[i]);
            struct dirent *e;
            while (d && (e = readdir(d))) {
                if (e->d_name[0] == '.' || !has_image_ext(e->d_name))
                    continue;
                if (m == cap) {
                    cap *= 2;
                    l = realloc(l, cap * sizeof *l);
                }
                size_t len = strlen(args[i]) + strlen(e->d_name) + 2;
                l[m] = malloc(len);
                snprintf(l[m++], len, "%s/%s", args[i], e->d_name);
            }
            if (d)
                closedir(d);
            qsort(l + first, m - first, sizeof *l, cmp_str);
            if (m == first) {
                for (size_t k = 0; k < m; k++)
                    free(l[k]);
                free(l);
                return uhpc_error_set(
                    UHPC_ENOTFOUND, "%s: directory holds no .tif/.tiff/.jpg/.jpeg/.png/.bmp image",
                    args[i]);
            }
        } else {
            if (m == cap) {
                cap *= 2;
                l = realloc(l, cap * sizeof *l);
            }
            l[m++] = strdup(args[i]);
        }
    }
    *list = l;
    *n = m;
    return 0;
}

static void stem_of(const char *path, char *out, size_t n)
{
    const char *b = strrchr(path, '/');
    b = b ? b + 1 : path;
    snprintf(out, n, "%s", b);
    char *e = strrchr(out, '.');
    if (e && e != out)
        *e = 0;
}

static int parse_particle_size(const char *opt, const char *s, double *px, double *um2)
{
    char *end;
    double v = strtod(s, &end);
    if (end == s || !(v >= 0))
        return uhpc_error_set(UHPC_EINVAL, "%s \"%s\": expected N, Npx or Num2", opt, s);
    if (!*end || !strcmp(end, "px"))
        *px = v, *um2 = 0;
    else if (!strcmp(end, "um2") || !strcmp(end, "um^2") || !strcmp(end, "\xc2\xb5m2"))
        *um2 = v > 0 ? v : 0, *px = 0;
    else
        return uhpc_error_set(UHPC_EINVAL, "%s \"%s\": unit must be px or um2", opt, s);
    return 0;
}

/* cement paste without aggregate: pore, matrix (all middle clusters), clinker */
static void paste_phases(int k, uint8_t *ph)
{
    for (int q = 0; q < k; q++)
        ph[q] = UHPC_SEG_MATRIX;
    ph[k - 1] = UHPC_SEG_CLINKER;
    if (k >= 3)
        ph[0] = UHPC_SEG_PORE;
}

/* the phase sanity checks and parameter warnings: stderr (also with --quiet) and JSON */
static void print_warnings(const char *image, const uhpc_segment_result *r)
{
    for (int k = 0; k < r->nwarnings; k++)
        fprintf(stderr, "uhpc segment: warning: %s: %s\n", image, r->warning[k]);
}

static int synthetic(const char *out, const char *size, uhpc_synthetic_params *sp, int json)
{
    if (size && sscanf(size, "%zux%zu", &sp->width, &sp->height) != 2)
        return uhpc_error_set(UHPC_EINVAL, "--size \"%s\": expected WxH", size);
    uhpc_image img;
    double fr[UHPC_SEG_NPHASES];
    if (uhpc_image_synthetic(sp, &img, NULL, fr))
        return -1;
    int rc = uhpc_image_write_tiff(out, &img);
    uhpc_image_free(&img);
    if (rc)
        return -1;
    json_t *o = json_object(), *af = json_object();
    json_object_set_new(o, "image", json_string(out));
    json_object_set_new(o, "width", json_integer((json_int_t)sp->width));
    json_object_set_new(o, "height", json_integer((json_int_t)sp->height));
    json_object_set_new(o, "bits", json_integer(sp->bits));
    json_object_set_new(o, "seed", json_integer((json_int_t)sp->seed));
    json_object_set_new(o, "noise_sigma", json_real(sp->noise_sigma * (sp->bits == 16 ? 257 : 1)));
    json_object_set_new(o, "gradient", json_real(sp->gradient * (sp->bits == 16 ? 257 : 1)));
    for (int k = 0; k < UHPC_SEG_NPHASES; k++)
        json_object_set_new(af, uhpc_seg_phase_names[k], json_real(fr[k]));
    json_object_set_new(o, "area_fraction", af);
    json_object_set_new(o, "clinker_ratio",
                        json_real(fr[UHPC_SEG_CLINKER] / (1.0 - fr[UHPC_SEG_AGGREGATE])));
    char *t = json_dumps(o, JSON_INDENT(2) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(10));
    json_decref(o);
    char tp[4096];
    snprintf(tp, sizeof tp, "%s", out);
    char *dot = strrchr(tp, '.');
    if (dot && !strchr(dot, '/'))
        *dot = 0;
    strncat(tp, ".truth.json", sizeof tp - strlen(tp) - 1);
    size_t len = strlen(t);
    rc = uhpc_write_file_atomic(tp, t, len);
    if (!rc) {
        if (json)
            puts(t);
        else if (!uhpc_quiet)
            printf("%s: %zu x %zu synthetic image, true clinker ratio %.5f (%s)\n", out, sp->width,
                   sp->height, fr[UHPC_SEG_CLINKER] / (1.0 - fr[UHPC_SEG_AGGREGATE]), tp);
    } else
        unlink(out);
    free(t);
    return rc;
}

/* --device gpu without a GPU is an error before anything is written */
static int resolve_devices(const uhpc_segment_params *p)
{
    uhpc_device dev;
    if (p->do_nlm && uhpc_device_resolve(p->nlm.device, "nlm", &dev))
        return -1;
    if (p->do_bandpass && uhpc_device_resolve(p->bandpass.device, "bandpass", &dev))
        return -1;
    return 0;
}

/* --tiles DIR --grid RxC: stitch in memory (uhpc stitch's library), segment the mosaic, write
 * the segment outputs and stitch.json; TileConfiguration*.txt as DIR uses its positions. */
static int segment_tiles(const char *cmd, const char *tiles, const uhpc_stitch_layout *lay,
                         const char *pattern, int first_index, const long crop[4], const char *out,
                         const uhpc_segment_params *p_in, int json, const uhpc_image *maskimg)
{
    uhpc_segment_params pp = *p_in, *p = &pp;
    uint8_t *cover = NULL;
    uhpc_tileset ts;
    memset(&ts, 0, sizeof ts);
    const char *base = strrchr(tiles, '/');
    base = base ? base + 1 : tiles;
    int config = !strncmp(base, "TileConfiguration", 17);
    if (!config && !(lay->rows > 0 && lay->cols > 0))
        return uhpc_cli_usage_error(cmd,
                                    "--tiles %s needs --grid ROWSxCOLS (or a "
                                    "TileConfiguration.txt)",
                                    tiles);
    if (config ? uhpc_tileset_from_config(&ts, tiles)
               : uhpc_tileset_from_dir(&ts, lay, tiles, pattern, first_index))
        return uhpc_cli_fail(cmd);
    uhpc_stitch_params sp;
    uhpc_stitch_defaults(&sp);
    memcpy(sp.crop, crop, sizeof sp.crop);
    uhpc_stitch_result sr;
    memset(&sr, 0, sizeof sr);
    uhpc_image img;
    memset(&img, 0, sizeof img);
    uhpc_segment_result r;
    int rc = -1, have_r = 0;
    char *sj = NULL;
    step_ctx sc = {ts.source, uhpc_now()};
    pp.on_step = step_line;
    pp.on_step_ctx = &sc;
    step_line(&sc, "stitch: registering the tile pairs");
    if (uhpc_stitch_register(&ts, &sp, &sr) ||
        (step_line(&sc, "stitch: placing the tiles"), uhpc_stitch_place(&ts, &sp, &sr))) {
        if (sr.layout_suspect && ts.rows > 0)
            uhpc_stitch_suggest_layouts(&ts, lay, &sp);
        goto fail;
    }
    if (uhpc_segment_check_memory(ts.source, sr.width, sr.height, p) ||
        (step_line(&sc, "stitch: fusing the mosaic"), uhpc_stitch_fuse_image(&ts, &sp, &sr, &img)))
        goto fail;
    if (maskimg && (maskimg->width != sr.width || maskimg->height != sr.height)) {
        uhpc_error_set(UHPC_EINVAL, "--mask: %zu x %zu pixels, but the mosaic of %s is %zu x %zu",
                       maskimg->width, maskimg->height, ts.source, sr.width, sr.height);
        goto fail;
    }
    /* the uncovered border of the mosaic (value 0 from the fusion) is no phase: it joins any
     * --mask given (same size as the mosaic) */
    cover = malloc(sr.width * sr.height);
    if (!cover) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory for the mosaic coverage");
        goto fail;
    }
    uhpc_stitch_coverage(&ts, &sr, cover);
    if (p->mask)
        for (size_t i = 0; i < sr.width * sr.height; i++)
            cover[i] = cover[i] && p->mask[i];
    p->mask = cover;
    if (uhpc_segment(&img, p, &r))
        goto fail;
    have_r = 1;
    print_warnings(ts.source, &r);
    step_line(&sc, "writing");
    if (uhpc_mkdir_p(out) || uhpc_segment_write(out, ts.source, &img, p, &r, NULL))
        goto fail;
    sj = uhpc_stitch_json(&ts, &sp, &sr);
    char path[4200];
    snprintf(path, sizeof path, "%s/stitch.json", out);
    if (!sj || uhpc_write_file_atomic(path, sj, strlen(sj)))
        goto fail;
    if (json) {
        char *js = uhpc_segment_json(ts.source, p, &r);
        puts(js);
        free(js);
    } else if (!uhpc_quiet)
        printf("%s: %zu tiles stitched to %zu x %zu px (link residual mean %.3f px); clinker "
               "ratio x = %.4f -> %s/\n",
               ts.source, ts.n, sr.width, sr.height, sr.residual_mean, r.clinker_ratio, out);
    rc = 0;
fail:
    free(sj);
    free(cover);
    if (have_r)
        uhpc_segment_result_free(&r);
    uhpc_image_free(&img);
    uhpc_stitch_result_free(&sr);
    uhpc_tileset_free(&ts);
    return rc ? uhpc_cli_fail(cmd) : 0;
}

int uhpc_cmd_segment(int argc, char **argv)
{
    const char *cmd = "segment";
    uhpc_segment_params p;
    uhpc_segment_defaults(&p);
    uhpc_synthetic_params sp;
    uhpc_synthetic_defaults(&sp);
    const char *out = NULL, *phases = NULL, *synth = NULL, *size = NULL;
    int json = 0;
    static const struct option opts[] = {{"out", required_argument, 0, 'o'},
                                         {"sigma", required_argument, 0, 's'},
                                         {"nlm", required_argument, 0, 'n'},
                                         {"smoothing", required_argument, 0, 'f'},
                                         {"bandpass", required_argument, 0, 'b'},
                                         {"no-autoscale", no_argument, 0, 'A'},
                                         {"saturation", required_argument, 0, 'S'},
                                         {"clusters", required_argument, 0, 'k'},
                                         {"phases", required_argument, 0, 'P'},
                                         {"min-particle", required_argument, 0, 'm'},
                                         {"pixel-size-um", required_argument, 0, 'p'},
                                         {"device", required_argument, 0, 'd'},
                                         {"threads", required_argument, 0, 't'},
                                         {"png-level", required_argument, 0, 'L'},
                                         {"memory-budget", required_argument, 0, 'M'},
                                         {"synthetic", required_argument, 0, 'Y'},
                                         {"size", required_argument, 0, 'z'},
                                         {"seed", required_argument, 0, 'e'},
                                         {"bits", required_argument, 0, 'B'},
                                         {"noise", required_argument, 0, 'N'},
                                         {"gradient", required_argument, 0, 'g'},
                                         {"scale", required_argument, 0, 'c'},
                                         {"fractions", required_argument, 0, 'F'},
                                         {"tiles", required_argument, 0, 'T'},
                                         {"grid", required_argument, 0, 'G'},
                                         {"order", required_argument, 0, 'O'},
                                         {"start", required_argument, 0, 'W'},
                                         {"overlap", required_argument, 0, 'V'},
                                         {"paper", no_argument, 0, 'X'},
                                         {"exclude-edges", no_argument, 0, 'x'},
                                         {"max-particle", required_argument, 0, 'u'},
                                         {"mask", required_argument, 0, 'K'},
                                         {"roi", required_argument, 0, 'R'},
                                         {"exclude-value", required_argument, 0, 'E'},
                                         {"material", required_argument, 0, 'a'},
                                         {"save", required_argument, 0, 'v'},
                                         {"stitch-crop", required_argument, 0, 'C'},
                                         {"pattern", required_argument, 0, 'Q'},
                                         {"first-index", required_argument, 0, 'I'},
                                         {"page", required_argument, 0, 'H'},
                                         {"json", no_argument, 0, 'j'},
                                         {"quiet", no_argument, 0, 'q'},
                                         {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    optind = 1;
    int c;
    long lv;
    double dv;
    /* tile sets: segment the in-memory mosaic of uhpc stitch (docs/stitch.md) */
    const char *tiles = NULL, *pattern = NULL, *mask_path = NULL;
    int first_index = 1, paper = 0, sigma_given = 0, bandpass_given = 0, page = 0, page_given = 0;
    long stitch_crop[4] = {0, 0, 0, 0};
    uhpc_stitch_layout lay;
    uhpc_stitch_layout_defaults(&lay);
    while ((c = getopt_long(argc, argv, "o:hq", opts, NULL)) != -1) {
        switch (c) {
        case 'T':
            tiles = optarg;
            break;
        case 'G':
            if (uhpc_stitch_parse_grid(optarg, &lay.rows, &lay.cols))
                return uhpc_cli_fail(cmd);
            break;
        case 'O':
            if (uhpc_stitch_parse_order(optarg, &lay.order))
                return uhpc_cli_fail(cmd);
            break;
        case 'W':
            if (uhpc_stitch_parse_corner(optarg, &lay.start))
                return uhpc_cli_fail(cmd);
            break;
        case 'V':
            if (uhpc_cli_double("--overlap", optarg, &dv))
                return uhpc_cli_fail(cmd);
            if (!(dv > 0 && dv < 1))
                return uhpc_cli_usage_error(cmd, "--overlap %g: expected a fraction in (0, 1)", dv);
            lay.overlap_x = lay.overlap_y = dv;
            break;
        case 'o':
            out = optarg;
            break;
        case 'X':
            paper = 1;
            break;
        case 'x':
            p.exclude_edges = 1;
            break;
        case 'u':
            if (parse_particle_size("--max-particle", optarg, &p.max_particle_px,
                                    &p.max_particle_um2))
                return uhpc_cli_fail(cmd);
            break;
        case 'K':
            mask_path = optarg;
            break;
        case 'H':
            if (uhpc_cli_long_in("--page", optarg, 0, 65535, &lv))
                return uhpc_cli_fail(cmd);
            page = (int)lv;
            page_given = 1;
            break;
        case 'R':
        case 'C': {
            long v[4];
            char tail;
            const char *on = c == 'R' ? "--roi" : "--stitch-crop";
            if (sscanf(optarg, "%ld,%ld,%ld,%ld%c", &v[0], &v[1], &v[2], &v[3], &tail) != 4 ||
                v[0] < 0 || v[1] < 0 || v[2] <= 0 || v[3] <= 0)
                return uhpc_cli_usage_error(cmd, "%s \"%s\": expected X,Y,W,H (pixels, W, H > 0)",
                                            on, optarg);
            memcpy(c == 'R' ? p.roi : stitch_crop, v, sizeof v);
            break;
        }
        case 'E':
            if (uhpc_cli_double("--exclude-value", optarg, &p.exclude_value))
                return uhpc_cli_fail(cmd);
            p.exclude_value_set = 1;
            break;
        case 'a':
            if (!strcmp(optarg, "paste"))
                p.no_aggregate = 1;
            else if (!strcmp(optarg, "concrete"))
                p.no_aggregate = 0;
            else
                return uhpc_cli_usage_error(cmd, "--material \"%s\": expected concrete or paste",
                                            optarg);
            break;
        case 'v': {
            char buf[256];
            snprintf(buf, sizeof buf, "%s", optarg);
            for (char *sv = NULL, *t = strtok_r(buf, ",", &sv); t; t = strtok_r(NULL, ",", &sv)) {
                if (!strcmp(t, "denoised"))
                    p.save |= UHPC_SEG_SAVE_DENOISED;
                else if (!strcmp(t, "bandpassed"))
                    p.save |= UHPC_SEG_SAVE_BANDPASSED;
                else if (!strcmp(t, "quantized"))
                    p.save |= UHPC_SEG_SAVE_QUANTIZED;
                else if (!strcmp(t, "all"))
                    p.save |=
                        UHPC_SEG_SAVE_DENOISED | UHPC_SEG_SAVE_BANDPASSED | UHPC_SEG_SAVE_QUANTIZED;
                else if (strcmp(t, "labels")) /* labels.tif is always written */
                    return uhpc_cli_usage_error(cmd,
                                                "--save \"%s\": expected a list of denoised, "
                                                "bandpassed, quantized, labels (or all)",
                                                t);
            }
            break;
        }
        case 'Q':
            pattern = optarg;
            break;
        case 'I':
            if (uhpc_cli_long("--first-index", optarg, &lv))
                return uhpc_cli_fail(cmd);
            if (lv < 0)
                return uhpc_cli_usage_error(cmd, "--first-index %ld: must be >= 0", lv);
            first_index = (int)lv;
            break;
        case 's':
            if (!strcmp(optarg, "auto")) {
                p.sigma_auto = 1;
                break;
            }
            /* grey levels of a 16-bit image at most */
            if (uhpc_cli_double_in("--sigma", optarg, 0, 1, 65535, "grey levels", &p.nlm.sigma))
                return uhpc_cli_fail(cmd);
            sigma_given = 1;
            break;
        case 'n':
            if (!strcmp(optarg, "fiji"))
                p.nlm.mode = UHPC_NLM_FIJI;
            else if (!strcmp(optarg, "ipol"))
                p.nlm.mode = UHPC_NLM_IPOL;
            else if (!strcmp(optarg, "off"))
                p.do_nlm = 0;
            else
                return uhpc_cli_usage_error(cmd, "--nlm \"%s\": expected fiji, ipol or off",
                                            optarg);
            break;
        case 'f':
            if (uhpc_cli_double_in("--smoothing", optarg, 0, 1, 100, "", &p.nlm.smoothing))
                return uhpc_cli_fail(cmd);
            break;
        case 'b': {
            if (!strcmp(optarg, "off")) {
                p.do_bandpass = 0;
                break;
            }
            char *e1, *e2;
            double a = strtod(optarg, &e1);
            if (e1 == optarg || *e1 != ':')
                return uhpc_cli_usage_error(cmd, "--bandpass \"%s\": expected SMALL:LARGE", optarg);
            double b = strtod(e1 + 1, &e2);
            /* filter sizes are pixel distances: an image side of 1e6 px bounds them */
            if (e2 == e1 + 1 || *e2 || !(a >= 0) || !(b > a) || !(b <= 1e6))
                return uhpc_cli_usage_error(cmd,
                                            "--bandpass \"%s\": expected SMALL:LARGE with 0 <= "
                                            "SMALL < LARGE <= 1e6 px",
                                            optarg);
            p.bandpass.filter_small = a;
            p.bandpass.filter_large = b;
            bandpass_given = 1;
            break;
        }
        case 'A':
            p.bandpass.autoscale = 0;
            break;
        case 'S':
            if (uhpc_cli_double("--saturation", optarg, &p.bandpass.saturation_pct))
                return uhpc_cli_fail(cmd);
            if (!(p.bandpass.saturation_pct >= 0 && p.bandpass.saturation_pct < 100))
                return uhpc_cli_usage_error(cmd, "--saturation %s: expected 0 <= PCT < 100",
                                            optarg);
            break;
        case 'k':
            if (uhpc_cli_long("--clusters", optarg, &lv))
                return uhpc_cli_fail(cmd);
            if (lv < 2 || lv > UHPC_KMEANS_MAX)
                return uhpc_cli_usage_error(cmd, "--clusters %ld: expected 2..%d", lv,
                                            UHPC_KMEANS_MAX);
            p.clusters = (int)lv;
            break;
        case 'P':
            phases = optarg;
            break;
        case 'm':
            if (parse_particle_size("--min-particle", optarg, &p.min_particle_px,
                                    &p.min_particle_um2))
                return uhpc_cli_fail(cmd);
            break;
        case 'p':
            if (uhpc_cli_double_in("--pixel-size-um", optarg, 0, 1, 1e6, "um", &p.pixel_size_um))
                return uhpc_cli_fail(cmd);
            break;
        case 'd': {
            int dev, status = uhpc_cli_device_opt(cmd, optarg, &dev);
            if (status != UHPC_CLI_NEXT)
                return status;
            p.nlm.device = p.bandpass.device = (uhpc_device)dev;
            break;
        }
        case 't': {
            int status = uhpc_cli_threads_opt(cmd, optarg, &p.threads);
            if (status != UHPC_CLI_NEXT)
                return status;
            break;
        }
        case 'L':
            if (uhpc_cli_long("--png-level", optarg, &lv))
                return uhpc_cli_fail(cmd);
            if (lv < 0 || lv > 9)
                return uhpc_cli_usage_error(cmd, "--png-level %ld: expected 0..9", lv);
            p.png_level = (int)lv;
            break;
        case 'M':
            if (uhpc_parse_size(optarg, &p.memory_budget))
                return uhpc_cli_fail(cmd);
            break;
        case 'Y':
            synth = optarg;
            break;
        case 'z':
            size = optarg;
            break;
        case 'e':
            if (uhpc_cli_long("--seed", optarg, &lv))
                return uhpc_cli_fail(cmd);
            sp.seed = (uint64_t)lv;
            break;
        case 'B':
            if (uhpc_cli_long_in("--bits", optarg, 8, 16, &lv))
                return uhpc_cli_fail(cmd);
            sp.bits = (int)lv;
            break;
        case 'N':
            if (uhpc_cli_double_in("--noise", optarg, 0, 0, 255, "grey levels", &dv))
                return uhpc_cli_fail(cmd);
            sp.noise_sigma = dv;
            break;
        case 'g':
            if (uhpc_cli_double_in("--gradient", optarg, -255, 0, 255, "grey levels", &dv))
                return uhpc_cli_fail(cmd);
            sp.gradient = dv;
            break;
        case 'c':
            if (uhpc_cli_double_in("--scale", optarg, 0, 1, 1e4, "px", &dv))
                return uhpc_cli_fail(cmd);
            sp.scale = dv;
            break;
        case 'F': {
            double a, b, cc;
            char tail;
            if (sscanf(optarg, "%lf,%lf,%lf%c", &a, &b, &cc, &tail) != 3 || !(a >= 0) ||
                !(b >= 0) || !(cc >= 0) || a + b + cc >= 1)
                return uhpc_cli_usage_error(cmd,
                                            "--fractions \"%s\": expected PORE,AGGREGATE,"
                                            "CLINKER area fractions >= 0 summing below 1",
                                            optarg);
            sp.target[UHPC_SEG_PORE] = a;
            sp.target[UHPC_SEG_AGGREGATE] = b;
            sp.target[UHPC_SEG_CLINKER] = cc;
            break;
        }
        default: {
            int r = uhpc_cli_tail_opt(cmd, segment_help, c, &json);
            if (r != UHPC_CLI_NEXT)
                return r;
        }
        }
    }
    if (synth) {
        if (optind < argc)
            return uhpc_cli_usage_error(cmd, "--synthetic takes no input images");
        return synthetic(synth, size, &sp, json) ? uhpc_cli_fail(cmd) : 0;
    }
    if (optind >= argc && !tiles)
        return uhpc_cli_usage_error(cmd, "no input image");
    if (optind < argc && tiles)
        return uhpc_cli_usage_error(cmd, "--tiles takes no further input images");
    if (!out)
        return uhpc_cli_usage_error(cmd, "--out DIR is required");
    if (paper) {
        /* the paper's settings where no explicit number replaces them */
        uhpc_segment_params ps = p;
        uhpc_segment_paper(&ps);
        if (!sigma_given && !p.sigma_auto)
            p.nlm.sigma = ps.nlm.sigma;
        if (!bandpass_given)
            p.bandpass = ps.bandpass;
    }
    if (p.clusters != 4 || phases || p.no_aggregate) {
        uhpc_segment_default_phases(p.clusters, p.phase_of);
        if (p.no_aggregate && !phases)
            paste_phases(p.clusters, p.phase_of);
        if (phases && uhpc_segment_parse_phases(phases, p.clusters, p.phase_of))
            return uhpc_cli_fail(cmd);
    }
    /* With a GPU wanted, CUDA context and cuFFT plans are made in a thread while the first image
     * is read; the device check then waits for it after the read (still before any output). */
    int defer = !tiles && uhpc_have_cuda() &&
                (p.nlm.device != UHPC_DEVICE_CPU || p.bandpass.device != UHPC_DEVICE_CPU);
    if (!defer && resolve_devices(&p))
        return uhpc_cli_fail(cmd);
    if ((pattern || stitch_crop[2]) && !tiles)
        return uhpc_cli_usage_error(cmd, "--pattern and --stitch-crop need --tiles");
    if (page_given && tiles)
        return uhpc_cli_usage_error(cmd, "--page applies to image files, not to --tiles");
    uhpc_image maskimg = {0};
    uint8_t *mask = NULL;
    if (mask_path) {
        if (uhpc_image_read(mask_path, &maskimg))
            return uhpc_cli_fail(cmd);
        const size_t mn = maskimg.width * maskimg.height;
        mask = malloc(mn ? mn : 1);
        if (!mask) {
            uhpc_image_free(&maskimg);
            uhpc_error_set(UHPC_ENOMEM, "%s: out of memory", mask_path);
            return uhpc_cli_fail(cmd);
        }
        size_t on = 0;
        for (size_t i = 0; i < mn; i++)
            on += mask[i] = maskimg.data[i] != 0;
        if (!on) {
            uhpc_image_free(&maskimg);
            free(mask);
            return uhpc_cli_usage_error(cmd, "--mask %s: no nonzero (analysed) pixel", mask_path);
        }
        p.mask = mask;
    }
    if (tiles) {
        int trc = segment_tiles(cmd, tiles, &lay, pattern, first_index, stitch_crop, out, &p, json,
                                mask ? &maskimg : NULL);
        uhpc_image_free(&maskimg);
        free(mask);
        return trc;
    }
    char **inputs = NULL;
    size_t nin = 0;
    if (collect(argv + optind, argc - optind, &inputs, &nin))
        return uhpc_cli_fail(cmd);
    int rc = 0, batch = nin > 1;
    cleanup cl = {0};
    json_t *all = json_array();
    FILE *csv = NULL;
    uhpc_out csv_out = {0};
    /* validate every input (header, depth, colour, memory) before anything is written */
    size_t w0 = 0, h0 = 0;
    for (size_t i = 0; i < nin && !rc; i++) {
        uhpc_image_info info;
        memset(&info, 0, sizeof info);
        if (uhpc_image_probe_page(inputs[i], page, &info) ||
            uhpc_segment_check_memory(inputs[i], info.width, info.height, &p))
            rc = -1;
        else if (mask && (info.width != maskimg.width || info.height != maskimg.height))
            rc = uhpc_error_set(UHPC_EINVAL, "--mask %s: %zu x %zu pixels, but %s is %zu x %zu",
                                mask_path, maskimg.width, maskimg.height, inputs[i], info.width,
                                info.height);
        else if (p.min_particle_um2 > 0 && !(p.pixel_size_um > 0) && !(info.pixel_size_um > 0))
            rc = uhpc_error_set(UHPC_EINVAL,
                                "%s: --min-particle in um2 needs the pixel size, but the image has "
                                "none; give --pixel-size-um",
                                inputs[i]);
        if (i == 0)
            w0 = info.width, h0 = info.height;
        if (!rc && info.pages > 1 && !page_given)
            uhpc_note("uhpc segment: note: %s has %d pages; page 0 is read (--page N for another)",
                      inputs[i], info.pages);
        char si[4096], sj[4096];
        stem_of(inputs[i], si, sizeof si);
        for (size_t j = 0; j < i && batch && !rc; j++) {
            stem_of(inputs[j], sj, sizeof sj);
            if (!strcmp(si, sj))
                rc = uhpc_error_set(UHPC_EINVAL,
                                    "%s and %s would share the output folder %s/%s; rename one",
                                    inputs[j], inputs[i], out, si);
        }
    }
    if (!rc && defer)
        uhpc_imaging_gpu_warmup(w0, h0);
    if (!rc && make_dir(&cl, out))
        rc = -1;
    if (!rc && batch) {
        char cp[4096];
        snprintf(cp, sizeof cp, "%s/segment.csv", out);
        if (uhpc_out_begin(&csv_out, cp) || !(csv = fopen(csv_out.tmp_path, "w")))
            rc = csv_out.active ? uhpc_error_set(UHPC_EIO, "%s: cannot create", cp) : -1;
        else
            fprintf(csv, "image,width,height,pixel_size_um,pore,aggregate,matrix,clinker,"
                         "clinker_ratio,aggregate_count,clinker_count,cluster_centers,time_s\n");
    }
    for (size_t i = 0; i < nin && !rc; i++) {
        char dir[4096], stem[4096];
        stem_of(inputs[i], stem, sizeof stem);
        if (snprintf(dir, sizeof dir, "%s%s%s", out, batch ? "/" : "", batch ? stem : "") >=
            (int)sizeof dir) {
            rc = uhpc_error_set(UHPC_EINVAL, "%s: output path too long", out);
            break;
        }
        double t0 = uhpc_now();
        uhpc_image img;
        uhpc_segment_result r;
        step_ctx sc = {inputs[i], t0};
        p.on_step = step_line;
        p.on_step_ctx = &sc;
        step_line(&sc, "reading");
        if (uhpc_image_read_page(inputs[i], page, &img)) {
            rc = -1;
            break;
        }
        double read_s = uhpc_now() - t0, init_s = 0, wait_s = 0;
        if (defer && i == 0) {
            double tw = uhpc_now();
            init_s = uhpc_imaging_gpu_warmup_wait();
            wait_s = uhpc_now() - tw;
            if (resolve_devices(&p)) {
                uhpc_image_free(&img);
                rc = -1;
                break;
            }
        }
        if (uhpc_segment(&img, &p, &r)) {
            /* name the file in the message */
            char m[1024];
            snprintf(m, sizeof m, "%s", uhpc_error_message());
            int code = uhpc_error_code();
            uhpc_error_clear();
            uhpc_error_set(code, "%s: %s", inputs[i], m);
            uhpc_image_free(&img);
            rc = -1;
            break;
        }
        print_warnings(inputs[i], &r);
        step_line(&sc, "writing");
        r.read_s = read_s;
        r.gpu_init_s = init_s;
        r.gpu_wait_s = wait_s;
        if ((batch && make_dir(&cl, dir)) ||
            uhpc_segment_write(dir, inputs[i], &img, &p, &r, &cl.files)) {
            uhpc_segment_result_free(&r);
            uhpc_image_free(&img);
            rc = -1;
            break;
        }
        double dt = uhpc_now() - t0;
        char *js = uhpc_segment_json(inputs[i], &p, &r);
        json_array_append_new(all, json_loads(js, 0, NULL));
        free(js);
        if (csv) {
            fprintf(csv, "\"%s\",%zu,%zu,", inputs[i], r.width, r.height);
            if (r.pixel_size_um > 0)
                fprintf(csv, "%.6g", r.pixel_size_um);
            fprintf(csv, ",%.6f,%.6f,%.6f,%.6f,%.6f,%llu,%llu,\"", r.area_fraction[0],
                    r.area_fraction[1], r.area_fraction[2], r.area_fraction[3], r.clinker_ratio,
                    (unsigned long long)r.particles[UHPC_SEG_AGGREGATE].count,
                    (unsigned long long)r.particles[UHPC_SEG_CLINKER].count);
            for (int q = 0; q < r.km.k; q++)
                fprintf(csv, "%s%.3f", q ? " " : "", r.km.center[q]);
            fprintf(csv, "\",%.3f\n", dt);
        }
        if (!json && !uhpc_quiet)
            printf("%s: clinker ratio x = %.4f (pore %.4f, aggregate %.4f, matrix %.4f, clinker "
                   "%.4f) -> %s/ (%.1f s)\n",
                   inputs[i], r.clinker_ratio, r.area_fraction[0], r.area_fraction[1],
                   r.area_fraction[2], r.area_fraction[3], dir, dt);
        uhpc_segment_result_free(&r);
        uhpc_image_free(&img);
    }
    if (csv) {
        if (fclose(csv) && !rc)
            rc = uhpc_error_set(UHPC_EIO, "%s: write failed", csv_out.final_path);
        if (!rc) {
            if (uhpc_out_commit(&csv_out))
                rc = -1;
        } else
            uhpc_out_abort(&csv_out);
    }
    if (!rc && json) {
        json_t *o = batch ? all : json_array_get(all, 0);
        char *t = json_dumps(o, JSON_INDENT(2) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(10));
        puts(t);
        free(t);
    }
    json_decref(all);
    uhpc_imaging_gpu_warmup_wait(); /* never exit with the CUDA warm-up thread still running */
    for (size_t i = 0; i < nin; i++)
        free(inputs[i]);
    free(inputs);
    uhpc_image_free(&maskimg);
    free(mask);
    if (rc) {
        cleanup_run(&cl);
        uhpc_pathlist_free(&cl.files);
        return uhpc_cli_fail(cmd);
    }
    uhpc_pathlist_free(&cl.files);
    return 0;
}
