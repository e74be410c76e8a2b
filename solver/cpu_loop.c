/* CPU reference time loop, written as the phases the CUDA backend mirrors kernel for kernel:
 *   1 half-kick + drift       (per particle)
 *   2 platen control          (scalar, laws/platen_control.h)
 *   3 neighbour check/rebuild (max displacement vs skin/2; cell list)
 *   4 bond forces             (per bond -> per-bond output arrays)
 *   5 contact forces          (per pair -> per-pair output arrays)
 *   6 gather + walls + damping + second half-kick (per particle, fixed blocks)
 * Every phase writes only its own element's outputs and the gather sums in a fixed order over a
 * CSR incidence list, so results are bit-identical for any number of OpenMP threads. */
#include "backend.h"
#include "cpu_loop.h"
#include "laws/bond_dispatch.h"
#include "laws/contact_hertz_mindlin.h"
#include "laws/contact_linear.h"
#include "laws/platen_control.h"
#include "uhpc/core.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#ifdef _OPENMP
#include <omp.h>
#endif

/* Below this many elements a loop runs on one thread: fork/join costs more than the work, and
 * on a shared 2-core machine idle-spinning threads slow everyone down. */
#define UHPC_OMP_MIN 8192

int uhpc_cpu_threads(void)
{
#ifdef _OPENMP
    return omp_get_max_threads();
#else
    return 1;
#endif
}

void uhpc_cpu_set_threads(int n)
{
#ifdef _OPENMP
    if (n > 0)
        omp_set_num_threads(n);
#else
    (void)n;
#endif
}

static void phase_kick_drift(uhpc_sim *s)
{
    double h = 0.5 * s->dt, dt = s->dt;
    long long np = (long long)s->np;
#pragma omp parallel for schedule(static) if (np > UHPC_OMP_MIN)
    for (long long i = 0; i < np; i++) {
        for (int k = 0; k < 3; k++) {
            s->v[3 * i + k] += h * s->f[3 * i + k] * s->inv_m[i];
            s->w[3 * i + k] += h * s->t[3 * i + k] * s->inv_I[i];
            s->x[3 * i + k] += dt * s->v[3 * i + k];
        }
    }
}

static int phase_neighbours(uhpc_sim *s)
{
    double lim = 0.25 * s->skin * s->skin, mx = 0;
    long long np = (long long)s->np;
#pragma omp parallel for schedule(static) reduction(max : mx) if (np > UHPC_OMP_MIN)
    for (long long i = 0; i < np; i++) {
        double d2 = 0;
        for (int k = 0; k < 3; k++) {
            double e = s->x[3 * i + k] - s->x_ref[3 * i + k];
            d2 += e * e;
        }
        mx = d2 > mx ? d2 : mx;
    }
    if (mx > lim || isnan(mx))
        return uhpc_sim_rebuild_neighbours(s);
    return 0;
}

static void phase_bonds(uhpc_sim *s)
{
    long long nb = (long long)s->nb;
    double dt = s->dt;
#pragma omp parallel for schedule(static) if (nb > UHPC_OMP_MIN)
    for (long long b = 0; b < nb; b++) {
        int32_t i = s->bi[b], j = s->bj[b];
        uhpc_v3 fi, ti, tj;
        uhpc_bond_evaluate(&s->bpar[s->btype[b]], s->delta_n[b], s->delta_s[b], s->L_init[b],
                           v3_load(s->x + 3 * i), v3_load(s->x + 3 * j), v3_load(s->v + 3 * i),
                           v3_load(s->v + 3 * j), v3_load(s->w + 3 * i), v3_load(s->w + 3 * j),
                           s->R[i], s->R[j], dt, &s->bs[b], &fi, &ti, &tj, &s->bond_e[b]);
        v3_store(s->bond_fi + 3 * b, fi);
        v3_store(s->bond_ti + 3 * b, ti);
        v3_store(s->bond_tj + 3 * b, tj);
    }
}

static void phase_contacts(uhpc_sim *s)
{
    long long nc = (long long)s->nc;
    double dt = s->dt;
#pragma omp parallel for schedule(static) if (nc > UHPC_OMP_MIN)
    for (long long c = 0; c < nc; c++) {
        int32_t i = s->ci[c], j = s->cj[c];
        int pi = s->phase[i], pj = s->phase[j];
        uhpc_v3 fi, ti, tj;
        uhpc_contact_linear(v3_load(s->x + 3 * i), v3_load(s->x + 3 * j), v3_load(s->v + 3 * i),
                            v3_load(s->v + 3 * j), v3_load(s->w + 3 * i), v3_load(s->w + 3 * j),
                            s->R[i], s->R[j], s->c_kn[pi][pj], s->c_ks[pi][pj], s->c_mu[pi][pj], dt,
                            s->c_ft + 3 * c, &fi, &ti, &tj, &s->c_e[c]);
        v3_store(s->c_fi + 3 * c, fi);
        v3_store(s->c_ti + 3 * c, ti);
        v3_store(s->c_tj + 3 * c, tj);
    }
}

