// tests/campaign_spec_test.cpp — campaign files (verify/campaign/campaign_spec.hpp): parsing to exact
// values, deterministic per-run draws, the distributions' moments over 2e5 runs (with planted
// defects that must fail the same assertions), the grid's mixed-radix order, summarize() against
// hand-computed statistics, and bad or hostile files → core::InputError naming file and field.
#include "verify/campaign/campaign_spec.hpp"

#include "core/random.hpp"

#include "test_util.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <numbers>
#include <set>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using core::InputError;
using verify::CampaignSpec;
using verify::Dist;
using verify::Draw;

/// The model's variables for these tests (the CLI passes the registry's predicate).
std::optional<std::string> known(const std::string& name) {
  static const std::set<std::string> names = {"plant.m_Q", "plant.m_L",    "plant.L",       "x0.0", "x0.1",
                                              "wind.speed", "control.rate", "control.delay", "u",    "n",
                                              "t",          "a.x",          "b.y",           "x[2]"};
  if (names.count(name)) return std::nullopt;
  return "unknown parameter of model sls (known: m_Q, m_L, L)";
}

/// A valid campaign around `body` (the remaining top-level fields).
std::string campaign(const std::string& body) {
  return R"({"format": "qsfv-campaign-spec/1", "name": "c", "model": "sls", "scenario": "figure8", )" + body + "}";
}

CampaignSpec parse(const std::string& text) { return verify::parse_campaign(text, "camp.json", known); }

/// what() of the InputError `f` throws (a test failure if it throws nothing or something else).
using qsfv_test::input_error;

const char* const kValid = R"({
  "format": "qsfv-campaign-spec/1",
  "name": "sls-figure8-robust",
  "description": "free text",
  "model": "sls",
  "scenario": "figure8",
  "runs": 6,
  "seed": 42,
  "actuator": "px4",
  "fixed": { "control.delay": 1 },
  "vary": {
    "plant.m_L": {"dist": "uniform", "min": -0.2, "max": 0.2, "relative": true},
    "plant.L":   {"dist": "normal", "mean": 0, "std": 0.02, "relative": true},
    "x0.0":      {"dist": "truncated_normal", "mean": 0, "std": 0.1, "min": -0.3, "max": 0.3},
    "wind.speed": {"dist": "uniform", "min": 0, "max": 2}
  },
  "grid": { "plant.m_Q": [1.5, 2.5], "control.rate": [50, 100, 250] },
  "limits": { "tracking_rms": 1.0, "degradation": 0.05 }
}
)";

// ---------------------------------------------------------------------------------------------
// Parsing

TEST(CampaignParse, ValidFileGivesTheExactValuesInFileOrder) {
  const CampaignSpec s = parse(kValid);
  EXPECT_EQ(s.source, "camp.json");
  EXPECT_EQ(s.text, kValid);
  EXPECT_EQ(s.name, "sls-figure8-robust");
  EXPECT_EQ(s.description, "free text");
  EXPECT_EQ(s.model, "sls");
  EXPECT_EQ(s.scenario, "figure8");
  EXPECT_EQ(s.actuator, verify::ActuatorKind::px4);
  EXPECT_EQ(s.runs, 6);
  EXPECT_EQ(s.seed, 42u);
  ASSERT_EQ(s.fixed.size(), 1u);
  EXPECT_EQ(s.fixed[0], (std::pair<std::string, double>{"control.delay", 1.0}));

  ASSERT_EQ(s.vary.size(), 4u);  // file order, not sorted (sorted would put plant.L first)
  EXPECT_EQ(s.vary[0].first, "plant.m_L");
  EXPECT_EQ(s.vary[0].second.dist, Dist::uniform);
  EXPECT_EQ(s.vary[0].second.a, -0.2);
  EXPECT_EQ(s.vary[0].second.b, 0.2);
  EXPECT_TRUE(s.vary[0].second.relative);
  EXPECT_EQ(s.vary[1].first, "plant.L");
  EXPECT_EQ(s.vary[1].second.dist, Dist::normal);
  EXPECT_EQ(s.vary[1].second.mean, 0.0);
  EXPECT_EQ(s.vary[1].second.std, 0.02);
  EXPECT_TRUE(s.vary[1].second.relative);
  EXPECT_EQ(s.vary[2].first, "x0.0");
  EXPECT_EQ(s.vary[2].second.dist, Dist::truncated_normal);
  EXPECT_EQ(s.vary[2].second.mean, 0.0);
  EXPECT_EQ(s.vary[2].second.std, 0.1);
  EXPECT_EQ(s.vary[2].second.a, -0.3);
  EXPECT_EQ(s.vary[2].second.b, 0.3);
  EXPECT_FALSE(s.vary[2].second.relative);
  EXPECT_EQ(s.vary[3].first, "wind.speed");
  EXPECT_EQ(s.vary[3].second.a, 0.0);
  EXPECT_EQ(s.vary[3].second.b, 2.0);
  EXPECT_FALSE(s.vary[3].second.relative);

  ASSERT_EQ(s.grid.size(), 2u);  // file order: plant.m_Q before control.rate
  EXPECT_EQ(s.grid[0].first, "plant.m_Q");
  EXPECT_EQ(s.grid[0].second, (std::vector<double>{1.5, 2.5}));
  EXPECT_EQ(s.grid[1].first, "control.rate");
  EXPECT_EQ(s.grid[1].second, (std::vector<double>{50, 100, 250}));

  ASSERT_EQ(s.limits.size(), 2u);
  EXPECT_EQ(s.limits[0], (std::pair<std::string, double>{"tracking_rms", 1.0}));
  EXPECT_EQ(s.limits[1], (std::pair<std::string, double>{"degradation", 0.05}));
}

