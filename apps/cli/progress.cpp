#include "cli/progress.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <exception>

namespace bvhforge::cli {

Progress::Progress(std::string label)
    : label_(std::move(label)), exceptions_(std::uncaught_exceptions()), thread_([this] { run(); }) {}

Progress::~Progress() {
    {
        std::lock_guard<std::mutex> lock(mutex_);
        done_ = true;
        failed_ = std::uncaught_exceptions() > exceptions_;  // left by an exception: not "done"
    }
    cv_.notify_all();
    thread_.join();
}

void Progress::detail(const std::string& text) {
    std::lock_guard<std::mutex> lock(mutex_);
    detail_ = text;
}

void Progress::run() {
    using clock = std::chrono::steady_clock;
    const auto start = clock::now();
    const bool tty = isatty(STDERR_FILENO) != 0;
    std::unique_lock<std::mutex> lock(mutex_);
    auto seconds = [&] { return std::chrono::duration<double>(clock::now() - start).count(); };
    if (cv_.wait_for(lock, std::chrono::seconds(1), [this] { return done_; })) return;
    for (;;) {
        if (tty) {
            std::fprintf(stderr, "\r\033[K%s %s ... %.1f s", label_.c_str(), detail_.c_str(), seconds());
        } else if (!shown_) {
            std::fprintf(stderr, "%s ... (still running after 1 s)\n", label_.c_str());
        }
        std::fflush(stderr);
        shown_ = true;
        if (cv_.wait_for(lock, std::chrono::milliseconds(500), [this] { return done_; })) break;
    }
    if (tty) std::fprintf(stderr, "\r\033[K");
    else std::fprintf(stderr, "%s %s %.1f s\n", label_.c_str(), failed_ ? "failed after" : "done in", seconds());
    std::fflush(stderr);
}

}  // namespace bvhforge::cli
