// bvhforge: the canonical binary BVH (BVH2) every builder returns, and what can be asked of it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bvhforge/mesh.h"
#include "bvhforge/types.h"

namespace bvhforge {

/// Which algorithm builds the tree.
enum class Builder {
    lbvh,  ///< Karras 2012 linear BVH over Morton codes (one triangle per leaf)
    hploc, ///< H-PLOC (Benthin et al. 2024): PLOC merging guided by the LBVH (one triangle per leaf)
    sah,   ///< top-down binned SAH (Wald 2007), the quality reference
};

/// Morton code width of the LBVH.
enum class MortonBits {
    bits30 = 30,  ///< 10 bits per axis, bit-exact with the course's morton3D
    bits63 = 63,  ///< 21 bits per axis
};

/// Which point of a triangle the Morton curve orders, and how space is cut into cells.
enum class MortonLayout {
    automatic,  ///< course for lbvh (the course's conventions), cubic for hploc
    course,     ///< triangle centroid, each axis normalised to the point bounds (course-task.md)
    cubic,      ///< centre of the triangle's box; one scale for every axis, so cells are cubes
};

/// High bit of BvhNode::b marks a leaf.
inline constexpr uint32_t kLeafFlag = 0x80000000u;

/// One BVH2 node, 32 bytes. Internal node: a = left child, b = right child (node indices).
/// Leaf: a = first slot in Bvh::triangles / Bvh::prim_ids, b = kLeafFlag | triangle count.
/// The root is node 0 (a leaf only when the tree holds a single triangle).
struct alignas(16) BvhNode {
    Aabb bounds;
    uint32_t a, b;

    BVHF_HD bool is_leaf() const { return (b & kLeafFlag) != 0; }
    BVHF_HD uint32_t left() const { return a; }
    BVHF_HD uint32_t right() const { return b; }
    BVHF_HD uint32_t first_slot() const { return a; }
    BVHF_HD uint32_t leaf_count() const { return b & ~kLeafFlag; }
};
static_assert(sizeof(BvhNode) == 32, "BvhNode must stay 32 bytes");

/// The traversal layout (Aila and Laine 2009, "Understanding the Efficiency of Ray Traversal on
/// GPUs", the 'Compact2' node): one 64-byte node per internal node of the BVH2 holding both
/// children's boxes, so one node fetch serves both box tests. Trace node k belongs to BVH2 node k;
/// the root is trace node 0. A child reference is a trace node index, or kLeafFlag | first slot
/// with the leaf's triangle count beside it (count 0: an empty placeholder child).
struct alignas(16) TraceNode {
    float l_lo_x, l_hi_x, l_lo_y, l_hi_y;  // left child box, x and y
    float r_lo_x, r_hi_x, r_lo_y, r_hi_y;  // right child box, x and y
    float l_lo_z, l_hi_z, r_lo_z, r_hi_z;  // both boxes, z
    uint32_t left, right;                  // child references
    uint32_t left_count, right_count;      // triangles of a leaf child (0 for inner children)
};
static_assert(sizeof(TraceNode) == 64, "TraceNode must stay 64 bytes");

/// A triangle in trace order, 48 bytes (three 16-byte loads): its vertices and original id.
struct alignas(16) PackedTriangle {
    Vec3 v0;
    uint32_t id;
    Vec3 v1;
    uint32_t pad1;
    Vec3 v2;
    uint32_t pad2;
};
static_assert(sizeof(PackedTriangle) == 48, "PackedTriangle must stay 48 bytes");

/// Builder options. The default builder is H-PLOC: on the standard scenes its trees trace 1.1-1.5x
/// faster than LBVH's for 1.3-1.5x LBVH's build time on the GPU (docs/performance.md), so build
/// plus frames take less from the first frame on (from the second on dragon9, 7.8 M triangles).
/// Builder::lbvh with the other defaults gives the course's LBVH, bit for bit.
struct BuildOptions {
    Builder builder = Builder::hploc;
    MortonBits morton = MortonBits::bits30;
    MortonLayout morton_layout = MortonLayout::automatic;
    uint32_t sah_bins = 32;       ///< bins per axis for the binned-SAH builder (2..64)
    uint32_t max_leaf_size = 8;   ///< SAH builder: leaves never hold more triangles than this
};

/// The layout a build uses: `automatic` resolved by the builder. H-PLOC gets cubic cells over box
/// centres, which on the standard scenes lowers its SAH cost by 3-18% (San Francisco, a flat
/// city of large and small triangles, the most; docs/performance.md); LBVH keeps the course's.
inline MortonLayout resolved_morton_layout(const BuildOptions& o) {
    if (o.morton_layout != MortonLayout::automatic) return o.morton_layout;
    return o.builder == Builder::hploc ? MortonLayout::cubic : MortonLayout::course;
}

/// One timed build phase.
struct Phase {
    std::string name;
    double ms = 0;
};

/// A built tree. nodes[0] is the root; leaf slot s holds triangles[s] (original id prim_ids[s]).
struct Bvh {
    std::vector<BvhNode> nodes;
    std::vector<uint32_t> prim_ids;
    std::vector<PackedTriangle> triangles;
    std::vector<TraceNode> trace;  ///< the layout queries traverse, derived from nodes
    BuildOptions options{};
    std::vector<Phase> phases;  ///< per-phase wall-clock times of the build that made it
    /// An upper bound on the depth (edges from the root to the deepest leaf) that the builder
    /// guarantees; traversal sizes its stack from it. LBVH-30: 60, LBVH-63: 93, SAH: 64, H-PLOC and
    /// collapsed trees: the exact depth, recorded while building.
    uint32_t depth_bound = 0;

