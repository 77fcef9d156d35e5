// tests/verify_planted_test.cpp — every check of `verify` can fail: beside a run where
// the check passes, a run with one named, minimal planted defect where it must fail, asserting
// the check's value.
//
//   margins (per indicator) + completed   the threshold of one indicator raised to half-way
//        between its value at t = 0 and its minimum on the passing run: the run must stop on that
//        indicator when it reaches the threshold, `completed` reports the time reached, `margins`
//        names the indicator with value min/threshold = 1 (to the root-finding tolerance)
//   sigma_rel   a car run steered into cos θ = 0 with every other threshold at 1e−12: the
//        row-scaled σ_rel trips first (it is a generic indicator, not a listed condition)
//   tracking    a plant whose load mass is 20 % heavier than the controller's model: a set
//        point offset (the QSF has no integral action)
//   energy      a potential-energy term with a 1e−4 relative error (the load's m_L g p_L3)
// inputs (bound form)  the PVTOL circle with a tilt limit of half its largest tilt; sls_pm with a
//                      thrust-force limit of half its largest |F|
// `linearity` (controller model ≠ plant), `inputs` (rotors: aggressive set point) and the domain stops
// are planted in verify_e2e_test; `decay` in verify_decay_test.
#include "test_util.hpp"
#include "models/sls.hpp"
#include "verify/checks/checks.hpp"
#include "verify/run/run.hpp"
#include "verify/config/scenario.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace {

using qsfv_test::check;

using verify::CheckResult;
using verify::RunData;

struct IndicatorCase {
  const char* model;
  const char* scenario;
  const char* indicator;
  std::vector<double> x0 = {};  ///< another start than the scenario's (empty: the scenario's)
};

class PlantedMargin : public ::testing::TestWithParam<IndicatorCase> {};

TEST_P(PlantedMargin, RaisedThresholdStopsTheRunOnThatIndicator) {
  const auto& c = GetParam();
  verify::Scenario sc = verify::builtin_scenario(c.model, c.scenario);
  if (!c.x0.empty()) sc.x0 = c.x0;
  const RunData ok = verify::run_scenario(sc, {});
  ASSERT_TRUE(ok.completed) << ok.stop_reason;
  const auto& series = ok.margins.at(c.indicator);
  const double v0 = series.front(), vmin = *std::min_element(series.begin(), series.end());
  ASSERT_LT(vmin, v0) << c.indicator << " has its minimum at t = 0 on this scenario";
  EXPECT_TRUE(check(ok, "margins").pass);
  EXPECT_GT(check(ok, "margins").extra.at(c.indicator).at("min").get<double>() /
                check(ok, "margins").extra.at(c.indicator).at("threshold").get<double>(),
            1.0);

  const double planted = vmin + 0.5 * (v0 - vmin);
  sc.thresholds[c.indicator] = planted;
  const RunData bad = verify::run_scenario(sc, {});
  EXPECT_FALSE(bad.completed);
  EXPECT_NE(bad.stop_reason.find(std::string("domain indicator ") + c.indicator), std::string::npos) << bad.stop_reason;
  const auto& comp = check(bad, "completed");
  EXPECT_FALSE(comp.pass);
  EXPECT_EQ(comp.value, bad.t_end);
  EXPECT_LT(comp.value, sc.duration);
  EXPECT_GT(comp.value, 0.0);
  const auto& mar = check(bad, "margins");
  EXPECT_FALSE(mar.pass);
  EXPECT_NEAR(mar.value, 1.0, 1e-6) << mar.detail;  // stopped where indicator = threshold
  EXPECT_NE(mar.detail.find(c.indicator), std::string::npos) << mar.detail;
  EXPECT_NEAR(mar.extra.at(c.indicator).at("min").get<double>(), planted, 1e-6 * std::max(1.0, planted));
}

