// The wide8 layout (the compressed 8-wide BVH of core/cwbvh.h) on every device present: ray
// queries and frames equal brute force for every builder and both triangle tests, bit for bit;
// the tree validates (every triangle once, inside every box above it); refits and leaf
// collapsing keep it right; leaves it cannot take are refused with an Error or, for the automatic
// layout, traced as bvh2. And the encoding's one promise: a quantised box holds its child.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <random>

#include "bvhforge/accel.h"
#include "bvhforge/error.h"
#include "bvhforge/tools/camera_io.h"
#include "bvhforge/tools/scene.h"
#include "core/cwbvh.h"
#include "core/tree.h"
#include "cpu/wide_cpu.h"
#include "support/synthetic.h"
#include "support/test_support.h"

using namespace bvhforge;
using bvhf_test::device_name;
using bvhf_test::devices_under_test;

namespace {

/// Rays through the unit cube from all sides, some starting inside it, a few degenerate.
std::vector<Ray> cube_rays(uint32_t n, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-0.3f, 1.3f), d(-1.0f, 1.0f);
    std::vector<Ray> rays;
    for (uint32_t k = 0; k < n; ++k) {
        Vec3 o{u(rng), u(rng), u(rng)};
        Vec3 dir{d(rng), d(rng), d(rng)};
        if (k % 11 == 0) dir = Vec3{0.0f, 0.0f, d(rng) < 0 ? -1.0f : 1.0f};  // along an axis: inf inverses
        if (k % 13 == 0) dir = Vec3{0.0f, d(rng), d(rng)};
        rays.push_back(Ray{o, k % 5 == 0 ? 0.01f : 0.0f, dir, k % 7 == 0 ? 0.3f : std::numeric_limits<float>::infinity()});
    }
    rays[1].dir = Vec3{0, 0, 0};
    rays[2].origin.x = std::numeric_limits<float>::quiet_NaN();
    return rays;
}

BuildOptions wide8(BuildOptions o) {
    o.layout = TraceLayout::wide8;
    return o;
}

std::vector<BuildOptions> wide8_builders() {
    std::vector<BuildOptions> out;
    for (BuildOptions o : bvhf_test::every_cpu_builder()) out.push_back(wide8(o));
    BuildOptions big_leaves;  // SAH leaves of up to 24 triangles: several slots per BVH2 leaf
    big_leaves.builder = Builder::sah;
    big_leaves.max_leaf_size = 24;
    out.push_back(wide8(big_leaves));
    return out;
}

std::string options_name(const BuildOptions& o) {
    return std::string(builder_name(o.builder)) + "/" + std::to_string(int(o.morton)) + "/leaf" +
           std::to_string(o.max_leaf_size);
}

/// Closest and any hit (skipping each ray's closest triangle) against the CPU's brute force.
void expect_queries_equal_brute_force(Accel& accel, const Mesh& mesh, const std::vector<Ray>& rays,
                                      const std::string& what) {
    Accel oracle(Device::cpu());
    oracle.build(mesh);
    for (TriangleTest test : {TriangleTest::watertight, TriangleTest::moller_trumbore}) {
        const std::vector<Hit> expected = oracle.closest_hit(rays, QueryOptions{test, true});
        const std::vector<Hit> got = accel.closest_hit(rays, QueryOptions{test, false});
        size_t differ = 0;
        for (size_t k = 0; k < rays.size(); ++k) differ += std::memcmp(&expected[k], &got[k], sizeof(Hit)) != 0;
        EXPECT_EQ(differ, 0u) << what << " / " << triangle_test_name(test) << ": closest hits differing from brute force";
        std::vector<int32_t> ignore(rays.size());
        for (size_t k = 0; k < rays.size(); ++k) ignore[k] = expected[k].prim == kNoHit ? -1 : int32_t(expected[k].prim);
        const RayBatch batch = ray_batch(rays);
        std::vector<uint8_t> occluded(rays.size()), oracle_occluded(rays.size());
        accel.any_hit(batch, host_view(occluded.data(), rays.size()), QueryOptions{test, false},
                      host_view(ignore.data(), ignore.size()));
        oracle.any_hit(batch, host_view(oracle_occluded.data(), rays.size()), QueryOptions{test, true},
                       host_view(ignore.data(), ignore.size()));
        EXPECT_EQ(occluded, oracle_occluded) << what << " / " << triangle_test_name(test) << ": any hit";
    }
}

class Wide8On : public testing::TestWithParam<Device> {};

}  // namespace

