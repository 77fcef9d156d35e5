// Tests of models/px4_allocation.hpp: PX4's ControlAllocationSequentialDesaturation (+ final clip).
//
// Most hand-computed cases use the symmetric quad-X mixer below, whose entries are ±1 so every
// step is exact in binary (values are multiples of 1/64) and K⁻¹ = Kᵀ/4 reads off the delivered
// [T, r, p, y]. Columns: thrust [1,1,1,1], roll [−1,1,1,−1], pitch [1,−1,1,−1], yaw [1,1,−1,−1].
// A desaturation along d with gain g adds g·d; computeDesaturationGain returns k_min + k_max over
// the out-of-range rotors' k_i = (bound − a_i)/d_i; the thrust direction is −col0 (PX4 THRUST_Z).
#include "models/px4_allocation.hpp"
#include "models/rotors.hpp"

#include <gtest/gtest.h>

#include <Eigen/LU>

#include <cfloat>
#include <random>
#include <vector>

using models::Px4Airmode;
using models::px4_sequential_desaturation;

namespace {

Eigen::Matrix4d sym_mixer() {
  Eigen::Matrix4d k;
  k << 1, -1, 1, 1,  //
      1, 1, -1, 1,   //
      1, 1, 1, -1,   //
      1, -1, -1, -1;
  return k;
}
Eigen::Matrix4d iris_mixer() { return models::RotorConfig{}.K_P; }

Eigen::Vector4d v(double a, double b, double c, double d) { return Eigen::Vector4d(a, b, c, d); }

/// [T, r, p, y] actually delivered by rotor commands.
Eigen::Vector4d delivered(const Eigen::Matrix4d& K, const Eigen::Vector4d& cmd) { return K.partialPivLu().solve(cmd); }

void expect_near(const Eigen::Vector4d& got, const Eigen::Vector4d& want, double tol) {
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(got(i), want(i), tol) << "entry " << i;
}

struct Case {
  const char* name;
  Eigen::Matrix4d K;
  Eigen::Vector4d c;  // [T, r, p, y]
  Px4Airmode mode;
  Eigen::Vector4d commands;
  Eigen::Vector4d unclipped;
  double tol;  // 0: exact
};

// ---- hand computations (a = rotor commands; "none" = nothing out of range, gain 0) ----------
std::vector<Case> hand_cases() {
  const Eigen::Matrix4d S = sym_mixer(), P = iris_mixer();
  const auto D = Px4Airmode::disabled, RP = Px4Airmode::roll_pitch, RPY = Px4Airmode::roll_pitch_yaw;
  return {
      // Collective thrust too high. Mix a = [0.8125, 1.0625, 1.0625, 0.8125]. Thrust: rotors 2,3
      // k = (1 − 1.0625)/(−1) = 0.0625, g = 0.0625 ≥ 0 → a = [0.75, 1, 1, 0.75]; 2nd pass none;
      // roll, pitch, yaw none. Delivered T 0.875 (was 0.9375), r 0.125 kept.
      {"thrust_high_mode0", S, v(0.9375, 0.125, 0, 0), D, v(0.75, 1, 1, 0.75), v(0.75, 1, 1, 0.75), 0},
      {"thrust_high_mode1", S, v(0.9375, 0.125, 0, 0), RP, v(0.75, 1, 1, 0.75), v(0.75, 1, 1, 0.75), 0},
      {"thrust_high_mode2", S, v(0.9375, 0.125, 0, 0), RPY, v(0.75, 1, 1, 0.75), v(0.75, 1, 1, 0.75), 0},
      // Rotors 1,4 below 0. Mix a = [−0.125, 0.375, 0.375, −0.125].
      // Mode 0: thrust k = 0.125/(−1) = −0.125 < 0 → skipped (never raise thrust). Roll d =
      // [−1,1,1,−1]: k = 0.125/(−1) = −0.125, g = −0.125 → a = [0, 0.25, 0.25, 0]: T 0.125 kept,
      // r 0.125 (was 0.25).
      {"below0_mode0_cuts_roll", S, v(0.125, 0.25, 0, 0), D, v(0, 0.25, 0.25, 0), v(0, 0.25, 0.25, 0), 0},
      // Modes 1, 2: thrust g = −0.125 applied → a + 0.125 = [0, 0.5, 0.5, 0]: T 0.25, r 0.25 kept.
      {"below0_mode1_raises_thrust", S, v(0.125, 0.25, 0, 0), RP, v(0, 0.5, 0.5, 0), v(0, 0.5, 0.5, 0), 0},
      {"below0_mode2_raises_thrust", S, v(0.125, 0.25, 0, 0), RPY, v(0, 0.5, 0.5, 0), v(0, 0.5, 0.5, 0), 0},
      // Yaw within the 15 % headroom. Yaw-free mix [0.75]×4; mixYaw adds 0.375·[1,1,−1,−1] →
      // [1.125, 1.125, 0.375, 0.375]; yaw vs 1.15: none; thrust: k = 0.125, g = 0.125 →
      // [1, 1, 0.25, 0.25]: y 0.375 kept, T 0.625 (was 0.75).
      {"yaw_headroom_mode0", S, v(0.75, 0, 0, 0.375), D, v(1, 1, 0.25, 0.25), v(1, 1, 0.25, 0.25), 0},
      // Yaw beyond it. mixYaw → [1.25, 1.25, 0.25, 0.25]; yaw vs 1.15: k = 1.15 − 1.25 = −0.1,
      // g = −0.1 → [1.15, 1.15, 0.35, 0.35]; thrust: g = 0.15 → [1, 1, 0.2, 0.2]: y 0.4, T 0.6.
      {"yaw_cut_mode0", S, v(0.75, 0, 0, 0.5), D, v(1, 1, 0.2, 0.2), v(1, 1, 0.2, 0.2), 1e-12},
      {"yaw_cut_mode1", S, v(0.75, 0, 0, 0.5), RP, v(1, 1, 0.2, 0.2), v(1, 1, 0.2, 0.2), 1e-12},
      // Mode 2 mixes yaw first: [1.25, 1.25, 0.25, 0.25]; thrust g = 0.25 → [1, 1, 0, 0]; yaw
      // none: y 0.5 kept, T 0.5.
      {"yaw_kept_mode2", S, v(0.75, 0, 0, 0.5), RPY, v(1, 1, 0, 0), v(1, 1, 0, 0), 0},
      // Roll + yaw at low thrust, one input in all three modes.
      // Mode 0: yaw-free [−0.125, 0.375, 0.375, −0.125] → roll as above → [0, 0.25, 0.25, 0];
      // + 0.125·yaw → [0.125, 0.375, 0.125, −0.125]; yaw: rotor 4 k = 0.125/(−1), g = −0.125 →
      // [0, 0.25, 0.25, 0]; thrust none. T 0.125, r 0.125, y 0.
      {"roll_yaw_mode0", S, v(0.125, 0.25, 0, 0.125), D, v(0, 0.25, 0.25, 0), v(0, 0.25, 0.25, 0), 0},
      // Mode 1: thrust g = −0.125 → [0, 0.5, 0.5, 0]; + yaw → [0.125, 0.625, 0.375, −0.125];
      // yaw g = −0.125 → [0, 0.5, 0.5, 0]. T 0.25, r 0.25, y 0.
      {"roll_yaw_mode1", S, v(0.125, 0.25, 0, 0.125), RP, v(0, 0.5, 0.5, 0), v(0, 0.5, 0.5, 0), 0},
      // Mode 2: full mix [0, 0.5, 0.25, −0.25]; thrust k = 0.25/(−1), g = −0.25 →
      // [0.25, 0.75, 0.5, 0]; yaw none. T 0.375, r 0.25, y 0.125: all torque kept.
      {"roll_yaw_mode2", S, v(0.125, 0.25, 0, 0.125), RPY, v(0.25, 0.75, 0.5, 0), v(0.25, 0.75, 0.5, 0), 0},
      // Upper and lower saturation: k_min + k_max and the second half-gain pass. Mix
      // [−0.125, 1.25, 1.25, −0.125]. Thrust: k_max = 0.25, k_min = −0.125, g = 0.125 →
      // [−0.25, 1.125, 1.125, −0.25]; 2nd: 0.5·(0.125 − 0.25) = −0.0625 →
      // [−0.1875, 1.1875, 1.1875, −0.1875] (raised although increase_only: the 2nd pass is not
      // sign-checked). Mode 0, roll: all four k = −0.1875, g = −0.1875 → [0, 1, 1, 0].
      {"two_pass_mode0", S, v(0.5625, 0.6875, 0, 0), D, v(0, 1, 1, 0), v(0, 1, 1, 0), 0},
      // Mode 1: mixYaw (y = 0): yaw k = 0.1875, −0.0375, 0.0375, −0.1875 → g = 0; thrust k = ±0.1875
      // → g = 0. Mode 2: yaw k = ±0.1875 → g = 0. Only the final clip acts.
      {"two_pass_mode1", S, v(0.5625, 0.6875, 0, 0), RP, v(0, 1, 1, 0), v(-0.1875, 1.1875, 1.1875, -0.1875), 0},
      {"two_pass_mode2", S, v(0.5625, 0.6875, 0, 0), RPY, v(0, 1, 1, 0), v(-0.1875, 1.1875, 1.1875, -0.1875), 0},
      // ---- the real Iris mixer K_P (rows [1, ∓0.4377, ±0.7071, ±0.9091 / ±1]) ---------------
      // Thrust too high: mix 0.95 ± 0.08754 = [0.86246, 1.03754, 1.03754, 0.86246]; thrust
      // g = 0.03754 → [0.82492, 1, 1, 0.82492]; T 0.91246, r 0.2 kept. Same in every mode.
      {"iris_thrust_high_mode0", P, v(0.95, 0.2, 0, 0), D, v(0.82492, 1, 1, 0.82492), v(0.82492, 1, 1, 0.82492), 1e-12},
      {"iris_thrust_high_mode2", P, v(0.95, 0.2, 0, 0), RPY, v(0.82492, 1, 1, 0.82492), v(0.82492, 1, 1, 0.82492), 1e-12},
      // Large yaw: [0.5]×4 + 0.6·[0.9091, 1, −0.9091, −1] = [1.04546, 1.1, −0.04546, −0.1];
      // yaw vs 1.15: rotor 3 k = 0.04546/(−0.9091) = −0.05, rotor 4 k = −0.1; g = −0.1 →
      // [0.95455, 1, 0.04545, 0]: y 0.5 (was 0.6), T 0.5.
      {"iris_big_yaw_mode0", P, v(0.5, 0, 0, 0.6), D, v(0.95455, 1, 0.04545, 0), v(0.95455, 1, 0.04545, 0), 1e-12},
      // Yaw in the headroom: [0.8]×4 + 0.25·yaw = [1.027275, 1.05, 0.572725, 0.55]; yaw none;
      // thrust g = 0.05 → [0.977275, 1, 0.522725, 0.5]: y 0.25 kept, T 0.75.
      {"iris_yaw_headroom_mode0", P, v(0.8, 0, 0, 0.25), D, v(0.977275, 1, 0.522725, 0.5), v(0.977275, 1, 0.522725, 0.5), 1e-12},
  };
}

}  // namespace

