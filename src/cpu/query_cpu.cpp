// CPU ray queries: one OpenMP loop over the batch around the shared per-ray steps.
#include "cpu/query_cpu.h"

#include <atomic>
#include <string>

#include "accel/backend.h"
#include "bvhforge/error.h"
#include "core/dispatch.h"
#include "core/ray_batch.h"
#include "cpu/parallel.h"
#include "cpu/id_order.h"
#include "cpu/simd8.h"

namespace bvhforge {
namespace {

/// Runs ray(query, i, status) for i in [0, count) on all threads, `grain` at a time; a traversal
/// stack overflow (never on a tree within its depth bound) becomes an Error naming the call.
template <class Query, class PerRay>
void for_each_ray(const char* what, const Query& query, uint64_t count, PerRay&& ray, int64_t grain = 256) {
    std::atomic<bool> overflow{false};
    cpu::parallel_for_dynamic(static_cast<int64_t>(count), grain, [&](int64_t i) {
        core::TraversalStatus status;
        ray(query, static_cast<uint64_t>(i), status);
        if (status.stack_overflow) overflow = true;
    });
    if (overflow) throw Error(std::string(what) + ": traversal stack overflow (tree deeper than its bound)");
}

/// for_each_ray over blocks: block(query, first, n, status) for the batch's rays in blocks of
/// n <= Simd8MakeRays::kRays, so that a block's rays are set up together (RayBlock); 256 rays a
/// grain, as for_each_ray.
template <class Query, class PerBlock>
void for_each_ray_block(const char* what, const Query& query, uint64_t count, PerBlock&& block) {
    constexpr uint32_t kRays = cpu::Simd8MakeRays::kRays;
    for_each_ray(
        what, query, (count + kRays - 1) / kRays,
        [&](const Query& q, uint64_t b, core::TraversalStatus& status) {
            const uint64_t first = b * kRays;
            block(q, first, static_cast<uint32_t>(count - first < kRays ? count - first : kRays), status);
        },
        256 / kRays);
}

/// Rays first .. first + n - 1 of the batch loaded, and their traversal data (core::make_ray_data)
/// made in SIMD lanes.
struct RayBlock {
    Ray rays[cpu::Simd8MakeRays::kRays];
    core::RayData data[cpu::Simd8MakeRays::kRays];
    RayBlock(const core::RaySource& src, uint64_t first, uint32_t n) {
        for (uint32_t a = 0; a < n; ++a) rays[a] = core::load_ray(src, first + a);
        cpu::Simd8MakeRays{}(rays, n, data);
    }
};

}  // namespace

void closest_hit_cpu(const Bvh& bvh, const RayBatch& rays, const HitOutputs& out, TriangleTest test) {
    const core::RaySource src = detail::ray_source(rays);
    const core::HitSink sink = detail::hit_sink(out);
    cpu::with_host_query(bvh, test, [&](auto query) {
        for_each_ray_block("closest_hit", query, rays.origins.rows,
                           [&](const auto& q, uint64_t first, uint32_t n, core::TraversalStatus& st) {
                               const RayBlock block(src, first, n);
                               for (uint32_t a = 0; a < n; ++a) {  // core::closest_hit_of_ray
                                   Hit h{0.0f, 0.0f, 0.0f, kNoHit};
                                   if (core::ray_is_traceable(block.rays[a])) h = q.closest(block.data[a], st).hit;
                                   core::store_hit(sink, first + a, h);
                               }
                           });
    });
}

void any_hit_cpu(const Bvh& bvh, const RayBatch& rays, const MutableArrayView& occluded, TriangleTest test,
                 const std::optional<ArrayView>& ignore) {
    const core::RaySource src = detail::ray_source(rays);
    const core::StridedOut occ = detail::strided(occluded);
    const core::Strided skip = detail::strided(ignore);
    cpu::with_host_query(bvh, test, [&](auto query) {
        for_each_ray_block("any_hit", query, rays.origins.rows,
                           [&](const auto& q, uint64_t first, uint32_t n, core::TraversalStatus& st) {
                               const RayBlock block(src, first, n);
                               for (uint32_t a = 0; a < n; ++a) {  // core::any_hit_of_ray
                                   const uint64_t i = first + a;
                                   core::store_flag(occ, i, core::ray_is_traceable(block.rays[a]) &&
                                                                q.occluded(block.data[a], core::ignored_id(skip, i), st));
                               }
                           });
    });
}

uint64_t all_hits_cpu(const Bvh& bvh, const std::vector<PackedTriangle>* id_order, const RayBatch& rays,
                      const AllHitsOutputs& out, TriangleTest test) {
    const core::RaySource src = detail::ray_source(rays);
    const core::AllHitsSink sink = detail::all_hits_sink(out);
    std::atomic<uint64_t> more{0};
    const auto run = [&](auto query) {
        for_each_ray("all_hits", query, rays.origins.rows, [&](const auto& q, uint64_t i, core::TraversalStatus& st) {
            if (core::all_hits_of_ray(q, src, sink, i, st)) more.fetch_add(1, std::memory_order_relaxed);
        });
    };
    if (id_order) core::with_brute_force_query(id_order->data(), static_cast<uint32_t>(id_order->size()), test, run);
    else cpu::with_host_query(bvh, test, run);
    return more.load();
}

void closest_point_cpu(const Bvh& bvh, const std::vector<PackedTriangle>* id_order,
                       const std::vector<core::TrianglePseudoNormals>* normals, const ArrayView& points,
                       const PointOutputs& out, const PointQueryOptions& options) {
    const core::Strided src = detail::strided(points);
    const core::PointSink sink = detail::point_sink(out);
    const float max_dist2 = core::fmul(options.max_distance, options.max_distance);
    const core::SignRule sign = detail::sign_rule(options.sign);
    const core::TrianglePseudoNormals* table = normals ? normals->data() : nullptr;
    const uint32_t triangles = id_order ? static_cast<uint32_t>(id_order->size()) : 0u;
    const core::BvhQuery<128, core::TestKind::watertight> rays{bvh.trace.data(), bvh.triangles.data()};
    const core::BruteForceQuery<core::TestKind::watertight> brute{id_order ? id_order->data() : nullptr, triangles};
    std::atomic<bool> overflow{false};
    cpu::parallel_for_dynamic(static_cast<int64_t>(points.rows), 256, [&](int64_t i) {
        core::TraversalStatus status;
        core::closest_point_of_point(
            src, sink, static_cast<uint64_t>(i), max_dist2, sign != core::SignRule::none,
            [&](Vec3 p) {
                if (id_order) return core::closest_point_brute_force(id_order->data(), triangles, p, max_dist2);
                return core::closest_point_bvh2<128>(bvh.trace.data(), bvh.triangles.data(), p, max_dist2, status);
            },
            [&](Vec3 p, const core::ClosestPoint& c) {
                return id_order ? core::inside_by_rule(sign, brute, table, p, c, status)
                                : core::inside_by_rule(sign, rays, table, p, c, status);
            });
        if (status.stack_overflow) overflow = true;
    });
    if (overflow) throw Error("closest_point: traversal stack overflow (tree deeper than its bound)");
}

void instance_closest_hit_cpu(const core::InstanceView& view, const RayBatch& rays, const HitOutputs& out,
                              const std::optional<MutableArrayView>& instance, const QueryOptions& options) {
    const core::RaySource src = detail::ray_source(rays);
    const core::HitSink sink = detail::hit_sink(out);
    const core::StridedOut ids = instance ? detail::strided(*instance) : core::StridedOut{};
    core::with_instance_query(view, options.test, options.brute_force, [&](auto query) {
        for_each_ray("instances: closest_hit", query, rays.origins.rows, [&](const auto& q, uint64_t i, core::TraversalStatus& st) {
            core::closest_instance_hit_of_ray(q, src, sink, ids, i, st);
        });
    });
}

void instance_any_hit_cpu(const core::InstanceView& view, const RayBatch& rays, const MutableArrayView& occluded,
                          const QueryOptions& options) {
    const core::RaySource src = detail::ray_source(rays);
    const core::StridedOut occ = detail::strided(occluded);
    core::with_instance_query(view, options.test, options.brute_force, [&](auto query) {
        for_each_ray("instances: any_hit", query, rays.origins.rows, [&](const auto& q, uint64_t i, core::TraversalStatus& st) {
            core::any_instance_hit_of_ray(q, src, occ, i, st);
        });
    });
}

void instance_closest_point_cpu(const core::InstanceView& view, const ArrayView& points, const PointOutputs& out,
                                const std::optional<MutableArrayView>& instance, const PointQueryOptions& options) {
    const core::Strided src = detail::strided(points);
    const core::PointSink sink = detail::point_sink(out);
    const core::StridedOut ids = instance ? detail::strided(*instance) : core::StridedOut{};
    const float max_dist2 = core::fmul(options.max_distance, options.max_distance);
    core::with_instance_query(view, TriangleTest::watertight, options.brute_force, [&](auto query) {
        for_each_ray("instances: closest_point", query, points.rows, [&](const auto& q, uint64_t i, core::TraversalStatus& st) {
            core::closest_instance_point_of_point(q, src, sink, ids, i, max_dist2, st);
        });
    });
}

void closest_hit_brute_force_cpu(const std::vector<PackedTriangle>& id_order, const RayBatch& rays, const HitOutputs& out,
                                 TriangleTest test) {
    const core::RaySource src = detail::ray_source(rays);
    const core::HitSink sink = detail::hit_sink(out);
    core::with_brute_force_query(id_order.data(), static_cast<uint32_t>(id_order.size()), test, [&](auto query) {
        for_each_ray("closest_hit", query, rays.origins.rows, [&](const auto& q, uint64_t i, core::TraversalStatus& st) {
            core::closest_hit_of_ray(q, src, sink, i, st);
        });
    });
}

void any_hit_brute_force_cpu(const std::vector<PackedTriangle>& id_order, const RayBatch& rays,
                             const MutableArrayView& occluded, TriangleTest test, const std::optional<ArrayView>& ignore) {
    const core::RaySource src = detail::ray_source(rays);
    const core::StridedOut occ = detail::strided(occluded);
    const core::Strided skip = detail::strided(ignore);
    core::with_brute_force_query(id_order.data(), static_cast<uint32_t>(id_order.size()), test, [&](auto query) {
        for_each_ray("any_hit", query, rays.origins.rows, [&](const auto& q, uint64_t i, core::TraversalStatus& st) {
            core::any_hit_of_ray(q, src, occ, skip, i, st);
        });
    });
}

namespace {

void check_sizes(size_t rays, size_t out, const char* what) {
    if (rays != out) {
        throw Error(std::string(what) + ": " + std::to_string(rays) + " rays but room for " + std::to_string(out) + " results");
    }
}

std::optional<ArrayView> ignore_view(std::span<const uint32_t> ignore) {
    if (ignore.empty()) return std::nullopt;
    return host_view(ignore.data(), ignore.size());
}

}  // namespace

void closest_hit_cpu(const Bvh& bvh, std::span<const Ray> rays, std::span<Hit> hits, TriangleTest test) {
    check_sizes(rays.size(), hits.size(), "closest_hit_cpu");
    closest_hit_cpu(bvh, ray_batch(rays), hit_outputs(hits), test);
}

void any_hit_cpu(const Bvh& bvh, std::span<const Ray> rays, std::span<uint8_t> occluded, TriangleTest test,
                 std::span<const uint32_t> ignore) {
    check_sizes(rays.size(), occluded.size(), "any_hit_cpu");
    if (!ignore.empty()) check_sizes(rays.size(), ignore.size(), "any_hit_cpu ignore list");
    any_hit_cpu(bvh, ray_batch(rays), host_view(occluded.data(), occluded.size()), test, ignore_view(ignore));
}

void closest_hit_brute_force_cpu(const Mesh& mesh, std::span<const Ray> rays, std::span<Hit> hits, TriangleTest test) {
    check_sizes(rays.size(), hits.size(), "closest_hit_brute_force_cpu");
    closest_hit_brute_force_cpu(cpu::pack_in_id_order(mesh), ray_batch(rays), hit_outputs(hits), test);
}

void any_hit_brute_force_cpu(const Mesh& mesh, std::span<const Ray> rays, std::span<uint8_t> occluded, TriangleTest test,
                             std::span<const uint32_t> ignore) {
    check_sizes(rays.size(), occluded.size(), "any_hit_brute_force_cpu");
    if (!ignore.empty()) check_sizes(rays.size(), ignore.size(), "any_hit_brute_force_cpu ignore list");
    any_hit_brute_force_cpu(cpu::pack_in_id_order(mesh), ray_batch(rays), host_view(occluded.data(), occluded.size()), test,
                            ignore_view(ignore));
}

}  // namespace bvhforge
