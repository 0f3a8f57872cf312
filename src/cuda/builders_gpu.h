// The two GPU builders' own steps, called by the build's driver (build_gpu.cu) after the shared
// phases (bounds, Morton codes, sort, leaves), over the sorted codes (uint32 or uint64).
#pragma once

#include <cuda_runtime.h>

#include <cstddef>
#include <cstdint>

#include "core/layout.h"

namespace bvhforge::cuda {

/// LBVH (Karras 2012) phase 4: one thread per internal node finds its range and split
/// (core::karras_node) and records the parent links.
void lbvh_hierarchy(cudaStream_t stream, const void* sorted_codes, bool codes64, uint32_t n, BvhNode* nodes, uint32_t* parents);

/// LBVH phase 6: the bottom-up fit with atomic visit counters (zeroed by the caller), writing every
/// internal node's box and trace node once.
void lbvh_fit(cudaStream_t stream, BvhNode* nodes, TraceNode* trace, const uint32_t* parents, uint32_t* visits, uint32_t n);

/// Bytes of one H-PLOC cluster record (one per sorted position).
inline constexpr size_t kHplocClusterBytes = 32;

/// H-PLOC's one kernel (hploc_gpu.cu): parent_slot (n - 1 words) preset to 0xFF bytes, state
/// (2 words) to zero; state[1] receives the root's height. free_idx is scratch of n words.
void hploc_build(cudaStream_t stream, HplocKernel variant, const void* sorted_codes, bool codes64, uint32_t n, BvhNode* nodes,
                 TraceNode* trace, uint32_t* parent_slot, unsigned char* clusters, uint32_t* free_idx, uint32_t* state);

}  // namespace bvhforge::cuda
