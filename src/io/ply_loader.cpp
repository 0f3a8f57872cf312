// Stanford PLY, ASCII and binary of either byte order. The header is parsed into a description of
// the elements; the body is then read element by element through one of two readers (ASCII
// tokens or binary values) that share the element code. Only vertex positions, face index lists
// and triangle strips are kept; every other element and property is read past.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numeric>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include <omp.h>

#include "bvhforge/error.h"
#include "io/mesh_formats.h"
#include "io/text_encoding.h"
#include "io/text_numbers.h"

namespace bvhforge::io {
namespace {

// ---------------------------------------------------------------------------------------------
// Header

enum class PlyFormat { Ascii, BinaryLittleEndian, BinaryBigEndian };
enum class PlyType : uint8_t { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

struct TypeName {
    std::string_view name;
    PlyType type;
};
constexpr TypeName kTypeNames[] = {
    {"char", PlyType::Int8},      {"int8", PlyType::Int8},       {"uchar", PlyType::UInt8},
    {"uint8", PlyType::UInt8},    {"short", PlyType::Int16},     {"int16", PlyType::Int16},
    {"ushort", PlyType::UInt16},  {"uint16", PlyType::UInt16},   {"int", PlyType::Int32},
    {"int32", PlyType::Int32},    {"uint", PlyType::UInt32},     {"uint32", PlyType::UInt32},
    {"float", PlyType::Float32},  {"float32", PlyType::Float32}, {"double", PlyType::Float64},
    {"float64", PlyType::Float64},
};

size_t type_size(PlyType t) {
    switch (t) {
        case PlyType::Int8:
        case PlyType::UInt8: return 1;
        case PlyType::Int16:
        case PlyType::UInt16: return 2;
        case PlyType::Int32:
        case PlyType::UInt32:
        case PlyType::Float32: return 4;
        case PlyType::Float64: return 8;
    }
    return 1;
}

bool is_integer(PlyType t) { return t != PlyType::Float32 && t != PlyType::Float64; }

/// What the loader does with a property.
enum class Role : uint8_t { Skip, X, Y, Z, Indices };

struct PlyProperty {
    std::string name;
    PlyType type = PlyType::Float32;  ///< the item type of a list
    bool is_list = false;
    PlyType count_type = PlyType::UInt8;
    Role role = Role::Skip;
};

struct PlyElement {
    std::string name;
    uint64_t count = 0;
    uint64_t line = 0;  ///< header line that declared it, for messages
    std::vector<PlyProperty> properties;
};

struct PlyHeader {
    PlyFormat format = PlyFormat::Ascii;
    std::vector<PlyElement> elements;
    size_t body_offset = 0;   ///< first byte after the end_header line
    uint64_t body_line = 1;   ///< line number of that byte, for ASCII messages
    uint64_t vertex_count = 0;
    bool has_vertex_element = false;
};

/// "vertex" -> "vertices", "face" -> "faces": messages read as the header does.
std::string plural(const std::string& name) {
    if (name == "vertex") return "vertices";
    if (!name.empty() && name.back() == 's') return name;
    return name + "s";
}

class HeaderParser {
public:
    HeaderParser(std::string_view bytes, const std::string& path) : lines_(bytes), path_(path) {}

