// verify/campaign/campaign_spec.cpp — see campaign_spec.hpp for the file format and the conventions.
#include "verify/campaign/campaign_spec.hpp"

#include "core/json.hpp"
#include "core/json_fields.hpp"
#include "core/random.hpp"
#include "core/text.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <map>
#include <set>
#include <stdexcept>
#include <string_view>
#include <system_error>

namespace verify {

namespace {

using core::InputError;
// ordered_json keeps the file's key order: the grid's mixed radix and the draw order follow it.
using ojson = nlohmann::ordered_json;

// Errors name the file and the field path (core/json_fields.hpp).
using Fields = core::JsonFields<ojson>;
constexpr std::size_t kEchoChars = Fields::kEchoChars;

bool is_variable_name(std::string_view s) {
  if (s.empty() || s.size() > 64) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '.' ||
           c == '[' || c == ']';
  });
}

/// Campaign names become output file names: no path separators, no "..", not hidden, not an option.
bool is_campaign_name(std::string_view s) {
  if (s.empty() || s.size() > 64 || s.front() == '.' || s.front() == '-') return false;
  if (s.find("..") != std::string_view::npos) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '.' ||
           c == '-';
  });
}

ojson parse_json(const std::string& text, const std::string& source) {
  if (text.size() > kMaxCampaignBytes) throw InputError(source + ": larger than 1 MiB");
  return core::parse_ordered_json(text, source, {kMaxCampaignDepth, kMaxCampaignObjectKeys, kEchoChars});
}

/// Reads one campaign document into a CampaignSpec; every error names source and field path.
class Reader : Fields {
 public:
  Reader(const std::string& source, const VariableCheck& known) : Fields(source), known_(known) {}

  CampaignSpec read(const ojson& root) {
    object(root, "");
    read_format(root);  // first: another format version may have other keys
    known_keys(root, "", {"format", "name", "description", "model", "scenario", "runs", "seed", "actuator", "airmode",
                          "fixed", "vary", "grid", "limits"});
    CampaignSpec s;
    s.name = string_field(root, "name", true);
    if (!is_campaign_name(s.name))
      fail("name", "must match [A-Za-z0-9_.-]{1,64}, not start with '.' or '-' and not contain \"..\", got " +
                       quote(s.name));
    s.description = string_field(root, "description", false);
    s.model = non_empty(root, "model", true);
    s.scenario = non_empty(root, "scenario", true);
    if (const std::string name = non_empty(root, "actuator", false); !name.empty()) {
      s.actuator = actuator_kind(name);
      if (!s.actuator) fail("actuator", "unknown actuator " + quote(name) + " (known: " + kActuatorChoices + ")");
    }
    if (const ojson* j = find(root, "airmode")) {
      if (!j->is_number_integer() || j->get<long long>() < 0 || j->get<long long>() > 2)
        fail("airmode", "PX4's airmode (MC_AIRMODE) is 0, 1 or 2, got " + echo(*j));
      s.airmode = static_cast<int>(j->get<long long>());
    }
    if (const ojson* j = find(root, "seed")) s.seed = seed(*j);
    if (const ojson* j = find(root, "fixed")) s.fixed = numbers_by_variable(*j, "fixed");
    if (const ojson* j = find(root, "vary")) s.vary = distributions(*j);
    if (const ojson* j = find(root, "grid")) s.grid = grid(*j);
    if (const ojson* j = find(root, "limits")) s.limits = limits(*j);
    s.runs = run_count(find(root, "runs"), s);
    return s;
  }

 private:
  void read_format(const ojson& root) const {
    const ojson* j = find(root, "format");
    if (!j) fail("format", std::string("missing (expected \"") + kCampaignFormat + "\")");
    if (!j->is_string() || j->get_ref<const std::string&>() != kCampaignFormat)
      fail("format", std::string("expected \"") + kCampaignFormat + "\", got " + echo(*j));
  }

  std::string string_field(const ojson& obj, const char* key, bool required) const {
    const ojson* j = find(obj, key);
    if (!j) {
      if (required) fail(key, "missing");
      return {};
    }
    if (!j->is_string()) fail(key, "expected a string, got " + echo(*j));
    return j->get<std::string>();
  }

  std::string non_empty(const ojson& obj, const char* key, bool required) const {
    std::string v = string_field(obj, key, required);
    if (find(obj, key) && v.empty()) fail(key, "must not be empty");
    return v;
  }

