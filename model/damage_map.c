/* Clinker ratio -> damaging factors (paper Section 6 links a higher clinker content with a
 * smaller induced damage, i.e. a larger delta in Eqs. 7 and 10). */
#include "uhpc/config.h"
#include "uhpc/core.h"
#include "uhpc/model.h"

#include <gsl/gsl_fit.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

void uhpc_damage_mapping_default(uhpc_damage_mapping *m)
{
    /* Default: delta = 3 at every clinker ratio (Table 4), i.e. no clinker dependence until a
     * fit (uhpc damage-map fit) or the user supplies one. */
    memset(m, 0, sizeof *m);
    m->delta0 = 3.0;
    m->k = 0.0;
    m->x_ref = 0.0;
    m->delta0_s = NAN;
    m->k_s = NAN;
    m->delta_min = 0.5;
    m->delta_max = 12.0;
    m->include_itz = 1;
    m->cov[0][0] = m->cov[0][1] = m->cov[1][0] = m->cov[1][1] = NAN;
}

double uhpc_damage_mapping_eval(const uhpc_damage_mapping *m, double x, int shear)
{
    double d0 = m->delta0, k = m->k;
    if (shear && !isnan(m->delta0_s))
        d0 = m->delta0_s;
    if (shear && !isnan(m->k_s))
        k = m->k_s;
    double d = d0 + k * (x - m->x_ref);
    if (d < m->delta_min)
        d = m->delta_min;
    if (d > m->delta_max)
        d = m->delta_max;
    return d;
}

typedef struct {
    char kind[UHPC_CFG_STRLEN];
    char format[UHPC_CFG_STRLEN];
    int version;
    uhpc_damage_mapping m;
} mapping_file;

#define MF(field) offsetof(mapping_file, field)
#define MF_SZ(field) UHPC_CFG_SIZE(mapping_file, field)
static const uhpc_cfg_field mapping_fields[] = {
    {"format", UHPC_CFG_STRING, 0, 0, 0, 0, MF(format), "", "\"uhpc-damage-mapping\"",
     MF_SZ(format)},
    {"format_version", UHPC_CFG_INT, 0, 1, 1, 0, MF(version), "", ""},
    {"kind", UHPC_CFG_STRING, 0, 0, 0, 0, MF(kind), "", "affine", MF_SZ(kind)},
    {"delta0", UHPC_CFG_DOUBLE, 1, 0, 100, 1, MF(m.delta0), "", "delta at x_ref"},
    {"k", UHPC_CFG_DOUBLE, 1, 0, INFINITY, 0, MF(m.k), "1/ratio",
     "slope d delta / d x (>= 0: monotone non-decreasing, Section 6)"},
    {"x_ref", UHPC_CFG_DOUBLE, 0, 0, 1, 0, MF(m.x_ref), "", "reference clinker ratio"},
    {"delta0_s", UHPC_CFG_DOUBLE, 0, 0, 100, 1, MF(m.delta0_s), "", "shear delta at x_ref"},
    {"k_s", UHPC_CFG_DOUBLE, 0, 0, INFINITY, 0, MF(m.k_s), "", "shear slope"},
    {"delta_min", UHPC_CFG_DOUBLE, 0, 0, 100, 1, MF(m.delta_min), "", "lower clamp"},
    {"delta_max", UHPC_CFG_DOUBLE, 0, 0, 100, 1, MF(m.delta_max), "", "upper clamp"},
    {"include_itz", UHPC_CFG_BOOL, 0, 0, 1, 0, MF(m.include_itz), "", ""},
    {"cov", UHPC_CFG_ARRAY, 0, 0, 0, 0, 0, "", "2x2 covariance of (delta0, k)"},
    {"fit", UHPC_CFG_OBJECT, 0, 0, 0, 0, 0, "", "fit diagnostics (informative)"},
};
#undef MF
#undef MF_SZ

const uhpc_cfg_table *uhpc_damage_map_cfg_tables(size_t *n)
{
    static const uhpc_cfg_table t[] = {
        {"damage mapping", mapping_fields, sizeof mapping_fields / sizeof mapping_fields[0],
         sizeof(mapping_file)},
    };
    *n = sizeof t / sizeof t[0];
    return t;
}

