// Accel::closest_point on every device present, against the CPU's brute force bit for bit: points
// uniform around the mesh, near its surface, exactly on its vertices and edges, far away, and
// invalid ones; every builder and both layouts (a wide8 tree on a GPU keeps no BVH2 trace nodes:
// they are made for the query); a radius; arrays in float64 and strided.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <cstring>
#include <limits>
#include <random>

#include "bvhforge/accel.h"
#include "bvhforge/error.h"
#include "bvhforge/tools/scene.h"
#include "support/closed_meshes.h"
#include "support/synthetic.h"
#include "support/test_support.h"

using namespace bvhforge;
using bvhf_test::device_name;
using bvhf_test::devices_under_test;

namespace {

/// Query points for a mesh: uniform in its box grown by half, jittered around vertices, on
/// vertices and edge midpoints exactly, far away, and a few invalid (NaN, infinite, too far).
std::vector<Vec3> query_points(const Mesh& mesh, uint32_t n, uint32_t seed) {
    std::mt19937 rng(seed);
    Aabb box{mesh.vertices[0], mesh.vertices[0]};
    for (const Vec3& v : mesh.vertices) box = Aabb{{std::min(box.lo.x, v.x), std::min(box.lo.y, v.y), std::min(box.lo.z, v.z)},
                                                   {std::max(box.hi.x, v.x), std::max(box.hi.y, v.y), std::max(box.hi.z, v.z)}};
    const Vec3 e{box.hi.x - box.lo.x, box.hi.y - box.lo.y, box.hi.z - box.lo.z};
    std::uniform_real_distribution<float> u(-0.5f, 1.5f), jitter(-0.01f, 0.01f);
    std::uniform_int_distribution<size_t> vertex(0, mesh.vertices.size() - 1), tri(0, mesh.triangles.size() - 1);
    std::vector<Vec3> pts;
    for (uint32_t k = 0; k < n; ++k) {
        switch (k % 6) {
            case 0:
            case 1: pts.push_back({box.lo.x + e.x * u(rng), box.lo.y + e.y * u(rng), box.lo.z + e.z * u(rng)}); break;
            case 2: {
                const Vec3 v = mesh.vertices[vertex(rng)];
                pts.push_back({v.x + e.x * jitter(rng), v.y + e.y * jitter(rng), v.z + e.z * jitter(rng)});
                break;
            }
            case 3: pts.push_back(mesh.vertices[vertex(rng)]); break;
            case 4: {
                const TriangleIndices t = mesh.triangles[tri(rng)];
                const Vec3 a = mesh.vertices[t.v0], b = mesh.vertices[t.v1];
                pts.push_back({(a.x + b.x) * 0.5f, (a.y + b.y) * 0.5f, (a.z + b.z) * 0.5f});
                break;
            }
            default: pts.push_back({box.lo.x + e.x * 40.0f * u(rng), box.hi.y + e.y * 100.0f, box.lo.z - e.z * 7.0f * u(rng)});
        }
    }
    const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
    pts.push_back({nan, 0, 0});
    pts.push_back({0, inf, 0});
    pts.push_back({0, 0, 2e12f});  // beyond kMaxCoordinate
    return pts;
}

void expect_equal_answers(const std::vector<PointHit>& got, const std::vector<PointHit>& expected, const std::string& what) {
    ASSERT_EQ(got.size(), expected.size()) << what;
    size_t differ = 0, first = got.size();
    for (size_t k = 0; k < got.size(); ++k) {
        if (std::memcmp(&got[k], &expected[k], sizeof(PointHit)) != 0) {
            if (differ++ == 0) first = k;
        }
    }
    EXPECT_EQ(differ, 0u) << what << ": answers differing from brute force, the first at point " << first << " (prim "
                          << (first < got.size() ? got[first].prim : 0) << " against "
                          << (first < got.size() ? expected[first].prim : 0) << ")";
}

class ClosestPointOn : public testing::TestWithParam<Device> {};

}  // namespace

INSTANTIATE_TEST_SUITE_P(Devices, ClosestPointOn, testing::ValuesIn(devices_under_test()), device_name);

