// Rays made in the lanes of SIMD vectors (cpu/simd8.h Simd8MakeAoRays, Simd8MakeRays), with
// Google Highway, compiled once per instruction set as src/cpu/simd8_traverse.cpp is. Scalar,
// making a ray (core::make_ray_data's watertight axes and divisions; for an AO ray also
// core::ao_direction's trigonometry, ~250 instructions) is a quarter of an AO ray's cost in a CPU
// frame and a sixth of a primary ray's in a batch (docs/performance.md, issue 15); here one vector
// instruction makes each step for 8 rays.
//
// Every operation is core's, lane by lane and in the same order: Mul, Add, Sub, Div and Sqrt round
// as the scalar fmul, fadd, fsub, fdiv and fsqrt do (no FMA: -ffp-contract=off and no MulAdd), the
// float to int conversion truncates as static_cast<int> does, the selections are core's masks.
// So the rays are core's bit for bit (tests Simd8AoRays.AreCoresBitForBit and
// Simd8Rays.AreMakeRayDatasBitForBit).
#include "cpu/simd8.h"

#include <cstdint>

#include "core/ao.h"
#include "core/ray.h"

#if BVHF_HAVE_HWY
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "cpu/simd8_rays.cpp"
#include "hwy/foreach_target.h"  // IWYU pragma: keep
#include "hwy/highway.h"

