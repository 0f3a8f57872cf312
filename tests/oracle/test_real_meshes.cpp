// Real meshes against the brute-force oracle: at every pixel the BVH frame's closest hit
// (triangle id and t) and AO value equal the brute-force frame's exactly, for every builder and both
// triangle tests, through the BVH2 and the CPU's simd8 layout. gnome uses the course camera at full resolution; the others automatic cameras
// at a reduced resolution (brute force over 0.27M triangles is slow).
#include <gtest/gtest.h>

#include <cstring>
#include <map>

#include "cpu/query_cpu.h"
#include "bvhforge/render.h"
#include "bvhforge/tools/scene.h"
#include "support/synthetic.h"
#include "support/test_support.h"
#include "util/timer.h"

using namespace bvhforge;

namespace {

struct RealScene {
    const char* name;
    const char* mesh;
    const char* camera;  // "" = automatic framing
    Vec3 up;
    uint32_t width, height;
};

const RealScene kScenes[] = {
    {"gnome", "data/course/gnome/gnome.ply", "data/course/gnome/camera.txt", {0, 1, 0}, 0, 0},
    {"bunny", "data/meshes/scanned/stanford-bunny.obj", "", {0, 1, 0}, 160, 120},
    {"sponza", "data/meshes/architectural/dabrovic-sponza.ply", "", {0, 1, 0}, 160, 100},
    {"sanfrancisco", "data/meshes/architectural/sionna-san-francisco.ply", "", {0, 0, 1}, 96, 64},
};

void check_scene(const RealScene& rs) {
    BVHF_SHARED_OR_SKIP(mesh_path, rs.mesh);
    const Mesh mesh = load_mesh(mesh_path);
    Camera camera;
    if (*rs.camera) {
        BVHF_SHARED_OR_SKIP(camera_path, rs.camera);
        camera = load_meshlab_camera(camera_path);
    } else {
        camera = camera_framing(mesh_stats(mesh).bounds, rs.width, rs.height, rs.up,
                                rs.up.z > 0 ? Vec3{0.55f, -1.0f, 0.6f} : Vec3{0.55f, 0.45f, 1.0f});
    }
    const size_t pixels = size_t(camera.width) * camera.height;
    for (TriangleTest test : {TriangleTest::watertight, TriangleTest::moller_trumbore}) {
        Stopwatch watch;
        RenderOptions ro;
        ro.test = test;
        const Frame oracle = render_brute_force_cpu(mesh, camera, ro);
        size_t hit = 0, shaded = 0;
        for (size_t p = 0; p < oracle.face_ids.size(); ++p) {
            hit += oracle.face_ids[p] >= 0;
            shaded += oracle.ao[p] < 1.0f;
        }
        ASSERT_GT(hit, pixels / 20) << rs.name << ": the camera sees too little";
        ASSERT_GT(shaded, 0u) << rs.name << ": no occlusion at all";
        ::testing::Test::RecordProperty(std::string(rs.name) + "_" + triangle_test_name(test) + "_brute_force_ms", int(watch.elapsed_ms()));
        for (const BuildOptions& o : bvhf_test::every_cpu_builder()) {
            const std::string what = std::string(rs.name) + " / " + builder_name(o.builder) +
                                     std::to_string(int(o.morton)) + " / " + triangle_test_name(test);
            Bvh bvh = build_bvh_cpu(mesh, o);
            // The BVH2, then the CPU's SIMD layout made from it (where the build has Highway).
            for (const bool simd8 : {false, true}) {
                if (simd8 && !cpu::simd8_available()) continue;
                if (simd8) bvh.simd8 = cpu::build_simd8(bvh);
                const Frame frame = render_cpu(bvh, camera, ro);
                size_t face_diff = 0, t_diff = 0, ao_diff = 0;
                for (size_t p = 0; p < pixels; ++p) {
                    face_diff += frame.face_ids[p] != oracle.face_ids[p];
                    t_diff += std::memcmp(&frame.t[p], &oracle.t[p], sizeof(float)) != 0;
                    ao_diff += std::memcmp(&frame.ao[p], &oracle.ao[p], sizeof(float)) != 0;
                }
                const std::string layout = simd8 ? " / simd8" : " / bvh2";
                EXPECT_EQ(face_diff, 0u) << what << layout << ": face ids differ";
                EXPECT_EQ(t_diff, 0u) << what << layout << ": hit distances differ";
                EXPECT_EQ(ao_diff, 0u) << what << layout << ": AO values differ";
            }
        }
    }
}

}  // namespace

TEST(RealMeshes, GnomeCourseCameraEqualsBruteForce) { check_scene(kScenes[0]); }
TEST(RealMeshes, BunnyEqualsBruteForce) { check_scene(kScenes[1]); }
TEST(RealMeshes, SponzaEqualsBruteForce) { check_scene(kScenes[2]); }
TEST(RealMeshes, SanFranciscoEqualsBruteForce) { check_scene(kScenes[3]); }
