// The closest point on a triangle (core/closest_point.h) against exact expectations and a dense
// double-precision search, on ordinary, thin and degenerate triangles, with points on vertices,
// edges and faces, near and far.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "core/closest_point.h"

using namespace bvhforge;
using namespace bvhforge::core;

namespace {

struct D3 {
    double x, y, z;
};
D3 d3(Vec3 v) { return {v.x, v.y, v.z}; }
double dist2(D3 a, D3 b) { return (a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) + (a.z - b.z) * (a.z - b.z); }

/// The squared distance from p to the triangle in double precision: the face's plane projection
/// when it falls inside, else the nearest point of the three edges (each solved exactly).
double exact_dist2(Vec3 pf, Vec3 af, Vec3 bf, Vec3 cf) {
    const D3 p = d3(pf), a = d3(af), b = d3(bf), c = d3(cf);
    const auto sub = [](D3 u, D3 v) { return D3{u.x - v.x, u.y - v.y, u.z - v.z}; };
    const auto dot = [](D3 u, D3 v) { return u.x * v.x + u.y * v.y + u.z * v.z; };
    const auto segment = [&](D3 s, D3 e) {
        const D3 d = sub(e, s);
        const double len2 = dot(d, d);
        double t = len2 > 0 ? dot(sub(p, s), d) / len2 : 0.0;
        t = std::fmin(std::fmax(t, 0.0), 1.0);
        return dist2(p, D3{s.x + t * d.x, s.y + t * d.y, s.z + t * d.z});
    };
    double best = std::fmin(segment(a, b), std::fmin(segment(a, c), segment(b, c)));
    const D3 e1 = sub(b, a), e2 = sub(c, a), ap = sub(p, a);
    const double d11 = dot(e1, e1), d12 = dot(e1, e2), d22 = dot(e2, e2), d1 = dot(ap, e1), d2 = dot(ap, e2);
    const double det = d11 * d22 - d12 * d12;
    if (det > 1e-30 * d11 * d22) {
        const double u = (d22 * d1 - d12 * d2) / det, v = (d11 * d2 - d12 * d1) / det;
        if (u >= 0 && v >= 0 && u + v <= 1) {
            best = std::fmin(best, dist2(p, D3{a.x + u * e1.x + v * e2.x, a.y + u * e1.y + v * e2.y, a.z + u * e1.z + v * e2.z}));
        }
    }
    return best;
}

}  // namespace

TEST(ClosestPoint, VerticesEdgesAndFaceOfAKnownTriangle) {
    const Vec3 a{0, 0, 0}, b{2, 0, 0}, c{0, 2, 0};
    struct Case {
        Vec3 p;
        Vec3 expect;
        float u, v;
    };
    const Case cases[] = {
        {{-1, -1, 0}, {0, 0, 0}, 0, 0},      // beyond vertex a
        {{3, -1, 1}, {2, 0, 0}, 1, 0},       // beyond vertex b
        {{-1, 3, -1}, {0, 2, 0}, 0, 1},      // beyond vertex c
        {{1, -5, 0}, {1, 0, 0}, 0.5f, 0},    // beyond edge ab
        {{-5, 1, 2}, {0, 1, 0}, 0, 0.5f},    // beyond edge ac
        {{2, 2, 0}, {1, 1, 0}, 0.5f, 0.5f},  // beyond edge bc
        {{0.5f, 0.5f, 3}, {0.5f, 0.5f, 0}, 0.25f, 0.25f},  // above the face
        {{0.5f, 0.5f, 0}, {0.5f, 0.5f, 0}, 0.25f, 0.25f},  // on the face
        {{1, 0, 0}, {1, 0, 0}, 0.5f, 0},     // on an edge
        {{0, 2, 0}, {0, 2, 0}, 0, 1},        // on a vertex
    };
    for (const Case& k : cases) {
        const PointOnTriangle q = closest_point_on_triangle(k.p, a, b, c);
        EXPECT_FLOAT_EQ(q.point.x, k.expect.x);
        EXPECT_FLOAT_EQ(q.point.y, k.expect.y);
        EXPECT_FLOAT_EQ(q.point.z, k.expect.z);
        EXPECT_FLOAT_EQ(q.u, k.u);
        EXPECT_FLOAT_EQ(q.v, k.v);
        EXPECT_FLOAT_EQ(q.dist2, float(dist2(d3(k.p), d3(k.expect))));
    }
}

