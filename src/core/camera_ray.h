// Primary rays exactly as docs/conventions.md defines them ("Primary ray").
#pragma once

#include <cstdint>

#include "bvhforge/camera.h"
#include "core/math/vec.h"

namespace bvhforge::core {

/// Unnormalised camera-space direction through pixel centre (i + 0.5, j + 0.5), rotated to world
/// space by Rot^T, then normalised: d[r] = sum_c Rot[c][r] * dir_cam[c].
BVHF_HD Vec3 primary_ray_direction(const Camera& cam, uint32_t i, uint32_t j) {
    const float u = fadd(static_cast<float>(i), 0.5f);
    const float v = fadd(static_cast<float>(j), 0.5f);
    const float x = fdiv(fsub(u, cam.cx), cam.fx);
    const float y = -fdiv(fsub(v, cam.cy), cam.fy);
    const float z = -1.0f;
    const float* R = cam.rot;
    const Vec3 d{fadd(fadd(fmul(R[0], x), fmul(R[3], y)), fmul(R[6], z)),
                 fadd(fadd(fmul(R[1], x), fmul(R[4], y)), fmul(R[7], z)),
                 fadd(fadd(fmul(R[2], x), fmul(R[5], y)), fmul(R[8], z))};
    return normalize(d);
}

}  // namespace bvhforge::core
