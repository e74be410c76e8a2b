/* Built without CUDA: the GPU entry points refuse (uhpc_device_resolve never selects them). */
#include "uhpc/core.h"
#include "uhpc/imaging.h"

int uhpc_imaging_gpu_available(void)
{
    return 0;
}

int uhpc_nlm_gpu(const uhpc_image *in, uhpc_image *out, const uhpc_nlm_params *p)
{
    (void)in, (void)out, (void)p;
    return uhpc_error_set(UHPC_EINVAL, "--device gpu: built without CUDA");
}

int uhpc_bandpass_gpu(const uhpc_image *in, uhpc_image *out, const uhpc_bandpass_params *p)
{
    (void)in, (void)out, (void)p;
    return uhpc_error_set(UHPC_EINVAL, "--device gpu: built without CUDA");
}
