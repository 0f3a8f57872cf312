// Whole-file reads. Plain files are read as they are; gzip ones (told by their magic, not their
// name) are inflated so that the caller can refuse the content from its first bytes and the
// inflated size stays under a limit: a small compression bomb must cost neither the machine's
// memory nor a message that forgets the file. Where the build has libdeflate (several times
// zlib's speed, docs/performance.md), zlib inflates the head first and libdeflate then the whole
// of a single-member stream whose trailer's size is plausible; everything else (several members,
// padding, a size that lies, any error, a build without it) is inflated by zlib piece by piece,
// which gives every message.
#include <zlib.h>
#if BVHF_HAVE_LIBDEFLATE
#include <libdeflate.h>
#endif

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <new>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include "bvhforge/error.h"
#include "io/mesh_formats.h"

namespace bvhforge::io {
namespace {

/// How much compressed input is read from the file at a time.
constexpr size_t kReadChunk = size_t(1) << 18;
/// Inflated meshes are about four times their gzip size (the dragon: 8.3 MB -> 33.8 MB); the
/// output starts there once the head has passed and grows by doubling.
constexpr uint64_t kTypicalRatio = 4;

/// "4 GiB", "512 MiB", "1.5 KiB" or "17 bytes", for messages about sizes.
std::string human_size(uint64_t bytes) {
    static constexpr const char* kUnits[] = {"KiB", "MiB", "GiB", "TiB"};
    if (bytes < 1024) return std::to_string(bytes) + " bytes";
    double value = static_cast<double>(bytes);
    int unit = -1;
    while (value >= 1024 && unit < 3) {
        value /= 1024;
        ++unit;
    }
    char text[32];
    std::snprintf(text, sizeof text, value == static_cast<double>(static_cast<uint64_t>(value)) ? "%.0f %s" : "%.1f %s",
                  value, kUnits[unit]);
    return text;
}

[[noreturn]] void throw_out_of_memory(const std::string& path, uint64_t reached, uint64_t asked, const char* doing) {
    throw OutOfMemory(located(path, 0, std::string("out of memory ") + doing + " after " + human_size(reached) + " (" +
                                           std::to_string(reached) + " bytes), asking for a buffer of " +
                                           human_size(asked)));
}

/// Inflates a gzip stream fed in pieces: one member or several back to back (as `cat a.gz b.gz`
/// makes), then optionally zero padding; anything else after a member is an error.
class Inflater {
public:
    Inflater(const std::string& path, const LoadOptions& options, const HeadCheck& check_head, uint64_t compressed_size)
        // Clamped so that limit + 1 (see grow) neither wraps nor exceeds what a string can hold.
        : path_(path), limit_(std::min<uint64_t>(options.max_decompressed_bytes, std::numeric_limits<size_t>::max() / 4)),
          check_head_(check_head),
          compressed_size_(compressed_size) {}
    Inflater(const Inflater&) = delete;
    Inflater& operator=(const Inflater&) = delete;
    ~Inflater() {
        if (started_) inflateEnd(&z_);
    }

    void feed(std::string_view input) {
        const auto* data = reinterpret_cast<const unsigned char*>(input.data());
        size_t left = input.size();
        while (left > 0) {
            if (in_padding_) {
                if (std::any_of(data, data + left, [](unsigned char c) { return c != 0; })) trailing_data_error();
                consumed_ += left;
                return;
            }
            if (!in_member_) start_member(*data);
            if (in_padding_) continue;
            if (used_ == out_.size()) grow();
            const uInt in_chunk = static_cast<uInt>(std::min<size_t>(left, UINT_MAX / 2));
            const uInt out_chunk = static_cast<uInt>(std::min<size_t>(out_.size() - used_, UINT_MAX / 2));
            z_.next_in = const_cast<Bytef*>(data);
            z_.avail_in = in_chunk;
            z_.next_out = reinterpret_cast<Bytef*>(out_.data() + used_);
            z_.avail_out = out_chunk;
            const int r = inflate(&z_, Z_NO_FLUSH);
            const size_t in_used = in_chunk - z_.avail_in;
            data += in_used;
            left -= in_used;
            consumed_ += in_used;
            used_ += out_chunk - z_.avail_out;
            after_output();
            if (r == Z_STREAM_END) {
                in_member_ = false;
                ++members_;
            } else if (r == Z_MEM_ERROR) {
                throw_out_of_memory(path_, used_, out_.size(), "inflating");
            } else if (r != Z_OK && r != Z_BUF_ERROR) {  // Z_BUF_ERROR: the output was full, grown above
                // A member that fails in its first bytes after an earlier one is not a member at all.
                if (members_ > 0 && z_.total_in < 10) trailing_data_error();
                throw Error(located(path_, 0, std::string("corrupt gzip stream: ") + (z_.msg ? z_.msg : "inflate failed") +
                                                  " (at compressed byte " + std::to_string(consumed_) + ")"));
            }
        }
    }

