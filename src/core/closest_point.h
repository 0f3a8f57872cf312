// The closest point on a mesh to a query point (issue 13): the exact point-triangle step (Ericson,
// "Real-Time Collision Detection", 2005, section 5.1.5, by Voronoi regions) and the traversal that
// prunes subtrees by the distance to their boxes, nearest child first. Both devices run this, with
// every rounding explicit (core/math/fp.h), so they return the same bits; ties go to the lowest
// triangle id, as the brute force over triangles in id order has them.
#pragma once

#include <cstdint>

#include "core/ingest.h"
#include "core/layout.h"
#include "core/math/vec.h"
#include "core/query.h"
#include "core/ray.h"
#include "core/strided.h"
#include "core/traverse.h"

namespace bvhforge::core {

/// The feature of triangle (a, b, c) a closest point lies on, for the pseudo-normal sign
/// (Baerentzen and Aanaes 2005): its face, a vertex, or an edge.
enum PointFeature : uint32_t {
    kOnFace = 0,
    kOnVertexA = 1, kOnVertexB = 2, kOnVertexC = 3,
    kOnEdgeAB = 4, kOnEdgeBC = 5, kOnEdgeCA = 6,
};

/// The closest point of a triangle: point = a + u (b - a) + v (c - a), dist2 its squared distance.
struct PointOnTriangle {
    Vec3 point;
    float u, v;
    float dist2;
    uint32_t feature;  ///< PointFeature
};

BVHF_HD float distance2(Vec3 p, Vec3 q) {
    const Vec3 d = p - q;
    return dot(d, d);
}

/// The closest point of segment [a, b] to p: t in [0, 1] along it.
BVHF_HD float closest_on_segment(Vec3 p, Vec3 a, Vec3 b) {
    const Vec3 ab = b - a;
    const float len2 = dot(ab, ab);
    if (!(len2 > 0.0f)) return 0.0f;
    const float t = fdiv(dot(p - a, ab), len2);
    return fmin_nn(fmax_nn(t, 0.0f), 1.0f);
}

/// The point of triangle (a, b, c) closest to p. Degenerate and nearly degenerate triangles
/// (the sine of their widest angle below about 1e-4: collinear or coincident vertices), whose
/// Voronoi regions rounding blurs, take the nearest point of their three edges.
BVHF_HD PointOnTriangle closest_point_on_triangle(Vec3 p, Vec3 a, Vec3 b, Vec3 c) {
    const auto at = [&](float u, float v, uint32_t feature) {
        PointOnTriangle r;
        r.u = u;
        r.v = v;
        r.feature = feature;
        r.point = a + (b - a) * u + (c - a) * v;
        r.dist2 = distance2(p, r.point);
        return r;
    };
    const auto nearest_edge = [&] {
        const float tab = closest_on_segment(p, a, b), tac = closest_on_segment(p, a, c), tbc = closest_on_segment(p, b, c);
        // An end of a segment is a vertex of the triangle.
        const auto on_segment = [](float t, uint32_t start, uint32_t end, uint32_t edge) {
            return t == 0.0f ? start : (t == 1.0f ? end : edge);
        };
        PointOnTriangle best = at(tab, 0.0f, on_segment(tab, kOnVertexA, kOnVertexB, kOnEdgeAB));
        const PointOnTriangle on_ac = at(0.0f, tac, on_segment(tac, kOnVertexA, kOnVertexC, kOnEdgeCA));
        if (on_ac.dist2 < best.dist2) best = on_ac;
        const PointOnTriangle on_bc = at(fsub(1.0f, tbc), tbc, on_segment(tbc, kOnVertexB, kOnVertexC, kOnEdgeBC));
        if (on_bc.dist2 < best.dist2) best = on_bc;
        return best;
    };
    // The region tests multiply four lengths (d1 * d4): in a frame scaled by a power of two (so
    // exactly) to lengths near 1, they neither overflow at kMaxCoordinate nor underflow.
    Vec3 ab = b - a, ac = c - a, ap = p - a;
    const float m = fmax_nn(fmax_nn(fmax_nn(fmax_nn(fabs_(ab.x), fabs_(ab.y)), fmax_nn(fabs_(ab.z), fabs_(ac.x))),
                                    fmax_nn(fmax_nn(fabs_(ac.y), fabs_(ac.z)), fmax_nn(fabs_(ap.x), fabs_(ap.y)))),
                            fabs_(ap.z));
    if (!(m > 0.0f)) return nearest_edge();  // p on a point-like triangle's vertex, or NaN
    const int exponent = static_cast<int>((float_bits(m) >> 23) & 0xFFu);
    const float scale = bits_float(static_cast<uint32_t>(exponent < 253 ? 254 - exponent : 1) << 23);
    ab = ab * scale, ac = ac * scale, ap = ap * scale;
    const Vec3 normal = cross(ab, ac);
    const float area2 = dot(normal, normal), ab2 = dot(ab, ab), ac2 = dot(ac, ac);
    if (!(area2 > fmul(1e-8f, fmul(ab2, ac2)))) return nearest_edge();
    const float d1 = dot(ab, ap), d2 = dot(ac, ap);
    if (d1 <= 0.0f && d2 <= 0.0f) return at(0.0f, 0.0f, kOnVertexA);
    const Vec3 bp = ap - ab;
    const float d3 = dot(ab, bp), d4 = dot(ac, bp);
    if (d3 >= 0.0f && d4 <= d3) return at(1.0f, 0.0f, kOnVertexB);
    const float vc = fsub(fmul(d1, d4), fmul(d3, d2));
    // Each edge's denominator is its squared length: a zero-length edge leaves its region to the
    // degenerate case below.
    if (vc <= 0.0f && d1 >= 0.0f && d3 <= 0.0f && fsub(d1, d3) > 0.0f) return at(fdiv(d1, fsub(d1, d3)), 0.0f, kOnEdgeAB);
    const Vec3 cp = ap - ac;
    const float d5 = dot(ab, cp), d6 = dot(ac, cp);
    if (d6 >= 0.0f && d5 <= d6) return at(0.0f, 1.0f, kOnVertexC);
    const float vb = fsub(fmul(d5, d2), fmul(d1, d6));
    if (vb <= 0.0f && d2 >= 0.0f && d6 <= 0.0f && fsub(d2, d6) > 0.0f) return at(0.0f, fdiv(d2, fsub(d2, d6)), kOnEdgeCA);
    const float va = fsub(fmul(d3, d6), fmul(d5, d4));
    const float e43 = fsub(d4, d3), e56 = fsub(d5, d6);
    if (va <= 0.0f && e43 >= 0.0f && e56 >= 0.0f && fadd(e43, e56) > 0.0f) {
        const float w = fdiv(e43, fadd(e43, e56));
        return at(fsub(1.0f, w), w, kOnEdgeBC);
    }
    const float sum = fadd(fadd(va, vb), vc);
    if (sum > 0.0f) {
        const float inv = fdiv(1.0f, sum);
        const PointOnTriangle face = at(fmul(vb, inv), fmul(vc, inv), kOnFace);
        if (face.dist2 == face.dist2) return face;
    }
    return nearest_edge();
}

/// Relative slack of the boxes' distances. A triangle's computed distance may fall short of its
/// true one by a few rounding steps of its coordinates' magnitude (the closest point is rounded),
/// so a box is measured as grown by 2^-17 of the magnitudes on each axis: never farther than the
/// computed distance of a triangle inside it, so pruning loses no triangle that wins or ties.
inline constexpr float kBoxDistanceSlack = 1.0f / 131072.0f;

/// A lower bound on the squared distance from p to a box (0 inside it), for pruning.
BVHF_HD float box_distance2(Vec3 p, float lo_x, float hi_x, float lo_y, float hi_y, float lo_z, float hi_z) {
    const auto axis = [](float c, float lo, float hi) {
        const float slack = fmul(kBoxDistanceSlack, fadd(fadd(fabs_(c), fabs_(lo)), fabs_(hi)));
        return fmax_nn(fmax_nn(fsub(fsub(lo, slack), c), fsub(fsub(c, hi), slack)), 0.0f);
    };
    const float dx = axis(p.x, lo_x, hi_x), dy = axis(p.y, lo_y, hi_y), dz = axis(p.z, lo_z, hi_z);
    return fadd(fadd(fmul(dx, dx), fmul(dy, dy)), fmul(dz, dz));
}

/// The answer of one closest-point query: prim == kNoHit when no triangle lies within the radius.
struct ClosestPoint {
    Vec3 point;
    float u, v;
    float dist2;
    uint32_t prim;
    uint32_t feature;  ///< PointFeature of the point on triangle prim
};

/// The leaf step: triangles [first, first + count) of `tris` against the best so far. A triangle
/// replaces it when nearer, or as near with a lower id.
BVHF_HD void closest_point_leaf(const PackedTriangle* tris, uint32_t first, uint32_t count, Vec3 p, ClosestPoint& best) {
    for (uint32_t k = 0; k < count; ++k) {
        const PackedTriangle t = load_packed_triangle(tris, first + k);
        const PointOnTriangle q = closest_point_on_triangle(p, t.v0, t.v1, t.v2);
        if (q.dist2 < best.dist2 || (q.dist2 == best.dist2 && t.id < best.prim)) {
            best = ClosestPoint{q.point, q.u, q.v, q.dist2, t.id, q.feature};
        }
    }
}

/// An empty answer bounded by the radius: triangles farther than max_dist2 are never taken.
BVHF_HD ClosestPoint no_closest_point(float max_dist2) {
    return ClosestPoint{{0.0f, 0.0f, 0.0f}, 0.0f, 0.0f, max_dist2, kNoHit, kOnFace};
}

/// The nearest-first loop over a BVH2 shared by every closest-point search: children whose box
/// (its squared distance times `box_scale2`, a lower bound on what the leaf measures) is no
/// farther than `best_d2()` are visited, leaves at once through `leaf(first, count)` (which may
/// lower the best), the nearer inner child first and the farther pushed with its distance
/// (skipped when popped beyond the best). Boxes as near as the best are still visited, so a tie
/// resolves as in the brute force.
template <int kStackSize, class BestFn, class LeafFn>
BVHF_HD void nearest_first_bvh2(const TraceNode* nodes, Vec3 p, float box_scale2, BestFn&& best_d2, LeafFn&& leaf,
                                TraversalStatus& status) {
    struct Entry {
        uint32_t node;
        float d2;
    };
    Entry stack[kStackSize];
    int sp = 0;
    uint32_t node = 0;
    for (;;) {
        const TraceNode n = load_trace_node(nodes, node);
        const float dl = fmul(box_scale2, box_distance2(p, n.l_lo_x, n.l_hi_x, n.l_lo_y, n.l_hi_y, n.l_lo_z, n.l_hi_z));
        const float dr = fmul(box_scale2, box_distance2(p, n.r_lo_x, n.r_hi_x, n.r_lo_y, n.r_hi_y, n.r_lo_z, n.r_hi_z));
        const bool left_leaf = (n.left & kLeafFlag) != 0, right_leaf = (n.right & kLeafFlag) != 0;
        if (left_leaf && dl <= best_d2()) leaf(n.left & ~kLeafFlag, n.left_count);
        if (right_leaf && dr <= best_d2()) leaf(n.right & ~kLeafFlag, n.right_count);
        const bool go_left = !left_leaf && dl <= best_d2(), go_right = !right_leaf && dr <= best_d2();
        if (go_left && go_right) {
            if (sp == kStackSize) {
                status.stack_overflow = true;
                return;
            }
            const bool right_first = dr < dl;
            stack[sp++] = Entry{right_first ? n.left : n.right, right_first ? dl : dr};
            node = right_first ? n.right : n.left;
            continue;
        }
        if (go_left || go_right) {
            node = go_left ? n.left : n.right;
            continue;
        }
        for (;;) {
            if (sp == 0) return;
            const Entry e = stack[--sp];
            if (e.d2 <= best_d2()) {
                node = e.node;
                break;
            }
        }
    }
}

/// The closest point over a BVH2 (nearest_first_bvh2 with the point-triangle leaf).
template <int kStackSize>
BVHF_HD ClosestPoint closest_point_bvh2(const TraceNode* nodes, const PackedTriangle* tris, Vec3 p, float max_dist2,
                                        TraversalStatus& status) {
    ClosestPoint best = no_closest_point(max_dist2);
    nearest_first_bvh2<kStackSize>(
        nodes, p, 1.0f, [&] { return best.dist2; },
        [&](uint32_t first, uint32_t count) { closest_point_leaf(tris, first, count, p, best); }, status);
    return best;
}

/// The oracle: every triangle in id order (tris[i].id == i).
BVHF_HD ClosestPoint closest_point_brute_force(const PackedTriangle* tris, uint32_t count, Vec3 p, float max_dist2) {
    ClosestPoint best = no_closest_point(max_dist2);
    closest_point_leaf(tris, 0, count, p, best);
    return best;
}

// ---- one point of a caller's batch in, one answer out (Accel::closest_point) -------------------

// ---- inside tests by ray parity (DistanceSign::ray_parity) -----------------------------------

inline constexpr uint32_t kParityRays = 5;

/// Ray k of the parity vote: fixed directions far from the axes and from each other, so no two
/// rays graze the same edge of an axis-aligned mesh.
BVHF_HD Vec3 parity_direction(uint32_t k) {
    constexpr float d[kParityRays][3] = {{0.5773f, 0.6112f, 0.5412f},  {-0.7071f, 0.3536f, 0.6124f},
                                         {0.2588f, -0.8365f, 0.4830f}, {-0.3977f, -0.5523f, -0.7327f},
                                         {0.8192f, 0.1246f, -0.5597f}};
    return Vec3{d[k][0], d[k][1], d[k][2]};
}

/// Counts the triangles a ray crosses (a leaf callback of Query::visit_all).
template <TestKind kTest>
struct CrossingCount {
    const PackedTriangle* tris;
    const RayData* ray;
    uint32_t crossings = 0;
    BVHF_HD bool operator()(uint32_t first, uint32_t count, float& tmax) {
        for (uint32_t s = first; s < first + count; ++s) {
            TriangleHit h;
            if (intersect_triangle<kTest>(*ray, load_packed_triangle(tris, s), ray->tmin, tmax, h)) ++crossings;
        }
        return false;
    }
};

/// Whether p is inside: most of the parity rays cross the surface an odd number of times.
/// `query` is a ray query of core/query.h (BvhQuery, CwbvhQuery, BruteForceQuery).
template <class Query>
BVHF_HD bool inside_by_parity(const Query& query, Vec3 p, TraversalStatus& status) {
    uint32_t odd = 0;
    for (uint32_t k = 0; k < kParityRays; ++k) {
        const RayData ray = make_ray_data(p, parity_direction(k), 0.0f, bits_float(0x7f800000u));
        CrossingCount<Query::kTestKind> leaf{query.tris, &ray};
        query.visit_all(ray, leaf, status);
        odd += leaf.crossings & 1u;
    }
    return 2 * odd > kParityRays;
}

// ---- inside tests by pseudo-normals (DistanceSign::pseudo_normal) ------------------------------

/// A triangle's pseudo-normals indexed by PointFeature: its unit face normal, the angle-weighted
/// normals of its vertices and the normals of its edges (the sum of the two faces' normals),
/// Baerentzen and Aanaes, "Signed distance computation using the angle weighted pseudonormal",
/// IEEE TVCG 11(3), 2005. Made on the host (accel/pseudo_normals.h), vertices welded by position.
struct TrianglePseudoNormals {
    Vec3 n[7];
};

/// Whether p is inside a closed, consistently oriented mesh: the vector from the closest point to
/// p points against the pseudo-normal of the feature the closest point lies on (theorem 1 of the
/// paper). Exact wherever the closest feature is found exactly; a point on the surface is outside.
BVHF_HD bool inside_by_pseudo_normal(const TrianglePseudoNormals* normals, Vec3 p, const ClosestPoint& c) {
    if (c.prim == kNoHit) return false;
    return dot(p - c.point, normals[c.prim].n[c.feature]) < 0.0f;
}

/// Where closest-point answers go; absent fields are skipped.
struct PointSink {
    StridedOut distance, prim, u, v, point, inside;
};

/// Writes one answer; none within the radius is distance = +inf, prim = kNoHit (-1 in signed
/// types), u = v = 0, point = NaN. `inside` negates the distance (and is stored where asked).
BVHF_HD void store_closest_point(const PointSink& s, uint64_t i, const ClosestPoint& c, bool inside) {
    const bool found = c.prim != kNoHit;
    const float distance = found ? fsqrt(c.dist2) : bits_float(0x7f800000u);
    if (s.distance.present()) store_real(s.distance, i, inside ? -distance : distance);
    if (s.inside.present()) store_flag(s.inside, i, inside);
    if (s.prim.present()) store_id(s.prim, i, c.prim);
    if (s.u.present()) store_real(s.u, i, found ? c.u : 0.0f);
    if (s.v.present()) store_real(s.v, i, found ? c.v : 0.0f);
    if (s.point.present()) {
        const float nan = bits_float(0x7fc00000u);
        store_real(s.point, i, found ? c.point.x : nan, 0);
        store_real(s.point, i, found ? c.point.y : nan, 1);
        store_real(s.point, i, found ? c.point.z : nan, 2);
    }
}

/// The answer for point i of the batch: `closest(p)` (and, when `sign`, `inside(p, closest)`)
/// run for points within +-kMaxCoordinate; any other point (NaN, infinite, too far) has no
/// closest point and is outside.
template <class Closest, class Inside>
BVHF_HD void closest_point_of_point(const Strided& points, const PointSink& out, uint64_t i, float max_dist2, bool sign,
                                    Closest&& closest, Inside&& inside) {
    const Vec3 p = load_vec3(points, i);
    const bool valid = point_in_range(p);
    const ClosestPoint c = valid ? closest(p) : no_closest_point(max_dist2);
    store_closest_point(out, i, c, sign && valid && inside(p, c));
}

/// How a closest-point kernel signs its distances (DistanceSign as the device code sees it;
/// detail::sign_rule converts).
enum class SignRule : uint32_t { none, ray_parity, pseudo_normal };

/// The inside test of rule `rule` for point p with closest point c: `query` casts the parity rays.
template <class Query>
BVHF_HD bool inside_by_rule(SignRule rule, const Query& query, const TrianglePseudoNormals* normals, Vec3 p,
                            const ClosestPoint& c, TraversalStatus& status) {
    // Beyond max_distance there is no closest feature to judge by: the parity vote decides.
    if (rule == SignRule::pseudo_normal && c.prim != kNoHit) return inside_by_pseudo_normal(normals, p, c);
    return inside_by_parity(query, p, status);
}

}  // namespace bvhforge::core
