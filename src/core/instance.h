// Two-level traversal (issue 13, item 4): a top-level BVH2 over the instances' world boxes, whose
// leaves hold instance ids, and per instance a mesh's BVH2 (its bottom level) seen through an
// affine transform. A ray reaching an instance is carried into the mesh's frame (o' = W o,
// d' = W d with W the world-to-object transform; d' is not renormalised, so a hit's t is the
// same in both frames) and traced there with the query's tmax. Both devices run this.
#pragma once

#include <cstdint>

#include "bvhforge/bvh.h"
#include "core/closest_point.h"
#include "core/query.h"
#include "core/ray_batch.h"

namespace bvhforge::core {

/// One instance as traversals read it (112 bytes): its row-major 3x4 transforms both ways, the
/// index of its mesh (bottom level), and a lower bound on the smallest singular value of the
/// linear part of object_to_world (world distances are at least that times object distances).
struct InstanceRecord {
    float world_to_object[12];
    float object_to_world[12];
    uint32_t mesh;
    float min_scale;
    uint32_t pad[2];
};

/// A mesh's bottom level: its BVH2 trace nodes and packed triangles.
struct BottomLevel {
    const TraceNode* nodes;
    const PackedTriangle* tris;
};

/// m * (p, 1) for a row-major 3x4 m, every rounding explicit (the same bits on both devices).
BVHF_HD Vec3 transform_point(const float* m, Vec3 p) {
    return Vec3{fadd(fadd(fadd(fmul(m[0], p.x), fmul(m[1], p.y)), fmul(m[2], p.z)), m[3]),
                fadd(fadd(fadd(fmul(m[4], p.x), fmul(m[5], p.y)), fmul(m[6], p.z)), m[7]),
                fadd(fadd(fadd(fmul(m[8], p.x), fmul(m[9], p.y)), fmul(m[10], p.z)), m[11])};
}

/// m * (d, 0).
BVHF_HD Vec3 transform_vector(const float* m, Vec3 d) {
    return Vec3{fadd(fadd(fmul(m[0], d.x), fmul(m[1], d.y)), fmul(m[2], d.z)),
                fadd(fadd(fmul(m[4], d.x), fmul(m[5], d.y)), fmul(m[6], d.z)),
                fadd(fadd(fmul(m[8], d.x), fmul(m[9], d.y)), fmul(m[10], d.z))};
}

/// A closest hit through instances: prim is the triangle of instance `instance`'s mesh.
struct InstanceHit {
    float t, u, v;
    uint32_t prim, instance;
};

/// The order of hits through instances: nearer wins; at equal t the lower instance, then the
/// lower triangle, so the answer depends on neither tree nor device.
BVHF_HD bool instance_hit_precedes(float t, uint32_t instance, uint32_t prim, const InstanceHit& best) {
    return t < best.t || (t == best.t && (instance < best.instance || (instance == best.instance && prim < best.prim)));
}

/// The ray in the frame of instance `record`, bounded by tmax.
BVHF_HD RayData ray_in_instance(const InstanceRecord& record, const RayData& world, float tmax) {
    return make_ray_data(transform_point(record.world_to_object, world.origin),
                         transform_vector(record.world_to_object, world.dir), world.tmin, tmax);
}

/// Reads an instance record (seven 16-byte loads on the device).
BVHF_HD InstanceRecord load_instance(const InstanceRecord* records, uint32_t index) {
#if defined(__CUDA_ARCH__)
    const float4* p = reinterpret_cast<const float4*>(records + index);
    InstanceRecord r;
    float4* out = reinterpret_cast<float4*>(&r);
    for (int k = 0; k < 7; ++k) out[k] = __ldg(p + k);
    return r;
#else
    return records[index];
#endif
}

/// The instance step shared by the traversal and the brute force: trace instance `id` with
/// `bottom(mesh, local ray)` (a query's closest()) and keep its hit when it precedes the best.
template <class Bottom>
BVHF_HD void closest_in_instance(const InstanceRecord* records, uint32_t id, const RayData& world, InstanceHit& best,
                                 Bottom&& bottom) {
    const InstanceRecord record = load_instance(records, id);
    const RayData local = ray_in_instance(record, world, best.t);
    const Hit h = bottom(record.mesh, local);
    if (h.prim != kNoHit && instance_hit_precedes(h.t, id, h.prim, best)) best = InstanceHit{h.t, h.u, h.v, h.prim, id};
}

/// Whether instance `id` blocks the ray within tmax (`bottom(mesh, local ray)`: a query's occluded()).
template <class Bottom>
BVHF_HD bool occluded_in_instance(const InstanceRecord* records, uint32_t id, const RayData& world, float tmax,
                                  Bottom&& bottom) {
    const InstanceRecord record = load_instance(records, id);
    return bottom(record.mesh, ray_in_instance(record, world, tmax));
}

// ---- closest points through instances ------------------------------------------------------

/// A closest point through instances: `c` in world space (point, distance, the barycentrics of
/// triangle c.prim of the instance's mesh), `instance` its instance (kNoHit: none within reach).
struct InstancePoint {
    ClosestPoint c;
    uint32_t instance;
};

/// The order of closest points through instances: nearer wins; at equal distance the lower
/// instance, then the lower triangle.
BVHF_HD bool instance_point_precedes(float d2, uint32_t instance, uint32_t prim, const InstancePoint& best) {
    return d2 < best.c.dist2 ||
           (d2 == best.c.dist2 && (instance < best.instance || (instance == best.instance && prim < best.c.prim)));
}

/// Triangles [first, first + count) of an instance's mesh against the best so far, each measured
/// exactly in world space (its vertices carried there), so any affine transform gives world
/// distances, not object-space ones.
BVHF_HD void closest_point_leaf_in_world(const PackedTriangle* tris, uint32_t first, uint32_t count, const InstanceRecord& r,
                                         uint32_t instance, Vec3 p, InstancePoint& best) {
    for (uint32_t k = 0; k < count; ++k) {
        const PackedTriangle t = load_packed_triangle(tris, first + k);
        const PointOnTriangle q = closest_point_on_triangle(p, transform_point(r.object_to_world, t.v0),
                                                            transform_point(r.object_to_world, t.v1),
                                                            transform_point(r.object_to_world, t.v2));
        if (instance_point_precedes(q.dist2, instance, t.id, best))
            best = InstancePoint{ClosestPoint{q.point, q.u, q.v, q.dist2, t.id, q.feature}, instance};
    }
}

/// An absolute bound on how far rounding moves a world distance measured through instance r
/// near p: the object-frame point W p + t carries about an ulp of |W| |p| + |t| (large when a
/// big translation cancels), which the object-to-world map scales by up to |M|; the world
/// triangles and p carry an ulp of |p|. 2^-18 of those magnitudes (infinity norms) covers both.
BVHF_HD float instance_rounding_slack(const InstanceRecord& r, Vec3 p) {
    const auto row_norm = [](const float* m) {
        float n = 0.0f;
        for (int row = 0; row < 3; ++row)
            n = fmax_nn(n, fadd(fadd(fabs_(m[4 * row]), fabs_(m[4 * row + 1])), fabs_(m[4 * row + 2])));
        return n;
    };
    const float size = fmax_nn(fmax_nn(fabs_(p.x), fabs_(p.y)), fabs_(p.z));
    const float shift = fmax_nn(fmax_nn(fabs_(r.world_to_object[3]), fabs_(r.world_to_object[7])), fabs_(r.world_to_object[11]));
    const float object = fadd(fmul(row_norm(r.world_to_object), size), shift);
    return fmul(1.0f / 262144.0f, fadd(size, fmul(row_norm(r.object_to_world), object)));
}

/// The closest point of the world point p on instance `id`: its mesh's tree is searched from p
/// in the object frame, a box pruned when min_scale^2 times its object-space distance exceeds
/// the best world distance grown by the rounding slack (a lower bound for any affine
/// transform, so the tree finds what the brute force finds); triangles are measured in world
/// space.
template <int kStack>
BVHF_HD void closest_point_in_instance(const InstanceRecord* records, const BottomLevel* meshes, uint32_t id, Vec3 p,
                                       InstancePoint& best, TraversalStatus& st) {
    const InstanceRecord r = load_instance(records, id);
    const BottomLevel m = meshes[r.mesh];
    const float slack = instance_rounding_slack(r, p);
    const float scale2 = fmin_nn(fmul(r.min_scale, r.min_scale), 3.4028234663852886e38f);  // no inf * 0
    const auto bound = [&] {
        const float b = best.c.dist2;
        if (!(b < bits_float(0x7f800000u))) return b;
        const float d = fadd(fmul(fsqrt(b), 1.0f + 1.0f / 262144.0f), slack);
        return fmul(d, d);
    };
    nearest_first_bvh2<kStack>(
        m.nodes, transform_point(r.world_to_object, p), scale2, bound,
        [&](uint32_t first, uint32_t count) { closest_point_leaf_in_world(m.tris, first, count, r, id, p, best); }, st);
}

/// Instances through the top-level BVH2 (`top_nodes`, `top_prims`: the box primitives of the top
/// level, whose ids are instance ids) and the meshes' BVH2s.
template <int kStack, TestKind kTest>
struct InstanceQuery {
    static constexpr TestKind kTestKind = kTest;
    const TraceNode* top_nodes;
    const PackedTriangle* top_prims;
    const InstanceRecord* instances;
    const BottomLevel* meshes;

