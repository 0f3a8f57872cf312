// Cameras: the course's three MeshLab files parse to the values the spec implies, round trips,
// look-at and framing cameras, and bad files are rejected with the attribute named.
#include <gtest/gtest.h>

#include <cmath>

#include "bvhforge/camera.h"
#include "bvhforge/error.h"
#include "bvhforge/render.h"
#include "core/camera_ray.h"
#include "core/math/vec.h"
#include "support/test_support.h"

using namespace bvhforge;

namespace {

struct Expected {
    const char* file;
    uint32_t w, h;
    double focal_mm, pixel_mm, cx, cy;
    double t[3];
    double rot_row2[3];  // third row of RotationMatrix: the camera's +Z axis in world space
};

const Expected kCourseCameras[] = {
    {"data/course/gnome/camera.txt", 2177, 1901, 60.775463, 0.0369161, 1088, 950,
     {-3.53951, -4.84581, -2.21064}, {0.768446, 0.403343, 0.496796}},
    {"data/course/powerplant/camera.txt", 3228, 1901, 60.775463, 0.0369161, 1614, 950,
     {6076.6, -72838.9, -188484}, {0.408229, 0.358367, 0.839596}},
    {"data/course/san-miguel/camera.txt", 3840, 2108, 67.393311, 0.0369161, 1920, 1054,
     {-8.05638, -2.42551, -3.10218}, {-0.984188, 0.083997, 0.155942}},
};

}  // namespace

TEST(Camera, CourseCamerasParseToTheSpecValues) {
    for (const Expected& e : kCourseCameras) {
        BVHF_SHARED_OR_SKIP(path, e.file);
        const Camera cam = load_meshlab_camera(path);
        EXPECT_EQ(cam.width, e.w) << e.file;
        EXPECT_EQ(cam.height, e.h) << e.file;
        EXPECT_FLOAT_EQ(cam.fx, float(e.focal_mm / e.pixel_mm)) << e.file;
        EXPECT_FLOAT_EQ(cam.fy, float(e.focal_mm / e.pixel_mm)) << e.file;
        EXPECT_EQ(cam.cx, float(e.cx));
        EXPECT_EQ(cam.cy, float(e.cy));
        // Camera centre C = -TranslationVector.
        EXPECT_FLOAT_EQ(cam.centre.x, float(-e.t[0]));
        EXPECT_FLOAT_EQ(cam.centre.y, float(-e.t[1]));
        EXPECT_FLOAT_EQ(cam.centre.z, float(-e.t[2]));
        // The pixel at the principal point: its direction, computed here in double from the
        // spec's formula, and within a pixel of the camera's -Z axis (minus the third row).
        const uint32_t i = uint32_t(e.cx), j = uint32_t(e.cy);
        const double f = e.focal_mm / e.pixel_mm;
        const double x = (i + 0.5 - e.cx) / f, y = -(j + 0.5 - e.cy) / f;
        double d[3];
        for (int r = 0; r < 3; ++r) d[r] = cam.rot[r] * x + cam.rot[3 + r] * y - cam.rot[6 + r];
        const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        const Vec3 got = core::primary_ray_direction(cam, i, j);
        EXPECT_NEAR(got.x, d[0] / len, 1e-6) << e.file;
        EXPECT_NEAR(got.y, d[1] / len, 1e-6) << e.file;
        EXPECT_NEAR(got.z, d[2] / len, 1e-6) << e.file;
        const double dot = -(got.x * e.rot_row2[0] + got.y * e.rot_row2[1] + got.z * e.rot_row2[2]);
        EXPECT_GT(dot, std::cos(1.5 / f)) << e.file;
    }
}

TEST(Camera, PrimaryRaysFollowTheSpecConvention) {
    // Pixel (0, 0) is the top-left: its ray goes up (+y camera) and left (-x camera).
    LookAt look;
    look.eye = {0, 0, 0};
    look.target = {0, 0, -1};
    const Camera cam = camera_from_look_at(look, 64, 48);
    const Vec3 top_left = core::primary_ray_direction(cam, 0, 0);
    EXPECT_LT(top_left.x, 0);
    EXPECT_GT(top_left.y, 0);
    EXPECT_LT(top_left.z, 0);
    const std::vector<Ray> rays = primary_rays(cam);
    ASSERT_EQ(rays.size(), 64u * 48u);
    EXPECT_EQ(rays[0].dir.x, top_left.x);
    const Vec3 bottom_right = rays[47 * 64 + 63].dir;
    EXPECT_GT(bottom_right.x, 0);
    EXPECT_LT(bottom_right.y, 0);
}

