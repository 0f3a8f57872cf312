// glTF 2.0 (.gltf with its buffers, and .glb) through tinygltf, with EXT_meshopt_compression
// decoded by meshoptimizer. tinygltf 2.7 (Debian's) parses the document and reads the buffers;
// three things it cannot do are done here:
//  - EXT_meshopt_compression's fallback buffers hold no data (the extension's spec lets them have
//    no uri), which tinygltf refuses; the JSON is rewritten first to give each a one-byte data
//    URI, and the buffer views are decoded into it afterwards at its declared size;
//  - images are never needed, so images, textures and samplers are dropped from the JSON before
//    tinygltf sees it (it would otherwise read every texture file from disk);
//  - accessors (strides, integer and normalised types of KHR_mesh_quantization, sparse
//    substitution) are read here, every range checked against its buffer view and buffer.
// The scene graph is walked from the default scene; every node with a mesh becomes an instance.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <new>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "bvhforge/error.h"
#include "io/mesh_formats.h"

#if BVHF_HAVE_GLTF
#include <meshoptimizer.h>
#include <tiny_gltf.h>

#include <nlohmann/json.hpp>
#endif

namespace bvhforge::io {

bool is_glb(std::string_view bytes) { return bytes.size() >= 4 && bytes.substr(0, 4) == "glTF"; }

#if !BVHF_HAVE_GLTF

MeshScene parse_gltf(std::string_view, const std::string& path, const LoadOptions&) {
    throw Error(located(path, 0, "this build of bvhforge reads no glTF: it was built without tinygltf, nlohmann-json "
                                 "and meshoptimizer (scripts/install-deps.sh installs them; then reconfigure)"));
}

}  // namespace bvhforge::io

namespace bvhforge {
bool gltf_supported() { return false; }
}  // namespace bvhforge

#else

namespace {

using Json = nlohmann::json;

constexpr uint32_t kGlbMagic = 0x46546C67;      // "glTF"
constexpr uint32_t kGlbChunkJson = 0x4E4F534A;  // "JSON"
constexpr uint32_t kGlbChunkBin = 0x004E4942;   // "BIN\0"
constexpr const char* kMeshopt = "EXT_meshopt_compression";
constexpr const char* kMeshoptKhr = "KHR_meshopt_compression";  // its ratified successor, same bitstream

/// Throws Error naming the file.
[[noreturn]] void fail(const std::string& path, const std::string& message) { throw Error(located(path, 0, message)); }

uint32_t read_u32(std::string_view bytes, size_t at) {
    uint32_t v;
    std::memcpy(&v, bytes.data() + at, 4);
    return v;  // glTF is little-endian, as every machine bvhforge runs on
}

void append_u32(std::string& out, uint32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); }

/// A GLB file's JSON and (optional) BIN chunk.
struct GlbChunks {
    std::string_view json, bin;
    bool has_bin = false;
};

GlbChunks split_glb(std::string_view bytes, const std::string& path) {
    if (bytes.size() < 20) fail(path, "truncated GLB: " + std::to_string(bytes.size()) + " bytes, less than its header");
    if (read_u32(bytes, 0) != kGlbMagic) fail(path, "not a GLB file (no 'glTF' magic)");
    if (read_u32(bytes, 4) != 2) fail(path, "GLB version " + std::to_string(read_u32(bytes, 4)) + "; only glTF 2.0 is read");
    const uint64_t length = read_u32(bytes, 8);
    if (length > bytes.size())
        fail(path, "truncated GLB: the header says " + std::to_string(length) + " bytes, the file has " +
                       std::to_string(bytes.size()));
    GlbChunks chunks;
    size_t at = 12;
    for (int index = 0; at + 8 <= length; ++index) {
        const uint64_t size = read_u32(bytes, at), type = read_u32(bytes, at + 4);
        if (at + 8 + size > length)
            fail(path, "truncated GLB: chunk " + std::to_string(index) + " of " + std::to_string(size) +
                           " bytes runs past the end of the file");
        const std::string_view data = bytes.substr(at + 8, size);
        if (index == 0) {
            if (type != kGlbChunkJson) fail(path, "GLB: the first chunk is not JSON");
            chunks.json = data;
        } else if (index == 1 && type == kGlbChunkBin) {
            chunks.bin = data;
            chunks.has_bin = true;
        }
        at += 8 + size;
    }
    if (chunks.json.empty()) fail(path, "GLB: no JSON chunk");
    return chunks;
}