TEST_P(ClosestPointOn, EqualsBruteForceForEveryBuilderAndLayout) {
    std::vector<bvhf_test::NamedMesh> meshes;
    meshes.push_back({"soup 6000", bvhf_test::random_soup(6000, 3, 0.04f)});
    meshes.push_back({"clustered 3000", bvhf_test::clustered_soup(3000, 4)});
    meshes.push_back({"duplicates and degenerates", bvhf_test::duplicated_and_degenerate(800, 5)});
    meshes.push_back({"identical x40", bvhf_test::identical_triangles(40)});
    meshes.push_back({"one triangle", bvhf_test::random_soup(1, 2, 0.3f)});
    for (const auto& m : meshes) {
        const std::vector<Vec3> pts = query_points(m.mesh, 3000, 11);
        Accel oracle(Device::cpu());
        oracle.build(m.mesh);
        PointQueryOptions brute;
        brute.brute_force = true;
        const std::vector<PointHit> expected = oracle.closest_point(pts, brute);
        size_t found = 0;
        for (const PointHit& h : expected) found += h.prim != kNoHit;
        EXPECT_EQ(found, pts.size() - 3) << m.name << ": every valid point has a closest point";
        for (BuildOptions o : bvhf_test::every_cpu_builder()) {
            for (TraceLayout layout : {TraceLayout::bvh2, TraceLayout::wide8}) {
                o.layout = layout;
                Accel accel(GetParam());
                accel.build(m.mesh, o);
                const std::string what = m.name + " / " + builder_name(o.builder) + " / leaf " + std::to_string(o.max_leaf_size) +
                                         " / " + trace_layout_name(layout);
                expect_equal_answers(accel.closest_point(pts), expected, what);
            }
        }
        // The device's own brute force too.
        Accel accel(GetParam());
        accel.build(m.mesh);
        expect_equal_answers(accel.closest_point(pts, brute), expected, m.name + " / brute force on the device");
    }
}

TEST_P(ClosestPointOn, RealMeshesAndARadius) {
    for (const char* name : {"bunny", "sponza"}) {
        const WorkloadScene* ws = find_workload_scene(name);
        BVHF_SHARED_OR_SKIP(path, ws->mesh);
        const Scene s = load_workload_scene(*ws, bvhf_test::shared_dir());
        const std::vector<Vec3> pts = query_points(s.mesh, 1200, 5);  // the CPU brute force is the cost
        Accel oracle(Device::cpu());
        oracle.build(s.mesh);
        Accel accel(GetParam());
        accel.build(s.mesh);
        for (float radius : {std::numeric_limits<float>::infinity(), 0.01f, 0.0f}) {
            PointQueryOptions brute, tree;
            brute.brute_force = true;
            brute.max_distance = tree.max_distance = radius;
            const std::vector<PointHit> expected = oracle.closest_point(pts, brute);
            const std::vector<PointHit> got = accel.closest_point(pts, tree);
            expect_equal_answers(got, expected, std::string(name) + " / radius " + std::to_string(radius));
            for (const PointHit& h : got) {
                if (h.prim != kNoHit) ASSERT_LE(h.distance, radius) << name;
                else ASSERT_TRUE(std::isinf(h.distance) && std::isnan(h.point.x)) << name;
            }
        }
    }
}

TEST_P(ClosestPointOn, Float64AndStridedArraysAndBadArguments) {
    const Mesh mesh = bvhf_test::random_soup(2000, 7, 0.05f);
    const std::vector<Vec3> pts = query_points(mesh, 500, 3);
    Accel accel(GetParam());
    accel.build(mesh);
    const std::vector<PointHit> expected = accel.closest_point(pts);
    // float64 points (N, 3), outputs in float64 and int64, every other row of a wider array.
    const size_t n = pts.size();
    std::vector<double> points64(n * 3), distance(2 * n), point(n * 3);
    std::vector<int64_t> prim(n);
    for (size_t k = 0; k < n; ++k) {
        points64[3 * k] = pts[k].x, points64[3 * k + 1] = pts[k].y, points64[3 * k + 2] = pts[k].z;
    }
    PointOutputs out;
    out.distance = MutableArrayView(distance.data(), ScalarType::float64, n, 1, 2 * int64_t(sizeof(double)), int64_t(sizeof(double)));
    out.prim = host_view(prim.data(), n);
    out.point = host_view(point.data(), n, 3);
    accel.closest_point(ArrayView(host_view(points64.data(), n, 3)), out);
    for (size_t k = 0; k < n; ++k) {
        const bool found = expected[k].prim != kNoHit;
        ASSERT_EQ(prim[k], found ? int64_t(expected[k].prim) : -1) << k;
        ASSERT_EQ(float(distance[2 * k]), expected[k].distance) << k;
        if (found) {
            ASSERT_EQ(float(point[3 * k + 1]), expected[k].point.y) << k;
        }
    }
    PointQueryOptions negative;
    negative.max_distance = -1.0f;
    EXPECT_THROW(accel.closest_point(pts, negative), Error);
    negative.max_distance = std::numeric_limits<float>::quiet_NaN();
    EXPECT_THROW(accel.closest_point(pts, negative), Error);
    PointOutputs wrong;
    std::vector<float> short_distance(n - 1);
    wrong.distance = host_view(short_distance.data(), n - 1);
    EXPECT_THROW(accel.closest_point(ArrayView(host_view(&pts[0].x, n, 3)), wrong), Error);
    Accel empty(GetParam());
    EXPECT_THROW(empty.closest_point(pts), Error);
    EXPECT_TRUE(accel.closest_point(std::vector<Vec3>{}).empty());
}

