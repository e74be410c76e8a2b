/* uhpc stitch DIR --grid RxC ... --out DIR | uhpc stitch TileConfiguration.txt --out DIR
 * BSE tile grids into one large-area mosaic (paper Section 3.2; FIJI Grid/Collection stitching,
 * ref. [28]). */
#include "cli.h"
#include "uhpc/imaging.h"

#include <errno.h>
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static const char *stitch_help =
    "usage: uhpc stitch DIR --grid ROWSxCOLS [--order O] [--start C] [--overlap F[,FY]]\n"
    "                   [--pattern NAME{ii}.tif [--first-index N]] --out OUTDIR [options]\n"
    "       uhpc stitch TileConfiguration.txt --out OUTDIR [options]\n\n"
    "Fuses overlapping BSE-SEM tiles into one large-area image, as the paper did with FIJI's\n"
    "Grid/Collection stitching (serpentine acquisition, 20 % overlap): phase correlation of "
    "every\n"
    "pair of neighbouring overlaps (FFTW), the highest peaks checked by normalised cross-\n"
    "correlation (NCC) with a sub-pixel fit, pairs below a threshold rejected; global least-\n"
    "squares positions with iterative removal of links whose residual is far above the rest;\n"
    "tiles without links placed from the layout; linear blending; a TIFF in strips that plain\n"
    "ImageJ opens (tiled BigTIFF only beyond classic TIFF's 4 GiB).\n\n"
    "layout (tiles = the images of DIR in natural name order, or --pattern):\n"
    "  --grid RxC             rows x columns\n"
    "  --order O              row | column | snake-row | snake-column (default snake-row)\n"
    "  --start C              corner of the first tile: top-left (default), top-right,\n"
    "                         bottom-left, bottom-right\n"
    "  --overlap F[,FY]       overlap fraction of the tile size in x (and y), default 0.2\n"
    "  --pattern P            tile file names, {i}/{ii}/{iii}... = zero-padded index\n"
    "  --first-index N        index of the first tile for --pattern (default 1)\n"
    "  or a FIJI TileConfiguration.txt (\"dim = 2\", lines \"file; ; (x, y)\") with approximate\n"
    "  positions; pairs whose approximate overlap is >= --min-overlap of a tile are compared.\n\n"
    "registration and placement:\n"
    "  --threshold R          reject pairs with NCC below R (default 0.3)\n"
    "  --peaks N              phase-correlation peaks checked (default 5)\n"
    "  --no-subpixel          integer shifts only\n"
    "  --min-overlap F        compare pairs overlapping by >= F of the tile area (default 0.05)\n"
    "  --max-shift PX|auto|none  largest distance of a shift from the layout (default auto:\n"
    "                         the narrow side of the approximate overlap)\n"
    "  --rel-threshold X      drop the worst link while max residual > X * mean (and 0.95 px)\n"
    "                         (default 2.5)\n"
    "  --abs-threshold PX     ... or while the mean residual > PX (default 3.5)\n"
    "  --min-accepted F       error when fewer than F of the pairs correlate (default 0.5)\n\n"
    "fusion and output:\n"
    "  --out OUTDIR           output folder (created; required): mosaic.tif, coverage.tif,\n"
    "                         stitch.json, TileConfiguration.registered.txt\n"
    "  --blend fiji|linear|average  weights (default fiji: FIJI's \"Linear Blending\")\n"
    "  --blend-fraction F     blended border fraction of the tile (default 0.2)\n"
    "  --no-interpolation     round positions to whole pixels instead of bilinear sampling\n"
    "  --crop X,Y,W,H         keep this rectangle of the mosaic (e.g. to exclude specimen edges)\n"
    "  --pixel-size-um P      pixel size for the TIFF tags (default: from the tiles)\n"
    "  --classic-tiff         always classic TIFF in strips (refused above 4 GiB)\n"
    "  --bigtiff              always tiled BigTIFF (default: only above 3.5e9 bytes of pixels)\n"
    "  --tile-size N          fusion band height = BigTIFF tile edge, px (default 512)\n"
    "  --threads N            worker threads (default: all cores)\n"
    "  --json                 print stitch.json on stdout\n"
    "  --quiet                no progress output (the stage lines with elapsed time on stderr)\n\n"
    "example:\n"
    "  uhpc stitch tiles/ --grid 7x7 --order snake-row --overlap 0.2 --out mosaic\n"
    "  uhpc stitch tiles/ --grid 7x7 --out mosaic --crop 300,300,8000,8000 && cat "
    "mosaic/stitch.json\n";