/// A GLB file holding `json` and, when given, `bin` (both padded to 4 bytes as the spec asks).
std::string join_glb(const std::string& json, const GlbChunks& chunks) {
    std::string padded_json = json;
    while (padded_json.size() % 4) padded_json += ' ';
    std::string bin(chunks.bin);
    while (bin.size() % 4) bin += '\0';
    std::string out;
    append_u32(out, kGlbMagic);
    append_u32(out, 2);
    append_u32(out, static_cast<uint32_t>(12 + 8 + padded_json.size() + (chunks.has_bin ? 8 + bin.size() : 0)));
    append_u32(out, static_cast<uint32_t>(padded_json.size()));
    append_u32(out, kGlbChunkJson);
    out += padded_json;
    if (chunks.has_bin) {
        append_u32(out, static_cast<uint32_t>(bin.size()));
        append_u32(out, kGlbChunkBin);
        out += bin;
    }
    return out;
}

/// The glTF object `key` of a meshopt extension, or nullptr.
const Json* meshopt_extension(const Json& object) {
    if (!object.is_object() || !object.contains("extensions") || !object["extensions"].is_object()) return nullptr;
    const Json& ext = object["extensions"];
    if (ext.contains(kMeshopt)) return &ext[kMeshopt];
    if (ext.contains(kMeshoptKhr)) return &ext[kMeshoptKhr];
    return nullptr;
}

/// Extensions that change geometry and are not read here; a file requiring one is refused rather
/// than loaded wrong.
constexpr std::string_view kUnreadGeometryExtensions[] = {"KHR_draco_mesh_compression", "EXT_mesh_gpu_instancing"};

/// Rewrites the document for tinygltf (see the file comment) and returns the declared sizes of
/// the fallback buffers, indexed by buffer (0 for the others).
std::vector<uint64_t> prepare_document(Json& doc, const std::string& path) {
    if (!doc.is_object()) fail(path, "glTF: the document is not a JSON object");
    if (doc.contains("extensionsRequired") && doc["extensionsRequired"].is_array()) {
        for (const Json& name : doc["extensionsRequired"]) {
            if (!name.is_string()) continue;
            const std::string n = name.get<std::string>();
            for (std::string_view unread : kUnreadGeometryExtensions)
                if (n == unread) fail(path, "glTF: the file requires " + n + ", which bvhforge does not read");
        }
    }
    for (const char* key : {"images", "textures", "samplers"}) doc.erase(key);
    // Materials name textures by index; with the textures gone, drop the materials' references too
    // (tinygltf does not check them, but a dangling index is no document to hand on).
    doc.erase("materials");
    if (doc.contains("meshes") && doc["meshes"].is_array())
        for (Json& mesh : doc["meshes"])
            if (mesh.is_object() && mesh.contains("primitives") && mesh["primitives"].is_array())
                for (Json& primitive : mesh["primitives"])
                    if (primitive.is_object()) primitive.erase("material");
    std::vector<uint64_t> fallback_sizes;
    if (doc.contains("buffers") && doc["buffers"].is_array()) {
        Json& buffers = doc["buffers"];
        fallback_sizes.assign(buffers.size(), 0);
        for (size_t i = 0; i < buffers.size(); ++i) {
            Json& buffer = buffers[i];
            const Json* ext = meshopt_extension(buffer);
            if (!ext || !ext->is_object() || !ext->value("fallback", false)) continue;
            const Json& length = buffer.contains("byteLength") ? buffer["byteLength"] : Json();
            if (!length.is_number_unsigned() || length.get<uint64_t>() == 0)
                fail(path, "glTF buffer " + std::to_string(i) + ": a meshopt fallback buffer without a byteLength");
            fallback_sizes[i] = length.get<uint64_t>();
            buffer["uri"] = "data:application/octet-stream;base64,AA==";  // one byte; filled when decoded
            buffer["byteLength"] = 1;
        }
    }
    return fallback_sizes;
}

