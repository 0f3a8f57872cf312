// The CUDA backend of the CLI (through the public bvhforge/cuda.h; the library's stub answers
// when this build has no CUDA). The GPU builds LBVH and H-PLOC trees; the SAH reference is built
// on the CPU and uploaded, so its trees can be traced on the GPU too (its build time is then a CPU
// time, and its phases say so).
#include <optional>

#include "bvhforge/cuda.h"
#include "bvhforge/error.h"
#include "cli/backend.h"

namespace bvhforge::cli {
namespace {

class CudaBackend final : public Backend {
public:
    std::string kind() const override { return "cuda"; }
    std::string device_name() const override { return cuda::device_description(); }
    void set_mesh(const Mesh& mesh) override {
        scene_.reset();
        mesh_ = &mesh;
        scene_ = std::make_unique<cuda::DeviceScene>(mesh);
        tree_.reset();
    }
    std::vector<Phase> build(const BuildOptions& options) override {
        if (!scene_) throw Error("no mesh set");
        tree_.reset();
        if (options.builder != Builder::sah) return scene_->build(options);
        Bvh bvh = build_bvh_cpu(*mesh_, options);
        std::vector<Phase> phases = bvh.phases;
        for (Phase& p : phases) p.name += "(cpu)";
        scene_->upload_bvh(bvh);
        tree_ = std::move(bvh);
        return phases;
    }
    const Bvh& tree() override {
        if (!tree_) tree_ = scene_->download_bvh();
        return *tree_;
    }
    Frame render(const Camera& camera, const RenderOptions& options) override { return scene_->render(camera, options); }
    double time_frame(const Camera& camera, const RenderOptions& options) override {
        return scene_->time_frame(camera, options);
    }
    double time_primary(const Camera& camera, const RenderOptions& options) override {
        return scene_->time_primary(camera, options);
    }
    double time_brute_force_frame(const Camera& camera, const RenderOptions& options) override {
        return scene_->time_brute_force_frame(camera, options);
    }
    std::vector<Phase> convert_to_wide(uint32_t width) override { return scene_->convert_to_wide(width); }
    std::vector<Phase> collapse_leaves(uint32_t max_leaf_size) override {
        tree_.reset();
        return scene_->collapse_leaves(max_leaf_size);
    }
    OverlapResult self_overlaps(const OverlapOptions& options) override { return scene_->self_overlaps(options); }

private:
    const Mesh* mesh_ = nullptr;
    std::unique_ptr<cuda::DeviceScene> scene_;
    std::optional<Bvh> tree_;
};

}  // namespace

std::unique_ptr<Backend> make_cuda_backend(std::string& why) {
    if (!cuda::available(&why)) return nullptr;
    return std::make_unique<CudaBackend>();
}

}  // namespace bvhforge::cli
