// The CLI's CUDA backend is not written yet (issue 3): report it.
#include "cli/backend.h"

namespace bvhforge::cli {
std::unique_ptr<Backend> make_cuda_backend(std::string& why) {
    why = "the CUDA backend is not implemented yet";
    return nullptr;
}
}  // namespace bvhforge::cli
