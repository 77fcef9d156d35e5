// Check tables name units (issue "edges a user hits", item 6): the terminal table, the run file's
// /checks NAME_unit attributes and the report's check table carry each check's unit.
//   SlsFigure8Units  completed s, linearity rel., tracking_final m (the worst output P1's), margins
//                    ratio, energy rel. — in the table, the file and the report
//   CarInputsInRadAndMixedOutputs  the car's inputs check in the bounded quantity's unit (rad);
//                    outputs of two units (quadrotor) read "m or rad", of one (car) "m"
#include "core/h5io.hpp"
#include "test_util.hpp"
#include "verify/checks/checks.hpp"
#include "verify/config/scenario.hpp"
#include "verify/run/run.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace {

namespace fs = std::filesystem;

/// The table row of check `name` in verify's stdout.
std::string row_of(const std::string& out, const std::string& name) {
  const auto at = out.find("\n  " + name + " ");
  if (at == std::string::npos) return {};
  return out.substr(at + 1, out.find('\n', at + 1) - at - 1);
}

TEST(Units, SlsFigure8Units) {
  REQUIRE_VERIFY_EXE();
  const qsfv_test::TempDir d;
  const auto r = qsfv_test::run_verify("--model sls --scenario figure8 --out out", d.p);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.out, " unit ");
  EXPECT_CONTAINS(row_of(r.out, "completed"), " s ");
  EXPECT_CONTAINS(row_of(r.out, "linearity"), " rel. ");
  EXPECT_CONTAINS(row_of(r.out, "tracking_final"), " m ");
  EXPECT_CONTAINS(row_of(r.out, "margins"), " ratio ");
  const core::h5::Reader f((d.p / "out" / "sls-figure8.h5").string());
  EXPECT_EQ(f.attr_string("/checks", "tracking_final_unit"), "m");
  EXPECT_EQ(f.attr_string("/checks", "energy_unit"), "rel.");
  const std::string report = fs::path(qsfv_test::verify_exe()).parent_path().string() + "/report";
  ASSERT_EQ(qsfv_test::run_shell("'" + report + "' out/sls-figure8.h5 --out rep --quiet", d.p).code, 0);
  EXPECT_CONTAINS(qsfv_test::slurp(d.p / "rep" / "index.md"), "| check | value | limit | unit | pass | detail |");
}

TEST(Units, CarInputsInRadAndMixedOutputs) {
  const verify::RunData run = verify::run_scenario(verify::builtin_scenario("car", "circle-on-track"), {});
  bool seen = false;
  for (const auto& c : run.checks)
    if (c.name == "inputs") {
      seen = true;
      EXPECT_EQ(verify::check_unit(c, run), "rad");
    }
  EXPECT_TRUE(seen);
  verify::CheckResult deg{"degradation", 0, 0, "<=", true, "", nlohmann::json::object()};
  EXPECT_EQ(verify::check_unit(deg, run), "m");  // the car's outputs are both positions
  const verify::RunData quad = verify::run_scenario(verify::builtin_scenario("quadrotor", "stabilize"), {});
  EXPECT_EQ(verify::check_unit(deg, quad), "m or rad");  // x, y, z and yaw
  verify::CheckResult unknown{"no_such_check", 0, 0, "<=", true, "", nlohmann::json::object()};
  EXPECT_EQ(verify::check_unit(unknown, quad), "-");
}

}  // namespace
