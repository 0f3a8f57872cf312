// The numeric range the float32 pipeline supports (bvhforge::kMaxCoordinate) and the cameras it
// accepts, on every device present: inside the range frames are right at any scale; beyond it
// builds and cameras fail with an error that says so, never with a silently empty frame.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <string>

#include "bvhforge/accel.h"
#include "bvhforge/camera.h"
#include "bvhforge/error.h"
#include "bvhforge/render.h"
#include "bvhforge/tools/camera_io.h"
#include "support/test_support.h"

using namespace bvhforge;
using bvhf_test::device_name;
using bvhf_test::devices_under_test;

namespace {

/// A closed tetrahedron around the origin, scaled by `scale`.
Mesh tetrahedron(float scale) {
    Mesh m;
    m.name = "tetrahedron";
    const float s = scale;
    m.vertices = {{s, s, s}, {s, -s, -s}, {-s, s, -s}, {-s, -s, s}};
    m.triangles = {{0, 1, 2}, {0, 3, 1}, {0, 2, 3}, {1, 3, 2}};
    return m;
}

/// A closed octahedron around the origin, scaled by `scale`. Its dihedral angles are obtuse, so the
/// course's AO origin (pushed off the hit face along its normal) stays inside even at an edge.
Mesh octahedron(float scale) {
    Mesh m;
    m.name = "octahedron";
    const float s = scale;
    m.vertices = {{s, 0, 0}, {-s, 0, 0}, {0, s, 0}, {0, -s, 0}, {0, 0, s}, {0, 0, -s}};
    m.triangles = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
    return m;
}

/// A camera at the origin looking down -Z with an identity rotation.
Camera camera_at_origin(uint32_t width, uint32_t height) {
    Camera cam;
    cam.width = width;
    cam.height = height;
    cam.fx = cam.fy = 0.5f * width;
    cam.cx = 0.5f * width;
    cam.cy = 0.5f * height;
    cam.centre = Vec3{0, 0, 0};
    for (int k = 0; k < 3; ++k) cam.rot[4 * k] = 1.0f;
    return cam;
}

void expect_error_saying(const std::function<void()>& f, const std::string& says) {
    try {
        f();
        ADD_FAILURE() << "no error; expected one saying '" << says << "'";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
    }
}

class LimitsOn : public testing::TestWithParam<Device> {};
INSTANTIATE_TEST_SUITE_P(Devices, LimitsOn, testing::ValuesIn(devices_under_test()), device_name);

}  // namespace

// Inside a closed mesh every primary ray hits and the AO rays are occluded: AO is 0 at every
// scale inside the range but for the pixel or two whose primary ray meets a vertex (where the AO
// origin leaves the solid). The tester saw AO = 1 everywhere at 3e9: the face normal's squared
// length overflowed float, so the AO rays had no direction. (Below scale 1 the course's fixed
// minimum offset of 1e-3 pushes the AO origin out of a small solid.)
TEST_P(LimitsOn, InsideAClosedMeshEveryPixelHitsAndIsOccludedAtEveryScale) {
    for (float scale : {1.0f, 1e3f, 1e6f, 3e9f, 1e11f, 5e11f}) {
        Accel accel(GetParam());
        accel.build(octahedron(scale));
        const Frame f = accel.render(camera_at_origin(48, 32));
        size_t missed = 0, lit = 0;
        for (size_t p = 0; p < f.face_ids.size(); ++p) {
            missed += f.face_ids[p] < 0;
            lit += f.ao[p] != 0.0f;
        }
        EXPECT_EQ(missed, 0u) << "scale " << scale;
        EXPECT_LE(lit, 2u) << "scale " << scale;
    }
}

// Beyond the range, ray queries say so and name the vertex (the tester saw every ray miss at
// 3e15); builds and overlap queries, which do not overflow, still work there.
TEST_P(LimitsOn, RayQueriesBeyondTheRangeAreAnErrorNamingTheVertex) {
    Accel accel(GetParam());
    const Mesh big = tetrahedron(3e15f);
    for (int way = 0; way < 2; ++way) {
        if (way == 0) accel.build(big);
        else accel.build({host_view(&big.vertices[0].x, big.vertices.size(), 3), host_view(&big.triangles[0].v0, big.triangles.size(), 3)});
        expect_error_saying([&] { accel.render(camera_at_origin(8, 8)); }, "render: vertices: row 0");
        expect_error_saying([&] { accel.render(camera_at_origin(8, 8)); }, "beyond the supported coordinate range");
        const std::vector<Ray> rays{Ray{{0, 0, 0}, 0.0f, {0, 0, -1}, 1e30f}};
        std::vector<float> t(1);
        HitOutputs out;
        out.t = host_view(t.data(), 1);
        expect_error_saying([&] { accel.closest_hit(ray_batch(rays), out); }, "closest_hit: vertices: row 0");
        EXPECT_EQ(accel.self_overlaps().total, 6u);  // every pair of the 4 faces shares an edge
    }
    // A copy on another device keeps the note; a refit into the range clears it.
    Accel copy = accel.to(Device::cpu());
    expect_error_saying([&] { copy.render(camera_at_origin(8, 8)); }, "beyond the supported coordinate range");
    const Mesh small = tetrahedron(1.0f);
    accel.refit(host_view(&small.vertices[0].x, small.vertices.size(), 3));
    EXPECT_EQ(accel.render(camera_at_origin(8, 8)).face_ids[0] >= 0, true);
    // At the bound itself everything works.
    accel.build(tetrahedron(kMaxCoordinate));
    EXPECT_NO_THROW(accel.render(camera_at_origin(8, 8)));
}