bool no_images(tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int, void*) {
    return true;
}

uint64_t number_of(const tinygltf::Value& object, const char* key, uint64_t otherwise, const std::string& path,
                   const std::string& what) {
    if (!object.Has(key)) return otherwise;
    const tinygltf::Value& v = object.Get(key);
    if (!v.IsNumber() && !v.IsInt()) fail(path, what + ": '" + key + "' is not a number");
    const double d = v.GetNumberAsDouble();
    if (!(d >= 0) || d > 9.0e15 || d != std::floor(d)) fail(path, what + ": '" + key + "' is not a count or offset");
    return static_cast<uint64_t>(d);
}

/// Decodes every EXT_meshopt_compression buffer view into its buffer (the fallback buffers are
/// first grown to their declared sizes).
void decode_meshopt(tinygltf::Model& model, const std::vector<uint64_t>& fallback_sizes, const std::string& path,
                    uint64_t max_bytes) {
    uint64_t total = 0;
    for (uint64_t size : fallback_sizes) total += size;
    if (total > max_bytes)
        fail(path, "glTF: the meshopt fallback buffers declare " + std::to_string(total) + " bytes, beyond the limit of " +
                       std::to_string(max_bytes) + " (LoadOptions::max_decompressed_bytes)");
    for (size_t i = 0; i < fallback_sizes.size() && i < model.buffers.size(); ++i)
        if (fallback_sizes[i]) model.buffers[i].data.assign(fallback_sizes[i], 0);
    std::vector<unsigned char> decoded;
    for (size_t v = 0; v < model.bufferViews.size(); ++v) {
        const tinygltf::BufferView& view = model.bufferViews[v];
        auto found = view.extensions.find(kMeshopt);
        if (found == view.extensions.end()) found = view.extensions.find(kMeshoptKhr);
        if (found == view.extensions.end()) continue;
        const std::string what = "glTF buffer view " + std::to_string(v) + " (" + found->first + ")";
        const tinygltf::Value& ext = found->second;
        const uint64_t source = number_of(ext, "buffer", UINT64_MAX, path, what);
        const uint64_t offset = number_of(ext, "byteOffset", 0, path, what);
        const uint64_t length = number_of(ext, "byteLength", UINT64_MAX, path, what);
        const uint64_t stride = number_of(ext, "byteStride", 0, path, what);
        const uint64_t count = number_of(ext, "count", UINT64_MAX, path, what);
        const std::string mode = ext.Has("mode") ? ext.Get("mode").Get<std::string>() : "";
        const std::string filter = ext.Has("filter") ? ext.Get("filter").Get<std::string>() : "NONE";
        if (source >= model.buffers.size()) fail(path, what + ": no source buffer");
        if (length == UINT64_MAX || count == UINT64_MAX) fail(path, what + ": byteLength or count missing");
        const std::vector<unsigned char>& src = model.buffers[source].data;
        if (offset > src.size() || length > src.size() - offset)
            fail(path, what + ": the compressed bytes [" + std::to_string(offset) + ", +" + std::to_string(length) +
                           ") lie beyond buffer " + std::to_string(source) + " (" + std::to_string(src.size()) + " bytes)");
        const bool attributes = mode == "ATTRIBUTES";
        if (!attributes && mode != "TRIANGLES" && mode != "INDICES") fail(path, what + ": unknown mode '" + mode + "'");
        if (attributes ? (stride == 0 || stride % 4 || stride > 256) : (stride != 2 && stride != 4))
            fail(path, what + ": byteStride " + std::to_string(stride) + " is not allowed in mode " + mode);
        if (mode == "TRIANGLES" && count % 3 != 0)
            fail(path, what + ": " + std::to_string(count) + " indices in mode TRIANGLES, not a multiple of 3");
        if (!attributes && filter != "NONE") fail(path, what + ": filter " + filter + " in mode " + mode + " (ATTRIBUTES only)");
        if (view.buffer < 0 || static_cast<size_t>(view.buffer) >= model.buffers.size()) fail(path, what + ": no buffer");
        std::vector<unsigned char>& dst = model.buffers[view.buffer].data;
        const uint64_t size = count * stride;
        if (count > (uint64_t(1) << 32) || view.byteOffset > dst.size() || size > dst.size() - view.byteOffset ||
            size > view.byteLength)
            fail(path, what + ": " + std::to_string(count) + " elements of " + std::to_string(stride) +
                           " bytes do not fit the buffer view");
        decoded.assign(size, 0);
        int rc = 0;
        const unsigned char* bytes = src.data() + offset;
        if (attributes) rc = meshopt_decodeVertexBuffer(decoded.data(), count, stride, bytes, length);
        else if (mode == "TRIANGLES") rc = meshopt_decodeIndexBuffer(decoded.data(), count, stride, bytes, length);
        else rc = meshopt_decodeIndexSequence(decoded.data(), count, stride, bytes, length);
        if (rc != 0) fail(path, what + ": corrupt compressed data (meshoptimizer error " + std::to_string(rc) + ")");
        if (filter == "OCTAHEDRAL" || filter == "QUATERNION") {
            if (stride != 4 && stride != 8) fail(path, what + ": filter " + filter + " needs a stride of 4 or 8");
            if (filter == "QUATERNION" && stride != 8) fail(path, what + ": filter QUATERNION needs a stride of 8");
            if (filter == "OCTAHEDRAL") meshopt_decodeFilterOct(decoded.data(), count, stride);
            else meshopt_decodeFilterQuat(decoded.data(), count, stride);
        } else if (filter == "EXPONENTIAL") {
            meshopt_decodeFilterExp(decoded.data(), count, stride);
        } else if (filter != "NONE") {
            fail(path, what + ": unknown filter '" + filter + "'");
        }
        std::memcpy(dst.data() + view.byteOffset, decoded.data(), size);
    }
}

