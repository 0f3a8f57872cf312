// The CPU's SIMD 8-wide layout (src/cpu/simd8.h): its trees validate for every builder and leaf
// size, and every instruction set the library was built for (Highway's targets this CPU runs)
// answers closest-hit and any-hit queries exactly as brute force does, bit for bit, on the
// adversarial corpus and on rays made to hit edges and vertices (the watertight test's
// double-precision fallback); its AO rays are core's bit for bit.
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <cstring>
#include <iterator>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "bvhforge/accel.h"
#include "bvhforge/error.h"
#include "bvhforge/render.h"
#include "core/ao.h"
#include "core/layout.h"
#include "core/math/vec.h"
#include "core/ray.h"
#include "cpu/builders_cpu.h"
#include "cpu/query_cpu.h"
#include "cpu/simd8.h"
#include "cpu/wide_cpu.h"
#include "support/synthetic.h"

using namespace bvhforge;

namespace {

#define SIMD8_OR_SKIP() \
    if (!cpu::simd8_available()) GTEST_SKIP() << "this build has no simd8 layout (no Highway)"

/// Restricts the traversal to one instruction set for a scope.
struct TargetScope {
    explicit TargetScope(const std::string& name) { cpu::simd8_use_target(name); }
    ~TargetScope() { cpu::simd8_use_target(""); }
};

/// Random rays around the unit cube, some axis-parallel, some short, some starting inside.
std::vector<Ray> random_rays(uint32_t n, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-0.5f, 1.5f), in(0.0f, 1.0f);
    std::vector<Ray> rays;
    for (uint32_t k = 0; k < n; ++k) {
        const Vec3 o{u(rng), u(rng), u(rng)};
        Vec3 d = core::normalize(Vec3{in(rng), in(rng), in(rng)} - o);
        if (k % 7 == 0) d = Vec3{0, 0, o.z < 0.5f ? 1.0f : -1.0f};
        if (k % 11 == 0) d = Vec3{o.x < 0.5f ? 1.0f : -1.0f, -0.0f, 0};  // -0.0: enters through hi
        rays.push_back(Ray{o, k % 13 == 0 ? -0.25f : 0.0f, d, k % 5 == 0 ? 0.7f : 1e30f});
    }
    return rays;
}

/// Rays aimed exactly at vertices and edge midpoints of the mesh, from random origins: they
/// strike shared edges, where an edge function is zero.
std::vector<Ray> feature_rays(const Mesh& mesh, uint32_t n, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-1.0f, 2.0f);
    std::vector<Ray> rays;
    for (uint32_t k = 0; k < n && !mesh.triangles.empty(); ++k) {
        const TriangleIndices& t = mesh.triangles[rng() % mesh.triangles.size()];
        const Vec3 a = mesh.vertices[t.v0], b = mesh.vertices[t.v1];
        const Vec3 target = k % 2 ? a : (a + b) * 0.5f;
        const Vec3 o = k % 3 ? Vec3{u(rng), u(rng), u(rng)} : Vec3{target.x, target.y, target.z - 2.0f};
        rays.push_back(Ray{o, 0.0f, target - o, 1e30f});
    }
    return rays;
}

/// Exactly equal hit records (prim, t, u, v bits) and occlusion flags.
void expect_identical(const std::vector<Hit>& a, const std::vector<Hit>& b, const std::string& what) {
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) {
        ASSERT_EQ(a[i].prim, b[i].prim) << what << " ray " << i;
        if (a[i].prim != kNoHit) {
            ASSERT_EQ(std::memcmp(&a[i], &b[i], sizeof(Hit)), 0) << what << " ray " << i;
        }
    }
}

/// Whether the ray's segment up to `before` misses the box of triangle `id`, so that a traversal
/// may rightly skip it: pruning by boxes is exact geometry, while a brute-force hit can lie
/// outside its triangle's box by rounding (Moller-Trumbore next to an edge) or carry a t that is
/// off by more than the box test's slack (a sliver almost in the ray's plane).
bool box_excludes(const Mesh& mesh, const Ray& ray, uint32_t id, float before) {
    const TriangleIndices& t = mesh.triangles[id];
    Aabb box = core::empty_aabb();
    for (uint32_t v : {t.v0, t.v1, t.v2}) box = core::merge(box, Aabb{mesh.vertices[v], mesh.vertices[v]});
    float entry;
    return !core::intersect_box(box, core::make_ray_data(ray), before, entry);
}

