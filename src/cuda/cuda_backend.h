// The CUDA backend of bvhforge::Accel: the geometry and tree resident on one GPU, the buffers its
// builds and queries reuse, and the stream everything is enqueued on. Each algorithm's kernels and
// driver live in their own file (build_gpu.cu: the build's phases and their order; lbvh_gpu.cu,
// hploc_gpu.cu: the two builders; refit_gpu.cu; trace.cu: frames and ray batches; overlap_gpu.cu;
// wide_gpu.cu; collapse_gpu.cu); this header holds the state they share.
#pragma once

#include <cuda_runtime.h>

#include <cstdint>
#include <limits>
#include <vector>

#include "accel/backend.h"
#include "core/denoise.h"
#include "core/tree.h"
#include "cuda/device_buffer.h"

namespace bvhforge::cuda {

/// CUDA events around the phases of one build, read once the stream is done.
class PhaseEvents {
public:
    PhaseEvents();
    ~PhaseEvents();
    void start(cudaStream_t stream);
    void mark(const char* name, cudaStream_t stream);
    std::vector<Phase> read();  // synchronises with the last event

private:
    std::vector<cudaEvent_t> events_;
    std::vector<const char*> names_;
    size_t used_ = 0;
};

/// Makes `device` current for the lifetime of the guard and restores the caller's afterwards.
class DeviceGuard {
public:
    explicit DeviceGuard(int device);
    ~DeviceGuard();
    DeviceGuard(const DeviceGuard&) = delete;
    DeviceGuard& operator=(const DeviceGuard&) = delete;

private:
    int previous_ = -1;
};

/// Small values the device hands back to the host, in pinned memory so the copies are asynchronous.
struct HostWords {
    unsigned long long fault;  // the first geometry fault (core/ingest.h)
    uint32_t root_height;      // H-PLOC's tree height, written by its kernel
    uint32_t flags;            // bit 0: a traversal overflowed its stack
    double sah[2];             // SAH reductions: the current tree, the tree as built
    unsigned long long pairs;  // overlap pair count
    uint32_t cw_nodes;         // nodes of the wide8 tree, written by its conversion
    unsigned long long more_hits;  // all_hits: rays with more hits than kept
};

class CudaBackend final : public Accel::Backend {
public:
    explicit CudaBackend(const Device& device);
    ~CudaBackend() override;

    // Accel::Backend (cuda_backend.cu unless named)
    void set_stream(void* stream) override;
    void* stream() const override { return stream_; }
    void set_geometry(const GeometryView& geometry) override;
    void set_boxes(const ArrayView& boxes) override;
    void set_vertices(const ArrayView& vertices) override;
    void set_mesh(const Mesh& mesh) override;
    Mesh download_geometry() override;
    uint32_t num_triangles() const override { return num_triangles_; }
    uint32_t num_vertices() const override { return num_vertices_; }
    void build(const BuildOptions& options) override;  // build_gpu.cu
    void refit() override;                             // refit_gpu.cu
    bool built() const override { return built_; }
    const BuildOptions& options() const override { return built_options; }
    TraceLayout traced_layout() const override { return cw_valid ? TraceLayout::wide8 : TraceLayout::bvh2; }
    std::vector<Phase> phases() override;
    void upload(const Bvh& tree) override;
    Bvh download() override;
    BvhStats stats() override;  // stats_gpu.cu
    double sah_cost() override;           // refit_gpu.cu
    double sah_cost_at_build() override;  // refit_gpu.cu
    std::vector<Phase> collapse_leaves(uint32_t max_leaf_size) override;  // collapse_gpu.cu
    WideReport convert_to_wide(uint32_t width) override;                  // wide_gpu.cu
    WideBvh download_wide() override;                                     // wide_gpu.cu
    /// The wide8 tree (empty when the layout is bvh2); synchronises.
    CwBvh download_wide8();                                               // cwbvh_gpu.cu
    void closest_hit(const RayBatch& rays, const HitOutputs& out, const QueryOptions& options) override;  // trace.cu
    void closest_point(const ArrayView& points, const PointOutputs& out, const PointQueryOptions& options) override;
    uint64_t all_hits(const RayBatch& rays, const AllHitsOutputs& out, const QueryOptions& options) override;
    void any_hit(const RayBatch& rays, const MutableArrayView& occluded, const QueryOptions& options,
                 const std::optional<ArrayView>& ignore) override;  // trace.cu
    void render(const Camera& camera, const RenderOptions& options, const FrameOutputs& out) override;  // trace.cu
    OverlapResult self_overlaps(const OverlapOptions& options) override;  // overlap_gpu.cu
    OverlapResult query_overlaps(const std::vector<Aabb>& boxes, const OverlapOptions& options) override;
    core::BottomLevel bottom_level(bool id_order_wanted, uint32_t* depth_bound) override;  // trace.cu
    Aabb root_bounds() override;                                                            // trace.cu
    void instance_closest_hit(const InstanceTables& tables, const RayBatch& rays, const HitOutputs& out,
                              const std::optional<MutableArrayView>& instance, const QueryOptions& options) override;
    void instance_any_hit(const InstanceTables& tables, const RayBatch& rays, const MutableArrayView& occluded,
                          const QueryOptions& options) override;
    void instance_closest_point(const InstanceTables& tables, const ArrayView& points, const PointOutputs& out,
                                const std::optional<MutableArrayView>& instance, const PointQueryOptions& options) override;
    /// The two-level tables on the device (uploaded when their generation changes), as a query reads them.
    core::InstanceView instance_view(const InstanceTables& tables);
    void synchronize() override;
    double time_ms(const std::function<void()>& work) override;
    size_t memory_bytes() const override;
    size_t trace_bytes() const override {
        return cw_valid ? cw_nodes.bytes() + cw_triangles.bytes() : trace.bytes() + triangles.bytes();
    }
    std::vector<unsigned char> copy_to_host(const ArrayView& view) override;