TEST(Px4Allocation, HandComputedTable) {
  for (const Case& tc : hand_cases()) {
    SCOPED_TRACE(tc.name);
    const auto r = px4_sequential_desaturation(tc.K, tc.c, tc.mode);
    expect_near(r.commands, tc.commands, tc.tol);
    expect_near(r.unclipped, tc.unclipped, tc.tol);
    EXPECT_TRUE(r.saturated);
  }
}

TEST(Px4Allocation, DeliveredControlOfHandCases) {
  const Eigen::Matrix4d S = sym_mixer();
  // thrust_high_mode0: T reduced, roll kept; below0_mode0: T kept, roll halved; mode 1: T raised.
  expect_near(delivered(S, px4_sequential_desaturation(S, v(0.9375, 0.125, 0, 0), Px4Airmode::disabled).commands),
              v(0.875, 0.125, 0, 0), 0);
  expect_near(delivered(S, px4_sequential_desaturation(S, v(0.125, 0.25, 0, 0), Px4Airmode::disabled).commands),
              v(0.125, 0.125, 0, 0), 0);
  expect_near(delivered(S, px4_sequential_desaturation(S, v(0.125, 0.25, 0, 0), Px4Airmode::roll_pitch).commands),
              v(0.25, 0.25, 0, 0), 0);
  // yaw_cut_mode0: yaw 0.5 → 0.4 through the 1.15 headroom, then thrust 0.75 → 0.6.
  expect_near(delivered(S, px4_sequential_desaturation(S, v(0.75, 0, 0, 0.5), Px4Airmode::disabled).commands),
              v(0.6, 0, 0, 0.4), 1e-12);
  const Eigen::Matrix4d P = iris_mixer();
  expect_near(delivered(P, px4_sequential_desaturation(P, v(0.95, 0.2, 0, 0), Px4Airmode::disabled).commands),
              v(0.91246, 0.2, 0, 0), 1e-9);
  expect_near(delivered(P, px4_sequential_desaturation(P, v(0.5, 0, 0, 0.6), Px4Airmode::disabled).commands),
              v(0.5, 0, 0, 0.5), 1e-9);
}

