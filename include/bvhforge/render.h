// bvhforge: the course's two images: the face-index framebuffer and ambient occlusion.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bvhforge/bvh.h"
#include "bvhforge/camera.h"
#include "bvhforge/types.h"

namespace bvhforge {

struct RenderOptions {
    TriangleTest test = TriangleTest::watertight;
    uint32_t ao_samples = 8;  ///< AO rays per hit pixel (the course uses 8)
};

/// One frame: pixel (i, j) at j * width + i, row 0 at the top. face_ids = -1, t = +inf and
/// ao = 1 for background pixels.
struct Frame {
    uint32_t width = 0, height = 0;
    std::vector<int32_t> face_ids;
    std::vector<float> t;   ///< distance of the primary ray's closest hit
    std::vector<float> ao;
};

/// Renders a frame on the CPU through the BVH: primary closest hit, then AO any-hit rays exactly
/// as ../shared/docs/course-task.md specifies.
Frame render_cpu(const Bvh& bvh, const Camera& camera, const RenderOptions& options = {});

/// The same frame with brute-force queries (the oracle).
Frame render_brute_force_cpu(const Mesh& mesh, const Camera& camera,
                             const RenderOptions& options = {});

/// Primary rays only (closest hit), for the primary-ray metric; fills face_ids, leaves ao empty.
Frame render_primary_cpu(const Bvh& bvh, const Camera& camera, const RenderOptions& options = {});

/// The camera's primary rays (pixel (i, j) at j * width + i), t in [1e-6, FLT_MAX], exactly the
/// rays the renderers trace.
std::vector<Ray> primary_rays(const Camera& camera);

/// Writes face_ids.png (a random colour per id, fixed seed; background one fixed colour).
void write_face_id_png(const Frame& frame, const std::string& path);
/// Writes ao.png (greyscale, 0 = fully occluded).
void write_ao_png(const Frame& frame, const std::string& path);
/// Writes face_ids.npy (int32, shape (H, W)) and ao.npy (float32, shape (H, W)).
void write_face_id_npy(const Frame& frame, const std::string& path);
void write_ao_npy(const Frame& frame, const std::string& path);

/// The colour face id `id` gets in face_ids.png (RGB), exposed for tests and other tools.
void face_id_colour(int32_t id, uint8_t rgb[3]);

}  // namespace bvhforge
