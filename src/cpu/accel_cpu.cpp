// The CPU backend of bvhforge::Accel: the geometry as owned host arrays, the OpenMP builders,
// refit and queries of src/cpu/ over it.
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <new>

#include "accel/backend.h"
#include "bvhforge/error.h"
#include "core/ingest.h"
#include "core/refit.h"
#include "cpu/builders_cpu.h"
#include "accel/pseudo_normals.h"
#include "cpu/id_order.h"
#include "cpu/overlap_cpu.h"
#include "cpu/parallel.h"
#include "cpu/query_cpu.h"
#include "cpu/render_cpu.h"
#include "cpu/simd8.h"
#include "accel/tree_report.h"
#include "cpu/wide_cpu.h"
#include "util/timer.h"

namespace bvhforge {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// The smallest fault key of fn(i) over [0, n) (core/ingest.h), on all threads.
template <class Fn>
uint64_t first_fault(int64_t n, Fn&& fn) {
    uint64_t key = core::kNoFault;
#pragma omp parallel for schedule(static) reduction(min : key) if (n > cpu::kMinParallelWork)
    for (int64_t i = 0; i < n; ++i) key = std::min(key, fn(static_cast<uint64_t>(i)));
    return key;
}

/// Host memory model for the refit climb: the acq_rel counter orders the plain box accesses.
struct HostRefitSync {
    uint32_t arrive(uint32_t* counter) { return std::atomic_ref<uint32_t>(*counter).fetch_add(1, std::memory_order_acq_rel); }
    BvhNode load(const BvhNode& n) { return n; }
    void store(BvhNode& n, Aabb box) { n.bounds = box; }
    void store_trace(TraceNode& t, const TraceNode& v) { t = v; }
};

class CpuBackend final : public Accel::Backend {
public:
    void set_stream(void*) override {}
    void* stream() const override { return nullptr; }

    void set_geometry(const GeometryView& g) override {
        Mesh staged;
        const uint64_t v = g.vertices.rows;
        const uint64_t t = g.indices ? g.indices->rows : v / 3;
        allocate(staged, v, t);
        const core::Strided vs = detail::strided(g.vertices), is = detail::strided(g.indices);
        const uint64_t key = std::min(first_fault(int64_t(v), [&](uint64_t j) { return core::ingest_vertex(vs, j, staged.vertices.data()); }),
                                      first_fault(int64_t(t), [&](uint64_t i) {
                                          return core::ingest_triangle(is, i, v, staged.triangles.data());
                                      }));
        std::string note = detail::geometry_note(key, g, v, detail::row_as_doubles);
        commit(std::move(staged));
        trace_range_note = std::move(note);
    }

    void set_boxes(const ArrayView& boxes) override {
        Mesh staged;
        allocate(staged, 3 * boxes.rows, boxes.rows);
        const core::Strided bs = detail::strided(boxes);
        const uint64_t key = first_fault(int64_t(boxes.rows), [&](uint64_t i) {
            return core::ingest_box(bs, i, staged.vertices.data(), staged.triangles.data());
        });
        std::string note = detail::box_note(key, boxes, detail::row_as_doubles);
        commit(std::move(staged));
        trace_range_note = std::move(note);
    }

    void set_vertices(const ArrayView& vertices) override {
        std::vector<Vec3> staged(vertices.rows);
        const core::Strided vs = detail::strided(vertices);
        const uint64_t key = first_fault(int64_t(vertices.rows), [&](uint64_t j) { return core::ingest_vertex(vs, j, staged.data()); });
        std::string note = detail::geometry_note(key, GeometryView{vertices, std::nullopt}, vertices.rows, detail::row_as_doubles);
        mesh_.vertices.swap(staged);
        trace_range_note = std::move(note);
        id_order_.clear();
        pseudo_normals_.clear();
    }

    void set_mesh(const Mesh& mesh) override { commit(Mesh(mesh)); }
    Mesh download_geometry() override { return mesh_; }
    uint32_t num_triangles() const override { return static_cast<uint32_t>(mesh_.triangles.size()); }
    uint32_t num_vertices() const override { return static_cast<uint32_t>(mesh_.vertices.size()); }

    void build(const BuildOptions& options) override {
        built_ = false;
        bvh_ = Bvh{};  // its memory goes before the new tree's comes
        tree_changed();
        bvh_ = cpu::build_tree(mesh_, options);
        options_ = options;
        make_trace_layout();
        built_ = true;
    }

    void refit() override {
        if (std::isnan(sah_at_build_)) sah_at_build_ = sah_cost();  // before the boxes change
        const uint32_t count = static_cast<uint32_t>(bvh_.nodes.size());
        std::vector<Phase> phases;
        PhaseTimer timer(phases);
        if (parents_.size() != count) parents_ = cpu::parent_links(bvh_.nodes);
        std::vector<uint32_t> visits(count, 0);
        cpu::parallel_for(count, [&](int64_t k) {
            HostRefitSync sync;
            core::refit_from_node(uint32_t(k), count, bvh_.nodes.data(), bvh_.trace.data(), bvh_.triangles.data(),
                                  mesh_.vertices.data(), mesh_.triangles.data(), parents_.data(), visits.data(), sync);
        });
        timer.end("refit");
        bvh_.phases = phases;
        wide_ = WideBvh{};
        make_trace_layout();
    }

