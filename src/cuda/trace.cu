// GPU queries: the frame kernels (primary closest hit + AO per pixel, core::render_pixel, in the
// schedules of RenderOptions::schedule), the ray-batch kernels (core::closest_hit_of_ray,
// any_hit_of_ray, all_hits_of_ray over the caller's views), each instantiated for the tree's stack
// size and the triangle test (core::with_tree_query), and closest points (core/closest_point.h,
// over the BVH2). Nothing here synchronises unless a result must go to host memory.
#include <cooperative_groups.h>

#include <algorithm>

#include <cub/device/device_radix_sort.cuh>

#include "core/all_hits.h"
#include "core/closest_point.h"
#include "core/dispatch.h"
#include "core/morton.h"
#include "core/ray_batch.h"
#include "core/render_pixel.h"
#include "cuda/cuda_backend.h"
#include "cuda/launch.h"

namespace bvhforge::cuda {
namespace {

constexpr uint32_t kRayBlock = 128;

/// A frame's outputs in device memory (each may be null: not wanted).
struct FrameTargets {
    int32_t* face_ids;
    float* depth;
    float* ao;
    Vec3* normals;
};

/// One pixel of the fused schedules: its primary ray, then its AO rays.
template <class Query>
__device__ void frame_pixel(const Query& query, const PackedTriangle* tris, const Camera& camera, const core::AoParams& samples,
                            uint32_t i, uint32_t j, const FrameTargets& out, core::TraversalStatus& status) {
    const size_t p = size_t(j) * camera.width + i;
    const core::PixelResult r = core::render_pixel(
        camera, i, j, samples, tris, [&](const core::RayData& ray) { return query.closest(ray, status); },
        [&](const core::RayData& ray, uint32_t ignore) { return query.occluded(ray, ignore, status); }, out.normals != nullptr);
    if (out.face_ids) out.face_ids[p] = r.face_id;
    if (out.depth) out.depth[p] = r.t;
    if (out.ao) out.ao[p] = r.ao;
    if (out.normals) out.normals[p] = r.normal;
}

template <class Query>
__global__ void frame_kernel(Query query, const PackedTriangle* tris, Camera camera, core::AoParams samples, FrameTargets out,
                             uint32_t* flags) {
    const uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
    const uint32_t j = blockIdx.y * blockDim.y + threadIdx.y;
    if (i >= camera.width || j >= camera.height) return;
    core::TraversalStatus status;
    frame_pixel(query, tris, camera, samples, i, j, out, status);
    if (status.stack_overflow) atomicOr(flags, 1u);
}

// ---- persistent threads (Aila and Laine 2009): warps take 8x4 tiles until none are left ----------

constexpr uint32_t kTileW = 8, kTileH = 4;

/// Pixel q of the frame in 8x4 tiles, the tiles row by row (a warp's 32 pixels are one tile).
__device__ bool tile_pixel(uint32_t q, const Camera& camera, uint32_t& i, uint32_t& j) {
    const uint32_t tiles_x = (camera.width + kTileW - 1) / kTileW;
    const uint32_t tile = q / 32, k = q % 32;
    i = (tile % tiles_x) * kTileW + k % kTileW;
    j = (tile / tiles_x) * kTileH + k / kTileW;
    return i < camera.width && j < camera.height;
}

template <class Query>
__global__ void __launch_bounds__(kRayBlock) persistent_frame_kernel(Query query, const PackedTriangle* tris, Camera camera,
                                                                     core::AoParams samples, FrameTargets out, uint32_t* next,
                                                                     uint32_t total, uint32_t* flags) {
    core::TraversalStatus status;
    const uint32_t lane = threadIdx.x & 31u;
    for (;;) {
        uint32_t base = 0;
        if (lane == 0) base = atomicAdd(next, 32u);
        base = __shfl_sync(0xFFFFFFFFu, base, 0);
        if (base >= total) break;
        uint32_t i, j;
        if (tile_pixel(base + lane, camera, i, j)) frame_pixel(query, tris, camera, samples, i, j, out, status);
        __syncwarp();
    }
    if (status.stack_overflow) atomicOr(flags, 1u);
}

// ---- separate AO pass: primary rays, then one thread per AO ray of the hit pixels ----------------

/// A hit pixel waiting for its AO rays.
struct AoPixel {
    uint32_t pixel, slot, prim;
    float t;
};

/// The sort key of a hit pixel (sorted_ao): the Morton code of its hit point in the scene's cube,
/// its last 3 bits replaced by the octant of the AO frame's normal. Below 2^30.
__device__ uint32_t ao_sort_key(const Camera& camera, uint32_t i, uint32_t j, const Hit& hit, const PackedTriangle& tri,
                                const Aabb& scene) {
    const Vec3 dir = core::primary_ray_direction(camera, i, j);
    const core::AoFrame f = core::ao_frame(camera.centre, dir, hit.t, tri.v0, tri.v1, tri.v2);
    const Vec3 u = core::to_unit_cube(core::morton_frame(scene, true), f.origin);
    const uint32_t octant = (f.n.x < 0.0f ? 4u : 0u) | (f.n.y < 0.0f ? 2u : 0u) | (f.n.z < 0.0f ? 1u : 0u);
    return (core::morton3d_30(u.x, u.y, u.z) & ~7u) | octant;
}

/// Primary rays; every hit pixel is appended to `pending` (warp by warp, so a warp's neighbouring
/// pixels stay together) with its occlusion count zeroed; background pixels get AO 1 at once.
/// With `keys`, each pending pixel's sort key and index go beside it.
template <class Query>
__global__ void primary_pass_kernel(Query query, Camera camera, bool with_ao, FrameTargets out, AoPixel* pending,
                                    uint32_t* occluded_count, uint32_t* pending_count, const PackedTriangle* tris,
                                    const BvhNode* root, uint32_t* keys, uint32_t* order, uint32_t* flags) {
    namespace cg = cooperative_groups;
    const uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
    const uint32_t j = blockIdx.y * blockDim.y + threadIdx.y;
    if (i >= camera.width || j >= camera.height) return;
    core::TraversalStatus status;
    const core::SlotHit h = core::primary_hit(camera, i, j, [&](const core::RayData& r) { return query.closest(r, status); });
    const uint32_t p = j * camera.width + i;
    int32_t face;
    float t;
    core::primary_outputs(h.hit, face, t);
    if (out.face_ids) out.face_ids[p] = face;
    if (out.depth) out.depth[p] = t;
    if (status.stack_overflow) atomicOr(flags, 1u);
    if (out.normals) {  // as render_pixel gives it
        out.normals[p] = h.hit.prim == kNoHit ? Vec3{0.0f, 0.0f, 0.0f}
                                              : core::ao_frame(camera.centre, core::primary_ray_direction(camera, i, j),
                                                               h.hit.t, tris[h.slot].v0, tris[h.slot].v1, tris[h.slot].v2)
                                                    .n;
    }
    if (!with_ao || h.hit.prim == kNoHit) {  // no AO rays: AO 1, as render_pixel gives
        if (out.ao) out.ao[p] = 1.0f;
        return;
    }
    const cg::coalesced_group hit = cg::coalesced_threads();
    uint32_t base = 0;
    if (hit.thread_rank() == 0) base = atomicAdd(pending_count, hit.size());
    const uint32_t k = hit.shfl(base, 0) + hit.thread_rank();
    pending[k] = AoPixel{p, h.slot, h.hit.prim, h.hit.t};
    occluded_count[k] = 0;
    if (keys) {
        keys[k] = ao_sort_key(camera, i, j, h.hit, tris[h.slot], root->bounds);
        order[k] = k;
    }
}

/// AO ray r is sample ao.first + r % ao.samples of pending pixel r / ao.samples (of pixel
/// order[r / ao.samples] when sorted); the threads of the grid stride over all of them.
template <class Query>
__global__ void __launch_bounds__(kRayBlock) ao_pass_kernel(Query query, const PackedTriangle* tris, Camera camera,
                                                            core::AoParams ao, const AoPixel* pending,
                                                            const uint32_t* pending_count, const uint32_t* order,
                                                            uint32_t* occluded_count, uint32_t* flags) {
    core::TraversalStatus status;
    const uint64_t rays = uint64_t(*pending_count) * ao.samples;
    for (uint64_t r = uint64_t(blockIdx.x) * kRayBlock + threadIdx.x; r < rays; r += uint64_t(gridDim.x) * kRayBlock) {
        const uint32_t q = static_cast<uint32_t>(r / ao.samples), s = ao.first + static_cast<uint32_t>(r % ao.samples);
        const uint32_t k = order ? order[q] : q;
        const AoPixel a = pending[k];
        const Hit hit{a.t, 0.0f, 0.0f, a.prim};
        const bool occluded = core::ao_sample_occluded(
            camera, a.pixel % camera.width, a.pixel / camera.width, hit, tris[a.slot], s, ao.radius,
            [&](const core::RayData& ray, uint32_t ignore) { return query.occluded(ray, ignore, status); });
        if (occluded) atomicAdd(&occluded_count[k], 1u);
    }
    if (status.stack_overflow) atomicOr(flags, 1u);
}

__global__ void ao_finish_kernel(const AoPixel* pending, const uint32_t* pending_count, const uint32_t* occluded_count,
                                 uint32_t samples, float* ao) {
    const uint32_t count = *pending_count;
    for (uint32_t k = blockIdx.x * blockDim.x + threadIdx.x; k < count; k += gridDim.x * blockDim.x) {
        ao[pending[k].pixel] = core::ao_from_hits(occluded_count[k], samples);
    }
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

template <class Query>
__global__ void __launch_bounds__(kRayBlock) all_hits_kernel(Query query, core::RaySource rays, uint64_t count,
                                                             core::AllHitsSink out, unsigned long long* more, uint32_t* flags) {
    const uint64_t k = uint64_t(blockIdx.x) * kRayBlock + threadIdx.x;
    if (k >= count) return;
    core::TraversalStatus status;
    if (core::all_hits_of_ray(query, rays, out, k, status)) atomicAdd(more, 1ull);
    if (status.stack_overflow) atomicOr(flags, 1u);
}

template <int kStack>
__global__ void __launch_bounds__(kRayBlock) closest_point_kernel(const TraceNode* nodes, const PackedTriangle* tris,
                                                                  const PackedTriangle* id_order, uint32_t triangles,
                                                                  core::Strided points, uint64_t count, float max_dist2,
                                                                  core::SignRule sign,
                                                                  const core::TrianglePseudoNormals* normals,
                                                                  core::PointSink out, uint32_t* flags) {
    const uint64_t k = uint64_t(blockIdx.x) * kRayBlock + threadIdx.x;
    if (k >= count) return;
    core::TraversalStatus status;
    const core::BvhQuery<kStack, core::TestKind::watertight> rays{nodes, tris};
    const core::BruteForceQuery<core::TestKind::watertight> brute{id_order, triangles};
    core::closest_point_of_point(
        points, out, k, max_dist2, sign != core::SignRule::none,
        [&](Vec3 p) {
            if (id_order) return core::closest_point_brute_force(id_order, triangles, p, max_dist2);
            return core::closest_point_bvh2<kStack>(nodes, tris, p, max_dist2, status);
        },
        [&](Vec3 p, const core::ClosestPoint& c) {
            return id_order ? core::inside_by_rule(sign, brute, normals, p, c, status)
                            : core::inside_by_rule(sign, rays, normals, p, c, status);
        });
    if (status.stack_overflow) atomicOr(flags, 1u);
}

template <class Query>
__global__ void __launch_bounds__(kRayBlock) instance_closest_kernel(Query query, core::RaySource rays, uint64_t count,
                                                                     core::HitSink out, core::StridedOut instance,
                                                                     uint32_t* flags) {
    const uint64_t k = uint64_t(blockIdx.x) * kRayBlock + threadIdx.x;
    if (k >= count) return;
    core::TraversalStatus status;
    core::closest_instance_hit_of_ray(query, rays, out, instance, k, status);
    if (status.stack_overflow) atomicOr(flags, 1u);
}

template <class Query>
__global__ void __launch_bounds__(kRayBlock) instance_any_kernel(Query query, core::RaySource rays, uint64_t count,
                                                                 core::StridedOut occluded, uint32_t* flags) {
    const uint64_t k = uint64_t(blockIdx.x) * kRayBlock + threadIdx.x;
    if (k >= count) return;
    core::TraversalStatus status;
    core::any_instance_hit_of_ray(query, rays, occluded, k, status);
    if (status.stack_overflow) atomicOr(flags, 1u);
}

template <class Query>
__global__ void __launch_bounds__(kRayBlock) instance_point_kernel(Query query, core::Strided points, uint64_t count,
                                                                   float max_dist2, core::PointSink out,
                                                                   core::StridedOut instance, uint32_t* flags) {
    const uint64_t k = uint64_t(blockIdx.x) * kRayBlock + threadIdx.x;
    if (k >= count) return;
    core::TraversalStatus status;
    core::closest_instance_point_of_point(query, points, out, instance, k, max_dist2, status);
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

uint64_t CudaBackend::all_hits(const RayBatch& rays, const AllHitsOutputs& out, const QueryOptions& options) {
    DeviceGuard guard(device_id);
    const RayBatch d = device_rays(*this, rays);
    AllHitsOutputs dout;
    dout.count = device_output(out.count, result_staging[4]);
    std::optional<MutableArrayView> AllHitsOutputs::*fields[4] = {&AllHitsOutputs::t, &AllHitsOutputs::prim, &AllHitsOutputs::u,
                                                                  &AllHitsOutputs::v};
    for (int f = 0; f < 4; ++f) {
        if (out.*fields[f]) dout.*fields[f] = device_output(*(out.*fields[f]), result_staging[f]);
    }
    const uint64_t count = rays.origins.rows;
    unsigned long long* more = hit_counter.ensure(1);
    BVHF_CUDA_CHECK(cudaMemsetAsync(more, 0, sizeof(unsigned long long), stream_));
    const core::RaySource src = detail::ray_source(d);
    const core::AllHitsSink sink = detail::all_hits_sink(dout);
    with_query(*this, options.test, options.brute_force, [&](auto query) {
        launch("all_hits", blocks_for(count, kRayBlock), kRayBlock, stream_, all_hits_kernel<decltype(query)>, query, src, count,
               sink, more, flags.get());
    });
    BVHF_CUDA_CHECK(cudaMemcpyAsync(&host->more_hits, more, sizeof(unsigned long long), cudaMemcpyDeviceToHost, stream_));
    finish_output(out.count, dout.count);
    for (int f = 0; f < 4; ++f) {
        if (out.*fields[f]) finish_output(*(out.*fields[f]), *(dout.*fields[f]));
    }
    check_flags("all_hits");  // synchronises: host->more_hits has arrived
    return host->more_hits;
}

void CudaBackend::closest_point(const ArrayView& points, const PointOutputs& out, const PointQueryOptions& options) {
    DeviceGuard guard(device_id);
    const ArrayView dpoints = device_input(points, ray_staging[0]);
    PointOutputs dout;
    std::optional<MutableArrayView> PointOutputs::*fields[6] = {&PointOutputs::distance, &PointOutputs::prim, &PointOutputs::u,
                                                                &PointOutputs::v,        &PointOutputs::point, &PointOutputs::inside};
    for (int f = 0; f < 6; ++f) {
        if (out.*fields[f]) dout.*fields[f] = device_output(*(out.*fields[f]), result_staging[f]);
    }
    const uint64_t count = points.rows;
    const float max_dist2 = core::fmul(options.max_distance, options.max_distance);
    const PackedTriangle* id_tris = nullptr;
    uint32_t depth = 0;
    if (options.brute_force) {
        ensure_id_order();
        id_tris = id_order.get();
    } else {
        require_tree();
        ensure_trace();  // a wide8 tree's BVH2 trace nodes, made once
        depth = traversal_depth_bound(false);
    }
    const core::SignRule sign = detail::sign_rule(options.sign);
    if (sign == core::SignRule::pseudo_normal) ensure_pseudo_normals();
    const auto run = [&](auto stack) {
        constexpr int kStack = decltype(stack)::value;
        launch("closest_point", blocks_for(count, kRayBlock), kRayBlock, stream_, closest_point_kernel<kStack>,
               static_cast<const TraceNode*>(trace.get()), static_cast<const PackedTriangle*>(triangles.get()), id_tris,
               num_triangles(), detail::strided(dpoints), count, max_dist2, sign,
               static_cast<const core::TrianglePseudoNormals*>(pseudo_normals.get()), detail::point_sink(dout), flags.get());
    };
    if (core::stack_size_for(depth) == 64) run(std::integral_constant<int, 64>{});
    else run(std::integral_constant<int, 128>{});
    for (int f = 0; f < 6; ++f) {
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

// ---- instances (InstanceAccel): this backend as a mesh, or as the top level --------------------

core::BottomLevel CudaBackend::bottom_level(bool id_order_wanted, uint32_t* depth) {
    DeviceGuard guard(device_id);
    require_tree();
    *depth = traversal_depth_bound(true);
    // What is made here is made on this mesh's stream; the instances' queries run on the top
    // level's, so it is complete before the pointer is handed out.
    if (id_order_wanted) {
        ensure_id_order();
        BVHF_CUDA_CHECK(stream_synchronize(stream_));
        return core::BottomLevel{nullptr, id_order.get()};
    }
    if (!trace_current) {
        ensure_trace();  // a wide8 tree's BVH2 trace nodes, made once
        BVHF_CUDA_CHECK(stream_synchronize(stream_));
    }
    return core::BottomLevel{trace.get(), triangles.get()};
}

Aabb CudaBackend::root_bounds() {
    DeviceGuard guard(device_id);
    require_tree();
    BvhNode root;
    BVHF_CUDA_CHECK(cudaMemcpyAsync(&root, nodes.get(), sizeof(BvhNode), cudaMemcpyDeviceToHost, stream_));
    BVHF_CUDA_CHECK(stream_synchronize(stream_));
    return root.bounds;
}

core::InstanceView CudaBackend::instance_view(const InstanceTables& t) {
    require_tree();
    ensure_trace();
    if (instance_generation != t.generation) {
        const auto put = [&](auto& buffer, const auto& host) {
            auto* out = buffer.ensure(std::max<size_t>(host.size(), 1));
            if (!host.empty())
                BVHF_CUDA_CHECK(cudaMemcpyAsync(out, host.data(), host.size() * sizeof(host[0]), cudaMemcpyHostToDevice, stream_));
        };
        put(instance_records, t.records);
        put(instance_meshes, t.meshes);
        put(instance_id_order, t.id_order);
        put(instance_counts, t.triangle_counts);
        BVHF_CUDA_CHECK(stream_synchronize(stream_));  // the host tables may change once this returns
        instance_generation = t.generation;
    }
    return core::InstanceView{trace.get(), triangles.get(), instance_records.get(), static_cast<uint32_t>(t.records.size()),
                              instance_meshes.get(), instance_id_order.get(), instance_counts.get(), t.depth_bound};
}

void CudaBackend::instance_closest_hit(const InstanceTables& tables, const RayBatch& rays, const HitOutputs& out,
                                       const std::optional<MutableArrayView>& instance, const QueryOptions& options) {
    DeviceGuard guard(device_id);
    const core::InstanceView view = instance_view(tables);
    const RayBatch d = device_rays(*this, rays);
    HitOutputs dout;
    std::optional<MutableArrayView> HitOutputs::*fields[4] = {&HitOutputs::t, &HitOutputs::prim, &HitOutputs::u, &HitOutputs::v};
    for (int f = 0; f < 4; ++f) {
        if (out.*fields[f]) dout.*fields[f] = device_output(*(out.*fields[f]), result_staging[f]);
    }
    const std::optional<MutableArrayView> dinstance =
        instance ? std::optional<MutableArrayView>(device_output(*instance, result_staging[4])) : std::nullopt;
    const uint64_t count = rays.origins.rows;
    const core::RaySource src = detail::ray_source(d);
    const core::HitSink sink = detail::hit_sink(dout);
    const core::StridedOut ids = dinstance ? detail::strided(*dinstance) : core::StridedOut{};
    core::with_instance_query(view, options.test, options.brute_force, [&](auto query) {
        launch("instances: closest_hit", blocks_for(count, kRayBlock), kRayBlock, stream_,
               instance_closest_kernel<decltype(query)>, query, src, count, sink, ids, flags.get());
    });
    for (int f = 0; f < 4; ++f) {
        if (out.*fields[f]) finish_output(*(out.*fields[f]), *(dout.*fields[f]));
    }
    if (instance) finish_output(*instance, *dinstance);
}

void CudaBackend::instance_any_hit(const InstanceTables& tables, const RayBatch& rays, const MutableArrayView& occluded,
                                   const QueryOptions& options) {
    DeviceGuard guard(device_id);
    const core::InstanceView view = instance_view(tables);
    const RayBatch d = device_rays(*this, rays);
    const MutableArrayView docc = device_output(occluded, result_staging[0]);
    const uint64_t count = rays.origins.rows;
    const core::RaySource src = detail::ray_source(d);
    const core::StridedOut occ = detail::strided(docc);
    core::with_instance_query(view, options.test, options.brute_force, [&](auto query) {
        launch("instances: any_hit", blocks_for(count, kRayBlock), kRayBlock, stream_, instance_any_kernel<decltype(query)>,
               query, src, count, occ, flags.get());
    });
    finish_output(occluded, docc);
}

void CudaBackend::instance_closest_point(const InstanceTables& tables, const ArrayView& points, const PointOutputs& out,
                                         const std::optional<MutableArrayView>& instance, const PointQueryOptions& options) {
    DeviceGuard guard(device_id);
    const core::InstanceView view = instance_view(tables);
    const ArrayView dpoints = device_input(points, ray_staging[0]);
    PointOutputs dout;
    std::optional<MutableArrayView> PointOutputs::*fields[5] = {&PointOutputs::distance, &PointOutputs::prim, &PointOutputs::u,
                                                                &PointOutputs::v, &PointOutputs::point};
    for (int f = 0; f < 5; ++f) {
        if (out.*fields[f]) dout.*fields[f] = device_output(*(out.*fields[f]), result_staging[f]);
    }
    const std::optional<MutableArrayView> dinstance =
        instance ? std::optional<MutableArrayView>(device_output(*instance, result_staging[5])) : std::nullopt;
    const uint64_t count = points.rows;
    const float max_dist2 = core::fmul(options.max_distance, options.max_distance);
    const core::StridedOut ids = dinstance ? detail::strided(*dinstance) : core::StridedOut{};
    core::with_instance_query(view, TriangleTest::watertight, options.brute_force, [&](auto query) {
        launch("instances: closest_point", blocks_for(count, kRayBlock), kRayBlock, stream_, instance_point_kernel<decltype(query)>,
               query, detail::strided(dpoints), count, max_dist2, detail::point_sink(dout), ids, flags.get());
    });
    for (int f = 0; f < 5; ++f) {
        if (out.*fields[f]) finish_output(*(out.*fields[f]), *(dout.*fields[f]));
    }
    if (instance) finish_output(*instance, *dinstance);
}

void CudaBackend::launch_frame(const Camera& camera, const RenderOptions& options, int32_t* d_face_ids, float* d_t,
                               float* d_ao, Vec3* d_normals) {
    const dim3 block(options.tile_width, options.tile_height);
    const dim3 grid(blocks_for(camera.width, block.x), blocks_for(camera.height, block.y));
    const FrameTargets out{d_face_ids, d_t, d_ao, d_normals};
    const core::AoParams ao_params = core::ao_params(options);
    const uint32_t samples = options.ao_samples;
    const size_t pixels = size_t(camera.width) * camera.height;
    // Counters and CUB's item counts are 32-bit.
    if (options.schedule != FrameSchedule::fused && pixels >= (1ull << 30)) {
        throw Error(std::string("render: the ") + frame_schedule_name(options.schedule) + " schedule takes frames below 2^30 pixels");
    }
    // The resident blocks of a kernel on this card: the grid of a kernel that strides over its work.
    const auto resident_grid = [&](auto kernel) {
        int per_sm = 0;
        BVHF_CUDA_CHECK(cudaOccupancyMaxActiveBlocksPerMultiprocessor(&per_sm, kernel, kRayBlock, 0));
        return static_cast<uint32_t>(std::max(per_sm, 1)) * sm_count;
    };
    with_query(*this, options.test, options.brute_force, [&](auto query) {
        using Query = decltype(query);
        // Hit triangles are read by slot, from the triangles the query traverses.
        switch (options.schedule) {
            case FrameSchedule::fused:
                launch("frame", grid, block, stream_, frame_kernel<Query>, query, query.tris, camera, ao_params, out, flags.get());
                break;
            case FrameSchedule::persistent: {
                uint32_t* next = frame_work.ensure(1);
                BVHF_CUDA_CHECK(cudaMemsetAsync(next, 0, sizeof(uint32_t), stream_));
                // Below 2^32 with the fetches beyond it (one per warp), for frames below 2^30 pixels.
                const uint64_t total = uint64_t(blocks_for(camera.width, kTileW)) * blocks_for(camera.height, kTileH) * 32;
                launch("frame_persistent", resident_grid(persistent_frame_kernel<Query>), kRayBlock, stream_,
                       persistent_frame_kernel<Query>, query, query.tris, camera, ao_params, out, next, static_cast<uint32_t>(total),
                       flags.get());
                break;
            }
            case FrameSchedule::separate_ao:
            case FrameSchedule::sorted_ao: {
                const bool sorted = options.schedule == FrameSchedule::sorted_ao && samples > 0;
                AoPixel* pending = reinterpret_cast<AoPixel*>(ao_pending.ensure(pixels * sizeof(AoPixel)));
                uint32_t* counts = ao_occluded.ensure(pixels);
                uint32_t* pending_count = frame_work.ensure(1);
                BVHF_CUDA_CHECK(cudaMemsetAsync(pending_count, 0, sizeof(uint32_t), stream_));
                uint32_t *keys = nullptr, *order = nullptr;
                if (sorted) {
                    keys = ao_keys[0].ensure(pixels);
                    order = ao_order[0].ensure(pixels);
                    ao_keys[1].ensure(pixels);
                    ao_order[1].ensure(pixels);
                    // Slots past the pending pixels sort last: above every key (< 2^30) in bits 0..30.
                    BVHF_CUDA_CHECK(cudaMemsetAsync(keys, 0xFF, pixels * sizeof(uint32_t), stream_));
                }
                launch("frame_primary", grid, block, stream_, primary_pass_kernel<Query>, query, camera, samples > 0, out,
                       pending, counts, pending_count, query.tris, static_cast<const BvhNode*>(nodes.get()), keys, order,
                       flags.get());
                if (samples == 0) break;
                if (sorted) {
                    cub::DoubleBuffer<uint32_t> k(ao_keys[0].get(), ao_keys[1].get()), v(ao_order[0].get(), ao_order[1].get());
                    const int n = static_cast<int>(pixels);
                    size_t temp = 0;
                    BVHF_CUDA_CHECK(cub::DeviceRadixSort::SortPairs(nullptr, temp, k, v, n, 0, 31, stream_));
                    BVHF_CUDA_CHECK(cub::DeviceRadixSort::SortPairs(ao_sort_temp.ensure(temp), temp, k, v, n, 0, 31, stream_));
                    record_launch("ao_sort (CUB)", stream_);
                    order = v.Current();
                }
                launch("frame_ao", resident_grid(ao_pass_kernel<Query>), kRayBlock, stream_, ao_pass_kernel<Query>, query,
                       query.tris, camera, ao_params, static_cast<const AoPixel*>(pending),
                       static_cast<const uint32_t*>(pending_count), static_cast<const uint32_t*>(order), counts, flags.get());
                if (d_ao) {
                    launch("frame_ao_finish", sm_count * 4, 256, stream_, ao_finish_kernel,
                           static_cast<const AoPixel*>(pending), static_cast<const uint32_t*>(pending_count),
                           static_cast<const uint32_t*>(counts), samples, d_ao);
                }
                break;
            }
        }
    });
}

void CudaBackend::render(const Camera& camera, const RenderOptions& options, const FrameOutputs& out) {
    DeviceGuard guard(device_id);
    const size_t pixels = size_t(camera.width) * camera.height;
    const bool denoise = options.denoise.enabled;
    // Outputs in device memory are written in place; host outputs go through the framebuffers. The
    // denoiser needs the raw frame's face ids, t and normals, and writes the AO (into the
    // framebuffer when not asked for: a timed frame does all its work).
    const auto target = [&](const std::optional<MutableArrayView>& v, auto& buffer, bool needed) -> decltype(buffer.get()) {
        if (v && v->memory == MemoryKind::cuda) return static_cast<decltype(buffer.get())>(v->data);
        if (!v && !needed) return nullptr;
        return buffer.ensure(pixels);
    };
    int32_t* d_face = target(out.face_ids, face_ids, denoise);
    float* d_t = target(out.t, depth, denoise);
    float* d_ao = target(out.ao, ao, denoise);
    Vec3* d_normals = target(out.normals, normals, denoise);
    float* d_noisy = denoise ? target(out.ao_noisy, ao_noisy, true) : nullptr;
    launch_frame(camera, options, d_face, d_t, denoise ? d_noisy : d_ao, d_normals);
    if (denoise) denoise_ao(camera, d_face, d_t, d_normals, d_noisy, options.ao_samples, options.denoise, d_ao);
    bool copied = false;
    const auto back = [&](const std::optional<MutableArrayView>& v, const void* d, size_t bytes) {
        if (!v || v->memory == MemoryKind::cuda) return;
        BVHF_CUDA_CHECK(cudaMemcpyAsync(v->data, d, bytes, cudaMemcpyDeviceToHost, stream_));
        copied = true;
    };
    back(out.face_ids, d_face, pixels * sizeof(int32_t));
    back(out.t, d_t, pixels * sizeof(float));
    back(out.ao, d_ao, pixels * sizeof(float));
    back(out.normals, d_normals, pixels * sizeof(Vec3));
    if (denoise) back(out.ao_noisy, d_noisy, pixels * sizeof(float));
    if (copied) check_flags("render");  // synchronises: the host arrays are complete on return
}

}  // namespace bvhforge::cuda
