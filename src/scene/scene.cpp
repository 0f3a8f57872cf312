// Scene names: "procedural[:key=value,...]" or a mesh file.
#include <cmath>
#include <cstdlib>
#include <string>

#include "bvhforge/error.h"
#include "bvhforge/scene.h"

namespace bvhforge {
namespace {

/// "300000", "2.5M", "10m", "300K", "1G" -> count.
uint64_t parse_count(const std::string& text, const std::string& key) {
    char* end = nullptr;
    const double value = std::strtod(text.c_str(), &end);
    double scale = 1;
    std::string suffix(end ? end : "");
    if (suffix == "k" || suffix == "K") scale = 1e3;
    else if (suffix == "m" || suffix == "M") scale = 1e6;
    else if (suffix == "g" || suffix == "G") scale = 1e9;
    else if (!suffix.empty()) throw Error("procedural: " + key + "='" + text + "' is not a number");
    if (end == text.c_str() || !std::isfinite(value) || value < 0) {
        throw Error("procedural: " + key + "='" + text + "' is not a non-negative number");
    }
    const double count = std::round(value * scale);
    if (count > 4e9) throw Error("procedural: " + key + "='" + text + "' is too large");
    return static_cast<uint64_t>(count);
}

}  // namespace

bool is_procedural_spec(const std::string& spec) {
    return spec == "procedural" || spec.rfind("procedural:", 0) == 0;
}

ProceduralOptions parse_procedural_spec(const std::string& spec) {
    if (!is_procedural_spec(spec)) throw Error("'" + spec + "' is not a procedural scene spec");
    ProceduralOptions options;
    if (spec == "procedural") return options;
    std::string rest = spec.substr(std::string("procedural:").size());
    size_t start = 0;
    while (start <= rest.size()) {
        const size_t comma = rest.find(',', start);
        const std::string item = rest.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
        const size_t eq = item.find('=');
        if (eq == std::string::npos) throw Error("procedural: expected key=value, got '" + item + "'");
        const std::string key = item.substr(0, eq), value = item.substr(eq + 1);
        if (key == "triangles") {
            options.triangles = parse_count(value, key);
            if (options.triangles < 1000) throw Error("procedural: triangles must be at least 1000");
            if (options.triangles > kMaxTriangles) throw Error("procedural: triangles exceeds the limit of " + std::to_string(kMaxTriangles));
        } else if (key == "seed") {
            const uint64_t seed = parse_count(value, key);
            if (seed > 0xFFFFFFFFull) throw Error("procedural: seed must fit 32 bits");
            options.seed = static_cast<uint32_t>(seed);
        } else {
            throw Error("procedural: unknown key '" + key + "' (expected triangles or seed)");
        }
        if (comma == std::string::npos) break;
        start = comma + 1;
    }
    return options;
}

Scene load_scene(const std::string& spec) {
    Scene scene;
    if (is_procedural_spec(spec)) {
        scene = make_procedural_scene(parse_procedural_spec(spec));
        scene.mesh.name = spec;
    } else {
        scene.mesh = load_mesh(spec);
    }
    validate_mesh(scene.mesh);
    return scene;
}

}  // namespace bvhforge
