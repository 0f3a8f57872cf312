// The one stack-based BVH2 traversal loop (no recursion), shared by closest-hit and any-hit
// queries on the CPU and the GPU, over the 64-byte TraceNode layout (Aila and Laine 2009): one
// fetch gives both children's boxes. Leaf children are intersected as soon as their box is hit;
// of two inner children the nearer is entered and the farther pushed with its entry distance, so a
// popped node whose entry lies beyond the best hit so far (core::entry_within) is skipped. Each
// push is one level deeper, so a stack of `kStackSize` entries never overflows on a tree of depth <= kStackSize.
#pragma once

#include <cstdint>

#include "core/layout.h"
#include "core/intersect/moller_trumbore.h"
#include "core/intersect/watertight.h"
#include "core/ray.h"

namespace bvhforge::core {

/// The default node visitor of the traversal loops: nothing (statistics pass a counter).
struct NoVisit {
    BVHF_HD void operator()() const {}
};

/// Outcome flags of one traversal.
struct TraversalStatus {
    bool stack_overflow = false;
};

/// Reads a trace node; the device path uses four 16-byte read-only loads.
BVHF_HD TraceNode load_trace_node(const TraceNode* nodes, uint32_t index) {
#if BVHF_DEVICE_PASS
    const float4* p = reinterpret_cast<const float4*>(nodes + index);
    const float4 a = __ldg(p), b = __ldg(p + 1), c = __ldg(p + 2);
    const uint4 d = __ldg(reinterpret_cast<const uint4*>(p + 3));
    return TraceNode{a.x, a.y, a.z, a.w, b.x, b.y, b.z, b.w, c.x, c.y, c.z, c.w, d.x, d.y, d.z, d.w};
#else
    return nodes[index];
#endif
}

/// Reads a packed triangle; the device path uses three 16-byte read-only loads.
BVHF_HD PackedTriangle load_packed_triangle(const PackedTriangle* tris, uint32_t index) {
#if BVHF_DEVICE_PASS
    const float4* p = reinterpret_cast<const float4*>(tris + index);
    const float4 a = __ldg(p), b = __ldg(p + 1), c = __ldg(p + 2);
    return PackedTriangle{{a.x, a.y, a.z}, __float_as_uint(a.w), {b.x, b.y, b.z}, __float_as_uint(b.w),
                          {c.x, c.y, c.z}, __float_as_uint(c.w)};
#else
    return tris[index];
#endif
}

/// `leaf(first_slot, count, tmax)` intersects a leaf's triangles, may lower tmax, and returns
/// true to stop the traversal (any-hit). Returns true if a leaf stopped it. `visit()` is called
/// for every node fetched.
template <int kStackSize, bool kAnyHit, class LeafFn, class VisitFn = NoVisit>
BVHF_HD bool traverse_bvh2(const TraceNode* nodes, const RayData& ray, float& tmax, LeafFn&& leaf,
                           TraversalStatus& status, VisitFn&& visit = {}) {
    struct Entry {
        uint32_t node;
        float t;
    };
    Entry stack[kStackSize];
    int sp = 0;
    uint32_t node = 0;
    for (;;) {
        const TraceNode n = load_trace_node(nodes, node);
        visit();
        float t_left, t_right;
        bool hit_left = intersect_box(n.l_lo_x, n.l_hi_x, n.l_lo_y, n.l_hi_y, n.l_lo_z, n.l_hi_z, ray, tmax, t_left);
        bool hit_right = intersect_box(n.r_lo_x, n.r_hi_x, n.r_lo_y, n.r_hi_y, n.r_lo_z, n.r_hi_z, ray, tmax, t_right);
        // Leaf children right away, the nearer first.
        const bool left_leaf = (n.left & kLeafFlag) != 0, right_leaf = (n.right & kLeafFlag) != 0;
        if (hit_left && left_leaf && hit_right && right_leaf && t_right < t_left) {
            if (leaf(n.right & ~kLeafFlag, n.right_count, tmax)) return true;
            hit_right = false;
            hit_left = entry_within(t_left, tmax);
        }
        if (hit_left && left_leaf) {
            if (leaf(n.left & ~kLeafFlag, n.left_count, tmax)) return true;
            hit_left = false;
            hit_right = hit_right && entry_within(t_right, tmax);
        }
        if (hit_right && right_leaf) {
            if (leaf(n.right & ~kLeafFlag, n.right_count, tmax)) return true;
            hit_right = false;
            hit_left = hit_left && entry_within(t_left, tmax);
        }
        if (hit_left && hit_right) {
            const bool right_first = t_right < t_left;
            if (sp == kStackSize) {
                status.stack_overflow = true;
                return false;
            }
            stack[sp++] = Entry{right_first ? n.left : n.right, right_first ? t_left : t_right};
            node = right_first ? n.right : n.left;
            continue;
        }
        if (hit_left || hit_right) {
            node = hit_left ? n.left : n.right;
            continue;
        }
        // Pop the next subtree that can still hold a hit no farther than tmax.
        for (;;) {
            if (sp == 0) return false;
            const Entry e = stack[--sp];
            if (kAnyHit || entry_within(e.t, tmax)) {
                node = e.node;
                break;
            }
        }
    }
}

/// Which triangle test a query uses, as a compile-time tag.
enum class TestKind { watertight, moller_trumbore };

template <TestKind kTest>
BVHF_HD bool intersect_triangle(const RayData& ray, const PackedTriangle& tri, float tmin, float tmax,
                                TriangleHit& hit) {
    if constexpr (kTest == TestKind::watertight) {
        return intersect_watertight(ray.origin, ray.woop, tri.v0, tri.v1, tri.v2, tmin, tmax, hit);
    } else {
        return intersect_moller_trumbore(ray.origin, ray.dir, tri.v0, tri.v1, tri.v2, tmin, tmax, hit);
    }
}

/// The hit-ordering rule of every closest-hit query: nearer wins, equal t goes to the lower id.
BVHF_HD bool hit_precedes(float t, uint32_t id, float best_t, uint32_t best_id) {
    return t < best_t || (t == best_t && id < best_id);
}

/// Leaf callback of closest-hit queries over packed triangles.
template <TestKind kTest>
struct ClosestHitLeaf {
    const PackedTriangle* tris;
    const RayData* ray;
    Hit best;
    uint32_t best_slot;  ///< slot of the best hit in tris (valid when best.prim != kNoHit)

