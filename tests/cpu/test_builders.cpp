// CPU builders: structure, boxes, the course layout, Morton order and determinism, on
// synthetic and adversarial inputs.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <functional>
#include <limits>
#include <utility>
#include <vector>

#include "bvhforge/bvh.h"
#include "bvhforge/error.h"
#include "core/math/vec.h"
#include "core/morton.h"
#include "core/sah.h"
#include "support/synthetic.h"
#include "support/tree_compare.h"
#include "support/test_support.h"

using namespace bvhforge;

namespace {

struct Config {
    const char* name;
    BuildOptions options;
};

std::vector<Config> all_configs() {
    BuildOptions lbvh30, lbvh63, sah, sah_small_leaves, sweep, sweep_small_leaves, hploc30, hploc63;
    lbvh63.morton = MortonBits::bits63;
    hploc30.builder = hploc63.builder = Builder::hploc;
    hploc63.morton = MortonBits::bits63;
    sah.builder = Builder::sah;
    sah_small_leaves.builder = Builder::sah;
    sah_small_leaves.max_leaf_size = 1;
    sah_small_leaves.sah_bins = 8;
    sweep.builder = sweep_small_leaves.builder = Builder::sweep;
    sweep_small_leaves.max_leaf_size = 1;
    return {{"lbvh30", lbvh30}, {"lbvh63", lbvh63}, {"sah", sah}, {"sah leaf1 bins8", sah_small_leaves},
            {"sweep", sweep}, {"sweep leaf1", sweep_small_leaves}, {"hploc30", hploc30}, {"hploc63", hploc63}};
}

bool same_box(const Aabb& a, const Aabb& b) { return std::memcmp(&a, &b, sizeof(Aabb)) == 0; }

/// Every internal box is exactly the union of its children, every leaf box exactly its triangles'.
void expect_tight_boxes(const Bvh& bvh, const std::string& what) {
    for (size_t id = 0; id < bvh.nodes.size(); ++id) {
        const BvhNode& n = bvh.nodes[id];
        Aabb expected = core::empty_aabb();
        if (n.is_leaf()) {
            for (uint32_t s = n.first_slot(); s < n.first_slot() + n.leaf_count(); ++s) {
                const PackedTriangle& t = bvh.triangles[s];
                expected = core::merge(expected, core::triangle_bounds(t.v0, t.v1, t.v2));
            }
        } else {
            expected = core::merge(bvh.nodes[n.left()].bounds, bvh.nodes[n.right()].bounds);
        }
        ASSERT_TRUE(same_box(n.bounds, expected)) << what << ": node " << id;
    }
}

}  // namespace

TEST(Builders, AdversarialCorpusValidates) {
    for (const bvhf_test::NamedMesh& m : bvhf_test::adversarial_corpus()) {
        for (const Config& c : all_configs()) {
            const std::string what = m.name + " / " + c.name;
            Bvh bvh;
            ASSERT_NO_THROW(bvh = build_bvh_cpu(m.mesh, c.options)) << what;
            ASSERT_NO_THROW(validate_bvh(bvh, m.mesh)) << what;
            expect_tight_boxes(bvh, what);
            const BvhStats s = bvh_stats(bvh);
            ASSERT_LE(s.max_depth, bvh.depth_bound) << what;
            ASSERT_EQ(s.leaves + s.internal_nodes, bvh.nodes.size()) << what;
            ASSERT_EQ(s.internal_nodes + 1, s.leaves) << what << ": a binary tree has one more leaf than inner nodes";
            if (!is_top_down_sah(c.options.builder) || c.options.max_leaf_size == 1) {
                ASSERT_EQ(bvh.nodes.size(), 2 * m.mesh.triangles.size() - 1) << what;
            }
            ASSERT_LE(s.leaf_size_histogram.size(), largest_leaf_bound(c.options) + 1) << what;
        }
    }
}