/// Signed distances by ray parity on closed meshes (a cube, an icosphere, a torus, a perturbed
/// sphere): inside exactly where the shape's own analytic test says so (points within a margin
/// of the surface skipped), the magnitude the unsigned distance, the tree equal to brute force on
/// the device and to the CPU's.
TEST_P(ClosestPointOn, SignedDistanceByBothRulesOnClosedMeshes) {
    struct Shape {
        bvhf_test::TestMesh mesh;
        std::function<int(Vec3)> inside;  // 1 inside, 0 outside, -1 too near the surface to say
    };
    std::vector<Shape> shapes;
    shapes.push_back({bvhf_test::cube(), [](Vec3 p) {
                          const float m = std::max({std::fabs(p.x), std::fabs(p.y), std::fabs(p.z)});
                          return m < 0.999f ? 1 : (m > 1.001f ? 0 : -1);
                      }});
    const bvhf_test::TestMesh ico = bvhf_test::icosphere(3);
    const double inner = ico.inner_radius;
    shapes.push_back({ico, [inner](Vec3 p) {
                          const double r = std::sqrt(double(p.x) * p.x + double(p.y) * p.y + double(p.z) * p.z);
                          return r < inner - 1e-3 ? 1 : (r > 1.001 ? 0 : -1);
                      }});
    const bvhf_test::TestMesh tor = bvhf_test::torus(48, 24, 0.7, 0.25);
    shapes.push_back({tor, [](Vec3 p) {
                          const double ring = std::sqrt(double(p.x) * p.x + double(p.y) * p.y) - 0.7;
                          const double d = std::sqrt(ring * ring + double(p.z) * p.z);
                          return d < 0.25 * 0.97 ? 1 : (d > 0.25 * 1.01 ? 0 : -1);
                      }});
    std::mt19937 rng(12);
    std::uniform_real_distribution<float> u(-1.4f, 1.4f);
    std::vector<Vec3> pts(4000);
    for (Vec3& p : pts) p = Vec3{u(rng), u(rng), u(rng)};
    for (const Shape& shape : shapes)
    for (const DistanceSign rule : {DistanceSign::ray_parity, DistanceSign::pseudo_normal}) {
        SCOPED_TRACE(rule == DistanceSign::ray_parity ? "ray parity" : "pseudo-normal");
        Accel accel(GetParam());
        accel.build(shape.mesh.mesh);
        PointQueryOptions sign;
        sign.sign = rule;
        const std::vector<PointHit> got = accel.closest_point(pts, sign);
        const std::vector<PointHit> unsigned_ = accel.closest_point(pts);
        PointQueryOptions brute = sign;
        brute.brute_force = true;
        Accel oracle(Device::cpu());
        oracle.build(shape.mesh.mesh);
        expect_equal_answers(got, oracle.closest_point(pts, brute), shape.mesh.name + ": signed, against brute force");
        expect_equal_answers(accel.closest_point(pts, brute), oracle.closest_point(pts, brute), shape.mesh.name + ": brute force, device against CPU");
        size_t wrong = 0, judged = 0, inside = 0;
        for (size_t k = 0; k < pts.size(); ++k) {
            ASSERT_EQ(std::fabs(got[k].distance), unsigned_[k].distance) << shape.mesh.name;
            ASSERT_EQ(got[k].distance < 0, got[k].inside == 1) << shape.mesh.name;
            const int expect = shape.inside(pts[k]);
            if (expect < 0) continue;
            ++judged;
            inside += expect;
            wrong += (got[k].inside == 1) != (expect == 1);
        }
        EXPECT_EQ(wrong, 0u) << shape.mesh.name << ": of " << judged << " points";
        EXPECT_GT(inside, judged / 50) << shape.mesh.name << ": some points must be inside";
    }
    // The inside output needs a sign.
    Accel accel(GetParam());
    accel.build(bvhf_test::cube().mesh);
    std::vector<uint8_t> flags(pts.size());
    PointOutputs out;
    out.inside = host_view(flags.data(), flags.size());
    EXPECT_THROW(accel.closest_point(ArrayView(host_view(&pts[0].x, pts.size(), 3)), out), Error);
}

