#include "output/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <memory>
#include <system_error>
#include <vector>

#include "bvhforge/error.h"

namespace bvhforge::output {

std::string errno_text(int err) { return err ? std::strerror(err) : "unknown reason"; }

/// Creates and opens a new temporary file "<base>.tmp-XXXXXX"; returns its name, or "" with errno set.
static std::string make_temp(const std::string& base, int& fd) {
    std::vector<char> name(base.begin(), base.end());
    const char suffix[] = ".tmp-XXXXXX";
    name.insert(name.end(), suffix, suffix + sizeof suffix);  // with the terminating NUL
    fd = mkostemp(name.data(), O_CLOEXEC);
    return fd < 0 ? std::string() : std::string(name.data());
}

/// The folder a file path lives in ("." for a bare name).
std::string folder_of(const std::string& path) {
    const std::filesystem::path parent = std::filesystem::path(path).parent_path();
    return parent.empty() ? std::string(".") : parent.string();
}

/// Probes that `folder` takes a new file, as the real write later will.
void probe_folder(const std::string& folder, const std::string& named, const std::string& what) {
    int fd = -1;
    const std::string temp = make_temp((std::filesystem::path(folder) / ".bvhforge-probe").string(), fd);
    if (temp.empty()) {
        throw WriteError(what + " " + named + ": cannot create files in " + folder + ": " + errno_text(errno));
    }
    ::close(fd);
    ::unlink(temp.c_str());
}

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)) {
    if (path_.empty()) throw WriteError("output file: empty file name");
    std::error_code ec;
    if (std::filesystem::is_directory(path_, ec)) throw WriteError(path_ + ": cannot write: is a folder");
    int fd = -1;
    temp_ = make_temp(path_, fd);
    if (temp_.empty()) fail("cannot create a file beside it");
    file_ = ::fdopen(fd, "wb");
    if (!file_) {
        const int err = errno;
        ::close(fd);
        ::unlink(temp_.c_str());
        temp_.clear();
        errno = err;
        fail("cannot open");
    }
}

AtomicFile::~AtomicFile() {
    if (file_) std::fclose(file_);
    if (!temp_.empty()) ::unlink(temp_.c_str());
}

void AtomicFile::fail(const std::string& what) const {
    throw WriteError(path_ + ": " + what + ": " + errno_text(errno));
}

void AtomicFile::write(const void* data, size_t bytes) {
    errno = 0;
    if (bytes && std::fwrite(data, 1, bytes, file_) != bytes) fail("write failed");
}

void AtomicFile::flush() {
    errno = 0;
    if (std::fflush(file_) != 0) fail("write failed");
    if (::fsync(::fileno(file_)) != 0 && errno != EINVAL) fail("write failed");  // EINVAL: no sync for this file
}

void AtomicFile::commit() {
    flush();
    errno = 0;
    const int closed = std::fclose(file_);
    file_ = nullptr;
    if (closed != 0) fail("write failed");
    // The file's mode as a plain new file would have it (mkstemp creates 0600).
    const mode_t mask = ::umask(0);
    ::umask(mask);
    ::chmod(temp_.c_str(), 0666 & ~mask);
    if (std::rename(temp_.c_str(), path_.c_str()) != 0) fail("cannot rename into place");
    temp_.clear();
}

}  // namespace bvhforge::output

namespace bvhforge {

using output::AtomicFile;

void write_file_atomically(const std::string& path, const std::string& bytes) {
    AtomicFile file(path);
    file.write(bytes.data(), bytes.size());
    file.commit();
}

void write_files_atomically(const std::vector<std::pair<std::string, std::string>>& files) {
    std::vector<std::unique_ptr<AtomicFile>> staged;
    for (const auto& [path, bytes] : files) {
        staged.push_back(std::make_unique<AtomicFile>(path));
        staged.back()->write(bytes.data(), bytes.size());
        staged.back()->flush();
    }
    for (auto& file : staged) file->commit();
}

void check_output_file(const std::string& path, const std::string& what) {
    if (path.empty()) throw WriteError(what + ": empty file name");
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) throw WriteError(what + " " + path + ": is a folder, not a file");
    const std::string folder = output::folder_of(path);
    if (!std::filesystem::is_directory(folder, ec)) {
        throw WriteError(what + " " + path + ": the folder " + folder + " does not exist");
    }
    output::probe_folder(folder, path, what);
}

void check_output_folder(const std::string& dir, const std::string& what) {
    if (dir.empty()) throw WriteError(what + ": empty folder name");
    std::error_code ec;
    // The folder, or the nearest folder above it that exists: where the first new entry will go.
    std::filesystem::path at = std::filesystem::absolute(dir, ec);
    while (!std::filesystem::exists(at, ec) && at.has_parent_path() && at.parent_path() != at) at = at.parent_path();
    if (!std::filesystem::is_directory(at, ec)) {
        throw WriteError(what + " " + dir + ": " + (at == std::filesystem::absolute(dir, ec) ? "is a file, not a folder"
                                                                                         : at.string() + " is a file"));
    }
    output::probe_folder(at.string(), dir, what);
}

void create_output_folder(const std::string& dir, const std::string& what) {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) throw WriteError(what + " " + dir + ": cannot create the folder: " + ec.message());
}

}  // namespace bvhforge