    BVHF_HD InstanceHit closest(const RayData& r, TraversalStatus& st) const {
        InstanceHit best{r.tmax, 0.0f, 0.0f, kNoHit, kNoHit};
        const auto bottom = [&](uint32_t mesh, const RayData& local) {
            return BvhQuery<kStack, kTest>{meshes[mesh].nodes, meshes[mesh].tris}.closest(local, st).hit;
        };
        auto leaf = [&](uint32_t first, uint32_t count, float& tmax) {
            for (uint32_t s = first; s < first + count; ++s) closest_in_instance(instances, top_prims[s].id, r, best, bottom);
            tmax = best.t;
            return false;
        };
        float tmax = r.tmax;
        traverse_bvh2<kStack, false>(top_nodes, r, tmax, leaf, st);
        return best;
    }

    /// The closest point to p over every instance within sqrt(max_dist2) (world units).
    BVHF_HD InstancePoint closest_point(Vec3 p, float max_dist2, TraversalStatus& st) const {
        InstancePoint best{no_closest_point(max_dist2), kNoHit};
        nearest_first_bvh2<kStack>(
            top_nodes, p, 1.0f, [&] { return best.c.dist2; },
            [&](uint32_t first, uint32_t count) {
                for (uint32_t s = first; s < first + count; ++s)
                    closest_point_in_instance<kStack>(instances, meshes, top_prims[s].id, p, best, st);
            },
            st);
        return best;
    }

