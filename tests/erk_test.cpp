// tests/erk_test.cpp — the explicit Runge–Kutta integrators of verify/loop/cvode.hpp: qsfv's own
// Dormand–Prince 5(4) (Method::erk, the sampled loop's; dormand_prince.hpp) and ARKODE's ERKStep
// with the same table (Method::arkode_erk), each against closed forms:
//
//   * y' = −2y:         y = e^{−2t} at rtol 1e−10 (relative error < 1e−9; shrinks with rtol)
//   * x'' = −x:         x = cos t after 10 periods, energy conserved
//   * root x = 1/2:     t = π/3, also after a reset (a reset must keep root finding)
//   * landing:          every advance_to returns at tout exactly and never evaluates F beyond it
//                       (the sampled loop's input is discontinuous there)
//   * the point of ERK: a reset keeps the step size, so 1000 resets cost ~1 step each where
//                       CVODE's re-initialisation restarts at order 1 with a tiny step
//   * statistics restart at reinit; a failing RHS names the stepper and its RHSFUNC_FAIL flag.
// Then the own integrator alone: its order (fixed steps: error ratio 2^5 when h halves, the
// defining property of the 5th-order table), agreement with ERKStep, root directions and
// continuing past a root, the restart that takes the caller's root values, recoverable failures.
#include "verify/loop/cvode.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

