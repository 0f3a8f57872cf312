// cuda::DeviceScene: upload, build, download, frames and batch queries.
#include <cstring>
#include <string>

#include "bvhforge/cuda.h"
#include "cuda/device_scene_impl.h"
#include "cuda/launch.h"

namespace bvhforge::cuda {

bool available(std::string* why) {
    int count = 0;
    const cudaError_t status = cudaGetDeviceCount(&count);
    if (status != cudaSuccess || count == 0) {
        if (why) {
            *why = status != cudaSuccess ? std::string("no usable CUDA device (") + cudaGetErrorString(status) + ")"
                                         : std::string("no CUDA device present");
        }
        cudaGetLastError();
        return false;
    }
    return true;
}

std::string device_description() {
    int device = 0;
    BVHF_CUDA_CHECK(cudaGetDevice(&device));
    cudaDeviceProp prop{};
    BVHF_CUDA_CHECK(cudaGetDeviceProperties(&prop, device));
    int driver = 0, runtime = 0;
    cudaDriverGetVersion(&driver);
    cudaRuntimeGetVersion(&runtime);
    char text[320];
    std::snprintf(text, sizeof text, "%s (%d SMs, %.1f GiB, %.0f MB L2, driver API %d.%d, runtime %d.%d)", prop.name,
                  prop.multiProcessorCount, prop.totalGlobalMem / 1073741824.0, prop.l2CacheSize / 1e6,
                  driver / 1000, (driver % 1000) / 10, runtime / 1000, (runtime % 1000) / 10);
    return text;
}

DeviceScene::DeviceScene(const Mesh& mesh) : impl_(std::make_unique<Impl>()) {
    validate_mesh(mesh);
    std::string why;
    if (!available(&why)) throw Error("CUDA backend: " + why);
    Impl& s = *impl_;
    BVHF_CUDA_CHECK(cudaStreamCreateWithFlags(&s.stream, cudaStreamNonBlocking));
    BVHF_CUDA_CHECK(cudaEventCreate(&s.frame_start));
    BVHF_CUDA_CHECK(cudaEventCreate(&s.frame_end));
    s.num_vertices = static_cast<uint32_t>(mesh.vertices.size());
    s.num_triangles = static_cast<uint32_t>(mesh.triangles.size());
    s.vertices.ensure(s.num_vertices);
    s.indices.ensure(s.num_triangles);
    s.flags.ensure(1);
    BVHF_CUDA_CHECK(cudaMemcpyAsync(s.vertices.get(), mesh.vertices.data(), s.num_vertices * sizeof(Vec3),
                                    cudaMemcpyHostToDevice, s.stream));
    BVHF_CUDA_CHECK(cudaMemcpyAsync(s.indices.get(), mesh.triangles.data(), s.num_triangles * sizeof(TriangleIndices),
                                    cudaMemcpyHostToDevice, s.stream));
    BVHF_CUDA_CHECK(cudaStreamSynchronize(s.stream));
}

DeviceScene::~DeviceScene() {
    if (!impl_) return;
    if (impl_->stream) cudaStreamSynchronize(impl_->stream);
    if (impl_->frame_start) cudaEventDestroy(impl_->frame_start);
    if (impl_->frame_end) cudaEventDestroy(impl_->frame_end);
    Impl* raw = impl_.get();
    cudaStream_t stream = raw->stream;
    impl_.reset();  // buffers free themselves
    if (stream) cudaStreamDestroy(stream);
}

uint32_t DeviceScene::num_triangles() const { return impl_->num_triangles; }

std::vector<Phase> DeviceScene::build(const BuildOptions& options) { return impl_->build(options); }

void DeviceScene::Impl::require_tree() const {
    if (!built) throw Error("no BVH has been built on the GPU yet (call build first)");
}

Bvh DeviceScene::download_bvh() const {
    const Impl& s = *impl_;
    s.require_tree();
    Bvh bvh;
    const uint32_t n = s.num_triangles;
    bvh.nodes.resize(s.node_count);
    bvh.trace.resize(s.trace_count);
    bvh.prim_ids.resize(n);
    bvh.triangles.resize(n);
    BVHF_CUDA_CHECK(cudaMemcpyAsync(bvh.nodes.data(), s.nodes.get(), bvh.nodes.size() * sizeof(BvhNode),
                                    cudaMemcpyDeviceToHost, s.stream));
    BVHF_CUDA_CHECK(cudaMemcpyAsync(bvh.trace.data(), s.trace.get(), bvh.trace.size() * sizeof(TraceNode),
                                    cudaMemcpyDeviceToHost, s.stream));
    BVHF_CUDA_CHECK(cudaMemcpyAsync(bvh.prim_ids.data(), s.prim_ids.get(), n * sizeof(uint32_t), cudaMemcpyDeviceToHost, s.stream));
    BVHF_CUDA_CHECK(cudaMemcpyAsync(bvh.triangles.data(), s.triangles.get(), n * sizeof(PackedTriangle),
                                    cudaMemcpyDeviceToHost, s.stream));
    BVHF_CUDA_CHECK(cudaStreamSynchronize(s.stream));
    bvh.options = s.built_options;
    bvh.depth_bound = s.depth_bound;
    return bvh;
}

void DeviceScene::upload_bvh(const Bvh& bvh) {
    Impl& s = *impl_;
    const uint32_t n = s.num_triangles;
    if (bvh.num_prims() != n || bvh.triangles.size() != n || bvh.nodes.empty() || bvh.nodes.size() > 2 * size_t(n) - 1 ||
        bvh.trace.empty() || bvh.trace.size() > bvh.nodes.size()) {
        throw Error("upload_bvh: the tree holds " + std::to_string(bvh.num_prims()) + " triangles, the scene " +
                    std::to_string(n));
    }
    s.built = false;
    s.wide_count = 0;
    s.nodes.ensure(bvh.nodes.size());
    s.trace.ensure(bvh.trace.size());
    s.prim_ids.ensure(n);
    s.triangles.ensure(n);
    BVHF_CUDA_CHECK(cudaMemcpyAsync(s.nodes.get(), bvh.nodes.data(), bvh.nodes.size() * sizeof(BvhNode),
                                    cudaMemcpyHostToDevice, s.stream));
    BVHF_CUDA_CHECK(cudaMemcpyAsync(s.trace.get(), bvh.trace.data(), bvh.trace.size() * sizeof(TraceNode),
                                    cudaMemcpyHostToDevice, s.stream));
    BVHF_CUDA_CHECK(cudaMemcpyAsync(s.prim_ids.get(), bvh.prim_ids.data(), n * sizeof(uint32_t), cudaMemcpyHostToDevice, s.stream));
    BVHF_CUDA_CHECK(cudaMemcpyAsync(s.triangles.get(), bvh.triangles.data(), n * sizeof(PackedTriangle),
                                    cudaMemcpyHostToDevice, s.stream));
    BVHF_CUDA_CHECK(cudaStreamSynchronize(s.stream));
    s.node_count = bvh.nodes.size();
    s.trace_count = bvh.trace.size();
    s.built_options = bvh.options;
    s.depth_bound = bvh.depth_bound;
    s.built = true;
}

namespace {

Frame download_frame(DeviceScene::Impl& s, const Camera& camera, bool with_ao) {
    Frame f;
    f.width = camera.width;
    f.height = camera.height;
    const size_t pixels = size_t(camera.width) * camera.height;
    f.face_ids.resize(pixels);
    f.t.resize(pixels);
    BVHF_CUDA_CHECK(cudaMemcpyAsync(f.face_ids.data(), s.face_ids.get(), pixels * sizeof(int32_t), cudaMemcpyDeviceToHost, s.stream));
    BVHF_CUDA_CHECK(cudaMemcpyAsync(f.t.data(), s.depth.get(), pixels * sizeof(float), cudaMemcpyDeviceToHost, s.stream));
    if (with_ao) {
        f.ao.resize(pixels);
        BVHF_CUDA_CHECK(cudaMemcpyAsync(f.ao.data(), s.ao.get(), pixels * sizeof(float), cudaMemcpyDeviceToHost, s.stream));
    }
    s.check_flags("frame");
    return f;
}

double timed_frame(DeviceScene::Impl& s, const Camera& camera, const RenderOptions& options, bool brute_force = false) {
    if (brute_force) s.ensure_id_order();  // before the start event: not part of the frame
    BVHF_CUDA_CHECK(cudaMemsetAsync(s.flags.get(), 0, sizeof(uint32_t), s.stream));
    BVHF_CUDA_CHECK(cudaEventRecord(s.frame_start, s.stream));
    s.launch_frame(camera, options, brute_force);
    BVHF_CUDA_CHECK(cudaEventRecord(s.frame_end, s.stream));
    BVHF_CUDA_CHECK(cudaEventSynchronize(s.frame_end));
    float ms = 0;
    BVHF_CUDA_CHECK(cudaEventElapsedTime(&ms, s.frame_start, s.frame_end));
    s.check_flags("frame");
    return ms;
}

}  // namespace

Frame DeviceScene::render(const Camera& camera, const RenderOptions& options) {
    BVHF_CUDA_CHECK(cudaMemsetAsync(impl_->flags.get(), 0, sizeof(uint32_t), impl_->stream));
    impl_->launch_frame(camera, options, false);
    return download_frame(*impl_, camera, true);
}

Frame DeviceScene::render_primary(const Camera& camera, const RenderOptions& options) {
    RenderOptions primary = options;
    primary.ao_samples = 0;
    BVHF_CUDA_CHECK(cudaMemsetAsync(impl_->flags.get(), 0, sizeof(uint32_t), impl_->stream));
    impl_->launch_frame(camera, primary, false);
    return download_frame(*impl_, camera, false);
}

Frame DeviceScene::render_brute_force(const Camera& camera, const RenderOptions& options) {
    BVHF_CUDA_CHECK(cudaMemsetAsync(impl_->flags.get(), 0, sizeof(uint32_t), impl_->stream));
    impl_->launch_frame(camera, options, true);
    return download_frame(*impl_, camera, true);
}

double DeviceScene::time_frame(const Camera& camera, const RenderOptions& options) {
    return timed_frame(*impl_, camera, options);
}

double DeviceScene::time_primary(const Camera& camera, const RenderOptions& options) {
    RenderOptions primary = options;
    primary.ao_samples = 0;
    return timed_frame(*impl_, camera, primary);
}

double DeviceScene::time_brute_force_frame(const Camera& camera, const RenderOptions& options) {
    return timed_frame(*impl_, camera, options, true);
}

void DeviceScene::closest_hit(const Ray* rays, size_t count, Hit* hits, TriangleTest test) {
    Impl& s = *impl_;
    Ray* d_rays = s.rays.ensure(count);
    Hit* d_hits = s.hits.ensure(count);
    BVHF_CUDA_CHECK(cudaMemcpyAsync(d_rays, rays, count * sizeof(Ray), cudaMemcpyHostToDevice, s.stream));
    closest_hit_device(d_rays, count, d_hits, test);
    BVHF_CUDA_CHECK(cudaMemcpyAsync(hits, d_hits, count * sizeof(Hit), cudaMemcpyDeviceToHost, s.stream));
    BVHF_CUDA_CHECK(cudaStreamSynchronize(s.stream));
}

void DeviceScene::any_hit(const Ray* rays, size_t count, uint8_t* occluded, TriangleTest test, const uint32_t* ignore) {
    Impl& s = *impl_;
    Ray* d_rays = s.rays.ensure(count);
    uint8_t* d_occ = s.occluded.ensure(count);
    uint32_t* d_ignore = nullptr;
    BVHF_CUDA_CHECK(cudaMemcpyAsync(d_rays, rays, count * sizeof(Ray), cudaMemcpyHostToDevice, s.stream));
    if (ignore) {
        d_ignore = s.ignore.ensure(count);
        BVHF_CUDA_CHECK(cudaMemcpyAsync(d_ignore, ignore, count * sizeof(uint32_t), cudaMemcpyHostToDevice, s.stream));
    }
    any_hit_device(d_rays, count, d_occ, test, d_ignore);
    BVHF_CUDA_CHECK(cudaMemcpyAsync(occluded, d_occ, count, cudaMemcpyDeviceToHost, s.stream));
    BVHF_CUDA_CHECK(cudaStreamSynchronize(s.stream));
}

size_t DeviceScene::device_bytes() const {
    const Impl& s = *impl_;
    return s.vertices.bytes() + s.indices.bytes() + s.nodes.bytes() + s.trace.bytes() + s.triangles.bytes() + s.prim_ids.bytes() +
           s.point_bounds.bytes() + s.codes32[0].bytes() + s.codes32[1].bytes() + s.codes64[0].bytes() +
           s.codes64[1].bytes() + s.ids_alt.bytes() + s.parents.bytes() + s.visits.bytes() + s.hploc_clusters.bytes() + s.hploc_state.bytes() + s.sort_temp.bytes() +
           s.face_ids.bytes() + s.depth.bytes() + s.ao.bytes() + s.flags.bytes() + s.id_order.bytes() + s.rays.bytes() + s.hits.bytes() +
           s.occluded.bytes() + s.ignore.bytes() + s.overlap_parent.bytes() + s.slot_leaf.bytes() + s.query_boxes.bytes() +
           s.pair_keys[0].bytes() + s.pair_keys[1].bytes() + s.pair_counter.bytes() + s.pair_sort_temp.bytes() +
           s.wide_nodes.bytes() + s.wide_tasks.bytes() + s.wide_counters.bytes() + s.collapse.bytes();
}

}  // namespace bvhforge::cuda
