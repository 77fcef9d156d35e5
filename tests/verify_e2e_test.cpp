// tests/verify_e2e_test.cpp — the `verify` job end to end.
//
// Through the library (verify::run_scenario):
//   * the default built-in set: sls/stabilize and sls/figure8 pass every check (linearity ≤ 1e−7,
//     energy ≤ 1e−9); car/thesis-circle is a documented finding — it FAILS tracking and inputs
//     (|φ| reaches 87.7°, final y1 error 0.5·e^{−2} = 0.068 with the pole −0.005 that δ1 ≠ 0
//     forces) and passes everything else; the values are asserted so that a change shows up
//   * sls/stabilize-aggressive fails `inputs`, naming the time and the rotor
//   * a controller whose model differs from the plant (m_L + 5 %) fails `linearity`
//   * runs into δ1 = 0 stop on the right indicator: thesis-circle with the y1 pole at −0.05
//     stops on cos_phi (the steering reaches 90° before δ1 reaches 0); a straight line whose
//     reference reverses stops on delta1 at t = π (regression: the crossing of |δ1| through 0
//     inside one step used to be missed)
//   * the HDF5 run file (`qsfv-run/1`): every dataset and attribute with the right shapes
//   * the JSON summary's keys
// Through the built executable ($QSFV_BUILD_DIR/verify, set by CTest):
//   * `verify --model sls` exits 0 and writes both runs; `verify --model car` exits 1 (the
//     finding) and writes its files; no temporary files are left.
#include "test_util.hpp"
#include "core/h5io.hpp"
#include "verify/run/run.hpp"
#include "verify/config/scenario.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace {

using qsfv_test::check;
using qsfv_test::slurp;

namespace fs = std::filesystem;

/// "YYYY-MM-DDTHH:MM:SSZ" (what core::iso8601_now writes). Checked by hand: GCC 12's <regex>
/// trips -Wmaybe-uninitialized under -O2 with the sanitizers (a libstdc++ false positive).
bool is_iso8601_utc(const std::string& s) {
  static const char pattern[] = "dddd-dd-ddTdd:dd:ddZ";
  if (s.size() != sizeof pattern - 1) return false;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (pattern[i] == 'd' ? !(s[i] >= '0' && s[i] <= '9') : s[i] != pattern[i]) return false;
  return true;
}
using verify::CheckResult;
using verify::RunData;
using verify::RunOptions;

std::set<std::string> failing(const RunData& r) {
  std::set<std::string> s;
  for (const auto& c : r.checks)
    if (!c.pass) s.insert(c.name);
  return s;
}

std::set<std::string> check_names(const RunData& r) {
  std::set<std::string> s;
  for (const auto& c : r.checks) s.insert(c.name);
  return s;
}

std::string describe(const RunData& r) {
  std::ostringstream os;
  os << r.model << "/" << r.scenario << (r.completed ? "" : " (stopped: " + r.stop_reason + ")") << "\n";
  for (const auto& c : r.checks)
    os << "  " << c.name << " " << c.value << " " << c.relation << " " << c.limit << (c.pass ? " ok " : " FAIL ")
       << c.detail << "\n";
  return os.str();
}

RunData run_builtin(const std::string& model, const std::string& name, const RunOptions& opt = {}) {
  return verify::run_scenario(verify::builtin_scenario(model, name), opt);
}

using qsfv_test::TempDir;

std::vector<std::string> files_in(const fs::path& dir) {
  std::vector<std::string> v;
  if (!fs::exists(dir)) return v;
  for (const auto& e : fs::directory_iterator(dir)) v.push_back(e.path().filename().string());
  std::sort(v.begin(), v.end());
  return v;
}

using qsfv_test::ExeResult;
using qsfv_test::run_verify;
using qsfv_test::verify_exe;

// ---------------------------------------------------------------------------------------------
// The built-in set.

