// bvhforge._core: the nanobind module under the Python package (python/bvhforge/). It binds
// bvhforge::Accel and the tools one to one; the package's Python layer picks the framework of the
// caller's arrays, allocates outputs in it and passes everything here as array arguments.
//
// An array argument is either a descriptor tuple (pointer, element type, rows, cols, row stride and
// column stride in bytes, memory kind, device id) that the Python layer builds from a PyTorch or
// CuPy array or a __cuda_array_interface__ without crossing DLPack, or any object nanobind imports
// as an ndarray (DLPack, the buffer protocol). Every call converts its arguments with the GIL held,
// then releases it while the library works.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "bvhforge/accel.h"
#include "bvhforge/instances.h"
#include "bvhforge/error.h"
#include "bvhforge/tools/camera_io.h"
#include "bvhforge/tools/image.h"
#include "bvhforge/tools/mesh_io.h"
#include "bvhforge/tools/scene.h"
#include "device_memory.h"

namespace nb = nanobind;
using namespace nb::literals;
using namespace bvhforge;

namespace {

using Descriptor = std::tuple<uintptr_t, int, uint64_t, uint32_t, int64_t, int64_t, int, int>;

/// Keeps the ndarrays a call imported alive until it returns.
using Keep = std::vector<nb::ndarray<nb::ro>>;

ScalarType scalar_type_of(const nb::dlpack::dtype& t, const char* name) {
    using nb::dlpack::dtype_code;
    const auto code = static_cast<dtype_code>(t.code);
    if (t.lanes == 1) {
        if (code == dtype_code::Float && t.bits == 32) return ScalarType::float32;
        if (code == dtype_code::Float && t.bits == 64) return ScalarType::float64;
        if (code == dtype_code::Int && t.bits == 32) return ScalarType::int32;
        if (code == dtype_code::Int && t.bits == 64) return ScalarType::int64;
        if (code == dtype_code::UInt && t.bits == 32) return ScalarType::uint32;
        if ((code == dtype_code::UInt || code == dtype_code::Bool) && t.bits == 8) return ScalarType::uint8;
    }
    throw nb::type_error((std::string(name) + ": unsupported element type (code " + std::to_string(t.code) + ", " +
                          std::to_string(t.bits) + " bits); use float32, float64, int32, int64, uint32 or uint8")
                             .c_str());
}

/// The view of an array argument (see the file comment).
MutableArrayView view_of(nb::handle obj, const char* name, Keep& keep) {
    if (nb::isinstance<nb::tuple>(obj)) {
        const auto [ptr, type, rows, cols, row_stride, col_stride, memory, device] = nb::cast<Descriptor>(obj);
        if (type < 0 || type > int(ScalarType::uint8)) throw nb::type_error((std::string(name) + ": bad element type code").c_str());
        return MutableArrayView(reinterpret_cast<void*>(ptr), ScalarType(type), rows, cols, row_stride, col_stride,
                                memory ? MemoryKind::cuda : MemoryKind::host, device);
    }
    nb::ndarray<nb::ro> a;
    if (!nb::try_cast(obj, a)) {
        throw nb::type_error((std::string(name) + ": expected an array (NumPy, PyTorch, CuPy, JAX, or any object with "
                                                  "__dlpack__ or __cuda_array_interface__), got " +
                              nb::cast<std::string>(nb::str(obj.type())))
                                 .c_str());
    }
    if (a.ndim() < 1 || a.ndim() > 2) {
        throw nb::value_error((std::string(name) + ": expected a 1- or 2-dimensional array, got " + std::to_string(a.ndim()) +
                               " dimensions")
                                  .c_str());
    }
    const ScalarType type = scalar_type_of(a.dtype(), name);
    const int64_t item = int64_t(a.itemsize());
    MemoryKind memory = MemoryKind::host;
    if (a.device_type() == nb::device::cuda::value || a.device_type() == nb::device::cuda_managed::value) {
        memory = MemoryKind::cuda;
    } else if (a.device_type() != nb::device::cpu::value && a.device_type() != nb::device::cuda_host::value) {
        throw nb::value_error((std::string(name) + ": arrays on this kind of device are not supported (DLPack device type " +
                               std::to_string(a.device_type()) + ")")
                                  .c_str());
    }
    const uint64_t rows = a.shape(0);
    const uint32_t cols = a.ndim() == 2 ? static_cast<uint32_t>(a.shape(1)) : 1u;
    const int64_t row_stride = a.stride(0) * item, col_stride = a.ndim() == 2 ? a.stride(1) * item : item;
    keep.push_back(a);
    return MutableArrayView(const_cast<void*>(static_cast<const void*>(a.data())), type, rows, cols, row_stride, col_stride,
                            memory, a.device_id());
}

std::optional<MutableArrayView> optional_view(nb::handle obj, const char* name, Keep& keep) {
    if (obj.is_none()) return std::nullopt;
    return view_of(obj, name, keep);
}

/// The t, prim, u and v outputs of a hit query (HitOutputs, AllHitsOutputs), each optional.
template <class Outputs>
void set_hit_fields(Outputs& out, nb::handle t, nb::handle prim, nb::handle u, nb::handle v, Keep& keep) {
    out.t = optional_view(t, "t", keep);
    out.prim = optional_view(prim, "prim", keep);
    out.u = optional_view(u, "u", keep);
    out.v = optional_view(v, "v", keep);
}

/// tmin / tmax: an array, or a number for every ray.
void interval_end(nb::handle obj, const char* name, Keep& keep, std::optional<ArrayView>& array, float& value) {
    if (nb::isinstance<nb::float_>(obj) || nb::isinstance<nb::int_>(obj)) {
        value = static_cast<float>(nb::cast<double>(obj));
        array.reset();
    } else {
        array = view_of(obj, name, keep);
    }
}

/// The rays of a query call: origins and directions arrays, tmin and tmax arrays or numbers.
RayBatch ray_batch_of(nb::handle origins, nb::handle directions, nb::handle tmin, nb::handle tmax, Keep& keep) {
    RayBatch rays;
    rays.origins = view_of(origins, "origins", keep);
    rays.directions = view_of(directions, "directions", keep);
    interval_end(tmin, "tmin", keep, rays.tmin, rays.tmin_value);
    interval_end(tmax, "tmax", keep, rays.tmax, rays.tmax_value);
    return rays;
}

BuildOptions build_options(const std::string& builder, int morton_bits, const std::string& layout, uint32_t sah_bins,
                           uint32_t max_leaf_size, const std::string& hploc_kernel, const std::string& trace_layout,
                           uint32_t treelet_rounds, float split_budget) {
    BuildOptions o;
    o.builder = parse_builder(builder);
    if (morton_bits == 30) o.morton = MortonBits::bits30;
    else if (morton_bits == 63) o.morton = MortonBits::bits63;
    else throw Error("morton_bits must be 30 or 63, got " + std::to_string(morton_bits));
    if (layout == "auto") o.morton_layout = MortonLayout::automatic;
    else if (layout == "course") o.morton_layout = MortonLayout::course;
    else if (layout == "cubic") o.morton_layout = MortonLayout::cubic;
    else throw Error("morton_layout must be auto, course or cubic, got '" + layout + "'");
    o.sah_bins = sah_bins;
    o.max_leaf_size = max_leaf_size;
    o.hploc_kernel = parse_hploc_kernel(hploc_kernel);
    o.layout = parse_trace_layout(trace_layout);
    o.treelet_rounds = treelet_rounds;
    o.split_budget = split_budget;
    return o;
}

/// A host array handed to Python as a NumPy array that owns its memory.
template <class T>
nb::ndarray<nb::numpy, T> numpy_array(std::vector<T>&& values, std::initializer_list<size_t> shape) {
    auto* owned = new std::vector<T>(std::move(values));
    nb::capsule owner(owned, [](void* p) noexcept { delete static_cast<std::vector<T>*>(p); });
    return nb::ndarray<nb::numpy, T>(owned->data(), shape, owner);
}

nb::dict phases_dict(const std::vector<Phase>& phases) {
    nb::dict d;
    for (const Phase& p : phases) d[p.name.c_str()] = p.ms;
    return d;
}

/// f() with the GIL released (the library's work needs no Python), its result kept.
template <class F>
auto without_gil(F&& f) {
    nb::gil_scoped_release release;
    return f();
}

/// The Python object behind bvhforge.Accel.
struct PyAccel {
    Accel accel;

