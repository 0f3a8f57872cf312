// The checks every builder relies on, and located input messages.
#include <algorithm>
#include <cmath>
#include <string>

#include "bvhforge/error.h"
#include "bvhforge/mesh.h"

namespace bvhforge {
namespace {

/// The first i < n with bad(i), or n. Every thread scans a part and the smallest index wins, so a
/// message names the element a serial scan would.
template <class Bad>
size_t first_violation(size_t n, Bad&& bad) {
    int64_t first = static_cast<int64_t>(n);
#pragma omp parallel for schedule(static) reduction(min : first) if (n > (size_t(1) << 16))
    for (int64_t i = 0; i < static_cast<int64_t>(n); ++i) {
        if (i < first && bad(static_cast<size_t>(i))) first = i;
    }
    return static_cast<size_t>(first);
}

}  // namespace

std::string located(const std::string& file, uint64_t line, const std::string& message) {
    std::string out;
    out.reserve(file.size() + message.size() + 24);
    out.append(file.empty() ? "<input>" : file.c_str());
    if (line) out.append(":").append(std::to_string(line));
    out.append(": ").append(message);
    return out;
}

void validate_mesh(const Mesh& mesh) {
    const std::string name = mesh.name.empty() ? "mesh" : mesh.name;
    if (mesh.triangles.empty()) throw Error(name + ": the mesh has no triangles");
    if (mesh.triangles.size() > kMaxTriangles) {
        throw Error(name + ": " + std::to_string(mesh.triangles.size()) + " triangles exceed the limit of " +
                    std::to_string(kMaxTriangles));
    }
    if (mesh.vertices.size() > 0xFFFFFFFFull) throw Error(name + ": more than 2^32 - 1 vertices");
    const size_t bad_vertex = first_violation(mesh.vertices.size(), [&](size_t i) {
        const Vec3 v = mesh.vertices[i];
        return !std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z);
    });
    if (bad_vertex < mesh.vertices.size())
        throw Error(name + ": vertex " + std::to_string(bad_vertex) + " has a non-finite coordinate");
    const uint64_t nv = mesh.vertices.size();
    const size_t bad_triangle = first_violation(mesh.triangles.size(), [&](size_t i) {
        const TriangleIndices t = mesh.triangles[i];
        return t.v0 >= nv || t.v1 >= nv || t.v2 >= nv;
    });
    if (bad_triangle < mesh.triangles.size()) {
        const TriangleIndices t = mesh.triangles[bad_triangle];
        throw Error(name + ": triangle " + std::to_string(bad_triangle) + " indexes vertex " +
                    std::to_string(std::max({t.v0, t.v1, t.v2})) + " of " + std::to_string(nv));
    }
}

}  // namespace bvhforge
