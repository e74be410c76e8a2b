/* uhpc loop outputs (loop.json, residuals.csv, response.json, loop.html with residual figures)
 * and the real-run life function of the response design. */
#include "../report/html.h"
#include "../report/plot.h"
#include "../solver/backend.h"
#include "../solver/cpu_loop.h"
#include "uhpc/core.h"
#include "uhpc/model.h"

#include <errno.h>
#include <fcntl.h>
#include <jansson.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

/* ---------------------------------------------------------------- real runs ---- */

/* reference strengths of a material's specimens: the static strength of the unchanged specimen,
 * as the measured S_max refers to the batch strength, not to the weakened individual */
static int ref_strengths(uhpc_loop_runs_ctx *c, int material)
{
    if (material < 0 || material > 1 || !c->n[material])
        return uhpc_error_set(UHPC_EINVAL, "loop: no specimens for material %d", material);
    for (int k = 0; k < c->n[material]; k++)
        if (!(c->ref[material][k] > 0)) {
            uhpc_run_summary st;
            if (uhpc_runner_static(c->runner, c->scenes[material][k], &st))
                return -1;
            if (!(st.strength_pa > 0))
                return uhpc_error_set(UHPC_EINTERNAL, "loop: static run gave no strength");
            c->ref[material][k] = st.strength_pa;
        }
    return 0;
}

int uhpc_loop_life_runs(void *ctx, int material, double delta, double s_max, double s_min,
                        int effect, double z, double *log10N, int *runout)
{
    uhpc_loop_runs_ctx *c = ctx;
    if (ref_strengths(c, material))
        return -1;
    double sum = 0;
    int ro = 0;
    for (int k = 0; k < c->n[material]; k++) {
        uhpc_scene *s = c->scenes[material][k];
        uhpc_bond_material keep[3];
        memcpy(keep, s->bmat, sizeof keep);
        double *dn = malloc(3 * s->nb * sizeof *dn);
        if (!dn)
            return uhpc_error_set(UHPC_ENOMEM, "out of memory");
        memcpy(dn, s->delta_n, s->nb * sizeof *dn);
        memcpy(dn + s->nb, s->delta_s, s->nb * sizeof *dn);
        memcpy(dn + 2 * s->nb, s->d_init, s->nb * sizeof *dn);
        for (size_t b = 0; b < s->nb; b++)
            if (s->btype[b] != UHPC_BOND_AGGREGATE)
                s->delta_n[b] = s->delta_s[b] = delta;
        int rc = uhpc_effect_apply(s, effect, z);
        uhpc_run_summary f;
        if (!rc)
            rc = uhpc_runner_fatigue(c->runner, s, c->ref[material][k], s_max, s_min, &f);
        memcpy(s->bmat, keep, sizeof keep);
        memcpy(s->delta_n, dn, s->nb * sizeof *dn);
        memcpy(s->delta_s, dn + s->nb, s->nb * sizeof *dn);
        memcpy(s->d_init, dn + 2 * s->nb, s->nb * sizeof *dn);
        free(dn);
        if (rc)
            return -1;
        long long N = f.cycles_to_failure > 0 ? f.cycles_to_failure : f.cycles_done;
        ro |= f.cycles_to_failure < 0;
        sum += log10((double)(N > 0 ? N : 1));
    }
    *log10N = sum / c->n[material];
    *runout = ro;
    return 0;
}

/* What a worker sends back, in one write(2) of at most PIPE_BUF bytes: the records of workers
 * sharing the pipe are never interleaved. */
typedef struct {
    int k, rc, runout, code;
    double log10N, seconds;
    long nruns, cache_hits;
    char msg[1024];
} life_msg;
_Static_assert(sizeof(life_msg) <= PIPE_BUF, "one atomic pipe write per worker");

