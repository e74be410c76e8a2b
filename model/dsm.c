/* Direct stiffness method for the bonded-particle network (paper Section 5.4: "To estimate an
 * initial parameter set, a linearization-based technique has been used. Here, the strategy
 * based on the direct stiffness method has been applied").
 *
 * Every particle has 6 degrees of freedom (translation u, rotation theta). A parallel bond is
 * the linearisation of the solver's bond law (Eqs. 2-3 and their shear, bending and torsion
 * analogues): with n the unit axis i -> j, L = L_init, lever arms r_i, r_j to the contact plane
 * (split in the ratio of the radii, as solver/laws/bond_common.h does), the generalised strains
 *   dn  = n . (u_j - u_i)                                          normal   E A / L
 *   dt  = P_t [(u_j - r_j theta_j x n) - (u_i + r_i theta_i x n)]  shear    G A / L
 *   dtn = n . (theta_j - theta_i)                                  torsion  G J / L
 *   dtb = P_t (theta_j - theta_i)                                  bending  E I / L
 * store the energy 1/2 e^T D e, so the element stiffness is B^T D B. A touching pair adds the
 * linear contact springs k_n (normal, compression only: active set) and k_s (tangential at the
 * contact point). Particles touching the bottom platen are held (u = 0), those touching the top
 * platen get u = (0, 0, -strain H): rigid, bonded platens. The free system is solved with GSL's
 * sparse GMRES after symmetric Jacobi scaling; the top reaction gives the modulus, the bond
 * generalised strains give the stresses of Eqs. 11-12 per bond. */
#include "uhpc/core.h"
#include "uhpc/model.h"

#include <gsl/gsl_blas.h>
#include <gsl/gsl_spblas.h>
#include <gsl/gsl_splinalg.h>
#include <gsl/gsl_spmatrix.h>
#include <gsl/gsl_vector.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

void uhpc_dsm_opts_default(uhpc_dsm_opts *o)
{
    memset(o, 0, sizeof *o);
    o->strain = 1e-3;
    o->contacts = 1;
    o->tol = 1e-10;
    o->max_iter = 200000; /* CG iterations per active-set pass */
}

void uhpc_dsm_result_free(uhpc_dsm_result *r)
{
    free(r->bond_tension);
    free(r->bond_shear);
    free(r->bond_normal);
    memset(r, 0, sizeof *r);
}

/* One element's strain-displacement rows (6 x 12) for a pair with axis n and lever arms ri, rj.
 * Columns: u_i (0-2), theta_i (3-5), u_j (6-8), theta_j (9-11). Rows: dn, dt1, dt2, dtn, dtb1,
 * dtb2. */
static void element_B(const double n[3], double ri, double rj, double B[6][12])
{
    double t1[3], t2[3];
    /* any unit vector orthogonal to n, then t2 = n x t1 */
    double a[3] = {fabs(n[0]) < 0.9 ? 1.0 : 0.0, fabs(n[0]) < 0.9 ? 0.0 : 1.0, 0.0};
    double dot = a[0] * n[0] + a[1] * n[1] + a[2] * n[2];
    for (int k = 0; k < 3; k++)
        t1[k] = a[k] - dot * n[k];
    double l = sqrt(t1[0] * t1[0] + t1[1] * t1[1] + t1[2] * t1[2]);
    for (int k = 0; k < 3; k++)
        t1[k] /= l;
    t2[0] = n[1] * t1[2] - n[2] * t1[1];
    t2[1] = n[2] * t1[0] - n[0] * t1[2];
    t2[2] = n[0] * t1[1] - n[1] * t1[0];
    memset(B, 0, sizeof(double) * 72);
    const double *t[2] = {t1, t2};
    for (int k = 0; k < 3; k++) {
        B[0][k] = -n[k];
        B[0][6 + k] = n[k];
        B[3][3 + k] = -n[k];
        B[3][9 + k] = n[k];
    }
    for (int q = 0; q < 2; q++) {
        /* t . (theta x m) = theta . (m x t); m = r_i n for i (subtracted), -r_j n for j */
        double nxt[3] = {n[1] * t[q][2] - n[2] * t[q][1], n[2] * t[q][0] - n[0] * t[q][2],
                         n[0] * t[q][1] - n[1] * t[q][0]};
        for (int k = 0; k < 3; k++) {
            B[1 + q][k] = -t[q][k];
            B[1 + q][6 + k] = t[q][k];
            B[1 + q][3 + k] = -ri * nxt[k];
            B[1 + q][9 + k] = -rj * nxt[k];
            B[4 + q][3 + k] = -t[q][k];
            B[4 + q][9 + k] = t[q][k];
        }
    }
}

