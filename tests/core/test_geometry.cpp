// Ray/box and ray/triangle tests, the deterministic trigonometry and the AO frame.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <vector>
#include <limits>
#include <random>

#include "core/ao.h"
#include "core/intersect/moller_trumbore.h"
#include "core/intersect/watertight.h"
#include "core/ray.h"
#include "core/render_pixel.h"

using namespace bvhforge;
using namespace bvhforge::core;

namespace {

const Aabb kUnitBox{{0, 0, 0}, {1, 1, 1}};

bool box_hit(Vec3 o, Vec3 d, const Aabb& box = kUnitBox, float tmin = 0.0f, float tmax = 1e30f) {
    const RayData r = make_ray_data(o, d, tmin, tmax);
    float t;
    return intersect_box(box, r, tmax, t);
}

}  // namespace

TEST(Slab, BasicHitsAndMisses) {
    EXPECT_TRUE(box_hit({-1, 0.5f, 0.5f}, {1, 0, 0}));
    EXPECT_FALSE(box_hit({-1, 2.0f, 0.5f}, {1, 0, 0}));
    EXPECT_FALSE(box_hit({-1, 0.5f, 0.5f}, {-1, 0, 0}));  // box behind the ray
    EXPECT_TRUE(box_hit({0.5f, 0.5f, 0.5f}, {0.3f, -0.2f, 0.9f}));  // origin inside
    EXPECT_FALSE(box_hit({-1, 0.5f, 0.5f}, {1, 0, 0}, kUnitBox, 0.0f, 0.5f));  // segment too short
}

TEST(Slab, RayInAFacePlaneCountsAsInside) {
    // Origin exactly on the y = 0 and y = 1 planes, direction with zero (and negative zero) y.
    EXPECT_TRUE(box_hit({-1, 0.0f, 0.5f}, {1, 0.0f, 0}));
    EXPECT_TRUE(box_hit({-1, 1.0f, 0.5f}, {1, 0.0f, 0}));
    EXPECT_TRUE(box_hit({-1, 0.0f, 0.5f}, {1, -0.0f, 0}));
    EXPECT_TRUE(box_hit({-1, 1.0f, 0.5f}, {1, -0.0f, 0}));
    // Just outside the plane: a miss.
    EXPECT_FALSE(box_hit({-1, std::nextafter(1.0f, 2.0f), 0.5f}, {1, 0.0f, 0}));
}

TEST(Slab, FlatBoxOfAnAxisAlignedTriangleIsHit) {
    const Aabb flat{{0, 0, 2}, {1, 1, 2}};
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(0.01f, 0.99f);
    for (int k = 0; k < 10000; ++k) {
        const Vec3 target{u(rng), u(rng), 2.0f};
        const Vec3 o{u(rng) * 4 - 2, u(rng) * 4 - 2, -3.0f};
        ASSERT_TRUE(box_hit(o, target - o, flat)) << k;
    }
}

