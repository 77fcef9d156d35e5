// tests/cvode_test.cpp — the CVODE wrapper (verify/loop/cvode.hpp) against closed-form solutions.
//
//   * y' = −2y:                 y = e^{−2t} on [0, 2] at rtol 1e−10: relative error < 1e−9 (Adams),
//                               < 1e−8 (BDF); error shrinks with the tolerance
//   * x'' = −x (x, v):          x = cos t, v = −sin t; energy (x² + v²)/2 conserved, 10 periods
//   * root g = x − 1/2 on x = cos t: stops at t = π/3 to 1e−9 (and 5π/3 when continued)
//   * failures: RHS returning −1, returning +1 forever, throwing; bad inputs; too much work —
//     each a clear exception naming the CVODE function and flag, never a crash or stderr noise
//   * statistics positive and mutually consistent; move and reinit keep working.
#include "verify/loop/cvode.hpp"

#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <utility>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using verify::Cvode;
using verify::CvodeError;
using verify::CvodeOptions;
using verify::Method;
using verify::NonlinearSolver;
using verify::StepStatus;

constexpr double pi = std::numbers::pi;

/// y' = −λ y.
struct Decay final : verify::OdeSystem {
  double lambda = 2.0;
  int dim() const override { return 1; }
  int rhs(double /*t*/, const double* y, double* ydot) override {
    ydot[0] = -lambda * y[0];
    return 0;
  }
};

/// x' = v, v' = −x, with optional root g0 = x − level.
struct Oscillator final : verify::OdeSystem {
  int nroots = 0;
  int direction = 0;
  double level = 0.5;
  int dim() const override { return 2; }
  int num_roots() const override { return nroots; }
  int root_direction(int /*i*/) const override { return direction; }
  int rhs(double /*t*/, const double* y, double* ydot) override {
    ydot[0] = y[1];
    ydot[1] = -y[0];
    return 0;
  }
  int roots(double /*t*/, const double* y, double* g) override {
    g[0] = y[0] - level;
    return 0;
  }
};

/// y' = 1, failing in a configurable way once t > t_fail.
struct Failing final : verify::OdeSystem {
  enum class Mode { fatal, recoverable, throws } mode = Mode::fatal;
  double t_fail = 0.5;
  int dim() const override { return 1; }
  int rhs(double t, const double* /*y*/, double* ydot) override {
    ydot[0] = 1.0;
    if (t <= t_fail) return 0;
    switch (mode) {
      case Mode::fatal: return -1;
      case Mode::recoverable: return 1;
      case Mode::throws: throw std::domain_error("model left its chart at t > 0.5");
    }
    return 0;
  }
};

/// A root function that throws.
struct ThrowingRoot final : verify::OdeSystem {
  int dim() const override { return 1; }
  int num_roots() const override { return 1; }
  int rhs(double /*t*/, const double* /*y*/, double* ydot) override {
    ydot[0] = 1.0;
    return 0;
  }
  int roots(double t, const double* /*y*/, double* g) override {
    if (t > 0.25) throw std::runtime_error("root function exploded");
    g[0] = 1.0;
    return 0;
  }
};

// The example at the top of verify/loop/cvode.hpp, verbatim (documentation that cannot rot).
TEST(Cvode, HeaderExample) {
  struct Decay final : verify::OdeSystem {
    int dim() const override { return 1; }
    int rhs(double, const double* y, double* ydot) override { ydot[0] = -2 * y[0]; return 0; }
  };
  Decay sys;
  double y[1] = {1.0};
  verify::Cvode cv(sys, 0.0, y, {.method = verify::Method::adams, .rtol = 1e-10});
  for (int k = 0; k <= 10; ++k) cv.advance_to(0.1 * k, y);   // y[0] ≈ exp(−0.2 k)
  verify::CvodeStats s = cv.stats();                           // steps, RHS calls, …

  EXPECT_NEAR(y[0], std::exp(-2.0), 1e-9);
  EXPECT_GT(s.steps, 0);
}

// Global error grows roughly linearly in t (≈ 10–60 rtol per unit time at these settings); BDF,
// of order ≤ 5, is several times less accurate than Adams at the same tolerance.
struct DecayCase {
  Method method;
  double bound;  // on the worst relative error over t ∈ [0, 2] at rtol = 1e-10
};

class DecayTest : public ::testing::TestWithParam<DecayCase> {};

