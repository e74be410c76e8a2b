/* The image-to-model chain. Each stage is run through the uhpc command
 * itself, as a child process: a stage's options, checks and error messages are exactly those
 * of the command a user would type, a crash in one stage cannot corrupt the chain, and every
 * stage folder holds a log with the command line that made it. */
#include "uhpc/config.h"
#include "uhpc/core.h"
#include "uhpc/pipeline.h"
#include "uhpc/report.h"
#include "uhpc/scene.h"

#include <dirent.h>
#include <libgen.h>
#include <sys/stat.h>
#include <unistd.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ---- a growable argv ---- */
typedef struct {
    char *v[256];
    int n;
} argv_t;

static void av_add(argv_t *a, const char *s)
{
    if (a->n < 254)
        a->v[a->n++] = strdup(s);
    a->v[a->n] = NULL;
}
static void av_addf(argv_t *a, const char *fmt, double x)
{
    char b[64];
    snprintf(b, sizeof b, fmt, x);
    av_add(a, b);
}
static void av_free(argv_t *a)
{
    for (int i = 0; i < a->n; i++)
        free(a->v[i]);
    a->n = 0;
}

/* ---- configuration ---- */
typedef struct {
    char format[UHPC_CFG_STRLEN];
    int version;
    char name[UHPC_CFG_STRLEN];
    char output[UHPC_CFG_STRLEN];
    char specimens[UHPC_CFG_STRLEN];
} top_cfg;

#define TF(f) offsetof(top_cfg, f)
#define TF_SZ(f) UHPC_CFG_SIZE(top_cfg, f)
static const uhpc_cfg_field top_fields[] = {
    {"format", UHPC_CFG_STRING, 0, 0, 0, 0, TF(format), "", "\"uhpc-pipeline\"", TF_SZ(format)},
    {"format_version", UHPC_CFG_INT, 0, 1, 1, 0, TF(version), "", "1"},
    {"name", UHPC_CFG_STRING, 0, 0, 0, 0, TF(name), "", "example name", TF_SZ(name)},
    {"output", UHPC_CFG_STRING, 0, 0, 0, 0, TF(output), "", "output directory", TF_SZ(output)},
    {"specimens", UHPC_CFG_STRING, 1, 0, 0, 0, TF(specimens), "",
     "CSV: specimen, material, image, cycles_to_failure[, runout]", TF_SZ(specimens)},
    {"stitch", UHPC_CFG_OBJECT, 0, 0, 0, 0, 0, "", "tile sets"},
    {"segment", UHPC_CFG_OBJECT, 0, 0, 0, 0, 0, "", "segmentation options"},
    {"correlation", UHPC_CFG_OBJECT, 0, 0, 0, 0, 0, "", "correlation report options"},
    {"damage_map", UHPC_CFG_OBJECT, 1, 0, 0, 0, 0, "", "clinker -> delta mapping"},
    {"pack", UHPC_CFG_OBJECT, 1, 0, 0, 0, 0, "", "specimen generation"},
    {"run", UHPC_CFG_OBJECT, 1, 0, 0, 0, 0, "", "simulation"},
    {"report", UHPC_CFG_OBJECT, 0, 0, 0, 0, 0, "", "report options"},
};
#undef TF
#undef TF_SZ

typedef struct {
    double sigma;
    char sigma_s[UHPC_CFG_STRLEN];
    char nlm[UHPC_CFG_STRLEN];
    char bandpass[UHPC_CFG_STRLEN];
    int clusters;
    int min_particle;
    double pixel_size_um;
    char device[UHPC_CFG_STRLEN];
} seg_cfg;
#define SF(f) offsetof(seg_cfg, f)
#define SF_SZ(f) UHPC_CFG_SIZE(seg_cfg, f)
static const uhpc_cfg_field seg_fields[] = {
    {"sigma", UHPC_CFG_DOUBLE, 0, 0, 1e6, 1, SF(sigma), "grey levels", "NLM noise sigma"},
    {"nlm", UHPC_CFG_STRING, 0, 0, 0, 0, SF(nlm), "", "fiji or ipol", SF_SZ(nlm)},
    {"bandpass", UHPC_CFG_STRING, 0, 0, 0, 0, SF(bandpass), "px", "SMALL:LARGE", SF_SZ(bandpass)},
    {"clusters", UHPC_CFG_INT, 0, 2, 16, 0, SF(clusters), "", "k-means clusters"},
    {"min_particle", UHPC_CFG_INT, 0, 1, 1e9, 0, SF(min_particle), "px", ""},
    {"pixel_size_um", UHPC_CFG_DOUBLE, 0, 0, 1e6, 1, SF(pixel_size_um), "um", ""},
    {"device", UHPC_CFG_STRING, 0, 0, 0, 0, SF(device), "", "cpu, gpu or auto", SF_SZ(device)},
};
#undef SF
#undef SF_SZ

