// Internal to the procedural scene: the hall's dimensions, the parts the scene is cut into, and
// the generator of each part (templated over Counter / Writer, see procedural_geom.h).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "bvhforge/tools/scene.h"
#include "scene/procedural_geom.h"

namespace bvhforge::procedural {

/// Dimensions of the hall (metres, Y up, nave along Z). A nave between two rows of seven columns,
/// aisles outside them, a barrel vault over the nave, flat beamed ceilings over the aisles.
namespace hall {
inline constexpr double kHalfWidth = 8.0;    ///< inner face of the aisle walls (|x|)
inline constexpr double kWallT = 0.5;        ///< aisle wall thickness
inline constexpr double kHalfLength = 16.0;  ///< inner face of the end walls (|z|)
inline constexpr double kEndT = 0.6;         ///< end wall thickness
inline constexpr double kBay = 4.0;          ///< column spacing along the nave
inline constexpr int kBays = 8;
inline constexpr double kColX = 4.5;         ///< column axis (|x|)
inline constexpr double kArcadeIn = 4.1;     ///< nave face of the arcade / clerestory wall
inline constexpr double kArcadeOut = 4.9;    ///< aisle face of that wall
inline constexpr double kSpring = 5.8;       ///< arcade springing (top of the abaci)
inline constexpr double kArchR = 1.55;       ///< arcade arch radius
inline constexpr double kStringY = 8.4;      ///< string course between arcade and clerestory
inline constexpr double kVaultY = 12.0;      ///< vault springing
inline constexpr double kVaultR = 4.1;       ///< vault radius (axis at x = 0, y = kVaultY)
inline constexpr double kAisleCeil = 8.0;    ///< aisle ceiling height
inline constexpr double kTileTop = 0.03;     ///< floor tile thickness
inline constexpr double kDaisX = 3.9, kDaisZ0 = 11.0, kDaisH = 0.9;  ///< raised dais at the far end
inline constexpr double kStepDepth = 0.32, kStepRise = 0.15, kStairHalf = 2.8;
inline constexpr int kSteps = 5;                                     ///< steps below the dais top
inline constexpr double kStairZ0 = kDaisZ0 - kStepDepth * kSteps;    ///< front of the lowest step
inline double bay_z(int k) { return -kHalfLength + kBay * k; }       ///< k = 0..8; columns at 1..7
}  // namespace hall

/// Tessellation and features of the architecture for one quality value q (about 0.25 to 200).
struct ArchLevel {
    double q = 1;
    int tier = 0;  ///< 0: blocks only (tiny targets), 1: simple forms, 2: full detail (q >= 1)
    bool chamfer = false;
    int tiles_x = 0;  ///< floor tiles across the 16 m width, 0 = plain floor
    int flutes = 0, flute_seg = 2, shaft_sides = 6, shaft_rows = 1;
    int lathe_prof = 1, capital_u = 8, capital_rows = 2;
    bool leaves = false, astragal = false;
    int arch_seg = 4;
    bool archivolt = false;
    int archivolt_u = 4;
    bool windows = false;
    int window_seg = 3;
    int vault_seg = 6;
    int coffer_a = 0, coffer_z = 0;  ///< coffers per bay around / along the vault, 0 = plain vault
    int rosette_u = 0, rosette_v = 0;
    int rib_prof = 4, rib_seg = 6;
    int mould_seg = 0;  ///< samples of the moulding profiles, 0 = none
    int joists = 0;
    int shaft_u = 0;    ///< engaged wall shafts under the ribs, 0 = none
    bool balustrade = false;
    int baluster_u = 6, baluster_v = 4;
    int rose_seg = 8;
    bool tracery = false;
    int tracery_u = 8, tracery_v = 4;
};
ArchLevel arch_level(double q);

enum class PartKind : uint8_t {
    // architecture (index = which one, arch = its level)
    floor_base,
    tiles,        ///< i0..i1: rows of tiles
    column,       ///< i0: 0..13
    pilasters,
    arcade_bay,   ///< i0: side, i1: bay
    aisle_ceiling,///< i0: side
    outer_wall,   ///< i0: side
    end_wall,     ///< i0: 0 near, 1 far
    vault_bay,    ///< i0: bay
    ribs,
    mouldings,
    dais,
    balustrade,
    tracery,
    // detail objects (level = their resolution)
    hero,
    statue,
    torus,
    knot,
    crates,
    vase,
    spheres,
    tree,
    bench,
    spiral_stair,
};

/// One independently generated piece of the scene.
struct Part {
    PartKind kind = PartKind::floor_base;
    int32_t i0 = 0, i1 = 0;
    int64_t level = 0;       ///< resolution of a detail object
    const ArchLevel* arch = nullptr;
    uint64_t seed = 0;       ///< shape randomness of a detail object
    D3 pos{0, 0, 0};         ///< placement of a detail object (on the floor or a support)
    double yaw = 0;
    double size = 0.5;       ///< footprint radius of a detail object
};

bool is_architecture(PartKind kind);

template <class E>
void emit_architecture(E& e, const Part& part);
template <class E>
void emit_object(E& e, const Part& part);

template <class E>
void emit_part(E& e, const Part& part) {
    if (is_architecture(part.kind)) emit_architecture(e, part);
    else emit_object(e, part);
}

/// What make_procedural_scene builds: the architecture's level and every part, levels chosen.
struct ScenePlan {
    std::unique_ptr<ArchLevel> level;  ///< architecture parts point here
    std::vector<Part> parts;
    uint64_t target = 0;               ///< the triangle target actually aimed at
};
ScenePlan plan_procedural_scene(const ProceduralOptions& options);

/// Vertex and triangle counts of a part, from its generator (nothing is written).
struct PartCount {
    uint64_t nv = 0, nt = 0;
};
PartCount count_part(const Part& part);

}  // namespace bvhforge::procedural