TEST(VerifyBuiltins, DefaultSetsAreAsDocumented) {
  EXPECT_EQ(verify::default_scenario_names("car"), (std::vector<std::string>{"thesis-circle", "circle-on-track"}));
  EXPECT_EQ(verify::default_scenario_names("sls"), (std::vector<std::string>{"stabilize", "figure8"}));
  const auto sls = verify::builtin_scenario_names("sls");
  EXPECT_NE(std::find(sls.begin(), sls.end(), "stabilize-aggressive"), sls.end());
  for (const auto& model : {"car", "sls"})
    for (const auto& name : verify::builtin_scenario_names(model)) {
      const auto sc = verify::builtin_scenario(model, name);
      EXPECT_EQ(sc.name, name);
      EXPECT_EQ(sc.model, model);
      EXPECT_EQ(sc.source, std::string("builtin:") + model + "/" + name);
      EXPECT_EQ(sc.rtol, 1e-10);
      EXPECT_EQ(sc.atol, 1e-12);
    }
}

TEST(VerifyBuiltins, SlsStabilizePassesAllChecks) {
  const RunData r = run_builtin("sls", "stabilize");
  SCOPED_TRACE(describe(r));
  EXPECT_TRUE(r.completed);
  EXPECT_EQ(r.t_end, 15.0);
  EXPECT_EQ(check_names(r),
            (std::set<std::string>{"completed", "linearity", "decay", "tracking_final", "inputs", "margins", "energy"}));
  EXPECT_TRUE(failing(r).empty());
  EXPECT_TRUE(r.pass);
  EXPECT_LE(check(r, "linearity").value, 1e-7);
  EXPECT_LE(check(r, "energy").value, 1e-9);
  EXPECT_LE(check(r, "decay").value, 1e-3);  // identified vs designed poles: 6.0e-5 (tests/verify_decay_test.cpp)
  EXPECT_EQ(r.orders, (std::vector<int>{6, 6, 2, 2}));
  EXPECT_EQ(r.output, "centre");
  // Realizable: every rotor command inside [0, 1] at every sample.
  EXPECT_GE(r.rotor.minCoeff(), 0.0);
  EXPECT_LE(r.rotor.maxCoeff(), 1.0);
  // Thesis 7.2: the set-point error decays to 2 % within seconds.
  const auto& t2 = check(r, "decay").extra.at("t_2pct");
  ASSERT_TRUE(t2.is_number());
  EXPECT_GT(t2.get<double>(), 1.0);
  EXPECT_LT(t2.get<double>(), 15.0);
}

TEST(VerifyBuiltins, SlsFigure8PassesAllChecks) {
  const RunData r = run_builtin("sls", "figure8");
  SCOPED_TRACE(describe(r));
  EXPECT_TRUE(r.completed);
  EXPECT_EQ(r.t_end, 40.0);
  EXPECT_EQ(r.t.size(), 4001u);  // 100 Hz over 40 s, both ends
  EXPECT_TRUE(failing(r).empty());
  EXPECT_TRUE(r.pass);
  EXPECT_LE(check(r, "linearity").value, 1e-7);
  EXPECT_LE(check(r, "energy").value, 1e-9);
  EXPECT_LE(check(r, "tracking_final").value, 1e-6);
  EXPECT_GE(r.rotor.minCoeff(), 0.0);
  EXPECT_LE(r.rotor.maxCoeff(), 1.0);
}

// Finding (thesis ch. 5.3): δ1 = ẏ1 = ẏ_d1 + k1 (y_d1 − y1) must not cross 0, which with the
// thesis' x0 (e1(0) = 0.5) and ẏ_d1(0) = 1/300 forces |k1| < 1/150; the built-in pole −0.005
// leaves e1(400) = 0.5 e^{−2} = 0.0677 > 1e−3, and on the way the steering reaches 87.7°
// (> the 85° limit). Everything else holds.
TEST(VerifyBuiltins, CarThesisCircleFindingFailsTrackingAndInputs) {
  const RunData r = run_builtin("car", "thesis-circle");
  SCOPED_TRACE(describe(r));
  EXPECT_TRUE(r.completed);
  EXPECT_EQ(r.t_end, 400.0);
  EXPECT_EQ(r.orders, (std::vector<int>{1, 3}));
  EXPECT_EQ(failing(r), (std::set<std::string>{"tracking_final", "inputs"}));
  EXPECT_FALSE(r.pass);
  EXPECT_LE(check(r, "linearity").value, 1e-7);

  const auto& tr = check(r, "tracking_final");
  EXPECT_NEAR(tr.value, 0.5 * std::exp(-0.005 * 400.0), 1e-6);  // 0.0676676…: exactly the designed decay
  EXPECT_NEAR(tr.extra.at("final")[0].get<double>(), 0.0676676, 1e-6);
  EXPECT_LT(tr.extra.at("final")[1].get<double>(), 0.01);
  EXPECT_EQ(tr.limit, 1e-3);

  const auto& in = check(r, "inputs");
  const double phi_deg = in.value * 180.0 / std::numbers::pi;
  EXPECT_NEAR(phi_deg, 87.68, 0.05) << "max |phi| = " << in.value << " rad";
  EXPECT_NEAR(in.limit, 85.0 * std::numbers::pi / 180.0, 1e-12);
  EXPECT_NEAR(in.extra.at("phi_max").get<double>(), in.value, 0.0);
  EXPECT_LT(in.extra.at("v_max").get<double>(), 0.004);

  // The margins hold: the steering gets close to 90° but cos φ stays above its threshold 0.01.
  const auto& mg = check(r, "margins");
  EXPECT_TRUE(mg.pass);
  EXPECT_NEAR(mg.extra.at("cos_phi").at("min").get<double>(), std::cos(in.value), 1e-12);
}

