// The CPU builders behind build_bvh_cpu.
#pragma once

#include <vector>

#include "bvhforge/bvh.h"
#include "bvhforge/mesh.h"
#include "core/morton.h"
#include "core/tree.h"
#include "util/timer.h"

namespace bvhforge {

/// Builds a BVH on the CPU (OpenMP threads) with the chosen builder. Throws Error for an invalid
/// mesh (validate_mesh).
Bvh build_bvh_cpu(const Mesh& mesh, const BuildOptions& options = {});

}  // namespace bvhforge

namespace bvhforge::cpu {

/// build_bvh_cpu over a mesh already known to be valid (the Accel checked it on the way in).
Bvh build_tree(const Mesh& mesh, const BuildOptions& options);

/// What the builders order. Without splitting the triangles themselves (`boxes` and `triangles`
/// empty: reference i is triangle i); after split_triangles, each triangle's references in
/// triangle order, each the box of a part of it (core/split.h). Leaf slots hold whole triangles.
struct References {
    std::vector<Aabb> boxes;
    std::vector<uint32_t> triangles;  ///< the original triangle of each reference
    bool split() const { return !triangles.empty(); }
    uint32_t count(const Mesh& mesh) const {
        return static_cast<uint32_t>(split() ? triangles.size() : mesh.triangles.size());
    }
};

/// Triangle splitting (Karras and Aila 2013, section 5; core/split.h) with `budget` splits per
/// triangle on average at most (BuildOptions::split_budget > 0). Throws Error for a budget out of
/// range or references past the tree's slot limit.
References split_triangles(const Mesh& mesh, float budget);

/// Karras 2012 LBVH: bounds, Morton codes, sort, hierarchy, leaves, bottom-up fit.
void build_lbvh(const Mesh& mesh, const References& refs, const BuildOptions& options, Bvh& out);

/// H-PLOC (Benthin et al. 2024) with the warp emulated as 32 lanes: the CPU twin of the GPU kernel.
void build_hploc(const Mesh& mesh, const References& refs, const BuildOptions& options, Bvh& out);

/// The first three LBVH phases (bounds, morton, sort): Morton codes sorted with their reference
/// ids, in the layout that resolved_morton_layout(options) names (a split reference's point is the
/// centre of its box in either layout).
template <class Code>
void morton_order(const Mesh& mesh, const References& refs, const BuildOptions& options, PhaseTimer& timer,
                  std::vector<Code>& codes, std::vector<uint32_t>& ids);

/// Leaf k (node M-1+k) and packed triangle k for the k-th sorted reference id; sizes nodes to 2M-1
/// for M references.
void make_sorted_leaves(const Mesh& mesh, const References& refs, std::vector<uint32_t> ids, Bvh& out);

/// Top-down binned SAH (Wald 2007), parallel over subtrees.
void build_sah(const Mesh& mesh, const References& refs, const BuildOptions& options, Bvh& out);

/// Top-down full-sweep SAH over centroids sorted per axis (the papers' quality reference),
/// parallel over subtrees.
void build_sweep_sah(const Mesh& mesh, const References& refs, const BuildOptions& options, Bvh& out);

/// The top-down builders' inner node at `pos` over slots [begin, end) split at `mid`: its children
/// at pos + 1 and pos + 2 * (mid - begin) (a subtree of n triangles owns 2n - 1 positions), then
/// both built through build(child_pos, begin, end, depth + 1), as two OpenMP tasks when `as_tasks`.
template <class Build>
void split_and_build_children(std::vector<BvhNode>& nodes, std::vector<uint8_t>& used, uint32_t pos, const Aabb& bounds,
                              uint32_t begin, uint32_t mid, uint32_t end, uint32_t depth, bool as_tasks, Build&& build) {
    const uint32_t left_pos = pos + 1;
    const uint32_t right_pos = pos + 2 * (mid - begin);
    nodes[pos] = BvhNode{bounds, left_pos, right_pos};
    used[pos] = 1;
    if (as_tasks) {
#pragma omp task default(shared) firstprivate(left_pos, begin, mid, depth)
        build(left_pos, begin, mid, depth + 1);
#pragma omp task default(shared) firstprivate(right_pos, mid, end, depth)
        build(right_pos, mid, end, depth + 1);
#pragma omp taskwait
    } else {
        build(left_pos, begin, mid, depth + 1);
        build(right_pos, mid, end, depth + 1);
    }
}

/// Reference i's box and the point the top-down builders bin and split it by: a triangle's box
/// and centroid, or a split reference's box and its centre.
inline void reference_box_and_point(const Mesh& mesh, const References& refs, int64_t i, Aabb& box, Vec3& point) {
    if (refs.split()) {
        box = refs.boxes[static_cast<size_t>(i)];
        point = core::reference_point(box);
        return;
    }
    const TriangleIndices t = mesh.triangles[static_cast<size_t>(i)];
    const Vec3 a = mesh.vertices[t.v0], b = mesh.vertices[t.v1], c = mesh.vertices[t.v2];
    box = core::triangle_bounds(a, b, c);
    point = core::triangle_centroid(a, b, c);
}

/// Each reference's box and centroid for the top-down builders: a triangle's box (written to
/// `boxes`) and centroid, or a split reference's box (refs.boxes itself) and its centre. Returns
/// the boxes to use.
const std::vector<Aabb>& triangle_references(const Mesh& mesh, const References& refs, std::vector<Aabb>& boxes,
                                             std::vector<Vec3>& centroids);

/// The end of a top-down build whose nodes sit at positions fixed in advance (`used` marks the
/// ones taken): the positions compacted in depth-first order, the triangles of the references in
/// `order` packed in that order, the trace layout.
void finish_top_down_tree(const Mesh& mesh, const References& refs, const std::vector<BvhNode>& positions,
                          const std::vector<uint8_t>& used, std::vector<uint32_t> order, uint32_t depth_bound,
                          PhaseTimer& timer, Bvh& out);

/// Treelet restructuring (Karras and Aila 2013; core/treelet.h), `rounds` rounds over bvh's BVH2
/// in place: the same triangles in the same leaves and slots, new inner nodes over them; then
/// bvh.depth_bound (the exact height) and bvh.trace. Returns how many treelets were rebuilt.
uint32_t optimise_treelets(Bvh& bvh, uint32_t rounds);

/// The parent of every node of a BVH2 (core::link_children; core::kNoParent at the root).
std::vector<uint32_t> parent_links(const std::vector<BvhNode>& nodes);

/// Fills bvh.trace from bvh.nodes (one TraceNode per node index; leaves' entries unused).
void build_trace_layout(Bvh& bvh);
/// The same for node indices 0..entries-1 alone (LBVH's and H-PLOC's inner nodes are 0..N-2).
void build_trace_layout(Bvh& bvh, size_t entries);

/// Bounds of all references' Morton points (core::morton_point, core::reference_point; exact:
/// min/max do not round).
Aabb morton_point_bounds(const Mesh& mesh, const References& refs, bool cubic);

}  // namespace bvhforge::cpu
