// tests/verify_input_test.cpp — bad input to `verify` (exit 2, a message that says what and where,
// nothing left behind), and `verify --analyze --json`.
//
// Through the library: unknown model or scenario, malformed JSON (line and column), missing
// fields, wrong array lengths (x0, reference, poles), non-positive tolerances, an initial state
// outside the chart (cos θ = 0) → verify::InputError whose message names the file and the field.
// Through the built executable ($QSFV_BUILD_DIR/verify): the same cases, --param with an unknown
// name, bad options → exit code 2, the message on stderr, and no file in --out; --analyze --json
// prints the QSFA structure (car orders [1,3]; SLS [6,6,2,2]; SLS load output: zero dynamics of
// dimension 4; load output with m_C = 0: [6,6,2,2] again).
#include "test_util.hpp"
#include "registry/registry.hpp"
#include "verify/run/run.hpp"
#include "verify/config/scenario.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

namespace {

using qsfv_test::slurp;

namespace fs = std::filesystem;
using nlohmann::json;
using verify::InputError;

/// The shipped scenario files (the same text as the built-ins).
json shipped(const std::string& model, const std::string& name) {
  return json::parse(slurp(std::string(QSFV_SOURCE_DIR) + "/scenarios/" + model + "/" + name + ".json"));
}

/// what() of the InputError `f` throws (a test failure if it throws nothing or something else).
using qsfv_test::input_error;

using qsfv_test::TempDir;

/// Library: load `text` as file `name` and run it; returns the InputError message.
std::string file_error(const TempDir& dir, const std::string& name, const std::string& text) {
  const std::string path = dir.write(name, text);
  return input_error([&] { verify::run_scenario(verify::load_scenario_file(path), {}); });
}
std::string file_error(const TempDir& dir, const std::string& name, const json& j) { return file_error(dir, name, j.dump(2)); }
std::string file_error(const TempDir& dir, const std::string& name, const char* text) {
  return file_error(dir, name, std::string(text));
}

// ---------------------------------------------------------------------------------------------
// Library.

TEST(VerifyInput, UnknownModel) {
  const TempDir dir;
  json j = shipped("car", "thesis-circle");
  j["model"] = "boat";
  const std::string msg = file_error(dir, "boat.json", j);
  EXPECT_CONTAINS(msg, dir.path().string() + "/boat.json: field 'model': unknown model 'boat' (known: " + registry::known_models() + ")");

  verify::Scenario sc = verify::builtin_scenario("car", "thesis-circle");
  sc.model = "boat";
  EXPECT_CONTAINS(input_error([&] { verify::run_scenario(sc, {}); }), "unknown model 'boat'");
}

TEST(VerifyInput, UnknownScenario) {
  const std::string msg = input_error([] { verify::builtin_scenario("sls", "nope"); });
  EXPECT_CONTAINS(msg, "unknown scenario 'nope' for model sls");
  for (const char* known : {"stabilize", "stabilize-aggressive", "figure8", ".json"}) EXPECT_CONTAINS(msg, known);
  EXPECT_CONTAINS(input_error([] { verify::builtin_scenario("car", "figure8"); }), "unknown scenario 'figure8'");
  EXPECT_CONTAINS(input_error([] { verify::load_scenario_file("/nonexistent/dir/s.json"); }),
                  "/nonexistent/dir/s.json: cannot open file");
}

TEST(VerifyInput, MalformedJsonNamesLineAndColumn) {
  const TempDir dir;
  const std::string text = "{\n  \"name\": \"x\",\n  \"model\": \"car\",,\n}\n";
  const std::string msg = file_error(dir, "bad.json", text);
  EXPECT_CONTAINS(msg, dir.path().string() + "/bad.json: malformed JSON");
  EXPECT_CONTAINS(msg, "line 3, column 18");
  // Truncated file: the error is at the end.
  const std::string msg2 = file_error(dir, "short.json", "{\"name\": \"x\",\n\"x0\": [1, 2");
  EXPECT_CONTAINS(msg2, "short.json: malformed JSON");
  EXPECT_CONTAINS(msg2, "line 2, column 12");
}

TEST(VerifyInput, MissingFieldsAreNamed) {
  const TempDir dir;
  for (const char* field : {"name", "model", "x0", "reference", "poles"}) {
    json j = shipped("car", "thesis-circle");
    j.erase(field);
    EXPECT_CONTAINS(file_error(dir, "missing.json", j),
                    dir.path().string() + "/missing.json: field '" + field + "': missing");
  }
  json j = shipped("car", "thesis-circle");
  j["reference"][1]["sinusoids"][0].erase("omega");
  EXPECT_CONTAINS(file_error(dir, "nested.json", j), "nested.json: field 'reference[1].sinusoids[0].omega': missing");
}

TEST(VerifyInput, WrongArrayLengthsAreNamed) {
  const TempDir dir;
  {
    json j = shipped("car", "thesis-circle");
    j["x0"] = {0.5, 0.5, 0.0};
    EXPECT_CONTAINS(file_error(dir, "x0.json", j), "x0.json: field 'x0': expected 4 numbers for model car, got 3");
  }
  {
    json j = shipped("sls", "stabilize");
    j["x0"].erase(15);
    EXPECT_CONTAINS(file_error(dir, "x0s.json", j), "x0s.json: field 'x0': expected 16 numbers for model sls, got 15");
  }
  {
    json j = shipped("sls", "stabilize");
    j["reference"].erase(3);
    EXPECT_CONTAINS(file_error(dir, "ref.json", j), "ref.json: field 'reference': expected 4 outputs for model sls, got 3");
  }
  {
    json j = shipped("car", "thesis-circle");
    j["poles"].push_back({-1.0});
    EXPECT_CONTAINS(file_error(dir, "poles.json", j),
                    "poles.json: field 'poles': expected one pole list per output (2), got 3");
  }
  {
    // A chain of the wrong length is known only after the structure analysis (orders [1, 3]).
    json j = shipped("car", "thesis-circle");
    j["poles"][1] = {-0.02, -0.02};
    const std::string msg = file_error(dir, "chain.json", j);
    EXPECT_CONTAINS(msg, dir.path().string() + "/chain.json: field 'poles[1]': output 1 has order 3 and needs that many poles, got 2");
  }
  {
    verify::RunOptions opt;
    opt.poles = std::vector<std::vector<std::complex<double>>>{{-1.0}};
    opt.poles_source = "G.json";  // poles from a gains file are blamed on it, not on the scenario
    EXPECT_CONTAINS(input_error([&] { verify::run_scenario(verify::builtin_scenario("car", "thesis-circle"), opt); }),
                    "G.json: field 'poles': expected 2 chains, got 1");
  }
}

TEST(VerifyInput, OtherBadFieldsAreNamed) {
  const TempDir dir;
  const auto with = [&](const std::string& key, const json& v) {
    json j = shipped("car", "thesis-circle");
    j[key] = v;
    return file_error(dir, "f.json", j);
  };
  EXPECT_CONTAINS(with("x0", "abc"), "f.json: field 'x0': expected 4 numbers or \"on_reference\", got \"abc\"");
  EXPECT_CONTAINS(with("x0", json::array({0.5, "a", 0, 0})), "field 'x0[1]': expected a number, got \"a\"");
  EXPECT_CONTAINS(with("bogus", 1), "field 'bogus': unknown field");
  EXPECT_CONTAINS(with("format", "qsfv-scenario/2"), "field 'format'");
  EXPECT_CONTAINS(with("method", "rk4"), "field 'method': unknown method 'rk4'");
  EXPECT_CONTAINS(with("duration", 0), "field 'duration': must be positive");
  EXPECT_CONTAINS(with("sample_rate", -10), "field 'sample_rate': must be positive");
  EXPECT_CONTAINS(with("poles", json::parse("[[0.1], [-1, -1, -1]]")), "field 'poles[0][0]': pole must have a negative real part");
  EXPECT_CONTAINS(with("params", json{{"wheels", 4}}), "f.json: field 'params': unknown car parameter 'wheels'");
  EXPECT_CONTAINS(with("params", json{{"l", -1}}), "f.json: field 'params': car parameter l (wheelbase [m]) must be finite and in (0, 1000], got -1");
  EXPECT_CONTAINS(with("thresholds", json{{"nope", 1}}), "f.json: field 'thresholds.nope': unknown indicator");
}

TEST(VerifyInput, NonPositiveTolerances) {
  const TempDir dir;
  for (const char* key : {"rtol", "atol"})
    for (double v : {-1e-10, 0.0}) {
      json j = shipped("sls", "stabilize");
      j["tolerances"][key] = v;
      EXPECT_CONTAINS(file_error(dir, "tol.json", j),
                      dir.path().string() + "/tol.json: field 'tolerances." + key + "': must be positive");
    }
  // The same from the API (what --rtol/--atol feed): InputError, not a CVODE error.
  const auto sc = verify::builtin_scenario("car", "thesis-circle");
  verify::RunOptions o1;
  o1.rtol = -1e-10;
  EXPECT_CONTAINS(input_error([&] { verify::run_scenario(sc, o1); }), "--rtol: must be positive");
  verify::RunOptions o2;
  o2.atol = 0.0;
  EXPECT_CONTAINS(input_error([&] { verify::run_scenario(sc, o2); }), "--atol: must be positive");
  verify::RunOptions o3;
  o3.method = "rk4";
  EXPECT_CONTAINS(input_error([&] { verify::run_scenario(sc, o3); }), "--method: unknown method 'rk4'");
}

TEST(VerifyInput, InitialStateOutsideTheChart) {
  const TempDir dir;
  {
    json j = shipped("sls", "stabilize");
    j["x0"][6] = std::numbers::pi / 2;  // pitch θ = 90°: cos θ = 0
    const std::string msg = file_error(dir, "theta.json", j);
    EXPECT_CONTAINS(msg, dir.path().string() + "/theta.json: field 'x0': outside the chart: cos θ = 0");
  }
  {
    json j = shipped("sls", "stabilize");
    j["x0"][4] = -std::numbers::pi / 2;  // rod angle β = −90°
    EXPECT_CONTAINS(file_error(dir, "beta.json", j), "beta.json: field 'x0': outside the chart: cos β = 0");
  }
  {
    json j = shipped("car", "thesis-circle");
    j["x0"][3] = std::numbers::pi / 2;  // steering φ = 90°
    EXPECT_CONTAINS(file_error(dir, "phi.json", j), "phi.json: field 'x0': outside the chart: cos φ = 0");
  }
  {
    // Inside the chart but already below an indicator's threshold: heading θ = 90° for the car.
    json j = shipped("car", "thesis-circle");
    j["x0"][2] = std::numbers::pi / 2;
    const std::string msg = file_error(dir, "heading.json", j);
    EXPECT_CONTAINS(msg, "heading.json: field 'x0': the QSF cannot be evaluated at the initial state");
  }
}

// ---------------------------------------------------------------------------------------------
// The executable.

using qsfv_test::ExeResult;
using qsfv_test::run_verify;
using qsfv_test::verify_exe;

std::vector<std::string> files_in(const fs::path& dir) {
  std::vector<std::string> v;
  if (!fs::exists(dir)) return v;
  for (const auto& e : fs::recursive_directory_iterator(dir)) v.push_back(e.path().filename().string());
  return v;
}

/// `verify ARGS --out out` in `dir` must exit 2, say `message` on stderr and leave `out` empty.
void expect_rejected(const TempDir& dir, const std::string& args, const std::string& message) {
  SCOPED_TRACE("verify " + args);
  fs::remove_all(dir.path() / "out");
  const ExeResult r = run_verify(args + " --out out", dir.path());
  EXPECT_EQ(r.code, 2) << r.out << r.err;
  EXPECT_CONTAINS(r.err, message);
  EXPECT_EQ(files_in(dir.path() / "out"), std::vector<std::string>{});
}

TEST(VerifyExeInput, BadInputExitsTwoAndLeavesNothing) {
  REQUIRE_VERIFY_EXE();
  const TempDir dir;
  const std::string d = dir.path().string();

  expect_rejected(dir, "--model boat", "--model");
  expect_rejected(dir, "", "--model is required");
  expect_rejected(dir, "--model sls --scenario nope", "unknown scenario 'nope' for model sls");
  expect_rejected(dir, "--model sls --no-such-option", "no-such-option");

  dir.write("bad.json", std::string("{\n  \"name\": \"x\",\n  \"model\": \"car\",,\n}\n"));
  expect_rejected(dir, "--model car --scenario bad.json", "bad.json: malformed JSON");
  expect_rejected(dir, "--model car --scenario bad.json", "line 3, column 18");

  json j = shipped("car", "thesis-circle");
  j.erase("poles");
  dir.write("missing.json", j);
  expect_rejected(dir, "--model car --scenario missing.json", "missing.json: field 'poles': missing");

  j = shipped("sls", "stabilize");
  j["x0"] = {0, 0, -9};
  dir.write("x0.json", j);
  expect_rejected(dir, "--model sls --scenario x0.json", "x0.json: field 'x0': expected 16 numbers");

  j = shipped("sls", "stabilize");
  j["poles"]["centre"][3] = {-2.0};
  dir.write("chain.json", j);
  expect_rejected(dir, "--model sls --scenario chain.json", "chain.json: field 'poles[3]': output 3 has order 2");

  j = shipped("sls", "stabilize");
  j["tolerances"]["atol"] = -1e-12;
  dir.write("tol.json", j);
  expect_rejected(dir, "--model sls --scenario tol.json", "tol.json: field 'tolerances.atol': must be positive");
  expect_rejected(dir, "--model car --rtol -1e-10", "--rtol");
  expect_rejected(dir, "--model car --method rk4", "--method");

  j = shipped("sls", "stabilize");
  j["x0"][6] = std::numbers::pi / 2;
  dir.write("chart.json", j);
  expect_rejected(dir, "--model sls --scenario chart.json", "chart.json: field 'x0': outside the chart: cos θ = 0");

  // A scenario for the other model.
  dir.write("car.json", shipped("car", "thesis-circle"));
  expect_rejected(dir, "--model sls --scenario car.json", "car.json: field 'model'");

  // --param: unknown name, malformed, not a number, invalid value.
  expect_rejected(dir, "--model sls --param foo=1", "unknown sls parameter 'foo'");
  expect_rejected(dir, "--model car --param m_L=0.2", "unknown car parameter 'm_L'");
  expect_rejected(dir, "--model sls --param m_L", "expected NAME=VALUE");
  expect_rejected(dir, "--model sls --param m_L=heavy", "is not a number");
  expect_rejected(dir, "--model sls --param m_L=-1", "m_L");
  expect_rejected(dir, "--model sls --analyze --param foo=1", "unknown sls parameter 'foo'");
  expect_rejected(dir, "--model sls --gains /nonexistent.json", "/nonexistent.json: cannot open file");
  (void)d;
}

TEST(VerifyExeInput, BadScenarioAfterAGoodOneLeavesNoFileOfEither) {
  REQUIRE_VERIFY_EXE();
  const TempDir dir;
  // thesis-circle runs (0.05 s), then the second scenario is rejected while running: nothing is
  // written, not even the first run's files, and a pre-existing --out directory stays empty.
  json j = shipped("car", "thesis-circle");
  j["name"] = "steer90";
  j["x0"][3] = std::numbers::pi / 2;
  dir.write("steer90.json", j);
  fs::create_directories(dir.path() / "out");
  const ExeResult r = run_verify("--model car --scenario thesis-circle --scenario steer90.json --out out", dir.path());
  EXPECT_EQ(r.code, 2) << r.out << r.err;
  EXPECT_CONTAINS(r.err, "steer90.json: field 'x0': outside the chart: cos φ = 0");
  EXPECT_TRUE(fs::is_directory(dir.path() / "out"));
  EXPECT_EQ(files_in(dir.path() / "out"), std::vector<std::string>{});
}

// --model may be left out when the files given name it; files that disagree are refused.
TEST(VerifyExeInput, ModelFromTheFilesGiven) {
  REQUIRE_VERIFY_EXE();
  const TempDir dir;
  json car = shipped("car", "thesis-circle");
  car["name"] = "mycircle";
  dir.write("mycircle.json", car);
  const ExeResult r = run_verify("--scenario mycircle.json --out out", dir.path());
  EXPECT_EQ(r.code, 1) << r.out << r.err;  // it runs (thesis-circle fails tracking_final and inputs by design)
  EXPECT_CONTAINS(r.out, "car/mycircle (output flat, orders 1 3)");
  EXPECT_TRUE(fs::exists(dir.path() / "out" / "car-mycircle.h5")) << r.out;
  // Planted contradictions: a second scenario file, or a gains file, for another model.
  dir.write("sls.json", shipped("sls", "stabilize"));
  expect_rejected(dir, "--scenario mycircle.json --scenario sls.json", "sls.json: field 'model': 'sls', but mycircle.json is for 'car'");
  const std::vector<double> p6(6, -1.5), p2(2, -1.5);
  dir.write("gains.json", json{{"format", "qsfv-gains/1"}, {"model", "sls"}, {"poles", json::array({p6, p6, p2, p2})}});
  expect_rejected(dir, "--scenario mycircle.json --gains gains.json", "gains.json: field 'model': 'sls', but mycircle.json is for 'car'");
  // A built-in name alone names no model.
  expect_rejected(dir, "--scenario thesis-circle", "--model is required unless a scenario, campaign or gains file names it");
}

json analyze(const TempDir& dir, const std::string& args) {
  const ExeResult r = run_verify(args + " --analyze --json", dir.path());
  EXPECT_EQ(r.code, 0) << args << "\n" << r.err;
  try {
    return json::parse(r.out);
  } catch (const std::exception& e) {
    ADD_FAILURE() << args << ": not JSON: " << e.what() << "\n" << r.out;
    return json::object();
  }
}

void expect_structure(const json& j, const std::vector<int>& orders, bool full, int zero_dim) {
  for (const char* k : {"orders", "steps", "full_linearization", "zero_dynamics_dim"}) ASSERT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j.at("orders").get<std::vector<int>>(), orders);
  EXPECT_EQ(j.at("full_linearization").get<bool>(), full);
  EXPECT_EQ(j.at("zero_dynamics_dim").get<int>(), zero_dim);
  ASSERT_TRUE(j.at("steps").is_array());
  ASSERT_EQ(j.at("steps").size(), 2u);
  EXPECT_EQ(j.at("steps")[0].at("step"), 0);
  EXPECT_EQ(j.at("steps")[1].at("step"), 1);
}

