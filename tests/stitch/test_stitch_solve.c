/* uhpc stitch global placement on synthetic link sets with known answers: exact shifts are
 * reproduced, a single corrupted link in a grid with loops is dropped (FIJI's rule), a tree has
 * nothing to drop, and a tile without accepted links is placed from its neighbours' layout
 * offsets (closed form: mean over the links of neighbour position + approximate offset). */
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/imaging.h"

#include <math.h>
#include <string.h>

#define R 3
#define C 3
#define N (R * C)

static double tx[N], ty[N], ax[N], ay[N]; /* true and approximate positions */

static void make_truth(void)
{
    for (int i = 0; i < N; i++) {
        int r = i / C, c = i % C;
        ax[i] = c * 400.0;
        ay[i] = r * 400.0;
        /* deterministic "jitter" */
        tx[i] = ax[i] + 17.0 * sin(1.3 * i + 0.2);
        ty[i] = ay[i] + 11.0 * cos(0.7 * i + 1.1);
    }
}

static size_t grid_links(uhpc_stitch_link *L)
{
    size_t n = 0;
    for (int i = 0; i < N; i++)
        for (int j = i + 1; j < N; j++) {
            int ri = i / C, ci = i % C, rj = j / C, cj = j % C;
            if (abs(ri - rj) + abs(ci - cj) != 1)
                continue;
            memset(&L[n], 0, sizeof L[n]);
            L[n].a = (size_t)i;
            L[n].b = (size_t)j;
            L[n].nominal[0] = ax[j] - ax[i];
            L[n].nominal[1] = ay[j] - ay[i];
            L[n].shift[0] = tx[j] - tx[i];
            L[n].shift[1] = ty[j] - ty[i];
            L[n].r = 0.9;
            L[n].status = UHPC_LINK_OK;
            n++;
        }
    return n;
}

/* positions agree with the truth up to one common translation */
static double max_error(const double *x, const double *y, const int *skip)
{
    double mx = 0, ox = 0, oy = 0;
    int m = 0;
    for (int i = 0; i < N; i++)
        if (!skip || !skip[i])
            ox += x[i] - tx[i], oy += y[i] - ty[i], m++;
    ox /= m, oy /= m;
    for (int i = 0; i < N; i++)
        if (!skip || !skip[i])
            mx = fmax(mx, hypot(x[i] - tx[i] - ox, y[i] - ty[i] - oy));
    return mx;
}

static void test_exact_links(void **state)
{
    (void)state;
    make_truth();
    uhpc_stitch_link L[64];
    size_t nl = grid_links(L);
    assert_int_equal(nl, 12);
    uhpc_stitch_params p;
    uhpc_stitch_defaults(&p);
    double x[N], y[N];
    int comp[N], lay[N], nc, rounds;
    assert_int_equal(uhpc_stitch_solve(N, ax, ay, L, nl, &p, x, y, comp, lay, &nc, &rounds), 0);
    assert_true(max_error(x, y, NULL) < 1e-9);
    assert_int_equal(nc, 1);
    assert_int_equal(rounds, 1);
    /* tile 0 is the anchor: it keeps its approximate position */
    assert_true(fabs(x[0] - ax[0]) < 1e-12 && fabs(y[0] - ay[0]) < 1e-12);
    for (size_t l = 0; l < nl; l++) {
        assert_int_equal(L[l].status, UHPC_LINK_OK);
        assert_true(L[l].residual < 1e-9);
    }
    for (int i = 0; i < N; i++)
        assert_int_equal(lay[i], 0);
}

/* small independent errors on every link: least squares averages them, no link is dropped */
static void test_noisy_links_kept(void **state)
{
    (void)state;
    make_truth();
    uhpc_stitch_link L[64];
    size_t nl = grid_links(L);
    for (size_t l = 0; l < nl; l++) {
        L[l].shift[0] += 0.3 * sin(2.1 * (double)l);
        L[l].shift[1] += 0.3 * cos(1.7 * (double)l);
    }
    uhpc_stitch_params p;
    uhpc_stitch_defaults(&p);
    double x[N], y[N];
    int nc, rounds;
    assert_int_equal(uhpc_stitch_solve(N, ax, ay, L, nl, &p, x, y, NULL, NULL, &nc, &rounds), 0);
    for (size_t l = 0; l < nl; l++)
        assert_int_equal(L[l].status, UHPC_LINK_OK);
    assert_true(max_error(x, y, NULL) < 0.6);
}

/* one link off by (14, -9) px: the loops expose it, it is dropped and the rest fit exactly.
 * Link 3 joins tiles 1 and 4 (interior); least squares leaves it 5/12 of its error, max/mean
 * residual = 2.73 > 2.5 (exact solution of the 3 x 3 grid graph). A border link of a 3 x 3 grid
 * would keep only 7/24 of the error, ratio 2.33: FIJI's rule cannot see it there. */
