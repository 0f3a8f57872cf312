// Mesh statistics for `bvhforge info` and automatic framing.
#include <algorithm>
#include <cmath>
#include <string>

#include "bvhforge/error.h"
#include "bvhforge/tools/mesh_io.h"
#include "core/math/vec.h"

namespace bvhforge {

MeshStats mesh_stats(const Mesh& mesh) {
    MeshStats s;
    s.vertices = mesh.vertices.size();
    s.triangles = mesh.triangles.size();
    s.bounds = core::empty_aabb();
    s.centroid_bounds = core::empty_aabb();
    for (const TriangleIndices& t : mesh.triangles) {
        const Vec3 a = mesh.vertices[t.v0], b = mesh.vertices[t.v1], c = mesh.vertices[t.v2];
        s.bounds = core::merge(s.bounds, core::triangle_bounds(a, b, c));
        s.centroid_bounds = core::grow(s.centroid_bounds, core::triangle_centroid(a, b, c));
        const Vec3 n = core::cross(b - a, c - a);
        if (n.x == 0.0f && n.y == 0.0f && n.z == 0.0f) s.degenerate++;
    }
    return s;
}

}  // namespace bvhforge
