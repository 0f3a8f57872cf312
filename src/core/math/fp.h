// Explicitly rounded float arithmetic for code whose bits must match between host and device.
//
// nvcc contracts a*b+c into one FMA by default and the host compiler (with -ffp-contract=off,
// set by CMakeLists.txt) never does, so the same expression can round differently on the two.
// Every operation here rounds once, to nearest: on the device through the __f*_rn intrinsics,
// which nvcc never contracts; on the host through plain operators. Division and sqrt are IEEE
// correctly rounded on both (nvcc's default -prec-div=true -prec-sqrt=true).
#pragma once

#include <cmath>

#include "bvhforge/config.h"

#if !BVHF_DEVICE_PASS && defined(__SSE__)
#include <xmmintrin.h>
#endif

namespace bvhforge::core {

BVHF_HD float fadd(float a, float b) {
#if BVHF_DEVICE_PASS
    return __fadd_rn(a, b);
#else
    return a + b;
#endif
}

BVHF_HD float fsub(float a, float b) {
#if BVHF_DEVICE_PASS
    return __fsub_rn(a, b);
#else
    return a - b;
#endif
}

BVHF_HD float fmul(float a, float b) {
#if BVHF_DEVICE_PASS
    return __fmul_rn(a, b);
#else
    return a * b;
#endif
}

/// a * b + c rounded once (on the host std::fma, correctly rounded with or without an FMA unit).
BVHF_HD float ffma(float a, float b, float c) {
#if BVHF_DEVICE_PASS
    return __fmaf_rn(a, b, c);
#else
    return std::fma(a, b, c);
#endif
}

BVHF_HD float fdiv(float a, float b) {
#if BVHF_DEVICE_PASS
    return __fdiv_rn(a, b);
#else
    return a / b;
#endif
}

/// qk = nk / dk for k < 4, each correctly rounded as fdiv: on an x86 host one divps, whose lanes
/// round as divss does (the per-ray setup's five divisions in two instructions instead of six:
/// docs/performance.md, issue 15).
BVHF_HD void fdiv4(float n0, float n1, float n2, float n3, float d0, float d1, float d2, float d3, float& q0,
                   float& q1, float& q2, float& q3) {
#if !BVHF_DEVICE_PASS && defined(__SSE__)
    const __m128 q = _mm_div_ps(_mm_set_ps(n3, n2, n1, n0), _mm_set_ps(d3, d2, d1, d0));
    q0 = _mm_cvtss_f32(q);
    q1 = _mm_cvtss_f32(_mm_shuffle_ps(q, q, 1));
    q2 = _mm_cvtss_f32(_mm_shuffle_ps(q, q, 2));
    q3 = _mm_cvtss_f32(_mm_shuffle_ps(q, q, 3));
#else
    q0 = fdiv(n0, d0);
    q1 = fdiv(n1, d1);
    q2 = fdiv(n2, d2);
    q3 = fdiv(n3, d3);
#endif
}

BVHF_HD float fsqrt(float a) {
#if BVHF_DEVICE_PASS
    return __fsqrt_rn(a);
#else
    return std::sqrt(a);
#endif
}

BVHF_HD double dmul(double a, double b) {
#if BVHF_DEVICE_PASS
    return __dmul_rn(a, b);
#else
    return a * b;
#endif
}

BVHF_HD double dadd(double a, double b) {
#if BVHF_DEVICE_PASS
    return __dadd_rn(a, b);
#else
    return a + b;
#endif
}

BVHF_HD double dsub(double a, double b) {
#if BVHF_DEVICE_PASS
    return __dsub_rn(a, b);
#else
    return a - b;
#endif
}

BVHF_HD double ddiv(double a, double b) {
#if BVHF_DEVICE_PASS
    return __ddiv_rn(a, b);
#else
    return a / b;
#endif
}

/// min/max with SSE minss/maxss semantics: a NaN in `a` is ignored (b is returned), a NaN in `b`
/// is returned. Callers put the operand that may be NaN first.
BVHF_HD float fmin_nn(float a, float b) { return a < b ? a : b; }
BVHF_HD float fmax_nn(float a, float b) { return a > b ? a : b; }

BVHF_HD unsigned float_bits(float f) {
#if BVHF_DEVICE_PASS
    return __float_as_uint(f);
#else
    unsigned u;
    __builtin_memcpy(&u, &f, sizeof u);
    return u;
#endif
}

BVHF_HD float bits_float(unsigned u) {
#if BVHF_DEVICE_PASS
    return __uint_as_float(u);
#else
    float f;
    __builtin_memcpy(&f, &u, sizeof f);
    return f;
#endif
}

/// c ? a : b by masking the bits: a ternary may become a branch (GCC makes one even of integer
/// selects that share a condition), which costs a misprediction where c is random (the axes and
/// angles of AO rays; docs/performance.md, issue 15).
BVHF_HD float select_bits(bool c, float a, float b) {
    const unsigned m = 0u - static_cast<unsigned>(c);
    return bits_float((float_bits(a) & m) | (float_bits(b) & ~m));
}
/// -a where c, else a (the sign bit flipped, as negation does), without a branch.
BVHF_HD float negate_if(bool c, float a) { return bits_float(float_bits(a) ^ (static_cast<unsigned>(c) << 31)); }
/// |a| as fabsf: the sign bit cleared (one andps, no compare and branch; -0 becomes +0).
BVHF_HD float fabs_(float a) { return bits_float(float_bits(a) & 0x7fffffffu); }

/// Neither NaN nor infinite (from the bits, so fast-math flags cannot fold it away).
BVHF_HD bool is_finite(float f) { return (float_bits(f) & 0x7f800000u) != 0x7f800000u; }
BVHF_HD bool is_finite(double d) {
#if BVHF_DEVICE_PASS
    return (static_cast<unsigned long long>(__double_as_longlong(d)) & 0x7ff0000000000000ull) != 0x7ff0000000000000ull;
#else
    unsigned long long u;
    __builtin_memcpy(&u, &d, sizeof u);
    return (u & 0x7ff0000000000000ull) != 0x7ff0000000000000ull;
#endif
}

BVHF_HD int clz32(unsigned x) {
#if BVHF_DEVICE_PASS
    return __clz(x);
#else
    return x == 0 ? 32 : __builtin_clz(x);
#endif
}

BVHF_HD int clz64(unsigned long long x) {
#if BVHF_DEVICE_PASS
    return __clzll(x);
#else
    return x == 0 ? 64 : __builtin_clzll(x);
#endif
}

}  // namespace bvhforge::core
