/* uhpc pack: three-phase UHPC specimen from grain meshes (docs/pack.md). */
#include "cli.h"
#include "uhpc/geometry.h"
#include "uhpc/scene.h"

#include <getopt.h>
#include <libgen.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#ifdef _OPENMP
#include <omp.h>
#endif

static const char *pack_help =
    "usage: uhpc pack --out SCENE.h5 [--meshes DIR|FILE...] [options]\n\n"
    "Three-phase UHPC specimen (paper Section 5.4): grains from micro-CT meshes placed without\n"
    "overlap, a dense random packing of spheres, binder/aggregate phases, binder/ITZ/aggregate\n"
    "bonds. Lengths in mm.\n\n"
    "  --out FILE               the scene file (HDF5, docs/formats.md; required)\n"
    "  --meshes DIR|FILE...     grain library: mesh files or directories of .stl/.off/.ply/.obj\n"
    "  --mesh-units m|mm|um     units of the mesh files (default mm)\n"
    "  --repair                 remove degenerate faces and self-intersections instead of failing\n"
    "  --force                  accept a repair that changes a grain's volume by more than 1 %\n"
    "  --split-shells           take each shell of a multi-shell mesh as a grain (else refused)\n"
    "  --preset paper|small|table4   paper: Table 4 counts (~327k particles, ~3.6M bonds);\n"
    "                           small: a few thousand particles (seconds); table4: Table 4's\n"
    "                           bond mix in a 13 x 26 mm cylinder (~35k particles)\n"
    "  --specimen cylinder:D,H | prism:X,Y,Z    (default cylinder:8,16)\n"
    "  --aggregate-fraction F   target grain volume fraction (default 0.3658, Table 1)\n"
    "  --grading sieve:A,B | linear:A,B | fuller:N,A,B | table:FILE   grain sizes (equivalent-\n"
    "                           sphere diameter, mm; default sieve:1,2.5); FILE: CSV rows\n"
    "                           size_mm,passing (% or fraction)\n"
    "  --particle-diameter D    particle diameter (default 0.48, Table 4)\n"
    "  --particle-spread S      diameters uniform in D(1-S)..D(1+S) (default 0)\n"
    "  --packing-density PHI    solid fraction of the packing (default 0.58)\n"
    "  --particles N            exact particle count (overrides --packing-density)\n"
    "  --max-overlap F          packing tolerance: largest overlap / D (default 1e-3)\n"
    "  --max-iter N             packing iteration limit (default 20000)\n"
    "  --bond-distance G        bond-creation distance: largest surface gap bonded (default 0.30)\n"
    "  --bond-ratio R           bond diameter / smaller particle diameter (default 1)\n"
    "  --voxel H                grain occupancy voxel (default D/4)\n"
    "  --grain-gap G            extra clearance between grains and to the wall (default 0)\n"
    "  --attempts N             random positions per grain before it is dropped (default 3000)\n"
    "  --restarts N             placement restarts after a jammed attempt (default 8)\n"
    "  --allow-grading-drift    accept a grading KS distance above 0.08 (warning above 0.03)\n"
    "  --surface cast|cut       cast: grains stay inside the specimen (default; binder-rich\n"
    "                           outer layer); cut: grains cross the surface and are clipped\n"
    "                           (a sawn or drilled specimen)\n"
    "  --clinker SPEC           binder clinker ratio: const:V | image:LABELS.tif[,extrude]\n"
    "                           | image:LABELS.tif,patches[:EDGE_MM] | grf:MEAN,SD,CORR_MM\n"
    "  --seed S                 random seed (default 1); same seed, same scene (for any\n"
    "                           --threads)\n"
    "  --threads N              worker threads (default: OMP_NUM_THREADS or all cores)\n"
    "  --order cell|morton      particle numbering: the packer's cell order (default) or along\n"
    "                           a Z-order curve (GPU cache locality, docs/benchmarks.md)\n"
    "  --report FILE            pack.json report (default: SCENE with .pack.json)\n"
    "  --xdmf FILE              ParaView view (default: SCENE with .xmf)\n"
    "  --json                   print the report on stdout\n"
    "  --quiet                  no progress output (the lines on stderr: grains placed / target\n"
    "                           volume, packing convergence, elapsed time and ETA)\n\n"
    "example: uhpc pack --preset small --meshes data/grains --out out/small.h5\n";

