// Angle-weighted pseudo-normals (Baerentzen and Aanaes, IEEE TVCG 11(3), 2005, section 3): a
// vertex's normal is the sum of its faces' unit normals weighted by the faces' angles at it, an
// edge's the sum of its two faces' unit normals. Welding, then the edges found by sorting their
// welded end points.
#include "accel/pseudo_normals.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <tuple>

#include "cpu/parallel.h"

namespace bvhforge {
namespace {

using Vec3d = std::array<double, 3>;

Vec3d to_double(const Vec3& v) { return {double(v.x), double(v.y), double(v.z)}; }
Vec3d sub(const Vec3d& a, const Vec3d& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3d cross(const Vec3d& a, const Vec3d& b) {
    return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot(const Vec3d& a, const Vec3d& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double length(const Vec3d& a) { return std::sqrt(dot(a, a)); }

/// The unit vector along a (zero when a is zero), as float.
Vec3 unit_float(const Vec3d& a) {
    const double len = length(a);
    if (!(len > 0)) return Vec3{0, 0, 0};
    return Vec3{float(a[0] / len), float(a[1] / len), float(a[2] / len)};
}

/// The angle between u and v, robust near 0 and pi (atan2 of the sine and cosine).
double angle_between(const Vec3d& u, const Vec3d& v) { return std::atan2(length(cross(u, v)), dot(u, v)); }

}  // namespace

std::vector<core::TrianglePseudoNormals> angle_weighted_pseudo_normals(const Mesh& mesh) {
    const size_t nv = mesh.vertices.size(), nt = mesh.triangles.size();
    // Weld: each vertex maps to the lowest-numbered vertex at the same position.
    std::vector<uint32_t> by_position(nv);
    std::iota(by_position.begin(), by_position.end(), 0u);
    const auto position = [&](uint32_t i) {
        const Vec3& v = mesh.vertices[i];
        return std::make_tuple(v.x, v.y, v.z);
    };
    std::sort(by_position.begin(), by_position.end(),
              [&](uint32_t a, uint32_t b) { return std::make_tuple(position(a), a) < std::make_tuple(position(b), b); });
    std::vector<uint32_t> weld(nv);
    for (size_t k = 0; k < nv; ++k) {
        const uint32_t i = by_position[k];
        weld[i] = k > 0 && position(i) == position(by_position[k - 1]) ? weld[by_position[k - 1]] : i;
    }
    const auto corner = [&](size_t t, int c) {
        const TriangleIndices& tri = mesh.triangles[t];
        return weld[c == 0 ? tri.v0 : (c == 1 ? tri.v1 : tri.v2)];
    };

    // Unit face normals, and each face's angle-weighted share of its vertices' normals.
    std::vector<Vec3d> face(nt);
    cpu::parallel_for(static_cast<int64_t>(nt), [&](int64_t t) {
        const Vec3d a = to_double(mesh.vertices[corner(t, 0)]), b = to_double(mesh.vertices[corner(t, 1)]),
                    c = to_double(mesh.vertices[corner(t, 2)]);
        const Vec3d n = cross(sub(b, a), sub(c, a));
        const double len = length(n);
        face[t] = len > 0 ? Vec3d{n[0] / len, n[1] / len, n[2] / len} : Vec3d{0, 0, 0};
    });
    std::vector<Vec3d> vertex(nv, Vec3d{0, 0, 0});
    for (size_t t = 0; t < nt; ++t) {  // serial: vertices are shared between triangles
        if (face[t] == Vec3d{0, 0, 0}) continue;
        for (int c = 0; c < 3; ++c) {
            const Vec3d p = to_double(mesh.vertices[corner(t, c)]);
            const double w = angle_between(sub(to_double(mesh.vertices[corner(t, (c + 1) % 3)]), p),
                                           sub(to_double(mesh.vertices[corner(t, (c + 2) % 3)]), p));
            Vec3d& acc = vertex[corner(t, c)];
            for (int a = 0; a < 3; ++a) acc[a] += w * face[t][a];
        }
    }

    // Edges: slot 3t + s is the edge of triangle t from corner s to corner s + 1 (AB, BC, CA).
    std::vector<std::pair<uint64_t, uint32_t>> edges(3 * nt);
    cpu::parallel_for(static_cast<int64_t>(nt), [&](int64_t t) {
        for (int s = 0; s < 3; ++s) {
            const uint64_t a = corner(t, s), b = corner(t, (s + 1) % 3);
            edges[3 * t + s] = {std::min(a, b) << 32 | std::max(a, b), static_cast<uint32_t>(3 * t + s)};
        }
    });
    std::sort(edges.begin(), edges.end());
    std::vector<Vec3> edge_normal(3 * nt);
    for (size_t first = 0; first < edges.size();) {
        size_t last = first;
        Vec3d sum{0, 0, 0};
        for (; last < edges.size() && edges[last].first == edges[first].first; ++last)
            for (int a = 0; a < 3; ++a) sum[a] += face[edges[last].second / 3][a];
        const Vec3 n = unit_float(sum);
        for (size_t k = first; k < last; ++k) edge_normal[edges[k].second] = n;
        first = last;
    }

    std::vector<core::TrianglePseudoNormals> out(nt);
    cpu::parallel_for(static_cast<int64_t>(nt), [&](int64_t t) {
        core::TrianglePseudoNormals& n = out[t];
        n.n[core::kOnFace] = unit_float(face[t]);
        n.n[core::kOnVertexA] = unit_float(vertex[corner(t, 0)]);
        n.n[core::kOnVertexB] = unit_float(vertex[corner(t, 1)]);
        n.n[core::kOnVertexC] = unit_float(vertex[corner(t, 2)]);
        n.n[core::kOnEdgeAB] = edge_normal[3 * t];
        n.n[core::kOnEdgeBC] = edge_normal[3 * t + 1];
        n.n[core::kOnEdgeCA] = edge_normal[3 * t + 2];
    });
    return out;
}

}  // namespace bvhforge
