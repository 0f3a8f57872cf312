// bvhforge::Accel, the public API, on every device present (the CPU always, CUDA device 0 where
// there is a GPU): views of any layout and element type give the tree a Mesh gives; queries
// equal brute force; refit equals the build for unmoved vertices and brute force for moved ones;
// bad input raises an Error naming the argument and element, and changes nothing.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "bvhforge/accel.h"
#include "bvhforge/error.h"
#include "core/math/vec.h"
#include "support/synthetic.h"
#include "support/test_support.h"

using namespace bvhforge;
using bvhf_test::device_name;
using bvhf_test::devices_under_test;

namespace {

/// A height field of nx x ny quads (two triangles each) with shared vertices, the shape refit is
/// for: moving its vertices moves every triangle that shares them.
Mesh grid_mesh(uint32_t nx, uint32_t ny, float phase = 0.0f) {
    Mesh m;
    m.name = "grid";
    for (uint32_t j = 0; j <= ny; ++j) {
        for (uint32_t i = 0; i <= nx; ++i) {
            const float x = float(i) / nx, y = float(j) / ny;
            m.vertices.push_back(Vec3{x, y, 0.1f * std::sin(6.0f * x + phase) * std::cos(5.0f * y - phase)});
        }
    }
    for (uint32_t j = 0; j < ny; ++j) {
        for (uint32_t i = 0; i < nx; ++i) {
            const uint32_t a = j * (nx + 1) + i, b = a + 1, c = a + nx + 1, d = c + 1;
            m.triangles.push_back({a, b, d});
            m.triangles.push_back({a, d, c});
        }
    }
    return m;
}

/// Rays from above and from the side, a few of them degenerate (zero direction, NaN, tmin > tmax).
std::vector<Ray> test_rays(uint32_t n, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-0.2f, 1.2f), d(-1.0f, 1.0f);
    std::vector<Ray> rays;
    for (uint32_t k = 0; k < n; ++k) {
        const Vec3 o{u(rng), u(rng), 0.5f + 0.5f * u(rng)};
        Vec3 dir{0.3f * d(rng), 0.3f * d(rng), -1.0f};
        if (k % 7 == 0) dir = Vec3{d(rng), d(rng), d(rng)};
        rays.push_back(Ray{o, 0.0f, dir, k % 5 == 0 ? 0.45f : std::numeric_limits<float>::infinity()});
    }
    rays[1].dir = Vec3{0, 0, 0};
    rays[2].origin.x = std::numeric_limits<float>::quiet_NaN();
    rays[3].tmin = 2.0f;
    rays[3].tmax = 1.0f;
    return rays;
}

/// The oracle: every ray against every triangle on the CPU (the brute-force query).
std::vector<Hit> brute_force_hits(const Mesh& mesh, const std::vector<Ray>& rays) {
    Accel oracle(Device::cpu());
    oracle.build(mesh);
    return oracle.closest_hit(rays, QueryOptions{TriangleTest::watertight, true});
}

bool same_hits(const std::vector<Hit>& a, const std::vector<Hit>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Hit)) == 0;
}

void expect_same_topology(const BvhTree& a, const BvhTree& b, const std::string& what) {
    ASSERT_EQ(a.nodes.size(), b.nodes.size()) << what;
    ASSERT_EQ(a.prim_ids, b.prim_ids) << what;
    ASSERT_EQ(0, std::memcmp(a.nodes.data(), b.nodes.data(), a.nodes.size() * sizeof(BvhNode))) << what;
}

class AccelOn : public testing::TestWithParam<Device> {};

}  // namespace

INSTANTIATE_TEST_SUITE_P(Devices, AccelOn, testing::ValuesIn(devices_under_test()), device_name);