namespace {

using verify::Cvode;
using verify::CvodeError;
using verify::Method;
using verify::StepStatus;

/// The method under test and what its errors are called.
struct ErkKind {
  Method method;
  const char* function;  // CvodeError::function()
  const char* prefix;    // of its flag names
};
const ErkKind kOwn{Method::erk, "DormandPrince", "DP_"};
const ErkKind kArkode{Method::arkode_erk, "ERKStepEvolve", "ARK_"};

class Erk : public ::testing::TestWithParam<ErkKind> {};

/// The flag name of the CvodeError that call() throws ("" and a test failure if it throws none);
/// `what` receives the message.
template <typename Call>
std::string thrown_flag(Call&& call, std::string* what = nullptr) {
  try {
    call();
  } catch (const CvodeError& e) {
    if (what) *what = e.what();
    return e.flag_name();
  }
  ADD_FAILURE() << "expected CvodeError";
  return "";
}

constexpr double pi = std::numbers::pi;

struct Decay final : verify::OdeSystem {
  int dim() const override { return 1; }
  int rhs(double, const double* y, double* ydot) override {
    ydot[0] = -2 * y[0];
    return 0;
  }
};

/// x' = v, v' = −x; optional root x − 1/2 (watched in direction dir); remembers the latest time F was evaluated at.
struct Oscillator final : verify::OdeSystem {
  int nroots = 0;
  int dir = 0;  // root_direction of the root
  double t_max = -1;
  int dim() const override { return 2; }
  int num_roots() const override { return nroots; }
  int root_direction(int) const override { return dir; }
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

double worst_decay_error(Method method, double rtol) {
  Decay sys;
  std::array<double, 1> y{1.0};
  Cvode cv(sys, 0.0, y, {.method = method, .rtol = rtol, .atol = 1e-16});
  double worst = 0;
  for (int k = 1; k <= 8; ++k) {  // few landing points: the steps the error control chooses
    const double t = 0.25 * k;
    const auto r = cv.advance_to(t, y);
    EXPECT_EQ(r.t, t);
    worst = std::max(worst, std::abs(y[0] - std::exp(-2 * t)) / std::exp(-2 * t));
  }
  return worst;
}

TEST_P(Erk, DecayMatchesExponential) {
  const double tight = worst_decay_error(GetParam().method, 1e-10), loose = worst_decay_error(GetParam().method, 1e-7);
  EXPECT_LT(tight, 1e-9);
  EXPECT_LT(tight * 10, loose) << "rtol 1e-7: " << loose << ", rtol 1e-10: " << tight;
}

TEST_P(Erk, HarmonicOscillatorTenPeriods) {
  Oscillator sys;
  std::array<double, 2> y{1.0, 0.0};
  Cvode cv(sys, 0.0, y, {.method = GetParam().method});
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

TEST_P(Erk, LandsOnToutWithoutEvaluatingBeyond) {
  Oscillator sys;
  std::array<double, 2> y{1.0, 0.0};
  Cvode cv(sys, 0.0, y, {.method = GetParam().method});
  for (double tout : {0.013, 0.5, 0.77, 3.0}) {
    const auto r = cv.advance_to(tout, y);
    EXPECT_EQ(r.t, tout);
    EXPECT_LE(sys.t_max, tout) << "F evaluated beyond tout = " << tout;
    EXPECT_NEAR(y[0], std::cos(tout), 1e-9);
  }
}

TEST_P(Erk, RootStopsAtCrossingAlsoAfterReset) {
  for (bool reset : {false, true}) {
    SCOPED_TRACE(reset ? "after a reset at t = 0.5" : "no reset");
    Oscillator sys;
    sys.nroots = 1;
    std::array<double, 2> y{1.0, 0.0};
    Cvode cv(sys, 0.0, y, {.method = GetParam().method});
    if (reset) {
      ASSERT_EQ(cv.advance_to(0.5, y).status, StepStatus::reached);
      cv.reinit(0.5, y);
    }
    const auto r = cv.advance_to(10.0, y);
    ASSERT_TRUE(r.root_found());
    // Roots are located on the cubic Hermite dense output, so the time is less accurate than the
    // steps; y is that interpolant's, at the root.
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

TEST_P(Erk, ResetKeepsTheStepSize) {
  const auto [erk_steps, erk_error] = steps_with_resets(GetParam().method);
  const auto [adams_steps, adams_error] = steps_with_resets(Method::adams);
  EXPECT_LE(erk_steps, 1100) << "about one step per interval";
  EXPECT_GT(adams_steps, 5 * erk_steps) << "CVODE restarts at order 1: the reason for ERK";
  EXPECT_LT(erk_error, 1e-9);
  EXPECT_LT(adams_error, 1e-7);
}

TEST_P(Erk, TooMuchWorkNamesTheFlag) {
  Oscillator sys;
  std::array<double, 2> y{1.0, 0.0};
  Cvode cv(sys, 0.0, y, {.method = GetParam().method, .max_steps = 3});
  std::string what;
  EXPECT_EQ(thrown_flag([&] { cv.advance_to(100.0, y); }, &what), std::string(GetParam().prefix) + "TOO_MUCH_WORK");
  EXPECT_NE(what.find("3 steps taken before reaching tout = 100"), std::string::npos) << what;
  if (GetParam().method == Method::erk) {  // the last accepted step, a consistent (t, y)
    EXPECT_GT(cv.t(), 0.0);
    EXPECT_NEAR(cv.y()[0], std::cos(cv.t()), 1e-9);
  } else {  // ERKStep: the start of the call
    EXPECT_EQ(cv.t(), 0.0);
  }
}

TEST_P(Erk, FatalRhsNamesTheStepper) {
  struct Failing final : verify::OdeSystem {
    int dim() const override { return 1; }
    int rhs(double t, const double*, double* ydot) override {
      ydot[0] = 1;
      return t > 0.5 ? -1 : 0;
    }
  } sys;
  std::array<double, 1> y{0.0};
  Cvode cv(sys, 0.0, y, {.method = GetParam().method});
  try {
    cv.advance_to(1.0, y);
    ADD_FAILURE() << "expected CvodeError";
  } catch (const CvodeError& e) {
    EXPECT_EQ(e.function(), GetParam().function);
    EXPECT_EQ(e.flag_name(), std::string(GetParam().prefix) + "RHSFUNC_FAIL");
    EXPECT_NE(std::string(e.what()).find("OdeSystem::rhs returned -1"), std::string::npos) << e.what();
  }
  // (t, y) stay consistent: the last accepted step (own), the start of the failed call (ERKStep
  // reports the failed stage's time, so the wrapper goes back).
  EXPECT_LE(cv.t(), 0.5);
  EXPECT_NEAR(cv.y()[0], cv.t(), 1e-14);  // y = t
}

INSTANTIATE_TEST_SUITE_P(Both, Erk, ::testing::Values(kOwn, kArkode),
                         [](const auto& info) { return info.param.method == Method::erk ? "own" : "arkode"; });

// ---- the own Dormand–Prince alone -------------------------------------------------------------

struct Growth final : verify::OdeSystem {  // y' = y
  int dim() const override { return 1; }
  int rhs(double, const double* y, double* ydot) override {
    ydot[0] = y[0];
    return 0;
  }
};

/// |y(1) − e| with fixed steps h = 1/k (max_step = h and tolerances no step comes near).
double fixed_step_error(int k) {
  Growth sys;
  std::array<double, 1> y{1.0};
  Cvode cv(sys, 0.0, y, {.method = Method::erk, .rtol = 1e3, .atol = 1e3, .max_step = 1.0 / k});
  cv.advance_to(1.0, y);
  EXPECT_EQ(cv.stats().steps, k);
  return std::abs(y[0] - std::exp(1.0));
}

TEST(DormandPrince, FifthOrderWhenTheStepHalves) {
  const double e10 = fixed_step_error(10), e20 = fixed_step_error(20), e40 = fixed_step_error(40);
  // Global error C h^5 + O(h^6): ratios approach 2^5 = 32 from below as h shrinks (measured 29.3,
  // 30.6); a 4th-order solution (the embedded one, say) would give 16.
  EXPECT_GT(e10 / e20, 28.0) << e10 << " " << e20;
  EXPECT_GT(e20 / e40, e10 / e20);
  EXPECT_LT(e20 / e40, 32.5);
}

/// x'' = −x + 0.3 sin(3t) x² (no closed form): where two implementations are compared.
struct Forced final : verify::OdeSystem {
  int dim() const override { return 2; }
  int rhs(double t, const double* y, double* ydot) override {
    ydot[0] = y[1];
    ydot[1] = -y[0] + 0.3 * std::sin(3 * t) * y[0] * y[0];
    return 0;
  }
};

TEST(DormandPrince, AgreesWithArkodesErkStep) {
  // Two implementations of one table with different step controllers: they agree to the
  // tolerance, not to the bit, over 20 s.
  Forced a, b;
  std::array<double, 2> ya{1.0, 0.0}, yb{1.0, 0.0};
  Cvode own(a, 0.0, ya, {.method = Method::erk}), ark(b, 0.0, yb, {.method = Method::arkode_erk});
  double worst = 0;
  for (int k = 1; k <= 200; ++k) {
    own.advance_to(0.1 * k, ya);
    ark.advance_to(0.1 * k, yb);
    worst = std::max({worst, std::abs(ya[0] - yb[0]), std::abs(ya[1] - yb[1])});
  }
  EXPECT_LT(worst, 1e-8);
  EXPECT_GT(worst, 0.0) << "not the same code";
}


TEST(DormandPrince, RootDirectionsAndContinuingPastARoot) {
  // cos t = 1/2 at π/3 (falling), 5π/3 (rising), 7π/3 (falling).
  for (int dir : {0, 1, -1}) {
    SCOPED_TRACE("direction " + std::to_string(dir));
    Oscillator sys;
    sys.nroots = 1;
    sys.dir = dir;
    std::array<double, 2> y{1.0, 0.0};
    Cvode cv(sys, 0.0, y, {.method = Method::erk});
    std::vector<double> expected;
    for (double t : {pi / 3, 5 * pi / 3, 7 * pi / 3, 11 * pi / 3})
      if (dir == 0 || (dir > 0) == (std::abs(std::fmod(t, 2 * pi) - 5 * pi / 3) < 1e-9)) expected.push_back(t);
    std::vector<double> found;
    for (int guard = 0; guard < 10; ++guard) {
      const auto r = cv.advance_to(4 * pi, y);
      if (!r.root_found()) break;
      found.push_back(r.t);
      ASSERT_EQ(r.roots.size(), 1u);
      EXPECT_EQ(r.roots[0].direction, y[1] < 0 ? -1 : 1);  // falling while the velocity is negative
      EXPECT_NEAR(y[0], 0.5, 1e-10);
    }
    ASSERT_EQ(found.size(), expected.size());
    for (std::size_t i = 0; i < found.size(); ++i) EXPECT_NEAR(found[i], expected[i], 1e-8);
    EXPECT_EQ(cv.stats().roots_found, static_cast<long>(found.size()));
    EXPECT_EQ(cv.t(), 4 * pi);
  }
}

TEST(DormandPrince, RestartTakesTheCallersRootValues) {
  // The sampled loop hands reinit the root values it has just computed: the restart evaluates
  // none, so a one-step interval costs exactly one root evaluation (ERKStep's restart: two).
  Oscillator sys;
  sys.nroots = 1;
  std::array<double, 2> y{1.0, 0.0};
  Cvode cv(sys, 0.0, y, {.method = Method::erk});
  cv.advance_to(0.01, y);
  for (int k = 2; k <= 50; ++k) {
    const std::array<double, 1> g0{y[0] - 0.5};
    cv.reinit(0.01 * (k - 1), y, g0);
    cv.advance_to(0.01 * k, y);
    EXPECT_EQ(cv.stats().steps, 1);
    EXPECT_EQ(cv.stats().root_evals, 1);
  }
  // Planted: root values that lie (the wrong sign at the restart) hide nothing — the crossing
  // is judged from them, so a "root" is reported at once where x − 1/2 does not change sign.
  const std::array<double, 1> wrong{-(y[0] - 0.5)};
  cv.reinit(0.5, y, wrong);
  EXPECT_TRUE(cv.advance_to(0.51, y).root_found());
}

TEST(DormandPrince, RecoverableFailuresShrinkTheStepThenGiveUp) {
  // F refuses (returns 1) every trial point with y > 1.2 (y = t): the step shrinks and the
  // integration creeps up to the boundary until the step is below what t resolves (as CVODE
  // creeps, cvode.hpp OdeSystem::rhs).
  struct Refusing final : verify::OdeSystem {
    double t_refuse = 1e300;  // also refuse every t beyond this
    int refusals = 0;
    int dim() const override { return 1; }
    int rhs(double t, const double* y, double* ydot) override {
      ydot[0] = 1;
      const bool refuse = y[0] > 1.2 || t > t_refuse;
      refusals += refuse;
      return refuse ? 1 : 0;
    }
  } sys;
  std::array<double, 1> y{0.0};
  Cvode cv(sys, 0.0, y, {.method = Method::erk});
  EXPECT_EQ(cv.advance_to(1.0, y).t, 1.0);
  EXPECT_NEAR(y[0], 1.0, 1e-14);
  std::string what;
  EXPECT_EQ(thrown_flag([&] { cv.advance_to(2.0, y); }, &what), "DP_ERR_FAILURE") << what;
  EXPECT_NEAR(cv.t(), 1.2, 1e-12);
  EXPECT_LE(cv.y()[0], 1.2);
  // Refusing every step forward from t = 1: 10 refusals in a row end it.
  sys.t_refuse = 1.0;
  sys.refusals = 0;
  y[0] = 1.0;
  Cvode cv1(sys, 1.0, y, {.method = Method::erk});
  EXPECT_EQ(thrown_flag([&] { cv1.advance_to(2.0, y); }, &what), "DP_REPTD_RHSFUNC_ERR") << what;
  EXPECT_EQ(sys.refusals, 1 + 10) << "the starting-step probe, then 10 step attempts (CVODE's maxncf)";
  EXPECT_EQ(cv1.t(), 1.0);
  sys.t_refuse = 1e300;
  // At the start point there is no smaller step to try.
  std::array<double, 1> y2{1.5};
  Cvode cv2(sys, 0.0, y2, {.method = Method::erk});
  EXPECT_EQ(thrown_flag([&] { cv2.advance_to(1.0, y2); }, &what), "DP_FIRST_RHSFUNC_ERR") << what;
}

TEST(DormandPrince, IntegratesForwardOnly) {
  Decay sys;
  std::array<double, 1> y{1.0};
  Cvode cv(sys, 1.0, y, {.method = Method::erk});
  EXPECT_THROW(cv.advance_to(0.5, y), std::invalid_argument);
}

TEST(DormandPrince, ARootAtTheEndOfAStepIsNotPastTout) {
  // x = cos t crosses 1/2 at π/3: land on touts at and within a few ulps of it, from t0 ≠ 0 (where
  // t0 + (tout − t0) can round past tout). A root, if reported, is at tout or before.
  for (int k = -3; k <= 3; ++k) {
    const double tout = pi / 3 + k * 1e-16;
    Oscillator sys;
    sys.nroots = 1;
    std::array<double, 2> y{1.0, 0.0};
    Cvode cv(sys, 0.0, y, {.method = Method::erk});
    cv.advance_to(0.01, y);
    const auto r = cv.advance_to(tout, y);
    EXPECT_LE(r.t, tout) << "k = " << k;
    EXPECT_LE(sys.t_max, tout) << "k = " << k;
  }
}

TEST(DormandPrince, ErrorEstimateStepsLikeArkodes) {
  // Both integrators control the same embedded error estimate of the same pair (ERKStep with a
  // PID controller and an error bias of 1.5): their step counts on one problem at one tolerance are
  // alike. A wrong error weight e_i shows here — an overestimate takes many more steps, an
  // underestimate fewer (and fails DecayMatchesExponential's accuracy).
  for (double rtol : {1e-6, 1e-10}) {
    Forced a, b;
    std::array<double, 2> ya{1.0, 0.0}, yb{1.0, 0.0};
    Cvode own(a, 0.0, ya, {.method = Method::erk, .rtol = rtol, .atol = rtol * 1e-2});
    Cvode ark(b, 0.0, yb, {.method = Method::arkode_erk, .rtol = rtol, .atol = rtol * 1e-2});
    own.advance_to(50.0, ya);
    ark.advance_to(50.0, yb);
    const double ratio = static_cast<double>(own.stats().steps) / static_cast<double>(ark.stats().steps);
    EXPECT_GT(ratio, 0.6) << "rtol " << rtol << ": " << own.stats().steps << " vs " << ark.stats().steps;
    EXPECT_LT(ratio, 1.2) << "rtol " << rtol << ": " << own.stats().steps << " vs " << ark.stats().steps;
  }
}

TEST(DormandPrince, BadTolerancesAreRefused) {
  Decay sys;
  std::array<double, 1> y{1.0};
  for (auto [rtol, atol] : {std::pair{-1e-10, 1e-12}, std::pair{1e-10, 0.0}, std::pair{std::nan(""), 1e-12}}) {
    EXPECT_EQ(thrown_flag([&] { Cvode cv(sys, 0.0, y, {.method = Method::erk, .rtol = rtol, .atol = atol}); }), "DP_ILL_INPUT")
        << "rtol " << rtol << ", atol " << atol;
  }
}

}  // namespace
