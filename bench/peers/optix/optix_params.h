// optix_bench: the launch parameters shared by the host (optix_bench.cpp) and the OptiX programs
// (optix_programs.cu). Plain data only: the struct is copied byte for byte to the device.
#pragma once

#include <optix_types.h>

#include <cstdint>

#include "bvhforge/camera.h"
#include "bvhforge/types.h"

namespace bvhf_optix {

/// One launch: the GAS, bvhforge's camera and geometry (triangle i = vertices[indices[i].v*], i the
/// id a face-id frame reports), and the outputs. Null outputs are not written, as bvhforge's timed
/// frames (`bvhforge bench` renders with FrameOutputs{}) write none. The camera travels as its
/// bytes: bvhforge::Camera has default member initialisers, which a __constant__ variable's type
/// may not have (no dynamic initialisation); both sides memcpy it.
struct Params {
    OptixTraversableHandle handle;
    alignas(bvhforge::Camera) unsigned char camera[sizeof(bvhforge::Camera)];
    const bvhforge::Vec3* vertices;
    const bvhforge::TriangleIndices* indices;
    uint32_t ao_samples;  ///< AO rays per hit pixel (8); the primary raygen ignores it
    int32_t* face_ids;    ///< W*H, -1 for background (may be null)
    float* t;             ///< W*H, +inf for background (may be null)
    float* ao;            ///< W*H, 1 for background (may be null; the primary raygen never writes it)
};

/// Payload word 0 after a trace that hit nothing (the miss program writes it).
inline constexpr uint32_t kMissed = 0xFFFFFFFFu;

}  // namespace bvhf_optix