double worst_decay_error(Method method, double rtol, double t_end) {
  Decay sys;
  std::array<double, 1> y{1.0};
  // atol far below y(t) keeps the error control (and the test) relative.
  Cvode cv(sys, 0.0, y, {.method = method, .rtol = rtol, .atol = 1e-16});
  double worst = 0;
  for (int k = 0; k <= 100; ++k) {
    const double t = t_end * k / 100;
    const auto r = cv.advance_to(t, y);
    EXPECT_EQ(r.status, StepStatus::reached);
    EXPECT_DOUBLE_EQ(r.t, t);
    const double exact = std::exp(-2.0 * t);
    worst = std::max(worst, std::abs(y[0] - exact) / exact);
  }
  return worst;
}

TEST_P(DecayTest, MatchesExponential) {
  const double worst = worst_decay_error(GetParam().method, 1e-10, 2.0);
  EXPECT_LT(worst, GetParam().bound) << "worst relative error " << worst;
  RecordProperty("worst_relative_error", std::to_string(worst));
}

TEST_P(DecayTest, ErrorScalesWithTolerance) {
  const double loose = worst_decay_error(GetParam().method, 1e-8, 2.0);
  const double tight = worst_decay_error(GetParam().method, 1e-10, 2.0);
  EXPECT_LT(tight * 10, loose) << "rtol 1e-8: " << loose << ", rtol 1e-10: " << tight;
}

INSTANTIATE_TEST_SUITE_P(Methods, DecayTest,
                         ::testing::Values(DecayCase{Method::adams, 1e-9},
                                           DecayCase{Method::bdf, 1e-8}),
                         [](const auto& info) {
                           return info.param.method == Method::adams ? "Adams" : "BDF";
                         });

TEST(Cvode, AdamsWithNewtonAlsoMatches) {
  Decay sys;
  std::array<double, 1> y{1.0};
  Cvode cv(sys, 0.0, y,
           {.method = Method::adams, .nonlinear = NonlinearSolver::newton, .atol = 1e-16});
  cv.advance_to(2.0, y);
  EXPECT_NEAR(y[0] / std::exp(-4.0), 1.0, 1e-9);
  EXPECT_GT(cv.stats().jac_evals, 0);
}

TEST(Cvode, HarmonicOscillatorTenPeriods) {
  // Bounds: global error after 10 periods at rtol = 1e-10 (measured: Adams ≈ 6e-9, BDF ≈ 2e-8).
  for (auto [m, bound] : {std::pair{Method::adams, 1e-8}, std::pair{Method::bdf, 5e-8}}) {
    SCOPED_TRACE(m == Method::adams ? "Adams" : "BDF");
    Oscillator sys;
    std::array<double, 2> y{1.0, 0.0};
    Cvode cv(sys, 0.0, y, {.method = m});
    double worst_state = 0, worst_energy = 0;
    const int per_period = 16;
    for (int k = 1; k <= 10 * per_period; ++k) {
      const double t = 2 * pi * k / per_period;
      cv.advance_to(t, y);
      worst_state = std::max({worst_state, std::abs(y[0] - std::cos(t)),
                              std::abs(y[1] + std::sin(t))});
      worst_energy = std::max(worst_energy, std::abs(0.5 * (y[0] * y[0] + y[1] * y[1]) - 0.5));
    }
    EXPECT_LT(worst_state, bound) << worst_state;
    EXPECT_LT(worst_energy, bound) << worst_energy;
    EXPECT_NEAR(cv.t(), 20 * pi, 1e-12);
  }
}

TEST(Cvode, RootStopsAtExactCrossing) {
  for (Method m : {Method::adams, Method::bdf}) {
    SCOPED_TRACE(m == Method::adams ? "Adams" : "BDF");
    Oscillator sys;
    sys.nroots = 1;
    std::array<double, 2> y{1.0, 0.0};
    Cvode cv(sys, 0.0, y, {.method = m});

    // cos t = 1/2 first at t = π/3, decreasing.
    auto r = cv.advance_to(10.0, y);
    ASSERT_EQ(r.status, StepStatus::root_found);
    EXPECT_TRUE(r.root_found());
    EXPECT_NEAR(r.t, pi / 3, 1e-9);
    EXPECT_DOUBLE_EQ(cv.t(), r.t);
    // The root finder is exact for the numerical solution; the time error above is the
    // integration error.
    EXPECT_NEAR(y[0], 0.5, 1e-12);
    ASSERT_EQ(r.roots.size(), 1u);
    EXPECT_EQ(r.roots[0].index, 0);
    EXPECT_EQ(r.roots[0].direction, -1);

    // Continuing finds the next crossing, 5π/3, increasing (more accumulated error by then).
    r = cv.advance_to(10.0, y);
    ASSERT_EQ(r.status, StepStatus::root_found);
    EXPECT_NEAR(r.t, 5 * pi / 3, 5e-9);
    EXPECT_NEAR(y[0], 0.5, 1e-12);
    ASSERT_EQ(r.roots.size(), 1u);
    EXPECT_EQ(r.roots[0].direction, +1);

    const auto st = cv.stats();
    EXPECT_EQ(st.roots_found, 2);
    EXPECT_GT(st.root_evals, 0);
  }
}

