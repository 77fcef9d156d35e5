// tests/report_test.cpp — the `report` job (reports/): inputs, figures, Markdown/HTML, baseline.
//
//   * baseline comparison logic: pass, regression (just inside / just outside the tolerance),
//     missing metric (fails), new metric (reported, does not fail), NaN; the default tolerance
//     rule (noise passes, a real change fails); baseline JSON round trip and its error messages
//   * inputs: format rejection (unknown format, no format, not HDF5, missing file) naming the
//     file and the format, exit 2 and nothing written; inconsistent datasets
//   * figures for a small run written here with core::h5::Writer following the qsfv-run/1
//     schema: the files exist, are non-empty PNG/SVG, and their count is right (SLS 6, car 5),
//     domain heat map and gain_opt convergence plot
//   * the Markdown is valid: every linked file exists, every table row has the header's columns;
//     the HTML embeds one data-URI PNG per figure
//   * CI: a check value moved beyond its tolerance makes `--check` exit 1 (small run files, and
//     the real `verify` output when the executable is built); --only-given skips the baseline's
//     other runs (and counts them); the baseline's runs are exactly what tests/regression.sh runs
//   * figures' numbers: the designed decay of repeated poles against its closed form, the error
//     floor, thresholds inside the frame, human indicator labels, the thrust limit of rotor
//     models, distinct styles per channel, the horizontal and 3-D paths (NED and planar)
//   * qsfv-run/1 and qsfv-run/2 both load (names/units from the file or the registry)
//   * domain check / trajectory / slice files: soundness rows, margins, curves, axis units
#include "test_util.hpp"
#include "reports/baseline.hpp"
#include "reports/document.hpp"
#include "reports/figures.hpp"
#include "reports/inputs.hpp"
#include "reports/report.hpp"
#include "reports/util.hpp"
#include "models/rotors.hpp"
#include "registry/registry.hpp"
#include "verify/campaign/campaign.hpp"
#include "core/h5io.hpp"
#include "verify/config/scenario.hpp"

#include "reports/figure_parts.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <tuple>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using reports::Baseline;
using reports::BaselineMetric;
using reports::Comparison;
using reports::Measured;
using reports::Metrics;
using reports::Verdict;

// ---------------------------------------------------------------------------------------------
// Small input files following the schemas.

struct RunSpec {
  std::string model = "sls";
  std::string scenario = "tiny";
  double linearity = 2.7e-10;
  bool with_energy_check = true;
  std::size_t N = 41;
};

/// A small but complete qsfv-run/1 file (the layout of verify/run/run.cpp write_run_h5).
void write_run(const std::string& path, const RunSpec& s) {
  const bool sls = s.model == "sls";
  const std::size_t n = sls ? 16 : 4, m = sls ? 4 : 2, nz = sls ? 16 : 4, N = s.N;
  std::vector<double> t(N);
  for (std::size_t k = 0; k < N; ++k) t[k] = 0.25 * static_cast<double>(k);
  core::h5::RowMatrix x(N, n), u(N, m), y(N, m), yd(N, m), z(N, nz), zl(N, nz), rotor(N, 4);
  for (std::size_t k = 0; k < N; ++k) {
    const auto kk = static_cast<Eigen::Index>(k);
    for (Eigen::Index j = 0; j < static_cast<Eigen::Index>(n); ++j) x(kk, j) = 0.1 * std::sin(t[k] + static_cast<double>(j));
    for (Eigen::Index j = 0; j < static_cast<Eigen::Index>(m); ++j) u(kk, j) = 1.0 + 0.2 * std::cos(t[k] * (1.0 + static_cast<double>(j)));
    for (Eigen::Index j = 0; j < static_cast<Eigen::Index>(m); ++j) {
      yd(kk, j) = std::sin(0.3 * t[k]);
      y(kk, j) = yd(kk, j) + 0.5 * std::exp(-t[k]) * (j % 2 ? -1.0 : 1.0);
    }
    for (Eigen::Index j = 0; j < static_cast<Eigen::Index>(nz); ++j) {
      zl(kk, j) = std::exp(-1.5 * t[k]) * (1.0 + 0.1 * static_cast<double>(j));
      z(kk, j) = zl(kk, j) + 1e-12 * std::sin(10 * t[k] + static_cast<double>(j));
    }
    for (Eigen::Index j = 0; j < 4; ++j) rotor(kk, j) = 0.5 + 0.2 * std::sin(t[k] + static_cast<double>(j));
  }
  core::h5::Writer w(path);
  w.attr("/", "format", "qsfv-run/1");
  w.attr("/", "model", s.model);
  w.attr("/", "scenario", s.scenario);
  w.attr("/", "qsfv_version", "test");
  w.attr("/", "created", "2024-01-01T00:00:00Z");
  w.attr("/", "output", sls ? "centre" : "flat");
  w.attr("/", "pass", 1);
  w.attr("/", "completed", 1);
  w.attr("/", "stop_reason", "");
  w.attr("/params", sls ? "m_Q" : "l", sls ? 1.6 : 1.0);
  w.attr("/controller", "output", sls ? "centre" : "flat");
  w.attr("/controller", "orders", sls ? std::vector<int>{6, 6, 2, 2} : std::vector<int>{1, 3});
  w.attr("/controller", "poles", std::vector<double>(nz, -1.5));
  w.attr("/controller", "poles_imag", std::vector<double>(nz, 0.0));
  w.attr("/controller", "designed_rate", 1.5);
  w.attr("/solver", "method", "adams");
  w.attr("/solver", "rtol", 1e-10);
  w.attr("/solver", "atol", 1e-12);
  w.attr("/solver", "steps", 123);
  w.attr("/solver", "rhs_evals", 456);
  w.attr("/solver", "wall_s", 0.01);
  w.dataset("/t", t);
  w.dataset("/x", x);
  w.dataset("/u", u);
  w.dataset("/y", y);
  w.dataset("/yd", yd);
  w.dataset("/z", z);
  w.dataset("/z_lin", zl);
  if (sls) w.dataset("/rotor", rotor);
  std::vector<double> m1(N), m2(N);
  for (std::size_t k = 0; k < N; ++k) m1[k] = 0.9 + 0.05 * std::sin(t[k]), m2[k] = 1e-3 * (2.0 + std::sin(t[k]));
  w.dataset("/margins/cos_phi", m1);
  w.attr("/margins", "threshold_cos_phi", 0.1);
  w.attr("/margins", "description_cos_phi", "|cos φ| (roll chart)");
  w.dataset("/margins/sigma_min", m2);
  w.attr("/margins", "threshold_sigma_min", 1e-9);
  w.attr("/margins", "description_sigma_min", "σ_min(D°) of the decoupling matrix");
  auto check = [&](const std::string& name, double value, double limit, bool pass, const std::string& detail) {
    w.attr("/checks", name + "_value", value);
    w.attr("/checks", name + "_limit", limit);
    w.attr("/checks", name + "_pass", pass ? 1 : 0);
    w.attr("/checks", name + "_detail", detail);
  };
  check("completed", t.back(), t.back(), true, "reached the end");
  check("linearity", s.linearity, 1e-6, s.linearity <= 1e-6, "max |z - z_lin| (a | pipe and _underscores_)");
  check("decay", 3e-11, 0.05, true, "relative deviation");
  check("inputs", 0.0, 0.0, true, "within [0, 1]");
  if (s.with_energy_check) check("energy", 1.2e-12, 1e-6, true, "energy balance");
  w.commit();
}

void write_domain(const std::string& path) {
  const std::size_t nx = 12, ny = 9;
  std::vector<double> ax(nx), ay(ny), map(ny * nx);
  for (std::size_t j = 0; j < nx; ++j) ax[j] = -1.0 + 2.0 * static_cast<double>(j) / (nx - 1);
  for (std::size_t i = 0; i < ny; ++i) ay[i] = 0.5 * static_cast<double>(i);
  for (std::size_t i = 0; i < ny; ++i)
    for (std::size_t j = 0; j < nx; ++j) map[i * nx + j] = (i == 3 && j == 4) ? std::nan("") : ax[j] * ax[j] + ay[i];
  core::h5::Writer w(path);
  w.attr("/", "format", "qsfv-domain/1");
  w.attr("/", "model", "sls");
  w.attr("/", "heatmap", "/slice/cos_phi");
  w.dataset("/slice/cos_phi", ny, nx, map);
  w.attr("/slice/cos_phi", "label", "cos φ");
  w.dataset("/axis_x", ax);
  w.attr("/axis_x", "label", "α");
  w.attr("/axis_x", "units", "rad");
  w.dataset("/axis_y", ay);
  w.commit();
}

void write_gainopt(const std::string& path) {
  std::vector<double> obj(30);
  for (std::size_t i = 0; i < obj.size(); ++i) obj[i] = 10.0 * std::exp(-0.2 * static_cast<double>(i)) + 0.5 * ((i * 7) % 3);
  core::h5::Writer w(path);
  w.attr("/", "format", "qsfv-gainopt/1");
  w.attr("/", "algorithm", "LN_COBYLA");
  w.dataset("/history/objective", obj);
  std::vector<double> feasible(obj.size(), 1.0);
  feasible[3] = feasible[7] = 0.0;
  w.dataset("/history/feasible", feasible);
  w.commit();
}

void write_format(const std::string& path, const std::string& format) {
  core::h5::Writer w(path);
  if (!format.empty()) w.attr("/", "format", format);
  w.dataset("/t", std::vector<double>{0, 1});
  w.commit();
}

class ReportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           (std::string("qsfv_report_") + info->test_suite_name() + "_" + info->name() + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  /// Kept on failure, or always with QSFV_KEEP_TEST_OUTPUT set (to look at the figures).
  void TearDown() override {
    if (!HasFailure() && std::getenv("QSFV_KEEP_TEST_OUTPUT") == nullptr) fs::remove_all(dir_);
  }
  std::string file(const std::string& name) const { return (dir_ / name).string(); }

  /// reports::run with stdout/stderr captured.
  int run(reports::Options o) {
    out_.str("");
    err_.str("");
    if (o.out_dir == "qsfv-out/report") o.out_dir = file("out");  // the default: into the test directory
    const int rc = reports::run(o, out_, err_);
    return rc;
  }
  static bool have_gnuplot() { return !reports::find_executable("gnuplot").empty(); }

  fs::path dir_;
  std::ostringstream out_, err_;
};

std::vector<fs::path> files_with_ext(const fs::path& dir, const std::string& ext) {
  std::vector<fs::path> out;
  if (!fs::exists(dir)) return out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ext) out.push_back(e.path());
  return out;
}

using qsfv_test::slurp;

/// Columns of a Markdown table row: unescaped '|' separators minus one.
int md_columns(const std::string& row) {
  int pipes = 0;
  bool in_code = false;
  for (std::size_t i = 0; i < row.size(); ++i) {
    if (row[i] == '\\') {
      ++i;
      continue;
    }
    if (row[i] == '`') in_code = !in_code;
    if (row[i] == '|') ++pipes;
  }
  return pipes - 1;
}

/// Every link in index.md exists relative to its directory; every table row has the
/// header's number of columns. Returns the number of links.
std::size_t expect_valid_markdown(const fs::path& md_path) {
  const std::string md = slurp(md_path);
  EXPECT_FALSE(md.empty());
  const auto links = reports::markdown_links(md);
  for (const auto& l : links) EXPECT_TRUE(fs::exists(md_path.parent_path() / l)) << "broken link: " << l;
  std::istringstream lines(md);
  std::string line;
  int cols = -1;
  while (std::getline(lines, line)) {
    if (line.rfind("|", 0) == 0) {
      const int c = md_columns(line);
      if (cols < 0) cols = c;
      EXPECT_EQ(c, cols) << "table row with " << c << " columns, header has " << cols << ": " << line;
    } else {
      cols = -1;
    }
  }
  return links.size();
}

