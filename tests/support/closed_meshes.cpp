#include "support/closed_meshes.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <random>
#include <unordered_map>
#include <utility>

#include "bvhforge/error.h"
#include "bvhforge/tools/mesh_io.h"

using bvhforge::Mesh;
using bvhforge::TriangleIndices;
using bvhforge::Vec3;

namespace bvhf_test {

namespace {

using D3 = std::array<double, 3>;

D3 add(D3 a, D3 b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
D3 sub(D3 a, D3 b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
D3 mul(double s, D3 a) { return {s * a[0], s * a[1], s * a[2]}; }
double dot(D3 a, D3 b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
D3 cross(D3 a, D3 b) { return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]}; }
double norm(D3 a) { return std::sqrt(dot(a, a)); }
D3 unit(D3 a) { return mul(1.0 / norm(a), a); }
D3 to_d3(Vec3 v) { return {v.x, v.y, v.z}; }
Vec3 to_vec3(D3 a) { return Vec3{float(a[0]), float(a[1]), float(a[2])}; }
/// A double point rounded to float32 and back: what a float32 array holds.
D3 rounded(D3 a) { return to_d3(to_vec3(a)); }

/// Distance from x to the next float32 away from zero.
double ulp(double x) {
    const float f = float(std::fabs(x));
    return double(std::nextafter(f, std::numeric_limits<float>::infinity())) - double(f);
}

/// Flips triangles whose normal points towards `inside` of their centroid (convex and
/// star-shaped meshes: the origin).
void orient_away_from(Mesh& m, D3 inside) {
    for (TriangleIndices& t : m.triangles) {
        const D3 a = to_d3(m.vertices[t.v0]), b = to_d3(m.vertices[t.v1]), c = to_d3(m.vertices[t.v2]);
        const D3 centroid = mul(1.0 / 3.0, add(add(a, b), c));
        if (dot(cross(sub(b, a), sub(c, a)), sub(centroid, inside)) < 0) std::swap(t.v1, t.v2);
    }
}

/// Smallest distance from the origin to a triangle's plane: for a convex mesh containing the
/// origin, the ball of that radius is inside.
double inner_radius_about_origin(const Mesh& m) {
    double r = std::numeric_limits<double>::infinity();
    for (const TriangleIndices& t : m.triangles) {
        const D3 a = to_d3(m.vertices[t.v0]), b = to_d3(m.vertices[t.v1]), c = to_d3(m.vertices[t.v2]);
        const D3 n = unit(cross(sub(b, a), sub(c, a)));
        r = std::min(r, std::fabs(dot(n, a)));
    }
    return r;
}

/// The 26 directions with components in {-1, 0, 1}: zeros and ties stress the watertight
/// test's choice of the dominant axis and its shear.
const std::vector<D3>& lattice_directions() {
    static const std::vector<D3> dirs = [] {
        std::vector<D3> d;
        for (int x = -1; x <= 1; ++x)
            for (int y = -1; y <= 1; ++y)
                for (int z = -1; z <= 1; ++z)
                    if (x || y || z) d.push_back({double(x), double(y), double(z)});
        return d;
    }();
    return dirs;
}

/// The lattice direction closest in angle to unit vector u.
D3 nearest_lattice(D3 u) {
    D3 best{};
    double best_cos = -2;
    for (const D3& l : lattice_directions()) {
        const double c = dot(l, u) / norm(l);
        if (c > best_cos) best_cos = c, best = l;
    }
    return best;
}

std::string format_scale(double x) {
    if (x == 0) return "0";
    char buf[32];
    std::snprintf(buf, sizeof buf, "%s1e%d", x < 0 ? "-" : "", int(std::lround(std::log10(std::fabs(x)))));
    return buf;
}

}  // namespace

// ---- meshes --------------------------------------------------------------------------------------

uint64_t edges_not_shared_by_two(const Mesh& mesh) {
    std::unordered_map<uint64_t, uint32_t> uses;
    uses.reserve(3 * mesh.triangles.size());
    for (const TriangleIndices& t : mesh.triangles) {
        const uint32_t v[3] = {t.v0, t.v1, t.v2};
        for (int k = 0; k < 3; ++k) {
            const uint32_t a = std::min(v[k], v[(k + 1) % 3]), b = std::max(v[k], v[(k + 1) % 3]);
            ++uses[(uint64_t(a) << 32) | b];
        }
    }
    uint64_t bad = 0;
    for (const auto& [edge, count] : uses) bad += count != 2;
    return bad;
}

TestMesh tetrahedron() {
    TestMesh t;
    t.name = "tetrahedron";
    t.kind = ShapeKind::convex;
    t.mesh.vertices = {{1, 1, 1}, {1, -1, -1}, {-1, 1, -1}, {-1, -1, 1}};
    t.mesh.triangles = {{0, 1, 2}, {0, 1, 3}, {0, 2, 3}, {1, 2, 3}};
    orient_away_from(t.mesh, {0, 0, 0});
    t.inner_radius = inner_radius_about_origin(t.mesh);
    return t;
}

TestMesh cube() {
    TestMesh t;
    t.name = "cube";
    t.kind = ShapeKind::convex;
    for (int i = 0; i < 8; ++i) t.mesh.vertices.push_back(Vec3{i & 1 ? 1.f : -1.f, i & 2 ? 1.f : -1.f, i & 4 ? 1.f : -1.f});
    // Two triangles per face, split along the diagonal through corner 0 or 7.
    const uint32_t faces[6][4] = {{0, 1, 3, 2}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 3, 7, 5}};
    for (const auto& f : faces) {
        t.mesh.triangles.push_back({f[0], f[1], f[2]});
        t.mesh.triangles.push_back({f[0], f[2], f[3]});
    }
    orient_away_from(t.mesh, {0, 0, 0});
    t.inner_radius = inner_radius_about_origin(t.mesh);
    return t;
}

TestMesh icosphere(uint32_t levels) {
    const double p = (1.0 + std::sqrt(5.0)) / 2.0;
    std::vector<D3> v = {{-1, p, 0}, {1, p, 0}, {-1, -p, 0}, {1, -p, 0}, {0, -1, p}, {0, 1, p},
                         {0, -1, -p}, {0, 1, -p}, {p, 0, -1}, {p, 0, 1}, {-p, 0, -1}, {-p, 0, 1}};
    for (D3& x : v) x = unit(x);
    std::vector<TriangleIndices> f = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                                      {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
                                      {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
    for (uint32_t level = 0; level < levels; ++level) {
        std::map<std::pair<uint32_t, uint32_t>, uint32_t> midpoint;
        auto mid = [&](uint32_t a, uint32_t b) {
            const auto key = std::minmax(a, b);
            auto it = midpoint.find(key);
            if (it != midpoint.end()) return it->second;
            v.push_back(unit(mul(0.5, add(v[a], v[b]))));
            return midpoint[key] = uint32_t(v.size() - 1);
        };
        std::vector<TriangleIndices> next;
        for (const TriangleIndices& t : f) {
            const uint32_t ab = mid(t.v0, t.v1), bc = mid(t.v1, t.v2), ca = mid(t.v2, t.v0);
            next.push_back({t.v0, ab, ca});
            next.push_back({t.v1, bc, ab});
            next.push_back({t.v2, ca, bc});
            next.push_back({ab, bc, ca});
        }
        f = std::move(next);
    }
    TestMesh t;
    t.name = "icosphere-" + std::to_string(levels);
    t.kind = ShapeKind::convex;
    for (const D3& x : v) t.mesh.vertices.push_back(to_vec3(x));
    t.mesh.triangles = f;
    orient_away_from(t.mesh, {0, 0, 0});
    t.inner_radius = inner_radius_about_origin(t.mesh);
    return t;
}

TestMesh perturbed_sphere(uint32_t levels, uint32_t seed, double amplitude) {
    TestMesh t = icosphere(levels);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-amplitude, amplitude);
    for (Vec3& x : t.mesh.vertices) x = to_vec3(mul(1.0 + u(rng), to_d3(x)));
    t.name = "perturbed-sphere-" + std::to_string(levels);
    t.kind = ShapeKind::star;
    orient_away_from(t.mesh, {0, 0, 0});
    return t;
}

TestMesh torus(uint32_t around, uint32_t tube, double major_radius, double minor_radius) {
    TestMesh t;
    t.name = "torus";
    t.kind = ShapeKind::torus;
    t.major_radius = major_radius;
    t.minor_radius = minor_radius;
    const double two_pi = 2.0 * std::acos(-1.0);
    for (uint32_t i = 0; i < around; ++i) {
        const double phi = two_pi * i / around;
        for (uint32_t j = 0; j < tube; ++j) {
            const double theta = two_pi * j / tube;
            const double rho = major_radius + minor_radius * std::cos(theta);
            t.mesh.vertices.push_back(to_vec3({rho * std::cos(phi), rho * std::sin(phi), minor_radius * std::sin(theta)}));
        }
    }
    auto at = [&](uint32_t i, uint32_t j) { return (i % around) * tube + (j % tube); };
    for (uint32_t i = 0; i < around; ++i) {
        for (uint32_t j = 0; j < tube; ++j) {
            const uint32_t a = at(i, j), b = at(i + 1, j), c = at(i + 1, j + 1), d = at(i, j + 1);
            t.mesh.triangles.push_back({a, b, c});
            t.mesh.triangles.push_back({a, c, d});
        }
    }
    // Outward: away from the core circle at the triangle's angle.
    for (TriangleIndices& tri : t.mesh.triangles) {
        const D3 a = to_d3(t.mesh.vertices[tri.v0]), b = to_d3(t.mesh.vertices[tri.v1]), c = to_d3(t.mesh.vertices[tri.v2]);
        const D3 centroid = mul(1.0 / 3.0, add(add(a, b), c));
        const double rxy = std::hypot(centroid[0], centroid[1]);
        const D3 core{major_radius * centroid[0] / rxy, major_radius * centroid[1] / rxy, 0};
        if (dot(cross(sub(b, a), sub(c, a)), sub(centroid, core)) < 0) std::swap(tri.v1, tri.v2);
    }
    return t;
}

TestMesh plane_grid(uint32_t cells, double jitter, uint32_t seed) {
    TestMesh t;
    t.name = "plane-grid";
    t.kind = ShapeKind::plane;
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-jitter, jitter);
    const double h = 2.0 / cells;
    for (uint32_t j = 0; j <= cells; ++j) {
        for (uint32_t i = 0; i <= cells; ++i) {
            double x = -1.0 + h * i, y = -1.0 + h * j;
            // Only interior vertices move, so the triangles still cover exactly the square.
            if (i > 0 && i < cells) x += h * u(rng);
            if (j > 0 && j < cells) y += h * u(rng);
            if (i == cells) x = 1.0;
            if (j == cells) y = 1.0;
            t.mesh.vertices.push_back(Vec3{float(x), float(y), 0.0f});
        }
    }
    for (uint32_t j = 0; j < cells; ++j) {
        for (uint32_t i = 0; i < cells; ++i) {
            const uint32_t a = j * (cells + 1) + i, b = a + 1, c = a + cells + 1, d = c + 1;
            if ((i + j) % 2) {
                t.mesh.triangles.push_back({a, b, d});
                t.mesh.triangles.push_back({a, d, c});
            } else {
                t.mesh.triangles.push_back({a, b, c});
                t.mesh.triangles.push_back({b, d, c});
            }
        }
    }
    return t;
}

std::vector<TestMesh> synthetic_meshes(uint32_t ico_levels) {
    std::vector<TestMesh> m;
    m.push_back(tetrahedron());
    m.push_back(cube());
    m.push_back(icosphere(1));
    m.push_back(icosphere(ico_levels));
    m.push_back(perturbed_sphere(ico_levels, 7, 0.15));
    m.push_back(torus(48, 24, 1.0, 0.3));
    m.push_back(plane_grid(64, 0.3, 5));
    return m;
}

std::optional<TestMesh> closed_real_mesh(const std::string& path, const std::string& name, std::string* why) {
    Mesh mesh;
    try {
        mesh = bvhforge::load_mesh(path);
    } catch (const std::exception& e) {
        if (why) *why = e.what();
        return std::nullopt;
    }
    if (const uint64_t open = edges_not_shared_by_two(mesh); open != 0) {
        if (why) *why = path + ": " + std::to_string(open) + " edges not shared by exactly two triangles (not closed)";
        return std::nullopt;
    }
    // Canonical frame: the box's centre at the origin, its largest half-extent 1.
    D3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
    for (const Vec3& v : mesh.vertices) {
        const D3 x = to_d3(v);
        for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], x[k]), hi[k] = std::max(hi[k], x[k]);
    }
    const D3 centre = mul(0.5, add(lo, hi));
    const double half = 0.5 * std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
    for (Vec3& v : mesh.vertices) v = to_vec3(mul(1.0 / half, sub(to_d3(v), centre)));

    TestMesh t;
    t.name = name;
    t.kind = ShapeKind::general;
    t.vertex_normals.assign(mesh.vertices.size(), D3{0, 0, 0});
    t.vertex_spacing.assign(mesh.vertices.size(), std::numeric_limits<double>::infinity());
    for (const TriangleIndices& tri : mesh.triangles) {
        const uint32_t v[3] = {tri.v0, tri.v1, tri.v2};
        const D3 a = to_d3(mesh.vertices[v[0]]), b = to_d3(mesh.vertices[v[1]]), c = to_d3(mesh.vertices[v[2]]);
        const D3 n = cross(sub(b, a), sub(c, a));  // twice the area times the normal: area-weighted
        for (int k = 0; k < 3; ++k) {
            t.vertex_normals[v[k]] = add(t.vertex_normals[v[k]], n);
            const double e = norm(sub(to_d3(mesh.vertices[v[(k + 1) % 3]]), to_d3(mesh.vertices[v[k]])));
            if (e > 0) {
                t.vertex_spacing[v[k]] = std::min(t.vertex_spacing[v[k]], e);
                t.vertex_spacing[v[(k + 1) % 3]] = std::min(t.vertex_spacing[v[(k + 1) % 3]], e);
            }
        }
    }
    for (D3& n : t.vertex_normals) n = norm(n) > 0 ? unit(n) : D3{0, 0, 1};
    t.mesh = std::move(mesh);
    return t;
}