  std::uint64_t seed(const ojson& j) const {
    if (!j.is_number_unsigned()) fail("seed", "expected an unsigned integer, got " + echo(j));
    // One cap with --seed: 2^63 − 1, stored exactly as a signed 64-bit HDF5 attribute.
    if (j.get<std::uint64_t>() > kMaxSeed) fail("seed", echo(j) + " is above the largest seed 9223372036854775807 (2^63 - 1)");
    return j.get<std::uint64_t>();
  }

  /// "runs" is required without a grid and must equal the grid size with one.
  long run_count(const ojson* j, const CampaignSpec& s) const {
    if (!j) {
      if (s.grid.empty()) fail("runs", "missing (required unless a grid is given)");
      return grid_points(s);
    }
    const std::string range = "must be an integer in [1, " + std::to_string(kMaxCampaignRuns) + "], got " + echo(*j);
    if (!j->is_number_unsigned()) fail("runs", range);  // negative integers, floats, non-numbers
    const std::uint64_t v = j->get<std::uint64_t>();
    if (v < 1 || v > static_cast<std::uint64_t>(kMaxCampaignRuns)) fail("runs", range);
    const long runs = static_cast<long>(v);
    if (!s.grid.empty() && runs != grid_points(s))
      fail("runs", "the grid has " + std::to_string(grid_points(s)) + " points, got " + std::to_string(runs));
    return runs;
  }

  /// Name syntax, the caller's predicate, and one section per variable.
  void check_variable(const std::string& section, const std::string& name) {
    if (!is_variable_name(name))
      fail(section + "." + quote(name), "a variable name must match [A-Za-z0-9_.\\[\\]]{1,64}");
    const std::string path = section + "." + name;
    if (known_)
      if (const std::optional<std::string> error = known_(name)) fail(path, *error);
    const auto [it, inserted] = sections_.insert({name, section});
    if (!inserted)
      fail(path, "also given in " + it->second + " (a variable may appear in only one of fixed, vary, grid)");
  }

  std::vector<std::pair<std::string, double>> numbers_by_variable(const ojson& j, const std::string& section) {
    std::vector<std::pair<std::string, double>> out;
    for (const auto& [name, value] : object(j, section).items()) {
      check_variable(section, name);
      out.emplace_back(name, number(value, section + "." + name));
    }
    return out;
  }

  std::vector<std::pair<std::string, Distribution>> distributions(const ojson& j) {
    std::vector<std::pair<std::string, Distribution>> out;
    for (const auto& [name, value] : object(j, "vary").items()) {
      check_variable("vary", name);
      out.emplace_back(name, distribution(value, "vary." + name));
    }
    return out;
  }

  Distribution distribution(const ojson& j, const std::string& path) const {
    object(j, path);
    const ojson& d = required(j, "dist", path);
    const std::string kind = d.is_string() ? d.get<std::string>() : std::string();
    Distribution out{Dist::uniform};
    if (kind == "uniform") {
      known_keys(j, path, {"dist", "min", "max", "relative"}, " for a uniform distribution");
    } else if (kind == "normal") {
      out.dist = Dist::normal;
      known_keys(j, path, {"dist", "mean", "std", "relative"}, " for a normal distribution");
    } else if (kind == "truncated_normal") {
      out.dist = Dist::truncated_normal;
      known_keys(j, path, {"dist", "mean", "std", "min", "max", "relative"}, " for a truncated_normal distribution");
    } else {
      fail(path + ".dist", "unknown distribution " + echo(d) + " (known: uniform, normal, truncated_normal)");
    }
    if (const ojson* r = find(j, "relative")) {
      if (!r->is_boolean()) fail(path + ".relative", "expected true or false, got " + echo(*r));
      out.relative = r->get<bool>();
    }
    if (out.dist != Dist::normal) read_interval(j, path, out);
    if (out.dist != Dist::uniform) read_normal(j, path, out);
    if (out.dist == Dist::truncated_normal) check_mass(path, out);
    return out;
  }

  void read_interval(const ojson& j, const std::string& path, Distribution& d) const {
    d.a = number(required(j, "min", path), path + ".min");
    d.b = number(required(j, "max", path), path + ".max");
    if (!(d.a < d.b)) fail(path + ".min", "must be < max, got min " + echo(j["min"]) + ", max " + echo(j["max"]));
  }

  void read_normal(const ojson& j, const std::string& path, Distribution& d) const {
    d.mean = number(required(j, "mean", path), path + ".mean");
    d.std = number(required(j, "std", path), path + ".std");
    if (d.dist == Dist::normal && !(d.std >= 0)) fail(path + ".std", "must be >= 0, got " + echo(j["std"]));
    // A truncated normal with std 0 has no density to reject from.
    if (d.dist == Dist::truncated_normal && !(d.std > 0)) fail(path + ".std", "must be > 0, got " + echo(j["std"]));
  }