TEST(Px4Allocation, NothingSaturatesIsBitIdentical) {
  const Eigen::Matrix4d S = sym_mixer(), P = iris_mixer();
  for (int m = 0; m < 3; ++m) {
    for (const Eigen::Matrix4d* K : {&S, &P}) {
      const Eigen::Vector4d c = v(0.5, 0.1, -0.2, 0.05);
      const Eigen::Vector4d plain = *K * c;
      const auto r = px4_sequential_desaturation(*K, c, static_cast<Px4Airmode>(m));
      for (int i = 0; i < 4; ++i) {
        EXPECT_EQ(r.commands(i), plain(i));
        EXPECT_EQ(r.unclipped(i), plain(i));
      }
      EXPECT_FALSE(r.saturated);
    }
  }
}

// PX4 desaturates thrust + roll + pitch before adding yaw (mixAirmodeDisabled, mixAirmodeRP),
// so plain mixing inside [0, 1] does not imply "unchanged" there. Plain K c =
// [0.75, 0.75, 0.9375, 0.0625] (in range); yaw-free [0.625, 0.625, 1.0625, 0.1875]: thrust
// g = 0.0625 → [0.5625, 0.5625, 1, 0.125]; + 0.125·yaw → [0.6875, 0.6875, 0.875, 0]; rest none.
TEST(Px4Allocation, IdentityFailsInAirmode0And1) {
  const Eigen::Matrix4d S = sym_mixer();
  const Eigen::Vector4d c = v(0.625, 0.21875, 0.21875, 0.125);
  const Eigen::Vector4d plain = S * c;
  ASSERT_TRUE((plain.array() >= 0).all() && (plain.array() <= 1).all());
  for (auto mode : {Px4Airmode::disabled, Px4Airmode::roll_pitch}) {
    const auto r = px4_sequential_desaturation(S, c, mode);
    expect_near(r.commands, v(0.6875, 0.6875, 0.875, 0), 0);
    EXPECT_TRUE(r.saturated);
  }
  const auto r2 = px4_sequential_desaturation(S, c, Px4Airmode::roll_pitch_yaw);
  EXPECT_EQ(r2.commands, plain);
  EXPECT_FALSE(r2.saturated);
}