/// Random, thin, sliver and degenerate triangles (a point, collinear vertices) and points at
/// every distance, at scales from 1e-18 to 1e11 (near kMaxCoordinate, where four lengths
/// multiplied overflow a float): the distance is the exact one to float precision, the point lies
/// on the triangle (its barycentrics in range) and at that distance.
TEST(ClosestPoint, EqualsAnExactSearchOnEveryKindOfTriangle) {
    std::mt19937 rng(21);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    for (int k = 0; k < 200000; ++k) {
        Vec3 a{u(rng), u(rng), u(rng)}, b{u(rng), u(rng), u(rng)}, c{u(rng), u(rng), u(rng)};
        switch (k % 7) {
            case 0: c = a + (b - a) * 0.37f; break;                    // collinear
            case 1: b = a, c = a; break;                               // a point
            case 2: c = b + Vec3{1e-6f, 0, 0}; break;                  // a sliver
            case 3: b = a; break;                                      // an edge twice
            default: break;
        }
        const float scale = k % 5 == 0 ? 100.0f : 1.0f;
        Vec3 p = Vec3{u(rng), u(rng), u(rng)} * scale;
        if (k % 11 == 0) p = a + (b - a) * 0.5f;  // on an edge
        if (k % 13 == 0) p = b;                   // on a vertex
        const float world = k % 3 == 0 ? 1.0f : (k % 3 == 1 ? 1e11f : 1e-18f);
        a = a * world, b = b * world, c = c * world, p = p * world;
        const PointOnTriangle q = closest_point_on_triangle(p, a, b, c);
        const double exact = exact_dist2(p, a, b, c);
        const double tolerance = 1e-5 * std::fmax(exact, 1e-3 * double(scale) * scale * world * world);
        ASSERT_NEAR(q.dist2, exact, tolerance) << "case " << k;
        ASSERT_GE(q.u, 0.0f);
        ASSERT_GE(q.v, 0.0f);
        ASSERT_LE(q.u + q.v, 1.0f + 1e-6f);
        ASSERT_NEAR(q.dist2, dist2(d3(p), d3(q.point)), tolerance);
    }
}

/// Box distances are lower bounds within 1e-4 of the exact ones, 0 inside and on the box, and
/// never above the computed distance of a triangle inside the box (what pruning relies on): here
/// triangles in a box's face planes, at coordinates up to 1e6, and points near them.
TEST(ClosestPoint, BoxDistanceIsALowerBoundOfEveryTriangleInside) {
    EXPECT_EQ(box_distance2(Vec3{0.5f, 0.5f, 0.5f}, 0, 1, 0, 1, 0, 1), 0.0f);
    EXPECT_EQ(box_distance2(Vec3{1, 1, 1}, 0, 1, 0, 1, 0, 1), 0.0f);
    EXPECT_LE(box_distance2(Vec3{3, 0.5f, 0.5f}, 0, 1, 0, 1, 0, 1), 4.0f);
    EXPECT_GE(box_distance2(Vec3{3, 0.5f, 0.5f}, 0, 1, 0, 1, 0, 1), 4.0f * (1 - 1e-4f));
    EXPECT_LE(box_distance2(Vec3{-1, -1, 2}, 0, 1, 0, 1, 0, 1), 3.0f);
    EXPECT_GE(box_distance2(Vec3{-1, -1, 2}, 0, 1, 0, 1, 0, 1), 3.0f * (1 - 1e-4f));
    std::mt19937 rng(8);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    for (int k = 0; k < 100000; ++k) {
        const float world = std::pow(10.0f, float(k % 7) - 1.0f), offset = k % 2 ? 0.0f : 3.7f * world;
        // A triangle in the plane y = lo.y of its box, a point just above or below that plane.
        const Vec3 a{offset + world * u(rng), offset, offset + world * u(rng)};
        const Vec3 b{offset + world * u(rng), offset, offset + world * u(rng)};
        const Vec3 c{offset + world * u(rng), offset, offset + world * u(rng)};
        const Aabb box{{std::min({a.x, b.x, c.x}), offset, std::min({a.z, b.z, c.z})},
                       {std::max({a.x, b.x, c.x}), offset + world * u(rng), std::max({a.z, b.z, c.z})}};
        const Vec3 p{offset + world * u(rng), offset - world * 1e-4f * u(rng), offset + world * u(rng)};
        const float d2 = closest_point_on_triangle(p, a, b, c).dist2;
        ASSERT_LE(box_distance2(p, box.lo.x, box.hi.x, box.lo.y, box.hi.y, box.lo.z, box.hi.z), d2) << k;
    }
}
