/* The run parameter file (JSON, checked by field tables of include/uhpc/config.h). Keys are
 * listed in docs/run.md. Material overrides go into the scene copy before the state is built;
 * every material is then checked by its law (solver/bond_registry.c). */
#include "bond_registry.h"
#include "solver_internal.h"
#include "uhpc/config.h"
#include "uhpc/core.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

void uhpc_params_defaults(uhpc_params *p, int protocol)
{
    memset(p, 0, sizeof *p);
    p->dt = 0;
    p->dt_safety = 0.25;
    p->damping = 0;
    p->platen_restitution = 1;
    p->skin_ratio = 0.1;
    p->break_at_zero_cap = 1;
    snprintf(p->gpu_outputs, sizeof p->gpu_outputs, "double");
    p->gpu_forces[0] = 0;  /* "" = by "deterministic" (run.c) */
    p->deterministic = -1; /* not given: the gather, unless gpu_forces says otherwise */
    p->stress_scale = 1;
    p->yield_scale = 1;
    snprintf(p->softening, sizeof p->softening, "cap");
    snprintf(p->shrink, sizeof p->shrink, "keep_stress");
    snprintf(p->damage_base, sizeof p->damage_base, "current");
    snprintf(p->events, sizeof p->events, "every_crossing");
    p->rearm = 0.5;
    p->st_speed = 0.1;
    p->st_stop_fraction = 0.8;
    p->st_max_strain = 0.05;
    p->st_min_strain = 1e-3;
    snprintf(p->ref_mode, sizeof p->ref_mode, "given");
    snprintf(p->control, sizeof p->control, "servo");
    p->s_upper = 0.80;
    p->s_lower = 0.05;
    p->cycle_period = 2e-5;
    p->max_cycles = 300;
    p->ctrl_tau = 0.02;
    p->v_max = 10.0;
    p->fail_force_fraction = 0.95;
    p->fail_strain_factor = 3.0;
    p->fail_strain = 0.05;
    p->output_every = 0;
    p->snap_fractions = 1;
    p->peak_snapshots = 1;
    p->max_rolling = 40;
    p->checkpoint_every = protocol == UHPC_PROTOCOL_FATIGUE ? 10 : 0;
    p->checkpoint_minutes = 30;
    p->record_wall_time = 1;
}

#define D(key, lo, hi, open, field, unit, help)                                                    \
    {                                                                                              \
        key, UHPC_CFG_DOUBLE, 0, lo, hi, open, offsetof(uhpc_params, field), unit, help            \
    }
#define I(key, lo, hi, field, help)                                                                \
    {                                                                                              \
        key, UHPC_CFG_INT, 0, lo, hi, 0, offsetof(uhpc_params, field), "", help                    \
    }
#define B(key, field, help)                                                                        \
    {                                                                                              \
        key, UHPC_CFG_BOOL, 0, 0, 1, 0, offsetof(uhpc_params, field), "", help                     \
    }

