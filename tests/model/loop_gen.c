/* Test-data generator for the long loop test: measured-like specimens made by real uhpc runs
 * (uhpc_run through the model runner) on fresh small specimens (seeds not used by the loop's
 * response), optionally with one catalogue effect switched on, plus log-normal scatter.
 * usage: loop_gen OUT.csv PARAMS.json effect|none|compression N SEED0 BETA [S_MAX,... [SCATTER]]
 *  effect       porosity weakening at beta x pore fraction 0..0.15, S = 0.8 / 0.05
 *  compression  compression fatigue at beta for every specimen; specimen i at the i-th S_max of
 *               the list (cyclically), S_min 0.2 (the RWTH tests' ratio)
 *  none         the declared model (S as for effect, or the list when given)
 * SCATTER: sd of the added log-normal scatter in log10 cycles (default 0.05). */
#include "uhpc/core.h"
#include "uhpc/model.h"

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int main(int argc, char **argv)
{
    if (argc < 7 || argc > 9) {
        fprintf(stderr, "usage: loop_gen OUT.csv PARAMS.json effect|none|compression N SEED0 BETA "
                        "[S_MAX,... [SCATTER]]\n");
        return 2;
    }
    int with = !strcmp(argv[3], "effect"), comp = !strcmp(argv[3], "compression");
    int n = atoi(argv[4]);
    double slist[16] = {0.8}, smin = 0.05, sd = argc > 8 ? atof(argv[8]) : 0.05;
    int ns = 1;
    if (argc > 7) {
        ns = 0;
        for (char *q = argv[7]; *q && ns < 16;) {
            slist[ns++] = strtod(q, &q);
            q += *q == ',';
        }
        smin = 0.2;
    }
    unsigned long seed0 = strtoul(argv[5], NULL, 10);
    double beta = atof(argv[6]);
    char dir[512];
    snprintf(dir, sizeof dir, "%s.runs", argv[1]);
    uhpc_runner run;
    if (uhpc_runner_init(&run, dir, argv[2], 0))
        goto fail;
    uhpc_scene tmp;
    memset(&tmp, 0, sizeof tmp);
    uhpc_scene_default_materials(&tmp);
    uhpc_bond_material bm[3];
    memcpy(bm, tmp.bmat, sizeof bm);
    if (uhpc_runner_take_materials(&run, bm, argv[2]))
        goto fail;
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(r, seed0);
    FILE *f = fopen(argv[1], "w");
    fprintf(f, "specimen,material,clinker_ratio,s_max,s_min,cycles_to_failure,pore_fraction,"
               "age_days\n");
    uhpc_specimen_spec sp;
    uhpc_specimen_spec_default(&sp);
    for (int i = 0; i < n; i++) {
        uhpc_scene s;
        sp.seed = seed0 + (unsigned long)i;
        if (uhpc_specimen_make(&sp, &s))
            goto fail;
        memcpy(s.bmat, bm, sizeof bm);
        double phi = 0.15 * (i + 0.5) / n; /* evenly spread porosity 0..0.15 */
        uhpc_loop_runs_ctx c;
        memset(&c, 0, sizeof c);
        c.runner = &run;
        c.scenes[0][0] = &s;
        c.n[0] = 1;
        double lg;
        int ro;
        double smax = slist[i % ns];
        int eff = with ? UHPC_EFFECT_POROSITY : comp ? UHPC_EFFECT_COMPRESSION : 0;
        double z = with ? beta * phi : comp ? beta : 0;
        /* declared damage map: constant delta 2.25 (one clinker ratio) */
        if (uhpc_loop_life_runs(&c, 0, 2.25, smax, smin, eff, z, &lg, &ro))
            goto fail;
        double lg0 = lg;
        lg += gsl_ran_gaussian(r, sd);
        fprintf(f, "g%02d,binder,0.15,%g,%g,%.1f,%.4f,%d\n", i, smax, smin, pow(10, lg), phi,
                28 + (int)(60 * gsl_rng_uniform(r)));
        fprintf(stderr,
                "loop_gen: specimen %d (seed %lu) S %.3g/%.3g pore %.3f z %.3g -> %.1f cycles "
                "(run %.0f)%s\n",
                i, (unsigned long)sp.seed, smax, smin, phi, z, pow(10, lg), pow(10, lg0),
                ro ? " (runout)" : "");
        uhpc_scene_free(&s);
    }
    fclose(f);
    gsl_rng_free(r);
    uhpc_runner_free(&run);
    return 0;
fail:
    fprintf(stderr, "loop_gen: %s\n", uhpc_error_message());
    return 1;
}
