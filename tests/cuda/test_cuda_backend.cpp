// The CUDA backend against the CPU: the same tree bit for bit, the same frames pixel for pixel,
// the same batch query results. Skips, saying so, where no GPU is present.
#include <gtest/gtest.h>

#include <cstring>
#include <random>

#include "support/gpu_scene.h"
#include "bvhforge/error.h"
#include "cpu/query_cpu.h"
#include "bvhforge/render.h"
#include "bvhforge/tools/scene.h"
#include "core/math/vec.h"
#include "support/synthetic.h"
#include "support/tree_compare.h"
#include "support/test_support.h"

using namespace bvhforge;

namespace {

std::vector<BuildOptions> gpu_builders() {
    BuildOptions lbvh30, lbvh63;
    lbvh30.builder = lbvh63.builder = Builder::lbvh;
    lbvh63.morton = MortonBits::bits63;
    return {lbvh30, lbvh63};
}

void expect_same_tree(const Bvh& gpu, const Bvh& cpu, const std::string& what) {
    ASSERT_EQ(gpu.nodes.size(), cpu.nodes.size()) << what;
    ASSERT_EQ(gpu.prim_ids, cpu.prim_ids) << what;
    for (size_t k = 0; k < cpu.nodes.size(); ++k) {
        ASSERT_EQ(0, std::memcmp(&gpu.nodes[k], &cpu.nodes[k], sizeof(BvhNode))) << what << ": node " << k;
    }
    ASSERT_EQ(0, std::memcmp(gpu.triangles.data(), cpu.triangles.data(), cpu.triangles.size() * sizeof(PackedTriangle)))
        << what;
    ASSERT_EQ(gpu.depth_bound, cpu.depth_bound) << what;
    ASSERT_EQ(gpu.trace.size(), cpu.trace.size()) << what;
    ASSERT_EQ(0, std::memcmp(gpu.trace.data(), cpu.trace.data(), cpu.trace.size() * sizeof(TraceNode))) << what;
}

}  // namespace

TEST(Cuda, TreesEqualTheCpuTreesOnTheAdversarialCorpus) {
    BVHF_REQUIRE_GPU();
    for (const bvhf_test::NamedMesh& m : bvhf_test::adversarial_corpus()) {
        bvhf_test::GpuScene scene(m.mesh);
        for (const BuildOptions& o : gpu_builders()) {
            scene.build(o);
            const std::string what = m.name + " / morton " + std::to_string(int(o.morton));
            expect_same_tree(scene.download_bvh(), build_bvh_cpu(m.mesh, o), what);
        }
    }
}

TEST(Cuda, TreesEqualTheCpuTreesOnRealMeshes) {
    BVHF_REQUIRE_GPU();
    for (const char* name : {"gnome", "bunny", "sponza", "sanfrancisco", "dragon", "dragon9"}) {
        const WorkloadScene* ws = find_workload_scene(name);
        BVHF_SHARED_OR_SKIP(path, ws->mesh);
        const Scene s = load_workload_scene(*ws, bvhf_test::shared_dir());
        bvhf_test::GpuScene scene(s.mesh);
        for (const BuildOptions& o : gpu_builders()) {
            scene.build(o);
            const Bvh gpu = scene.download_bvh();
            const Bvh cpu = build_bvh_cpu(s.mesh, o);
            expect_same_tree(gpu, cpu, std::string(name) + " / morton " + std::to_string(int(o.morton)));
            ASSERT_NO_THROW(validate_bvh(gpu, s.mesh)) << name;
        }
    }
}

TEST(Cuda, RebuildsReuseBuffersAndGiveTheSameTree) {
    BVHF_REQUIRE_GPU();
    const Mesh mesh = bvhf_test::clustered_soup(50000, 3);
    bvhf_test::GpuScene scene(mesh);
    scene.build();
    const Bvh first = scene.download_bvh();
    const size_t bytes = scene.device_bytes();
    for (int k = 0; k < 5; ++k) scene.build();
    EXPECT_EQ(scene.device_bytes(), bytes);
    expect_same_tree(scene.download_bvh(), first, "rebuild");
}

