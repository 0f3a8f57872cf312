// The bvhforge command: outputs, exit codes and messages.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include "bvhforge/device.h"
#include "bvhforge/tools/scene.h"
#include "support/test_support.h"

namespace {

struct Result {
    int code;
    std::string out;  // stdout and stderr together
};

/// Runs a shell command line, stdout and stderr together.
Result run_shell(const std::string& cmd) {
    FILE* pipe = popen((cmd + " 2>&1").c_str(), "r");
    if (!pipe) return {-1, "popen failed"};
    std::string out;
    std::array<char, 4096> buf;
    size_t n;
    while ((n = fread(buf.data(), 1, buf.size(), pipe)) > 0) out.append(buf.data(), n);
    const int status = pclose(pipe);
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

/// Runs the bvhforge command with these arguments.
Result run(const std::string& args) { return run_shell(std::string(BVHF_CLI_PATH) + " " + args); }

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

// --timings names every stage once, in order, and its total is their sum (to the printed digits).
TEST(Cli, RenderTimingsListEveryStageAndSumThem) {
    const std::string dir = bvhf_test::scratch_dir("cli-timings");
    const Result r = run("render procedural:triangles=5000 --device cpu --width 64 --height 48 --timings --out " + dir);
    ASSERT_EQ(r.code, 0) << r.out;
    const size_t at = r.out.find("timings ");
    ASSERT_NE(at, std::string::npos) << r.out;
    std::istringstream line(r.out.substr(at, r.out.find('\n', at) - at));
    std::string word;
    double total = 0;
    line >> word >> total >> word;  // "timings", the total, "ms"
    EXPECT_EQ(word, "ms");
    std::vector<std::string> names;
    double sum = 0;
    std::string rest((std::istreambuf_iterator<char>(line)), std::istreambuf_iterator<char>());
    const size_t open = rest.find('['), close = rest.find(" ms]");
    ASSERT_TRUE(open != std::string::npos && close != std::string::npos) << rest;
    std::istringstream stages(rest.substr(open + 1, close - open - 1));
    std::string entry;
    while (std::getline(stages, entry, ',')) {
        std::istringstream e(entry);
        std::string name;
        double ms = -1;
        e >> name >> ms;
        EXPECT_GE(ms, 0.0) << entry;
        names.push_back(name);
        sum += ms;
    }
    EXPECT_EQ(names, (std::vector<std::string>{"options", "load", "device", "build", "stats", "frame", "outputs"}));
    EXPECT_NEAR(total, sum, 0.1 + 0.001 * names.size()) << r.out;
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

TEST(Cli, BenchQualityReportComparesWithTheSweepSahTree) {
    Result r = run("bench procedural:triangles=6000 --device cpu --builds 1 --frames 1 --width 32 --height 24 --quality");
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("as BVH4"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("relative to the full-sweep SAH tree"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("SAH xref"), std::string::npos) << r.out;
    // The reference row (the last: lbvh, hploc, sah, sweep) is relative to itself: exactly 1.000
    // in both SAH columns and in the frame's.
    const auto last_row = [](const std::string& out) {
        const size_t at = out.rfind("\nprocedural");
        return at == std::string::npos ? std::string() : out.substr(at, out.find('\n', at + 1) - at);
    };
    std::string last = last_row(r.out);
    EXPECT_NE(last.find(" sweep "), std::string::npos) << r.out;
    EXPECT_NE(last.find("1.000     1.000"), std::string::npos) << last;
    // Without the sweep tree, the binned one is the reference.
    r = run("bench procedural:triangles=6000 --device cpu --builder lbvh,sah --builds 1 --frames 1 --width 32 --height 24 "
            "--quality");
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("relative to the binned-SAH tree"), std::string::npos) << r.out;
    last = last_row(r.out);
    EXPECT_NE(last.find(" sah "), std::string::npos) << r.out;
    EXPECT_NE(last.find("1.000     1.000"), std::string::npos) << last;
}

TEST(Cli, TrbvhBuildersRestructureOnlyTheirOwnRows) {
    const std::string dir = bvhf_test::scratch_dir("cli-trbvh");
    Result r = run("bench procedural:triangles=6000 --device cpu --builder lbvh,lbvh+trbvh --treelet-rounds 2 --builds 1"
                   " --frames 0 --json " + dir + "/b.json");
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find(" treelet "), std::string::npos) << r.out;  // the phase of the +trbvh row
    // The row without "+trbvh" has no treelet phase: "treelet" appears in one phases line only.
    size_t phases_with = 0;
    for (size_t at = r.out.find("phases (median ms)"); at != std::string::npos; at = r.out.find("phases (median ms)", at + 1)) {
        if (r.out.substr(at, r.out.find('\n', at) - at).find(" treelet ") != std::string::npos) ++phases_with;
    }
    EXPECT_EQ(phases_with, 1u) << r.out;
    EXPECT_NE(read_all(dir + "/b.json").find("\"builder\": \"lbvh+trbvh\""), std::string::npos);
    r = run("render procedural:triangles=3000 --device cpu --treelet-rounds 3 --width 40 --height 30 --out " + dir);
    EXPECT_EQ(r.code, 0) << r.out;
    EXPECT_EQ(run("render --treelet-rounds 9 --device cpu").code, 2);
    EXPECT_EQ(run("render --builder foo+trbvh --device cpu").code, 2);
}

TEST(Cli, SplitBuildersSplitOnlyTheirOwnRows) {
    const std::string dir = bvhf_test::scratch_dir("cli-split");
    Result r = run("bench procedural:triangles=6000 --device cpu --builder lbvh,lbvh+trbvh+split,hploc+split"
                   " --split-budget 0.5 --builds 1 --frames 0 --json " + dir + "/b.json");
    ASSERT_EQ(r.code, 0) << r.out;
    // The two "+split" rows have a split phase and a line of their references; the plain row neither.
    size_t phases_with = 0, lines = 0;
    for (size_t at = r.out.find("phases (median ms)"); at != std::string::npos; at = r.out.find("phases (median ms)", at + 1)) {
        if (r.out.substr(at, r.out.find('\n', at) - at).find(" split ") != std::string::npos) ++phases_with;
    }
    for (size_t at = r.out.find("triangle splitting (budget 0.50)"); at != std::string::npos;
         at = r.out.find("triangle splitting (budget 0.50)", at + 1)) {
        ++lines;
    }
    EXPECT_EQ(phases_with, 2u) << r.out;
    EXPECT_EQ(lines, 2u) << r.out;
    const std::string json = read_all(dir + "/b.json");
    EXPECT_NE(json.find("\"builder\": \"lbvh+trbvh+split\""), std::string::npos) << json;
    EXPECT_NE(json.find("\"split_budget\": 0.5"), std::string::npos) << json;
    r = run("render procedural:triangles=3000 --device cpu --builder lbvh --split-budget 0.3 --width 40 --height 30 --out " + dir);
    EXPECT_EQ(r.code, 0) << r.out;
    for (const char* bad : {"--split-budget 5", "--split-budget -1", "--split-budget nan", "--split-budget 0.3x"}) {
        EXPECT_EQ(run(std::string("render --device cpu ") + bad).code, 2) << bad;
    }
    EXPECT_EQ(run("render --builder foo+split --device cpu").code, 2);
}

TEST(Cli, ProgressiveDenoisedAndBoundedAoRenderAndBench) {
    const std::string dir = bvhf_test::scratch_dir("cli-ao");
    Result r = run("render procedural:triangles=3000 --device cpu --width 48 --height 32 --spp 24 --denoise --ao-radius 0.5"
                   " --out " + dir);
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("spp       24 samples per pixel"), std::string::npos) << r.out;
    for (const char* file : {"ao.png", "ao.npy", "ao_noisy.png", "ao_noisy.npy", "ao_variance.npy", "face_ids.npy"}) {
        EXPECT_TRUE(std::filesystem::exists(dir + "/" + file)) << file;
    }
    EXPECT_NE(read_all(dir + "/ao.npy"), read_all(dir + "/ao_noisy.npy")) << "the denoised AO is the noisy AO";
    r = run("bench procedural:triangles=3000 --device cpu --builder lbvh --builds 1 --frames 2 --width 48 --height 32"
            " --denoise --ao-radius 0.5 --json " + dir + "/b.json");
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("radius 0.5: frame"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("% of the frame)"), std::string::npos) << r.out;
    const std::string json = read_all(dir + "/b.json");
    for (const char* key : {"\"denoise_ms\"", "\"radius_mean_ao\"", "\"ao_radius\": 0.5"}) {
        EXPECT_NE(json.find(key), std::string::npos) << key << "\n" << json;
    }
    for (const char* bad : {"--spp 0", "--ao-radius 0", "--ao-radius -1", "--ao-radius nan", "--ao-samples 0 --denoise",
                            "--ao-samples 70000"}) {
        EXPECT_EQ(run(std::string("render --device cpu ") + bad).code, 2) << bad;
    }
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
    // Names the options do not know are usage errors too, whichever option they belong to.
    EXPECT_EQ(run("render --builder foo --device cpu").code, 2);
    EXPECT_EQ(run("render --device gpu").code, 2);
    EXPECT_EQ(run("render --morton 31 --device cpu").code, 2);
    EXPECT_EQ(run("render --test exact --device cpu").code, 2);
    EXPECT_EQ(run("render --hploc-kernel fast --device cpu").code, 2);
    EXPECT_EQ(run("render --out '' --device cpu").code, 2);
    EXPECT_EQ(run("overlaps boxes:100 --device cpu --json ''").code, 2);
    // A negative count is not "unlimited".
    const Result negative = run("overlaps boxes:100 --device cpu --max-pairs -1");
    EXPECT_EQ(negative.code, 2) << negative.out;
    EXPECT_NE(negative.out.find("--max-pairs must be an integer"), std::string::npos) << negative.out;
    EXPECT_EQ(run("render --width ' 64' --device cpu").code, 2);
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
    EXPECT_NE(r.out.find("more pairs than --max-pairs 5"), std::string::npos) << r.out;
    EXPECT_FALSE(std::filesystem::exists(dir + "/p.npy"));
    // The count reported over the limit is a lower bound: above the limit, at most the full count.
    const auto number_after = [](const std::string& out, const std::string& key) {
        const size_t at = out.find(key);
        return at == std::string::npos ? -1.0 : std::stod(out.substr(at + key.size()));
    };
    const double all = number_after(full.out, "\npairs ");
    const double found = number_after(r.out, "(at least ");
    EXPECT_GT(found, 5) << r.out;
    EXPECT_LE(found, all) << r.out;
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

namespace {

/// The files in a folder (names only), to see that nothing partial or temporary was left.
std::vector<std::string> files_in(const std::string& dir) {
    std::vector<std::string> names;
    for (const auto& e : std::filesystem::directory_iterator(dir)) names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
}

bool built_with_asan() {
#if defined(__SANITIZE_ADDRESS__)
    return true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
    return true;
#endif
#endif
    return false;
}

}  // namespace

TEST(Cli, TheHelpListsTheExitCodesAndLimits) {
    const Result r = run("--help");
    ASSERT_EQ(r.code, 0);
    for (const char* line : {"exit codes:", "  3  an output could not be written", "  5  out of memory",
                             "  70 internal error", "+-2^40"}) {
        EXPECT_NE(r.out.find(line), std::string::npos) << line;
    }
}

TEST(Cli, BadOutputPathsFailBeforeAnyWork) {
    const std::string dir = bvhf_test::scratch_dir("cli-bad-out");
    bvhf_test::write_file(dir + "/a-file", "x");
    struct Case {
        std::string args, says;
    };
    const Case cases[] = {
        {"render procedural:triangles=2000 --device cpu --out " + dir + "/a-file", "is a file, not a folder"},
        {"render procedural:triangles=2000 --device cpu --out /sys/bvhforge-out", "cannot create files in /sys"},
        {"render procedural:triangles=2000 --device cpu --out " + dir + "/a-file/sub", "a-file is a file"},
        {"render procedural:triangles=2000 --device cpu --out " + dir + " --save-camera " + dir, "is a folder"},
        {"render procedural:triangles=2000 --device cpu --out " + dir + " --save-camera /nonexistent/c.xml", "does not exist"},
        {"bench procedural:triangles=2000 --device cpu --json /sys/b.json", "cannot create files in /sys"},
        {"overlaps boxes:100 --device cpu --out " + dir + "/missing/p.npy", "does not exist"},
        {"overlaps boxes:100 --device cpu --json " + dir, "is a folder"},
    };
    for (const Case& c : cases) {
        const Result r = run(c.args);
        EXPECT_EQ(r.code, 3) << c.args << "\n" << r.out;
        EXPECT_NE(r.out.find(c.says), std::string::npos) << c.args << "\n" << r.out;
        // Found before the scene was loaded or anything built.
        EXPECT_EQ(r.out.find("build"), std::string::npos) << c.args << "\n" << r.out;
    }
    // The system's reason is in the message.
    const Result r = run("bench procedural:triangles=2000 --device cpu --json /sys/b.json");
    EXPECT_TRUE(r.out.find("Permission denied") != std::string::npos ||
                r.out.find("Read-only file system") != std::string::npos) << r.out;
    EXPECT_EQ(files_in(dir), std::vector<std::string>{"a-file"});
    // A run that fails after the check (a bad scene) leaves no empty output folder behind.
    const Result bad = run("render " + dir + "/missing.obj --device cpu --out " + dir + "/new/out");
    EXPECT_EQ(bad.code, 1) << bad.out;
    EXPECT_FALSE(std::filesystem::exists(dir + "/new")) << bad.out;
}

TEST(Cli, AFullDiskLeavesNoPartialOutputs) {
    // A file-size limit makes every write past 64 KiB fail (EFBIG once SIGXFSZ is ignored), as a
    // full disk would: the 256 x 256 frame's .npy files need 256 KiB each.
    const std::string dir = bvhf_test::scratch_dir("cli-full-disk");
    const Result r = run_shell("sh -c \"trap '' XFSZ; ulimit -f 64; exec " + std::string(BVHF_CLI_PATH) +
                               " render procedural:triangles=3000 --device cpu --width 256 --height 256 --ao-samples 1 "
                               "--out " + dir + "\"");
    EXPECT_EQ(r.code, 3) << r.out;
    EXPECT_NE(r.out.find("File too large"), std::string::npos) << r.out;
    // None of the four files, and no temporary file, is left.
    EXPECT_TRUE(files_in(dir).empty()) << r.out;
}

TEST(Cli, OutputsReplaceEarlierOnesWhole) {
    const std::string dir = bvhf_test::scratch_dir("cli-replace");
    ASSERT_EQ(run("render procedural:triangles=2000 --device cpu --width 32 --height 16 --out " + dir).code, 0);
    ASSERT_EQ(run("render procedural:triangles=2000 --device cpu --width 16 --height 8 --out " + dir).code, 0);
    EXPECT_EQ(read_all(dir + "/face_ids.npy").size(), 128u + 16 * 8 * 4);
    EXPECT_EQ(files_in(dir), (std::vector<std::string>{"ao.npy", "ao.png", "face_ids.npy", "face_ids.png"}));
    // A new file gets the usual permissions (not mkstemp's 0600).
    const auto perms = std::filesystem::status(dir + "/ao.png").permissions();
    EXPECT_NE(perms & std::filesystem::perms::others_read, std::filesystem::perms::none);
}

TEST(Cli, AViewportAMillionPixelsWideWritesItsPngs) {
    // libpng's default limit is 10^6 pixels a side; the camera allows 2^20.
    const std::string dir = bvhf_test::scratch_dir("cli-wide");
    bvhf_test::write_file(dir + "/wide.xml",
                          "<!DOCTYPE ViewState>\n<project>\n <VCGCamera FocalMm=\"30\" PixelSizeMm=\"0.0369161 0.0369161\" "
                          "CenterPx=\"524288 0.5\" ViewportPx=\"1048576 1\" TranslationVector=\"0 -2 -40 1\" "
                          "RotationMatrix=\"1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\"/>\n</project>\n");
    const Result r = run("render procedural:triangles=2000 --device cpu --camera " + dir + "/wide.xml --ao-samples 1 --out " + dir);
    ASSERT_EQ(r.code, 0) << r.out;
    const std::string png = read_all(dir + "/face_ids.png");
    ASSERT_GT(png.size(), 24u);
    // The IHDR chunk: width and height, big-endian, at bytes 16 and 20.
    const auto be32 = [&](size_t at) {
        return uint32_t(uint8_t(png[at])) << 24 | uint32_t(uint8_t(png[at + 1])) << 16 | uint32_t(uint8_t(png[at + 2])) << 8 |
               uint32_t(uint8_t(png[at + 3]));
    };
    EXPECT_EQ(be32(16), 1048576u);
    EXPECT_EQ(be32(20), 1u);
}

TEST(Cli, OverlapsMaxPairsBoundsTheMemoryItHolds) {
    if (built_with_asan()) GTEST_SKIP() << "an address-space limit and AddressSanitizer's shadow memory do not mix";
    // 20,000 boxes with a margin that joins every pair: 2 * 10^8 pairs, 1.6 GB to hold them all,
    // under a 1.2 GB address-space limit. With --max-pairs the query stops at the limit and says so;
    // without it, running out of memory is a clear error (exit 5), not an abort.
    const std::string limited = "ulimit -v 1200000; exec " + std::string(BVHF_CLI_PATH) + " overlaps boxes:20000 --device cpu --margin 10 ";
    const Result bounded = run_shell("sh -c '" + limited + "--max-pairs 1000'");
    EXPECT_EQ(bounded.code, 4) << bounded.out;
    EXPECT_NE(bounded.out.find("more pairs than --max-pairs 1000"), std::string::npos) << bounded.out;
    const Result unbounded = run_shell("sh -c '" + limited + "'");
    EXPECT_EQ(unbounded.code, 5) << unbounded.out;
    EXPECT_NE(unbounded.out.find("out of host memory holding"), std::string::npos) << unbounded.out;
}