TEST(Cvode, RootDirectionFiltersCrossings) {
  Oscillator sys;
  sys.nroots = 1;
  sys.direction = +1;  // only g increasing: skips π/3
  std::array<double, 2> y{1.0, 0.0};
  Cvode cv(sys, 0.0, y);
  const auto r = cv.advance_to(10.0, y);
  ASSERT_TRUE(r.root_found());
  EXPECT_NEAR(r.t, 5 * pi / 3, 5e-9);
  EXPECT_EQ(r.roots[0].direction, +1);
}

TEST(Cvode, RootAfterToutIsNotReported) {
  Oscillator sys;
  sys.nroots = 1;
  std::array<double, 2> y{1.0, 0.0};
  Cvode cv(sys, 0.0, y);
  const auto r = cv.advance_to(1.0, y);  // π/3 ≈ 1.047 is beyond
  EXPECT_EQ(r.status, StepStatus::reached);
  EXPECT_TRUE(r.roots.empty());
  EXPECT_NEAR(y[0], std::cos(1.0), 1e-9);
}

TEST(Cvode, ToutEqualToCurrentTimeReturnsState) {
  Oscillator sys;
  std::array<double, 2> y{0.3, -0.2};
  Cvode cv(sys, 1.5, y);
  std::array<double, 2> out{};
  const auto r = cv.advance_to(1.5, out);
  EXPECT_EQ(r.status, StepStatus::reached);
  EXPECT_EQ(r.t, 1.5);
  EXPECT_EQ(out, y);
  EXPECT_EQ(cv.stats().steps, 0);
}

class FatalRhsTest : public ::testing::TestWithParam<Method> {};

// Fixed point (Adams) and Newton (BDF) alike: a negative RHS return stops the run promptly with
// CV_RHSFUNC_FAIL. (SUNDIALS 6.4's fixed-point solver alone would turn it into a recoverable
// convergence failure and creep towards t = 0.5 for max_steps steps.)
TEST_P(FatalRhsTest, GivesCvodeErrorPromptly) {
  Failing sys;
  std::array<double, 1> y{0.0};
  Cvode cv(sys, 0.0, y, {.method = GetParam()});
  ::testing::internal::CaptureStderr();
  try {
    cv.advance_to(1.0, y);
    ADD_FAILURE() << "expected CvodeError";
  } catch (const CvodeError& e) {
    EXPECT_EQ(e.function(), "CVode");
    EXPECT_EQ(e.flag(), -8);
    EXPECT_EQ(e.flag_name(), "CV_RHSFUNC_FAIL");
    const std::string what = e.what();
    EXPECT_NE(what.find("CVode failed: CV_RHSFUNC_FAIL"), std::string::npos) << what;
    EXPECT_NE(what.find("OdeSystem::rhs returned -1"), std::string::npos) << what;
  }
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "") << "CVODE printed to stderr";
  // The integrator keeps its last good step, before the failure, and did little work.
  EXPECT_LE(cv.t(), 0.5 + 1e-12);
  EXPECT_NEAR(cv.y()[0], cv.t(), 1e-9);
  EXPECT_LT(cv.stats().steps, 100);
}

INSTANTIATE_TEST_SUITE_P(Methods, FatalRhsTest, ::testing::Values(Method::adams, Method::bdf),
                         [](const auto& info) {
                           return info.param == Method::adams ? "Adams" : "BDF";
                         });

TEST(Cvode, RecoverableRhsFailureIsRetried) {
  // Fails once, the first time it is asked for t > 0.5; CVODE retries with a smaller step.
  struct Once final : verify::OdeSystem {
    bool failed = false;
    int dim() const override { return 1; }
    int rhs(double t, const double* y, double* ydot) override {
      ydot[0] = -y[0];
      if (t > 0.5 && !failed) {
        failed = true;
        return 1;
      }
      return 0;
    }
  } sys;
  std::array<double, 1> y{1.0};
  Cvode cv(sys, 0.0, y);
  cv.advance_to(1.0, y);
  EXPECT_TRUE(sys.failed);
  EXPECT_NEAR(y[0], std::exp(-1.0), 1e-9);
  EXPECT_GE(cv.stats().nonlin_conv_fails, 1);
}