static const uhpc_cfg_field root_fields[] = {
    D("dt", 0, 1, 0, dt, "s", "time step; 0 = dt_safety * critical step"),
    D("dt_safety", 0, 1, 1, dt_safety, "", "fraction of the critical step"),
    D("damping", 0, 0.99, 0, damping, "", "local non-viscous damping coefficient"),
    D("platen_restitution", 0, 1, 1, platen_restitution, "",
      "restitution coefficient of the particle-platen contact (1 = no dashpot)"),
    D("skin", 0, 2, 1, skin_ratio, "", "Verlet skin / mean particle diameter"),
    I("threads", 0, 1024, threads, "OpenMP threads (0 = default)"),
    B("break_at_zero_cap", break_at_zero_cap, "softened-out bonds break"),
    {"gpu_outputs", UHPC_CFG_STRING, 0, 0, 0, 0, offsetof(uhpc_params, gpu_outputs), "",
     "\"double\" | \"float\": GPU per-bond/contact force outputs",
     UHPC_CFG_SIZE(uhpc_params, gpu_outputs)},
    {"gpu_forces", UHPC_CFG_STRING, 0, 0, 0, 0, offsetof(uhpc_params, gpu_forces), "",
     "\"gather\" | \"atomic\": GPU force accumulation", UHPC_CFG_SIZE(uhpc_params, gpu_forces)},
    B("deterministic", deterministic, "GPU: true the bit-identical gather, false atomic sums"),
    {"material", UHPC_CFG_STRING, 0, 0, 0, 0, offsetof(uhpc_params, material), "",
     "material name in the results (default: uhpc with aggregate particles, else binder)",
     UHPC_CFG_SIZE(uhpc_params, material)},
    {"particle", UHPC_CFG_OBJECT, 0, 0, 0, 0, 0, "", "per-phase particle materials"},
    {"bond", UHPC_CFG_OBJECT, 0, 0, 0, 0, 0, "", "per-type bond materials"},
    {"static", UHPC_CFG_OBJECT, 0, 0, 0, 0, 0, "", "static protocol"},
    {"fatigue", UHPC_CFG_OBJECT, 0, 0, 0, 0, 0, "", "fatigue protocol"},
    {"output", UHPC_CFG_OBJECT, 0, 0, 0, 0, 0, "", "output settings"},
    {"model", UHPC_CFG_OBJECT, 0, 0, 0, 0, 0, "", "readings of the paper's bond law"},
};
static const uhpc_cfg_field model_fields[] = {
    {"name", UHPC_CFG_STRING, 0, 0, 0, 0, offsetof(uhpc_params, model_name), "",
     "a named set of the readings (model_presets); its keys can be overridden one by one",
     UHPC_CFG_SIZE(uhpc_params, model_name)},
    D("stress_scale", 0, 1e6, 1, stress_scale, "",
      "factor on sigma_max, tau_max and sigma_yield of every bond type"),
    D("yield_scale", 0, 1e6, 1, yield_scale, "", "further factor on sigma_yield alone"),
    {"softening", UHPC_CFG_STRING, 0, 0, 0, 0, offsetof(uhpc_params, softening), "",
     "\"cap\" | \"persistent\" | \"plastic_strain\": Eq. 4 after the first yield",
     UHPC_CFG_SIZE(uhpc_params, softening)},
    {"shrink", UHPC_CFG_STRING, 0, 0, 0, 0, offsetof(uhpc_params, shrink), "",
     "\"keep_stress\" | \"keep_force\" | \"keep_moment\": state after Eqs. 7, 10",
     UHPC_CFG_SIZE(uhpc_params, shrink)},
    {"damage_base", UHPC_CFG_STRING, 0, 0, 0, 0, offsetof(uhpc_params, damage_base), "",
     "\"current\" | \"initial\": the diameter Eqs. 7, 10 multiply",
     UHPC_CFG_SIZE(uhpc_params, damage_base)},
    {"events", UHPC_CFG_STRING, 0, 0, 0, 0, offsetof(uhpc_params, events), "",
     "\"every_crossing\" | \"once_per_cycle\": which crossings of Eqs. 5-6, 8-9 count",
     UHPC_CFG_SIZE(uhpc_params, events)},
    D("rearm", 0, 1, 1, rearm, "", "once_per_cycle: re-arm below this x the fatigue level"),
};

/* A string key's allowed values, in the order of their enum ids (laws/bond_state.h). */
static int choice(const char *file, const char *key, const char *val, const char *const *names,
                  int n, int *id)
{
    char list[256] = "";
    for (int k = 0; k < n; k++) {
        if (!strcmp(val, names[k])) {
            *id = k;
            return 0;
        }
        snprintf(list + strlen(list), sizeof list - strlen(list), "%s\"%s\"", k ? ", " : "",
                 names[k]);
    }
    return uhpc_error_set(UHPC_EKEY, "%s: key \"%s\" = \"%s\": expected one of %s", file, key, val,
                          list);
}

/* Named sets of readings (docs/model.md, "Readings"; docs/validation.md, "Readings study").
 * "printed": Table 4 and Eqs. 4, 7, 10 as printed and read most directly (the defaults).
 * "rybczynski2021": the reading that reproduced most of Tables 3 and 5 in the study: forces
 * kept through a diameter reduction, and Table 4's three stresses times 0.01168, the factor that
 * gave the table4 preset's UHPC Table 2's strength (190.5 MPa against 193.3 MPa). */
static const struct {
    const char *name, *softening, *shrink, *damage_base;
    double stress_scale;
} model_presets[] = {
    {"printed", "cap", "keep_stress", "current", 1.0},
    {"rybczynski2021", "cap", "keep_force", "current", 0.01168},
};