INSTANTIATE_TEST_SUITE_P(
    EveryIndicator, PlantedMargin,
    ::testing::Values(IndicatorCase{"sls", "stabilize", "cos_phi"}, IndicatorCase{"sls", "stabilize", "q_dot_Rn3"},
                      IndicatorCase{"sls", "stabilize", "thrust"}, IndicatorCase{"sls", "stabilize", "g_minus_acc"},
                      IndicatorCase{"sls", "stabilize", "cos_theta"}, IndicatorCase{"sls", "stabilize", "cos_beta"},
                      IndicatorCase{"sls", "stabilize", "cos_alpha"}, IndicatorCase{"sls", "stabilize", "sigma_rel"},
                      IndicatorCase{"car", "thesis-circle", "cos_theta"}, IndicatorCase{"car", "thesis-circle", "delta1"},
                      IndicatorCase{"car", "thesis-circle", "cos_phi"}, IndicatorCase{"car", "thesis-circle", "sigma_rel"},
                      IndicatorCase{"quadrotor", "figure8", "cos_phi"}, IndicatorCase{"quadrotor", "stabilize", "thrust"},
                      IndicatorCase{"quadrotor", "figure8", "cos_theta"}, IndicatorCase{"quadrotor", "figure8", "sigma_rel"},
                      IndicatorCase{"pvtol", "step", "thrust_eff"}, IndicatorCase{"pvtol", "circle", "cos_theta"},
                      IndicatorCase{"pvtol", "circle", "sigma_rel"}, IndicatorCase{"sls_pm", "setpoint", "g_minus_acc", {0.4, -0.3, -1.0, 0, 0, 0, 0, 0, 0, 0}},
                      IndicatorCase{"sls_pm", "track", "cos_alpha"}, IndicatorCase{"sls_pm", "track", "cos_beta"},
                      IndicatorCase{"sls_pm", "track", "sigma_rel"}),
    [](const ::testing::TestParamInfo<IndicatorCase>& i) { return std::string(i.param.model) + "_" + i.param.indicator; });

// σ_rel can fail: with the listed conditions' thresholds out of the way, a car run steered by a
// fast y1 pole into cos θ = 0 stops on σ_rel (σ_rel ∝ cos θ there) — before the QSF input
// v = δ1 / cos θ becomes unrealizable.
TEST(PlantedSigmaRel, CarSteeredIntoTheSingularSetStopsOnSigmaRel) {
  verify::Scenario sc = verify::builtin_scenario("car", "thesis-circle");
  sc.name = "toward-cos-theta";
  sc.poles[0] = {{-0.1, 0.0}};
  sc.duration = 40;
  sc.thresholds = {{"delta1", 1e-12}, {"cos_phi", 1e-12}, {"cos_theta", 1e-12}};
  const RunData r = verify::run_scenario(sc, {});
  EXPECT_FALSE(r.completed);
  EXPECT_NE(r.stop_reason.find("domain indicator sigma_rel"), std::string::npos) << r.stop_reason;
  EXPECT_NEAR(r.t_end, 27.1212, 1e-3);
  const auto& mar = check(r, "margins");
  EXPECT_FALSE(mar.pass);
  EXPECT_NEAR(mar.extra.at("sigma_rel").at("min").get<double>(), 1e-4, 1e-9);
  // The state where it stopped: θ within 1e−4 of ±90°, the input still finite.
  const Eigen::Index last = static_cast<Eigen::Index>(r.t.size()) - 1;
  EXPECT_NEAR(std::abs(std::cos(r.x(last, 2))), 1e-4, 1e-7);
  EXPECT_TRUE(r.u.row(last).allFinite());
}

// tracking: the passing run ends 5e−6 from the set point; with the load 20 % heavier than the controller
// believes, the set point is missed by a steady offset.
TEST(PlantedTracking, HeavierLoadThanModelledMissesTheSetPoint) {
  const verify::Scenario sc = verify::builtin_scenario("sls", "stabilize");
  const RunData ok = verify::run_scenario(sc, {});
  EXPECT_TRUE(check(ok, "tracking_final").pass);
  EXPECT_LT(check(ok, "tracking_final").value, 1e-5);  // 5.2e-6: the error still decaying at t = 15 s
  verify::RunOptions wrong;
  wrong.params = {{"m_L", 0.16 * 1.2}};
  wrong.controller_params = {{"m_L", 0.16}};
  const RunData bad = verify::run_scenario(sc, wrong);
  ASSERT_TRUE(bad.completed) << bad.stop_reason;
  const auto& tr = check(bad, "tracking_final");
  EXPECT_FALSE(tr.pass);
  EXPECT_GT(tr.value, 1e-2) << tr.detail;  // centimetres, not roundoff
}