/* Gather per particle (fixed order: bonds, contacts, walls), local damping, second half-kick
 * (kick = 0 for the initial force evaluation). Platen forces are summed per block, then over
 * blocks in order. */
static void phase_gather(uhpc_sim *s, int kick, double *F_top, double *F_bot)
{
    long long np = (long long)s->np;
    long long nblk = (np + UHPC_REDUCE_BLOCK - 1) / UHPC_REDUCE_BLOCK;
    double part_t[64], part_b[64];
    double *pt = nblk <= 64 ? part_t : malloc(sizeof(double) * nblk);
    double *pb = nblk <= 64 ? part_b : malloc(sizeof(double) * nblk);
    double h = 0.5 * s->dt, dt = s->dt, alpha = s->damping;
    const uhpc_platen *pl = &s->pl;
#pragma omp parallel for schedule(static) if (np > UHPC_OMP_MIN)
    for (long long blk = 0; blk < nblk; blk++) {
        long long i0 = blk * UHPC_REDUCE_BLOCK;
        long long i1 = i0 + UHPC_REDUCE_BLOCK < np ? i0 + UHPC_REDUCE_BLOCK : np;
        double st = 0, sb = 0;
        for (long long i = i0; i < i1; i++) {
            uhpc_v3 f = v3_zero(), t = v3_zero();
            for (int32_t q = s->b_off[i]; q < s->b_off[i + 1]; q++) {
                int32_t b = s->b_idx[q] >> 1;
                if (s->b_idx[q] & 1) {
                    f = v3_sub(f, v3_load(s->bond_fi + 3 * b));
                    t = v3_add(t, v3_load(s->bond_tj + 3 * b));
                } else {
                    f = v3_add(f, v3_load(s->bond_fi + 3 * b));
                    t = v3_add(t, v3_load(s->bond_ti + 3 * b));
                }
            }
            for (int32_t q = s->c_off[i]; q < s->c_off[i + 1]; q++) {
                int32_t c = s->c_idx[q] >> 1;
                if (s->c_idx[q] & 1) {
                    f = v3_sub(f, v3_load(s->c_fi + 3 * c));
                    t = v3_add(t, v3_load(s->c_tj + 3 * c));
                } else {
                    f = v3_add(f, v3_load(s->c_fi + 3 * c));
                    t = v3_add(t, v3_load(s->c_ti + 3 * c));
                }
            }
            uhpc_v3 x = v3_load(s->x + 3 * i), v = v3_load(s->v + 3 * i), w = v3_load(s->w + 3 * i);
            int ph = s->phase[i];
            double e0, e1;
            uhpc_v3 fw0, tw0, fw1, tw1;
            uhpc_contact_hertz_mindlin_wall(x, v, w, s->R[i], s->pE[ph], s->pnu[ph], s->pmu[ph], dt,
                                            pl->z_bot, 1.0, 0.0, s->wall_cd, s->inv_m[i],
                                            s->wall_ft + 6 * i, &fw0, &tw0, &e0);
            uhpc_contact_hertz_mindlin_wall(x, v, w, s->R[i], s->pE[ph], s->pnu[ph], s->pmu[ph], dt,
                                            pl->z_top, -1.0, pl->v_top, s->wall_cd, s->inv_m[i],
                                            s->wall_ft + 6 * i + 3, &fw1, &tw1, &e1);
            v3_store(s->wall_f + 6 * i, fw0);
            v3_store(s->wall_f + 6 * i + 3, fw1);
            s->wall_e[i] = e0 + e1;
            f = v3_add(f, v3_add(fw0, fw1));
            t = v3_add(t, v3_add(tw0, tw1));
            sb += fw0.z;
            st -= fw1.z;
            if (alpha > 0) {
                /* local non-viscous damping (Cundall): remove alpha |F| against the velocity */
                double *fc = &f.x, *tc = &t.x, *vc = &v.x, *wc = &w.x;
                for (int k = 0; k < 3; k++) {
                    fc[k] -= alpha * fabs(fc[k]) * (vc[k] > 0 ? 1.0 : (vc[k] < 0 ? -1.0 : 0.0));
                    tc[k] -= alpha * fabs(tc[k]) * (wc[k] > 0 ? 1.0 : (wc[k] < 0 ? -1.0 : 0.0));
                }
            }
            v3_store(s->f + 3 * i, f);
            v3_store(s->t + 3 * i, t);
            if (kick) {
                for (int k = 0; k < 3; k++) {
                    s->v[3 * i + k] += h * s->f[3 * i + k] * s->inv_m[i];
                    s->w[3 * i + k] += h * s->t[3 * i + k] * s->inv_I[i];
                }
            }
        }
        pt[blk] = st;
        pb[blk] = sb;
    }
    double st = 0, sb = 0;
    for (long long blk = 0; blk < nblk; blk++) {
        st += pt[blk];
        sb += pb[blk];
    }
    if (pt != part_t)
        free(pt);
    if (pb != part_b)
        free(pb);
    *F_top = st;
    *F_bot = sb;
}

