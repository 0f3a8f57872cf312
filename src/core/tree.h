// The host-side tree both backends exchange (a GPU downloads into it and uploads from it): the
// public topology (BvhTree) plus the layouts queries read, and the wide trees converted from it.
// Private to the library.
#pragma once

#include <cstdint>
#include <vector>

#include "bvhforge/bvh.h"
#include "core/layout.h"

namespace bvhforge {

/// The compressed 8-wide BVH of a tree (core/cwbvh.h): nodes[0] is the root; a leaf's triangles
/// are triangles[tri_base + offset..], a copy of the BVH2's in the wide tree's leaf order.
struct CwBvh {
    std::vector<CompressedWideNode> nodes;
    std::vector<PackedTriangle> triangles;
    uint32_t depth = 0;  ///< wide levels below the root (the traversal stack holds one group per level)
    bool empty() const { return nodes.empty(); }
};

/// The CPU's SIMD 8-wide BVH of a tree (Simd8Node, src/cpu/simd8_build.cpp): nodes[0] is the root.
struct Simd8Bvh {
    std::vector<Simd8Node> nodes;
    std::vector<TriangleBlock> blocks;
    uint32_t depth = 0;  ///< wide levels below the root
    bool empty() const { return nodes.empty(); }
};

/// A built tree. nodes[0] is the root; leaf slot s holds triangles[s] (original id prim_ids[s]);
/// trace[k] is the traversal node of inner node k.
struct Bvh : BvhTree {
    std::vector<PackedTriangle> triangles;
    std::vector<TraceNode> trace;  ///< the layout queries traverse, derived from nodes
    std::vector<Phase> phases;     ///< per-phase times of the build that made it
    CwBvh wide8;                   ///< made when the build's layout is wide8; queries then trace it
    Simd8Bvh simd8;                ///< made on the CPU when the layout is simd8; queries then trace it

    uint32_t num_prims() const { return static_cast<uint32_t>(prim_ids.size()); }
    double build_ms() const;  ///< sum of the phases
};

/// A wide BVH over the same packed triangles as the BVH2 it came from. nodes[0] is the root.
struct WideBvh {
    uint32_t width = 0;
    std::vector<WideNode> nodes;
    std::vector<uint32_t> prim_ids;
    std::vector<PackedTriangle> triangles;
    std::vector<Phase> phases;
};

}  // namespace bvhforge