TEST(Limits, CamerasBeyondTheRangeSaySoInsteadOfAFalseCoincidence) {
    LookAt far;
    far.eye = Vec3{0, 0, 1e20f};
    far.target = Vec3{0, 0, 0};
    expect_error_saying([&] { camera_from_look_at(far, 64, 48); }, "beyond the supported coordinate range");
    // A far target and a near eye: the direction is found (no overflow of its squared length).
    LookAt distant;
    distant.eye = Vec3{0, 0, 0};
    distant.target = Vec3{0, 0, -1e12f};
    const Camera cam = camera_from_look_at(distant, 64, 48);
    EXPECT_FLOAT_EQ(cam.rot[8], 1.0f);  // the camera's +Z is world +Z: it looks down -Z
    const Aabb huge{{-1e38f, -1e38f, -1e38f}, {1e38f, 1e38f, 1e38f}};
    expect_error_saying([&] { camera_framing(huge, 64, 48); }, "beyond the supported coordinate range");
}

TEST(Limits, CamerasThatAreNotARotationAreRejected) {
    const Camera good = camera_at_origin(16, 16);
    EXPECT_NO_THROW(check_camera(good));
    auto with = [&](auto change) {
        Camera c = good;
        change(c);
        return c;
    };
    // Three identical rows (the tester's empty frame with exit 0).
    expect_error_saying([&] { check_camera(with([](Camera& c) { for (int k = 0; k < 9; ++k) c.rot[k] = k % 3 == 0; })); },
                        "not orthogonal");
    // Unit rows 45 degrees apart: a skewed frame.
    expect_error_saying([&] {
        check_camera(with([](Camera& c) {
            c.rot[3] = std::sqrt(0.5f);
            c.rot[4] = std::sqrt(0.5f);
        }));
    }, "not orthogonal");
    expect_error_saying([&] { check_camera(with([](Camera& c) { c.rot[8] = -1.0f; })); }, "reflection");
    expect_error_saying([&] { check_camera(with([](Camera& c) { c.rot[0] = 2.0f; })); }, "row 0 has length");
    expect_error_saying([&] { check_camera(with([](Camera& c) { c.rot[1] = NAN; })); }, "non-finite");
    expect_error_saying([&] { check_camera(with([](Camera& c) { c.fx = INFINITY; })); }, "focal lengths");
    expect_error_saying([&] { check_camera(with([](Camera& c) { c.fy = 0; })); }, "focal lengths");
    expect_error_saying([&] { check_camera(with([](Camera& c) { c.cx = NAN; })); }, "principal point");
    expect_error_saying([&] { check_camera(with([](Camera& c) { c.centre.y = 3e15f; })); },
                        "beyond the supported coordinate range");
}

TEST(Limits, CameraFilesWithValuesBeyondFloatOrNoRotationAreRejected) {
    const auto file = [](const std::string& focal, const std::string& translation, const std::string& rotation) {
        return "<!DOCTYPE ViewState>\n<project>\n <VCGCamera FocalMm=\"" + focal +
               "\" PixelSizeMm=\"0.0369161 0.0369161\" CenterPx=\"32 24\" ViewportPx=\"64 48\" TranslationVector=\"" +
               translation + " 1\" RotationMatrix=\"" + rotation + "\"/>\n</project>\n";
    };
    const std::string identity = "1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1";
    EXPECT_NO_THROW(parse_meshlab_camera(file("30", "0 0 -5", identity), "cam.xml"));
    expect_error_saying([&] { parse_meshlab_camera(file("1e300", "0 0 -5", identity), "cam.xml"); }, "beyond float32's range");
    expect_error_saying([&] { parse_meshlab_camera(file("30", "0 1e300 -5", identity), "cam.xml"); },
                        "TranslationVector");
    expect_error_saying([&] { parse_meshlab_camera(file("30", "0 3e15 -5", identity), "cam.xml"); },
                        "beyond the supported coordinate range");
    expect_error_saying(
        [&] { parse_meshlab_camera(file("30", "0 0 -5", "1 0 0 0 1 0 0 0 1 0 0 0 0 0 0 1"), "cam.xml"); }, "cam.xml");
    expect_error_saying(
        [&] { parse_meshlab_camera(file("30", "0 0 -5", "1 0 0 0 1 0 0 0 1 0 0 0 0 0 0 1"), "cam.xml"); },
        "not orthogonal");
}