TEST(Triangles, WatertightAndMollerTrumboreAgreeAwayFromEdges) {
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    int compared = 0;
    for (int k = 0; k < 20000; ++k) {
        const Vec3 a{u(rng), u(rng), u(rng)}, b{u(rng), u(rng), u(rng)}, c{u(rng), u(rng), u(rng)};
        const Vec3 o{u(rng) * 3, u(rng) * 3, 3.0f};
        // Aim at a random point of the triangle's plane near it (most rays hit, some miss).
        const float w1 = 0.6f * (u(rng) + 1), w2 = 0.6f * (u(rng) + 1);
        const Vec3 d = normalize(a + (b - a) * w1 + (c - a) * w2 - o);
        // Compare on well-conditioned cases only: no sliver triangles, no grazing rays.
        const Vec3 n = cross(b - a, c - a);
        const float longest = std::max({length(b - a), length(c - b), length(a - c)});
        if (length(n) < 0.2f * longest * longest || std::fabs(dot(normalize(n), d)) < 0.3f) continue;
        TriangleHit mt{}, wt{};
        const bool hit_mt = intersect_moller_trumbore(o, d, a, b, c, 0.0f, 1e30f, mt);
        const bool hit_wt = intersect_watertight(o, watertight_setup(d), a, b, c, 0.0f, 1e30f, wt);
        if (hit_mt && hit_wt) {
            EXPECT_NEAR(mt.t, wt.t, 1e-4f * std::max(1.0f, mt.t));
            EXPECT_NEAR(mt.u, wt.u, 1e-4f);
            EXPECT_NEAR(mt.v, wt.v, 1e-4f);
            ++compared;
        } else if (hit_mt != hit_wt) {
            // They may disagree only for hits on (or within rounding of) an edge.
            const float bary = hit_mt ? std::min({mt.u, mt.v, 1 - mt.u - mt.v}) : std::min({wt.u, wt.v, 1 - wt.u - wt.v});
            EXPECT_LT(bary, 1e-4f) << k;
        }
    }
    EXPECT_GT(compared, 1500);
}

TEST(Triangles, WatertightNeverLeaksThroughSharedEdgesAndVertices) {
    // A fan of 8 triangles around a shared centre vertex, tilted; rays aimed exactly at the
    // shared vertex and at points on the shared edges must hit at least one triangle.
    const Vec3 centre{0.1f, -0.2f, 0.3f};
    Vec3 rim[8];
    for (int k = 0; k < 8; ++k) {
        const double a = k * M_PI / 4;
        rim[k] = Vec3{float(centre.x + std::cos(a)), float(centre.y + std::sin(a)), float(centre.z + 0.3 * std::cos(a))};
    }
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    int leaks_mt = 0;
    for (int k = 0; k < 4000; ++k) {
        Vec3 target = centre;
        if (k % 4 != 0) {  // a point on shared edge (centre, rim[e])
            const int e = k % 8;
            target = centre + (rim[e] - centre) * u(rng);
        }
        const Vec3 o{u(rng) * 4 - 2, u(rng) * 4 - 2, 5.0f};
        const Vec3 d = target - o;
        const WatertightRay wr = watertight_setup(d);
        bool any_wt = false, any_mt = false;
        for (int t = 0; t < 8; ++t) {
            TriangleHit h;
            any_wt |= intersect_watertight(o, wr, centre, rim[t], rim[(t + 1) % 8], 0.0f, 1e30f, h);
            any_mt |= intersect_moller_trumbore(o, d, centre, rim[t], rim[(t + 1) % 8], 0.0f, 1e30f, h);
        }
        ASSERT_TRUE(any_wt) << "watertight leak at ray " << k;
        leaks_mt += !any_mt;
    }
    // Informational: Moller-Trumbore is allowed to leak here (the point of the watertight test).
    RecordProperty("moller_trumbore_leaks", leaks_mt);
}

TEST(Triangles, TRangeAndDegenerates) {
    const Vec3 a{0, 0, 0}, b{1, 0, 0}, c{0, 1, 0};
    const Vec3 o{0.25f, 0.25f, 1.0f}, d{0, 0, -1};
    TriangleHit h;
    EXPECT_TRUE(intersect_watertight(o, watertight_setup(d), a, b, c, 0.0f, 2.0f, h));
    EXPECT_FLOAT_EQ(h.t, 1.0f);
    EXPECT_FLOAT_EQ(h.u, 0.25f);
    EXPECT_FLOAT_EQ(h.v, 0.25f);
    EXPECT_TRUE(intersect_watertight(o, watertight_setup(d), a, b, c, 1.0f, 1.0f, h));  // closed range
    EXPECT_FALSE(intersect_watertight(o, watertight_setup(d), a, b, c, 0.0f, 0.999f, h));
    EXPECT_FALSE(intersect_moller_trumbore(o, d, a, b, c, 1.001f, 2.0f, h));
    // Degenerate triangles are never hit.
    EXPECT_FALSE(intersect_watertight(o, watertight_setup(d), a, b, Vec3{2, 0, 0}, 0.0f, 2.0f, h));
    EXPECT_FALSE(intersect_moller_trumbore(o, d, a, a, a, 0.0f, 2.0f, h));
}