int uhpc_damage_mapping_load(const char *path, uhpc_damage_mapping *m)
{
    json_t *root;
    if (uhpc_cfg_load(path, &root))
        return -1;
    mapping_file mf;
    memset(&mf, 0, sizeof mf);
    uhpc_damage_mapping_default(&mf.m);
    snprintf(mf.kind, sizeof mf.kind, "affine");
    int rc = uhpc_cfg_apply(root, path, "", mapping_fields,
                            sizeof mapping_fields / sizeof mapping_fields[0], &mf);
    if (!rc && strcmp(mf.kind, "affine") != 0)
        rc = uhpc_error_set(UHPC_ERANGE, "%s: key \"kind\" = \"%s\": only \"affine\" is known",
                            path, mf.kind);
    if (!rc && !(mf.m.delta_min < mf.m.delta_max))
        rc = uhpc_error_set(UHPC_ERANGE, "%s: delta_min (%g) must be below delta_max (%g)", path,
                            mf.m.delta_min, mf.m.delta_max);
    json_t *cov = json_object_get(root, "cov");
    if (!rc && cov) {
        if (json_array_size(cov) != 2)
            rc = uhpc_error_set(UHPC_EKEY, "%s: key \"cov\" must be a 2x2 array", path);
        for (size_t i = 0; !rc && i < 2; i++) {
            json_t *row = json_array_get(cov, i);
            if (json_array_size(row) != 2)
                rc = uhpc_error_set(UHPC_EKEY, "%s: key \"cov\" must be a 2x2 array", path);
            for (size_t j = 0; !rc && j < 2; j++) {
                json_t *v = json_array_get(row, j);
                mf.m.cov[i][j] = json_is_number(v) ? json_number_value(v) : NAN;
            }
        }
    }
    json_decref(root);
    if (!rc)
        *m = mf.m;
    return rc;
}

int uhpc_damage_mapping_save(const char *path, const uhpc_damage_mapping *m)
{
    return uhpc_damage_mapping_save_fit(path, m, NULL);
}

int uhpc_damage_mapping_save_fit(const char *path, const uhpc_damage_mapping *m, void *fit)
{
    json_t *o = json_object();
    json_object_set_new(o, "format", json_string("uhpc-damage-mapping"));
    json_object_set_new(o, "format_version", json_integer(1));
    json_object_set_new(o, "kind", json_string("affine"));
    json_object_set_new(o, "delta0", json_real(m->delta0));
    json_object_set_new(o, "k", json_real(m->k));
    json_object_set_new(o, "x_ref", json_real(m->x_ref));
    if (!isnan(m->delta0_s))
        json_object_set_new(o, "delta0_s", json_real(m->delta0_s));
    if (!isnan(m->k_s))
        json_object_set_new(o, "k_s", json_real(m->k_s));
    json_object_set_new(o, "delta_min", json_real(m->delta_min));
    json_object_set_new(o, "delta_max", json_real(m->delta_max));
    json_object_set_new(o, "include_itz", json_boolean(m->include_itz));
    if (!isnan(m->cov[0][0])) {
        json_t *c =
            json_pack("[[f,f],[f,f]]", m->cov[0][0], m->cov[0][1], m->cov[1][0], m->cov[1][1]);
        json_object_set_new(o, "cov", c);
    }
    if (fit)
        json_object_set_new(o, "fit", (json_t *)fit);
    char *t = json_dumps(o, JSON_INDENT(2) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(12));
    json_decref(o);
    int rc = uhpc_write_file_atomic(path, t, strlen(t));
    free(t);
    return rc;
}

int uhpc_clinker_source(const char *text, double *x)
{
    char *end;
    double v = strtod(text, &end);
    if (end != text && *end == 0) {
        if (!(v >= 0 && v <= 1))
            return uhpc_error_set(UHPC_ERANGE, "clinker ratio %g out of range 0..1", v);
        *x = v;
        return 0;
    }
    size_t n = strlen(text);
    if (n > 5 && !strcmp(text + n - 5, ".json")) {
        json_t *root;
        if (uhpc_cfg_load(text, &root))
            return -1;
        json_t *c = json_object_get(root, "clinker_ratio");
        int rc = 0;
        if (!json_is_number(c))
            rc = uhpc_error_set(UHPC_EKEY, "%s: missing numeric key \"clinker_ratio\"", text);
        else
            *x = json_number_value(c);
        json_decref(root);
        return rc;
    }
    if (n > 4 && !strcmp(text + n - 4, ".csv")) {
        char *data;
        if (uhpc_read_file(text, &data, NULL))
            return -1;
        /* header row names the columns; use the mean of clinker_ratio over all rows */
        char *save = NULL, *line = strtok_r(data, "\n", &save);
        int col = -1, c = 0;
        for (char *p = line; p && *p;) {
            char *comma = strchr(p, ',');
            size_t len = comma ? (size_t)(comma - p) : strcspn(p, "\r");
            if (len == strlen("clinker_ratio") && !strncmp(p, "clinker_ratio", len))
                col = c;
            c++;
            p = comma ? comma + 1 : NULL;
        }
        if (col < 0) {
            free(data);
            return uhpc_error_set(UHPC_EKEY, "%s: no column \"clinker_ratio\" in the header", text);
        }
        double sum = 0;
        int rows = 0, lineno = 1;
        while ((line = strtok_r(NULL, "\n", &save))) {
            lineno++;
            char *p = line;
            for (int k = 0; k < col && p; k++) {
                p = strchr(p, ',');
                if (p)
                    p++;
            }
            char *e;
            double v = p ? strtod(p, &e) : NAN;
            if (!p || e == p || !(v >= 0 && v <= 1)) {
                free(data);
                return uhpc_error_set(UHPC_EFORMAT,
                                      "%s:%d: column clinker_ratio must be a number in 0..1", text,
                                      lineno);
            }
            sum += v;
            rows++;
        }
        free(data);
        if (!rows)
            return uhpc_error_set(UHPC_EFORMAT, "%s: no data rows", text);
        *x = sum / rows;
        return 0;
    }
    return uhpc_error_set(
        UHPC_EINVAL, "clinker source \"%s\": expected a number, segment.json or segment.csv", text);
}

