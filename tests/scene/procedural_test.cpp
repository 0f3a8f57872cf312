// The embedded procedural scene: size, validity, determinism, shape statistics, camera.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "bvhforge/camera.h"
#include "bvhforge/error.h"
#include "bvhforge/mesh.h"
#include "bvhforge/tools/scene.h"
#include "scene/procedural_parts.h"

namespace {

using bvhforge::Mesh;
using bvhforge::ProceduralOptions;
using bvhforge::Scene;
using bvhforge::Vec3;

Scene make(uint64_t triangles, uint32_t seed = 1) {
    ProceduralOptions options;
    options.triangles = triangles;
    options.seed = seed;
    return bvhforge::make_procedural_scene(options);
}

/// FNV-1a over the raw vertex and index arrays.
uint64_t mesh_hash(const Mesh& mesh) {
    uint64_t h = 1469598103934665603ull;
    auto feed = [&](const void* data, size_t bytes) {
        const unsigned char* p = static_cast<const unsigned char*>(data);
        for (size_t i = 0; i < bytes; ++i) h = (h ^ p[i]) * 1099511628211ull;
    };
    feed(mesh.vertices.data(), mesh.vertices.size() * sizeof(Vec3));
    feed(mesh.triangles.data(), mesh.triangles.size() * sizeof(bvhforge::TriangleIndices));
    return h;
}

bool same_mesh(const Mesh& a, const Mesh& b) {
    return a.vertices.size() == b.vertices.size() && a.triangles.size() == b.triangles.size() &&
           std::memcmp(a.vertices.data(), b.vertices.data(), a.vertices.size() * sizeof(Vec3)) == 0 &&
           std::memcmp(a.triangles.data(), b.triangles.data(), a.triangles.size() * sizeof(bvhforge::TriangleIndices)) == 0;
}

struct TriangleShape {
    double area;    ///< in double from the float vertices
    double aspect;  ///< longest edge^2 / (2 area): 1.15 equilateral, large = long and thin
    bool axis_plane;  ///< all three vertices share one coordinate exactly
};

TriangleShape shape(const Mesh& mesh, size_t i) {
    const auto t = mesh.triangles[i];
    const Vec3 a = mesh.vertices[t.v0], b = mesh.vertices[t.v1], c = mesh.vertices[t.v2];
    const double e1[3] = {double(b.x) - a.x, double(b.y) - a.y, double(b.z) - a.z};
    const double e2[3] = {double(c.x) - a.x, double(c.y) - a.y, double(c.z) - a.z};
    const double e3[3] = {double(c.x) - b.x, double(c.y) - b.y, double(c.z) - b.z};
    const double cx = e1[1] * e2[2] - e1[2] * e2[1], cy = e1[2] * e2[0] - e1[0] * e2[2], cz = e1[0] * e2[1] - e1[1] * e2[0];
    auto l2 = [](const double* e) { return e[0] * e[0] + e[1] * e[1] + e[2] * e[2]; };
    TriangleShape s;
    s.area = 0.5 * std::sqrt(cx * cx + cy * cy + cz * cz);
    s.aspect = s.area > 0 ? std::max({l2(e1), l2(e2), l2(e3)}) / (2 * s.area) : INFINITY;
    s.axis_plane = (a.x == b.x && b.x == c.x) || (a.y == b.y && b.y == c.y) || (a.z == b.z && b.z == c.z);
    return s;
}

// ---------------------------------------------------------------------------------------------
// Size.

class ProceduralSize : public ::testing::TestWithParam<uint64_t> {};

TEST_P(ProceduralSize, WithinThreePercentOfTarget) {
    const uint64_t target = GetParam();
    const Scene scene = make(target);
    const double ratio = static_cast<double>(scene.mesh.triangles.size()) / static_cast<double>(target);
    EXPECT_GT(ratio, 0.97) << scene.mesh.triangles.size() << " triangles for a target of " << target;
    EXPECT_LT(ratio, 1.03) << scene.mesh.triangles.size() << " triangles for a target of " << target;
    EXPECT_NO_THROW(bvhforge::validate_mesh(scene.mesh));
}

INSTANTIATE_TEST_SUITE_P(Targets, ProceduralSize,
                         ::testing::Values(1'000, 2'500, 10'000, 40'000, 300'000, 1'000'000));

TEST(ProceduralScene, DefaultTargetIs300K) {
    const Scene scene = bvhforge::make_procedural_scene(ProceduralOptions{});
    EXPECT_NEAR(static_cast<double>(scene.mesh.triangles.size()), 300'000.0, 0.03 * 300'000);
}

TEST(ProceduralScene, ManySizesAndSeedsStayWithinTolerance) {
    // Every part's writer must emit exactly what its counter planned (make_procedural_scene
    // throws otherwise), and the object budgeting must land on target for any seed.
    for (uint32_t seed : {1u, 2u, 77u, 4'000'000'000u})
        for (uint64_t target = 1'000; target <= 150'000; target = target * 17 / 10) {
            Scene scene;
            ASSERT_NO_THROW(scene = make(target, seed)) << "target " << target << " seed " << seed;
            const double err = static_cast<double>(scene.mesh.triangles.size()) / static_cast<double>(target) - 1;
            EXPECT_LT(std::fabs(err), 0.03) << "target " << target << " seed " << seed;
        }
}

TEST(ProceduralScene, TargetsBelowTheMinimumGiveTheMinimumScene) {
    const Scene scene = make(10);
    EXPECT_NEAR(static_cast<double>(scene.mesh.triangles.size()), 1000.0, 30.0);
}

TEST(ProceduralScene, TargetAboveTheLimitThrows) {
    EXPECT_THROW(make(bvhforge::kMaxTriangles + 1), bvhforge::Error);
}

TEST(ProceduralScene, LoadSceneParsesTheSpec) {
    const Scene scene = bvhforge::load_scene("procedural:triangles=20K,seed=3");
    EXPECT_EQ(scene.mesh.name, "procedural:triangles=20K,seed=3");
    EXPECT_NEAR(static_cast<double>(scene.mesh.triangles.size()), 20'000.0, 600.0);
    EXPECT_TRUE(same_mesh(scene.mesh, make(20'000, 3).mesh));
}

// The slow one: a benchmark size, generated and checked once (about a second on 2 cores).
TEST(ProceduralSceneSlow, TenMillionTriangles) {
    const Scene scene = make(10'000'000);
    const double n = static_cast<double>(scene.mesh.triangles.size());
    EXPECT_GT(n, 0.97e7);
    EXPECT_LT(n, 1.03e7);
    ASSERT_NO_THROW(bvhforge::validate_mesh(scene.mesh));
    const bvhforge::MeshStats stats = bvhforge::mesh_stats(scene.mesh);
    EXPECT_LT(static_cast<double>(stats.degenerate), 1e-3 * n);
    EXPECT_GT(stats.bounds.lo.x, -10.0f);
    EXPECT_LT(stats.bounds.hi.y, 20.0f);
}

// ---------------------------------------------------------------------------------------------
// Validity.

TEST(ProceduralScene, MeshIsValidIndexedAndFullyReferenced) {
    for (uint64_t target : {1'000ull, 300'000ull}) {
        const Scene scene = make(target);
        ASSERT_NO_THROW(bvhforge::validate_mesh(scene.mesh));
        std::vector<char> used(scene.mesh.vertices.size(), 0);
        for (const auto& t : scene.mesh.triangles) {
            ASSERT_LT(t.v0, scene.mesh.vertices.size());
            ASSERT_LT(t.v1, scene.mesh.vertices.size());
            ASSERT_LT(t.v2, scene.mesh.vertices.size());
            EXPECT_TRUE(t.v0 != t.v1 && t.v1 != t.v2 && t.v0 != t.v2);
            used[t.v0] = used[t.v1] = used[t.v2] = 1;
        }
        EXPECT_EQ(std::count(used.begin(), used.end(), 0), 0) << "unreferenced vertices at " << target;
        for (const Vec3& v : scene.mesh.vertices) {
            ASSERT_TRUE(std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z));
        }
        // Vertices are shared: an unshared mesh would have 3 per triangle.
        EXPECT_LT(static_cast<double>(scene.mesh.vertices.size()), 0.8 * static_cast<double>(scene.mesh.triangles.size()));
    }
}

TEST(ProceduralScene, FewZeroAreaTriangles) {
    for (uint64_t target : {1'000ull, 10'000ull, 300'000ull, 1'000'000ull}) {
        const Scene scene = make(target);
        const bvhforge::MeshStats stats = bvhforge::mesh_stats(scene.mesh);
        const double n = static_cast<double>(scene.mesh.triangles.size());
        EXPECT_LT(static_cast<double>(stats.degenerate), 1e-3 * n) << "exactly degenerate at " << target;
        size_t tiny = 0;
        for (size_t i = 0; i < scene.mesh.triangles.size(); ++i) tiny += shape(scene.mesh, i).area < 1e-10;
        EXPECT_LT(static_cast<double>(tiny), 1e-3 * n) << "below 1e-10 m^2 at " << target;
    }
}

// ---------------------------------------------------------------------------------------------
// Determinism.

TEST(ProceduralScene, SameOptionsSameMesh) {
    const Scene a = make(300'000), b = make(300'000);
    EXPECT_TRUE(same_mesh(a.mesh, b.mesh));
}

TEST(ProceduralScene, ThreadCountDoesNotChangeTheMesh) {
    const int threads = omp_get_max_threads();
    omp_set_num_threads(1);
    const Scene one = make(500'000, 5);
    omp_set_num_threads(std::max(2, threads));
    const Scene many = make(500'000, 5);
    omp_set_num_threads(threads);
    EXPECT_TRUE(same_mesh(one.mesh, many.mesh));
}

TEST(ProceduralScene, SeedChangesTheMesh) {
    const Scene a = make(300'000, 1), b = make(300'000, 2);
    EXPECT_FALSE(same_mesh(a.mesh, b.mesh));
    // Both still on target, and the hall itself (the first parts, seed-independent) is shared.
    EXPECT_NEAR(static_cast<double>(b.mesh.triangles.size()), 300'000.0, 9'000.0);
    ASSERT_GT(a.mesh.vertices.size(), 1000u);
    EXPECT_EQ(std::memcmp(a.mesh.vertices.data(), b.mesh.vertices.data(), 1000 * sizeof(Vec3)), 0);
}

// A fixed checksum: the mesh must be the same on every machine and compiler (checked with GCC
// and Clang on x86-64). If the generator is changed on purpose, update the count and the value
// (the failure message prints the new hash).
TEST(ProceduralScene, GoldenChecksum) {
    const Scene scene = make(20'000, 1);
    EXPECT_EQ(scene.mesh.triangles.size(), 19'998u);
    EXPECT_EQ(mesh_hash(scene.mesh), 0x3bc1e46bdaa38ac9ull) << std::hex << "hash 0x" << mesh_hash(scene.mesh);
}

// ---------------------------------------------------------------------------------------------
// Shape.

TEST(ProceduralScene, BoundsAreHallSized) {
    for (uint64_t target : {1'000ull, 300'000ull}) {
        const Scene scene = make(target);
        const bvhforge::MeshStats stats = bvhforge::mesh_stats(scene.mesh);
        const bvhforge::Aabb b = stats.bounds;
        for (float v : {b.lo.x, b.lo.y, b.lo.z, b.hi.x, b.hi.y, b.hi.z}) ASSERT_TRUE(std::isfinite(v));
        const double ex = b.hi.x - b.lo.x, ey = b.hi.y - b.lo.y, ez = b.hi.z - b.lo.z;
        EXPECT_GT(ex, 12.0);
        EXPECT_LT(ex, 25.0);
        EXPECT_GT(ey, 8.0);
        EXPECT_LT(ey, 25.0);
        EXPECT_GT(ez, 20.0);  // 20 to 40 m long
        EXPECT_LT(ez, 40.0);
        EXPECT_GE(b.lo.y, -0.01f);  // nothing below the floor
        EXPECT_LE(b.lo.y, 0.01f);
    }
}

TEST(ProceduralScene, TriangleSizesSpanManyOrders) {
    const Scene scene = make(300'000);
    std::vector<double> areas(scene.mesh.triangles.size());
    for (size_t i = 0; i < areas.size(); ++i) areas[i] = shape(scene.mesh, i).area;
    std::vector<double> sorted = areas;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double median = sorted[sorted.size() / 2];
    const double largest = *std::max_element(areas.begin(), areas.end());
    EXPECT_GT(largest / median, 1e4) << "largest " << largest << " median " << median;
    EXPECT_GT(largest, 10.0);   // metre-scale floor / ceiling quads
    EXPECT_LT(median, 0.01);    // centimetre-scale detail
}

TEST(ProceduralScene, HasThinTrianglesAndAxisAlignedPlanes) {
    const Scene scene = make(300'000);
    size_t thin = 0, axis = 0;
    for (size_t i = 0; i < scene.mesh.triangles.size(); ++i) {
        const TriangleShape s = shape(scene.mesh, i);
        thin += s.aspect > 50;
        axis += s.axis_plane;
    }
    const double n = static_cast<double>(scene.mesh.triangles.size());
    EXPECT_GT(static_cast<double>(thin), 2e-3 * n);
    EXPECT_GT(static_cast<double>(axis), 5e-3 * n);
}

TEST(ProceduralScene, DetailGrowsWithTheTarget) {
    using namespace bvhforge::procedural;
    auto objects = [](uint64_t target) {
        ProceduralOptions options;
        options.triangles = target;
        const ScenePlan plan = plan_procedural_scene(options);
        size_t n = 0;
        for (const Part& p : plan.parts) n += !is_architecture(p.kind);
        return std::make_pair(n, plan.level->q);
    };
    const auto small = objects(10'000), medium = objects(300'000), large = objects(10'000'000);
    EXPECT_LT(small.first, medium.first);
    EXPECT_LT(medium.first, large.first);
    EXPECT_LT(small.second, medium.second);  // finer architecture too
    EXPECT_LT(medium.second, large.second);
    EXPECT_GT(small.first, 0u);
}

TEST(ProceduralScene, PartCountsMatchWhatIsWritten) {
    // Counter and Writer walk the same code; check each part of a mid-sized plan directly.
    using namespace bvhforge::procedural;
    ProceduralOptions options;
    options.triangles = 200'000;
    options.seed = 9;
    const ScenePlan plan = plan_procedural_scene(options);
    for (const Part& p : plan.parts) {
        const PartCount c = count_part(p);
        std::vector<Vec3> v(c.nv);
        std::vector<bvhforge::TriangleIndices> t(c.nt);
        Writer w;
        w.out_v = v.data();
        w.out_t = t.data();
        w.cap_v = c.nv;
        w.cap_t = c.nt;
        emit_part(w, p);
        ASSERT_EQ(w.nv, c.nv) << "part kind " << static_cast<int>(p.kind);
        ASSERT_EQ(w.nt, c.nt) << "part kind " << static_cast<int>(p.kind);
        for (const auto& tri : t) ASSERT_TRUE(tri.v0 < c.nv && tri.v1 < c.nv && tri.v2 < c.nv);
    }
}

// ---------------------------------------------------------------------------------------------
// Camera.

TEST(ProceduralScene, SuggestedViewLooksDownTheNaveFromInside) {
    const Scene scene = make(300'000);
    ASSERT_TRUE(scene.suggested_view.has_value());
    const bvhforge::LookAt& v = *scene.suggested_view;
    const bvhforge::Aabb b = bvhforge::mesh_stats(scene.mesh).bounds;
    EXPECT_TRUE(v.eye.x > b.lo.x && v.eye.x < b.hi.x && v.eye.y > b.lo.y && v.eye.y < b.hi.y && v.eye.z > b.lo.z &&
                v.eye.z < b.hi.z);
    EXPECT_GT(v.eye.y, 1.8f);  // a bit above head height
    EXPECT_LT(v.eye.y, 4.0f);
    EXPECT_EQ(v.up.x, 0.0f);
    EXPECT_EQ(v.up.y, 1.0f);
    EXPECT_EQ(v.up.z, 0.0f);
    EXPECT_GT(v.target.z - v.eye.z, 10.0f);  // along the nave
    EXPECT_GT(v.vfov_deg, 30.0f);
    EXPECT_LT(v.vfov_deg, 100.0f);
    EXPECT_NO_THROW(bvhforge::camera_from_look_at(v, 1920, 1080));
}

}  // namespace
