/* Censored log-normal S-N regression (include/uhpc/stats.h): data frame, named terms, design
 * matrices and the maximum-likelihood fit with run-outs right-censored.
 *
 * The fit maximises log L(beta, theta = log sigma) =
 *   sum_failures [-theta - log(2 pi) / 2 - z_i^2 / 2] + sum_runouts log Q(z_i),
 *   z_i = (y_i - offset_i - x_i' beta) / sigma, Q the upper normal tail,
 * by Newton-Raphson on the analytic gradient and Hessian (GSL Cholesky, backtracking on log L,
 * a Levenberg shift when the Hessian is not negative definite). The same parameterisation as R's
 * survreg, so its coefficients, standard errors (inverse observed information) and Log(scale)
 * are directly comparable (tests/stats/ref). Starting values: least squares treating run-outs as
 * failures. */
#include "uhpc/core.h"
#include "uhpc/report.h"
#include "uhpc/stats.h"

#include <gsl/gsl_cdf.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_math.h>
#include <gsl/gsl_multifit.h>
#include <gsl/gsl_sf_erf.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ---------------------------------------------------------------- frame ---- */

static int blank(const char *s)
{
    while (*s == ' ' || *s == '\t')
        s++;
    return !*s;
}

int uhpc_sn_frame_init(uhpc_sn_frame *f, int n, const double *log10N, const int *cens)
{
    memset(f, 0, sizeof *f);
    if (n < 1)
        return uhpc_error_set(UHPC_EINVAL, "statistics: a frame needs at least one row");
    f->n = n;
    f->y = malloc(n * sizeof *f->y);
    f->cens = calloc(n, sizeof *f->cens);
    f->id = calloc(n, sizeof *f->id);
    if (!f->y || !f->cens || !f->id) {
        uhpc_sn_frame_free(f);
        return uhpc_error_set(UHPC_ENOMEM, "statistics: out of memory");
    }
    for (int i = 0; i < n; i++) {
        f->y[i] = log10N ? log10N[i] : 0;
        f->cens[i] = cens ? cens[i] != 0 : 0;
        char b[32];
        snprintf(b, sizeof b, "%d", i + 1);
        f->id[i] = strdup(b);
    }
    return 0;
}

void uhpc_sn_frame_free(uhpc_sn_frame *f)
{
    if (f->id)
        for (int i = 0; i < f->n; i++)
            free(f->id[i]);
    free(f->id);
    free(f->y);
    free(f->cens);
    for (int c = 0; c < f->ncol; c++) {
        free(f->col[c].v);
        free(f->col[c].code);
    }
    memset(f, 0, sizeof *f);
}

int uhpc_sn_frame_col(const uhpc_sn_frame *f, const char *name)
{
    for (int c = 0; c < f->ncol; c++)
        if (!strcmp(f->col[c].name, name))
            return c;
    return -1;
}

int uhpc_sn_frame_add_num(uhpc_sn_frame *f, const char *name, const double *v)
{
    if (f->ncol >= UHPC_SN_MAXCOL)
        return uhpc_error_set(UHPC_ETOOBIG, "statistics: more than %d columns", UHPC_SN_MAXCOL);
    uhpc_sn_col *c = &f->col[f->ncol];
    memset(c, 0, sizeof *c);
    snprintf(c->name, sizeof c->name, "%s", name);
    c->v = malloc(f->n * sizeof *c->v);
    if (!c->v)
        return uhpc_error_set(UHPC_ENOMEM, "statistics: out of memory");
    memcpy(c->v, v, f->n * sizeof *c->v);
    f->ncol++;
    return 0;
}

static int cmp_str(const void *a, const void *b)
{
    return strcmp(*(const char *const *)a, *(const char *const *)b);
}

