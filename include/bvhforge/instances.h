// bvhforge: many placements of meshes in one structure. An InstanceAccel is a top-level BVH over
// the world boxes of instances, each instance one of the given meshes' Accels (its bottom level)
// seen through an affine transform; rays are carried into each instance's frame and traced
// there, and every answer names the instance. Changing only the transforms rebuilds the top
// level alone.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "bvhforge/accel.h"

namespace bvhforge {

class InstanceAccel {
public:
    /// An empty structure on `device` (the meshes' Accels must live on the same device).
    explicit InstanceAccel(const Device& device = Device::cpu());
    ~InstanceAccel();
    InstanceAccel(InstanceAccel&&) noexcept;
    InstanceAccel& operator=(InstanceAccel&&) noexcept;
    InstanceAccel(const InstanceAccel&) = delete;
    InstanceAccel& operator=(const InstanceAccel&) = delete;

    const Device& device() const;
    /// CUDA: the stream the queries and top-level builds enqueue their work on (as Accel::set_stream).
    void set_stream(void* cuda_stream);

    /// Instance i places meshes[mesh[i]] by object_to_world[i]. `meshes`: built Accels on this
    /// device, referenced, not copied: each must outlive this InstanceAccel, and after one is
    /// rebuilt or refitted, build() must be called again (a query after a rebuild throws Error;
    /// after a refit, the top level's boxes are stale until then). A failed build leaves none. `mesh` (N) of int32, int64 or uint32;
    /// `object_to_world` (N, 12) of float32 or float64, each row a row-major 3x4 affine
    /// transform (x' = m0 x + m1 y + m2 z + m3, ...), invertible and finite. Host arrays on
    /// either device. The wide8 layout of a mesh is traced through its BVH2 here (made once).
    /// Throws Error naming the argument and the first bad instance.
    void build(const std::vector<const Accel*>& meshes, const ArrayView& mesh, const ArrayView& object_to_world,
               const BuildOptions& top_level = {});
    /// New transforms (N, 12) for the same instances: only the top level is rebuilt.
    void set_transforms(const ArrayView& object_to_world);

    /// Closest hit per ray through every instance: t (in world units, as the ray's direction is
    /// given), prim (the triangle of the instance's mesh), u, v as Accel::closest_hit, and
    /// `instance` (N) of int32, int64 or uint32 (-1 on a miss in signed types). Equal t goes to
    /// the lower instance, then the lower triangle: the same answer on every device and tree.
    void closest_hit(const RayBatch& rays, const HitOutputs& out, const std::optional<MutableArrayView>& instance,
                     const QueryOptions& options = {});
    /// The closest point of any instance to each point (N, 3), in world space: distance, the
    /// point, prim and u, v of the instance's mesh's triangle as Accel::closest_point, and
    /// `instance` (N). Exact for any affine transform (triangles are measured in world space).
    /// Equal distances go to the lower instance, then the lower triangle. Unsigned only (a sign
    /// throws Error); max_distance and brute_force as for an Accel.
    void closest_point(const ArrayView& points, const PointOutputs& out, const std::optional<MutableArrayView>& instance,
                       const PointQueryOptions& options = {});
    /// Whether each ray hits any instance in [tmin, tmax] (occluded (N) of uint8).
    void any_hit(const RayBatch& rays, const MutableArrayView& occluded, const QueryOptions& options = {});

    uint32_t num_instances() const;
    uint32_t num_meshes() const;
    /// The last build's or set_transforms' time for the top level: world boxes and the tree (ms,
    /// CUDA events on the GPU).
    std::vector<Phase> phases() const;
    /// The top level itself (an Accel over the instances' world boxes; its primitive i is
    /// instance i), for statistics.
    const Accel& top_level() const;
    /// Waits for the work queued on the stream (CUDA; nothing on the CPU).
    void synchronize();
    /// Runs `work` and returns the device time it took (as Accel::time_ms).
    double time_ms(const std::function<void()>& work);

    struct State;  ///< the implementation's (src/accel/instances.cpp)

private:
    void ensure_id_order_tables();
    /// Throws Error when there are no instances, or a mesh's tree is not the one build() took.
    void check_meshes_unchanged(const char* what);
    std::unique_ptr<State> state_;
};

}  // namespace bvhforge
