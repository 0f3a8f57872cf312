// bvhforge: scenes by name: mesh files or the embedded procedural scene.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "bvhforge/camera.h"
#include "bvhforge/mesh.h"

namespace bvhforge {

/// Parameters of the embedded procedural scene ("procedural:triangles=10M,seed=7").
struct ProceduralOptions {
    uint64_t triangles = 300'000;  ///< target size; the result is within a few percent of it
    uint32_t seed = 1;             ///< same options, same mesh, on every machine
};

/// A mesh plus, where the scene has one, the view it is meant to be seen from.
struct Scene {
    Mesh mesh;
    std::optional<LookAt> suggested_view;
};

/// Builds the procedural scene: an interior hall (floor, walls, columns, arches, vaults, stairs)
/// filled with detailed objects, triangles of very mixed sizes. Deterministic.
Scene make_procedural_scene(const ProceduralOptions& options);

/// Parses "procedural", "procedural:triangles=2.5M", "procedural:triangles=10M,seed=3".
/// Throws Error on an unknown key or a malformed number.
ProceduralOptions parse_procedural_spec(const std::string& spec);

/// True when `spec` names the procedural scene rather than a file.
bool is_procedural_spec(const std::string& spec);

/// Loads a scene: the procedural scene for a procedural spec, else the mesh file at `spec`.
/// The mesh is validated (validate_mesh) before it is returned.
Scene load_scene(const std::string& spec);

}  // namespace bvhforge
