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

/// The largest coordinate magnitude (2^40, about 1.1e12) of vertices, camera centres and ray
/// origins. The float32 ray-triangle test (Woop et al. 2013) forms products of three coordinates
/// relative to the ray's origin, so beyond about 2^41 they overflow and rays miss silently; builds
/// and cameras reject coordinates beyond this bound with an error, and rays whose origin lies
/// beyond it are not traced (they hit nothing, as rays with NaN do). Inside it, precision is
/// float32's: a coordinate of 1e9 is exact to 64 units.
inline constexpr float kMaxCoordinate = 1099511627776.0f;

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