TEST(Cvode, RecoverableFailureAtStartNamesFlag) {
  Failing sys;
  sys.mode = Failing::Mode::recoverable;
  sys.t_fail = -1.0;  // fails everywhere, including the first call at t0
  std::array<double, 1> y{0.0};
  Cvode cv(sys, 0.0, y);
  try {
    cv.advance_to(1.0, y);
    ADD_FAILURE() << "expected CvodeError";
  } catch (const CvodeError& e) {
    EXPECT_EQ(e.function(), "CVode");
    EXPECT_EQ(e.flag_name(), "CV_FIRST_RHSFUNC_ERR") << e.what();
  }
}

TEST(Cvode, PersistentRecoverableFailureStallsAtTheWall) {
  // Documented behaviour: F failing (recoverably) for all t > 0.5 is a wall CVODE creeps up to.
  Failing sys;
  sys.mode = Failing::Mode::recoverable;
  std::array<double, 1> y{0.0};
  Cvode cv(sys, 0.0, y, {.max_steps = 2000});
  try {
    cv.advance_to(1.0, y);
    ADD_FAILURE() << "expected CvodeError";
  } catch (const CvodeError& e) {
    EXPECT_EQ(e.flag_name(), "CV_TOO_MUCH_WORK") << e.what();
  }
  EXPECT_NEAR(cv.t(), 0.5, 1e-6);
}

TEST(Cvode, RhsExceptionIsRethrownUnchanged) {
  Failing sys;
  sys.mode = Failing::Mode::throws;
  std::array<double, 1> y{0.0};
  Cvode cv(sys, 0.0, y);
  const auto start = std::chrono::steady_clock::now();
  try {
    cv.advance_to(1.0, y);
    ADD_FAILURE() << "expected std::domain_error";
  } catch (const std::domain_error& e) {
    EXPECT_STREQ(e.what(), "model left its chart at t > 0.5");
  }
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 0.1);
  EXPECT_LE(cv.t(), 0.5 + 1e-12);
  // Usable again after a reinit.
  sys.mode = Failing::Mode::fatal;
  sys.t_fail = 10.0;
  cv.reinit(0.0, std::array<double, 1>{0.0});
  cv.advance_to(1.0, y);
  EXPECT_NEAR(y[0], 1.0, 1e-12);
}

TEST(Cvode, RootExceptionIsRethrown) {
  ThrowingRoot sys;
  std::array<double, 1> y{0.0};
  Cvode cv(sys, 0.0, y);
  EXPECT_THROW(
      {
        try {
          cv.advance_to(1.0, y);
        } catch (const std::runtime_error& e) {
          EXPECT_STREQ(e.what(), "root function exploded");
          EXPECT_EQ(dynamic_cast<const CvodeError*>(&e), nullptr);
          throw;
        }
      },
      std::runtime_error);
}

TEST(Cvode, TooMuchWorkNamesFlag) {
  Oscillator sys;
  std::array<double, 2> y{1.0, 0.0};
  Cvode cv(sys, 0.0, y, {.max_steps = 10});
  try {
    cv.advance_to(100.0, y);
    ADD_FAILURE() << "expected CvodeError";
  } catch (const CvodeError& e) {
    EXPECT_EQ(e.flag_name(), "CV_TOO_MUCH_WORK") << e.what();
    EXPECT_NE(std::string(e.what()).find("mxstep"), std::string::npos) << e.what();
  }
}

TEST(Cvode, BadToleranceNamesFunction) {
  Decay sys;
  std::array<double, 1> y{1.0};
  ::testing::internal::CaptureStderr();
  try {
    Cvode cv(sys, 0.0, y, {.rtol = -1.0});
    ADD_FAILURE() << "expected CvodeError";
  } catch (const CvodeError& e) {
    EXPECT_EQ(e.function(), "CVodeSStolerances");
    EXPECT_EQ(e.flag_name(), "CV_ILL_INPUT");
    EXPECT_FALSE(e.detail().empty());
  }
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
}

