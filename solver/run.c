/* uhpc_run(): scene + parameters -> state -> backend -> protocol loop -> results.h5. All input
 * checks happen before anything is written, so bad input leaves no output behind. */
#include "bond_registry.h"
#include "cpu_loop.h"
#include "laws/contact_hertz_mindlin.h"
#include "solver_internal.h"
#include "uhpc/config.h"
#include "uhpc/core.h"
#include "uhpc/h5util.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

/* 1 when path names a snapshot scratch file ("snap_*.h5") directly inside the run folder: the
 * only files besides its own checkpoint and lock that a run ever removes. Paths come from
 * checkpoints, which are untrusted, so the folder is compared after resolving links. */
static int own_scratch(const uhpc_runctx *c, const char *path)
{
    const char *base = strrchr(path, '/');
    base = base ? base + 1 : path;
    size_t n = strlen(base);
    if (strncmp(base, "snap_", 5) != 0 || n < 9 || strcmp(base + n - 3, ".h5") != 0)
        return 0;
    char dir[4096], rd[PATH_MAX], pd[PATH_MAX];
    if (base == path)
        snprintf(dir, sizeof dir, ".");
    else if (base - path == 1)
        snprintf(dir, sizeof dir, "/");
    else
        snprintf(dir, sizeof dir, "%.*s", (int)(base - path - 1), path);
    if (!realpath(c->rundir, rd) || !realpath(dir, pd))
        return 0;
    return strcmp(rd, pd) == 0;
}

static void unlink_scratch(const uhpc_runctx *c, const char *path)
{
    if (own_scratch(c, path))
        unlink(path);
}

static int add_pending(uhpc_runctx *c, const char *file)
{
    if (c->npending == c->pendcap) {
        size_t cap = c->pendcap ? 2 * c->pendcap : 16;
        void *p = realloc(c->pending, cap * sizeof *c->pending);
        if (!p)
            return uhpc_error_set(UHPC_ENOMEM, "out of memory");
        c->pending = p;
        c->pendcap = cap;
    }
    snprintf(c->pending[c->npending++], 4096, "%s", file);
    return 0;
}

static void flush_pending(uhpc_runctx *c)
{
    for (size_t k = 0; k < c->npending; k++)
        unlink_scratch(c, c->pending[k]);
    c->npending = 0;
}

static void run_tick(void *ctx, long long done, long long nsteps)
{
    (void)done, (void)nsteps;
    uhpc_runctx *c = ctx;
    double now = uhpc_now(), el = now - c->tick_t;
    c->tick_t = now;
    /* the next tick after the interval at the step time just measured (a neighbour rebuild or
     * another process on the core makes one interval short, the next corrects it) */
    double want = c->o->progress_interval_s > 0 ? c->o->progress_interval_s : 0.25;
    if (el > 0) {
        double n = want / (el / (double)c->be.tick_steps);
        c->be.tick_steps = n < 1 ? 1 : (n > 1e12 ? (long long)1e12 : (long long)n);
    }
    uhpc_progress_update(c->tick_pr, c->tick_value(c));
}

void uhpc_run_progress_attach(uhpc_runctx *c, uhpc_progress *pr,
                              double (*value)(const uhpc_runctx *c))
{
    if (pr->quiet)
        return;
    c->tick_pr = pr;
    c->tick_value = value;
    c->be.tick = run_tick;
    c->be.tick_ctx = c;
    if (c->be.tick_steps <= 0)
        c->be.tick_steps = 1; /* the first tick measures the step time */
}

void uhpc_run_progress_detach(uhpc_runctx *c)
{
    c->be.tick = NULL;
    c->be.tick_ctx = NULL;
    c->tick_pr = NULL;
    c->tick_value = NULL;
}

