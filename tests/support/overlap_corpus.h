// Box corpora and independent oracles for the AABB-overlap tests (CPU and CUDA). Header-only.
//
// The oracles never call the library: two boxes overlap iff, on every axis, the gap
// max(a.lo - b.hi, b.lo - a.hi), computed in float, is <= margin (bvhforge/overlap.h).
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <numeric>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "bvhforge/bvh.h"
#include "bvhforge/mesh.h"
#include "bvhforge/overlap.h"

namespace bvhf_test {

using bvhforge::Aabb;
using bvhforge::IdPair;
using bvhforge::Vec3;

// ---------------------------------------------------------------------------------------------
// Oracles

/// The overlap predicate exactly as documented, in float.
inline bool boxes_overlap(const Aabb& a, const Aabb& b, float margin) {
    const float gx = std::max(a.lo.x - b.hi.x, b.lo.x - a.hi.x);
    const float gy = std::max(a.lo.y - b.hi.y, b.lo.y - a.hi.y);
    const float gz = std::max(a.lo.z - b.hi.z, b.lo.z - a.hi.z);
    return gx <= margin && gy <= margin && gz <= margin;
}

/// Optional filter: true drops the pair (i, j).
using PairFilter = std::function<bool(uint32_t, uint32_t)>;

/// O(N^2) self overlaps: every i < j whose boxes overlap, sorted by (a, b).
inline std::vector<IdPair> brute_self_overlaps(const std::vector<Aabb>& boxes, float margin,
                                               const PairFilter& skip = {}) {
    std::vector<IdPair> out;
    const uint32_t n = static_cast<uint32_t>(boxes.size());
    for (uint32_t i = 0; i < n; ++i) {
        for (uint32_t j = i + 1; j < n; ++j) {
            if (boxes_overlap(boxes[i], boxes[j], margin) && !(skip && skip(i, j))) out.push_back({i, j});
        }
    }
    return out;  // generated in (a, b) order
}

/// O(Q N) query overlaps: (q, i) for every query q and box i that overlap, sorted by (a, b).
inline std::vector<IdPair> brute_query_overlaps(const std::vector<Aabb>& boxes, const std::vector<Aabb>& queries,
                                                float margin) {
    std::vector<IdPair> out;
    for (uint32_t q = 0; q < queries.size(); ++q) {
        for (uint32_t i = 0; i < boxes.size(); ++i) {
            if (boxes_overlap(queries[q], boxes[i], margin)) out.push_back({q, i});
        }
    }
    return out;
}

/// Sweep and prune on lo.x: exact like the brute force, fast enough for ~10^5 boxes. Boxes are
/// visited in lo.x order; box j after box i can only overlap it while fl(lo_j.x - hi_i.x) <=
/// margin, and that difference never decreases along the sweep, so stopping there loses nothing.
inline std::vector<IdPair> sweep_self_overlaps(const std::vector<Aabb>& boxes, float margin,
                                               const PairFilter& skip = {}) {
    std::vector<uint32_t> order(boxes.size());
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(),
                     [&](uint32_t x, uint32_t y) { return boxes[x].lo.x < boxes[y].lo.x; });
    std::vector<IdPair> out;
    for (size_t s = 0; s < order.size(); ++s) {
        const uint32_t i = order[s];
        for (size_t t = s + 1; t < order.size(); ++t) {
            const uint32_t j = order[t];
            if (boxes[j].lo.x - boxes[i].hi.x > margin) break;
            if (!boxes_overlap(boxes[i], boxes[j], margin)) continue;
            const IdPair p{std::min(i, j), std::max(i, j)};
            if (!(skip && skip(p.a, p.b))) out.push_back(p);
        }
    }
    std::sort(out.begin(), out.end());
    return out;
}

/// Box of triangle i: component-wise min and max of its three vertices.
inline std::vector<Aabb> triangle_boxes(const bvhforge::Mesh& mesh) {
    std::vector<Aabb> out;
    out.reserve(mesh.triangles.size());
    for (const auto& t : mesh.triangles) {
        const Vec3 &p = mesh.vertices[t.v0], &q = mesh.vertices[t.v1], &r = mesh.vertices[t.v2];
        out.push_back(Aabb{{std::min({p.x, q.x, r.x}), std::min({p.y, q.y, r.y}), std::min({p.z, q.z, r.z})},
                           {std::max({p.x, q.x, r.x}), std::max({p.y, q.y, r.y}), std::max({p.z, q.z, r.z})}});
    }
    return out;
}

