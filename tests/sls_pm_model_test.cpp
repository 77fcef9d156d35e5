// The point-mass slung load with force input (models/sls_pm.hpp) against independent truths:
//   RhsIsNewtonWithTheRodConstraint  f + G F equals the accelerations solved from Newton's law for
//                                    both masses, the rod tension T and the rod constraint, as one
//                                    6 × 6 linear system in Cartesian coordinates (p̈_Q, T and
//                                    q̈ = J [α̈, β̈] + J̇ [α̇, β̇]) — no Sherman–Morrison, no
//                                    tangent-basis identities; a planted sign error fails it
//   LoadAccelerationSeesOnlyTheTension  p̈_L = g e3 − (T/m_L) q (the load feels gravity and the rod)
//   EnergyBalance                    dE/dt = F·v_Q along ẋ = f + G F (central differences)
//   FusedRhsIsFPlusGF                the one-pass rhs (what the plant and the QSF's Taylor flows use)
//                                    equals f + G F on doubles and on Taylor jets; a planted sign in
//                                    its q_β·F projection fails it
#include "models/sls_pm.hpp"
#include "qsf/flow.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <cmath>
#include <random>

namespace {

using M = models::SlungLoadPointMass;
using X = models::Vec<double, 10>;
using U = models::Vec<double, 3>;

X random_state(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> pos(-3, 3), a(-1.2, 1.2), vel(-2, 2);
  X x;
  x << pos(rng), pos(rng), pos(rng), a(rng), a(rng), vel(rng), vel(rng), vel(rng), vel(rng), vel(rng);
  return x;
}

/// q(α, β) by finite-free derivatives: J = [∂q/∂α, ∂q/∂β] and J̇ ω by differentiating q twice
/// along (α + s α̇, β + s β̇) — central differences of the printed q only.
struct RodKinematics {
  Eigen::Vector3d q, qddot_drift;
  Eigen::Matrix<double, 3, 2> J;
};
Eigen::Vector3d q_of(double a, double b) { return {std::sin(b), -std::sin(a) * std::cos(b), std::cos(a) * std::cos(b)}; }
RodKinematics kinematics(const X& x) {
  RodKinematics k;
  const double a = x(3), b = x(4), ad = x(8), bd = x(9), h = 1e-4;
  k.q = q_of(a, b);
  k.J.col(0) = (q_of(a + h, b) - q_of(a - h, b)) / (2 * h);
  k.J.col(1) = (q_of(a, b + h) - q_of(a, b - h)) / (2 * h);
  k.qddot_drift = (q_of(a + h * ad, b + h * bd) - 2 * k.q + q_of(a - h * ad, b - h * bd)) / (h * h);
  return k;
}

/// Unknowns z = [p̈_Q (3), α̈, β̈, T]:  m_Q p̈_Q − T q = F + m_Q g e3,
///                                   m_L (p̈_Q + L (J w + c)) + T q = m_L g e3.
Eigen::Matrix<double, 6, 1> newton(const M& p, const X& x, const U& F) {
  const RodKinematics k = kinematics(x);
  Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> rhs;
  const Eigen::Vector3d e3(0, 0, 1);
  A.block<3, 3>(0, 0) = p.m_Q * Eigen::Matrix3d::Identity();
  A.block<3, 1>(0, 5) = -k.q;
  rhs.head<3>() = F + p.m_Q * p.g * e3;
  A.block<3, 3>(3, 0) = p.m_L * Eigen::Matrix3d::Identity();
  A.block<3, 2>(3, 3) = p.m_L * p.L * k.J;
  A.block<3, 1>(3, 5) = k.q;
  rhs.tail<3>() = p.m_L * p.g * e3 - p.m_L * p.L * k.qddot_drift;
  return A.fullPivLu().solve(rhs);
}

/// The model with the tension's drift term given the wrong sign (a planted defect).
struct PlantedSlsPm : M {
  template <typename T>
  models::Vec<T, 10> f(const models::Vec<T, 10>& x) const {
    auto d = M::f(x);
    d.template segment<3>(5) = -d.template segment<3>(5) + Eigen::Vector3d(0, 0, 2 * g).cast<T>();
    return d;
  }
};

/// The worst of diff(x, F) over `count` random states and forces of up to 25 N per axis.
template <typename Diff>
double worst_over_draws(std::mt19937_64& rng, int count, Diff diff) {
  std::uniform_real_distribution<double> force(-25, 25);
  double worst = 0;
  for (int k = 0; k < count; ++k) {
    const X x = random_state(rng);
    const U F(force(rng), force(rng), force(rng));
    worst = std::max(worst, diff(x, F));
  }
  return worst;
}

template <typename Model>
double worst_newton_difference(const Model& p, std::mt19937_64& rng) {
  return worst_over_draws(rng, 500, [&](const X& x, const U& F) {
    const X dx = p.f(x) + p.G(x) * F;
    const Eigen::Matrix<double, 6, 1> z = newton(p, x, F);
    EXPECT_NEAR(p.tension(x, F), z(5), 1e-5 * (1 + std::abs(z(5))));
    return std::max({(dx.segment<3>(5) - z.head<3>()).cwiseAbs().maxCoeff(), std::abs(dx(8) - z(3)), std::abs(dx(9) - z(4))});
  });
}

TEST(SlsPmModel, RhsIsNewtonWithTheRodConstraint) {
  std::mt19937_64 rng(11);
  const double worst = worst_newton_difference(M{}, rng);
  std::printf("sls_pm: f + G F against Newton + rod constraint (6x6 solve): worst %.3g over 500 states\n", worst);
  EXPECT_LT(worst, 1e-5);  // central differences of q at h = 1e-4
  M heavy;
  heavy.m_L = 1.3, heavy.L = 0.7;
  EXPECT_LT(worst_newton_difference(heavy, rng), 1e-5);
  PlantedSlsPm planted;
  const double bad = worst_over_draws(rng, 50, [&](const X& x, const U& F) {
    const X dx = planted.f(x) + planted.G(x) * F;
    return (dx.segment<3>(5) - newton(planted, x, F).head<3>()).cwiseAbs().maxCoeff();
  });
  std::printf("planted sign error in the drift: worst %.3g\n", bad);
  EXPECT_GT(bad, 1e-2);
}

TEST(SlsPmModel, LoadAccelerationSeesOnlyTheTension) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> force(-25, 25);
  const M p;
  for (int k = 0; k < 200; ++k) {
    const X x = random_state(rng);
    const U F(force(rng), force(rng), force(rng));
    typename qsf::FlowTypes<M, 2>::XJ XJ;
    qsf::constant_input_flow<M, 2>(p, x, F, 2, XJ);
    const auto y = p.h(XJ);
    const Eigen::Vector3d acc(y(0).derivative(2), y(1).derivative(2), y(2).derivative(2));
    const Eigen::Vector3d want = Eigen::Vector3d(0, 0, p.g) - p.tension(x, F) / p.m_L * q_of(x(3), x(4));
    EXPECT_LT((acc - want).cwiseAbs().maxCoeff(), 1e-10 * (1 + want.norm()));
  }
}