/// Every hit equal to brute force's bit for bit, except where the brute-force hit's triangle box
/// is not on the ray before the reported hit (box_excludes); those must be rare.
void expect_as_brute_force(const Mesh& mesh, const std::vector<Ray>& rays, const std::vector<Hit>& hits,
                           const std::vector<Hit>& oracle, const std::string& what) {
    size_t excused = 0;
    for (size_t i = 0; i < rays.size(); ++i) {
        if (hits[i].prim == oracle[i].prim &&
            (hits[i].prim == kNoHit || std::memcmp(&hits[i], &oracle[i], sizeof(Hit)) == 0)) {
            continue;
        }
        ASSERT_NE(oracle[i].prim, kNoHit) << what << " ray " << i << ": a hit brute force does not find";
        ASSERT_TRUE(box_excludes(mesh, rays[i], oracle[i].prim, hits[i].prim == kNoHit ? rays[i].tmax : hits[i].t))
            << what << " ray " << i << ": triangle " << hits[i].prim << " instead of " << oracle[i].prim;
        ++excused;
    }
    EXPECT_LE(excused, rays.size() / 500) << what;
}

/// Brute force's answers for a batch of rays: the closest hits, and the any-hit flags of the same
/// rays with each one's own closest triangle ignored (as shadow rays leave a surface).
struct Oracle {
    std::vector<Hit> closest;
    std::vector<uint32_t> ignore;
    std::vector<uint8_t> any;
};

Oracle brute_force(const Mesh& mesh, const std::vector<Ray>& rays, TriangleTest test) {
    Oracle o{std::vector<Hit>(rays.size()), std::vector<uint32_t>(rays.size()), std::vector<uint8_t>(rays.size())};
    closest_hit_brute_force_cpu(mesh, rays, o.closest, test);
    for (size_t i = 0; i < rays.size(); ++i) o.ignore[i] = o.closest[i].prim;
    any_hit_brute_force_cpu(mesh, rays, o.any, test, o.ignore);
    return o;
}

}  // namespace

TEST(Simd8, TreesValidateForEveryBuilderAndLeafSize) {
    SIMD8_OR_SKIP();
    for (const auto& scene : bvhf_test::adversarial_corpus()) {
        for (const BuildOptions& o : bvhf_test::every_cpu_builder()) {
            const Bvh bvh = build_bvh_cpu(scene.mesh, o);
            const Simd8Bvh wide = cpu::build_simd8(bvh);
            EXPECT_NO_THROW(cpu::validate_simd8(wide, bvh)) << scene.name << " / " << builder_name(o.builder);
        }
        // Big BVH2 leaves (the SAH builder's, collapsed ones) take several blocks.
        for (uint32_t leaf : {1u, 13u, 64u}) {
            const Bvh bvh = collapse_leaves(build_bvh_cpu(scene.mesh), leaf);
            EXPECT_NO_THROW(cpu::validate_simd8(cpu::build_simd8(bvh), bvh)) << scene.name << " leaf " << leaf;
        }
    }
}

TEST(Simd8, ValidatorCatchesCorruption) {
    SIMD8_OR_SKIP();
    const Bvh bvh = build_bvh_cpu(bvhf_test::random_soup(500, 3));
    const Simd8Bvh good = cpu::build_simd8(bvh);
    ASSERT_GT(good.nodes.size(), 2u);
    Simd8Bvh bad = good;
    bad.nodes[1].hi[0][0] = bad.nodes[1].lo[0][0] - 1.0f;  // a box that holds nothing it should
    EXPECT_THROW(cpu::validate_simd8(bad, bvh), Error);
    bad = good;
    bad.blocks[0].slot[0] = bad.blocks[0].slot[1];  // one triangle twice, another never
    EXPECT_THROW(cpu::validate_simd8(bad, bvh), Error);
    bad = good;
    bad.blocks.back().v[0][0][0] += 0.25f;  // a vertex that is not the mesh's
    EXPECT_THROW(cpu::validate_simd8(bad, bvh), Error);
    bad = good;
    ++bad.depth;
    EXPECT_THROW(cpu::validate_simd8(bad, bvh), Error);
}

