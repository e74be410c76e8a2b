/* Result tables, snapshots, checkpoints and the results file (layout: docs/formats.md). */
#include "solver_internal.h"
#include "uhpc/core.h"
#include "uhpc/h5util.h"
#include "uhpc/xdmf.h"

#include <hdf5.h>
#include <limits.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* ---------------- growable tables ---------------- */

#define GROW(ptr, cap, type)                                                                       \
    do {                                                                                           \
        void *np_ = realloc(ptr, (cap) * sizeof(type));                                            \
        if (!np_)                                                                                  \
            return uhpc_error_set(UHPC_ENOMEM, "out of memory for result tables");                 \
        ptr = np_;                                                                                 \
    } while (0)

static int ts_reserve(uhpc_ts *t, size_t need)
{
    if (need <= t->cap)
        return 0;
    size_t cap = t->cap ? t->cap : 256;
    while (cap < need)
        cap *= 2;
    GROW(t->time, cap, double);
    GROW(t->strain, cap, double);
    GROW(t->stress, cap, double);
    GROW(t->ft, cap, double);
    GROW(t->fb, cap, double);
    GROW(t->ke, cap, double);
    GROW(t->ee, cap, double);
    GROW(t->cycle, cap, int32_t);
    for (int k = 0; k < 3; k++)
        GROW(t->br[k], cap, long long);
    GROW(t->fat, cap, long long);
    t->cap = cap;
    return 0;
}

int uhpc_ts_push(uhpc_ts *t, const uhpc_reductions *r, int cycle)
{
    if (ts_reserve(t, t->n + 1))
        return -1;
    size_t i = t->n++;
    t->time[i] = r->time;
    t->strain[i] = r->strain;
    t->stress[i] = r->stress;
    t->ft[i] = r->F_top;
    t->fb[i] = r->F_bot;
    t->ke[i] = r->ke;
    t->ee[i] = r->ee;
    t->cycle[i] = cycle;
    for (int k = 0; k < 3; k++)
        t->br[k][i] = r->broken[k];
    t->fat[i] = r->fatigue_events;
    return 0;
}

static int cyc_reserve(uhpc_cyc *c, size_t need)
{
    if (need <= c->cap)
        return 0;
    size_t cap = c->cap ? c->cap : 64;
    while (cap < need)
        cap *= 2;
    GROW(c->cycle, cap, int32_t);
    GROW(c->smax, cap, double);
    GROW(c->smin, cap, double);
    GROW(c->pmax, cap, double);
    GROW(c->pmin, cap, double);
    GROW(c->stiff, cap, double);
    GROW(c->diss, cap, double);
    GROW(c->keee, cap, double);
    GROW(c->imb, cap, double);
    GROW(c->keee_pk, cap, double);
    GROW(c->imb_pk, cap, double);
    GROW(c->fat, cap, long long);
    for (int k = 0; k < 3; k++)
        GROW(c->br[k], cap, long long);
    c->cap = cap;
    return 0;
}

int uhpc_cyc_grow(uhpc_cyc *c)
{
    if (cyc_reserve(c, c->n + 1))
        return -1;
    c->n++;
    return 0;
}

void uhpc_driver_free(uhpc_driver *d)
{
    uhpc_ts *t = &d->ts;
    free(t->time), free(t->strain), free(t->stress), free(t->ft), free(t->fb), free(t->ke);
    free(t->ee), free(t->cycle), free(t->fat);
    for (int k = 0; k < 3; k++)
        free(t->br[k]), free(d->cyc.br[k]);
    uhpc_cyc *c = &d->cyc;
    free(c->cycle), free(c->smax), free(c->smin), free(c->pmax), free(c->pmin), free(c->stiff);
    free(c->diss), free(c->keee), free(c->imb), free(c->fat);
    free(c->keee_pk), free(c->imb_pk);
    free(d->snaps);
    memset(d, 0, sizeof *d);
}

/* ---------------- snapshots ---------------- */

int uhpc_snapshot_write(const uhpc_sim *s, const char *file, const uhpc_snapinfo *info)
{
    uhpc_h5_quiet();
    uhpc_out o;
    if (uhpc_out_begin(&o, file))
        return -1;
    double *st = malloc((9 * s->np + 1) * sizeof(double));
    double *bd = malloc((s->nb + 1) * sizeof(double));
    double *szz = malloc((s->np + 1) * sizeof(double));
    int32_t *bfe = malloc((s->nb + 1) * sizeof(int32_t));
    uint8_t *bb = malloc(s->nb + 1);
    hid_t f = uhpc_h5_create(o.tmp_path), g = -1;
    int rc = -1;
    if (!st || !bd || !bb || !szz || !bfe) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory for a snapshot");
        goto done;
    }
    if (f < 0) {
        uhpc_error_set(UHPC_EIO, "%s: cannot create snapshot file", file);
        goto done;
    }
    uhpc_sim_stress_tensors(s, st);
    for (size_t b = 0; b < s->nb; b++) {
        bd[b] = s->bs[b].d;
        bb[b] = (s->bs[b].flags & UHPC_BF_BROKEN) ? 1 : 0;
        bfe[b] = s->bs[b].n_fat_n + s->bs[b].n_fat_s;
    }
    for (size_t i = 0; i < s->np; i++)
        szz[i] = st[9 * i + 8];
    g = uhpc_h5_group(f, "snap", file);
    if (g < 0 || uhpc_h5_attr_int(g, "cycle", info->cycle, file) ||
        uhpc_h5_attr_double(g, "n_over_nf", NAN, file) ||
        uhpc_h5_attr_double(g, "time_s", info->time, file) ||
        uhpc_h5_attr_double(g, "stress_pa", info->stress, file) ||
        uhpc_h5_attr_double(g, "strain", info->strain, file) ||
        uhpc_h5_write(g, "position", H5T_NATIVE_DOUBLE, s->np, 3, s->x, file) ||
        uhpc_h5_write(g, "stress_tensor", H5T_NATIVE_DOUBLE, s->np, 9, st, file) ||
        uhpc_h5_write(g, "phase", H5T_NATIVE_UINT8, s->np, 0, s->phase, file) ||
        uhpc_h5_write(g, "bond_diameter", H5T_NATIVE_DOUBLE, s->nb, 0, bd, file) ||
        uhpc_h5_write(g, "bond_broken", H5T_NATIVE_UINT8, s->nb, 0, bb, file) ||
        uhpc_h5_write(g, "bond_type", H5T_NATIVE_UINT8, s->nb, 0, s->btype, file) ||
        uhpc_h5_write(g, "stress_zz", H5T_NATIVE_DOUBLE, s->np, 0, szz, file) ||
        uhpc_h5_write(g, "bond_fatigue_events", H5T_NATIVE_INT32, s->nb, 0, bfe, file) ||
        uhpc_xdmf_write_cells_f64(g, "xdmf_bond_diameter", s->np, s->nb, bd, file) ||
        uhpc_xdmf_write_cells_u8(g, "xdmf_bond_broken", s->np, s->nb, bb, file) ||
        uhpc_xdmf_write_cells_i32(g, "xdmf_bond_fatigue_events", s->np, s->nb, bfe, -1, file))
        goto done;
    rc = 0;
done:
    if (g >= 0)
        H5Gclose(g);
    if (uhpc_h5_close_file(f, file, rc == 0))
        rc = -1;
    free(st), free(bd), free(bb), free(szz), free(bfe);
    if (rc == 0)
        rc = uhpc_out_commit(&o);
    else
        uhpc_out_abort(&o);
    return rc;
}

/* ---------------- checkpoints ---------------- */

/* Per bond: 12 doubles (sigma, tau, Mt, Mb, d, cap, sigma_prev, tau_prev) and 4 ints. Format
 * version 1 had 15 doubles, the bond axis last; it is read with the axis skipped, since the
 * kinematics recomputes the axis from the positions (docs/model.md, "Previous bond axis"). */
#define BS_ND 12
#define BS_ND_V1 15
#define BS_NI 4
static void bs_pack(const uhpc_bond_state *b, double *d, int32_t *i)
{
    d[0] = b->sigma;
    memcpy(d + 1, b->tau, 3 * sizeof(double));
    d[4] = b->Mt;
    memcpy(d + 5, b->Mb, 3 * sizeof(double));
    d[8] = b->d;
    d[9] = b->cap;
    d[10] = b->sigma_prev;
    d[11] = b->tau_prev;
    i[0] = b->flags, i[1] = b->break_mode, i[2] = b->n_fat_n, i[3] = b->n_fat_s;
}
static void bs_unpack(uhpc_bond_state *b, const double *d, const int32_t *i)
{
    b->sigma = d[0];
    memcpy(b->tau, d + 1, 3 * sizeof(double));
    b->Mt = d[4];
    memcpy(b->Mb, d + 5, 3 * sizeof(double));
    b->d = d[8];
    b->cap = d[9];
    b->sigma_prev = d[10];
    b->tau_prev = d[11];
    b->flags = i[0], b->break_mode = i[1], b->n_fat_n = i[2], b->n_fat_s = i[3];
}

