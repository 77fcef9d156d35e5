// tests/qsf_structure_test.cpp — the QSFA structure analysis (qsf/qsfa.hpp) on the shipped
// systems and on small hand-made models whose structure is known by inspection.
//
// Expected results (thesis ch. 5, 6; docs/MODEL-NOTES.md):
//   car, y = [y1, y2]:          r<0> = [1,1], s(0) = 1, r<1> = [2], orders [1,3]  (Σ = 4 = n)
//   SLS, y = [P, ψ] (centre):   r<0> = [2,2,2,2], s(0) = 2, r<1> = [4,4], orders [6,6,2,2] (Σ = 16)
//   SLS, y = [p_L, ψ], m_C > 0: orders [4,4,2,2], zero dynamics of dimension 4
//   SLS, y = [p_L, ψ], m_C = 0: p_L is the centre of oscillation, orders [6,6,2,2]
// and for the toy models below: a structurally zero row of D<0> and a rank-deficient D<1> are
// both reported as unsupported with a diagnostic, and the evaluator refuses them.
#include "models/car.hpp"
#include "models/sls.hpp"
#include "qsf/evaluator.hpp"
#include "qsf/qsfa.hpp"

#include <gtest/gtest.h>

#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using models::KinematicCar;
using models::SlsOutput;
using models::SlungLoad;

std::string describe(const qsf::Structure& S) {
  std::ostringstream os;
  auto list = [&os](const std::vector<int>& v) {
    os << "[";
    for (std::size_t i = 0; i < v.size(); ++i) os << (i ? "," : "") << v[i];
    os << "]";
  };
  os << "r0=";
  list(S.r0);
  os << " s0=" << S.s0 << " r1=";
  list(S.r1);
  os << " orders=";
  list(S.orders);
  os << " indep=";
  list(S.independent);
  os << " pivots=";
  list(S.pivot_inputs);
  os << " diag='" << S.diagnostic << "'";
  return os.str();
}

// ---- shipped systems --------------------------------------------------------------------

TEST(QsfStructure, Car) {
  for (double l : {1.0, 2.5}) {
    const qsf::Structure S = qsf::analyze(KinematicCar(l));
    SCOPED_TRACE("l = " + std::to_string(l) + ": " + describe(S));
    EXPECT_EQ(S.n, 4);
    EXPECT_EQ(S.m, 2);
    EXPECT_EQ(S.r0, (std::vector<int>{1, 1}));
    EXPECT_EQ(S.s0, 1);
    EXPECT_EQ(S.r1, (std::vector<int>{2}));
    EXPECT_EQ(S.orders, (std::vector<int>{1, 3}));
    EXPECT_EQ(S.order_sum, 4);
    // The thesis eliminates v through y1 (at the nominal heading θ = 0, ẏ1 = v).
    EXPECT_EQ(S.independent, (std::vector<int>{0}));
    EXPECT_EQ(S.dependent, (std::vector<int>{1}));
    EXPECT_EQ(S.pivot_inputs, (std::vector<int>{0}));
    EXPECT_EQ(S.free_inputs, (std::vector<int>{1}));
    EXPECT_EQ(S.s1, 1);
    EXPECT_TRUE(S.full_linearization);
    EXPECT_EQ(S.zero_dynamics_dim, 0);
    EXPECT_TRUE(S.supported);
    EXPECT_TRUE(S.diagnostic.empty());
    EXPECT_EQ(S.steps, 2);
    EXPECT_EQ(S.error_dim(), 4);
    EXPECT_EQ(S.input_coefficients_needed(), 2);
    EXPECT_EQ(S.required_jet_order(), 3);
    // D<0> at the first generic point: [[cos θ, 0], [sin θ, 0]].
    ASSERT_EQ(S.D0.size(), 2u);
    const double th = S.generic_points.at(0).at(2);
    EXPECT_NEAR(S.D0[0][0], std::cos(th), 1e-12);
    EXPECT_NEAR(S.D0[1][0], std::sin(th), 1e-12);
    EXPECT_NEAR(S.D0[0][1], 0.0, 1e-12);
    EXPECT_NEAR(S.D0[1][1], 0.0, 1e-12);
  }
}

