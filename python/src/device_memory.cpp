// See device_memory.h. Without the CUDA backend there is no device memory to give.
#include "device_memory.h"

#include <nanobind/ndarray.h>

#include <string>

#include "bvhforge/error.h"
#include "bvhforge/view.h"

#if defined(BVHF_HAVE_CUDA)
#include <cuda_runtime.h>
#endif

namespace nb = nanobind;
using namespace nb::literals;

namespace {

#if defined(BVHF_HAVE_CUDA)
nb::dlpack::dtype dlpack_type(bvhforge::ScalarType t) {
    using bvhforge::ScalarType;
    switch (t) {
        case ScalarType::float32: return nb::dtype<float>();
        case ScalarType::float64: return nb::dtype<double>();
        case ScalarType::int32: return nb::dtype<int32_t>();
        case ScalarType::int64: return nb::dtype<int64_t>();
        case ScalarType::uint32: return nb::dtype<uint32_t>();
        default: return nb::dtype<bool>();  // uint8 outputs are flags
    }
}
#endif

}  // namespace

void bind_device_memory(nb::module_& m) {
    m.def(
        "device_empty_jax",
        [](int type, size_t rows, size_t cols, int device) -> nb::object {
#if defined(BVHF_HAVE_CUDA)
            const auto t = static_cast<bvhforge::ScalarType>(type);
            const size_t bytes = rows * cols * bvhforge::scalar_size(t);
            int previous = 0;
            cudaGetDevice(&previous);
            cudaSetDevice(device);
            void* p = nullptr;
            const cudaError_t status = cudaMalloc(&p, bytes ? bytes : 1);
            cudaSetDevice(previous);
            if (status != cudaSuccess) {
                cudaGetLastError();
                throw bvhforge::OutOfMemory("GPU out of memory allocating " + std::to_string(bytes) + " bytes of results");
            }
            nb::capsule owner(p, [](void* q) noexcept { cudaFree(q); });
            const size_t shape2[2] = {rows, cols};
            nb::ndarray<nb::jax> a(p, cols == 1 ? 1 : 2, shape2, owner, nullptr, dlpack_type(t), nb::device::cuda::value, device);
            return nb::cast(a, nb::rv_policy::reference);
#else
            (void)type, (void)rows, (void)cols, (void)device;
            throw bvhforge::Error("this build of bvhforge has no CUDA backend");
#endif
        },
        "type"_a, "rows"_a, "cols"_a, "device"_a);
}
