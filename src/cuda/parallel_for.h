// The one loop shape of the CUDA backend, as cpu::parallel_for is the CPU's: fn(i) for every i
// in [0, n), one thread each, enqueued on the caller's stream through launch() (pbrt's
// GPUParallelFor). `fn` is a __device__ lambda that calls one core function.
#pragma once

#include <cstdint>

#include "cuda/launch.h"

namespace bvhforge::cuda {

template <class Fn>
__global__ void parallel_for_kernel(uint64_t n, Fn fn) {
    const uint64_t i = uint64_t(blockIdx.x) * blockDim.x + threadIdx.x;
    if (i < n) fn(i);
}

template <class Fn>
void parallel_for(const char* name, uint64_t n, cudaStream_t stream, Fn fn, uint32_t block = 256) {
    if (n == 0) return;
    launch(name, blocks_for(n, block), block, stream, parallel_for_kernel<Fn>, n, fn);
}

}  // namespace bvhforge::cuda
