// tests/gain_opt_optimizer_test.cpp — the optimizer core of gain_opt (gain_opt/optimizer.hpp) on
// problems with known optima, without CVODE.
//
// The problem: a double-integrator error chain ë = u with u = K z̃ from the chain's poles
// (qsf::chain_gains), z̃(0) = [1, 0]. Its cost
//     J = ∫ e² dt + ρ ∫ u² dt = z̃(0)ᵀ P z̃(0),   Aᵀ P + P A = −(c cᵀ + ρ K Kᵀ),  c = [1, 0],
// is computed here by solving the Lyapunov equation. For poles with natural frequency ω and
// damping ζ it is (1 + 4ζ²)/(4ζω) + ρ ω³/(4ζ) (derived in closed form), minimal at ω⁴ = 1/ρ,
// ζ = 1/√2 with J* = (3/(4√2)) ρ^{1/4} + …; for ρ = 1/16: ω* = 2, ζ* = 1/√2, J* = 1/√2.
// With repeated real poles at −λ: J = 5/(4λ) + ρ λ³/4, minimal at λ⁴ = 5/(3ρ) (ρ = 5/48: λ* = 2).
#include "gain_opt/optimizer.hpp"
#include "gain_opt/poles.hpp"
#include "qsf/gains.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <cmath>
#include <stdexcept>

namespace {

using gain_opt::ChainMode;
using gain_opt::ChainSpec;
using gain_opt::Evaluation;
using gain_opt::OptimizerSettings;
using gain_opt::PoleParameterization;

/// J = z0ᵀ P z0 for the chain with these poles (Lyapunov solve by Kronecker products).
double chain_cost(const gain_opt::ChainPoles& poles, double rho) {
  const Eigen::VectorXd K = qsf::chain_gains(poles);
  const Eigen::MatrixXd A = qsf::closed_loop_matrix({K});
  const int n = static_cast<int>(A.rows());
  Eigen::MatrixXd Q = Eigen::MatrixXd::Zero(n, n);
  Q(0, 0) = 1.0;
  Q += rho * K * K.transpose();
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(n, n);
  Eigen::MatrixXd L(n * n, n * n);
  // vec(AᵀP + PA) = (I ⊗ Aᵀ + Aᵀ ⊗ I) vec(P) for column-major vec.
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) L.block(i * n, j * n, n, n) = I(i, j) * A.transpose() + A(j, i) * I;
  const Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(Q.data(), n * n);
  const Eigen::VectorXd p = L.colPivHouseholderQr().solve(-q);
  const Eigen::MatrixXd P = Eigen::Map<const Eigen::MatrixXd>(p.data(), n, n);
  Eigen::VectorXd z0 = Eigen::VectorXd::Zero(n);
  z0(0) = 1.0;
  return z0.dot(P * z0);
}

PoleParameterization complex_chain() {
  ChainSpec c;
  c.mode = ChainMode::complex;
  c.lambda_min = 0.1;
  c.lambda_max = 10.0;
  c.zeta_min = 0.2;
  c.zeta_max = 1.0;
  return PoleParameterization({2}, {c});
}

TEST(GainOptOptimizer, LyapunovCostMatchesTheClosedForm) {
  for (double w : {0.5, 2.0, 3.0})
    for (double z : {0.3, 0.7071, 1.0}) {
      const double im = w * std::sqrt(1 - z * z);
      const double J = chain_cost({{-z * w, im}, {-z * w, -im}}, 1.0 / 16);
      EXPECT_NEAR(J, (1 + 4 * z * z) / (4 * z * w) + w * w * w / (16 * 4 * z), 1e-9) << w << " " << z;
    }
}

class AnalyticOptimum : public ::testing::TestWithParam<const char*> {};