static int apply_model_name(uhpc_params *p, const json_t *o, const char *file)
{
    const json_t *nm = json_object_get(o, "name");
    if (!json_is_string(nm))
        return 0; /* absent; a wrong type is reported by the field table */
    const char *v = json_string_value(nm);
    char list[256] = "";
    for (size_t k = 0; k < sizeof model_presets / sizeof model_presets[0]; k++) {
        if (!strcmp(v, model_presets[k].name)) {
            snprintf(p->softening, sizeof p->softening, "%s", model_presets[k].softening);
            snprintf(p->shrink, sizeof p->shrink, "%s", model_presets[k].shrink);
            snprintf(p->damage_base, sizeof p->damage_base, "%s", model_presets[k].damage_base);
            p->stress_scale = model_presets[k].stress_scale;
            p->yield_scale = 1.0;
            return 0;
        }
        snprintf(list + strlen(list), sizeof list - strlen(list), "%s\"%s\"", k ? ", " : "",
                 model_presets[k].name);
    }
    return uhpc_error_set(UHPC_EKEY, "%s: key \"model.name\" = \"%s\": expected one of %s", file, v,
                          list);
}

static const char *const softening_names[] = {"cap", "persistent", "plastic_strain"};
static const char *const shrink_names[] = {"keep_stress", "keep_force", "keep_moment"};
static const char *const damage_base_names[] = {"current", "initial"};
static const char *const events_names[] = {"every_crossing", "once_per_cycle"};
static const uhpc_cfg_field static_fields[] = {
    D("platen_speed", 1e-6, 1e3, 0, st_speed, "m/s", "top platen speed"),
    D("stop_fraction", 0, 1, 1, st_stop_fraction, "", "stop below this fraction of the peak"),
    D("max_strain", 0, 1, 1, st_max_strain, "", "strain limit"),
    D("min_strain", 0, 1, 0, st_min_strain, "", "no post-peak stop below this strain"),
    D("max_steps", 0, 1e12, 0, st_max_steps, "", "step limit (0 = none)"),
};
static const uhpc_cfg_field fatigue_fields[] = {
    D("s_upper", 0, 1.5, 1, s_upper, "", "upper load / reference strength"),
    D("s_lower", 0, 1.5, 0, s_lower, "", "lower load / reference strength"),
    D("reference_strength_pa", 0, 1e12, 1, ref_strength, "Pa", "static strength"),
    {"reference_results", UHPC_CFG_STRING, 0, 0, 0, 0, offsetof(uhpc_params, ref_results), "",
     "static results.h5", UHPC_CFG_SIZE(uhpc_params, ref_results)},
    {"reference_strength", UHPC_CFG_STRING, 0, 0, 0, 0, offsetof(uhpc_params, ref_mode), "",
     "\"given\" | \"static\": static test of the same specimen first",
     UHPC_CFG_SIZE(uhpc_params, ref_mode)},
    D("cycle_period_s", 0, 1e3, 1, cycle_period, "s", "simulated cycle duration"),
    {"control", UHPC_CFG_STRING, 0, 0, 0, 0, offsetof(uhpc_params, control), "",
     "\"servo\" | \"reversal\": platen control", UHPC_CFG_SIZE(uhpc_params, control)},
    I("max_cycles", 1, 1e9, max_cycles, "cycle limit (runout)"),
    D("controller_tau", 0, 1, 1, ctrl_tau, "", "controller time constant / period"),
    D("stiffness_estimate_pa", 0, 1e13, 0, stiffness_est, "Pa", "specimen modulus estimate"),
    D("platen_speed_max", 0, 1e4, 1, v_max, "m/s", "platen speed limit"),
    D("fail_force_fraction", 0, 1, 1, fail_force_fraction, "", "peak force criterion"),
    D("fail_strain_factor", 1, 1e6, 1, fail_strain_factor, "", "strain runaway criterion"),
    D("fail_strain", 0, 1, 1, fail_strain, "", "absolute strain limit"),
};
static const uhpc_cfg_field output_fields[] = {
    I("output_every", 0, 1e9, output_every, "steps per timeseries row"),
    {"snapshot_cycles", UHPC_CFG_ARRAY, 0, 0, 0, 0, 0, "", "cycles to snapshot"},
    B("snapshot_fractions", snap_fractions, "N = 1 and N/N_f = 0.3, 0.6, 0.9"),
    B("peak_snapshots", peak_snapshots, "static: snapshot at the running peak"),
    I("max_rolling_snapshots", 4, 100000, max_rolling, "rolling snapshots kept"),
    I("checkpoint_every", 0, 1e9, checkpoint_every, "cycles (fatigue) or rows (static)"),
    D("checkpoint_minutes", 0, 1e6, 0, checkpoint_minutes, "min", "wall-clock interval"),
    B("keep_checkpoint", keep_checkpoint, "keep the checkpoint after success"),
    B("record_wall_time", record_wall_time, "summary wall_seconds measured (false: NaN)"),
    {"checkpoint_path", UHPC_CFG_STRING, 0, 0, 0, 0, offsetof(uhpc_params, checkpoint_path), "",
     "checkpoint file", UHPC_CFG_SIZE(uhpc_params, checkpoint_path)},
};
#undef D
#undef I
#undef B

