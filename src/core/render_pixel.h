// One pixel of the course's frame: primary closest hit, then ambient occlusion. Both backends
// and the brute-force oracle call this with their own queries.
#pragma once

#include <cstdint>

#include "bvhforge/render.h"
#include "core/ao.h"
#include "core/camera_ray.h"
#include "core/ray.h"
#include "core/traverse.h"

namespace bvhforge::core {

/// Pixel (i, j)'s primary ray.
BVHF_HD Ray primary_ray(const Camera& cam, uint32_t i, uint32_t j) {
    return Ray{cam.centre, kPrimaryTmin, primary_ray_direction(cam, i, j), kFltMax};
}

/// The closest hit of pixel (i, j)'s primary ray; `closest(const RayData&) -> SlotHit`.
template <class Closest>
BVHF_HD SlotHit primary_hit(const Camera& cam, uint32_t i, uint32_t j, Closest&& closest) {
    return closest(make_ray_data(primary_ray(cam, i, j)));
}

/// The face id and t a frame records for a primary hit (-1 and +inf for the background).
BVHF_HD void primary_outputs(const Hit& hit, int32_t& face_id, float& t) {
    face_id = hit.prim == kNoHit ? -1 : static_cast<int32_t>(hit.prim);
    t = hit.prim == kNoHit ? bits_float(0x7f800000u) : hit.t;
}

/// Whether AO sample `s` (its index among all the pixel's samples) of pixel (i, j), whose primary
/// ray hit `tri`, is occluded within `radius`: one of the rays render_pixel traces, for passes that
/// trace AO rays apart from their pixel.
template <class Occluded>
BVHF_HD bool ao_sample_occluded(const Camera& cam, uint32_t i, uint32_t j, const Hit& hit, const PackedTriangle& tri,
                                uint32_t s, float radius, Occluded&& occluded) {
    const AoFrame f = ao_frame(cam.centre, primary_ray_direction(cam, i, j), hit.t, tri.v0, tri.v1, tri.v2);
    const Vec3 d = ao_sample_direction(f, ao_seed(j * cam.width + i, hit.t), s);
    return occluded(make_ray_data(f.origin, d, kAoTmin, radius), hit.prim);
}

/// The AO samples of checked render options.
inline AoParams ao_params(const RenderOptions& o) {
    return AoParams{o.ao_samples, o.ao_first_sample, o.ao_radius < kFltMax ? o.ao_radius : kFltMax};
}

/// What a frame records of one pixel.
struct PixelResult {
    int32_t face_id;  ///< -1 for the background
    float t;          ///< +inf for the background
    float ao;         ///< 1 for the background and for frames without AO samples
    Vec3 normal;      ///< the AO frame's normal (geometric, facing the camera); 0 for the background
};

/// What a frame records of pixel (i, j) whose primary ray in direction `dir` found `h`: the
/// second half of render_pixel, for a backend that traces its primary rays apart (the CPU makes
/// them 8 at a time). `occluded`, `tris`, `with_normal` and `make_ao_rays` as render_pixel's.
template <class Occluded, class MakeRays = MakeAoRays>
BVHF_HD PixelResult shade_pixel(const Camera& cam, uint32_t i, uint32_t j, Vec3 dir, const SlotHit& h, const AoParams& ao,
                                const PackedTriangle* tris, Occluded&& occluded, bool with_normal = false,
                                const MakeRays& make_ao_rays = MakeRays{}) {
    PixelResult out{-1, 0.0f, 1.0f, Vec3{0.0f, 0.0f, 0.0f}};
    primary_outputs(h.hit, out.face_id, out.t);
    if (h.hit.prim == kNoHit || (ao.samples == 0 && !with_normal)) return out;
    const PackedTriangle& tri = tris[h.slot];
    const AoFrame f = ao_frame(cam.centre, dir, h.hit.t, tri.v0, tri.v1, tri.v2);
    out.normal = f.n;
    if (ao.samples == 0) return out;
    out.ao = ambient_occlusion(j * cam.width + i, f, h.hit, ao, occluded, make_ao_rays);
    return out;
}

/// `closest(const RayData&) -> SlotHit` and `occluded(const RayData&, uint32_t ignore) -> bool`
/// are the backend's queries; `tris` is indexed by the slots `closest` returns. The normal is
/// computed only with AO samples or `with_normal` (primary-only frames read no triangle). The AO
/// rays are made by `make_ao_rays` (core::MakeAoRays, or a backend's equal of it).
template <class Closest, class Occluded, class MakeRays = MakeAoRays>
BVHF_HD PixelResult render_pixel(const Camera& cam, uint32_t i, uint32_t j, const AoParams& ao,
                                 const PackedTriangle* tris, Closest&& closest, Occluded&& occluded,
                                 bool with_normal = false, const MakeRays& make_ao_rays = MakeRays{}) {
    const Ray r = primary_ray(cam, i, j);
    return shade_pixel(cam, i, j, r.dir, closest(make_ray_data(r)), ao, tris, occluded, with_normal, make_ao_rays);
}

}  // namespace bvhforge::core
