// Triangle splitting (core/split.h, src/cpu/split_cpu.cpp) against exact expectations and brute
// force: the grid plane picked is the one worked out by hand, the cube root is std::cbrt's to
// 1e-10, every point of a split triangle lies in one of its references' boxes, the budget is kept,
// the references do not depend on the thread count, split trees validate and answer rays exactly
// as brute force does, lower LBVH's SAH cost where triangles are long, and the queries that would
// count a triangle twice refuse them.
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "accel/tree_report.h"
#include "bvhforge/accel.h"
#include "bvhforge/bvh.h"
#include "bvhforge/error.h"
#include "bvhforge/tools/scene.h"
#include "core/split.h"
#include "cpu/builders_cpu.h"
#include "cpu/query_cpu.h"
#include "support/synthetic.h"
#include "support/test_support.h"

using namespace bvhforge;

namespace {

void add_triangle(Mesh& m, Vec3 a, Vec3 b, Vec3 c) {
    const uint32_t base = static_cast<uint32_t>(m.vertices.size());
    m.vertices.insert(m.vertices.end(), {a, b, c});
    m.triangles.push_back({base, base + 1, base + 2});
}

/// Small triangles in the unit cube with long thin slivers across it: diagonal ones, whose boxes
/// are far larger than they are, and axis-aligned ones, whose boxes are tight but cross the
/// grid's most important planes.
Mesh slivers(uint32_t small, uint32_t long_ones, uint32_t seed) {
    Mesh m = bvhf_test::random_soup(small, seed, 0.01f);
    std::mt19937 rng(seed + 1);
    std::uniform_real_distribution<float> u(0.0f, 1.0f), w(-0.004f, 0.004f);
    for (uint32_t k = 0; k < long_ones; ++k) {
        const Vec3 a{u(rng), u(rng), u(rng)}, b{u(rng), u(rng), u(rng)};
        if (k % 4 == 0) {
            add_triangle(m, Vec3{0.0f, a.y, a.z}, Vec3{1.0f, a.y, a.z}, Vec3{0.5f, a.y + 0.01f, a.z});  // along x
        } else {
            add_triangle(m, a, b, Vec3{b.x + w(rng), b.y + w(rng), b.z + w(rng)});
        }
    }
    m.name = "slivers";
    return m;
}

Vec3 at(const Mesh& m, uint32_t tri, int corner) {
    const TriangleIndices& t = m.triangles[tri];
    return m.vertices[corner == 0 ? t.v0 : (corner == 1 ? t.v1 : t.v2)];
}

bool inside(const Aabb& b, Vec3 p) {
    return b.lo.x <= p.x && p.x <= b.hi.x && b.lo.y <= p.y && p.y <= b.hi.y && b.lo.z <= p.z && p.z <= b.hi.z;
}

/// Rays from around the unit cube through random points in it.
std::vector<Ray> rays_through_the_cube(uint32_t n, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> out(-0.5f, 1.5f), in(0.0f, 1.0f);
    std::vector<Ray> rays;
    for (uint32_t k = 0; k < n; ++k) {
        const Vec3 o{out(rng), out(rng), out(rng)}, t{in(rng), in(rng), in(rng)};
        rays.push_back(Ray{o, 0.0f, core::normalize(t - o), 1e30f});
    }
    return rays;
}

BuildOptions with_split(Builder b, float budget) {
    BuildOptions o;
    o.builder = b;
    o.split_budget = budget;
    return o;
}

}  // namespace

TEST(SplitPlane, TheMostImportantCrossedPlaneIsTheHighestDifferingCellBit) {
    // Cells of size 1 over [0, 1024]^3.
    const core::SplitGrid g = core::split_grid(Aabb{{0, 0, 0}, {1024, 1024, 1024}});
    ASSERT_EQ(g.cell.x, 1.0f);
    // x spans cells 100..700: 100 ^ 700 has its highest bit at 9, so the plane at 512 (level 9,
    // importance 3 * 9 + 2); y spans 10..20 (level 4), z none.
    core::SplitPlane p = core::best_split_plane(g, Aabb{{100.5f, 10.5f, 3.2f}, {700.5f, 20.5f, 3.7f}});
    EXPECT_EQ(p.axis, 0);
    EXPECT_EQ(p.pos, 512.0f);
    EXPECT_EQ(p.importance, 29);
    // x spans cells 300..400 (level 7, importance 23), z spans 0..1023 (level 9, importance 27).
    p = core::best_split_plane(g, Aabb{{300.5f, 0, 0.5f}, {400.5f, 1, 1023.5f}});
    EXPECT_EQ(p.axis, 2);
    EXPECT_EQ(p.pos, 512.0f);
    EXPECT_EQ(p.importance, 27);
    // A box ending exactly on a plane does not cross it: [512, 700] gives 640 (level 7).
    p = core::best_split_plane(g, Aabb{{512, 0, 0}, {700.5f, 0.5f, 0.5f}});
    EXPECT_EQ(p.axis, 0);
    EXPECT_EQ(p.pos, 640.0f);
    p = core::best_split_plane(g, Aabb{{100.5f, 0, 0}, {512, 0.5f, 0.5f}});
    EXPECT_EQ(p.pos, 256.0f);
    // Inside one cell: no plane; and a flat scene axis has none either.
    EXPECT_EQ(core::best_split_plane(g, Aabb{{5.1f, 5.1f, 5.1f}, {5.9f, 5.9f, 5.9f}}).importance, -1);
    const core::SplitGrid flat = core::split_grid(Aabb{{0, 0, 2}, {1024, 1024, 2}});
    EXPECT_EQ(core::best_split_plane(flat, Aabb{{5.1f, 5.1f, 2}, {5.9f, 5.9f, 2}}).importance, -1);
}