    // ---- shared by the backend's files -------------------------------------------------------

    void require_tree() const;
    /// The depth bound queries size their stack from; while an H-PLOC build's height is still on
    /// its way back, `wait` waits for it, else the bound of the deepest traversal variant is used
    /// (its overflow flag is checked by synchronize()).
    uint32_t traversal_depth_bound(bool wait);
    /// Throws Error (naming `what`) when a traversal since the last check overflowed; synchronises.
    void check_flags(const char* what);
    /// Triangles packed in id order for brute force (rebuilt after the vertices change).
    void ensure_id_order();
    /// The triangles' pseudo-normals (made on the host from the downloaded geometry), once per geometry.
    void ensure_pseudo_normals();
    /// The BVH2 trace nodes of the resident tree, made from its nodes where the build wrote none
    /// (wide8 trees: only overlaps, downloads and a BVH2 trace read them).
    void ensure_trace();
    /// `view` readable on this device: the caller's own array when it is in device memory, else a
    /// dense copy uploaded into `staging` (enqueued on the stream).
    ArrayView device_input(const ArrayView& view, DeviceBuffer<unsigned char>& staging);
    /// An output view on this device: the caller's own, or a dense staging buffer that
    /// finish_output() copies back into the host array (after a stream synchronisation).
    MutableArrayView device_output(const MutableArrayView& view, DeviceBuffer<unsigned char>& staging);
    void finish_output(const MutableArrayView& host, const MutableArrayView& device);
    /// Reads row r of a view in device or host memory as doubles (for messages).
    std::vector<double> read_row(const ArrayView& view, uint64_t r);
    /// The geometry ingest's fault word, reset (the ingest kernels lower it atomically), and the
    /// first fault key once they are done: finish_ingest waits for the check.
    unsigned long long* begin_ingest();
    uint64_t finish_ingest();

    // ---- state -------------------------------------------------------------------------------

    int device_id = 0;
    uint32_t sm_count = 1;  // the card's multiprocessors: the grids of the persistent kernels
    cudaStream_t stream_ = nullptr;     // where work is enqueued (the caller's or own_stream_)
    cudaStream_t own_stream_ = nullptr;
    HostWords* host = nullptr;          // pinned
    uint32_t num_vertices_ = 0, num_triangles_ = 0;
    /// Leaf slots of the resident tree: num_triangles_, or more after triangle splitting
    /// (BuildOptions::split_budget), where a triangle sits in several slots.
    uint32_t slot_count_ = 0;
    DeviceBuffer<Vec3> vertices{"vertices"};
    DeviceBuffer<TriangleIndices> indices{"triangle indices"};
    DeviceBuffer<Vec3> staged_vertices{"vertices (staged)"};
    DeviceBuffer<TriangleIndices> staged_indices{"triangle indices (staged)"};
    DeviceBuffer<unsigned char> input_staging{"input staging"};
    DeviceBuffer<unsigned char> index_staging{"index staging"};
    DeviceBuffer<unsigned long long> fault{"geometry fault word"};

