// The CPU a measurement ran on, for reports (Accel::device_description).
#pragma once

#include <string>

namespace bvhforge {

/// "AMD EPYC 7B13 (2 threads)" from /proc/cpuinfo and the OpenMP thread count.
std::string cpu_description();

/// OpenMP threads the CPU backend uses.
int cpu_threads();

}  // namespace bvhforge
