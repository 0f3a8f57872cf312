// Internal interface of the mesh loaders: reading a file's bytes and one parser per format.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "bvhforge/tools/mesh_io.h"

namespace bvhforge::io {

/// Vertex indices are 32-bit, so a mesh holds at most this many vertices.
inline constexpr uint64_t kMaxVertices = 0xFFFFFFFFull;

/// The whole content of a file, gunzipped when the content is gzip (plain files pass through).
/// Throws Error naming the file when it cannot be opened or read, or the gzip stream is corrupt or
/// truncated.
std::string read_file_bytes(const std::string& path);

/// True when the first statement of the text is an OBJ keyword (v, f, o, g, ...).
bool looks_like_obj(std::string_view text);

/// Parsers: `path` only names the file in messages. The result has vertices and triangles, every
/// index in range and every coordinate finite, but may have no triangles; name is left empty.
Mesh parse_obj(std::string_view text, const std::string& path);
Mesh parse_ply(std::string_view bytes, const std::string& path);

}  // namespace bvhforge::io
