// What the CUDA backend reports about the machine. Plain C++ (no CUDA headers): builds without
// nvcc link src/cuda_stub/, where no device is ever available.
#pragma once

#include <string>

namespace bvhforge::cuda {

/// True when this build has the CUDA backend and a usable GPU is present; otherwise false with
/// the reason in *why.
bool available(std::string* why = nullptr);

/// Usable CUDA devices (0 without the backend).
int device_count();

/// "NVIDIA H100 80GB HBM3 (132 SMs, 79.1 GiB, 50 MB L2, driver API 13.0, runtime 13.0)".
std::string device_description(int device);

}  // namespace bvhforge::cuda
