// `verify --report` (issue "edges a user hits", item 12): one command for the first look — the runs
// and their HTML/Markdown report with figures.
//   ReportOfTheRunsJustMade  verify --report writes OUT/report/index.{md,html} naming each run it made
//                            (and only those: a run file already in OUT from before is not in it)
#include "test_util.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace {

namespace fs = std::filesystem;

TEST(VerifyReportFlag, ReportOfTheRunsJustMade) {
  REQUIRE_VERIFY_EXE();
  const qsfv_test::TempDir d;
  ASSERT_EQ(qsfv_test::run_verify("--model car --scenario circle-on-track --out out --quiet", d.p).code, 0);
  const auto r = qsfv_test::run_verify("--model pvtol --scenario step --report --out out", d.p);
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_CONTAINS(r.out, "report: out/report/index.html");
  const std::string md = qsfv_test::slurp(d.p / "out" / "report" / "index.md");
  EXPECT_CONTAINS(md, "pvtol/step");
  EXPECT_EQ(md.find("circle-on-track"), std::string::npos) << "the report holds the runs of this invocation only";
  EXPECT_TRUE(fs::exists(d.p / "out" / "report" / "index.html"));
  bool png = false;
  for (const auto& e : fs::recursive_directory_iterator(d.p / "out" / "report")) png = png || e.path().extension() == ".png";
  EXPECT_TRUE(png) << "figures";
}

}  // namespace