int uhpc_run_advance(uhpc_runctx *c, long long nsteps, uhpc_reductions *r)
{
    c->tick_t = uhpc_now();
    if (c->advanced)
        return c->be.advance(&c->be, nsteps, r);
    double t = uhpc_now();
    int rc = c->be.advance(&c->be, nsteps, r);
    double now = uhpc_now();
    c->advanced = 1;
    c->sum->timing.first_advance_s = now - t;
    c->sum->timing.first_advance_steps = nsteps;
    c->sum->timing.startup_s = now - c->t0;
    return rc;
}

int uhpc_run_checkpoint(uhpc_runctx *c)
{
    if (c->be.download(&c->be, &c->sim))
        return -1;
    if (uhpc_checkpoint_write(c->ckpt, &c->sim, &c->d, c->scene_sha, c->params_json))
        return -1;
    /* files dropped since the last checkpoint are no longer referenced by any checkpoint */
    flush_pending(c);
    snprintf(c->sum->checkpoint_path, sizeof c->sum->checkpoint_path, "%s", c->ckpt);
    c->t_last_ckpt = uhpc_now();
    c->d.rows_since_ckpt = 0;
    return 0;
}

int uhpc_run_poll(uhpc_runctx *c)
{
    if (uhpc_interrupted()) {
        if (uhpc_run_checkpoint(c))
            return -1;
        c->sum->interrupted = 1;
        return uhpc_error_set(UHPC_EINTERRUPTED,
                              "interrupted at step %lld; checkpoint written to %s (continue with "
                              "--resume %s)",
                              c->sim.step, c->ckpt, c->ckpt);
    }
    if (c->p.checkpoint_minutes > 0 && uhpc_now() - c->t_last_ckpt > 60 * c->p.checkpoint_minutes)
        return uhpc_run_checkpoint(c);
    return 0;
}

int uhpc_run_snapshot(uhpc_runctx *c, const char *name, long long cycle, const uhpc_reductions *r,
                      int kind)
{
    uhpc_driver *d = &c->d;
    if (d->nsnaps == d->snapcap) {
        size_t cap = d->snapcap ? 2 * d->snapcap : 16;
        void *p = realloc(d->snaps, cap * sizeof *d->snaps);
        if (!p)
            return uhpc_error_set(UHPC_ENOMEM, "out of memory");
        d->snaps = p;
        d->snapcap = cap;
    }
    uhpc_snapinfo *si = &d->snaps[d->nsnaps];
    memset(si, 0, sizeof *si);
    snprintf(si->name, sizeof si->name, "%s", name);
    snprintf(si->file, sizeof si->file, "%s/snap_%s_%lld.h5", c->rundir, name, r->step);
    si->cycle = cycle;
    si->time = r->time;
    si->stress = r->stress;
    si->strain = r->strain;
    si->kind = kind;
    if (c->be.download(&c->be, &c->sim) || uhpc_snapshot_write(&c->sim, si->file, si))
        return -1;
    d->nsnaps++;
    return 0;
}

void uhpc_run_drop_snapshot(uhpc_runctx *c, size_t k)
{
    uhpc_driver *d = &c->d;
    /* a file referenced by the last checkpoint must survive until the next one is written */
    if (!c->resumed && !c->sum->checkpoint_path[0])
        unlink_scratch(c, d->snaps[k].file);
    else if (add_pending(c, d->snaps[k].file))
        unlink_scratch(c, d->snaps[k].file); /* cannot defer: delete now */
    memmove(d->snaps + k, d->snaps + k + 1, (d->nsnaps - k - 1) * sizeof *d->snaps);
    d->nsnaps--;
}

