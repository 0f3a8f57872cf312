#include "support/test_support.h"

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include <unistd.h>

namespace bvhf_test {

std::string shared_dir() {
    if (const char* env = std::getenv("BVHF_SHARED_DIR"); env && *env) return env;
    return BVHF_SHARED_DEFAULT;
}

std::string shared_file(const std::string& relative) {
    std::filesystem::path path = std::filesystem::path(shared_dir()) / relative;
    return std::filesystem::exists(path) ? path.string() : std::string();
}

std::string scratch_dir(const std::string& tag) {
    static std::atomic<int> counter{0};
    std::filesystem::path path = std::filesystem::temp_directory_path() /
                                 ("bvhforge-test-" + tag + "-" + std::to_string(::getpid()) + "-" +
                                  std::to_string(counter++));
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
    return path.string();
}

std::string test_data(const std::string& relative) {
    return (std::filesystem::path(BVHF_TEST_DATA_DIR) / relative).string();
}

void write_file(const std::string& path, const std::string& bytes) {
    std::ofstream out(path, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out) throw std::runtime_error("cannot write " + path);
}

size_t count_frame_differences(const bvhforge::Frame& a, const bvhforge::Frame& b, bool ao) {
    // Frames of different sizes differ everywhere.
    if (a.face_ids.size() != b.face_ids.size() || a.t.size() != a.face_ids.size() || b.t.size() != b.face_ids.size() ||
        (ao && (a.ao.size() != a.face_ids.size() || b.ao.size() != b.face_ids.size()))) {
        return std::max(a.face_ids.size(), b.face_ids.size()) + 1;
    }
    size_t d = 0;
    for (size_t p = 0; p < a.face_ids.size(); ++p) {
        d += a.face_ids[p] != b.face_ids[p] || std::memcmp(&a.t[p], &b.t[p], sizeof(float)) != 0 ||
             (ao && std::memcmp(&a.ao[p], &b.ao[p], sizeof(float)) != 0);
    }
    return d;
}

std::vector<bvhforge::Device> devices_under_test() {
    std::vector<bvhforge::Device> d{bvhforge::Device::cpu()};
    if (bvhforge::cuda_available()) d.push_back(bvhforge::Device::cuda(0));
    return d;
}

std::string device_name(const testing::TestParamInfo<bvhforge::Device>& info) {
    return info.param.is_cpu() ? "cpu" : "cuda";
}

FullFrame render_every_output(bvhforge::Accel& accel, const bvhforge::Camera& camera, const bvhforge::RenderOptions& o) {
    using namespace bvhforge;
    FullFrame f;
    f.frame = make_frame(camera, true);
    const size_t pixels = f.frame.face_ids.size();
    f.normals.resize(pixels);
    FrameOutputs out;
    out.face_ids = host_view(f.frame.face_ids.data(), pixels);
    out.t = host_view(f.frame.t.data(), pixels);
    out.ao = host_view(f.frame.ao.data(), pixels);
    out.normals = host_view(&f.normals[0].x, pixels, 3);
    if (o.denoise.enabled) {
        f.frame.ao_noisy.resize(pixels);
        out.ao_noisy = host_view(f.frame.ao_noisy.data(), pixels);
    }
    accel.render(camera, o, out);
    return f;
}

}  // namespace bvhf_test