TEST(Builders, LeavesAreInCodeThenIdOrderInEachMortonLayout) {
    // The sort phase, checked against codes computed here from scratch: the course layout
    // (centroids, each axis scaled alone) is LBVH's default, the cubic one (box centres, one
    // scale) H-PLOC's.
    struct Case {
        Builder builder;
        MortonLayout layout;
        bool cubic;
    };
    const Case cases[] = {{Builder::lbvh, MortonLayout::automatic, false}, {Builder::lbvh, MortonLayout::cubic, true},
                          {Builder::hploc, MortonLayout::automatic, true}, {Builder::hploc, MortonLayout::course, false}};
    for (const Case& cs : cases) {
        for (const bvhf_test::NamedMesh& m : bvhf_test::adversarial_corpus()) {
            const Mesh& mesh = m.mesh;
            const auto point = [&](const TriangleIndices& t) {
                return core::morton_point(cs.cubic, mesh.vertices[t.v0], mesh.vertices[t.v1], mesh.vertices[t.v2]);
            };
            Aabb bounds = core::empty_aabb();
            for (const auto& t : mesh.triangles) bounds = core::grow(bounds, point(t));
            const core::MortonFrame frame = core::morton_frame(bounds, cs.cubic);
            std::vector<std::pair<uint32_t, uint32_t>> expected;
            for (uint32_t i = 0; i < mesh.triangles.size(); ++i) {
                const Vec3 u = core::to_unit_cube(frame, point(mesh.triangles[i]));
                expected.push_back({core::morton3d_30(u.x, u.y, u.z), i});
            }
            std::sort(expected.begin(), expected.end());
            BuildOptions options;
            options.builder = cs.builder;
            options.morton_layout = cs.layout;
            const Bvh bvh = build_bvh_cpu(mesh, options);
            for (size_t k = 0; k < expected.size(); ++k) {
                ASSERT_EQ(bvh.prim_ids[k], expected[k].second)
                    << m.name << " slot " << k << " builder " << int(cs.builder) << " cubic " << cs.cubic;
            }
        }
    }
}

TEST(Builders, CourseLayoutExport) {
    for (const bvhf_test::NamedMesh& m : bvhf_test::adversarial_corpus()) {
        for (const char* builder : {"lbvh", "hploc", "sah leaf1"}) {
            BuildOptions o;
            if (std::string(builder) == "hploc") o.builder = Builder::hploc;
            if (std::string(builder) == "sah leaf1") {
                o.builder = Builder::sah;
                o.max_leaf_size = 1;
            }
            const Bvh bvh = build_bvh_cpu(m.mesh, o);
            const CourseBvh course = export_course_layout(bvh);
            const uint32_t n = static_cast<uint32_t>(m.mesh.triangles.size());
            const std::string what = m.name + " / " + builder;
            ASSERT_EQ(course.nodes.size(), 2 * size_t(n) - 1) << what;
            ASSERT_EQ(course.leaf_to_triangle.size(), n) << what;
            // Leaves N-1+i: no children, box of triangle leaf_to_triangle[i].
            for (uint32_t i = 0; i < n; ++i) {
                const CourseNode& leaf = course.nodes[n - 1 + i];
                ASSERT_EQ(leaf.left, 0xFFFFFFFFu) << what;
                ASSERT_EQ(leaf.right, 0xFFFFFFFFu) << what;
                const auto& t = m.mesh.triangles[course.leaf_to_triangle[i]];
                const Aabb box = core::triangle_bounds(m.mesh.vertices[t.v0], m.mesh.vertices[t.v1], m.mesh.vertices[t.v2]);
                ASSERT_TRUE(same_box(leaf.bounds, box)) << what << " leaf " << i;
            }
            // Internal nodes 0..N-2: children in range, each node the child of exactly one parent
            // except the root, boxes the exact union of the children's.
            std::vector<int> parents(course.nodes.size(), 0);
            for (uint32_t i = 0; i + 1 < n; ++i) {
                const CourseNode& node = course.nodes[i];
                ASSERT_LT(node.left, course.nodes.size()) << what;
                ASSERT_LT(node.right, course.nodes.size()) << what;
                parents[node.left]++;
                parents[node.right]++;
                ASSERT_TRUE(same_box(node.bounds, core::merge(course.nodes[node.left].bounds, course.nodes[node.right].bounds)))
                    << what << " node " << i;
            }
            ASSERT_EQ(parents[0], 0) << what;
            for (size_t k = 1; k < parents.size(); ++k) ASSERT_EQ(parents[k], 1) << what << " node " << k;
        }
    }
}

