// Choosing the compiled traversal for a tree, once per call on the host, so the per-ray loops on
// both devices carry no branches on options: the stack size from the tree's depth bound, the
// triangle test from the caller's choice. A "query" offers closest() and occluded() (core/query.h).
#pragma once

#include <cstdint>
#include <type_traits>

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

/// Calls fn(query) with the CwbvhQuery for a wide tree `depth_bound` levels deep and the test.
template <class Fn>
void with_cwbvh_query(const CompressedWideNode* nodes, const PackedTriangle* tris, uint32_t depth_bound, TriangleTest test,
                      Fn&& fn) {
    const int stack = cw_stack_size_for(depth_bound);
    const auto with_test = [&](auto kind) {
        constexpr TestKind kTest = decltype(kind)::value;
        if (stack == 32) fn(CwbvhQuery<32, kTest>{nodes, tris});
        else if (stack == 64) fn(CwbvhQuery<64, kTest>{nodes, tris});
        else fn(CwbvhQuery<128, kTest>{nodes, tris});
    };
    if (test == TriangleTest::watertight) with_test(std::integral_constant<TestKind, TestKind::watertight>{});
    else with_test(std::integral_constant<TestKind, TestKind::moller_trumbore>{});
}

/// The layouts of one built tree that queries may trace: the compressed wide BVH where it has
/// one (cw non-null), else the BVH2's trace nodes.
struct TraceTree {
    const TraceNode* trace = nullptr;
    const PackedTriangle* tris = nullptr;
    uint32_t depth_bound = 0;
    const CompressedWideNode* cw = nullptr;
    const PackedTriangle* cw_tris = nullptr;
    uint32_t cw_depth_bound = 0;
};

/// Calls fn(query) with the query over the tree's traced layout.
template <class Fn>
void with_tree_query(const TraceTree& tree, TriangleTest test, Fn&& fn) {
    if (tree.cw) with_cwbvh_query(tree.cw, tree.cw_tris, tree.cw_depth_bound, test, fn);
    else with_bvh_query(tree.trace, tree.tris, tree.depth_bound, test, fn);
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
