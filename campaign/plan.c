/* uhpc campaign plan: campaign file -> task folders named by the SHA-256 of their inputs, and the
 * manifest DIR/campaign.json (docs/campaign.md). Everything is checked before the manifest is
 * written; the parameter object of every task goes through uhpc run's own field tables. */
#include "campaign_internal.h"
#include "uhpc/config.h"
#include "uhpc/core.h"
#include "uhpc/scene.h"
#include "uhpc/solver.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define S UHPC_CFG_STRLEN
#define MAX_TASKS 100000

typedef struct {
    char name[S], scene[S], params_file[S], protocol[S], combine[S];
} root_cfg;
typedef struct {
    char scene[S], params_file[S];
} mat_cfg;
typedef struct {
    char specimen[S];
    double dmm, ratio;
} lat_cfg;
typedef struct {
    char key[S];
} axis_cfg;

#define STR(T, k, req, help)                                                                       \
    {                                                                                              \
#k, UHPC_CFG_STRING, req, 0, 0, 0, offsetof(T, k), "", help, UHPC_CFG_SIZE(T, k)           \
    }
#define OBJ(k, help)                                                                               \
    {                                                                                              \
        k, UHPC_CFG_OBJECT, 0, 0, 0, 0, 0, "", help                                                \
    }
static const uhpc_cfg_field root_fields[] = {
    STR(root_cfg, name, 0, "campaign name"),
    STR(root_cfg, scene, 0, "base scene file (relative to the campaign file)"),
    OBJ("lattice", "base scene: a regular bonded lattice"),
    OBJ("pack", "base scene: a uhpc pack recipe, built per task (seed axis)"),
    STR(root_cfg, params_file, 0, "base parameter file (uhpc run --params)"),
    OBJ("params", "inline base parameters, merged over params_file"),
    OBJ("materials", "named materials: scene and/or parameters each"),
    STR(root_cfg, protocol, 1, "static | fatigue | static-then-fatigue"),
    STR(root_cfg, combine, 0, "cross (default) | zip"),
    {"axes", UHPC_CFG_ARRAY, 0, 0, 0, 0, 0, "", "[{key, values}, ...]"},
};
static const uhpc_cfg_field mat_fields[] = {
    STR(mat_cfg, scene, 0, "scene file"),
    OBJ("lattice", "a regular bonded lattice"),
    OBJ("pack", "a uhpc pack recipe"),
    STR(mat_cfg, params_file, 0, "parameter file merged over the base"),
    OBJ("params", "parameters merged over the base (and params_file)"),
};
static const uhpc_cfg_field lat_fields[] = {
    STR(lat_cfg, specimen, 1, "cylinder:D,H or prism:X,Y,Z (mm)"),
    {"particle_diameter_mm", UHPC_CFG_DOUBLE, 0, 0, 1e3, 1, offsetof(lat_cfg, dmm), "mm",
     "particle diameter"},
    {"bond_ratio", UHPC_CFG_DOUBLE, 0, 0, 1, 1, offsetof(lat_cfg, ratio), "",
     "bond diameter / particle diameter"},
};
static const uhpc_cfg_field pack_fields[] = {
    {"args", UHPC_CFG_ARRAY, 1, 0, 0, 0, 0, "",
     "uhpc pack options (strings), without --out/--seed"},
};
static const uhpc_cfg_field axis_fields[] = {
    STR(axis_cfg, key, 0, "material, seed, delta, s_upper, s_lower or a dotted parameter key"),
    {"keys", UHPC_CFG_ARRAY, 0, 0, 0, 0, 0, "",
     "several keys that vary together (values: one array of their values per step)"},
    {"values", UHPC_CFG_ARRAY, 1, 0, 0, 0, 0, "", "the axis values"},
};
#undef STR
#undef OBJ
#define NF(t) (sizeof t / sizeof t[0])

const char *uhpc_campaign_protocol_name(int p)
{
    return p == UHPC_CAMPAIGN_STATIC    ? "static"
           : p == UHPC_CAMPAIGN_FATIGUE ? "fatigue"
                                        : "static-then-fatigue";
}

int uhpc_campaign_protocol_parse(const char *t, int *p)
{
    if (!strcmp(t, "static"))
        *p = UHPC_CAMPAIGN_STATIC;
    else if (!strcmp(t, "fatigue"))
        *p = UHPC_CAMPAIGN_FATIGUE;
    else if (!strcmp(t, "static-then-fatigue"))
        *p = UHPC_CAMPAIGN_STATIC_THEN_FATIGUE;
    else
        return -1;
    return 0;
}

