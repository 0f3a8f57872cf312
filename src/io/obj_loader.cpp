// Wavefront OBJ: only positions (`v`) and faces (`f`, and the old `fo`) matter for a BVH; every
// other statement is skipped, but only when it starts with a word, so stray bytes before a `v` or
// `f` (a byte-order mark mid-file, a NUL, a missing blank) are an error rather than a lost
// statement. Faces are fan-triangulated.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "bvhforge/error.h"
#include "io/mesh_formats.h"
#include "io/text_encoding.h"
#include "io/text_numbers.h"

namespace bvhforge::io {
namespace {

/// A face that names a vertex not yet defined (allowed if it exists by the end of the file).
struct ForwardRef {
    uint64_t line;
    uint64_t index;  ///< 1-based, as written
};

class ObjParser {
public:
    ObjParser(std::string_view text, const std::string& path) : text_(text), path_(path) {}

    Mesh parse() {
        reject_wide_encoding(text_, path_);
        LineCursor lines(skip_utf8_bom(text_), LineEnds::LfOrLoneCr);
        std::string_view line;
        std::string joined;  // a statement continued over several lines
        while (lines.next(line)) {
            line_ = lines.number();  // a continued statement is reported at its first line
            line = without_comment(line);
            if (continues(line)) {
                joined.assign(line.substr(0, line.size() - 1));
                std::string_view more;
                while (lines.next(more)) {
                    more = without_comment(more);
                    const bool again = continues(more);
                    joined += ' ';
                    joined.append(more.substr(0, more.size() - (again ? 1 : 0)));
                    if (!again) break;
                }
                line = joined;
            }
            LineTokens tokens(line);
            const std::string_view keyword = tokens.next();
            if (keyword == "v") {
                vertex(tokens);
            } else if (keyword == "f" || keyword == "fo") {
                face(tokens);
            } else if (!keyword.empty()) {
                check_skipped_keyword(keyword);
            }
        }
        check_forward_refs();
        return std::move(mesh_);
    }

private:
    [[noreturn]] void fail(const std::string& message) const { throw Error(located(path_, line_, message)); }

    /// Comments run from '#' to the end of the line; trailing blanks go too.
    static std::string_view without_comment(std::string_view line) {
        line = line.substr(0, line.find('#'));
        while (!line.empty() && is_blank(line.back())) line.remove_suffix(1);
        return line;
    }
    /// The OBJ specification continues a statement on the next line after a final backslash.
    static bool continues(std::string_view line) { return !line.empty() && line.back() == '\\'; }

    /// A statement the loader skips must start with a word (letters, digits, '_'): anything else
    /// is damage in front of a keyword, and "v1.5" or "f1" a keyword missing its blank.
    void check_skipped_keyword(std::string_view keyword) const {
        const auto is_word_char = [](char c) {
            return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
        };
        const char first = keyword[0];
        const char second = keyword.size() > 1 ? keyword[1] : ' ';
        if ((first == 'v' || first == 'f') && ((second >= '0' && second <= '9') || second == '-' || second == '+' || second == '.')) {
            fail("statement " + quoted(keyword) + ": a blank is missing after '" + std::string(1, first) + "'");
        }
        const size_t bad = static_cast<size_t>(std::find_if_not(keyword.begin(), keyword.end(), is_word_char) - keyword.begin());
        if (bad < keyword.size()) {
            const unsigned char c = static_cast<unsigned char>(keyword[bad]);
            char what[16];
            if (c < 0x20 || c >= 0x7f) {
                std::snprintf(what, sizeof what, "byte 0x%02X", c);
            } else {
                std::snprintf(what, sizeof what, "'%c'", c);
            }
            fail("statement " + quoted(keyword) + " holds " + what + " at offset " + std::to_string(bad) +
                 ": not an OBJ keyword (stray bytes before a keyword, or a non-UTF-8 file?)");
        }
        if (first >= '0' && first <= '9') fail("statement starts with a number " + quoted(keyword) + ", not a keyword");
    }

    /// `v x y z [w]`: further numbers (w, or the colours some writers append) are checked, not kept.
    void vertex(LineTokens& tokens) {
        float xyz[3];
        for (int axis = 0; axis < 3; ++axis) {
            const std::string_view token = tokens.next();
            if (token.empty()) fail("vertex has " + std::to_string(axis) + " coordinates, 3 needed");
            if (!parse_float(token, xyz[axis])) fail("malformed number " + quoted(token));
            if (!std::isfinite(xyz[axis])) {
                // "nan"/"inf" spelled out, or a number too large for a float.
                const bool spelled = token.find_first_of("nNiI") != std::string_view::npos;
                fail((spelled ? "non-finite coordinate " : "coordinate beyond float range ") + quoted(token));
            }
        }
        for (std::string_view token = tokens.next(); !token.empty(); token = tokens.next()) {
            float ignored;
            if (!parse_float(token, ignored)) fail("malformed number " + quoted(token));
        }
        if (mesh_.vertices.size() >= kMaxVertices) fail("more than 2^32 - 1 vertices");
        mesh_.vertices.push_back(Vec3{xyz[0], xyz[1], xyz[2]});
    }

