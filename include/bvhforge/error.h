// bvhforge: the one exception type of the library.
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

/// Builds "file:line: message" (line omitted when 0) for input errors.
std::string located(const std::string& file, uint64_t line, const std::string& message);

}  // namespace bvhforge
