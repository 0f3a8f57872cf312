// The checks every builder relies on, and located input messages.
#include <algorithm>
#include <cmath>
#include <string>

#include "bvhforge/error.h"
#include "bvhforge/mesh.h"

namespace bvhforge {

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
    for (size_t i = 0; i < mesh.vertices.size(); ++i) {
        const Vec3 v = mesh.vertices[i];
        if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z)) {
            throw Error(name + ": vertex " + std::to_string(i) + " has a non-finite coordinate");
        }
    }
    const uint64_t nv = mesh.vertices.size();
    for (size_t i = 0; i < mesh.triangles.size(); ++i) {
        const TriangleIndices t = mesh.triangles[i];
        if (t.v0 >= nv || t.v1 >= nv || t.v2 >= nv) {
            throw Error(name + ": triangle " + std::to_string(i) + " indexes vertex " +
                        std::to_string(std::max({t.v0, t.v1, t.v2})) + " of " + std::to_string(nv));
        }
    }
}

}  // namespace bvhforge
