// bvhforge: triangle meshes as owned arrays, and the checks every builder relies on. (Loading
// them from files is in bvhforge/tools/mesh_io.h.)
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bvhforge/types.h"

namespace bvhforge {

/// An indexed triangle mesh. Triangle i is (vertices[t.v0], vertices[t.v1], vertices[t.v2]) with
/// t = triangles[i]; i is the triangle id that hits and face-id images report.
struct Mesh {
    std::vector<Vec3> vertices;
    std::vector<TriangleIndices> triangles;
    std::string name;  ///< where it came from (file path or procedural spec), for messages
};

/// The largest triangle count a BVH over it can hold: 2N-1 nodes must fit 31-bit indices.
inline constexpr uint64_t kMaxTriangles = (1ull << 30) - 1;

/// Throws Error unless the mesh is usable by every builder: at least one triangle, at most
/// kMaxTriangles, every index in range, every vertex finite. Degenerate triangles are allowed.
/// (Accel::build also requires vertices within +-kMaxCoordinate; box meshes need not.)
void validate_mesh(const Mesh& mesh);

}  // namespace bvhforge
