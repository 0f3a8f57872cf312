// CPU frames: one OpenMP loop over pixel rows around core::render_pixel.
#include "cpu/render_cpu.h"

#include <atomic>

#include "bvhforge/error.h"
#include "core/dispatch.h"
#include "core/render_pixel.h"
#include "cpu/id_order.h"
#include "cpu/parallel.h"
#include "cpu/query_cpu.h"

namespace bvhforge {
namespace {

/// Renders every pixel with `query` (closest + occluded), reading hit triangles from its `tris`.
template <class Query>
void render_with(const Query& query, const Camera& camera, uint32_t samples, const FramePointers& out) {
    check_camera(camera);
    std::atomic<bool> overflow{false};
    cpu::parallel_for_dynamic(camera.height, 1, [&](int64_t j) {
        core::TraversalStatus status;
        for (uint32_t i = 0; i < camera.width; ++i) {
            const size_t p = static_cast<size_t>(j) * camera.width + i;
            int32_t face;
            float t, ao;
            core::render_pixel(
                camera, i, static_cast<uint32_t>(j), samples, query.tris,
                [&](const core::RayData& r) { return query.closest(r, status); },
                [&](const core::RayData& r, uint32_t ignore) { return query.occluded(r, ignore, status); }, face, t, ao);
            if (out.face_ids) out.face_ids[p] = face;
            if (out.t) out.t[p] = t;
            if (out.ao) out.ao[p] = ao;
        }
        if (status.stack_overflow) overflow = true;
    });
    if (overflow) throw Error("render: traversal stack overflow (tree deeper than its bound)");
}

Frame host_frame(const Camera& camera, bool with_ao, FramePointers& out) {
    Frame f = make_frame(camera, with_ao);
    out = FramePointers{f.face_ids.data(), f.t.data(), with_ao ? f.ao.data() : nullptr};
    return f;
}

}  // namespace

void render_cpu(const Bvh& bvh, const Camera& camera, const RenderOptions& options, const FramePointers& out) {
    core::with_tree_query(host_trace_tree(bvh), options.test,
                          [&](auto query) { render_with(query, camera, options.ao_samples, out); });
}

void render_brute_force_cpu(const std::vector<PackedTriangle>& id_order, const Camera& camera, const RenderOptions& options,
                            const FramePointers& out) {
    core::with_brute_force_query(id_order.data(), static_cast<uint32_t>(id_order.size()), options.test,
                                 [&](auto query) { render_with(query, camera, options.ao_samples, out); });
}

Frame render_cpu(const Bvh& bvh, const Camera& camera, const RenderOptions& options) {
    FramePointers out;
    Frame f = host_frame(camera, true, out);
    render_cpu(bvh, camera, options, out);
    return f;
}

Frame render_primary_cpu(const Bvh& bvh, const Camera& camera, const RenderOptions& options) {
    FramePointers out;
    Frame f = host_frame(camera, false, out);
    RenderOptions primary = options;
    primary.ao_samples = 0;
    render_cpu(bvh, camera, primary, out);
    return f;
}

Frame render_brute_force_cpu(const Mesh& mesh, const Camera& camera, const RenderOptions& options) {
    validate_mesh(mesh);
    FramePointers out;
    Frame f = host_frame(camera, true, out);
    render_brute_force_cpu(cpu::pack_in_id_order(mesh), camera, options, out);
    return f;
}

}  // namespace bvhforge
