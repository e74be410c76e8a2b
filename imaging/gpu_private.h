/* Device-resident segmentation pipeline: the image is uploaded once and stays on the
 * GPU through NLM, band-pass, quantize, classification and particle analysis; only the histogram
 * (for the CPU's exact k-means), the final labels, the grey image and the particle records come
 * back. imaging/cuda/imaging_gpu.cu implements it, imaging/gpu_stub.c refuses. Private to the
 * imaging module (segment.c). */
#ifndef UHPC_IMAGING_GPU_PRIVATE_H
#define UHPC_IMAGING_GPU_PRIVATE_H

#include "uhpc/imaging.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct uhpc_gpu_seg uhpc_gpu_seg;

/* 1 when the whole pipeline's device buffers for a width x height image (with these steps) fit
 * the GPU memory budget; 0: use the step-by-step path. */
int uhpc_gpu_seg_fits(size_t width, size_t height, const uhpc_segment_params *p,
                      const uhpc_nlm_params *nlm_resolved);
/* Upload img (float) to the device. */
int uhpc_gpu_seg_begin(const uhpc_image *img, uhpc_gpu_seg **g);
int uhpc_gpu_seg_nlm(uhpc_gpu_seg *g, const uhpc_nlm_params *resolved);
int uhpc_gpu_seg_bandpass(uhpc_gpu_seg *g, const uhpc_bandpass_params *p);
/* uhpc_quantize on the device, then the grey-level histogram (nbins = 256 or 65536); grey (n
 * values) is downloaded when not NULL. */
int uhpc_gpu_seg_quantize(uhpc_gpu_seg *g, int bits, int autoscale, double sat_pct, double *lo,
                          double *hi, uint64_t *hist, size_t nbins, uint16_t *grey);
/* labels = lut[grey] on the device; then particle analysis: 8-connected components, particles of
 * a non-matrix phase below min_px become matrix; kept receives the kept non-matrix particles in
 * raster order of their first pixel (as segment.c's CPU path), dropped_px the relabelled pixels,
 * count[] the final pixels per phase; labels (n values) is downloaded. */
int uhpc_gpu_seg_classify(uhpc_gpu_seg *g, const uint8_t *lut, size_t nlut);
int uhpc_gpu_seg_particles(uhpc_gpu_seg *g, double min_px, uhpc_particle_set *kept,
                           uint64_t *dropped_px, uint64_t count[UHPC_SEG_NPHASES], uint8_t *labels);
void uhpc_gpu_seg_end(uhpc_gpu_seg *g);

/* Shared by the CPU and GPU quantize: the autoscale range from the 2^20-bin histogram of
 * (v - mn) * scale (ImageJ stretchHistogram, sat_pct/2 percent per tail). */
void uhpc_quantize_range_from_hist(const uint64_t *h, size_t n, double sat_pct, float mn,
                                   double scale, double *lo, double *hi);
enum { UHPC_QUANT_NB = 1 << 20, UHPC_QUANT_SORT_MAX = 65536 };

#ifdef __cplusplus
}
#endif
#endif
