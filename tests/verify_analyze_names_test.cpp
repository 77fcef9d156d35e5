// `verify --analyze` names rows and inputs by the registry's coordinates (issue "edges a user hits",
// item 6: it printed bare 0-based indices "[2, 3]" where the docs say "(P3, ψ)").
//   SlsCentreByName  independent rows [P3, psi], pivot inputs [thrust, tau3], step 1 rows [P1, P2]
//   CarByName        the car too: no bare index where a name exists
#include "test_util.hpp"

#include <gtest/gtest.h>

namespace {

TEST(AnalyzeNames, SlsCentreByName) {
  REQUIRE_VERIFY_EXE();
  const qsfv_test::TempDir d;
  const auto r = qsfv_test::run_verify("--model sls --analyze", d.p);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.out, "(rows: outputs [P1, P2, P3, psi]; columns: inputs [thrust, tau1, tau2, tau3])");
  EXPECT_CONTAINS(r.out, "independent rows (y~<0>) [P3, psi], dependent rows (y^<0>) [P1, P2]");
  EXPECT_CONTAINS(r.out, "pivot inputs [thrust, tau3] eliminated through y~^(r) = v1; free inputs [tau1, tau2]");
  EXPECT_CONTAINS(r.out, "step 1: r<1> = [4, 4] for rows [P1, P2]");
  EXPECT_CONTAINS(r.out, "total orders [6, 6, 2, 2] of [P1, P2, P3, psi], sum 16 of n = 16");
}

TEST(AnalyzeNames, CarByName) {
  REQUIRE_VERIFY_EXE();
  const qsfv_test::TempDir d;
  const auto r = qsfv_test::run_verify("--model car --analyze", d.p);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out.find("rows (y~<0>) [0"), std::string::npos) << r.out;  // planted: the old numeric form
  EXPECT_CONTAINS(r.out, "(rows: outputs [");
}

}  // namespace