TEST(SlsPmModel, EnergyBalance) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> force(-25, 25);
  const M p;
  double worst = 0;
  for (int k = 0; k < 200; ++k) {
    const X x = random_state(rng);
    const U F(force(rng), force(rng), force(rng));
    const X dx = p.f(x) + p.G(x) * F;
    const double h = 1e-6, dE = (p.energy(x + h * dx) - p.energy(x - h * dx)) / (2 * h);
    worst = std::max(worst, std::abs(dE - F.dot(x.segment<3>(5))) / (1 + std::abs(dE)));
  }
  std::printf("sls_pm: dE/dt - F.v_Q worst %.3g (relative)\n", worst);
  EXPECT_LT(worst, 1e-6);
}

/// The fused rhs with c₁'s sign flipped in q_β·F (β̈ = −(cos β F1 + sin β c₁)/(m_Q L) − …).
struct PlantedFusedRhs : M {
  template <typename T>
  models::Vec<T, 10> rhs(const models::Vec<T, 10>& x, const models::Vec<T, 3>& F) const {
    using std::cos, std::sin;
    models::Vec<T, 10> dx = M::rhs(x, F);
    const T c1 = cos(x(3)) * F(2) - sin(x(3)) * F(1);
    dx(9) = dx(9) - T(2.0) * sin(x(4)) * c1 / (m_Q * L);
    return dx;
  }
};

template <typename Model>
double worst_fused_difference(const Model& p, std::mt19937_64& rng) {
  return worst_over_draws(rng, 500, [&](const X& x, const U& F) {
    const X want = p.M::f(x) + p.M::G(x) * F;
    return (models::rhs(p, x, F) - want).cwiseAbs().maxCoeff() / (1 + want.cwiseAbs().maxCoeff());
  });
}

TEST(SlsPmModel, FusedRhsIsFPlusGF) {
  std::mt19937_64 rng(21);
  const double plain = worst_fused_difference(M{}, rng);
  M heavy;
  heavy.m_L = 1.3, heavy.L = 0.7, heavy.g = 3.7;
  const double other = worst_fused_difference(heavy, rng);
  std::printf("sls_pm: fused rhs - (f + G F) worst %.3g (flown parameters), %.3g (heavy load, short rod)\n", plain, other);
  EXPECT_LT(plain, 1e-14);
  EXPECT_LT(other, 1e-14);
  // On order-3 jets (the Taylor flows): every coefficient of the fused rhs equals f + G F's.
  using J = core::Jet<double, 3>;
  std::uniform_real_distribution<double> c(-1, 1);
  double jets = 0;
  for (int k = 0; k < 100; ++k) {
    models::Vec<J, 10> xj;
    models::Vec<J, 3> Fj;
    const X x0 = random_state(rng);
    for (int i = 0; i < 10; ++i) xj(i) = J(x0(i)), xj(i).a[1] = c(rng), xj(i).a[2] = c(rng), xj(i).a[3] = c(rng);
    for (int i = 0; i < 3; ++i) Fj(i) = J(20 * c(rng)), Fj(i).a[1] = c(rng), Fj(i).a[2] = c(rng), Fj(i).a[3] = c(rng);
    const models::Vec<J, 10> want = M{}.f(xj) + M{}.G(xj) * Fj, got = models::rhs(M{}, xj, Fj);
    for (int i = 0; i < 10; ++i)
      for (int o = 0; o <= 3; ++o) jets = std::max(jets, std::abs(got(i).a[o] - want(i).a[o]) / (1 + std::abs(want(i).a[o])));
  }
  std::printf("sls_pm: fused rhs on order-3 jets, worst coefficient difference %.3g\n", jets);
  EXPECT_LT(jets, 1e-12);
  const double bad = worst_fused_difference(PlantedFusedRhs{}, rng);
  std::printf("planted sign in the fused q_beta.F: worst %.3g\n", bad);
  EXPECT_GT(bad, 1e-2);
}

}  // namespace