// ---------------------------------------------------------------------------------------------
// The checks can fail.

TEST(VerifyChecks, AggressiveSetPointFailsInputsNamingTimeAndRotor) {
  const RunData r = run_builtin("sls", "stabilize-aggressive");
  SCOPED_TRACE(describe(r));
  EXPECT_TRUE(r.completed);
  EXPECT_EQ(failing(r), (std::set<std::string>{"inputs"}));
  EXPECT_FALSE(r.pass);
  const auto& in = check(r, "inputs");
  EXPECT_GT(in.value, 0.1);  // a rotor asks for more than 110 % of its capacity
  EXPECT_GT(r.rotor.maxCoeff(), 1.1);
  const int rotor = in.extra.at("worst_rotor").get<int>();
  const double t = in.extra.at("worst_time").get<double>();
  EXPECT_GE(rotor, 1);
  EXPECT_LE(rotor, 4);
  EXPECT_GE(t, 0.0);
  EXPECT_LE(t, r.t_end);
  std::ostringstream ts;
  ts << t;
  EXPECT_NE(in.detail.find("rotor " + std::to_string(rotor)), std::string::npos) << in.detail;
  EXPECT_NE(in.detail.find("at t = " + ts.str() + " s"), std::string::npos) << in.detail;
  // The named sample really is the worst excursion.
  const auto k = static_cast<Eigen::Index>(std::find(r.t.begin(), r.t.end(), t) - r.t.begin());
  ASSERT_LT(k, static_cast<Eigen::Index>(r.t.size()));
  EXPECT_NEAR(r.rotor(k, rotor - 1) - 1.0, in.value, 1e-12);
  EXPECT_NEAR(r.rotor.maxCoeff() - 1.0, in.value, 1e-12);
}

TEST(VerifyChecks, ControllerModelDifferentFromPlantFailsLinearity) {
  auto sc = verify::builtin_scenario("sls", "stabilize");
  RunOptions wrong;
  wrong.controller_params = {{"m_L", 0.16 * 1.05}};
  const RunData r = verify::run_scenario(sc, wrong);
  SCOPED_TRACE(describe(r));
  // The plant keeps its m_L; only the controller's model differs.
  const auto it = std::find_if(r.params.begin(), r.params.end(), [](const auto& p) { return p.first == "m_L"; });
  ASSERT_NE(it, r.params.end());
  EXPECT_EQ(it->second, 0.16);
  const auto& lin = check(r, "linearity");
  EXPECT_FALSE(lin.pass);
  EXPECT_GT(lin.value, 1e-6);
  EXPECT_GT(lin.value, 1e-3);  // not marginal: four orders above the limit
  EXPECT_FALSE(r.pass);
}

TEST(VerifyChecks, CarControllerWithWrongWheelbaseFailsLinearity) {
  RunOptions wrong;
  wrong.controller_params = {{"l", 1.05}};
  const RunData r = run_builtin("car", "thesis-circle", wrong);
  SCOPED_TRACE(describe(r));
  EXPECT_FALSE(check(r, "linearity").pass);
  EXPECT_GT(check(r, "linearity").value, 1e-6);
}

