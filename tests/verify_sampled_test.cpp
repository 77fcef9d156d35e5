// Robustness runs of verify: the sampled-data controller (zero-order hold
// with delay) and plant/controller model mismatch.
//
//   ZohConvergesToContinuous   the departure from the ideal loop, max |y − y_ideal|, halves when
//                              the control rate doubles (measured order 1 in 1/f_s)
//   DelayDegrades              one period of delay at 50 Hz departs further than none
//   OneQsfEvaluationPerSample  at most one QSF evaluation per control sample, none where the log
//                              has just evaluated the same (t, x); no root check evaluates the QSF
//                              (the held input is used)
//   TrackingRmsAgainstItsLimit a limit above the measured RMS passes, one below fails
//   HeldInputJumpStopsTheRun   a new held input below the thrust threshold stops the run at that
//                              sample (no root function sees a jump); at the default threshold
//                              the same loop completes
//   NoJumpStopOnSoundLoops     every model's built-in scenarios at 100 Hz, delay 0 and 1: the jump
//                              check never stops a loop that stays in the domain
//   MismatchIsRecorded         --plant-param m_L=+20%: plant 0.192, controller 0.16, linearity and
//                              decay not checked, degradation measured; a planted limit fails it
//   IdealRunUnchanged          without loop options the run is the ideal one (linearity checked)
//   BadLoopOptions             bad rates, delays and plant parameters: InputError naming them
//   ClippedMixer.*             --actuator clip: the delivered commands never leave [0, 1], the
//                              input passes bit for bit while nothing clips (figure8 = the ideal
//                              run exactly), saturation time per rotor where it clips
#include "test_util.hpp"
#include "registry/registry.hpp"
#include "registry/rotorcraft.hpp"
#include "verify/run/run.hpp"
#include "verify/config/scenario.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace {

const verify::CheckResult& check(const verify::RunData& r, const std::string& name) {
  for (const auto& c : r.checks)
    if (c.name == name) return c;
  throw std::runtime_error("no check " + name);
}
bool has_check(const verify::RunData& r, const std::string& name) {
  for (const auto& c : r.checks)
    if (c.name == name) return true;
  return false;
}

verify::RunData sampled(const std::string& scenario, double rate, double delay) {
  verify::RunOptions opt;
  opt.control_rate = rate;
  opt.control_delay = delay;
  return verify::run_scenario(verify::builtin_scenario("sls", scenario), opt);
}

TEST(Sampled, HeldInputJumpStopsTheRun) {
  verify::Scenario sc = verify::builtin_scenario("sls", "stabilize");
  verify::RunOptions opt;
  opt.control_rate = 50.0;
  const verify::RunData ok = verify::run_scenario(sc, opt);
  EXPECT_TRUE(ok.completed) << ok.stop_reason;
  sc.thresholds["thrust"] = 18.0;  // the thrust starts at 18.79 N and dips to 17.61 N (t = 1.31 s)
  const verify::RunData continuous = verify::run_scenario(sc, {});
  ASSERT_FALSE(continuous.completed);
  const verify::RunData r = verify::run_scenario(sc, opt);
  ASSERT_FALSE(r.completed) << "the held thrust fell below 18 N and the run went on";
  EXPECT_NE(r.stop_reason.find("domain indicator thrust fell below its threshold at t = "), std::string::npos) << r.stop_reason;
  // At the first sample whose thrust is below 18 N: a sample instant, within a period of where the
  // continuous loop's thrust crosses 18 N (t = 0.3869 s), once in the record, holding that thrust.
  EXPECT_NEAR(r.t_end * 50.0, std::round(r.t_end * 50.0), 1e-9);
  EXPECT_NEAR(r.t_end, continuous.t_end, 0.02);
  ASSERT_GE(r.t.size(), 2u);
  EXPECT_LT(r.t[r.t.size() - 2], r.t.back());
  EXPECT_LT(r.u(r.u.rows() - 1, 0), 18.0);
  EXPECT_LT(r.margins.at("thrust").back(), 18.0);
}

TEST(Sampled, NoJumpStopOnSoundLoops) {
  for (const std::string& model : registry::model_names())
    for (const std::string& name : verify::default_scenario_names(model))
      for (double delay : {0.0, 1.0}) {
        SCOPED_TRACE(model + "/" + name + ", delay " + std::to_string(delay));
        const verify::RunData r = verify::run_scenario(verify::builtin_scenario(model, name), [&] {
          verify::RunOptions o;
          o.control_rate = 100.0;
          o.control_delay = delay;
          return o;
        }());
        EXPECT_TRUE(r.completed) << r.stop_reason;
      }
}