TEST(CampaignParse, DefaultsAndOptionalFields) {
  const CampaignSpec s = parse(campaign(R"("runs": 3)"));
  EXPECT_EQ(s.seed, 1u);
  EXPECT_EQ(s.runs, 3);
  EXPECT_EQ(s.description, "");
  EXPECT_FALSE(s.actuator.has_value());
  EXPECT_TRUE(s.fixed.empty() && s.vary.empty() && s.grid.empty() && s.limits.empty());
  EXPECT_EQ(verify::grid_points(s), 1);
  // The largest seed and run count are accepted; a bracketed variable name too.
  const CampaignSpec big = parse(campaign(R"("runs": 100000, "seed": 9223372036854775807, "fixed": {"x[2]": 3})"));
  EXPECT_EQ(big.runs, 100000);
  EXPECT_EQ(big.seed, 9223372036854775807ull);
  EXPECT_EQ(big.fixed[0].first, "x[2]");
}

TEST(CampaignParse, RunDrawsFixedThenGridThenVary) {
  const CampaignSpec s = parse(kValid);
  const std::vector<Draw> d = verify::draw_run(s, 0);
  std::vector<std::string> names;
  std::vector<bool> relative;
  for (const Draw& x : d) names.push_back(x.variable), relative.push_back(x.relative);
  EXPECT_EQ(names, (std::vector<std::string>{"control.delay", "plant.m_Q", "control.rate", "plant.m_L", "plant.L",
                                             "x0.0", "wind.speed"}));
  EXPECT_EQ(relative, (std::vector<bool>{false, false, false, true, true, false, false}));
  EXPECT_EQ(d[0].value, 1.0);
  EXPECT_EQ(d[1].value, 1.5);
  EXPECT_EQ(d[2].value, 50.0);
  // Run 4 = (1, 1) in radix (2, 3): m_Q 2.5, rate 100.
  const std::vector<Draw> d4 = verify::draw_run(s, 4);
  EXPECT_EQ(d4[1].value, 2.5);
  EXPECT_EQ(d4[2].value, 100.0);
}

// ---------------------------------------------------------------------------------------------
// Determinism

const char* const kRandomBody = R"("runs": 100, "seed": 5, "vary": {
    "u": {"dist": "uniform", "min": -0.2, "max": 0.6},
    "n": {"dist": "normal", "mean": 0.5, "std": 2},
    "t": {"dist": "truncated_normal", "mean": 0, "std": 1, "min": -0.5, "max": 1.5}})";

TEST(CampaignDraws, DependOnlyOnSeedAndRunIndex) {
  const CampaignSpec s = parse(campaign(kRandomBody));
  const std::vector<Draw> a7 = verify::draw_run(s, 7), a3 = verify::draw_run(s, 3);
  EXPECT_EQ(verify::draw_run(s, 7), a7);  // the same call twice
  EXPECT_EQ(verify::draw_run(s, 3), a3);
  const CampaignSpec s2 = parse(campaign(kRandomBody));  // fresh spec, the other order
  EXPECT_EQ(verify::draw_run(s2, 3), a3);
  EXPECT_EQ(verify::draw_run(s2, 7), a7);
  // Independent of the run count (so of the other runs).
  CampaignSpec s8 = s;
  verify::apply_overrides(s8, 8, std::nullopt);
  EXPECT_EQ(s8.runs, 8);
  EXPECT_EQ(verify::draw_run(s8, 7), a7);

  // The documented algorithm: RandomStream(stream_seed(seed, i, 0)), draws in file order.
  core::RandomStream r(core::stream_seed(5, 7, 0));
  EXPECT_EQ(a7[0].value, r.uniform(-0.2, 0.6));
  EXPECT_EQ(a7[1].value, 0.5 + 2 * r.normal());

  // Different run or seed → different values (every variable).
  CampaignSpec s6 = s;
  verify::apply_overrides(s6, std::nullopt, 6);
  EXPECT_EQ(s6.seed, 6u);
  const std::vector<Draw> b7 = verify::draw_run(s6, 7);
  ASSERT_EQ(a7.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_NE(a7[k].value, a3[k].value) << a7[k].variable;
    EXPECT_NE(a7[k].value, b7[k].value) << a7[k].variable;
  }
  EXPECT_THROW(verify::draw_run(s, 100), std::out_of_range);
  EXPECT_THROW(verify::draw_run(s, -1), std::out_of_range);
}

// ---------------------------------------------------------------------------------------------
// Distributions over 2e5 runs. Tolerances: 5 standard errors of the estimator (a false failure
// has probability ~6e-7; the draws are deterministic anyway, so a pass is reproducible):
//   SE(mean) = σ/√N;  SE(sample variance) = √((μ4 − σ⁴)/N), for the uniform μ4 − σ⁴ = w⁴/180;
//   SE(sample std) of a normal ≈ σ/√(2N).

