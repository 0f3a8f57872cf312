// The standard benchmark workload (docs/conventions.md, "The standard workload"), and mesh tiling
// for dragon9.
#include <filesystem>
#include <string>
#include <vector>

#include "bvhforge/error.h"
#include "bvhforge/tools/scene.h"
#include "core/math/vec.h"

namespace bvhforge {

Mesh tile_mesh(const Mesh& mesh, uint32_t nx, uint32_t nz, float spacing) {
    if (nx == 0 || nz == 0) throw Error("tile_mesh: empty grid");
    const uint64_t copies = uint64_t(nx) * nz;
    if (mesh.triangles.size() * copies > kMaxTriangles || mesh.vertices.size() * copies > 0xFFFFFFFFull) {
        throw Error("tile_mesh: " + std::to_string(copies) + " copies exceed the index range");
    }
    Aabb bounds = core::empty_aabb();
    for (const Vec3& v : mesh.vertices) bounds = core::grow(bounds, v);
    const Vec3 ext = bounds.hi - bounds.lo;
    Mesh out;
    out.name = mesh.name + " tiled " + std::to_string(nx) + "x" + std::to_string(nz);
    out.vertices.reserve(mesh.vertices.size() * copies);
    out.triangles.reserve(mesh.triangles.size() * copies);
    for (uint32_t a = 0; a < nx; ++a) {
        for (uint32_t b = 0; b < nz; ++b) {
            // Offsets in double, rounded once, so the tiling is the same on every machine.
            const float ox = float(double(a) * double(spacing) * double(ext.x));
            const float oz = float(double(b) * double(spacing) * double(ext.z));
            const uint32_t base = static_cast<uint32_t>(out.vertices.size());
            for (const Vec3& v : mesh.vertices) out.vertices.push_back(Vec3{v.x + ox, v.y, v.z + oz});
            for (const TriangleIndices& t : mesh.triangles) {
                out.triangles.push_back({t.v0 + base, t.v1 + base, t.v2 + base});
            }
        }
    }
    return out;
}

const std::vector<WorkloadScene>& standard_workload() {
    static const std::vector<WorkloadScene> scenes = {
        {"gnome", "data/course/gnome/gnome.ply", "bench/cameras/gnome.xml", 1},
        {"sponza", "data/meshes/architectural/dabrovic-sponza.ply", "bench/cameras/sponza.xml", 1},
        {"bunny", "data/meshes/scanned/stanford-bunny.obj", "bench/cameras/bunny.xml", 1},
        {"sanfrancisco", "data/meshes/architectural/sionna-san-francisco.ply", "bench/cameras/sanfrancisco.xml", 1},
        {"dragon", "data/meshes/scanned/stanford-dragon/dragon_vrip.ply.gz", "bench/cameras/dragon.xml", 1},
        {"dragon9", "data/meshes/scanned/stanford-dragon/dragon_vrip.ply.gz", "bench/cameras/dragon9.xml", 3},
        {"procedural-10M", "procedural:triangles=10M", "", 1},
        {"procedural-30M", "procedural:triangles=30M", "", 1},
    };
    return scenes;
}

const WorkloadScene* find_workload_scene(const std::string& name) {
    for (const WorkloadScene& s : standard_workload()) {
        if (s.name == name) return &s;
    }
    return nullptr;
}

Scene load_workload_scene(const WorkloadScene& ws, const std::string& shared_dir, const LoadOptions& load) {
    Scene scene;
    if (is_procedural_spec(ws.mesh)) {
        scene = load_scene(ws.mesh);
    } else {
        const std::filesystem::path path = std::filesystem::path(shared_dir) / ws.mesh;
        if (!std::filesystem::exists(path)) {
            throw Error("workload scene " + ws.name + ": " + path.string() +
                        " not found (pass --shared DIR or set BVHF_SHARED_DIR)");
        }
        scene.mesh = load_mesh(path.string(), load);
    }
    if (ws.tile > 1) scene.mesh = tile_mesh(scene.mesh, ws.tile, ws.tile);
    scene.mesh.name = ws.name;
    validate_mesh(scene.mesh);
    return scene;
}

}  // namespace bvhforge
