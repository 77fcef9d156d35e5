// `verify --list-params` (issue "edges a user hits", item 7): every model's parameter names, which
// appeared only in an error message, are listed with default, unit, meaning and accepted range —
// from the same table the model validates with.
//   EveryModelListsEveryParameter  for every registered model: one row per params() entry, its
//                                  default the model's, its unit non-empty
//   ReadmeHoldsTheTables           README.md's "Model parameters" holds each model's output verbatim
//   TheTableIsTheValidation        planted: a value just outside a listed range is refused naming
//                                  the same meaning and unit; the bound itself (closed side) is accepted
#include "registry/registry.hpp"
#include "test_util.hpp"

#include <gtest/gtest.h>

#include <string>

namespace {

TEST(ListParams, EveryModelListsEveryParameter) {
  REQUIRE_VERIFY_EXE();
  const qsfv_test::TempDir d;
  for (const auto& model : registry::model_names()) {
    const auto r = qsfv_test::run_verify("--model " + model + " --list-params", d.p);
    ASSERT_EQ(r.code, 0) << model << ": " << r.err;
    EXPECT_CONTAINS(r.out, "| name | default | unit | meaning | accepted |");
    registry::visit_model(model, [&]<typename M>(std::type_identity<M>) {
      const auto values = M{}.params();
      ASSERT_EQ(values.size(), M::param_specs.size()) << model;
      for (std::size_t i = 0; i < values.size(); ++i) {
        EXPECT_EQ(values[i].first, M::param_specs[i].name) << model;
        EXPECT_FALSE(std::string(M::param_specs[i].unit).empty()) << model << " " << values[i].first;
        EXPECT_CONTAINS(r.out, "| `" + values[i].first + "` | " + core::fmt_g(values[i].second) + " | " + M::param_specs[i].unit);
      }
    });
  }
}

TEST(ListParams, ReadmeHoldsTheTables) {
  REQUIRE_VERIFY_EXE();
  const qsfv_test::TempDir d;
  const std::string readme = qsfv_test::slurp(std::string(QSFV_SOURCE_DIR) + "/README.md");
  for (const auto& model : registry::model_names()) {
    const auto r = qsfv_test::run_verify("--model " + model + " --list-params", d.p);
    ASSERT_EQ(r.code, 0);
    EXPECT_NE(readme.find(r.out), std::string::npos) << "README.md lacks the current table of " << model << ":\n" << r.out;
  }
}

TEST(ListParams, TheTableIsTheValidation) {
  registry::visit_model("sls", []<typename M>(std::type_identity<M>) {
    for (const auto& p : M::param_specs) {
      try {
        (void)M{}.with_param(p.name, p.lo_closed ? p.lo - 1e-9 : p.lo);
        ADD_FAILURE() << p.name << " accepted its excluded lower bound";
      } catch (const models::ParamError& e) {
        EXPECT_CONTAINS(std::string(e.what()), std::string(p.meaning) + " [" + p.unit + "]");
      }
      if (p.lo_closed) {
        EXPECT_NO_THROW((void)M{}.with_param(p.name, p.lo)) << p.name;
      }
      EXPECT_NO_THROW((void)M{}.with_param(p.name, p.hi)) << p.name;
    }
  });
}

}  // namespace