// energy: the same logged run, checked against an energy function whose load potential term is
// off by 1e−4 (relative). W (the power integral) is E − E0 − residual of the passing check.
TEST(PlantedEnergy, PotentialTermWithRelativeErrorFails) {
  const verify::Scenario sc = verify::builtin_scenario("sls", "stabilize");
  RunData r = verify::run_scenario(sc, {});
  ASSERT_TRUE(check(r, "energy").pass);
  const double passing = check(r, "energy").value;
  EXPECT_LT(passing, 1e-9);
  const models::SlungLoad sls;
  const std::size_t N = r.t.size();
  std::vector<double> E(N), Edef(N);
  for (std::size_t k = 0; k < N; ++k) {
    const Eigen::Matrix<double, 16, 1> x = r.x.row(static_cast<Eigen::Index>(k)).transpose();
    E[k] = sls.energy(x);
    Edef[k] = E[k] - 1e-4 * sls.m_L * sls.g * x(2);  // NED: potential −m g p3, with a 1e−4 error
  }
  std::vector<double> dE(N), W(N);
  double scale = 0, worst = 0;
  for (std::size_t k = 0; k < N; ++k) {
    W[k] = (E[k] - E[0]) - r.energy_residual[k];
    dE[k] = Edef[k] - Edef[0];
    r.energy_residual[k] = dE[k] - W[k];
    scale = std::max({scale, std::abs(dE[k]), std::abs(W[k])});
    worst = std::max(worst, std::abs(1e-4 * sls.m_L * sls.g * (r.x(static_cast<Eigen::Index>(k), 2) - r.x(0, 2))));
  }
  verify::compute_checks(r, sc, &dE);
  const auto& en = check(r, "energy");
  EXPECT_FALSE(en.pass);
  EXPECT_NEAR(en.value, worst / scale, 0.01 * worst / scale);  // the planted term, not roundoff
  EXPECT_GT(en.value, 1e-6);
}

}  // namespace

// The bound form of the inputs check (registry InputCheckKind::bound) can fail: a planted limit of
// half the run's largest value must fail with that same value.
static void expect_half_limit_fails(verify::Scenario sc, const char* limit_name, const verify::CheckResult& pass) {
  sc.limits[limit_name] = 0.5 * pass.value;
  const RunData bad = verify::run_scenario(sc, {});
  const auto& fail = check(bad, "inputs");
  EXPECT_FALSE(fail.pass);
  EXPECT_DOUBLE_EQ(fail.value, pass.value);
  EXPECT_DOUBLE_EQ(fail.limit, 0.5 * pass.value);
  EXPECT_FALSE(bad.pass);
}

// The PVTOL circle tilts to max |θ| ≈ 0.0377 rad.
TEST(PlantedInputBound, PvtolTiltLimitBelowTheRunsTiltFails) {
  const verify::Scenario sc = verify::builtin_scenario("pvtol", "circle");
  const RunData ok = verify::run_scenario(sc, {});
  const auto& pass = check(ok, "inputs");
  ASSERT_TRUE(pass.pass) << pass.detail;
  EXPECT_NEAR(pass.limit, M_PI / 3, 1e-15);
  EXPECT_NEAR(pass.value, 0.0377, 5e-4);
  expect_half_limit_fails(sc, "theta_max", pass);
}

// sls_pm's thrust-force bound |F| ≤ 30 N: the flown set point needs at least the hover force
// (m_Q + m_L) g = 16.66 N.
TEST(PlantedInputBound, SlsPmThrustLimitBelowTheRunsForceFails) {
  const verify::Scenario sc = verify::builtin_scenario("sls_pm", "setpoint");
  const RunData ok = verify::run_scenario(sc, {});
  const auto& pass = check(ok, "inputs");
  ASSERT_TRUE(pass.pass) << pass.detail;
  EXPECT_DOUBLE_EQ(pass.limit, 30.0);
  EXPECT_GE(pass.value, (1.5 + 0.2) * 9.8 - 1e-9);
  expect_half_limit_fails(sc, "thrust_max", pass);
}
