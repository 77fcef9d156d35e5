// tests/hostile_util.hpp — running a built job as a hostile user would (tests/hostile_*_test.cpp):
// in a fresh directory, with a deadline (a hang is a failure), stdout and stderr captured, an
// optional file-size limit; and what it left behind.
#pragma once

#include "test_util.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <thread>
#include <vector>

namespace qsfv_hostile {

using qsfv_test::slurp;
namespace fs = std::filesystem;
using nlohmann::json;

inline std::string build_dir() {
  const char* b = std::getenv("QSFV_BUILD_DIR");
  return b ? b : "build";
}

inline json shipped(const std::string& model, const std::string& name) {
  return json::parse(slurp(std::string(QSFV_SOURCE_DIR) + "/scenarios/" + model + "/" + name + ".json"));
}

/// A short car scenario that runs in milliseconds (the thesis circle, 2 s).
inline json short_car() {
  json j = shipped("car", "thesis-circle");
  j["name"] = "cshort";
  j["duration"] = 2;
  return j;
}

struct Result {
  int code = -1;        ///< exit status, or 128 + signal
  bool timed_out = false;
  std::string out, err;
};

/// Runs build/<job> with `args` in `cwd`; kills it after `timeout_s`. `fsize` > 0 sets
/// RLIMIT_FSIZE in the child (with `ignore_xfsz` SIGXFSZ is ignored before exec; without, the job
/// must ignore it itself, as a user's shell under `ulimit -f` leaves it at its default).
/// What a test does while the job runs (e.g. send it a signal); called every 5 ms with the pid and
/// the seconds since the start.
using WhileRunning = std::function<void(pid_t, double)>;

/// Runs the program `exe` (absolute path) as run() does; `tag` names its capture files.
inline Result run_exe(const std::string& exe, const std::string& tag, const std::vector<std::string>& args, const fs::path& cwd,
                      double timeout_s = 120, long fsize = 0, bool ignore_xfsz = true, const WhileRunning& during = {}) {
  const fs::path out = cwd / (".stdout." + tag), err = cwd / (".stderr." + tag);
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (::chdir(cwd.c_str()) != 0) ::_exit(126);
    if (!std::freopen(out.c_str(), "w", stdout) || !std::freopen(err.c_str(), "w", stderr)) ::_exit(126);
    if (fsize > 0) {
      if (ignore_xfsz) ::signal(SIGXFSZ, SIG_IGN);
      rlimit rl{static_cast<rlim_t>(fsize), static_cast<rlim_t>(fsize)};
      ::setrlimit(RLIMIT_FSIZE, &rl);
    }
    std::vector<std::string> a = {exe};
    a.insert(a.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& s : a) argv.push_back(s.data());
    argv.push_back(nullptr);
    ::execv(exe.c_str(), argv.data());
    ::_exit(127);
  }
  Result r;
  const auto t0 = std::chrono::steady_clock::now();
  int status = 0;
  for (;;) {
    const pid_t w = ::waitpid(pid, &status, WNOHANG);
    if (w == pid) break;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (during) during(pid, elapsed);
    if (elapsed > timeout_s) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      r.timed_out = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = slurp(out);
  r.err = slurp(err);
  fs::remove(out);
  fs::remove(err);
  return r;
}

inline Result run(const std::string& job, const std::vector<std::string>& args, const fs::path& cwd, double timeout_s = 120,
                  long fsize = 0, bool ignore_xfsz = true, const WhileRunning& during = {}) {
  return run_exe(fs::absolute(fs::path(build_dir()) / job).string(), job, args, cwd, timeout_s, fsize, ignore_xfsz, during);
}

/// Every entry below `dir` (recursively), as relative paths; empty if `dir` does not exist.
inline std::vector<std::string> entries(const fs::path& dir) {
  std::vector<std::string> v;
  std::error_code ec;
  if (!fs::exists(dir, ec)) return v;
  for (const auto& e : fs::recursive_directory_iterator(dir)) v.push_back(fs::relative(e.path(), dir).string());
  std::sort(v.begin(), v.end());
  return v;
}

inline std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += x + " ";
  return s;
}

/// A fresh directory per test.
class Sandbox {
 public:
  Sandbox() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string n = std::string(info->test_suite_name()) + "_" + info->name();
    for (char& c : n)
      if (c == '/') c = '_';
    path_ = fs::temp_directory_path() / ("qsfv_hostile_" + n + "_" + std::to_string(::getpid()));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~Sandbox() {
    std::error_code ec;
    fs::permissions(path_, fs::perms::owner_all, fs::perm_options::add, ec);
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }
  fs::path write(const std::string& name, const std::string& text) const {
    const fs::path p = path_ / name;
    fs::create_directories(p.parent_path());
    std::ofstream(p) << text;
    return p;
  }
  fs::path write(const std::string& name, const json& j) const { return write(name, j.dump(2)); }

 private:
  fs::path path_;
};

}  // namespace qsfv_hostile
