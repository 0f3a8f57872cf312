// glTF 2.0 loading: documents built here byte by byte (every accessor layout, node transforms,
// strips and fans, sparse accessors, quantised positions, meshopt-compressed buffers, .gltf with
// external and embedded buffers, .glb), checked against exact expectations; malformed documents
// must fail naming the object; the shared temple and diorama must equal their PLY conversions.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <string>
#include <tuple>
#include <vector>

#include "bvhforge/error.h"
#include "bvhforge/tools/mesh_io.h"
#include "io/base64.h"
#include "io/io_test_helpers.h"
#include "support/test_support.h"

#if BVHF_HAVE_GLTF
#include <meshoptimizer.h>

#include <nlohmann/json.hpp>
#endif

namespace bvhf_test::io {
namespace {

using bvhforge::Mesh;
using bvhforge::MeshScene;
using bvhforge::TriangleIndices;
using bvhforge::Vec3;

#if !BVHF_HAVE_GLTF

TEST(GltfLoader, ABuildWithoutGltfRefusesItSayingWhy) {
    const std::string path = scratch_dir("gltf") + "/a.gltf";
    write_file(path, R"({"asset": {"version": "2.0"}})");
    expect_load_error(path, {"built without tinygltf"});
}

#else

using Json = nlohmann::json;

constexpr int kFloat = 5126, kUByte = 5121, kUShort = 5123, kUInt = 5125, kShort = 5122;


template <class T>
std::string bytes_of(const std::vector<T>& values) {
    return std::string(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(T));
}

/// A glTF document under construction: one binary blob (buffer 0) that views are appended to.
class Gltf {
public:
    Gltf() { doc_ = {{"asset", {{"version", "2.0"}}}}; }

    /// Appends `bytes` (4-byte aligned) as a buffer view; returns its index.
    int view(const std::string& bytes, int stride = 0) {
        while (blob_.size() % 4) blob_ += '\0';
        Json v = {{"buffer", 0}, {"byteOffset", blob_.size()}, {"byteLength", bytes.size()}};
        if (stride) v["byteStride"] = stride;
        blob_ += bytes;
        doc_["bufferViews"].push_back(v);
        return static_cast<int>(doc_["bufferViews"].size()) - 1;
    }
    int accessor(int view, int component_type, size_t count, const std::string& type, bool normalized = false,
                 size_t offset = 0) {
        Json a = {{"componentType", component_type}, {"count", count}, {"type", type}};
        if (view >= 0) a["bufferView"] = view;
        if (offset) a["byteOffset"] = offset;
        if (normalized) a["normalized"] = true;
        doc_["accessors"].push_back(a);
        return static_cast<int>(doc_["accessors"].size()) - 1;
    }
    int positions(const std::vector<float>& xyz) { return accessor(view(bytes_of(xyz)), kFloat, xyz.size() / 3, "VEC3"); }
    template <class T>
    int indices(const std::vector<T>& values, int type) { return accessor(view(bytes_of(values)), type, values.size(), "SCALAR"); }
    /// A mesh of one primitive per (position, indices or -1, mode) triple.
    int mesh(const std::vector<std::tuple<int, int, int>>& primitives) {
        Json m = {{"primitives", Json::array()}};
        for (auto [pos, idx, mode] : primitives) {
            Json p = {{"attributes", {{"POSITION", pos}}}};
            if (idx >= 0) p["indices"] = idx;
            if (mode != 4) p["mode"] = mode;
            m["primitives"].push_back(p);
        }
        doc_["meshes"].push_back(m);
        return static_cast<int>(doc_["meshes"].size()) - 1;
    }
    int node(Json n) {
        doc_["nodes"].push_back(std::move(n));
        return static_cast<int>(doc_["nodes"].size()) - 1;
    }
    void scene(const std::vector<int>& roots) {
        doc_["scenes"].push_back({{"nodes", roots}});
        doc_["scene"] = doc_["scenes"].size() - 1;
    }
    Json& doc() { return doc_; }
    std::string& blob() { return blob_; }

