// AABB-overlap queries on the GPU: equal to the CPU's on the same tree and to the independent
// oracles (tests/support/overlap_corpus.h) on the box corpus, large inputs, uploaded SAH trees,
// the overflow and buffer-retry paths, and a real mesh. Skips, saying so, where no GPU is present.
#include <gtest/gtest.h>

#include <limits>
#include <string>
#include <vector>

#include "bvhforge/bvh.h"
#include "support/gpu_scene.h"
#include "bvhforge/error.h"
#include "bvhforge/overlap.h"
#include "bvhforge/tools/scene.h"
#include "support/overlap_corpus.h"
#include "support/synthetic.h"
#include "support/test_support.h"

using namespace bvhforge;
using bvhf_test::matches;
using bvhf_test::same_result;

namespace {

/// The GPU builders: LBVH and H-PLOC at 30 and 63 bits.
std::vector<BuildOptions> gpu_builders() {
    BuildOptions lbvh30, lbvh63, hploc30, hploc63;
    lbvh63.morton = hploc63.morton = MortonBits::bits63;
    hploc30.builder = hploc63.builder = Builder::hploc;
    return {lbvh30, lbvh63, hploc30, hploc63};
}

OverlapOptions with_margin(float margin) {
    OverlapOptions o;
    o.margin = margin;
    return o;
}

/// The GPU result on the resident tree equals the CPU's on the same tree (downloaded) and `want`.
void expect_gpu_self(bvhf_test::GpuScene& scene, const Bvh& tree, const OverlapOptions& options,
                     const std::vector<IdPair>& want, const std::string& what) {
    const OverlapResult gpu = scene.self_overlaps(options);
    EXPECT_TRUE(matches(gpu, want)) << what << ": GPU vs oracle";
    EXPECT_TRUE(same_result(gpu, self_overlaps_cpu(tree, options))) << what << ": GPU vs CPU";
}

}  // namespace

TEST(CudaOverlaps, SelfOverlapsEqualTheCpuAndBruteForceOnTheCorpus) {
    BVHF_REQUIRE_GPU();
    for (const bvhf_test::NamedBoxes& c : bvhf_test::box_corpus()) {
        const std::vector<IdPair> want0 = bvhf_test::brute_self_overlaps(c.boxes, 0.0f);
        const std::vector<IdPair> want1 = bvhf_test::brute_self_overlaps(c.boxes, 0.01f);
        bvhf_test::GpuScene scene(box_mesh(c.boxes));
        for (const BuildOptions& o : gpu_builders()) {
            scene.build(o);
            const Bvh tree = scene.download_bvh();
            const std::string what = c.name + " / " + bvhf_test::builder_label(o);
            expect_gpu_self(scene, tree, {}, want0, what);
            expect_gpu_self(scene, tree, with_margin(0.01f), want1, what + " / margin 0.01");
        }
    }
}

TEST(CudaOverlaps, UploadedSahTreesGiveTheSamePairs) {
    BVHF_REQUIRE_GPU();
    BuildOptions sah8, sah1;
    sah8.builder = sah1.builder = Builder::sah;
    sah1.max_leaf_size = 1;
    for (const bvhf_test::NamedBoxes& c : bvhf_test::box_corpus()) {
        const std::vector<IdPair> want = bvhf_test::brute_self_overlaps(c.boxes, 0.0f);
        const std::vector<Aabb> queries = bvhf_test::random_queries(c.boxes, 200, 21);
        const std::vector<IdPair> want_q = bvhf_test::brute_query_overlaps(c.boxes, queries, 0.0f);
        const Mesh mesh = box_mesh(c.boxes);
        bvhf_test::GpuScene scene(mesh);
        for (const BuildOptions& o : {sah8, sah1}) {
            const Bvh tree = build_bvh_cpu(mesh, o);
            scene.upload_bvh(tree);
            const std::string what = c.name + " / sah leaf " + std::to_string(o.max_leaf_size);
            expect_gpu_self(scene, tree, {}, want, what);
            EXPECT_TRUE(matches(scene.query_overlaps(queries), want_q)) << what << ": queries";
        }
    }
}

TEST(CudaOverlaps, QueryOverlapsEqualTheCpuAndBruteForce) {
    BVHF_REQUIRE_GPU();
    for (const bvhf_test::NamedBoxes& c : bvhf_test::box_corpus()) {
        const std::vector<Aabb> queries = bvhf_test::random_queries(c.boxes, 300, 22);
        const float margins[2] = {0.0f, 0.01f};
        const std::vector<IdPair> want[2] = {bvhf_test::brute_query_overlaps(c.boxes, queries, margins[0]),
                                             bvhf_test::brute_query_overlaps(c.boxes, queries, margins[1])};
        bvhf_test::GpuScene scene(box_mesh(c.boxes));
        for (const BuildOptions& o : gpu_builders()) {
            scene.build(o);
            const Bvh tree = scene.download_bvh();
            for (int m = 0; m < 2; ++m) {
                const std::string what = c.name + " / " + bvhf_test::builder_label(o) + " / margin " + std::to_string(margins[m]);
                const OverlapResult gpu = scene.query_overlaps(queries, with_margin(margins[m]));
                EXPECT_TRUE(matches(gpu, want[m])) << what << ": GPU vs oracle";
                EXPECT_TRUE(same_result(gpu, query_overlaps_cpu(tree, queries, with_margin(margins[m])))) << what << ": GPU vs CPU";
            }
            EXPECT_TRUE(matches(scene.query_overlaps({}), {})) << c.name << ": no queries";
        }
    }
}