// ---------------------------------------------------------------------------------------------
// Leaving the domain: δ1 = 0.

// With the y1 pole at −0.05, |k1|·0.5 = 0.025 > 1/300: δ1 = (1/300) cos(t/300) − 0.025 e^{−0.05t}
// starts negative and would reach 0 at t ≈ 40.3 s. Approaching it the car must point sideways
// and steer towards 90° (tan φ = l θ̇ / v with v → 0), so cos φ reaches its threshold 0.01
// first, at t ≈ 35.63 s — where |δ1| is still ~9e−4. That is the run's precise behaviour.
TEST(VerifyDomain, ThesisCircleWithFastY1PoleStopsOnSteeringBeforeDelta1) {
  auto sc = verify::builtin_scenario("car", "thesis-circle");
  sc.poles[0] = {{-0.05, 0.0}};
  const RunData r = verify::run_scenario(sc, {});
  SCOPED_TRACE(describe(r));
  EXPECT_FALSE(r.completed);
  EXPECT_NE(r.stop_reason.find("domain indicator cos_phi fell below its threshold"), std::string::npos) << r.stop_reason;
  EXPECT_EQ(r.stop_reason.find("delta1"), std::string::npos) << r.stop_reason;
  EXPECT_NEAR(r.t_end, 35.628, 0.01);
  EXPECT_EQ(r.t.back(), r.t_end);
  // The last sample is the root: cos φ = threshold; δ1 is small and follows its linear dynamics.
  EXPECT_NEAR(r.margins.at("cos_phi").back(), 0.01, 1e-8);
  const double t = r.t_end, delta1 = std::cos(t / 300.0) / 300.0 - 0.025 * std::exp(-0.05 * t);
  EXPECT_NEAR(r.margins.at("delta1").back(), std::abs(delta1), 1e-7);
  EXPECT_LT(r.margins.at("delta1").back(), 1e-3);
  EXPECT_FALSE(check(r, "completed").pass);
  EXPECT_EQ(check(r, "completed").detail, r.stop_reason);
  EXPECT_FALSE(check(r, "margins").pass);
  EXPECT_FALSE(check(r, "tracking_final").pass);  // a run that stopped early never passes tracking
  EXPECT_LE(check(r, "linearity").value, 1e-7);  // exact up to the stop
  EXPECT_FALSE(r.pass);
  // The summary says which, when and where.
  const auto j = verify::run_summary_json(r);
  EXPECT_EQ(j.at("completed"), false);
  EXPECT_EQ(j.at("stop_reason"), r.stop_reason);
  EXPECT_EQ(j.at("checks").at("completed").at("pass"), false);

  // With the steering and heading thresholds relaxed the run gets closer to δ1 = 0, but the
  // heading reaches ±90° (δ1 = v cos θ → 0 through cos θ) just before |δ1| = 1e−5.
  sc.thresholds = {{"cos_phi", 1e-9}};
  const RunData r2 = verify::run_scenario(sc, {});
  SCOPED_TRACE(describe(r2));
  EXPECT_FALSE(r2.completed);
  EXPECT_NE(r2.stop_reason.find("domain indicator cos_theta"), std::string::npos) << r2.stop_reason;
  EXPECT_NEAR(r2.t_end, 40.41, 0.02);
  EXPECT_LT(r2.margins.at("delta1").back(), 2e-5);
}

