// tests/hostile_input_test.cpp — the hostile-input and fault sweep, kept as a table.
//
// Each row runs one built executable ($QSFV_BUILD_DIR/{verify,domain,gain_opt,report}) in a
// fresh directory with a deadline (a hang is a failure) and asserts: the exit code, a fragment
// of stderr, and that nothing is left in --out (no result, no temporary). Rows cover the defects
// of the sweep (numbered as in the issue) and the inputs that were already handled.
// Beside the table: no-shell paths (', ;, $(), spaces), a full disk (a small tmpfs when the
// machine lets us mount one, else a file-size limit: the test prints which ran), concurrent
// writers, SIGTERM/SIGINT while temporaries exist, and tampered run files given to `report`.
#include "hostile_util.hpp"
#include "test_util.hpp"
#include "core/files.hpp"
#include "core/process.hpp"
#include "core/h5io.hpp"

#include <H5Cpp.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <signal.h>
#include <sys/mount.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

using namespace qsfv_hostile;

// ---------------------------------------------------------------------------------------------
// The table.

struct Row {
  const char* name;      ///< test name (and the issue item it covers)
  const char* job;       ///< verify | domain | gain_opt | report
  std::vector<std::string> args;  ///< {S} = the sandbox, {OUT} = {S}/out
  std::vector<std::pair<std::string, std::string>> files;  ///< created in {S}; content "@FIFO", "@DIR"
  int code;              ///< expected exit status
  const char* fragment;  ///< expected in stderr
  const char* absent = nullptr;  ///< must not be in stderr
};

std::string expand(std::string s, const fs::path& sandbox) {
  for (const auto& [key, val] : {std::pair<std::string, std::string>{"{OUT}", (sandbox / "out").string()},
                                 std::pair<std::string, std::string>{"{S}", sandbox.string()}}) {
    for (std::size_t i = s.find(key); i != std::string::npos; i = s.find(key, i + val.size())) s.replace(i, key.size(), val);
  }
  return s;
}

std::string scenario_with(const std::string& field, const json& value) {
  json j = short_car();
  j[field] = value;
  return j.dump(2);
}

std::string gains(const json& poles) { return json{{"format", "qsfv-gains/1"}, {"model", "car"}, {"poles", poles}}.dump(); }