// Triangle meshes with the shared-vertex filter (no shared data needed).
TEST(CudaOverlaps, TriangleMeshesWithSharedVertexSkipEqualBruteForce) {
    BVHF_REQUIRE_GPU();
    const std::vector<Mesh> meshes = {bvhf_test::random_soup(2000, 31), bvhf_test::height_field(30, 3, true),
                                      bvhf_test::height_field(30, 3, false)};
    for (const Mesh& mesh : meshes) {
        const std::vector<Aabb> boxes = bvhf_test::triangle_boxes(mesh);
        bvhf_test::GpuScene scene(mesh);
        for (bool skip : {false, true}) {
            const std::vector<IdPair> want = bvhf_test::brute_self_overlaps(boxes, 0.0f, bvhf_test::shared_vertex_filter(mesh, skip));
            OverlapOptions oo;
            oo.skip_shared_vertex = skip;
            for (const BuildOptions& o : gpu_builders()) {
                scene.build(o);
                expect_gpu_self(scene, scene.download_bvh(), oo, want,
                                mesh.name + " / " + bvhf_test::builder_label(o) + " / skip " + std::to_string(skip));
            }
        }
    }
}

// 200K boxes, ~1M pairs: GPU equals the CPU on the same tree and the sweep-and-prune oracle.
TEST(CudaOverlaps, ManyBoxesEqualTheCpu) {
    BVHF_REQUIRE_GPU();
    const std::vector<Aabb> boxes = bvhf_test::uniform_boxes(200000, 11);
    const std::vector<IdPair> want = bvhf_test::sweep_self_overlaps(boxes, 0.0f);
    ASSERT_GT(want.size(), 500000u);
    const std::vector<Aabb> queries = bvhf_test::uniform_boxes(100000, 12);
    bvhf_test::GpuScene scene(box_mesh(boxes));
    for (const BuildOptions& o : gpu_builders()) {
        if (o.builder == Builder::hploc && o.morton == MortonBits::bits63) continue;  // three trees suffice here
        scene.build(o);
        const Bvh tree = scene.download_bvh();
        const std::string what = "200K / " + bvhf_test::builder_label(o);
        expect_gpu_self(scene, tree, {}, want, what);
        const OverlapResult q = scene.query_overlaps(queries);
        EXPECT_GT(q.total, 100000u) << what;
        EXPECT_TRUE(same_result(q, query_overlaps_cpu(tree, queries))) << what << ": queries, GPU vs CPU";
    }
}

// Past max_pairs: no pairs, complete = false, the true total; at exactly the total: complete. A
// normal call after an overflowing one is still exact.
TEST(CudaOverlaps, OverflowReportsTheTrueTotal) {
    BVHF_REQUIRE_GPU();
    const std::vector<Aabb> boxes = bvhf_test::uniform_boxes(3000, 1);
    const std::vector<Aabb> queries = bvhf_test::random_queries(boxes, 200, 5);
    const std::vector<IdPair> want = bvhf_test::brute_self_overlaps(boxes, 0.0f);
    const std::vector<IdPair> want_q = bvhf_test::brute_query_overlaps(boxes, queries, 0.0f);
    bvhf_test::GpuScene scene(box_mesh(boxes));
    for (const BuildOptions& o : gpu_builders()) {
        scene.build(o);
        const std::string what = bvhf_test::builder_label(o);
        for (uint64_t cap : {uint64_t{0}, uint64_t{1}, uint64_t{want.size() - 1}}) {
            OverlapOptions oo;
            oo.max_pairs = cap;
            const OverlapResult r = scene.self_overlaps(oo);
            EXPECT_FALSE(r.complete) << what << " cap " << cap;
            EXPECT_TRUE(r.pairs.empty()) << what << " cap " << cap;
            EXPECT_EQ(r.total, want.size()) << what << " cap " << cap;
        }
        OverlapOptions exact;
        exact.max_pairs = want.size();
        EXPECT_TRUE(matches(scene.self_overlaps(exact), want)) << what << ": cap = total";
        EXPECT_TRUE(matches(scene.self_overlaps(), want)) << what << ": after overflowing calls";

        OverlapOptions qcap;
        qcap.max_pairs = want_q.size() - 1;
        const OverlapResult q = scene.query_overlaps(queries, qcap);
        EXPECT_FALSE(q.complete) << what;
        EXPECT_TRUE(q.pairs.empty()) << what;
        EXPECT_EQ(q.total, want_q.size()) << what;
        qcap.max_pairs = want_q.size();
        EXPECT_TRUE(matches(scene.query_overlaps(queries, qcap), want_q)) << what << ": queries, cap = total";
    }
}

