// Error reporting, allocation and launch checks of the CUDA backend: the one allocation point with
// its accounting and test cap, and the record of launches that lets a late fault name its kernels.
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <string>
#include <vector>

#include "accel/backend.h"
#include "cuda/cuda_check.h"
#include "cuda/device_buffer.h"
#include "cuda/launch.h"

namespace bvhforge::cuda {
namespace {

std::string bytes_text(size_t bytes) {
    char text[64];
    if (bytes < 1024) std::snprintf(text, sizeof text, "%zu bytes", bytes);
    else if (bytes < (size_t(1) << 20)) std::snprintf(text, sizeof text, "%.1f KiB", bytes / 1024.0);
    else if (bytes < (size_t(1) << 30)) std::snprintf(text, sizeof text, "%.1f MiB", bytes / 1048576.0);
    else std::snprintf(text, sizeof text, "%.2f GiB", bytes / 1073741824.0);
    return text;
}

// ---- accounting ---------------------------------------------------------------------------

std::atomic<size_t> live_bytes{0}, live_buffers{0}, live_handles{0};

/// BVHF_CUDA_ALLOC_CAP: bytes with an optional K, M or G (binary) suffix; unset: no cap.
size_t cap_from_environment() {
    const char* env = std::getenv("BVHF_CUDA_ALLOC_CAP");
    if (!env || !*env) return SIZE_MAX;
    char* end = nullptr;
    const unsigned long long value = std::strtoull(env, &end, 10);
    size_t scale = 1;
    if (*end == 'K' || *end == 'k') scale = size_t(1) << 10;
    else if (*end == 'M' || *end == 'm') scale = size_t(1) << 20;
    else if (*end == 'G' || *end == 'g') scale = size_t(1) << 30;
    if (end == env || (scale != 1 && *++end) || (scale == 1 && *end) || value > SIZE_MAX / scale) {
        throw Error(std::string("BVHF_CUDA_ALLOC_CAP='") + env + "': expected a byte count such as 64M, 512K or 1048576");
    }
    return size_t(value) * scale;
}

std::atomic<size_t> failure_countdown{SIZE_MAX};  // fail_allocation_for_testing

std::atomic<size_t>& cap() {
    static std::atomic<size_t> bytes{cap_from_environment()};
    return bytes;
}

// ---- launches that have not been seen to complete --------------------------------------------

struct Launch {
    const char* name;
    cudaStream_t stream;
};
constexpr size_t kKeptLaunches = 32;  // a fault shows within a few launches of its kernel
std::mutex launches_mutex;
std::vector<Launch> pending_launches;  // oldest first
size_t dropped_launches = 0;           // pending ones left out of the record for its size

/// "closest_hit (stream 0x..), pack_id_order (stream 0x..)", most recent first.
std::string pending_launches_text() {
    std::lock_guard<std::mutex> lock(launches_mutex);
    if (pending_launches.empty()) return "none recorded";
    std::string out;
    for (auto it = pending_launches.rbegin(); it != pending_launches.rend(); ++it) {
        char stream[32];
        std::snprintf(stream, sizeof stream, "%p", static_cast<void*>(it->stream));
        out += (out.empty() ? "" : ", ") + std::string(it->name) + " (stream " + stream + ")";
    }
    if (dropped_launches) out += " and " + std::to_string(dropped_launches) + " earlier";
    return out;
}

std::string fault_note(cudaError_t code) {
    if (!is_kernel_fault(code)) return "";
    return "; a kernel faulted: launched since their streams last completed (most recent first): " +
           pending_launches_text() + " (BVHF_CUDA_SYNC=1 checks every launch at once, naming the one)";
}

}  // namespace

void throw_cuda_error(cudaError_t code, const char* expr, const char* file, int line) {
    const std::string where = std::string(file) + ":" + std::to_string(line);
    throw Error(std::string("CUDA error ") + cudaGetErrorName(code) + " (" + cudaGetErrorString(code) + ") in " +
                expr + " at " + where + fault_note(code));
}

bool is_kernel_fault(cudaError_t code) {
    switch (code) {
        case cudaErrorIllegalAddress:
        case cudaErrorLaunchFailure:
        case cudaErrorAssert:
        case cudaErrorHardwareStackError:
        case cudaErrorIllegalInstruction:
        case cudaErrorMisalignedAddress:
        case cudaErrorInvalidAddressSpace:
        case cudaErrorInvalidPc:
        case cudaErrorLaunchTimeout:
        case cudaErrorECCUncorrectable:
            return true;
        default:
            return false;
    }
}

cudaError_t stream_synchronize(cudaStream_t stream) {
    const cudaError_t status = cudaStreamSynchronize(stream);
    if (status == cudaSuccess) {
        std::lock_guard<std::mutex> lock(launches_mutex);
        std::erase_if(pending_launches, [&](const Launch& l) { return l.stream == stream; });
        if (pending_launches.empty()) dropped_launches = 0;
    }
    return status;
}

void* device_allocate(size_t bytes, const char* what) {
    const size_t limit = cap().load();
    const size_t held = live_bytes.load();
    if (limit != SIZE_MAX && (bytes > limit || held > limit - bytes)) {
        throw OutOfMemory("GPU out of memory allocating " + std::string(what) + ": " + bytes_text(bytes) + " requested, " +
                          bytes_text(held < limit ? limit - held : 0) + " left under the test cap of " + bytes_text(limit) +
                          " (bvhforge holds " + bytes_text(held) + " in " + std::to_string(live_buffers.load()) +
                          " buffers; BVHF_CUDA_ALLOC_CAP or set_allocation_cap_for_testing)");
    }
    for (size_t left = failure_countdown.load(); left != SIZE_MAX;) {
        if (left == 0) {
            if (!failure_countdown.compare_exchange_weak(left, SIZE_MAX)) continue;
            throw OutOfMemory("GPU out of memory allocating " + std::string(what) + ": " + bytes_text(bytes) +
                              " requested (a failure injected by fail_allocation_for_testing; bvhforge holds " +
                              bytes_text(held) + ")");
        }
        if (failure_countdown.compare_exchange_weak(left, left - 1)) break;
    }
    void* ptr = nullptr;
    const cudaError_t status = cudaMalloc(&ptr, bytes ? bytes : 1);
    if (status == cudaErrorMemoryAllocation) {
        cudaGetLastError();  // clear the error so the context stays usable
        size_t free_bytes = 0, total = 0;
        cudaMemGetInfo(&free_bytes, &total);
        throw OutOfMemory("GPU out of memory allocating " + std::string(what) + ": " + bytes_text(bytes) + " requested, " +
                          bytes_text(free_bytes) + " free of " + bytes_text(total) + " (bvhforge holds " +
                          bytes_text(held) + ")");
    }
    BVHF_CUDA_CHECK(status);
    live_bytes += bytes;
    ++live_buffers;
    return ptr;
}

void device_free(void* ptr, size_t bytes) {
    if (!ptr) return;
    cudaFree(ptr);  // synchronises the device: no enqueued work still reads it
    live_bytes -= bytes;
    --live_buffers;
}

void count_handle_created() { ++live_handles; }
void count_handle_destroyed() { --live_handles; }

AllocationCounts allocation_counts() { return AllocationCounts{live_bytes.load(), live_buffers.load(), live_handles.load()}; }

size_t set_allocation_cap_for_testing(size_t bytes) { return cap().exchange(bytes); }

void fail_allocation_for_testing(size_t successes) { failure_countdown = successes; }

size_t device_free_memory_for_testing(int device) {
    int previous = 0;
    BVHF_CUDA_CHECK(cudaGetDevice(&previous));
    BVHF_CUDA_CHECK(cudaSetDevice(device));
    size_t free_bytes = 0, total = 0;
    const cudaError_t status = cudaMemGetInfo(&free_bytes, &total);
    cudaSetDevice(previous);
    BVHF_CUDA_CHECK(status);
    return free_bytes;
}

bool sync_every_launch() {
    static const bool sync = [] {
        const char* env = std::getenv("BVHF_CUDA_SYNC");
        return env && std::string(env) == "1";
    }();
    return sync;
}

void record_launch(const char* name, cudaStream_t stream) {
    std::lock_guard<std::mutex> lock(launches_mutex);
    if (pending_launches.size() == kKeptLaunches) {
        pending_launches.erase(pending_launches.begin());
        ++dropped_launches;
    }
    pending_launches.push_back(Launch{name, stream});
}

void check_launch(const char* name, cudaStream_t stream) {
    record_launch(name, stream);
    cudaError_t status = cudaGetLastError();
    if (status == cudaSuccess && sync_every_launch()) status = stream_synchronize(stream);
    if (status != cudaSuccess) {
        // A fault of an earlier kernel also shows here; the note names the candidates.
        throw Error(std::string("CUDA kernel ") + name + " failed: " + cudaGetErrorName(status) + " (" +
                    cudaGetErrorString(status) + ")" + fault_note(status));
    }
}

}  // namespace bvhforge::cuda