// The sampled loop's integrator is qsfv's own Dormand–Prince (Method::erk); ARKODE's ERKStep runs
// the same table with its own step control. Every check's value agrees to well below what any limit
// resolves, on a smooth loop and on one that saturates the rotors through PX4's allocation.
TEST(Sampled, OwnIntegratorAgreesWithArkode) {
  struct Case {
    const char* scenario;
    double rate;
    bool px4;
  };
  for (const Case& c : {Case{"figure8", 100.0, false}, Case{"figure8", 250.0, false}, Case{"stabilize-aggressive", 100.0, true}}) {
    SCOPED_TRACE(std::string(c.scenario) + " at " + std::to_string(c.rate) + " Hz");
    verify::RunOptions opt;
    opt.control_rate = c.rate;
    if (c.px4) opt.actuator = verify::ActuatorKind::px4;
    const verify::RunData own = verify::run_scenario(verify::builtin_scenario("sls", c.scenario), opt);
    opt.method = "arkode-erk";
    const verify::RunData ark = verify::run_scenario(verify::builtin_scenario("sls", c.scenario), opt);
    EXPECT_EQ(own.solver.method, "erk");
    ASSERT_EQ(own.completed, ark.completed);
    ASSERT_EQ(own.checks.size(), ark.checks.size());
    for (std::size_t i = 0; i < own.checks.size(); ++i) {
      SCOPED_TRACE(own.checks[i].name);
      EXPECT_EQ(own.checks[i].pass, ark.checks[i].pass);
      EXPECT_NEAR(own.checks[i].value, ark.checks[i].value, 1e-6 * std::abs(ark.checks[i].value) + 1e-9);
    }
    EXPECT_TRUE(check(own, "energy").pass);
    // One root evaluation per step (the restart takes the jump check's values); ERKStep's ~1.8.
    EXPECT_LE(own.solver.root_evals, own.solver.steps + 10);
    EXPECT_GT(ark.solver.root_evals, own.solver.root_evals);
  }
}

TEST(Sampled, ZohConvergesToContinuous) {
  double prev = 0;
  for (double f : {200.0, 400.0, 800.0}) {
    const verify::RunData r = sampled("stabilize", f, 0.0);
    ASSERT_TRUE(r.completed) << r.stop_reason;
    const double dev = check(r, "degradation").value;
    std::printf("ZOH %g Hz: max |y - y_ideal| = %.4g\n", f, dev);
    if (prev > 0) {
      const double order = std::log2(prev / dev);
      EXPECT_GT(order, 0.7) << "at " << f << " Hz";
      EXPECT_LT(order, 1.3) << "at " << f << " Hz";
    }
    prev = dev;
  }
}

TEST(Sampled, DelayDegrades) {
  const double d0 = check(sampled("stabilize", 50.0, 0.0), "degradation").value;
  const double d1 = check(sampled("stabilize", 50.0, 1.0), "degradation").value;
  std::printf("50 Hz: delay 0 -> %.4g, delay 1 -> %.4g\n", d0, d1);
  EXPECT_GT(d1, 1.5 * d0);
}

TEST(Sampled, OneQsfEvaluationPerSample) {
  const verify::RunData r = sampled("stabilize", 50.0, 1.0);
  EXPECT_FALSE(r.ideal);
  EXPECT_EQ(r.loop, "ZOH 50 Hz, delay 1 period");
  EXPECT_EQ(r.control_samples, 750);  // 15 s × 50 Hz: t = 0, 0.02, …, 14.98
  // Every 50 Hz sample falls on a 100 Hz log instant, whose evaluation of the same (t, x) it takes.
  EXPECT_EQ(r.solver.qsf_evals_rhs, 0);
  EXPECT_EQ(r.solver.qsf_evals_log, static_cast<long>(r.t.size()) + 1);  // + the start's (setup.hpp initial_state)
  EXPECT_EQ(r.solver.qsf_evals, r.solver.qsf_evals_log);
  EXPECT_EQ(r.solver.qsf_evals_roots, 0);
  // 75 Hz: two of three samples fall between log instants and evaluate the QSF themselves.
  const verify::RunData r75 = sampled("stabilize", 75.0, 1.0);
  EXPECT_EQ(r75.control_samples, 1125);
  EXPECT_EQ(r75.solver.qsf_evals_rhs, 750);
  EXPECT_FALSE(has_check(r, "linearity"));
  EXPECT_FALSE(has_check(r, "decay"));
  EXPECT_TRUE(has_check(r, "tracking_rms"));
  // The logged input is the held one: piecewise constant over the 0.02 s periods (log at 100 Hz).
  EXPECT_EQ(r.u.row(3), r.u.row(4));  // t = 0.03 and 0.04 s: both hold the sample of t = 0.02 s (delay 1)
  EXPECT_NE(r.u.row(4), r.u.row(5));
}

