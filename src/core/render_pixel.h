// One pixel of the course's frame: primary closest hit, then ambient occlusion. Both backends
// and the brute-force oracle call this with their own queries.
#pragma once

#include <cstdint>

#include "core/ao.h"
#include "core/camera_ray.h"
#include "core/ray.h"
#include "core/traverse.h"

namespace bvhforge::core {

/// `closest(const RayData&) -> SlotHit` and `occluded(const RayData&, uint32_t ignore) -> bool`
/// are the backend's queries; `tris` is indexed by the slots `closest` returns.
template <class Closest, class Occluded>
BVHF_HD void render_pixel(const Camera& cam, uint32_t i, uint32_t j, uint32_t ao_samples,
                          const PackedTriangle* tris, Closest&& closest, Occluded&& occluded,
                          int32_t& face_id, float& t, float& ao) {
    const Vec3 dir = primary_ray_direction(cam, i, j);
    const RayData primary = make_ray_data(cam.centre, dir, kPrimaryTmin, kFltMax);
    const SlotHit h = closest(primary);
    const uint32_t pixel = j * cam.width + i;
    face_id = h.hit.prim == kNoHit ? -1 : static_cast<int32_t>(h.hit.prim);
    t = h.hit.prim == kNoHit ? bits_float(0x7f800000u) : h.hit.t;
    if (ao_samples == 0) {
        ao = 1.0f;
        return;
    }
    const PackedTriangle tri = h.hit.prim == kNoHit ? PackedTriangle{} : tris[h.slot];
    ao = ambient_occlusion(pixel, cam.centre, dir, h.hit, tri, ao_samples,
                           [&](Vec3 o, Vec3 d, uint32_t ignore) {
                               return occluded(make_ray_data(o, d, kAoTmin, kFltMax), ignore);
                           });
}

}  // namespace bvhforge::core
