// Output files that appear whole or not at all: written to a temporary file in the destination's
// folder (so the final rename(2) stays on one file system and is atomic), flushed to disk, and
// renamed over the destination only when every byte is written. A failure at any point removes
// the temporary file and throws WriteError naming the destination and the system's reason.
#pragma once

#include <cstdio>
#include <string>

#include "bvhforge/tools/output_files.h"

namespace bvhforge::output {

std::string errno_text(int err);
std::string folder_of(const std::string& path);
void probe_folder(const std::string& folder, const std::string& named, const std::string& what);

class AtomicFile {
public:
    /// Opens a temporary file beside `path` ("<path>.tmp-XXXXXX").
    explicit AtomicFile(std::string path);
    ~AtomicFile();  ///< Not committed: closes and removes the temporary file.
    AtomicFile(const AtomicFile&) = delete;
    AtomicFile& operator=(const AtomicFile&) = delete;

    std::FILE* file() const { return file_; }
    const std::string& path() const { return path_; }
    /// Writes `bytes` bytes; throws WriteError on a short write.
    void write(const void* data, size_t bytes);
    /// Flushes to disk (fsync); throws WriteError when the data could not all be written.
    void flush();
    /// Flushes, closes and renames into place; throws WriteError on any failure.
    void commit();
    /// Throws WriteError for `path` with the text of the current errno.
    [[noreturn]] void fail(const std::string& what) const;

private:
    std::string path_, temp_;
    std::FILE* file_ = nullptr;
};

}  // namespace bvhforge::output