/* material override mirrors */
typedef struct {
    double E, nu, density, kn, ks, mu_sl;
} pmat_m;
typedef struct {
    char law[UHPC_CFG_SIZE(uhpc_bond_material, law)];
    double E_b, nu_b, sigma_max, tau_max, sigma_yield, alpha, ratio_sigma_fat, ratio_tau_fat,
        delta_n, delta_s, ratio_sigma_cfat, delta_c;
} bmat_m;

#define PD(k)                                                                                      \
    {                                                                                              \
#k, UHPC_CFG_DOUBLE, 0, -INFINITY, INFINITY, 0, offsetof(pmat_m, k), "", ""                \
    }
static const uhpc_cfg_field pmat_fields[] = {PD(E), PD(nu), PD(density), PD(kn), PD(ks), PD(mu_sl)};
#undef PD
#define BD(k)                                                                                      \
    {                                                                                              \
#k, UHPC_CFG_DOUBLE, 0, -INFINITY, INFINITY, 0, offsetof(bmat_m, k), "", ""                \
    }
static const uhpc_cfg_field bmat_fields[] = {
    {"law", UHPC_CFG_STRING, 0, 0, 0, 0, offsetof(bmat_m, law), "", "bond law name",
     UHPC_CFG_SIZE(bmat_m, law)},
    BD(E_b),
    BD(nu_b),
    BD(sigma_max),
    BD(tau_max),
    BD(sigma_yield),
    BD(alpha),
    BD(ratio_sigma_fat),
    BD(ratio_tau_fat),
    BD(delta_n),
    BD(delta_s),
    /* compression fatigue (law rheological_compression, not in the paper; dimensionless: the
     * unit slot names the law so that a range error says which law the key belongs to). The
     * law's own check repeats the ranges for scenes read from HDF5. */
    {"ratio_sigma_cfat", UHPC_CFG_DOUBLE, 0, 0, 100, 1, offsetof(bmat_m, ratio_sigma_cfat),
     "(bond law rheological_compression)", "compressive fatigue level / sigma_max"},
    {"delta_c", UHPC_CFG_DOUBLE, 0, 0, INFINITY, 1, offsetof(bmat_m, delta_c),
     "(bond law rheological_compression)", "compressive damaging factor (form of Eq. 7)"}};
#undef BD

const uhpc_cfg_table *uhpc_params_cfg_tables(size_t *n)
{
    static const uhpc_cfg_table t[] = {
        {"params", root_fields, sizeof root_fields / sizeof root_fields[0], sizeof(uhpc_params)},
        {"params.static", static_fields, sizeof static_fields / sizeof static_fields[0],
         sizeof(uhpc_params)},
        {"params.fatigue", fatigue_fields, sizeof fatigue_fields / sizeof fatigue_fields[0],
         sizeof(uhpc_params)},
        {"params.model", model_fields, sizeof model_fields / sizeof model_fields[0],
         sizeof(uhpc_params)},
        {"params.output", output_fields, sizeof output_fields / sizeof output_fields[0],
         sizeof(uhpc_params)},
        {"params.particle", pmat_fields, sizeof pmat_fields / sizeof pmat_fields[0],
         sizeof(pmat_m)},
        {"params.bond", bmat_fields, sizeof bmat_fields / sizeof bmat_fields[0], sizeof(bmat_m)},
    };
    *n = sizeof t / sizeof t[0];
    return t;
}
#define NF(t) (sizeof t / sizeof t[0])

static int particle_check(const uhpc_particle_material *m, const char *file, const char *where)
{
    const char *key = NULL, *why = NULL;
    double v = 0;
    if (!(m->E > 0) || isinf(m->E))
        key = "E", v = m->E, why = "must be a finite Young's modulus > 0";
    else if (!(m->nu > -1 && m->nu < 0.5))
        key = "nu", v = m->nu, why = "must be in (-1, 0.5)";
    else if (!(m->density > 0) || isinf(m->density))
        key = "density", v = m->density, why = "must be finite and > 0";
    else if (!(m->kn >= 0) || isinf(m->kn))
        key = "kn", v = m->kn, why = "must be a finite stiffness >= 0 (negative stiffness)";
    else if (!(m->ks >= 0) || isinf(m->ks))
        key = "ks", v = m->ks, why = "must be a finite stiffness >= 0 (negative stiffness)";
    else if (!(m->mu_sl >= 0) || isinf(m->mu_sl))
        key = "mu_sl", v = m->mu_sl, why = "must be finite and >= 0";
    if (key)
        return uhpc_error_set(UHPC_ERANGE, "%s: particle material: key \"%s.%s\" = %g %s", file,
                              where, key, v, why);
    return 0;
}