HWY_BEFORE_NAMESPACE();
namespace bvhforge::cpu {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

using D = hn::CappedTag<float, 8>;
using DI = hn::RebindToSigned<D>;
using V = hn::Vec<D>;
using VI = hn::Vec<DI>;
using DU = hn::RebindToUnsigned<D>;
using VU = hn::Vec<DU>;
constexpr size_t kN = hn::MaxLanes(D());

/// core::sincos_det, lane by lane.
HWY_INLINE void sincos_det(V x, V& s, V& c) {
    const D d;
    const DI di;
    const VI qi = hn::ConvertTo(di, hn::Add(hn::Mul(x, hn::Set(d, core::kTwoOverPi)), hn::Set(d, 0.5f)));
    const V q = hn::ConvertTo(d, qi);
    V r = hn::Sub(x, hn::Mul(q, hn::Set(d, core::kHalfPiHi)));
    r = hn::Sub(r, hn::Mul(q, hn::Set(d, core::kHalfPiMid)));
    r = hn::Sub(r, hn::Mul(q, hn::Set(d, core::kHalfPiLo)));
    const V r2 = hn::Mul(r, r);
    const V sp = hn::Add(hn::Mul(hn::Add(hn::Mul(hn::Add(hn::Mul(hn::Set(d, core::kSinC0), r2), hn::Set(d, core::kSinC1)), r2),
                                         hn::Set(d, core::kSinC2)),
                                 hn::Mul(r2, r)),
                         r);
    const V cp = hn::Add(hn::Sub(hn::Set(d, 1.0f), hn::Mul(hn::Set(d, 0.5f), r2)),
                         hn::Mul(hn::Mul(r2, r2), hn::Add(hn::Mul(hn::Add(hn::Mul(hn::Set(d, core::kCosC0), r2),
                                                                          hn::Set(d, core::kCosC1)),
                                                                  r2),
                                                          hn::Set(d, core::kCosC2))));
    // Quadrants 0..3: (s, c) = (sp, cp), (cp, -sp), (-sp, -cp), (-cp, sp); the sign flips are bit
    // 1 of the quadrant (and of quadrant + 1) moved to the sign bit, as core's negate_if.
    const DU du;
    const VU quadrant = hn::And(hn::BitCast(du, qi), hn::Set(du, 3u));
    const auto odd = hn::RebindMask(d, hn::Eq(hn::And(quadrant, hn::Set(du, 1u)), hn::Set(du, 1u)));
    const VU sign_s = hn::ShiftLeft<30>(hn::And(quadrant, hn::Set(du, 2u)));
    const VU sign_c = hn::ShiftLeft<30>(hn::And(hn::Add(quadrant, hn::Set(du, 1u)), hn::Set(du, 2u)));
    s = hn::Xor(hn::IfThenElse(odd, cp, sp), hn::BitCast(d, sign_s));
    c = hn::Xor(hn::IfThenElse(odd, sp, cp), hn::BitCast(d, sign_c));
}

/// The per-lane results of core::watertight_setup (and the inverse direction it makes) for up to
/// 8 directions.
struct SetupLanes {
    alignas(64) float dir[3][8], inv[3][8], sx[8], sy[8], sz[8];
    alignas(64) int32_t kx[8], ky[8], kz[8];
};

/// core::watertight_axes and core::watertight_setup's divisions for the directions of lanes
/// c .. c + kN - 1.
HWY_INLINE void watertight_setup_lanes(V dx, V dy, V dz, size_t c, SetupLanes& s) {
    const D d;
    const DI di;
    const V zero = hn::Zero(d), one = hn::Set(d, 1.0f);
    // core::watertight_axes
    const V ax = hn::Abs(dx), ay = hn::Abs(dy), az = hn::Abs(dz);
    const auto x_largest = hn::And(hn::Gt(ax, ay), hn::Gt(ax, az));
    const auto y_largest = hn::AndNot(x_largest, hn::Gt(ay, az));
    const V d_kz = hn::IfThenElse(x_largest, dx, hn::IfThenElse(y_largest, dy, dz));
    const V d1 = hn::IfThenElse(x_largest, dy, hn::IfThenElse(y_largest, dz, dx));
    const V d2 = hn::IfThenElse(x_largest, dz, hn::IfThenElse(y_largest, dx, dy));
    const auto flip = hn::Lt(d_kz, zero);
    const auto xi = hn::RebindMask(di, x_largest), yi = hn::RebindMask(di, y_largest), fi = hn::RebindMask(di, flip);
    const VI k1 = hn::IfThenElse(xi, hn::Set(di, 1), hn::IfThenElse(yi, hn::Set(di, 2), hn::Set(di, 0)));
    const VI k2 = hn::IfThenElse(xi, hn::Set(di, 2), hn::IfThenElse(yi, hn::Set(di, 0), hn::Set(di, 1)));
    hn::Store(hn::IfThenElse(xi, hn::Set(di, 0), hn::IfThenElse(yi, hn::Set(di, 1), hn::Set(di, 2))), di, s.kz + c);
    hn::Store(hn::IfThenElse(fi, k2, k1), di, s.kx + c);
    hn::Store(hn::IfThenElse(fi, k1, k2), di, s.ky + c);
    // core::watertight_setup's divisions: the inverse direction, the shear
    const V ix = hn::Div(one, dx), iy = hn::Div(one, dy), iz = hn::Div(one, dz);
    hn::Store(hn::Div(hn::IfThenElse(flip, d2, d1), d_kz), d, s.sx + c);
    hn::Store(hn::Div(hn::IfThenElse(flip, d1, d2), d_kz), d, s.sy + c);
    hn::Store(hn::IfThenElse(x_largest, ix, hn::IfThenElse(y_largest, iy, iz)), d, s.sz + c);
    hn::Store(dx, d, s.dir[0] + c);
    hn::Store(dy, d, s.dir[1] + c);
    hn::Store(dz, d, s.dir[2] + c);
    hn::Store(ix, d, s.inv[0] + c);
    hn::Store(iy, d, s.inv[1] + c);
    hn::Store(iz, d, s.inv[2] + c);
}

/// Lane a's ray, core::make_ray_data's.
HWY_INLINE core::RayData ray_of_lane(const SetupLanes& s, uint32_t a, Vec3 origin, float tmin, float tmax) {
    return core::ray_data_from(origin, Vec3{s.dir[0][a], s.dir[1][a], s.dir[2][a]},
                               Vec3{s.inv[0][a], s.inv[1][a], s.inv[2][a]},
                               core::WatertightRay{s.kx[a], s.ky[a], s.kz[a], s.sx[a], s.sy[a], s.sz[a]}, tmin, tmax);
}

void make_ao_rays(const core::AoFrame& f, const float* u1_in, const float* u2_in, uint32_t n, float radius,
                  core::RayData* rays) {
    const D d;
    // The uniforms padded to whole vectors with zeros (a valid sample, made and dropped).
    alignas(64) float u1[8] = {}, u2[8] = {};
    for (uint32_t a = 0; a < n; ++a) {
        u1[a] = u1_in[a];
        u2[a] = u2_in[a];
    }
    SetupLanes lanes;
    const V zero = hn::Zero(d), one = hn::Set(d, 1.0f);
    for (size_t c = 0; c < n; c += kN) {
        // core::ao_direction
        const V z = hn::Load(d, u1 + c);
        const V phi = hn::Mul(hn::Set(d, core::kAoTwoPi), hn::Load(d, u2 + c));
        const V w = hn::Sub(one, hn::Mul(z, z));
        const V r = hn::Sqrt(hn::IfThenElse(hn::Gt(w, zero), w, zero));  // fmax_nn(w, 0)
        V s, co;
        sincos_det(phi, s, co);
        const V lx = hn::Mul(r, co), ly = hn::Mul(r, s);
        const V dx = hn::Add(hn::Add(hn::Mul(hn::Set(d, f.t.x), lx), hn::Mul(hn::Set(d, f.b.x), ly)), hn::Mul(hn::Set(d, f.n.x), z));
        const V dy = hn::Add(hn::Add(hn::Mul(hn::Set(d, f.t.y), lx), hn::Mul(hn::Set(d, f.b.y), ly)), hn::Mul(hn::Set(d, f.n.y), z));
        const V dz = hn::Add(hn::Add(hn::Mul(hn::Set(d, f.t.z), lx), hn::Mul(hn::Set(d, f.b.z), ly)), hn::Mul(hn::Set(d, f.n.z), z));
        watertight_setup_lanes(dx, dy, dz, c, lanes);
    }
    for (uint32_t a = 0; a < n; ++a) rays[a] = ray_of_lane(lanes, a, f.origin, core::kAoTmin, radius);
}

void make_rays(const Ray* in, uint32_t n, core::RayData* rays) {
    const D d;
    // The directions by axis, padded with (1, 1, 1) (a valid direction, made and dropped).
    alignas(64) float dir[3][8];
    for (uint32_t a = 0; a < 8; ++a) {
        const Vec3 v = a < n ? in[a].dir : Vec3{1.0f, 1.0f, 1.0f};
        dir[0][a] = v.x;
        dir[1][a] = v.y;
        dir[2][a] = v.z;
    }
    SetupLanes lanes;
    for (size_t c = 0; c < n; c += kN)
        watertight_setup_lanes(hn::Load(d, dir[0] + c), hn::Load(d, dir[1] + c), hn::Load(d, dir[2] + c), c, lanes);
    for (uint32_t a = 0; a < n; ++a) rays[a] = ray_of_lane(lanes, a, in[a].origin, in[a].tmin, in[a].tmax);
}

}  // namespace HWY_NAMESPACE
}  // namespace bvhforge::cpu
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace bvhforge::cpu {

HWY_EXPORT(make_ao_rays);
HWY_EXPORT(make_rays);

void Simd8MakeAoRays::operator()(const core::AoFrame& f, const float* u1, const float* u2, uint32_t n, float radius,
                                 core::RayData* rays) const {
    HWY_DYNAMIC_DISPATCH(make_ao_rays)(f, u1, u2, n, radius, rays);
}

void Simd8MakeRays::operator()(const Ray* in, uint32_t n, core::RayData* rays) const {
    HWY_DYNAMIC_DISPATCH(make_rays)(in, n, rays);
}

}  // namespace bvhforge::cpu
#endif  // HWY_ONCE

#else  // no Highway: core's scalar rays

namespace bvhforge::cpu {

void Simd8MakeAoRays::operator()(const core::AoFrame& f, const float* u1, const float* u2, uint32_t n, float radius,
                                 core::RayData* rays) const {
    core::MakeAoRays{}(f, u1, u2, n, radius, rays);
}

void Simd8MakeRays::operator()(const Ray* in, uint32_t n, core::RayData* rays) const {
    core::MakeRays{}(in, n, rays);
}

}  // namespace bvhforge::cpu

#endif  // BVHF_HAVE_HWY
