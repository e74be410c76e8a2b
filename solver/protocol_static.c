/* Static protocol: strain-controlled uniaxial compression. The bottom platen is fixed, the top
 * platen moves down at a constant speed; stress = top force / specimen cross-section, strain =
 * (H0 - H) / H0. The run stops after the peak once the stress has fallen below stop_fraction of
 * it (or at max_strain, or after exactly max_steps steps). */
#include "solver_internal.h"
#include "uhpc/core.h"

#include <gsl/gsl_fit.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

int uhpc_protocol_static_setup(uhpc_runctx *c)
{
    uhpc_platen *pl = &c->sim.pl;
    pl->mode = UHPC_PLATEN_VELOCITY;
    pl->speed = c->p.st_speed;
    c->d.output_every = c->p.output_every > 0 ? c->p.output_every : 100;
    c->d.peak_row = -1;
    return 0;
}

/* First crossing of level (stress rising) in rows [0, n): linear interpolation of the strain. */
static double crossing(const double *e, const double *s, size_t n, double level)
{
    for (size_t i = 0; i < n; i++) {
        if (s[i] >= level) {
            if (i == 0)
                return e[0];
            double f = (level - s[i - 1]) / (s[i] - s[i - 1]);
            return e[i - 1] + f * (e[i] - e[i - 1]);
        }
    }
    return NAN;
}

void uhpc_static_moduli(const double *strain, const double *stress, size_t n, double *E_sec,
                        double *E_tan, double *strength, double *eps_peak)
{
    *E_sec = *E_tan = *strength = *eps_peak = NAN;
    if (n < 2)
        return;
    size_t ip = 0;
    for (size_t i = 1; i < n; i++)
        if (stress[i] > stress[ip])
            ip = i;
    double peak = stress[ip];
    *strength = peak;
    *eps_peak = strain[ip];
    if (!(peak > 0))
        return;
    /* secant between 10 % and 40 % of the strength on the rising branch */
    double e10 = crossing(strain, stress, ip + 1, 0.1 * peak);
    double e40 = crossing(strain, stress, ip + 1, 0.4 * peak);
    if (e40 > e10)
        *E_sec = 0.3 * peak / (e40 - e10);
    /* tangent at 50 % of the strength: least-squares slope of the rising branch rows between
     * 40 % and 60 % (gsl_fit_linear); with fewer than 3 rows the secant 40-60 % */
    size_t i0 = 0;
    while (i0 <= ip && stress[i0] < 0.4 * peak)
        i0++;
    size_t i1 = i0;
    while (i1 <= ip && stress[i1] <= 0.6 * peak)
        i1++;
    if (i1 - i0 >= 3) {
        double c0, c1, cov00, cov01, cov11, sumsq;
        gsl_fit_linear(strain + i0, 1, stress + i0, 1, i1 - i0, &c0, &c1, &cov00, &cov01, &cov11,
                       &sumsq);
        *E_tan = c1;
    } else {
        double e60 = crossing(strain, stress, ip + 1, 0.6 * peak);
        if (e60 > e40)
            *E_tan = 0.2 * peak / (e60 - e40);
    }
}

/* the strain of the platens' current positions, as the CPU step computes it */
static double static_progress(const uhpc_runctx *c)
{
    const uhpc_sim *s = &c->sim;
    return (s->H0 - (s->pl.z_top - s->pl.z_bot)) / s->H0;
}

int uhpc_protocol_static_loop(uhpc_runctx *c)
{
    uhpc_driver *d = &c->d;
    uhpc_params *p = &c->p;
    uhpc_progress pr;
    uhpc_progress_start(&pr, "static", p->st_max_strain, c->o->quiet || uhpc_quiet);
    pr.total_is_limit = 1; /* a failure ends the run before the limit */
    uhpc_run_progress_attach(c, &pr, static_progress);
    uhpc_reductions r;
    long long at = c->sim.step; /* the host copy is current at the start, also on a device */
    while (!d->done) {
        /* the last row ends at max_steps exactly: a shorter advance, not a rounded-up one */
        long long n = d->output_every;
        if (p->st_max_steps > 0 && (double)(at + n) > p->st_max_steps) {
            double left = ceil(p->st_max_steps - (double)at);
            n = left < 1 ? 1 : (long long)left;
        }
        if (uhpc_run_advance(c, n, &r))
            return -1;
        at = r.step;
        if (uhpc_ts_push(&d->ts, &r, 0))
            return -1;
        long long row = (long long)d->ts.n - 1;
        if (r.stress > d->peak_stress) {
            d->peak_stress = r.stress;
            d->peak_strain = r.strain;
            d->peak_row = row;
            /* keep the state at the running peak; a new candidate is written only when the peak
             * grew by more than 1 % since the last one (a file per row would dominate small
             * runs), so static_peak is within 1 % of the peak stress */
            double last = -INFINITY;
            size_t at = d->nsnaps;
            for (size_t k = 0; k < d->nsnaps; k++)
                if (d->snaps[k].kind == 2)
                    last = d->snaps[k].stress, at = k;
            /* peak_snapshots off: each candidate is a full download and file write, which at
             * paper scale (3.6 M bonds) costs seconds, hundreds of times on the rising branch */
            if (p->peak_snapshots && r.stress > 1.01 * last) {
                if (at < d->nsnaps)
                    uhpc_run_drop_snapshot(c, at);
                if (uhpc_run_snapshot(c, "static_peak", 0, &r, 2))
                    return -1;
            }
        }
        /* post-peak stop; not during the first platen contact transients (min_strain) */
        if (d->peak_row >= 0 && row > d->peak_row && r.strain > p->st_min_strain &&
            r.stress < p->st_stop_fraction * d->peak_stress)
            d->done = 1;
        if (r.strain >= p->st_max_strain)
            d->done = 1;
        if (p->st_max_steps > 0 && (double)r.step >= p->st_max_steps)
            d->done = 1;
        uhpc_progress_update(&pr, r.strain);
        d->rows_since_ckpt++;
        if (!d->done && p->checkpoint_every > 0 && d->rows_since_ckpt >= p->checkpoint_every &&
            uhpc_run_checkpoint(c))
            return -1;
        if (!d->done && uhpc_run_poll(c))
            return -1;
    }
    uhpc_run_progress_detach(c);
    uhpc_progress_finish(&pr);
    uhpc_run_summary *s = c->sum;
    uhpc_static_moduli(d->ts.strain, d->ts.stress, d->ts.n, &s->youngs_modulus_pa,
                       &s->tangent_modulus_pa, &s->strength_pa, &s->breakage_strain);
    return 0;
}
