// bvhforge: non-owning views of the caller's arrays, in host or CUDA device memory. Builds and
// queries read their inputs and write their outputs through these, so NumPy, PyTorch, CuPy and
// JAX arrays, std::vectors and arrays of structs are all used in place, whatever their strides.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <type_traits>

namespace bvhforge {

/// Element types a view may hold. Inputs accept the types each argument documents; outputs
/// likewise.
enum class ScalarType : uint8_t { float32, float64, int32, int64, uint32, uint8 };

/// Size in bytes of one element; the name as NumPy spells it ("float32").
size_t scalar_size(ScalarType type);
const char* scalar_name(ScalarType type);

template <class T>
struct ScalarTypeOf;
template <> struct ScalarTypeOf<float> { static constexpr ScalarType value = ScalarType::float32; };
template <> struct ScalarTypeOf<double> { static constexpr ScalarType value = ScalarType::float64; };
template <> struct ScalarTypeOf<int32_t> { static constexpr ScalarType value = ScalarType::int32; };
template <> struct ScalarTypeOf<int64_t> { static constexpr ScalarType value = ScalarType::int64; };
template <> struct ScalarTypeOf<uint32_t> { static constexpr ScalarType value = ScalarType::uint32; };
template <> struct ScalarTypeOf<uint8_t> { static constexpr ScalarType value = ScalarType::uint8; };
template <> struct ScalarTypeOf<bool> { static constexpr ScalarType value = ScalarType::uint8; };

/// Which memory a view's pointer addresses.
enum class MemoryKind : uint8_t { host, cuda };

/// A two-dimensional strided array: `rows` rows of `cols` elements (cols = 1 for a vector), element
/// (r, c) at (char*)data + r * row_stride + c * col_stride. Strides are in bytes and may be
/// anything aligned to the element size (a column of an array of structs, a transposed array).
template <class Pointer>
struct BasicArrayView {
    Pointer data = nullptr;
    ScalarType type = ScalarType::float32;
    MemoryKind memory = MemoryKind::host;
    int device_id = 0;  ///< the CUDA device of `data` when memory == cuda
    uint64_t rows = 0;
    uint32_t cols = 1;
    int64_t row_stride = 0;
    int64_t col_stride = 0;

    BasicArrayView() = default;
    BasicArrayView(Pointer data_, ScalarType type_, uint64_t rows_, uint32_t cols_, int64_t row_stride_,
                   int64_t col_stride_, MemoryKind memory_ = MemoryKind::host, int device_id_ = 0)
        : data(data_), type(type_), memory(memory_), device_id(device_id_), rows(rows_), cols(cols_),
          row_stride(row_stride_), col_stride(col_stride_) {}
    /// A mutable view converts to a read-only one.
    template <class Other, class = std::enable_if_t<std::is_convertible_v<Other, Pointer> && !std::is_same_v<Other, Pointer>>>
    BasicArrayView(const BasicArrayView<Other>& o)
        : BasicArrayView(o.data, o.type, o.rows, o.cols, o.row_stride, o.col_stride, o.memory, o.device_id) {}

    /// True when the rows are packed one after another with no gaps (row-major, C order).
    bool dense() const {
        const int64_t e = static_cast<int64_t>(scalar_size(type));
        return (cols == 1 || col_stride == e) && (rows <= 1 || row_stride == e * cols);
    }
};

/// Read-only inputs and writable outputs.
using ArrayView = BasicArrayView<const void*>;
using MutableArrayView = BasicArrayView<void*>;

/// A dense row-major array of rows x cols elements of T in host memory.
template <class T>
ArrayView host_view(const T* data, uint64_t rows, uint32_t cols = 1) {
    return ArrayView(data, ScalarTypeOf<T>::value, rows, cols, int64_t(sizeof(T)) * cols, int64_t(sizeof(T)));
}
template <class T>
MutableArrayView host_view(T* data, uint64_t rows, uint32_t cols = 1) {
    return MutableArrayView(data, ScalarTypeOf<T>::value, rows, cols, int64_t(sizeof(T)) * cols, int64_t(sizeof(T)));
}
/// The same in CUDA device memory of device `device_id`.
template <class T>
ArrayView cuda_view(const T* data, uint64_t rows, uint32_t cols = 1, int device_id = 0) {
    return ArrayView(data, ScalarTypeOf<T>::value, rows, cols, int64_t(sizeof(T)) * cols, int64_t(sizeof(T)),
                     MemoryKind::cuda, device_id);
}
template <class T>
MutableArrayView cuda_view(T* data, uint64_t rows, uint32_t cols = 1, int device_id = 0) {
    return MutableArrayView(data, ScalarTypeOf<T>::value, rows, cols, int64_t(sizeof(T)) * cols, int64_t(sizeof(T)),
                            MemoryKind::cuda, device_id);
}
/// `cols` consecutive members of type T starting at `first`, one group per struct of
/// `struct_bytes` bytes: e.g. the origins of an array of Ray, field_view(&rays[0].origin.x, n, 3,
/// sizeof(Ray)).
template <class T>
ArrayView field_view(const T* first, uint64_t rows, uint32_t cols, size_t struct_bytes,
                     MemoryKind memory = MemoryKind::host, int device_id = 0) {
    return ArrayView(first, ScalarTypeOf<T>::value, rows, cols, int64_t(struct_bytes), int64_t(sizeof(T)), memory,
                     device_id);
}
template <class T>
MutableArrayView field_view(T* first, uint64_t rows, uint32_t cols, size_t struct_bytes,
                            MemoryKind memory = MemoryKind::host, int device_id = 0) {
    return MutableArrayView(first, ScalarTypeOf<T>::value, rows, cols, int64_t(struct_bytes), int64_t(sizeof(T)),
                            memory, device_id);
}

}  // namespace bvhforge