TEST(SplitPriority, CubeRootAndPriorityMatchTheirFormulas) {
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> e(-60.0, 60.0);
    for (int k = 0; k < 20000; ++k) {
        const double x = std::pow(2.0, e(rng));
        EXPECT_NEAR(core::cube_root(x), std::cbrt(x), 1e-10 * std::cbrt(x)) << x;
    }
    EXPECT_EQ(core::cube_root(0.0), 0.0);
    EXPECT_EQ(core::cube_root(-1.0), 0.0);
    EXPECT_EQ(core::cube_root(std::numeric_limits<double>::quiet_NaN()), 0.0);
    // A right triangle in the xy plane across x = 512: box area 2 * 600 * 100, ideal |c.z| = 600 * 100,
    // importance 29 (the x plane at 512 beats y's level 6 plane).
    const core::SplitGrid g = core::split_grid(Aabb{{0, 0, 0}, {1024, 1024, 1024}});
    const Vec3 a{100.5f, 10.5f, 5}, b{700.5f, 10.5f, 5}, c{100.5f, 110.5f, 5};
    const double expected = std::cbrt(60000.0 * std::pow(2.0, 29));
    EXPECT_NEAR(core::split_priority(g, a, b, c), expected, 1e-12 * expected);
    // Fixed point and shares.
    EXPECT_EQ(core::split_weight(2.0, 4.0), 1ull << 30);
    EXPECT_EQ(core::split_weight(4.0, 4.0), 1ull << 31);
    EXPECT_EQ(core::split_weight(0.0, 4.0), 0ull);
    EXPECT_EQ(core::split_count(1ull << 30, 1ull << 31, 10), 5u);
    EXPECT_EQ(core::split_count(1ull << 31, 1ull << 31, 1000), core::kMaxSplitsPerTriangle);
    EXPECT_EQ(core::split_count(5, 0, 1000), 0u);
}

