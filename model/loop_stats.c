/* uhpc loop, statistical part: the censored Basquin baseline (log10 N on S_max + declared terms,
 * run-outs right-censored), the forward selection of missing terms on its residuals
 * (model/sn_select.c), the comparison with the simulation-model baseline when it was fitted,
 * and the outputs (loop.json, residuals.csv, loop.html). docs/loop.md describes the method. */
#include "../report/html.h"
#include "uhpc/core.h"
#include "uhpc/model.h"
#include "uhpc/stats.h"

/* relative LOO difference below which the two baselines count as equal */
#define UHPC_LOOP_TIE 1e-6

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int uhpc_loop_parse_terms(const uhpc_sn_frame *f, const char *list, uhpc_sn_term *t, int *nt)
{
    *nt = 0;
    char buf[1024];
    snprintf(buf, sizeof buf, "%s", list);
    /* split on commas outside parentheses (hinge(x,c) has one inside) */
    char *s = buf;
    int depth = 0;
    for (char *p = buf;; p++) {
        if (*p == '(')
            depth++;
        else if (*p == ')')
            depth--;
        if (*p && (*p != ',' || depth))
            continue;
        int end = !*p;
        *p = 0;
        if (*s) {
            if (*nt >= UHPC_SN_MAXTERM)
                return uhpc_error_set(UHPC_EINVAL, "--terms: more than %d terms", UHPC_SN_MAXTERM);
            if (uhpc_sn_term_parse(f, s, &t[*nt]))
                return -1;
            (*nt)++;
        }
        if (end)
            break;
        s = p + 1;
    }
    return 0;
}

static int predict(const uhpc_sn_frame *f, const uhpc_sn_term *t, int nt, const uhpc_sn_fit *fit,
                   const double *off, double *out)
{
    double *X;
    int p;
    if (uhpc_sn_design(f, t, nt, &X, &p, NULL, NULL))
        return -1;
    for (int i = 0; i < f->n; i++) {
        double m = off ? off[i] : 0;
        for (int j = 0; j < p; j++)
            m += X[(size_t)i * p + j] * fit->beta[j];
        out[i] = m;
    }
    free(X);
    return 0;
}

void uhpc_loop_stats_free(uhpc_loop_stats_result *r)
{
    uhpc_sn_select_free(&r->stat);
    uhpc_sn_select_free(&r->onmodel);
    free(r->fit_before);
    memset(r, 0, sizeof *r);
}

int uhpc_loop_stats_run(const uhpc_sn_frame *f, const uhpc_sn_term *base, int nbase,
                        const uhpc_sn_select_opts *o, const uhpc_loop_model_ref *m,
                        uhpc_loop_stats_result *r)
{
    memset(r, 0, sizeof *r);
    int n = f->n;
    r->fit_before = malloc(4 * n * sizeof *r->fit_before);
    if (!r->fit_before)
        return uhpc_error_set(UHPC_ENOMEM, "loop: out of memory");
    r->loo_before = r->fit_before + n;
    r->fit_after = r->fit_before + 2 * n;
    r->loo_after = r->fit_before + 3 * n;
    if (uhpc_sn_select(f, base, nbase, NULL, o, &r->stat))
        goto fail;
    const uhpc_sn_select_result *s = &r->stat;
    const double *off = NULL;
    /* the simulation model earns its place only when it predicts better out of sample than the
     * statistical baseline; then effects are searched with its prediction as a known offset.
     * Better means by more than round-off: with one material, a constant clinker ratio and two
     * load levels the transfer a + b R(S_max) spans the same fits as the Basquin line (RWTH
     * C80: both LOO 0.5835, 3.5e-10 apart), and a tie goes to the model with fewer
     * assumptions. */
    if (m && m->have && m->cv_rmse < s->cv_before * (1 - UHPC_LOOP_TIE)) {
        r->searched_on_model = 1;
        if (uhpc_sn_select(f, NULL, 0, m->fitted, o, &r->onmodel))
            goto fail;
        s = &r->onmodel;
        off = m->fitted;
    }
    r->sel = s;
    if (predict(f, s->term, s->nbase, &s->before, off, r->fit_before) ||
        predict(f, s->term, s->nterm, &s->after, off, r->fit_after) ||
        uhpc_sn_loo(f, s->term, s->nbase, off, &r->cv_check, r->loo_before) ||
        uhpc_sn_loo(f, s->term, s->nterm, off, &r->cv_check, r->loo_after))
        goto fail;
    return 0;
fail:
    uhpc_loop_stats_free(r);
    return -1;
}