    /// A .gltf with the blob embedded as a data URI.
    std::string embedded() const {
        Json d = doc_;
        d["buffers"] = Json::array({{{"byteLength", blob_.size()}, {"uri", "data:application/octet-stream;base64," + base64(blob_)}}});
        return d.dump(1);
    }
    /// A .gltf whose blob lies in `bin_name` beside it (written by the caller).
    std::string external(const std::string& bin_name) const {
        Json d = doc_;
        d["buffers"] = Json::array({{{"byteLength", blob_.size()}, {"uri", bin_name}}});
        return d.dump();
    }
    /// A .glb holding the blob as its BIN chunk (buffer 0), with `buffers` as the buffer list
    /// (by default the BIN chunk alone).
    std::string glb(Json buffers = nullptr) const {
        Json d = doc_;
        d["buffers"] = buffers.is_null() ? Json::array({{{"byteLength", blob_.size()}}}) : buffers;
        std::string json = d.dump(), bin = blob_;
        while (json.size() % 4) json += ' ';
        while (bin.size() % 4) bin += '\0';
        std::string out;
        auto u32 = [&](uint32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); };
        u32(0x46546C67);
        u32(2);
        u32(static_cast<uint32_t>(12 + 8 + json.size() + 8 + bin.size()));
        u32(static_cast<uint32_t>(json.size()));
        u32(0x4E4F534A);
        out += json;
        u32(static_cast<uint32_t>(bin.size()));
        u32(0x004E4942);
        out += bin;
        return out;
    }

private:
    Json doc_;
    std::string blob_;
};

std::string write_gltf(const std::string& tag, const std::string& name, const std::string& content) {
    const std::string path = scratch_dir(tag) + "/" + name;
    write_file(path, content);
    return path;
}

Json translate(double x, double y, double z) { return {{"translation", {x, y, z}}}; }

/// The unit square in z = 0 as four vertices (two triangles when indexed 0 1 2, 0 2 3).
const std::vector<float> kSquare = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
const std::vector<Vec3> kSquareVertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};

TEST(GltfLoader, ReadsIndexedTrianglesOfEveryIndexTypeAndNonIndexedOnes) {
    Gltf g;
    const int pos = g.positions(kSquare);
    const int m8 = g.mesh({{pos, g.indices(std::vector<uint8_t>{0, 1, 2, 0, 2, 3}, kUByte), 4}});
    const int m16 = g.mesh({{pos, g.indices(std::vector<uint16_t>{0, 1, 2, 0, 2, 3}, kUShort), 4}});
    const int m32 = g.mesh({{pos, g.indices(std::vector<uint32_t>{0, 1, 2, 0, 2, 3}, kUInt), 4}});
    const int plain = g.mesh({{g.positions({0, 0, 0, 1, 0, 0, 1, 1, 0}), -1, 4}});
    g.scene({g.node({{"mesh", m8}}), g.node({{"mesh", m16}}), g.node({{"mesh", m32}}), g.node({{"mesh", plain}})});
    const MeshScene scene = bvhforge::load_mesh_scene(write_gltf("gltf", "a.gltf", g.embedded()));
    ASSERT_EQ(scene.meshes.size(), 4u);
    ASSERT_EQ(scene.instances.size(), 4u);
    for (int m = 0; m < 3; ++m) expect_mesh(scene.meshes[m], kSquareVertices, {{0, 1, 2}, {0, 2, 3}});
    expect_mesh(scene.meshes[3], {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}}, {{0, 1, 2}});
    for (const auto& instance : scene.instances) EXPECT_EQ(instance.object_to_world, bvhforge::MeshInstance{}.object_to_world);
}