    PlyHeader parse() {
        std::string_view line;
        if (!lines_.next(line) || trim(line) != "ply") fail("not a PLY file (first line is not 'ply')");
        bool have_format = false;
        for (;;) {
            if (!lines_.next(line)) fail("missing end_header (the header runs to the end of the file)");
            // A lone CR would join two header lines into one, a comment hiding an element.
            const size_t cr = line.find('\r');
            if (cr != std::string_view::npos && cr + 1 != line.size()) {
                fail("carriage return inside a header line (PLY header lines end with LF or CR LF)");
            }
            LineTokens tokens(line);
            const std::string_view keyword = tokens.next();
            if (keyword.empty() || keyword == "comment" || keyword == "obj_info") continue;
            if (keyword == "end_header") {
                expect_end(tokens);
                break;
            }
            if (keyword == "format") {
                if (have_format) fail("second format line");
                format_line(tokens);
                have_format = true;
                continue;
            }
            if (!have_format) fail("expected a format line before " + quoted(keyword));
            if (keyword == "element") {
                element_line(tokens);
            } else if (keyword == "property") {
                property_line(tokens);
            } else {
                fail("unexpected header line starting with " + quoted(keyword));
            }
        }
        if (!have_format) fail("end_header before any format line");
        for (PlyElement& e : header_.elements) assign_roles(e);
        header_.body_offset = lines_.offset();
        header_.body_line = lines_.number() + 1;
        return std::move(header_);
    }

private:
    [[noreturn]] void fail(const std::string& message, uint64_t line = 0) const {
        throw Error(located(path_, line ? line : lines_.number(), message));
    }

    static std::string_view trim(std::string_view s) {
        while (!s.empty() && is_blank(s.back())) s.remove_suffix(1);
        while (!s.empty() && is_blank(s.front())) s.remove_prefix(1);
        return s;
    }

    void expect_end(LineTokens& tokens) {
        const std::string_view extra = tokens.next();
        if (!extra.empty()) fail("unexpected " + quoted(extra) + " at the end of the line");
    }

    void format_line(LineTokens& tokens) {
        const std::string_view name = tokens.next();
        const std::string_view version = tokens.next();
        if (name == "ascii") {
            header_.format = PlyFormat::Ascii;
        } else if (name == "binary_little_endian") {
            header_.format = PlyFormat::BinaryLittleEndian;
        } else if (name == "binary_big_endian") {
            header_.format = PlyFormat::BinaryBigEndian;
        } else {
            fail("unknown PLY format " + quoted(name));
        }
        if (version != "1.0") fail("unsupported PLY version " + quoted(version) + " (expected 1.0)");
        expect_end(tokens);
    }

    void element_line(LineTokens& tokens) {
        PlyElement e;
        e.name = std::string(tokens.next());
        const std::string_view count = tokens.next();
        int64_t n = 0;
        if (e.name.empty() || count.empty()) fail("element line needs a name and a count");
        if (!parse_int(count, n) || n < 0) fail("element " + e.name + ": bad count " + quoted(count));
        expect_end(tokens);
        for (const PlyElement& other : header_.elements) {
            if (other.name == e.name) fail("element " + e.name + " declared twice");
        }
        e.count = static_cast<uint64_t>(n);
        e.line = lines_.number();
        if (e.name == "vertex") {
            if (e.count > kMaxVertices) fail(std::to_string(e.count) + " vertices: more than 2^32 - 1");
            header_.vertex_count = e.count;
            header_.has_vertex_element = true;
        }
        if (e.name == "face" && e.count > kMaxTriangles) {
            fail(std::to_string(e.count) + " faces: more than " + std::to_string(kMaxTriangles) + " triangles");
        }
        header_.elements.push_back(std::move(e));
    }

    PlyType type_of(std::string_view name) {
        for (const TypeName& t : kTypeNames) {
            if (t.name == name) return t.type;
        }
        fail("unknown property type " + quoted(name));
    }

    void property_line(LineTokens& tokens) {
        if (header_.elements.empty()) fail("property before any element");
        PlyProperty p;
        std::string_view type = tokens.next();
        if (type == "list") {
            p.is_list = true;
            const std::string_view count_type = tokens.next();
            if (count_type.empty()) fail("property list needs a count type, an item type and a name");
            p.count_type = type_of(count_type);
            if (!is_integer(p.count_type)) fail("list count type " + quoted(count_type) + " is not an integer type");
            type = tokens.next();
        }
        if (type.empty()) fail("property line needs a type and a name");
        p.type = type_of(type);
        p.name = std::string(tokens.next());
        if (p.name.empty()) fail("property line needs a name");
        expect_end(tokens);
        PlyElement& e = header_.elements.back();
        for (const PlyProperty& other : e.properties) {
            if (other.name == p.name) fail("element " + e.name + " has two properties named " + p.name);
        }
        e.properties.push_back(std::move(p));
    }

