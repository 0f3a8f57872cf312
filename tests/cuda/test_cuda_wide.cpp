// The GPU's one-kernel BVH2 -> BVH4/BVH8 conversion against the CPU's convert_to_wide on the same
// BVH2: the same wide tree node for node (the kernel numbers wide nodes in its own order, so the
// trees are walked side by side from the roots), validated, with the same SAH cost. Skips, saying
// so, where no GPU is present.
#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "support/gpu_scene.h"
#include "bvhforge/error.h"
#include "bvhforge/tools/scene.h"
#include "cpu/wide_cpu.h"
#include "support/synthetic.h"
#include "support/test_support.h"

using namespace bvhforge;

namespace {

/// Walks both trees from their roots; children must match slot for slot, bit for bit.
void expect_same_wide_tree(const WideBvh& gpu, const WideBvh& cpu, const std::string& what) {
    ASSERT_EQ(gpu.width, cpu.width) << what;
    ASSERT_EQ(gpu.nodes.size(), cpu.nodes.size()) << what;
    std::vector<std::pair<uint32_t, uint32_t>> stack{{0, 0}};
    size_t visited = 0;
    while (!stack.empty()) {
        const auto [g, c] = stack.back();
        stack.pop_back();
        ASSERT_LT(g, gpu.nodes.size()) << what;
        ++visited;
        const WideNode& a = gpu.nodes[g];
        const WideNode& b = cpu.nodes[c];
        for (uint32_t j = 0; j < WideNode::kMaxWidth; ++j) {
            ASSERT_EQ(0, std::memcmp(&a.bounds[j], &b.bounds[j], sizeof(Aabb))) << what << ": wide node " << c << " child " << j;
            ASSERT_EQ(a.count[j], b.count[j]) << what << ": wide node " << c << " child " << j;
            const bool inner = b.child[j] != WideNode::kInvalidChild && !(b.child[j] & kLeafFlag);
            if (inner) {
                stack.push_back({a.child[j], b.child[j]});
            } else {
                ASSERT_EQ(a.child[j], b.child[j]) << what << ": wide node " << c << " child " << j;
            }
        }
    }
    EXPECT_EQ(visited, cpu.nodes.size()) << what;
}

void check_scene(bvhf_test::GpuScene& scene, const Mesh& mesh, const std::string& what) {
    const Bvh bvh2 = scene.download_bvh();
    for (uint32_t width : {4u, 8u}) {
        const std::vector<Phase> phases = scene.convert_to_wide(width);
        ASSERT_EQ(phases.size(), 1u);
        const WideBvh gpu = scene.download_wide();
        const std::string label = what + " / BVH" + std::to_string(width);
        validate_wide_bvh(gpu, mesh);
        const WideBvh cpu = convert_to_wide(bvh2, width);
        expect_same_wide_tree(gpu, cpu, label);
        EXPECT_EQ(wide_stats(gpu).sah_cost, wide_stats(cpu).sah_cost) << label;
    }
}

}  // namespace

TEST(CudaWide, ConversionEqualsTheCpuOnTheAdversarialCorpus) {
    BVHF_REQUIRE_GPU();
    for (const bvhf_test::NamedMesh& m : bvhf_test::adversarial_corpus()) {
        bvhf_test::GpuScene scene(m.mesh);
        for (Builder b : {Builder::lbvh, Builder::hploc}) {
            BuildOptions o;
            o.builder = b;
            scene.build(o);
            check_scene(scene, m.mesh, m.name + " / " + builder_name(b));
        }
    }
}

TEST(CudaWide, ConversionEqualsTheCpuOnRealMeshesAndUploadedSahTrees) {
    BVHF_REQUIRE_GPU();
    for (const char* name : {"bunny", "sponza", "dragon"}) {
        const WorkloadScene* ws = find_workload_scene(name);
        BVHF_SHARED_OR_SKIP(path, ws->mesh);
        const Scene s = load_workload_scene(*ws, bvhf_test::shared_dir());
        bvhf_test::GpuScene scene(s.mesh);
        BuildOptions o;
        o.builder = Builder::hploc;
        scene.build(o);
        check_scene(scene, s.mesh, std::string(name) + " / hploc");
        BuildOptions sah;
        sah.builder = Builder::sah;
        scene.upload_bvh(build_bvh_cpu(s.mesh, sah));  // leaves of several triangles
        check_scene(scene, s.mesh, std::string(name) + " / sah uploaded");
    }
}

TEST(CudaWide, DownloadBeforeConversionOrAfterARebuildIsRefused) {
    BVHF_REQUIRE_GPU();
    const Mesh mesh = bvhf_test::random_soup(1000, 3);
    bvhf_test::GpuScene scene(mesh);
    scene.build();
    EXPECT_THROW(scene.download_wide(), Error);
    EXPECT_THROW(scene.convert_to_wide(3), Error);
    scene.convert_to_wide(4);
    EXPECT_NO_THROW(scene.download_wide());
    scene.build();
    EXPECT_THROW(scene.download_wide(), Error);
}
