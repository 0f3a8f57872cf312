// Whole-file reads through zlib, which passes plain files through and inflates gzip ones.
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cstring>
#include <filesystem>
#include <string>
#include <string_view>
#include <utility>

#include "bvhforge/error.h"
#include "io/mesh_formats.h"

namespace bvhforge::io {
namespace {

/// Closes a gzFile on every exit path; release() hands the handle over for a checked close.
class GzHandle {
public:
    explicit GzHandle(gzFile f) : f_(f) {}
    GzHandle(const GzHandle&) = delete;
    GzHandle& operator=(const GzHandle&) = delete;
    ~GzHandle() {
        if (f_) gzclose_r(f_);
    }
    gzFile get() const { return f_; }
    gzFile release() { return std::exchange(f_, nullptr); }

private:
    gzFile f_;
};

/// Turns zlib's error state into a message; Z_BUF_ERROR is zlib's "input ended mid-stream".
[[noreturn]] void throw_gz_error(const std::string& path, int errnum, const char* zlib_text) {
    std::string_view text = zlib_text ? zlib_text : "unknown zlib error";
    if (text.starts_with(path + ": ")) text.remove_prefix(path.size() + 2);  // gzerror repeats the path
    if (errnum == Z_BUF_ERROR) throw Error(located(path, 0, "truncated gzip stream"));
    if (errnum == Z_DATA_ERROR) throw Error(located(path, 0, "corrupt gzip stream: " + std::string(text)));
    if (errnum == Z_ERRNO) throw Error(located(path, 0, std::string("read error: ") + std::strerror(errno)));
    throw Error(located(path, 0, "read error: " + std::string(text)));
}

}  // namespace

std::string read_file_bytes(const std::string& path) {
    std::error_code ec;
    // A directory opens fine on Linux and only fails on read, with a confusing message.
    if (std::filesystem::is_directory(path, ec)) throw Error(located(path, 0, "is a directory, not a mesh file"));
    errno = 0;
    GzHandle file(gzopen(path.c_str(), "rb"));
    if (!file.get()) {
        throw Error(located(path, 0, std::string("cannot open: ") + (errno ? std::strerror(errno) : "out of memory")));
    }
    gzbuffer(file.get(), 1u << 18);  // fewer read() calls than zlib's 8 KiB default

    // Plain files are read into a buffer of their exact size; gzip ones start at a guess and grow.
    const uintmax_t disk_size = std::filesystem::file_size(path, ec);
    size_t capacity = ec ? size_t(1) << 20 : static_cast<size_t>(disk_size);
    if (!gzdirect(file.get())) capacity = std::max<size_t>(capacity * 4, 1 << 16);

    std::string bytes(capacity + 1, '\0');  // +1: a full buffer means "maybe more", not EOF
    size_t used = 0;
    for (;;) {
        if (used == bytes.size()) bytes.resize(bytes.size() * 2);
        const unsigned chunk = static_cast<unsigned>(std::min<size_t>(bytes.size() - used, INT_MAX));
        const int n = gzread(file.get(), bytes.data() + used, chunk);
        if (n < 0) {
            int errnum = Z_OK;
            const char* text = gzerror(file.get(), &errnum);
            throw_gz_error(path, errnum, text);
        }
        if (n == 0) break;
        used += static_cast<size_t>(n);
    }
    // gzread reports a stream cut short as a plain end of data; the error state says otherwise.
    int errnum = Z_OK;
    const char* text = gzerror(file.get(), &errnum);
    if (errnum != Z_OK) throw_gz_error(path, errnum, text);
    const int closed = gzclose_r(file.release());
    if (closed != Z_OK) throw_gz_error(path, closed, "error closing the file");

    bytes.resize(used);
    return bytes;
}

}  // namespace bvhforge::io
