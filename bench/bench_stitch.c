/* uhpc stitch benchmark: time and peak resident memory of each step (probe, register, place,
 * fuse + write) on a tile directory. The peak per step is the kernel's VmHWM after resetting it
 * (echo 5 > /proc/self/clear_refs) before the step, so it includes everything resident then.
 *   bench_stitch DIR ROWS COLS ORDER OVERLAP THREADS OUT.tif */
#include "uhpc/core.h"
#include "uhpc/imaging.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void reset_hwm(void)
{
    FILE *f = fopen("/proc/self/clear_refs", "w");
    if (f) {
        fputs("5", f);
        fclose(f);
    }
}

static double hwm_mib(void)
{
    FILE *f = fopen("/proc/self/status", "r");
    char line[256];
    double kb = -1;
    while (f && fgets(line, sizeof line, f))
        if (!strncmp(line, "VmHWM:", 6))
            kb = atof(line + 6);
    if (f)
        fclose(f);
    return kb / 1024.0;
}

static double rss_mib(void)
{
    FILE *f = fopen("/proc/self/status", "r");
    char line[256];
    double kb = -1;
    while (f && fgets(line, sizeof line, f))
        if (!strncmp(line, "VmRSS:", 6))
            kb = atof(line + 6);
    if (f)
        fclose(f);
    return kb / 1024.0;
}

int main(int argc, char **argv)
{
    if (argc < 8) {
        fprintf(stderr, "usage: %s DIR ROWS COLS ORDER OVERLAP THREADS OUT.tif\n", argv[0]);
        return 2;
    }
    uhpc_quiet = 1;
    uhpc_stitch_layout l;
    uhpc_stitch_layout_defaults(&l);
    l.rows = atoi(argv[2]);
    l.cols = atoi(argv[3]);
    l.overlap_x = l.overlap_y = atof(argv[5]);
    if (uhpc_stitch_parse_order(argv[4], &l.order))
        goto fail;
    uhpc_stitch_params p;
    uhpc_stitch_defaults(&p);
    p.threads = atoi(argv[6]);
    uhpc_tileset ts;
    uhpc_stitch_result r;
    memset(&r, 0, sizeof r);
    double t[4], m[4], base = rss_mib();
    reset_hwm();
    double t0 = uhpc_now();
    if (uhpc_tileset_from_dir(&ts, &l, argv[1], NULL, 1))
        goto fail;
    t[0] = uhpc_now() - t0, m[0] = hwm_mib();
    reset_hwm();
    if (uhpc_stitch_register(&ts, &p, &r))
        goto fail;
    t[1] = r.timings_s[UHPC_STITCH_T_REGISTER], m[1] = hwm_mib();
    reset_hwm();
    if (uhpc_stitch_place(&ts, &p, &r))
        goto fail;
    t[2] = r.timings_s[UHPC_STITCH_T_PLACE], m[2] = hwm_mib();
    reset_hwm();
    if (uhpc_stitch_fuse_tiff(argv[7], &ts, &p, &r))
        goto fail;
    t[3] = r.timings_s[UHPC_STITCH_T_FUSE], m[3] = hwm_mib();
    printf("tiles %zu of %zu x %zu, mosaic %zu x %zu, threads %d, links %zu (%zu rejected, %zu "
           "dropped), residual mean %.3f max %.3f px\n",
           ts.n, ts.width, ts.height, r.width, r.height, p.threads, r.nlinks, r.nrejected,
           r.ndropped, r.residual_mean, r.residual_max);
    printf("resident before the first step: %.1f MiB\n", base);
    printf("%-10s %9s %14s %16s\n", "step", "time_s", "peak_rss_MiB", "working_set_MiB");
    const char *names[4] = {"probe", "register", "place", "fuse"};
    for (int k = 0; k < 4; k++)
        printf("%-10s %9.3f %14.1f %16.1f\n", names[k], t[k], m[k], r.peak_bytes[k] / 1048576.0);
    printf("mosaic as 8-bit: %.1f MiB, as float: %.1f MiB\n",
           r.width * (double)r.height / 1048576.0, 4 * r.width * (double)r.height / 1048576.0);
    uhpc_stitch_result_free(&r);
    uhpc_tileset_free(&ts);
    return 0;
fail:
    fprintf(stderr, "bench_stitch: %s\n", uhpc_error_message());
    return 1;
}