TEST_P(AccelOn, ViewsOfEveryLayoutAndTypeGiveTheMeshesTree) {
    const Mesh mesh = grid_mesh(40, 30);
    const size_t nv = mesh.vertices.size(), nt = mesh.triangles.size();
    for (Builder builder : {Builder::lbvh, Builder::hploc, Builder::sah, Builder::sweep}) {
        BuildOptions o;
        o.builder = builder;
        Accel reference(GetParam());
        reference.build(mesh, o);
        const BvhTree expected = reference.download_tree();

        // float64 vertices, int64 indices.
        std::vector<double> v64(3 * nv);
        std::vector<int64_t> i64(3 * nt);
        for (size_t k = 0; k < nv; ++k) {
            v64[3 * k] = mesh.vertices[k].x, v64[3 * k + 1] = mesh.vertices[k].y, v64[3 * k + 2] = mesh.vertices[k].z;
        }
        for (size_t k = 0; k < nt; ++k) {
            i64[3 * k] = mesh.triangles[k].v0, i64[3 * k + 1] = mesh.triangles[k].v1, i64[3 * k + 2] = mesh.triangles[k].v2;
        }
        Accel a(GetParam());
        a.build(GeometryView{host_view(v64.data(), nv, 3), host_view(i64.data(), nt, 3)}, o);
        expect_same_topology(a.download_tree(), expected, "float64 / int64");

        // Column-major (transposed) float32 vertices and int32 indices: strides of a Fortran array.
        std::vector<float> vt(3 * nv);
        std::vector<int32_t> it(3 * nt);
        for (size_t k = 0; k < nv; ++k) vt[k] = mesh.vertices[k].x, vt[nv + k] = mesh.vertices[k].y, vt[2 * nv + k] = mesh.vertices[k].z;
        for (size_t k = 0; k < nt; ++k) {
            it[k] = int32_t(mesh.triangles[k].v0), it[nt + k] = int32_t(mesh.triangles[k].v1), it[2 * nt + k] = int32_t(mesh.triangles[k].v2);
        }
        Accel b(GetParam());
        b.build(GeometryView{ArrayView(vt.data(), ScalarType::float32, nv, 3, 4, int64_t(4 * nv)),
                             ArrayView(it.data(), ScalarType::int32, nt, 3, 4, int64_t(4 * nt))},
                o);
        expect_same_topology(b.download_tree(), expected, "transposed float32 / int32");

        // A triangle soup (no indices): the same triangles, vertex rows 3i .. 3i + 2.
        std::vector<Vec3> soup;
        for (const TriangleIndices& t : mesh.triangles) {
            soup.push_back(mesh.vertices[t.v0]);
            soup.push_back(mesh.vertices[t.v1]);
            soup.push_back(mesh.vertices[t.v2]);
        }
        Accel c(GetParam());
        c.build(GeometryView{field_view(&soup[0].x, soup.size(), 3, sizeof(Vec3)), std::nullopt}, o);
        const BvhTree soup_tree = c.download_tree();
        EXPECT_EQ(soup_tree.prim_ids, expected.prim_ids) << "soup";
        for (size_t k = 0; k < expected.nodes.size(); ++k) {
            ASSERT_EQ(0, std::memcmp(&soup_tree.nodes[k].bounds, &expected.nodes[k].bounds, sizeof(Aabb))) << "soup node " << k;
        }
    }
}

