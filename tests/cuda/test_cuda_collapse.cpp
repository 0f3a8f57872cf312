// The GPU's leaf collapsing against the CPU's collapse_leaves on the same BVH2: the same arrays
// byte for byte (both lay the kept nodes out in their old index order, core/collapse.h), a valid
// tree, and frames traced through it equal to brute force. Skips, saying so, where no GPU is present.
#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "support/gpu_scene.h"
#include "bvhforge/error.h"
#include "bvhforge/render.h"
#include "bvhforge/tools/scene.h"
#include "cpu/wide_cpu.h"
#include "support/synthetic.h"
#include "support/test_support.h"

using namespace bvhforge;

namespace {

template <class T>
void expect_same_bytes(const std::vector<T>& a, const std::vector<T>& b, const std::string& what) {
    ASSERT_EQ(a.size(), b.size()) << what;
    EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(T))) << what;
}

/// Collapses the resident tree on the GPU and compares it with the CPU's collapse of the same tree.
void check_collapse(bvhf_test::GpuScene& scene, const Mesh& mesh, uint32_t max_leaf, const std::string& what) {
    const Bvh source = scene.download_bvh();
    const std::vector<Phase> phases = scene.collapse_leaves(max_leaf);
    ASSERT_EQ(phases.size(), 1u) << what;
    const Bvh gpu = scene.download_bvh();
    const Bvh cpu = collapse_leaves(source, max_leaf);
    ASSERT_NO_THROW(validate_bvh(gpu, mesh)) << what;
    expect_same_bytes(gpu.nodes, cpu.nodes, what + ": nodes");
    expect_same_bytes(gpu.trace, cpu.trace, what + ": trace nodes");
    expect_same_bytes(gpu.triangles, cpu.triangles, what + ": triangles");
    expect_same_bytes(gpu.prim_ids, cpu.prim_ids, what + ": primitive ids");
    EXPECT_LE(bvh_stats(gpu).sah_cost, bvh_stats(source).sah_cost * (1 + 1e-12)) << what;
    EXPECT_LE(bvh_stats(gpu).max_depth, gpu.depth_bound) << what;
}

}  // namespace

TEST(CudaCollapse, EqualsTheCpuOnTheAdversarialCorpus) {
    BVHF_REQUIRE_GPU();
    for (const bvhf_test::NamedMesh& m : bvhf_test::adversarial_corpus()) {
        bvhf_test::GpuScene scene(m.mesh);
        for (Builder b : {Builder::lbvh, Builder::hploc}) {
            for (uint32_t max_leaf : {1u, 4u, 8u, 64u}) {
                BuildOptions o;
                o.builder = b;
                scene.build(o);
                check_collapse(scene, m.mesh, max_leaf, m.name + " / " + builder_name(b) + " / leaves <= " + std::to_string(max_leaf));
            }
        }
    }
}

TEST(CudaCollapse, EqualsTheCpuOnRealMeshesAndUploadedSahTreesAndFramesStayExact) {
    BVHF_REQUIRE_GPU();
    for (const char* name : {"gnome", "sponza", "sanfrancisco", "dragon"}) {
        const WorkloadScene* ws = find_workload_scene(name);
        BVHF_SHARED_OR_SKIP(path, ws->mesh);
        const Scene s = load_workload_scene(*ws, bvhf_test::shared_dir());
        const Camera camera = camera_framing(mesh_stats(s.mesh).bounds, 320, 180);
        bvhf_test::GpuScene scene(s.mesh);
        BuildOptions o;
        o.builder = Builder::hploc;
        scene.build(o);
        const Frame before = scene.render(camera);
        check_collapse(scene, s.mesh, 8, std::string(name) + " / hploc");
        const Frame after = scene.render(camera);
        EXPECT_EQ(bvhf_test::count_frame_differences(after, before, true), 0u) << name << ": frames through the collapsed tree";
        if (s.mesh.triangles.size() < 100000) {  // brute force over more triangles takes seconds per frame
            EXPECT_EQ(bvhf_test::count_frame_differences(after, scene.render_brute_force(camera), true), 0u) << name;
        }
        BuildOptions sah;
        sah.builder = Builder::sah;
        scene.upload_bvh(build_bvh_cpu(s.mesh, sah));  // leaves of several triangles already
        check_collapse(scene, s.mesh, 4, std::string(name) + " / sah uploaded");
    }
}

TEST(CudaCollapse, RefusesBadLeafSizesAndAMissingTree) {
    BVHF_REQUIRE_GPU();
    const Mesh mesh = bvhf_test::random_soup(100, 3);
    bvhf_test::GpuScene scene(mesh);
    EXPECT_THROW(scene.collapse_leaves(8), Error);  // nothing built yet
    scene.build();
    EXPECT_THROW(scene.collapse_leaves(0), Error);
    EXPECT_THROW(scene.collapse_leaves(65), Error);
    EXPECT_NO_THROW(scene.collapse_leaves(8));
}
