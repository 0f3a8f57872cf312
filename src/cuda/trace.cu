// GPU queries: the frame kernel (primary closest hit + AO per pixel, core::render_pixel) and the
// ray-batch kernels (core::closest_hit_of_ray, core::any_hit_of_ray over the caller's views), each
// instantiated for the tree's stack size and the triangle test (core::with_bvh_query). Nothing here
// synchronises unless a result must go to host memory.
#include "core/dispatch.h"
#include "core/ray_batch.h"
#include "core/render_pixel.h"
#include "cuda/cuda_backend.h"
#include "cuda/launch.h"

namespace bvhforge::cuda {
namespace {

constexpr uint32_t kRayBlock = 128;

template <class Query>
__global__ void frame_kernel(Query query, const PackedTriangle* tris, Camera camera, uint32_t samples, int32_t* face_ids,
                             float* depth, float* ao, uint32_t* flags) {
    const uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
    const uint32_t j = blockIdx.y * blockDim.y + threadIdx.y;
    if (i >= camera.width || j >= camera.height) return;
    core::TraversalStatus status;
    const size_t p = size_t(j) * camera.width + i;
    int32_t face;
    float t, occlusion;
    core::render_pixel(
        camera, i, j, samples, tris, [&](const core::RayData& r) { return query.closest(r, status); },
        [&](const core::RayData& r, uint32_t ignore) { return query.occluded(r, ignore, status); }, face, t, occlusion);
    if (face_ids) face_ids[p] = face;
    if (depth) depth[p] = t;
    if (ao) ao[p] = occlusion;
    if (status.stack_overflow) atomicOr(flags, 1u);
}

template <class Query>
__global__ void __launch_bounds__(kRayBlock) closest_kernel(Query query, core::RaySource rays, uint64_t count,
                                                            core::HitSink out, uint32_t* flags) {
    const uint64_t k = uint64_t(blockIdx.x) * kRayBlock + threadIdx.x;
    if (k >= count) return;
    core::TraversalStatus status;
    core::closest_hit_of_ray(query, rays, out, k, status);
    if (status.stack_overflow) atomicOr(flags, 1u);
}

template <class Query>
__global__ void __launch_bounds__(kRayBlock) any_kernel(Query query, core::RaySource rays, uint64_t count,
                                                        core::StridedOut occluded, core::Strided ignore, uint32_t* flags) {
    const uint64_t k = uint64_t(blockIdx.x) * kRayBlock + threadIdx.x;
    if (k >= count) return;
    core::TraversalStatus status;
    core::any_hit_of_ray(query, rays, occluded, ignore, k, status);
    if (status.stack_overflow) atomicOr(flags, 1u);
}

/// Calls fn(query) with the query for this tree (or brute force) and test.
template <class Fn>
void with_query(CudaBackend& s, TriangleTest test, bool brute_force, Fn&& fn) {
    if (brute_force) {
        s.ensure_id_order();
        core::with_brute_force_query(s.id_order.get(), s.num_triangles(), test, fn);
        return;
    }
    s.require_tree();
    if (!s.cw_valid) s.ensure_trace();
    core::TraceTree tree{s.trace.get(), s.triangles.get(), s.traversal_depth_bound(false)};
    if (s.cw_valid) {
        // The wide tree is never deeper than its BVH2: the BVH2's bound sizes its stack too.
        tree.cw = s.cw_nodes.get();
        tree.cw_tris = s.cw_triangles.get();
        tree.cw_depth_bound = tree.depth_bound;
    }
    core::with_tree_query(tree, test, fn);
}

/// The batch's views on the device (host arrays staged into the backend's buffers).
RayBatch device_rays(CudaBackend& s, const RayBatch& rays) {
    RayBatch d = rays;
    d.origins = s.device_input(rays.origins, s.ray_staging[0]);
    d.directions = s.device_input(rays.directions, s.ray_staging[1]);
    if (rays.tmin) d.tmin = s.device_input(*rays.tmin, s.ray_staging[2]);
    if (rays.tmax) d.tmax = s.device_input(*rays.tmax, s.ray_staging[3]);
    return d;
}

}  // namespace

void CudaBackend::closest_hit(const RayBatch& rays, const HitOutputs& out, const QueryOptions& options) {
    DeviceGuard guard(device_id);
    const RayBatch d = device_rays(*this, rays);
    HitOutputs dout;
    std::optional<MutableArrayView> HitOutputs::*fields[4] = {&HitOutputs::t, &HitOutputs::prim, &HitOutputs::u, &HitOutputs::v};
    for (int f = 0; f < 4; ++f) {
        if (out.*fields[f]) dout.*fields[f] = device_output(*(out.*fields[f]), result_staging[f]);
    }
    const uint64_t count = rays.origins.rows;
    const core::RaySource src = detail::ray_source(d);
    const core::HitSink sink = detail::hit_sink(dout);
    with_query(*this, options.test, options.brute_force, [&](auto query) {
        launch("closest_hit", blocks_for(count, kRayBlock), kRayBlock, stream_, closest_kernel<decltype(query)>, query, src,
               count, sink, flags.get());
    });
    for (int f = 0; f < 4; ++f) {
        if (out.*fields[f]) finish_output(*(out.*fields[f]), *(dout.*fields[f]));
    }
}

void CudaBackend::any_hit(const RayBatch& rays, const MutableArrayView& occluded, const QueryOptions& options,
                          const std::optional<ArrayView>& ignore) {
    DeviceGuard guard(device_id);
    const RayBatch d = device_rays(*this, rays);
    const std::optional<ArrayView> dignore =
        ignore ? std::optional<ArrayView>(device_input(*ignore, ray_staging[4])) : std::nullopt;
    const MutableArrayView docc = device_output(occluded, result_staging[0]);
    const uint64_t count = rays.origins.rows;
    const core::RaySource src = detail::ray_source(d);
    const core::StridedOut occ = detail::strided(docc);
    const core::Strided skip = detail::strided(dignore);
    with_query(*this, options.test, options.brute_force, [&](auto query) {
        launch("any_hit", blocks_for(count, kRayBlock), kRayBlock, stream_, any_kernel<decltype(query)>, query, src, count, occ,
               skip, flags.get());
    });
    finish_output(occluded, docc);
}

void CudaBackend::launch_frame(const Camera& camera, const RenderOptions& options, int32_t* d_face_ids, float* d_t,
                               float* d_ao) {
    const dim3 block(options.tile_width, options.tile_height);
    const dim3 grid(blocks_for(camera.width, block.x), blocks_for(camera.height, block.y));
    with_query(*this, options.test, options.brute_force, [&](auto query) {
        // Hit triangles are read by slot, from the triangles the query traverses.
        launch("frame", grid, block, stream_, frame_kernel<decltype(query)>, query, query.tris, camera, options.ao_samples,
               d_face_ids, d_t, d_ao, flags.get());
    });
}

void CudaBackend::render(const Camera& camera, const RenderOptions& options, const FrameOutputs& out) {
    DeviceGuard guard(device_id);
    const size_t pixels = size_t(camera.width) * camera.height;
    // Outputs in device memory are written in place; host outputs go through the framebuffers.
    const auto target = [&](const std::optional<MutableArrayView>& v, auto& buffer) -> decltype(buffer.get()) {
        if (!v) return nullptr;
        if (v->memory == MemoryKind::cuda) return static_cast<decltype(buffer.get())>(v->data);
        return buffer.ensure(pixels);
    };
    int32_t* d_face = target(out.face_ids, face_ids);
    float* d_t = target(out.t, depth);
    float* d_ao = target(out.ao, ao);
    launch_frame(camera, options, d_face, d_t, d_ao);
    bool copied = false;
    const auto back = [&](const std::optional<MutableArrayView>& v, const void* d, size_t bytes) {
        if (!v || v->memory == MemoryKind::cuda) return;
        BVHF_CUDA_CHECK(cudaMemcpyAsync(v->data, d, bytes, cudaMemcpyDeviceToHost, stream_));
        copied = true;
    };
    back(out.face_ids, d_face, pixels * sizeof(int32_t));
    back(out.t, d_t, pixels * sizeof(float));
    back(out.ao, d_ao, pixels * sizeof(float));
    if (copied) check_flags("render");  // synchronises: the host arrays are complete on return
}

}  // namespace bvhforge::cuda