#define PL_ND 12
#define PL_NI 4 /* format version 3; versions 1-2 stored the first 3 (no reversal count) */
static void pl_pack(const uhpc_platen *p, double *d, long long *i)
{
    double v[PL_ND] = {p->z_bot, p->z_top, p->z_top0, p->v_top, p->speed, p->F_lo,
                       p->F_hi,  p->k_est, p->tau_c,  p->v_max, p->F_top, p->F_bot};
    memcpy(d, v, sizeof v);
    i[0] = p->mode, i[1] = p->steps_ramp, i[2] = p->steps_cycle, i[3] = p->n_rev;
}
static void pl_unpack(uhpc_platen *p, const double *d, const long long *i)
{
    p->z_bot = d[0], p->z_top = d[1], p->z_top0 = d[2], p->v_top = d[3], p->speed = d[4];
    p->F_lo = d[5], p->F_hi = d[6], p->k_est = d[7], p->tau_c = d[8], p->v_max = d[9];
    p->F_top = d[10], p->F_bot = d[11];
    p->mode = (int)i[0], p->steps_ramp = i[1], p->steps_cycle = i[2], p->n_rev = i[3];
}

/* driver scalars by name: X(name, fin) for doubles (fin 1: must be finite, 0: any number but
 * NaN, -1: NaN allowed, "not seen yet"), Y(name) for long long / int fields */
/* one name a line: clang-format reflows these lists differently from version to version */
/* clang-format off */
#define DRV_D(X)                                                                                   \
    X(peak_stress, 0)                                                                              \
    X(peak_strain, 0)                                                                              \
    X(c_smax, 0)                                                                                   \
    X(c_smin, 0)                                                                                   \
    X(c_pmax, 0)                                                                                   \
    X(c_pmin, 0)                                                                                   \
    X(c_work, 0)                                                                                   \
    X(c_keee, 0)                                                                                   \
    X(c_imb, 0)                                                                                    \
    X(c_keee_pk, -1)                                                                               \
    X(c_imb_pk, -1)                                                                                \
    X(strain_max_first, 0)                                                                         \
    X(F_lo, 1)                                                                                     \
    X(F_hi, 1)                                                                                     \
    X(ref_strength, 1)                                                                             \
    X(ref_modulus, 0)                                                                              \
    X(dt_crit, 1)                                                                                  \
    X(dt_safety, 1)
/* Y(name, lo, hi): the range a checkpoint's value must lie in (docs/run.md, checkpoints) */
#define DRV_I(Y)                                                                                   \
    Y(protocol, 0, 1)                                                                              \
    Y(rolling_interval, 0, 1LL << 40)                                                              \
    Y(peak_row, -1, 1LL << 40)                                                                     \
    Y(done, 0, 1)                                                                                  \
    Y(cur_cycle, 0, INT32_MAX)                                                                     \
    Y(c_fat0, 0, 1LL << 62)                                                                        \
    Y(n_f, -1, INT32_MAX)                                                                          \
    Y(failed, 0, 1)                                                                                \
    Y(steps_cycle, 0, 1LL << 40)                                                                   \
    Y(steps_ramp, 0, 1LL << 40)                                                                    \
    Y(output_every, 1, 1000000000)                                                                 \
    Y(rows_since_ckpt, 0, 1LL << 40)
/* clang-format on */

/* Snapshot scratch paths in a checkpoint: a file beside the checkpoint is stored by its name
 * alone and resolved against the checkpoint's folder on reading, so a run folder can be resumed
 * from any working directory or after being moved; other files are stored absolute. */
static void dir_of(const char *path, char *dir, size_t n)
{
    const char *sl = strrchr(path, '/');
    if (!sl)
        snprintf(dir, n, ".");
    else if (sl == path)
        snprintf(dir, n, "/");
    else
        snprintf(dir, n, "%.*s", (int)(sl - path), path);
}

static void snap_path_store(const char *ckpt, const char *snap, char out[4096])
{
    char cd[4096], sd[4096], rc[PATH_MAX], rs[PATH_MAX];
    dir_of(ckpt, cd, sizeof cd);
    dir_of(snap, sd, sizeof sd);
    const char *base = strrchr(snap, '/');
    base = base ? base + 1 : snap;
    memset(out, 0, 4096);
    if (realpath(cd, rc) && realpath(sd, rs) && strcmp(rc, rs) == 0)
        snprintf(out, 4096, "%s", base);
    else if (snap[0] != '/' && realpath(sd, rs))
        snprintf(out, 4096, "%s/%s", rs, base);
    else
        snprintf(out, 4096, "%s", snap);
}

/* stored -> usable path: relative names against the checkpoint's folder; checkpoints written
 * before stored paths relative to the working directory, which is the fallback */
static void snap_path_resolve(const char *ckpt, const char *stored, char out[4096])
{
    if (stored[0] == '/') {
        snprintf(out, 4096, "%s", stored);
        return;
    }
    char cd[4096];
    dir_of(ckpt, cd, sizeof cd);
    snprintf(out, 4096, "%.2000s/%.2000s", cd, stored);
    if (!uhpc_file_exists(out) && uhpc_file_exists(stored))
        snprintf(out, 4096, "%s", stored);
}

