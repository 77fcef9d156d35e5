// Quadrotor (models/quadrotor.hpp) against independent truths: the rotation kinematics
// Ṙ = R [ω]× of R = R3(ψ) R2(θ) R1(φ) built here from elementary rotations (the model uses
// Euler-angle rates), Newton's law for the translation, and the energy balance dE/dt = power.
#include "models/quadrotor.hpp"
#include "qsf/flow.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <random>

namespace {

using models::Quadrotor;
using X = models::Vec<double, 12>;
using U = models::Vec<double, 4>;

X random_state(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> pos(-5, 5), ang(-1.2, 1.2), yaw(-3.1, 3.1), vel(-2, 2);
  X x;
  for (int i = 0; i < 3; ++i) x(i) = pos(rng);
  x(3) = ang(rng), x(4) = ang(rng), x(5) = yaw(rng);
  for (int i = 6; i < 12; ++i) x(i) = vel(rng);
  return x;
}

template <typename T>
Eigen::Matrix<T, 3, 3> rotation(const T& phi, const T& theta, const T& psi) {
  using std::cos, std::sin;
  Eigen::Matrix<T, 3, 3> R1, R2, R3;
  R1 << T(1.0), T(0.0), T(0.0), T(0.0), cos(phi), -sin(phi), T(0.0), sin(phi), cos(phi);
  R2 << cos(theta), T(0.0), sin(theta), T(0.0), T(1.0), T(0.0), -sin(theta), T(0.0), cos(theta);
  R3 << cos(psi), -sin(psi), T(0.0), sin(psi), cos(psi), T(0.0), T(0.0), T(0.0), T(1.0);
  return R3 * R2 * R1;
}

TEST(QuadrotorModel, EulerRatesGiveBodyRateKinematics) {
  std::mt19937_64 rng(11);
  const Quadrotor q{};
  double worst = 0;
  for (int k = 0; k < 500; ++k) {
    const X x = random_state(rng);
    // η(t) to first order along the flow; Ṙ from the jets must equal R [ω]×.
    typename qsf::FlowTypes<Quadrotor, 1>::XJ XJ;
    qsf::constant_input_flow<Quadrotor, 1>(q, x, U::Zero(), 1, XJ);
    const auto RJ = rotation(XJ(3), XJ(4), XJ(5));
    const Eigen::Matrix3d R = rotation(x(3), x(4), x(5));
    Eigen::Matrix3d Rdot;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) Rdot(i, j) = RJ(i, j).derivative(1);
    Eigen::Matrix3d W;
    W << 0, -x(11), x(10), x(11), 0, -x(9), -x(10), x(9), 0;
    worst = std::max(worst, (Rdot - R * W).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 1e-12);
}

TEST(QuadrotorModel, NewtonAndEulerEquations) {
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> thrust(0, 30), torque(-1, 1);
  const Quadrotor q{};
  const Eigen::Vector3d J(q.J1, q.J2, q.J3);
  double worst = 0;
  for (int k = 0; k < 500; ++k) {
    const X x = random_state(rng);
    const U u(thrust(rng), torque(rng), torque(rng), torque(rng));
    const X dx = models::rhs(q, x, u);
    const Eigen::Matrix3d R = rotation(x(3), x(4), x(5));
    const Eigen::Vector3d acc = Eigen::Vector3d(0, 0, q.g) - u(0) / q.mass * R.col(2);  // m v̇ = m g n3 − ū R n3
    const Eigen::Vector3d w = x.tail<3>();
    const Eigen::Vector3d wdot = (u.tail<3>() - w.cross(J.asDiagonal() * w)).cwiseQuotient(J);  // J ω̇ = τ − ω × Jω
    worst = std::max({worst, (dx.segment<3>(0) - x.segment<3>(6)).cwiseAbs().maxCoeff(),
                      (dx.segment<3>(6) - acc).cwiseAbs().maxCoeff(), (dx.tail<3>() - wdot).cwiseAbs().maxCoeff()});
  }
  EXPECT_LT(worst, 1e-12);
}

TEST(QuadrotorModel, EnergyBalance) {
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> thrust(0, 30), torque(-1, 1);
  const Quadrotor q{};
  double worst = 0;
  for (int k = 0; k < 500; ++k) {
    const X x = random_state(rng);
    const U u(thrust(rng), torque(rng), torque(rng), torque(rng));
    typename qsf::FlowTypes<Quadrotor, 1>::XJ XJ;
    qsf::constant_input_flow<Quadrotor, 1>(q, x, u, 1, XJ);
    const double dE = q.energy(XJ).derivative(1);
    const double power = -u(0) * rotation(x(3), x(4), x(5)).col(2).dot(x.segment<3>(6)) + u.tail<3>().dot(x.tail<3>());
    worst = std::max(worst, std::abs(dE - power) / (1 + std::abs(power)));
  }
  EXPECT_LT(worst, 1e-13);
}

TEST(QuadrotorModel, HoverAndValidation) {
  const Quadrotor q{};
  EXPECT_LT(models::rhs(q, X::Zero().eval(), U(q.mass * q.g, 0, 0, 0)).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_NEAR(q.mass, 1.6, 0.0);  // Table 7.1 drone
  EXPECT_THROW((void)q.with_param("mass", 0.0), models::ParamError);
  EXPECT_THROW((void)q.with_param("m_L", 0.1), models::ParamError);
  X x = X::Zero();
  x(4) = std::acos(0.0);
  EXPECT_TRUE(q.chart_violation(x).has_value());
}

}  // namespace
