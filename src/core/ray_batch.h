// One ray of a caller's batch in, one result out: the per-ray steps of Accel::closest_hit and
// any_hit that the CPU loops and the CUDA kernels share.
#pragma once

#include <cstdint>

#include "bvhforge/types.h"
#include "core/ingest.h"
#include "core/math/fp.h"
#include "core/ray.h"
#include "core/strided.h"
#include "core/traverse.h"

namespace bvhforge::core {

/// A batch of rays as views: (N, 3) origins and directions, (N) tmin and tmax or scalars.
struct RaySource {
    Strided origins, directions, tmin, tmax;
    float tmin_value = 0.0f, tmax_value = 0.0f;
};

BVHF_HD Ray load_ray(const RaySource& s, uint64_t i) {
    Ray r;
    r.origin = load_vec3(s.origins, i);
    r.dir = load_vec3(s.directions, i);
    r.tmin = s.tmin.present() ? load_real(s.tmin, i) : s.tmin_value;
    r.tmax = s.tmax.present() ? load_real(s.tmax, i) : s.tmax_value;
    return r;
}

/// A ray the traversal can take: an origin within +-kMaxCoordinate, a finite direction that is
/// not zero, and an interval with no NaN end and tmin <= tmax. Anything else hits nothing
/// (documented in bvhforge/accel.h), so no NaN reaches the box and triangle tests.
BVHF_HD bool ray_is_traceable(const Ray& r) {
    const bool finite = point_in_range(r.origin) && is_finite(r.dir.x) && is_finite(r.dir.y) && is_finite(r.dir.z);
    const bool nonzero = r.dir.x != 0.0f || r.dir.y != 0.0f || r.dir.z != 0.0f;
    return finite && nonzero && r.tmin <= r.tmax;  // false for a NaN end
}

/// Where closest-hit results go; absent fields are skipped.
struct HitSink {
    StridedOut t, prim, u, v;
};

/// Writes one result; a miss is t = +inf, prim = kNoHit (-1 in signed types), u = v = 0.
BVHF_HD void store_hit(const HitSink& s, uint64_t i, const Hit& h) {
    const bool hit = h.prim != kNoHit;
    if (s.t.present()) store_real(s.t, i, hit ? h.t : bits_float(0x7f800000u));
    if (s.prim.present()) store_id(s.prim, i, h.prim);
    if (s.u.present()) store_real(s.u, i, hit ? h.u : 0.0f);
    if (s.v.present()) store_real(s.v, i, hit ? h.v : 0.0f);
}

/// Closest hit of ray i of the batch through `query` (core/query.h), stored into the sink.
template <class Query>
BVHF_HD void closest_hit_of_ray(const Query& query, const RaySource& rays, const HitSink& out, uint64_t i,
                                TraversalStatus& status) {
    const Ray r = load_ray(rays, i);
    Hit h{0.0f, 0.0f, 0.0f, kNoHit};
    if (ray_is_traceable(r)) h = query.closest(make_ray_data(r), status).hit;
    store_hit(out, i, h);
}

/// The triangle ray i's any hit skips: ignore[i], none (kNoHit) for a negative or too large id or
/// without an ignore list.
BVHF_HD uint32_t ignored_id(const Strided& ignore, uint64_t i) {
    if (!ignore.present()) return kNoHit;
    const int64_t id = load_integer(ignore, i);
    return id < 0 || id > 0xFFFFFFFFll ? kNoHit : static_cast<uint32_t>(id);
}

/// Any hit of ray i, skipping triangle ignore[i] when an ignore list is given (-1: none).
template <class Query>
BVHF_HD void any_hit_of_ray(const Query& query, const RaySource& rays, const StridedOut& occluded,
                            const Strided& ignore, uint64_t i, TraversalStatus& status) {
    const Ray r = load_ray(rays, i);
    store_flag(occluded, i, ray_is_traceable(r) && query.occluded(make_ray_data(r), ignored_id(ignore, i), status));
}

}  // namespace bvhforge::core