/* a scene source: a file, a lattice spec or a pack recipe */
enum { SRC_NONE = 0, SRC_FILE, SRC_LATTICE, SRC_PACK };
typedef struct {
    int kind;
    char path[PATH_MAX]; /* SRC_FILE: absolute */
    lat_cfg lat;
    const json_t *pack_args;
} scene_src;

typedef struct {
    char name[S];
    scene_src src;
    json_t *params; /* merged over the base */
} material;

/* one key of an axis entry; the keys of a "keys" entry share its group (one index) */
typedef struct {
    char key[S];
    const json_t *values;
    json_t *owned; /* the values of one key of a "keys" entry */
    size_t grp;
} axis;

typedef struct {
    const char *file;
    char base_dir[PATH_MAX];
    char out_dir[PATH_MAX];
    /* scene files made or found in this plan: identity -> file name under DIR/scenes */
    struct {
        char key[65], ident[65], rel[96];
    } scenes[256];
    size_t nscenes;
    char created[256][PATH_MAX]; /* files created here, removed when the plan fails */
    size_t ncreated;
    char standin[PATH_MAX + 64]; /* the scene pack tasks' parameters are checked against */
} plan_ctx;

static void resolve(const plan_ctx *c, const char *p, char *out, size_t n)
{
    if (p[0] == '/')
        snprintf(out, n, "%s", p);
    else
        snprintf(out, n, "%s/%s", c->base_dir, p);
}

static int parse_src(plan_ctx *c, const json_t *obj, const char *scene, const char *where,
                     scene_src *s)
{
    memset(s, 0, sizeof *s);
    const json_t *lat = json_object_get(obj, "lattice"), *pack = json_object_get(obj, "pack");
    int n = (scene[0] != 0) + (lat != NULL) + (pack != NULL);
    if (n > 1)
        return uhpc_error_set(UHPC_EKEY, "%s: %s: give one of \"scene\", \"lattice\", \"pack\"",
                              c->file, where[0] ? where : "top level");
    char w[S + 16];
    if (scene[0]) {
        s->kind = SRC_FILE;
        resolve(c, scene, s->path, sizeof s->path);
        if (!uhpc_file_exists(s->path))
            return uhpc_error_set(UHPC_ENOTFOUND, "%s: key \"%s%sscene\": %s: no such file",
                                  c->file, where, where[0] ? "." : "", s->path);
    } else if (lat) {
        s->kind = SRC_LATTICE;
        s->lat.dmm = 0.48, s->lat.ratio = 1.0;
        snprintf(w, sizeof w, "%s%slattice", where, where[0] ? "." : "");
        if (uhpc_cfg_apply(lat, c->file, w, lat_fields, NF(lat_fields), &s->lat))
            return -1;
        int shape;
        double dims[3];
        if (uhpc_specimen_parse(s->lat.specimen, &shape, dims))
            return uhpc_error_set(UHPC_ERANGE,
                                  "%s: key \"%s.specimen\" = \"%s\": expected cylinder:D,H or "
                                  "prism:X,Y,Z in mm",
                                  c->file, w, s->lat.specimen);
    } else if (pack) {
        s->kind = SRC_PACK;
        snprintf(w, sizeof w, "%s%spack", where, where[0] ? "." : "");
        if (uhpc_cfg_apply(pack, c->file, w, pack_fields, NF(pack_fields), NULL))
            return -1;
        s->pack_args = json_object_get(pack, "args");
        size_t i;
        json_t *v;
        json_array_foreach(s->pack_args, i, v)
        {
            const char *a = json_string_value(v);
            if (!a)
                return uhpc_error_set(UHPC_EKEY, "%s: key \"%s.args[%zu]\" must be a string",
                                      c->file, w, i);
            if (!strcmp(a, "--out") || !strcmp(a, "--seed") || !strncmp(a, "--out=", 6) ||
                !strncmp(a, "--seed=", 7))
                return uhpc_error_set(UHPC_EKEY,
                                      "%s: key \"%s.args[%zu]\" = \"%s\": the campaign sets --out "
                                      "and --seed (seed axis)",
                                      c->file, w, i, a);
        }
    }
    return 0;
}

static json_t *load_params(plan_ctx *c, const char *file_key, const json_t *inline_obj)
{
    json_t *p = NULL;
    if (file_key[0]) {
        char path[PATH_MAX];
        resolve(c, file_key, path, sizeof path);
        if (uhpc_cfg_load(path, &p))
            return NULL;
    } else {
        p = json_object();
    }
    if (inline_obj && uhpc_cfg_merge(p, inline_obj)) {
        json_decref(p);
        return NULL;
    }
    return p;
}

