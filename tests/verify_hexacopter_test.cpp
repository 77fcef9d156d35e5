// tests/verify_hexacopter_test.cpp — the hexacopter, added through the registry only
// (models/hexacopter.hpp, registry/hexacopter.hpp, scenarios/hexacopter/): the jobs take its six
// rotors from the trait.
//   MixerIsPx4sHexX              the trait's rotors: W K diag(1/S) = I, 30 N full thrust, hover at
//                                1.6 g / 30 N on every rotor
//   ExactLoopPassesAndIsTheQuadrotors   both built-ins pass every check; the dynamics are the
//                                quadrotor's, so the logged input equals the quadrotor's bit for bit
//   SixRotorsCarryWhatFourCannot a 2 kg craft on the figure-eight: the quadrotor's inputs check fails
//                                (hover 98 % of its 20 N), the hexacopter's passes (65 % of 30 N);
//                                a 3 kg hexacopter fails it, naming a rotor 1…6 and the excess
//   Px4PathLogsSixRotorCommands  figure8 at 100 Hz through PX4's allocation: /rotor is N × 6 and the
//                                applied input is the commanded one bit for bit (nothing saturates);
//                                the 3 kg craft through px4 saturates and stays in [0, 1]
#include "test_util.hpp"
#include "registry/registry.hpp"
#include "verify/config/scenario.hpp"
#include "verify/run/run.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

namespace {

using qsfv_test::check;
using verify::RunData;
using HexTrait = registry::ModelTrait<models::Hexacopter>;

RunData run(const std::string& model, const std::string& scenario, verify::RunOptions o = {}) {
  return verify::run_scenario(verify::builtin_scenario(model, scenario), o);
}

std::string failed_checks(const RunData& r) {
  std::string s;
  for (const auto& c : r.checks)
    if (!c.pass) s += c.name + " " + std::to_string(c.value) + " (" + c.detail + "); ";
  return s;
}

TEST(Hexacopter, MixerIsPx4sHexX) {
  const auto& h = HexTrait::rotors();
  static_assert(registry::rotor_count<HexTrait> == 6);
  EXPECT_EQ(registry::rotor_count_of("hexacopter"), 6);
  EXPECT_EQ(registry::rotor_count_of("quadrotor"), 4);
  EXPECT_EQ(registry::rotor_count_of("car"), 0);
  const Eigen::Matrix4d I = h.W * h.K * h.S.cwiseInverse().asDiagonal();
  EXPECT_LT((I - Eigen::Matrix4d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(h.S(0), 30.0, 1e-12);
  const double hover = models::Hexacopter{}.mass * models::Hexacopter{}.g;
  EXPECT_LT((h.commands(Eigen::Vector4d(hover, 0, 0, 0)).array() - hover / 30.0).abs().maxCoeff(), 1e-14);
}

TEST(Hexacopter, ExactLoopPassesAndIsTheQuadrotors) {
  for (const char* sc : {"stabilize", "figure8"}) {
    const RunData hex = run("hexacopter", sc), quad = run("quadrotor", sc);
    EXPECT_TRUE(hex.pass) << sc << ": " << failed_checks(hex);
    EXPECT_LT(check(hex, "linearity").value, 1e-6) << sc;
    ASSERT_EQ(hex.u.rows(), quad.u.rows()) << sc;
    EXPECT_EQ(hex.u, quad.u) << sc << ": the same dynamics, the same QSF";
    EXPECT_EQ(hex.rotor.cols(), 6) << sc;
    EXPECT_EQ(quad.rotor.cols(), 4) << sc;
  }
}

TEST(Hexacopter, SixRotorsCarryWhatFourCannot) {
  verify::RunOptions o;
  o.params["mass"] = 2.0;
  const RunData quad = run("quadrotor", "figure8", o), hex = run("hexacopter", "figure8", o);
  EXPECT_FALSE(check(quad, "inputs").pass) << "19.6 N of hover on 20 N of rotors";
  EXPECT_GT(check(quad, "inputs").value, 0.0);
  EXPECT_TRUE(check(hex, "inputs").pass) << check(hex, "inputs").detail;
  EXPECT_LT(hex.rotor.maxCoeff(), 1.0);
  EXPECT_GT(hex.rotor.minCoeff(), 0.0);
  o.params["mass"] = 3.0;  // 29.4 N of hover on 30 N: the figure-eight's accelerations exceed it
  const RunData heavy = run("hexacopter", "figure8", o);
  const auto& in = check(heavy, "inputs");
  EXPECT_FALSE(in.pass) << in.detail;
  EXPECT_NEAR(in.value, heavy.rotor.maxCoeff() - 1.0, 1e-12) << "the excess above full thrust";
  const int worst = in.extra.at("worst_rotor").get<int>();
  EXPECT_GE(worst, 1);
  EXPECT_LE(worst, 6);
  EXPECT_EQ(in.extra.at("saturation_time_s").size(), 6u);
  EXPECT_TRUE(check(heavy, "linearity").pass) << "the loop itself stays exact";
}

TEST(Hexacopter, Px4PathLogsSixRotorCommands) {
  verify::RunOptions o;
  o.actuator = verify::ActuatorKind::px4;
  o.control_rate = 100;
  const RunData r = run("hexacopter", "figure8", o);
  EXPECT_EQ(r.rotor.cols(), 6);
  EXPECT_EQ(r.u_applied, r.u) << "PX4's allocation is the identity while nothing saturates";
  EXPECT_TRUE(check(r, "saturation").pass);
  EXPECT_EQ(check(r, "saturation").value, 0.0);
  o.params["mass"] = 3.0;
  const RunData heavy = run("hexacopter", "figure8", o);
  EXPECT_GT(check(heavy, "saturation").value, 0.0) << check(heavy, "saturation").detail;
  EXPECT_GT((heavy.u_applied - heavy.u).cwiseAbs().maxCoeff(), 0.0) << "the allocation acted";
}

}  // namespace