std::vector<TestMesh> shared_closed_meshes(const std::string& shared_dir, std::vector<std::string>* skipped) {
    std::vector<TestMesh> out;
    for (const char* name : {"spot", "cow", "homer", "fandisk", "rocker-arm"}) {
        const std::filesystem::path path =
            std::filesystem::path(shared_dir) / "data/meshes/scanned/small" / (std::string(name) + ".obj");
        if (!std::filesystem::exists(path)) {
            if (skipped) skipped->push_back(path.string() + ": not found");
            continue;
        }
        std::string why;
        if (std::optional<TestMesh> m = closed_real_mesh(path.string(), name, &why)) {
            out.push_back(std::move(*m));
        } else if (skipped) {
            skipped->push_back(why);
        }
    }
    return out;
}

// ---- placements ----------------------------------------------------------------------------------

std::vector<Placement> placements() {
    std::vector<Placement> p;
    const std::array<double, 3> signs[3] = {{1, 1, 1}, {-1, -1, -1}, {1, -1, 0.5}};
    for (double scale : {1e-3, 1.0, 1e3, 1e6}) {
        p.push_back({scale, {0, 0, 0}, format_scale(scale) + " @ 0"});
        for (double m : {1.0, 1e3, 1e6}) {
            // Offsets below the scale change nothing; above 2000 x scale float32 cannot hold the mesh.
            if (m < scale || m > 2000 * scale) continue;
            const char* sign_names[3] = {"+", "-", "+-"};
            for (int s = 0; s < 3; ++s) {
                p.push_back({scale, {m * signs[s][0], m * signs[s][1], m * signs[s][2]},
                             format_scale(scale) + " @ " + sign_names[s] + format_scale(m)});
            }
        }
    }
    return p;
}

