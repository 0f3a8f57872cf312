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
// exactly 16 remain cost more time than it gained SAH: docs/performance.md, rounds 4-5.)
// The pair key, the nearest-neighbour rule and the node numbering below are shared by the warp
// kernel (which evaluates each pair once, by shuffles) and the CPU twin, so both make the same
// decisions and number the nodes alike.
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
/// hi): the surface area of the merged box as float bits (areas are >= 0, so their bits sort as
/// the areas do; a NaN area, from a degenerate box, sorts at or above +inf), then the lanes.
/// The default, 32 bits, is HIPRT's form: the lanes replace the area's 10 lowest bits (13 mantissa
/// bits kept). It halves the key shuffles of the 64-bit form (all the area's bits, then the lanes),
/// which the GPU benchmark can still select (`bench --hploc-kernel key64`; the two compared in
/// docs/performance.md, round 8). The box is always merged lower-first, so the pair has one key
/// whichever lane evaluates it (the GPU evaluates each pair once and shares it by shuffle). Keys of
/// different pairs never tie (their lanes differ), and the globally smallest key is the best choice
/// of both its lanes, so every round of merging merges at least that pair and the loop cannot
/// livelock (a key symmetric in the pair: Meister and Bittner 2018 in docs/papers.md).
template <class Key = uint32_t>
BVHF_HD Key ploc_pair_key(const Aabb& lower, const Aabb& higher, uint32_t lo, uint32_t hi) {
    const float area = surface_area(merge(lower, higher));
    if constexpr (sizeof(Key) == 8) {
        return (static_cast<uint64_t>(float_bits(area)) << 32) | (lo << 8) | hi;
    } else {
        return (float_bits(area) & ~0x3FFu) | (lo << 5) | hi;
    }
}

/// The other lane of the pair that `key` names, seen from `lane` (one of its two lanes).
template <class Key>
BVHF_HD uint32_t ploc_key_partner(Key key, uint32_t lane) {
    const uint32_t lo = sizeof(Key) == 8 ? static_cast<uint32_t>(key >> 8) & 0xFFu : static_cast<uint32_t>(key >> 5) & 31u;
    const uint32_t hi = sizeof(Key) == 8 ? static_cast<uint32_t>(key) & 0xFFu : static_cast<uint32_t>(key) & 31u;
    return lo == lane ? hi : lo;
}

/// Nearest neighbour of `lane` among the n clusters in `boxes`, within kHplocRadius lanes (the
/// CPU's form; the warp computes the same minimum with shuffles).
template <class Key = uint32_t>
BVHF_HD uint32_t ploc_nearest(const Aabb* boxes, uint32_t n, uint32_t lane) {
    constexpr Key kNone = ~Key(0);  // above every key: lo < hi, so the lane bits are never all ones
    Key best = kNone;
    for (uint32_t d = 1; d <= kHplocRadius; ++d) {
        if (lane >= d) {
            const Key key = ploc_pair_key<Key>(boxes[lane - d], boxes[lane], lane - d, lane);
            best = key < best ? key : best;
        }
        if (lane + d < n) {
            const Key key = ploc_pair_key<Key>(boxes[lane], boxes[lane + d], lane, lane + d);
            best = key < best ? key : best;
        }
    }
    return best == kNone ? lane : ploc_key_partner(best, lane);
}

/// Node ids without a counter. The internal node ids 0..N-2 are the split boundaries (boundary b
/// lies between sorted positions b and b + 1), and the range [L, R] owns boundaries L..R-1: one id
/// for each merge that can happen inside it. Boundary 0 is kept for the root, the last merge of
/// all. A range that still holds c clusters has used all but c - 1 of its ids (c - 2 when L = 0),
/// and hands those on with its clusters; a parent's free ids are its children's plus its own
/// boundary. So every merge takes an id that no other warp can take, with no atomic in the merge
/// loop, and the numbering does not depend on the order in which warps run (in place of the
/// paper's atomic counter that every warp shares: `--hploc-kernel shared-counter`, compared in
/// docs/performance.md, round 8).
inline constexpr uint32_t kHplocFreeSlots = kHplocThreshold - 1;  // free ids a merged range keeps

/// True when the range [begin, end] was merged, so that its lists are stored at position begin;
/// a smaller range still holds its primitives as leaves.
BVHF_HD bool hploc_was_merged(uint32_t begin, uint32_t end) { return end - begin + 1 > kHplocThreshold; }

/// Free id k of a range that was never merged: its boundaries, boundary 0 excepted.
BVHF_HD uint32_t hploc_unmerged_free_id(uint32_t begin, uint32_t end, uint32_t k) {
    const uint32_t first = begin == 0 ? 1u : begin;
    return first + k < end ? first + k : kHplocInvalid;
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