    /// Marks the properties the loader keeps and checks they have a usable shape.
    void assign_roles(PlyElement& e) {
        if (e.name == "vertex") {
            static constexpr std::string_view kAxes[3] = {"x", "y", "z"};
            for (int axis = 0; axis < 3; ++axis) {
                auto it = std::find_if(e.properties.begin(), e.properties.end(),
                                       [&](const PlyProperty& p) { return p.name == kAxes[axis]; });
                if (it == e.properties.end()) fail("element vertex has no property " + std::string(kAxes[axis]), e.line);
                if (it->is_list) fail("vertex property " + it->name + " is a list, not a number", e.line);
                it->role = static_cast<Role>(static_cast<int>(Role::X) + axis);
            }
        } else if (e.name == "face" || e.name == "tristrips") {
            auto it = std::find_if(e.properties.begin(), e.properties.end(), [](const PlyProperty& p) {
                return p.name == "vertex_indices" || p.name == "vertex_index";
            });
            if (it == e.properties.end() || !it->is_list) {
                fail("element " + e.name + " has no vertex_indices list", e.line);
            }
            if (!is_integer(it->type)) fail(e.name + " vertex indices must have an integer type", e.line);
            it->role = Role::Indices;
        }
    }

    LineCursor lines_;
    const std::string& path_;
    PlyHeader header_;
};

// ---------------------------------------------------------------------------------------------
// Body readers. Both offer integer(type), real(type), skip(type), skip_items(type, n) and
// line(); both throw Truncated at the end of the data and BadValue for a malformed value, which
// the element loop turns into an Error naming the element.

struct Truncated {};
struct BadValue {
    std::string what;
};

class AsciiReader {
public:
    AsciiReader(std::string_view body, uint64_t first_line)
        : p_(body.data()), end_(body.data() + body.size()), line_(first_line) {}

    /// A value of an integer type (the header parser admits no other type for counts and indices).
    int64_t integer(PlyType type) {
        const std::string_view token = next();
        int64_t v = 0;
        if (!parse_int(token, v)) throw BadValue{"malformed integer " + quoted(token)};
        if (v < type_min(type) || v > type_max(type)) throw BadValue{"value " + quoted(token) + " out of range for its type"};
        return v;
    }

    double real(PlyType type) {
        if (is_integer(type)) return static_cast<double>(integer(type));
        const std::string_view token = next();
        if (type == PlyType::Float32) {  // rounds straight to float, as a binary file would hold it
            float f = 0;
            if (!parse_float(token, f)) throw BadValue{"malformed number " + quoted(token)};
            return f;
        }
        double d = 0;
        if (!parse_double(token, d)) throw BadValue{"malformed number " + quoted(token)};
        return d;
    }

    void skip(PlyType) { next(); }
    void skip_items(PlyType, uint64_t n) {
        for (uint64_t i = 0; i < n; ++i) next();  // each consumes a byte or throws: bounded
    }

    uint64_t line() const { return line_; }
    uint64_t remaining() const { return static_cast<uint64_t>(end_ - p_); }
    /// Whether only blanks are left.
    bool at_end() const { return std::all_of(p_, end_, [](char c) { return is_blank(c); }); }
    /// Fewest bytes a value can take: one character and a separator.
    static constexpr uint64_t min_bytes(PlyType) { return 2; }

private:
    std::string_view next() {
        while (p_ < end_ && (is_blank(*p_) || *p_ == '\n')) {
            if (*p_ == '\n') ++line_;
            ++p_;
        }
        if (p_ == end_) throw Truncated{};
        const char* start = p_;
        while (p_ < end_ && !is_blank(*p_) && *p_ != '\n') ++p_;
        return std::string_view(start, static_cast<size_t>(p_ - start));
    }

