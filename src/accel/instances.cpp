// bvhforge::InstanceAccel: the instances' transforms are checked and inverted here (in double
// precision), their world boxes found from the meshes' root boxes, and the top level built as an
// Accel over those boxes; queries go to the top level's backend with the two-level tables.
#include "bvhforge/instances.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>

#include "accel/argument_checks.h"
#include "accel/backend.h"
#include "bvhforge/error.h"

namespace bvhforge {

using namespace argument_checks;

struct InstanceAccel::State {
    explicit State(const Device& d) : device(d), top(d) {}
    Device device;
    Accel top;
    std::vector<const Accel*> meshes;
    std::vector<uint32_t> mesh_of;  ///< per instance
    std::vector<Aabb> mesh_bounds;  ///< per mesh, object space
    InstanceTables tables;
    BuildOptions top_options;
    std::vector<Phase> phases;
    uint64_t generation_base = 0;
    bool built = false;
};

namespace {

using Affine = std::array<double, 12>;

/// The inverse of an affine map (row-major 3x4), or false when it is singular (|det| tiny against
/// the size of its entries) or not finite.
bool invert_affine(const Affine& m, Affine& inv) {
    const double a = m[0], b = m[1], c = m[2], d = m[4], e = m[5], f = m[6], g = m[8], h = m[9], i = m[10];
    const double det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g);
    double scale = 0;
    for (int k : {0, 1, 2, 4, 5, 6, 8, 9, 10}) scale = std::max(scale, std::fabs(m[k]));
    if (!std::isfinite(det) || !(std::fabs(det) > 1e-12 * scale * scale * scale)) return false;
    const double r[9] = {(e * i - f * h) / det, (c * h - b * i) / det, (b * f - c * e) / det,
                         (f * g - d * i) / det, (a * i - c * g) / det, (c * d - a * f) / det,
                         (d * h - e * g) / det, (b * g - a * h) / det, (a * e - b * d) / det};
    for (int row = 0; row < 3; ++row) {
        for (int col = 0; col < 3; ++col) inv[row * 4 + col] = r[row * 3 + col];
        inv[row * 4 + 3] = -(r[row * 3] * m[3] + r[row * 3 + 1] * m[7] + r[row * 3 + 2] * m[11]);
    }
    for (double v : inv)
        if (!std::isfinite(v)) return false;
    return true;
}

/// The world box of an object box under m: its eight corners mapped in double precision, rounded
/// outward to float and grown by 2^-20 of its magnitude, so the rays' rounding in either frame
/// never culls a hit.
Aabb world_box(const Aabb& b, const Affine& m) {
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (int corner = 0; corner < 8; ++corner) {
        const double p[3] = {corner & 1 ? b.hi.x : b.lo.x, corner & 2 ? b.hi.y : b.lo.y, corner & 4 ? b.hi.z : b.lo.z};
        for (int row = 0; row < 3; ++row) {
            const double w = m[row * 4] * p[0] + m[row * 4 + 1] * p[1] + m[row * 4 + 2] * p[2] + m[row * 4 + 3];
            lo[row] = std::min(lo[row], w);
            hi[row] = std::max(hi[row], w);
        }
    }
    float out[6];
    for (int axis = 0; axis < 3; ++axis) {
        const double pad = (std::fabs(lo[axis]) + std::fabs(hi[axis])) * 0x1p-20;
        out[axis] = std::nextafter(static_cast<float>(lo[axis] - pad), -INFINITY);
        out[3 + axis] = std::nextafter(static_cast<float>(hi[axis] + pad), INFINITY);
    }
    return Aabb{{out[0], out[1], out[2]}, {out[3], out[4], out[5]}};
}

/// The rows of a host array as doubles (row-major, `cols` each).
std::vector<double> host_rows(const ArrayView& v, const char* name) {
    if (v.memory != MemoryKind::host) throw Error(std::string(name) + ": must be a host array (it is read once, on the host)");
    std::vector<double> out(v.rows * v.cols);
    for (uint64_t r = 0; r < v.rows; ++r) {
        const std::vector<double> row = detail::row_as_doubles(v, r);
        std::copy(row.begin(), row.end(), out.begin() + r * v.cols);
    }
    return out;
}

}  // namespace

InstanceAccel::InstanceAccel(const Device& device) : state_(std::make_unique<State>(device)) {}
InstanceAccel::~InstanceAccel() = default;
InstanceAccel::InstanceAccel(InstanceAccel&&) noexcept = default;
InstanceAccel& InstanceAccel::operator=(InstanceAccel&&) noexcept = default;

