// The QSF evaluator for every input count a user's model may have: m = 1 … 6 inputs, n up to 20
// states, compiled with the project's flags (-O3 -Wall -Wextra -Werror). A model with m = 3 once
// tripped GCC 12's -Wmaybe-uninitialized inside the fixed-size SVD of D°: this file is the test
// that no input count can break a user's build, and that the evaluator is exact at each size.
//
// The models are M coupled chains of R integrators with state-dependent input gains,
//   x_{i,k}' = x_{i,k+1} (k < R−1),   x_{i,R−1}' = sin(x_{i+1,0}) + (2 + cos x_{i,0}) u_i + 0.3 sin(x_{i,1}) u_{i+1},
//   y_i = x_{i,0},
// statically feedback linearizable (D° diagonally dominant). The defining property of the QSF
// is checked at random states: with u applied, y_i^(R) = y_d,i^(R) + Σ_k g_ik (y_i^(k) − y_d,i^(k)).
#include "qsf/evaluator.hpp"
#include "qsf/qsfa.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <random>
#include <string>
#include <vector>

namespace {

template <int M, int R>
struct CoupledChains {
  static constexpr int n = M * R;
  static constexpr int m = M;
  static constexpr const char* name = "chains";
  static constexpr int at(int i, int k) { return i * R + k; }

  template <typename T>
  models::Vec<T, n> f(const models::Vec<T, n>& x) const {
    using std::sin;
    models::Vec<T, n> dx;
    for (int i = 0; i < M; ++i) {
      for (int k = 0; k + 1 < R; ++k) dx(at(i, k)) = x(at(i, k + 1));
      dx(at(i, R - 1)) = sin(x(at((i + 1) % M, 0)));
    }
    return dx;
  }
  template <typename T>
  models::Mat<T, n, m> G(const models::Vec<T, n>& x) const {
    using std::cos;
    using std::sin;
    models::Mat<T, n, m> g = models::Mat<T, n, m>::Constant(T(0.0));
    for (int i = 0; i < M; ++i) {
      g(at(i, R - 1), i) = 2.0 + cos(x(at(i, 0)));
      if (M > 1) g(at(i, R - 1), (i + 1) % M) = 0.3 * sin(x(at(i, R > 1 ? 1 : 0)));
    }
    return g;
  }
  template <typename T>
  models::Vec<T, m> h(const models::Vec<T, n>& x) const {
    models::Vec<T, m> y;
    for (int i = 0; i < M; ++i) y(i) = x(at(i, 0));
    return y;
  }
  std::optional<std::string> chart_violation(const models::Vec<double, n>&) const { return std::nullopt; }
  models::Vec<double, n> nominal_state() const { return models::Vec<double, n>::Zero(); }
};

/// Largest |y^(R) − (y_d^(R) + Σ g_k e^(k))| over the outputs and 20 random states.
/// `planted` scales the gains the property is checked with (1: the evaluator's own).
template <int M, int R>
double worst_defining_property_error(double planted = 1.0) {
  using Model = CoupledChains<M, R>;
  constexpr int N = R + 1;
  const Model model;
  const qsf::Structure S = qsf::analyze(model);
  EXPECT_TRUE(S.supported) << S.diagnostic;
  std::vector<Eigen::VectorXd> gains;
  for (int i = 0; i < M; ++i) gains.push_back(Eigen::VectorXd::LinSpaced(R, -1.0 - i, -2.0 - i));
  const qsf::QsfEvaluator<Model, N> ev(model, S, gains);
  std::mt19937_64 rng(static_cast<unsigned>(M * 100 + R));
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  double worst = 0;
  for (int trial = 0; trial < 20; ++trial) {
    models::Vec<double, Model::n> x;
    for (int j = 0; j < Model::n; ++j) x(j) = U(rng);
    typename qsf::QsfEvaluator<Model, N>::RefDerivs yd;
    for (int i = 0; i < yd.rows(); ++i)
      for (int k = 0; k < yd.cols(); ++k) yd(i, k) = U(rng);
    typename qsf::QsfEvaluator<Model, N>::Result r;
    ev.evaluate(x, yd, r);
    const models::Vec<double, Model::n> dx = model.f(x) + model.G(x) * r.u;
    for (int i = 0; i < M; ++i) {
      double v = yd(i, R);
      for (int k = 0; k < R; ++k) v += planted * gains[static_cast<std::size_t>(i)](k) * (x(Model::at(i, k)) - yd(i, k));
      worst = std::max(worst, std::abs(dx(Model::at(i, R - 1)) - v));
    }
  }
  return worst;
}

TEST(QsfEvaluatorSizes, EveryInputCountIsExact) {
  const std::vector<std::pair<std::string, double>> errors = {
      {"m=1 n=3", worst_defining_property_error<1, 3>()},  {"m=2 n=6", worst_defining_property_error<2, 3>()},
      {"m=3 n=9", worst_defining_property_error<3, 3>()},  {"m=3 n=18", worst_defining_property_error<3, 6>()},
      {"m=4 n=12", worst_defining_property_error<4, 3>()}, {"m=5 n=20", worst_defining_property_error<5, 4>()},
      {"m=6 n=18", worst_defining_property_error<6, 3>()},
  };
  for (const auto& [size, err] : errors) {
    std::printf("%-9s max |y^(R) - v| = %.3g\n", size.c_str(), err);
    EXPECT_LT(err, 1e-10) << size;
  }
}

// The check can fail: against gains 1 % off the evaluator's, the same states give O(1e-2).
TEST(QsfEvaluatorSizes, PlantedGainErrorIsSeen) {
  const double err = worst_defining_property_error<3, 3>(1.01);
  std::printf("m=3 n=9 checked with gains 1 %% off: %.3g\n", err);
  EXPECT_GT(err, 1e-3);
}

}  // namespace
