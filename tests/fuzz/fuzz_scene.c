/* libFuzzer target, structure-aware: the input is a recipe of HDF5 mutations (fuzz_h5.h) applied
 * to a valid small lattice scene, then read by uhpc_scene_read (core/scene.c). The read either
 * fails with a message naming the file, or gives a scene that passes uhpc_scene_validate. */
#include "fuzz_file.h"
#include "fuzz_h5.h"
#include "uhpc/core.h"
#include "uhpc/h5util.h"
#include "uhpc/scene.h"

static unsigned char *base;
static size_t nbase;

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    uhpc_h5_quiet();
    fh_init();
    uhpc_quiet = 1;
    uhpc_scene s;
    uhpc_lattice_spec sp = {.shape = UHPC_SPECIMEN_PRISM,
                            .dims = {2e-3, 2e-3, 3e-3},
                            .diameter = 1e-3,
                            .bond_ratio = 1.0};
    const char *p = fz_write((const uint8_t *)"", 0, ".h5");
    if (!p || uhpc_scene_lattice(&s, &sp) || uhpc_scene_write(&s, p) || fh_index(p) ||
        uhpc_read_file(p, (char **)&base, &nbase)) {
        fprintf(stderr, "fuzz_scene: cannot build the base scene: %s\n", uhpc_error_message());
        abort();
    }
    uhpc_scene_free(&s);
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *p = fz_write((const uint8_t *)"", 0, ".h5");
    if (!p || fh_mutate(p, base, nbase, data, size))
        return 0;
    uhpc_scene s;
    uhpc_error_clear();
    if (uhpc_scene_read(&s, p) == 0) {
        if (uhpc_scene_validate(&s, p))
            abort();
        uhpc_scene_free(&s);
    } else if (!strstr(uhpc_error_message(), p)) {
        fprintf(stderr, "message does not name the file: %s\n", uhpc_error_message());
        abort();
    }
    return 0;
}
