/* Real uhpc runs for calibrate, damage-map fit and loop: every objective evaluation and every
 * response design point goes through uhpc_run() (the same library call as `uhpc run`) on a
 * scene written to the work directory; nothing here models the response itself. */
#include "uhpc/config.h"
#include "uhpc/core.h"
#include "uhpc/model.h"
#include "uhpc/solver.h"

#include <jansson.h>
#include <math.h>
#include <stddef.h>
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

static int run_plain(uhpc_runner *r, const uhpc_scene *s, int protocol, json_t *extra,
                     uhpc_run_summary *sum);

/* ---------------------------------------------------------------- result cache ---- */

/* The run's identity: the scene's content (not its HDF5 file, whose object headers carry
 * modification times), the merged parameters as canonical JSON, protocol, device and the
 * program's version and revision. Provenance fields (command line, input hashes) do not enter:
 * they do not change the run. */
static int run_key(const uhpc_scene *s, const json_t *p, int protocol, int device, char hex[65])
{
    char *buf = NULL;
    size_t len = 0;
    FILE *m = open_memstream(&buf, &len);
    if (!m)
        return uhpc_error_set(UHPC_ENOMEM, "runner: out of memory");
    char *pj = json_dumps(p, JSON_SORT_KEYS | JSON_COMPACT | JSON_REAL_PRECISION(17));
    fprintf(m, "uhpc-run-key-1\n%s %s\nprotocol %d device %d\n%s\n", uhpc_version(),
            uhpc_git_revision(), protocol, device, pj ? pj : "");
    free(pj);
    fwrite(&s->np, sizeof s->np, 1, m);
    fwrite(s->pos, sizeof(double), 3 * s->np, m);
    fwrite(s->radius, sizeof(double), s->np, m);
    fwrite(s->phase, 1, s->np, m);
    if (s->grain)
        fwrite(s->grain, sizeof(int32_t), s->np, m);
    if (s->clinker)
        fwrite(s->clinker, sizeof(double), s->np, m);
    fwrite(&s->nb, sizeof s->nb, 1, m);
    fwrite(s->bi, sizeof(int32_t), s->nb, m);
    fwrite(s->bj, sizeof(int32_t), s->nb, m);
    fwrite(s->btype, 1, s->nb, m);
    fwrite(s->d_init, sizeof(double), s->nb, m);
    fwrite(s->L_init, sizeof(double), s->nb, m);
    if (s->delta_n)
        fwrite(s->delta_n, sizeof(double), s->nb, m);
    if (s->delta_s)
        fwrite(s->delta_s, sizeof(double), s->nb, m);
    fwrite(&s->shape, sizeof s->shape, 1, m);
    fwrite(s->dims, sizeof(double), 3, m);
    fwrite(&s->z_bottom, sizeof(double), 1, m);
    fwrite(&s->z_top, sizeof(double), 1, m);
    fwrite(&s->dt, sizeof(double), 1, m);
    fwrite(s->pmat, sizeof s->pmat, 1, m); /* doubles only: no padding */
    size_t o = offsetof(uhpc_bond_material, E_b);
    for (int t = 0; t < UHPC_NBONDTYPES; t++) {
        fprintf(m, "%s\n", s->bmat[t].law); /* the bytes after its NUL are not content */
        fwrite((const char *)&s->bmat[t] + o, 1, sizeof(uhpc_bond_material) - o, m);
    }
    fclose(m);
    uhpc_sha256_buf(buf, len, hex);
    free(buf);
    return 0;
}

static const char *const sum_keys[] = {"protocol",
                                       "device",
                                       "n_particles",
                                       "n_bonds_binder",
                                       "n_bonds_itz",
                                       "n_bonds_aggregate",
                                       "dt",
                                       "dt_critical",
                                       "dt_safety",
                                       "steps",
                                       "wall_seconds",
                                       "youngs_modulus_pa",
                                       "tangent_modulus_pa",
                                       "strength_pa",
                                       "breakage_strain",
                                       "cycles_to_failure",
                                       "failed",
                                       "cycles_done",
                                       "reference_strength_pa",
                                       "s_upper",
                                       "s_lower",
                                       "cycle_period_s",
                                       "wave_transit_s"};
#define NSUMK (sizeof sum_keys / sizeof sum_keys[0])

/* the summary's numbers in sum_keys order (doubles hold the integers exactly) */
static void sum_pack(const uhpc_run_summary *u, double v[NSUMK])
{
    double a[NSUMK] = {u->protocol,
                       u->device,
                       (double)u->n_particles,
                       (double)u->n_bonds[0],
                       (double)u->n_bonds[1],
                       (double)u->n_bonds[2],
                       u->dt,
                       u->dt_critical,
                       u->dt_safety,
                       (double)u->steps,
                       u->wall_seconds,
                       u->youngs_modulus_pa,
                       u->tangent_modulus_pa,
                       u->strength_pa,
                       u->breakage_strain,
                       (double)u->cycles_to_failure,
                       u->failed,
                       (double)u->cycles_done,
                       u->reference_strength_pa,
                       u->s_upper,
                       u->s_lower,
                       u->cycle_period_s,
                       u->wave_transit_s};
    memcpy(v, a, sizeof a);
}