  void check_mass(const std::string& path, const Distribution& d) const {
    const double mass = normal_mass(d.mean, d.std, d.a, d.b);
    if (mass >= kMinTruncatedMass) return;
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3g", mass);
    fail(path, std::string("[min, max] holds probability ") + buf +
                   " of N(mean, std), less than 1e-6 (rejection sampling would not terminate)");
  }

  std::vector<std::pair<std::string, std::vector<double>>> grid(const ojson& j) {
    if (object(j, "grid").empty()) fail("grid", "empty (list at least one variable, or leave grid out)");
    std::vector<std::pair<std::string, std::vector<double>>> out;
    long points = 1;
    for (const auto& [name, list] : j.items()) {
      check_variable("grid", name);
      const std::string path = "grid." + name;
      if (!list.is_array()) fail(path, "expected an array of numbers, got " + echo(list));
      if (list.empty()) fail(path, "empty list of values");
      if (list.size() > kMaxGridValues)
        fail(path, "more than " + std::to_string(kMaxGridValues) + " values (" + std::to_string(list.size()) + ")");
      std::vector<double> values;
      values.reserve(list.size());
      for (std::size_t k = 0; k < list.size(); ++k)
        values.push_back(number(list[k], core::indexed(path, k)));
      const long size = static_cast<long>(values.size());
      if (points > kMaxGridPoints / size)  // points * size > cap, without overflow
        fail("grid", "more than " + std::to_string(kMaxGridPoints) + " grid points");
      points *= size;
      out.emplace_back(name, std::move(values));
    }
    return out;
  }

  std::vector<std::pair<std::string, double>> limits(const ojson& j) const {
    std::vector<std::pair<std::string, double>> out;
    for (const auto& [name, value] : object(j, "limits").items()) {
      if (!is_variable_name(name))
        fail("limits." + quote(name), "a check name must match [A-Za-z0-9_.\\[\\]]{1,64}");
      out.emplace_back(name, number(value, "limits." + name));
    }
    return out;
  }

  const VariableCheck& known_;
  std::map<std::string, std::string> sections_;  // variable -> the section that gave it
};

double sample(const Distribution& d, core::RandomStream& r) {
  switch (d.dist) {
    case Dist::uniform:
      return r.uniform(d.a, d.b);
    case Dist::normal:
      return d.mean + d.std * r.normal();
    case Dist::truncated_normal:
      for (long k = 0; k < kMaxRejectionAttempts; ++k) {
        const double x = d.mean + d.std * r.normal();
        if (x >= d.a && x <= d.b) return x;
      }
      throw std::runtime_error("truncated normal: no value in [min, max] after 1e8 attempts");
  }
  throw std::logic_error("draw_run: unknown distribution");
}

/// The percentile p of sorted x (R type 7: h = (n − 1) p, interpolate x[⌊h⌋], x[⌊h⌋ + 1]).
double percentile(const std::vector<double>& x, double p) {
  const double h = static_cast<double>(x.size() - 1) * p;
  const std::size_t lo = static_cast<std::size_t>(std::floor(h));
  const double f = h - static_cast<double>(lo);
  if (lo + 1 >= x.size() || f == 0) return x[lo];
  return x[lo] + f * (x[lo + 1] - x[lo]);
}

}  // namespace

double normal_mass(double mean, double std, double a, double b) {
  const double alpha = (a - mean) / std, beta = (b - mean) / std;
  const double r = 1 / std::sqrt(2.0);
  // Upper tail Q(x) = erfc(x/√2)/2, lower tail Φ(x) = erfc(−x/√2)/2.
  if (alpha >= 0) return 0.5 * (std::erfc(alpha * r) - std::erfc(beta * r));
  if (beta <= 0) return 0.5 * (std::erfc(-beta * r) - std::erfc(-alpha * r));
  return 1 - 0.5 * std::erfc(-alpha * r) - 0.5 * std::erfc(beta * r);
}

long grid_points(const CampaignSpec& spec) {
  long points = 1;
  for (const auto& g : spec.grid) points *= static_cast<long>(g.second.size());
  return points;
}

CampaignSpec parse_campaign(const std::string& text, const std::string& source, const VariableCheck& known) {
  const ojson root = parse_json(text, source);
  CampaignSpec spec = Reader(source, known).read(root);
  spec.source = source;
  spec.text = text;
  return spec;
}