static int read_ref_results(uhpc_params *p, double *strength, double *modulus, const char *pfile)
{
    *strength = p->ref_strength;
    *modulus = p->stiffness_est;
    if (!p->ref_results[0])
        return 0;
    if (!uhpc_file_exists(p->ref_results))
        return uhpc_error_set(UHPC_ENOTFOUND, "%s: fatigue.reference_results: %s: no such file",
                              pfile, p->ref_results);
    uhpc_h5_quiet();
    hid_t f = H5Fopen(p->ref_results, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0)
        return uhpc_error_set(UHPC_EFORMAT, "%s: not a results file", p->ref_results);
    char proto[32] = "";
    double s = 0, e = 0;
    hid_t g = -1;
    int rc = -1;
    if (uhpc_h5_get_attr_string(f, "protocol", proto, sizeof proto, p->ref_results))
        goto done;
    if (strcmp(proto, "static")) {
        uhpc_error_set(UHPC_EFORMAT, "%s: protocol \"%s\", expected a static results file",
                       p->ref_results, proto);
        goto done;
    }
    g = H5Gopen2(f, "summary", H5P_DEFAULT);
    if (g < 0 || uhpc_h5_get_attr_double(g, "strength_pa", &s, p->ref_results) ||
        uhpc_h5_get_attr_double(g, "youngs_modulus_pa", &e, p->ref_results))
        goto done;
    if (!(s > 0)) {
        uhpc_error_set(UHPC_EFORMAT, "%s: strength_pa = %g is not positive", p->ref_results, s);
        goto done;
    }
    /* a static results file names the specimen's own strength: it wins over a number given
     * beside it (uhpc run --reference over a parameter file's reference_strength_pa) */
    *strength = s;
    if (!(*modulus > 0) && e > 0)
        *modulus = e;
    rc = 0;
done:
    if (g >= 0)
        H5Gclose(g);
    H5Fclose(f);
    return rc;
}

/* fatigue.reference_strength = "static" (Section 6: "80% and 5% of the static strength of each
 * simulated cylinder"): the static test of the same scene with the same parameters is run first
 * into <out>.static.h5 (kept: it is the specimen's Table 3 row) and the fatigue levels come from
 * its strength. An existing file of that name from the same scene is reused, so a resumed or
 * repeated fatigue run does not repeat the static test; an interrupted static test resumes from
 * its own checkpoint. */
static int static_reference(uhpc_runctx *c, const uhpc_run_opts *o)
{
    char path[4096], ck[4200];
    snprintf(path, sizeof path, "%s.static.h5", o->out_path);
    snprintf(ck, sizeof ck, "%s.run/checkpoint.h5", path);
    if (strlen(path) >= sizeof c->p.ref_results)
        return uhpc_error_set(UHPC_EINVAL, "--out %s: path too long for the static reference",
                              o->out_path);
    if (uhpc_file_exists(path)) {
        char sha[80] = "";
        uhpc_h5_quiet();
        hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
        int bad = f < 0 || uhpc_h5_get_attr_string(f, "scene_sha256", sha, sizeof sha, path);
        if (f >= 0)
            H5Fclose(f);
        if (bad)
            return -1;
        if (strcmp(sha, c->scene_sha))
            return uhpc_error_set(UHPC_EINVAL,
                                  "%s: the static reference of this run belongs to another scene "
                                  "(sha256 %.12s..., %s has %.12s...); remove it",
                                  path, sha, o->scene_path, c->scene_sha);
    } else {
        uhpc_run_opts so = *o;
        so.protocol = UHPC_PROTOCOL_STATIC;
        so.out_path = path;
        so.resume_path = uhpc_file_exists(ck) ? ck : NULL;
        uhpc_run_summary ss;
        if (!uhpc_quiet)
            uhpc_note("uhpc run: fatigue.reference_strength = \"static\": static test of the "
                      "same specimen first, into %s",
                      path);
        if (uhpc_run(&so, &ss))
            return -1;
    }
    snprintf(c->p.ref_results, sizeof c->p.ref_results, "%s", path);
    return 0;
}

static void unlock_rundir(uhpc_runctx *c)
{
    if (c->lock_fd < 0)
        return;
    char lk[4096];
    snprintf(lk, sizeof lk, "%s/lock", c->rundir);
    unlink(lk); /* still held: no other run can be between its open and its flock here */
    close(c->lock_fd);
    c->lock_fd = -1;
}

