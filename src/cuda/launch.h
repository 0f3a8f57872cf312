// One way to launch kernels: named, on the caller's stream, checked (Warp's wp_launch_device).
// With BVHF_CUDA_SYNC=1 in the environment every launch is synchronised and checked at once, so
// a fault is reported at the kernel that caused it. Without it a fault shows up later, at some
// other call's synchronisation or copy; every launch is therefore recorded (name and stream) until
// its stream is known to have completed, and an error that a fault leaves behind names the
// kernels that may have caused it (cuda_check.h).
#pragma once

#include <cuda_runtime.h>

#include <cstdint>

#include "cuda/cuda_check.h"

namespace bvhforge::cuda {

bool sync_every_launch();
/// Records the launch of `name` on `stream` (kernels launched by libraries such as CUB too).
void record_launch(const char* name, cudaStream_t stream);
void check_launch(const char* name, cudaStream_t stream);

inline uint32_t blocks_for(uint64_t n, uint32_t block) { return static_cast<uint32_t>((n + block - 1) / block); }

template <class Kernel, class... Args>
void launch(const char* name, dim3 grid, dim3 block, cudaStream_t stream, Kernel kernel, Args... args) {
    if (grid.x == 0 || grid.y == 0 || grid.z == 0) return;
    kernel<<<grid, block, 0, stream>>>(args...);
    check_launch(name, stream);
}

}  // namespace bvhforge::cuda