TEST(Trig, DeterministicSinCosIsAccurate) {
    double worst = 0;
    for (int k = 0; k <= 200000; ++k) {
        const float x = float(2 * M_PI * k / 200000.0);
        float s, c;
        sincos_det(x, s, c);
        worst = std::max({worst, std::fabs(s - std::sin(double(x))), std::fabs(c - std::cos(double(x)))});
    }
    EXPECT_LT(worst, 3e-7);
}

// The quadrant of sincos_det by integer selects (issue 15) against the switch it replaced, bit
// for bit, on angles around every quadrant boundary and at random.
TEST(Trig, SinCosQuadrantsAreTheSwitchBitForBit) {
    const auto reference = [](float x, float& s, float& c) {  // the switch form, written out here
        const float q = static_cast<float>(static_cast<int>(x * 0.636619772f + 0.5f));
        float r = x - q * 1.5703125f;
        r = r - q * 4.837512969970703125e-4f;
        r = r - q * 7.549789954891882e-8f;
        const float r2 = r * r;
        const float sp = ((-1.9515295891e-4f * r2 + 8.3321608736e-3f) * r2 + -1.6666654611e-1f) * (r2 * r) + r;
        const float cp = (1.0f - 0.5f * r2) + (r2 * r2) * ((2.443315711809948e-5f * r2 + -1.388731625493765e-3f) * r2 +
                                                          4.166664568298827e-2f);
        switch (static_cast<int>(q) & 3) {
            case 0: s = sp; c = cp; break;
            case 1: s = cp; c = -sp; break;
            case 2: s = -sp; c = -cp; break;
            default: s = -cp; c = sp; break;
        }
    };
    std::mt19937 rng(15);
    std::uniform_real_distribution<float> u(0.0f, 6.2831853f);
    std::vector<float> angles;
    for (int q = 0; q <= 8; ++q) {
        const float edge = float(q * M_PI / 4);
        float x = std::nextafter(std::nextafter(edge, -1.0f), -1.0f);  // two floats below the edge
        for (int k = 0; k < 6; ++k, x = std::nextafter(x, 10.0f)) angles.push_back(x);
    }
    for (int k = 0; k < 100000; ++k) angles.push_back(u(rng));
    for (const float x : angles) {
        float s, c, rs, rc;
        sincos_det(x, s, c);
        reference(x, rs, rc);
        ASSERT_EQ(float_bits(s), float_bits(rs)) << "sin of " << x;
        ASSERT_EQ(float_bits(c), float_bits(rc)) << "cos of " << x;
    }
}