/// Component values of accessor `index` as doubles (normalised integers mapped as the spec says),
/// `components` per element, with sparse substitution applied.
std::vector<double> read_accessor(const tinygltf::Model& model, int index, int components, const std::string& path,
                                  const std::string& what, uint64_t max_bytes) {
    if (index < 0 || static_cast<size_t>(index) >= model.accessors.size())
        fail(path, what + ": accessor " + std::to_string(index) + " does not exist");
    const tinygltf::Accessor& a = model.accessors[index];
    const std::string name = what + ", accessor " + std::to_string(index);
    if (tinygltf::GetNumComponentsInType(a.type) != components)
        fail(path, name + ": " + std::to_string(tinygltf::GetNumComponentsInType(a.type)) +
                       " components per element where " + std::to_string(components) + " are needed");
    const int component_size = tinygltf::GetComponentSizeInBytes(a.componentType);
    if (component_size <= 0) fail(path, name + ": unknown component type " + std::to_string(a.componentType));
    const uint64_t count = a.count, element_size = uint64_t(component_size) * components;
    if (count > (uint64_t(1) << 32)) fail(path, name + ": count " + std::to_string(count) + " is too large");

    auto decode = [&](const unsigned char* p) -> double {
        switch (a.componentType) {
            case TINYGLTF_COMPONENT_TYPE_FLOAT: { float f; std::memcpy(&f, p, 4); return f; }
            case TINYGLTF_COMPONENT_TYPE_DOUBLE: { double d; std::memcpy(&d, p, 8); return d; }
            case TINYGLTF_COMPONENT_TYPE_BYTE: { const double c = static_cast<int8_t>(*p); return a.normalized ? std::max(c / 127.0, -1.0) : c; }
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: { const double c = *p; return a.normalized ? c / 255.0 : c; }
            case TINYGLTF_COMPONENT_TYPE_SHORT: { int16_t c; std::memcpy(&c, p, 2); return a.normalized ? std::max(c / 32767.0, -1.0) : c; }
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { uint16_t c; std::memcpy(&c, p, 2); return a.normalized ? c / 65535.0 : c; }
            case TINYGLTF_COMPONENT_TYPE_INT: { int32_t c; std::memcpy(&c, p, 4); return c; }
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: { uint32_t c; std::memcpy(&c, p, 4); return c; }
        }
        return 0;
    };
    // The bytes of buffer view `view_index` from `offset`, holding `n` elements `stride` apart
    // (the view's byteStride, or with `packed`, as sparse data is, the element size).
    auto view_bytes = [&](int view_index, int64_t offset, uint64_t n, uint64_t elem, bool packed, uint64_t* stride,
                          const std::string& whose) -> const unsigned char* {
        if (view_index < 0 || static_cast<size_t>(view_index) >= model.bufferViews.size())
            fail(path, whose + ": buffer view " + std::to_string(view_index) + " does not exist");
        const tinygltf::BufferView& view = model.bufferViews[view_index];
        if (view.buffer < 0 || static_cast<size_t>(view.buffer) >= model.buffers.size())
            fail(path, whose + ": buffer view " + std::to_string(view_index) + " names no buffer");
        const std::vector<unsigned char>& data = model.buffers[view.buffer].data;
        *stride = view.byteStride && !packed ? view.byteStride : elem;
        const uint64_t length = view.byteLength;
        // Every step checked on its own, so no sum or product can wrap around.
        const bool fits = offset >= 0 && view.byteOffset <= data.size() && length <= data.size() - view.byteOffset &&
                          (n == 0 || (elem <= length && uint64_t(offset) <= length - elem &&
                                      (n - 1) <= (length - elem - uint64_t(offset)) / *stride));
        if (!fits)
            fail(path, whose + ": " + std::to_string(n) + " elements of " + std::to_string(elem) + " bytes at offset " +
                           std::to_string(offset) + " run past buffer view " + std::to_string(view_index) + " (" +
                           std::to_string(length) + " bytes) or its buffer");
        return data.data() + view.byteOffset + offset;
    };

    // Without a view the elements are zeros (then sparse): bounded by the load limit, as the
    // inflated size of a compressed file is.
    if (a.bufferView < 0 && count * element_size > max_bytes)
        fail(path, name + ": " + std::to_string(count) + " elements without a buffer view exceed the limit of " +
                       std::to_string(max_bytes) + " bytes (LoadOptions::max_decompressed_bytes)");
    std::vector<double> values(count * components, 0.0);
    if (a.bufferView >= 0) {
        uint64_t stride = 0;
        const unsigned char* base = view_bytes(a.bufferView, static_cast<int64_t>(a.byteOffset), count, element_size, false,
                                               &stride, name);
        for (uint64_t i = 0; i < count; ++i)
            for (int c = 0; c < components; ++c) values[i * components + c] = decode(base + i * stride + uint64_t(c) * component_size);
    }
    if (a.sparse.isSparse) {
        const uint64_t n = static_cast<uint64_t>(std::max(a.sparse.count, 0));
        const int index_size = tinygltf::GetComponentSizeInBytes(a.sparse.indices.componentType);
        if (index_size != 1 && index_size != 2 && index_size != 4) fail(path, name + ": sparse indices of an unknown type");
        uint64_t index_stride = 0, value_stride = 0;
        const unsigned char* idx = view_bytes(a.sparse.indices.bufferView, a.sparse.indices.byteOffset, n, index_size, true,
                                              &index_stride, name + " (sparse indices)");
        const unsigned char* val = view_bytes(a.sparse.values.bufferView, a.sparse.values.byteOffset, n, element_size, true,
                                              &value_stride, name + " (sparse values)");
        for (uint64_t k = 0; k < n; ++k) {
            uint32_t target = 0;
            std::memcpy(&target, idx + k * index_size, index_size);  // little-endian, as read_u32
            if (target >= count)
                fail(path, name + ": sparse index " + std::to_string(target) + " is beyond its " + std::to_string(count) + " elements");
            for (int c = 0; c < components; ++c)
                values[target * uint64_t(components) + c] = decode(val + k * element_size + uint64_t(c) * component_size);
        }
    }
    return values;
}