    /// The inflated content; throws when the input ended inside a member.
    std::string finish() {
        if (in_member_ || members_ == 0) throw Error(located(path_, 0, "truncated gzip stream"));
        if (!head_checked_ && check_head_) check_head_(std::string_view(out_.data(), used_));
        out_.resize(used_);
        return std::move(out_);
    }

private:
    void start_member(unsigned char first_byte) {
        if (members_ > 0 && first_byte == 0) {  // zero padding after the last member (tape blocks)
            in_padding_ = true;
            return;
        }
        const int r = started_ ? inflateReset(&z_) : inflateInit2(&z_, 16 + MAX_WBITS);  // 16: gzip wrapper only
        if (r == Z_MEM_ERROR) throw_out_of_memory(path_, used_, sizeof(z_stream), "starting to inflate");
        if (r != Z_OK) throw Error(located(path_, 0, "zlib cannot start inflating (error " + std::to_string(r) + ")"));
        started_ = true;
        in_member_ = true;
    }

    [[noreturn]] void trailing_data_error() const {
        throw Error(located(path_, 0, "unexpected data after the end of the gzip stream (at compressed byte " +
                                          std::to_string(consumed_) + ")"));
    }

    void after_output() {
        if (used_ > limit_) {
            throw Error(located(path_, 0, "inflates to more than " + human_size(limit_) +
                                              ", the limit on decompressed size (raise it with --max-decompressed SIZE, "
                                              "or LoadOptions::max_decompressed_bytes)"));
        }
        if (!head_checked_ && used_ >= kSniffBytes) {
            head_checked_ = true;
            if (check_head_) check_head_(std::string_view(out_.data(), kSniffBytes));
        }
    }

    /// Doubles the output (first to just over the sniffed head, then to the typical ratio),
    /// never beyond limit + 1 bytes: one byte past the limit is how crossing it is seen.
    void grow() {
        uint64_t target = std::max<uint64_t>(2 * out_.size(), kSniffBytes + 1);
        if (head_checked_) target = std::max(target, kTypicalRatio * compressed_size_);
        target = std::min(target, limit_ + 1);
        try {
            out_.resize(static_cast<size_t>(target));
        } catch (const std::bad_alloc&) {
            throw_out_of_memory(path_, used_, target, "inflating");
        } catch (const std::length_error&) {
            throw_out_of_memory(path_, used_, target, "inflating");
        }
    }

    const std::string& path_;
    const uint64_t limit_;
    const HeadCheck& check_head_;
    const uint64_t compressed_size_;
    z_stream z_{};
    bool started_ = false, in_member_ = false, in_padding_ = false, head_checked_ = false;
    uint64_t members_ = 0, consumed_ = 0;
    std::string out_;
    size_t used_ = 0;
};

#if BVHF_HAVE_LIBDEFLATE
/// The first kSniffBytes that a gzip stream inflates to, or nothing where it ends sooner or zlib
/// fails on it (then the piecewise Inflater tells why).
std::optional<std::string> inflate_head(std::string_view compressed) {
    z_stream z{};
    if (inflateInit2(&z, 16 + MAX_WBITS) != Z_OK) return std::nullopt;
    std::string head(kSniffBytes, '\0');
    z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(compressed.data()));
    z.avail_in = static_cast<uInt>(std::min<size_t>(compressed.size(), UINT_MAX / 2));
    z.next_out = reinterpret_cast<Bytef*>(head.data());
    z.avail_out = static_cast<uInt>(head.size());
    int r = Z_OK;
    while (r == Z_OK && z.avail_out > 0 && z.avail_in > 0) r = inflate(&z, Z_NO_FLUSH);
    const bool full = z.avail_out == 0;
    inflateEnd(&z);
    if (!full) return std::nullopt;
    return head;
}

/// The whole content of a one-member gzip stream inflated at once into a buffer of the size its
/// trailer states, or nothing where that size is implausible (zero, over `limit`, beyond deflate's
/// largest ratio of 1032:1: a lie, or a content of 4 GiB or more, which the field holds modulo
/// 2^32), the memory is not there, or the stream is anything but that one valid member.
std::optional<std::string> inflate_whole(std::string_view compressed, uint64_t limit) {
    constexpr size_t kGzipOverhead = 18;  // header and trailer of a member without options
    if (compressed.size() < kGzipOverhead) return std::nullopt;
    const auto* tail = reinterpret_cast<const unsigned char*>(compressed.data() + compressed.size() - 4);
    const uint64_t stated = uint64_t(tail[0]) | uint64_t(tail[1]) << 8 | uint64_t(tail[2]) << 16 | uint64_t(tail[3]) << 24;
    if (stated == 0 || stated > limit || stated > 1032 * uint64_t(compressed.size())) return std::nullopt;
    std::string out;
    try {
        out.resize(static_cast<size_t>(stated));
    } catch (const std::bad_alloc&) {
        return std::nullopt;  // the piecewise inflate runs out where it runs out, and says so
    }
    std::unique_ptr<libdeflate_decompressor, void (*)(libdeflate_decompressor*)> inflater(
        libdeflate_alloc_decompressor(), libdeflate_free_decompressor);
    if (!inflater) return std::nullopt;
    size_t in_used = 0, out_used = 0;
    const libdeflate_result r = libdeflate_gzip_decompress_ex(inflater.get(), compressed.data(), compressed.size(),
                                                              out.data(), out.size(), &in_used, &out_used);
    if (r != LIBDEFLATE_SUCCESS || in_used != compressed.size() || out_used != out.size()) return std::nullopt;
    return out;
}
#endif

/// Closes a FILE on every exit path.
struct FileCloser {
    void operator()(std::FILE* f) const { std::fclose(f); }
};

/// Reads up to `n` bytes; throws on a read error.
size_t read_some(std::FILE* f, char* into, size_t n, const std::string& path) {
    const size_t got = std::fread(into, 1, n, f);
    if (got < n && std::ferror(f)) throw Error(located(path, 0, std::string("read error: ") + std::strerror(errno)));
    return got;
}

}  // namespace

