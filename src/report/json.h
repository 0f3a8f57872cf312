// A minimal streaming JSON writer for benchmark records (objects, arrays, numbers, strings).
#pragma once

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace bvhforge {

class JsonWriter {
public:
    JsonWriter& begin_object(const char* key = nullptr) { return open(key, '{'); }
    JsonWriter& end_object() { return close('}'); }
    JsonWriter& begin_array(const char* key = nullptr) { return open(key, '['); }
    JsonWriter& end_array() { return close(']'); }

    JsonWriter& value(const char* key, const std::string& v) {
        prefix(key);
        quote(v);
        return *this;
    }
    JsonWriter& value(const char* key, const char* v) { return value(key, std::string(v)); }
    JsonWriter& value(const char* key, double v) {
        prefix(key);
        if (!std::isfinite(v)) {
            out_ += "null";
        } else {
            char buf[32];
            std::snprintf(buf, sizeof buf, "%.10g", v);
            out_ += buf;
        }
        return *this;
    }
    JsonWriter& value(const char* key, uint64_t v) {
        prefix(key);
        out_ += std::to_string(v);
        return *this;
    }
    JsonWriter& value(const char* key, bool v) {
        prefix(key);
        out_ += v ? "true" : "false";
        return *this;
    }
    const std::string& str() const { return out_; }

private:
    JsonWriter& open(const char* key, char bracket) {
        prefix(key);
        out_ += bracket;
        first_.push_back(true);
        return *this;
    }
    JsonWriter& close(char bracket) {
        first_.pop_back();
        out_ += '\n';
        out_.append(2 * first_.size(), ' ');
        out_ += bracket;
        return *this;
    }
    void prefix(const char* key) {
        if (!first_.empty()) {
            if (!first_.back()) out_ += ',';
            first_.back() = false;
            out_ += '\n';
            out_.append(2 * first_.size(), ' ');
        }
        if (key) {
            quote(key);
            out_ += ": ";
        }
    }
    void quote(const std::string& s) {
        out_ += '"';
        for (char c : s) {
            switch (c) {
                case '"': out_ += "\\\""; break;
                case '\\': out_ += "\\\\"; break;
                case '\n': out_ += "\\n"; break;
                case '\t': out_ += "\\t"; break;
                default:
                    if (static_cast<unsigned char>(c) < 0x20) {
                        char buf[8];
                        std::snprintf(buf, sizeof buf, "\\u%04x", c);
                        out_ += buf;
                    } else {
                        out_ += c;
                    }
            }
        }
        out_ += '"';
    }
    std::string out_;
    std::vector<bool> first_;
};

}  // namespace bvhforge