// make_ray_data's setup (the axes by masks, five divisions in two steps; issue 15) against the
// definitions: the inverse direction 1 / d per axis and the paper's watertight setup written out
// with branches (Woop et al. 2013, section 3.1), bit for bit, ties and signed zeros included.
TEST(RaySetup, InverseDirectionAndShearAreTheDefinitionsBitForBit) {
    std::mt19937 rng(16);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    std::vector<Vec3> dirs;
    const float special[] = {0.0f, -0.0f, 1.0f, -1.0f, 0.5f, -0.5f, 1e-30f, -1e-30f, 3e38f};
    for (const float x : special)
        for (const float y : special)
            for (const float z : special)
                if (x != 0.0f || y != 0.0f || z != 0.0f) dirs.push_back(Vec3{x, y, z});
    for (int k = 0; k < 100000; ++k) dirs.push_back(Vec3{u(rng), u(rng), u(rng)});
    for (const Vec3 d : dirs) {
        const float c[3] = {d.x, d.y, d.z};
        int kz = 2;
        if (std::fabs(d.x) > std::fabs(d.y) && std::fabs(d.x) > std::fabs(d.z)) kz = 0;
        else if (std::fabs(d.y) > std::fabs(d.z)) kz = 1;
        int kx = (kz + 1) % 3, ky = (kx + 1) % 3;
        if (c[kz] < 0.0f) std::swap(kx, ky);
        const RayData r = make_ray_data(Vec3{0, 0, 0}, d, 0.0f, 1.0f);
        const WatertightRay w = watertight_setup(d);
        for (const WatertightRay& got : {r.woop, w}) {
            ASSERT_EQ(got.kz, kz) << d.x << " " << d.y << " " << d.z;
            ASSERT_EQ(got.kx, kx);
            ASSERT_EQ(got.ky, ky);
            ASSERT_EQ(float_bits(got.sx), float_bits(c[kx] / c[kz]));
            ASSERT_EQ(float_bits(got.sy), float_bits(c[ky] / c[kz]));
            ASSERT_EQ(float_bits(got.sz), float_bits(1.0f / c[kz]));
        }
        ASSERT_EQ(float_bits(r.inv_dir.x), float_bits(1.0f / d.x));
        ASSERT_EQ(float_bits(r.inv_dir.y), float_bits(1.0f / d.y));
        ASSERT_EQ(float_bits(r.inv_dir.z), float_bits(1.0f / d.z));
    }
}

TEST(Ao, SamplesAreUnitAndInTheHemisphere) {
    std::mt19937 rng(9);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    for (int k = 0; k < 2000; ++k) {
        const Vec3 a{u(rng), u(rng), u(rng)}, b{u(rng), u(rng), u(rng)}, c{u(rng), u(rng), u(rng)};
        const Vec3 dir = normalize(Vec3{u(rng), u(rng), u(rng)});
        const AoFrame f = ao_frame(Vec3{0, 0, 0}, dir, 1.0f, a, b, c);
        if (length(cross(b - a, c - a)) < 1e-3f) continue;
        EXPECT_LE(dot(f.n, dir), 0.0f);  // faces the camera
        EXPECT_NEAR(dot(f.n, f.t), 0.0f, 1e-5f);
        EXPECT_NEAR(dot(f.n, f.b), 0.0f, 1e-5f);
        uint32_t s = ao_seed(k, 1.0f);
        for (int j = 0; j < 8; ++j) {
            const float u1 = lcg_next(s), u2 = lcg_next(s);
            ASSERT_GE(u1, 0.0f);
            ASSERT_LT(u1, 1.0f);
            const Vec3 d = ao_direction(f, u1, u2);
            EXPECT_NEAR(length(d), 1.0f, 1e-5f);
            EXPECT_GE(dot(d, f.n), -1e-6f);
        }
    }
}

