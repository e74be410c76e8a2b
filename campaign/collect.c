/* uhpc campaign collect: one CSV row per task, its axis values and the summaries of its results
 * files (docs/campaign.md lists the columns). The columns results, material and delta make the
 * table a runs manifest of `uhpc report runs`. */
#include "campaign_internal.h"
#include "uhpc/core.h"
#include "uhpc/h5util.h"

#include <errno.h>
#include <hdf5.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    char *s;
    size_t n, cap;
} sbuf;

static int sb_add(sbuf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static int sb_add(sbuf *b, const char *fmt, ...)
{
    va_list ap;
    for (;;) {
        va_start(ap, fmt);
        int k = vsnprintf(b->s ? b->s + b->n : NULL, b->s ? b->cap - b->n : 0, fmt, ap);
        va_end(ap);
        if (k < 0)
            return -1;
        if (b->s && b->n + (size_t)k < b->cap) {
            b->n += (size_t)k;
            return 0;
        }
        size_t cap = (b->cap + (size_t)k + 1) * 2;
        char *p = realloc(b->s, cap);
        if (!p)
            return uhpc_error_set(UHPC_ENOMEM, "out of memory");
        b->s = p, b->cap = cap;
    }
}

/* a CSV cell: quoted when it holds a comma, quote or line break */
static int cell(sbuf *b, const char *v, int last)
{
    int q = strpbrk(v, ",\"\n\r") != NULL;
    int rc = 0;
    if (!q)
        rc = sb_add(b, "%s", v);
    else {
        rc = sb_add(b, "\"");
        for (const char *p = v; !rc && *p; p++)
            rc = *p == '"' ? sb_add(b, "\"\"") : sb_add(b, "%c", *p);
        rc = rc || sb_add(b, "\"");
    }
    return rc || sb_add(b, last ? "\n" : ",");
}

/* the shortest decimal that reads back as the same double (0.7, not 0.69999999999999996) */
static void num(char *o, size_t n, double v)
{
    if (isnan(v)) {
        o[0] = 0;
        return;
    }
    for (int p = 15; p <= 17; p++) {
        snprintf(o, n, "%.*g", p, v);
        if (strtod(o, NULL) == v)
            return;
    }
}

static void json_cell(char *o, size_t n, const json_t *v)
{
    if (json_is_string(v))
        snprintf(o, n, "%s", json_string_value(v));
    else if (json_is_integer(v))
        snprintf(o, n, "%lld", (long long)json_integer_value(v));
    else if (json_is_real(v))
        num(o, n, json_real_value(v));
    else {
        char *t = json_dumps(v, JSON_COMPACT | JSON_ENCODE_ANY | JSON_SORT_KEYS);
        snprintf(o, n, "%s", t ? t : "");
        free(t);
    }
}

typedef struct {
    int have;
    char material[256], device[16];
    double delta, E, strength, strain, s_upper, s_lower, wall;
    long long nf, failed, cycles;
} summ;

static double attr_d(hid_t loc, const char *name)
{
    double v = NAN;
    if (H5Aexists(loc, name) > 0 && uhpc_h5_get_attr_double(loc, name, &v, ""))
        v = NAN;
    return v;
}

static long long attr_i(hid_t loc, const char *name, long long dflt)
{
    long long v = dflt;
    if (H5Aexists(loc, name) > 0 && uhpc_h5_get_attr_int(loc, name, &v, ""))
        v = dflt;
    return v;
}

static int read_summary(const char *path, summ *s)
{
    memset(s, 0, sizeof *s);
    s->delta = s->E = s->strength = s->strain = s->s_upper = s->s_lower = s->wall = NAN;
    s->nf = s->cycles = -1;
    if (!uhpc_file_exists(path))
        return 0;
    uhpc_h5_quiet();
    hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0)
        return uhpc_error_set(UHPC_EFORMAT, "%s: not an HDF5 results file", path);
    hid_t g = H5Gopen2(f, "summary", H5P_DEFAULT);
    if (g < 0) {
        H5Fclose(f);
        return uhpc_error_set(UHPC_EFORMAT, "%s: no /summary group", path);
    }
    s->have = 1;
    if (H5Aexists(f, "material") > 0)
        uhpc_h5_get_attr_string(f, "material", s->material, sizeof s->material, path);
    if (H5Aexists(f, "device") > 0)
        uhpc_h5_get_attr_string(f, "device", s->device, sizeof s->device, path);
    s->delta = attr_d(f, "delta");
    s->E = attr_d(g, "youngs_modulus_pa");
    s->strength = attr_d(g, "strength_pa");
    s->strain = attr_d(g, "breakage_strain");
    s->s_upper = attr_d(g, "s_upper");
    s->s_lower = attr_d(g, "s_lower");
    s->wall = attr_d(g, "wall_seconds");
    s->nf = attr_i(g, "cycles_to_failure", -1);
    s->failed = attr_i(g, "failed", 0);
    s->cycles = attr_i(g, "cycles_done", -1);
    H5Gclose(g);
    H5Fclose(f);
    return 0;
}

/* path of `target` relative to the folder `from` (both absolute, normalised) */
static void relpath(const char *from, const char *target, char *out, size_t n)
{
    size_t i = 0, last = 0;
    while (from[i] && from[i] == target[i]) {
        if (from[i] == '/')
            last = i;
        i++;
    }
    if (!from[i] && (target[i] == '/' || !target[i]))
        last = i;
    out[0] = 0;
    for (const char *p = from + last; *p; p++)
        if (*p == '/')
            strncat(out, "../", n - strlen(out) - 1);
    strncat(out, target + last + (target[last] == '/'), n - strlen(out) - 1);
}