TEST_P(AnalyticOptimum, ReachesOmega2Zeta0707) {
  const auto param = complex_chain();
  const gain_opt::EvalFn f = [&](const std::vector<double>& u) {
    Evaluation e;
    e.objective = chain_cost(param.poles(u)[0], 1.0 / 16);
    return e;
  };
  OptimizerSettings s;
  s.algorithm = GetParam();
  s.max_evals = 400;
  s.seed = 3;
  s.xtol_abs = 1e-8;
  const auto r = gain_opt::minimize(f, param.dimension(), 0, s);
  ASSERT_TRUE(r.feasible);
  const auto v = param.values(r.u);
  // J is flat at the optimum (quadratic): 1e-5 in J is ~3e-3 in the arguments.
  EXPECT_NEAR(v[0], 2.0, 1e-2) << s.algorithm;
  EXPECT_NEAR(v[1], 1.0 / std::sqrt(2.0), 5e-3) << s.algorithm;
  EXPECT_NEAR(r.best.objective, 1.0 / std::sqrt(2.0), 1e-5) << s.algorithm;
  EXPECT_LE(static_cast<int>(r.history.size()), s.max_evals);
}

INSTANTIATE_TEST_SUITE_P(Algorithms, AnalyticOptimum,
                         ::testing::Values("isres+cobyla", "direct+cobyla", "direct+bobyqa", "cobyla", "crs+sbplx",
                                           "GN_ISRES+LN_NELDERMEAD"));

TEST(GainOptOptimizer, RepeatedPoleOptimumInOneDimension) {
  ChainSpec c;
  c.lambda_min = 0.1;
  c.lambda_max = 10;
  const PoleParameterization param({2}, {c});
  const gain_opt::EvalFn f = [&](const std::vector<double>& u) {
    return Evaluation{chain_cost(param.poles(u)[0], 5.0 / 48), {}, true, ""};
  };
  OptimizerSettings s;
  s.algorithm = "direct+cobyla";
  s.max_evals = 200;
  s.xtol_abs = 1e-9;
  const auto r = gain_opt::minimize(f, 1, 0, s);
  EXPECT_NEAR(param.values(r.u)[0], 2.0, 1e-4);
  EXPECT_NEAR(r.best.objective, 5.0 / 8 + (5.0 / 48) * 2.0, 1e-9);  // 5/(4·2) + ρ·8/4
}

class ConstrainedOptimum : public ::testing::TestWithParam<const char*> {};

TEST_P(ConstrainedOptimum, ActiveConstraintOnOmega) {
  // Pure ISE (1 + 4ζ²)/(4ζω) decreases in ω; with ω ≤ 1.5 the optimum is ω = 1.5, ζ = 1/2, J = 2/3.
  const auto param = complex_chain();
  const gain_opt::EvalFn f = [&](const std::vector<double>& u) {
    Evaluation e;
    e.objective = chain_cost(param.poles(u)[0], 0.0);
    e.constraints = {param.values(u)[0] / 1.5 - 1.0};
    return e;
  };
  OptimizerSettings s;
  s.algorithm = GetParam();
  s.max_evals = 500;
  s.seed = 11;
  s.xtol_abs = 1e-9;
  const auto r = gain_opt::minimize(f, param.dimension(), 1, s);
  ASSERT_TRUE(r.feasible) << s.algorithm;
  const auto v = param.values(r.u);
  EXPECT_LE(v[0], 1.5) << s.algorithm;
  EXPECT_NEAR(v[0], 1.5, 2e-3) << s.algorithm;
  EXPECT_NEAR(v[1], 0.5, 5e-3) << s.algorithm;
  EXPECT_NEAR(r.best.objective, 2.0 / 3.0, 2e-3) << s.algorithm;
}

INSTANTIATE_TEST_SUITE_P(Algorithms, ConstrainedOptimum,
                         ::testing::Values("isres+cobyla", "direct+cobyla", "direct+bobyqa", "cobyla"));

