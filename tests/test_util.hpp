// tests/test_util.hpp — small helpers shared by the test files (one definition each).
#pragma once

#include "verify/run.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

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

}  // namespace qsfv_test
