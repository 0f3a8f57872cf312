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

/// watertight_setup's axes and the numerators and denominator of its shear: nx = dir[kx],
/// ny = dir[ky], dz = dir[kz] (so that sx = nx / dz, sy = ny / dz, sz = 1 / dz).
struct WatertightAxes {
    int kx, ky, kz;
    float nx, ny, dz;
};

BVHF_HD WatertightAxes watertight_axes(Vec3 dir) {
    // Masks and arithmetic, not branches: the axes of incoherent rays (AO) are random, and the
    // branches were mispredicted on about half of them (docs/performance.md, issue 15).
    const float ax = fabs_(dir.x), ay = fabs_(dir.y), az = fabs_(dir.z);
    const bool x_largest = (ax > ay) & (ax > az);
    const bool y_largest = !x_largest & (ay > az);
    const int kz = 2 - 2 * static_cast<int>(x_largest) - static_cast<int>(y_largest);
    const float dz = select_bits(x_largest, dir.x, select_bits(y_largest, dir.y, dir.z));
    // The other two axes in cyclic order (kz + 1, kz + 2), swapped when dir[kz] < 0.
    const float d1 = select_bits(x_largest, dir.y, select_bits(y_largest, dir.z, dir.x));
    const float d2 = select_bits(x_largest, dir.z, select_bits(y_largest, dir.x, dir.y));
    // k1 = (kz + 1) % 3 and k2 = (kz + 2) % 3 read from 2-bit tables by a shift: GCC made
    // branches on kz of "kz + 1 - 3 * (kz == 2)" (mispredicted on AO rays, docs/performance.md).
    const int k1 = (0x09 >> (2 * kz)) & 3;  // 1, 2, 0
    const int k2 = (0x12 >> (2 * kz)) & 3;  // 2, 0, 1
    const bool flip = dz < 0.0f;
    const int swap = (k1 ^ k2) & -static_cast<int>(flip);
    return WatertightAxes{k1 ^ swap, k2 ^ swap, kz, select_bits(flip, d2, d1), select_bits(flip, d1, d2), dz};
}

/// The shear, and the ray's inverse direction 1 / dir with it (the box test's): their five
/// divisions in two steps (fdiv4), sz = 1 / dir[kz] being the inverse direction's own component.
BVHF_HD WatertightRay watertight_setup(Vec3 dir, Vec3& inv_dir) {
    const WatertightAxes a = watertight_axes(dir);
    float sx;
    fdiv4(1.0f, 1.0f, 1.0f, a.nx, dir.x, dir.y, dir.z, a.dz, inv_dir.x, inv_dir.y, inv_dir.z, sx);
    const float sz = select_bits(a.kz == 0, inv_dir.x, select_bits(a.kz == 1, inv_dir.y, inv_dir.z));
    return WatertightRay{a.kx, a.ky, a.kz, sx, fdiv(a.ny, a.dz), sz};
}

BVHF_HD WatertightRay watertight_setup(Vec3 dir) {
    Vec3 inv_dir;
    return watertight_setup(dir, inv_dir);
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
