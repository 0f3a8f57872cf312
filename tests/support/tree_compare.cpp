#include "support/tree_compare.h"

#include <algorithm>

namespace bvhf_test {
namespace {

/// Appends node `id` and its subtree in depth-first order; returns the sorted triangle ids under it.
std::vector<uint32_t> walk(const bvhforge::Bvh& bvh, uint32_t id, CanonicalTree& out) {
    const bvhforge::BvhNode& n = bvh.nodes[id];
    const size_t mine = out.sets.size();
    out.sets.emplace_back();
    out.boxes.push_back({n.bounds.lo.x, n.bounds.lo.y, n.bounds.lo.z, n.bounds.hi.x, n.bounds.hi.y, n.bounds.hi.z});
    std::vector<uint32_t> ids;
    if (n.is_leaf()) {
        for (uint32_t s = n.first_slot(); s < n.first_slot() + n.leaf_count(); ++s) ids.push_back(bvh.prim_ids[s]);
    } else {
        ids = walk(bvh, n.left(), out);
        const std::vector<uint32_t> right = walk(bvh, n.right(), out);
        ids.insert(ids.end(), right.begin(), right.end());
    }
    std::sort(ids.begin(), ids.end());
    out.sets[mine] = ids;
    return ids;
}

}  // namespace

CanonicalTree canonical(const bvhforge::Bvh& bvh) {
    CanonicalTree out;
    if (!bvh.nodes.empty()) walk(bvh, 0, out);
    return out;
}

}  // namespace bvhf_test
