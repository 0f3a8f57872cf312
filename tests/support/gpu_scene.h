// The GPU tests' view of a CUDA Accel: the geometry resident on the GPU, rebuilt with any
// options, and the backend's own arrays (the whole tree with its trace layout, wide trees) for
// comparisons with the CPU, byte for byte. Everything goes through bvhforge::Accel.
#pragma once

#include <span>
#include <vector>

#include "bvhforge/error.h"
#include "support/test_support.h"

namespace bvhf_test {

class GpuScene {
public:
    /// The mesh's geometry on CUDA device 0, no tree yet (callers check BVHF_REQUIRE_GPU first).
    explicit GpuScene(const bvhforge::Mesh& mesh) : accel_(bvhforge::Device::cuda()) {
        if (mesh.triangles.empty()) throw bvhforge::Error("GpuScene: no triangles");
        accel_.backend().set_mesh(mesh);
    }

    bvhforge::Accel& accel() { return accel_; }

    std::vector<bvhforge::Phase> build(const bvhforge::BuildOptions& options = {}) {
        accel_.rebuild(options);
        return accel_.last_phases();
    }
    bvhforge::Bvh download_bvh() { return accel_.backend().download(); }
    void upload_bvh(const bvhforge::Bvh& bvh) { accel_.backend().upload(bvh); }

    bvhforge::Frame render(const bvhforge::Camera& camera, const bvhforge::RenderOptions& options = {}) {
        return accel_.render(camera, options);
    }
    bvhforge::Frame render_brute_force(const bvhforge::Camera& camera, bvhforge::RenderOptions options = {}) {
        options.brute_force = true;
        return accel_.render(camera, options);
    }

    void closest_hit(std::span<const bvhforge::Ray> rays, std::span<bvhforge::Hit> hits, bvhforge::TriangleTest test,
                     bool brute_force = false) {
        accel_.closest_hit(bvhforge::ray_batch(rays), bvhforge::hit_outputs(hits), {test, brute_force});
    }
    void any_hit(std::span<const bvhforge::Ray> rays, std::span<uint8_t> occluded, bvhforge::TriangleTest test,
                 std::span<const uint32_t> ignore = {}) {
        std::optional<bvhforge::ArrayView> skip;
        if (!ignore.empty()) skip = bvhforge::host_view(ignore.data(), ignore.size());
        accel_.any_hit(bvhforge::ray_batch(rays), bvhforge::host_view(occluded.data(), occluded.size()), {test, false}, skip);
    }

    std::vector<bvhforge::Phase> convert_to_wide(uint32_t width) { return accel_.convert_to_wide(width).phases; }
    bvhforge::WideBvh download_wide() { return accel_.backend().download_wide(); }
    std::vector<bvhforge::Phase> collapse_leaves(uint32_t max_leaf_size) { return accel_.collapse_leaves(max_leaf_size); }

    bvhforge::OverlapResult self_overlaps(const bvhforge::OverlapOptions& options = {}) { return accel_.self_overlaps(options); }
    bvhforge::OverlapResult query_overlaps(const std::vector<bvhforge::Aabb>& boxes, const bvhforge::OverlapOptions& options = {}) {
        return accel_.query_overlaps(bvhforge::field_view(&boxes.data()->lo.x, boxes.size(), 6, sizeof(bvhforge::Aabb)), options);
    }

    size_t device_bytes() const { return accel_.memory_bytes(); }

private:
    bvhforge::Accel accel_;
};

}  // namespace bvhf_test
