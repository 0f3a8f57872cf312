// Ambient occlusion exactly as docs/conventions.md specifies ("Ambient occlusion"): geometric normal
// facing the camera, origin pushed off the surface, a tangent frame, 8 uniform hemisphere
// samples from a per-pixel LCG. Every step is explicitly rounded (fp.h) and the trigonometry is
// our own polynomial, so the CPU and the GPU produce the same rays bit for bit.
#pragma once

#include <cstdint>

#include "core/layout.h"
#include "core/math/bits.h"
#include "core/math/vec.h"
#include "core/ray.h"

namespace bvhforge::core {

inline constexpr float kPrimaryTmin = 1e-6f;
inline constexpr float kAoTmin = 1e-4f;
inline constexpr float kFltMax = 3.402823466e+38f;

/// The course's LCG: s = s * 1664525 + 1013904223, sample = (s >> 8) / 2^24.
BVHF_HD float lcg_next(uint32_t& s) {
    s = s * 1664525u + 1013904223u;
    return fmul(static_cast<float>(s >> 8), 1.0f / 16777216.0f);
}

/// Per-pixel seed: 0x9E3779B9 ^ pixel_index ^ float_bits(t_best).
BVHF_HD uint32_t ao_seed(uint32_t pixel_index, float t_best) {
    return 0x9E3779B9u ^ pixel_index ^ float_bits(t_best);
}

/// AO samples come in passes of the course's 8 (issue 17): pass 0 is the course's LCG stream from
/// ao_seed, so a frame's first 8 samples are exactly its; pass k > 0 restarts the LCG from a
/// decorrelated seed, so accumulated frames are independent draws rather than one ever longer
/// LCG stream (whose consecutive pairs lie on a lattice).
inline constexpr uint32_t kAoPassSamples = 8;

/// The LCG seed of AO pass `pass` of a pixel whose course seed is `seed`.
BVHF_HD uint32_t ao_pass_seed(uint32_t seed, uint32_t pass) {
    return pass == 0 ? seed : lowbias32(seed ^ lowbias32(pass));
}

/// The LCG state that draws sample `s` of a pixel whose course seed is `seed`: its pass's seed
/// advanced past the draws of the samples before it in the pass.
BVHF_HD uint32_t ao_sample_rng(uint32_t seed, uint32_t s) {
    uint32_t rng = ao_pass_seed(seed, s / kAoPassSamples);
    for (uint32_t k = 0; k < 2 * (s % kAoPassSamples); ++k) lcg_next(rng);
    return rng;
}

/// Which AO samples a frame traces: samples first .. first + samples - 1 of every hit pixel (so
/// frames with consecutive ranges accumulate), each ray ending at `radius` (the course's rays are
/// unbounded: FLT_MAX).
struct AoParams {
    uint32_t samples = 8;
    uint32_t first = 0;
    float radius = kFltMax;
};

/// sincos_det's constants, and ao_direction's 2*pi: named, as the host's SIMD AO rays
/// (src/cpu/simd8_rays.cpp) repeat these operations lane by lane.
inline constexpr float kAoTwoPi = 6.28318530718f;
inline constexpr float kTwoOverPi = 0.636619772f;
inline constexpr float kHalfPiHi = 1.5703125f, kHalfPiMid = 4.837512969970703125e-4f, kHalfPiLo = 7.549789954891882e-8f;
inline constexpr float kSinC0 = -1.9515295891e-4f, kSinC1 = 8.3321608736e-3f, kSinC2 = -1.6666654611e-1f;
inline constexpr float kCosC0 = 2.443315711809948e-5f, kCosC1 = -1.388731625493765e-3f, kCosC2 = 4.166664568298827e-2f;

/// sin and cos of x for x in [0, 2*pi], within a couple of ulp: reduction by quarter turns with
/// a three-part pi/2 (Cody-Waite), then the single-precision minimax polynomials of Cephes'
/// sinf/cosf on [-pi/4, pi/4]. Written with fp.h operations, so identical on host and device.
BVHF_HD void sincos_det(float x, float& s, float& c) {
    const float q = static_cast<float>(static_cast<int>(fadd(fmul(x, kTwoOverPi), 0.5f)));
    float r = fsub(x, fmul(q, kHalfPiHi));
    r = fsub(r, fmul(q, kHalfPiMid));
    r = fsub(r, fmul(q, kHalfPiLo));
    const float r2 = fmul(r, r);
    const float sp = fadd(fmul(fadd(fmul(fadd(fmul(kSinC0, r2), kSinC1), r2), kSinC2), fmul(r2, r)), r);
    const float cp = fadd(fsub(1.0f, fmul(0.5f, r2)),
                          fmul(fmul(r2, r2), fadd(fmul(fadd(fmul(kCosC0, r2), kCosC1), r2), kCosC2)));
    // The quadrant by masks of the bits, not a switch: AO angles are random, and the switch was a
    // branch mispredicted on about half the samples (docs/performance.md, issue 15). Quadrants
    // 0..3 give (s, c) = (sp, cp), (cp, -sp), (-sp, -cp), (-cp, sp).
    const int quadrant = static_cast<int>(q) & 3;
    s = negate_if((quadrant & 2) != 0, select_bits((quadrant & 1) != 0, cp, sp));
    c = negate_if(((quadrant + 1) & 2) != 0, select_bits((quadrant & 1) != 0, sp, cp));
}

/// The frame AO rays leave from.
struct AoFrame {
    Vec3 origin;   ///< P + n * eps
    Vec3 n, t, b;  ///< normal facing the camera, tangent, bitangent
};

/// Builds the AO frame at the closest hit t of the ray (origin, dir) on triangle (a, b, c).
BVHF_HD AoFrame ao_frame(Vec3 origin, Vec3 dir, float t, Vec3 a, Vec3 b, Vec3 c) {
    const Vec3 e1 = b - a;
    const Vec3 e2 = c - a;
    Vec3 n = normalize(cross(e1, e2));
    if (dot(n, dir) > 0.0f) n = -n;
    const Vec3 p = origin + dir * t;
    // The course takes both edges from vertex a: eps = 1e-3 * max(1, |b - a|, |c - a|).
    const float eps = fmul(1e-3f, fmax_nn(1.0f, fmax_nn(length(e1), length(e2))));
    AoFrame f;
    f.origin = p + n * eps;
    f.n = n;
    const Vec3 up = fabs_(n.z) < 0.999f ? Vec3{0.0f, 0.0f, 1.0f} : Vec3{0.0f, 1.0f, 0.0f};
    f.t = normalize(cross(up, n));
    f.b = cross(n, f.t);
    return f;
}

/// Direction of one AO sample: uniform over the hemisphere (not cosine-weighted), z = u1,
/// phi = 2*pi*u2, r = sqrt(1 - z^2), d = T r cos(phi) + B r sin(phi) + n z.
BVHF_HD Vec3 ao_direction(const AoFrame& f, float u1, float u2) {
    const float z = u1;
    const float phi = fmul(kAoTwoPi, u2);
    const float r = fsqrt(fmax_nn(fsub(1.0f, fmul(z, z)), 0.0f));
    float s, c;
    sincos_det(phi, s, c);
    const float lx = fmul(r, c), ly = fmul(r, s);
    return Vec3{fadd(fadd(fmul(f.t.x, lx), fmul(f.b.x, ly)), fmul(f.n.x, z)),
                fadd(fadd(fmul(f.t.y, lx), fmul(f.b.y, ly)), fmul(f.n.y, z)),
                fadd(fadd(fmul(f.t.z, lx), fmul(f.b.z, ly)), fmul(f.n.z, z))};
}

/// The AO of a pixel whose `hits` of `samples` rays were occluded.
BVHF_HD float ao_from_hits(uint32_t hits, uint32_t samples) {
    return fsub(1.0f, fdiv(static_cast<float>(hits), static_cast<float>(samples)));
}

/// Direction of sample `s` alone, for passes that trace a pixel's AO rays apart: the LCG of its
/// pass (ao_pass_seed of `seed`, the pixel's ao_seed) advanced past the draws of the samples
/// before it in the pass.
BVHF_HD Vec3 ao_sample_direction(const AoFrame& f, uint32_t seed, uint32_t s) {
    uint32_t rng = ao_sample_rng(seed, s);
    const float u1 = lcg_next(rng);
    const float u2 = lcg_next(rng);
    return ao_direction(f, u1, u2);
}

/// AO rays made at a time before they are traced: on the host a pass's 8, which a backend may
/// make in the lanes of one vector (src/cpu/simd8_rays.cpp: scalar, making an AO ray is a
/// quarter of its cost in a frame; docs/performance.md, issue 15); on the device one.
#if BVHF_DEVICE_PASS
inline constexpr uint32_t kAoRaysAhead = 1;
#else
inline constexpr uint32_t kAoRaysAhead = kAoPassSamples;
#endif

/// The rays of n <= kAoRaysAhead AO samples whose uniforms are (u1[a], u2[a]), leaving frame f,
/// each on [kAoTmin, radius]. A backend may pass ambient_occlusion its own maker that gives the
/// same rays bit for bit.
struct MakeAoRays {
    BVHF_HD void operator()(const AoFrame& f, const float* u1, const float* u2, uint32_t n, float radius,
                            RayData* rays) const {
        for (uint32_t a = 0; a < n; ++a) rays[a] = make_ray_data(f.origin, ao_direction(f, u1[a], u2[a]), kAoTmin, radius);
    }
};

/// AO of one pixel given its primary hit and its AO frame `f`, with `AnyHit(const RayData&,
/// ignore_id) -> bool` the occlusion query of the backend: the visible fraction of samples
/// ao.first .. ao.first + ao.samples - 1, their rays made by `make_rays` (MakeAoRays).
template <class AnyHit, class MakeRays = MakeAoRays>
BVHF_HD float ambient_occlusion(uint32_t pixel_index, const AoFrame& f, const Hit& hit, const AoParams& ao,
                                AnyHit&& any_hit, const MakeRays& make_rays = MakeRays{}) {
    const uint32_t seed = ao_seed(pixel_index, hit.t);
    uint32_t rng = 0, hits = 0;
    float u1[kAoRaysAhead], u2[kAoRaysAhead];
    RayData rays[kAoRaysAhead];
    for (uint32_t k0 = 0; k0 < ao.samples; k0 += kAoRaysAhead) {
        const uint32_t n = ao.samples - k0 < kAoRaysAhead ? ao.samples - k0 : kAoRaysAhead;
        for (uint32_t a = 0; a < n; ++a) {
            const uint32_t k = k0 + a, s = ao.first + k;
            if (k == 0 || s % kAoPassSamples == 0) rng = ao_sample_rng(seed, s);
            u1[a] = lcg_next(rng);
            u2[a] = lcg_next(rng);
        }
        make_rays(f, u1, u2, n, ao.radius, rays);
        for (uint32_t a = 0; a < n; ++a) hits += any_hit(rays[a], hit.prim) ? 1u : 0u;
    }
    return ao_from_hits(hits, ao.samples);
}

}  // namespace bvhforge::core
