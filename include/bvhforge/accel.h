// bvhforge: the acceleration structure. One class for both devices: build a BVH over the caller's
// triangles (any strided array in host or CUDA memory), refit or rebuild it when they move, and
// answer closest-hit, any-hit, overlap and frame queries over batches, writing structure-of-arrays
// results into the caller's arrays.
//
// On a CUDA device every call enqueues its work on the Accel's stream (Device::stream, or
// set_stream) and returns without waiting, except where a method says it synchronises: a build or
// refit waits for its input check (a few bytes copied back after the first kernel, so bad input
// raises before the tree is touched); results that live on the host (stats, trees, overlap pairs,
// frames and hits written to host arrays) wait for their work. Arrays on the host given to a GPU
// Accel are copied over and back. Queries never wait for a build: while an H-PLOC tree's height
// (which sizes the traversal stack) is still on its way to the host, they traverse with the
// deepest stack variant instead.
//
// An Accel is not thread-safe: one thread at a time may call it. Errors are bvhforge::Error (bad
// input, named by argument and element) or OutOfMemory. After bad input the Accel keeps its
// previous geometry and tree; after running out of memory in a build it holds either its previous
// geometry and tree (memory ran out taking the new geometry in) or the new geometry and no tree
// (built() is false); after running out in a query its tree is unchanged; it stays usable.
// Geometry with a coordinate beyond +-kMaxCoordinate builds, and answers overlap queries, but ray
// queries (closest_hit, any_hit, render) refuse it with an Error naming the vertex.
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "bvhforge/bvh.h"
#include "bvhforge/camera.h"
#include "bvhforge/device.h"
#include "bvhforge/mesh.h"
#include "bvhforge/overlap.h"
#include "bvhforge/render.h"
#include "bvhforge/types.h"
#include "bvhforge/view.h"

