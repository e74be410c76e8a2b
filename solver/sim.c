/* Simulation state: construction from a scene, neighbour lists, critical time step, particle
 * stress tensors and reductions. The time loop itself is in cpu_loop.c. */
#include "bond_registry.h"
#include "cpu_loop.h"
#include "laws/bond_common.h"
#include "laws/contact_hertz_mindlin.h"
#include "laws/contact_linear.h"
#include "state.h"
#include "uhpc/core.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void uhpc_sim_free(uhpc_sim *s)
{
    if (s->borrowed) /* the scene's: not ours to free */
        s->R = NULL, s->phase = NULL, s->bi = NULL, s->bj = NULL, s->btype = NULL, s->L_init = NULL,
        s->d_init = NULL, s->delta_n = NULL, s->delta_s = NULL;
    void *p[] = {s->x,     s->v,       s->w,       s->f,       s->t,      s->R,       s->inv_m,
                 s->inv_I, s->m,       s->phase,   s->wall_ft, s->wall_f, s->wall_e,  s->x_ref,
                 s->bi,    s->bj,      s->btype,   s->L_init,  s->d_init, s->delta_n, s->delta_s,
                 s->bs,    s->bond_fi, s->bond_ti, s->bond_tj, s->bond_e, s->b_off,   s->b_idx,
                 s->ci,    s->cj,      s->c_ft,    s->c_fi,    s->c_ti,   s->c_tj,    s->c_e,
                 s->c_off, s->c_idx};
    for (size_t i = 0; i < sizeof p / sizeof p[0]; i++)
        free(p[i]);
    memset(s, 0, sizeof *s);
}

/* memcpy in per-thread slices: the first touch of dst is shared by the cores */
static void copy_par(void *dst, const void *src, size_t bytes)
{
    const size_t slice = (size_t)1 << 20;
    size_t n = (bytes + slice - 1) / slice;
#pragma omp parallel for schedule(static)
    for (size_t k = 0; k < n; k++) {
        size_t a = k * slice, len = bytes - a < slice ? bytes - a : slice;
        memcpy((char *)dst + a, (const char *)src + a, len);
    }
}

static int build_bond_csr(uhpc_sim *s)
{
    s->b_off = uhpc_calloc(s->np + 1, sizeof(int32_t), "bond incidence");
    s->b_idx = uhpc_calloc(2 * s->nb + 1, sizeof(int32_t), "bond incidence");
    if (!s->b_off || !s->b_idx)
        return -1;
    for (size_t b = 0; b < s->nb; b++) {
        s->b_off[s->bi[b] + 1]++;
        s->b_off[s->bj[b] + 1]++;
    }
    for (size_t i = 0; i < s->np; i++)
        s->b_off[i + 1] += s->b_off[i];
    int32_t *fill = uhpc_calloc(s->np + 1, sizeof(int32_t), "bond incidence");
    if (!fill)
        return -1;
    memcpy(fill, s->b_off, (s->np + 1) * sizeof(int32_t));
    for (size_t b = 0; b < s->nb; b++) {
        s->b_idx[fill[s->bi[b]]++] = (int32_t)(2 * b);
        s->b_idx[fill[s->bj[b]]++] = (int32_t)(2 * b + 1);
    }
    free(fill);
    return 0;
}

int uhpc_sim_contact_csr(uhpc_sim *s)
{
    free(s->c_off);
    free(s->c_idx);
    s->c_off = uhpc_calloc(s->np + 1, sizeof(int32_t), "contact incidence");
    s->c_idx = uhpc_calloc(2 * s->nc + 1, sizeof(int32_t), "contact incidence");
    int32_t *fill = uhpc_calloc(s->np + 1, sizeof(int32_t), "contact incidence");
    if (!s->c_off || !s->c_idx || !fill) {
        free(fill);
        return -1;
    }
    for (size_t c = 0; c < s->nc; c++) {
        s->c_off[s->ci[c] + 1]++;
        s->c_off[s->cj[c] + 1]++;
    }
    for (size_t i = 0; i < s->np; i++)
        s->c_off[i + 1] += s->c_off[i];
    memcpy(fill, s->c_off, (s->np + 1) * sizeof(int32_t));
    for (size_t c = 0; c < s->nc; c++) {
        s->c_idx[fill[s->ci[c]]++] = (int32_t)(2 * c);
        s->c_idx[fill[s->cj[c]]++] = (int32_t)(2 * c + 1);
    }
    free(fill);
    return 0;
}

