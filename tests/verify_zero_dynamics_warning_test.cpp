// An output that leaves zero dynamics is said so where the user looks (issue "edges a user hits",
// item 8): `verify --output load` ran without a word although --analyze says "NOT a full
// linearization: zero dynamics of dimension 4".
//   LoadOutputWarnsInTableSummaryAndReport  sls --output load: the run's table, the summary line
//                                           and the report name the dimension (16 − Σρ = 16 − 12 = 4)
//   FullLinearizationSaysNothing            planted beside it: the centre output (Σρ = 16) has no warning
#include "test_util.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace {

namespace fs = std::filesystem;

TEST(ZeroDynamicsWarning, LoadOutputWarnsInTableSummaryAndReport) {
  REQUIRE_VERIFY_EXE();
  const qsfv_test::TempDir d;
  const auto r = qsfv_test::run_verify("--model sls --output load --scenario stabilize --out out", d.p);
  ASSERT_NE(r.code, 2) << r.err;
  EXPECT_CONTAINS(r.out, "WARNING: output load is NOT a full linearization: zero dynamics of dimension 4");
  EXPECT_CONTAINS(r.out, "(of the linearized coordinates only: output load leaves zero dynamics of dimension 4)");
  const std::string report = fs::path(qsfv_test::verify_exe()).parent_path().string() + "/report";
  std::string h5;  // sls-stabilize-<hash of the output choice>.h5
  for (const auto& e : fs::directory_iterator(d.p / "out"))
    if (e.path().extension() == ".h5") h5 = e.path().string();
  ASSERT_FALSE(h5.empty());
  const auto rep = qsfv_test::run_shell("'" + report + "' '" + h5 + "' --out rep --quiet", d.p);
  ASSERT_EQ(rep.code, 0) << rep.out << rep.err;
  EXPECT_CONTAINS(qsfv_test::slurp(d.p / "rep" / "index.md"),
                  "WARNING: output load is NOT a full linearization: zero dynamics of dimension 4 of the 16 states");
}

TEST(ZeroDynamicsWarning, FullLinearizationSaysNothing) {
  REQUIRE_VERIFY_EXE();
  const qsfv_test::TempDir d;
  const auto r = qsfv_test::run_verify("--model sls --scenario stabilize --out out", d.p);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out.find("zero dynamics"), std::string::npos) << r.out;
}

}  // namespace
