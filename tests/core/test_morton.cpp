// Morton codes: the lecture's 2-D examples and 3-D codes against a bit-by-bit interleave.
#include <gtest/gtest.h>

#include <cstdint>
#include <random>

#include "core/morton.h"

using namespace bvhforge;
using namespace bvhforge::core;

namespace {

/// Independent reference: bit k of axis a goes to bit 3k + (2 - a) (x highest).
uint64_t interleave_bits(uint32_t x, uint32_t y, uint32_t z, int bits) {
    uint64_t code = 0;
    for (int k = 0; k < bits; ++k) {
        code |= uint64_t((x >> k) & 1) << (3 * k + 2);
        code |= uint64_t((y >> k) & 1) << (3 * k + 1);
        code |= uint64_t((z >> k) & 1) << (3 * k + 0);
    }
    return code;
}

}  // namespace

TEST(Morton, LectureTwoDimensionalExamples) {
    // x in the higher bit: (x=00,y=00)->0000, (00,01)->0001, (01,00)->0010, (01,01)->0011,
    // (00,10)->0100, (10,11)->1101.
    EXPECT_EQ(morton2d(0b00, 0b00), 0b0000u);
    EXPECT_EQ(morton2d(0b00, 0b01), 0b0001u);
    EXPECT_EQ(morton2d(0b01, 0b00), 0b0010u);
    EXPECT_EQ(morton2d(0b01, 0b01), 0b0011u);
    EXPECT_EQ(morton2d(0b00, 0b10), 0b0100u);
    EXPECT_EQ(morton2d(0b10, 0b11), 0b1101u);
    // The whole 4x4 grid, letters A..P of the lecture's Z-curve, in Z order.
    for (uint32_t x = 0; x < 4; ++x) {
        for (uint32_t y = 0; y < 4; ++y) {
            const uint32_t expected = ((x >> 1) << 3) | ((y >> 1) << 2) | ((x & 1) << 1) | (y & 1);
            EXPECT_EQ(morton2d(x, y), expected) << "x=" << x << " y=" << y;
        }
    }
}

TEST(Morton, ExpandBits10MatchesBitByBit) {
    for (uint32_t v = 0; v < 1024; ++v) {
        EXPECT_EQ(expand_bits_10(v), interleave_bits(v, 0, 0, 10) >> 2) << v;
    }
}

TEST(Morton, Random30BitCodesMatchInterleave) {
    std::mt19937 rng(12345);
    std::uniform_int_distribution<uint32_t> cell(0, 1023);
    for (int n = 0; n < 100000; ++n) {
        const uint32_t x = cell(rng), y = cell(rng), z = cell(rng);
        // Cell centres map back to exactly that cell.
        const float fx = (x + 0.5f) / 1024.0f, fy = (y + 0.5f) / 1024.0f, fz = (z + 0.5f) / 1024.0f;
        ASSERT_EQ(morton3d_30(fx, fy, fz), interleave_bits(x, y, z, 10));
    }
}

TEST(Morton, Random63BitCodesMatchInterleave) {
    std::mt19937 rng(777);
    std::uniform_int_distribution<uint32_t> cell(0, (1u << 21) - 1);
    for (int n = 0; n < 100000; ++n) {
        const uint32_t x = cell(rng), y = cell(rng), z = cell(rng);
        const float fx = (x + 0.5f) / 2097152.0f, fy = (y + 0.5f) / 2097152.0f, fz = (z + 0.5f) / 2097152.0f;
        ASSERT_EQ(morton3d_63(fx, fy, fz), interleave_bits(x, y, z, 21));
    }
}

TEST(Morton, QuantisationIsTheCourses) {
    // (int)(x * 1024) then clamp to [0, 1023]: 1.0 lands in the last cell, tiny values in the first.
    EXPECT_EQ(morton3d_30(1.0f, 1.0f, 1.0f), (1u << 30) - 1);
    EXPECT_EQ(morton3d_30(0.0f, 0.0f, 0.0f), 0u);
    EXPECT_EQ(morton3d_30(0.0009765f, 0.0f, 0.0f), 0u);          // just under 1/1024
    EXPECT_EQ(morton3d_30(0.0009766f, 0.0f, 0.0f), 0b100u);      // just over
    EXPECT_EQ(morton3d_63(1.0f, 0.0f, 0.0f), interleave_bits((1u << 21) - 1, 0, 0, 21));
}

