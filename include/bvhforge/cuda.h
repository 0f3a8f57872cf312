// bvhforge: the CUDA backend. Plain C++ (no CUDA headers): builds without nvcc link a stub whose
// available() is false and whose other entry points throw Error.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "bvhforge/bvh.h"
#include "bvhforge/camera.h"
#include "bvhforge/mesh.h"
#include "bvhforge/overlap.h"
#include "bvhforge/render.h"
#include "bvhforge/wide.h"

namespace bvhforge::cuda {

/// True when this build has the CUDA backend and a usable GPU is present; otherwise false with
/// the reason in *why.
bool available(std::string* why = nullptr);

/// "NVIDIA H100 80GB HBM3 (132 SMs, 79.1 GiB, driver 13.0, runtime 13.0)".
std::string device_description();

/// A mesh resident on the GPU with the buffers its builds and queries reuse. Geometry is
/// uploaded once; build() then runs entirely on the device (Karras 2012 LBVH or H-PLOC; the SAH
/// builder is the CPU reference and is not offered on the GPU). All memory comes from cudaMalloc, sized on
/// first use and reused while large enough; CUDA failures throw Error naming the call, and an
/// out-of-memory failure leaves the object usable with its previous contents released.
class DeviceScene {
public:
    explicit DeviceScene(const Mesh& mesh);
    ~DeviceScene();
    DeviceScene(const DeviceScene&) = delete;
    DeviceScene& operator=(const DeviceScene&) = delete;

    uint32_t num_triangles() const;

    /// Builds the BVH on the GPU; returns per-phase times from CUDA events (ms).
    std::vector<Phase> build(const BuildOptions& options = {});
    /// Copies the last built tree to the host (same layout as build_bvh_cpu's).
    Bvh download_bvh() const;
    /// Makes a tree built elsewhere (build_bvh_cpu over the same mesh, e.g. the SAH reference)
    /// the one this scene traces.
    void upload_bvh(const Bvh& bvh);

    /// A full frame (primary closest hit + AO), copied back.
    Frame render(const Camera& camera, const RenderOptions& options = {});
    /// Primary rays only (face ids).
    Frame render_primary(const Camera& camera, const RenderOptions& options = {});
    /// The oracle: the same frame with brute-force queries (for small scenes).
    Frame render_brute_force(const Camera& camera, const RenderOptions& options = {});
    /// GPU time of one frame (ms, CUDA events); the result stays on the device.
    double time_frame(const Camera& camera, const RenderOptions& options = {});
    double time_primary(const Camera& camera, const RenderOptions& options = {});
    /// GPU time of one brute-force frame (the oracle's speed, for the speed-up figure).
    double time_brute_force_frame(const Camera& camera, const RenderOptions& options = {});

    /// Batch queries over host arrays of rays (uploaded, traced, copied back).
    void closest_hit(const Ray* rays, size_t count, Hit* hits, TriangleTest test = TriangleTest::watertight);
    void any_hit(const Ray* rays, size_t count, uint8_t* occluded, TriangleTest test = TriangleTest::watertight,
                 const uint32_t* ignore = nullptr);
    /// The same over device pointers (rays, results and ignore list already on the GPU).
    void closest_hit_device(const Ray* d_rays, size_t count, Hit* d_hits, TriangleTest test);
    void any_hit_device(const Ray* d_rays, size_t count, uint8_t* d_occluded, TriangleTest test,
                        const uint32_t* d_ignore);
    /// Brute-force batch query (oracle).
    void closest_hit_brute_force(const Ray* rays, size_t count, Hit* hits, TriangleTest test = TriangleTest::watertight);

    /// Converts the resident BVH2 (built or uploaded) to a `width`-wide BVH (4 or 8) on the GPU,
    /// in one kernel with the greedy rule of convert_to_wide(); returns its time (CUDA events).
    std::vector<Phase> convert_to_wide(uint32_t width);
    /// Copies the last converted wide tree to the host (same layout as convert_to_wide's; the
    /// numbering of wide nodes follows the kernel's schedule, their contents do not).
    WideBvh download_wide() const;

    /// SAH-driven leaf collapsing of the resident BVH2 on the GPU: the resident tree becomes
    /// bvhforge::collapse_leaves(tree, max_leaf_size), node for node (leaves of up to max_leaf_size
    /// triangles, 1..64), and frames, queries and conversions then use it; returns its time.
    std::vector<Phase> collapse_leaves(uint32_t max_leaf_size);

    /// Self overlaps of the resident tree's primitives (bvhforge/overlap.h), on the GPU: one
    /// thread per primitive, pairs appended to a buffer sized by the last call (one retry when it
    /// is too small), then sorted. The result equals self_overlaps_cpu's.
    OverlapResult self_overlaps(const OverlapOptions& options = {});
    /// Query boxes against the resident tree, one thread per query (equals query_overlaps_cpu's).
    OverlapResult query_overlaps(const std::vector<Aabb>& queries, const OverlapOptions& options = {});

    /// Bytes of device memory this scene holds.
    size_t device_bytes() const;

    struct Impl;  ///< the backend's state (src/cuda/device_scene_impl.h)

private:
    std::unique_ptr<Impl> impl_;
};

}  // namespace bvhforge::cuda