Mesh place(const TestMesh& mesh, const Placement& placement) {
    Mesh world = mesh.mesh;
    world.name = mesh.name + " at " + placement.label;
    for (Vec3& v : world.vertices) v = to_vec3(add(placement.offset, mul(placement.scale, to_d3(v))));
    return world;
}

// ---- rays ----------------------------------------------------------------------------------------

const char* aim_name(Aim aim) {
    switch (aim) {
        case Aim::vertex: return "vertex";
        case Aim::edge_midpoint: return "edge-mid";
        case Aim::edge_random: return "edge-rand";
        case Aim::axis: return "axis";
        case Aim::off_mask: return "off-mask";
    }
    return "?";
}

const char* side_name(Side side, ShapeKind kind) {
    if (kind == ShapeKind::plane) return side == Side::inside ? "below" : "above";
    return side == Side::inside ? "inside" : "outside";
}

std::vector<Aim> aims_for(ShapeKind kind) {
    std::vector<Aim> a{Aim::vertex, Aim::edge_midpoint, Aim::edge_random, Aim::axis};
    if (kind == ShapeKind::plane) a.push_back(Aim::off_mask);
    return a;
}

namespace {

/// A point on the surface, in the canonical frame and in the world (float32-representable).
struct Target {
    D3 local, world;
    D3 normal{0, 0, 1};   ///< general meshes: the interpolated vertex normal
    double spacing = 0;   ///< general meshes: the local edge length
};

class RayMaker {
public:
    RayMaker(const TestMesh& mesh, const Placement& placement, uint64_t seed)
        : mesh_(mesh), placement_(placement), world_(place(mesh, placement)), rng_(seed) {
        for (const Vec3& v : world_.vertices) {
            max_coordinate_ = std::max({max_coordinate_, std::fabs(double(v.x)), std::fabs(double(v.y)), std::fabs(double(v.z))});
        }
    }