    BVHF_HD bool operator()(uint32_t first, uint32_t count, float& tmax) {
        for (uint32_t s = first; s < first + count; ++s) {
            const PackedTriangle tri = load_packed_triangle(tris, s);
            TriangleHit h;
            if (intersect_triangle<kTest>(*ray, tri, ray->tmin, tmax, h) &&
                hit_precedes(h.t, tri.id, best.t, best.prim)) {
                best = Hit{h.t, h.u, h.v, tri.id};
                best_slot = s;
                tmax = h.t;
            }
        }
        return false;
    }
};

/// Leaf callback of any-hit queries; `ignore` is a triangle id to skip (kNoHit for none).
template <TestKind kTest>
struct AnyHitLeaf {
    const PackedTriangle* tris;
    const RayData* ray;
    uint32_t ignore;

    BVHF_HD bool operator()(uint32_t first, uint32_t count, float& tmax) {
        for (uint32_t s = first; s < first + count; ++s) {
            const PackedTriangle tri = load_packed_triangle(tris, s);
            TriangleHit h;
            if (tri.id != ignore && intersect_triangle<kTest>(*ray, tri, ray->tmin, tmax, h)) return true;
        }
        return false;
    }
};

/// A closest hit and the slot (index into the packed triangles) it came from.
struct SlotHit {
    Hit hit;
    uint32_t slot;
};

/// The closest hit of a traversal loop bound to its tree: `traverse(tmax, leaf)` calls the leaf
/// callback (ClosestHitLeaf) for the triangles it reaches. Every query of core/query.h (BVH2,
/// compressed wide, brute force) is this with its own loop.
template <TestKind kTest, class TraverseFn>
BVHF_HD SlotHit closest_hit_of(const PackedTriangle* tris, const RayData& ray, TraverseFn&& traverse) {
    ClosestHitLeaf<kTest> leaf{tris, &ray, Hit{ray.tmax, 0.0f, 0.0f, kNoHit}, 0};
    float tmax = ray.tmax;
    traverse(tmax, leaf);
    return SlotHit{leaf.best, leaf.best_slot};
}

/// Whether a traversal loop bound to its tree finds any hit (AnyHitLeaf; `ignore` is skipped).
template <TestKind kTest, class TraverseFn>
BVHF_HD bool any_hit_of(const PackedTriangle* tris, const RayData& ray, uint32_t ignore, TraverseFn&& traverse) {
    AnyHitLeaf<kTest> leaf{tris, &ray, ignore};
    float tmax = ray.tmax;
    return traverse(tmax, leaf);
}

}  // namespace bvhforge::core