const Device& InstanceAccel::device() const { return state_->device; }
void InstanceAccel::set_stream(void* cuda_stream) { state_->top.set_stream(cuda_stream); }
uint32_t InstanceAccel::num_instances() const { return static_cast<uint32_t>(state_->mesh_of.size()); }
uint32_t InstanceAccel::num_meshes() const { return static_cast<uint32_t>(state_->meshes.size()); }
std::vector<Phase> InstanceAccel::phases() const { return state_->phases; }
const Accel& InstanceAccel::top_level() const { return state_->top; }
void InstanceAccel::synchronize() { state_->top.synchronize(); }
double InstanceAccel::time_ms(const std::function<void()>& work) { return state_->top.time_ms(work); }

void InstanceAccel::build(const std::vector<const Accel*>& meshes, const ArrayView& mesh, const ArrayView& object_to_world,
                          const BuildOptions& top_level) {
    State& s = *state_;
    // A failed build leaves no instances (and no pointers into the earlier meshes).
    s.built = false;
    s.meshes.clear();
    s.mesh_of.clear();
    s.tables = InstanceTables{};
    if (meshes.empty()) throw Error("instances: no meshes");
    if (meshes.size() > 0xFFFFFFFEull) throw Error("instances: too many meshes");
    check_array(mesh, {"mesh", kIndex, 1}, ~0ull, s.device);
    if (mesh.rows == 0) throw Error("mesh: no instances");
    if (mesh.rows > kMaxTriangles) throw Error("mesh: " + std::to_string(mesh.rows) + " instances, more than " + std::to_string(kMaxTriangles));
    check_array(object_to_world, {"object_to_world", kReal, 12}, mesh.rows, s.device);
    std::vector<Aabb> bounds(meshes.size());
    std::vector<core::BottomLevel> bottoms(meshes.size());
    std::vector<uint32_t> counts(meshes.size());
    uint32_t depth = 0;
    for (size_t m = 0; m < meshes.size(); ++m) {
        const Accel* a = meshes[m];
        const std::string what = "meshes[" + std::to_string(m) + "]";
        if (!a) throw Error(what + ": null");
        if (a->device().kind != s.device.kind || a->device().id != s.device.id) throw Error(what + ": on " + to_string(a->device()) + ", the instances on " + to_string(s.device));
        Accel::Backend& b = const_cast<Accel*>(a)->backend();
        if (!b.built()) throw Error(what + ": not built (call build first)");
        if (!b.trace_range_note.empty()) throw Error(what + ": " + b.trace_range_note);
        uint32_t d = 0;
        bottoms[m] = b.bottom_level(false, &d);
        depth = std::max(depth, d);
        counts[m] = b.num_triangles();
        bounds[m] = b.root_bounds();
    }
    const std::vector<double> ids = host_rows(mesh, "mesh");
    std::vector<uint32_t> mesh_of(ids.size());
    for (size_t i = 0; i < ids.size(); ++i) {
        if (!(ids[i] >= 0 && ids[i] < double(meshes.size())))
            throw Error("mesh: instance " + std::to_string(i) + " names mesh " + std::to_string(static_cast<int64_t>(ids[i])) +
                        " of " + std::to_string(meshes.size()));
        mesh_of[i] = static_cast<uint32_t>(ids[i]);
    }
    s.meshes = meshes;
    s.mesh_of = std::move(mesh_of);
    s.mesh_bounds = std::move(bounds);
    s.tables.meshes = std::move(bottoms);
    s.tables.id_order.clear();
    s.tables.triangle_counts = std::move(counts);
    s.tables.depth_bound = depth;
    s.top_options = top_level;
    set_transforms(object_to_world);
}

