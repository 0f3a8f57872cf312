// bvhforge: pinhole cameras in the course's convention (files: bvhforge/tools/camera_io.h).
#pragma once

#include <cstdint>
#include <string>

#include "bvhforge/types.h"

namespace bvhforge {

/// A pinhole camera exactly as docs/conventions.md defines it: intrinsics in pixels and the
/// world-to-camera rotation Rot (row-major, rot[3*r + c] = Rot[r][c]); the camera looks along -Z
/// of its own frame, with +Y up in the image.
struct Camera {
    uint32_t width = 0, height = 0;
    float fx = 0, fy = 0;  ///< focal length in pixels
    float cx = 0, cy = 0;  ///< principal point in pixels
    Vec3 centre{};         ///< camera centre in world space (= -TranslationVector)
    float rot[9]{};        ///< world-to-camera rotation, row by row
};

/// A look-at description; vfov_deg is the vertical field of view.
struct LookAt {
    Vec3 eye{}, target{}, up{0, 1, 0};
    float vfov_deg = 45.0f;
};

/// Builds a camera of width x height pixels from a look-at description. Throws Error when the
/// view direction is zero or parallel to up.
Camera camera_from_look_at(const LookAt& look, uint32_t width, uint32_t height);

/// A camera that frames `bounds` whole: looks at its centre from the direction `from` (relative,
/// need not be normalised), far enough that the bounding sphere fits the smaller field of view.
Camera camera_framing(const Aabb& bounds, uint32_t width, uint32_t height, Vec3 up = {0, 1, 0},
                      Vec3 from = {0.55f, 0.45f, 1.0f}, float vfov_deg = 45.0f);

}  // namespace bvhforge