// The output buffer is sized by the previous call: the same call twice, then a result many times
// larger (a bigger margin, after a rebuild with another builder) that must take the retry path,
// then a small one again; the same for queries; and a second, larger scene.
TEST(CudaOverlaps, RepeatedCallsAndGrowingResultsStayExact) {
    BVHF_REQUIRE_GPU();
    const std::vector<Aabb> boxes = bvhf_test::uniform_boxes(20000, 13, 2.0f);
    const std::vector<IdPair> small = bvhf_test::sweep_self_overlaps(boxes, 0.0f);
    const std::vector<IdPair> large = bvhf_test::sweep_self_overlaps(boxes, 0.03f);
    ASSERT_GT(large.size(), 4 * small.size());
    bvhf_test::GpuScene scene(box_mesh(boxes));
    scene.build();
    const OverlapResult first = scene.self_overlaps();
    EXPECT_TRUE(matches(first, small)) << "first call";
    EXPECT_TRUE(same_result(scene.self_overlaps(), first)) << "second call";
    BuildOptions hploc;
    hploc.builder = Builder::hploc;
    scene.build(hploc);
    EXPECT_TRUE(matches(scene.self_overlaps(with_margin(0.03f)), large)) << "larger result after a rebuild";
    EXPECT_TRUE(matches(scene.self_overlaps(with_margin(0.03f)), large)) << "larger result again";
    EXPECT_TRUE(matches(scene.self_overlaps(), small)) << "small result after the large one";

    const std::vector<Aabb> few = bvhf_test::random_queries(boxes, 10, 14);
    const std::vector<Aabb> many = bvhf_test::random_queries(boxes, 5000, 15);
    EXPECT_TRUE(matches(scene.query_overlaps(few), bvhf_test::brute_query_overlaps(boxes, few, 0.0f))) << "few queries";
    const std::vector<IdPair> many_want = bvhf_test::brute_query_overlaps(boxes, many, 0.0f);
    ASSERT_GT(many_want.size(), 100 * few.size());
    EXPECT_TRUE(matches(scene.query_overlaps(many), many_want)) << "many queries";
    EXPECT_TRUE(matches(scene.query_overlaps(few), bvhf_test::brute_query_overlaps(boxes, few, 0.0f))) << "few again";

    // More boxes, a larger result than any before, in a fresh scene.
    const std::vector<Aabb> more = bvhf_test::uniform_boxes(60000, 16, 12.0f);
    bvhf_test::GpuScene bigger(box_mesh(more));
    bigger.build(hploc);
    EXPECT_TRUE(matches(bigger.self_overlaps(), bvhf_test::sweep_self_overlaps(more, 0.0f))) << "more boxes";
    EXPECT_TRUE(matches(scene.self_overlaps(with_margin(0.03f)), large)) << "first scene after the second";
}

// A real mesh with the shared-vertex filter: GPU equals the CPU on the same tree and the oracle.
TEST(CudaOverlaps, SponzaWithSharedVertexSkipEqualsTheCpu) {
    BVHF_REQUIRE_GPU();
    const WorkloadScene* ws = find_workload_scene("sponza");
    ASSERT_NE(ws, nullptr);
    BVHF_SHARED_OR_SKIP(path, ws->mesh);
    const Mesh mesh = load_workload_scene(*ws, bvhf_test::shared_dir()).mesh;
    const std::vector<Aabb> boxes = bvhf_test::triangle_boxes(mesh);
    bvhf_test::GpuScene scene(mesh);
    for (bool skip : {true, false}) {
        const std::vector<IdPair> want = bvhf_test::sweep_self_overlaps(boxes, 0.0f, bvhf_test::shared_vertex_filter(mesh, skip));
        ASSERT_FALSE(want.empty());
        OverlapOptions oo;
        oo.skip_shared_vertex = skip;
        for (const BuildOptions& o : gpu_builders()) {
            scene.build(o);
            expect_gpu_self(scene, scene.download_bvh(), oo, want, "sponza / " + bvhf_test::builder_label(o) + " / skip " + std::to_string(skip));
        }
    }
}

TEST(CudaOverlaps, MisuseIsReportedClearly) {
    BVHF_REQUIRE_GPU();
    const std::vector<Aabb> boxes = bvhf_test::uniform_boxes(100, 17);
    bvhf_test::GpuScene scene(box_mesh(boxes));
    EXPECT_THROW(scene.self_overlaps(), Error) << "self overlaps before build";
    EXPECT_THROW(scene.query_overlaps(boxes), Error) << "query overlaps before build";
    scene.build();
    for (float bad : {-1.0f, std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
        EXPECT_THROW(scene.self_overlaps(with_margin(bad)), Error) << bad;
        EXPECT_THROW(scene.query_overlaps(boxes, with_margin(bad)), Error) << bad;
    }
    EXPECT_TRUE(matches(scene.self_overlaps(), bvhf_test::brute_self_overlaps(boxes, 0.0f))) << "usable after errors";
}
