/* Fatigue protocol: force-controlled triangular cyclic compression between S_l and S_u times a
 * reference strength (paper Section 6: "80% and 5% of the static strength of each simulated
 * cylinder"). The cycle is time-scaled (a simulated period far shorter than the test's 1 s);
 * the kinetic/elastic energy ratio and the top/bottom force imbalance per cycle tell whether the
 * run stayed quasi-static. Failure: the upper load is no longer reached, or the strain runs
 * away. Chunk boundaries (timeseries rows) fall on every half cycle, so snapshots at the upper
 * load and cycle statistics are exact and a resumed run repeats the same chunks.
 * fatigue.control "reversal" moves the platen at one constant speed, reversed on the step after
 * the force reaches the upper or the lower load (MUSEN's force-dependent wall motion); its
 * cycles end at the chunk in which the lower reversal happened, so their statistics are exact
 * to one chunk (a hundredth of the nominal period by default). */
#include "laws/bond_common.h"
#include "solver_internal.h"
#include "uhpc/core.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Modulus estimate of the bond + contact network, (1/V) sum k L^2 n_z^4 (affine, Voigt-type);
 * exact for a simple-cubic lattice. Used only to scale the force controller. */
static double network_modulus(const uhpc_sim *s)
{
    double sum = 0;
    for (size_t b = 0; b < s->nb; b++) {
        const double *xi = s->x + 3 * s->bi[b], *xj = s->x + 3 * s->bj[b];
        double dx[3] = {xj[0] - xi[0], xj[1] - xi[1], xj[2] - xi[2]};
        double L2 = dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2];
        double nz2 = dx[2] * dx[2] / L2;
        double kn, ks, kb, kt;
        uhpc_bond_stiffness(&s->bpar[s->btype[b]], s->bs[b].d, s->L_init[b], &kn, &ks, &kb, &kt);
        /* the contact spring acts from the start only where the particles already touch */
        double touch = sqrt(L2) <= (s->R[s->bi[b]] + s->R[s->bj[b]]) * (1 + 1e-9);
        double kc = touch ? s->c_kn[s->phase[s->bi[b]]][s->phase[s->bj[b]]] : 0.0;
        sum += (kn + kc) * L2 * nz2 * nz2;
    }
    return sum / (s->area * s->H0);
}

static void cycle_reset(uhpc_driver *d, const uhpc_reductions *r)
{
    d->c_smax = d->c_pmax = -INFINITY;
    d->c_smin = d->c_pmin = INFINITY;
    d->c_work = 0;
    d->c_keee = 0;
    d->c_imb = 0;
    d->c_keee_pk = d->c_imb_pk = NAN;
    d->c_fat0 = r->fatigue_events;
    for (int k = 0; k < 3; k++)
        d->c_br0[k] = r->broken[k];
}

/* Under force reversal: the constant speed at which a specimen of stiffness k_est spans
 * F_lo..F_hi in half the period, with the current direction kept. */
static void reversal_speed(uhpc_platen *pl, double period)
{
    pl->speed = 2.0 * (pl->F_hi - pl->F_lo) / pl->k_est / period;
    pl->v_top = pl->v_top > 0 ? pl->speed : -pl->speed;
}