    bool built() const override { return built_; }
    const BuildOptions& options() const override { return options_; }
    TraceLayout traced_layout() const override {
        if (!bvh_.simd8.empty()) return TraceLayout::simd8;
        return bvh_.wide8.empty() ? TraceLayout::bvh2 : TraceLayout::wide8;
    }
    std::vector<Phase> phases() override { return bvh_.phases; }

    void upload(const Bvh& tree) override {
        if (tree.options.layout == TraceLayout::wide8) check_wide8_leaves(tree);
        bvh_ = tree;
        options_ = tree.options;
        tree_changed();
        make_trace_layout();
        built_ = true;
    }
    Bvh download() override { return bvh_; }
    BvhStats stats() override { return bvh_stats(bvh_); }

    double sah_cost() override { return built_ ? bvh_stats(static_cast<const BvhTree&>(bvh_)).sah_cost : kNaN; }
    double sah_cost_at_build() override { return std::isnan(sah_at_build_) ? sah_cost() : sah_at_build_; }

    std::vector<Phase> collapse_leaves(uint32_t max_leaf_size) override {
        bvh_ = bvhforge::collapse_leaves(bvh_, max_leaf_size);
        tree_changed();
        make_trace_layout();
        return bvh_.phases;
    }

    WideReport convert_to_wide(uint32_t width) override {
        wide_ = bvhforge::convert_to_wide(bvh_, width);
        return wide_report(wide_, wide_.phases);
    }

    WideBvh download_wide() override {
        if (wide_.nodes.empty()) throw Error("download_wide: no wide BVH has been converted yet (call convert_to_wide)");
        return wide_;
    }

    void closest_hit(const RayBatch& rays, const HitOutputs& out, const QueryOptions& o) override {
        if (o.brute_force) closest_hit_brute_force_cpu(id_order(), rays, out, o.test);
        else closest_hit_cpu(bvh_, rays, out, o.test);
    }

    uint64_t all_hits(const RayBatch& rays, const AllHitsOutputs& out, const QueryOptions& o) override {
        return all_hits_cpu(bvh_, o.brute_force ? &id_order() : nullptr, rays, out, o.test);
    }

    void closest_point(const ArrayView& points, const PointOutputs& out, const PointQueryOptions& o) override {
        if (o.sign == DistanceSign::pseudo_normal && pseudo_normals_.size() != mesh_.triangles.size())
            pseudo_normals_ = angle_weighted_pseudo_normals(mesh_);
        closest_point_cpu(bvh_, o.brute_force ? &id_order() : nullptr, &pseudo_normals_, points, out, o);
    }

    void any_hit(const RayBatch& rays, const MutableArrayView& occluded, const QueryOptions& o,
                 const std::optional<ArrayView>& ignore) override {
        if (o.brute_force) any_hit_brute_force_cpu(id_order(), rays, occluded, o.test, ignore);
        else any_hit_cpu(bvh_, rays, occluded, o.test, ignore);
    }

    core::BottomLevel bottom_level(bool id_order_wanted, uint32_t* depth_bound) override {
        *depth_bound = bvh_.depth_bound;
        if (id_order_wanted) return core::BottomLevel{nullptr, id_order().data()};
        return core::BottomLevel{bvh_.trace.data(), bvh_.triangles.data()};
    }

    Aabb root_bounds() override { return bvh_.nodes.at(0).bounds; }

    core::InstanceView instance_view(const InstanceTables& t) const {
        return core::InstanceView{bvh_.trace.data(), bvh_.triangles.data(), t.records.data(),
                                  static_cast<uint32_t>(t.records.size()), t.meshes.data(), t.id_order.data(),
                                  t.triangle_counts.data(), t.depth_bound};
    }

    void instance_closest_hit(const InstanceTables& t, const RayBatch& rays, const HitOutputs& out,
                              const std::optional<MutableArrayView>& instance, const QueryOptions& o) override {
        instance_closest_hit_cpu(instance_view(t), rays, out, instance, o);
    }

    void instance_any_hit(const InstanceTables& t, const RayBatch& rays, const MutableArrayView& occluded,
                          const QueryOptions& o) override {
        instance_any_hit_cpu(instance_view(t), rays, occluded, o);
    }

    void instance_closest_point(const InstanceTables& t, const ArrayView& points, const PointOutputs& out,
                                const std::optional<MutableArrayView>& instance, const PointQueryOptions& o) override {
        instance_closest_point_cpu(instance_view(t), points, out, instance, o);
    }

    void render(const Camera& camera, const RenderOptions& o, const FrameOutputs& out) override {
        const auto ptr = [](const std::optional<MutableArrayView>& v) { return v ? v->data : nullptr; };
        const FramePointers p{static_cast<int32_t*>(ptr(out.face_ids)), static_cast<float*>(ptr(out.t)),
                              static_cast<float*>(ptr(out.ao)), static_cast<Vec3*>(ptr(out.normals)),
                              static_cast<float*>(ptr(out.ao_noisy))};
        if (o.brute_force) render_brute_force_cpu(id_order(), camera, o, p);
        else render_cpu(bvh_, camera, o, p);
    }

