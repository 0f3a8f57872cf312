// Moller-Trumbore ray/triangle test exactly as the course's intersect_ray_triangle (no backface
// culling, |det| <= 1e-8 rejected, u in [0, 1], v >= 0, u + v <= 1, t in [tmin, tmax]), with each
// operation rounded explicitly so host and device agree to the bit.
#pragma once

#include "core/math/vec.h"

namespace bvhforge::core {

struct TriangleHit {
    float t, u, v;
};

BVHF_HD bool intersect_moller_trumbore(Vec3 origin, Vec3 dir, Vec3 v0, Vec3 v1, Vec3 v2,
                                       float tmin, float tmax, TriangleHit& hit) {
    const Vec3 e1 = v1 - v0;
    const Vec3 e2 = v2 - v0;
    const Vec3 pvec = cross(dir, e2);
    const float det = dot(e1, pvec);
    if (fabs_(det) <= 1e-8f) return false;
    const float inv_det = fdiv(1.0f, det);
    const Vec3 s = origin - v0;
    const float u = fmul(dot(s, pvec), inv_det);
    if (u < 0.0f || u > 1.0f) return false;
    const Vec3 qvec = cross(s, e1);
    const float v = fmul(dot(dir, qvec), inv_det);
    if (v < 0.0f || fadd(u, v) > 1.0f) return false;
    const float t = fmul(dot(e2, qvec), inv_det);
    if (!(t >= tmin && t <= tmax)) return false;
    hit = TriangleHit{t, u, v};
    return true;
}

}  // namespace bvhforge::core