// ---------------------------------------------------------------------------------------------
// Baseline comparison logic.

Baseline baseline_of(std::initializer_list<std::pair<std::string, BaselineMetric>> l) {
  Baseline b;
  for (const auto& [k, v] : l) b.metrics[k] = v;
  return b;
}

TEST(BaselineCompare, EqualMetricsPass) {
  const Baseline b = baseline_of({{"a.x", {1.5, 1e-8, 1e-6}}, {"a.y", {0.0, 1e-8, 1e-6}}});
  const Metrics now{{"a.x", Measured{1.5, 1e-10, ""}}, {"a.y", Measured{0.0, 1e-10, ""}}};
  const auto cmp = reports::compare(b, now);
  ASSERT_EQ(cmp.size(), 2u);
  for (const auto& c : cmp) EXPECT_EQ(c.verdict, Verdict::ok) << c.metric;
  EXPECT_FALSE(reports::fails(cmp));
  EXPECT_NE(reports::regression_summary(cmp).find("2 ok"), std::string::npos);
}

TEST(BaselineCompare, RegressionBeyondTolerance) {
  // tolerance = abs_tol + rel_tol * |baseline| = 1e-8 + 1e-6 * 10 = 1.001e-5
  const Baseline b = baseline_of({{"r.m", {10.0, 1e-8, 1e-6}}});
  const auto inside = reports::compare(b, {{"r.m", Measured{10.0 + 1.0e-5, 0, ""}}});
  EXPECT_EQ(inside[0].verdict, Verdict::ok);
  EXPECT_NEAR(inside[0].tolerance, 1.001e-5, 1e-15);
  const auto outside = reports::compare(b, {{"r.m", Measured{10.0 - 1.01e-5, 0, ""}}});
  EXPECT_EQ(outside[0].verdict, Verdict::regression);
  EXPECT_NEAR(outside[0].difference, -1.01e-5, 1e-12);
  EXPECT_TRUE(reports::fails(outside));
  const std::string table = reports::regression_table_text(outside);
  EXPECT_NE(table.find("REGRESSION"), std::string::npos);
  EXPECT_NE(table.find("r.m"), std::string::npos);
}

TEST(BaselineCompare, MissingMetricFails) {
  const Baseline b = baseline_of({{"a.x", {1.0, 1e-8, 1e-6}}, {"a.gone", {2.0, 1e-8, 1e-6}}});
  const auto cmp = reports::compare(b, {{"a.x", Measured{1.0, 0, ""}}});
  ASSERT_EQ(cmp.size(), 2u);
  EXPECT_EQ(cmp[0].metric, "a.gone");
  EXPECT_EQ(cmp[0].verdict, Verdict::missing);
  EXPECT_FALSE(cmp[0].now.has_value());
  EXPECT_TRUE(reports::fails(cmp));
  EXPECT_NE(reports::regression_table_text(cmp).find("missing"), std::string::npos);
}

TEST(BaselineCompare, NewMetricIsReportedButDoesNotFail) {
  const Baseline b = baseline_of({{"a.x", {1.0, 1e-8, 1e-6}}});
  const auto cmp = reports::compare(b, {{"a.x", Measured{1.0, 0, ""}}, {"a.new", Measured{3.0, 0, ""}}});
  ASSERT_EQ(cmp.size(), 2u);
  EXPECT_EQ(cmp[0].metric, "a.new");
  EXPECT_EQ(cmp[0].verdict, Verdict::added);
  EXPECT_STREQ(reports::to_string(cmp[0].verdict), "new");
  EXPECT_FALSE(reports::fails(cmp));
}

TEST(BaselineCompare, NonFiniteValues) {
  const BaselineMetric nan{std::nan(""), 1e-8, 1e-6}, one{1.0, 1e-8, 1e-6}, inf{HUGE_VAL, 0, 0};
  EXPECT_TRUE(reports::within_tolerance(std::nan(""), nan));
  EXPECT_FALSE(reports::within_tolerance(1.0, nan));
  EXPECT_FALSE(reports::within_tolerance(std::nan(""), one));
  EXPECT_TRUE(reports::within_tolerance(HUGE_VAL, inf));
  EXPECT_FALSE(reports::within_tolerance(-HUGE_VAL, inf));
  EXPECT_FALSE(reports::within_tolerance(HUGE_VAL, one));
}

TEST(BaselineCompare, DefaultToleranceRule) {
  // At rtol 1e-10: abs_tol = 1000 * rtol = 1e-7, rel_tol = 1e-6.
  const BaselineMetric lin = reports::default_metric(2.7e-10, 1e-10);
  EXPECT_DOUBLE_EQ(lin.abs_tol, 1e-7);
  EXPECT_DOUBLE_EQ(lin.rel_tol, 1e-6);
  EXPECT_TRUE(reports::within_tolerance(2.7e-9, lin)) << "10x numerical noise must not fail";
  EXPECT_TRUE(reports::within_tolerance(2e-8, lin)) << "noise at the level seen in sls/figure8 must not fail";
  EXPECT_TRUE(reports::within_tolerance(0.0, lin));
  EXPECT_FALSE(reports::within_tolerance(1e-6, lin)) << "linearization no longer exact must fail";
  // A value two decades below its check limit may move by 1e-2 of the limit (decay: 0.05 -> 5e-4) …
  const BaselineMetric decay = reports::default_metric(1.8e-4, 1e-10, false, 0.05);
  EXPECT_DOUBLE_EQ(decay.abs_tol, 5e-4);
  EXPECT_TRUE(reports::within_tolerance(3.0e-4, decay)) << "identification noise (rtol changed by 0.01 %) must not fail";
  EXPECT_TRUE(reports::within_tolerance(1.0e-4, decay));
  EXPECT_FALSE(reports::within_tolerance(0.1, decay)) << "gains 10 % slower than designed must fail";
  EXPECT_FALSE(reports::within_tolerance(5e-3, decay)) << "a tenth of the limit is not noise";
  // … but not a value near its limit, and limits below the 1000·rtol floor change nothing.
  EXPECT_DOUBLE_EQ(reports::default_metric(2e-5, 1e-10, false, 1e-3).abs_tol, 1e-7);
  EXPECT_DOUBLE_EQ(reports::default_metric(5.15e-6, 1e-10, false, 1e-3).abs_tol, 1e-5);
  EXPECT_DOUBLE_EQ(reports::default_metric(2.7e-10, 1e-10, false, 1e-6).abs_tol, 1e-7);
  // Pass flags are exact.
  const BaselineMetric flag = reports::default_metric(1.0, 1e-10, true);
  EXPECT_EQ(flag.abs_tol, 0.0);
  EXPECT_EQ(flag.rel_tol, 0.0);
  EXPECT_FALSE(reports::within_tolerance(0.0, flag));
  // Physical values are guarded relatively.
  const BaselineMetric margin = reports::default_metric(9.99968, 1e-10);
  EXPECT_TRUE(reports::within_tolerance(9.99968 * (1 + 5e-7), margin));
  EXPECT_FALSE(reports::within_tolerance(9.99968 * (1 + 5e-6), margin));
  // A saturation starting (inputs check 0 -> 1e-4) fails.
  EXPECT_FALSE(reports::within_tolerance(1e-4, reports::default_metric(0.0, 1e-10)));
  // Unknown rtol: the default 1e-10; the floor 1e-12 for very tight tolerances.
  EXPECT_DOUBLE_EQ(reports::default_metric(1.0, 0).abs_tol, 1e-7);
  EXPECT_DOUBLE_EQ(reports::default_metric(1.0, 1e-16).abs_tol, 1e-12);
}

TEST_F(ReportTest, BaselineJsonRoundTrip) {
  Baseline b = baseline_of({{"x.a", {2.730279752283238e-10, 1e-8, 1e-6}}, {"x.b", {std::nan(""), 1e-8, 1e-6}}});
  reports::save_baseline(b, file("b.json"));
  EXPECT_FALSE(fs::exists(file("b.json.tmp")));
  const Baseline r = reports::load_baseline(file("b.json"));
  ASSERT_EQ(r.metrics.size(), 2u);
  EXPECT_EQ(r.metrics.at("x.a").value, 2.730279752283238e-10);  // round-trip precision
  EXPECT_TRUE(std::isnan(r.metrics.at("x.b").value));
  const auto j = nlohmann::json::parse(slurp(file("b.json")));
  EXPECT_EQ(j["format"], "qsfv-baseline/1");
  EXPECT_TRUE(j.contains("tolerance_rule"));
}

TEST(BaselineParse, ErrorsNameTheFileAndWhere) {
  auto msg = [](const std::string& text) -> std::string {
    try {
      reports::parse_baseline(text, "b.json");
    } catch (const reports::InputError& e) {
      return e.what();
    }
    return "no error";
  };
  const std::string syntax = msg("{\n  \"format\": \"qsfv-baseline/1\",\n  \"metrics\": {,}\n}");
  EXPECT_NE(syntax.find("b.json: malformed JSON: "), std::string::npos) << syntax;
  EXPECT_NE(syntax.find("at line 3, column"), std::string::npos) << syntax;
  // 10⁵ nested brackets: refused while parsing (the one JSON reader, core/json.hpp), no stack overflow.
  EXPECT_EQ(msg(std::string(100000, '[') + std::string(100000, ']')), "b.json: nesting deeper than 64 levels");
  // One message format with every input file (core/json_fields.hpp): "FILE: field 'PATH': WHAT".
  EXPECT_EQ(msg(R"({"format": "other/1", "metrics": {}})"),
            "b.json: field 'format': expected \"qsfv-baseline/1\", got \"other/1\"");
  EXPECT_EQ(msg(R"({"metrics": {}})"), "b.json: field 'format': missing (expected \"qsfv-baseline/1\")");
  EXPECT_EQ(msg("[1]"), "b.json: top level: expected an object, got an array");
  EXPECT_EQ(msg(R"({"format": "qsfv-baseline/1"})"), "b.json: field 'metrics': missing");
  EXPECT_EQ(msg(R"({"format": "qsfv-baseline/1", "metrics": {"a": {"value": 1, "abs_tol": 0}}})"),
            "b.json: field 'metrics.a.rel_tol': missing");
  EXPECT_EQ(msg(R"({"format": "qsfv-baseline/1", "metrics": {"a": {"value": 1, "abs_tol": -1, "rel_tol": 0}}})"),
            "b.json: field 'metrics.a.abs_tol': must be finite and >= 0, got -1");
  EXPECT_EQ(msg(R"({"format": "qsfv-baseline/1", "metrics": {"a": {"value": "x", "abs_tol": 0, "rel_tol": 0}}})"),
            "b.json: field 'metrics.a.value': expected a number (or \"nan\", \"inf\", \"-inf\"), got \"x\"");
  EXPECT_EQ(msg(R"({"format": "qsfv-baseline/1", "metrics": {"a": {"value": 1, "abs_tol": 0, "rel_tol": 0, "reltol": 1}}})"),
            "b.json: field 'metrics.a.reltol': unknown field (known: value, abs_tol, rel_tol)");
  // A value is echoed bounded: a 10⁵-element array is named by its type, not dumped.
  std::string big = "[1";
  for (int i = 0; i < 100000; ++i) big += ",1";
  big += "]";
  EXPECT_EQ(msg(R"({"format": "qsfv-baseline/1", "metrics": {"a": {"value": )" + big + R"(, "abs_tol": 0, "rel_tol": 0}}})"),
            "b.json: field 'metrics.a.value': expected a number (or \"nan\", \"inf\", \"-inf\"), got an array");
}

// ---------------------------------------------------------------------------------------------
// Inputs and format rejection.