TEST(Builders, CourseExportRejectsMultiTriangleLeaves) {
    BuildOptions o;
    o.builder = Builder::sah;
    const Bvh bvh = build_bvh_cpu(bvhf_test::random_soup(2000, 3), o);
    ASSERT_LT(bvh.nodes.size(), 2 * 2000u - 1) << "expected multi-triangle leaves";
    EXPECT_THROW(export_course_layout(bvh), Error);
}

TEST(Builders, DeterministicAcrossRuns) {
    const Mesh mesh = bvhf_test::clustered_soup(20000, 4);
    for (const Config& c : all_configs()) {
        if (c.options.builder == Builder::hploc) continue;  // numbering follows the schedule; see HplocTreesAgree
        const Bvh a = build_bvh_cpu(mesh, c.options), b = build_bvh_cpu(mesh, c.options);
        ASSERT_EQ(a.nodes.size(), b.nodes.size()) << c.name;
        ASSERT_EQ(0, std::memcmp(a.nodes.data(), b.nodes.data(), a.nodes.size() * sizeof(BvhNode))) << c.name;
        ASSERT_EQ(a.prim_ids, b.prim_ids) << c.name;
    }
}

TEST(Builders, SahLeavesRespectTheLimitAndBeatLbvh) {
    const Mesh mesh = bvhf_test::random_soup(50000, 5, 0.02f);
    BuildOptions sah;
    sah.builder = Builder::sah;
    BuildOptions lbvh;
    lbvh.builder = Builder::lbvh;
    const BvhStats s = bvh_stats(build_bvh_cpu(mesh, sah));
    const BvhStats l = bvh_stats(build_bvh_cpu(mesh, lbvh));
    ASSERT_LE(s.leaf_size_histogram.size(), sah.max_leaf_size + 1);
    EXPECT_LT(s.sah_cost, l.sah_cost) << "binned SAH should beat LBVH on SAH cost";
    EXPECT_GT(s.sah_cost, 1.0);
}

TEST(Builders, SahCostOfAHandBuiltTree) {
    // Two unit-area-ish leaves under one root: cost = (1.2 * A(root) + A(l) * 1 + A(r) * 1) / A(root).
    Mesh m;
    m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {3, 0, 0}, {4, 0, 0}, {3, 1, 1}};
    m.triangles = {{0, 1, 2}, {3, 4, 5}};
    const Bvh bvh = build_bvh_cpu(m);
    const double root = core::surface_area(bvh.nodes[0].bounds);
    const double left = core::surface_area(bvh.nodes[bvh.nodes[0].left()].bounds);
    const double right = core::surface_area(bvh.nodes[bvh.nodes[0].right()].bounds);
    EXPECT_NEAR(bvh_stats(bvh).sah_cost, (1.2 * root + left + right) / root, 1e-9);
}

TEST(Builders, InvalidMeshesAreRejected) {
    Mesh empty;
    EXPECT_THROW(build_bvh_cpu(empty), Error);
    Mesh bad_index = bvhf_test::random_soup(3, 1);
    bad_index.triangles[1].v2 = 1000;
    try {
        build_bvh_cpu(bad_index);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("triangle 1"), std::string::npos) << e.what();
    }
    Mesh nan = bvhf_test::random_soup(3, 1);
    nan.vertices[4].y = std::numeric_limits<float>::quiet_NaN();
    try {
        build_bvh_cpu(nan);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("vertex 4"), std::string::npos) << e.what();
    }
}

