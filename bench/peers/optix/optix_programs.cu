// optix_bench: the OptiX programs. Every pixel runs bvhforge's own core::render_pixel (src/core/
// render_pixel.h): the same primary ray (primary_ray_direction, kPrimaryTmin), the same AO frame,
// seed, LCG and directions (ao.h, kAoTmin, t_max FLT_MAX); only the two queries are OptiX traces.
//
//   __raygen__frame_opaque  primary closest hit + AO rays as an OptiX user writes them: opaque
//                           geometry, TERMINATE_ON_FIRST_HIT | DISABLE_CLOSESTHIT, nothing skipped
//   __raygen__frame_ignore  the same, but the AO rays skip the primary hit's triangle as bvhforge's
//                           do (any-hit program + optixIgnoreIntersection): the same work as bvhforge
//   __raygen__primary       primary rays alone (render_pixel with 0 AO samples)
//
// Payload: word 0 = triangle id or kMissed, word 1 = t bits (primary) / the id to ignore (AO).
// Compiled to OptiX IR (or PTX) by CMake and embedded into optix_bench.
#include <optix.h>

#include "core/render_pixel.h"
#include "optix_params.h"

extern "C" {
__constant__ bvhf_optix::Params params;
}

namespace {

using namespace bvhforge;
using bvhf_optix::kMissed;

__device__ __forceinline__ float3 to_float3(Vec3 v) { return make_float3(v.x, v.y, v.z); }

/// The primary query: closest hit, and the hit triangle's vertices into `tri` (render_pixel reads
/// tris[slot] for the AO frame; slot 0 of the caller's one-triangle array).
__device__ __forceinline__ core::SlotHit trace_closest(const core::RayData& r, PackedTriangle& tri) {
    uint32_t prim = kMissed, t_bits = 0;
    optixTrace(params.handle, to_float3(r.origin), to_float3(r.dir), r.tmin, r.tmax, 0.0f, OptixVisibilityMask(255),
               OPTIX_RAY_FLAG_DISABLE_ANYHIT, 0, 1, 0, prim, t_bits);
    core::SlotHit h;
    h.hit = Hit{__uint_as_float(t_bits), 0.0f, 0.0f, prim};
    h.slot = 0;
    if (prim != kMissed) {
        const TriangleIndices ix = params.indices[prim];
        tri.v0 = params.vertices[ix.v0];
        tri.v1 = params.vertices[ix.v1];
        tri.v2 = params.vertices[ix.v2];
        tri.id = prim;
    }
    return h;
}

/// The AO query. kIgnore: the any-hit program skips triangle `ignore` (ENFORCE_ANYHIT turns it on
/// for these rays over the opaque GAS); else the first hit of any triangle ends the ray.
template <bool kIgnore>
__device__ __forceinline__ bool trace_occluded(const core::RayData& r, uint32_t ignore) {
    uint32_t result = 0;
    constexpr uint32_t flags = OPTIX_RAY_FLAG_TERMINATE_ON_FIRST_HIT | OPTIX_RAY_FLAG_DISABLE_CLOSESTHIT |
                               (kIgnore ? OPTIX_RAY_FLAG_ENFORCE_ANYHIT : 0u);
    if constexpr (kIgnore) {
        optixTrace(params.handle, to_float3(r.origin), to_float3(r.dir), r.tmin, r.tmax, 0.0f, OptixVisibilityMask(255),
                   flags, 0, 1, 0, result, ignore);
    } else {
        optixTrace(params.handle, to_float3(r.origin), to_float3(r.dir), r.tmin, r.tmax, 0.0f, OptixVisibilityMask(255),
                   flags, 0, 1, 0, result);
    }
    return result != kMissed;
}

/// One pixel exactly as bvhforge's frame kernel (src/cuda/trace.cu) computes it.
template <bool kIgnore>
__device__ __forceinline__ void frame_pixel(uint32_t samples) {
    const uint3 idx = optixGetLaunchIndex();
    const uint32_t i = idx.x, j = idx.y;
    Camera cam;
    memcpy(&cam, params.camera, sizeof cam);
    if (i >= cam.width || j >= cam.height) return;
    PackedTriangle tri{};
    const core::PixelResult r = core::render_pixel(
        cam, i, j, core::AoParams{samples}, &tri, [&](const core::RayData& ray) { return trace_closest(ray, tri); },
        [&](const core::RayData& ray, uint32_t ignore) { return trace_occluded<kIgnore>(ray, ignore); });
    const size_t p = size_t(j) * cam.width + i;
    if (params.face_ids) params.face_ids[p] = r.face_id;
    if (params.t) params.t[p] = r.t;
    if (params.ao && samples) params.ao[p] = r.ao;
}

}  // namespace

extern "C" __global__ void __raygen__frame_opaque() { frame_pixel<false>(params.ao_samples); }
extern "C" __global__ void __raygen__frame_ignore() { frame_pixel<true>(params.ao_samples); }
extern "C" __global__ void __raygen__primary() { frame_pixel<false>(0); }

extern "C" __global__ void __closesthit__primary() {
    optixSetPayload_0(optixGetPrimitiveIndex());
    optixSetPayload_1(__float_as_uint(optixGetRayTmax()));
}

extern "C" __global__ void __anyhit__ao_ignore() {
    if (optixGetPrimitiveIndex() == optixGetPayload_1()) optixIgnoreIntersection();
    // Otherwise the hit is accepted and TERMINATE_ON_FIRST_HIT ends the ray.
}

extern "C" __global__ void __miss__ray() { optixSetPayload_0(kMissed); }
