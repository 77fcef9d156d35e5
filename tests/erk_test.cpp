// tests/erk_test.cpp — the ERKStep path of the integrator wrapper (verify/loop/cvode.hpp,
// Method::erk), the sampled loop's integrator, against closed forms:
//
//   * y' = −2y:         y = e^{−2t} at rtol 1e−10 (relative error < 1e−9; shrinks with rtol)
//   * x'' = −x:         x = cos t after 10 periods, energy conserved
//   * root x = 1/2:     t = π/3, also after a reset (ERKStepReset must keep root finding)
//   * landing:          every advance_to returns at tout exactly and never evaluates F beyond it
//                       (the sampled loop's input is discontinuous there)
//   * the point of ERK: a reset keeps the step size, so 1000 resets cost ~1 step each where
//                       CVODE's re-initialisation restarts at order 1 with a tiny step
//   * statistics restart at reinit; a failing RHS names ERKStepEvolve and ARK_RHSFUNC_FAIL.
#include "verify/loop/cvode.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <string>

namespace {

using verify::Cvode;
using verify::CvodeError;
using verify::Method;
using verify::StepStatus;

constexpr double pi = std::numbers::pi;

struct Decay final : verify::OdeSystem {
  int dim() const override { return 1; }
  int rhs(double, const double* y, double* ydot) override {
    ydot[0] = -2 * y[0];
    return 0;
  }
};

/// x' = v, v' = −x; optional root x − 1/2; remembers the latest time F was evaluated at.
struct Oscillator final : verify::OdeSystem {
  int nroots = 0;
  double t_max = -1;
  int dim() const override { return 2; }
  int num_roots() const override { return nroots; }
  int rhs(double t, const double* y, double* ydot) override {
    t_max = std::max(t_max, t);
    ydot[0] = y[1];
    ydot[1] = -y[0];
    return 0;
  }
  int roots(double, const double* y, double* g) override {
    g[0] = y[0] - 0.5;
    return 0;
  }
};

double worst_decay_error(double rtol) {
  Decay sys;
  std::array<double, 1> y{1.0};
  Cvode cv(sys, 0.0, y, {.method = Method::erk, .rtol = rtol, .atol = 1e-16});
  double worst = 0;
  for (int k = 1; k <= 8; ++k) {  // few landing points: the steps the error control chooses
    const double t = 0.25 * k;
    const auto r = cv.advance_to(t, y);
    EXPECT_EQ(r.t, t);
    worst = std::max(worst, std::abs(y[0] - std::exp(-2 * t)) / std::exp(-2 * t));
  }
  return worst;
}

TEST(Erk, DecayMatchesExponential) {
  const double tight = worst_decay_error(1e-10), loose = worst_decay_error(1e-7);
  EXPECT_LT(tight, 1e-9);
  EXPECT_LT(tight * 10, loose) << "rtol 1e-7: " << loose << ", rtol 1e-10: " << tight;
}

TEST(Erk, HarmonicOscillatorTenPeriods) {
  Oscillator sys;
  std::array<double, 2> y{1.0, 0.0};
  Cvode cv(sys, 0.0, y, {.method = Method::erk});
  double worst = 0;
  for (int k = 1; k <= 160; ++k) {
    const double t = 2 * pi * k / 16;
    cv.advance_to(t, y);
    worst = std::max({worst, std::abs(y[0] - std::cos(t)), std::abs(y[1] + std::sin(t)),
                      std::abs(0.5 * (y[0] * y[0] + y[1] * y[1]) - 0.5)});
  }
  EXPECT_LT(worst, 1e-8);
  EXPECT_EQ(cv.stats().last_order, 5);
}

TEST(Erk, LandsOnToutWithoutEvaluatingBeyond) {
  Oscillator sys;
  std::array<double, 2> y{1.0, 0.0};
  Cvode cv(sys, 0.0, y, {.method = Method::erk});
  for (double tout : {0.013, 0.5, 0.77, 3.0}) {
    const auto r = cv.advance_to(tout, y);
    EXPECT_EQ(r.t, tout);
    EXPECT_LE(sys.t_max, tout) << "F evaluated beyond tout = " << tout;
    EXPECT_NEAR(y[0], std::cos(tout), 1e-9);
  }
}

TEST(Erk, RootStopsAtCrossingAlsoAfterReset) {
  for (bool reset : {false, true}) {
    SCOPED_TRACE(reset ? "after a reset at t = 0.5" : "no reset");
    Oscillator sys;
    sys.nroots = 1;
    std::array<double, 2> y{1.0, 0.0};
    Cvode cv(sys, 0.0, y, {.method = Method::erk});
    if (reset) {
      ASSERT_EQ(cv.advance_to(0.5, y).status, StepStatus::reached);
      cv.reinit(0.5, y);
    }
    const auto r = cv.advance_to(10.0, y);
    ASSERT_TRUE(r.root_found());
    // ARKODE locates roots on its dense output (cubic Hermite, cvode.cpp init_erk), so the time is
    // less accurate than the steps; y is that interpolant's, at the root.
    EXPECT_NEAR(r.t, pi / 3, 5e-9);
    EXPECT_NEAR(y[0], 0.5, 1e-10);
    ASSERT_EQ(r.roots.size(), 1u);
    EXPECT_EQ(r.roots[0].direction, -1);
    EXPECT_GT(cv.stats().root_evals, 0);
  }
}

/// Integrates the oscillator over [0, 10] with a reinit (same state) every 0.01 s, as the
/// sampled loop does at every input change; returns the steps taken and the final error.
std::pair<long, double> steps_with_resets(Method method) {
  Oscillator sys;
  std::array<double, 2> y{1.0, 0.0};
  Cvode cv(sys, 0.0, y, {.method = method});
  long steps = 0;
  for (int k = 1; k <= 1000; ++k) {
    cv.advance_to(0.01 * k, y);
    steps += cv.stats().steps;
    cv.reinit(0.01 * k, y);
    EXPECT_EQ(cv.stats().steps, 0) << "statistics restart at reinit";
  }
  return {steps, std::max(std::abs(y[0] - std::cos(10.0)), std::abs(y[1] + std::sin(10.0)))};
}

TEST(Erk, ResetKeepsTheStepSize) {
  const auto [erk_steps, erk_error] = steps_with_resets(Method::erk);
  const auto [adams_steps, adams_error] = steps_with_resets(Method::adams);
  EXPECT_LE(erk_steps, 1100) << "about one step per interval";
  EXPECT_GT(adams_steps, 5 * erk_steps) << "CVODE restarts at order 1: the reason for ERK";
  EXPECT_LT(erk_error, 1e-9);
  EXPECT_LT(adams_error, 1e-7);
}

TEST(Erk, TooMuchWorkNamesTheFlag) {
  Oscillator sys;
  std::array<double, 2> y{1.0, 0.0};
  Cvode cv(sys, 0.0, y, {.method = Method::erk, .max_steps = 3});
  try {
    cv.advance_to(100.0, y);
    ADD_FAILURE() << "expected CvodeError";
  } catch (const CvodeError& e) {
    EXPECT_EQ(e.flag_name(), "ARK_TOO_MUCH_WORK");
    EXPECT_NE(std::string(e.what()).find("3 steps taken before reaching tout = 100"), std::string::npos) << e.what();
  }
  EXPECT_EQ(cv.t(), 0.0);
}

TEST(Erk, FatalRhsNamesTheStepper) {
  struct Failing final : verify::OdeSystem {
    int dim() const override { return 1; }
    int rhs(double t, const double*, double* ydot) override {
      ydot[0] = 1;
      return t > 0.5 ? -1 : 0;
    }
  } sys;
  std::array<double, 1> y{0.0};
  Cvode cv(sys, 0.0, y, {.method = Method::erk});
  try {
    cv.advance_to(1.0, y);
    ADD_FAILURE() << "expected CvodeError";
  } catch (const CvodeError& e) {
    EXPECT_EQ(e.function(), "ERKStepEvolve");
    EXPECT_EQ(e.flag_name(), "ARK_RHSFUNC_FAIL");
    EXPECT_NE(std::string(e.what()).find("OdeSystem::rhs returned -1"), std::string::npos) << e.what();
  }
  // (t, y) stay consistent: the start of the failed call (ERKStep reports the failed stage's time).
  EXPECT_EQ(cv.t(), 0.0);
  EXPECT_EQ(cv.y()[0], 0.0);
}

}  // namespace