// Plain per-rotor clipping flips the roll sign: plain [1.125, 0.375, 0.375, −0.875] → clip
// [1, 0.375, 0.375, 0] → r = (−1 + 0.375 + 0.375 − 0)/4 = −0.0625 for commanded +0.125.
TEST(Px4Allocation, KeepsRollPitchSignWherePlainClippingFlipsIt) {
  const Eigen::Matrix4d S = sym_mixer();
  const Eigen::Vector4d c = v(0.25, 0.125, 0.5, 0.5);
  const Eigen::Vector4d plain_clip = (S * c).cwiseMax(0.0).cwiseMin(1.0);
  EXPECT_EQ(delivered(S, plain_clip)(1), -0.0625);
  // Mode 2: full mix [1.125, 0.375, 0.375, −0.875]; thrust k = 0.125, −0.875 → g = −0.75 →
  // [1.875, 1.125, 1.125, −0.125]; 2nd 0.5·(0.875 − 0.125) = 0.375 → [1.5, 0.75, 0.75, −0.5];
  // yaw k = −0.5, −0.5 → g = −0.5 → [1, 0.25, 1.25, 0]; 2nd: rotor 3 k = 0.25, 0.5·0.25 →
  // [1.125, 0.375, 1.125, −0.125]; clip [1, 0.375, 1, 0]: r = 0.09375, p = 0.40625.
  const auto r2 = px4_sequential_desaturation(S, c, Px4Airmode::roll_pitch_yaw);
  expect_near(r2.unclipped, v(1.125, 0.375, 1.125, -0.125), 0);
  expect_near(delivered(S, r2.commands), v(0.59375, 0.09375, 0.40625, 0.09375), 0);
  // Mode 1: thrust g = −0.375 then 2nd +0.125 → [0.875, 0.125, 1.125, −0.125]; + 0.5·yaw;
  // yaw vs 1.15: g = −0.625, 2nd 0.05; thrust g = 0.15, 2nd −0.075 → [0.725, −0.025, 1.125,
  // −0.125]; clip [0.725, 0, 1, 0]: r = 0.06875, p = 0.43125.
  const auto r1 = px4_sequential_desaturation(S, c, Px4Airmode::roll_pitch);
  expect_near(r1.unclipped, v(0.725, -0.025, 1.125, -0.125), 1e-12);
  EXPECT_NEAR(delivered(S, r1.commands)(1), 0.06875, 1e-12);
  EXPECT_NEAR(delivered(S, r1.commands)(2), 0.43125, 1e-12);
  // Mode 0 does not flip either, but here gives up roll entirely: roll g = −0.25 (2nd +0.125),
  // pitch g = −0.25, yaw g = −0.5 → [0.5, 0, 0.5, 0]: r = 0, p = 0.25.
  const auto r0 = px4_sequential_desaturation(S, c, Px4Airmode::disabled);
  expect_near(r0.commands, v(0.5, 0, 0.5, 0), 0);

  // Iris mixer: plain clip turns the commanded pitch −0.1 into +0.0146. Mode 2: mix
  // [0.38282, 0.00809, −0.32424, 0.33333]; thrust g = −0.32424 → [0.70706, 0.33233, 0, 0.65757]:
  // all torque kept. Mode 1: yaw-free [0.29191, −0.09191, −0.23333, 0.43333], thrust raise 0.23333,
  // yaw fully cut → [0.52524, 0.14142, 0, 0.66666]. Mode 0: roll g = 0.23333/0.4377 → r −0.066918.
  const Eigen::Matrix4d P = iris_mixer();
  const Eigen::Vector4d ci = v(0.1, -0.6, -0.1, 0.1);
  EXPECT_GT(delivered(P, (P * ci).cwiseMax(0.0).cwiseMin(1.0))(2), 0.0);
  expect_near(px4_sequential_desaturation(P, ci, Px4Airmode::roll_pitch_yaw).commands, v(0.70706, 0.33233, 0, 0.65757), 1e-12);
  expect_near(px4_sequential_desaturation(P, ci, Px4Airmode::roll_pitch).commands, v(0.52524, 0.14142, 0, 0.66666), 1e-12);
  expect_near(px4_sequential_desaturation(P, ci, Px4Airmode::disabled).commands, v(0.05858, 0.14142, 0, 0.2), 1e-12);
  for (int m = 0; m < 3; ++m) {
    const Eigen::Vector4d d = delivered(P, px4_sequential_desaturation(P, ci, static_cast<Px4Airmode>(m)).commands);
    EXPECT_LT(d(1), 0.0) << "mode " << m;
    EXPECT_NEAR(d(2), -0.1, 1e-12) << "mode " << m;
  }
}

