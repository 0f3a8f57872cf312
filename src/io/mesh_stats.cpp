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
    const int64_t n = static_cast<int64_t>(mesh.triangles.size());
    // Each thread its own part; boxes merge by min and max, exact in any order.
#pragma omp parallel if (n > (int64_t(1) << 16))
    {
        MeshStats part;
        part.bounds = core::empty_aabb();
        part.centroid_bounds = core::empty_aabb();
#pragma omp for schedule(static) nowait
        for (int64_t i = 0; i < n; ++i) {
            const TriangleIndices t = mesh.triangles[static_cast<size_t>(i)];
            const Vec3 a = mesh.vertices[t.v0], b = mesh.vertices[t.v1], c = mesh.vertices[t.v2];
            part.bounds = core::merge(part.bounds, core::triangle_bounds(a, b, c));
            part.centroid_bounds = core::grow(part.centroid_bounds, core::triangle_centroid(a, b, c));
            const Vec3 e = core::cross(b - a, c - a);
            if (e.x == 0.0f && e.y == 0.0f && e.z == 0.0f) part.degenerate++;
        }
#pragma omp critical(bvhforge_mesh_stats)
        {
            s.bounds = core::merge(s.bounds, part.bounds);
            s.centroid_bounds = core::merge(s.centroid_bounds, part.centroid_bounds);
            s.degenerate += part.degenerate;
        }
    }
    return s;
}

}  // namespace bvhforge
