// PLY round trips: the same small mesh in every format, type and layout variant, plain and
// gzip-compressed, loads to exactly the expected arrays.
#include <gtest/gtest.h>

#include <string>
#include <tuple>
#include <vector>

#include "bvhforge/mesh.h"
#include "io/io_test_helpers.h"
#include "io/ply_writer.h"
#include "io/pyramid.h"
#include "support/test_support.h"

namespace {

using bvhforge::TriangleIndices;
using bvhforge::Vec3;
using namespace bvhf_test::io;

/// Loads `bytes` from a plain file and from a gzip-compressed one, expecting the pyramid.
void expect_pyramid(const std::string& bytes, const std::string& tag) {
    const std::string dir = bvhf_test::scratch_dir("ply");
    bvhf_test::write_file(dir + "/" + tag + ".ply", bytes);
    {
        SCOPED_TRACE("plain");
        expect_mesh(bvhforge::load_mesh(dir + "/" + tag + ".ply"), kPyramid, kPyramidTris);
    }
    write_gzip_file(dir + "/" + tag + ".ply.gz", bytes);
    {
        SCOPED_TRACE("gzip");
        expect_mesh(bvhforge::load_mesh(dir + "/" + tag + ".ply.gz"), kPyramid, kPyramidTris);
    }
}

// Every format x position type x count type x index type, with and without extra properties.
class PlyLayoutTest
    : public ::testing::TestWithParam<std::tuple<const char*, const char*, const char*, const char*, bool>> {};

TEST_P(PlyLayoutTest, LoadsPyramid) {
    Layout l;
    std::tie(l.format, l.position_type, l.count_type, l.index_type, l.extras) = [&] {
        const auto& p = GetParam();
        return std::make_tuple(std::string(std::get<0>(p)), std::string(std::get<1>(p)), std::string(std::get<2>(p)),
                               std::string(std::get<3>(p)), std::get<4>(p));
    }();
    expect_pyramid(pyramid_ply(l), "pyramid");
}

INSTANTIATE_TEST_SUITE_P(
    AllLayouts, PlyLayoutTest,
    ::testing::Combine(::testing::ValuesIn(kFormats), ::testing::Values("float", "double"),
                       ::testing::Values("uchar", "ushort", "int", "uint"), ::testing::Values("uchar", "ushort", "int", "uint"),
                       ::testing::Bool()),
    [](const auto& info) {
        const auto& p = info.param;
        return std::string(std::get<0>(p)) + "_" + std::get<1>(p) + "_" + std::get<2>(p) + "_" + std::get<3>(p) +
               (std::get<4>(p) ? "_extras" : "");
    });

TEST(PlyTypes, SignedAndAliasTypeNames) {
    for (const char* format : kFormats) {
        SCOPED_TRACE(format);
        for (const auto& [pos, count, index] : {std::tuple{"float32", "uint8", "int32"}, std::tuple{"float64", "int8", "int16"},
                                                std::tuple{"float", "char", "short"}, std::tuple{"double", "short", "char"},
                                                std::tuple{"float32", "uint16", "uint32"}, std::tuple{"float64", "int32", "uint16"}}) {
            SCOPED_TRACE(std::string(pos) + " " + count + " " + index);
            Layout l{format, pos, count, index, true};
            expect_pyramid(pyramid_ply(l), "aliases");
        }
    }
}

TEST(PlyTypes, IntegerPositions) {
    for (const char* format : kFormats) {
        for (const char* type : {"char", "uchar", "short", "ushort", "int", "uint"}) {
            SCOPED_TRACE(std::string(format) + " " + type);
            PlyWriter w(format);
            w.line("element vertex 3").line(std::string("property ") + type + " x");
            w.line(std::string("property ") + type + " y").line(std::string("property ") + type + " z");
            w.line("element face 1").line("property list uchar uint vertex_indices");
            w.value(type, 0).value(type, 0).value(type, 0).end_item();
            w.value(type, 100).value(type, 0).value(type, 7).end_item();
            w.value(type, 0).value(type, 127).value(type, 1).end_item();
            w.value("uchar", 3).value("uint", 0).value("uint", 1).value("uint", 2).end_item();
            const std::string path = bvhf_test::scratch_dir("ply") + "/int.ply";
            bvhf_test::write_file(path, w.bytes());
            expect_mesh(bvhforge::load_mesh(path), {{0, 0, 0}, {100, 0, 7}, {0, 127, 1}}, {{0, 1, 2}});
        }
    }
}

TEST(PlyTypes, DoublePositionsRoundToNearestFloat) {
    for (const char* format : kFormats) {
        SCOPED_TRACE(format);
        PlyWriter w(format);
        w.line("element vertex 3").line("property double x").line("property double y").line("property double z");
        w.line("element face 1").line("property list uchar int vertex_indices");
        w.value("double", 0.1).value("double", -1.0 / 3.0).value("double", 1e-50).end_item();
        w.value("double", 3.4e38).value("double", 16777217.0).value("double", 2.5).end_item();
        w.value("double", -0.0).value("double", 1e-40).value("double", 123456.789).end_item();
        w.value("uchar", 3).value("int", 0).value("int", 1).value("int", 2).end_item();
        const std::string path = bvhf_test::scratch_dir("ply") + "/double.ply";
        bvhf_test::write_file(path, w.bytes());
        expect_mesh(bvhforge::load_mesh(path),
                    {{0.1f, -1.0f / 3.0f, 0.0f}, {3.4e38f, 16777216.0f, 2.5f}, {-0.0f, 1e-40f, 123456.789f}}, {{0, 1, 2}});
    }
}

TEST(PlyIndices, LargeIndicesInWideTypes) {
    // 70001 vertices so that ushort and uint indices use their high bytes.
    for (const char* format : kFormats) {
        SCOPED_TRACE(format);
        PlyWriter w(format);
        w.line("element vertex 70001").line("property float x").line("property float y").line("property float z");
        w.line("element face 2").line("property list ushort ushort vertex_indices");
        w.line("element tristrips 1").line("property list uint uint vertex_indices");
        std::vector<Vec3> expected;
        for (int i = 0; i <= 70000; ++i) {
            expected.push_back(Vec3{float(i), 0.5f * float(i), -float(i)});
            w.value("float", i).value("float", 0.5 * i).value("float", -i).end_item();
        }
        w.value("ushort", 3).value("ushort", 0).value("ushort", 65535).value("ushort", 300).end_item();
        w.value("ushort", 3).value("ushort", 256).value("ushort", 1).value("ushort", 60000).end_item();
        w.value("uint", 4).value("uint", 70000).value("uint", 65536).value("uint", 69999).value("uint", 2).end_item();
        const std::string path = bvhf_test::scratch_dir("ply") + "/large.ply";
        bvhf_test::write_file(path, w.bytes());
        expect_mesh(bvhforge::load_mesh(path), expected, {{0, 65535, 300}, {256, 1, 60000}, {70000, 65536, 69999}, {69999, 65536, 2}});
    }
}

// Strip rules: triangle k is (s[k], s[k+1], s[k+2]), odd k flipped to (s[k+1], s[k], s[k+2]),
// -1 restarts (k starts again at 0), triangles with a repeated index are dropped but count for k.
TEST(PlyStrips, TristripsElement) {
    const std::vector<Vec3> v = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {2, 0, 0}, {2, 1, 0}};
    const std::vector<TriangleIndices> expected = {
        {0, 1, 2}, {2, 1, 3},             // strip 0 1 2 3
        {4, 5, 3}, {2, 3, 1},             // strip 4 5 3 3 2 1: (5,3,3) and (3,3,2) dropped, k=3 odd
        {1, 3, 4}, {4, 3, 5}, {4, 5, 0},  // second list: 1 3 4 5 0
    };
    for (const char* format : kFormats) {
        for (const char* index_type : {"int", "short", "char"}) {
            SCOPED_TRACE(std::string(format) + " " + index_type);
            PlyWriter w(format);
            w.line("element vertex 6").line("property float x").line("property float y").line("property float z");
            w.line("element tristrips 2").line("property int material");
            w.line(std::string("property list int ") + index_type + " vertex_indices").line("property list uchar float extra");
            for (const Vec3& p : v) w.value("float", p.x).value("float", p.y).value("float", p.z).end_item();
            w.value("int", 5).value("int", 11);
            for (int i : {0, 1, 2, 3, -1, 4, 5, 3, 3, 2, 1}) w.value(index_type, i);
            w.value("uchar", 1).value("float", 9).end_item();
            w.value("int", 6).value("int", 7);
            for (int i : {-1, 1, 3, 4, 5, 0, -1}) w.value(index_type, i);
            w.value("uchar", 0).end_item();
            const std::string dir = bvhf_test::scratch_dir("ply");
            bvhf_test::write_file(dir + "/strip.ply", w.bytes());
            expect_mesh(bvhforge::load_mesh(dir + "/strip.ply"), v, expected);
            write_gzip_file(dir + "/strip.ply.gz", w.bytes());
            expect_mesh(bvhforge::load_mesh(dir + "/strip.ply.gz"), v, expected);
        }
    }
}