int uhpc_sn_frame_add_cat(uhpc_sn_frame *f, const char *name, const char *const *v)
{
    if (f->ncol >= UHPC_SN_MAXCOL)
        return uhpc_error_set(UHPC_ETOOBIG, "statistics: more than %d columns", UHPC_SN_MAXCOL);
    const char **s = malloc(f->n * sizeof *s);
    if (!s)
        return uhpc_error_set(UHPC_ENOMEM, "statistics: out of memory");
    memcpy(s, v, f->n * sizeof *s);
    qsort(s, f->n, sizeof *s, cmp_str);
    uhpc_sn_col *c = &f->col[f->ncol];
    memset(c, 0, sizeof *c);
    snprintf(c->name, sizeof c->name, "%s", name);
    c->categorical = 1;
    for (int i = 0; i < f->n; i++)
        if (!i || strcmp(s[i], s[i - 1])) {
            if (c->nlev == UHPC_SN_MAXLEV) {
                free(s);
                return uhpc_error_set(UHPC_ETOOBIG, "statistics: column %s has more than %d levels",
                                      name, UHPC_SN_MAXLEV);
            }
            snprintf(c->lev[c->nlev++], sizeof c->lev[0], "%s", s[i]);
        }
    free(s);
    c->code = malloc(f->n * sizeof *c->code);
    if (!c->code)
        return uhpc_error_set(UHPC_ENOMEM, "statistics: out of memory");
    for (int i = 0; i < f->n; i++)
        for (int l = 0; l < c->nlev; l++)
            if (!strcmp(v[i], c->lev[l]))
                c->code[i] = l;
    f->ncol++;
    return 0;
}

static void skip_note(uhpc_sn_frame *f, const char *name, const char *why)
{
    if (f->nskipped >= UHPC_SN_MAXCOL)
        return;
    snprintf(f->skipped[f->nskipped].name, sizeof f->skipped[0].name, "%s", name);
    snprintf(f->skipped[f->nskipped++].why, sizeof f->skipped[0].why, "%s", why);
}