    static int64_t type_min(PlyType t) {
        switch (t) {
            case PlyType::Int8: return INT8_MIN;
            case PlyType::Int16: return INT16_MIN;
            case PlyType::Int32: return INT32_MIN;
            default: return 0;
        }
    }
    static int64_t type_max(PlyType t) {
        switch (t) {
            case PlyType::Int8: return INT8_MAX;
            case PlyType::UInt8: return UINT8_MAX;
            case PlyType::Int16: return INT16_MAX;
            case PlyType::UInt16: return UINT16_MAX;
            case PlyType::Int32: return INT32_MAX;
            default: return UINT32_MAX;
        }
    }

    const char* p_;
    const char* end_;
    uint64_t line_;
};

template <bool kSwap>
class BinaryReader {
public:
    explicit BinaryReader(std::string_view body)
        : p_(reinterpret_cast<const unsigned char*>(body.data())), end_(p_ + body.size()) {}

    int64_t integer(PlyType type) {
        switch (type) {
            case PlyType::Int8: return load<int8_t>();
            case PlyType::UInt8: return load<uint8_t>();
            case PlyType::Int16: return load<int16_t>();
            case PlyType::UInt16: return load<uint16_t>();
            case PlyType::Int32: return load<int32_t>();
            case PlyType::UInt32: return load<uint32_t>();
            default: throw BadValue{"a float type used as a count or index"};  // excluded by the header parser
        }
    }

    double real(PlyType type) {
        switch (type) {
            case PlyType::Float32: return std::bit_cast<float>(load<uint32_t>());
            case PlyType::Float64: return std::bit_cast<double>(load<uint64_t>());
            default: return static_cast<double>(integer(type));
        }
    }

    void skip(PlyType type) { skip_items(type, 1); }
    void skip_items(PlyType type, uint64_t n) {
        if (n > remaining() / type_size(type)) throw Truncated{};
        p_ += n * type_size(type);
    }

    uint64_t line() const { return 0; }
    uint64_t remaining() const { return static_cast<uint64_t>(end_ - p_); }
    static uint64_t min_bytes(PlyType type) { return type_size(type); }

private:
    template <class T>
    T load() {
        if (remaining() < sizeof(T)) throw Truncated{};
        using U = std::make_unsigned_t<T>;
        U bits;
        std::memcpy(&bits, p_, sizeof(U));
        p_ += sizeof(U);
        if constexpr (kSwap && sizeof(U) == 2) bits = __builtin_bswap16(bits);
        if constexpr (kSwap && sizeof(U) == 4) bits = __builtin_bswap32(bits);
        if constexpr (kSwap && sizeof(U) == 8) bits = __builtin_bswap64(bits);
        return static_cast<T>(bits);
    }

    const unsigned char* p_;
    const unsigned char* end_;
};

// ---------------------------------------------------------------------------------------------
// Elements

template <class Reader>
void skip_property(Reader& r, const PlyProperty& p) {
    if (!p.is_list) {
        r.skip(p.type);
        return;
    }
    const int64_t n = r.integer(p.count_type);
    if (n < 0) throw BadValue{"negative list count " + std::to_string(n)};
    r.skip_items(p.type, static_cast<uint64_t>(n));
}

/// A vertex index checked against the header's vertex count.
uint32_t checked_index(int64_t v, uint64_t vertex_count) {
    if (v < 0) throw BadValue{"negative vertex index " + std::to_string(v)};
    if (static_cast<uint64_t>(v) >= vertex_count) {
        throw BadValue{"vertex index " + std::to_string(v) + " out of range (" + std::to_string(vertex_count) + " vertices)"};
    }
    return static_cast<uint32_t>(v);
}

template <class Reader>
uint32_t vertex_index(Reader& r, PlyType type, uint64_t vertex_count) {
    return checked_index(r.integer(type), vertex_count);
}

void add_triangle(Mesh& mesh, uint32_t a, uint32_t b, uint32_t c) {
    if (mesh.triangles.size() >= kMaxTriangles) {
        throw BadValue{"more than " + std::to_string(kMaxTriangles) + " triangles"};
    }
    mesh.triangles.push_back(TriangleIndices{a, b, c});
}

class BodyParser {
public:
    BodyParser(const PlyHeader& header, Mesh& mesh) : header_(header), mesh_(mesh) {}