TEST_F(ReportTest, ReadsRunFile) {
  write_run(file("r.h5"), {});
  const auto in = reports::load_input(file("r.h5"));
  const auto& r = std::get<reports::RunFile>(in);
  EXPECT_EQ(r.id(), "sls-tiny");
  EXPECT_EQ(r.t.size(), 41u);
  EXPECT_EQ(r.x.cols(), 16);
  EXPECT_EQ(r.rotor.cols(), 4);
  ASSERT_EQ(r.margins.size(), 2u);
  EXPECT_EQ(r.margins[1].name, "sigma_min");
  EXPECT_DOUBLE_EQ(r.margins[1].threshold, 1e-9);
  ASSERT_EQ(r.checks.size(), 5u);
  EXPECT_EQ(r.checks[1].name, "linearity");
  EXPECT_DOUBLE_EQ(r.checks[1].value, 2.7e-10);
  EXPECT_TRUE(r.checks[1].pass);
  EXPECT_DOUBLE_EQ(r.rtol, 1e-10);
  const Metrics m = reports::collect_metrics({in});
  EXPECT_EQ(m.size(), 5u + 5u + 4u);  // 5 check values, 5 pass flags, tracking_rms per output
  EXPECT_DOUBLE_EQ(m.at("sls-tiny.linearity").value, 2.7e-10);
  EXPECT_EQ(m.at("sls-tiny.linearity.pass").value, 1.0);
  EXPECT_TRUE(m.at("sls-tiny.linearity.pass").exact);
  EXPECT_FALSE(m.at("sls-tiny.linearity").exact);
  EXPECT_TRUE(m.count("sls-tiny.tracking_rms.4"));
  EXPECT_FALSE(m.count("sls-tiny.steps"));
}

TEST_F(ReportTest, RejectsUnknownFormatByName) {
  write_format(file("other.h5"), "qsfv-foo/7");
  try {
    reports::load_input(file("other.h5"));
    FAIL() << "expected InputError";
  } catch (const reports::InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(file("other.h5")), std::string::npos) << m;
    EXPECT_NE(m.find("qsfv-foo/7"), std::string::npos) << m;
  }
  write_run(file("good.h5"), {});
  reports::Options o;
  o.inputs = {file("good.h5"), file("other.h5")};
  EXPECT_EQ(run(o), 2);
  EXPECT_NE(err_.str().find("unsupported format 'qsfv-foo/7'"), std::string::npos) << err_.str();
  EXPECT_FALSE(fs::exists(file("out"))) << "nothing is written when an input is bad";
}

TEST_F(ReportTest, RejectsFilesWithoutFormatNotHdf5OrMissing) {
  write_format(file("nofmt.h5"), "");
  { std::ofstream(file("text.h5")) << "not hdf5\n"; }
  for (const std::string& f : {file("nofmt.h5"), file("text.h5"), file("missing.h5")}) {
    reports::Options o;
    o.inputs = {f};
    EXPECT_EQ(run(o), 2) << f;
    EXPECT_NE(err_.str().find(f), std::string::npos) << err_.str();
  }
  EXPECT_FALSE(fs::exists(file("out")));
}

TEST_F(ReportTest, InconsistentRunIsRejected) {
  {
    core::h5::Writer w(file("bad.h5"));
    w.attr("/", "format", "qsfv-run/1");
    w.attr("/", "model", "car");
    w.attr("/", "scenario", "bad");
    w.dataset("/t", std::vector<double>{0, 1, 2});
    w.dataset("/x", 2, 4, std::vector<double>(8, 0.0));
    w.commit();
  }
  try {
    reports::load_input(file("bad.h5"));
    FAIL() << "expected InputError";
  } catch (const reports::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("dataset '/x' is 2 x 4, expected 3 x"), std::string::npos) << e.what();
  }
}

TEST_F(ReportTest, DuplicateRunIdsCannotBeBaselined) {
  write_run(file("a.h5"), {});
  write_run(file("b.h5"), {});
  reports::Options o;
  o.inputs = {file("a.h5"), file("b.h5")};
  o.update_baseline = true;
  o.baseline = file("baseline.json");
  o.gnuplot = "/nonexistent";
  EXPECT_EQ(run(o), 2);
  EXPECT_NE(err_.str().find("same id 'sls-tiny'"), std::string::npos) << err_.str();
  EXPECT_FALSE(fs::exists(file("baseline.json")));
}

// ---------------------------------------------------------------------------------------------
// Figures, Markdown, HTML.

TEST_F(ReportTest, FiguresForSmallRuns) {
  if (!have_gnuplot()) GTEST_FAIL() << "gnuplot not installed (apt-get install -y gnuplot-nox)";
  write_run(file("sls.h5"), {});
  RunSpec car;
  car.model = "car";
  car.scenario = "tiny";
  write_run(file("car.h5"), car);
  reports::Options o;
  o.inputs = {file("sls.h5"), file("car.h5")};
  o.svg = true;
  ASSERT_EQ(run(o), 0) << err_.str();
  const fs::path out = file("out");
  // SLS: tracking, outputs, path, path3d (bodies from the registry), states, inputs, rotor,
  // margins, decay; car: no rotor, no bodies.
  for (const auto& [id, names] : std::vector<std::pair<std::string, std::vector<std::string>>>{
           {"sls-tiny", {"tracking", "outputs", "path", "path3d", "states", "inputs", "rotor", "margins", "decay"}},
           {"car-tiny", {"tracking", "outputs", "path", "states", "inputs", "margins", "decay"}}}) {
    EXPECT_EQ(files_with_ext(out / id, ".png").size(), names.size()) << id;
    EXPECT_EQ(files_with_ext(out / id, ".svg").size(), names.size()) << id;
    EXPECT_EQ(files_with_ext(out / id, ".gp").size(), names.size()) << id;
    EXPECT_EQ(files_with_ext(out / id, ".dat").size(), names.size()) << id;
    for (const auto& n : names) {
      const fs::path png = out / id / (n + ".png");
      ASSERT_TRUE(fs::exists(png)) << png;
      EXPECT_GT(fs::file_size(png), 1000u) << png;
      EXPECT_EQ(slurp(png).substr(1, 3), "PNG") << png;
      EXPECT_NE(slurp(out / id / (n + ".svg")).find("<svg"), std::string::npos);
    }
  }
  EXPECT_TRUE(files_with_ext(out, ".tmp").empty()) << "temporary files left behind";
  EXPECT_TRUE(files_with_ext(out, ".log").empty()) << "gnuplot logs are removed on success";
  // Markdown: all links resolve; 16 figures × (png, gp, dat, svg).
  EXPECT_EQ(expect_valid_markdown(out / "index.md"), 16u * 4u);
  const std::string md = slurp(out / "index.md");
  EXPECT_NE(md.find("| `linearity` | 2.7e-10 | 1e-06 | - | pass |"), std::string::npos) << md;
  EXPECT_NE(md.find("a \\| pipe"), std::string::npos) << "pipes in details are escaped";
  // HTML: standalone, one embedded PNG per figure.
  const std::string html = slurp(out / "index.html");
  std::size_t n = 0;
  for (std::size_t p = html.find("data:image/png;base64,"); p != std::string::npos;
       p = html.find("data:image/png;base64,", p + 1))
    ++n;
  EXPECT_EQ(n, 16u);
  EXPECT_EQ(html.find("src=\"sls-tiny/"), std::string::npos) << "no external image references";
  EXPECT_NE(html.find("<td class=\"r\">2.7e-10</td>"), std::string::npos);
  // The scripts re-render standalone in their directory.
  const std::string gp = slurp(out / "sls-tiny" / "rotor.gp");
  EXPECT_NE(gp.find("data = 'rotor.dat'"), std::string::npos);
  EXPECT_NE(gp.find("set object 1 rectangle from graph 0, first 0 to graph 1, first 1"), std::string::npos);
}

TEST_F(ReportTest, DomainHeatMapAndGainoptConvergence) {
  if (!have_gnuplot()) GTEST_FAIL() << "gnuplot not installed (apt-get install -y gnuplot-nox)";
  write_domain(file("dom.h5"));
  write_gainopt(file("opt.h5"));
  const auto d = std::get<reports::DomainFile>(reports::load_input(file("dom.h5")));
  EXPECT_EQ(d.map.rows(), 9);
  EXPECT_EQ(d.map.cols(), 12);
  EXPECT_EQ(d.xlabel, "α [rad]");
  EXPECT_EQ(d.zlabel, "cos φ");
  reports::Options o;
  o.inputs = {file("dom.h5"), file("opt.h5")};
  ASSERT_EQ(run(o), 0) << err_.str();
  const fs::path out = file("out");
  EXPECT_GT(fs::file_size(out / "dom" / "heatmap.png"), 1000u);
  EXPECT_GT(fs::file_size(out / "opt" / "convergence.png"), 1000u);
  EXPECT_EQ(files_with_ext(out, ".png").size(), 2u);
  EXPECT_EQ(expect_valid_markdown(out / "index.md"), 2u * 3u);
  const std::string md = slurp(out / "index.md");
  EXPECT_NE(md.find("Domain map dom"), std::string::npos);
  EXPECT_NE(md.find("30 evaluations (28 feasible); best feasible objective"), std::string::npos) << md;
  // The domain's data file has one block per row (pm3d scans).
  const std::string dat = slurp(out / "dom" / "heatmap.dat");
  EXPECT_NE(dat.find("NaN"), std::string::npos);
}

TEST_F(ReportTest, DomainFileWithoutOrWithBrokenHeatmap) {
  {
    core::h5::Writer w(file("traj.h5"));  // like `domain trajectory`: no heat map
    w.attr("/", "format", "qsfv-domain/1");
    w.attr("/", "mode", "trajectory");
    w.dataset("/t", std::vector<double>{0, 1, 2});
    w.commit();
  }
  reports::Options o;
  o.inputs = {file("traj.h5")};
  o.gnuplot = "/nonexistent";
  ASSERT_EQ(run(o), 0) << err_.str();
  EXPECT_NE(slurp(fs::path(file("out")) / "index.md").find("a domain trajectory"), std::string::npos);
  EXPECT_TRUE(files_with_ext(file("out"), ".gp").empty());
  {
    core::h5::Writer w(file("broken.h5"));
    w.attr("/", "format", "qsfv-domain/1");
    w.attr("/", "heatmap", "/nowhere");
    w.commit();
  }
  o.inputs = {file("broken.h5")};
  EXPECT_EQ(run(o), 2);
  EXPECT_NE(err_.str().find("'/nowhere'"), std::string::npos) << err_.str();
}

TEST_F(ReportTest, WithoutGnuplotTheReportSaysSoAndLinksStayValid) {
  write_run(file("sls.h5"), {});
  reports::Options o;
  o.inputs = {file("sls.h5")};
  o.gnuplot = "/nonexistent/gnuplot";
  ASSERT_EQ(run(o), 0) << err_.str();
  EXPECT_NE(err_.str().find("not found"), std::string::npos);
  EXPECT_TRUE(files_with_ext(file("out"), ".png").empty());
  EXPECT_EQ(files_with_ext(file("out"), ".gp").size(), 9u);
  EXPECT_EQ(expect_valid_markdown(fs::path(file("out")) / "index.md"), 9u * 2u);
  EXPECT_NE(slurp(fs::path(file("out")) / "index.md").find("not rendered"), std::string::npos);
}

