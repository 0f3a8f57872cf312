// bvhforge::Accel: every argument checked here, once for both devices (shape, element type,
// alignment, memory), then handed to the device's backend.
#include "bvhforge/accel.h"

#include <cmath>
#include <string>

#include "accel/argument_checks.h"
#include "accel/backend.h"
#include "cpu/render_cpu.h"
#include "cpu/wide_cpu.h"
#include "bvhforge/error.h"
#include "cpu/simd8.h"
#include "core/collapse.h"
#include "core/split.h"
#include "core/treelet.h"
#include "accel/tree_report.h"

namespace bvhforge {
namespace {

using namespace argument_checks;


void check_build_options(const BuildOptions& o, const Device& device) {
    if (o.sah_bins < 2 || o.sah_bins > 64) throw Error("sah_bins must be 2..64, got " + std::to_string(o.sah_bins));
    if (o.max_leaf_size < 1 || o.max_leaf_size > 64) {
        throw Error("max_leaf_size must be 1..64, got " + std::to_string(o.max_leaf_size));
    }
    core::check_treelet_rounds(o.treelet_rounds);
    core::check_split_budget(o.split_budget);
    if (o.layout == TraceLayout::wide8 && largest_leaf_bound(o) > kWide8MaxLeaf) {
        throw Error(wide8_leaf_message("max_leaf_size is " + std::to_string(o.max_leaf_size)));
    }
    if (o.layout == TraceLayout::simd8 && !device.is_cpu()) {
        throw Error("the simd8 layout is the CPU's (SIMD traversal); a CUDA device traces bvh2 or wide8");
    }
    if (o.layout == TraceLayout::simd8 && !simd8_supported()) {
        throw Error("the simd8 layout needs a build of bvhforge with Google Highway (libhwy-dev); this one traces bvh2");
    }
    if (o.hploc_kernel != HplocKernel::standard && (o.builder != Builder::hploc || device.is_cpu())) {
        throw Error(std::string("hploc_kernel ") + hploc_kernel_name(o.hploc_kernel) +
                    " is a GPU H-PLOC kernel variant (builder hploc on a CUDA device)");
    }
}

}  // namespace

Accel::Accel(const Device& device) : device_(device) {
    backend_ = device.is_cpu() ? detail::make_cpu_backend() : detail::make_cuda_backend(device);
    if (device.is_cuda()) backend_->set_stream(device.stream);
}

Accel::~Accel() = default;
Accel::Accel(Accel&&) noexcept = default;
Accel& Accel::operator=(Accel&&) noexcept = default;

const Device& Accel::device() const { return device_; }

void Accel::set_stream(void* cuda_stream) {
    device_.stream = cuda_stream;
    backend_->set_stream(cuda_stream);
}

void* Accel::stream() const { return backend_->stream(); }

GeometryView geometry_view(const Mesh& mesh) {
    GeometryView g;
    g.vertices = field_view(&mesh.vertices.data()->x, mesh.vertices.size(), 3, sizeof(Vec3));
    g.indices = field_view(&mesh.triangles.data()->v0, mesh.triangles.size(), 3, sizeof(TriangleIndices));
    return g;
}

RayBatch ray_batch(std::span<const Ray> rays, MemoryKind memory, int device_id) {
    RayBatch b;
    const Ray* r = rays.data();
    b.origins = field_view(&r->origin.x, rays.size(), 3, sizeof(Ray), memory, device_id);
    b.directions = field_view(&r->dir.x, rays.size(), 3, sizeof(Ray), memory, device_id);
    b.tmin = field_view(&r->tmin, rays.size(), 1, sizeof(Ray), memory, device_id);
    b.tmax = field_view(&r->tmax, rays.size(), 1, sizeof(Ray), memory, device_id);
    return b;
}

HitOutputs hit_outputs(std::span<Hit> hits, MemoryKind memory, int device_id) {
    HitOutputs o;
    Hit* h = hits.data();
    o.t = field_view(&h->t, hits.size(), 1, sizeof(Hit), memory, device_id);
    o.u = field_view(&h->u, hits.size(), 1, sizeof(Hit), memory, device_id);
    o.v = field_view(&h->v, hits.size(), 1, sizeof(Hit), memory, device_id);
    o.prim = field_view(&h->prim, hits.size(), 1, sizeof(Hit), memory, device_id);
    return o;
}

void Accel::build(const GeometryView& geometry, const BuildOptions& options) {
    check_build_options(options, device_);
    const uint64_t v = geometry.vertices.rows;
    check_array(geometry.vertices, {"vertices", kReal, 3}, ~0ull, device_);
    if (v > 0xFFFFFFFFull) throw Error("vertices: " + std::to_string(v) + " rows exceed 2^32 - 1");
    uint64_t triangles = 0;
    if (geometry.indices) {
        check_array(*geometry.indices, {"indices", kIndex, 3}, ~0ull, device_);
        triangles = geometry.indices->rows;
    } else {
        if (v % 3 != 0) throw Error("vertices: a triangle soup (no indices) needs 3 rows per triangle, got " + std::to_string(v));
        triangles = v / 3;
    }
    if (triangles == 0) throw Error(std::string(geometry.indices ? "indices" : "vertices") + ": no triangles");
    if (triangles > kMaxTriangles) {
        throw Error(std::to_string(triangles) + " triangles exceed the limit of " + std::to_string(kMaxTriangles));
    }
    backend_->set_geometry(geometry);
    backend_->build(options);
}

void Accel::build(const Mesh& mesh, const BuildOptions& options) {
    if (mesh.triangles.empty()) throw Error((mesh.name.empty() ? std::string("mesh") : mesh.name) + ": the mesh has no triangles");
    try {
        build(geometry_view(mesh), options);
    } catch (const OutOfMemory&) {
        throw;
    } catch (const Error& e) {
        if (mesh.name.empty()) throw;
        throw Error(mesh.name + ": " + e.what());
    }
}

void Accel::build_boxes(const ArrayView& boxes, const BuildOptions& options) {
    check_build_options(options, device_);
    check_array(boxes, {"boxes", kReal, 6}, ~0ull, device_);
    if (boxes.rows == 0) throw Error("boxes: no boxes");
    if (boxes.rows > kMaxTriangles) {
        throw Error("boxes: " + std::to_string(boxes.rows) + " boxes exceed the limit of " + std::to_string(kMaxTriangles));
    }
    backend_->set_boxes(boxes);
    backend_->build(options);
}

void Accel::rebuild(const BuildOptions& options) {
    check_build_options(options, device_);
    if (backend_->num_triangles() == 0) throw Error("rebuild: no geometry (call build first)");
    backend_->build(options);
}

void Accel::rebuild() { rebuild(backend_->options()); }

void Accel::rebuild(const ArrayView& vertices) { rebuild(vertices, backend_->options()); }

void Accel::rebuild(const ArrayView& vertices, const BuildOptions& options) {
    check_build_options(options, device_);
    if (backend_->num_triangles() == 0) throw Error("rebuild: no geometry (call build first)");
    check_array(vertices, {"vertices", kReal, 3}, backend_->num_vertices(), device_);
    backend_->set_vertices(vertices);
    backend_->build(options);
}

RefitReport Accel::refit(const ArrayView& vertices, const RefitOptions& options) {
    if (!backend_->built()) throw Error("refit: no tree (call build first)");
    check_array(vertices, {"vertices", kReal, 3}, backend_->num_vertices(), device_);
    RefitReport report;
    backend_->set_vertices(vertices);
    backend_->refit();
    if (options.report_sah) {
        report.sah_cost = backend_->sah_cost();
        report.sah_cost_at_build = backend_->sah_cost_at_build();
    }
    return report;
}

void Accel::use_tree_of(const Accel& other) {
    if (!other.built()) throw Error("use_tree_of: the other Accel holds no tree");
    if (other.num_triangles() != num_triangles() || other.num_vertices() != num_vertices()) {
        throw Error("use_tree_of: the other Accel's geometry has " + std::to_string(other.num_triangles()) +
                    " triangles, this one's " + std::to_string(num_triangles()));
    }
    backend_->upload(other.backend_->download());
}

Accel Accel::to(const Device& device) const {
    Accel out(device);
    if (backend_->num_triangles() == 0) return out;
    out.backend_->set_mesh(backend_->download_geometry());
    out.backend_->trace_range_note = backend_->trace_range_note;  // checked geometry: its note comes along
    if (backend_->built()) out.backend_->upload(backend_->download());
    return out;
}

bool Accel::built() const { return backend_->built(); }
uint32_t Accel::num_triangles() const { return backend_->num_triangles(); }
uint32_t Accel::num_vertices() const { return backend_->num_vertices(); }
const BuildOptions& Accel::build_options() const { return backend_->options(); }

TraceLayout Accel::trace_layout() const { return backend_->traced_layout(); }
std::vector<Phase> Accel::last_phases() { return backend_->phases(); }

namespace {
void require_built(const Accel::Backend& b, const char* what) {
    if (!b.built()) throw Error(std::string(what) + ": no tree (call build first)");
}
/// A ray query needs the tree, or for brute force only the geometry, and coordinates its float32
/// tests can take (bvhforge::kMaxCoordinate): beyond them rays would miss silently.
void require_queryable(const Accel::Backend& b, const char* what, bool brute_force) {
    if (!brute_force) require_built(b, what);
    else if (b.num_triangles() == 0) throw Error(std::string(what) + ": no geometry (call build first)");
    if (!b.trace_range_note.empty()) throw Error(std::string(what) + ": " + b.trace_range_note);
}
/// Queries that count or list every triangle they meet would meet a split triangle once per
/// reference (BuildOptions::split_budget): they refuse such trees rather than answer twice.
void refuse_split_tree(const Accel::Backend& b, const char* what) {
    if (b.options().split_budget > 0) {
        throw Error(std::string(what) + ": this tree was built with triangle splitting (split_budget " +
                    std::to_string(b.options().split_budget) + "), which puts a triangle in several leaves; "
                    "rebuild with split_budget 0 for this query");
    }
}
}  // namespace

void Accel::closest_hit(const RayBatch& rays, const HitOutputs& out, const QueryOptions& options) {
    require_queryable(*backend_, "closest_hit", options.brute_force);
    check_rays(rays, device_);
    const uint64_t n = rays.origins.rows;
    check_hit_outputs(out, n, device_);
    if (n == 0) return;
    backend_->closest_hit(rays, out, options);
}

std::vector<Hit> Accel::closest_hit(std::span<const Ray> rays, const QueryOptions& options) {
    std::vector<Hit> hits(rays.size());
    closest_hit(ray_batch(rays), hit_outputs(hits), options);
    return hits;
}

void Accel::any_hit(const RayBatch& rays, const MutableArrayView& occluded, const QueryOptions& options,
                    const std::optional<ArrayView>& ignore) {
    require_queryable(*backend_, "any_hit", options.brute_force);
    check_rays(rays, device_);
    const uint64_t n = rays.origins.rows;
    check_array(occluded, {"occluded", {ScalarType::uint8}, 1}, n, device_);
    check_optional(ignore, {"ignore", kIndex, 1}, n, device_);
    if (n == 0) return;
    backend_->any_hit(rays, occluded, options, ignore);
}

uint64_t Accel::all_hits(const RayBatch& rays, const AllHitsOutputs& out, const QueryOptions& options) {
    require_queryable(*backend_, "all_hits", options.brute_force);
    if (!options.brute_force) refuse_split_tree(*backend_, "all_hits");
    check_rays(rays, device_);
    const uint64_t n = rays.origins.rows;
    check_array(out.count, {"count", kIndex, 1}, n, device_);
    if (out.t.has_value() != out.prim.has_value()) throw Error("all_hits: t and prim go together (both, or neither to count only)");
    if ((out.u || out.v) && !out.t) throw Error("all_hits: u and v need t and prim");
    const uint32_t keep = out.t ? out.t->cols : 0;
    if (out.t && (keep == 0 || keep > 4096)) throw Error("all_hits: t must have 1..4096 columns, got " + std::to_string(keep));
    check_optional(out.t, {"t", kReal, keep}, n, device_);
    check_optional(out.prim, {"prim", kIndex, keep}, n, device_);
    check_optional(out.u, {"u", kReal, keep}, n, device_);
    check_optional(out.v, {"v", kReal, keep}, n, device_);
    if (n == 0) return 0;
    return backend_->all_hits(rays, out, options);
}

std::vector<uint8_t> Accel::any_hit(std::span<const Ray> rays, const QueryOptions& options) {
    std::vector<uint8_t> occluded(rays.size());
    any_hit(ray_batch(rays), host_view(occluded.data(), occluded.size()), options);
    return occluded;
}

void Accel::closest_point(const ArrayView& points, const PointOutputs& out, const PointQueryOptions& options) {
    if (!options.brute_force) require_built(*backend_, "closest_point");
    else if (backend_->num_triangles() == 0) throw Error("closest_point: no geometry (call build first)");
    check_point_query(points, out, options, device_);
    const uint64_t n = points.rows;
    if (out.inside && options.sign == DistanceSign::none) {
        throw Error("closest_point: the inside output needs a sign (PointQueryOptions::sign = ray_parity or pseudo_normal)");
    }
    if (n == 0) return;
    backend_->closest_point(points, out, options);
}

std::vector<PointHit> Accel::closest_point(std::span<const Vec3> points, const PointQueryOptions& options) {
    std::vector<PointHit> hits(points.size());
    if (points.empty()) return hits;
    PointHit* h = hits.data();
    const uint64_t n = hits.size();
    PointOutputs out;
    out.point = field_view(&h->point.x, n, 3, sizeof(PointHit), MemoryKind::host, 0);
    out.distance = field_view(&h->distance, n, 1, sizeof(PointHit), MemoryKind::host, 0);
    out.u = field_view(&h->u, n, 1, sizeof(PointHit), MemoryKind::host, 0);
    out.v = field_view(&h->v, n, 1, sizeof(PointHit), MemoryKind::host, 0);
    out.prim = field_view(&h->prim, n, 1, sizeof(PointHit), MemoryKind::host, 0);
    if (options.sign != DistanceSign::none) out.inside = field_view(&h->inside, n, 1, sizeof(PointHit), MemoryKind::host, 0);
    closest_point(ArrayView(host_view(&points[0].x, n, 3)), out, options);
    return hits;
}

void Accel::render(const Camera& camera, const RenderOptions& options, const FrameOutputs& out) {
    require_queryable(*backend_, "render", options.brute_force);
    check_camera(camera);
    if (options.ao_samples > kMaxAoSamples) {
        throw Error("render: ao_samples must be at most " + std::to_string(kMaxAoSamples) + ", got " +
                    std::to_string(options.ao_samples));
    }
    if (uint64_t(options.ao_first_sample) + options.ao_samples > 0xFFFFFFFFull) {
        throw Error("render: ao_first_sample + ao_samples must stay below 2^32");
    }
    if (!(options.ao_radius > 0.0f)) throw Error("render: ao_radius must be positive (infinity: unbounded AO rays)");
    if (options.denoise.enabled) {
        check_denoise_options(options.denoise);
        if (options.ao_samples == 0) throw Error("render: denoise needs AO samples (ao_samples > 0)");
    } else if (out.ao_noisy) {
        throw Error("render: the ao_noisy output is the AO before the denoiser; it needs denoise on");
    }
    if (options.tile_width == 0 || options.tile_height == 0 || options.tile_width * options.tile_height > 1024) {
        throw Error("render: the tile must have 1..1024 pixels");
    }
    const uint64_t pixels = uint64_t(camera.width) * camera.height;
    const auto check_frame = [&](const std::optional<MutableArrayView>& v, const char* name, ScalarType type,
                                 uint32_t components) {
        if (!v) return;
        if (v->type != type) throw Error(std::string(name) + ": elements of " + scalar_name(v->type) + ", expected " + scalar_name(type));
        if (v->rows * v->cols != pixels * components || !v->dense()) {
            throw Error(std::string(name) + ": needs a dense array of " + std::to_string(camera.height) + " x " +
                        std::to_string(camera.width) + " pixels" + (components > 1 ? " x " + std::to_string(components) : ""));
        }
        MutableArrayView flat = *v;
        flat.rows = pixels;
        flat.cols = components;
        flat.col_stride = int64_t(scalar_size(type));
        flat.row_stride = int64_t(scalar_size(type)) * components;
        check_array(flat, {name, {type}, components}, pixels, device_);
    };
    check_frame(out.face_ids, "face_ids", ScalarType::int32, 1);
    check_frame(out.t, "t", ScalarType::float32, 1);
    check_frame(out.ao, "ao", ScalarType::float32, 1);
    check_frame(out.normals, "normals", ScalarType::float32, 3);
    check_frame(out.ao_noisy, "ao_noisy", ScalarType::float32, 1);
    backend_->render(camera, options, out);
}

Frame Accel::render(const Camera& camera, const RenderOptions& options) {
    Frame f = make_frame(camera, options.ao_samples > 0);
    const size_t pixels = f.face_ids.size();
    FrameOutputs out;
    out.face_ids = host_view(f.face_ids.data(), pixels);
    out.t = host_view(f.t.data(), pixels);
    if (!f.ao.empty()) out.ao = host_view(f.ao.data(), pixels);
    if (options.denoise.enabled && !f.ao.empty()) {
        f.ao_noisy.resize(pixels);
        out.ao_noisy = host_view(f.ao_noisy.data(), pixels);
    }
    render(camera, options, out);
    return f;
}

OverlapResult Accel::self_overlaps(const OverlapOptions& options) {
    require_built(*backend_, "self_overlaps");
    refuse_split_tree(*backend_, "self_overlaps");
    check_overlap_options(options);
    return backend_->self_overlaps(options);
}

OverlapResult Accel::query_overlaps(const ArrayView& boxes, const OverlapOptions& options) {
    require_built(*backend_, "query_overlaps");
    refuse_split_tree(*backend_, "query_overlaps");
    check_overlap_options(options);
    check_array(boxes, {"boxes", kReal, 6}, ~0ull, device_);
    if (boxes.rows > 0xFFFFFFFFull) throw Error("query_overlaps: more than 2^32 - 1 queries");
    // The boxes are read through the host (the result comes back to it anyway).
    ArrayView host = boxes;
    std::vector<unsigned char> bytes;
    if (boxes.memory == MemoryKind::cuda) {
        bytes = backend_->copy_to_host(boxes);
        const int64_t e = int64_t(scalar_size(boxes.type));
        host = ArrayView(bytes.data(), boxes.type, boxes.rows, 6, 6 * e, e);
    }
    const core::Strided s = detail::strided(host);
    std::vector<Aabb> queries(boxes.rows);
    for (uint64_t i = 0; i < boxes.rows; ++i) {
        queries[i] = Aabb{{core::load_real(s, i, 0), core::load_real(s, i, 1), core::load_real(s, i, 2)},
                          {core::load_real(s, i, 3), core::load_real(s, i, 4), core::load_real(s, i, 5)}};
    }
    check_boxes(queries, "query_overlaps");
    return backend_->query_overlaps(queries, options);
}

double Accel::sah_cost() {
    require_built(*backend_, "sah_cost");
    return backend_->sah_cost();
}

BvhStats Accel::stats() {
    require_built(*backend_, "stats");
    return backend_->stats();
}

void Accel::validate() {
    require_built(*backend_, "validate");
    const Bvh tree = backend_->download();
    const Mesh geometry = backend_->download_geometry();
    validate_bvh(tree, geometry);
    if (!tree.wide8.empty()) validate_cwbvh(tree.wide8, geometry, largest_leaf(tree));
    if (!tree.simd8.empty()) cpu::validate_simd8(tree.simd8, tree);
}

TraversalStats Accel::traversal_stats(const Camera& camera, const RenderOptions& options, uint32_t stride) {
    require_built(*backend_, "traversal_stats");
    return traversal_stats_cpu(backend_->download(), camera, options, stride);
}

BvhTree Accel::download_tree() {
    require_built(*backend_, "download_tree");
    return static_cast<BvhTree>(backend_->download());
}

CourseBvh Accel::course_layout() {
    require_built(*backend_, "course_layout");
    return export_course_layout(backend_->download());
}

std::vector<Phase> Accel::collapse_leaves(uint32_t max_leaf_size) {
    require_built(*backend_, "collapse_leaves");
    core::check_collapse_leaf_size(max_leaf_size);
    if (backend_->options().layout == TraceLayout::wide8 && max_leaf_size > kWide8MaxLeaf) {
        throw Error("collapse_leaves: " + wide8_leaf_message("asked for " + std::to_string(max_leaf_size)));
    }
    return backend_->collapse_leaves(max_leaf_size);
}

WideReport Accel::convert_to_wide(uint32_t width) {
    require_built(*backend_, "convert_to_wide");
    if (width != 4 && width != 8) throw Error("convert_to_wide: width must be 4 or 8, got " + std::to_string(width));
    return backend_->convert_to_wide(width);
}

void Accel::synchronize() { backend_->synchronize(); }
double Accel::time_ms(const std::function<void()>& work) { return backend_->time_ms(work); }
size_t Accel::memory_bytes() const { return backend_->memory_bytes(); }
size_t Accel::trace_bytes() const { return backend_->trace_bytes(); }

const char* triangle_test_name(TriangleTest test) {
    return test == TriangleTest::watertight ? "watertight" : "moller-trumbore";
}

const char* frame_schedule_name(FrameSchedule schedule) {
    switch (schedule) {
        case FrameSchedule::fused: return "fused";
        case FrameSchedule::persistent: return "persistent";
        case FrameSchedule::separate_ao: return "separate-ao";
        case FrameSchedule::sorted_ao: return "sorted-ao";
    }
    return "?";
}

FrameSchedule parse_frame_schedule(const std::string& name) {
    for (FrameSchedule s : {FrameSchedule::fused, FrameSchedule::persistent, FrameSchedule::separate_ao, FrameSchedule::sorted_ao}) {
        if (name == frame_schedule_name(s)) return s;
    }
    throw Error("unknown frame schedule '" + name + "' (expected fused, persistent, separate-ao or sorted-ao)");
}

TriangleTest parse_triangle_test(const std::string& name) {
    if (name == "watertight") return TriangleTest::watertight;
    if (name == "moller-trumbore" || name == "mt") return TriangleTest::moller_trumbore;
    throw Error("unknown triangle test '" + name + "' (expected watertight or moller-trumbore)");
}

}  // namespace bvhforge