static void sum_unpack(const double v[NSUMK], uhpc_run_summary *u)
{
    memset(u, 0, sizeof *u);
    u->protocol = (int)v[0], u->device = (int)v[1], u->n_particles = (size_t)v[2];
    for (int t = 0; t < 3; t++)
        u->n_bonds[t] = (size_t)v[3 + t];
    u->dt = v[6], u->dt_critical = v[7], u->dt_safety = v[8], u->steps = (long long)v[9];
    u->wall_seconds = v[10], u->youngs_modulus_pa = v[11], u->tangent_modulus_pa = v[12];
    u->strength_pa = v[13], u->breakage_strain = v[14], u->cycles_to_failure = (long long)v[15];
    u->failed = (int)v[16], u->cycles_done = (long long)v[17], u->reference_strength_pa = v[18];
    u->s_upper = v[19], u->s_lower = v[20], u->cycle_period_s = v[21], u->wave_transit_s = v[22];
}

/* 1 and *sum filled when the cache holds the run; a cache file that does not parse is a miss */
static int cache_get(const uhpc_runner *r, const char *hex, uhpc_run_summary *sum)
{
    char path[1200];
    snprintf(path, sizeof path, "%s/%s.json", r->cache_dir, hex);
    json_t *j = json_load_file(path, 0, NULL);
    if (!j)
        return 0;
    double v[NSUMK];
    int ok = !strcmp(json_string_value(json_object_get(j, "key"))
                         ? json_string_value(json_object_get(j, "key"))
                         : "",
                     hex);
    for (size_t k = 0; ok && k < NSUMK; k++) {
        json_t *x = json_object_get(j, sum_keys[k]);
        if (json_is_number(x))
            v[k] = json_number_value(x);
        else if (json_is_null(x))
            v[k] = NAN;
        else if (json_is_string(x) && !strcmp(json_string_value(x), "inf"))
            v[k] = INFINITY;
        else if (json_is_string(x) && !strcmp(json_string_value(x), "-inf"))
            v[k] = -INFINITY;
        else
            ok = 0;
    }
    json_decref(j);
    if (ok)
        sum_unpack(v, sum);
    return ok;
}

static int cache_put(const uhpc_runner *r, const char *hex, const uhpc_run_summary *sum)
{
    if (uhpc_mkdir_p(r->cache_dir))
        return -1;
    double v[NSUMK];
    sum_pack(sum, v);
    json_t *j = json_object();
    json_object_set_new(j, "format", json_string("uhpc-run-cache"));
    json_object_set_new(j, "key", json_string(hex));
    for (size_t k = 0; k < NSUMK; k++)
        json_object_set_new(j, sum_keys[k],
                            isnan(v[k])   ? json_null()
                            : isinf(v[k]) ? json_string(v[k] > 0 ? "inf" : "-inf")
                                          : json_real(v[k]));
    char *t = json_dumps(j, JSON_INDENT(1) | JSON_REAL_PRECISION(17));
    json_decref(j);
    if (!t)
        return uhpc_error_set(UHPC_ENOMEM, "runner: out of memory");
    char path[1200];
    snprintf(path, sizeof path, "%s/%s.json", r->cache_dir, hex);
    int rc = uhpc_write_file_atomic(path, t, strlen(t));
    free(t);
    return rc;
}

static int run_one(uhpc_runner *r, const uhpc_scene *s, int protocol, json_t *extra,
                   uhpc_run_summary *sum)
{
    char key[65] = "";
    if (r->cache_dir[0]) {
        json_t *p = json_deep_copy((json_t *)r->base);
        if (extra)
            json_merge(p, extra);
        int krc = run_key(s, p, protocol, r->device, key);
        json_decref(p);
        if (krc)
            return -1;
        if (cache_get(r, key, sum)) {
            r->cache_hits++;
            return 0;
        }
    }
    int rc = run_plain(r, s, protocol, extra, sum);
    if (!rc && key[0] && !sum->interrupted && cache_put(r, key, sum))
        return -1;
    return rc;
}

static int run_plain(uhpc_runner *r, const uhpc_scene *s, int protocol, json_t *extra,
                     uhpc_run_summary *sum)
{
    if (uhpc_mkdir_p(r->dir))
        return -1;
    long id = r->next_id++;
    r->nruns++;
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
                       .threads = r->threads,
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
    char law[UHPC_CFG_SIZE(uhpc_bond_material, law)];
    double E_b, nu_b, sigma_max, tau_max, sigma_yield, alpha, ratio_sigma_fat, ratio_tau_fat,
        ratio_sigma_cfat, delta_c;
    double ignored_delta_n, ignored_delta_s; /* accepted keys without effect */
} bmat_cfg;

#define BF(k, lo, open)                                                                            \
    {                                                                                              \
#k, UHPC_CFG_DOUBLE, 0, lo, INFINITY, open, offsetof(bmat_cfg, k), "", ""                  \
    }
static const uhpc_cfg_field bmat_fields[] = {
    {"law", UHPC_CFG_STRING, 0, 0, 0, 0, offsetof(bmat_cfg, law), "", "bond law",
     UHPC_CFG_SIZE(bmat_cfg, law)},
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
    {"delta_n", UHPC_CFG_DOUBLE, 0, 0, INFINITY, 1, offsetof(bmat_cfg, ignored_delta_n), "",
     "ignored: per-bond arrays"},
    {"delta_s", UHPC_CFG_DOUBLE, 0, 0, INFINITY, 1, offsetof(bmat_cfg, ignored_delta_s), "",
     "ignored: per-bond arrays"},
};
#undef BF

const uhpc_cfg_table *uhpc_runner_cfg_tables(size_t *n)
{
    static const uhpc_cfg_table t[] = {
        {"materials.bond", bmat_fields, sizeof bmat_fields / sizeof bmat_fields[0],
         sizeof(bmat_cfg)},
    };
    *n = sizeof t / sizeof t[0];
    return t;
}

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
