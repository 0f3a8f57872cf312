// The frame's cameras, primary rays and AO rays, the same on every device.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "bvhforge/error.h"
#include "bvhforge/render.h"
#include "accel/backend.h"
#include "core/camera_ray.h"
#include "core/ingest.h"
#include "core/denoise.h"
#include "core/render_pixel.h"
#include "cpu/render_cpu.h"

namespace bvhforge {

void check_camera(const Camera& camera) {
    if (camera.width == 0 || camera.height == 0) throw Error("camera has an empty viewport");
    if (static_cast<uint64_t>(camera.width) * camera.height > 0xFFFFFFFFull) {
        throw Error("camera viewport of " + std::to_string(camera.width) + " x " + std::to_string(camera.height) +
                    " pixels exceeds 2^32 pixels");
    }
    if (!(std::isfinite(camera.fx) && camera.fx > 0 && std::isfinite(camera.fy) && camera.fy > 0)) {
        throw Error("camera: the focal lengths in pixels (" + std::to_string(camera.fx) + ", " + std::to_string(camera.fy) +
                    ") must be finite and positive");
    }
    if (!std::isfinite(camera.cx) || !std::isfinite(camera.cy)) throw Error("camera: the principal point is not finite");
    if (!core::point_in_range(camera.centre)) {
        char xyz[96];
        std::snprintf(xyz, sizeof xyz, "(%.9g, %.9g, %.9g)", camera.centre.x, camera.centre.y, camera.centre.z);
        throw Error(std::string("camera: the centre ") + xyz + detail::beyond_range_text());
    }
    // The rotation must be one (orthonormal rows, determinant +1): three equal rows would give an
    // empty frame, skewed rows a distorted one, a reflection a mirrored one.
    double r[3][3];
    for (int i = 0; i < 9; ++i) {
        if (!std::isfinite(camera.rot[i])) throw Error("camera: the rotation has a non-finite entry");
        r[i / 3][i % 3] = camera.rot[i];
    }
    constexpr double kTolerance = 1e-3;
    for (int i = 0; i < 3; ++i) {
        for (int j = i; j < 3; ++j) {
            const double d = r[i][0] * r[j][0] + r[i][1] * r[j][1] + r[i][2] * r[j][2];
            if (i == j && std::fabs(std::sqrt(d) - 1.0) > kTolerance) {
                throw Error("camera: rotation row " + std::to_string(i) + " has length " + std::to_string(std::sqrt(d)) +
                            ", not 1");
            }
            if (i != j && std::fabs(d) > kTolerance) {
                throw Error("camera: rotation rows " + std::to_string(i) + " and " + std::to_string(j) +
                            " are not orthogonal (dot product " + std::to_string(d) + ")");
            }
        }
    }
    const double det = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1]) - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0]) +
                       r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
    if (det < 0) throw Error("camera: the rotation is a reflection (determinant " + std::to_string(det) + ")");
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

std::vector<Ray> ao_rays(const Camera& camera, const Frame& frame, const Mesh& mesh, uint32_t samples,
                         std::vector<uint32_t>* pixel, uint32_t first_sample, float radius) {
    if (!(radius > 0.0f)) throw Error("ao_rays: the radius must be positive");
    const float tmax = radius < core::kFltMax ? radius : core::kFltMax;
    check_camera(camera);
    const size_t pixels = size_t(camera.width) * camera.height;
    if (frame.width != camera.width || frame.height != camera.height || frame.face_ids.size() != pixels ||
        frame.t.size() != pixels) {
        throw Error("ao_rays: the frame is not one of this camera's " + std::to_string(camera.width) + " x " +
                    std::to_string(camera.height) + " pixels");
    }
    std::vector<Ray> rays;
    if (pixel) pixel->clear();
    for (size_t p = 0; p < pixels; ++p) {
        const int32_t face = frame.face_ids[p];
        if (face < 0) continue;
        if (static_cast<size_t>(face) >= mesh.triangles.size()) {
            throw Error("ao_rays: pixel " + std::to_string(p) + " has face id " + std::to_string(face) + ", the mesh " +
                        std::to_string(mesh.triangles.size()) + " triangles");
        }
        const TriangleIndices& t = mesh.triangles[face];
        if (std::max({t.v0, t.v1, t.v2}) >= mesh.vertices.size()) {
            throw Error("ao_rays: triangle " + std::to_string(face) + " indexes a vertex past the mesh's " +
                        std::to_string(mesh.vertices.size()));
        }
        const uint32_t i = uint32_t(p % camera.width), j = uint32_t(p / camera.width);
        const core::AoFrame f = core::ao_frame(camera.centre, core::primary_ray_direction(camera, i, j), frame.t[p],
                                               mesh.vertices[t.v0], mesh.vertices[t.v1], mesh.vertices[t.v2]);
        const uint32_t seed = core::ao_seed(uint32_t(p), frame.t[p]);
        for (uint32_t k = 0; k < samples; ++k) {
            rays.push_back(Ray{f.origin, core::kAoTmin, core::ao_sample_direction(f, seed, first_sample + k), tmax});
            if (pixel) pixel->push_back(uint32_t(p));
        }
    }
    return rays;
}

