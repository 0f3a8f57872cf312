// CPU frames: one OpenMP loop over pixels around core::render_pixel.
#include <atomic>

#include "bvhforge/error.h"
#include "bvhforge/render.h"
#include "core/render_pixel.h"
#include "cpu/query_dispatch.h"

namespace bvhforge {
namespace {

void check_camera(const Camera& camera) {
    if (camera.width == 0 || camera.height == 0) throw Error("camera has an empty viewport");
    if (static_cast<uint64_t>(camera.width) * camera.height > 0xFFFFFFFFull) {
        throw Error("camera viewport of " + std::to_string(camera.width) + " x " +
                    std::to_string(camera.height) + " pixels exceeds 2^32 pixels");
    }
}

/// Renders every pixel with `query` (closest + occluded), reading hit triangles from `tris`.
template <class Query>
Frame render_with(const Query& query, const PackedTriangle* tris, const Camera& camera, uint32_t samples) {
    check_camera(camera);
    Frame frame;
    frame.width = camera.width;
    frame.height = camera.height;
    const size_t pixels = static_cast<size_t>(camera.width) * camera.height;
    frame.face_ids.resize(pixels);
    frame.t.resize(pixels);
    frame.ao.resize(pixels);
    std::atomic<bool> overflow{false};
    const int64_t rows = camera.height;
#pragma omp parallel for schedule(dynamic, 1)
    for (int64_t j = 0; j < rows; ++j) {
        core::TraversalStatus status;
        for (uint32_t i = 0; i < camera.width; ++i) {
            const size_t p = static_cast<size_t>(j) * camera.width + i;
            core::render_pixel(
                camera, i, static_cast<uint32_t>(j), samples, tris,
                [&](const core::RayData& r) { return query.closest(r, status); },
                [&](const core::RayData& r, uint32_t ignore) { return query.occluded(r, ignore, status); },
                frame.face_ids[p], frame.t[p], frame.ao[p]);
        }
        if (status.stack_overflow) overflow = true;
    }
    if (overflow) throw Error("render: traversal stack overflow (tree deeper than its bound)");
    return frame;
}

}  // namespace

std::vector<Ray> primary_rays(const Camera& camera) {
    check_camera(camera);
    std::vector<Ray> rays(size_t(camera.width) * camera.height);
    const int64_t rows = camera.height;
#pragma omp parallel for schedule(static)
    for (int64_t j = 0; j < rows; ++j) {
        for (uint32_t i = 0; i < camera.width; ++i) {
            rays[size_t(j) * camera.width + i] =
                Ray{camera.centre, core::kPrimaryTmin, core::primary_ray_direction(camera, i, uint32_t(j)), core::kFltMax};
        }
    }
    return rays;
}

Frame render_cpu(const Bvh& bvh, const Camera& camera, const RenderOptions& options) {
    Frame frame;
    cpu::with_bvh_query(bvh, options.test, [&](auto query) {
        frame = render_with(query, bvh.triangles.data(), camera, options.ao_samples);
    });
    return frame;
}

Frame render_primary_cpu(const Bvh& bvh, const Camera& camera, const RenderOptions& options) {
    Frame frame;
    cpu::with_bvh_query(bvh, options.test, [&](auto query) {
        frame = render_with(query, bvh.triangles.data(), camera, 0);
    });
    frame.ao.clear();
    return frame;
}

Frame render_brute_force_cpu(const Mesh& mesh, const Camera& camera, const RenderOptions& options) {
    validate_mesh(mesh);
    const std::vector<PackedTriangle> tris = cpu::pack_in_id_order(mesh);
    Frame frame;
    cpu::with_brute_force_query(tris, options.test, [&](auto query) {
        frame = render_with(query, tris.data(), camera, options.ao_samples);
    });
    return frame;
}

}  // namespace bvhforge
