// The mesh's triangles packed in id order (slot == id): what brute-force queries read.
#pragma once

#include <vector>

#include "bvhforge/mesh.h"
#include "core/layout.h"
#include "core/pack.h"
#include "cpu/parallel.h"

namespace bvhforge::cpu {

inline std::vector<PackedTriangle> pack_in_id_order(const Mesh& mesh) {
    std::vector<PackedTriangle> tris(mesh.triangles.size());
    parallel_for(static_cast<int64_t>(tris.size()), [&](int64_t i) {
        tris[i] = core::pack_triangle(mesh.vertices.data(), mesh.triangles.data(), static_cast<uint32_t>(i));
    });
    return tris;
}

}  // namespace bvhforge::cpu