    explicit PyAccel(const std::string& device) : accel(parse_device(device)) {}
    explicit PyAccel(Accel&& a) : accel(std::move(a)) {}

    void use_stream(uintptr_t stream) {
        if (accel.device().is_cuda()) accel.set_stream(reinterpret_cast<void*>(stream));
    }
};

/// The Python object behind bvhforge.Instances (the Python side keeps the meshes' Accels alive).
struct PyInstances {
    InstanceAccel scene;
    explicit PyInstances(const std::string& device) : scene(parse_device(device)) {}
    void use_stream(uintptr_t stream) {
        if (scene.device().is_cuda()) scene.set_stream(reinterpret_cast<void*>(stream));
    }
};

nb::tuple overlap_tuple(OverlapResult&& r) {
    std::vector<uint32_t> flat(2 * r.pairs.size());
    for (size_t k = 0; k < r.pairs.size(); ++k) {
        flat[2 * k] = r.pairs[k].a;
        flat[2 * k + 1] = r.pairs[k].b;
    }
    const size_t n = r.pairs.size();
    return nb::make_tuple(numpy_array(std::move(flat), {n, 2}), r.total, r.complete, phases_dict(r.phases));
}

OverlapOptions overlap_options(float margin, std::optional<uint64_t> max_pairs, bool skip_shared_vertex) {
    OverlapOptions o;
    o.margin = margin;
    if (max_pairs) o.max_pairs = *max_pairs;
    o.skip_shared_vertex = skip_shared_vertex;
    return o;
}

}  // namespace

