// Taking the caller's geometry in: each vertex, triangle or box converted from its strided view
// into the library's float32 / uint32 arrays and checked on the way, by the CPU loop and the CUDA
// kernel alike. A fault is a 64-bit key, (kind << 48) | element, so the smallest key over all
// elements is the first fault in the order the checks are documented in (vertices before
// triangles), whatever order the elements were visited in; both devices report the same one.
#pragma once

#include <cstdint>

#include "bvhforge/types.h"
#include "core/math/fp.h"
#include "core/strided.h"

namespace bvhforge::core {

enum class GeometryFault : uint32_t {
    vertex_not_finite = 1,   ///< a coordinate is NaN, infinite, or beyond float32's range
    index_out_of_range = 2,  ///< a vertex index is negative or not below the vertex count
    box_not_finite = 3,
    box_empty = 4,           ///< lo > hi on some axis
    /// Not an error, a note: a finite coordinate beyond +-kMaxCoordinate. Builds and overlap
    /// queries take it; ray queries refuse the geometry (their float32 products would overflow).
    /// Last in the order, so any real fault comes first.
    beyond_trace_range = 5,
};

inline constexpr uint64_t kNoFault = ~0ull;

BVHF_HD uint64_t fault_key(GeometryFault fault, uint64_t element) {
    return (static_cast<uint64_t>(fault) << 48) | element;
}
BVHF_HD GeometryFault fault_kind(uint64_t key) { return static_cast<GeometryFault>(key >> 48); }
BVHF_HD uint64_t fault_element(uint64_t key) { return key & ((1ull << 48) - 1); }

/// A coordinate the float pipeline supports: finite and within +-kMaxCoordinate (false for NaN).
BVHF_HD bool coordinate_in_range(float x) { return x >= -kMaxCoordinate && x <= kMaxCoordinate; }
BVHF_HD bool point_in_range(Vec3 v) {
    return coordinate_in_range(v.x) && coordinate_in_range(v.y) && coordinate_in_range(v.z);
}

/// Vertex j into out[j]; the float64 value must also survive the rounding to float32 (and is
/// noted when it lies beyond +-kMaxCoordinate).
BVHF_HD uint64_t ingest_vertex(const Strided& vertices, uint64_t j, Vec3* out) {
    const Vec3 v = load_vec3(vertices, j);
    out[j] = v;
    if (!is_finite(v.x) || !is_finite(v.y) || !is_finite(v.z)) return fault_key(GeometryFault::vertex_not_finite, j);
    if (!point_in_range(v)) return fault_key(GeometryFault::beyond_trace_range, j);
    return kNoFault;
}

/// Triangle i into out[i]: its three indices, or 3i, 3i + 1, 3i + 2 for a soup (indices absent).
BVHF_HD uint64_t ingest_triangle(const Strided& indices, uint64_t i, uint64_t vertex_count, TriangleIndices* out) {
    if (!indices.present()) {
        const uint32_t v = static_cast<uint32_t>(3 * i);
        out[i] = TriangleIndices{v, v + 1, v + 2};
        return kNoFault;
    }
    const int64_t a = load_integer(indices, i, 0), b = load_integer(indices, i, 1), c = load_integer(indices, i, 2);
    const int64_t n = static_cast<int64_t>(vertex_count);
    const bool ok = a >= 0 && a < n && b >= 0 && b < n && c >= 0 && c < n;
    out[i] = ok ? TriangleIndices{uint32_t(a), uint32_t(b), uint32_t(c)} : TriangleIndices{0, 0, 0};
    return ok ? kNoFault : fault_key(GeometryFault::index_out_of_range, i);
}

/// Box i, (lo.x, lo.y, lo.z, hi.x, hi.y, hi.z), as the degenerate triangle (lo, hi, centre)
/// whose bounds are the box bit for bit and whose centroid is its centre (box_mesh()): vertices
/// 3i .. 3i + 2 and triangle i. The centre lo/2 + hi/2 cannot overflow, and is clamped so that
/// halving subnormals cannot move it outside the box.
BVHF_HD uint64_t ingest_box(const Strided& boxes, uint64_t i, Vec3* vertices, TriangleIndices* triangles) {
    float c[6];
    for (uint32_t k = 0; k < 6; ++k) c[k] = load_real(boxes, i, k);
    const uint32_t v = static_cast<uint32_t>(3 * i);
    triangles[i] = TriangleIndices{v, v + 1, v + 2};
    const Vec3 lo{c[0], c[1], c[2]}, hi{c[3], c[4], c[5]};
    vertices[v] = lo;
    vertices[v + 1] = hi;
    const auto mid = [](float a, float b) { return fmin_nn(fmax_nn(fadd(fmul(0.5f, a), fmul(0.5f, b)), a), b); };
    vertices[v + 2] = Vec3{mid(lo.x, hi.x), mid(lo.y, hi.y), mid(lo.z, hi.z)};
    for (uint32_t k = 0; k < 6; ++k) {
        if (!is_finite(c[k])) return fault_key(GeometryFault::box_not_finite, i);
    }
    if (!(lo.x <= hi.x && lo.y <= hi.y && lo.z <= hi.z)) return fault_key(GeometryFault::box_empty, i);
    if (!point_in_range(lo) || !point_in_range(hi)) return fault_key(GeometryFault::beyond_trace_range, i);
    return kNoFault;
}

}  // namespace bvhforge::core