/// True when triangles i and j of the mesh share a vertex position (==, not index equality).
inline bool share_vertex_position(const bvhforge::Mesh& mesh, uint32_t i, uint32_t j) {
    const auto& ti = mesh.triangles[i];
    const auto& tj = mesh.triangles[j];
    const uint32_t a[3] = {ti.v0, ti.v1, ti.v2}, b[3] = {tj.v0, tj.v1, tj.v2};
    for (uint32_t x : a) {
        for (uint32_t y : b) {
            const Vec3 &p = mesh.vertices[x], &q = mesh.vertices[y];
            if (p.x == q.x && p.y == q.y && p.z == q.z) return true;
        }
    }
    return false;
}

/// The filter of OverlapOptions::skip_shared_vertex for `mesh` (or none).
inline PairFilter shared_vertex_filter(const bvhforge::Mesh& mesh, bool on) {
    if (!on) return {};
    return [&mesh](uint32_t i, uint32_t j) { return share_vertex_position(mesh, i, j); };
}

// ---------------------------------------------------------------------------------------------
// Comparing results

inline std::string pair_text(const IdPair& p) {
    return "(" + std::to_string(p.a) + ", " + std::to_string(p.b) + ")";
}

/// Compares pair lists without dumping them: sizes, sortedness, the first differing index, and
/// the first pair missing from / extra in `got`.
inline ::testing::AssertionResult same_pairs(const std::vector<IdPair>& got, const std::vector<IdPair>& want) {
    if (got == want) return ::testing::AssertionSuccess();
    std::ostringstream s;
    s << got.size() << " pairs, expected " << want.size();
    size_t k = 0;
    while (k < got.size() && k < want.size() && got[k] == want[k]) ++k;
    s << "; first difference at index " << k << ": got "
      << (k < got.size() ? pair_text(got[k]) : std::string("<end>")) << ", expected "
      << (k < want.size() ? pair_text(want[k]) : std::string("<end>"));
    for (size_t i = 1; i < got.size(); ++i) {
        if (!(got[i - 1] < got[i])) {
            s << "; got is not strictly sorted at index " << i << " (" << pair_text(got[i - 1]) << " then "
              << pair_text(got[i]) << ")";
            break;
        }
    }
    std::vector<IdPair> g = got, w = want, missing, extra;
    std::sort(g.begin(), g.end());
    std::sort(w.begin(), w.end());
    std::set_difference(w.begin(), w.end(), g.begin(), g.end(), std::back_inserter(missing));
    std::set_difference(g.begin(), g.end(), w.begin(), w.end(), std::back_inserter(extra));
    s << "; " << missing.size() << " missing";
    if (!missing.empty()) s << " (first " << pair_text(missing.front()) << ")";
    s << ", " << extra.size() << " extra";
    if (!extra.empty()) s << " (first " << pair_text(extra.front()) << ")";
    return ::testing::AssertionFailure() << s.str();
}

/// A complete result holding exactly `want`.
inline ::testing::AssertionResult matches(const bvhforge::OverlapResult& r, const std::vector<IdPair>& want) {
    if (!r.complete) return ::testing::AssertionFailure() << "complete == false (total " << r.total << ")";
    if (r.total != r.pairs.size()) {
        return ::testing::AssertionFailure() << "total " << r.total << " != pairs.size() " << r.pairs.size();
    }
    return same_pairs(r.pairs, want);
}

/// Two results alike in every reported field but the timings.
inline ::testing::AssertionResult same_result(const bvhforge::OverlapResult& got, const bvhforge::OverlapResult& want) {
    if (got.complete != want.complete) {
        return ::testing::AssertionFailure() << "complete " << got.complete << " vs " << want.complete;
    }
    if (got.total != want.total) return ::testing::AssertionFailure() << "total " << got.total << " vs " << want.total;
    return same_pairs(got.pairs, want.pairs);
}

/// "lbvh-30", "hploc-63", "sah".
inline std::string builder_label(const bvhforge::BuildOptions& o) {
    if (o.builder == bvhforge::Builder::sah) return "sah";
    return std::string(o.builder == bvhforge::Builder::lbvh ? "lbvh" : "hploc") + "-" +
           std::to_string(static_cast<int>(o.morton));
}

// ---------------------------------------------------------------------------------------------
// Box corpora (deterministic)

