// Fresh memory for the CPU builds' big arrays on 2 MB pages. Where the kernel's transparent huge
// pages are in "madvise" mode (the default of Debian and Ubuntu), memory gets them only when asked
// (madvise(2), MADV_HUGEPAGE), and every 4 KB page costs a fault on its first touch: on the 2-core
// CI-class VM that was a third of the dragon's LBVH hierarchy, leaves and fit phases
// (docs/performance.md, issue 15).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace bvhforge::cpu {

inline constexpr size_t kHugePage = size_t{2} << 20;

/// Asks for huge pages behind the whole 2 MB pages of [p, p + bytes), before they are first
/// touched; smaller ranges are left alone. A hint: the kernel may decline, nothing changes then.
inline void advise_huge_pages(void* p, size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    if (bytes < 2 * kHugePage) return;
    const uintptr_t lo = (reinterpret_cast<uintptr_t>(p) + kHugePage - 1) & ~(kHugePage - 1);
    const uintptr_t hi = (reinterpret_cast<uintptr_t>(p) + bytes) & ~(kHugePage - 1);
    if (hi > lo) (void)madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);
#else
    (void)p;
    (void)bytes;
#endif
}

/// v.resize(n, value...), its new storage (where it grows) on huge pages.
template <class T, class... Value>
void resize_huge(std::vector<T>& v, size_t n, const Value&... value) {
    if (n > v.capacity()) {
        v.reserve(n);
        advise_huge_pages(v.data() + v.size(), (v.capacity() - v.size()) * sizeof(T));
    }
    v.resize(n, value...);
}

/// A vector of n copies of value on huge pages.
template <class T>
std::vector<T> huge_vector(size_t n, const T& value = T{}) {
    std::vector<T> v;
    resize_huge(v, n, value);
    return v;
}

}  // namespace bvhforge::cpu
