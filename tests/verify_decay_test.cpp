// tests/verify_decay_test.cpp — the `decay` check.
//
// decay asks per chain (verify/checks/decay.hpp): (a) are the poles of A_cl's block the claimed ones
// (algebraic, cluster mean and second power sum), (b) does the logged ‖z̃_i‖ decay at the rate of
// the claimed design's own envelope e^{A_claim t} z̃_i(0) over the same window?
//   Synthetic  exact data of repeated, spread, complex and mixed designs: δ at round-off; the
//              closed-loop poles of a 6-fold cluster scatter by ε^{1/6} while δ stays O(√ε).
//   Planted    (1) gains 5 % slower than claimed (A_cl and the data slow, the claim not):
//              δ_design = 0.05 exactly, FAIL; (2) A_cl right but the logged loop 5 % slower (a
//              controller that is not the QSF it claims): only the rate sees it, a first-order
//              chain reads exactly 0.05; (3) a window too short to measure fails.
//   Sweep      sls/figure8 with both horizontal chains at six-fold −λ, λ = 1.00 … 5.00 in steps
//              of 0.01 (the band λ ≈ 2.15–2.2 failed the old pole identification): every exact
//              loop passes with δ ≤ 1e−4, and the same logs claimed 5 % faster (gains 5 % slower
//              than claimed) fail; distinct and complex designs drawn in gain_opt's box on four
//              models, started on and off the reference.
//   Reference  runs that start on the reference (hover and cruise; quadrotor and SLS) pass decay
//              and energy (nothing to decay; energy judged against |E|).
#include "test_util.hpp"
#include "core/random.hpp"
#include "qsf/gains.hpp"
#include "verify/checks/checks.hpp"
#include "verify/checks/decay.hpp"
#include "verify/run/run.hpp"
#include "verify/config/scenario.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <complex>
#include <mutex>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

using qsfv_test::check;

using cplx = std::complex<double>;
using Poles = std::vector<cplx>;
using verify::ChainDecay;
using verify::RunData;

const Poles kRepeated6(6, cplx(-1.5));
const Poles kSpread6{-1, -1.5, -2, -2.5, -3, -3.5};
const Poles kComplex6{{-1.3, 0.8}, {-1.3, -0.8}, {-1.5, 1.5}, {-1.5, -1.5}, {-2.0, 0.5}, {-2.0, -0.5}};
const Poles kMixed6{-1, -1, {-2, 1}, {-2, -1}, -3, -3};

Poles scaled(const Poles& p, double s) {
  Poles q;
  for (const auto& x : p) q.push_back(s * x);
  return q;
}

std::vector<Poles> scaled(const std::vector<Poles>& p, double s) {
  std::vector<Poles> q;
  for (const auto& c : p) q.push_back(scaled(c, s));
  return q;
}

std::vector<double> grid(double duration, double rate) {
  std::vector<double> t;
  const long n = std::lround(duration * rate);
  for (long k = 0; k <= n; ++k) t.push_back(static_cast<double>(k) / rate);
  return t;
}

Eigen::MatrixXd companion(const Poles& p) { return qsf::closed_loop_matrix({qsf::chain_gains(p)}); }

/// e^{A t_k} z̃(0) of the chain with these poles from z̃(0) = [0.5, 0, …, 0, 0.2].
Eigen::MatrixXd response(const Poles& poles, const std::vector<double>& t) {
  Eigen::VectorXd z0 = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(poles.size()));
  z0(0) = 0.5;
  z0(z0.size() - 1) += 0.2;
  return verify::linear_prediction(companion(poles), z0, t);
}

std::string describe(const ChainDecay& c) {
  std::ostringstream os;
  os.precision(10);
  os << "output " << c.output << " applicable " << c.applicable << " measured " << c.measured << " '" << c.note
     << "' deviation " << c.deviation << " design " << c.design_deviation << " rate " << c.rate_deviation << " ("
     << c.logged_rate << " vs " << c.claimed_rate << ") window [" << c.t_start << ", " << c.t_end << "] " << c.samples
     << " samples, noise " << c.noise << " peak " << c.peak << "\n";
  return os.str();
}

std::string describe(const RunData& r) {
  std::ostringstream os;
  os << r.model << "/" << r.scenario << (r.completed ? "" : " (stopped: " + r.stop_reason + ")") << "\n";
  for (const auto& c : r.checks)
    os << "  " << c.name << " " << c.value << " " << c.relation << " " << c.limit << (c.pass ? " ok " : " FAIL ") << c.detail
       << "\n";
  return os.str();
}

