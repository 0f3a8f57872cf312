// Large files and meshes take the fast paths: an ASCII PLY body of several megabytes parsed by
// several threads (a run of whole lines each), a gzip file inflated whole. Each must give exactly
// the mesh the test wrote, on any thread count, and hand every layout it does not take and every
// error to the serial path, whose messages name the line; mesh_stats, by several threads too,
// gives the figures of a plain loop.
#include <gtest/gtest.h>
#include <omp.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "bvhforge/mesh.h"
#include "bvhforge/tools/mesh_io.h"
#include "io/io_test_helpers.h"
#include "io/mesh_formats.h"
#include "support/test_support.h"

namespace {

using bvhforge::TriangleIndices;
using bvhforge::Vec3;
using namespace bvhf_test::io;

/// A mesh written as an ASCII PLY body of ~6 MB: vertices with a skipped property, an element
/// of edges and an empty one between them and the faces, triangles and quads (fanned).
struct LargeAsciiPly {
    static constexpr uint32_t kVertices = 150000, kFaces = 150000, kEdges = 20000;
    std::vector<Vec3> vertices;
    std::vector<TriangleIndices> triangles;
    std::string header, vertex_lines, edge_lines, face_lines;

    LargeAsciiPly() {
        char line[128];
        for (uint32_t i = 0; i < kVertices; ++i) {
            // Quarters and eighths: exact in float and in the text.
            const Vec3 v{float(i % 1000) * 0.25f, float(i / 1000) * 0.5f, float(i % 77) * 0.125f - 3.0f};
            vertices.push_back(v);
            std::snprintf(line, sizeof line, "%.9g %.9g %.9g %u\n", v.x, v.y, v.z, i % 251);
            vertex_lines += line;
        }
        for (uint32_t i = 0; i < kEdges; ++i) {
            std::snprintf(line, sizeof line, "%u %u\n", i, i + 1);
            edge_lines += line;
        }
        for (uint32_t f = 0; f < kFaces; ++f) {
            const uint32_t a = (f * 7919u) % kVertices, b = (a + 1) % kVertices, c = (a + 1000) % kVertices,
                           d = (a + 1001) % kVertices;
            if (f % 3 == 0) {
                std::snprintf(line, sizeof line, "4 %u %u %u %u\n", a, b, d, c);
                triangles.push_back({a, b, d});
                triangles.push_back({a, d, c});
            } else {
                std::snprintf(line, sizeof line, "3 %u %u %u\n", a, b, c);
                triangles.push_back({a, b, c});
            }
            face_lines += line;
        }
        header = "ply\nformat ascii 1.0\nelement vertex " + std::to_string(kVertices) +
                 "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar confidence\n"
                 "element edge " +
                 std::to_string(kEdges) + "\nproperty int a\nproperty int b\nelement nothing 0\nproperty int c\n"
                 "element face " +
                 std::to_string(kFaces) + "\nproperty list uchar int vertex_indices\nend_header\n";
    }
    std::string text() const { return header + vertex_lines + edge_lines + face_lines; }
    /// The file line of the first vertex: the header's 15 lines, then the body.
    static uint64_t first_body_line() { return 16; }
};

const LargeAsciiPly& large_ply() {
    static const LargeAsciiPly ply;
    return ply;
}

/// Runs `fn` with OpenMP's thread count set to `threads`, restoring it after.
template <class Fn>
void with_threads(int threads, Fn&& fn) {
    const int before = omp_get_max_threads();
    omp_set_num_threads(threads);
    fn();
    omp_set_num_threads(before);
}

class LargeFilesTest : public ::testing::Test {
protected:
    std::string dir_ = bvhf_test::scratch_dir("large-files");
};

TEST_F(LargeFilesTest, AsciiPlyOfManyLinesIsTheWrittenMeshOnEveryThreadCount) {
    const LargeAsciiPly& ply = large_ply();
    const std::string text = ply.text();
    ASSERT_GT(text.size(), 4u << 20);  // past the size the parallel parse starts at
    const std::string path = dir_ + "/large.ply";
    bvhf_test::write_file(path, text);
    for (int threads : {1, 2, 3, 7}) {
        SCOPED_TRACE(threads);
        with_threads(threads, [&] { expect_mesh(bvhforge::load_mesh(path), ply.vertices, ply.triangles); });
    }
    // Windows line ends, and trailing blank lines and text after the last face (ignored).
    std::string crlf;
    for (char c : text) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
    bvhf_test::write_file(path, crlf + "\n\n  \nand some text\n");
    with_threads(3, [&] { expect_mesh(bvhforge::load_mesh(path), ply.vertices, ply.triangles); });
}

// Items need not be one per line; a body that breaks that layout anywhere is read as a whole.
TEST_F(LargeFilesTest, AsciiPlyItemsAcrossLinesAndBlankLinesGiveTheSameMesh) {
    const LargeAsciiPly& ply = large_ply();
    const std::string path = dir_ + "/layout.ply";
    std::string split = ply.face_lines;
    split.replace(split.find(' ', split.size() / 2), 1, "\n");  // a face's indices on two lines
    std::string blank = ply.vertex_lines;
    blank.insert(blank.find('\n', blank.size() / 3) + 1, "\n \t\n");  // blank lines between vertices
    for (const std::string& body : {ply.vertex_lines + ply.edge_lines + split, blank + ply.edge_lines + ply.face_lines}) {
        bvhf_test::write_file(path, ply.header + body);
        with_threads(3, [&] { expect_mesh(bvhforge::load_mesh(path), ply.vertices, ply.triangles); });
    }
}

TEST_F(LargeFilesTest, AsciiPlyErrorsDeepInTheBodyNameTheirLine) {
    const LargeAsciiPly& ply = large_ply();
    const std::string path = dir_ + "/errors.ply";
    const uint64_t face_line = LargeAsciiPly::first_body_line() + LargeAsciiPly::kVertices + LargeAsciiPly::kEdges;
    // Face 100000's first index out of range.
    std::string faces = ply.face_lines;
    size_t at = 0;
    for (int i = 0; i < 100000; ++i) at = faces.find('\n', at) + 1;
    const size_t first_index = faces.find(' ', at) + 1;
    faces.replace(first_index, faces.find(' ', first_index) - first_index, "150000");
    bvhf_test::write_file(path, ply.header + ply.vertex_lines + ply.edge_lines + faces);
    with_threads(3, [&] {
        expect_load_error(path, {":" + std::to_string(face_line + 100000) + ":", "face 100000",
                                 "vertex index 150000 out of range (150000 vertices)"});
    });
    // A vertex's coordinate malformed.
    std::string vertices = ply.vertex_lines;
    at = 0;
    for (int i = 0; i < 140000; ++i) at = vertices.find('\n', at) + 1;
    vertices.replace(at, 1, "x");
    bvhf_test::write_file(path, ply.header + vertices + ply.edge_lines + ply.face_lines);
    with_threads(3, [&] {
        expect_load_error(path, {":" + std::to_string(LargeAsciiPly::first_body_line() + 140000) + ":",
                                 "vertex 140000", "malformed number"});
    });
    // The body one face short.
    std::string short_faces = ply.face_lines.substr(0, ply.face_lines.rfind('\n', ply.face_lines.size() - 2) + 1);
    bvhf_test::write_file(path, ply.header + ply.vertex_lines + ply.edge_lines + short_faces);
    with_threads(3, [&] {
        expect_load_error(path, {"truncated: expected 150000 faces, file ends in face 149999"});
    });
}

/// The gzip file of `text`, its bytes (zlib's fastest level: the test is about inflating).
std::string gzip_bytes(const std::string& dir, const std::string& text) {
    const std::string path = dir + "/tmp.gz";
    gzFile f = gzopen(path.c_str(), "wb1");
    EXPECT_NE(f, nullptr) << path;
    EXPECT_EQ(gzwrite(f, text.data(), static_cast<unsigned>(text.size())), static_cast<int>(text.size()));
    EXPECT_EQ(gzclose(f), Z_OK);
    return read_raw(path);
}

TEST_F(LargeFilesTest, GzipFilesInflatedWholeGiveTheMeshAndCorruptOnesAreRefused) {
    const LargeAsciiPly& ply = large_ply();
    const std::string text = ply.text();
    const std::string gz = gzip_bytes(dir_, text);
    const std::string path = dir_ + "/large.ply.gz";
    bvhf_test::write_file(path, gz);
    ASSERT_GT(gz.size(), 64u << 10);  // past the head that zlib inflates first
    expect_mesh(bvhforge::load_mesh(path), ply.vertices, ply.triangles);
    expect_mesh(bvhforge::io::load_mesh_from_memory(gz, path), ply.vertices, ply.triangles);
    // Two members (the first ends inside the faces).
    const std::string two = gzip_bytes(dir_, text.substr(0, text.size() / 2)) + gzip_bytes(dir_, text.substr(text.size() / 2));
    bvhf_test::write_file(path, two);
    expect_mesh(bvhforge::load_mesh(path), ply.vertices, ply.triangles);
    // The trailer's size and checksum are checked, not trusted.
    std::string bad_size = gz;
    bad_size[bad_size.size() - 4] ^= 1;
    bvhf_test::write_file(path, bad_size);
    expect_load_error(path, {"corrupt gzip stream", "incorrect length check"});
    std::string bad_crc = gz;
    bad_crc[bad_crc.size() - 8] ^= 1;
    bvhf_test::write_file(path, bad_crc);
    expect_load_error(path, {"corrupt gzip stream", "incorrect data check"});
    // A flipped byte in the middle of the deflate data.
    std::string bad_data = gz;
    bad_data[bad_data.size() / 2] ^= 0x55;
    bvhf_test::write_file(path, bad_data);
    expect_load_error(path, {"corrupt gzip stream"});
    // The limit on the inflated size holds for the whole-file path too.
    bvhf_test::write_file(path, gz);
    expect_load_error_with(path, bvhforge::LoadOptions{text.size() - 1}, {"inflates to more than"});
    expect_mesh(bvhforge::load_mesh(path, bvhforge::LoadOptions{text.size()}), ply.vertices, ply.triangles);
}

}  // namespace

namespace {

// mesh_stats on a large mesh (several threads, each a part): the figures a plain loop gives here.
TEST(MeshStatsLarge, BoundsAndDegenerateCountOnEveryThreadCount) {
    const LargeAsciiPly& ply = large_ply();
    bvhforge::Mesh mesh;
    mesh.vertices = ply.vertices;
    mesh.triangles = ply.triangles;
    for (uint32_t i = 0; i < 1000; ++i) mesh.triangles[i * 97].v1 = mesh.triangles[i * 97].v0;  // zero area
    Vec3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
    for (const TriangleIndices& t : mesh.triangles) {
        for (uint32_t v : {t.v0, t.v1, t.v2}) {
            const Vec3 p = mesh.vertices[v];
            lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
            hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
        }
    }
    for (int threads : {1, 3}) {
        SCOPED_TRACE(threads);
        with_threads(threads, [&] {
            const bvhforge::MeshStats s = bvhforge::mesh_stats(mesh);
            EXPECT_EQ(s.triangles, mesh.triangles.size());
            EXPECT_EQ(s.degenerate, 1000u);
            EXPECT_TRUE(s.bounds.lo == lo && s.bounds.hi == hi);
        });
    }
}

}  // namespace