/* Verlet list by a cell list: pairs (i < j) closer than R_i + R_j + skin, sorted by (i, j), so
 * the list (and the gather order) is the same whatever built it. Tangential histories of pairs
 * present in the old list are carried over by a merge of the two sorted lists. */
int uhpc_sim_rebuild_neighbours(uhpc_sim *s)
{
    size_t np = s->np;
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    double rmax = 0;
    for (size_t i = 0; i < np; i++) {
        for (int k = 0; k < 3; k++) {
            double c = s->x[3 * i + k];
            if (!isfinite(c))
                return uhpc_error_set(UHPC_EINTERNAL,
                                      "particle %zu has a non-finite position (unstable run: "
                                      "time step too large?)",
                                      i);
            lo[k] = c < lo[k] ? c : lo[k];
            hi[k] = c > hi[k] ? c : hi[k];
        }
        rmax = s->R[i] > rmax ? s->R[i] : rmax;
    }
    double cell = 2 * rmax + s->skin;
    long n[3];
    for (;;) {
        double tot = 1;
        for (int k = 0; k < 3; k++) {
            n[k] = np ? (long)floor((hi[k] - lo[k]) / cell) + 1 : 1;
            tot *= (double)n[k];
        }
        if (tot <= 8.0 * (double)np + 64)
            break;
        cell *= 1.5; /* far-flung fragments: coarser cells keep memory bounded */
    }
    size_t ncell = (size_t)(n[0] * n[1] * n[2]);
    int32_t *cstart = uhpc_calloc(ncell + 1, sizeof(int32_t), "cell list");
    int32_t *cid = uhpc_calloc(np + 1, sizeof(int32_t), "cell list");
    int32_t *order = uhpc_calloc(np + 1, sizeof(int32_t), "cell list");
    size_t cap = s->nc_cap > 16 ? s->nc_cap : 8 * np + 16, nn = 0;
    int32_t *ni = malloc(cap * sizeof(int32_t)), *nj = malloc(cap * sizeof(int32_t));
    int32_t tmp[4096];
    int rc = -1;
    if (!cstart || !cid || !order || !ni || !nj) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory building the neighbour list");
        goto done;
    }
    uhpc_mem_advise_huge(ni, cap * sizeof(int32_t));
    uhpc_mem_advise_huge(nj, cap * sizeof(int32_t));
    for (size_t i = 0; i < np; i++) {
        long c[3];
        for (int k = 0; k < 3; k++) {
            c[k] = (long)floor((s->x[3 * i + k] - lo[k]) / cell);
            c[k] = c[k] < 0 ? 0 : (c[k] >= n[k] ? n[k] - 1 : c[k]);
        }
        cid[i] = (int32_t)((c[2] * n[1] + c[1]) * n[0] + c[0]);
        cstart[cid[i] + 1]++;
    }
    for (size_t c = 0; c < ncell; c++)
        cstart[c + 1] += cstart[c];
    {
        int32_t *fill = uhpc_calloc(ncell + 1, sizeof(int32_t), "cell list");
        if (!fill)
            goto done;
        memcpy(fill, cstart, (ncell + 1) * sizeof(int32_t));
        for (size_t i = 0; i < np; i++)
            order[fill[cid[i]]++] = (int32_t)i;
        free(fill);
    }
    for (size_t i = 0; i < np; i++) {
        long c0 = cid[i] % n[0], c1 = (cid[i] / n[0]) % n[1], c2 = cid[i] / (n[0] * n[1]);
        int nt = 0;
        for (long dz = -1; dz <= 1; dz++)
            for (long dy = -1; dy <= 1; dy++)
                for (long dx = -1; dx <= 1; dx++) {
                    long a = c0 + dx, b = c1 + dy, c = c2 + dz;
                    if (a < 0 || b < 0 || c < 0 || a >= n[0] || b >= n[1] || c >= n[2])
                        continue;
                    long cc = (c * n[1] + b) * n[0] + a;
                    for (int32_t q = cstart[cc]; q < cstart[cc + 1]; q++) {
                        int32_t j = order[q];
                        if ((size_t)j <= i)
                            continue;
                        double d2 = 0;
                        for (int k = 0; k < 3; k++) {
                            double e = s->x[3 * j + k] - s->x[3 * i + k];
                            d2 += e * e;
                        }
                        double r = s->R[i] + s->R[j] + s->skin;
                        if (d2 < r * r) {
                            if (nt == (int)(sizeof tmp / sizeof tmp[0])) {
                                uhpc_error_set(UHPC_EINTERNAL,
                                               "particle %zu has more than %d neighbours", i, nt);
                                goto done;
                            }
                            tmp[nt++] = j;
                        }
                    }
                }
        for (int a = 1; a < nt; a++) { /* insertion sort: lists are short */
            int32_t v = tmp[a];
            int b = a - 1;
            while (b >= 0 && tmp[b] > v) {
                tmp[b + 1] = tmp[b];
                b--;
            }
            tmp[b + 1] = v;
        }
        if (nn + nt > cap) {
            while (nn + nt > cap)
                cap *= 2;
            int32_t *a = realloc(ni, cap * sizeof(int32_t)),
                    *b = a ? realloc(nj, cap * sizeof(int32_t)) : NULL;
            if (a)
                ni = a;
            if (b)
                nj = b;
            if (!a || !b) {
                uhpc_error_set(UHPC_ENOMEM, "out of memory growing the neighbour list");
                goto done;
            }
        }
        for (int a = 0; a < nt; a++) {
            ni[nn] = (int32_t)i;
            nj[nn] = tmp[a];
            nn++;
        }
    }
    {
        double *ft = calloc(3 * cap, sizeof(double));
        double *fi = calloc(3 * cap, sizeof(double)), *ti = calloc(3 * cap, sizeof(double));
        double *tj = calloc(3 * cap, sizeof(double)), *e = calloc(cap, sizeof(double));
        if (!ft || !fi || !ti || !tj || !e) {
            free(ft), free(fi), free(ti), free(tj), free(e);
            uhpc_error_set(UHPC_ENOMEM, "out of memory for contact histories");
            goto done;
        }
        uhpc_mem_advise_huge(ft, 3 * cap * sizeof(double));
        uhpc_mem_advise_huge(fi, 3 * cap * sizeof(double));
        uhpc_mem_advise_huge(ti, 3 * cap * sizeof(double));
        uhpc_mem_advise_huge(tj, 3 * cap * sizeof(double));
        uhpc_mem_advise_huge(e, cap * sizeof(double));
        size_t a = 0;
        for (size_t c = 0; c < nn; c++) {
            while (a < s->nc && (s->ci[a] < ni[c] || (s->ci[a] == ni[c] && s->cj[a] < nj[c])))
                a++;
            if (a < s->nc && s->ci[a] == ni[c] && s->cj[a] == nj[c]) {
                memcpy(ft + 3 * c, s->c_ft + 3 * a, 3 * sizeof(double));
                memcpy(fi + 3 * c, s->c_fi + 3 * a, 3 * sizeof(double));
                memcpy(ti + 3 * c, s->c_ti + 3 * a, 3 * sizeof(double));
                memcpy(tj + 3 * c, s->c_tj + 3 * a, 3 * sizeof(double));
                e[c] = s->c_e[a];
            }
        }
        free(s->ci), free(s->cj), free(s->c_ft), free(s->c_fi), free(s->c_ti), free(s->c_tj);
        free(s->c_e);
        s->ci = ni;
        s->cj = nj;
        ni = nj = NULL;
        s->c_ft = ft;
        s->c_fi = fi;
        s->c_ti = ti;
        s->c_tj = tj;
        s->c_e = e;
        s->nc = nn;
        s->nc_cap = cap;
    }
    memcpy(s->x_ref, s->x, 3 * np * sizeof(double));
    s->n_rebuilds++;
    rc = uhpc_sim_contact_csr(s);
