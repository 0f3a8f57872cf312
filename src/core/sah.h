// Binned SAH split search (Wald, "On fast Construction of SAH-based Bounding Volume
// Hierarchies", IRT 2007, section 3): centroids are binned per axis, and a sweep over the bin
// boundaries evaluates A_L * N_L + A_R * N_R for each.
#pragma once

#include <cstdint>

#include "core/layout.h"
#include "core/math/vec.h"

namespace bvhforge::core {

/// The SAH cost's term of one node of a finished tree, before the division by the root's area
/// (bvh.h, kSahCostInternal and kSahCostTriangle): C_i * A for an inner node, C_t * A * T for a
/// leaf of T triangles. bvh_stats and the GPU's reduction (refit_gpu.cu) both sum it.
BVHF_HD double sah_term(const BvhNode& n) {
    const double area = surface_area(n.bounds);
    return n.is_leaf() ? kSahCostTriangle * area * n.leaf_count() : kSahCostInternal * area;
}

/// SAH leaf termination, relative to the node's area A: a node of n triangles is cheaper as a leaf
/// where C_t * n <= C_i + C_t * split_cost / A, split_cost being A_L * N_L + A_R * N_R of its best
/// split (+inf: none found, so a leaf); a node of zero area is priced as if its split halved it.
BVHF_HD bool sah_prefers_leaf(uint32_t n, double area, double split_cost) {
    if (!(split_cost < bits_float(0x7f800000u))) return true;
    const double split = area > 0.0 ? kSahCostInternal + kSahCostTriangle * split_cost / area
                                    : kSahCostInternal + kSahCostTriangle * 0.5 * n;
    return kSahCostTriangle * n <= split;
}

inline constexpr uint32_t kMaxSahBins = 64;

struct SahBin {
    Aabb bounds;
    uint32_t count;
};

/// Bin of centroid coordinate c on an axis with centroid range [lo, lo + extent), K bins:
/// floor(K * (c - lo) / extent), clamped to K - 1 (Wald 2007, eq. 2).
BVHF_HD uint32_t sah_bin_index(float c, float lo, float scale, uint32_t bins) {
    const int b = static_cast<int>((c - lo) * scale);
    return b < 0 ? 0u : (static_cast<uint32_t>(b) >= bins ? bins - 1 : static_cast<uint32_t>(b));
}

/// Result of the sweep over one axis: split after bin `split_bin`, cost A_L*N_L + A_R*N_R.
struct SahSplit {
    float cost;
    uint32_t split_bin;  ///< left side holds bins [0, split_bin]
    uint32_t left_count;
};

/// Sweeps `bins` (count K) and returns the cheapest boundary; cost is +inf when every
/// primitive is in one bin. `right_area` is scratch of K floats.
BVHF_HD SahSplit sah_sweep(const SahBin* bins, uint32_t K, float* right_area, uint32_t* right_count) {
    Aabb acc = empty_aabb();
    uint32_t count = 0;
    for (uint32_t b = K - 1; b > 0; --b) {
        acc = merge(acc, bins[b].bounds);
        count += bins[b].count;
        right_area[b] = surface_area(acc);
        right_count[b] = count;
    }
    SahSplit best{bits_float(0x7f800000u), 0, 0};
    acc = empty_aabb();
    count = 0;
    for (uint32_t b = 0; b + 1 < K; ++b) {
        acc = merge(acc, bins[b].bounds);
        count += bins[b].count;
        if (count == 0 || right_count[b + 1] == 0) continue;
        const float cost = surface_area(acc) * static_cast<float>(count) +
                           right_area[b + 1] * static_cast<float>(right_count[b + 1]);
        if (cost < best.cost) best = SahSplit{cost, b, count};
    }
    return best;
}

}  // namespace bvhforge::core
