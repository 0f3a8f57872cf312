// bvhforge: the course's two images, the face-index framebuffer and ambient occlusion, as a query.
#pragma once

#include <cstdint>
#include <limits>
#include <span>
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

/// The most AO samples one frame traces per pixel (more accumulate over frames: AoAccumulation).
inline constexpr uint32_t kMaxAoSamples = 65536;

/// The edge-aware AO filter (issue 17, src/core/denoise.h): the spatial filter of SVGF (Schied et
/// al. 2017, section 4.4), an a-trous wavelet (Dammertz et al. 2010) whose taps are weighted by the
/// pixels' surfaces (face id, geometric normal, distance from the centre's plane) and by their AO
/// difference over its standard deviation, the variance of a pixel's estimate following from its
/// sample count. Both devices give the same image bit for bit.
struct DenoiseOptions {
    bool enabled = false;
    uint32_t levels = 5;          ///< a-trous levels, 1..10: taps 1, 2, ..., 2^(levels - 1) pixels apart
    float sigma_ao = 4.0f;        ///< AO differences, in standard deviations of the centre's estimate
    /// Normal weight max(0, n_p . n_q)^normal_power (a power of two, 1..1024). SVGF's 128 keeps
    /// too few taps on curved scans: 16 halves the dragon's error (docs/performance.md, issue 17).
    uint32_t normal_power = 16;
    float sigma_plane = 1.0f;     ///< distance from the centre's plane, in pixel footprints per pixel of offset
};

struct RenderOptions {
    TriangleTest test = TriangleTest::watertight;
    /// AO rays per hit pixel, 0..kMaxAoSamples (the course uses 8; 0: primary rays only). Samples
    /// come in passes of 8 from decorrelated seeds; a frame's first 8 are exactly the course's.
    uint32_t ao_samples = 8;
    /// The index of the frame's first AO sample: frames with consecutive ranges (0, 8, 16, ...)
    /// trace independent samples and accumulate (AoAccumulation) to the frame of all of them.
    uint32_t ao_first_sample = 0;
    /// AO rays end at this distance (positive; infinity, the default, is the course's unbounded
    /// rays, t_max = FLT_MAX).
    float ao_radius = std::numeric_limits<float>::infinity();
    DenoiseOptions denoise;    ///< off by default; on, the frame's ao is the filtered AO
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
    std::vector<float> ao_noisy;  ///< with RenderOptions::denoise: the AO before the filter
};

/// Progressive AO (issue 17): frames of one camera rendered with consecutive sample ranges
/// (RenderOptions::ao_first_sample = samples() before each), merged into the running mean and
/// variance per pixel. Their mean is the AO of one frame of all their samples, bit for bit.
class AoAccumulation {
public:
    /// Adds `frame`, rendered with `samples` AO samples per hit pixel from sample samples(). Throws
    /// Error for a frame of another size or other hit pixels than the first's, or a total past
    /// 2^32 - 1 samples.
    void add(const Frame& frame, uint32_t samples);
    uint32_t samples() const { return samples_; }
    uint32_t width() const { return width_; }
    uint32_t height() const { return height_; }
    /// The AO per pixel: the visible fraction of all samples so far (1 for the background).
    std::vector<float> mean() const;
    /// The variance of each pixel's mean: m (1 - m) / (n - 1) of its n binary samples (the
    /// unbiased estimate over n), 0 for the background and below 2 samples. Its square root is the
    /// pixel's standard error.
    std::vector<float> variance() const;

private:
    uint32_t width_ = 0, height_ = 0, samples_ = 0;
    std::vector<int32_t> face_ids_;
    std::vector<uint32_t> occluded_;  ///< per pixel, the occluded samples so far
};

/// The denoiser (DenoiseOptions, whose `enabled` it ignores) on host arrays of one camera's frame:
/// face ids, t and normals (the frame's outputs) and AO from `samples` samples per hit pixel, such
/// as an AoAccumulation's mean. The image a frame's own denoise gives on either device. Throws
/// Error for arrays of another size or options out of range.
std::vector<float> denoise_ao(const Camera& camera, std::span<const int32_t> face_ids, std::span<const float> t,
                              std::span<const Vec3> normals, std::span<const float> ao, uint32_t samples,
                              const DenoiseOptions& options = {});

/// Throws Error for denoise options out of range (the front's check; `enabled` is not looked at).
void check_denoise_options(const DenoiseOptions& options);

/// A frame of the camera's size to render into (ao empty unless with_ao). Throws Error as
/// check_camera does.
Frame make_frame(const Camera& camera, bool with_ao);

/// The camera's primary rays (pixel (i, j) at j * width + i), t in [1e-6, FLT_MAX], exactly the
/// rays the frame traces.
std::vector<Ray> primary_rays(const Camera& camera);

/// The AO rays the frame traces from its primary hits, exactly (docs/conventions.md, "Ambient
/// occlusion"): for each pixel of `frame` with a hit (face_ids and t of a frame of this camera over
/// `mesh`), in pixel order, its `samples` rays from sample `first_sample` in sample order, t in
/// [1e-4, min(radius, FLT_MAX)]. `pixel[k]` is the pixel of ray k when given. For peers and tools
/// that trace the course's rays themselves. Throws Error for a frame of another size, a face id
/// outside the mesh or a vertex index past it.
std::vector<Ray> ao_rays(const Camera& camera, const Frame& frame, const Mesh& mesh, uint32_t samples,
                         std::vector<uint32_t>* pixel = nullptr, uint32_t first_sample = 0,
                         float radius = std::numeric_limits<float>::infinity());

/// Throws Error for a camera that cannot give a true frame: a viewport that is empty or larger than
/// 2^32 pixels, focal lengths that are not finite and positive, a principal point that is not
/// finite, a centre beyond +-kMaxCoordinate, or a rotation that is not one (rows of unit length
/// and pairwise orthogonal within 1e-3, determinant +1).
void check_camera(const Camera& camera);

}  // namespace bvhforge
