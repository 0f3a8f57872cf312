// Bottom-up AABB fitting with atomic visit counters (Karras 2012 section 4, "Bounding boxes"):
// one thread per leaf climbs toward the root; at each internal node the first arrival stops and
// the second, which knows both children are done, writes the union and goes on. Every internal
// node is written exactly once.
#pragma once

#include <cstdint>

#include "bvhforge/bvh.h"
#include "core/math/vec.h"

namespace bvhforge::core {

inline constexpr uint32_t kNoParent = 0xFFFFFFFFu;

/// The climb from one leaf. `Sync` supplies the memory model of the backend:
///   uint32_t arrive(uint32_t* counter)  - atomic fetch-add of 1 with release/acquire ordering,
///                                         returning the previous value
///   Aabb load(const BvhNode& n)         - reads a box another thread may have written
///   void store(BvhNode& n, Aabb box)    - writes a box other threads will read
template <class Sync>
BVHF_HD void fit_climb_from_leaf(uint32_t leaf_node, BvhNode* nodes, const uint32_t* parents,
                                 uint32_t* visits, Sync& sync) {
    uint32_t node = parents[leaf_node];
    while (node != kNoParent) {
        if (sync.arrive(&visits[node]) == 0) return;  // sibling subtree not finished yet
        const BvhNode n = nodes[node];
        const Aabb box = merge(sync.load(nodes[n.left()]), sync.load(nodes[n.right()]));
        sync.store(nodes[node], box);
        node = parents[node];
    }
}

}  // namespace bvhforge::core
