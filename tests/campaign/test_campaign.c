/* campaign library: plan expansion (crossed, zipped, linked keys), task names by the SHA-256 of
 * their inputs (stable under reordering and renaming, changed by every input), the manifest read
 * back, task states from the task folders (pending, resumable, running, done, failed, and a failed
 * task left alone unless retried), and the collected rows from results files written here with
 * known values. Nothing here runs the solver: plan builds a 54-particle lattice scene at most. */
#include "test_util.h"
#include "campaign_internal.h"
#include "uhpc/campaign.h"
#include "uhpc/config.h"
#include "uhpc/core.h"
#include "uhpc/h5util.h"

#include <fcntl.h>
#include <hdf5.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#define LAT "\"lattice\": {\"specimen\": \"prism:1.44,1.44,2.88\", \"particle_diameter_mm\": 0.48}"
#define PARAMS                                                                                     \
    "\"params\": {\"damping\": 0.3, \"static\": {\"platen_speed\": 0.5, \"max_strain\": 0.004}, "  \
    "\"fatigue\": {\"cycle_period_s\": 4e-5, \"max_cycles\": 4}}"

static void put(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
}

static void rmrf(const char *path)
{
    char cmd[1200];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", path);
    assert_int_equal(system(cmd), 0);
}

/* write campaign JSON to tmp/NAME.json and plan it into tmp/NAME (removed first); returns the
 * plan's return code, *n its task count */
static int plan(const char *name, const char *json, size_t *n, char *dir, size_t dn)
{
    char file[512];
    snprintf(file, sizeof file, "%s/%s.json", tu_tmpdir(), name);
    snprintf(dir, dn, "%s/%s", tu_tmpdir(), name);
    rmrf(dir);
    put(file, json);
    uhpc_error_clear();
    return uhpc_campaign_plan(file, dir, n);
}

/* task i of DIR/campaign.json */
static const json_t *task_of(const uhpc_cmanifest *m, size_t i)
{
    return json_array_get(m->tasks, i);
}

static json_t *task_params(const uhpc_cmanifest *m, size_t i)
{
    char p[8192];
    uhpc_ctask_path(m, task_of(m, i), "params.json", p, sizeof p);
    json_error_t je;
    json_t *j = json_load_file(p, 0, &je);
    assert_non_null(j);
    return j;
}

static double dotted(const json_t *j, const char *a, const char *b, const char *c)
{
    const json_t *v = json_object_get(j, a);
    if (b)
        v = json_object_get(v, b);
    if (c)
        v = json_object_get(v, c);
    assert_true(json_is_number(v));
    return json_number_value(v);
}

static double axis_val(const uhpc_cmanifest *m, size_t i, const char *key)
{
    const json_t *v = json_object_get(json_object_get(task_of(m, i), "axes"), key);
    assert_true(json_is_number(v));
    return json_number_value(v);
}

/* plan JSON into tmp/NAME, which must succeed, and load its manifest; returns the task count */
static size_t plan_load(const char *name, const char *json, uhpc_cmanifest *m, char *dir, size_t dn)
{
    size_t n = 0;
    if (plan(name, json, &n, dir, dn) != 0)
        fail_msg("plan %s: %s", name, uhpc_error_message());
    assert_int_equal(uhpc_cmanifest_load(dir, m), 0);
    return n;
}

/* plan JSON into tmp/NAME: refused with a message containing msg, nothing left behind */
static void plan_refused(const char *name, const char *json, const char *msg)
{
    char dir[512];
    size_t n = 0;
    assert_int_equal(plan(name, json, &n, dir, sizeof dir), -1);
    if (!strstr(uhpc_error_message(), msg))
        fail_msg("plan %s: \"%s\", expected \"%s\"", name, uhpc_error_message(), msg);
    assert_int_equal(access(dir, F_OK), -1);
}

/* task i's file NAME written with text */
static void put_task(const uhpc_cmanifest *m, size_t i, const char *name, const char *text)
{
    char p[8192];
    uhpc_ctask_path(m, task_of(m, i), name, p, sizeof p);
    put(p, text);
}

static void test_cross(void **st)
{
    (void)st;
    char dir[512];
    uhpc_cmanifest m;
    assert_int_equal(plan_load("cx",
                               "{" LAT ", " PARAMS ", \"protocol\": \"static-then-fatigue\", "
                               "\"axes\": [{\"key\": \"delta\", \"values\": [1, 3]}, "
                               "{\"key\": \"s_upper\", \"values\": [0.7, 0.8, 0.9]}]}",
                               &m, dir, sizeof dir),
                     6);
    assert_int_equal(m.n, 6);
    assert_int_equal(json_array_size(m.axis_keys), 2);
    assert_string_equal(json_string_value(json_array_get(m.axis_keys, 0)), "delta");
    assert_string_equal(json_string_value(json_array_get(m.axis_keys, 1)), "s_upper");
    /* the last axis varies fastest */
    static const double d[6] = {1, 1, 1, 3, 3, 3}, su[6] = {0.7, 0.8, 0.9, 0.7, 0.8, 0.9};
    for (size_t i = 0; i < 6; i++) {
        assert_true(axis_val(&m, i, "delta") == d[i]);
        assert_true(axis_val(&m, i, "s_upper") == su[i]);
        json_t *p = task_params(&m, i);
        /* delta: delta_n = delta_s of every bond type; s_upper: fatigue.s_upper */
        assert_true(dotted(p, "bond", "binder", "delta_n") == d[i]);
        assert_true(dotted(p, "bond", "itz", "delta_s") == d[i]);
        assert_true(dotted(p, "bond", "aggregate", "delta_n") == d[i]);
        assert_true(dotted(p, "fatigue", "s_upper", NULL) == su[i]);
        /* the base parameters are kept */
        assert_true(dotted(p, "damping", NULL, NULL) == 0.3);
        assert_true(dotted(p, "fatigue", "max_cycles", NULL) == 4);
        json_decref(p);
        assert_int_equal(uhpc_ctask_protocol(task_of(&m, i)), UHPC_CAMPAIGN_STATIC_THEN_FATIGUE);
    }
    uhpc_cmanifest_free(&m);
}