int uhpc_materials_check(const uhpc_scene *sc, const char *file)
{
    char where[64];
    for (int k = 0; k < UHPC_NPHASES; k++) {
        snprintf(where, sizeof where, "particle.%s", uhpc_phase_names[k]);
        if (particle_check(&sc->pmat[k], file, where))
            return -1;
    }
    for (int k = 0; k < UHPC_NBONDTYPES; k++) {
        snprintf(where, sizeof where, "bond.%s", uhpc_bond_type_names[k]);
        if (uhpc_bond_material_check(&sc->bmat[k], file, where))
            return -1;
    }
    /* per-bond damaging factors of the rheological law (Eqs. 7, 10) */
    for (size_t b = 0; b < sc->nb; b++) {
        const uhpc_bond_law_info *law = uhpc_bond_law_find(sc->bmat[sc->btype[b]].law);
        if (law->id != UHPC_BOND_LAW_RHEOLOGICAL &&
            law->id != UHPC_BOND_LAW_RHEOLOGICAL_COMPRESSION)
            continue;
        if (!(sc->delta_n[b] > 0) || isinf(sc->delta_n[b]) || !(sc->delta_s[b] > 0) ||
            isinf(sc->delta_s[b]))
            return uhpc_error_set(UHPC_ERANGE,
                                  "%s: bond law \"%s\": bond %zu (%s) has delta_n = %g, "
                                  "delta_s = %g; damaging factors must be finite and > 0 "
                                  "(Eqs. 7, 10)",
                                  file, law->name, b, uhpc_bond_type_names[sc->btype[b]],
                                  sc->delta_n[b], sc->delta_s[b]);
    }
    return 0;
}