// Not a guarantee: in modes 0 and 1 mixYaw may leave a rotor in (1, 1.15] next to one below 0
// (the reduce-only thrust step then finds k_min + k_max = 0), and the final clip flips the roll.
// [0.55]±0.021885 + (−1)·yaw = [−0.337215, −0.471885, 1.437215, 1.571885]; yaw vs 1.15: k_max =
// 0.471885 (rotor 2) → [0.0917757, 0, 1.0082243, 1.1]; thrust g = 0.1 → rotor 2 at −0.1, 2nd
// 0.5·(−0.1) raises by 0.05 → [0.0417757, −0.05, 0.9582243, 1.05]; clip → r = +0.0044 for −0.05.
TEST(Px4Allocation, Airmode0And1CanFlipRollThroughYawHeadroomAndClip) {
  const Eigen::Matrix4d P = iris_mixer();
  const Eigen::Vector4d c = v(0.55, -0.05, 0, -1);
  for (auto mode : {Px4Airmode::disabled, Px4Airmode::roll_pitch}) {
    const auto r = px4_sequential_desaturation(P, c, mode);
    expect_near(r.unclipped, v(0.0417756535, -0.05, 0.9582243465, 1.05), 1e-12);
    EXPECT_GT(delivered(P, r.commands)(1), 0.0);
  }
  EXPECT_LT(delivered(P, px4_sequential_desaturation(P, c, Px4Airmode::roll_pitch_yaw).commands)(1), 0.0);
}

