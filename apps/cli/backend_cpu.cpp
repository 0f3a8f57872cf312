// The CPU backend of the CLI.
#include "bvhforge/error.h"
#include "bvhforge/wide.h"
#include "cli/backend.h"
#include "report/hardware.h"
#include "util/timer.h"

namespace bvhforge::cli {
namespace {

class CpuBackend final : public Backend {
public:
    std::string kind() const override { return "cpu"; }
    std::string device_name() const override { return cpu_description(); }
    void set_mesh(const Mesh& mesh) override {
        mesh_ = &mesh;
        bvh_ = Bvh{};
    }
    std::vector<Phase> build(const BuildOptions& options) override {
        if (!mesh_) throw Error("no mesh set");
        bvh_ = build_bvh_cpu(*mesh_, options);
        return bvh_.phases;
    }
    const Bvh& tree() override { return bvh_; }
    Frame render(const Camera& camera, const RenderOptions& options) override {
        return render_cpu(bvh_, camera, options);
    }
    double time_frame(const Camera& camera, const RenderOptions& options) override {
        Stopwatch watch;
        const Frame f = render_cpu(bvh_, camera, options);
        return watch.elapsed_ms();
    }
    double time_primary(const Camera& camera, const RenderOptions& options) override {
        Stopwatch watch;
        const Frame f = render_primary_cpu(bvh_, camera, options);
        return watch.elapsed_ms();
    }
    double time_brute_force_frame(const Camera& camera, const RenderOptions& options) override {
        Stopwatch watch;
        const Frame f = render_brute_force_cpu(*mesh_, camera, options);
        return watch.elapsed_ms();
    }
    std::vector<Phase> convert_to_wide(uint32_t width) override { return bvhforge::convert_to_wide(bvh_, width).phases; }
    std::vector<Phase> collapse_leaves(uint32_t max_leaf_size) override {
        bvh_ = bvhforge::collapse_leaves(bvh_, max_leaf_size);
        return bvh_.phases;
    }
    OverlapResult self_overlaps(const OverlapOptions& options) override { return self_overlaps_cpu(bvh_, options); }

private:
    const Mesh* mesh_ = nullptr;
    Bvh bvh_;
};

}  // namespace

std::unique_ptr<Backend> make_cpu_backend() { return std::make_unique<CpuBackend>(); }

std::unique_ptr<Backend> make_backend(const std::string& device) {
    if (device == "cpu") return make_cpu_backend();
    if (device == "cuda" || device == "auto") {
        std::string why;
        if (auto cuda = make_cuda_backend(why)) return cuda;
        if (device == "cuda") throw Error("--device cuda: " + why);
        return make_cpu_backend();
    }
    throw Error("unknown device '" + device + "' (expected cpu, cuda or auto)");
}

}  // namespace bvhforge::cli
