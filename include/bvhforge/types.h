// bvhforge: plain geometric types of the public API (POD, usable on host and device).
#pragma once

#include <cstdint>

#include "bvhforge/config.h"

namespace bvhforge {

/// A point or direction in 3-D, 12 bytes, no padding.
struct Vec3 {
    float x, y, z;
};

/// An axis-aligned bounding box; lo > hi on some axis means empty.
struct Aabb {
    Vec3 lo, hi;
};

/// Three vertex indices of one triangle.
struct TriangleIndices {
    uint32_t v0, v1, v2;
};

/// A ray segment origin + t * dir for t in [tmin, tmax].
struct Ray {
    Vec3 origin;
    float tmin;
    Vec3 dir;
    float tmax;
};

/// Marks "no triangle" in a hit record.
inline constexpr uint32_t kNoHit = 0xFFFFFFFFu;

/// Result of a ray query: distance, barycentrics of v1 and v2, and the original triangle id
/// (kNoHit when nothing was hit).
struct Hit {
    float t;
    float u, v;
    uint32_t prim;
};

/// Ray/triangle test. Both test both faces (no culling).
enum class TriangleTest {
    watertight,       ///< Woop, Benthin, Wald 2013 (JCGT 2(1)): no leaks at shared edges
    moller_trumbore,  ///< exactly the course's Moller-Trumbore (|det| <= 1e-8 rejected)
};

}  // namespace bvhforge
