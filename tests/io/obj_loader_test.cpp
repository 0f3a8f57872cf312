// OBJ round trips: small files in every syntax variant load to exactly the expected arrays.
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

/// Five vertices of a square pyramid, exactly representable in float.
const std::vector<Vec3> kPyramid = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0.5f, 0.5f, 1.25f}};
/// The base quad fan-split, then the four sides.
const std::vector<TriangleIndices> kPyramidTris = {{0, 1, 2}, {0, 2, 3}, {0, 1, 4}, {1, 2, 4}, {2, 3, 4}, {3, 0, 4}};

const char* const kPyramidVertices =
    "v 0 0 0\n"
    "v 1 0 0\n"
    "v 1 1 0\n"
    "v 0 1 0\n"
    "v 0.5 0.5 1.25\n";

class ObjTest : public ::testing::Test {
protected:
    std::string write(const std::string& name, const std::string& text) {
        const std::string path = dir_ + "/" + name;
        bvhf_test::write_file(path, text);
        return path;
    }
    bvhforge::Mesh load(const std::string& name, const std::string& text) { return bvhforge::load_mesh(write(name, text)); }

    std::string dir_ = bvhf_test::scratch_dir("obj");
};

TEST_F(ObjTest, PlainIndices) {
    const auto mesh = load("plain.obj", std::string(kPyramidVertices) +
                                            "f 1 2 3 4\nf 1 2 5\nf 2 3 5\nf 3 4 5\nf 4 1 5\n");
    expect_mesh(mesh, kPyramid, kPyramidTris);
    EXPECT_EQ(mesh.name, dir_ + "/plain.obj");
}

TEST_F(ObjTest, AllReferenceForms) {
    const auto mesh = load("refs.obj", std::string(kPyramidVertices) +
                                           "vt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\nvn 0 1 0\n"
                                           "f 1/1 2/2 3/3 4/1\n"       // i/t
                                           "f 1/1/1 2/2/1 5/3/2\n"     // i/t/n
                                           "f 2//1 3//1 5//2\n"        // i//n
                                           "f 3/1/2 4 5//1\n"          // mixed in one face
                                           "f 4/2/ 1/1 5\n");          // empty normal slot
    expect_mesh(mesh, kPyramid, kPyramidTris);
}

TEST_F(ObjTest, NegativeIndicesAreRelativeToVerticesSoFar) {
    // The base is declared after four vertices, the sides after the fifth.
    const auto mesh = load("relative.obj",
                           "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                           "f -4 -3 -2 -1\n"
                           "v 0.5 0.5 1.25\n"
                           "f -5/-1 -4 -1\nf -4//-1 -3 -1\nf -3 -2 -1\nf -2 -5 -1\n");
    expect_mesh(mesh, kPyramid, kPyramidTris);
}

TEST_F(ObjTest, PolygonsAreFanSplit) {
    const auto mesh = load("polygons.obj",
                           "v 0 0 0\nv 1 0 0\nv 2 1 0\nv 1 2 0\nv 0 2 0\nv -1 1 0\n"
                           "f 1 2 3 4 5 6\n"   // hexagon: 4 triangles around vertex 1
                           "f 6 5 4 3 2\n");   // pentagon: 3 triangles around vertex 6
    const std::vector<Vec3> v = {{0, 0, 0}, {1, 0, 0}, {2, 1, 0}, {1, 2, 0}, {0, 2, 0}, {-1, 1, 0}};
    expect_mesh(mesh, v, {{0, 1, 2}, {0, 2, 3}, {0, 3, 4}, {0, 4, 5}, {5, 4, 3}, {5, 3, 2}, {5, 2, 1}});
}

TEST_F(ObjTest, CommentsBlankLinesAndOtherStatements) {
    const auto mesh = load("statements.obj",
                           "# a comment line\n"
                           "mtllib pyramid.mtl\n"
                           "\n"
                           "o pyramid\n"
                           "g base sides\n"
                           "v 0 0 0 # trailing comment\n"
                           "v 1 0 0 1.0\n"            // w is ignored
                           "v 1 1 0\n"
                           "   \n"
                           "v 0 1 0#no space before it\n"
                           "v 0.5 0.5 1.25 0.9 0.1 0.2\n"  // colours some writers append
                           "vt 0.5 0.5\nvn 0 0 1\nvp 0.1 0.2\n"
                           "s 1\nusemtl stone\n"
                           "l 1 2\np 3\n"
                           "f 1 2 3 4 # base\n"
                           "#f 9 9 9 commented out\n"
                           "f 1 2 5\nf 2 3 5\nf 3 4 5\nf 4 1 5\n");
    expect_mesh(mesh, kPyramid, kPyramidTris);
}

TEST_F(ObjTest, CrlfTabsAndNoTrailingNewline) {
    const auto mesh = load("crlf.obj",
                           "v\t0\t0\t0\r\n"
                           "v 1 0 0\r\n"
                           "  v  1   1 0  \r\n"
                           "\tv 0 1 0\r\n"
                           "v 0.5\t0.5 1.25\r\n"
                           "\r\n"
                           "f 1 2 3 4\r\nf\t1 2 5\r\nf 2 3 5 \r\nf 3\t4\t5\r\n"
                           "f 4 1 5");  // the last line has no newline at all
    expect_mesh(mesh, kPyramid, kPyramidTris);
}

TEST_F(ObjTest, NumberSyntax) {
    const auto mesh = load("numbers.obj",
                           "v +1.5 -2.25e1 3E-1\n"
                           "v .5 5. -0\n"
                           "v 1e-50 16777216 -1.17549435e-38\n"  // underflow to zero, float limits
                           "f +1 2 +3\n");
    expect_mesh(mesh, {{1.5f, -22.5f, 0.3f}, {0.5f, 5.0f, -0.0f}, {0.0f, 16777216.0f, -1.17549435e-38f}}, {{0, 1, 2}});
}

TEST_F(ObjTest, FaceMayReferToVerticesDefinedLater) {
    const auto mesh = load("forward.obj", "f 1 2 3\nf 3 2 4\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n");
    expect_mesh(mesh, {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}}, {{0, 1, 2}, {2, 1, 3}});
}

TEST_F(ObjTest, DetectedFromContentWithoutObjExtension) {
    const auto mesh = load("pyramid.mesh", std::string("# header\n") + kPyramidVertices +
                                               "f 1 2 3 4\nf 1 2 5\nf 2 3 5\nf 3 4 5\nf 4 1 5\n");
    expect_mesh(mesh, kPyramid, kPyramidTris);
}

TEST_F(ObjTest, GzipCompressed) {
    const std::string text = std::string(kPyramidVertices) + "f 1/1 2/2 3/3 4/4\r\nf 1 2 5\nf -4 -3 -1\nf 3 4 5\nf 4 1 5";
    for (const char* name : {"pyramid.obj.gz", "pyramid.obj", "pyramid.data"}) {
        SCOPED_TRACE(name);
        const std::string path = dir_ + "/" + name;
        write_gzip_file(path, text);
        ASSERT_NE(read_raw(path).substr(0, 2), "v ");  // really compressed
        const auto mesh = bvhforge::load_mesh(path);
        expect_mesh(mesh, kPyramid, kPyramidTris);
    }
}

}  // namespace
