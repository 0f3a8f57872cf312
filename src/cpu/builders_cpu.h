// The CPU builders behind build_bvh_cpu.
#pragma once

#include "bvhforge/bvh.h"
#include "bvhforge/mesh.h"

namespace bvhforge::cpu {

/// Karras 2012 LBVH: bounds, Morton codes, sort, hierarchy, leaves, bottom-up fit.
void build_lbvh(const Mesh& mesh, const BuildOptions& options, Bvh& out);

/// Top-down binned SAH (Wald 2007), parallel over subtrees.
void build_sah(const Mesh& mesh, const BuildOptions& options, Bvh& out);

/// Fills bvh.trace from bvh.nodes (one TraceNode per node index; leaves' entries unused).
void build_trace_layout(Bvh& bvh);

/// Centroid bounds of all triangles (exact: min/max do not round).
Aabb centroid_bounds(const Mesh& mesh);

}  // namespace bvhforge::cpu