// A straight line whose reference reverses: y_d = [sin(t/2), 0] from rest at the origin, heading 0.
// y1 − y_d1 = 0, so δ1 = ẏ_d1 = cos(t/2)/2 passes through 0 at t = π while nothing else is
// near its limit (θ = φ = 0). |δ1| < 1e−5 only for |t − π| < 4e−5 s, far shorter than one
// integrator step: the run must stop there on delta1, not pass through the singularity.
// With the default thresholds the generic sigma_rel trips first: σ_rel ∝ δ1² for the car, so
// σ_rel = 1e−4 where δ1 = 0.01 δ1(0), i.e. cos(t/2) = 0.01, t = 2 acos(0.01) = 3.12159 s.
TEST(VerifyDomain, StraightLineReversalStopsOnSigmaRelThenDelta1) {
  const std::string text = R"({
    "name": "reverse", "model": "car", "x0": [0, 0, 0, 0],
    "reference": [{"sinusoids": [{"amplitude": 1.0, "omega": 0.5}]}, {"setpoint": 0.0}],
    "poles": [[-1], [-1, -1, -1]], "duration": 10, "sample_rate": 10})";
  auto sc = verify::parse_scenario(text, "reverse.json");
  {
    const RunData first = verify::run_scenario(sc, {});
    EXPECT_EQ(first.stop_reason.rfind("domain indicator sigma_rel fell below its threshold at t = 3.12", 0), 0u)
        << first.stop_reason;
    EXPECT_NEAR(first.t_end, 2.0 * std::acos(0.01), 1e-6);
    EXPECT_NEAR(first.margins.at("delta1").back(), 0.005, 1e-8);  // δ1 = 0.01 · 0.5
  }
  sc.thresholds["sigma_rel"] = 1e-12;  // out of the way: the delta1 root itself is under test
  const RunData r = verify::run_scenario(sc, {});
  SCOPED_TRACE(describe(r));
  EXPECT_FALSE(r.completed);
  EXPECT_EQ(r.stop_reason.rfind("domain indicator delta1 fell below its threshold at t = 3.14", 0), 0u) << r.stop_reason;
  EXPECT_NEAR(r.t_end, std::numbers::pi - 4e-5, 1e-7);  // |cos(t/2)/2| = 1e−5 at t/2 = π/2 − 2e−5
  EXPECT_NEAR(r.margins.at("delta1").back(), 1e-5, 1e-9);
  EXPECT_FALSE(check(r, "margins").pass);
  EXPECT_FALSE(check(r, "completed").pass);
  EXPECT_FALSE(r.pass);
  // All other indicators are far from their thresholds.
  EXPECT_GT(r.margins.at("cos_theta").back(), 0.99);
  EXPECT_GT(r.margins.at("cos_phi").back(), 0.99);
}

// ---------------------------------------------------------------------------------------------
// The run file and the summary.

/// A short SLS run (rotors, energy, every indicator), cheap enough for format tests.
RunData short_sls_run() {
  auto sc = verify::builtin_scenario("sls", "stabilize");
  sc.duration = 0.5;
  return verify::run_scenario(sc, {});
}

