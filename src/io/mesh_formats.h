// Internal interface of the mesh loaders: reading a file's bytes (inflating gzip within a limit)
// and one parser per format.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>

#include "bvhforge/tools/mesh_io.h"

namespace bvhforge::io {

/// Vertex indices are 32-bit, so a mesh holds at most this many vertices.
inline constexpr uint64_t kMaxVertices = 0xFFFFFFFFull;

/// How much of the content the format is sniffed from before the rest is read or inflated.
inline constexpr size_t kSniffBytes = size_t(64) << 10;

/// Called once with the first kSniffBytes of the content (all of it when shorter) before the rest
/// is read; it throws to stop reading.
using HeadCheck = std::function<void(std::string_view head)>;

/// True when the bytes start with the gzip magic (1f 8b).
bool is_gzip(std::string_view bytes);

/// The whole content of a file, gunzipped when the content is gzip (plain files pass through).
/// Throws Error naming the file when it cannot be opened or read, the gzip stream is corrupt or
/// truncated or inflates to more than max_decompressed_bytes, and OutOfMemory naming the file and
/// the size reached when memory runs out.
std::string read_file_bytes(const std::string& path, const LoadOptions& options = {},
                            const HeadCheck& check_head = {});

/// Inflates gzip data held in memory (one or more members), with the errors and limits of
/// read_file_bytes; `path` only names the data in messages.
std::string gunzip(std::string_view compressed, const std::string& path, const LoadOptions& options = {},
                   const HeadCheck& check_head = {});

/// The checks load_mesh makes on the first bytes of a file's content: no UTF-16 or UTF-32, and a
/// format it knows (judged by the content and, for OBJ, the name). Throws Error naming the file.
void check_mesh_head(std::string_view head, const std::string& path);

/// load_mesh on content already in memory (gzip or plain), for the fuzzers and tests: inflates,
/// checks, parses, requires a triangle. The mesh is named `path`.
Mesh load_mesh_from_memory(std::string_view file_bytes, const std::string& path, const LoadOptions& options = {});

/// What the first statement of a text says about it being OBJ.
enum class ObjGuess { Obj, NotObj, Undecided };
/// Obj when the first statement is an OBJ keyword (v, f, o, g, ...), NotObj when it is something
/// else, Undecided when the text holds no statement (only blanks and comments).
ObjGuess guess_obj(std::string_view text);

/// Parsers: `path` only names the file in messages. The result has vertices and triangles, every
/// index in range and every coordinate finite, but may have no triangles; name is left empty.
/// Both skip a UTF-8 byte-order mark and refuse UTF-16 and UTF-32 text.
Mesh parse_obj(std::string_view text, const std::string& path);
Mesh parse_ply(std::string_view bytes, const std::string& path);

/// True when the bytes start with the GLB magic ("glTF").
bool is_glb(std::string_view bytes);
/// glTF 2.0, JSON (external buffers are read relative to the folder of `path`) or GLB. The meshes
/// are named "<path>#mesh<glTF index>". Throws Error naming the file and the glTF object; sizes
/// the file declares but does not hold (meshopt fallback buffers, accessors without a view) are
/// bounded by options.max_decompressed_bytes.
MeshScene parse_gltf(std::string_view bytes, const std::string& path, const LoadOptions& options = {});

}  // namespace bvhforge::io
