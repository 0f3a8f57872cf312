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

BVHF_HD RayData make_ray_data(Vec3 origin, Vec3 dir, float tmin, float tmax) {
    RayData r;
    r.origin = origin;
    r.dir = dir;
    r.inv_dir = Vec3{fdiv(1.0f, dir.x), fdiv(1.0f, dir.y), fdiv(1.0f, dir.z)};
    r.tmin = tmin;
    r.tmax = tmax;
    // signbit, not "< 0": a direction of -0.0 has inverse -inf and must enter through hi.
    r.neg_x = (float_bits(r.inv_dir.x) >> 31) != 0;
    r.neg_y = (float_bits(r.inv_dir.y) >> 31) != 0;
    r.neg_z = (float_bits(r.inv_dir.z) >> 31) != 0;
    r.woop = watertight_setup(dir);
    return r;
}

BVHF_HD RayData make_ray_data(const Ray& ray) {
    return make_ray_data(ray.origin, ray.dir, ray.tmin, ray.tmax);
}

/// Relative slack of the box test. It makes the test conservative against the rounding of the
/// slab distances themselves (Ize, "Robust BVH Ray Traversal", JCGT 2(2) 2013, needs 2*gamma(3))
/// and against the few-ulp error of a triangle's own t, so that pruning by the best hit never
/// drops a triangle the brute-force oracle would report: BVH and brute force agree per pixel.
inline constexpr float kSlabSlack = 1.0f / 65536.0f;

/// Slab test of `box` against the ray on [tmin, tmax]. On a hit, t_entry is the (conservative)
/// entry distance, at least tmin. A ray lying in a slab's plane (0 * inf = NaN) counts as inside:
/// the NaN is always the first operand of fmax_nn / fmin_nn, which then ignore it.
BVHF_HD bool intersect_box(const Aabb& box, const RayData& r, float tmax, float& t_entry) {
    const float near_x = r.neg_x ? box.hi.x : box.lo.x, far_x = r.neg_x ? box.lo.x : box.hi.x;
    const float near_y = r.neg_y ? box.hi.y : box.lo.y, far_y = r.neg_y ? box.lo.y : box.hi.y;
    const float near_z = r.neg_z ? box.hi.z : box.lo.z, far_z = r.neg_z ? box.lo.z : box.hi.z;
    const float tn_x = (near_x - r.origin.x) * r.inv_dir.x;
    const float tn_y = (near_y - r.origin.y) * r.inv_dir.y;
    const float tn_z = (near_z - r.origin.z) * r.inv_dir.z;
    const float tf_x = (far_x - r.origin.x) * r.inv_dir.x;
    const float tf_y = (far_y - r.origin.y) * r.inv_dir.y;
    const float tf_z = (far_z - r.origin.z) * r.inv_dir.z;
    const float neg_inf = bits_float(0xff800000u), pos_inf = bits_float(0x7f800000u);
    float tn = fmax_nn(tn_z, fmax_nn(tn_y, fmax_nn(tn_x, neg_inf)));
    float tf = fmin_nn(tf_z, fmin_nn(tf_y, fmin_nn(tf_x, pos_inf)));
    // Widen toward -inf / +inf by a relative kSlabSlack (a product, so infinities stay finite-safe).
    tn = tn * (tn > 0.0f ? 1.0f - kSlabSlack : 1.0f + kSlabSlack);
    tf = tf * (tf > 0.0f ? 1.0f + kSlabSlack : 1.0f - kSlabSlack);
    const float t0 = fmax_nn(tn, r.tmin);
    const float t1 = fmin_nn(tf, tmax);
    t_entry = t0;
    return t0 <= t1;
}

}  // namespace bvhforge::core