TEST(VerifyFiles, Hdf5RunFileHasTheWholeSchema) {
  const RunData r = short_sls_run();
  const TempDir dir;
  const std::string path = dir / "sls-stabilize.h5";
  verify::write_run_h5(r, path);
  EXPECT_EQ(files_in(dir.path()), (std::vector<std::string>{"sls-stabilize.h5"}));  // no .tmp left

  core::h5::Reader h(path);
  const std::size_t N = r.t.size(), n = 16, m = 4, nz = 16;
  ASSERT_EQ(N, 51u);
  using Shape = std::vector<std::size_t>;

  // Root attributes.
  EXPECT_EQ(h.attr_string("/", "format"), "qsfv-run/2");
  EXPECT_EQ(h.attr_string("/", "model"), "sls");
  EXPECT_EQ(h.attr_string("/", "scenario"), "stabilize");
  EXPECT_EQ(h.attr_string("/", "qsfv_version"), QSFV_VERSION);
  EXPECT_TRUE(is_iso8601_utc(h.attr_string("/", "created"))) << h.attr_string("/", "created");

  // /params: every model parameter, as double.
  ASSERT_TRUE(h.is_group("/params"));
  std::vector<std::string> pnames;
  for (const auto& [k, v] : r.params) {
    pnames.push_back(k);
    EXPECT_EQ(h.attr_double("/params", k), v) << k;
  }
  EXPECT_EQ(h.attr_names("/params"), pnames);
  for (const char* k : {"m_Q", "m_L", "m_C", "L", "J1", "J2", "J3", "g"}) EXPECT_TRUE(h.has_attr("/params", k)) << k;

  // /controller.
  EXPECT_EQ(h.attr_string("/controller", "output"), "centre");
  EXPECT_EQ(h.attr_ints("/controller", "orders"), (std::vector<int>{6, 6, 2, 2}));
  const auto poles = h.attr_doubles("/controller", "poles");
  ASSERT_EQ(poles.size(), nz);
  EXPECT_EQ(poles[0], -1.5);
  EXPECT_EQ(poles[15], -2.0);
  EXPECT_EQ(h.shape("/controller/K"), (Shape{m, nz}));
  EXPECT_EQ(h.shape("/controller/Acl"), (Shape{nz, nz}));
  EXPECT_TRUE(h.matrix("/controller/K").isApprox(r.K, 0.0));
  EXPECT_TRUE(h.matrix("/controller/Acl").isApprox(r.Acl, 0.0));

  // /solver.
  EXPECT_EQ(h.attr_string("/solver", "method"), "adams");
  EXPECT_EQ(h.attr_double("/solver", "rtol"), 1e-10);
  EXPECT_EQ(h.attr_double("/solver", "atol"), 1e-12);
  EXPECT_EQ(h.attr_int("/solver", "steps"), r.solver.steps);
  EXPECT_EQ(h.attr_int("/solver", "rhs_evals"), r.solver.rhs_evals);
  EXPECT_GT(r.solver.rhs_evals, 0);
  EXPECT_EQ(h.attr_double("/solver", "wall_s"), r.solver.wall_s);

  // Time series, row-major, time first.
  EXPECT_EQ(h.shape("/t"), (Shape{N}));
  EXPECT_EQ(h.shape("/x"), (Shape{N, n}));
  EXPECT_EQ(h.shape("/u"), (Shape{N, m}));
  EXPECT_EQ(h.shape("/y"), (Shape{N, m}));
  EXPECT_EQ(h.shape("/yd"), (Shape{N, m}));
  EXPECT_EQ(h.shape("/z"), (Shape{N, nz}));
  EXPECT_EQ(h.shape("/z_lin"), (Shape{N, nz}));
  EXPECT_EQ(h.shape("/rotor"), (Shape{N, 4}));
  EXPECT_EQ(h.dataset("/t").data, r.t);
  EXPECT_TRUE(h.matrix("/x").isApprox(r.x, 0.0));
  EXPECT_TRUE(h.matrix("/u").isApprox(r.u, 0.0));
  EXPECT_TRUE(h.matrix("/y").isApprox(r.y, 0.0));
  EXPECT_TRUE(h.matrix("/yd").isApprox(r.yd, 0.0));
  EXPECT_TRUE(h.matrix("/z").isApprox(r.z, 0.0));
  EXPECT_TRUE(h.matrix("/z_lin").isApprox(r.z_lin, 0.0));
  EXPECT_TRUE(h.matrix("/rotor").isApprox(r.rotor, 0.0));
  EXPECT_EQ(h.matrix("/x")(N - 1, 2), r.x(static_cast<Eigen::Index>(N) - 1, 2));  // row-major, time first

  // /margins/NAME for every indicator.
  std::vector<std::string> ind;
  for (const auto& i : r.indicators) {
    ind.push_back(i.name);
    EXPECT_EQ(h.shape("/margins/" + i.name), (Shape{N})) << i.name;
    EXPECT_EQ(h.dataset("/margins/" + i.name).data, r.margins.at(i.name)) << i.name;
  }
  EXPECT_EQ(h.children("/margins"), ind);
  for (const char* k : {"cos_phi", "q_dot_Rn3", "thrust", "g_minus_acc", "cos_theta", "cos_beta", "cos_alpha", "sigma_rel"})
    EXPECT_TRUE(h.is_dataset(std::string("/margins/") + k)) << k;

  // /checks: NAME_value, NAME_limit, NAME_pass for every check.
  ASSERT_EQ(r.checks.size(), 7u);
  for (const auto& c : r.checks) {
    EXPECT_EQ(h.attr_double("/checks", c.name + "_value"), c.value) << c.name;
    EXPECT_EQ(h.attr_double("/checks", c.name + "_limit"), c.limit) << c.name;
    EXPECT_EQ(h.attr_int("/checks", c.name + "_pass"), c.pass ? 1 : 0) << c.name;
  }
}

