// Treelet restructuring (core/treelet.h, src/cpu/treelet_cpu.cpp) against brute force: the dynamic
// programme's cost is the cheapest of every binary tree over the treelet's leaves (all 10395 of 7
// leaves, enumerated here by inserting leaves one at a time), and a restructured tree keeps its
// leaves, has boxes that are the unions of their children, an exact depth bound, an SAH cost no
// higher than before, and the same nodes on any thread count.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <random>
#include <vector>

#include "bvhforge/bvh.h"
#include "bvhforge/tools/scene.h"
#include "core/treelet.h"
#include "cpu/builders_cpu.h"
#include "support/synthetic.h"
#include "support/test_support.h"

using namespace bvhforge;

namespace {

/// A binary tree over leaves 0..k-1: node x < kInner is leaf x, node kInner + j inner node j.
constexpr int kInner = 100;
struct SmallTree {
    std::vector<std::pair<int, int>> inner;
    int root = 0;
};

/// Every binary tree over `leaves` labelled leaves: each tree over the first leaves - 1 with the
/// last leaf inserted above each of its nodes (a new inner node over that node and the leaf).
std::vector<SmallTree> every_tree(int leaves) {
    std::vector<SmallTree> trees{SmallTree{{}, 0}};
    for (int leaf = 1; leaf < leaves; ++leaf) {
        std::vector<SmallTree> next;
        for (const SmallTree& t : trees) {
            std::vector<int> nodes;
            for (int x = 0; x < leaf; ++x) nodes.push_back(x);
            for (int j = 0; j < static_cast<int>(t.inner.size()); ++j) nodes.push_back(kInner + j);
            for (int above : nodes) {
                SmallTree u = t;
                const int fresh = kInner + static_cast<int>(u.inner.size());
                for (auto& [a, b] : u.inner) {
                    if (a == above) a = fresh;
                    if (b == above) b = fresh;
                }
                if (u.root == above) u.root = fresh;
                u.inner.push_back({above, leaf});
                next.push_back(u);
            }
        }
        trees.swap(next);
    }
    return trees;
}

/// SAH cost of a small tree in double: C_i A per inner node plus the leaves' costs.
double small_tree_cost(const SmallTree& t, const std::vector<Aabb>& boxes, const std::vector<double>& cost) {
    std::function<Aabb(int)> box = [&](int x) -> Aabb {
        if (x < kInner) return boxes[x];
        const auto& [a, b] = t.inner[x - kInner];
        return core::merge(box(a), box(b));
    };
    double total = 0;
    for (double c : cost) total += c;
    for (size_t j = 0; j < t.inner.size(); ++j) total += kSahCostInternal * core::surface_area(box(kInner + int(j)));
    return total;
}

uint64_t double_factorial_odd(int n) {  // (2n - 3)!!, the number of rooted binary trees over n labelled leaves
    uint64_t r = 1;
    for (int k = 2 * n - 3; k > 1; k -= 2) r *= k;
    return r;
}

/// Checks the restructured tree: leaves as before (same node ids, same contents), every node
/// reached once from the root, inner boxes the unions of their children's, depth_bound exact.
void expect_valid_restructuring(const Bvh& before, const Bvh& after, const std::string& what) {
    ASSERT_EQ(after.nodes.size(), before.nodes.size()) << what;
    ASSERT_EQ(after.prim_ids, before.prim_ids) << what;
    for (size_t k = 0; k < before.nodes.size(); ++k) {
        ASSERT_EQ(before.nodes[k].is_leaf(), after.nodes[k].is_leaf()) << what << ": node " << k;
        if (before.nodes[k].is_leaf()) {
            ASSERT_EQ(0, std::memcmp(&before.nodes[k], &after.nodes[k], sizeof(BvhNode))) << what << ": leaf " << k;
        }
    }
    ASSERT_EQ(0, std::memcmp(&before.nodes[0].bounds, &after.nodes[0].bounds, sizeof(Aabb))) << what << ": root box";
    std::vector<uint32_t> seen(after.nodes.size(), 0);
    uint32_t depth = 0;
    std::vector<std::pair<uint32_t, uint32_t>> stack{{0u, 0u}};
    while (!stack.empty()) {
        const auto [k, d] = stack.back();
        stack.pop_back();
        ASSERT_LT(k, after.nodes.size()) << what;
        ASSERT_EQ(seen[k]++, 0u) << what << ": node " << k << " reached twice";
        depth = std::max(depth, d);
        const BvhNode& n = after.nodes[k];
        if (n.is_leaf()) continue;
        const Aabb u = core::merge(after.nodes[n.left()].bounds, after.nodes[n.right()].bounds);
        ASSERT_EQ(0, std::memcmp(&u, &n.bounds, sizeof(Aabb))) << what << ": node " << k << " box";
        stack.push_back({n.left(), d + 1});
        stack.push_back({n.right(), d + 1});
    }
    for (size_t k = 0; k < seen.size(); ++k) ASSERT_EQ(seen[k], 1u) << what << ": node " << k << " unreachable";
    EXPECT_EQ(after.depth_bound, depth) << what;
    ASSERT_EQ(after.trace.size(), before.trace.size()) << what;
    for (size_t k = 0; k < after.trace.size(); ++k) {
        if (after.nodes[k].is_leaf()) continue;
        const TraceNode& t = after.trace[k];
        const BvhNode& l = after.nodes[after.nodes[k].left()];
        ASSERT_EQ(t.l_lo_x, l.bounds.lo.x) << what << ": trace node " << k;
        ASSERT_EQ(t.r_hi_z, after.nodes[after.nodes[k].right()].bounds.hi.z) << what << ": trace node " << k;
    }
}

Bvh build(const Mesh& mesh, Builder builder, uint32_t rounds = 0) {
    BuildOptions o;
    o.builder = builder;
    o.treelet_rounds = rounds;
    return build_bvh_cpu(mesh, o);
}

}  // namespace