INSTANTIATE_TEST_SUITE_P(Devices, Wide8On, testing::ValuesIn(devices_under_test()), device_name);

TEST_P(Wide8On, RayQueriesEqualBruteForceForEveryBuilderAndTest) {
    const std::vector<Ray> rays = cube_rays(3000, 5);
    std::vector<bvhf_test::NamedMesh> meshes;
    meshes.push_back({"soup 6000", bvhf_test::random_soup(6000, 3, 0.04f)});
    meshes.push_back({"clustered 3000", bvhf_test::clustered_soup(3000, 4)});
    meshes.push_back({"duplicates and degenerates", bvhf_test::duplicated_and_degenerate(800, 5)});
    meshes.push_back({"identical x40", bvhf_test::identical_triangles(40)});
    meshes.push_back({"line 700", bvhf_test::centroids_on_a_line(700)});
    for (uint32_t n : {1u, 2u, 3u, 4u, 9u, 25u}) meshes.push_back({"soup of " + std::to_string(n), bvhf_test::random_soup(n, n, 0.3f)});
    for (const auto& m : meshes) {
        for (const BuildOptions& o : wide8_builders()) {
            Accel accel(GetParam());
            accel.build(m.mesh, o);
            const std::string what = m.name + " / " + options_name(o);
            ASSERT_NO_THROW(accel.validate()) << what;
            expect_queries_equal_brute_force(accel, m.mesh, rays, what);
        }
    }
}

/// Frames of the standard scenes' cameras through wide8 equal those through bvh2 and brute force.
/// The CPU's brute force is slow, so there it runs on the gnome only; the bvh2 comparison covers
/// the other scenes (bvh2 equals brute force in tests/cpu). On a GPU
/// every scene is compared with brute force too.
TEST_P(Wide8On, FramesEqualBruteForceAndBvh2OnRealMeshes) {
    const bool gpu = GetParam().is_cuda();
    for (const char* name : {"gnome", "bunny", "sponza", "sanfrancisco"}) {
        const WorkloadScene* ws = find_workload_scene(name);
        BVHF_SHARED_OR_SKIP(path, ws->mesh);
        BVHF_SHARED_OR_SKIP(camera_path, ws->camera);
        const Scene s = load_workload_scene(*ws, bvhf_test::shared_dir());
        Camera camera = load_meshlab_camera(camera_path);
        const bool gnome = std::string(name) == "gnome";
        // 320 pixels across keeps the CPU's frames quick.
        const float k = float(camera.width) / 320.0f;
        camera.width = 320;
        camera.height = static_cast<uint32_t>(std::lround(camera.height / k));
        camera.fx /= k, camera.fy /= k, camera.cx /= k, camera.cy /= k;
        Accel accel(GetParam());
        accel.build(s.mesh, wide8({}));
        ASSERT_NO_THROW(accel.validate()) << name;
        Accel bvh2(GetParam());
        BuildOptions binary;
        binary.layout = TraceLayout::bvh2;
        bvh2.build(s.mesh, binary);
        for (TriangleTest test : {TriangleTest::watertight, TriangleTest::moller_trumbore}) {
            RenderOptions ro;
            ro.test = test;
            const Frame got = accel.render(camera, ro);
            const Frame binary_frame = bvh2.render(camera, ro);
            size_t hit = 0;
            for (int32_t id : got.face_ids) hit += id >= 0;
            EXPECT_GT(hit, got.face_ids.size() / 20) << name;
            EXPECT_EQ(bvhf_test::count_frame_differences(got, binary_frame, true), 0u)
                << name << " / " << triangle_test_name(test) << ": pixels differing from the bvh2 layout";
            if (gpu || gnome) {
                RenderOptions brute = ro;
                brute.brute_force = true;
                EXPECT_EQ(bvhf_test::count_frame_differences(got, accel.render(camera, brute), true), 0u)
                    << name << " / " << triangle_test_name(test) << ": pixels differing from brute force";
            }
        }
    }
}