/// The cube as a triangle soup: every triangle its own three vertices (as a mesh split at its
/// normals' seams comes from glTF), so only welding by position joins its edges and corners.
bvhf_test::TestMesh cube_soup() {
    bvhf_test::TestMesh t = bvhf_test::cube();
    Mesh soup;
    for (const TriangleIndices& tri : t.mesh.triangles) {
        const auto base = static_cast<uint32_t>(soup.vertices.size());
        for (uint32_t v : {tri.v0, tri.v1, tri.v2}) soup.vertices.push_back(t.mesh.vertices[v]);
        soup.triangles.push_back({base, base + 1, base + 2});
    }
    t.mesh = soup;
    t.name = "cube soup";
    return t;
}

/// An L-shaped prism: the L of [0,2]x[0,1] and [0,1]x[0,2] extruded over z in [0, 1], faces
/// outward. Its edge along (1, 1, z) is concave (270 degrees inside).
Mesh l_prism() {
    const float xy[6][2] = {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}};  // counter-clockwise
    Mesh m;
    for (int z = 0; z < 2; ++z)
        for (const auto& p : xy) m.vertices.push_back(Vec3{p[0], p[1], float(z)});
    const uint32_t cap[4][3] = {{0, 1, 2}, {0, 2, 3}, {0, 3, 5}, {3, 4, 5}};
    for (const auto& t : cap) {
        m.triangles.push_back({t[0] + 6, t[1] + 6, t[2] + 6});  // top, +z
        m.triangles.push_back({t[0], t[2], t[1]});              // bottom, -z
    }
    for (uint32_t i = 0; i < 6; ++i) {
        const uint32_t j = (i + 1) % 6;
        m.triangles.push_back({i, j, j + 6});
        m.triangles.push_back({i, j + 6, i + 6});
    }
    m.name = "L prism";
    return m;
}

/// 1 inside, 0 outside, -1 within `margin` of the boundary (not judged).
int judged(double signed_gap, double margin) { return signed_gap < -margin ? 1 : (signed_gap > margin ? 0 : -1); }

