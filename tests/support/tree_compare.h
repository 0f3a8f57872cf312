// Comparing trees whose internal nodes are numbered differently (H-PLOC on CPU and GPU).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "bvhforge/bvh.h"
#include "core/tree.h"

namespace bvhf_test {

/// A tree without its numbering: in a depth-first walk (left child first), every node's box and
/// the sorted ids of the triangles under it.
struct CanonicalTree {
    std::vector<std::vector<uint32_t>> sets;
    std::vector<std::array<float, 6>> boxes;
};

CanonicalTree canonical(const bvhforge::Bvh& bvh);

}  // namespace bvhf_test
