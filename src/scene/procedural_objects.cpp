// Detail objects of the procedural scene: statues (noise-displaced geodesic spheres), tori,
// torus knots, crate stacks, vases, cannonball pyramids, branching trees, benches, a spiral stair.
// Each object's shape comes from its seed only; its `level` sets only the tessellation.
// Random draws are never two to one call's arguments (their order would be up to the compiler):
// each draw is its own declaration, or an element of a braced list (evaluated left to right).
#include <algorithm>
#include <cmath>
#include <vector>

#include "scene/procedural_parts.h"

namespace bvhforge::procedural {

namespace {

int64_t clampl(int64_t v, int64_t lo, int64_t hi) { return v < lo ? lo : (v > hi ? hi : v); }
int64_t lround_pos(double v) { return static_cast<int64_t>(std::floor(v + 0.5)); }

/// Noise-displaced ellipsoid: an icosphere of frequency n.
template <class E>
void blob(E& e, int n, D3 centre, D3 radii, double amp, double freq, int octaves, uint64_t seed) {
    Rng rng(seed);
    const D3 off{rng.range(-50, 50), rng.range(-50, 50), rng.range(-50, 50)};
    const uint32_t nseed = static_cast<uint32_t>(rng.next());
    icosphere(e, n, [&](D3 d) {
        const double k = 1.0 + amp * fbm(d * freq + off, octaves, nseed);
        return centre + mul(d, radii) * k;
    });
}

/// Octaves worth computing for an icosphere of frequency n (finer meshes show finer noise).
int octaves_for(int n) { return n < 8 ? 3 : (n < 24 ? 4 : 5); }

template <class E>
void square_plinth(E& e, double half, double h, double chamfer) {
    cbox(e, {-half, 0, -half}, {half, h, half}, chamfer);
}

// ---------------------------------------------------------------------------------------------

template <class E>
void hero(E& e, const Part& p) {
    const int n = static_cast<int>(p.level) + 1;
    const int nu = static_cast<int>(clampl(2 * n, 8, 512));
    cbox(e, {-0.9, 0, -0.9}, {0.9, 0.35, 0.9}, 0.03);
    std::vector<D2> drum;
    const int P = static_cast<int>(clampl(n / 6, 1, 32));
    for (int k = 0; k <= P; ++k) {
        const double t = static_cast<double>(k) / P;
        drum.push_back({0.74 - 0.08 * t + 0.04 * std::sin(kPi * t), 0.35 + 0.1 * t});
    }
    drum.push_back({0.62, 0.5});
    drum.push_back({0.62, 1.1});
    for (int k = 0; k <= P; ++k) {
        const double t = static_cast<double>(k) / P;
        drum.push_back({0.64 + 0.1 * t * t, 1.12 + 0.13 * t});
    }
    lathe(e, nu, drum);
    cbox(e, {-0.8, 1.25, -0.8}, {0.8, 1.4, 0.8}, 0.02);
    const double y = 1.4;
    const int oc = octaves_for(n);
    blob(e, n, {0, y + 0.95, 0}, {0.55, 0.98, 0.48}, 0.22, 1.4, oc, hash_combine(p.seed, 1));
    blob(e, std::max(1, n * 7 / 10), {0, y + 2.0, 0.02}, {0.42, 0.5, 0.3}, 0.15, 1.6, oc, hash_combine(p.seed, 2));
    blob(e, std::max(1, n * 45 / 100), {0, y + 2.72, 0.04}, {0.2, 0.25, 0.22}, 0.12, 1.8, oc, hash_combine(p.seed, 3));
    for (int side = -1; side <= 1; side += 2) {
        Local<E> arm(e, translate({side * 0.46, y + 1.95, 0.08}) * rot_z(side * 0.35));
        blob(e, std::max(1, n * 4 / 10), {0, 0, 0}, {0.13, 0.52, 0.13}, 0.18, 2.0, oc, hash_combine(p.seed, 4 + side));
    }
}

template <class E>
void statue(E& e, const Part& p) {
    Rng rng(p.seed);
    const double rho = p.size, H = std::fmin(1.1, 2.4 * rho);
    const int n = static_cast<int>(p.level) + 1;
    const bool round = rng.chance(0.5), abstract = rng.chance(0.35);
    cbox(e, {-0.85 * rho, 0, -0.85 * rho}, {0.85 * rho, 0.12 * H, 0.85 * rho}, 0.02 * rho);
    if (round) {
        std::vector<D2> drum = {{0.68 * rho, 0.12 * H}, {0.6 * rho, 0.17 * H}, {0.55 * rho, 0.2 * H},
                                {0.55 * rho, 0.8 * H},  {0.6 * rho, 0.83 * H}, {0.68 * rho, 0.88 * H}};
        lathe(e, static_cast<int>(clampl(8 + n / 2, 8, 192)), drum);
    } else {
        cbox(e, {-0.6 * rho, 0.12 * H, -0.6 * rho}, {0.6 * rho, 0.88 * H, 0.6 * rho}, 0.015 * rho);
    }
    cbox(e, {-0.8 * rho, 0.88 * H, -0.8 * rho}, {0.8 * rho, H, 0.8 * rho}, 0.02 * rho);
    const int oc = octaves_for(n);
    if (abstract) {
        const D3 radii{rho * rng.range(0.5, 0.7), rho * rng.range(0.8, 1.3), rho * rng.range(0.5, 0.7)};
        const double freq = rng.range(1.2, 2.2);
        const uint64_t bseed = rng.next();
        blob(e, n, {0, H + radii.y * 0.92, 0}, radii, 0.42, freq, oc, bseed);
        blob(e, std::max(1, n / 2), {0, H + 0.05 * rho, 0}, {0.1 * rho, 0.1 * rho, 0.1 * rho}, 0.0, 1.0, 1, rng.next());
    } else {
        const D3 body{rho * rng.range(0.45, 0.6), rho * rng.range(0.9, 1.15), rho * rng.range(0.4, 0.55)};
        const double freq = rng.range(1.2, 1.8);
        const uint64_t bseed = rng.next();
        blob(e, n, {0, H + body.y * 0.95, 0}, body, 0.28, freq, oc, bseed);
        const double hr = rho * rng.range(0.26, 0.34);
        blob(e, std::max(1, n / 2), {0, H + body.y * 1.85 + hr * 0.9, 0.03 * rho}, {hr, hr * 1.15, hr}, 0.14, 1.7, oc,
             rng.next());
    }
}

/// Torus tessellation for about `budget` triangles at radius ratio R / r.
void torus_cells(int64_t budget, double ratio, int& nu, int& nv) {
    const double b = static_cast<double>(std::max<int64_t>(budget, 18));
    nv = static_cast<int>(clampl(lround_pos(std::sqrt(b / (2.0 * ratio))), 3, 1 << 14));
    nu = static_cast<int>(clampl(lround_pos(b / (2.0 * nv)), 3, 1 << 24));
}

template <class E>
void torus_obj(E& e, const Part& p) {
    Rng rng(p.seed);
    const double rho = p.size;
    const int variant = static_cast<int>(rng.below(3));
    const double R = (variant == 1 ? 0.45 : 0.6) * rho, r = 0.32 * R;
    const double hp = variant == 2 ? std::fmin(0.45, 0.8 * rho) : std::fmin(0.8, 1.6 * rho);
    square_plinth(e, 0.75 * rho, hp, 0.02 * rho);
    const int count = variant == 1 ? 2 : 1;
    int nu = 0, nv = 0;
    torus_cells(p.level / count, R / r, nu, nv);
    const double ridge = rng.chance(0.5) ? 0.12 : 0.0;
    const int k1 = 3 + static_cast<int>(rng.below(6)), k2 = 1 + static_cast<int>(rng.below(4));
    auto ring = [&]() {
        torus_with(e, nu, nv, R, [&](int i, int j) {
            const double a = 2 * kPi * i / nu, b = 2 * kPi * j / nv;
            return r * (1.0 + ridge * std::cos(k1 * a + k2 * b));
        });
    };
    if (variant == 2) {
        Local<E> at(e, translate({0, hp + r * 0.95, 0}));
        ring();
    } else if (variant == 0) {
        Local<E> at(e, translate({0, hp + R + r * 0.9, 0}) * rot_x(0.5 * kPi));
        ring();
    } else {
        {
            Local<E> at(e, translate({-0.5 * R * 0.55, hp + R + r * 0.9, 0}) * rot_x(0.5 * kPi));
            ring();
        }
        {
            Local<E> at(e, translate({0.5 * R * 0.55 + 0.45 * R, hp + R * 1.0 + r * 0.9, 0}));
            ring();
        }
    }
}

template <class E>
void knot(E& e, const Part& p) {
    Rng rng(p.seed);
    const double rho = p.size;
    static const int kPQ[5][2] = {{2, 3}, {2, 5}, {3, 4}, {3, 5}, {2, 7}};
    const int* pq = kPQ[rng.below(5)];
    const int P = pq[0], Q = pq[1];
    const double R = 0.5 * rho, r = 0.22 * rho, a = (P == 2 ? 0.085 : 0.065) * rho;
    const double hp = std::fmin(0.8, 1.6 * rho), lift = R + r + a;
    square_plinth(e, 0.7 * rho, hp, 0.02 * rho);
    {
        Local<E> at(e, translate({0, hp, 0}));
        cylinder(e, 8, 0.06 * rho, 0.0, 0.5 * lift);
    }
    const double b = static_cast<double>(std::max<int64_t>(p.level, 18));
    const int nv = static_cast<int>(clampl(lround_pos(std::sqrt(b / (2.0 * R * P * 1.3 / a))), 3, 1 << 12));
    const int nu = static_cast<int>(clampl(lround_pos(b / (2.0 * nv)), 6, 1 << 26));
    Local<E> at(e, translate({0, hp + lift * 0.97, 0}) * rot_y(rng.range(0, 2 * kPi)) * rot_x(0.5 * kPi));
    if constexpr (!E::kWrite) {
        surface(e, nv, nu, kWrapU | kWrapV, [](int, int) { return D3{}; });
    } else {
        // Tube frame: N is the part of (curve - core circle) normal to the tangent; it never
        // vanishes on a torus knot, so the frame is smooth and periodic.
        std::vector<D3> C(nu), N(nu), B(nu);
        for (int j = 0; j < nu; ++j) {
            const double t = 2 * kPi * j / nu;
            const double cp = std::cos(P * t), sp = std::sin(P * t), cq = std::cos(Q * t), sq = std::sin(Q * t);
            const double rr = R + r * cq;
            C[j] = {rr * cp, r * sq, rr * sp};
            const D3 T = normalize(D3{-r * Q * sq * cp - rr * P * sp, r * Q * cq, -r * Q * sq * sp + rr * P * cp});
            const D3 D{r * cq * cp, r * sq, r * cq * sp};
            N[j] = normalize(D - T * dot(D, T));
            B[j] = cross(T, N[j]);
        }
        std::vector<double> c, s;
        ring_table(nv, c, s);
        surface(e, nv, nu, kWrapU | kWrapV, [&](int i, int j) { return C[j] + (N[j] * c[i] + B[j] * s[i]) * a; });
    }
}

template <class E>
void crate(E& e, double h, int level) {
    if (level <= 0) {
        box(e, {-h, 0, -h}, {h, 2 * h, h});
        return;
    }
    cbox(e, {-h, 0, -h}, {h, 2 * h, h}, 0.03 * h);
    if (level < 2) return;
    // Edge battens standing proud of the faces.
    const double w = 0.09 * h, o = 0.015 * h;
    for (int a = 0; a < 3; ++a)
        for (int s1 = -1; s1 <= 1; s1 += 2)
            for (int s2 = -1; s2 <= 1; s2 += 2) {
                double l[3], u[3];
                const int a1 = (a + 1) % 3, a2 = (a + 2) % 3;
                l[a] = -h - o, u[a] = h + o;
                const double c1 = s1 * (h + o - 0.5 * w), c2 = s2 * (h + o - 0.5 * w);
                l[a1] = c1 - 0.5 * w, u[a1] = c1 + 0.5 * w;
                l[a2] = c2 - 0.5 * w, u[a2] = c2 + 0.5 * w;
                const D3 lo{l[0], std::fmax(l[1], -h) + h, l[2]}, hi{u[0], u[1] + h, u[2]};
                box(e, lo, hi);
            }
}

template <class E>
void crates(E& e, const Part& p) {
    Rng rng(p.seed);
    const double rho = p.size;
    const int level = static_cast<int>(clampl(p.level, 0, 2));
    const int n = 2 + static_cast<int>(rng.below(5));
    double h = rho * rng.range(0.5, 0.66), y = 0;
    // A leaning tower plus one or two crates at its foot.
    int placed = 0;
    for (; placed < n && placed < 4; ++placed) {
        const D3 offset{rng.range(-0.06, 0.06) * rho, y, rng.range(-0.06, 0.06) * rho};
        const double turn = rng.range(-0.5, 0.5);
        Local<E> at(e, translate(offset) * rot_y(turn));
        crate(e, h, level);
        y += 2 * h;
        h *= rng.range(0.68, 0.9);
    }
    for (; placed < n; ++placed) {
        const double hs = rho * rng.range(0.22, 0.3), a = rng.range(0, 2 * kPi), turn = rng.range(0, kPi);
        Local<E> at(e, translate({std::cos(a) * 0.95 * rho, 0, std::sin(a) * 0.95 * rho}) * rot_y(turn));
        crate(e, hs, level);
    }
}

template <class E>
void vase(E& e, const Part& p) {
    Rng rng(p.seed);
    const double rho = p.size;
    const double H = rho * rng.range(1.4, 2.3), foot = rho * rng.range(0.35, 0.5), belly = rho * rng.range(0.7, 0.9);
    const double neck = rho * rng.range(0.25, 0.42), lip = neck * rng.range(1.1, 1.45), tb = rng.range(0.3, 0.5);
    const double wall = 0.05 * rho;
    const bool on_plinth = rng.chance(0.4);
    const int flutes = rng.chance(0.4) ? 8 + 2 * static_cast<int>(rng.below(7)) : 0;
    double y0 = 0;
    if (on_plinth) {
        const double hp = std::fmin(0.5, 0.9 * rho);
        cbox(e, {-0.62 * rho, 0, -0.62 * rho}, {0.62 * rho, hp, 0.62 * rho}, 0.02 * rho);
        y0 = hp;
    }
    const double b = static_cast<double>(std::max<int64_t>(p.level, 72));
    const int nv = static_cast<int>(clampl(lround_pos(std::sqrt(b / 4.0)), 6, 1 << 13));
    const int nu = static_cast<int>(clampl(lround_pos(b / (2.0 * (nv - 1))), 6, 1 << 20));
    const int no = std::max(2, static_cast<int>(lround_pos(0.55 * nv)));
    const int nl = std::max(1, static_cast<int>(lround_pos(0.05 * nv)));
    const int ni = nv - 1 - no - nl;  // inner non-pole rows
    const double ts[4] = {0.0, tb, 0.82, 1.0}, rs[4] = {foot, belly, neck, lip};
    auto radius = [&](double t) {
        int k = t < ts[1] ? 0 : (t < ts[2] ? 1 : 2);
        return rs[k] + (rs[k + 1] - rs[k]) * smoothstep(ts[k], ts[k + 1], t);
    };
    std::vector<D2> prof(nv + 1);  // (radius, height); rows 0 and nv are poles
    prof[0] = {0, 0};
    for (int j = 1; j <= no; ++j) {
        const double t = static_cast<double>(j - 1) / (no - 1);
        prof[j] = {radius(t), H * t};
    }
    for (int m = 1; m <= nl; ++m) {
        const double psi = kPi * m / (nl + 1);
        prof[no + m] = {lip - 0.5 * wall + 0.5 * wall * std::cos(psi), H + 0.5 * wall * std::sin(psi)};
    }
    for (int m = 0; m < ni; ++m) {
        const double t = 1.0 - static_cast<double>(m) / ni;
        const double r = radius(t);
        prof[no + nl + 1 + m] = {std::fmax(r - wall, 0.4 * r), 0.08 * H + (H - 0.08 * H) * t};
    }
    prof[nv] = {0, 0.08 * H};
    Local<E> at(e, translate({0, y0, 0}));
    if constexpr (!E::kWrite) {
        lathe(e, nu, prof, kPole0 | kPole1);
    } else {
        std::vector<double> c, s;
        ring_table(nu, c, s);
        surface(e, nu, nv, kWrapU | kPole0 | kPole1, [&](int i, int j) {
            const D2 q = prof[j];
            if (j == 0 || j == nv) return D3{0, q.y, 0};
            double r = q.x;
            if (flutes && j <= no && j > 1) r *= 1.0 + 0.035 * std::cos(flutes * 2 * kPi * i / nu);
            return D3{r * c[i], q.y, r * s[i]};
        });
    }
}

template <class E>
void spheres(E& e, const Part& p) {
    Rng rng(p.seed);
    const double rho = p.size;
    const int n = static_cast<int>(p.level) + 1;
    const bool tall = rng.chance(0.6);
    const double a = 0.92 * rho / 3.0, base = 0.06 * rho;
    cbox(e, {-0.95 * rho, 0, -0.95 * rho}, {0.95 * rho, base, 0.95 * rho}, 0.01 * rho);
    const uint32_t ns = static_cast<uint32_t>(rng.next());
    auto ball = [&](D3 c) {
        icosphere(e, n, [&](D3 d) { return c + d * (a * (1.0 + 0.015 * noise3(d * 3.0 + c * 7.0, ns))); });
    };
    const int layers = tall ? 3 : 2;
    for (int l = 0; l < layers; ++l) {
        const int m = layers - l;  // m x m balls
        const double y = base + a + l * a * std::sqrt(2.0);
        for (int i = 0; i < m; ++i)
            for (int j = 0; j < m; ++j) ball({(i - 0.5 * (m - 1)) * 2 * a, y, (j - 0.5 * (m - 1)) * 2 * a});
    }
}

// Branching tree. Every node's randomness comes from a hash of its path, so a deeper tree
// contains the shallower one and the triangle count grows monotonically with the level.
struct TreeLevel {
    int depth, nu, leaves;
    double crown = 1;  ///< radius the crown stays about within, metres
    const double* cos_table = nullptr;  ///< ring of nu + 1 directions
    const double* sin_table = nullptr;
};

/// Number of children of node `id` (the first draw of its generator, as branch() makes it).
int tree_children(uint64_t id) {
    Rng rng(id);
    return 2 + (rng.below(3) == 0 ? 1 : 0);
}

/// Branches and tips of the tree below node `id`, from the topology alone.
void tree_topology(const TreeLevel& T, uint64_t id, int depth, uint64_t& branches, uint64_t& tips) {
    ++branches;
    if (depth >= T.depth) {
        ++tips;
        return;
    }
    const int children = tree_children(id);
    for (int k = 0; k < children; ++k) tree_topology(T, hash_combine(id, 0x100 + k), depth + 1, branches, tips);
}
TreeLevel tree_level(int64_t level) {
    const int l = static_cast<int>(clampl(level, 0, 60));
    return {static_cast<int>(std::min(3 + l / 3, 13)), static_cast<int>(std::min(3 + l / 4, 10)), std::min(1 + l / 5, 6)};
}

template <class E>
void branch(E& e, const TreeLevel& T, uint64_t id, int depth, D3 base, D3 dir, double len, double rad, double leaf) {
    const D3 tip = base + dir * len;
    const double rtip = rad * 0.68;
    const Xf fr = frame_along(dir, {0, 0, 0});
    const D3 u = fr.dir({1, 0, 0}), w = fr.dir({0, 0, 1});
    surface(e, T.nu, 1, kWrapU, [&](int i, int j) {
        const double r = j ? rtip : rad;
        return base + dir * (j ? len : 0.0) + (u * T.cos_table[i] + w * T.sin_table[i]) * r;
    });
    if (depth >= T.depth) {
        for (int m = 0; m < T.leaves; ++m) {
            Rng rng(hash_combine(id, 1000 + m));
            const double az = rng.range(0, 2 * kPi), el = rng.range(0.3, 1.2);
            const D3 ld = normalize(dir * std::cos(el) + (u * std::cos(az) + w * std::sin(az)) * std::sin(el));
            const D3 side = normalize(cross(ld, D3{rng.range(-1, 1), 1.0, rng.range(-1, 1)}));
            const D3 p0 = tip - dir * (len * 0.3 * m / T.leaves);
            const uint32_t a = e.vert(p0), b = e.vert(p0 + ld * (0.5 * leaf) + side * (0.22 * leaf));
            const uint32_t c = e.vert(p0 + ld * leaf), d = e.vert(p0 + ld * (0.5 * leaf) - side * (0.22 * leaf));
            e.quad(a, b, c, d);
        }
        return;
    }
    Rng rng(id);
    const int children = 2 + (rng.below(3) == 0 ? 1 : 0);  // == tree_children(id)
    const double az0 = rng.range(0, 2 * kPi);
    for (int k = 0; k < children; ++k) {
        Rng cr(hash_combine(id, k + 1));
        const double az = az0 + 2 * kPi * k / children + cr.range(-0.4, 0.4);
        const double tilt = depth == 0 ? cr.range(0.55, 0.85) : cr.range(0.3, 0.7);
        D3 nd = dir * std::cos(tilt) + (u * std::cos(az) + w * std::sin(az)) * std::sin(tilt);
        // Upward tendency, and a pull back towards the trunk once a branch leaves the crown.
        const double out = std::sqrt(tip.x * tip.x + tip.z * tip.z);
        const double pull = out > 0.5 * T.crown ? (out - 0.5 * T.crown) / (T.crown * out) : 0.0;
        nd = normalize(nd + D3{-tip.x * pull, 0.15, -tip.z * pull});
        branch(e, T, hash_combine(id, 0x100 + k), depth + 1, tip - dir * (0.02 * len), nd, len * cr.range(0.7, 0.82), rtip, leaf);
    }
}

template <class E>
void tree(E& e, const Part& p) {
    TreeLevel T = tree_level(p.level);
    T.crown = 1.25 * p.size;
    const double rho = p.size, pr = 0.42 * rho, ph = 0.55 * rho;
    const std::vector<D2> pot = {{0, 0}, {0.65 * pr, 0}, {0.8 * pr, 0.45 * ph}, {pr, ph}, {0.93 * pr, ph}, {0.9 * pr, 0.88 * ph}, {0, 0.88 * ph}};
    lathe(e, std::max(8, 2 * T.nu), pot, kPole0 | kPole1);
    const double height = 5.0 * rho;
    if constexpr (!E::kWrite) {
        uint64_t branches = 0, tips = 0;
        tree_topology(T, hash_combine(p.seed, 7), 0, branches, tips);
        e.nv += branches * 2 * T.nu + tips * 4 * T.leaves;
        e.nt += branches * 2 * T.nu + tips * 2 * T.leaves;
        return;
    }
    std::vector<double> c, s;
    ring_table(T.nu, c, s);
    T.cos_table = c.data();
    T.sin_table = s.data();
    Rng rng(p.seed);
    const D3 lean = normalize(D3{rng.range(-0.08, 0.08), 1.0, rng.range(-0.08, 0.08)});
    branch(e, T, hash_combine(p.seed, 7), 0, {0, 0.8 * ph, 0}, lean, 0.26 * height, 0.12 * rho, 0.11 * rho);
}

template <class E>
void bench(E& e, const Part& p) {
    const bool fine = p.level >= 1;
    auto piece = [&](D3 lo, D3 hi) {
        if (fine) cbox(e, lo, hi, 0.008);
        else box(e, lo, hi);
    };
    piece({-1.4, 0.42, -0.21}, {1.4, 0.47, 0.21});
    piece({-1.4, 0.5, -0.27}, {1.4, 0.93, -0.22});
    piece({-1.4, 0.76, -0.38}, {1.4, 0.79, -0.27});
    piece({-1.4, 0.07, -0.04}, {1.4, 0.13, 0.04});
    piece({-1.47, 0, -0.4}, {-1.4, 0.98, 0.24});
    piece({1.4, 0, -0.4}, {1.47, 0.98, 0.24});
}

template <class E>
void spiral_stair(E& e, const Part& p) {
    const int l = static_cast<int>(clampl(p.level, 0, 40));
    const int steps = 28;
    const double da = 2 * kPi / 14, rise = 0.21, ro = 1.15, top = rise * steps;
    cylinder(e, std::min(8 + 2 * l, 96), 0.1, 0.0, top + 1.0);
    {
        const int n = std::min(1 + l / 2, 16);
        icosphere(e, n, [&](D3 d) { return D3{0, top + 1.08, 0} + d * 0.1; });
    }
    const int bu = std::min(3 + l / 2, 16);
    for (int i = 0; i < steps; ++i) {
        const double a0 = i * da, a1 = a0 + 1.12 * da, y = rise * (i + 1);
        D3 q[8];
        for (int k = 0; k < 8; ++k) {
            const double r = (k & 1) ? ro : 0.08, a = (k & 4) ? a1 : a0, yy = (k & 2) ? y : y - 0.05;
            q[k] = {r * std::cos(a), yy, r * std::sin(a)};
        }
        hexa(e, q);
        const double am = a0 + 0.5 * da;
        Local<E> at(e, translate({1.08 * std::cos(am), y, 1.08 * std::sin(am)}));
        cylinder(e, bu, 0.012, 0.0, 0.9);
    }
    // Helical handrail.
    const int along = (steps - 1) * std::min(2 + l, 48), around = std::min(4 + l / 2, 24);
    std::vector<double> c, s;
    if constexpr (E::kWrite) ring_table(around, c, s);
    surface(e, around, along, kWrapU, [&](int i, int j) {
        const double st = static_cast<double>(j) * (steps - 1) / along;
        const double a = da * (st + 0.5), y = rise * (st + 1) + 0.9;
        const D3 centre{1.08 * std::cos(a), y, 1.08 * std::sin(a)};
        const D3 T = normalize(D3{-1.08 * std::sin(a) * da, rise, 1.08 * std::cos(a) * da});
        const D3 N{std::cos(a), 0, std::sin(a)};
        const D3 B = cross(T, N);
        return centre + (N * c[i] + B * s[i]) * 0.025;
    });
}

}  // namespace

template <class E>
void emit_object(E& e, const Part& p) {
    Local<E> at(e, translate(p.pos) * rot_y(p.yaw));
    switch (p.kind) {
        case PartKind::hero: hero(e, p); break;
        case PartKind::statue: statue(e, p); break;
        case PartKind::torus: torus_obj(e, p); break;
        case PartKind::knot: knot(e, p); break;
        case PartKind::crates: crates(e, p); break;
        case PartKind::vase: vase(e, p); break;
        case PartKind::spheres: spheres(e, p); break;
        case PartKind::tree: tree(e, p); break;
        case PartKind::bench: bench(e, p); break;
        case PartKind::spiral_stair: spiral_stair(e, p); break;
        default: break;
    }
}

template void emit_object<Counter>(Counter&, const Part&);
template void emit_object<Writer>(Writer&, const Part&);

}  // namespace bvhforge::procedural