/* the worker of point k (never returns) */
static void life_worker(uhpc_loop_runs_ctx *c, const uhpc_loop_point *p, int k, long id, int fd)
{
    /* OpenMP's thread pool does not survive fork: a parallel region of more than one thread
     * in this process would wait for the parent's threads forever */
    uhpc_cpu_set_threads(1);
    uhpc_runner *r = c->runner;
    r->threads = 1;
    r->next_id = id;
    long n0 = r->nruns, h0 = r->cache_hits;
    double s0 = r->seconds;
    life_msg m;
    memset(&m, 0, sizeof m);
    m.k = k;
    uhpc_error_clear();
    m.rc = uhpc_loop_life_runs(c, p->mat, p->delta, p->s_max, p->s_min, p->effect, p->z, &m.log10N,
                               &m.runout);
    if (m.rc) {
        m.code = uhpc_error_code();
        snprintf(m.msg, sizeof m.msg, "%s", uhpc_error_message());
    }
    m.nruns = r->nruns - n0;
    m.cache_hits = r->cache_hits - h0;
    m.seconds = r->seconds - s0;
    ssize_t w = write(fd, &m, sizeof m);
    _exit(w == (ssize_t)sizeof m ? 0 : 1);
}

int uhpc_loop_life_runs_many(void *ctx, uhpc_loop_point *p, int n)
{
    uhpc_loop_runs_ctx *c = ctx;
    uhpc_runner *r = c->runner;
    int jobs = c->jobs < n ? c->jobs : n;
    /* workers only for one-thread CPU runs: one GPU takes one run at a time, and an OpenMP
     * pool of several threads in this process would not be usable in a forked worker */
    json_t *bt = json_object_get((json_t *)r->base, "threads");
    int threads = r->threads > 0        ? r->threads
                  : json_is_integer(bt) ? (int)json_integer_value(bt)
                                        : 1;
    int dev = r->device;
    if (dev == UHPC_DEVICE_AUTO)
        dev = uhpc_gpu_available() ? UHPC_DEVICE_GPU : UHPC_DEVICE_CPU;
    if (dev != UHPC_DEVICE_CPU || threads > 1)
        jobs = 1;
    if (jobs <= 1) {
        for (int k = 0; k < n; k++)
            if (uhpc_loop_life_runs(c, p[k].mat, p[k].delta, p[k].s_max, p[k].s_min, p[k].effect,
                                    p[k].z, &p[k].log10N, &p[k].runout))
                return -1;
        return 0;
    }
    /* the static reference runs here, once: every worker inherits their strengths */
    for (int k = 0; k < n; k++)
        if (ref_strengths(c, p[k].mat))
            return -1;
    int fd[2];
    if (pipe(fd))
        return uhpc_error_set(UHPC_EIO, "loop: pipe: %s", strerror(errno));
    fcntl(fd[0], F_SETFL, fcntl(fd[0], F_GETFL) | O_NONBLOCK);
    pid_t *pid = calloc(n, sizeof *pid);
    char *got = calloc(n, 1);
    if (!pid || !got) {
        free(pid);
        free(got);
        close(fd[0]);
        close(fd[1]);
        return uhpc_error_set(UHPC_ENOMEM, "loop: out of memory");
    }
    /* file numbers: point k owns the block id0 + k * seeds (unique with --keep-runs) */
    int seeds = c->n[0] > c->n[1] ? c->n[0] : c->n[1];
    long id0 = r->next_id;
    int next = 0, running = 0, failed = 0;
    while (running > 0 || (next < n && !failed)) {
        while (!failed && next < n && running < jobs) {
            if (uhpc_interrupted()) {
                uhpc_error_set(UHPC_EINTERRUPTED, "loop: interrupted");
                failed = 1;
                break;
            }
            fflush(stdout);
            fflush(stderr);
            pid_t q = fork();
            if (q < 0) {
                uhpc_error_set(UHPC_EIO, "loop: fork: %s", strerror(errno));
                failed = 1;
                break;
            }
            if (q == 0) {
                close(fd[0]);
                life_worker(c, &p[next], next, id0 + (long)next * seeds, fd[1]);
            }
            pid[next++] = q;
            running++;
        }
        if (!running)
            break;
        int st;
        pid_t q = waitpid(-1, &st, 0);
        if (q < 0) {
            if (errno == EINTR)
                continue;
            uhpc_error_set(UHPC_EINTERNAL, "loop: waitpid: %s", strerror(errno));
            failed = 1;
            break;
        }
        int k = -1;
        for (int j = 0; j < next && k < 0; j++)
            if (pid[j] == q)
                k = j;
        if (k < 0)
            continue; /* not one of ours */
        running--;
        pid[k] = 0;
        life_msg m;
        while (read(fd[0], &m, sizeof m) == (ssize_t)sizeof m) {
            if (m.k < 0 || m.k >= n)
                continue;
            got[m.k] = 1;
            p[m.k].log10N = m.log10N;
            p[m.k].runout = m.runout;
            r->nruns += m.nruns;
            r->cache_hits += m.cache_hits;
            r->seconds += m.seconds;
            if (m.rc && !failed) {
                uhpc_error_set(m.code ? m.code : UHPC_EINTERNAL, "%s", m.msg);
                failed = 1;
            }
        }
        if (!got[k] && !failed) {
            uhpc_error_set(UHPC_EINTERNAL,
                           "loop: the worker of the design point %s delta %g S %g z %g ended "
                           "without a result (%s %d)",
                           p[k].mat ? "uhpc" : "binder", p[k].delta, p[k].s_max, p[k].z,
                           WIFSIGNALED(st) ? "signal" : "exit status",
                           WIFSIGNALED(st) ? WTERMSIG(st) : WEXITSTATUS(st));
            failed = 1;
        }
    }
    r->next_id = id0 + (long)n * seeds;
    free(pid);
    free(got);
    close(fd[0]);
    close(fd[1]);
    return failed ? -1 : 0;
}

