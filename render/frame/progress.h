#pragma once
// A progress bar on stderr (percent, ETA, rays per second), drawn only when stderr is a
// terminal; silent otherwise (logs, pipes, tests).

#include <chrono>
#include <cstdint>

namespace lensbake::render {

class ProgressBar {
public:
    ProgressBar();  // enabled when stderr is a TTY
    // Redraws at most ten times a second (and always at done == total).
    void update(int done, int total, std::uint64_t rays);
    // Clears the bar's line.
    void finish();
    bool enabled() const { return enabled_; }

private:
    bool enabled_ = false;
    bool drawn_ = false;
    std::chrono::steady_clock::time_point start_;
    std::chrono::steady_clock::time_point last_;
};

}  // namespace lensbake::render
