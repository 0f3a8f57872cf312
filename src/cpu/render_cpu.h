// The CPU backend's frames: one OpenMP loop over pixels around core::render_pixel.
#pragma once

#include <cstdint>
#include <vector>

#include "bvhforge/render.h"
#include "bvhforge/mesh.h"
#include "core/tree.h"

namespace bvhforge {

/// Where a frame goes on the host: dense W x H arrays, each optional (nullptr: not written).
struct FramePointers {
    int32_t* face_ids = nullptr;
    float* t = nullptr;
    float* ao = nullptr;
};

/// Renders through the tree: primary closest hit, then AO any-hit rays exactly as
/// docs/conventions.md specifies.
void render_cpu(const Bvh& bvh, const Camera& camera, const RenderOptions& options, const FramePointers& out);
/// The same with brute-force queries over triangles packed in id order (the oracle).
void render_brute_force_cpu(const std::vector<PackedTriangle>& id_order, const Camera& camera,
                            const RenderOptions& options, const FramePointers& out);

/// Counts the traversal work of the frame's pixels (i, j) with i and j multiples of `stride`,
/// through the tree's traced layout (wide8 where the tree has it).
TraversalStats traversal_stats_cpu(const Bvh& bvh, const Camera& camera, const RenderOptions& options, uint32_t stride);

/// Host frames (tests of the CPU layer).
Frame render_cpu(const Bvh& bvh, const Camera& camera, const RenderOptions& options = {});
Frame render_primary_cpu(const Bvh& bvh, const Camera& camera, const RenderOptions& options = {});
Frame render_brute_force_cpu(const Mesh& mesh, const Camera& camera, const RenderOptions& options = {});

}  // namespace bvhforge
