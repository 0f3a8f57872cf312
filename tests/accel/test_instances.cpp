// InstanceAccel on every device present: closest and any hits through instances (rotations,
// non-uniform scales, mirrors, a mesh reused many times) equal the two-level brute force bit for
// bit and a GPU equals the CPU; against the scene flattened into one world-space mesh, the same
// triangles are hit at the same distances up to the rounding of the two frames; new transforms
// rebuild the top level alone; bad arguments are refused naming the instance.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "bvhforge/accel.h"
#include "bvhforge/error.h"
#include "bvhforge/instances.h"
#include "support/closed_meshes.h"
#include "support/synthetic.h"
#include "support/test_support.h"

using namespace bvhforge;
using bvhf_test::device_name;
using bvhf_test::devices_under_test;

namespace {

class InstancesOn : public testing::TestWithParam<Device> {};

/// Random affine transforms (row-major 3x4): rotations, scales 0.3..2 per axis (every fourth
/// mirrored), translations within +-4.
std::vector<double> random_transforms(size_t n, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> unit(-1.0, 1.0), scale(0.3, 2.0);
    std::vector<double> out;
    for (size_t i = 0; i < n; ++i) {
        double q[4] = {unit(rng), unit(rng), unit(rng), unit(rng)};
        const double len = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        for (double& c : q) c /= len;
        const double x = q[0], y = q[1], z = q[2], w = q[3];
        const double r[9] = {1 - 2 * (y * y + z * z), 2 * (x * y - z * w),     2 * (x * z + y * w),
                             2 * (x * y + z * w),     1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
                             2 * (x * z - y * w),     2 * (y * z + x * w),     1 - 2 * (x * x + y * y)};
        const double s[3] = {scale(rng) * (i % 4 == 3 ? -1 : 1), scale(rng), scale(rng)};
        for (int row = 0; row < 3; ++row) {
            for (int col = 0; col < 3; ++col) out.push_back(r[row * 3 + col] * s[col]);
            out.push_back(4 * unit(rng));
        }
    }
    return out;
}

/// Rays from a shell of radius 9 towards random points within 5 of the centre.
void random_rays(size_t n, uint32_t seed, std::vector<Vec3>& o, std::vector<Vec3>& d) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
    for (size_t k = 0; k < n; ++k) {
        Vec3 p{unit(rng), unit(rng), unit(rng)};
        const float len = std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z) + 1e-3f;
        const Vec3 origin{9 * p.x / len, 9 * p.y / len, 9 * p.z / len};
        const Vec3 target{5 * unit(rng), 5 * unit(rng), 5 * unit(rng)};
        o.push_back(origin);
        d.push_back(Vec3{target.x - origin.x, target.y - origin.y, target.z - origin.z});
    }
}

struct Answers {
    std::vector<float> t, u, v;
    std::vector<int32_t> prim, instance;
    std::vector<uint8_t> occluded;
};

Answers trace(InstanceAccel& scene, const std::vector<Vec3>& o, const std::vector<Vec3>& d, bool brute_force) {
    const size_t n = o.size();
    Answers a;
    a.t.resize(n), a.u.resize(n), a.v.resize(n), a.prim.resize(n), a.instance.resize(n), a.occluded.resize(n);
    RayBatch rays;
    rays.origins = host_view(&o[0].x, n, 3);
    rays.directions = host_view(&d[0].x, n, 3);
    HitOutputs out;
    out.t = host_view(a.t.data(), n), out.u = host_view(a.u.data(), n), out.v = host_view(a.v.data(), n);
    out.prim = host_view(a.prim.data(), n);
    QueryOptions options;
    options.brute_force = brute_force;
    scene.closest_hit(rays, out, host_view(a.instance.data(), n), options);
    scene.any_hit(rays, host_view(a.occluded.data(), n), options);
    return a;
}

size_t differences(const Answers& a, const Answers& b) {
    size_t n = 0;
    for (size_t k = 0; k < a.t.size(); ++k) {
        n += std::memcmp(&a.t[k], &b.t[k], 4) != 0 || a.u[k] != b.u[k] || a.v[k] != b.v[k] || a.prim[k] != b.prim[k] ||
             a.instance[k] != b.instance[k] || a.occluded[k] != b.occluded[k];
    }
    return n;
}

