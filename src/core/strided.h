// Reading and writing the caller's strided arrays element by element, on the CPU and in kernels
// alike: the POD forms of the public views (bvhforge/view.h) that the per-element code takes.
// float64 inputs are rounded to nearest float32 (the same on both devices); integer outputs are
// written in the caller's width.
#pragma once

#include <cstdint>

#include "bvhforge/types.h"
#include "bvhforge/view.h"
#include "core/math/fp.h"

namespace bvhforge::core {

/// A strided array's address arithmetic: element (r, c) at data + r * row_stride + c * col_stride.
struct Strided {
    const char* data = nullptr;  ///< nullptr: absent
    int64_t row_stride = 0, col_stride = 0;
    ScalarType type = ScalarType::float32;

    BVHF_HD bool present() const { return data != nullptr; }
    BVHF_HD const char* at(uint64_t r, uint32_t c) const {
        return data + static_cast<int64_t>(r) * row_stride + static_cast<int64_t>(c) * col_stride;
    }
};

/// The same for outputs.
struct StridedOut {
    char* data = nullptr;
    int64_t row_stride = 0, col_stride = 0;
    ScalarType type = ScalarType::float32;

    BVHF_HD bool present() const { return data != nullptr; }
    BVHF_HD char* at(uint64_t r, uint32_t c) const {
        return data + static_cast<int64_t>(r) * row_stride + static_cast<int64_t>(c) * col_stride;
    }
};

/// A float element as float32 (float64 rounded to nearest).
BVHF_HD float load_real(const Strided& a, uint64_t r, uint32_t c = 0) {
    const char* p = a.at(r, c);
    return a.type == ScalarType::float64 ? static_cast<float>(*reinterpret_cast<const double*>(p))
                                         : *reinterpret_cast<const float*>(p);
}

/// A float element as float64 (exact for both types), for the finiteness checks of the input.
BVHF_HD double load_real64(const Strided& a, uint64_t r, uint32_t c = 0) {
    const char* p = a.at(r, c);
    return a.type == ScalarType::float64 ? *reinterpret_cast<const double*>(p)
                                         : static_cast<double>(*reinterpret_cast<const float*>(p));
}

BVHF_HD Vec3 load_vec3(const Strided& a, uint64_t r) { return Vec3{load_real(a, r, 0), load_real(a, r, 1), load_real(a, r, 2)}; }

/// An integer element, sign-extended (int32, int64) or zero-extended (uint32, uint8).
BVHF_HD int64_t load_integer(const Strided& a, uint64_t r, uint32_t c = 0) {
    const char* p = a.at(r, c);
    switch (a.type) {
        case ScalarType::int32: return *reinterpret_cast<const int32_t*>(p);
        case ScalarType::uint32: return static_cast<int64_t>(*reinterpret_cast<const uint32_t*>(p));
        case ScalarType::uint8: return *reinterpret_cast<const uint8_t*>(p);
        default: return *reinterpret_cast<const int64_t*>(p);
    }
}

BVHF_HD void store_real(const StridedOut& a, uint64_t r, float v, uint32_t c = 0) {
    char* p = a.at(r, c);
    if (a.type == ScalarType::float64) *reinterpret_cast<double*>(p) = static_cast<double>(v);
    else *reinterpret_cast<float*>(p) = v;
}

/// A triangle id (or kNoHit) in the caller's integer type: kNoHit is -1 in signed types.
BVHF_HD void store_id(const StridedOut& a, uint64_t r, uint32_t id, uint32_t c = 0) {
    char* p = a.at(r, c);
    switch (a.type) {
        case ScalarType::int32: *reinterpret_cast<int32_t*>(p) = static_cast<int32_t>(id); break;
        case ScalarType::int64: *reinterpret_cast<int64_t*>(p) = id == kNoHit ? -1 : static_cast<int64_t>(id); break;
        default: *reinterpret_cast<uint32_t*>(p) = id; break;
    }
}

BVHF_HD void store_flag(const StridedOut& a, uint64_t r, bool v) { *reinterpret_cast<uint8_t*>(a.at(r, 0)) = v ? 1 : 0; }

}  // namespace bvhforge::core
