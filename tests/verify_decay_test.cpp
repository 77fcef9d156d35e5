// tests/verify_decay_test.cpp — the `decay` check (issue 11, items 1 and 2).
//
// decay identifies each error chain's dynamics from the logged z̃ (least-squares one-step map,
// verify/decay.hpp) and compares them with the chain's reported poles; the worst chain decides.
//   (a) Synthetic z̃(t_k) = e^{A t_k} z̃(0) (A the chain's companion matrix from the poles) for
//       repeated, distinct real, complex-pair and mixed-multiplicity designs: the identified
//       poles match, the deviation δ is at round-off level and the check passes. With
//       integrator-level noise (1e−9) on a 6-fold pole the individual identified poles scatter
//       by ≈ 7 % (a Jordan block: ε^{1/6}) while δ stays ≈ 7e−4 — why δ, not max |Δp|, decides.
//   (b) Planted defect: data with every pole 10 % slower than the reported design gives
//       δ = 0.1000 and FAILS (limit 0.05); a fast chain alone 10 % slow fails too, naming that
//       chain (the old check compared only the slowest rates and passed it).
//   (c) End to end (verify::run_scenario on sls/stabilize, 15 s, ≈ 0.3 s wall each, poles
//       overridden as by --gains): repeated (δ 6.0e−5), spread (x, y at −1 … −3.5; 3.8e−8) and
//       complex-pair (1.4e−9) poles pass decay, repeated poles also at rtol 1e−8 (7.6e−4); a run
//       whose gains are 10 % slower than the design it reports fails with δ = 0.1001, and so
//       does one misreporting only the fastest chain (yaw), named as the worst.
#include "test_util.hpp"
#include "qsf/gains.hpp"
#include "verify/checks.hpp"
#include "verify/decay.hpp"
#include "verify/run.hpp"
#include "verify/scenario.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <complex>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace {

using qsfv_test::check;

using cplx = std::complex<double>;
using Poles = std::vector<cplx>;
using verify::ChainDecay;
using verify::CheckResult;
using verify::RunData;

const Poles kRepeated6(6, cplx(-1.5));
const Poles kSpread6{-1, -1.5, -2, -2.5, -3, -3.5};
const Poles kComplex6{{-1.3, 0.8}, {-1.3, -0.8}, {-1.5, 1.5}, {-1.5, -1.5}, {-2.0, 0.5}, {-2.0, -0.5}};
const Poles kMixed6{-1, -1, {-2, 1}, {-2, -1}, -3, -3};  // a double real pole, a complex pair, another double

Poles scaled(const Poles& p, double s) {
  Poles q;
  for (const auto& x : p) q.push_back(s * x);
  return q;
}

std::vector<double> grid(double duration, double rate) {
  std::vector<double> t;
  const long n = std::lround(duration * rate);
  for (long k = 0; k <= n; ++k) t.push_back(static_cast<double>(k) / rate);
  return t;
}

/// z̃(t_k) = e^{A t_k} z̃(0) for the chain with these poles, z̃(0) = [0.5, 0, …] (a set-point
/// offset from rest), plus N(0, noise²) per entry (deterministic seed).
Eigen::MatrixXd chain_data(const Poles& poles, const std::vector<double>& t, double noise = 0) {
  const Eigen::MatrixXd A = qsf::closed_loop_matrix({qsf::chain_gains(poles)});
  Eigen::VectorXd z0 = Eigen::VectorXd::Zero(A.rows());
  z0(0) = 0.5;
  Eigen::MatrixXd z = verify::linear_prediction(A, z0, t);
  std::mt19937 gen(11);
  std::normal_distribution<double> d(0.0, 1.0);
  if (noise > 0)
    for (Eigen::Index k = 0; k < z.rows(); ++k)
      for (Eigen::Index j = 0; j < z.cols(); ++j) z(k, j) += noise * d(gen);
  return z;
}

std::string describe(const ChainDecay& c) {
  std::ostringstream os;
  os.precision(10);
  os << "output " << c.output << " measured " << c.measured << " " << c.note << " deviation " << c.deviation
     << " pole_deviation " << c.pole_deviation << " rate " << c.identified_rate << " / " << c.designed_rate << " window ["
     << c.t_start << ", " << c.t_end << "] " << c.samples << " samples, lag " << c.lag << "\n";
  for (std::size_t j = 0; j < c.identified.size(); ++j) os << "  " << c.designed[j] << " -> " << c.identified[j] << "\n";
  return os.str();
}

