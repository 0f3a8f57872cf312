// The malformed corpus: each file must make load_mesh throw bvhforge::Error whose message names
// the file and says where and what (line or element index and a key phrase).
#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "bvhforge/mesh.h"
#include "io/io_test_helpers.h"
#include "io/malformed_corpus.h"
#include "support/test_support.h"

namespace {

using namespace bvhf_test::io;

class MalformedTest : public ::testing::TestWithParam<BadFile> {};

TEST_P(MalformedTest, ThrowsErrorNamingFileAndPlace) {
    const BadFile& c = GetParam();
    const std::string path = bvhf_test::scratch_dir("bad") + "/" + c.file;
    switch (c.kind) {
        case Kind::Plain: bvhf_test::write_file(path, c.bytes()); break;
        case Kind::Gzip: write_gzip_file(path, c.bytes()); break;
        case Kind::TruncatedGzip: {
            write_gzip_file(path, c.bytes());
            const std::string whole = read_raw(path);
            ASSERT_GT(whole.size(), 100u);
            bvhf_test::write_file(path, whole.substr(0, whole.size() / 2));
            break;
        }
        case Kind::Directory: std::filesystem::create_directories(path); break;
        case Kind::Missing: break;
    }
    expect_load_error(path, c.parts);
}

INSTANTIATE_TEST_SUITE_P(Corpus, MalformedTest, ::testing::ValuesIn(corpus()),
                         [](const ::testing::TestParamInfo<BadFile>& info) { return info.param.name; });

TEST(MalformedGzip, EveryCutOfTheStreamIsAnError) {
    const std::string dir = bvhf_test::scratch_dir("gzcut");
    const std::string whole_path = dir + "/whole.ply.gz";
    write_gzip_file(whole_path, binary_fan(50, 60));
    const std::string whole = read_raw(whole_path);
    ASSERT_NO_THROW(bvhforge::load_mesh(whole_path));
    for (size_t n = 1; n < whole.size(); ++n) {  // includes cuts in the header and the CRC trailer
        const std::string path = dir + "/cut-" + std::to_string(n) + ".ply.gz";
        bvhf_test::write_file(path, whole.substr(0, n));
        SCOPED_TRACE("cut at " + std::to_string(n) + " of " + std::to_string(whole.size()));
        expect_load_error(path, {n >= 10 ? "truncated gzip stream" : ""});
    }
}

}  // namespace