    template <class Reader>
    void vertex(Reader& r, const PlyElement& e) {
        double xyz[3] = {0, 0, 0};
        for (const PlyProperty& p : e.properties) {
            if (p.role == Role::Skip) {
                skip_property(r, p);
            } else {
                xyz[static_cast<int>(p.role) - static_cast<int>(Role::X)] = r.real(p.type);
            }
        }
        for (double c : xyz) {
            if (!std::isfinite(c)) throw BadValue{"non-finite coordinate"};
            // Beyond float range the conversion to float would be undefined behaviour.
            if (std::fabs(c) > std::numeric_limits<float>::max()) {
                char text[32];
                std::snprintf(text, sizeof text, "%g", c);
                throw BadValue{"coordinate " + std::string(text) + " beyond float range"};
            }
        }
        mesh_.vertices.push_back(Vec3{float(xyz[0]), float(xyz[1]), float(xyz[2])});
    }

    /// A polygon, fan-triangulated: (i0, i[k-1], i[k]).
    template <class Reader>
    void face(Reader& r, const PlyElement& e) {
        for (const PlyProperty& p : e.properties) {
            if (p.role != Role::Indices) {
                skip_property(r, p);
                continue;
            }
            const int64_t n = r.integer(p.count_type);
            if (n < 3) throw BadValue{std::to_string(n) + " vertex indices, at least 3 needed"};
            const uint32_t first = vertex_index(r, p.type, header_.vertex_count);
            uint32_t prev = vertex_index(r, p.type, header_.vertex_count);
            for (int64_t k = 2; k < n; ++k) {
                const uint32_t cur = vertex_index(r, p.type, header_.vertex_count);
                add_triangle(mesh_, first, prev, cur);
                prev = cur;
            }
        }
    }

    /// Triangle strips with -1 restarting a strip. Triangle k of a strip is (s[k], s[k+1], s[k+2]),
    /// odd ones flipped to (s[k+1], s[k], s[k+2]) to keep the winding; degenerate ones (a
    /// repeated index, used by strippers to turn corners) are dropped.
    template <class Reader>
    void tristrip(Reader& r, const PlyElement& e) {
        for (const PlyProperty& p : e.properties) {
            if (p.role != Role::Indices) {
                skip_property(r, p);
                continue;
            }
            const int64_t n = r.integer(p.count_type);
            if (n < 0) throw BadValue{"negative list count " + std::to_string(n)};
            uint32_t a = 0, b = 0;
            uint64_t in_strip = 0;  // indices since the last restart
            for (int64_t k = 0; k < n; ++k) {
                const int64_t raw = r.integer(p.type);
                if (raw == -1) {
                    in_strip = 0;
                    continue;
                }
                const uint32_t c = checked_index(raw, header_.vertex_count);
                if (in_strip >= 2 && a != b && b != c && a != c) {
                    const bool odd = (in_strip - 2) % 2 == 1;
                    if (odd) {
                        add_triangle(mesh_, b, a, c);
                    } else {
                        add_triangle(mesh_, a, b, c);
                    }
                }
                a = b;
                b = c;
                ++in_strip;
            }
        }
    }

