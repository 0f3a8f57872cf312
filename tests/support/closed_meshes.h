// The watertightness sweep shared by tests/accel/test_watertight.cpp and bench/watertight_proof.cpp:
// closed meshes (and a flat square with an analytic mask), placed at scales and offsets, and
// batches of rays aimed exactly at vertices and at points on edges, from inside and outside,
// traced through bvhforge::Accel with both triangle tests. Nothing here depends on GoogleTest.
//
// Every ray is built as origin O and direction d with O + d = P (up to the rounding of O), P a
// point on the surface, so the exact crossing is at t = 1:
//  - the segment [O, P] reaches the surface, so a ray must report a hit with t <= 1 + tolerance
//    whatever the mesh (a leak shows as a miss or as a later hit);
//  - where the shape proves P is the first crossing (convex meshes, lines through the centre of a
//    star-shaped mesh, the tube's radius of a torus, the plane), |t - 1| <= tolerance as well.
// Directions stay well away from grazing, so the rounding of O, P and d cannot take a ray off
// the surface legitimately.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "bvhforge/accel.h"
#include "bvhforge/mesh.h"

namespace bvhf_test {

/// What the shape guarantees, which decides where ray origins go and which checks are exact.
enum class ShapeKind {
    convex,   ///< a ray from an interior point aimed at P leaves at P; inner_radius bounds a ball inside
    star,     ///< star-shaped about the origin: a line through the origin crosses the surface once
    torus,    ///< a tube of minor_radius around the circle of major_radius in z = 0
    general,  ///< a real closed mesh: only the one-sided check (a hit no later than P) holds
    plane,    ///< the square [-1, 1]^2 at z = 0, not closed: every ray aimed inside hits, outside misses
};

/// A mesh in its canonical frame: centred at the origin, radius about 1.
struct TestMesh {
    std::string name;
    bvhforge::Mesh mesh;
    ShapeKind kind = ShapeKind::general;
    double inner_radius = 0;                   ///< convex: the ball of this radius about the origin is inside
    double major_radius = 0, minor_radius = 0; ///< torus
    std::vector<std::array<double, 3>> vertex_normals;  ///< general: area-weighted, unit
    std::vector<double> vertex_spacing;        ///< general: the shortest edge at each vertex
};

/// Undirected edges (by vertex index) not shared by exactly two triangles: 0 for a closed,
/// edge-manifold mesh.
uint64_t edges_not_shared_by_two(const bvhforge::Mesh& mesh);

TestMesh tetrahedron();
TestMesh cube();  ///< [-1, 1]^3, 12 triangles: axis rays from inside meet its diagonals exactly
TestMesh icosphere(uint32_t levels);
/// An icosphere whose vertices move radially by up to `amplitude` (relative): star-shaped, not convex.
TestMesh perturbed_sphere(uint32_t levels, uint32_t seed, double amplitude);
TestMesh torus(uint32_t around, uint32_t tube, double major_radius, double minor_radius);
/// cells x cells squares over [-1, 1]^2, two triangles each, interior vertices jittered in the
/// plane by up to `jitter` cells (the union stays the square exactly).
TestMesh plane_grid(uint32_t cells, double jitter, uint32_t seed);
/// The synthetic meshes of the sweep (ico_levels: the finest icosphere's subdivision level).
std::vector<TestMesh> synthetic_meshes(uint32_t ico_levels);
/// A real mesh file as a general TestMesh in the canonical frame; nullopt, with the reason in
/// *why, when it cannot be read or is not closed (some edge not shared by exactly two triangles).
std::optional<TestMesh> closed_real_mesh(const std::string& path, const std::string& name, std::string* why);
/// The closed meshes of the shared data folder that are present (checked with edges_not_shared_by_two).
std::vector<TestMesh> shared_closed_meshes(const std::string& shared_dir, std::vector<std::string>* skipped);

/// Where a mesh is put: world = offset + scale * canonical, rounded to float32.
struct Placement {
    double scale = 1;
    std::array<double, 3> offset{0, 0, 0};
    std::string label;  ///< "1e-3 @ -1e0", ...
};
/// Scales 1e-3 .. 1e6, offsets up to 1e6 of three sign patterns, where float32 still resolves
/// the mesh (|offset| <= 2000 * scale: the offset's ulp stays under 1e-4 of the mesh's size).
std::vector<Placement> placements();
bvhforge::Mesh place(const TestMesh& mesh, const Placement& placement);

enum class Aim {
    vertex,         ///< exactly at a vertex
    edge_midpoint,  ///< the midpoint of an edge
    edge_random,    ///< a random point along an edge
    axis,           ///< a vertex or edge point along a direction with zero or equal components
    off_mask,       ///< plane only: a point outside the square, which must be missed
};
enum class Side { inside, outside };  ///< plane: below, above
const char* aim_name(Aim aim);
const char* side_name(Side side, ShapeKind kind);
/// The aims a mesh kind gets (off_mask only for the plane).
std::vector<Aim> aims_for(ShapeKind kind);

/// A batch of rays and what each must give.
struct AimedRays {
    std::vector<float> origins, directions;  ///< (N, 3)
    std::vector<float> tolerance;            ///< allowed |t - 1|
    std::vector<float> any_hit_tmax;         ///< 1 + tolerance (inf where the ray must miss)
    bool must_hit = true;                    ///< false for off_mask
    bool exact = false;                      ///< |t - 1| <= tolerance demanded, not only t <= 1 + tolerance
    size_t size() const { return tolerance.size(); }
};
AimedRays aimed_rays(const TestMesh& mesh, const Placement& placement, Aim aim, Side side, uint64_t n, uint64_t seed);

/// Failures of one triangle test on one batch.
struct TestCounts {
    uint64_t misses = 0;  ///< rays that had to hit and did not (closest hit or, watertight, any hit)
    uint64_t wrong = 0;   ///< hits at the wrong t, outside the plane's mask, or where none may be
};

/// A failing ray, for the report: hex floats of the ray and what came back.
struct FailedRay {
    std::string text;
};

struct RowResult {
    std::string mesh, placement;
    Aim aim = Aim::vertex;
    Side side = Side::inside;
    ShapeKind kind = ShapeKind::general;
    uint64_t rays = 0;
    /// Rays whose exact segment (float32 origin and direction, in double) does not change sides of
    /// the surface by P: the rounding took them past a crease. Not counted for either test.
    uint64_t excluded = 0;
    TestCounts watertight, moller_trumbore;
    double watertight_seconds = 0;      ///< the watertight closest-hit query alone
    std::vector<FailedRay> failures;    ///< the first few watertight failures
    std::vector<bvhforge::Hit> watertight_hits;  ///< when asked for (device comparisons)
    std::vector<uint8_t> watertight_occluded;
};

/// One case of the sweep: an aim and a side, so many rays, from this seed.
struct CaseSpec {
    Aim aim = Aim::vertex;
    Side side = Side::inside;
    uint64_t rays = 0;
    uint64_t seed = 0;
};

/// Traces the cases' rays (as one batch) with both tests, closest hit for each and any hit with
/// the watertight test, on `accel`, which holds place(mesh, placement), and counts what fails.
/// A ray that failed is checked against reference_crossings: where its exact segment does not
/// change sides of the surface it is excluded, and where another part of the mesh comes first
/// the hit must be that one. watertight_seconds is the batch's time shared out by rays.
std::vector<RowResult> run_cases(bvhforge::Accel& accel, const TestMesh& mesh, const Placement& placement,
                                 const std::vector<CaseSpec>& cases, bool keep_hits = false);

/// Where the segment from `origin` to origin + tmax * direction meets triangles of `world`, in
/// double precision with boundaries included: the first t (inf when none) and the net signed
/// count of crossings (each +1 or -1 by the side of the triangle's winding it crosses from). On
/// an oriented surface a net of 0 means the segment ends on the side it
/// started (a miss, or a graze of a ridge that enters and leaves), so no test owes it a hit.
struct ReferenceCrossings {
    double first = std::numeric_limits<double>::infinity();
    int net = 0;
};
ReferenceCrossings reference_crossings(const bvhforge::Mesh& world, const float* origin, const float* direction, double tmax);

/// Hex-float text of a ray (origin, direction) for reports.
std::string hex_ray(const float* origin, const float* direction);

}  // namespace bvhf_test
