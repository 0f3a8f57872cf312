// Frame output: PNG through libpng, raw arrays as NumPy .npy (format version 1.0).
#include <png.h>

#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "bvhforge/error.h"
#include "bvhforge/tools/image.h"

namespace bvhforge {
namespace {

void check_frame(const Frame& frame, size_t values, const char* what) {
    if (frame.width == 0 || frame.height == 0 || values != size_t(frame.width) * frame.height) {
        throw Error(std::string("frame has no ") + what + " of " + std::to_string(frame.width) + " x " +
                    std::to_string(frame.height) + " pixels");
    }
}

/// Writes 8-bit rows (channels 1 = grey, 3 = RGB) as a PNG.
void write_png(const std::string& path, uint32_t width, uint32_t height, int channels,
               const std::vector<uint8_t>& pixels) {
    std::FILE* file = std::fopen(path.c_str(), "wb");
    if (!file) throw Error(located(path, 0, "cannot open for writing"));
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
    png_infop info = png ? png_create_info_struct(png) : nullptr;
    if (!png || !info) {
        png_destroy_write_struct(&png, nullptr);
        std::fclose(file);
        throw Error(located(path, 0, "libpng could not start"));
    }
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        std::fclose(file);
        throw Error(located(path, 0, "libpng failed while writing"));
    }
    png_init_io(png, file);
    png_set_compression_level(png, 3);
    png_set_IHDR(png, info, width, height, 8, channels == 1 ? PNG_COLOR_TYPE_GRAY : PNG_COLOR_TYPE_RGB,
                 PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    for (uint32_t y = 0; y < height; ++y) {
        png_write_row(png, const_cast<png_bytep>(pixels.data() + size_t(y) * width * channels));
    }
    png_write_end(png, nullptr);
    png_destroy_write_struct(&png, &info);
    if (std::fclose(file) != 0) throw Error(located(path, 0, "error closing file"));
}

/// NumPy .npy v1.0: magic, header length, a dict padded with spaces to a multiple of 64, data.
void write_npy(const std::string& path, const char* descr, uint32_t height, uint32_t width, const void* data,
               size_t bytes) {
    std::string header = std::string("{'descr': '") + descr + "', 'fortran_order': False, 'shape': (" +
                         std::to_string(height) + ", " + std::to_string(width) + "), }";
    const size_t preamble = 10;  // magic (6) + version (2) + header length (2)
    while ((preamble + header.size() + 1) % 64 != 0) header += ' ';
    header += '\n';
    std::FILE* file = std::fopen(path.c_str(), "wb");
    if (!file) throw Error(located(path, 0, "cannot open for writing"));
    const uint16_t len = static_cast<uint16_t>(header.size());
    const unsigned char head[10] = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0, static_cast<unsigned char>(len & 0xff),
                                    static_cast<unsigned char>(len >> 8)};
    bool ok = std::fwrite(head, 1, sizeof head, file) == sizeof head;
    ok = ok && std::fwrite(header.data(), 1, header.size(), file) == header.size();
    ok = ok && std::fwrite(data, 1, bytes, file) == bytes;
    ok = (std::fclose(file) == 0) && ok;
    if (!ok) throw Error(located(path, 0, "error writing .npy"));
}

}  // namespace

void face_id_colour(int32_t id, uint8_t rgb[3]) {
    if (id < 0) {  // background
        rgb[0] = 24;
        rgb[1] = 26;
        rgb[2] = 33;
        return;
    }
    // A 32-bit integer hash (lowbias32 by C. Wellons) of id ^ seed; the seed is fixed.
    uint32_t x = static_cast<uint32_t>(id) ^ 0x5bd1e995u;
    x ^= x >> 16;
    x *= 0x7feb352du;
    x ^= x >> 15;
    x *= 0x846ca68bu;
    x ^= x >> 16;
    // Keep colours away from the background: each channel in [48, 255].
    rgb[0] = static_cast<uint8_t>(48 + (x & 0xff) * 207 / 255);
    rgb[1] = static_cast<uint8_t>(48 + ((x >> 8) & 0xff) * 207 / 255);
    rgb[2] = static_cast<uint8_t>(48 + ((x >> 16) & 0xff) * 207 / 255);
}

void write_face_id_png(const Frame& frame, const std::string& path) {
    check_frame(frame, frame.face_ids.size(), "face ids");
    std::vector<uint8_t> pixels(frame.face_ids.size() * 3);
    for (size_t p = 0; p < frame.face_ids.size(); ++p) face_id_colour(frame.face_ids[p], &pixels[3 * p]);
    write_png(path, frame.width, frame.height, 3, pixels);
}

void write_ao_png(const Frame& frame, const std::string& path) {
    check_frame(frame, frame.ao.size(), "AO values");
    std::vector<uint8_t> pixels(frame.ao.size());
    for (size_t p = 0; p < frame.ao.size(); ++p) {
        const float v = frame.ao[p] < 0.0f ? 0.0f : (frame.ao[p] > 1.0f ? 1.0f : frame.ao[p]);
        pixels[p] = static_cast<uint8_t>(v * 255.0f + 0.5f);
    }
    write_png(path, frame.width, frame.height, 1, pixels);
}

void write_pairs_npy(const OverlapResult& result, const std::string& path) {
    if (result.pairs.size() > 0xFFFFFFFFull) throw Error(located(path, 0, "too many pairs for one .npy header"));
    static_assert(sizeof(IdPair) == 8, "IdPair is two packed uint32");
    write_npy(path, "<u4", static_cast<uint32_t>(result.pairs.size()), 2, result.pairs.data(), result.pairs.size() * sizeof(IdPair));
}

void write_face_id_npy(const Frame& frame, const std::string& path) {
    check_frame(frame, frame.face_ids.size(), "face ids");
    write_npy(path, "<i4", frame.height, frame.width, frame.face_ids.data(), frame.face_ids.size() * 4);
}

void write_ao_npy(const Frame& frame, const std::string& path) {
    check_frame(frame, frame.ao.size(), "AO values");
    write_npy(path, "<f4", frame.height, frame.width, frame.ao.data(), frame.ao.size() * 4);
}

}  // namespace bvhforge