int uhpc_params_apply(uhpc_params *p, uhpc_scene *sc, const json_t *root, const char *file,
                      const char *scene_path)
{
    (void)scene_path;
    if (uhpc_cfg_apply(root, file, "", root_fields, NF(root_fields), p))
        return -1;
    /* a subnormal step would never reach the end of a run */
    if (p->dt != 0 && p->dt < 1e-15)
        return uhpc_error_set(UHPC_ERANGE,
                              "%s: key \"dt\" = %g is out of range: expected 0 (estimate) or "
                              "1e-15 .. 1 s",
                              file, p->dt);
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    const char *force = getenv("UHPC_FORCE_THREADS");
    if (cores >= 1 && p->threads > cores && !(force && !strcmp(force, "1")))
        return uhpc_error_set(UHPC_ERANGE,
                              "%s: key \"threads\" = %d is more than the machine's %ld cores "
                              "(set UHPC_FORCE_THREADS=1 to go beyond)",
                              file, p->threads, cores);
    static const char *const outputs[] = {"double", "float"}, *const forces[] = {"gather",
                                                                                 "atomic"};
    int id;
    if (choice(file, "gpu_outputs", p->gpu_outputs, outputs, 2, &id))
        return -1;
    /* gpu_forces "" is resolved where the run starts (run.c), so that a later "deterministic"
     * (from --set) still decides; only explicit choices can contradict it */
    if (p->deterministic == 1 &&
        (!strcmp(p->gpu_forces, "atomic") || strcmp(p->gpu_outputs, "double")))
        return uhpc_error_set(UHPC_EKEY,
                              "%s: key \"deterministic\" = true needs gpu_forces \"gather\" and "
                              "gpu_outputs \"double\" (got \"%s\" and \"%s\")",
                              file, p->gpu_forces[0] ? p->gpu_forces : "gather", p->gpu_outputs);
    if (p->gpu_forces[0] && choice(file, "gpu_forces", p->gpu_forces, forces, 2, &id))
        return -1;
    const json_t *o;
    if (uhpc_cfg_object(root, file, "", "model", 0, &o))
        return -1;
    if (o && (apply_model_name(p, o, file) ||
              uhpc_cfg_apply(o, file, "model", model_fields, NF(model_fields), p)))
        return -1;
    if (choice(file, "model.softening", p->softening, softening_names, 3, &p->softening_id) ||
        choice(file, "model.shrink", p->shrink, shrink_names, 3, &p->shrink_id) ||
        choice(file, "model.damage_base", p->damage_base, damage_base_names, 2,
               &p->damage_base_id) ||
        choice(file, "model.events", p->events, events_names, 2, &p->events_id))
        return -1;
    if (uhpc_cfg_object(root, file, "", "static", 0, &o))
        return -1;
    if (o) {
        if (uhpc_cfg_apply(o, file, "static", static_fields, NF(static_fields), p))
            return -1;
    }
    if (uhpc_cfg_object(root, file, "", "fatigue", 0, &o))
        return -1;
    if (o) {
        if (uhpc_cfg_apply(o, file, "fatigue", fatigue_fields, NF(fatigue_fields), p))
            return -1;
        static const char *const ref_modes[] = {"given", "static"};
        int ref_id;
        if (choice(file, "fatigue.reference_strength", p->ref_mode, ref_modes, 2, &ref_id))
            return -1;
        static const char *const controls[] = {"servo", "reversal"};
        int control_id;
        if (choice(file, "fatigue.control", p->control, controls, 2, &control_id))
            return -1;
        if (!strcmp(p->ref_mode, "static") && (p->ref_strength > 0 || p->ref_results[0]))
            return uhpc_error_set(UHPC_EKEY,
                                  "%s: key \"fatigue.reference_strength\" = \"static\" takes "
                                  "the strength from the run's own static test; remove "
                                  "fatigue.reference_strength_pa / reference_results",
                                  file);
        if (p->s_lower >= p->s_upper)
            return uhpc_error_set(UHPC_ERANGE,
                                  "%s: key \"fatigue.s_lower\" = %g must be below fatigue.s_upper "
                                  "= %g",
                                  file, p->s_lower, p->s_upper);
    }
    if (uhpc_cfg_object(root, file, "", "output", 0, &o))
        return -1;
    if (o) {
        if (uhpc_cfg_apply(o, file, "output", output_fields, NF(output_fields), p))
            return -1;
        json_t *a = json_object_get(o, "snapshot_cycles");
        if (a) {
            size_t i;
            json_t *v;
            if (json_array_size(a) > UHPC_MAX_SNAP_REQ)
                return uhpc_error_set(UHPC_ERANGE,
                                      "%s: key \"output.snapshot_cycles\" has more than %d entries",
                                      file, UHPC_MAX_SNAP_REQ);
            json_array_foreach(a, i, v)
            {
                if (!json_is_integer(v) || json_integer_value(v) < 1)
                    return uhpc_error_set(UHPC_EKEY,
                                          "%s: key \"output.snapshot_cycles[%zu]\" must be an "
                                          "integer cycle >= 1",
                                          file, i);
                p->snap_cycles[i] = (int)json_integer_value(v);
            }
            p->n_snap_cycles = (int)json_array_size(a);
        }
    }
    /* material overrides */
    if (uhpc_cfg_object(root, file, "", "particle", 0, &o))
        return -1;
    if (o) {
        const char *key;
        json_t *val;
        json_object_foreach((json_t *)o, key, val)
        {
            int k = -1;
            for (int q = 0; q < UHPC_NPHASES; q++)
                if (!strcmp(key, uhpc_phase_names[q]))
                    k = q;
            if (k < 0)
                return uhpc_error_set(UHPC_EKEY,
                                      "%s: unknown key \"particle.%s\" (allowed here: binder, "
                                      "aggregate)",
                                      file, key);
            char where[64];
            snprintf(where, sizeof where, "particle.%s", key);
            uhpc_particle_material *m = &sc->pmat[k];
            pmat_m mm = {m->E, m->nu, m->density, m->kn, m->ks, m->mu_sl};
            if (uhpc_cfg_apply(val, file, where, pmat_fields, NF(pmat_fields), &mm))
                return -1;
            *m = (uhpc_particle_material){mm.E, mm.nu, mm.density, mm.kn, mm.ks, mm.mu_sl};
            if (particle_check(m, file, where))
                return -1;
        }
    }
    if (uhpc_cfg_object(root, file, "", "bond", 0, &o))
        return -1;
    if (o) {
        const char *key;
        json_t *val;
        json_object_foreach((json_t *)o, key, val)
        {
            int k = -1;
            for (int q = 0; q < UHPC_NBONDTYPES; q++)
                if (!strcmp(key, uhpc_bond_type_names[q]))
                    k = q;
            if (k < 0)
                return uhpc_error_set(UHPC_EKEY,
                                      "%s: unknown key \"bond.%s\" (allowed here: binder, itz, "
                                      "aggregate)",
                                      file, key);
            char where[64];
            snprintf(where, sizeof where, "bond.%s", key);
            uhpc_bond_material *m = &sc->bmat[k];
            bmat_m mm;
            snprintf(mm.law, sizeof mm.law, "%s", m->law);
            mm.E_b = m->E_b, mm.nu_b = m->nu_b, mm.sigma_max = m->sigma_max;
            mm.tau_max = m->tau_max, mm.sigma_yield = m->sigma_yield, mm.alpha = m->alpha;
            mm.ratio_sigma_fat = m->ratio_sigma_fat, mm.ratio_tau_fat = m->ratio_tau_fat;
            mm.delta_n = m->delta_n, mm.delta_s = m->delta_s;
            mm.ratio_sigma_cfat = m->ratio_sigma_cfat, mm.delta_c = m->delta_c;
            if (uhpc_cfg_apply(val, file, where, bmat_fields, NF(bmat_fields), &mm))
                return -1;
            if (strlen(mm.law) >= sizeof m->law)
                return uhpc_error_set(UHPC_ERANGE, "%s: key \"%s.law\" is too long", file, where);
            memcpy(m->law, mm.law, strlen(mm.law) + 1);
            m->E_b = mm.E_b, m->nu_b = mm.nu_b, m->sigma_max = mm.sigma_max;
            m->tau_max = mm.tau_max, m->sigma_yield = mm.sigma_yield, m->alpha = mm.alpha;
            m->ratio_sigma_fat = mm.ratio_sigma_fat, m->ratio_tau_fat = mm.ratio_tau_fat;
            m->ratio_sigma_cfat = mm.ratio_sigma_cfat, m->delta_c = mm.delta_c;
            if (uhpc_bond_material_check(m, file, where))
                return -1;
            /* an explicit delta overrides the per-bond factors of this type */
            if (json_object_get(val, "delta_n") || json_object_get(val, "delta_s")) {
                for (size_t b = 0; b < sc->nb; b++) {
                    if (sc->btype[b] != k)
                        continue;
                    if (json_object_get(val, "delta_n"))
                        sc->delta_n[b] = mm.delta_n;
                    if (json_object_get(val, "delta_s"))
                        sc->delta_s[b] = mm.delta_s;
                }
            }
            m->delta_n = mm.delta_n, m->delta_s = mm.delta_s;
            if (uhpc_bond_material_check(m, file, where))
                return -1;
        }
    }
    return uhpc_materials_check(sc, file);
}

