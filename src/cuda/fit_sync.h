// The device memory model of the bottom-up climbs (core::fit_climb_from_leaf: the LBVH fit and
// refit): the visit counter is an acquire-release atomic at device scope, so the box a sibling
// stored before its increment is visible after ours (PTX memory model); boxes are still read
// through L2 (ld.global.cg), L1 not being coherent between SMs (Karras 2012 section 4). Full
// __threadfence()s per level instead measured slower (docs/performance.md, GPU LBVH round 3).
#pragma once

#include <cuda/atomic>

#include "core/layout.h"

namespace bvhforge::cuda {

struct DeviceFitSync {
    __device__ uint32_t arrive(uint32_t* counter) {
        ::cuda::atomic_ref<uint32_t, ::cuda::thread_scope_device> visits(*counter);
        return visits.fetch_add(1u, ::cuda::memory_order_acq_rel);
    }
    __device__ BvhNode load(const BvhNode& n) {
        const float4* p = reinterpret_cast<const float4*>(&n);
        const float4 a = __ldcg(p);
        const float4 b = __ldcg(p + 1);
        BvhNode out;
        out.bounds = Aabb{{a.x, a.y, a.z}, {a.w, b.x, b.y}};
        out.a = __float_as_uint(b.z);
        out.b = __float_as_uint(b.w);
        return out;
    }
    __device__ void store(BvhNode& n, Aabb box) {
        float4* p = reinterpret_cast<float4*>(&n);
        __stcg(p, make_float4(box.lo.x, box.lo.y, box.lo.z, box.hi.x));
        __stcg(reinterpret_cast<float2*>(p + 1), make_float2(box.hi.y, box.hi.z));
    }
    __device__ void store_trace(TraceNode& t, const TraceNode& v) { t = v; }
};

}  // namespace bvhforge::cuda
