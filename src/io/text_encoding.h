// Byte-order marks and wide encodings at the start of text mesh files: a UTF-8 BOM is skipped;
// UTF-16 and UTF-32 (with or without a BOM) are refused with an Error, since read as bytes they
// would parse as a different file or lose statements without a word.
#pragma once

#include <algorithm>
#include <cstddef>
#include <string>
#include <string_view>

#include "bvhforge/error.h"

namespace bvhforge::io {

inline constexpr std::string_view kUtf8Bom = "\xEF\xBB\xBF";

/// The text without a leading UTF-8 byte-order mark.
inline std::string_view skip_utf8_bom(std::string_view text) {
    if (text.starts_with(kUtf8Bom)) text.remove_prefix(kUtf8Bom.size());
    return text;
}

/// True when the text reads as ASCII written in code units of `width` bytes whose one non-NUL
/// byte sits at `ascii_at`: the first unit and at least 3 in 4 of the first 64 are so.
inline bool reads_as_wide_ascii(std::string_view bytes, size_t width, size_t ascii_at) {
    const size_t units = std::min<size_t>(bytes.size() / width, 64);
    size_t matching = 0;
    bool first = false;
    for (size_t u = 0; u < units; ++u) {
        bool ok = true;
        for (size_t b = 0; b < width; ++b) {
            const bool nul = bytes[u * width + b] == '\0';
            if (nul == (b == ascii_at)) ok = false;
        }
        if (u == 0) first = ok;
        matching += ok;
    }
    return units >= 2 && first && 4 * matching >= 3 * units;
}

/// "UTF-16" or "UTF-32" when the bytes start with such a BOM or read as ASCII in that encoding,
/// else "". Text OBJ and PLY headers hold no NUL bytes, so that pattern is no valid file.
inline std::string_view wide_encoding(std::string_view bytes) {
    using namespace std::string_view_literals;
    if (bytes.starts_with("\xFF\xFE\0\0"sv) || bytes.starts_with("\0\0\xFE\xFF"sv)) return "UTF-32";
    if (bytes.starts_with("\xFF\xFE"sv) || bytes.starts_with("\xFE\xFF"sv)) return "UTF-16";
    if (reads_as_wide_ascii(bytes, 4, 0) || reads_as_wide_ascii(bytes, 4, 3)) return "UTF-32";
    if (reads_as_wide_ascii(bytes, 2, 0) || reads_as_wide_ascii(bytes, 2, 1)) return "UTF-16";
    return "";
}

/// Throws Error naming the file when the text is UTF-16 or UTF-32.
inline void reject_wide_encoding(std::string_view bytes, const std::string& path) {
    const std::string_view encoding = wide_encoding(bytes);
    if (!encoding.empty()) {
        throw Error(located(path, 0, std::string(encoding) + " text is not supported; save as UTF-8/ASCII"));
    }
}

}  // namespace bvhforge::io