inline Aabb box(Vec3 lo, Vec3 hi) { return Aabb{lo, hi}; }

/// n boxes with centres uniform in [origin, origin + extent]^3 and half-sizes drawn so that a box
/// overlaps about `overlaps_per_box` others: the per-axis overlap chance is ~4 h0 / extent.
inline std::vector<Aabb> uniform_boxes(uint32_t n, uint32_t seed, float overlaps_per_box = 10.0f,
                                       Vec3 origin = {0, 0, 0}, float extent = 1.0f) {
    const float h0 = extent * std::cbrt(overlaps_per_box / float(n)) / 4.0f;
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(0.0f, 1.0f), s(0.5f, 1.5f);
    std::vector<Aabb> out;
    out.reserve(n);
    for (uint32_t k = 0; k < n; ++k) {
        const Vec3 c{origin.x + extent * u(rng), origin.y + extent * u(rng), origin.z + extent * u(rng)};
        const Vec3 h{h0 * s(rng), h0 * s(rng), h0 * s(rng)};
        out.push_back(box({c.x - h.x, c.y - h.y, c.z - h.z}, {c.x + h.x, c.y + h.y, c.z + h.z}));
    }
    return out;
}

/// Three tight clusters of tiny boxes (many equal Morton codes) plus a few big boxes over them.
inline std::vector<Aabb> clustered_boxes(uint32_t n, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> jitter(-1e-3f, 1e-3f), s(0.5e-4f, 1.5e-4f);
    const Vec3 centres[3] = {{0.1f, 0.1f, 0.1f}, {0.9f, 0.5f, 0.2f}, {0.5f, 0.5f, 0.9f}};
    std::vector<Aabb> out;
    for (uint32_t k = 0; k < n; ++k) {
        const Vec3 c0 = centres[k % 3];
        const Vec3 c{c0.x + jitter(rng), c0.y + jitter(rng), c0.z + jitter(rng)};
        const float h = (k % 97 == 0) ? 0.2f : s(rng);
        out.push_back(box({c.x - h, c.y - h, c.z - h}, {c.x + h, c.y + h, c.z + h}));
    }
    return out;
}

inline std::vector<Aabb> identical_boxes(uint32_t n) {
    return std::vector<Aabb>(n, box({0.2f, 0.3f, 0.4f}, {0.6f, 0.7f, 0.9f}));
}

/// Each box strictly inside the previous one.
inline std::vector<Aabb> nested_boxes(uint32_t n) {
    std::vector<Aabb> out;
    const float d = 0.5f / float(n + 1);
    for (uint32_t k = 0; k < n; ++k) {
        const float e = float(k) * d;
        out.push_back(box({e, 2 + e, -1 + e}, {1 - e, 3 - e, 5 - e}));
    }
    return out;
}

/// Each box inside the previous one, all sharing the lo corner.
inline std::vector<Aabb> nested_sharing_corner(uint32_t n) {
    std::vector<Aabb> out;
    for (uint32_t k = 0; k < n; ++k) {
        const float e = 1.0f - float(k) / float(n);
        out.push_back(box({0, 0, 0}, {e, e, e}));
    }
    return out;
}

/// An n^3 grid of cells of side `cell` sharing faces: lo = (i, j, k) * cell, hi = lo + cell, every
/// coordinate computed as float(index) * cell so neighbours share it bit for bit.
inline std::vector<Aabb> face_grid(uint32_t n, float cell) {
    std::vector<Aabb> out;
    for (uint32_t i = 0; i < n; ++i) {
        for (uint32_t j = 0; j < n; ++j) {
            for (uint32_t k = 0; k < n; ++k) {
                out.push_back(box({float(i) * cell, float(j) * cell, float(k) * cell},
                                  {float(i + 1) * cell, float(j + 1) * cell, float(k + 1) * cell}));
            }
        }
    }
    return out;
}

/// Pairs of an n^3 face grid: cells within one step on every axis (faces, edges and corners touch).
inline uint64_t face_grid_pairs(uint64_t n) {
    const uint64_t per_axis = 3 * n - 2;  // ordered index pairs (a, b) with |a - b| <= 1
    return (per_axis * per_axis * per_axis - n * n * n) / 2;
}

