// H-PLOC (Benthin, Meister, Barczak, Mehalwal, Tsakok, Kensler, "H-PLOC: Hierarchical Parallel
// Locally-Ordered Clustering for Bounding Volume Hierarchy Construction", HPG 2024): the
// per-element pieces shared by the warp kernel and its CPU twin.
//
// Every primitive starts as a cluster and climbs the LBVH implied by the sorted Morton codes
// bottom-up (Apetrei 2014's single pass: a node's parent is the neighbouring split boundary with
// the longer common prefix, met through an atomic exchange of range ends). Once a node's range
// holds more than kHplocThreshold primitives, the warp runs PLOC (Meister and Bittner 2018) on its
// children's clusters (at most 2 x 16 = 32, one per lane): nearest neighbours by the surface area
// of the merged box within kHplocRadius lanes, mutual pairs merge, survivors are compacted in
// order, until at most 16 clusters are left (1 at the root). (Capping the last round so that
// exactly 16 remain, which lets one atomic number a node's merges, made the kernel 7% slower on
// dragon9 for 0.4% lower SAH: H100, 2026-12-13.) The pair key and nearest-neighbour rule below
// are shared by the warp kernel (which evaluates each pair once, by shuffles) and the CPU twin,
// so both make the same decisions.
#pragma once

#include <cstdint>

#include "core/math/vec.h"

namespace bvhforge::core {

inline constexpr uint32_t kHplocWarp = 32;       // lanes of a warp
inline constexpr uint32_t kHplocThreshold = 16;  // half a warp: merge once a range exceeds it
inline constexpr uint32_t kHplocRadius = 8;      // nearest-neighbour search radius (HIPRT, NexusBVH)
inline constexpr uint32_t kHplocInvalid = 0xFFFFFFFFu;

/// Apetrei 2014 / H-PLOC section 3: true when the node over sorted range [L, R] is the left
/// child of the split boundary R (and false when it is the right child of boundary L - 1):
/// merge toward the neighbour whose keys differ less. Keys are (code, index), so equal codes
/// are told apart by the index and differences compare as (code xor, index xor).
template <class Code>
BVHF_HD bool hploc_parent_is_right(const Code* codes, uint32_t n, uint32_t L, uint32_t R) {
    if (L == 0) return true;
    if (R == n - 1) return false;
    const Code right = codes[R] ^ codes[R + 1];
    const Code left = codes[L - 1] ^ codes[L];
    if (right != left) return right < left;
    // Equal code differences (both zero, or equal): the index differences decide.
    return (R ^ (R + 1)) < ((L - 1) ^ L);
}

/// The key of the candidate pair of lanes lo < hi with boxes `lower` (lane lo) and `higher` (lane
/// hi): surface area of the merged box (as ordered bits; a NaN sorts above +inf), then the lanes.
/// The box is always merged lower-first, so the pair has one key whichever lane evaluates it (the
/// GPU evaluates each pair once and shares it by shuffle). Equal areas (duplicated boxes) never
/// tie, and the globally smallest key is the best choice of both its lanes, so every round of
/// merging merges at least that pair and the loop cannot livelock (algorithms.md 1.9).
BVHF_HD uint64_t ploc_pair_key(const Aabb& lower, const Aabb& higher, uint32_t lo, uint32_t hi) {
    const float area = surface_area(merge(lower, higher));
    return (static_cast<uint64_t>(float_bits(area)) << 32) | (lo << 8) | hi;
}

/// The other lane of the pair that `key` names, seen from `lane` (one of its two lanes).
BVHF_HD uint32_t ploc_key_partner(uint64_t key, uint32_t lane) {
    const uint32_t lo = static_cast<uint32_t>(key >> 8) & 0xFFu, hi = static_cast<uint32_t>(key) & 0xFFu;
    return lo == lane ? hi : lo;
}

/// Nearest neighbour of `lane` among the n clusters in `boxes`, within kHplocRadius lanes (the
/// CPU's form; the warp computes the same minimum with shuffles).
BVHF_HD uint32_t ploc_nearest(const Aabb* boxes, uint32_t n, uint32_t lane) {
    uint64_t best = ~0ull;
    for (uint32_t d = 1; d <= kHplocRadius; ++d) {
        if (lane >= d) {
            const uint64_t key = ploc_pair_key(boxes[lane - d], boxes[lane], lane - d, lane);
            best = key < best ? key : best;
        }
        if (lane + d < n) {
            const uint64_t key = ploc_pair_key(boxes[lane], boxes[lane + d], lane, lane + d);
            best = key < best ? key : best;
        }
    }
    return best == ~0ull ? lane : ploc_key_partner(best, lane);
}

/// Clusters a node gets from its children: the left child's from cluster list position L, the
/// right child's from `split`. A child over at most kHplocThreshold primitives still holds its
/// leaves there; a larger one holds at most kHplocThreshold clusters, padded with kHplocInvalid.
struct HplocWindow {
    uint32_t left_begin, left_max;    // cluster list positions of the left child's clusters
    uint32_t right_begin, right_max;  // and of the right child's
};

BVHF_HD HplocWindow hploc_window(uint32_t L, uint32_t R, uint32_t split) {
    const uint32_t left_size = split - L, right_size = R - split + 1;
    return HplocWindow{L, left_size < kHplocThreshold ? left_size : kHplocThreshold, split,
                       right_size < kHplocThreshold ? right_size : kHplocThreshold};
}

}  // namespace bvhforge::core