CampaignSpec load_campaign_file(const std::string& path, const VariableCheck& known) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw InputError(path + ": cannot open file: " + (ec ? ec.message() : "not found"));
  if (fs::is_directory(st)) throw InputError(path + ": is a directory, not a file");
  // A FIFO or device would block or never end.
  if (!fs::is_regular_file(st)) throw InputError(path + ": is not a regular file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open file: " + std::strerror(errno));
  std::string text(kMaxCampaignBytes + 1, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  if (in.bad()) throw InputError(path + ": read error");
  text.resize(static_cast<std::size_t>(in.gcount()));
  if (text.size() > kMaxCampaignBytes) throw InputError(path + ": file is larger than 1 MiB");
  return parse_campaign(text, path, known);
}

void apply_overrides(CampaignSpec& spec, std::optional<long> runs, std::optional<std::uint64_t> seed) {
  if (runs) {
    if (!spec.grid.empty())
      throw InputError("--runs: a grid fixes the run count to " + std::to_string(grid_points(spec)));
    if (*runs < 1 || *runs > kMaxCampaignRuns)
      throw InputError("--runs: must be in [1, " + std::to_string(kMaxCampaignRuns) + "], got " +
                       std::to_string(*runs));
    spec.runs = *runs;
  }
  if (seed) spec.seed = *seed;
}

std::vector<Draw> draw_run(const CampaignSpec& spec, long i) {
  if (i < 0 || i >= spec.runs)
    throw std::out_of_range("draw_run: run " + std::to_string(i) + " outside [0, " + std::to_string(spec.runs) + ")");
  std::vector<Draw> out;
  out.reserve(spec.fixed.size() + spec.grid.size() + spec.vary.size());
  for (const auto& [name, value] : spec.fixed) out.push_back({name, value, false});
  // Mixed radix, last variable fastest: peel digits from the last variable.
  const std::size_t base = out.size();
  out.resize(base + spec.grid.size());
  long rest = i;
  for (std::size_t k = spec.grid.size(); k-- > 0;) {
    const auto& [name, values] = spec.grid[k];
    const long size = static_cast<long>(values.size());
    if (size == 0) throw std::invalid_argument("draw_run: grid." + name + " has no values");  // hand-built spec
    out[base + k] = {name, values[static_cast<std::size_t>(rest % size)], false};
    rest /= size;
  }
  core::RandomStream stream(core::stream_seed(spec.seed, static_cast<std::uint64_t>(i), 0));
  for (const auto& [name, d] : spec.vary) out.push_back({name, sample(d, stream), d.relative});
  return out;
}

MetricStats summarize(const std::vector<double>& values) {
  MetricStats s;
  std::vector<double> x;
  x.reserve(values.size());
  for (std::size_t k = 0; k < values.size(); ++k) {
    const double v = values[k];
    if (!std::isfinite(v)) {
      ++s.missing;
      continue;
    }
    // Strict comparisons: the first index wins a tie.
    if (x.empty() || v < s.min) s.min = v, s.argmin = static_cast<long>(k);
    if (x.empty() || v > s.max) s.max = v, s.argmax = static_cast<long>(k);
    x.push_back(v);
  }
  s.count = static_cast<long>(x.size());
  if (x.empty()) return s;
  // Running mean: no overflow of a sum for large same-sign values.
  for (std::size_t k = 0; k < x.size(); ++k) s.mean += (x[k] - s.mean) / static_cast<double>(k + 1);
  double ss = 0;  // two-pass: no cancellation of Σx² − n·mean²
  for (double v : x) ss += (v - s.mean) * (v - s.mean);
  s.std = x.size() > 1 ? std::sqrt(ss / static_cast<double>(x.size() - 1)) : 0.0;
  std::sort(x.begin(), x.end());
  s.p05 = percentile(x, 0.05);
  s.p50 = percentile(x, 0.50);
  s.p95 = percentile(x, 0.95);
  s.p99 = percentile(x, 0.99);
  return s;
}

nlohmann::json to_json(const MetricStats& s) {
  nlohmann::json j = {{"count", s.count}, {"missing", s.missing}, {"argmin", s.argmin}, {"argmax", s.argmax}};
  const std::pair<const char*, double> stats[] = {{"mean", s.mean}, {"std", s.std}, {"min", s.min},
                                                  {"max", s.max},   {"p05", s.p05}, {"p50", s.p50},
                                                  {"p95", s.p95},   {"p99", s.p99}};
  for (const auto& [key, value] : stats) j[key] = s.count > 0 ? nlohmann::json(value) : nlohmann::json(nullptr);
  return j;
}

}  // namespace verify