/// Every frame schedule of a GPU (RenderOptions::schedule) gives the fused schedule's frame bit for
/// bit, through both layouts, at a size that is no multiple of the tiles, with 8, 3 and no AO
/// samples; and a frame with no outputs (what benchmarks time) runs through each.
TEST_P(Wide8On, EveryFrameScheduleGivesTheSameFrame) {
    const WorkloadScene* ws = find_workload_scene("sponza");
    BVHF_SHARED_OR_SKIP(path, ws->mesh);
    BVHF_SHARED_OR_SKIP(camera_path, ws->camera);
    const Scene s = load_workload_scene(*ws, bvhf_test::shared_dir());
    Camera camera = load_meshlab_camera(camera_path);
    const float k = float(camera.width) / 173.0f;
    camera.width = 173;
    camera.height = 61;
    camera.fx /= k, camera.fy /= k, camera.cx /= k, camera.cy = 30.5f;
    for (TraceLayout layout : {TraceLayout::bvh2, TraceLayout::wide8}) {
        BuildOptions o;
        o.layout = layout;
        Accel accel(GetParam());
        accel.build(s.mesh, o);
        for (uint32_t samples : {8u, 3u, 0u}) {
            RenderOptions fused;
            fused.ao_samples = samples;
            const Frame expected = accel.render(camera, fused);
            for (FrameSchedule schedule : {FrameSchedule::persistent, FrameSchedule::separate_ao, FrameSchedule::sorted_ao}) {
                RenderOptions ro = fused;
                ro.schedule = schedule;
                const std::string what = std::string(trace_layout_name(layout)) + " / " + frame_schedule_name(schedule) +
                                         " / " + std::to_string(samples) + " samples";
                const Frame got = accel.render(camera, ro);
                EXPECT_EQ(got.ao.size(), expected.ao.size()) << what;
                EXPECT_EQ(bvhf_test::count_frame_differences(got, expected, samples > 0), 0u) << what;
                ASSERT_NO_THROW(accel.render(camera, ro, FrameOutputs{})) << what;
                ASSERT_NO_THROW(accel.synchronize()) << what;
            }
        }
    }
}

TEST_P(Wide8On, RefitAndCollapsedLeavesKeepTheWideTreeRight) {
    Mesh mesh = bvhf_test::random_soup(5000, 8, 0.05f);
    const std::vector<Ray> rays = cube_rays(2000, 9);
    Accel accel(GetParam());
    accel.build(mesh, wide8({}));
    // Move every vertex, then refit: the wide tree is remade from the refitted boxes.
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> jitter(-0.02f, 0.02f);
    for (Vec3& v : mesh.vertices) v = Vec3{v.x + jitter(rng), v.y + jitter(rng), v.z + jitter(rng)};
    accel.refit(host_view(&mesh.vertices[0].x, mesh.vertices.size(), 3));
    ASSERT_NO_THROW(accel.validate());
    expect_queries_equal_brute_force(accel, mesh, rays, "after refit");
    // Leaves of up to 16 triangles: several slots per leaf.
    accel.collapse_leaves(16);
    ASSERT_NO_THROW(accel.validate());
    expect_queries_equal_brute_force(accel, mesh, rays, "collapsed to 16");
}

TEST_P(Wide8On, LeavesBeyondTwentyFourAreRefusedOrTracedAsBvh2) {
    const Mesh mesh = bvhf_test::random_soup(3000, 12, 0.05f);
    const std::vector<Ray> rays = cube_rays(1500, 13);
    BuildOptions big;
    big.builder = Builder::sah;
    big.max_leaf_size = 32;
    Accel accel(GetParam());
    try {
        accel.build(mesh, wide8(big));
        FAIL() << "wide8 with leaves of 32 was accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("at most 24"), std::string::npos) << e.what();
    }
    // The automatic layout takes such a tree as bvh2, on every device (as it does every tree for now).
    accel.build(mesh, big);
    expect_queries_equal_brute_force(accel, mesh, rays, "automatic, leaves of 32");
    // An explicit wide8 tree refuses a collapse beyond 24 and keeps answering as before.
    accel.build(mesh, wide8({}));
    EXPECT_THROW(accel.collapse_leaves(40), Error);
    expect_queries_equal_brute_force(accel, mesh, rays, "after the refused collapse");
}

