// The CPU backend's parallel loops and sort (src/cpu/parallel.h): an exception thrown inside a
// parallel loop reaches the caller (an exception escaping an OpenMP region would terminate the
// process), and the sort equals std::sort for every size and thread count.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <atomic>
#include <new>
#include <random>
#include <stdexcept>
#include <vector>

#include "cpu/parallel.h"

using namespace bvhforge;

TEST(Parallel, AnExceptionInALoopBodyReachesTheCaller) {
    const int64_t n = 4 * cpu::kMinParallelWork;  // large enough to run on every thread
    std::atomic<int64_t> ran{0};
    EXPECT_THROW(cpu::parallel_for(n,
                                   [&](int64_t i) {
                                       ++ran;
                                       if (i == n / 2) throw std::bad_alloc();
                                   }),
                 std::bad_alloc);
    EXPECT_THROW(cpu::parallel_for_dynamic(n, 64,
                                           [&](int64_t i) {
                                               if (i % 1000 == 999) throw std::runtime_error("body " + std::to_string(i));
                                           }),
                 std::runtime_error);
    // The loop still works afterwards, and a loop that throws nowhere runs every body once.
    std::vector<int> seen(static_cast<size_t>(n), 0);
    cpu::parallel_for(n, [&](int64_t i) { ++seen[static_cast<size_t>(i)]; });
    EXPECT_EQ(std::count(seen.begin(), seen.end(), 1), n);
}

TEST(Parallel, SortEqualsStdSortForEverySizeAndThreadCount) {
    const int threads = omp_get_max_threads();
    std::mt19937_64 rng(7);
    for (int t : {1, 2, 3, 5, 8}) {
        omp_set_num_threads(t);
        for (size_t n : {size_t(0), size_t(1), size_t(1000), size_t(cpu::kMinParallelWork) + 1, size_t(300001)}) {
            std::vector<uint64_t> values(n);
            for (uint64_t& v : values) v = rng();
            std::vector<uint64_t> want = values;
            std::sort(want.begin(), want.end());
            cpu::parallel_sort(values);
            EXPECT_EQ(values, want) << n << " values on " << t << " threads";
        }
    }
    omp_set_num_threads(threads);
}