TEST(GltfLoader, GlbExternalAndEmbeddedBuffersLoadTheSameMesh) {
    Gltf g;
    g.scene({g.node({{"mesh", g.mesh({{g.positions(kSquare), g.indices(std::vector<uint16_t>{0, 1, 2, 0, 2, 3}, kUShort), 4}})}})});
    const std::string dir = scratch_dir("gltf-ext");
    write_file(dir + "/square.bin", g.blob());
    write_file(dir + "/square.gltf", g.external("square.bin"));
    for (const std::string& path : {dir + "/square.gltf", write_gltf("gltf", "a.glb", g.glb()),
                                    write_gltf("gltf", "b.gltf", g.embedded())}) {
        SCOPED_TRACE(path);
        const Mesh mesh = bvhforge::load_mesh(path);
        expect_mesh(mesh, kSquareVertices, {{0, 1, 2}, {0, 2, 3}});
        EXPECT_EQ(mesh.name, path);
    }
}

TEST(GltfLoader, StripsAndFansBecomeTrianglesInTheSpecsOrder) {
    Gltf g;
    // Five vertices; a strip gives (0 1 2) (1 3 2) (2 3 4), a fan (1 2 0) (2 3 0) (3 4 0)
    // (glTF 2.0 spec 3.7.2.1).
    const int pos = g.positions({0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0, 0, 2, 0});
    const int strip = g.mesh({{pos, -1, 5}});
    const int fan = g.mesh({{pos, -1, 6}});
    const int lines = g.mesh({{pos, -1, 1}});  // lines: no triangles
    g.scene({g.node({{"mesh", strip}}), g.node({{"mesh", fan}}), g.node({{"mesh", lines}})});
    const MeshScene scene = bvhforge::load_mesh_scene(write_gltf("gltf", "a.gltf", g.embedded()));
    ASSERT_EQ(scene.meshes.size(), 3u);
    EXPECT_EQ(scene.meshes[0].triangles.size(), 3u);
    EXPECT_TRUE(scene.meshes[0].triangles[0] == (TriangleIndices{0, 1, 2}));
    EXPECT_TRUE(scene.meshes[0].triangles[1] == (TriangleIndices{1, 3, 2}));
    EXPECT_TRUE(scene.meshes[0].triangles[2] == (TriangleIndices{2, 3, 4}));
    ASSERT_EQ(scene.meshes[1].triangles.size(), 3u);
    EXPECT_TRUE(scene.meshes[1].triangles[0] == (TriangleIndices{1, 2, 0}));
    EXPECT_TRUE(scene.meshes[1].triangles[2] == (TriangleIndices{3, 4, 0}));
    EXPECT_TRUE(scene.meshes[2].triangles.empty());
}

TEST(GltfLoader, NodeTransformsComposeDownTheTreeAndReusedMeshesBecomeInstances) {
    Gltf g;
    const int mesh = g.mesh({{g.positions({1, 0, 0, 0, 1, 0, 0, 0, 1}), -1, 4}});
    // Child: rotation of 90 degrees about z (quaternion x y z w) and scale 2, under a parent
    // translated by (10, 0, 0). A sibling shows the same mesh through a column-major matrix
    // translating by (0, 0, 5).
    const double h = std::sqrt(0.5);
    Json child = {{"mesh", mesh}, {"rotation", {0, 0, h, h}}, {"scale", {2, 2, 2}}, {"name", "turned"}};
    const int c = g.node(child);
    Json parent = translate(10, 0, 0);
    parent["children"] = {c};
    const int p = g.node(parent);
    const int m = g.node({{"mesh", mesh}, {"matrix", {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 5, 1}}});
    g.scene({p, m});
    const MeshScene scene = bvhforge::load_mesh_scene(write_gltf("gltf", "a.gltf", g.embedded()));
    ASSERT_EQ(scene.meshes.size(), 1u);
    ASSERT_EQ(scene.instances.size(), 2u);
    EXPECT_EQ(scene.instances[0].name, "turned");
    const Mesh flat = bvhforge::flatten_mesh_scene(scene, "flat");
    ASSERT_EQ(flat.vertices.size(), 6u);
    ASSERT_EQ(flat.triangles.size(), 2u);
    // (1,0,0) -> rotate -> (0,1,0) -> scale -> (0,2,0) -> + (10,0,0).
    const Vec3 expected[6] = {{10, 2, 0}, {8, 0, 0}, {10, 0, 2}, {1, 0, 5}, {0, 1, 5}, {0, 0, 6}};
    for (int i = 0; i < 6; ++i) {
        EXPECT_NEAR(flat.vertices[i].x, expected[i].x, 1e-6) << i;
        EXPECT_NEAR(flat.vertices[i].y, expected[i].y, 1e-6) << i;
        EXPECT_NEAR(flat.vertices[i].z, expected[i].z, 1e-6) << i;
    }
    EXPECT_TRUE(flat.triangles[1] == (TriangleIndices{3, 4, 5}));
}

