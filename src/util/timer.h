// Wall-clock timing of host phases.
#pragma once

#include <chrono>
#include <string>
#include <vector>

#include "bvhforge/bvh.h"

namespace bvhforge {

/// Milliseconds since construction or the last lap().
class Stopwatch {
public:
    Stopwatch() : start_(std::chrono::steady_clock::now()) {}
    double elapsed_ms() const {
        return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_).count();
    }
    double lap_ms() {
        const auto now = std::chrono::steady_clock::now();
        const double ms = std::chrono::duration<double, std::milli>(now - start_).count();
        start_ = now;
        return ms;
    }

private:
    std::chrono::steady_clock::time_point start_;
};

/// Appends named phases, each timed from the previous one.
class PhaseTimer {
public:
    explicit PhaseTimer(std::vector<Phase>& out) : out_(out) {}
    void end(const char* name) { out_.push_back(Phase{name, watch_.lap_ms()}); }

private:
    std::vector<Phase>& out_;
    Stopwatch watch_;
};

}  // namespace bvhforge