static void test_zip_and_keys(void **st)
{
    (void)st;
    char dir[512];
    uhpc_cmanifest m;
    assert_int_equal(plan_load("zp",
                               "{" LAT ", " PARAMS ", \"protocol\": \"static\", \"combine\": "
                               "\"zip\", \"axes\": [{\"key\": \"delta\", \"values\": [1, 3]}, "
                               "{\"key\": \"s_upper\", \"values\": [0.7, 0.9]}]}",
                               &m, dir, sizeof dir),
                     2);
    assert_true(axis_val(&m, 0, "delta") == 1 && axis_val(&m, 0, "s_upper") == 0.7);
    assert_true(axis_val(&m, 1, "delta") == 3 && axis_val(&m, 1, "s_upper") == 0.9);
    uhpc_cmanifest_free(&m);

    /* zip needs axes of one length; nothing is left behind */
    plan_refused("zb",
                 "{" LAT ", \"protocol\": \"static\", \"combine\": \"zip\", "
                 "\"axes\": [{\"key\": \"delta\", \"values\": [1, 3]}, "
                 "{\"key\": \"s_upper\", \"values\": [0.7]}]}",
                 "\"zip\" needs axes of one length");

    /* "keys": two keys that vary together, crossed with a third axis */
    assert_int_equal(plan_load("ky",
                               "{" LAT ", " PARAMS ", \"protocol\": \"static\", \"axes\": "
                               "[{\"keys\": [\"delta\", \"s_upper\"], \"values\": [[1, 0.7], [3, "
                               "0.9]]}, {\"key\": \"damping\", \"values\": [0.2, 0.3]}]}",
                               &m, dir, sizeof dir),
                     4);
    assert_int_equal(json_array_size(m.axis_keys), 3);
    assert_string_equal(json_string_value(json_array_get(m.axis_keys, 2)), "damping");
    static const double d[4] = {1, 1, 3, 3}, su[4] = {0.7, 0.7, 0.9, 0.9},
                        dm[4] = {0.2, 0.3, 0.2, 0.3};
    for (size_t i = 0; i < 4; i++) {
        assert_true(axis_val(&m, i, "delta") == d[i] && axis_val(&m, i, "s_upper") == su[i] &&
                    axis_val(&m, i, "damping") == dm[i]);
        json_t *p = task_params(&m, i);
        assert_true(dotted(p, "damping", NULL, NULL) == dm[i]);
        assert_true(dotted(p, "bond", "binder", "delta_n") == d[i]);
        json_decref(p);
    }
    uhpc_cmanifest_free(&m);
    /* a row of the wrong length, both "key" and "keys", a key repeated across entries */
    plan_refused("kb",
                 "{" LAT ", \"protocol\": \"static\", \"axes\": [{\"keys\": "
                 "[\"delta\", \"s_upper\"], \"values\": [[1, 0.7], [3]]}]}",
                 "axes[0].values[1]\": expected an array of 2");
    plan_refused("kb",
                 "{" LAT ", \"protocol\": \"static\", \"axes\": [{\"key\": "
                 "\"delta\", \"keys\": [\"s_upper\"], \"values\": [[1]]}]}",
                 "give \"key\" (one axis) or \"keys\"");
    plan_refused("kb",
                 "{" LAT ", \"protocol\": \"static\", \"axes\": [{\"keys\": "
                 "[\"delta\", \"damping\"], \"values\": [[1, 0.2]]}, {\"key\": "
                 "\"damping\", \"values\": [0.3]}]}",
                 "key \"damping\" of axes[1] repeats axis 1");
    /* each value of a "keys" row is checked like a single axis's */
    plan_refused("kb",
                 "{" LAT ", \"protocol\": \"static\", \"axes\": [{\"keys\": "
                 "[\"delta\", \"s_upper\"], \"values\": [[1, 0.7], [3, 2]]}]}",
                 "task 1: key \"fatigue.s_upper\" = 2");
}

/* the id of task i of a one-task (or more) plan */
static void id_of(const char *name, const char *json, size_t i, char id[65])
{
    char dir[512];
    uhpc_cmanifest m;
    plan_load(name, json, &m, dir, sizeof dir);
    const char *s = uhpc_ctask_str(task_of(&m, i), "id");
    assert_non_null(s);
    snprintf(id, 65, "%s", s);
    uhpc_cmanifest_free(&m);
}