/// The instances as one world-space mesh (vertices moved in double precision); the first
/// triangle of each instance goes to *first_triangle when given.
Mesh flattened(const std::vector<Mesh>& meshes, const std::vector<uint32_t>& mesh_of, const std::vector<double>& transforms,
               std::vector<uint32_t>* first_triangle) {
    Mesh flat;
    for (size_t i = 0; i < mesh_of.size(); ++i) {
        const Mesh& m = meshes[mesh_of[i]];
        const double* t = &transforms[12 * i];
        const auto base = static_cast<uint32_t>(flat.vertices.size());
        if (first_triangle) first_triangle->push_back(static_cast<uint32_t>(flat.triangles.size()));
        for (const Vec3& v : m.vertices)
            flat.vertices.push_back(Vec3{float(t[0] * v.x + t[1] * v.y + t[2] * v.z + t[3]),
                                         float(t[4] * v.x + t[5] * v.y + t[6] * v.z + t[7]),
                                         float(t[8] * v.x + t[9] * v.y + t[10] * v.z + t[11])});
        for (const TriangleIndices& tri : m.triangles) flat.triangles.push_back({base + tri.v0, base + tri.v1, base + tri.v2});
    }
    return flat;
}

/// An Accel per mesh on `device`, and the pointers InstanceAccel::build takes.
struct BuiltMeshes {
    std::vector<Accel> accels;
    std::vector<const Accel*> refs;
    BuiltMeshes(const std::vector<Mesh>& meshes, const Device& device) {
        for (const Mesh& m : meshes) {
            accels.emplace_back(device);
            accels.back().build(m);
        }
        for (const Accel& a : accels) refs.push_back(&a);
    }
};

/// Two meshes: an icosphere and a torus (closed), and a random soup (open, many small triangles).
std::vector<Mesh> test_meshes() {
    return {bvhf_test::icosphere(3).mesh, bvhf_test::torus(32, 16, 0.7, 0.25).mesh, bvhf_test::random_soup(2000, 9, 0.08f)};
}

}  // namespace

INSTANTIATE_TEST_SUITE_P(Devices, InstancesOn, testing::ValuesIn(devices_under_test()), device_name);

TEST_P(InstancesOn, HitsEqualTheTwoLevelBruteForceAndTheFlattenedScene) {
    const std::vector<Mesh> meshes = test_meshes();
    const BuiltMeshes built(meshes, GetParam());
    const std::vector<const Accel*>& refs = built.refs;
    const size_t n = 60;
    std::vector<uint32_t> mesh_of(n);
    for (size_t i = 0; i < n; ++i) mesh_of[i] = i % 7 == 0 ? 2 : static_cast<uint32_t>(i % 2);  // reused meshes
    const std::vector<double> transforms = random_transforms(n, 3);
    InstanceAccel scene(GetParam());
    scene.build(refs, host_view(mesh_of.data(), n), host_view(transforms.data(), n, 12));
    EXPECT_EQ(scene.num_instances(), n);
    EXPECT_EQ(scene.num_meshes(), 3u);

    std::vector<Vec3> o, d;
    random_rays(4000, 11, o, d);
    const Answers got = trace(scene, o, d, false), brute = trace(scene, o, d, true);
    EXPECT_EQ(differences(got, brute), 0u) << "of " << o.size() << " rays, against the two-level brute force";
    size_t hits = 0;
    for (size_t k = 0; k < o.size(); ++k) {
        hits += got.prim[k] >= 0;
        ASSERT_EQ(got.prim[k] >= 0, got.instance[k] >= 0) << k;
        ASSERT_EQ(got.occluded[k], got.prim[k] >= 0 ? 1 : 0) << k;  // unbounded rays: occluded iff hit
    }
    EXPECT_GT(hits, o.size() / 4);

    // The scene flattened: every instance's vertices moved to world space (double precision).
    std::vector<uint32_t> first_triangle;
    Accel world(Device::cpu());
    world.build(flattened(meshes, mesh_of, transforms, &first_triangle));
    std::vector<Ray> rays(o.size());
    for (size_t k = 0; k < o.size(); ++k) rays[k] = Ray{o[k], 0.0f, d[k], INFINITY};
    const std::vector<Hit> expected = world.closest_hit(rays);
    size_t other_triangle = 0, far_t = 0;
    for (size_t k = 0; k < o.size(); ++k) {
        const bool hit = got.prim[k] >= 0;
        const uint32_t flat_prim = hit ? first_triangle[got.instance[k]] + uint32_t(got.prim[k]) : kNoHit;
        if (flat_prim != expected[k].prim) {
            ++other_triangle;  // a ray through an edge or a near tie may pick the neighbour in one frame
            continue;
        }
        if (hit && std::fabs(got.t[k] - expected[k].t) > 1e-4f * expected[k].t) ++far_t;
    }
    EXPECT_LE(other_triangle, o.size() / 200) << "rays hitting another triangle than in the flattened scene";
    EXPECT_EQ(far_t, 0u) << "hits at another distance than in the flattened scene";

    // A GPU gives the CPU's answers.
    if (GetParam().is_cuda()) {
        const BuiltMeshes on_cpu(meshes, Device::cpu());
        InstanceAccel cpu_scene(Device::cpu());
        cpu_scene.build(on_cpu.refs, host_view(mesh_of.data(), n), host_view(transforms.data(), n, 12));
        EXPECT_EQ(differences(got, trace(cpu_scene, o, d, false)), 0u) << "GPU against CPU";
    }
}

