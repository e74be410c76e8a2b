/* Real uhpc runs for calibrate, damage-map fit and loop: every objective evaluation and every
 * response design point goes through uhpc_run() (the same library call as `uhpc run`) on a
 * scene written to the work directory; nothing here models the response itself. */
#include "uhpc/config.h"
#include "uhpc/core.h"
#include "uhpc/model.h"
#include "uhpc/solver.h"

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* Settings that make a few-hundred-particle specimen run in seconds on one core (docs/
 * calibrate.md): one thread, local damping 0.3 (quasi-static response without the seating
 * oscillations that would trip the post-peak stop rule), platen speed 1 m/s, fatigue cycle
 * period 10 us. A --params file replaces any of these. */
static const char *default_base =
    "{\"threads\": 1, \"damping\": 0.3,"
    " \"static\": {\"platen_speed\": 1.0, \"max_strain\": 0.03},"
    " \"fatigue\": {\"cycle_period_s\": 1e-5, \"max_cycles\": 60},"
    " \"output\": {\"snapshot_fractions\": false, \"checkpoint_every\": 0,"
    " \"checkpoint_minutes\": 0}}";

/* merge b into a recursively (b wins) */
static void json_merge(json_t *a, const json_t *b)
{
    const char *k;
    json_t *v;
    json_object_foreach((json_t *)b, k, v)
    {
        json_t *av = json_object_get(a, k);
        if (json_is_object(av) && json_is_object(v))
            json_merge(av, v);
        else
            json_object_set(a, k, v);
    }
}

int uhpc_runner_init(uhpc_runner *r, const char *dir, const char *base_params, int keep)
{
    memset(r, 0, sizeof *r);
    snprintf(r->dir, sizeof r->dir, "%s", dir);
    r->keep = keep;
    r->device = UHPC_DEVICE_CPU;
    json_error_t je;
    r->base = json_loads(default_base, 0, &je);
    if (!r->base)
        return uhpc_error_set(UHPC_EINTERNAL, "runner: default parameters do not parse");
    if (base_params) {
        json_t *u = json_load_file(base_params, 0, &je);
        if (!u) {
            json_decref((json_t *)r->base);
            r->base = NULL;
            return uhpc_error_set(uhpc_file_exists(base_params) ? UHPC_EFORMAT : UHPC_ENOTFOUND,
                                  "%s:%d: %s", base_params, je.line, je.text);
        }
        if (!json_is_object(u)) {
            json_decref(u);
            json_decref((json_t *)r->base);
            r->base = NULL;
            return uhpc_error_set(UHPC_EFORMAT, "%s: expected a JSON object", base_params);
        }
        json_merge((json_t *)r->base, u);
        json_decref(u);
    }
    return 0;
}

void uhpc_runner_free(uhpc_runner *r)
{
    if (r->base)
        json_decref((json_t *)r->base);
    r->base = NULL;
}

static int run_one(uhpc_runner *r, const uhpc_scene *s, int protocol, json_t *extra,
                   uhpc_run_summary *sum)
{
    if (uhpc_mkdir_p(r->dir))
        return -1;
    long id = r->nruns++;
    char scene[1200], par[1200], out[1200];
    snprintf(scene, sizeof scene, "%s/run_%06ld_scene.h5", r->dir, id);
    snprintf(par, sizeof par, "%s/run_%06ld_params.json", r->dir, id);
    snprintf(out, sizeof out, "%s/run_%06ld_results.h5", r->dir, id);
    json_t *p = json_deep_copy((json_t *)r->base);
    if (extra)
        json_merge(p, extra);
    int rc = json_dump_file(p, par, JSON_INDENT(1) | JSON_REAL_PRECISION(17));
    json_decref(p);
    if (rc)
        return uhpc_error_set(UHPC_EIO, "runner: cannot write %s", par);
    if (uhpc_scene_write(s, scene))
        return -1;
    uhpc_run_opts o = {.scene_path = scene,
                       .out_path = out,
                       .params_path = par,
                       .protocol = protocol,
                       .device = r->device,
                       .quiet = 1,
                       .command_line = "uhpc model runner"};
    double t0 = uhpc_now();
    int q = uhpc_quiet;
    uhpc_quiet = 1; /* the solver's per-run notes would drown the caller's progress */
    rc = uhpc_run(&o, sum);
    uhpc_quiet = q;
    r->seconds += uhpc_now() - t0;
    if (!r->keep) {
        unlink(scene);
        unlink(par);
        unlink(out);
        /* the run's side directory (checkpoints) when the solver made one */
        char side[1300];
        snprintf(side, sizeof side, "%s.run", out);
        rmdir(side);
        /* the XDMF companion of the results (docs/formats.md) */
        char xmf[1300];
        snprintf(xmf, sizeof xmf, "%s/run_%06ld_results.xmf", r->dir, id);
        unlink(xmf);
    }
    return rc;
}

