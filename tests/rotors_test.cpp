// tests/rotors_test.cpp — the rotor mapping of thesis (3.17)–(3.19) and ch. 7 (models/rotors.hpp).
#include "models/rotors.hpp"
#include "models/sls.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>

namespace {

using models::RotorConfig;
using Eigen::Matrix4d;
using Eigen::Vector3d;
using Eigen::Vector4d;

// (3.19): S was chosen so that the Gazebo wrench equals the commanded one. With K_P and S
// printed to 4 significant digits the identity can only hold to their rounding: a relative
// rounding error of up to 0.5e−4/0.7071 ≈ 7e−5 (K_P) plus 0.5e−4/1.8383 ≈ 3e−5 (S), so ≈1e−4.
// Measured: the largest deviation is 8.7e−5 (the τ2 → τ2 entry, 1.8385/1.8383); tolerance 2e−4.
TEST(Rotors, EndToEndMapIsIdentityToPrintedDigits) {
  const RotorConfig rc;
  const Matrix4d E = rc.end_to_end_matrix();
  const double dev = (E - Matrix4d::Identity()).cwiseAbs().maxCoeff();
  RecordProperty("max_abs_deviation_from_identity", std::to_string(dev));
  std::printf("[rotors] max |C_T C_Ω² M K_P diag(1/S) − I| = %.3g\n", dev);
  EXPECT_LT(dev, 2e-4) << "C_T C_Ω² M K_P diag(1/S) =\n" << E;
  // It is not exact: the thesis numbers are rounded (guards against a test that passes trivially).
  EXPECT_GT(dev, 1e-6);
  // Thrust row exact: every K_P column but the first sums to zero over rotors, 5·4/20 = 1.
  EXPECT_NEAR(E(0, 0), 1.0, 1e-14);
}

TEST(Rotors, MixingMatrixIsThePrintedOne) {  // (7.1)
  const RotorConfig rc;
  Matrix4d printed;
  printed << 1, 1, 1, 1, -0.22, 0.2, 0.22, -0.2, 0.13, -0.13, 0.13, -0.13, 0.05, 0.05, -0.05, -0.05;
  EXPECT_EQ(rc.mixing_matrix(), printed);
  EXPECT_NO_THROW(rc.validate());
}

// The documented geometry (rotor positions, spin directions) reproduces M by r × F.
TEST(Rotors, MixingMatrixFollowsFromGeometry) {
  const RotorConfig rc;
  const auto r = rc.rotor_positions();
  Matrix4d M;
  for (int i = 0; i < 4; ++i) {
    const Vector3d pos(r(0, i), r(1, i), 0.0);
    const Vector3d force(0, 0, -1.0);  // unit thrust along −z_b (FRD)
    const Vector3d moment = pos.cross(force) + Vector3d(0, 0, rc.C_M * RotorConfig::yaw_sign()(i));
    M.col(i) << 1.0, moment;
  }
  EXPECT_LT((M - rc.mixing_matrix()).cwiseAbs().maxCoeff(), 1e-15) << M;
  // Rotor 1 front right, 2 rear left, 3 front left, 4 rear right (PX4 quad x).
  EXPECT_GT(r(0, 0), 0);
  EXPECT_GT(r(1, 0), 0);
  EXPECT_LT(r(0, 1), 0);
  EXPECT_LT(r(1, 1), 0);
  EXPECT_GT(r(0, 2), 0);
  EXPECT_LT(r(1, 2), 0);
  EXPECT_LT(r(0, 3), 0);
  EXPECT_GT(r(1, 3), 0);
}

TEST(Rotors, ForwardInverseRoundTrip) {
  const RotorConfig rc;
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> speed(0.0, 1000.0), thrust(0.0, 20.0), torque(-1.0, 1.0);
  double worst = 0.0;
  for (int k = 0; k < 200; ++k) {
    const Vector4d omega(speed(rng), speed(rng), speed(rng), speed(rng));
    const Vector4d u = rc.wrench_from_speeds(omega);
    const auto back = rc.speeds_for_wrench(u);
    ASSERT_TRUE(back.has_value());
    worst = std::max(worst, (*back - omega).norm() / 1000.0);
    // Inverse then forward, for an arbitrary (possibly unrealizable) wrench.
    const Vector4d w(thrust(rng), torque(rng), torque(rng), torque(rng));
    const Vector4d w2 = rc.wrench_from_squared_speeds(rc.squared_speeds_for_wrench(w));
    EXPECT_LT((w2 - w).norm(), 1e-12 * (1.0 + w.norm()));
  }
  EXPECT_LT(worst, 1e-10);
  // An unrealizable wrench (large torque at no thrust) has no rotor speeds.
  EXPECT_FALSE(rc.speeds_for_wrench(Vector4d(0.0, 1.0, 0.0, 0.0)).has_value());
}

TEST(Rotors, HoverCommandsFitWithLittleHeadroom) {
  const RotorConfig rc;
  const models::SlungLoad sls;
  const double u_hover = sls.total_mass() * sls.g;  // (m_Q + m_L + m_C) g
  EXPECT_NEAR(u_hover, 17.76, 5e-3);
  const Vector4d u(u_hover, 0, 0, 0);
  const Vector4d cmd = rc.px4_commands(u);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(cmd(i), 0.888, 5e-4) << "rotor " << i + 1;
  const auto sat = RotorConfig::saturation(cmd);
  EXPECT_TRUE(sat.within_range);
  EXPECT_EQ(sat.worst_rotor, -1);
  // Gazebo produces the commanded wrench (to the 1e−4 of the printed digits).
  EXPECT_LT((rc.applied_wrench(u) - u).cwiseAbs().maxCoeff(), 2e-4 * u_hover);
}

TEST(Rotors, SaturationDetectedWithRotorIndex) {
  const RotorConfig rc;
  // ū = 25 N > 20 N full throttle: every rotor at 1.25.
  const auto sat = rc.saturation_for(Vector4d(25.0, 0, 0, 0));
  EXPECT_FALSE(sat.within_range);
  EXPECT_EQ(sat.worst_rotor, 0);  // all equal: lowest index
  EXPECT_NEAR(sat.worst_excess, 0.25, 1e-12);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(sat.excess(i), 0.25, 1e-12);
  EXPECT_NE(sat.describe().find("rotor 1"), std::string::npos) << sat.describe();
  // Clipped: Gazebo delivers only the 20 N of full throttle.
  EXPECT_NEAR(rc.applied_wrench(Vector4d(25.0, 0, 0, 0))(0), 20.0, 1e-9);

  // Hover plus a yaw torque: rotor 2 (K_P yaw entry 1) saturates most, rotors 3, 4 stay in range.
  const double u_hover = models::SlungLoad{}.total_mass() * 9.81;
  const auto yaw = rc.saturation_for(Vector4d(u_hover, 0, 0, 0.5));
  EXPECT_FALSE(yaw.within_range);
  EXPECT_EQ(yaw.worst_rotor, 1);
  EXPECT_NEAR(yaw.worst_excess, u_hover / 20.0 + 0.5 / 0.9546 - 1.0, 1e-12);
  EXPECT_EQ(yaw.excess(2), 0.0);
  EXPECT_EQ(yaw.excess(3), 0.0);
  EXPECT_GT(yaw.excess(0), 0.0);

  // Below zero: a large negative roll torque at low thrust.
  const auto low = rc.saturation_for(Vector4d(2.0, -1.0, 0, 0));
  EXPECT_FALSE(low.within_range);
  EXPECT_LT(low.worst_excess, 0.0);
  EXPECT_TRUE(low.worst_rotor == 1 || low.worst_rotor == 2);  // K_P roll entries +0.4377
  EXPECT_NE(low.describe().find("below 0"), std::string::npos);

  // NaN never passes.
  EXPECT_FALSE(RotorConfig::saturation(Vector4d(0.5, std::nan(""), 0.5, 0.5)).within_range);
  EXPECT_EQ(RotorConfig::saturation(Vector4d(0.5, std::nan(""), 0.5, 0.5)).worst_rotor, 1);
}

TEST(Rotors, ValidationNamesParameter) {
  RotorConfig rc;
  rc.C_T = 0.0;
  try {
    rc.validate();
    FAIL() << "C_T = 0 accepted";
  } catch (const models::ParamError& e) {
    EXPECT_NE(std::string(e.what()).find("C_T"), std::string::npos) << e.what();
  }
  RotorConfig rs;
  rs.S(2) = -1.0;
  EXPECT_THROW(rs.validate(), models::ParamError);
}

}  // namespace
