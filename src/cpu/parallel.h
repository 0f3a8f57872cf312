// Multi-threaded sort of unique keys on the CPU: libstdc++'s parallel mode (OpenMP) where it is
// available, std::sort otherwise. Keys are unique, so every correct sort gives the same order.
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
