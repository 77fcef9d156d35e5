// tests/rotor_set_test.cpp — rotor sets of R rotors (models/rotor_set.hpp): PX4's mixer built from a
// rotor geometry, checked against the thesis's printed Iris mixer (an independent source: ch. 7
// prints K_P and S, qsfv derives them from the airframe's geometry), the defining property of the
// normalized pseudo-inverse for a six-rotor hex-x, and the allocation for R = 6.
#include "models/rotor_set.hpp"
#include "models/rotors.hpp"
#include "registry/hexacopter.hpp"
#include "registry/rotorcraft.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace {

using models::RotorVector;

/// The thesis's Iris in PX4's terms (= PX4's x500/Iris CA_ROTORi_PX/PY/KM): rotor i at (x, y) FRD,
/// km > 0 counter-clockwise; 5 N full thrust per rotor (C_T C_Ω² = 5e-6 · 1000²).
models::RotorSet<4> iris_from_geometry(bool separate_roll_scale = false) {
  Eigen::Matrix<double, 2, 4> P;
  P << 0.13, -0.13, 0.13, -0.13,  //
      0.22, -0.20, -0.22, 0.20;
  auto r = models::px4_rotor_set<4>(P, RotorVector<4>(0.05, 0.05, -0.05, -0.05), 5.0);
  if (separate_roll_scale) {  // planted defect: roll normalized by its own norm, not by PX4's shared scale
    const Eigen::Vector4d col = r.K.col(1);
    r.K.col(1) = col / std::sqrt(col.squaredNorm() / 2.0);
  }
  return r;
}

/// PX4's generic hex-x with control allocation, as the hexacopter's trait builds it.
models::RotorSet<6> hex_x() { return registry::hexacopter::hex_x_rotors(); }

// The thesis prints K_P and S to 4 digits; PX4's normalization of the Iris geometry gives them:
// measured |ΔK| ≤ 3.3e-5 (half a unit of the 4th digit is 5e-5) and |ΔS|/S ≤ 9.7e-5 (the thesis
// prints 1.8383 for 1.3·√2 = 1.83848; 0.9546 for 21/22 = 0.954545).
TEST(RotorSet, Px4NormalizationOfTheIrisGeometryIsTheThesisMixer) {
  const models::RotorConfig thesis;
  const auto r = iris_from_geometry();
  EXPECT_LT((r.K - thesis.K_P).cwiseAbs().maxCoeff(), 5e-5);
  EXPECT_LT((r.S - thesis.S).cwiseQuotient(thesis.S).cwiseAbs().maxCoeff(), 1.5e-4);
  EXPECT_NEAR(r.S(0), 20.0, 1e-12) << "full collective thrust: 4 rotors × 5 N";
  EXPECT_NEAR(r.S(1), 1.3 * std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(r.S(3), 21.0 / 22.0, 1e-12);
  // The planted defect (roll scaled on its own, as a naive per-axis normalization would) misses
  // the printed roll column 0.4377 by 0.27: the comparison can fail.
  EXPECT_GT((iris_from_geometry(true).K - thesis.K_P).cwiseAbs().maxCoeff(), 0.25);
}

TEST(RotorSet, FromMixerKeepsTheThesisBackMapBitForBit) {
  const models::RotorConfig thesis;
  const auto& r = registry::rotorcraft::iris_rotors();
  const Eigen::Matrix4d back = thesis.S.asDiagonal() * thesis.K_P.inverse();
  EXPECT_EQ(r.W, back);
  const Eigen::Vector4d u(17.0, 0.1, -0.2, 0.05);
  EXPECT_EQ(r.commands(u), thesis.px4_commands(u));
}

// The defining property of the normalized pseudo-inverse: the wrench of the commands K diag(1/S) u
// is u (W K diag(1/S) = I), for the hex-x whose six rotors over-determine the mix.
TEST(RotorSet, HexXMixerRealizesEveryWrench) {
  const auto h = hex_x();
  const Eigen::Matrix4d I = h.W * h.K * h.S.cwiseInverse().asDiagonal();
  EXPECT_LT((I - Eigen::Matrix4d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((h.K.col(0) - RotorVector<6>::Ones()).cwiseAbs().maxCoeff(), 1e-14) << "full thrust is every rotor at 1";
  EXPECT_NEAR(h.S(0), 30.0, 1e-12);
  EXPECT_EQ(h.K(0, 2), 0.0) << "the lateral rotors carry no pitch (zeroed below 1e-3 as PX4 does)";
  EXPECT_EQ(h.K(1, 2), 0.0);
  for (int i = 0; i < 6; ++i) EXPECT_GT(h.K(i, 3) * h.km(i), 0.0) << "yaw uses the counter-torque of rotor " << i + 1;
  const RotorVector<6> hover = h.commands(Eigen::Vector4d(1.6 * 9.81, 0, 0, 0));
  EXPECT_LT((hover - RotorVector<6>::Constant(1.6 * 9.81 / 30.0)).cwiseAbs().maxCoeff(), 1e-14);
}

TEST(RotorSet, SixRotorAllocationStaysInRangeAndIsExactInside) {
  const auto h = hex_x();
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> thrust(-5, 45), torque(-1, 1);
  int saturated = 0, inside = 0;
  for (int k = 0; k < 6000; ++k) {
    const Eigen::Vector4d u(thrust(rng), torque(rng), torque(rng), torque(rng) / 4);
    for (int mode = 0; mode < 3; ++mode) {
      const registry::rotorcraft::RotorAllocation a{true, static_cast<models::Px4Airmode>(mode)};
      bool sat = false;
      const RotorVector<6> c = registry::rotorcraft::allocated_commands(h, u, a, &sat);
      ASSERT_TRUE((c.array() >= 0).all() && (c.array() <= 1).all()) << "u = " << u.transpose() << ", airmode " << mode;
      if (!sat) {
        EXPECT_EQ(registry::rotorcraft::allocated_input(h, u, a), u);
      }
      saturated += sat, inside += !sat;
    }
  }
  EXPECT_GT(saturated, 1000);
  EXPECT_GT(inside, 1000);
  // Too much thrust and nothing else (airmode 0, reduce-only thrust): every rotor at 1, 30 N.
  bool sat = false;
  const Eigen::Vector4d u = registry::rotorcraft::allocated_input(h, Eigen::Vector4d(36, 0, 0, 0), {true}, &sat);
  EXPECT_TRUE(sat);
  EXPECT_LT((u - Eigen::Vector4d(30, 0, 0, 0)).cwiseAbs().maxCoeff(), 1e-12);
}

}  // namespace
