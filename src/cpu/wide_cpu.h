// The CPU backend's wide BVHs (4 or 8 children per node) converted from a BVH2, and SAH-driven leaf
// collapsing. Traversal of wide layouts is a later step; here they are built, validated and
// measured (H-PLOC paper, section on conversion; Ylitie, Karras, Laine 2017 for the wide layout).
#pragma once

#include <cstdint>
#include <vector>

#include "bvhforge/bvh.h"
#include "bvhforge/mesh.h"
#include "bvhforge/accel.h"
#include "core/tree.h"

namespace bvhforge {

/// Greedy conversion (H-PLOC paper, "BVH conversion"): each wide node starts from a BVH2 node's two
/// children and repeatedly opens the inner child of largest surface area until it has `width`
/// children or only leaves. `width` is 4 or 8. A tree that is a single leaf becomes one wide node
/// with that leaf as its only child.
WideBvh convert_to_wide(const Bvh& bvh, uint32_t width);

/// The compressed 8-wide BVH of `bvh` (core/cwbvh.h; Ylitie et al. 2017), made level by level, the
/// same on every run. Throws Error for leaves of more than kWide8MaxLeaf triangles.
CwBvh build_cwbvh(const Bvh& bvh);
/// Throws Error naming the largest leaf when one holds more than kWide8MaxLeaf triangles.
void check_wide8_leaves(const BvhTree& tree);
/// Every triangle of the mesh in exactly one leaf, holding the mesh's vertices, and inside the
/// decoded box of every slot on its way from the root; nodes in range, each reached once, no deeper
/// than recorded. Throws Error naming the first violation.
void validate_cwbvh(const CwBvh& wide, const Mesh& mesh, uint32_t largest_leaf);
/// Triangles in the tree's largest leaf.
uint32_t largest_leaf(const BvhTree& tree);

/// SAH-driven leaf collapsing: bottom-up, a subtree of at most max_leaf_size (1..64) triangles
/// becomes one leaf where C_t * A * N is no more than C_i * A + the children's costs (PLOC's
/// adaptive leaf size; Meister and Bittner 2018 in docs/papers.md); the source's leaves stay,
/// whatever their size. The kept nodes keep their relative order (the root stays 0), and the
/// triangles are renumbered leaf by leaf in that order, each leaf's left to right, so every leaf is
/// a contiguous slot range; the result has a fresh trace layout and validates like any BVH2. The
/// CUDA backend (src/cuda/collapse_gpu.cu) gives the same arrays. Throws Error for a leaf size
/// outside 1..64 or an empty tree.
Bvh collapse_leaves(const Bvh& bvh, uint32_t max_leaf_size);

/// Quality and size of a wide tree. The SAH counts C_i once per wide-node visit (the convention
/// of Ylitie et al. 2017 and the H-PLOC paper's BVH4 column): (C_i * sum A(node) + C_t * sum
/// A(leaf) * T(leaf)) / A(root), with A(node) the union of its children's boxes.
struct WideStats {
    double sah_cost = 0;
    uint64_t nodes = 0, leaves = 0;
    double mean_children = 0;
    uint32_t max_depth = 0;
    uint64_t bytes = 0;
};
WideStats wide_stats(const WideBvh& wide);

/// The public report of a converted tree (Accel::convert_to_wide) with the conversion's phases.
WideReport wide_report(const WideBvh& wide, const std::vector<Phase>& phases);

/// Every triangle reachable exactly once, every child box containing what lies under it, node
/// indices in range and each node reached once. Throws Error describing the first violation.
void validate_wide_bvh(const WideBvh& wide, const Mesh& mesh);

}  // namespace bvhforge
