// Per-ray data shared by the box test, both triangle tests and the traversal loop.
#pragma once

#include "bvhforge/types.h"
#include "core/intersect/watertight.h"
#include "core/math/vec.h"

namespace bvhforge::core {

struct RayData {
    Vec3 origin;
    Vec3 dir;
    Vec3 inv_dir;  ///< 1 / dir per axis (IEEE: +-inf for a zero component)
    float tmin, tmax;
    bool neg_x, neg_y, neg_z;  ///< the ray enters a slab through its hi plane on this axis
    WatertightRay woop;
};

/// A ray's traversal data from its parts, the inverse direction and the watertight setup already
/// made (by make_ray_data, or lane by lane by cpu::Simd8MakeAoRays).
BVHF_HD RayData ray_data_from(Vec3 origin, Vec3 dir, Vec3 inv_dir, const WatertightRay& woop, float tmin,
                              float tmax) {
    RayData r;
    r.origin = origin;
    r.dir = dir;
    r.inv_dir = inv_dir;
    r.tmin = tmin;
    r.tmax = tmax;
    // signbit, not "< 0": a direction of -0.0 has inverse -inf and must enter through hi.
    r.neg_x = (float_bits(inv_dir.x) >> 31) != 0;
    r.neg_y = (float_bits(inv_dir.y) >> 31) != 0;
    r.neg_z = (float_bits(inv_dir.z) >> 31) != 0;
    // Field by field: an aggregate copy of woop became a 16-byte load of the scalar stores that
    // had just made it, which cannot forward (a ~15-cycle stall per ray on Zen 3, 7% of primary
    // rays; docs/performance.md, issue 15).
    r.woop.kx = woop.kx;
    r.woop.ky = woop.ky;
    r.woop.kz = woop.kz;
    r.woop.sx = woop.sx;
    r.woop.sy = woop.sy;
    r.woop.sz = woop.sz;
    return r;
}

BVHF_HD RayData make_ray_data(Vec3 origin, Vec3 dir, float tmin, float tmax) {
    Vec3 inv_dir;
    const WatertightRay woop = watertight_setup(dir, inv_dir);
    return ray_data_from(origin, dir, inv_dir, woop, tmin, tmax);
}

BVHF_HD RayData make_ray_data(const Ray& ray) {
    return make_ray_data(ray.origin, ray.dir, ray.tmin, ray.tmax);
}

/// make_ray_data of n rays: core's maker of a block of rays; a backend may have its own that
/// gives the same rays bit for bit (cpu::Simd8MakeRays).
struct MakeRays {
    BVHF_HD void operator()(const Ray* in, uint32_t n, RayData* out) const {
        for (uint32_t a = 0; a < n; ++a) out[a] = make_ray_data(in[a]);
    }
};

/// Relative slack of the box test. It makes the test conservative against the rounding of the
/// slab distances themselves (Ize, "Robust BVH Ray Traversal", JCGT 2(2) 2013, needs 2*gamma(3))
/// and against the few-ulp error of a triangle's own t, so that pruning by the best hit never
/// drops a triangle the brute-force oracle would report: BVH and brute force agree per pixel.
inline constexpr float kSlabSlack = 1.0f / 65536.0f;

/// max / min that ignore a NaN in the first operand (device: fmaxf / fminf, which ignore NaNs in
/// either operand; host: SSE maxss / minss semantics).
BVHF_HD float max_ignoring_nan(float maybe_nan, float b) {
#if BVHF_DEVICE_PASS
    return fmaxf(maybe_nan, b);
#else
    return maybe_nan > b ? maybe_nan : b;
#endif
}
BVHF_HD float min_ignoring_nan(float maybe_nan, float b) {
#if BVHF_DEVICE_PASS
    return fminf(maybe_nan, b);
#else
    return maybe_nan < b ? maybe_nan : b;
#endif
}

/// The last step of every box test: the slabs' entry (tn) and exit (tf) distances on each axis
/// and the ray's interval overlap, with the slack above. On a hit, t_entry is the entry distance.
BVHF_HD bool slabs_overlap(float tn_x, float tf_x, float tn_y, float tf_y, float tn_z, float tf_z, float tmin,
                           float tmax, float& t_entry) {
    float t0 = max_ignoring_nan(tn_z, max_ignoring_nan(tn_y, max_ignoring_nan(tn_x, tmin)));
    float t1 = min_ignoring_nan(tf_z, min_ignoring_nan(tf_y, min_ignoring_nan(tf_x, tmax)));
    t0 = t0 - fabs_(t0) * kSlabSlack;
    t1 = t1 + fabs_(t1) * kSlabSlack;
    t_entry = t0;
    return t0 <= t1;
}

/// Whether a box the ray enters at t_entry (as slabs_overlap returned it) may still hold a hit no
/// farther than a lowered tmax: slabs_overlap's own test redone for the new tmax, whose far end
/// carries the same slack. Pruning a pushed subtree by anything stricter would drop triangles the
/// box test keeps: coplanar ones hit at one t but computed a few ulp apart, which brute force
/// orders by those ulp.
BVHF_HD bool entry_within(float t_entry, float tmax) { return t_entry <= tmax + fabs_(tmax) * kSlabSlack; }

/// Slab test of the box [lo, hi] against the ray on [tmin, tmax]. On a hit, t_entry is the
/// (conservative) entry distance. A ray lying in a slab's plane (0 * inf = NaN) counts as inside:
/// the NaN is ignored by the max / min. A ray that never enters a slab gets +inf or -inf there,
/// which the slack turns into NaN, and NaN compares false: a miss, as it should be.
BVHF_HD bool intersect_box(float lo_x, float hi_x, float lo_y, float hi_y, float lo_z, float hi_z,
                           const RayData& r, float tmax, float& t_entry) {
    const float tn_x = ((r.neg_x ? hi_x : lo_x) - r.origin.x) * r.inv_dir.x;
    const float tf_x = ((r.neg_x ? lo_x : hi_x) - r.origin.x) * r.inv_dir.x;
    const float tn_y = ((r.neg_y ? hi_y : lo_y) - r.origin.y) * r.inv_dir.y;
    const float tf_y = ((r.neg_y ? lo_y : hi_y) - r.origin.y) * r.inv_dir.y;
    const float tn_z = ((r.neg_z ? hi_z : lo_z) - r.origin.z) * r.inv_dir.z;
    const float tf_z = ((r.neg_z ? lo_z : hi_z) - r.origin.z) * r.inv_dir.z;
    return slabs_overlap(tn_x, tf_x, tn_y, tf_y, tn_z, tf_z, r.tmin, tmax, t_entry);
}

BVHF_HD bool intersect_box(const Aabb& b, const RayData& r, float tmax, float& t_entry) {
    return intersect_box(b.lo.x, b.hi.x, b.lo.y, b.hi.y, b.lo.z, b.hi.z, r, tmax, t_entry);
}

}  // namespace bvhforge::core