double mean_of(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}
double var_of(const std::vector<double>& v) {
  const double m = mean_of(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return s / static_cast<double>(v.size() - 1);
}
double z_score(double observed, double expected, double se) { return (observed - expected) / se; }
double phi(double x) { return std::exp(-0.5 * x * x) / std::sqrt(2 * std::numbers::pi); }
double Phi(double x) { return 0.5 * std::erfc(-x / std::numbers::sqrt2); }

TEST(CampaignDraws, MomentsMatchTheDistributionsAndPlantedDefectsFail) {
  // 2e5 draws: runs are capped at 1e5, so runs 0 … 99999 of seeds 11 and 12 (independent streams).
  constexpr long kRuns = 100000, N = 2 * kRuns;
  CampaignSpec s = parse(campaign(R"("runs": 100000, "vary": {
    "u": {"dist": "uniform", "min": -0.2, "max": 0.6},
    "n": {"dist": "normal", "mean": 0.5, "std": 2},
    "t": {"dist": "truncated_normal", "mean": 0, "std": 1, "min": -0.5, "max": 1.5}})"));
  const double a = -0.2, b = 0.6, w = b - a;
  std::vector<double> u, n, t, u_bad, t_bad;
  long exact_uniform = 0, exact_rejection = 0, accepted_first = 0;
  for (const std::uint64_t seed : {11u, 12u}) {
    verify::apply_overrides(s, std::nullopt, seed);
    for (long i = 0; i < kRuns; ++i) {
      const std::vector<Draw> d = verify::draw_run(s, i);
      u.push_back(d[0].value), n.push_back(d[1].value), t.push_back(d[2].value);
      // The same stream, by hand: the uniform is the first draw, the truncated normal's first
      // candidate the third value (the normal's pair leaves a spare).
      core::RandomStream r(core::stream_seed(seed, static_cast<std::uint64_t>(i), 0));
      const double u01 = r.uniform01();
      exact_uniform += d[0].value == a + (b - a) * u01;
      // Planted defect 1: the uniform on [min, max) scaled 2 % short.
      u_bad.push_back(a + 0.98 * (b - a) * u01);
      r.normal();
      const double z = r.normal();
      // Planted defect 2: the truncated normal clamped to [min, max] instead of rejected.
      t_bad.push_back(std::clamp(z, -0.5, 1.5));
      if (z >= -0.5 && z <= 1.5) ++accepted_first, exact_rejection += d[2].value == z;
    }
  }
  ASSERT_EQ(static_cast<long>(u.size()), N);
  EXPECT_EQ(exact_uniform, N);
  EXPECT_EQ(exact_rejection, accepted_first);
  EXPECT_GT(accepted_first, N / 2);  // mass 0.625

  // Uniform: mean (a+b)/2 = 0.2, variance w²/12 = 0.05333.
  const double se_mean_u = w / std::sqrt(12.0 * N), se_var_u = w * w / std::sqrt(180.0 * N);
  EXPECT_LT(std::abs(z_score(mean_of(u), (a + b) / 2, se_mean_u)), 5.0) << mean_of(u);
  EXPECT_LT(std::abs(z_score(var_of(u), w * w / 12, se_var_u)), 5.0) << var_of(u);
  EXPECT_GE(*std::min_element(u.begin(), u.end()), a);
  EXPECT_LT(*std::max_element(u.begin(), u.end()), b);
  // (Observed: mean 0.199331, z = −1.30; variance 0.053309, z = −0.23.) The defect fails both
  // assertions — expected −15.5 and −19.8 SE off, observed −16.8 (mean 0.191344) and −20.0
  // (variance 0.051198) — and sits at its own expected values a + 0.49 w = 0.192 and
  // 0.98² w²/12 = 0.051221.
  EXPECT_GT(std::abs(z_score(mean_of(u_bad), (a + b) / 2, se_mean_u)), 5.0) << mean_of(u_bad);
  EXPECT_GT(std::abs(z_score(var_of(u_bad), w * w / 12, se_var_u)), 5.0) << var_of(u_bad);
  EXPECT_NEAR(mean_of(u_bad), 0.192, 5 * 0.98 * se_mean_u);
  EXPECT_NEAR(var_of(u_bad), 0.051221, 5 * 0.9604 * se_var_u);

  // Normal: mean 0.5, std 2 (observed 0.505954, z = 1.33; 1.998414, z = −0.50).
  EXPECT_LT(std::abs(z_score(mean_of(n), 0.5, 2 / std::sqrt(double(N)))), 5.0) << mean_of(n);
  EXPECT_LT(std::abs(z_score(std::sqrt(var_of(n)), 2.0, 2 / std::sqrt(2.0 * N))), 5.0) << std::sqrt(var_of(n));

  // Truncated normal N(0, 1) on [−0.5, 1.5]: mean (φ(α) − φ(β))/(Φ(β) − Φ(α)) = 0.356273,
  // SE from the closed-form variance 1 + (αφ(α) − βφ(β))/Z − mean² = 0.280248.
  const double al = -0.5, be = 1.5, Z = Phi(be) - Phi(al);
  const double mean_t = (phi(al) - phi(be)) / Z;
  const double var_t = 1 + (al * phi(al) - be * phi(be)) / Z - mean_t * mean_t;
  EXPECT_NEAR(mean_t, 0.3562728841770598, 1e-12);
  EXPECT_NEAR(var_t, 0.28024815015122495, 1e-12);
  const double se_t = std::sqrt(var_t / N);
  EXPECT_LT(std::abs(z_score(mean_of(t), mean_t, se_t)), 5.0) << mean_of(t);  // observed 0.358231, z = 1.65
  const double t_min = *std::min_element(t.begin(), t.end()), t_max = *std::max_element(t.begin(), t.end());
  EXPECT_GE(t_min, -0.5);
  EXPECT_LE(t_max, 1.5);
  EXPECT_LT(t_min, -0.499);  // fills the interval, not a narrower one
  EXPECT_GT(t_max, 1.499);
  // Clamping instead of rejecting: mean aΦ(α) + b(1 − Φ(β)) + φ(α) − φ(β) = 0.168490, ~160 SE off.
  EXPECT_GT(std::abs(z_score(mean_of(t_bad), mean_t, se_t)), 5.0) << mean_of(t_bad);
  EXPECT_NEAR(mean_of(t_bad), 0.16848976363870147, 5 / std::sqrt(double(N)));
}

TEST(CampaignDraws, NormalMassUsesTheTailAndMatchesReferenceValues) {
  // References from mpmath at 40 digits.
  EXPECT_NEAR(verify::normal_mass(0, 1, -1, 1), 0.6826894921370859, 1e-15);
  EXPECT_NEAR(verify::normal_mass(0, 1, 5, 10) / 2.866515718791939e-7, 1.0, 1e-12);
  EXPECT_NEAR(verify::normal_mass(0, 1, -10, -5) / 2.866515718791939e-7, 1.0, 1e-12);
  // Far tail: Φ(31) − Φ(30) is 0 in doubles; the upper-tail form keeps 4.9067e-198.
  EXPECT_NEAR(verify::normal_mass(0, 1, 30, 31) / 4.906713927147917e-198, 1.0, 1e-10);
  // Scaling: N(2, 0.5) on [2.5, 7] = N(0, 1) on [1, 10].
  EXPECT_NEAR(verify::normal_mass(2, 0.5, 2.5, 7), 0.5 * std::erfc(1 / std::numbers::sqrt2), 1e-15);
}

// ---------------------------------------------------------------------------------------------
// Grid

TEST(CampaignGrid, MixedRadixWithTheFirstVariableSlowest) {
  const CampaignSpec s = parse(campaign(R"("grid": {"a.x": [1, 2, 3], "b.y": [10, 20]})"));
  EXPECT_EQ(s.runs, 6);
  EXPECT_EQ(verify::grid_points(s), 6);
  const std::vector<std::pair<double, double>> expected = {{1, 10}, {1, 20}, {2, 10}, {2, 20}, {3, 10}, {3, 20}};
  for (long i = 0; i < 6; ++i) {
    const std::vector<Draw> d = verify::draw_run(s, i);
    ASSERT_EQ(d.size(), 2u);
    EXPECT_EQ(d[0].variable, "a.x");
    EXPECT_EQ(d[1].variable, "b.y");
    EXPECT_EQ(std::make_pair(d[0].value, d[1].value), expected[static_cast<std::size_t>(i)]) << "run " << i;
    EXPECT_FALSE(d[0].relative || d[1].relative);
  }
  EXPECT_THROW(verify::draw_run(s, 6), std::out_of_range);
  // "runs" equal to the grid size is accepted; another value is an error.
  EXPECT_EQ(parse(campaign(R"("runs": 6, "grid": {"a.x": [1, 2, 3], "b.y": [10, 20]})")).runs, 6);
  EXPECT_CONTAINS(input_error([] { parse(campaign(R"("runs": 5, "grid": {"a.x": [1, 2, 3], "b.y": [10, 20]})")); }),
                  "camp.json: field 'runs': the grid has 6 points, got 5");
}

TEST(CampaignGrid, GridWithVaryDrawsPerPoint) {
  const CampaignSpec s =
      parse(campaign(R"("seed": 3, "grid": {"a.x": [1, 2]}, "vary": {"u": {"dist": "uniform", "min": 0, "max": 1}})"));
  EXPECT_EQ(s.runs, 2);
  const std::vector<Draw> d1 = verify::draw_run(s, 1);
  ASSERT_EQ(d1.size(), 2u);
  EXPECT_EQ(d1[0].value, 2.0);
  EXPECT_EQ(d1[1].value, core::RandomStream(core::stream_seed(3, 1, 0)).uniform(0, 1));
}

TEST(CampaignGrid, SizeCaps) {
  std::string list400 = "[0";
  for (int k = 1; k < 400; ++k) list400.append(",").append(std::to_string(k));
  list400 += "]";
  EXPECT_CONTAINS(input_error([&] { parse(campaign(R"("grid": {"a.x": )" + list400 + R"(, "b.y": )" + list400 + "}")); }),
                  "camp.json: field 'grid': more than 100000 grid points");
  std::string list10001 = "[0";
  for (int k = 1; k < 10001; ++k) list10001 += ",0";
  list10001 += "]";
  EXPECT_CONTAINS(input_error([&] { parse(campaign(R"("grid": {"a.x": )" + list10001 + "}")); }),
                  "camp.json: field 'grid.a.x': more than 10000 values (10001)");
  // 250 × 400 = 100000 points is at the cap: accepted.
  std::string list250 = "[0";
  for (int k = 1; k < 250; ++k) list250.append(",").append(std::to_string(k));
  list250 += "]";
  const CampaignSpec s = parse(campaign(R"("grid": {"a.x": )" + list250 + R"(, "b.y": )" + list400 + "}"));
  EXPECT_EQ(s.runs, 100000);
  const std::vector<Draw> last = verify::draw_run(s, 99999);
  EXPECT_EQ(last[0].value, 249.0);
  EXPECT_EQ(last[1].value, 399.0);
  const std::vector<Draw> mid = verify::draw_run(s, 401);  // (1, 1)
  EXPECT_EQ(mid[0].value, 1.0);
  EXPECT_EQ(mid[1].value, 1.0);
}

// ---------------------------------------------------------------------------------------------
// summarize

TEST(CampaignStats, HandComputedValues) {
  // {1, …, 10} shuffled, with NaN, +inf and −inf mixed in.
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  const std::vector<double> v = {4, nan, 10, 1, 7, inf, 2, 9, 3, 8, 5, 6, -inf};
  const verify::MetricStats s = verify::summarize(v);
  EXPECT_EQ(s.count, 10);
  EXPECT_EQ(s.missing, 3);
  EXPECT_DOUBLE_EQ(s.mean, 5.5);
  EXPECT_NEAR(s.std, 3.0276503540974917, 1e-14);  // √(82.5 / 9): n − 1 (n would give 2.8723)
  EXPECT_EQ(s.min, 1.0);
  EXPECT_EQ(s.max, 10.0);
  EXPECT_EQ(s.argmin, 3);
  EXPECT_EQ(s.argmax, 2);
  // R type 7: h = 9p → p05 = 1 + 0.45, p50 = 5 + 0.5, p95 = 9 + 0.55, p99 = 9 + 0.91.
  EXPECT_NEAR(s.p05, 1.45, 1e-12);
  EXPECT_NEAR(s.p50, 5.5, 1e-12);
  EXPECT_NEAR(s.p95, 9.55, 1e-12);
  EXPECT_NEAR(s.p99, 9.91, 1e-12);
}

TEST(CampaignStats, TiesOneValueAndNone) {
  const verify::MetricStats ties = verify::summarize({2, 5, 5, 1, 1});
  EXPECT_EQ(ties.argmax, 1);  // the first of the tied maxima
  EXPECT_EQ(ties.argmin, 3);
  EXPECT_DOUBLE_EQ(ties.mean, 2.8);
  EXPECT_NEAR(ties.p50, 2.0, 1e-15);
  EXPECT_NEAR(ties.p95, 5.0, 1e-15);  // h = 3.8 between 5 and 5
  EXPECT_NEAR(ties.p05, 1.0, 1e-15);  // h = 0.2 between 1 and 1

  const verify::MetricStats one = verify::summarize({3.25});
  EXPECT_EQ(one.count, 1);
  EXPECT_EQ(one.std, 0.0);
  EXPECT_EQ(one.p05, 3.25);
  EXPECT_EQ(one.p99, 3.25);
  EXPECT_EQ(one.argmin, 0);
  EXPECT_EQ(one.argmax, 0);

  const double nan = std::numeric_limits<double>::quiet_NaN();
  const verify::MetricStats none = verify::summarize({nan, nan});
  EXPECT_EQ(none.count, 0);
  EXPECT_EQ(none.missing, 2);
  EXPECT_EQ(none.argmin, -1);
  EXPECT_EQ(none.argmax, -1);
  EXPECT_EQ(verify::summarize({}).count, 0);
}

TEST(CampaignStats, ToJson) {
  const nlohmann::json j = verify::to_json(verify::summarize({1, 2, 3, 4, 5, 6, 7, 8, 9, 10}));
  EXPECT_EQ(j.at("count"), 10);
  EXPECT_EQ(j.at("missing"), 0);
  EXPECT_EQ(j.at("argmin"), 0);
  EXPECT_EQ(j.at("argmax"), 9);
  EXPECT_NEAR(j.at("p95").get<double>(), 9.55, 1e-12);
  EXPECT_NEAR(j.at("std").get<double>(), 3.0276503540974917, 1e-14);
  EXPECT_EQ(j.at("min"), 1.0);
  EXPECT_EQ(j.at("max"), 10.0);
  EXPECT_EQ(j.size(), 12u);
  const nlohmann::json e = verify::to_json(verify::summarize({std::numeric_limits<double>::infinity()}));
  EXPECT_EQ(e.at("missing"), 1);
  EXPECT_TRUE(e.at("mean").is_null());
  EXPECT_TRUE(e.at("p50").is_null());
  EXPECT_EQ(e.at("argmax"), -1);
}

// ---------------------------------------------------------------------------------------------
// Bad files: InputError whose message names the file and the field

struct BadCase {
  const char* what;
  std::string text;
  std::string message;  // a substring of the message
};

TEST(CampaignBadInput, EachNamesTheFileAndTheField) {
  const std::string name65(65, 'a');
  const std::vector<BadCase> cases = {
      {"unknown variable (predicate)", campaign(R"("runs": 2, "vary": {"plant.mass": {"dist": "uniform", "min": 0, "max": 1}})"),
       "camp.json: field 'vary.plant.mass': unknown parameter of model sls (known: m_Q, m_L, L)"},
      {"unknown fixed variable", campaign(R"("runs": 2, "fixed": {"plant.mass": 1})"),
       "camp.json: field 'fixed.plant.mass': unknown parameter of model sls"},
      {"unknown grid variable", campaign(R"("grid": {"plant.mass": [1]})"), "camp.json: field 'grid.plant.mass': unknown parameter"},
      {"bad variable name", campaign(R"("runs": 2, "fixed": {"plant/L": 1})"),
       "camp.json: field 'fixed.\"plant/L\"': a variable name must match"},
      {"negative std", campaign(R"("runs": 2, "vary": {"plant.L": {"dist": "normal", "mean": 0, "std": -1}})"),
       "camp.json: field 'vary.plant.L.std': must be >= 0, got -1"},
      {"truncated std 0", campaign(R"("runs": 2, "vary": {"x0.0": {"dist": "truncated_normal", "mean": 0, "std": 0, "min": -1, "max": 1}})"),
       "camp.json: field 'vary.x0.0.std': must be > 0, got 0"},
      {"empty grid list", campaign(R"("grid": {"control.rate": []})"), "camp.json: field 'grid.control.rate': empty list of values"},
      {"empty grid object", campaign(R"("grid": {})"), "camp.json: field 'grid': empty"},
      {"grid not a list", campaign(R"("grid": {"control.rate": 5})"), "camp.json: field 'grid.control.rate': expected an array of numbers, got 5"},
      {"grid value not a number", campaign(R"("grid": {"control.rate": [50, "x"]})"),
       "camp.json: field 'grid.control.rate[1]': expected a number, got \"x\""},
      {"runs 0", campaign(R"("runs": 0)"), "camp.json: field 'runs': must be an integer in [1, 100000], got 0"},
      {"runs above the cap", campaign(R"("runs": 100001)"), "camp.json: field 'runs': must be an integer in [1, 100000], got 100001"},
      {"runs negative", campaign(R"("runs": -3)"), "camp.json: field 'runs': must be an integer in [1, 100000], got -3"},
      {"runs fractional", campaign(R"("runs": 2.5)"), "camp.json: field 'runs': must be an integer in [1, 100000], got 2.5"},
      {"runs huge", campaign(R"("runs": 1e30)"), "camp.json: field 'runs': must be an integer in [1, 100000], got 1e+30"},
      {"runs a string", campaign(R"("runs": "10")"), "camp.json: field 'runs': must be an integer in [1, 100000], got \"10\""},
      {"runs missing", campaign(R"("seed": 2)"), "camp.json: field 'runs': missing (required unless a grid is given)"},
      {"unknown distribution", campaign(R"("runs": 2, "vary": {"plant.L": {"dist": "gamma", "mean": 0, "std": 1}})"),
       "camp.json: field 'vary.plant.L.dist': unknown distribution \"gamma\" (known: uniform, normal, truncated_normal)"},
      {"dist missing", campaign(R"("runs": 2, "vary": {"plant.L": {"mean": 0, "std": 1}})"), "camp.json: field 'vary.plant.L.dist': missing"},
      {"unknown key (typo stdd)", campaign(R"("runs": 2, "vary": {"plant.L": {"dist": "normal", "mean": 0, "stdd": 1}})"),
       "camp.json: field 'vary.plant.L.stdd': unknown field for a normal distribution (known: dist, mean, std, relative)"},
      {"key of another distribution", campaign(R"("runs": 2, "vary": {"plant.L": {"dist": "uniform", "min": 0, "max": 1, "std": 1}})"),
       "camp.json: field 'vary.plant.L.std': unknown field for a uniform distribution"},
      {"unknown top-level key", campaign(R"("runs": 2, "sede": 3)"), "camp.json: field 'sede': unknown field (known: format, name,"},
      {"missing format", R"({"name": "c", "model": "sls", "scenario": "figure8", "runs": 2})", "camp.json: field 'format': missing"},
      {"wrong format",
       R"({"format": "qsfv-campaign-spec/2", "name": "c", "model": "sls", "scenario": "figure8", "runs": 2})",
       "camp.json: field 'format': expected \"qsfv-campaign-spec/1\", got \"qsfv-campaign-spec/2\""},
      {"name with /", R"({"format": "qsfv-campaign-spec/1", "name": "a/b", "model": "sls", "scenario": "s", "runs": 2})",
       "camp.json: field 'name': must match [A-Za-z0-9_.-]{1,64}, not start with '.' or '-' and not contain \"..\", got \"a/b\""},
      {"name with ..", R"({"format": "qsfv-campaign-spec/1", "name": "a..b", "model": "sls", "scenario": "s", "runs": 2})",
       "camp.json: field 'name': must match [A-Za-z0-9_.-]{1,64}, not start with '.' or '-' and not contain \"..\", got \"a..b\""},
      {"name hidden", R"({"format": "qsfv-campaign-spec/1", "name": ".c", "model": "sls", "scenario": "s", "runs": 2})",
       "camp.json: field 'name': must match"},
      {"name too long", R"({"format": "qsfv-campaign-spec/1", "name": ")" + name65 + R"(", "model": "sls", "scenario": "s", "runs": 2})",
       "camp.json: field 'name': must match"},
      {"name missing", R"({"format": "qsfv-campaign-spec/1", "model": "sls", "scenario": "s", "runs": 2})", "camp.json: field 'name': missing"},
      {"model empty", R"({"format": "qsfv-campaign-spec/1", "name": "c", "model": "", "scenario": "s", "runs": 2})",
       "camp.json: field 'model': must not be empty"},
      {"scenario missing", R"({"format": "qsfv-campaign-spec/1", "name": "c", "model": "sls", "runs": 2})",
       "camp.json: field 'scenario': missing"},
      {"min >= max", campaign(R"("runs": 2, "vary": {"wind.speed": {"dist": "uniform", "min": 1, "max": 1}})"),
       "camp.json: field 'vary.wind.speed.min': must be < max, got min 1, max 1"},
      {"max missing", campaign(R"("runs": 2, "vary": {"wind.speed": {"dist": "uniform", "min": 1}})"),
       "camp.json: field 'vary.wind.speed.max': missing"},
      {"truncated normal without mass",
       campaign(R"("runs": 2, "vary": {"x0.0": {"dist": "truncated_normal", "mean": 0, "std": 1, "min": 50, "max": 60}})"),
       "camp.json: field 'vary.x0.0': [min, max] holds probability 0 of N(mean, std), less than 1e-6"},
      {"truncated normal just below 1e-6 (Q(5) = 2.87e-7)",
       campaign(R"("runs": 2, "vary": {"x0.0": {"dist": "truncated_normal", "mean": 0, "std": 1, "min": 5, "max": 10}})"),
       "camp.json: field 'vary.x0.0': [min, max] holds probability 2.87e-07"},
      {"fixed and vary", campaign(R"("runs": 2, "fixed": {"plant.L": 1}, "vary": {"plant.L": {"dist": "normal", "mean": 0, "std": 1}})"),
       "camp.json: field 'vary.plant.L': also given in fixed"},
      {"vary and grid", campaign(R"("vary": {"plant.L": {"dist": "normal", "mean": 0, "std": 1}}, "grid": {"plant.L": [1, 2]})"),
       "camp.json: field 'grid.plant.L': also given in vary"},
      {"relative not a boolean", campaign(R"("runs": 2, "vary": {"plant.L": {"dist": "normal", "mean": 0, "std": 1, "relative": "yes"}})"),
       "camp.json: field 'vary.plant.L.relative': expected true or false, got \"yes\""},
      {"fixed not a number", campaign(R"("runs": 2, "fixed": {"control.rate": "fast"})"),
       "camp.json: field 'fixed.control.rate': expected a number, got \"fast\""},
      {"vary not an object", campaign(R"("runs": 2, "vary": [1])"), "camp.json: field 'vary': expected an object, got an array"},
      {"seed negative", campaign(R"("runs": 2, "seed": -1)"), "camp.json: field 'seed': expected an unsigned integer, got -1"},
      {"seed fractional", campaign(R"("runs": 2, "seed": 1.5)"), "camp.json: field 'seed': expected an unsigned integer, got 1.5"},
      {"seed above 2^63 - 1", campaign(R"("runs": 2, "seed": 9223372036854775808)"),
       "camp.json: field 'seed': 9223372036854775808 is above the largest seed 9223372036854775807 (2^63 - 1)"},
      {"limit not a number", campaign(R"("runs": 2, "limits": {"tracking_rms": null})"),
       "camp.json: field 'limits.tracking_rms': expected a number, got null"},
      {"duplicate key", campaign(R"("runs": 2, "runs": 3)"), "camp.json: top level: duplicate key \"runs\""},
      {"duplicate nested key", campaign(R"("runs": 2, "vary": {"plant.L": {"dist": "normal", "mean": 0, "std": 1, "std": 2}})"),
       "camp.json: field 'vary.plant.L': duplicate key \"std\""},
      {"top level not an object", "[1, 2]", "camp.json: top level: expected an object, got an array"},
      {"number overflow", campaign(R"("runs": 2, "fixed": {"plant.L": 1e999})"), "camp.json: unusable JSON: "},
      {"malformed JSON", "{\n  \"format\": \"qsfv-campaign-spec/1\",\n  \"name\": }\n",
       "camp.json: malformed JSON: [json.exception.parse_error.101] parse error at line 3, column 11"},
      {"empty text", "", "camp.json: malformed JSON: "},
  };
  for (const BadCase& c : cases) {
    SCOPED_TRACE(c.what);
    const std::string message = input_error([&] { parse(c.text); });
    EXPECT_CONTAINS(message, c.message);
  }
}

TEST(CampaignBadInput, OverridesNameTheOption) {
  CampaignSpec grid = parse(campaign(R"("grid": {"a.x": [1, 2, 3], "b.y": [10, 20]})"));
  EXPECT_EQ(input_error([&] { verify::apply_overrides(grid, 6, std::nullopt); }),
            "--runs: a grid fixes the run count to 6");
  EXPECT_EQ(grid.runs, 6);
  verify::apply_overrides(grid, std::nullopt, 77);  // --seed is fine with a grid
  EXPECT_EQ(grid.seed, 77u);

  CampaignSpec random = parse(campaign(kRandomBody));
  EXPECT_EQ(input_error([&] { verify::apply_overrides(random, 0, std::nullopt); }), "--runs: must be in [1, 100000], got 0");
  EXPECT_EQ(input_error([&] { verify::apply_overrides(random, 100001, std::nullopt); }),
            "--runs: must be in [1, 100000], got 100001");
  EXPECT_EQ(random.runs, 100);  // unchanged by the failed overrides
  verify::apply_overrides(random, 100000, std::nullopt);
  EXPECT_EQ(random.runs, 100000);
  verify::apply_overrides(random, std::nullopt, std::nullopt);
  EXPECT_EQ(random.runs, 100000);
  EXPECT_EQ(random.seed, 5u);
}

// ---------------------------------------------------------------------------------------------
// Hostile input: bounded messages, time and memory

TEST(CampaignBadInput, HostileInputIsBounded) {
  const auto start = std::chrono::steady_clock::now();
  // A 10000-character name is echoed cut to 40 characters.
  const std::string long_name(10000, 'x');
  const std::string m1 = input_error([&] {
    parse(R"({"format": "qsfv-campaign-spec/1", "name": "a/)" + long_name + R"(", "model": "sls", "scenario": "s", "runs": 2})");
  });
  EXPECT_CONTAINS(m1, "got \"a/xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx\"...");
  EXPECT_LT(m1.size(), 250u);
  // An unknown 5000-character key, likewise.
  const std::string m2 = input_error([&] { parse(campaign(std::string("\"runs\": 2, \"").append(5000, 'k').append("\": 1"))); });
  EXPECT_CONTAINS(m2, "unknown field");
  EXPECT_LT(m2.size(), 350u);
  // A malformed 500000-character string token: nlohmann echoes the token; cut to 40.
  const std::string m3 = input_error([&] { parse(std::string("{\"format\": \"").append(500000, 'y').append("\x01\"}")); });
  EXPECT_CONTAINS(m3, "camp.json: malformed JSON: ");
  EXPECT_CONTAINS(m3, "line 1, column 500013");
  EXPECT_LT(m3.size(), 500u);
  // Deep nesting (1e5 levels) stops at 16.
  const std::string deep = campaign(std::string("\"runs\": 2, \"description\": ").append(100000, '[').append(100000, ']'));
  EXPECT_CONTAINS(input_error([&] { parse(deep); }), "camp.json: nesting deeper than 16 levels");
  // 60000 keys in one object stop at 1000 (ordered_json inserts by linear search).
  std::string many = "\"runs\": 2, \"fixed\": {";
  for (int k = 0; k < 60000; ++k) many += (k ? ",\"k" : "\"k") + std::to_string(k) + "\":1";
  many += "}";
  EXPECT_CONTAINS(input_error([&] { parse(campaign(many)); }), "camp.json: field 'fixed': more than 1000 keys");
  // More than 1 MiB of text.
  EXPECT_CONTAINS(input_error([&] { parse(campaign(std::string("\"description\": \"").append(1 << 20, 'd').append("\", \"runs\": 2"))); }),
                  "camp.json: larger than 1 MiB");
  // Invalid UTF-8 in a string is a parse error, not a crash.
  EXPECT_CONTAINS(input_error([&] { parse(campaign("\"runs\": 2, \"description\": \"\xff\xfe\"")); }),
                  "camp.json: malformed JSON: ");
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(seconds, 2.0);
}

// ---------------------------------------------------------------------------------------------
// Files

class CampaignFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("campaign_spec_test_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& content) {
    const fs::path p = dir_ / name;
    std::ofstream(p, std::ios::binary) << content;
    return p.string();
  }
  fs::path dir_;
};

