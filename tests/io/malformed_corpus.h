// The malformed corpus: files that load_mesh must refuse with an Error whose message names the
// file and holds each listed part. Shared by malformed_test.cpp and the fuzzers' seed generator
// (fuzz/make_seeds.cpp), so both see the same bytes.
#pragma once

#include <functional>
#include <ostream>
#include <random>
#include <string>
#include <vector>

#include "io/ply_writer.h"

namespace bvhf_test::io {

enum class Kind { Plain, Gzip, TruncatedGzip, Directory, Missing };

struct BadFile {
    std::string name;  // test name
    std::string file;  // file name in the scratch folder
    std::function<std::string()> bytes;
    std::vector<std::string> parts;  // each must appear in the message
    Kind kind = Kind::Plain;
};

inline std::string text(const std::string& s) { return s; }

/// An ASCII PLY triangle: header lines 1-9, vertices on lines 10-12, the face on line 13.
inline const std::string kAsciiHeader =
    "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
    "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
inline const std::string kAsciiVertices = "0 0 0\n1 0 0\n0 1 0\n";

/// A binary little-endian PLY with `nv` vertices (float x y z) and `nf` triangles (uchar int).
inline std::string binary_fan(int nv, int nf, const std::string& format = "binary_little_endian") {
    PlyWriter w(format);
    w.line("element vertex " + std::to_string(nv)).line("property float x").line("property float y").line("property float z");
    w.line("element face " + std::to_string(nf)).line("property list uchar int vertex_indices");
    for (int i = 0; i < nv; ++i) w.value("float", i).value("float", i % 3).value("float", 1);
    for (int i = 0; i < nf; ++i) w.value("uchar", 3).value("int", 0).value("int", 1 + i % (nv - 2)).value("int", 2 + i % (nv - 2));
    return w.bytes();
}

inline std::string garbage(size_t n, unsigned seed) {
    std::mt19937 rng(seed);
    std::string out(n, '\0');
    for (char& c : out) c = static_cast<char>(rng() & 0xff);
    out[0] = '\x07';  // neither gzip magic nor "ply"
    return out;
}

inline std::vector<BadFile> corpus() {
    const std::string h = kAsciiHeader, v = kAsciiVertices;
    auto ascii_ply_with_faces = [](const std::string& face_lines, int faces) {
        std::string header = kAsciiHeader;
        header.replace(header.find("element face 1"), 14, "element face " + std::to_string(faces));
        return header + kAsciiVertices + face_lines;
    };
    return {
        // Empty and header-only files.
        {"EmptyPly", "empty.ply", [] { return text(""); }, {"empty file"}},
        {"EmptyObj", "empty.obj", [] { return text(""); }, {"empty file"}},
        {"HeaderOnly", "header-only.ply", [=] { return h; }, {"truncated: expected 3 vertices, file ends in vertex 0"}},
        {"PlyMagicOnly", "magic.ply", [] { return text("ply\n"); }, {":1:", "missing end_header"}},
        // Truncated bodies.
        {"TruncatedAsciiBody", "cut.ply", [=] { return ascii_ply_with_faces("3 0 1 2\n3 2 1", 2); },
         {":14:", "truncated: expected 2 faces, file ends in face 1"}},
        {"TruncatedAsciiVertices", "cut-v.ply", [=] { return h + "0 0 0\n1 0"; },
         {":11:", "truncated: expected 3 vertices, file ends in vertex 1"}},
        {"TruncatedBinaryFaces", "cut.ply", [] { const std::string b = binary_fan(4, 10); return b.substr(0, b.size() - 13 * 4 + 6); },
         {"truncated: expected 10 faces, file ends in face 6"}},
        {"TruncatedBinaryVertices", "cut-v.ply", [] { const std::string b = binary_fan(4, 10, "binary_big_endian"); return b.substr(0, b.find("end_header\n") + 11 + 12 * 2 + 5); },
         {"truncated: expected 4 vertices, file ends in vertex 2"}},
        {"TruncatedGzip", "cut.ply.gz", [] { return binary_fan(300, 500); }, {"truncated gzip stream"}, Kind::TruncatedGzip},
        // Indices.
        {"PlyIndexOutOfRange", "range.ply", [=] { return h + v + "3 0 1 5\n"; }, {":13:", "face 0: vertex index 5 out of range (3 vertices)"}},
        {"PlyBinaryIndexOutOfRange", "range-bin.ply",
         [] { std::string b = binary_fan(4000, 20); b.replace(b.size() - 13 * 8 + 5, 4, std::string("\x88\x13\0\0", 4)); return b; },
         {"face 12: vertex index 5000 out of range (4000 vertices)"}},
        {"PlyNegativeIndex", "negative.ply", [=] { return h + v + "3 0 -1 2\n"; }, {":13:", "face 0: negative vertex index -1"}},
        {"PlyBinaryNegativeIndex", "negative-bin.ply",
         [] { std::string b = binary_fan(5, 3); b.replace(b.size() - 4, 4, std::string("\xfe\xff\xff\xff", 4)); return b; },
         {"face 2: negative vertex index -2"}},
        {"PlyStripIndexOutOfRange", "strip.ply",
         [] { return text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                          "element tristrips 1\nproperty list int int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n5 0 1 2 -1 9\n"); },
         {":13:", "tristrips 0: vertex index 9 out of range (3 vertices)"}},
        {"ObjIndexZero", "zero.obj", [] { return text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n"); }, {":4:", "vertex index 0"}},
        {"ObjIndexOutOfRange", "range.obj", [] { return text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n"); },
         {":5:", "vertex index 4 out of range (3 vertices"}},
        {"ObjForwardIndexNeverDefined", "forward.obj", [] { return text("f 1 2 3\nf 1 2 9\nf 5 6 7\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 1\n"); },
         {":2:", "vertex index 9 out of range (4 vertices"}},
        {"ObjRelativeBeforeFirst", "relative.obj", [] { return text("v 0 0 0\nv 1 0 0\nf -1 -2 -3\n"); },
         {":3:", "relative vertex index -3 reaches before the first vertex"}},
        // Coordinates.
        {"PlyNan", "nan.ply", [=] { return h + "0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n"; }, {":11:", "vertex 1: non-finite coordinate"}},
        {"PlyInf", "inf.ply", [=] { return h + "0 0 0\n1 0 0\n0 -inf 0\n3 0 1 2\n"; }, {":12:", "vertex 2: non-finite coordinate"}},
        {"PlyBinaryInf", "inf-bin.ply", [] { std::string b = binary_fan(20, 3); b.replace(b.find("end_header\n") + 11 + 12 * 17 + 4, 4, std::string("\0\0\x80\x7f", 4)); return b; },
         {"vertex 17: non-finite coordinate"}},
        {"PlyDoubleBeyondFloat", "huge.ply", [] {
             PlyWriter w("binary_big_endian");
             w.line("element vertex 3").line("property double x").line("property double y").line("property double z");
             w.line("element face 1").line("property list uchar int vertex_indices");
             w.value("double", 0).value("double", 0).value("double", 1e300);
             w.value("double", 0).value("double", 0).value("double", 0).value("double", 0).value("double", 0).value("double", 0);
             w.value("uchar", 3).value("int", 0).value("int", 1).value("int", 2);
             return w.bytes(); },
         {"vertex 0: coordinate", "beyond float range"}},
        {"ObjNan", "nan.obj", [] { return text("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n"); }, {":2:", "non-finite coordinate"}},
        {"ObjInf", "inf.obj", [] { return text("v 0 0 0\nv 1 0 0\nv 0 inf 0\nf 1 2 3\n"); }, {":3:", "non-finite coordinate"}},
        {"ObjBeyondFloat", "huge.obj", [] { return text("v 1e39 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"); }, {":1:", "coordinate beyond float range '1e39'"}},
        {"ObjMalformedNumber", "number.obj", [] { return text("v 0 0 0\nv 1 0 x3\n"); }, {":2:", "malformed number 'x3'"}},
        {"ObjTwoCoordinates", "coords.obj", [] { return text("v 0 0 0\n\nv 1 0 # z is missing\n"); }, {":3:", "vertex has 2 coordinates, 3 needed"}},
        {"ObjMalformedReference", "ref.obj", [] { return text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2/x 3\n"); }, {":4:", "malformed vertex reference '2/x'"}},
        {"PlyMalformedValue", "value.ply", [=] { return h + "0 0 0\n1 zero 0\n"; }, {":11:", "vertex 1: malformed number 'zero'"}},
        {"PlyValueBeyondItsType", "uchar.ply", [=] { return h + v + "300 0 1 2\n"; }, {":13:", "face 0: value '300' out of range"}},
        // Header.
        {"UnknownPlyFormat", "format.ply", [] { return text("ply\nformat binary_middle_endian 1.0\nend_header\n"); },
         {":2:", "unknown PLY format 'binary_middle_endian'"}},
        {"UnsupportedPlyVersion", "version.ply", [] { return text("ply\nformat ascii 2.0\nend_header\n"); }, {":2:", "version '2.0'"}},
        {"NoFormatLine", "noformat.ply", [] { return text("ply\nelement vertex 3\nproperty float x\nend_header\n"); }, {":2:", "format line"}},
        {"UnknownPropertyType", "type.ply", [] { return text("ply\nformat ascii 1.0\nelement vertex 3\nproperty quad x\nend_header\n"); },
         {":4:", "unknown property type 'quad'"}},
        {"FloatListCount", "count.ply", [] { return text("ply\nformat ascii 1.0\nelement face 3\nproperty list float int vertex_indices\nend_header\n"); },
         {":4:", "'float' is not an integer type"}},
        {"MissingEndHeader", "end.ply", [] { return text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"); }, {"missing end_header"}},
        {"PropertyBeforeElement", "prop.ply", [] { return text("ply\nformat ascii 1.0\nproperty float x\nend_header\n"); },
         {":3:", "property before any element"}},
        {"BadElementCount", "element.ply", [] { return text("ply\nformat ascii 1.0\nelement vertex -3\nend_header\n"); }, {":3:", "bad count '-3'"}},
        {"UnknownHeaderKeyword", "keyword.ply", [] { return text("ply\nformat ascii 1.0\nelemnt vertex 3\nend_header\n"); },
         {":3:", "unexpected header line starting with 'elemnt'"}},
        {"MissingZ", "noz.ply", [] { return text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nend_header\n"); },
         {":3:", "element vertex has no property z"}},
        {"NoVertexElement", "novertex.ply", [] { return text("ply\nformat ascii 1.0\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n"); },
         {"no vertex element"}},
        {"FaceWithoutIndexList", "nolist.ply", [] { return text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                                              "property float z\nelement face 1\nproperty int vertex_indices\nend_header\n"); },
         {":7:", "element face has no vertex_indices list"}},
        // Faces.
        {"PlyFaceWithTwoVertices", "two.ply", [=] { return h + v + "2 0 1\n"; }, {":13:", "face 0: 2 vertex indices, at least 3 needed"}},
        {"ObjFaceWithTwoVertices", "two.obj", [] { return text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n"); }, {":4:", "face with 2 vertices"}},
        {"PlyNegativeListCount", "count.ply", [] {
             PlyWriter w("binary_little_endian");
             w.line("element vertex 3").line("property float x").line("property float y").line("property float z");
             w.line("property list char float uv");
             w.value("float", 0).value("float", 0).value("float", 0).value("char", -1);
             return w.bytes(); },
         {"vertex 0: negative list count -1"}},
        {"PlyNoTriangles", "none.ply", [] { return text("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                                                         "property float z\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n1 2 3\n"); },
         {"no triangles"}},
        {"ObjNoFaces", "none.obj", [] { return text("v 0 0 0\nv 1 0 0\n"); }, {"no triangles"}},
        // Counts.
        {"HugeCountInTinyFile", "huge.ply", [] {
             std::string b = binary_fan(3, 1);
             b.replace(b.find("element vertex 3"), 16, "element vertex 4000000000");
             return b; },
         {"truncated: expected 4000000000 vertices, file ends in vertex 4"}},  // the face bytes read as a 4th vertex
        {"HugeFaceCountInTinyFile", "huge-faces.ply", [] {
             std::string b = binary_fan(3, 1);
             b.replace(b.find("element face 1"), 14, "element face 1000000000");
             return b; },
         {"truncated: expected 1000000000 faces, file ends in face 1"}},
        {"MoreVerticesThanIndicesReach", "many.ply", [] { return text("ply\nformat ascii 1.0\nelement vertex 5000000000\nproperty float x\nend_header\n"); },
         {":3:", "more than 2^32 - 1"}},
        {"MoreFacesThanTheTriangleLimit", "many.ply", [] { return text("ply\nformat ascii 1.0\nelement face 2000000000\nend_header\n"); },
         {":3:", "more than 1073741823 triangles"}},
        // Not a mesh at all.
        {"GarbageBytes", "garbage.bin", [] { return garbage(4096, 1); }, {"unknown mesh format"}},
        {"GarbageNamedPly", "garbage.ply", [] { return garbage(4096, 2); }, {"unknown mesh format"}},
        {"GarbageAfterGzipMagic", "garbage.gz", [] { return std::string("\x1f\x8b\x08\x00", 4) + garbage(4096, 3); },
         {"corrupt gzip stream"}},
        {"TextThatIsNotObj", "notes.txt", [] { return text("# only a comment\nhello world\n"); }, {"unknown mesh format"}},
        {"Directory", "a-directory.ply", [] { return text(""); }, {"is a directory"}, Kind::Directory},
        {"MissingFile", "missing.obj", [] { return text(""); }, {"cannot open", "No such file"}, Kind::Missing},
    };
}

/// gtest prints a case by its name.
inline void PrintTo(const BadFile& c, std::ostream* os) { *os << c.name; }

}  // namespace bvhf_test::io
