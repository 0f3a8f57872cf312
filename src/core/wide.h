// The per-node decision of the greedy BVH2 -> BVHn conversion (H-PLOC paper, section 5; HIPRT's
// Collapse kernel): open the inner child of largest surface area until the node is full.
#pragma once

#include <cstdint>

#include "core/layout.h"
#include "core/math/vec.h"

namespace bvhforge::core {

/// Fills `out` with the BVH2 nodes that become the children of the wide node made from BVH2 inner
/// node `node`; returns how many (2..width). Opening order: largest surface area first, the
/// first such child on ties, children kept in left-to-right order.
BVHF_HD uint32_t wide_children(const BvhNode* nodes, uint32_t node, uint32_t width, uint32_t* out) {
    out[0] = nodes[node].left();
    out[1] = nodes[node].right();
    uint32_t count = 2;
    while (count < width) {
        int best = -1;
        float best_area = -1.0f;
        for (uint32_t k = 0; k < count; ++k) {
            const BvhNode& c = nodes[out[k]];
            if (c.is_leaf()) continue;
            const float area = surface_area(c.bounds);
            if (area > best_area) {
                best_area = area;
                best = static_cast<int>(k);
            }
        }
        if (best < 0) break;
        // Replace the opened child by its two children, in place, keeping the order.
        const BvhNode opened = nodes[out[best]];
        for (uint32_t k = count; k > static_cast<uint32_t>(best) + 1; --k) out[k] = out[k - 1];
        out[best] = opened.left();
        out[best + 1] = opened.right();
        ++count;
    }
    return count;
}

/// The wide node whose children are the BVH2 nodes chosen[0..count): a leaf child keeps its slot
/// range, the inner ones become wide nodes first_inner, first_inner + 1, ... in child order.
BVHF_HD WideNode make_wide_node(const BvhNode* nodes, const uint32_t* chosen, uint32_t count, uint32_t first_inner) {
    WideNode w;
    for (uint32_t j = 0; j < WideNode::kMaxWidth; ++j) {
        w.bounds[j] = empty_aabb();
        w.child[j] = WideNode::kInvalidChild;
        w.count[j] = 0;
    }
    for (uint32_t j = 0; j < count; ++j) {
        const BvhNode c = nodes[chosen[j]];
        w.bounds[j] = c.bounds;
        if (c.is_leaf()) {
            w.child[j] = kLeafFlag | c.first_slot();
            w.count[j] = c.leaf_count();
        } else {
            w.child[j] = first_inner++;
        }
    }
    return w;
}

/// The children of the wide node made from BVH2 node `node` (a leaf only for a one-leaf tree's
/// root, which becomes a wide node holding just that leaf); returns their count.
BVHF_HD uint32_t wide_node_children(const BvhNode* nodes, uint32_t node, uint32_t width, uint32_t* out) {
    if (nodes[node].is_leaf()) {
        out[0] = node;
        return 1;
    }
    return wide_children(nodes, node, width, out);
}

/// SAH cost of making a subtree of `count` triangles with box area `area` a leaf, and of keeping
/// an inner node over children of total cost `children_cost` (relative costs, any scale). Each
/// operation rounds once on both devices (core/math/fp.h), so the GPU's choices are the CPU's.
BVHF_HD double leaf_cost(double area, uint32_t count) { return dmul(dmul(kSahCostTriangle, area), double(count)); }
BVHF_HD double inner_cost(double area, double children_cost) { return dadd(dmul(kSahCostInternal, area), children_cost); }

/// The collapse decision at an inner node over `count` triangles (PLOC's adaptive leaf size,
/// Meister and Bittner 2018 in docs/papers.md): a leaf where that costs no more than the inner node over its children.
struct CollapseChoice {
    double cost;    ///< the subtree's cost with the choice made
    bool collapse;  ///< the node becomes one leaf of `count` triangles
};

BVHF_HD CollapseChoice collapse_choice(float box_area, uint32_t count, double left_cost, double right_cost,
                                       uint32_t max_leaf) {
    const double area = box_area;
    const double as_inner = inner_cost(area, dadd(left_cost, right_cost));
    const double as_leaf = leaf_cost(area, count);
    const bool collapse = count <= max_leaf && as_leaf <= as_inner;
    return {collapse ? as_leaf : as_inner, collapse};
}

}  // namespace bvhforge::core