TEST(Cuda, FramesEqualTheCpuFramesOnTheStandardScenes) {
    BVHF_REQUIRE_GPU();
    for (const char* name : {"gnome", "bunny", "sponza", "sanfrancisco", "dragon"}) {
        const WorkloadScene* ws = find_workload_scene(name);
        BVHF_SHARED_OR_SKIP(path, ws->mesh);
        BVHF_SHARED_OR_SKIP(camera_path, ws->camera);
        const Scene s = load_workload_scene(*ws, bvhf_test::shared_dir());
        const Camera camera = load_meshlab_camera(camera_path);
        bvhf_test::GpuScene scene(s.mesh);
        scene.build();
        const Bvh cpu_bvh = build_bvh_cpu(s.mesh);
        for (TriangleTest test : {TriangleTest::watertight, TriangleTest::moller_trumbore}) {
            RenderOptions ro;
            ro.test = test;
            const Frame gpu = scene.render(camera, ro);
            const Frame cpu = render_cpu(cpu_bvh, camera, ro);
            size_t hit = 0;
            for (int32_t id : cpu.face_ids) hit += id >= 0;
            EXPECT_GT(hit, cpu.face_ids.size() / 20) << name;
            EXPECT_EQ(bvhf_test::count_frame_differences(gpu, cpu, true), 0u) << name << " / " << triangle_test_name(test)
                                                             << ": pixels differing from the CPU frame";
        }
    }
}

TEST(Cuda, CpuBuiltSahTreesTraceTheSameOnTheGpu) {
    BVHF_REQUIRE_GPU();
    const WorkloadScene* ws = find_workload_scene("sponza");
    BVHF_SHARED_OR_SKIP(path, ws->mesh);
    BVHF_SHARED_OR_SKIP(camera_path, ws->camera);
    const Scene s = load_workload_scene(*ws, bvhf_test::shared_dir());
    const Camera camera = load_meshlab_camera(camera_path);
    BuildOptions sah;
    sah.builder = Builder::sah;
    const Bvh bvh = build_bvh_cpu(s.mesh, sah);
    bvhf_test::GpuScene scene(s.mesh);
    scene.upload_bvh(bvh);
    EXPECT_EQ(bvhf_test::count_frame_differences(scene.render(camera), render_cpu(bvh, camera), true), 0u);
}

TEST(Cuda, GpuBruteForceEqualsGpuBvhAndCpuBruteForce) {
    BVHF_REQUIRE_GPU();
    BVHF_SHARED_OR_SKIP(path, "data/course/gnome/gnome.ply");
    BVHF_SHARED_OR_SKIP(camera_path, "data/course/gnome/camera.txt");
    const Mesh mesh = load_mesh(path);
    const Camera camera = load_meshlab_camera(camera_path);
    bvhf_test::GpuScene scene(mesh);
    scene.build();
    for (TriangleTest test : {TriangleTest::watertight, TriangleTest::moller_trumbore}) {
        RenderOptions ro;
        ro.test = test;
        const Frame brute = scene.render_brute_force(camera, ro);
        EXPECT_EQ(bvhf_test::count_frame_differences(brute, scene.render(camera, ro), true), 0u) << triangle_test_name(test);
        // And the CPU oracle over the full course frame.
        const Frame cpu_brute = render_brute_force_cpu(mesh, camera, ro);
        EXPECT_EQ(bvhf_test::count_frame_differences(brute, cpu_brute, true), 0u) << triangle_test_name(test);
    }
}

TEST(Cuda, BatchQueriesEqualTheCpu) {
    BVHF_REQUIRE_GPU();
    const Mesh mesh = bvhf_test::random_soup(100000, 17, 0.01f);
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(-0.5f, 1.5f), in(0.0f, 1.0f);
    std::vector<Ray> rays;
    for (int k = 0; k < 200000; ++k) {
        const Vec3 o{u(rng), u(rng), u(rng)};
        rays.push_back(Ray{o, 0.0f, core::normalize(Vec3{in(rng), in(rng), in(rng)} - o), k % 3 ? 1e30f : 0.5f});
    }
    bvhf_test::GpuScene scene(mesh);
    for (const BuildOptions& o : gpu_builders()) {
        scene.build(o);
        const Bvh cpu_bvh = build_bvh_cpu(mesh, o);
        for (TriangleTest test : {TriangleTest::watertight, TriangleTest::moller_trumbore}) {
            std::vector<Hit> gpu(rays.size()), cpu(rays.size()), brute(rays.size());
            scene.closest_hit(rays, gpu, test);
            closest_hit_cpu(cpu_bvh, rays, cpu, test);
            scene.closest_hit(rays, brute, test, true);
            ASSERT_EQ(0, std::memcmp(gpu.data(), cpu.data(), gpu.size() * sizeof(Hit))) << triangle_test_name(test);
            ASSERT_EQ(0, std::memcmp(gpu.data(), brute.data(), gpu.size() * sizeof(Hit))) << triangle_test_name(test);
            std::vector<uint32_t> ignore(rays.size());
            for (size_t k = 0; k < rays.size(); ++k) ignore[k] = cpu[k].prim;
            std::vector<uint8_t> gpu_any(rays.size()), cpu_any(rays.size());
            scene.any_hit(rays, gpu_any, test, ignore);
            any_hit_cpu(cpu_bvh, rays, cpu_any, test, ignore);
            ASSERT_EQ(gpu_any, cpu_any) << triangle_test_name(test);
        }
    }
}