TEST(GltfLoader, AMirroringTransformKeepsTheFacesOrientation) {
    Gltf g;
    const int mesh = g.mesh({{g.positions({0, 0, 0, 1, 0, 0, 0, 1, 0}), -1, 4}});  // normal +z
    g.scene({g.node({{"mesh", mesh}, {"scale", {-1, 1, 1}}})});
    const Mesh flat = bvhforge::load_mesh(write_gltf("gltf", "a.gltf", g.embedded()));
    ASSERT_EQ(flat.triangles.size(), 1u);
    const TriangleIndices t = flat.triangles[0];
    const Vec3 a = flat.vertices[t.v0], b = flat.vertices[t.v1], c = flat.vertices[t.v2];
    const double nz = double(b.x - a.x) * (c.y - a.y) - double(b.y - a.y) * (c.x - a.x);
    EXPECT_GT(nz, 0) << "the mirrored triangle faces -z: its winding was not reversed";
}

TEST(GltfLoader, SparseAccessorsAndQuantisedPositionsAreRead) {
    Gltf g;
    // Sparse, without a base view: zeros, with element 2 set to (4, 5, 6).
    const int sparse = g.accessor(-1, kFloat, 3, "VEC3");
    g.doc()["accessors"][sparse]["sparse"] = {
        {"count", 1},
        {"indices", {{"bufferView", g.view(bytes_of(std::vector<uint16_t>{2, 0}))}, {"componentType", kUShort}}},
        {"values", {{"bufferView", g.view(bytes_of(std::vector<float>{4, 5, 6}))}}}};
    // KHR_mesh_quantization: normalised int16 (32767 -> 1, -32768 -> -1) and plain uint8, both
    // with a 4-byte-aligned stride (8 and 4 bytes).
    const int snorm = g.accessor(g.view(bytes_of(std::vector<int16_t>{32767, 0, 0, 0, 0, -32768, 0, 0, 0, 0, 16384, 0}), 8),
                                 kShort, 3, "VEC3", true);
    const int bytes = g.accessor(g.view(bytes_of(std::vector<uint8_t>{1, 2, 3, 0, 4, 5, 6, 0, 7, 8, 9, 0}), 4), kUByte, 3, "VEC3");
    g.doc()["extensionsUsed"] = {"KHR_mesh_quantization"};
    g.doc()["extensionsRequired"] = {"KHR_mesh_quantization"};
    g.scene({g.node({{"mesh", g.mesh({{sparse, -1, 4}, {snorm, -1, 4}, {bytes, -1, 4}})}})});
    const MeshScene scene = bvhforge::load_mesh_scene(write_gltf("gltf", "a.gltf", g.embedded()));
    ASSERT_EQ(scene.meshes.size(), 1u);
    expect_mesh(scene.meshes[0],
                {{0, 0, 0}, {0, 0, 0}, {4, 5, 6}, {1, 0, 0}, {0, -1, 0}, {0, 0, static_cast<float>(16384.0 / 32767)},
                 {1, 2, 3}, {4, 5, 6}, {7, 8, 9}},
                {{0, 1, 2}, {3, 4, 5}, {6, 7, 8}});
}

