/* libFuzzer target: the image readers of imaging/image_io.c (TIFF through libtiff, PNG through
 * libpng, BMP through stb_image, chosen by the file's signature) on arbitrary bytes: probe, read
 * and the label-TIFF reader. A read that succeeds must give the size the probe announced. */
#include "fuzz_file.h"
#include "uhpc/core.h"
#include "uhpc/imaging.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *p = fz_write(data, size, ".img");
    if (!p)
        return 0;
    uhpc_image_info info;
    uhpc_error_clear();
    int probed = uhpc_image_probe(p, &info) == 0;
    uhpc_image img;
    uhpc_error_clear();
    if (uhpc_image_read(p, &img) == 0) {
        if (!probed || img.width != info.width || img.height != info.height || !img.data)
            abort();
        double sum = 0;
        for (size_t i = 0; i < img.width * img.height; i++)
            sum += img.data[i];
        if (sum != sum)
            abort();
        uhpc_image_free(&img);
    }
    uint8_t *labels = NULL;
    size_t w = 0, h = 0;
    uhpc_error_clear();
    if (uhpc_labels_read_tiff(p, &labels, &w, &h) == 0)
        free(labels);
    return 0;
}