static void rundir_cleanup(uhpc_runctx *c)
{
    /* keep_checkpoint keeps the checkpoint together with the snapshot files it references */
    if (c->p.keep_checkpoint) {
        unlock_rundir(c);
        return;
    }
    flush_pending(c);
    for (size_t k = 0; k < c->d.nsnaps; k++)
        unlink_scratch(c, c->d.snaps[k].file);
    if (c->ckpt_owned)
        unlink(c->ckpt);
    unlock_rundir(c);
    rmdir(c->rundir); /* only succeeds when empty */
}

/* after a failure that left no checkpoint to resume from: remove this run's scratch files and
 * the run folder it created; a checkpoint (and what it references) is kept */
static void rundir_abandon(uhpc_runctx *c)
{
    if (c->sum->checkpoint_path[0] || c->resumed) {
        unlock_rundir(c);
        return;
    }
    flush_pending(c);
    for (size_t k = 0; k < c->d.nsnaps; k++)
        unlink_scratch(c, c->d.snaps[k].file);
    unlock_rundir(c);
    if (c->rundir_made)
        rmdir(c->rundir);
}

/* flock <out>.run/lock: two runs with one --out would share the scratch folder and remove each
 * other's files */
static int lock_rundir(uhpc_runctx *c)
{
    char lk[4096];
    snprintf(lk, sizeof lk, "%s/lock", c->rundir);
    int fd = open(lk, O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0)
        return uhpc_error_set(UHPC_EIO, "%s: cannot create the run lock: %s", lk, strerror(errno));
    if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
        int e = errno;
        close(fd);
        if (e == EWOULDBLOCK)
            return uhpc_error_set(UHPC_EINVAL,
                                  "%s: another uhpc run holds this lock: --out %.*s is in use "
                                  "(choose another --out or wait for that run)",
                                  lk, (int)(strlen(c->rundir) - 4), c->rundir);
        return uhpc_error_set(UHPC_EIO, "%s: cannot lock: %s", lk, strerror(e));
    }
    c->lock_fd = fd;
    return 0;
}

/* output.checkpoint_path may name a new file, or a checkpoint of this scene; never another file */
static int check_checkpoint_path(uhpc_runctx *c)
{
    struct stat st;
    if (stat(c->ckpt, &st) != 0)
        return 0;
    int ok = 0;
    if (S_ISREG(st.st_mode) && H5Fis_hdf5(c->ckpt) > 0) {
        hid_t f = H5Fopen(c->ckpt, H5F_ACC_RDONLY, H5P_DEFAULT);
        char fmt[64] = "", sha[65] = "";
        if (f >= 0 && H5Aexists(f, "format") > 0 && H5Aexists(f, "scene_sha256") > 0 &&
            uhpc_h5_get_attr_string(f, "format", fmt, sizeof fmt, c->ckpt) == 0 &&
            uhpc_h5_get_attr_string(f, "scene_sha256", sha, sizeof sha, c->ckpt) == 0)
            ok = strcmp(fmt, "uhpc-checkpoint") == 0 && strcmp(sha, c->scene_sha) == 0;
        if (f >= 0)
            H5Fclose(f);
        uhpc_error_clear();
    }
    if (!ok)
        return uhpc_error_set(
            UHPC_EINVAL,
            "output.checkpoint_path %s: an existing file that is not a checkpoint "
            "of this scene; refusing to overwrite it",
            c->ckpt);
    return 0;
}

static void *prewarm_main(void *arg)
{
    (void)arg;
    uhpc_gpu_prewarm();
    return NULL;
}