int uhpc_sn_frame_read(const char *path, uhpc_sn_frame *f)
{
    memset(f, 0, sizeof *f);
    uhpc_csv t;
    if (uhpc_csv_read(path, &t))
        return -1;
    int cy = uhpc_csv_col(&t, "cycles_to_failure", 0);
    if (cy < 0)
        cy = uhpc_csv_col(&t, "N", 0);
    if (cy < 0) {
        uhpc_csv_free(&t);
        return uhpc_error_set(UHPC_EKEY, "%s: no column cycles_to_failure (or N)", path);
    }
    int cr = uhpc_csv_col(&t, "runout", 0), cs = uhpc_csv_col(&t, "specimen", 0);
    int n = (int)t.nrows;
    if (n < 1) {
        uhpc_csv_free(&t);
        return uhpc_error_set(UHPC_EFORMAT, "%s: no data rows", path);
    }
    double *y = malloc(n * sizeof *y);
    int *ro = calloc(n, sizeof *ro);
    const char **cells = malloc(n * sizeof *cells);
    double *v = malloc(n * sizeof *v);
    int rc = -1;
    if (!y || !ro || !cells || !v) {
        uhpc_error_set(UHPC_ENOMEM, "statistics: out of memory");
        goto out;
    }
    for (int i = 0; i < n; i++) {
        const char *cell = uhpc_csv_cell(&t, i, cy);
        char *e;
        double N = strtod(cell, &e);
        if (blank(cell) || *e || !(N > 0) || !isfinite(N)) {
            uhpc_error_set(UHPC_EFORMAT, "%s: line %ld: %s = \"%s\" must be a positive number",
                           path, t.line[i], t.names[cy], cell);
            goto out;
        }
        y[i] = log10(N);
        if (cr >= 0) {
            cell = uhpc_csv_cell(&t, i, cr);
            long r = strtol(cell, &e, 10);
            if (blank(cell) || *e || (r != 0 && r != 1)) {
                uhpc_error_set(UHPC_EFORMAT, "%s: line %ld: runout = \"%s\" must be 0 or 1", path,
                               t.line[i], cell);
                goto out;
            }
            ro[i] = (int)r;
        }
    }
    if (uhpc_sn_frame_init(f, n, y, ro))
        goto out;
    snprintf(f->path, sizeof f->path, "%s", path);
    if (cs >= 0)
        for (int i = 0; i < n; i++) {
            free(f->id[i]);
            f->id[i] = strdup(uhpc_csv_cell(&t, i, cs));
        }
    for (size_t c = 0; c < t.ncols; c++) {
        if ((int)c == cy || (int)c == cr || (int)c == cs)
            continue;
        const char *name = t.names[c];
        if (!strcmp(name, "Smax"))
            name = "s_max";
        else if (!strcmp(name, "Smin"))
            name = "s_min";
        int nempty = 0, numeric = 1;
        for (int i = 0; i < n; i++) {
            cells[i] = uhpc_csv_cell(&t, i, c);
            if (blank(cells[i])) {
                nempty++;
                continue;
            }
            char *e;
            v[i] = strtod(cells[i], &e);
            if (*e || !isfinite(v[i]))
                numeric = 0;
        }
        if (nempty == n) {
            skip_note(f, name, "empty (not measured)");
            continue;
        }
        if (nempty) {
            for (int i = 0; i < n; i++)
                if (blank(cells[i])) {
                    uhpc_error_set(UHPC_EFORMAT,
                                   "%s: line %ld: missing value in column %s (a column must be "
                                   "given for every specimen or for none)",
                                   path, t.line[i], name);
                    goto out;
                }
        }
        if (numeric) {
            int constant = 1;
            for (int i = 1; i < n; i++)
                constant &= fabs(v[i] - v[0]) <= 1e-12 * fmax(1, fabs(v[0]));
            if (constant) {
                skip_note(f, name, "constant over the specimens");
                continue;
            }
            if (uhpc_sn_frame_add_num(f, name, v))
                goto out;
            continue;
        }
        /* a string column: a factor, unless it has one level or names every row apart */
        const char **s = malloc(n * sizeof *s);
        if (!s) {
            uhpc_error_set(UHPC_ENOMEM, "statistics: out of memory");
            goto out;
        }
        memcpy(s, cells, n * sizeof *s);
        qsort(s, n, sizeof *s, cmp_str);
        int nlev = 0;
        for (int i = 0; i < n; i++)
            nlev += !i || strcmp(s[i], s[i - 1]);
        free(s);
        if (nlev == 1)
            skip_note(f, name, "constant over the specimens");
        else if (nlev == n && n > 2)
            skip_note(f, name, "identifier (every value distinct): not a factor");
        else if (nlev > UHPC_SN_MAXLEV || nlev > n / 2)
            skip_note(f, name, "too many levels for a factor (more than n / 2 or 24)");
        else if (uhpc_sn_frame_add_cat(f, name, cells))
            goto out;
    }
    rc = 0;
out:
    if (rc && f->n)
        uhpc_sn_frame_free(f);
    free(y);
    free(ro);
    free(cells);
    free(v);
    uhpc_csv_free(&t);
    return rc;
}

/* ---------------------------------------------------------------- terms ---- */

int uhpc_sn_term_width(const uhpc_sn_frame *f, const uhpc_sn_term *t)
{
    const uhpc_sn_col *a = &f->col[t->a];
    int wa = a->categorical ? a->nlev - 1 : 1;
    if (t->kind == UHPC_SN_INTER) {
        const uhpc_sn_col *b = &f->col[t->b];
        return wa * (b->categorical ? b->nlev - 1 : 1);
    }
    return t->kind == UHPC_SN_MAIN ? wa : 1;
}

void uhpc_sn_term_name(const uhpc_sn_frame *f, const uhpc_sn_term *t, char *buf, int size)
{
    const char *a = f->col[t->a].name;
    switch (t->kind) {
    case UHPC_SN_INTER:
        snprintf(buf, size, "%s:%s", a, f->col[t->b].name);
        break;
    case UHPC_SN_WITHIN:
        snprintf(buf, size, "%s@%s=%s", a, f->col[t->b].name, f->col[t->b].lev[t->level]);
        break;
    case UHPC_SN_HINGE:
        snprintf(buf, size, "hinge(%s,%.6g)", a, t->c);
        break;
    default:
        snprintf(buf, size, "%s", a);
    }
}

static int col_or_fail(const uhpc_sn_frame *f, const char *text, const char *name, int *c)
{
    *c = uhpc_sn_frame_col(f, name);
    if (*c >= 0)
        return 0;
    char have[1024] = "";
    for (int k = 0; k < f->ncol; k++) {
        size_t l = strlen(have);
        snprintf(have + l, sizeof have - l, "%s%s", k ? ", " : "", f->col[k].name);
    }
    return uhpc_error_set(UHPC_EKEY, "term \"%s\": no column \"%s\" (columns: %s)", text, name,
                          have);
}