TEST(Sampled, TrackingRmsAgainstItsLimit) {
  verify::Scenario sc = verify::builtin_scenario("sls", "stabilize");
  verify::RunOptions opt;
  opt.control_rate = 50.0;
  const double rms = check(verify::run_scenario(sc, opt), "tracking_rms").value;
  EXPECT_GT(rms, 0.01);  // the 15 s recovery from the initial offset dominates it
  EXPECT_LT(rms, 1.0);
  sc.limits["tracking_rms"] = 2 * rms;
  EXPECT_TRUE(check(verify::run_scenario(sc, opt), "tracking_rms").pass);
  sc.limits["tracking_rms"] = rms / 2;  // planted: a limit below the measured RMS
  const verify::RunData bad = verify::run_scenario(sc, opt);
  EXPECT_FALSE(check(bad, "tracking_rms").pass);
  EXPECT_FALSE(bad.pass);
}

TEST(Mismatch, IsRecordedAndMeasured) {
  verify::Scenario sc = verify::builtin_scenario("sls", "stabilize");
  verify::RunOptions opt;
  opt.plant_params.push_back(verify::parse_plant_override("m_L=+20%"));
  const verify::RunData r = verify::run_scenario(sc, opt);
  ASSERT_EQ(r.plant_params.size(), 1u);
  EXPECT_DOUBLE_EQ(r.plant_params[0].second, 0.16 * 1.2);
  EXPECT_FALSE(r.ideal);
  EXPECT_NE(r.loop.find("plant m_L = 0.192 (controller 0.16)"), std::string::npos) << r.loop;
  EXPECT_FALSE(has_check(r, "linearity"));
  const double dev = check(r, "degradation").value;
  // A heavier load than the controller assumes: the loop departs by centimetres (8.4 cm measured,
  // above the default limit of 5 cm — a finding, not a defect of the check).
  EXPECT_GT(dev, 0.01);
  EXPECT_LT(dev, 0.5);
  std::printf("m_L +20%%: max |y - y_ideal| = %.4g\n", dev);
  // The same run against a limit above and below the measured departure: passes, then fails.
  sc.limits["degradation"] = 2 * dev;
  EXPECT_TRUE(check(verify::run_scenario(sc, opt), "degradation").pass);
  sc.limits["degradation"] = dev / 2;
  const verify::RunData bad = verify::run_scenario(sc, opt);
  EXPECT_FALSE(check(bad, "degradation").pass);
  EXPECT_FALSE(bad.pass);
}

TEST(Ideal, RunUnchanged) {
  const verify::RunData r = verify::run_scenario(verify::builtin_scenario("sls", "stabilize"), {});
  EXPECT_TRUE(r.ideal);
  EXPECT_EQ(r.loop, "continuous");
  EXPECT_TRUE(has_check(r, "linearity"));
  EXPECT_FALSE(has_check(r, "degradation"));
  EXPECT_TRUE(r.pass);
}