TEST(GltfLoader, TheDefaultSceneChoosesTheRootsAndNoSceneMeansEveryRoot) {
    Gltf g;
    const int a = g.mesh({{g.positions({0, 0, 0, 1, 0, 0, 0, 1, 0}), -1, 4}});
    const int b = g.mesh({{g.positions({0, 0, 1, 1, 0, 1, 0, 1, 1, 5, 5, 5, 6, 5, 5, 5, 6, 5}), -1, 4}});
    const int na = g.node({{"mesh", a}}), nb = g.node({{"mesh", b}});
    g.scene({na});
    g.scene({nb});  // scene 1 becomes the default
    const Mesh second = bvhforge::load_mesh(write_gltf("gltf", "a.gltf", g.embedded()));
    EXPECT_EQ(second.triangles.size(), 2u);
    g.doc().erase("scenes");
    g.doc().erase("scene");
    const MeshScene all = bvhforge::load_mesh_scene(write_gltf("gltf", "b.gltf", g.embedded()));
    EXPECT_EQ(all.instances.size(), 2u);
}

TEST(GltfLoader, MeshoptCompressedBuffersDecodeToTheOriginalData) {
    // A 100-vertex grid, its positions and indices compressed with meshoptimizer's encoders into
    // buffer 0; buffer 1 is the extension's fallback buffer, which holds no data.
    std::vector<float> xyz;
    std::vector<uint32_t> tri;
    const int n = 10;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) xyz.insert(xyz.end(), {float(i) * 0.5f, float(j) * 0.25f, float((i * j) % 7)});
    for (int j = 0; j + 1 < n; ++j)
        for (int i = 0; i + 1 < n; ++i) {
            const uint32_t v = j * n + i;
            tri.insert(tri.end(), {v, v + 1, v + n + 1, v, v + n + 1, v + n});
        }
    std::vector<unsigned char> vbuf(meshopt_encodeVertexBufferBound(xyz.size() / 3, 12));
    vbuf.resize(meshopt_encodeVertexBuffer(vbuf.data(), vbuf.size(), xyz.data(), xyz.size() / 3, 12));
    std::vector<unsigned char> ibuf(meshopt_encodeIndexBufferBound(tri.size(), xyz.size() / 3));
    ibuf.resize(meshopt_encodeIndexBuffer(ibuf.data(), ibuf.size(), tri.data(), tri.size()));

    Gltf g;
    const std::string compressed(reinterpret_cast<const char*>(vbuf.data()), vbuf.size());
    const std::string compressed_indices(reinterpret_cast<const char*>(ibuf.data()), ibuf.size());
    g.view(compressed);
    const size_t index_offset = (g.blob().size() + 3) / 4 * 4;
    g.view(compressed_indices);
    Json& doc = g.doc();
    doc["bufferViews"] = Json::array();
    const size_t vbytes = xyz.size() * 4, ibytes = tri.size() * 4;
    doc["bufferViews"].push_back({{"buffer", 1}, {"byteOffset", 0}, {"byteLength", vbytes}, {"byteStride", 12},
                                  {"extensions", {{"EXT_meshopt_compression", {{"buffer", 0}, {"byteOffset", 0},
                                                                               {"byteLength", vbuf.size()}, {"byteStride", 12},
                                                                               {"mode", "ATTRIBUTES"}, {"count", xyz.size() / 3}}}}}});
    doc["bufferViews"].push_back({{"buffer", 1}, {"byteOffset", vbytes}, {"byteLength", ibytes},
                                  {"extensions", {{"EXT_meshopt_compression", {{"buffer", 0}, {"byteOffset", index_offset},
                                                                               {"byteLength", ibuf.size()}, {"byteStride", 4},
                                                                               {"mode", "TRIANGLES"}, {"count", tri.size()}}}}}});
    const int pos = g.accessor(0, kFloat, xyz.size() / 3, "VEC3");
    const int idx = g.accessor(1, kUInt, tri.size(), "SCALAR");
    g.scene({g.node({{"mesh", g.mesh({{pos, idx, 4}})}})});
    doc["extensionsUsed"] = {"EXT_meshopt_compression"};
    doc["extensionsRequired"] = {"EXT_meshopt_compression"};
    // The GLB's buffers: the BIN chunk, and the fallback buffer of the decoded size.
    const std::string glb = g.glb(Json::array(
        {{{"byteLength", g.blob().size()}},
         {{"byteLength", vbytes + ibytes}, {"extensions", {{"EXT_meshopt_compression", {{"fallback", true}}}}}}}));
    const Mesh mesh = bvhforge::load_mesh(write_gltf("gltf", "grid.glb", glb));
    ASSERT_EQ(mesh.vertices.size(), xyz.size() / 3);
    for (size_t v = 0; v < mesh.vertices.size(); ++v) {
        EXPECT_EQ(mesh.vertices[v].x, xyz[3 * v]) << v;
        EXPECT_EQ(mesh.vertices[v].y, xyz[3 * v + 1]) << v;
        EXPECT_EQ(mesh.vertices[v].z, xyz[3 * v + 2]) << v;
    }
    ASSERT_EQ(mesh.triangles.size(), tri.size() / 3);
    // meshopt_encodeIndexBuffer may rotate a triangle's corners (never its orientation).
    for (size_t t = 0; t < mesh.triangles.size(); ++t) {
        const TriangleIndices got = mesh.triangles[t];
        const uint32_t want[3] = {tri[3 * t], tri[3 * t + 1], tri[3 * t + 2]};
        const bool same = (got.v0 == want[0] && got.v1 == want[1] && got.v2 == want[2]) ||
                          (got.v0 == want[1] && got.v1 == want[2] && got.v2 == want[0]) ||
                          (got.v0 == want[2] && got.v1 == want[0] && got.v2 == want[1]);
        EXPECT_TRUE(same) << "triangle " << t;
    }

    // Corrupt compressed bytes: a clear error naming the buffer view, never garbage.
    std::string corrupt = glb;
    uint32_t json_size = 0;
    std::memcpy(&json_size, corrupt.data() + 12, 4);
    corrupt[20 + json_size + 8] = '\x7f';  // the vertex codec's header byte (0xa0 is its version 0)
    expect_load_error(write_gltf("gltf", "corrupt.glb", corrupt), {"buffer view 0", "corrupt compressed data"});

    // Index counts not a multiple of 3 in mode TRIANGLES (meshoptimizer only asserts it), a
    // filter outside ATTRIBUTES mode, and fallback buffers larger than the load limit.
    const auto with = [&](const std::function<void(Json&)>& change) {
        Json buffers = Json::array({{{"byteLength", g.blob().size()}},
                                    {{"byteLength", vbytes + ibytes}, {"extensions", {{"EXT_meshopt_compression", {{"fallback", true}}}}}}});
        Json saved = doc;
        change(doc);
        const std::string bytes = g.glb(buffers);
        doc = saved;
        return bytes;
    };
    expect_load_error(write_gltf("gltf", "count.glb", with([&](Json& d) {
                          d["bufferViews"][1]["extensions"]["EXT_meshopt_compression"]["count"] = tri.size() - 2;
                      })),
                      {"buffer view 1", "not a multiple of 3"});
    expect_load_error(write_gltf("gltf", "filter.glb", with([&](Json& d) {
                          d["bufferViews"][1]["extensions"]["EXT_meshopt_compression"]["filter"] = "OCTAHEDRAL";
                      })),
                      {"buffer view 1", "ATTRIBUTES only"});
    bvhforge::LoadOptions small;
    small.max_decompressed_bytes = 1000;
    expect_load_error_with(write_gltf("gltf", "big.glb", glb), small, {"fallback buffers declare", "limit"});
}

