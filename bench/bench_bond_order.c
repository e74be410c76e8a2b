/* How many distinct particles the bonds of one warp (32 consecutive bonds) and of one block of B
 * consecutive bonds touch, for the scene's bond order and for reorderings of it. This decides
 * what the GPU's atomic force accumulation costs (solver/cuda/gpu_backend.cu, k_bonds_acc: one
 * set of six atomics per distinct i end per warp after the segmented sums, one per j end; L2
 * handles them per distinct address) and what a block-window variant could save; it needs no
 * GPU. docs/benchmarks.md ("Alternatives measured") has the measured result.
 * Usage: bench_bond_order SCENE.h5 */
#include "uhpc/core.h"
#include "uhpc/geometry.h"
#include "uhpc/scene.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    uint64_t k1, k2;
    int32_t i, j;
} rec;

static int cmp_rec(const void *a, const void *b)
{
    const rec *x = a, *y = b;
    if (x->k1 != y->k1)
        return x->k1 < y->k1 ? -1 : 1;
    if (x->k2 != y->k2)
        return x->k2 < y->k2 ? -1 : 1;
    if (x->i != y->i)
        return x->i < y->i ? -1 : 1;
    return (x->j > y->j) - (x->j < y->j);
}

/* per warp: distinct i, distinct j, distinct over both ends; per block of B: distinct over both
 * ends, per bond. mark/gen: a stamp per particle (no clearing between groups). */
static void report(const char *name, const rec *r, size_t nb, int32_t *mark)
{
    static const int B[] = {256, 512, 1024};
    double di = 0, dj = 0, du = 0;
    int32_t gen = 0;
    size_t nw = (nb + 31) / 32;
    for (size_t w = 0; w < nw; w++) {
        size_t b0 = 32 * w, b1 = b0 + 32 < nb ? b0 + 32 : nb;
        int ci = 0, cj = 0, cu = 0;
        gen++;
        for (size_t b = b0; b < b1; b++)
            if (mark[r[b].i] != gen)
                mark[r[b].i] = gen, ci++;
        cu = ci;
        gen++;
        for (size_t b = b0; b < b1; b++)
            if (mark[r[b].j] != gen)
                mark[r[b].j] = gen, cj++;
        /* union: the j ends that are not also an i end of this warp */
        gen++;
        for (size_t b = b0; b < b1; b++)
            mark[r[b].i] = gen;
        for (size_t b = b0; b < b1; b++)
            if (mark[r[b].j] != gen)
                mark[r[b].j] = gen, cu++;
        di += ci, dj += cj, du += cu;
    }
    printf("%-18s warp: i %6.2f  j %6.2f  i+j %6.2f  union %6.2f |", name, di / nw, dj / nw,
           (di + dj) / nw, du / nw);
    for (int q = 0; q < 3; q++) {
        double tot = 0;
        for (size_t b0 = 0; b0 < nb; b0 += B[q]) {
            gen++;
            for (size_t b = b0; b < nb && b < b0 + B[q]; b++) {
                if (mark[r[b].i] != gen)
                    mark[r[b].i] = gen, tot++;
                if (mark[r[b].j] != gen)
                    mark[r[b].j] = gen, tot++;
            }
        }
        printf(" block %d: %.3f/bond", B[q], tot / nb);
    }
    printf("\n");
}

/* 32-byte L2 sectors the particle loads of one warp's bonds touch (scene order), for the
 * particle data of the bond kernel (x, v, w: 3 doubles, R: 1 double per end) in two layouts:
 * "arrays" (x, v, w as separate 24-byte-record arrays and R as its own array, an earlier layout of
 * gpu_backend.cu) and "records" (one 96-byte record per particle:
 * x, v, w, R and two more doubles). union: distinct sectors over all the warp's particle
 * loads (what L2 serves if L1 keeps every sector the warp has fetched); per load: the sum
 * over the load instructions of their distinct sectors (what L2 serves if L1 keeps none).
 * A model only, and a poor one: it gives arrays 9.6-23.3 M and records 8.0-14.3 M sectors per
 * paper-scale step, but Nsight Compute saw the bond kernel's L2 reads go from 25.6 M to 25.0 M
 * when the records came (docs/benchmarks.md). */
