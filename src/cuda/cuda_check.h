// Checking every CUDA runtime call: a failure throws bvhforge::Error naming the call, the error
// and the source line (HIPRT's checkOro, pbrt's CUDA_CHECK).
#pragma once

#include <cuda_runtime.h>

#include <string>

#include "bvhforge/error.h"

namespace bvhforge::cuda {

[[noreturn]] void throw_cuda_error(cudaError_t code, const char* expr, const char* file, int line);

}  // namespace bvhforge::cuda

#define BVHF_CUDA_CHECK(expr)                                                              \
    do {                                                                                   \
        const cudaError_t bvhf_cuda_status_ = (expr);                                      \
        if (bvhf_cuda_status_ != cudaSuccess) {                                            \
            ::bvhforge::cuda::throw_cuda_error(bvhf_cuda_status_, #expr, __FILE__, __LINE__); \
        }                                                                                  \
    } while (0)
