// The work queue of the top-down GPU conversions (BVH2 -> BVHn, wide_gpu.cu; BVH2 -> compressed
// BVH8, cwbvh_gpu.cu), one kernel for the whole tree (H-PLOC paper, section 5; HIPRT's collapse):
// task t makes output node t from the BVH2 node stored in its slot. Each thread takes the next
// task index, waits until its slot has been published, does the task, which reserves indices for
// the task's children with one atomic and publishes them. Tasks are taken in index order and each
// is published by a task taken before it, so a waiting thread always waits on a thread that is
// running. Waiting threads poll only their own slot (with a growing sleep) and, now and then, a
// flag that the last task to finish raises; the counters sit on separate cache lines. (A first
// version polled the shared counters on every turn, and the polls queued in L2 ahead of the
// working threads' atomics: docs/performance.md, round 6.)
#pragma once

#include <cooperative_groups.h>
#include <cuda/atomic>

#include <cstdint>

namespace bvhforge::cuda {

inline constexpr uint32_t kNoTask = 0xFFFFFFFFu;

/// The queue's counters, one per 128-byte line, and one spare line for the task's own use.
enum TaskCounter : uint32_t { kTaken = 0, kAllocated = 32, kFinished = 64, kDone = 96, kSpare = 128, kTaskCounterWords = 160 };

using DeviceAtomic = ::cuda::atomic_ref<uint32_t, ::cuda::thread_scope_device>;

/// Resets the counters with task 0 (the root) published: tasks[0] = root, the other slots must
/// hold kNoTask.
__global__ void init_task_queue_kernel(uint32_t* tasks, uint32_t* counters, uint32_t root);

/// A running task's view of the queue.
class TaskQueue {
public:
    __device__ TaskQueue(uint32_t* tasks, uint32_t* counters) : tasks_(tasks), counters_(counters) {}
    /// Reserves `count` consecutive task indices for children; returns the first.
    __device__ uint32_t allocate(uint32_t count) {
        return DeviceAtomic(counters_[kAllocated]).fetch_add(count, ::cuda::memory_order_relaxed);
    }
    /// Publishes the BVH2 node of task `index` (reserved by allocate).
    __device__ void publish(uint32_t index, uint32_t source) {
        DeviceAtomic(tasks_[index]).store(source, ::cuda::memory_order_release);
    }
    __device__ uint32_t* spare() { return counters_ + kSpare; }

private:
    uint32_t* tasks_;
    uint32_t* counters_;
};

/// The loop each thread of a conversion kernel runs: task(queue, t, source) for every task t < the
/// number finally allocated (at most `capacity`). A task allocates and publishes its children
/// before it returns.
template <class Task>
__device__ void run_task_queue(uint32_t* tasks, uint32_t* counters, uint32_t capacity, Task&& task) {
    namespace cg = cooperative_groups;
    DeviceAtomic taken(counters[kTaken]), allocated(counters[kAllocated]), finished(counters[kFinished]),
        done(counters[kDone]);
    TaskQueue queue(tasks, counters);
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
        task(queue, t, source);
        // A task allocates its children before it counts itself finished, so when the finished
        // count reaches the allocated count no task is left running and none will be allocated.
        const uint32_t now_finished = finished.fetch_add(1u, ::cuda::memory_order_acq_rel) + 1;
        if (now_finished == allocated.load(::cuda::memory_order_acquire)) done.store(1u, ::cuda::memory_order_release);
    }
}

}  // namespace bvhforge::cuda
