/* Exact 1-D k-means against exhaustive search over every assignment (small histograms) and against
 * the plain O(k n^2) dynamic programme (larger histograms). */
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/imaging.h"

#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* minimum SSE over all k^n assignments of the n occupied levels (every cluster non-empty) */
static double exhaustive(const uint64_t *h, size_t nb, int k)
{
    uint32_t v[16];
    uint64_t c[16];
    int n = 0;
    for (size_t b = 0; b < nb; b++)
        if (h[b])
            v[n] = (uint32_t)b, c[n++] = h[b];
    long total = 1;
    for (int i = 0; i < n; i++)
        total *= k;
    double best = INFINITY;
    for (long code = 0; code < total; code++) {
        double s0[8] = {0}, s1[8] = {0}, s2[8] = {0};
        long t = code;
        for (int i = 0; i < n; i++, t /= k) {
            int a = (int)(t % k);
            s0[a] += c[i], s1[a] += (double)c[i] * v[i], s2[a] += (double)c[i] * v[i] * v[i];
        }
        double sse = 0;
        int ok = 1;
        for (int a = 0; a < k; a++) {
            if (s0[a] == 0)
                ok = 0;
            else
                sse += s2[a] - s1[a] * s1[a] / s0[a];
        }
        if (ok && sse < best)
            best = sse;
    }
    return best;
}

static void test_exhaustive(void **st)
{
    (void)st;
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(r, 11);
    for (int trial = 0; trial < 60; trial++) {
        uint64_t h[40] = {0};
        int n = 4 + (int)gsl_rng_uniform_int(r, 4); /* 4..7 occupied levels */
        for (int i = 0; i < n; i++)
            h[gsl_rng_uniform_int(r, 40)] += 1 + gsl_rng_uniform_int(r, 1000);
        for (int k = 1; k <= 4; k++) {
            size_t occ = 0;
            for (int b = 0; b < 40; b++)
                occ += h[b] > 0;
            uhpc_kmeans1d km;
            if (occ < (size_t)k) {
                assert_int_equal(uhpc_kmeans_hist(h, 40, k, &km), -1);
                uhpc_error_clear();
                continue;
            }
            assert_int_equal(uhpc_kmeans_hist(h, 40, k, &km), 0);
            double ex = exhaustive(h, 40, k);
            assert_true(fabs(km.sse - ex) <= 1e-9 * (1 + ex));
            /* recompute the SSE of the returned partition independently */
            double sse = 0;
            uint64_t tot = 0;
            for (int q = 0; q < k; q++) {
                if (q) {
                    assert_true(km.center[q] > km.center[q - 1]);
                    assert_int_equal(km.first[q], km.last[q - 1] + 1);
                }
                double s0 = 0, s1 = 0, s2 = 0;
                for (uint32_t b = km.first[q]; b <= km.last[q]; b++)
                    s0 += h[b], s1 += (double)h[b] * b, s2 += (double)h[b] * b * b;
                assert_true(s0 > 0 && s0 == (double)km.count[q]);
                assert_true(fabs(km.center[q] - s1 / s0) < 1e-9);
                sse += s2 - s1 * s1 / s0;
                tot += km.count[q];
            }
            assert_int_equal(km.first[0], 0);
            assert_int_equal(km.last[k - 1], 39);
            assert_true(fabs(sse - ex) <= 1e-6 * (1 + ex));
            (void)tot;
        }
    }
    gsl_rng_free(r);
}

static void test_plain_dp(void **st)
{
    (void)st;
    const size_t nb = 600;
    uint64_t *h = calloc(nb, sizeof *h);
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(r, 5);
    for (size_t b = 0; b < nb; b++) /* four bumps plus sparse noise */
        h[b] = (uint64_t)(1000 *
                          (exp(-pow((b - 80.0) / 25, 2)) + 2 * exp(-pow((b - 250.0) / 30, 2)) +
                           exp(-pow((b - 380.0) / 20, 2)) + 0.5 * exp(-pow((b - 520.0) / 15, 2)))) +
               (gsl_rng_uniform(r) < 0.3 ? gsl_rng_uniform_int(r, 50) : 0);
    gsl_rng_free(r);
    for (int k = 2; k <= 6; k++) {
        /* plain DP over occupied levels, double sums */
        size_t n = 0;
        double v[600], c[600];
        for (size_t b = 0; b < nb; b++)
            if (h[b])
                v[n] = (double)b, c[n++] = (double)h[b];
        double *D = malloc(sizeof(double) * (k + 1) * (n + 1));
        for (size_t j = 0; j <= n; j++)
            D[j] = j ? INFINITY : 0;
        for (int q = 1; q <= k; q++)
            for (size_t j = 0; j <= n; j++) {
                double best = INFINITY, s0 = 0, s1 = 0, s2 = 0;
                for (size_t i = j; i-- > 0;) { /* last cluster i..j-1 */
                    s0 += c[i], s1 += c[i] * v[i], s2 += c[i] * v[i] * v[i];
                    double val = D[(q - 1) * (n + 1) + i] + s2 - s1 * s1 / s0;
                    best = val < best ? val : best;
                }
                D[q * (n + 1) + j] = best;
            }
        uhpc_kmeans1d km;
        assert_int_equal(uhpc_kmeans_hist(h, nb, k, &km), 0);
        double ref = D[k * (n + 1) + n];
        assert_true(fabs(km.sse - ref) <= 1e-7 * ref);
        free(D);
    }
    free(h);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_exhaustive),
                                       cmocka_unit_test(test_plain_dp)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