TEST(Markdown, EscapingAndLinks) {
  reports::Document d;
  d.title = "t";
  d.paragraph({reports::link("a file", "dir with space/f(1).png"), reports::Span{" x_y *z* [q]", false, false, {}}});
  reports::Table t;
  t.header = {"a", "b"};
  t.rows.push_back({reports::plain("1 | 2"), {reports::code("c|d")}});
  d.add_table(t);
  const std::string md = d.markdown();
  EXPECT_NE(md.find("x\\_y \\*z\\* \\[q\\]"), std::string::npos) << md;
  EXPECT_NE(md.find("| 1 \\| 2 | `c\\|d` |"), std::string::npos) << md;
  const auto links = reports::markdown_links(md);
  ASSERT_EQ(links.size(), 1u);
  EXPECT_EQ(links[0], "dir with space/f(1).png");
  EXPECT_EQ(reports::base64("Man"), "TWFu");
  EXPECT_EQ(reports::base64("Ma"), "TWE=");
  EXPECT_EQ(reports::base64("M"), "TQ==");
  EXPECT_EQ(reports::html_escape("<a&\">"), "&lt;a&amp;&quot;&gt;");
}

// ---------------------------------------------------------------------------------------------
// CI: --check against a baseline.

TEST_F(ReportTest, CheckFailsWhenACheckValueMovesBeyondTolerance) {
  const std::string base = file("baseline.json");
  write_run(file("run.h5"), {});
  reports::Options o;
  o.inputs = {file("run.h5")};
  o.baseline = base;
  o.gnuplot = "/nonexistent";  // figures are covered above; this test is about numbers

  o.update_baseline = true;
  ASSERT_EQ(run(o), 0) << err_.str();
  ASSERT_TRUE(fs::exists(base));
  EXPECT_NE(out_.str().find("14 metrics"), std::string::npos) << out_.str();
  o.update_baseline = false;
  o.check = true;

  EXPECT_EQ(run(o), 0) << out_.str();
  EXPECT_NE(out_.str().find("14 ok, 0 REGRESSION, 0 missing, 0 new"), std::string::npos) << out_.str();

  // Noise-level change of a noise-level value (2.7e-10 -> 8e-10): still ok.
  RunSpec noisy;
  noisy.linearity = 8e-10;
  write_run(file("run.h5"), noisy);
  EXPECT_EQ(run(o), 0) << out_.str();

  // The linearity check value changed beyond tolerance (exactness lost, 5e-7, though the check
  // still passes): exit 1.
  RunSpec broken;
  broken.linearity = 5e-7;
  write_run(file("run.h5"), broken);
  EXPECT_EQ(run(o), 1) << out_.str();
  EXPECT_NE(out_.str().find("sls-tiny.linearity"), std::string::npos);
  EXPECT_NE(out_.str().find("REGRESSION"), std::string::npos);
  EXPECT_TRUE(fs::exists(fs::path(file("out")) / "index.md")) << "the report is still written";
  EXPECT_NE(slurp(fs::path(file("out")) / "index.md").find("**REGRESSION**"), std::string::npos);

  // A check disappearing from the run is a failure too; an added one is only reported.
  RunSpec fewer;
  fewer.with_energy_check = false;
  write_run(file("run.h5"), fewer);
  EXPECT_EQ(run(o), 1);
  EXPECT_NE(out_.str().find("missing"), std::string::npos);

  // A perturbed baseline (instead of a perturbed run) is caught the same way.
  write_run(file("run.h5"), {});
  auto j = nlohmann::json::parse(slurp(base));
  j["metrics"]["sls-tiny.energy"]["value"] = 1.2e-12 + 5e-7;  // abs_tol 1e-7
  { std::ofstream(base) << j.dump(2); }
  EXPECT_EQ(run(o), 1);
  EXPECT_NE(out_.str().find("sls-tiny.energy"), std::string::npos);

  // No baseline: a usage error naming the file.
  o.baseline = file("none.json");
  EXPECT_EQ(run(o), 2);
  EXPECT_NE(err_.str().find("none.json"), std::string::npos);
}

TEST_F(ReportTest, CheckThatFlipsItsVerdictIsARegression) {
  // A value on its limit: moving by 2e-12 (far inside the tolerance) flips pass 1 -> 0.
  RunSpec at_limit;
  at_limit.linearity = 1e-6 - 1e-12;
  write_run(file("run.h5"), at_limit);
  reports::Options o;
  o.inputs = {file("run.h5")};
  o.baseline = file("baseline.json");
  o.gnuplot = "/nonexistent";
  o.update_baseline = true;
  ASSERT_EQ(run(o), 0) << err_.str();
  o.update_baseline = false;
  o.check = true;
  RunSpec over = at_limit;
  over.linearity = 1e-6 + 1e-12;
  write_run(file("run.h5"), over);
  EXPECT_EQ(run(o), 1) << out_.str();
  const std::string table = out_.str();
  const auto row = [&](const std::string& metric) {
    const auto p = table.find(metric + " ");
    return p == std::string::npos ? std::string() : table.substr(p, table.find('\n', p) - p);
  };
  EXPECT_NE(row("sls-tiny.linearity").find(" ok"), std::string::npos) << table;
  EXPECT_NE(row("sls-tiny.linearity.pass").find("REGRESSION"), std::string::npos) << table;
}

TEST_F(ReportTest, CheckAndUpdateExcludeEachOther) {
  write_run(file("run.h5"), {});
  reports::Options o;
  o.inputs = {file("run.h5")};
  o.check = o.update_baseline = true;
  EXPECT_EQ(run(o), 2);
}

