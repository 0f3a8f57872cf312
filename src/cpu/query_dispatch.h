// Picks the compiled query variant (stack size, triangle test) once per call, so the per-ray
// loops carry no branches on options. A "query" object offers closest() and occluded().
#pragma once

#include <vector>

#include "bvhforge/bvh.h"
#include "bvhforge/query.h"
#include "core/pack.h"
#include "core/query.h"
#include "core/traverse.h"
#include "cpu/parallel.h"

namespace bvhforge::cpu {

using core::BruteForceQuery;
using core::BvhQuery;

/// Calls fn(query) with the BvhQuery matching the tree's depth bound and the triangle test.
template <class Fn>
void with_bvh_query(const Bvh& bvh, TriangleTest test, Fn&& fn) {
    const TraceNode* nodes = bvh.trace.data();
    const PackedTriangle* tris = bvh.triangles.data();
    const bool shallow = core::stack_size_for(bvh.depth_bound) == 64;
    if (test == TriangleTest::watertight) {
        if (shallow) fn(BvhQuery<64, core::TestKind::watertight>{nodes, tris});
        else fn(BvhQuery<128, core::TestKind::watertight>{nodes, tris});
    } else {
        if (shallow) fn(BvhQuery<64, core::TestKind::moller_trumbore>{nodes, tris});
        else fn(BvhQuery<128, core::TestKind::moller_trumbore>{nodes, tris});
    }
}

template <class Fn>
void with_brute_force_query(const std::vector<PackedTriangle>& tris, TriangleTest test, Fn&& fn) {
    const uint32_t count = static_cast<uint32_t>(tris.size());
    if (test == TriangleTest::watertight) fn(BruteForceQuery<core::TestKind::watertight>{tris.data(), count});
    else fn(BruteForceQuery<core::TestKind::moller_trumbore>{tris.data(), count});
}

/// The mesh's triangles packed in id order (slot == id), for brute force.
inline std::vector<PackedTriangle> pack_in_id_order(const Mesh& mesh) {
    std::vector<PackedTriangle> tris(mesh.triangles.size());
    const int64_t n = static_cast<int64_t>(tris.size());
#pragma omp parallel for schedule(static) if (n > kMinParallelWork)
    for (int64_t i = 0; i < n; ++i) {
        tris[i] = core::pack_triangle(mesh.vertices.data(), mesh.triangles.data(), static_cast<uint32_t>(i));
    }
    return tris;
}

}  // namespace bvhforge::cpu
