// tests/test_util.hpp — small helpers shared by the test files (one definition each).
#pragma once

#include "verify/run/run.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <system_error>

#include <sys/wait.h>
#include <unistd.h>

namespace qsfv_test {

/// The whole content of a file ("" if it cannot be read).
inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// The check `name` of a run (a test failure, and an empty result, if there is none).
inline const verify::CheckResult& check(const verify::RunData& r, const std::string& name) {
  for (const auto& c : r.checks)
    if (c.name == name) return c;
  static const verify::CheckResult none{};
  ADD_FAILURE() << "no check '" << name << "' in " << r.model << "/" << r.scenario;
  return none;
}

/// A fresh directory per test ("qsfv_<test name>_<pid>" under the temporary directory), removed
/// afterwards: `path()` (also `.p`), `d / "name"` a path inside it as a string, `write(name, text)`.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    p = std::filesystem::temp_directory_path() /
        ("qsfv_" + std::string(info ? info->name() : "test") + "_" + std::to_string(::getpid()));
    std::filesystem::remove_all(p);
    std::filesystem::create_directories(p);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(p, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return p; }
  std::string operator/(const std::string& name) const { return (p / name).string(); }
  /// Writes `text` to `name` inside the directory; returns its path.
  std::string write(const std::string& name, const std::string& text) const {
    const std::string f = (p / name).string();
    std::ofstream(f) << text;
    return f;
  }
  std::string write(const std::string& name, const char* text) const { return write(name, std::string(text)); }
  /// A JSON document, indented.
  std::string write(const std::string& name, const nlohmann::json& j) const { return write(name, j.dump(2)); }
  std::filesystem::path p;
};

/// $QSFV_BUILD_DIR/verify, or "" when not run under CTest.
inline std::string verify_exe() {
  const char* dir = std::getenv("QSFV_BUILD_DIR");
  if (!dir) return {};
  const std::string exe = std::string(dir) + "/verify";
  return std::filesystem::exists(exe) ? exe : std::string{};
}

struct ExeResult {
  int code = -1;
  std::string out, err;
};

/// The exit code of a shell command line (std::system, i.e. sh -c), −1 when a signal ended it. The
/// one place the tests start a process through the shell.
inline int shell(const std::string& command_line) {
  const int st = std::system(command_line.c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/// Runs `command_line` in `cwd` through the shell, capturing stdout and stderr.
inline ExeResult run_shell(const std::string& command_line, const std::filesystem::path& cwd) {
  const std::string out = (cwd / "stdout.txt").string(), err = (cwd / "stderr.txt").string();
  ExeResult r;
  r.code = shell("cd '" + cwd.string() + "' && " + command_line + " >'" + out + "' 2>'" + err + "'");
  r.out = slurp(out);
  r.err = slurp(err);
  std::filesystem::remove(out);
  std::filesystem::remove(err);
  return r;
}

/// Runs `verify ARGS` in `cwd`, capturing stdout and stderr.
inline ExeResult run_verify(const std::string& args, const std::filesystem::path& cwd) {
  std::string cmd = "'";  // appended piecewise: GCC 12 misreads "'" + std::string&& under -Wrestrict
  cmd += verify_exe();
  cmd += "' ";
  cmd += args;
  return run_shell(cmd, cwd);
}

#define REQUIRE_VERIFY_EXE()                                                              \
  do {                                                                                    \
    if (qsfv_test::verify_exe().empty()) GTEST_FAIL() << "QSFV_BUILD_DIR/verify not found (run via ctest)"; \
  } while (0)

/// The message of the InputError that f throws (a test failure if it throws nothing or another exception).
inline std::string input_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const core::InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected core::InputError, got another exception: " << e.what();
    return {};
  }
  ADD_FAILURE() << "expected core::InputError, nothing thrown";
  return {};
}

#define EXPECT_CONTAINS(haystack, needle) \
  EXPECT_NE(std::string(haystack).find(needle), std::string::npos) << "'" << (needle) << "' not in: " << (haystack)

}  // namespace qsfv_test