int uhpc_sn_term_parse(const uhpc_sn_frame *f, const char *text, uhpc_sn_term *t)
{
    memset(t, 0, sizeof *t);
    char buf[256];
    snprintf(buf, sizeof buf, "%s", text);
    char *p;
    if (!strncmp(buf, "hinge(", 6)) {
        char *comma = strchr(buf, ','), *close = strrchr(buf, ')');
        if (!comma || !close || close < comma || close[1])
            return uhpc_error_set(UHPC_EINVAL, "term \"%s\": expected hinge(column,threshold)",
                                  text);
        *comma = *close = 0;
        char *e;
        t->c = strtod(comma + 1, &e);
        if (*e || e == comma + 1)
            return uhpc_error_set(UHPC_EINVAL, "term \"%s\": threshold is not a number", text);
        t->kind = UHPC_SN_HINGE;
        if (col_or_fail(f, text, buf + 6, &t->a))
            return -1;
        if (f->col[t->a].categorical)
            return uhpc_error_set(UHPC_EINVAL, "term \"%s\": %s is categorical", text, buf + 6);
        return 0;
    }
    if ((p = strchr(buf, '@'))) {
        *p++ = 0;
        char *eq = strchr(p, '=');
        if (!eq)
            return uhpc_error_set(UHPC_EINVAL, "term \"%s\": expected column@factor=level", text);
        *eq++ = 0;
        t->kind = UHPC_SN_WITHIN;
        if (col_or_fail(f, text, buf, &t->a) || col_or_fail(f, text, p, &t->b))
            return -1;
        if (f->col[t->a].categorical || !f->col[t->b].categorical)
            return uhpc_error_set(UHPC_EINVAL,
                                  "term \"%s\": needs a numeric column @ a categorical one", text);
        t->level = -1;
        for (int l = 0; l < f->col[t->b].nlev; l++)
            if (!strcmp(f->col[t->b].lev[l], eq))
                t->level = l;
        if (t->level < 0)
            return uhpc_error_set(UHPC_EINVAL, "term \"%s\": %s has no level \"%s\"", text, p, eq);
        return 0;
    }
    if ((p = strchr(buf, ':'))) {
        *p++ = 0;
        t->kind = UHPC_SN_INTER;
        return col_or_fail(f, text, buf, &t->a) || col_or_fail(f, text, p, &t->b) ? -1 : 0;
    }
    t->kind = UHPC_SN_MAIN;
    return col_or_fail(f, text, buf, &t->a);
}

/* design values of column c (numeric: 1 value; categorical: nlev - 1 dummies) for row i */
static int col_vals(const uhpc_sn_col *c, int i, double *out)
{
    if (!c->categorical) {
        out[0] = c->v[i];
        return 1;
    }
    for (int l = 1; l < c->nlev; l++)
        out[l - 1] = c->code[i] == l;
    return c->nlev - 1;
}

static void col_names(const uhpc_sn_col *c, char (*out)[96])
{
    if (!c->categorical) {
        snprintf(out[0], 96, "%s", c->name);
        return;
    }
    for (int l = 1; l < c->nlev; l++)
        snprintf(out[l - 1], 96, "%s%s", c->name, c->lev[l]);
}

