// bvhforge: compile-time configuration shared by host and device code.
#pragma once

/// BVHF_HD marks functions compiled for both the host and, under nvcc, the device.
/// The per-element algorithms in src/core/ use it so the CPU backend runs exactly the
/// code the CUDA kernels run.
#if defined(__CUDACC__)
#define BVHF_HD __host__ __device__ __forceinline__
#else
// Inlined on the host as on the device: the per-ray helpers (ray setup, AO directions) were left
// as calls by GCC's heuristics (docs/performance.md, issue 15).
#define BVHF_HD inline __attribute__((always_inline))
#endif

/// True while compiling device code (nvcc's device pass).
#if defined(__CUDA_ARCH__)
#define BVHF_DEVICE_PASS 1
#else
#define BVHF_DEVICE_PASS 0
#endif

/// Fully unrolls the loop that follows (fixed trip counts over the lanes of a wide node).
#if defined(__CUDACC__)
#define BVHF_UNROLL _Pragma("unroll")
#elif defined(__clang__)
#define BVHF_UNROLL _Pragma("unroll")
#elif defined(__GNUC__)
#define BVHF_UNROLL _Pragma("GCC unroll 8")
#else
#define BVHF_UNROLL
#endif
