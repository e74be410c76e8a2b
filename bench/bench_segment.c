/* bench_segment: time and peak memory of each uhpc segment step on a synthetic N x N 8-bit image
 * (default 8000, the paper's mosaic size), and OpenCV's fastNlMeansDenoising (h = 8, 5 x 5
 * template, 21 x 21 search) on the same image when built with -DUHPC_BENCH_OPENCV=ON. Each
 * measurement runs in a forked child so that its peak resident memory (ru_maxrss of the child,
 * which includes the inherited input image) is its own.
 * usage: bench_segment [--size N] [--threads T] [--no-opencv] [--seed S] */
#include "uhpc/core.h"
#include "uhpc/imaging.h"

#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#ifdef UHPC_BENCH_OPENCV
int uhpc_bench_opencv_nlm(const uint8_t *in, uint8_t *out, int w, int h, float hval, int tmpl,
                          int search, int threads);
#endif

typedef struct {
    double wall, t[UHPC_SEG_NTIMES], x;
    int ok;
} msg;

typedef int (*job_fn)(const uhpc_image *img, msg *m, int threads);

static int job_nlm(const uhpc_image *img, msg *m, int threads)
{
    (void)threads;
    uhpc_nlm_params p;
    uhpc_nlm_defaults(&p);
    uhpc_image out;
    double t = uhpc_now();
    int rc = uhpc_nlm(img, &out, &p);
    m->wall = uhpc_now() - t;
    uhpc_image_free(&out);
    return rc;
}

static int job_bandpass(const uhpc_image *img, msg *m, int threads)
{
    (void)threads;
    uhpc_bandpass_params p;
    uhpc_bandpass_defaults(&p);
    uhpc_image out;
    double t = uhpc_now();
    int rc = uhpc_bandpass(img, &out, &p);
    m->wall = uhpc_now() - t;
    uhpc_image_free(&out);
    return rc;
}

static int job_pipeline(const uhpc_image *img, msg *m, int threads)
{
    (void)threads;
    uhpc_segment_params p;
    uhpc_segment_defaults(&p);
    uhpc_segment_result r;
    double t = uhpc_now();
    int rc = uhpc_segment(img, &p, &r);
    m->wall = uhpc_now() - t;
    if (!rc) {
        memcpy(m->t, r.timings_s, sizeof m->t);
        m->x = r.clinker_ratio;
        uhpc_segment_result_free(&r);
    }
    return rc;
}

#ifdef UHPC_BENCH_OPENCV
static int job_opencv(const uhpc_image *img, msg *m, int threads)
{
    size_t n = img->width * img->height;
    uint8_t *in = malloc(n), *out = malloc(n);
    if (!in || !out)
        return -1;
    for (size_t i = 0; i < n; i++)
        in[i] = (uint8_t)img->data[i];
    double t = uhpc_now();
    int rc =
        uhpc_bench_opencv_nlm(in, out, (int)img->width, (int)img->height, 8.0f, 5, 21, threads);
    m->wall = uhpc_now() - t;
    free(in);
    free(out);
    return rc;
}
#endif

static double cpu_s;

static int run(const char *name, job_fn f, const uhpc_image *img, int threads, msg *m,
               double *rss_mib)
{
    int fd[2];
    if (pipe(fd))
        return -1;
    fflush(stdout);
    pid_t pid = fork();
    if (pid == 0) {
        close(fd[0]);
        msg r = {0};
        r.ok = f(img, &r, threads) == 0;
        if (!r.ok)
            fprintf(stderr, "%s: %s\n", name, uhpc_error_message());
        if (write(fd[1], &r, sizeof r) != (ssize_t)sizeof r)
            _exit(3);
        _exit(r.ok ? 0 : 1);
    }
    close(fd[1]);
    memset(m, 0, sizeof *m);
    ssize_t got = read(fd[0], m, sizeof *m);
    close(fd[0]);
    int status;
    struct rusage ru;
    wait4(pid, &status, 0, &ru);
    *rss_mib = ru.ru_maxrss / 1024.0;
    cpu_s = ru.ru_utime.tv_sec + ru.ru_utime.tv_usec * 1e-6 + ru.ru_stime.tv_sec +
            ru.ru_stime.tv_usec * 1e-6;
    return got == (ssize_t)sizeof *m && m->ok ? 0 : -1;
}

int main(int argc, char **argv)
{
    size_t N = 8000;
    int threads = 2, opencv = 1;
    uint64_t seed = 1;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--size") && i + 1 < argc)
            N = (size_t)atol(argv[++i]);
        else if (!strcmp(argv[i], "--threads") && i + 1 < argc)
            threads = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--seed") && i + 1 < argc)
            seed = (uint64_t)atol(argv[++i]);
        else if (!strcmp(argv[i], "--no-opencv"))
            opencv = 0;
        else {
            fprintf(stderr, "usage: bench_segment [--size N] [--threads T] [--no-opencv]\n");
            return 2;
        }
    }
    uhpc_quiet = 1;
    omp_set_num_threads(threads);
    uhpc_synthetic_params sp;
    uhpc_synthetic_defaults(&sp);
    sp.width = sp.height = N;
    sp.seed = seed;
    sp.scale = 1.5 * (double)N / 1024.0 > 1.5 ? 1.5 * (double)N / 2048.0 : 1.5;
    uhpc_image img;
    double t0 = uhpc_now();
    if (uhpc_image_synthetic(&sp, &img, NULL, NULL)) {
        fprintf(stderr, "%s\n", uhpc_error_message());
        return 1;
    }
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    printf("image: %zu x %zu 8-bit synthetic (seed %llu, generated in %.1f s), threads %d, input "
           "RSS %.0f MiB\n",
           N, N, (unsigned long long)seed, uhpc_now() - t0, threads, ru.ru_maxrss / 1024.0);
    printf("FFT size for the band-pass: %zu (work buffer %.0f MiB)\n", uhpc_bandpass_pad_size(N, N),
           uhpc_bandpass_work_bytes(N, N) / 1048576.0);
    printf("%-36s %10s %10s %14s\n", "step", "wall_s", "cpu_s", "peak_RSS_MiB");
    msg m;
    double rss;
    if (!run("nlm", job_nlm, &img, threads, &m, &rss))
        printf("%-36s %10.2f %10.2f %14.0f\n", "uhpc NLM (fiji, sigma 20, 5x5/21x21)", m.wall,
               cpu_s, rss);
    if (!run("bandpass", job_bandpass, &img, threads, &m, &rss))
        printf("%-36s %10.2f %10.2f %14.0f\n", "uhpc band-pass (3:5000)", m.wall, cpu_s, rss);
    if (!run("pipeline", job_pipeline, &img, threads, &m, &rss)) {
        printf("%-36s %10.2f %10.2f %14.0f\n", "uhpc segment pipeline (all steps)", m.wall, cpu_s,
               rss);
        for (int k = 0; k < UHPC_SEG_NTIMES; k++)
            printf("  %-34s %10.2f (wall)\n", uhpc_seg_time_names[k], m.t[k]);
        printf("  clinker ratio x = %.4f\n", m.x);
    }
#ifdef UHPC_BENCH_OPENCV
    if (opencv && !run("opencv", job_opencv, &img, threads, &m, &rss))
        printf("%-36s %10.2f %10.2f %14.0f\n", "OpenCV fastNlMeansDenoising h=8 5/21", m.wall,
               cpu_s, rss);
#else
    (void)opencv;
    printf("(OpenCV comparison not built: configure with -DUHPC_BENCH_OPENCV=ON)\n");
#endif
    uhpc_image_free(&img);
    return 0;
}