int uhpc_sn_design(const uhpc_sn_frame *f, const uhpc_sn_term *t, int nt, double **Xo, int *po,
                   char (*names)[96], int *term_of)
{
    int p = 1;
    for (int k = 0; k < nt; k++)
        p += uhpc_sn_term_width(f, &t[k]);
    if (p > UHPC_SN_MAXP)
        return uhpc_error_set(UHPC_ETOOBIG, "statistics: %d design columns (at most %d)", p,
                              UHPC_SN_MAXP);
    double *X = malloc((size_t)f->n * p * sizeof *X);
    if (!X)
        return uhpc_error_set(UHPC_ENOMEM, "statistics: out of memory");
    char nb[2][UHPC_SN_MAXLEV][96];
    if (names)
        snprintf(names[0], 96, "(Intercept)");
    if (term_of)
        term_of[0] = -1;
    int j = 1;
    for (int k = 0; k < nt; k++) {
        const uhpc_sn_term *q = &t[k];
        const uhpc_sn_col *a = &f->col[q->a];
        int w = uhpc_sn_term_width(f, q);
        for (int i = 0; i < f->n; i++) {
            double *row = X + (size_t)i * p + j, va[UHPC_SN_MAXLEV], vb[UHPC_SN_MAXLEV];
            int na = col_vals(a, i, va);
            switch (q->kind) {
            case UHPC_SN_INTER: {
                int nbv = col_vals(&f->col[q->b], i, vb);
                for (int u = 0; u < na; u++)
                    for (int v = 0; v < nbv; v++)
                        row[u * nbv + v] = va[u] * vb[v];
                break;
            }
            case UHPC_SN_WITHIN:
                row[0] = f->col[q->b].code[i] == q->level ? va[0] : 0;
                break;
            case UHPC_SN_HINGE:
                row[0] = fmax(0, va[0] - q->c);
                break;
            default:
                memcpy(row, va, na * sizeof *va);
            }
        }
        if (names) {
            char tn[128];
            uhpc_sn_term_name(f, q, tn, sizeof tn);
            if (q->kind == UHPC_SN_INTER) {
                col_names(a, nb[0]);
                col_names(&f->col[q->b], nb[1]);
                int nbv = f->col[q->b].categorical ? f->col[q->b].nlev - 1 : 1;
                for (int u = 0; u < w; u++)
                    snprintf(names[j + u], 96, "%.46s:%.46s", nb[0][u / nbv], nb[1][u % nbv]);
            } else if (q->kind == UHPC_SN_MAIN) {
                col_names(a, names + j);
            } else {
                snprintf(names[j], 96, "%s", tn);
            }
        }
        if (term_of)
            for (int u = 0; u < w; u++)
                term_of[j + u] = k;
        j += w;
    }
    for (int i = 0; i < f->n; i++)
        X[(size_t)i * p] = 1;
    *Xo = X;
    *po = p;
    return 0;
}

/* ---------------------------------------------------------------- likelihood ---- */

/* log Q(z), Q(z) = P(Z > z), accurate far into both tails */
static double log_q(double z)
{
    return gsl_sf_log_erfc(z / M_SQRT2) - M_LN2;
}

/* log L, its gradient g [p + 1] and Hessian H [(p + 1)^2] in (beta, theta = log sigma) */
static double ll_eval(const double *X, const double *y, const int *cens, const double *off,
                      const int *use, int n, int p, const double *th, double *g, double *H)
{
    int q = p + 1;
    double s = exp(th[p]), ll = 0;
    if (g)
        memset(g, 0, q * sizeof *g);
    if (H)
        memset(H, 0, q * q * sizeof *H);
    for (int i = 0; i < n; i++) {
        if (use && !use[i])
            continue;
        const double *x = X + (size_t)i * p;
        double mu = off ? off[i] : 0;
        for (int j = 0; j < p; j++)
            mu += x[j] * th[j];
        double z = (y[i] - mu) / s;
        /* per-row derivatives: dl/dbeta = a x / s, dl/dtheta = b, second derivatives
         * d2l/dbeta2 = -c x x' / s^2, d2l/dbeta dtheta = -e x / s, d2l/dtheta2 = -h */
        double a, b, c, e, h;
        if (cens[i]) {
            double lq = log_q(z);
            ll += lq;
            double lam = exp(-0.5 * z * z - 0.5 * log(2 * M_PI) - lq); /* phi / Q */
            double dl = lam * (lam - z);                               /* d lam / dz */
            a = lam;
            b = lam * z;
            c = dl;
            e = z * dl + lam;
            h = z * z * dl + lam * z;
        } else {
            ll += -th[p] - 0.5 * log(2 * M_PI) - 0.5 * z * z;
            a = z;
            b = z * z - 1;
            c = 1;
            e = 2 * z;
            h = 2 * z * z;
        }
        if (g) {
            for (int j = 0; j < p; j++)
                g[j] += a * x[j] / s;
            g[p] += b;
        }
        if (H) {
            for (int j = 0; j < p; j++) {
                for (int k = 0; k <= j; k++)
                    H[j * q + k] -= c * x[j] * x[k] / (s * s);
                H[p * q + j] -= e * x[j] / s;
            }
            H[p * q + p] -= h;
        }
    }
    if (H)
        for (int j = 0; j < q; j++)
            for (int k = j + 1; k < q; k++)
                H[j * q + k] = H[k * q + j];
    return ll;
}