void check_denoise_options(const DenoiseOptions& o) {
    if (o.levels < 1 || o.levels > 10) throw Error("denoise: levels must be 1..10, got " + std::to_string(o.levels));
    if (!(o.sigma_ao > 0.0f) || !std::isfinite(o.sigma_ao)) throw Error("denoise: sigma_ao must be finite and positive");
    if (!(o.sigma_plane > 0.0f) || !std::isfinite(o.sigma_plane)) throw Error("denoise: sigma_plane must be finite and positive");
    if (o.normal_power < 1 || o.normal_power > 1024 || (o.normal_power & (o.normal_power - 1)) != 0) {
        throw Error("denoise: normal_power must be a power of two in 1..1024, got " + std::to_string(o.normal_power));
    }
}

std::vector<float> denoise_ao(const Camera& camera, std::span<const int32_t> face_ids, std::span<const float> t,
                              std::span<const Vec3> normals, std::span<const float> ao, uint32_t samples,
                              const DenoiseOptions& options) {
    check_camera(camera);
    check_denoise_options(options);
    if (samples == 0) throw Error("denoise_ao: the AO must come from at least one sample per pixel");
    const size_t pixels = size_t(camera.width) * camera.height;
    const auto check = [&](size_t size, const char* name) {
        if (size != pixels) {
            throw Error(std::string("denoise_ao: ") + name + " has " + std::to_string(size) + " elements, the camera " +
                        std::to_string(pixels) + " pixels");
        }
    };
    check(face_ids.size(), "face_ids");
    check(t.size(), "t");
    check(normals.size(), "normals");
    check(ao.size(), "ao");
    std::vector<float> out(pixels);
    denoise_ao_cpu(camera, face_ids.data(), t.data(), normals.data(), ao.data(), samples, options, out.data());
    return out;
}

void AoAccumulation::add(const Frame& frame, uint32_t samples) {
    const size_t pixels = size_t(frame.width) * frame.height;
    if (frame.ao.size() != pixels || frame.face_ids.size() != pixels || pixels == 0) {
        throw Error("AoAccumulation: the frame has no AO of its " + std::to_string(frame.width) + " x " +
                    std::to_string(frame.height) + " pixels");
    }
    if (samples == 0 || samples > kMaxAoSamples) {
        throw Error("AoAccumulation: a frame adds 1.." + std::to_string(kMaxAoSamples) + " samples, not " + std::to_string(samples));
    }
    if (uint64_t(samples_) + samples > 0xFFFFFFFFull) throw Error("AoAccumulation: more than 2^32 - 1 samples per pixel");
    if (samples_ == 0) {
        width_ = frame.width;
        height_ = frame.height;
        face_ids_ = frame.face_ids;
        occluded_.assign(pixels, 0);
    } else if (frame.width != width_ || frame.height != height_ || frame.face_ids != face_ids_) {
        throw Error("AoAccumulation: the frame is not of the same camera and scene as the first (other size or hit pixels)");
    }
    // A frame's AO is ao_from_hits(h, n) = 1 - h / n rounded twice; (1 - ao) n is within n 2^-23
    // of h, so for n <= 2^16 rounding gives h back exactly.
    const float n = static_cast<float>(samples);
    for (size_t p = 0; p < pixels; ++p) {
        if (face_ids_[p] < 0) continue;
        occluded_[p] += static_cast<uint32_t>(std::lround(double(1.0f - frame.ao[p]) * n));
    }
    samples_ += samples;
}

std::vector<float> AoAccumulation::mean() const {
    std::vector<float> out(occluded_.size(), 1.0f);
    for (size_t p = 0; p < out.size(); ++p) {
        if (face_ids_[p] >= 0) out[p] = core::ao_from_hits(occluded_[p], samples_);
    }
    return out;
}

std::vector<float> AoAccumulation::variance() const {
    std::vector<float> out(occluded_.size(), 0.0f);
    if (samples_ < 2) return out;
    const double n = samples_;
    for (size_t p = 0; p < out.size(); ++p) {
        if (face_ids_[p] < 0) continue;
        const double m = 1.0 - occluded_[p] / n;
        out[p] = static_cast<float>(m * (1.0 - m) / (n - 1.0));
    }
    return out;
}

}  // namespace bvhforge
