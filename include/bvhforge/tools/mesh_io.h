// bvhforge tools: triangle meshes from OBJ and PLY files (optionally gzip-compressed), and their
// statistics.
#pragma once

#include <cstdint>
#include <string>

#include "bvhforge/mesh.h"

namespace bvhforge {

/// Counts and bounds for `bvhforge info`.
struct MeshStats {
    uint64_t vertices = 0;
    uint64_t triangles = 0;
    uint64_t degenerate = 0;  ///< triangles of exactly zero area (repeated or collinear vertices)
    Aabb bounds{};
    Aabb centroid_bounds{};
};

/// Computes MeshStats (assumes validate_mesh passed).
MeshStats mesh_stats(const Mesh& mesh);

/// Limits of the mesh loaders.
struct LoadOptions {
    /// A gzip file may inflate to at most this many bytes, else Error naming the file, the limit
    /// and the option (the CLI's --max-decompressed). The default, 4 GiB, is over 100 times the
    /// largest mesh of the standard workload (the 871K-triangle dragon inflates to 34 MB; a
    /// binary PLY takes about 30 bytes a triangle, so 4 GiB holds some 140M) yet stops a
    /// compression bomb before it takes the machine's memory; raise it for meshes near
    /// kMaxTriangles. Plain files are read at their size on disk, whatever the limit.
    uint64_t max_decompressed_bytes = 4ull << 30;
};

/// Loads an OBJ or PLY file, optionally gzip-compressed (detected from the content, not the name;
/// the format is checked on the first 64 KiB before the rest is inflated). A UTF-8 byte-order mark
/// is skipped; UTF-16 and UTF-32 text is refused. Throws Error naming the file and line or element
/// on any malformed input or beyond options.max_decompressed_bytes, and OutOfMemory naming the
/// file and the size reached when host memory runs out while reading or parsing.
Mesh load_mesh(const std::string& path, const LoadOptions& options = {});

}  // namespace bvhforge
