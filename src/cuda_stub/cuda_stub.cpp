// Builds without nvcc: the CUDA entry points exist and say the backend is absent.
#include "bvhforge/cuda.h"
#include "bvhforge/error.h"

namespace bvhforge::cuda {

namespace {
[[noreturn]] void absent() {
    throw Error("this build of bvhforge has no CUDA backend (nvcc was not found when it was configured)");
}
}  // namespace

bool available(std::string* why) {
    if (why) *why = "this build of bvhforge has no CUDA backend (nvcc was not found when it was configured)";
    return false;
}
std::string device_description() { absent(); }

struct DeviceScene::Impl {};
DeviceScene::DeviceScene(const Mesh&) { absent(); }
DeviceScene::~DeviceScene() = default;
uint32_t DeviceScene::num_triangles() const { absent(); }
std::vector<Phase> DeviceScene::build(const BuildOptions&) { absent(); }
Bvh DeviceScene::download_bvh() const { absent(); }
void DeviceScene::upload_bvh(const Bvh&) { absent(); }
Frame DeviceScene::render(const Camera&, const RenderOptions&) { absent(); }
Frame DeviceScene::render_primary(const Camera&, const RenderOptions&) { absent(); }
Frame DeviceScene::render_brute_force(const Camera&, const RenderOptions&) { absent(); }
double DeviceScene::time_frame(const Camera&, const RenderOptions&) { absent(); }
double DeviceScene::time_primary(const Camera&, const RenderOptions&) { absent(); }
double DeviceScene::time_brute_force_frame(const Camera&, const RenderOptions&) { absent(); }
void DeviceScene::closest_hit(const Ray*, size_t, Hit*, TriangleTest) { absent(); }
void DeviceScene::any_hit(const Ray*, size_t, uint8_t*, TriangleTest, const uint32_t*) { absent(); }
void DeviceScene::closest_hit_device(const Ray*, size_t, Hit*, TriangleTest) { absent(); }
void DeviceScene::any_hit_device(const Ray*, size_t, uint8_t*, TriangleTest, const uint32_t*) { absent(); }
void DeviceScene::closest_hit_brute_force(const Ray*, size_t, Hit*, TriangleTest) { absent(); }
std::vector<Phase> DeviceScene::convert_to_wide(uint32_t) { absent(); }
WideBvh DeviceScene::download_wide() const { absent(); }
std::vector<Phase> DeviceScene::collapse_leaves(uint32_t) { absent(); }
OverlapResult DeviceScene::self_overlaps(const OverlapOptions&) { absent(); }
OverlapResult DeviceScene::query_overlaps(const std::vector<Aabb>&, const OverlapOptions&) { absent(); }
size_t DeviceScene::device_bytes() const { absent(); }

}  // namespace bvhforge::cuda
