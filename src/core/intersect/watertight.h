// Watertight ray/triangle intersection: Woop, Benthin, Wald, "Watertight Ray/Triangle
// Intersection", JCGT 2(1), 2013, section 3 and Figure 4 (the no-culling variant). A ray never
// passes between two triangles that share an edge or a vertex.
#pragma once

#include "core/intersect/moller_trumbore.h"
#include "core/math/vec.h"

namespace bvhforge::core {

/// Per-ray setup (paper section 3.1): kz is the axis of largest |dir|, kx and ky the other two,
/// swapped when dir[kz] < 0 to keep the winding; the shear maps dir onto +z.
struct WatertightRay {
    int kx, ky, kz;
    float sx, sy, sz;
};

BVHF_HD WatertightRay watertight_setup(Vec3 dir) {
    const float ax = fabs_(dir.x), ay = fabs_(dir.y), az = fabs_(dir.z);
    int kz = 2;
    if (ax > ay && ax > az) {
        kz = 0;
    } else if (ay > az) {
        kz = 1;
    }
    int kx = kz == 2 ? 0 : kz + 1;
    int ky = kx == 2 ? 0 : kx + 1;
    const float dz = get(dir, kz);
    if (dz < 0.0f) {
        const int tmp = kx;
        kx = ky;
        ky = tmp;
    }
    return WatertightRay{kx, ky, kz, fdiv(get(dir, kx), dz), fdiv(get(dir, ky), dz), fdiv(1.0f, dz)};
}

BVHF_HD bool intersect_watertight(Vec3 origin, const WatertightRay& r, Vec3 v0, Vec3 v1, Vec3 v2,
                                  float tmin, float tmax, TriangleHit& hit) {
    // Vertices relative to the origin, sheared into ray space (section 3.2).
    const Vec3 a = v0 - origin, b = v1 - origin, c = v2 - origin;
    const float a_kz = get(a, r.kz), b_kz = get(b, r.kz), c_kz = get(c, r.kz);
    const float ax = fsub(get(a, r.kx), fmul(r.sx, a_kz));
    const float ay = fsub(get(a, r.ky), fmul(r.sy, a_kz));
    const float bx = fsub(get(b, r.kx), fmul(r.sx, b_kz));
    const float by = fsub(get(b, r.ky), fmul(r.sy, b_kz));
    const float cx = fsub(get(c, r.kx), fmul(r.sx, c_kz));
    const float cy = fsub(get(c, r.ky), fmul(r.sy, c_kz));
    // Scaled barycentrics as 2-D edge functions (section 3.3).
    float u = fsub(fmul(cx, by), fmul(cy, bx));
    float v = fsub(fmul(ax, cy), fmul(ay, cx));
    float w = fsub(fmul(bx, ay), fmul(by, ax));
    // An edge function of exactly zero may be a rounding artefact: recompute it in double
    // (section 3.3, "fallback to double precision"), which is exact for these products.
    if (u == 0.0f || v == 0.0f || w == 0.0f) {
        u = static_cast<float>(dsub(dmul(cx, by), dmul(cy, bx)));
        v = static_cast<float>(dsub(dmul(ax, cy), dmul(ay, cx)));
        w = static_cast<float>(dsub(dmul(bx, ay), dmul(by, ax)));
    }
    // Mixed signs: the ray passes outside (no backface culling).
    if ((u < 0.0f || v < 0.0f || w < 0.0f) && (u > 0.0f || v > 0.0f || w > 0.0f)) return false;
    const float det = fadd(fadd(u, v), w);
    if (det == 0.0f) return false;
    // Scaled hit distance (section 3.4).
    const float az = fmul(r.sz, a_kz), bz = fmul(r.sz, b_kz), cz = fmul(r.sz, c_kz);
    const float t_scaled = fadd(fadd(fmul(u, az), fmul(v, bz)), fmul(w, cz));
    // Hits behind the origin (t_scaled and det of opposite signs) need no division.
    if ((t_scaled < 0.0f && det > 0.0f) || (t_scaled > 0.0f && det < 0.0f)) {
        if (tmin >= 0.0f) return false;
    }
    const float inv_det = fdiv(1.0f, det);
    const float t = fmul(t_scaled, inv_det);
    if (!(t >= tmin && t <= tmax)) return false;
    // Barycentrics of v1 and v2 (u weights v0 in the paper's notation).
    hit = TriangleHit{t, fmul(v, inv_det), fmul(w, inv_det)};
    return true;
}

}  // namespace bvhforge::core
