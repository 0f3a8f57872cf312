// bvhforge: ray queries on the CPU: BVH traversal and the brute-force oracle.
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "bvhforge/bvh.h"
#include "bvhforge/mesh.h"

namespace bvhforge {

/// Names as the CLI spells them ("watertight", "moller-trumbore"); parse throws Error otherwise.
const char* triangle_test_name(TriangleTest test);
TriangleTest parse_triangle_test(const std::string& name);

/// Closest hit per ray with t in [tmin, tmax]; equal t resolves to the lowest triangle id, so the
/// result is independent of the tree. hits[i].prim == kNoHit where nothing was hit.
void closest_hit_cpu(const Bvh& bvh, std::span<const Ray> rays, std::span<Hit> hits,
                     TriangleTest test = TriangleTest::watertight);

/// Whether each ray hits anything in [tmin, tmax] (skipping triangle ignore[i] if given).
void any_hit_cpu(const Bvh& bvh, std::span<const Ray> rays, std::span<uint8_t> occluded,
                 TriangleTest test = TriangleTest::watertight,
                 std::span<const uint32_t> ignore = {});

/// The oracle: every ray against every triangle, same tests and tie rule.
void closest_hit_brute_force_cpu(const Mesh& mesh, std::span<const Ray> rays, std::span<Hit> hits,
                                 TriangleTest test = TriangleTest::watertight);
void any_hit_brute_force_cpu(const Mesh& mesh, std::span<const Ray> rays,
                             std::span<uint8_t> occluded,
                             TriangleTest test = TriangleTest::watertight,
                             std::span<const uint32_t> ignore = {});

}  // namespace bvhforge
