// tests/verify_actuator_test.cpp — the rotor actuators in the loop and the crash stops.
//   ClipIsThePerRotorClip         --actuator clip gives the plant, at every logged sample, the
//                                 landed per-rotor clip (thesis (3.18), the old "px4") bit for bit
//   Px4IsTheIdentityWhileNothingSaturates   sls/figure8 at 100 Hz through px4 (every airmode):
//                                 the applied input equals the commanded one bit for bit
//   Px4DeliversTheTorqueClipDoesNot  sls/stabilize-aggressive saturates at t = 0: while saturated
//                                 clip delivers a smaller share of the commanded roll/pitch torque
//                                 than px4, which keeps it (PX4 gives up thrust, not attitude)
//   GroundContactStopsTheRun      a descent through a raised ground stops with reason ground, at
//                                 the time the closed form of the exact loop's descent predicts
//   SustainedFullSaturationStops  a plant 60 % heavier than the controller assumes: every rotor
//                                 asked for more than full thrust; the run stops "saturated" after
//                                 the limit (and never when the limit exceeds the run)
//   SampledLoopJudgedByDegradation  sls/figure8 at 100 Hz (no delay, ideal actuator) passes: the
//                                 final error (≈ 2 mm) is held to the degradation limit, not 1 mm
#include "test_util.hpp"
#include "models/px4_allocation.hpp"
#include "models/rotors.hpp"
#include "registry/rotorcraft.hpp"
#include "core/h5io.hpp"
#include "verify/run/run.hpp"
#include "verify/config/scenario.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <string>

