// Choosing the compiled traversal for a tree, once per call on the host, so the per-ray loops on
// both devices carry no branches on options: the stack size from the tree's depth bound, the
// triangle test from the caller's choice. A "query" offers closest() and occluded() (core/query.h).
#pragma once

#include <cstdint>

#include "bvhforge/types.h"
#include "core/query.h"

namespace bvhforge::core {

/// Calls fn(query) with the BvhQuery for this tree's depth bound and the triangle test.
template <class Fn>
void with_bvh_query(const TraceNode* nodes, const PackedTriangle* tris, uint32_t depth_bound, TriangleTest test, Fn&& fn) {
    const bool shallow = stack_size_for(depth_bound) == 64;
    if (test == TriangleTest::watertight) {
        if (shallow) fn(BvhQuery<64, TestKind::watertight>{nodes, tris});
        else fn(BvhQuery<128, TestKind::watertight>{nodes, tris});
    } else {
        if (shallow) fn(BvhQuery<64, TestKind::moller_trumbore>{nodes, tris});
        else fn(BvhQuery<128, TestKind::moller_trumbore>{nodes, tris});
    }
}

/// Calls fn(query) with the brute-force query over `count` triangles in id order.
template <class Fn>
void with_brute_force_query(const PackedTriangle* tris, uint32_t count, TriangleTest test, Fn&& fn) {
    if (test == TriangleTest::watertight) fn(BruteForceQuery<TestKind::watertight>{tris, count});
    else fn(BruteForceQuery<TestKind::moller_trumbore>{tris, count});
}

/// Depth bounds the LBVH guarantees: 30-bit codes give at most 30 levels of code bits plus 30 of
/// the index tie-break (Karras 2012 section 4), 63-bit codes 63 plus 30.
inline constexpr uint32_t lbvh_depth_bound(bool bits63) { return bits63 ? 93u : 60u; }

}  // namespace bvhforge::core
