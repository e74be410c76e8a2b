/* Built without CUDA: the GPU entry points refuse (uhpc_device_resolve never selects them). */
#include "uhpc/core.h"
#include "uhpc/imaging.h"
#include "gpu_private.h"

static int no_cuda(void)
{
    return uhpc_error_set(UHPC_EINVAL, "--device gpu: built without CUDA");
}

int uhpc_imaging_gpu_available(void)
{
    return 0;
}

void uhpc_imaging_gpu_warmup(size_t width, size_t height)
{
    (void)width, (void)height;
}

double uhpc_imaging_gpu_warmup_wait(void)
{
    return 0;
}

int uhpc_nlm_gpu(const uhpc_image *in, uhpc_image *out, const uhpc_nlm_params *p)
{
    (void)in, (void)out, (void)p;
    return no_cuda();
}

int uhpc_bandpass_gpu(const uhpc_image *in, uhpc_image *out, const uhpc_bandpass_params *p)
{
    (void)in, (void)out, (void)p;
    return no_cuda();
}

int uhpc_quantize_gpu(const uhpc_image *in, uint16_t *q, int bits, int autoscale, double sat_pct,
                      double *lo, double *hi)
{
    (void)in, (void)q, (void)bits, (void)autoscale, (void)sat_pct, (void)lo, (void)hi;
    return no_cuda();
}

int uhpc_particles_find_gpu(const uint8_t *labels, size_t width, size_t height,
                            uhpc_particle_set *ps, int keep_map)
{
    (void)labels, (void)width, (void)height, (void)ps, (void)keep_map;
    return no_cuda();
}

int uhpc_gpu_seg_fits(size_t width, size_t height, const uhpc_segment_params *p,
                      const uhpc_nlm_params *nlm)
{
    (void)width, (void)height, (void)p, (void)nlm;
    return 0;
}

int uhpc_gpu_seg_begin(const uhpc_image *img, uhpc_gpu_seg **g)
{
    (void)img;
    *g = NULL;
    return no_cuda();
}

int uhpc_gpu_seg_nlm(uhpc_gpu_seg *g, const uhpc_nlm_params *p)
{
    (void)g, (void)p;
    return no_cuda();
}

int uhpc_gpu_seg_bandpass(uhpc_gpu_seg *g, const uhpc_bandpass_params *p)
{
    (void)g, (void)p;
    return no_cuda();
}

int uhpc_gpu_seg_quantize(uhpc_gpu_seg *g, int bits, int autoscale, double sat_pct, double *lo,
                          double *hi, uint64_t *hist, size_t nbins, uint16_t *grey)
{
    (void)g, (void)bits, (void)autoscale, (void)sat_pct, (void)lo, (void)hi, (void)hist,
        (void)nbins, (void)grey;
    return no_cuda();
}

int uhpc_gpu_seg_classify(uhpc_gpu_seg *g, const uint8_t *lut, size_t nlut)
{
    (void)g, (void)lut, (void)nlut;
    return no_cuda();
}

int uhpc_gpu_seg_particles(uhpc_gpu_seg *g, double min_px, uhpc_particle_set *kept,
                           uint64_t *dropped_px, uint64_t count[UHPC_SEG_NPHASES], uint8_t *labels)
{
    (void)g, (void)min_px, (void)kept, (void)dropped_px, (void)count, (void)labels;
    return no_cuda();
}

void uhpc_gpu_seg_end(uhpc_gpu_seg *g)
{
    (void)g;
}
