// Builds without nvcc: the CUDA entry points exist and say the backend is absent.
#include <cstdint>

#include "accel/backend.h"
#include "bvhforge/error.h"

namespace bvhforge {
namespace {
const char* kAbsent = "this build of bvhforge has no CUDA backend (nvcc was not found when it was configured)";
}  // namespace

namespace cuda {
bool available(std::string* why) {
    if (why) *why = kAbsent;
    return false;
}
int device_count() { return 0; }
std::string device_description(int) { throw Error(kAbsent); }
AllocationCounts allocation_counts() { return {}; }
size_t set_allocation_cap_for_testing(size_t) { return SIZE_MAX; }
void fail_allocation_for_testing(size_t) {}
size_t device_free_memory_for_testing(int) { return 0; }
void launch_faulting_kernel_for_testing(Accel::Backend&) { throw Error(kAbsent); }
void corrupt_tree_for_testing(Accel::Backend&) { throw Error(kAbsent); }
}  // namespace cuda

namespace detail {
std::unique_ptr<Accel::Backend> make_cuda_backend(const Device&) { throw Error(kAbsent); }
}  // namespace detail

}  // namespace bvhforge