TEST_P(InstancesOn, NewTransformsRebuildTheTopLevelAlone) {
    Accel sphere(GetParam());
    sphere.build(bvhf_test::icosphere(2).mesh);
    const size_t n = 200;
    std::vector<uint32_t> mesh_of(n, 0);
    InstanceAccel scene(GetParam());
    scene.build({&sphere}, host_view(mesh_of.data(), n), host_view(random_transforms(n, 1).data(), n, 12));
    const std::vector<double> moved = random_transforms(n, 2);
    scene.set_transforms(host_view(moved.data(), n, 12));
    bool top_level_timed = false;
    for (const Phase& p : scene.phases()) top_level_timed = top_level_timed || p.name.rfind("top level", 0) == 0;
    EXPECT_TRUE(top_level_timed);
    InstanceAccel fresh(GetParam());
    fresh.build({&sphere}, host_view(mesh_of.data(), n), host_view(moved.data(), n, 12));
    std::vector<Vec3> o, d;
    random_rays(3000, 4, o, d);
    EXPECT_EQ(differences(trace(scene, o, d, false), trace(fresh, o, d, false)), 0u);
    EXPECT_EQ(differences(trace(scene, o, d, false), trace(scene, o, d, true)), 0u);
}

TEST_P(InstancesOn, BadArgumentsAreRefusedNamingTheInstance) {
    Accel sphere(GetParam());
    sphere.build(bvhf_test::icosphere(1).mesh);
    Accel unbuilt(GetParam());
    std::vector<uint32_t> mesh_of = {0, 0};
    std::vector<double> transforms = random_transforms(2, 5);
    InstanceAccel scene(GetParam());
    const auto expect_error = [&](const std::function<void()>& f, const std::string& part) {
        try {
            f();
            ADD_FAILURE() << "no error; expected one with '" << part << "'";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
        }
    };
    std::vector<Vec3> o = {{0, 0, 9}}, d = {{0, 0, -1}};
    RayBatch rays;
    rays.origins = host_view(&o[0].x, 1, 3);
    rays.directions = host_view(&d[0].x, 1, 3);
    std::vector<float> t(1);
    HitOutputs out;
    out.t = host_view(t.data(), 1);
    expect_error([&] { scene.closest_hit(rays, out, std::nullopt); }, "call build first");
    expect_error([&] { scene.build({}, host_view(mesh_of.data(), 2), host_view(transforms.data(), 2, 12)); }, "no meshes");
    expect_error([&] { scene.build({&unbuilt}, host_view(mesh_of.data(), 2), host_view(transforms.data(), 2, 12)); },
                 "meshes[0]: not built");
    mesh_of[1] = 3;
    expect_error([&] { scene.build({&sphere}, host_view(mesh_of.data(), 2), host_view(transforms.data(), 2, 12)); },
                 "instance 1 names mesh 3");
    mesh_of[1] = 0;
    for (int k = 0; k < 12; ++k) transforms[12 + k] = k == 3 ? 1.0 : 0.0;  // instance 1: rank 0
    expect_error([&] { scene.build({&sphere}, host_view(mesh_of.data(), 2), host_view(transforms.data(), 2, 12)); },
                 "instance 1's transform is singular");
    transforms = random_transforms(2, 5);
    transforms[12 + 5] = NAN;
    expect_error([&] { scene.build({&sphere}, host_view(mesh_of.data(), 2), host_view(transforms.data(), 2, 12)); },
                 "instance 1's transform is singular or not finite");
    transforms = random_transforms(2, 5);
    scene.build({&sphere}, host_view(mesh_of.data(), 2), host_view(transforms.data(), 2, 12));
    expect_error([&] { scene.set_transforms(host_view(transforms.data(), 1, 12)); }, "1 rows, expected 2");
    // A failed build leaves no instances; a mesh rebuilt since build() is refused, not traced.
    mesh_of[1] = 9;
    expect_error([&] { scene.build({&sphere}, host_view(mesh_of.data(), 2), host_view(transforms.data(), 2, 12)); },
                 "names mesh 9");
    expect_error([&] { scene.closest_hit(rays, out, std::nullopt); }, "call build first");
    expect_error([&] { scene.set_transforms(host_view(transforms.data(), 2, 12)); }, "before build");
    mesh_of[1] = 0;
    scene.build({&sphere}, host_view(mesh_of.data(), 2), host_view(transforms.data(), 2, 12));
    sphere.build(bvhf_test::icosphere(2).mesh);
    expect_error([&] { scene.closest_hit(rays, out, std::nullopt); }, "meshes[0] was rebuilt");
    if (GetParam().is_cuda()) {
        Accel on_cpu(Device::cpu());
        on_cpu.build(bvhf_test::icosphere(1).mesh);
        expect_error([&] { scene.build({&on_cpu}, host_view(mesh_of.data(), 2), host_view(transforms.data(), 2, 12)); },
                     "meshes[0]: on cpu");
    }
}