static void test_hash_names(void **st)
{
    (void)st;
    char a[65], b[65], c[65];
    const char *base = "{\"name\": \"one\", " LAT ", " PARAMS ", \"protocol\": \"static\"}";
    id_of("h1", base, 0, a);
    /* 64 hex digits; the folder is named by the first 16 */
    assert_int_equal(strlen(a), 64);
    assert_int_equal(strspn(a, "0123456789abcdef"), 64);
    char dir[512];
    snprintf(dir, sizeof dir, "%s/h1", tu_tmpdir());
    uhpc_cmanifest m;
    assert_int_equal(uhpc_cmanifest_load(dir, &m), 0);
    char want[32];
    snprintf(want, sizeof want, "tasks/%.16s", a);
    assert_string_equal(uhpc_ctask_str(task_of(&m, 0), "dir"), want);
    uhpc_cmanifest_free(&m);
    /* stable: planned again, into another folder */
    id_of("h2", base, 0, b);
    assert_string_equal(a, b);
    /* the campaign's name and the order of keys in the file are not inputs */
    id_of("h3",
          "{\"protocol\": \"static\", \"params\": {\"fatigue\": {\"max_cycles\": 4, "
          "\"cycle_period_s\": 4e-5}, \"static\": {\"max_strain\": 0.004, \"platen_speed\": 0.5}, "
          "\"damping\": 0.3}, \"name\": \"two\", \"lattice\": {\"particle_diameter_mm\": 0.48, "
          "\"specimen\": \"prism:1.44,1.44,2.88\"}}",
          0, b);
    assert_string_equal(a, b);
    /* an axis value equal to the base parameter is the same run */
    id_of("h4",
          "{" LAT ", " PARAMS ", \"protocol\": \"static\", \"axes\": [{\"key\": "
          "\"damping\", \"values\": [0.3]}]}",
          0, b);
    assert_string_equal(a, b);

    /* every input changes the name: parameters, protocol, scene geometry */
    static const char *const variants[] = {
        "{" LAT ", \"params\": {\"damping\": 0.31, \"static\": {\"platen_speed\": 0.5, "
        "\"max_strain\": 0.004}, \"fatigue\": {\"cycle_period_s\": 4e-5, \"max_cycles\": 4}}, "
        "\"protocol\": \"static\"}",
        "{" LAT ", \"params\": {\"damping\": 0.3, \"static\": {\"platen_speed\": 0.5, "
        "\"max_strain\": 0.004}, \"fatigue\": {\"cycle_period_s\": 4e-5, \"max_cycles\": 5}}, "
        "\"protocol\": \"static\"}",
        "{" LAT ", " PARAMS ", \"protocol\": \"static-then-fatigue\"}",
        "{\"lattice\": {\"specimen\": \"prism:1.44,1.44,3.36\", \"particle_diameter_mm\": 0.48}, "
        "" PARAMS ", \"protocol\": \"static\"}",
        "{\"lattice\": {\"specimen\": \"prism:1.44,1.44,2.88\", \"particle_diameter_mm\": 0.48, "
        "\"bond_ratio\": 0.9}, " PARAMS ", \"protocol\": \"static\"}",
        "{" LAT ", " PARAMS ", \"protocol\": \"static\", \"axes\": [{\"key\": \"delta\", "
        "\"values\": [3]}]}",
        "{" LAT ", " PARAMS ", \"protocol\": \"static\", \"materials\": {\"m\": {\"params\": "
        "{\"bond\": {\"binder\": {\"sigma_max\": 5e7}}}}}, \"axes\": [{\"key\": \"material\", "
        "\"values\": [\"m\"]}]}",
    };
    char ids[8][65];
    for (size_t k = 0; k < sizeof variants / sizeof variants[0]; k++) {
        char nm[16];
        snprintf(nm, sizeof nm, "hv%zu", k);
        id_of(nm, variants[k], 0, ids[k]);
        if (!strcmp(ids[k], a))
            fail_msg("variant %zu has the base's task name", k);
        for (size_t q = 0; q < k; q++)
            if (!strcmp(ids[k], ids[q]))
                fail_msg("variants %zu and %zu have one task name", q, k);
    }
    /* the material's name alone (same parameters, another name) is an input: it is written
     * into the results */
    id_of("hm1",
          "{" LAT ", " PARAMS ", \"protocol\": \"static\", \"materials\": {\"x\": {}}, "
          "\"axes\": [{\"key\": \"material\", \"values\": [\"x\"]}]}",
          0, b);
    id_of("hm2",
          "{" LAT ", " PARAMS ", \"protocol\": \"static\", \"materials\": {\"y\": {}}, "
          "\"axes\": [{\"key\": \"material\", \"values\": [\"y\"]}]}",
          0, c);
    assert_string_not_equal(b, c);

    /* a scene file enters by its content, not its path */
    char s1[600], s2[600], s3[600], cmd[2000];
    snprintf(dir, sizeof dir, "%s/h1", tu_tmpdir());
    snprintf(s1, sizeof s1, "%s/sc1.h5", tu_tmpdir());
    snprintf(s2, sizeof s2, "%s/sc2.h5", tu_tmpdir());
    snprintf(cmd, sizeof cmd, "cp %s/scenes/lattice-*.h5 '%s' && cp '%s' '%s'", dir, s1, s1, s2);
    assert_int_equal(system(cmd), 0);
    char js[2000];
    snprintf(js, sizeof js, "{\"scene\": \"%s\", " PARAMS ", \"protocol\": \"static\"}", s1);
    id_of("hs1", js, 0, b);
    snprintf(js, sizeof js, "{\"scene\": \"%s\", " PARAMS ", \"protocol\": \"static\"}", s2);
    id_of("hs2", js, 0, c);
    assert_string_equal(b, c);
    snprintf(s3, sizeof s3, "%s/sc3.h5", tu_tmpdir());
    snprintf(dir, sizeof dir, "%s/hv3", tu_tmpdir()); /* the taller lattice */
    snprintf(cmd, sizeof cmd, "cp %s/scenes/lattice-*.h5 '%s'", dir, s3);
    assert_int_equal(system(cmd), 0);
    snprintf(js, sizeof js, "{\"scene\": \"%s\", " PARAMS ", \"protocol\": \"static\"}", s3);
    id_of("hs3", js, 0, c);
    assert_string_not_equal(b, c);

    /* a pack recipe: its arguments and the seed */
    const char *pk1 = "{\"pack\": {\"args\": [\"--specimen\", \"prism:1.92,1.92,3.84\"]}, " PARAMS
                      ", \"protocol\": \"static\", \"axes\": [{\"key\": \"seed\", \"values\": "
                      "[1, 2]}]}";
    id_of("hp1", pk1, 0, a);
    id_of("hp1", pk1, 1, b);
    assert_string_not_equal(a, b);
    id_of("hp2",
          "{\"pack\": {\"args\": [\"--specimen\", \"prism:1.92,1.92,4.32\"]}, " PARAMS
          ", \"protocol\": \"static\", \"axes\": [{\"key\": \"seed\", \"values\": [1, 2]}]}",
          0, c);
    assert_string_not_equal(a, c);
}