namespace bvhforge {

/// Triangles over vertices: vertices (V, 3) of float32 or float64; indices (T, 3) of int32, int64
/// or uint32, or absent for a triangle soup whose triangle i is vertex rows 3i, 3i + 1, 3i + 2.
/// Triangle i is the id every result reports.
struct GeometryView {
    ArrayView vertices;
    std::optional<ArrayView> indices;
};

/// A view of an owned mesh.
GeometryView geometry_view(const Mesh& mesh);

/// A batch of N rays, each the segment origin + t * direction for t in [tmin, tmax]: origins and
/// directions (N, 3) of float32 or float64; tmin and tmax (N) arrays of float32 or float64, or
/// absent for the scalar values beside them. Directions need not be unit length (t is then in
/// units of the direction's length). A ray with a NaN component, a zero direction, or an origin
/// beyond +-kMaxCoordinate (bvhforge/types.h), hits nothing.
struct RayBatch {
    ArrayView origins, directions;
    std::optional<ArrayView> tmin, tmax;
    float tmin_value = 0.0f;
    float tmax_value = std::numeric_limits<float>::infinity();
};

/// Views of an array of Ray structs.
RayBatch ray_batch(std::span<const Ray> rays, MemoryKind memory = MemoryKind::host, int device_id = 0);

/// Where closest-hit results go, one element per ray, each field optional: t (float32 or
/// float64), prim (int32, int64 or uint32: the triangle id), u and v (float32 or float64: the
/// barycentric weights of the triangle's second and third vertex). A miss writes t = +inf, prim =
/// -1 (0xFFFFFFFF as uint32), u = v = 0.
struct HitOutputs {
    std::optional<MutableArrayView> t, prim, u, v;
};

/// Views of an array of Hit structs (a miss: t = +inf, prim = kNoHit).
HitOutputs hit_outputs(std::span<Hit> hits, MemoryKind memory = MemoryKind::host, int device_id = 0);

/// How a ray query runs.
struct QueryOptions {
    TriangleTest test = TriangleTest::watertight;
    bool brute_force = false;  ///< every ray against every triangle, no tree: the oracle (slow)
};

/// Where all-hit answers go: `count` (N) of int32, int64 or uint32, the number of triangles each
/// ray crosses in [tmin, tmax] (int32 saturates at 2^31 - 1); t and prim (N, K), both or
/// neither, the first K of those hits by t (equal t by triangle id), with u and v (N, K) optional;
/// the columns past a ray's count hold misses (t = +inf, prim = -1, u = v = 0). Without t and
/// prim (K = 0) the call counts hits only. A ray through an edge or vertex shared by several
/// triangles hits each of them (the watertight test leaks through none).
struct AllHitsOutputs {
    MutableArrayView count;
    std::optional<MutableArrayView> t, prim, u, v;
};

/// Where closest-point answers go, one element per query point, each field optional: distance
/// (float32 or float64), prim (int32, int64 or uint32: the triangle id), u and v (float32 or
/// float64: the barycentric weights of the triangle's second and third vertex at the closest
/// point), point (N, 3) of float32 or float64. A point with no triangle within max_distance (or
/// a NaN, infinite or out-of-range point) gets distance = +inf, prim = -1, u = v = 0, point = NaN.
/// With a sign (PointQueryOptions::sign), `inside` (N) of uint8 may take the inside test (1:
/// inside), and distance is negative inside (-inf where no triangle is within max_distance).
struct PointOutputs {
    std::optional<MutableArrayView> distance, prim, u, v, point, inside;
};

/// How closest-point queries tell inside from outside.
enum class DistanceSign {
    none,        ///< unsigned distances, no inside test
    ray_parity,  ///< inside when at least 3 of 5 rays from the point, in fixed generic directions,
                 ///< cross the surface an odd number of times (watertight triangle test): exact for
                 ///< closed meshes, and the vote outweighs a ray through a small hole or along an
                 ///< edge; for open surfaces (a plane, a mesh with large holes) it means little
    pseudo_normal,  ///< inside when the point lies behind the angle-weighted pseudo-normal of the
                    ///< closest feature (face, edge or vertex; Baerentzen and Aanaes 2005): exact and
                    ///< far cheaper than ray_parity (no rays) for closed, consistently oriented
                    ///< meshes, vertices welded by position; wrong near holes, flipped faces and
                    ///< non-manifold edges, where ray_parity is the robust choice. The normals
                    ///< (84 bytes a triangle) are made on the host at the first such query and
                    ///< kept until the geometry changes. A point with no triangle within
                    ///< max_distance has no closest feature: the ray_parity vote decides there
};

/// How a closest-point query runs.
struct PointQueryOptions {
    float max_distance = std::numeric_limits<float>::infinity();  ///< triangles farther are not taken (>= 0)
    bool brute_force = false;  ///< every point against every triangle, no tree: the oracle (slow)
    DistanceSign sign = DistanceSign::none;
};

/// One closest-point answer of the convenience call (prim == kNoHit: none within max_distance).
struct PointHit {
    Vec3 point;
    float distance = 0, u = 0, v = 0;  ///< distance signed with PointQueryOptions::sign
    uint32_t prim = kNoHit;
    uint8_t inside = 0;                ///< with a sign: 1 inside
};

/// The frame's outputs, each optional: face_ids (int32, H x W, -1 for background), t (float32,
/// the primary hit's distance, +inf for background), ao (float32, 1 for background; with
/// RenderOptions::denoise the filtered AO), normals (float32, H x W x 3: the geometric normal
/// facing the camera, as AO uses it; 0 for background), ao_noisy (float32; with denoise only: the
/// AO before the filter); dense row-major arrays with pixel (i, j) at j * W + i, row 0 at the top.
struct FrameOutputs {
    std::optional<MutableArrayView> face_ids, t, ao, normals, ao_noisy;
};

/// What a refit reports. The SAH cost (bvh.h) after the refit against the cost the tree had when
/// it was built tells when a rebuild would pay off: traversal time grows with it.
struct RefitReport {
    double sah_cost = std::numeric_limits<double>::quiet_NaN();
    double sah_cost_at_build = std::numeric_limits<double>::quiet_NaN();
    /// sah_cost / sah_cost_at_build (1 right after a build; NaN when not computed).
    double degradation() const { return sah_cost / sah_cost_at_build; }
};

struct RefitOptions {
    /// Compute the SAH costs (one reduction over the nodes; on the GPU the refit then waits for
    /// it). Without it the refit returns NaNs and does not synchronise.
    bool report_sah = true;
};

/// Figures of the wide tree (BVH4 or BVH8) the BVH2 converts to (H-PLOC paper, "BVH conversion").
struct WideReport {
    uint32_t width = 0;
    double sah_cost = 0;  ///< one C_i per wide node visited (Ylitie et al. 2017)
    uint64_t nodes = 0, leaves = 0;
    double mean_children = 0;
    uint32_t max_depth = 0;
    uint64_t bytes = 0;
    std::vector<Phase> phases;  ///< the conversion's time on the Accel's device
};

class Accel {
public:
    /// An empty structure on `device`. Throws Error for a CUDA device this build or machine lacks.
    explicit Accel(const Device& device = Device::cpu());
    ~Accel();
    Accel(Accel&&) noexcept;
    Accel& operator=(Accel&&) noexcept;
    Accel(const Accel&) = delete;
    Accel& operator=(const Accel&) = delete;