std::vector<Row> rows() {
  const std::string car = short_car().dump(2);
  json thr = short_car();
  thr["thresholds"] = {{"cos_phi", -1e9}};
  json lim = short_car();
  lim["limits"] = {{"tracking_final", -1.0}};
  json limu = short_car();
  limu["limits"] = {{"frobnicate", 1.0}};
  json other = short_car();
  other["x0"] = {0.4, 0.5, 0.0, 0.0};
  const std::string overflow = "{\"format\": \"qsfv-scenario/1\", \"name\": \"x\", \"model\": \"car\", \"duration\": 1e999}";
  const std::string deep = "{\"poles\": " + std::string(100000, '[') + std::string(100000, ']') + "}";
  return {
      // 5. Bounded sample count; no false "completed".
      {"duration_1e300", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--out", "{OUT}"},
       {{"s.json", scenario_with("duration", 1e300)}}, 2, "field 'duration'"},
      {"sample_rate_1e-300", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--out", "{OUT}"},
       {{"s.json", scenario_with("sample_rate", 1e-300)}}, 2, "field 'sample_rate'"},
      {"gain_opt_duration_1e300", "gain_opt", {"--model", "car", "--scenario", "{S}/s.json", "--out", "{OUT}"},
       {{"s.json", scenario_with("duration", 1e300)}}, 2, "field 'duration'"},
      {"sample_rate_1e12", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--out", "{OUT}"},
       {{"s.json", scenario_with("sample_rate", 1e12)}}, 2, "must be between 1 and 200000"},
      // 6. NaN and ranges of numeric options.
      {"rtol_nan", "verify", {"--model", "car", "--rtol", "nan", "--out", "{OUT}"}, {}, 2, "'nan' is not finite"},
      {"atol_nan", "verify", {"--model", "car", "--atol", "nan", "--out", "{OUT}"}, {}, 2, "'nan' is not finite"},
      {"rtol_negative", "verify", {"--model", "car", "--rtol", "-1e-8", "--out", "{OUT}"}, {}, 2, "outside (0, 0.1]"},
      {"domain_near_nan", "domain", {"--model", "car", "--out", "{OUT}", "slice", "--near", "nan"}, {}, 2, "not finite"},
      {"domain_near_negative", "domain", {"--model", "car", "--out", "{OUT}", "slice", "--near", "-1"}, {}, 2, "outside"},
      {"domain_on_tol_nan", "domain", {"--model", "car", "--out", "{OUT}", "check", "--on-tol", "nan"}, {}, 2, "not finite"},
      {"domain_threads_0", "domain", {"--model", "car", "--threads", "0", "--out", "{OUT}", "slice"}, {}, 2, "outside [1, 1024]"},
      {"gain_opt_global_fraction_nan", "gain_opt", {"--model", "car", "--global-fraction", "nan", "--out", "{OUT}"}, {}, 2,
       "not finite"},
      {"gain_opt_max_evals_0", "gain_opt", {"--model", "car", "--max-evals", "0", "--out", "{OUT}"}, {}, 2, "outside"},
      // 7. JSON overflow, unsafe names, unusable --out (checked before any work).
      {"json_number_overflow", "verify", {"--model", "car", "--scenario", "{S}/o.json", "--out", "{OUT}"},
       {{"o.json", overflow}}, 2, "o.json: unusable JSON"},
      {"objective_number_overflow", "gain_opt", {"--model", "car", "--objective", "{S}/obj.json", "--out", "{OUT}"},
       {{"obj.json", "{\"weights\": {\"ise\": 1e400}}"}}, 2, "obj.json: unusable JSON"},
      {"name_with_slash", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--out", "{OUT}"},
       {{"s.json", scenario_with("name", "../escape")}}, 2, "field 'name'"},
      {"name_dotdot", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--out", "{OUT}"},
       {{"s.json", scenario_with("name", "..")}}, 2, "not a safe file name"},
      {"name_300_chars", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--out", "{OUT}"},
       {{"s.json", scenario_with("name", std::string(300, 'a'))}}, 2, "not a safe file name"},
      {"out_is_a_file", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--out", "{S}/afile"},
       {{"s.json", car}, {"afile", "x"}}, 2, "--out"},
      {"out_under_proc", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--out", "/proc/qsfv-out"},
       {{"s.json", car}}, 2, "--out '/proc/qsfv-out'"},
      {"out_dev_full", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--out", "/dev/full"},
       {{"s.json", car}}, 2, "--out '/dev/full': cannot create the output directory: Not a directory"},
      {"out_read_only_fs", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--out", "/sys/qsfv-out"},
       {{"s.json", car}}, 2, "--out '/sys/qsfv-out'"},
      {"out_empty", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--out", ""}, {{"s.json", car}}, 2,
       "must not be empty"},
      {"domain_out_is_a_file", "domain", {"--model", "car", "--out", "{S}/afile", "slice", "--resolution", "4"},
       {{"afile", "x"}}, 2, "--out"},
      {"gain_opt_out_is_a_file", "gain_opt", {"--model", "car", "--max-evals", "2", "--out", "{S}/afile"},
       {{"afile", "x"}}, 2, "--out"},
      // 8. --gains errors are blamed on the gains file.
      {"gains_wrong_chain_sizes", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--gains", "{S}/g.json", "--out", "{OUT}"},
       {{"s.json", car}, {"g.json", gains({{-1.0, -1.0}, {-1.0}})}}, 2, "g.json: field 'poles[0]'"},
      {"gains_unpaired_complex", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--gains", "{S}/g.json", "--out", "{OUT}"},
       {{"s.json", car}, {"g.json", gains({{-1.0}, {json{-1.0, 1.0}, -1.0, -1.0}})}}, 2, "g.json: field 'poles[1]'"},
      {"gains_huge_pole", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--gains", "{S}/g.json", "--out", "{OUT}"},
       {{"s.json", car}, {"g.json", gains({{-1e300}, {-1.0, -1.0, -1.0}})}}, 2, "g.json: field 'poles[0][0]'"},
      // 9. Thresholds and limits.
      {"threshold_negative", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--out", "{OUT}"},
       {{"s.json", thr.dump()}}, 2, "field 'thresholds.cos_phi'"},
      {"limit_negative", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--out", "{OUT}"},
       {{"s.json", lim.dump()}}, 2, "field 'limits.tracking_final'"},
      {"limit_unknown", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--out", "{OUT}"},
       {{"s.json", limu.dump()}}, 2, "unknown limit"},
      // the new fields and options, bad values named.
      {"actuator_px4_on_car", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--out", "{OUT}"},
       {{"s.json", scenario_with("actuator", "px4")}}, 2, "'px4' needs a rotor model; car has no rotors"},
      {"airmode_3", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--out", "{OUT}"},
       {{"s.json", scenario_with("airmode", 3)}}, 2, "field 'airmode': PX4's airmode (MC_AIRMODE) is 0, 1 or 2, got 3"},
      {"airmode_without_px4", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--out", "{OUT}"},
       {{"s.json", scenario_with("airmode", 1)}}, 2, "an airmode needs the px4 actuator"},
      {"airmode_cli_7", "verify", {"--model", "sls", "--actuator", "px4", "--airmode", "7", "--out", "{OUT}"}, {}, 2,
       "--airmode"},
      {"ground_altitude_1e300", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--out", "{OUT}"},
       {{"s.json", scenario_with("ground_altitude", 1e300)}}, 2, "field 'ground_altitude': must be in [-1e5, 1e5] m"},
      {"full_saturation_limit_negative", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--out", "{OUT}"},
       {{"s.json", scenario_with("full_saturation_limit", -1)}}, 2, "field 'full_saturation_limit'"},
      {"gusts_half", "verify", {"--model", "sls", "--disturbance", "gusts=0.5", "--out", "{OUT}"}, {}, 2,
       "gusts must be 0 or 1, got 0.5"},
      // 10⁵ nested brackets (200 KB) overflowed the stack when a message dumped
      // them; the one JSON reader (core/json.hpp) refuses nesting deeper than 64 levels.
      {"deep_json_scenario", "verify", {"--model", "car", "--scenario", "{S}/d.json", "--out", "{OUT}"},
       {{"d.json", deep}}, 2, "d.json: nesting deeper than 64 levels"},
      {"deep_json_gains", "verify", {"--model", "car", "--gains", "{S}/d.json", "--out", "{OUT}"},
       {{"d.json", deep}}, 2, "d.json: nesting deeper than 64 levels"},
      {"deep_json_objective", "gain_opt", {"--model", "car", "--objective", "{S}/d.json", "--out", "{OUT}"},
       {{"d.json", deep}}, 2, "d.json: nesting deeper than 64 levels"},
      // One policy for every JSON input (core/json.hpp): a duplicate key is refused, never "the last wins".
      {"duplicate_key_scenario", "verify", {"--model", "car", "--scenario", "{S}/d.json", "--out", "{OUT}"},
       {{"d.json", R"({"format": "qsfv-scenario/1", "model": "car", "duration": 5, "duration": 6})"}}, 2,
       "d.json: top level: duplicate key \"duration\""},
      {"duplicate_key_gains", "verify", {"--model", "car", "--gains", "{S}/g.json", "--out", "{OUT}"},
       {{"g.json", R"({"poles": [[-1, -1], [-1]], "poles": [[-2, -2], [-2]]})"}}, 2, "g.json: top level: duplicate key \"poles\""},
      {"duplicate_key_objective", "gain_opt", {"--model", "car", "--objective", "{S}/o.json", "--out", "{OUT}"},
       {{"o.json", R"({"chains": [{"mode": "repeated", "mode": "spread"}]})"}}, 2, "o.json: field 'chains': duplicate key \"mode\""},
      // NaN passed CLI11's range check; run time bounded by control samples.
      {"max_failing_nan", "verify", {"--model", "sls", "--max-failing", "nan", "--out", "{OUT}"}, {}, 2, "'nan' is not finite"},
      {"control_samples_1e10", "verify",
       {"--model", "sls", "--scenario", "{S}/s.json", "--control-rate", "100000", "--out", "{OUT}"},
       {{"s.json", [] {
          json j = json::parse(verify::builtin_scenario_text("sls", "stabilize"));
          j["duration"] = 1e5;
          j["sample_rate"] = 1;
          return j.dump();
        }()}},
       2, "--control-rate: rate x duration = 1e+10 control samples, more than 1e+07"},
      // 10. Messages that say what is wrong.
      {"rtol_not_a_number", "verify", {"--model", "car", "--rtol", "abc", "--out", "{OUT}"}, {}, 2, "'abc' is not a number",
       "17976931348623157"},
      {"scenario_is_a_directory", "verify", {"--model", "car", "--scenario", "{S}/d.json", "--out", "{OUT}"},
       {{"d.json", "@DIR"}}, 2, "d.json: is a directory, not a file"},
      {"param_1e300", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--param", "l=1e300", "--out", "{OUT}"},
       {{"s.json", car}}, 2, "car parameter l (wheelbase [m]) must be finite and in (0, 1000], got 1e+300"},
      // 11. Unbounded allocation, blocking reads.
      {"resolution_100000", "domain", {"--model", "car", "--out", "{OUT}", "slice", "--resolution", "100000"}, {}, 2,
       "outside [2, 2000]"},
      {"scenario_is_a_fifo", "verify", {"--model", "car", "--scenario", "{S}/f.json", "--out", "{OUT}"},
       {{"f.json", "@FIFO"}}, 2, "f.json: is a FIFO, not a file"},
      // 12. Duplicates are errors.
      {"two_scenarios_one_name", "verify",
       {"--model", "car", "--scenario", "{S}/a.json", "--scenario", "{S}/b.json", "--out", "{OUT}"},
       {{"a.json", car}, {"b.json", other.dump()}}, 2, "is also the name of"},
      {"param_twice", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--param", "l=2", "--param", "l=3", "--out", "{OUT}"},
       {{"s.json", car}}, 2, "--param l is given twice"},
      {"param_nan", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--param", "l=nan", "--out", "{OUT}"},
       {{"s.json", car}}, 2, "is not finite"},
      // Control characters never reach the terminal; a 10 MB token gives a short message.
      {"scenario_name_with_escape", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--out", "{OUT}"},
       {{"s.json", scenario_with("name", "x\x1b[31mred\x07")}}, 2, "field 'name': 'x\\x1b[31mred\\x07' is not a safe file name",
       "\x1b"},
      {"scenario_10mb_token", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--out", "{OUT}"},
       {{"s.json", "{\"name\": " + std::string(10u << 20, '7') + "x}"}}, 2, "s.json: unusable JSON: ", "7777777777777777777777777777777777777777777777777777777777777777777777"},
      {"csv_cell_with_bell", "verify", {"--model", "car", "--scenario", "thesis-circle", "--replay", "{S}/l.csv", "--out", "{OUT}"},
       {{"l.csv", "t,x1,x2,x3,x4,u1,u2\n0,0,0,0,0,0,1\x07\n"}}, 2, "column 7 ('u2'): not a finite number: '1\\x07'", "\x07"},
      // 13. A UTF-8 byte-order mark is read past; a 2-D /t is named.
      {"csv_bom_then_bad_cell", "verify", {"--model", "car", "--scenario", "thesis-circle", "--replay", "{S}/l.csv", "--out", "{OUT}"},
       {{"l.csv", "\xEF\xBB\xBFt,x1,x2,x3,x4,u1,u2\n0,0,0,0,0,0,zz\n"}}, 2, "line 2, column 7 ('u2'): not a finite number: 'zz'"},
      // 15. --out is proven usable before a log is read.
      {"replay_out_checked_first", "verify", {"--model", "car", "--scenario", "thesis-circle", "--replay", "{S}/l.csv", "--out", "/proc/nope"},
       {{"l.csv", "not a log"}}, 2, "--out '/proc/nope'"},
      // 10. A campaign's run-time errors name the campaign file and variable, never a flag.
      {"campaign_nonphysical_plant", "verify", {"--model", "car", "--campaign", "{S}/c.json", "--out", "{OUT}"},
       {{"c.json", R"({"format": "qsfv-campaign-spec/1", "name": "neg", "model": "car", "scenario": "thesis-circle", "runs": 2,
                      "fixed": {"plant.l": -1.6}})"}}, 2, "c.json: field 'plant.l' (run 0): ", "--plant-param"},
      {"campaign_unknown_scenario", "verify", {"--model", "car", "--campaign", "{S}/c.json", "--out", "{OUT}"},
       {{"c.json", R"({"format": "qsfv-campaign-spec/1", "name": "neg", "model": "car", "scenario": "no-such", "runs": 2})"}}, 2,
       "c.json: field 'scenario': "},
      // 9. gain_opt --campaign with a non-physical plant: exit 2, nothing written.
      {"gain_opt_campaign_nonphysical_plant", "gain_opt", {"--model", "car", "--campaign", "{S}/c.json", "--out", "{OUT}"},
       {{"c.json", R"({"format": "qsfv-campaign-spec/1", "name": "neg", "model": "car", "scenario": "thesis-circle", "runs": 2,
                      "fixed": {"plant.l": -1.6}})"}}, 2, "c.json: field 'plant.l' (run 0): "},
      // A negative value is a value, not "not given".
      {"control_rate_minus_1", "verify", {"--model", "sls", "--control-rate", "-1", "--out", "{OUT}"}, {}, 2, "--control-rate"},
      {"control_delay_minus_1", "verify", {"--model", "sls", "--control-rate", "50", "--control-delay", "-1", "--out", "{OUT}"}, {}, 2,
       "--control-delay"},
      {"rotor_lag_minus_1", "verify", {"--model", "sls", "--actuator", "clip", "--control-rate", "50", "--rotor-lag", "-1", "--out", "{OUT}"},
       {}, 2, "--rotor-lag"},
      {"wind_minus_1", "verify", {"--model", "sls", "--wind", "-1", "--out", "{OUT}"}, {}, 2, "--wind"},
      {"gusts_minus_1", "verify", {"--model", "sls", "--gusts", "-1", "--out", "{OUT}"}, {}, 2, "--gusts"},
      {"noise_minus_1", "verify", {"--model", "sls", "--control-rate", "50", "--noise", "-1", "--out", "{OUT}"}, {}, 2, "--noise"},
      {"airmode_minus_1", "verify", {"--model", "sls", "--actuator", "px4", "--airmode", "-1", "--out", "{OUT}"}, {}, 2, "--airmode"},
      // Already handled before the sweep (kept so that they stay handled).
      {"unknown_model", "verify", {"--model", "boat", "--out", "{OUT}"}, {}, 2, "--model"},
      {"malformed_json", "verify", {"--model", "car", "--scenario", "{S}/m.json", "--out", "{OUT}"},
       {{"m.json", "{\"name\": \"x\",,}"}}, 2, "m.json: malformed JSON"},
      {"missing_scenario_file", "verify", {"--model", "car", "--scenario", "{S}/none.json", "--out", "{OUT}"}, {}, 2,
       "none.json: cannot open file"},
      {"unknown_param", "verify", {"--model", "car", "--scenario", "{S}/s.json", "--param", "zz=1", "--out", "{OUT}"},
       {{"s.json", car}}, 2, "unknown car parameter 'zz'"},
      {"car_has_no_load_output", "verify", {"--model", "car", "--output", "load", "--out", "{OUT}"}, {}, 2,
       "the car has one output"},
      {"report_missing_file", "report", {"{S}/none.h5", "--out", "{OUT}"}, {}, 2, "none.h5"},
      {"report_not_hdf5", "report", {"{S}/t.h5", "--out", "{OUT}"}, {{"t.h5", "not HDF5"}}, 2, "t.h5"},
  };
}

void PrintTo(const Row& r, std::ostream* os) { *os << r.name; }

class Hostile : public ::testing::TestWithParam<Row> {};

TEST_P(Hostile, ExitCodeMessageAndNothingLeft) {
  const Row& row = GetParam();
  const Sandbox sb;
  for (const auto& [name, content] : row.files) {
    const fs::path p = sb.path() / name;
    if (content == "@FIFO")
      ASSERT_EQ(::mkfifo(p.c_str(), 0644), 0);
    else if (content == "@DIR")
      fs::create_directories(p);
    else
      sb.write(name, content);
  }
  std::vector<std::string> args;
  for (const auto& a : row.args) args.push_back(expand(a, sb.path()));
  const Result r = run(row.job, args, sb.path(), 60);
  EXPECT_FALSE(r.timed_out) << "hung";
  EXPECT_EQ(r.code, row.code) << "stderr: " << r.err;
  EXPECT_NE(r.err.find(expand(row.fragment, sb.path())), std::string::npos)
      << "expected '" << row.fragment << "' in stderr: " << r.err;
  if (row.absent) {
    EXPECT_EQ(r.err.find(row.absent), std::string::npos) << r.err;
  }
  EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
  EXPECT_LT(r.err.size(), 4096u) << "an unbounded message";
  EXPECT_TRUE(entries(sb.path() / "out").empty()) << "left in --out: " << joined(entries(sb.path() / "out"));
}

INSTANTIATE_TEST_SUITE_P(Sweep, Hostile, ::testing::ValuesIn(rows()),
                         [](const ::testing::TestParamInfo<Row>& i) {
                           std::string n = i.param.name;
                           for (char& c : n)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return n;
                         });

// ---------------------------------------------------------------------------------------------
// 1. No shell: a path with ', ;, $() and spaces is used as a path and runs nothing.

TEST(NoShell, HostilePathRunsNothing) {
  const Sandbox sb;
  const std::string weird = "out/inj'; touch PWNED; echo '$(touch PWNED2) `touch PWNED3` x";
  const Result r = run("domain", {"--model", "car", "--out", weird, "slice", "--resolution", "10"}, sb.path(), 120);
  EXPECT_EQ(r.code, 0) << r.err;
  for (const char* f : {"PWNED", "PWNED2", "PWNED3"}) {
    EXPECT_FALSE(fs::exists(sb.path() / f)) << f << " was created: a shell ran";
    EXPECT_FALSE(fs::exists(sb.path() / "out" / f)) << f << " was created: a shell ran";
  }
  const fs::path dir = sb.path() / weird;
  EXPECT_TRUE(fs::exists(dir / "car-slice-theta-delta1.png")) << joined(entries(dir)) << r.err;  // gnuplot did draw
  EXPECT_TRUE(fs::exists(dir / "car-slice-theta-delta1.h5"));
  for (const auto& e : entries(dir)) EXPECT_EQ(e.find(".tmp"), std::string::npos) << e;

  // gain_opt's convergence plot and report's figures go through the same path handling.
  const fs::path s = sb.write("s.json", short_car());
  const Result g = run("gain_opt", {"--model", "car", "--scenario", s.string(), "--max-evals", "3", "--out", weird, "--quiet"},
                       sb.path(), 120);
  EXPECT_LE(g.code, 1) << g.err;
  EXPECT_TRUE(fs::exists(dir / "car-convergence.png")) << joined(entries(dir)) << g.err;
  const Result v = run("verify", {"--model", "car", "--scenario", s.string(), "--out", weird, "--quiet"}, sb.path(), 60);
  EXPECT_LE(v.code, 1) << v.err;
  const Result rep = run("report", {(dir / "car-cshort.h5").string(), "--out", weird + "/rep"}, sb.path(), 120);
  EXPECT_EQ(rep.code, 0) << rep.err;
  EXPECT_TRUE(fs::exists(dir / "rep" / "index.md")) << rep.err;
  for (const char* f : {"PWNED", "PWNED2", "PWNED3"}) EXPECT_FALSE(fs::exists(sb.path() / f)) << f;
}

// ---------------------------------------------------------------------------------------------
// 2, 3, 14. A full disk: a clear error (exit 4), nothing left — no temporary, no empty JSON.

/// Mounts a 64 KiB tmpfs at `dir` if the machine allows it.
bool mount_small_tmpfs(const fs::path& dir) {
  fs::create_directories(dir);
  return ::mount("tmpfs", dir.c_str(), "tmpfs", 0, "size=64k") == 0;
}

TEST(FullDisk, VerifyDomainGainOptFailCleanly) {
  const Sandbox sb;
  const fs::path s = sb.write("s.json", short_car());
  const fs::path disk = sb.path() / "disk";
  const bool tmpfs = mount_small_tmpfs(disk);
  // Where mounting is allowed, fill the 64 KiB tmpfs up to its last 4 KiB page; elsewhere a
  // file-size limit of 4 KiB makes every larger write fail with EFBIG, which exercises the same
  // paths as ENOSPC (every write checked, temporaries removed, exit 4).
  if (tmpfs) {
    std::ofstream filler(disk / "filler", std::ios::binary);
    filler << std::string(60 * 1024, 'x');
  }
  const long fsize = tmpfs ? 0 : 4096;
  std::cout << "[ full disk ] " << (tmpfs ? "64 KiB tmpfs, 4 KiB free" : "RLIMIT_FSIZE = 4 KiB (no mount permission)") << "\n";
  struct Case {
    const char* job;
    std::vector<std::string> args;
  };
  auto out = [&](const char* job) { return (disk / job).string(); };
  const std::vector<Case> cases = {
      {"verify", {"--model", "car", "--scenario", s.string(), "--out", out("verify")}},
      {"domain", {"--model", "car", "--out", out("domain"), "slice", "--resolution", "150"}},
      {"gain_opt", {"--model", "car", "--scenario", s.string(), "--max-evals", "2", "--out", out("gain_opt"), "--quiet"}},
  };
  for (const auto& c : cases) {
    const Result r = run(c.job, c.args, sb.path(), 120, fsize);
    EXPECT_EQ(r.code, 4) << c.job << ": " << r.err;
    EXPECT_NE(r.err.find("cannot write"), std::string::npos) << c.job << ": " << r.err;
    EXPECT_TRUE(entries(out(c.job)).empty()) << c.job << " left: " << joined(entries(out(c.job)));
  }
  if (tmpfs) ::umount(disk.c_str());
}

// under `ulimit -f` SIGXFSZ's default action killed verify (exit 153) and left
// its temporary behind; verify ignores it, so the write fails with EFBIG: exit 4, nothing left.
TEST(FullDisk, FileSizeLimitWithTheDefaultSigxfszIsAnIoError) {
  const Sandbox sb;
  const fs::path s = sb.write("s.json", short_car());
  const fs::path out = sb.path() / "lim";
  const Result r = run("verify", {"--model", "car", "--scenario", s.string(), "--out", out.string()}, sb.path(), 120, 4096,
                       /*ignore_xfsz=*/false);
  EXPECT_EQ(r.code, 4) << r.err;
  EXPECT_NE(r.err.find("cannot write"), std::string::npos) << r.err;
  EXPECT_TRUE(entries(out.string()).empty()) << "left: " << joined(entries(out.string()));
}

// ---------------------------------------------------------------------------------------------
// 4. Concurrent writers of the same files: every final file is complete.

TEST(Concurrency, TwoWritersLeaveCompleteFiles) {
  const Sandbox sb;
  const fs::path s = sb.write("s.json", short_car());
  const fs::path out = sb.path() / "out";
  const std::string exe = fs::absolute(fs::path(build_dir()) / "verify").string();
  for (int trial = 0; trial < 6; ++trial) {
    std::vector<std::thread> th;
    std::vector<Result> res(2);
    for (int k = 0; k < 2; ++k)
      th.emplace_back([&, k] {
        std::string wname = "w";
        wname.append(std::to_string(k));
        const fs::path cwd = sb.path() / wname;
        fs::create_directories(cwd);
        res[static_cast<std::size_t>(k)] = run("verify", {"--model", "car", "--scenario", s.string(), "--out", out.string(), "--quiet"}, cwd, 60);
      });
    for (auto& t : th) t.join();
    for (const auto& r : res) EXPECT_EQ(r.code, 1) << r.err;  // the thesis circle fails tracking by design
    EXPECT_EQ(entries(out), (std::vector<std::string>{"car-cshort.h5", "car-cshort.json"})) << joined(entries(out));
    core::h5::Reader h((out / "car-cshort.h5").string());
    EXPECT_EQ(h.attr_string("/", "format"), "qsfv-run/2");
    EXPECT_EQ(h.dataset("/t").shape.at(0), 21u);
    EXPECT_EQ(json::parse(slurp(out / "car-cshort.json"))["format"], "qsfv-summary/1");
  }
}

// ---------------------------------------------------------------------------------------------
// 14. Signals: SIGTERM/SIGINT remove the temporaries still held, and the process dies with the
// signal (the handler is the one every job installs).

TEST(Signals, TemporariesAreRemovedOnSigtermAndSigint) {
  const Sandbox sb;
  for (int sig : {SIGTERM, SIGINT}) {
    std::string tname = "r";
    tname.append(std::to_string(sig)).append(".h5");
    const fs::path target = sb.path() / tname;
    int pipefd[2];
    ASSERT_EQ(::pipe(pipefd), 0);
    const pid_t pid = ::fork();
    if (pid == 0) {
      core::install_signal_cleanup();
      core::TempPath tmp(target);
      std::ofstream(tmp.path()) << "half a file";
      const std::string p = tmp.path().string();
      (void)!::write(pipefd[1], p.c_str(), p.size());
      ::close(pipefd[1]);
      for (;;) ::pause();
    }
    ::close(pipefd[1]);
    char buf[4096] = {};
    const ssize_t n = ::read(pipefd[0], buf, sizeof buf - 1);
    ::close(pipefd[0]);
    ASSERT_GT(n, 0);
    const fs::path tmp(std::string(buf, static_cast<std::size_t>(n)));
    EXPECT_TRUE(fs::exists(tmp));
    EXPECT_EQ(tmp.filename().string().rfind(".r", 0), 0u) << tmp;  // hidden, beside the target
    ::kill(pid, sig);
    int status = 0;
    ::waitpid(pid, &status, 0);
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == sig);
    EXPECT_FALSE(fs::exists(tmp)) << "temporary left after signal " << sig;
    EXPECT_FALSE(fs::exists(target));
  }
}

TEST(Signals, SigtermDuringRunsLeavesNoTemporary) {
  const Sandbox sb;
  json j = shipped("sls", "figure8");
  j["name"] = "f8";
  j["duration"] = 4;
  const fs::path s = sb.write("s.json", j);
  const fs::path out = sb.path() / "out";
  const std::string exe = fs::absolute(fs::path(build_dir()) / "verify").string();
  for (int delay_ms : {50, 200, 400, 800}) {
    const pid_t pid = ::fork();
    if (pid == 0) {
      if (!std::freopen("/dev/null", "w", stdout) || !std::freopen("/dev/null", "w", stderr)) ::_exit(126);
      ::execl(exe.c_str(), exe.c_str(), "--model", "sls", "--scenario", s.c_str(), "--out", out.c_str(), "--quiet",
              static_cast<char*>(nullptr));
      ::_exit(127);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
    ::kill(pid, SIGTERM);
    int status = 0;
    ::waitpid(pid, &status, 0);
    for (const auto& e : entries(out)) {
      EXPECT_EQ(e.find(".tmp"), std::string::npos) << "after " << delay_ms << " ms: " << e;
      if (e == "sls-f8.h5") {
        EXPECT_EQ(core::h5::Reader((out / e).string()).attr_string("/", "format"), "qsfv-run/2");
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------
// 13. Readers validate shapes and finiteness; 14. a failed report leaves no figure folders.

/// A car run file in `dir` (the short thesis circle).
fs::path make_run(const Sandbox& sb) {
  const fs::path s = sb.write("s.json", short_car());
  const Result r = run("verify", {"--model", "car", "--scenario", s.string(), "--out", (sb.path() / "runs").string(), "--quiet"},
                       sb.path(), 60);
  EXPECT_EQ(r.code, 1) << r.err;
  return sb.path() / "runs" / "car-cshort.h5";
}

/// Replaces dataset `name` of an HDF5 file by a rows × cols matrix filled with `value`.
void replace_dataset(const fs::path& file, const std::string& name, hsize_t rows, hsize_t cols, double value) {
  H5::H5File f(file.string(), H5F_ACC_RDWR);
  f.unlink(name);
  const hsize_t dims[2] = {rows, cols};
  H5::DataSpace space(cols == 0 ? 1 : 2, dims);
  H5::DataSet ds = f.createDataSet(name, H5::PredType::IEEE_F64LE, space);
  std::vector<double> v(static_cast<std::size_t>(rows * (cols == 0 ? 1 : cols)), value);
  ds.write(v.data(), H5::PredType::NATIVE_DOUBLE);
}

/// Replaces dataset `name` by a chunked one that declares `rows` × `cols` values but stores none
/// (a few KB on disk: HDF5 allocates chunks only when written).
void declare_huge_dataset(const fs::path& file, const std::string& name, hsize_t rows, hsize_t cols) try {
  H5::H5File f(file.string(), H5F_ACC_RDWR);
  if (f.nameExists(name)) f.unlink(name);
  const hsize_t dims[2] = {rows, cols}, chunk[2] = {std::min<hsize_t>(rows, 1024), cols == 0 ? 1 : cols};
  H5::DataSpace space(cols == 0 ? 1 : 2, dims);
  H5::DSetCreatPropList props;
  props.setChunk(cols == 0 ? 1 : 2, chunk);
  f.createDataSet(name, H5::PredType::IEEE_F64LE, space, props);
} catch (const H5::Exception& e) {
  FAIL() << "HDF5: " << e.getFuncName() << ": " << e.getDetailMsg();
}

// a small file declaring 2^40 samples is refused before any allocation.
TEST(TamperedRunFile, HugeDeclaredDatasetIsRefusedBeforeAllocating) {
  const Sandbox sb;
  const fs::path run_file = make_run(sb);
  declare_huge_dataset(run_file, "/t", hsize_t{1} << 40, 0);
  EXPECT_LT(fs::file_size(run_file), 1u << 20);
  const Result rep = run("report", {run_file.string(), "--out", (sb.path() / "out").string()}, sb.path(), 60);
  EXPECT_EQ(rep.code, 2) << rep.err;
  EXPECT_CONTAINS(rep.err, run_file.string());
  EXPECT_CONTAINS(rep.err, "dataset '/t' declares 1099511627776 values, more than the 67108864 qsfv reads");
  EXPECT_TRUE(entries(sb.path() / "out").empty()) << joined(entries(sb.path() / "out"));
  // The same file as a flight log for --replay: its shapes are checked first.
  const Result rp = run("verify", {"--model", "car", "--scenario", (sb.path() / "s.json").string(), "--replay", run_file.string(),
                                   "--out", (sb.path() / "out").string()},
                        sb.path(), 60);
  EXPECT_EQ(rp.code, 2) << rp.err;
  EXPECT_CONTAINS(rp.err, "/t has 1099511627776 samples (1 to ");
  declare_huge_dataset(run_file, "/t", 21, 2);  // 13: a 2-D /t
  const Result two = run("verify", {"--model", "car", "--scenario", (sb.path() / "s.json").string(), "--replay",
                                    run_file.string(), "--out", (sb.path() / "out").string()},
                         sb.path(), 60);
  EXPECT_EQ(two.code, 2) << two.err;
  EXPECT_CONTAINS(two.err, "/t must be 1-D (N samples), it has rank 2");
  EXPECT_TRUE(entries(sb.path() / "out").empty());
}

// a campaign's statistics with a worst run without draws, or a field of the
// wrong type, is refused naming the attribute and field; report never reads it as another type.
TEST(TamperedCampaignFile, StatisticsFieldsAreTypeChecked) {
  const Sandbox sb;
  sb.write("s.json", short_car());
  sb.write("c.json", json{{"format", "qsfv-campaign-spec/1"}, {"name", "tamper"}, {"model", "car"}, {"scenario", "s.json"},
                          {"runs", 2}, {"vary", {{"x0.0", {{"dist", "uniform"}, {"min", -0.01}, {"max", 0.01}}}}}});
  const Result c = run("verify", {"--model", "car", "--campaign", (sb.path() / "c.json").string(), "--threads", "1", "--out",
                                  (sb.path() / "runs").string()},
                       sb.path(), 120);
  ASSERT_TRUE(c.code == 0 || c.code == 1) << c.err;
  const fs::path file = sb.path() / "runs" / "tamper.campaign.h5";
  json original;
  {
    const core::h5::Reader r(file.string());
    original = json::parse(r.attr_string("/", "statistics_json"));
  }
  auto with_statistics = [&](const std::function<void(json&)>& edit) {
    json st = original;  // one edit at a time
    edit(st);
    H5::H5File f(file.string(), H5F_ACC_RDWR);
    f.removeAttr("statistics_json");
    const std::string text = st.dump();
    H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
    f.createAttribute("statistics_json", type, H5::DataSpace(H5S_SCALAR)).write(type, text);
  };
  {  // nested 10^5 deep: refused by the one JSON reader before any value is built (no stack overflow)
    H5::H5File f(file.string(), H5F_ACC_RDWR);
    f.removeAttr("statistics_json");
    const std::string text = "{\"checks\": " + std::string(100000, '[') + std::string(100000, ']') + "}";
    H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
    f.createAttribute("statistics_json", type, H5::DataSpace(H5S_SCALAR)).write(type, text);
  }
  const Result deep = run("report", {file.string(), "--out", (sb.path() / "out").string()}, sb.path(), 120);
  EXPECT_EQ(deep.code, 2) << deep.err;
  EXPECT_CONTAINS(deep.err, file.string() + ": root attribute statistics_json: nesting deeper than 64 levels");
  EXPECT_TRUE(entries(sb.path() / "out").empty()) << joined(entries(sb.path() / "out"));
  const std::vector<std::pair<std::function<void(json&)>, std::string>> cases = {
      {[](json& st) { st["worst_run"] = {{"index", 0}}; }, ""},  // no draws: fine, and no invalid read
      {[](json& st) { st["worst_run"]["draws"] = {{"x0.0", "big"}}; }, "field 'worst_run.draws.x0.0': expected a number"},
      {[](json& st) { st["failing_fraction"] = "half"; }, "field 'failing_fraction': expected a number"},
      {[](json& st) { st["checks"] = {{"decay", {{"failing", 1.5}}}}; }, "field 'checks.decay.failing': expected an integer"},
  };
  for (const auto& [edit, fragment] : cases) {
    SCOPED_TRACE(fragment);
    with_statistics(edit);
    const Result r = run("report", {file.string(), "--out", (sb.path() / "out").string()}, sb.path(), 120);
    if (fragment.empty()) {
      EXPECT_EQ(r.code, 0) << r.err;
      fs::remove_all(sb.path() / "out");
      continue;
    }
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_CONTAINS(r.err, file.string() + ": root attribute statistics_json: " + fragment);
    EXPECT_TRUE(entries(sb.path() / "out").empty()) << joined(entries(sb.path() / "out"));
  }
}

// the campaign seed is stored exactly (2^53 + 1 is not a double).
TEST(CampaignSeed, IsStoredExactly) {
  const Sandbox sb;
  sb.write("s.json", short_car());
  sb.write("c.json", json{{"format", "qsfv-campaign-spec/1"}, {"name", "seed"}, {"model", "car"}, {"scenario", "s.json"}, {"runs", 1},
                          {"seed", 9007199254740993ull}, {"vary", {{"x0.0", {{"dist", "uniform"}, {"min", 0}, {"max", 0.01}}}}}});
  const Result r = run("verify", {"--model", "car", "--campaign", (sb.path() / "c.json").string(), "--threads", "1", "--out",
                                  (sb.path() / "out").string()},
                       sb.path(), 120);
  ASSERT_TRUE(r.code == 0 || r.code == 1) << r.err;
  const core::h5::Reader h(((sb.path() / "out") / "seed.campaign.h5").string());
  EXPECT_EQ(h.attr_int("/", "seed"), 9007199254740993LL);
  const Result big = run("verify", {"--model", "car", "--campaign", (sb.path() / "c.json").string(), "--seed",
                                    "9223372036854775808", "--out", (sb.path() / "out2").string()},
                         sb.path(), 30);
  EXPECT_EQ(big.code, 2) << big.err;
  EXPECT_CONTAINS(big.err, "--seed");
}

// --gnuplot that is not a program is an error; a failing one is named with its output.
TEST(FailedReport, GnuplotThatIsNotAProgramIsExitTwo) {
  const Sandbox sb;
  const fs::path run_file = make_run(sb);
  const Result dir = run("report", {run_file.string(), "--gnuplot", "/tmp", "--out", (sb.path() / "out").string()}, sb.path(), 60);
  EXPECT_EQ(dir.code, 2) << dir.err;
  EXPECT_CONTAINS(dir.err, "--gnuplot '/tmp': not an executable program (a directory)");
  EXPECT_TRUE(entries(sb.path() / "out").empty());
  const Result f = run("report", {run_file.string(), "--gnuplot", "/bin/false", "--out", (sb.path() / "out").string()}, sb.path(), 60);
  EXPECT_NE(f.code, 0) << f.err;
  EXPECT_CONTAINS(f.err, "gnuplot failed on");
  EXPECT_CONTAINS(f.err, "exit 1");
  EXPECT_CONTAINS(f.err, "(gnuplot printed nothing)");
  EXPECT_EQ(f.err.find(".log"), std::string::npos) << "cites a log that is removed: " << f.err;
  EXPECT_TRUE(entries(sb.path() / "out").empty()) << joined(entries(sb.path() / "out"));
}

TEST(TamperedRunFile, WrongColumnCountIsRefused) {
  const Sandbox sb;
  const fs::path run_file = make_run(sb);
  replace_dataset(run_file, "/x", 21, 3, 0.0);  // the car has 4 states
  const Result r = run("report", {run_file.string(), "--out", (sb.path() / "out").string()}, sb.path(), 60);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("'/x'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("21 x 4"), std::string::npos) << r.err;
  EXPECT_TRUE(entries(sb.path() / "out").empty()) << joined(entries(sb.path() / "out"));
}

TEST(TamperedRunFile, NonFiniteMarginsAreRefused) {
  const Sandbox sb;
  const fs::path run_file = make_run(sb);
  replace_dataset(run_file, "/margins/cos_phi", 21, 0, std::nan(""));
  const Result r = run("report", {run_file.string(), "--out", (sb.path() / "out").string()}, sb.path(), 60);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("/margins/cos_phi"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("not finite"), std::string::npos) << r.err;
  EXPECT_TRUE(entries(sb.path() / "out").empty()) << joined(entries(sb.path() / "out"));
}

// An option a subcommand would ignore is an error: trajectory takes the model from the file.
TEST(IgnoredOption, TrajectoryRefusesAnotherModel) {
  const Sandbox sb;
  const fs::path run_file = make_run(sb);
  const Result r = run("domain", {"--model", "sls", "--out", (sb.path() / "out").string(), "trajectory", run_file.string()},
                       sb.path(), 60);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("--model: trajectory takes the model, output and parameters from the run file"), std::string::npos) << r.err;
  EXPECT_TRUE(entries(sb.path() / "out").empty()) << joined(entries(sb.path() / "out"));
  // Even the file's own model is refused: the option would do nothing.
  const Result same = run("domain", {"--model", "car", "--out", (sb.path() / "out").string(), "trajectory", "--no-plot",
                                     run_file.string()},
                          sb.path(), 60);
  EXPECT_EQ(same.code, 2) << same.err;
  const Result ok = run("domain", {"--out", (sb.path() / "out").string(), "trajectory", "--no-plot", run_file.string()},
                        sb.path(), 60);
  EXPECT_LE(ok.code, 1) << ok.err;  // without the option it runs
}

TEST(FailedReport, GnuplotFailureLeavesNoFigureFolder) {
  const Sandbox sb;
  const fs::path run_file = make_run(sb);
  const Result r = run("report", {run_file.string(), "--out", (sb.path() / "out").string(), "--gnuplot", "/bin/false"},
                       sb.path(), 60);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("gnuplot failed"), std::string::npos) << r.err;
  EXPECT_TRUE(entries(sb.path() / "out").empty()) << joined(entries(sb.path() / "out"));
}

// A run whose time is bounded still completes only when it reaches its final time: the
// "completed" check compares the time actually reached (5; and the final time is a sample).
TEST(Completed, FinalTimeIsAlwaysASample) {
  const Sandbox sb;
  json j = short_car();
  j["duration"] = 0.5;
  j["sample_rate"] = 3;
  const fs::path s = sb.write("s.json", j);
  const Result r = run("verify", {"--model", "car", "--scenario", s.string(), "--out", (sb.path() / "out").string(), "--quiet"},
                       sb.path(), 60);
  ASSERT_LE(r.code, 1) << r.err;
  const json sum = json::parse(r.out)[0];
  EXPECT_DOUBLE_EQ(sum["t_end"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(sum["checks"]["completed"]["value"].get<double>(), 0.5);
  EXPECT_TRUE(sum["checks"]["completed"]["pass"].get<bool>());
  core::h5::Reader h((sb.path() / "out" / "car-cshort.h5").string());
  EXPECT_EQ(h.dataset("/t").data, (std::vector<double>{0.0, 1.0 / 3.0, 0.5}));
}

}  // namespace

// Every text that reaches a gnuplot script (paths, titles, indicator descriptions) goes through
// core::gnuplot_quote: gnuplot must read back exactly the text, and run nothing. Two consecutive
// apostrophes (e.g. "ψ''") broke the former single-quoted form; a backquote inside double quotes
// is command substitution in gnuplot, so it must not reach the script as a backquote.
TEST(GnuplotQuote, RoundTripsHostileTextAndRunsNothing) {
  if (qsfv_test::shell("command -v gnuplot > /dev/null 2>&1") != 0) GTEST_FAIL() << "gnuplot is a dependency (gnuplot-nox)";
  const std::string dir = testing::TempDir() + "/gnuplot_quote";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::vector<std::string> texts = {"psi''", "x''''y", "'lead", "a`touch PWNED`b", "back\\slash \\n",
                                          "quo\"te", "@foo $(touch PWNED2) ;", "τ3 enters ψ'' with cos φ"};
  std::ofstream gp(dir + "/q.gp");
  gp << "foo = \"MACRO\"\n";
  for (const auto& t : texts) gp << "print " << core::gnuplot_quote(t) << "\n";
  gp.close();
  ASSERT_EQ(qsfv_test::shell("cd " + dir + " && gnuplot q.gp > out.txt 2>&1"), 0) << qsfv_test::slurp(dir + "/out.txt");
  std::istringstream got(qsfv_test::slurp(dir + "/out.txt"));
  for (const auto& t : texts) {
    std::string line;
    std::getline(got, line);
    EXPECT_EQ(line, t);
  }
  EXPECT_FALSE(std::filesystem::exists(dir + "/PWNED"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/PWNED2"));
  // The planted defect: the former single-quoted form fails on two consecutive apostrophes.
  std::ofstream bad(dir + "/bad.gp");
  bad << "print 'x''''y'\n";
  bad.close();
  EXPECT_NE(qsfv_test::shell("cd " + dir + " && gnuplot bad.gp > bad.txt 2>&1"), 0);
}

namespace {

// Commands printed for pasting (the provenance command line, gain_opt's next step) quote what a
// shell would split or expand, and leave plain words alone.
TEST(ShellWord, QuotesWhatAShellWouldExpand) {
  EXPECT_EQ(core::shell_word("qsfv-out/gain_opt/sls-gains.json"), "qsfv-out/gain_opt/sls-gains.json");
  EXPECT_EQ(core::shell_word("my dir/x.json"), "'my dir/x.json'");
  EXPECT_EQ(core::shell_word("it's $(rm -rf)"), "'it'\\''s $(rm -rf)'");
  EXPECT_EQ(core::shell_word(""), "''");
}

}  // namespace