static void test_manifest(void **st)
{
    (void)st;
    char dir[512], p[8192];
    size_t n = 0;
    const char *ok = "{\"name\": \"mf\", " LAT ", \"params\": {\"damping\": 0.3, \"fatigue\": "
                     "{\"reference_strength_pa\": 1e8, \"max_cycles\": 4}}, \"protocol\": "
                     "\"fatigue\", \"axes\": [{\"key\": \"delta\", \"values\": [1, 3]}]}";
    uhpc_cmanifest m;
    plan_load("mf", ok, &m, dir, sizeof dir);
    assert_string_equal(json_string_value(json_object_get(m.root, "format")), "uhpc-campaign");
    assert_string_equal(json_string_value(json_object_get(m.root, "name")), "mf");
    assert_string_equal(json_string_value(json_object_get(m.root, "protocol")), "fatigue");
    assert_string_equal(json_string_value(json_object_get(m.root, "combine")), "cross");
    assert_int_equal(m.n, 2);
    for (size_t i = 0; i < 2; i++) {
        const json_t *t = task_of(&m, i);
        assert_int_equal(json_integer_value(json_object_get(t, "index")), (json_int_t)i);
        assert_int_equal(uhpc_ctask_protocol(t), UHPC_CAMPAIGN_FATIGUE);
        /* the task's scene, relative to its folder, exists */
        uhpc_ctask_path(&m, t, uhpc_ctask_str(t, "scene"), p, sizeof p);
        assert_int_equal(access(p, R_OK), 0);
        uhpc_ctask_path(&m, t, "params.json", p, sizeof p);
        assert_int_equal(access(p, R_OK), 0);
    }
    char id0[65];
    snprintf(id0, sizeof id0, "%s", uhpc_ctask_str(task_of(&m, 0), "id"));
    uhpc_cmanifest_free(&m);

    /* planned again with one more axis value: the finished task keeps its folder and state */
    char done[1024];
    snprintf(done, sizeof done, "%s/tasks/%.16s/done.json", dir, id0);
    put(done, "{}\n");
    char file[600];
    snprintf(file, sizeof file, "%s.json", dir);
    put(file, "{\"name\": \"mf\", " LAT ", \"params\": {\"damping\": 0.3, \"fatigue\": "
              "{\"reference_strength_pa\": 1e8, \"max_cycles\": 4}}, \"protocol\": \"fatigue\", "
              "\"axes\": [{\"key\": \"delta\", \"values\": [1, 3, 6]}]}");
    assert_int_equal(uhpc_campaign_plan(file, dir, &n), 0);
    assert_int_equal(n, 3);
    uhpc_campaign_counts c;
    assert_int_equal(uhpc_campaign_status(dir, &c, NULL), 0);
    assert_true(c.n == 3 && c.done == 1 && c.pending == 2);

    /* damaged manifests: a message naming the file */
    char man[600], *txt = NULL;
    size_t len = 0;
    snprintf(man, sizeof man, "%s/campaign.json", dir);
    assert_int_equal(uhpc_read_file(man, &txt, &len), 0);
    static const struct {
        const char *from, *to, *msg;
    } bad[] = {
        {"\"format_version\": 1", "\"format_version\": 2", "format_version 2, this uhpc reads 1"},
        {"\"format\": \"uhpc-campaign\"", "\"format\": \"other\"", "not a uhpc campaign manifest"},
        {"\"protocol\": \"fatigue\",\n   \"scene\"", "\"protocol\": \"creep\",\n   \"scene\"",
         "task 0 is malformed"},
    };
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        char *at = strstr(txt, bad[k].from);
        if (!at)
            fail_msg("manifest lacks %s:\n%s", bad[k].from, txt);
        char *mod = malloc(len + 64);
        assert_non_null(mod);
        snprintf(mod, len + 64, "%.*s%s%s", (int)(at - txt), txt, bad[k].to,
                 at + strlen(bad[k].from));
        put(man, mod);
        free(mod);
        uhpc_error_clear();
        assert_int_equal(uhpc_cmanifest_load(dir, &m), -1);
        if (!strstr(uhpc_error_message(), bad[k].msg) || !strstr(uhpc_error_message(), man))
            fail_msg("case %zu: %s", k, uhpc_error_message());
    }
    put(man, txt);
    free(txt);
    assert_int_equal(uhpc_cmanifest_load(dir, &m), 0);
    uhpc_cmanifest_free(&m);
    uhpc_error_clear();
    snprintf(p, sizeof p, "%s/nowhere", tu_tmpdir());
    assert_int_equal(uhpc_campaign_status(p, &c, NULL), -1);
    assert_non_null(strstr(uhpc_error_message(), "no campaign.json"));
}