    // The tree (layout of bvhforge::Bvh).
    DeviceBuffer<BvhNode> nodes{"BVH nodes"};
    DeviceBuffer<PackedTriangle> triangles{"packed triangles"};
    DeviceBuffer<uint32_t> prim_ids{"primitive ids"};
    DeviceBuffer<TraceNode> trace{"trace nodes"};
    size_t node_count = 0, trace_count = 0;
    bool trace_current = false;       // `trace` holds the resident tree's trace nodes
    BuildOptions built_options{};
    uint32_t depth_bound = 0;
    bool depth_pending = false;       // H-PLOC: the root height's copy to host->root_height not read yet
    cudaEvent_t depth_event = nullptr;
    bool built_ = false;

    // Build workspace, reused across builds.
    DeviceBuffer<Aabb> point_bounds{"Morton point bounds"};
    DeviceBuffer<uint32_t> codes32[2]{DeviceBuffer<uint32_t>{"Morton codes"}, DeviceBuffer<uint32_t>{"Morton codes"}};
    DeviceBuffer<uint64_t> codes64[2]{DeviceBuffer<uint64_t>{"Morton codes"}, DeviceBuffer<uint64_t>{"Morton codes"}};
    DeviceBuffer<uint32_t> ids_alt{"sort values"};
    DeviceBuffer<uint32_t> parents{"parent links"};
    DeviceBuffer<uint32_t> visits{"visit counters"};
    DeviceBuffer<unsigned char> hploc_clusters{"H-PLOC clusters"};  // 32 bytes per sorted position
    DeviceBuffer<uint32_t> hploc_state{"H-PLOC counter and root height"};
    DeviceBuffer<unsigned char> sort_temp{"radix sort workspace"};
    PhaseEvents events;
    std::vector<Phase> host_phases;  // a tree built on the CPU (the SAH reference): its host times

    /// The tree's parent links (kNoParent at the root), made once per topology (refit_gpu.cu).
    const uint32_t* parent_links();
    // Refit (refit_gpu.cu): the tree's parent links, valid until the topology changes.
    DeviceBuffer<uint32_t> refit_parents{"refit parent links"};
    DeviceBuffer<uint32_t> refit_visits{"refit visit counters"};
    bool refit_parents_valid = false;
    DeviceBuffer<double> sah_partials{"SAH partial sums"};
    DeviceBuffer<unsigned long long> stats_words{"tree statistics"};  // stats_gpu.cu: counters, histogram
    double sah_at_build = std::numeric_limits<double>::quiet_NaN();
    bool sah_at_build_pending = false;  // its reduction was enqueued into host->sah[1]
    cudaEvent_t sah_event = nullptr;