/* model.stress_scale / yield_scale act on the materials once, after the file and every --set
 * override, so that a reading of Table 4's units applies to whatever strengths the run uses */
void uhpc_params_scale_materials(const uhpc_params *p, uhpc_scene *sc)
{
    for (int k = 0; k < UHPC_NBONDTYPES; k++) {
        sc->bmat[k].sigma_max *= p->stress_scale;
        sc->bmat[k].tau_max *= p->stress_scale;
        sc->bmat[k].sigma_yield *= p->stress_scale * p->yield_scale;
    }
}

int uhpc_params_load(uhpc_params *p, uhpc_scene *sc, const char *path, const char *scene_path)
{
    if (uhpc_materials_check(sc, scene_path))
        return -1;
    if (!path)
        return 0;
    json_t *root;
    if (uhpc_cfg_load(path, &root))
        return -1;
    int rc = uhpc_params_apply(p, sc, root, path, scene_path);
    json_decref(root);
    return rc;
}

json_t *uhpc_params_sets(const char *const *sets, int nsets)
{
    json_t *ov = json_object();
    if (!ov) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory");
        return NULL;
    }
    for (int i = 0; i < nsets; i++)
        if (uhpc_cfg_set_assignment(ov, sets[i], "--set")) {
            json_decref(ov);
            return NULL;
        }
    return ov;
}

json_t *uhpc_params_compose(const char *params_path, const char *const *sets, int nsets)
{
    json_t *root = NULL, *ov = NULL;
    if (params_path) {
        if (uhpc_cfg_load(params_path, &root))
            return NULL;
    } else if (!(root = json_object())) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory");
        return NULL;
    }
    if (!(ov = uhpc_params_sets(sets, nsets)) || uhpc_cfg_merge(root, ov)) {
        json_decref(root);
        root = NULL;
    }
    if (ov)
        json_decref(ov);
    return root;
}

