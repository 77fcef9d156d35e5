// Self-describing inputs and outputs:
//   SchemaListsTheParsersFields   scenarios/scenario.schema.json names exactly the fields the
//                                 parser accepts, and its required list is what the parser requires
//                                 (a schema missing a field, planted, is caught by the same compare)
//   SchemaDefaultsAreTheParsers   a scenario without the optional fields gets the schema's defaults
//   ReadmeExampleRuns             the README's scenario example parses and runs to the end
//   X0OnReferenceIsTheFlatState   "x0": "on_reference" for the car circle gives the closed form
//                                 θ = atan2(ẏ2, ẏ1), tan φ = l κ, and z̃(0) = 0; the load output
//                                 (not a full linearization) is refused
//   PolesPerOutput                the built-in SLS scenarios run with --output load; a scenario
//                                 with poles for its own output only says how to give them
//   CarCircleOnTrackPasses        the shipped passing car scenario passes every check
//   RunFileV2IsSelfDescribing     qsfv-run/2: names and units on every dataset, x0, the reference
//                                 derivatives the controller used; the drone–load distance in
//                                 /bodies is the rod length L at every sample
#include "test_util.hpp"
#include "core/h5io.hpp"
#include "verify/run/run.hpp"
#include "verify/config/scenario.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <set>

namespace {

using qsfv_test::check;
using qsfv_test::slurp;
namespace fs = std::filesystem;

nlohmann::json schema() {
  return nlohmann::json::parse(slurp(std::string(QSFV_SOURCE_DIR) + "/scenarios/scenario.schema.json"));
}

/// Fields in one list and not the other ("+name": only in the schema, "-name": only in the parser).
std::vector<std::string> field_difference(const nlohmann::json& sch, const std::vector<std::string>& parser) {
  std::set<std::string> a, b(parser.begin(), parser.end());
  for (auto it = sch["properties"].begin(); it != sch["properties"].end(); ++it) a.insert(it.key());
  std::vector<std::string> d;
  for (const auto& k : a)
    if (!b.count(k)) d.push_back("+" + k);
  for (const auto& k : b)
    if (!a.count(k)) d.push_back("-" + k);
  return d;
}

const char* kMinimalCar = R"({"name": "minimal", "model": "car", "x0": [0.01, 1.01, 0, -0.7853981633974483],
  "reference": [{"sinusoids": [{"amplitude": 1, "omega": 0.0033333333333333335}]},
                {"sinusoids": [{"amplitude": 1, "omega": 0.0033333333333333335, "phase": 1.5707963267948966}]}],
  "poles": [[-0.02], [-0.02, -0.02, -0.02]]})";

TEST(ScenarioDocs, SchemaListsTheParsersFields) {
  const nlohmann::json sch = schema();
  EXPECT_TRUE(field_difference(sch, verify::scenario_field_names()).empty())
      << nlohmann::json(field_difference(sch, verify::scenario_field_names())).dump();
  nlohmann::json planted = sch;  // a field the parser accepts but the schema forgot
  planted["properties"].erase("rotor_lag");
  EXPECT_EQ(field_difference(planted, verify::scenario_field_names()), std::vector<std::string>{"-rotor_lag"});
  // Required: removing each one is refused naming it; the rest of the fields are optional.
  const nlohmann::json base = nlohmann::json::parse(kMinimalCar);
  for (const auto& req : sch["required"]) {
    nlohmann::json j = base;
    j.erase(req.get<std::string>());
    EXPECT_CONTAINS(qsfv_test::input_error([&] { verify::parse_scenario(j.dump(), "t.json"); }), req.get<std::string>());
  }
  std::set<std::string> required;
  for (const auto& r : sch["required"]) required.insert(r.get<std::string>());
  for (auto it = base.begin(); it != base.end(); ++it) EXPECT_TRUE(required.count(it.key())) << it.key();
}

