// validate_mesh: every rule, and on large meshes (checked by several threads) the first violation
// named, as a scan from the start would find it, on every thread count.
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <limits>
#include <string>

#include "bvhforge/error.h"
#include "bvhforge/mesh.h"

namespace {

using bvhforge::Mesh;

/// A strip of `n` triangles over n + 2 vertices on a line of quarters.
Mesh strip(uint32_t n) {
    Mesh m;
    m.name = "strip";
    for (uint32_t i = 0; i < n + 2; ++i) m.vertices.push_back({float(i) * 0.25f, float(i % 2), 0.0f});
    for (uint32_t i = 0; i < n; ++i) m.triangles.push_back({i, i + 1, i + 2});
    return m;
}

std::string error_of(const Mesh& m) {
    try {
        bvhforge::validate_mesh(m);
    } catch (const bvhforge::Error& e) {
        return e.what();
    }
    return "(no error)";
}

TEST(MeshValidation, EachRuleHasItsMessage) {
    EXPECT_EQ(error_of(strip(3)), "(no error)");
    Mesh empty;
    EXPECT_EQ(error_of(empty), "mesh: the mesh has no triangles");
    Mesh m = strip(3);
    m.vertices[2].y = std::numeric_limits<float>::quiet_NaN();
    EXPECT_EQ(error_of(m), "strip: vertex 2 has a non-finite coordinate");
    m = strip(3);
    m.triangles[1].v2 = 9;
    EXPECT_EQ(error_of(m), "strip: triangle 1 indexes vertex 9 of 5");
}

TEST(MeshValidation, LargeMeshesNameTheFirstViolationOnEveryThreadCount) {
    constexpr uint32_t kTriangles = 300000;
    Mesh m = strip(kTriangles);
    // Violations late in one thread's part and early in another's: the first one is named.
    for (uint32_t i : {250001u, 123457u, 290000u}) m.triangles[i].v0 = kTriangles + 2 + i;
    for (uint32_t i : {280000u, 200003u}) m.vertices[i].z = std::numeric_limits<float>::infinity();
    const int before = omp_get_max_threads();
    for (int threads : {1, 2, 3, 8}) {
        SCOPED_TRACE(threads);
        omp_set_num_threads(threads);
        EXPECT_EQ(error_of(m), "strip: vertex 200003 has a non-finite coordinate");
        Mesh finite = m;
        for (uint32_t i : {280000u, 200003u}) finite.vertices[i].z = 0.0f;
        EXPECT_EQ(error_of(finite), "strip: triangle 123457 indexes vertex " + std::to_string(kTriangles + 2 + 123457) +
                                        " of " + std::to_string(kTriangles + 2));
    }
    omp_set_num_threads(before);
}

}  // namespace
