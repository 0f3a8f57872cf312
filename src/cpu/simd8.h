// The CPU's SIMD 8-wide BVH (TraceLayout::simd8): float child boxes in structure of arrays
// (Simd8Node) and leaves of triangles in blocks of eight (TriangleBlock), so that one SIMD
// instruction per plane tests a node's eight children and one SIMD triangle test takes a whole
// leaf, the layout of Embree's BVH8 (Wald et al. 2014, "Embree: a kernel framework for efficient
// CPU ray tracing") and of tinybvh's BVH8_CPU. Built from any BVH2 (src/cpu/simd8_build.cpp) and
// traced with Google Highway, dispatched at run time to the widest vectors the CPU has
// (src/cpu/simd8_traverse.cpp). The answers are the BVH2 traversal's bit for bit: the same
// triangle tests, lane by lane, and the same tie rule (core/traverse.h hit_precedes).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bvhforge/mesh.h"
#include "core/ao.h"
#include "core/query.h"
#include "core/tree.h"

namespace bvhforge::cpu {

/// BVH2 subtrees of at most this many triangles become one leaf (one block of eight): a block
/// costs one SIMD triangle test, about what a node's box test costs, so splitting it further does
/// not pay (docs/performance.md, issue 15).
inline constexpr uint32_t kSimd8LeafTriangles = 8;
/// Wide levels the traversal's stack has room for (7 entries per level plus the current one).
inline constexpr uint32_t kSimd8MaxDepth = 144;

/// Whether this build of the library traces simd8 (it was compiled with Highway).
bool simd8_available();
/// The instruction set the traversal runs with on this CPU ("AVX3", "AVX2", "SSE4", ...), or
/// "none" where simd8 is not available.
const char* simd8_target();

/// The instruction sets the traversal was compiled for that this CPU runs, widest first, by
/// Highway's names; and, for tests, a restriction of the traversal to one of them ("" lifts it;
/// not thread-safe). Throws Error for a name not in simd8_targets().
std::vector<std::string> simd8_targets();
void simd8_use_target(const std::string& name);

/// The simd8 tree of a BVH2: each wide node opens the inner child of largest surface area until it
/// has 8 children (H-PLOC paper, section 5, as core/wide.h), a subtree of at most
/// kSimd8LeafTriangles triangles (or a BVH2 leaf) becoming one leaf child. Deterministic. Throws
/// Error for an empty tree or one deeper than kSimd8MaxDepth wide levels.
Simd8Bvh build_simd8(const Bvh& bvh);
/// Every triangle of the BVH2 in exactly one leaf, each leaf's triangles inside its box, child
/// boxes inside the parent's, node and block indices in range, each node reached once, the
/// recorded depth. Throws Error naming the first violation.
void validate_simd8(const Simd8Bvh& wide, const Bvh& bvh);

/// One ray through the simd8 tree: the closest hit (slot into the BVH2's packed triangles), and
/// whether anything is hit (skipping triangle `ignore`).
core::SlotHit simd8_closest_hit(const Simd8Bvh& wide, const core::RayData& ray, TriangleTest test,
                                core::TraversalStatus& status);
bool simd8_any_hit(const Simd8Bvh& wide, const core::RayData& ray, uint32_t ignore, TriangleTest test,
                   core::TraversalStatus& status);

/// Node fetches and triangle tests of traversals (Accel::traversal_stats).
struct Simd8Counts {
    uint64_t nodes = 0, triangles = 0;
};
/// One closest-hit or any-hit traversal (then the result's prim is 0 for a hit, else kNoHit),
/// counted into `counts`.
core::SlotHit simd8_counted(const Simd8Bvh& wide, const core::RayData& ray, bool any, uint32_t ignore, TriangleTest test,
                            Simd8Counts& counts);

/// A query (core/query.h) over the simd8 tree: closest() and occluded() through it, visit_all()
/// (all hits, the crossing counts of signed distances) through the BVH2 it was built from.
template <core::TestKind kTest>
struct Simd8Query {
    static constexpr core::TestKind kTestKind = kTest;
    static constexpr TriangleTest kTriangleTest =
        kTest == core::TestKind::watertight ? TriangleTest::watertight : TriangleTest::moller_trumbore;
    const Simd8Bvh* wide;
    const PackedTriangle* tris;  ///< the BVH2's packed triangles (the slots hits report)
    core::BvhQuery<128, kTest> bvh2;
    core::SlotHit closest(const core::RayData& r, core::TraversalStatus& st) const {
        return simd8_closest_hit(*wide, r, kTriangleTest, st);
    }
    bool occluded(const core::RayData& r, uint32_t ignore, core::TraversalStatus& st) const {
        return simd8_any_hit(*wide, r, ignore, kTriangleTest, st);
    }
    template <class Leaf>
    void visit_all(const core::RayData& r, Leaf& leaf, core::TraversalStatus& st) const {
        bvh2.visit_all(r, leaf, st);
    }
};

/// core::MakeAoRays in the lanes of SIMD vectors (src/cpu/simd8_rays.cpp), the maker
/// core::ambient_occlusion and core::render_pixel take: the rays of n <= 8 AO samples with
/// uniforms (u1[a], u2[a]) leaving frame f, each on [kAoTmin, radius], bit for bit core's (the
/// same IEEE operations in the same order, lane by lane). Without Highway, core's.
struct Simd8MakeAoRays {
    void operator()(const core::AoFrame& f, const float* u1, const float* u2, uint32_t n, float radius,
                    core::RayData* rays) const;
};

/// core::MakeRays (make_ray_data of n <= 8 rays) in the lanes of SIMD vectors
/// (src/cpu/simd8_rays.cpp), bit for bit core's. Without Highway, core's.
struct Simd8MakeRays {
    static constexpr uint32_t kRays = 8;
    void operator()(const Ray* in, uint32_t n, core::RayData* rays) const;
};

}  // namespace bvhforge::cpu
