// GPU builds. LBVH (Karras 2012) in six kernels around the shared per-element core:
//   1 bounds     triangles packed in id order (one coalesced pass over indices and vertices) and
//                the bounds of their Morton points (CUB block reduction, one atomic min/max per block)
//   2 morton     Morton code of each point (core::morton_point: course or cubic layout), and the
//                identity permutation
//   3 sort       CUB DeviceRadixSort of (code, id) pairs over the bits in use
//   4 hierarchy  one thread per internal node: core::karras_node, parent links
//   5 leaves     packed triangles gathered into sorted order (48 useful bytes per gather instead
//                of an index and three vertices in four or five sectors), one leaf node each
//   6 fit        bottom-up AABB fit with atomic visit counters (core::fit_climb_from_leaf)
// The same functions, fed the same sorted (code, id) pairs, give the CPU's tree bit for bit.
// H-PLOC (Benthin et al. 2024) shares phases 1-3 and 5, then builds the BVH2 and its trace nodes
// in one kernel (hploc_kernel); the CPU twin (src/cpu/hploc_cpu.cpp) gives the same tree, node for
// node (with the standard kernel; BVHF_HPLOC_VARIANT selects others for benchmarks).
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <type_traits>

#include <cub/block/block_reduce.cuh>
#include <cuda/atomic>
#include <cub/device/device_radix_sort.cuh>

#include "core/fit.h"
#include "core/hploc.h"
#include "core/karras.h"
#include "core/morton.h"
#include "core/pack.h"
#include "core/trace_layout.h"
#include "cuda/device_scene_impl.h"
#include "cuda/launch.h"

