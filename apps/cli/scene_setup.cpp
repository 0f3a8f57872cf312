#include "cli/scene_setup.h"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "bvhforge/error.h"
#include "bvhforge/tools/camera_io.h"
#include "bvhforge/tools/mesh_io.h"
#include "cli/progress.h"
#include "util/timer.h"

namespace bvhforge::cli {
namespace {

std::vector<float> parse_floats(const std::string& text, const char* what) {
    std::vector<float> out;
    for (const std::string& item : split_list(text)) {
        char* end = nullptr;
        const float v = std::strtof(item.c_str(), &end);
        if (item.empty() || *end != '\0' || !std::isfinite(v)) {
            throw UsageError(std::string(what) + ": '" + item + "' is not a number");
        }
        out.push_back(v);
    }
    return out;
}

/// Scales a camera's intrinsics to a new viewport (same field of view).
Camera resize(Camera cam, uint32_t width, uint32_t height) {
    if (width == 0 && height == 0) return cam;
    if (width == 0) width = static_cast<uint32_t>(std::lround(double(cam.width) * height / cam.height));
    if (height == 0) height = static_cast<uint32_t>(std::lround(double(cam.height) * width / cam.width));
    const float sx = float(width) / float(cam.width), sy = float(height) / float(cam.height);
    cam.fx *= sx;
    cam.cx *= sx;
    cam.fy *= sy;
    cam.cy *= sy;
    cam.width = width;
    cam.height = height;
    return cam;
}

}  // namespace

std::string shared_dir_from(Args& args) {
    if (auto dir = args.option("--shared")) return *dir;
    if (const char* env = std::getenv("BVHF_SHARED_DIR"); env && *env) return env;
    return (std::filesystem::path(BVHF_SOURCE_DIR) / ".." / "shared").lexically_normal().string();
}

uint64_t parse_byte_size(const std::string& text, const std::string& option) {
    const UsageError bad(option + " must be a size such as 4G, 512M or 1000000 (bytes), got '" + text + "'");
    // digits [. digits] then a unit: "", B, K/M/G/T with an optional B or iB (binary either way)
    size_t i = 0;
    while (i < text.size() && std::isdigit(static_cast<unsigned char>(text[i]))) ++i;
    const size_t whole_digits = i;
    if (i < text.size() && text[i] == '.') {
        ++i;
        while (i < text.size() && std::isdigit(static_cast<unsigned char>(text[i]))) ++i;
    }
    const std::string number = text.substr(0, i), unit = text.substr(i);
    if (whole_digits == 0 || number.back() == '.') throw bad;
    static constexpr const char* kUnits = "KMGT";
    int shift = 0;
    if (!unit.empty() && unit != "B") {
        const char* at = std::strchr(kUnits, std::toupper(static_cast<unsigned char>(unit[0])));
        const std::string tail = unit.substr(1);
        if (!at || *at == '\0' || (!tail.empty() && tail != "B" && tail != "iB")) throw bad;
        shift = 10 * static_cast<int>(at - kUnits + 1);
    }
    if (shift == 0 && number.size() != whole_digits) throw bad;  // a count of bytes is whole
    const double bytes = std::round(std::ldexp(std::strtod(number.c_str(), nullptr), shift));
    if (bytes < 1 || bytes >= 0x1p63) throw bad;
    return static_cast<uint64_t>(bytes);
}

LoadOptions load_options_from(Args& args) {
    LoadOptions options;
    if (auto size = args.option("--max-decompressed")) options.max_decompressed_bytes = parse_byte_size(*size, "--max-decompressed");
    return options;
}

LoadedScene load_scene_arg(const std::string& spec, const std::string& shared_dir, const LoadOptions& load) {
    LoadedScene out;
    out.name = spec;
    Progress progress("loading " + spec);
    Stopwatch watch;
    const WorkloadScene* ws = find_workload_scene(spec);
    if (ws && !std::filesystem::exists(spec)) {
        out.scene = load_workload_scene(*ws, shared_dir, load);
        if (!ws->camera.empty()) out.workload_camera = (std::filesystem::path(shared_dir) / ws->camera).string();
    } else {
        out.scene = load_scene(spec, load);
        out.name = is_procedural_spec(spec) ? spec : std::filesystem::path(spec).filename().string();
    }
    out.load_ms = watch.elapsed_ms();
    return out;
}

CameraOptions camera_options_from(Args& args) {
    CameraOptions o;
    o.camera_file = args.option_or("--camera", "");
    o.look_at = args.option_or("--look-at", "");
    if (auto fov = args.option("--fov")) o.fov = parse_floats(*fov, "--fov").at(0);
    o.up = args.option_or("--up", "y");
    if (o.up != "x" && o.up != "y" && o.up != "z") throw UsageError("--up must be x, y or z");
    o.width = static_cast<uint32_t>(args.uint_option("--width", 1, 1u << 15).value_or(0));
    o.height = static_cast<uint32_t>(args.uint_option("--height", 1, 1u << 15).value_or(0));
    return o;
}

Camera choose_camera(const CameraOptions& o, const LoadedScene& scene, std::string& source) {
    const uint32_t w = o.width ? o.width : (o.height ? o.height * 16 / 9 : 1920);
    const uint32_t h = o.height ? o.height : (o.width ? std::max(1u, o.width * 9 / 16) : 1080);
    if (!o.camera_file.empty()) {
        source = o.camera_file;
        return resize(load_meshlab_camera(o.camera_file), o.width, o.height);
    }
    if (!o.look_at.empty()) {
        const std::vector<float> v = parse_floats(o.look_at, "--look-at");
        if (v.size() != 6 && v.size() != 9) throw UsageError("--look-at needs 6 or 9 numbers: ex,ey,ez,tx,ty,tz[,ux,uy,uz]");
        LookAt look;
        look.eye = {v[0], v[1], v[2]};
        look.target = {v[3], v[4], v[5]};
        if (v.size() == 9) look.up = {v[6], v[7], v[8]};
        look.vfov_deg = o.fov;
        source = "look-at";
        return camera_from_look_at(look, w, h);
    }
    if (!scene.workload_camera.empty()) {
        source = scene.workload_camera;
        return resize(load_meshlab_camera(scene.workload_camera), o.width, o.height);
    }
    if (scene.scene.suggested_view) {
        source = "the scene's suggested view";
        return camera_from_look_at(*scene.scene.suggested_view, w, h);
    }
    const MeshStats stats = mesh_stats(scene.scene.mesh);
    Vec3 up{0, 1, 0}, from{0.55f, 0.45f, 1.0f};
    if (o.up == "z") {
        up = {0, 0, 1};
        from = {0.55f, -1.0f, 0.6f};
    } else if (o.up == "x") {
        up = {1, 0, 0};
        from = {0.45f, 0.55f, 1.0f};
    }
    source = "automatic framing (up " + o.up + ")";
    return camera_framing(stats.bounds, w, h, up, from, o.fov);
}

}  // namespace bvhforge::cli
