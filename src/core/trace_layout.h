// Conversion of BVH2 nodes into the traversal layout (TraceNode, Aila and Laine 2009 'Compact2').
#pragma once

#include <cstdint>

#include "core/layout.h"
#include "core/math/vec.h"

namespace bvhforge::core {

/// Reference to a child as TraceNode stores it: the node index of an inner child, kLeafFlag |
/// first slot of a leaf child.
BVHF_HD uint32_t trace_ref(const BvhNode& child, uint32_t child_index) {
    return child.is_leaf() ? (kLeafFlag | child.first_slot()) : child_index;
}

/// The trace node of an inner node whose children are (left, left_index) and (right, right_index).
BVHF_HD TraceNode make_trace_node(const BvhNode& left, uint32_t left_index, const BvhNode& right,
                                  uint32_t right_index) {
    TraceNode t;
    t.l_lo_x = left.bounds.lo.x;
    t.l_hi_x = left.bounds.hi.x;
    t.l_lo_y = left.bounds.lo.y;
    t.l_hi_y = left.bounds.hi.y;
    t.r_lo_x = right.bounds.lo.x;
    t.r_hi_x = right.bounds.hi.x;
    t.r_lo_y = right.bounds.lo.y;
    t.r_hi_y = right.bounds.hi.y;
    t.l_lo_z = left.bounds.lo.z;
    t.l_hi_z = left.bounds.hi.z;
    t.r_lo_z = right.bounds.lo.z;
    t.r_hi_z = right.bounds.hi.z;
    t.left = trace_ref(left, left_index);
    t.right = trace_ref(right, right_index);
    t.left_count = left.is_leaf() ? left.leaf_count() : 0;
    t.right_count = right.is_leaf() ? right.leaf_count() : 0;
    return t;
}

/// The trace root of a tree that is a single leaf: that leaf on the left, an empty box (never
/// hit) holding no triangles on the right.
BVHF_HD TraceNode make_single_leaf_trace(const BvhNode& leaf) {
    BvhNode empty;
    empty.bounds = empty_aabb();
    empty.a = 0;
    empty.b = kLeafFlag;  // a leaf of zero triangles
    return make_trace_node(leaf, 0, empty, 0);
}

/// Trace node k of a tree of `node_count` nodes, the rule of every trace layout: the one-leaf
/// root of a single-leaf tree, zero for a leaf, else the node's children.
BVHF_HD TraceNode trace_entry(const BvhNode* nodes, uint32_t node_count, uint32_t k) {
    const BvhNode n = nodes[k];
    if (node_count == 1) return make_single_leaf_trace(n);
    return n.is_leaf() ? TraceNode{} : make_trace_node(nodes[n.left()], n.left(), nodes[n.right()], n.right());
}

}  // namespace bvhforge::core
