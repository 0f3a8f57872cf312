// The CPU backend's overlap queries (bvhforge/overlap.h).
#pragma once

#include <cstdint>
#include <vector>

#include "bvhforge/overlap.h"
#include "core/tree.h"

namespace bvhforge {

/// Self overlaps of the tree's primitives: every pair i < j whose boxes overlap, once. Each
/// primitive walks up from its leaf and, at every ancestor where it lies on the left, searches
/// only the right sibling's subtree, so every pair is found exactly once, at the two leaves'
/// lowest common ancestor, with no duplicates to remove.
OverlapResult self_overlaps_cpu(const Bvh& bvh, const OverlapOptions& options = {});

/// For each query box, the primitives it overlaps: pairs (query index, primitive id).
OverlapResult query_overlaps_cpu(const Bvh& bvh, const std::vector<Aabb>& queries, const OverlapOptions& options = {});

/// Throws Error when a tree of this depth bound is deeper than the overlap traversal's stack.
void check_overlap_depth(uint32_t depth_bound);

}  // namespace bvhforge
