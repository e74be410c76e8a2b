/* Test / benchmark helper: a tile set cut from a smoothed synthetic BSE image at known sub-pixel
 * positions (Keys cubic sampling, tests/stitch/stitch_tu.h), with jitter, noise and an optional
 * featureless tile, written in acquisition order as OUT/tile_001.tif ... plus OUT/truth.txt
 * (one "row col x y" line per cell, row-major, in source pixels).
 *   stitch_mktiles OUT ROWS COLS TILE OVERLAP ORDER JITTER NOISE SEED [BLANK_CELL] [START]
 * Every cell's jitter and noise depend only on the seed and the cell, so two orders of the same
 * field give identical tiles under different names. */
#include "stitch_tu.h"

#include <stdio.h>
#include <sys/stat.h>

int main(int argc, char **argv)
{
    if (argc < 10) {
        fprintf(stderr,
                "usage: %s OUT ROWS COLS TILE OVERLAP ORDER JITTER NOISE SEED "
                "[BLANK_CELL] [START]\n",
                argv[0]);
        return 2;
    }
    uhpc_stitch_layout l;
    uhpc_stitch_layout_defaults(&l);
    l.rows = atoi(argv[2]);
    l.cols = atoi(argv[3]);
    size_t T = (size_t)atol(argv[4]);
    double ov = atof(argv[5]), jitter = atof(argv[7]), noise = atof(argv[8]);
    uint64_t seed = (uint64_t)atoll(argv[9]);
    int blank = argc > 10 ? atoi(argv[10]) : -1;
    if (uhpc_stitch_parse_order(argv[6], &l.order) ||
        (argc > 11 && uhpc_stitch_parse_corner(argv[11], &l.start))) {
        fprintf(stderr, "%s\n", uhpc_error_message());
        return 2;
    }
    const double step = (1 - ov) * (double)T, margin = jitter + 8;
    size_t W = (size_t)ceil((l.cols - 1) * step + (double)T + 2 * margin);
    size_t H = (size_t)ceil((l.rows - 1) * step + (double)T + 2 * margin);
    uhpc_image src;
    double t0 = uhpc_now();
    if (tu_source(W, H, seed, &src)) {
        fprintf(stderr, "%s\n", uhpc_error_message());
        return 1;
    }
    fprintf(stderr, "source %zu x %zu in %.1f s\n", W, H, uhpc_now() - t0);
    mkdir(argv[1], 0755);
    char path[4200];
    snprintf(path, sizeof path, "%s/truth.txt", argv[1]);
    FILE *tf = fopen(path, "w");
    if (!tf) {
        perror(path);
        return 1;
    }
    int n = l.rows * l.cols;
    for (int k = 0; k < n; k++) {
        int r, c;
        uhpc_stitch_grid_cell(&l, k, &r, &c);
        int cell = r * l.cols + c;
        tu_rng rng = {seed * 1000003u + (uint64_t)cell};
        double x = margin + c * step + jitter * (2 * tu_uniform(&rng) - 1);
        double y = margin + r * step + jitter * (2 * tu_uniform(&rng) - 1);
        uhpc_image t;
        tu_cut(&src, x, y, T, T, noise, 0, &rng, &t);
        if (cell == blank)
            for (size_t q = 0; q < T * T; q++)
                t.data[q] = (float)floor(140 + noise * tu_gauss(&rng) + 0.5);
        snprintf(path, sizeof path, "%s/tile_%03d.tif", argv[1], k + 1);
        if (uhpc_image_write_tiff(path, &t)) {
            fprintf(stderr, "%s\n", uhpc_error_message());
            return 1;
        }
        uhpc_image_free(&t);
    }
    for (int cell = 0; cell < n; cell++) {
        tu_rng rng = {seed * 1000003u + (uint64_t)cell};
        int r = cell / l.cols, c = cell % l.cols;
        double x = margin + c * step + jitter * (2 * tu_uniform(&rng) - 1);
        double y = margin + r * step + jitter * (2 * tu_uniform(&rng) - 1);
        fprintf(tf, "%d %d %.6f %.6f\n", r, c, x, y);
    }
    fclose(tf);
    uhpc_image_free(&src);
    return 0;
}
