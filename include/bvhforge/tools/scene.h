// bvhforge tools: scenes by name: mesh files, the embedded procedural scene, random boxes and the
// standard benchmark workload.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "bvhforge/camera.h"
#include "bvhforge/mesh.h"
#include "bvhforge/tools/mesh_io.h"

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
/// The mesh is validated (validate_mesh) before it is returned; files load with `load`.
Scene load_scene(const std::string& spec, const LoadOptions& load = {});

/// Random boxes for the overlap benchmarks ("boxes:1M", "boxes:10M,overlaps=10,seed=2"): centres
/// uniform in the unit cube, edges uniform in [0.5, 1.5] x a mean chosen so that a box overlaps
/// about `overlaps_per_box` others (expected neighbours N * E[(a + b)^3] * mean^3 = 9 N mean^3,
/// slightly fewer near the cube's faces). Deterministic.
struct RandomBoxesOptions {
    uint64_t count = 1'000'000;
    double overlaps_per_box = 10;
    uint32_t seed = 1;
};
std::vector<Aabb> make_random_boxes(const RandomBoxesOptions& options);
/// Parses "boxes:N[,overlaps=K][,seed=S]" (N with an optional K or M suffix); throws Error.
RandomBoxesOptions parse_random_boxes_spec(const std::string& spec);
/// True when `spec` names random boxes ("boxes:...").
bool is_random_boxes_spec(const std::string& spec);

/// Copies of `mesh` on an nx x nz grid in the XZ plane, copy (a, b) offset by
/// (a * spacing * extent.x, 0, b * spacing * extent.z), a the outer loop; triangles of copy
/// k = nz * a + b index vertices shifted by k * vertex count (the standard workload's dragon9).
Mesh tile_mesh(const Mesh& mesh, uint32_t nx, uint32_t nz, float spacing = 1.05f);

/// A scene of the standard benchmark workload (docs/conventions.md), read from the shared data folder.
struct WorkloadScene {
    std::string name;         ///< gnome, sponza, bunny, sanfrancisco, dragon, dragon9, procedural-10M, ...
    std::string mesh;         ///< path relative to the shared folder, or a procedural spec
    std::string camera;       ///< path relative to the shared folder, "" = automatic framing
    uint32_t tile = 1;        ///< the mesh tiled tile x tile (dragon9: 3)
};

/// The standard workload in its published order.
const std::vector<WorkloadScene>& standard_workload();

/// The workload scene of that name, or nullptr.
const WorkloadScene* find_workload_scene(const std::string& name);

/// Loads a workload scene from the shared folder (tiling applied, mesh validated).
Scene load_workload_scene(const WorkloadScene& scene, const std::string& shared_dir, const LoadOptions& load = {});

}  // namespace bvhforge