TEST(Morton, NormalisationClampsAndSurvivesDegenerateExtent) {
    const MortonFrame frame = morton_frame(Aabb{{1, 2, 3}, {1, 4, 3}});  // x and z extents are zero
    EXPECT_EQ(frame.extent.x, 1e-9f);
    EXPECT_EQ(frame.extent.y, 2.0f);
    const Vec3 u = to_unit_cube(frame, Vec3{1, 3, 3});
    EXPECT_EQ(u.x, 0.0f);
    EXPECT_EQ(u.y, 0.5f);
    const Vec3 outside = to_unit_cube(frame, Vec3{0, 10, 3});
    EXPECT_EQ(outside.x, 0.0f);
    EXPECT_EQ(outside.y, 1.0f);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    EXPECT_EQ(unit_coordinate(nan, 0.0f, 1.0f), 0.0f);  // never UB in the integer conversion
}

TEST(Morton, CourseLayoutOrdersCentroidsCubicLayoutBoxCentres) {
    const Vec3 a{0, 0, 0}, b{6, 0, 0}, c{0, 3, 9};
    const Vec3 centroid = morton_point(false, a, b, c);
    EXPECT_EQ(centroid.x, 2.0f);
    EXPECT_EQ(centroid.y, 1.0f);
    EXPECT_EQ(centroid.z, 3.0f);
    const Vec3 centre = morton_point(true, a, b, c);  // box (0,0,0)-(6,3,9)
    EXPECT_EQ(centre.x, 3.0f);
    EXPECT_EQ(centre.y, 1.5f);
    EXPECT_EQ(centre.z, 4.5f);
}

TEST(Morton, CubicFrameScalesEveryAxisByTheLongestExtent) {
    const MortonFrame cubic = morton_frame(Aabb{{1, 2, 3}, {9, 4, 3}}, true);
    EXPECT_EQ(cubic.extent.x, 8.0f);
    EXPECT_EQ(cubic.extent.y, 8.0f);
    EXPECT_EQ(cubic.extent.z, 8.0f);
    const MortonFrame course = morton_frame(Aabb{{1, 2, 3}, {9, 4, 3}});
    EXPECT_EQ(course.extent.y, 2.0f);
    EXPECT_EQ(course.extent.z, 1e-9f);
    const MortonFrame point = morton_frame(Aabb{{1, 2, 3}, {1, 2, 3}}, true);  // all points equal
    EXPECT_EQ(point.extent.x, 1e-9f);
    const Vec3 u = to_unit_cube(point, Vec3{1, 2, 3});
    EXPECT_EQ(u.x, 0.0f);
}

TEST(Morton, CubicLayoutCutsTheLongAxisFirst) {
    // A flat scene, 8 x 1: p is near the top of y, q a little further along x. The course layout
    // stretches y to the unit interval, so its first y bit puts p after q; in cubic cells the
    // first three levels cut only x (y < 1/8 of the extent), and q comes after p.
    const Aabb bounds{{0, 0, 0}, {8, 1, 0}};
    const Vec3 p{1.0f, 0.9f, 0}, q{1.5f, 0.0f, 0};
    const auto code = [](const MortonFrame& f, Vec3 v) { return triangle_morton<uint32_t>(f, v, v, v); };
    const MortonFrame course = morton_frame(bounds), cubic = morton_frame(bounds, true);
    EXPECT_GT(code(course, p), code(course, q));
    EXPECT_LT(code(cubic, p), code(cubic, q));
    // In cubic cells the codes are those of the point divided by the longest extent.
    const Vec3 up = p * (1.0f / 8.0f);
    EXPECT_EQ(code(cubic, p), morton3d_30(up.x, up.y, up.z));
}