std::string describe(const RunData& r) {
  std::ostringstream os;
  os << r.model << "/" << r.scenario << (r.completed ? "" : " (stopped: " + r.stop_reason + ")") << "\n";
  for (const auto& c : r.checks)
    os << "  " << c.name << " " << c.value << " " << c.relation << " " << c.limit << (c.pass ? " ok " : " FAIL ") << c.detail
       << "\n";
  os << check(r, "decay").extra.dump(1) << "\n";
  return os.str();
}

/// A RunData holding only chains (for compute_checks on synthetic data): no model-specific checks.
RunData synthetic_run(const std::vector<Poles>& actual, const std::vector<Poles>& reported, const std::vector<double>& t) {
  RunData r;
  r.model = "synthetic";
  r.t = t;
  r.t_end = t.back();
  r.completed = true;
  r.poles = reported;
  int nz = 0;
  for (const auto& p : actual) r.orders.push_back(static_cast<int>(p.size())), nz += static_cast<int>(p.size());
  const auto N = static_cast<Eigen::Index>(t.size());
  r.z = verify::RowMatrix::Zero(N, nz);
  for (std::size_t i = 0, off = 0; i < actual.size(); off += actual[i].size(), ++i)
    r.z.middleCols(static_cast<Eigen::Index>(off), static_cast<Eigen::Index>(actual[i].size())) = chain_data(actual[i], t);
  r.z_lin = r.z;
  r.y = r.yd = verify::RowMatrix::Zero(N, static_cast<Eigen::Index>(actual.size()));
  return r;
}

verify::Scenario no_limits() {
  verify::Scenario sc;
  sc.duration = 0;  // compute_checks reads the scenario only for limits and the nominal final time
  return sc;
}

// ---------------------------------------------------------------------------------------------
// (a) synthetic chains

struct SynthCase {
  const char* name;
  Poles poles;
  double max_deviation;       // δ on exact data (round-off level; measured values in comments)
  double max_pole_deviation;  // max |Δp|/|p| (ε^{1/k} for a k-fold pole)
};

class DecaySynthetic : public ::testing::TestWithParam<SynthCase> {};

TEST_P(DecaySynthetic, IdentifiesThePolesAndPasses) {
  const auto& p = GetParam();
  const auto t = grid(15.0, 100.0);
  const ChainDecay c = verify::identify_chain_decay(t, chain_data(p.poles, t), p.poles);
  SCOPED_TRACE(describe(c));
  ASSERT_TRUE(c.measured);
  EXPECT_EQ(c.order, 6);
  EXPECT_LE(c.deviation, p.max_deviation);
  EXPECT_LE(c.pole_deviation, p.max_pole_deviation);
  EXPECT_LT(c.residual, 1e-12);  // the one-step map explains the data to round-off
  EXPECT_LE(c.deviation, verify::default_limit("sls", "decay") * 1e-4);
  EXPECT_NEAR(c.identified_rate, c.designed_rate, 2e-2 * c.designed_rate);
  // Conjugate-closed and Hurwitz.
  for (const auto& q : c.identified) EXPECT_LT(q.real(), 0.0);
  EXPECT_DOUBLE_EQ(c.t_start, 0.0);
  EXPECT_GT(c.samples, 600);
}

INSTANTIATE_TEST_SUITE_P(
    Designs, DecaySynthetic,
    ::testing::Values(SynthCase{"repeated", kRepeated6, 3e-6, 2e-2},   // δ 6.8e-7; |Δp| 7.9e-3 (ε^{1/6})
                      SynthCase{"spread", kSpread6, 1e-9, 1e-9},       // 8.2e-11
                      SynthCase{"complex", kComplex6, 1e-11, 1e-11},   // 5.1e-13
                      SynthCase{"mixed", kMixed6, 3e-6, 3e-6}),        // 8.3e-7 (double poles: √ε)
    [](const auto& info) { return std::string(info.param.name); });

