// libFuzzer target: load_mesh's whole pipeline on file content in memory: gzip inflation (within
// a 16 MiB limit, so that bombs hit the limit rather than -rss_limit_mb), the sniff of the first
// bytes, then the parser the content names.
#include "fuzz_checks.h"
#include "io/mesh_formats.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const bvhforge::LoadOptions options{16u << 20};
    bvhf_fuzz::expect_success_or_error([&] {
        const bvhforge::Mesh mesh = bvhforge::io::load_mesh_from_memory(bvhf_fuzz::as_text(data, size), "fuzz.gz", options);
        if (mesh.triangles.empty()) __builtin_trap();  // load_mesh promises a triangle
        bvhf_fuzz::check_mesh(mesh);
    });
    return 0;
}