// ---------------------------------------------------------------------------------------------
// synthetic chains

struct SynthCase {
  const char* name;
  Poles poles;
};

class DecaySynthetic : public ::testing::TestWithParam<SynthCase> {};

TEST_P(DecaySynthetic, ExactDataPassesAtRoundOff) {
  const auto& p = GetParam();
  const auto t = grid(20.0, 100.0);
  const Eigen::MatrixXd z = response(p.poles, t);
  const ChainDecay c = verify::chain_decay(t, z, z, companion(p.poles), p.poles, 1.0);
  SCOPED_TRACE(describe(c));
  EXPECT_TRUE(c.applicable);
  ASSERT_TRUE(c.measured);
  EXPECT_LT(c.design_deviation, 1e-6);  // O(√ε) for the 6-fold cluster (measured 2e−8), ε for simple poles
  EXPECT_LT(c.rate_deviation, 1e-12);   // the same curve on both sides
  EXPECT_GT(c.samples, 500);
  EXPECT_NEAR(c.claimed_rate, c.logged_rate, 1e-12 * c.claimed_rate);
  EXPECT_LE(c.deviation, verify::default_limit("sls", "decay") * 1e-4);
}

INSTANTIATE_TEST_SUITE_P(Designs, DecaySynthetic,
                         ::testing::Values(SynthCase{"repeated", kRepeated6}, SynthCase{"spread", kSpread6},
                                           SynthCase{"complex", kComplex6}, SynthCase{"mixed", kMixed6}),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(DecaySynthetic, RepeatedClosedLoopPolesScatterButTheDesignDeviationDoesNot) {
  // eig of the 6-fold companion matrix: single eigenvalues off by ≈ ε^{1/6}, the cluster's mean
  // and second power sum by ε: δ_design ≈ √ε.
  const auto t = grid(20.0, 100.0);
  const Eigen::MatrixXd z = response(kRepeated6, t);
  const ChainDecay c = verify::chain_decay(t, z, z, companion(kRepeated6), kRepeated6, 1.0);
  double worst = 0;
  for (std::size_t j = 0; j < 6; ++j) worst = std::max(worst, std::abs(c.closed_loop[j] - kRepeated6[j]) / 1.5);
  EXPECT_GT(worst, 1e-4);  // what a check on single poles would have read (measured 2.5e−3)
  EXPECT_LT(c.design_deviation, 1e-6);
}

TEST(DecaySynthetic, ClusterDeviation) {
  EXPECT_NEAR(verify::cluster_deviation({-2.0}, {-1.8}), 0.1, 1e-15);
  EXPECT_NEAR(verify::cluster_deviation({{-1, 1}, {-1, -1}}, {{-1, 1.1}, {-1, -1.1}}), 0.1 / std::sqrt(2.0), 1e-15);
  EXPECT_NEAR(verify::cluster_deviation(kRepeated6, scaled(kRepeated6, 0.95)), 0.05, 1e-14);
  Poles moved = kRepeated6;
  moved[0] = -1.2;
  EXPECT_NEAR(verify::cluster_deviation(kRepeated6, moved), (0.3 / 6 + 0.3 * std::sqrt(5.0 / 6.0)) / 1.5, 1e-14);
  EXPECT_NEAR(verify::cluster_deviation({-1.5, -1.5}, {-1.35, -1.65}), std::sqrt(2.0) * 0.1, 1e-14);
}

TEST(DecaySynthetic, NoErrorToDecayIsNotApplicableAndPasses) {
  // A start on the reference: z̃ stays at the integrator's noise (here 1e−13 ± 1e−12).
  const auto t = grid(10.0, 100.0);
  Eigen::MatrixXd z = Eigen::MatrixXd::Constant(static_cast<Eigen::Index>(t.size()), 2, 1e-13);
  std::mt19937 gen(3);
  std::normal_distribution<double> d(0.0, 1e-12);
  Eigen::MatrixXd zl = z;
  for (Eigen::Index k = 0; k < z.rows(); ++k) z(k, 0) += d(gen), z(k, 1) += d(gen);
  const ChainDecay c = verify::chain_decay(t, z, zl, companion({-2, -2}), {-2, -2}, 1.0);
  SCOPED_TRACE(describe(c));
  EXPECT_FALSE(c.applicable);
  EXPECT_FALSE(c.measured);
  EXPECT_NE(c.note.find("no error to decay"), std::string::npos);
  EXPECT_LT(c.deviation, 1e-7);  // the design alone: δ_design
  // An error that is exactly 0 all along (a decoupled chain started on its reference).
  const Eigen::MatrixXd zero = Eigen::MatrixXd::Zero(z.rows(), 2);
  const ChainDecay e = verify::chain_decay(t, zero, zero, companion({-2, -2}), {-2, -2}, 1.0);
  EXPECT_FALSE(e.applicable);
  EXPECT_LT(e.deviation, 1e-7);
}

// ---------------------------------------------------------------------------------------------
// planted defects

TEST(DecayPlanted, GainsFivePercentSlowerThanClaimedFail) {
  // The controller runs every pole × 0.95 (A_cl and the log agree with each other: linearity
  // passes) but claims the design: δ_design is exactly 0.05 for every shape.
  const auto t = grid(20.0, 100.0);
  for (const Poles& p : {kRepeated6, kSpread6, kComplex6, kMixed6}) {
    const Poles slow = scaled(p, 0.95);
    const Eigen::MatrixXd z = response(slow, t);
    const ChainDecay c = verify::chain_decay(t, z, z, companion(slow), p, 1.0);
    SCOPED_TRACE(describe(c));
    EXPECT_NEAR(c.design_deviation, 0.05, 1e-6);
    EXPECT_GT(c.rate_deviation, 0.03);  // the log seen against the claimed envelope, too
    EXPECT_GT(c.deviation, verify::default_limit("sls", "decay"));
  }
}

TEST(DecayPlanted, ALoopSlowerThanItsClosedLoopMatrixFailsOnTheRate) {
  // A_cl is the claimed one, but the logged loop runs 5 % slower (an implementation that is not
  // the QSF it claims to be). A first-order chain: ln‖z‖ is a line, the rate exactly 0.95.
  const auto t = grid(20.0, 100.0);
  const Poles p{-2.0};
  const Eigen::MatrixXd z = response(scaled(p, 0.95), t), zl = response(p, t);
  const ChainDecay c = verify::chain_decay(t, z, zl, companion(p), p, 1.0);
  SCOPED_TRACE(describe(c));
  EXPECT_LT(c.design_deviation, 1e-15);
  ASSERT_TRUE(c.measured);
  EXPECT_NEAR(c.rate_deviation, 0.05, 1e-9);
  EXPECT_NEAR(c.logged_rate, 1.9, 1e-8);
  EXPECT_NEAR(c.claimed_rate, 2.0, 1e-8);
  for (const Poles& q : {kRepeated6, kSpread6, kComplex6, kMixed6}) {
    const ChainDecay d = verify::chain_decay(t, response(scaled(q, 0.95), t), response(q, t), companion(q), q, 1.0);
    SCOPED_TRACE(describe(d));
    EXPECT_LT(d.design_deviation, 1e-6);
    EXPECT_GT(d.rate_deviation, 0.03);  // measured 0.075 … 0.094: the slow log's tail against the claimed one
    EXPECT_LT(d.rate_deviation, 0.15);
  }
}

TEST(DecayPlanted, AWindowTooShortToMeasureFails) {
  const auto t = grid(0.05, 100.0);  // 6 samples
  const Eigen::MatrixXd z = response(kSpread6, t);
  const ChainDecay c = verify::chain_decay(t, z, z, companion(kSpread6), kSpread6, 1.0);
  EXPECT_TRUE(c.applicable);
  EXPECT_FALSE(c.measured);
  EXPECT_EQ(c.rate_deviation, 1.0);
  EXPECT_NE(c.note.find("not measurable"), std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// sweeps over designs, end to end

/// Runs fn(i) for i in [0, n) on two threads (the runs are independent; verify's campaigns do the same).
template <typename F>
void parallel_for(int n, F fn) {
  std::atomic<int> next{0};
  auto worker = [&] {
    for (int i = next++; i < n; i = next++) fn(i);
  };
  std::thread a(worker), b(worker);
  a.join(), b.join();
}

/// The run's checks again with the claimed poles replaced (the log stays): "gains (1 − s) slower
/// than claimed" when the claim is the run's poles / (1 − s).
const verify::CheckResult& reclaimed_decay(RunData& r, const verify::Scenario& sc, const std::vector<Poles>& claim) {
  r.poles = claim;
  verify::compute_checks(r, sc, nullptr);
  return check(r, "decay");
}

TEST(DecaySweep, SixFoldPolesOnFigure8FromOneToFivePassAndFivePercentSlowerFail) {
  const verify::Scenario sc = verify::builtin_scenario("sls", "figure8");
  const int n = 401;
  std::vector<double> value(n), slow_value(n);
  std::vector<int> pass(n), slow_pass(n), linear(n);
  parallel_for(n, [&](int i) {
    const double lam = 1.0 + 0.01 * i;
    const std::vector<Poles> poles{Poles(6, cplx(-lam)), Poles(6, cplx(-lam)), {-1, -1}, {-3, -3}};
    verify::RunOptions o;
    o.poles = poles;
    RunData r = verify::run_scenario(sc, o);
    value[i] = check(r, "decay").value;
    pass[i] = check(r, "decay").pass && r.completed;
    linear[i] = check(r, "linearity").pass;
    const auto& s = reclaimed_decay(r, sc, scaled(poles, 1.0 / 0.95));
    slow_value[i] = s.pass ? 0.0 : 1.0;
    for (const auto& ch : s.extra.at("chains"))  // δ_design of every chain: a uniformly 5 %-slow design
      slow_value[i] = std::max(slow_value[i] == 1.0 ? 0.0 : slow_value[i], ch.at("design_deviation").get<double>());
    slow_pass[i] = s.pass;
  });
  double worst = 0;
  for (int i = 0; i < n; ++i) {
    SCOPED_TRACE("lambda = " + std::to_string(1.0 + 0.01 * i));
    EXPECT_TRUE(linear[i]);
    EXPECT_TRUE(pass[i]) << value[i];
    EXPECT_FALSE(slow_pass[i]) << slow_value[i];
    EXPECT_NEAR(slow_value[i], 0.05, 1e-5);  // the largest δ_design (√ε of a 6-fold pole: ≤ 1.4e−6 off); δ_rate reads 0.08–0.09
    worst = std::max(worst, value[i]);
  }
  EXPECT_LT(worst, 1e-4);  // measured 1.3e−5 (λ = 1 … 5)
  RecordProperty("worst_exact_decay", std::to_string(worst));
}

/// A design drawn in gain_opt's box (|λ| ∈ [0.2, 4] or [0.2, 6] per chain, registry chain_bounds):
/// shape 0 spread real, 1 complex pairs (and a real pole for odd orders), 2 repeated.
Poles drawn_chain(core::RandomStream& rng, int order, double lo, double hi, int shape) {
  Poles p;
  auto draw = [&] { return lo + (hi - lo) * rng.uniform01(); };
  if (shape == 2) return Poles(static_cast<std::size_t>(order), cplx(-draw()));
  while (static_cast<int>(p.size()) < order) {
    if (shape == 1 && order - static_cast<int>(p.size()) >= 2) {
      const double mag = draw(), ang = 0.2 + 0.9 * rng.uniform01();  // damping cos(ang) ≥ 0.45
      p.emplace_back(-mag * std::cos(ang), mag * std::sin(ang));
      p.emplace_back(-mag * std::cos(ang), -mag * std::sin(ang));
    } else {
      p.emplace_back(-draw());
    }
  }
  return p;
}

struct SweepModel {
  const char* model;
  const char* scenario;
  bool on_reference;
};

TEST(DecaySweep, DrawnDesignsOnFourModelsOnAndOffTheReferencePass) {
  const std::vector<SweepModel> cases{{"sls", "stabilize", false}, {"sls", "figure8", true},
                                      {"quadrotor", "figure8", false}, {"quadrotor", "stabilize", true},
                                      {"pvtol", "circle", false},      {"pvtol", "step", true},
                                      {"car", "circle-on-track", false}};
  const int per = 6;
  const int n = static_cast<int>(cases.size()) * per;
  std::vector<std::string> failures(static_cast<std::size_t>(n)), slow_passes(static_cast<std::size_t>(n));
  std::vector<double> value(static_cast<std::size_t>(n));
  parallel_for(n, [&](int i) {
    const SweepModel& m = cases[static_cast<std::size_t>(i / per)];
    verify::Scenario sc = verify::builtin_scenario(m.model, m.scenario);
    if (m.on_reference) {
      nlohmann::json j = nlohmann::json::parse(sc.text);
      j["x0_guess"] = j["x0"];  // Newton from the scenario's own start
      j["x0"] = "on_reference";
      sc = verify::parse_scenario(j.dump(), "on_reference.json");
    }
    core::RandomStream rng(static_cast<std::uint64_t>(1000 + i));
    std::vector<Poles> poles;
    for (const auto& chain : sc.poles) {
      const int order = static_cast<int>(chain.size());
      const double hi = std::string(m.model) == "car" ? 0.05 : (order >= 4 ? 4.0 : 6.0);  // car: slow, see MODEL-NOTES
      poles.push_back(drawn_chain(rng, order, std::string(m.model) == "car" ? 0.005 : 0.4, hi, i % 3));
    }
    verify::RunOptions o;
    o.poles = poles;
    RunData r = verify::run_scenario(sc, o);
    const auto& d = check(r, "decay");
    value[static_cast<std::size_t>(i)] = d.value;
    std::ostringstream why;
    why << m.model << "/" << m.scenario << (m.on_reference ? " on_reference" : "") << " design " << i << ": ";
    if (!r.completed) return;  // a drawn design may leave the domain; decay is judged on what ran
    if (!d.pass) failures[static_cast<std::size_t>(i)] = why.str() + describe(r);
    if (reclaimed_decay(r, sc, scaled(poles, 1.0 / 0.95)).pass) slow_passes[static_cast<std::size_t>(i)] = why.str();
  });
  int completed = 0;
  for (int i = 0; i < n; ++i) {
    EXPECT_TRUE(failures[static_cast<std::size_t>(i)].empty()) << failures[static_cast<std::size_t>(i)];
    EXPECT_TRUE(slow_passes[static_cast<std::size_t>(i)].empty()) << slow_passes[static_cast<std::size_t>(i)] << " passed 5 % slow";
    completed += value[static_cast<std::size_t>(i)] < 1e-3 ? 1 : 0;
  }
  EXPECT_GE(completed, n / 2);
}

// ---------------------------------------------------------------------------------------------
// runs that start on the reference: nothing to decay, energy against |E|

verify::Scenario reference_start(const std::string& model, const std::vector<nlohmann::json>& reference) {
  nlohmann::json j = nlohmann::json::parse(verify::builtin_scenario(model, "stabilize").text);
  j["name"] = "on-reference";
  j["x0"] = "on_reference";
  j["reference"] = reference;
  j["duration"] = 10;
  return verify::parse_scenario(j.dump(), "on-reference.json");
}

TEST(DecayOnReference, HoverAndCruiseOnQuadrotorAndSlsPassDecayAndEnergy) {
  using nlohmann::json;
  const std::vector<json> hover{{{"setpoint", 0.0}}, {{"setpoint", 0.0}}, {{"setpoint", -10.0}}, {{"setpoint", 0.0}}};
  const std::vector<json> cruise{{{"polynomial", {0.0, 0.5}}}, {{"setpoint", 0.0}}, {{"setpoint", -10.0}}, {{"setpoint", 0.0}}};
  for (const char* model : {"quadrotor", "sls"})
    for (const auto* ref : {&hover, &cruise}) {
      const RunData r = verify::run_scenario(reference_start(model, *ref), verify::RunOptions{});
      SCOPED_TRACE(std::string(model) + (ref == &hover ? " hover" : " cruise") + "\n" + describe(r));
      ASSERT_TRUE(r.completed);
      EXPECT_TRUE(r.x0_on_reference);
      const auto& d = check(r, "decay");
      EXPECT_TRUE(d.pass);
      EXPECT_LT(d.value, 1e-6);  // δ_design alone
      EXPECT_EQ(d.extra.at("chains_measured").get<int>(), 0);
      EXPECT_NE(d.detail.find("checked algebraically"), std::string::npos);
      const auto& e = check(r, "energy");
      EXPECT_TRUE(e.pass);
      EXPECT_LT(e.value, 1e-6);
      // Nothing exchanged in a hover: the scale is 1e−6 |E|, |E| = Σ m g h ≈ 157 J (quadrotor at
      // 10 m), 193 J (SLS: drone at 11 m, rod, load at 10 m).
      if (ref == &hover) {
        EXPECT_GT(e.extra.at("scale_J").get<double>(), 1.5e-4);
        EXPECT_LT(e.extra.at("scale_J").get<double>(), 2.0e-4);
      }
      EXPECT_TRUE(r.pass);
    }
}

TEST(DecayOnReference, AWrongDesignStillFailsOnTheReference) {
  // Nothing to decay, but the controller runs gains 5 % slower than claimed: (a) sees it.
  using nlohmann::json;
  const std::vector<json> hover{{{"setpoint", 0.0}}, {{"setpoint", 0.0}}, {{"setpoint", -10.0}}, {{"setpoint", 0.0}}};
  const verify::Scenario sc = reference_start("quadrotor", hover);
  RunData r = verify::run_scenario(sc, verify::RunOptions{});
  const auto& d = reclaimed_decay(r, sc, scaled(sc.poles, 1.0 / 0.95));
  EXPECT_FALSE(d.pass);
  EXPECT_NEAR(d.value, 0.05, 1e-6);
}

}  // namespace
