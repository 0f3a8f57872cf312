// AABB-overlap queries on the CPU: the per-primitive walks of src/core/overlap.h over OpenMP
// threads, each thread collecting its pair keys, then one sort so the result does not depend on
// the schedule. Also box_mesh() (boxes as degenerate triangles) and the option checks.
#include <omp.h>

#include <atomic>
#include <cmath>
#include <new>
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

/// Pairs each thread stores before it publishes its count: the stored total can pass max_pairs by
/// at most this many per thread.
constexpr uint64_t kPublishEvery = 1024;

/// Runs `walk(index, emit)` for every index in [0, count) on all threads, emit(key) collecting
/// pair keys, and turns them, sorted, into the result. Memory is bounded up front: the threads
/// publish how many pairs they hold, and once the total passes max_pairs every thread stops, so no
/// more than max_pairs + threads * kPublishEvery pairs are ever stored; the result is then
/// incomplete with a total that is a lower bound (> max_pairs). Running out of memory throws
/// OutOfMemory on the caller's thread, naming the pairs held; nothing throws inside the region.
template <class Walk>
OverlapResult collect_pairs(int64_t count, const OverlapOptions& options, PhaseTimer& timer, std::vector<Phase>& phases,
                            Walk&& walk) {
    std::vector<std::vector<IdPair>> per_thread(static_cast<size_t>(omp_get_max_threads()));
    std::atomic<uint64_t> published{0};
    std::atomic<bool> over_limit{false}, overflow{false};
    cpu::FirstException first;
#pragma omp parallel if (count > cpu::kMinParallelWork / 16)
    {
        std::vector<IdPair>& pairs = per_thread[static_cast<size_t>(omp_get_thread_num())];
        uint64_t unpublished = 0;
        const auto publish = [&] {
            if (published.fetch_add(unpublished, std::memory_order_relaxed) + unpublished > options.max_pairs) {
                over_limit.store(true, std::memory_order_relaxed);
            }
            unpublished = 0;
        };
#pragma omp for schedule(dynamic, 256)
        for (int64_t i = 0; i < count; ++i) {
            if (over_limit.load(std::memory_order_relaxed)) continue;
            first.run([&] {
                const bool ok = walk(static_cast<uint32_t>(i), [&](uint64_t key) {
                    if (over_limit.load(std::memory_order_relaxed)) return;
                    pairs.push_back(IdPair{static_cast<uint32_t>(key >> 32), static_cast<uint32_t>(key)});
                    if (++unpublished == kPublishEvery) publish();
                });
                if (!ok) overflow.store(true, std::memory_order_relaxed);
            });
        }
        publish();
    }
    uint64_t held = 0;
    for (const auto& pairs : per_thread) held += pairs.size();
    try {
        first.rethrow_if_raised();
    } catch (const std::bad_alloc&) {
        throw OutOfMemory("overlap queries: out of host memory holding " + std::to_string(held) + " pairs (" +
                          std::to_string(held * sizeof(IdPair) >> 20) + " MiB); set max_pairs to bound the result");
    }
    if (overflow) throw Error("overlap queries: traversal stack overflow (the tree is deeper than its depth bound)");
    timer.end("pairs");
    OverlapResult result;
    result.total = held;
    if (over_limit || held > options.max_pairs) {
        result.complete = false;
        result.phases = std::move(phases);
        return result;
    }
    try {
        result.pairs.reserve(held);
        for (auto& pairs : per_thread) {
            result.pairs.insert(result.pairs.end(), pairs.begin(), pairs.end());
            std::vector<IdPair>().swap(pairs);
        }
        cpu::parallel_sort(result.pairs);
    } catch (const std::bad_alloc&) {
        throw OutOfMemory("overlap queries: out of host memory sorting " + std::to_string(held) + " pairs (" +
                          std::to_string(held * sizeof(IdPair) >> 20) + " MiB); set max_pairs to bound the result");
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