TEST(PlyStrips, FacesAndStripsTogetherKeepElementOrder) {
    for (const char* format : kFormats) {
        SCOPED_TRACE(format);
        PlyWriter w(format);
        w.line("element vertex 4").line("property float x").line("property float y").line("property float z");
        w.line("element tristrips 1").line("property list int int vertex_indices");
        w.line("element face 1").line("property list uchar int vertex_indices");
        w.value("float", 0).value("float", 0).value("float", 0).end_item();
        w.value("float", 1).value("float", 0).value("float", 0).end_item();
        w.value("float", 0).value("float", 1).value("float", 0).end_item();
        w.value("float", 1).value("float", 1).value("float", 0).end_item();
        w.value("int", 4).value("int", 0).value("int", 1).value("int", 2).value("int", 3).end_item();
        w.value("uchar", 3).value("int", 3).value("int", 2).value("int", 0).end_item();
        const std::string path = bvhf_test::scratch_dir("ply") + "/both.ply";
        bvhf_test::write_file(path, w.bytes());
        expect_mesh(bvhforge::load_mesh(path), {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}}, {{0, 1, 2}, {2, 1, 3}, {3, 2, 0}});
    }
}

TEST(PlyLayout, FacesBeforeVertices) {
    for (const char* format : kFormats) {
        SCOPED_TRACE(format);
        PlyWriter w(format);
        w.line("element face 1").line("property list uchar int vertex_indices");
        w.line("element vertex 3").line("property float z").line("property float y").line("property float x");
        w.value("uchar", 3).value("int", 2).value("int", 1).value("int", 0).end_item();
        w.value("float", 3).value("float", 2).value("float", 1).end_item();  // z y x
        w.value("float", 6).value("float", 5).value("float", 4).end_item();
        w.value("float", 9).value("float", 8).value("float", 7).end_item();
        const std::string path = bvhf_test::scratch_dir("ply") + "/order.ply";
        bvhf_test::write_file(path, w.bytes());
        expect_mesh(bvhforge::load_mesh(path), {{1, 2, 3}, {4, 5, 6}, {7, 8, 9}}, {{2, 1, 0}});
    }
}