TEST(DecaySynthetic, DistinctPolesAreRecoveredIndividually) {
  const auto t = grid(15.0, 100.0);
  for (const Poles& p : {kSpread6, kComplex6}) {
    const ChainDecay c = verify::identify_chain_decay(t, chain_data(p, t), p);
    SCOPED_TRACE(describe(c));
    for (std::size_t j = 0; j < p.size(); ++j) EXPECT_LT(std::abs(c.identified[j] - p[j]), 1e-9 * std::abs(p[j]));
  }
  // The spread chain's slowest rate is 1 (the old fit read 0.72 on such a chain).
  const ChainDecay s = verify::identify_chain_decay(t, chain_data(kSpread6, t), kSpread6);
  EXPECT_NEAR(s.identified_rate, 1.0, 1e-10);
  EXPECT_DOUBLE_EQ(s.designed_rate, 1.0);
  const ChainDecay c = verify::identify_chain_decay(t, chain_data(kComplex6, t), kComplex6);
  EXPECT_NEAR(c.identified_rate, 1.3, 1e-10);
}

TEST(DecaySynthetic, RepeatedPolesAreWellConditionedUnderIntegratorNoise) {
  // Noise 1e-9 on every coordinate (z̃(0) = 0.5): the level of CVODE's global error at rtol 1e−10.
  const auto t = grid(15.0, 100.0);
  const ChainDecay c = verify::identify_chain_decay(t, chain_data(kRepeated6, t, 1e-9), kRepeated6);
  SCOPED_TRACE(describe(c));
  ASSERT_TRUE(c.measured);
  // Individual poles of the 6-fold cluster scatter by ε^{1/6}: a check on them would fail a
  // correct controller (measured 6.6e−2 > 0.05) …
  EXPECT_GT(c.pole_deviation, 0.03);
  // … while the cluster's mean and second power sum are O(ε), O(√ε): δ measured 6.7e−4.
  EXPECT_LT(c.deviation, 2e-3);
  const ChainDecay m = verify::identify_chain_decay(t, chain_data(kMixed6, t, 1e-9), kMixed6);
  EXPECT_LT(m.deviation, 5e-3);  // measured 1.6e−3
}

TEST(DecaySynthetic, ClusterDeviation) {
  // Simple poles: the relative distance.
  EXPECT_NEAR(verify::cluster_deviation({-2.0}, {-1.8}), 0.1, 1e-15);
  EXPECT_NEAR(verify::cluster_deviation({{-1, 1}, {-1, -1}}, {{-1, 1.1}, {-1, -1.1}}), 0.1 / std::sqrt(2.0), 1e-15);
  // A uniformly scaled cluster: exactly the scale error.
  EXPECT_NEAR(verify::cluster_deviation(kRepeated6, scaled(kRepeated6, 0.9)), 0.1, 1e-14);
  // One pole of a 6-fold cluster moved by x: bounded below by its own deviation x/|c|.
  Poles moved = kRepeated6;
  moved[0] = -1.2;  // 20 % slower
  const double d = verify::cluster_deviation(kRepeated6, moved);
  EXPECT_GE(d, 0.2);
  EXPECT_NEAR(d, (0.3 / 6 + 0.3 * std::sqrt(5.0 / 6.0)) / 1.5, 1e-14);  // 0.216
  // A real split ±r of a double pole: √2 r/|c|.
  EXPECT_NEAR(verify::cluster_deviation({-1.5, -1.5}, {-1.35, -1.65}), std::sqrt(2.0) * 0.1, 1e-14);
}

TEST(DecaySynthetic, NoInitialErrorAndShortWindows) {
  const auto t = grid(5.0, 100.0);
  const Eigen::MatrixXd zero = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(t.size()), 2);
  const ChainDecay c = verify::identify_chain_decay(t, zero, {-1.5, -1.5});
  EXPECT_FALSE(c.measured);
  EXPECT_EQ(c.note, "no initial error");
  // Too few samples for an order-6 chain.
  const auto t5 = grid(0.1, 100.0);  // 11 samples
  const ChainDecay s = verify::identify_chain_decay(t5, chain_data(kSpread6, t5), kSpread6);
  EXPECT_FALSE(s.measured);
  EXPECT_NE(s.note.find("too few samples"), std::string::npos);
  // A last sample at a shorter step (a duration off the sample grid) is dropped, not misread.
  auto tl = grid(3.0, 100.0);
  tl.push_back(tl.back() + 0.004);
  const ChainDecay l = verify::identify_chain_decay(tl, chain_data(kComplex6, tl), kComplex6);
  ASSERT_TRUE(l.measured);
  EXPECT_EQ(l.samples, 301);
  EXPECT_LT(l.deviation, 1e-9);
}