static int add_created(plan_ctx *c, const char *path)
{
    if (c->ncreated < sizeof c->created / sizeof c->created[0])
        snprintf(c->created[c->ncreated++], PATH_MAX, "%s", path);
    return 0;
}

static char *canonical(const json_t *j)
{
    return json_dumps(j, JSON_SORT_KEYS | JSON_COMPACT | JSON_REAL_PRECISION(17) | JSON_ENCODE_ANY);
}

/* The scene file of a file or lattice source under DIR/scenes (made once, kept across plans so
 * that checkpoints, which record the scene's sha256, stay valid). *ident gets the identity that
 * enters the task hash: the file's sha256, or the hash of the lattice spec. */
static int scene_file(plan_ctx *c, const scene_src *s, char rel[96], char ident[65])
{
    char key[2 * PATH_MAX];
    if (s->kind == SRC_FILE)
        snprintf(key, sizeof key, "file:%s", s->path);
    else
        snprintf(key, sizeof key, "lattice:%s:%.17g:%.17g", s->lat.specimen, s->lat.dmm,
                 s->lat.ratio);
    char kh[65];
    uhpc_sha256_buf(key, strlen(key), kh);
    for (size_t k = 0; k < c->nscenes; k++)
        if (!strcmp(c->scenes[k].key, kh)) {
            memcpy(rel, c->scenes[k].rel, 96);
            memcpy(ident, c->scenes[k].ident, 65);
            return 0;
        }
    char dst[PATH_MAX + 128], dir[PATH_MAX + 16];
    snprintf(dir, sizeof dir, "%s/scenes", c->out_dir);
    if (uhpc_mkdir_p(dir))
        return -1;
    if (s->kind == SRC_FILE) {
        if (uhpc_sha256_file(s->path, ident))
            return -1;
        snprintf(rel, 96, "scenes/%.16s.h5", ident);
        snprintf(dst, sizeof dst, "%s/%s", c->out_dir, rel);
        if (!uhpc_file_exists(dst)) {
            /* a hard link where the file system allows it, else a copy */
            if (link(s->path, dst) == 0) {
                add_created(c, dst);
            } else {
                char *buf = NULL;
                size_t n = 0;
                int bad = uhpc_read_file(s->path, &buf, &n) || uhpc_write_file_atomic(dst, buf, n);
                free(buf);
                if (bad)
                    return -1;
                add_created(c, dst);
            }
        }
    } else {
        memcpy(ident, kh, 65);
        snprintf(rel, 96, "scenes/lattice-%.16s.h5", kh);
        snprintf(dst, sizeof dst, "%s/%s", c->out_dir, rel);
        if (!uhpc_file_exists(dst)) {
            uhpc_scene sc;
            uhpc_lattice_spec sp = {0};
            uhpc_specimen_parse(s->lat.specimen, &sp.shape, sp.dims);
            sp.diameter = s->lat.dmm * 1e-3;
            sp.bond_ratio = s->lat.ratio;
            if (uhpc_scene_lattice(&sc, &sp)) {
                uhpc_scene_free(&sc);
                return -1;
            }
            snprintf(sc.created_by, sizeof sc.created_by, "uhpc campaign plan %s", uhpc_version());
            int bad = uhpc_scene_write(&sc, dst);
            uhpc_scene_free(&sc);
            if (bad)
                return -1;
            add_created(c, dst);
        }
    }
    if (c->nscenes < sizeof c->scenes / sizeof c->scenes[0]) {
        memcpy(c->scenes[c->nscenes].key, kh, 65);
        memcpy(c->scenes[c->nscenes].ident, ident, 65);
        memcpy(c->scenes[c->nscenes].rel, rel, 96);
        c->nscenes++;
    }
    return 0;
}

/* A pack task's scene is built when it runs; its parameters are checked now against a small
 * lattice (the field tables, value ranges and bond-law checks: what does not depend on the
 * packing), removed when the plan ends. */
static int standin_scene(plan_ctx *c)
{
    if (c->standin[0])
        return 0;
    char dir[PATH_MAX + 16];
    snprintf(dir, sizeof dir, "%s/scenes", c->out_dir);
    if (uhpc_mkdir_p(dir))
        return -1;
    uhpc_scene sc;
    uhpc_lattice_spec sp = {0};
    uhpc_specimen_parse("prism:1.44,1.44,2.88", &sp.shape, sp.dims);
    sp.diameter = 0.48e-3;
    sp.bond_ratio = 1.0;
    char path[PATH_MAX + 64];
    snprintf(path, sizeof path, "%s/.params-check.h5", dir);
    int bad = uhpc_scene_lattice(&sc, &sp) || uhpc_scene_write(&sc, path);
    uhpc_scene_free(&sc);
    if (bad)
        return -1;
    snprintf(c->standin, sizeof c->standin, "%s", path);
    return 0;
}