TEST(Cuda, MisuseIsReportedClearly) {
    BVHF_REQUIRE_GPU();
    const Mesh mesh = bvhf_test::random_soup(100, 1);
    bvhf_test::GpuScene scene(mesh);
    LookAt look;
    look.eye = {0.5f, 0.5f, 3.0f};
    look.target = {0.5f, 0.5f, 0.5f};
    const Camera camera = camera_from_look_at(look, 32, 32);
    EXPECT_THROW(scene.render(camera), Error) << "render before build";
    BuildOptions sah;  // the CPU reference, built there and uploaded: the same tree
    sah.builder = Builder::sah;
    scene.build(sah);
    const Bvh cpu_sah = build_bvh_cpu(mesh, sah);
    EXPECT_EQ(0, std::memcmp(scene.download_bvh().nodes.data(), cpu_sah.nodes.data(), cpu_sah.nodes.size() * sizeof(BvhNode)));
    EXPECT_THROW(Accel(Device::cuda()).build(Mesh{}), Error);
    scene.build();
    EXPECT_NO_THROW(scene.render(camera));
}

namespace {

void expect_same_tree_up_to_numbering(const Bvh& gpu, const Bvh& cpu, const Mesh& mesh, const std::string& what) {
    ASSERT_NO_THROW(validate_bvh(gpu, mesh)) << what;
    ASSERT_EQ(gpu.nodes.size(), cpu.nodes.size()) << what;
    ASSERT_EQ(gpu.prim_ids, cpu.prim_ids) << what;  // leaves are in Morton order on both
    ASSERT_EQ(0, std::memcmp(gpu.triangles.data(), cpu.triangles.data(), cpu.triangles.size() * sizeof(PackedTriangle))) << what;
    const bvhf_test::CanonicalTree a = bvhf_test::canonical(gpu), b = bvhf_test::canonical(cpu);
    ASSERT_EQ(a.sets, b.sets) << what << ": different triangle sets under some node";
    ASSERT_EQ(a.boxes, b.boxes) << what;
    const double sah_gpu = bvh_stats(gpu).sah_cost, sah_cpu = bvh_stats(cpu).sah_cost;
    ASSERT_EQ(std::memcmp(&sah_gpu, &sah_cpu, sizeof(double)), 0) << what << ": SAH " << sah_gpu << " vs " << sah_cpu;
    ASSERT_EQ(gpu.depth_bound, cpu.depth_bound) << what;
}

/// H-PLOC numbers its nodes from the free ids ranges hand up (core/hploc.h), not in the order
/// warps happen to run: the GPU's arrays equal the CPU twin's byte for byte.
void expect_same_tree_node_for_node(const Bvh& gpu, const Bvh& cpu, const Mesh& mesh, const std::string& what) {
    expect_same_tree_up_to_numbering(gpu, cpu, mesh, what);
    ASSERT_EQ(0, std::memcmp(gpu.nodes.data(), cpu.nodes.data(), cpu.nodes.size() * sizeof(BvhNode))) << what;
    ASSERT_EQ(gpu.trace.size(), cpu.trace.size()) << what;
    ASSERT_EQ(0, std::memcmp(gpu.trace.data(), cpu.trace.data(), cpu.trace.size() * sizeof(TraceNode))) << what;
}

BuildOptions hploc_options(MortonBits bits) {
    BuildOptions o;
    o.builder = Builder::hploc;
    o.morton = bits;
    return o;
}

/// The meshes the twins are compared on: the adversarial corpus, 200,000 clustered triangles, and
/// the real meshes the shared folder holds.
std::vector<bvhf_test::NamedMesh> twin_corpus() {
    std::vector<bvhf_test::NamedMesh> meshes = bvhf_test::adversarial_corpus();
    meshes.push_back({"clustered 200000", bvhf_test::clustered_soup(200000, 8)});
    for (const char* name : {"gnome", "bunny", "sponza", "sanfrancisco", "dragon"}) {
        const WorkloadScene* ws = find_workload_scene(name);
        if (bvhf_test::shared_file(ws->mesh).empty()) continue;
        meshes.push_back({name, load_workload_scene(*ws, bvhf_test::shared_dir()).mesh});
    }
    return meshes;
}

}  // namespace

