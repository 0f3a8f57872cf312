// Helpers of the loader tests: writing PLY bodies byte by byte, gzip files, and checking errors.
#pragma once

#include <gtest/gtest.h>
#include <zlib.h>

#include <bit>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "bvhforge/error.h"
#include "bvhforge/mesh.h"
#include "bvhforge/tools/mesh_io.h"
#include "support/test_support.h"

namespace bvhf_test::io {

/// Appends binary values in a chosen byte order.
class ByteWriter {
public:
    explicit ByteWriter(bool big_endian) : big_(big_endian) {}

    template <class T>
    ByteWriter& put(T value) {
        unsigned char raw[sizeof(T)];
        std::memcpy(raw, &value, sizeof(T));
        const bool swap = big_ != (std::endian::native == std::endian::big);
        for (size_t i = 0; i < sizeof(T); ++i) bytes_ += static_cast<char>(raw[swap ? sizeof(T) - 1 - i : i]);
        return *this;
    }
    const std::string& bytes() const { return bytes_; }

private:
    bool big_;
    std::string bytes_;
};

/// Writes `bytes` gzip-compressed through zlib's gzopen/gzwrite.
inline void write_gzip_file(const std::string& path, const std::string& bytes) {
    gzFile f = gzopen(path.c_str(), "wb9");
    ASSERT_NE(f, nullptr) << path;
    ASSERT_EQ(gzwrite(f, bytes.data(), static_cast<unsigned>(bytes.size())), static_cast<int>(bytes.size()));
    ASSERT_EQ(gzclose(f), Z_OK);
}

/// The bytes of a file, for cutting gzip files short.
inline std::string read_raw(const std::string& path) {
    std::string out;
    if (FILE* f = std::fopen(path.c_str(), "rb")) {
        char buf[65536];
        size_t n;
        while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) out.append(buf, n);
        std::fclose(f);
    }
    return out;
}

/// Expects load_mesh(path, options) to throw bvhforge::Error whose message holds the path and
/// every part. Set BVHF_PRINT_ERRORS=1 to see the messages.
inline void expect_load_error_with(const std::string& path, const bvhforge::LoadOptions& options,
                                   const std::vector<std::string>& parts) {
    try {
        const bvhforge::Mesh mesh = bvhforge::load_mesh(path, options);
        ADD_FAILURE() << "no error loading " << path << " (" << mesh.vertices.size() << " vertices, "
                      << mesh.triangles.size() << " triangles)";
    } catch (const bvhforge::Error& e) {
        const std::string message = e.what();
        if (std::getenv("BVHF_PRINT_ERRORS")) std::printf("  error: %s\n", message.c_str());
        EXPECT_NE(message.find(path), std::string::npos) << "message lacks the path: " << message;
        for (const std::string& part : parts) {
            EXPECT_NE(message.find(part), std::string::npos) << "message lacks '" << part << "': " << message;
        }
    }
}

/// expect_load_error_with the default options.
inline void expect_load_error(const std::string& path, const std::vector<std::string>& parts) {
    expect_load_error_with(path, bvhforge::LoadOptions{}, parts);
}

inline bool operator==(const bvhforge::Vec3& a, const bvhforge::Vec3& b) {
    return a.x == b.x && a.y == b.y && a.z == b.z;
}
inline bool operator==(const bvhforge::TriangleIndices& a, const bvhforge::TriangleIndices& b) {
    return a.v0 == b.v0 && a.v1 == b.v1 && a.v2 == b.v2;
}

/// Checks a loaded mesh against the exact expected arrays, naming the first difference.
inline void expect_mesh(const bvhforge::Mesh& mesh, const std::vector<bvhforge::Vec3>& vertices,
                        const std::vector<bvhforge::TriangleIndices>& triangles) {
    ASSERT_EQ(mesh.vertices.size(), vertices.size());
    for (size_t i = 0; i < vertices.size(); ++i) {
        EXPECT_TRUE(mesh.vertices[i] == vertices[i])
            << "vertex " << i << ": got (" << mesh.vertices[i].x << ", " << mesh.vertices[i].y << ", "
            << mesh.vertices[i].z << "), expected (" << vertices[i].x << ", " << vertices[i].y << ", "
            << vertices[i].z << ")";
    }
    ASSERT_EQ(mesh.triangles.size(), triangles.size());
    for (size_t i = 0; i < triangles.size(); ++i) {
        EXPECT_TRUE(mesh.triangles[i] == triangles[i])
            << "triangle " << i << ": got (" << mesh.triangles[i].v0 << ", " << mesh.triangles[i].v1 << ", "
            << mesh.triangles[i].v2 << "), expected (" << triangles[i].v0 << ", " << triangles[i].v1 << ", "
            << triangles[i].v2 << ")";
    }
}

}  // namespace bvhf_test::io
