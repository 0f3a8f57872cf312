// The hall of the procedural scene: floor tiles, columns, arcades, clerestory, vault, walls with
// window openings, pilasters, beamed aisle ceilings, mouldings, the dais with its stair.
#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "scene/procedural_parts.h"

namespace bvhforge::procedural {

using namespace hall;

namespace {

int iround(double v) { return static_cast<int>(std::floor(v + 0.5)); }
int clampi(int v, int lo, int hi) { return v < lo ? lo : (v > hi ? hi : v); }
int seg(double q, double k, int lo, int hi) { return clampi(iround(q * k), lo, hi); }

}  // namespace

ArchLevel arch_level(double q) {
    ArchLevel L;
    L.q = q;
    L.tier = q < 0.5 ? 0 : (q < 1.0 ? 1 : 2);
    L.chamfer = q >= 1.5;
    L.tiles_x = q < 1.5 ? 0 : seg(q, 3.0, 6, 64);
    L.flutes = q < 3 ? 0 : (q < 6 ? 16 : (q < 12 ? 20 : 24));
    L.flute_seg = seg(q, 1.0 / 1.5, 2, 16);
    L.shaft_sides = seg(q, 4.0, 6, 24);
    L.shaft_rows = seg(q, 2.0, 1, 160);
    L.lathe_prof = seg(q, 1.0, 1, 24);
    L.capital_u = seg(q, 8.0, 8, 384);
    L.capital_rows = seg(q, 1.5, 2, 96);
    L.leaves = q >= 4;
    L.astragal = q >= 2;
    L.arch_seg = seg(q, 3.0, 4, 160);
    L.archivolt = q >= 3;
    L.archivolt_u = seg(q, 1.0, 4, 32);
    L.windows = q >= 1.0;
    L.window_seg = seg(q, 2.0, 3, 128);
    L.vault_seg = seg(q, 4.0, 6, 512);
    if (q >= 4) {
        L.coffer_a = seg(q, 0.8, 7, 31) | 1;  // odd: one coffer row on the crown
        L.coffer_z = q < 12 ? 4 : 6;
    }
    if (q >= 6) {
        L.rosette_u = seg(q, 2.0, 16, 96);
        L.rosette_v = seg(q, 0.5, 3, 24);
    }
    L.rib_prof = q >= 3 ? 8 : 4;
    L.rib_seg = seg(q, 3.0, 6, 256);
    L.mould_seg = q < 2 ? 0 : seg(q, 1.0, 2, 48);
    L.joists = q < 3 ? 0 : seg(q, 0.5, 1, 12);
    L.shaft_u = q < 2.5 ? 0 : seg(q, 2.0, 4, 96);
    L.balustrade = q >= 4;
    L.baluster_u = seg(q, 1.0, 6, 48);
    L.baluster_v = seg(q, 1.2, 4, 64);
    L.rose_seg = seg(q, 6.0, 8, 768);
    L.tracery = q >= 3;
    L.tracery_u = seg(q, 4.0, 8, 256);
    L.tracery_v = seg(q, 1.0, 4, 32);
    return L;
}

bool is_architecture(PartKind kind) { return kind <= PartKind::tracery; }

std::vector<D2> panel_directions(int arc, double a0, double span, const std::vector<D2>& extra, bool closed) {
    std::vector<std::pair<double, D2>> all;
    const int n = closed ? arc : arc + 1;
    for (int k = 0; k < n; ++k) {
        const double a = a0 + span * static_cast<double>(k) / arc;
        double c = std::cos(a), s = std::sin(a);
        if (std::fabs(c) < 1e-12) c = 0;
        if (std::fabs(s) < 1e-12) s = 0;
        all.push_back({pseudo_angle({c, s}), D2{c, s}});
    }
    for (D2 d : extra) {
        d = d * (1.0 / length(d));
        all.push_back({pseudo_angle(d), d});
    }
    // A total order, so every standard library keeps the same sample of near-equal directions.
    std::sort(all.begin(), all.end(), [](const auto& a, const auto& b) {
        if (a.first != b.first) return a.first < b.first;
        if (a.second.x != b.second.x) return a.second.x < b.second.x;
        return a.second.y < b.second.y;
    });
    std::vector<D2> out;
    double last = -1;
    for (const auto& [pa, d] : all) {
        if (!out.empty() && pa - last < 1e-9) continue;
        out.push_back(d);
        last = pa;
    }
    if (closed && out.size() > 1 && pseudo_angle(out.front()) + 4.0 - last < 1e-9) out.pop_back();
    return out;
}

namespace {

// ---------------------------------------------------------------------------------------------
// Openings.

/// Round-headed window: semicircle of radius r about c, straight jambs down to c.y - h; inside
/// the rectangle [lo, hi].
template <class E>
void window_panel(E& e, int seg, D2 c, double r, double h, D2 lo, D2 hi, double depth) {
    const std::vector<D2> extra = {{-r, -h}, {r, -h}, lo - c, D2{hi.x, lo.y} - c, hi - c, D2{lo.x, hi.y} - c};
    const std::vector<D2> dirs = panel_directions(2 * seg, 0, 2 * kPi, extra, true);
    std::vector<D2> inner(dirs.size()), outer(dirs.size());
    for (size_t k = 0; k < dirs.size(); ++k) {
        const D2 d = dirs[k];
        inner[k] = d.y >= 0 ? c + d * r : ray_rect(c, d, {c.x - r, c.y - h}, {c.x + r, c.y});
        outer[k] = ray_rect(c, d, lo, hi);
    }
    panel(e, inner, outer, true, depth);
}

/// Circular opening of radius r about c inside [lo, hi].
template <class E>
void round_panel(E& e, int seg, D2 c, double r, D2 lo, D2 hi, double depth) {
    const std::vector<D2> extra = {lo - c, D2{hi.x, lo.y} - c, hi - c, D2{lo.x, hi.y} - c};
    const std::vector<D2> dirs = panel_directions(seg, 0, 2 * kPi, extra, true);
    std::vector<D2> inner(dirs.size()), outer(dirs.size());
    for (size_t k = 0; k < dirs.size(); ++k) {
        inner[k] = c + dirs[k] * r;
        outer[k] = ray_rect(c, dirs[k], lo, hi);
    }
    panel(e, inner, outer, true, depth);
}

/// Arch: the rectangle [lo, hi] above the springing line lo.y, minus the semicircle of radius r
/// about c = (x, lo.y); open at the bottom.
template <class E>
void arch_panel(E& e, int seg, D2 c, double r, D2 lo, D2 hi, double depth) {
    const std::vector<D2> extra = {hi - c, D2{lo.x, hi.y} - c};
    const std::vector<D2> dirs = panel_directions(seg, 0, kPi, extra, false);
    std::vector<D2> inner(dirs.size()), outer(dirs.size());
    for (size_t k = 0; k < dirs.size(); ++k) {
        inner[k] = c + dirs[k] * r;
        outer[k] = ray_rect(c, dirs[k], lo, hi);
    }
    panel(e, inner, outer, false, depth);
}

/// Ordered box (corners in any order).
template <class E>
void abox(E& e, D3 a, D3 b, double chamfer = 0) {
    const D3 lo{std::fmin(a.x, b.x), std::fmin(a.y, b.y), std::fmin(a.z, b.z)};
    const D3 hi{std::fmax(a.x, b.x), std::fmax(a.y, b.y), std::fmax(a.z, b.z)};
    if (chamfer > 0) cbox(e, lo, hi, chamfer);
    else box(e, lo, hi);
}

/// Moulding profile (out from the wall, up) from the wall at the bottom, out and back to the wall
/// at the top: a string course / cornice cross-section.
std::vector<D2> course_profile(int n, double h, double out) {
    std::vector<D2> p;
    p.push_back({0, 0});
    for (int k = 0; k <= n; ++k) {
        const double t = static_cast<double>(k) / n;
        // cyma recta: concave at the bottom, convex at the top, then a flat fillet
        const double o = out * (0.25 + 0.75 * (0.5 - 0.5 * std::cos(kPi * t)));
        p.push_back({o, h * (0.1 + 0.75 * t)});
    }
    p.push_back({out, h});
    p.push_back({0, h});
    return p;
}

/// Skirting profile from the wall at the top to the floor.
std::vector<D2> skirting_profile(int n, double h, double out) {
    std::vector<D2> p;
    p.push_back({0, h});
    for (int k = 0; k <= n; ++k) {
        const double t = static_cast<double>(k) / n;
        p.push_back({out * (0.3 + 0.7 * std::sin(0.5 * kPi * t)), h * (0.95 - 0.55 * t)});
    }
    p.push_back({out, 0});
    return p;
}

/// Sweeps `profile` (out, up) straight along local x from x0 to x1; "out" goes to -z.
template <class E>
void straight_sweep(E& e, const std::vector<D2>& profile, double x0, double x1) {
    const int np = static_cast<int>(profile.size());
    surface(e, np - 1, 1, 0, [&](int i, int j) { return D3{j ? x1 : x0, profile[i].y, -profile[i].x}; });
}

// ---------------------------------------------------------------------------------------------
// Parts.

template <class E>
void floor_base(E& e) {
    const uint32_t a = e.vert({-kHalfWidth, 0, -kHalfLength}), b = e.vert({kHalfWidth, 0, -kHalfLength});
    const uint32_t c = e.vert({kHalfWidth, 0, kHalfLength}), d = e.vert({-kHalfWidth, 0, kHalfLength});
    e.quad(a, d, c, b);
}

template <class E>
void tiles(E& e, const ArchLevel& L, int row0, int row1) {
    const int nx = L.tiles_x;
    const double t = 2 * kHalfWidth / nx;
    const double gap = std::fmin(0.006, 0.02 * t) * 0.5, bevel = std::fmin(0.006, 0.02 * t);
    for (int j = row0; j < row1; ++j)
        for (int i = 0; i < nx; ++i) {
            const double x0 = -kHalfWidth + i * t, z0 = -kHalfLength + j * t;
            if (x0 >= -kDaisX && x0 + t <= kDaisX && z0 >= kStairZ0 && z0 + t <= kHalfLength) continue;
            const uint32_t h = hash_u32(static_cast<uint32_t>(i) * 73856093u ^ static_cast<uint32_t>(j) * 19349663u);
            const double top = kTileTop + 0.0015 * (static_cast<double>(h & 1023u) / 1023.0 - 0.5);
            slab(e, {x0 + gap, 0, z0 + gap}, {x0 + t - gap, top, z0 + t - gap}, bevel);
        }
}

template <class E>
void column(E& e, const ArchLevel& L, double cx, double cz) {
    Local<E> at(e, translate({cx, 0, cz}));
    const double ch = L.chamfer ? 0.02 : 0;
    if (L.tier == 0) {  // a square pier
        box(e, {-0.42, 0, -0.42}, {0.42, kSpring, 0.42});
        return;
    }
    abox(e, {-0.5, 0, -0.5}, {0.5, 0.38, 0.5}, ch);
    if (L.tier == 1) {
        std::vector<D2> shaft = {{0.38, 0.38}, {0.36, 5.55}};
        lathe(e, 8, shaft);
        abox(e, {-0.45, 5.55, -0.45}, {0.45, kSpring, 0.45});
        return;
    }
    // Attic base: torus, scotia, torus, fillet.
    const int P = L.lathe_prof;
    std::vector<D2> base;
    for (int k = 0; k <= P; ++k) {
        const double t = static_cast<double>(k) / P;
        base.push_back({0.44 + 0.05 * std::sin(kPi * t), 0.38 + 0.12 * t});
    }
    for (int k = 0; k <= P; ++k) {
        const double t = static_cast<double>(k) / P;
        base.push_back({0.41 - 0.025 * std::sin(kPi * t), 0.50 + 0.08 * t});
    }
    for (int k = 0; k <= P; ++k) {
        const double t = static_cast<double>(k) / P;
        base.push_back({0.395 + 0.03 * std::sin(kPi * t), 0.58 + 0.07 * t});
    }
    base.push_back({0.38, 0.66});
    lathe(e, L.capital_u, base);
    // Shaft with entasis; fluted from q >= 3.
    const double y0 = 0.66, y1 = 5.0;
    auto radius = [](double t) { return 0.38 * (1.0 - 0.12 * t * t); };
    if (L.flutes) {
        const int s = L.flute_seg, nu = L.flutes * s, rows = L.shaft_rows;
        std::vector<double> ts = {0.0};
        for (int k = 0; k <= rows; ++k) ts.push_back(0.015 + 0.97 * static_cast<double>(k) / rows);
        ts.push_back(1.0);
        std::vector<double> c, sn, depth(nu);
        if constexpr (E::kWrite) {
            ring_table(nu, c, sn);
            for (int i = 0; i < nu; ++i) {
                const double w = (static_cast<double>(i % s) / s - 0.5) / 0.42;
                depth[i] = std::fabs(w) < 1 ? 0.024 * std::sqrt(1 - w * w) : 0.0;
            }
        }
        const int nr = static_cast<int>(ts.size()) - 1;
        surface(e, nu, nr, kWrapU, [&](int i, int j) {
            const double t = ts[j];
            const double r = radius(t) - ((j == 0 || j == nr) ? 0.0 : depth[i]);
            return D3{r * c[i], lerp(y0, y1, t), r * sn[i]};
        });
    } else {
        const int nu = L.shaft_sides, rows = L.shaft_rows;
        std::vector<double> c, sn;
        if constexpr (E::kWrite) ring_table(nu, c, sn);
        surface(e, nu, rows, kWrapU, [&](int i, int j) {
            const double t = static_cast<double>(j) / rows, r = radius(t);
            return D3{r * c[i], lerp(y0, y1, t), r * sn[i]};
        });
    }
    if (L.astragal) {
        std::vector<D2> ring;
        const int n = std::max(2, P);
        for (int k = 0; k <= n; ++k) {
            const double t = static_cast<double>(k) / n;
            ring.push_back({0.334 + 0.03 * std::sin(kPi * t), 4.97 + 0.07 * t});
        }
        lathe(e, L.capital_u, ring);
    }
    // Capital: a flaring bell, with two tiers of leaves from q >= 4.
    {
        const int nu = L.capital_u, rows = L.capital_rows;
        const bool leaves = L.leaves;
        std::vector<double> c, sn;
        if constexpr (E::kWrite) ring_table(nu, c, sn);
        surface(e, nu, rows, kWrapU, [&](int i, int j) {
            const double t = static_cast<double>(j) / rows;
            double r = 0.336 + 0.114 * t * t;
            if (leaves) {
                const double a = 2 * kPi * i / nu;
                const double l1 = 0.5 + 0.5 * std::cos(8 * a), l2 = 0.5 - 0.5 * std::cos(8 * a);
                const double t1 = std::sin(kPi * clampd(t / 0.65, 0, 1)), t2 = std::sin(kPi * clampd((t - 0.3) / 0.7, 0, 1));
                r *= 1.0 + 0.16 * std::fmax(l1 * l1 * l1 * t1, l2 * l2 * l2 * t2);
            }
            return D3{r * c[i], 5.0 + 0.55 * t, r * sn[i]};
        });
    }
    abox(e, {-0.45, 5.55, -0.45}, {0.45, kSpring, 0.45}, ch);
}

template <class E>
void pilasters(E& e, const ArchLevel& L) {
    if (L.tier == 0) return;
    const double ch = L.chamfer ? 0.015 : 0;
    const bool full = L.tier >= 2;
    for (int side = -1; side <= 1; side += 2) {
        const double s = side;
        // Aisle-wall pilasters opposite the columns, and the beams between them.
        for (int k = 1; k < kBays; ++k) {
            const double z = bay_z(k);
            abox(e, {s * 7.72, 0, z - 0.3}, {s * kHalfWidth, full ? 7.3 : 7.55, z + 0.3});
            if (full) {
                abox(e, {s * 7.62, 0, z - 0.38}, {s * kHalfWidth, 0.35, z + 0.38}, ch);
                abox(e, {s * 7.62, 7.3, z - 0.38}, {s * kHalfWidth, 7.55, z + 0.38}, ch);
            }
            abox(e, {s * kArcadeOut, 7.55, z - 0.18}, {s * kHalfWidth, kAisleCeil, z + 0.18}, ch);
        }
        // Half-pilasters (responds) carrying the end arches of the arcade.
        for (int end = -1; end <= 1; end += 2) {
            const double z0 = end * kHalfLength, z1 = end * (kHalfLength - 0.45);
            abox(e, {s * (kColX - 0.42), 0, z0}, {s * (kColX + 0.42), 5.55, z1});
            if (!full) continue;
            abox(e, {s * (kColX - 0.5), 0, z0}, {s * (kColX + 0.5), 0.38, end * (kHalfLength - 0.52)}, ch);
            abox(e, {s * (kColX - 0.45), 5.55, z0}, {s * (kColX + 0.45), kSpring, z1}, ch);
        }
    }
}

/// Local frame of the arcade wall on `side`: x = z along the nave, y = height, z = into the wall.
Xf arcade_frame(int side) {
    const double s = side ? 1.0 : -1.0;
    return basis({0, 0, 1}, {0, 1, 0}, {s, 0, 0}, {s * kArcadeIn, 0, 0});
}

template <class E>
void arcade_bay(E& e, const ArchLevel& L, int side, int k) {
    Local<E> at(e, arcade_frame(side));
    const double z0 = bay_z(k), z1 = bay_z(k + 1), zm = 0.5 * (z0 + z1);
    const double depth = kArcadeOut - kArcadeIn;
    if (L.tier == 0) {  // one solid wall over the piers, emitted with the first bay
        if (k == 0) box(e, {-kHalfLength, kSpring, 0}, {kHalfLength, kVaultY, depth});
        return;
    }
    arch_panel(e, L.arch_seg, {zm, kSpring}, kArchR, {z0, kSpring}, {z1, kStringY}, depth);
    if (L.windows) {
        window_panel(e, L.window_seg, {zm, 10.3}, 1.3, 1.45, {z0, kStringY}, {z1, kVaultY}, depth);
    } else {  // clerestory of piers under a lintel
        box(e, {std::fmax(z0 - 0.45, -kHalfLength), kStringY, 0}, {z0 + 0.45, 11.3, depth});
        if (k + 1 == kBays) box(e, {z1 - 0.45, kStringY, 0}, {z1, 11.3, depth});
        box(e, {z0, 11.3, 0}, {z1, kVaultY, depth});
    }
    if (L.archivolt) {
        // Half-round moulding around the arch on the nave face.
        const int nu = L.archivolt_u, nv = L.arch_seg;
        const double rm = 0.06, rc = kArchR + 0.09;
        surface(e, nu, nv, 0, [&](int i, int j) {
            const double psi = kPi * i / nu, th = kPi * j / nv;
            const double rr = rc + rm * std::cos(psi);
            return D3{zm + rr * std::cos(th), kSpring + rr * std::sin(th), -rm * std::sin(psi)};
        });
    }
}

template <class E>
void aisle_ceiling(E& e, const ArchLevel& L, int side) {
    const double s = side ? 1.0 : -1.0, ch = L.chamfer ? 0.01 : 0;
    const uint32_t a = e.vert({s * kArcadeOut, kAisleCeil, -kHalfLength}), b = e.vert({s * kHalfWidth, kAisleCeil, -kHalfLength});
    const uint32_t c = e.vert({s * kHalfWidth, kAisleCeil, kHalfLength}), d = e.vert({s * kArcadeOut, kAisleCeil, kHalfLength});
    e.quad(a, b, c, d);
    if (L.tier == 0) return;
    abox(e, {s * kArcadeOut, 7.7, -kHalfLength}, {s * 5.15, kAisleCeil, kHalfLength}, ch);
    abox(e, {s * 7.75, 7.7, -kHalfLength}, {s * kHalfWidth, kAisleCeil, kHalfLength}, ch);
    for (int k = 0; k < kBays; ++k)
        for (int j = 1; j <= L.joists; ++j) {
            const double z = bay_z(k) + kBay * j / (L.joists + 1);
            abox(e, {s * 5.15, 7.82, z - 0.06}, {s * 7.75, kAisleCeil, z + 0.06}, ch);
        }
}

template <class E>
void outer_wall(E& e, const ArchLevel& L, int side) {
    const double s = side ? 1.0 : -1.0;
    Local<E> at(e, basis({0, 0, 1}, {0, 1, 0}, {s, 0, 0}, {s * kHalfWidth, 0, 0}));
    if (L.tier < 2) {  // piers under a lintel: one opening per bay (every other bay at tier 0)
        for (int k = 0; k <= kBays; k += 2 - L.tier) {
            const double z = bay_z(k);
            box(e, {std::fmax(z - 0.3, -kHalfLength), 0, 0}, {std::fmin(z + 0.3, kHalfLength), 6.2, kWallT});
        }
        box(e, {-kHalfLength, 6.2, 0}, {kHalfLength, 8.3, kWallT});
        return;
    }
    for (int k = 0; k < kBays; ++k) {
        const double z0 = bay_z(k), z1 = bay_z(k + 1), zm = 0.5 * (z0 + z1);
        if (L.windows) {
            // An open arcade: piers and an arch over a 2.8 m opening down to the floor.
            box(e, {z0, 0, 0}, {zm - 1.4, 4.6, kWallT});
            box(e, {zm + 1.4, 0, 0}, {z1, 4.6, kWallT});
            arch_panel(e, L.window_seg * 2, {zm, 4.6}, 1.4, {z0, 4.6}, {z1, 8.3}, kWallT);
            if (L.chamfer) {
                cbox(e, {zm - 1.55, 4.45, -0.06}, {zm - 1.35, 4.6, kWallT + 0.06}, 0.01);
                cbox(e, {zm + 1.35, 4.45, -0.06}, {zm + 1.55, 4.6, kWallT + 0.06}, 0.01);
            }
        } else {
            box(e, {z0, 0, 0}, {z1, 8.3, kWallT});
        }
    }
    if (L.mould_seg) straight_sweep(e, skirting_profile(L.mould_seg, 0.24, 0.05), -kHalfLength, kHalfLength);
}

template <class E>
void end_wall(E& e, const ArchLevel& L, int far) {
    const double s = far ? 1.0 : -1.0;
    Local<E> at(e, basis({1, 0, 0}, {0, 1, 0}, {0, 0, s}, {0, 0, s * kHalfLength}));
    if (L.tier == 0) {  // a plain wall, with the portal open at the near end
        if (far) {
            box(e, {-8.5, 0, 0}, {8.5, 16.8, kEndT});
        } else {
            box(e, {-8.5, 0, 0}, {-1.6, 16.8, kEndT});
            box(e, {1.6, 0, 0}, {8.5, 16.8, kEndT});
            box(e, {-1.6, 4.6, 0}, {1.6, 16.8, kEndT});
        }
        return;
    }
    for (int side = -1; side <= 1; side += 2) {
        const D2 lo = side < 0 ? D2{-8.5, 0} : D2{kArcadeOut, 0}, hi = side < 0 ? D2{-kArcadeOut, 8.3} : D2{8.5, 8.3};
        if (!L.windows) {
            box(e, {lo.x, lo.y, 0}, {hi.x, hi.y, kEndT});
        } else if (far) {
            window_panel(e, L.window_seg, {side * 6.7, 4.6}, 0.8, 2.6, lo, hi, kEndT);
        } else {  // aisle entrances
            const double xc = side * 6.7;
            box(e, {lo.x, 0, 0}, {xc - 1.0, 3.8, kEndT});
            box(e, {xc + 1.0, 0, 0}, {hi.x, 3.8, kEndT});
            arch_panel(e, L.window_seg * 2, {xc, 3.8}, 1.0, {lo.x, 3.8}, hi, kEndT);
        }
    }
    if (far) {  // two lancets behind the dais under the rose window
        window_panel(e, L.window_seg, {-2.6, 5.6}, 0.7, 3.2, {-kArcadeOut, 0}, {0, 7.2}, kEndT);
        window_panel(e, L.window_seg, {2.6, 5.6}, 0.7, 3.2, {0, 0}, {kArcadeOut, 7.2}, kEndT);
        round_panel(e, L.rose_seg, {0, 11.0}, 2.4, {-kArcadeOut, 7.2}, {kArcadeOut, 16.8}, kEndT);
    } else {  // the entrance: a triumphal arch as wide as the nave
        box(e, {-kArcadeOut, 0, 0}, {-3.7, 8.6, kEndT});
        box(e, {3.7, 0, 0}, {kArcadeOut, 8.6, kEndT});
        arch_panel(e, L.arch_seg * 2, {0, 8.6}, 3.7, {-kArcadeOut, 8.6}, {kArcadeOut, 16.8}, kEndT);
    }
}

D3 vault_point(double th, double z, double r) { return {r * std::cos(th), kVaultY + r * std::sin(th), z}; }

template <class E>
void rosette(E& e, const ArchLevel& L, D3 centre, D3 n, D3 u, D3 v, double rho) {
    const int nu = L.rosette_u, nv = L.rosette_v;
    std::vector<double> c, sn;
    if constexpr (E::kWrite) ring_table(nu, c, sn);
    surface(e, nu, nv, kWrapU | kPole0, [&](int i, int j) {
        const double t = static_cast<double>(j) / nv;
        if (j == 0) return centre + n * (0.45 * rho);
        const double a = 2 * kPi * i / nu, petals = std::cos(8 * a);
        const double rad = rho * t * (1.0 + 0.12 * petals);
        const double h = rho * 0.45 * (1.0 - t * t) * (1.0 + 0.25 * std::cos(16 * a) * t);
        return centre + (u * c[i] + v * sn[i]) * rad + n * h;
    });
}

template <class E>
void vault_bay(E& e, const ArchLevel& L, int k) {
    const double R = kVaultR, z0 = bay_z(k), z1 = bay_z(k + 1);
    if (L.tier == 0) {  // the haunches of one barrel over the whole nave, the crown open
        if (k == 0) {
            for (int side = 0; side < 2; ++side) {
                const double a0 = side ? 2 * kPi / 3 : 0.0;
                surface(e, 2, 1, 0, [&](int i, int j) {
                    return vault_point(a0 + kPi / 6 * i, j ? kHalfLength : -kHalfLength, R);
                });
            }
        }
        return;
    }
    if (!L.coffer_a) {
        const double delta = 1.2 / R;
        std::vector<double> th;
        for (int i = 0; i <= L.vault_seg; ++i) th.push_back(kPi * i / L.vault_seg);
        th.push_back(0.5 * kPi - delta);
        th.push_back(0.5 * kPi + delta);
        std::sort(th.begin(), th.end());
        std::vector<double> uniq;
        for (double a : th)
            if (uniq.empty() || a - uniq.back() > 1e-9) uniq.push_back(a);
        const int M = static_cast<int>(uniq.size()) - 1;
        int ia = 0, ib = 0;
        for (int i = 0; i <= M; ++i) {
            if (std::fabs(uniq[i] - (0.5 * kPi - delta)) < 1e-9) ia = i;
            if (std::fabs(uniq[i] - (0.5 * kPi + delta)) < 1e-9) ib = i;
        }
        const double zs[4] = {z0, z0 + 0.4, z1 - 0.4, z1};
        uint32_t first = 0;
        for (int zi = 0; zi < 4; ++zi)
            for (int i = 0; i <= M; ++i) {
                const uint32_t id = e.vert(vault_point(uniq[i], zs[zi], R));
                if (zi == 0 && i == 0) first = id;
            }
        auto g = [&](int zi, int i) { return first + static_cast<uint32_t>(zi * (M + 1) + i); };
        for (int zi = 0; zi < 3; ++zi)
            for (int i = 0; i < M; ++i) {
                if (zi == 1 && i >= ia && i < ib) continue;
                e.quad(g(zi, i), g(zi, i + 1), g(zi + 1, i + 1), g(zi + 1, i));
            }
        // Skylight reveal up through the vault shell.
        std::vector<std::pair<int, int>> loop;
        for (int i = ia; i <= ib; ++i) loop.push_back({1, i});
        for (int i = ib; i >= ia; --i) loop.push_back({2, i});
        const uint32_t up0 = e.vert(vault_point(uniq[loop[0].second], zs[loop[0].first], R + 0.45));
        for (size_t m = 1; m < loop.size(); ++m) e.vert(vault_point(uniq[loop[m].second], zs[loop[m].first], R + 0.45));
        for (size_t m = 0; m < loop.size(); ++m) {
            const size_t m1 = (m + 1) % loop.size();
            e.quad(g(loop[m].first, loop[m].second), g(loop[m1].first, loop[m1].second), up0 + static_cast<uint32_t>(m1),
                   up0 + static_cast<uint32_t>(m));
        }
        return;
    }
    // Coffered vault: each cell a flat band, a bevel down into a recess, a floor with a rosette;
    // the middle cells of the crown row are open skylights.
    const int na = L.coffer_a, nz = L.coffer_z;
    const double cw = R * kPi / na, cl = kBay / nz;
    const double band = 0.12 * std::fmin(cw, cl), bevel = 0.1 * std::fmin(cw, cl), depth = 0.14;
    for (int j = 0; j < nz; ++j)
        for (int i = 0; i < na; ++i) {
            const bool sky = std::abs(i - (na - 1) / 2) <= na / 7;  // glazed crown strip
            const double ta = kPi * i / na, tb = kPi * (i + 1) / na;
            const double za = z0 + cl * j, zb = z0 + cl * (j + 1);
            auto ring = [&](double inset, double r) {
                const double dt = inset / R;
                const uint32_t a = e.vert(vault_point(ta + dt, za + inset, r));
                e.vert(vault_point(tb - dt, za + inset, r));
                e.vert(vault_point(tb - dt, zb - inset, r));
                e.vert(vault_point(ta + dt, zb - inset, r));
                return a;
            };
            const uint32_t r0 = ring(0, R), r1 = ring(band, R);
            const uint32_t r2 = sky ? ring(band, R + 0.45) : ring(band + bevel, R + depth);
            for (uint32_t m = 0; m < 4; ++m) {
                const uint32_t m1 = (m + 1) % 4;
                e.quad(r0 + m, r0 + m1, r1 + m1, r1 + m);
                e.quad(r1 + m, r1 + m1, r2 + m1, r2 + m);
            }
            if (sky) continue;
            e.quad(r2 + 0, r2 + 1, r2 + 2, r2 + 3);
            if (L.rosette_u) {
                const double tc = 0.5 * (ta + tb), zc = 0.5 * (za + zb);
                const D3 n{-std::cos(tc), -std::sin(tc), 0}, u{-std::sin(tc), std::cos(tc), 0}, v{0, 0, 1};
                // The recess floor is the chord plane of the recess ring.
                const double rf = (R + depth) * std::cos(0.5 * (tb - ta) - (band + bevel) / R);
                const double rho = 0.3 * (std::fmin(cw, cl) - 2 * (band + bevel));
                rosette(e, L, vault_point(tc, zc, rf - 0.002), n, u, v, rho);
            }
        }
}

template <class E>
void ribs(E& e, const ArchLevel& L) {
    if (L.tier < 2) return;
    std::vector<D2> prof;  // (inward offset from the vault surface, offset along z)
    if (L.rib_prof == 4) prof = {{-0.05, -0.22}, {0.32, -0.22}, {0.32, 0.22}, {-0.05, 0.22}};
    else prof = {{-0.05, -0.22}, {0.2, -0.22}, {0.28, -0.15}, {0.34, -0.06}, {0.34, 0.06}, {0.28, 0.15}, {0.2, 0.22}, {-0.05, 0.22}};
    const int nu = static_cast<int>(prof.size()), nv = L.rib_seg;
    const double ch = L.chamfer ? 0.015 : 0;
    for (int k = 1; k < kBays; ++k) {
        const double z = bay_z(k);
        surface(e, nu, nv, kWrapU, [&](int i, int j) {
            const double th = kPi * j / nv;
            return vault_point(th, z + prof[i].y, kVaultR - prof[i].x);
        });
        for (int side = -1; side <= 1; side += 2) {
            abox(e, {side * (kArcadeIn - 0.4), 11.6, z - 0.27}, {side * (kArcadeIn + 0.01), kVaultY + 0.02, z + 0.27}, ch);
            if (L.shaft_u) {
                const double r = 0.13;
                surface(e, L.shaft_u, 1, 0, [&](int i, int j) {
                    const double a = 0.5 * kPi + kPi * i / L.shaft_u;
                    return D3{side * (kArcadeIn + r * std::cos(a)), j ? 11.6 : kSpring, z + r * std::sin(a)};
                });
            }
        }
    }
}

template <class E>
void mouldings(E& e, const ArchLevel& L) {
    if (!L.mould_seg) return;
    const std::vector<D2> course = course_profile(L.mould_seg, 0.22, 0.16);
    for (int side = 0; side < 2; ++side) {
        const double s = side ? 1.0 : -1.0;
        // Local frame: x along the nave, "out" (-z) towards the nave axis.
        Local<E> at(e, basis({0, 0, 1}, {0, 1, 0}, {s, 0, 0}, {s * kArcadeIn, 0, 0}));
        {
            Local<E> up(e, translate({0, kStringY - 0.11, 0}));
            straight_sweep(e, course, -kHalfLength, kHalfLength);
        }
        {
            Local<E> up(e, translate({0, kVaultY - 0.22, 0}));
            straight_sweep(e, course, -kHalfLength, kHalfLength);
        }
    }
}

template <class E>
void dais(E& e, const ArchLevel& L) {
    const double b = L.chamfer ? 0.02 : 0.0;
    if (L.tier == 0) {
        box(e, {-kDaisX, 0, kDaisZ0}, {kDaisX, kDaisH, kHalfLength});
        for (int i = 1; i <= kSteps; ++i) {
            const double za = kDaisZ0 - kStepDepth * (kSteps + 1 - i);
            box(e, {-kStairHalf, 0, za}, {kStairHalf, kStepRise * i, za + kStepDepth});
        }
        box(e, {-1.2, kDaisH, 12.0}, {1.2, 2.0, 12.9});
        return;
    }
    slab(e, {-kDaisX, 0, kDaisZ0}, {kDaisX, kDaisH, kHalfLength}, b + 0.001);
    for (int i = 1; i <= kSteps; ++i) {
        const double za = kDaisZ0 - kStepDepth * (kSteps + 1 - i), zb = za + kStepDepth;
        slab(e, {-kStairHalf, 0, za}, {kStairHalf, kStepRise * i, zb}, 0.6 * b + 0.001);
    }
    // Sloped cheek walls beside the stair.
    for (int side = -1; side <= 1; side += 2) {
        const double xa = side * kStairHalf, xb = side * (kStairHalf + 0.4);
        const double lo[2] = {std::fmin(xa, xb), std::fmax(xa, xb)};
        const double za = kStairZ0, zb = kDaisZ0 + 0.3;
        const D3 p[8] = {{lo[0], 0, za}, {lo[1], 0, za}, {lo[0], 0.45, za}, {lo[1], 0.45, za},
                         {lo[0], 0, zb}, {lo[1], 0, zb}, {lo[0], kDaisH + 0.3, zb}, {lo[1], kDaisH + 0.3, zb}};
        hexa(e, p);
    }
    // Altar: a chamfered block under an overhanging top, two candlesticks.
    abox(e, {-1.2, kDaisH, 12.0}, {1.2, 1.9, 12.9}, L.chamfer ? 0.02 : 0);
    abox(e, {-1.35, 1.9, 11.9}, {1.35, 2.0, 13.0}, L.chamfer ? 0.01 : 0);
    if (L.tier < 2) return;
    std::vector<D2> stick;
    const int n = std::max(2, L.lathe_prof);
    for (int k = 0; k <= 2 * n; ++k) {
        const double t = static_cast<double>(k) / (2 * n);
        const double r = 0.02 + 0.05 * (1 - t) * (1 - t) * (1 - t) + 0.015 * std::sin(kPi * t * 3) * std::sin(kPi * t * 3);
        stick.push_back({r, 2.0 + 0.55 * t});
    }
    stick.push_back({0.045, 2.55});
    stick.push_back({0.0, 2.56});
    for (int side = -1; side <= 1; side += 2) {
        Local<E> at(e, translate({side * 0.9, 0, 12.45}));
        lathe(e, std::max(8, L.baluster_u), stick, kPole1);
    }
}

template <class E>
void balustrade(E& e, const ArchLevel& L) {
    if (!L.balustrade) return;
    std::vector<D2> prof;
    const int nv = L.baluster_v;
    for (int k = 0; k <= nv; ++k) {
        const double t = static_cast<double>(k) / nv;
        const double bump = std::sin(kPi * t) * std::sin(kPi * t) * (1.25 - t);
        prof.push_back({0.026 + 0.04 * bump + (t < 0.08 || t > 0.92 ? 0.012 : 0.0), t * 0.62});
    }
    const double y0 = kDaisH + 0.08, ch = 0.008;
    auto post = [&](double x, double z) {
        Local<E> at(e, translate({x, y0, z}));
        lathe(e, L.baluster_u, prof);
    };
    for (int side = -1; side <= 1; side += 2) {
        const double x = side * (kDaisX - 0.12);
        abox(e, {x - 0.07, kDaisH, kDaisZ0 + 0.05}, {x + 0.07, y0, kHalfLength}, ch);
        abox(e, {x - 0.08, y0 + 0.62, kDaisZ0 + 0.05}, {x + 0.08, y0 + 0.7, kHalfLength}, ch);
        for (int k = 0; k < 23; ++k) post(x, kDaisZ0 + 0.2 + 0.2 * k);
        const double xa = side * (kStairHalf + 0.45), xb = side * (kDaisX - 0.05);
        abox(e, {xa, kDaisH, kDaisZ0 + 0.05}, {xb, y0, kDaisZ0 + 0.19}, ch);
        abox(e, {xa, y0 + 0.62, kDaisZ0 + 0.04}, {xb, y0 + 0.7, kDaisZ0 + 0.2}, ch);
        for (int k = 0; k < 3; ++k) post(side * (kStairHalf + 0.55 + 0.18 * k), kDaisZ0 + 0.12);
    }
}

template <class E>
void tracery(E& e, const ArchLevel& L) {
    if (!L.tracery) return;
    const double zc = kHalfLength + 0.5 * kEndT;
    const int nu = L.tracery_u, nv = L.tracery_v;
    auto ring = [&](double R, double r, double x, double y) {
        Local<E> at(e, translate({x, y, zc}) * rot_x(0.5 * kPi));
        torus(e, std::max(8, static_cast<int>(std::floor(nu * R / 2.4 + 0.5))), nv, R, r);
    };
    ring(2.36, 0.09, 0, 11.0);
    ring(0.75, 0.08, 0, 11.0);
    for (int k = 0; k < 12; ++k) {
        const double a = 2 * kPi * k / 12, a2 = a + kPi / 12;
        const D3 dir{std::cos(a), std::sin(a), 0};
        {
            Local<E> at(e, frame_along(dir, {0.7 * dir.x, 11.0 + 0.7 * dir.y, zc}));
            cylinder(e, std::max(6, nv * 2), 0.05, 0.0, 1.62);
        }
        ring(0.3, 0.035, 1.55 * std::cos(a2), 11.0 + 1.55 * std::sin(a2));
    }
}

}  // namespace

template <class E>
void emit_architecture(E& e, const Part& p) {
    const ArchLevel& L = *p.arch;
    switch (p.kind) {
        case PartKind::floor_base: floor_base(e); break;
        case PartKind::tiles: tiles(e, L, p.i0, p.i1); break;
        case PartKind::column: column(e, L, (p.i0 < 7 ? -1.0 : 1.0) * kColX, bay_z(p.i0 % 7 + 1)); break;
        case PartKind::pilasters: pilasters(e, L); break;
        case PartKind::arcade_bay: arcade_bay(e, L, p.i0, p.i1); break;
        case PartKind::aisle_ceiling: aisle_ceiling(e, L, p.i0); break;
        case PartKind::outer_wall: outer_wall(e, L, p.i0); break;
        case PartKind::end_wall: end_wall(e, L, p.i0); break;
        case PartKind::vault_bay: vault_bay(e, L, p.i0); break;
        case PartKind::ribs: ribs(e, L); break;
        case PartKind::mouldings: mouldings(e, L); break;
        case PartKind::dais: dais(e, L); break;
        case PartKind::balustrade: balustrade(e, L); break;
        case PartKind::tracery: tracery(e, L); break;
        default: break;
    }
}

template void emit_architecture<Counter>(Counter&, const Part&);
template void emit_architecture<Writer>(Writer&, const Part&);

}  // namespace bvhforge::procedural