TEST(Cuda, HplocTreesEqualTheCpuTwinNodeForNode) {
    BVHF_REQUIRE_GPU();
    for (const bvhf_test::NamedMesh& m : twin_corpus()) {
        bvhf_test::GpuScene scene(m.mesh);
        for (MortonBits bits : {MortonBits::bits30, MortonBits::bits63}) {
            scene.build(hploc_options(bits));
            expect_same_tree_node_for_node(scene.download_bvh(), build_bvh_cpu(m.mesh, hploc_options(bits)), m.mesh,
                                           m.name + " / morton " + std::to_string(int(bits)));
        }
    }
}

TEST(Cuda, HplocFramesEqualTheCpuAndBruteForce) {
    BVHF_REQUIRE_GPU();
    for (const char* name : {"gnome", "sponza", "sanfrancisco"}) {
        const WorkloadScene* ws = find_workload_scene(name);
        BVHF_SHARED_OR_SKIP(path, ws->mesh);
        BVHF_SHARED_OR_SKIP(camera_path, ws->camera);
        const Scene s = load_workload_scene(*ws, bvhf_test::shared_dir());
        const Camera camera = load_meshlab_camera(camera_path);
        bvhf_test::GpuScene scene(s.mesh);
        scene.build(hploc_options(MortonBits::bits30));
        const Frame gpu = scene.render(camera);
        EXPECT_EQ(bvhf_test::count_frame_differences(gpu, render_cpu(build_bvh_cpu(s.mesh, hploc_options(MortonBits::bits30)), camera), true), 0u) << name;
        if (s.mesh.triangles.size() < 100000) {  // brute force over more triangles takes seconds per frame
            EXPECT_EQ(bvhf_test::count_frame_differences(gpu, scene.render_brute_force(camera), true), 0u) << name;
        }
    }
}

TEST(Cuda, TreeletTreesEqualTheCpuTwinNodeForNode) {
    BVHF_REQUIRE_GPU();
    for (const bvhf_test::NamedMesh& m : twin_corpus()) {
        bvhf_test::GpuScene scene(m.mesh);
        for (Builder builder : {Builder::lbvh, Builder::hploc}) {
            for (uint32_t rounds : {1u, 3u}) {
                BuildOptions o;
                o.builder = builder;
                o.treelet_rounds = rounds;
                scene.build(o);
                expect_same_tree_node_for_node(scene.download_bvh(), build_bvh_cpu(m.mesh, o), m.mesh,
                                               m.name + " / " + builder_name(builder) + " / " + std::to_string(rounds) +
                                                   " treelet rounds");
            }
        }
    }
}

TEST(Cuda, SplitTreesEqualTheCpuTwinNodeForNode) {
    BVHF_REQUIRE_GPU();
    for (const bvhf_test::NamedMesh& m : twin_corpus()) {
        bvhf_test::GpuScene scene(m.mesh);
        for (Builder builder : {Builder::lbvh, Builder::hploc, Builder::sah}) {
            for (float budget : {0.3f, 1.0f}) {
                BuildOptions o;
                o.builder = builder;
                o.split_budget = budget;
                o.treelet_rounds = budget > 0.5f ? 2 : 0;
                scene.build(o);
                expect_same_tree_node_for_node(scene.download_bvh(), build_bvh_cpu(m.mesh, o), m.mesh,
                                               m.name + " / " + builder_name(builder) + " / split budget " + std::to_string(budget));
            }
        }
    }
}

