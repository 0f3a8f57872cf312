// The angle-weighted pseudo-normals of a mesh's triangles (core::TrianglePseudoNormals), for signed
// distances by DistanceSign::pseudo_normal on either device: made on the host once per geometry.
#pragma once

#include <vector>

#include "bvhforge/mesh.h"
#include "core/closest_point.h"

namespace bvhforge {

/// One entry per triangle, in id order. Vertices are welded by position first (equal coordinates
/// are one vertex), so meshes split at seams (normals, texture coordinates) still share their
/// vertices' and edges' normals. Computed in double precision; degenerate triangles have a zero
/// face normal and add nothing to their vertices and edges. The sign it gives is exact for
/// closed, edge-manifold, consistently oriented meshes (Baerentzen and Aanaes 2005).
std::vector<core::TrianglePseudoNormals> angle_weighted_pseudo_normals(const Mesh& mesh);

}  // namespace bvhforge