double uhpc_sn_loglik(const double *X, const double *y, const int *cens, const double *offset,
                      const int *use, int n, int p, const double *beta, double log_sigma)
{
    double th[UHPC_SN_MAXP + 1];
    memcpy(th, beta, p * sizeof *th);
    th[p] = log_sigma;
    return ll_eval(X, y, cens, offset, use, n, p, th, NULL, NULL);
}

double uhpc_sn_lr_p(double ll0, double ll1, int df)
{
    double st = 2 * (ll1 - ll0);
    if (!(st > 0))
        return 1;
    return gsl_cdf_chisq_Q(st, df);
}

double uhpc_sn_lr_p_small(double ll0, double ll1, int df, int n, int q)
{
    double st = 2 * (ll1 - ll0);
    if (!(st > 0))
        return 1;
    if (n - q < 1)
        return NAN;
    /* uncensored Gaussian linear model: LR = n log(RSS0 / RSS1), so the exact F statistic is
     * (exp(LR / n) - 1) (n - q) / df with q the larger model's parameters (here with sigma
     * counted: q - 1 coefficients); with run-outs n = failures, which is conservative */
    double F = expm1(st / n) * (n - (q - 1)) / df;
    return gsl_cdf_fdist_Q(F, df, n - (q - 1));
}

/* rank check on the used rows: Cholesky of the column-scaled X'X */
static int full_rank(const double *X, const int *use, int n, int p)
{
    gsl_matrix *A = gsl_matrix_calloc(p, p);
    if (!A)
        return 0;
    for (int i = 0; i < n; i++) {
        if (use && !use[i])
            continue;
        const double *x = X + (size_t)i * p;
        for (int j = 0; j < p; j++)
            for (int k = 0; k < p; k++)
                A->data[j * p + k] += x[j] * x[k];
    }
    int ok = 1;
    double d[UHPC_SN_MAXP];
    for (int j = 0; j < p && ok; j++) {
        d[j] = sqrt(A->data[j * p + j]);
        ok = d[j] > 0;
    }
    if (ok) {
        for (int j = 0; j < p; j++)
            for (int k = 0; k < p; k++)
                A->data[j * p + k] /= d[j] * d[k];
        gsl_error_handler_t *old = gsl_set_error_handler_off();
        ok = gsl_linalg_cholesky_decomp1(A) == GSL_SUCCESS;
        for (int j = 0; j < p && ok; j++)
            ok = A->data[j * p + j] * A->data[j * p + j] > 1e-10;
        gsl_set_error_handler(old);
    }
    gsl_matrix_free(A);
    return ok;
}