namespace {

/// The frames of gnome and Sponza from a GPU tree built with `o` (through bvh2 and wide8) equal
/// the CPU's from its twin, and brute force's where that is quick.
void expect_course_frames_equal_the_cpu_and_brute_force(BuildOptions o) {
    for (const char* name : {"gnome", "sponza"}) {
        const WorkloadScene* ws = find_workload_scene(name);
        BVHF_SHARED_OR_SKIP(path, ws->mesh);
        BVHF_SHARED_OR_SKIP(camera_path, ws->camera);
        const Scene s = load_workload_scene(*ws, bvhf_test::shared_dir());
        const Camera camera = load_meshlab_camera(camera_path);
        for (TraceLayout layout : {TraceLayout::bvh2, TraceLayout::wide8}) {
            o.layout = layout;
            bvhf_test::GpuScene scene(s.mesh);
            scene.build(o);
            const Frame gpu = scene.render(camera);
            EXPECT_EQ(bvhf_test::count_frame_differences(gpu, render_cpu(build_bvh_cpu(s.mesh, o), camera), true), 0u) << name;
            if (s.mesh.triangles.size() < 100000) {
                EXPECT_EQ(bvhf_test::count_frame_differences(gpu, scene.render_brute_force(camera), true), 0u) << name;
            }
        }
    }
}

}  // namespace

TEST(Cuda, SplitFramesEqualTheCpuAndBruteForce) {
    BVHF_REQUIRE_GPU();
    BuildOptions o;
    o.builder = Builder::lbvh;
    o.split_budget = 0.3f;
    expect_course_frames_equal_the_cpu_and_brute_force(o);
}

TEST(Cuda, TreeletFramesEqualTheCpuAndBruteForce) {
    BVHF_REQUIRE_GPU();
    BuildOptions o;
    o.treelet_rounds = 3;
    expect_course_frames_equal_the_cpu_and_brute_force(o);
}

namespace {

void expect_same_bits(const std::vector<float>& gpu, const std::vector<float>& cpu, const std::string& what) {
    ASSERT_EQ(gpu.size(), cpu.size()) << what;
    size_t differ = 0;
    for (size_t p = 0; p < cpu.size(); ++p) differ += std::memcmp(&gpu[p], &cpu[p], sizeof(float)) != 0;
    EXPECT_EQ(differ, 0u) << what;
}

}  // namespace

// Issue 17: AO sample ranges past the course's first pass, a radius, the normals and the denoiser
// give the CPU's frame bit for bit in every schedule, on gnome and Sponza.
TEST(Cuda, AoRangesRadiusNormalsAndDenoisedFramesEqualTheCpu) {
    BVHF_REQUIRE_GPU();
    for (const char* name : {"gnome", "sponza"}) {
        const WorkloadScene* ws = find_workload_scene(name);
        BVHF_SHARED_OR_SKIP(path, ws->mesh);
        BVHF_SHARED_OR_SKIP(camera_path, ws->camera);
        const Scene s = load_workload_scene(*ws, bvhf_test::shared_dir());
        const Camera camera = load_meshlab_camera(camera_path);
        Accel cpu(Device::cpu());
        cpu.build(s.mesh);
        bvhf_test::GpuScene scene(s.mesh);
        scene.build();
        RenderOptions o;
        o.ao_samples = 12;
        o.ao_first_sample = 5;
        o.ao_radius = 2.0f;
        o.denoise.enabled = true;
        const bvhf_test::FullFrame want = bvhf_test::render_every_output(cpu, camera, o);
        for (FrameSchedule schedule : {FrameSchedule::fused, FrameSchedule::persistent, FrameSchedule::separate_ao,
                                       FrameSchedule::sorted_ao}) {
            o.schedule = schedule;
            const std::string what = std::string(name) + " / " + frame_schedule_name(schedule);
            const bvhf_test::FullFrame got = bvhf_test::render_every_output(scene.accel(), camera, o);
            EXPECT_EQ(got.frame.face_ids, want.frame.face_ids) << what;
            expect_same_bits(got.frame.t, want.frame.t, what + ": t");
            expect_same_bits(got.frame.ao_noisy, want.frame.ao_noisy, what + ": AO before the denoiser");
            expect_same_bits(got.frame.ao, want.frame.ao, what + ": denoised AO");
            EXPECT_EQ(0, std::memcmp(got.normals.data(), want.normals.data(), want.normals.size() * sizeof(Vec3))) << what;
        }
        // The Frame call (host outputs staged through the framebuffers) and the denoiser alone.
        o.schedule = FrameSchedule::fused;
        const Frame frame = scene.render(camera, o);
        expect_same_bits(frame.ao, want.frame.ao, std::string(name) + ": Frame call");
        expect_same_bits(denoise_ao(camera, want.frame.face_ids, want.frame.t, want.normals, want.frame.ao_noisy, 12, o.denoise),
                         want.frame.ao, std::string(name) + ": host denoise_ao");
    }
}