TEST(QsfStructure, SlsCentreOfOscillation) {
  const qsf::Structure S = qsf::analyze(SlungLoad{});
  SCOPED_TRACE(describe(S));
  EXPECT_EQ(S.n, 16);
  EXPECT_EQ(S.m, 4);
  EXPECT_EQ(S.r0, (std::vector<int>{2, 2, 2, 2}));
  EXPECT_EQ(S.s0, 2);
  EXPECT_EQ(S.r1, (std::vector<int>{4, 4}));
  EXPECT_EQ(S.orders, (std::vector<int>{6, 6, 2, 2}));
  EXPECT_EQ(S.order_sum, 16);
  EXPECT_TRUE(S.full_linearization);
  EXPECT_EQ(S.zero_dynamics_dim, 0);
  EXPECT_TRUE(S.supported);
  EXPECT_TRUE(S.diagnostic.empty());
  EXPECT_EQ(S.s1, 2);
  // ū is eliminated through P3 and τ3 through ψ (thesis ch. 6); τ1, τ2 stay free.
  EXPECT_EQ(S.independent, (std::vector<int>{2, 3}));
  EXPECT_EQ(S.dependent, (std::vector<int>{0, 1}));
  EXPECT_EQ(S.pivot_inputs, (std::vector<int>{0, 3}));
  EXPECT_EQ(S.free_inputs, (std::vector<int>{1, 2}));
  EXPECT_EQ(S.required_jet_order(), 6);
}

TEST(QsfStructure, SlsLoadPointWithMassiveRod) {
  const SlungLoad sls = SlungLoad{}.with_output(SlsOutput::load);
  ASSERT_GT(sls.m_C, 0.0);
  const qsf::Structure S = qsf::analyze(sls);
  SCOPED_TRACE(describe(S));
  EXPECT_EQ(S.r0, (std::vector<int>{2, 2, 2, 2}));
  EXPECT_EQ(S.s0, 2);
  EXPECT_EQ(S.r1, (std::vector<int>{2, 2}));
  EXPECT_EQ(S.orders, (std::vector<int>{4, 4, 2, 2}));
  EXPECT_EQ(S.order_sum, 12);
  EXPECT_FALSE(S.full_linearization);
  EXPECT_EQ(S.zero_dynamics_dim, 4);
  EXPECT_TRUE(S.supported);  // an input–output linearization with 4-dimensional zero dynamics
}

TEST(QsfStructure, SlsLoadPointWithMasslessRod) {
  const SlungLoad sls = SlungLoad{}.with_param("m_C", 0.0).with_output(SlsOutput::load);
  const qsf::Structure S = qsf::analyze(sls);
  SCOPED_TRACE(describe(S));
  EXPECT_EQ(S.r0, (std::vector<int>{2, 2, 2, 2}));
  EXPECT_EQ(S.s0, 2);
  EXPECT_EQ(S.r1, (std::vector<int>{4, 4}));
  EXPECT_EQ(S.orders, (std::vector<int>{6, 6, 2, 2}));
  EXPECT_TRUE(S.full_linearization);
  EXPECT_EQ(S.zero_dynamics_dim, 0);
  EXPECT_TRUE(S.supported);
  // With m_C = 0 the centre output coincides with the load point: same structure.
  const qsf::Structure Sc = qsf::analyze(sls.with_output(SlsOutput::centre));
  EXPECT_EQ(Sc.orders, S.orders);
}

TEST(QsfStructure, AgreesAcrossSeedsAndPointCounts) {
  // The result must not depend on the random generic points.
  for (unsigned seed : {1u, 7u, 12345u}) {
    qsf::AnalysisOptions opt;
    opt.seed = seed;
    opt.generic_points = 6;
    const qsf::Structure S = qsf::analyze(SlungLoad{}, opt);
    EXPECT_EQ(S.orders, (std::vector<int>{6, 6, 2, 2})) << "seed " << seed << ": " << describe(S);
    const qsf::Structure C = qsf::analyze(KinematicCar(2.5), opt);
    EXPECT_EQ(C.orders, (std::vector<int>{1, 3})) << "seed " << seed << ": " << describe(C);
  }
}

// ---- toy models -------------------------------------------------------------------------
// Each follows models/model_base.hpp: n, m, name, templated f, G, h, chart_violation, nominal_state.

/// ẋ1 = u1, ẋ2 = u2, ẋ3 = −x3;  y = [x1, x3]. The second output is unreachable from the input:
/// its row of D<0> is structurally zero at every derivative order.
struct UnreachableOutput {
  static constexpr int n = 3;
  static constexpr int m = 2;
  static constexpr const char* name = "unreachable";
  template <typename T>
  models::Vec<T, n> f(const models::Vec<T, n>& x) const {
    models::Vec<T, n> d = models::Vec<T, n>::Constant(T(0.0));
    d(2) = -x(2);
    return d;
  }
  template <typename T>
  models::Mat<T, n, m> G(const models::Vec<T, n>&) const {
    models::Mat<T, n, m> g = models::Mat<T, n, m>::Constant(T(0.0));
    g(0, 0) = T(1.0);
    g(1, 1) = T(1.0);
    return g;
  }
  template <typename T>
  models::Vec<T, m> h(const models::Vec<T, n>& x) const {
    return models::Vec<T, m>(x(0), x(2));
  }
  std::optional<std::string> chart_violation(const models::Vec<double, n>&) const { return std::nullopt; }
  models::Vec<double, n> nominal_state() const { return models::Vec<double, n>::Zero(); }
};