void uhpc_cpu_forces(uhpc_sim *s, double *F_top, double *F_bot)
{
    phase_bonds(s);
    phase_contacts(s);
    phase_gather(s, 0, F_top, F_bot);
}

/* One step; updates the running min/max/work of r. */
static int cpu_step(uhpc_sim *s, uhpc_reductions *r)
{
    double zt0 = s->pl.z_top, zb0 = s->pl.z_bot, Ft0 = s->pl.F_top, Fb0 = s->pl.F_bot;
    phase_kick_drift(s);
    uhpc_platen_advance(&s->pl, s->step, s->dt);
    if (phase_neighbours(s))
        return -1;
    phase_bonds(s);
    phase_contacts(s);
    double Ft, Fb;
    phase_gather(s, 1, &Ft, &Fb);
    s->pl.F_top = Ft;
    s->pl.F_bot = Fb;
    s->step++;
    double strain = (s->H0 - (s->pl.z_top - s->pl.z_bot)) / s->H0, stress = Ft / s->area;
    r->strain_min = fmin(r->strain_min, strain);
    r->strain_max = fmax(r->strain_max, strain);
    r->stress_min = fmin(r->stress_min, stress);
    r->stress_max = fmax(r->stress_max, stress);
    double fm = fmax(fabs(Ft), fabs(Fb));
    if (fm > 0)
        r->imbalance_max = fmax(r->imbalance_max, fabs(Ft - Fb) / fm);
    /* platen work on the specimen (trapezoid): top moving down with a compressive force and
     * bottom moving up both do positive work */
    r->work += 0.5 * (Ft0 + Ft) * (zt0 - s->pl.z_top) + 0.5 * (Fb0 + Fb) * (s->pl.z_bot - zb0);
    return 0;
}

typedef struct {
    uhpc_sim *s;
} cpu_impl;

static int cpu_init(uhpc_backend *b, uhpc_sim *s)
{
    cpu_impl *c = calloc(1, sizeof *c);
    if (!c)
        return uhpc_error_set(UHPC_ENOMEM, "out of memory");
    c->s = s;
    b->impl = c;
    return 0;
}

static int cpu_advance(uhpc_backend *b, long long nsteps, uhpc_reductions *r)
{
    uhpc_sim *s = ((cpu_impl *)b->impl)->s;
    memset(r, 0, sizeof *r);
    r->strain_min = r->stress_min = INFINITY;
    r->strain_max = r->stress_max = -INFINITY;
    long long since = 0;
    for (long long k = 0; k < nsteps; k++) {
        if (cpu_step(s, r))
            return -1;
        if (b->tick && b->tick_steps > 0 && ++since >= b->tick_steps && k + 1 < nsteps) {
            since = 0;
            b->tick(b->tick_ctx, k + 1, nsteps);
        }
    }
    double smin = r->strain_min, smax = r->strain_max, pmin = r->stress_min, pmax = r->stress_max,
           imb = r->imbalance_max, work = r->work;
    uhpc_sim_reduce(s, r);
    r->strain_min = smin;
    r->strain_max = smax;
    r->stress_min = pmin;
    r->stress_max = pmax;
    r->imbalance_max = imb;
    r->work = work;
    if (!isfinite(r->ke) || !isfinite(r->F_top))
        return uhpc_error_set(UHPC_EINTERNAL,
                              "the run became unstable at step %lld (non-finite energy or force): "
                              "reduce dt or the platen speed",
                              s->step);
    return 0;
}

static int cpu_download(uhpc_backend *b, uhpc_sim *s)
{
    (void)b;
    (void)s;
    return 0;
}

static int cpu_set_platen(uhpc_backend *b, const uhpc_platen *p)
{
    uhpc_sim *s = ((cpu_impl *)b->impl)->s;
    s->pl = *p;
    return 0;
}

static int cpu_get_platen(uhpc_backend *b, uhpc_platen *p)
{
    *p = ((cpu_impl *)b->impl)->s->pl;
    return 0;
}

static void cpu_destroy(uhpc_backend *b)
{
    free(b->impl);
    b->impl = NULL;
}

int uhpc_backend_cpu(uhpc_backend *b)
{
    memset(b, 0, sizeof *b);
    b->name = "cpu";
    b->init = cpu_init;
    b->advance = cpu_advance;
    b->download = cpu_download;
    b->get_platen = cpu_get_platen;
    b->set_platen = cpu_set_platen;
    b->destroy = cpu_destroy;
    return 0;
}