    BVHF_HD bool occluded(const RayData& r, TraversalStatus& st) const {
        const auto bottom = [&](uint32_t mesh, const RayData& local) {
            return BvhQuery<kStack, kTest>{meshes[mesh].nodes, meshes[mesh].tris}.occluded(local, kNoHit, st);
        };
        auto leaf = [&](uint32_t first, uint32_t count, float& tmax) {
            for (uint32_t s = first; s < first + count; ++s)
                if (occluded_in_instance(instances, top_prims[s].id, r, tmax, bottom)) return true;
            return false;
        };
        float tmax = r.tmax;
        return traverse_bvh2<kStack, true>(top_nodes, r, tmax, leaf, st);
    }
};

/// The oracle: every instance in id order, every triangle of its mesh (`meshes[m].tris` in id
/// order, `triangle_counts[m]` of them).
template <TestKind kTest>
struct BruteForceInstanceQuery {
    static constexpr TestKind kTestKind = kTest;
    const InstanceRecord* instances;
    uint32_t instance_count;
    const BottomLevel* meshes;
    const uint32_t* triangle_counts;

    BVHF_HD InstanceHit closest(const RayData& r, TraversalStatus& st) const {
        InstanceHit best{r.tmax, 0.0f, 0.0f, kNoHit, kNoHit};
        const auto bottom = [&](uint32_t mesh, const RayData& local) {
            return BruteForceQuery<kTest>{meshes[mesh].tris, triangle_counts[mesh]}.closest(local, st).hit;
        };
        for (uint32_t id = 0; id < instance_count; ++id) closest_in_instance(instances, id, r, best, bottom);
        return best;
    }

    BVHF_HD InstancePoint closest_point(Vec3 p, float max_dist2, TraversalStatus&) const {
        InstancePoint best{no_closest_point(max_dist2), kNoHit};
        for (uint32_t id = 0; id < instance_count; ++id) {
            const InstanceRecord r = load_instance(instances, id);
            closest_point_leaf_in_world(meshes[r.mesh].tris, 0, triangle_counts[r.mesh], r, id, p, best);
        }
        return best;
    }

