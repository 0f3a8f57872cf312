// Scene names: "procedural[:key=value,...]" or a mesh file.
#include <cmath>
#include <cstdlib>
#include <random>
#include <string>

#include "bvhforge/error.h"
#include "bvhforge/tools/scene.h"

namespace bvhforge {
namespace {

/// "300000", "2.5M", "10m", "300K", "1G" -> count; `what` names the spec kind in messages.
uint64_t parse_count(const std::string& text, const std::string& key, const char* what = "procedural") {
    char* end = nullptr;
    const double value = std::strtod(text.c_str(), &end);
    double scale = 1;
    std::string suffix(end ? end : "");
    if (suffix == "k" || suffix == "K") scale = 1e3;
    else if (suffix == "m" || suffix == "M") scale = 1e6;
    else if (suffix == "g" || suffix == "G") scale = 1e9;
    else if (!suffix.empty()) throw Error(std::string(what) + ": " + key + "='" + text + "' is not a number");
    if (end == text.c_str() || !std::isfinite(value) || value < 0) {
        throw Error(std::string(what) + ": " + key + "='" + text + "' is not a non-negative number");
    }
    const double count = std::round(value * scale);
    if (count > 4e9) throw Error(std::string(what) + ": " + key + "='" + text + "' is too large");
    return static_cast<uint64_t>(count);
}

/// Calls f(key, value) for each "key=value" of a comma-separated list.
template <class F>
void for_each_option(const std::string& rest, const char* what, F&& f) {
    size_t start = 0;
    while (start <= rest.size()) {
        const size_t comma = rest.find(',', start);
        const std::string item = rest.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
        const size_t eq = item.find('=');
        if (eq == std::string::npos) throw Error(std::string(what) + ": expected key=value, got '" + item + "'");
        f(item.substr(0, eq), item.substr(eq + 1));
        if (comma == std::string::npos) break;
        start = comma + 1;
    }
}

uint32_t parse_seed(const std::string& value, const char* what) {
    const uint64_t seed = parse_count(value, "seed", what);
    if (seed > 0xFFFFFFFFull) throw Error(std::string(what) + ": seed must fit 32 bits");
    return static_cast<uint32_t>(seed);
}

}  // namespace

bool is_procedural_spec(const std::string& spec) {
    return spec == "procedural" || spec.rfind("procedural:", 0) == 0;
}

ProceduralOptions parse_procedural_spec(const std::string& spec) {
    if (!is_procedural_spec(spec)) throw Error("'" + spec + "' is not a procedural scene spec");
    ProceduralOptions options;
    if (spec == "procedural") return options;
    for_each_option(spec.substr(std::string("procedural:").size()), "procedural", [&](const std::string& key,
                                                                                  const std::string& value) {
        if (key == "triangles") {
            options.triangles = parse_count(value, key);
            if (options.triangles < 1000) throw Error("procedural: triangles must be at least 1000");
            if (options.triangles > kMaxTriangles) throw Error("procedural: triangles exceeds the limit of " + std::to_string(kMaxTriangles));
        } else if (key == "seed") {
            options.seed = parse_seed(value, "procedural");
        } else {
            throw Error("procedural: unknown key '" + key + "' (expected triangles or seed)");
        }
    });
    return options;
}

bool is_random_boxes_spec(const std::string& spec) { return spec.rfind("boxes:", 0) == 0; }

RandomBoxesOptions parse_random_boxes_spec(const std::string& spec) {
    if (!is_random_boxes_spec(spec)) throw Error("'" + spec + "' is not a random boxes spec (boxes:N[,overlaps=K][,seed=S])");
    RandomBoxesOptions options;
    const std::string rest = spec.substr(std::string("boxes:").size());
    const size_t comma = rest.find(',');
    options.count = parse_count(rest.substr(0, comma), "count", "boxes");
    if (options.count < 1 || options.count > kMaxTriangles) {
        throw Error("boxes: the count must be between 1 and " + std::to_string(kMaxTriangles));
    }
    if (comma == std::string::npos) return options;
    for_each_option(rest.substr(comma + 1), "boxes", [&](const std::string& key, const std::string& value) {
        if (key == "overlaps") {
            char* end = nullptr;
            options.overlaps_per_box = std::strtod(value.c_str(), &end);
            if (end == value.c_str() || *end || !std::isfinite(options.overlaps_per_box) || options.overlaps_per_box <= 0) {
                throw Error("boxes: overlaps='" + value + "' is not a positive number");
            }
        } else if (key == "seed") {
            options.seed = parse_seed(value, "boxes");
        } else {
            throw Error("boxes: unknown key '" + key + "' (expected overlaps or seed)");
        }
    });
    return options;
}

std::vector<Aabb> make_random_boxes(const RandomBoxesOptions& options) {
    // Neighbours of a box: N * E[(a + b)^3] * mean^3 with a, b uniform in [0.5, 1.5]: 9 N mean^3.
    const double mean = std::cbrt(options.overlaps_per_box / (9.0 * static_cast<double>(options.count)));
    std::vector<Aabb> boxes(options.count);
    std::mt19937_64 rng(options.seed);
    std::uniform_real_distribution<float> unit(0.0f, 1.0f), scale(0.5f, 1.5f);
    for (Aabb& b : boxes) {
        const Vec3 c{unit(rng), unit(rng), unit(rng)};
        const float h = static_cast<float>(0.5 * mean) * scale(rng);
        b = Aabb{{c.x - h, c.y - h, c.z - h}, {c.x + h, c.y + h, c.z + h}};
    }
    return boxes;
}

Scene load_scene(const std::string& spec, const LoadOptions& load) {
    Scene scene;
    if (is_procedural_spec(spec)) {
        scene = make_procedural_scene(parse_procedural_spec(spec));
        scene.mesh.name = spec;
    } else {
        scene.mesh = load_mesh(spec, load);
    }
    validate_mesh(scene.mesh);
    return scene;
}

}  // namespace bvhforge