TEST(Simd8, EveryInstructionSetAnswersAsBruteForce) {
    SIMD8_OR_SKIP();
    const std::vector<std::string> targets = cpu::simd8_targets();
    ASSERT_FALSE(targets.empty());
    std::vector<bvhf_test::NamedMesh> scenes = bvhf_test::adversarial_corpus();
    scenes.push_back({"soup 20000", bvhf_test::random_soup(20000, 21, 0.03f)});
    for (const auto& scene : scenes) {
        std::vector<Ray> rays = random_rays(1500, 7);
        const std::vector<Ray> aimed = feature_rays(scene.mesh, 1500, 8);
        rays.insert(rays.end(), aimed.begin(), aimed.end());
        for (TriangleTest test : {TriangleTest::watertight, TriangleTest::moller_trumbore}) {
            const Oracle oracle = brute_force(scene.mesh, rays, test);
            for (const BuildOptions& o : {BuildOptions{}, BuildOptions{Builder::sah}}) {
                Bvh bvh = build_bvh_cpu(scene.mesh, o);
                bvh.simd8 = cpu::build_simd8(bvh);
                for (const std::string& target : targets) {
                    const TargetScope scope(target);
                    ASSERT_EQ(target, cpu::simd8_target());
                    const std::string what = scene.name + " / " + builder_name(o.builder) + " / " +
                                             triangle_test_name(test) + " / " + target;
                    std::vector<Hit> hits(rays.size());
                    closest_hit_cpu(bvh, rays, hits, test);
                    expect_as_brute_force(scene.mesh, rays, hits, oracle.closest, what);
                    std::vector<uint8_t> any(rays.size());
                    any_hit_cpu(bvh, rays, any, test, oracle.ignore);
                    ASSERT_EQ(any, oracle.any) << what;
                }
            }
        }
    }
}

TEST(Simd8, SharedEdgesAreNeverMissed) {
    SIMD8_OR_SKIP();
    // A grid of triangles: every ray aimed at a vertex or an edge must hit, through every
    // instruction set (watertightness, Woop et al. 2013, kept by the SIMD test).
    Mesh grid;
    const uint32_t n = 24;
    for (uint32_t j = 0; j <= n; ++j)
        for (uint32_t i = 0; i <= n; ++i) grid.vertices.push_back(Vec3{float(i) / n, float(j) / n, 0.25f * float((i * j) % 3)});
    for (uint32_t j = 0; j < n; ++j) {
        for (uint32_t i = 0; i < n; ++i) {
            const uint32_t a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
            grid.triangles.push_back(TriangleIndices{a, b, d});
            grid.triangles.push_back(TriangleIndices{a, d, c});
        }
    }
    std::vector<Ray> rays;
    for (uint32_t j = 1; j < n; ++j) {
        for (uint32_t i = 1; i < n; ++i) {
            const Vec3 v = grid.vertices[j * (n + 1) + i];
            rays.push_back(Ray{Vec3{v.x, v.y, 3.0f}, 0.0f, Vec3{0, 0, -1}, 1e30f});
            const Vec3 w = grid.vertices[j * (n + 1) + i + 1];
            const Vec3 mid = (v + w) * 0.5f;
            rays.push_back(Ray{Vec3{mid.x + 0.3f, mid.y - 0.2f, 2.0f}, 0.0f, mid - Vec3{mid.x + 0.3f, mid.y - 0.2f, 2.0f}, 1e30f});
        }
    }
    Bvh bvh = build_bvh_cpu(grid);
    bvh.simd8 = cpu::build_simd8(bvh);
    std::vector<Hit> oracle(rays.size());
    closest_hit_brute_force_cpu(grid, rays, oracle);
    for (const std::string& target : cpu::simd8_targets()) {
        const TargetScope scope(target);
        std::vector<Hit> hits(rays.size());
        closest_hit_cpu(bvh, rays, hits);
        for (size_t k = 0; k < hits.size(); ++k) ASSERT_NE(hits[k].prim, kNoHit) << target << " ray " << k;
        expect_identical(hits, oracle, target);
    }
}

