/* The readers under test take a path (libtiff, libpng, stb_image and CGAL open the file
 * themselves), so each input is written to one file in a private temporary folder, with the
 * extension that selects the reader; the folder is removed at exit. */
#ifndef UHPC_FUZZ_FILE_H
#define UHPC_FUZZ_FILE_H
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static char fz_dir[512], fz_path[600];

static void fz_cleanup(void)
{
    if (fz_path[0])
        unlink(fz_path);
    if (fz_dir[0])
        rmdir(fz_dir);
}

/* the path of a file holding data[0..size) and ending in ext (".stl", ""); NULL on failure */
static const char *fz_write(const uint8_t *data, size_t size, const char *ext)
{
    if (!fz_dir[0]) {
        const char *t = getenv("TMPDIR");
        snprintf(fz_dir, sizeof fz_dir, "%s/uhpc-fuzz-XXXXXX", t && *t ? t : "/tmp");
        if (!mkdtemp(fz_dir)) {
            fz_dir[0] = 0;
            return NULL;
        }
        atexit(fz_cleanup);
    }
    if (fz_path[0])
        unlink(fz_path);
    snprintf(fz_path, sizeof fz_path, "%s/in%s", fz_dir, ext);
    FILE *f = fopen(fz_path, "wb");
    if (!f)
        return NULL;
    int ok = fwrite(data, 1, size, f) == size;
    ok = fclose(f) == 0 && ok;
    return ok ? fz_path : NULL;
}
#endif
