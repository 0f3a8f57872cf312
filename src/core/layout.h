// The memory layouts queries read, private to the library: the traversal node, the packed
// triangle and the wide node. Both backends store them alike, so a tree built on one device traces on the other.
#pragma once

#include <cstdint>

#include "bvhforge/bvh.h"
#include "bvhforge/types.h"

namespace bvhforge {

/// The traversal layout (Aila and Laine 2009, "Understanding the Efficiency of Ray Traversal on
/// GPUs", the 'Compact2' node): one 64-byte node per internal node of the BVH2 holding both
/// children's boxes, so one node fetch serves both box tests. Trace node k belongs to BVH2 node k;
/// the root is trace node 0. A child reference is a trace node index, or kLeafFlag | first slot
/// with the leaf's triangle count beside it (count 0: an empty placeholder child).
struct alignas(16) TraceNode {
    float l_lo_x, l_hi_x, l_lo_y, l_hi_y;  // left child box, x and y
    float r_lo_x, r_hi_x, r_lo_y, r_hi_y;  // right child box, x and y
    float l_lo_z, l_hi_z, r_lo_z, r_hi_z;  // both boxes, z
    uint32_t left, right;                  // child references
    uint32_t left_count, right_count;      // triangles of a leaf child (0 for inner children)
};
static_assert(sizeof(TraceNode) == 64, "TraceNode must stay 64 bytes");

/// A triangle in trace order, 48 bytes (three 16-byte loads): its vertices and original id.
struct alignas(16) PackedTriangle {
    Vec3 v0;
    uint32_t id;
    Vec3 v1;
    uint32_t pad1;
    Vec3 v2;
    uint32_t pad2;
};
static_assert(sizeof(PackedTriangle) == 48, "PackedTriangle must stay 48 bytes");

/// One node of a wide BVH: up to kMaxWidth children, each an inner wide node (count 0, child =
/// its index) or a leaf (count >= 1, child = kLeafFlag | first slot). Unused slots have count 0 and
/// child kInvalidChild.
struct WideNode {
    static constexpr uint32_t kMaxWidth = 8;
    static constexpr uint32_t kInvalidChild = 0xFFFFFFFFu;
    Aabb bounds[kMaxWidth];
    uint32_t child[kMaxWidth];
    uint32_t count[kMaxWidth];
};

}  // namespace bvhforge
