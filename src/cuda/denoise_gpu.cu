// The GPU's AO denoiser: core/denoise.h's guides, then one kernel per a-trous level over 16 x 8
// pixel blocks (a block's taps of one row fall in few cache lines), ping-ponging between two
// AO-and-variance images. The same per-pixel code as the CPU's loop, so the same image.
#include "core/denoise.h"
#include "cuda/cuda_backend.h"
#include "cuda/launch.h"
#include "cuda/parallel_for.h"

namespace bvhforge::cuda {
namespace {

__global__ void denoise_level_kernel(const core::DenoiseGuide* guides, const core::AoMoments* in, core::AoMoments* out,
                                     uint32_t width, uint32_t height, uint32_t step, DenoiseOptions params) {
    const uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
    const uint32_t j = blockIdx.y * blockDim.y + threadIdx.y;
    if (i >= width || j >= height) return;
    out[size_t(j) * width + i] = core::denoise_pixel(guides, in, width, height, i, j, step, params);
}

}  // namespace

void CudaBackend::denoise_ao(const Camera& camera, const int32_t* d_face_ids, const float* d_t, const Vec3* d_normals,
                             const float* d_ao, uint32_t samples, const DenoiseOptions& options, float* d_out) {
    const uint32_t w = camera.width, h = camera.height;
    const size_t pixels = size_t(w) * h;
    core::DenoiseGuide* guides = denoise_guides.ensure(pixels);
    core::AoMoments* a = denoise_moments[0].ensure(pixels);
    core::AoMoments* b = denoise_moments[1].ensure(pixels);
    parallel_for("denoise_guides", pixels, stream_, [=] __device__(uint64_t p) {
        const uint32_t i = uint32_t(p % w), j = uint32_t(p / w);
        guides[p] = core::denoise_guide(camera, i, j, d_face_ids[p], d_t[p], d_normals[p]);
        a[p] = core::initial_moments(d_ao[p], samples);
    });
    const dim3 block(16, 8);
    const dim3 grid(blocks_for(w, block.x), blocks_for(h, block.y));
    for (uint32_t level = 0; level < options.levels; ++level) {
        launch("denoise_level", grid, block, stream_, denoise_level_kernel, static_cast<const core::DenoiseGuide*>(guides),
               static_cast<const core::AoMoments*>(a), b, w, h, 1u << level, options);
        std::swap(a, b);
    }
    const core::AoMoments* result = a;
    parallel_for("denoise_out", pixels, stream_, [=] __device__(uint64_t p) { d_out[p] = result[p].ao; });
}

}  // namespace bvhforge::cuda