// ---- properties on seeded random inputs ----------------------------------------------------
namespace {
template <class F>
void for_random_inputs(F check) {
  std::mt19937 rng(20240611);
  std::uniform_real_distribution<double> thrust(0.0, 1.2), torque(-0.6, 0.6);
  const Eigen::Matrix4d S = sym_mixer(), P = iris_mixer();
  for (int n = 0; n < 20000; ++n) {
    const Eigen::Vector4d c(thrust(rng), torque(rng), torque(rng), torque(rng));
    for (const Eigen::Matrix4d* K : {&S, &P})
      for (int m = 0; m < 3; ++m) check(*K, c, static_cast<Px4Airmode>(m));
  }
}
bool in_range(const Eigen::Vector4d& a) { return (a.array() >= 0.0).all() && (a.array() <= 1.0).all(); }
}  // namespace

TEST(Px4Allocation, PropertyCommandsInUnitRange) {
  for_random_inputs([](const Eigen::Matrix4d& K, const Eigen::Vector4d& c, Px4Airmode m) {
    const auto r = px4_sequential_desaturation(K, c, m);
    ASSERT_TRUE(in_range(r.commands));
    ASSERT_EQ(r.commands, r.unclipped.cwiseMax(0.0).cwiseMin(1.0));
  });
}

