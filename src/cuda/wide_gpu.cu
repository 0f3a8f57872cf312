// BVH2 -> BVH4/BVH8 on the GPU in one kernel (H-PLOC paper, section 5; HIPRT's collapse): a
// work queue of (wide node, BVH2 node) tasks. Each thread takes the next task index, waits until
// its BVH2 node has been published, makes the wide node with the shared greedy rule
// (core::wide_node_children, core::make_wide_node), reserves indices for its inner children with
// one atomic and publishes them as new tasks. Tasks are taken in index order and each is written
// by a task taken before it, so a waiting thread always waits on a thread that is running.
// Waiting threads poll only their own task slot (with a growing sleep) and, now and then, a flag
// that the last task to finish raises; the counters sit on separate cache lines. (A first version
// polled the shared counters on every turn, and the polls queued in L2 ahead of the working
// threads' atomics: docs/performance.md, round 6.)
#include <cooperative_groups.h>
#include <cuda/atomic>

#include "bvhforge/error.h"
#include "core/wide.h"
#include "cpu/wide_cpu.h"
#include "cuda/cuda_backend.h"
#include "cuda/launch.h"

namespace bvhforge::cuda {
namespace {

namespace cg = cooperative_groups;

constexpr uint32_t kNoTask = 0xFFFFFFFFu;
// One counter per 128-byte line.
enum Counter : uint32_t { kTaken = 0, kAllocated = 32, kFinished = 64, kDone = 96, kCounterWords = 128 };

using DeviceAtomic = ::cuda::atomic_ref<uint32_t, ::cuda::thread_scope_device>;

__global__ void init_wide_kernel(uint32_t* tasks, uint32_t* counters) {
    tasks[0] = 0;  // the BVH2 root becomes wide node 0
    counters[kTaken] = 0;
    counters[kAllocated] = 1;
    counters[kFinished] = 0;
    counters[kDone] = 0;
}

__global__ void wide_kernel(const BvhNode* nodes, uint32_t width, uint32_t capacity, WideNode* wide, uint32_t* tasks,
                            uint32_t* counters) {
    DeviceAtomic taken(counters[kTaken]), allocated(counters[kAllocated]), finished(counters[kFinished]),
        done(counters[kDone]);
    for (;;) {
        // The lanes that arrive together take consecutive tasks with one atomic.
        const cg::coalesced_group arrived = cg::coalesced_threads();
        uint32_t base = 0;
        if (arrived.thread_rank() == 0) base = taken.fetch_add(arrived.size(), ::cuda::memory_order_relaxed);
        const uint32_t t = arrived.shfl(base, 0) + arrived.thread_rank();
        if (t >= capacity) return;
        DeviceAtomic slot(tasks[t]);
        uint32_t source, sleep_ns = 32;
        for (uint32_t polls = 0; (source = slot.load(::cuda::memory_order_acquire)) == kNoTask; ++polls) {
            // Done: every allocated task has finished, so this slot will never be written.
            if (polls % 8 == 0 && done.load(::cuda::memory_order_relaxed) != 0) return;
            __nanosleep(sleep_ns);
            sleep_ns = sleep_ns < 1024 ? 2 * sleep_ns : sleep_ns;
        }
        uint32_t chosen[WideNode::kMaxWidth];
        const uint32_t count = core::wide_node_children(nodes, source, width, chosen);
        uint32_t inner = 0;
        for (uint32_t j = 0; j < count; ++j) inner += nodes[chosen[j]].is_leaf() ? 0u : 1u;
        const uint32_t first = inner ? allocated.fetch_add(inner, ::cuda::memory_order_relaxed) : 0u;
        wide[t] = core::make_wide_node(nodes, chosen, count, first);
        uint32_t next = first;
        for (uint32_t j = 0; j < count; ++j) {
            if (!nodes[chosen[j]].is_leaf()) DeviceAtomic(tasks[next++]).store(chosen[j], ::cuda::memory_order_release);
        }
        // A task allocates its children before it counts itself finished, so when the finished
        // count reaches the allocated count no task is left running and none will be allocated.
        const uint32_t now_finished = finished.fetch_add(1u, ::cuda::memory_order_acq_rel) + 1;
        if (now_finished == allocated.load(::cuda::memory_order_acquire)) done.store(1u, ::cuda::memory_order_release);
    }
}

}  // namespace

WideReport CudaBackend::convert_to_wide(uint32_t width) {
    DeviceGuard guard(device_id);
    CudaBackend& s = *this;
    s.require_tree();
    const cudaStream_t st = s.stream_;
    // At most one wide node per BVH2 inner node (one for a one-leaf tree).
    const uint32_t capacity = s.num_triangles_ > 1 ? s.num_triangles_ - 1 : 1;
    s.wide_nodes.ensure(capacity);
    s.wide_tasks.ensure(capacity);
    s.wide_counters.ensure(kCounterWords);
    BVHF_CUDA_CHECK(cudaMemsetAsync(s.wide_tasks.get(), 0xFF, capacity * sizeof(uint32_t), st));
    s.start_events();
    launch("init_wide", 1, 1, st, init_wide_kernel, s.wide_tasks.get(), s.wide_counters.get());
    int sms = 0, device = 0;
    BVHF_CUDA_CHECK(cudaGetDevice(&device));
    BVHF_CUDA_CHECK(cudaDeviceGetAttribute(&sms, cudaDevAttrMultiProcessorCount, device));
    const uint32_t threads = 256;
    const uint32_t blocks = std::min<uint32_t>(blocks_for(capacity, threads), static_cast<uint32_t>(sms) * 8);
    launch("wide", blocks, threads, st, wide_kernel, static_cast<const BvhNode*>(s.nodes.get()), width, capacity,
           s.wide_nodes.get(), s.wide_tasks.get(), s.wide_counters.get());
    s.events.mark(width == 4 ? "wide4" : "wide8", st);
    uint32_t allocated = 0;
    BVHF_CUDA_CHECK(cudaMemcpyAsync(&allocated, s.wide_counters.get() + kAllocated, sizeof allocated, cudaMemcpyDeviceToHost, st));
    std::vector<Phase> phases = s.events.read();
    BVHF_CUDA_CHECK(stream_synchronize(st));
    s.wide_count = allocated;
    s.wide_width = width;
    return wide_report(download_wide(), phases);
}

WideBvh CudaBackend::download_wide() {
    DeviceGuard guard(device_id);
    CudaBackend& s = *this;
    if (s.wide_count == 0) throw Error("download_wide: no wide BVH has been converted on the GPU yet (call convert_to_wide)");
    WideBvh out;
    out.width = s.wide_width;
    out.nodes.resize(s.wide_count);
    BVHF_CUDA_CHECK(cudaMemcpyAsync(out.nodes.data(), s.wide_nodes.get(), s.wide_count * sizeof(WideNode),
                                    cudaMemcpyDeviceToHost, s.stream_));
    // The slots the wide leaves refer to (the BVH2's own nodes are not needed).
    const uint32_t n = s.num_triangles_;
    out.prim_ids.resize(n);
    out.triangles.resize(n);
    BVHF_CUDA_CHECK(cudaMemcpyAsync(out.prim_ids.data(), s.prim_ids.get(), n * sizeof(uint32_t), cudaMemcpyDeviceToHost, s.stream_));
    BVHF_CUDA_CHECK(cudaMemcpyAsync(out.triangles.data(), s.triangles.get(), n * sizeof(PackedTriangle),
                                    cudaMemcpyDeviceToHost, s.stream_));
    BVHF_CUDA_CHECK(stream_synchronize(s.stream_));
    return out;
}

}  // namespace bvhforge::cuda