/* ---------------------------------------------------------------- outputs ---- */

static json_t *fit_json(const uhpc_sn_frame *f, const uhpc_sn_select_result *s, int after)
{
    const uhpc_sn_fit *fit = after ? &s->after : &s->before;
    int nt = after ? s->nterm : s->nbase;
    json_t *o = json_object(), *terms = json_array(), *co = json_array();
    for (int k = 0; k < nt; k++) {
        char b[128];
        uhpc_sn_term_name(f, &s->term[k], b, sizeof b);
        json_array_append_new(terms, json_string(b));
    }
    for (int j = 0; j < fit->p; j++)
        json_array_append_new(co,
                              json_pack("{s:s,s:o,s:o,s:o,s:o}", "name", fit->name[j], "estimate",
                                        jnum(fit->beta[j]), "se", jnum(fit->se[j]), "ci95_low",
                                        jnum(fit->beta[j] - 1.959964 * fit->se[j]), "ci95_high",
                                        jnum(fit->beta[j] + 1.959964 * fit->se[j])));
    json_object_set_new(o, "terms", terms);
    json_object_set_new(o, "coefficients", co);
    json_object_set_new(o, "sigma_log10_cycles", jnum(fit->sigma));
    json_object_set_new(o, "log_sigma_se", jnum(fit->se_log_sigma));
    json_object_set_new(o, "censored_loglik", jnum(fit->loglik));
    json_object_set_new(o, "cv_rmse_log10_cycles", jnum(after ? s->cv_after : s->cv_before));
    json_object_set_new(o, "converged", json_boolean(fit->converged));
    return o;
}

static json_t *cand_json(const uhpc_sn_cand *c)
{
    return json_pack("{s:s,s:s,s:i,s:o,s:o,s:o,s:o,s:o,s:o,s:o,s:o}", "term", c->name, "column",
                     c->column, "df", c->df, "lr_statistic", jnum(c->lr), "p_value_raw",
                     jnum(c->p_raw), "p_value_holm", jnum(c->p_holm), "estimate", jnum(c->estimate),
                     "se", jnum(c->se), "ci95_low", jnum(c->ci_lo), "ci95_high", jnum(c->ci_hi),
                     "effect_sd_log10_cycles", jnum(c->effect));
}

static int cmp_cand(const void *a, const void *b)
{
    const uhpc_sn_cand *x = a, *y = b;
    return x->p_raw < y->p_raw ? -1 : x->p_raw > y->p_raw;
}

