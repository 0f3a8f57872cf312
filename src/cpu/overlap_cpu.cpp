// AABB-overlap queries on the CPU: the per-primitive walks of src/core/overlap.h over OpenMP
// threads, each thread collecting its pair keys, then one sort so the result does not depend on
// the schedule. Also box_mesh() (boxes as degenerate triangles) and the option checks.
#include <omp.h>

#include <cmath>
#include <string>
#include <vector>

#include "bvhforge/error.h"
#include "core/ingest.h"
#include "core/overlap.h"
#include "cpu/overlap_cpu.h"
#include "core/query.h"
#include "cpu/parallel.h"
#include "util/timer.h"

namespace bvhforge {

void check_boxes(const std::vector<Aabb>& boxes, const std::string& what) {
    for (size_t i = 0; i < boxes.size(); ++i) {
        const Aabb& b = boxes[i];
        const float c[6] = {b.lo.x, b.lo.y, b.lo.z, b.hi.x, b.hi.y, b.hi.z};
        for (float v : c) {
            if (!std::isfinite(v)) throw Error(what + ": box " + std::to_string(i) + " has a non-finite coordinate");
        }
        if (!(b.lo.x <= b.hi.x && b.lo.y <= b.hi.y && b.lo.z <= b.hi.z)) {
            throw Error(what + ": box " + std::to_string(i) + " is empty (lo > hi on an axis)");
        }
    }
}

Mesh box_mesh(const std::vector<Aabb>& boxes) {
    if (boxes.empty()) throw Error("box_mesh: no boxes");
    if (boxes.size() > kMaxTriangles) {
        throw Error("box_mesh: " + std::to_string(boxes.size()) + " boxes exceed the limit of " + std::to_string(kMaxTriangles));
    }
    check_boxes(boxes, "box_mesh");
    Mesh mesh;
    mesh.name = "boxes";
    mesh.vertices.resize(3 * boxes.size());
    mesh.triangles.resize(boxes.size());
    // Aabb is six floats: lo.x, lo.y, lo.z, hi.x, hi.y, hi.z, the row layout core::ingest_box reads.
    const core::Strided rows{reinterpret_cast<const char*>(boxes.data()), sizeof(Aabb), sizeof(float), ScalarType::float32};
    for (size_t i = 0; i < boxes.size(); ++i) core::ingest_box(rows, i, mesh.vertices.data(), mesh.triangles.data());
    return mesh;
}

void check_overlap_depth(uint32_t depth_bound) {
    if (depth_bound > core::kOverlapMaxDepth) {
        throw Error("overlap queries: the tree's depth " + std::to_string(depth_bound) + " exceeds the traversal stack of " +
                    std::to_string(core::kOverlapMaxDepth));
    }
}

void check_overlap_options(const OverlapOptions& options) {
    if (!std::isfinite(options.margin) || options.margin < 0.0f) {
        throw Error("overlap queries: the margin must be finite and >= 0, got " + std::to_string(options.margin));
    }
}

std::vector<uint64_t> query_offsets(const OverlapResult& result, size_t queries) {
    std::vector<uint64_t> offsets(queries + 1, 0);
    for (const IdPair& p : result.pairs) {
        if (p.a >= queries) throw Error("query_offsets: pair names query " + std::to_string(p.a) + " of " + std::to_string(queries));
        ++offsets[p.a + 1];
    }
    for (size_t q = 0; q < queries; ++q) offsets[q + 1] += offsets[q];
    return offsets;
}

namespace {

/// The depth check every overlap traversal makes before it runs (on both devices).
void require_traversable(const Bvh& bvh) {
    if (bvh.nodes.empty() || bvh.trace.empty()) throw Error("overlap queries: the tree is empty");
    check_overlap_depth(bvh.depth_bound);
}

/// Runs `walk(index, emit)` for every index in [0, count) on all threads, emit(key) collecting
/// pair keys, and turns the sorted keys into the result (or only the count over max_pairs).
template <class Walk>
OverlapResult collect_pairs(int64_t count, const OverlapOptions& options, PhaseTimer& timer, std::vector<Phase>& phases,
                            Walk&& walk) {
    std::vector<std::vector<uint64_t>> per_thread(static_cast<size_t>(omp_get_max_threads()));
    bool overflow = false;
#pragma omp parallel if (count > cpu::kMinParallelWork / 16)
    {
        std::vector<uint64_t>& keys = per_thread[static_cast<size_t>(omp_get_thread_num())];
#pragma omp for schedule(dynamic, 256) reduction(|| : overflow)
        for (int64_t i = 0; i < count; ++i) {
            if (!walk(static_cast<uint32_t>(i), [&](uint64_t key) { keys.push_back(key); })) overflow = true;
        }
    }
    if (overflow) throw Error("overlap queries: traversal stack overflow (the tree is deeper than its depth bound)");
    timer.end("pairs");
    OverlapResult result;
    for (const auto& keys : per_thread) result.total += keys.size();
    if (result.total > options.max_pairs) {
        result.complete = false;
        result.phases = std::move(phases);
        return result;
    }
    std::vector<uint64_t> all;
    all.reserve(result.total);
    for (auto& keys : per_thread) {
        all.insert(all.end(), keys.begin(), keys.end());
        std::vector<uint64_t>().swap(keys);
    }
    cpu::parallel_sort(all);
    result.pairs.resize(all.size());
    for (size_t k = 0; k < all.size(); ++k) {
        result.pairs[k] = IdPair{static_cast<uint32_t>(all[k] >> 32), static_cast<uint32_t>(all[k])};
    }
    timer.end("sort");
    result.phases = std::move(phases);
    return result;
}

constexpr int kOverlapStack = core::kOverlapMaxDepth;

}  // namespace

OverlapResult self_overlaps_cpu(const Bvh& bvh, const OverlapOptions& options) {
    check_overlap_options(options);
    require_traversable(bvh);
    std::vector<Phase> phases;
    PhaseTimer timer(phases);
    const uint32_t n = bvh.num_prims();
    std::vector<uint32_t> parent(bvh.nodes.size(), 0), slot_leaf(n, 0);
    for (size_t k = 0; k < bvh.nodes.size(); ++k) {
        core::record_topology(bvh.nodes.data(), static_cast<uint32_t>(k), parent.data(), slot_leaf.data());
    }
    timer.end("topology");
    const core::OverlapTopology tree{bvh.nodes.data(), bvh.trace.data(), bvh.triangles.data(), parent.data(),
                                     slot_leaf.data()};
    const PackedTriangle* tris = bvh.triangles.data();
    return collect_pairs(n, options, timer, phases, [&](uint32_t s, auto&& out) {
        const PackedTriangle& mine = tris[s];
        return core::self_overlaps_of_slot<kOverlapStack>(tree, s, mine, options.margin, [&](const PackedTriangle& other) {
            if (options.skip_shared_vertex && core::share_vertex(mine, other)) return;
            out(core::self_pair_key(mine.id, other.id));
        });
    });
}

OverlapResult query_overlaps_cpu(const Bvh& bvh, const std::vector<Aabb>& queries, const OverlapOptions& options) {
    check_overlap_options(options);
    require_traversable(bvh);
    if (queries.size() > 0xFFFFFFFFull) throw Error("query_overlaps: more than 2^32 - 1 queries");
    check_boxes(queries, "query_overlaps");
    std::vector<Phase> phases;
    PhaseTimer timer(phases);
    const PackedTriangle* tris = bvh.triangles.data();
    return collect_pairs(static_cast<int64_t>(queries.size()), options, timer, phases, [&](uint32_t q, auto&& out) {
        // The root is always a trace node (a one-leaf tree's root holds the leaf and an empty child).
        return core::overlap_subtree<kOverlapStack>(bvh.trace.data(), tris, 0, 0, queries[q], options.margin,
                                                    [&](const PackedTriangle& p) { out(core::query_pair_key(q, p.id)); });
    });
}

}  // namespace bvhforge
