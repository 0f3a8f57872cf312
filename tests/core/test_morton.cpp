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