/// An output that is a constant: y = [x1, 1].
struct ConstantOutput {
  static constexpr int n = 2;
  static constexpr int m = 2;
  static constexpr const char* name = "constant";
  template <typename T>
  models::Vec<T, n> f(const models::Vec<T, n>&) const {
    return models::Vec<T, n>::Constant(T(0.0));
  }
  template <typename T>
  models::Mat<T, n, m> G(const models::Vec<T, n>&) const {
    return models::Mat<T, n, m>::Identity();
  }
  template <typename T>
  models::Vec<T, m> h(const models::Vec<T, n>& x) const {
    return models::Vec<T, m>(x(0), T(1.0));
  }
  std::optional<std::string> chart_violation(const models::Vec<double, n>&) const { return std::nullopt; }
  models::Vec<double, n> nominal_state() const { return models::Vec<double, n>::Zero(); }
};

/// Rank-deficient D<1>:  ẋ1 = u1, ẋ2 = x4 u1, ẋ3 = x5 u1, ẋ4 = ẋ5 = u2 + u3;  y = [x1, x2, x3].
/// D<0> = [[1,0,0],[x4,0,0],[x5,0,0]] has rank 1 (y1 eliminates u1 = v1), and then
/// ÿ2 = (u2 + u3) v1 + x4 v̇1, ÿ3 = (u2 + u3) v1 + x5 v̇1, so D<1> = v1·[[1,1],[1,1]] has rank 1:
/// a second elimination step would be needed.
struct RankDeficientD1 {
  static constexpr int n = 5;
  static constexpr int m = 3;
  static constexpr const char* name = "rank_deficient_d1";
  template <typename T>
  models::Vec<T, n> f(const models::Vec<T, n>&) const {
    return models::Vec<T, n>::Constant(T(0.0));
  }
  template <typename T>
  models::Mat<T, n, m> G(const models::Vec<T, n>& x) const {
    models::Mat<T, n, m> g = models::Mat<T, n, m>::Constant(T(0.0));
    g(0, 0) = T(1.0);
    g(1, 0) = x(3);
    g(2, 0) = x(4);
    g(3, 1) = T(1.0);
    g(3, 2) = T(1.0);
    g(4, 1) = T(1.0);
    g(4, 2) = T(1.0);
    return g;
  }
  template <typename T>
  models::Vec<T, m> h(const models::Vec<T, n>& x) const {
    return models::Vec<T, m>(x(0), x(1), x(2));
  }
  std::optional<std::string> chart_violation(const models::Vec<double, n>&) const { return std::nullopt; }
  models::Vec<double, n> nominal_state() const { return models::Vec<double, n>::Zero(); }
};

/// Static feedback linearizable (D<0> regular) with drift: a double and a single integrator,
/// ẍ1 = sin x3 + (2 + cos x1) u1, ẋ3 = u2 + x1 u1;  y = [x1, x3]. Orders = r<0> = [2, 1].
struct StaticLinearizable {
  static constexpr int n = 3;
  static constexpr int m = 2;
  static constexpr const char* name = "static";
  template <typename T>
  models::Vec<T, n> f(const models::Vec<T, n>& x) const {
    using std::sin;
    return models::Vec<T, n>(x(1), sin(x(2)), T(0.0));
  }
  template <typename T>
  models::Mat<T, n, m> G(const models::Vec<T, n>& x) const {
    using std::cos;
    models::Mat<T, n, m> g = models::Mat<T, n, m>::Constant(T(0.0));
    g(1, 0) = 2.0 + cos(x(0));
    g(2, 0) = x(0);
    g(2, 1) = T(1.0);
    return g;
  }
  template <typename T>
  models::Vec<T, m> h(const models::Vec<T, n>& x) const {
    return models::Vec<T, m>(x(0), x(2));
  }
  std::optional<std::string> chart_violation(const models::Vec<double, n>&) const { return std::nullopt; }
  models::Vec<double, n> nominal_state() const { return models::Vec<double, n>::Zero(); }
};

