// Views as the per-element code reads them, and the messages for bad geometry.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "accel/backend.h"
#include "bvhforge/error.h"
#include "bvhforge/view.h"
#include "core/ingest.h"

namespace bvhforge {

size_t scalar_size(ScalarType type) {
    switch (type) {
        case ScalarType::float32: return 4;
        case ScalarType::float64: return 8;
        case ScalarType::int32: return 4;
        case ScalarType::int64: return 8;
        case ScalarType::uint32: return 4;
        case ScalarType::uint8: return 1;
    }
    return 1;
}

const char* scalar_name(ScalarType type) {
    switch (type) {
        case ScalarType::float32: return "float32";
        case ScalarType::float64: return "float64";
        case ScalarType::int32: return "int32";
        case ScalarType::int64: return "int64";
        case ScalarType::uint32: return "uint32";
        case ScalarType::uint8: return "uint8";
    }
    return "?";
}

namespace detail {

core::Strided strided(const ArrayView& v) {
    return core::Strided{static_cast<const char*>(v.data), v.row_stride, v.col_stride, v.type};
}
core::Strided strided(const std::optional<ArrayView>& v) { return v ? strided(*v) : core::Strided{}; }
core::StridedOut strided(const MutableArrayView& v) {
    return core::StridedOut{static_cast<char*>(v.data), v.row_stride, v.col_stride, v.type};
}
core::StridedOut strided(const std::optional<MutableArrayView>& v) { return v ? strided(*v) : core::StridedOut{}; }

core::RaySource ray_source(const RayBatch& rays) {
    return core::RaySource{strided(rays.origins), strided(rays.directions), strided(rays.tmin), strided(rays.tmax),
                           rays.tmin_value, rays.tmax_value};
}

core::HitSink hit_sink(const HitOutputs& out) {
    return core::HitSink{strided(out.t), strided(out.prim), strided(out.u), strided(out.v)};
}

core::AllHitsSink all_hits_sink(const AllHitsOutputs& out) {
    return core::AllHitsSink{strided(out.count), strided(out.t), strided(out.prim), strided(out.u), strided(out.v),
                             out.t ? out.t->cols : 0u};
}

core::SignRule sign_rule(DistanceSign sign) {
    switch (sign) {
        case DistanceSign::ray_parity: return core::SignRule::ray_parity;
        case DistanceSign::pseudo_normal: return core::SignRule::pseudo_normal;
        case DistanceSign::none: break;
    }
    return core::SignRule::none;
}

core::PointSink point_sink(const PointOutputs& out) {
    return core::PointSink{strided(out.distance), strided(out.prim), strided(out.u), strided(out.v), strided(out.point),
                           strided(out.inside)};
}

std::vector<unsigned char> gather_dense(const ArrayView& view) {
    const size_t e = scalar_size(view.type);
    std::vector<unsigned char> out(view.rows * view.cols * e);
    const auto* base = static_cast<const unsigned char*>(view.data);
    for (uint64_t r = 0; r < view.rows; ++r) {
        for (uint32_t c = 0; c < view.cols; ++c) {
            std::memcpy(&out[(r * view.cols + c) * e], base + int64_t(r) * view.row_stride + int64_t(c) * view.col_stride, e);
        }
    }
    return out;
}

std::vector<double> row_as_doubles(const ArrayView& view, uint64_t r) {
    std::vector<double> row(view.cols);
    const core::Strided s = strided(view);
    const bool real = view.type == ScalarType::float32 || view.type == ScalarType::float64;
    for (uint32_t c = 0; c < view.cols; ++c) {
        row[c] = real ? core::load_real64(s, r, c) : static_cast<double>(core::load_integer(s, r, c));
    }
    return row;
}

namespace {

std::string numbers_text(const std::vector<double>& row) {
    std::string out = "(";
    for (size_t k = 0; k < row.size(); ++k) {
        char buf[40];
        std::snprintf(buf, sizeof buf, "%s%.9g", k ? ", " : "", row[k]);
        out += buf;
    }
    return out + ")";
}

}  // namespace

std::string beyond_range_text() {
    return " is beyond the supported coordinate range of +-2^40 (1.1e12) of ray queries: float32 ray tests "
           "overflow there (builds and overlap queries take it)";
}

void throw_geometry_fault(uint64_t key, const GeometryView& geometry, uint64_t vertex_count,
                          const std::function<std::vector<double>(const ArrayView&, uint64_t)>& read_row) {
    const uint64_t e = core::fault_element(key);
    switch (core::fault_kind(key)) {
        case core::GeometryFault::vertex_not_finite: {
            const std::vector<double> row = read_row(geometry.vertices, e);
            const bool finite = std::isfinite(row[0]) && std::isfinite(row[1]) && std::isfinite(row[2]);
            throw Error("vertices: row " + std::to_string(e) + " " + numbers_text(row) +
                        (finite ? " is beyond float32's range" : " has a non-finite coordinate"));
        }
        case core::GeometryFault::index_out_of_range: {
            const std::vector<double> row = read_row(*geometry.indices, e);
            throw Error("indices: triangle " + std::to_string(e) + " " + numbers_text(row) +
                        " refers to a vertex outside 0.." + std::to_string(vertex_count - 1) + " (" +
                        std::to_string(vertex_count) + " vertices)");
        }
        default: break;
    }
    throw Error("geometry: fault " + std::to_string(key));
}

std::string geometry_note(uint64_t key, const GeometryView& geometry, uint64_t vertex_count, const RowReader& read_row) {
    if (key == core::kNoFault) return "";
    if (core::fault_kind(key) != core::GeometryFault::beyond_trace_range) {
        throw_geometry_fault(key, geometry, vertex_count, read_row);
    }
    const uint64_t e = core::fault_element(key);
    return "vertices: row " + std::to_string(e) + " " + numbers_text(read_row(geometry.vertices, e)) + beyond_range_text();
}

std::string box_note(uint64_t key, const ArrayView& boxes, const RowReader& read_row) {
    if (key == core::kNoFault) return "";
    if (core::fault_kind(key) != core::GeometryFault::beyond_trace_range) throw_box_fault(key, boxes, read_row);
    const uint64_t e = core::fault_element(key);
    return "boxes: box " + std::to_string(e) + " " + numbers_text(read_row(boxes, e)) + beyond_range_text();
}

void throw_box_fault(uint64_t key, const ArrayView& boxes,
                     const std::function<std::vector<double>(const ArrayView&, uint64_t)>& read_row) {
    const uint64_t e = core::fault_element(key);
    const std::vector<double> row = read_row(boxes, e);
    if (core::fault_kind(key) == core::GeometryFault::box_empty) {
        throw Error("boxes: box " + std::to_string(e) + " " + numbers_text(row) + " is empty (lo > hi on an axis)");
    }
    throw Error("boxes: box " + std::to_string(e) + " " + numbers_text(row) + " has a non-finite coordinate");
}

}  // namespace detail
}  // namespace bvhforge