// ---------------------------------------------------------------------------------------------
// (b) planted defects on synthetic data, through compute_checks

TEST(DecayPlanted, GainsTenPercentSlowerThanReportedFail) {
  const auto t = grid(15.0, 100.0);
  for (const Poles& p : {kRepeated6, kSpread6, kComplex6, kMixed6}) {
    const ChainDecay c = verify::identify_chain_decay(t, chain_data(scaled(p, 0.9), t), p);
    SCOPED_TRACE(describe(c));
    EXPECT_NEAR(c.deviation, 0.1, 1e-5);
  }
  RunData r = synthetic_run({scaled(kSpread6, 0.9), scaled(kRepeated6, 0.9), {-1.35, -1.35}, {-1.8, -1.8}},
                            {kSpread6, kRepeated6, {-1.5, -1.5}, {-2, -2}}, t);
  verify::compute_checks(r, no_limits(), nullptr);
  const auto& d = check(r, "decay");
  SCOPED_TRACE(d.detail);
  EXPECT_FALSE(d.pass);
  EXPECT_FALSE(r.pass);
  EXPECT_NEAR(d.value, 0.1, 1e-5);
  EXPECT_EQ(d.limit, 0.05);
  ASSERT_EQ(d.extra.at("chains").size(), 4u);
  for (const auto& ch : d.extra.at("chains")) EXPECT_NEAR(ch.at("deviation").get<double>(), 0.1, 1e-5);
}

TEST(DecayPlanted, AFastChainThatIsTooSlowIsNotMasked) {
  // Only the yaw chain (designed −2, −2; the fastest) runs 10 % slow. The slowest rate of the
  // run (1.5, the x chain) is right, so comparing slowest rates — the old check — passed this.
  const auto t = grid(15.0, 100.0);
  RunData r = synthetic_run({kRepeated6, kRepeated6, {-1.5, -1.5}, {-1.8, -1.8}},
                            {kRepeated6, kRepeated6, {-1.5, -1.5}, {-2, -2}}, t);
  verify::compute_checks(r, no_limits(), nullptr);
  const auto& d = check(r, "decay");
  SCOPED_TRACE(d.extra.dump(1));
  EXPECT_FALSE(d.pass);
  EXPECT_NEAR(d.value, 0.1, 1e-6);
  EXPECT_EQ(d.extra.at("worst_output").get<int>(), 3);
  EXPECT_NEAR(d.extra.at("measured_rate").get<double>(), 1.8, 1e-6);
  EXPECT_EQ(d.extra.at("designed_rate").get<double>(), 2.0);
  EXPECT_NE(d.detail.find("output 3"), std::string::npos);
  for (int i = 0; i < 3; ++i) EXPECT_LT(d.extra.at("chains")[static_cast<std::size_t>(i)].at("deviation").get<double>(), 1e-5);
}

TEST(DecayPlanted, NoMeasurableChainFails) {
  const auto t = grid(5.0, 100.0);
  RunData r = synthetic_run({{-1.5, -1.5}}, {{-1.5, -1.5}}, t);
  r.z.setZero();
  r.z_lin.setZero();
  verify::compute_checks(r, no_limits(), nullptr);
  const auto& d = check(r, "decay");
  EXPECT_FALSE(d.pass);
  EXPECT_EQ(d.value, 1.0);
  EXPECT_NE(d.detail.find("no decay could be measured"), std::string::npos);
  EXPECT_EQ(d.extra.at("chains")[0].at("note").get<std::string>(), "no initial error");
  EXPECT_TRUE(d.extra.at("measured_rate").is_null());
}

// ---------------------------------------------------------------------------------------------
// (c) end to end: sls/stabilize (15 s, orders [6, 6, 2, 2]; ≈ 0.3 s each) with the poles overridden

verify::Scenario stabilize() { return verify::builtin_scenario("sls", "stabilize"); }

RunData run_with(const std::vector<Poles>& poles) {
  verify::RunOptions o;
  o.poles = poles;
  return verify::run_scenario(stabilize(), o);
}

