// Builds without nvcc: the CUDA entry points exist and say the backend is absent.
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
}  // namespace cuda

namespace detail {
std::unique_ptr<Accel::Backend> make_cuda_backend(const Device&) { throw Error(kAbsent); }
}  // namespace detail

}  // namespace bvhforge