namespace {

using qsfv_test::check;
using verify::RunData;

std::string describe(const RunData& r) {
  std::ostringstream os;
  os << r.model << "/" << r.scenario << " [" << r.loop << "]" << (r.completed ? "" : " (stopped: " + r.stop_reason + ")")
     << "\n";
  for (const auto& c : r.checks)
    os << "  " << c.name << " " << c.value << " " << c.relation << " " << c.limit << (c.pass ? " ok " : " FAIL ") << c.detail
       << "\n";
  return os.str();
}

RunData run(const std::string& model, const std::string& scenario, const std::string& actuator, double rate,
            int airmode = 0) {
  verify::RunOptions o;
  o.actuator = verify::parse_actuator(actuator, "test");
  if (airmode) o.airmode = airmode;
  if (rate > 0) o.control_rate = rate;
  return verify::run_scenario(verify::builtin_scenario(model, scenario), o);
}

/// The landed implementation of the clipped mixer (registry/rotorcraft.hpp before PX4's allocation was modelled, the
/// actuator then called "px4"), verbatim in its arithmetic: `clip` must be it bit for bit.
Eigen::Vector4d landed_clipped_input(const Eigen::Vector4d& u) {
  static const models::RotorConfig rotors{};
  static const Eigen::Matrix4d back = rotors.S.asDiagonal() * rotors.K_P.inverse();
  const Eigen::Vector4d rc = rotors.px4_commands(u);
  const bool inside = (rc.array() >= 0.0).all() && (rc.array() <= 1.0).all();
  if (inside) return u;
  return back * rc.cwiseMax(0.0).cwiseMin(1.0);
}

TEST(RotorActuators, ClipIsThePerRotorClip) {
  const RunData r = run("sls", "stabilize-aggressive", "clip", 100);
  SCOPED_TRACE(describe(r));
  long clipped = 0;
  for (Eigen::Index k = 0; k < r.u.rows(); ++k) {
    const Eigen::Vector4d u = r.u.row(k).transpose();
    const Eigen::Vector4d expect = landed_clipped_input(u);
    clipped += expect == u ? 0 : 1;
    ASSERT_EQ(Eigen::Vector4d(r.u_applied.row(k).transpose()), expect) << "sample " << k;  // bit for bit
  }
  EXPECT_GT(clipped, 0);  // the scenario saturates on purpose
  // The run file holds what the plant got, named, beside what the controller asked for.
  const std::string path = (std::filesystem::temp_directory_path() / ("qsfv_clip_" + std::to_string(::getpid()) + ".h5")).string();
  verify::write_run_h5(r, path);
  const core::h5::Reader h(path);
  const auto ua = h.dataset("/u_applied");
  ASSERT_EQ(ua.shape, (std::vector<std::size_t>{static_cast<std::size_t>(r.u.rows()), 4}));
  for (Eigen::Index k = 0; k < r.u.rows(); ++k)
    for (Eigen::Index i = 0; i < 4; ++i) ASSERT_EQ(ua.data[static_cast<std::size_t>(k * 4 + i)], r.u_applied(k, i));
  EXPECT_EQ(h.attr_string("/u_applied", "names"), h.attr_string("/u", "names"));
  std::filesystem::remove(path);
}

TEST(RotorActuators, Px4IsTheIdentityWhileNothingSaturates) {
  for (int airmode : {0, 1, 2}) {
    const RunData r = run("sls", "figure8", "px4", 100, airmode);
    SCOPED_TRACE(describe(r));
    ASSERT_TRUE(r.completed);
    EXPECT_EQ(r.u_applied, r.u);
    const auto& s = check(r, "saturation");
    EXPECT_TRUE(s.pass);
    EXPECT_EQ(s.value, 0.0);
  }
}

// The saturation check can fail: the same saturating run, judged against a limit below the
// fraction it measured, fails with the same value; the default limit (0.1) passes it.
TEST(RotorActuators, SaturationCheckFailsAboveItsLimit) {
  verify::Scenario sc = verify::builtin_scenario("sls", "stabilize-aggressive");
  verify::RunOptions o;
  o.actuator = verify::ActuatorKind::px4;
  o.control_rate = 100;
  const RunData ok = verify::run_scenario(sc, o);
  const double value = check(ok, "saturation").value;
  ASSERT_GT(value, 0.0);
  EXPECT_TRUE(check(ok, "saturation").pass);
  EXPECT_EQ(check(ok, "saturation").limit, 0.1);
  sc.limits["saturation"] = 0.5 * value;
  const RunData bad = verify::run_scenario(sc, o);
  EXPECT_FALSE(check(bad, "saturation").pass);
  EXPECT_EQ(check(bad, "saturation").value, value);
  EXPECT_FALSE(bad.pass);
}

TEST(RotorActuators, Px4DeliversTheTorqueClipDoesNot) {
  const RunData clip = run("sls", "stabilize-aggressive", "clip", 100);
  const RunData px4 = run("sls", "stabilize-aggressive", "px4", 100);
  SCOPED_TRACE(describe(clip) + describe(px4));
  const auto& fc = check(clip, "saturation").extra.at("delivered_fraction_while_saturated");
  const auto& fp = check(px4, "saturation").extra.at("delivered_fraction_while_saturated");
  for (const char* axis : {"tau1", "tau2"}) {
    if (fp.at(axis).is_null()) continue;  // this axis was not commanded while saturated
    EXPECT_GT(fp.at(axis).get<double>(), fc.at(axis).get<double>()) << axis;
    EXPECT_GT(fp.at(axis).get<double>(), 0.99) << axis;  // PX4 reduces thrust, not roll/pitch
  }
  EXPECT_LT(fp.at("thrust").get<double>(), 1.0);  // … it gives up thrust instead
  EXPECT_LT(check(px4, "degradation").value, check(clip, "degradation").value);
  // Horizontally (P1, P2) the PX4 loop stays with the ideal one (measured 0.0104 m) where clipping
  // departs by 0.150 m; an independent re-implementation in the issue read 0.0086 vs 0.150.
  for (const char* y : {"P1", "P2"}) {
    EXPECT_LT(check(px4, "degradation").extra.at("per_output").at(y).get<double>(), 0.02) << y;
    EXPECT_GT(check(clip, "degradation").extra.at("per_output").at(y).get<double>(), 0.1) << y;
  }
  EXPECT_LT(fc.at("tau3").get<double>(), 0.0);  // clipping delivered yaw torque opposite to the command
}

verify::Scenario quadrotor_descent(double ground, double limit) {
  nlohmann::json j = nlohmann::json::parse(verify::builtin_scenario("quadrotor", "stabilize").text);
  j["name"] = "descent";
  j["x0"] = {0, 0, -10.5, 0, 0, 0, 0, 0, 0, 0, 0, 0};  // 10.5 m up, at rest, set point 10 m
  j["ground_altitude"] = ground;
  j["full_saturation_limit"] = limit;
  return verify::parse_scenario(j.dump(), "descent.json");
}

TEST(CrashStops, GroundContactStopsTheRun) {
  // The exact loop descends along z (an order-2 chain, poles −1.5, −1.5) from rest 0.5 m above the
  // set point as e(t) = 0.5 m · (1 + λt) e^{−λt}, λ = 1.5: a ground at 10.3 m is reached at e = 0.3 m.
  const RunData r = verify::run_scenario(quadrotor_descent(10.3, 2.0), verify::RunOptions{});
  SCOPED_TRACE(describe(r));
  EXPECT_FALSE(r.completed);
  EXPECT_EQ(r.stop_reason.rfind("ground:", 0), 0u) << r.stop_reason;
  EXPECT_FALSE(check(r, "completed").pass);
  // The checks that fail because the run stopped say so.
  EXPECT_FALSE(check(r, "margins").pass);
  EXPECT_EQ(check(r, "margins").detail.rfind("run incomplete (ground: ", 0), 0u) << check(r, "margins").detail;
  EXPECT_EQ(check(r, "tracking_final").detail.rfind("run incomplete", 0), 0u);
  double t = 0;  // the closed form's crossing
  for (double lt = 0;; t += 1e-4) {
    lt = 1.5 * t;
    if (0.5 * (1 + lt) * std::exp(-lt) <= 0.3) break;
  }
  EXPECT_NEAR(r.t_end, t, 0.011);  // judged at the 100 Hz log samples
  // The same descent with the ground at 0 completes.
  const RunData ok = verify::run_scenario(quadrotor_descent(0.0, 2.0), verify::RunOptions{});
  EXPECT_TRUE(ok.completed) << ok.stop_reason;
}

TEST(CrashStops, SustainedFullSaturationStops) {
  // Hover needs 78 % of the rotors' thrust; a plant 60 % heavier needs 125 %: every rotor is
  // asked for more than full thrust as soon as the drone sags.
  verify::RunOptions o;
  o.actuator = verify::ActuatorKind::px4;
  o.control_rate = 100;
  o.plant_params = {verify::parse_plant_override("mass=+60%")};
  const RunData r = verify::run_scenario(quadrotor_descent(-1e3, 1.0), o);
  SCOPED_TRACE(describe(r));
  EXPECT_FALSE(r.completed);
  EXPECT_EQ(r.stop_reason.rfind("saturated:", 0), 0u) << r.stop_reason;
  EXPECT_LT(r.t_end, 5.0);
  // A limit longer than the run never stops it this way.
  const RunData keep = verify::run_scenario(quadrotor_descent(-1e3, 100.0), o);
  EXPECT_EQ(keep.stop_reason.find("saturated:"), std::string::npos) << keep.stop_reason;
}

TEST(NonIdealChecks, SampledLoopIsJudgedByDegradationNotTheExactLoopsMillimetre) {
  const RunData r = run("sls", "figure8", "ideal", 100);
  SCOPED_TRACE(describe(r));
  EXPECT_TRUE(r.pass);
  const auto& t = check(r, "tracking_final");
  EXPECT_EQ(t.limit, 0.05);
  EXPECT_GT(t.value, 1e-4);  // millimetres: a ZOH's error, not round-off
  EXPECT_LT(check(r, "degradation").value, 0.05);
}

}  // namespace
