// BVH queries against the brute-force oracle on synthetic and adversarial scenes: every ray's
// hit record (triangle, t, barycentrics) must be identical, for every builder and both tests.
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <vector>

#include "bvhforge/error.h"
#include "cpu/query_cpu.h"
#include "bvhforge/render.h"
#include "core/math/vec.h"
#include "support/synthetic.h"
#include "support/test_support.h"

using namespace bvhforge;

namespace {

/// Rays from random points around the unit cube toward random points inside it, plus some
/// axis-parallel rays (zero direction components) and short segments.
std::vector<Ray> random_rays(uint32_t n, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-0.5f, 1.5f), in(0.0f, 1.0f);
    std::vector<Ray> rays;
    for (uint32_t k = 0; k < n; ++k) {
        const Vec3 o{u(rng), u(rng), u(rng)};
        const Vec3 target{in(rng), in(rng), in(rng)};
        Vec3 d = core::normalize(target - o);
        if (k % 7 == 0) d = Vec3{0, 0, o.z < 0.5f ? 1.0f : -1.0f};
        if (k % 11 == 0) d = Vec3{o.x < 0.5f ? 1.0f : -1.0f, 0, 0};
        rays.push_back(Ray{o, 0.0f, d, k % 5 == 0 ? 0.7f : 1e30f});
    }
    return rays;
}

void expect_same_hits(const std::vector<Hit>& a, const std::vector<Hit>& b, const std::string& what) {
    ASSERT_EQ(a.size(), b.size());
    size_t hits = 0;
    for (size_t i = 0; i < a.size(); ++i) {
        ASSERT_EQ(a[i].prim, b[i].prim) << what << " ray " << i;
        if (a[i].prim == kNoHit) continue;
        ++hits;
        ASSERT_EQ(std::memcmp(&a[i], &b[i], sizeof(Hit)), 0) << what << " ray " << i << ": t " << a[i].t << " vs " << b[i].t;
    }
    EXPECT_GT(hits, 10u) << what << ": too few hits to mean anything";
}

}  // namespace

TEST(Queries, ClosestAndAnyHitMatchBruteForce) {
    std::vector<bvhf_test::NamedMesh> scenes = bvhf_test::adversarial_corpus();
    scenes.push_back({"soup 20000", bvhf_test::random_soup(20000, 21, 0.03f)});
    const std::vector<Ray> rays = random_rays(4000, 99);
    for (const auto& scene : scenes) {
        for (TriangleTest test : {TriangleTest::watertight, TriangleTest::moller_trumbore}) {
            std::vector<Hit> oracle(rays.size());
            std::vector<uint8_t> oracle_any(rays.size());
            closest_hit_brute_force_cpu(scene.mesh, rays, oracle, test);
            // Ignore the closest hit's triangle in the any-hit query, as AO does.
            std::vector<uint32_t> ignore(rays.size());
            for (size_t i = 0; i < rays.size(); ++i) ignore[i] = oracle[i].prim;
            any_hit_brute_force_cpu(scene.mesh, rays, oracle_any, test, ignore);
            for (const BuildOptions& o : bvhf_test::every_cpu_builder()) {
                const Bvh bvh = build_bvh_cpu(scene.mesh, o);
                const std::string what = scene.name + " / " + builder_name(o.builder) +
                                         std::to_string(int(o.morton)) + " / " + triangle_test_name(test);
                std::vector<Hit> hits(rays.size());
                closest_hit_cpu(bvh, rays, hits, test);
                if (scene.mesh.triangles.size() > 30) {
                    expect_same_hits(hits, oracle, what);
                } else {
                    for (size_t i = 0; i < rays.size(); ++i) ASSERT_EQ(0, std::memcmp(&hits[i], &oracle[i], sizeof(Hit))) << what;
                }
                std::vector<uint8_t> any(rays.size());
                any_hit_cpu(bvh, rays, any, test, ignore);
                ASSERT_EQ(any, oracle_any) << what;
            }
        }
    }
}

TEST(Queries, EqualDistancesResolveToTheLowestId) {
    // Duplicated triangles: every hit has a twin at the same t; the lower id must win, in the
    // BVH as in brute force, whatever order the traversal meets them.
    const Mesh mesh = bvhf_test::duplicated_and_degenerate(3000, 5);
    const std::vector<Ray> rays = random_rays(5000, 4);
    for (const BuildOptions& o : bvhf_test::every_cpu_builder()) {
        const Bvh bvh = build_bvh_cpu(mesh, o);
        std::vector<Hit> hits(rays.size());
        closest_hit_cpu(bvh, rays, hits);
        size_t checked = 0;
        for (const Hit& h : hits) {
            if (h.prim == kNoHit) continue;
            ASSERT_LT(h.prim, 3000u) << "the higher-id duplicate won";
            ++checked;
        }
        EXPECT_GT(checked, 100u);
    }
}

TEST(Queries, FramesMatchBruteForceExactly) {
    const Mesh mesh = bvhf_test::random_soup(3000, 31, 0.08f);
    LookAt look;
    look.eye = {0.5f, 0.6f, 2.2f};
    look.target = {0.5f, 0.5f, 0.5f};
    const Camera camera = camera_from_look_at(look, 96, 64);
    for (TriangleTest test : {TriangleTest::watertight, TriangleTest::moller_trumbore}) {
        RenderOptions ro;
        ro.test = test;
        const Frame oracle = render_brute_force_cpu(mesh, camera, ro);
        size_t hit = 0, occluded = 0;
        for (size_t p = 0; p < oracle.face_ids.size(); ++p) {
            hit += oracle.face_ids[p] >= 0;
            occluded += oracle.ao[p] < 1.0f;
        }
        ASSERT_GT(hit, oracle.face_ids.size() / 4);
        ASSERT_GT(occluded, hit / 4);
        for (const BuildOptions& o : bvhf_test::every_cpu_builder()) {
            const Frame f = render_cpu(build_bvh_cpu(mesh, o), camera, ro);
            ASSERT_EQ(f.face_ids, oracle.face_ids) << builder_name(o.builder);
            ASSERT_EQ(0, std::memcmp(f.t.data(), oracle.t.data(), f.t.size() * sizeof(float))) << builder_name(o.builder);
            ASSERT_EQ(0, std::memcmp(f.ao.data(), oracle.ao.data(), f.ao.size() * sizeof(float))) << builder_name(o.builder);
        }
    }
}

TEST(Queries, MismatchedSpansAreRejected) {
    const Mesh mesh = bvhf_test::random_soup(10, 1);
    const Bvh bvh = build_bvh_cpu(mesh);
    std::vector<Ray> rays(3);
    std::vector<Hit> hits(2);
    EXPECT_THROW(closest_hit_cpu(bvh, rays, hits), Error);
}
