// Image outputs: .npy files read back byte for byte, PNGs decode to the frame, colours fixed.
#include <gtest/gtest.h>
#include <png.h>

#include <cstring>
#include <fstream>
#include <sstream>

#include "bvhforge/error.h"
#include "bvhforge/render.h"
#include "support/test_support.h"

using namespace bvhforge;

namespace {

Frame test_frame() {
    Frame f;
    f.width = 5;
    f.height = 3;
    for (int p = 0; p < 15; ++p) {
        f.face_ids.push_back(p % 4 == 0 ? -1 : p * 1000);
        f.ao.push_back(p / 14.0f);
    }
    return f;
}

std::string read_all(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

/// Splits a v1.0 .npy into its header dict and data bytes.
void parse_npy(const std::string& bytes, std::string& header, std::string& data) {
    ASSERT_GE(bytes.size(), 10u);
    ASSERT_EQ(bytes.substr(0, 6), "\x93NUMPY");
    ASSERT_EQ(bytes[6], 1);
    const size_t len = uint8_t(bytes[8]) | (uint8_t(bytes[9]) << 8);
    ASSERT_EQ((10 + len) % 64, 0u) << "data must start 64-byte aligned";
    header = bytes.substr(10, len);
    data = bytes.substr(10 + len);
}

}  // namespace

TEST(Images, NpyHoldsTheFrameExactly) {
    const Frame f = test_frame();
    const std::string dir = bvhf_test::scratch_dir("npy");
    write_face_id_npy(f, dir + "/face_ids.npy");
    write_ao_npy(f, dir + "/ao.npy");
    std::string header, data;
    parse_npy(read_all(dir + "/face_ids.npy"), header, data);
    EXPECT_NE(header.find("'descr': '<i4'"), std::string::npos) << header;
    EXPECT_NE(header.find("'shape': (3, 5)"), std::string::npos) << header;
    EXPECT_NE(header.find("'fortran_order': False"), std::string::npos) << header;
    ASSERT_EQ(data.size(), 15 * 4u);
    EXPECT_EQ(0, std::memcmp(data.data(), f.face_ids.data(), data.size()));
    parse_npy(read_all(dir + "/ao.npy"), header, data);
    EXPECT_NE(header.find("'descr': '<f4'"), std::string::npos) << header;
    ASSERT_EQ(data.size(), 15 * 4u);
    EXPECT_EQ(0, std::memcmp(data.data(), f.ao.data(), data.size()));
}

TEST(Images, PngsDecodeToTheFrame) {
    const Frame f = test_frame();
    const std::string dir = bvhf_test::scratch_dir("png");
    write_face_id_png(f, dir + "/face_ids.png");
    write_ao_png(f, dir + "/ao.png");
    for (const char* name : {"face_ids.png", "ao.png"}) {
        png_image image;
        std::memset(&image, 0, sizeof image);
        image.version = PNG_IMAGE_VERSION;
        ASSERT_TRUE(png_image_begin_read_from_file(&image, (dir + "/" + name).c_str())) << name;
        EXPECT_EQ(image.width, 5u);
        EXPECT_EQ(image.height, 3u);
        const bool rgb = std::string(name) == "face_ids.png";
        image.format = rgb ? PNG_FORMAT_RGB : PNG_FORMAT_GRAY;
        std::vector<uint8_t> pixels(PNG_IMAGE_SIZE(image));
        ASSERT_TRUE(png_image_finish_read(&image, nullptr, pixels.data(), 0, nullptr)) << name;
        for (int p = 0; p < 15; ++p) {
            if (rgb) {
                uint8_t expected[3];
                face_id_colour(f.face_ids[p], expected);
                EXPECT_EQ(0, std::memcmp(expected, &pixels[3 * p], 3)) << "pixel " << p;
            } else {
                EXPECT_EQ(pixels[p], uint8_t(f.ao[p] * 255.0f + 0.5f)) << "pixel " << p;
            }
        }
    }
}

TEST(Images, FaceColoursAreFixedAndDistinct) {
    uint8_t bg[3], a[3], b[3], again[3];
    face_id_colour(-1, bg);
    face_id_colour(0, a);
    face_id_colour(1, b);
    face_id_colour(0, again);
    EXPECT_NE(0, std::memcmp(a, b, 3));
    EXPECT_NE(0, std::memcmp(a, bg, 3));
    EXPECT_EQ(0, std::memcmp(a, again, 3));
    int distinct = 0;
    for (int id = 0; id < 1000; ++id) {
        uint8_t c[3], d[3];
        face_id_colour(id, c);
        face_id_colour(id + 1, d);
        distinct += std::memcmp(c, d, 3) != 0;
    }
    EXPECT_EQ(distinct, 1000);
}

TEST(Images, EmptyFramesAreRejected) {
    Frame f;
    EXPECT_THROW(write_ao_png(f, bvhf_test::scratch_dir("empty") + "/ao.png"), bvhforge::Error);
}
