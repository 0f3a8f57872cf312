// load_mesh and load_mesh_scene: read the file (gunzipping transparently, within a size limit),
// pick the format from the content and hand the bytes to that format's parser; flattening a scene.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <new>
#include <string>
#include <string_view>

#include "bvhforge/error.h"
#include "bvhforge/tools/mesh_io.h"
#include "io/mesh_formats.h"
#include "io/text_encoding.h"

namespace bvhforge {
namespace {

enum class MeshFormat { Ply, Obj, Gltf, Unknown, Undecided };

bool ends_with_nocase(std::string_view s, std::string_view suffix) {
    return s.size() >= suffix.size() &&
           std::equal(suffix.begin(), suffix.end(), s.end() - static_cast<std::ptrdiff_t>(suffix.size()),
                      [](char a, char b) { return std::tolower(static_cast<unsigned char>(a)) == b; });
}

/// PLY files say so on their first line, GLB files with their magic, glTF JSON with its first
/// character '{' (which no OBJ or PLY file starts with). OBJ has no magic: trust the name (with
/// any .gz taken off, since gzip is already undone) or a first statement that is an OBJ keyword.
/// Undecided: the text (a head of the file, when sniffing) holds only blanks and comments so far.
MeshFormat detect_format(std::string_view bytes, std::string_view path) {
    if (io::is_glb(bytes)) return MeshFormat::Gltf;
    bytes = io::skip_utf8_bom(bytes);
    if (bytes.starts_with("ply\n") || bytes.starts_with("ply\r\n")) return MeshFormat::Ply;
    const size_t first = bytes.find_first_not_of(" \t\r\n");
    if (first != std::string_view::npos && bytes[first] == '{') return MeshFormat::Gltf;
    if (ends_with_nocase(path, ".gz")) path.remove_suffix(3);
    if (ends_with_nocase(path, ".obj")) return MeshFormat::Obj;
    switch (io::guess_obj(bytes)) {
        case io::ObjGuess::Obj: return MeshFormat::Obj;
        case io::ObjGuess::NotObj: return MeshFormat::Unknown;
        case io::ObjGuess::Undecided: return MeshFormat::Undecided;
    }
    return MeshFormat::Unknown;
}

[[noreturn]] void unknown_format(const std::string& path) {
    throw Error(located(path, 0, "unknown mesh format (neither PLY, which starts with a 'ply' line, glTF nor OBJ)"));
}

MeshScene parse_content(std::string_view bytes, const std::string& path, const LoadOptions& options) {
    if (bytes.empty()) throw Error(located(path, 0, "empty file"));
    const MeshFormat format = detect_format(bytes, path);
    if (format != MeshFormat::Gltf) io::reject_wide_encoding(bytes, path);
    MeshScene scene;
    switch (format) {
        case MeshFormat::Ply: scene.meshes.push_back(io::parse_ply(bytes, path)); break;
        case MeshFormat::Obj: scene.meshes.push_back(io::parse_obj(bytes, path)); break;
        case MeshFormat::Gltf: scene = io::parse_gltf(bytes, path, options); break;
        case MeshFormat::Unknown:
        case MeshFormat::Undecided: unknown_format(path);
    }
    if (format != MeshFormat::Gltf) {
        scene.meshes[0].name = path;
        scene.instances.push_back({});
    }
    // Every builder needs at least one triangle; say so here, where the file is still known.
    bool any = false;
    for (const MeshInstance& instance : scene.instances) any = any || !scene.meshes[instance.mesh].triangles.empty();
    if (!any) throw Error(located(path, 0, "the file holds no triangles"));
    return scene;
}

/// parse_content, with running out of memory reported against the file.
MeshScene parse_content_or_out_of_memory(std::string_view bytes, const std::string& path, const LoadOptions& options) {
    try {
        return parse_content(bytes, path, options);
    } catch (const std::bad_alloc&) {
        throw OutOfMemory(located(path, 0, "out of memory parsing " + std::to_string(bytes.size()) + " bytes of mesh data"));
    } catch (const std::length_error&) {
        throw OutOfMemory(located(path, 0, "out of memory parsing " + std::to_string(bytes.size()) + " bytes of mesh data"));
    }
}

/// One mesh: the file's only mesh placed untransformed as it is, else the flattened scene.
Mesh single_mesh(MeshScene scene, const std::string& path) {
    if (scene.meshes.size() == 1 && scene.instances.size() == 1 && scene.instances[0].object_to_world == MeshInstance{}.object_to_world) {
        Mesh mesh = std::move(scene.meshes[0]);
        mesh.name = path;
        return mesh;
    }
    return flatten_mesh_scene(scene, path);
}

}  // namespace

namespace io {

void check_mesh_head(std::string_view head, const std::string& path) {
    if (is_glb(head)) return;  // binary: no text encoding to check
    reject_wide_encoding(head, path);
    if (detect_format(head, path) == MeshFormat::Unknown) unknown_format(path);
}

Mesh load_mesh_from_memory(std::string_view file_bytes, const std::string& path, const LoadOptions& options) {
    if (!is_gzip(file_bytes)) {
        check_mesh_head(file_bytes.substr(0, kSniffBytes), path);
        return single_mesh(parse_content_or_out_of_memory(file_bytes, path, options), path);
    }
    const std::string bytes = gunzip(file_bytes, path, options, [&](std::string_view head) { check_mesh_head(head, path); });
    return single_mesh(parse_content_or_out_of_memory(bytes, path, options), path);
}

}  // namespace io

MeshScene load_mesh_scene(const std::string& path, const LoadOptions& options) {
    const std::string bytes = io::read_file_bytes(path, options, [&](std::string_view head) { io::check_mesh_head(head, path); });
    return parse_content_or_out_of_memory(bytes, path, options);
}

Mesh load_mesh(const std::string& path, const LoadOptions& options) { return single_mesh(load_mesh_scene(path, options), path); }

Mesh flatten_mesh_scene(const MeshScene& scene, const std::string& name) {
    uint64_t vertices = 0, triangles = 0;
    for (const MeshInstance& instance : scene.instances) {
        if (instance.mesh >= scene.meshes.size())
            throw Error(located(name, 0, "instance '" + instance.name + "' names mesh " + std::to_string(instance.mesh) +
                                             " of " + std::to_string(scene.meshes.size())));
        vertices += scene.meshes[instance.mesh].vertices.size();
        triangles += scene.meshes[instance.mesh].triangles.size();
    }
    if (triangles == 0) throw Error(located(name, 0, "the scene holds no triangles"));
    if (triangles > kMaxTriangles || vertices > io::kMaxVertices)
        throw Error(located(name, 0, "the flattened scene has " + std::to_string(triangles) + " triangles and " +
                                         std::to_string(vertices) + " vertices, beyond the limits of one mesh (" +
                                         std::to_string(kMaxTriangles) + " triangles, 2^32-1 vertices)"));
    Mesh out;
    out.name = name;
    out.vertices.reserve(vertices);
    out.triangles.reserve(triangles);
    for (size_t i = 0; i < scene.instances.size(); ++i) {
        const MeshInstance& instance = scene.instances[i];
        const Mesh& mesh = scene.meshes[instance.mesh];
        const auto& m = instance.object_to_world;
        const auto base = static_cast<uint32_t>(out.vertices.size());
        for (const Vec3& v : mesh.vertices) {
            const double p[3] = {m[0] * v.x + m[1] * v.y + m[2] * v.z + m[3], m[4] * v.x + m[5] * v.y + m[6] * v.z + m[7],
                                 m[8] * v.x + m[9] * v.y + m[10] * v.z + m[11]};
            for (double c : p)
                if (!(std::fabs(c) <= 3.4028234663852886e38))
                    throw Error(located(name, 0, "instance " + std::to_string(i) + " ('" + instance.name +
                                                     "') moves a vertex to a coordinate that is not a finite float"));
            out.vertices.push_back({static_cast<float>(p[0]), static_cast<float>(p[1]), static_cast<float>(p[2])});
        }
        // A mirroring transform (negative determinant) turns faces inside out; swap two corners back.
        const double det = m[0] * (m[5] * m[10] - m[6] * m[9]) - m[1] * (m[4] * m[10] - m[6] * m[8]) +
                           m[2] * (m[4] * m[9] - m[5] * m[8]);
        for (const TriangleIndices& t : mesh.triangles)
            out.triangles.push_back(det < 0 ? TriangleIndices{base + t.v0, base + t.v2, base + t.v1}
                                            : TriangleIndices{base + t.v0, base + t.v1, base + t.v2});
    }
    return out;
}

}  // namespace bvhforge
