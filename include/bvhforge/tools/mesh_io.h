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

/// Loads an OBJ or PLY file, optionally gzip-compressed (detected from the content, not the name).
/// Throws Error naming the file and line or element on any malformed input.
Mesh load_mesh(const std::string& path);

}  // namespace bvhforge
