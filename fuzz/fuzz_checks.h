// Shared by the fuzz targets: what a successful parse must satisfy, and the one rule for
// failures. Anything but a valid result or a bvhforge::Error (OutOfMemory included) is a finding:
// a crash, a sanitizer report, another exception (libFuzzer reports it as a crash) or a broken
// invariant (trapped here).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "bvhforge/error.h"
#include "bvhforge/mesh.h"

namespace bvhf_fuzz {

inline std::string_view as_text(const uint8_t* data, size_t size) {
    return std::string_view(reinterpret_cast<const char*>(data), size);
}

/// The parsers promise every index in range and every coordinate finite.
inline void check_mesh(const bvhforge::Mesh& mesh) {
    for (const bvhforge::Vec3& v : mesh.vertices) {
        if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z)) __builtin_trap();
    }
    const size_t n = mesh.vertices.size();
    for (const bvhforge::TriangleIndices& t : mesh.triangles) {
        if (t.v0 >= n || t.v1 >= n || t.v2 >= n) __builtin_trap();
    }
}

/// Runs f, accepting success and bvhforge::Error; every other exception escapes to libFuzzer.
template <class F>
void expect_success_or_error(F&& f) {
    try {
        f();
    } catch (const bvhforge::Error&) {
    }
}

}  // namespace bvhf_fuzz