    BVHF_HD bool occluded(const RayData& r, TraversalStatus& st) const {
        const auto bottom = [&](uint32_t mesh, const RayData& local) {
            return BruteForceQuery<kTest>{meshes[mesh].tris, triangle_counts[mesh]}.occluded(local, kNoHit, st);
        };
        for (uint32_t id = 0; id < instance_count; ++id)
            if (occluded_in_instance(instances, id, r, r.tmax, bottom)) return true;
        return false;
    }
};

/// The two-level tables as traversals read them (pointers on the device that runs the query).
struct InstanceView {
    const TraceNode* top_nodes;
    const PackedTriangle* top_prims;
    const InstanceRecord* records;
    uint32_t instance_count;
    const BottomLevel* meshes;           ///< the meshes' BVH2s
    const BottomLevel* id_order;         ///< the meshes' triangles in id order (brute force)
    const uint32_t* triangle_counts;
    uint32_t depth_bound;                ///< the deepest of the top level and the meshes
};

/// Calls fn(query) with the two-level query for the test and depth bound, or the brute force.
template <class Fn>
void with_instance_query(const InstanceView& v, TriangleTest test, bool brute_force, Fn&& fn) {
    const bool watertight = test == TriangleTest::watertight;
    if (brute_force) {
        if (watertight) fn(BruteForceInstanceQuery<TestKind::watertight>{v.records, v.instance_count, v.id_order, v.triangle_counts});
        else fn(BruteForceInstanceQuery<TestKind::moller_trumbore>{v.records, v.instance_count, v.id_order, v.triangle_counts});
        return;
    }
    const bool shallow = stack_size_for(v.depth_bound) == 64;
    if (watertight) {
        if (shallow) fn(InstanceQuery<64, TestKind::watertight>{v.top_nodes, v.top_prims, v.records, v.meshes});
        else fn(InstanceQuery<128, TestKind::watertight>{v.top_nodes, v.top_prims, v.records, v.meshes});
    } else {
        if (shallow) fn(InstanceQuery<64, TestKind::moller_trumbore>{v.top_nodes, v.top_prims, v.records, v.meshes});
        else fn(InstanceQuery<128, TestKind::moller_trumbore>{v.top_nodes, v.top_prims, v.records, v.meshes});
    }
}

/// The closest hit of ray i of a batch through instances (`instance`: the instance column, -1 on
/// a miss, skipped when absent).
template <class Query>
BVHF_HD void closest_instance_hit_of_ray(const Query& query, const RaySource& rays, const HitSink& out,
                                         const StridedOut& instance, uint64_t i, TraversalStatus& status) {
    const Ray r = load_ray(rays, i);
    InstanceHit h{0.0f, 0.0f, 0.0f, kNoHit, kNoHit};
    if (ray_is_traceable(r)) h = query.closest(make_ray_data(r), status);
    store_hit(out, i, Hit{h.t, h.u, h.v, h.prim});
    if (instance.present()) store_id(instance, i, h.instance);
}

/// The closest point of point i of a batch through instances (`instance` column as above).
template <class Query>
BVHF_HD void closest_instance_point_of_point(const Query& query, const Strided& points, const PointSink& out,
                                             const StridedOut& instance, uint64_t i, float max_dist2, TraversalStatus& st) {
    const Vec3 p = load_vec3(points, i);
    const InstancePoint c = point_in_range(p) ? query.closest_point(p, max_dist2, st) : InstancePoint{no_closest_point(max_dist2), kNoHit};
    store_closest_point(out, i, c.c, false);
    if (instance.present()) store_id(instance, i, c.c.prim == kNoHit ? kNoHit : c.instance);
}

/// Whether ray i of a batch is blocked by any instance.
template <class Query>
BVHF_HD void any_instance_hit_of_ray(const Query& query, const RaySource& rays, const StridedOut& occluded, uint64_t i,
                                     TraversalStatus& status) {
    const Ray r = load_ray(rays, i);
    store_flag(occluded, i, ray_is_traceable(r) && query.occluded(make_ray_data(r), status));
}

}  // namespace bvhforge::core