TEST(TreeletDp, EnumerationCountsEveryTree) {
    for (int k = 1; k <= 7; ++k) EXPECT_EQ(every_tree(k).size(), double_factorial_odd(k)) << k << " leaves";
}

TEST(TreeletDp, CostIsTheCheapestOfEveryTopology) {
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> coord(-1.0f, 1.0f), extent(0.0f, 0.6f), leaf_cost(0.0f, 3.0f);
    for (int leaves = 3; leaves <= 7; ++leaves) {
        const std::vector<SmallTree> trees = every_tree(leaves);
        for (int trial = 0; trial < 20; ++trial) {
            core::Treelet t{};
            t.count = static_cast<uint32_t>(leaves);
            std::vector<Aabb> boxes(leaves);
            std::vector<double> costs(leaves);
            for (int i = 0; i < leaves; ++i) {
                const Vec3 lo{coord(rng), coord(rng), coord(rng)};
                boxes[i] = Aabb{lo, lo + Vec3{extent(rng), extent(rng), extent(rng)}};
                t.box[i] = boxes[i];
                t.cost[i] = leaf_cost(rng);
                costs[i] = t.cost[i];
            }
            float cost[core::kTreeletSets];
            uint8_t part[core::kTreeletSets];
            const float dp = core::treelet_optimise(t, cost, part);
            double best = std::numeric_limits<double>::infinity();
            for (const SmallTree& tree : trees) best = std::min(best, small_tree_cost(tree, boxes, costs));
            EXPECT_NEAR(dp, best, 1e-5 * best) << leaves << " leaves, trial " << trial;
        }
    }
}

TEST(TreeletDp, EqualCostsPickTheSmallerPart) {
    // Seven identical boxes: every split of a subset costs the same, so each takes part 1 << lowest
    // leaf plus the smallest submask: the lowest leaf alone.
    core::Treelet t{};
    t.count = 7;
    for (int i = 0; i < 7; ++i) {
        t.box[i] = Aabb{{0, 0, 0}, {1, 1, 1}};
        t.cost[i] = 1.0f;
    }
    float cost[core::kTreeletSets];
    uint8_t part[core::kTreeletSets];
    core::treelet_optimise(t, cost, part);
    for (uint32_t s = 1; s < core::kTreeletSets; ++s) {
        if (core::bit_count(s) < 2) continue;
        // c(S) = 1.2 * 6 * (|S| - 1) + |S| whatever the split; the smallest part is the lowest leaf.
        EXPECT_EQ(part[s], s & (0u - s)) << "set " << s;
    }
}