TEST(Simd8, BigTreesAreMadeInPiecesAlikeOnEveryThreadCount) {
    SIMD8_OR_SKIP();
    // 100K triangles: over the conversion's parallel threshold, so the top is made breadth first
    // and the pieces below it in parallel, then concatenated.
    const Mesh mesh = bvhf_test::random_soup(100000, 5, 0.01f);
    const Bvh bvh = build_bvh_cpu(mesh);
    const int saved = omp_get_max_threads();
    std::vector<Simd8Bvh> made;
    for (int threads : {1, 2, 3}) {
        omp_set_num_threads(threads);
        made.push_back(cpu::build_simd8(bvh));
    }
    omp_set_num_threads(saved);
    ASSERT_NO_THROW(cpu::validate_simd8(made[0], bvh));
    for (size_t k = 1; k < made.size(); ++k) {
        ASSERT_EQ(made[k].depth, made[0].depth);
        ASSERT_EQ(made[k].nodes.size(), made[0].nodes.size());
        ASSERT_EQ(made[k].blocks.size(), made[0].blocks.size());
        EXPECT_EQ(std::memcmp(made[k].nodes.data(), made[0].nodes.data(), made[0].nodes.size() * sizeof(Simd8Node)), 0);
        EXPECT_EQ(std::memcmp(made[k].blocks.data(), made[0].blocks.data(), made[0].blocks.size() * sizeof(TriangleBlock)), 0);
    }
    std::vector<Ray> rays = random_rays(600, 17);
    const std::vector<Ray> aimed = feature_rays(mesh, 600, 18);
    rays.insert(rays.end(), aimed.begin(), aimed.end());
    const Oracle oracle = brute_force(mesh, rays, TriangleTest::watertight);
    std::vector<Hit> hits(rays.size());
    std::vector<uint8_t> any(rays.size());
    Bvh traced = bvh;
    traced.simd8 = made[0];
    closest_hit_cpu(traced, rays, hits, TriangleTest::watertight);
    expect_as_brute_force(mesh, rays, hits, oracle.closest, "100K soup in pieces");
    any_hit_cpu(traced, rays, any, TriangleTest::watertight, oracle.ignore);
    EXPECT_EQ(any, oracle.any);
}

TEST(Simd8, OneTriangleAndTinyTrees) {
    SIMD8_OR_SKIP();
    for (uint32_t n : {1u, 2u, 8u, 9u}) {
        const Mesh mesh = bvhf_test::random_soup(n, 40 + n, 0.5f);
        Bvh bvh = build_bvh_cpu(mesh);
        bvh.simd8 = cpu::build_simd8(bvh);
        cpu::validate_simd8(bvh.simd8, bvh);
        EXPECT_EQ(bvh.simd8.nodes.size(), 1u) << n << " triangles fit the root's leaves";
        const std::vector<Ray> rays = random_rays(3000, n);
        std::vector<Hit> oracle(rays.size()), hits(rays.size());
        closest_hit_brute_force_cpu(mesh, rays, oracle);
        closest_hit_cpu(bvh, rays, hits);
        expect_identical(hits, oracle, std::to_string(n) + " triangles");
    }
}

TEST(Simd8, UnknownInstructionSetIsRefused) {
    SIMD8_OR_SKIP();
    EXPECT_THROW(cpu::simd8_use_target("NEON_BF16_PLUS"), Error);
}

