// libFuzzer target: the glTF reader (GLB container, JSON through nlohmann-json and tinygltf,
// accessors, sparse substitution, meshopt decoding, the node tree) and flattening its scene.
#include "fuzz_checks.h"
#include "io/mesh_formats.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    bvhf_fuzz::expect_success_or_error([&] {
        bvhforge::LoadOptions limit;
        limit.max_decompressed_bytes = 64u << 20;  // declared sizes within the fuzzer's memory
        const bvhforge::MeshScene scene = bvhforge::io::parse_gltf(bvhf_fuzz::as_text(data, size), "fuzz.gltf", limit);
        for (const bvhforge::Mesh& mesh : scene.meshes) bvhf_fuzz::check_mesh(mesh);
        for (const bvhforge::MeshInstance& instance : scene.instances)
            if (instance.mesh >= scene.meshes.size()) __builtin_trap();
        bvhf_fuzz::check_mesh(bvhforge::flatten_mesh_scene(scene, "fuzz.gltf"));
    });
    return 0;
}