    const Device& device() const;
    /// CUDA: the stream later calls enqueue their work on (nullptr: the Accel's own stream). The
    /// caller orders its own work on that stream; the Accel never waits for other streams. CPU: ignored.
    void set_stream(void* cuda_stream);
    void* stream() const;

    // ---- building ---------------------------------------------------------------------------

    /// Takes the geometry (copied into the Accel's own buffers, converted to float32 and uint32,
    /// checked: at least one triangle, at most kMaxTriangles, every index in range, every vertex
    /// finite and within +-kMaxCoordinate) and builds a tree over it, reusing the memory of earlier builds where it suffices.
    /// Throws Error naming the argument and the first bad element.
    void build(const GeometryView& geometry, const BuildOptions& options = {});
    void build(const Mesh& mesh, const BuildOptions& options = {});
    /// Builds over boxes (N, 6) of float32 or float64 (lo.x, lo.y, lo.z, hi.x, hi.y, hi.z), e.g.
    /// for the broad phase of collision detection: primitive i is box i (as the degenerate
    /// triangle lo, hi, centre, whose bounds are the box exactly). Rejects empty or non-finite boxes.
    void build_boxes(const ArrayView& boxes, const BuildOptions& options = {});
    /// Builds again over the current geometry (with the vertices of the last refit), in place.
    void rebuild(const BuildOptions& options);
    void rebuild();  ///< with the options of the last build
    /// New vertex positions (same count, same triangles), then a full rebuild in place.
    void rebuild(const ArrayView& vertices);
    void rebuild(const ArrayView& vertices, const BuildOptions& options);

    /// New vertex positions (V, 3), same triangles: the boxes are refitted bottom-up and the
    /// topology kept (any builder's tree, collapsed or not). Much cheaper than a build; the tree's
    /// quality degrades as the geometry moves away from what it was built over (see RefitReport).
    RefitReport refit(const ArrayView& vertices, const RefitOptions& options = {});

    /// Uses a tree built by another Accel over the same geometry (e.g. the CPU's SAH reference).
    void use_tree_of(const Accel& other);
    /// A copy of this structure (geometry and tree) on another device.
    Accel to(const Device& device) const;

    bool built() const;
    uint32_t num_triangles() const;
    uint32_t num_vertices() const;
    const BuildOptions& build_options() const;
    /// The layout ray queries traverse (BuildOptions::layout resolved for this device and tree).
    TraceLayout trace_layout() const;
    /// Per-phase times of the last build, refit or collapse. GPU: waits for that work.
    std::vector<Phase> last_phases();

    // ---- queries ----------------------------------------------------------------------------

    /// Closest hit of each ray; equal t resolves to the lower triangle id, so results do not
    /// depend on the tree or device.
    void closest_hit(const RayBatch& rays, const HitOutputs& out, const QueryOptions& options = {});
    /// Convenience: host rays in, host hits out.
    std::vector<Hit> closest_hit(std::span<const Ray> rays, const QueryOptions& options = {});
    /// Whether each ray hits anything in [tmin, tmax]: `occluded` (N) of uint8 (0 or 1). `ignore`
    /// (N) of int32, int64 or uint32, if given, names a triangle id per ray that does not count
    /// (-1: none), e.g. the surface a shadow ray leaves.
    void any_hit(const RayBatch& rays, const MutableArrayView& occluded, const QueryOptions& options = {},
                 const std::optional<ArrayView>& ignore = std::nullopt);
    std::vector<uint8_t> any_hit(std::span<const Ray> rays, const QueryOptions& options = {});
    /// Every hit of each ray (AllHitsOutputs): counted, and the first K kept in order. Returns how
    /// many rays had more than K hits (their counts say how many; none is dropped unreported).
    /// Synchronises.
    uint64_t all_hits(const RayBatch& rays, const AllHitsOutputs& out, const QueryOptions& options = {});

