// core/cli.hpp — CLI11 validators for numeric options: finite, in a stated range, with a
// message that names the value as given (CLI11's own range check prints 309-digit bounds and
// lets NaN through).
#pragma once

#include "core/files.hpp"

#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>
#include <string>

namespace core::cli {

/// Accepts a finite number x with lo < x (or lo <= x if `lo_closed`) and x <= hi.
inline CLI::Validator finite_in(double lo, double hi, bool lo_closed = false) {
  std::ostringstream desc;
  desc << (lo_closed ? "[" : "(") << lo << ", " << hi << "]";
  const std::string range = desc.str();
  return CLI::Validator(
      [=](std::string& s) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(s.c_str(), &end);
        if (s.empty() || end == s.c_str() || *end != '\0') return "'" + s + "' is not a number";
        if (!std::isfinite(v)) return "'" + s + "' is not finite";
        if (!(lo_closed ? v >= lo : v > lo) || !(v <= hi)) return "'" + s + "' is outside " + range;
        return {};
      },
      "NUMBER in " + range);
}

/// A finite positive number (0, hi].
inline CLI::Validator positive(double hi = std::numeric_limits<double>::max()) { return finite_in(0.0, hi); }

/// An integer count in [lo, hi].
inline CLI::Validator count_in(long lo, long hi) {
  const std::string range = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  return CLI::Validator(
      [=](std::string& s) -> std::string {
        char* end = nullptr;
        const long v = std::strtol(s.c_str(), &end, 10);
        if (s.empty() || end == s.c_str() || *end != '\0') return "'" + s + "' is not an integer";
        if (v < lo || v > hi) return "'" + s + "' is outside " + range;
        return {};
      },
      "INTEGER in " + range);
}

/// A file option: a repository-relative path of a shipped file (verify/campaigns/…, examples/…)
/// works from any directory (core::shipped_path); other values pass unchanged.
inline CLI::Validator shipped_file() {
  return CLI::Validator(
      [](std::string& s) -> std::string {
        s = core::shipped_path(s);
        return {};
      },
      "FILE");
}

}  // namespace core::cli