namespace bvhforge::cuda {
namespace {

constexpr uint32_t kBlock = 256;

/// Floats as unsigned integers that sort in the same order, for atomicMin / atomicMax.
__device__ __forceinline__ uint32_t float_to_ordered(float f) {
    const uint32_t u = __float_as_uint(f);
    return (u & 0x80000000u) ? ~u : (u | 0x80000000u);
}
__device__ __forceinline__ float ordered_to_float(uint32_t u) {
    return __uint_as_float((u & 0x80000000u) ? (u & 0x7fffffffu) : ~u);
}

struct AabbMerge {
    __device__ Aabb operator()(const Aabb& a, const Aabb& b) const { return core::merge(a, b); }
};

/// Six ordered words: lo.x, lo.y, lo.z as minima, hi.x, hi.y, hi.z as maxima.
__global__ void init_bounds_kernel(uint32_t* words) {
    if (threadIdx.x < 3) words[threadIdx.x] = float_to_ordered(__uint_as_float(0x7f800000u));
    else if (threadIdx.x < 6) words[threadIdx.x] = float_to_ordered(__uint_as_float(0xff800000u));
}

__global__ void pack_and_bound_kernel(const Vec3* vertices, const TriangleIndices* tris, uint32_t n, bool cubic,
                                      PackedTriangle* packed, uint32_t* words) {
    using Reduce = cub::BlockReduce<Aabb, kBlock>;
    __shared__ typename Reduce::TempStorage temp;
    Aabb local = core::empty_aabb();
    for (uint32_t i = blockIdx.x * kBlock + threadIdx.x; i < n; i += gridDim.x * kBlock) {
        const PackedTriangle p = core::pack_triangle(vertices, tris, i);
        packed[i] = p;
        local = core::grow(local, core::morton_point(cubic, p.v0, p.v1, p.v2));
    }
    const Aabb block = Reduce(temp).Reduce(local, AabbMerge{});
    if (threadIdx.x == 0) {
        atomicMin(&words[0], float_to_ordered(block.lo.x));
        atomicMin(&words[1], float_to_ordered(block.lo.y));
        atomicMin(&words[2], float_to_ordered(block.lo.z));
        atomicMax(&words[3], float_to_ordered(block.hi.x));
        atomicMax(&words[4], float_to_ordered(block.hi.y));
        atomicMax(&words[5], float_to_ordered(block.hi.z));
    }
}

template <class Code>
__global__ void morton_kernel(const PackedTriangle* packed, uint32_t n, bool cubic, const uint32_t* words,
                              Code* codes, uint32_t* ids) {
    const uint32_t i = blockIdx.x * kBlock + threadIdx.x;
    if (i >= n) return;
    const Aabb cb{{ordered_to_float(words[0]), ordered_to_float(words[1]), ordered_to_float(words[2])},
                  {ordered_to_float(words[3]), ordered_to_float(words[4]), ordered_to_float(words[5])}};
    const core::MortonFrame frame = core::morton_frame(cb, cubic);
    const PackedTriangle p = packed[i];
    codes[i] = core::triangle_morton<Code>(frame, p.v0, p.v1, p.v2);
    ids[i] = i;
}

template <class Code>
__global__ void hierarchy_kernel(const Code* codes, uint32_t n, BvhNode* nodes, uint32_t* parents) {
    const uint32_t i = blockIdx.x * kBlock + threadIdx.x;
    if (i >= n - 1) return;
    const core::KarrasNode k = core::karras_node(codes, n, i);
    nodes[i].a = k.left;
    nodes[i].b = k.right;
    parents[k.left] = i;
    parents[k.right] = i;
    if (i == 0) parents[0] = core::kNoParent;
}

/// Leaf k of the sorted order.
__global__ void leaves_kernel(const PackedTriangle* id_order, const uint32_t* ids, uint32_t n, PackedTriangle* packed,
                              BvhNode* nodes) {
    const uint32_t k = blockIdx.x * kBlock + threadIdx.x;
    if (k >= n) return;
    const PackedTriangle p = id_order[ids[k]];
    packed[k] = p;
    nodes[n - 1 + k] = core::single_leaf(p, k);
}

/// Device memory model of the fit climb: the visit counter is an acquire-release atomic at device
/// scope, so the box a sibling stored before its increment is visible after ours (PTX memory
/// model); boxes are still read through L2 (ld.global.cg), L1 not being coherent between SMs
/// (Karras 2012 section 4; ../shared/docs/algorithms.md 1.5). Two full __threadfence() per level
/// cost 40% more on dragon9 (H100, round 2).
struct DeviceFitSync {
    __device__ uint32_t arrive(uint32_t* counter) {
        ::cuda::atomic_ref<uint32_t, ::cuda::thread_scope_device> visits(*counter);
        return visits.fetch_add(1u, ::cuda::memory_order_acq_rel);
    }
    __device__ BvhNode load(const BvhNode& n) {
        const float4* p = reinterpret_cast<const float4*>(&n);
        const float4 a = __ldcg(p);
        const float4 b = __ldcg(p + 1);
        BvhNode out;
        out.bounds = Aabb{{a.x, a.y, a.z}, {a.w, b.x, b.y}};
        out.a = __float_as_uint(b.z);
        out.b = __float_as_uint(b.w);
        return out;
    }
    __device__ void store(BvhNode& n, Aabb box) {
        float4* p = reinterpret_cast<float4*>(&n);
        __stcg(p, make_float4(box.lo.x, box.lo.y, box.lo.z, box.hi.x));
        __stcg(reinterpret_cast<float2*>(p + 1), make_float2(box.hi.y, box.hi.z));
    }
    __device__ void store_trace(TraceNode& t, const TraceNode& v) { t = v; }
};

__global__ void fit_kernel(BvhNode* nodes, TraceNode* trace, const uint32_t* parents, uint32_t* visits, uint32_t n) {
    const uint32_t k = blockIdx.x * kBlock + threadIdx.x;
    if (k >= n) return;
    DeviceFitSync sync;
    core::fit_climb_from_leaf(n - 1 + k, nodes, trace, parents, visits, sync);
}

__global__ void single_leaf_trace_kernel(const BvhNode* nodes, TraceNode* trace) {
    trace[0] = core::make_single_leaf_trace(nodes[0]);
}


// ---- H-PLOC (Benthin et al. 2024): one kernel after the sort; see src/core/hploc.h ----------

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
/// coalesced 16-byte loads each. (Loading each cluster's box and height from its node instead,
/// at scattered addresses, made the kernel L2-bound: 75% of L2 throughput, half the sectors
/// wasted. With the records, 32-bit keys and 2-warp blocks the kernel went from 3.19 to 2.69 ms
/// on dragon9: H100, 2026-12-14, rounds 7 and 8.)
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

/// Kernel variants for the comparison benchmark (BVHF_HPLOC_VARIANT=counter|key64|block256):
/// each differs from `standard` in one respect. Dragon9 kernel times, H100, 2026-12-14 (round 8):
/// standard 2.69 ms, counter 2.79, key64 3.12; block256 not measured on its own yet (blocks of 8
/// warps left the SMs at 32% occupancy against 62% possible in round 7, warps of a block waiting
/// for its longest climb).
enum class HplocVariant {
    standard,  ///< free-id numbering, 32-bit pair keys, blocks of 2 warps
    counter,   ///< the paper's numbering: one atomicAdd per merge round on a shared counter
    key64,     ///< 64-bit pair keys (the CPU twin's tree differs slightly)
    block256,  ///< blocks of 8 warps
};

template <HplocVariant kVariant>
inline constexpr uint32_t kHplocBlockFor = kVariant == HplocVariant::block256 ? 256u : 64u;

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
template <HplocVariant kVariant>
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
    if constexpr (kVariant != HplocVariant::counter) {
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
        using Key = std::conditional_t<kVariant == HplocVariant::key64, uint64_t, uint32_t>;
        const uint32_t nearest = warp_nearest<Key>(box, lane, count);  // lanes >= count get themselves
        const uint32_t nearest_of_nearest = __shfl_sync(kFullMask, nearest, nearest & 31u);  // every lane
        const bool mutual = lane < count && nearest_of_nearest == lane;
        const bool merging = mutual && lane < nearest;  // a mutual pair merges at its lower lane
        const uint32_t merge_mask = __ballot_sync(kFullMask, merging);
        const uint32_t rank = __popc(merge_mask & lanes_below);
        uint32_t id = 0;
        if constexpr (kVariant == HplocVariant::counter) {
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
            trace[id] = core::make_trace_node(cluster_as_child(box, c, n), c, cluster_as_child(other, partner, n), partner);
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
    if constexpr (kVariant != HplocVariant::counter) {
        const uint32_t rest = __shfl_sync(kFullMask, free_id, (lane + used) & 31u);  // the ids not taken
        if (lane < core::kHplocFreeSlots && L + lane <= R) {
            __stcg(free_idx + L + lane, lane + used < free_count ? rest : kHplocInvalid);
        }
    }
}

/// state[0]: the counter of the `counter` variant; state[1]: the root's height.
template <class Code, HplocVariant kVariant>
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
        // next exchange hands them to another warp. (A release fence in its place measured the
        // same: H100, 2026-12-14.)
        if (merged_any) {
            __threadfence();
            __syncwarp();
        }
        if (root) active = false;
    }
}

/// The benchmark hook: BVHF_HPLOC_VARIANT names a variant; anything else is the standard kernel.
/// Either way a set variable is reported once on stderr, since key64 trees differ from the CPU
/// twin's and counter numbers the nodes differently.
HplocVariant hploc_variant() {
    static const HplocVariant variant = [] {
        const char* env = std::getenv("BVHF_HPLOC_VARIANT");
        const std::string v = env ? env : "";
        const HplocVariant chosen = v == "counter"    ? HplocVariant::counter
                                    : v == "key64"    ? HplocVariant::key64
                                    : v == "block256" ? HplocVariant::block256
                                                      : HplocVariant::standard;
        if (!v.empty() && v != "standard") {
            std::fprintf(stderr, chosen == HplocVariant::standard
                                     ? "bvhforge: BVHF_HPLOC_VARIANT=%s is not counter, key64 or block256: standard kernel\n"
                                     : "bvhforge: H-PLOC benchmark variant %s (BVHF_HPLOC_VARIANT)\n",
                         v.c_str());
        }
        return chosen;
    }();
    return variant;
}

template <class Code, HplocVariant kVariant>
void launch_hploc(cudaStream_t st, const Code* codes, uint32_t n, BvhNode* nodes, TraceNode* trace,
                  uint32_t* parent_slot, HplocCluster* clusters, uint32_t* free_idx, uint32_t* state) {
    constexpr uint32_t block = kHplocBlockFor<kVariant>;
    launch("hploc", blocks_for(n, block), block, st, hploc_kernel<Code, kVariant>, codes, n, nodes, trace, parent_slot,
           clusters, free_idx, state);
}

template <class Code>
void build_gpu_tree(DeviceScene::Impl& s, DeviceBuffer<Code> (&codes)[2], const BuildOptions& options) {
    const bool hploc = options.builder == Builder::hploc;
    const bool cubic = resolved_morton_layout(options) == MortonLayout::cubic;
    const uint32_t n = s.num_triangles;
    const cudaStream_t st = s.stream;
    const uint32_t grid = blocks_for(n, kBlock);
    s.nodes.ensure(2 * size_t(n) - 1);
    s.trace.ensure(n > 1 ? n - 1 : 1);
    s.triangles.ensure(n);
    s.id_order.ensure(n);
    s.prim_ids.ensure(n);
    codes[0].ensure(n);
    codes[1].ensure(n);
    s.ids_alt.ensure(n);
    if (hploc) {
        s.parents.ensure(n);  // parent slots (one per split boundary)
        s.hploc_clusters.ensure(size_t(n) * sizeof(HplocCluster));
        s.hploc_state.ensure(2);
    } else {
        s.parents.ensure(2 * size_t(n) - 1);
        s.visits.ensure(n > 1 ? n - 1 : 1);
    }
    uint32_t* words = reinterpret_cast<uint32_t*>(s.point_bounds.ensure(1));
    cub::DoubleBuffer<Code> keys(codes[0].get(), codes[1].get());
    cub::DoubleBuffer<uint32_t> values(s.prim_ids.get(), s.ids_alt.get());
    const int end_bit = sizeof(Code) == 4 ? 30 : 63;
    size_t temp_bytes = 0;
    BVHF_CUDA_CHECK(cub::DeviceRadixSort::SortPairs(nullptr, temp_bytes, keys, values, n, 0, end_bit, st));
    s.sort_temp.ensure(temp_bytes);

    s.events.start(st);
    launch("init_bounds", 1, 32, st, init_bounds_kernel, words);
    const uint32_t reduce_grid = std::min<uint32_t>(grid, 1024);
    launch("pack_and_bound", reduce_grid, kBlock, st, pack_and_bound_kernel, s.vertices.get(), s.indices.get(), n,
           cubic, s.id_order.get(), words);
    s.id_order_valid = true;
    s.events.mark("bounds", st);
    launch("morton", grid, kBlock, st, morton_kernel<Code>, static_cast<const PackedTriangle*>(s.id_order.get()), n,
           cubic, static_cast<const uint32_t*>(words), keys.Current(), values.Current());
    s.events.mark("morton", st);
    BVHF_CUDA_CHECK(cub::DeviceRadixSort::SortPairs(s.sort_temp.get(), temp_bytes, keys, values, n, 0, end_bit, st));
    s.events.mark("sort", st);
    const Code* sorted_codes = keys.Current();
    const uint32_t* sorted_ids = values.Current();
    if (hploc) {
        launch("leaves", grid, kBlock, st, leaves_kernel, static_cast<const PackedTriangle*>(s.id_order.get()),
               sorted_ids, n, s.triangles.get(), s.nodes.get());
        BVHF_CUDA_CHECK(cudaMemsetAsync(s.parents.get(), 0xFF, n * sizeof(uint32_t), st));
        BVHF_CUDA_CHECK(cudaMemsetAsync(s.hploc_state.get(), 0, 2 * sizeof(uint32_t), st));
        s.events.mark("leaves", st);
        if (n > 1) {
            // (Capping registers for 40 instead of 32 resident warps per SM changed nothing, and
            // for 48 made it 6% slower: H100, 2026-12-13.) The free node ids live in the sort's
            // spare id buffer.
            auto* clusters = reinterpret_cast<HplocCluster*>(s.hploc_clusters.get());
            const auto run = [&](auto variant_tag) {
                launch_hploc<Code, decltype(variant_tag)::value>(st, sorted_codes, n, s.nodes.get(), s.trace.get(),
                                                                s.parents.get(), clusters, values.Alternate(),
                                                                s.hploc_state.get());
            };
            switch (hploc_variant()) {
                case HplocVariant::counter: run(std::integral_constant<HplocVariant, HplocVariant::counter>{}); break;
                case HplocVariant::key64: run(std::integral_constant<HplocVariant, HplocVariant::key64>{}); break;
                case HplocVariant::block256: run(std::integral_constant<HplocVariant, HplocVariant::block256>{}); break;
                default: run(std::integral_constant<HplocVariant, HplocVariant::standard>{}); break;
            }
        } else {
            launch("single_leaf_trace", 1, 1, st, single_leaf_trace_kernel, static_cast<const BvhNode*>(s.nodes.get()),
                   s.trace.get());
        }
        s.events.mark("hploc", st);
        if (values.Current() != s.prim_ids.get()) s.prim_ids.swap(s.ids_alt);
        return;
    }
    if (n > 1) {
        launch("hierarchy", blocks_for(n - 1, kBlock), kBlock, st, hierarchy_kernel<Code>, sorted_codes, n,
               s.nodes.get(), s.parents.get());
    }
    s.events.mark("hierarchy", st);
    launch("leaves", grid, kBlock, st, leaves_kernel, static_cast<const PackedTriangle*>(s.id_order.get()), sorted_ids,
           n, s.triangles.get(), s.nodes.get());
    if (n > 1) BVHF_CUDA_CHECK(cudaMemsetAsync(s.visits.get(), 0, (n - 1) * sizeof(uint32_t), st));
    s.events.mark("leaves", st);
    if (n > 1) {
        launch("fit", grid, kBlock, st, fit_kernel, s.nodes.get(), s.trace.get(),
               static_cast<const uint32_t*>(s.parents.get()), s.visits.get(), n);
    } else {
        launch("single_leaf_trace", 1, 1, st, single_leaf_trace_kernel, static_cast<const BvhNode*>(s.nodes.get()),
               s.trace.get());
    }
    s.events.mark("fit", st);
    // The sort may leave the ids in the alternate buffer: then that buffer becomes prim_ids.
    if (values.Current() != s.prim_ids.get()) s.prim_ids.swap(s.ids_alt);
}

}  // namespace