int uhpc_protocol_fatigue_setup(uhpc_runctx *c)
{
    uhpc_driver *d = &c->d;
    uhpc_params *p = &c->p;
    uhpc_sim *s = &c->sim;
    double dt = s->dt;
    long long oe = p->output_every > 0 ? p->output_every : llround(p->cycle_period / dt / 100);
    if (oe < 1)
        oe = 1;
    long long half = llround(p->cycle_period / (dt * 2 * (double)oe));
    if (half < 1)
        half = 1;
    half *= oe;
    d->output_every = (int)oe;
    d->steps_cycle = 2 * half;
    d->F_hi = p->s_upper * d->ref_strength * s->area;
    d->F_lo = p->s_lower * d->ref_strength * s->area;
    long long ramp = (long long)ceil((double)half * d->F_lo / (d->F_hi - d->F_lo) / (double)oe);
    d->steps_ramp = (ramp < 1 ? 1 : ramp) * oe;
    double E = d->ref_modulus > 0 ? d->ref_modulus : network_modulus(s);
    if (!(E > 0))
        return uhpc_error_set(UHPC_EINVAL, "cannot estimate the specimen stiffness for the force "
                                           "controller: set fatigue.stiffness_estimate_pa");
    /* Quasi-static check: the force controller can follow the triangular load only if a cycle
     * spans many longitudinal wave transits H / sqrt(E / rho) of the specimen. At paper scale
     * (54.4 mm, ~50 GPa) a 5e-5 s cycle is ~5 transits: the platen runs at its speed limit, the
     * bottom force lags the top one, the upper load is missed in cycle 1 and the run reports
     * N_f = 1 (measured on the GPU, docs/validation.md). Say so before the run. */
    double mass = 0;
    for (size_t i = 0; i < s->np; i++)
        mass += s->m[i];
    double rho = mass / (s->area * s->H0);
    double transit = s->H0 / sqrt(E / rho);
    c->sum->wave_transit_s = transit;
    if (p->cycle_period < 20 * transit)
        uhpc_note("warning: fatigue: the cycle period %.3g s is only %.1f wave transit times of "
                  "the specimen "
                  "(H / sqrt(E / rho) = %.3g s); below ~20 the load is not quasi-static and the "
                  "controller may miss the upper load (a cycle-1 'failure'); consider "
                  "fatigue.cycle_period_s >= %.2g",
                  p->cycle_period, p->cycle_period / transit, transit, 20 * transit);
    uhpc_platen *pl = &s->pl;
    pl->mode = UHPC_PLATEN_FORCE;
    pl->F_lo = d->F_lo;
    pl->F_hi = d->F_hi;
    pl->steps_ramp = d->steps_ramp;
    pl->steps_cycle = d->steps_cycle;
    pl->k_est = E * s->area / s->H0;
    pl->tau_c = p->ctrl_tau * (double)d->steps_cycle * dt;
    pl->v_max = p->v_max;
    pl->n_rev = 0;
    if (!strcmp(p->control, "reversal")) {
        /* the speed at which the elastic specimen would span F_lo..F_hi in half the period */
        pl->mode = UHPC_PLATEN_REVERSAL;
        pl->v_top = -1;
        reversal_speed(pl, p->cycle_period);
    }
    d->rolling_interval = 1;
    d->cur_cycle = 0; /* under force reversal: the reversals the loop has handled */
    d->n_f = -1;
    uhpc_reductions r0;
    memset(&r0, 0, sizeof r0);
    cycle_reset(d, &r0);
    return 0;
}

static int wanted_cycle(const uhpc_params *p, long long cyc, int *kind)
{
    for (int k = 0; k < p->n_snap_cycles; k++)
        if (p->snap_cycles[k] == cyc) {
            *kind = 1;
            return 1;
        }
    if (p->snap_fractions && cyc == 1) {
        *kind = 1;
        return 1;
    }
    return 0;
}

static int take_upper_snapshot(uhpc_runctx *c, long long cyc, const uhpc_reductions *r)
{
    uhpc_driver *d = &c->d;
    int kind = 0;
    int want = wanted_cycle(&c->p, cyc, &kind);
    if (!want && c->p.snap_fractions && cyc % d->rolling_interval == 0)
        want = 1, kind = 0;
    if (!want)
        return 0;
    char name[64];
    snprintf(name, sizeof name, "cycle_%06lld", cyc);
    if (uhpc_run_snapshot(c, name, cyc, r, kind))
        return -1;
    /* rolling set: when full, double the spacing and drop those off the coarser grid */
    size_t nroll = 0;
    for (size_t k = 0; k < d->nsnaps; k++)
        nroll += d->snaps[k].kind == 0;
    if ((int)nroll > c->p.max_rolling) {
        d->rolling_interval *= 2;
        for (size_t k = d->nsnaps; k-- > 0;)
            if (d->snaps[k].kind == 0 && d->snaps[k].cycle % d->rolling_interval != 0)
                uhpc_run_drop_snapshot(c, k);
    }
    return 0;
}