TEST(TreeletDp, SplitsInAnyOrderPickWhatTheSequentialScanPicks) {
    // The GPU spreads a subset's splits over 32 lanes (treelet_split(set, j), j = lane, lane + 32,
    // ...) and reduces them with treelet_better in a butterfly; the CPU scans the submasks in
    // increasing order. Both must pick the same split, ties included: costs drawn from a few
    // values so that many splits tie.
    std::mt19937 rng(5);
    std::uniform_int_distribution<int> few(0, 3);
    for (int trial = 0; trial < 200; ++trial) {
        float cost[core::kTreeletSets];
        for (uint32_t s = 0; s < core::kTreeletSets; ++s) cost[s] = trial % 2 ? 0.5f * few(rng) : few(rng) + 0.1f * (s % 3);
        if (trial == 7) cost[3] = std::numeric_limits<float>::quiet_NaN();  // a NaN counts as +inf
        for (uint32_t set = 3; set < core::kTreeletSets; ++set) {
            if (core::bit_count(set) < 2) continue;
            const core::TreeletSplit sequential = core::treelet_best_split(set, cost);
            const uint32_t splits = core::treelet_split_count(set);
            std::vector<core::TreeletSplit> lanes(32, core::TreeletSplit{std::numeric_limits<float>::infinity(), 0xFFFFFFFFu});
            std::vector<uint32_t> parts;
            for (uint32_t j = 0; j < splits; ++j) {
                const core::TreeletSplit c = core::treelet_split(set, j, cost);
                parts.push_back(c.part);
                if (core::treelet_better(c, lanes[j % 32])) lanes[j % 32] = c;
            }
            for (int offset = 16; offset > 0; offset >>= 1) {
                std::vector<core::TreeletSplit> next = lanes;
                for (int l = 0; l < 32; ++l) {
                    if (core::treelet_better(lanes[l ^ offset], lanes[l])) next[l] = lanes[l ^ offset];
                }
                lanes = next;
            }
            for (int l = 0; l < 32; ++l) {
                ASSERT_EQ(lanes[l].part, sequential.part) << "set " << set << " trial " << trial << " lane " << l;
            }
            // treelet_split numbers exactly the proper parts holding the lowest leaf, in increasing order.
            ASSERT_TRUE(std::is_sorted(parts.begin(), parts.end())) << set;
            uint32_t expected = 0;
            for (uint32_t p = 1; p < set; ++p) expected += (p & set) == p && (p & set & (0u - set)) ? 1u : 0u;
            ASSERT_EQ(parts.size(), expected) << set;
            for (uint32_t p : parts) ASSERT_TRUE((p & set) == p && p != set && (p & (set & (0u - set)))) << set;
        }
    }
}

TEST(TreeletDp, TheSizeTableListsEverySubsetOnceBySize) {
    const core::TreeletSetsBySize& t = core::kTreeletSetsBySize;
    std::vector<int> seen(core::kTreeletSets, 0);
    for (uint32_t k = 0; k <= core::kTreeletLeaves; ++k) {
        for (uint32_t i = t.start[k]; i < t.start[k + 1]; ++i) {
            EXPECT_EQ(core::bit_count(t.sets[i]), k);
            if (i > t.start[k]) {
                EXPECT_LT(t.sets[i - 1], t.sets[i]);
            }
            ++seen[t.sets[i]];
        }
    }
    for (uint32_t s = 0; s < core::kTreeletSets; ++s) EXPECT_EQ(seen[s], 1) << s;
}