/// The triangle primitives of one glTF mesh as one Mesh (vertices of each primitive appended).
Mesh read_mesh(const tinygltf::Model& model, size_t mesh_index, const std::string& path, uint64_t max_bytes) {
    Mesh mesh;
    const tinygltf::Mesh& source = model.meshes[mesh_index];
    for (size_t p = 0; p < source.primitives.size(); ++p) {
        const tinygltf::Primitive& primitive = source.primitives[p];
        const std::string what = "glTF mesh " + std::to_string(mesh_index) + " primitive " + std::to_string(p);
        const int mode = primitive.mode < 0 ? TINYGLTF_MODE_TRIANGLES : primitive.mode;
        if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP && mode != TINYGLTF_MODE_TRIANGLE_FAN)
            continue;  // points and lines bound no triangles
        const auto position = primitive.attributes.find("POSITION");
        if (position == primitive.attributes.end()) continue;  // the spec lets a primitive have none
        const std::vector<double> xyz = read_accessor(model, position->second, 3, path, what + " POSITION", max_bytes);
        const uint64_t vertex_count = xyz.size() / 3;
        std::vector<uint64_t> order;
        if (primitive.indices >= 0) {
            const int type = primitive.indices < static_cast<int>(model.accessors.size())
                                 ? model.accessors[primitive.indices].componentType : -1;
            if (type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
                type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT && type != -1)
                fail(path, what + ": indices of component type " + std::to_string(type) + " (unsigned integers only)");
            const std::vector<double> indices = read_accessor(model, primitive.indices, 1, path, what + " indices", max_bytes);
            order.resize(indices.size());
            for (size_t i = 0; i < indices.size(); ++i) {
                order[i] = static_cast<uint64_t>(indices[i]);
                if (order[i] >= vertex_count)
                    fail(path, what + ": index " + std::to_string(i) + " is " + std::to_string(order[i]) + ", beyond its " +
                                   std::to_string(vertex_count) + " vertices");
            }
        } else {
            order.resize(vertex_count);
            for (uint64_t i = 0; i < vertex_count; ++i) order[i] = i;
        }
        const uint64_t base = mesh.vertices.size();
        if (base + vertex_count > kMaxVertices) fail(path, what + ": more than 2^32-1 vertices in one mesh");
        for (uint64_t v = 0; v < vertex_count; ++v) {
            const double x = xyz[3 * v], y = xyz[3 * v + 1], z = xyz[3 * v + 2];
            if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z) || std::fabs(x) > 3.4e38 ||
                std::fabs(y) > 3.4e38 || std::fabs(z) > 3.4e38)
                fail(path, what + ": vertex " + std::to_string(v) + " is not finite");
            mesh.vertices.push_back({static_cast<float>(x), static_cast<float>(y), static_cast<float>(z)});
        }
        auto add = [&](uint64_t a, uint64_t b, uint64_t c) {
            mesh.triangles.push_back({static_cast<uint32_t>(base + a), static_cast<uint32_t>(base + b),
                                      static_cast<uint32_t>(base + c)});
        };
        const uint64_t n = order.size();
        if (mode == TINYGLTF_MODE_TRIANGLES) {
            for (uint64_t i = 0; i + 2 < n; i += 3) add(order[i], order[i + 1], order[i + 2]);
        } else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {  // glTF 2.0 spec 3.7.2.1: odd triangles swap
            for (uint64_t i = 0; i + 2 < n; ++i) add(order[i], order[i + 1 + i % 2], order[i + 2 - i % 2]);
        } else {
            for (uint64_t i = 1; i + 1 < n; ++i) add(order[i], order[i + 1], order[0]);
        }
    }
    return mesh;
}