TEST(Camera, SaveAndLoadRoundTrip) {
    BVHF_SHARED_OR_SKIP(path, "bench/cameras/sanfrancisco.xml");
    const Camera a = load_meshlab_camera(path);
    const std::string copy = bvhf_test::scratch_dir("camera") + "/copy.xml";
    save_meshlab_camera(a, copy);
    const Camera b = load_meshlab_camera(copy);
    EXPECT_EQ(a.width, b.width);
    EXPECT_EQ(a.height, b.height);
    EXPECT_EQ(a.fx, b.fx);
    EXPECT_EQ(a.fy, b.fy);
    EXPECT_EQ(a.cx, b.cx);
    EXPECT_EQ(a.cy, b.cy);
    EXPECT_EQ(a.centre.x, b.centre.x);
    EXPECT_EQ(a.centre.y, b.centre.y);
    EXPECT_EQ(a.centre.z, b.centre.z);
    for (int k = 0; k < 9; ++k) EXPECT_EQ(a.rot[k], b.rot[k]);
}

TEST(Camera, FramingSeesTheWholeBox) {
    const Aabb box{{-3, 0, -1}, {5, 2, 4}};
    const Camera cam = camera_framing(box, 320, 200);
    for (int c = 0; c < 8; ++c) {  // all eight corners project inside the image
        const Vec3 p{c & 1 ? box.hi.x : box.lo.x, c & 2 ? box.hi.y : box.lo.y, c & 4 ? box.hi.z : box.lo.z};
        const Vec3 rel = p - cam.centre;
        const double xc = cam.rot[0] * rel.x + cam.rot[1] * rel.y + cam.rot[2] * rel.z;
        const double yc = cam.rot[3] * rel.x + cam.rot[4] * rel.y + cam.rot[5] * rel.z;
        const double zc = cam.rot[6] * rel.x + cam.rot[7] * rel.y + cam.rot[8] * rel.z;
        ASSERT_LT(zc, 0) << "corner behind the camera";
        const double u = cam.cx + cam.fx * xc / -zc, v = cam.cy - cam.fy * yc / -zc;
        EXPECT_GE(u, 0);
        EXPECT_LE(u, 320);
        EXPECT_GE(v, 0);
        EXPECT_LE(v, 200);
    }
}

TEST(Camera, BadFilesNameTheProblem) {
    const std::string dir = bvhf_test::scratch_dir("badcam");
    auto expect_error = [&](const std::string& body, const std::string& needle) {
        const std::string path = dir + "/cam.xml";
        bvhf_test::write_file(path, body);
        try {
            load_meshlab_camera(path);
            ADD_FAILURE() << "no error for: " << needle;
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find("cam.xml"), std::string::npos) << e.what();
        }
    };
    const std::string good =
        R"(<VCGCamera FocalMm="34.5" RotationMatrix="1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1" TranslationVector="0 0 0 1" )"
        R"(PixelSizeMm="0.0369 0.0369" ViewportPx="64 48" CenterPx="32 24"/>)";
    bvhf_test::write_file(dir + "/good.xml", good);
    EXPECT_NO_THROW(load_meshlab_camera(dir + "/good.xml"));
    auto edit = [&](const std::string& from, const std::string& to) {
        std::string s = good;
        return s.replace(s.find(from), from.size(), to);
    };
    expect_error("not a camera", "VCGCamera");
    expect_error(edit("FocalMm", "FocalXX"), "FocalMm");
    expect_error(edit("\"64 48\"", "\"64\""), "ViewportPx");
    expect_error(edit("\"32 24\"", "\"a b\""), "CenterPx");
    expect_error(edit("1 0 0 0 0 1", "2 0 0 0 0 1"), "rotation row 0 has length");
    expect_error(edit("\"64 48\"", "\"0 48\""), "ViewportPx");
    EXPECT_THROW(load_meshlab_camera(dir + "/missing.xml"), Error);
}