/* Once N_f is known keep the rolling snapshots nearest N/N_f = 0.3, 0.6, 0.9. */
static void retain_fractions(uhpc_runctx *c)
{
    uhpc_driver *d = &c->d;
    const double fr[3] = {0.3, 0.6, 0.9};
    int keep[3] = {-1, -1, -1};
    for (int q = 0; q < 3; q++) {
        double target = fr[q] * (double)d->n_f, best = INFINITY;
        for (size_t k = 0; k < d->nsnaps; k++) {
            if (d->snaps[k].kind == 2)
                continue;
            double e = fabs((double)d->snaps[k].cycle - target);
            if (e < best)
                best = e, keep[q] = (int)k;
        }
    }
    for (int q = 0; q < 3; q++)
        if (keep[q] >= 0)
            d->snaps[keep[q]].kind = 1;
    for (size_t k = d->nsnaps; k-- > 0;)
        if (d->snaps[k].kind == 0)
            uhpc_run_drop_snapshot(c, k);
}

static int finish_cycle(uhpc_runctx *c, long long cyc, const uhpc_reductions *r)
{
    uhpc_driver *d = &c->d;
    uhpc_params *p = &c->p;
    uhpc_sim *s = &c->sim;
    if (uhpc_cyc_grow(&d->cyc))
        return -1;
    uhpc_cyc *y = &d->cyc;
    size_t i = y->n - 1;
    y->cycle[i] = (int32_t)cyc;
    y->smax[i] = d->c_smax;
    y->smin[i] = d->c_smin;
    y->pmax[i] = d->c_pmax;
    y->pmin[i] = d->c_pmin;
    y->stiff[i] = (d->c_pmax - d->c_pmin) / (d->c_smax - d->c_smin);
    y->diss[i] = d->c_work;
    y->keee[i] = d->c_keee;
    y->imb[i] = d->c_imb;
    y->keee_pk[i] = d->c_keee_pk;
    y->imb_pk[i] = d->c_imb_pk;
    y->fat[i] = r->fatigue_events - d->c_fat0;
    for (int k = 0; k < 3; k++)
        y->br[k][i] = r->broken[k] - d->c_br0[k];
    if (cyc == 1)
        d->strain_max_first = d->c_smax;
    /* failure: the controller could not reach the upper load, or the strain ran away */
    if (d->c_pmax < p->fail_force_fraction * d->F_hi / s->area ||
        (cyc >= 2 && d->c_smax > p->fail_strain_factor * d->strain_max_first)) {
        d->failed = 1;
        d->n_f = cyc;
        d->done = 1;
    } else if (cyc >= p->max_cycles) {
        d->done = 1;
    }
    /* the specimen softens: retune the controller's stiffness to the measured secant (under
     * force reversal, the speed for the next cycle, so that cycles keep the stated period) */
    double st = y->stiff[i];
    if (!d->done && isfinite(st) && st > 0) {
        uhpc_platen pl;
        if (c->be.get_platen(&c->be, &pl))
            return -1;
        pl.k_est = st * s->area / s->H0;
        if (pl.mode == UHPC_PLATEN_REVERSAL)
            reversal_speed(&pl, p->cycle_period);
        if (c->be.set_platen(&c->be, &pl))
            return -1;
    }
    cycle_reset(d, r);
    return 0;
}

/* Worst quasi-static indicators over the cycles before the failure cycle: the failure cycle
 * itself collapses dynamically by definition and would flag every failed run. A cycle-1 failure
 * keeps its only cycle, where a missed upper load is most often a dynamic artefact. */