int uhpc_run(const uhpc_run_opts *o, uhpc_run_summary *sum)
{
    uhpc_runctx *c = calloc(1, sizeof *c);
    if (!c)
        return uhpc_error_set(UHPC_ENOMEM, "out of memory");
    memset(sum, 0, sizeof *sum);
    c->o = o;
    c->sum = sum;
    c->lock_fd = -1;
    int rc = -1;
    double t0 = uhpc_now(), tp;
    uhpc_run_timing *tm = &sum->timing;
    c->t0 = t0;
    char *ck_params = NULL;
    json_t *root = NULL;
    const char *pfile = o->params_path ? o->params_path : "(defaults)";
    /* the device context is made while the host reads, checks and hashes the scene and builds
     * the first neighbour list (start-up, docs/benchmarks.md) */
    pthread_t prewarm;
    int prewarm_on =
        o->device != UHPC_DEVICE_CPU && pthread_create(&prewarm, NULL, prewarm_main, NULL) == 0;

    if (!o->scene_path || !o->out_path) {
        uhpc_error_set(UHPC_EINVAL, "a scene and --out are required");
        goto out;
    }
    if (strlen(o->out_path) > sizeof c->rundir - 8) {
        uhpc_error_set(UHPC_EINVAL, "--out path is too long");
        goto out;
    }
    tp = uhpc_now();
    if (uhpc_scene_read_unchecked(&c->sc, o->scene_path))
        goto out;
    tm->read_s = uhpc_now() - tp;
    tp = uhpc_now();
    if (uhpc_scene_validate(&c->sc, o->scene_path))
        goto out;
    tm->validate_s = uhpc_now() - tp;
    tp = uhpc_now();
    if (uhpc_sha256_file(o->scene_path, c->scene_sha))
        goto out;
    tm->hash_s = uhpc_now() - tp;

    /* parameters: from --params, or on resume the copy stored in the checkpoint */
    char ck_sha[65] = "";
    int protocol = o->protocol;
    if (o->resume_path) {
        /* read the params text first (cheap attribute read through the full reader later) */
        uhpc_h5_quiet();
        if (!uhpc_file_exists(o->resume_path)) {
            uhpc_error_set(UHPC_ENOTFOUND, "--resume %s: no such checkpoint", o->resume_path);
            goto out;
        }
        hid_t f = H5Fopen(o->resume_path, H5F_ACC_RDONLY, H5P_DEFAULT);
        if (f < 0) {
            uhpc_error_set(UHPC_EFORMAT, "--resume %s: not an HDF5 checkpoint", o->resume_path);
            goto out;
        }
        long long proto = 0;
        hid_t h = H5Gopen2(f, "driver", H5P_DEFAULT);
        int bad = h < 0 || uhpc_h5_get_attr_int(h, "protocol", &proto, o->resume_path) ||
                  uhpc_h5_get_attr_string(f, "scene_sha256", ck_sha, sizeof ck_sha, o->resume_path);
        if (!bad)
            bad = uhpc_h5_get_attr_string_alloc(f, "params_json", UHPC_PARAMS_JSON_MAX, &ck_params,
                                                o->resume_path);
        if (h >= 0)
            H5Gclose(h);
        H5Fclose(f);
        if (bad) {
            uhpc_error_set(UHPC_EFORMAT, "--resume %s: not a uhpc checkpoint", o->resume_path);
            goto out;
        }
        if (proto != 0 && proto != 1) {
            uhpc_error_set(UHPC_EFORMAT,
                           "%s: attribute /driver/protocol = %lld, expected 0 (static) or 1 "
                           "(fatigue)",
                           o->resume_path, proto);
            goto out;
        }
        if (strcmp(ck_sha, c->scene_sha)) {
            uhpc_error_set(UHPC_EINVAL,
                           "--resume %s: the checkpoint belongs to another scene (sha256 %.12s..., "
                           "%s has %.12s...)",
                           o->resume_path, ck_sha, o->scene_path, c->scene_sha);
            goto out;
        }
        if (protocol >= 0 && protocol != (int)proto) {
            uhpc_error_set(
                UHPC_EINVAL, "--resume %s: --protocol %s differs from the checkpoint's (%s)",
                o->resume_path, protocol ? "fatigue" : "static", proto ? "fatigue" : "static");
            goto out;
        }
        protocol = (int)proto;
        json_error_t je;
        root = json_loads(ck_params, 0, &je);
        if (!root) {
            uhpc_error_set(UHPC_EFORMAT, "%s: stored parameters are malformed", o->resume_path);
            goto out;
        }
        if (o->params_path || o->nsets > 0) {
            /* compared as JSON values: the checkpoint stores the merged object */
            json_t *given = uhpc_params_compose(o->params_path, o->sets, o->nsets);
            if (!given)
                goto out;
            int same = json_equal(given, root);
            json_decref(given);
            if (!same) {
                uhpc_error_set(UHPC_EINVAL,
                               "--params/--set differ from the parameters stored in the checkpoint "
                               "%s (a resumed run keeps its parameters; omit --params and --set)",
                               o->resume_path);
                goto out;
            }
        }
        uhpc_params_defaults(&c->p, protocol);
        if (uhpc_materials_check(&c->sc, o->scene_path) ||
            uhpc_params_apply(&c->p, &c->sc, root, o->resume_path, o->scene_path))
            goto out;
        c->params_json = ck_params;
        ck_params = NULL;
    } else {
        if (protocol < 0)
            protocol = UHPC_PROTOCOL_STATIC;
        uhpc_params_defaults(&c->p, protocol);
        /* the file first, then the --set overrides on top (messages name "--set" for those);
         * the checkpoint and the results keep the merged object */
        json_t *ov = NULL;
        if (o->params_path) {
            if (uhpc_cfg_load(o->params_path, &root))
                goto out;
        } else if (!(root = json_object())) {
            uhpc_error_set(UHPC_ENOMEM, "out of memory");
            goto out;
        }
        if (uhpc_materials_check(&c->sc, o->scene_path) ||
            uhpc_params_apply(&c->p, &c->sc, root, pfile, o->scene_path))
            goto out;
        if (o->nsets > 0) {
            if (!(ov = uhpc_params_sets(o->sets, o->nsets)))
                goto out;
            int bad = uhpc_params_apply(&c->p, &c->sc, ov, "--set", o->scene_path) ||
                      uhpc_cfg_merge(root, ov);
            json_decref(ov);
            if (bad)
                goto out;
        }
        c->params_json = json_dumps(root, JSON_PRESERVE_ORDER | JSON_COMPACT);
        if (!c->params_json) {
            uhpc_error_set(UHPC_ENOMEM, "out of memory");
            goto out;
        }
    }
    /* once, after the file and every --set: model.stress_scale and yield_scale act on the
     * materials */
    uhpc_params_scale_materials(&c->p, &c->sc);
    if (uhpc_materials_check(&c->sc, pfile))
        goto out;
    if (o->threads > 0) /* a run-time choice, not a parameter: allowed on resume too */
        c->p.threads = o->threads;
    sum->protocol = protocol;
    double ref_strength = 0, ref_modulus = 0;
    if (protocol == UHPC_PROTOCOL_FATIGUE && !strcmp(c->p.ref_mode, "static") &&
        static_reference(c, o))
        goto out;
    if (protocol == UHPC_PROTOCOL_FATIGUE) {
        if (read_ref_results(&c->p, &ref_strength, &ref_modulus, pfile))
            goto out;
        if (!(ref_strength > 0)) {
            uhpc_error_set(UHPC_EINVAL,
                           "%s: the fatigue protocol needs fatigue.reference_strength_pa or "
                           "fatigue.reference_results (a static results file), or "
                           "fatigue.reference_strength = \"static\"",
                           pfile);
            goto out;
        }
    }

    /* device */
    if (prewarm_on) { /* a wait for the context counts as device start */
        tp = uhpc_now();
        pthread_join(prewarm, NULL);
        prewarm_on = 0;
        tm->device_init_s = uhpc_now() - tp;
    }
    int dev = o->device;
    if (dev == UHPC_DEVICE_AUTO)
        dev = uhpc_gpu_available() ? UHPC_DEVICE_GPU : UHPC_DEVICE_CPU;
    if (dev == UHPC_DEVICE_GPU ? uhpc_backend_gpu(&c->be) : uhpc_backend_cpu(&c->be))
        goto out;
    sum->device = dev;
    if (c->p.threads > 0)
        uhpc_cpu_set_threads(c->p.threads);

    /* state */
    double dmean = 0;
    for (size_t i = 0; i < c->sc.np; i++)
        dmean += 2 * c->sc.radius[i];
    dmean = c->sc.np ? dmean / (double)c->sc.np : 0;
    tp = uhpc_now();
    if (uhpc_sim_init_borrow(&c->sim, &c->sc, 0, c->p.skin_ratio * dmean, c->p.damping,
                             c->p.break_at_zero_cap))
        goto out;
    tm->neighbours_s = c->sim.t_neighbours;
    tm->forces_s = c->sim.t_forces;
    /* nested intervals of one clock: >= 0 but for the last bit of rounding */
    tm->init_s = fmax(0, uhpc_now() - tp - tm->neighbours_s - tm->forces_s);
    for (int k = 0; k < UHPC_NBONDTYPES; k++) {
        c->sim.bpar[k].softening = c->p.softening_id;
        c->sim.bpar[k].shrink = c->p.shrink_id;
        c->sim.bpar[k].damage_base = c->p.damage_base_id;
        c->sim.bpar[k].events = c->p.events_id;
        c->sim.bpar[k].rearm = c->p.rearm;
    }
    c->sim.wall_cd = uhpc_hertz_wall_damping(c->p.platen_restitution);
    c->sim.out_f32 = strcmp(c->p.gpu_outputs, "float") == 0;
    /* gpu_forces decides where given; else "deterministic": false asks for the atomic sums.
     * The gather stays the default: the atomic sums change N_f by round-off amplification
     * (docs/gpu.md, "Accuracy against the CPU") */
    c->sim.gpu_atomic =
        !strcmp(c->p.gpu_forces, "atomic") || (!c->p.gpu_forces[0] && c->p.deterministic == 0);
    tp = uhpc_now();
    double dtc = uhpc_sim_dt_critical(&c->sim);
    tm->dt_critical_s = uhpc_now() - tp;
    double dt = c->p.dt > 0 ? c->p.dt : (c->sc.dt > 0 ? c->sc.dt : c->p.dt_safety * dtc);
    const char *dt_src = c->p.dt > 0 ? pfile : o->scene_path;
    if (dt > dtc) {
        uhpc_error_set(UHPC_ERANGE,
                       "%s: key \"dt\" = %g s is above the critical time step %g s (Gershgorin "
                       "bound for this scene); use dt <= %g s or dt = 0 for %g x critical",
                       dt_src, dt, dtc, dtc, c->p.dt_safety);
        goto out;
    }
    c->sim.dt = dt;
    sum->dt = dt;
    sum->dt_critical = dtc;
    sum->dt_safety = dt / dtc;
    sum->n_particles = c->sc.np;
    for (size_t b = 0; b < c->sc.nb; b++)
        sum->n_bonds[c->sc.btype[b]]++;

    /* scratch directory for rolling snapshots and the checkpoint */
    snprintf(c->rundir, sizeof c->rundir, "%s.run", o->out_path);
    if (c->p.checkpoint_path[0]) {
        snprintf(c->ckpt, sizeof c->ckpt, "%s", c->p.checkpoint_path);
        if (check_checkpoint_path(c))
            goto out;
        c->ckpt_owned = !uhpc_file_exists(c->ckpt);
    } else {
        snprintf(c->ckpt, sizeof c->ckpt, "%s/checkpoint.h5", c->rundir);
        c->ckpt_owned = 1;
    }

    if (o->resume_path) {
        char sha[65];
        char *pj = NULL;
        if (uhpc_checkpoint_read(o->resume_path, &c->sim, &c->d, sha, &pj)) {
            free(pj);
            goto out;
        }
        free(pj);
        if (c->sim.dt != dt) {
            uhpc_error_set(UHPC_EFORMAT, "%s: checkpoint dt %g differs from the run's %g",
                           o->resume_path, c->sim.dt, dt);
            goto out;
        }
        c->resumed = 1;
        snprintf(c->ckpt, sizeof c->ckpt, "%s", o->resume_path);
        /* the checkpoint resumed from is removed at the end only when it is this run folder's */
        char own[4096], rp[PATH_MAX], op[PATH_MAX];
        snprintf(own, sizeof own, "%s/checkpoint.h5", c->rundir);
        c->ckpt_owned = realpath(own, op) && realpath(c->ckpt, rp) && strcmp(op, rp) == 0;
    } else {
        c->d.protocol = protocol;
        c->d.dt_crit = dtc;
        c->d.dt_safety = dt / dtc;
        c->d.ref_strength = ref_strength;
        c->d.ref_modulus = ref_modulus;
        if (protocol == UHPC_PROTOCOL_FATIGUE ? uhpc_protocol_fatigue_setup(c)
                                              : uhpc_protocol_static_setup(c))
            goto out;
    }
    c->rundir_made = !uhpc_file_exists(c->rundir);
    if (uhpc_mkdir_p(c->rundir) || lock_rundir(c))
        goto out;
    tp = uhpc_now();
    if (c->be.init(&c->be, &c->sim))
        goto out;
    tm->device_init_s += uhpc_now() - tp;
    c->be_ready = 1;
    c->t_last_ckpt = uhpc_now();
    if (!uhpc_quiet)
        uhpc_note("uhpc run: %zu particles, %zu bonds, dt = %.3g s (%.2f x critical %.3g s), "
                  "%s, %s%s%s%s",
                  c->sc.np, c->sc.nb, dt, dt / dtc, dtc,
                  protocol == UHPC_PROTOCOL_FATIGUE ? "fatigue" : "static", c->be.name,
                  dev == UHPC_DEVICE_GPU && c->sim.out_f32 ? " (float outputs)" : "",
                  dev == UHPC_DEVICE_GPU && c->sim.gpu_atomic ? " (atomic forces)" : "",
                  c->resumed ? ", resumed" : "");
    tp = uhpc_now();
    int lrc = protocol == UHPC_PROTOCOL_FATIGUE ? uhpc_protocol_fatigue_loop(c)
                                                : uhpc_protocol_static_loop(c);
    uhpc_run_progress_detach(c); /* the loop's progress is gone (also after an error) */
    if (lrc)
        goto out;
    tm->loop_s = fmax(0, uhpc_now() - tp - tm->first_advance_s);
    tp = uhpc_now();
    if (c->be.download(&c->be, &c->sim))
        goto out;
    tm->download_s = uhpc_now() - tp;
    sum->steps = c->sim.step;
    uhpc_results_ctx rc_ = {o->out_path,
                            o->scene_path,
                            c->scene_sha,
                            o->command_line,
                            dev == UHPC_DEVICE_GPU ? "gpu" : "cpu",
                            &c->p,
                            c->params_json};
    sum->wall_seconds = uhpc_now() - t0;
    tp = uhpc_now();
    if (uhpc_results_write(&rc_, &c->sim, &c->d, sum, &c->sc))
        goto out;
    tm->results_s = uhpc_now() - tp;
    rundir_cleanup(c);
    rc = 0;
out:
    if (prewarm_on)
        pthread_join(prewarm, NULL);
    if (rc && c->lock_fd >= 0)
        rundir_abandon(c);
    sum->wall_seconds = uhpc_now() - t0;
    tm->total_s = sum->wall_seconds;
    if (c->be_ready && c->be.destroy)
        c->be.destroy(&c->be);
    uhpc_sim_free(&c->sim);
    uhpc_scene_free(&c->sc);
    uhpc_driver_free(&c->d);
    free(c->params_json);
    free(c->pending);
    free(ck_params);
    if (root)
        json_decref(root);
    free(c);
    return rc;
}