    /// `f r0 r1 r2 ...` with refs i, i/t, i/t/n or i//n; fan (r0, r[k-1], r[k]).
    void face(LineTokens& tokens) {
        uint32_t first = 0, prev = 0;
        int refs = 0;
        for (std::string_view token = tokens.next(); !token.empty(); token = tokens.next()) {
            const uint32_t index = vertex_ref(token);
            if (refs >= 2) {
                if (mesh_.triangles.size() >= kMaxTriangles) fail("more than " + std::to_string(kMaxTriangles) + " triangles");
                mesh_.triangles.push_back(TriangleIndices{first, prev, index});
            }
            if (refs == 0) first = index;
            prev = index;
            if (refs < 3) ++refs;
        }
        if (refs < 3) fail("face with " + std::to_string(refs) + " vertices, at least 3 needed");
    }

    /// Resolves one face ref to a 0-based vertex index.
    uint32_t vertex_ref(std::string_view token) {
        const size_t slash = token.find('/');
        int64_t raw = 0;
        if (!parse_int(token.substr(0, slash), raw) || !valid_ref_tail(token, slash)) {
            fail("malformed vertex reference " + quoted(token));
        }
        const uint64_t defined = mesh_.vertices.size();
        if (raw == 0) fail("vertex index 0 (OBJ indices start at 1)");
        if (raw < 0) {  // relative: -1 is the last vertex defined so far
            const uint64_t back = static_cast<uint64_t>(-(raw + 1)) + 1;  // no overflow at INT64_MIN
            if (back > defined) {
                fail("relative vertex index " + std::to_string(raw) + " reaches before the first vertex (" +
                     std::to_string(defined) + " defined so far)");
            }
            return static_cast<uint32_t>(defined - back);
        }
        const uint64_t index = static_cast<uint64_t>(raw);
        if (index > kMaxVertices) fail("vertex index " + std::to_string(raw) + " out of range");
        // A vertex defined later is legal; keep only refs above all earlier ones, which is
        // enough to find the first offending line once the vertex count is known.
        if (index > defined && (forward_.empty() || index > forward_.back().index)) {
            forward_.push_back(ForwardRef{line_, index});
        }
        return static_cast<uint32_t>(index - 1);
    }

    /// The part after the position index: "", "/t", "/t/n" or "//n", t and n integers.
    static bool valid_ref_tail(std::string_view token, size_t slash) {
        if (slash == std::string_view::npos) return true;
        std::string_view rest = token.substr(slash + 1);
        const size_t slash2 = rest.find('/');
        const std::string_view tex = rest.substr(0, slash2);
        const std::string_view normal = slash2 == std::string_view::npos ? std::string_view() : rest.substr(slash2 + 1);
        int64_t ignored;
        if (!tex.empty() && !parse_int(tex, ignored)) return false;
        if (!normal.empty() && !parse_int(normal, ignored)) return false;
        return true;
    }

    void check_forward_refs() {
        for (const ForwardRef& ref : forward_) {
            if (ref.index > mesh_.vertices.size()) {
                line_ = ref.line;
                fail("vertex index " + std::to_string(ref.index) + " out of range (" +
                     std::to_string(mesh_.vertices.size()) + " vertices in the file)");
            }
        }
    }

    std::string_view text_;
    const std::string& path_;
    uint64_t line_ = 0;
    Mesh mesh_;
    std::vector<ForwardRef> forward_;
};

/// The statements of the OBJ specification (geometry, free-form, grouping, display), for guessing
/// the format of a file whose name does not say it.
bool is_obj_keyword(std::string_view word) {
    static constexpr std::string_view kKeywords[] = {
        "v",    "vt",   "vn",   "vp",   "f",    "fo",    "o",        "g",        "s",          "l",
        "p",    "mg",   "usemtl", "mtllib", "cstype", "deg", "bmat", "step",   "curv",       "curv2",
        "surf", "parm", "trim", "hole", "scrp", "sp",    "end",      "con",      "bevel",      "c_interp",
        "d_interp", "lod", "usemap", "maplib", "shadow_obj", "trace_obj", "ctech", "stech", "call", "csh"};
    for (std::string_view k : kKeywords) {
        if (word == k) return true;
    }
    return false;
}

}  // namespace

Mesh parse_obj(std::string_view text, const std::string& path) { return ObjParser(text, path).parse(); }

ObjGuess guess_obj(std::string_view text) {
    LineCursor lines(skip_utf8_bom(text), LineEnds::LfOrLoneCr);
    std::string_view line;
    while (lines.next(line)) {
        LineTokens tokens(line.substr(0, line.find('#')));
        const std::string_view keyword = tokens.next();
        if (!keyword.empty()) return is_obj_keyword(keyword) ? ObjGuess::Obj : ObjGuess::NotObj;  // the first statement decides
    }
    return ObjGuess::Undecided;
}

}  // namespace bvhforge::io
