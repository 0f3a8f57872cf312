// The test pyramid as PLY in any layout, shared by the round-trip and robustness tests.
#pragma once

#include <string>
#include <vector>

#include "bvhforge/types.h"
#include "io/ply_writer.h"

namespace bvhf_test::io {

inline const char* const kFormats[] = {"ascii", "binary_little_endian", "binary_big_endian"};

/// A square pyramid, exactly representable in float; the base is one quad.
inline const std::vector<bvhforge::Vec3> kPyramid = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0.5f, 0.5f, 1.25f}};
inline const std::vector<std::vector<int>> kPyramidFaces = {{0, 1, 2, 3}, {0, 1, 4}, {1, 2, 4}, {2, 3, 4}, {3, 0, 4}};
inline const std::vector<bvhforge::TriangleIndices> kPyramidTris = {{0, 1, 2}, {0, 2, 3}, {0, 1, 4}, {1, 2, 4}, {2, 3, 4}, {3, 0, 4}};

struct Layout {
    std::string format = "ascii";
    std::string position_type = "float";
    std::string count_type = "uchar";
    std::string index_type = "int";
    bool extras = false;  ///< extra properties before and after, and unknown elements
};

/// The pyramid as a PLY file. With extras: normals before x y z, a uv list and a colour after;
/// an edge element between vertices and faces; flags before the index list, a texcoord list and
/// a material byte after it; a material element (with a list) at the end.
inline std::string pyramid_ply(const Layout& l) {
    PlyWriter w(l.format);
    w.line("comment written by the bvhforge loader tests").line("obj_info nothing to see");
    w.line("element vertex 5");
    if (l.extras) w.line("property float nx").line("property float ny").line("property float nz");
    w.line("property " + l.position_type + " x").line("property " + l.position_type + " y");
    w.line("property " + l.position_type + " z");
    if (l.extras) w.line("property list uchar float uv").line("property uchar red");
    if (l.extras) w.line("element edge 2").line("property int vertex1").line("property int vertex2");
    w.line("element face 5");
    if (l.extras) w.line("property int flags");
    w.line("property list " + l.count_type + " " + l.index_type + (l.extras ? " vertex_index" : " vertex_indices"));
    if (l.extras) w.line("property list uchar float texcoord").line("property uchar material");
    if (l.extras) w.line("element material 1").line("property list uchar char name").line("property double shininess");

    for (const bvhforge::Vec3& v : kPyramid) {
        if (l.extras) w.value("float", 0).value("float", -0.5).value("float", 1);
        w.value(l.position_type, v.x).value(l.position_type, v.y).value(l.position_type, v.z);
        if (l.extras) w.value("uchar", 2).value("float", 0.25).value("float", 0.75).value("uchar", 200);
        w.end_item();
    }
    if (l.extras) {
        w.value("int", 0).value("int", 1).end_item();
        w.value("int", 1).value("int", 4).end_item();
    }
    for (const std::vector<int>& f : kPyramidFaces) {
        if (l.extras) w.value("int", -7);
        w.value(l.count_type, static_cast<double>(f.size()));
        for (int i : f) w.value(l.index_type, i);
        if (l.extras) {
            w.value("uchar", static_cast<double>(2 * f.size()));
            for (size_t k = 0; k < 2 * f.size(); ++k) w.value("float", 0.125 * k);
            w.value("uchar", 3);
        }
        w.end_item();
    }
    if (l.extras) w.value("uchar", 3).value("char", 'a').value("char", 'b').value("char", 'c').value("double", 0.5).end_item();
    return w.bytes();
}

}  // namespace bvhf_test::io
