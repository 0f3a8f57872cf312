// What each device implements behind bvhforge::Accel. The front (src/accel/accel.cpp) checks
// every argument's shape, type and memory once for both devices; a backend gets views already
// known to be well formed and on a memory it can read (a GPU backend stages host arrays itself).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "bvhforge/accel.h"
#include "core/all_hits.h"
#include "core/closest_point.h"
#include "core/instance.h"
#include "core/ray_batch.h"
#include "core/tree.h"

namespace bvhforge {

/// What an InstanceAccel hands the top level's backend for two-level queries (core/instance.h):
/// the instances' records (host) and the meshes' bottom levels (pointers on the device).
struct InstanceTables {
    std::vector<core::InstanceRecord> records;
    std::vector<core::BottomLevel> meshes;        ///< the meshes' BVH2s
    std::vector<core::BottomLevel> id_order;      ///< the meshes' triangles in id order (brute force; empty until asked)
    std::vector<uint32_t> triangle_counts;        ///< per mesh
    uint32_t depth_bound = 0;                     ///< the deepest tree, the top level's included
    uint64_t generation = 0;                      ///< changes with every change of the above (device caches)
};

class Accel::Backend {
public:
    virtual ~Backend() = default;

    virtual void set_stream(void* stream) = 0;
    virtual void* stream() const = 0;

    /// "" or why ray queries refuse the geometry: the first vertex (or box) beyond
    /// +-kMaxCoordinate, as a message. The ingests below set it (core/ingest.h's note); set_mesh
    /// takes checked geometry, and Accel::to copies the note with it.
    std::string trace_range_note;

    // Geometry: converted and checked as a whole, and committed only when all of it is good (the
    // previous geometry and tree stay otherwise). Throws Error naming the first bad element.
    virtual void set_geometry(const GeometryView& geometry) = 0;
    virtual void set_boxes(const ArrayView& boxes) = 0;
    /// New positions for the current vertices (same count).
    virtual void set_vertices(const ArrayView& vertices) = 0;
    /// Geometry already checked (another Accel's), as owned host arrays.
    virtual void set_mesh(const Mesh& mesh) = 0;
    virtual Mesh download_geometry() = 0;
    virtual uint32_t num_triangles() const = 0;
    virtual uint32_t num_vertices() const = 0;

    // The tree.
    virtual void build(const BuildOptions& options) = 0;
    /// Refits the boxes of the current tree to the current vertices (recording the build's SAH
    /// cost first, at the first refit after a build).
    virtual void refit() = 0;
    virtual bool built() const = 0;
    virtual const BuildOptions& options() const = 0;
    /// What ray queries traverse now: wide8 where the tree has its compressed wide form.
    virtual TraceLayout traced_layout() const = 0;
    virtual std::vector<Phase> phases() = 0;
    virtual void upload(const Bvh& tree) = 0;
    virtual Bvh download() = 0;
    /// bvh_stats of download(), computed where the tree lives, so that a report of a big tree
    /// costs no copy of it (issue 14, item 5).
    virtual BvhStats stats() = 0;
    /// The SAH cost of the tree as it is now (one reduction; synchronises).
    virtual double sah_cost() = 0;
    /// The SAH cost the tree had when it was built (the first refit after a build records it).
    virtual double sah_cost_at_build() = 0;
    virtual std::vector<Phase> collapse_leaves(uint32_t max_leaf_size) = 0;
    virtual WideReport convert_to_wide(uint32_t width) = 0;
    /// The last converted wide tree (tests compare the devices'); throws Error before any.
    virtual WideBvh download_wide() = 0;

    // Queries over well-formed views (RayBatch and HitOutputs checked by the front).
    virtual void closest_hit(const RayBatch& rays, const HitOutputs& out, const QueryOptions& options) = 0;
    /// Views checked by the front (Accel::all_hits); returns the rays with more hits than kept.
    virtual uint64_t all_hits(const RayBatch& rays, const AllHitsOutputs& out, const QueryOptions& options) = 0;
    /// Views checked by the front (Accel::closest_point), max_distance >= 0.
    virtual void closest_point(const ArrayView& points, const PointOutputs& out, const PointQueryOptions& options) = 0;
    virtual void any_hit(const RayBatch& rays, const MutableArrayView& occluded, const QueryOptions& options,
                         const std::optional<ArrayView>& ignore) = 0;
    virtual void render(const Camera& camera, const RenderOptions& options, const FrameOutputs& out) = 0;
    virtual OverlapResult self_overlaps(const OverlapOptions& options) = 0;
    virtual OverlapResult query_overlaps(const std::vector<Aabb>& boxes, const OverlapOptions& options) = 0;

    // Instances (InstanceAccel). As a mesh: its tree as a bottom level on this device (the BVH2's
    // trace nodes, made for a wide8 tree), or its triangles in id order; its depth bound; its
    // root box. As the top level (built over the instances' boxes): the two-level queries.
    virtual core::BottomLevel bottom_level(bool id_order, uint32_t* depth_bound) = 0;
    virtual Aabb root_bounds() = 0;
    virtual void instance_closest_hit(const InstanceTables& tables, const RayBatch& rays, const HitOutputs& out,
                                      const std::optional<MutableArrayView>& instance, const QueryOptions& options) = 0;
    virtual void instance_any_hit(const InstanceTables& tables, const RayBatch& rays, const MutableArrayView& occluded,
                                  const QueryOptions& options) = 0;
    virtual void instance_closest_point(const InstanceTables& tables, const ArrayView& points, const PointOutputs& out,
                                        const std::optional<MutableArrayView>& instance, const PointQueryOptions& options) = 0;

