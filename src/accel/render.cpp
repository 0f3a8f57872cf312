// The frame's cameras and primary rays, the same on every device.
#include <string>

#include "bvhforge/error.h"
#include "bvhforge/render.h"
#include "core/camera_ray.h"
#include "core/render_pixel.h"

namespace bvhforge {

void check_camera(const Camera& camera) {
    if (camera.width == 0 || camera.height == 0) throw Error("camera has an empty viewport");
    if (static_cast<uint64_t>(camera.width) * camera.height > 0xFFFFFFFFull) {
        throw Error("camera viewport of " + std::to_string(camera.width) + " x " + std::to_string(camera.height) +
                    " pixels exceeds 2^32 pixels");
    }
}

Frame make_frame(const Camera& camera, bool with_ao) {
    check_camera(camera);
    Frame f;
    f.width = camera.width;
    f.height = camera.height;
    const size_t pixels = size_t(camera.width) * camera.height;
    f.face_ids.resize(pixels);
    f.t.resize(pixels);
    if (with_ao) f.ao.resize(pixels);
    return f;
}

std::vector<Ray> primary_rays(const Camera& camera) {
    check_camera(camera);
    std::vector<Ray> rays(size_t(camera.width) * camera.height);
    const int64_t rows = camera.height;
#pragma omp parallel for schedule(static)
    for (int64_t j = 0; j < rows; ++j) {
        for (uint32_t i = 0; i < camera.width; ++i) {
            rays[size_t(j) * camera.width + i] =
                Ray{camera.centre, core::kPrimaryTmin, core::primary_ray_direction(camera, i, uint32_t(j)), core::kFltMax};
        }
    }
    return rays;
}

}  // namespace bvhforge
