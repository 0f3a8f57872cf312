// The bvhforge command: outputs, exit codes and messages.
#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "bvhforge/device.h"
#include "bvhforge/tools/scene.h"
#include "support/test_support.h"

namespace {

struct Result {
    int code;
    std::string out;  // stdout and stderr together
};

Result run(const std::string& args) {
    const std::string cmd = std::string(BVHF_CLI_PATH) + " " + args + " 2>&1";
    FILE* pipe = popen(cmd.c_str(), "r");
    if (!pipe) return {-1, "popen failed"};
    std::string out;
    std::array<char, 4096> buf;
    size_t n;
    while ((n = fread(buf.data(), 1, buf.size(), pipe)) > 0) out.append(buf.data(), n);
    const int status = pclose(pipe);
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

std::string read_all(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

}  // namespace

TEST(Cli, RenderWritesAllFourOutputs) {
    const std::string dir = bvhf_test::scratch_dir("cli-render");
    const Result r = run("render procedural:triangles=5000 --device cpu --width 64 --height 48 --out " + dir);
    ASSERT_EQ(r.code, 0) << r.out;
    for (const char* f : {"face_ids.png", "ao.png", "face_ids.npy", "ao.npy"}) {
        EXPECT_TRUE(std::filesystem::exists(dir + "/" + f)) << f;
    }
    const std::string npy = read_all(dir + "/face_ids.npy");
    EXPECT_NE(npy.find("'shape': (48, 64)"), std::string::npos);
    EXPECT_EQ(npy.size(), 128u + 48 * 64 * 4);
    EXPECT_NE(r.out.find("MTris/s"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("MRays/s"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("SAH"), std::string::npos) << r.out;
}

TEST(Cli, RenderWithEveryOptionCombinationRuns) {
    const std::string dir = bvhf_test::scratch_dir("cli-options");
    const std::string cam = dir + "/cam.xml";
    Result r = run("render procedural:triangles=3000 --device cpu --builder sah --test moller-trumbore --ao-samples 4 "
                   "--look-at 0,2,10,0,1,0 --fov 60 --width 40 --height 30 --save-camera " + cam + " --out " + dir);
    ASSERT_EQ(r.code, 0) << r.out;
    r = run("render procedural:triangles=3000 --device cpu --morton 63 --camera " + cam + " --out " + dir);
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("40 x 30"), std::string::npos) << r.out;
}

TEST(Cli, BenchPrintsATableAndWritesJson) {
    const std::string dir = bvhf_test::scratch_dir("cli-bench");
    const Result r = run("bench procedural:triangles=4000 --device cpu --builds 2 --frames 1 --width 32 --height 24 "
                         "--json " + dir + "/b.json");
    ASSERT_EQ(r.code, 0) << r.out;
    const std::string json = read_all(dir + "/b.json");
    for (const char* key : {"\"hardware\"", "\"commit\"", "\"date\"", "\"build_mtris_per_s\"", "\"frame_mrays_per_s\"",
                            "\"primary_mrays_per_s\"", "\"sah_cost\"", "\"phases_ms_median\"", "\"builder\": \"sah\"",
                            "\"builder\": \"lbvh\""}) {
        EXPECT_NE(json.find(key), std::string::npos) << key << " missing in\n" << json;
    }
    EXPECT_NE(r.out.find("MTris/s"), std::string::npos);
}

TEST(Cli, BenchQualityReportComparesWithTheSahTree) {
    const Result r = run("bench procedural:triangles=6000 --device cpu --builds 1 --frames 1 --width 32 --height 24 --quality");
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("as BVH4"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("SAH xbin"), std::string::npos) << r.out;
    // The reference row is relative to itself: exactly 1.000 in both SAH columns.
    const size_t sah_row = r.out.rfind("\nprocedural");
    ASSERT_NE(sah_row, std::string::npos) << r.out;
    const std::string last = r.out.substr(sah_row, r.out.find('\n', sah_row + 1) - sah_row);
    EXPECT_NE(last.find(" sah "), std::string::npos) << last;
    EXPECT_NE(last.find("1.000     1.000"), std::string::npos) << last;
}

TEST(Cli, BenchCollapseTimesTheCollapseWithTheBuild) {
    const std::string dir = bvhf_test::scratch_dir("cli-collapse");
    const Result r = run("bench procedural:triangles=6000 --device cpu --builder hploc --builds 1 --frames 1 --width 32"
                         " --height 24 --collapse --max-leaf 4 --json " + dir + "/b.json");
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find(" collapse "), std::string::npos) << r.out;
    const std::string json = read_all(dir + "/b.json");
    EXPECT_NE(json.find("\"collapse_max_leaf_after_build\": 4"), std::string::npos) << json;
}

TEST(Cli, InfoReportsCounts) {
    BVHF_SHARED_OR_SKIP(gnome, "data/course/gnome/gnome.ply");
    const Result r = run("info " + gnome);
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("764"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("1297"), std::string::npos) << r.out;
}

TEST(Cli, BadInputFailsWithAClearMessage) {
    Result r = run("render /nonexistent/mesh.obj --device cpu");
    EXPECT_EQ(r.code, 1) << r.out;
    EXPECT_NE(r.out.find("/nonexistent/mesh.obj"), std::string::npos) << r.out;
    const std::string dir = bvhf_test::scratch_dir("cli-bad");
    bvhf_test::write_file(dir + "/bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
    r = run("render " + dir + "/bad.obj --device cpu");
    EXPECT_EQ(r.code, 1) << r.out;
    EXPECT_NE(r.out.find("bad.obj:4"), std::string::npos) << r.out;
    r = run("render procedural --camera " + dir + "/missing.xml --device cpu");
    EXPECT_EQ(r.code, 1) << r.out;
    EXPECT_NE(r.out.find("missing.xml"), std::string::npos) << r.out;
    r = run("render procedural:triangles=abc");
    EXPECT_EQ(r.code, 1) << r.out;
    EXPECT_NE(r.out.find("triangles"), std::string::npos) << r.out;
}

TEST(Cli, UsageErrorsExitWithTwo) {
    EXPECT_EQ(run("render --no-such-option").code, 2);
    EXPECT_EQ(run("frobnicate").code, 2);
    EXPECT_EQ(run("render --width").code, 2);
    EXPECT_EQ(run("render --width 0").code, 2);
    EXPECT_EQ(run("").code, 2);
    EXPECT_EQ(run("--help").code, 0);
}

TEST(Cli, CudaWithoutAGpuSaysSo) {
    std::string why;
    if (bvhforge::cuda_available(&why)) GTEST_SKIP() << "a GPU is present";
    const Result r = run("render procedural:triangles=2000 --device cuda");
    EXPECT_EQ(r.code, 1) << r.out;
    EXPECT_NE(r.out.find("--device cuda"), std::string::npos) << r.out;
    // auto falls back to the CPU.
    const std::string dir = bvhf_test::scratch_dir("cli-auto");
    const Result a = run("render procedural:triangles=2000 --width 16 --height 16 --out " + dir);
    EXPECT_EQ(a.code, 0) << a.out;
    EXPECT_NE(a.out.find("device    cpu"), std::string::npos) << a.out;
}

namespace {

/// The (a, b) pairs of a uint32 (pairs, 2) .npy written by `overlaps --out`.
std::vector<std::pair<uint32_t, uint32_t>> read_pairs_npy(const std::string& path, std::string& header) {
    const std::string bytes = read_all(path);
    const uint16_t len = static_cast<uint16_t>(uint8_t(bytes.at(8)) | (uint8_t(bytes.at(9)) << 8));
    header = bytes.substr(10, len);
    std::vector<uint32_t> words((bytes.size() - 10 - len) / 4);
    std::memcpy(words.data(), bytes.data() + 10 + len, words.size() * 4);
    std::vector<std::pair<uint32_t, uint32_t>> pairs;
    for (size_t k = 0; k + 1 < words.size(); k += 2) pairs.push_back({words[k], words[k + 1]});
    return pairs;
}

}  // namespace

TEST(Cli, OverlapsOfRandomBoxesEqualBruteForce) {
    const std::string dir = bvhf_test::scratch_dir("cli-overlaps");
    const Result r = run("overlaps boxes:1500,overlaps=8,seed=4 --device cpu --builder hploc --out " + dir + "/p.npy");
    ASSERT_EQ(r.code, 0) << r.out;
    std::string header;
    const auto pairs = read_pairs_npy(dir + "/p.npy", header);
    EXPECT_NE(header.find("'descr': '<u4'"), std::string::npos) << header;
    const std::string shape = std::to_string(pairs.size()) + ", 2)";
    EXPECT_NE(header.find("'shape': (" + shape), std::string::npos) << header;
    // The same boxes, overlapping pairs by brute force (closed boxes).
    bvhforge::RandomBoxesOptions o;
    o.count = 1500;
    o.overlaps_per_box = 8;
    o.seed = 4;
    const std::vector<bvhforge::Aabb> boxes = bvhforge::make_random_boxes(o);
    std::vector<std::pair<uint32_t, uint32_t>> want;
    for (uint32_t i = 0; i < boxes.size(); ++i) {
        for (uint32_t j = i + 1; j < boxes.size(); ++j) {
            const bvhforge::Aabb &a = boxes[i], &b = boxes[j];
            if (a.lo.x <= b.hi.x && b.lo.x <= a.hi.x && a.lo.y <= b.hi.y && b.lo.y <= a.hi.y && a.lo.z <= b.hi.z &&
                b.lo.z <= a.hi.z) {
                want.push_back({i, j});
            }
        }
    }
    EXPECT_EQ(pairs, want);
    // About 8 overlaps per box were asked for: 4 pairs per box, less near the cube's faces.
    EXPECT_GT(want.size(), 1500u * 3);
    EXPECT_LT(want.size(), 1500u * 5);
    EXPECT_NE(r.out.find("pairs " + std::to_string(want.size())), std::string::npos) << r.out;
}

TEST(Cli, OverlapsOverTheLimitFailWithTheCount) {
    const std::string dir = bvhf_test::scratch_dir("cli-overlaps-limit");
    const Result full = run("overlaps boxes:800 --device cpu");
    ASSERT_EQ(full.code, 0) << full.out;
    const Result r = run("overlaps boxes:800 --device cpu --max-pairs 5 --out " + dir + "/p.npy");
    EXPECT_EQ(r.code, 4) << r.out;
    EXPECT_NE(r.out.find("exceed --max-pairs 5"), std::string::npos) << r.out;
    EXPECT_FALSE(std::filesystem::exists(dir + "/p.npy"));
    // The count reported over the limit is the full result's.
    std::istringstream lines(full.out);
    std::string line, count;
    while (std::getline(lines, line)) {
        if (line.rfind("pairs ", 0) == 0) count = line.substr(6);
    }
    ASSERT_FALSE(count.empty()) << full.out;
    EXPECT_NE(r.out.find(count + " pairs exceed"), std::string::npos) << r.out;
}

TEST(Cli, OverlapsOfAMeshDropAdjacentTriangles) {
    // A closed surface: every triangle touches its neighbours, so without --keep-adjacent the
    // procedural scene's pairs are far fewer than with it.
    const Result dropped = run("overlaps procedural:triangles=5000 --device cpu");
    const Result kept = run("overlaps procedural:triangles=5000 --device cpu --keep-adjacent --margin 0");
    ASSERT_EQ(dropped.code, 0) << dropped.out;
    ASSERT_EQ(kept.code, 0) << kept.out;
    EXPECT_NE(dropped.out.find("pairs sharing a vertex dropped"), std::string::npos) << dropped.out;
    auto count = [](const std::string& out) {
        const size_t at = out.find("\npairs ");
        return at == std::string::npos ? -1.0 : std::stod(out.substr(at + 7));
    };
    EXPECT_GT(count(kept.out), count(dropped.out));
    EXPECT_GE(count(dropped.out), 0);
}

TEST(Cli, OverlapsBadArgumentsSayWhy) {
    Result r = run("overlaps boxes:0 --device cpu");
    EXPECT_EQ(r.code, 1) << r.out;
    EXPECT_NE(r.out.find("boxes: the count"), std::string::npos) << r.out;
    r = run("overlaps boxes:100,density=3 --device cpu");
    EXPECT_EQ(r.code, 1) << r.out;
    EXPECT_NE(r.out.find("unknown key 'density'"), std::string::npos) << r.out;
    r = run("overlaps boxes:100 --device cpu --margin -1");
    EXPECT_EQ(r.code, 1) << r.out;
    EXPECT_NE(r.out.find("margin must be finite and >= 0"), std::string::npos) << r.out;
    r = run("overlaps boxes:100 --device cpu --margin abc");
    EXPECT_EQ(r.code, 2) << r.out;
    r = run("overlaps --device cpu");
    EXPECT_EQ(r.code, 2) << r.out;
}