done:
    free(cstart);
    free(cid);
    free(order);
    free(ni);
    free(nj);
    return rc;
}

/* Every loop here is per element and independent, so OpenMP changes no value; it spreads the
 * first touch of the fresh state (over a gigabyte at paper scale) over the cores. */
static int sim_init(uhpc_sim *s, const uhpc_scene *sc, double dt, double skin, double damping,
                    int break_at_zero_cap, int borrow)
{
    memset(s, 0, sizeof *s);
    size_t np = sc->np, nb = sc->nb;
    s->np = np;
    s->nb = nb;
    s->dt = dt;
    s->skin = skin;
    s->damping = damping;
#define AL(field, n, type)                                                                         \
    do {                                                                                           \
        if (!(s->field = uhpc_calloc((n) + 1, sizeof(type), "simulation state " #field)))          \
            goto fail;                                                                             \
    } while (0)
#define ALC(field, n, type, src)                                                                   \
    do {                                                                                           \
        if (!(s->field = uhpc_malloc(((n) + 1) * sizeof(type), "simulation state " #field)))       \
            goto fail;                                                                             \
        copy_par(s->field, src, (n) * sizeof(type));                                               \
    } while (0)
    if (borrow) {
        s->borrowed = 1;
        s->R = sc->radius, s->phase = sc->phase, s->bi = sc->bi, s->bj = sc->bj;
        s->btype = sc->btype, s->L_init = sc->L_init, s->d_init = sc->d_init;
        s->delta_n = sc->delta_n, s->delta_s = sc->delta_s;
    } else {
        ALC(R, np, double, sc->radius);
        ALC(phase, np, uint8_t, sc->phase);
        ALC(bi, nb, int32_t, sc->bi);
        ALC(bj, nb, int32_t, sc->bj);
        ALC(btype, nb, uint8_t, sc->btype);
        ALC(L_init, nb, double, sc->L_init);
        ALC(d_init, nb, double, sc->d_init);
        ALC(delta_n, nb, double, sc->delta_n);
        ALC(delta_s, nb, double, sc->delta_s);
    }
    ALC(x, 3 * np, double, sc->pos);
    AL(v, 3 * np, double);
    AL(w, 3 * np, double);
    AL(f, 3 * np, double);
    AL(t, 3 * np, double);
    AL(inv_m, np, double);
    AL(inv_I, np, double);
    AL(m, np, double);
    AL(wall_ft, 6 * np, double);
    AL(wall_f, 6 * np, double);
    AL(wall_e, np, double);
    AL(x_ref, 3 * np, double);
    AL(bs, nb, uhpc_bond_state);
    AL(bond_fi, 3 * nb, double);
    AL(bond_ti, 3 * nb, double);
    AL(bond_tj, 3 * nb, double);
    AL(bond_e, nb, double);
#undef AL
#undef ALC
#pragma omp parallel for schedule(static)
    for (size_t i = 0; i < np; i++) {
        const uhpc_particle_material *pm = &sc->pmat[sc->phase[i]];
        double R = sc->radius[i];
        s->m[i] = pm->density * 4.0 / 3.0 * UHPC_PI * R * R * R;
        s->inv_m[i] = 1.0 / s->m[i];
        s->inv_I[i] = 1.0 / (0.4 * s->m[i] * R * R);
    }
    for (int a = 0; a < UHPC_NPHASES; a++) {
        s->pE[a] = sc->pmat[a].E;
        s->pnu[a] = sc->pmat[a].nu;
        s->pmu[a] = sc->pmat[a].mu_sl;
        for (int b = 0; b < UHPC_NPHASES; b++) {
            s->c_kn[a][b] = uhpc_pair_stiffness(sc->pmat[a].kn, sc->pmat[b].kn);
            s->c_ks[a][b] = uhpc_pair_stiffness(sc->pmat[a].ks, sc->pmat[b].ks);
            s->c_mu[a][b] = fmin(sc->pmat[a].mu_sl, sc->pmat[b].mu_sl);
        }
    }
    for (int k = 0; k < UHPC_NBONDTYPES; k++)
        if (uhpc_bond_params_make(&sc->bmat[k], break_at_zero_cap, &s->bpar[k]))
            goto fail;
    size_t coincident = SIZE_MAX; /* the first bond of two coincident particles */
#pragma omp parallel for schedule(static) reduction(min : coincident)
    for (size_t b = 0; b < nb; b++) {
        uhpc_v3 xi = v3_load(s->x + 3 * s->bi[b]), xj = v3_load(s->x + 3 * s->bj[b]);
        if (!(v3_norm(v3_sub(xj, xi)) > 0) && b < coincident)
            coincident = b;
        uhpc_bond_state_init(&s->bs[b], s->d_init[b], s->bpar[s->btype[b]].sigma_yield);
    }
    if (coincident != SIZE_MAX) {
        uhpc_error_set(UHPC_EFORMAT, "bond %zu joins two coincident particles", coincident);
        goto fail;
    }
    if (build_bond_csr(s))
        goto fail;
    s->pl.mode = UHPC_PLATEN_FIXED;
    s->pl.z_bot = sc->z_bottom;
    s->pl.z_top = s->pl.z_top0 = sc->z_top;
    s->H0 = sc->z_top - sc->z_bottom;
    s->area = uhpc_scene_cross_section(sc);
    double t0 = uhpc_now();
    if (uhpc_sim_rebuild_neighbours(s))
        goto fail;
    s->n_rebuilds = 0;
    double t1 = uhpc_now();
    double Ft, Fb;
    uhpc_cpu_forces(s, &Ft, &Fb); /* forces at t = 0 for the first half-kick */
    s->t_neighbours = t1 - t0;
    s->t_forces = uhpc_now() - t1;
    s->pl.F_top = Ft;
    s->pl.F_bot = Fb;
    return 0;
fail:
    uhpc_sim_free(s);
    return -1;
}

int uhpc_sim_init(uhpc_sim *s, const uhpc_scene *sc, double dt, double skin, double damping,
                  int break_at_zero_cap)
{
    return sim_init(s, sc, dt, skin, damping, break_at_zero_cap, 0);
}

int uhpc_sim_init_borrow(uhpc_sim *s, const uhpc_scene *sc, double dt, double skin, double damping,
                         int break_at_zero_cap)
{
    return sim_init(s, sc, dt, skin, damping, break_at_zero_cap, 1);
}

/* Largest eigenfrequency bounded by Gershgorin row sums of the (mass-scaled) stiffness matrix,
 * rotations scaled by the radius so translational and rotational rows have the same units:
 * translational row  sum_b (2 k_n + 4 k_s) over bonds and near contacts (+ wall springs) / m,
 * rotational row     sum_b (4 k_s + 2 (k_bend + k_tors) / R^2) / (I / R^2).
 * Near contacts: Verlet pairs with a gap below 5 % of R_i + R_j (they may close during the run);
 * platen contacts: Hertz stiffness at an overlap of 5 % of R for particles within the skin.
 * dt_crit = 2 / omega_max is then a lower bound of the true stability limit of velocity Verlet. */
double uhpc_sim_dt_critical(const uhpc_sim *s)
{
    size_t np = s->np;
    double *st = calloc(np + 1, sizeof(double)), *sr = calloc(np + 1, sizeof(double));
    if (!st || !sr) {
        free(st), free(sr);
        return 0;
    }
    for (size_t b = 0; b < s->nb; b++) {
        if (s->bs[b].flags & UHPC_BF_BROKEN)
            continue;
        double kn, ks, kb, kt;
        uhpc_bond_stiffness(&s->bpar[s->btype[b]], s->bs[b].d, s->L_init[b], &kn, &ks, &kb, &kt);
        int32_t e[2] = {s->bi[b], s->bj[b]};
        for (int q = 0; q < 2; q++) {
            double R = s->R[e[q]];
            st[e[q]] += 2 * kn + 4 * ks;
            sr[e[q]] += 4 * ks + 2 * (kb + kt) / (R * R);
        }
    }
    for (size_t c = 0; c < s->nc; c++) {
        int32_t i = s->ci[c], j = s->cj[c];
        double d = 0;
        for (int k = 0; k < 3; k++)
            d += (s->x[3 * j + k] - s->x[3 * i + k]) * (s->x[3 * j + k] - s->x[3 * i + k]);
        d = sqrt(d);
        double rr = s->R[i] + s->R[j];
        if (d - rr > 0.05 * rr)
            continue;
        double kn = s->c_kn[s->phase[i]][s->phase[j]], ks = s->c_ks[s->phase[i]][s->phase[j]];
        st[i] += 2 * kn + 4 * ks;
        st[j] += 2 * kn + 4 * ks;
        sr[i] += 4 * ks;
        sr[j] += 4 * ks;
    }
    double w2 = 0;
    for (size_t i = 0; i < np; i++) {
        double R = s->R[i], z = s->x[3 * i + 2];
        int ph = s->phase[i];
        if (z - R < s->pl.z_bot + s->skin || z + R > s->pl.z_top - s->skin) {
            double kh = uhpc_hertz_wall_stiffness(R, s->pE[ph], s->pnu[ph], 0.05 * R);
            double G = s->pE[ph] / (2 * (1 + s->pnu[ph]));
            double km = 8 * G / (2 - s->pnu[ph]) * sqrt(0.05) * R;
            st[i] += kh + 2 * km;
            sr[i] += 2 * km;
        }
        double a = st[i] * s->inv_m[i];
        double b = sr[i] * R * R * s->inv_I[i];
        w2 = fmax(w2, fmax(a, b));
    }
    free(st);
    free(sr);
    return w2 > 0 ? 2.0 / sqrt(w2) : INFINITY;
}

void uhpc_sim_stress_tensors(const uhpc_sim *s, double *out)
{
    memset(out, 0, 9 * s->np * sizeof(double));
    for (size_t p = 0; p < s->np; p++) {
        double *o = out + 9 * p;
        uhpc_v3 xp = v3_load(s->x + 3 * p);
        double Rp = s->R[p];
        for (int32_t q = s->b_off[p]; q < s->b_off[p + 1]; q++) {
            int32_t b = s->b_idx[q] >> 1, side = s->b_idx[q] & 1;
            if (s->bs[b].flags & UHPC_BF_BROKEN)
                continue;
            int32_t o2 = side ? s->bi[b] : s->bj[b];
            uhpc_v3 d = v3_sub(v3_load(s->x + 3 * o2), xp);
            double dist = v3_norm(d);
            double arm = dist * Rp / (Rp + s->R[o2]);
            uhpc_v3 r = v3_scale(d, arm / dist);
            uhpc_v3 f = v3_load(s->bond_fi + 3 * b);
            if (side)
                f = v3_scale(f, -1);
            double rv[3] = {r.x, r.y, r.z}, fv[3] = {f.x, f.y, f.z};
            for (int a = 0; a < 3; a++)
                for (int c = 0; c < 3; c++)
                    o[3 * a + c] += rv[a] * fv[c];
        }
        for (int32_t q = s->c_off[p]; q < s->c_off[p + 1]; q++) {
            int32_t c = s->c_idx[q] >> 1, side = s->c_idx[q] & 1;
            int32_t o2 = side ? s->ci[c] : s->cj[c];
            uhpc_v3 d = v3_sub(v3_load(s->x + 3 * o2), xp);
            double dist = v3_norm(d), ov = Rp + s->R[o2] - dist;
            if (!(ov > 0))
                continue;
            uhpc_v3 r = v3_scale(d, (Rp - 0.5 * ov) / dist);
            uhpc_v3 f = v3_load(s->c_fi + 3 * c);
            if (side)
                f = v3_scale(f, -1);
            double rv[3] = {r.x, r.y, r.z}, fv[3] = {f.x, f.y, f.z};
            for (int a = 0; a < 3; a++)
                for (int k = 0; k < 3; k++)
                    o[3 * a + k] += rv[a] * fv[k];
        }
        for (int wl = 0; wl < 2; wl++) {
            const double *f = s->wall_f + 6 * p + 3 * wl;
            if (f[0] == 0 && f[1] == 0 && f[2] == 0)
                continue;
            double gap = wl == 0 ? xp.z - s->pl.z_bot : s->pl.z_top - xp.z;
            double rz = wl == 0 ? -gap : gap;
            for (int k = 0; k < 3; k++)
                o[3 * 2 + k] += rz * f[k];
        }
        double V = 4.0 / 3.0 * UHPC_PI * Rp * Rp * Rp;
        for (int k = 0; k < 9; k++)
            o[k] /= V;
    }
}

/* sum of a[i] (stride 1) in fixed blocks, block partials summed in order */
static double block_sum(const double *a, size_t n)
{
    double tot = 0;
    for (size_t b0 = 0; b0 < n; b0 += UHPC_REDUCE_BLOCK) {
        size_t b1 = b0 + UHPC_REDUCE_BLOCK < n ? b0 + UHPC_REDUCE_BLOCK : n;
        double part = 0;
        for (size_t i = b0; i < b1; i++)
            part += a[i];
        tot += part;
    }
    return tot;
}

void uhpc_sim_reduce(const uhpc_sim *s, uhpc_reductions *r)
{
    r->step = s->step;
    r->time = (double)s->step * s->dt;
    r->F_top = s->pl.F_top;
    r->F_bot = s->pl.F_bot;
    r->z_top = s->pl.z_top;
    r->z_bot = s->pl.z_bot;
    r->strain = (s->H0 - (s->pl.z_top - s->pl.z_bot)) / s->H0;
    r->stress = s->pl.F_top / s->area;
    /* kinetic energy in fixed particle blocks */
    double ke = 0;
    for (size_t b0 = 0; b0 < s->np; b0 += UHPC_REDUCE_BLOCK) {
        size_t b1 = b0 + UHPC_REDUCE_BLOCK < s->np ? b0 + UHPC_REDUCE_BLOCK : s->np;
        double part = 0;
        for (size_t i = b0; i < b1; i++) {
            const double *v = s->v + 3 * i, *w = s->w + 3 * i;
            part += 0.5 * s->m[i] * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) +
                    0.5 / s->inv_I[i] * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
        }
        ke += part;
    }
    r->ke = ke;
    r->ee = block_sum(s->bond_e, s->nb) + block_sum(s->c_e, s->nc) + block_sum(s->wall_e, s->np);
    long long nfn = 0, nfs = 0;
    for (int k = 0; k < UHPC_NBONDTYPES; k++)
        r->broken[k] = 0;
    for (size_t b = 0; b < s->nb; b++) {
        nfn += s->bs[b].n_fat_n;
        nfs += s->bs[b].n_fat_s;
        if (s->bs[b].flags & UHPC_BF_BROKEN)
            r->broken[s->btype[b]]++;
    }
    r->fatigue_n = nfn;
    r->fatigue_s = nfs;
    r->fatigue_events = nfn + nfs;
    r->rebuilds = s->n_rebuilds;
}