typedef struct {
    int64_t *s;
    int n;
} sset;
static void sadd(sset *q, int64_t v)
{
    for (int k = 0; k < q->n; k++)
        if (q->s[k] == v)
            return;
    q->s[q->n++] = v;
}
static void report_sectors(const rec *r, size_t nb, size_t np)
{
    int64_t buf_u[64 * 16], buf_l[64 * 4];
    double au = 0, al = 0, pu = 0, pl = 0;
    size_t nw = (nb + 31) / 32;
    /* base byte offsets of the arrays (each array starts at a 256-byte boundary) */
    int64_t bx = 0, bv = ((int64_t)(24 * np + 255) / 256) * 256, bw = 2 * bv, bR = 3 * bv;
    for (size_t w = 0; w < nw; w++) {
        size_t b0 = 32 * w, b1 = b0 + 32 < nb ? b0 + 32 : nb;
        for (int layout = 0; layout < 2; layout++) {
            sset u = {buf_u, 0};
            double perload = 0;
            for (int end = 0; end < 2; end++) {
                /* arrays: x, v, w components k = 0..2 and R; records: five 16-byte loads */
                int nload = layout ? 5 : 10;
                for (int L = 0; L < nload; L++) {
                    sset l = {buf_l, 0};
                    for (size_t b = b0; b < b1; b++) {
                        int64_t p = end ? r[b].j : r[b].i, a;
                        if (layout)
                            a = 96 * p + 16 * L;
                        else if (L < 9)
                            a = (L < 3 ? bx : L < 6 ? bv : bw) + 24 * p + 8 * (L % 3);
                        else
                            a = bR + 8 * p;
                        sadd(&u, a / 32);
                        sadd(&l, a / 32);
                    }
                    perload += l.n;
                }
            }
            if (layout)
                pu += u.n, pl += perload;
            else
                au += u.n, al += perload;
        }
    }
    printf("particle-load sectors per bond (scene order): arrays union %.3f per load %.3f | "
           "96-byte records union %.3f per load %.3f | per step (x %zu bonds): arrays %.2f-%.2f M, "
           "records %.2f-%.2f M\n",
           au / nb, al / nb, pu / nb, pl / nb, nb, au / 1e6, al / 1e6, pu / 1e6, pl / 1e6);
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: bench_bond_order SCENE.h5\n");
        return 2;
    }
    uhpc_scene s;
    memset(&s, 0, sizeof s);
    if (uhpc_scene_read(&s, argv[1])) {
        fprintf(stderr, "bench_bond_order: %s\n", uhpc_error_message());
        return 2;
    }
    size_t nb = s.nb, np = s.np;
    rec *r = malloc((nb + 1) * sizeof *r);
    int32_t *mark = calloc(np + 1, sizeof *mark);
    if (!r || !mark) {
        fprintf(stderr, "bench_bond_order: out of memory\n");
        return 2;
    }
    printf("%s: %zu particles, %zu bonds, warps of 32 bonds (distinct particles per warp) and "
           "blocks of B bonds (distinct particles per bond)\n",
           argv[1], np, nb);
    for (size_t b = 0; b < nb; b++)
        r[b] = (rec){0, 0, s.bi[b], s.bj[b]};
    report("scene order", r, nb, mark);
    report_sectors(r, nb, np);
    /* tiles of the adjacency: (i / T, j / T), then i, j */
    static const int T[] = {4, 8, 16, 64};
    for (int t = 0; t < 4; t++) {
        for (size_t b = 0; b < nb; b++)
            r[b].k1 = (uint64_t)(r[b].i / T[t]), r[b].k2 = (uint64_t)(r[b].j / T[t]);
        qsort(r, nb, sizeof *r, cmp_rec);
        char name[32];
        snprintf(name, sizeof name, "tiles of %d", T[t]);
        report(name, r, nb, mark);
    }
    /* Z-order of the bond midpoints in cells of one mean diameter */
    double lo[3] = {1e300, 1e300, 1e300}, dm = 0;
    for (size_t p = 0; p < np; p++) {
        for (int k = 0; k < 3; k++)
            lo[k] = s.pos[3 * p + k] < lo[k] ? s.pos[3 * p + k] : lo[k];
        dm += 2 * s.radius[p];
    }
    dm /= np ? (double)np : 1.0;
    for (size_t b = 0; b < nb; b++) {
        uint64_t c[3];
        for (int k = 0; k < 3; k++)
            c[k] = (uint64_t)((0.5 * (s.pos[3 * r[b].i + k] + s.pos[3 * r[b].j + k]) - lo[k]) / dm);
        r[b].k1 = uhpc_morton_key(c[0], c[1], c[2]), r[b].k2 = 0;
    }
    qsort(r, nb, sizeof *r, cmp_rec);
    report("Z-order midpoints", r, nb, mark);
    free(r), free(mark);
    uhpc_scene_free(&s);
    return 0;
}
