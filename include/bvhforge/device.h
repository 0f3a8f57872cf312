// bvhforge: where an acceleration structure lives and runs.
#pragma once

#include <string>

namespace bvhforge {

enum class DeviceKind { cpu, cuda };

/// A CPU (OpenMP threads) or one CUDA GPU. For CUDA, `id` is the device ordinal and `stream` the
/// cudaStream_t (passed as void*, so no CUDA header is needed here) that the Accel enqueues its
/// work on; nullptr asks the Accel to create a stream of its own.
struct Device {
    DeviceKind kind = DeviceKind::cpu;
    int id = 0;
    void* stream = nullptr;

    static Device cpu() { return Device{}; }
    static Device cuda(int id = 0, void* stream = nullptr) { return Device{DeviceKind::cuda, id, stream}; }
    bool is_cpu() const { return kind == DeviceKind::cpu; }
    bool is_cuda() const { return kind == DeviceKind::cuda; }
};

/// "cpu", "cuda" or "cuda:N"; "auto" is cuda:0 when a GPU is usable, else the CPU. Throws Error
/// for anything else, and for a CUDA device this build or machine lacks.
Device parse_device(const std::string& text);

/// "cpu" or "cuda:N".
std::string to_string(const Device& device);

/// True when this build has the CUDA backend and a usable GPU is present; otherwise false with
/// the reason in *why.
bool cuda_available(std::string* why = nullptr);

/// Number of usable CUDA devices (0 without the CUDA backend or a GPU).
int cuda_device_count();

/// The hardware, for reports: "NVIDIA H100 80GB HBM3 (132 SMs, 79.1 GiB, ...)" or
/// "AMD EPYC 7B13 (2 threads)".
std::string device_description(const Device& device);

}  // namespace bvhforge