/// Points, flat boxes (lo == hi on one axis) and segments (on two axes) on a lattice of eighths,
/// so many coincide or touch exactly.
inline std::vector<Aabb> zero_volume_boxes(uint32_t n, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_int_distribution<int> cell(0, 8), kind(0, 2), axis(0, 2);
    std::vector<Aabb> out;
    for (uint32_t k = 0; k < n; ++k) {
        const Vec3 p{float(cell(rng)) / 8, float(cell(rng)) / 8, float(cell(rng)) / 8};
        Vec3 hi = p;
        const int kd = kind(rng), ax = axis(rng);
        float* h[3] = {&hi.x, &hi.y, &hi.z};
        if (kd == 1) {  // flat: thickness zero along `ax`
            for (int a = 0; a < 3; ++a) if (a != ax) *h[a] += 0.125f;
        } else if (kd == 2) {  // segment along `ax`
            *h[ax] += 0.25f;
        }
        out.push_back(box(p, hi));
    }
    return out;
}

/// Boxes centred on the x axis, of mixed sizes (degenerate Morton order in y and z).
inline std::vector<Aabb> boxes_on_a_line(uint32_t n) {
    std::vector<Aabb> out;
    for (uint32_t k = 0; k < n; ++k) {
        const float x = float(k) / float(n), h = (k % 5 == 0) ? 0.05f : 0.002f;
        out.push_back(box({x - h, 0.5f - h, 0.5f - h}, {x + h, 0.5f + h, 0.5f + h}));
    }
    return out;
}

/// Mostly small boxes, every 37th large.
inline std::vector<Aabb> mixed_size_boxes(uint32_t n, uint32_t seed) {
    std::vector<Aabb> out = uniform_boxes(n, seed, 4.0f);
    for (uint32_t k = 0; k < n; k += 37) {
        const Vec3 c{(out[k].lo.x + out[k].hi.x) / 2, (out[k].lo.y + out[k].hi.y) / 2, (out[k].lo.z + out[k].hi.z) / 2};
        out[k] = box({c.x - 0.3f, c.y - 0.3f, c.z - 0.3f}, {c.x + 0.3f, c.y + 0.3f, c.z + 0.3f});
    }
    return out;
}

/// Every box twice.
inline std::vector<Aabb> duplicated_boxes(uint32_t n, uint32_t seed) {
    std::vector<Aabb> out = uniform_boxes(n, seed);
    const std::vector<Aabb> copy = out;
    out.insert(out.end(), copy.begin(), copy.end());
    return out;
}

struct NamedBoxes {
    std::string name;
    std::vector<Aabb> boxes;
};

/// The corpus every builder and both devices must answer exactly (<= 3000 boxes each, so the
/// O(N^2) oracle stays cheap).
inline std::vector<NamedBoxes> box_corpus() {
    std::vector<NamedBoxes> c;
    c.push_back({"uniform 3000", uniform_boxes(3000, 1)});
    c.push_back({"uniform 257", uniform_boxes(257, 2)});
    c.push_back({"clustered 2000", clustered_boxes(2000, 3)});
    c.push_back({"identical x300", identical_boxes(300)});
    c.push_back({"nested 200", nested_boxes(200)});
    c.push_back({"nested sharing a corner 100", nested_sharing_corner(100)});
    c.push_back({"unit face grid 10^3", face_grid(10, 1.0f)});
    c.push_back({"0.1 face grid 8^3", face_grid(8, 0.1f)});
    c.push_back({"zero volume 1500", zero_volume_boxes(1500, 4)});
    c.push_back({"one box", {box({0, 0, 0}, {1, 1, 1})}});
    c.push_back({"two overlapping", {box({0, 0, 0}, {1, 1, 1}), box({0.5f, 0.5f, 0.5f}, {1.5f, 1.5f, 1.5f})}});
    c.push_back({"two disjoint", {box({0, 0, 0}, {1, 1, 1}), box({2, 0, 0}, {3, 1, 1})}});
    c.push_back({"two disjoint on z only", {box({0, 0, 0}, {1, 1, 1}), box({0, 0, 1.5f}, {1, 1, 2})}});
    c.push_back({"two touching at a corner", {box({0, 0, 0}, {1, 1, 1}), box({1, 1, 1}, {2, 2, 2})}});
    c.push_back({"negative 1500", uniform_boxes(1500, 5, 10.0f, {-1000.5f, -3.0f, -7.0f}, 1.0f)});
    c.push_back({"huge 1500", uniform_boxes(1500, 6, 10.0f, {-1e30f, -1e30f, -1e30f}, 2e30f)});
    c.push_back({"line 1000", boxes_on_a_line(1000)});
    c.push_back({"mixed sizes 1500", mixed_size_boxes(1500, 7)});
    c.push_back({"duplicated 2x800", duplicated_boxes(800, 8)});
    return c;
}