static void test_status(void **st)
{
    (void)st;
    char dir[512], p[8192];
    uhpc_cmanifest m;
    assert_int_equal(plan_load("stt",
                               "{" LAT ", " PARAMS ", \"protocol\": \"static\", \"axes\": "
                               "[{\"key\": \"delta\", \"values\": [1, 2, 3, 4, 5]}]}",
                               &m, dir, sizeof dir),
                     5);
    uhpc_campaign_counts c;
    assert_int_equal(uhpc_campaign_status(dir, &c, NULL), 0);
    assert_true(c.n == 5 && c.pending == 5 && c.done == 0 && c.resumable == 0);
    /* 0 done, 1 failed (with a log), 2 running (its lock held), 3 interrupted (a checkpoint),
     * 4 not started */
    put_task(&m, 0, "done.json", "{}\n");
    put_task(&m, 1, "failed.json",
             "{\"stage\": \"static\", \"error\": \"dt too large\", \"exit_status\": 2}\n");
    put_task(&m, 1, "log.txt",
             "uhpc campaign task 1: start\nuhpc campaign task 1: static failed: dt too large\n\n");
    uhpc_ctask_path(&m, task_of(&m, 2), "lock", p, sizeof p);
    int fd = open(p, O_CREAT | O_RDWR, 0644);
    assert_true(fd >= 0);
    assert_int_equal(flock(fd, LOCK_EX | LOCK_NB), 0);
    uhpc_ctask_path(&m, task_of(&m, 3), "static.h5.run", p, sizeof p);
    assert_int_equal(uhpc_mkdir_p(p), 0);
    put_task(&m, 3, "static.h5.run/checkpoint.h5", "x");
    json_t *tasks = NULL;
    assert_int_equal(uhpc_campaign_status(dir, &c, &tasks), 0);
    assert_true(c.n == 5 && c.done == 1 && c.failed == 1 && c.running == 1 && c.pending == 2 &&
                c.resumable == 1);
    static const char *const want[5] = {"done", "failed", "running", "pending", "pending"};
    for (size_t i = 0; i < 5; i++) {
        const json_t *t = json_array_get(tasks, i);
        assert_string_equal(json_string_value(json_object_get(t, "state")), want[i]);
        assert_int_equal(json_is_true(json_object_get(t, "resumable")), i == 3);
    }
    const json_t *f = json_array_get(tasks, 1);
    assert_string_equal(json_string_value(json_object_get(f, "stage")), "static");
    assert_string_equal(json_string_value(json_object_get(f, "error")), "dt too large");
    assert_int_equal(json_integer_value(json_object_get(f, "exit_status")), 2);
    assert_string_equal(json_string_value(json_object_get(f, "log_tail")),
                        "uhpc campaign task 1: static failed: dt too large");
    assert_non_null(strstr(json_string_value(json_object_get(f, "log")), "/log.txt"));
    json_decref(tasks);

    /* a task running in another process is refused, not run twice */
    uhpc_error_clear();
    assert_int_equal(uhpc_campaign_task(dir, 2, NULL), -1);
    assert_int_equal(uhpc_error_code(), UHPC_EINVAL);
    assert_non_null(strstr(uhpc_error_message(), "running in another process"));
    close(fd);
    /* the lock released by its holder: pending again */
    assert_int_equal(uhpc_campaign_status(dir, &c, NULL), 0);
    assert_true(c.running == 0 && c.pending == 3);

    /* a failed task is left alone unless retried: the task call and the runner */
    uhpc_error_clear();
    assert_int_equal(uhpc_campaign_task(dir, 1, NULL), -1);
    assert_non_null(strstr(uhpc_error_message(), "task 1 ("));
    assert_non_null(strstr(uhpc_error_message(), "failed earlier in static: dt too large"));
    assert_non_null(strstr(uhpc_error_message(), "--retry-failed"));
    uhpc_ctask_path(&m, task_of(&m, 1), "failed.json", p, sizeof p);
    assert_int_equal(access(p, F_OK), 0);
    /* only the failed task left: the runner starts nothing and reports it */
    for (size_t i = 2; i < 5; i++)
        put_task(&m, i, "done.json", "{}\n");
    uhpc_campaign_run_opts ro = {.jobs = 1, .quiet = 1};
    uhpc_error_clear();
    assert_int_equal(uhpc_campaign_run(dir, &ro, &c), -1);
    assert_int_equal(uhpc_error_code(), UHPC_EINTERNAL);
    assert_non_null(strstr(uhpc_error_message(), "1 of 5 tasks failed (0 in this run"));
    assert_true(c.done == 4 && c.failed == 1);
    uhpc_ctask_path(&m, task_of(&m, 1), "log.txt", p, sizeof p);
    char *log = NULL;
    size_t len = 0;
    assert_int_equal(uhpc_read_file(p, &log, &len), 0);
    assert_null(strstr(log, "start, pid")); /* not run again */
    free(log);
    uhpc_cmanifest_free(&m);
    uhpc_error_clear();
}