static int check_axis(plan_ctx *c, const axis *a, size_t ia, material *mats, size_t nmat)
{
    size_t i;
    json_t *v;
    if (json_array_size(a->values) == 0)
        return uhpc_error_set(UHPC_EKEY, "%s: key \"axes[%zu].values\" is empty", c->file, ia);
    json_array_foreach(a->values, i, v)
    {
        if (!strcmp(a->key, "material")) {
            const char *m = json_string_value(v);
            size_t k = 0;
            while (m && k < nmat && strcmp(mats[k].name, m))
                k++;
            if (!m || k == nmat)
                return uhpc_error_set(UHPC_EKEY,
                                      "%s: key \"axes[%zu].values[%zu]\": expected the name of "
                                      "an entry of \"materials\"",
                                      c->file, ia, i);
        } else if (!strcmp(a->key, "seed")) {
            if (!json_is_integer(v) || json_integer_value(v) < 0)
                return uhpc_error_set(UHPC_EKEY,
                                      "%s: key \"axes[%zu].values[%zu]\" (seed) must be an "
                                      "integer >= 0",
                                      c->file, ia, i);
        } else if (!strcmp(a->key, "delta") || !strcmp(a->key, "s_upper") ||
                   !strcmp(a->key, "s_lower")) {
            if (!json_is_number(v))
                return uhpc_error_set(UHPC_EKEY,
                                      "%s: key \"axes[%zu].values[%zu]\" (%s) must be a number",
                                      c->file, ia, i, a->key);
        }
    }
    return 0;
}

/* apply one axis value to a task's parameters */
static int apply_axis(const char *key, const json_t *v, json_t *params)
{
    if (!strcmp(key, "material") || !strcmp(key, "seed"))
        return 0;
    if (!strcmp(key, "delta")) {
        /* delta_n = delta_s = v on every bond type (paper Table 5) */
        for (int k = 0; k < UHPC_NBONDTYPES; k++) {
            char kk[64];
            snprintf(kk, sizeof kk, "bond.%s.delta_n", uhpc_bond_type_names[k]);
            if (uhpc_cfg_set_dotted_value(params, kk, json_deep_copy(v), "axis delta"))
                return -1;
            snprintf(kk, sizeof kk, "bond.%s.delta_s", uhpc_bond_type_names[k]);
            if (uhpc_cfg_set_dotted_value(params, kk, json_deep_copy(v), "axis delta"))
                return -1;
        }
        return 0;
    }
    char full[S + 16];
    if (!strcmp(key, "s_upper") || !strcmp(key, "s_lower"))
        snprintf(full, sizeof full, "fatigue.%s", key);
    else
        snprintf(full, sizeof full, "%s", key);
    return uhpc_cfg_set_dotted_value(params, full, json_deep_copy(v), "axis");
}

static void cleanup_created(plan_ctx *c)
{
    for (size_t k = 0; k < c->ncreated; k++)
        unlink(c->created[k]);
}

