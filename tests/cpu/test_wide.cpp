// Wide-BVH conversion and SAH leaf collapsing: structure, exact SAH relations, queries unchanged.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <random>

#include "bvhforge/error.h"
#include "cpu/query_cpu.h"
#include "bvhforge/render.h"
#include "cpu/wide_cpu.h"
#include "core/collapse.h"
#include "core/math/vec.h"
#include "support/synthetic.h"
#include "support/test_support.h"

using namespace bvhforge;

TEST(Wide, ConversionsOfEveryTreeValidate) {
    for (const bvhf_test::NamedMesh& m : bvhf_test::adversarial_corpus()) {
        for (const BuildOptions& o : bvhf_test::every_cpu_builder()) {
            const Bvh bvh = build_bvh_cpu(m.mesh, o);
            for (uint32_t width : {4u, 8u}) {
                const std::string what = m.name + " / " + builder_name(o.builder) + " / BVH" + std::to_string(width);
                const WideBvh wide = convert_to_wide(bvh, width);
                ASSERT_NO_THROW(validate_wide_bvh(wide, m.mesh)) << what;
                const WideStats ws = wide_stats(wide);
                const BvhStats bs = bvh_stats(bvh);
                // A wide node stands for a subset of the binary inner nodes, with the same boxes,
                // and the leaves are the same: its SAH can only be lower (equal for tiny trees).
                // (A single-leaf tree gains a root wide node, so it is excluded.)
                if (!bvh.nodes[0].is_leaf()) {
                    EXPECT_LE(ws.sah_cost, bs.sah_cost * (1 + 1e-12)) << what;
                }
                EXPECT_EQ(ws.leaves, bs.leaves) << what;
                EXPECT_LE(ws.mean_children, double(width)) << what;
                if (bs.internal_nodes > 8) {
                    EXPECT_GT(ws.mean_children, 2.5) << what;
                }
            }
        }
    }
}

TEST(Wide, WidthIsRespectedAndNodesFillUp) {
    const Mesh mesh = bvhf_test::random_soup(20000, 3, 0.02f);
    const Bvh bvh = build_bvh_cpu(mesh);
    const WideBvh w8 = convert_to_wide(bvh, 8), w4 = convert_to_wide(bvh, 4);
    EXPECT_GT(wide_stats(w8).mean_children, 4.5);  // bottom nodes over < 8 leaves cannot fill
    EXPECT_GT(wide_stats(w4).mean_children, 3.0);
    EXPECT_LT(w8.nodes.size(), w4.nodes.size());
    EXPECT_LT(wide_stats(w8).sah_cost, wide_stats(w4).sah_cost);
    EXPECT_THROW(convert_to_wide(bvh, 3), Error);
}

TEST(Wide, ValidatorCatchesBrokenTrees) {
    const Mesh mesh = bvhf_test::random_soup(500, 4);
    WideBvh wide = convert_to_wide(build_bvh_cpu(mesh), 8);
    WideBvh shrunk = wide;
    shrunk.nodes[0].bounds[0].hi.x -= 0.5f;
    EXPECT_THROW(validate_wide_bvh(shrunk, mesh), Error);
    WideBvh doubled = wide;
    for (uint32_t k = 0; k < 8; ++k) {
        if (doubled.nodes[0].count[k] == 0 && doubled.nodes[0].child[k] != WideNode::kInvalidChild) {
            doubled.nodes[0].child[(k + 1) % 8] = doubled.nodes[0].child[k];
            doubled.nodes[0].count[(k + 1) % 8] = 0;
            break;
        }
    }
    EXPECT_THROW(validate_wide_bvh(doubled, mesh), Error);
}

TEST(Collapse, LowersSahAndKeepsLeavesSmall) {
    for (const bvhf_test::NamedMesh& m : bvhf_test::adversarial_corpus()) {
        for (const BuildOptions& o : bvhf_test::every_cpu_builder()) {
            const Bvh bvh = build_bvh_cpu(m.mesh, o);
            for (uint32_t max_leaf : {1u, 4u, 8u}) {
                const std::string what = m.name + " / " + builder_name(o.builder) + " / max " + std::to_string(max_leaf);
                const Bvh c = collapse_leaves(bvh, max_leaf);
                ASSERT_NO_THROW(validate_bvh(c, m.mesh)) << what;
                const BvhStats cs = bvh_stats(c), bs = bvh_stats(bvh);
                EXPECT_LE(cs.sah_cost, bs.sah_cost * (1 + 1e-12)) << what;
                EXPECT_LE(cs.max_depth, c.depth_bound) << what;
                // Leaves only grow by collapsing, up to the limit (builder leaves may be larger).
                const uint32_t builder_max = static_cast<uint32_t>(bs.leaf_size_histogram.size()) - 1;
                EXPECT_LE(cs.leaf_size_histogram.size() - 1, std::max(max_leaf, builder_max)) << what;
            }
        }
    }
}

