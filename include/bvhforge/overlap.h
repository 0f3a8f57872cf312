// bvhforge: AABB-overlap queries on a BVH (the broad phase of collision detection), complete and
// deterministic: the output is sized by the query itself (a growable buffer with one retry on the
// GPU), never truncated silently, and sorted.
//
// Any tree works: one built over a triangle mesh (primitive boxes are the triangles' boxes) or
// over arbitrary boxes (Accel::build_boxes, box_mesh()), which turns box i into the degenerate triangle
// (lo, hi, centre) whose bounds are the box bit for bit and whose centroid is its centre, so every
// builder (LBVH, H-PLOC, SAH) on either device takes boxes with no second code path.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "bvhforge/bvh.h"
#include "bvhforge/mesh.h"

namespace bvhforge {

/// Two closed boxes overlap when their gap along every axis is at most `margin` (touching faces,
/// zero-volume boxes and, with margin 0, shared boundaries all count). The gap along an axis is
/// max(a.lo - b.hi, b.lo - a.hi), symmetric in a and b, so a pair's answer never depends on
/// which of its boxes is the query.
struct OverlapOptions {
    float margin = 0.0f;  ///< >= 0 and finite
    /// The call returns complete = false and no pairs rather than more than this many; it also
    /// bounds the memory the query holds (about 8 bytes a pair).
    uint64_t max_pairs = std::numeric_limits<uint64_t>::max();
    /// Drop pairs of triangles that share a vertex position (a self-intersection prefilter;
    /// meaningful for meshes, not for box_mesh() trees).
    bool skip_shared_vertex = false;
};

/// One overlapping pair. Self overlaps: a < b, both primitive ids (triangle or box indices).
/// Query overlaps: a = query index, b = primitive id.
struct IdPair {
    uint32_t a = 0, b = 0;
    friend bool operator==(const IdPair& x, const IdPair& y) { return x.a == y.a && x.b == y.b; }
    friend bool operator<(const IdPair& x, const IdPair& y) { return x.a != y.a ? x.a < y.a : x.b < y.b; }
};

struct OverlapResult {
    std::vector<IdPair> pairs;  ///< sorted by (a, b), no duplicates
    /// Pairs found; equals pairs.size() when complete. When incomplete, a lower bound above
    /// max_pairs: the CPU stops soon after the limit (so it never holds much more than max_pairs
    /// pairs), the GPU counts every pair in its first pass.
    uint64_t total = 0;
    bool complete = true;       ///< false when there are more than max_pairs pairs (pairs is then empty)
    std::vector<Phase> phases;  ///< timed steps (ms)
};

/// The mesh whose triangle i is box i as the degenerate triangle (lo, hi, centre). Throws Error
/// naming the first box that is empty (lo > hi on an axis), NaN or infinite, and for no boxes.
Mesh box_mesh(const std::vector<Aabb>& boxes);

/// Where each query's pairs start in a query result: offsets[q] .. offsets[q + 1] (queries + 1 entries).
std::vector<uint64_t> query_offsets(const OverlapResult& result, size_t queries);

/// Throws Error naming the first box (as "<what>: box i ...") that is NaN, infinite or empty.
void check_boxes(const std::vector<Aabb>& boxes, const std::string& what);

/// Throws Error unless the margin is finite and >= 0.
void check_overlap_options(const OverlapOptions& options);

}  // namespace bvhforge