    OverlapResult self_overlaps(const OverlapOptions& o) override { return self_overlaps_cpu(bvh_, o); }
    OverlapResult query_overlaps(const std::vector<Aabb>& boxes, const OverlapOptions& o) override {
        return query_overlaps_cpu(bvh_, boxes, o);
    }

    void synchronize() override {}
    double time_ms(const std::function<void()>& work) override {
        Stopwatch watch;
        work();
        return watch.elapsed_ms();
    }
    size_t memory_bytes() const override {
        return mesh_.vertices.capacity() * sizeof(Vec3) + mesh_.triangles.capacity() * sizeof(TriangleIndices) +
               bvh_.nodes.capacity() * sizeof(BvhNode) + bvh_.prim_ids.capacity() * sizeof(uint32_t) +
               bvh_.triangles.capacity() * sizeof(PackedTriangle) + bvh_.trace.capacity() * sizeof(TraceNode) +
               id_order_.capacity() * sizeof(PackedTriangle) + parents_.capacity() * sizeof(uint32_t) +
               bvh_.wide8.nodes.capacity() * sizeof(CompressedWideNode) +
               bvh_.wide8.triangles.capacity() * sizeof(PackedTriangle) + simd8_bytes();
    }

    size_t trace_bytes() const override {
        if (!bvh_.simd8.empty()) return simd8_bytes() + bvh_.triangles.capacity() * sizeof(PackedTriangle);
        if (!bvh_.wide8.empty()) {
            return bvh_.wide8.nodes.capacity() * sizeof(CompressedWideNode) + bvh_.wide8.triangles.capacity() * sizeof(PackedTriangle);
        }
        return bvh_.trace.capacity() * sizeof(TraceNode) + bvh_.triangles.capacity() * sizeof(PackedTriangle);
    }

    std::vector<unsigned char> copy_to_host(const ArrayView& view) override { return detail::gather_dense(view); }

private:
    static void allocate(Mesh& m, uint64_t vertices, uint64_t triangles) {
        try {
            m.vertices.resize(vertices);
            m.triangles.resize(triangles);
        } catch (const std::bad_alloc&) {
            throw OutOfMemory("out of host memory for " + std::to_string(vertices) + " vertices and " +
                              std::to_string(triangles) + " triangles");
        }
    }

    void commit(Mesh&& staged) {
        mesh_ = std::move(staged);
        mesh_.name = "geometry";
        built_ = false;
        bvh_ = Bvh{};
        tree_changed();
        id_order_.clear();
        pseudo_normals_.clear();
    }

    /// The wide8 or simd8 tree of the current BVH2 when the options ask for that layout, timed as
    /// a phase. An automatic simd8 that the tree cannot take (deeper than its stack) stays bvh2.
    void make_trace_layout() {
        bvh_.wide8 = CwBvh{};
        bvh_.simd8 = Simd8Bvh{};
        const TraceLayout layout = resolved_trace_layout(options_, false, largest_leaf(bvh_));
        PhaseTimer timer(bvh_.phases);
        if (layout == TraceLayout::wide8) {
            bvh_.wide8 = build_cwbvh(bvh_);
            timer.end("wide8");
        } else if (layout == TraceLayout::simd8) {
            try {
                bvh_.simd8 = cpu::build_simd8(bvh_);
            } catch (const Error&) {
                if (options_.layout == TraceLayout::simd8) throw;
            }
            timer.end("simd8");
        }
    }
    size_t simd8_bytes() const {
        return bvh_.simd8.nodes.capacity() * sizeof(Simd8Node) + bvh_.simd8.blocks.capacity() * sizeof(TriangleBlock);
    }

    /// The tree was replaced (built, uploaded, collapsed): what was derived from the old one goes,
    /// as in the CUDA backend's tree_changed().
    void tree_changed() {
        parents_.clear();
        wide_ = WideBvh{};
        sah_at_build_ = kNaN;
    }

    const std::vector<PackedTriangle>& id_order() {
        if (id_order_.size() != mesh_.triangles.size()) id_order_ = cpu::pack_in_id_order(mesh_);
        return id_order_;
    }

    Mesh mesh_;
    Bvh bvh_;
    WideBvh wide_;
    bool built_ = false;
    BuildOptions options_{};
    std::vector<uint32_t> parents_;  // the tree's parent links for refit, cleared when the topology changes
    std::vector<PackedTriangle> id_order_;  // for brute force, cleared when the vertices change
    std::vector<core::TrianglePseudoNormals> pseudo_normals_;  // DistanceSign::pseudo_normal, cleared with id_order_
    double sah_at_build_ = kNaN;  // the build's SAH cost, recorded by the first refit after it
};

}  // namespace

namespace detail {
std::unique_ptr<Accel::Backend> make_cpu_backend() { return std::make_unique<CpuBackend>(); }
}  // namespace detail

}  // namespace bvhforge
