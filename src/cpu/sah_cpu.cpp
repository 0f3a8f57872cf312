// CPU binned-SAH builder, the quality reference. Top-down; each node bins its centroids on all
// three axes, takes the cheapest boundary, and becomes a leaf where that is cheaper (SAH leaf
// termination). The references move with their boxes and centroids (SahPrim), and a node's
// children get their centroid ranges from its bins, so each node reads its references twice.
// Subtrees run as OpenMP tasks. Node positions are fixed in advance (a node over n triangles owns
// 2n-1 slots: left child right after it, right child 2*n_left-1 slots later), so the result is
// the same whatever the thread schedule; a final pass compacts the slots left unused by
// multi-triangle leaves.
#include <algorithm>
#include <bit>
#include <cstdint>
#include <vector>

#include "bvhforge/error.h"
#include "core/morton.h"
#include "core/pack.h"
#include "core/sah.h"
#include "cpu/builders_cpu.h"
#include "cpu/parallel.h"
#include "util/timer.h"

namespace bvhforge::cpu {
namespace {

inline constexpr uint32_t kSahMaxDepth = 64;       // deeper nodes become leaves (stack bound)
inline constexpr uint32_t kTaskThreshold = 4096;   // smaller subtrees run in their parent's task

/// Four floats, the fourth a spare lane (the reference id, or zero): a box corner or a centroid in
/// one SIMD register (GCC's vector extension), so that a bin grows by one min and one max per
/// corner. Lane by lane core::fmin_nn and fmax_nn (a < b ? a : b: minps and maxps on x86).
typedef float Float4v __attribute__((vector_size(16)));
struct Float4 {
    Float4v x;
    float operator[](int k) const { return x[k]; }
};
inline Float4 min4(const Float4& a, const Float4& b) { return Float4{a.x < b.x ? a.x : b.x}; }
inline Float4 max4(const Float4& a, const Float4& b) { return Float4{a.x > b.x ? a.x : b.x}; }

/// A reference as the builder moves it: its box (the id in lo's spare lane) and centroid, 48
/// bytes read in slot order, rather than gathered through an index array (with the lazily
/// emptied bins and the sweep over non-empty bins, 1.3-1.5x on the binning phase,
/// docs/performance.md, issue 15).
struct SahPrim {
    Float4 lo, hi, centroid;
    uint32_t id() const { return std::bit_cast<uint32_t>(lo[3]); }
};

/// A box and a range of centroids.
struct Bounds4 {
    Float4 lo, hi, clo, chi;
    static Bounds4 empty() {
        const float inf = core::bits_float(0x7f800000u);
        const Float4 lo{Float4v{inf, inf, inf, 0}}, hi{Float4v{-inf, -inf, -inf, 0}};
        return Bounds4{lo, hi, lo, hi};
    }
    void add(const SahPrim& p) {
        lo = min4(lo, p.lo);
        hi = max4(hi, p.hi);
        clo = min4(clo, p.centroid);
        chi = max4(chi, p.centroid);
    }
    void add(const Bounds4& b) {
        lo = min4(lo, b.lo);
        hi = max4(hi, b.hi);
        clo = min4(clo, b.clo);
        chi = max4(chi, b.chi);
    }
    Aabb box() const { return Aabb{{lo[0], lo[1], lo[2]}, {hi[0], hi[1], hi[2]}}; }
};

/// A range of centroids: what a node hands its children (each merges its own box as it bins).
struct CentroidRange {
    Float4 lo, hi;
    static CentroidRange empty() { return CentroidRange{Bounds4::empty().clo, Bounds4::empty().chi}; }
    void add(const Bounds4& b) {
        lo = min4(lo, b.clo);
        hi = max4(hi, b.chi);
    }
};

/// A bin: the boxes and centroids of its references and their count. Its centroids give the
/// children's centroid ranges from the bins of the chosen axis, so that a node's references are
/// read twice (binned, partitioned), not three times.
struct Bin4 {
    Bounds4 bounds;
    uint32_t count;
};

struct SahContext {
    std::vector<SahPrim>& prims;  // slot order, partitioned in place
    std::vector<BvhNode>& nodes;  // 2N-1 positions
    std::vector<uint8_t>& used;
    uint32_t bins;
    uint32_t max_leaf;
};

void make_leaf(SahContext& ctx, uint32_t pos, const Aabb& bounds, uint32_t begin, uint32_t end) {
    ctx.nodes[pos] = BvhNode{bounds, begin, kLeafFlag | (end - begin)};
    ctx.used[pos] = 1;
}

/// The bounds of references [begin, end), merged in slot order.
Bounds4 bounds_of(const std::vector<SahPrim>& prims, uint32_t begin, uint32_t end) {
    Bounds4 b = Bounds4::empty();
    for (uint32_t s = begin; s < end; ++s) b.add(prims[s]);
    return b;
}

/// Node `pos` over references [begin, end), whose centroids span [clo, chi]. Its box is merged
/// in slot order while binning: exactly the merge of its references' boxes, as a bottom-up
/// check computes it (the sign of a zero included), which a union of bins would not be.
void build_node(SahContext& ctx, uint32_t pos, uint32_t begin, uint32_t end, uint32_t depth, const Float4& clo,
                const Float4& chi) {
    const uint32_t n = end - begin;
    const SahPrim* prims = ctx.prims.data();
    if (n == 1 || depth + 1 >= kSahMaxDepth) return make_leaf(ctx, pos, bounds_of(ctx.prims, begin, end).box(), begin, end);

    // Bin on every axis; an axis of zero centroid extent (scale 0: all in bin 0) is not split.
    const uint32_t K = ctx.bins;
    Bin4 bins[3][core::kMaxSahBins];
    float scale[3];
    bool active[3];
    for (int axis = 0; axis < 3; ++axis) {
        const float extent = chi[axis] - clo[axis];
        active[axis] = extent > 0.0f;
        scale[axis] = active[axis] ? static_cast<float>(K) / extent : 0.0f;
        for (uint32_t k = 0; k < K; ++k) bins[axis][k].count = 0;  // its bounds set by its first reference
    }
    Float4 box_lo = Bounds4::empty().lo, box_hi = Bounds4::empty().hi;
    for (uint32_t s = begin; s < end; ++s) {
        const SahPrim& p = prims[s];
        box_lo = min4(box_lo, p.lo);
        box_hi = max4(box_hi, p.hi);
        for (int axis = 0; axis < 3; ++axis) {
            Bin4& bin = bins[axis][core::sah_bin_index(p.centroid[axis], clo[axis], scale[axis], K)];
            if (bin.count++ == 0) bin.bounds = Bounds4{p.lo, p.hi, p.centroid, p.centroid};  // = empty merged with p
            else bin.bounds.add(p);
        }
    }
    const Aabb bounds{{box_lo[0], box_lo[1], box_lo[2]}, {box_hi[0], box_hi[1], box_hi[2]}};
    float right_area[core::kMaxSahBins];
    uint32_t right_count[core::kMaxSahBins];
    core::SahBin axis_bins[core::kMaxSahBins];
    core::SahSplit best{core::bits_float(0x7f800000u), 0, 0};
    int best_axis = -1;
    for (int axis = 0; axis < 3; ++axis) {
        if (!active[axis]) continue;
        // The sweep over the non-empty bins only: a boundary next to an empty bin splits as the one
        // before it does, at the same cost, and the sweep keeps the first of equal costs, so the
        // split is the full sweep's (a node of few references leaves most of the bins empty).
        uint32_t nonempty = 0, index[core::kMaxSahBins];
        for (uint32_t k = 0; k < K; ++k) {
            if (bins[axis][k].count == 0) continue;
            index[nonempty] = k;
            axis_bins[nonempty++] = core::SahBin{bins[axis][k].bounds.box(), bins[axis][k].count};
        }
        if (nonempty < 2) continue;
        core::SahSplit split = core::sah_sweep(axis_bins, nonempty, right_area, right_count);
        split.split_bin = index[split.split_bin];
        if (split.cost < best.cost) {
            best = split;
            best_axis = axis;
        }
    }

    const double split_cost = best_axis < 0 ? double(core::bits_float(0x7f800000u)) : double(best.cost);
    if (n <= ctx.max_leaf && core::sah_prefers_leaf(n, core::surface_area(bounds), split_cost))
        return make_leaf(ctx, pos, bounds, begin, end);

    uint32_t mid;
    CentroidRange left = CentroidRange::empty(), right = CentroidRange::empty();
    if (best_axis >= 0) {
        const int a = best_axis;
        const float a_lo = clo[a], a_scale = scale[a];
        const auto first_right = std::partition(ctx.prims.begin() + begin, ctx.prims.begin() + end, [&](const SahPrim& p) {
            return core::sah_bin_index(p.centroid[a], a_lo, a_scale, K) <= best.split_bin;
        });
        mid = static_cast<uint32_t>(first_right - ctx.prims.begin());
        for (uint32_t k = 0; k < K; ++k) {
            if (bins[a][k].count != 0) (k <= best.split_bin ? left : right).add(bins[a][k].bounds);
        }
    } else {
        // All centroids coincide: any split is as good; halve by position (deterministic).
        mid = begin + n / 2;
        left.add(bounds_of(ctx.prims, begin, mid));
        right.add(bounds_of(ctx.prims, mid, end));
    }

    split_and_build_children(ctx.nodes, ctx.used, pos, bounds, begin, mid, end, depth, n >= kTaskThreshold,
                             [&](uint32_t p, uint32_t b, uint32_t e, uint32_t d) {
                                 const CentroidRange& side = b == begin ? left : right;
                                 build_node(ctx, p, b, e, d, side.lo, side.hi);
                             });
}

}  // namespace

void build_sah(const Mesh& mesh, const References& refs, const BuildOptions& options, Bvh& out) {
    if (options.sah_bins < 2 || options.sah_bins > core::kMaxSahBins) {
        throw Error("sah_bins must be in [2, 64], got " + std::to_string(options.sah_bins));
    }
    if (options.max_leaf_size < 1) throw Error("max_leaf_size must be at least 1");
    const uint32_t n = refs.count(mesh);
    PhaseTimer timer(out.phases);

    std::vector<SahPrim> prims(n);
    parallel_for(static_cast<int64_t>(n), [&](int64_t i) {
        Aabb box;
        Vec3 c;
        reference_box_and_point(mesh, refs, i, box, c);
        prims[i] = SahPrim{{Float4v{box.lo.x, box.lo.y, box.lo.z, std::bit_cast<float>(static_cast<uint32_t>(i))}},
                           {Float4v{box.hi.x, box.hi.y, box.hi.z, 0.0f}}, {Float4v{c.x, c.y, c.z, 0.0f}}};
    });
    const Bounds4 root = bounds_of(prims, 0, n);
    timer.end("references");

    std::vector<BvhNode> positions(2 * static_cast<size_t>(n) - 1);
    std::vector<uint8_t> used(positions.size(), 0);
    SahContext ctx{prims, positions, used, options.sah_bins, options.max_leaf_size};
#pragma omp parallel if (n > kTaskThreshold)
#pragma omp single
    build_node(ctx, 0, 0, n, 0, root.clo, root.chi);
    timer.end("binned_sah");

    std::vector<uint32_t> order(n);
    parallel_for(static_cast<int64_t>(n), [&](int64_t s) { order[s] = prims[s].id(); });
    finish_top_down_tree(mesh, refs, positions, used, std::move(order), kSahMaxDepth, timer, out);
}

const std::vector<Aabb>& triangle_references(const Mesh& mesh, const References& refs, std::vector<Aabb>& boxes,
                                             std::vector<Vec3>& centroids) {
    const int64_t n = refs.count(mesh);
    if (!refs.split()) boxes.resize(static_cast<size_t>(n));
    centroids.resize(static_cast<size_t>(n));
    parallel_for(n, [&](int64_t i) {
        Aabb box;
        reference_box_and_point(mesh, refs, i, box, centroids[i]);
        if (!refs.split()) boxes[i] = box;
    });
    return refs.split() ? refs.boxes : boxes;
}

namespace {

/// The slots of a tree over split references (core/split.h) as triangle ids, each leaf's triangles
/// once: a leaf that took two references of one triangle tests it once (as madmann91/bvh's splitter
/// repairs its leaves). Leaves keep their boxes; their slot ranges close up in slot order.
std::vector<uint32_t> triangles_of_leaves(const References& refs, std::vector<BvhNode>& nodes, std::vector<uint32_t> order) {
    std::vector<uint32_t> leaf_at(order.size(), kLeafFlag);  // the leaf whose range starts at a slot
    for (uint32_t k = 0; k < nodes.size(); ++k) {
        if (nodes[k].is_leaf()) leaf_at[nodes[k].first_slot()] = k;
    }
    uint32_t next = 0;
    for (size_t s = 0; s < order.size(); ++s) {
        if (leaf_at[s] == kLeafFlag) continue;
        BvhNode& leaf = nodes[leaf_at[s]];
        const uint32_t first = next;
        for (uint32_t j = 0; j < leaf.leaf_count(); ++j) order[next++] = refs.triangles[order[s + j]];
        std::sort(order.begin() + first, order.begin() + next);
        next = static_cast<uint32_t>(std::unique(order.begin() + first, order.begin() + next) - order.begin());
        leaf.a = first;
        leaf.b = kLeafFlag | (next - first);
    }
    order.resize(next);
    return order;
}

}  // namespace

void finish_top_down_tree(const Mesh& mesh, const References& refs, const std::vector<BvhNode>& positions,
                          const std::vector<uint8_t>& used, std::vector<uint32_t> order, uint32_t depth_bound,
                          PhaseTimer& timer, Bvh& out) {
    // Compact: drop unused positions, keeping depth-first order (root stays at 0).
    std::vector<uint32_t> remap(positions.size());
    uint32_t count = 0;
    for (size_t p = 0; p < positions.size(); ++p) {
        remap[p] = count;
        count += used[p];
    }
    out.nodes.resize(count);
#pragma omp parallel for schedule(static) if (static_cast<int64_t>(positions.size()) > kMinParallelWork)
    for (int64_t p = 0; p < static_cast<int64_t>(positions.size()); ++p) {
        if (!used[p]) continue;
        BvhNode node = positions[p];
        if (!node.is_leaf()) {
            node.a = remap[node.a];
            node.b = remap[node.b];
        }
        out.nodes[remap[p]] = node;
    }
    if (refs.split()) order = triangles_of_leaves(refs, out.nodes, std::move(order));
    const int64_t n = static_cast<int64_t>(order.size());
    out.prim_ids = std::move(order);
    out.triangles.resize(static_cast<size_t>(n));
#pragma omp parallel for schedule(static) if (n > kMinParallelWork)
    for (int64_t s = 0; s < n; ++s) {
        out.triangles[s] = core::pack_triangle(mesh.vertices.data(), mesh.triangles.data(), out.prim_ids[s]);
    }
    out.depth_bound = depth_bound;
    timer.end("compact");
    build_trace_layout(out);
    timer.end("trace_layout");
}

}  // namespace bvhforge::cpu
