// Bottom-up AABB fitting with atomic visit counters (Karras 2012 section 4, "Bounding boxes"):
// one thread per leaf climbs toward the root; at each internal node the first arrival stops and
// the second, which knows both children are done, writes the union and goes on. Every internal
// node is written exactly once, and with it its TraceNode, since both children's boxes are at hand.
#pragma once

#include <cstdint>

#include "core/layout.h"
#include "core/math/vec.h"
#include "core/trace_layout.h"

namespace bvhforge::core {

inline constexpr uint32_t kNoParent = 0xFFFFFFFFu;

/// Records inner node k as its children's parent (a leaf has none to record): the parent links of
/// any BVH2, one call per node, for the passes that walk a finished tree upward.
BVHF_HD void link_children(const BvhNode* nodes, uint32_t k, uint32_t* parents) {
    const BvhNode n = nodes[k];
    if (n.is_leaf()) return;
    parents[n.left()] = k;
    parents[n.right()] = k;
}

/// Depth of node k (the root's is 0), by climbing its parent links; at most `limit` steps (a
/// tree's node count), so a broken link cannot loop.
BVHF_HD uint32_t depth_by_parents(const uint32_t* parents, uint32_t k, uint32_t limit) {
    uint32_t depth = 0;
    for (uint32_t p = parents[k]; p != kNoParent && depth < limit; p = parents[p]) ++depth;
    return depth;
}

/// The climb from one leaf. `Sync` supplies the memory model of the backend:
///   uint32_t arrive(uint32_t* counter)  - atomic fetch-add of 1 with release/acquire ordering,
///                                         returning the previous value
///   BvhNode load(const BvhNode& n)      - reads a node whose box another thread may have written
///   void store(BvhNode& n, Aabb box)    - writes a box other threads will read
///   void store_trace(TraceNode& t, const TraceNode& v) - writes a trace node (read after the kernel)
/// A null `trace` writes no trace nodes (trees traced in the wide8 layout: they are made on demand).
template <class Sync>
BVHF_HD void fit_climb_from_leaf(uint32_t leaf_node, BvhNode* nodes, TraceNode* trace, const uint32_t* parents,
                                 uint32_t* visits, Sync& sync) {
    uint32_t node = parents[leaf_node];
    while (node != kNoParent) {
        if (sync.arrive(&visits[node]) == 0) return;  // sibling subtree not finished yet
        const BvhNode n = nodes[node];
        const BvhNode left = sync.load(nodes[n.left()]);
        const BvhNode right = sync.load(nodes[n.right()]);
        sync.store(nodes[node], merge(left.bounds, right.bounds));
        if (trace) sync.store_trace(trace[node], make_trace_node(left, n.left(), right, n.right()));
        node = parents[node];
    }
}

}  // namespace bvhforge::core