using Affine = std::array<double, 12>;  // row-major 3x4

Affine multiply(const Affine& a, const Affine& b) {
    Affine r{};
    for (int row = 0; row < 3; ++row) {
        for (int col = 0; col < 4; ++col) {
            double s = col == 3 ? a[row * 4 + 3] : 0.0;
            for (int k = 0; k < 3; ++k) s += a[row * 4 + k] * b[k * 4 + col];
            r[row * 4 + col] = s;
        }
    }
    return r;
}

/// A node's local transform: its matrix (column-major, as glTF stores it) or T * R * S.
Affine local_transform(const tinygltf::Node& node, size_t index, const std::string& path) {
    const std::string what = "glTF node " + std::to_string(index);
    Affine m{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0};
    if (node.matrix.size() == 16) {
        for (int row = 0; row < 3; ++row)
            for (int col = 0; col < 4; ++col) m[row * 4 + col] = node.matrix[col * 4 + row];
        if (node.matrix[3] != 0 || node.matrix[7] != 0 || node.matrix[11] != 0 || node.matrix[15] != 1)
            fail(path, what + ": the matrix is not affine (its last row is not 0 0 0 1)");
    } else {
        if (!node.matrix.empty()) fail(path, what + ": a matrix of " + std::to_string(node.matrix.size()) + " numbers");
        double t[3] = {0, 0, 0}, q[4] = {0, 0, 0, 1}, s[3] = {1, 1, 1};
        if (node.translation.size() == 3) std::copy(node.translation.begin(), node.translation.end(), t);
        if (node.rotation.size() == 4) std::copy(node.rotation.begin(), node.rotation.end(), q);
        if (node.scale.size() == 3) std::copy(node.scale.begin(), node.scale.end(), s);
        const double len = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        if (!(len > 0) || !std::isfinite(len)) fail(path, what + ": the rotation is not a quaternion");
        const double x = q[0] / len, y = q[1] / len, z = q[2] / len, w = q[3] / len;  // glTF: (x, y, z, w)
        const double r[9] = {1 - 2 * (y * y + z * z), 2 * (x * y - z * w),     2 * (x * z + y * w),
                             2 * (x * y + z * w),     1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
                             2 * (x * z - y * w),     2 * (y * z + x * w),     1 - 2 * (x * x + y * y)};
        for (int row = 0; row < 3; ++row) {
            for (int col = 0; col < 3; ++col) m[row * 4 + col] = r[row * 3 + col] * s[col];
            m[row * 4 + 3] = t[row];
        }
    }
    for (double v : m)
        if (!std::isfinite(v)) fail(path, what + ": the transform is not finite");
    return m;
}