    /// The nearest point of the mesh to each query point (N, 3) of float32 or float64, by exact
    /// point-triangle distance (Ericson 2005, 5.1.5); equal distances resolve to the lower triangle
    /// id, so answers do not depend on the tree or device.
    void closest_point(const ArrayView& points, const PointOutputs& out, const PointQueryOptions& options = {});
    /// Convenience: host points in, host answers out.
    std::vector<PointHit> closest_point(std::span<const Vec3> points, const PointQueryOptions& options = {});

    /// The course's frame (docs/conventions.md): a primary closest-hit ray per pixel centre, then
    /// options.ao_samples ambient-occlusion rays per hit pixel.
    void render(const Camera& camera, const RenderOptions& options, const FrameOutputs& out);
    Frame render(const Camera& camera, const RenderOptions& options = {});
    /// Nodes fetched and triangles tested per ray for this camera's frame through the traced
    /// layout, counted on the host over every `stride`-th pixel in each direction (a copy of the
    /// tree is made there; a benchmark figure).
    TraversalStats traversal_stats(const Camera& camera, const RenderOptions& options = {}, uint32_t stride = 4);

    /// Every pair of primitives whose boxes overlap (bvhforge/overlap.h); synchronises.
    OverlapResult self_overlaps(const OverlapOptions& options = {});
    /// For each query box (N, 6) of float32 or float64, the primitives it overlaps; synchronises.
    OverlapResult query_overlaps(const ArrayView& boxes, const OverlapOptions& options = {});

    // ---- the tree and its figures -------------------------------------------------------------

    /// SAH cost of the current tree (one reduction; synchronises).
    double sah_cost();
    /// Quality and size; synchronises (a GPU copies the tree back first).
    BvhStats stats();
    /// Throws Error describing the first structural violation (every triangle once, boxes nested
    /// and containing their triangles) of the BVH2 and of the wide8 or simd8 layout traced;
    /// synchronises.
    void validate();
    /// The tree's topology on the host; synchronises.
    BvhTree download_tree();
    /// The course's layout of the tree (one triangle per leaf); synchronises.
    CourseBvh course_layout();
    /// SAH-driven leaf collapsing in place (leaves of up to max_leaf_size triangles, 1..64; PLOC's
    /// adaptive leaf size): the tree becomes the same on either device. Returns its time.
    std::vector<Phase> collapse_leaves(uint32_t max_leaf_size);
    /// Converts the tree to a BVH4 or BVH8 (width 4 or 8) on the Accel's device and reports it; the
    /// BVH2 stays the tree queries use. Synchronises.
    WideReport convert_to_wide(uint32_t width);

    // ---- the device ---------------------------------------------------------------------------

    /// Waits for all work enqueued by this Accel. Throws Error if a traversal reported a problem.
    void synchronize();
    /// Milliseconds `work` takes on this Accel's device: CUDA events around it on the stream (after
    /// it has been enqueued, waits for it), the wall clock on the CPU.
    double time_ms(const std::function<void()>& work);
    /// Bytes of memory the Accel holds (device memory on a GPU).
    size_t memory_bytes() const;
    /// Of those, the bytes ray queries read: the traced layout's nodes and triangles, as allocated
    /// (what an OptiX compacted acceleration structure holds).
    size_t trace_bytes() const;

    class Backend;  ///< the device's implementation (src/accel/backend.h)
    /// The implementation (an incomplete type outside the library; the library's tests use it).
    Backend& backend() { return *backend_; }

private:
    Device device_;
    std::unique_ptr<Backend> backend_;
};

/// Names of the triangle tests as the CLI spells them ("watertight", "moller-trumbore"); parse
/// throws Error otherwise.
const char* triangle_test_name(TriangleTest test);
TriangleTest parse_triangle_test(const std::string& name);

}  // namespace bvhforge