TEST(Simd8, TheCpuAccelTracesItByDefaultAndCountsItsOwnWork) {
    SIMD8_OR_SKIP();
    const Mesh mesh = bvhf_test::random_soup(20000, 5, 0.03f);
    Accel simd(Device::cpu());
    simd.build(mesh);
    EXPECT_EQ(simd.trace_layout(), TraceLayout::simd8);
    BuildOptions o;
    o.layout = TraceLayout::bvh2;
    Accel bvh2(Device::cpu());
    bvh2.build(mesh, o);
    ASSERT_EQ(bvh2.trace_layout(), TraceLayout::bvh2);
    LookAt look;
    look.eye = {0.5f, 0.6f, 2.2f};
    look.target = {0.5f, 0.5f, 0.5f};
    const Camera camera = camera_from_look_at(look, 64, 48);
    const Frame a = simd.render(camera), b = bvh2.render(camera);
    ASSERT_EQ(a.face_ids, b.face_ids);
    ASSERT_EQ(0, std::memcmp(a.t.data(), b.t.data(), a.t.size() * sizeof(float)));
    ASSERT_EQ(0, std::memcmp(a.ao.data(), b.ao.data(), a.ao.size() * sizeof(float)));
    // An 8-wide tree has about a third of the BVH2's levels: far fewer node fetches per ray.
    const TraversalStats ws = simd.traversal_stats(camera, {}, 2), bs = bvh2.traversal_stats(camera, {}, 2);
    EXPECT_EQ(ws.node_bytes, sizeof(Simd8Node));
    EXPECT_EQ(bs.node_bytes, sizeof(TraceNode));
    EXPECT_EQ(ws.primary_rays, bs.primary_rays);
    EXPECT_EQ(ws.ao_rays, bs.ao_rays);
    EXPECT_GT(ws.nodes_per_primary, 1.0);
    EXPECT_LT(2.0 * ws.nodes_per_primary, bs.nodes_per_primary);
    EXPECT_LT(2.0 * ws.nodes_per_ao, bs.nodes_per_ao);
}

namespace {

/// Every field of two rays, bit for bit.
void expect_same_ray(const core::RayData& got, const core::RayData& want, const std::string& what) {
    const auto bits = [](float f) { return core::float_bits(f); };
    const float g[] = {got.origin.x, got.origin.y, got.origin.z, got.dir.x,     got.dir.y,     got.dir.z,  got.inv_dir.x,
                       got.inv_dir.y, got.inv_dir.z, got.tmin,   got.tmax,      got.woop.sx,   got.woop.sy, got.woop.sz};
    const float w[] = {want.origin.x, want.origin.y, want.origin.z, want.dir.x,   want.dir.y,   want.dir.z,   want.inv_dir.x,
                       want.inv_dir.y, want.inv_dir.z, want.tmin,   want.tmax,    want.woop.sx, want.woop.sy, want.woop.sz};
    for (size_t k = 0; k < std::size(g); ++k) ASSERT_EQ(bits(g[k]), bits(w[k])) << what << ", float field " << k;
    ASSERT_EQ(got.neg_x, want.neg_x) << what;
    ASSERT_EQ(got.neg_y, want.neg_y) << what;
    ASSERT_EQ(got.neg_z, want.neg_z) << what;
    ASSERT_EQ(got.woop.kx, want.woop.kx) << what;
    ASSERT_EQ(got.woop.ky, want.woop.ky) << what;
    ASSERT_EQ(got.woop.kz, want.woop.kz) << what;
}

}  // namespace