typedef struct {
    char grid[UHPC_CFG_STRLEN];
    char order[UHPC_CFG_STRLEN];
    char start[UHPC_CFG_STRLEN];
    double overlap;
} stitch_cfg;
#define SCF(f) offsetof(stitch_cfg, f)
#define SCF_SZ(f) UHPC_CFG_SIZE(stitch_cfg, f)
static const uhpc_cfg_field stitch_fields[] = {
    {"grid", UHPC_CFG_STRING, 1, 0, 0, 0, SCF(grid), "", "ROWSxCOLS of every tile set",
     SCF_SZ(grid)},
    {"order", UHPC_CFG_STRING, 0, 0, 0, 0, SCF(order), "", "row, column, snake-row, ...",
     SCF_SZ(order)},
    {"start", UHPC_CFG_STRING, 0, 0, 0, 0, SCF(start), "", "corner of the first tile",
     SCF_SZ(start)},
    {"overlap", UHPC_CFG_DOUBLE, 0, 0, 1, 1, SCF(overlap), "", "overlap fraction (0.2)"},
};
#undef SCF
#undef SCF_SZ

static int is_dir(const char *p)
{
    struct stat st;
    return stat(p, &st) == 0 && S_ISDIR(st.st_mode);
}

static int cmp_str(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

/* the files of a tile directory, sorted, for the stage key (content hashes) */
static int list_files(const char *dir, char ***out, int *n)
{
    DIR *d = opendir(dir);
    if (!d)
        return uhpc_error_set(UHPC_ENOTFOUND, "%s: cannot open tile directory", dir);
    struct dirent *e;
    char **v = NULL;
    int k = 0, cap = 0;
    while ((e = readdir(d))) {
        if (e->d_name[0] == '.')
            continue;
        if (k == cap) {
            cap = cap ? 2 * cap : 64;
            v = realloc(v, cap * sizeof *v);
        }
        size_t len = strlen(dir) + strlen(e->d_name) + 2;
        v[k] = malloc(len);
        snprintf(v[k], len, "%s/%s", dir, e->d_name);
        if (is_dir(v[k]))
            free(v[k]);
        else
            k++;
    }
    closedir(d);
    if (k)
        qsort(v, k, sizeof *v, cmp_str);
    *out = v;
    *n = k;
    return 0;
}

typedef struct {
    char mapping[UHPC_CFG_STRLEN];
} dm_cfg;
static const uhpc_cfg_field dm_fields[] = {
    {"mapping", UHPC_CFG_STRING, 1, 0, 0, 0, offsetof(dm_cfg, mapping), "",
     "mapping JSON (docs/damage-map.md)", UHPC_CFG_SIZE(dm_cfg, mapping)},
};

typedef struct {
    char meshes[UHPC_CFG_STRLEN];
    char specimen[UHPC_CFG_STRLEN];
    double aggregate_fraction;
    double particle_diameter;
    char grading[UHPC_CFG_STRLEN];
    int seed;
    char preset[UHPC_CFG_STRLEN];
    double packing_density;
} pack_cfg;
#define PF(f) offsetof(pack_cfg, f)
#define PF_SZ(f) UHPC_CFG_SIZE(pack_cfg, f)
static const uhpc_cfg_field pack_fields[] = {
    {"meshes", UHPC_CFG_STRING, 1, 0, 0, 0, PF(meshes), "", "grain mesh file or directory",
     PF_SZ(meshes)},
    {"specimen", UHPC_CFG_STRING, 0, 0, 0, 0, PF(specimen), "mm", "cylinder:D,H or prism:X,Y,Z",
     PF_SZ(specimen)},
    {"aggregate_fraction", UHPC_CFG_DOUBLE, 0, 0, 0.74, 0, PF(aggregate_fraction), "", ""},
    {"particle_diameter", UHPC_CFG_DOUBLE, 0, 0, 1e3, 1, PF(particle_diameter), "mm", ""},
    {"grading", UHPC_CFG_STRING, 0, 0, 0, 0, PF(grading), "mm", "sieve range MIN-MAX",
     PF_SZ(grading)},
    {"seed", UHPC_CFG_INT, 0, 0, 2147483647, 0, PF(seed), "", ""},
    {"preset", UHPC_CFG_STRING, 0, 0, 0, 0, PF(preset), "", "", PF_SZ(preset)},
    {"packing_density", UHPC_CFG_DOUBLE, 0, 0, 0.74, 1, PF(packing_density), "",
     "solid fraction of the sphere packing"},
};
#undef PF
#undef PF_SZ

typedef struct {
    char protocol[UHPC_CFG_STRLEN];
    char params[UHPC_CFG_STRLEN];
    char device[UHPC_CFG_STRLEN];
} run_cfg;
#define RF(f) offsetof(run_cfg, f)
#define RF_SZ(f) UHPC_CFG_SIZE(run_cfg, f)
static const uhpc_cfg_field run_fields[] = {
    {"protocol", UHPC_CFG_STRING, 0, 0, 0, 0, RF(protocol), "", "static or fatigue",
     RF_SZ(protocol)},
    {"params", UHPC_CFG_STRING, 0, 0, 0, 0, RF(params), "", "solver parameter JSON", RF_SZ(params)},
    {"device", UHPC_CFG_STRING, 0, 0, 0, 0, RF(device), "", "cpu, gpu or auto", RF_SZ(device)},
};
#undef RF
#undef RF_SZ

const uhpc_cfg_table *uhpc_pipeline_cfg_tables(size_t *n)
{
    static const uhpc_cfg_table t[] = {
        {"pipeline", top_fields, sizeof top_fields / sizeof top_fields[0], sizeof(top_cfg)},
        {"pipeline.segment", seg_fields, sizeof seg_fields / sizeof seg_fields[0], sizeof(seg_cfg)},
        {"pipeline.stitch", stitch_fields, sizeof stitch_fields / sizeof stitch_fields[0],
         sizeof(stitch_cfg)},
        {"pipeline.damage_map", dm_fields, sizeof dm_fields / sizeof dm_fields[0], sizeof(dm_cfg)},
        {"pipeline.pack", pack_fields, sizeof pack_fields / sizeof pack_fields[0],
         sizeof(pack_cfg)},
        {"pipeline.run", run_fields, sizeof run_fields / sizeof run_fields[0], sizeof(run_cfg)},
    };
    *n = sizeof t / sizeof t[0];
    return t;
}

/* resolve a path from the config relative to the config file's directory */
static void resolve(char *out, size_t n, const char *base_dir, const char *p)
{
    if (p[0] == '/')
        snprintf(out, n, "%s", p);
    else
        snprintf(out, n, "%s/%s", base_dir, p);
}

static const json_t *obj_or_empty(const json_t *root, const char *k)
{
    static json_t *empty;
    if (!empty)
        empty = json_object();
    const json_t *v = json_object_get(root, k);
    return v ? v : empty;
}

typedef struct {
    const uhpc_pipeline_opts *o;
    json_t *stages; /* summary array */
    char keys[16][65];
    int nkeys;
} ctx_t;

static int is_forced(const ctx_t *c, const char *name)
{
    for (int i = 0; i < c->o->nforce; i++)
        if (!strcmp(c->o->force[i], name) || !strcmp(c->o->force[i], "all"))
            return 1;
    return 0;
}

/* Run one stage: key check, commands, manifest. cmds is an array of argvs. */
static int run_stage(ctx_t *c, const char *name, const char *dir, const json_t *params,
                     const char *const *inputs, int ninputs, argv_t *cmds, int ncmds,
                     const char *const *outputs, int nout, char key_out[65])
{
    const char *up[16];
    for (int i = 0; i < c->nkeys; i++)
        up[i] = c->keys[i];
    if (uhpc_stage_key(name, params, inputs, ninputs, up, c->nkeys, key_out))
        return -1;
    snprintf(c->keys[c->nkeys++], 65, "%s", key_out);
    if (uhpc_mkdir_p(dir))
        return -1;
    double t0 = uhpc_now();
    if (!is_forced(c, name) && uhpc_stage_up_to_date(dir, key_out)) {
        json_array_append_new(c->stages, json_pack("{s:s,s:s,s:f}", "name", name, "status",
                                                   "cached", "seconds", 0.0));
        return 0;
    }
    char manifest[4200], log[4200];
    snprintf(manifest, sizeof manifest, "%s/.uhpc-stage.json", dir);
    remove(manifest); /* a stage that fails now must not look finished later */
    snprintf(log, sizeof log, "%s/log.txt", dir);
    remove(log);
    if (!c->o->quiet && c->o->verbose)
        fprintf(stderr, "uhpc pipeline: stage %s running; its output follows\n", name);
    for (int k = 0; k < ncmds; k++) {
        int st = uhpc_spawn_status(c->o->uhpc_exe, cmds[k].v, log, !c->o->quiet && c->o->verbose,
                                   c->o->quiet ? NULL : name);
        if (st != 0) {
            /* show the stage's own error line(s) */
            char *text = NULL;
            uhpc_read_file(log, &text, NULL);
            uhpc_error_clear();
            const char *last = text ? strstr(text, "error:") : NULL;
            char line[1024] = "";
            if (last) {
                while (last > text && last[-1] != '\n')
                    last--;
                snprintf(line, sizeof line, "%.*s", (int)strcspn(last, "\n"), last);
            }
            free(text);
            json_array_append_new(c->stages, json_pack("{s:s,s:s,s:i}", "name", name, "status",
                                                       "failed", "exit_status", st));
            return uhpc_error_set(st == 2 ? UHPC_EINVAL : UHPC_EINTERNAL,
                                  "stage %s failed (exit %d): %s (log: %s); earlier stages are "
                                  "kept and a re-run continues from here",
                                  name, st, line[0] ? line : "see log", log);
        }
    }
    json_t *outs = json_array();
    for (int i = 0; i < nout; i++)
        json_array_append_new(outs, json_string(outputs[i]));
    int rc = uhpc_stage_write_manifest(dir, key_out, outs, uhpc_now() - t0);
    json_decref(outs);
    json_array_append_new(c->stages, json_pack("{s:s,s:s,s:f}", "name", name, "status", "ran",
                                               "seconds", uhpc_now() - t0));
    return rc;
}

/* The last stage's line: time (or "cached") and its key result, then the warning lines of its
 * log (already on screen with --verbose). Both go into the summary's stage entry. */
static void stage_report(ctx_t *c, const char *dir, const char *result)
{
    json_t *e = json_array_get(c->stages, json_array_size(c->stages) - 1);
    if (!e)
        return;
    const char *name = json_string_value(json_object_get(e, "name"));
    int cached = !strcmp(json_string_value(json_object_get(e, "status")), "cached");
    double sec = json_number_value(json_object_get(e, "seconds"));
    json_object_set_new(e, "result", json_string(result));
    json_t *w = json_array();
    char log[4200], *text = NULL;
    snprintf(log, sizeof log, "%s/log.txt", dir);
    if (uhpc_file_exists(log) && !uhpc_read_file(log, &text, NULL) && text) {
        for (char *l = text; *l;) {
            size_t n = strcspn(l, "\n");
            char line[1024];
            snprintf(line, sizeof line, "%.*s", (int)(n < sizeof line ? n : sizeof line - 1), l);
            if (strstr(line, "warning:"))
                json_array_append_new(w, json_string(line));
            l += n + (l[n] == '\n');
        }
    }
    uhpc_error_clear();
    free(text);
    json_object_set_new(e, "warnings", w);
    if (c->o->quiet)
        return;
    if (cached)
        fprintf(stderr, "uhpc pipeline: %-11s  cached    %s\n", name, result);
    else
        fprintf(stderr, "uhpc pipeline: %-11s %7.1f s  %s\n", name, sec, result);
    if (!c->o->verbose || cached)
        for (size_t i = 0; i < json_array_size(w); i++)
            fprintf(stderr, "uhpc pipeline: %-11s   %s\n", name,
                    json_string_value(json_array_get(w, i)));
}

void uhpc_pipeline_print_table(FILE *f, const json_t *summary)
{
    const json_t *st = json_object_get(summary, "stages");
    fprintf(f, "%-12s %-7s %9s  %s\n", "stage", "status", "seconds", "result");
    size_t i;
    const json_t *e;
    json_array_foreach(st, i, e)
    {
        const char *r = json_string_value(json_object_get(e, "result"));
        size_t nw = json_array_size(json_object_get(e, "warnings"));
        char wn[64] = "";
        if (nw)
            snprintf(wn, sizeof wn, " [%zu warning%s]", nw, nw > 1 ? "s" : "");
        fprintf(f, "%-12s %-7s %9.1f  %s%s\n", json_string_value(json_object_get(e, "name")),
                json_string_value(json_object_get(e, "status")),
                json_number_value(json_object_get(e, "seconds")), r ? r : "", wn);
    }
}

/* ---- key results of the stages, for the per-stage line and the summary table ---- */
static void res_correlation(const char *corr_json, char *out, size_t n)
{
    json_error_t je;
    json_t *j = json_load_file(corr_json, 0, &je);
    size_t len = 0, i;
    json_t *m;
    out[0] = 0;
    json_array_foreach(json_object_get(j, "materials"), i, m)
    {
        const json_t *sp = json_object_get(m, "spearman");
        len +=
            (size_t)snprintf(out + len, len < n ? n - len : 0,
                             "%s%s: n = %lld, slope %.3g, Spearman rho %.3g (p %.3g)",
                             i ? "; " : "", json_string_value(json_object_get(m, "material")),
                             (long long)json_integer_value(json_object_get(m, "n_failures")),
                             json_number_value(json_object_get(json_object_get(m, "ols"), "slope")),
                             json_number_value(json_object_get(sp, "rho")),
                             json_number_value(json_object_get(sp, "p")));
    }
    if (!j)
        snprintf(out, n, "(no correlation.json)");
    json_decref(j);
}

static void res_scene(const char *path, int deltas, char *out, size_t n)
{
    uhpc_scene sc;
    memset(&sc, 0, sizeof sc);
    if (uhpc_scene_read(&sc, path)) {
        uhpc_error_clear();
        snprintf(out, n, "(cannot read %s)", path);
        return;
    }
    size_t nbt[3] = {0, 0, 0};
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (size_t b = 0; b < sc.nb; b++) {
        int t = sc.btype[b] < 3 ? sc.btype[b] : 0;
        nbt[t]++;
        if (sc.delta_n) {
            lo[t] = fmin(lo[t], sc.delta_n[b]);
            hi[t] = fmax(hi[t], sc.delta_n[b]);
        }
    }
    if (!deltas) {
        snprintf(out, n, "%zu particles, %zu bonds (%zu binder, %zu ITZ, %zu aggregate)", sc.np,
                 sc.nb, nbt[0], nbt[1], nbt[2]);
    } else {
        static const char *const tn[3] = {"binder", "ITZ", "aggregate"};
        size_t len = (size_t)snprintf(out, n, "delta_n");
        for (int t = 0; t < 3; t++) {
            if (!nbt[t] || len >= n)
                continue;
            if (hi[t] > lo[t])
                len += (size_t)snprintf(out + len, n - len, " %s %.3g-%.3g", tn[t], lo[t], hi[t]);
            else
                len += (size_t)snprintf(out + len, n - len, " %s %.3g", tn[t], lo[t]);
        }
    }
    uhpc_scene_free(&sc);
}

static void res_run(const char *path, char *out, size_t n)
{
    uhpc_results r;
    if (uhpc_results_read(path, &r)) {
        uhpc_error_clear();
        snprintf(out, n, "(cannot read %s)", path);
        return;
    }
    if (!strcmp(r.protocol, "static")) {
        snprintf(out, n, "strength %.4g MPa, E %.4g GPa", r.strength_pa * 1e-6,
                 r.youngs_modulus_pa * 1e-9);
    } else {
        /* worst quasi-static indicators at the upper load, before the failure cycle */
        size_t cq = r.C;
        if (r.failed && cq > 1 && r.cycle[cq - 1] == r.cycles_to_failure)
            cq--;
        double wk = NAN, wi = NAN;
        for (size_t i = 0; i < cq; i++) {
            if (isfinite(r.keee_pk[i]) && !(r.keee_pk[i] <= wk))
                wk = r.keee_pk[i];
            if (isfinite(r.imb_pk[i]) && !(r.imb_pk[i] <= wi))
                wi = r.imb_pk[i];
        }
        char head[128];
        if (r.failed)
            snprintf(head, sizeof head, "failed: N_f = %ld", r.cycles_to_failure);
        else
            snprintf(head, sizeof head, "runout after %zu cycles", r.C);
        snprintf(out, n,
                 "%s at S = %.2f / %.2f of %.4g MPa; %.1f wave transits per cycle; at the peaks "
                 "KE/elastic <= %.2g, force imbalance <= %.2g",
                 head, r.s_upper, r.s_lower, r.reference_strength_pa * 1e-6,
                 r.cycle_period_s / r.wave_transit_s, wk, wi);
    }
    uhpc_results_free(&r);
}

/* ---- specimens table (read with report/'s strict CSV reader) ---- */
typedef struct {
    char specimen[128], material[32], image[1024];
    double cycles;
    int runout;
} spec_row;

static int read_specimens(const char *path, const char *base, spec_row **rows, int *nrows)
{
    uhpc_csv t;
    if (uhpc_csv_read(path, &t))
        return -1;
    int cs = uhpc_csv_col(&t, "specimen", 1), cm = uhpc_csv_col(&t, "material", 1),
        ci = uhpc_csv_col(&t, "image", 1), cn = uhpc_csv_col(&t, "cycles_to_failure", 1),
        cr = uhpc_csv_col(&t, "runout", 0);
    spec_row *r = NULL;
    int rc = -1;
    if (cs < 0 || cm < 0 || ci < 0 || cn < 0)
        goto done;
    if (!t.nrows) {
        uhpc_error_set(UHPC_EFORMAT, "%s: no specimens", path);
        goto done;
    }
    if (!(r = uhpc_calloc(t.nrows, sizeof *r, "specimens table")))
        goto done;
    for (size_t k = 0; k < t.nrows; k++) {
        snprintf(r[k].specimen, sizeof r[k].specimen, "%s", uhpc_csv_cell(&t, k, cs));
        snprintf(r[k].material, sizeof r[k].material, "%s", uhpc_csv_cell(&t, k, cm));
        resolve(r[k].image, sizeof r[k].image, base, uhpc_csv_cell(&t, k, ci));
        if (uhpc_csv_double(&t, k, cn, &r[k].cycles))
            goto done;
        if (!(r[k].cycles > 0)) {
            uhpc_error_set(UHPC_EFORMAT,
                           "%s:%ld: cycles_to_failure \"%s\" must be a positive number", path,
                           t.line[k], uhpc_csv_cell(&t, k, cn));
            goto done;
        }
        long ro = 0;
        if (cr >= 0 && *uhpc_csv_cell(&t, k, cr) && uhpc_csv_long(&t, k, cr, &ro))
            goto done;
        r[k].runout = (int)ro;
    }
    *rows = r;
    *nrows = (int)t.nrows;
    r = NULL;
    rc = 0;
done:
    free(r);
    uhpc_csv_free(&t);
    return rc;
}

/* clinker_ratio per image from the batch segment.csv (columns image, clinker_ratio) */
static int lookup_clinker(const char *segcsv, const char *image, double *x)
{
    uhpc_csv t;
    if (uhpc_csv_read(segcsv, &t))
        return -1;
    int ci = uhpc_csv_col(&t, "image", 1), cx = uhpc_csv_col(&t, "clinker_ratio", 1), rc = -1;
    char b1[1024];
    snprintf(b1, sizeof b1, "%s", image);
    const char *want = basename(b1);
    for (size_t k = 0; ci >= 0 && cx >= 0 && k < t.nrows; k++) {
        char b2[1024];
        snprintf(b2, sizeof b2, "%s", uhpc_csv_cell(&t, k, ci));
        if (!strcmp(basename(b2), want)) {
            rc = uhpc_csv_double(&t, k, cx, x);
            break;
        }
    }
    if (rc && ci >= 0 && cx >= 0 && uhpc_error_code() == UHPC_OK)
        uhpc_error_set(UHPC_EFORMAT, "%s: no clinker_ratio for image %s", segcsv, want);
    uhpc_csv_free(&t);
    return rc;
}

int uhpc_pipeline_run(const char *config_path, const uhpc_pipeline_opts *o, json_t **summary)
{
    json_t *root = NULL;
    spec_row *rows = NULL;
    int nrows = 0, rc = -1;
    ctx_t c = {.o = o, .stages = json_array()};
    argv_t cmd[4];
    memset(cmd, 0, sizeof cmd);
    if (uhpc_cfg_load(config_path, &root))
        goto fail;
    top_cfg top = {0};
    top.version = 1;
    if (uhpc_cfg_apply(root, config_path, "", top_fields, sizeof top_fields / sizeof top_fields[0],
                       &top))
        goto fail;
    seg_cfg seg = {.sigma = 20, .clusters = 4, .min_particle = 10};
    dm_cfg dm = {{0}};
    pack_cfg pk = {.seed = 1};
    run_cfg rn = {{0}};
    snprintf(rn.protocol, sizeof rn.protocol, "fatigue");
    snprintf(rn.device, sizeof rn.device, "auto");
    snprintf(seg.device, sizeof seg.device, "auto");
    if (uhpc_cfg_apply(obj_or_empty(root, "segment"), config_path, "segment", seg_fields,
                       sizeof seg_fields / sizeof seg_fields[0], &seg) ||
        uhpc_cfg_apply(obj_or_empty(root, "damage_map"), config_path, "damage_map", dm_fields, 1,
                       &dm) ||
        uhpc_cfg_apply(obj_or_empty(root, "pack"), config_path, "pack", pack_fields,
                       sizeof pack_fields / sizeof pack_fields[0], &pk) ||
        uhpc_cfg_apply(obj_or_empty(root, "run"), config_path, "run", run_fields,
                       sizeof run_fields / sizeof run_fields[0], &rn))
        goto fail;
    stitch_cfg stc = {.overlap = 0.2};
    const json_t *stitch_obj = json_object_get(root, "stitch");
    if (stitch_obj && uhpc_cfg_apply(stitch_obj, config_path, "stitch", stitch_fields,
                                     sizeof stitch_fields / sizeof stitch_fields[0], &stc))
        goto fail;
    char cfgdup[4096];
    snprintf(cfgdup, sizeof cfgdup, "%s", config_path);
    char base[4096];
    snprintf(base, sizeof base, "%s", dirname(cfgdup));
    char out[4096];
    if (o->out_dir)
        snprintf(out, sizeof out, "%s", o->out_dir);
    else if (top.output[0])
        resolve(out, sizeof out, base, top.output);
    else
        snprintf(out, sizeof out, "out/%s", top.name[0] ? top.name : "pipeline");
    char specimens[4096];
    resolve(specimens, sizeof specimens, base, top.specimens);
    if (read_specimens(specimens, base, &rows, &nrows))
        goto fail;
    if (uhpc_mkdir_p(out))
        goto fail;

    /* 0. stitch the specimens whose image is a directory of tiles */
    char dir[4200], key[65];
    {
        int ntiles = 0;
        for (int i = 0; i < nrows; i++)
            ntiles += is_dir(rows[i].image);
        if (ntiles && !stitch_obj) {
            uhpc_error_set(UHPC_EKEY,
                           "%s: some specimens' images are directories (tile sets): add a "
                           "\"stitch\" section with their \"grid\" (docs/pipeline.md)",
                           config_path);
            goto fail;
        }
        if (ntiles) {
            snprintf(dir, sizeof dir, "%s/stitch", out);
            argv_t *sc = calloc(ntiles, sizeof *sc);
            const char **ins = NULL, **outs = calloc(2 * ntiles, sizeof *outs);
            char **files = NULL, **allf = NULL;
            int nins = 0, k = 0, r = 0;
            for (int i = 0; i < nrows && !r; i++) {
                if (!is_dir(rows[i].image))
                    continue;
                int nf = 0;
                if (list_files(rows[i].image, &files, &nf)) {
                    r = -1;
                    break;
                }
                allf = realloc(allf, (nins + nf) * sizeof *allf);
                memcpy(allf + nins, files, nf * sizeof *files);
                free(files);
                nins += nf;
                argv_t *a = &sc[k];
                av_add(a, o->uhpc_exe);
                av_add(a, "stitch");
                av_add(a, rows[i].image);
                av_add(a, "--grid");
                av_add(a, stc.grid);
                if (stc.order[0]) {
                    av_add(a, "--order");
                    av_add(a, stc.order);
                }
                if (stc.start[0]) {
                    av_add(a, "--start");
                    av_add(a, stc.start);
                }
                av_add(a, "--overlap");
                av_addf(a, "%.17g", stc.overlap);
                char od[4400];
                snprintf(od, sizeof od, "%s/%s", dir, rows[i].specimen);
                av_add(a, "--out");
                av_add(a, od);
                char rel[256];
                snprintf(rel, sizeof rel, "%s/mosaic.tif", rows[i].specimen);
                outs[k] = strdup(rel);
                k++;
            }
            ins = (const char **)allf;
            if (!r)
                r = run_stage(&c, "stitch", dir, stitch_obj, ins, nins, sc, k, outs, k, key);
            if (!r) {
                char res[128];
                snprintf(res, sizeof res, "%d mosaic%s", k, k > 1 ? "s" : "");
                stage_report(&c, dir, res);
            }
            for (int q = 0; q < k; q++) {
                av_free(&sc[q]);
                free((char *)outs[q]);
            }
            for (int q = 0; q < nins; q++)
                free(allf[q]);
            free(allf);
            free(outs);
            free(sc);
            if (r)
                goto fail;
            /* each mosaic gets its specimen's name, so the batch segment keeps them apart */
            for (int i = 0; i < nrows; i++) {
                if (!is_dir(rows[i].image))
                    continue;
                char src[4400], dst[4400];
                snprintf(src, sizeof src, "%s/%s/mosaic.tif", dir, rows[i].specimen);
                snprintf(dst, sizeof dst, "%s/%s.tif", dir, rows[i].specimen);
                unlink(dst);
                if (link(src, dst) != 0 && symlink(src, dst) != 0) {
                    uhpc_error_set(UHPC_EIO, "%s: cannot link the mosaic", dst);
                    goto fail;
                }
                snprintf(rows[i].image, sizeof rows[i].image, "%s", dst);
            }
        }
    }

    /* 1. segment every specimen's image */
    snprintf(dir, sizeof dir, "%s/segment", out);
    {
        const char *ins[1024];
        av_add(&cmd[0], o->uhpc_exe);
        av_add(&cmd[0], "segment");
        for (int i = 0; i < nrows; i++) {
            ins[i] = rows[i].image;
            av_add(&cmd[0], rows[i].image);
        }
        av_add(&cmd[0], "--out");
        av_add(&cmd[0], dir);
        av_add(&cmd[0], "--sigma");
        av_addf(&cmd[0], "%.17g", seg.sigma);
        av_add(&cmd[0], "--clusters");
        av_addf(&cmd[0], "%.0f", seg.clusters);
        av_add(&cmd[0], "--min-particle");
        av_addf(&cmd[0], "%.0f", seg.min_particle);
        if (seg.nlm[0]) {
            av_add(&cmd[0], "--nlm");
            av_add(&cmd[0], seg.nlm);
        }
        if (seg.bandpass[0]) {
            av_add(&cmd[0], "--bandpass");
            av_add(&cmd[0], seg.bandpass);
        }
        if (seg.pixel_size_um > 0) {
            av_add(&cmd[0], "--pixel-size-um");
            av_addf(&cmd[0], "%.17g", seg.pixel_size_um);
        }
        av_add(&cmd[0], "--device");
        av_add(&cmd[0], seg.device);
        const char *outs[] = {"segment.csv"};
        if (run_stage(&c, "segment", dir, obj_or_empty(root, "segment"), ins, nrows, cmd, 1, outs,
                      1, key))
            goto fail;
        av_free(&cmd[0]);
    }
    /* 2. specimens table with clinker ratios -> correlation report */
    char segcsv[4300], corr[4200], table[4300];
    snprintf(segcsv, sizeof segcsv, "%s/segment.csv", dir);
    snprintf(corr, sizeof corr, "%s/correlation", out);
    if (uhpc_mkdir_p(corr))
        goto fail;
    snprintf(table, sizeof table, "%s/specimens.csv", corr);
    double xsum = 0;
    {
        char xres[2048];
        size_t xl = (size_t)snprintf(xres, sizeof xres, "clinker ratio x:");
        size_t cap = 256 + (size_t)nrows * 256, len = 0;
        char *t = malloc(cap);
        len += snprintf(t + len, cap - len,
                        "specimen,material,clinker_ratio,cycles_to_failure,runout\n");
        for (int i = 0; i < nrows; i++) {
            double x;
            if (lookup_clinker(segcsv, rows[i].image, &x)) {
                free(t);
                goto fail;
            }
            xsum += x;
            if (xl < sizeof xres)
                xl +=
                    (size_t)snprintf(xres + xl, sizeof xres - xl, " %s %.4f", rows[i].specimen, x);
            len += snprintf(t + len, cap - len, "%s,%s,%.6f,%.17g,%d\n", rows[i].specimen,
                            rows[i].material, x, rows[i].cycles, rows[i].runout);
        }
        /* written only if changed, so its content hash (the next stage's input) is stable */
        char *old = NULL;
        size_t oldn = 0;
        int same = uhpc_file_exists(table) && !uhpc_read_file(table, &old, &oldn) && oldn == len &&
                   !memcmp(old, t, len);
        uhpc_error_clear();
        free(old);
        int w = same ? 0 : uhpc_write_file_atomic(table, t, len);
        free(t);
        if (w)
            goto fail;
        stage_report(&c, dir, xres);
    }
    {
        const char *ins[] = {table};
        av_add(&cmd[0], o->uhpc_exe);
        av_add(&cmd[0], "report");
        av_add(&cmd[0], "correlation");
        av_add(&cmd[0], table);
        av_add(&cmd[0], "--out");
        av_add(&cmd[0], corr);
        const char *outs[] = {"correlation.json", "correlation.html"};
        if (run_stage(&c, "correlation", corr, obj_or_empty(root, "correlation"), ins, 1, cmd, 1,
                      outs, 2, key))
            goto fail;
        char res[2048], cj[4300];
        snprintf(cj, sizeof cj, "%s/correlation.json", corr);
        res_correlation(cj, res, sizeof res);
        stage_report(&c, corr, res);
        av_free(&cmd[0]);
    }
    /* 3. pack the specimen, 4. damaging factors from the mean clinker ratio */
    double xmean = xsum / nrows;
    char packdir[4200], scene[4300], mapped[4300], mapping[4096], meshes[4096];
    snprintf(packdir, sizeof packdir, "%s/pack", out);
    snprintf(scene, sizeof scene, "%s/scene.h5", packdir);
    resolve(meshes, sizeof meshes, base, pk.meshes);
    {
        av_add(&cmd[0], o->uhpc_exe);
        av_add(&cmd[0], "pack");
        av_add(&cmd[0], "--meshes");
        av_add(&cmd[0], meshes);
        av_add(&cmd[0], "--out");
        av_add(&cmd[0], scene);
        if (pk.specimen[0]) {
            av_add(&cmd[0], "--specimen");
            av_add(&cmd[0], pk.specimen);
        }
        if (pk.aggregate_fraction > 0) {
            av_add(&cmd[0], "--aggregate-fraction");
            av_addf(&cmd[0], "%.17g", pk.aggregate_fraction);
        }
        if (pk.particle_diameter > 0) {
            av_add(&cmd[0], "--particle-diameter");
            av_addf(&cmd[0], "%.17g", pk.particle_diameter);
        }
        if (pk.grading[0]) {
            av_add(&cmd[0], "--grading");
            av_add(&cmd[0], pk.grading);
        }
        if (pk.packing_density > 0) {
            av_add(&cmd[0], "--packing-density");
            av_addf(&cmd[0], "%.17g", pk.packing_density);
        }
        if (pk.preset[0]) {
            av_add(&cmd[0], "--preset");
            av_add(&cmd[0], pk.preset);
        }
        av_add(&cmd[0], "--seed");
        av_addf(&cmd[0], "%.0f", pk.seed);
        const char *ins[] = {meshes};
        int nin = uhpc_file_exists(meshes) ? 1 : 0;
        /* a directory is hashed by its name in the params; its files by the pack command's
         * provenance */
        char *md = strrchr(meshes, '.');
        if (!md || strchr(md, '/'))
            nin = 0;
        const char *outs[] = {"scene.h5"};
        if (run_stage(&c, "pack", packdir, obj_or_empty(root, "pack"), ins, nin, cmd, 1, outs, 1,
                      key))
            goto fail;
        char res[512];
        res_scene(scene, 0, res, sizeof res);
        stage_report(&c, packdir, res);
        av_free(&cmd[0]);
    }
    char dmdir[4200];
    snprintf(dmdir, sizeof dmdir, "%s/damage_map", out);
    snprintf(mapped, sizeof mapped, "%s/scene.h5", dmdir);
    resolve(mapping, sizeof mapping, base, dm.mapping);
    {
        av_add(&cmd[0], o->uhpc_exe);
        av_add(&cmd[0], "damage-map");
        av_add(&cmd[0], scene);
        av_add(&cmd[0], "--clinker");
        av_addf(&cmd[0], "%.6f", xmean);
        av_add(&cmd[0], "--mapping");
        av_add(&cmd[0], mapping);
        av_add(&cmd[0], "--out");
        av_add(&cmd[0], mapped);
        const char *ins[] = {mapping, scene};
        json_t *p = json_pack("{s:O,s:f}", "config", obj_or_empty(root, "damage_map"),
                              "clinker_ratio", xmean);
        const char *outs[] = {"scene.h5"};
        int r = run_stage(&c, "damage_map", dmdir, p, ins, 2, cmd, 1, outs, 1, key);
        json_decref(p);
        if (r)
            goto fail;
        char res[512], r2[600];
        res_scene(mapped, 1, res, sizeof res);
        snprintf(r2, sizeof r2, "mean x %.4f -> %s", xmean, res);
        stage_report(&c, dmdir, r2);
        av_free(&cmd[0]);
    }
    /* 5. simulate, 6. report */
    char rundir[4200], results[4300], params[4096];
    snprintf(rundir, sizeof rundir, "%s/run", out);
    snprintf(results, sizeof results, "%s/results.h5", rundir);
    {
        av_add(&cmd[0], o->uhpc_exe);
        av_add(&cmd[0], "run");
        av_add(&cmd[0], mapped);
        av_add(&cmd[0], "--out");
        av_add(&cmd[0], results);
        av_add(&cmd[0], "--protocol");
        av_add(&cmd[0], rn.protocol);
        av_add(&cmd[0], "--device");
        av_add(&cmd[0], rn.device);
        const char *ins[2] = {mapped, NULL};
        int nin = 1;
        if (rn.params[0]) {
            resolve(params, sizeof params, base, rn.params);
            av_add(&cmd[0], "--params");
            av_add(&cmd[0], params);
            ins[nin++] = params;
        }
        const char *outs[] = {"results.h5"};
        if (run_stage(&c, "run", rundir, obj_or_empty(root, "run"), ins, nin, cmd, 1, outs, 1, key))
            goto fail;
        char res[1024];
        res_run(results, res, sizeof res);
        stage_report(&c, rundir, res);
        av_free(&cmd[0]);
    }
    char repdir[4200];
    snprintf(repdir, sizeof repdir, "%s/report", out);
    {
        av_add(&cmd[0], o->uhpc_exe);
        av_add(&cmd[0], "report");
        av_add(&cmd[0], "run");
        av_add(&cmd[0], results);
        av_add(&cmd[0], "--out");
        av_add(&cmd[0], repdir);
        const char *ins[] = {results};
        const char *outs[] = {"run.html", "run.json"};
        if (run_stage(&c, "report", repdir, obj_or_empty(root, "report"), ins, 1, cmd, 1, outs, 1,
                      key))
            goto fail;
        char res[4400];
        snprintf(res, sizeof res, "%s/run.html", repdir);
        stage_report(&c, repdir, res);
        av_free(&cmd[0]);
    }
    if (summary) {
        char rep[4300], cr[4300];
        snprintf(rep, sizeof rep, "%s/run.html", repdir);
        snprintf(cr, sizeof cr, "%s/correlation.html", corr);
        *summary =
            json_pack("{s:s,s:s,s:s,s:f,s:O}", "output", out, "report", rep, "correlation_report",
                      cr, "clinker_ratio_mean", xmean, "stages", c.stages);
    }
    rc = 0;
fail:
    for (int i = 0; i < 4; i++)
        av_free(&cmd[i]);
    if (rc && summary)
        *summary = json_pack("{s:O}", "stages", c.stages);
    json_decref(c.stages);
    json_decref(root);
    free(rows);
    return rc;
}