/// Bounds of a set of boxes.
inline Aabb bounds_of(const std::vector<Aabb>& boxes) {
    const float inf = std::numeric_limits<float>::infinity();
    Aabb b{{inf, inf, inf}, {-inf, -inf, -inf}};
    for (const Aabb& x : boxes) {
        b.lo = {std::min(b.lo.x, x.lo.x), std::min(b.lo.y, x.lo.y), std::min(b.lo.z, x.lo.z)};
        b.hi = {std::max(b.hi.x, x.hi.x), std::max(b.hi.y, x.hi.y), std::max(b.hi.z, x.hi.z)};
    }
    return b;
}

/// Query boxes for a corpus: random boxes over its bounds (grown by 10%), every 10th a point at a
/// box's lo corner (touching it exactly), plus one copy of box 0, one covering all, one far away.
inline std::vector<Aabb> random_queries(const std::vector<Aabb>& boxes, uint32_t n, uint32_t seed) {
    const Aabb b = bounds_of(boxes);
    auto ext = [](float lo, float hi) { return hi > lo ? hi - lo : 1.0f; };
    const Vec3 e{ext(b.lo.x, b.hi.x), ext(b.lo.y, b.hi.y), ext(b.lo.z, b.hi.z)};
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-0.1f, 1.1f), s(0.0f, 0.05f);
    std::vector<Aabb> q;
    for (uint32_t k = 0; k < n; ++k) {
        if (k % 10 == 9) {
            const Vec3 p = boxes[rng() % boxes.size()].lo;
            q.push_back(box(p, p));
            continue;
        }
        const Vec3 c{b.lo.x + e.x * u(rng), b.lo.y + e.y * u(rng), b.lo.z + e.z * u(rng)};
        const Vec3 h{e.x * s(rng), e.y * s(rng), e.z * s(rng)};
        q.push_back(box({c.x - h.x, c.y - h.y, c.z - h.z}, {c.x + h.x, c.y + h.y, c.z + h.z}));
    }
    q.push_back(boxes[0]);
    q.push_back(b);
    q.push_back(box({b.hi.x + 10 * e.x, b.lo.y, b.lo.z}, {b.hi.x + 11 * e.x, b.hi.y, b.hi.z}));
    return q;
}

// ---------------------------------------------------------------------------------------------
// Meshes with shared vertices

/// A jittered height field of (n x n) cells, two triangles per cell (alternating diagonals), so
/// neighbouring triangles share vertex positions. `welded`: shared vertices are one index;
/// otherwise every triangle has its own copies (equal positions, different indices).
inline bvhforge::Mesh height_field(uint32_t n, uint32_t seed, bool welded) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> z(0.0f, 0.3f);
    std::vector<Vec3> grid;
    for (uint32_t i = 0; i <= n; ++i) {
        for (uint32_t j = 0; j <= n; ++j) grid.push_back({float(i) / float(n), float(j) / float(n), z(rng) / float(n)});
    }
    auto at = [&](uint32_t i, uint32_t j) { return i * (n + 1) + j; };
    bvhforge::Mesh m;
    m.name = welded ? "welded height field" : "unwelded height field";
    auto add = [&](uint32_t a, uint32_t b, uint32_t c) {
        if (welded) {
            m.triangles.push_back({a, b, c});
        } else {
            const uint32_t base = static_cast<uint32_t>(m.vertices.size());
            m.vertices.push_back(grid[a]);
            m.vertices.push_back(grid[b]);
            m.vertices.push_back(grid[c]);
            m.triangles.push_back({base, base + 1, base + 2});
        }
    };
    if (welded) m.vertices = grid;
    for (uint32_t i = 0; i < n; ++i) {
        for (uint32_t j = 0; j < n; ++j) {
            if ((i + j) % 2 == 0) {
                add(at(i, j), at(i + 1, j), at(i + 1, j + 1));
                add(at(i, j), at(i + 1, j + 1), at(i, j + 1));
            } else {
                add(at(i, j), at(i + 1, j), at(i, j + 1));
                add(at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            }
        }
    }
    return m;
}

}  // namespace bvhf_test
