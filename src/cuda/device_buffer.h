// Device memory: plain cudaMalloc allocations owned by RAII buffers that grow on demand and are
// reused by later builds and frames (CUB-style: size the workspace first, then reuse it; CUB's
// temporary storage is such a buffer too). device_allocate is the backend's one allocation point
// and device_free its one release, so the bytes the backend holds are counted, and tests can cap
// them (accel/backend.h: set_allocation_cap_for_testing, or BVHF_CUDA_ALLOC_CAP=<bytes>[K|M|G] in
// the environment) to make any allocation fail as it would on a full GPU.
#pragma once

#include <cuda_runtime.h>

#include <cstddef>
#include <string>
#include <utility>

#include "cuda/cuda_check.h"

namespace bvhforge::cuda {

/// Allocates `bytes`; an out-of-memory failure (or going over the test cap) throws OutOfMemory
/// (bvhforge/error.h) saying what was asked for, how much the device has free (or the cap leaves)
/// and how much the backend holds, and clears CUDA's error state.
void* device_allocate(size_t bytes, const char* what);
/// Frees what device_allocate(bytes) returned.
void device_free(void* ptr, size_t bytes);
/// Counts the CUDA handles the backend holds (streams, events, pinned host memory), so tests can
/// check that none outlives its Accel: call after each successful create and each destroy.
void count_handle_created();
void count_handle_destroyed();

template <class T>
class DeviceBuffer {
public:
    DeviceBuffer() = default;
    explicit DeviceBuffer(const char* name) : name_(name) {}
    ~DeviceBuffer() { release(); }
    DeviceBuffer(const DeviceBuffer&) = delete;
    DeviceBuffer& operator=(const DeviceBuffer&) = delete;

    /// Makes room for at least n elements (contents are not kept when it grows).
    T* ensure(size_t n) {
        if (n > capacity_) {
            release();
            ptr_ = static_cast<T*>(device_allocate(n * sizeof(T), name_));
            capacity_ = n;
        }
        size_ = n;
        return ptr_;
    }
    void release() {
        if (ptr_) device_free(ptr_, bytes());
        ptr_ = nullptr;
        capacity_ = size_ = 0;
    }
    void swap(DeviceBuffer& other) {
        std::swap(ptr_, other.ptr_);
        std::swap(capacity_, other.capacity_);
        std::swap(size_, other.size_);
    }
    T* get() const { return ptr_; }
    size_t size() const { return size_; }
    size_t capacity() const { return capacity_; }
    size_t bytes() const { return capacity_ * sizeof(T); }

private:
    const char* name_ = "buffer";
    T* ptr_ = nullptr;
    size_t capacity_ = 0, size_ = 0;
};

}  // namespace bvhforge::cuda
