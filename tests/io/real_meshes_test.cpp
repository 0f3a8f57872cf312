// The shared real meshes load with the vertex and triangle counts of data/meshes/README.md.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "bvhforge/mesh.h"
#include "support/test_support.h"

namespace {

using bvhforge::Mesh;

struct RealMesh {
    const char* relative;  // under the shared folder
    uint64_t vertices;
    uint64_t triangles;
};

class RealMeshTest : public ::testing::TestWithParam<RealMesh> {};

TEST_P(RealMeshTest, LoadsWithReadmeCounts) {
    const RealMesh& m = GetParam();
    BVHF_SHARED_OR_SKIP(path, m.relative);
    const auto start = std::chrono::steady_clock::now();
    const Mesh mesh = bvhforge::load_mesh(path);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("[ timing   ] %s: %.3f s\n", m.relative, seconds);
    EXPECT_EQ(mesh.vertices.size(), m.vertices);
    EXPECT_EQ(mesh.triangles.size(), m.triangles);
    EXPECT_EQ(mesh.name, path);
    EXPECT_NO_THROW(bvhforge::validate_mesh(mesh));
}

INSTANTIATE_TEST_SUITE_P(
    Shared, RealMeshTest,
    ::testing::Values(RealMesh{"data/course/gnome/gnome.ply", 1297, 764},
                      RealMesh{"data/meshes/scanned/stanford-bunny.obj", 35947, 69451},
                      RealMesh{"data/meshes/architectural/dabrovic-sponza.ply", 34842, 66454},
                      RealMesh{"data/meshes/architectural/sionna-san-francisco.ply", 150363, 268041},
                      RealMesh{"data/meshes/scanned/stanford-dragon/dragon_vrip.ply.gz", 437645, 871414},
                      RealMesh{"data/meshes/scanned/igea.ply", 134345, 268686},
                      RealMesh{"data/meshes/scanned/igea.tris.ply", 134345, 268686},
                      RealMesh{"data/meshes/scanned/small/cow.obj", 2903, 5804},
                      // The rest of the README's table, for breadth.
                      RealMesh{"data/meshes/scanned/small/spot.obj", 2930, 5856},
                      RealMesh{"data/meshes/scanned/small/teapot.obj", 3644, 6320},
                      RealMesh{"data/meshes/scanned/small/fandisk.obj", 6475, 12946},
                      RealMesh{"data/meshes/scanned/small/homer.obj", 6002, 12000},
                      RealMesh{"data/meshes/scanned/small/rocker-arm.obj", 10044, 20088},
                      RealMesh{"data/meshes/scanned/nefertiti.obj", 49971, 99938},
                      RealMesh{"data/meshes/scanned/ogre.obj", 62194, 124008},
                      RealMesh{"data/meshes/scanned/stanford-dragon/dragon_vrip_res2.ply.gz", 100250, 202520},
                      RealMesh{"data/meshes/scanned/stanford-dragon/dragon_vrip_res3.ply.gz", 22998, 47794},
                      RealMesh{"data/meshes/scanned/stanford-dragon/dragon_vrip_res4.ply.gz", 5205, 11102},
                      RealMesh{"data/meshes/architectural/sionna-munich.ply", 23046, 38936},
                      RealMesh{"data/meshes/architectural/japanese-temple.ply", 16610, 29696},
                      RealMesh{"data/meshes/architectural/sd-macross-city-standoff-diorama.ply", 54517, 102822}),
    [](const ::testing::TestParamInfo<RealMesh>& info) {
        std::string name = info.param.relative;
        name = name.substr(name.rfind('/') + 1);
        std::replace_if(name.begin(), name.end(), [](char c) { return !std::isalnum(static_cast<unsigned char>(c)); }, '_');
        return name;
    });

/// A triangle as its three corner positions, rotated so the smallest corner comes first: equal
/// for two meshes that hold the same triangle with the same winding, whatever the vertex order.
using Corners = std::array<float, 9>;

std::vector<Corners> triangle_set(const Mesh& mesh) {
    std::vector<Corners> out;
    out.reserve(mesh.triangles.size());
    for (const bvhforge::TriangleIndices& t : mesh.triangles) {
        const bvhforge::Vec3 v[3] = {mesh.vertices[t.v0], mesh.vertices[t.v1], mesh.vertices[t.v2]};
        std::array<std::array<float, 3>, 3> c;
        for (int k = 0; k < 3; ++k) c[k] = {v[k].x, v[k].y, v[k].z};
        const int first = static_cast<int>(std::min_element(c.begin(), c.end()) - c.begin());
        Corners r;
        for (int k = 0; k < 3; ++k) {
            for (int a = 0; a < 3; ++a) r[3 * k + a] = c[(first + k) % 3][a];
        }
        out.push_back(r);
    }
    std::sort(out.begin(), out.end());
    return out;
}

// igea.tris.ply is igea.ply's strip decoded by the same rules (degenerates dropped, odd
// triangles re-wound), so both must hold the same triangles with the same winding.
TEST(RealMesh, IgeaStripMatchesDecodedTriangleList) {
    BVHF_SHARED_OR_SKIP(strip_path, "data/meshes/scanned/igea.ply");
    BVHF_SHARED_OR_SKIP(tris_path, "data/meshes/scanned/igea.tris.ply");
    const Mesh strip = bvhforge::load_mesh(strip_path);
    const Mesh tris = bvhforge::load_mesh(tris_path);
    ASSERT_EQ(strip.triangles.size(), 268686u);
    ASSERT_EQ(tris.triangles.size(), 268686u);
    const std::vector<Corners> a = triangle_set(strip);
    const std::vector<Corners> b = triangle_set(tris);
    size_t differing = 0;
    for (size_t i = 0; i < a.size(); ++i) differing += a[i] != b[i];
    EXPECT_EQ(differing, 0u);
}

}  // namespace