TEST(SplitTriangles, EveryPointOfATriangleLiesInOneOfItsReferences) {
    const Mesh mesh = slivers(2000, 400, 7);
    for (float budget : {0.3f, 1.0f, 4.0f}) {
        const cpu::References refs = cpu::split_triangles(mesh, budget);
        const uint32_t n = static_cast<uint32_t>(mesh.triangles.size());
        ASSERT_GE(refs.triangles.size(), n);
        ASSERT_LE(refs.triangles.size(), n + uint64_t(budget * float(n)));
        EXPECT_GT(refs.triangles.size(), n + uint64_t(budget * float(n)) / 2) << "the budget is mostly spent";
        // References come in triangle order, each triangle's together.
        std::vector<uint32_t> first(n + 1, 0), count(n, 0);
        for (size_t r = 0; r < refs.triangles.size(); ++r) {
            ASSERT_LT(refs.triangles[r], n);
            if (r > 0) {
                ASSERT_GE(refs.triangles[r], refs.triangles[r - 1]);
            }
            ++count[refs.triangles[r]];
        }
        for (uint32_t t = 0; t < n; ++t) {
            ASSERT_GE(count[t], 1u);
            ASSERT_LE(count[t], core::kMaxSplitsPerTriangle + 1);
            first[t + 1] = first[t] + count[t];
        }
        uint32_t split_ones = 0;
        for (uint32_t t = 0; t < n; ++t) {
            const Vec3 a = at(mesh, t, 0), b = at(mesh, t, 1), c = at(mesh, t, 2);
            const Aabb tri = core::triangle_bounds(a, b, c);
            split_ones += count[t] > 1;
            for (uint32_t r = first[t]; r < first[t + 1]; ++r) {
                ASSERT_TRUE(core::contains(tri, refs.boxes[r])) << "reference " << r << " leaves triangle " << t << "'s box";
            }
            // Points on a barycentric grid, edges and corners included, each the float nearest a
            // true point of the triangle (computed in double): a box with float faces that holds
            // the true point holds its nearest float too.
            constexpr int kSteps = 24;
            for (int i = 0; i <= kSteps; ++i) {
                for (int j = 0; i + j <= kSteps; ++j) {
                    const double u = double(i) / kSteps, v = double(j) / kSteps, w = 1.0 - u - v;
                    auto mix = [&](float x0, float x1, float x2) { return float(w * x0 + u * x1 + v * x2); };
                    const Vec3 p{mix(a.x, b.x, c.x), mix(a.y, b.y, c.y), mix(a.z, b.z, c.z)};
                    bool covered = false;
                    for (uint32_t r = first[t]; r < first[t + 1] && !covered; ++r) covered = inside(refs.boxes[r], p);
                    ASSERT_TRUE(covered) << "budget " << budget << ": point (" << u << ", " << v << ") of triangle " << t
                                         << " is in none of its " << count[t] << " references";
                }
            }
            // The points where the triangle's edges cross the planes the split cut along (every
            // face of every reference box), computed in double: the clipped polygons' corners,
            // whose float coordinates round.
            const Vec3 corner[3] = {a, b, c};
            for (uint32_t r = first[t]; r < first[t + 1] && count[t] > 1; ++r) {
                for (int axis = 0; axis < 3; ++axis) {
                    for (float plane : {core::get(refs.boxes[r].lo, axis), core::get(refs.boxes[r].hi, axis)}) {
                        for (int e = 0; e < 3; ++e) {
                            const Vec3 p0 = corner[e], p1 = corner[(e + 1) % 3];
                            const double x0 = core::get(p0, axis), x1 = core::get(p1, axis);
                            if (!((x0 < plane && plane < x1) || (x1 < plane && plane < x0))) continue;
                            const double s = (double(plane) - x0) / (x1 - x0);
                            auto lerp = [&](float q0, float q1) { return float(q0 + s * (double(q1) - q0)); };
                            const Vec3 p{lerp(p0.x, p1.x), lerp(p0.y, p1.y), lerp(p0.z, p1.z)};
                            bool covered = false;
                            for (uint32_t k = first[t]; k < first[t + 1] && !covered; ++k) covered = inside(refs.boxes[k], p);
                            ASSERT_TRUE(covered) << "budget " << budget << ": the crossing of edge " << e << " of triangle " << t
                                                 << " with plane " << plane << " (axis " << axis << ") is in none of its references";
                        }
                    }
                }
            }
        }
        EXPECT_GT(split_ones, 100u) << "budget " << budget;
    }
}

TEST(SplitTriangles, TheReferencesDoNotDependOnTheThreadCount) {
    const Mesh mesh = slivers(40000, 4000, 9);
    const int threads = omp_get_max_threads();
    std::vector<cpu::References> results;
    for (int t : {1, 2, 3}) {
        omp_set_num_threads(t);
        results.push_back(cpu::split_triangles(mesh, 0.5f));
    }
    omp_set_num_threads(threads);
    for (size_t i = 1; i < results.size(); ++i) {
        ASSERT_EQ(results[0].triangles, results[i].triangles);
        ASSERT_EQ(0, std::memcmp(results[0].boxes.data(), results[i].boxes.data(), results[0].boxes.size() * sizeof(Aabb)));
    }
}

TEST(SplitTrees, ValidateAndAnswerRaysAsBruteForceDoes) {
    std::vector<bvhf_test::NamedMesh> meshes = bvhf_test::adversarial_corpus();
    meshes.push_back({"slivers", slivers(5000, 800, 11)});
    const std::vector<Ray> rays = rays_through_the_cube(6000, 5);
    for (const auto& m : meshes) {
        std::vector<Hit> oracle(rays.size());
        closest_hit_brute_force_cpu(m.mesh, rays, oracle);
        for (Builder b : {Builder::lbvh, Builder::hploc, Builder::sah, Builder::sweep}) {
            for (TraceLayout layout : {TraceLayout::bvh2, TraceLayout::wide8, TraceLayout::automatic}) {
                BuildOptions o = with_split(b, 1.0f);
                o.layout = layout;
                o.max_leaf_size = 4;
                const std::string what = m.name + " / " + builder_name(b) + " / " + trace_layout_name(layout);
                Accel accel(Device::cpu());
                accel.build(m.mesh, o);
                ASSERT_NO_THROW(accel.validate()) << what;
                const std::vector<Hit> hits = accel.closest_hit(rays);
                for (size_t i = 0; i < rays.size(); ++i) {
                    ASSERT_EQ(0, std::memcmp(&hits[i], &oracle[i], sizeof(Hit))) << what << " ray " << i;
                }
            }
        }
    }
}