    uint32_t num_prims() const { return static_cast<uint32_t>(prim_ids.size()); }
    double build_ms() const;  ///< sum of the phases
};

/// Builds a BVH on the CPU (OpenMP threads). Throws Error for an invalid mesh (validate_mesh).
Bvh build_bvh_cpu(const Mesh& mesh, const BuildOptions& options = {});

/// The assignment's layout: 2N-1 nodes of (AABB, left, right), internal nodes 0..N-2 with the
/// root at 0, leaf N-1+i for the i-th leaf, children 0xFFFFFFFF in leaves.
struct CourseNode {
    Aabb bounds;
    uint32_t left, right;
};
struct CourseBvh {
    std::vector<CourseNode> nodes;
    std::vector<uint32_t> leaf_to_triangle;  ///< sorted leaf i -> original triangle id
};

/// Exports any tree with one triangle per leaf (LBVH keeps its Karras numbering; other trees are
/// renumbered in depth-first order). Throws Error for leaves holding several triangles.
CourseBvh export_course_layout(const Bvh& bvh);

/// SAH cost constants (Karras & Aila 2013 convention): C_i per internal node, C_t per triangle.
inline constexpr double kSahCostInternal = 1.2;
inline constexpr double kSahCostTriangle = 1.0;

/// Quality and size figures of a tree.
struct BvhStats {
    double sah_cost = 0;  ///< (C_i * sum A(inner) + C_t * sum A(leaf) * T(leaf)) / A(root)
    uint64_t nodes = 0, internal_nodes = 0, leaves = 0;
    uint32_t max_depth = 0;
    double mean_leaf_depth = 0;
    std::vector<uint64_t> leaf_size_histogram;  ///< [k] = number of leaves with k triangles
    uint64_t bytes = 0;  ///< nodes + trace nodes + packed triangles + prim ids
};

/// Computes BvhStats (SAH with kSahCostInternal and kSahCostTriangle).
BvhStats bvh_stats(const Bvh& bvh);

/// Structural check: every node reached once from the root, every slot in exactly one leaf,
/// every box contains its children's boxes and its triangles, prim ids a permutation of the mesh's
/// triangles. Throws Error describing the first violation.
void validate_bvh(const Bvh& bvh, const Mesh& mesh);

/// Name of a builder as the CLI spells it ("lbvh", "sah"); parse_builder throws Error otherwise.
const char* builder_name(Builder builder);
Builder parse_builder(const std::string& name);

}  // namespace bvhforge
