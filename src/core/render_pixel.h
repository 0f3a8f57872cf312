// One pixel of the course's frame: primary closest hit, then ambient occlusion. Both backends
// and the brute-force oracle call this with their own queries.
#pragma once

#include <cstdint>

#include "core/ao.h"
#include "core/camera_ray.h"
#include "core/ray.h"
#include "core/traverse.h"

namespace bvhforge::core {

/// The closest hit of pixel (i, j)'s primary ray; `closest(const RayData&) -> SlotHit`.
template <class Closest>
BVHF_HD SlotHit primary_hit(const Camera& cam, uint32_t i, uint32_t j, Closest&& closest) {
    return closest(make_ray_data(cam.centre, primary_ray_direction(cam, i, j), kPrimaryTmin, kFltMax));
}

/// The face id and t a frame records for a primary hit (-1 and +inf for the background).
BVHF_HD void primary_outputs(const Hit& hit, int32_t& face_id, float& t) {
    face_id = hit.prim == kNoHit ? -1 : static_cast<int32_t>(hit.prim);
    t = hit.prim == kNoHit ? bits_float(0x7f800000u) : hit.t;
}

/// Whether AO sample `s` of pixel (i, j), whose primary ray hit `tri`, is occluded: one of the
/// rays render_pixel traces, for passes that trace AO rays apart from their pixel.
template <class Occluded>
BVHF_HD bool ao_sample_occluded(const Camera& cam, uint32_t i, uint32_t j, const Hit& hit, const PackedTriangle& tri,
                                uint32_t s, Occluded&& occluded) {
    const AoFrame f = ao_frame(cam.centre, primary_ray_direction(cam, i, j), hit.t, tri.v0, tri.v1, tri.v2);
    const Vec3 d = ao_sample_direction(f, ao_seed(j * cam.width + i, hit.t), s);
    return occluded(make_ray_data(f.origin, d, kAoTmin, kFltMax), hit.prim);
}

/// `closest(const RayData&) -> SlotHit` and `occluded(const RayData&, uint32_t ignore) -> bool`
/// are the backend's queries; `tris` is indexed by the slots `closest` returns.
template <class Closest, class Occluded>
BVHF_HD void render_pixel(const Camera& cam, uint32_t i, uint32_t j, uint32_t ao_samples,
                          const PackedTriangle* tris, Closest&& closest, Occluded&& occluded,
                          int32_t& face_id, float& t, float& ao) {
    const Vec3 dir = primary_ray_direction(cam, i, j);
    const SlotHit h = primary_hit(cam, i, j, closest);
    const uint32_t pixel = j * cam.width + i;
    primary_outputs(h.hit, face_id, t);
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
