// No input may crash the loaders or slip through as an invalid mesh: cut and mutated versions of
// valid files either load to a mesh that validate_mesh accepts or throw bvhforge::Error naming
// the file. (Run under AddressSanitizer, this also checks every read is in bounds.)
#include <gtest/gtest.h>

#include <random>
#include <string>
#include <vector>

#include "bvhforge/error.h"
#include "bvhforge/mesh.h"
#include "io/io_test_helpers.h"
#include "io/pyramid.h"
#include "support/test_support.h"

namespace {

using namespace bvhf_test::io;

const std::string kObj =
    "# pyramid\r\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 0.5 1.25\nvt 0 0\nvn 0 0 1\n"
    "f 1/1 2/1/1 3//1 4\nf -5 -4 -1\nf 2 3 5\nf 3\t4 5 # side\nf 4 1 5";

/// Outcome of loading one candidate file: "" when it behaved, else what went wrong.
std::string check_load(const std::string& path) {
    try {
        const bvhforge::Mesh mesh = bvhforge::load_mesh(path);
        bvhforge::validate_mesh(mesh);  // a loaded mesh must be usable
        return "";
    } catch (const bvhforge::Error& e) {
        const std::string message = e.what();
        if (message.find(path) == std::string::npos) return "message lacks the path: " + message;
        return "";
    }
}

std::vector<std::pair<std::string, std::string>> base_files() {
    std::vector<std::pair<std::string, std::string>> files = {{"pyramid.obj", kObj}};
    for (const char* format : kFormats) {
        files.push_back({std::string(format) + ".ply", pyramid_ply(Layout{format, "float", "uchar", "int", false})});
        files.push_back({std::string(format) + "-extras.ply", pyramid_ply(Layout{format, "double", "ushort", "uint", true})});
    }
    return files;
}

TEST(Robustness, EveryCutOfABinaryPlyIsAnError) {
    const std::string dir = bvhf_test::scratch_dir("cut");
    for (const char* format : {"binary_little_endian", "binary_big_endian"}) {
        const std::string whole = pyramid_ply(Layout{format, "float", "ushort", "int", true});
        for (size_t n = 0; n < whole.size(); ++n) {
            SCOPED_TRACE(std::string(format) + " cut at " + std::to_string(n));
            bvhf_test::write_file(dir + "/cut.ply", whole.substr(0, n));
            expect_load_error(dir + "/cut.ply", {});
        }
    }
}

TEST(Robustness, EveryCutOfATextFileLoadsOrFails) {
    const std::string dir = bvhf_test::scratch_dir("cut");
    for (const auto& [name, whole] : base_files()) {
        for (size_t n = 0; n <= whole.size(); ++n) {
            const std::string path = dir + "/" + name;
            bvhf_test::write_file(path, whole.substr(0, n));
            EXPECT_EQ(check_load(path), "") << name << " cut at " << n;
        }
    }
}

// Random byte edits, biased towards characters that change meaning (digits, signs, blanks,
// newlines, 0xff), plus inserted and deleted bytes.
TEST(Robustness, MutatedFilesLoadOrFail) {
    const std::string dir = bvhf_test::scratch_dir("mutate");
    const char kInteresting[] = {'0', '1', '9', '-', '+', '.', 'e', ' ', '\n', '\r', '/', '#', '\0', '\x7f', '\x80', '\xff'};
    std::mt19937 rng(20240601);
    int loaded = 0, failed = 0;
    for (const auto& [name, base] : base_files()) {
        for (int round = 0; round < 1500; ++round) {
            std::string bytes = base;
            const int edits = 1 + static_cast<int>(rng() % 4);
            for (int e = 0; e < edits && !bytes.empty(); ++e) {
                const size_t at = rng() % bytes.size();
                const char c = (rng() % 2) ? kInteresting[rng() % sizeof kInteresting] : static_cast<char>(rng() & 0xff);
                switch (rng() % 4) {
                    case 0: bytes.insert(bytes.begin() + static_cast<std::ptrdiff_t>(at), c); break;
                    case 1: bytes.erase(at, 1); break;
                    default: bytes[at] = c; break;
                }
            }
            const std::string path = dir + "/" + name;
            bvhf_test::write_file(path, bytes);
            const std::string outcome = check_load(path);
            ASSERT_EQ(outcome, "") << name << " round " << round;
            try {
                bvhforge::load_mesh(path);
                ++loaded;
            } catch (const bvhforge::Error&) {
                ++failed;
            }
        }
    }
    // Both outcomes must occur, or the mutations test nothing.
    EXPECT_GT(loaded, 100);
    EXPECT_GT(failed, 100);
}

}  // namespace
