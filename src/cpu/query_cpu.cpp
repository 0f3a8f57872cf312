// CPU ray queries: one OpenMP loop over rays around the shared traversal core.
#include <atomic>
#include <string>

#include "bvhforge/error.h"
#include "bvhforge/query.h"
#include "core/traverse.h"
#include "cpu/query_dispatch.h"

namespace bvhforge {
namespace {

void check_sizes(size_t rays, size_t out, const char* what) {
    if (rays != out) {
        throw Error(std::string(what) + ": " + std::to_string(rays) + " rays but room for " +
                    std::to_string(out) + " results");
    }
}

}  // namespace

const char* triangle_test_name(TriangleTest test) {
    return test == TriangleTest::watertight ? "watertight" : "moller-trumbore";
}

TriangleTest parse_triangle_test(const std::string& name) {
    if (name == "watertight") return TriangleTest::watertight;
    if (name == "moller-trumbore" || name == "mt") return TriangleTest::moller_trumbore;
    throw Error("unknown triangle test '" + name + "' (expected watertight or moller-trumbore)");
}

void closest_hit_cpu(const Bvh& bvh, std::span<const Ray> rays, std::span<Hit> hits, TriangleTest test) {
    check_sizes(rays.size(), hits.size(), "closest_hit_cpu");
    std::atomic<bool> overflow{false};
    cpu::with_bvh_query(bvh, test, [&](auto query) {
        const int64_t n = static_cast<int64_t>(rays.size());
#pragma omp parallel for schedule(dynamic, 256)
        for (int64_t i = 0; i < n; ++i) {
            core::TraversalStatus status;
            hits[i] = query.closest(core::make_ray_data(rays[i]), status).hit;
            if (status.stack_overflow) overflow = true;
        }
    });
    if (overflow) throw Error("closest_hit_cpu: traversal stack overflow (tree deeper than its bound)");
}

void any_hit_cpu(const Bvh& bvh, std::span<const Ray> rays, std::span<uint8_t> occluded, TriangleTest test,
                 std::span<const uint32_t> ignore) {
    check_sizes(rays.size(), occluded.size(), "any_hit_cpu");
    if (!ignore.empty()) check_sizes(rays.size(), ignore.size(), "any_hit_cpu ignore list");
    std::atomic<bool> overflow{false};
    cpu::with_bvh_query(bvh, test, [&](auto query) {
        const int64_t n = static_cast<int64_t>(rays.size());
#pragma omp parallel for schedule(dynamic, 256)
        for (int64_t i = 0; i < n; ++i) {
            core::TraversalStatus status;
            occluded[i] = query.occluded(core::make_ray_data(rays[i]), ignore.empty() ? kNoHit : ignore[i], status);
            if (status.stack_overflow) overflow = true;
        }
    });
    if (overflow) throw Error("any_hit_cpu: traversal stack overflow (tree deeper than its bound)");
}

void closest_hit_brute_force_cpu(const Mesh& mesh, std::span<const Ray> rays, std::span<Hit> hits,
                                 TriangleTest test) {
    check_sizes(rays.size(), hits.size(), "closest_hit_brute_force_cpu");
    const std::vector<PackedTriangle> tris = cpu::pack_in_id_order(mesh);
    cpu::with_brute_force_query(tris, test, [&](auto query) {
        const int64_t n = static_cast<int64_t>(rays.size());
#pragma omp parallel for schedule(dynamic, 64)
        for (int64_t i = 0; i < n; ++i) {
            core::TraversalStatus status;
            hits[i] = query.closest(core::make_ray_data(rays[i]), status).hit;
        }
    });
}

void any_hit_brute_force_cpu(const Mesh& mesh, std::span<const Ray> rays, std::span<uint8_t> occluded,
                             TriangleTest test, std::span<const uint32_t> ignore) {
    check_sizes(rays.size(), occluded.size(), "any_hit_brute_force_cpu");
    if (!ignore.empty()) check_sizes(rays.size(), ignore.size(), "any_hit_brute_force_cpu ignore list");
    const std::vector<PackedTriangle> tris = cpu::pack_in_id_order(mesh);
    cpu::with_brute_force_query(tris, test, [&](auto query) {
        const int64_t n = static_cast<int64_t>(rays.size());
#pragma omp parallel for schedule(dynamic, 64)
        for (int64_t i = 0; i < n; ++i) {
            core::TraversalStatus status;
            occluded[i] = query.occluded(core::make_ray_data(rays[i]), ignore.empty() ? kNoHit : ignore[i], status);
        }
    });
}

}  // namespace bvhforge