TEST(Builders, HplocTreesAreTheSameAcrossRunsNodeForNode) {
    // Warps run in parallel, in whatever order the threads take them; the tree and its numbering
    // (ids taken from the free ids each range hands up) must not depend on the schedule.
    const Mesh mesh = bvhf_test::clustered_soup(40000, 6);
    BuildOptions o;
    o.builder = Builder::hploc;
    const Bvh a = build_bvh_cpu(mesh, o), b = build_bvh_cpu(mesh, o);
    const bvhf_test::CanonicalTree ca = bvhf_test::canonical(a), cb = bvhf_test::canonical(b);
    ASSERT_EQ(ca.sets, cb.sets);
    ASSERT_EQ(ca.boxes, cb.boxes);
    ASSERT_EQ(0, std::memcmp(a.nodes.data(), b.nodes.data(), a.nodes.size() * sizeof(BvhNode)));
    ASSERT_EQ(0, std::memcmp(a.trace.data(), b.trace.data(), a.trace.size() * sizeof(TraceNode)));
    EXPECT_EQ(bvh_stats(a).sah_cost, bvh_stats(b).sah_cost);
    EXPECT_EQ(a.depth_bound, bvh_stats(a).max_depth);
}

TEST(Builders, HplocBeatsLbvhOnSah) {
    const Mesh mesh = bvhf_test::random_soup(60000, 12, 0.02f);
    BuildOptions hploc;
    hploc.builder = Builder::hploc;
    const double h = bvh_stats(build_bvh_cpu(mesh, hploc)).sah_cost;
    BuildOptions lbvh;
    lbvh.builder = Builder::lbvh;
    const double l = bvh_stats(build_bvh_cpu(mesh, lbvh)).sah_cost;
    EXPECT_LT(h, l);
}