/// A wide8 tree keeps no BVH2 trace nodes on a GPU (tracing reads the wide tree alone), and what
/// still reads them works: overlaps equal a bvh2 tree's, the downloaded tree validates (its trace
/// nodes made on demand), and a refit after them keeps every query right.
TEST_P(Wide8On, HoldsNoBvh2TraceNodesYetAnswersOverlapsAndDownloads) {
    const Mesh mesh = bvhf_test::random_soup(20000, 9, 0.02f);
    const uint64_t n = mesh.triangles.size();
    BuildOptions o;
    o.builder = Builder::hploc;
    Accel wide(GetParam()), narrow(GetParam());
    wide.build(mesh, wide8(o));
    o.layout = TraceLayout::bvh2;
    narrow.build(mesh, o);
    ASSERT_EQ(wide.trace_layout(), TraceLayout::wide8);
    ASSERT_EQ(narrow.trace_layout(), TraceLayout::bvh2);
    EXPECT_LE(wide.trace_bytes(), core::cw_node_capacity(uint32_t(n), 1) * sizeof(CompressedWideNode) + n * sizeof(PackedTriangle));
    EXPECT_GE(narrow.trace_bytes(), (n - 1) * sizeof(TraceNode) + n * sizeof(PackedTriangle));
    if (GetParam().is_cuda()) {
        // Beside what it traces, the wide8 Accel holds the BVH2's triangles (refit and overlaps
        // read them) and the conversion's task list, but not the BVH2's 64-byte trace nodes.
        const uint64_t wide_rest = wide.memory_bytes() - wide.trace_bytes();
        const uint64_t narrow_rest = narrow.memory_bytes() - narrow.trace_bytes();
        EXPECT_LE(wide_rest, narrow_rest + n * sizeof(PackedTriangle) + n * sizeof(uint32_t) + 4096)
            << "the wide8 tree holds trace nodes it does not read";
    }
    OverlapOptions overlap;
    overlap.margin = 0.001f;
    const OverlapResult got = wide.self_overlaps(overlap), expected = narrow.self_overlaps(overlap);
    EXPECT_GT(expected.pairs.size(), 0u);
    EXPECT_TRUE(got.pairs == expected.pairs) << got.pairs.size() << " pairs against " << expected.pairs.size();
    ASSERT_NO_THROW(wide.validate());
    Mesh moved = mesh;
    for (Vec3& v : moved.vertices) v = Vec3{v.x * 0.9f + 0.05f, v.y, v.z * 1.1f};
    wide.refit(host_view(&moved.vertices[0].x, moved.vertices.size(), 3));
    ASSERT_NO_THROW(wide.validate());
    expect_queries_equal_brute_force(wide, moved, cube_rays(2000, 8), "after overlaps and a refit");
}

/// Boxes inside a parent at scales from 1e-30 to 1e12 and offsets up to 1e6: every quantised box
/// holds its child widened by the margin, every grid step is in range, and the grid is no
/// coarser than it must be (255 steps of 2^e are below twice the parent's extent plus rounding).
TEST(Wide8Encoding, QuantisedBoxesHoldTheirChildrenAtEveryScale) {
    std::mt19937 rng(17);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    for (int trial = 0; trial < 20000; ++trial) {
        const double scale = std::pow(10.0, -30.0 + 42.0 * unit(rng));
        const double offset = (unit(rng) - 0.5) * (trial % 3 == 0 ? 2e6 : 2.0 * scale);
        float lo[3], hi[3], clo[3], chi[3];
        for (int a = 0; a < 3; ++a) {
            const double ext = trial % 17 == 0 && a == 1 ? 0.0 : scale * (0.01 + unit(rng));
            lo[a] = float(offset + scale * unit(rng));
            hi[a] = float(double(lo[a]) + ext);
            const double u0 = unit(rng), u1 = unit(rng);
            clo[a] = float(double(lo[a]) + ext * std::min(u0, u1));
            chi[a] = float(double(lo[a]) + ext * std::max(u0, u1));
            clo[a] = std::max(clo[a], lo[a]);
            chi[a] = std::min(std::max(chi[a], clo[a]), hi[a]);
            if (trial % 19 == 0) clo[a] = lo[a], chi[a] = hi[a];  // the child is the whole parent
        }
        for (int a = 0; a < 3; ++a) {
            const core::CwAxis ax = core::cw_axis(lo[a], hi[a]);
            ASSERT_GE(ax.e, -126);
            ASSERT_LE(ax.e, 127);
            uint8_t ql, qh;
            core::cw_quantise(ax, clo[a], chi[a], ql, qh);
            ASSERT_LE(ql, qh) << trial;
            const double dlo = core::cw_decode(ax.p, ax.scale, ql), dhi = core::cw_decode(ax.p, ax.scale, qh);
            ASSERT_LE(dlo, double(clo[a]) - ax.margin) << "trial " << trial << " axis " << a;
            ASSERT_GE(dhi, double(chi[a]) + ax.margin) << "trial " << trial << " axis " << a;
            const double ulp = std::ldexp(1.0, std::ilogb(std::max(std::fabs(double(lo[a])), std::fabs(double(hi[a])))) - 22);
            ASSERT_LE(255.0 * ax.scale, 2.0 * (double(hi[a]) - double(lo[a])) * (1.0 + 1e-5) + 2.0 * ulp + 255.0 * std::ldexp(1.0, -126))
                << "trial " << trial << ": the grid is coarser than needed";
        }
    }
}