TEST(SplitTrees, LowerTheSahCostOfLbvhWhereTrianglesAreLong) {
    const Mesh mesh = slivers(20000, 2000, 13);
    BuildOptions plain;
    plain.builder = Builder::lbvh;
    const double before = bvh_stats(build_bvh_cpu(mesh, plain)).sah_cost;
    const double after = bvh_stats(build_bvh_cpu(mesh, with_split(Builder::lbvh, 0.3f))).sah_cost;
    EXPECT_LT(after, 0.9 * before) << before << " -> " << after;
}

TEST(SplitTrees, LowerTheSahCostOfSponza) {
    const WorkloadScene* ws = find_workload_scene("sponza");
    BVHF_SHARED_OR_SKIP(path, ws->mesh);
    const Mesh mesh = load_workload_scene(*ws, bvhf_test::shared_dir()).mesh;
    for (Builder b : {Builder::lbvh, Builder::hploc}) {
        BuildOptions plain;
        plain.builder = b;
        const Bvh split = build_bvh_cpu(mesh, with_split(b, 0.3f));
        EXPECT_NO_THROW(validate_bvh(split, mesh)) << builder_name(b);
        // Karras and Aila (2013, table 2) report splitting's largest gains on architectural scenes;
        // on Sponza's LBVH here about 40% lower, on H-PLOC's a few per cent.
        EXPECT_LT(bvh_stats(split).sah_cost, (b == Builder::lbvh ? 0.8 : 1.0) * bvh_stats(build_bvh_cpu(mesh, plain)).sah_cost)
            << builder_name(b);
    }
}

TEST(SplitTrees, TheValidatorFindsALostReference) {
    const Mesh mesh = slivers(500, 100, 17);
    Bvh bvh = build_bvh_cpu(mesh, with_split(Builder::lbvh, 1.0f));
    ASSERT_NO_THROW(validate_bvh(bvh, mesh));
    ASSERT_GT(bvh.prim_ids.size(), mesh.triangles.size());
    // A split triangle's slot handed to its neighbour: that slot's leaf no longer meets the
    // triangle it claims, or the triangle's remaining leaves no longer span it.
    Bvh broken = bvh;
    for (size_t s = 0; s < broken.prim_ids.size(); ++s) {
        // Every slot of one long triangle re-pointed to triangle 0 (a small one far from it).
        if (bvh.prim_ids[s] == mesh.triangles.size() - 1) {
            broken.prim_ids[s] = 0;
            broken.triangles[s] = bvh.triangles[0];
            for (size_t k = 0; k < bvh.prim_ids.size(); ++k) {
                if (bvh.prim_ids[k] == 0) broken.triangles[s] = bvh.triangles[k];
            }
        }
    }
    EXPECT_THROW(validate_bvh(broken, mesh), Error);
}

TEST(SplitTrees, QueriesThatCountTrianglesRefuseThemAndTheBudgetIsChecked) {
    const Mesh mesh = slivers(500, 100, 19);
    Accel accel(Device::cpu());
    accel.build(mesh, with_split(Builder::hploc, 0.5f));
    const std::vector<Ray> rays = rays_through_the_cube(10, 1);
    std::vector<uint32_t> count(rays.size());
    AllHitsOutputs out;
    out.count = host_view(count.data(), count.size());
    try {
        accel.all_hits(ray_batch(rays), out);
        ADD_FAILURE() << "all_hits took a split tree";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("triangle splitting"), std::string::npos) << e.what();
    }
    QueryOptions brute;
    brute.brute_force = true;
    EXPECT_NO_THROW(accel.all_hits(ray_batch(rays), out, brute));  // no tree: nothing counted twice
    EXPECT_THROW(accel.self_overlaps(), Error);
    EXPECT_THROW(accel.course_layout(), Error);
    for (float bad : {-0.1f, 4.5f, std::numeric_limits<float>::quiet_NaN()}) {
        EXPECT_THROW(accel.build(mesh, with_split(Builder::lbvh, bad)), Error) << bad;
    }
    // Budget 0 is no splitting: the tree of the plain build, bit for bit.
    BuildOptions plain;
    plain.builder = Builder::lbvh;
    const Bvh a = build_bvh_cpu(mesh, plain), b = build_bvh_cpu(mesh, with_split(Builder::lbvh, 0.0f));
    ASSERT_EQ(a.nodes.size(), b.nodes.size());
    EXPECT_EQ(0, std::memcmp(a.nodes.data(), b.nodes.data(), a.nodes.size() * sizeof(BvhNode)));
}
