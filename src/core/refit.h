// Refitting a built tree to moved vertices (same triangles, same topology), shared by the CPU
// loop and the CUDA kernel, so both give the same boxes bit for bit: each leaf repacks its
// triangles from the new vertices and stores its box, then climbs toward the root with the visit
// counters of the build's fit (core/fit.h, Karras 2012 section 4), the second child to arrive at
// a node writing the union of both children's boxes and the node's trace layout. Boxes are exact
// unions (min and max do not round), so refitting to the vertices a tree was built over gives the
// built tree back, node for node, whatever builder made it.
#pragma once

#include <cstdint>

#include "core/fit.h"
#include "core/layout.h"
#include "core/math/vec.h"
#include "core/pack.h"
#include "core/trace_layout.h"

namespace bvhforge::core {

/// Repacks the triangles of leaf `node` from the current vertices (slot s keeps its triangle id)
/// and stores the leaf's new box with `sync` (core/fit.h), for the sibling's climb to read.
template <class Sync>
BVHF_HD void refit_leaf(uint32_t node, BvhNode* nodes, PackedTriangle* tris, const Vec3* vertices,
                        const TriangleIndices* indices, Sync& sync) {
    const BvhNode leaf = nodes[node];
    Aabb box = empty_aabb();
    for (uint32_t s = leaf.first_slot(); s < leaf.first_slot() + leaf.leaf_count(); ++s) {
        const PackedTriangle p = pack_triangle(vertices, indices, tris[s].id);
        tris[s] = p;
        box = merge(box, triangle_bounds(p.v0, p.v1, p.v2));
    }
    sync.store(nodes[node], box);
}

/// The whole refit step of node k: nothing for an inner node; a leaf refits itself and climbs.
/// A tree that is a single leaf gets its one-leaf trace root back.
template <class Sync>
BVHF_HD void refit_from_node(uint32_t k, uint32_t node_count, BvhNode* nodes, TraceNode* trace, PackedTriangle* tris,
                             const Vec3* vertices, const TriangleIndices* indices, const uint32_t* parents,
                             uint32_t* visits, Sync& sync) {
    // Only the child field: other threads may be writing inner nodes' boxes meanwhile.
    if ((nodes[k].b & kLeafFlag) == 0) return;
    refit_leaf(k, nodes, tris, vertices, indices, sync);
    if (node_count == 1) {
        if (trace) sync.store_trace(trace[0], make_single_leaf_trace(sync.load(nodes[0])));
        return;
    }
    fit_climb_from_leaf(k, nodes, trace, parents, visits, sync);
}

}  // namespace bvhforge::core
