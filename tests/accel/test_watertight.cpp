// The watertight triangle test (Woop, Benthin, Wald 2013) never lets a ray through a closed mesh:
// the sweep of bench/watertight_proof at CI size (tests/support/closed_meshes.h) on every device
// present, through bvhforge::Accel batches. Rays aimed exactly at vertices and edge points, and
// along directions with zero or equal components, from inside and outside, at scales 1e-3 .. 1e6
// and offsets up to 1e6: zero misses and every t at the exact crossing. Moller-Trumbore runs on the
// same rays; its misses (the course's |det| <= 1e-8 cut rejects whole small meshes) show the
// checks can fail. The GPU's hits equal the CPU's, as accel.h promises for closest hits.
#include <gtest/gtest.h>

#include <cstring>

#include "bvhforge/accel.h"
#include "support/closed_meshes.h"
#include "support/test_support.h"

using namespace bvhforge;
using namespace bvhf_test;

namespace {

constexpr uint64_t kRaysPerCase = 64;

/// Every placement and every aim and side of each mesh on `device`; the totals, with failures
/// reported by case and ray.
struct SweepTotals {
    uint64_t rays = 0, excluded = 0;
    TestCounts watertight, moller_trumbore;
};

SweepTotals sweep(const Device& device, const std::vector<TestMesh>& meshes, uint64_t rays_per_case) {
    SweepTotals total;
    Accel accel(device);
    uint64_t seed = 1;
    for (const TestMesh& mesh : meshes) {
        for (const Placement& placement : placements()) {
            accel.build(place(mesh, placement));
            std::vector<CaseSpec> specs;
            for (Aim aim : aims_for(mesh.kind)) {
                for (Side side : {Side::inside, Side::outside}) specs.push_back({aim, side, rays_per_case, seed++});
            }
            for (const RowResult& row : run_cases(accel, mesh, placement, specs)) {
                total.rays += row.rays;
                total.excluded += row.excluded;
                total.watertight.misses += row.watertight.misses;
                total.watertight.wrong += row.watertight.wrong;
                total.moller_trumbore.misses += row.moller_trumbore.misses;
                total.moller_trumbore.wrong += row.moller_trumbore.wrong;
                const std::string what = row.mesh + " " + row.placement + " " + aim_name(row.aim) + " " +
                                         side_name(row.side, row.kind) + " on " + to_string(device);
                EXPECT_EQ(row.watertight.misses, 0u) << what;
                EXPECT_EQ(row.watertight.wrong, 0u) << what;
                // Convex meshes and the plane: the constructed ray crosses by construction, rounding or not.
                if (row.kind == ShapeKind::convex || row.kind == ShapeKind::plane) {
                    EXPECT_EQ(row.excluded, 0u) << what;
                }
                for (const FailedRay& f : row.failures) ADD_FAILURE() << what << ": " << f.text;
            }
        }
    }
    return total;
}

class Watertight : public testing::TestWithParam<Device> {};

}  // namespace

INSTANTIATE_TEST_SUITE_P(Devices, Watertight, testing::ValuesIn(devices_under_test()), device_name);

TEST(WatertightMeshes, SyntheticMeshesAreClosedAndThePlaneIsNot) {
    for (const TestMesh& m : synthetic_meshes(3)) {
        if (m.kind == ShapeKind::plane) {
            // 64 x 64 cells: the border's 4 x 64 edges are used once.
            EXPECT_EQ(edges_not_shared_by_two(m.mesh), 4u * 64u) << m.name;
        } else {
            EXPECT_EQ(edges_not_shared_by_two(m.mesh), 0u) << m.name;
        }
        EXPECT_NO_THROW(validate_mesh(m.mesh)) << m.name;
    }
    // The check can fail: a tetrahedron without one face leaves three edges used once.
    TestMesh open = tetrahedron();
    open.mesh.triangles.pop_back();
    EXPECT_EQ(edges_not_shared_by_two(open.mesh), 3u);
    // The cube meets its inner ball at the face centres.
    EXPECT_DOUBLE_EQ(cube().inner_radius, 1.0);
}