TEST_P(AccelOn, QueriesWithStructureOfArraysOutputsEqualBruteForce) {
    const Mesh mesh = bvhf_test::random_soup(3000, 4, 0.05f);
    const std::vector<Ray> rays = test_rays(5000, 9);
    const std::vector<Hit> expected = brute_force_hits(mesh, rays);
    Accel accel(GetParam());
    accel.build(mesh);
    EXPECT_TRUE(same_hits(accel.closest_hit(rays), expected));
    for (size_t k : {size_t(1), size_t(2), size_t(3)}) EXPECT_EQ(expected[k].prim, kNoHit) << "degenerate ray " << k;

    // Separate arrays: float64 origins and directions, float32 tmin, float64 tmax; int64 ids, float64 t.
    const size_t n = rays.size();
    std::vector<double> o(3 * n), d(3 * n), tmax(n);
    std::vector<float> tmin(n);
    for (size_t k = 0; k < n; ++k) {
        o[3 * k] = rays[k].origin.x, o[3 * k + 1] = rays[k].origin.y, o[3 * k + 2] = rays[k].origin.z;
        d[3 * k] = rays[k].dir.x, d[3 * k + 1] = rays[k].dir.y, d[3 * k + 2] = rays[k].dir.z;
        tmax[k] = rays[k].tmax;
        tmin[k] = rays[k].tmin;
    }
    RayBatch batch;
    batch.origins = host_view(o.data(), n, 3);
    batch.directions = host_view(d.data(), n, 3);
    batch.tmin = host_view(tmin.data(), n);
    batch.tmax = host_view(tmax.data(), n);
    std::vector<double> t(n), u(n), v(n);
    std::vector<int64_t> prim(n);
    HitOutputs out;
    out.t = host_view(t.data(), n);
    out.prim = host_view(prim.data(), n);
    out.u = host_view(u.data(), n);
    out.v = host_view(v.data(), n);
    accel.closest_hit(batch, out);
    for (size_t k = 0; k < n; ++k) {
        const bool hit = expected[k].prim != kNoHit;
        ASSERT_EQ(prim[k], hit ? int64_t(expected[k].prim) : -1) << k;
        ASSERT_EQ(t[k], hit ? double(expected[k].t) : std::numeric_limits<double>::infinity()) << k;
        ASSERT_EQ(u[k], hit ? double(expected[k].u) : 0.0) << k;
        ASSERT_EQ(v[k], hit ? double(expected[k].v) : 0.0) << k;
    }

    // Only the ids, as int32 (-1 for a miss).
    std::vector<int32_t> ids(n);
    HitOutputs only_ids;
    only_ids.prim = host_view(ids.data(), n);
    accel.closest_hit(batch, only_ids);
    for (size_t k = 0; k < n; ++k) ASSERT_EQ(ids[k], expected[k].prim == kNoHit ? -1 : int32_t(expected[k].prim));

    // Any hit, skipping each ray's own closest triangle (-1: nothing to skip).
    std::vector<uint8_t> occluded(n), oracle(n);
    std::vector<int32_t> ignore(ids);
    accel.any_hit(batch, host_view(occluded.data(), n), {}, host_view(ignore.data(), n));
    Accel brute(Device::cpu());
    brute.build(mesh);
    brute.any_hit(batch, host_view(oracle.data(), n), QueryOptions{TriangleTest::watertight, true}, host_view(ignore.data(), n));
    EXPECT_EQ(occluded, oracle);
    EXPECT_EQ(occluded[1] + occluded[2] + occluded[3], 0) << "degenerate rays hit nothing";
}

TEST_P(AccelOn, RefitToTheSameVerticesGivesTheBuiltTreeForEveryBuilder) {
    const Mesh mesh = grid_mesh(64, 48);
    const ArrayView vertices = field_view(&mesh.vertices[0].x, mesh.vertices.size(), 3, sizeof(Vec3));
    BuildOptions lbvh, hploc, sah;
    lbvh.builder = Builder::lbvh;
    sah.builder = Builder::sah;
    for (const BuildOptions& o : {lbvh, hploc, sah}) {
        for (bool collapsed : {false, true}) {
            Accel accel(GetParam());
            accel.build(mesh, o);
            if (collapsed) accel.collapse_leaves(8);
            const BvhTree built = accel.download_tree();
            const double sah_built = accel.sah_cost();
            const RefitReport r = accel.refit(vertices);
            const std::string what = std::string(builder_name(o.builder)) + (collapsed ? " collapsed" : "");
            expect_same_topology(accel.download_tree(), built, what);
            EXPECT_DOUBLE_EQ(r.sah_cost, sah_built) << what;
            EXPECT_DOUBLE_EQ(r.sah_cost_at_build, sah_built) << what;
            EXPECT_NEAR(r.sah_cost, bvh_stats(built).sah_cost, 1e-9 * sah_built) << what;
        }
    }
}