int uhpc_params_check(const char *scene_path, const json_t *params, const char *label, int protocol)
{
    uhpc_scene sc;
    memset(&sc, 0, sizeof sc);
    uhpc_params p;
    uhpc_params_defaults(&p, protocol);
    int rc = -1;
    if (uhpc_scene_read(&sc, scene_path) || uhpc_materials_check(&sc, scene_path) ||
        uhpc_params_apply(&p, &sc, params, label, scene_path))
        goto done;
    rc = 0;
done:
    uhpc_scene_free(&sc);
    return rc;
}

json_t *uhpc_params_to_json(const uhpc_params *p)
{
    json_t *o = uhpc_cfg_dump(root_fields, NF(root_fields), p);
    json_t *out = uhpc_cfg_dump(output_fields, NF(output_fields), p);
    json_t *snap = json_array();
    for (int i = 0; i < p->n_snap_cycles; i++)
        json_array_append_new(snap, json_integer(p->snap_cycles[i]));
    json_object_set_new(out, "snapshot_cycles", snap);
    json_object_set_new(o, "static", uhpc_cfg_dump(static_fields, NF(static_fields), p));
    json_object_set_new(o, "fatigue", uhpc_cfg_dump(fatigue_fields, NF(fatigue_fields), p));
    json_object_set_new(o, "output", out);
    return o;
}

json_t *uhpc_materials_to_json(const uhpc_scene *sc)
{
    json_t *o = json_object(), *pm = json_object(), *bm = json_object();
    json_object_set_new(o, "particle", pm);
    json_object_set_new(o, "bond", bm);
    for (int k = 0; k < UHPC_NPHASES; k++) {
        const uhpc_particle_material *m = &sc->pmat[k];
        pmat_m mm = {m->E, m->nu, m->density, m->kn, m->ks, m->mu_sl};
        json_object_set_new(pm, uhpc_phase_names[k],
                            uhpc_cfg_dump(pmat_fields, NF(pmat_fields), &mm));
    }
    for (int k = 0; k < UHPC_NBONDTYPES; k++) {
        const uhpc_bond_material *m = &sc->bmat[k];
        bmat_m mm;
        snprintf(mm.law, sizeof mm.law, "%s", m->law);
        mm.E_b = m->E_b, mm.nu_b = m->nu_b, mm.sigma_max = m->sigma_max;
        mm.tau_max = m->tau_max, mm.sigma_yield = m->sigma_yield, mm.alpha = m->alpha;
        mm.ratio_sigma_fat = m->ratio_sigma_fat, mm.ratio_tau_fat = m->ratio_tau_fat;
        mm.delta_n = m->delta_n, mm.delta_s = m->delta_s;
        mm.ratio_sigma_cfat = m->ratio_sigma_cfat, mm.delta_c = m->delta_c;
        json_t *b = uhpc_cfg_dump(bmat_fields, NF(bmat_fields), &mm);
        /* the per-bond factors in use (the material's delta_n/delta_s are its defaults) */
        size_t n = 0;
        double sn = 0, ss = 0, lo_n = INFINITY, hi_n = -INFINITY, lo_s = INFINITY, hi_s = -INFINITY;
        for (size_t i = 0; i < sc->nb; i++) {
            if (sc->btype[i] != k)
                continue;
            n++;
            sn += sc->delta_n[i], ss += sc->delta_s[i];
            lo_n = fmin(lo_n, sc->delta_n[i]), hi_n = fmax(hi_n, sc->delta_n[i]);
            lo_s = fmin(lo_s, sc->delta_s[i]), hi_s = fmax(hi_s, sc->delta_s[i]);
        }
        json_t *d = json_object();
        json_object_set_new(d, "n_bonds", json_integer((json_int_t)n));
        if (n) {
            json_object_set_new(d, "delta_n_mean", json_real(sn / (double)n));
            json_object_set_new(d, "delta_n_min", json_real(lo_n));
            json_object_set_new(d, "delta_n_max", json_real(hi_n));
            json_object_set_new(d, "delta_s_mean", json_real(ss / (double)n));
            json_object_set_new(d, "delta_s_min", json_real(lo_s));
            json_object_set_new(d, "delta_s_max", json_real(hi_s));
        }
        json_object_set_new(b, "per_bond_delta", d);
        json_object_set_new(bm, uhpc_bond_type_names[k], b);
    }
    return o;
}