void expect_input_error(const verify::RunOptions& opt, const std::string& fragment) {
  try {
    (void)verify::run_scenario(verify::builtin_scenario("sls", "stabilize"), opt);
    ADD_FAILURE() << "no error for " << fragment;
  } catch (const verify::InputError& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(BadLoopOptions, ExitTwoNamingTheOption) {
  verify::RunOptions o;
  o.control_rate = -5;
  expect_input_error(o, "--control-rate");
  o.control_rate = 1e6;
  expect_input_error(o, "--control-rate");
  o = {};
  o.control_delay = 1;
  expect_input_error(o, "a delay needs a control rate");
  o.control_rate = 50;
  o.control_delay = -1;
  expect_input_error(o, "--control-delay");
  o = {};
  o.plant_params.push_back(verify::parse_plant_override("m_X=1"));
  expect_input_error(o, "--plant-param m_X=1: unknown parameter of model sls (known: m_Q, m_L");
  o = {};
  o.plant_params.push_back(verify::parse_plant_override("m_L=-200%"));
  expect_input_error(o, "--plant-param m_L=-200%: ");
  for (const char* text : {"m_L=20%", "m_L=0.2x", "m_L=", "=1", "m_L=+inf%", "m_L=nan"})
    EXPECT_CONTAINS(qsfv_test::input_error([&] { (void)verify::parse_plant_override(text); }),
                    std::string("--plant-param ") + text + ": expected NAME=VALUE or NAME=+P% / NAME=-P%");
}

TEST(BadLoopOptions, ScenarioControlField) {
  const std::string base = verify::builtin_scenario_text("sls", "stabilize");
  auto with = [&](const std::string& control) {
    std::string t = base;
    t.insert(t.find('{') + 1, "\"control\": " + control + ",");
    return t;
  };
  EXPECT_NO_THROW((void)verify::parse_scenario(with(R"({"rate": 50, "delay": 0.5})"), "x.json"));
  EXPECT_THROW((void)verify::parse_scenario(with(R"({"rate": 50, "lag": 1})"), "x.json"), verify::InputError);
  try {
    (void)verify::parse_scenario(with(R"({"rate": -3})"), "x.json");
    ADD_FAILURE();
  } catch (const verify::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("x.json: field 'control.rate'"), std::string::npos) << e.what();
  }
}

TEST(ClippedMixer, NeverOutsideAndIdentityInside) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> thrust(0, 45), torque(-0.4, 0.4);
  int clipped = 0, inside = 0;
  for (int k = 0; k < 20000; ++k) {
    const Eigen::Vector4d u(thrust(rng), torque(rng), torque(rng), torque(rng));
    bool was_clipped = false;
    const Eigen::Vector4d a = registry::rotorcraft::allocated_input(registry::rotorcraft::iris_rotors(), u, {}, &was_clipped);
    const Eigen::Vector4d rc = registry::rotorcraft::iris_rotors().commands(a);
    EXPECT_GE(rc.minCoeff(), -1e-12);
    EXPECT_LE(rc.maxCoeff(), 1 + 1e-12);
    const Eigen::Vector4d rc_cmd = registry::rotorcraft::iris_rotors().commands(u);
    const bool in = rc_cmd.minCoeff() >= 0 && rc_cmd.maxCoeff() <= 1;
    EXPECT_EQ(was_clipped, !in);
    if (in) {
      EXPECT_EQ(a, u);  // bit for bit
    }
    (in ? inside : clipped)++;
  }
  EXPECT_GT(clipped, 1000);
  EXPECT_GT(inside, 1000);
}

TEST(ClippedMixer, Figure8IsTheIdealRunWhenNothingClips) {
  verify::RunOptions opt;
  opt.actuator = verify::ActuatorKind::clip;
  const verify::Scenario sc = verify::builtin_scenario("sls", "figure8");
  const verify::RunData r = verify::run_scenario(sc, opt), ideal = verify::run_scenario(sc, {});
  EXPECT_FALSE(r.ideal);
  EXPECT_NE(r.loop.find("rotor commands clipped to [0, 1]"), std::string::npos);
  EXPECT_EQ(r.y, ideal.y);  // commands stay in [0.76, 0.99]: the identity, bit for bit
  EXPECT_EQ(check(r, "degradation").value, 0.0);
}

TEST(ClippedMixer, AggressiveRunSaturatesAndIsTimed) {
  verify::RunOptions opt;
  opt.actuator = verify::ActuatorKind::clip;
  const verify::RunData r = verify::run_scenario(verify::builtin_scenario("sls", "stabilize-aggressive"), opt);
  const auto sat = check(r, "saturation").extra["saturation_time_s"].get<std::vector<double>>();
  ASSERT_EQ(sat.size(), 4u);
  double total = 0;
  for (double s : sat) total += s;
  EXPECT_GT(total, 0.0);
  // Saturating is the actuator's job: the verdict is how long (a short burst at the start here).
  EXPECT_GT(check(r, "saturation").value, 0.0);
  EXPECT_NEAR(check(r, "saturation").extra["saturated_s"].get<double>(), check(r, "saturation").value * 10.0, 1e-9);
  EXPECT_GT(check(r, "degradation").value, 1e-4);  // and the clipped loop departs from the ideal one
  std::printf("stabilize-aggressive, clip: saturation %.3g %.3g %.3g %.3g s, degradation %.4g, %s\n", sat[0], sat[1],
              sat[2], sat[3], check(r, "degradation").value, r.completed ? "completed" : r.stop_reason.c_str());
}

TEST(ClippedMixer, RefusedForModelsWithoutRotors) {
  verify::RunOptions opt;
  opt.actuator = verify::ActuatorKind::px4;
  try {
    (void)verify::run_scenario(verify::builtin_scenario("car", "thesis-circle"), opt);
    ADD_FAILURE();
  } catch (const verify::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--actuator: 'px4' needs a rotor model; car has no rotors"), std::string::npos)
        << e.what();
  }
}

}  // namespace
