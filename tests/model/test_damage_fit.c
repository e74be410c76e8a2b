/* damage-map fit machinery on a closed-form life function standing in for the fatigue runs:
 * log10 N = c_cls + b delta, rounded to whole cycles like a simulation. Lifetimes generated
 * with a known affine mapping must give that mapping back. */
#include "test_util.h"
#include "uhpc/core.h"
#include "uhpc/model.h"

#include <math.h>
#include <string.h>

typedef struct {
    int calls;
} lctx;

static int life(void *ctx, int cls, double delta, double *log10N, int *runout)
{
    lctx *c = ctx;
    c->calls++;
    double lg = (cls ? 0.8 : 1.3) + 0.5 * delta; /* uhpc shorter lived than binder */
    double N = floor(pow(10, lg));               /* whole cycles */
    *runout = N > 1e5;
    if (*runout)
        N = 1e5;
    *log10N = log10(N);
    return 0;
}

static void test_recovers_mapping(void **st)
{
    (void)st;
    /* known mapping delta = 3 + 12 (x - 0.15) */
    double x[8] = {0.05, 0.08, 0.12, 0.15, 0.18, 0.22, 0.10, 0.20};
    int cls[8] = {0, 0, 0, 0, 1, 1, 1, 1};
    double N[8];
    for (int i = 0; i < 8; i++) {
        double d = 3 + 12 * (x[i] - 0.15);
        N[i] = pow(10, (cls[i] ? 0.8 : 1.3) + 0.5 * d); /* exact lifetimes */
    }
    lctx c = {0};
    uhpc_damage_fit_problem pb;
    memset(&pb, 0, sizeof pb);
    pb.n = 8;
    pb.x = x;
    pb.cycles = N;
    pb.cls = cls;
    pb.n_classes = 2;
    pb.life = life;
    pb.life_ctx = &c;
    pb.delta_lo = 0.5;
    pb.delta_hi = 8;
    pb.tol_log10N = 0.002;
    pb.tol_delta = 0.002;
    uhpc_damage_mapping_default(&pb.start);
    pb.quiet = 1;
    uhpc_damage_fit_result r;
    uhpc_error_clear();
    assert_int_equal(uhpc_damage_fit(&pb, &r), 0);
    assert_int_equal(r.n_used, 8);
    /* whole-cycle rounding limits the resolution to ~ log10(1 + 1/N) / 0.5 in delta */
    assert_true(fabs(r.mapping.k - 12) < 0.3);
    assert_true(fabs(uhpc_damage_mapping_eval(&r.mapping, 0.15, 0) - 3) < 0.03);
    assert_true(isfinite(r.mapping.cov[1][1]) && r.mapping.cov[1][1] > 0);
    /* class caching: far fewer simulations than specimens x bisection steps */
    assert_true(r.n_sim == c.calls && r.n_sim < 8 * 12);
    uhpc_damage_fit_result_free(&r);
}

static void test_out_of_range(void **st)
{
    (void)st;
    double x[4] = {0.1, 0.2, 0.3, 0.4};
    double N[4] = {3, 200, 2000, 20000};
    int cls[4] = {0, 0, 0, 0}, ro[4] = {0, 0, 0, 1};
    lctx c = {0};
    uhpc_damage_fit_problem pb;
    memset(&pb, 0, sizeof pb);
    pb.n = 4;
    pb.x = x;
    pb.cycles = N;
    pb.runout = ro;
    pb.cls = cls;
    pb.n_classes = 1;
    pb.life = life;
    pb.life_ctx = &c;
    pb.delta_lo = 1;
    pb.delta_hi = 8;
    uhpc_damage_mapping_default(&pb.start);
    pb.quiet = 1;
    uhpc_damage_fit_result r;
    uhpc_error_clear();
    assert_int_equal(uhpc_damage_fit(&pb, &r), 0);
    assert_int_equal(r.spec[0].status, UHPC_DFIT_BELOW); /* 3 cycles < N(delta = 1) = 63 */
    assert_int_equal(r.spec[1].status, UHPC_DFIT_OK);
    assert_int_equal(r.spec[3].status, UHPC_DFIT_RUNOUT);
    assert_int_equal(r.n_used, 2);
    uhpc_damage_fit_result_free(&r);
    /* a single usable specimen cannot determine two parameters */
    N[2] = 1;
    uhpc_error_clear();
    assert_int_equal(uhpc_damage_fit(&pb, &r), -1);
    assert_non_null(strstr(uhpc_error_message(), "only 1 specimen inside"));
    uhpc_error_clear();
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_recovers_mapping),
                                       cmocka_unit_test(test_out_of_range)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