/// The real thing: `verify --model car` output, baselined, then a check value perturbed in the
/// baseline beyond its tolerance; the `report` executable itself returns 1.
TEST_F(ReportTest, RealVerifyRunAndReportExecutable) {
  const char* bd = std::getenv("QSFV_BUILD_DIR");
  const fs::path verify_exe = bd ? fs::path(bd) / "verify" : fs::path();
  const fs::path report_exe = bd ? fs::path(bd) / "report" : fs::path();
  if (!bd || !fs::exists(verify_exe) || !fs::exists(report_exe))
    GTEST_FAIL() << "verify/report executables not built in QSFV_BUILD_DIR";
  const std::string q = "'";
  const std::string runs = file("runs");
  ASSERT_EQ(qsfv_test::shell(q + verify_exe.string() + q + " --model car --quiet --out " + q + runs + q + " > /dev/null"),
            1)  // the car fails some checks by design
      << "verify --model car";
  const std::string h5 = runs + "/car-thesis-circle.h5";
  ASSERT_TRUE(fs::exists(h5));
  const std::string base = file("baseline.json");
  const std::string cmd = q + report_exe.string() + q + " " + q + h5 + q + " --out " + q + file("out") + q +
                          " --baseline " + q + base + q + " > " + q + file("stdout.txt") + q + " 2>&1";
  EXPECT_EQ(qsfv_test::shell(cmd + " --update-baseline"), 0) << slurp(file("stdout.txt"));
  EXPECT_EQ(qsfv_test::shell(cmd + " --check"), 0) << slurp(file("stdout.txt"));
  auto j = nlohmann::json::parse(slurp(base));
  const double v = j["metrics"]["car-thesis-circle.inputs"]["value"];
  j["metrics"]["car-thesis-circle.inputs"]["value"] = v * (1 + 1e-5);  // 10x the relative tolerance
  { std::ofstream(base) << j.dump(2); }
  EXPECT_EQ(qsfv_test::shell(cmd + " --check"), 1) << slurp(file("stdout.txt"));
  const std::string table = slurp(file("stdout.txt"));
  EXPECT_NE(table.find("car-thesis-circle.inputs"), std::string::npos);
  EXPECT_NE(table.find("REGRESSION"), std::string::npos) << table;
  // Usage and format errors exit 2.
  EXPECT_EQ(qsfv_test::shell(cmd + " --check --update-baseline"), 2);
  write_format(file("x.h5"), "something/1");
  EXPECT_EQ(qsfv_test::shell(q + report_exe.string() + q + " " + q + file("x.h5") + q + " --out " + q + file("out2") + q +
                             " > /dev/null 2>&1"),
            2);
  EXPECT_EQ(qsfv_test::shell(q + report_exe.string() + q + " --help > /dev/null"), 0);
  // Without --out the report goes where every job's output goes: qsfv-out/ (here: report/ in it).
  EXPECT_EQ(qsfv_test::shell("cd " + q + file("") + q + " && " + q + report_exe.string() + q + " " + q + h5 + q + " > /dev/null 2>&1"), 0);
  EXPECT_TRUE(fs::exists(fs::path(file("qsfv-out")) / "report" / "index.md"));
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Campaign files (qsfv-campaign/1, verify --campaign): read back what verify writes, render the
// campaign page; a file whose names do not match its tables is refused.

namespace {

verify::CampaignResult tiny_campaign() {
  verify::CampaignResult r;
  r.spec.name = "tiny";
  r.spec.model = "sls";
  r.spec.scenario = "figure8";
  r.spec.text = "{}";
  for (long i = 0; i < 10; ++i) {
    verify::CampaignRun c;
    c.index = i;
    c.draws = {{"plant.m_L", 0.01 * static_cast<double>(i), true}, {"control.rate", 100.0, false}};
    c.pass = i < 7;
    c.completed = i < 9;
    c.metrics = {{"degradation", 0.1 * static_cast<double>(i + 1)}, {"completed", i < 9 ? 40.0 : 12.5}};
    if (i % 2 == 0) c.metrics.emplace_back("tracking", 1e-3 * static_cast<double>(i + 1));
    c.checks = {{"degradation", i < 7}, {"completed", i < 9}};
    r.runs.push_back(c);
  }
  return r;
}

}  // namespace

TEST_F(ReportTest, ReadsCampaignFileAndRendersItsPage) {
  const verify::CampaignResult res = tiny_campaign();
  verify::write_campaign_h5(res, verify::campaign_statistics(res), nlohmann::json::object(), file("c.h5"));
  const auto in = reports::load_input(file("c.h5"));
  const auto& c = std::get<reports::CampaignFile>(in);
  EXPECT_EQ(c.id, "tiny.campaign");
  ASSERT_EQ(c.pass.size(), 10u);
  EXPECT_EQ(c.variables, (std::vector<std::string>{"plant.m_L", "control.rate"}));
  EXPECT_EQ(c.relative, (std::vector<bool>{true, false}));
  ASSERT_EQ(c.metrics, (std::vector<std::string>{"degradation", "completed", "tracking"}));
  EXPECT_DOUBLE_EQ(c.values(0, 4), 0.5);
  EXPECT_TRUE(std::isnan(c.values(2, 3)));  // odd runs did not compute `tracking`
  EXPECT_DOUBLE_EQ(c.draws(9, 0), 0.09);
  ASSERT_EQ(c.checks.size(), 2u);
  EXPECT_EQ(c.checks[1].name, "degradation_failing");
  EXPECT_DOUBLE_EQ(c.checks[1].value, 0.3);
  EXPECT_FALSE(c.checks[1].pass);
  EXPECT_DOUBLE_EQ(c.checks[0].value, 0.1);
  // The quantile figure and one scatter (control.rate is the same in every run: nothing to scatter).
  const auto figs = reports::figures_for(in);
  ASSERT_EQ(figs.size(), 2u);
  EXPECT_EQ(figs[0].name, "quantiles");
  EXPECT_EQ(figs[1].name, "scatter-1");
  EXPECT_EQ(figs[1].xlabel, "plant.m_L (relative draw d: value × (1 + d))");
  reports::Options o;
  o.inputs = {file("c.h5")};
  o.out_dir = "qsfv-out/report";
  ASSERT_EQ(run(o), 0) << err_.str();
  const std::string md = slurp(dir_ / "out" / "index.md");
  EXPECT_NE(md.find("## Campaign tiny — sls/figure8"), std::string::npos);
  EXPECT_NE(md.find("10 runs, 30 % failing (3), 1 stopped before the final time"), std::string::npos) << md;
  EXPECT_NE(md.find("worst run 9"), std::string::npos);
}

// Campaign axes carry units: the model's parameter table (plant.*), its state table (x0.*), the
// loop's own (control.rate [Hz], wind [m/s]); planted: a variable nobody knows stays bare.
TEST_F(ReportTest, CampaignAxesHaveUnits) {
  reports::CampaignFile c;
  c.name = "axes";
  c.model = "sls";
  c.variables = {"plant.rotor_drag", "x0.3", "control.rate", "disturbance.wind_speed", "mystery"};
  c.relative.assign(5, false);
  const Eigen::Index N = 4;
  c.pass = {1, 0, 1, 1};
  c.draws = reports::RowMatrix(N, 5);
  c.values = reports::RowMatrix(2, N);
  for (Eigen::Index k = 0; k < N; ++k) {
    for (Eigen::Index v = 0; v < 5; ++v) c.draws(k, v) = static_cast<double>(k + v);
    c.values(0, k) = 0.1 * static_cast<double>(k + 1);
    c.values(1, k) = 40;
  }
  c.metrics = {"degradation", "completed"};
  const auto figs = reports::figures_for(reports::Input{c});
  std::vector<std::string> labels;
  for (const auto& f : figs)
    if (f.name.rfind("scatter-", 0) == 0) labels.push_back(f.xlabel);
  EXPECT_EQ(labels, (std::vector<std::string>{"plant.rotor_drag [kg/s]", "x0.3 [rad] (alpha)", "control.rate [Hz]",
                                              "disturbance.wind_speed [m/s]", "mystery"}));
}

TEST_F(ReportTest, CampaignWithMismatchedNamesIsRefused) {
  {
    core::h5::Writer w(file("bad.h5"));
    w.attr("/", "format", "qsfv-campaign/1");
    w.dataset("/runs/pass", std::vector<double>{1, 0, 1});
    w.dataset("/runs/metrics", 2, 3, std::vector<double>{1, 2, 3, 4, 5, 6});
    w.attr("/runs/metrics", "names", "[\"degradation\"]");
    w.commit();
  }
  try {
    reports::load_input(file("bad.h5"));
    ADD_FAILURE() << "accepted";
  } catch (const reports::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'names' has 1 entries for 2"), std::string::npos) << e.what();
  }
}

// ---------------------------------------------------------------------------------------------
// Figures' numbers, qsfv-run/2, --only-given, domain files.

namespace {

/// The column of figure `f` with header `h` (empty when absent).
std::vector<double> fig_column(const reports::Figure& f, const std::string& h) {
  for (std::size_t i = 0; i < f.headers.size(); ++i)
    if (f.headers[i] == h) return f.data[i];
  return {};
}

const reports::Figure* find_figure(const std::vector<reports::Figure>& figs, const std::string& name) {
  for (const auto& f : figs)
    if (f.name == name) return &f;
  return nullptr;
}

/// e(t), ė(t) of the chain s² + 2λs + λ² from (a, 0): a(1 + λt)e^{−λt}, −aλ²t e^{−λt}.
std::pair<double, double> double_pole(double a, double lambda, double t) {
  return {a * (1 + lambda * t) * std::exp(-lambda * t), -a * lambda * lambda * t * std::exp(-lambda * t)};
}

/// A car-shaped run (n 4, m 2) whose two chains have double poles −1.5 and −0.5 (orders 2, 2),
/// z̃(0) = (1, 0, 0.5, 0), logged z̃ = the exact response.
void write_double_pole_run(const std::string& path) {
  const std::size_t N = 201;
  std::vector<double> t(N);
  core::h5::RowMatrix x = core::h5::RowMatrix::Zero(N, 4), u = core::h5::RowMatrix::Ones(N, 2),
                        y = core::h5::RowMatrix::Zero(N, 2), z(N, 4);
  for (std::size_t k = 0; k < N; ++k) {
    t[k] = 0.05 * static_cast<double>(k);
    const auto [e1, de1] = double_pole(1.0, 1.5, t[k]);
    const auto [e2, de2] = double_pole(0.5, 0.5, t[k]);
    const auto kk = static_cast<Eigen::Index>(k);
    z(kk, 0) = e1, z(kk, 1) = de1, z(kk, 2) = e2, z(kk, 3) = de2;
    y(kk, 0) = e1, y(kk, 1) = e2;
  }
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(4, 4);
  A << 0, 1, 0, 0, -2.25, -3, 0, 0, 0, 0, 0, 1, 0, 0, -0.25, -1;
  core::h5::Writer w(path);
  w.attr("/", "format", "qsfv-run/1");
  w.attr("/", "model", "car");
  w.attr("/", "scenario", "double");
  w.attr("/controller", "orders", std::vector<int>{2, 2});
  w.attr("/controller", "poles", std::vector<double>{-1.5, -1.5, -0.5, -0.5});
  w.attr("/controller", "poles_imag", std::vector<double>(4, 0.0));
  w.attr("/controller", "designed_rate", 0.5);
  w.dataset("/controller/Acl", A);
  w.attr("/solver", "rtol", 1e-10);
  w.attr("/solver", "atol", 1e-12);
  w.dataset("/t", t);
  w.dataset("/x", x);
  w.dataset("/u", u);
  w.dataset("/y", y);
  w.dataset("/yd", core::h5::RowMatrix(core::h5::RowMatrix::Zero(N, 2)));
  w.dataset("/z", z);
  w.dataset("/z_lin", z);
  w.commit();
}

reports::RunFile load_run_file(const std::string& path) { return std::get<reports::RunFile>(reports::load_input(path)); }

/// A qsfv-run/2 file of the SLS (NED): the /1 datasets with names and units, /x0,
/// /yd_derivatives and /bodies of the drone and the load.
void write_run2(const std::string& path, const std::string& units_x = "") {
  write_run(path, {});  // the /1 layout …
  const reports::RunFile r1 = load_run_file(path);
  const auto N = static_cast<Eigen::Index>(r1.t.size());
  core::h5::RowMatrix bodies(N, 6), yd_der(N, 8);
  for (Eigen::Index k = 0; k < N; ++k) {
    const double t = r1.t[static_cast<std::size_t>(k)];
    bodies.row(k) << std::cos(t), std::sin(t), -2.0 - 0.1 * t, std::cos(t), std::sin(t), -1.0 - 0.1 * t;
    for (Eigen::Index j = 0; j < 8; ++j) yd_der(k, j) = static_cast<double>(j) * t;
  }
  core::h5::Writer w(path);  // … rewritten with the /2 additions
  w.attr("/", "format", "qsfv-run/2");
  w.attr("/", "model", "sls");
  w.attr("/", "scenario", "tiny2");
  w.attr("/", "frame", "NED (x north, y east, z down; gravity +g along z)");
  w.attr("/", "output", "centre");
  w.attr("/controller", "orders", std::vector<int>{6, 6, 2, 2});
  w.attr("/solver", "rtol", 1e-10);
  w.attr("/solver", "atol", 1e-12);
  w.dataset("/t", r1.t);
  w.attr("/t", "units", "s");
  w.dataset("/x", r1.x);
  std::string xn, xu;
  for (int i = 0; i < 16; ++i) {
    if (i) xn += ",", xu += ",";
    xn += "s";
    xn += std::to_string(i);
    xu += "m";
  }
  w.attr("/x", "names", xn);
  w.attr("/x", "units", units_x.empty() ? xu : units_x);
  w.dataset("/x0", std::vector<double>(16, 0.25));
  w.dataset("/u", r1.u);
  w.attr("/u", "names", "thrust, tau1, tau2, tau3");
  w.attr("/u", "units", "N, N m, N m, N m");
  w.dataset("/y", r1.y);
  w.attr("/y", "names", "P1,P2,P3,psi");
  w.attr("/y", "units", "m,m,m,rad");
  w.dataset("/yd", r1.yd);
  w.attr("/yd", "names", "P1_d,P2_d,P3_d,psi_d");
  w.attr("/yd", "units", "m,m,m,rad");
  w.dataset("/z", r1.z);
  w.dataset("/z_lin", r1.z_lin);
  w.dataset("/yd_derivatives", yd_der);
  w.dataset("/bodies", bodies);
  w.attr("/bodies", "bodies", "drone,load");
  w.attr("/bodies", "names", "drone_n,drone_e,drone_d,load_n,load_e,load_d");
  w.attr("/bodies", "units", "m,m,m,m,m,m");
  w.dataset("/margins/cos_phi", r1.margins[0].values);
  w.attr("/margins", "threshold_cos_phi", 0.1);
  w.attr("/margins/cos_phi", "units", "-");
  w.commit();
}

}  // namespace

TEST_F(ReportTest, DecayFigureDrawsTheDesignedResponseOfRepeatedPoles) {
  write_double_pole_run(file("dp.h5"));
  const reports::RunFile r = load_run_file(file("dp.h5"));
  ASSERT_EQ(r.Acl.rows(), 4);
  const auto figs = reports::run_figures(r);
  const reports::Figure* f = find_figure(figs, "decay");
  ASSERT_NE(f, nullptr);
  const std::vector<double> t = fig_column(*f, "t"), des = fig_column(*f, "designed");
  ASSERT_EQ(des.size(), t.size());
  for (const std::size_t k : {std::size_t{40}, std::size_t{120}, std::size_t{200}}) {  // t = 2, 6, 10
    const auto [e1, de1] = double_pole(1.0, 1.5, t[k]);
    const auto [e2, de2] = double_pole(0.5, 0.5, t[k]);
    const double exact = std::sqrt(e1 * e1 + de1 * de1 + e2 * e2 + de2 * de2);
    EXPECT_NEAR(des[k] / exact, 1.0, 1e-9) << "t = " << t[k];
  }
  // The old curve ‖z̃(0)‖ e^{−λt} lies far below the true response at t = 10 (×2.9 here).
  EXPECT_GT(des[200], 2.5 * std::hypot(1.0, 0.5) * std::exp(-0.5 * t[200]));
  EXPECT_TRUE(fig_column(*f, "norm_z_lin").empty()) << "‖z_lin‖ coincides with the design: drawn once";
  // The error floor rtol·‖z̃(0)‖ + atol is a labelled line and the axis ends a decade below it.
  const reports::Panel& p = f->panels.at(0);
  const double floor = 1e-10 * std::hypot(1.0, 0.5) + 1e-12;
  ASSERT_EQ(p.refs.size(), 1u);
  EXPECT_NEAR(p.refs[0].y, floor, 1e-25);
  EXPECT_NE(p.refs[0].title.find("error floor"), std::string::npos);
  ASSERT_TRUE(p.has_yrange);
  EXPECT_NEAR(p.ymin, floor / 10, 1e-26);
  EXPECT_NE(reports::figure_script(*f, "x").find("set yrange [" + reports::fmt_g(floor / 10, 10)), std::string::npos);
}

TEST_F(ReportTest, MarginPanelsShowTheirThresholdWithHumanLabels) {
  write_run(file("sls.h5"), {});
  reports::RunFile r = load_run_file(file("sls.h5"));
  // A file without descriptions gets the registry's (q_dot_Rn3 is an SLS indicator).
  r.margins.push_back({"q_dot_Rn3", "", "", true, 0.1, std::vector<double>(r.t.size(), 0.95)});
  const auto figs = reports::run_figures(r);
  const reports::Figure* f = find_figure(figs, "margins");
  ASSERT_NE(f, nullptr);
  ASSERT_EQ(f->panels.size(), 3u) << "one panel per indicator";
  const std::vector<std::pair<double, std::string>> expect = {{0.1, "|cos φ|"}, {1e-9, "σ\\_min(D°) of the decoupling matrix"},
                                                               {0.1, "q·R n3"}};
  for (std::size_t i = 0; i < 3; ++i) {
    const reports::Panel& p = f->panels[i];
    ASSERT_EQ(p.refs.size(), 1u);
    EXPECT_EQ(p.refs[0].y, expect[i].first);
    EXPECT_EQ(p.ylabel, expect[i].second);
    EXPECT_EQ(p.series.at(0).title, expect[i].second) << "the legend is the label, not the dataset name";
    ASSERT_TRUE(p.has_yrange) << i;
    EXPECT_LT(p.ymin, p.refs[0].y) << i;  // strictly inside, with room
    EXPECT_GT(p.ymax, p.refs[0].y) << i;
    for (const double v : f->data[p.series[0].column]) EXPECT_TRUE(v > p.ymin && v < p.ymax) << i << ": " << v;
  }
  EXPECT_TRUE(f->panels[1].logy) << "1e-9 against 1e-3: a log axis";
  EXPECT_NE(f->panels[2].title.find("rod direction against the thrust axis"), std::string::npos) << f->panels[2].title;
}

TEST_F(ReportTest, RotorModelsShowTheMaximumCollectiveThrust) {
  write_run(file("sls.h5"), {});
  RunSpec car;
  car.model = "car";
  write_run(file("car.h5"), car);
  const models::RotorConfig rc{};
  const double max_thrust = 4 * rc.C_T * rc.C_Omega * rc.C_Omega;  // 4 rotors at full speed: 20 N
  const auto figs = reports::run_figures(load_run_file(file("sls.h5")));
  const reports::Figure* f = find_figure(figs, "inputs");
  ASSERT_NE(f, nullptr);
  const reports::Panel& thrust = f->panels.at(0);
  ASSERT_EQ(thrust.refs.size(), 1u);
  EXPECT_NEAR(thrust.refs[0].y, max_thrust, 1e-9 * max_thrust);
  EXPECT_NEAR(max_thrust, 20.0, 1e-12);
  EXPECT_TRUE(thrust.has_yrange && thrust.ymax > max_thrust && thrust.ymin < 0.8) << "the limit and the data in the frame";
  EXPECT_TRUE(f->panels.at(1).refs.empty()) << "no limit on the torques";
  // The figures held by name: a range-for over a member of a temporary's result would read freed memory
  // (the temporary vector dies before the loop; AddressSanitizer found it).
  const auto car_figs = reports::run_figures(load_run_file(file("car.h5")));
  for (const auto& p : find_figure(car_figs, "inputs")->panels) EXPECT_TRUE(p.refs.empty()) << "the car is not a rotor model";
}

// A model added through the registry only (the hexacopter, six rotors): its rotor figure draws one
// command per rotor and its thrust panel the six rotors' full 30 N.
TEST_F(ReportTest, RotorFigureHasOneChannelPerRotor) {
  const verify::RunData run = verify::run_scenario(verify::builtin_scenario("hexacopter", "stabilize"), {});
  verify::write_run_h5(run, file("hex.h5"));
  const reports::RunFile r = load_run_file(file("hex.h5"));
  ASSERT_EQ(r.rotor.cols(), 6);
  const auto figs = reports::run_figures(r);
  const reports::Figure* rot = find_figure(figs, "rotor");
  ASSERT_NE(rot, nullptr);
  ASSERT_EQ(rot->panels.at(0).series.size(), 6u);
  EXPECT_NE(rot->panels[0].series[5].title.find("rotor 6"), std::string::npos) << rot->panels[0].series[5].title;
  const reports::Figure* in = find_figure(figs, "inputs");
  ASSERT_NE(in, nullptr);
  ASSERT_EQ(in->panels.at(0).refs.size(), 1u);
  EXPECT_NEAR(in->panels[0].refs[0].y, 30.0, 1e-9);
  EXPECT_NE(in->caption.find("the 6 rotors give"), std::string::npos) << in->caption;
}

TEST_F(ReportTest, ChannelsOfAPanelHaveDistinctStyles) {
  write_run(file("sls.h5"), {});
  const auto figs = reports::run_figures(load_run_file(file("sls.h5")));
  std::size_t multi = 0;
  for (const char* name : {"states", "inputs", "tracking", "rotor"}) {
    const reports::Figure* f = find_figure(figs, name);
    ASSERT_NE(f, nullptr) << name;
    for (const auto& p : f->panels) {
      multi += p.series.size() > 1 ? 1 : 0;
      for (std::size_t i = 0; i < p.series.size(); ++i)
        for (std::size_t j = i + 1; j < p.series.size(); ++j)
          EXPECT_NE(p.series[i].style, p.series[j].style) << name << ": " << p.title;
    }
  }
  EXPECT_GE(multi, 5u);
  // α and β are one panel: different dash types, and β carries markers.
  const reports::Panel& ab = find_figure(figs, "states")->panels.at(1);
  EXPECT_NE(ab.series.at(0).style.find("dt 1"), std::string::npos);
  EXPECT_NE(ab.series.at(1).style.find("dt 2"), std::string::npos);
  EXPECT_NE(ab.series.at(1).style.find(" pt "), std::string::npos);
}

TEST_F(ReportTest, ReadsRunFormat1And2) {
  write_run(file("r1.h5"), {});
  const reports::RunFile r1 = load_run_file(file("r1.h5"));
  EXPECT_EQ(r1.format, "qsfv-run/1");
  EXPECT_EQ(r1.name("/x", 0, "?"), "pL1") << "names of a /1 file from the registry's states()";
  EXPECT_EQ(r1.unit("/x", 3), "rad");
  EXPECT_EQ(r1.unit("/u", 0), "N");
  EXPECT_EQ(r1.unit("/y", 0), "m") << "output units from the tracking layout";
  EXPECT_EQ(r1.unit("/y", 3), "rad");
  EXPECT_FALSE(r1.bodies_from_file);
  ASSERT_EQ(r1.bodies.cols(), 6) << "drone and load from the registry's body_positions";
  EXPECT_EQ(r1.body_names, (std::vector<std::string>{"drone", "load"}));
  for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(r1.bodies(5, 3 + i), r1.x(5, i)) << "the load is p_L";

  write_run2(file("r2.h5"));
  const reports::RunFile r2 = load_run_file(file("r2.h5"));
  EXPECT_EQ(r2.format, "qsfv-run/2");
  EXPECT_EQ(r2.name("/x", 2, "?"), "s2") << "the file's names win";
  EXPECT_EQ(r2.name("/y", 3, "?"), "psi");
  EXPECT_EQ(r2.unit("/u", 1), "N m");
  EXPECT_EQ(r2.x0, std::vector<double>(16, 0.25));
  EXPECT_EQ(r2.yd_derivatives.cols(), 8);
  EXPECT_EQ(r2.yd_derivatives(3, 5), 5.0 * r2.t[3]);
  EXPECT_TRUE(r2.bodies_from_file);
  EXPECT_EQ(r2.body_names, (std::vector<std::string>{"drone", "load"}));
  EXPECT_EQ(r2.margins.at(0).unit, "-");
  EXPECT_NE(r2.frame.find("NED"), std::string::npos);
  // Both render (no gnuplot needed for the scripts and data).
  reports::Options o;
  o.inputs = {file("r1.h5"), file("r2.h5")};
  o.gnuplot = "/nonexistent";
  ASSERT_EQ(run(o), 0) << err_.str();
  // A units attribute that does not match the columns is a damaged file: exit 2 naming it.
  write_run2(file("bad.h5"), "m,m");
  o.inputs = {file("bad.h5")};
  EXPECT_EQ(run(o), 2);
  EXPECT_NE(err_.str().find("attribute 'units' of /x has 2 comma-separated entries for 16 columns"), std::string::npos)
      << err_.str();
}

TEST_F(ReportTest, HorizontalAnd3DPaths) {
  write_run2(file("r2.h5"));
  const reports::RunFile r = load_run_file(file("r2.h5"));
  const auto figs = reports::run_figures(r);
  for (const char* n : {"outputs", "path", "path3d"}) ASSERT_NE(find_figure(figs, n), nullptr) << n;
  // outputs: y over y_d per output, named and with units from the file.
  const reports::Figure& out = *find_figure(figs, "outputs");
  ASSERT_EQ(out.panels.size(), 4u);
  EXPECT_EQ(out.panels[3].ylabel, "psi [rad]");
  EXPECT_EQ(fig_column(out, "yd2")[7], r.yd(7, 1));
  // NED: east (y2) across, north (y1) up, the reference overlaid, equal axes.
  const reports::Figure& path = *find_figure(figs, "path");
  EXPECT_EQ(path.data[0][7], r.y(7, 1));
  EXPECT_EQ(fig_column(path, "y_up")[7], r.y(7, 0));
  EXPECT_EQ(fig_column(path, "yd_across")[7], r.yd(7, 1));
  EXPECT_TRUE(path.panels[0].equal_axes);
  EXPECT_NE(path.xlabel.find("east"), std::string::npos);
  // 3-D: (east, north, up = −down) per body, the rod joining drone and load at 6 instants.
  const reports::Figure& p3 = *find_figure(figs, "path3d");
  EXPECT_TRUE(p3.panels[0].three_d);
  EXPECT_EQ(fig_column(p3, "load_x")[9], r.bodies(9, 4));
  EXPECT_EQ(fig_column(p3, "load_y")[9], r.bodies(9, 3));
  EXPECT_EQ(fig_column(p3, "load_z")[9], -r.bodies(9, 5));
  const std::vector<double> rod = fig_column(p3, "rod_z");
  const auto inst = reports::parts::rod_instants(r.t.size(), 6);
  ASSERT_EQ(inst.size(), 6u);
  EXPECT_EQ(inst.front(), (r.t.size() - 1 + 6) / 12) << "the middle of the first sixth";
  for (std::size_t j = 1; j < 6; ++j) EXPECT_GT(inst[j], inst[j - 1]);
  EXPECT_LT(inst.back(), r.t.size() - 1);
  for (std::size_t j = 0; j < 6; ++j) {
    EXPECT_EQ(rod[3 * j], -r.bodies(static_cast<Eigen::Index>(inst[j]), 2)) << "drone end of rod " << j;
    EXPECT_EQ(rod[3 * j + 1], -r.bodies(static_cast<Eigen::Index>(inst[j]), 5)) << "load end of rod " << j;
    EXPECT_TRUE(std::isnan(rod[3 * j + 2])) << "pen lifted between rods";
  }
  EXPECT_FALSE(fig_column(p3, "yd_z").empty()) << "y1..y3 are positions: the reference path is drawn";
  EXPECT_NE(reports::figure_script(p3, "x").find("splot "), std::string::npos);
  // A planar frame (the car): y1 across, y2 up; no bodies, no 3-D path.
  RunSpec car;
  car.model = "car";
  write_run(file("car.h5"), car);
  const reports::RunFile c = load_run_file(file("car.h5"));
  const auto cf = reports::run_figures(c);
  ASSERT_NE(find_figure(cf, "path"), nullptr);
  EXPECT_EQ(find_figure(cf, "path")->data[0][7], c.y(7, 0));
  EXPECT_EQ(find_figure(cf, "path3d"), nullptr);
  if (!have_gnuplot()) GTEST_FAIL() << "gnuplot not installed (apt-get install -y gnuplot-nox)";
  reports::Options o;
  o.inputs = {file("r2.h5"), file("car.h5")};
  ASSERT_EQ(run(o), 0) << err_.str();
  for (const char* n : {"outputs", "path", "path3d"}) EXPECT_GT(fs::file_size(fs::path(file("out")) / "sls-tiny2" / (std::string(n) + ".png")), 1000u);
}

TEST_F(ReportTest, OnlyGivenChecksOnlyTheGivenRuns) {
  RunSpec a, b, c;
  a.scenario = "tiny";
  b.scenario = "tiny-x";  // its id starts with "sls-tiny": must not count as given
  c.model = "car";
  write_run(file("a.h5"), a);
  write_run(file("b.h5"), b);
  write_run(file("c.h5"), c);
  reports::Options o;
  o.inputs = {file("a.h5"), file("b.h5"), file("c.h5")};
  o.baseline = file("baseline.json");
  o.gnuplot = "/nonexistent";
  o.update_baseline = true;
  ASSERT_EQ(run(o), 0) << err_.str();
  o.update_baseline = false;
  o.check = true;
  o.inputs = {file("a.h5")};
  EXPECT_EQ(run(o), 1) << "without --only-given the other runs' metrics are missing";
  EXPECT_NE(out_.str().find("sls-tiny-x.decay"), std::string::npos);
  o.only_given = true;
  EXPECT_EQ(run(o), 0) << out_.str();
  EXPECT_NE(out_.str().find("14 metrics: 14 ok, 0 REGRESSION, 0 missing, 0 new"), std::string::npos) << out_.str();
  EXPECT_NE(out_.str().find("2 baseline runs not given were skipped (car-tiny, sls-tiny-x)"), std::string::npos) << out_.str();
  EXPECT_EQ(out_.str().find("sls-tiny-x.decay"), std::string::npos) << out_.str();
  // A regression in the given run still fails.
  RunSpec broken = a;
  broken.linearity = 5e-7;
  write_run(file("a.h5"), broken);
  EXPECT_EQ(run(o), 1) << out_.str();
  // --quiet lists only what is not ok, the summary still counts everything.
  o.quiet = true;
  EXPECT_EQ(run(o), 1);
  EXPECT_NE(out_.str().find("sls-tiny.linearity "), std::string::npos) << out_.str();
  EXPECT_EQ(out_.str().find("sls-tiny.decay "), std::string::npos) << out_.str();
  EXPECT_NE(out_.str().find("14 metrics: 13 ok, 1 REGRESSION"), std::string::npos) << out_.str();
}

TEST(BaselineRuns, AreExactlyTheBuiltinScenariosThatRegressionShRuns) {
  // tests/regression.sh runs `verify --model M --scenario S` for every model of --list-models and
  // every scenario of --list (builtin_scenario_names); the baseline must hold those runs, no more.
  const Baseline b = reports::load_baseline(reports::default_baseline_path());
  std::set<std::string> in_baseline, produced;
  std::vector<std::string> skipped;
  reports::restrict_to(b, {}, &skipped);
  in_baseline.insert(skipped.begin(), skipped.end());
  for (const auto& m : registry::model_names())
    for (const auto& s : verify::builtin_scenario_names(m)) produced.insert(m + "-" + s);
  EXPECT_EQ(in_baseline, produced);
  for (const auto& m : registry::model_names())  // every registered model has runs in it
    EXPECT_FALSE(verify::builtin_scenario_names(m).empty()) << m;
  const std::string sh = slurp(fs::path(QSFV_SOURCE_DIR) / "tests" / "regression.sh");
  EXPECT_NE(sh.find("--list-models"), std::string::npos);
  EXPECT_NE(sh.find("--list |"), std::string::npos);
}

namespace {

/// A `domain check` file as domain/check.cpp writes it (two conditions, one approach each).
void write_domain_check(const std::string& path) {
  core::h5::Writer w(path);
  w.attr("/", "format", "qsfv-domain/1");
  w.attr("/", "model", "sls");
  w.attr("/", "mode", "check");
  w.attr("/", "pass", 0);
  w.attr("/", "unlisted_singularity", 0);
  const std::vector<double> d = {1e-1, 1e-2, 1e-3, 1e-4};
  for (const auto& [name, pass, k] : std::vector<std::tuple<std::string, int, double>>{{"cos_phi", 1, 1.0}, {"cos_beta", 0, 0.0}}) {
    const std::string g = "/soundness/" + name;
    w.attr(g, "kind", "rank");
    w.attr(g, "pass", pass);
    w.attr(g, "samples", 2);
    w.attr(g, "on_singular", pass ? 2 : 0);
    w.attr(g, "off_regular", 2);
    w.attr(g, "exponent", k);
    w.attr(g, "statement", name + (pass ? " is singular" : " is not singular"));
    w.dataset(g + "/distance", d);
    std::vector<double> sig;
    for (int s = 0; s < 2; ++s)
      for (const double x : d) sig.push_back((1 + 0.1 * s) * std::pow(x, k));
    w.dataset(g + "/sigma_rel", 2, 4, sig);
  }
  w.attr("/search", "best_sigma_rel", 0.03);
  w.dataset("/search/sigma_rel", std::vector<double>{0.03, 0.5});
  w.commit();
}

void write_domain_trajectory(const std::string& path) {
  core::h5::Writer w(path);
  w.attr("/", "format", "qsfv-domain/1");
  w.attr("/", "model", "car");
  w.attr("/", "mode", "trajectory");
  w.attr("/", "pass", 0);
  std::vector<double> t(50), a(50), b(50);
  for (std::size_t k = 0; k < 50; ++k) t[k] = 0.1 * static_cast<double>(k), a[k] = 50 - static_cast<double>(k), b[k] = 5.0;
  w.dataset("/t", t);
  w.dataset("/margins_rel/cos_theta", a);
  w.attr("/margins_rel", "threshold_cos_theta", 0.01);
  w.attr("/margins_rel", "min_cos_theta", 1.0 - 0.5);
  w.attr("/margins_rel", "t_min_cos_theta", 4.9);
  w.dataset("/margins_rel/delta1", b);
  w.attr("/margins_rel", "threshold_delta1", 1e-5);
  w.attr("/margins_rel", "min_delta1", 5.0);
  w.attr("/margins_rel", "t_min_delta1", 0.0);
  w.commit();
}

void write_domain_slice(const std::string& path) {
  write_domain(path);
  const auto d = std::get<reports::DomainFile>(reports::load_input(path));
  core::h5::Writer w(path);
  w.attr("/", "format", "qsfv-domain/1");
  w.attr("/", "model", "sls");
  w.attr("/", "mode", "slice");
  w.attr("/", "heatmap", "sigma_rel");
  w.attr("/", "x_label", "phi");
  w.attr("/", "y_label", "thrust");
  w.attr("/", "x", "phi");
  w.attr("/", "y", "u0");
  w.dataset("/sigma_rel", d.map);
  w.dataset("/axis_x", d.axis_x);
  w.dataset("/axis_y", d.axis_y);
  w.dataset("/curves/cos_phi", 2, 4, std::vector<double>{0.5, 0, 0.5, 2, 0.5, 2, 0.6, 4});
  w.commit();
}

}  // namespace

TEST_F(ReportTest, DomainCheckTrajectoryAndSliceFiles) {
  write_domain_check(file("check.h5"));
  write_domain_trajectory(file("traj.h5"));
  write_domain_slice(file("slice.h5"));
  const auto c = std::get<reports::DomainFile>(reports::load_input(file("check.h5")));
  ASSERT_EQ(c.soundness.size(), 2u);
  EXPECT_EQ(c.soundness[0].name, "cos_phi");  // in the file's order
  EXPECT_EQ(c.soundness[0].sigma_rel.rows(), 2);
  ASSERT_EQ(c.checks.size(), 3u) << "soundness per condition + completeness";
  EXPECT_EQ(c.checks[1].name, "soundness.cos_beta");
  EXPECT_FALSE(c.checks[1].pass);
  EXPECT_TRUE(c.checks[0].pass);
  EXPECT_DOUBLE_EQ(c.checks[0].value, 1.0) << "the vanishing exponent";
  EXPECT_EQ(c.checks[2].name, "completeness");
  EXPECT_DOUBLE_EQ(c.checks[2].value, 0.03);
  const auto t = std::get<reports::DomainFile>(reports::load_input(file("traj.h5")));
  ASSERT_EQ(t.margins_rel.size(), 2u);
  ASSERT_EQ(t.checks.size(), 2u);
  EXPECT_EQ(t.checks[0].name, "margin.cos_theta");
  EXPECT_FALSE(t.checks[0].pass) << "min ratio 0.5 < 1";
  EXPECT_TRUE(t.checks[1].pass);
  const reports::Figure tf = reports::trajectory_figure(t);
  EXPECT_TRUE(tf.panels.at(0).has_yrange && tf.panels[0].ymin < 1 && tf.panels[0].ymax > 1);
  const auto s = std::get<reports::DomainFile>(reports::load_input(file("slice.h5")));
  EXPECT_EQ(s.xlabel, "phi [rad]") << "units from the registry's states()";
  EXPECT_EQ(s.ylabel, "thrust [N]") << "an input's unit";
  const reports::Figure hm = reports::domain_figure(s);
  ASSERT_EQ(hm.overlays.size(), 1u);
  ASSERT_EQ(hm.overlays[0].segments.size(), 2u);
  EXPECT_EQ(hm.overlays[0].segments[1][3], 4.0);
  EXPECT_NE(reports::figure_script(hm, "x").find("data index 1 using 1:2 with lines"), std::string::npos);
  if (!have_gnuplot()) GTEST_FAIL() << "gnuplot not installed (apt-get install -y gnuplot-nox)";
  reports::Options o;
  o.inputs = {file("check.h5"), file("traj.h5"), file("slice.h5")};
  ASSERT_EQ(run(o), 0) << err_.str();
  const fs::path out = file("out");
  EXPECT_GT(fs::file_size(out / "check" / "approach.png"), 1000u);
  EXPECT_GT(fs::file_size(out / "traj" / "margins.png"), 1000u);
  EXPECT_GT(fs::file_size(out / "slice" / "heatmap.png"), 1000u);
  const std::string md = slurp(out / "index.md");
  EXPECT_NE(md.find("Domain check check — FAIL: soundness.cos\\_beta"), std::string::npos) << md;
  EXPECT_NE(md.find("| `cos_beta` | rank | **NOT sound** | 2 | 0 | 2 | 0 | cos\\_beta is not singular |"), std::string::npos) << md;
  EXPECT_NE(md.find("Domain trajectory traj — FAIL: margin.cos\\_theta"), std::string::npos) << md;
  EXPECT_NE(md.find("| check | domain | `" + file("check.h5") + "` | FAIL: soundness.cos\\_beta |"), std::string::npos) << md;
  expect_valid_markdown(out / "index.md");
}

// ---------------------------------------------------------------------------------------------
// The figure defects of issue 29 (item 11), each seen on a headless-Chromium screenshot: every
// assertion below fails on the old figures.

namespace {

/// The value after `key` in a script ("set rmargin at screen " → 0.76); NaN when absent.
double script_number(const std::string& script, const std::string& key) {
  const auto at = script.find(key);
  return at == std::string::npos ? std::nan("") : std::strtod(script.c_str() + at + key.size(), nullptr);
}

/// A 4 × 3 rate × delay grid written as verify writes it, failing at low rate and high delay.
verify::CampaignResult grid_campaign() {
  verify::CampaignResult r;
  r.spec.name = "grid";
  r.spec.model = "sls";
  r.spec.scenario = "figure8";
  r.spec.text = R"({"limits": {"degradation": 0.05, "tracking_final": 0.05}})";
  long i = 0;
  for (const double rate : {50.0, 100.0, 250.0, 500.0})
    for (const double delay : {0.0, 0.5, 1.0}) {
      verify::CampaignRun c;
      c.index = i++;
      c.draws = {{"control.rate", rate, false}, {"control.delay", delay, false}};
      const double deg = (1 + 2 * delay) * 2.0 / rate;
      c.pass = deg <= 0.05;
      c.completed = true;
      c.severity = deg / 0.05;
      c.metrics = {{"degradation", deg}, {"completed", 40.0}};
      c.checks = {{"degradation", c.pass}, {"completed", true}};
      r.runs.push_back(c);
    }
  return r;
}

}  // namespace

// 1: the decay legend sat inside the frame, over the deviation curve and the error floor.
TEST_F(ReportTest, DecayLegendIsBelowTheFrame) {
  write_run(file("sls.h5"), {});
  const auto figs = reports::run_figures(load_run_file(file("sls.h5")));
  const reports::Figure* f = find_figure(figs, "decay");
  ASSERT_NE(f, nullptr);
  EXPECT_EQ(f->key.find("inside"), std::string::npos) << f->key;
  EXPECT_NE(reports::figure_script(*f, "x").find("set key outside below"), std::string::npos);
}

// 2: north/east (±0.5 m) and down (−10 m) on one axis: each scale group gets its own panel.
TEST_F(ReportTest, PanelCurvesOnScalesApartAreSplit) {
  write_run(file("sls.h5"), {});
  reports::RunFile r = load_run_file(file("sls.h5"));
  const auto whole = reports::run_figures(r);
  EXPECT_EQ(find_figure(whole, "states")->panels.at(0).series.size(), 3u) << "comparable scales stay together";
  for (Eigen::Index k = 0; k < r.x.rows(); ++k) r.x(k, 2) = -10 + 0.05 * std::sin(0.3 * static_cast<double>(k));
  const auto figs = reports::run_figures(r);
  const reports::Figure& st = *find_figure(figs, "states");
  ASSERT_EQ(st.panels.size(), 4u) << "p_L split in two, then α/β and η";
  EXPECT_EQ(st.panels[0].series.size(), 2u);
  ASSERT_EQ(st.panels[1].series.size(), 1u);
  EXPECT_NE(st.panels[1].series[0].title.find("down"), std::string::npos);
  EXPECT_NE(st.panels[1].title.find("load position"), std::string::npos) << st.panels[1].title;
  EXPECT_GT(st.height, find_figure(whole, "states")->height) << "room for the extra panel";
}

// 3: rotor commands in 0.76…0.98 were drawn on a fixed [0, 1]: the range follows the data and
// the limit 1 near them is a line (0, far away, is neither in range nor drawn).
TEST_F(ReportTest, RotorRangeFollowsTheCommandsWithTheLimitDrawn) {
  write_run(file("sls.h5"), {});
  reports::RunFile r = load_run_file(file("sls.h5"));
  for (Eigen::Index k = 0; k < r.rotor.rows(); ++k)
    for (Eigen::Index j = 0; j < r.rotor.cols(); ++j)
      r.rotor(k, j) = 0.87 + 0.11 * std::sin(0.2 * static_cast<double>(k) + static_cast<double>(j));
  const auto figs = reports::run_figures(r);
  const reports::Panel& p = find_figure(figs, "rotor")->panels.at(0);
  ASSERT_TRUE(p.has_yrange);
  EXPECT_GT(p.ymin, 0.6) << "not [0:1]";
  EXPECT_LT(p.ymin, 0.76);
  EXPECT_GT(p.ymax, 1.0) << "the limit inside the frame";
  EXPECT_LT(p.ymax, 1.1);
  ASSERT_EQ(p.refs.size(), 1u);
  EXPECT_EQ(p.refs[0].y, 1.0);
  EXPECT_EQ(reports::figure_script(*find_figure(figs, "rotor"), "x").find("set yrange [-0.05"), std::string::npos);
}

// 4: the HTML check tables broke numbers across lines ("2.73028e-↵10").
TEST_F(ReportTest, HtmlNumericCellsDoNotWrap) {
  write_run(file("sls.h5"), {});
  reports::Options o;
  o.inputs = {file("sls.h5")};
  o.gnuplot = "/nonexistent";
  ASSERT_EQ(run(o), 0) << err_.str();
  const std::string html = slurp(fs::path(file("out")) / "index.html");
  const auto css = html.find("td.r{");
  ASSERT_NE(css, std::string::npos);
  EXPECT_NE(html.substr(css, html.find('}', css) - css).find("white-space:nowrap"), std::string::npos);
  EXPECT_NE(html.find("<td class=\"r\">2.7e-10</td>"), std::string::npos) << "the linearity value is a numeric cell";
}

// 5: the inputs legend ("max thrust 20 N …") was clipped at the figure's right edge.
TEST_F(ReportTest, LegendBesideThePanelsFits) {
  write_run(file("sls.h5"), {});
  const auto figs = reports::run_figures(load_run_file(file("sls.h5")));
  const reports::Figure& in = *find_figure(figs, "inputs");
  const std::string title = in.panels.at(0).refs.at(0).title;
  const double right = script_number(reports::figure_script(in, "x"), "set rmargin at screen ");
  ASSERT_TRUE(std::isfinite(right));
  const double chars = static_cast<double>(title.size());  // bytes ≥ printed characters
  EXPECT_GE((1 - right) * in.width, 7 * chars * 0.9) << title;
  reports::Figure longer = in;  // a longer entry than any shipped: the panels make room for it
  longer.panels[0].refs[0].title = std::string(50, 'x');
  const double narrower = script_number(reports::figure_script(longer, "x"), "set rmargin at screen ");
  EXPECT_GE((1 - narrower) * in.width, 7 * 50.0) << narrower;
  const double usual = script_number(reports::figure_script(*find_figure(figs, "tracking"), "x"), "set rmargin at screen ");
  EXPECT_DOUBLE_EQ(usual, 0.76) << "short legends keep the usual width";
}

// 6: the 3-D path had equal x and y but a stretched height.
TEST_F(ReportTest, ThreeDPathHasEqualScalesOnAllAxes) {
  write_run2(file("r2.h5"));
  const auto figs = reports::run_figures(load_run_file(file("r2.h5")));
  const reports::Figure& p3 = *find_figure(figs, "path3d");
  const std::string gp = reports::figure_script(p3, "x");
  EXPECT_NE(gp.find("set view equal xyz"), std::string::npos);
  const double step = p3.panels.at(0).tic_step;
  ASSERT_GT(step, 0);
  EXPECT_DOUBLE_EQ(script_number(gp, "set ztics "), step);
  EXPECT_DOUBLE_EQ(script_number(gp, "set xtics "), step);
}

// 7: scatters with room around the markers and the spec's limit; a rate × delay grid as a heat
// map of the verdict (severity) and of the degradation, not as two 1-D scatters.
TEST_F(ReportTest, CampaignScattersHaveLimitsAndGridsHeatMaps) {
  verify::write_campaign_h5(grid_campaign(), nlohmann::json::object(), nlohmann::json::object(), file("g.h5"));
  const auto in = reports::load_input(file("g.h5"));
  const auto& c = std::get<reports::CampaignFile>(in);
  ASSERT_EQ(c.severity.size(), 12u);
  ASSERT_EQ(c.limits.size(), 2u);
  const auto figs = reports::figures_for(in);
  std::vector<std::string> names;
  for (const auto& f : figs) names.push_back(f.name);
  EXPECT_EQ(names, (std::vector<std::string>{"quantiles", "grid-severity", "grid-degradation"}));
  const reports::Figure& sev = figs[1];
  ASSERT_TRUE(sev.heatmap);
  EXPECT_EQ(sev.z.rows(), 3);
  EXPECT_EQ(sev.z.cols(), 4);
  EXPECT_EQ(sev.xticks, (std::vector<std::string>{"50", "100", "250", "500"}));
  EXPECT_EQ(sev.yticks, (std::vector<std::string>{"0", "0.5", "1"}));
  EXPECT_DOUBLE_EQ(sev.z(2, 0), 6.0 / 50 / 0.05) << "rate 50, delay 1";
  EXPECT_NE(sev.cell_text.at(8).find("FAIL"), std::string::npos) << "row delay 1, column rate 50";
  EXPECT_EQ(sev.xlabel, "control.rate [Hz]");
  const std::string gp = reports::figure_script(sev, "x");
  EXPECT_NE(gp.find("with image"), std::string::npos);
  EXPECT_NE(gp.find("using 1:2:4 with labels"), std::string::npos);
  EXPECT_NE(gp.find("set xtics (\"50\" 0"), std::string::npos);
  EXPECT_DOUBLE_EQ(figs[2].cb_centre, 0.05) << "degradation coloured about its limit";
  // A campaign that is not a grid keeps its scatters, now with room and the limit line.
  verify::CampaignResult t = tiny_campaign();
  t.spec.text = R"({"limits": {"degradation": 0.5}})";
  verify::write_campaign_h5(t, nlohmann::json::object(), nlohmann::json::object(), file("t.h5"));
  const auto tf = reports::figures_for(reports::load_input(file("t.h5")));
  const reports::Figure* sc = find_figure(tf, "scatter-1");
  ASSERT_NE(sc, nullptr);
  EXPECT_NE(reports::figure_script(*sc, "x").find("set offsets graph 0.04"), std::string::npos);
  const reports::Panel& deg = sc->panels.at(0);
  ASSERT_EQ(deg.refs.size(), 1u);
  EXPECT_EQ(deg.refs[0].y, 0.5);
  EXPECT_TRUE(deg.has_yrange && deg.ymin < 0.1 && deg.ymax > 1.0) << "every run and the limit inside the frame";
  EXPECT_EQ(sc->panels.at(1).refs.at(0).y, 40.0) << "completed: the final time";
}

// 8: the heat-map legend covered the x label; a file without a map printed an internal attribute name.
TEST_F(ReportTest, DomainReportSaysPlainlyWhyThereIsNoMap) {
  write_domain_slice(file("slice.h5"));
  const reports::Figure hm = reports::domain_figure(std::get<reports::DomainFile>(reports::load_input(file("slice.h5"))));
  const std::string gp = reports::figure_script(hm, "x");
  EXPECT_EQ(gp.find("set key outside bottom"), std::string::npos);
  EXPECT_NE(gp.find("set key outside top"), std::string::npos);
  write_domain_trajectory(file("traj.h5"));
  write_domain_check(file("check.h5"));
  reports::Options o;
  o.inputs = {file("traj.h5"), file("check.h5")};
  o.gnuplot = "/nonexistent";
  ASSERT_EQ(run(o), 0) << err_.str();
  for (const char* page : {"index.md", "index.html"}) {
    const std::string text = slurp(fs::path(file("out")) / page);
    EXPECT_EQ(text.find("root attribute"), std::string::npos) << page;
    EXPECT_NE(text.find("a domain trajectory (the margins along one run"), std::string::npos) << page;
    EXPECT_NE(text.find("domain --model car slice"), std::string::npos) << page;
    EXPECT_NE(text.find("domain --model sls slice"), std::string::npos) << page;
  }
  const auto approach = reports::approach_figure(std::get<reports::DomainFile>(reports::load_input(file("check.h5"))));
  ASSERT_TRUE(approach.has_value());
  EXPECT_EQ(approach->key, "off") << "no per-panel 'sample k' legends crowding the x labels";
}

// 9: five cosine margins at ~10 × their thresholds coincided on one axis: one panel each.
TEST_F(ReportTest, TrajectoryMarginsAreSmallMultiples) {
  write_domain_trajectory(file("traj.h5"));
  const auto t = std::get<reports::DomainFile>(reports::load_input(file("traj.h5")));
  const reports::Figure f = reports::trajectory_figure(t);
  ASSERT_EQ(f.panels.size(), t.margins_rel.size());
  for (std::size_t i = 0; i < f.panels.size(); ++i) {
    ASSERT_EQ(f.panels[i].series.size(), 1u);
    EXPECT_EQ(f.panels[i].title, reports::parts::esc(t.margins_rel[i].name));
    ASSERT_EQ(f.panels[i].refs.size(), 1u);
    EXPECT_EQ(f.panels[i].refs[0].y, 1.0) << "the threshold in every panel";
  }
}
