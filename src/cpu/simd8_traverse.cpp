// Ray traversal of the simd8 tree (src/cpu/simd8.h) with Google Highway: this file is compiled
// once per instruction set Highway targets (hwy/foreach_target.h) and the widest one the CPU runs
// is chosen at the first call (HWY_DYNAMIC_DISPATCH). Vectors hold up to 8 floats: one AVX2 or
// AVX-512VL register per plane of a node, two SSE4 registers.
//
// Both triangle tests are those of core/intersect/, lane by lane: the same IEEE operations in the
// same order (no FMA: the host code is compiled with -ffp-contract=off and only Mul, Add and Sub
// are used), the rare lanes that need the watertight test's double-precision fallback handed to
// the scalar test itself. The box test is core/ray.h's, with the same slack. A hit is kept by
// core::hit_precedes, so the closest hit does not depend on the order leaves are visited in: it
// is the BVH2 traversal's and the brute-force oracle's.
#include "cpu/simd8.h"

#include <bit>
#include <cstdint>
#include <string>
#include <vector>

#include "bvhforge/error.h"
#include "core/intersect/moller_trumbore.h"
#include "core/intersect/watertight.h"
#include "core/ray.h"
#include "core/traverse.h"

#if BVHF_HAVE_HWY
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "cpu/simd8_traverse.cpp"
#include "hwy/foreach_target.h"  // IWYU pragma: keep
#include "hwy/highway.h"