int uhpc_campaign_plan(const char *file, const char *dir, size_t *ntasks)
{
    plan_ctx *c = calloc(1, sizeof *c);
    json_t *root = NULL, *base = NULL, *tasks = NULL, *man = NULL, *keys = NULL;
    json_t **tparams = NULL;
    material *mats = NULL;
    axis *axes = NULL;
    size_t nmat = 0, nax = 0, nt = 0, count = 1;
    int rc = -1, made_dir = 0;
    if (!c)
        return uhpc_error_set(UHPC_ENOMEM, "out of memory");
    c->file = file;
    if (ntasks)
        *ntasks = 0;
    if (uhpc_cfg_load(file, &root))
        goto fail;
    char rp[PATH_MAX];
    if (!realpath(file, rp)) {
        uhpc_error_set(UHPC_EIO, "%s: %s", file, strerror(errno));
        goto fail;
    }
    char *sl = strrchr(rp, '/');
    snprintf(c->base_dir, sizeof c->base_dir, "%.*s", (int)(sl - rp), rp);
    if (!c->base_dir[0])
        snprintf(c->base_dir, sizeof c->base_dir, "/");

    root_cfg rc_ = {.combine = "cross"};
    if (uhpc_cfg_apply(root, file, "", root_fields, NF(root_fields), &rc_))
        goto fail;
    int protocol;
    if (uhpc_campaign_protocol_parse(rc_.protocol, &protocol)) {
        uhpc_error_set(UHPC_EKEY,
                       "%s: key \"protocol\" = \"%s\": expected static, fatigue or "
                       "static-then-fatigue",
                       file, rc_.protocol);
        goto fail;
    }
    int zip = 0;
    if (!strcmp(rc_.combine, "zip"))
        zip = 1;
    else if (strcmp(rc_.combine, "cross")) {
        uhpc_error_set(UHPC_EKEY, "%s: key \"combine\" = \"%s\": expected cross or zip", file,
                       rc_.combine);
        goto fail;
    }
    scene_src base_src;
    if (parse_src(c, root, rc_.scene, "", &base_src))
        goto fail;
    if (!(base = load_params(c, rc_.params_file, json_object_get(root, "params"))))
        goto fail;

    /* materials */
    const json_t *mo = json_object_get(root, "materials");
    mats = calloc(json_object_size(mo) + 1, sizeof *mats);
    if (!mats) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory");
        goto fail;
    }
    if (mo) {
        const char *name;
        json_t *val;
        json_object_foreach((json_t *)mo, name, val)
        {
            material *m = &mats[nmat];
            char where[S + 16];
            snprintf(where, sizeof where, "materials.%s", name);
            snprintf(m->name, sizeof m->name, "%s", name);
            mat_cfg mc = {0};
            if (uhpc_cfg_apply(val, file, where, mat_fields, NF(mat_fields), &mc) ||
                parse_src(c, val, mc.scene, where, &m->src))
                goto fail;
            nmat++;
            if (!(m->params = load_params(c, mc.params_file, json_object_get(val, "params"))))
                goto fail;
        }
    }

    /* axes */
    const json_t *ao = json_object_get(root, "axes");
    axes = calloc(json_array_size(ao) + 1, sizeof *axes);
    keys = json_array();
    if (!axes || !keys) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory");
        goto fail;
    }
    size_t ngrp = 0, glen[64];
    if (ao) {
        size_t i;
        json_t *v;
        /* every key of a "keys" entry is an axis of its own in the manifest and the table */
        size_t nkeys = 0;
        json_array_foreach(ao, i, v)
        {
            const json_t *ks = json_is_object(v) ? json_object_get(v, "keys") : NULL;
            nkeys += json_is_array(ks) ? json_array_size(ks) : 1;
        }
        axis *ax2 = realloc(axes, (nkeys + 1) * sizeof *axes);
        if (!ax2) {
            uhpc_error_set(UHPC_ENOMEM, "out of memory");
            goto fail;
        }
        axes = ax2;
        memset(axes, 0, (nkeys + 1) * sizeof *axes);
        json_array_foreach(ao, i, v)
        {
            char where[32];
            snprintf(where, sizeof where, "axes[%zu]", i);
            axis_cfg ac = {""};
            if (uhpc_cfg_apply(v, file, where, axis_fields, NF(axis_fields), &ac))
                goto fail;
            const json_t *ks = json_object_get(v, "keys"), *vals = json_object_get(v, "values");
            if ((ac.key[0] != 0) == (ks != NULL)) {
                uhpc_error_set(UHPC_EKEY,
                               "%s: %s: give \"key\" (one axis) or \"keys\" (axes "
                               "that vary together)",
                               file, where);
                goto fail;
            }
            if (ngrp == 64) {
                uhpc_error_set(UHPC_ERANGE, "%s: more than 64 axes", file);
                goto fail;
            }
            size_t nk = ks ? json_array_size(ks) : 1, len = json_array_size(vals);
            if (ks && nk == 0) {
                uhpc_error_set(UHPC_EKEY, "%s: key \"%s.keys\" is empty", file, where);
                goto fail;
            }
            for (size_t j = 0; j < nk; j++) {
                axis *a = &axes[nax];
                const char *kj = ks ? json_string_value(json_array_get(ks, j)) : ac.key;
                if (!kj || !kj[0] || strlen(kj) >= S) {
                    uhpc_error_set(UHPC_EKEY,
                                   "%s: key \"%s.keys[%zu]\" must be a non-empty "
                                   "string",
                                   file, where, j);
                    goto fail;
                }
                for (size_t k = 0; k < nax; k++)
                    if (!strcmp(axes[k].key, kj)) {
                        uhpc_error_set(UHPC_EKEY, "%s: key \"%s\" of axes[%zu] repeats axis %zu",
                                       file, kj, i, k);
                        goto fail;
                    }
                snprintf(a->key, S, "%s", kj);
                a->grp = ngrp;
                if (ks) {
                    /* column j of the value rows */
                    if (!(a->owned = json_array())) {
                        uhpc_error_set(UHPC_ENOMEM, "out of memory");
                        goto fail;
                    }
                    size_t r;
                    json_t *row;
                    json_array_foreach(vals, r, row)
                    {
                        if (!json_is_array(row) || json_array_size(row) != nk) {
                            uhpc_error_set(UHPC_EKEY,
                                           "%s: key \"%s.values[%zu]\": expected an array of %zu "
                                           "values (one per key of \"keys\")",
                                           file, where, r, nk);
                            nax++;
                            goto fail;
                        }
                        json_array_append(a->owned, json_array_get(row, j));
                    }
                    a->values = a->owned;
                } else {
                    a->values = vals;
                }
                nax++;
                if (check_axis(c, a, i, mats, nmat))
                    goto fail;
                json_array_append_new(keys, json_string(kj));
            }
            if (zip && ngrp > 0 && len != glen[0]) {
                uhpc_error_set(UHPC_EKEY,
                               "%s: \"combine\": \"zip\" needs axes of one length: axes[%zu] (%s) "
                               "has %zu values, axes[0] (%s) %zu",
                               file, i, axes[nax - 1].key, len, axes[0].key, glen[0]);
                goto fail;
            }
            glen[ngrp++] = len;
            count = zip ? len : count * len;
            if (count > MAX_TASKS) {
                uhpc_error_set(UHPC_ERANGE, "%s: the axes make more than %d tasks", file,
                               MAX_TASKS);
                goto fail;
            }
        }
    }
    int has_mat_axis = 0;
    for (size_t k = 0; k < nax; k++)
        has_mat_axis |= !strcmp(axes[k].key, "material");
    if (nmat && !has_mat_axis) {
        uhpc_error_set(UHPC_EKEY, "%s: \"materials\" is given but no axis has key \"material\"",
                       file);
        goto fail;
    }

    /* output directory: new, or a previous plan's (its finished tasks are kept) */
    char man_path[PATH_MAX + 32];
    snprintf(man_path, sizeof man_path, "%s/campaign.json", dir);
    struct stat st;
    if (stat(dir, &st) == 0) {
        if (!S_ISDIR(st.st_mode)) {
            uhpc_error_set(UHPC_EINVAL, "--out %s: exists and is not a directory", dir);
            goto fail;
        }
        if (!uhpc_file_exists(man_path) && rmdir(dir) != 0) {
            uhpc_error_set(UHPC_EINVAL,
                           "--out %s: a non-empty directory without campaign.json (give a new "
                           "directory or a campaign's)",
                           dir);
            goto fail;
        }
    }
    if (stat(dir, &st) != 0) {
        if (uhpc_mkdir_p(dir))
            goto fail;
        made_dir = 1;
    }
    if (!realpath(dir, c->out_dir)) {
        uhpc_error_set(UHPC_EIO, "%s: %s", dir, strerror(errno));
        goto fail;
    }

    /* expand */
    tasks = json_array();
    tparams = calloc(count, sizeof *tparams);
    if (!tasks || !tparams) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory");
        goto fail;
    }
    for (size_t t = 0; t < count; t++) {
        size_t gidx[64] = {0}, rem = t;
        /* cross: the last axis varies fastest */
        for (size_t g = ngrp; g-- > 0;) {
            gidx[g] = zip ? t : rem % glen[g];
            if (!zip)
                rem /= glen[g];
        }
#define idx_of(k) gidx[axes[k].grp]
        json_t *p = json_deep_copy(base), *av = json_object();
        const material *m = NULL;
        long long seed = -1;
        tparams[t] = p;
        for (size_t k = 0; k < nax; k++) {
            const json_t *v = json_array_get(axes[k].values, idx_of(k));
            json_object_set_new(av, axes[k].key, json_deep_copy(v));
            if (!strcmp(axes[k].key, "material")) {
                for (size_t q = 0; q < nmat; q++)
                    if (!strcmp(mats[q].name, json_string_value(v)))
                        m = &mats[q];
            } else if (!strcmp(axes[k].key, "seed")) {
                seed = (long long)json_integer_value(v);
            }
        }
        if (m) {
            uhpc_cfg_merge(p, m->params);
            json_object_set_new(p, "material", json_string(m->name));
        }
        for (size_t k = 0; k < nax; k++)
            if (apply_axis(axes[k].key, json_array_get(axes[k].values, idx_of(k)), p)) {
                json_decref(av);
                goto fail;
            }
        const scene_src *src = m && m->src.kind ? &m->src : &base_src;
        char label[S + 64];
        snprintf(label, sizeof label, "%s: task %zu", file, t);
        if (src->kind == SRC_NONE) {
            uhpc_error_set(UHPC_EKEY, "%s: no scene (give \"scene\", \"lattice\" or \"pack\"%s)",
                           label, m ? ", at the top level or in the material" : "");
            json_decref(av);
            goto fail;
        }
        if (seed >= 0 && src->kind != SRC_PACK) {
            uhpc_error_set(UHPC_EKEY,
                           "%s: the seed axis needs a \"pack\" recipe (a scene file or lattice "
                           "has no seed)",
                           label);
            json_decref(av);
            goto fail;
        }
        /* a relative fatigue.reference_results is relative to the campaign file */
        json_t *fo = json_object_get(p, "fatigue");
        json_t *rr = fo ? json_object_get(fo, "reference_results") : NULL;
        if (rr && json_is_string(rr) && json_string_value(rr)[0] != '/') {
            char ab[PATH_MAX];
            resolve(c, json_string_value(rr), ab, sizeof ab);
            json_object_set_new(fo, "reference_results", json_string(ab));
        }
        json_t *rs = fo ? json_object_get(fo, "reference_strength") : NULL;
        int ref_static = rs && json_is_string(rs) && !strcmp(json_string_value(rs), "static");
        /* static-then-fatigue is the static reference: its fatigue stage cycles at the
         * strength of the task's own static.h5; the key would contradict reference_results */
        if (ref_static && protocol == UHPC_CAMPAIGN_STATIC_THEN_FATIGUE)
            json_object_del(fo, "reference_strength");
        if (protocol == UHPC_CAMPAIGN_FATIGUE &&
            !(fo && (json_object_get(fo, "reference_strength_pa") ||
                     json_object_get(fo, "reference_results") || ref_static))) {
            uhpc_error_set(UHPC_EKEY,
                           "%s: protocol fatigue needs fatigue.reference_strength_pa, "
                           "fatigue.reference_results or fatigue.reference_strength = \"static\" "
                           "(or use static-then-fatigue)",
                           label);
            json_decref(av);
            goto fail;
        }
        json_t *ident = json_object();
        char rel[96] = "", sid[65] = "";
        json_t *task = json_object();
        if (src->kind == SRC_PACK) {
            json_object_set_new(ident, "pack", json_deep_copy(src->pack_args));
            json_object_set_new(ident, "seed", json_integer(seed));
            json_object_set_new(task, "pack",
                                json_pack("{s:O,s:I}", "args", src->pack_args, "seed",
                                          (json_int_t)(seed >= 0 ? seed : 0)));
            if (standin_scene(c) ||
                uhpc_params_check(c->standin, p, label, protocol == UHPC_CAMPAIGN_FATIGUE)) {
                json_decref(av), json_decref(ident), json_decref(task);
                goto fail;
            }
        } else {
            if (scene_file(c, src, rel, sid)) {
                json_decref(av), json_decref(ident), json_decref(task);
                goto fail;
            }
            char sp[PATH_MAX + 128];
            snprintf(sp, sizeof sp, "%s/%s", c->out_dir, rel);
            if (uhpc_params_check(sp, p, label, protocol == UHPC_CAMPAIGN_FATIGUE ? 1 : 0)) {
                json_decref(av), json_decref(ident), json_decref(task);
                goto fail;
            }
            json_object_set_new(ident, "scene_sha256", json_string(sid));
        }
        json_object_set_new(ident, "params", json_deep_copy(p));
        json_object_set_new(ident, "protocol", json_string(uhpc_campaign_protocol_name(protocol)));
        char *txt = canonical(ident);
        json_decref(ident);
        char id[65];
        uhpc_sha256_buf(txt, strlen(txt), id);
        free(txt);
        char tdir[64];
        snprintf(tdir, sizeof tdir, "tasks/%.16s", id);
        json_object_set_new(task, "index", json_integer((json_int_t)t));
        json_object_set_new(task, "id", json_string(id));
        json_object_set_new(task, "dir", json_string(tdir));
        json_object_set_new(task, "axes", av);
        json_object_set_new(task, "protocol", json_string(uhpc_campaign_protocol_name(protocol)));
        if (src->kind == SRC_PACK) {
            /* one scene per recipe and seed, shared by the tasks that differ only in their
             * parameters; built by the first task that runs */
            json_t *pid = json_pack("{s:O,s:I}", "args", src->pack_args, "seed",
                                    (json_int_t)(seed >= 0 ? seed : 0));
            char *pt = pid ? canonical(pid) : NULL;
            if (pid)
                json_decref(pid);
            if (!pt) {
                uhpc_error_set(UHPC_ENOMEM, "out of memory");
                json_decref(task);
                goto fail;
            }
            char ph[65], r2[128];
            uhpc_sha256_buf(pt, strlen(pt), ph);
            free(pt);
            snprintf(r2, sizeof r2, "../../scenes/pack-%.16s.h5", ph);
            json_object_set_new(task, "scene", json_string(r2));
        } else {
            char r2[128];
            snprintf(r2, sizeof r2, "../../%s", rel);
            json_object_set_new(task, "scene", json_string(r2));
        }
        for (size_t q = 0; q < json_array_size(tasks); q++)
            if (!strcmp(json_string_value(json_object_get(json_array_get(tasks, q), "id")), id)) {
                uhpc_error_set(UHPC_EKEY,
                               "%s: tasks %zu and %zu have the same inputs (an axis that changes "
                               "nothing?)",
                               file, q, t);
                json_decref(task);
                goto fail;
            }
        json_array_append_new(tasks, task);
        nt++;
    }

    /* everything checked: write the task folders, then the manifest */
    for (size_t t = 0; t < nt; t++) {
        const json_t *task = json_array_get(tasks, t);
        char td[PATH_MAX + 64], pp[PATH_MAX + 96];
        snprintf(td, sizeof td, "%s/%s", c->out_dir,
                 json_string_value(json_object_get(task, "dir")));
        if (uhpc_mkdir_p(td))
            goto fail;
        snprintf(pp, sizeof pp, "%s/params.json", td);
        char *txt =
            json_dumps(tparams[t], JSON_INDENT(2) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(17));
        if (!txt) {
            uhpc_error_set(UHPC_ENOMEM, "out of memory");
            goto fail;
        }
        size_t L = strlen(txt);
        txt[L] = 0;
        char *nl = malloc(L + 2);
        if (!nl) {
            free(txt);
            uhpc_error_set(UHPC_ENOMEM, "out of memory");
            goto fail;
        }
        memcpy(nl, txt, L);
        nl[L] = '\n', nl[L + 1] = 0;
        free(txt);
        int bad = uhpc_write_file_atomic(pp, nl, L + 1);
        free(nl);
        if (bad)
            goto fail;
    }
    man = json_object();
    json_object_set_new(man, "format", json_string(UHPC_CAMPAIGN_FORMAT));
    json_object_set_new(man, "format_version", json_integer(UHPC_CAMPAIGN_FORMAT_VERSION));
    json_object_set_new(man, "name", json_string(rc_.name));
    json_object_set_new(man, "source", json_string(rp));
    json_object_set_new(man, "source_dir", json_string(c->base_dir));
    json_object_set_new(man, "uhpc_version", json_string(uhpc_version()));
    json_object_set_new(man, "protocol", json_string(uhpc_campaign_protocol_name(protocol)));
    json_object_set_new(man, "combine", json_string(zip ? "zip" : "cross"));
    json_object_set_new(man, "axes", keys);
    keys = NULL;
    json_object_set_new(man, "tasks", tasks);
    tasks = NULL;
    char *mt = json_dumps(man, JSON_INDENT(1) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(17));
    if (!mt) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory");
        goto fail;
    }
    int bad = uhpc_write_file_atomic(man_path, mt, strlen(mt));
    free(mt);
    if (bad)
        goto fail;
    if (ntasks)
        *ntasks = nt;
    rc = 0;
fail:
    if (c->standin[0])
        unlink(c->standin);
    if (rc) {
        cleanup_created(c);
        if (made_dir) {
            char sd[PATH_MAX + 16];
            snprintf(sd, sizeof sd, "%s/scenes", dir);
            rmdir(sd);
            rmdir(dir);
        }
    }
    for (size_t k = 0; k < nmat; k++)
        if (mats[k].params)
            json_decref(mats[k].params);
    if (tparams)
        for (size_t t = 0; t < count; t++)
            if (tparams[t])
                json_decref(tparams[t]);
    free(tparams);
    free(mats);
    for (size_t k = 0; axes && k < nax; k++)
        if (axes[k].owned)
            json_decref(axes[k].owned);
    free(axes);
    if (root)
        json_decref(root);
    if (base)
        json_decref(base);
    if (tasks)
        json_decref(tasks);
    if (man)
        json_decref(man);
    if (keys)
        json_decref(keys);
    free(c);
    return rc;
}
