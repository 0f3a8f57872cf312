// All hits along a ray (issue 13, item 3): every triangle the ray crosses in [tmin, tmax] is
// counted, and the first K of them by (t, id) are kept in the caller's (N, K) arrays, sorted, so
// the answer is independent of the tree and the device. A ray with more than K hits reports its
// true count: nothing is dropped silently. The per-ray steps the CPU loop and the CUDA kernel share.
#pragma once

#include <cstdint>

#include "core/ray_batch.h"
#include "core/strided.h"
#include "core/traverse.h"

namespace bvhforge::core {

/// Where all-hit answers go: count (N) always; t, prim, u, v (N, K) each optional, K = `keep`.
struct AllHitsSink {
    StridedOut count, t, prim, u, v;
    uint32_t keep = 0;
};

/// Reads back what a sink holds (the kept hits are sorted in place).
BVHF_HD Strided readable(const StridedOut& a) { return Strided{a.data, a.row_stride, a.col_stride, a.type}; }

BVHF_HD uint32_t load_id_at(const StridedOut& a, uint64_t r, uint32_t c) {
    const int64_t id = load_integer(readable(a), r, c);
    return id < 0 ? kNoHit : static_cast<uint32_t>(id);
}

/// A count in the caller's integer type (int32 saturates at 2^31 - 1).
BVHF_HD void store_count(const StridedOut& a, uint64_t r, uint32_t n) {
    char* p = a.at(r, 0);
    switch (a.type) {
        case ScalarType::int32: *reinterpret_cast<int32_t*>(p) = static_cast<int32_t>(n > 0x7FFFFFFFu ? 0x7FFFFFFFu : n); break;
        case ScalarType::int64: *reinterpret_cast<int64_t*>(p) = static_cast<int64_t>(n); break;
        default: *reinterpret_cast<uint32_t*>(p) = n; break;
    }
}

/// The leaf callback: counts every hit and keeps the first `keep` by (t, id) in row `row` of the
/// sink, in order. Its own (t, id) list is the sort key, so the sink needs t and prim to keep any.
template <TestKind kTest>
struct AllHitsLeaf {
    const PackedTriangle* tris;
    const RayData* ray;
    const AllHitsSink* sink;
    uint64_t row;
    uint32_t total = 0;  ///< hits found (saturates at 2^32 - 1)

    BVHF_HD uint32_t kept() const { return total < sink->keep ? total : sink->keep; }

    BVHF_HD void put(uint32_t c, float t, uint32_t id, float u, float v) const {
        store_real(sink->t, row, t, c);
        store_id(sink->prim, row, id, c);
        if (sink->u.present()) store_real(sink->u, row, u, c);
        if (sink->v.present()) store_real(sink->v, row, v, c);
    }

    BVHF_HD bool operator()(uint32_t first, uint32_t count, float& tmax) {
        for (uint32_t s = first; s < first + count; ++s) {
            const PackedTriangle tri = load_packed_triangle(tris, s);
            TriangleHit h;
            if (!intersect_triangle<kTest>(*ray, tri, ray->tmin, tmax, h)) continue;
            const uint32_t n = kept();
            if (total != 0xFFFFFFFFu) ++total;
            if (sink->keep == 0) continue;
            // Insertion from the back: entries after the new hit move one column on (the last
            // one falls off when the row is full).
            uint32_t c = n < sink->keep ? n : sink->keep;
            while (c > 0) {
                const float tc = load_real(readable(sink->t), row, c - 1);
                const uint32_t ic = load_id_at(sink->prim, row, c - 1);
                if (!hit_precedes(h.t, tri.id, tc, ic)) break;
                if (c < sink->keep) {
                    put(c, tc, ic, sink->u.present() ? load_real(readable(sink->u), row, c - 1) : 0.0f,
                        sink->v.present() ? load_real(readable(sink->v), row, c - 1) : 0.0f);
                }
                --c;
            }
            if (c < sink->keep) put(c, h.t, tri.id, h.u, h.v);
        }
        return false;  // never stops: every triangle the ray crosses counts
    }
};

/// All hits of ray i through `query` (core/query.h): the count, the kept hits in order and the
/// unused columns as misses (t = +inf, prim = kNoHit, u = v = 0). Returns whether the ray had more
/// hits than the sink keeps.
template <class Query>
BVHF_HD bool all_hits_of_ray(const Query& query, const RaySource& rays, const AllHitsSink& out, uint64_t i,
                             TraversalStatus& status) {
    const Ray r = load_ray(rays, i);
    const RayData data = make_ray_data(r);
    AllHitsLeaf<Query::kTestKind> leaf{query.tris, &data, &out, i};
    if (ray_is_traceable(r)) query.visit_all(data, leaf, status);
    for (uint32_t c = leaf.kept(); c < out.keep; ++c) leaf.put(c, bits_float(0x7f800000u), kNoHit, 0.0f, 0.0f);
    store_count(out.count, i, leaf.total);
    return leaf.total > out.keep;
}

}  // namespace bvhforge::core
