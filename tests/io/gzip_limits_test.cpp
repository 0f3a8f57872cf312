// Compressed input: the format is judged on the first inflated bytes, the inflated size is capped
// (LoadOptions, the CLI's --max-decompressed), running out of memory is an OutOfMemory naming
// the file, and multi-member streams and trailing bytes are handled as gzip defines them.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>
#include <zlib.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "bvhforge/mesh.h"
#include "io/io_test_helpers.h"
#include "io/mesh_formats.h"
#include "support/test_support.h"

#if defined(__SANITIZE_ADDRESS__)
#define BVHF_TEST_UNDER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define BVHF_TEST_UNDER_ASAN 1
#endif
#endif

namespace {

using bvhforge::LoadOptions;
using namespace bvhf_test::io;

const std::string kObjTriangle = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";

/// Writes a gzip file of `head` then `filler` up to `total` bytes, deflated as it goes, so that a
/// gigabyte of content never sits in memory.
void write_gzip_bomb(const std::string& path, const std::string& head, char filler, uint64_t total) {
    z_stream z{};
    ASSERT_EQ(deflateInit2(&z, 1, Z_DEFLATED, 16 + MAX_WBITS, 8, Z_DEFAULT_STRATEGY), Z_OK);
    std::ofstream out(path, std::ios::binary);
    std::string chunk(1 << 20, filler), compressed(1 << 16, '\0');
    uint64_t written = 0;
    bool first = true;
    int flush = Z_NO_FLUSH;
    while (flush != Z_FINISH) {
        std::string piece = first ? head : std::string();
        first = false;
        const uint64_t room = total - written - piece.size();
        piece.append(chunk, 0, static_cast<size_t>(std::min<uint64_t>(room, chunk.size())));
        written += piece.size();
        flush = written >= total ? Z_FINISH : Z_NO_FLUSH;
        z.next_in = reinterpret_cast<Bytef*>(piece.data());
        z.avail_in = static_cast<uInt>(piece.size());
        do {
            z.next_out = reinterpret_cast<Bytef*>(compressed.data());
            z.avail_out = static_cast<uInt>(compressed.size());
            deflate(&z, flush);
            out.write(compressed.data(), static_cast<std::streamsize>(compressed.size() - z.avail_out));
        } while (z.avail_out == 0);
    }
    deflateEnd(&z);
    ASSERT_TRUE(out.good()) << path;
}

/// The size of the process's address space now, for capping it a little above.
uint64_t address_space_bytes() {
    std::ifstream statm("/proc/self/statm");
    uint64_t pages = 0;
    statm >> pages;
    return pages * static_cast<uint64_t>(sysconf(_SC_PAGESIZE));
}

/// In a death-test child: caps the address space 192 MiB above its current size, loads the file
/// and exits 0 when the outcome has `expected` in its message (printing it), else 1.
[[noreturn]] void load_with_little_memory(const std::string& path, const LoadOptions& options, const std::string& expected,
                                          bool expect_out_of_memory) {
    const rlim_t cap = address_space_bytes() + (192ull << 20);
    const rlimit limit{cap, cap};
    if (setrlimit(RLIMIT_AS, &limit) != 0) std::_Exit(2);
    std::string outcome;
    bool was_oom = false;
    try {
        bvhforge::load_mesh(path, options);
        outcome = "loaded";
    } catch (const bvhforge::OutOfMemory& e) {
        outcome = e.what();
        was_oom = true;
    } catch (const bvhforge::Error& e) {
        outcome = e.what();
    } catch (const std::bad_alloc&) {
        outcome = "std::bad_alloc escaped";
    }
    std::fprintf(stderr, "outcome: %s\n", outcome.c_str());
    const bool ok = outcome.find(path) != std::string::npos && outcome.find(expected) != std::string::npos &&
                    was_oom == expect_out_of_memory;
    std::_Exit(ok ? 0 : 1);
}

class GzipLimitsTest : public ::testing::Test {
protected:
    std::string dir_ = bvhf_test::scratch_dir("gzip-limits");
};

TEST_F(GzipLimitsTest, DefaultLimitIsFourGiB) { EXPECT_EQ(LoadOptions{}.max_decompressed_bytes, 4ull << 30); }

// The hostile tester's bomb: garbage inflating to a gigabyte, refused as "unknown mesh format"
// after 64 KiB; inflating it whole first took all the memory granted here.
TEST_F(GzipLimitsTest, FormatIsJudgedBeforeTheRestIsInflated) {
#ifdef BVHF_TEST_UNDER_ASAN
    GTEST_SKIP() << "address-space caps and AddressSanitizer's shadow memory do not mix";
#else
    const std::string path = dir_ + "/bomb.bin.gz";
    write_gzip_bomb(path, "\x07garbage", 'x', 1ull << 30);
    ASSERT_LT(std::filesystem::file_size(path), 8u << 20);
    GTEST_FLAG_SET(death_test_style, "threadsafe");
    EXPECT_EXIT(load_with_little_memory(path, LoadOptions{8ull << 30}, "unknown mesh format", false),
                ::testing::ExitedWithCode(0), "unknown mesh format");
#endif
}

TEST_F(GzipLimitsTest, FormatErrorComesBeforeTheSizeLimit) {
    const std::string path = dir_ + "/garbage.gz";
    write_gzip_bomb(path, "hello world\n", 'x', 8u << 20);
    expect_load_error_with(path, LoadOptions{1u << 20}, {"unknown mesh format"});
}

// An OBJ by name passes the sniff; a gigabyte of comment then runs out of the memory granted.
TEST_F(GzipLimitsTest, RunningOutOfMemoryWhileInflatingIsOutOfMemoryNamingTheFile) {
#ifdef BVHF_TEST_UNDER_ASAN
    GTEST_SKIP() << "address-space caps and AddressSanitizer's shadow memory do not mix";
#else
    const std::string path = dir_ + "/comment.obj.gz";
    write_gzip_bomb(path, "# ", 'a', 1ull << 30);
    GTEST_FLAG_SET(death_test_style, "threadsafe");
    EXPECT_EXIT(load_with_little_memory(path, LoadOptions{8ull << 30}, "out of memory inflating after", true),
                ::testing::ExitedWithCode(0), "out of memory inflating after [0-9.]+ MiB");
#endif
}

TEST_F(GzipLimitsTest, LimitIsExactAndNamesFileLimitAndOption) {
    std::string obj = kObjTriangle;
    while (obj.size() < 200000) obj += "# padding padding padding padding padding padding padding\n";
    const std::string path = dir_ + "/padded.obj.gz";
    write_gzip_file(path, obj);
    expect_mesh(bvhforge::load_mesh(path, LoadOptions{obj.size()}), {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 2}});
    expect_load_error_with(path, LoadOptions{obj.size() - 1},
                           {"inflates to more than", "--max-decompressed", "LoadOptions::max_decompressed_bytes"});
    expect_load_error_with(path, LoadOptions{100u << 10}, {"inflates to more than 100 KiB", "--max-decompressed"});
}