    // Query workspace.
    DeviceBuffer<int32_t> face_ids{"face-id framebuffer"};
    // The frame schedules' work (trace.cu): a tile counter or the pending AO pixels' count, the
    // pending pixels and their occluded-ray counts.
    DeviceBuffer<uint32_t> frame_work{"frame work counter"};
    DeviceBuffer<unsigned long long> hit_counter{"all-hits overflow counter"};
    DeviceBuffer<unsigned char> ao_pending{"pending AO pixels"};
    DeviceBuffer<uint32_t> ao_occluded{"occluded AO rays"};
    DeviceBuffer<uint32_t> ao_keys[2]{DeviceBuffer<uint32_t>{"AO sort keys"}, DeviceBuffer<uint32_t>{"AO sort keys"}};
    DeviceBuffer<uint32_t> ao_order[2]{DeviceBuffer<uint32_t>{"AO pixel order"}, DeviceBuffer<uint32_t>{"AO pixel order"}};
    DeviceBuffer<unsigned char> ao_sort_temp{"AO sort workspace"};
    DeviceBuffer<float> depth{"hit-distance framebuffer"};
    DeviceBuffer<float> ao{"AO framebuffer"};
    DeviceBuffer<Vec3> normals{"normal framebuffer"};
    DeviceBuffer<float> ao_noisy{"AO framebuffer before the denoiser"};
    // The denoiser's guides and its two AO-and-variance images (denoise_gpu.cu).
    DeviceBuffer<core::DenoiseGuide> denoise_guides{"denoiser guides"};
    DeviceBuffer<core::AoMoments> denoise_moments[2]{DeviceBuffer<core::AoMoments>{"denoiser AO and variance"},
                                                     DeviceBuffer<core::AoMoments>{"denoiser AO and variance"}};
    DeviceBuffer<uint32_t> flags{"status flags"};
    DeviceBuffer<PackedTriangle> id_order{"triangles in id order"};  // written by each build, read by brute force
    bool id_order_valid = false;
    DeviceBuffer<core::InstanceRecord> instance_records{"instance records"};  // InstanceAccel's top level
    DeviceBuffer<core::BottomLevel> instance_meshes{"instance bottom levels"};
    DeviceBuffer<core::BottomLevel> instance_id_order{"instance bottom levels in id order"};
    DeviceBuffer<uint32_t> instance_counts{"instance triangle counts"};
    uint64_t instance_generation = 0;  // of the tables uploaded (0: none)
    DeviceBuffer<core::TrianglePseudoNormals> pseudo_normals{"pseudo-normals"};  // DistanceSign::pseudo_normal
    bool pseudo_normals_valid = false;  // cleared with id_order_valid, when the geometry changes
    DeviceBuffer<unsigned char> ray_staging[5]{
        DeviceBuffer<unsigned char>{"ray staging"}, DeviceBuffer<unsigned char>{"ray staging"},
        DeviceBuffer<unsigned char>{"ray staging"}, DeviceBuffer<unsigned char>{"ray staging"},
        DeviceBuffer<unsigned char>{"ray staging"}};
    DeviceBuffer<unsigned char> result_staging[6]{
        DeviceBuffer<unsigned char>{"result staging"}, DeviceBuffer<unsigned char>{"result staging"},
        DeviceBuffer<unsigned char>{"result staging"}, DeviceBuffer<unsigned char>{"result staging"},
        DeviceBuffer<unsigned char>{"result staging"}, DeviceBuffer<unsigned char>{"result staging"}};
    cudaEvent_t time_start = nullptr, time_end = nullptr;

    // Overlap queries (src/cuda/overlap_gpu.cu): topology, pair keys and their sort.
    DeviceBuffer<uint32_t> overlap_parent{"overlap parent links"};
    DeviceBuffer<uint32_t> slot_leaf{"overlap slot leaves"};
    DeviceBuffer<Aabb> query_boxes{"overlap query boxes"};
    DeviceBuffer<unsigned long long> pair_keys[2]{DeviceBuffer<unsigned long long>{"overlap pairs"},
                                                 DeviceBuffer<unsigned long long>{"overlap pairs"}};
    DeviceBuffer<unsigned long long> pair_counter{"overlap pair counter"};
    DeviceBuffer<unsigned char> pair_sort_temp{"overlap sort workspace"};

    // Wide BVH (src/cuda/wide_gpu.cu).
    DeviceBuffer<WideNode> wide_nodes{"wide BVH nodes"};
    DeviceBuffer<uint32_t> wide_tasks{"wide conversion tasks"};
    DeviceBuffer<uint32_t> wide_counters{"wide conversion counters"};
    uint32_t wide_count = 0, wide_width = 0;

    // The wide8 layout (src/cuda/cwbvh_gpu.cu), traced instead of `trace` while cw_valid (which
    // then is released: ensure_trace makes it again where needed).
    DeviceBuffer<CompressedWideNode> cw_nodes{"wide8 nodes"};
    DeviceBuffer<PackedTriangle> cw_triangles{"wide8 triangles"};
    bool cw_valid = false;
    uint32_t largest_leaf = 1;       // a bound on the resident tree's leaf sizes
    uint32_t cw_blocks_per_sm = 4;   // the conversion kernel's resident blocks (benchmarks vary it)