int uhpc_checkpoint_write(const char *path, const uhpc_sim *s, const uhpc_driver *d,
                          const char *scene_sha, const char *params_json)
{
    uhpc_h5_quiet();
    uhpc_out o;
    if (uhpc_out_begin(&o, path))
        return -1;
    hid_t f = uhpc_h5_create(o.tmp_path);
    hid_t g = -1, h = -1;
    size_t nb = s->nb;
    double *bd = malloc((BS_ND * nb + 1) * sizeof(double));
    int32_t *bi = malloc((BS_NI * nb + 1) * sizeof(int32_t));
    char *names = calloc(d->nsnaps + 1, 64), *files = calloc(d->nsnaps + 1, 4096);
    double *sd = calloc(4 * d->nsnaps + 1, sizeof(double));
    long long *si = calloc(2 * d->nsnaps + 1, sizeof(long long));
    int rc = -1;
    if (f < 0 || !bd || !bi || !names || !files || !sd || !si) {
        uhpc_error_set(f < 0 ? UHPC_EIO : UHPC_ENOMEM, "%s: cannot write checkpoint", path);
        goto done;
    }
    for (size_t b = 0; b < nb; b++)
        bs_pack(&s->bs[b], bd + BS_ND * b, bi + BS_NI * b);
    double pd[PL_ND];
    long long pi[PL_NI] = {0};
    pl_pack(&s->pl, pd, pi);
    g = uhpc_h5_group(f, "sim", path);
    if (g < 0 || uhpc_h5_attr_string(f, "format", "uhpc-checkpoint", path) ||
        uhpc_h5_attr_int(f, "format_version", 3, path) ||
        uhpc_h5_attr_string(f, "scene_sha256", scene_sha, path) ||
        uhpc_h5_attr_string(f, "params_json", params_json, path) ||
        uhpc_h5_attr_int(g, "np", (long long)s->np, path) ||
        uhpc_h5_attr_int(g, "nb", (long long)nb, path) ||
        uhpc_h5_attr_int(g, "nc", (long long)s->nc, path) ||
        uhpc_h5_attr_int(g, "step", s->step, path) ||
        uhpc_h5_attr_int(g, "n_rebuilds", s->n_rebuilds, path) ||
        uhpc_h5_attr_double(g, "dt", s->dt, path) ||
        uhpc_h5_write(g, "x", H5T_NATIVE_DOUBLE, s->np, 3, s->x, path) ||
        uhpc_h5_write(g, "v", H5T_NATIVE_DOUBLE, s->np, 3, s->v, path) ||
        uhpc_h5_write(g, "w", H5T_NATIVE_DOUBLE, s->np, 3, s->w, path) ||
        uhpc_h5_write(g, "f", H5T_NATIVE_DOUBLE, s->np, 3, s->f, path) ||
        uhpc_h5_write(g, "t", H5T_NATIVE_DOUBLE, s->np, 3, s->t, path) ||
        uhpc_h5_write(g, "x_ref", H5T_NATIVE_DOUBLE, s->np, 3, s->x_ref, path) ||
        uhpc_h5_write(g, "wall_ft", H5T_NATIVE_DOUBLE, s->np, 6, s->wall_ft, path) ||
        uhpc_h5_write(g, "wall_f", H5T_NATIVE_DOUBLE, s->np, 6, s->wall_f, path) ||
        uhpc_h5_write(g, "wall_e", H5T_NATIVE_DOUBLE, s->np, 0, s->wall_e, path) ||
        uhpc_h5_write(g, "bond_state_d", H5T_NATIVE_DOUBLE, nb, BS_ND, bd, path) ||
        uhpc_h5_write(g, "bond_state_i", H5T_NATIVE_INT32, nb, BS_NI, bi, path) ||
        uhpc_h5_write(g, "bond_fi", H5T_NATIVE_DOUBLE, nb, 3, s->bond_fi, path) ||
        uhpc_h5_write(g, "bond_ti", H5T_NATIVE_DOUBLE, nb, 3, s->bond_ti, path) ||
        uhpc_h5_write(g, "bond_tj", H5T_NATIVE_DOUBLE, nb, 3, s->bond_tj, path) ||
        uhpc_h5_write(g, "bond_e", H5T_NATIVE_DOUBLE, nb, 0, s->bond_e, path) ||
        uhpc_h5_write(g, "ci", H5T_NATIVE_INT32, s->nc, 0, s->ci, path) ||
        uhpc_h5_write(g, "cj", H5T_NATIVE_INT32, s->nc, 0, s->cj, path) ||
        uhpc_h5_write(g, "c_ft", H5T_NATIVE_DOUBLE, s->nc, 3, s->c_ft, path) ||
        uhpc_h5_write(g, "c_fi", H5T_NATIVE_DOUBLE, s->nc, 3, s->c_fi, path) ||
        uhpc_h5_write(g, "c_ti", H5T_NATIVE_DOUBLE, s->nc, 3, s->c_ti, path) ||
        uhpc_h5_write(g, "c_tj", H5T_NATIVE_DOUBLE, s->nc, 3, s->c_tj, path) ||
        uhpc_h5_write(g, "c_e", H5T_NATIVE_DOUBLE, s->nc, 0, s->c_e, path) ||
        uhpc_h5_write(g, "platen_d", H5T_NATIVE_DOUBLE, PL_ND, 0, pd, path) ||
        uhpc_h5_write(g, "platen_i", H5T_NATIVE_LLONG, PL_NI, 0, pi, path))
        goto done;
    h = uhpc_h5_group(f, "driver", path);
    if (h < 0)
        goto done;
#define XD(n, fin)                                                                                 \
    if (uhpc_h5_attr_double(h, #n, d->n, path))                                                    \
        goto done;
#define XI(n, lo, hi)                                                                              \
    if (uhpc_h5_attr_int(h, #n, (long long)d->n, path))                                            \
        goto done;
    DRV_D(XD)
    DRV_I(XI)
#undef XD
#undef XI
    for (int k = 0; k < 3; k++) {
        char nm[32];
        snprintf(nm, sizeof nm, "c_br0_%d", k);
        if (uhpc_h5_attr_int(h, nm, d->c_br0[k], path))
            goto done;
    }
    const uhpc_ts *t = &d->ts;
    const uhpc_cyc *c = &d->cyc;
    if (uhpc_h5_write(h, "ts_time", H5T_NATIVE_DOUBLE, t->n, 0, t->time, path) ||
        uhpc_h5_write(h, "ts_strain", H5T_NATIVE_DOUBLE, t->n, 0, t->strain, path) ||
        uhpc_h5_write(h, "ts_stress", H5T_NATIVE_DOUBLE, t->n, 0, t->stress, path) ||
        uhpc_h5_write(h, "ts_ft", H5T_NATIVE_DOUBLE, t->n, 0, t->ft, path) ||
        uhpc_h5_write(h, "ts_fb", H5T_NATIVE_DOUBLE, t->n, 0, t->fb, path) ||
        uhpc_h5_write(h, "ts_ke", H5T_NATIVE_DOUBLE, t->n, 0, t->ke, path) ||
        uhpc_h5_write(h, "ts_ee", H5T_NATIVE_DOUBLE, t->n, 0, t->ee, path) ||
        uhpc_h5_write(h, "ts_cycle", H5T_NATIVE_INT32, t->n, 0, t->cycle, path) ||
        uhpc_h5_write(h, "ts_br0", H5T_NATIVE_LLONG, t->n, 0, t->br[0], path) ||
        uhpc_h5_write(h, "ts_br1", H5T_NATIVE_LLONG, t->n, 0, t->br[1], path) ||
        uhpc_h5_write(h, "ts_br2", H5T_NATIVE_LLONG, t->n, 0, t->br[2], path) ||
        uhpc_h5_write(h, "ts_fat", H5T_NATIVE_LLONG, t->n, 0, t->fat, path) ||
        uhpc_h5_write(h, "cy_cycle", H5T_NATIVE_INT32, c->n, 0, c->cycle, path) ||
        uhpc_h5_write(h, "cy_smax", H5T_NATIVE_DOUBLE, c->n, 0, c->smax, path) ||
        uhpc_h5_write(h, "cy_smin", H5T_NATIVE_DOUBLE, c->n, 0, c->smin, path) ||
        uhpc_h5_write(h, "cy_pmax", H5T_NATIVE_DOUBLE, c->n, 0, c->pmax, path) ||
        uhpc_h5_write(h, "cy_pmin", H5T_NATIVE_DOUBLE, c->n, 0, c->pmin, path) ||
        uhpc_h5_write(h, "cy_stiff", H5T_NATIVE_DOUBLE, c->n, 0, c->stiff, path) ||
        uhpc_h5_write(h, "cy_diss", H5T_NATIVE_DOUBLE, c->n, 0, c->diss, path) ||
        uhpc_h5_write(h, "cy_keee", H5T_NATIVE_DOUBLE, c->n, 0, c->keee, path) ||
        uhpc_h5_write(h, "cy_imb", H5T_NATIVE_DOUBLE, c->n, 0, c->imb, path) ||
        uhpc_h5_write(h, "cy_keee_pk", H5T_NATIVE_DOUBLE, c->n, 0, c->keee_pk, path) ||
        uhpc_h5_write(h, "cy_imb_pk", H5T_NATIVE_DOUBLE, c->n, 0, c->imb_pk, path) ||
        uhpc_h5_write(h, "cy_fat", H5T_NATIVE_LLONG, c->n, 0, c->fat, path) ||
        uhpc_h5_write(h, "cy_br0", H5T_NATIVE_LLONG, c->n, 0, c->br[0], path) ||
        uhpc_h5_write(h, "cy_br1", H5T_NATIVE_LLONG, c->n, 0, c->br[1], path) ||
        uhpc_h5_write(h, "cy_br2", H5T_NATIVE_LLONG, c->n, 0, c->br[2], path))
        goto done;
    for (size_t k = 0; k < d->nsnaps; k++) {
        memcpy(names + 64 * k, d->snaps[k].name, 64);
        snap_path_store(path, d->snaps[k].file, files + 4096 * k);
        sd[4 * k] = d->snaps[k].time, sd[4 * k + 1] = d->snaps[k].stress;
        sd[4 * k + 2] = d->snaps[k].strain;
        si[2 * k] = d->snaps[k].cycle, si[2 * k + 1] = d->snaps[k].kind;
    }
    if (uhpc_h5_attr_int(h, "nsnaps", (long long)d->nsnaps, path) ||
        uhpc_h5_write(h, "snap_names", H5T_NATIVE_CHAR, d->nsnaps, 64, names, path) ||
        uhpc_h5_write(h, "snap_files", H5T_NATIVE_CHAR, d->nsnaps, 4096, files, path) ||
        uhpc_h5_write(h, "snap_d", H5T_NATIVE_DOUBLE, d->nsnaps, 4, sd, path) ||
        uhpc_h5_write(h, "snap_i", H5T_NATIVE_LLONG, d->nsnaps, 2, si, path))
        goto done;
    rc = 0;
done:
    if (h >= 0)
        H5Gclose(h);
    if (g >= 0)
        H5Gclose(g);
    if (uhpc_h5_close_file(f, path, rc == 0))
        rc = -1;
    free(bd), free(bi), free(names), free(files), free(sd), free(si);
    if (rc == 0)
        rc = uhpc_out_commit(&o);
    else
        uhpc_out_abort(&o);
    return rc;
}

/* ---- checkpoint validation: every value the run loop divides by, indexes with or loops on is
 * checked against its range (docs/run.md, "Checkpoint validation") ---- */
typedef struct {
    const char *name;
    size_t off; /* offsetof the array in uhpc_sim */
    int per;    /* 0: per particle, 1: per bond, 2: per contact */
    int width;  /* values per element */
} ck_array;

static const ck_array ck_finite[] = {
    {"/sim/x", offsetof(uhpc_sim, x), 0, 3},
    {"/sim/v", offsetof(uhpc_sim, v), 0, 3},
    {"/sim/w", offsetof(uhpc_sim, w), 0, 3},
    {"/sim/f", offsetof(uhpc_sim, f), 0, 3},
    {"/sim/t", offsetof(uhpc_sim, t), 0, 3},
    {"/sim/x_ref", offsetof(uhpc_sim, x_ref), 0, 3},
    {"/sim/wall_ft", offsetof(uhpc_sim, wall_ft), 0, 6},
    {"/sim/wall_f", offsetof(uhpc_sim, wall_f), 0, 6},
    {"/sim/wall_e", offsetof(uhpc_sim, wall_e), 0, 1},
    {"/sim/bond_fi", offsetof(uhpc_sim, bond_fi), 1, 3},
    {"/sim/bond_ti", offsetof(uhpc_sim, bond_ti), 1, 3},
    {"/sim/bond_tj", offsetof(uhpc_sim, bond_tj), 1, 3},
    {"/sim/bond_e", offsetof(uhpc_sim, bond_e), 1, 1},
    {"/sim/c_ft", offsetof(uhpc_sim, c_ft), 2, 3},
    {"/sim/c_fi", offsetof(uhpc_sim, c_fi), 2, 3},
    {"/sim/c_ti", offsetof(uhpc_sim, c_ti), 2, 3},
    {"/sim/c_tj", offsetof(uhpc_sim, c_tj), 2, 3},
    {"/sim/c_e", offsetof(uhpc_sim, c_e), 2, 1},
};

static int snap_name_ok(const char *n)
{
    if (!*n)
        return 0;
    for (const char *p = n; *p; p++)
        if (!((*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z') || (*p >= '0' && *p <= '9') ||
              *p == '_' || *p == '-'))
            return 0;
    return 1;
}

static int checkpoint_validate(const char *path, const uhpc_sim *s, const uhpc_driver *d)
{
    if (s->step < 0 || s->n_rebuilds < 0)
        return uhpc_error_set(UHPC_EFORMAT, "%s: /sim step %lld, n_rebuilds %lld, expected >= 0",
                              path, (long long)s->step, (long long)s->n_rebuilds);
    if (!(s->dt >= 1e-15 && s->dt <= 1.0))
        return uhpc_error_set(UHPC_EFORMAT, "%s: /sim dt = %g s, expected 1e-15 .. 1 s", path,
                              s->dt);
    for (size_t t = 0; t < sizeof ck_finite / sizeof ck_finite[0]; t++) {
        const ck_array *a = &ck_finite[t];
        const double *v = *(double *const *)((const char *)s + a->off);
        size_t n = (a->per == 0 ? s->np : a->per == 1 ? s->nb : s->nc) * (size_t)a->width;
        for (size_t i = 0; i < n; i++)
            if (!isfinite(v[i]))
                return uhpc_error_set(UHPC_EFORMAT, "%s: %s row %zu holds %g, expected finite",
                                      path, a->name, i / (size_t)a->width, v[i]);
    }
    for (size_t i = 0; i < 3 * s->np; i++)
        if (fabs(s->x[i]) > 1e3)
            return uhpc_error_set(UHPC_EFORMAT, "%s: /sim/x row %zu = %g m, expected |x| <= 1000 m",
                                  path, i / 3, s->x[i]);
    for (size_t b = 0; b < s->nb; b++) {
        const uhpc_bond_state *bs = &s->bs[b];
        const double v[5] = {bs->sigma, bs->Mt, bs->d, bs->sigma_prev, bs->tau_prev};
        int fin = 1;
        for (int k = 0; k < 5; k++)
            fin = fin && isfinite(v[k]);
        for (int k = 0; k < 3; k++)
            fin = fin && isfinite(bs->tau[k]) && isfinite(bs->Mb[k]);
        if (!fin || isnan(bs->cap) || bs->d < 0)
            return uhpc_error_set(UHPC_EFORMAT,
                                  "%s: /sim/bond_state_d row %zu holds a non-finite value or a "
                                  "negative diameter",
                                  path, b);
        if ((bs->flags &
             ~(UHPC_BF_BROKEN | UHPC_BF_YIELDED | UHPC_BF_DAMAGED_N | UHPC_BF_DAMAGED_S)) ||
            bs->break_mode < 0 || bs->break_mode > UHPC_BREAK_SOFTENED || bs->n_fat_n < 0 ||
            bs->n_fat_s < 0)
            return uhpc_error_set(
                UHPC_EFORMAT,
                "%s: /sim/bond_state_i row %zu = (%d, %d, %d, %d), expected flags "
                "0..15, break mode 0..3, event counts >= 0",
                path, b, bs->flags, bs->break_mode, bs->n_fat_n, bs->n_fat_s);
    }
    for (size_t c = 0; c < s->nc; c++)
        if (s->ci[c] < 0 || s->cj[c] < 0 || (size_t)s->ci[c] >= s->np ||
            (size_t)s->cj[c] >= s->np || s->ci[c] == s->cj[c])
            return uhpc_error_set(
                UHPC_EFORMAT,
                "%s: contact %zu joins particles %d and %d, expected two distinct "
                "indices in 0..%zu",
                path, c, s->ci[c], s->cj[c], s->np - 1);
    const uhpc_platen *pl = &s->pl;
    const double pv[PL_ND] = {pl->z_bot, pl->z_top, pl->z_top0, pl->v_top, pl->speed, pl->F_lo,
                              pl->F_hi,  pl->k_est, pl->tau_c,  pl->v_max, pl->F_top, pl->F_bot};
    for (int k = 0; k < PL_ND; k++)
        if (!isfinite(pv[k]))
            return uhpc_error_set(UHPC_EFORMAT, "%s: /sim/platen_d[%d] = %g, expected finite", path,
                                  k, pv[k]);
    if (pl->mode < UHPC_PLATEN_FIXED || pl->mode > UHPC_PLATEN_REVERSAL)
        return uhpc_error_set(UHPC_EFORMAT, "%s: /sim/platen_i[0] (mode) = %d, expected 0..3", path,
                              pl->mode);
    if (pl->n_rev < 0 || (pl->mode == UHPC_PLATEN_REVERSAL && !(pl->speed > 0)))
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: /sim/platen_i[3] (reversals) = %lld, speed %g, expected >= 0 "
                              "and a positive speed under force reversal",
                              path, pl->n_rev, pl->speed);
    if (pl->steps_ramp < 0 || pl->steps_cycle < 0 ||
        (pl->mode == UHPC_PLATEN_FORCE && (pl->steps_cycle < 2 || pl->steps_ramp < 1)))
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: /sim/platen_i steps_ramp = %lld, steps_cycle = %lld, expected "
                              ">= 1 and >= 2 under force control",
                              path, pl->steps_ramp, pl->steps_cycle);
    if (d->protocol == 1 && (d->steps_cycle < 2 || d->steps_ramp < 1 || d->rolling_interval < 1))
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: /driver steps_cycle = %lld, steps_ramp = %lld, rolling_interval "
                              "= %lld, expected >= 2, >= 1 and >= 1 for a fatigue run",
                              path, d->steps_cycle, d->steps_ramp, d->rolling_interval);
    for (size_t i = 0; i < d->ts.n; i++)
        if (d->ts.cycle[i] < 0)
            return uhpc_error_set(UHPC_EFORMAT, "%s: /driver/ts_cycle row %zu = %d, expected >= 0",
                                  path, i, d->ts.cycle[i]);
    for (size_t k = 0; k < d->nsnaps; k++) {
        const uhpc_snapinfo *si = &d->snaps[k];
        if (!snap_name_ok(si->name) || si->kind < 0 || si->kind > 2 || si->cycle < 0)
            return uhpc_error_set(
                UHPC_EFORMAT,
                "%s: snapshot %zu (name \"%.63s\", kind %d, cycle %lld): expected "
                "a name of letters, digits, _ or -, kind 0..2, cycle >= 0",
                path, k, si->name, si->kind, si->cycle);
    }
    return 0;
}

int uhpc_checkpoint_read(const char *path, uhpc_sim *s, uhpc_driver *d, char scene_sha[65],
                         char **params_json)
{
    uhpc_h5_quiet();
    *params_json = NULL;
    if (!uhpc_file_exists(path))
        return uhpc_error_set(UHPC_ENOTFOUND, "%s: no such checkpoint", path);
    if (H5Fis_hdf5(path) <= 0)
        return uhpc_error_set(UHPC_EFORMAT, "%s: not an HDF5 file", path);
    hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT), g = -1, h = -1;
    double *bd = NULL;
    int32_t *bi = NULL;
    char *names = NULL, *files = NULL;
    double *sd = NULL;
    long long *si = NULL;
    int rc = -1;
    char fmt[64] = "";
    long long np, nb, nc, ns, version;
    int nd = BS_ND; /* doubles per bond state in this file's format version */
    if (f < 0) {
        uhpc_error_set(UHPC_EFORMAT, "%s: cannot open", path);
        goto done;
    }
    if (uhpc_h5_get_attr_string(f, "format", fmt, sizeof fmt, path))
        goto done;
    if (strcmp(fmt, "uhpc-checkpoint")) {
        uhpc_error_set(UHPC_EFORMAT, "%s: format \"%s\", expected uhpc-checkpoint", path, fmt);
        goto done;
    }
    if (uhpc_h5_get_attr_int(f, "format_version", &version, path))
        goto done;
    if (version < 1 || version > 3) {
        uhpc_error_set(UHPC_EFORMAT, "%s: checkpoint format_version %lld, expected 1, 2 or 3", path,
                       version);
        goto done;
    }
    if (version == 1)
        nd = BS_ND_V1;
    if (uhpc_h5_get_attr_string(f, "scene_sha256", scene_sha, 65, path) ||
        uhpc_h5_get_attr_string_alloc(f, "params_json", UHPC_PARAMS_JSON_MAX, params_json, path))
        goto done;
    g = H5Gopen2(f, "sim", H5P_DEFAULT);
    h = H5Gopen2(f, "driver", H5P_DEFAULT);
    if (g < 0 || h < 0) {
        uhpc_error_set(UHPC_EFORMAT, "%s: missing /sim or /driver", path);
        goto done;
    }
    if (uhpc_h5_get_attr_int(g, "np", &np, path) || uhpc_h5_get_attr_int(g, "nb", &nb, path) ||
        uhpc_h5_get_attr_int(g, "nc", &nc, path))
        goto done;
    if ((size_t)np != s->np || (size_t)nb != s->nb) {
        uhpc_error_set(UHPC_EFORMAT,
                       "%s: checkpoint has %lld particles and %lld bonds, the scene %zu and %zu",
                       path, np, nb, s->np, s->nb);
        goto done;
    }
    /* declared counts must match the stored datasets before anything is allocated from them */
    long long nc_rows = uhpc_h5_rows(g, "ci", H5T_NATIVE_INT32, 0, path);
    if (nc_rows < 0)
        goto done;
    if (nc != nc_rows) {
        uhpc_error_set(UHPC_EFORMAT, "%s: attribute /sim/nc = %lld but /sim/ci has %lld rows", path,
                       nc, nc_rows);
        goto done;
    }
    /* contact list of the checkpoint replaces the one built at init */
    size_t cap = (size_t)nc + 16;
    free(s->ci), free(s->cj), free(s->c_ft), free(s->c_fi), free(s->c_ti), free(s->c_tj);
    free(s->c_e);
    s->ci = calloc(cap, sizeof(int32_t)), s->cj = calloc(cap, sizeof(int32_t));
    s->c_ft = calloc(3 * cap, sizeof(double)), s->c_fi = calloc(3 * cap, sizeof(double));
    s->c_ti = calloc(3 * cap, sizeof(double)), s->c_tj = calloc(3 * cap, sizeof(double));
    s->c_e = calloc(cap, sizeof(double));
    s->nc = (size_t)nc;
    s->nc_cap = cap;
    bd = malloc((nd * nb + 1) * sizeof(double));
    bi = malloc((BS_NI * nb + 1) * sizeof(int32_t));
    if (!s->ci || !s->cj || !s->c_ft || !s->c_fi || !s->c_ti || !s->c_tj || !s->c_e || !bd || !bi) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory reading %s", path);
        goto done;
    }
    double pd[PL_ND];
    long long pi[PL_NI] = {0};
    if (uhpc_h5_get_attr_int(g, "step", &s->step, path) ||
        uhpc_h5_get_attr_int(g, "n_rebuilds", &s->n_rebuilds, path) ||
        uhpc_h5_get_attr_double(g, "dt", &s->dt, path) ||
        uhpc_h5_read(g, "x", H5T_NATIVE_DOUBLE, np, 3, s->x, path) ||
        uhpc_h5_read(g, "v", H5T_NATIVE_DOUBLE, np, 3, s->v, path) ||
        uhpc_h5_read(g, "w", H5T_NATIVE_DOUBLE, np, 3, s->w, path) ||
        uhpc_h5_read(g, "f", H5T_NATIVE_DOUBLE, np, 3, s->f, path) ||
        uhpc_h5_read(g, "t", H5T_NATIVE_DOUBLE, np, 3, s->t, path) ||
        uhpc_h5_read(g, "x_ref", H5T_NATIVE_DOUBLE, np, 3, s->x_ref, path) ||
        uhpc_h5_read(g, "wall_ft", H5T_NATIVE_DOUBLE, np, 6, s->wall_ft, path) ||
        uhpc_h5_read(g, "wall_f", H5T_NATIVE_DOUBLE, np, 6, s->wall_f, path) ||
        uhpc_h5_read(g, "wall_e", H5T_NATIVE_DOUBLE, np, 0, s->wall_e, path) ||
        uhpc_h5_read(g, "bond_state_d", H5T_NATIVE_DOUBLE, nb, nd, bd, path) ||
        uhpc_h5_read(g, "bond_state_i", H5T_NATIVE_INT32, nb, BS_NI, bi, path) ||
        uhpc_h5_read(g, "bond_fi", H5T_NATIVE_DOUBLE, nb, 3, s->bond_fi, path) ||
        uhpc_h5_read(g, "bond_ti", H5T_NATIVE_DOUBLE, nb, 3, s->bond_ti, path) ||
        uhpc_h5_read(g, "bond_tj", H5T_NATIVE_DOUBLE, nb, 3, s->bond_tj, path) ||
        uhpc_h5_read(g, "bond_e", H5T_NATIVE_DOUBLE, nb, 0, s->bond_e, path) ||
        uhpc_h5_read(g, "ci", H5T_NATIVE_INT32, nc, 0, s->ci, path) ||
        uhpc_h5_read(g, "cj", H5T_NATIVE_INT32, nc, 0, s->cj, path) ||
        uhpc_h5_read(g, "c_ft", H5T_NATIVE_DOUBLE, nc, 3, s->c_ft, path) ||
        uhpc_h5_read(g, "c_fi", H5T_NATIVE_DOUBLE, nc, 3, s->c_fi, path) ||
        uhpc_h5_read(g, "c_ti", H5T_NATIVE_DOUBLE, nc, 3, s->c_ti, path) ||
        uhpc_h5_read(g, "c_tj", H5T_NATIVE_DOUBLE, nc, 3, s->c_tj, path) ||
        uhpc_h5_read(g, "c_e", H5T_NATIVE_DOUBLE, nc, 0, s->c_e, path) ||
        uhpc_h5_read(g, "platen_d", H5T_NATIVE_DOUBLE, PL_ND, 0, pd, path) ||
        uhpc_h5_read(g, "platen_i", H5T_NATIVE_LLONG, version >= 3 ? PL_NI : 3, 0, pi, path))
        goto done;
    for (long long b = 0; b < nb; b++)
        bs_unpack(&s->bs[b], bd + nd * b, bi + BS_NI * b);
    pl_unpack(&s->pl, pd, pi);
    for (long long c = 0; c < nc; c++)
        if (s->ci[c] < 0 || s->cj[c] < 0 || s->ci[c] >= np || s->cj[c] >= np) {
            uhpc_error_set(UHPC_EFORMAT, "%s: contact %lld has bad particle indices", path, c);
            goto done;
        }
    {
        /* rebuild the contact incidence from the loaded list (same code path as a rebuild) */
        if (uhpc_sim_contact_csr(s))
            goto done;
    }
    memset(d, 0, sizeof *d);
    long long iv;
    double dv;
#define XD(n, fin)                                                                                 \
    if (uhpc_h5_get_attr_double(h, #n, &dv, path))                                                 \
        goto done;                                                                                 \
    if ((fin >= 0 && isnan(dv)) || (fin > 0 && !isfinite(dv))) {                                   \
        uhpc_error_set(UHPC_EFORMAT, "%s: attribute /driver/%s = %g, expected %s", path, #n, dv,   \
                       fin ? "a finite number" : "a number (not NaN)");                            \
        goto done;                                                                                 \
    }                                                                                              \
    d->n = dv;
#define XI(n, lo, hi)                                                                              \
    if (uhpc_h5_get_attr_int(h, #n, &iv, path))                                                    \
        goto done;                                                                                 \
    if (iv < (long long)(lo) || iv > (long long)(hi)) {                                            \
        uhpc_error_set(UHPC_EFORMAT, "%s: attribute /driver/%s = %lld, expected %lld .. %lld",     \
                       path, #n, iv, (long long)(lo), (long long)(hi));                            \
        goto done;                                                                                 \
    }                                                                                              \
    d->n = iv;
    DRV_D(XD)
    DRV_I(XI)
#undef XD
#undef XI
    for (int k = 0; k < 3; k++) {
        char nm[32];
        snprintf(nm, sizeof nm, "c_br0_%d", k);
        if (uhpc_h5_get_attr_int(h, nm, &d->c_br0[k], path))
            goto done;
    }
    long long nt = uhpc_h5_rows(h, "ts_time", H5T_NATIVE_DOUBLE, 0, path),
              ncy = uhpc_h5_rows(h, "cy_cycle", H5T_NATIVE_INT32, 0, path);
    if (nt < 0 || ncy < 0 || ts_reserve(&d->ts, (size_t)nt + 1) ||
        cyc_reserve(&d->cyc, (size_t)ncy + 1))
        goto done;
    d->ts.n = (size_t)nt;
    d->cyc.n = (size_t)ncy;
    uhpc_ts *t = &d->ts;
    uhpc_cyc *c = &d->cyc;
    if (uhpc_h5_read(h, "ts_time", H5T_NATIVE_DOUBLE, nt, 0, t->time, path) ||
        uhpc_h5_read(h, "ts_strain", H5T_NATIVE_DOUBLE, nt, 0, t->strain, path) ||
        uhpc_h5_read(h, "ts_stress", H5T_NATIVE_DOUBLE, nt, 0, t->stress, path) ||
        uhpc_h5_read(h, "ts_ft", H5T_NATIVE_DOUBLE, nt, 0, t->ft, path) ||
        uhpc_h5_read(h, "ts_fb", H5T_NATIVE_DOUBLE, nt, 0, t->fb, path) ||
        uhpc_h5_read(h, "ts_ke", H5T_NATIVE_DOUBLE, nt, 0, t->ke, path) ||
        uhpc_h5_read(h, "ts_ee", H5T_NATIVE_DOUBLE, nt, 0, t->ee, path) ||
        uhpc_h5_read(h, "ts_cycle", H5T_NATIVE_INT32, nt, 0, t->cycle, path) ||
        uhpc_h5_read(h, "ts_br0", H5T_NATIVE_LLONG, nt, 0, t->br[0], path) ||
        uhpc_h5_read(h, "ts_br1", H5T_NATIVE_LLONG, nt, 0, t->br[1], path) ||
        uhpc_h5_read(h, "ts_br2", H5T_NATIVE_LLONG, nt, 0, t->br[2], path) ||
        uhpc_h5_read(h, "ts_fat", H5T_NATIVE_LLONG, nt, 0, t->fat, path) ||
        uhpc_h5_read(h, "cy_cycle", H5T_NATIVE_INT32, ncy, 0, c->cycle, path) ||
        uhpc_h5_read(h, "cy_smax", H5T_NATIVE_DOUBLE, ncy, 0, c->smax, path) ||
        uhpc_h5_read(h, "cy_smin", H5T_NATIVE_DOUBLE, ncy, 0, c->smin, path) ||
        uhpc_h5_read(h, "cy_pmax", H5T_NATIVE_DOUBLE, ncy, 0, c->pmax, path) ||
        uhpc_h5_read(h, "cy_pmin", H5T_NATIVE_DOUBLE, ncy, 0, c->pmin, path) ||
        uhpc_h5_read(h, "cy_stiff", H5T_NATIVE_DOUBLE, ncy, 0, c->stiff, path) ||
        uhpc_h5_read(h, "cy_diss", H5T_NATIVE_DOUBLE, ncy, 0, c->diss, path) ||
        uhpc_h5_read(h, "cy_keee", H5T_NATIVE_DOUBLE, ncy, 0, c->keee, path) ||
        uhpc_h5_read(h, "cy_imb", H5T_NATIVE_DOUBLE, ncy, 0, c->imb, path) ||
        uhpc_h5_read(h, "cy_keee_pk", H5T_NATIVE_DOUBLE, ncy, 0, c->keee_pk, path) ||
        uhpc_h5_read(h, "cy_imb_pk", H5T_NATIVE_DOUBLE, ncy, 0, c->imb_pk, path) ||
        uhpc_h5_read(h, "cy_fat", H5T_NATIVE_LLONG, ncy, 0, c->fat, path) ||
        uhpc_h5_read(h, "cy_br0", H5T_NATIVE_LLONG, ncy, 0, c->br[0], path) ||
        uhpc_h5_read(h, "cy_br1", H5T_NATIVE_LLONG, ncy, 0, c->br[1], path) ||
        uhpc_h5_read(h, "cy_br2", H5T_NATIVE_LLONG, ncy, 0, c->br[2], path))
        goto done;
    if (uhpc_h5_get_attr_int(h, "nsnaps", &ns, path))
        goto done;
    long long ns_rows = uhpc_h5_rows(h, "snap_d", H5T_NATIVE_DOUBLE, 4, path);
    if (ns_rows < 0)
        goto done;
    if (ns != ns_rows) {
        uhpc_error_set(UHPC_EFORMAT,
                       "%s: attribute /driver/nsnaps = %lld but /driver/snap_d has %lld rows", path,
                       ns, ns_rows);
        goto done;
    }
    d->snapcap = (size_t)ns + 8;
    d->snaps = calloc(d->snapcap, sizeof(uhpc_snapinfo));
    names = calloc(ns + 1, 64), files = calloc(ns + 1, 4096);
    sd = calloc(4 * ns + 1, sizeof(double)), si = calloc(2 * ns + 1, sizeof(long long));
    if (!d->snaps || !names || !files || !sd || !si) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory reading %s", path);
        goto done;
    }
    if (uhpc_h5_read(h, "snap_names", H5T_NATIVE_CHAR, ns, 64, names, path) ||
        uhpc_h5_read(h, "snap_files", H5T_NATIVE_CHAR, ns, 4096, files, path) ||
        uhpc_h5_read(h, "snap_d", H5T_NATIVE_DOUBLE, ns, 4, sd, path) ||
        uhpc_h5_read(h, "snap_i", H5T_NATIVE_LLONG, ns, 2, si, path))
        goto done;
    d->nsnaps = (size_t)ns;
    for (long long k = 0; k < ns; k++) {
        memcpy(d->snaps[k].name, names + 64 * k, 63);
        char stored[4096];
        memcpy(stored, files + 4096 * k, 4095);
        stored[4095] = 0;
        /* an empty entry would resolve to the checkpoint's folder itself */
        if (!stored[0]) {
            uhpc_error_set(UHPC_EFORMAT, "%s: snap_files[%lld] is empty, expected a file name",
                           path, k);
            goto done;
        }
        snap_path_resolve(path, stored, d->snaps[k].file);
        d->snaps[k].time = sd[4 * k], d->snaps[k].stress = sd[4 * k + 1];
        d->snaps[k].strain = sd[4 * k + 2];
        d->snaps[k].cycle = si[2 * k], d->snaps[k].kind = (int)si[2 * k + 1];
        struct stat st;
        if (stat(d->snaps[k].file, &st) != 0 || !S_ISREG(st.st_mode)) {
            uhpc_error_set(UHPC_ENOTFOUND,
                           "%s: snapshot file %s (snap_files[%lld]) referenced by the checkpoint "
                           "is %s",
                           path, d->snaps[k].file, k,
                           uhpc_file_exists(d->snaps[k].file) ? "not a regular file" : "missing");
            goto done;
        }
    }
    rc = checkpoint_validate(path, s, d);
done:
    if (h >= 0)
        H5Gclose(h);
    if (g >= 0)
        H5Gclose(g);
    if (f >= 0)
        H5Fclose(f);
    free(bd), free(bi), free(names), free(files), free(sd), free(si);
    return rc;
}

/* ---------------- results ---------------- */

/* Units of every results dataset, by dataset name ("1": dimensionless or a count). */
static const struct {
    const char *name, *units;
} ds_units[] = {
    {"time_s", "s"},
    {"strain", "1"},
    {"stress_pa", "Pa"},
    {"force_top_n", "N"},
    {"force_bottom_n", "N"},
    {"kinetic_energy_j", "J"},
    {"elastic_energy_j", "J"},
    {"cycle", "1"},
    {"broken_binder", "1"},
    {"broken_itz", "1"},
    {"broken_aggregate", "1"},
    {"fatigue_events", "1"},
    {"strain_max", "1"},
    {"strain_min", "1"},
    {"stress_max_pa", "Pa"},
    {"stress_min_pa", "Pa"},
    {"secant_stiffness_pa", "Pa"},
    {"dissipated_energy_j", "J"},
    {"ke_over_elastic_max", "1"},
    {"force_imbalance_max", "1"},
    {"ke_over_elastic_at_peak", "1"},
    {"force_imbalance_at_peak", "1"},
    {"radius", "m"},
    {"grain", "1"},
    {"clinker_ratio", "1"},
    {"i", "1"},
    {"j", "1"},
    {"type", "1"},
    {"topology", "1"},
    {"bond_type", "1"},
    {"position", "m"},
    {"stress_tensor", "Pa"},
    {"stress_zz", "Pa"},
    {"phase", "1"},
    {"bond_diameter", "m"},
    {"bond_broken", "1"},
    {"bond_fatigue_events", "1"},
    {"xdmf_bond_diameter", "m"},
    {"xdmf_bond_broken", "1"},
    {"xdmf_bond_fatigue_events", "1"},
};

typedef struct {
    const char *file;
    int rc;
} units_ctx;

/* H5Ovisit's callback changed with HDF5 1.12 (H5O_info2_t, H5Ovisit3) */
#if H5_VERSION_GE(1, 12, 0)
typedef H5O_info2_t uhpc_oinfo;
#define UHPC_OVISIT H5Ovisit3
#else
typedef H5O_info_t uhpc_oinfo;
#define UHPC_OVISIT H5Ovisit2
#endif

static herr_t units_visit(hid_t loc, const char *name, const uhpc_oinfo *info, void *op)
{
    units_ctx *u = op;
    if (info->type != H5O_TYPE_DATASET)
        return 0;
    const char *base = strrchr(name, '/');
    base = base ? base + 1 : name;
    for (size_t k = 0; k < sizeof ds_units / sizeof ds_units[0]; k++)
        if (!strcmp(base, ds_units[k].name)) {
            hid_t d = H5Dopen2(loc, name, H5P_DEFAULT);
            int bad = d < 0 || uhpc_h5_attr_string(d, "units", ds_units[k].units, u->file);
            if (d >= 0)
                H5Dclose(d);
            if (bad) {
                u->rc = -1;
                return 1;
            }
            return 0;
        }
    /* a dataset added without a unit is a programming error: fail loudly in the tests */
    u->rc = uhpc_error_set(UHPC_EIO, "%s: dataset /%s has no unit in ds_units", u->file, name);
    return 1;
}

/* one dataset per column of a per-row table (timeseries, cycles), all of the same length */
typedef struct {
    const char *name;
    hid_t type;
    const void *data;
} h5col;

static int write_group_cols(hid_t f, const char *group, const h5col *c, size_t ncols, size_t rows,
                            const char *path)
{
    hid_t g = uhpc_h5_group(f, group, path);
    if (g < 0)
        return -1;
    for (size_t k = 0; k < ncols; k++)
        if (uhpc_h5_write(g, c[k].name, c[k].type, rows, 0, c[k].data, path)) {
            H5Gclose(g);
            return -1;
        }
    H5Gclose(g);
    return 0;
}

/* every dataset of the results file gets a "units" attribute */
static int set_units(hid_t f, const char *file)
{
    units_ctx u = {file, 0};
    if (UHPC_OVISIT(f, H5_INDEX_NAME, H5_ITER_INC, units_visit, &u, H5O_INFO_BASIC) < 0 && !u.rc)
        u.rc = uhpc_error_set(UHPC_EIO, "%s: cannot visit the datasets", file);
    return u.rc;
}

/* One temporal collection of all snapshots, beside the results file: RESULTS.xmf. */
static int write_xdmf(const char *out_path, const uhpc_driver *d, size_t np, size_t nb)
{
    char xmf[4200], ref[4200];
    snprintf(xmf, sizeof xmf, "%s", out_path);
    char *dot = strrchr(xmf, '.');
    char *slash = strrchr(xmf, '/');
    if (dot && (!slash || dot > slash))
        *dot = 0;
    strncat(xmf, ".xmf", sizeof xmf - strlen(xmf) - 1);
    if (uhpc_xdmf_h5_ref(ref, sizeof ref, out_path, xmf))
        return -1;
    char snp[32], np3[40], np9[40], nc[32], ds[160];
    snprintf(snp, sizeof snp, "%zu", np);
    snprintf(np3, sizeof np3, "%zu 3", np);
    snprintf(np9, sizeof np9, "%zu 9", np);
    snprintf(nc, sizeof nc, "%zu", np + nb);
    uhpc_strbuf b = {0};
    uhpc_sb_printf(&b, "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n <Domain>\n"
                       "  <Grid Name=\"results\" GridType=\"Collection\" "
                       "CollectionType=\"Temporal\">\n");
    const char *I = "    ";
    for (size_t k = 0; k < d->nsnaps; k++) {
        const char *nm = d->snaps[k].name;
        /* %.17g: the snapshot's simulated time exactly */
        uhpc_sb_printf(&b,
                       "   <Grid Name=\"%s\" GridType=\"Uniform\">\n    <Time Value=\"%.17g\"/>\n"
                       "    <Topology TopologyType=\"Polyline\" NodesPerElement=\"2\" "
                       "NumberOfElements=\"%s\">\n"
                       "     <DataItem Dimensions=\"%s 2\" NumberType=\"Int\" Precision=\"4\" "
                       "Format=\"HDF\">%s:/xdmf/topology</DataItem>\n    </Topology>\n"
                       "    <Geometry GeometryType=\"XYZ\">\n"
                       "     <DataItem Dimensions=\"%s\" NumberType=\"Float\" Precision=\"8\" "
                       "Format=\"HDF\">%s:/snapshots/%s/position</DataItem>\n    </Geometry>\n",
                       nm, d->snaps[k].time, nc, nc, ref, np3, ref, nm);
        uhpc_xdmf_attr(&b, I, "radius", "Scalar", "Node", snp, "Float 8", ref, "/particles/radius");
        uhpc_xdmf_attr(&b, I, "grain", "Scalar", "Node", snp, "Int 4", ref, "/particles/grain");
        uhpc_xdmf_attr(&b, I, "clinker_ratio", "Scalar", "Node", snp, "Float 8", ref,
                       "/particles/clinker_ratio");
#define SNAP(fld) (snprintf(ds, sizeof ds, "/snapshots/%s/%s", nm, fld), ds)
        uhpc_xdmf_attr(&b, I, "phase", "Scalar", "Node", snp, "UChar 1", ref, SNAP("phase"));
        uhpc_xdmf_attr(&b, I, "stress_zz", "Scalar", "Node", snp, "Float 8", ref,
                       SNAP("stress_zz"));
        uhpc_xdmf_attr(&b, I, "stress_tensor", "Tensor", "Node", np9, "Float 8", ref,
                       SNAP("stress_tensor"));
        uhpc_xdmf_attr(&b, I, "bond_type", "Scalar", "Cell", nc, "Int 4", ref, "/xdmf/bond_type");
        uhpc_xdmf_attr(&b, I, "bond_diameter", "Scalar", "Cell", nc, "Float 8", ref,
                       SNAP("xdmf_bond_diameter"));
        uhpc_xdmf_attr(&b, I, "bond_broken", "Scalar", "Cell", nc, "Int 4", ref,
                       SNAP("xdmf_bond_broken"));
        uhpc_xdmf_attr(&b, I, "bond_fatigue_events", "Scalar", "Cell", nc, "Int 4", ref,
                       SNAP("xdmf_bond_fatigue_events"));
#undef SNAP
        uhpc_sb_printf(&b, "   </Grid>\n");
    }
    uhpc_sb_printf(&b, "  </Grid>\n </Domain>\n</Xdmf>\n");
    int rc = b.oom ? uhpc_error_set(UHPC_ENOMEM, "%s: out of memory", xmf)
                   : uhpc_write_file_atomic(xmf, b.s, b.n);
    uhpc_sb_free(&b);
    return rc;
}

/* Copy one scratch snapshot into the results file dataset by dataset, every write checked.
 * (H5Ocopy of HDF5 1.10 crashes in its error path when the disk fills during the copy.) */
static int copy_snapshot(const char *file, hid_t dst, const char *name, size_t np, size_t nb,
                         double n_over_nf, const char *path)
{
    hid_t sf = H5Fopen(file, H5F_ACC_RDONLY, H5P_DEFAULT), sg = -1, g = -1;
    double *buf = NULL;
    int rc = -1;
    if (sf < 0) {
        uhpc_error_set(UHPC_EIO, "%s: cannot open scratch snapshot", file);
        goto done;
    }
    if ((sg = H5Gopen2(sf, "snap", H5P_DEFAULT)) < 0) {
        uhpc_error_set(UHPC_EFORMAT, "%s: scratch snapshot has no group /snap", file);
        goto done;
    }
    long long cycle;
    double t, st, sn;
    if (uhpc_h5_get_attr_int(sg, "cycle", &cycle, file) ||
        uhpc_h5_get_attr_double(sg, "time_s", &t, file) ||
        uhpc_h5_get_attr_double(sg, "stress_pa", &st, file) ||
        uhpc_h5_get_attr_double(sg, "strain", &sn, file))
        goto done;
    /* no object times: identical runs give identical bytes */
    hid_t gcpl = H5Pcreate(H5P_GROUP_CREATE);
    H5Pset_obj_track_times(gcpl, 0);
    g = H5Gcreate2(dst, name, H5P_DEFAULT, gcpl, H5P_DEFAULT);
    H5Pclose(gcpl);
    if (g < 0) {
        uhpc_error_set(UHPC_EIO, "%s: cannot create group /snapshots/%s: %s", path, name,
                       uhpc_h5_io_reason());
        goto done;
    }
    if (uhpc_h5_attr_int(g, "cycle", cycle, path) ||
        uhpc_h5_attr_double(g, "n_over_nf", n_over_nf, path) ||
        uhpc_h5_attr_double(g, "time_s", t, path) ||
        uhpc_h5_attr_double(g, "stress_pa", st, path) || uhpc_h5_attr_double(g, "strain", sn, path))
        goto done;
    /* rows: 0 per particle, 1 per bond, 2 per XDMF cell (particles, then bonds); type: 0 double,
     * 1 uint8, 2 int32 */
    static const struct {
        const char *name;
        int rows, cols, type;
    } ds[] = {{"position", 0, 3, 0},
              {"stress_tensor", 0, 9, 0},
              {"phase", 0, 0, 1},
              {"bond_diameter", 1, 0, 0},
              {"bond_broken", 1, 0, 1},
              {"bond_type", 1, 0, 1},
              {"stress_zz", 0, 0, 0},
              {"bond_fatigue_events", 1, 0, 2},
              {"xdmf_bond_diameter", 2, 0, 0},
              {"xdmf_bond_broken", 2, 0, 2},
              {"xdmf_bond_fatigue_events", 2, 0, 2}};
    size_t most = 9 * np > np + nb ? 9 * np : np + nb;
    buf = malloc((most + 1) * sizeof(double));
    if (!buf) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory copying snapshot %s", name);
        goto done;
    }
    for (size_t k = 0; k < sizeof ds / sizeof ds[0]; k++) {
        hid_t ty = ds[k].type == 1   ? H5T_NATIVE_UINT8
                   : ds[k].type == 2 ? H5T_NATIVE_INT32
                                     : H5T_NATIVE_DOUBLE;
        size_t rows = ds[k].rows == 0 ? np : ds[k].rows == 1 ? nb : np + nb;
        if (uhpc_h5_read(sg, ds[k].name, ty, rows, (size_t)ds[k].cols, buf, file) ||
            uhpc_h5_write(g, ds[k].name, ty, rows, (size_t)ds[k].cols, buf, path))
            goto done;
    }
    rc = 0;
done:
    free(buf);
    if (g >= 0 && H5Gclose(g) < 0 && rc == 0)
        rc = uhpc_error_set(UHPC_EIO, "%s: cannot write /snapshots/%s: %s", path, name,
                            uhpc_h5_io_reason());
    if (sg >= 0)
        H5Gclose(sg);
    if (sf >= 0)
        H5Fclose(sf);
    return rc;
}

int uhpc_results_write(const uhpc_results_ctx *c, const uhpc_sim *s, const uhpc_driver *d,
                       const uhpc_run_summary *sum, const uhpc_scene *sc)
{
    const char *path = c->out_path;
    uhpc_h5_quiet();
    uhpc_out o;
    if (uhpc_out_begin(&o, path))
        return -1;
    hid_t f = uhpc_h5_create(o.tmp_path);
    hid_t g = -1;
    int rc = -1;
    json_t *pj = NULL, *mj = NULL;
    char *ptxt = NULL, *mtxt = NULL;
    (void)s;
    if (f < 0) {
        uhpc_error_set(UHPC_EIO, "%s: cannot create results file: %s", path, uhpc_h5_io_reason());
        goto done;
    }
    const int fat = d->protocol == UHPC_PROTOCOL_FATIGUE;
    if (uhpc_h5_attr_string(f, "format", "uhpc-results", path) ||
        uhpc_h5_attr_int(f, "format_version", 1, path) ||
        uhpc_h5_attr_string(f, "protocol", fat ? "fatigue" : "static", path) ||
        uhpc_h5_attr_string(f, "scene", c->scene_path, path) ||
        uhpc_h5_attr_string(f, "scene_sha256", c->scene_sha, path) ||
        uhpc_h5_attr_string(f, "uhpc_version", uhpc_version(), path) ||
        uhpc_h5_attr_string(f, "uhpc_git_revision", uhpc_git_revision(), path) ||
        uhpc_h5_attr_string(f, "command_line", c->command_line ? c->command_line : "", path) ||
        uhpc_h5_attr_string(f, "device", c->device, path) ||
        uhpc_h5_attr_double(f, "dt_s", sum->dt, path) ||
        uhpc_h5_attr_double(f, "dt_critical_s", sum->dt_critical, path) ||
        uhpc_h5_attr_double(f, "dt_safety", sum->dt_safety, path))
        goto done;
    /* what the run was given and what it used, so that a results file describes itself
     * (docs/formats.md: parameters_given, parameters, materials) */
    pj = uhpc_params_to_json(c->p);
    mj = uhpc_materials_to_json(sc);
    ptxt = pj ? json_dumps(pj, JSON_PRESERVE_ORDER | JSON_COMPACT | JSON_REAL_PRECISION(17)) : NULL;
    mtxt = mj ? json_dumps(mj, JSON_PRESERVE_ORDER | JSON_COMPACT | JSON_REAL_PRECISION(17)) : NULL;
    if (!ptxt || !mtxt) {
        uhpc_error_set(UHPC_ENOMEM, "out of memory");
        goto done;
    }
    /* the report's grouping keys (docs/report.md, report runs): material, and delta when
     * every bond of a fatigue law shares one delta_n = delta_s (paper Table 5) */
    char mat[UHPC_CFG_STRLEN];
    int has_agg = 0;
    for (size_t i = 0; i < sc->np; i++)
        has_agg |= sc->phase[i] == UHPC_PHASE_AGGREGATE;
    snprintf(mat, sizeof mat, "%s",
             c->p->material[0] ? c->p->material
             : has_agg         ? "uhpc"
                               : "binder");
    double delta = NAN;
    int uniform = 1;
    for (size_t b = 0; b < sc->nb && uniform; b++) {
        const char *law = sc->bmat[sc->btype[b]].law;
        if (strncmp(law, "rheological", 11))
            continue;
        if (isnan(delta))
            delta = sc->delta_n[b];
        uniform = sc->delta_n[b] == delta && sc->delta_s[b] == delta;
    }
    if (uhpc_h5_attr_string(f, "material", mat, path) ||
        (uniform && isfinite(delta) && uhpc_h5_attr_double(f, "delta", delta, path)))
        goto done;
    if (uhpc_h5_attr_string(f, "parameters_given", c->params_json ? c->params_json : "{}", path) ||
        uhpc_h5_attr_string(f, "parameters", ptxt, path) ||
        uhpc_h5_attr_string(f, "materials", mtxt, path))
        goto done;
    /* the scene's constant particle fields and bond connectivity, and the XDMF cells, so that
     * RESULTS.xmf needs no other file */
    g = uhpc_h5_group(f, "particles", path);
    if (g < 0 || uhpc_h5_write(g, "radius", H5T_NATIVE_DOUBLE, sc->np, 0, sc->radius, path) ||
        uhpc_h5_write(g, "grain", H5T_NATIVE_INT32, sc->np, 0, sc->grain, path) ||
        uhpc_h5_write(g, "clinker_ratio", H5T_NATIVE_DOUBLE, sc->np, 0, sc->clinker, path))
        goto done;
    H5Gclose(g);
    g = uhpc_h5_group(f, "bonds", path);
    if (g < 0 || uhpc_h5_write(g, "i", H5T_NATIVE_INT32, sc->nb, 0, sc->bi, path) ||
        uhpc_h5_write(g, "j", H5T_NATIVE_INT32, sc->nb, 0, sc->bj, path) ||
        uhpc_h5_write(g, "type", H5T_NATIVE_UINT8, sc->nb, 0, sc->btype, path))
        goto done;
    H5Gclose(g);
    g = uhpc_h5_group(f, "xdmf", path);
    if (g < 0 || uhpc_xdmf_write_topology(g, "topology", sc->np, sc->nb, sc->bi, sc->bj, path) ||
        uhpc_xdmf_write_cells_u8(g, "bond_type", sc->np, sc->nb, sc->btype, path))
        goto done;
    H5Gclose(g);
    g = -1;
    const uhpc_ts *t = &d->ts;
    const h5col ts_cols[] = {
        {"time_s", H5T_NATIVE_DOUBLE, t->time},
        {"strain", H5T_NATIVE_DOUBLE, t->strain},
        {"stress_pa", H5T_NATIVE_DOUBLE, t->stress},
        {"force_top_n", H5T_NATIVE_DOUBLE, t->ft},
        {"force_bottom_n", H5T_NATIVE_DOUBLE, t->fb},
        {"kinetic_energy_j", H5T_NATIVE_DOUBLE, t->ke},
        {"elastic_energy_j", H5T_NATIVE_DOUBLE, t->ee},
        {"cycle", H5T_NATIVE_INT32, t->cycle},
        {"broken_binder", H5T_NATIVE_INT64, t->br[0]},
        {"broken_itz", H5T_NATIVE_INT64, t->br[1]},
        {"broken_aggregate", H5T_NATIVE_INT64, t->br[2]},
        {"fatigue_events", H5T_NATIVE_INT64, t->fat},
    };
    if (write_group_cols(f, "timeseries", ts_cols, sizeof ts_cols / sizeof ts_cols[0], t->n, path))
        goto done;
    if (fat) {
        const uhpc_cyc *y = &d->cyc;
        const h5col cy_cols[] = {
            {"cycle", H5T_NATIVE_INT32, y->cycle},
            {"strain_max", H5T_NATIVE_DOUBLE, y->smax},
            {"strain_min", H5T_NATIVE_DOUBLE, y->smin},
            {"stress_max_pa", H5T_NATIVE_DOUBLE, y->pmax},
            {"stress_min_pa", H5T_NATIVE_DOUBLE, y->pmin},
            {"secant_stiffness_pa", H5T_NATIVE_DOUBLE, y->stiff},
            {"dissipated_energy_j", H5T_NATIVE_DOUBLE, y->diss},
            {"fatigue_events", H5T_NATIVE_INT64, y->fat},
            {"broken_binder", H5T_NATIVE_INT64, y->br[0]},
            {"broken_itz", H5T_NATIVE_INT64, y->br[1]},
            {"broken_aggregate", H5T_NATIVE_INT64, y->br[2]},
            {"ke_over_elastic_max", H5T_NATIVE_DOUBLE, y->keee},
            {"force_imbalance_max", H5T_NATIVE_DOUBLE, y->imb},
            {"ke_over_elastic_at_peak", H5T_NATIVE_DOUBLE, y->keee_pk},
            {"force_imbalance_at_peak", H5T_NATIVE_DOUBLE, y->imb_pk},
        };
        if (write_group_cols(f, "cycles", cy_cols, sizeof cy_cols / sizeof cy_cols[0], y->n, path))
            goto done;
    }
    g = uhpc_h5_group(f, "snapshots", path);
    if (g < 0)
        goto done;
    for (size_t k = 0; k < d->nsnaps; k++) {
        const uhpc_snapinfo *si = &d->snaps[k];
        double nf = fat && d->n_f > 0 ? (double)si->cycle / (double)d->n_f : NAN;
        if (copy_snapshot(si->file, g, si->name, s->np, s->nb, nf, path))
            goto done;
    }
    H5Gclose(g);
    g = uhpc_h5_group(f, "summary", path);
    size_t nbt[3] = {0, 0, 0};
    for (size_t b = 0; b < sc->nb; b++)
        nbt[sc->btype[b]]++;
    if (g < 0 || uhpc_h5_attr_int(g, "n_particles", (long long)sc->np, path) ||
        uhpc_h5_attr_int(g, "n_bonds_binder", (long long)nbt[0], path) ||
        uhpc_h5_attr_int(g, "n_bonds_itz", (long long)nbt[1], path) ||
        uhpc_h5_attr_int(g, "n_bonds_aggregate", (long long)nbt[2], path) ||
        uhpc_h5_attr_int(g, "steps", sum->steps, path) ||
        uhpc_h5_attr_double(g, "wall_seconds", c->p->record_wall_time ? sum->wall_seconds : NAN,
                            path))
        goto done;
    if (!fat) {
        if (uhpc_h5_attr_double(g, "youngs_modulus_pa", sum->youngs_modulus_pa, path) ||
            uhpc_h5_attr_double(g, "tangent_modulus_pa", sum->tangent_modulus_pa, path) ||
            uhpc_h5_attr_double(g, "strength_pa", sum->strength_pa, path) ||
            uhpc_h5_attr_double(g, "breakage_strain", sum->breakage_strain, path))
            goto done;
    } else {
        if (uhpc_h5_attr_int(g, "cycles_to_failure", sum->cycles_to_failure, path) ||
            uhpc_h5_attr_int(g, "failed", sum->failed, path) ||
            uhpc_h5_attr_int(g, "cycles_done", sum->cycles_done, path) ||
            uhpc_h5_attr_double(g, "s_upper", sum->s_upper, path) ||
            uhpc_h5_attr_double(g, "s_lower", sum->s_lower, path) ||
            uhpc_h5_attr_double(g, "reference_strength_pa", sum->reference_strength_pa, path) ||
            uhpc_h5_attr_double(g, "cycle_period_s", sum->cycle_period_s, path) ||
            uhpc_h5_attr_double(g, "wave_transit_s", sum->wave_transit_s, path) ||
            uhpc_h5_attr_double(g, "ke_over_elastic_at_peak_worst", sum->qs_keee_peak, path) ||
            uhpc_h5_attr_double(g, "force_imbalance_at_peak_worst", sum->qs_imb_peak, path) ||
            uhpc_h5_attr_double(g, "ke_over_elastic_max_worst", sum->qs_keee_max, path) ||
            uhpc_h5_attr_double(g, "force_imbalance_max_worst", sum->qs_imb_max, path) ||
            uhpc_h5_attr_int(g, "quasi_static_worst_cycle", sum->qs_worst_cycle, path) ||
            uhpc_h5_attr_int(g, "max_cycles", c->p->max_cycles, path))
            goto done;
    }
    if (set_units(f, path))
        goto done;
    rc = 0;
done:
    if (pj)
        json_decref(pj);
    if (mj)
        json_decref(mj);
    free(ptxt);
    free(mtxt);
    if (g >= 0)
        H5Gclose(g);
    if (uhpc_h5_close_file(f, path, rc == 0))
        rc = -1;
    if (rc == 0)
        rc = uhpc_out_commit(&o);
    else
        uhpc_out_abort(&o);
    /* the XDMF view belongs to the results: if it cannot be written, the results file is not
     * left either (the run fails as a whole) */
    if (rc == 0 && d->nsnaps && write_xdmf(path, d, sc->np, sc->nb)) {
        rc = -1;
        unlink(path);
    }
    return rc;
}
