// bvhforge tools: triangle meshes from OBJ, PLY and glTF 2.0 files (OBJ and PLY optionally
// gzip-compressed), and their statistics.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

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

/// One placement of a MeshScene's mesh: `mesh` indexes MeshScene::meshes and `object_to_world`
/// is a row-major 3x4 affine transform (x' = m[0]x + m[1]y + m[2]z + m[3], and so on).
struct MeshInstance {
    uint32_t mesh = 0;
    std::array<double, 12> object_to_world{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0};
    std::string name;  ///< the glTF node's name (may be empty)
};

/// Meshes and their placements, as a glTF scene holds them (an OBJ or PLY file gives one mesh
/// placed once, untransformed). A mesh may have no triangles (a glTF mesh of lines or points).
struct MeshScene {
    std::vector<Mesh> meshes;
    std::vector<MeshInstance> instances;
};

/// True when this build reads glTF (it was built with tinygltf and meshoptimizer).
bool gltf_supported();

/// Loads a file as meshes and instances: glTF 2.0 (`.gltf` with its buffers beside it, or `.glb`)
/// gives each glTF mesh (its triangle primitives, indexed or not, strips and fans as triangles)
/// and one instance per node that shows it, with the node's world transform, in the file's
/// default scene (or, without one, every root node). EXT_meshopt_compression buffers are decoded
/// (meshoptimizer) and KHR_mesh_quantization's integer positions read; images are not read.
/// Errors as load_mesh, naming the glTF object (mesh, primitive, accessor, buffer view, node).
MeshScene load_mesh_scene(const std::string& path, const LoadOptions& options = {});

/// All instances of a scene as one mesh in world space (vertices transformed in double precision,
/// the winding of mirrored instances reversed so faces keep their orientation), named `name`.
/// Throws Error when the result is empty, exceeds kMaxTriangles or 2^32-1 vertices, or a
/// transformed vertex is not finite.
Mesh flatten_mesh_scene(const MeshScene& scene, const std::string& name);

/// Loads an OBJ, PLY or glTF file, optionally gzip-compressed (detected from the content, not the
/// name; the format is checked on the first 64 KiB before the rest is inflated). A UTF-8 byte-order mark
/// is skipped; UTF-16 and UTF-32 text is refused. Throws Error naming the file and line or element
/// on any malformed input or beyond options.max_decompressed_bytes, and OutOfMemory naming the
/// file and the size reached when host memory runs out while reading or parsing.
/// A glTF file is loaded with load_mesh_scene and flattened (flatten_mesh_scene).
Mesh load_mesh(const std::string& path, const LoadOptions& options = {});

}  // namespace bvhforge