    // Leaf collapsing (src/cuda/collapse_gpu.cu): per-node work arrays and the new tree.
    struct CollapseWork {
        DeviceBuffer<uint32_t> parents{"collapse parents"}, visits{"collapse visits"}, tri_count{"collapse counts"};
        DeviceBuffer<double> cost{"collapse costs"};
        DeviceBuffer<uint8_t> collapse{"collapse choices"};
        DeviceBuffer<uint32_t> kept{"collapse kept"}, leaf_tris{"collapse leaf triangles"}, new_id{"collapse ids"},
            first_slot{"collapse slots"};
        DeviceBuffer<unsigned char> scan_temp{"collapse scan workspace"};
        DeviceBuffer<BvhNode> nodes{"BVH nodes"};
        DeviceBuffer<PackedTriangle> triangles{"packed triangles"};
        DeviceBuffer<uint32_t> prim_ids{"primitive ids"};
        DeviceBuffer<TraceNode> trace{"trace nodes"};
        size_t bytes() const {
            return parents.bytes() + visits.bytes() + tri_count.bytes() + cost.bytes() + collapse.bytes() + kept.bytes() +
                   leaf_tris.bytes() + new_id.bytes() + first_slot.bytes() + scan_temp.bytes() + nodes.bytes() +
                   triangles.bytes() + prim_ids.bytes() + trace.bytes();
        }
    } collapse;

    // Triangle splitting (src/cuda/split_gpu.cu): per-triangle work, then the references.
    struct SplitWork {
        DeviceBuffer<Aabb> bounds{"split scene bounds"};  // six ordered words (bounds_words.cuh)
        DeviceBuffer<unsigned long long> words{"split largest priority and weight sum"};
        DeviceBuffer<double> priority{"split priorities"};
        DeviceBuffer<uint32_t> splits{"splits per triangle"};
        DeviceBuffer<unsigned long long> counts{"references per triangle"}, offsets{"reference offsets"};
        DeviceBuffer<unsigned char> scan_temp{"split scan workspace"};
        DeviceBuffer<Aabb> boxes{"reference boxes"};
        DeviceBuffer<uint32_t> triangles{"reference triangles"};
        size_t bytes() const {
            return bounds.bytes() + words.bytes() + priority.bytes() + splits.bytes() + counts.bytes() + offsets.bytes() +
                   scan_temp.bytes() + boxes.bytes() + triangles.bytes();
        }
    } split;
    /// The references of the geometry's triangles with `budget` (core/split.h) in split.boxes and
    /// split.triangles, in triangle order as the CPU's split_triangles gives them; returns their
    /// count (it waits for it). Throws Error past the tree's slot limit.
    uint32_t split_triangles(float budget);

    // Treelet restructuring (src/cuda/treelet_gpu.cu): per-node work arrays.
    struct TreeletWork {
        DeviceBuffer<uint32_t> visits{"treelet visits"}, heights{"treelet heights"}, counts{"treelet counts"};
        DeviceBuffer<float> costs{"treelet costs"};
        size_t bytes() const { return visits.bytes() + heights.bytes() + counts.bytes() + costs.bytes(); }
    } treelet;
    /// `rounds` rounds over the resident BVH2 (BuildOptions::treelet_rounds); the depth bound and
    /// the trace nodes follow (depth_pending, trace_current).
    void optimise_treelets(uint32_t rounds);

    /// Starts the phase events of a build, refit, collapse or query on the stream.
    void start_events() {
        host_phases.clear();
        events.start(stream_);
    }
    /// Makes the compressed 8-wide BVH of the current BVH2 when the build's layout resolves to
    /// wide8 (cwbvh_gpu.cu), enqueued on the stream; else leaves queries on the BVH2.
    void make_trace_layout();
    /// Marks the tree as replaced (a build, upload or collapse): derived state is stale.
    void tree_changed();
    /// Launches the frame kernel into the given device pointers (samples 0: primary only).
    void launch_frame(const Camera& camera, const RenderOptions& options, int32_t* d_face_ids, float* d_t, float* d_ao,
                      Vec3* d_normals);
    /// The AO denoiser (denoise_gpu.cu, core/denoise.h) over a frame in device memory, into `d_out`.
    void denoise_ao(const Camera& camera, const int32_t* d_face_ids, const float* d_t, const Vec3* d_normals,
                    const float* d_ao, uint32_t samples, const DenoiseOptions& options, float* d_out);

private:
    void commit_geometry(uint32_t vertices, uint32_t triangles);
    /// Destroys the stream, events and pinned words (waiting for the work first); idempotent.
    void release_handles() noexcept;
};

}  // namespace bvhforge::cuda