TEST_P(AccelOn, RefitToMovedVerticesAnswersAsBruteForceAndReportsTheSah) {
    const Mesh rest = grid_mesh(80, 60);
    const std::vector<Ray> rays = test_rays(4000, 3);
    Accel accel(GetParam());
    accel.build(rest);
    const double built = accel.sah_cost();
    for (float phase : {0.3f, 1.1f, 2.5f}) {
        const Mesh moved = grid_mesh(80, 60, phase);
        const RefitReport r = accel.refit(field_view(&moved.vertices[0].x, moved.vertices.size(), 3, sizeof(Vec3)));
        ASSERT_NO_THROW(accel.validate()) << phase;
        EXPECT_TRUE(same_hits(accel.closest_hit(rays), brute_force_hits(moved, rays))) << phase;
        EXPECT_NEAR(r.sah_cost, accel.stats().sah_cost, 1e-9 * r.sah_cost) << phase;
        EXPECT_DOUBLE_EQ(r.sah_cost_at_build, built) << phase;
        EXPECT_GT(r.degradation(), 0.5) << phase;
        // A rebuild over the moved vertices is the fresh build's tree.
        Accel fresh(GetParam());
        fresh.build(moved);
        Accel rebuilt = accel.to(GetParam());
        rebuilt.rebuild();
        expect_same_topology(rebuilt.download_tree(), fresh.download_tree(), "rebuild after refit");
    }
    // Without the report the refit does not compute it.
    const RefitReport quiet = accel.refit(field_view(&rest.vertices[0].x, rest.vertices.size(), 3, sizeof(Vec3)), {false});
    EXPECT_TRUE(std::isnan(quiet.sah_cost));
    EXPECT_TRUE(same_hits(accel.closest_hit(rays), brute_force_hits(rest, rays)));
}

/// Accel::stats reads only what it needs (on the GPU it counts on the device): its figures are
/// bvh_stats of the downloaded tree, for both builders, collapsed leaves and the wide8 layout.
TEST_P(AccelOn, StatsEqualTheFiguresOfTheDownloadedTree) {
    const Mesh meshes[] = {bvhf_test::random_soup(30000, 5), bvhf_test::clustered_soup(20000, 6)};
    for (const Mesh& mesh : meshes) {
        for (Builder builder : {Builder::lbvh, Builder::hploc}) {
            for (uint32_t collapse : {0u, 6u}) {
                for (TraceLayout layout : {TraceLayout::automatic, TraceLayout::wide8}) {
                    const std::string what = std::string(builder_name(builder)) + " collapse " + std::to_string(collapse) +
                                             (layout == TraceLayout::wide8 ? " wide8" : "");
                    BuildOptions options;
                    options.builder = builder;
                    options.layout = layout;
                    Accel accel(GetParam());
                    accel.build(mesh, options);
                    if (collapse) accel.collapse_leaves(collapse);
                    const BvhStats got = accel.stats();
                    const BvhStats want = bvh_stats(accel.download_tree());
                    EXPECT_EQ(got.nodes, want.nodes) << what;
                    EXPECT_EQ(got.internal_nodes, want.internal_nodes) << what;
                    EXPECT_EQ(got.leaves, want.leaves) << what;
                    EXPECT_EQ(got.max_depth, want.max_depth) << what;
                    EXPECT_DOUBLE_EQ(got.mean_leaf_depth, want.mean_leaf_depth) << what;
                    EXPECT_EQ(got.leaf_size_histogram, want.leaf_size_histogram) << what;
                    EXPECT_NEAR(got.sah_cost, want.sah_cost, 1e-12 * want.sah_cost) << what;
                    // The tree's nodes and prim ids, and its packed triangles besides.
                    EXPECT_GE(got.bytes, want.bytes + mesh.triangles.size() * sizeof(PackedTriangle)) << what;
                }
            }
        }
    }
}

TEST_P(AccelOn, RebuildWithNewVerticesEqualsAFreshBuild) {
    const Mesh a = grid_mesh(50, 50, 0.0f), b = grid_mesh(50, 50, 1.7f);
    Accel accel(GetParam());
    accel.build(a);
    accel.rebuild(field_view(&b.vertices[0].x, b.vertices.size(), 3, sizeof(Vec3)));
    Accel fresh(GetParam());
    fresh.build(b);
    expect_same_topology(accel.download_tree(), fresh.download_tree(), "rebuild");
}

TEST_P(AccelOn, BoxesBuildTheBoxMeshsTree) {
    std::mt19937 rng(2);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    std::vector<Aabb> boxes(2000);
    for (Aabb& b : boxes) {
        const Vec3 c{u(rng), u(rng), u(rng)};
        b = Aabb{{c.x - 0.01f, c.y - 0.02f, c.z}, {c.x + 0.01f, c.y, c.z + 0.03f}};
    }
    Accel from_boxes(GetParam()), from_mesh(GetParam());
    from_boxes.build_boxes(field_view(&boxes[0].lo.x, boxes.size(), 6, sizeof(Aabb)));
    from_mesh.build(box_mesh(boxes));
    expect_same_topology(from_boxes.download_tree(), from_mesh.download_tree(), "boxes");
    const OverlapResult a = from_boxes.self_overlaps(), b = self_overlaps_cpu(build_bvh_cpu(box_mesh(boxes)));
    EXPECT_EQ(a.pairs, b.pairs);
    boxes[17].lo.x = 2.0f;  // lo > hi
    try {
        from_boxes.build_boxes(field_view(&boxes[0].lo.x, boxes.size(), 6, sizeof(Aabb)));
        FAIL() << "an empty box was accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("box 17"), std::string::npos) << e.what();
    }
}