/// The traversal's box test (one FMA per plane on the quantised grid) loses no ray that truly
/// enters a child: nodes at every scale and far from the origin, rays from near and far (up to 10^6
/// times the node's size away), some ending inside the child, some parallel to an axis. The truth
/// is the slab test in double precision; only overlaps thinner than 10^-9 of t are left out.
TEST(Wide8Encoding, TheBoxTestKeepsEveryRayThatEntersAChild) {
    std::mt19937 rng(29);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    uint32_t checked = 0;
    for (int trial = 0; trial < 4000; ++trial) {
        const double scale = std::pow(10.0, -12.0 + 24.0 * unit(rng));
        const double offset = (unit(rng) - 0.5) * (trial % 3 == 0 ? 2e4 * scale : 2.0 * scale);
        CompressedWideNode node{};
        float clo[8][3], chi[8][3];
        core::CwAxis axes[3];
        for (int a = 0; a < 3; ++a) {
            const float lo = float(offset + scale * unit(rng)), hi = float(double(lo) + scale * (0.01 + unit(rng)));
            axes[a] = core::cw_axis(lo, hi);
            for (int s = 0; s < 8; ++s) {
                const double u0 = unit(rng), u1 = unit(rng);
                clo[s][a] = std::max(float(double(lo) + (double(hi) - lo) * std::min(u0, u1)), lo);
                chi[s][a] = std::min(std::max(float(double(lo) + (double(hi) - lo) * std::max(u0, u1)), clo[s][a]), hi);
            }
        }
        node.px = axes[0].p, node.py = axes[1].p, node.pz = axes[2].p;
        node.ex = uint8_t(axes[0].e + 127), node.ey = uint8_t(axes[1].e + 127), node.ez = uint8_t(axes[2].e + 127);
        uint8_t* qlo[3] = {node.qlo_x, node.qlo_y, node.qlo_z};
        uint8_t* qhi[3] = {node.qhi_x, node.qhi_y, node.qhi_z};
        for (int s = 0; s < 8; ++s) {
            node.meta[s] = uint8_t((1u << 5) | s);  // a leaf of one triangle: slot s hits bit s
            for (int a = 0; a < 3; ++a) core::cw_quantise(axes[a], clo[s][a], chi[s][a], qlo[a][s], qhi[a][s]);
        }
        const core::CwNodeWords words = core::load_cw_words(&node, 0);
        for (int k = 0; k < 16; ++k) {
            const int s = k % 8;
            // A point of the child (on a face for some rays), the ray through it from afar.
            double p[3], d[3];
            for (int a = 0; a < 3; ++a) {
                const double f = k % 5 == 0 ? double(k % 2) : unit(rng);
                p[a] = double(clo[s][a]) + (double(chi[s][a]) - clo[s][a]) * f;
                d[a] = unit(rng) * 2.0 - 1.0;
            }
            if (k % 7 == 0) d[k % 3] = 0.0;  // parallel to an axis
            const double away = scale * std::pow(10.0, -1.0 + 7.0 * unit(rng));
            Vec3 origin, dir;
            for (int a = 0; a < 3; ++a) {
                (&dir.x)[a] = float(d[a]);
                (&origin.x)[a] = float(p[a] - double((&dir.x)[a]) * away);
            }
            const float tmax = k % 4 == 0 ? float(away) : std::numeric_limits<float>::infinity();
            const core::RayData ray = core::make_ray_data(origin, dir, 0.0f, tmax);
            // The truth, in double precision.
            double t0 = 0.0, t1 = double(tmax);
            for (int a = 0; a < 3; ++a) {
                const double o = (&origin.x)[a], da = (&dir.x)[a];
                if (da == 0.0) {
                    if (o < clo[s][a] || o > chi[s][a]) t1 = -1.0;
                    continue;
                }
                const double ta = (clo[s][a] - o) / da, tb = (chi[s][a] - o) / da;
                t0 = std::max(t0, std::min(ta, tb));
                t1 = std::min(t1, std::max(ta, tb));
            }
            if (!(t1 - t0 > 1e-9 * std::max(std::fabs(t0), std::fabs(t1)))) continue;
            ++checked;
            const uint32_t hits = core::cw_intersect_children(words, ray, tmax, core::ray_octant(ray));
            ASSERT_TRUE((hits >> s) & 1u) << "trial " << trial << " ray " << k << " slot " << s << " scale " << scale;
        }
    }
    EXPECT_GT(checked, 40000u);
}