    /// One ray aimed at a surface point (or, off_mask, beside the plane's square).
    void make(Aim aim, Side side, AimedRays& out) {
        const double scale = placement_.scale;
        Target p;
        D3 origin_target{}, direction{};
        bool direct = false;  // direction given exactly (lattice rays): the origin is P - direction
        for (;;) {
            const Aim where = aim == Aim::axis ? pick_axis_target_kind() : aim;
            if (where == Aim::off_mask) {
                p = off_mask_target();
            } else if (!pick_target(where, p)) {
                continue;
            }
            const double outward = side == Side::outside ? 1.0 : -1.0;
            if (mesh_.kind == ShapeKind::plane) {
                const D3 up{0, 0, outward};
                if (aim == Aim::axis || (aim == Aim::off_mask && coin())) {
                    D3 l;
                    do {
                        l = lattice_directions()[rng_() % 26];
                    } while (dot(l, up) <= 0);
                    direction = mul(-uniform(0.05, 2.0) * scale, l);
                    direct = true;
                } else {
                    D3 w;
                    do {
                        w = unit(add(up, random_in_ball(1.0)));
                    } while (dot(w, up) < 0.5);
                    origin_target = add(p.world, mul(uniform(0.05, 2.0) * scale, w));
                }
                break;
            }
            if (mesh_.kind == ShapeKind::convex && aim == Aim::axis) {
                // A lattice line through P that passes inside the inner ball: convexity makes P its
                // only crossing between the ball and the outside.
                std::vector<D3> ok;
                for (const D3& l : lattice_directions()) {
                    const D3 lu = unit(l);
                    const double foot = dot(p.local, lu);
                    if (foot > 0 && norm(sub(p.local, mul(foot, lu))) < 0.9 * mesh_.inner_radius) ok.push_back(l);
                }
                if (ok.empty()) continue;
                const D3 l = ok[rng_() % ok.size()];
                const double foot = dot(p.local, unit(l));
                const double s = side == Side::inside ? uniform(0.1, 1.0) * foot : uniform(0.05, 2.0);
                direction = mul(-outward * s * scale / norm(l), l);
                direct = true;
                break;
            }
            if (mesh_.kind == ShapeKind::convex || mesh_.kind == ShapeKind::star || mesh_.kind == ShapeKind::torus) {
                // The anchor: an interior point whose line through P crosses the surface only at P.
                D3 anchor{0, 0, 0};
                if (mesh_.kind == ShapeKind::convex) anchor = random_in_ball(0.8 * mesh_.inner_radius);
                if (mesh_.kind == ShapeKind::torus) {
                    const double rxy = std::hypot(p.local[0], p.local[1]);
                    anchor = {mesh_.major_radius * p.local[0] / rxy, mesh_.major_radius * p.local[1] / rxy, 0};
                }
                if (aim == Aim::axis) {
                    // Lattice direction nearest the anchor line: only the one-sided check holds.
                    const D3 radial = sub(p.local, anchor);
                    const D3 l = nearest_lattice(unit(radial));
                    const double s = uniform(0.05, mesh_.kind == ShapeKind::torus ? 0.8 : 0.5) * norm(radial);
                    direction = mul(-outward * s * scale / norm(l), l);
                    direct = true;
                    break;
                }
                const D3 anchor_world = add(placement_.offset, mul(scale, anchor));
                const D3 from_anchor = sub(p.world, anchor_world);
                if (side == Side::inside) {
                    origin_target = add(anchor_world, mul(uniform(0.0, 0.9), from_anchor));
                } else {
                    const double far = mesh_.kind == ShapeKind::torus ? 0.8 : 2.0;
                    origin_target = add(p.world, mul(uniform(0.05, far), from_anchor));
                }
                break;
            }
            // General mesh: along (or near, for lattice directions) the vertex normal, a short way.
            const double s = uniform(0.2, 1.0) * 0.5 * p.spacing * scale;
            if (aim == Aim::axis) {
                const D3 l = nearest_lattice(p.normal);
                direction = mul(-outward * s / norm(l), l);
                direct = true;
            } else {
                origin_target = add(p.world, mul(outward * s, p.normal));
            }
            break;
        }
        Vec3 d;
        if (direct) {
            // Each component rounded on its own: zeros stay zero and equal magnitudes stay equal.
            d = Vec3{float(direction[0]), float(direction[1]), float(direction[2])};
        } else {
            d = to_vec3(sub(p.world, origin_target));
        }
        const Vec3 o = to_vec3(sub(p.world, to_d3(d)));
        out.origins.insert(out.origins.end(), {o.x, o.y, o.z});
        out.directions.insert(out.directions.end(), {d.x, d.y, d.z});
        // The origin's rounding moves the crossing by about an ulp of the coordinates; the
        // triangle test's own error is of the same order, relative to the ray's length.
        const double length = norm(to_d3(d));
        const double coordinate = std::max({max_coordinate_, std::fabs(double(o.x)), std::fabs(double(o.y)), std::fabs(double(o.z))});
        const float tolerance = float(64.0 * ulp(coordinate) / length + 1e-5);
        out.tolerance.push_back(tolerance);
        out.any_hit_tmax.push_back(out.must_hit ? 1.0f + tolerance : std::numeric_limits<float>::infinity());
    }

private:
    double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }
    bool coin() { return rng_() & 1; }
    D3 random_in_ball(double radius) {
        D3 x;
        do {
            x = {uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)};
        } while (dot(x, x) > 1.0);
        return mul(radius, x);
    }
    Aim pick_axis_target_kind() {
        const Aim kinds[3] = {Aim::vertex, Aim::edge_midpoint, Aim::edge_random};
        return kinds[rng_() % 3];
    }
    bool on_plane_boundary(D3 local) const {
        return mesh_.kind == ShapeKind::plane && std::max(std::fabs(local[0]), std::fabs(local[1])) >= 1.0 - 1e-9;
    }
    /// Plane targets keep 1e-3 of the size from the border, where the surface ends: the offsets'
    /// rounding (up to 1.2e-4 of the size) could otherwise put a slanted ray past it.
    bool near_plane_border(D3 local) const {
        return mesh_.kind == ShapeKind::plane && std::max(std::fabs(local[0]), std::fabs(local[1])) >= 1.0 - 1e-3;
    }

    bool pick_target(Aim where, Target& p) {
        const Mesh& m = mesh_.mesh;
        if (where == Aim::vertex) {
            const uint32_t i = uint32_t(rng_() % m.vertices.size());
            p.local = to_d3(m.vertices[i]);
            p.world = to_d3(world_.vertices[i]);
            if (mesh_.kind == ShapeKind::general) p.normal = mesh_.vertex_normals[i], p.spacing = mesh_.vertex_spacing[i];
            return !near_plane_border(p.local);
        }
        const TriangleIndices& t = m.triangles[rng_() % m.triangles.size()];
        const uint32_t v[3] = {t.v0, t.v1, t.v2};
        const int k = int(rng_() % 3);
        const uint32_t a = v[k], b = v[(k + 1) % 3];
        const double s = where == Aim::edge_midpoint ? 0.5 : uniform(0.0, 1.0);
        const D3 la = to_d3(m.vertices[a]), lb = to_d3(m.vertices[b]);
        const D3 wa = to_d3(world_.vertices[a]), wb = to_d3(world_.vertices[b]);
        p.local = add(la, mul(s, sub(lb, la)));
        p.world = rounded(add(wa, mul(s, sub(wb, wa))));
        if (mesh_.kind == ShapeKind::general) {
            const D3 n = add(mul(1 - s, mesh_.vertex_normals[a]), mul(s, mesh_.vertex_normals[b]));
            if (norm(n) < 0.5) return false;  // the two normals nearly opposite: no clear side
            p.normal = unit(n);
            p.spacing = std::min(mesh_.vertex_spacing[a], mesh_.vertex_spacing[b]);
        }
        // Plane: an edge on the square's border is where the surface ends, not a seam.
        return !near_plane_border(p.local) && !(mesh_.kind == ShapeKind::plane && on_plane_boundary(la) && on_plane_boundary(lb) &&
                                                (la[0] == lb[0] || la[1] == lb[1]));
    }

    Target off_mask_target() {
        Target p;
        D3 x;
        do {
            x = {uniform(-2, 2), uniform(-2, 2), 0};
        } while (std::max(std::fabs(x[0]), std::fabs(x[1])) < 1.05);
        p.local = x;
        p.world = rounded(add(placement_.offset, mul(placement_.scale, x)));
        return p;
    }

    const TestMesh& mesh_;
    const Placement& placement_;
    Mesh world_;
    std::mt19937_64 rng_;
    double max_coordinate_ = 0;
};

}  // namespace

