// Test-only hooks into the CUDA backend (declared in accel/backend.h): faults provoked on purpose,
// so tests/cuda can check that a kernel fault surfaces as an Error naming the kernel. Each leaves
// the process's CUDA context unusable; the tests run them in a death test's own process.
#include <cstdint>
#include <string>

#include "accel/backend.h"
#include "cuda/cuda_backend.h"
#include "cuda/launch.h"

namespace bvhforge::cuda {
namespace {

CudaBackend& cuda_backend(Accel::Backend& backend, const char* hook) {
    auto* cuda = dynamic_cast<CudaBackend*>(&backend);
    if (!cuda) throw Error(std::string(hook) + ": the Accel is not on a CUDA device");
    return *cuda;
}

// `target` is null: the compiler cannot drop the store, and the device has nothing mapped there.
__global__ void fault_kernel(volatile uint32_t* target) {
    if (threadIdx.x == 0) *target = 1u;
}

}  // namespace

void launch_faulting_kernel_for_testing(Accel::Backend& backend) {
    CudaBackend& s = cuda_backend(backend, "launch_faulting_kernel_for_testing");
    DeviceGuard guard(s.device_id);
    launch("fault_for_testing", 1, 32, s.stream_, fault_kernel, static_cast<volatile uint32_t*>(nullptr));
}

void corrupt_tree_for_testing(Accel::Backend& backend) {
    CudaBackend& s = cuda_backend(backend, "corrupt_tree_for_testing");
    DeviceGuard guard(s.device_id);
    s.require_tree();
    TraceNode root;
    BVHF_CUDA_CHECK(cudaMemcpyAsync(&root, s.trace.get(), sizeof root, cudaMemcpyDeviceToHost, s.stream_));
    BVHF_CUDA_CHECK(stream_synchronize(s.stream_));
    // Inner children about 2^31 nodes (128 GiB) past the tree: far outside any allocation.
    root.left = root.right = 0x7FFFFFF0u;
    root.left_count = root.right_count = 0;
    BVHF_CUDA_CHECK(cudaMemcpyAsync(s.trace.get(), &root, sizeof root, cudaMemcpyHostToDevice, s.stream_));
    BVHF_CUDA_CHECK(stream_synchronize(s.stream_));
}

}  // namespace bvhforge::cuda