namespace {

/// A BVH2 over n random triangles shaped by `split(lo, hi)` (the first slot of the right child),
/// with leaves of up to `leaf` triangles: balanced, left-deep chains and random trees.
template <class Split>
Bvh shaped_bvh2(uint32_t n, uint32_t leaf, std::mt19937& rng, Split split) {
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    Bvh bvh;
    bvh.triangles.resize(n);
    for (uint32_t i = 0; i < n; ++i) {
        const Vec3 c{u(rng), u(rng), u(rng)};
        bvh.triangles[i] = PackedTriangle{c, i, c + Vec3{0.01f, 0, 0}, 0, c + Vec3{0, 0.01f, 0}, 0};
        bvh.prim_ids.push_back(i);
    }
    const auto box_of = [&](uint32_t lo, uint32_t hi) {
        Aabb b = core::empty_aabb();
        for (uint32_t i = lo; i < hi; ++i) {
            for (const Vec3& v : {bvh.triangles[i].v0, bvh.triangles[i].v1, bvh.triangles[i].v2}) b = core::grow(b, v);
        }
        return b;
    };
    bvh.nodes.resize(1);
    const std::function<void(uint32_t, uint32_t, uint32_t)> make = [&](uint32_t node, uint32_t lo, uint32_t hi) {
        bvh.nodes[node].bounds = box_of(lo, hi);
        if (hi - lo <= leaf) {
            bvh.nodes[node].a = lo;
            bvh.nodes[node].b = kLeafFlag | (hi - lo);
            return;
        }
        const uint32_t mid = split(lo, hi);
        const uint32_t left = static_cast<uint32_t>(bvh.nodes.size());
        bvh.nodes.resize(left + 2);
        bvh.nodes[node].a = left;
        bvh.nodes[node].b = left + 1;
        make(left, lo, mid);
        make(left + 1, mid, hi);
    };
    make(0, 0, n);
    return bvh;
}

}  // namespace

/// The GPU allocates core::cw_node_capacity nodes for the wide tree: no tree shape may need more
/// (balanced trees, left- and right-deep chains, random splits; leaves of 1 to 3 triangles, and
/// bigger leaves against their looser bound). Each tree also validates.
TEST(Wide8Encoding, NodeCountStaysWithinTheGpuBound) {
    std::mt19937 rng(5);
    double worst = 0.0;
    for (uint32_t n : {1u, 2u, 3u, 4u, 5u, 9u, 17u, 64u, 100u, 1000u, 4099u}) {
        for (uint32_t leaf : {1u, 2u, 3u, 8u, 24u}) {
            for (int shape = 0; shape < 5; ++shape) {
                const auto split = [&](uint32_t lo, uint32_t hi) -> uint32_t {
                    switch (shape) {
                        case 0: return lo + (hi - lo) / 2;                        // balanced
                        case 1: return lo + 1;                                    // left leaf, right chain
                        case 2: return hi - 1;                                    // left chain, right leaf
                        case 3: return lo + std::min<uint32_t>(4, (hi - lo) / 2); // chain of 4-triangle subtrees
                        default: return lo + 1 + static_cast<uint32_t>(rng() % (hi - lo - 1));
                    }
                };
                const Bvh bvh = shaped_bvh2(n, leaf, rng, split);
                const CwBvh wide = build_cwbvh(bvh);
                const uint32_t capacity = core::cw_node_capacity(n, leaf);
                ASSERT_LE(wide.nodes.size(), capacity) << "n " << n << " leaf " << leaf << " shape " << shape;
                if (leaf <= core::kCwLeafTriangles && n >= 64) worst = std::max(worst, double(wide.nodes.size()) / capacity);
                Mesh mesh;
                for (const PackedTriangle& t : bvh.triangles) {
                    const uint32_t v = static_cast<uint32_t>(mesh.vertices.size());
                    mesh.vertices.insert(mesh.vertices.end(), {t.v0, t.v1, t.v2});
                    mesh.triangles.push_back(TriangleIndices{v, v + 1, v + 2});
                }
                ASSERT_NO_THROW(validate_cwbvh(wide, mesh, leaf)) << "n " << n << " leaf " << leaf << " shape " << shape;
            }
        }
    }
    RecordProperty("worst_fill_of_the_bound", std::to_string(worst));
}