static void quasi_static_worst(const uhpc_driver *d, uhpc_run_summary *sm)
{
    const uhpc_cyc *y = &d->cyc;
    size_t n = y->n;
    if (d->failed && n > 1 && y->cycle[n - 1] == d->n_f)
        n--;
    sm->qs_keee_peak = sm->qs_imb_peak = sm->qs_keee_max = sm->qs_imb_max = NAN;
    sm->qs_worst_cycle = 0;
    double worst = -INFINITY;
    for (size_t i = 0; i < n; i++) {
        if (isfinite(y->keee_pk[i]))
            sm->qs_keee_peak =
                isnan(sm->qs_keee_peak) ? y->keee_pk[i] : fmax(sm->qs_keee_peak, y->keee_pk[i]);
        if (isfinite(y->imb_pk[i]))
            sm->qs_imb_peak =
                isnan(sm->qs_imb_peak) ? y->imb_pk[i] : fmax(sm->qs_imb_peak, y->imb_pk[i]);
        sm->qs_keee_max = isnan(sm->qs_keee_max) ? y->keee[i] : fmax(sm->qs_keee_max, y->keee[i]);
        sm->qs_imb_max = isnan(sm->qs_imb_max) ? y->imb[i] : fmax(sm->qs_imb_max, y->imb[i]);
        double w = fmax(isfinite(y->keee_pk[i]) ? y->keee_pk[i] : 0,
                        isfinite(y->imb_pk[i]) ? y->imb_pk[i] : 0);
        if (w > worst)
            worst = w, sm->qs_worst_cycle = y->cycle[i];
    }
}

static void accumulate(uhpc_driver *d, const uhpc_reductions *r)
{
    d->c_smax = fmax(d->c_smax, r->strain_max);
    d->c_smin = fmin(d->c_smin, r->strain_min);
    d->c_pmax = fmax(d->c_pmax, r->stress_max);
    d->c_pmin = fmin(d->c_pmin, r->stress_min);
    d->c_work += r->work;
    if (r->ee > 0)
        d->c_keee = fmax(d->c_keee, r->ke / r->ee);
    d->c_imb = fmax(d->c_imb, r->imbalance_max);
}

static void upper_indicators(uhpc_driver *d, const uhpc_reductions *r)
{
    /* a quasi-static specimen carries the same force at both platens and holds almost no
     * kinetic energy at the upper load */
    double fm = fmax(fabs(r->F_top), fabs(r->F_bot));
    d->c_keee_pk = r->ee > 0 ? r->ke / r->ee : NAN;
    d->c_imb_pk = fm > 0 ? fabs(r->F_top - r->F_bot) / fm : NAN;
}

/* progress inside an advance: cycles done, with the fraction of the current one, from the step
 * count (as the rows report it); with fatigue.control "reversal", half a cycle per reversal */
static double cycles_progress(const uhpc_runctx *c)
{
    long long in = c->sim.step - c->d.steps_ramp;
    return in > 0 ? (double)in / (double)c->d.steps_cycle : 0;
}
static double reversals_progress(const uhpc_runctx *c)
{
    return 0.5 * (double)c->sim.pl.n_rev;
}

/* fatigue.control "reversal": the cycles are counted from the platen's reversals (odd: upper,
 * even: lower) read after every chunk; d->cur_cycle holds the count already handled. A specimen
 * that can no longer carry the upper load never reverses and fails by fatigue.fail_strain. */
static int reversal_loop(uhpc_runctx *c, uhpc_progress *pr)
{
    uhpc_driver *d = &c->d;
    uhpc_params *p = &c->p;
    uhpc_reductions r;
    while (!d->done) {
        if (uhpc_run_advance(c, d->output_every, &r))
            return -1;
        uhpc_platen pl;
        if (c->be.get_platen(&c->be, &pl))
            return -1;
        long long cyc = d->cur_cycle / 2 + 1;
        if (uhpc_ts_push(&d->ts, &r, (int)cyc))
            return -1;
        accumulate(d, &r);
        if (r.strain_max > p->fail_strain) {
            d->failed = 1;
            d->n_f = cyc;
            d->done = 1;
            break;
        }
        for (long long k = d->cur_cycle + 1; k <= pl.n_rev && !d->done; k++) {
            if (k == 1 && r.strain > 0 && r.F_top > 0) {
                /* the first loading's secant replaces the network estimate */
                pl.k_est = r.F_top / (c->sim.H0 * r.strain);
                reversal_speed(&pl, p->cycle_period);
                if (c->be.set_platen(&c->be, &pl))
                    return -1;
            }
            if (k % 2) {
                upper_indicators(d, &r);
                if (take_upper_snapshot(c, k / 2 + 1, &r))
                    return -1;
            } else {
                if (finish_cycle(c, k / 2, &r))
                    return -1;
                uhpc_progress_update(pr, (double)(k / 2));
                if (!d->done && p->checkpoint_every > 0 && (k / 2) % p->checkpoint_every == 0) {
                    d->cur_cycle = k;
                    if (uhpc_run_checkpoint(c))
                        return -1;
                }
            }
            d->cur_cycle = k;
        }
        if (!d->done)
            uhpc_progress_update(pr, 0.5 * (double)d->cur_cycle); /* half cycles between turns */
        if (!d->done && uhpc_run_poll(c))
            return -1;
    }
    return 0;
}

