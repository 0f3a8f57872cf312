// The CPU backend's ray queries: one OpenMP loop over a batch around the shared per-ray steps
// (core/ray_batch.h), through a tree or by brute force (the oracle).
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <type_traits>
#include <vector>

#include "bvhforge/accel.h"
#include "core/closest_point.h"
#include "core/instance.h"
#include "core/dispatch.h"
#include "core/tree.h"
#include "cpu/simd8.h"

namespace bvhforge {

/// The layouts of a host tree that queries trace: its wide8 tree where it has one.
inline core::TraceTree host_trace_tree(const Bvh& bvh) {
    core::TraceTree t{bvh.trace.data(), bvh.triangles.data(), bvh.depth_bound};
    if (!bvh.wide8.empty()) {
        t.cw = bvh.wide8.nodes.data();
        t.cw_tris = bvh.wide8.triangles.data();
        t.cw_depth_bound = bvh.wide8.depth;
    }
    return t;
}

namespace cpu {
/// Calls fn(query) with the query over the layout the host tree traces: simd8 where it has one,
/// else its wide8 or BVH2 layout.
template <class Fn>
void with_host_query(const Bvh& bvh, TriangleTest test, Fn&& fn) {
    if (bvh.simd8.empty()) {
        core::with_tree_query(host_trace_tree(bvh), test, fn);
        return;
    }
    const auto with_test = [&](auto kind) {
        constexpr core::TestKind kTest = decltype(kind)::value;
        fn(Simd8Query<kTest>{&bvh.simd8, bvh.triangles.data(), {bvh.trace.data(), bvh.triangles.data()}});
    };
    if (test == TriangleTest::watertight) with_test(std::integral_constant<core::TestKind, core::TestKind::watertight>{});
    else with_test(std::integral_constant<core::TestKind, core::TestKind::moller_trumbore>{});
}
}  // namespace cpu

/// Closest hit per ray with t in [tmin, tmax]; equal t resolves to the lowest triangle id, so the
/// result is independent of the tree. `tris` non-null: brute force over triangles in id order.
void closest_hit_cpu(const Bvh& bvh, const RayBatch& rays, const HitOutputs& out, TriangleTest test);
/// Whether each ray hits anything in [tmin, tmax] (skipping triangle ignore[i] if given).
void any_hit_cpu(const Bvh& bvh, const RayBatch& rays, const MutableArrayView& occluded, TriangleTest test,
                 const std::optional<ArrayView>& ignore);

/// The oracle over the mesh's triangles packed in id order (pack_in_id_order).
void closest_hit_brute_force_cpu(const std::vector<PackedTriangle>& id_order, const RayBatch& rays, const HitOutputs& out,
                                 TriangleTest test);
void any_hit_brute_force_cpu(const std::vector<PackedTriangle>& id_order, const RayBatch& rays,
                             const MutableArrayView& occluded, TriangleTest test, const std::optional<ArrayView>& ignore);

/// All hits per ray (Accel::all_hits) through the traced layout, or with `id_order` brute force;
/// returns the rays with more hits than the sink keeps.
uint64_t all_hits_cpu(const Bvh& bvh, const std::vector<PackedTriangle>* id_order, const RayBatch& rays,
                      const AllHitsOutputs& out, TriangleTest test);

/// The closest point of the mesh to each point, through the BVH2 (or, with `id_order`, brute
/// force over the triangles in id order); `normals` (id order) for DistanceSign::pseudo_normal.
void closest_point_cpu(const Bvh& bvh, const std::vector<PackedTriangle>* id_order,
                       const std::vector<core::TrianglePseudoNormals>* normals, const ArrayView& points,
                       const PointOutputs& out, const PointQueryOptions& options);

/// Two-level queries (InstanceAccel) over tables on the host: `view.top_nodes` and `top_prims`
/// are the top level's (this backend's tree over the instances' boxes).
void instance_closest_hit_cpu(const core::InstanceView& view, const RayBatch& rays, const HitOutputs& out,
                              const std::optional<MutableArrayView>& instance, const QueryOptions& options);
void instance_any_hit_cpu(const core::InstanceView& view, const RayBatch& rays, const MutableArrayView& occluded,
                          const QueryOptions& options);
void instance_closest_point_cpu(const core::InstanceView& view, const ArrayView& points, const PointOutputs& out,
                                const std::optional<MutableArrayView>& instance, const PointQueryOptions& options);

/// Host arrays of Ray and Hit (tests and tools of the CPU layer).
void closest_hit_cpu(const Bvh& bvh, std::span<const Ray> rays, std::span<Hit> hits,
                     TriangleTest test = TriangleTest::watertight);
void any_hit_cpu(const Bvh& bvh, std::span<const Ray> rays, std::span<uint8_t> occluded,
                 TriangleTest test = TriangleTest::watertight, std::span<const uint32_t> ignore = {});
void closest_hit_brute_force_cpu(const Mesh& mesh, std::span<const Ray> rays, std::span<Hit> hits,
                                 TriangleTest test = TriangleTest::watertight);
void any_hit_brute_force_cpu(const Mesh& mesh, std::span<const Ray> rays, std::span<uint8_t> occluded,
                             TriangleTest test = TriangleTest::watertight, std::span<const uint32_t> ignore = {});

}  // namespace bvhforge
