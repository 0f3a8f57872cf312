// Writes the fuzzers' seed corpora: the malformed corpus of tests/io (the same byte strings the
// loader tests refuse), valid tiny meshes in every syntax the parsers know (PLY ascii, binary
// little and big endian, faces and tristrips; OBJ with every reference form, BOM, CR ends,
// continuations), their gzip forms, glTF documents (JSON and GLB), cameras and scene specs.  Usage: make_seeds OUT_DIR
#include <zlib.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "io/base64.h"
#include "io/malformed_corpus.h"
#include "io/pyramid.h"

namespace {

using namespace bvhf_test::io;
namespace fs = std::filesystem;

/// gzip in memory (one member), or two members when `split` is inside the text.
std::string gzip(const std::string& bytes) {
    z_stream z{};
    deflateInit2(&z, 9, Z_DEFLATED, 16 + MAX_WBITS, 8, Z_DEFAULT_STRATEGY);
    std::string out(deflateBound(&z, bytes.size()) + 64, '\0');
    z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(bytes.data()));
    z.avail_in = static_cast<uInt>(bytes.size());
    z.next_out = reinterpret_cast<Bytef*>(out.data());
    z.avail_out = static_cast<uInt>(out.size());
    deflate(&z, Z_FINISH);
    out.resize(out.size() - z.avail_out);
    deflateEnd(&z);
    return out;
}

class SeedDir {
public:
    SeedDir(const fs::path& root, const std::string& target) : dir_(root / target) { fs::create_directories(dir_); }
    void add(const std::string& bytes) {
        std::ofstream(dir_ / ("seed-" + std::to_string(count_++)), std::ios::binary) << bytes;
    }
    int count() const { return count_; }

private:
    fs::path dir_;
    int count_ = 0;
};

std::vector<std::string> valid_objs() {
    const std::string v = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 0.5 1.25\n";
    return {
        "# pyramid\r\n" + v + "vt 0 0\nvn 0 0 1\nf 1/1 2/1/1 3//1 4\nf -5 -4 -1\nf 2 3 5\nf 3\t4 5 # side\nf 4 1 5",
        "\xEF\xBB\xBF" + v + "f 1 2 3 4\n",
        "v 0 0 0\rv 1 0 0\r# comment\rv 0 1 0\rf 1 2 3\r",
        "v 0 0 \\\n 0\nv 1 0 0\nv 0 1 0\nfo 1 \\\n 2 3\n",
        "f 1 2 3\nv +1e-3 -2.5E+2 3\nv 1 0 0 1\nv 0 1 0 0.5 0.5 0.5\no thing\ng group\ns off\nusemtl m\nmtllib a.mtl\nl 1 2\np 1\n",
        "mtllib x.mtl\ncstype bspline\ndeg 3\ncurv 0 1 1 2 \\\n 3 4\nend\n" + v + "f 1 2 3\n",
    };
}

std::vector<std::string> valid_plys() {
    std::vector<std::string> out;
    for (const char* format : kFormats) {
        out.push_back(pyramid_ply(Layout{format, "float", "uchar", "int", false}));
        out.push_back(pyramid_ply(Layout{format, "double", "ushort", "uint", true}));
        out.push_back(pyramid_ply(Layout{format, "short", "char", "ushort", false}));
        // Tristrips with a restart, a repeated index and an extra property.
        PlyWriter w(format);
        w.line("element vertex 6").line("property float x").line("property float y").line("property float z");
        w.line("element tristrips 1").line("property int material").line("property list int int vertex_indices");
        const float xy[6][2] = {{0, 0}, {1, 0}, {0, 1}, {1, 1}, {2, 0}, {2, 1}};
        for (const auto& p : xy) w.value("float", p[0]).value("float", p[1]).value("float", 0).end_item();
        w.value("int", 7).value("int", 11);
        for (int i : {0, 1, 2, 3, -1, 4, 5, 3, 3, 2, 1}) w.value("int", i);
        w.end_item();
        out.push_back(w.bytes());
    }
    out.push_back("\xEF\xBB\xBF" + out.front());
    std::string crlf = pyramid_ply(Layout{"ascii", "float", "uchar", "int", false});
    for (size_t at = crlf.find('\n'); at != std::string::npos; at = crlf.find('\n', at + 2)) crlf.insert(at, "\r");
    out.push_back(crlf);
    return out;
}


void put_u32(std::string& out, uint32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); }

/// glTF documents: a quad of four positions and six uint16 indices (48 bytes) in one buffer,
/// embedded as a data URI and as a GLB; with a node tree (TRS, matrix), a strip, a sparse accessor.
std::vector<std::string> valid_gltfs() {
    const float xyz[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
    const uint16_t idx[6] = {0, 1, 2, 0, 2, 3};
    std::string blob(reinterpret_cast<const char*>(xyz), sizeof xyz);
    blob.append(reinterpret_cast<const char*>(idx), sizeof idx);
    const std::string body =
        R"("bufferViews": [{"buffer": 0, "byteLength": 48}, {"buffer": 0, "byteOffset": 48, "byteLength": 12}],
"accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3"},
  {"bufferView": 1, "componentType": 5123, "count": 6, "type": "SCALAR"},
  {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
   "sparse": {"count": 1, "indices": {"bufferView": 1, "componentType": 5123}, "values": {"bufferView": 0}}}],
"meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]},
  {"primitives": [{"attributes": {"POSITION": 2}, "mode": 5}, {"attributes": {"POSITION": 0}, "mode": 6}]}],
"nodes": [{"mesh": 0, "children": [1]}, {"mesh": 1, "translation": [1, 2, 3], "rotation": [0, 0, 0.7071068, 0.7071068], "scale": [1, -1, 1]},
  {"mesh": 0, "matrix": [2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 2, 0, 5, 0, 0, 1]}],
"scenes": [{"nodes": [0, 2]}], "scene": 0})";
    std::vector<std::string> out;
    out.push_back(R"({"asset": {"version": "2.0"}, "buffers": [{"byteLength": 60, "uri": "data:application/octet-stream;base64,)" +
                  base64(blob) + "\"}],\n" + body);
    std::string json = R"({"asset": {"version": "2.0"}, "buffers": [{"byteLength": 60}],)" + body;
    while (json.size() % 4) json += ' ';
    std::string glb;
    put_u32(glb, 0x46546C67), put_u32(glb, 2), put_u32(glb, static_cast<uint32_t>(28 + json.size() + blob.size()));
    put_u32(glb, static_cast<uint32_t>(json.size())), put_u32(glb, 0x4E4F534A);
    glb += json;
    put_u32(glb, static_cast<uint32_t>(blob.size())), put_u32(glb, 0x004E4942);
    glb += blob;
    out.push_back(glb);
    return out;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: make_seeds OUT_DIR\n");
        return 2;
    }
    const fs::path root = argv[1];
    SeedDir obj(root, "fuzz_obj"), ply(root, "fuzz_ply"), gz(root, "fuzz_gzip"), camera(root, "fuzz_camera"),
        spec(root, "fuzz_spec"), gltf(root, "fuzz_gltf");
    for (const std::string& s : valid_gltfs()) gltf.add(s);

    for (const std::string& s : valid_objs()) {
        obj.add(s);
        gz.add(s);
        gz.add(gzip(s));
    }
    for (const std::string& s : valid_plys()) {
        ply.add(s);
        gz.add(gzip(s));
    }
    gz.add(gzip("v 0 0 0\nv 1 0 0\n") + gzip("v 0 1 0\nf 1 2 3\n") + std::string(16, '\0'));
    for (const BadFile& bad : corpus()) {
        if (bad.kind == Kind::Directory || bad.kind == Kind::Missing) continue;
        const std::string bytes = bad.bytes();
        if (bytes.size() > 8192) continue;  // small seeds only
        (bad.file.find(".obj") != std::string::npos ? obj : ply).add(bytes);
        gz.add(bad.kind == Kind::Plain ? bytes : gzip(bytes));
    }

    const std::string cam =
        "<!DOCTYPE ViewState>\n<project>\n <VCGCamera BinaryData=\"0\" FocalMm=\"34.527903\" RotationMatrix=\"0.9438581 0 "
        "-0.330351 0 -0.07586761 0.9732715 -0.2167642 0 0.3215212 0.2296576 0.9186302 0 0 0 0 1 \" TranslationVector=\"-0.03 "
        "-0.14 -0.14 1\" LensDistortion=\"0 0\" PixelSizeMm=\"0.0369161 0.0369161\" ViewportPx=\"1920 1080\" CenterPx=\"960 "
        "540\" CameraType=\"0\"/>\n <ViewSettings TrackScale=\"1\" FarPlane=\"100\" NearPlane=\"0.1\"/>\n</project>\n";
    camera.add(cam);
    camera.add("<VCGCamera FocalMm=\"34.5\" RotationMatrix=\"1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\" TranslationVector=\"0 0 0 1\" "
               "PixelSizeMm=\"0.1 0.1\" ViewportPx=\"64 48\" CenterPx=\"32 24\"/>");
    camera.add("<VCGCamera FocalMm='nan' ViewportPx='0 0'/>");
    camera.add("\xEF\xBB\xBF" + cam);

    for (const char* s : {"procedural", "procedural:triangles=10M,seed=2", "procedural:triangles=2.5m", "procedural:seed=4294967295",
                          "procedural:triangles=1e3", "procedural:triangles=", "procedural:x=1", "boxes:1M",
                          "boxes:10M,overlaps=5,seed=2", "boxes:300K,overlaps=0.5", "boxes:1,seed=0", "boxes:1G", "boxes:"}) {
        spec.add(s);
    }
    std::printf("seeds: fuzz_obj %d, fuzz_ply %d, fuzz_gzip %d, fuzz_camera %d, fuzz_spec %d, fuzz_gltf %d in %s\n", obj.count(),
                ply.count(), gz.count(), camera.count(), spec.count(), gltf.count(), root.c_str());
    return 0;
}