TEST_P(InstancesOn, ClosestPointsEqualTheBruteForceAndTheFlattenedScene) {
    // Non-uniform scales and mirrors: world distances are not object distances, so the search
    // must measure in world space.
    const std::vector<Mesh> meshes = test_meshes();
    const BuiltMeshes built(meshes, GetParam());
    const size_t n = 40;
    std::vector<uint32_t> mesh_of(n);
    for (size_t i = 0; i < n; ++i) mesh_of[i] = static_cast<uint32_t>(i % 3);
    const std::vector<double> transforms = random_transforms(n, 8);
    InstanceAccel scene(GetParam());
    scene.build(built.refs, host_view(mesh_of.data(), n), host_view(transforms.data(), n, 12));
    std::mt19937 rng(6);
    std::uniform_real_distribution<float> u(-7.0f, 7.0f);
    std::vector<Vec3> pts(1000);
    for (Vec3& p : pts) p = Vec3{u(rng), u(rng), u(rng)};
    const auto query = [&](InstanceAccel& s, bool brute, float max_distance) {
        const size_t k = pts.size();
        Answers a;
        a.t.resize(k), a.u.resize(k), a.v.resize(k), a.prim.resize(k), a.instance.resize(k);
        PointOutputs out;
        out.distance = host_view(a.t.data(), k), out.u = host_view(a.u.data(), k), out.v = host_view(a.v.data(), k);
        out.prim = host_view(a.prim.data(), k);
        PointQueryOptions o;
        o.brute_force = brute;
        o.max_distance = max_distance;
        s.closest_point(host_view(&pts[0].x, k, 3), out, host_view(a.instance.data(), k), o);
        a.occluded.assign(k, 0);
        return a;
    };
    const Answers got = query(scene, false, INFINITY), brute = query(scene, true, INFINITY);
    EXPECT_EQ(differences(got, brute), 0u) << "of " << pts.size() << " points, against the two-level brute force";
    const Answers near = query(scene, false, 0.5f), near_brute = query(scene, true, 0.5f);
    EXPECT_EQ(differences(near, near_brute), 0u) << "within a radius";

    // The flattened scene's brute force: the same distances up to the rounding of the vertices
    // (which may break the many ties at shared vertices differently, so triangles are not compared).
    Mesh flat;
    Accel world(Device::cpu());
    world.build(flattened(meshes, mesh_of, transforms, nullptr));
    PointQueryOptions brute_force;
    brute_force.brute_force = true;
    const std::vector<PointHit> expected = world.closest_point(pts, brute_force);
    size_t far = 0;
    for (size_t k = 0; k < pts.size(); ++k) {
        if (std::fabs(got.t[k] - expected[k].distance) > 1e-5f * (1 + expected[k].distance)) ++far;
    }
    EXPECT_EQ(far, 0u) << "points at another distance than in the flattened scene";

    if (GetParam().is_cuda()) {
        const BuiltMeshes on_cpu(meshes, Device::cpu());
        InstanceAccel cpu_scene(Device::cpu());
        cpu_scene.build(on_cpu.refs, host_view(mesh_of.data(), n), host_view(transforms.data(), n, 12));
        EXPECT_EQ(differences(got, query(cpu_scene, false, INFINITY)), 0u) << "GPU against CPU";
    }
    PointQueryOptions signed_;
    signed_.sign = DistanceSign::ray_parity;
    std::vector<float> dist(pts.size());
    PointOutputs out;
    out.distance = host_view(dist.data(), dist.size());
    EXPECT_THROW(scene.closest_point(host_view(&pts[0].x, pts.size(), 3), out, std::nullopt, signed_), Error);
}

