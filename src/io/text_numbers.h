// Number parsing shared by the OBJ and ASCII PLY readers: std::from_chars on a token, whole
// token or nothing, no locale and no allocation.
#pragma once

#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <system_error>

namespace bvhforge::io {

/// from_chars rejects the leading '+' that some writers emit; drop it unless another sign follows.
inline std::string_view drop_plus(std::string_view s) {
    if (s.size() >= 2 && s[0] == '+' && s[1] != '-' && s[1] != '+') s.remove_prefix(1);
    return s;
}

/// Parses the whole token as a decimal integer; false when malformed or beyond int64.
inline bool parse_int(std::string_view token, int64_t& out) {
    token = drop_plus(token);
    const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), out);
    return ec == std::errc() && ptr == token.data() + token.size() && !token.empty();
}

/// Parses the whole token as a float, rounding the decimal once. "nan" and "inf" parse (callers
/// reject non-finite values with a better message); magnitudes beyond float range become +-inf and
/// tiny ones flush to 0 or a denormal, as the conversion of the exact value would.
inline bool parse_float(std::string_view token, float& out) {
    token = drop_plus(token);
    const char* first = token.data();
    const char* last = first + token.size();
    const auto r = std::from_chars(first, last, out);
    if (r.ptr != last || token.empty()) return false;
    if (r.ec == std::errc()) return true;
    if (r.ec != std::errc::result_out_of_range) return false;
    // Out of float range: the wider type says whether it overflows or underflows.
    long double wide = 0;
    const auto w = std::from_chars(first, last, wide);
    if (w.ec != std::errc() || w.ptr != last) return false;
    if (std::fabs(wide) > static_cast<long double>(std::numeric_limits<float>::max())) {
        out = std::signbit(wide) ? -std::numeric_limits<float>::infinity() : std::numeric_limits<float>::infinity();
    } else {
        out = static_cast<float>(wide);
    }
    return true;
}

/// Parses the whole token as a double; out-of-range magnitudes are rejected (as malformed).
inline bool parse_double(std::string_view token, double& out) {
    token = drop_plus(token);
    const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), out);
    return ec == std::errc() && ptr == token.data() + token.size() && !token.empty();
}

/// A token quoted for an error message, cut short so a hostile file cannot blow up the message.
inline std::string quoted(std::string_view token) {
    constexpr size_t kMax = 40;
    std::string out = "'";
    for (char c : token.substr(0, kMax)) out += (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) ? '?' : c;
    if (token.size() > kMax) out += "...";
    return out + "'";
}

/// OBJ and PLY separate tokens by blanks; CR counts as one so CRLF files need no special case.
inline bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

/// Splits one line (without its '\n') into blank-separated tokens.
class LineTokens {
public:
    explicit LineTokens(std::string_view line) : rest_(line) {}

    /// The next token, or an empty view when the line is used up.
    std::string_view next() {
        size_t i = 0;
        while (i < rest_.size() && is_blank(rest_[i])) ++i;
        size_t j = i;
        while (j < rest_.size() && !is_blank(rest_[j])) ++j;
        const std::string_view token = rest_.substr(i, j - i);
        rest_.remove_prefix(j);
        return token;
    }

private:
    std::string_view rest_;
};

/// Which bytes end a line: LF (a CR before it stays in the line, as a blank), or also a lone CR
/// (old Mac files), so that a comment or skipped statement cannot run on over the next line.
enum class LineEnds { Lf, LfOrLoneCr };

/// Iterates over the lines of a buffer, numbering them from 1; the last line may lack its '\n'.
class LineCursor {
public:
    explicit LineCursor(std::string_view text, LineEnds ends = LineEnds::Lf) : text_(text), ends_(ends) {}

    bool next(std::string_view& line) {
        if (pos_ >= text_.size()) return false;
        const size_t nl = text_.find('\n', pos_);
        size_t end = nl == std::string_view::npos ? text_.size() : nl;
        size_t next_pos = nl == std::string_view::npos ? text_.size() : nl + 1;
        if (ends_ == LineEnds::LfOrLoneCr) {
            const size_t cr = text_.substr(0, end).find('\r', pos_);
            if (cr != std::string_view::npos && cr + 1 != end) {  // not the CR of a CR LF
                end = cr;
                next_pos = cr + 1;
            }
        }
        line = text_.substr(pos_, end - pos_);
        pos_ = next_pos;
        ++number_;
        return true;
    }
    uint64_t number() const { return number_; }  ///< of the line last returned
    size_t offset() const { return pos_; }       ///< first byte after the line last returned

private:
    std::string_view text_;
    LineEnds ends_;
    size_t pos_ = 0;
    uint64_t number_ = 0;
};

}  // namespace bvhforge::io
