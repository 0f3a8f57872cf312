// State of a cuda::DeviceScene: the resident mesh, the tree buffers and the workspaces.
#pragma once

#include <cuda_runtime.h>

#include <cstdint>
#include <vector>

#include "bvhforge/bvh.h"
#include "bvhforge/cuda.h"
#include "cuda/device_buffer.h"

namespace bvhforge::cuda {

/// CUDA events around the phases of one build, read once the stream is done.
class PhaseEvents {
public:
    PhaseEvents();
    ~PhaseEvents();
    void start(cudaStream_t stream);
    void mark(const char* name, cudaStream_t stream);
    std::vector<Phase> read();  // synchronises

private:
    std::vector<cudaEvent_t> events_;
    std::vector<const char*> names_;
    size_t used_ = 0;
};

struct DeviceScene::Impl {
    cudaStream_t stream = nullptr;
    uint32_t num_vertices = 0, num_triangles = 0;
    DeviceBuffer<Vec3> vertices{"vertices"};
    DeviceBuffer<TriangleIndices> indices{"triangle indices"};

    // The tree (layout of bvhforge::Bvh).
    DeviceBuffer<BvhNode> nodes{"BVH nodes"};
    DeviceBuffer<PackedTriangle> triangles{"packed triangles"};
    DeviceBuffer<uint32_t> prim_ids{"primitive ids"};
    DeviceBuffer<TraceNode> trace{"trace nodes"};
    size_t node_count = 0, trace_count = 0;
    BuildOptions built_options{};
    uint32_t depth_bound = 0;
    bool built = false;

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

    // Query workspace.
    DeviceBuffer<int32_t> face_ids{"face-id framebuffer"};
    DeviceBuffer<float> depth{"hit-distance framebuffer"};
    DeviceBuffer<float> ao{"AO framebuffer"};
    DeviceBuffer<uint32_t> flags{"status flags"};
    DeviceBuffer<PackedTriangle> id_order{"triangles in id order"};  // written by each build, read by brute force
    bool id_order_valid = false;
    DeviceBuffer<Ray> rays{"rays"};
    DeviceBuffer<Hit> hits{"hits"};
    DeviceBuffer<uint8_t> occluded{"occlusion flags"};
    DeviceBuffer<uint32_t> ignore{"ignore list"};
    cudaEvent_t frame_start = nullptr, frame_end = nullptr;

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

    std::vector<Phase> build(const BuildOptions& options);
    void require_tree() const;
    /// Launches the frame kernel into face_ids / ao (samples 0: primary only).
    void launch_frame(const Camera& camera, const RenderOptions& options, bool brute_force);
    void check_flags(const char* what);
    void ensure_id_order();
};

}  // namespace bvhforge::cuda
