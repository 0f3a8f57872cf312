// The CPU backend's parallel loops over OpenMP, and a multi-threaded sort of unique keys
// (libstdc++'s parallel mode where it is available, std::sort otherwise; keys are unique, so every
// correct sort gives the same order).
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#if defined(__GLIBCXX__) && defined(_OPENMP)
#include <parallel/algorithm>
#endif

namespace bvhforge::cpu {

/// Loops over fewer elements run on one thread: waking the team costs more than it saves.
inline constexpr int64_t kMinParallelWork = 1 << 14;

/// The one loop shape of the CPU backend, as a kernel launch is on the GPU: fn(i) for every i in
/// [0, n), statically scheduled over the OpenMP threads (one thread for small n).
template <class Fn>
void parallel_for(int64_t n, Fn&& fn) {
#pragma omp parallel for schedule(static) if (n > kMinParallelWork)
    for (int64_t i = 0; i < n; ++i) fn(i);
}

/// The same with dynamic scheduling in chunks, for work whose cost varies by element (traversals).
template <class Fn>
void parallel_for_dynamic(int64_t n, int chunk, Fn&& fn) {
#pragma omp parallel for schedule(dynamic, chunk) if (n > 1)
    for (int64_t i = 0; i < n; ++i) fn(i);
}

template <class T, class Less = std::less<T>>
void parallel_sort(std::vector<T>& values, Less less = {}) {
#if defined(__GLIBCXX__) && defined(_OPENMP)
    if (static_cast<int64_t>(values.size()) > kMinParallelWork) {
        __gnu_parallel::sort(values.begin(), values.end(), less);
        return;
    }
    std::sort(values.begin(), values.end(), less);
#else
    std::sort(values.begin(), values.end(), less);
#endif
}

}  // namespace bvhforge::cpu
