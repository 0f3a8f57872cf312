// Karras 2012 hierarchy: every internal node's range, split and children against an independent
// top-down construction of the binary radix tree over (code, index) keys.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

#include "core/karras.h"

using namespace bvhforge::core;

namespace {

struct RefNode {
    uint32_t first = 0, last = 0, split = 0, left = 0, right = 0;
    bool seen = false;
};

/// Common prefix of the extended keys (code bits, then 32 index bits) of positions a and b.
template <class Code>
int ref_prefix(const std::vector<Code>& codes, uint32_t a, uint32_t b) {
    const int code_bits = 8 * sizeof(Code);
    for (int bit = code_bits - 1; bit >= 0; --bit) {
        if (((codes[a] >> bit) & 1) != ((codes[b] >> bit) & 1)) return code_bits - 1 - bit;
    }
    for (int bit = 31; bit >= 0; --bit) {
        if (((a >> bit) & 1) != ((b >> bit) & 1)) return code_bits + 31 - bit;
    }
    return code_bits + 32;
}

/// Top-down: a range splits after the last key sharing more than the range's common prefix
/// with its first key; children are numbered by the split as Karras 2012 section 4 does.
template <class Code>
void ref_build(const std::vector<Code>& codes, uint32_t first, uint32_t last, uint32_t index,
               std::vector<RefNode>& out) {
    const uint32_t n = static_cast<uint32_t>(codes.size());
    const int range_prefix = ref_prefix(codes, first, last);
    uint32_t split = first;
    for (uint32_t k = first; k < last; ++k) {
        if (ref_prefix(codes, first, k) > range_prefix) split = k;
    }
    RefNode node;
    node.first = first;
    node.last = last;
    node.split = split;
    node.left = split == first ? n - 1 + split : split;
    node.right = split + 1 == last ? n - 1 + split + 1 : split + 1;
    ASSERT_LT(index, out.size());
    ASSERT_FALSE(out[index].seen) << "reference numbered two ranges " << index;
    node.seen = true;
    out[index] = node;
    if (split != first) ref_build(codes, first, split, split, out);
    if (split + 1 != last) ref_build(codes, split + 1, last, split + 1, out);
}

template <class Code>
void expect_matches_reference(std::vector<Code> codes, const std::string& what) {
    std::sort(codes.begin(), codes.end());
    const uint32_t n = static_cast<uint32_t>(codes.size());
    ASSERT_GE(n, 2u);
    std::vector<RefNode> ref(n - 1);
    ref_build(codes, 0, n - 1, 0, ref);
    std::vector<int> leaf_parents(n, 0);
    std::vector<int> internal_parents(n - 1, 0);
    for (uint32_t i = 0; i + 1 < n; ++i) {
        ASSERT_TRUE(ref[i].seen) << what << ": reference misses node " << i;
        const KarrasNode k = karras_node(codes.data(), n, i);
        ASSERT_EQ(k.first, ref[i].first) << what << " node " << i;
        ASSERT_EQ(k.last, ref[i].last) << what << " node " << i;
        ASSERT_EQ(k.split, ref[i].split) << what << " node " << i;
        ASSERT_EQ(k.left, ref[i].left) << what << " node " << i;
        ASSERT_EQ(k.right, ref[i].right) << what << " node " << i;
        // The range starts or ends at i (Karras 2012 section 4).
        ASSERT_TRUE(k.first == i || k.last == i) << what << " node " << i;
        for (uint32_t child : {k.left, k.right}) {
            if (child >= n - 1) leaf_parents[child - (n - 1)]++;
            else internal_parents[child]++;
        }
    }
    for (uint32_t k = 0; k < n; ++k) ASSERT_EQ(leaf_parents[k], 1) << what << ": leaf " << k;
    ASSERT_EQ(internal_parents[0], 0) << what << ": the root has a parent";
    for (uint32_t i = 1; i + 1 < n; ++i) ASSERT_EQ(internal_parents[i], 1) << what << ": node " << i;
}

}  // namespace

TEST(Karras, SmallCountsExhaustivePatterns) {
    // N = 2..9 with codes from a 2-bit alphabet: every pattern of ties and distinct codes.
    for (uint32_t n = 2; n <= 9; ++n) {
        const uint32_t patterns = 1u << (2 * std::min(n, 6u));
        for (uint32_t p = 0; p < patterns; ++p) {
            std::vector<uint32_t> codes(n);
            for (uint32_t k = 0; k < n; ++k) codes[k] = ((p >> (2 * (k % 6))) & 3u) << 28;
            expect_matches_reference(codes, "n=" + std::to_string(n) + " pattern " + std::to_string(p));
        }
    }
}

TEST(Karras, RandomCodes30) {
    std::mt19937 rng(1);
    for (int trial = 0; trial < 40; ++trial) {
        const uint32_t n = 2 + rng() % 600;
        std::vector<uint32_t> codes(n);
        for (auto& c : codes) c = rng() & ((1u << 30) - 1);
        expect_matches_reference(codes, "random trial " + std::to_string(trial));
    }
}

TEST(Karras, ClusteredCodesWithManyDuplicates) {
    std::mt19937 rng(2);
    for (int trial = 0; trial < 20; ++trial) {
        const uint32_t n = 2 + rng() % 500;
        std::vector<uint32_t> centres(1 + rng() % 5);
        for (auto& c : centres) c = rng() & ((1u << 30) - 1);
        std::vector<uint32_t> codes(n);
        for (auto& c : codes) c = (centres[rng() % centres.size()] + (rng() % 4)) & ((1u << 30) - 1);
        expect_matches_reference(codes, "clustered trial " + std::to_string(trial));
    }
}

TEST(Karras, AllEqualCodes) {
    for (uint32_t n : {2u, 3u, 5u, 8u, 9u, 100u, 1000u}) {
        expect_matches_reference(std::vector<uint32_t>(n, 0x12345u), "all equal n=" + std::to_string(n));
    }
}

TEST(Karras, RandomCodes63) {
    std::mt19937_64 rng(3);
    for (int trial = 0; trial < 30; ++trial) {
        const uint32_t n = 2 + rng() % 400;
        std::vector<uint64_t> codes(n);
        for (auto& c : codes) c = rng() & ((1ull << 63) - 1);
        // Some duplicates too.
        for (uint32_t k = 0; k + 1 < n; k += 7) codes[k + 1] = codes[k];
        expect_matches_reference(codes, "63-bit trial " + std::to_string(trial));
    }
}

TEST(Karras, DeltaTieBreakIsTheCourses) {
    const uint32_t codes[4] = {5, 5, 5, 9};
    EXPECT_EQ(karras_delta(codes, 4, 0, 1), 32 + __builtin_clz(0u ^ 1u));
    EXPECT_EQ(karras_delta(codes, 4, 1, 2), 32 + __builtin_clz(1u ^ 2u));
    EXPECT_EQ(karras_delta(codes, 4, 2, 3), __builtin_clz(5u ^ 9u));
    EXPECT_EQ(karras_delta(codes, 4, 0, -1), -1);
    EXPECT_EQ(karras_delta(codes, 4, 3, 4), -1);
}
