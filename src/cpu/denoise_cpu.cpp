// The CPU's AO denoiser: core/denoise.h's levels, one OpenMP loop over the rows per level.
#include <vector>

#include "core/denoise.h"
#include "cpu/parallel.h"
#include "cpu/render_cpu.h"

namespace bvhforge {

void denoise_ao_cpu(const Camera& camera, const int32_t* face_ids, const float* t, const Vec3* normals, const float* ao,
                    uint32_t samples, const DenoiseOptions& options, float* out) {
    const uint32_t w = camera.width, h = camera.height;
    const size_t pixels = size_t(w) * h;
    std::vector<core::DenoiseGuide> guides(pixels);
    std::vector<core::AoMoments> a(pixels), b(pixels);
    cpu::parallel_for_dynamic(int64_t(h), 8, [&](int64_t j) {
        for (uint32_t i = 0; i < w; ++i) {
            const size_t p = size_t(j) * w + i;
            guides[p] = core::denoise_guide(camera, i, uint32_t(j), face_ids[p], t[p], normals[p]);
            a[p] = core::initial_moments(ao[p], samples);
        }
    });
    for (uint32_t level = 0; level < options.levels; ++level) {
        cpu::parallel_for_dynamic(int64_t(h), 8, [&](int64_t j) {
            for (uint32_t i = 0; i < w; ++i) {
                b[size_t(j) * w + i] = core::denoise_pixel(guides.data(), a.data(), w, h, i, uint32_t(j), 1u << level, options);
            }
        });
        a.swap(b);
    }
    cpu::parallel_for(int64_t(pixels), [&](int64_t p) { out[p] = a[p].ao; });
}

}  // namespace bvhforge