/* ---------------------------------------------------------------- JSON ---- */

static json_t *fit_json(const uhpc_loop_fit *f)
{
    json_t *p = json_object(), *se = json_object();
    for (int k = 0; k < f->npar; k++) {
        json_object_set_new(p, f->pname[k], jnum(f->pval[k]));
        json_object_set_new(se, f->pname[k], jnum(f->pse[k]));
    }
    return json_pack("{s:o,s:o,s:o,s:o,s:i,s:o}", "rmse_log10_cycles", jnum(f->rmse),
                     "cv_rmse_log10_cycles", jnum(f->cv_rmse), "parameters", p, "standard_errors",
                     se, "n_parameters", f->npar, "clinker_reference", jnum(f->x_ref));
}

static const char *tied_names(const char *cov, char *buf, size_t n)
{
    buf[0] = 0;
    for (int e = 1; e < UHPC_NEFFECTS; e++)
        if (uhpc_effect_tied(e, cov)) {
            if (buf[0])
                strncat(buf, "|", n - strlen(buf) - 1);
            strncat(buf, uhpc_effects[e].name, n - strlen(buf) - 1);
        }
    if (!buf[0])
        snprintf(buf, n, "no catalogue effect");
    return buf;
}

static json_t *uhpc_loop_json(const uhpc_loop_data *d, const uhpc_loop_opts *o,
                              const uhpc_loop_result *r, const uhpc_loop_extra *x)
{
    json_t *j = json_object();
    json_object_set_new(j, "format", json_string("uhpc-loop"));
    json_object_set_new(j, "format_version", json_integer(1));
    json_object_set_new(j, "measured", json_string(d->path));
    json_object_set_new(j, "n_specimens", json_integer(d->n));
    json_object_set_new(j, "n_fitted", json_integer(r->n_used));
    json_object_set_new(j, "n_runouts_not_fitted", json_integer(r->n_runouts));
    json_object_set_new(j, "alpha", json_real(o->alpha));
    json_object_set_new(j, "permutations", json_integer(o->n_perm));
    json_object_set_new(j, "baseline", fit_json(&r->baseline));
    json_t *ca = json_array();
    char buf[256];
    for (int k = 0; k < r->ncand; k++) {
        const uhpc_loop_candidate *c = &r->cand[k];
        json_array_append_new(
            ca,
            json_pack("{s:s,s:s,s:s,s:o,s:o,s:o,s:b,s:i}", "name",
                      tied_names(c->covariate, buf, sizeof buf), "covariate", c->covariate, "test",
                      "Spearman rank correlation of the log10-cycle residuals, "
                      "permutation p-value, Holm-corrected",
                      "statistic", jnum(c->rho), "p_value", jnum(c->p_holm), "p_value_raw",
                      jnum(c->p), "significant", c->significant, "n", c->n));
    }
    json_object_set_new(j, "candidates", ca);
    json_t *un = json_array();
    for (int k = 0; k < r->nuntested; k++)
        json_array_append_new(un, json_pack("{s:s,s:s}", "covariate", r->untested[k].name, "why",
                                            r->untested[k].why));
    for (int k = 0; k < d->nskipped; k++)
        json_array_append_new(
            un, json_pack("{s:s,s:s}", "covariate", d->skipped[k].name, "why", d->skipped[k].why));
    if (d->x_missing)
        json_array_append_new(un, json_pack("{s:s,s:s}", "covariate", "clinker_ratio", "why",
                                            "empty (not measured): the damage-map slope k is "
                                            "not fitted"));
    if (x && x->curves_note[0])
        json_array_append_new(
            un, json_pack("{s:s,s:s}", "covariate", "curve_strain_rate", "why", x->curves_note));
    json_object_set_new(j, "not_tested", un);
    json_t *tr = json_array();
    for (int t = 0; t < r->ntrial; t++) {
        const uhpc_loop_trial *T = &r->trial[t];
        json_t *e = json_pack("{s:s,s:s,s:o,s:b}", "effect", uhpc_effects[T->effect].name,
                              "covariate", T->covariate, "p_value", jnum(T->p), "fitted", T->done);
        if (T->done)
            json_object_set_new(e, "fit", fit_json(&T->fit));
        if (T->note[0])
            json_object_set_new(e, "note", json_string(T->note));
        json_array_append_new(tr, e);
    }
    json_object_set_new(j, "trials", tr);
    if (r->effect) {
        const uhpc_loop_trial *T = &r->trial[r->effect_trial];
        const uhpc_loop_fit *f = &T->fit;
        json_t *p = json_object();
        json_object_set_new(p, f->pname[f->npar - 1], jnum(f->pval[f->npar - 1]));
        json_object_set_new(j, "effect",
                            json_pack("{s:s,s:s,s:o,s:o,s:s,s:o}", "name",
                                      uhpc_effects[r->effect].name, "covariate", T->covariate,
                                      "parameters", p, "p_value", jnum(T->p), "description",
                                      uhpc_effects[r->effect].description, "covariate_reference",
                                      jnum(f->cov_ref)));
    } else {
        json_object_set_new(j, "effect", json_null());
    }
    json_object_set_new(j, "after", fit_json(&r->after));
    json_object_set_new(j, "after_equals_baseline", json_boolean(r->after_is_baseline));
    /* response design */
    const uhpc_loop_response *R = &r->response;
    json_t *dl = json_array(), *sl = json_array();
    for (int k = 0; k < R->nd; k++)
        json_array_append_new(dl, json_real(R->delta[k]));
    for (int k = 0; k < R->ns; k++)
        json_array_append_new(sl, json_real(R->s[k]));
    int nro = 0;
    for (int k = 0; k < R->n; k++)
        nro += R->p[k].runout;
    json_t *rs = json_pack("{s:o,s:o,s:f,s:i,s:i,s:i,s:i}", "delta_levels", dl, "s_max_levels", sl,
                           "s_min", R->s_min, "points", R->n, "points_run_now", R->n_computed,
                           "points_loaded", R->n_loaded, "points_runout", nro);
    if (x) {
        json_object_set_new(rs, "runs", json_integer(x->runs));
        json_object_set_new(rs, "cached_runs", json_integer(x->cached_runs));
        json_object_set_new(rs, "run_seconds", json_real(x->run_seconds));
        json_object_set_new(rs, "specimens_per_point", json_integer(x->specimens_per_point));
        json_object_set_new(rs, "specimen", json_string(x->specimen));
        if (x->n_check) {
            json_t *ck = json_array();
            for (int k = 0; k < x->n_check; k++)
                json_array_append_new(ck, json_pack("{s:s,s:f,s:f,s:f,s:f,s:b}", "material",
                                                    x->check[k].mat ? "uhpc" : "binder", "delta",
                                                    x->check[k].delta, "s_max", x->check[k].s_max,
                                                    "interpolated_log10_cycles", x->check[k].interp,
                                                    "run_log10_cycles", x->check[k].run, "runout",
                                                    x->check[k].runout));
            json_object_set_new(rs, "check_against_fresh_runs", ck);
            json_object_set_new(rs, "check_rms_log10_cycles", jnum(x->check_rms));
        }
    }
    json_object_set_new(j, "response", rs);
    return j;
}

