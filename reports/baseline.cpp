#include "reports/baseline.hpp"

#include "core/json.hpp"
#include "core/json_fields.hpp"
#include "core/text.hpp"

#include "reports/util.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>

namespace reports {

namespace {

using nlohmann::json;

json number_json(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  return v;
}

using Fields = core::JsonFields<json>;

/// A number, or "nan", "inf", "-inf" (JSON has no spelling for them).
double number_from(const Fields& F, const json& j, const std::string& path) {
  if (j.is_number()) return j.get<double>();
  if (j.is_string()) {
    const std::string s = j.get<std::string>();
    if (s == "nan") return std::nan("");
    if (s == "inf") return HUGE_VAL;
    if (s == "-inf") return -HUGE_VAL;
  }
  F.fail(path, "expected a number (or \"nan\", \"inf\", \"-inf\"), got " + Fields::echo(j));
}

/// A tolerance: finite and ≥ 0.
double tolerance_from(const Fields& F, const json& metric, const char* key, const std::string& path) {
  const std::string p = Fields::join(path, key);
  const double v = number_from(F, F.required(metric, key, path), p);
  if (!(v >= 0) || !std::isfinite(v)) F.fail(p, "must be finite and >= 0, got " + core::fmt_g(v));
  return v;
}

}  // namespace

BaselineMetric default_metric(double value, double rtol, bool exact, double limit) {
  if (exact) return {value, 0.0, 0.0};
  const double r = rtol > 0 ? rtol : kDefaultRtol;
  double abs_tol = std::max(kAbsTolPerRtol * r, kAbsTolFloor);
  if (std::isfinite(limit) && limit != 0 && std::abs(value) < kNoiseBelowLimit * std::abs(limit))
    abs_tol = std::max(abs_tol, kAbsTolPerLimit * std::abs(limit));
  return {value, abs_tol, kDefaultRelTol};
}

Baseline make_baseline(const Metrics& metrics) {
  Baseline b;
  for (const auto& [name, m] : metrics) b.metrics[name] = default_metric(m.value, m.rtol, m.exact, m.limit);
  return b;
}

Baseline parse_baseline(const std::string& text, const std::string& where) {
  const json j = core::parse_json(text, where);
  const Fields F(where);
  F.object(j, "");
  const json* format = Fields::find(j, "format");
  if (!format) F.fail("format", std::string("missing (expected \"") + kBaselineFormat + "\")");
  if (!format->is_string() || format->get<std::string>() != kBaselineFormat)
    F.fail("format", std::string("expected \"") + kBaselineFormat + "\", got " + Fields::echo(*format));
  const json& metrics = F.object(F.required(j, "metrics", ""), "metrics");
  Baseline b;
  for (auto it = metrics.begin(); it != metrics.end(); ++it) {
    const std::string key = "metrics." + it.key();
    F.object(*it, key);
    F.known_keys(*it, key, {"value", "abs_tol", "rel_tol"});
    BaselineMetric m;
    m.value = number_from(F, F.required(*it, "value", key), key + ".value");
    m.abs_tol = tolerance_from(F, *it, "abs_tol", key);
    m.rel_tol = tolerance_from(F, *it, "rel_tol", key);
    b.metrics[it.key()] = m;
  }
  return b;
}

Baseline load_baseline(const std::string& path) {
  return parse_baseline(read_file(path), path);
}

std::string baseline_json(const Baseline& b) {
  json j;
  j["format"] = kBaselineFormat;
  j["tolerance_rule"] =
      "a metric holds when |now - value| <= abs_tol + rel_tol*|value|. --update-baseline sets rel_tol = 1e-6 and "
      "abs_tol = max(1000*rtol, 1e-12), rtol = the run's CVODE relative tolerance (abs_tol = 1e-7 at rtol 1e-10), and "
      "at least 1e-2*|limit| for a check value below 1e-2*|limit|: values at the level of integration noise may move "
      "across machines, real changes exceed it; *.pass flags are exact (abs_tol = rel_tol = 0). See "
      "reports/baseline.hpp.";
  json m = json::object();
  for (const auto& [name, e] : b.metrics)
    m[name] = {{"value", number_json(e.value)}, {"abs_tol", number_json(e.abs_tol)}, {"rel_tol", number_json(e.rel_tol)}};
  j["metrics"] = m;
  return j.dump(2) + "\n";
}

void save_baseline(const Baseline& b, const std::string& path) { write_file_atomic(path, baseline_json(b)); }

const char* to_string(Verdict v) {
  switch (v) {
    case Verdict::ok: return "ok";
    case Verdict::regression: return "REGRESSION";
    case Verdict::missing: return "missing";
    case Verdict::added: return "new";
  }
  return "?";
}

bool within_tolerance(double now, const BaselineMetric& base) {
  if (std::isnan(base.value) || std::isnan(now)) return std::isnan(base.value) && std::isnan(now);
  if (std::isinf(base.value) || std::isinf(now)) return base.value == now;
  return std::abs(now - base.value) <= base.abs_tol + base.rel_tol * std::abs(base.value);
}

std::vector<Comparison> compare(const Baseline& baseline, const Metrics& now) {
  std::set<std::string> names;
  for (const auto& [k, v] : baseline.metrics) names.insert(k);
  for (const auto& [k, v] : now) names.insert(k);
  std::vector<Comparison> out;
  for (const auto& name : names) {
    Comparison c;
    c.metric = name;
    const auto b = baseline.metrics.find(name);
    const auto n = now.find(name);
    if (b != baseline.metrics.end()) {
      c.baseline = b->second.value;
      c.tolerance = b->second.abs_tol + b->second.rel_tol * std::abs(b->second.value);
    }
    if (n != now.end()) c.now = n->second.value;
    if (c.baseline && c.now) {
      c.difference = *c.now - *c.baseline;
      c.verdict = within_tolerance(*c.now, b->second) ? Verdict::ok : Verdict::regression;
    } else if (c.baseline) {
      c.verdict = Verdict::missing;
    } else {
      c.verdict = Verdict::added;
    }
    out.push_back(c);
  }
  return out;
}

bool fails(const std::vector<Comparison>& cmp) {
  return std::any_of(cmp.begin(), cmp.end(), [](const Comparison& c) {
    return c.verdict == Verdict::regression || c.verdict == Verdict::missing;
  });
}

Baseline restrict_to(const Baseline& baseline, const std::vector<std::string>& ids, std::vector<std::string>* skipped) {
  Baseline out;
  std::set<std::string> other;
  for (const auto& [name, m] : baseline.metrics) {
    const bool given = std::any_of(ids.begin(), ids.end(), [&](const std::string& id) {
      return name.size() > id.size() && name.compare(0, id.size(), id) == 0 && name[id.size()] == '.';
    });
    if (given)
      out.metrics[name] = m;
    else
      other.insert(name.substr(0, name.find('.')));
  }
  if (skipped) skipped->assign(other.begin(), other.end());
  return out;
}

std::string regression_summary(const std::vector<Comparison>& cmp) {
  std::size_t n[4] = {0, 0, 0, 0};
  for (const auto& c : cmp) ++n[static_cast<int>(c.verdict)];
  return std::to_string(cmp.size()) + " metrics: " + std::to_string(n[0]) + " ok, " + std::to_string(n[1]) +
         " REGRESSION, " + std::to_string(n[2]) + " missing, " + std::to_string(n[3]) + " new — " +
         (fails(cmp) ? "FAIL" : "pass");
}

std::string regression_table_text(const std::vector<Comparison>& cmp, bool only_not_ok) {
  std::size_t w = 6;
  for (const auto& c : cmp) w = std::max(w, c.metric.size());
  std::string out;
  char line[1024];
  std::snprintf(line, sizeof line, "%-*s  %17s  %17s  %11s  %10s  %s\n", static_cast<int>(w), "metric", "baseline", "now",
                "difference", "tolerance", "verdict");
  out += line;
  for (const auto& c : cmp) {
    if (only_not_ok && c.verdict == Verdict::ok) continue;
    const std::string b = c.baseline ? fmt_g(*c.baseline, 10) : "-";
    const std::string n = c.now ? fmt_g(*c.now, 10) : "-";
    const std::string d = (c.baseline && c.now) ? fmt_g(c.difference, 3) : "-";
    const std::string t = c.baseline ? fmt_g(c.tolerance, 3) : "-";
    std::snprintf(line, sizeof line, "%-*s  %17s  %17s  %11s  %10s  %s\n", static_cast<int>(w), c.metric.c_str(), b.c_str(),
                  n.c_str(), d.c_str(), t.c_str(), to_string(c.verdict));
    out += line;
  }
  out += regression_summary(cmp) + "\n";
  return out;
}

}  // namespace reports