static void stem_path(char *dst, size_t n, const char *path, const char *ext)
{
    const char *dot = strrchr(path, '.'), *slash = strrchr(path, '/');
    size_t len = dot && (!slash || dot > slash) ? (size_t)(dot - path) : strlen(path);
    snprintf(dst, n, "%.*s%s", (int)len, path, ext);
}

static int dir_exists_for(const char *path)
{
    char buf[4096];
    snprintf(buf, sizeof buf, "%s", path);
    struct stat st;
    const char *d = dirname(buf);
    if (stat(d, &st) != 0 || !S_ISDIR(st.st_mode))
        return uhpc_error_set(UHPC_ENOTFOUND, "%s: output directory %s does not exist", path, d);
    return 0;
}

/* {path: sha256} of the inputs, or one combined hash when the list would not fit */
struct grains_ctx {
    const uhpc_pack_report *r;
    const uhpc_scene *s;
    const uhpc_mesh *lib;
    size_t nlib;
};

static int write_grains(int64_t file, void *ctx, const char *path)
{
    const struct grains_ctx *c = ctx;
    return uhpc_grains_write_h5(file, path, &c->r->grains, c->s, c->lib, c->nlib);
}

static void inputs_json(uhpc_scene *s, const uhpc_mesh *lib, size_t nlib, const char *extra[],
                        int nextra)
{
    char *buf = s->inputs_sha256;
    size_t cap = sizeof s->inputs_sha256, len = 0;
    len += snprintf(buf + len, cap - len, "{");
    int first = 1, overflow = 0;
    char all[65 * 1024] = "";
    size_t alen = 0;
    for (size_t i = 0; i < nlib + (size_t)nextra; i++) {
        const char *p = i < nlib ? lib[i].path : extra[i - nlib];
        if (i < nlib && lib[i].shell > 1)
            continue; /* further shells of a file already hashed */
        char hex[65];
        if (uhpc_sha256_file(p, hex)) {
            uhpc_error_clear();
            continue;
        }
        if (alen + 65 < sizeof all) {
            memcpy(all + alen, hex, 64);
            alen += 64;
        }
        size_t need = strlen(p) + 72;
        if (len + need + 8 < cap) {
            len += snprintf(buf + len, cap - len, "%s\"%s\": \"%s\"", first ? "" : ", ", p, hex);
            first = 0;
        } else
            overflow = 1;
    }
    if (overflow) {
        char hex[65];
        uhpc_sha256_buf(all, alen, hex);
        snprintf(buf, cap, "{\"all %zu inputs (sha256 of their sha256s in order)\": \"%s\"}",
                 nlib + (size_t)nextra, hex);
        return;
    }
    snprintf(buf + len, cap - len, "}");
}

/* Progress of the long stages on stderr: a line as each starts and then every 2 s (--quiet:
 * none). The library reports the grains stage as placed / target aggregate volume (m^3) and the
 * packing as the fraction of the largest overlap's way down to --max-overlap on a log scale;
 * the ETA extrapolates the fraction done at the stage's mean rate. */
typedef struct {
    char label[32];
    double last;
} pack_progress;

static void pack_progress_line(void *ctx, const char *label, double done, double total,
                               double elapsed)
{
    pack_progress *c = ctx;
    if (!strcmp(c->label, label) && elapsed - c->last < 2.0)
        return;
    snprintf(c->label, sizeof c->label, "%s", label);
    c->last = elapsed;
    double f = total > 0 ? done / total : 0;
    f = f < 0 ? 0 : f > 1 ? 1 : f;
    char eta[48] = "ETA unknown";
    if (f > 0 && elapsed > 0)
        snprintf(eta, sizeof eta, "ETA %.0f s", elapsed * (1 - f) / f);
    if (!strcmp(label, "grains"))
        fprintf(stderr,
                "uhpc pack: grains: %.1f of %.1f mm^3 placed (%.1f %%), %.1f s elapsed, %s\n", done,
                total, 100 * f, elapsed, eta); /* geometry/grains.c counts in mm^3 */
    else if (!strcmp(label, "packing"))
        fprintf(stderr,
                "uhpc pack: packing: %.1f %% converged (largest overlap down to --max-overlap, "
                "log scale), %.1f s elapsed, %s\n",
                100 * f, elapsed, eta);
    else
        fprintf(stderr, "uhpc pack: %s: %.1f %%, %.1f s elapsed, %s\n", label, 100 * f, elapsed,
                eta);
}