/* a results file with the root attributes and /summary attributes collect reads */
static void results(const char *path, const char *material, double delta, const double *sv,
                    const char *const *sn, size_t ns, const long long *iv, const char *const *in,
                    size_t ni)
{
    hid_t f = uhpc_h5_create(path);
    assert_true(f >= 0);
    assert_int_equal(uhpc_h5_attr_string(f, "material", material, path), 0);
    assert_int_equal(uhpc_h5_attr_string(f, "device", "cpu", path), 0);
    assert_int_equal(uhpc_h5_attr_double(f, "delta", delta, path), 0);
    hid_t g = uhpc_h5_group(f, "summary", path);
    assert_true(g >= 0);
    for (size_t k = 0; k < ns; k++)
        assert_int_equal(uhpc_h5_attr_double(g, sn[k], sv[k], path), 0);
    for (size_t k = 0; k < ni; k++)
        assert_int_equal(uhpc_h5_attr_int(g, in[k], iv[k], path), 0);
    H5Gclose(g);
    assert_int_equal(uhpc_h5_close_file(f, path, 1), 0);
}

/* task i's results of uhpc run's static test (E, strength, strain at peak, wall seconds) in its
 * file NAME and of its fatigue run (S_u, S_l, wall seconds; N_f, failed, cycles done) in
 * fatigue.h5 */
static void static_results(const uhpc_cmanifest *m, size_t i, const char *name,
                           const char *material, double delta, const double v[4])
{
    static const char *const sn[] = {"youngs_modulus_pa", "strength_pa", "breakage_strain",
                                     "wall_seconds"};
    char p[8192];
    uhpc_ctask_path(m, task_of(m, i), name, p, sizeof p);
    results(p, material, delta, v, sn, 4, NULL, NULL, 0);
}

static void fatigue_results(const uhpc_cmanifest *m, size_t i, const char *material, double delta,
                            const double v[3], const long long iv[3])
{
    static const char *const fn[] = {"s_upper", "s_lower", "wall_seconds"};
    static const char *const in[] = {"cycles_to_failure", "failed", "cycles_done"};
    char p[8192];
    uhpc_ctask_path(m, task_of(m, i), "fatigue.h5", p, sizeof p);
    results(p, material, delta, v, fn, 3, iv, in, 3);
}

/* cell `col` (by header name) of data row `row` (0 = first after the header) */
static void cell(const char *csv, size_t row, const char *col, char *out, size_t n)
{
    char *dup = strdup(csv), *save = NULL;
    assert_non_null(dup);
    char *hdr = strtok_r(dup, "\n", &save);
    char *line = NULL;
    for (size_t r = 0; r <= row; r++)
        line = strtok_r(NULL, "\n", &save);
    assert_non_null(line);
    int ci = -1, k = 0;
    for (char *h = hdr, *e; h; h = e ? e + 1 : NULL, k++) {
        e = strchr(h, ',');
        if ((e ? (size_t)(e - h) : strlen(h)) == strlen(col) && !strncmp(h, col, strlen(col)))
            ci = k;
    }
    if (ci < 0)
        fail_msg("no column %s", col);
    char *c = line;
    for (int j = 0; j < ci; j++) {
        c = strchr(c, ',');
        assert_non_null(c);
        c++;
    }
    size_t L = strcspn(c, ",");
    snprintf(out, n, "%.*s", (int)L, c);
    free(dup);
}

/* cell `col` of data row `row` is `want` */
static void cell_is(const char *csv, size_t row, const char *col, const char *want)
{
    char v[256];
    cell(csv, row, col, v, sizeof v);
    if (strcmp(v, want))
        fail_msg("row %zu %s: \"%s\", expected \"%s\"", row, col, v, want);
}