int uhpc_loop_stats_write(const char *dir, const uhpc_sn_frame *f, const uhpc_sn_select_opts *o,
                          const uhpc_loop_stats_result *r, const uhpc_loop_model_ref *m)
{
    if (uhpc_mkdir_p(dir))
        return -1;
    const uhpc_sn_select_result *s = r->sel, *st = &r->stat;
    int nf = 0;
    for (int i = 0; i < f->n; i++)
        nf += !f->cens[i];
    json_t *root = json_object();
    json_object_set_new(root, "format", json_string("uhpc-loop"));
    json_object_set_new(root, "format_version", json_integer(2));
    json_object_set_new(root, "input", json_string(f->path));
    json_object_set_new(root, "n_specimens", json_integer(f->n));
    json_object_set_new(root, "n_failures", json_integer(nf));
    json_object_set_new(root, "n_runouts", json_integer(f->n - nf));
    json_object_set_new(root, "criterion",
                        json_pack("{s:s,s:s,s:f,s:s,s:f,s:i,s:i,s:s}", "test",
                                  "likelihood ratio against the current model, small-sample F form",
                                  "correction",
                                  "weighted Holm over each round's candidates (each column the "
                                  "same weight, half on its pooled term)",
                                  "alpha", o->alpha, "round_level", "alpha 2^-r in round r",
                                  "min_effect_sd_log10_cycles", o->min_effect, "max_terms",
                                  o->max_terms, "threshold_grid", o->hinge_grid, "cross_validation",
                                  "leave-one-out over the failures, refit of all coefficients"));
    json_t *sk = json_array();
    for (int k = 0; k < f->nskipped; k++)
        json_array_append_new(
            sk, json_pack("{s:s,s:s}", "column", f->skipped[k].name, "why", f->skipped[k].why));
    json_object_set_new(root, "columns_not_tested", sk);
    json_object_set_new(root, "statistical_baseline", fit_json(f, st, 0));
    char cmp[512];
    if (m && m->have) {
        json_t *mb = json_pack("{s:o,s:o,s:i,s:s}", "rmse_log10_cycles", jnum(m->rmse),
                               "cv_rmse_log10_cycles", jnum(m->cv_rmse), "n_used", m->n_used,
                               "details", "model/loop.json");
        json_object_set_new(mb, "warning", m->warning[0] ? json_string(m->warning) : json_null());
        json_t *pv = json_object(), *pe = json_object();
        for (int k = 0; k < m->npar; k++) {
            json_object_set_new(pv, m->pname[k], jnum(m->pval[k]));
            json_object_set_new(pe, m->pname[k], jnum(m->pse[k]));
        }
        json_object_set_new(mb, "parameters", pv);
        json_object_set_new(mb, "standard_errors", pe);
        json_object_set_new(root, "model_baseline", mb);
        if (r->searched_on_model)
            snprintf(cmp, sizeof cmp,
                     "the simulation-model baseline predicts better out of sample (LOO %.4g vs "
                     "%.4g log10 cycles for the censored Basquin baseline): effects searched on "
                     "the model baseline",
                     m->cv_rmse, st->cv_before);
        else if (m->cv_rmse <= st->cv_before * (1 + UHPC_LOOP_TIE))
            snprintf(cmp, sizeof cmp,
                     "the simulation-model baseline predicts as well as the statistical one (LOO "
                     "%.4g vs %.4g log10 cycles for the censored Basquin baseline, equal to a "
                     "relative 1e-6): effects searched on the statistical baseline (fewer "
                     "assumptions)",
                     m->cv_rmse, st->cv_before);
        else
            snprintf(cmp, sizeof cmp,
                     "the simulation-model baseline is worse than the statistical one (LOO %.4g "
                     "vs %.4g log10 cycles for the censored Basquin baseline): effects searched on "
                     "the statistical baseline",
                     m->cv_rmse, st->cv_before);
    } else {
        json_object_set_new(root, "model_baseline", json_null());
        snprintf(cmp, sizeof cmp,
                 "simulation-model baseline not fitted (uhpc loop --model runs it): effects "
                 "searched on the statistical baseline");
    }
    json_object_set_new(root, "baseline_comparison", json_string(cmp));
    json_object_set_new(root, "searched_on",
                        json_string(r->searched_on_model ? "model" : "statistical"));
    if (r->searched_on_model)
        json_object_set_new(root, "model_offset_selection_baseline", fit_json(f, s, 0));
    json_t *ef = json_array();
    for (int k = 0; k < s->nstep; k++) {
        json_t *e = cand_json(&s->step[k].cand);
        json_object_set_new(
            e, "name",
            json_string(s->step[k].physical[0] ? s->step[k].physical : "statistical term"));
        json_object_set_new(e, "kind",
                            json_string(s->step[k].physical[0] ? "physical effect (model/effects.c)"
                                                               : "statistical term"));
        json_object_set_new(e, "censored_loglik_before", jnum(s->step[k].ll_before));
        json_object_set_new(e, "censored_loglik_after", jnum(s->step[k].ll_after));
        json_array_append_new(ef, e);
    }
    json_object_set_new(root, "effects", ef);
    json_object_set_new(root, "after", fit_json(f, s, 1));
    json_object_set_new(root, "cv_rmse_before", jnum(s->cv_before));
    json_object_set_new(root, "cv_rmse_after", jnum(s->cv_after));
    json_object_set_new(root, "cv_rmse_change_percent",
                        jnum(100 * (s->cv_after - s->cv_before) / s->cv_before));
    json_object_set_new(root, "tests",
                        json_pack("{s:i,s:i}", "rounds", s->rounds, "lr_tests", s->ntested_total));
    /* what was not found: the last round's candidates, smallest p first */
    uhpc_sn_cand *last = malloc((s->nlast ? s->nlast : 1) * sizeof *last);
    if (!last) {
        json_decref(root);
        return uhpc_error_set(UHPC_ENOMEM, "loop: out of memory");
    }
    if (s->nlast)
        memcpy(last, s->last, s->nlast * sizeof *last);
    qsort(last, s->nlast, sizeof *last, cmp_cand);
    json_t *nfj = json_array();
    for (int k = 0; k < s->nlast; k++) {
        json_t *e = cand_json(&last[k]);
        json_object_set_new(e, "why_not",
                            json_string(!last[k].significant    ? "Holm p >= the round's level"
                                        : !last[k].large_enough ? "effect below the minimum"
                                                                : "maximum number of terms"));
        json_array_append_new(nfj, e);
    }
    json_object_set_new(root, "not_found", nfj);
    char sum[1024];
    int l = snprintf(sum, sizeof sum, "n = %d (%d run-outs); %d LR tests in %d rounds; ", f->n,
                     f->n - nf, s->ntested_total, s->rounds);
    if (!s->nstep)
        l += snprintf(sum + l, sizeof sum - l, "no term added");
    for (int k = 0; k < s->nstep && l < (int)sizeof sum; k++)
        l += snprintf(sum + l, sizeof sum - l, "%s%s (%s, Holm p %.2g, effect sd %.3g)",
                      k ? ", " : "added ", s->step[k].cand.name,
                      s->step[k].physical[0] ? s->step[k].physical : "statistical term",
                      s->step[k].cand.p_holm, s->step[k].cand.effect);
    if (l < (int)sizeof sum)
        snprintf(sum + l, sizeof sum - l, "; LOO RMSE %.4g -> %.4g log10 cycles", s->cv_before,
                 s->cv_after);
    json_object_set_new(root, "summary", json_string(sum));

    /* residuals.csv */
    sbuf c = {0};
    sb_puts(&c, "specimen,log10_cycles,runout,fitted_before,loo_before,fitted_after,loo_after\n");
    for (int i = 0; i < f->n; i++) {
        sb_csv(&c, f->id[i]);
        sb_csvf(&c, ",%.17g,%d,%.17g,%.17g,%.17g,%.17g\n", f->y[i], f->cens[i], r->fit_before[i],
                r->loo_before[i], r->fit_after[i], r->loo_after[i]);
    }
    /* loop.html: numbers bound to loop.json paths */
    sbuf h = {0};
    html_begin(&h, "uhpc loop: censored S-N regression and residual analysis");
    sb_puts(&h, "<h1>uhpc loop</h1>\n<p>");
    sb_esc(&h, sum);
    sb_puts(&h, "</p>\n<p>");
    sb_esc(&h, cmp);
    sb_puts(&h, "</p>\n");
    if (m && m->have && m->warning[0])
        html_warning(&h, m->warning);
    sb_puts(&h, "<table><tr><th></th><th>LOO RMSE [log10 cycles]</th><th>censored "
                "log-likelihood</th><th>sigma</th></tr>\n<tr><td>statistical baseline</td>");
    html_num(&h, root, "statistical_baseline/cv_rmse_log10_cycles");
    html_num(&h, root, "statistical_baseline/censored_loglik");
    html_num(&h, root, "statistical_baseline/sigma_log10_cycles");
    sb_puts(&h, "</tr>\n");
    if (m && m->have) {
        sb_puts(&h, "<tr><td>simulation-model baseline</td>");
        html_num(&h, root, "model_baseline/cv_rmse_log10_cycles");
        sb_puts(&h, "<td>n/a</td><td>n/a</td></tr>\n");
    }
    sb_puts(&h, "<tr><td>after</td>");
    html_num(&h, root, "after/cv_rmse_log10_cycles");
    html_num(&h, root, "after/censored_loglik");
    html_num(&h, root, "after/sigma_log10_cycles");
    sb_puts(&h, "</tr></table>\n");
    if (m && m->have && m->npar) {
        sb_puts(&h, "<h2>Simulation-model baseline: fitted parameters</h2>\n<table><tr><th>"
                    "parameter</th><th>estimate</th><th>standard error</th></tr>\n");
        for (int k = 0; k < m->npar; k++) {
            sb_puts(&h, "<tr><td>");
            sb_esc(&h, m->pname[k]);
            sb_puts(&h, "</td>");
            html_numf(&h, root, "model_baseline/parameters/%s", m->pname[k]);
            html_numf(&h, root, "model_baseline/standard_errors/%s", m->pname[k]);
            sb_puts(&h, "</tr>\n");
        }
        sb_puts(&h, "</table>\n");
    }
    sb_puts(&h,
            "<h2>Accepted terms</h2>\n<table><tr><th>term</th><th>name</th>"
            "<th>estimate</th><th>95 % CI</th><th></th><th>Holm p</th><th>effect sd</th></tr>\n");
    for (int k = 0; k < s->nstep; k++) {
        sb_puts(&h, "<tr><td>");
        sb_esc(&h, s->step[k].cand.name);
        sb_puts(&h, "</td><td>");
        sb_esc(&h, s->step[k].physical[0] ? s->step[k].physical : "statistical term");
        sb_puts(&h, "</td>");
        html_numf(&h, root, "effects/%d/estimate", k);
        html_numf(&h, root, "effects/%d/ci95_low", k);
        html_numf(&h, root, "effects/%d/ci95_high", k);
        html_numf(&h, root, "effects/%d/p_value_holm", k);
        html_numf(&h, root, "effects/%d/effect_sd_log10_cycles", k);
        sb_puts(&h, "</tr>\n");
    }
    sb_puts(&h, "</table>\n<h2>Not found (last round)</h2>\n<table><tr><th>candidate</th>"
                "<th>raw p</th><th>Holm p</th><th>effect sd</th></tr>\n");
    for (int k = 0; k < s->nlast && k < 40; k++) {
        sb_puts(&h, "<tr><td>");
        sb_esc(&h, last[k].name);
        sb_puts(&h, "</td>");
        html_numf(&h, root, "not_found/%d/p_value_raw", k);
        html_numf(&h, root, "not_found/%d/p_value_holm", k);
        html_numf(&h, root, "not_found/%d/effect_sd_log10_cycles", k);
        sb_puts(&h, "</tr>\n");
    }
    sb_puts(&h, "</table>\n<h2>Columns not tested</h2>\n<ul>\n");
    for (int k = 0; k < f->nskipped; k++) {
        sb_puts(&h, "<li>");
        sb_esc(&h, f->skipped[k].name);
        sb_puts(&h, ": ");
        sb_esc(&h, f->skipped[k].why);
        sb_puts(&h, "</li>\n");
    }
    sb_puts(&h, "</ul>\n");
    html_end(&h, root);
    free(last);
    char p[1400];
    int rc = 0;
    snprintf(p, sizeof p, "%s/residuals.csv", dir);
    rc |= sb_write(&c, p);
    snprintf(p, sizeof p, "%s/loop.html", dir);
    rc |= sb_write(&h, p);
    snprintf(p, sizeof p, "%s/loop.json", dir);
    if (!rc)
        rc = json_write(root, p);
    sb_free(&c);
    sb_free(&h);
    json_decref(root);
    return rc ? -1 : 0;
}
