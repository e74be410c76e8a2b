/* Stand-in for the CUDA backend in builds without CUDA (solver/cuda/gpu_backend.cu replaces it). It
 * reports that no GPU path is built, so --device gpu fails cleanly and --device auto picks the CPU.
 */
#include "backend.h"
#include "uhpc/core.h"

int uhpc_gpu_available(void)
{
    return 0;
}

void uhpc_gpu_prewarm(void) {}

int uhpc_backend_gpu(uhpc_backend *b)
{
    (void)b;
    return uhpc_error_set(UHPC_EINVAL, "--device gpu: this uhpc was built without the CUDA "
                                       "backend (use --device cpu or auto)");
}
