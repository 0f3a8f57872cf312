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
#include "core/ray_batch.h"
#include "core/tree.h"

namespace bvhforge {

class Accel::Backend {
public:
    virtual ~Backend() = default;

    virtual void set_stream(void* stream) = 0;
    virtual void* stream() const = 0;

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
    virtual std::vector<Phase> phases() = 0;
    virtual void upload(const Bvh& tree) = 0;
    virtual Bvh download() = 0;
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
    virtual void any_hit(const RayBatch& rays, const MutableArrayView& occluded, const QueryOptions& options,
                         const std::optional<ArrayView>& ignore) = 0;
    virtual void render(const Camera& camera, const RenderOptions& options, const FrameOutputs& out) = 0;
    virtual OverlapResult self_overlaps(const OverlapOptions& options) = 0;
    virtual OverlapResult query_overlaps(const std::vector<Aabb>& boxes, const OverlapOptions& options) = 0;

    // The device.
    virtual void synchronize() = 0;
    virtual double time_ms(const std::function<void()>& work) = 0;
    virtual size_t memory_bytes() const = 0;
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

/// The rows of a host view gathered densely (row-major), whatever its strides.
std::vector<unsigned char> gather_dense(const ArrayView& view);

/// Row r of a host view as doubles (for messages).
std::vector<double> row_as_doubles(const ArrayView& view, uint64_t r);

/// The first fault's message for geometry whose ingest (core/ingest.h) returned `key`; `read_row`
/// gives the offending row of the named argument as doubles.
[[noreturn]] void throw_geometry_fault(uint64_t key, const GeometryView& geometry, uint64_t vertex_count,
                                       const std::function<std::vector<double>(const ArrayView&, uint64_t)>& read_row);
[[noreturn]] void throw_box_fault(uint64_t key, const ArrayView& boxes,
                                  const std::function<std::vector<double>(const ArrayView&, uint64_t)>& read_row);

}  // namespace detail
}  // namespace bvhforge
