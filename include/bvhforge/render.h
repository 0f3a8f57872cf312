// bvhforge: the course's two images, the face-index framebuffer and ambient occlusion, as a query.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bvhforge/camera.h"
#include "bvhforge/mesh.h"
#include "bvhforge/types.h"

namespace bvhforge {

/// How a GPU schedules a frame's rays: a benchmark knob (issue 12, item 3). Every schedule gives
/// the same frame bit for bit; the CPU ignores it.
enum class FrameSchedule {
    fused,        ///< one thread per pixel traces its primary ray, then its AO rays
    persistent,   ///< fused, with resident warps taking 8x4-pixel tiles from a counter until none
                  ///< are left (Aila and Laine 2009, "persistent threads")
    separate_ao,  ///< primary rays first; then one thread per AO ray of the hit pixels only
                  ///< (compacted, a pixel's 8 rays in neighbouring lanes)
    sorted_ao,    ///< separate_ao with the hit pixels sorted (CUB radix sort, timed with the
                  ///< frame) by a key of their hit point's Morton code and normal's octant
};
/// "fused", "persistent", "separate-ao", "sorted-ao".
const char* frame_schedule_name(FrameSchedule schedule);
FrameSchedule parse_frame_schedule(const std::string& name);  ///< throws Error for an unknown name

struct RenderOptions {
    TriangleTest test = TriangleTest::watertight;
    uint32_t ao_samples = 8;   ///< AO rays per hit pixel (the course uses 8; 0: primary rays only)
    bool brute_force = false;  ///< every ray against every triangle, no tree: the oracle (slow)
    /// GPU: pixels per thread block (a benchmark knob; tile_width * tile_height <= 1024).
    uint32_t tile_width = 16, tile_height = 8;
    FrameSchedule schedule = FrameSchedule::fused;  ///< GPU only (a benchmark knob, above)
};

/// The work of a frame's rays through the traced layout, counted per ray on the host over a
/// subsample of the pixels (the same rays on every device): node fetches and triangle tests.
struct TraversalStats {
    uint64_t primary_rays = 0, ao_rays = 0;
    double nodes_per_primary = 0, triangles_per_primary = 0;
    double nodes_per_ao = 0, triangles_per_ao = 0;
    uint32_t node_bytes = 0, triangle_bytes = 0;  ///< bytes one node or triangle fetch reads
};

/// One frame on the host: pixel (i, j) at j * width + i, row 0 at the top. face_ids = -1, t = +inf
/// and ao = 1 for background pixels; ao is empty for a primary-only frame (ao_samples = 0).
struct Frame {
    uint32_t width = 0, height = 0;
    std::vector<int32_t> face_ids;
    std::vector<float> t;  ///< distance of the primary ray's closest hit
    std::vector<float> ao;
};

/// A frame of the camera's size to render into (ao empty unless with_ao). Throws Error as
/// check_camera does.
Frame make_frame(const Camera& camera, bool with_ao);

/// The camera's primary rays (pixel (i, j) at j * width + i), t in [1e-6, FLT_MAX], exactly the
/// rays the frame traces.
std::vector<Ray> primary_rays(const Camera& camera);

/// The AO rays the frame traces from its primary hits, exactly (docs/conventions.md, "Ambient
/// occlusion"): for each pixel of `frame` with a hit (face_ids and t of a frame of this camera over
/// `mesh`), in pixel order, its `samples` rays in sample order, t in [1e-4, FLT_MAX]. `pixel[k]` is
/// the pixel of ray k when given. For peers and tools that trace the course's rays themselves.
/// Throws Error for a frame of another size, a face id outside the mesh or a vertex index past it.
std::vector<Ray> ao_rays(const Camera& camera, const Frame& frame, const Mesh& mesh, uint32_t samples,
                         std::vector<uint32_t>* pixel = nullptr);

/// Throws Error for a camera that cannot give a true frame: a viewport that is empty or larger than
/// 2^32 pixels, focal lengths that are not finite and positive, a principal point that is not
/// finite, a centre beyond +-kMaxCoordinate, or a rotation that is not one (rows of unit length
/// and pairwise orthogonal within 1e-3, determinant +1).
void check_camera(const Camera& camera);

}  // namespace bvhforge