    // The device.
    virtual void synchronize() = 0;
    virtual double time_ms(const std::function<void()>& work) = 0;
    virtual size_t memory_bytes() const = 0;
    virtual size_t trace_bytes() const = 0;
    /// Copies `view` (in this backend's memory) to dense host rows of the same element type.
    virtual std::vector<unsigned char> copy_to_host(const ArrayView& view) = 0;
};

namespace cuda {
// What the CUDA backend reports about the machine (src/cuda/cuda_backend.cu; builds without nvcc
// link src/cuda_stub/, where no device is ever available).
/// True when this build has the CUDA backend and a usable GPU is present; otherwise false with
/// the reason in *why.
bool available(std::string* why = nullptr);
/// Usable CUDA devices (0 without the backend).
int device_count();
/// "NVIDIA H100 80GB HBM3 (132 SMs, 79.1 GiB, 50 MB L2, driver API 13.0, runtime 13.0)".
std::string device_description(int device);

// ---- for tests only (tests/cuda): hooks into the CUDA backend, not part of the library's API ----
/// Device memory the CUDA backend holds now, over every Accel of the process: bytes and buffers,
/// and the CUDA handles beside them (streams, events, pinned host words).
struct AllocationCounts {
    size_t bytes = 0;
    size_t buffers = 0;
    size_t handles = 0;
};
AllocationCounts allocation_counts();
/// Caps the device memory the CUDA backend may hold (over every Accel of the process): an
/// allocation that would go over it throws OutOfMemory as a full GPU does. SIZE_MAX lifts the cap
/// (the default, unless BVHF_CUDA_ALLOC_CAP=<bytes>[K|M|G] is set). Returns the previous cap.
size_t set_allocation_cap_for_testing(size_t bytes);
/// Makes the allocation after `successes` more successful ones throw OutOfMemory (once), as a
/// full GPU would: a sweep over `successes` fails every allocation point of a call in turn.
/// SIZE_MAX disarms it.
void fail_allocation_for_testing(size_t successes);
/// Free memory of CUDA device `device` (cudaMemGetInfo), in bytes; 0 without the backend.
size_t device_free_memory_for_testing(int device);
/// Launches a kernel that faults (a store to an unmapped address) on the backend's stream, named
/// "fault_for_testing", and returns without waiting: the fault surfaces at a later call. Poisons
/// the process's CUDA context: only for a test process of its own (a death test).
void launch_faulting_kernel_for_testing(Accel::Backend& backend);
/// Points both children of the root of the backend's tree far outside it, so the next traversal
/// faults (an illegal address) inside the query's kernel. The same warning applies.
void corrupt_tree_for_testing(Accel::Backend& backend);
}  // namespace cuda

namespace detail {

std::unique_ptr<Accel::Backend> make_cpu_backend();
/// Throws Error where this build has no CUDA backend or the device is absent.
std::unique_ptr<Accel::Backend> make_cuda_backend(const Device& device);

/// The POD forms of views the per-element code reads (core/strided.h).
core::Strided strided(const ArrayView& view);
core::Strided strided(const std::optional<ArrayView>& view);
core::StridedOut strided(const MutableArrayView& view);
core::StridedOut strided(const std::optional<MutableArrayView>& view);
core::RaySource ray_source(const RayBatch& rays);
core::HitSink hit_sink(const HitOutputs& out);
core::PointSink point_sink(const PointOutputs& out);
/// The device code's name of a query's sign.
core::SignRule sign_rule(DistanceSign sign);
core::AllHitsSink all_hits_sink(const AllHitsOutputs& out);

/// The rows of a host view gathered densely (row-major), whatever its strides.
std::vector<unsigned char> gather_dense(const ArrayView& view);

/// Row r of a host view as doubles (for messages).
std::vector<double> row_as_doubles(const ArrayView& view, uint64_t r);

/// The first fault's message for geometry whose ingest (core/ingest.h) returned `key`; `read_row`
/// gives the offending row of the named argument as doubles.
/// " is beyond the supported coordinate range ..." (bvhforge::kMaxCoordinate), for messages.
std::string beyond_range_text();

/// For an ingest's first fault key: throws Error for a real fault (throw_geometry_fault /
/// throw_box_fault), returns the trace-range note for a coordinate beyond +-kMaxCoordinate, and ""
/// for no fault.
using RowReader = std::function<std::vector<double>(const ArrayView&, uint64_t)>;
std::string geometry_note(uint64_t key, const GeometryView& geometry, uint64_t vertex_count, const RowReader& read_row);
std::string box_note(uint64_t key, const ArrayView& boxes, const RowReader& read_row);

[[noreturn]] void throw_geometry_fault(uint64_t key, const GeometryView& geometry, uint64_t vertex_count,
                                       const std::function<std::vector<double>(const ArrayView&, uint64_t)>& read_row);
[[noreturn]] void throw_box_fault(uint64_t key, const ArrayView& boxes,
                                  const std::function<std::vector<double>(const ArrayView&, uint64_t)>& read_row);

}  // namespace detail
}  // namespace bvhforge