AimedRays aimed_rays(const TestMesh& mesh, const Placement& placement, Aim aim, Side side, uint64_t n, uint64_t seed) {
    if (aim == Aim::off_mask && mesh.kind != ShapeKind::plane) throw bvhforge::Error("off_mask rays need the plane");
    AimedRays rays;
    rays.must_hit = aim != Aim::off_mask;
    // Exact crossings: lines through an anchor inside (not the lattice rays of non-convex shapes),
    // and everything on the plane.
    rays.exact = mesh.kind == ShapeKind::plane || mesh.kind == ShapeKind::convex ||
                 ((mesh.kind == ShapeKind::star || mesh.kind == ShapeKind::torus) && aim != Aim::axis);
    rays.origins.reserve(3 * n);
    rays.directions.reserve(3 * n);
    rays.tolerance.reserve(n);
    rays.any_hit_tmax.reserve(n);
    RayMaker maker(mesh, placement, seed);
    for (uint64_t k = 0; k < n; ++k) maker.make(aim, side, rays);
    return rays;
}

std::string hex_ray(const float* origin, const float* direction) {
    char buf[256];
    std::snprintf(buf, sizeof buf, "origin (%a, %a, %a) direction (%a, %a, %a)", double(origin[0]), double(origin[1]),
                  double(origin[2]), double(direction[0]), double(direction[1]), double(direction[2]));
    return buf;
}

