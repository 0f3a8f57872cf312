// LBVH (Karras 2012, "Maximizing Parallelism in the Construction of BVHs, Octrees, and k-d Trees")
// on the GPU, the two steps of its own: the hierarchy (one thread per internal node) and the
// bottom-up fit. The per-node logic is core::karras_node and core::fit_climb_from_leaf, which the
// CPU build runs too, so the trees are equal bit for bit.
#include "core/fit.h"
#include "core/karras.h"
#include "cuda/builders_gpu.h"
#include "cuda/fit_sync.h"
#include "cuda/parallel_for.h"

namespace bvhforge::cuda {
namespace {

template <class Code>
void hierarchy(cudaStream_t stream, const Code* codes, uint32_t n, BvhNode* nodes, uint32_t* parents) {
    parallel_for("hierarchy", n - 1, stream, [=] __device__(uint64_t k) {
        const uint32_t i = static_cast<uint32_t>(k);
        const core::KarrasNode node = core::karras_node(codes, n, i);
        nodes[i].a = node.left;
        nodes[i].b = node.right;
        parents[node.left] = i;
        parents[node.right] = i;
        if (i == 0) parents[0] = core::kNoParent;
    });
}

}  // namespace

void lbvh_hierarchy(cudaStream_t stream, const void* sorted_codes, bool codes64, uint32_t n, BvhNode* nodes, uint32_t* parents) {
    if (n < 2) return;
    if (codes64) hierarchy(stream, static_cast<const uint64_t*>(sorted_codes), n, nodes, parents);
    else hierarchy(stream, static_cast<const uint32_t*>(sorted_codes), n, nodes, parents);
}

void lbvh_fit(cudaStream_t stream, BvhNode* nodes, TraceNode* trace, const uint32_t* parents, uint32_t* visits, uint32_t n) {
    if (n < 2) return;
    parallel_for("fit", n, stream, [=] __device__(uint64_t k) {
        DeviceFitSync sync;
        core::fit_climb_from_leaf(n - 1 + static_cast<uint32_t>(k), nodes, trace, parents, visits, sync);
    });
}

}  // namespace bvhforge::cuda