TEST_P(AccelOn, CopiesToTheOtherDeviceTraceTheSame) {
    const Mesh mesh = bvhf_test::clustered_soup(4000, 6);
    const std::vector<Ray> rays = test_rays(2000, 4);
    Accel accel(GetParam());
    accel.build(mesh);
    for (const Device& d : devices_under_test()) {
        Accel copy = accel.to(d);
        EXPECT_TRUE(copy.built());
        expect_same_topology(copy.download_tree(), accel.download_tree(), "copy");
        EXPECT_TRUE(same_hits(copy.closest_hit(rays), accel.closest_hit(rays)));
    }
}

TEST_P(AccelOn, UsesATreeBuiltByAnotherAccel) {
    const Mesh mesh = bvhf_test::clustered_soup(3000, 9);
    const std::vector<Ray> rays = test_rays(2000, 5);
    BuildOptions sah;
    sah.builder = Builder::sah;
    Accel reference(Device::cpu());
    reference.build(mesh, sah);
    Accel accel(GetParam());
    accel.build(mesh);
    accel.use_tree_of(reference);
    expect_same_topology(accel.download_tree(), reference.download_tree(), "use_tree_of");
    EXPECT_EQ(accel.build_options().builder, Builder::sah);
    EXPECT_TRUE(same_hits(accel.closest_hit(rays), brute_force_hits(mesh, rays)));
    Accel other(GetParam());
    other.build(grid_mesh(10, 10));
    EXPECT_THROW(other.use_tree_of(reference), Error);
}

TEST_P(AccelOn, FramesThroughViewsEqualTheHostFrame) {
    const Mesh mesh = grid_mesh(30, 30);
    Accel accel(GetParam());
    accel.build(mesh);
    LookAt look;
    look.eye = {0.5f, -0.8f, 0.9f};
    look.target = {0.5f, 0.5f, 0.0f};
    look.up = {0, 0, 1};
    const Camera camera = camera_from_look_at(look, 64, 48);
    const Frame frame = accel.render(camera);
    std::vector<int32_t> ids(64 * 48);
    FrameOutputs only_ids;
    only_ids.face_ids = host_view(ids.data(), 48, 64);  // (H, W)
    accel.render(camera, RenderOptions{}, only_ids);
    EXPECT_EQ(ids, frame.face_ids);
    RenderOptions brute;
    brute.brute_force = true;
    EXPECT_EQ(bvhf_test::count_frame_differences(accel.render(camera, brute), frame, true), 0u);
    size_t hit = 0;
    for (int32_t id : frame.face_ids) hit += id >= 0;
    EXPECT_GT(hit, frame.face_ids.size() / 4);
}

namespace {

/// Runs f, expecting an Error whose message holds every one of `words`.
template <class F>
void expect_error(F&& f, std::initializer_list<const char*> words) {
    try {
        f();
    } catch (const Error& e) {
        for (const char* w : words) EXPECT_NE(std::string(e.what()).find(w), std::string::npos) << "'" << w << "' not in: " << e.what();
        return;
    }
    ADD_FAILURE() << "no Error thrown";
}

}  // namespace