HWY_BEFORE_NAMESPACE();
namespace bvhforge::cpu {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

using D = hn::CappedTag<float, 8>;
using V = hn::Vec<D>;
using M = hn::Mask<D>;
constexpr size_t kN = hn::MaxLanes(D());  // 4 (SSE4) or 8 (AVX2, AVX-512)
constexpr uint32_t kWidth = Simd8Node::kWidth;
constexpr uint32_t kLanes = TriangleBlock::kLanes;
constexpr uint32_t kStackSize = 7 * kSimd8MaxDepth + 8;

/// One stack entry: a node or a leaf (kLeafFlag | first lane, with its triangle count), and the
/// distance at which the ray enters its box.
struct Entry {
    uint32_t ref, count;
    float t;
};

static_assert((std::bit_cast<uint32_t>(core::kSlabSlack) & 0x007FFFFFu) == 0,
              "intersect_children's one-multiply slack needs a power-of-two core::kSlabSlack");

/// The ray's values broadcast to every lane, made once per ray.
struct RayLanes {
    V ox, oy, oz, ix, iy, iz, tmin, slack, shrink, grow;  ///< shrink, grow: 1 -+ core::kSlabSlack
    int near_x, near_y, near_z;  ///< 1: the slab is entered through hi (core::RayData::neg_*)
    bool tmin_nonnegative;
};

HWY_INLINE RayLanes ray_lanes(const core::RayData& r) {
    const D d;
    return RayLanes{hn::Set(d, r.origin.x), hn::Set(d, r.origin.y), hn::Set(d, r.origin.z), hn::Set(d, r.inv_dir.x),
                    hn::Set(d, r.inv_dir.y), hn::Set(d, r.inv_dir.z), hn::Set(d, r.tmin), hn::Set(d, core::kSlabSlack),
                    hn::Set(d, 1.0f - core::kSlabSlack), hn::Set(d, 1.0f + core::kSlabSlack),
                    r.neg_x ? 1 : 0,          r.neg_y ? 1 : 0,          r.neg_z ? 1 : 0,
                    r.tmin >= 0.0f};
}

/// core::max_ignoring_nan and min_ignoring_nan: a NaN in the first operand yields the second. On
/// x86 that is what maxps / minps do (Intel SDM: "if either value is a NaN, the second operand is
/// returned"; Highway's Max and Min are those instructions there), elsewhere a compare and select.
HWY_INLINE V max_ignoring_nan(V maybe_nan, V b) {
#if HWY_ARCH_X86 && HWY_TARGET != HWY_EMU128 && HWY_TARGET != HWY_SCALAR
    return hn::Max(maybe_nan, b);
#else
    return hn::IfThenElse(hn::Gt(maybe_nan, b), maybe_nan, b);
#endif
}
HWY_INLINE V min_ignoring_nan(V maybe_nan, V b) {
#if HWY_ARCH_X86 && HWY_TARGET != HWY_EMU128 && HWY_TARGET != HWY_SCALAR
    return hn::Min(maybe_nan, b);
#else
    return hn::IfThenElse(hn::Lt(maybe_nan, b), maybe_nan, b);
#endif
}

/// Bits of the mask, lane k at bit k.
HWY_INLINE uint32_t mask_bits(M m) {
    uint8_t bytes[8] = {};
    hn::StoreMaskBits(D(), m, bytes);
    return bytes[0];
}

/// Asks for the four cache lines of a node the walk will visit, as soon as it is known to be entered
/// (as Embree's traversal does), so that they arrive together and, for a pushed node, before it is
/// popped.
HWY_INLINE void prefetch_node(const Simd8Node* node) {
    const char* p = reinterpret_cast<const char*>(node);
    __builtin_prefetch(p);
    __builtin_prefetch(p + 64);
    __builtin_prefetch(p + 128);
    __builtin_prefetch(p + 192);
}

/// Bits of the node's leaf children (kLeafFlag set; empty slots too, which no ray enters).
HWY_INLINE uint32_t leaf_children(const Simd8Node& node) {
    const D d;
    const hn::RebindToSigned<D> di;
    uint32_t bits = 0;
    for (size_t c = 0; c < kWidth; c += kN) {
        const auto child = hn::BitCast(di, hn::LoadU(hn::RebindToUnsigned<D>(), node.child + c));
        bits |= mask_bits(hn::RebindMask(d, hn::Lt(child, hn::Zero(di)))) << c;
    }
    return bits;
}

/// core::intersect_box for the node's 8 children at once: bit j of the result says child j is
/// entered, at t_entry[j].
HWY_INLINE uint32_t intersect_children(const Simd8Node& node, const RayLanes& r, float tmax, float* t_entry) {
    const D d;
    const V vtmax = hn::Set(d, tmax);
    const float* lo_x = node.lo[0];
    const float* hi_x = node.hi[0];
    const float* lo_y = node.lo[1];
    const float* hi_y = node.hi[1];
    const float* lo_z = node.lo[2];
    const float* hi_z = node.hi[2];
    const float* nx = r.near_x ? hi_x : lo_x;
    const float* fx = r.near_x ? lo_x : hi_x;
    const float* ny = r.near_y ? hi_y : lo_y;
    const float* fy = r.near_y ? lo_y : hi_y;
    const float* nz = r.near_z ? hi_z : lo_z;
    const float* fz = r.near_z ? lo_z : hi_z;
    uint32_t bits = 0;
    for (size_t c = 0; c < kWidth; c += kN) {
        const V tn_x = hn::Mul(hn::Sub(hn::Load(d, nx + c), r.ox), r.ix);
        const V tf_x = hn::Mul(hn::Sub(hn::Load(d, fx + c), r.ox), r.ix);
        const V tn_y = hn::Mul(hn::Sub(hn::Load(d, ny + c), r.oy), r.iy);
        const V tf_y = hn::Mul(hn::Sub(hn::Load(d, fy + c), r.oy), r.iy);
        const V tn_z = hn::Mul(hn::Sub(hn::Load(d, nz + c), r.oz), r.iz);
        const V tf_z = hn::Mul(hn::Sub(hn::Load(d, fz + c), r.oz), r.iz);
        V t0 = max_ignoring_nan(tn_z, max_ignoring_nan(tn_y, max_ignoring_nan(tn_x, r.tmin)));
        V t1 = min_ignoring_nan(tf_z, min_ignoring_nan(tf_y, min_ignoring_nan(tf_x, vtmax)));
        if (r.tmin_nonnegative) {
            // t0 >= tmin >= 0, and the slack is a power of two, so t0 - |t0| * slack and
            // t0 * (1 - slack) round the same exact value: the same bits (t1 < 0 misses either
            // way). One multiply a side instead of three operations: 5% on the standard scenes.
            // (Only a ray that never enters a slab, t0 = +inf, against t1 = +inf from tmax =
            // FLT_MAX is let in where core::slabs_overlap's NaN keeps it out: a wasted visit.)
            t0 = hn::Mul(t0, r.shrink);
            t1 = hn::Mul(t1, r.grow);
        } else {
            t0 = hn::Sub(t0, hn::Mul(hn::Abs(t0), r.slack));
            t1 = hn::Add(t1, hn::Mul(hn::Abs(t1), r.slack));
        }
        hn::Store(t0, d, t_entry + c);
        bits |= mask_bits(hn::Le(t0, t1)) << c;
    }
    return bits;
}

/// Lane hits of one block: bit k says lane k is hit at t[k] with barycentrics (u[k], v[k]).
struct BlockHits {
    uint32_t bits;
    alignas(32) float t[kLanes], u[kLanes], v[kLanes];
};

/// The lanes `fallback` of a block through the scalar watertight test (an edge function of exactly
/// zero needs its double-precision recomputation): `bits` with those lanes' answers. Rare, so out
/// of line, which keeps the block test small enough to stay inlined into the walks.
[[gnu::noinline, gnu::cold]] uint32_t watertight_fallback(const TriangleBlock& b, uint32_t fallback, uint32_t bits,
                                                          const core::RayData& r, float tmax, BlockHits& out) {
    while (fallback) {
        const uint32_t k = static_cast<uint32_t>(__builtin_ctz(fallback));
        fallback &= fallback - 1;
        const Vec3 v0{b.v[0][0][k], b.v[0][1][k], b.v[0][2][k]};
        const Vec3 v1{b.v[1][0][k], b.v[1][1][k], b.v[1][2][k]};
        const Vec3 v2{b.v[2][0][k], b.v[2][1][k], b.v[2][2][k]};
        core::TriangleHit h;
        if (core::intersect_watertight(r.origin, r.woop, v0, v1, v2, r.tmin, tmax, h)) {
            bits |= 1u << k;
            out.t[k] = h.t;
            out.u[k] = h.u;
            out.v[k] = h.v;
        } else {
            bits &= ~(1u << k);
        }
    }
    return bits;
}

/// core::intersect_watertight on the block's `live` lanes (bit k: lane k).
HWY_INLINE void watertight_block(const TriangleBlock& b, uint32_t live, const core::RayData& r, float tmax,
                                 BlockHits& out) {
    const D d;
    const int kx = r.woop.kx, ky = r.woop.ky, kz = r.woop.kz;
    const V o_kx = hn::Set(d, core::get(r.origin, kx)), o_ky = hn::Set(d, core::get(r.origin, ky)),
            o_kz = hn::Set(d, core::get(r.origin, kz));
    const V sx = hn::Set(d, r.woop.sx), sy = hn::Set(d, r.woop.sy), sz = hn::Set(d, r.woop.sz);
    const V zero = hn::Zero(d), vtmin = hn::Set(d, r.tmin), vtmax = hn::Set(d, tmax);
    const bool tmin_nonnegative = r.tmin >= 0.0f;
    uint32_t bits = 0, fallback = 0;
    for (size_t c = 0; c < kLanes; c += kN) {
        const V a_kz = hn::Sub(hn::Load(d, b.v[0][kz] + c), o_kz);
        const V b_kz = hn::Sub(hn::Load(d, b.v[1][kz] + c), o_kz);
        const V c_kz = hn::Sub(hn::Load(d, b.v[2][kz] + c), o_kz);
        const V ax = hn::Sub(hn::Sub(hn::Load(d, b.v[0][kx] + c), o_kx), hn::Mul(sx, a_kz));
        const V ay = hn::Sub(hn::Sub(hn::Load(d, b.v[0][ky] + c), o_ky), hn::Mul(sy, a_kz));
        const V bx = hn::Sub(hn::Sub(hn::Load(d, b.v[1][kx] + c), o_kx), hn::Mul(sx, b_kz));
        const V by = hn::Sub(hn::Sub(hn::Load(d, b.v[1][ky] + c), o_ky), hn::Mul(sy, b_kz));
        const V cx = hn::Sub(hn::Sub(hn::Load(d, b.v[2][kx] + c), o_kx), hn::Mul(sx, c_kz));
        const V cy = hn::Sub(hn::Sub(hn::Load(d, b.v[2][ky] + c), o_ky), hn::Mul(sy, c_kz));
        const V u = hn::Sub(hn::Mul(cx, by), hn::Mul(cy, bx));
        const V v = hn::Sub(hn::Mul(ax, cy), hn::Mul(ay, cx));
        const V w = hn::Sub(hn::Mul(bx, ay), hn::Mul(by, ax));
        const M any_zero = hn::Or(hn::Or(hn::Eq(u, zero), hn::Eq(v, zero)), hn::Eq(w, zero));
        const M negative = hn::Or(hn::Or(hn::Lt(u, zero), hn::Lt(v, zero)), hn::Lt(w, zero));
        const M positive = hn::Or(hn::Or(hn::Gt(u, zero), hn::Gt(v, zero)), hn::Gt(w, zero));
        const V det = hn::Add(hn::Add(u, v), w);
        const V az = hn::Mul(sz, a_kz), bz = hn::Mul(sz, b_kz), cz = hn::Mul(sz, c_kz);
        const V t_scaled = hn::Add(hn::Add(hn::Mul(u, az), hn::Mul(v, bz)), hn::Mul(w, cz));
        const V inv_det = hn::Div(hn::Set(d, 1.0f), det);
        const V t = hn::Mul(t_scaled, inv_det);
        M ok = hn::AndNot(hn::And(negative, positive), hn::Ne(det, zero));
        if (tmin_nonnegative) {
            const M behind = hn::Or(hn::And(hn::Lt(t_scaled, zero), hn::Gt(det, zero)),
                                    hn::And(hn::Gt(t_scaled, zero), hn::Lt(det, zero)));
            ok = hn::AndNot(behind, ok);
        }
        ok = hn::And(ok, hn::And(hn::Ge(t, vtmin), hn::Le(t, vtmax)));
        hn::Store(t, d, out.t + c);
        hn::Store(hn::Mul(v, inv_det), d, out.u + c);
        hn::Store(hn::Mul(w, inv_det), d, out.v + c);
        bits |= mask_bits(ok) << c;
        fallback |= mask_bits(any_zero) << c;
    }
    bits &= live;
    fallback &= live;
    // An edge function of exactly zero: the scalar test, with its double-precision recomputation.
    if (fallback) bits = watertight_fallback(b, fallback, bits, r, tmax, out);
    out.bits = bits;
}

/// core::intersect_moller_trumbore on the block's `live` lanes.
HWY_INLINE void moller_trumbore_block(const TriangleBlock& b, uint32_t live, const core::RayData& r, float tmax,
                                      BlockHits& out) {
    const D d;
    const V dx = hn::Set(d, r.dir.x), dy = hn::Set(d, r.dir.y), dz = hn::Set(d, r.dir.z);
    const V ox = hn::Set(d, r.origin.x), oy = hn::Set(d, r.origin.y), oz = hn::Set(d, r.origin.z);
    const V zero = hn::Zero(d), one = hn::Set(d, 1.0f), eps = hn::Set(d, 1e-8f);
    const V vtmin = hn::Set(d, r.tmin), vtmax = hn::Set(d, tmax);
    uint32_t bits = 0;
    for (size_t c = 0; c < kLanes; c += kN) {
        const V v0x = hn::Load(d, b.v[0][0] + c), v0y = hn::Load(d, b.v[0][1] + c), v0z = hn::Load(d, b.v[0][2] + c);
        const V e1x = hn::Sub(hn::Load(d, b.v[1][0] + c), v0x), e1y = hn::Sub(hn::Load(d, b.v[1][1] + c), v0y),
                e1z = hn::Sub(hn::Load(d, b.v[1][2] + c), v0z);
        const V e2x = hn::Sub(hn::Load(d, b.v[2][0] + c), v0x), e2y = hn::Sub(hn::Load(d, b.v[2][1] + c), v0y),
                e2z = hn::Sub(hn::Load(d, b.v[2][2] + c), v0z);
        // pvec = cross(dir, e2), det = dot(e1, pvec) (core/math/vec.h, summed left to right)
        const V px = hn::Sub(hn::Mul(dy, e2z), hn::Mul(dz, e2y));
        const V py = hn::Sub(hn::Mul(dz, e2x), hn::Mul(dx, e2z));
        const V pz = hn::Sub(hn::Mul(dx, e2y), hn::Mul(dy, e2x));
        const V det = hn::Add(hn::Add(hn::Mul(e1x, px), hn::Mul(e1y, py)), hn::Mul(e1z, pz));
        const V inv_det = hn::Div(one, det);
        const V sx = hn::Sub(ox, v0x), sy = hn::Sub(oy, v0y), sz = hn::Sub(oz, v0z);
        const V u = hn::Mul(hn::Add(hn::Add(hn::Mul(sx, px), hn::Mul(sy, py)), hn::Mul(sz, pz)), inv_det);
        // qvec = cross(s, e1)
        const V qx = hn::Sub(hn::Mul(sy, e1z), hn::Mul(sz, e1y));
        const V qy = hn::Sub(hn::Mul(sz, e1x), hn::Mul(sx, e1z));
        const V qz = hn::Sub(hn::Mul(sx, e1y), hn::Mul(sy, e1x));
        const V v = hn::Mul(hn::Add(hn::Add(hn::Mul(dx, qx), hn::Mul(dy, qy)), hn::Mul(dz, qz)), inv_det);
        const V t = hn::Mul(hn::Add(hn::Add(hn::Mul(e2x, qx), hn::Mul(e2y, qy)), hn::Mul(e2z, qz)), inv_det);
        const M reject = hn::Or(hn::Or(hn::Le(hn::Abs(det), eps), hn::Or(hn::Lt(u, zero), hn::Gt(u, one))),
                                hn::Or(hn::Lt(v, zero), hn::Gt(hn::Add(u, v), one)));
        const M ok = hn::AndNot(reject, hn::And(hn::Ge(t, vtmin), hn::Le(t, vtmax)));
        hn::Store(t, d, out.t + c);
        hn::Store(u, d, out.u + c);
        hn::Store(v, d, out.v + c);
        bits |= mask_bits(ok) << c;
    }
    out.bits = bits & live;
}

template <core::TestKind kTest>
HWY_INLINE void intersect_block(const TriangleBlock& b, uint32_t live, const core::RayData& r, float tmax,
                                BlockHits& out) {
    if constexpr (kTest == core::TestKind::watertight) watertight_block(b, live, r, tmax, out);
    else moller_trumbore_block(b, live, r, tmax, out);
}

/// Calls fn(block, live lanes) for the blocks a leaf's triangles lie in: lanes first..first+count
/// of the tree's lane sequence (block k holds lanes 8k..8k+7), a block at a time.
template <class Fn>
HWY_INLINE bool for_each_leaf_block(const TriangleBlock* blocks, uint32_t ref, uint32_t count, Fn&& fn) {
    const uint32_t first = ref & ~kLeafFlag, end = first + count;
    for (uint32_t lane = first; lane < end;) {
        const uint32_t lo = lane % kLanes, n = end - lane < kLanes - lo ? end - lane : kLanes - lo;
        if (fn(blocks[lane / kLanes], ((1u << n) - 1u) << lo)) return true;
        lane += n;
    }
    return false;
}

/// A node's entered children `bits` (n of them) as entries sorted by entry distance, nearest
/// first (gathered, then an insertion sort: at most 8). Returns n.
HWY_INLINE uint32_t sorted_children(const Simd8Node& node, const float* t_entry, uint32_t bits, Entry* e) {
    uint32_t n = 0;
    for (; bits; bits &= bits - 1) {
        const uint32_t j = static_cast<uint32_t>(__builtin_ctz(bits));
        e[n++] = Entry{node.child[j], node.count[j], t_entry[j]};
    }
    for (uint32_t i = 1; i < n; ++i) {
        const Entry x = e[i];
        uint32_t k = i;
        for (; k > 0 && e[k - 1].t > x.t; --k) e[k] = e[k - 1];
        e[k] = x;
    }
    return n;
}

/// Of exactly two entered children `bits`, the lane taken next (the nearer; a tie takes the lower
/// lane) and the lane pushed: one compare instead of the gather and sort.
HWY_INLINE void order_two(uint32_t bits, const float* t_entry, uint32_t& next, uint32_t& other) {
    const uint32_t a = static_cast<uint32_t>(__builtin_ctz(bits));
    const uint32_t b = static_cast<uint32_t>(__builtin_ctz(bits & (bits - 1)));
    const bool a_next = t_entry[a] <= t_entry[b];
    next = a_next ? a : b;
    other = a_next ? b : a;
}

/// Whether a leaf (kLeafFlag | first lane, `count` triangles) holds a hit other than `ignore`.
template <core::TestKind kTest>
HWY_INLINE bool leaf_hit(const TriangleBlock* blocks, uint32_t ref, uint32_t count, const core::RayData& ray,
                         float tmax, uint32_t ignore) {
    BlockHits hits;
    return for_each_leaf_block(blocks, ref, count, [&](const TriangleBlock& b, uint32_t live) {
        intersect_block<kTest>(b, live, ray, tmax, hits);
        while (hits.bits) {
            const uint32_t k = static_cast<uint32_t>(__builtin_ctz(hits.bits));
            hits.bits &= hits.bits - 1;
            if (b.id[k] != ignore) return true;
        }
        return false;
    });
}

/// The closest hit: a node's entered children (leaves too) sorted nearest first, the nearest taken
/// next and the others pushed, an entry popped beyond the best hit skipped (core::entry_within);
/// `best` gets the hit core::hit_precedes puts first.
template <core::TestKind kTest, bool kCount = false>
void closest_walk(const Simd8Bvh& wide, const core::RayData& ray, core::SlotHit& best, core::TraversalStatus& status,
                  Simd8Counts* counts = nullptr) {
    const RayLanes lanes = ray_lanes(ray);
    const Simd8Node* nodes = wide.nodes.data();
    const TriangleBlock* blocks = wide.blocks.data();
    float tmax = ray.tmax;
    Entry stack[kStackSize];
    uint32_t sp = 0;
    Entry cur{0u, 0u, 0.0f};
    alignas(32) float t_entry[kWidth];
    BlockHits hits;
    for (;;) {
        if (!(cur.ref & kLeafFlag)) {
            const Simd8Node& node = nodes[cur.ref];
            if constexpr (kCount) ++counts->nodes;
            uint32_t bits = intersect_children(node, lanes, tmax, t_entry);
            if (bits != 0) {
                // One child entered (the most common case) or two: no gather and sort (1.02-1.09x on
                // primary rays, docs/performance.md, issue 15).
                if ((bits & (bits - 1)) == 0) {
                    const uint32_t j = static_cast<uint32_t>(__builtin_ctz(bits));
                    cur = Entry{node.child[j], node.count[j], t_entry[j]};
                    continue;
                }
                if (std::popcount(bits) == 2) {
                    if (sp + 1 > kStackSize) {
                        status.stack_overflow = true;
                        return;
                    }
                    uint32_t next, other;
                    order_two(bits, t_entry, next, other);
                    stack[sp++] = Entry{node.child[other], node.count[other], t_entry[other]};
                    cur = Entry{node.child[next], node.count[next], t_entry[next]};
                    continue;
                }
                Entry found[kWidth];
                const uint32_t n = sorted_children(node, t_entry, bits, found);
                if (sp + n - 1 > kStackSize) {
                    status.stack_overflow = true;
                    return;
                }
                for (uint32_t k = n; k-- > 1;) stack[sp++] = found[k];
                cur = found[0];
                continue;
            }
        } else {
            if constexpr (kCount) counts->triangles += cur.count;
            for_each_leaf_block(blocks, cur.ref, cur.count, [&](const TriangleBlock& b, uint32_t live) {
                intersect_block<kTest>(b, live, ray, tmax, hits);
                while (hits.bits) {
                    const uint32_t k = static_cast<uint32_t>(__builtin_ctz(hits.bits));
                    hits.bits &= hits.bits - 1;
                    if (core::hit_precedes(hits.t[k], b.id[k], best.hit.t, best.hit.prim)) {
                        best = core::SlotHit{Hit{hits.t[k], hits.u[k], hits.v[k], b.id[k]}, b.slot[k]};
                        tmax = hits.t[k];
                    }
                }
                return false;
            });
        }
        for (;;) {  // pop the next entry whose box the ray enters no farther than the best hit
            if (sp == 0) return;
            cur = stack[--sp];
            if (core::entry_within(cur.t, tmax)) break;
        }
    }
}

/// Whether the ray hits a triangle other than `ignore`. A node's leaf children are tested as soon
/// as they are found (as traverse_bvh2 does), its inner children taken far side first, which on
/// the standard scenes' AO rays beats nearest first by 1.3-1.5x (the nearest box holds the ray's
/// own surface, which seldom occludes; docs/performance.md). Few branches per node, since the walk
/// is bound by its branches and its chain of dependent loads rather than by arithmetic (1.05-1.13x
/// on AO rays from this shape, docs/performance.md, issue 15): the leaf children come from the
/// node's child row at once, one entered inner child (40% of visits) is taken as it is, more in
/// slot order from the far end (one compare, no sort); only inner nodes are pushed.
template <core::TestKind kTest, bool kCount = false>
bool any_walk(const Simd8Bvh& wide, const core::RayData& ray, uint32_t ignore, core::TraversalStatus& status,
              Simd8Counts* counts = nullptr) {
    const RayLanes lanes = ray_lanes(ray);
    const Simd8Node* nodes = wide.nodes.data();
    const TriangleBlock* blocks = wide.blocks.data();
    const float tmax = ray.tmax;
    uint32_t stack_ref[kStackSize];  // node indices: no entry distance, as no popped entry is skipped
    uint32_t sp = 0, cur = 0;
    alignas(32) float t_entry[kWidth];
    for (;;) {
        const Simd8Node& node = nodes[cur];
        if constexpr (kCount) ++counts->nodes;
        uint32_t bits = intersect_children(node, lanes, tmax, t_entry);
        const uint32_t leaves = leaf_children(node);
        for (uint32_t hit_leaves = bits & leaves; hit_leaves; hit_leaves &= hit_leaves - 1) {
            const uint32_t j = static_cast<uint32_t>(__builtin_ctz(hit_leaves));
            if constexpr (kCount) counts->triangles += node.count[j];
            if (leaf_hit<kTest>(blocks, node.child[j], node.count[j], ray, tmax, ignore)) return true;
        }
        bits &= ~leaves;
        if (bits != 0) {
            if ((bits & (bits - 1)) == 0) {  // one inner child, the most common case
                cur = node.child[__builtin_ctz(bits)];
                prefetch_node(nodes + cur);
                continue;
            }
            if (sp + static_cast<uint32_t>(std::popcount(bits)) - 1 > kStackSize) {
                status.stack_overflow = true;
                return false;
            }
            // Two or more: the farther of the lowest and the highest slot next and the others in
            // slot order from it (for two, the farther first), with no gather and sort: a node's
            // children lie in the BVH2's order, neighbours in space and in memory, and this beat
            // the full farthest-first sort by 1.01-1.11x on AO rays (docs/performance.md, issue 15).
            const uint32_t lo = static_cast<uint32_t>(__builtin_ctz(bits));
            const uint32_t hi = 31u - static_cast<uint32_t>(__builtin_clz(bits));
            if (t_entry[lo] > t_entry[hi]) {  // lowest slot next, then ascending: push the rest descending
                cur = node.child[lo];
                for (bits &= bits - 1; bits;) {
                    const uint32_t j = 31u - static_cast<uint32_t>(__builtin_clz(bits));
                    bits &= ~(1u << j);
                    stack_ref[sp++] = node.child[j];
                    prefetch_node(nodes + node.child[j]);
                }
            } else {  // highest slot next, then descending: push the rest ascending
                cur = node.child[hi];
                for (bits &= ~(1u << hi); bits; bits &= bits - 1) {
                    const uint32_t j = static_cast<uint32_t>(__builtin_ctz(bits));
                    stack_ref[sp++] = node.child[j];
                    prefetch_node(nodes + node.child[j]);
                }
            }
            prefetch_node(nodes + cur);
            continue;
        }
        if (sp == 0) return false;
        cur = stack_ref[--sp];
    }
}

template <core::TestKind kTest>
core::SlotHit closest_hit(const Simd8Bvh& wide, const core::RayData& ray, core::TraversalStatus& status) {
    core::SlotHit best{Hit{ray.tmax, 0.0f, 0.0f, kNoHit}, 0};
    closest_walk<kTest>(wide, ray, best, status);
    return best;
}

template <core::TestKind kTest>
bool any_hit(const Simd8Bvh& wide, const core::RayData& ray, uint32_t ignore, core::TraversalStatus& status) {
    return any_walk<kTest>(wide, ray, ignore, status);
}

core::SlotHit closest_watertight(const Simd8Bvh& w, const core::RayData& r, core::TraversalStatus& s) {
    return closest_hit<core::TestKind::watertight>(w, r, s);
}
core::SlotHit closest_moller_trumbore(const Simd8Bvh& w, const core::RayData& r, core::TraversalStatus& s) {
    return closest_hit<core::TestKind::moller_trumbore>(w, r, s);
}
bool any_watertight(const Simd8Bvh& w, const core::RayData& r, uint32_t ignore, core::TraversalStatus& s) {
    return any_hit<core::TestKind::watertight>(w, r, ignore, s);
}
bool any_moller_trumbore(const Simd8Bvh& w, const core::RayData& r, uint32_t ignore, core::TraversalStatus& s) {
    return any_hit<core::TestKind::moller_trumbore>(w, r, ignore, s);
}
const char* target_name() { return hwy::TargetName(HWY_TARGET); }

/// The traversal with its node fetches and triangle tests counted (traversal_stats).
core::SlotHit counted(const Simd8Bvh& w, const core::RayData& r, bool any, uint32_t ignore, TriangleTest test,
                      Simd8Counts& counts) {
    core::SlotHit best{Hit{r.tmax, 0.0f, 0.0f, kNoHit}, 0};
    core::TraversalStatus status;
    if (any) {
        const bool hit = test == TriangleTest::watertight
                             ? any_walk<core::TestKind::watertight, true>(w, r, ignore, status, &counts)
                             : any_walk<core::TestKind::moller_trumbore, true>(w, r, ignore, status, &counts);
        best.hit.prim = hit ? 0u : kNoHit;
    } else if (test == TriangleTest::watertight) {
        closest_walk<core::TestKind::watertight, true>(w, r, best, status, &counts);
    } else {
        closest_walk<core::TestKind::moller_trumbore, true>(w, r, best, status, &counts);
    }
    return best;
}

}  // namespace HWY_NAMESPACE
}  // namespace bvhforge::cpu
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace bvhforge::cpu {

HWY_EXPORT(closest_watertight);
HWY_EXPORT(closest_moller_trumbore);
HWY_EXPORT(any_watertight);
HWY_EXPORT(any_moller_trumbore);
HWY_EXPORT(target_name);
HWY_EXPORT(counted);

core::SlotHit simd8_counted(const Simd8Bvh& wide, const core::RayData& ray, bool any, uint32_t ignore, TriangleTest test,
                            Simd8Counts& counts) {
    return HWY_DYNAMIC_DISPATCH(counted)(wide, ray, any, ignore, test, counts);
}

bool simd8_available() { return true; }
const char* simd8_target() { return HWY_DYNAMIC_DISPATCH(target_name)(); }

std::vector<std::string> simd8_targets() {
    std::vector<std::string> names;
    for (const int64_t t : hwy::SupportedAndGeneratedTargets()) names.emplace_back(hwy::TargetName(t));
    return names;
}

void simd8_use_target(const std::string& name) {
    if (name.empty()) {
        hwy::SetSupportedTargetsForTest(0);
        return;
    }
    for (const int64_t t : hwy::SupportedAndGeneratedTargets()) {
        if (name == hwy::TargetName(t)) {
            hwy::SetSupportedTargetsForTest(t);
            return;
        }
    }
    throw Error("simd8: instruction set '" + name + "' is not one this CPU runs and the library was built for");
}

core::SlotHit simd8_closest_hit(const Simd8Bvh& wide, const core::RayData& ray, TriangleTest test,
                                core::TraversalStatus& status) {
    return test == TriangleTest::watertight ? HWY_DYNAMIC_DISPATCH(closest_watertight)(wide, ray, status)
                                            : HWY_DYNAMIC_DISPATCH(closest_moller_trumbore)(wide, ray, status);
}

bool simd8_any_hit(const Simd8Bvh& wide, const core::RayData& ray, uint32_t ignore, TriangleTest test,
                   core::TraversalStatus& status) {
    return test == TriangleTest::watertight ? HWY_DYNAMIC_DISPATCH(any_watertight)(wide, ray, ignore, status)
                                            : HWY_DYNAMIC_DISPATCH(any_moller_trumbore)(wide, ray, ignore, status);
}

}  // namespace bvhforge::cpu
#endif  // HWY_ONCE

#else  // no Highway: the layout is not offered (resolved_trace_layout keeps bvh2)

namespace bvhforge::cpu {

bool simd8_available() { return false; }
const char* simd8_target() { return "none"; }
std::vector<std::string> simd8_targets() { return {}; }
core::SlotHit simd8_counted(const Simd8Bvh&, const core::RayData&, bool, uint32_t, TriangleTest, Simd8Counts&) {
    throw Error("the simd8 layout needs a build of bvhforge with Google Highway (libhwy-dev)");
}
void simd8_use_target(const std::string& name) {
    if (!name.empty()) throw Error("the simd8 layout needs a build of bvhforge with Google Highway (libhwy-dev)");
}

core::SlotHit simd8_closest_hit(const Simd8Bvh&, const core::RayData&, TriangleTest, core::TraversalStatus&) {
    throw Error("the simd8 layout needs a build of bvhforge with Google Highway (libhwy-dev)");
}
bool simd8_any_hit(const Simd8Bvh&, const core::RayData&, uint32_t, TriangleTest, core::TraversalStatus&) {
    throw Error("the simd8 layout needs a build of bvhforge with Google Highway (libhwy-dev)");
}

}  // namespace bvhforge::cpu
#endif  // BVHF_HAVE_HWY
