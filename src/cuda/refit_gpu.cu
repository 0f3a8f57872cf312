// Refit on the GPU (core/refit.h): one thread per node, the leaves repacking their triangles from
// the new vertices and climbing with visit counters, so the boxes equal the CPU refit's bit for
// bit. And the SAH cost of the resident tree, a deterministic two-pass reduction over its nodes
// (a fixed grid, so the same tree always gives the same bits).
#include <cmath>

#include <cub/block/block_reduce.cuh>

#include "core/refit.h"
#include "core/sah.h"
#include "cuda/cuda_backend.h"
#include "cuda/fit_sync.h"
#include "cuda/launch.h"
#include "cuda/parallel_for.h"

namespace bvhforge::cuda {
namespace {

constexpr uint32_t kSahBlock = 256;
constexpr uint32_t kSahMaxBlocks = 1024;

__global__ void sah_partial_kernel(const BvhNode* nodes, uint32_t count, double* partials) {
    using Reduce = cub::BlockReduce<double, kSahBlock>;
    __shared__ typename Reduce::TempStorage temp;
    double local = 0;
    for (uint32_t i = blockIdx.x * kSahBlock + threadIdx.x; i < count; i += gridDim.x * kSahBlock) {
        local += core::sah_term(nodes[i]);
    }
    const double block = Reduce(temp).Sum(local);
    if (threadIdx.x == 0) partials[blockIdx.x] = block;
}

/// One block: the partial sums in block order, divided by the root's area (0 for a flat root, as
/// bvh_stats has it).
__global__ void sah_final_kernel(const BvhNode* nodes, double* partials, uint32_t blocks) {
    using Reduce = cub::BlockReduce<double, kSahBlock>;
    __shared__ typename Reduce::TempStorage temp;
    double local = 0;
    for (uint32_t i = threadIdx.x; i < blocks; i += kSahBlock) local += partials[i];
    const double sum = Reduce(temp).Sum(local);
    if (threadIdx.x == 0) {
        const double root = core::surface_area(nodes[0].bounds);
        partials[kSahMaxBlocks] = root > 0 ? sum / root : 0.0;
    }
}

/// Enqueues the SAH reduction of the resident tree; its result lands in *out (pinned).
void enqueue_sah(CudaBackend& s, double* out) {
    const uint32_t count = static_cast<uint32_t>(s.node_count);
    const uint32_t blocks = std::min(blocks_for(count, kSahBlock), kSahMaxBlocks);
    double* partials = s.sah_partials.ensure(kSahMaxBlocks + 1);
    launch("sah_partial", blocks, kSahBlock, s.stream_, sah_partial_kernel, static_cast<const BvhNode*>(s.nodes.get()), count,
           partials);
    launch("sah_final", 1, kSahBlock, s.stream_, sah_final_kernel, static_cast<const BvhNode*>(s.nodes.get()), partials, blocks);
    BVHF_CUDA_CHECK(cudaMemcpyAsync(out, partials + kSahMaxBlocks, sizeof(double), cudaMemcpyDeviceToHost, s.stream_));
}

}  // namespace

const uint32_t* CudaBackend::parent_links() {
    if (!refit_parents_valid) {
        const uint32_t count = static_cast<uint32_t>(node_count);
        const BvhNode* d_nodes = nodes.get();
        uint32_t* d_parents = refit_parents.ensure(count);
        BVHF_CUDA_CHECK(cudaMemsetAsync(d_parents, 0xFF, count * sizeof(uint32_t), stream_));  // kNoParent
        parallel_for("refit_parents", count, stream_,
                     [=] __device__(uint64_t k) { core::link_children(d_nodes, static_cast<uint32_t>(k), d_parents); });
        refit_parents_valid = true;
    }
    return refit_parents.get();
}

void CudaBackend::refit() {
    DeviceGuard guard(device_id);
    require_tree();
    const uint32_t count = static_cast<uint32_t>(node_count);
    if (std::isnan(sah_at_build) && !sah_at_build_pending) {
        enqueue_sah(*this, &host->sah[1]);  // the build's cost, before the boxes change
        sah_at_build_pending = true;
    }
    BvhNode* d_nodes = nodes.get();
    const uint32_t* d_parents = parent_links();
    uint32_t* d_visits = refit_visits.ensure(count);
    BVHF_CUDA_CHECK(cudaMemsetAsync(d_visits, 0, count * sizeof(uint32_t), stream_));
    start_events();
    TraceNode* d_trace = trace_current ? trace.get() : nullptr;
    PackedTriangle* d_tris = triangles.get();
    const Vec3* d_vertices = vertices.get();
    const TriangleIndices* d_indices = indices.get();
    parallel_for("refit", count, stream_, [=] __device__(uint64_t k) {
        DeviceFitSync sync;
        core::refit_from_node(static_cast<uint32_t>(k), count, d_nodes, d_trace, d_tris, d_vertices, d_indices, d_parents,
                              d_visits, sync);
    });
    events.mark("refit", stream_);
    wide_count = 0;
    make_trace_layout();  // the wide8 tree's quantised boxes come from the refitted ones
    if (cw_valid) events.mark("wide8", stream_);
}

double CudaBackend::sah_cost() {
    DeviceGuard guard(device_id);
    require_tree();
    enqueue_sah(*this, &host->sah[0]);
    BVHF_CUDA_CHECK(stream_synchronize(stream_));
    return host->sah[0];
}

double CudaBackend::sah_cost_at_build() {
    DeviceGuard guard(device_id);
    if (sah_at_build_pending) {
        BVHF_CUDA_CHECK(stream_synchronize(stream_));
        sah_at_build = host->sah[1];
        sah_at_build_pending = false;
    }
    return std::isnan(sah_at_build) ? sah_cost() : sah_at_build;
}

}  // namespace bvhforge::cuda