TEST(VerifyFiles, Hdf5CarRunFileHasNoRotors) {
  auto sc = verify::builtin_scenario("car", "thesis-circle");
  sc.duration = 10;
  const RunData r = verify::run_scenario(sc, {});
  const TempDir dir;
  const std::string path = dir / "car.h5";
  verify::write_run_h5(r, path);
  core::h5::Reader h(path);
  using Shape = std::vector<std::size_t>;
  const std::size_t N = r.t.size();
  EXPECT_EQ(N, 101u);
  EXPECT_EQ(h.attr_string("/", "model"), "car");
  EXPECT_FALSE(h.exists("/rotor"));
  EXPECT_EQ(h.shape("/x"), (Shape{N, 4}));
  EXPECT_EQ(h.shape("/u"), (Shape{N, 2}));
  EXPECT_EQ(h.shape("/z"), (Shape{N, 4}));
  EXPECT_EQ(h.shape("/controller/K"), (Shape{2, 4}));
  EXPECT_EQ(h.shape("/controller/Acl"), (Shape{4, 4}));
  EXPECT_EQ(h.attr_ints("/controller", "orders"), (std::vector<int>{1, 3}));
  EXPECT_EQ(h.attr_double("/params", "l"), 1.0);
  EXPECT_EQ(h.children("/margins"), (std::vector<std::string>{"cos_theta", "delta1", "cos_phi", "sigma_rel"}));
  for (const char* c : {"completed", "linearity", "decay", "tracking_final", "inputs", "margins"})
    EXPECT_TRUE(h.has_attr("/checks", std::string(c) + "_pass")) << c;
  EXPECT_FALSE(h.has_attr("/checks", "energy_value"));
}

TEST(VerifyFiles, JsonSummaryHasTheDocumentedKeys) {
  const RunData r = short_sls_run();
  const nlohmann::json j = verify::run_summary_json(r);
  EXPECT_EQ(j.at("model"), "sls");
  EXPECT_EQ(j.at("scenario"), "stabilize");
  ASSERT_TRUE(j.at("pass").is_boolean());
  EXPECT_EQ(j.at("pass").get<bool>(), r.pass);
  const auto& checks = j.at("checks");
  ASSERT_EQ(checks.size(), r.checks.size());
  for (const auto& c : r.checks) {
    ASSERT_TRUE(checks.contains(c.name)) << c.name;
    const auto& cj = checks.at(c.name);
    ASSERT_TRUE(cj.at("value").is_number()) << c.name;
    ASSERT_TRUE(cj.at("limit").is_number()) << c.name;
    ASSERT_TRUE(cj.at("pass").is_boolean()) << c.name;
    EXPECT_EQ(cj.at("value").get<double>(), c.value) << c.name;
    EXPECT_EQ(cj.at("limit").get<double>(), c.limit) << c.name;
    EXPECT_EQ(cj.at("pass").get<bool>(), c.pass) << c.name;
  }
  const auto& s = j.at("solver");
  EXPECT_EQ(s.at("method"), "adams");
  EXPECT_EQ(s.at("rtol").get<double>(), 1e-10);
  EXPECT_EQ(s.at("atol").get<double>(), 1e-12);
  EXPECT_EQ(s.at("steps").get<long>(), r.solver.steps);
  EXPECT_EQ(s.at("rhs_evals").get<long>(), r.solver.rhs_evals);
  ASSERT_TRUE(s.at("wall_s").is_number());
  EXPECT_GT(s.at("wall_s").get<double>(), 0.0);
  // It survives a dump/parse round trip (what verify writes beside the HDF5 file).
  EXPECT_EQ(nlohmann::json::parse(j.dump(2)), j);
}

TEST(VerifyFiles, BdfMethodIsRecordedAndAgrees) {
  auto sc = verify::builtin_scenario("car", "thesis-circle");
  RunOptions bdf;
  bdf.method = "bdf";
  const RunData r = verify::run_scenario(sc, bdf);
  SCOPED_TRACE(describe(r));
  EXPECT_EQ(r.solver.method, "bdf");
  EXPECT_EQ(verify::run_summary_json(r).at("solver").at("method"), "bdf");
  EXPECT_EQ(failing(r), (std::set<std::string>{"tracking_final", "inputs"}));
  EXPECT_NEAR(check(r, "tracking_final").value, 0.5 * std::exp(-2.0), 1e-6);
  EXPECT_LE(check(r, "linearity").value, 1e-6);
}

// ---------------------------------------------------------------------------------------------
// The executable.

