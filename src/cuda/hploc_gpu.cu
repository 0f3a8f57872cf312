// H-PLOC (Benthin et al. 2024, "H-PLOC: Hierarchical Parallel Locally-Ordered Clustering for
// Bounding Volume Hierarchy Construction") in one kernel after the shared phases of build_gpu.cu:
// one thread per leaf climbs the implicit LBVH of the sorted codes (Apetrei 2014's parent choice,
// core::hploc_parent_is_right), and where a node's range holds more than kHplocThreshold clusters
// the whole warp merges them by PLOC's nearest-neighbour rule (core/hploc.h). The CPU twin
// (src/cpu/hploc_cpu.cpp) gives the same tree, node for node, with the standard kernel.
#include <cuda/atomic>

#include <type_traits>

#include "core/hploc.h"
#include "core/trace_layout.h"
#include "cuda/builders_gpu.h"
#include "cuda/launch.h"

namespace bvhforge::cuda {
namespace {

constexpr unsigned kFullMask = 0xFFFFFFFFu;

/// A cluster as a child node for make_trace_node: leaves are nodes N-1.. (one triangle each).
__device__ __forceinline__ BvhNode cluster_as_child(Aabb box, uint32_t c, uint32_t n) {
    return c >= n - 1 ? BvhNode{box, c - (n - 1), kLeafFlag | 1u} : BvhNode{box, 0u, 0u};
}

__device__ __forceinline__ Aabb load_box_cg(const BvhNode* nodes, uint32_t c) {
    const float4* p = reinterpret_cast<const float4*>(nodes + c);
    const float4 a = __ldcg(p);
    const float2 b = __ldcg(reinterpret_cast<const float2*>(p + 1));
    return Aabb{{a.x, a.y, a.z}, {a.w, b.x, b.y}};
}

/// A cluster a merged range hands to its parent, stored at the range's first sorted positions:
/// box, node id and subtree height in 32 bytes, so the parent's lanes load their clusters in two
/// coalesced 16-byte loads each (loading each cluster's box and height from its node instead, at
/// scattered addresses, left the kernel L2-bound with half the sectors wasted: docs/performance.md,
/// "H-PLOC, third version").
struct alignas(16) HplocCluster {
    float lo_x, lo_y, lo_z, hi_x;
    float hi_y, hi_z;
    uint32_t id, height;
};

__device__ __forceinline__ void load_cluster(const HplocCluster* p, Aabb& box, uint32_t& id, uint32_t& height) {
    const float4 a = __ldcg(reinterpret_cast<const float4*>(p));
    const uint4 b = __ldcg(reinterpret_cast<const uint4*>(p) + 1);
    box = Aabb{{a.x, a.y, a.z}, {a.w, __uint_as_float(b.x), __uint_as_float(b.y)}};
    id = b.z;
    height = b.w;
}

__device__ __forceinline__ void store_cluster(HplocCluster* p, const Aabb& box, uint32_t id, uint32_t height) {
    __stcg(reinterpret_cast<float4*>(p), make_float4(box.lo.x, box.lo.y, box.lo.z, box.hi.x));
    __stcg(reinterpret_cast<uint4*>(p) + 1, make_uint4(__float_as_uint(box.hi.y), __float_as_uint(box.hi.z), id, height));
}

__device__ __forceinline__ uint32_t exchange_acq_rel(uint32_t* slot, uint32_t value) {
    ::cuda::atomic_ref<uint32_t, ::cuda::thread_scope_device> ref(*slot);
    return ref.exchange(value, ::cuda::memory_order_acq_rel);
}

__device__ __forceinline__ Aabb shfl_box(const Aabb& b, uint32_t src) {
    return Aabb{{__shfl_sync(kFullMask, b.lo.x, src), __shfl_sync(kFullMask, b.lo.y, src), __shfl_sync(kFullMask, b.lo.z, src)},
                {__shfl_sync(kFullMask, b.hi.x, src), __shfl_sync(kFullMask, b.hi.y, src), __shfl_sync(kFullMask, b.hi.z, src)}};
}
__device__ __forceinline__ Aabb shfl_down_box(const Aabb& b, uint32_t d) {
    return Aabb{{__shfl_down_sync(kFullMask, b.lo.x, d), __shfl_down_sync(kFullMask, b.lo.y, d),
                 __shfl_down_sync(kFullMask, b.lo.z, d)},
                {__shfl_down_sync(kFullMask, b.hi.x, d), __shfl_down_sync(kFullMask, b.hi.y, d),
                 __shfl_down_sync(kFullMask, b.hi.z, d)}};
}

/// Per-warp staging for the survivors' compaction, structure of arrays (no bank conflicts).
struct HplocWarpStage {
    float box[6][32];
    uint32_t id[32];
    uint32_t height[32];
};

/// Nearest neighbour of every lane < count (core::ploc_nearest's result): each pair (l, l + d) is
/// evaluated once, by the lower lane, and its key handed to the higher one by shuffle.
template <class Key>
__device__ __forceinline__ uint32_t warp_nearest(const Aabb& box, uint32_t lane, uint32_t count) {
    constexpr Key kNone = ~Key(0);
    Key best = kNone;
#pragma unroll
    for (uint32_t d = 1; d <= core::kHplocRadius; ++d) {
        const Aabb other = shfl_down_box(box, d);
        const Key key = lane + d < count ? core::ploc_pair_key<Key>(box, other, lane, lane + d) : kNone;
        const Key from_below = __shfl_up_sync(kFullMask, key, d);
        best = min(best, key);
        if (lane >= d) best = min(best, from_below);
    }
    return best == kNone ? lane : core::ploc_key_partner(best, lane);
}

/// The kernel variants of the comparison benchmark (bvhforge::HplocKernel) each differ from
/// `standard` in one respect; docs/performance.md has their times.
template <HplocKernel kVariant>
inline constexpr uint32_t kHplocBlockFor = kVariant == HplocKernel::block256 ? 256u : 64u;

/// Free node ids of the child [begin, end] at k < kHplocFreeSlots (core::hploc_was_merged).
__device__ __forceinline__ uint32_t child_free_id(uint32_t begin, uint32_t end, uint32_t k, const uint32_t* free_idx) {
    if (k >= core::kHplocFreeSlots) return core::kHplocInvalid;
    return core::hploc_was_merged(begin, end) ? __ldcg(free_idx + begin + k) : core::hploc_unmerged_free_id(begin, end, k);
}

/// Warp-wide PLOC over the clusters of node [L, R] split at `split`, down to `target` clusters,
/// written back as HplocClusters at clusters[L ...] and the unused node ids at free_idx[L ...].
/// Every lane of the warp calls it with the same arguments. Lanes 0-15 fetch the left child's
/// clusters, lanes 16-31 the right child's (a child of at most 16 primitives still holds its
/// leaves); the clusters and the free ids then live in registers, and only the compaction of the
/// survivors goes through shared memory. The caller fences before the next exchange publishes
/// what was written here.
template <HplocKernel kVariant>
__device__ void hploc_merge_warp(uint32_t L, uint32_t R, uint32_t split, uint32_t target, uint32_t n,
                                 BvhNode* nodes, TraceNode* trace, HplocCluster* clusters, uint32_t* free_idx,
                                 uint32_t* state, HplocWarpStage& stage) {
    using core::kHplocInvalid;
    const uint32_t lane = threadIdx.x & 31u;
    const uint32_t lanes_below = (1u << lane) - 1u;
    const uint32_t k = lane & 15u;
    const uint32_t begin = lane < 16 ? L : split, end = lane < 16 ? split - 1 : R;
    uint32_t c = kHplocInvalid, height = 0;
    Aabb box = core::empty_aabb();
    if (core::hploc_was_merged(begin, end)) {
        load_cluster(clusters + begin + k, box, c, height);
    } else if (begin + k <= end) {
        c = n - 1 + begin + k;
        box = load_box_cg(nodes, c);
    }
    const uint32_t valid = __ballot_sync(kFullMask, c != kHplocInvalid);  // a prefix of each half
    const uint32_t left_count = __popc(valid & 0xFFFFu), right_count = __popc(valid >> 16);
    uint32_t count = left_count + right_count;
    {  // the right child's clusters move down to follow the left child's
        const uint32_t src = lane < left_count ? lane : (16 + lane - left_count) & 31u;
        c = __shfl_sync(kFullMask, c, src);
        height = __shfl_sync(kFullMask, height, src);
        box = shfl_box(box, src);
        if (lane >= count) {
            c = kHplocInvalid;
            height = 0;
            box = core::empty_aabb();
        }
    }
    // Free ids: the left child's, this node's own boundary (unless it is 0, the root's), the right
    // child's, packed into lanes 0.. (core::kHplocFreeSlots).
    uint32_t free_id = kHplocInvalid, free_count = 0, used = 0;
    if constexpr (kVariant != HplocKernel::shared_counter) {
        const uint32_t loaded = child_free_id(begin, end, k, free_idx);
        const uint32_t loaded_mask = __ballot_sync(kFullMask, loaded != kHplocInvalid);
        const uint32_t left_free = __popc(loaded_mask & 0xFFFFu), right_free = __popc(loaded_mask >> 16);
        const uint32_t own = split - 1 != 0 ? 1u : 0u;
        const uint32_t src = lane < left_free ? lane : (16 + lane - left_free - own) & 31u;
        const uint32_t moved = __shfl_sync(kFullMask, loaded, src);
        free_count = left_free + own + right_free;
        free_id = lane < left_free ? moved : own && lane == left_free ? split - 1 : lane < free_count ? moved : kHplocInvalid;
    }

    while (count > target) {
        using Key = std::conditional_t<kVariant == HplocKernel::key64, uint64_t, uint32_t>;
        const uint32_t nearest = warp_nearest<Key>(box, lane, count);  // lanes >= count get themselves
        const uint32_t nearest_of_nearest = __shfl_sync(kFullMask, nearest, nearest & 31u);  // every lane
        const bool mutual = lane < count && nearest_of_nearest == lane;
        const bool merging = mutual && lane < nearest;  // a mutual pair merges at its lower lane
        const uint32_t merge_mask = __ballot_sync(kFullMask, merging);
        const uint32_t rank = __popc(merge_mask & lanes_below);
        uint32_t id = 0;
        if constexpr (kVariant == HplocKernel::shared_counter) {
            uint32_t base = 0;
            if (lane == 0) base = atomicAdd(state + 0, __popc(merge_mask));
            id = n - 2 - (__shfl_sync(kFullMask, base, 0) + rank);
        } else {
            // The merges take the free ids in order; the very last (the root's) takes id 0.
            const uint32_t take = __shfl_sync(kFullMask, free_id, (used + rank) & 31u);
            id = used + rank < free_count ? take : 0u;
            used += __popc(merge_mask);
        }
        const uint32_t partner = __shfl_sync(kFullMask, c, nearest & 31u);
        const uint32_t partner_height = __shfl_sync(kFullMask, height, nearest & 31u);
        const Aabb other = shfl_box(box, nearest & 31u);
        if (merging) {
            const Aabb merged = core::merge(box, other);
            nodes[id] = BvhNode{merged, c, partner};
            if (trace) trace[id] = core::make_trace_node(cluster_as_child(box, c, n), c, cluster_as_child(other, partner, n), partner);
            height = max(height, partner_height) + 1;
            if (id == 0) state[1] = height;  // the root's height bounds the traversal stack
            c = id;
            box = merged;
        }
        const bool survive = lane < count && (merging || !mutual);  // the upper lane of a pair is absorbed
        const uint32_t survive_mask = __ballot_sync(kFullMask, survive);
        if (survive) {
            const uint32_t dst = __popc(survive_mask & lanes_below);
            stage.id[dst] = c;
            stage.height[dst] = height;
            stage.box[0][dst] = box.lo.x;
            stage.box[1][dst] = box.lo.y;
            stage.box[2][dst] = box.lo.z;
            stage.box[3][dst] = box.hi.x;
            stage.box[4][dst] = box.hi.y;
            stage.box[5][dst] = box.hi.z;
        }
        __syncwarp();
        count = __popc(survive_mask);
        if (lane < count) {
            c = stage.id[lane];
            height = stage.height[lane];
            box = Aabb{{stage.box[0][lane], stage.box[1][lane], stage.box[2][lane]},
                       {stage.box[3][lane], stage.box[4][lane], stage.box[5][lane]}};
        } else {
            c = kHplocInvalid;
            height = 0;
            box = core::empty_aabb();
        }
        __syncwarp();  // every lane has read the stage before the next round writes it
    }
    if (lane < core::kHplocThreshold && L + lane <= R) store_cluster(clusters + L + lane, box, c, height);
    if constexpr (kVariant != HplocKernel::shared_counter) {
        const uint32_t rest = __shfl_sync(kFullMask, free_id, (lane + used) & 31u);  // the ids not taken
        if (lane < core::kHplocFreeSlots && L + lane <= R) {
            __stcg(free_idx + L + lane, lane + used < free_count ? rest : kHplocInvalid);
        }
    }
}

/// state[0]: the counter of the `counter` variant; state[1]: the root's height.
template <class Code, HplocKernel kVariant>
__global__ void __launch_bounds__(kHplocBlockFor<kVariant>) hploc_kernel(const Code* codes, uint32_t n, BvhNode* nodes,
                                                                         TraceNode* trace, uint32_t* parent_slot,
                                                                         HplocCluster* clusters, uint32_t* free_idx,
                                                                         uint32_t* state) {
    __shared__ HplocWarpStage s_stage[kHplocBlockFor<kVariant> / 32];
    HplocWarpStage& stage = s_stage[threadIdx.x / 32];
    const uint32_t i = blockIdx.x * kHplocBlockFor<kVariant> + threadIdx.x;
    uint32_t L = i, R = i, split = 0;
    bool active = i < n;
    while (__any_sync(kFullMask, active)) {
        if (active) {
            // Meet the sibling at the parent: deposit our far end, receive theirs (H-PLOC Alg. 1).
            if (core::hploc_parent_is_right(codes, n, L, R)) {
                const uint32_t prev = exchange_acq_rel(parent_slot + R, L);
                if (prev == core::kHplocInvalid) {
                    active = false;
                } else {
                    split = R + 1;
                    R = prev;
                }
            } else {
                const uint32_t prev = exchange_acq_rel(parent_slot + L - 1, R);
                if (prev == core::kHplocInvalid) {
                    active = false;
                } else {
                    split = L;
                    L = prev;
                }
            }
        }
        const uint32_t size = R - L + 1;
        const bool root = active && size == n;
        uint32_t mask = __ballot_sync(kFullMask, active && (size > core::kHplocThreshold || root));
        const bool merged_any = mask != 0;
        // The lane whose exchange met the sibling acquired what the sibling's warp published; the
        // barrier orders that before the other lanes' loads of it in the merge.
        if (merged_any) __syncwarp();
        while (mask) {
            const uint32_t b = __ffs(mask) - 1;
            mask &= mask - 1;
            const uint32_t bL = __shfl_sync(kFullMask, L, b), bR = __shfl_sync(kFullMask, R, b);
            const uint32_t bsplit = __shfl_sync(kFullMask, split, b);
            const bool broot = __shfl_sync(kFullMask, root ? 1u : 0u, b) != 0;
            hploc_merge_warp<kVariant>(bL, bR, bsplit, broot ? 1u : core::kHplocThreshold, n, nodes, trace, clusters,
                                       free_idx, state, stage);
        }
        // Nodes, trace nodes, clusters and free ids written by any lane of the warp, before the
        // next exchange hands them to another warp.
        if (merged_any) {
            __threadfence();
            __syncwarp();
        }
        if (root) active = false;
    }
}

template <class Code, HplocKernel kVariant>
void launch_hploc(cudaStream_t st, const Code* codes, uint32_t n, BvhNode* nodes, TraceNode* trace,
                  uint32_t* parent_slot, HplocCluster* clusters, uint32_t* free_idx, uint32_t* state) {
    constexpr uint32_t block = kHplocBlockFor<kVariant>;
    launch("hploc", blocks_for(n, block), block, st, hploc_kernel<Code, kVariant>, codes, n, nodes, trace, parent_slot,
           clusters, free_idx, state);
}

template <class Code>
void launch_hploc_variant(cudaStream_t st, HplocKernel variant, const Code* codes, uint32_t n, BvhNode* nodes,
                          TraceNode* trace, uint32_t* parent_slot, HplocCluster* clusters, uint32_t* free_idx,
                          uint32_t* state) {
    switch (variant) {
        case HplocKernel::shared_counter:
            return launch_hploc<Code, HplocKernel::shared_counter>(st, codes, n, nodes, trace, parent_slot, clusters, free_idx, state);
        case HplocKernel::key64:
            return launch_hploc<Code, HplocKernel::key64>(st, codes, n, nodes, trace, parent_slot, clusters, free_idx, state);
        case HplocKernel::block256:
            return launch_hploc<Code, HplocKernel::block256>(st, codes, n, nodes, trace, parent_slot, clusters, free_idx, state);
        default:
            return launch_hploc<Code, HplocKernel::standard>(st, codes, n, nodes, trace, parent_slot, clusters, free_idx, state);
    }
}

}  // namespace

static_assert(sizeof(HplocCluster) == kHplocClusterBytes, "H-PLOC cluster records are 32 bytes");

void hploc_build(cudaStream_t stream, HplocKernel variant, const void* sorted_codes, bool codes64, uint32_t n, BvhNode* nodes,
                 TraceNode* trace, uint32_t* parent_slot, unsigned char* clusters, uint32_t* free_idx, uint32_t* state) {
    auto* records = reinterpret_cast<HplocCluster*>(clusters);
    if (codes64) {
        launch_hploc_variant(stream, variant, static_cast<const uint64_t*>(sorted_codes), n, nodes, trace, parent_slot,
                             records, free_idx, state);
    } else {
        launch_hploc_variant(stream, variant, static_cast<const uint32_t*>(sorted_codes), n, nodes, trace, parent_slot,
                             records, free_idx, state);
    }
}

}  // namespace bvhforge::cuda