const std::vector<Poles> kSlsRepeated{kRepeated6, kRepeated6, {-1.5, -1.5}, {-2, -2}};
const std::vector<Poles> kSlsSpread{kSpread6, kSpread6, {-1.5, -2}, {-2, -2.5}};
const std::vector<Poles> kSlsComplex{kComplex6, kComplex6, {{-1.5, 0.5}, {-1.5, -0.5}}, {{-2, 1}, {-2, -1}}};

void expect_decay_passes(const RunData& r, double max_value) {
  SCOPED_TRACE(describe(r));
  EXPECT_TRUE(r.completed);
  EXPECT_LE(check(r, "linearity").value, 1e-7);
  const auto& d = check(r, "decay");
  EXPECT_TRUE(d.pass);
  EXPECT_LE(d.value, max_value);
  ASSERT_EQ(d.extra.at("chains").size(), 4u);
  for (const auto& ch : d.extra.at("chains")) {
    EXPECT_TRUE(ch.at("measured").is_number());
    EXPECT_EQ(ch.at("identified_poles").size(), ch.at("designed_poles").size());
    EXPECT_GT(ch.at("window").at("samples").get<int>(), 100);
  }
  EXPECT_TRUE(d.extra.at("t_2pct").is_number());
}

TEST(DecayEndToEnd, RepeatedPolesPass) {
  const RunData r = run_with(kSlsRepeated);
  expect_decay_passes(r, 1e-3);  // measured 6.0e−5 (x, y: 6-fold −1.5; the cluster's mean and spread)
  const auto& d = check(r, "decay");
  EXPECT_NEAR(d.extra.at("measured_rate").get<double>(), 1.5, 1e-6);
  EXPECT_EQ(d.extra.at("designed_rate").get<double>(), 1.5);
  EXPECT_NEAR(d.extra.at("t_2pct").get<double>(), 8.64, 0.011);
  // The individual identified poles of the 6-fold cluster scatter by ε^{1/6} (measured 2.2 %);
  // the slowest of them alone would read ≈ 1.47.
  const auto& x = d.extra.at("chains")[0];
  EXPECT_GT(x.at("pole_deviation").get<double>(), 1e-3);
  EXPECT_LT(x.at("pole_deviation").get<double>(), 0.05);
}

TEST(DecayEndToEnd, SpreadPolesPass) {
  const RunData r = run_with(kSlsSpread);
  expect_decay_passes(r, 1e-6);  // measured 3.8e−8 (the old fit: "0.72 vs 1.0", FAIL)
  const auto& d = check(r, "decay");
  EXPECT_NEAR(d.extra.at("measured_rate").get<double>(), 1.0, 1e-6);
  EXPECT_EQ(d.extra.at("designed_rate").get<double>(), 1.0);
  // Every identified pole of the x chain within 1e−6 of its design.
  const auto& x = d.extra.at("chains")[0];
  for (std::size_t j = 0; j < 6; ++j)
    EXPECT_NEAR(x.at("identified_poles")[j].get<double>(), kSpread6[j].real(), 1e-6 * std::abs(kSpread6[j]));
}

TEST(DecayEndToEnd, ComplexPolesPass) {
  const RunData r = run_with(kSlsComplex);
  expect_decay_passes(r, 1e-7);  // measured 1.4e−9 (the old fit: "0.58 vs 1.3", FAIL)
  const auto& d = check(r, "decay");
  EXPECT_NEAR(d.extra.at("measured_rate").get<double>(), 1.3, 1e-6);
  const auto& x = d.extra.at("chains")[0].at("identified_poles");
  EXPECT_NEAR(x[0][0].get<double>(), -1.3, 1e-6);
  EXPECT_NEAR(std::abs(x[0][1].get<double>()), 0.8, 1e-6);
}

TEST(DecayEndToEnd, RepeatedPolesPassAtLooseTolerance) {
  // rtol 1e−8: 100 × the integrator error. δ grows like √ε (measured 7.6e−4), far inside the
  // limit, while the individual identified poles of the 6-fold clusters are off by 5.6 % — a
  // check on those (or on the slowest single pole) would fail this correct controller.
  verify::RunOptions o;
  o.rtol = 1e-8;
  o.atol = 1e-10;
  const RunData r = verify::run_scenario(stabilize(), o);
  SCOPED_TRACE(describe(r));
  const auto& d = check(r, "decay");
  EXPECT_TRUE(d.pass);
  EXPECT_LT(d.value, 5e-3);
  double worst_pole = 0;
  for (const auto& ch : d.extra.at("chains")) worst_pole = std::max(worst_pole, ch.at("pole_deviation").get<double>());
  EXPECT_GT(worst_pole, 0.02);
}