TEST_F(CampaignFile, LoadsTheTextExactlyAndNamesThePathInErrors) {
  const std::string path = write("camp.json", kValid);
  const CampaignSpec s = verify::load_campaign_file(path, known);
  EXPECT_EQ(s.source, path);
  EXPECT_EQ(s.text, kValid);
  EXPECT_EQ(s.runs, 6);

  const std::string missing = (dir_ / "nope" / "camp.json").string();
  EXPECT_EQ(input_error([&] { verify::load_campaign_file(missing, known); }).rfind(missing + ": cannot open file", 0), 0u);
  EXPECT_EQ(input_error([&] { verify::load_campaign_file(dir_.string(), known); }),
            dir_.string() + ": is a directory, not a file");
  const std::string big = write("big.json", std::string((1 << 20) + 1, ' '));
  EXPECT_EQ(input_error([&] { verify::load_campaign_file(big, known); }), big + ": file is larger than 1 MiB");
  const std::string bad = write("bad.json", "{\"format\": 1,");
  EXPECT_CONTAINS(input_error([&] { verify::load_campaign_file(bad, known); }), bad + ": malformed JSON: ");
  const std::string typo = write("typo.json", campaign(R"("runs": 2, "vary": {"plant.L": {"dist": "normal", "mean": 0, "stdd": 1}})"));
  EXPECT_CONTAINS(input_error([&] { verify::load_campaign_file(typo, known); }), typo + ": field 'vary.plant.L.stdd': unknown field");
}

}  // namespace