TEST(PlyAscii, CrlfHeaderFreeTokenLayoutAndTrailingGarbage) {
    const std::string text =
        "ply\r\nformat ascii 1.0\r\ncomment crlf\r\nelement vertex 5\r\n"
        "property float x\r\nproperty float y\r\nproperty float z\r\n"
        "element face 5\r\nproperty list uchar int vertex_indices\r\nend_header\r\n"
        "0 0 0 1 0\t0\r\n1 1 0\r\n"          // items need not be one per line
        "  0 1 0\r\n\r\n0.5 0.5 +1.25e0\r\n"
        "4 0 1 2 3 3 0 1 4\r\n3 1 2 4\r\n3 2 3 4 3 3 0 4\r\n"
        "and here some trailing text that is ignored\r\n";
    expect_pyramid(text, "crlf");
}

TEST(PlyBinary, CrlfAfterEndHeaderAndTrailingBytes) {
    Layout l{"binary_little_endian", "float", "uchar", "int", false};
    std::string bytes = pyramid_ply(l);
    const size_t at = bytes.find("end_header\n");
    bytes.replace(at, 11, "end_header\r\n");
    bytes += std::string("\x01\x02\x03garbage", 10);
    expect_pyramid(bytes, "binary-crlf");
}

TEST(PlyElements, EmptyAndPropertylessElementsAreSkipped) {
    for (const char* format : kFormats) {
        SCOPED_TRACE(format);
        PlyWriter w(format);
        w.line("element marker 1000000000000");  // no properties: its items take no bytes
        w.line("element vertex 3").line("property float x").line("property float y").line("property float z");
        w.line("element edge 0").line("property int a");
        w.line("element face 1").line("property list uchar int vertex_indices");
        w.value("float", 0).value("float", 0).value("float", 0).end_item();
        w.value("float", 1).value("float", 0).value("float", 0).end_item();
        w.value("float", 0).value("float", 1).value("float", 0).end_item();
        w.value("uchar", 3).value("int", 0).value("int", 1).value("int", 2).end_item();
        const std::string path = bvhf_test::scratch_dir("ply") + "/empty-elements.ply";
        bvhf_test::write_file(path, w.bytes());
        expect_mesh(bvhforge::load_mesh(path), {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 2}});
    }
}

}  // namespace
