// core/progress.hpp — progress of long work on stderr once it has taken more than ~2 s: a
// one-line bar when stderr is a terminal, otherwise (CI logs, pipes) a plain line every ~5 s.
#pragma once

#include <chrono>
#include <cstdio>
#include <string>

#include <unistd.h>

namespace core {

class Progress {
 public:
  Progress(bool enabled, std::string label, double total)
      : enabled_(enabled), tty_(isatty(fileno(stderr)) != 0), label_(std::move(label)), total_(total),
        start_(std::chrono::steady_clock::now()) {}
  void update(double done) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    const double el = std::chrono::duration<double>(now - start_).count();
    if (el < 2.0 || std::chrono::duration<double>(now - last_).count() < (tty_ ? 0.1 : 5.0)) return;
    last_ = now;
    const double f = total_ > 0 ? std::min(1.0, done / total_) : 1.0;
    if (!tty_) {
      std::fprintf(stderr, "%s: %.0f%% (%g of %g) after %.0f s\n", label_.c_str(), 100 * f, done, total_, el);
      return;
    }
    const int w = 30, fill = static_cast<int>(f * w);
    std::fprintf(stderr, "\r%s [%s%s] %5.1f%%  %.1f s", label_.c_str(), std::string(fill, '#').c_str(),
                 std::string(w - fill, '.').c_str(), 100 * f, el);
    shown_ = true;
  }
  void finish() {
    if (shown_ && tty_) std::fprintf(stderr, "\r\033[K");
    shown_ = false;
  }
  ~Progress() { finish(); }

 private:
  bool enabled_, tty_;
  std::string label_;
  double total_;
  std::chrono::steady_clock::time_point start_, last_{};
  bool shown_ = false;
};

}  // namespace core