ReferenceCrossings reference_crossings(const Mesh& world, const float* origin, const float* direction, double tmax) {
    // Moller-Trumbore in double on the float32 inputs (their differences are exact in double),
    // boundaries included: an independent oracle, consulted only for rays that failed.
    // Inclusive by 1e-12 only: double rounding of these barycentrics is ~1e-15, while a ray that
    // slips past a fold does so by the float32 rounding of its origin, ~1e-11 and up.
    constexpr double kInclusive = 1e-12;
    const D3 o{origin[0], origin[1], origin[2]}, d{direction[0], direction[1], direction[2]};
    ReferenceCrossings r;
    for (const TriangleIndices& t : world.triangles) {
        const D3 a = to_d3(world.vertices[t.v0]), b = to_d3(world.vertices[t.v1]), c = to_d3(world.vertices[t.v2]);
        const D3 e1 = sub(b, a), e2 = sub(c, a), p = cross(d, e2);
        const double det = dot(e1, p);
        if (det == 0.0) continue;
        const D3 s = sub(o, a), q = cross(s, e1);
        const double u = dot(s, p) / det, v = dot(d, q) / det, hit_t = dot(e2, q) / det;
        if (u >= -kInclusive && v >= -kInclusive && u + v <= 1.0 + kInclusive && hit_t >= 0.0 && hit_t <= tmax) {
            r.first = std::min(r.first, hit_t);
            r.net += det > 0 ? 1 : -1;
        }
    }
    return r;
}