int uhpc_sn_censreg(const double *X, const double *y, const int *cens, const double *offset,
                    const int *use, int n, int p, uhpc_sn_fit *fit)
{
    memset(fit, 0, sizeof *fit);
    fit->p = p;
    int nu = 0, nf = 0;
    for (int i = 0; i < n; i++)
        if (!use || use[i]) {
            nu++;
            nf += !cens[i];
        }
    fit->n = nu;
    fit->n_cens = nu - nf;
    if (p < 1 || p > UHPC_SN_MAXP)
        return uhpc_error_set(UHPC_EINVAL, "statistics: %d coefficients (1..%d)", p, UHPC_SN_MAXP);
    if (nf < p + 1)
        return uhpc_error_set(UHPC_EINVAL,
                              "statistics: %d failures for %d coefficients + sigma: refusing to "
                              "fit",
                              nf, p);
    if (!full_rank(X, use, n, p))
        return uhpc_error_set(UHPC_EINVAL,
                              "statistics: design not of full rank (a term is constant or a "
                              "combination of others on these specimens)");
    int q = p + 1, rc = -1;
    gsl_matrix *Xm = gsl_matrix_alloc(nu, p), *cov = gsl_matrix_alloc(p, p);
    gsl_vector *yv = gsl_vector_alloc(nu), *c = gsl_vector_alloc(p);
    gsl_multifit_linear_workspace *w = gsl_multifit_linear_alloc(nu, p);
    gsl_matrix *Hm = gsl_matrix_alloc(q, q);
    gsl_vector *gv = gsl_vector_alloc(q), *dv = gsl_vector_alloc(q);
    double *th = malloc(2 * q * sizeof *th), *g = malloc(q * sizeof *g),
           *H = malloc(q * q * sizeof *H);
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    if (!Xm || !cov || !yv || !c || !w || !Hm || !gv || !dv || !th || !g || !H) {
        uhpc_error_set(UHPC_ENOMEM, "statistics: out of memory");
        goto out;
    }
    /* start: least squares with the run-outs taken as failures */
    for (int i = 0, r = 0; i < n; i++)
        if (!use || use[i]) {
            for (int j = 0; j < p; j++)
                gsl_matrix_set(Xm, r, j, X[(size_t)i * p + j]);
            gsl_vector_set(yv, r++, y[i] - (offset ? offset[i] : 0));
        }
    double chisq;
    gsl_multifit_linear(Xm, yv, c, cov, &chisq, w);
    for (int j = 0; j < p; j++)
        th[j] = gsl_vector_get(c, j);
    th[p] = log(fmax(sqrt(chisq / nu), 1e-3));
    double *tn = th + q;
    double ll = ll_eval(X, y, cens, offset, use, n, p, th, g, H);
    int it, conv = 0;
    for (it = 0; it < 200 && !conv; it++) {
        /* Newton step on -H d = g; shift the diagonal until -H + shift is positive definite */
        double shift = 0;
        int ok = 0;
        for (int tries = 0; tries < 30 && !ok; tries++) {
            for (int j = 0; j < q; j++)
                for (int k = 0; k < q; k++)
                    gsl_matrix_set(Hm, j, k, -H[j * q + k] + (j == k ? shift : 0));
            if (gsl_linalg_cholesky_decomp1(Hm) == GSL_SUCCESS) {
                for (int j = 0; j < q; j++)
                    gsl_vector_set(gv, j, g[j]);
                ok = gsl_linalg_cholesky_solve(Hm, gv, dv) == GSL_SUCCESS;
            }
            if (!ok)
                shift = shift ? 10 * shift : 1e-6 * (1 + fabs(H[0]));
        }
        if (!ok)
            break;
        double step = 1, lln = -INFINITY;
        for (int ls = 0; ls < 40; ls++, step *= 0.5) {
            for (int j = 0; j < q; j++)
                tn[j] = th[j] + step * gsl_vector_get(dv, j);
            lln = ll_eval(X, y, cens, offset, use, n, p, tn, NULL, NULL);
            if (isfinite(lln) && lln >= ll - 1e-12 * fabs(ll))
                break;
        }
        if (!(isfinite(lln) && lln >= ll - 1e-12 * fabs(ll)))
            break;
        double gmax = 0;
        memcpy(th, tn, q * sizeof *th);
        double llo = ll;
        ll = ll_eval(X, y, cens, offset, use, n, p, th, g, H);
        for (int j = 0; j < q; j++)
            gmax = fmax(gmax, fabs(g[j]));
        conv = gmax < 1e-9 || (fabs(ll - llo) < 1e-14 * fmax(1, fabs(ll)) && gmax < 1e-6);
    }
    fit->iterations = it;
    fit->converged = conv;
    fit->loglik = ll;
    memcpy(fit->beta, th, p * sizeof *th);
    fit->log_sigma = th[p];
    fit->sigma = exp(th[p]);
    /* observed information: covariance = (-H)^-1 */
    for (int j = 0; j < q; j++)
        for (int k = 0; k < q; k++)
            gsl_matrix_set(Hm, j, k, -H[j * q + k]);
    if (gsl_linalg_cholesky_decomp1(Hm) == GSL_SUCCESS && gsl_linalg_cholesky_invert(Hm) == 0) {
        for (int j = 0; j < q; j++)
            for (int k = 0; k < q; k++)
                fit->cov[j * q + k] = gsl_matrix_get(Hm, j, k);
        for (int j = 0; j < p; j++)
            fit->se[j] = sqrt(fit->cov[j * q + j]);
        fit->se_log_sigma = sqrt(fit->cov[p * q + p]);
        /* a coefficient driven to infinity (a level or range with run-outs only) leaves the
         * gradient near zero but its standard error huge: more than 100 log10 cycles per
         * standard deviation of its column is no finite maximum */
        for (int j = 0; j < p; j++) {
            double m1 = 0, m2 = 0;
            for (int i = 0; i < n; i++)
                if (!use || use[i]) {
                    double v = X[(size_t)i * p + j];
                    m1 += v;
                    m2 += v * v;
                }
            double sd = j ? sqrt(fmax(0, m2 / nu - (m1 / nu) * (m1 / nu))) : 1;
            if (!(fit->se[j] * sd < 100))
                fit->converged = 0;
        }
    } else {
        fit->converged = 0;
        for (int j = 0; j < q; j++)
            fit->se[j] = NAN;
        fit->se_log_sigma = NAN;
    }
    rc = 0;
out:
    gsl_set_error_handler(old);
    gsl_matrix_free(Xm);
    gsl_matrix_free(cov);
    gsl_vector_free(yv);
    gsl_vector_free(c);
    if (w)
        gsl_multifit_linear_free(w);
    gsl_matrix_free(Hm);
    gsl_vector_free(gv);
    gsl_vector_free(dv);
    free(th);
    free(g);
    free(H);
    return rc;
}

