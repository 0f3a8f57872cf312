// Bit tricks on 32-bit words, the same on host and device (the traversal's hit masks, the treelet
// programme's subsets of leaves, the AO passes' seeds, the procedural scene's lattice).
#pragma once

#include <cstdint>

#include "bvhforge/config.h"

namespace bvhforge::core {

/// Index of the lowest set bit (x != 0).
BVHF_HD uint32_t lowest_bit_index(uint32_t x) {
#if BVHF_DEVICE_PASS
    return static_cast<uint32_t>(__ffs(static_cast<int>(x)) - 1);
#else
    return static_cast<uint32_t>(__builtin_ctz(x));
#endif
}

/// Number of set bits.
BVHF_HD uint32_t bit_count(uint32_t x) {
#if BVHF_DEVICE_PASS
    return static_cast<uint32_t>(__popc(x));
#else
    return static_cast<uint32_t>(__builtin_popcount(x));
#endif
}

/// A 32-bit integer hash with low bias (Wellons' "lowbias32", 2018): every input bit reaches every
/// output bit.
BVHF_HD uint32_t lowbias32(uint32_t x) {
    x ^= x >> 16;
    x *= 0x7feb352du;
    x ^= x >> 15;
    x *= 0x846ca68bu;
    x ^= x >> 16;
    return x;
}

}  // namespace bvhforge::core
