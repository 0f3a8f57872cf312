// A progress line for steps that take more than a second (loads, builds, benchmark loops).
#pragma once

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>

namespace bvhforge::cli {

/// While alive, shows "label ... 2.5 s" on stderr once the step has run for a second, refreshed
/// twice a second on a terminal (one line when stderr is not a terminal); erased or closed with
/// the total time when the step ends ("failed after" when it ends by an exception).
class Progress {
public:
    explicit Progress(std::string label);
    ~Progress();
    Progress(const Progress&) = delete;
    Progress& operator=(const Progress&) = delete;

    /// Replaces the detail shown after the label ("build 3/10").
    void detail(const std::string& text);

private:
    void run();
    std::string label_;
    std::string detail_;
    std::mutex mutex_;
    std::condition_variable cv_;
    bool done_ = false;
    bool failed_ = false;
    bool shown_ = false;
    int exceptions_ = 0;  // std::uncaught_exceptions() when the step began
    std::thread thread_;
};

}  // namespace bvhforge::cli
