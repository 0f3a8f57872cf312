// The AO denoiser (issue 17): the spatial filter of SVGF (Schied et al. 2017, "Spatiotemporal
// Variance-Guided Filtering", section 4.4), an a-trous wavelet (Dammertz et al. 2010, "Edge-Avoiding
// A-Trous Wavelet Transform") of five levels whose 5x5 B3-spline taps, 2^level pixels apart, are
// weighted by how alike the two pixels' surfaces are (face id, geometric normal, distance from the
// centre pixel's plane) and their AO (in units of the centre's standard deviation), the variance
// filtered along. One pixel's level is one call here, so the CPU's loop and the GPU's kernel give
// the same image bit for bit: every operation is explicitly rounded (fp.h) and exp is our own.
#pragma once

#include <cstdint>

#include "bvhforge/camera.h"
#include "bvhforge/render.h"
#include "core/ao.h"
#include "core/camera_ray.h"
#include "core/math/vec.h"

namespace bvhforge::core {

/// What the filter knows of a pixel's surface (32 bytes, aligned so a GPU thread reads a tap's
/// guide in two 16-byte loads).
struct alignas(16) DenoiseGuide {
    Vec3 position;    ///< the primary hit point
    Vec3 normal;      ///< the AO frame's normal
    int32_t face;     ///< -1 for the background (never filtered, never a tap)
    float footprint;  ///< the world size of one pixel at the hit: t / fx
};
static_assert(sizeof(DenoiseGuide) == 32);

/// A pixel's AO estimate and the variance of that estimate.
struct alignas(8) AoMoments {
    float ao;
    float variance;
};

/// e^x for x <= 0 within a few ulp, 0 below -80 (and for NaN): Cody-Waite reduction by ln 2 and
/// Cephes' expf polynomial, in fp.h operations, so identical on host and device.
BVHF_HD float exp_nonpositive(float x) {
    if (!(x > -80.0f)) return 0.0f;
    if (x >= 0.0f) return 1.0f;
    // Separate multiplies and adds, not ffma: the host's std::fma is a library call, slow where
    // the compiler may not assume an FMA unit.
    const int n = -static_cast<int>(fadd(fmul(-x, 1.44269504089f), 0.5f));  // round(x / ln 2), in [-116, 0]
    const float fn = static_cast<float>(n);
    const float r = fsub(fsub(x, fmul(fn, 0.693359375f)), fmul(fn, -2.12194440e-4f));
    float p = 1.9875691500e-4f;
    p = fadd(fmul(p, r), 1.3981999507e-3f);
    p = fadd(fmul(p, r), 8.3334519073e-3f);
    p = fadd(fmul(p, r), 4.1665795894e-2f);
    p = fadd(fmul(p, r), 1.6666665459e-1f);
    p = fadd(fmul(p, r), 5.0000001201e-1f);
    const float e = fadd(fadd(fmul(fmul(p, r), r), r), 1.0f);
    return fmul(e, bits_float(static_cast<unsigned>(n + 127) << 23));
}

/// The guide of pixel (i, j) from its frame's face id, t and normal.
BVHF_HD DenoiseGuide denoise_guide(const Camera& cam, uint32_t i, uint32_t j, int32_t face, float t, Vec3 normal) {
    DenoiseGuide g{Vec3{0.0f, 0.0f, 0.0f}, normal, face, 0.0f};
    if (face < 0) return g;
    g.position = cam.centre + primary_ray_direction(cam, i, j) * t;
    g.footprint = fdiv(t, cam.fx);
    return g;
}

/// The variance of a pixel's AO estimate from `samples` binary samples: m (1 - m) / n with the
/// visible fraction m taken as (visible + 1) / (n + 2) (Laplace's rule), so that a pixel whose
/// samples all agree still has a variance and its neighbours' taps are not shut out.
BVHF_HD AoMoments initial_moments(float ao, uint32_t samples) {
    const float n = static_cast<float>(samples);
    const float m = fdiv(fadd(fmul(ao, n), 1.0f), fadd(n, 2.0f));
    return AoMoments{ao, fdiv(fmul(m, fsub(1.0f, m)), n)};
}

/// One a-trous level at pixel (i, j) of a width x height frame: the taps (i + dx * step, j + dy *
/// step) for dx, dy in -2..2, over `in`, giving the pixel's filtered AO and variance.
BVHF_HD AoMoments denoise_pixel(const DenoiseGuide* guides, const AoMoments* in, uint32_t width, uint32_t height, uint32_t i,
                                uint32_t j, uint32_t step, const DenoiseOptions& params) {
    const size_t p = size_t(j) * width + i;
    const DenoiseGuide gp = guides[p];
    const AoMoments mp = in[p];
    if (gp.face < 0) return mp;
    // SVGF's luminance weight divides by the standard deviation of a 3x3 Gaussian of the variance,
    // more robust than the pixel's own (section 4.4).
    constexpr float kGauss3[3] = {0.25f, 0.5f, 0.25f};
    float var_sum = 0.0f, var_weight = 0.0f;
    for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
            const int64_t qi = int64_t(i) + dx, qj = int64_t(j) + dy;
            if (qi < 0 || qj < 0 || qi >= int64_t(width) || qj >= int64_t(height)) continue;
            const size_t q = size_t(qj) * width + size_t(qi);
            if (guides[q].face < 0) continue;
            const float k = fmul(kGauss3[dx + 1], kGauss3[dy + 1]);
            var_sum = fadd(var_sum, fmul(k, in[q].variance));
            var_weight = fadd(var_weight, k);
        }
    }
    // The centre's plane n . x = plane_offset, and reciprocals once per pixel: the taps multiply.
    const float plane_offset = dot(gp.normal, gp.position);
    const float inv_ao_scale = fdiv(1.0f, fadd(fmul(params.sigma_ao, fsqrt(fdiv(var_sum, var_weight))), 1e-6f));
    const float inv_plane_scale = fdiv(1.0f, fmul(fmul(params.sigma_plane, gp.footprint), static_cast<float>(step)));
    constexpr float kB3[5] = {1.0f / 16, 1.0f / 4, 3.0f / 8, 1.0f / 4, 1.0f / 16};
    // 1 / sqrt(dx^2 + dy^2) of the offsets 1, sqrt 2, 2, sqrt 5 and sqrt 8 (the centre's unused).
    constexpr float kInvDistance[5][5] = {{0.35355339f, 0.4472136f, 0.5f, 0.4472136f, 0.35355339f},
                                          {0.4472136f, 0.70710678f, 1.0f, 0.70710678f, 0.4472136f},
                                          {0.5f, 1.0f, 0.0f, 1.0f, 0.5f},
                                          {0.4472136f, 0.70710678f, 1.0f, 0.70710678f, 0.4472136f},
                                          {0.35355339f, 0.4472136f, 0.5f, 0.4472136f, 0.35355339f}};
    float sum_w = 0.0f, sum_ao = 0.0f, sum_var = 0.0f;
    for (int dy = -2; dy <= 2; ++dy) {
        for (int dx = -2; dx <= 2; ++dx) {
            const int64_t qi = int64_t(i) + int64_t(dx) * step, qj = int64_t(j) + int64_t(dy) * step;
            if (qi < 0 || qj < 0 || qi >= int64_t(width) || qj >= int64_t(height)) continue;
            const size_t q = size_t(qj) * width + size_t(qi);
            const DenoiseGuide gq = guides[q];
            if (gq.face < 0) continue;
            const AoMoments mq = in[q];
            float w = fmul(kB3[dx + 2], kB3[dy + 2]);
            if (q != p) {
                // The plane and AO factors as one exp of the sum of their exponents.
                float exponent = fmul(fabs_(fsub(mq.ao, mp.ao)), inv_ao_scale);
                if (gq.face != gp.face) {  // the same triangle is the same plane: factors of 1
                    float wn = fmax_nn(dot(gp.normal, gq.normal), 0.0f);
                    for (uint32_t power = 1; power < params.normal_power; power *= 2) wn = fmul(wn, wn);  // a power of two
                    if (wn == 0.0f) continue;  // a weight of 0 adds nothing
                    w = fmul(w, wn);
                    const float plane = fabs_(fsub(dot(gp.normal, gq.position), plane_offset));
                    exponent = fadd(exponent, fmul(fmul(plane, inv_plane_scale), kInvDistance[dy + 2][dx + 2]));
                }
                // AO of a few samples takes few values: equal neighbours on one face are common.
                if (exponent != 0.0f) w = fmul(w, exp_nonpositive(-exponent));
            }
            sum_w = fadd(sum_w, w);
            sum_ao = fadd(sum_ao, fmul(w, mq.ao));
            sum_var = fadd(sum_var, fmul(fmul(w, w), mq.variance));
        }
    }
    // The centre's own weight (9 / 64) keeps sum_w positive.
    return AoMoments{fdiv(sum_ao, sum_w), fdiv(sum_var, fmul(sum_w, sum_w))};
}

}  // namespace bvhforge::core