/// A one-triangle document to break in one place.
Gltf one_triangle() {
    Gltf g;
    g.scene({g.node({{"mesh", g.mesh({{g.positions({0, 0, 0, 1, 0, 0, 0, 1, 0}), g.indices(std::vector<uint16_t>{0, 1, 2}, kUShort), 4}})}})});
    return g;
}

TEST(GltfLoader, MalformedDocumentsFailNamingTheObject) {
    {
        Gltf g = one_triangle();
        g.blob()[12 * 3] = 7;  // index 0 -> 7, beyond 3 vertices
        expect_load_error(write_gltf("gltf-bad", "index.gltf", g.embedded()), {"mesh 0 primitive 0", "index 0 is 7", "3 vertices"});
    }
    {
        Gltf g = one_triangle();
        g.doc()["accessors"][0]["count"] = 4;  // 4 positions in a 36-byte view
        expect_load_error(write_gltf("gltf-bad", "count.gltf", g.embedded()), {"accessor 0", "run past buffer view 0"});
    }
    {
        Gltf g = one_triangle();
        g.doc()["accessors"][0]["type"] = "VEC2";
        expect_load_error(write_gltf("gltf-bad", "type.gltf", g.embedded()), {"POSITION", "2 components"});
    }
    {
        Gltf g = one_triangle();
        const float nan = std::nanf("");
        std::memcpy(&g.blob()[4], &nan, 4);
        expect_load_error(write_gltf("gltf-bad", "nan.gltf", g.embedded()), {"vertex 0 is not finite"});
    }
    {
        Gltf g = one_triangle();
        g.doc()["nodes"][0]["children"] = {0};
        expect_load_error(write_gltf("gltf-bad", "cycle.gltf", g.embedded()), {"node 0 is reached twice"});
    }
    {
        Gltf g = one_triangle();
        g.doc()["nodes"][0]["matrix"] = {1, 0, 0, 1, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
        expect_load_error(write_gltf("gltf-bad", "projective.gltf", g.embedded()), {"node 0", "not affine"});
    }
    {
        Gltf g = one_triangle();
        g.doc()["extensionsRequired"] = {"KHR_draco_mesh_compression"};
        expect_load_error(write_gltf("gltf-bad", "draco.gltf", g.embedded()), {"requires KHR_draco_mesh_compression"});
    }
    {
        Gltf g = one_triangle();
        g.doc()["meshes"][0]["primitives"][0]["mode"] = 1;  // lines
        expect_load_error(write_gltf("gltf-bad", "lines.gltf", g.embedded()), {"no triangles"});
    }
    {
        Gltf g = one_triangle();
        g.doc()["accessors"][0]["byteOffset"] = 18446744073709547520ull;  // 2^64 - 4096: must not wrap around
        expect_load_error(write_gltf("gltf-bad", "offset.gltf", g.embedded()), {"accessor 0", "run past buffer view 0"});
    }
    {
        Gltf g = one_triangle();  // a sparse accessor with a negative offset into its indices
        g.doc()["accessors"][0]["sparse"] = {{"count", 1},
                                             {"indices", {{"bufferView", 1}, {"componentType", kUShort}, {"byteOffset", -100}}},
                                             {"values", {{"bufferView", 0}}}};
        expect_load_error(write_gltf("gltf-bad", "sparse.gltf", g.embedded()), {"sparse indices", "run past"});
    }
    {
        Gltf g = one_triangle();  // no view, 2^30 zero positions: beyond a 1 MiB limit
        g.doc()["accessors"][0].erase("bufferView");
        g.doc()["accessors"][0]["count"] = 1u << 30;
        bvhforge::LoadOptions small;
        small.max_decompressed_bytes = 1u << 20;
        expect_load_error_with(write_gltf("gltf-bad", "viewless.gltf", g.embedded()), small, {"without a buffer view", "limit"});
    }
    {
        Gltf g = one_triangle();
        expect_load_error(write_gltf("gltf-bad", "missing.gltf", g.external("absent.bin")), {"absent.bin"});
        const std::string json = g.embedded();
        expect_load_error(write_gltf("gltf-bad", "cut.gltf", json.substr(0, json.size() / 2)), {"JSON does not parse"});
        const std::string glb = g.glb();
        expect_load_error(write_gltf("gltf-bad", "cut.glb", glb.substr(0, glb.size() - 8)), {"truncated GLB"});
        expect_load_error(write_gltf("gltf-bad", "header.glb", glb.substr(0, 10)), {"truncated GLB"});
    }
}

TEST(GltfLoader, ObjAndPlyFilesAreOneMeshPlacedOnce) {
    const std::string path = scratch_dir("gltf") + "/t.obj";
    write_file(path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    const MeshScene scene = bvhforge::load_mesh_scene(path);
    ASSERT_EQ(scene.meshes.size(), 1u);
    ASSERT_EQ(scene.instances.size(), 1u);
    EXPECT_EQ(scene.instances[0].mesh, 0u);
    EXPECT_EQ(scene.meshes[0].name, path);
}

/// The triangles of a mesh as sorted corner coordinates, sorted: equal for two meshes that hold
/// the same triangles whatever their vertex numbering, welding, triangle order or corner rotation.
std::vector<std::array<float, 9>> triangle_set(const Mesh& mesh) {
    std::vector<std::array<float, 9>> out;
    out.reserve(mesh.triangles.size());
    for (const TriangleIndices& t : mesh.triangles) {
        std::array<std::array<float, 3>, 3> c;
        const uint32_t ids[3] = {t.v0, t.v1, t.v2};
        for (int k = 0; k < 3; ++k) c[k] = {mesh.vertices[ids[k]].x, mesh.vertices[ids[k]].y, mesh.vertices[ids[k]].z};
        // Rotate so the smallest corner leads (keeps the orientation).
        const int lead = static_cast<int>(std::min_element(c.begin(), c.end()) - c.begin());
        std::array<float, 9> row;
        for (int k = 0; k < 3; ++k)
            for (int a = 0; a < 3; ++a) row[3 * k + a] = c[(lead + k) % 3][a];
        out.push_back(row);
    }
    std::sort(out.begin(), out.end());
    return out;
}

TEST(GltfLoader, TheSharedTempleAndDioramaEqualTheirPlyConversions) {
    const std::pair<const char*, const char*> pairs[] = {
        {"data/meshes/architectural/originals/japanese-temple/scene.gltf", "data/meshes/architectural/japanese-temple.ply"},
        {"data/meshes/architectural/originals/sd-macross-city-standoff-diorama.glb",
         "data/meshes/architectural/sd-macross-city-standoff-diorama.ply"}};
    for (const auto& [gltf, ply] : pairs) {
        BVHF_SHARED_OR_SKIP(gltf_path, gltf);
        BVHF_SHARED_OR_SKIP(ply_path, ply);
        SCOPED_TRACE(gltf);
        const Mesh a = bvhforge::load_mesh(gltf_path), b = bvhforge::load_mesh(ply_path);
        ASSERT_EQ(a.triangles.size(), b.triangles.size());
        const bvhforge::MeshStats sa = bvhforge::mesh_stats(a), sb = bvhforge::mesh_stats(b);
        EXPECT_TRUE(sa.bounds.lo == sb.bounds.lo && sa.bounds.hi == sb.bounds.hi);
        const auto ta = triangle_set(a), tb = triangle_set(b);
        size_t differing = 0;
        for (size_t i = 0; i < ta.size(); ++i) differing += ta[i] != tb[i];
        EXPECT_EQ(differing, 0u) << "of " << ta.size() << " triangles";
    }
}


#endif

}  // namespace
}  // namespace bvhf_test::io
