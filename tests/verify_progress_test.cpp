// core/progress.hpp, the progress of long work in every job (verify, domain, gain_opt, report):
// when stderr is not a terminal (CI logs, pipes) it prints plain lines, none in the first ~2 s,
// then at most one per ~5 s; disabled (--quiet) it prints nothing.
#include "core/progress.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include <fcntl.h>
#include <unistd.h>

namespace {

/// stderr redirected to a file for the lifetime of the object; text() reads what was written.
class CapturedStderr {
 public:
  CapturedStderr() : path_(std::filesystem::temp_directory_path() / ("qsfv-progress-" + std::to_string(::getpid()))) {
    std::fflush(stderr);
    saved_ = ::dup(2);
    const int fd = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    ::dup2(fd, 2);
    ::close(fd);
  }
  ~CapturedStderr() {
    restore();
    std::filesystem::remove(path_);
  }
  std::string text() {
    restore();
    std::ifstream in(path_);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }

 private:
  void restore() {
    if (saved_ < 0) return;
    std::fflush(stderr);
    ::dup2(saved_, 2);
    ::close(saved_);
    saved_ = -1;
  }
  std::filesystem::path path_;
  int saved_ = -1;
};

TEST(Progress, PlainLinesWhenNotATerminal) {
  CapturedStderr cap;
  core::Progress on(true, "job", 10.0), off(false, "quiet", 10.0);
  on.update(1);  // within the first 2 s: silent
  std::this_thread::sleep_for(std::chrono::milliseconds(2100));
  on.update(5);  // a line
  on.update(6);  // within 5 s of the last line: silent
  off.update(5);
  on.finish();
  const std::string t = cap.text();
  EXPECT_EQ(t, "job: 50% (5 of 10) after 2 s\n");
}

}  // namespace