int uhpc_sn_fit_terms(const uhpc_sn_frame *f, const uhpc_sn_term *t, int nt, const int *use,
                      const double *offset, uhpc_sn_fit *fit)
{
    double *X;
    int p;
    char names[UHPC_SN_MAXP][96];
    int term_of[UHPC_SN_MAXP];
    if (uhpc_sn_design(f, t, nt, &X, &p, names, term_of))
        return -1;
    int rc = uhpc_sn_censreg(X, f->y, f->cens, offset, use, f->n, p, fit);
    free(X);
    if (rc)
        return -1;
    memcpy(fit->name, names, p * sizeof names[0]);
    memcpy(fit->term_of, term_of, p * sizeof term_of[0]);
    return 0;
}

int uhpc_sn_loo(const uhpc_sn_frame *f, const uhpc_sn_term *t, int nt, const double *offset,
                double *rmse, double *pred)
{
    double *X;
    int p;
    if (uhpc_sn_design(f, t, nt, &X, &p, NULL, NULL))
        return -1;
    int *use = malloc(f->n * sizeof *use);
    uhpc_sn_fit *fit = malloc(sizeof *fit);
    if (!use || !fit) {
        free(X);
        free(use);
        free(fit);
        return uhpc_error_set(UHPC_ENOMEM, "statistics: out of memory");
    }
    double ss = 0;
    int m = 0;
    for (int i = 0; i < f->n; i++) {
        if (pred)
            pred[i] = NAN;
        if (f->cens[i])
            continue;
        for (int k = 0; k < f->n; k++)
            use[k] = k != i;
        /* a specimen whose removal leaves a level or term without data cannot be predicted
         * from the others: it is left out of the error (counted in none of the sums) */
        if (uhpc_sn_censreg(X, f->y, f->cens, offset, use, f->n, p, fit) || !fit->converged)
            continue;
        double mu = offset ? offset[i] : 0;
        for (int j = 0; j < p; j++)
            mu += X[(size_t)i * p + j] * fit->beta[j];
        if (pred)
            pred[i] = mu;
        ss += (f->y[i] - mu) * (f->y[i] - mu);
        m++;
    }
    uhpc_error_clear();
    free(X);
    free(use);
    free(fit);
    if (!m)
        return uhpc_error_set(UHPC_EINVAL, "statistics: no failure could be predicted out of "
                                           "sample");
    *rmse = sqrt(ss / m);
    return 0;
}