TEST_P(AccelOn, BadInputRaisesNamingTheProblemAndChangesNothing) {
    const Mesh mesh = grid_mesh(20, 20);
    const std::vector<Ray> rays = test_rays(500, 1);
    Accel accel(GetParam());
    expect_error([&] { accel.closest_hit(rays); }, {"closest_hit", "build first"});
    accel.build(mesh);
    const BvhTree before = accel.download_tree();
    const std::vector<Hit> hits_before = accel.closest_hit(rays);

    Mesh bad = mesh;
    bad.vertices[7].y = std::numeric_limits<float>::quiet_NaN();
    expect_error([&] { accel.build(geometry_view(bad)); }, {"vertices", "row 7", "non-finite"});
    bad = mesh;
    bad.triangles[11].v2 = uint32_t(mesh.vertices.size());
    expect_error([&] { accel.build(geometry_view(bad)); }, {"indices", "triangle 11", "outside"});
    std::vector<int32_t> negative(3 * mesh.triangles.size(), 0);
    negative[3 * 5 + 1] = -1;
    expect_error([&] { accel.build(GeometryView{geometry_view(mesh).vertices, host_view(negative.data(), mesh.triangles.size(), 3)}); },
                 {"indices", "triangle 5"});
    std::vector<double> huge(3 * mesh.vertices.size(), 0.0);
    huge[3 * 4] = 1e300;  // finite in float64, not in float32
    expect_error([&] { accel.build(GeometryView{host_view(huge.data(), mesh.vertices.size(), 3), geometry_view(mesh).indices}); },
                 {"vertices", "row 4", "float32"});
    std::vector<uint8_t> bytes(3 * mesh.vertices.size());
    expect_error([&] { accel.build(GeometryView{host_view(bytes.data(), mesh.vertices.size(), 3), geometry_view(mesh).indices}); },
                 {"vertices", "uint8", "float32 or float64"});
    expect_error([&] { accel.build(GeometryView{field_view(&mesh.vertices[0].x, mesh.vertices.size(), 2, sizeof(Vec3)), std::nullopt}); },
                 {"vertices", "shape", "(N, 3)"});
    expect_error([&] { accel.build(GeometryView{field_view(&mesh.vertices[0].x, 4, 3, sizeof(Vec3)), std::nullopt}); },
                 {"3 rows per triangle"});
    expect_error([&] { accel.build(Mesh{}); }, {"no triangles"});
    expect_error([&] { accel.refit(field_view(&mesh.vertices[0].x, 5, 3, sizeof(Vec3))); }, {"vertices", "5 rows", "expected"});
    const ArrayView misaligned(reinterpret_cast<const char*>(mesh.vertices.data()) + 2, ScalarType::float32,
                               mesh.vertices.size(), 3, 12, 4);
    expect_error([&] { accel.refit(misaligned); }, {"aligned"});
    if (GetParam().is_cpu()) {
        ArrayView on_gpu = field_view(&mesh.vertices[0].x, mesh.vertices.size(), 3, sizeof(Vec3));
        on_gpu.memory = MemoryKind::cuda;
        expect_error([&] { accel.refit(on_gpu); }, {"CUDA memory", "on the CPU"});
    }
    RayBatch short_dirs = ray_batch(rays);
    short_dirs.directions.rows = 10;
    std::vector<Hit> out(rays.size());
    expect_error([&] { accel.closest_hit(short_dirs, hit_outputs(out)); }, {"directions", "10 rows"});
    std::vector<float> t(3);
    HitOutputs small;
    small.t = host_view(t.data(), t.size());
    expect_error([&] { accel.closest_hit(ray_batch(rays), small); }, {"t:", "3 rows"});
    BuildOptions bins;
    bins.sah_bins = 1;
    expect_error([&] { accel.rebuild(bins); }, {"sah_bins"});
    expect_error([&] { accel.collapse_leaves(0); }, {"max_leaf_size"});
    expect_error([&] { accel.convert_to_wide(3); }, {"width"});

    // Nothing changed.
    expect_same_topology(accel.download_tree(), before, "after bad input");
    EXPECT_TRUE(same_hits(accel.closest_hit(rays), hits_before));
}

TEST(Accel, DevicesParseAndDescribeThemselves) {
    EXPECT_TRUE(parse_device("cpu").is_cpu());
    EXPECT_EQ(to_string(Device::cuda(3)), "cuda:3");
    EXPECT_THROW(parse_device("tpu"), Error);
    EXPECT_THROW(parse_device("cuda:x"), Error);
    EXPECT_FALSE(device_description(Device::cpu()).empty());
    if (!cuda_available()) {
        EXPECT_THROW(parse_device("cuda"), Error);
        EXPECT_THROW(Accel{Device::cuda()}, Error);
        EXPECT_TRUE(parse_device("auto").is_cpu());
    }
}