/* ---------------------------------------------------------------- figures ---- */

static int figure(const char *dir, const char *name, const char *title, const char *xl,
                  const double *xb, const double *yb, const double *xa, const double *ya, int n,
                  unsigned char **png, size_t *pn)
{
    double zx[2], zy[2] = {0, 0};
    double lo = INFINITY, hi = -INFINITY;
    for (int i = 0; i < n; i++) {
        lo = fmin(lo, fmin(xb[i], xa[i]));
        hi = fmax(hi, fmax(xb[i], xa[i]));
    }
    zx[0] = lo, zx[1] = hi;
    xyser s[3] = {
        {zx, zy, 2, PLOT_GREY, NULL, 1, 0, 1, 1.0},
        {xb, yb, (size_t)n, plot_color(0), "before (declared model)", 0, PM_CIRCLE + 1, 0, 1.0},
        {xa, ya, (size_t)n, plot_color(1), "after", 0, PM_TRIANGLE + 1, 0, 1.0}};
    xyfig f = {title, xl, "residual log10 N (measured - model)", 0, 0, s, 3, -1, NAN, NAN,
               NAN,   NAN};
    return plot_write(dir, name, 900, 560, plot_xy, &f, png, pn);
}

int uhpc_loop_write(const char *dir, const uhpc_loop_data *d, const uhpc_loop_opts *o,
                    const uhpc_loop_result *r, const uhpc_loop_extra *x)
{
    if (uhpc_mkdir_p(dir))
        return -1;
    char path[1400];
    json_t *j = uhpc_loop_json(d, o, r, x);
    snprintf(path, sizeof path, "%s/loop.json", dir);
    int rc = json_write(j, path);
    /* residuals.csv */
    sbuf b = {0};
    sb_puts(&b, "specimen,material,log10_cycles,fitted_before,residual_before,loo_before,"
                "fitted_after,residual_after,loo_after\n");
    for (int i = 0; i < d->n; i++) {
        sb_csv(&b, d->id[i]);
        if (r->use[i])
            sb_csvf(&b, ",%s,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                    d->mat[i] ? "uhpc" : "binder", d->y[i], r->baseline.fitted[i],
                    r->baseline.resid[i], r->baseline.loo[i], r->after.fitted[i], r->after.resid[i],
                    r->after.loo[i]);
        else
            sb_csvf(&b, ",%s,%.17g,,,,,,\n", d->mat[i] ? "uhpc" : "binder", d->y[i]);
    }
    snprintf(path, sizeof path, "%s/residuals.csv", dir);
    if (!rc)
        rc = sb_write(&b, path);
    sb_free(&b);
    snprintf(path, sizeof path, "%s/response.json", dir);
    if (!rc)
        rc = uhpc_loop_response_save(&r->response, path);
    /* HTML with residual figures before / after */
    int n = 0;
    for (int i = 0; i < d->n; i++)
        n += r->use[i];
    double *fb = malloc(n * sizeof *fb), *rb = malloc(n * sizeof *rb);
    double *fa = malloc(n * sizeof *fa), *ra = malloc(n * sizeof *ra);
    double *cv = malloc(n * sizeof *cv);
    if (!fb || !rb || !fa || !ra || !cv) {
        free(fb), free(rb), free(fa), free(ra), free(cv);
        json_decref(j);
        return rc ? rc : uhpc_error_set(UHPC_ENOMEM, "loop: out of memory");
    }
    for (int i = 0, q = 0; i < d->n; i++)
        if (r->use[i]) {
            fb[q] = r->baseline.fitted[i], rb[q] = r->baseline.resid[i];
            fa[q] = r->after.fitted[i], ra[q] = r->after.resid[i];
            q++;
        }
    sbuf h = {0};
    html_begin(&h, "uhpc loop: model vs measurement");
    sb_printf(&h, "<h1>uhpc loop</h1><p>Measured data: <code>");
    sb_esc(&h, d->path);
    sb_printf(&h, "</code>, %d specimens (%d fitted, %d runouts not fitted).</p>", d->n, r->n_used,
              r->n_runouts);
    sb_puts(&h, "<h2>Errors (log10 cycles)</h2><table><tr><th></th><th>RMSE</th>"
                "<th>leave-one-out RMSE</th></tr><tr><td>baseline (declared model)</td>");
    html_num(&h, j, "baseline/rmse_log10_cycles");
    html_num(&h, j, "baseline/cv_rmse_log10_cycles");
    sb_puts(&h, "</tr><tr><td>after</td>");
    html_num(&h, j, "after/rmse_log10_cycles");
    html_num(&h, j, "after/cv_rmse_log10_cycles");
    sb_puts(&h, "</tr></table>");
    if (r->effect) {
        sb_printf(&h, "<p>Effect added: <b>%s</b> (", uhpc_effects[r->effect].name);
        sb_esc(&h, uhpc_effects[r->effect].description);
        sb_printf(&h, "), revealed by <code>%s</code>.</p>", r->trial[r->effect_trial].covariate);
    } else {
        html_warning(&h, "No candidate covariate is significant after correction for the number "
                         "of tests, or no catalogue effect lowered the cross-validated error: "
                         "the loop adds no effect and 'after' equals the baseline.");
    }
    sb_puts(&h, "<h2>Residual tests</h2><table><tr><th>covariate</th><th>effects it points "
                "at</th><th>Spearman rho</th><th>p (raw)</th><th>p (Holm)</th><th>"
                "significant</th></tr>");
    char buf[256];
    for (int k = 0; k < r->ncand; k++) {
        sb_puts(&h, "<tr><td>");
        sb_esc(&h, r->cand[k].covariate);
        sb_puts(&h, "</td><td>");
        sb_esc(&h, tied_names(r->cand[k].covariate, buf, sizeof buf));
        sb_puts(&h, "</td>");
        html_numf(&h, j, "candidates/%d/statistic", k);
        html_numf(&h, j, "candidates/%d/p_value_raw", k);
        html_numf(&h, j, "candidates/%d/p_value", k);
        sb_printf(&h, "<td>%s</td></tr>", r->cand[k].significant ? "yes" : "no");
    }
    sb_puts(&h, "</table>");
    unsigned char *png = NULL;
    size_t pn = 0;
    if (!rc)
        rc = figure(dir, "residuals_fitted", "Residuals against the fitted value", "fitted log10 N",
                    fb, rb, fa, ra, n, &png, &pn);
    if (!rc) {
        html_figure(&h, png, pn, "residuals_fitted.svg",
                    "Residuals (log10 cycles) against the fitted value, before and after.");
        free(png);
    }
    for (int k = 0; k < r->ncand && !rc; k++) {
        const char *cn = r->cand[k].covariate;
        const double *v = NULL;
        if (!strcmp(cn, "s_max"))
            v = d->smax;
        else if (!strcmp(cn, "s_min"))
            v = d->smin;
        else if (!strcmp(cn, "clinker_ratio"))
            v = d->x;
        else if (strcmp(cn, "material") && strcmp(cn, "fitted"))
            v = uhpc_loop_cov(d, cn);
        double *mv = NULL;
        if (!strcmp(cn, "material")) {
            mv = malloc(d->n * sizeof *mv);
            for (int i = 0; i < d->n; i++)
                mv[i] = d->mat[i];
            v = mv;
        }
        if (!v)
            continue;
        for (int i = 0, q = 0; i < d->n; i++)
            if (r->use[i])
                cv[q++] = v[i];
        free(mv);
        char name[128], title[256];
        snprintf(name, sizeof name, "residuals_%s", cn);
        snprintf(title, sizeof title, "Residuals against %s (Holm p = %.3g)", cn,
                 r->cand[k].p_holm);
        rc = figure(dir, name, title, cn, cv, rb, cv, ra, n, &png, &pn);
        if (!rc) {
            snprintf(title, sizeof title, "%s.svg", name);
            html_figure(&h, png, pn, title, "Residuals before (circles) and after (triangles).");
            free(png);
        }
    }
    free(fb), free(rb), free(fa), free(ra), free(cv);
    html_end(&h, j);
    snprintf(path, sizeof path, "%s/loop.html", dir);
    if (!rc)
        rc = sb_write(&h, path);
    sb_free(&h);
    json_decref(j);
    return rc;
}
