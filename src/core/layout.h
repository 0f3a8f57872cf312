// The memory layouts queries read, private to the library: the traversal node, the packed
// triangle, the wide node, the compressed wide node and the CPU's SIMD wide node and triangle block. Both backends store them alike, so a tree built on one device traces on the other.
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

/// One node of the compressed 8-wide BVH (Ylitie, Karras and Laine 2017, "Efficient Incoherent
/// Ray Traversal on GPUs Through Compressed Wide BVHs", section 3.1), 80 bytes (five 16-byte
/// loads). Child boxes are 8-bit offsets on a per-axis power-of-two grid from the origin p:
/// lo = p + 2^e * q_lo, rounded outwards when encoded so the decoded box holds the child's.
/// Children sit in slots chosen by direction (section 3.2): a ray of octant o visits slot s in the
/// order of s ^ o. A slot's meta byte is the paper's (section 3.1), (bits << 5) | index, so that
/// a hit slot sets `bits << index` in the traversal's hit mask: 0 empty; for a leaf of 1..3
/// triangles at tri_base + index.. (index < 24), bits = 0b1, 0b11 or 0b111, one per triangle; for
/// an inner child, bits = 1 and index = 24 + s, and its node is child_base + (inner slots below s).
struct alignas(16) CompressedWideNode {
    static constexpr uint32_t kWidth = 8;
    static constexpr uint8_t kInnerMeta = 0x38;  ///< meta of an inner child in slot 0 (1 << 5 | 24)
    float px, py, pz;
    uint8_t ex, ey, ez;  ///< scale exponents, biased by 127 as in a float
    uint8_t imask;       ///< bit s: slot s holds an inner child
    uint32_t child_base, tri_base;
    uint8_t meta[kWidth];
    uint8_t qlo_x[kWidth], qlo_y[kWidth], qlo_z[kWidth];
    uint8_t qhi_x[kWidth], qhi_y[kWidth], qhi_z[kWidth];
};
static_assert(sizeof(CompressedWideNode) == 80, "CompressedWideNode must stay 80 bytes");

/// One node of the CPU's 8-wide BVH (TraceLayout::simd8; src/cpu/simd8_traverse.cpp), 256 bytes:
/// the child boxes as structure of arrays, so that one SIMD instruction per plane tests all eight
/// (the node of Embree's BVH8 and tinybvh's BVH8_CPU). An empty slot has the box lo = +inf,
/// hi = -inf, which no ray enters, and child kEmpty. A leaf child holds `count` triangles at lanes
/// first..first+count of the tree's lane sequence (block k holds lanes 8k..8k+7): leaves of up to 8
/// triangles share blocks without straddling two, bigger ones start a block of their own.
struct alignas(64) Simd8Node {
    static constexpr uint32_t kWidth = 8;
    static constexpr uint32_t kEmpty = 0xFFFFFFFFu;
    float lo[3][kWidth];     ///< [axis][child]
    float hi[3][kWidth];
    uint32_t child[kWidth];  ///< inner: node index; leaf: kLeafFlag | first lane; empty: kEmpty
    uint32_t count[kWidth];  ///< triangles of a leaf child, 0 for the others
};
static_assert(sizeof(Simd8Node) == 256, "Simd8Node must stay 256 bytes");

/// Eight triangles of one or more leaves as structure of arrays, so that one SIMD triangle test
/// takes a whole leaf, 384 bytes. The traversal masks off the lanes of other leaves and empty ones.
struct alignas(64) TriangleBlock {
    static constexpr uint32_t kLanes = 8;
    float v[3][3][kLanes];    ///< [vertex][axis][lane]
    uint32_t id[kLanes];      ///< original triangle ids
    uint32_t slot[kLanes];    ///< slots in the BVH2's packed triangles (what hits report)
    uint32_t pad[kLanes];
};
static_assert(sizeof(TriangleBlock) == 384, "TriangleBlock must stay 384 bytes");

}  // namespace bvhforge