namespace {

/// Whether a closest hit fails the batch's demands: 0 fine, 1 a miss, 2 wrong.
int judge(const AimedRays& rays, size_t k, const bvhforge::Hit& hit, const TestMesh& mesh, const Placement& placement) {
    const bool hit_something = hit.prim != bvhforge::kNoHit;
    if (!rays.must_hit) return hit_something ? 2 : 0;
    if (!hit_something) return 1;
    const double t = hit.t, tol = rays.tolerance[k];
    if (rays.exact ? std::fabs(t - 1.0) > tol : t > 1.0 + tol) return 2;
    if (mesh.kind == ShapeKind::plane) {
        // The analytic mask: the hit point lies in the square (to the ray's tolerance).
        const float* o = &rays.origins[3 * k];
        const float* d = &rays.directions[3 * k];
        const double slack = tol * std::sqrt(double(d[0]) * d[0] + double(d[1]) * d[1] + double(d[2]) * d[2]);
        for (int a = 0; a < 2; ++a) {
            const double x = double(o[a]) + t * double(d[a]) - placement.offset[a];
            if (std::fabs(x) > placement.scale + slack) return 2;
        }
    }
    return 0;
}

}  // namespace

std::vector<RowResult> run_cases(bvhforge::Accel& accel, const TestMesh& mesh, const Placement& placement,
                                 const std::vector<CaseSpec>& cases, bool keep_hits) {
    using bvhforge::Hit;
    // One batch for all the cases: a query's fixed cost (waking the threads, a GPU copy) is paid once.
    std::vector<AimedRays> parts;
    std::vector<float> origins, directions, tmax;
    for (const CaseSpec& c : cases) {
        parts.push_back(aimed_rays(mesh, placement, c.aim, c.side, c.rays, c.seed));
        origins.insert(origins.end(), parts.back().origins.begin(), parts.back().origins.end());
        directions.insert(directions.end(), parts.back().directions.begin(), parts.back().directions.end());
        tmax.insert(tmax.end(), parts.back().any_hit_tmax.begin(), parts.back().any_hit_tmax.end());
    }
    const size_t n = tmax.size();
    bvhforge::RayBatch batch;
    batch.origins = bvhforge::host_view(origins.data(), n, 3);
    batch.directions = bvhforge::host_view(directions.data(), n, 3);
    std::vector<Hit> wt(n), mt(n);
    const auto start = std::chrono::steady_clock::now();
    accel.closest_hit(batch, bvhforge::hit_outputs(wt), {bvhforge::TriangleTest::watertight, false});
    const double wt_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    accel.closest_hit(batch, bvhforge::hit_outputs(mt), {bvhforge::TriangleTest::moller_trumbore, false});
    std::vector<uint8_t> occluded(n);
    bvhforge::RayBatch bounded = batch;
    bounded.tmax = bvhforge::host_view(tmax.data(), n);
    accel.any_hit(bounded, bvhforge::host_view(occluded.data(), n), {bvhforge::TriangleTest::watertight, false});

    const Mesh world = place(mesh, placement);
    std::vector<RowResult> results;
    size_t first_ray = 0;
    for (size_t c = 0; c < cases.size(); ++c) {
        const AimedRays& rays = parts[c];
        RowResult r;
        r.mesh = mesh.name;
        r.placement = placement.label;
        r.aim = cases[c].aim;
        r.side = cases[c].side;
        r.kind = mesh.kind;
        r.rays = rays.size();
        r.watertight_seconds = n ? wt_seconds * double(rays.size()) / double(n) : 0.0;
        for (size_t k = 0; k < rays.size(); ++k) {
            const size_t g = first_ray + k;
            int verdict = judge(rays, k, wt[g], mesh, placement);
            const bool any_ok = rays.must_hit ? occluded[g] == 1 : occluded[g] == 0;
            if (verdict == 0 && !any_ok) verdict = rays.must_hit ? 1 : 2;
            if (verdict != 0 && rays.must_hit) {
                // The float32 ray is not exactly the constructed one: where its exact segment does not
                // change sides of the surface (it misses, or grazes a ridge, entering and leaving
                // within rounding), no triangle test owes it a hit.
                const ReferenceCrossings ref = reference_crossings(world, &rays.origins[3 * k], &rays.directions[3 * k],
                                                                   1.0 + rays.tolerance[k]);
                if (ref.net == 0) {
                    ++r.excluded;
                    continue;
                }
                const double first = ref.first;
                // Where the oracle's crossing is not the constructed one (another part of the mesh
                // in the way), the watertight test must find the oracle's.
                if (verdict == 2 && wt[g].prim != bvhforge::kNoHit && occluded[g] == 1 &&
                    std::fabs(double(wt[g].t) - first) <= rays.tolerance[k]) {
                    verdict = 0;
                }
            }
            if (verdict == 1) ++r.watertight.misses;
            if (verdict == 2) ++r.watertight.wrong;
            if (verdict != 0 && r.failures.size() < 4) {
                char what[200];
                std::snprintf(what, sizeof what, " -> closest %s t %a prim %d, any-hit %d (tmax %a, |t - 1| allowed %a)",
                              verdict == 1 ? "MISS" : "WRONG", double(wt[g].t), int(wt[g].prim), int(occluded[g]),
                              double(rays.any_hit_tmax[k]), double(rays.tolerance[k]));
                r.failures.push_back({hex_ray(&rays.origins[3 * k], &rays.directions[3 * k]) + what});
            }
            const int mt_verdict = judge(rays, k, mt[g], mesh, placement);
            if (mt_verdict == 1) ++r.moller_trumbore.misses;
            if (mt_verdict == 2) ++r.moller_trumbore.wrong;
        }
        if (keep_hits) {
            r.watertight_hits.assign(wt.begin() + first_ray, wt.begin() + first_ray + rays.size());
            r.watertight_occluded.assign(occluded.begin() + first_ray, occluded.begin() + first_ray + rays.size());
        }
        first_ray += rays.size();
        results.push_back(std::move(r));
    }
    return results;
}

}  // namespace bvhf_test