static void test_bad_link_dropped(void **state)
{
    (void)state;
    make_truth();
    uhpc_stitch_link L[64];
    size_t nl = grid_links(L), bad = 3;
    L[bad].shift[0] += 14;
    L[bad].shift[1] -= 9;
    /* it correlates as well as the others (r = 0.9): only the global optimisation can catch it */
    uhpc_stitch_params p;
    uhpc_stitch_defaults(&p);
    double x[N], y[N];
    int nc, rounds;
    assert_int_equal(uhpc_stitch_solve(N, ax, ay, L, nl, &p, x, y, NULL, NULL, &nc, &rounds), 0);
    assert_int_equal(L[bad].a, 1);
    assert_int_equal(L[bad].b, 4);
    for (size_t l = 0; l < nl; l++)
        assert_int_equal(L[l].status, l == bad ? UHPC_LINK_DROPPED : UHPC_LINK_OK);
    assert_int_equal(L[bad].drop_round, 1);
    /* residual when dropped: 5/12 of |(14, -9)| */
    assert_true(fabs(L[bad].residual_dropped - 5.0 / 12.0 * hypot(14, 9)) < 1e-6);
    assert_true(isnan(L[bad].residual));
    assert_int_equal(rounds, 2);
    assert_true(max_error(x, y, NULL) < 1e-9);
    /* the same set without the drop rule (huge thresholds) spreads the error over the tiles */
    p.rel_threshold = 1e9;
    p.abs_threshold = 1e9;
    assert_int_equal(uhpc_stitch_solve(N, ax, ay, L, nl, &p, x, y, NULL, NULL, &nc, &rounds), 0);
    assert_int_equal(L[bad].status, UHPC_LINK_OK);
    assert_true(max_error(x, y, NULL) > 2);
}

/* a chain (tree): every residual is zero whatever the shifts, nothing is dropped */
static void test_tree_nothing_dropped(void **state)
{
    (void)state;
    make_truth();
    uhpc_stitch_link L[3];
    memset(L, 0, sizeof L);
    for (int k = 0; k < 3; k++) {
        L[k].a = (size_t)k;
        L[k].b = (size_t)k + 1;
        L[k].shift[0] = 100 + 50.0 * k;
        L[k].shift[1] = -3.0 * k;
        L[k].r = 0.8;
        L[k].status = UHPC_LINK_OK;
    }
    double x0[4] = {0, 100, 200, 300}, y0[4] = {0};
    uhpc_stitch_params p;
    uhpc_stitch_defaults(&p);
    double x[4], y[4];
    int nc, rounds;
    assert_int_equal(uhpc_stitch_solve(4, x0, y0, L, 3, &p, x, y, NULL, NULL, &nc, &rounds), 0);
    assert_true(fabs(x[3] - (100 + 150 + 200)) < 1e-9);
    assert_true(fabs(y[3] - (0 - 3 - 6)) < 1e-9);
    for (int k = 0; k < 3; k++)
        assert_int_equal(L[k].status, UHPC_LINK_OK);
}

/* the centre tile's four links were rejected (featureless tile): it is placed from its
 * neighbours with the layout offsets, i.e. at the mean of neighbour + approximate offset */
static void test_unlinked_tile_from_layout(void **state)
{
    (void)state;
    make_truth();
    uhpc_stitch_link L[64];
    size_t nl = grid_links(L);
    const size_t centre = 4;
    for (size_t l = 0; l < nl; l++)
        if (L[l].a == centre || L[l].b == centre) {
            L[l].status = UHPC_LINK_REJECTED;
            L[l].r = 0.02;
        }
    uhpc_stitch_params p;
    uhpc_stitch_defaults(&p);
    double x[N], y[N];
    int comp[N], lay[N], nc, rounds;
    assert_int_equal(uhpc_stitch_solve(N, ax, ay, L, nl, &p, x, y, comp, lay, &nc, &rounds), 0);
    assert_int_equal(nc, 2);
    int skip[N] = {0};
    skip[centre] = 1;
    assert_true(max_error(x, y, skip) < 1e-9);
    for (int i = 0; i < N; i++) {
        assert_int_equal(lay[i], i == (int)centre);
        assert_int_equal(comp[i], i == (int)centre ? 1 : 0);
    }
    /* neighbours 1, 3, 5, 7 at approximate offsets (0,-400), (-400,0), (400,0), (0,400) */
    double ex = (x[1] + x[3] + x[5] + x[7] + (ax[4] - ax[1]) + (ax[4] - ax[3]) + (ax[4] - ax[5]) +
                 (ax[4] - ax[7])) /
                4;
    double ey = (y[1] + y[3] + y[5] + y[7] + (ay[4] - ay[1]) + (ay[4] - ay[3]) + (ay[4] - ay[5]) +
                 (ay[4] - ay[7])) /
                4;
    assert_true(fabs(x[centre] - ex) < 1e-9);
    assert_true(fabs(y[centre] - ey) < 1e-9);
}

static void test_bad_link_index(void **state)
{
    (void)state;
    uhpc_stitch_link L[1];
    memset(L, 0, sizeof L);
    L[0].a = 0;
    L[0].b = 7;
    double x0[2] = {0}, y0[2] = {0}, x[2], y[2];
    uhpc_stitch_params p;
    uhpc_stitch_defaults(&p);
    uhpc_error_clear();
    assert_int_equal(uhpc_stitch_solve(2, x0, y0, L, 1, &p, x, y, NULL, NULL, NULL, NULL), -1);
    assert_int_equal(uhpc_error_code(), UHPC_EINVAL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_exact_links),
        cmocka_unit_test(test_noisy_links_kept),
        cmocka_unit_test(test_bad_link_dropped),
        cmocka_unit_test(test_tree_nothing_dropped),
        cmocka_unit_test(test_unlinked_tile_from_layout),
        cmocka_unit_test(test_bad_link_index),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
