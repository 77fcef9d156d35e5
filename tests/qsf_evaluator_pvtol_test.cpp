// The QSF of the PVTOL with coupling (models/pvtol.hpp) against a closed form derived by hand.
//
// With c = cos θ, s = sin θ, w = θ̇, e_i = y_i − y_d,i, chain gains K_i (v = y_d^(r) + Σ K_i,k e^(k)):
//   y2 (independent, order 2):  a := ÿ2 = y_d2'' + K2,0 e2 + K2,1 ė2,   u1 = ε w² + (a + g)/c
//   along the closed loop ë2 = a − y_d2'', so
//     ȧ = y_d2''' + K2,0 ė2 + K2,1 ë2,   ä = y_d2'''' + K2,0 ë2 + K2,1 (ȧ − y_d2''')
//   y1 (dependent, order 4): ẏ1 = ẋ − ε c w, ÿ1 = −(a + g) s/c, y1''' = −ȧ s/c − (a + g) w/c²,
//     y1'''' = −ä s/c − 2 ȧ w/c² − (a + g)(u2/c² + 2 w² s/c³) = b := y_d1'''' + Σ K1,k e1^(k)
//   ⇒ u2 = −c² (b + ä s/c + 2 ȧ w/c²)/(a + g) − 2 w² s/c.
// The structure test confirms the paper derivation: r⟨0⟩ = [2, 2], rank D⟨0⟩ = 1, independent
// output y2 with pivot u1, orders [4, 2], full linearization. A planted error (the coupling's sign
// in the model the closed form assumes) must make the comparison fail.
#include "models/pvtol.hpp"
#include "qsf/evaluator.hpp"
#include "qsf/gains.hpp"
#include "qsf/qsfa.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <algorithm>
#include <cstdio>
#include <random>
#include <vector>

namespace {

using models::Pvtol;
using Eval = qsf::QsfEvaluator<Pvtol, 4>;
using X = models::Vec<double, 6>;

struct ClosedForm {
  Eigen::Vector2d u;
  Eigen::Matrix<double, 6, 1> z;  ///< [e1, ė1, ë1, e1''', e2, ė2]
};

ClosedForm closed_form(const Pvtol& p, const X& x, const Eval::RefDerivs& yd, const Eigen::VectorXd& K1,
                       const Eigen::VectorXd& K2) {
  const double s = std::sin(x(2)), c = std::cos(x(2)), w = x(5), g = p.g, eps = p.eps;
  const double e2 = x(1) + eps * c - yd(1, 0), e2d = x(4) - eps * s * w - yd(1, 1);
  const double a = yd(1, 2) + K2(0) * e2 + K2(1) * e2d;
  const double e2dd = a - yd(1, 2);
  const double ad = yd(1, 3) + K2(0) * e2d + K2(1) * e2dd;
  const double add = yd(1, 4) + K2(0) * e2dd + K2(1) * (ad - yd(1, 3));
  const double y1 = x(0) - eps * s, y1d = x(3) - eps * c * w, y1dd = -(a + g) * s / c;
  const double y1ddd = -ad * s / c - (a + g) * w / (c * c);
  ClosedForm r;
  r.z << y1 - yd(0, 0), y1d - yd(0, 1), y1dd - yd(0, 2), y1ddd - yd(0, 3), e2, e2d;
  const double b = yd(0, 4) + K1(0) * r.z(0) + K1(1) * r.z(1) + K1(2) * r.z(2) + K1(3) * r.z(3);
  r.u(0) = eps * w * w + (a + g) / c;
  r.u(1) = -c * c * (b + add * s / c + 2 * ad * w / (c * c)) / (a + g) - 2 * w * w * s / c;
  return r;
}

std::vector<Eigen::VectorXd> gains() {
  return {qsf::chain_gains({{-1.0, 0.0}, {-1.3, 0.0}, {-1.1, 0.6}, {-1.1, -0.6}}), qsf::chain_gains({{-2.0, 0.0}, {-2.5, 0.0}})};
}

TEST(QsfEvaluatorPvtol, StructureAsDerivedOnPaper) {
  const qsf::Structure S = qsf::analyze(Pvtol{});
  ASSERT_TRUE(S.supported) << S.diagnostic;
  EXPECT_EQ(S.r0, (std::vector<int>{2, 2}));
  EXPECT_EQ(S.s0, 1);
  EXPECT_EQ(S.independent, (std::vector<int>{1}));
  EXPECT_EQ(S.pivot_inputs, (std::vector<int>{0}));
  EXPECT_EQ(S.orders, (std::vector<int>{4, 2}));
  EXPECT_TRUE(S.full_linearization);
}

TEST(QsfEvaluatorPvtol, MatchesHandDerivedClosedForm) {
  const Pvtol p{};
  const qsf::Structure S = qsf::analyze(p);
  const auto K = gains();
  const Eval ev(p, S, K);
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> pos(-3, 3), ang(-1.0, 1.0), vel(-1.5, 1.5), ref(-1, 1);
  double worst_u = 0, worst_z = 0, planted_min = 1e300;
  std::vector<double> errs;
  int n = 0;
  Pvtol planted = p;  // the closed form with the coupling's sign flipped (not a valid model: no validation)
  planted.eps = -p.eps;
  for (int k = 0; k < 10000; ++k) {
    X x;
    x << pos(rng), pos(rng), ang(rng), vel(rng), vel(rng), vel(rng);
    Eval::RefDerivs yd = Eval::RefDerivs::Zero();
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 5; ++j) yd(i, j) = ref(rng) * (j == 0 ? 3.0 : 1.0);
    Eval::Result out;
    ev.evaluate(x, yd, out);
    const ClosedForm cf = closed_form(p, x, yd, K[0], K[1]);
    const double su = std::max(1.0, cf.u.cwiseAbs().maxCoeff());
    errs.push_back((out.u - cf.u).cwiseAbs().maxCoeff() / su);
    worst_u = std::max(worst_u, errs.back());
    worst_z = std::max(worst_z, (out.z.head<6>() - cf.z).cwiseAbs().maxCoeff() / std::max(1.0, cf.z.cwiseAbs().maxCoeff()));
    const ClosedForm wrong = closed_form(planted, x, yd, K[0], K[1]);
    planted_min = std::min(planted_min, (out.u - wrong.u).cwiseAbs().maxCoeff() / su);
    ++n;
  }
  std::nth_element(errs.begin(), errs.begin() + static_cast<long>(errs.size() / 2), errs.end());
  const double median_u = errs[errs.size() / 2];
  RecordProperty("worst_rel_u", std::to_string(worst_u));
  std::printf("[pvtol] %d states: rel u median %.2e worst %.2e, z worst %.2e; planted eps sign error >= %.2e\n", n,
              median_u, worst_u, worst_z, planted_min);
  // Median at rounding level (8e-16 on this seed); the worst of 10⁴ states is 3.6e-12 (both
  // formulas divide by cos² θ and (ÿ2 + g); the bound leaves a factor 3 of room).
  EXPECT_LT(median_u, 1e-14);
  EXPECT_LT(worst_u, 1e-11);
  EXPECT_LT(worst_z, 1e-12);
  EXPECT_GT(planted_min, 1e-4);
}

}  // namespace
