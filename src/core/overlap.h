// AABB-overlap queries on a BVH2 (the lecture's first traversal: a box walks the tree and collects
// what it overlaps), shared by the CPU loops and the CUDA kernels.
//
// Self overlaps use the child-pair rule: a primitive walks up from its leaf and, at each ancestor
// where it lies in the left subtree, searches only the right child's subtree. Every pair of
// primitives in different leaves is then found exactly once, at their lowest common ancestor, by
// the one on the left; pairs inside one leaf are taken in slot order. No pair is found twice, so
// nothing needs removing, and no subtree that cannot produce a new pair is entered.
#pragma once

#include <cstdint>

#include "core/layout.h"
#include "core/fit.h"
#include "core/math/vec.h"
#include "core/traverse.h"

namespace bvhforge::core {

/// Closed boxes within `margin` of each other along every axis. The gap max(a.lo - b.hi,
/// b.lo - a.hi) is symmetric in a and b, and correctly rounded subtraction keeps its sign, so with
/// margin 0 this is exactly a.lo <= b.hi && b.lo <= a.hi. A parent's box contains its children's,
/// so its gap to a query is never larger (subtraction is monotone): pruning on it loses nothing.
BVHF_HD bool boxes_within(const Aabb& a, const Aabb& b, float margin) {
    const float gx = fmax_nn(fsub(a.lo.x, b.hi.x), fsub(b.lo.x, a.hi.x));
    const float gy = fmax_nn(fsub(a.lo.y, b.hi.y), fsub(b.lo.y, a.hi.y));
    const float gz = fmax_nn(fsub(a.lo.z, b.hi.z), fsub(b.lo.z, a.hi.z));
    return gx <= margin && gy <= margin && gz <= margin;
}

/// The box of a primitive: its triangle's bounds (for box_mesh() trees, the box itself).
BVHF_HD Aabb primitive_box(const PackedTriangle& p) { return triangle_bounds(p.v0, p.v1, p.v2); }

/// True when two triangles have a vertex position in common (the self-intersection prefilter).
BVHF_HD bool share_vertex(const PackedTriangle& a, const PackedTriangle& b) {
    const Vec3 va[3] = {a.v0, a.v1, a.v2}, vb[3] = {b.v0, b.v1, b.v2};
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            if (va[i].x == vb[j].x && va[i].y == vb[j].y && va[i].z == vb[j].z) return true;
        }
    }
    return false;
}

BVHF_HD Aabb trace_left_box(const TraceNode& n) {
    return Aabb{{n.l_lo_x, n.l_lo_y, n.l_lo_z}, {n.l_hi_x, n.l_hi_y, n.l_hi_z}};
}
BVHF_HD Aabb trace_right_box(const TraceNode& n) {
    return Aabb{{n.r_lo_x, n.r_lo_y, n.r_lo_z}, {n.r_hi_x, n.r_hi_y, n.r_hi_z}};
}

/// Calls emit(triangle) for every primitive under child reference `ref` (a trace node index, or
/// kLeafFlag | first slot with `count` primitives) whose box is within `margin` of `query`; the
/// caller has already found the child's own box within reach. Returns false if the stack of
/// kStack entries overflowed (never on a tree of depth <= kStack; callers check the depth first).
template <int kStack, class Emit>
BVHF_HD bool overlap_subtree(const TraceNode* trace, const PackedTriangle* tris, uint32_t ref, uint32_t count,
                             const Aabb& query, float margin, Emit&& emit) {
    auto scan_leaf = [&](uint32_t leaf_ref, uint32_t n) {
        const uint32_t first = leaf_ref & ~kLeafFlag;
        for (uint32_t t = first; t < first + n; ++t) {
            const PackedTriangle p = load_packed_triangle(tris, t);
            if (boxes_within(query, primitive_box(p), margin)) emit(p);
        }
    };
    if (ref & kLeafFlag) {
        scan_leaf(ref, count);
        return true;
    }
    uint32_t stack[kStack];
    int sp = 0;
    uint32_t node = ref;
    for (;;) {
        const TraceNode n = load_trace_node(trace, node);
        bool go_left = boxes_within(query, trace_left_box(n), margin);
        bool go_right = boxes_within(query, trace_right_box(n), margin);
        if (go_left && (n.left & kLeafFlag)) {
            scan_leaf(n.left, n.left_count);
            go_left = false;
        }
        if (go_right && (n.right & kLeafFlag)) {
            scan_leaf(n.right, n.right_count);
            go_right = false;
        }
        if (go_left && go_right) {
            if (sp == kStack) return false;
            stack[sp++] = n.right;
            node = n.left;
        } else if (go_left) {
            node = n.left;
        } else if (go_right) {
            node = n.right;
        } else {
            if (sp == 0) return true;
            node = stack[--sp];
        }
    }
}

/// The topology the self-overlap walk needs besides the tree: the parent of every BVH2 node and
/// the leaf node of every slot (built by one pass over the nodes on either device).
struct OverlapTopology {
    const BvhNode* nodes;
    const TraceNode* trace;
    const PackedTriangle* tris;
    const uint32_t* parent;     // parent[k] of BVH2 node k (node 0, the root, has none)
    const uint32_t* slot_leaf;  // slot_leaf[s]: the leaf node holding slot s
};

/// Node k's entries in the topology arrays (run for every node k).
BVHF_HD void record_topology(const BvhNode* nodes, uint32_t k, uint32_t* parent, uint32_t* slot_leaf) {
    const BvhNode n = nodes[k];
    if (n.is_leaf()) {
        for (uint32_t s = n.first_slot(); s < n.first_slot() + n.leaf_count(); ++s) slot_leaf[s] = k;
    } else {
        link_children(nodes, k, parent);
    }
}

/// emit(triangle) for every primitive that forms a self-overlap pair with slot s (holding `mine`)
/// and is found from s: the later slots of s's own leaf, then the right siblings' subtrees on the
/// way to the root.
template <int kStack, class Emit>
BVHF_HD bool self_overlaps_of_slot(const OverlapTopology& tree, uint32_t s, const PackedTriangle& mine, float margin,
                                   Emit&& emit) {
    const Aabb query = primitive_box(mine);
    uint32_t node = tree.slot_leaf[s];
    const BvhNode leaf = tree.nodes[node];
    for (uint32_t t = s + 1; t < leaf.first_slot() + leaf.leaf_count(); ++t) {
        const PackedTriangle p = load_packed_triangle(tree.tris, t);
        if (boxes_within(query, primitive_box(p), margin)) emit(p);
    }
    while (node != 0) {
        const uint32_t p = tree.parent[node];
        if (tree.nodes[p].left() == node) {
            const TraceNode tn = load_trace_node(tree.trace, p);
            if (boxes_within(query, trace_right_box(tn), margin) &&
                !overlap_subtree<kStack>(tree.trace, tree.tris, tn.right, tn.right_count, query, margin, emit)) {
                return false;
            }
        }
        node = p;
    }
    return true;
}

/// The deepest tree the overlap traversals take (their stack holds one entry per level).
inline constexpr uint32_t kOverlapMaxDepth = 128;

/// A self pair as a sort key: (smaller id, larger id) in the high and low words.
BVHF_HD uint64_t self_pair_key(uint32_t id_a, uint32_t id_b) {
    const uint32_t lo = id_a < id_b ? id_a : id_b, hi = id_a < id_b ? id_b : id_a;
    return (static_cast<uint64_t>(lo) << 32) | hi;
}
BVHF_HD uint64_t query_pair_key(uint32_t query, uint32_t id) { return (static_cast<uint64_t>(query) << 32) | id; }

}  // namespace bvhforge::core