/* progress of long runs: a line on stderr as each stage starts, with the time since the start
 * (--quiet: none) */
static void stage_line(const char *src, double t0, const char *stage)
{
    if (!uhpc_quiet)
        fprintf(stderr, "uhpc stitch: %s: %s (%.1f s elapsed)\n", src, stage, uhpc_now() - t0);
}

static int parse_overlap(const char *s, double *ox, double *oy)
{
    char *end;
    *ox = strtod(s, &end);
    *oy = *ox;
    if (end != s && *end == ',') {
        const char *t = end + 1;
        *oy = strtod(t, &end);
        if (end == t)
            end = (char *)s;
    }
    if (end == s || *end || !(*ox >= 0 && *ox < 1) || !(*oy >= 0 && *oy < 1))
        return uhpc_error_set(UHPC_ERANGE, "--overlap \"%s\": expected F or FX,FY in [0, 1)", s);
    return 0;
}

static int parse_crop(const char *s, long c[4])
{
    int n = 0;
    if (sscanf(s, "%ld,%ld,%ld,%ld%n", &c[0], &c[1], &c[2], &c[3], &n) != 4 || s[n] || c[0] < 0 ||
        c[1] < 0 || c[2] <= 0 || c[3] <= 0)
        return uhpc_error_set(UHPC_EINVAL,
                              "--crop \"%s\": expected X,Y,W,H with X, Y >= 0 and W, H > 0", s);
    return 0;
}

static int check_range(const char *opt, double v, double lo, double hi)
{
    if (!(v >= lo && v <= hi))
        return uhpc_error_set(UHPC_ERANGE, "%s %g: out of range [%g, %g]", opt, v, lo, hi);
    return 0;
}

