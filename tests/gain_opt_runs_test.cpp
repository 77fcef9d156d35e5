// tests/gain_opt_runs_test.cpp — gain_opt with real CVODE runs: the constraints reject a
// saturating SLS candidate, the car job end to end (files, history schema, the gains file
// round-tripping into verify), the same seed giving the same result, and the CLI's exit codes.
#include "test_util.hpp"
#include "gain_opt/driver.hpp"
#include "gain_opt/objective.hpp"
#include "core/h5io.hpp"
#include "verify/run/run.hpp"
#include "verify/config/scenario.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <sys/wait.h>
#include <unistd.h>
#include <filesystem>
#include <fstream>

namespace {

namespace fs = std::filesystem;
using gain_opt::Poles;

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("qsfv_gain_opt_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

const verify::CheckResult& check(const verify::RunData& r, const std::string& name) {
  for (const auto& c : r.checks)
    if (c.name == name) return c;
  throw std::runtime_error("no check " + name);
}

Poles all_poles(double p) { return {Poles::value_type(6, p), Poles::value_type(6, p), {p, p}, {p, p}}; }

TEST(GainOptRuns, ConstraintsRejectASaturatingCandidate) {
  gain_opt::GainProblem P({verify::builtin_scenario("sls", "stabilize")}, gain_opt::ObjectiveSpec{}, {});
  P.calibrate();
  const auto names = P.constraint_names();
  ASSERT_EQ(names, (std::vector<std::string>{"stabilize.completed", "stabilize.margins", "stabilize.rotor"}));
  // The scenario's own poles (−1.5, −2 for yaw) keep the rotors inside [0.01, 0.99] …
  const auto ok = P.assess(P.run_all(std::nullopt));
  EXPECT_TRUE(gain_opt::is_feasible(ok, 0.0)) << ok.constraints[2];
  // … the stabilize-aggressive poles (all −2) drive rotor 3 above 1 at t = 0: infeasible.
  const auto m = P.run_all(all_poles(-2.0));
  ASSERT_TRUE(m[0][0].ok);
  EXPECT_GT(m[0][0].rotor_max, 1.0);
  const auto bad = P.assess(m);
  EXPECT_GT(bad.constraints[2], 0.0);
  EXPECT_FALSE(gain_opt::is_feasible(bad, 0.0));
  // The rotor constraint is the distance to the allowed band.
  EXPECT_NEAR(bad.constraints[2], m[0][0].rotor_max - 0.99, 1e-12);
}

TEST(GainOptRuns, FailedRunsBecomeConstraintViolations) {
  gain_opt::GainProblem P({verify::builtin_scenario("car", "thesis-circle")}, gain_opt::ObjectiveSpec{}, {});
  P.calibrate();
  // y1's pole far beyond |λ1|·0.5 < 1/300: δ1 = ẏ1 crosses zero, the run stops at the indicator.
  const auto m = P.run_all(Poles{{-0.05}, {-0.02, -0.02, -0.02}});
  ASSERT_TRUE(m[0][0].ok);
  EXPECT_FALSE(m[0][0].completed);
  const auto e = P.assess(m);
  EXPECT_GT(e.constraints[0], 0.0);  // completed
  EXPECT_GE(e.objective, P.spec().failure_objective);
  EXPECT_FALSE(e.note.empty());
}

gain_opt::Config car_config(const fs::path& out, unsigned seed, int evals) {
  gain_opt::Config c;
  c.model = "car";
  c.scenarios = {"thesis-circle"};  // the scenario whose defaults violate φ_max (circle-on-track passes)
  c.algorithm = "isres+cobyla";
  c.max_evals = evals;
  c.seed = seed;
  c.out_dir = out.string();
  c.plot = false;
  c.progress = false;
  return c;
}

TEST(GainOptRuns, CarEndToEndAndGainsRoundTripIntoVerify) {
  const fs::path out = temp_dir("car");
  const gain_opt::Outcome o = gain_opt::run(car_config(out, 1, 45));
  ASSERT_TRUE(o.result.feasible) << "no feasible car gains in 45 evaluations";
  EXPECT_EQ(o.result.history.size(), 45u);
  // The defaults reach |φ| ≈ 87.7° > 85°: infeasible; the optimum respects φ_max.
  EXPECT_GT(o.default_metrics[0][0].bound_max, 85.0 * M_PI / 180);
  EXPECT_FALSE(gain_opt::is_feasible(o.default_eval, 0.0));
  ASSERT_TRUE(fs::exists(o.gains_path));
  ASSERT_TRUE(fs::exists(o.history_path));
  ASSERT_TRUE(fs::exists(o.summary_path));

  // verify reads the gains file, and with those poles the constrained checks pass.
  const verify::GainsFile g = verify::load_gains_file(o.gains_path);
  EXPECT_EQ(g.model, "car");
  EXPECT_EQ(g.poles, o.best_poles);
  verify::RunOptions opt;
  opt.poles = g.poles;
  const verify::RunData r = verify::run_scenario(verify::builtin_scenario("car", "thesis-circle"), opt);
  EXPECT_TRUE(r.completed) << r.stop_reason;
  EXPECT_TRUE(check(r, "inputs").pass) << check(r, "inputs").detail;    // |φ| ≤ 85°
  EXPECT_TRUE(check(r, "margins").pass) << check(r, "margins").detail;  // δ1, cos θ, cos φ, σ_min
  EXPECT_TRUE(check(r, "linearity").pass);
  EXPECT_LT(std::abs(g.poles[0][0].real()) * 0.5, 1.0 / 300.0);  // the δ1 condition of MODEL-NOTES

  // History schema qsfv-gainopt/1.
  const core::h5::Reader h(o.history_path);
  EXPECT_EQ(h.attr_string("/", "format"), "qsfv-gainopt/1");
  EXPECT_EQ(h.attr_string("/", "model"), "car");
  const auto params = h.dataset("/history/params");
  EXPECT_EQ(params.shape, (std::vector<std::size_t>{45, 2}));
  EXPECT_EQ(h.dataset("/history/objective").shape, (std::vector<std::size_t>{45}));
  EXPECT_EQ(h.dataset("/history/constraints").shape, (std::vector<std::size_t>{45, 3}));
  EXPECT_EQ(h.dataset("/history/feasible").shape, (std::vector<std::size_t>{45}));
  EXPECT_EQ(h.attr_string("/history/constraints", "names"), "thesis-circle.completed,thesis-circle.margins,thesis-circle.phi_max");
  const auto best = static_cast<std::size_t>(h.attr_int("/best", "index"));
  EXPECT_DOUBLE_EQ(h.dataset("/history/feasible").data.at(best), 1.0);
  EXPECT_NEAR(params.data.at(best * 2), -g.poles[0][0].real(), 1e-12);
  // No temporary files are left behind.
  for (const auto& e : fs::directory_iterator(out)) EXPECT_NE(e.path().extension(), ".tmp") << e.path();
  fs::remove_all(out);
}

TEST(GainOptRuns, SameSeedSameResult) {
  const fs::path a = temp_dir("seed_a"), b = temp_dir("seed_b");
  const auto oa = gain_opt::run(car_config(a, 7, 25)), ob = gain_opt::run(car_config(b, 7, 25));
  EXPECT_EQ(oa.best_poles, ob.best_poles);
  ASSERT_EQ(oa.result.history.size(), ob.result.history.size());
  for (std::size_t i = 0; i < oa.result.history.size(); ++i) {
    EXPECT_EQ(oa.result.history[i].u, ob.result.history[i].u) << i;
    EXPECT_EQ(oa.result.history[i].eval.objective, ob.result.history[i].eval.objective) << i;
  }
  fs::remove_all(a);
  fs::remove_all(b);
}

TEST(GainOptRuns, BadInputIsReported) {
  const fs::path d = temp_dir("bad");
  const std::string obj = (d / "objective.json").string();
  std::ofstream(obj) << "{\"weights\": {\"ise\": 1, \"speed\": 2}}";
  auto c = car_config(d, 1, 5);
  c.objective_file = obj;
  try {
    gain_opt::run(c);
    FAIL() << "expected InputError";
  } catch (const verify::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("weights.speed"), std::string::npos) << e.what();
  }
  const std::string pert = (d / "perturb.json").string();
  std::ofstream(pert) << "{\"params\": [{\"wheelbase\": 1.1}]}";
  c.objective_file.clear();
  c.perturb_file = pert;
  EXPECT_THROW(gain_opt::run(c), verify::InputError);
  c.perturb_file.clear();
  c.algorithm = "isres+lbfgs";
  EXPECT_THROW(gain_opt::run(c), verify::InputError);
  fs::remove_all(d);
}

TEST(GainOptRuns, PerturbedPlantsAreEvaluatedWorstCase) {
  const fs::path d = temp_dir("perturb");
  const std::string pert = (d / "perturb.json").string();
  std::ofstream(pert) << "{\"params\": [{\"l\": 1.1}, {\"l\": 0.9}]}";
  auto c = car_config(d, 1, 8);
  c.perturb_file = pert;
  const auto o = gain_opt::run(c);
  ASSERT_EQ(o.plant_labels.size(), 3u);
  EXPECT_EQ(o.plant_labels[1], "l=1.1");
  ASSERT_EQ(o.best_metrics[0].size(), 3u);
  for (const auto& m : o.best_metrics[0]) EXPECT_TRUE(m.ok) << m.error;
  // The constraint is the worst over the plants.
  double worst = -1e300;
  for (const auto& m : o.best_metrics[0]) worst = std::max(worst, m.bound_max - 85.0 * M_PI / 180);
  EXPECT_DOUBLE_EQ(o.result.best.constraints[2], worst);
  fs::remove_all(d);
}

TEST(GainOptRuns, ShippedExampleFilesParseAndResolve) {
  const fs::path ex = fs::path(QSFV_SOURCE_DIR) / "gain_opt" / "examples";
  const auto def = gain_opt::load_objective_file((ex / "objective-default.json").string());
  const gain_opt::ObjectiveSpec builtin;
  EXPECT_EQ(def.w_ise, builtin.w_ise);
  EXPECT_EQ(def.w_settling, builtin.w_settling);
  EXPECT_EQ(def.w_effort, builtin.w_effort);
  EXPECT_EQ(def.rotor_margin, builtin.rotor_margin);
  EXPECT_EQ(def.percentile, builtin.percentile);
  EXPECT_EQ(def.max_failing, builtin.max_failing);
  EXPECT_EQ(def.input_bound.has_value(), builtin.input_bound.has_value());
  const gain_opt::GainProblem car({verify::builtin_scenario("car", "thesis-circle")},
                                  gain_opt::load_objective_file((ex / "car-objective-complex.json").string()), {});
  ASSERT_EQ(car.parameterization().dimension(), 3);
  EXPECT_EQ(car.parameterization().params()[1].name, "chain1.omega");
  EXPECT_EQ(car.parameterization().params()[2].name, "chain1.zeta");
  const gain_opt::GainProblem sls({verify::builtin_scenario("sls", "stabilize")},
                                  gain_opt::load_objective_file((ex / "sls-objective-spread.json").string()),
                                  gain_opt::load_perturb_file((ex / "sls-perturb.json").string()));
  EXPECT_EQ(sls.parameterization().dimension(), 6);
  ASSERT_EQ(sls.plants().size(), 4u);
  EXPECT_FALSE(sls.plants()[1].matched);
  EXPECT_EQ(sls.plants()[1].params.at("m_L"), 0.192);
  // The start point reproduces the scenario's poles where the parameterization can.
  const auto p0 = sls.parameterization().poles(sls.start());
  EXPECT_NEAR(p0[0][0].real(), -1.5, 1e-12);
  EXPECT_NEAR(p0[0][5].real(), -1.5, 1e-12);
  EXPECT_NEAR(p0[3][0].real(), -2.0, 1e-12);
}

TEST(GainOptRuns, CommandLineExitCodes) {
  const char* bd = std::getenv("QSFV_BUILD_DIR");
  if (!bd || !fs::exists(fs::path(bd) / "gain_opt")) GTEST_FAIL() << "gain_opt executable not found (QSFV_BUILD_DIR)";
  const fs::path d = temp_dir("cli");
  const std::string exe = (fs::path(bd) / "gain_opt").string();
  auto run = [&](const std::string& args) {
    return qsfv_test::shell(exe + " " + args + " >" + (d / "log").string() + " 2>&1");
  };
  EXPECT_EQ(run("--help"), 0);
  EXPECT_EQ(run("--model boat"), 2);
  EXPECT_EQ(run("--model car --scenario nowhere"), 2);
  EXPECT_EQ(run("--model car --objective " + (d / "missing.json").string()), 2);
  // The car's default scenarios include thesis-circle, whose final error cannot meet 1 mm in 400 s
  // under the δ₁ limit (MODEL-NOTES): a feasible optimum, but verify rejects it — exit 1, named.
  EXPECT_EQ(run("--model car --algorithm cobyla --max-evals 30 --no-plot --quiet --out " + d.string()), 1);
  EXPECT_TRUE(fs::exists(d / "car-gains.json"));  // written for inspection
  const std::string log = qsfv_test::slurp(d / "log");
  EXPECT_NE(log.find("the optimized design fails verify's checks (thesis-circle: "), std::string::npos) << log;
  EXPECT_NE(log.find("tracking_final"), std::string::npos) << log;
  const nlohmann::json sum = nlohmann::json::parse(qsfv_test::slurp(d / "car-summary.json"));
  EXPECT_FALSE(sum.at("verify_pass").get<bool>());
  // On the scenario the car can fly, the optimum passes verify: exit 0 and the next-step line.
  EXPECT_EQ(run("--model car --scenario circle-on-track --algorithm cobyla --max-evals 12 --no-plot --out " +
                (d / "ok").string()),
            0);
  const std::string ok = qsfv_test::slurp(d / "log");
  // The hint runs as printed from any directory: the verify binary beside gain_opt, by absolute path.
  const std::string verify_abs = fs::weakly_canonical(fs::path(bd) / "verify").string();
  EXPECT_NE(ok.find("next: " + verify_abs + " --model car --scenario circle-on-track --gains"), std::string::npos) << ok;
  // verify accepts the file (its tracking check fails for the car, see MODEL-NOTES: exit 1, not 2).
  const fs::path verify_exe = fs::path(bd) / "verify";
  if (fs::exists(verify_exe)) {
    const int rc = qsfv_test::shell(verify_exe.string() + " --model car --quiet --gains " + (d / "car-gains.json").string() +
                                    " --out " + (d / "v").string() + " >/dev/null 2>&1");
    EXPECT_NE(rc, 2);
  }
  fs::remove_all(d);
}


// The README's line `./qsfv gain_opt --model sls && ./qsfv verify --model sls --gains
// qsfv-out/gain_opt/sls-gains.json`, as printed, from a fresh directory (a decay
// check that failed the design gain_opt hands over, near six-fold −2.18, is caught here). ≈ 30 s on 2 cores.
TEST(GainOptRuns, ReadmeLinePassesAsPrinted) {
  const char* bd = std::getenv("QSFV_BUILD_DIR");
  if (!bd || !fs::exists(fs::path(bd) / "gain_opt")) GTEST_FAIL() << "gain_opt executable not found (QSFV_BUILD_DIR)";
  const fs::path d = temp_dir("readme");
  const std::string b(bd);
  const std::string cmd = "cd '" + d.string() + "' && '" + b + "/gain_opt' --model sls > go.log 2>&1 && '" + b +
                          "/verify' --model sls --gains qsfv-out/gain_opt/sls-gains.json > v.log 2>&1";
  EXPECT_EQ(qsfv_test::shell(cmd), 0) << qsfv_test::slurp(d / "go.log") << qsfv_test::slurp(d / "v.log");
  EXPECT_NE(qsfv_test::slurp(d / "v.log").find("all checks pass"), std::string::npos);
  fs::remove_all(d);
}

}  // namespace