TEST(Collapse, HplocWithCollapsedLeavesApproachesBinnedSah) {
    const Mesh mesh = bvhf_test::random_soup(40000, 9, 0.03f);
    BuildOptions hploc, sah;
    hploc.builder = Builder::hploc;
    sah.builder = Builder::sah;
    const double binary = bvh_stats(build_bvh_cpu(mesh, hploc)).sah_cost;
    const double collapsed = bvh_stats(collapse_leaves(build_bvh_cpu(mesh, hploc), 8)).sah_cost;
    const double reference = bvh_stats(build_bvh_cpu(mesh, sah)).sah_cost;
    EXPECT_LT(collapsed, binary);
    EXPECT_LT(collapsed, 1.15 * reference) << "binary " << binary << " collapsed " << collapsed << " binned SAH " << reference;
}

TEST(Collapse, QueriesThroughCollapsedTreesEqualBruteForce) {
    const Mesh mesh = bvhf_test::random_soup(3000, 31, 0.08f);
    LookAt look;
    look.eye = {0.5f, 0.6f, 2.2f};
    look.target = {0.5f, 0.5f, 0.5f};
    const Camera camera = camera_from_look_at(look, 64, 48);
    const Frame oracle = render_brute_force_cpu(mesh, camera);
    for (const BuildOptions& o : bvhf_test::every_cpu_builder()) {
        const Frame f = render_cpu(collapse_leaves(build_bvh_cpu(mesh, o), 6), camera);
        ASSERT_EQ(f.face_ids, oracle.face_ids) << builder_name(o.builder);
        ASSERT_EQ(0, std::memcmp(f.t.data(), oracle.t.data(), f.t.size() * sizeof(float)));
        ASSERT_EQ(0, std::memcmp(f.ao.data(), oracle.ao.data(), f.ao.size() * sizeof(float)));
    }
}

namespace {

/// Independent reference for the collapse: the cheapest cost of the subtree at `id` when any
/// inner node over at most max_leaf triangles may become a leaf (plain recursion, no shared code).
std::pair<double, uint32_t> best_cost(const Bvh& bvh, uint32_t id, uint32_t max_leaf) {
    const BvhNode& n = bvh.nodes[id];
    const double area = core::surface_area(n.bounds);
    if (n.is_leaf()) return {kSahCostTriangle * area * n.leaf_count(), n.leaf_count()};
    const auto [lc, ln] = best_cost(bvh, n.left(), max_leaf);
    const auto [rc, rn] = best_cost(bvh, n.right(), max_leaf);
    const double inner = kSahCostInternal * area + (lc + rc);
    const double leaf = kSahCostTriangle * area * (ln + rn);
    return {ln + rn <= max_leaf && leaf <= inner ? leaf : inner, ln + rn};
}

}  // namespace

TEST(Collapse, CostIsTheCheapestCollapseOfTheTree) {
    for (const bvhf_test::NamedMesh& m : bvhf_test::adversarial_corpus()) {
        if (m.mesh.triangles.size() < 2) continue;
        for (const BuildOptions& o : bvhf_test::every_cpu_builder()) {
            const Bvh bvh = build_bvh_cpu(m.mesh, o);
            const double root = core::surface_area(bvh.nodes[0].bounds);
            if (!(root > 0)) continue;
            for (uint32_t max_leaf : {2u, 8u, 64u}) {
                const double expected = best_cost(bvh, 0, max_leaf).first / root;
                const double got = bvh_stats(collapse_leaves(bvh, max_leaf)).sah_cost;
                EXPECT_NEAR(got, expected, 1e-9 * expected) << m.name << " / " << builder_name(o.builder) << " / " << max_leaf;
            }
        }
    }
}

TEST(Collapse, RefusesLeafSizesOutsideOneToSixtyFour) {
    const Bvh bvh = build_bvh_cpu(bvhf_test::random_soup(50, 2));
    EXPECT_THROW(collapse_leaves(bvh, 0), Error);
    EXPECT_THROW(collapse_leaves(bvh, 65), Error);
    EXPECT_NO_THROW(collapse_leaves(bvh, 64));
}

TEST(Collapse, KeepsSourceLeavesLargerThanTheLimitWhole) {
    // An SAH tree with leaves of up to 200 triangles, collapsed to 8: its large leaves stay as
    // they are (more than the 64 a collapsed leaf may hold), and no triangle is lost or repeated.
    const Mesh mesh = bvhf_test::identical_triangles(1000);
    BuildOptions sah;
    sah.builder = Builder::sah;
    sah.max_leaf_size = 200;
    const Bvh bvh = build_bvh_cpu(mesh, sah);
    const BvhStats source = bvh_stats(bvh);
    ASSERT_GT(source.leaf_size_histogram.size() - 1, core::kMaxCollapseLeaf) << "the corpus should give large leaves";
    const Bvh c = collapse_leaves(bvh, 8);
    ASSERT_NO_THROW(validate_bvh(c, mesh));
    std::vector<uint32_t> ids = c.prim_ids;
    std::sort(ids.begin(), ids.end());
    for (uint32_t k = 0; k < ids.size(); ++k) ASSERT_EQ(ids[k], k);
    EXPECT_EQ(bvh_stats(c).leaf_size_histogram.size(), source.leaf_size_histogram.size());
}
