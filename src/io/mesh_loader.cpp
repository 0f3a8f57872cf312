// load_mesh: reads the file (gunzipping transparently), picks the format from the content and
// hands the bytes to that format's parser.
#include <algorithm>
#include <cctype>
#include <string>
#include <string_view>

#include "bvhforge/error.h"
#include "bvhforge/tools/mesh_io.h"
#include "io/mesh_formats.h"

namespace bvhforge {
namespace {

enum class MeshFormat { Ply, Obj, Unknown };

bool ends_with_nocase(std::string_view s, std::string_view suffix) {
    return s.size() >= suffix.size() &&
           std::equal(suffix.begin(), suffix.end(), s.end() - static_cast<std::ptrdiff_t>(suffix.size()),
                      [](char a, char b) { return std::tolower(static_cast<unsigned char>(a)) == b; });
}

/// PLY files say so on their first line. OBJ has no magic: trust the name (with any .gz taken
/// off, since gzip is already undone) or a first statement that is an OBJ keyword.
MeshFormat detect_format(std::string_view bytes, std::string_view path) {
    if (bytes.starts_with("ply\n") || bytes.starts_with("ply\r\n")) return MeshFormat::Ply;
    if (ends_with_nocase(path, ".gz")) path.remove_suffix(3);
    if (ends_with_nocase(path, ".obj") || io::looks_like_obj(bytes)) return MeshFormat::Obj;
    return MeshFormat::Unknown;
}

}  // namespace

Mesh load_mesh(const std::string& path) {
    const std::string bytes = io::read_file_bytes(path);
    if (bytes.empty()) throw Error(located(path, 0, "empty file"));
    Mesh mesh;
    switch (detect_format(bytes, path)) {
        case MeshFormat::Ply: mesh = io::parse_ply(bytes, path); break;
        case MeshFormat::Obj: mesh = io::parse_obj(bytes, path); break;
        case MeshFormat::Unknown:
            throw Error(located(path, 0, "unknown mesh format (neither PLY, which starts with a 'ply' line, nor OBJ)"));
    }
    // Every builder needs at least one triangle; say so here, where the file is still known.
    if (mesh.triangles.empty()) throw Error(located(path, 0, "the file holds no triangles"));
    mesh.name = path;
    return mesh;
}

}  // namespace bvhforge