/// A pixel's AO rays traced apart (ao_sample_occluded, the GPU's separate AO pass) are the rays
/// render_pixel traces in turn, bit for bit, and give its AO.
TEST(Ao, RaysTracedApartAreThePixelsOwn) {
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    Camera cam;
    cam.width = 64, cam.height = 48;
    cam.fx = cam.fy = 50.0f, cam.cx = 32.0f, cam.cy = 24.0f;
    cam.centre = Vec3{0.1f, 0.2f, -3.0f};
    const float rot[9] = {1, 0, 0, 0, -1, 0, 0, 0, -1};
    std::memcpy(cam.rot, rot, sizeof rot);
    for (int k = 0; k < 500; ++k) {
        PackedTriangle tri{};
        tri.v0 = Vec3{u(rng), u(rng), u(rng)}, tri.v1 = Vec3{u(rng), u(rng), u(rng)}, tri.v2 = Vec3{u(rng), u(rng), u(rng)};
        tri.id = 7;
        const uint32_t i = uint32_t(k * 7) % cam.width, j = uint32_t(k * 13) % cam.height;
        const Hit hit{2.5f + 0.001f * k, 0.25f, 0.25f, 7};
        std::vector<RayData> inline_rays, apart_rays;
        const auto occluded_by = [&](std::vector<RayData>& log) {
            return [&log](const RayData& r, uint32_t ignore) {
                EXPECT_EQ(ignore, 7u);
                log.push_back(r);
                return (log.size() * 2654435761u >> 7) % 3 == 0;  // some rays occluded, some not
            };
        };
        // Samples 5..24: across passes, from the middle of the first.
        const AoParams params{20, 5, 3.0f};
        const PixelResult r =
            render_pixel(cam, i, j, params, &tri, [&](const RayData&) { return SlotHit{hit, 0}; }, occluded_by(inline_rays));
        uint32_t hits = 0;
        for (uint32_t s = 5; s < 25; ++s) hits += ao_sample_occluded(cam, i, j, hit, tri, s, 3.0f, occluded_by(apart_rays));
        ASSERT_EQ(inline_rays.size(), 20u);
        ASSERT_EQ(apart_rays.size(), 20u);
        // Field by field: RayData has padding, whose bytes are not the rays'.
        const auto bits = [](const RayData& r) {
            return std::array<uint32_t, 8>{float_bits(r.origin.x), float_bits(r.origin.y), float_bits(r.origin.z),
                                           float_bits(r.dir.x),    float_bits(r.dir.y),    float_bits(r.dir.z),
                                           float_bits(r.tmin),     float_bits(r.tmax)};
        };
        for (size_t k = 0; k < 20; ++k) EXPECT_EQ(bits(inline_rays[k]), bits(apart_rays[k])) << "pixel " << i << "," << j << " ray " << k;
        EXPECT_EQ(inline_rays[0].tmax, 3.0f);
        EXPECT_EQ(float_bits(r.ao), float_bits(ao_from_hits(hits, 20)));
        EXPECT_EQ(r.face_id, 7);
    }
}

TEST(Ao, LcgAndSeedAreTheCourses) {
    uint32_t s = 1;
    const float x = lcg_next(s);
    EXPECT_EQ(s, 1u * 1664525u + 1013904223u);
    EXPECT_EQ(x, float(s >> 8) / 16777216.0f);
    EXPECT_EQ(ao_seed(7, 2.0f), 0x9E3779B9u ^ 7u ^ 0x40000000u);
}

// normalize() at every scale: where the squared length fits float the result is v * (1 / |v|)
// bit for bit (the course's AO normal); beyond it (|v| > 1.8e19 or < 1e-19) the direction is
// still found, where plain squaring gives zero or an unnormalised vector.
TEST(Geometry, NormalizeFindsTheDirectionAtEveryScale) {
    using bvhforge::Vec3;
    const Vec3 common{3.0f, -4.0f, 12.0f};
    const Vec3 n = bvhforge::core::normalize(common);
    const float inv = 1.0f / std::sqrt(169.0f);
    EXPECT_EQ(n.x, 3.0f * inv);
    EXPECT_EQ(n.y, -4.0f * inv);
    EXPECT_EQ(n.z, 12.0f * inv);
    for (float scale : {1e-30f, 1e-20f, 1e20f, 1e30f, 3e38f / 13.0f}) {
        const Vec3 v{3.0f * scale, -4.0f * scale, 12.0f * scale};
        const Vec3 d = bvhforge::core::normalize(v);
        EXPECT_NEAR(d.x, 3.0f / 13.0f, 1e-6f) << scale;
        EXPECT_NEAR(d.y, -4.0f / 13.0f, 1e-6f) << scale;
        EXPECT_NEAR(d.z, 12.0f / 13.0f, 1e-6f) << scale;
    }
    const Vec3 zero = bvhforge::core::normalize(Vec3{0, 0, 0});
    EXPECT_EQ(zero.x, 0.0f);
    EXPECT_EQ(zero.y, 0.0f);
    EXPECT_EQ(zero.z, 0.0f);
}
