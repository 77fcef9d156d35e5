// tests/verify_provenance_test.cpp — result files say what produced them, and are never
// silently replaced by another configuration.
//
//   * every run file records the command line, the scenario JSON as given, the gains file path
//     and content, the parameter overrides, the qsfv version and git describe, and a config_hash;
//   * a run with overrides (--gains, --param, --output, tolerances) is written under its own
//     name <model>-<scenario>-<hash8>, beside the plain run, which stays untouched;
//   * a user scenario named like a built-in is refused (exit 2) where the built-in's file is,
//     unless --force;
//   * --dump-scenario prints a built-in's JSON; run from a file it is the same configuration
//     (same hash), so it may overwrite the built-in's result.
#include "test_util.hpp"
#include "core/h5io.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace {

using qsfv_test::slurp;

namespace fs = std::filesystem;
using nlohmann::json;

class Provenance : public ::testing::Test {
 protected:
  void SetUp() override {
    const char* b = std::getenv("QSFV_BUILD_DIR");
    ASSERT_NE(b, nullptr) << "run via ctest";
    exe_ = fs::path(b) / "verify";
    dir_ = fs::temp_directory_path() / ("qsfv_prov_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) +
                                        "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  /// Runs verify with `args`; stdout/stderr into files; returns the exit status.
  int verify(const std::string& args) {
    const std::string cmd = exe_.string() + " " + args + " > " + (dir_ / "stdout").string() + " 2> " + (dir_ / "stderr").string();
    return qsfv_test::shell(cmd);
  }
  std::string err() const { return slurp(dir_ / "stderr"); }
  std::string out() const { return slurp(dir_ / "stdout"); }
  /// A 2 s car scenario file named `name`.
  fs::path car_scenario(const std::string& name, double l = 1.0) {
    json j = json::parse(slurp(std::string(QSFV_SOURCE_DIR) + "/scenarios/car/thesis-circle.json"));
    j["name"] = name;
    j["duration"] = 2;
    j["params"]["l"] = l;
    const fs::path p = dir_ / (name + "-" + std::to_string(l) + ".json");
    std::ofstream(p) << j.dump(2);
    return p;
  }
  fs::path exe_, dir_;
};

TEST_F(Provenance, RunFilesRecordWhatProducedThem) {
  const fs::path sc = car_scenario("cshort");
  const fs::path g = dir_ / "g.json";
  std::ofstream(g) << R"({"format": "qsfv-gains/1", "model": "car", "poles": [[-0.004], [-0.03, -0.03, -0.03]]})";
  ASSERT_EQ(verify("--model car --scenario " + sc.string() + " --gains " + g.string() + " --param l=1.1 --out " +
                   (dir_ / "out").string() + " --quiet"),
            1)
      << err();
  const json summary = json::parse(out())[0];
  const std::string hash = summary["config_hash"];
  ASSERT_EQ(hash.size(), 16u);
  const fs::path h5 = dir_ / "out" / ("car-cshort-" + hash.substr(0, 8) + ".h5");
  ASSERT_TRUE(fs::exists(h5)) << "a run with overrides gets its own name";
  const core::h5::Reader r(h5.string());
  EXPECT_EQ(r.attr_string("/", "config_hash"), hash);
  EXPECT_EQ(r.attr_string("/provenance", "scenario_json"), slurp(sc));
  EXPECT_EQ(r.attr_string("/provenance", "scenario_source"), sc.string());
  EXPECT_EQ(r.attr_string("/provenance", "gains_json"), slurp(g));
  EXPECT_EQ(r.attr_string("/provenance", "gains_file"), fs::absolute(g).string());
  EXPECT_EQ(json::parse(r.attr_string("/provenance", "param_overrides")), (json{{"l", 1.1}}));
  EXPECT_NE(r.attr_string("/provenance", "command_line").find("--param l=1.1"), std::string::npos);
  EXPECT_EQ(r.attr_string("/provenance", "qsfv_version"), QSFV_VERSION);
  EXPECT_FALSE(r.attr_string("/provenance", "git_describe").empty());
  EXPECT_EQ(summary["provenance"]["gains_json"], slurp(g));
  EXPECT_EQ(r.attr_double("/params", "l"), 1.1);
}

TEST_F(Provenance, OverridesNeverReplaceThePlainRun) {
  const fs::path sc = car_scenario("cshort");
  const std::string o = " --out " + (dir_ / "out").string() + " --quiet";
  ASSERT_EQ(verify("--model car --scenario " + sc.string() + o), 1) << err();
  const std::string plain = slurp(dir_ / "out" / "car-cshort.json");
  ASSERT_EQ(verify("--model car --scenario " + sc.string() + " --param l=1.2" + o), 1) << err();
  ASSERT_EQ(verify("--model car --scenario " + sc.string() + " --rtol 1e-9" + o), 1) << err();
  EXPECT_EQ(slurp(dir_ / "out" / "car-cshort.json"), plain) << "the plain run was replaced";
  int h5 = 0;
  for (const auto& e : fs::directory_iterator(dir_ / "out")) h5 += e.path().extension() == ".h5";
  EXPECT_EQ(h5, 3);
}

TEST_F(Provenance, ScenarioNamedLikeABuiltinIsRefusedWithoutForce) {
  const std::string o = " --out " + (dir_ / "out").string() + " --quiet";
  ASSERT_EQ(verify("--model car --scenario " + car_scenario("cshort", 1.0).string() + o), 1) << err();
  const fs::path other = car_scenario("cshort", 1.3);  // same name, another wheelbase
  EXPECT_EQ(verify("--model car --scenario " + other.string() + o), 2);
  EXPECT_NE(err().find("car-cshort.h5 exists and was written by a different configuration"), std::string::npos) << err();
  EXPECT_NE(err().find("--force"), std::string::npos);
  EXPECT_EQ(core::h5::Reader((dir_ / "out" / "car-cshort.h5").string()).attr_double("/params", "l"), 1.0);
  EXPECT_EQ(verify("--model car --scenario " + other.string() + " --force" + o), 1) << err();
  EXPECT_EQ(core::h5::Reader((dir_ / "out" / "car-cshort.h5").string()).attr_double("/params", "l"), 1.3);
}

TEST_F(Provenance, DumpedBuiltinIsTheSameConfiguration) {
  ASSERT_EQ(verify("--model car --dump-scenario thesis-circle"), 0) << err();
  const std::string text = out();
  EXPECT_EQ(text, slurp(std::string(QSFV_SOURCE_DIR) + "/scenarios/car/thesis-circle.json"));
  const fs::path f = dir_ / "tc.json";
  std::ofstream(f) << text;
  const std::string o = " --out " + (dir_ / "out").string() + " --quiet";
  ASSERT_EQ(verify("--model car" + o), 1) << err();
  const std::string h1 = core::h5::Reader((dir_ / "out" / "car-thesis-circle.h5").string()).attr_string("/", "config_hash");
  EXPECT_EQ(verify("--model car --scenario " + f.string() + o), 1) << "not refused: same configuration; " << err();
  EXPECT_EQ(core::h5::Reader((dir_ / "out" / "car-thesis-circle.h5").string()).attr_string("/", "config_hash"), h1);
  EXPECT_EQ(verify("--model car --dump-scenario nope"), 2);
  EXPECT_NE(err().find("unknown scenario 'nope'"), std::string::npos) << err();
}

}  // namespace