// Both mixers' torque columns sum to 0 and the thrust column is all 1, so roll/pitch/yaw steps
// keep the mean, and a reduce-only thrust step lowers it by g1 + g2 ≥ 0 (if g1 ≥ 0 the half pass
// can raise by at most g1/2). Hence in mode 0 the mean before the final clip never exceeds T.
TEST(Px4Allocation, PropertyAirmode0NeverRaisesMeanBeforeClip) {
  ASSERT_NEAR(sym_mixer().rightCols<3>().colwise().sum().cwiseAbs().maxCoeff(), 0.0, 1e-15);
  ASSERT_NEAR(iris_mixer().rightCols<3>().colwise().sum().cwiseAbs().maxCoeff(), 0.0, 1e-15);
  for_random_inputs([](const Eigen::Matrix4d& K, const Eigen::Vector4d& c, Px4Airmode m) {
    if (m != Px4Airmode::disabled) return;
    const auto r = px4_sequential_desaturation(K, c, m);
    ASSERT_LE(r.unclipped.mean(), (K * c).mean() + 1e-12);
  });
}

// Modes 1 and 2 only move along the thrust and yaw columns: before the final clip roll and
// pitch are exactly the commanded ones (what "airmode" means).
TEST(Px4Allocation, PropertyAirmodeKeepsRollPitchBeforeClip) {
  for_random_inputs([](const Eigen::Matrix4d& K, const Eigen::Vector4d& c, Px4Airmode m) {
    if (m == Px4Airmode::disabled) return;
    const Eigen::Vector4d d = delivered(K, px4_sequential_desaturation(K, c, m).unclipped);
    ASSERT_NEAR(d(1), c(1), 1e-9);
    ASSERT_NEAR(d(2), c(2), 1e-9);
  });
}

// PX4 changes nothing when the mixes it desaturates are in range: the full mix (mode 2) or the
// yaw-free one as well (modes 0, 1). Then the result is K c bit for bit.
TEST(Px4Allocation, PropertyIdentityWhenPx4ChangesNothing) {
  int hits = 0;
  for_random_inputs([&](const Eigen::Matrix4d& K, const Eigen::Vector4d& c, Px4Airmode m) {
    const Eigen::Vector4d plain = K * c;
    const bool yaw_free_ok = in_range(K.leftCols<3>() * c.head<3>());
    if (!in_range(plain) || (m != Px4Airmode::roll_pitch_yaw && !yaw_free_ok)) return;
    ++hits;
    const auto r = px4_sequential_desaturation(K, c, m);
    ASSERT_EQ(r.commands, plain);
    ASSERT_FALSE(r.saturated);
  });
  EXPECT_GT(hits, 5000);  // 7159 of 120000 with this seed
}

// A rotor out of range always yields saturated = true (the final clip at least acts).
TEST(Px4Allocation, PropertySaturatedWhenPlainMixOutOfRange) {
  for_random_inputs([](const Eigen::Matrix4d& K, const Eigen::Vector4d& c, Px4Airmode m) {
    if (in_range(K * c)) return;
    ASSERT_TRUE(px4_sequential_desaturation(K, c, m).saturated);
  });
}

// FLT_EPSILON (early airmode versions) and 0.2 (current PX4) skip the same entries of K_P,
// whose smallest magnitude is 0.4377.
TEST(Px4Allocation, SkipThresholdIrrelevantForIrisMixer) {
  EXPECT_NEAR(models::kPx4FltEpsilon, FLT_EPSILON, 1e-14);
  EXPECT_GE(iris_mixer().cwiseAbs().minCoeff(), 0.2);
  for_random_inputs([](const Eigen::Matrix4d& K, const Eigen::Vector4d& c, Px4Airmode m) {
    const auto a = px4_sequential_desaturation(K, c, m);
    const auto b = px4_sequential_desaturation(K, c, m, 0.2);
    ASSERT_EQ(a.commands, b.commands);
  });
}
