// libFuzzer target: the OBJ parser on arbitrary text.
#include "fuzz_checks.h"
#include "io/mesh_formats.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    bvhf_fuzz::expect_success_or_error([&] { bvhf_fuzz::check_mesh(bvhforge::io::parse_obj(bvhf_fuzz::as_text(data, size), "fuzz.obj")); });
    return 0;
}
