/* Synthetic S-N sets: 36 specimens (12 for n12, 50 for runouts), two materials, S_max 0.70 to
 * 0.90, S_min 0.05, declared part log10 N = 3.3 + 0.5 [uhpc] - 12 (S_max - 0.8)
 * + 2 (clinker_ratio - 0.15), Gaussian scatter in log10 N of sd 0.12 to 0.3, and one hidden
 * effect per set (none in the null sets), sized so that its standard deviation over the
 * specimens is about twice the scatter. Covariates that carry no effect in a set are still
 * present (the loop must not pick them). */
#include "blind_gen.h"

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>

const blind_set blind_sets[BLIND_NSETS] = {
    {"covariate", "pore_fraction", 1, "pore_fraction"},
    {"within_material", "age_days", 1, "age_days@material=uhpc"},
    {"interaction", "temperature_c", 1, "temperature_c;temperature_c:s_max"},
    {"threshold", "pore_fraction", 1, "hinge(pore_fraction,0.05)"},
    {"runouts", "frequency_hz", 1, "frequency_hz"},
    {"categorical", "curing_regime", 1, "curing_regime"},
    {"n12", "age_days", 1, "age_days"},
    {"distractor", "pore_fraction", 1, "pore_fraction"},
    {"two_effects", "pore_fraction,age_days", 0, "pore_fraction;age_days"},
    {"null", "", 0, ""},
    {"null_hard", "", 0, ""},
};

int blind_write(int k, unsigned long seed, const char *path)
{
    FILE *fp = fopen(path, "w");
    if (!fp)
        return -1;
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(r, seed * 131 + (unsigned long)k);
    int n = k == BLIND_N12 ? 12 : k == BLIND_RUNOUTS ? 50 : 36;
    double noise = k == BLIND_NULL_HARD || k == BLIND_RUNOUTS  ? 0.3
                   : k == BLIND_WITHIN || k == BLIND_THRESHOLD ? 0.2
                                                               : 0.12;
    static const double smax[5] = {0.70, 0.75, 0.80, 0.85, 0.90};
    static const char *const cure[3] = {"air", "steam", "water"};
    static const double freq[3] = {1, 5, 10};
    fprintf(fp, "specimen,material,clinker_ratio,s_max,s_min,cycles_to_failure,runout,"
                "pore_fraction,age_days,temperature_c,frequency_hz,density,curing_regime\n");
    for (int i = 0; i < n; i++) {
        int uhpc = i % 2;
        double s = smax[(i / 2) % 5];
        double x = gsl_ran_flat(r, 0.05, 0.25);
        double pore = gsl_ran_flat(r, 0.01, 0.09);
        double age = gsl_ran_flat(r, 28, 90);
        double temp = gsl_ran_flat(r, 18, 26);
        double f = freq[gsl_rng_uniform_int(r, 3)];
        /* density: in the distractor set it follows the pore fraction (r about -0.9) and does
         * nothing itself */
        double dens = k == BLIND_DISTRACTOR ? 2.45 - 4 * pore + gsl_ran_gaussian(r, 0.05)
                                            : 2.25 + gsl_ran_gaussian(r, 0.05);
        int cu = (int)gsl_rng_uniform_int(r, 3);
        double y = 3.3 + 0.5 * uhpc - 12 * (s - 0.8) + 2 * (x - 0.15);
        switch (k) {
        case BLIND_COVARIATE:
        case BLIND_DISTRACTOR:
            y += -12 * (pore - 0.05);
            break;
        case BLIND_WITHIN: /* ageing matters in UHPC only (slow hydration of the clinker) */
            y += uhpc ? 0.03 * (age - 59) : 0;
            break;
        case BLIND_INTERACTION: /* temperature shortens lives at high S_max only */
            y += -0.14 * (temp - 22) * (s - 0.7) / 0.1;
            break;
        case BLIND_THRESHOLD: /* porosity harmless below 5 %, then steeply damaging */
            y += -30 * fmax(0, pore - 0.05);
            break;
        case BLIND_RUNOUTS:
            y += 1.6 * log10(f / 3.0);
            break;
        case BLIND_CATEGORICAL:
            y += cu == 1 ? 0.35 : cu == 2 ? -0.35 : 0;
            break;
        case BLIND_N12:
            y += 0.02 * (age - 59);
            break;
        case BLIND_TWO:
            y += -10 * (pore - 0.05) + 0.012 * (age - 59);
            break;
        default:
            break;
        }
        y += gsl_ran_gaussian(r, noise);
        int ro = 0;
        /* run-outs: tests stopped at 10^4 cycles (about a third of this set) */
        if (k == BLIND_RUNOUTS && y > 4.0) {
            y = 4.0;
            ro = 1;
        }
        if (k == BLIND_NULL_HARD && y > 4.3) {
            y = 4.3;
            ro = 1;
        }
        fprintf(fp, "S%02d,%s,%.4f,%.2f,0.05,%.6g,%d,%.4f,%.1f,%.2f,%g,%.4f,%s\n", i + 1,
                uhpc ? "uhpc" : "binder", x, s, pow(10, y), ro, pore, age, temp, f, dens, cure[cu]);
    }
    gsl_rng_free(r);
    int bad = ferror(fp);
    bad |= fclose(fp);
    return bad ? -1 : n;
}
