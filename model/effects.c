/* The effect catalogue of uhpc loop: physical changes of the bonded-particle model, each with one
 * parameter, tied to the covariate or residual pattern that would reveal it. An effect acts
 * through the solver's own inputs (bond materials of the rheological law and per-bond
 * diameters), so a response built with it is made of real runs of the changed model. The
 * per-specimen intensity z combines the effect parameter with the specimen's covariate; the
 * response is tabulated over z.
 *
 *  porosity_weakening  z = beta * pore_fraction: binder and ITZ bond strengths (sigma_max,
 *                      tau_max, sigma_yield) times (1 - z) and bond cross-sections times (1 - z)
 *                      (diameter times sqrt(1 - z)): pores remove load-bearing material and
 *                      concentrate stress (the paper's specimens had one porosity, Table 1).
 *  weak_itz            z = beta for UHPC (beta = 1 - ITZ strength / binder strength), 0 for
 *                      binder: an ITZ weaker than the binder, which Section 5.4 assumed equal
 *                      ("a potentially weaker ITZ was not observed in SEM investigations").
 *  frequency_threshold z = beta * log10(f / f_ref): the fatigue levels sigma_ten,fatigue /
 *                      sigma_ten,yield and tau_s,fatigue / tau_max (Eqs. 5, 8) times (1 + z):
 *                      a rate-dependent fatigue threshold (the paper tested at 1 Hz only).
 *  thermal_threshold   z = -beta * (T - T_ref) / 10 K: the same threshold lowered by self-heating
 *                      or test temperature.
 *  compression_fatigue z = beta for every specimen (beta = sigma_max / sigma_c,fatigue, the
 *                      compressive fatigue sensitivity): binder and ITZ bonds switch to the bond
 *                      law rheological_compression (solver/laws/bond_rheological_compression.h,
 *                      NOT in the paper, whose Figure 7a has no damage in compression) with
 *                      ratio_sigma_cfat = 1 / z and delta_c = UHPC_EFFECT_CFAT_DELTA_C. The
 *                      parameter is the level, not the damage per event, because the level
 *                      decides which load levels cause damage at all: a level between the bond
 *                      stresses at a lower and a higher S_max shortens the life at the higher
 *                      one only, which is the pattern it is tied to (residuals that follow
 *                      s_max, s_min or the fitted life: an S-N curve too flat). z = 0 is the
 *                      declared model (level at infinity). */
#include "uhpc/core.h"
#include "uhpc/model.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

const uhpc_effect_def uhpc_effects[UHPC_NEFFECTS] = {
    {"none", "", "", "the declared model", {0}, 1, 1},
    {"porosity_weakening",
     "pore_fraction",
     "beta_porosity",
     "binder and ITZ bond strength and cross-section reduced by beta * pore_fraction",
     {0, 0.1, 0.2, 0.3, 0.45},
     5,
     1},
    {"weak_itz",
     "material",
     "itz_weakening",
     "ITZ bond strengths (sigma_max, tau_max, sigma_yield) = (1 - beta) x binder (UHPC only)",
     {0, 0.2, 0.4, 0.6},
     4,
     1},
    {"frequency_threshold",
     "frequency_hz",
     "beta_frequency",
     "fatigue thresholds (Eqs. 5, 8) x (1 + beta log10(f / f_ref))",
     {-0.2, -0.1, 0, 0.1, 0.2},
     5,
     1},
    {"thermal_threshold",
     "temperature_c",
     "beta_temperature",
     "fatigue thresholds (Eqs. 5, 8) x (1 - beta (T - T_ref) / 10 K) (self-heating)",
     {-0.2, -0.1, 0, 0.1, 0.2},
     5,
     1},
    {"compression_fatigue", "s_max", "beta_compression",
     "binder and ITZ bonds on the law rheological_compression (not in the paper, Figure 7a): a "
     "compressive unloading through sigma_max / beta shrinks the diameter by 1 - 10^-delta_c",
     UHPC_EFFECT_CFAT_LEVELS, UHPC_EFFECT_CFAT_NLEVELS, 1},
};

/* covariates that reveal an effect besides its own (aggregate content points at the ITZ) */
int uhpc_effect_tied(int e, const char *covariate)
{
    if (e <= 0 || e >= UHPC_NEFFECTS)
        return 0;
    if (!strcmp(uhpc_effects[e].covariate, covariate))
        return 1;
    if (e == UHPC_EFFECT_WEAK_ITZ && !strcmp(covariate, "aggregate_fraction"))
        return 1;
    /* an S-N curve of the wrong slope shows as residuals that follow the load levels or the
     * fitted life itself */
    if (e == UHPC_EFFECT_COMPRESSION &&
        (!strcmp(covariate, "s_min") || !strcmp(covariate, "fitted")))
        return 1;
    return 0;
}

int uhpc_effect_apply(uhpc_scene *s, int e, double z)
{
    if (e == UHPC_EFFECT_NONE || z == 0)
        return 0;
    const int BI[2] = {UHPC_BOND_BINDER, UHPC_BOND_ITZ};
    switch (e) {
    case UHPC_EFFECT_POROSITY: {
        if (!(z >= 0 && z < 0.9))
            return uhpc_error_set(UHPC_ERANGE, "porosity_weakening: intensity %g outside [0, 0.9)",
                                  z);
        for (int q = 0; q < 2; q++) {
            uhpc_bond_material *m = &s->bmat[BI[q]];
            m->sigma_max *= 1 - z;
            m->tau_max *= 1 - z;
            m->sigma_yield *= 1 - z;
        }
        double f = sqrt(1 - z);
        for (size_t b = 0; b < s->nb; b++)
            if (s->btype[b] != UHPC_BOND_AGGREGATE)
                s->d_init[b] *= f;
        return 0;
    }
    case UHPC_EFFECT_WEAK_ITZ: {
        if (!(z >= 0 && z < 1))
            return uhpc_error_set(UHPC_ERANGE, "weak_itz: intensity %g outside [0, 1)", z);
        uhpc_bond_material *m = &s->bmat[UHPC_BOND_ITZ];
        m->sigma_max *= 1 - z;
        m->tau_max *= 1 - z;
        m->sigma_yield *= 1 - z;
        return 0;
    }
    case UHPC_EFFECT_FREQUENCY:
    case UHPC_EFFECT_THERMAL: {
        for (int q = 0; q < 2; q++) {
            uhpc_bond_material *m = &s->bmat[BI[q]];
            m->ratio_sigma_fat = fmin(1.0, fmax(0.05, m->ratio_sigma_fat * (1 + z)));
            m->ratio_tau_fat = fmin(1.0, fmax(0.05, m->ratio_tau_fat * (1 + z)));
        }
        return 0;
    }
    case UHPC_EFFECT_COMPRESSION: {
        if (!(z > 0 && z <= 10))
            return uhpc_error_set(UHPC_ERANGE,
                                  "compression_fatigue: intensity %g outside (0, 10] (beta = "
                                  "sigma_max / sigma_c,fatigue)",
                                  z);
        for (int q = 0; q < 2; q++) {
            uhpc_bond_material *m = &s->bmat[BI[q]];
            snprintf(m->law, sizeof m->law, "rheological_compression");
            m->ratio_sigma_cfat = 1.0 / z;
            m->delta_c = UHPC_EFFECT_CFAT_DELTA_C;
        }
        return 0;
    }
    default:
        return uhpc_error_set(UHPC_EINVAL, "effect %s is not available",
                              e > 0 && e < UHPC_NEFFECTS ? uhpc_effects[e].name : "?");
    }
}