TEST(Treelet, RestructuringKeepsLeavesAndLowersTheSah) {
    std::vector<bvhf_test::NamedMesh> meshes = bvhf_test::adversarial_corpus();
    meshes.push_back({"clustered 20000", bvhf_test::clustered_soup(20000, 3)});
    for (const bvhf_test::NamedMesh& m : meshes) {
        for (Builder b : {Builder::lbvh, Builder::hploc, Builder::sah}) {
            const Bvh before = build(m.mesh, b);
            Bvh after = before;
            cpu::optimise_treelets(after, 3);
            const std::string what = m.name + " / " + builder_name(b);
            expect_valid_restructuring(before, after, what);
            EXPECT_LE(bvh_stats(after).sah_cost, bvh_stats(before).sah_cost * (1 + 1e-6)) << what;
        }
    }
}

TEST(Treelet, RestructuringImprovesLbvhTreesOnRealMeshes) {
    for (const char* name : {"bunny", "sponza"}) {
        const WorkloadScene* ws = find_workload_scene(name);
        BVHF_SHARED_OR_SKIP(path, ws->mesh);
        const Mesh mesh = load_workload_scene(*ws, bvhf_test::shared_dir()).mesh;
        const Bvh lbvh = build(mesh, Builder::lbvh);
        const Bvh trbvh = build(mesh, Builder::lbvh, 3);
        expect_valid_restructuring(lbvh, trbvh, name);
        // Karras and Aila 2013 (table 1) lower LBVH's SAH cost by a fifth or more on their scenes;
        // here at least a tenth.
        EXPECT_LT(bvh_stats(trbvh).sah_cost, 0.9 * bvh_stats(lbvh).sah_cost) << name;
    }
}

TEST(Treelet, OverflowingAreasStillGiveAValidTree) {
    // Triangles spread over +-1e38: every box area above the leaves overflows to +inf (and a flat
    // one may give inf * 0 = NaN), so costs tie at +inf; the tree must stay whole.
    Mesh mesh = bvhf_test::random_soup(3000, 6, 0.01f);
    for (Vec3& v : mesh.vertices) v = v * 1e38f;
    for (size_t i = 0; i < 30; ++i) mesh.vertices[i].z = 0.0f;  // a few flat triangles
    for (Builder b : {Builder::lbvh, Builder::hploc}) {
        const Bvh before = build(mesh, b);
        Bvh after = before;
        cpu::optimise_treelets(after, 3);
        expect_valid_restructuring(before, after, std::string("overflow / ") + builder_name(b));
    }
}

TEST(Treelet, TheTreeDoesNotDependOnTheThreadCount) {
    const Mesh mesh = bvhf_test::clustered_soup(60000, 5);
    const Bvh base = build(mesh, Builder::lbvh);
    const int threads = omp_get_max_threads();
    std::vector<Bvh> results;
    for (int t : {1, 2, 4}) {
        omp_set_num_threads(t);
        Bvh b = base;
        cpu::optimise_treelets(b, 3);
        results.push_back(std::move(b));
    }
    omp_set_num_threads(threads);
    for (size_t i = 1; i < results.size(); ++i) {
        ASSERT_EQ(0, std::memcmp(results[0].nodes.data(), results[i].nodes.data(), base.nodes.size() * sizeof(BvhNode)));
        EXPECT_EQ(results[0].depth_bound, results[i].depth_bound);
    }
}

TEST(Treelet, RoundsAreCheckedAndZeroChangesNothing) {
    const Mesh mesh = bvhf_test::random_soup(500, 4);
    const Bvh base = build(mesh, Builder::hploc);
    Bvh same = base;
    EXPECT_EQ(cpu::optimise_treelets(same, 0), 0u);
    EXPECT_EQ(0, std::memcmp(base.nodes.data(), same.nodes.data(), base.nodes.size() * sizeof(BvhNode)));
    Bvh changed = base;
    EXPECT_GT(cpu::optimise_treelets(changed, 1), 0u);
    EXPECT_THROW(cpu::optimise_treelets(changed, core::kMaxTreeletRounds + 1), Error);
    BuildOptions o;
    o.treelet_rounds = 9;
    EXPECT_THROW(build_bvh_cpu(mesh, o), Error);
}
