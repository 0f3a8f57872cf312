// A small PLY writer for the tests: header lines as given, body values converted to the declared
// type, written as ASCII tokens or binary in either byte order. Independent of the loader.
#pragma once

#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "io/io_test_helpers.h"

namespace bvhf_test::io {

class PlyWriter {
public:
    /// format: "ascii", "binary_little_endian" or "binary_big_endian".
    explicit PlyWriter(const std::string& format)
        : format_(format), ascii_(format == "ascii"), binary_(format == "binary_big_endian") {}

    PlyWriter& line(const std::string& header_line) {
        header_ += header_line + "\n";
        return *this;
    }

    /// One body value of a PLY type (any of the names or aliases).
    PlyWriter& value(const std::string& type, double v) {
        if (ascii_) {
            char text[64];
            if (type == "float" || type == "float32") {
                std::snprintf(text, sizeof text, "%.9g", static_cast<double>(static_cast<float>(v)));
            } else if (type == "double" || type == "float64") {
                std::snprintf(text, sizeof text, "%.17g", v);
            } else {
                std::snprintf(text, sizeof text, "%lld", static_cast<long long>(v));
            }
            if (!ascii_body_.empty() && ascii_body_.back() != '\n') ascii_body_ += ' ';
            ascii_body_ += text;
            return *this;
        }
        if (type == "char" || type == "int8") binary_.put(static_cast<int8_t>(v));
        else if (type == "uchar" || type == "uint8") binary_.put(static_cast<uint8_t>(v));
        else if (type == "short" || type == "int16") binary_.put(static_cast<int16_t>(v));
        else if (type == "ushort" || type == "uint16") binary_.put(static_cast<uint16_t>(v));
        else if (type == "int" || type == "int32") binary_.put(static_cast<int32_t>(v));
        else if (type == "uint" || type == "uint32") binary_.put(static_cast<uint32_t>(v));
        else if (type == "float" || type == "float32") binary_.put(static_cast<float>(v));
        else if (type == "double" || type == "float64") binary_.put(v);
        else throw std::invalid_argument("PlyWriter: unknown type " + type);
        return *this;
    }

    /// Ends one element item: a new line in ASCII, nothing in binary.
    PlyWriter& end_item() {
        if (ascii_) ascii_body_ += "\n";
        return *this;
    }

    std::string header() const { return "ply\nformat " + format_ + " 1.0\n" + header_ + "end_header\n"; }
    std::string body() const { return ascii_ ? ascii_body_ : binary_.bytes(); }
    std::string bytes() const { return header() + body(); }

private:
    std::string format_;
    bool ascii_;
    std::string header_;
    std::string ascii_body_;
    ByteWriter binary_;
};

}  // namespace bvhf_test::io