NB_MODULE(_core, m) {
    m.doc() = "bvhforge's compiled core (use the bvhforge package, not this module)";

    // Errors: bvhforge::Error is bvhforge.Error (a ValueError), OutOfMemory also a MemoryError,
    // WriteError also an OSError.
    static PyObject* error_type = PyErr_NewExceptionWithDoc(
        "bvhforge.Error", "Bad input or a failure the caller can act on; the message names the argument and element.",
        PyExc_ValueError, nullptr);
    static PyObject* oom_type = PyErr_NewExceptionWithDoc(
        "bvhforge.OutOfMemoryError", "Host or GPU memory ran out; the object that raised it stays usable.",
        nb::make_tuple(nb::handle(error_type), nb::handle(PyExc_MemoryError)).ptr(), nullptr);
    static PyObject* write_type = PyErr_NewExceptionWithDoc(
        "bvhforge.WriteError", "An output file could not be written; the message names the file and the reason. No "
        "partial file is left behind.",
        nb::make_tuple(nb::handle(error_type), nb::handle(PyExc_OSError)).ptr(), nullptr);
    m.attr("Error") = nb::handle(error_type);
    m.attr("OutOfMemoryError") = nb::handle(oom_type);
    m.attr("WriteError") = nb::handle(write_type);
    nb::register_exception_translator([](const std::exception_ptr& p, void*) {
        try {
            std::rethrow_exception(p);
        } catch (const OutOfMemory& e) {
            PyErr_SetString(oom_type, e.what());
        } catch (const WriteError& e) {
            PyErr_SetString(write_type, e.what());
        } catch (const Error& e) {
            PyErr_SetString(error_type, e.what());
        }
    });

    m.def("cuda_available", [] {
        std::string why;
        const bool ok = cuda_available(&why);
        return std::make_pair(ok, why);
    });
    m.def("cuda_device_count", &cuda_device_count);
    m.def("device_description", [](const std::string& device) { return device_description(parse_device(device)); });
    m.def("has_cuda_backend", [] {
#if defined(BVHF_HAVE_CUDA)
        return true;
#else
        return false;
#endif
    });

    nb::class_<PyAccel>(m, "Accel")
        .def(nb::init<const std::string&>(), "device"_a)
        .def_prop_ro("device", [](const PyAccel& a) { return to_string(a.accel.device()); })
        .def_prop_ro("built", [](const PyAccel& a) { return a.accel.built(); })
        .def_prop_ro("num_triangles", [](const PyAccel& a) { return a.accel.num_triangles(); })
        .def_prop_ro("num_vertices", [](const PyAccel& a) { return a.accel.num_vertices(); })
        .def_prop_ro("memory_bytes", [](const PyAccel& a) { return a.accel.memory_bytes(); })
        .def_prop_ro("trace_bytes", [](const PyAccel& a) { return a.accel.trace_bytes(); })
        .def_prop_ro("builder", [](const PyAccel& a) { return std::string(builder_name(a.accel.build_options().builder)); })
        .def_prop_ro("layout", [](const PyAccel& a) { return std::string(trace_layout_name(a.accel.trace_layout())); })
        .def(
            "build",
            [](PyAccel& self, nb::handle vertices, nb::handle indices, const std::string& builder, int morton_bits,
               const std::string& layout, uint32_t sah_bins, uint32_t max_leaf_size, const std::string& hploc_kernel,
               const std::string& trace_layout, uint32_t treelet_rounds, float split_budget, uintptr_t stream) {
                Keep keep;
                GeometryView g;
                g.vertices = view_of(vertices, "vertices", keep);
                if (!indices.is_none()) g.indices = ArrayView(view_of(indices, "indices", keep));
                const BuildOptions o = build_options(builder, morton_bits, layout, sah_bins, max_leaf_size, hploc_kernel, trace_layout,
                                                     treelet_rounds, split_budget);
                nb::gil_scoped_release release;
                self.use_stream(stream);
                self.accel.build(g, o);
            },
            "vertices"_a, "indices"_a.none(), "builder"_a, "morton_bits"_a, "morton_layout"_a, "sah_bins"_a,
            "max_leaf_size"_a, "hploc_kernel"_a, "layout"_a, "treelet_rounds"_a, "split_budget"_a, "stream"_a)
        .def(
            "build_boxes",
            [](PyAccel& self, nb::handle boxes, const std::string& builder, int morton_bits, const std::string& layout,
               uint32_t sah_bins, uint32_t max_leaf_size, const std::string& hploc_kernel, const std::string& trace_layout,
               uint32_t treelet_rounds, float split_budget, uintptr_t stream) {
                Keep keep;
                const ArrayView b = view_of(boxes, "boxes", keep);
                const BuildOptions o = build_options(builder, morton_bits, layout, sah_bins, max_leaf_size, hploc_kernel, trace_layout,
                                                     treelet_rounds, split_budget);
                nb::gil_scoped_release release;
                self.use_stream(stream);
                self.accel.build_boxes(b, o);
            },
            "boxes"_a, "builder"_a, "morton_bits"_a, "morton_layout"_a, "sah_bins"_a, "max_leaf_size"_a, "hploc_kernel"_a,
            "layout"_a, "treelet_rounds"_a, "split_budget"_a, "stream"_a)
        .def(
            "rebuild",
            [](PyAccel& self, nb::handle vertices, std::optional<std::string> builder, uintptr_t stream) {
                Keep keep;
                std::optional<ArrayView> v;
                if (!vertices.is_none()) v = ArrayView(view_of(vertices, "vertices", keep));
                BuildOptions o = self.accel.build_options();
                if (builder) o.builder = parse_builder(*builder);
                nb::gil_scoped_release release;
                self.use_stream(stream);
                if (v) self.accel.rebuild(*v, o);
                else self.accel.rebuild(o);
            },
            "vertices"_a.none(), "builder"_a.none(), "stream"_a)
        .def(
            "refit",
            [](PyAccel& self, nb::handle vertices, bool report_sah, uintptr_t stream) {
                Keep keep;
                const ArrayView v = view_of(vertices, "vertices", keep);
                nb::gil_scoped_release release;
                self.use_stream(stream);
                const RefitReport r = self.accel.refit(v, RefitOptions{report_sah});
                return std::make_pair(r.sah_cost, r.sah_cost_at_build);
            },
            "vertices"_a, "report_sah"_a, "stream"_a)
        .def(
            "all_hits",
            [](PyAccel& self, nb::handle origins, nb::handle directions, nb::handle tmin, nb::handle tmax, nb::handle count,
               nb::handle t, nb::handle prim, nb::handle u, nb::handle v, const std::string& test, bool brute_force,
               uintptr_t stream) {
                Keep keep;
                const RayBatch rays = ray_batch_of(origins, directions, tmin, tmax, keep);
                AllHitsOutputs out;
                out.count = view_of(count, "count", keep);
                set_hit_fields(out, t, prim, u, v, keep);
                const QueryOptions o{parse_triangle_test(test), brute_force};
                nb::gil_scoped_release release;
                self.use_stream(stream);
                return self.accel.all_hits(rays, out, o);
            },
            "origins"_a, "directions"_a, "tmin"_a, "tmax"_a, "count"_a, "t"_a.none(), "prim"_a.none(), "u"_a.none(),
            "v"_a.none(), "test"_a, "brute_force"_a, "stream"_a)
        .def(
            "closest_point",
            [](PyAccel& self, nb::handle points, nb::handle distance, nb::handle prim, nb::handle u, nb::handle v,
               nb::handle point, nb::handle inside, float max_distance, const std::string& sign, bool brute_force,
               uintptr_t stream) {
                Keep keep;
                const ArrayView p = view_of(points, "points", keep);
                PointOutputs out;
                out.distance = optional_view(distance, "distance", keep);
                out.prim = optional_view(prim, "prim", keep);
                out.u = optional_view(u, "u", keep);
                out.v = optional_view(v, "v", keep);
                out.point = optional_view(point, "point", keep);
                out.inside = optional_view(inside, "inside", keep);
                PointQueryOptions o;
                o.max_distance = max_distance;
                o.brute_force = brute_force;
                if (sign == "ray-parity") o.sign = DistanceSign::ray_parity;
                else if (sign == "pseudo-normal") o.sign = DistanceSign::pseudo_normal;
                else if (sign != "none") throw Error("sign must be 'none', 'ray-parity' or 'pseudo-normal', got '" + sign + "'");
                nb::gil_scoped_release release;
                self.use_stream(stream);
                self.accel.closest_point(p, out, o);
            },
            "points"_a, "distance"_a.none(), "prim"_a.none(), "u"_a.none(), "v"_a.none(), "point"_a.none(),
            "inside"_a.none(), "max_distance"_a, "sign"_a, "brute_force"_a, "stream"_a)
        .def(
            "closest_hit",
            [](PyAccel& self, nb::handle origins, nb::handle directions, nb::handle tmin, nb::handle tmax, nb::handle t,
               nb::handle prim, nb::handle u, nb::handle v, const std::string& test, bool brute_force, uintptr_t stream) {
                Keep keep;
                const RayBatch rays = ray_batch_of(origins, directions, tmin, tmax, keep);
                HitOutputs out;
                set_hit_fields(out, t, prim, u, v, keep);
                const QueryOptions o{parse_triangle_test(test), brute_force};
                nb::gil_scoped_release release;
                self.use_stream(stream);
                self.accel.closest_hit(rays, out, o);
            },
            "origins"_a, "directions"_a, "tmin"_a, "tmax"_a, "t"_a.none(), "prim"_a.none(), "u"_a.none(), "v"_a.none(),
            "test"_a, "brute_force"_a, "stream"_a)
        .def(
            "closest_hit_packed",
            [](PyAccel& self, nb::handle origins, nb::handle directions, nb::handle tmin, nb::handle tmax, nb::handle out,
               const std::string& test, bool brute_force, uintptr_t stream) {
                // `out` is one (4, N) float32 array: rows t, u, v and the ids as int32 bits, so a call
                // allocates and describes one array, not four.
                Keep keep;
                const RayBatch rays = ray_batch_of(origins, directions, tmin, tmax, keep);
                const MutableArrayView all = view_of(out, "out", keep);
                if (all.rows != 4 || all.type != ScalarType::float32) throw Error("out: expected a (4, N) float32 array");
                const auto row = [&](int k, ScalarType type) {
                    MutableArrayView r = all;
                    r.data = static_cast<char*>(all.data) + k * all.row_stride;
                    r.rows = all.cols;
                    r.cols = 1;
                    r.row_stride = all.col_stride;
                    r.type = type;
                    return r;
                };
                HitOutputs hits;
                hits.t = row(0, ScalarType::float32);
                hits.u = row(1, ScalarType::float32);
                hits.v = row(2, ScalarType::float32);
                hits.prim = row(3, ScalarType::int32);
                const QueryOptions o{parse_triangle_test(test), brute_force};
                nb::gil_scoped_release release;
                self.use_stream(stream);
                self.accel.closest_hit(rays, hits, o);
            },
            "origins"_a, "directions"_a, "tmin"_a, "tmax"_a, "out"_a, "test"_a, "brute_force"_a, "stream"_a)
        .def(
            "any_hit",
            [](PyAccel& self, nb::handle origins, nb::handle directions, nb::handle tmin, nb::handle tmax, nb::handle occluded,
               nb::handle ignore, const std::string& test, bool brute_force, uintptr_t stream) {
                Keep keep;
                const RayBatch rays = ray_batch_of(origins, directions, tmin, tmax, keep);
                const MutableArrayView occ = view_of(occluded, "occluded", keep);
                std::optional<ArrayView> skip;
                if (!ignore.is_none()) skip = ArrayView(view_of(ignore, "ignore", keep));
                const QueryOptions o{parse_triangle_test(test), brute_force};
                nb::gil_scoped_release release;
                self.use_stream(stream);
                self.accel.any_hit(rays, occ, o, skip);
            },
            "origins"_a, "directions"_a, "tmin"_a, "tmax"_a, "occluded"_a, "ignore"_a.none(), "test"_a, "brute_force"_a,
            "stream"_a)
        .def(
            "render",
            [](PyAccel& self, const Camera& camera, uint32_t ao_samples, uint32_t ao_first_sample, float ao_radius,
               const std::string& test, bool brute_force, bool denoise, uint32_t denoise_levels, nb::handle face_ids,
               nb::handle t, nb::handle ao, nb::handle normals, nb::handle ao_noisy, uintptr_t stream) {
                Keep keep;
                FrameOutputs out;
                out.face_ids = optional_view(face_ids, "face_ids", keep);
                out.t = optional_view(t, "t", keep);
                out.ao = optional_view(ao, "ao", keep);
                out.normals = optional_view(normals, "normals", keep);
                out.ao_noisy = optional_view(ao_noisy, "ao_noisy", keep);
                RenderOptions o;
                o.test = parse_triangle_test(test);
                o.ao_samples = ao_samples;
                o.ao_first_sample = ao_first_sample;
                o.ao_radius = ao_radius;
                o.brute_force = brute_force;
                o.denoise.enabled = denoise;
                o.denoise.levels = denoise_levels;
                nb::gil_scoped_release release;
                self.use_stream(stream);
                self.accel.render(camera, o, out);
            },
            "camera"_a, "ao_samples"_a, "ao_first_sample"_a, "ao_radius"_a, "test"_a, "brute_force"_a, "denoise"_a,
            "denoise_levels"_a, "face_ids"_a.none(), "t"_a.none(), "ao"_a.none(), "normals"_a.none(), "ao_noisy"_a.none(),
            "stream"_a)
        .def(
            "self_overlaps",
            [](PyAccel& self, float margin, std::optional<uint64_t> max_pairs, bool skip_shared_vertex) {
                const OverlapOptions o = overlap_options(margin, max_pairs, skip_shared_vertex);
                OverlapResult r = without_gil([&] { return self.accel.self_overlaps(o); });
                return overlap_tuple(std::move(r));
            },
            "margin"_a, "max_pairs"_a.none(), "skip_shared_vertex"_a)
        .def(
            "query_overlaps",
            [](PyAccel& self, nb::handle boxes, float margin, std::optional<uint64_t> max_pairs) {
                Keep keep;
                const ArrayView b = view_of(boxes, "boxes", keep);
                const OverlapOptions o = overlap_options(margin, max_pairs, false);
                OverlapResult r = without_gil([&] { return self.accel.query_overlaps(b, o); });
                return overlap_tuple(std::move(r));
            },
            "boxes"_a, "margin"_a, "max_pairs"_a.none())
        .def("sah_cost", [](PyAccel& self) {
            nb::gil_scoped_release release;
            return self.accel.sah_cost();
        })
        .def("stats", [](PyAccel& self) {
            const BvhStats s = without_gil([&] { return self.accel.stats(); });
            nb::dict d;
            d["sah_cost"] = s.sah_cost;
            d["nodes"] = s.nodes;
            d["internal_nodes"] = s.internal_nodes;
            d["leaves"] = s.leaves;
            d["max_depth"] = s.max_depth;
            d["mean_leaf_depth"] = s.mean_leaf_depth;
            d["leaf_size_histogram"] = s.leaf_size_histogram;
            d["bytes"] = s.bytes;
            return d;
        })
        .def("validate", [](PyAccel& self) {
            nb::gil_scoped_release release;
            self.accel.validate();
        })
        .def("download_tree", [](PyAccel& self) {
            BvhTree tree = without_gil([&] { return self.accel.download_tree(); });
            const size_t n = tree.nodes.size();
            std::vector<float> bounds(6 * n);
            std::vector<uint32_t> links(2 * n);
            for (size_t k = 0; k < n; ++k) {
                const Aabb& b = tree.nodes[k].bounds;
                const float v[6] = {b.lo.x, b.lo.y, b.lo.z, b.hi.x, b.hi.y, b.hi.z};
                std::memcpy(&bounds[6 * k], v, sizeof v);
                links[2 * k] = tree.nodes[k].a;
                links[2 * k + 1] = tree.nodes[k].b;
            }
            const size_t p = tree.prim_ids.size();
            return nb::make_tuple(numpy_array(std::move(bounds), {n, 6}), numpy_array(std::move(links), {n, 2}),
                                  numpy_array(std::move(tree.prim_ids), {p}), tree.depth_bound);
        })
        .def("last_phases", [](PyAccel& self) {
            const std::vector<Phase> p = without_gil([&] { return self.accel.last_phases(); });
            return phases_dict(p);
        })
        .def(
            "collapse_leaves",
            [](PyAccel& self, uint32_t max_leaf_size) {
                const std::vector<Phase> p = without_gil([&] { return self.accel.collapse_leaves(max_leaf_size); });
                return phases_dict(p);
            },
            "max_leaf_size"_a)
        .def(
            "convert_to_wide",
            [](PyAccel& self, uint32_t width) {
                const WideReport r = without_gil([&] { return self.accel.convert_to_wide(width); });
                nb::dict d;
                d["width"] = r.width;
                d["sah_cost"] = r.sah_cost;
                d["nodes"] = r.nodes;
                d["leaves"] = r.leaves;
                d["mean_children"] = r.mean_children;
                d["max_depth"] = r.max_depth;
                d["bytes"] = r.bytes;
                d["phases"] = phases_dict(r.phases);
                return d;
            },
            "width"_a)
        .def("synchronize", [](PyAccel& self) {
            nb::gil_scoped_release release;
            self.accel.synchronize();
        })
        .def("to", [](PyAccel& self, const std::string& device) {
            const Device d = parse_device(device);
            nb::gil_scoped_release release;
            return new PyAccel(self.accel.to(d));
        }, nb::rv_policy::take_ownership)
        .def("use_tree_of", [](PyAccel& self, PyAccel& other) {
            nb::gil_scoped_release release;
            self.accel.use_tree_of(other.accel);
        });

    nb::class_<PyInstances>(m, "Instances")
        .def(nb::init<const std::string&>(), "device"_a)
        .def_prop_ro("num_instances", [](const PyInstances& s) { return s.scene.num_instances(); })
        .def_prop_ro("num_meshes", [](const PyInstances& s) { return s.scene.num_meshes(); })
        .def_prop_ro("phases", [](const PyInstances& s) { return phases_dict(s.scene.phases()); })
        .def(
            "build",
            [](PyInstances& self, nb::list meshes, nb::handle mesh, nb::handle transforms, const std::string& builder,
               uintptr_t stream) {
                std::vector<const Accel*> refs;
                for (nb::handle h : meshes) refs.push_back(&nb::cast<PyAccel&>(h).accel);
                Keep keep;
                const ArrayView ids = view_of(mesh, "mesh", keep), m = view_of(transforms, "object_to_world", keep);
                BuildOptions top;
                top.builder = parse_builder(builder);
                nb::gil_scoped_release release;
                self.use_stream(stream);
                self.scene.build(refs, ids, m, top);
            },
            "meshes"_a, "mesh"_a, "transforms"_a, "builder"_a, "stream"_a)
        .def(
            "set_transforms",
            [](PyInstances& self, nb::handle transforms, uintptr_t stream) {
                Keep keep;
                const ArrayView m = view_of(transforms, "object_to_world", keep);
                nb::gil_scoped_release release;
                self.use_stream(stream);
                self.scene.set_transforms(m);
            },
            "transforms"_a, "stream"_a)
        .def(
            "closest_hit",
            [](PyInstances& self, nb::handle origins, nb::handle directions, nb::handle tmin, nb::handle tmax, nb::handle t,
               nb::handle prim, nb::handle u, nb::handle v, nb::handle instance, const std::string& test, bool brute_force,
               uintptr_t stream) {
                Keep keep;
                const RayBatch rays = ray_batch_of(origins, directions, tmin, tmax, keep);
                HitOutputs out;
                set_hit_fields(out, t, prim, u, v, keep);
                const std::optional<MutableArrayView> ids = optional_view(instance, "instance", keep);
                const QueryOptions o{parse_triangle_test(test), brute_force};
                nb::gil_scoped_release release;
                self.use_stream(stream);
                self.scene.closest_hit(rays, out, ids, o);
            },
            "origins"_a, "directions"_a, "tmin"_a, "tmax"_a, "t"_a.none(), "prim"_a.none(), "u"_a.none(), "v"_a.none(),
            "instance"_a.none(), "test"_a, "brute_force"_a, "stream"_a)
        .def(
            "any_hit",
            [](PyInstances& self, nb::handle origins, nb::handle directions, nb::handle tmin, nb::handle tmax,
               nb::handle occluded, const std::string& test, bool brute_force, uintptr_t stream) {
                Keep keep;
                const RayBatch rays = ray_batch_of(origins, directions, tmin, tmax, keep);
                const MutableArrayView occ = view_of(occluded, "occluded", keep);
                const QueryOptions o{parse_triangle_test(test), brute_force};
                nb::gil_scoped_release release;
                self.use_stream(stream);
                self.scene.any_hit(rays, occ, o);
            },
            "origins"_a, "directions"_a, "tmin"_a, "tmax"_a, "occluded"_a, "test"_a, "brute_force"_a, "stream"_a)
        .def(
            "closest_point",
            [](PyInstances& self, nb::handle points, nb::handle distance, nb::handle prim, nb::handle u, nb::handle v,
               nb::handle point, nb::handle instance, float max_distance, bool brute_force, uintptr_t stream) {
                Keep keep;
                const ArrayView p = view_of(points, "points", keep);
                PointOutputs out;
                out.distance = optional_view(distance, "distance", keep);
                out.prim = optional_view(prim, "prim", keep);
                out.u = optional_view(u, "u", keep);
                out.v = optional_view(v, "v", keep);
                out.point = optional_view(point, "point", keep);
                const std::optional<MutableArrayView> ids = optional_view(instance, "instance", keep);
                PointQueryOptions o;
                o.max_distance = max_distance;
                o.brute_force = brute_force;
                nb::gil_scoped_release release;
                self.use_stream(stream);
                self.scene.closest_point(p, out, ids, o);
            },
            "points"_a, "distance"_a.none(), "prim"_a.none(), "u"_a.none(), "v"_a.none(), "point"_a.none(),
            "instance"_a.none(), "max_distance"_a, "brute_force"_a, "stream"_a)
        .def("synchronize", [](PyInstances& self) {
            nb::gil_scoped_release release;
            self.scene.synchronize();
        });

    nb::class_<Camera>(m, "Camera")
        .def(nb::init<>())
        .def_rw("width", &Camera::width)
        .def_rw("height", &Camera::height)
        .def_rw("fx", &Camera::fx)
        .def_rw("fy", &Camera::fy)
        .def_rw("cx", &Camera::cx)
        .def_rw("cy", &Camera::cy)
        .def_prop_rw(
            "centre", [](const Camera& c) { return std::make_tuple(c.centre.x, c.centre.y, c.centre.z); },
            [](Camera& c, std::tuple<float, float, float> v) { c.centre = Vec3{std::get<0>(v), std::get<1>(v), std::get<2>(v)}; })
        .def_prop_rw(
            "rotation", [](const Camera& c) { return std::vector<float>(c.rot, c.rot + 9); },
            [](Camera& c, const std::vector<float>& r) {
                if (r.size() != 9) throw Error("rotation: 9 numbers (row by row)");
                std::memcpy(c.rot, r.data(), sizeof c.rot);
            });

    m.def("load_camera", &load_meshlab_camera, "path"_a);
    m.def("save_camera", &save_meshlab_camera, "camera"_a, "path"_a);
    m.def(
        "camera_look_at",
        [](std::tuple<float, float, float> eye, std::tuple<float, float, float> target, std::tuple<float, float, float> up,
           float fov, uint32_t width, uint32_t height) {
            LookAt look;
            look.eye = Vec3{std::get<0>(eye), std::get<1>(eye), std::get<2>(eye)};
            look.target = Vec3{std::get<0>(target), std::get<1>(target), std::get<2>(target)};
            look.up = Vec3{std::get<0>(up), std::get<1>(up), std::get<2>(up)};
            look.vfov_deg = fov;
            return camera_from_look_at(look, width, height);
        },
        "eye"_a, "target"_a, "up"_a, "fov"_a, "width"_a, "height"_a);
    m.def("primary_rays", [](const Camera& camera) {
        std::vector<Ray> rays = primary_rays(camera);
        std::vector<float> o(3 * rays.size()), d(3 * rays.size());
        for (size_t k = 0; k < rays.size(); ++k) {
            o[3 * k] = rays[k].origin.x, o[3 * k + 1] = rays[k].origin.y, o[3 * k + 2] = rays[k].origin.z;
            d[3 * k] = rays[k].dir.x, d[3 * k + 1] = rays[k].dir.y, d[3 * k + 2] = rays[k].dir.z;
        }
        const size_t n = rays.size();
        return nb::make_tuple(numpy_array(std::move(o), {n, 3}), numpy_array(std::move(d), {n, 3}));
    });
    m.def(
        "ao_rays",
        [](const Camera& camera, nb::ndarray<const int32_t, nb::ndim<1>, nb::c_contig, nb::device::cpu> face_ids,
           nb::ndarray<const float, nb::ndim<1>, nb::c_contig, nb::device::cpu> t,
           nb::ndarray<const float, nb::ndim<2>, nb::c_contig, nb::device::cpu> vertices,
           nb::ndarray<const uint32_t, nb::ndim<2>, nb::c_contig, nb::device::cpu> faces, uint32_t samples, uint32_t first_sample,
           float radius) {
            if (vertices.shape(1) != 3 || faces.shape(1) != 3) throw Error("ao_rays: vertices and faces must be (N, 3)");
            Frame frame;
            frame.width = camera.width;
            frame.height = camera.height;
            frame.face_ids.assign(face_ids.data(), face_ids.data() + face_ids.shape(0));
            frame.t.assign(t.data(), t.data() + t.shape(0));
            Mesh mesh;
            mesh.vertices.resize(vertices.shape(0));
            mesh.triangles.resize(faces.shape(0));
            std::memcpy(mesh.vertices.data(), vertices.data(), mesh.vertices.size() * sizeof(Vec3));
            std::memcpy(mesh.triangles.data(), faces.data(), mesh.triangles.size() * sizeof(TriangleIndices));
            std::vector<uint32_t> pixel;
            const std::vector<Ray> rays = ao_rays(camera, frame, mesh, samples, &pixel, first_sample, radius);
            std::vector<float> o(3 * rays.size()), d(3 * rays.size());
            for (size_t k = 0; k < rays.size(); ++k) {
                o[3 * k] = rays[k].origin.x, o[3 * k + 1] = rays[k].origin.y, o[3 * k + 2] = rays[k].origin.z;
                d[3 * k] = rays[k].dir.x, d[3 * k + 1] = rays[k].dir.y, d[3 * k + 2] = rays[k].dir.z;
            }
            const size_t n = rays.size();
            return nb::make_tuple(numpy_array(std::move(o), {n, 3}), numpy_array(std::move(d), {n, 3}),
                                  numpy_array(std::move(pixel), {n}));
        },
        "camera"_a, "face_ids"_a, "t"_a, "vertices"_a, "faces"_a, "samples"_a, "first_sample"_a, "radius"_a);

    const auto mesh_arrays = [](Mesh&& mesh) {
        std::vector<float> v(3 * mesh.vertices.size());
        std::vector<uint32_t> f(3 * mesh.triangles.size());
        std::memcpy(v.data(), mesh.vertices.data(), v.size() * sizeof(float));
        std::memcpy(f.data(), mesh.triangles.data(), f.size() * sizeof(uint32_t));
        const size_t nv = mesh.vertices.size(), nt = mesh.triangles.size();
        return nb::make_tuple(numpy_array(std::move(v), {nv, 3}), numpy_array(std::move(f), {nt, 3}));
    };
    m.def(
        "load_mesh",
        [mesh_arrays](const std::string& path, uint64_t max_decompressed_bytes) {
            LoadOptions options;
            options.max_decompressed_bytes = max_decompressed_bytes;
            Mesh mesh = without_gil([&] { return load_mesh(path, options); });
            return mesh_arrays(std::move(mesh));
        },
        "path"_a, "max_decompressed_bytes"_a = LoadOptions{}.max_decompressed_bytes);
    m.def(
        "load_mesh_scene",
        [mesh_arrays](const std::string& path, uint64_t max_decompressed_bytes) {
            LoadOptions options;
            options.max_decompressed_bytes = max_decompressed_bytes;
            MeshScene scene = without_gil([&] { return load_mesh_scene(path, options); });
            nb::list meshes;
            for (Mesh& mesh : scene.meshes) meshes.append(mesh_arrays(std::move(mesh)));
            const size_t n = scene.instances.size();
            std::vector<uint32_t> mesh_of(n);
            std::vector<double> transforms(12 * n);
            nb::list names;
            for (size_t i = 0; i < n; ++i) {
                mesh_of[i] = scene.instances[i].mesh;
                std::copy(scene.instances[i].object_to_world.begin(), scene.instances[i].object_to_world.end(), transforms.begin() + 12 * i);
                names.append(scene.instances[i].name);
            }
            return nb::make_tuple(meshes, numpy_array(std::move(mesh_of), {n}), numpy_array(std::move(transforms), {n, 3, 4}), names);
        },
        "path"_a, "max_decompressed_bytes"_a = LoadOptions{}.max_decompressed_bytes);
    m.def("gltf_supported", &gltf_supported);
    m.def("simd8_supported", &simd8_supported);
    m.def(
        "procedural_scene",
        [mesh_arrays](uint64_t triangles, uint32_t seed) {
            Scene s = without_gil([&] { return make_procedural_scene(ProceduralOptions{triangles, seed}); });
            nb::object view = nb::none();
            if (s.suggested_view) {
                const LookAt& l = *s.suggested_view;
                view = nb::make_tuple(nb::make_tuple(l.eye.x, l.eye.y, l.eye.z), nb::make_tuple(l.target.x, l.target.y, l.target.z),
                                      nb::make_tuple(l.up.x, l.up.y, l.up.z), l.vfov_deg);
            }
            nb::tuple arrays = mesh_arrays(std::move(s.mesh));
            return nb::make_tuple(arrays[0], arrays[1], view);
        },
        "triangles"_a, "seed"_a);
    m.def(
        "load_workload_scene",
        [mesh_arrays](const std::string& name, const std::string& shared_dir) {
            const WorkloadScene* ws = find_workload_scene(name);
            if (!ws) throw Error("no standard workload scene named '" + name + "'");
            Scene s = without_gil([&] { return load_workload_scene(*ws, shared_dir); });
            nb::tuple arrays = mesh_arrays(std::move(s.mesh));
            return nb::make_tuple(arrays[0], arrays[1], ws->camera.empty() ? std::string() : shared_dir + "/" + ws->camera);
        },
        "name"_a, "shared_dir"_a);
    // The images of the tools, from (H, W) host arrays: the frame's one field they read.
    using IdImage = nb::ndarray<const int32_t, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
    using AoImage = nb::ndarray<const float, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
    const auto frame_of = [](const auto& image, auto Frame::*field) {
        Frame f;
        f.height = uint32_t(image.shape(0));
        f.width = uint32_t(image.shape(1));
        (f.*field).assign(image.data(), image.data() + image.size());
        return f;
    };
    m.def(
        "denoise_ao",
        [](const Camera& camera, const IdImage& face_ids, const AoImage& t, nb::ndarray<const float, nb::ndim<3>, nb::c_contig, nb::device::cpu> normals,
           const AoImage& ao, uint32_t samples, uint32_t levels, float sigma_ao, uint32_t normal_power, float sigma_plane) {
            const size_t n = face_ids.size();
            if (t.size() != n || ao.size() != n || normals.size() != 3 * n) {
                throw Error("denoise_ao: face_ids, t and ao must be (H, W) and normals (H, W, 3) of one frame");
            }
            DenoiseOptions o;
            o.levels = levels;
            o.sigma_ao = sigma_ao;
            o.normal_power = normal_power;
            o.sigma_plane = sigma_plane;
            std::vector<float> out = without_gil([&] {
                return denoise_ao(camera, std::span<const int32_t>(face_ids.data(), n), std::span<const float>(t.data(), n),
                                  std::span<const Vec3>(reinterpret_cast<const Vec3*>(normals.data()), n),
                                  std::span<const float>(ao.data(), n), samples, o);
            });
            return numpy_array(std::move(out), {size_t(face_ids.shape(0)), size_t(face_ids.shape(1))});
        },
        "camera"_a, "face_ids"_a, "t"_a, "normals"_a, "ao"_a, "samples"_a, "levels"_a, "sigma_ao"_a, "normal_power"_a,
        "sigma_plane"_a);
    m.def(
        "write_face_id_png",
        [frame_of](const IdImage& ids, const std::string& path) { write_face_id_png(frame_of(ids, &Frame::face_ids), path); },
        "face_ids"_a, "path"_a);
    m.def(
        "write_ao_png", [frame_of](const AoImage& ao, const std::string& path) { write_ao_png(frame_of(ao, &Frame::ao), path); },
        "ao"_a, "path"_a);

    bind_device_memory(m);
}