TEST_F(GzipLimitsTest, PlainFilesAreNotBoundByTheDecompressedLimit) {
    std::string obj = kObjTriangle;
    while (obj.size() < 200000) obj += "# padding\n";
    const std::string path = dir_ + "/plain.obj";
    bvhf_test::write_file(path, obj);
    EXPECT_EQ(bvhforge::load_mesh(path, LoadOptions{1024}).triangles.size(), 1u);
}

TEST_F(GzipLimitsTest, ConcatenatedMembersAreOneStream) {
    const std::string a = dir_ + "/a.gz", b = dir_ + "/b.gz";
    write_gzip_file(a, "v 0 0 0\nv 1 0 0\n");
    write_gzip_file(b, "v 0 1 0\nf 1 2 3\n");
    const std::string both = read_raw(a) + read_raw(b);
    const std::string path = dir_ + "/both.obj.gz";
    bvhf_test::write_file(path, both);
    expect_mesh(bvhforge::load_mesh(path), {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 2}});
    bvhf_test::write_file(path, both + std::string(512, '\0'));  // tape padding
    expect_mesh(bvhforge::load_mesh(path), {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 2}});
}

TEST_F(GzipLimitsTest, DataAfterTheStreamIsAnError) {
    const std::string path = dir_ + "/tail.obj.gz";
    write_gzip_file(path, kObjTriangle);
    const std::string whole = read_raw(path);
    bvhf_test::write_file(path, whole + "trailing text");
    expect_load_error(path, {"unexpected data after the end of the gzip stream"});
    bvhf_test::write_file(path, whole + std::string(10, '\0') + "x");
    expect_load_error(path, {"unexpected data after the end of the gzip stream"});
}

TEST_F(GzipLimitsTest, LoadingFromMemoryMatchesLoadingTheFile) {
    const std::string path = dir_ + "/same.obj.gz";
    write_gzip_file(path, kObjTriangle);
    for (const std::string& bytes : {read_raw(path), kObjTriangle}) {
        const bvhforge::Mesh mesh = bvhforge::io::load_mesh_from_memory(bytes, path);
        expect_mesh(mesh, {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 2}});
        EXPECT_EQ(mesh.name, path);
    }
}

// The command passes --max-decompressed to the loader (skips where the command is not built).
TEST_F(GzipLimitsTest, CommandLineOptionSetsTheLimit) {
    if (!std::filesystem::exists(BVHF_CLI_PATH)) GTEST_SKIP() << "the bvhforge command is not built: " << BVHF_CLI_PATH;
    std::string obj = kObjTriangle;
    while (obj.size() < (2u << 20)) obj += "# padding padding padding padding padding padding padding\n";
    const std::string path = dir_ + "/two-mib.obj.gz";
    write_gzip_file(path, obj);
    const auto run = [](const std::string& args) {
        const std::string cmd = std::string(BVHF_CLI_PATH) + " " + args + " 2>&1";
        FILE* pipe = popen(cmd.c_str(), "r");
        std::string out;
        std::array<char, 4096> buf;
        size_t n;
        while (pipe && (n = fread(buf.data(), 1, buf.size(), pipe)) > 0) out.append(buf.data(), n);
        const int status = pipe ? pclose(pipe) : -1;
        return std::make_pair(WIFEXITED(status) ? WEXITSTATUS(status) : -1, out);
    };
    auto [code, out] = run("info " + path + " --max-decompressed 1M");
    EXPECT_EQ(code, 1) << out;
    EXPECT_NE(out.find(path), std::string::npos) << out;
    EXPECT_NE(out.find("inflates to more than 1 MiB"), std::string::npos) << out;
    EXPECT_NE(out.find("--max-decompressed"), std::string::npos) << out;
    for (const char* size : {"4M", "2.5M", "4MiB", "3000000"}) {
        std::tie(code, out) = run("info " + path + " --max-decompressed " + size);
        EXPECT_EQ(code, 0) << size << ": " << out;
    }
    for (const char* size : {"1X", "M", "-1G", "1.5", "0", "4G4"}) {
        std::tie(code, out) = run("info " + path + " --max-decompressed " + size);
        EXPECT_EQ(code, 2) << size << ": " << out;
        EXPECT_NE(out.find("--max-decompressed must be a size"), std::string::npos) << size << ": " << out;
    }
}

}  // namespace