int uhpc_damage_map_apply(uhpc_scene *s, const uhpc_damage_mapping *m, double x_global,
                          uhpc_damage_map_stats *st)
{
    memset(st, 0, sizeof *st);
    st->delta_n_min = INFINITY;
    st->delta_n_max = -INFINITY;
    double sum = 0;
    size_t cnt = 0;
    for (size_t i = 0; i < s->np; i++)
        if (s->phase[i] == UHPC_PHASE_BINDER && isnan(s->clinker[i])) {
            if (isnan(x_global))
                return uhpc_error_set(UHPC_EINVAL,
                                      "binder particle %zu has no local clinker ratio and no "
                                      "global ratio was given (--clinker)",
                                      i);
            st->particles_without_field++;
        }
    for (size_t b = 0; b < s->nb; b++) {
        int t = s->btype[b];
        if (t == UHPC_BOND_AGGREGATE || (t == UHPC_BOND_ITZ && !m->include_itz))
            continue;
        int i = s->bi[b], j = s->bj[b];
        double xs = 0;
        int nx = 0;
        int ends[2] = {i, j};
        for (int e = 0; e < 2; e++) {
            int p = ends[e];
            if (s->phase[p] != UHPC_PHASE_BINDER)
                continue;
            xs += isnan(s->clinker[p]) ? x_global : s->clinker[p];
            nx++;
        }
        if (!nx)
            continue; /* ITZ between two grains: no binder end, keep its delta */
        double x = xs / nx;
        s->delta_n[b] = uhpc_damage_mapping_eval(m, x, 0);
        s->delta_s[b] = uhpc_damage_mapping_eval(m, x, 1);
        st->bonds_set[t]++;
        if (s->delta_n[b] < st->delta_n_min)
            st->delta_n_min = s->delta_n[b];
        if (s->delta_n[b] > st->delta_n_max)
            st->delta_n_max = s->delta_n[b];
        sum += s->delta_n[b];
        cnt++;
    }
    st->delta_n_mean = cnt ? sum / cnt : NAN;
    return 0;
}

int uhpc_damage_mapping_fit(const double *x, const double *delta, const double *w, size_t n,
                            uhpc_damage_mapping *m)
{
    if (n < 2)
        return uhpc_error_set(UHPC_EINVAL,
                              "damage-map fit: %zu specimens, need at least 2 for 2 parameters", n);
    double xm = 0;
    for (size_t i = 0; i < n; i++)
        xm += x[i];
    xm /= n;
    double *xc = malloc(n * sizeof *xc);
    if (!xc)
        return uhpc_error_set(UHPC_ENOMEM, "damage-map fit: out of memory");
    for (size_t i = 0; i < n; i++)
        xc[i] = x[i] - xm;
    double c0, c1, c00, c01, c11, chisq;
    int rc = w ? gsl_fit_wlinear(xc, 1, w, 1, delta, 1, n, &c0, &c1, &c00, &c01, &c11, &chisq)
               : gsl_fit_linear(xc, 1, delta, 1, n, &c0, &c1, &c00, &c01, &c11, &chisq);
    free(xc);
    if (rc)
        return uhpc_error_set(UHPC_EINVAL, "damage-map fit: degenerate data (all x equal?)");
    m->delta0 = c0;
    m->k = c1;
    m->x_ref = xm;
    m->cov[0][0] = c00;
    m->cov[0][1] = m->cov[1][0] = c01;
    m->cov[1][1] = c11;
    return 0;
}
