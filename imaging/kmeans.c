/* Globally optimal 1-D k-means on a grey-level histogram (paper Section 3.2, step 3: "K-means
 * clustering ... into four individual clusters ... from the darkest to brightest").
 *
 * Why our own code: Lloyd-type k-means (FIJI's plugin, GSL-free libraries) depends on the random
 * start and may stop in a local optimum; in one dimension the optimum is a partition of the sorted
 * values into contiguous runs and can be found exactly by dynamic programming (Wang & Song,
 * "Ckmeans.1d.dp", R Journal 3 (2011)). The within-cluster cost is a Monge array, so the optimal
 * split index is monotone and each DP row is computed by divide and conquer in O(n log n). Sums are
 * kept in exact integers (weights are pixel counts, values are integer grey levels). */
#include "uhpc/core.h"
#include "uhpc/imaging.h"

#include <stdlib.h>
#include <string.h>

__extension__ typedef unsigned __int128 u128;

typedef struct {
    const uint64_t *S0, *S1,
        *S2; /* prefix sums of count, count*v, count*v^2 (index i: first i pts) */
} ksum;

/* sum of squared deviations of points i..j (inclusive, 0-based) */
static long double cost(const ksum *s, size_t i, size_t j)
{
    uint64_t c = s->S0[j + 1] - s->S0[i];
    if (!c)
        return 0;
    uint64_t a = s->S1[j + 1] - s->S1[i];
    uint64_t b = s->S2[j + 1] - s->S2[i];
    u128 num = (u128)b * c - (u128)a * a; /* c * SSE, exact */
    return (long double)num / (long double)c;
}

typedef struct {
    const ksum *s;
    const long double *prev; /* D[k-1][*]: prev[i] = best cost of points 0..i-1 in k-1 clusters */
    long double *cur;
    uint32_t *arg;
} krow;

/* cur[j] = min over i in [k-1 .. j] of prev[i] + cost(i, j-1) for j in [jlo, jhi] (j = number of
 * points covered); optimal i in [olo, ohi]. Ties go to the smallest i, which keeps arg monotone. */
static void dc(const krow *r, size_t jlo, size_t jhi, size_t olo, size_t ohi)
{
    while (jlo <= jhi) {
        size_t jm = jlo + (jhi - jlo) / 2;
        size_t hi = ohi < jm - 1 ? ohi : jm - 1;
        long double best = -1;
        size_t bi = olo;
        for (size_t i = olo; i <= hi; i++) {
            long double v = r->prev[i] + cost(r->s, i, jm - 1);
            if (best < 0 || v < best) {
                best = v;
                bi = i;
            }
        }
        r->cur[jm] = best;
        r->arg[jm] = (uint32_t)bi;
        if (jm > jlo)
            dc(r, jlo, jm - 1, olo, bi);
        jlo = jm + 1;
        olo = bi;
    }
}

int uhpc_kmeans_hist(const uint64_t *hist, size_t nbins, int k, uhpc_kmeans1d *res)
{
    memset(res, 0, sizeof *res);
    if (k < 1 || k > UHPC_KMEANS_MAX)
        return uhpc_error_set(UHPC_ERANGE, "k-means: %d clusters requested; expected 1..%d", k,
                              UHPC_KMEANS_MAX);
    size_t n = 0;
    for (size_t b = 0; b < nbins; b++)
        n += hist[b] > 0;
    if (n < (size_t)k)
        return uhpc_error_set(UHPC_EINVAL,
                              "k-means: the image has %zu distinct grey levels, fewer than the %d "
                              "clusters requested",
                              n, k);
    uint32_t *val = malloc(sizeof(uint32_t) * n);
    uint64_t *S = calloc(3 * (n + 1), sizeof(uint64_t));
    long double *D = malloc(sizeof(long double) * (size_t)(k + 1) * (n + 1));
    uint32_t *A = calloc((size_t)(k + 1) * (n + 1), sizeof(uint32_t));
    if (!val || !S || !D || !A) {
        free(val), free(S), free(D), free(A);
        return uhpc_error_set(UHPC_ENOMEM, "k-means: out of memory");
    }
    ksum s = {S, S + n + 1, S + 2 * (n + 1)};
    uint64_t *S0 = S, *S1 = S + n + 1, *S2 = S + 2 * (n + 1);
    size_t m = 0;
    for (size_t b = 0; b < nbins; b++)
        if (hist[b]) {
            val[m] = (uint32_t)b;
            S0[m + 1] = S0[m] + hist[b];
            S1[m + 1] = S1[m] + hist[b] * b;
            S2[m + 1] = S2[m] + hist[b] * b * b;
            m++;
        }
    /* D[1][j]: one cluster over the first j points */
    for (size_t j = 1; j <= n; j++) {
        D[1 * (n + 1) + j] = cost(&s, 0, j - 1);
        A[1 * (n + 1) + j] = 0;
    }
    for (int q = 2; q <= k; q++) {
        krow r = {&s, D + (size_t)(q - 1) * (n + 1), D + (size_t)q * (n + 1),
                  A + (size_t)q * (n + 1)};
        /* q clusters need at least q points: j in [q, n], split i (points before the last
         * cluster) in [q-1, j-1] */
        dc(&r, (size_t)q, n, (size_t)q - 1, n - 1);
    }
    res->k = k;
    res->sse = (double)D[(size_t)k * (n + 1) + n];
    size_t j = n;
    for (int q = k; q >= 1; q--) {
        size_t i = q == 1 ? 0 : A[(size_t)q * (n + 1) + j];
        uint64_t c = S0[j] - S0[i];
        res->count[q - 1] = c;
        res->center[q - 1] = (double)(S1[j] - S1[i]) / (double)c;
        res->first[q - 1] = q == 1 ? 0 : val[i];
        res->last[q - 1] = q == k ? (uint32_t)(nbins - 1) : val[j - 1];
        j = i;
    }
    /* empty bins between clusters go to the nearer centre so every level has a cluster */
    for (int q = 0; q + 1 < k; q++) {
        uint32_t a = res->last[q], b = res->first[q + 1]; /* b: first occupied level of q+1 */
        uint32_t t = a;
        while (t + 1 < b &&
               (double)(t + 1) - res->center[q] <= res->center[q + 1] - (double)(t + 1))
            t++;
        res->last[q] = t;
        res->first[q + 1] = t + 1;
    }
    free(val), free(S), free(D), free(A);
    return 0;
}