MeshScene scene_of(const tinygltf::Model& model, const std::string& path, uint64_t max_bytes) {
    MeshScene scene;
    // Roots: the default scene's nodes, else the first scene's, else every node no other names.
    std::vector<int> roots;
    if (!model.scenes.empty()) {
        const size_t s = model.defaultScene >= 0 ? static_cast<size_t>(model.defaultScene) : 0;
        if (s >= model.scenes.size()) fail(path, "glTF: the default scene " + std::to_string(s) + " does not exist");
        roots = model.scenes[s].nodes;
    } else {
        std::vector<char> is_child(model.nodes.size(), 0);
        for (const tinygltf::Node& node : model.nodes)
            for (int child : node.children)
                if (child >= 0 && static_cast<size_t>(child) < model.nodes.size()) is_child[child] = 1;
        for (size_t n = 0; n < model.nodes.size(); ++n)
            if (!is_child[n]) roots.push_back(static_cast<int>(n));
    }
    // glTF 2.0 spec 3.5.1: the nodes form disjoint trees; a node reached twice (a cycle or a node
    // with two parents) is refused, which also bounds the walk by the node count.
    std::vector<char> visited(model.nodes.size(), 0);
    std::vector<int> mesh_slot(model.meshes.size(), -1);
    struct Pending {
        int node;
        Affine parent;
    };
    std::vector<Pending> stack;
    for (auto it = roots.rbegin(); it != roots.rend(); ++it) stack.push_back({*it, Affine{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0}});
    while (!stack.empty()) {
        const Pending pending = stack.back();
        stack.pop_back();
        if (pending.node < 0 || static_cast<size_t>(pending.node) >= model.nodes.size())
            fail(path, "glTF: node " + std::to_string(pending.node) + " does not exist");
        if (visited[pending.node])
            fail(path, "glTF node " + std::to_string(pending.node) + " is reached twice (a cycle, or two parents)");
        visited[pending.node] = 1;
        const tinygltf::Node& node = model.nodes[pending.node];
        const Affine world = multiply(pending.parent, local_transform(node, pending.node, path));
        if (node.mesh >= 0) {
            if (static_cast<size_t>(node.mesh) >= model.meshes.size())
                fail(path, "glTF node " + std::to_string(pending.node) + ": mesh " + std::to_string(node.mesh) + " does not exist");
            if (mesh_slot[node.mesh] < 0) {
                mesh_slot[node.mesh] = static_cast<int>(scene.meshes.size());
                scene.meshes.push_back(read_mesh(model, node.mesh, path, max_bytes));
                scene.meshes.back().name = path + "#mesh" + std::to_string(node.mesh);
            }
            scene.instances.push_back({static_cast<uint32_t>(mesh_slot[node.mesh]), world, node.name});
        }
        for (auto it = node.children.rbegin(); it != node.children.rend(); ++it) stack.push_back({*it, world});
    }
    return scene;
}