void InstanceAccel::set_transforms(const ArrayView& object_to_world) {
    State& s = *state_;
    if (s.mesh_of.empty()) throw Error("instances: set_transforms before build");
    check_array(object_to_world, {"object_to_world", kReal, 12}, s.mesh_of.size(), s.device);
    const auto start = std::chrono::steady_clock::now();
    const std::vector<double> m = host_rows(object_to_world, "object_to_world");
    const size_t n = s.mesh_of.size();
    std::vector<core::InstanceRecord> records(n);
    std::vector<float> boxes(6 * n);
    for (size_t i = 0; i < n; ++i) {
        Affine to_world, to_object;
        std::copy(m.begin() + 12 * i, m.begin() + 12 * i + 12, to_world.begin());
        if (!invert_affine(to_world, to_object))
            throw Error("object_to_world: instance " + std::to_string(i) + "'s transform is singular or not finite");
        core::InstanceRecord& r = records[i];
        for (int k = 0; k < 12; ++k) {
            r.world_to_object[k] = static_cast<float>(to_object[k]);
            r.object_to_world[k] = static_cast<float>(to_world[k]);
        }
        r.mesh = s.mesh_of[i];
        // 1 / |inverse|_F <= the smallest singular value; shaved for the float transforms' rounding.
        double frobenius = 0;
        for (int k : {0, 1, 2, 4, 5, 6, 8, 9, 10}) frobenius += to_object[k] * to_object[k];
        r.min_scale = static_cast<float>(0.9999 / std::sqrt(frobenius));
        r.pad[0] = r.pad[1] = 0;
        const Aabb w = world_box(s.mesh_bounds[r.mesh], to_world);
        const float c[6] = {w.lo.x, w.lo.y, w.lo.z, w.hi.x, w.hi.y, w.hi.z};
        for (int k = 0; k < 6; ++k) {
            if (!(std::fabs(c[k]) <= kMaxCoordinate))
                throw Error("object_to_world: instance " + std::to_string(i) + " puts its mesh beyond +-kMaxCoordinate");
            boxes[6 * i + k] = c[k];
        }
    }
    const double host_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    s.built = false;
    s.top.build_boxes(host_view(boxes.data(), n, 6), s.top_options);
    s.tables.records = std::move(records);
    uint32_t top_depth = 0;
    s.top.backend().bottom_level(false, &top_depth);
    s.tables.depth_bound = std::max(s.tables.depth_bound, top_depth);
    s.tables.generation = ++s.generation_base;
    s.phases = {Phase{"instance boxes (host)", host_ms}};
    for (const Phase& p : s.top.last_phases()) s.phases.push_back(Phase{"top level: " + p.name, p.ms});
    s.built = true;
}

void InstanceAccel::check_meshes_unchanged(const char* what) {
    State& s = *state_;
    if (!s.built) throw Error(std::string("instances: ") + what + ": no instances (call build first)");
    for (size_t m = 0; m < s.meshes.size(); ++m) {
        Accel::Backend& b = const_cast<Accel*>(s.meshes[m])->backend();
        uint32_t depth = 0;
        const core::BottomLevel now = b.built() ? b.bottom_level(false, &depth) : core::BottomLevel{nullptr, nullptr};
        if (now.nodes != s.tables.meshes[m].nodes || now.tris != s.tables.meshes[m].tris || depth > s.tables.depth_bound ||
            b.num_triangles() != s.tables.triangle_counts[m])
            throw Error(std::string("instances: ") + what + ": meshes[" + std::to_string(m) +
                        "] was rebuilt since build() (call build again)");
    }
}

void InstanceAccel::closest_hit(const RayBatch& rays, const HitOutputs& out, const std::optional<MutableArrayView>& instance,
                                const QueryOptions& options) {
    State& s = *state_;
    check_meshes_unchanged("closest_hit");
    check_rays(rays, s.device);
    const uint64_t n = rays.origins.rows;
    check_hit_outputs(out, n, s.device);
    check_optional(instance, {"instance", kIndex, 1}, n, s.device);
    if (n == 0) return;
    if (options.brute_force) ensure_id_order_tables();
    s.top.backend().instance_closest_hit(s.tables, rays, out, instance, options);
}

void InstanceAccel::closest_point(const ArrayView& points, const PointOutputs& out, const std::optional<MutableArrayView>& instance,
                                  const PointQueryOptions& options) {
    State& s = *state_;
    check_meshes_unchanged("closest_point");
    if (options.sign != DistanceSign::none || out.inside)
        throw Error("instances: closest_point: signed distances through instances are not supported yet (sign must be none)");
    check_point_query(points, out, options, s.device);
    const uint64_t n = points.rows;
    check_optional(instance, {"instance", kIndex, 1}, n, s.device);
    if (n == 0) return;
    if (options.brute_force) ensure_id_order_tables();
    s.top.backend().instance_closest_point(s.tables, points, out, instance, options);
}

void InstanceAccel::any_hit(const RayBatch& rays, const MutableArrayView& occluded, const QueryOptions& options) {
    State& s = *state_;
    check_meshes_unchanged("any_hit");
    check_rays(rays, s.device);
    const uint64_t n = rays.origins.rows;
    check_array(occluded, {"occluded", {ScalarType::uint8}, 1}, n, s.device);
    if (n == 0) return;
    if (options.brute_force) ensure_id_order_tables();
    s.top.backend().instance_any_hit(s.tables, rays, occluded, options);
}

void InstanceAccel::ensure_id_order_tables() {
    State& s = *state_;
    if (!s.tables.id_order.empty()) return;
    for (const Accel* a : s.meshes) {
        uint32_t depth = 0;
        s.tables.id_order.push_back(const_cast<Accel*>(a)->backend().bottom_level(true, &depth));
    }
    s.tables.generation = ++s.generation_base;
}

}  // namespace bvhforge
