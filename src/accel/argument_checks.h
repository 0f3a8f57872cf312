// The argument checks of the library's fronts (Accel, InstanceAccel): shape, element type,
// alignment and memory of every array, with messages naming the argument.
#pragma once

#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <optional>
#include <string>

#include "bvhforge/accel.h"
#include "bvhforge/error.h"

namespace bvhforge::argument_checks {

inline std::string memory_name(MemoryKind memory, int device_id) {
    return memory == MemoryKind::host ? std::string("host memory") : "CUDA memory of device " + std::to_string(device_id);
}

inline std::string shape_text(uint64_t rows, uint32_t cols) {
    return cols == 1 ? "(" + std::to_string(rows) + ")" : "(" + std::to_string(rows) + ", " + std::to_string(cols) + ")";
}

/// What an argument must be.
struct ArraySpec {
    const char* name;
    std::initializer_list<ScalarType> types;
    uint32_t cols;
};

inline std::string allowed_types(const ArraySpec& spec) {
    std::string out;
    for (ScalarType t : spec.types) out += (out.empty() ? "" : " or ") + std::string(scalar_name(t));
    return out;
}

/// Shape, type, alignment and memory; `rows` is the count the argument must have (or any when ~0).
template <class View>
void check_array(const View& v, const ArraySpec& spec, uint64_t rows, const Device& device) {
    const std::string name = spec.name;
    bool type_ok = false;
    for (ScalarType t : spec.types) type_ok = type_ok || t == v.type;
    if (!type_ok) {
        throw Error(name + ": elements of " + scalar_name(v.type) + ", expected " + allowed_types(spec));
    }
    if (v.cols != spec.cols) {
        throw Error(name + ": shape " + shape_text(v.rows, v.cols) + ", expected " +
                    (spec.cols == 1 ? std::string("(N)") : "(N, " + std::to_string(spec.cols) + ")"));
    }
    if (rows != ~0ull && v.rows != rows) {
        throw Error(name + ": " + std::to_string(v.rows) + " rows, expected " + std::to_string(rows));
    }
    if (v.rows > 0 && v.data == nullptr) throw Error(name + ": null data pointer for " + std::to_string(v.rows) + " rows");
    const uint64_t size = scalar_size(v.type);
    const auto misaligned = [&](int64_t x) { return static_cast<uint64_t>(x < 0 ? -x : x) % size != 0; };
    if (reinterpret_cast<uintptr_t>(v.data) % size != 0 || misaligned(v.row_stride) || misaligned(v.col_stride)) {
        throw Error(name + ": data or strides not aligned to its " + std::to_string(size) + "-byte elements");
    }
    if (v.memory == MemoryKind::cuda) {
        if (device.is_cpu()) {
            throw Error(name + ": in " + memory_name(v.memory, v.device_id) +
                        ", but the Accel is on the CPU (build it on that device, or copy the array to the host)");
        }
        if (v.device_id != device.id) {
            throw Error(name + ": in " + memory_name(v.memory, v.device_id) + ", but the Accel is on " + to_string(device));
        }
    }
}

template <class View>
void check_optional(const std::optional<View>& v, const ArraySpec& spec, uint64_t rows, const Device& device) {
    if (v) check_array(*v, spec, rows, device);
}

constexpr std::initializer_list<ScalarType> kReal = {ScalarType::float32, ScalarType::float64};
constexpr std::initializer_list<ScalarType> kIndex = {ScalarType::int32, ScalarType::int64, ScalarType::uint32};

inline void check_rays(const RayBatch& rays, const Device& device) {
    const uint64_t n = rays.origins.rows;
    check_array(rays.origins, {"origins", kReal, 3}, ~0ull, device);
    check_array(rays.directions, {"directions", kReal, 3}, n, device);
    check_optional(rays.tmin, {"tmin", kReal, 1}, n, device);
    check_optional(rays.tmax, {"tmax", kReal, 1}, n, device);
    if (!rays.tmin && std::isnan(rays.tmin_value)) throw Error("tmin: NaN");
    if (!rays.tmax && std::isnan(rays.tmax_value)) throw Error("tmax: NaN");
}

/// The closest-hit outputs for n rays: t, u, v real, prim an index type, each (N) where given.
inline void check_hit_outputs(const HitOutputs& out, uint64_t n, const Device& device) {
    check_optional(out.t, {"t", kReal, 1}, n, device);
    check_optional(out.u, {"u", kReal, 1}, n, device);
    check_optional(out.v, {"v", kReal, 1}, n, device);
    check_optional(out.prim, {"prim", kIndex, 1}, n, device);
}

/// A closest-point query: max_distance >= 0, points (N, 3) real, and the outputs, each (N) where
/// given (point (N, 3), inside uint8).
inline void check_point_query(const ArrayView& points, const PointOutputs& out, const PointQueryOptions& options,
                              const Device& device) {
    if (!(options.max_distance >= 0.0f)) {
        throw Error("closest_point: max_distance must be >= 0, got " + std::to_string(options.max_distance));
    }
    check_array(points, {"points", kReal, 3}, ~0ull, device);
    const uint64_t n = points.rows;
    check_optional(out.distance, {"distance", kReal, 1}, n, device);
    check_optional(out.u, {"u", kReal, 1}, n, device);
    check_optional(out.v, {"v", kReal, 1}, n, device);
    check_optional(out.prim, {"prim", kIndex, 1}, n, device);
    check_optional(out.point, {"point", kReal, 3}, n, device);
    check_optional(out.inside, {"inside", {ScalarType::uint8}, 1}, n, device);
}

}  // namespace bvhforge::argument_checks