    template <class Reader>
    void other(Reader& r, const PlyElement& e) {
        for (const PlyProperty& p : e.properties) skip_property(r, p);
    }

private:
    const PlyHeader& header_;
    Mesh& mesh_;
};

/// Fewest bytes one item of the element can take; a face needs its count and three indices.
template <class Reader>
uint64_t min_item_bytes(const PlyElement& e) {
    uint64_t bytes = 0;
    for (const PlyProperty& p : e.properties) {
        if (!p.is_list) {
            bytes += Reader::min_bytes(p.type);
            continue;
        }
        bytes += Reader::min_bytes(p.count_type);
        if (p.role == Role::Indices && e.name == "face") bytes += 3 * Reader::min_bytes(p.type);
    }
    return bytes;
}

/// One item of element `e`, by the element's name.
template <class Reader>
void read_item(BodyParser& parser, Reader& r, const PlyElement& e) {
    if (e.name == "vertex") {
        parser.vertex(r, e);
    } else if (e.name == "face") {
        parser.face(r, e);
    } else if (e.name == "tristrips") {
        parser.tristrip(r, e);
    } else {
        parser.other(r, e);
    }
}

template <class Reader>
void read_body(Reader& r, const PlyHeader& header, Mesh& mesh, const std::string& path) {
    BodyParser parser(header, mesh);
    for (const PlyElement& e : header.elements) {
        if (e.properties.empty()) continue;  // items of nothing take no bytes
        // Reserve only what the remaining bytes can hold: a hostile count must not allocate.
        const uint64_t fits = (r.remaining() + 1) / min_item_bytes<Reader>(e);
        const size_t reserve = static_cast<size_t>(std::min(e.count, fits));
        if (e.name == "vertex") mesh.vertices.reserve(reserve);
        if (e.name == "face") mesh.triangles.reserve(mesh.triangles.size() + reserve);
        uint64_t i = 0;
        try {
            for (; i < e.count; ++i) read_item(parser, r, e);
        } catch (const Truncated&) {
            throw Error(located(path, r.line(), "truncated: expected " + std::to_string(e.count) + " " +
                                                    plural(e.name) + ", file ends in " + e.name + " " +
                                                    std::to_string(i)));
        } catch (const BadValue& bad) {
            throw Error(located(path, r.line(), e.name + " " + std::to_string(i) + ": " + bad.what));
        }
    }
}

/// ASCII bodies at least this large are parsed by several threads (below it the threads cost more
/// than they save).
constexpr size_t kParallelAsciiBytes = size_t(1) << 22;

/// An ASCII body parsed by several threads, each taking a run of whole lines, where the body has
/// the layout nearly every writer gives it: one item per line, no blank lines before the last
/// item. The line at which each run starts is known from the newlines before it, and from that the
/// element and item each line holds. Nothing where the body breaks that layout in any way or holds
/// any error: then the serial parser reads it, which gives every message with its line.
std::optional<Mesh> parse_ascii_lines_in_parallel(std::string_view body, const PlyHeader& header) {
    const int threads = std::min<int>(omp_get_max_threads(), static_cast<int>(body.size() / (kParallelAsciiBytes / 4)));
    if (threads < 2) return std::nullopt;
    uint64_t items = 0;
    for (const PlyElement& e : header.elements) {
        if (e.properties.empty()) return std::nullopt;  // an item of nothing takes no line
        items += e.count;
    }
    if (items > body.size() / 2) return std::nullopt;  // a line takes at least two bytes
    // Runs of whole lines: run k starts after the first newline at or past k/threads of the body.
    std::vector<size_t> start(static_cast<size_t>(threads) + 1, body.size());
    start[0] = 0;
    for (int k = 1; k < threads; ++k) {
        const size_t nl = body.find('\n', body.size() / threads * k);
        start[k] = nl == std::string_view::npos ? body.size() : std::max(nl + 1, start[k - 1]);
    }
    std::vector<uint64_t> first_line(static_cast<size_t>(threads) + 1, 0);
#pragma omp parallel for num_threads(threads) schedule(static, 1)
    for (int k = 0; k < threads; ++k)
        first_line[k + 1] = static_cast<uint64_t>(std::count(body.begin() + start[k], body.begin() + start[k + 1], '\n'));
    for (int k = 0; k < threads; ++k) first_line[k + 1] += first_line[k];

    std::vector<Mesh> pieces(static_cast<size_t>(threads));
    std::vector<char> failed(static_cast<size_t>(threads), 0);
    std::vector<uint64_t> parsed(static_cast<size_t>(threads), 0);
#pragma omp parallel for num_threads(threads) schedule(static, 1)
    for (int k = 0; k < threads; ++k) {
        // The run's mesh and count are its own until it ends (neighbours in one cache line
        // would make every item a write shared between cores).
        Mesh piece;
        uint64_t count = 0;
        try {
            BodyParser parser(header, piece);
            // The element and item of this run's first line.
            uint64_t line = first_line[k], element = 0, before = 0;
            while (element < header.elements.size() && line >= before + header.elements[element].count)
                before += header.elements[element++].count;
            for (size_t at = start[k]; at < start[k + 1] && element < header.elements.size(); ++line) {
                const size_t nl = body.find('\n', at);
                const size_t end = nl == std::string_view::npos || nl > start[k + 1] ? start[k + 1] : nl;
                const std::string_view text = body.substr(at, end - at);
                AsciiReader r(text, 0);
                read_item(parser, r, header.elements[element]);
                if (!r.at_end()) throw BadValue{"more than one item on the line"};
                at = end + 1;
                ++count;
                while (element < header.elements.size() && line + 1 >= before + header.elements[element].count)
                    before += header.elements[element++].count;
            }
            pieces[k] = std::move(piece);
            parsed[k] = count;
        } catch (...) {  // an error, or a layout not one item per line: the serial parser decides
            failed[k] = 1;
        }
    }
    if (std::find(failed.begin(), failed.end(), 1) != failed.end()) return std::nullopt;
    // Every item read (the body may end before the last one).
    if (std::accumulate(parsed.begin(), parsed.end(), uint64_t(0)) != items) return std::nullopt;
    Mesh mesh;
    size_t vertices = 0, triangles = 0;
    for (const Mesh& piece : pieces) {
        vertices += piece.vertices.size();
        triangles += piece.triangles.size();
    }
    if (triangles > kMaxTriangles) return std::nullopt;
    mesh.vertices.reserve(vertices);
    mesh.triangles.reserve(triangles);
    for (const Mesh& piece : pieces) {
        mesh.vertices.insert(mesh.vertices.end(), piece.vertices.begin(), piece.vertices.end());
        mesh.triangles.insert(mesh.triangles.end(), piece.triangles.begin(), piece.triangles.end());
    }
    return mesh;
}

}  // namespace

Mesh parse_ply(std::string_view bytes, const std::string& path) {
    reject_wide_encoding(bytes, path);
    bytes = skip_utf8_bom(bytes);
    const PlyHeader header = HeaderParser(bytes, path).parse();
    if (!header.has_vertex_element) throw Error(located(path, 0, "PLY header declares no vertex element"));
    const std::string_view body = bytes.substr(header.body_offset);
    Mesh mesh;
    constexpr bool kLittleHost = std::endian::native == std::endian::little;
    switch (header.format) {
        case PlyFormat::Ascii: {
            if (body.size() >= kParallelAsciiBytes) {
                if (std::optional<Mesh> parallel = parse_ascii_lines_in_parallel(body, header)) return std::move(*parallel);
            }
            AsciiReader r(body, header.body_line);
            read_body(r, header, mesh, path);
            break;
        }
        case PlyFormat::BinaryLittleEndian: {
            BinaryReader<!kLittleHost> r(body);
            read_body(r, header, mesh, path);
            break;
        }
        case PlyFormat::BinaryBigEndian: {
            BinaryReader<kLittleHost> r(body);
            read_body(r, header, mesh, path);
            break;
        }
    }
    return mesh;
}

}  // namespace bvhforge::io
