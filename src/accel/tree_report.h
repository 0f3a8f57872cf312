// Figures and checks of a host tree with its trace layout (the library's own Bvh), whichever
// device built it: the Accel front and both backends use them.
#pragma once

#include "bvhforge/bvh.h"
#include "bvhforge/mesh.h"
#include "core/tree.h"

namespace bvhforge {

/// bvh_stats of the topology, with bytes counting the trace nodes and packed triangles too.
BvhStats bvh_stats(const Bvh& bvh);

/// Structural check: every node reached once from the root, every slot in exactly one leaf,
/// every box contains its children's boxes and its triangles, prim ids a permutation of the mesh's
/// triangles packed with the mesh's vertices, the trace layout equal to what the nodes say.
/// Throws Error describing the first violation.
void validate_bvh(const Bvh& bvh, const Mesh& mesh);

}  // namespace bvhforge