MeshScene parse_gltf_document(std::string_view bytes, const std::string& path, uint64_t max_bytes) {
    const bool binary = is_glb(bytes);
    GlbChunks chunks;
    if (binary) chunks = split_glb(bytes, path);
    Json doc;
    try {
        doc = Json::parse(binary ? chunks.json : bytes);
    } catch (const Json::exception& e) {
        fail(path, std::string("glTF: the JSON does not parse: ") + e.what());
    }
    const std::vector<uint64_t> fallback_sizes = prepare_document(doc, path);
    const std::string json = doc.dump();

    tinygltf::TinyGLTF loader;
    loader.SetImageLoader(no_images, nullptr);
    tinygltf::Model model;
    std::string error, warning;
    const size_t slash = path.find_last_of('/');
    const std::string base_dir = slash == std::string::npos ? "." : path.substr(0, slash);
    bool ok = false;
    if (binary) {
        const std::string glb = join_glb(json, chunks);
        ok = loader.LoadBinaryFromMemory(&model, &error, &warning, reinterpret_cast<const unsigned char*>(glb.data()),
                                         static_cast<unsigned>(glb.size()), base_dir);
    } else {
        ok = loader.LoadASCIIFromString(&model, &error, &warning, json.data(), static_cast<unsigned>(json.size()), base_dir);
    }
    if (!ok) {
        while (!error.empty() && (error.back() == '\n' || error.back() == ' ')) error.pop_back();
        fail(path, "glTF: " + (error.empty() ? std::string("tinygltf could not load the file") : error));
    }
    decode_meshopt(model, fallback_sizes, path, max_bytes);
    return scene_of(model, path, max_bytes);
}

}  // namespace

MeshScene parse_gltf(std::string_view bytes, const std::string& path, const LoadOptions& options) {
    try {
        return parse_gltf_document(bytes, path, options.max_decompressed_bytes);
    } catch (const Error&) {
        throw;
    } catch (const std::bad_alloc&) {
        throw;  // reported against the file by the caller
    } catch (const std::length_error&) {
        throw;
    } catch (const std::exception& e) {
        // A JSON value of the wrong type where nlohmann-json or tinygltf expected another.
        fail(path, std::string("glTF: malformed document: ") + e.what());
    }
}

}  // namespace bvhforge::io

namespace bvhforge {
bool gltf_supported() { return true; }
}  // namespace bvhforge

#endif