TEST(ScenarioDocs, SchemaDefaultsAreTheParsers) {
  const nlohmann::json p = schema()["properties"];
  const verify::Scenario s = verify::parse_scenario(kMinimalCar, "minimal.json");
  EXPECT_EQ(s.duration, p["duration"]["default"].get<double>());
  EXPECT_EQ(s.duration, 10.0);
  EXPECT_EQ(s.sample_rate, p["sample_rate"]["default"].get<double>());
  EXPECT_EQ(s.rtol, p["tolerances"]["properties"]["rtol"]["default"].get<double>());
  EXPECT_EQ(s.atol, p["tolerances"]["properties"]["atol"]["default"].get<double>());
  EXPECT_EQ(s.method, p["method"]["default"].get<std::string>());
  EXPECT_EQ(verify::actuator_name(s.actuator), p["actuator"]["default"].get<std::string>());
  EXPECT_EQ(s.rotor_lag, p["rotor_lag"]["default"].get<double>());
  EXPECT_EQ(s.control_rate, p["control"]["properties"]["rate"]["default"].get<double>());
  verify::DisturbanceSpec d;
  const auto& dp = p["disturbance"]["properties"];
  EXPECT_EQ(d.drag_drone, dp["drag_drone"]["default"].get<double>());
  EXPECT_EQ(d.drag_load, dp["drag_load"]["default"].get<double>());
  EXPECT_FALSE(dp.contains("rotor_drag"));  // a model parameter since issue 27 (plant.rotor_drag)
  EXPECT_EQ(d.gust_altitude, dp["gust_altitude"]["default"].get<double>());
  EXPECT_EQ(static_cast<double>(d.seed), dp["seed"]["default"].get<double>());
}

TEST(ScenarioDocs, ReadmeExampleRuns) {
  const std::string readme = slurp(std::string(QSFV_SOURCE_DIR) + "/docs/formats.md");
  const auto anchor = readme.find("This example runs as");
  ASSERT_NE(anchor, std::string::npos);
  const auto a = readme.find("```json\n", anchor), b = readme.find("\n```", a + 8);
  ASSERT_NE(a, std::string::npos);
  const std::string text = readme.substr(a + 8, b - a - 8);
  const verify::Scenario s = verify::parse_scenario(text, "README example");
  EXPECT_EQ(s.poles_by_output.size(), 2u);
  verify::RunOptions opt;
  const verify::RunData r = verify::run_scenario(s, opt);
  EXPECT_TRUE(r.completed) << r.stop_reason;
  EXPECT_TRUE(check(r, "linearity").pass) << check(r, "linearity").detail;
}

verify::Scenario on_reference(const std::string& model, const std::string& name) {
  nlohmann::json j = nlohmann::json::parse(verify::builtin_scenario_text(model, name));
  j["x0"] = "on_reference";
  return verify::parse_scenario(j.dump(), "on_reference.json");
}