TEST_P(ClosestPointOn, SignsAreExactNextToVerticesEdgesAndConcaveParts) {
    // Points within 0.05 of every mesh's vertices and edges, in every direction: there the closest
    // feature is a vertex or an edge, where one face's normal gives wrong signs at sharp convex
    // edges (the tetrahedron's 70.5 degrees) and concave ones (the L prism's inner edge). Judged
    // against the analytic shapes, and for the torus points 0.04..0.1 tube radii off its
    // analytic surface along the normal (the tessellation is within 0.02 tube radii of it).
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> unit(-1.0, 1.0), along(0.0, 1.0), offset(0.04, 0.1), angle(0.0, 2 * M_PI);
    const auto near_features = [&](const Mesh& mesh, size_t n) {
        std::vector<Vec3> pts;
        std::uniform_int_distribution<size_t> tri(0, mesh.triangles.size() - 1);
        while (pts.size() < n) {
            double d[3] = {unit(rng), unit(rng), unit(rng)};
            const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
            if (len > 1 || len < 0.1) continue;
            const TriangleIndices t = mesh.triangles[tri(rng)];
            const Vec3 a = mesh.vertices[t.v0], b = mesh.vertices[t.v1];
            const double w = pts.size() % 2 ? along(rng) : 0.0;  // a vertex or a point on an edge
            const double r = 0.05 * along(rng) / len;
            pts.push_back(Vec3{float(a.x + w * (b.x - a.x) + r * d[0]), float(a.y + w * (b.y - a.y) + r * d[1]),
                               float(a.z + w * (b.z - a.z) + r * d[2])});
        }
        return pts;
    };
    const double R = 0.7, r = 0.25;
    std::vector<Vec3> near_torus;
    std::vector<int> torus_inside;
    for (int k = 0; k < 3000; ++k) {
        const double a = angle(rng), b = angle(rng), sgn = k % 2 ? 1.0 : -1.0, rho = r * (1 + sgn * offset(rng));
        near_torus.push_back(Vec3{float((R + rho * std::cos(b)) * std::cos(a)), float((R + rho * std::cos(b)) * std::sin(a)),
                                  float(rho * std::sin(b))});
        torus_inside.push_back(sgn < 0);
    }
    struct Case {
        std::string name;
        Mesh mesh;
        std::vector<Vec3> points;
        std::function<int(size_t, Vec3)> inside;
    };
    const auto cube_inside = [](size_t, Vec3 p) { return judged(std::max({std::fabs(p.x), std::fabs(p.y), std::fabs(p.z)}) - 1.0, 1e-4); };
    const auto tetra_inside = [](size_t, Vec3 p) {
        const double x = p.x, y = p.y, z = p.z;
        return judged(-1.0 - std::min({x + y + z, x - y - z, -x + y - z, -x - y + z}), 1e-4);
    };
    const auto l_inside = [](size_t, Vec3 p) {
        // The distance outside (positive) or inside (negative) of the union of two boxes, by axes.
        const auto box_gap = [&](double x0, double x1, double y0, double y1) {
            return std::max({x0 - p.x, p.x - x1, y0 - p.y, p.y - y1, 0.0 - p.z, p.z - 1.0});
        };
        return judged(std::min(box_gap(0, 2, 0, 1), box_gap(0, 1, 0, 2)), 1e-4);
    };
    const Mesh cube = bvhf_test::cube().mesh, soup = cube_soup().mesh, tetra = bvhf_test::tetrahedron().mesh, l = l_prism();
    const std::vector<Case> cases = {
        {"cube", cube, near_features(cube, 3000), cube_inside},
        {"cube soup", soup, near_features(soup, 3000), cube_inside},
        {"tetrahedron", tetra, near_features(tetra, 3000), tetra_inside},
        {"L prism", l, near_features(l, 3000), l_inside},
        {"torus", bvhf_test::torus(48, 24, R, r).mesh, near_torus, [&](size_t k, Vec3) { return torus_inside[k]; }}};
    for (const Case& c : cases) {
        Accel accel(GetParam());
        accel.build(c.mesh);
        for (const DistanceSign rule : {DistanceSign::pseudo_normal, DistanceSign::ray_parity}) {
            PointQueryOptions options;
            options.sign = rule;
            const std::vector<PointHit> got = accel.closest_point(c.points, options);
            size_t wrong = 0, inside = 0, count = 0;
            for (size_t k = 0; k < got.size(); ++k) {
                const int expect = c.inside(k, c.points[k]);
                if (expect < 0) continue;
                ++count;
                inside += expect;
                wrong += (got[k].inside == 1) != (expect == 1);
            }
            EXPECT_EQ(wrong, 0u) << c.name << (rule == DistanceSign::ray_parity ? ", ray parity" : ", pseudo-normal")
                                 << ": of " << count << " points";
            EXPECT_GT(inside, count / 10) << c.name;
        }
    }
    // Beyond max_distance a point has no closest feature: the parity vote signs it (-inf inside).
    {
        Accel accel(GetParam());
        accel.build(cube);
        PointQueryOptions options;
        options.sign = DistanceSign::pseudo_normal;
        options.max_distance = 0.1f;
        const PointHit centre = accel.closest_point(std::vector<Vec3>{{0, 0, 0}}, options)[0];
        EXPECT_EQ(centre.inside, 1);
        EXPECT_EQ(centre.distance, -INFINITY);
        EXPECT_EQ(centre.prim, kNoHit);
    }
    // Pseudo-normals follow the geometry: after a refit that moves the cube by 5 in x, the
    // signs move with it.
    Accel accel(GetParam());
    Mesh moved = cube;
    accel.build(moved);
    PointQueryOptions options;
    options.sign = DistanceSign::pseudo_normal;
    EXPECT_EQ(accel.closest_point(std::vector<Vec3>{{0, 0, 0}}, options)[0].inside, 1);
    for (Vec3& v : moved.vertices) v.x += 5;
    accel.refit(field_view(&moved.vertices[0].x, moved.vertices.size(), 3, sizeof(Vec3)));
    EXPECT_EQ(accel.closest_point(std::vector<Vec3>{{0, 0, 0}}, options)[0].inside, 0);
    EXPECT_EQ(accel.closest_point(std::vector<Vec3>{{5, 0, 0}}, options)[0].inside, 1);
}
