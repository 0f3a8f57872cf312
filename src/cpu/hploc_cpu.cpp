// CPU twin of the H-PLOC kernel (hploc_kernel in src/cuda/build_gpu.cu): the same climb and the
// same warp-wide PLOC merging, with a warp emulated as 32 lanes run one after another. Warps run
// in parallel (OpenMP) and meet only through atomic exchanges on the parent slots, as on the GPU,
// so the tree is the GPU's up to the numbering of internal nodes (which follows the order of
// allocation).
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <vector>

#include "core/hploc.h"
#include "core/trace_layout.h"
#include "cpu/builders_cpu.h"
#include "cpu/parallel.h"

namespace bvhforge::cpu {
namespace {

using core::kHplocInvalid;
using core::kHplocThreshold;
using core::kHplocWarp;

/// What one climb needs: the sorted codes, the tree being written, the shared work arrays.
template <class Code>
struct HplocState {
    const Code* codes;
    uint32_t n;
    BvhNode* nodes;
    TraceNode* trace;
    uint8_t* heights;
    uint32_t* parent_slot;  // one per split boundary, kHplocInvalid until the first child arrives
    uint32_t* cluster_idx;  // per sorted position: the cluster list of the node starting there
    std::atomic<uint32_t>* counter;
};

/// PLOC over the clusters of the node [L, R] split at `split` until `target` remain; writes them
/// back to cluster_idx[L ...] (padded with kHplocInvalid to kHplocThreshold entries).
template <class Code>
void merge_node(HplocState<Code>& s, uint32_t L, uint32_t R, uint32_t split, uint32_t target) {
    const core::HplocWindow w = core::hploc_window(L, R, split);
    uint32_t ids[kHplocWarp];
    Aabb boxes[kHplocWarp];
    uint32_t count = 0;
    for (uint32_t k = 0; k < w.left_max; ++k) {
        const uint32_t c = std::atomic_ref<uint32_t>(s.cluster_idx[w.left_begin + k]).load(std::memory_order_relaxed);
        if (c != kHplocInvalid) ids[count++] = c;
    }
    for (uint32_t k = 0; k < w.right_max; ++k) {
        const uint32_t c = std::atomic_ref<uint32_t>(s.cluster_idx[w.right_begin + k]).load(std::memory_order_relaxed);
        if (c != kHplocInvalid) ids[count++] = c;
    }
    for (uint32_t l = 0; l < count; ++l) boxes[l] = s.nodes[ids[l]].bounds;

    uint32_t nearest[kHplocWarp];
    while (count > target) {
        for (uint32_t l = 0; l < count; ++l) nearest[l] = core::ploc_nearest(boxes, count, l);
        uint32_t merges = 0;
        for (uint32_t l = 0; l < count; ++l) merges += nearest[nearest[l]] == l && l < nearest[l];
        const uint32_t base = s.counter->fetch_add(merges, std::memory_order_relaxed);
        uint32_t rank = 0, kept = 0;
        for (uint32_t l = 0; l < count; ++l) {
            const bool mutual = nearest[nearest[l]] == l;
            if (mutual && l < nearest[l]) {
                // New node allocated downward from N-2, so the last one, the root, lands at 0.
                const uint32_t id = s.n - 2 - (base + rank++);
                const uint32_t a = ids[l], b = ids[nearest[l]];
                const BvhNode left = s.nodes[a], right = s.nodes[b];
                s.nodes[id] = BvhNode{core::merge(left.bounds, right.bounds), a, b};
                s.trace[id] = core::make_trace_node(left, a, right, b);
                s.heights[id] = static_cast<uint8_t>(std::max(s.heights[a], s.heights[b]) + 1);
                ids[kept] = id;
                boxes[kept++] = s.nodes[id].bounds;
            } else if (!mutual) {
                ids[kept] = ids[l];
                boxes[kept++] = boxes[l];
            }
        }
        count = kept;
    }
    for (uint32_t k = 0; k < kHplocThreshold && L + k <= R; ++k) {
        std::atomic_ref<uint32_t>(s.cluster_idx[L + k]).store(k < count ? ids[k] : kHplocInvalid, std::memory_order_relaxed);
    }
}

/// One emulated warp: lanes climb from leaves first..first+31, iteration by iteration.
template <class Code>
void run_warp(HplocState<Code>& s, uint32_t first) {
    uint32_t L[kHplocWarp], R[kHplocWarp], split[kHplocWarp];
    bool active[kHplocWarp];
    for (uint32_t l = 0; l < kHplocWarp; ++l) {
        L[l] = R[l] = first + l;
        active[l] = first + l < s.n;
    }
    for (;;) {
        bool any = false;
        for (uint32_t l = 0; l < kHplocWarp; ++l) {
            if (!active[l]) continue;
            any = true;
            // Meet the sibling at the parent: deposit our far end, receive theirs.
            if (core::hploc_parent_is_right(s.codes, s.n, L[l], R[l])) {
                const uint32_t prev = std::atomic_ref<uint32_t>(s.parent_slot[R[l]]).exchange(L[l], std::memory_order_acq_rel);
                if (prev == kHplocInvalid) active[l] = false;
                else { split[l] = R[l] + 1; R[l] = prev; }
            } else {
                const uint32_t prev = std::atomic_ref<uint32_t>(s.parent_slot[L[l] - 1]).exchange(R[l], std::memory_order_acq_rel);
                if (prev == kHplocInvalid) active[l] = false;
                else { split[l] = L[l]; L[l] = prev; }
            }
        }
        if (!any) return;
        // The lanes whose node needs merging, lowest first, each with the whole warp.
        for (uint32_t l = 0; l < kHplocWarp; ++l) {
            if (!active[l]) continue;
            const uint32_t size = R[l] - L[l] + 1;
            const bool root = size == s.n;
            if (size > kHplocThreshold || root) merge_node(s, L[l], R[l], split[l], root ? 1 : kHplocThreshold);
            if (root) active[l] = false;
        }
    }
}

template <class Code>
void build_hploc_with(const Mesh& mesh, Bvh& out) {
    const uint32_t n = static_cast<uint32_t>(mesh.triangles.size());
    PhaseTimer timer(out.phases);
    std::vector<Code> codes;
    std::vector<uint32_t> ids;
    morton_order(mesh, timer, codes, ids);  // bounds, morton, sort
    make_sorted_leaves(mesh, std::move(ids), out);
    out.trace.resize(n > 1 ? n - 1 : 1);
    std::vector<uint8_t> heights(out.nodes.size(), 0);
    timer.end("leaves");
    if (n == 1) {
        out.trace[0] = core::make_single_leaf_trace(out.nodes[0]);
        out.depth_bound = 0;
        timer.end("hploc");
        return;
    }
    std::vector<uint32_t> parent_slot(n - 1, kHplocInvalid);
    std::vector<uint32_t> cluster_idx(n);
    for (uint32_t k = 0; k < n; ++k) cluster_idx[k] = n - 1 + k;
    std::atomic<uint32_t> counter{0};
    HplocState<Code> state{codes.data(), n, out.nodes.data(), out.trace.data(), heights.data(),
                           parent_slot.data(), cluster_idx.data(), &counter};
    const int64_t warps = (int64_t(n) + kHplocWarp - 1) / kHplocWarp;
#pragma omp parallel for schedule(dynamic, 64) if (n > kMinParallelWork)
    for (int64_t w = 0; w < warps; ++w) run_warp(state, static_cast<uint32_t>(w * kHplocWarp));
    out.depth_bound = heights[0];
    timer.end("hploc");
}

}  // namespace

void build_hploc(const Mesh& mesh, const BuildOptions& options, Bvh& out) {
    if (options.morton == MortonBits::bits30) build_hploc_with<uint32_t>(mesh, out);
    else build_hploc_with<uint64_t>(mesh, out);
}

}  // namespace bvhforge::cpu