int uhpc_cmd_pack(int argc, char **argv)
{
    const char *cmd = "pack";
    static const struct option opts[] = {{"meshes", required_argument, 0, 'm'},
                                         {"mesh-units", required_argument, 0, 'u'},
                                         {"repair", no_argument, 0, 'R'},
                                         {"force", no_argument, 0, 'F'},
                                         {"split-shells", no_argument, 0, 'K'},
                                         {"preset", required_argument, 0, 'P'},
                                         {"specimen", required_argument, 0, 's'},
                                         {"aggregate-fraction", required_argument, 0, 'f'},
                                         {"grading", required_argument, 0, 'g'},
                                         {"particle-diameter", required_argument, 0, 'd'},
                                         {"particle-spread", required_argument, 0, 'S'},
                                         {"packing-density", required_argument, 0, 'D'},
                                         {"particles", required_argument, 0, 'N'},
                                         {"max-overlap", required_argument, 0, 'O'},
                                         {"max-iter", required_argument, 0, 'I'},
                                         {"bond-distance", required_argument, 0, 'b'},
                                         {"bond-ratio", required_argument, 0, 'r'},
                                         {"voxel", required_argument, 0, 'v'},
                                         {"grain-gap", required_argument, 0, 'G'},
                                         {"attempts", required_argument, 0, 'A'},
                                         {"restarts", required_argument, 0, 'E'},
                                         {"allow-grading-drift", no_argument, 0, 'W'},
                                         {"surface", required_argument, 0, 'T'},
                                         {"clinker", required_argument, 0, 'c'},
                                         {"seed", required_argument, 0, 'e'},
                                         {"threads", required_argument, 0, 'H'},
                                         {"order", required_argument, 0, 'Z'},
                                         {"out", required_argument, 0, 'o'},
                                         {"report", required_argument, 0, 'J'},
                                         {"xdmf", required_argument, 0, 'X'},
                                         {"json", no_argument, 0, 'j'},
                                         {"quiet", no_argument, 0, 'q'},
                                         {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    uhpc_pack_spec sp;
    uhpc_pack_defaults(&sp);
    /* the preset is applied first, whatever its position, so explicit options override it */
    for (int i = 1; i < argc; i++) {
        const char *name = NULL;
        if (!strcmp(argv[i], "--preset") && i + 1 < argc)
            name = argv[i + 1];
        else if (!strncmp(argv[i], "--preset=", 9))
            name = argv[i] + 9;
        if (name && uhpc_pack_preset(&sp, name))
            return uhpc_cli_fail(cmd);
    }
    const char **mpaths = calloc((size_t)argc + 1, sizeof *mpaths);
    size_t nm = 0;
    const char *out = NULL, *report = NULL, *xdmf = NULL, *grading_table = NULL;
    uhpc_mesh_opts mo = {.unit = 1e-3, .repair = 0};
    int json = 0, c;
    double x;
    long l;
    if (!mpaths)
        return uhpc_error_set(UHPC_ENOMEM, "out of memory"), uhpc_cli_fail(cmd);
    optind = 1;
#define FAIL()                                                                                     \
    do {                                                                                           \
        free(mpaths);                                                                              \
        return uhpc_cli_fail(cmd);                                                                 \
    } while (0)
    while ((c = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'm':
            mpaths[nm++] = optarg;
            break;
        case 'u':
            if (uhpc_mesh_units_parse(optarg, &mo.unit))
                FAIL();
            break;
        case 'R':
            mo.repair = 1;
            break;
        case 'F':
            mo.force = 1;
            break;
        case 'K':
            mo.split_shells = 1;
            break;
        case 'P':
            break; /* applied above */
        case 's':
            if (uhpc_specimen_parse(optarg, &sp.shape, sp.dims))
                FAIL();
            break;
        case 'f':
            if (uhpc_cli_double("--aggregate-fraction", optarg, &sp.fraction))
                FAIL();
            break;
        case 'g':
            if (uhpc_grading_parse(optarg, &sp.grading))
                FAIL();
            if (!strncmp(optarg, "table:", 6))
                grading_table = optarg + 6;
            break;
        case 'd':
            if (uhpc_cli_double_in("--particle-diameter", optarg, 0, 1, 1e3, "mm", &x))
                FAIL();
            sp.diameter = x * 1e-3;
            break;
        case 'S':
            if (uhpc_cli_double("--particle-spread", optarg, &sp.spread))
                FAIL();
            break;
        case 'D':
            if (uhpc_cli_double("--packing-density", optarg, &sp.density))
                FAIL();
            sp.nparticles = 0;
            break;
        case 'N':
            if (uhpc_cli_long_in("--particles", optarg, 1, INT32_MAX, &l))
                FAIL();
            sp.nparticles = (size_t)l;
            break;
        case 'O':
            if (uhpc_cli_double("--max-overlap", optarg, &sp.max_overlap))
                FAIL();
            break;
        case 'I':
            if (uhpc_cli_long_in("--max-iter", optarg, 0, 1000000000, &l))
                FAIL();
            sp.max_iter = (int)l;
            break;
        case 'b':
            if (uhpc_cli_double("--bond-distance", optarg, &x))
                FAIL();
            sp.bond_gap = x * 1e-3;
            break;
        case 'r':
            if (uhpc_cli_double_in("--bond-ratio", optarg, 0, 1, 1, "", &sp.bond_ratio))
                FAIL();
            break;
        case 'v':
            if (uhpc_cli_double("--voxel", optarg, &x))
                FAIL();
            sp.voxel = x * 1e-3;
            break;
        case 'G':
            if (uhpc_cli_double("--grain-gap", optarg, &x))
                FAIL();
            sp.grain_gap = x * 1e-3;
            break;
        case 'E':
            if (uhpc_cli_long("--restarts", optarg, &l))
                FAIL();
            if (l < 0 || l > 1000) {
                uhpc_error_set(UHPC_ERANGE, "--restarts %ld: expected 0 to 1000", l);
                FAIL();
            }
            sp.restarts = (int)l;
            break;
        case 'W':
            sp.allow_drift = 1;
            break;
        case 'T':
            if (uhpc_surface_parse(optarg, &sp.surface))
                FAIL();
            break;
        case 'A':
            if (uhpc_cli_long("--attempts", optarg, &l))
                FAIL();
            sp.attempts = (int)l;
            break;
        case 'c':
            if (uhpc_clinker_parse(optarg, &sp.clinker))
                FAIL();
            break;
        case 'e':
            if (uhpc_cli_long("--seed", optarg, &l))
                FAIL();
            sp.seed = (uint64_t)l;
            break;
        case 'H':
            if (uhpc_cli_long("--threads", optarg, &l) || l < 1 || l > 4096) {
                free(mpaths);
                return uhpc_cli_usage_error(cmd, "--threads \"%s\": expected 1 to 4096", optarg);
            }
#ifdef _OPENMP
            omp_set_num_threads((int)l);
#endif
            break;
        case 'Z':
            if (!strcmp(optarg, "morton"))
                sp.order = UHPC_PACK_ORDER_MORTON;
            else if (!strcmp(optarg, "cell"))
                sp.order = UHPC_PACK_ORDER_CELL;
            else {
                uhpc_error_set(UHPC_EINVAL, "--order %s: expected morton or cell", optarg);
                FAIL();
            }
            break;
        case 'o':
            out = optarg;
            break;
        case 'J':
            report = optarg;
            break;
        case 'X':
            xdmf = optarg;
            break;
        default: {
            int r = uhpc_cli_tail_opt(cmd, pack_help, c, &json);
            if (r != UHPC_CLI_NEXT) {
                free(mpaths);
                return r;
            }
        }
        }
    }
#undef FAIL
    for (int i = optind; i < argc; i++) /* --meshes a.stl b.stl: the rest are meshes too */
        mpaths[nm++] = argv[i];
    if (!out) {
        free(mpaths);
        return uhpc_cli_usage_error(cmd, "--out SCENE.h5 is required");
    }
    char rpath[4096], xpath[4096];
    stem_path(rpath, sizeof rpath, out, ".pack.json");
    stem_path(xpath, sizeof xpath, out, ".xmf");
    if (report)
        snprintf(rpath, sizeof rpath, "%s", report);
    if (xdmf)
        snprintf(xpath, sizeof xpath, "%s", xdmf);
    if (!strcmp(rpath, out) || !strcmp(xpath, out) || !strcmp(rpath, xpath)) {
        free(mpaths);
        return uhpc_cli_usage_error(cmd, "scene, report and XDMF paths must differ");
    }
    uhpc_mesh *lib = NULL;
    size_t nlib = 0;
    uhpc_scene s;
    uhpc_pack_report r;
    int rc = 1;
    memset(&s, 0, sizeof s);
    memset(&r, 0, sizeof r);
    if (dir_exists_for(out) || dir_exists_for(rpath) || dir_exists_for(xpath))
        goto fail;
    if (sp.fraction > 0 && nm == 0) {
        uhpc_error_set(UHPC_EINVAL, "--aggregate-fraction %g needs grain meshes (--meshes DIR)",
                       sp.fraction);
        goto fail;
    }
    uhpc_install_signal_handlers();
    if (nm && sp.fraction > 0) {
        if (uhpc_mesh_library_load(mpaths, nm, &mo, &lib, &nlib))
            goto fail;
        for (size_t i = 0; i < nlib; i++) {
            if (lib[i].reversed)
                uhpc_note("%s: inside-out mesh, faces reversed", lib[i].path);
            if (lib[i].reoriented)
                uhpc_note("%s: inconsistent face orientation made consistent", lib[i].path);
            if (lib[i].degenerate_removed)
                uhpc_note("%s: %zu degenerate faces removed (--repair)", lib[i].path,
                          lib[i].degenerate_removed);
            if (lib[i].self_intersections_repaired)
                uhpc_note("%s: self-intersections removed (--repair), volume changed by %+.3f %%",
                          lib[i].path, 100 * lib[i].repair_volume_change);
            if (lib[i].shells > 1)
                uhpc_note("%s: shell %d of %d taken as a grain (--split-shells)", lib[i].path,
                          lib[i].shell, lib[i].shells);
        }
    }
    pack_progress prog = {"", 0};
    uhpc_progress_set_sink(pack_progress_line, &prog);
    int built = uhpc_pack_build(&sp, lib, nlib, &s, &r);
    uhpc_progress_set_sink(NULL, NULL);
    if (built)
        goto fail;
    {
        size_t len = 0, cap = sizeof s.command_line;
        for (int i = 0; i < argc && len + 1 < cap; i++)
            len += snprintf(s.command_line + len, cap - len, "%s%s", i ? " " : "uhpc ", argv[i]);
        const char *extra[2];
        int ne = 0;
        if (grading_table)
            extra[ne++] = grading_table;
        if (sp.clinker.mode == UHPC_CLINKER_IMAGE)
            extra[ne++] = sp.clinker.image;
        inputs_json(&s, lib, nlib, extra, ne);
    }
    double tw = uhpc_now();
    struct grains_ctx gctx = {&r, &s, lib, nlib};
    if (uhpc_scene_write_ext(&s, out, write_grains, &gctx))
        goto fail;
    if (uhpc_scene_write_xdmf(&s, out, xpath)) {
        unlink(out);
        goto fail;
    }
    tw = uhpc_now() - tw;
    char *txt = uhpc_pack_report_json(&sp, &r, &s, lib, nlib, out, tw);
    if (!txt || uhpc_write_file_atomic(rpath, txt, strlen(txt))) {
        if (!txt)
            uhpc_error_set(UHPC_ENOMEM, "out of memory writing the report");
        free(txt);
        unlink(out);
        unlink(xpath);
        goto fail;
    }
    if (json)
        puts(txt);
    else if (!uhpc_quiet)
        printf("%s: %zu particles (%zu binder, %zu aggregate), %zu bonds (%zu binder, %zu ITZ, "
               "%zu aggregate); aggregate fraction %.4f, packing density %.4f, %.1f s\n",
               out, s.np, r.np[0], r.np[1], s.nb, r.nb[0], r.nb[1], r.nb[2], r.grains.reached,
               r.pack.density, r.t_total + tw);
    free(txt);
    rc = 0;
fail:
    if (rc)
        rc = uhpc_cli_fail(cmd);
    uhpc_scene_free(&s);
    uhpc_pack_report_free(&r);
    uhpc_mesh_library_free(lib, nlib);
    free(mpaths);
    return rc;
}