int uhpc_protocol_fatigue_loop(uhpc_runctx *c)
{
    uhpc_driver *d = &c->d;
    uhpc_params *p = &c->p;
    uhpc_sim *s = &c->sim;
    uhpc_progress pr;
    uhpc_progress_start(&pr, "fatigue cycles", p->max_cycles, c->o->quiet || uhpc_quiet);
    pr.total_is_limit = 1; /* a failure ends the run before the limit */
    uhpc_reductions r;
    long long half = d->steps_cycle / 2;
    int reversal = !strcmp(p->control, "reversal");
    uhpc_run_progress_attach(c, &pr, reversal ? reversals_progress : cycles_progress);
    if (reversal && reversal_loop(c, &pr))
        return -1;
    while (!d->done) {
        if (uhpc_run_advance(c, d->output_every, &r))
            return -1;
        long long step = r.step;
        long long cyc = step <= d->steps_ramp ? 0 : (step - d->steps_ramp - 1) / d->steps_cycle + 1;
        if (uhpc_ts_push(&d->ts, &r, (int)cyc))
            return -1;
        if (cyc >= 1)
            accumulate(d, &r);
        if (step == d->steps_ramp) {
            cycle_reset(d, &r);
            /* retune the controller to the secant stiffness measured over the ramp */
            double dh = s->H0 * r.strain;
            if (dh > 0 && r.F_top > 0) {
                uhpc_platen pl;
                if (c->be.get_platen(&c->be, &pl))
                    return -1;
                pl.k_est = r.F_top / dh;
                if (c->be.set_platen(&c->be, &pl))
                    return -1;
            }
        }
        if (r.strain_max > p->fail_strain) {
            d->failed = 1;
            d->n_f = cyc > 0 ? cyc : 1;
            d->done = 1;
            break;
        }
        if (step > d->steps_ramp) {
            long long sin_ = (step - d->steps_ramp) % d->steps_cycle;
            /* within the cycle too: a CPU cycle can take minutes (the module throttles) */
            if (sin_)
                uhpc_progress_update(&pr, (double)(cyc - 1) + (double)sin_ / d->steps_cycle);
            if (sin_ == half) {
                upper_indicators(d, &r);
                if (take_upper_snapshot(c, cyc, &r))
                    return -1;
            }
            if (sin_ == 0) {
                if (finish_cycle(c, cyc, &r))
                    return -1;
                uhpc_progress_update(&pr, (double)cyc);
                if (!d->done && p->checkpoint_every > 0 && cyc % p->checkpoint_every == 0 &&
                    uhpc_run_checkpoint(c))
                    return -1;
            }
        }
        if (!d->done && uhpc_run_poll(c))
            return -1;
    }
    uhpc_run_progress_detach(c);
    uhpc_progress_finish(&pr);
    if (d->failed && p->snap_fractions)
        retain_fractions(c);
    uhpc_run_summary *sm = c->sum;
    sm->failed = d->failed;
    sm->cycles_to_failure = d->failed ? d->n_f : -1;
    sm->cycles_done = (long long)d->cyc.n;
    sm->reference_strength_pa = d->ref_strength;
    sm->s_upper = p->s_upper;
    sm->s_lower = p->s_lower;
    sm->cycle_period_s = (double)d->steps_cycle * s->dt;
    quasi_static_worst(d, sm);
    return 0;
}