TEST_P(InstancesOn, FarTranslationsKeepTheTreeEqualToTheBruteForce) {
    // A mesh of size 0.02 turned and moved 1e4 away: the object-frame point W p + t loses to
    // cancellation what the box test's relative slack does not cover without the absolute one.
    Mesh small = bvhf_test::icosphere(2).mesh;
    for (Vec3& v : small.vertices) v = Vec3{0.01f * v.x, 0.01f * v.y, 0.01f * v.z};
    Accel mesh(GetParam());
    mesh.build(small);
    const size_t n = 8;
    std::vector<uint32_t> mesh_of(n, 0);
    std::vector<double> transforms;
    for (size_t i = 0; i < n; ++i) {
        const double a = 0.7 + 0.1 * i, c = std::cos(a), s = std::sin(a);
        const double row[12] = {c, -s, 0, 1e4 + 0.05 * i, s, c, 0, -1e4, 0, 0, 1, 3e3};
        transforms.insert(transforms.end(), row, row + 12);
    }
    InstanceAccel scene(GetParam());
    scene.build({&mesh}, host_view(mesh_of.data(), n), host_view(transforms.data(), n, 12));
    std::mt19937 rng(2);
    std::uniform_real_distribution<float> u(-0.05f, 0.45f);
    std::vector<Vec3> pts(4000);
    for (Vec3& p : pts) p = Vec3{1e4f + u(rng), -1e4f + 0.2f * u(rng), 3e3f + 0.2f * u(rng)};
    const auto query = [&](bool brute) {
        std::vector<float> dist(pts.size());
        std::vector<int32_t> prim(pts.size()), inst(pts.size());
        PointOutputs out;
        out.distance = host_view(dist.data(), dist.size());
        out.prim = host_view(prim.data(), prim.size());
        PointQueryOptions o;
        o.brute_force = brute;
        scene.closest_point(host_view(&pts[0].x, pts.size(), 3), out, host_view(inst.data(), inst.size()), o);
        return std::make_tuple(dist, prim, inst);
    };
    const auto tree = query(false), brute = query(true);
    size_t differ = 0;
    for (size_t k = 0; k < pts.size(); ++k)
        differ += std::get<0>(tree)[k] != std::get<0>(brute)[k] || std::get<1>(tree)[k] != std::get<1>(brute)[k] ||
                  std::get<2>(tree)[k] != std::get<2>(brute)[k];
    EXPECT_EQ(differ, 0u) << "of " << pts.size() << " points";
}