static void test_collect(void **st)
{
    (void)st;
    char dir[512], p[8192];
    uhpc_cmanifest m;
    plan_load("col",
              "{" LAT ", " PARAMS ", \"protocol\": \"static-then-fatigue\", "
              "\"axes\": [{\"key\": \"delta\", \"values\": [1, 3, 8]}]}",
              &m, dir, sizeof dir);
    /* task 0: failed after 8 cycles; task 1: a run-out at 20; task 2: not run */
    double s0[] = {1.85e10, 1.609e8, 0.0031, 1.5}, f0[] = {0.8, 0.05, 2.25};
    long long i0[] = {8, 1, 8}, i1[] = {-1, 0, 20};
    static_results(&m, 0, "static.h5", "binder", 1, s0);
    fatigue_results(&m, 0, "binder", 1, f0, i0);
    put_task(&m, 0, "done.json", "{}\n");
    double s1[] = {1.9e10, 1.7e8, 0.0032, 1}, f1[] = {0.7, 0.05, 3};
    static_results(&m, 1, "static.h5", "binder", 3, s1);
    fatigue_results(&m, 1, "binder", 3, f1, i1);
    put_task(&m, 1, "done.json", "{}\n");

    char csv[600];
    snprintf(csv, sizeof csv, "%s/table.csv", dir);
    size_t rows = 0;
    uhpc_error_clear();
    assert_int_equal(uhpc_campaign_collect(dir, csv, &rows), 0);
    assert_int_equal(rows, 3);
    char *txt = NULL;
    size_t len = 0;
    assert_int_equal(uhpc_read_file(csv, &txt, &len), 0);
    const char *hdr = "index,id,axis:delta,protocol,state,material,delta,s_upper,s_lower,"
                      "youngs_modulus_pa,strength_pa,strain_at_peak,cycles_to_failure,runout,"
                      "cycles_done,wall_s,device,results\n";
    assert_true(!strncmp(txt, hdr, strlen(hdr)));
    char v[256], want[64];
    static const struct {
        size_t row;
        const char *col, *val;
    } cells[] = {
        {0, "index", "0"},
        {0, "axis:delta", "1"},
        {0, "protocol", "static-then-fatigue"},
        {0, "state", "done"},
        {0, "material", "binder"},
        {0, "delta", "1"},
        {0, "s_upper", "0.8"},
        {0, "s_lower", "0.05"},
        {0, "youngs_modulus_pa", "18500000000"},
        {0, "strength_pa", "160900000"},
        {0, "strain_at_peak", "0.0031"},
        {0, "cycles_to_failure", "8"},
        {0, "runout", "0"},
        {0, "cycles_done", "8"},
        {0, "wall_s", "3.75"},
        {0, "device", "cpu"},
        {1, "axis:delta", "3"},
        {1, "s_upper", "0.7"},
        {1, "cycles_to_failure", ""},
        {1, "runout", "1"},
        {1, "cycles_done", "20"},
        {1, "wall_s", "4"},
        {2, "axis:delta", "8"},
        {2, "state", "pending"},
        {2, "strength_pa", ""},
        {2, "runout", ""},
        {2, "results", ""},
    };
    for (size_t k = 0; k < sizeof cells / sizeof cells[0]; k++)
        cell_is(txt, cells[k].row, cells[k].col, cells[k].val);
    for (size_t r = 0; r < 2; r++) {
        cell(txt, r, "id", v, sizeof v);
        assert_string_equal(v, uhpc_ctask_str(task_of(&m, r), "id"));
        /* the fatigue results, relative to the table's folder */
        cell(txt, r, "results", v, sizeof v);
        snprintf(want, sizeof want, "%s/fatigue.h5", uhpc_ctask_str(task_of(&m, r), "dir"));
        assert_string_equal(v, want);
    }
    free(txt);
    /* a damaged results file: an error naming it, the earlier table kept */
    uhpc_ctask_path(&m, task_of(&m, 1), "fatigue.h5", p, sizeof p);
    put(p, "not hdf5");
    struct stat s_before, s_after;
    assert_int_equal(stat(csv, &s_before), 0);
    uhpc_error_clear();
    assert_int_equal(uhpc_campaign_collect(dir, csv, &rows), -1);
    assert_non_null(strstr(uhpc_error_message(), "fatigue.h5: not an HDF5 results file"));
    assert_int_equal(stat(csv, &s_after), 0);
    assert_int_equal(s_before.st_size, s_after.st_size);
    uhpc_cmanifest_free(&m);
    uhpc_error_clear();
}

/* fatigue.reference_strength = "static": accepted by protocol fatigue (uhpc run's own static
 * test, fatigue.h5.static.h5, gives the table's static columns) and by static-then-fatigue
 * (whose static stage is that test: the key is dropped, the task the same as without it) */
static void test_reference_static(void **st)
{
    (void)st;
    char dir[512], a[65], b[65];
    size_t n = 0;
    const char *fat = "{" LAT ", \"params\": {\"damping\": 0.3, \"fatigue\": "
                      "{\"reference_strength\": \"static\", \"max_cycles\": 4}}, \"protocol\": "
                      "\"fatigue\"}";
    uhpc_cmanifest m;
    plan_load("rsf", fat, &m, dir, sizeof dir);
    json_t *pj = task_params(&m, 0);
    assert_string_equal(
        json_string_value(json_object_get(json_object_get(pj, "fatigue"), "reference_strength")),
        "static");
    json_decref(pj);
    double sv[] = {2e10, 1.5e8, 0.004, 1}, fv[] = {0.8, 0.05, 2};
    long long iv[] = {3, 1, 3};
    static_results(&m, 0, "fatigue.h5.static.h5", "binder", 0, sv);
    fatigue_results(&m, 0, "binder", 0, fv, iv);
    char csv[600];
    snprintf(csv, sizeof csv, "%s/t.csv", dir);
    assert_int_equal(uhpc_campaign_collect(dir, csv, &n), 0);
    char *txt = NULL;
    size_t len = 0;
    assert_int_equal(uhpc_read_file(csv, &txt, &len), 0);
    cell_is(txt, 0, "strength_pa", "150000000");
    cell_is(txt, 0, "cycles_to_failure", "3");
    cell_is(txt, 0, "wall_s", "3");
    free(txt);
    uhpc_cmanifest_free(&m);

    id_of("rs1", "{" LAT ", " PARAMS ", \"protocol\": \"static-then-fatigue\"}", 0, a);
    id_of("rs2",
          "{" LAT ", \"params\": {\"damping\": 0.3, \"static\": {\"platen_speed\": 0.5, "
          "\"max_strain\": 0.004}, \"fatigue\": {\"cycle_period_s\": 4e-5, \"max_cycles\": 4, "
          "\"reference_strength\": \"static\"}}, \"protocol\": \"static-then-fatigue\"}",
          0, b);
    assert_string_equal(a, b);
}

