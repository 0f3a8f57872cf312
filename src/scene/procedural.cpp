// The embedded procedural scene: a columned hall (nave, aisles, arcades, clerestory, coffered
// barrel vault, dais and stair) furnished with detailed objects, sized to a triangle target.
//
// Plan, then write:
//  1. Architecture: the largest quality q whose hall stays within kArchShare of the target
//     (binary search; counts come from the generators themselves, see procedural_geom.h).
//  2. Detail objects: a hero statue, a tree, a spiral stair, benches, and n scattered objects
//     (n grows with the budget) in free zones of the floor and the dais. Objects are admitted in
//     priority order while their minimal meshes fit; the remaining budget is then shared by
//     weight, object by object, each taking the resolution level closest to its share and
//     passing its error on to the next. The last object is a torus knot whose tessellation is
//     continuous, so the total lands within a few triangles of the target.
//  3. Every part is counted, given an offset, and written in parallel into its own range, so
//     the mesh is identical whatever the thread count.
#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <vector>

#include "bvhforge/error.h"
#include "bvhforge/tools/scene.h"
#include "scene/procedural_parts.h"

namespace bvhforge {

using namespace procedural;
using namespace procedural::hall;

PartCount procedural::count_part(const Part& p) {
    Counter c;
    emit_part(c, p);
    return {c.nv, c.nt};
}

namespace {

constexpr double kArchShare = 0.3;      ///< architecture's share of the target
constexpr double kAdmitShare = 0.7;     ///< minimal meshes of admitted objects stay below this
constexpr uint64_t kMinTarget = 1000;

std::vector<Part> architecture_parts(const ArchLevel* L) {
    std::vector<Part> parts;
    auto add = [&](PartKind kind, int i0 = 0, int i1 = 0) {
        Part p;
        p.kind = kind;
        p.i0 = i0;
        p.i1 = i1;
        p.arch = L;
        parts.push_back(p);
    };
    add(PartKind::floor_base);
    if (L->tiles_x) {
        const int rows = 2 * L->tiles_x, chunk = 8;
        for (int r = 0; r < rows; r += chunk) add(PartKind::tiles, r, std::min(rows, r + chunk));
    }
    for (int c = 0; c < 14; ++c) add(PartKind::column, c);
    add(PartKind::pilasters);
    for (int side = 0; side < 2; ++side)
        for (int k = 0; k < kBays; ++k) add(PartKind::arcade_bay, side, k);
    for (int side = 0; side < 2; ++side) add(PartKind::aisle_ceiling, side);
    for (int side = 0; side < 2; ++side) add(PartKind::outer_wall, side);
    for (int end = 0; end < 2; ++end) add(PartKind::end_wall, end);
    for (int k = 0; k < kBays; ++k) add(PartKind::vault_bay, k);
    add(PartKind::ribs);
    add(PartKind::mouldings);
    add(PartKind::dais);
    add(PartKind::balustrade);
    add(PartKind::tracery);
    return parts;
}

uint64_t triangles_of(const std::vector<Part>& parts) {
    uint64_t n = 0;
    for (const Part& p : parts) n += count_part(p).nt;
    return n;
}

// ---------------------------------------------------------------------------------------------
// Detail objects.

enum class Scaling { capped, scalable, flexible };

struct Candidate {
    Part part;
    double weight = 1;
    Scaling scaling = Scaling::scalable;
    int64_t max_level = 0;
};

Candidate make_candidate(PartKind kind, uint64_t seed, D3 pos, double yaw, double size) {
    Candidate c;
    c.part.kind = kind;
    c.part.seed = seed;
    c.part.pos = pos;
    c.part.yaw = yaw;
    c.part.size = size;
    switch (kind) {
        case PartKind::hero: c.weight = 8.0, c.max_level = 3000; break;
        case PartKind::statue: c.weight = 1.3, c.max_level = 3000; break;
        case PartKind::spheres: c.weight = 1.0, c.max_level = 1500; break;
        case PartKind::tree: c.weight = size > 1.0 ? 3.0 : 1.2, c.max_level = 60; break;
        case PartKind::spiral_stair: c.weight = 2.5, c.max_level = 40; break;
        case PartKind::crates: c.weight = 0.3, c.max_level = 2, c.scaling = Scaling::capped; break;
        case PartKind::bench: c.weight = 0.25, c.max_level = 1, c.scaling = Scaling::capped; break;
        case PartKind::torus: c.weight = 0.8, c.max_level = int64_t(1) << 40, c.scaling = Scaling::flexible; break;
        case PartKind::vase: c.weight = 0.7, c.max_level = int64_t(1) << 40, c.scaling = Scaling::flexible; break;
        case PartKind::knot: c.weight = 1.0, c.max_level = int64_t(1) << 40, c.scaling = Scaling::flexible; break;
        default: break;
    }
    return c;
}

uint64_t triangles_at(Part p, int64_t level) {
    p.level = level;
    return count_part(p).nt;
}

/// The level whose triangle count is closest to `budget` (counts grow with the level).
int64_t best_level(const Candidate& c, double budget) {
    if (budget <= static_cast<double>(triangles_at(c.part, 0))) return 0;
    int64_t lo = 0, hi = 1;
    while (hi < c.max_level && static_cast<double>(triangles_at(c.part, hi)) < budget) {
        lo = hi;
        hi = std::min(c.max_level, hi * 2);
    }
    // Invariant: count(lo) < budget; find the smallest level in (lo, hi] reaching it.
    while (hi - lo > 1) {
        const int64_t mid = lo + (hi - lo) / 2;
        if (static_cast<double>(triangles_at(c.part, mid)) < budget) lo = mid;
        else hi = mid;
    }
    const double below = budget - static_cast<double>(triangles_at(c.part, lo));
    const double above = static_cast<double>(triangles_at(c.part, hi)) - budget;
    return above <= below ? hi : lo;
}

struct Zone {
    double x0, x1, z0, z1, y;
    double max_radius;  ///< objects by the entrance stay below eye level
};

/// Free floor where scattered objects may stand: both aisles, both sides of the nave by the
/// entrance, and the dais beside the hero statue.
constexpr Zone kZones[] = {
    {-7.5, -5.15, -15.5, 11.8, 0.0, 0.75},        {5.15, 7.5, -15.5, 12.2, 0.0, 0.75},
    {-3.8, -1.4, -13.0, -9.0, 0.0, 0.42},         {1.4, 3.8, -13.0, -9.0, 0.0, 0.42},
    {-3.5, -1.25, 13.15, 15.7, kDaisH, 0.55},     {1.25, 3.5, 13.15, 15.7, kDaisH, 0.55},
};

struct Spot {
    D3 pos;
    double radius;
};

/// n spots, one per cell of a grid laid over the zones, cells chosen in random order.
std::vector<Spot> scatter_spots(int n, Rng& rng) {
    double area = 0;
    for (const Zone& z : kZones) area += (z.x1 - z.x0) * (z.z1 - z.z0);
    double c = std::sqrt(area / n);
    struct Cell {
        int zone, ix, iz, nx, nz;
    };
    std::vector<Cell> cells;
    for (;;) {
        cells.clear();
        for (int k = 0; k < static_cast<int>(std::size(kZones)); ++k) {
            const Zone& z = kZones[k];
            const int nx = std::max(1, static_cast<int>(std::floor((z.x1 - z.x0) / c)));
            const int nz = std::max(1, static_cast<int>(std::floor((z.z1 - z.z0) / c)));
            for (int iz = 0; iz < nz; ++iz)
                for (int ix = 0; ix < nx; ++ix) cells.push_back({k, ix, iz, nx, nz});
        }
        if (static_cast<int>(cells.size()) >= n) break;
        c *= 0.95;
    }
    for (size_t i = cells.size(); i > 1; --i) std::swap(cells[i - 1], cells[rng.below(static_cast<uint32_t>(i))]);
    std::vector<Spot> spots;
    for (int i = 0; i < n; ++i) {
        const Cell& cell = cells[i];
        const Zone& z = kZones[cell.zone];
        const double cw = (z.x1 - z.x0) / cell.nx, cl = (z.z1 - z.z0) / cell.nz;
        const double r = std::fmin(z.max_radius, 0.42 * std::fmin(cw, cl));
        const double jx = (0.5 * cw - r) * 0.8 * rng.range(-1, 1), jz = (0.5 * cl - r) * 0.8 * rng.range(-1, 1);
        spots.push_back({{z.x0 + (cell.ix + 0.5) * cw + jx, z.y, z.z0 + (cell.iz + 0.5) * cl + jz}, r});
    }
    return spots;
}

PartKind random_scatter_kind(Rng& rng) {
    const double u = rng.uniform();
    if (u < 0.26) return PartKind::statue;
    if (u < 0.38) return PartKind::torus;
    if (u < 0.52) return PartKind::knot;
    if (u < 0.66) return PartKind::crates;
    if (u < 0.82) return PartKind::vase;
    if (u < 0.90) return PartKind::spheres;
    return PartKind::tree;
}

/// Detail objects for a budget of `budget` triangles, with their levels chosen.
std::vector<Part> detail_parts(uint64_t budget, uint32_t seed) {
    const uint64_t base = hash_combine(0x5CE7E5EEDull, seed);
    Rng rng(base);
    const double R = static_cast<double>(budget);
    const int n = static_cast<int>(std::clamp(std::floor(0.08 * std::sqrt(R) + 0.5), 1.0, 400.0));
    const std::vector<Spot> spots = scatter_spots(n, rng);
    std::vector<Candidate> scatter;
    for (int i = 0; i < n; ++i) {
        const PartKind kind = i == 0 ? PartKind::knot : random_scatter_kind(rng);
        scatter.push_back(make_candidate(kind, hash_combine(base, 1000 + i), spots[i].pos, rng.range(0, 2 * kPi), spots[i].radius));
    }
    // Priority order.
    std::vector<Candidate> order;
    order.push_back(make_candidate(PartKind::hero, hash_combine(base, 1), {0, kDaisH, 14.3}, rng.range(-0.3, 0.3), 1.0));
    for (int i = 0; i < std::min(n, 4); ++i) order.push_back(scatter[i]);
    order.push_back(make_candidate(PartKind::tree, hash_combine(base, 2), {-6.35, 0, 13.7}, rng.range(0, 2 * kPi), 1.1));
    order.push_back(make_candidate(PartKind::spiral_stair, hash_combine(base, 3), {6.35, 0, 13.75}, rng.range(0, 2 * kPi), 1.2));
    for (int row = 0; row < 13; ++row)
        for (int side = -1; side <= 1; side += 2)
            order.push_back(make_candidate(PartKind::bench, 0, {side * 2.3, 0, -7.6 + 1.15 * row}, 0, 1.4));
    for (int i = 4; i < n; ++i) order.push_back(scatter[i]);

    // Admission: minimal meshes must leave room to spare.
    std::vector<Candidate> active;
    double minimal = 0;
    for (size_t k = 0; k < order.size(); ++k) {
        const double m = static_cast<double>(triangles_at(order[k].part, 0));
        const bool essential = k <= 1;  // the hero and the closing knot
        if (minimal + m <= (essential ? R : kAdmitShare * R)) {
            active.push_back(order[k]);
            minimal += m;
        }
    }
    // Budget order: capped objects first, then scalable, then flexible; the knot (scatter 0,
    // flexible) last of all, to absorb the remainder.
    std::vector<Candidate> ordered;
    for (Scaling s : {Scaling::capped, Scaling::scalable, Scaling::flexible})
        for (size_t k = 0; k < active.size(); ++k)
            if (active[k].scaling == s && !(k == 1 && active[k].part.kind == PartKind::knot)) ordered.push_back(active[k]);
    if (active.size() > 1 && active[1].part.kind == PartKind::knot) ordered.push_back(active[1]);

    // Each object's share never eats into the minimal meshes of the objects after it.
    std::vector<double> later_minimum(ordered.size() + 1, 0.0);
    for (size_t k = ordered.size(); k-- > 0;)
        later_minimum[k] = later_minimum[k + 1] + static_cast<double>(triangles_at(ordered[k].part, 0));
    double remaining = R, weight = 0;
    for (const Candidate& c : ordered) weight += c.weight;
    std::vector<Part> parts;
    for (size_t k = 0; k < ordered.size(); ++k) {
        const Candidate& c = ordered[k];
        double share = k + 1 == ordered.size() ? remaining : remaining * c.weight / weight;
        share = std::min(share, remaining - later_minimum[k + 1]);
        Part p = c.part;
        p.level = best_level(c, share);
        if (k + 1 < ordered.size() && p.level > 0 &&
            static_cast<double>(triangles_at(p, p.level)) > remaining - later_minimum[k + 1]) {
            --p.level;  // rounding up would starve the objects after it
        }
        remaining -= static_cast<double>(triangles_at(p, p.level));
        weight -= c.weight;
        parts.push_back(p);
    }
    return parts;
}

}  // namespace

ScenePlan procedural::plan_procedural_scene(const ProceduralOptions& options) {
    if (options.triangles > kMaxTriangles) {
        throw Error("procedural: " + std::to_string(options.triangles) + " triangles exceed the limit of " +
                    std::to_string(kMaxTriangles));
    }
    ScenePlan plan;
    plan.target = std::max(options.triangles, kMinTarget);

    // 1. Architecture quality: the largest q within the architecture's share.
    const double arch_target = kArchShare * static_cast<double>(plan.target);
    auto arch_count = [&](double q) {
        const ArchLevel L = arch_level(q);
        return static_cast<double>(triangles_of(architecture_parts(&L)));
    };
    double lo = 0.25, hi = 256.0;
    if (arch_count(lo) <= arch_target) {
        for (int it = 0; it < 40; ++it) {
            const double mid = std::sqrt(lo * hi);
            if (arch_count(mid) <= arch_target) lo = mid;
            else hi = mid;
        }
    }
    plan.level = std::make_unique<ArchLevel>(arch_level(lo));
    plan.parts = architecture_parts(plan.level.get());
    const uint64_t arch_tris = triangles_of(plan.parts);

    // 2. Detail objects.
    if (plan.target > arch_tris) {
        for (Part& p : detail_parts(plan.target - arch_tris, options.seed)) plan.parts.push_back(p);
    }
    return plan;
}

Scene make_procedural_scene(const ProceduralOptions& options) {
    const ScenePlan plan = plan_procedural_scene(options);
    const std::vector<Part>& parts = plan.parts;

    // 3. Offsets, then parallel writing.
    const size_t np = parts.size();
    std::vector<PartCount> counts(np);
    std::vector<uint64_t> voff(np + 1, 0), toff(np + 1, 0);
    for (size_t i = 0; i < np; ++i) {
        counts[i] = count_part(parts[i]);
        voff[i + 1] = voff[i] + counts[i].nv;
        toff[i + 1] = toff[i] + counts[i].nt;
    }
    if (voff[np] > 0xFFFFFFFFull) throw Error("procedural: too many vertices for 32-bit indices");
    Scene scene;
    scene.mesh.vertices.resize(voff[np]);
    scene.mesh.triangles.resize(toff[np]);
    std::vector<size_t> by_size(np);
    std::iota(by_size.begin(), by_size.end(), size_t(0));
    std::stable_sort(by_size.begin(), by_size.end(), [&](size_t a, size_t b) { return counts[a].nt > counts[b].nt; });
    int mismatches = 0;
#pragma omp parallel for schedule(dynamic, 1) reduction(+ : mismatches)
    for (long k = 0; k < static_cast<long>(np); ++k) {
        const size_t i = by_size[static_cast<size_t>(k)];
        Writer w;
        w.out_v = scene.mesh.vertices.data() + voff[i];
        w.out_t = scene.mesh.triangles.data() + toff[i];
        w.vbase = static_cast<uint32_t>(voff[i]);
        w.cap_v = counts[i].nv;
        w.cap_t = counts[i].nt;
        emit_part(w, parts[i]);
        if (w.nv != counts[i].nv || w.nt != counts[i].nt) ++mismatches;
    }
    if (mismatches) throw Error("procedural: internal error, a part wrote other counts than it planned");

    // Looking down the nave from just inside the entrance, a little above head height.
    LookAt view;
    view.eye = Vec3{-0.3f, 2.3f, -15.2f};
    view.target = Vec3{0.3f, 5.6f, 12.0f};
    view.up = Vec3{0, 1, 0};
    view.vfov_deg = 62.0f;
    scene.suggested_view = view;
    return scene;
}

}  // namespace bvhforge
