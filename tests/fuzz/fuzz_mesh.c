/* libFuzzer target: the mesh readers (geometry/cgal_mesh.cpp: STL ASCII and binary, OFF, OBJ,
 * PLY through CGAL, then the closed/manifold/self-intersection checks and repairs). The first
 * input byte picks the extension (bits 0-1) and the options (bit 2: repair, bit 3: split shells,
 * bit 4: force); the rest is the file. A mesh that loads must be closed with a positive volume
 * and classify its own centroid without error. */
#include "fuzz_file.h"
#include "uhpc/core.h"
#include "uhpc/geometry.h"

#include <math.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1)
        return 0;
    static const char *ext[4] = {".stl", ".off", ".obj", ".ply"};
    const char *p = fz_write(data + 1, size - 1, ext[data[0] & 3]);
    if (!p)
        return 0;
    uhpc_mesh_opts o = {1.0, (data[0] >> 2) & 1, (data[0] >> 4) & 1, (data[0] >> 3) & 1};
    uhpc_mesh *ms = NULL;
    size_t n = 0;
    uhpc_error_clear();
    if (uhpc_mesh_load_shells(p, &o, &ms, &n) == 0) {
        for (size_t i = 0; i < n; i++) {
            uint8_t in;
            if (!(ms[i].volume > 0) || !isfinite(ms[i].volume) || ms[i].nf < 4 ||
                uhpc_mesh_contains(&ms[i], ms[i].centroid, 1, &in))
                abort();
            uhpc_mesh_free(&ms[i]);
        }
        free(ms);
    }
    return 0;
}
