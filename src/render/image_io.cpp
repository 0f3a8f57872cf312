// Frame output: PNG through libpng, raw arrays as NumPy .npy (format version 1.0), encoded in
// memory and written atomically (bvhforge/tools/output_files.h).
#include <png.h>

#include <string>
#include <vector>

#include "bvhforge/error.h"
#include "bvhforge/tools/image.h"
#include "bvhforge/tools/output_files.h"

namespace bvhforge {
namespace {

void check_frame(const Frame& frame, size_t values, const char* what) {
    if (frame.width == 0 || frame.height == 0 || values != size_t(frame.width) * frame.height) {
        throw Error(std::string("frame has no ") + what + " of " + std::to_string(frame.width) + " x " +
                    std::to_string(frame.height) + " pixels");
    }
}

/// Where libpng writes: a string with room reserved for the whole image, so appending never
/// reallocates (no C++ exception may cross libpng's C frames; a longjmp through png_error may).
struct PngSink {
    std::string* bytes;
};

void png_append(png_structp png, png_bytep data, size_t n) {
    std::string& out = *static_cast<PngSink*>(png_get_io_ptr(png))->bytes;
    if (out.size() + n > out.capacity()) png_error(png, "the PNG outgrew its reserved buffer");
    out.append(reinterpret_cast<const char*>(data), n);
}

void png_flush_nothing(png_structp) {}

/// 8-bit rows (channels 1 = grey, 3 = RGB) as the bytes of a PNG file.
std::string encode_png(uint32_t width, uint32_t height, int channels, const std::vector<uint8_t>& pixels) {
    std::string bytes;
    // Stored deflate blocks cost 5 bytes per 64 KiB; each row has one filter byte; 4 KiB for the
    // signature, header and end chunks.
    const size_t raw = size_t(height) * (size_t(width) * channels + 1);
    bytes.reserve(raw + raw / 8192 * 5 + 4096);
    PngSink sink{&bytes};
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
    png_infop info = png ? png_create_info_struct(png) : nullptr;
    if (!png || !info) {
        png_destroy_write_struct(&png, nullptr);
        throw Error("PNG: libpng could not start");
    }
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        throw Error("PNG: libpng failed while encoding a " + std::to_string(width) + " x " + std::to_string(height) +
                    " image");
    }
    // libpng's default limit is 10^6 pixels a side; PNG allows 2^31 - 1, and cameras go to 2^20.
    png_set_user_limits(png, 0x7fffffff, 0x7fffffff);
    png_set_write_fn(png, &sink, png_append, png_flush_nothing);
    png_set_compression_level(png, 3);
    png_set_IHDR(png, info, width, height, 8, channels == 1 ? PNG_COLOR_TYPE_GRAY : PNG_COLOR_TYPE_RGB,
                 PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    for (uint32_t y = 0; y < height; ++y) {
        png_write_row(png, const_cast<png_bytep>(pixels.data() + size_t(y) * width * channels));
    }
    png_write_end(png, nullptr);
    png_destroy_write_struct(&png, &info);
    return bytes;
}

/// NumPy .npy v1.0: magic, header length, a dict padded with spaces to a multiple of 64, data.
std::string encode_npy(const char* descr, uint64_t rows, uint64_t columns, const void* data, size_t bytes) {
    std::string header = std::string("{'descr': '") + descr + "', 'fortran_order': False, 'shape': (" +
                         std::to_string(rows) + ", " + std::to_string(columns) + "), }";
    const size_t preamble = 10;  // magic (6) + version (2) + header length (2)
    while ((preamble + header.size() + 1) % 64 != 0) header += ' ';
    header += '\n';
    const uint16_t len = static_cast<uint16_t>(header.size());
    const char head[10] = {'\x93', 'N', 'U', 'M', 'P', 'Y', 1, 0, static_cast<char>(len & 0xff), static_cast<char>(len >> 8)};
    std::string out;
    out.reserve(sizeof head + header.size() + bytes);
    out.append(head, sizeof head).append(header).append(static_cast<const char*>(data), bytes);
    return out;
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

std::string face_id_png_bytes(const Frame& frame) {
    check_frame(frame, frame.face_ids.size(), "face ids");
    std::vector<uint8_t> pixels(frame.face_ids.size() * 3);
    for (size_t p = 0; p < frame.face_ids.size(); ++p) face_id_colour(frame.face_ids[p], &pixels[3 * p]);
    return encode_png(frame.width, frame.height, 3, pixels);
}

std::string ao_png_bytes(const Frame& frame) {
    check_frame(frame, frame.ao.size(), "AO values");
    std::vector<uint8_t> pixels(frame.ao.size());
    for (size_t p = 0; p < frame.ao.size(); ++p) {
        const float v = frame.ao[p] < 0.0f ? 0.0f : (frame.ao[p] > 1.0f ? 1.0f : frame.ao[p]);
        pixels[p] = static_cast<uint8_t>(v * 255.0f + 0.5f);
    }
    return encode_png(frame.width, frame.height, 1, pixels);
}

std::string face_id_npy_bytes(const Frame& frame) {
    check_frame(frame, frame.face_ids.size(), "face ids");
    return encode_npy("<i4", frame.height, frame.width, frame.face_ids.data(), frame.face_ids.size() * 4);
}

std::string ao_npy_bytes(const Frame& frame) {
    check_frame(frame, frame.ao.size(), "AO values");
    return encode_npy("<f4", frame.height, frame.width, frame.ao.data(), frame.ao.size() * 4);
}

std::string pairs_npy_bytes(const OverlapResult& result) {
    static_assert(sizeof(IdPair) == 8, "IdPair is two packed uint32");
    return encode_npy("<u4", result.pairs.size(), 2, result.pairs.data(), result.pairs.size() * sizeof(IdPair));
}

void write_face_id_png(const Frame& frame, const std::string& path) { write_file_atomically(path, face_id_png_bytes(frame)); }
void write_ao_png(const Frame& frame, const std::string& path) { write_file_atomically(path, ao_png_bytes(frame)); }
void write_face_id_npy(const Frame& frame, const std::string& path) { write_file_atomically(path, face_id_npy_bytes(frame)); }
void write_ao_npy(const Frame& frame, const std::string& path) { write_file_atomically(path, ao_npy_bytes(frame)); }
void write_pairs_npy(const OverlapResult& result, const std::string& path) {
    write_file_atomically(path, pairs_npy_bytes(result));
}

}  // namespace bvhforge
