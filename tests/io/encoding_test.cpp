// Byte-order marks, wide encodings, line ends and stray bytes: a text mesh either loads to exactly
// the geometry it spells, or fails naming the file; no statement may vanish without a word.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "bvhforge/mesh.h"
#include "io/io_test_helpers.h"
#include "support/test_support.h"

namespace {

using bvhforge::TriangleIndices;
using bvhforge::Vec3;
using namespace bvhf_test::io;
using namespace std::string_literals;

const std::vector<Vec3> kTriangle = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
const std::vector<TriangleIndices> kOneTriangle = {{0, 1, 2}};
const std::string kObjTriangle = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
const std::string kPlyTriangle =
    "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
    "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";

/// ASCII text as UTF-16 (little or big endian) or UTF-32 little endian, optionally with a BOM.
std::string widen(const std::string& ascii, int width, bool big_endian, bool bom) {
    std::string out;
    auto unit = [&](char c) {
        std::string u(static_cast<size_t>(width), '\0');
        u[big_endian ? u.size() - 1 : 0] = c;
        out += u;
    };
    if (bom) {
        if (width == 2) out += big_endian ? "\xFE\xFF"s : "\xFF\xFE"s;
        else out += big_endian ? "\0\0\xFE\xFF"s : "\xFF\xFE\0\0"s;
    }
    for (char c : ascii) unit(c);
    return out;
}

class EncodingTest : public ::testing::Test {
protected:
    std::string write(const std::string& name, const std::string& bytes) {
        const std::string path = dir_ + "/" + name;
        bvhf_test::write_file(path, bytes);
        return path;
    }
    std::string dir_ = bvhf_test::scratch_dir("encoding");
};

// The hostile tester's file: the BOM glued to the first "v" made it an unknown statement, every
// index shifted by one and the load still succeeded.
TEST_F(EncodingTest, Utf8BomBeforeObjIsSkipped) {
    const std::string obj = "\xEF\xBB\xBF" "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 5 5 5\nf 1 2 3\n";
    expect_mesh(bvhforge::load_mesh(write("bom.obj", obj)), {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {5, 5, 5}}, kOneTriangle);
    // Without the .obj name the content must still be recognised.
    expect_mesh(bvhforge::load_mesh(write("bom.mesh", obj)), {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {5, 5, 5}}, kOneTriangle);
}

TEST_F(EncodingTest, Utf8BomBeforePlyIsSkipped) {
    expect_mesh(bvhforge::load_mesh(write("bom.ply", "\xEF\xBB\xBF" + kPlyTriangle)), kTriangle, kOneTriangle);
}

TEST_F(EncodingTest, Utf8BomBeforeGzippedObjIsSkipped) {
    const std::string path = dir_ + "/bom.obj.gz";
    write_gzip_file(path, "\xEF\xBB\xBF" + kObjTriangle);
    expect_mesh(bvhforge::load_mesh(path), kTriangle, kOneTriangle);
}

TEST_F(EncodingTest, WideEncodingsAreRefusedByName) {
    struct Case {
        std::string name;
        int width;
        bool big, bom;
    };
    const std::vector<Case> cases = {{"utf16le-bom", 2, false, true}, {"utf16be-bom", 2, true, true},
                                     {"utf16le", 2, false, false},    {"utf16be", 2, true, false},
                                     {"utf32le-bom", 4, false, true}, {"utf32be", 4, true, false}};
    for (const Case& c : cases) {
        const std::string encoding = c.width == 2 ? "UTF-16" : "UTF-32";
        for (const std::string ext : {".obj", ".ply", ".txt"}) {
            SCOPED_TRACE(c.name + ext);
            const std::string text = ext == ".ply" ? kPlyTriangle : kObjTriangle;
            expect_load_error(write(c.name + ext, widen(text, c.width, c.big, c.bom)),
                              {encoding + " text is not supported; save as UTF-8/ASCII"});
        }
    }
    const std::string gz = dir_ + "/utf16.obj.gz";
    write_gzip_file(gz, widen(kObjTriangle, 2, false, true));
    expect_load_error(gz, {"UTF-16 text is not supported"});
}

// A NUL, a stray BOM (two files concatenated) or a non-breaking space before "v" used to make the
// line an unknown statement, skipped: here the fourth vertex would have vanished.
TEST_F(EncodingTest, StrayBytesBeforeAKeywordAreAnError) {
    const std::vector<std::pair<std::string, std::string>> junk = {
        {"nul", "\0"s}, {"bom", "\xEF\xBB\xBF"s}, {"nbsp", "\xC2\xA0"s}, {"bell", "\x07"s}, {"dot", "."s}};
    for (const auto& [name, bytes] : junk) {
        SCOPED_TRACE(name);
        const std::string obj = kObjTriangle + bytes + "v 5 5 5\nf 1 2 4\n";
        expect_load_error(write(name + ".obj", obj), {":5:", "not an OBJ keyword"});
    }
}

TEST_F(EncodingTest, KeywordWithoutItsBlankIsAnError) {
    expect_load_error(write("glued-v.obj", kObjTriangle + "v1.5 2 3\n"), {":5:", "a blank is missing after 'v'"});
    expect_load_error(write("glued-f.obj", kObjTriangle + "f1 2 3\n"), {":5:", "a blank is missing after 'f'"});
    expect_load_error(write("numbers.obj", kObjTriangle + "1 2 3\n"), {":5:", "starts with a number"});
}

TEST_F(EncodingTest, UnknownWordStatementsAreStillSkipped) {
    // Free-form and display statements, and writers' own words, are not geometry the BVH needs.
    const std::string obj = "mtllib a.mtl\ncstype bspline\ndeg 3\nmy_extension 1 2\n" + kObjTriangle + "usemtl x\n";
    expect_mesh(bvhforge::load_mesh(write("words.obj", obj)), kTriangle, kOneTriangle);
}

// With CR-only line ends (old Mac files) a comment ran on over the statements after it.
TEST_F(EncodingTest, LoneCarriageReturnEndsAnObjLine) {
    const std::string obj = "v 0 0 0\rv 1 0 0\n# comment\rv 0 1 0\r\nf 1 2 3\r";
    expect_mesh(bvhforge::load_mesh(write("cr.obj", obj)), kTriangle, kOneTriangle);
    // Lines count as a text editor shows them: a CR, an LF and a CR LF each end one.
    expect_load_error(write("cr-line.obj", "v 0 0 0\rv 1 0 0\r\nv 0 1 0\nf 1 2 9\r"), {":4:", "vertex index 9"});
}

TEST_F(EncodingTest, BackslashContinuesAnObjStatement) {
    const std::string obj = "v 0 0 \\\n 0\nv 1 0 0\nv 0 1 0\nf 1 \\\n2 \\\n 3\n";
    expect_mesh(bvhforge::load_mesh(write("continued.obj", obj)), kTriangle, kOneTriangle);
    // An error in a continued statement names its first line.
    expect_load_error(write("continued-bad.obj", kObjTriangle + "f 1 \\\n 2 \\\n 7\n"), {":5:", "vertex index 7"});
}

TEST_F(EncodingTest, OldStyleFoFacesAreKept) {
    expect_mesh(bvhforge::load_mesh(write("fo.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nfo 1 2 3\n")), kTriangle, kOneTriangle);
}

// A lone CR inside a PLY header line hid the element after a comment.
TEST_F(EncodingTest, LoneCarriageReturnInAPlyHeaderIsAnError) {
    std::string ply = kPlyTriangle;
    ply.replace(ply.find("\nelement face"), 1, "\ncomment made on a Mac\r");
    expect_load_error(write("cr.ply", ply), {":7:", "carriage return inside a header line"});
}

TEST_F(EncodingTest, TextAfterEndHeaderIsAnError) {
    std::string ply = kPlyTriangle;
    ply.replace(ply.find("end_header\n"), 11, "end_header 0 0 0\n");
    expect_load_error(write("end.ply", ply), {":9:", "unexpected '0' at the end of the line"});
}

}  // namespace