TEST(VerifyExeAnalyze, JsonStructureOfTheShippedModels) {
  REQUIRE_VERIFY_EXE();
  const TempDir dir;
  {
    const json j = analyze(dir, "--model car");
    expect_structure(j, {1, 3}, true, 0);
    EXPECT_EQ(j.at("n"), 4);
    EXPECT_EQ(j.at("m"), 2);
    EXPECT_EQ(j.at("steps")[0].at("indices").get<std::vector<int>>(), (std::vector<int>{1, 1}));
    EXPECT_EQ(j.at("steps")[0].at("rank"), 1);
    EXPECT_EQ(j.at("steps")[1].at("indices").get<std::vector<int>>(), (std::vector<int>{2}));
  }
  {
    const json j = analyze(dir, "--model sls");
    expect_structure(j, {6, 6, 2, 2}, true, 0);
    EXPECT_EQ(j.at("n"), 16);
    EXPECT_EQ(j.at("m"), 4);
    EXPECT_EQ(j.at("steps")[0].at("indices").get<std::vector<int>>(), (std::vector<int>{2, 2, 2, 2}));
    EXPECT_EQ(j.at("steps")[0].at("rank"), 2);
    EXPECT_EQ(j.at("steps")[1].at("indices").get<std::vector<int>>(), (std::vector<int>{4, 4}));
  }
  {
    // The load position as output: 12 of 16 states linearized, zero dynamics of dimension 4.
    const json j = analyze(dir, "--model sls --output load");
    expect_structure(j, {4, 4, 2, 2}, false, 4);
    EXPECT_EQ(j.at("steps")[1].at("indices").get<std::vector<int>>(), (std::vector<int>{2, 2}));
  }
  {
    // With a massless rod (m_C = 0) the load output is flat again (docs/MODEL-NOTES.md).
    const json j = analyze(dir, "--model sls --output load --param m_C=0");
    expect_structure(j, {6, 6, 2, 2}, true, 0);
  }
  // --analyze writes nothing.
  EXPECT_FALSE(fs::exists(dir.path() / "qsfv-out"));
}

}  // namespace
