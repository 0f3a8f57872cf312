// The full-sweep SAH builder against brute force: every inner node's split is the cheapest of all
// the split positions of its triangles sorted by centroid on each axis (computed here from
// scratch), every leaf decision follows the SAH termination rule, the tree is the same on any
// thread count, and the depth bound holds where a greedy sweep would go as deep as the input.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "bvhforge/bvh.h"
#include "core/math/vec.h"
#include "support/synthetic.h"
#include "support/test_support.h"

using namespace bvhforge;

namespace {

BuildOptions sweep_options(uint32_t max_leaf) {
    BuildOptions o;
    o.builder = Builder::sweep;
    o.max_leaf_size = max_leaf;
    return o;
}

/// The triangle ids under a node (its leaves' slots).
void subtree_ids(const Bvh& bvh, uint32_t node, std::vector<uint32_t>& ids) {
    const BvhNode& n = bvh.nodes[node];
    if (n.is_leaf()) {
        for (uint32_t s = n.first_slot(); s < n.first_slot() + n.leaf_count(); ++s) ids.push_back(bvh.prim_ids[s]);
        return;
    }
    subtree_ids(bvh, n.left(), ids);
    subtree_ids(bvh, n.right(), ids);
}

/// The cheapest A_L * N_L + A_R * N_R over every axis and every position of the ids sorted by
/// centroid on that axis (ties by id), the boxes' areas computed from the triangles.
double brute_force_best_split(const Mesh& mesh, std::vector<uint32_t> ids) {
    const auto box = [&](uint32_t id) {
        const TriangleIndices t = mesh.triangles[id];
        return core::triangle_bounds(mesh.vertices[t.v0], mesh.vertices[t.v1], mesh.vertices[t.v2]);
    };
    const auto centroid = [&](uint32_t id, int axis) {
        const TriangleIndices t = mesh.triangles[id];
        return core::get(core::triangle_centroid(mesh.vertices[t.v0], mesh.vertices[t.v1], mesh.vertices[t.v2]), axis);
    };
    double best = std::numeric_limits<double>::infinity();
    for (int axis = 0; axis < 3; ++axis) {
        std::sort(ids.begin(), ids.end(), [&](uint32_t a, uint32_t b) {
            return centroid(a, axis) < centroid(b, axis) || (centroid(a, axis) == centroid(b, axis) && a < b);
        });
        for (size_t k = 1; k < ids.size(); ++k) {
            Aabb left = core::empty_aabb(), right = core::empty_aabb();
            for (size_t i = 0; i < ids.size(); ++i) (i < k ? left : right) = core::merge(i < k ? left : right, box(ids[i]));
            best = std::min(best, double(core::surface_area(left)) * k + double(core::surface_area(right)) * (ids.size() - k));
        }
    }
    return best;
}

TEST(SweepSah, EveryInnerNodeTakesTheCheapestSplitOfEveryAxis) {
    for (uint32_t seed : {1u, 2u}) {
        const Mesh mesh = seed == 1 ? bvhf_test::random_soup(300, 7, 0.08f) : bvhf_test::clustered_soup(300, 9);
        const Bvh bvh = build_bvh_cpu(mesh, sweep_options(1));
        ASSERT_NO_THROW(validate_bvh(bvh, mesh));
        for (uint32_t node = 0; node < bvh.nodes.size(); ++node) {
            const BvhNode& n = bvh.nodes[node];
            if (n.is_leaf()) continue;
            std::vector<uint32_t> left, all;
            subtree_ids(bvh, n.left(), left);
            subtree_ids(bvh, node, all);
            const double built = double(core::surface_area(bvh.nodes[n.left()].bounds)) * left.size() +
                                 double(core::surface_area(bvh.nodes[n.right()].bounds)) * (all.size() - left.size());
            const double best = brute_force_best_split(mesh, all);
            ASSERT_LE(built, best * (1 + 1e-6)) << "seed " << seed << " node " << node << " of " << all.size();
        }
    }
}

TEST(SweepSah, LeavesFollowTheSahTerminationRule) {
    const Mesh mesh = bvhf_test::random_soup(2000, 11, 0.05f);
    const BuildOptions o = sweep_options(8);
    const Bvh bvh = build_bvh_cpu(mesh, o);
    ASSERT_NO_THROW(validate_bvh(bvh, mesh));
    uint32_t leaves_with_several = 0;
    // A node of at most 8 triangles is a leaf exactly when C_t * N <= C_i + C_t * best / A.
    std::vector<uint32_t> stack{0};
    while (!stack.empty()) {
        const uint32_t node = stack.back();
        stack.pop_back();
        const BvhNode& n = bvh.nodes[node];
        std::vector<uint32_t> ids;
        subtree_ids(bvh, node, ids);
        if (ids.size() <= o.max_leaf_size && ids.size() > 1) {
            const double split = kSahCostInternal + kSahCostTriangle * brute_force_best_split(mesh, ids) /
                                                        double(core::surface_area(n.bounds));
            const bool leaf_is_cheaper = kSahCostTriangle * double(ids.size()) <= split;
            // (a margin for the float areas: a near tie may go either way)
            if (std::fabs(kSahCostTriangle * double(ids.size()) - split) > 1e-4 * split) {
                ASSERT_EQ(n.is_leaf(), leaf_is_cheaper) << "node " << node << " of " << ids.size();
            }
        }
        if (n.is_leaf()) {
            ASSERT_LE(n.leaf_count(), o.max_leaf_size);
            leaves_with_several += n.leaf_count() > 1;
        } else {
            stack.push_back(n.left());
            stack.push_back(n.right());
        }
    }
    EXPECT_GT(leaves_with_several, 0u) << "expected the rule to make some multi-triangle leaves";
}

TEST(SweepSah, TheTreeIsTheSameOnEveryThreadCount) {
    const Mesh mesh = bvhf_test::clustered_soup(30000, 4);
    const int before = omp_get_max_threads();
    omp_set_num_threads(1);
    const Bvh one = build_bvh_cpu(mesh, sweep_options(8));
    for (int threads : {2, 3, 8}) {
        omp_set_num_threads(threads);
        const Bvh many = build_bvh_cpu(mesh, sweep_options(8));
        ASSERT_EQ(one.nodes.size(), many.nodes.size()) << threads;
        EXPECT_EQ(0, std::memcmp(one.nodes.data(), many.nodes.data(), one.nodes.size() * sizeof(BvhNode))) << threads;
        EXPECT_EQ(one.prim_ids, many.prim_ids) << threads;
    }
    omp_set_num_threads(before);
}

// Coincident triangles (duplicates are common in real meshes): every split costs the same, and
// the most balanced is taken, so the tree is as shallow as its leaves allow.
TEST(SweepSah, CoincidentTrianglesAreHalvedNotPeeled) {
    Mesh mesh;
    mesh.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    for (int k = 0; k < 1000; ++k) mesh.triangles.push_back({0, 1, 2});
    for (uint32_t max_leaf : {1u, 8u}) {
        const Bvh bvh = build_bvh_cpu(mesh, sweep_options(max_leaf));
        ASSERT_NO_THROW(validate_bvh(bvh, mesh));
        const BvhStats s = bvh_stats(bvh);
        const uint32_t leaves = (1000 + max_leaf - 1) / max_leaf;
        EXPECT_LE(s.max_depth, static_cast<uint32_t>(std::ceil(std::log2(double(leaves)))) + 1) << max_leaf;
        EXPECT_LE(s.leaf_size_histogram.size(), max_leaf + 1) << max_leaf;
    }
}

// Nested triangles, each twice the size of the one before and a little further along x, drive a
// greedy sweep some 40 levels deep (a balanced tree of 120 leaves has 7); the depth stays within
// the bound and no leaf outgrows its limit. Started larger, the last areas pass float's range
// (every cost infinite), and the build still holds. (This input does not reach the bound itself:
// the median splits that keep a tree within it are argued in sweep_sah_cpu.cpp.)
TEST(SweepSah, TheDepthBoundHoldsOnNestedTriangles) {
    for (int first_exponent : {-60, -10}) {
        SCOPED_TRACE(first_exponent);
        Mesh mesh;
        for (int k = 0; k < 120; ++k) {  // areas from 2^-120 to 2^118 (or past 2^128)
            const float s = std::ldexp(1.0f, first_exponent + k), c = 0.01f * s;
            const uint32_t v = static_cast<uint32_t>(mesh.vertices.size());
            mesh.vertices.push_back({c - s, -s, 0});
            mesh.vertices.push_back({c + s, -s, 0});
            mesh.vertices.push_back({c, s, s});
            mesh.triangles.push_back({v, v + 1, v + 2});
        }
        for (uint32_t max_leaf : {1u, 8u}) {
            const Bvh bvh = build_bvh_cpu(mesh, sweep_options(max_leaf));
            ASSERT_NO_THROW(validate_bvh(bvh, mesh));
            const BvhStats s = bvh_stats(bvh);
            EXPECT_LE(s.max_depth, bvh.depth_bound) << max_leaf;
            if (first_exponent < -30) {
                EXPECT_GE(s.max_depth, 35u) << "expected the input to drive the sweep deep";
            }
            EXPECT_LE(s.leaf_size_histogram.size(), max_leaf + 1) << max_leaf;
        }
    }
}

}  // namespace
