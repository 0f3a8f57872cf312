// Error reporting, allocation and launch checks of the CUDA backend.
#include <cstdio>
#include <cstdlib>
#include <string>

#include "cuda/cuda_check.h"
#include "cuda/device_buffer.h"
#include "cuda/launch.h"

namespace bvhforge::cuda {

void throw_cuda_error(cudaError_t code, const char* expr, const char* file, int line) {
    const std::string where = std::string(file) + ":" + std::to_string(line);
    throw Error(std::string("CUDA error ") + cudaGetErrorName(code) + " (" + cudaGetErrorString(code) + ") in " +
                expr + " at " + where);
}

void* device_allocate(size_t bytes, const char* what) {
    void* ptr = nullptr;
    const cudaError_t status = cudaMalloc(&ptr, bytes ? bytes : 1);
    if (status == cudaErrorMemoryAllocation) {
        cudaGetLastError();  // clear the error so the context stays usable
        size_t free_bytes = 0, total = 0;
        cudaMemGetInfo(&free_bytes, &total);
        char text[256];
        std::snprintf(text, sizeof text, "GPU out of memory allocating %s: %.1f MiB requested, %.1f MiB free of %.1f MiB",
                      what, bytes / 1048576.0, free_bytes / 1048576.0, total / 1048576.0);
        throw OutOfMemory(text);
    }
    BVHF_CUDA_CHECK(status);
    return ptr;
}

bool sync_every_launch() {
    static const bool sync = [] {
        const char* env = std::getenv("BVHF_CUDA_SYNC");
        return env && std::string(env) == "1";
    }();
    return sync;
}

void check_launch(const char* name, cudaStream_t stream) {
    cudaError_t status = cudaGetLastError();
    if (status == cudaSuccess && sync_every_launch()) status = cudaStreamSynchronize(stream);
    if (status != cudaSuccess) {
        throw Error(std::string("CUDA kernel ") + name + " failed: " + cudaGetErrorName(status) + " (" +
                    cudaGetErrorString(status) + ")");
    }
}

}  // namespace bvhforge::cuda
