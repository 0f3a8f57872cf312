// Internal to the procedural scene: double-precision math, a deterministic PRNG and noise, and the
// mesh primitives every part of the scene is made of.
//
// Every primitive is a template over an emitter. The Counter emitter only adds up vertex and
// triangle counts (it never evaluates a position), the Writer emitter computes positions and writes
// them at a precomputed offset. Parts are therefore counted exactly, cheaply, by the very code that
// later writes them, and parts can be written in parallel into disjoint ranges.
//
// Determinism: all geometry is computed in double with + - * / sqrt (IEEE correctly rounded, and
// the build disables FMA contraction) plus std::sin / std::cos / std::floor on doubles, and is
// rounded to float exactly once, when a vertex is written. No std:: random distributions.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "bvhforge/types.h"
#include "core/math/bits.h"

namespace bvhforge::procedural {

inline constexpr double kPi = 3.14159265358979323846;

// ---------------------------------------------------------------------------------------------
// Vectors and affine transforms in double.

struct D2 {
    double x, y;
};
struct D3 {
    double x, y, z;
};

inline D2 operator+(D2 a, D2 b) { return {a.x + b.x, a.y + b.y}; }
inline D2 operator-(D2 a, D2 b) { return {a.x - b.x, a.y - b.y}; }
inline D2 operator*(D2 a, double s) { return {a.x * s, a.y * s}; }
inline D3 operator+(D3 a, D3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline D3 operator-(D3 a, D3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline D3 operator-(D3 a) { return {-a.x, -a.y, -a.z}; }
inline D3 operator*(D3 a, double s) { return {a.x * s, a.y * s, a.z * s}; }
inline D3 mul(D3 a, D3 b) { return {a.x * b.x, a.y * b.y, a.z * b.z}; }
inline double dot(D3 a, D3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline D3 cross(D3 a, D3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
inline double length(D3 a) { return std::sqrt(dot(a, a)); }
inline D3 normalize(D3 a) {
    const double l = length(a);
    return l > 0 ? a * (1.0 / l) : a;
}
inline double length(D2 a) { return std::sqrt(a.x * a.x + a.y * a.y); }
inline D3 lerp(D3 a, D3 b, double t) { return a + (b - a) * t; }
inline double lerp(double a, double b, double t) { return a + (b - a) * t; }
inline double clampd(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }
inline double smoothstep(double e0, double e1, double x) {
    const double t = clampd((x - e0) / (e1 - e0), 0.0, 1.0);
    return t * t * (3.0 - 2.0 * t);
}

/// p -> M p + t, M row-major.
struct Xf {
    double m[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    D3 t{0, 0, 0};

    D3 operator()(D3 p) const {
        return {m[0] * p.x + m[1] * p.y + m[2] * p.z + t.x, m[3] * p.x + m[4] * p.y + m[5] * p.z + t.y,
                m[6] * p.x + m[7] * p.y + m[8] * p.z + t.z};
    }
    D3 dir(D3 p) const {
        return {m[0] * p.x + m[1] * p.y + m[2] * p.z, m[3] * p.x + m[4] * p.y + m[5] * p.z,
                m[6] * p.x + m[7] * p.y + m[8] * p.z};
    }
};

/// (a * b)(p) = a(b(p)).
inline Xf operator*(const Xf& a, const Xf& b) {
    Xf r;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            r.m[3 * i + j] = a.m[3 * i + 0] * b.m[0 + j] + a.m[3 * i + 1] * b.m[3 + j] + a.m[3 * i + 2] * b.m[6 + j];
    r.t = a(b.t);
    return r;
}
inline Xf translate(D3 d) {
    Xf x;
    x.t = d;
    return x;
}
inline Xf scale(D3 s) {
    Xf x;
    x.m[0] = s.x;
    x.m[4] = s.y;
    x.m[8] = s.z;
    return x;
}
inline Xf scale(double s) { return scale(D3{s, s, s}); }
/// Rotation about +Y by `a` radians (x towards -z).
inline Xf rot_y(double a) {
    const double c = std::cos(a), s = std::sin(a);
    Xf x;
    x.m[0] = c, x.m[2] = s, x.m[6] = -s, x.m[8] = c;
    return x;
}
inline Xf rot_x(double a) {
    const double c = std::cos(a), s = std::sin(a);
    Xf x;
    x.m[4] = c, x.m[5] = -s, x.m[7] = s, x.m[8] = c;
    return x;
}
inline Xf rot_z(double a) {
    const double c = std::cos(a), s = std::sin(a);
    Xf x;
    x.m[0] = c, x.m[1] = -s, x.m[3] = s, x.m[4] = c;
    return x;
}
/// Maps local x, y, z onto the columns u, v, w, then adds origin.
inline Xf basis(D3 u, D3 v, D3 w, D3 origin) {
    Xf x;
    x.m[0] = u.x, x.m[1] = v.x, x.m[2] = w.x;
    x.m[3] = u.y, x.m[4] = v.y, x.m[5] = w.y;
    x.m[6] = u.z, x.m[7] = v.z, x.m[8] = w.z;
    x.t = origin;
    return x;
}
/// A frame whose local +Y is `axis` (unit), for tubes and branches.
inline Xf frame_along(D3 axis, D3 origin) {
    const D3 ref = std::fabs(axis.y) < 0.9 ? D3{0, 1, 0} : D3{1, 0, 0};
    const D3 u = normalize(cross(ref, axis));
    const D3 w = cross(u, axis);
    return basis(u, axis, w, origin);
}

// ---------------------------------------------------------------------------------------------
// PRNG (splitmix64) and hashing; identical on every platform.

inline uint64_t mix64(uint64_t z) {
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}
inline uint64_t hash_combine(uint64_t a, uint64_t b) { return mix64(a * 0x9E3779B97F4A7C15ull + mix64(b + 0x632BE59BD9B4E019ull)); }

class Rng {
public:
    explicit Rng(uint64_t seed) : state_(mix64(seed ^ 0xD1B54A32D192ED03ull)) {}
    uint64_t next() {
        state_ += 0x9E3779B97F4A7C15ull;
        return mix64(state_);
    }
    /// Uniform in [0, 1) with 53 random bits.
    double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
    double range(double lo, double hi) { return lo + (hi - lo) * uniform(); }
    /// Uniform integer in [0, n).
    uint32_t below(uint32_t n) { return static_cast<uint32_t>(((next() >> 32) * n) >> 32); }
    bool chance(double p) { return uniform() < p; }

private:
    uint64_t state_;
};

inline uint32_t hash_u32(uint32_t x) { return core::lowbias32(x); }

// ---------------------------------------------------------------------------------------------
// Gradient noise (Perlin 2002 "improved noise": quintic fade, 12 edge gradients) on a hashed
// lattice instead of a permutation table, so any seed gives an independent field.

inline double noise_grad(uint32_t h, double x, double y, double z) {
    switch (h & 15u) {
        case 0: return x + y;
        case 1: return -x + y;
        case 2: return x - y;
        case 3: return -x - y;
        case 4: return x + z;
        case 5: return -x + z;
        case 6: return x - z;
        case 7: return -x - z;
        case 8: return y + z;
        case 9: return -y + z;
        case 10: return y - z;
        case 11: return -y - z;
        case 12: return x + y;
        case 13: return -y + z;
        case 14: return -x + y;
        default: return -y - z;
    }
}

inline uint32_t lattice_hash(int32_t x, int32_t y, int32_t z, uint32_t seed) {
    return hash_u32(static_cast<uint32_t>(x) * 0x8DA6B343u + static_cast<uint32_t>(y) * 0xD8163841u +
                    static_cast<uint32_t>(z) * 0xCB1AB31Fu + seed);
}

/// Gradient noise in about [-1, 1].
inline double noise3(D3 p, uint32_t seed) {
    const double fx = std::floor(p.x), fy = std::floor(p.y), fz = std::floor(p.z);
    const int32_t ix = static_cast<int32_t>(fx), iy = static_cast<int32_t>(fy), iz = static_cast<int32_t>(fz);
    const double x = p.x - fx, y = p.y - fy, z = p.z - fz;
    auto fade = [](double t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); };
    const double u = fade(x), v = fade(y), w = fade(z);
    auto g = [&](int dx, int dy, int dz) {
        return noise_grad(lattice_hash(ix + dx, iy + dy, iz + dz, seed), x - dx, y - dy, z - dz);
    };
    const double x00 = lerp(g(0, 0, 0), g(1, 0, 0), u), x10 = lerp(g(0, 1, 0), g(1, 1, 0), u);
    const double x01 = lerp(g(0, 0, 1), g(1, 0, 1), u), x11 = lerp(g(0, 1, 1), g(1, 1, 1), u);
    return lerp(lerp(x00, x10, v), lerp(x01, x11, v), w);
}

/// Fractal sum of `octaves` noise layers (lacunarity 2, gain 0.5).
inline double fbm(D3 p, int octaves, uint32_t seed) {
    double sum = 0, amp = 0.5, freq = 1;
    for (int o = 0; o < octaves; ++o) {
        sum += amp * noise3(p * freq, seed + 0x9E37u * static_cast<uint32_t>(o));
        amp *= 0.5;
        freq *= 2.0;
    }
    return sum;
}

// ---------------------------------------------------------------------------------------------
// Emitters.

/// Counts what a part would emit; evaluates no positions.
struct Counter {
    static constexpr bool kWrite = false;
    uint64_t nv = 0, nt = 0;
    Xf xf;
    uint32_t vert(D3) { return static_cast<uint32_t>(nv++); }
    void tri(uint32_t, uint32_t, uint32_t) { ++nt; }
    void quad(uint32_t, uint32_t, uint32_t, uint32_t) { nt += 2; }
};

/// Writes a part's vertices and triangles at its precomputed offsets.
struct Writer {
    static constexpr bool kWrite = true;
    Vec3* out_v = nullptr;
    TriangleIndices* out_t = nullptr;
    uint32_t vbase = 0;  ///< global index of the part's first vertex
    uint64_t cap_v = 0, cap_t = 0;  ///< room reserved for the part; nothing is written past it
    uint64_t nv = 0, nt = 0;
    Xf xf;
    uint32_t vert(D3 p) {
        const D3 q = xf(p);
        if (nv < cap_v) out_v[nv] = Vec3{static_cast<float>(q.x), static_cast<float>(q.y), static_cast<float>(q.z)};
        return vbase + static_cast<uint32_t>(nv++);
    }
    void tri(uint32_t a, uint32_t b, uint32_t c) {
        if (nt < cap_t) out_t[nt] = TriangleIndices{a, b, c};
        ++nt;
    }
    void quad(uint32_t a, uint32_t b, uint32_t c, uint32_t d) {
        tri(a, b, c);
        tri(a, c, d);
    }
};

/// Composes a local transform onto the emitter's for the scope's lifetime.
template <class E>
class Local {
public:
    Local(E& e, const Xf& local) : e_(e), saved_(e.xf) { e.xf = saved_ * local; }
    ~Local() { e_.xf = saved_; }
    Local(const Local&) = delete;
    Local& operator=(const Local&) = delete;

private:
    E& e_;
    Xf saved_;
};

// ---------------------------------------------------------------------------------------------
// Primitives.

enum SurfaceFlags : unsigned { kWrapU = 1, kWrapV = 2, kPole0 = 4, kPole1 = 8 };

/// A (nu x nv)-cell parametric surface with shared vertices. f(i, j) gives the point at column i
/// (0..nu, or 0..nu-1 when wrapped in u) and row j (0..nv). A pole row (row 0 with kPole0, row nv
/// with kPole1) is one vertex f(0, j) joined to the next row by a fan, so no triangle degenerates.
template <class E, class F>
void surface(E& e, int nu, int nv, unsigned flags, F&& f) {
    const bool wu = flags & kWrapU, wv = flags & kWrapV;
    const bool p0 = (flags & kPole0) && !wv, p1 = (flags & kPole1) && !wv;
    const int rows = wv ? nv : nv + 1;
    const int cols = wu ? nu : nu + 1;
    if constexpr (!E::kWrite) {
        e.nv += static_cast<uint64_t>(rows - p0 - p1) * cols + p0 + p1;
        e.nt += 2ull * nu * nv - static_cast<uint64_t>(nu) * (p0 + p1);
        return;
    } else {
        const uint32_t start = static_cast<uint32_t>(e.vbase + e.nv);
        auto is_pole = [&](int j) { return (p0 && j == 0) || (p1 && j == nv); };
        auto row_base = [&](int j) -> uint32_t {
            return start + static_cast<uint32_t>(p0 && j > 0 ? 1 + (j - 1) * cols : j * cols);
        };
        for (int j = 0; j < rows; ++j) {
            if (is_pole(j)) {
                e.vert(f(0, j));
            } else {
                for (int i = 0; i < cols; ++i) e.vert(f(i, j));
            }
        }
        for (int j = 0; j < nv; ++j) {
            const int j1 = (j + 1) % rows;
            const uint32_t r0 = row_base(j), r1 = row_base(j1);
            for (int i = 0; i < nu; ++i) {
                const uint32_t i1 = static_cast<uint32_t>(wu ? (i + 1) % nu : i + 1), ii = static_cast<uint32_t>(i);
                if (is_pole(j)) e.tri(r0, r1 + i1, r1 + ii);
                else if (is_pole(j1)) e.tri(r0 + ii, r0 + i1, r1);
                else e.quad(r0 + ii, r0 + i1, r1 + i1, r1 + ii);
            }
        }
    }
}

/// Cosines and sines of 2*pi*i/n for i = 0..n (the last repeats the first exactly).
inline void ring_table(int n, std::vector<double>& c, std::vector<double>& s, double a0 = 0.0, double span = 2 * kPi) {
    c.resize(n + 1);
    s.resize(n + 1);
    for (int i = 0; i <= n; ++i) {
        const double a = a0 + span * static_cast<double>(i) / n;
        c[i] = std::cos(a);
        s[i] = std::sin(a);
    }
    if (span == 2 * kPi) c[n] = c[0], s[n] = s[0];
}

/// Surface of revolution about +Y: profile points (r, y), r > 0 except where a pole is asked for
/// at an end (then that end's r is ignored and the pole sits on the axis).
template <class E>
void lathe(E& e, int nu, const std::vector<D2>& profile, unsigned poles = 0) {
    const int nv = static_cast<int>(profile.size()) - 1;
    if constexpr (!E::kWrite) {
        surface(e, nu, nv, kWrapU | poles, [](int, int) { return D3{}; });
    } else {
        std::vector<double> c, s;
        ring_table(nu, c, s);
        surface(e, nu, nv, kWrapU | poles, [&](int i, int j) {
            const D2 p = profile[j];
            const bool pole = ((poles & kPole0) && j == 0) || ((poles & kPole1) && j == nv);
            if (pole) return D3{0, p.y, 0};
            return D3{p.x * c[i], p.y, p.x * s[i]};
        });
    }
}

/// A cylinder (open ends) of radius r from y0 to y1.
template <class E>
void cylinder(E& e, int nu, double r, double y0, double y1, int nv = 1) {
    std::vector<D2> prof;
    for (int j = 0; j <= nv; ++j) prof.push_back({r, lerp(y0, y1, static_cast<double>(j) / nv)});
    lathe(e, nu, prof);
}

/// A torus about +Y through the origin: major radius R, nu x nv cells, minor radius
/// minor(i, j) at cell corner (i, j) (a constant for a plain torus, a function for ridged rings).
template <class E, class Minor>
void torus_with(E& e, int nu, int nv, double R, Minor&& minor) {
    if constexpr (!E::kWrite) {
        surface(e, nu, nv, kWrapU | kWrapV, [](int, int) { return D3{}; });
    } else {
        std::vector<double> cu, su, cv, sv;
        ring_table(nu, cu, su);
        ring_table(nv, cv, sv);
        surface(e, nu, nv, kWrapU | kWrapV, [&](int i, int j) {
            const double r = minor(i, j);
            const double rad = R + r * cv[j];
            return D3{rad * cu[i], r * sv[j], rad * su[i]};
        });
    }
}

/// A torus about +Y through the origin: major radius R, minor radius r, nu x nv cells.
template <class E>
void torus(E& e, int nu, int nv, double R, double r) {
    torus_with(e, nu, nv, R, [r](int, int) { return r; });
}

/// Eight corners, bit 0 = +x, bit 1 = +y, bit 2 = +z: 8 vertices, 12 triangles.
template <class E>
void hexa(E& e, const D3 (&p)[8]) {
    uint32_t v[8];
    for (int i = 0; i < 8; ++i) v[i] = e.vert(p[i]);
    e.quad(v[0], v[4], v[6], v[2]);  // -x
    e.quad(v[1], v[3], v[7], v[5]);  // +x
    e.quad(v[0], v[1], v[5], v[4]);  // -y
    e.quad(v[2], v[6], v[7], v[3]);  // +y
    e.quad(v[0], v[2], v[3], v[1]);  // -z
    e.quad(v[4], v[5], v[7], v[6]);  // +z
}

template <class E>
void box(E& e, D3 lo, D3 hi) {
    const D3 p[8] = {{lo.x, lo.y, lo.z}, {hi.x, lo.y, lo.z}, {lo.x, hi.y, lo.z}, {hi.x, hi.y, lo.z},
                     {lo.x, lo.y, hi.z}, {hi.x, lo.y, hi.z}, {lo.x, hi.y, hi.z}, {hi.x, hi.y, hi.z}};
    hexa(e, p);
}

/// A box with every edge chamfered by c: 24 vertices, 44 triangles.
template <class E>
void cbox(E& e, D3 lo, D3 hi, double c) {
    const double l[3] = {lo.x, lo.y, lo.z}, h[3] = {hi.x, hi.y, hi.z};
    const double ext = std::fmin(h[0] - l[0], std::fmin(h[1] - l[1], h[2] - l[2]));
    c = std::fmin(c, 0.3 * ext);
    // Vertex of face (axis a, side s) at the corner whose bits (per axis) are `bit`.
    uint32_t base = 0;
    for (int a = 0; a < 3; ++a)
        for (int s = 0; s < 2; ++s)
            for (int b2 = 0; b2 < 2; ++b2)
                for (int b1 = 0; b1 < 2; ++b1) {
                    const int a1 = (a + 1) % 3, a2 = (a + 2) % 3;
                    double q[3];
                    q[a] = s ? h[a] : l[a];
                    q[a1] = b1 ? h[a1] - c : l[a1] + c;
                    q[a2] = b2 ? h[a2] - c : l[a2] + c;
                    const uint32_t id = e.vert(D3{q[0], q[1], q[2]});
                    if (a == 0 && s == 0 && b1 == 0 && b2 == 0) base = id;
                }
    auto fv = [&](int a, const int bit[3]) {
        return base + static_cast<uint32_t>((a * 2 + bit[a]) * 4 + bit[(a + 1) % 3] + 2 * bit[(a + 2) % 3]);
    };
    // Faces.
    for (int a = 0; a < 3; ++a)
        for (int s = 0; s < 2; ++s) {
            const uint32_t f0 = base + static_cast<uint32_t>((a * 2 + s) * 4);
            e.quad(f0 + 0, f0 + 1, f0 + 3, f0 + 2);
        }
    // Edge chamfers: the edge along axis a at bits (b1, b2) of the other two axes.
    for (int a = 0; a < 3; ++a)
        for (int b1 = 0; b1 < 2; ++b1)
            for (int b2 = 0; b2 < 2; ++b2) {
                const int a1 = (a + 1) % 3, a2 = (a + 2) % 3;
                int c0[3], c1[3];
                c0[a] = 0, c1[a] = 1;
                c0[a1] = c1[a1] = b1;
                c0[a2] = c1[a2] = b2;
                e.quad(fv(a1, c0), fv(a1, c1), fv(a2, c1), fv(a2, c0));
            }
    // Corner triangles.
    for (int k = 0; k < 8; ++k) {
        const int bit[3] = {k & 1, (k >> 1) & 1, (k >> 2) & 1};
        e.tri(fv(0, bit), fv(1, bit), fv(2, bit));
    }
}

/// A slab on y in [lo.y, hi.y] whose top edges are bevelled by b (floor tiles, steps, dais):
/// 12 vertices, 18 triangles (no bottom face).
template <class E>
void slab(E& e, D3 lo, D3 hi, double b) {
    b = std::fmin(b, 0.3 * std::fmin(hi.y - lo.y, std::fmin(hi.x - lo.x, hi.z - lo.z)));
    const double xs[2] = {lo.x, hi.x}, zs[2] = {lo.z, hi.z}, xi[2] = {lo.x + b, hi.x - b}, zi[2] = {lo.z + b, hi.z - b};
    const int order[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    uint32_t bot[4], mid[4], top[4];
    for (int k = 0; k < 4; ++k) bot[k] = e.vert(D3{xs[order[k][0]], lo.y, zs[order[k][1]]});
    for (int k = 0; k < 4; ++k) mid[k] = e.vert(D3{xs[order[k][0]], hi.y - b, zs[order[k][1]]});
    for (int k = 0; k < 4; ++k) top[k] = e.vert(D3{xi[order[k][0]], hi.y, zi[order[k][1]]});
    e.quad(top[0], top[3], top[2], top[1]);
    for (int k = 0; k < 4; ++k) {
        const int k1 = (k + 1) % 4;
        e.quad(mid[k], mid[k1], top[k1], top[k]);
        e.quad(bot[k], bot[k1], mid[k1], mid[k]);
    }
}

// Icosahedron: 12 vertices, 20 faces, 30 edges.
struct Icosahedron {
    D3 v[12];
    int f[20][3];
    int edge_id[12][12];
    int edges[30][2];
    Icosahedron() {
        const double t = (1.0 + std::sqrt(5.0)) / 2.0, s = 1.0 / std::sqrt(1.0 + t * t);
        const D3 raw[12] = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                            {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
        for (int i = 0; i < 12; ++i) v[i] = raw[i] * s;
        const int faces[20][3] = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                                  {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
                                  {3, 8, 9},  {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
        for (int i = 0; i < 12; ++i)
            for (int j = 0; j < 12; ++j) edge_id[i][j] = -1;
        int ne = 0;
        for (int k = 0; k < 20; ++k)
            for (int c = 0; c < 3; ++c) {
                f[k][c] = faces[k][c];
                const int a = faces[k][c], b = faces[k][(c + 1) % 3];
                if (edge_id[a][b] < 0) {
                    edges[ne][0] = a < b ? a : b;
                    edges[ne][1] = a < b ? b : a;
                    edge_id[a][b] = edge_id[b][a] = ne++;
                }
            }
    }
};
inline const Icosahedron& icosahedron() {
    static const Icosahedron ico;
    return ico;
}

/// Geodesic sphere of frequency n (every icosahedron face cut into n*n triangles), vertices shared
/// across face edges: 10n^2+2 vertices, 20n^2 triangles. f(unit direction) gives the point.
template <class E, class F>
void icosphere(E& e, int n, F&& f) {
    if constexpr (!E::kWrite) {
        e.nv += 10ull * n * n + 2;
        e.nt += 20ull * n * n;
        return;
    } else {
        const Icosahedron& ico = icosahedron();
        const uint32_t start = static_cast<uint32_t>(e.vbase + e.nv);
        const double inv = 1.0 / n;
        for (int i = 0; i < 12; ++i) e.vert(f(ico.v[i]));
        for (int k = 0; k < 30; ++k) {
            const D3 a = ico.v[ico.edges[k][0]], b = ico.v[ico.edges[k][1]];
            for (int s = 1; s < n; ++s) e.vert(f(normalize(lerp(a, b, s * inv))));
        }
        const uint32_t per_face = static_cast<uint32_t>((n - 1) * (n - 2) / 2);
        const uint32_t face_start = start + 12 + 30 * static_cast<uint32_t>(n - 1);
        for (int k = 0; k < 20; ++k) {
            const D3 A = ico.v[ico.f[k][0]], B = ico.v[ico.f[k][1]], C = ico.v[ico.f[k][2]];
            for (int j = 1; j <= n - 2; ++j)
                for (int i = 1; i <= n - 1 - j; ++i) e.vert(f(normalize(A + (B - A) * (i * inv) + (C - A) * (j * inv))));
        }
        for (int k = 0; k < 20; ++k) {
            const int a = ico.f[k][0], b = ico.f[k][1], c = ico.f[k][2];
            auto edge_vertex = [&](int from, int to, int pos) -> uint32_t {  // pos steps from `from`
                const int id = ico.edge_id[from][to];
                const int p = from < to ? pos : n - pos;
                return start + 12 + static_cast<uint32_t>(id * (n - 1) + p - 1);
            };
            auto idx = [&](int i, int j) -> uint32_t {
                if (i == 0 && j == 0) return start + a;
                if (i == n && j == 0) return start + b;
                if (i == 0 && j == n) return start + c;
                if (j == 0) return edge_vertex(a, b, i);
                if (i == 0) return edge_vertex(a, c, j);
                if (i + j == n) return edge_vertex(b, c, j);
                const int off = (j - 1) * (n - 1) - (j - 1) * j / 2;
                return face_start + static_cast<uint32_t>(k) * per_face + static_cast<uint32_t>(off + i - 1);
            };
            for (int j = 0; j < n; ++j)
                for (int i = 0; i + j < n; ++i) {
                    e.tri(idx(i, j), idx(i + 1, j), idx(i, j + 1));
                    if (i + j < n - 1) e.tri(idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1));
                }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Panels: a planar wall piece between an outer boundary and an opening, extruded to a thickness.
// Both boundaries are sampled along the same rays from a centre C, so the face is a strip of
// quads (long thin triangles near the corners, as in real architecture models).

/// Pseudo-angle of a direction in [0, 4), monotone in the true angle; exact arithmetic only.
inline double pseudo_angle(D2 d) {
    if (d.y >= 0) return d.x >= 0 ? d.y / (d.x + d.y) : 1.0 + (-d.x) / (-d.x + d.y);
    return d.x < 0 ? 2.0 + (-d.y) / (-d.x - d.y) : 3.0 + d.x / (d.x - d.y);
}

/// Point where the ray c + t d (t > 0) leaves the rectangle [lo, hi] (c inside).
inline D2 ray_rect(D2 c, D2 d, D2 lo, D2 hi) {
    double t = 1e300;
    if (d.x > 0) t = std::fmin(t, (hi.x - c.x) / d.x);
    if (d.x < 0) t = std::fmin(t, (lo.x - c.x) / d.x);
    if (d.y > 0) t = std::fmin(t, (hi.y - c.y) / d.y);
    if (d.y < 0) t = std::fmin(t, (lo.y - c.y) / d.y);
    return c + d * t;
}

/// Sorted, de-duplicated sample directions: `arc` evenly spaced directions over [a0, a0 + span]
/// (endpoints included) plus the extra directions (corners of either boundary).
std::vector<D2> panel_directions(int arc, double a0, double span, const std::vector<D2>& extra, bool closed);

/// Face strip between inner[k] and outer[k] (k along the directions), at local z = 0 and z =
/// depth, plus the opening's reveal. Closed: the last sample joins the first.
template <class E>
void panel(E& e, const std::vector<D2>& inner, const std::vector<D2>& outer, bool closed, double depth) {
    const int m = static_cast<int>(inner.size());
    const int cells = closed ? m : m - 1;
    if constexpr (!E::kWrite) {
        e.nv += 4ull * m;
        e.nt += 6ull * cells;
        return;
    } else {
        const uint32_t fi = e.vert(D3{inner[0].x, inner[0].y, 0});
        for (int k = 1; k < m; ++k) e.vert(D3{inner[k].x, inner[k].y, 0});
        const uint32_t fo = e.vert(D3{outer[0].x, outer[0].y, 0});
        for (int k = 1; k < m; ++k) e.vert(D3{outer[k].x, outer[k].y, 0});
        const uint32_t bi = e.vert(D3{inner[0].x, inner[0].y, depth});
        for (int k = 1; k < m; ++k) e.vert(D3{inner[k].x, inner[k].y, depth});
        const uint32_t bo = e.vert(D3{outer[0].x, outer[0].y, depth});
        for (int k = 1; k < m; ++k) e.vert(D3{outer[k].x, outer[k].y, depth});
        for (int k = 0; k < cells; ++k) {
            const uint32_t k0 = static_cast<uint32_t>(k), k1 = static_cast<uint32_t>((k + 1) % m);
            e.quad(fi + k0, fo + k0, fo + k1, fi + k1);
            e.quad(bi + k1, bo + k1, bo + k0, bi + k0);
            e.quad(fi + k1, bi + k1, bi + k0, fi + k0);
        }
    }
}

}  // namespace bvhforge::procedural
