// SAH-driven leaf collapsing (PLOC's adaptive leaf size; Meister and Bittner 2018 in docs/papers.md): the per-node steps
// shared by the CPU pass (src/cpu/wide_cpu.cpp) and the GPU kernels (src/cuda/collapse_gpu.cu),
// so both make the same choices and lay out the result alike, node for node.
//
//   1 choice   bottom-up, each inner node over at most max_leaf triangles becomes one leaf where
//              that costs no more than keeping it (core::collapse_choice in core/wide.h)
//   2 kept     a node stays when no ancestor collapses: only an ancestor over at most max_leaf
//              triangles can, so the walk up stops at the first one over more (a few steps)
//   3 layout   the kept nodes in their old index order (an exclusive scan numbers them; the root
//              stays 0), and the leaves' triangles in that order too, each leaf's left to right
#pragma once

#include <cstdint>
#include <string>

#include "core/layout.h"
#include "bvhforge/error.h"
#include "core/fit.h"
#include "core/math/vec.h"

namespace bvhforge::core {

/// The largest leaf collapsing makes (bounds the walks below).
inline constexpr uint32_t kMaxCollapseLeaf = 64;

inline void check_collapse_leaf_size(uint32_t max_leaf_size) {
    if (max_leaf_size < 1 || max_leaf_size > kMaxCollapseLeaf) {
        throw Error("collapse_leaves: max_leaf_size must be 1.." + std::to_string(kMaxCollapseLeaf) + ", got " +
                    std::to_string(max_leaf_size));
    }
}

/// Step 2: true when no ancestor of `node` collapses. `count` and `collapse` come from step 1,
/// `parents` from the tree (core::link_children; kNoParent at the root).
BVHF_HD bool collapse_keeps(uint32_t node, const uint32_t* parents, const uint32_t* count, const uint8_t* collapse,
                            uint32_t max_leaf) {
    for (uint32_t p = parents[node]; p != kNoParent && count[p] <= max_leaf; p = parents[p]) {
        if (collapse[p]) return false;
    }
    return true;
}

/// Step 3 for a node that becomes a leaf: emit(j, slot) for the j-th triangle under it, left to
/// right; returns how many. A leaf of the source tree keeps its slots however many they are (an
/// SAH tree's leaves may exceed max_leaf); an inner node collapses only over at most max_leaf <=
/// kMaxCollapseLeaf triangles, so its subtree is less than kMaxCollapseLeaf deep and the walk's
/// stack (the pending right children along the path, and one more) cannot overflow.
template <class Emit>
BVHF_HD uint32_t collapse_for_each_slot(const BvhNode* nodes, uint32_t node, Emit&& emit) {
    uint32_t stack[kMaxCollapseLeaf + 1];
    uint32_t top = 0, count = 0;
    stack[top++] = node;
    while (top > 0) {
        const BvhNode n = nodes[stack[--top]];
        if (n.is_leaf()) {
            for (uint32_t s = 0; s < n.leaf_count(); ++s) emit(count++, n.first_slot() + s);
        } else {
            stack[top++] = n.right();
            stack[top++] = n.left();
        }
    }
    return count;
}

}  // namespace bvhforge::core
