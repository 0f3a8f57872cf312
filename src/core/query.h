// A "query" bundles a tree (or the brute-force triangle list) with the compiled traversal
// variant: closest() and occluded() per ray, and visit_all(), which hands every triangle whose
// boxes the ray enters to a leaf callback (all hits). The CPU loops and the CUDA kernels both use
// these.
#pragma once

#include "core/layout.h"
#include "core/cwbvh.h"
#include "core/traverse.h"

namespace bvhforge::core {

template <int kStack, TestKind kTest>
struct BvhQuery {
    static constexpr TestKind kTestKind = kTest;
    const TraceNode* nodes;
    const PackedTriangle* tris;
    BVHF_HD SlotHit closest(const RayData& r, TraversalStatus& st) const {
        return closest_hit_of<kTest>(tris, r, [&](float& tmax, auto& leaf) {
            return traverse_bvh2<kStack, false>(nodes, r, tmax, leaf, st);
        });
    }
    BVHF_HD bool occluded(const RayData& r, uint32_t ignore, TraversalStatus& st) const {
        return any_hit_of<kTest>(tris, r, ignore, [&](float& tmax, auto& leaf) {
            return traverse_bvh2<kStack, true>(nodes, r, tmax, leaf, st);
        });
    }
    template <class Leaf>
    BVHF_HD void visit_all(const RayData& r, Leaf& leaf, TraversalStatus& st) const {
        float tmax = r.tmax;
        traverse_bvh2<kStack, true>(nodes, r, tmax, leaf, st);
    }
};

template <int kStack, TestKind kTest>
struct CwbvhQuery {
    static constexpr TestKind kTestKind = kTest;
    const CompressedWideNode* nodes;
    const PackedTriangle* tris;  ///< the wide tree's triangles (slots of its leaves)
    BVHF_HD SlotHit closest(const RayData& r, TraversalStatus& st) const {
        return closest_hit_of<kTest>(tris, r, [&](float& tmax, auto& leaf) {
            return traverse_cwbvh<kStack>(nodes, r, tmax, leaf, st);
        });
    }
    BVHF_HD bool occluded(const RayData& r, uint32_t ignore, TraversalStatus& st) const {
        return any_hit_of<kTest>(tris, r, ignore, [&](float& tmax, auto& leaf) {
            return traverse_cwbvh<kStack>(nodes, r, tmax, leaf, st);
        });
    }
    template <class Leaf>
    BVHF_HD void visit_all(const RayData& r, Leaf& leaf, TraversalStatus& st) const {
        float tmax = r.tmax;
        traverse_cwbvh<kStack>(nodes, r, tmax, leaf, st);
    }
};

template <TestKind kTest>
struct BruteForceQuery {
    static constexpr TestKind kTestKind = kTest;
    const PackedTriangle* tris;  ///< in id order (tris[i].id == i)
    uint32_t count;
    BVHF_HD SlotHit closest(const RayData& r, TraversalStatus&) const {
        return closest_hit_of<kTest>(tris, r, [&](float& tmax, auto& leaf) { return leaf(0, count, tmax); });
    }
    BVHF_HD bool occluded(const RayData& r, uint32_t ignore, TraversalStatus&) const {
        return any_hit_of<kTest>(tris, r, ignore, [&](float& tmax, auto& leaf) { return leaf(0, count, tmax); });
    }
    template <class Leaf>
    BVHF_HD void visit_all(const RayData& r, Leaf& leaf, TraversalStatus&) const {
        float tmax = r.tmax;
        leaf(0, count, tmax);
    }
};

/// Traversal stack size for a tree of the given depth bound (a push per level).
BVHF_HD constexpr int stack_size_for(uint32_t depth_bound) { return depth_bound <= 64 ? 64 : 128; }

/// The wide traversal's stack: one 8-byte group per wide level.
BVHF_HD constexpr int cw_stack_size_for(uint32_t depth_bound) {
    return depth_bound <= 32 ? 32 : (depth_bound <= 64 ? 64 : 128);
}

}  // namespace bvhforge::core