std::vector<Phase> DeviceScene::Impl::build(const BuildOptions& options) {
    if (options.builder == Builder::sah) {
        throw Error("the CUDA backend builds lbvh and hploc trees; 'sah' runs on the CPU (--device cpu)");
    }
    built = false;
    wide_count = 0;  // a wide tree belongs to the BVH2 it was converted from
    const bool hploc = options.builder == Builder::hploc;
    if (options.morton == MortonBits::bits30) {
        build_gpu_tree(*this, codes32, options);
        depth_bound = 60;
    } else {
        build_gpu_tree(*this, codes64, options);
        depth_bound = 93;
    }
    std::vector<Phase> phases = events.read();
    if (hploc) {  // the root's height, recorded by the kernel, bounds the traversal stack
        uint32_t root_height = 0;
        if (num_triangles > 1) {
            BVHF_CUDA_CHECK(cudaMemcpy(&root_height, hploc_state.get() + 1, sizeof root_height, cudaMemcpyDeviceToHost));
        }
        depth_bound = root_height;
    }
    node_count = 2 * size_t(num_triangles) - 1;
    trace_count = num_triangles > 1 ? num_triangles - 1 : 1;
    built_options = options;
    built = true;
    return phases;
}

PhaseEvents::PhaseEvents() = default;
PhaseEvents::~PhaseEvents() {
    for (cudaEvent_t e : events_) cudaEventDestroy(e);
}

void PhaseEvents::start(cudaStream_t stream) {
    used_ = 0;
    names_.clear();
    mark(nullptr, stream);
}

void PhaseEvents::mark(const char* name, cudaStream_t stream) {
    if (used_ == events_.size()) {
        cudaEvent_t e;
        BVHF_CUDA_CHECK(cudaEventCreate(&e));
        events_.push_back(e);
    }
    BVHF_CUDA_CHECK(cudaEventRecord(events_[used_++], stream));
    if (name) names_.push_back(name);
}

std::vector<Phase> PhaseEvents::read() {
    std::vector<Phase> out;
    if (used_ == 0) return out;
    BVHF_CUDA_CHECK(cudaEventSynchronize(events_[used_ - 1]));
    for (size_t k = 1; k < used_; ++k) {
        float ms = 0;
        BVHF_CUDA_CHECK(cudaEventElapsedTime(&ms, events_[k - 1], events_[k]));
        out.push_back(Phase{names_[k - 1], ms});
    }
    return out;
}

}  // namespace bvhforge::cuda
