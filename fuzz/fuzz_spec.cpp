// libFuzzer target: the procedural and random-boxes spec parsers ("procedural:triangles=10M",
// "boxes:1M,overlaps=5,seed=2"). A successful parse must give values in the documented ranges.
#include <cmath>
#include <string>

#include "bvhforge/tools/scene.h"
#include "fuzz_checks.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string spec(bvhf_fuzz::as_text(data, size));
    bvhf_fuzz::expect_success_or_error([&] {
        const bvhforge::ProceduralOptions p = bvhforge::parse_procedural_spec(spec);
        if (p.triangles < 1000 || p.triangles > bvhforge::kMaxTriangles) __builtin_trap();
    });
    bvhf_fuzz::expect_success_or_error([&] {
        const bvhforge::RandomBoxesOptions b = bvhforge::parse_random_boxes_spec(spec);
        if (b.count < 1 || b.count > bvhforge::kMaxTriangles) __builtin_trap();
        if (!std::isfinite(b.overlaps_per_box) || b.overlaps_per_box <= 0) __builtin_trap();
    });
    return 0;
}