TEST(ScenarioDocs, X0OnReferenceIsTheFlatState) {
  // y_d = (sin(t/300), cos(t/300)) at t = 0: (0, 1), ẏ_d = (1/300, 0), ÿ_d = (0, −1/300²): heading 0,
  // curvature (ẏ1 ÿ2 − ẏ2 ÿ1)/|ẏ|³ = −1, tan φ = l κ = −1 (l = 1).
  verify::RunOptions opt;
  const verify::RunData r = verify::run_scenario(on_reference("car", "circle-on-track"), opt);
  ASSERT_EQ(r.x0.size(), 4u);
  EXPECT_NEAR(r.x0[0], 0.0, 1e-12);
  EXPECT_NEAR(r.x0[1], 1.0, 1e-12);
  EXPECT_NEAR(r.x0[2], 0.0, 1e-10);
  EXPECT_NEAR(r.x0[3], -std::numbers::pi / 4, 1e-8);
  EXPECT_TRUE(r.x0_on_reference);
  EXPECT_LT(r.z.row(0).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT(check(r, "tracking_final").value, 1e-6);  // on the reference from t = 0 on
  // The SLS centre output linearizes fully: its flat state at hover is the hover state.
  const verify::RunData s = verify::run_scenario(on_reference("sls", "stabilize"), opt);
  EXPECT_LT(s.z.row(0).cwiseAbs().maxCoeff(), 1e-9);
  // Hover with the rod vertical: P3 = p_L3 − L + ℓ*, ℓ* = L (m_L + m_C/3)/(m_L + m_C/2).
  EXPECT_NEAR(s.x0[0], 0.0, 1e-9);
  EXPECT_NEAR(s.x0[1], 0.0, 1e-9);
  EXPECT_NEAR(s.x0[2], -10.0 + 1.0 - (0.16 + 0.05 / 3) / (0.16 + 0.05 / 2), 1e-9);
  for (int i : {3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15}) EXPECT_NEAR(s.x0[static_cast<std::size_t>(i)], 0.0, 1e-9) << i;
  // Planted: the load output (orders 4, 4, 2, 2 of n = 16) has no flat state to solve for.
  verify::RunOptions load;
  load.output = "load";
  EXPECT_CONTAINS(qsfv_test::input_error([&] { verify::run_scenario(on_reference("sls", "stabilize"), load); }),
                  "needs a full linearization; the chain orders sum to 12 of n = 16");
}

TEST(ScenarioDocs, PolesPerOutput) {
  verify::RunOptions load;
  load.output = "load";
  const verify::RunData r = verify::run_scenario(verify::builtin_scenario("sls", "stabilize"), load);
  EXPECT_EQ(r.orders, (std::vector<int>{4, 4, 2, 2}));
  EXPECT_EQ(r.output, "load");
  EXPECT_FALSE(r.provenance.contains("poles_set"));  // the scenario's own "load" set
  // With a massless rod the load output linearizes fully (orders 6, 6, 2, 2: the centre's), and
  // the scenario's centre set is the one that fits; the run says so.
  verify::RunOptions massless = load;
  massless.params = {{"m_C", 0.0}};
  const verify::RunData r0 = verify::run_scenario(verify::builtin_scenario("sls", "stabilize"), massless);
  EXPECT_EQ(r0.orders, (std::vector<int>{6, 6, 2, 2}));
  EXPECT_EQ(r0.provenance.value("poles_set", ""), "the scenario's 'centre' poles: their chain lengths fit output load here");
  EXPECT_TRUE(r0.completed) << r0.stop_reason;
  EXPECT_TRUE(check(r0, "linearity").pass);
  // Poles for the scenario's own output only: refused with the way out.
  nlohmann::json j = nlohmann::json::parse(verify::builtin_scenario_text("sls", "stabilize"));
  j["poles"] = j["poles"]["centre"];
  const verify::Scenario centre_only = verify::parse_scenario(j.dump(), "centre-only.json");
  const std::string e = qsfv_test::input_error([&] { verify::run_scenario(centre_only, load); });
  EXPECT_CONTAINS(e, "field 'poles[0]': output 0 has order 4 and needs that many poles, got 6");
  EXPECT_CONTAINS(e, "give them per output");
  j["poles"] = {{"load", j["poles"]}};
  EXPECT_CONTAINS(qsfv_test::input_error([&] { verify::parse_scenario(j.dump(), "x.json"); }),
                  "no poles for the scenario's output 'centre'");
  j["poles"] = {{"rotor", nlohmann::json::array()}};
  EXPECT_CONTAINS(qsfv_test::input_error([&] { verify::parse_scenario(j.dump(), "x.json"); }), "not an output of model sls");
}

TEST(ScenarioDocs, CarCircleOnTrackPasses) {
  verify::RunOptions opt;
  const verify::RunData r = verify::run_scenario(verify::builtin_scenario("car", "circle-on-track"), opt);
  for (const auto& c : r.checks) {
    std::printf("  %-12s %12.6g %s %-12g %s\n", c.name.c_str(), c.value, c.relation.c_str(), c.limit, c.pass ? "ok" : "FAIL");
    EXPECT_TRUE(c.pass) << c.name << ": " << c.detail;
  }
  EXPECT_TRUE(r.pass);
  EXPECT_LT(check(r, "inputs").value, 85.0 * std::numbers::pi / 180);
}

TEST(RunFile, RunFileV2IsSelfDescribing) {
  verify::RunOptions opt;
  const verify::RunData r = verify::run_scenario(verify::builtin_scenario("sls", "stabilize"), opt);
  const fs::path dir = fs::path(testing::TempDir()) / "verify_formats_test";
  fs::create_directories(dir);
  const std::string file = (dir / "sls.h5").string();
  verify::write_run_h5(r, file);
  core::h5::Reader h(file);
  EXPECT_EQ(h.attr_string("/", "format"), "qsfv-run/2");
  EXPECT_EQ(h.attr_string("/x", "names"),
            "pL1,pL2,pL3,alpha,beta,phi,theta,psi,vL1,vL2,vL3,gamma_alpha,gamma_beta,omega1,omega2,omega3");
  EXPECT_EQ(h.attr_string("/x", "units"), "m,m,m,rad,rad,rad,rad,rad,m/s,m/s,m/s,rad/s,rad/s,rad/s,rad/s,rad/s");
  EXPECT_EQ(h.attr_string("/u", "units"), "N,N m,N m,N m");
  EXPECT_EQ(h.attr_string("/y", "names"), "P1,P2,P3,psi");
  EXPECT_EQ(h.attr_string("/yd", "names"), "P1_d,P2_d,P3_d,psi_d");
  EXPECT_EQ(h.attr_string("/z", "names").substr(0, 40), "e_P1,e_P1^(1),e_P1^(2),e_P1^(3),e_P1^(4)");
  EXPECT_EQ(h.attr_string("/z", "units").substr(0, 30), "m,m/s,m/s^2,m/s^3,m/s^4,m/s^5,");
  EXPECT_EQ(h.attr_string("/margins/thrust", "units"), "N");
  EXPECT_EQ(h.attr_string("/t", "units"), "s");
  for (const char* d : {"/t", "/x", "/x0", "/u", "/y", "/yd", "/yd_derivatives", "/z", "/z_lin", "/rotor", "/bodies"}) {
    EXPECT_TRUE(h.has_attr(d, "names")) << d;
    EXPECT_TRUE(h.has_attr(d, "units")) << d;
  }
  EXPECT_EQ(h.attr_string("/", "frame").substr(0, 3), "NED");
  const auto x0 = h.dataset("/x0").data;
  ASSERT_EQ(x0.size(), 16u);
  for (std::size_t i = 0; i < 16; ++i) EXPECT_EQ(x0[i], r.x(0, static_cast<Eigen::Index>(i)));
  // The reference derivatives: column 0 of each output block is /yd; the set point's rates are 0.
  const core::h5::RowMatrix ydd = h.matrix("/yd_derivatives"), yd = h.matrix("/yd");
  const Eigen::Index C = ydd.cols() / 4;
  EXPECT_GE(C, 7);  // the centre chains are of order 6: y_d up to the 6th derivative
  for (Eigen::Index i = 0; i < 4; ++i) {
    EXPECT_EQ((ydd.col(i * C) - yd.col(i)).cwiseAbs().maxCoeff(), 0.0);
    EXPECT_EQ(ydd.block(0, i * C + 1, ydd.rows(), C - 1).cwiseAbs().maxCoeff(), 0.0);
  }
  EXPECT_EQ(h.attr_string("/yd_derivatives", "names").substr(0, 25), "P1_d^(0),P1_d^(1),P1_d^(2");
  // Bodies: the rod keeps the drone at distance L = 1 m from the load (a constraint of the model,
  // not of the file writer), and the load column is /x's p_L.
  EXPECT_EQ(h.attr_string("/bodies", "bodies"), "drone,load");
  const core::h5::RowMatrix b = h.matrix("/bodies");
  ASSERT_EQ(b.cols(), 6);
  double worst = 0;
  for (Eigen::Index k = 0; k < b.rows(); ++k) {
    worst = std::max(worst, std::abs((b.row(k).head<3>() - b.row(k).tail<3>()).norm() - 1.0));
    EXPECT_EQ((b.row(k).tail<3>() - r.x.row(k).head<3>()).cwiseAbs().maxCoeff(), 0.0);
  }
  EXPECT_LT(worst, 1e-12);
  // Solver statistics the JSON has are in the file too.
  for (const char* a : {"err_test_fails", "root_evals", "steps", "rhs_evals"}) EXPECT_TRUE(h.has_attr("/solver", a)) << a;
}

}  // namespace
