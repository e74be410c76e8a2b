/* Deterministic synthetic S-N data sets with known (hidden) effects for the blind checks of the
 * statistical loop (tests/stats/test_sn_blind.c, docs/loop.md). */
#ifndef UHPC_BLIND_GEN_H
#define UHPC_BLIND_GEN_H

typedef struct {
    const char *name;
    const char *truth;  /* comma-separated columns that carry a hidden effect ("" = none) */
    int one_effect;     /* 1: one hidden effect (the 40 % cross-validated error cut applies) */
    const char *oracle; /* the hidden effect as terms of the candidate set, ';'-separated (the model
                         * a selection that knew the truth would fit; "" = none) */
} blind_set;

enum {
    BLIND_COVARIATE,
    BLIND_WITHIN,
    BLIND_INTERACTION,
    BLIND_THRESHOLD,
    BLIND_RUNOUTS,
    BLIND_CATEGORICAL,
    BLIND_N12,
    BLIND_DISTRACTOR,
    BLIND_TWO,
    BLIND_NULL,
    BLIND_NULL_HARD,
    BLIND_NSETS
};
extern const blind_set blind_sets[BLIND_NSETS];

/* Write set k (seed fixes the scatter) as a loop CSV: specimen, material, clinker_ratio, s_max,
 * s_min, cycles_to_failure, runout, pore_fraction, age_days, temperature_c, frequency_hz,
 * density (correlated with pore_fraction), curing_regime (air / steam / water). Returns the
 * number of rows, -1 on a write error. */
int blind_write(int k, unsigned long seed, const char *path);
#endif