bool is_gzip(std::string_view bytes) { return bytes.size() >= 2 && bytes[0] == '\x1f' && bytes[1] == '\x8b'; }

std::string gunzip(std::string_view compressed, const std::string& path, const LoadOptions& options,
                   const HeadCheck& check_head) {
#if BVHF_HAVE_LIBDEFLATE
    if (std::optional<std::string> head = inflate_head(compressed)) {
        if (check_head) check_head(*head);  // refused before the rest is inflated
        if (std::optional<std::string> whole = inflate_whole(compressed, options.max_decompressed_bytes)) return std::move(*whole);
    }
#endif
    Inflater inflater(path, options, check_head, compressed.size());
    inflater.feed(compressed);
    return inflater.finish();
}

std::string read_file_bytes(const std::string& path, const LoadOptions& options, const HeadCheck& check_head) {
    std::error_code ec;
    // A directory opens fine on Linux and only fails on read, with a confusing message.
    if (std::filesystem::is_directory(path, ec)) throw Error(located(path, 0, "is a directory, not a mesh file"));
    errno = 0;
    std::unique_ptr<std::FILE, FileCloser> file(std::fopen(path.c_str(), "rb"));
    if (!file) throw Error(located(path, 0, std::string("cannot open: ") + std::strerror(errno)));
    const uintmax_t disk_size = std::filesystem::file_size(path, ec);
    const uint64_t known_size = ec ? 0 : static_cast<uint64_t>(disk_size);

    std::string bytes;
    size_t used = 0;
    uint64_t asked = kSniffBytes;
    try {
        // The head first: both kinds are judged on it before the rest is read.
        bytes.resize(kSniffBytes);
        used = read_some(file.get(), bytes.data(), kSniffBytes, path);
        // A gzip file no larger than the limit on what it may inflate to is read whole, as a plain
        // file is, and inflated at once; a larger one (or one of unknown size) as it is read.
        const bool gzip = is_gzip(std::string_view(bytes.data(), used));
        const bool whole_gzip = gzip && known_size > used && known_size <= options.max_decompressed_bytes;
        if (gzip && !whole_gzip) {
            Inflater inflater(path, options, check_head, known_size);
            inflater.feed(std::string_view(bytes.data(), used));
            std::string chunk(kReadChunk, '\0');
            while (size_t n = read_some(file.get(), chunk.data(), kReadChunk, path)) inflater.feed(std::string_view(chunk.data(), n));
            return inflater.finish();
        }
        if (!gzip && check_head) check_head(std::string_view(bytes.data(), used));
        // The rest at the size on disk (+1: a full buffer means "maybe more", not EOF).
        asked = std::max<uint64_t>(known_size, used) + 1;
        bytes.resize(asked);
        for (;;) {
            if (used == bytes.size()) {
                asked = 2 * bytes.size();
                bytes.resize(asked);
            }
            const size_t n = read_some(file.get(), bytes.data() + used, bytes.size() - used, path);
            if (n == 0) break;
            used += n;
        }
        if (whole_gzip) {
            bytes.resize(used);
            return gunzip(bytes, path, options, check_head);
        }
    } catch (const std::bad_alloc&) {
        throw_out_of_memory(path, used, asked, "reading");
    } catch (const std::length_error&) {
        throw_out_of_memory(path, used, asked, "reading");
    }
    bytes.resize(used);
    return bytes;
}

}  // namespace bvhforge::io
