// load_mesh: reads the file (gunzipping transparently, within a size limit), picks the format from
// the content and hands the bytes to that format's parser.
#include <algorithm>
#include <cctype>
#include <new>
#include <string>
#include <string_view>

#include "bvhforge/error.h"
#include "bvhforge/tools/mesh_io.h"
#include "io/mesh_formats.h"
#include "io/text_encoding.h"

namespace bvhforge {
namespace {

enum class MeshFormat { Ply, Obj, Unknown, Undecided };

bool ends_with_nocase(std::string_view s, std::string_view suffix) {
    return s.size() >= suffix.size() &&
           std::equal(suffix.begin(), suffix.end(), s.end() - static_cast<std::ptrdiff_t>(suffix.size()),
                      [](char a, char b) { return std::tolower(static_cast<unsigned char>(a)) == b; });
}

/// PLY files say so on their first line. OBJ has no magic: trust the name (with any .gz taken
/// off, since gzip is already undone) or a first statement that is an OBJ keyword. Undecided: the
/// text (a head of the file, when sniffing) holds only blanks and comments so far.
MeshFormat detect_format(std::string_view bytes, std::string_view path) {
    bytes = io::skip_utf8_bom(bytes);
    if (bytes.starts_with("ply\n") || bytes.starts_with("ply\r\n")) return MeshFormat::Ply;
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
    throw Error(located(path, 0, "unknown mesh format (neither PLY, which starts with a 'ply' line, nor OBJ)"));
}

Mesh parse_content(std::string_view bytes, const std::string& path) {
    if (bytes.empty()) throw Error(located(path, 0, "empty file"));
    io::reject_wide_encoding(bytes, path);
    Mesh mesh;
    switch (detect_format(bytes, path)) {
        case MeshFormat::Ply: mesh = io::parse_ply(bytes, path); break;
        case MeshFormat::Obj: mesh = io::parse_obj(bytes, path); break;
        case MeshFormat::Unknown:
        case MeshFormat::Undecided: unknown_format(path);
    }
    // Every builder needs at least one triangle; say so here, where the file is still known.
    if (mesh.triangles.empty()) throw Error(located(path, 0, "the file holds no triangles"));
    mesh.name = path;
    return mesh;
}

/// parse_content, with running out of memory reported against the file.
Mesh parse_content_or_out_of_memory(std::string_view bytes, const std::string& path) {
    try {
        return parse_content(bytes, path);
    } catch (const std::bad_alloc&) {
        throw OutOfMemory(located(path, 0, "out of memory parsing " + std::to_string(bytes.size()) + " bytes of mesh data"));
    } catch (const std::length_error&) {
        throw OutOfMemory(located(path, 0, "out of memory parsing " + std::to_string(bytes.size()) + " bytes of mesh data"));
    }
}

}  // namespace

namespace io {

void check_mesh_head(std::string_view head, const std::string& path) {
    reject_wide_encoding(head, path);
    if (detect_format(head, path) == MeshFormat::Unknown) unknown_format(path);
}

Mesh load_mesh_from_memory(std::string_view file_bytes, const std::string& path, const LoadOptions& options) {
    if (!is_gzip(file_bytes)) {
        check_mesh_head(file_bytes.substr(0, kSniffBytes), path);
        return parse_content_or_out_of_memory(file_bytes, path);
    }
    const std::string bytes = gunzip(file_bytes, path, options, [&](std::string_view head) { check_mesh_head(head, path); });
    return parse_content_or_out_of_memory(bytes, path);
}

}  // namespace io

Mesh load_mesh(const std::string& path, const LoadOptions& options) {
    const std::string bytes = io::read_file_bytes(path, options, [&](std::string_view head) { io::check_mesh_head(head, path); });
    return parse_content_or_out_of_memory(bytes, path);
}

}  // namespace bvhforge
