// The CPU backend's frames: one OpenMP loop over pixels around core::render_pixel.
#pragma once

#include <cstdint>
#include <vector>

#include "bvhforge/render.h"
#include "bvhforge/mesh.h"
#include "core/tree.h"

namespace bvhforge {

/// Where a frame goes on the host: dense W x H arrays, each optional (nullptr: not written). With
/// denoise, ao gets the filtered AO and ao_noisy the AO before it.
struct FramePointers {
    int32_t* face_ids = nullptr;
    float* t = nullptr;
    float* ao = nullptr;
    Vec3* normals = nullptr;
    float* ao_noisy = nullptr;
};

/// The denoiser over host arrays of a camera's frame (core/denoise.h); options checked.
void denoise_ao_cpu(const Camera& camera, const int32_t* face_ids, const float* t, const Vec3* normals, const float* ao,
                    uint32_t samples, const DenoiseOptions& options, float* out);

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