/* the readings study as campaigns (bench/readings): planned, not run */
static void test_readings_files(void **st)
{
    (void)st;
    const char *src = getenv("UHPC_SOURCE");
    char file[1024], dir[512];
    size_t n = 0;
    snprintf(dir, sizeof dir, "%s/readings-t5", tu_tmpdir());
    rmrf(dir);
    snprintf(file, sizeof file, "%s/bench/readings/table5.campaign.json", src ? src : ".");
    uhpc_error_clear();
    if (uhpc_campaign_plan(file, dir, &n))
        fail_msg("%s", uhpc_error_message());
    /* (material, its stress scale) x 2 readings x 3 deltas x 3 seeds */
    assert_int_equal(n, 2 * 2 * 3 * 3);
    uhpc_cmanifest m;
    assert_int_equal(uhpc_cmanifest_load(dir, &m), 0);
    static const char *const keys[] = {"material", "model.stress_scale", "model.name", "delta",
                                       "seed"};
    assert_int_equal(json_array_size(m.axis_keys), 5);
    for (size_t k = 0; k < 5; k++)
        assert_string_equal(json_string_value(json_array_get(m.axis_keys, k)), keys[k]);
    size_t nuhpc = 0;
    for (size_t i = 0; i < n; i++) {
        const json_t *t = task_of(&m, i);
        const json_t *ax = json_object_get(t, "axes");
        const char *mat = json_string_value(json_object_get(ax, "material"));
        double sc = json_number_value(json_object_get(ax, "model.stress_scale"));
        int uh = !strcmp(mat, "uhpc");
        nuhpc += uh;
        /* each material with its own calibrated scale (docs/validation.md) */
        assert_true(sc == (uh ? 0.011682 : 0.011553));
        json_t *p = task_params(&m, i);
        assert_string_equal(json_string_value(json_object_get(p, "material")), mat);
        const json_t *mo = json_object_get(p, "model");
        assert_true(json_number_value(json_object_get(mo, "stress_scale")) == sc);
        assert_string_equal(json_string_value(json_object_get(mo, "name")),
                            json_string_value(json_object_get(ax, "model.name")));
        /* static-then-fatigue: the fatigue stage cycles at the task's own static strength */
        assert_null(json_object_get(json_object_get(p, "fatigue"), "reference_strength"));
        assert_true(dotted(p, "fatigue", "s_upper", NULL) == 0.8);
        json_decref(p);
        /* the table4 preset; the binder twin without aggregate, with the task's seed */
        const json_t *pk = json_object_get(t, "pack");
        char *args = json_dumps(json_object_get(pk, "args"), JSON_COMPACT);
        assert_non_null(strstr(args, "\"--preset\",\"table4\""));
        assert_int_equal(strstr(args, "\"--aggregate-fraction\",\"0\"") != NULL, !uh);
        free(args);
        assert_int_equal(json_integer_value(json_object_get(pk, "seed")),
                         json_integer_value(json_object_get(ax, "seed")));
        assert_int_equal(uhpc_ctask_protocol(t), UHPC_CAMPAIGN_STATIC_THEN_FATIGUE);
    }
    assert_int_equal(nuhpc, n / 2);
    uhpc_cmanifest_free(&m);

    snprintf(file, sizeof file, "%s/bench/readings/calibrate.campaign.json", src ? src : ".");
    snprintf(dir, sizeof dir, "%s/readings-cal", tu_tmpdir());
    rmrf(dir);
    if (uhpc_campaign_plan(file, dir, &n))
        fail_msg("%s", uhpc_error_message());
    assert_int_equal(n, 2 * 5); /* 2 materials x 5 scales, seed 1 */
    assert_int_equal(uhpc_cmanifest_load(dir, &m), 0);
    for (size_t i = 0; i < n; i++)
        assert_int_equal(uhpc_ctask_protocol(task_of(&m, i)), UHPC_CAMPAIGN_STATIC);
    uhpc_cmanifest_free(&m);
}

int main(void)
{
    uhpc_quiet = 1;
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_cross),
        cmocka_unit_test(test_zip_and_keys),
        cmocka_unit_test(test_hash_names),
        cmocka_unit_test(test_manifest),
        cmocka_unit_test(test_status),
        cmocka_unit_test(test_collect),
        cmocka_unit_test(test_reference_static),
        cmocka_unit_test(test_readings_files),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