typedef struct {
    int i, j;
    double n[3], ri, rj;
    double D[6]; /* diagonal stiffness of the generalised strains */
} element;

static void pair_geometry(const uhpc_scene *s, int i, int j, element *e, double *dist)
{
    const double *xi = s->pos + 3 * i, *xj = s->pos + 3 * j;
    double dx[3] = {xj[0] - xi[0], xj[1] - xi[1], xj[2] - xi[2]};
    double d = sqrt(dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2]);
    for (int k = 0; k < 3; k++)
        e->n[k] = dx[k] / d;
    double Ri = s->radius[i], Rj = s->radius[j];
    e->ri = d * Ri / (Ri + Rj);
    e->rj = d * Rj / (Ri + Rj);
    e->i = i;
    e->j = j;
    *dist = d;
}

/* prescribed-DOF state: 0 free, 1 bottom (u = 0), 2 top (u_z = -Delta, u_x = u_y = 0) */
static int dof_kind(const uhpc_scene *s, size_t p, double tol)
{
    double z = s->pos[3 * p + 2], r = s->radius[p];
    if (z - r <= s->z_bottom + tol)
        return 1;
    if (z + r >= s->z_top - tol)
        return 2;
    return 0;
}

/* Conjugate gradients on the Jacobi-scaled stiffness matrix, which is symmetric positive
 * definite once the platen DOFs are eliminated (bond elements B^T D B, linear contact springs).
 * GSL's sparse solvers offer only GMRES; restarted GMRES spent almost all its time in the
 * Gram-Schmidt dot products and did not finish a 6,042-particle network in 13 minutes
 * (docs/benchmarks.md), where CG needs two dot products per iteration. Built from GSL's sparse
 * matrix-vector product and BLAS. Returns 0 on convergence (||r|| <= tol ||b||), 1 when the
 * iteration limit is reached, -1 on a breakdown (p^T A p <= 0: not positive definite). */
static int cg_solve(const gsl_spmatrix *A, const gsl_vector *b, gsl_vector *x, double tol,
                    long maxit, long *iters, double *relres)
{
    size_t n = b->size;
    gsl_vector *r = gsl_vector_alloc(n), *p = gsl_vector_alloc(n), *Ap = gsl_vector_alloc(n);
    int rc = 1;
    *iters = 0;
    *relres = NAN;
    if (!r || !p || !Ap) {
        rc = -2;
        goto out;
    }
    double bn = gsl_blas_dnrm2(b);
    if (bn == 0) {
        gsl_vector_set_zero(x);
        *relres = 0;
        rc = 0;
        goto out;
    }
    gsl_vector_memcpy(r, b); /* r = b - A x */
    gsl_spblas_dgemv(CblasNoTrans, -1.0, A, x, 1.0, r);
    gsl_vector_memcpy(p, r);
    double rr = 0;
    gsl_blas_ddot(r, r, &rr);
    for (long it = 0; it < maxit; it++) {
        *relres = sqrt(rr) / bn;
        if (*relres <= tol) {
            rc = 0;
            break;
        }
        gsl_spblas_dgemv(CblasNoTrans, 1.0, A, p, 0.0, Ap);
        double pAp = 0;
        gsl_blas_ddot(p, Ap, &pAp);
        if (!(pAp > 0)) {
            rc = -1;
            break;
        }
        double a = rr / pAp, rr1 = 0;
        gsl_blas_daxpy(a, p, x);
        gsl_blas_daxpy(-a, Ap, r);
        gsl_blas_ddot(r, r, &rr1);
        gsl_blas_dscal(rr1 / rr, p); /* p = r + beta p */
        gsl_blas_daxpy(1.0, r, p);
        rr = rr1;
        *iters = it + 1;
    }
    if (rc == 1)
        *relres = sqrt(rr) / bn;
out:
    gsl_vector_free(r);
    gsl_vector_free(p);
    gsl_vector_free(Ap);
    return rc;
}

