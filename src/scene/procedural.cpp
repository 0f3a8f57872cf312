// PLACEHOLDER until the procedural scene lands: a flat grid.
#include "bvhforge/error.h"
#include "bvhforge/scene.h"

namespace bvhforge {

Scene make_procedural_scene(const ProceduralOptions& options) {
    Scene scene;
    const uint32_t side = 64;
    for (uint32_t j = 0; j <= side; ++j)
        for (uint32_t i = 0; i <= side; ++i) scene.mesh.vertices.push_back({float(i), 0.0f, float(j)});
    for (uint32_t j = 0; j < side; ++j)
        for (uint32_t i = 0; i < side; ++i) {
            const uint32_t a = j * (side + 1) + i;
            scene.mesh.triangles.push_back({a, a + 1, a + side + 1});
            scene.mesh.triangles.push_back({a + 1, a + side + 2, a + side + 1});
        }
    (void)options;
    return scene;
}

}  // namespace bvhforge