int uhpc_runner_static(uhpc_runner *r, const uhpc_scene *s, uhpc_run_summary *sum)
{
    return run_one(r, s, UHPC_PROTOCOL_STATIC, NULL, sum);
}

int uhpc_runner_fatigue(uhpc_runner *r, const uhpc_scene *s, double ref_strength, double s_upper,
                        double s_lower, uhpc_run_summary *sum)
{
    json_t *x = json_pack("{s:{s:f,s:f,s:f}}", "fatigue", "reference_strength_pa", ref_strength,
                          "s_upper", s_upper, "s_lower", s_lower);
    int rc = run_one(r, s, UHPC_PROTOCOL_FATIGUE, x, sum);
    json_decref(x);
    return rc;
}

typedef struct {
    char law[UHPC_CFG_STRLEN];
    double E_b, nu_b, sigma_max, tau_max, sigma_yield, alpha, ratio_sigma_fat, ratio_tau_fat,
        ratio_sigma_cfat, delta_c;
} bmat_cfg;

#define BF(k, lo, open)                                                                            \
    {                                                                                              \
#k, UHPC_CFG_DOUBLE, 0, lo, INFINITY, open, offsetof(bmat_cfg, k), "", ""                  \
    }
static const uhpc_cfg_field bmat_fields[] = {
    {"law", UHPC_CFG_STRING, 0, 0, 0, 0, offsetof(bmat_cfg, law), "", "bond law"},
    BF(E_b, 0, 1),
    BF(nu_b, -1, 1),
    BF(sigma_max, 0, 1),
    BF(tau_max, 0, 1),
    BF(sigma_yield, 0, 1),
    BF(alpha, 0, 0),
    BF(ratio_sigma_fat, 0, 1),
    BF(ratio_tau_fat, 0, 1),
    BF(ratio_sigma_cfat, 0, 1), /* law rheological_compression (not in the paper) */
    BF(delta_c, 0, 1),
    {"delta_n", UHPC_CFG_DOUBLE, 0, 0, INFINITY, 1, 0, "", "ignored: per-bond arrays"},
    {"delta_s", UHPC_CFG_DOUBLE, 0, 0, INFINITY, 1, 0, "", "ignored: per-bond arrays"},
};
#undef BF

/* The base file's "bond" materials are the starting point of a fit, not fixed overrides: they
 * move into the scene materials and out of the run parameters, so that the fitted values reach
 * the runs. */
int uhpc_runner_take_materials(uhpc_runner *r, uhpc_bond_material bm[3], const char *file)
{
    json_t *bond = json_object_get((json_t *)r->base, "bond");
    if (!bond)
        return 0;
    if (!json_is_object(bond))
        return uhpc_error_set(UHPC_EKEY, "%s: key \"bond\" must be an object", file);
    const char *key;
    json_t *val;
    json_object_foreach(bond, key, val)
    {
        int t = -1;
        for (int q = 0; q < UHPC_NBONDTYPES; q++)
            if (!strcmp(key, uhpc_bond_type_names[q]))
                t = q;
        if (t < 0)
            return uhpc_error_set(UHPC_EKEY,
                                  "%s: unknown key \"bond.%s\" (allowed: binder, itz, aggregate)",
                                  file, key);
        uhpc_bond_material *m = &bm[t];
        bmat_cfg c;
        snprintf(c.law, sizeof c.law, "%s", m->law);
        c.E_b = m->E_b, c.nu_b = m->nu_b, c.sigma_max = m->sigma_max, c.tau_max = m->tau_max;
        c.sigma_yield = m->sigma_yield, c.alpha = m->alpha;
        c.ratio_sigma_fat = m->ratio_sigma_fat, c.ratio_tau_fat = m->ratio_tau_fat;
        c.ratio_sigma_cfat = m->ratio_sigma_cfat, c.delta_c = m->delta_c;
        char where[64];
        snprintf(where, sizeof where, "bond.%s", key);
        if (uhpc_cfg_apply(val, file, where, bmat_fields,
                           sizeof bmat_fields / sizeof bmat_fields[0], &c))
            return -1;
        snprintf(m->law, sizeof m->law, "%s", c.law);
        m->E_b = c.E_b, m->nu_b = c.nu_b, m->sigma_max = c.sigma_max, m->tau_max = c.tau_max;
        m->sigma_yield = c.sigma_yield, m->alpha = c.alpha;
        m->ratio_sigma_fat = c.ratio_sigma_fat, m->ratio_tau_fat = c.ratio_tau_fat;
        m->ratio_sigma_cfat = c.ratio_sigma_cfat, m->delta_c = c.delta_c;
    }
    json_object_del((json_t *)r->base, "bond");
    return 0;
}