TEST(VerifyExe, BareSlsRunPassesAndWritesBothRuns) {
  REQUIRE_VERIFY_EXE();
  const TempDir dir;
  const ExeResult res = run_verify("--model sls --out out", dir.path());
  EXPECT_EQ(res.code, 0) << res.out << res.err;
  EXPECT_EQ(files_in(dir.path() / "out"), (std::vector<std::string>{"sls-figure8.h5", "sls-figure8.json",
                                                                     "sls-stabilize.h5", "sls-stabilize.json"}));
  // The human table names every check.
  for (const char* c : {"linearity", "decay", "tracking_final", "inputs", "margins", "energy"})
    EXPECT_NE(res.out.find(c), std::string::npos) << c;
  EXPECT_NE(res.out.find("all checks pass"), std::string::npos) << res.out;
  for (const char* s : {"stabilize", "figure8"}) {
    const auto j = nlohmann::json::parse(slurp((dir.path() / "out" / ("sls-" + std::string(s) + ".json")).string()));
    EXPECT_EQ(j.at("pass"), true) << s;
    EXPECT_EQ(j.at("scenario"), s);
    EXPECT_LE(j.at("checks").at("linearity").at("value").get<double>(), 1e-7) << s;
    core::h5::Reader h((dir.path() / "out" / ("sls-" + std::string(s) + ".h5")).string());
    EXPECT_EQ(h.attr_string("/", "format"), "qsfv-run/2");
    EXPECT_EQ(h.attr_string("/", "scenario"), s);
    EXPECT_EQ(h.attr_int("/checks", "linearity_pass"), 1);
  }
}

TEST(VerifyExe, CarFindingExitsOneAndStillWritesItsFiles) {
  REQUIRE_VERIFY_EXE();
  const TempDir dir;
  const ExeResult res = run_verify("--model car --out out --quiet", dir.path());
  EXPECT_EQ(res.code, 1) << res.out << res.err;
  EXPECT_EQ(files_in(dir.path() / "out"), (std::vector<std::string>{"car-circle-on-track.h5", "car-circle-on-track.json",
                                                                    "car-thesis-circle.h5", "car-thesis-circle.json"}));
  // --quiet prints the summaries as a JSON array instead of the table: the failing thesis
  // circle first, then the passing circle-on-track; one failing run makes the exit code 1.
  const auto all = nlohmann::json::parse(res.out);
  ASSERT_TRUE(all.is_array());
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[1].at("scenario"), "circle-on-track");
  EXPECT_EQ(all[1].at("pass"), true);
  const auto file = nlohmann::json::parse(slurp((dir.path() / "out" / "car-thesis-circle.json").string()));
  EXPECT_EQ(all[0].at("checks").at("tracking_final").at("value"), file.at("checks").at("tracking_final").at("value"));
  EXPECT_EQ(file.at("pass"), false);
  EXPECT_EQ(file.at("checks").at("tracking_final").at("pass"), false);
  EXPECT_EQ(file.at("checks").at("inputs").at("pass"), false);
  EXPECT_EQ(file.at("checks").at("linearity").at("pass"), true);
  EXPECT_NEAR(file.at("checks").at("tracking_final").at("value").get<double>(), 0.0676676, 1e-6);
}

TEST(VerifyExe, AggressiveScenarioFailsWithRotorInTheTable) {
  REQUIRE_VERIFY_EXE();
  const TempDir dir;
  const ExeResult res = run_verify("--model sls --scenario stabilize-aggressive --out out", dir.path());
  EXPECT_EQ(res.code, 1) << res.out << res.err;
  // The table's inputs row: "inputs … FAIL  rotor N saturates at t = T s …".
  const std::size_t row = res.out.find("\n  inputs ");
  ASSERT_NE(row, std::string::npos) << res.out;
  const std::string line = res.out.substr(row + 1, res.out.find('\n', row + 1) - row - 1);
  const std::size_t fail = line.find("FAIL"), rotor = line.find("rotor ");
  EXPECT_NE(fail, std::string::npos) << line;
  ASSERT_NE(rotor, std::string::npos) << line;
  EXPECT_LT(fail, rotor) << line;
  EXPECT_TRUE(line[rotor + 6] >= '1' && line[rotor + 6] <= '4') << line;
  EXPECT_EQ(line.compare(rotor + 7, 18, " saturates at t = "), 0) << line;
  EXPECT_NE(res.out.find("SOME CHECKS FAILED"), std::string::npos);
}

}  // namespace
