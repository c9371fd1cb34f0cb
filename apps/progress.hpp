#pragma once
// A one-line progress indicator for long work: frames done, rate, time left. Shown only
// when stderr is a terminal, so pipes and logs stay clean.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <string>

namespace seqloc::app {

class Progress {
 public:
  explicit Progress(std::string what, bool enabled = isatty(STDERR_FILENO) != 0)
      : what_(std::move(what)), enabled_(enabled), start_(Clock::now()), last_(start_) {}
  ~Progress() { finish(); }
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void update(std::size_t done, std::size_t total) {
    if (!enabled_) return;
    const auto now = Clock::now();
    if (done < total && now - last_ < std::chrono::milliseconds(100)) return;
    last_ = now;
    const double secs = std::chrono::duration<double>(now - start_).count();
    const double rate = secs > 0 ? static_cast<double>(done) / secs : 0.0;
    const double left = rate > 0 ? static_cast<double>(total - done) / rate : 0.0;
    std::fprintf(stderr, "\r%s %zu/%zu (%.0f/s, %.1f s left)   ", what_.c_str(), done, total, rate,
                 left);
    std::fflush(stderr);
    shown_ = true;
  }
  void finish() {
    if (shown_) std::fprintf(stderr, "\n");
    shown_ = false;
  }

 private:
  using Clock = std::chrono::steady_clock;
  std::string what_;
  bool enabled_;
  bool shown_ = false;
  Clock::time_point start_, last_;
};

}  // namespace seqloc::app