int uhpc_cmd_stitch(int argc, char **argv)
{
    const char *cmd = "stitch";
    uhpc_stitch_layout lay;
    uhpc_stitch_layout_defaults(&lay);
    uhpc_stitch_params p;
    uhpc_stitch_defaults(&p);
    const char *out = NULL, *grid = NULL, *pattern = NULL;
    long first = 1, lv;
    int json = 0;
    double v;
    enum {
        O_GRID = 256,
        O_ORDER,
        O_START,
        O_OVERLAP,
        O_PATTERN,
        O_FIRST,
        O_THRESH,
        O_PEAKS,
        O_NOSUB,
        O_MINOV,
        O_MAXSHIFT,
        O_REL,
        O_ABS,
        O_MINACC,
        O_BLEND,
        O_BLENDF,
        O_NOINTERP,
        O_CROP,
        O_PIXEL,
        O_CLASSIC,
        O_BIGTIFF,
        O_TILESIZE,
        O_THREADS
    };
    static const struct option opts[] = {{"grid", required_argument, 0, O_GRID},
                                         {"order", required_argument, 0, O_ORDER},
                                         {"start", required_argument, 0, O_START},
                                         {"overlap", required_argument, 0, O_OVERLAP},
                                         {"pattern", required_argument, 0, O_PATTERN},
                                         {"first-index", required_argument, 0, O_FIRST},
                                         {"threshold", required_argument, 0, O_THRESH},
                                         {"peaks", required_argument, 0, O_PEAKS},
                                         {"no-subpixel", no_argument, 0, O_NOSUB},
                                         {"min-overlap", required_argument, 0, O_MINOV},
                                         {"max-shift", required_argument, 0, O_MAXSHIFT},
                                         {"rel-threshold", required_argument, 0, O_REL},
                                         {"abs-threshold", required_argument, 0, O_ABS},
                                         {"min-accepted", required_argument, 0, O_MINACC},
                                         {"blend", required_argument, 0, O_BLEND},
                                         {"blend-fraction", required_argument, 0, O_BLENDF},
                                         {"no-interpolation", no_argument, 0, O_NOINTERP},
                                         {"crop", required_argument, 0, O_CROP},
                                         {"pixel-size-um", required_argument, 0, O_PIXEL},
                                         {"classic-tiff", no_argument, 0, O_CLASSIC},
                                         {"bigtiff", no_argument, 0, O_BIGTIFF},
                                         {"tile-size", required_argument, 0, O_TILESIZE},
                                         {"threads", required_argument, 0, O_THREADS},
                                         {"out", required_argument, 0, 'o'},
                                         {"json", no_argument, 0, 'j'},
                                         {"quiet", no_argument, 0, 'q'},
                                         {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    optind = 1;
    int c;
    while ((c = getopt_long(argc, argv, "o:qh", opts, NULL)) != -1) {
        switch (c) {
        case O_GRID:
            grid = optarg;
            break;
        case O_ORDER:
            if (uhpc_stitch_parse_order(optarg, &lay.order))
                return uhpc_cli_fail(cmd);
            break;
        case O_START:
            if (uhpc_stitch_parse_corner(optarg, &lay.start))
                return uhpc_cli_fail(cmd);
            break;
        case O_OVERLAP:
            if (parse_overlap(optarg, &lay.overlap_x, &lay.overlap_y))
                return uhpc_cli_fail(cmd);
            break;
        case O_PATTERN:
            pattern = optarg;
            break;
        case O_FIRST:
            if (uhpc_cli_long("--first-index", optarg, &first) ||
                check_range("--first-index", (double)first, 0, 1e9))
                return uhpc_cli_fail(cmd);
            break;
        case O_THRESH:
            if (uhpc_cli_double("--threshold", optarg, &p.threshold) ||
                check_range("--threshold", p.threshold, -1, 1))
                return uhpc_cli_fail(cmd);
            break;
        case O_PEAKS:
            if (uhpc_cli_long("--peaks", optarg, &lv) || check_range("--peaks", (double)lv, 1, 64))
                return uhpc_cli_fail(cmd);
            p.peaks = (int)lv;
            break;
        case O_NOSUB:
            p.subpixel = 0;
            break;
        case O_MINOV:
            if (uhpc_cli_double("--min-overlap", optarg, &p.min_overlap) ||
                check_range("--min-overlap", p.min_overlap, 0, 1))
                return uhpc_cli_fail(cmd);
            break;
        case O_MAXSHIFT:
            if (!strcmp(optarg, "auto"))
                p.max_shift = 0;
            else if (!strcmp(optarg, "none"))
                p.max_shift = -1;
            else if (uhpc_cli_double("--max-shift", optarg, &p.max_shift) ||
                     check_range("--max-shift", p.max_shift, 1e-9, 1e9))
                return uhpc_cli_fail(cmd);
            break;
        case O_REL:
            if (uhpc_cli_double("--rel-threshold", optarg, &p.rel_threshold) ||
                check_range("--rel-threshold", p.rel_threshold, 1, 1e9))
                return uhpc_cli_fail(cmd);
            break;
        case O_ABS:
            if (uhpc_cli_double("--abs-threshold", optarg, &p.abs_threshold) ||
                check_range("--abs-threshold", p.abs_threshold, 0, 1e9))
                return uhpc_cli_fail(cmd);
            break;
        case O_MINACC:
            if (uhpc_cli_double("--min-accepted", optarg, &p.min_accepted) ||
                check_range("--min-accepted", p.min_accepted, 0, 1))
                return uhpc_cli_fail(cmd);
            break;
        case O_BLEND:
            if (!strcmp(optarg, "fiji"))
                p.blend = UHPC_BLEND_FIJI;
            else if (!strcmp(optarg, "linear"))
                p.blend = UHPC_BLEND_LINEAR;
            else if (!strcmp(optarg, "average"))
                p.blend = UHPC_BLEND_AVERAGE;
            else
                return uhpc_cli_usage_error(cmd,
                                            "--blend \"%s\": expected fiji, linear or "
                                            "average",
                                            optarg);
            break;
        case O_BLENDF:
            if (uhpc_cli_double("--blend-fraction", optarg, &p.blend_fraction) ||
                check_range("--blend-fraction", p.blend_fraction, 0, 2))
                return uhpc_cli_fail(cmd);
            break;
        case O_NOINTERP:
            p.interpolate = 0;
            break;
        case O_CROP:
            if (parse_crop(optarg, p.crop))
                return uhpc_cli_fail(cmd);
            break;
        case O_PIXEL:
            if (uhpc_cli_double("--pixel-size-um", optarg, &v) ||
                check_range("--pixel-size-um", v, 1e-9, 1e9))
                return uhpc_cli_fail(cmd);
            p.pixel_size_um = v;
            break;
        case O_CLASSIC:
            p.bigtiff = 0;
            break;
        case O_BIGTIFF:
            p.bigtiff = 1;
            break;
        case O_TILESIZE:
            if (uhpc_cli_long("--tile-size", optarg, &lv) ||
                check_range("--tile-size", (double)lv, 16, 8192))
                return uhpc_cli_fail(cmd);
            if (lv % 16)
                return uhpc_cli_usage_error(cmd, "--tile-size %ld: must be a multiple of 16", lv);
            p.tiff_tile = (size_t)lv;
            break;
        case O_THREADS:
            if (uhpc_cli_threads("--threads", optarg, &p.threads))
                return uhpc_cli_fail(cmd);
            break;
        case 'o':
            out = optarg;
            break;
        default: {
            int r = uhpc_cli_tail_opt(cmd, stitch_help, c, &json);
            if (r != UHPC_CLI_NEXT)
                return r;
        }
        }
    }
    if (optind >= argc)
        return uhpc_cli_usage_error(cmd, "expected a tile directory (with --grid) or a "
                                         "TileConfiguration.txt");
    if (optind + 1 < argc)
        return uhpc_cli_usage_error(cmd, "one tile set at a time (got \"%s\" and \"%s\")",
                                    argv[optind], argv[optind + 1]);
    if (!out)
        return uhpc_cli_usage_error(cmd, "--out OUTDIR is required");
    const char *src = argv[optind];
    struct stat st;
    if (stat(src, &st) != 0) {
        uhpc_error_set(errno == ENOENT ? UHPC_ENOTFOUND : UHPC_EIO, "%s: cannot open: %s", src,
                       strerror(errno));
        return uhpc_cli_fail(cmd);
    }
    double t0 = uhpc_now();
    uhpc_tileset ts;
    if (S_ISDIR(st.st_mode)) {
        if (!grid)
            return uhpc_cli_usage_error(cmd,
                                        "%s is a directory: --grid ROWSxCOLS is required "
                                        "(or pass a TileConfiguration.txt)",
                                        src);
        if (uhpc_stitch_parse_grid(grid, &lay.rows, &lay.cols) ||
            uhpc_tileset_from_dir(&ts, &lay, src, pattern, (int)first))
            return uhpc_cli_fail(cmd);
    } else {
        if (grid || pattern)
            return uhpc_cli_usage_error(cmd,
                                        "%s is a file (a TileConfiguration.txt): --grid and "
                                        "--pattern apply to a tile directory",
                                        src);
        if (uhpc_tileset_from_config(&ts, src))
            return uhpc_cli_fail(cmd);
    }
    uhpc_stitch_result r;
    memset(&r, 0, sizeof r);
    r.timings_s[UHPC_STITCH_T_PROBE] = uhpc_now() - t0;
    uhpc_install_signal_handlers();
    uhpc_pathlist written = {0};
    int made_dir = 0, rc = 0;
    stage_line(src, t0, "registering the tile pairs");
    if (uhpc_stitch_register(&ts, &p, &r) ||
        (stage_line(src, t0, "placing the tiles"), uhpc_stitch_place(&ts, &p, &r))) {
        if (r.layout_suspect && ts.rows > 0)
            uhpc_stitch_suggest_layouts(&ts, &lay, &p);
        goto fail;
    }
    /* the output folder only once the input has proven good: bad input leaves nothing behind */
    if (stat(out, &st) == 0) {
        if (!S_ISDIR(st.st_mode)) {
            uhpc_error_set(UHPC_EINVAL, "--out %s: exists and is not a directory", out);
            goto fail;
        }
    } else {
        if (uhpc_mkdir_p(out))
            goto fail;
        made_dir = 1;
    }
    stage_line(src, t0, "fusing and writing the mosaic");
    if (uhpc_stitch_write(out, &ts, &p, &r, &written))
        goto fail;
    stage_line(src, t0, "done");
    if (json) {
        char *s = uhpc_stitch_json(&ts, &p, &r);
        if (s) {
            puts(s);
            free(s);
        }
    } else if (!uhpc_quiet) {
        printf("%s/mosaic.tif: %zu x %zu px from %zu tiles; %zu pairs: %zu rejected, %zu dropped; "
               "residual mean %.3f px, max %.3f px",
               out, r.width, r.height, ts.n, r.nlinks, r.nrejected, r.ndropped, r.residual_mean,
               r.residual_max);
        size_t lay_n = 0;
        for (size_t i = 0; i < r.n; i++)
            lay_n += r.placed_by_layout[i] != 0;
        if (lay_n)
            printf("; %zu tile%s placed from the layout", lay_n, lay_n == 1 ? "" : "s");
        printf("\n");
    }
    goto done;
fail:
    rc = uhpc_cli_fail(cmd);
    for (size_t i = written.n; i-- > 0;)
        unlink(written.path[i]);
    if (made_dir)
        rmdir(out);
done:
    uhpc_pathlist_free(&written);
    uhpc_stitch_result_free(&r);
    uhpc_tileset_free(&ts);
    return rc;
}