int uhpc_dsm_solve(const uhpc_scene *s, const uhpc_dsm_opts *o, uhpc_dsm_result *res)
{
    memset(res, 0, sizeof *res);
    const size_t np = s->np, nb = s->nb;
    if (!np || !nb)
        return uhpc_error_set(UHPC_EINVAL, "direct stiffness: the scene has no particles or bonds");
    const double H = s->z_top - s->z_bottom, A = uhpc_scene_cross_section(s);
    if (!(H > 0) || !(A > 0))
        return uhpc_error_set(UHPC_EINVAL,
                              "direct stiffness: specimen height %g m or cross "
                              "section %g m^2 is not positive",
                              H, A);
    const double Delta = o->strain * H;
    double rmean = 0;
    for (size_t p = 0; p < np; p++)
        rmean += s->radius[p];
    rmean /= np;
    const double tol = 1e-6 * rmean;
    /* DOF numbering: free DOFs get 0..nf-1, prescribed ones -1 */
    long *map = malloc(6 * np * sizeof *map);
    double *up = calloc(6 * np, sizeof *up); /* prescribed values */
    int *kind = malloc(np * sizeof *kind);
    /* elements: bonds, then candidate contacts (touching bonded pairs) */
    element *el = malloc((2 * nb) * sizeof *el);
    int *active = malloc((2 * nb) * sizeof *active);
    res->bond_tension = calloc(nb, sizeof *res->bond_tension);
    res->bond_shear = calloc(nb, sizeof *res->bond_shear);
    res->bond_normal = calloc(nb, sizeof *res->bond_normal);
    if (!map || !up || !kind || !el || !active || !res->bond_tension || !res->bond_shear ||
        !res->bond_normal) {
        free(map);
        free(up);
        free(kind);
        free(el);
        free(active);
        uhpc_dsm_result_free(res);
        return uhpc_error_set(UHPC_ENOMEM, "direct stiffness: out of memory");
    }
    long nf = 0;
    for (size_t p = 0; p < np; p++) {
        kind[p] = dof_kind(s, p, tol);
        for (int k = 0; k < 6; k++) {
            /* platen particles: translations prescribed, rotations free */
            if (kind[p] && k < 3) {
                map[6 * p + k] = -1;
                up[6 * p + k] = (kind[p] == 2 && k == 2) ? -Delta : 0.0;
            } else {
                map[6 * p + k] = nf++;
            }
        }
        res->n_bottom += kind[p] == 1;
        res->n_top += kind[p] == 2;
    }
    int rc = 0;
    if (!res->n_bottom || !res->n_top) {
        rc = uhpc_error_set(
            UHPC_EINVAL, "direct stiffness: no particle touches the %s platen (z = %g m)",
            res->n_bottom ? "top" : "bottom", res->n_bottom ? s->z_top : s->z_bottom);
        goto done;
    }
    size_t ne = 0;
    for (size_t b = 0; b < nb; b++) {
        double dist;
        element *e = &el[ne];
        pair_geometry(s, s->bi[b], s->bj[b], e, &dist);
        const uhpc_bond_material *m = &s->bmat[s->btype[b]];
        double d = s->d_init[b], L = s->L_init[b];
        double Ab = 0.25 * M_PI * d * d, I = M_PI * d * d * d * d / 64.0, J = 2 * I;
        double G = m->E_b / (2.0 * (1.0 + m->nu_b));
        e->D[0] = m->E_b * Ab / L;
        e->D[1] = e->D[2] = G * Ab / L;
        e->D[3] = G * J / L;
        e->D[4] = e->D[5] = m->E_b * I / L;
        active[ne] = 1;
        ne++;
    }
    size_t nbond_el = ne;
    if (o->contacts) {
        for (size_t b = 0; b < nb; b++) {
            int i = s->bi[b], j = s->bj[b];
            double dist;
            element *e = &el[ne];
            pair_geometry(s, i, j, e, &dist);
            if (dist > (s->radius[i] + s->radius[j]) * (1 + 1e-9))
                continue;
            const uhpc_particle_material *pi = &s->pmat[s->phase[i]], *pj = &s->pmat[s->phase[j]];
            double kn = pi->kn + pj->kn > 0 ? 2 * pi->kn * pj->kn / (pi->kn + pj->kn) : 0;
            double ks = pi->ks + pj->ks > 0 ? 2 * pi->ks * pj->ks / (pi->ks + pj->ks) : 0;
            /* contact point at the particle surfaces */
            e->ri = s->radius[i];
            e->rj = s->radius[j];
            e->D[0] = kn;
            e->D[1] = e->D[2] = ks;
            e->D[3] = e->D[4] = e->D[5] = 0;
            active[ne] = 1;
            ne++;
        }
    }
    res->n_contacts = ne - nbond_el;
    res->ndof = (size_t)nf;
    double *u = calloc(6 * np, sizeof *u);
    double *diag = calloc(nf ? nf : 1, sizeof *diag);
    double *fint = calloc(6 * np, sizeof *fint);
    if (!u || !diag || !fint) {
        free(u);
        free(diag);
        free(fint);
        rc = uhpc_error_set(UHPC_ENOMEM, "direct stiffness: out of memory");
        goto done;
    }
    int settled = 0;
    for (int pass = 0; pass < 10; pass++) {
        gsl_spmatrix *T = gsl_spmatrix_alloc_nzmax(nf, nf, 144 * ne + nf, GSL_SPMATRIX_COO);
        gsl_vector *rhs = gsl_vector_calloc(nf), *x = gsl_vector_calloc(nf);
        if (!T || !rhs || !x) {
            if (T)
                gsl_spmatrix_free(T);
            if (rhs)
                gsl_vector_free(rhs);
            if (x)
                gsl_vector_free(x);
            rc = uhpc_error_set(UHPC_ENOMEM, "direct stiffness: out of memory");
            break;
        }
        memset(diag, 0, nf * sizeof *diag);
        for (size_t q = 0; q < ne; q++) {
            if (!active[q])
                continue;
            const element *e = &el[q];
            double B[6][12], K[12][12];
            element_B(e->n, e->ri, e->rj, B);
            for (int a = 0; a < 12; a++)
                for (int c = 0; c < 12; c++) {
                    double v = 0;
                    for (int r = 0; r < 6; r++)
                        v += B[r][a] * e->D[r] * B[r][c];
                    K[a][c] = v;
                }
            long g[12];
            for (int k = 0; k < 6; k++) {
                g[k] = 6L * e->i + k;
                g[6 + k] = 6L * e->j + k;
            }
            for (int a = 0; a < 12; a++) {
                long ra = map[g[a]];
                if (ra < 0)
                    continue;
                for (int c = 0; c < 12; c++) {
                    if (K[a][c] == 0)
                        continue;
                    long cc = map[g[c]];
                    if (cc >= 0) {
                        gsl_spmatrix_set(T, ra, cc, gsl_spmatrix_get(T, ra, cc) + K[a][c]);
                        if (ra == cc)
                            diag[ra] += K[a][c];
                    } else {
                        rhs->data[ra] -= K[a][c] * up[g[c]];
                    }
                }
            }
        }
        /* DOFs without stiffness (isolated particles or rotations of a bondless particle) get
         * a unit spring so that the system stays regular; their displacement is then 0. */
        double dmax = 0;
        for (long k = 0; k < nf; k++)
            dmax = fmax(dmax, diag[k]);
        for (long k = 0; k < nf; k++)
            if (!(diag[k] > 1e-14 * dmax)) {
                gsl_spmatrix_set(T, k, k, gsl_spmatrix_get(T, k, k) + (dmax > 0 ? dmax : 1.0));
                diag[k] += dmax > 0 ? dmax : 1.0;
            }
        /* symmetric Jacobi scaling: S K S y = S f, u = S y, S = diag(K)^(-1/2) */
        gsl_spmatrix *C = gsl_spmatrix_compress(T, GSL_SPMATRIX_CSC);
        gsl_spmatrix_free(T);
        if (!C) {
            gsl_vector_free(rhs);
            gsl_vector_free(x);
            rc = uhpc_error_set(UHPC_ENOMEM, "direct stiffness: out of memory");
            break;
        }
        for (long col = 0; col < nf; col++)
            for (int k = C->p[col]; k < C->p[col + 1]; k++)
                C->data[k] /= sqrt(diag[C->i[k]] * diag[col]);
        for (long k = 0; k < nf; k++)
            rhs->data[k] /= sqrt(diag[k]);
        /* warm start from the previous active set's solution: a pass changes only the few
         * contacts that opened or closed, so most of the answer is already known */
        if (pass > 0)
            for (size_t p = 0; p < np; p++)
                for (int k = 0; k < 6; k++) {
                    long m = map[6 * p + k];
                    if (m >= 0)
                        x->data[m] = u[6 * p + k] * sqrt(diag[m]);
                }
        long cg_it = 0;
        double cg_res = NAN;
        int cg = cg_solve(C, rhs, x, o->tol, o->max_iter, &cg_it, &cg_res);
        res->iterations += (int)cg_it;
        res->residual = cg_res;
        int status = cg == 0 ? GSL_SUCCESS : GSL_CONTINUE;
        if (cg == -1) {
            /* not positive definite (should not happen): GSL's GMRES, which does not need it */
            gsl_splinalg_itersolve *w =
                gsl_splinalg_itersolve_alloc(gsl_splinalg_itersolve_gmres, nf, nf < 200 ? nf : 200);
            double bnorm = gsl_blas_dnrm2(rhs);
            size_t it = 0;
            while (w && status == GSL_CONTINUE && it++ < (size_t)o->max_iter)
                status = gsl_splinalg_itersolve_iterate(C, rhs, o->tol, x, w);
            res->iterations += (int)it;
            res->residual = w ? gsl_splinalg_itersolve_normr(w) / (bnorm > 0 ? bnorm : 1) : NAN;
            if (w)
                gsl_splinalg_itersolve_free(w);
        }
        gsl_spmatrix_free(C);
        gsl_vector_free(rhs);
        if (status != GSL_SUCCESS) {
            gsl_vector_free(x);
            rc = uhpc_error_set(UHPC_EINTERNAL,
                                "direct stiffness: the linear solve did not converge in %d "
                                "iterations (relative residual %.3g)",
                                o->max_iter, res->residual);
            break;
        }
        for (size_t p = 0; p < np; p++)
            for (int k = 0; k < 6; k++) {
                long m = map[6 * p + k];
                u[6 * p + k] = m >= 0 ? x->data[m] / sqrt(diag[m]) : up[6 * p + k];
            }
        gsl_vector_free(x);
        /* active set: a contact that opens carries no force (compression only) */
        int changed = 0;
        for (size_t q = nbond_el; q < ne; q++) {
            const element *e = &el[q];
            double dn = 0;
            for (int k = 0; k < 3; k++)
                dn += e->n[k] * (u[6 * e->j + k] - u[6 * e->i + k]);
            int want = dn <= 0;
            if (want != active[q]) {
                active[q] = want;
                changed = 1;
            }
        }
        res->passes = pass + 1;
        if (!changed) {
            settled = 1;
            break;
        }
    }
    if (!rc && !settled)
        uhpc_note("direct stiffness: the contact active set still changed in pass %d; the "
                  "estimate uses the last pass",
                  res->passes);
    if (!rc) {
        /* internal forces f = K u on the top particles (reaction), per-bond stresses */
        memset(fint, 0, 6 * np * sizeof *fint);
        size_t nact = 0;
        for (size_t q = 0; q < ne; q++) {
            if (!active[q])
                continue;
            const element *e = &el[q];
            double B[6][12], ue[12], eps[6];
            element_B(e->n, e->ri, e->rj, B);
            for (int k = 0; k < 6; k++) {
                ue[k] = u[6 * e->i + k];
                ue[6 + k] = u[6 * e->j + k];
            }
            for (int r = 0; r < 6; r++) {
                eps[r] = 0;
                for (int c = 0; c < 12; c++)
                    eps[r] += B[r][c] * ue[c];
            }
            for (int c = 0; c < 12; c++) {
                double f = 0;
                for (int r = 0; r < 6; r++)
                    f += B[r][c] * e->D[r] * eps[r];
                long g = c < 6 ? 6L * e->i + c : 6L * e->j + (c - 6);
                fint[g] += f;
            }
            if (q < nbond_el) {
                size_t b = q;
                const uhpc_bond_material *m = &s->bmat[s->btype[b]];
                double d = s->d_init[b], L = s->L_init[b];
                double I = M_PI * d * d * d * d / 64.0, J = 2 * I;
                double G = m->E_b / (2.0 * (1.0 + m->nu_b));
                double sigma = m->E_b * eps[0] / L;
                double tau = G * sqrt(eps[1] * eps[1] + eps[2] * eps[2]) / L;
                double Mt = G * J * fabs(eps[3]) / L;
                double Mb = m->E_b * I * sqrt(eps[4] * eps[4] + eps[5] * eps[5]) / L;
                res->bond_normal[b] = sigma;
                res->bond_tension[b] = sigma + Mb * d / (2 * I); /* Eq. 12 left side */
                res->bond_shear[b] = tau + Mt * d / (2 * J);     /* Eq. 11 left side */
            } else {
                nact++;
            }
        }
        res->n_contacts_active = nact;
        double F = 0;
        for (size_t p = 0; p < np; p++)
            if (kind[p] == 2)
                F -= fint[6 * p + 2];
        res->force_n = F;
        res->stress_pa = F / A;
        res->strain = o->strain;
        res->modulus_pa = res->stress_pa / o->strain;
        /* normalise the bond stresses to a unit macroscopic stress */
        for (size_t b = 0; b < nb; b++) {
            res->bond_tension[b] /= res->stress_pa;
            res->bond_shear[b] /= res->stress_pa;
            res->bond_normal[b] /= res->stress_pa;
        }
    }
    free(u);
    free(diag);
    free(fint);
done:
    free(map);
    free(up);
    free(kind);
    free(el);
    free(active);
    if (rc)
        uhpc_dsm_result_free(res);
    return rc;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Macroscopic stress at which the first `fraction` of the breakable bonds reach their limit.
 * limit UHPC_DSM_LIMIT_YIELD: the tensile yield limit sigma_ten,yield (the end of the elastic
 * range of Figure 7b) for the normal part and tau_max for shear; UHPC_DSM_LIMIT_BREAK: the
 * breakage criteria, sigma_max (Eq. 12) and tau_max (Eq. 11). The bond stresses scale linearly
 * with the macroscopic stress in the linear model, so the limit stress of bond b is
 * 1 / max(t_b / sigma_lim, s_b / tau_max) with t_b, s_b the bond stresses per unit macroscopic
 * stress. */
double uhpc_dsm_strength_limit(const uhpc_scene *s, const uhpc_dsm_result *r, double fraction,
                               int limit)
{
    size_t n = 0;
    double *lim = malloc(s->nb * sizeof *lim);
    if (!lim)
        return NAN;
    for (size_t b = 0; b < s->nb; b++) {
        const uhpc_bond_material *m = &s->bmat[s->btype[b]];
        double ylim = limit == UHPC_DSM_LIMIT_YIELD && isfinite(m->sigma_yield) ? m->sigma_yield
                                                                                : m->sigma_max;
        if (!isfinite(ylim) && !isfinite(m->tau_max))
            continue; /* unbreakable (aggregate bonds, Table 4) */
        double fi = 0;
        /* stresses below 1e-6 of the macroscopic stress are round-off of an unloaded bond */
        if (isfinite(ylim) && r->bond_tension[b] > 1e-6)
            fi = fmax(fi, r->bond_tension[b] / ylim);
        if (isfinite(m->tau_max) && r->bond_shear[b] > 1e-6)
            fi = fmax(fi, r->bond_shear[b] / m->tau_max);
        lim[n++] = fi > 0 ? 1.0 / fi : INFINITY;
    }
    double v = NAN;
    if (n) {
        qsort(lim, n, sizeof *lim, cmp_double);
        size_t k = (size_t)ceil(fraction * (double)n);
        if (k < 1)
            k = 1;
        if (k > n)
            k = n;
        v = lim[k - 1];
    }
    free(lim);
    return v;
}

double uhpc_dsm_strength(const uhpc_scene *s, const uhpc_dsm_result *r, double fraction)
{
    return uhpc_dsm_strength_limit(s, r, fraction, UHPC_DSM_LIMIT_YIELD);
}