TEST_P(Watertight, NoRayLeaksThroughTheSyntheticMeshes) {
    const SweepTotals t = sweep(GetParam(), synthetic_meshes(3), kRaysPerCase);
    EXPECT_GT(t.rays, 50000u);
    EXPECT_EQ(t.watertight.misses, 0u);
    EXPECT_EQ(t.watertight.wrong, 0u);
    // Only lattice rays near a ridge of the perturbed sphere may graze it within rounding.
    EXPECT_LT(t.excluded, t.rays / 10000 + 1);
    // The same checks catch Moller-Trumbore, which is not watertight.
    EXPECT_GT(t.moller_trumbore.misses, 0u);
    std::printf("synthetic sweep on %s: %llu rays, watertight 0 misses; moller-trumbore %llu misses, %llu bad t\n",
                to_string(GetParam()).c_str(), (unsigned long long)t.rays, (unsigned long long)t.moller_trumbore.misses,
                (unsigned long long)t.moller_trumbore.wrong);
}

TEST_P(Watertight, NoRayLeaksThroughTheSharedClosedMeshes) {
    std::vector<std::string> skipped;
    const std::vector<TestMesh> meshes = shared_closed_meshes(shared_dir(), &skipped);
    for (const std::string& s : skipped) std::printf("not used: %s\n", s.c_str());
    if (meshes.empty()) GTEST_SKIP() << "no closed mesh under " << shared_dir() << " (set BVHF_SHARED_DIR)";
    const SweepTotals t = sweep(GetParam(), meshes, kRaysPerCase / 2);
    EXPECT_EQ(t.watertight.misses, 0u);
    EXPECT_EQ(t.watertight.wrong, 0u);
    // Rays that graze a ridge within rounding are excluded; they must stay rare.
    EXPECT_LT(t.excluded, t.rays / 1000 + 1);
}

TEST(Watertight, MollerTrumboreRejectsEveryTriangleOfAMillimetreMesh) {
    // |det| = |e1 . (d x e2)| ~ (1e-3)^3 < 1e-8: the course's cut, an exact expectation.
    const TestMesh mesh = icosphere(3);
    const Placement small{1e-3, {0, 0, 0}, "1e-3 @ 0"};
    Accel accel(Device::cpu());
    accel.build(place(mesh, small));
    for (const RowResult& row : run_cases(accel, mesh, small, {{Aim::vertex, Side::inside, 500, 3}})) {
        EXPECT_EQ(row.moller_trumbore.misses, row.rays);
        EXPECT_EQ(row.watertight.misses, 0u);
    }
}

TEST(Watertight, GpuHitsEqualTheCpusBitForBit) {
    BVHF_REQUIRE_GPU();
    // accel.h: "equal t resolves to the lower triangle id, so results do not depend on the tree or
    // device" -- t, u, v and the id of every closest hit, and every any-hit answer.
    std::vector<TestMesh> meshes = synthetic_meshes(3);
    std::vector<std::string> skipped;
    for (TestMesh& m : shared_closed_meshes(shared_dir(), &skipped)) meshes.push_back(std::move(m));
    Accel cpu(Device::cpu()), gpu(Device::cuda(0));
    uint64_t compared = 0;
    for (const TestMesh& mesh : meshes) {
        for (const Placement& placement : placements()) {
            const Mesh world = place(mesh, placement);
            cpu.build(world);
            gpu.build(world);
            std::vector<CaseSpec> specs;
            uint64_t seed = 100;
            for (Aim aim : aims_for(mesh.kind)) {
                for (Side side : {Side::inside, Side::outside}) specs.push_back({aim, side, 32, seed++});
            }
            const std::vector<RowResult> a = run_cases(cpu, mesh, placement, specs, true);
            const std::vector<RowResult> b = run_cases(gpu, mesh, placement, specs, true);
            for (size_t c = 0; c < a.size(); ++c) {
                const std::string what = mesh.name + " " + placement.label + " " + aim_name(specs[c].aim) + " " +
                                         side_name(specs[c].side, mesh.kind);
                ASSERT_EQ(a[c].watertight_hits.size(), b[c].watertight_hits.size()) << what;
                for (size_t k = 0; k < a[c].watertight_hits.size(); ++k) {
                    const Hit &x = a[c].watertight_hits[k], &y = b[c].watertight_hits[k];
                    ASSERT_EQ(x.prim, y.prim) << what << " ray " << k;
                    ASSERT_EQ(0, std::memcmp(&x, &y, sizeof(Hit))) << what << " ray " << k << ": t " << x.t << " vs " << y.t;
                }
                EXPECT_EQ(a[c].watertight_occluded, b[c].watertight_occluded) << what;
                compared += a[c].watertight_hits.size();
            }
        }
    }
    EXPECT_GT(compared, 0u);
}
