// Checking every CUDA runtime call: a failure throws bvhforge::Error naming the call, the error
// and the source line (HIPRT's checkOro, pbrt's CUDA_CHECK). A fault of an earlier kernel (an
// illegal address, a trap) is reported by whichever call comes next; then the message also names
// the kernels launched since their streams last completed (launch.h), one of which caused it.
#pragma once

#include <cuda_runtime.h>

#include <string>

#include "bvhforge/error.h"

namespace bvhforge::cuda {

[[noreturn]] void throw_cuda_error(cudaError_t code, const char* expr, const char* file, int line);

/// True for the errors a faulting kernel leaves behind (the context is unusable afterwards).
bool is_kernel_fault(cudaError_t code);

/// cudaStreamSynchronize that, on success, forgets the launches recorded on `stream` (they have
/// completed without a fault). Use it inside BVHF_CUDA_CHECK.
cudaError_t stream_synchronize(cudaStream_t stream);

}  // namespace bvhforge::cuda

#define BVHF_CUDA_CHECK(expr)                                                              \
    do {                                                                                   \
        const cudaError_t bvhf_cuda_status_ = (expr);                                      \
        if (bvhf_cuda_status_ != cudaSuccess) {                                            \
            ::bvhforge::cuda::throw_cuda_error(bvhf_cuda_status_, #expr, __FILE__, __LINE__); \
        }                                                                                  \
    } while (0)