int uhpc_campaign_collect(const char *dir, const char *out_csv, size_t *nrows)
{
    uhpc_cmanifest m;
    if (nrows)
        *nrows = 0;
    if (uhpc_cmanifest_load(dir, &m))
        return -1;
    sbuf b = {0};
    int rc = -1;
    char csvdir[PATH_MAX], tmp[PATH_MAX];
    snprintf(tmp, sizeof tmp, "%s", out_csv);
    char *sl = strrchr(tmp, '/');
    if (sl)
        *sl = 0;
    if (!realpath(sl ? (tmp[0] ? tmp : "/") : ".", csvdir)) {
        uhpc_error_set(UHPC_ENOTFOUND, "--out %s: the folder does not exist", out_csv);
        goto out;
    }
    static const char *const cols[] = {"protocol",
                                       "state",
                                       "material",
                                       "delta",
                                       "s_upper",
                                       "s_lower",
                                       "youngs_modulus_pa",
                                       "strength_pa",
                                       "strain_at_peak",
                                       "cycles_to_failure",
                                       "runout",
                                       "cycles_done",
                                       "wall_s",
                                       "device",
                                       "results"};
    size_t nk = json_array_size(m.axis_keys);
    int bad = sb_add(&b, "index,id,");
    for (size_t k = 0; !bad && k < nk; k++) {
        char h[300];
        snprintf(h, sizeof h, "axis:%s", json_string_value(json_array_get(m.axis_keys, k)));
        bad = cell(&b, h, 0);
    }
    for (size_t k = 0; !bad && k < sizeof cols / sizeof cols[0]; k++)
        bad = cell(&b, cols[k], k + 1 == sizeof cols / sizeof cols[0]);
    if (bad)
        goto out;
    for (size_t i = 0; i < m.n; i++) {
        const json_t *t = json_array_get(m.tasks, i);
        int proto = uhpc_ctask_protocol(t);
        char ps[PATH_MAX + 64], pf[PATH_MAX + 64], pd[PATH_MAX + 64], c[512];
        uhpc_ctask_path(&m, t, "static.h5", ps, sizeof ps);
        uhpc_ctask_path(&m, t, "fatigue.h5", pf, sizeof pf);
        uhpc_ctask_path(&m, t, "done.json", pd, sizeof pd);
        summ st, fa;
        if ((proto != UHPC_CAMPAIGN_FATIGUE && read_summary(ps, &st)) ||
            (proto != UHPC_CAMPAIGN_STATIC && read_summary(pf, &fa)))
            goto out;
        /* fatigue.reference_strength = "static": uhpc run's own static test of the specimen */
        if (proto == UHPC_CAMPAIGN_FATIGUE) {
            char pr[PATH_MAX + 64];
            uhpc_ctask_path(&m, t, "fatigue.h5.static.h5", pr, sizeof pr);
            if (read_summary(pr, &st))
                goto out;
        }
        if (proto == UHPC_CAMPAIGN_STATIC)
            read_summary("", &fa);
        int done = uhpc_file_exists(pd);
        uhpc_ctask_path(&m, t, "failed.json", pd, sizeof pd);
        const char *state = done ? "done" : uhpc_file_exists(pd) ? "failed" : "pending";
        const summ *main = proto == UHPC_CAMPAIGN_STATIC ? &st : &fa;
        bad = sb_add(&b, "%zu,%s,", i, uhpc_ctask_str(t, "id"));
        for (size_t k = 0; !bad && k < nk; k++) {
            json_cell(c, sizeof c,
                      json_object_get(json_object_get(t, "axes"),
                                      json_string_value(json_array_get(m.axis_keys, k))));
            bad = cell(&b, c, 0);
        }
        bad = bad || cell(&b, uhpc_ctask_str(t, "protocol"), 0) || cell(&b, state, 0) ||
              cell(&b, main->have ? main->material : "", 0);
        num(c, sizeof c, main->delta);
        bad = bad || cell(&b, c, 0);
        num(c, sizeof c, fa.s_upper);
        bad = bad || cell(&b, c, 0);
        num(c, sizeof c, fa.s_lower);
        bad = bad || cell(&b, c, 0);
        num(c, sizeof c, st.E);
        bad = bad || cell(&b, c, 0);
        num(c, sizeof c, st.strength);
        bad = bad || cell(&b, c, 0);
        num(c, sizeof c, st.strain);
        bad = bad || cell(&b, c, 0);
        /* N_f, or empty with runout = 1 when the run reached max_cycles without failing */
        if (fa.have && fa.failed && fa.nf > 0)
            snprintf(c, sizeof c, "%lld", fa.nf);
        else
            c[0] = 0;
        bad = bad || cell(&b, c, 0);
        bad = bad || cell(&b, fa.have ? (fa.failed && fa.nf > 0 ? "0" : "1") : "", 0);
        if (fa.have && fa.cycles >= 0)
            snprintf(c, sizeof c, "%lld", fa.cycles);
        else
            c[0] = 0;
        bad = bad || cell(&b, c, 0);
        double wall = (st.have ? st.wall : 0) + (fa.have ? fa.wall : 0);
        num(c, sizeof c, st.have || fa.have ? wall : NAN);
        bad = bad || cell(&b, c, 0);
        bad = bad || cell(&b, main->have ? main->device : "", 0);
        char rel[PATH_MAX] = "", abs[PATH_MAX];
        if (main->have && realpath(proto == UHPC_CAMPAIGN_STATIC ? ps : pf, abs))
            relpath(csvdir, abs, rel, sizeof rel);
        bad = bad || cell(&b, rel, 1);
        if (bad)
            goto out;
    }
    if (uhpc_write_file_atomic(out_csv, b.s, b.n))
        goto out;
    if (nrows)
        *nrows = m.n;
    rc = 0;
out:
    free(b.s);
    uhpc_cmanifest_free(&m);
    return rc;
}
