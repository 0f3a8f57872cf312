// libFuzzer target: the MeshLab camera reader on arbitrary text.
#include <string>

#include "bvhforge/tools/camera_io.h"
#include "fuzz_checks.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    bvhf_fuzz::expect_success_or_error([&] { bvhforge::parse_meshlab_camera(bvhf_fuzz::as_text(data, size), "fuzz.xml"); });
    return 0;
}