TEST(DecayEndToEnd, GainsTenPercentSlowerThanReportedFail) {
  // The controller runs every pole × 0.9 but reports the built-in design.
  std::vector<Poles> slow;
  for (const auto& p : kSlsRepeated) slow.push_back(scaled(p, 0.9));
  RunData r = run_with(slow);
  ASSERT_TRUE(r.completed);
  ASSERT_TRUE(check(r, "decay").pass);  // consistent with what it runs
  r.poles = kSlsRepeated;               // … the design it reports
  verify::compute_checks(r, stabilize(), nullptr);
  SCOPED_TRACE(describe(r));
  const auto& d = check(r, "decay");
  EXPECT_FALSE(d.pass);
  EXPECT_FALSE(r.pass);
  EXPECT_NEAR(d.value, 0.1, 1e-3);  // measured 0.100066
  EXPECT_NEAR(d.extra.at("measured_rate").get<double>(), 1.35, 1e-6);
  EXPECT_EQ(d.extra.at("designed_rate").get<double>(), 1.5);
  for (const auto& ch : d.extra.at("chains")) EXPECT_NEAR(ch.at("deviation").get<double>(), 0.1, 1e-3);
  EXPECT_TRUE(check(r, "linearity").pass);  // linear, just not at the reported rate

  // Only the yaw chain (the fastest, −2) misreported: the run's slowest rate is right, the
  // check still fails, on output 3.
  r.poles = {slow[0], slow[1], slow[2], kSlsRepeated[3]};
  verify::compute_checks(r, stabilize(), nullptr);
  const auto& y = check(r, "decay");
  EXPECT_FALSE(y.pass);
  EXPECT_NEAR(y.value, 0.1, 1e-4);
  EXPECT_EQ(y.extra.at("worst_output").get<int>(), 3);
  EXPECT_NEAR(y.extra.at("measured_rate").get<double>(), 1.8, 1e-6);
}

// Through the executable, as a user does it: `verify --gains FILE` with spread real poles and
// with complex pairs (the shapes gain_opt's `spread` and `complex` modes write) passes decay
// and every other check on sls/stabilize; the summary's decay value is the identified deviation.
TEST(DecayCli, GainsFilesWithSpreadAndComplexPolesPass) {
  const char* b = std::getenv("QSFV_BUILD_DIR");
  ASSERT_NE(b, nullptr) << "run via ctest";
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("qsfv_decay_cli_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const nlohmann::json sp = {-1.0, -1.5, -2.0, -2.5, -3.0, -3.5};
  const nlohmann::json cx = {{-1.3, 0.8}, {-1.3, -0.8}, {-1.5, 1.5}, {-1.5, -1.5}, {-1.8, 0.5}, {-1.8, -0.5}};
  const std::vector<std::pair<std::string, nlohmann::json>> designs = {
      {"spread", {sp, sp, {-1.5, -2.0}, {-2.0, -2.5}}},
      {"complex", {cx, cx, {{-1.5, 0.5}, {-1.5, -0.5}}, {-2.0, -2.0}}}};
  for (const auto& [name, poles] : designs) {
    const fs::path g = dir / (name + ".json");
    std::ofstream(g) << nlohmann::json{{"format", "qsfv-gains/1"}, {"model", "sls"}, {"poles", poles}}.dump();
    const fs::path out = dir / ("out-" + name);
    const std::string cmd = std::string(b) + "/verify --model sls --scenario stabilize --quiet --gains " + g.string() +
                            " --out " + out.string() + " > " + (dir / "s.json").string() + " 2>&1";
    const int rc = std::system(cmd.c_str());
    EXPECT_EQ(WEXITSTATUS(rc), 0) << name;
    std::ifstream in(dir / "s.json");
    const nlohmann::json sum = nlohmann::json::parse(in)[0];
    EXPECT_TRUE(sum["pass"].get<bool>()) << name;
    EXPECT_LT(sum["checks"]["decay"]["value"].get<double>(), 1e-4) << name;  // measured 3.8e-8, 7.3e-6
  }
  fs::remove_all(dir);
}

}  // namespace