TEST(Simd8AoRays, AreCoresBitForBit) {
    SIMD8_OR_SKIP();
    // AO frames on random triangles and on triangles facing each axis both ways (the tangent's
    // other up vector, directions with zero components); uniforms from the course's LCG and at
    // the edges: 0, the largest below 1, the quarter turns of phi and their neighbours.
    std::mt19937 rng(17);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    std::vector<core::AoFrame> frames;
    const Vec3 eye{0.3f, -0.2f, 5.0f};
    for (int k = 0; k < 400; ++k) {
        const Vec3 a{u(rng), u(rng), u(rng)}, b{u(rng), u(rng), u(rng)}, c{u(rng), u(rng), u(rng)};
        frames.push_back(core::ao_frame(eye, core::normalize(Vec3{u(rng), u(rng), -1.0f}), 4.0f + u(rng), a, b, c));
    }
    const Vec3 o{0, 0, 0}, x{1, 0, 0}, y{0, 1, 0}, z{0, 0, 1};
    for (const Vec3 dir : {Vec3{0, 0, -1}, Vec3{0, 0, 1}, Vec3{-1, 0, 0}, Vec3{0, 1, 0}}) {
        frames.push_back(core::ao_frame(eye, dir, 2.0f, o, x, y));
        frames.push_back(core::ao_frame(eye, dir, 2.0f, o, y, z));
        frames.push_back(core::ao_frame(eye, dir, 2.0f, o, z, x));
    }
    std::vector<float> uniforms;
    uint32_t s = 12345;
    for (int k = 0; k < 64; ++k) uniforms.push_back(core::lcg_next(s));
    for (const float e : {0.0f, 1.0f - 1.0f / 16777216.0f, 0.125f, 0.25f, 0.375f, 0.5f, 0.625f, 0.75f, 0.875f}) {
        uniforms.push_back(e);
        uniforms.push_back(std::nextafter(e, 1.0f));
        if (e > 0.0f) uniforms.push_back(std::nextafter(e, 0.0f));
    }
    const size_t m = uniforms.size();
    for (const std::string& target : cpu::simd8_targets()) {
        const TargetScope scope(target);
        for (size_t fi = 0; fi < frames.size(); ++fi) {
            for (const uint32_t n : {8u, 5u, 1u}) {
                for (size_t start = 0; start < m; start += 7) {
                    float u1[8], u2[8];
                    for (uint32_t a = 0; a < n; ++a) {
                        u1[a] = uniforms[(start + a) % m];
                        u2[a] = uniforms[(start + 3 * a + fi) % m];
                    }
                    core::RayData got[8], want[8];
                    cpu::Simd8MakeAoRays{}(frames[fi], u1, u2, n, 7.5f, got);
                    core::MakeAoRays{}(frames[fi], u1, u2, n, 7.5f, want);
                    for (uint32_t a = 0; a < n; ++a) {
                        expect_same_ray(got[a], want[a], target + " frame " + std::to_string(fi) + " n " + std::to_string(n) +
                                                             " lane " + std::to_string(a));
                    }
                }
            }
        }
    }
}

TEST(Simd8Rays, AreMakeRayDatasBitForBit) {
    SIMD8_OR_SKIP();
    // Random directions, and those where the axis choice ties or a component is zero, negative
    // zero, tiny (subnormal) or huge: every field against core::make_ray_data, blocks of 8, 5, 1.
    std::mt19937 rng(23);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    std::vector<Ray> rays;
    const auto add = [&](Vec3 dir) {
        rays.push_back(Ray{Vec3{u(rng), u(rng), 10.0f * u(rng)}, 1e-4f * (u(rng) + 1.0f), dir, 5.0f + u(rng)});
    };
    for (int k = 0; k < 2000; ++k) add(Vec3{u(rng), u(rng), u(rng)});
    const float edge[] = {0.0f, -0.0f, 1.0f, -1.0f, 0.5f, 1e-40f, -1e-40f, 3e38f, std::nextafter(1.0f, 2.0f)};
    for (const float a : edge)
        for (const float b : edge)
            for (const float c : edge)
                if (a != 0.0f || b != 0.0f || c != 0.0f) add(Vec3{a, b, c});
    for (const std::string& target : cpu::simd8_targets()) {
        const TargetScope scope(target);
        for (const uint32_t n : {8u, 5u, 1u}) {
            for (size_t first = 0; first + n <= rays.size(); first += n) {
                core::RayData got[8];
                cpu::Simd8MakeRays{}(rays.data() + first, n, got);
                for (uint32_t a = 0; a < n; ++a)
                    expect_same_ray(got[a], core::make_ray_data(rays[first + a]),
                                    target + " ray " + std::to_string(first + a) + " n " + std::to_string(n));
            }
        }
    }
}