std::vector<Eigen::VectorXd> unit_gains(const std::vector<int>& orders) {
  std::vector<Eigen::VectorXd> g;
  for (int r : orders) g.push_back(Eigen::VectorXd::Constant(r, -1.0));
  return g;
}

TEST(QsfStructure, StructurallyZeroRowIsNotSupported) {
  {
    const qsf::Structure S = qsf::analyze(UnreachableOutput{});
    SCOPED_TRACE(describe(S));
    EXPECT_FALSE(S.supported);
    EXPECT_NE(S.diagnostic.find("output 1"), std::string::npos);
    EXPECT_NE(S.diagnostic.find("does not depend on the input"), std::string::npos);
    EXPECT_NE(S.diagnostic.find("structurally zero row"), std::string::npos);
    EXPECT_THROW((qsf::QsfEvaluator<UnreachableOutput, 4>(UnreachableOutput{}, S, unit_gains({1, 1}))),
                 std::invalid_argument);
  }
  {
    const qsf::Structure S = qsf::analyze(ConstantOutput{});
    SCOPED_TRACE(describe(S));
    EXPECT_FALSE(S.supported);
    EXPECT_NE(S.diagnostic.find("output 1"), std::string::npos);
    EXPECT_NE(S.diagnostic.find("structurally zero row"), std::string::npos);
  }
}

TEST(QsfStructure, RankDeficientD1NeedsMoreSteps) {
  const qsf::Structure S = qsf::analyze(RankDeficientD1{});
  SCOPED_TRACE(describe(S));
  EXPECT_EQ(S.r0, (std::vector<int>{1, 1, 1}));
  EXPECT_EQ(S.s0, 1);
  EXPECT_EQ(S.independent, (std::vector<int>{0}));
  EXPECT_EQ(S.pivot_inputs, (std::vector<int>{0}));
  EXPECT_EQ(S.r1, (std::vector<int>{1, 1}));
  EXPECT_EQ(S.s1, 1);
  EXPECT_FALSE(S.supported);
  EXPECT_FALSE(S.full_linearization);
  EXPECT_NE(S.diagnostic.find("D<1> has rank 1"), std::string::npos);
  EXPECT_NE(S.diagnostic.find("further elimination steps"), std::string::npos);
  // The evaluator refuses it, and says why.
  try {
    qsf::QsfEvaluator<RankDeficientD1, 4> ev(RankDeficientD1{}, S, unit_gains({1, 2, 2}));
    ADD_FAILURE() << "QsfEvaluator accepted an unsupported structure";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("not supported"), std::string::npos) << e.what();
  }
}

TEST(QsfStructure, StaticFeedbackLinearizableToy) {
  const qsf::Structure S = qsf::analyze(StaticLinearizable{});
  SCOPED_TRACE(describe(S));
  EXPECT_EQ(S.r0, (std::vector<int>{2, 1}));
  EXPECT_EQ(S.s0, 2);
  EXPECT_TRUE(S.dependent.empty());
  EXPECT_TRUE(S.r1.empty());
  EXPECT_EQ(S.orders, (std::vector<int>{2, 1}));
  EXPECT_TRUE(S.full_linearization);
  EXPECT_TRUE(S.supported);
  // D<0> = [[2 + cos x1, 0], [x1, 1]] at the first generic point.
  const auto& x = S.generic_points.at(0);
  EXPECT_NEAR(S.D0[0][0], 2.0 + std::cos(x[0]), 1e-12);
  EXPECT_NEAR(S.D0[0][1], 0.0, 1e-12);
  EXPECT_NEAR(S.D0[1][0], x[0], 1e-12);
  EXPECT_NEAR(S.D0[1][1], 1.0, 1e-12);
}

TEST(QsfStructure, EvaluatorRejectsMismatchedGainsAndOrders) {
  const KinematicCar car(1.0);
  const qsf::Structure S = qsf::analyze(car);
  EXPECT_NO_THROW((qsf::QsfEvaluator<KinematicCar, 3>(car, S, unit_gains({1, 3}))));
  EXPECT_THROW((qsf::QsfEvaluator<KinematicCar, 3>(car, S, unit_gains({1, 2}))), std::invalid_argument);
  EXPECT_THROW((qsf::QsfEvaluator<KinematicCar, 3>(car, S, unit_gains({1}))), std::invalid_argument);
  EXPECT_THROW((qsf::QsfEvaluator<KinematicCar, 2>(car, S, unit_gains({1, 3}))), std::invalid_argument);  // jets too short
}

}  // namespace
