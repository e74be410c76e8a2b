/* libFuzzer target, structure-aware: the input is a recipe of HDF5 mutations (fuzz_h5.h) applied
 * to a valid fatigue checkpoint of a small lattice, which uhpc_run then resumes from (the
 * checkpoint reader and its validation in solver/io.c, then the remaining cycle). A refused
 * checkpoint must give a message naming it and leave no results file behind. */
#include "fuzz_file.h"
#include "fuzz_h5.h"
#include "uhpc/core.h"
#include "uhpc/h5util.h"
#include "uhpc/scene.h"
#include "uhpc/solver.h"

#include <ftw.h>
#include <sys/stat.h>

static unsigned char *base;
static size_t nbase;
static char dir[600], scene[700], ck[700], out[700], rundir[720], params[700];

static int rm_cb(const char *p, const struct stat *st, int flag, struct FTW *f)
{
    (void)st;
    (void)flag;
    (void)f;
    return remove(p);
}

static void rm_rf(const char *p)
{
    nftw(p, rm_cb, 16, FTW_DEPTH | FTW_PHYS);
}

static void cleanup(void)
{
    rm_rf(dir);
}

static int run(const char *resume, const char *params_path)
{
    uhpc_run_opts o = {.scene_path = scene,
                       .out_path = out,
                       .params_path = params_path,
                       .resume_path = resume,
                       .protocol = UHPC_PROTOCOL_FATIGUE,
                       .device = UHPC_DEVICE_CPU,
                       .quiet = 1,
                       .command_line = "fuzz"};
    uhpc_run_summary sum;
    uhpc_error_clear();
    return uhpc_run(&o, &sum);
}

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    uhpc_h5_quiet();
    fh_init();
    uhpc_quiet = 1;
    const char *t = getenv("TMPDIR");
    snprintf(dir, sizeof dir, "%s/uhpc-fuzz-ck-XXXXXX", t && *t ? t : "/tmp");
    if (!mkdtemp(dir))
        abort();
    atexit(cleanup);
    snprintf(scene, sizeof scene, "%s/scene.h5", dir);
    snprintf(ck, sizeof ck, "%s/base.ckpt.h5", dir);
    snprintf(out, sizeof out, "%s/out.h5", dir);
    snprintf(rundir, sizeof rundir, "%s.run", out);
    snprintf(params, sizeof params, "%s/params.json", dir);
    uhpc_scene s;
    uhpc_lattice_spec sp = {.shape = UHPC_SPECIMEN_PRISM,
                            .dims = {2e-3, 2e-3, 4e-3},
                            .diameter = 1e-3,
                            .bond_ratio = 1.0};
    char pj[1024];
    snprintf(pj, sizeof pj,
             "{\"damping\": 0.3, \"bond\": {\"binder\": {\"sigma_yield\": 6e6, \"sigma_max\": 60e6,"
             " \"ratio_sigma_fat\": 0.7, \"delta_n\": 1.0, \"delta_s\": 1.0}},"
             " \"fatigue\": {\"reference_strength_pa\": 40e6, \"cycle_period_s\": 4e-5,"
             " \"max_cycles\": 2},"
             " \"output\": {\"output_every\": 100, \"checkpoint_every\": 1,"
             " \"keep_checkpoint\": true, \"checkpoint_path\": \"%s\"}}",
             ck);
    FILE *f = fopen(params, "w");
    if (!f || fputs(pj, f) < 0 || fclose(f) || uhpc_scene_lattice(&s, &sp) ||
        uhpc_scene_write(&s, scene) || run(NULL, params) || fh_index(ck) ||
        uhpc_read_file(ck, (char **)&base, &nbase)) {
        fprintf(stderr, "fuzz_checkpoint: cannot build the base checkpoint: %s\n",
                uhpc_error_message());
        abort();
    }
    uhpc_scene_free(&s);
    rm_rf(out);
    rm_rf(rundir);
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *p = fz_write((const uint8_t *)"", 0, ".ckpt.h5");
    if (!p || fh_mutate(p, base, nbase, data, size))
        return 0;
    if (run(p, NULL)) {
        if (!strstr(uhpc_error_message(), p) && !strstr(uhpc_error_message(), scene)) {
            fprintf(stderr, "message names neither file: %s\n", uhpc_error_message());
            abort();
        }
        if (uhpc_file_exists(out)) {
            fprintf(stderr, "refused resume left %s: %s\n", out, uhpc_error_message());
            abort();
        }
    }
    rm_rf(out);
    rm_rf(rundir);
    return 0;
}