namespace {

/// Wald's binned SAH (IRT 2007, section 3) written plainly, the oracle of the CPU builder: each
/// node merges its triangles' boxes and centroids, bins the centroids on every axis of non-zero
/// extent, sweeps each axis (core::sah_sweep), stops where core::sah_prefers_leaf says, and
/// partitions the ids; coincident centroids are halved by position. Appends the nodes in depth
/// first order, left first, as bvhf_test::canonical lists them (box and sorted ids under it).
void reference_sah_node(const Mesh& mesh, const BuildOptions& o, std::vector<uint32_t>& ids, uint32_t begin,
                        uint32_t end, uint32_t depth, bvhf_test::CanonicalTree& out) {
    Aabb bounds = core::empty_aabb(), cbounds = core::empty_aabb();
    std::vector<Aabb> box(end - begin);
    std::vector<Vec3> centroid(end - begin);
    for (uint32_t s = begin; s < end; ++s) {
        const TriangleIndices t = mesh.triangles[ids[s]];
        const Vec3 a = mesh.vertices[t.v0], b = mesh.vertices[t.v1], c = mesh.vertices[t.v2];
        bounds = core::merge(bounds, core::triangle_bounds(a, b, c));
        cbounds = core::grow(cbounds, core::triangle_centroid(a, b, c));
    }
    std::vector<uint32_t> sorted(ids.begin() + begin, ids.begin() + end);
    std::sort(sorted.begin(), sorted.end());
    out.sets.push_back(sorted);
    out.boxes.push_back({bounds.lo.x, bounds.lo.y, bounds.lo.z, bounds.hi.x, bounds.hi.y, bounds.hi.z});
    const uint32_t n = end - begin, K = o.sah_bins;
    if (n == 1 || depth + 1 >= 64) return;
    const auto centroid_of = [&](uint32_t id) {
        const TriangleIndices t = mesh.triangles[id];
        return core::triangle_centroid(mesh.vertices[t.v0], mesh.vertices[t.v1], mesh.vertices[t.v2]);
    };
    const auto bin_of = [&](uint32_t id, int axis) {
        const float lo = core::get(cbounds.lo, axis), extent = core::get(cbounds.hi, axis) - lo;
        return core::sah_bin_index(core::get(centroid_of(id), axis), lo, static_cast<float>(K) / extent, K);
    };
    core::SahSplit best{std::numeric_limits<float>::infinity(), 0, 0};
    int best_axis = -1;
    for (int axis = 0; axis < 3; ++axis) {
        if (!(core::get(cbounds.hi, axis) - core::get(cbounds.lo, axis) > 0.0f)) continue;
        std::vector<core::SahBin> bins(K, core::SahBin{core::empty_aabb(), 0});
        for (uint32_t s = begin; s < end; ++s) {
            const TriangleIndices t = mesh.triangles[ids[s]];
            core::SahBin& bin = bins[bin_of(ids[s], axis)];
            bin.bounds = core::merge(bin.bounds, core::triangle_bounds(mesh.vertices[t.v0], mesh.vertices[t.v1],
                                                                       mesh.vertices[t.v2]));
            bin.count++;
        }
        std::vector<float> right_area(K);
        std::vector<uint32_t> right_count(K);
        const core::SahSplit split = core::sah_sweep(bins.data(), K, right_area.data(), right_count.data());
        if (split.cost < best.cost) {
            best = split;
            best_axis = axis;
        }
    }
    const double split_cost = best_axis < 0 ? std::numeric_limits<double>::infinity() : double(best.cost);
    if (n <= o.max_leaf_size && core::sah_prefers_leaf(n, core::surface_area(bounds), split_cost)) return;
    uint32_t mid = begin + n / 2;
    if (best_axis >= 0) {
        mid = static_cast<uint32_t>(
            std::partition(ids.begin() + begin, ids.begin() + end,
                           [&](uint32_t id) { return bin_of(id, best_axis) <= best.split_bin; }) -
            ids.begin());
    }
    reference_sah_node(mesh, o, ids, begin, mid, depth + 1, out);
    reference_sah_node(mesh, o, ids, mid, end, depth + 1, out);
}

}  // namespace

TEST(Builders, BinnedSahIsTheReferenceAlgorithmNodeForNode) {
    const std::pair<const char*, Mesh> meshes[] = {
        {"clustered", bvhf_test::clustered_soup(20000, 4)},
        {"random", bvhf_test::random_soup(30000, 9, 0.02f)},
        {"centroids on a line", bvhf_test::centroids_on_a_line(3000)},
        {"identical", bvhf_test::identical_triangles(300)},
        {"duplicated and degenerate", bvhf_test::duplicated_and_degenerate(5000, 3)},
    };
    BuildOptions standard, fine;
    standard.builder = fine.builder = Builder::sah;
    fine.sah_bins = 8;
    fine.max_leaf_size = 1;
    for (const auto& [name, mesh] : meshes) {
        for (const BuildOptions& o : {standard, fine}) {
            std::vector<uint32_t> ids(mesh.triangles.size());
            for (uint32_t i = 0; i < ids.size(); ++i) ids[i] = i;
            bvhf_test::CanonicalTree expected;
            reference_sah_node(mesh, o, ids, 0, static_cast<uint32_t>(ids.size()), 0, expected);
            const bvhf_test::CanonicalTree built = bvhf_test::canonical(build_bvh_cpu(mesh, o));
            ASSERT_EQ(built.sets.size(), expected.sets.size()) << name << ", " << o.sah_bins << " bins";
            for (size_t k = 0; k < expected.sets.size(); ++k) {
                ASSERT_EQ(built.sets[k], expected.sets[k]) << name << ", node " << k;
                ASSERT_EQ(built.boxes[k], expected.boxes[k]) << name << ", node " << k;
            }
        }
    }
}
