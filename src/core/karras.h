// Karras 2012, "Maximizing Parallelism in the Construction of BVHs, Octrees, and k-d Trees"
// (HPG 2012), section 4: the binary radix tree over sorted Morton codes, one internal node at a
// time, with no dependency between nodes.
//
// Numbering (docs/conventions.md, "The course's BVH layout"): N leaves, internal nodes 0..N-2 with the root
// at 0, leaf k at node N-1+k. Internal node i covers a key range that starts or ends at i.
#pragma once

#include <cstdint>

#include "core/math/fp.h"

namespace bvhforge::core {

/// delta(i, j) of Karras 2012 section 4: the length of the common prefix of codes i and j, or -1
/// when j is outside [0, n). Equal codes fall back to the indices: bits(Code) + clz(i ^ j),
/// equivalent to appending the index to every key (Karras 2012 section 4, last paragraph).
template <class Code>
BVHF_HD int karras_delta(const Code* codes, int64_t n, int64_t i, int64_t j) {
    if (j < 0 || j >= n) return -1;
    const Code ci = codes[i];
    const Code cj = codes[j];
    if (ci == cj) {
        const uint32_t x = static_cast<uint32_t>(i) ^ static_cast<uint32_t>(j);
        return static_cast<int>(8 * sizeof(Code)) + clz32(x);
    }
    if constexpr (sizeof(Code) == 4) {
        return clz32(static_cast<uint32_t>(ci ^ cj));
    } else {
        return clz64(static_cast<unsigned long long>(ci ^ cj));
    }
}

/// Key range [first, last] covered by internal node i, its split gamma (the left child covers
/// [first, gamma]) and the node indices of both children.
struct KarrasNode {
    uint32_t first, last, split;
    uint32_t left, right;
};

/// Karras 2012 Figure 4, for internal node i of a tree over n >= 2 sorted codes.
template <class Code>
BVHF_HD KarrasNode karras_node(const Code* codes, uint32_t n_leaves, uint32_t node) {
    const int64_t n = n_leaves;
    const int64_t i = node;
    // Direction of the range: toward the neighbour sharing the longer prefix (Fig. 4, line 3).
    const int d = karras_delta(codes, n, i, i + 1) - karras_delta(codes, n, i, i - 1) > 0 ? 1 : -1;
    // Upper bound for the range length by doubling (lines 5-8).
    const int delta_min = karras_delta(codes, n, i, i - d);
    int64_t l_max = 2;
    while (karras_delta(codes, n, i, i + l_max * d) > delta_min) l_max *= 2;
    // Exact length by binary search (lines 10-14).
    int64_t l = 0;
    for (int64_t t = l_max / 2; t >= 1; t /= 2) {
        if (karras_delta(codes, n, i, i + (l + t) * d) > delta_min) l += t;
    }
    const int64_t j = i + l * d;
    // Split: the highest differing bit inside the range, by binary search (lines 16-23).
    const int delta_node = karras_delta(codes, n, i, j);
    int64_t s = 0;
    for (int64_t div = 2;; div *= 2) {
        const int64_t t = (l + div - 1) / div;  // ceil(l / div)
        if (karras_delta(codes, n, i, i + (s + t) * d) > delta_node) s += t;
        if (t == 1) break;
    }
    const int64_t gamma = i + s * d + (d < 0 ? -1 : 0);
    KarrasNode out;
    out.first = static_cast<uint32_t>(i < j ? i : j);
    out.last = static_cast<uint32_t>(i < j ? j : i);
    out.split = static_cast<uint32_t>(gamma);
    // Children (lines 25-27): a child covering a single key is a leaf.
    const uint32_t leaf_base = n_leaves - 1;
    out.left = out.first == out.split ? leaf_base + out.split : out.split;
    out.right = out.last == out.split + 1 ? leaf_base + out.split + 1 : out.split + 1;
    return out;
}

}  // namespace bvhforge::core
