// GPU queries: the frame kernel (primary closest hit + AO per pixel, core::render_pixel) and
// batch ray queries, each instantiated for the tree's stack size and the triangle test.
#include <cstdio>
#include <cstdlib>

#include "core/pack.h"
#include "core/query.h"
#include "core/render_pixel.h"
#include "cuda/device_scene_impl.h"
#include "cuda/launch.h"

namespace bvhforge::cuda {
namespace {

constexpr uint32_t kRayBlock = 128;

/// Pixels per block of the frame kernel, 16 x 8 unless BVHF_FRAME_TILE=WxH (a tuning knob for
/// benchmarks; W*H at most 1024).
dim3 frame_tile() {
    static const dim3 tile = [] {
        unsigned w = 16, h = 8;
        if (const char* env = std::getenv("BVHF_FRAME_TILE")) {
            unsigned a = 0, b = 0;
            if (std::sscanf(env, "%ux%u", &a, &b) == 2 && a > 0 && b > 0 && a * b <= 1024) {
                w = a;
                h = b;
            }
        }
        return dim3(w, h);
    }();
    return tile;
}

template <class Query>
__global__ void frame_kernel(Query query, const PackedTriangle* tris, Camera camera, uint32_t samples,
                             int32_t* face_ids, float* depth, float* ao, uint32_t* flags) {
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
    face_ids[p] = face;
    depth[p] = t;
    ao[p] = occlusion;
    if (status.stack_overflow) atomicOr(flags, 1u);
}

template <class Query>
__global__ void closest_kernel(Query query, const Ray* rays, size_t count, Hit* hits, uint32_t* flags) {
    const size_t k = size_t(blockIdx.x) * kRayBlock + threadIdx.x;
    if (k >= count) return;
    core::TraversalStatus status;
    hits[k] = query.closest(core::make_ray_data(rays[k]), status).hit;
    if (status.stack_overflow) atomicOr(flags, 1u);
}

template <class Query>
__global__ void any_kernel(Query query, const Ray* rays, size_t count, const uint32_t* ignore, uint8_t* occluded,
                           uint32_t* flags) {
    const size_t k = size_t(blockIdx.x) * kRayBlock + threadIdx.x;
    if (k >= count) return;
    core::TraversalStatus status;
    occluded[k] = query.occluded(core::make_ray_data(rays[k]), ignore ? ignore[k] : kNoHit, status) ? 1 : 0;
    if (status.stack_overflow) atomicOr(flags, 1u);
}

__global__ void pack_id_order_kernel(const Vec3* vertices, const TriangleIndices* tris, uint32_t n, PackedTriangle* out) {
    const uint32_t k = blockIdx.x * kRayBlock + threadIdx.x;
    if (k < n) out[k] = core::pack_triangle(vertices, tris, k);
}

/// Calls fn(query) with the query type for this tree and test (host-side dispatch).
template <class Fn>
void with_query(const DeviceScene::Impl& s, TriangleTest test, bool brute_force, Fn&& fn) {
    using core::TestKind;
    if (brute_force) {
        const PackedTriangle* tris = s.id_order.get();
        if (test == TriangleTest::watertight) fn(core::BruteForceQuery<TestKind::watertight>{tris, s.num_triangles});
        else fn(core::BruteForceQuery<TestKind::moller_trumbore>{tris, s.num_triangles});
        return;
    }
    const TraceNode* nodes = s.trace.get();
    const PackedTriangle* tris = s.triangles.get();
    const bool shallow = core::stack_size_for(s.depth_bound) == 64;
    if (test == TriangleTest::watertight) {
        if (shallow) fn(core::BvhQuery<64, TestKind::watertight>{nodes, tris});
        else fn(core::BvhQuery<128, TestKind::watertight>{nodes, tris});
    } else {
        if (shallow) fn(core::BvhQuery<64, TestKind::moller_trumbore>{nodes, tris});
        else fn(core::BvhQuery<128, TestKind::moller_trumbore>{nodes, tris});
    }
}

}  // namespace

void DeviceScene::Impl::ensure_id_order() {
    if (id_order_valid) return;
    id_order.ensure(num_triangles);
    id_order_valid = true;
    launch("pack_id_order", blocks_for(num_triangles, kRayBlock), kRayBlock, stream, pack_id_order_kernel, vertices.get(),
           indices.get(), num_triangles, id_order.get());
}

void DeviceScene::Impl::launch_frame(const Camera& camera, const RenderOptions& options, bool brute_force) {
    if (camera.width == 0 || camera.height == 0) throw Error("camera has an empty viewport");
    if (!brute_force) require_tree();
    if (brute_force) ensure_id_order();
    const size_t pixels = size_t(camera.width) * camera.height;
    face_ids.ensure(pixels);
    depth.ensure(pixels);
    ao.ensure(pixels);
    const dim3 block = frame_tile();
    const dim3 grid(blocks_for(camera.width, block.x), blocks_for(camera.height, block.y));
    // A PackedTriangle pointer that the frame reads hit triangles from, by slot.
    const PackedTriangle* tris = brute_force ? id_order.get() : triangles.get();
    with_query(*this, options.test, brute_force, [&](auto query) {
        launch("frame", grid, block, stream, frame_kernel<decltype(query)>, query, tris, camera, options.ao_samples,
               face_ids.get(), depth.get(), ao.get(), flags.get());
    });
}

void DeviceScene::Impl::check_flags(const char* what) {
    uint32_t host_flags = 0;
    BVHF_CUDA_CHECK(cudaMemcpyAsync(&host_flags, flags.get(), sizeof host_flags, cudaMemcpyDeviceToHost, stream));
    BVHF_CUDA_CHECK(cudaStreamSynchronize(stream));
    if (host_flags & 1u) throw Error(std::string(what) + ": traversal stack overflow (tree deeper than its bound)");
}

void DeviceScene::closest_hit_device(const Ray* d_rays, size_t count, Hit* d_hits, TriangleTest test) {
    Impl& s = *impl_;
    s.require_tree();
    BVHF_CUDA_CHECK(cudaMemsetAsync(s.flags.get(), 0, sizeof(uint32_t), s.stream));
    with_query(s, test, false, [&](auto query) {
        launch("closest_hit", blocks_for(count, kRayBlock), kRayBlock, s.stream, closest_kernel<decltype(query)>, query,
               d_rays, count, d_hits, s.flags.get());
    });
    s.check_flags("closest_hit");
}

void DeviceScene::any_hit_device(const Ray* d_rays, size_t count, uint8_t* d_occluded, TriangleTest test,
                                 const uint32_t* d_ignore) {
    Impl& s = *impl_;
    s.require_tree();
    BVHF_CUDA_CHECK(cudaMemsetAsync(s.flags.get(), 0, sizeof(uint32_t), s.stream));
    with_query(s, test, false, [&](auto query) {
        launch("any_hit", blocks_for(count, kRayBlock), kRayBlock, s.stream, any_kernel<decltype(query)>, query, d_rays,
               count, d_ignore, d_occluded, s.flags.get());
    });
    s.check_flags("any_hit");
}

void DeviceScene::closest_hit_brute_force(const Ray* rays, size_t count, Hit* hits, TriangleTest test) {
    Impl& s = *impl_;
    s.ensure_id_order();
    Ray* d_rays = s.rays.ensure(count);
    Hit* d_hits = s.hits.ensure(count);
    BVHF_CUDA_CHECK(cudaMemcpyAsync(d_rays, rays, count * sizeof(Ray), cudaMemcpyHostToDevice, s.stream));
    BVHF_CUDA_CHECK(cudaMemsetAsync(s.flags.get(), 0, sizeof(uint32_t), s.stream));
    with_query(s, test, true, [&](auto query) {
        launch("closest_hit_brute_force", blocks_for(count, kRayBlock), kRayBlock, s.stream,
               closest_kernel<decltype(query)>, query, static_cast<const Ray*>(d_rays), count, d_hits, s.flags.get());
    });
    BVHF_CUDA_CHECK(cudaMemcpyAsync(hits, d_hits, count * sizeof(Hit), cudaMemcpyDeviceToHost, s.stream));
    s.check_flags("closest_hit_brute_force");
}

}  // namespace bvhforge::cuda