TEST(Cvode, BadArgumentsAreInvalidArgument) {
  Oscillator sys;
  std::vector<double> wrong(3, 0.0);
  EXPECT_THROW(Cvode(sys, 0.0, std::span<const double>(wrong)), std::invalid_argument);
  std::array<double, 2> y{1.0, 0.0};
  Cvode cv(sys, 0.0, y, {.stop_time = 2.0});
  EXPECT_THROW(cv.advance_to(std::nan(""), y.data()), std::invalid_argument);
  EXPECT_THROW(cv.advance_to(1.0, std::span<double>(wrong)), std::invalid_argument);
  EXPECT_THROW(cv.advance_to(3.0, y), std::invalid_argument);  // beyond stop_time
}

TEST(Cvode, StopTimeIsReachedExactly) {
  Oscillator sys;
  std::array<double, 2> y{1.0, 0.0};
  Cvode cv(sys, 0.0, y, {.stop_time = 2.0});
  const auto r = cv.advance_to(2.0, y);
  EXPECT_EQ(r.status, StepStatus::reached);
  EXPECT_EQ(r.t, 2.0);
  EXPECT_NEAR(y[0], std::cos(2.0), 1e-9);
}

TEST(Cvode, StatsArePositiveAndConsistent) {
  Oscillator sys;
  std::array<double, 2> y{1.0, 0.0};

  Cvode adams(sys, 0.0, y, {.method = Method::adams});
  adams.advance_to(20.0, y);
  auto a = adams.stats();
  EXPECT_GT(a.steps, 0);
  EXPECT_GE(a.rhs_evals, a.steps);
  EXPECT_GE(a.nonlin_iters, a.steps);  // at least one corrector iteration per step
  EXPECT_GE(a.rhs_evals, a.nonlin_iters);
  EXPECT_EQ(a.lin_setups, 0);  // fixed point: no linear solver
  EXPECT_EQ(a.jac_evals, 0);
  EXPECT_EQ(a.lin_rhs_evals, 0);
  EXPECT_GE(a.err_test_fails, 0);
  EXPECT_GE(a.nonlin_conv_fails, 0);
  EXPECT_GE(a.last_order, 1);
  EXPECT_LE(a.last_order, 12);
  EXPECT_GT(a.last_step, 0);
  EXPECT_EQ(a.t, 20.0);
  EXPECT_GT(a.wall_s, 0);
  EXPECT_EQ(a.roots_found, 0);
  EXPECT_EQ(a.root_evals, 0);

  y = {1.0, 0.0};
  Cvode bdf(sys, 0.0, y, {.method = Method::bdf});
  bdf.advance_to(20.0, y);
  auto b = bdf.stats();
  EXPECT_GT(b.steps, 0);
  EXPECT_GE(b.rhs_evals, b.steps);
  EXPECT_GT(b.lin_setups, 0);
  EXPECT_LE(b.lin_setups, b.steps + b.err_test_fails + b.nonlin_conv_fails + 1);
  EXPECT_GT(b.jac_evals, 0);
  EXPECT_LE(b.jac_evals, b.lin_setups);
  EXPECT_EQ(b.lin_rhs_evals, sys.dim() * b.jac_evals);  // dense difference quotients
  EXPECT_LE(b.last_order, 5);
  // The smooth problem needs far fewer Adams steps than BDF steps at this tolerance.
  EXPECT_LT(a.steps, b.steps);

  // reinit resets the counters.
  y = {1.0, 0.0};
  adams.reinit(0.0, y);
  auto r = adams.stats();
  EXPECT_EQ(r.steps, 0);
  EXPECT_EQ(r.rhs_evals, 0);
  EXPECT_EQ(r.wall_s, 0);
  EXPECT_EQ(r.t, 0);
  adams.advance_to(20.0, y);
  EXPECT_EQ(adams.stats().steps, a.steps);  // same run, same steps
  EXPECT_NEAR(y[0], std::cos(20.0), 1e-8);
}

TEST(Cvode, MoveKeepsIntegrating) {
  Oscillator sys;
  std::array<double, 2> y{1.0, 0.0};
  Cvode a(sys, 0.0, y);
  a.advance_to(1.0, y);
  Cvode b(std::move(a));
  b.advance_to(2.0, y);
  EXPECT_NEAR(y[0], std::cos(2.0), 5e-9);
  std::vector<Cvode> many;
  many.push_back(std::move(b));
  many.back().advance_to(3.0, y);
  EXPECT_NEAR(y[0], std::cos(3.0), 5e-9);
}

}  // namespace
