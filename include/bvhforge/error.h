// bvhforge: the exception types of the library (Error and the kinds a caller may treat apart).
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

namespace bvhforge {

/// Thrown for bad input and for failures the caller can act on. The message names the file,
/// line or element where that is known (what() returns the whole text).
class Error : public std::runtime_error {
public:
    explicit Error(const std::string& message) : std::runtime_error(message) {}
};

/// Thrown when host or device memory runs out (the message says how much was asked for and, on a
/// GPU, how much was free). The object that threw stays usable.
class OutOfMemory : public Error {
public:
    explicit OutOfMemory(const std::string& message) : Error(message) {}
};

/// Thrown when an output file cannot be written (no permission, a full disk, a name that is a
/// folder): the message names the file and the system's reason. Nothing partial is left behind:
/// files are written beside their destination and renamed into place only when complete.
class WriteError : public Error {
public:
    explicit WriteError(const std::string& message) : Error(message) {}
};

/// Builds "file:line: message" (line omitted when 0) for input errors.
std::string located(const std::string& file, uint64_t line, const std::string& message);

}  // namespace bvhforge
