// Look-at cameras and automatic framing, in the course's camera convention.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>

#include "bvhforge/camera.h"
#include "bvhforge/error.h"
#include "accel/backend.h"
#include "core/ingest.h"
#include "core/math/vec.h"

namespace bvhforge {
namespace {

double vlen(Vec3 v) { return std::sqrt(double(v.x) * v.x + double(v.y) * v.y + double(v.z) * v.z); }

}  // namespace

Camera camera_from_look_at(const LookAt& look, uint32_t width, uint32_t height) {
    if (width == 0 || height == 0) throw Error("camera viewport must be at least 1 x 1");
    if (!(look.vfov_deg > 0.0f && look.vfov_deg < 179.0f)) throw Error("vertical field of view must be in (0, 179) degrees");
    for (const auto& [name, p] : {std::pair{"eye", look.eye}, std::pair{"target", look.target}}) {
        if (!core::point_in_range(p)) {
            char xyz[96];
            std::snprintf(xyz, sizeof xyz, " (%.9g, %.9g, %.9g)", p.x, p.y, p.z);
            throw Error(std::string("look-at camera: the ") + name + xyz + detail::beyond_range_text());
        }
    }
    if (!std::isfinite(look.up.x) || !std::isfinite(look.up.y) || !std::isfinite(look.up.z)) {
        throw Error("look-at camera: the up vector is not finite");
    }
    // normalize() scales before squaring, so distant targets (1e20) are no "coincidence".
    const Vec3 f = core::normalize(look.target - look.eye);
    if (vlen(f) == 0) throw Error("look-at camera: eye and target coincide");
    const Vec3 r = core::normalize(core::cross(f, core::normalize(look.up)));
    if (!(vlen(r) > 0.5)) throw Error("look-at camera: view direction is parallel to up");
    const Vec3 u = core::cross(r, f);
    Camera cam;
    cam.width = width;
    cam.height = height;
    cam.fy = static_cast<float>(0.5 * height / std::tan(0.5 * look.vfov_deg * M_PI / 180.0));
    cam.fx = cam.fy;
    cam.cx = 0.5f * static_cast<float>(width);
    cam.cy = 0.5f * static_cast<float>(height);
    cam.centre = look.eye;
    const Vec3 rows[3] = {r, u, -f};
    for (int k = 0; k < 3; ++k) {
        cam.rot[3 * k + 0] = rows[k].x;
        cam.rot[3 * k + 1] = rows[k].y;
        cam.rot[3 * k + 2] = rows[k].z;
    }
    return cam;
}

Camera camera_framing(const Aabb& bounds, uint32_t width, uint32_t height, Vec3 up, Vec3 from, float vfov_deg) {
    const Vec3 centre{0.5f * (bounds.lo.x + bounds.hi.x), 0.5f * (bounds.lo.y + bounds.hi.y),
                      0.5f * (bounds.lo.z + bounds.hi.z)};
    if (!core::point_in_range(bounds.lo) || !core::point_in_range(bounds.hi)) {
        throw Error("camera_framing: the scene's bounds reach beyond the supported coordinate range of +-2^40 (1.1e12)");
    }
    double radius = 0.5 * vlen(bounds.hi - bounds.lo);
    if (!(radius > 0)) radius = 1.0;
    const double vfov = vfov_deg * M_PI / 180.0;
    const double hfov = 2.0 * std::atan(std::tan(0.5 * vfov) * double(width) / double(height));
    const double half = 0.5 * std::min(vfov, hfov);
    const double dist = radius / std::sin(half) * 1.02;
    const Vec3 dir = core::normalize(from);
    if (vlen(dir) == 0) throw Error("camera_framing: zero view direction");
    LookAt look;
    look.target = centre;
    look.eye = Vec3{float(centre.x + dir.x * dist), float(centre.y + dir.y * dist), float(centre.z + dir.z * dist)};
    look.up = up;
    look.vfov_deg = vfov_deg;
    return camera_from_look_at(look, width, height);
}

}  // namespace bvhforge