TEST(GainOptOptimizer, FailuresAreRecordedNotFatal) {
  // Part of the box fails in every way a simulation can: throws, says ok = false, returns NaN.
  const auto param = complex_chain();
  int calls = 0;
  const gain_opt::EvalFn f = [&](const std::vector<double>& u) {
    ++calls;
    const auto v = param.values(u);
    if (v[0] > 5.0) throw std::runtime_error("integration failed");
    Evaluation e;
    e.constraints = {0.0};
    if (v[1] < 0.3) {
      e.ok = false;
      e.note = "QSF not evaluable";
      return e;
    }
    e.objective = v[0] < 0.2 ? std::nan("") : chain_cost(param.poles(u)[0], 1.0 / 16);
    return e;
  };
  OptimizerSettings s;
  s.algorithm = "isres+cobyla";
  s.max_evals = 300;
  s.xtol_abs = 1e-8;
  gain_opt::OptimizerResult r;
  ASSERT_NO_THROW(r = gain_opt::minimize(f, param.dimension(), 1, s));
  EXPECT_EQ(calls, static_cast<int>(r.history.size()));
  int failed = 0;
  for (const auto& h : r.history)
    if (!h.eval.ok) {
      ++failed;
      EXPECT_FALSE(h.feasible);
      EXPECT_GE(h.eval.objective, s.failure_objective);
      EXPECT_GE(h.eval.constraints.at(0), s.failure_constraint);
    }
  EXPECT_GT(failed, 0);
  ASSERT_TRUE(r.feasible);
  EXPECT_NEAR(param.values(r.u)[0], 2.0, 1e-2);
  EXPECT_NEAR(r.best.objective, 1.0 / std::sqrt(2.0), 1e-4);
}

TEST(GainOptOptimizer, NoFeasiblePointGivesTheLeastViolation) {
  const gain_opt::EvalFn f = [](const std::vector<double>& u) {
    return Evaluation{u[0], {0.5 + (u[0] - 0.3) * (u[0] - 0.3)}, true, ""};
  };
  OptimizerSettings s;
  s.algorithm = "direct+cobyla";
  s.max_evals = 80;
  const auto r = gain_opt::minimize(f, 1, 1, s);
  EXPECT_FALSE(r.feasible);
  EXPECT_NEAR(r.u[0], 0.3, 1e-2);
}

TEST(GainOptOptimizer, SameSeedSameHistory) {
  const auto param = complex_chain();
  const gain_opt::EvalFn f = [&](const std::vector<double>& u) {
    return Evaluation{chain_cost(param.poles(u)[0], 1.0 / 16), {param.values(u)[0] - 3.0}, true, ""};
  };
  OptimizerSettings s;
  s.algorithm = "isres+cobyla";
  s.max_evals = 120;
  s.seed = 42;
  const auto a = gain_opt::minimize(f, 2, 1, s), b = gain_opt::minimize(f, 2, 1, s);
  ASSERT_EQ(a.history.size(), b.history.size());
  for (std::size_t i = 0; i < a.history.size(); ++i) EXPECT_EQ(a.history[i].u, b.history[i].u) << i;
  EXPECT_EQ(a.u, b.u);
  s.seed = 43;
  const auto c = gain_opt::minimize(f, 2, 1, s);
  bool differs = c.history.size() != a.history.size();
  for (std::size_t i = 0; !differs && i < a.history.size(); ++i) differs = a.history[i].u != c.history[i].u;
  EXPECT_TRUE(differs) << "a different seed should explore differently";
}

TEST(GainOptOptimizer, BudgetIsRespectedAndStartComesFirst) {
  const gain_opt::EvalFn f = [](const std::vector<double>& u) { return Evaluation{(u[0] - 0.2) * (u[0] - 0.2), {}, true, ""}; };
  OptimizerSettings s;
  s.algorithm = "isres+cobyla";
  s.max_evals = 17;
  s.x0 = {0.9};
  const auto r = gain_opt::minimize(f, 1, 0, s);
  EXPECT_EQ(r.history.size(), 17u);
  EXPECT_EQ(r.history[0].u, std::vector<double>{0.9});
  EXPECT_EQ(r.history[0].stage, "start");
}

TEST(GainOptOptimizer, AlgorithmStrings) {
  EXPECT_EQ(gain_opt::parse_algorithm("GN_ISRES+LN_COBYLA").global, "isres");
  EXPECT_EQ(gain_opt::parse_algorithm("GN_ISRES+LN_COBYLA").local, "cobyla");
  EXPECT_EQ(gain_opt::parse_algorithm("bobyqa").global, "");
  EXPECT_EQ(gain_opt::parse_algorithm("direct").local, "");
  EXPECT_EQ(gain_opt::parse_algorithm("none+sbplx").local, "sbplx");
  try {
    gain_opt::parse_algorithm("isres+lbfgs");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("lbfgs"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("cobyla"), std::string::npos);
  }
  EXPECT_THROW(gain_opt::parse_algorithm("none+none"), std::invalid_argument);
}

}  // namespace
