// The model registry (registry/): every registered model's trait is consistent with itself and
// with the model (indicator counts and signed forms, jet order = what the QSFA needs, default
// scenarios built in and passing the parser), visit_model reaches each by name, and unknown
// names are refused with the list of known models.
#include "registry/registry.hpp"
#include "verify/config/scenario.hpp"

#include "test_util.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <algorithm>
#include <set>

namespace {

template <typename Model>
void check_trait() {
  using Trait = registry::ModelTrait<Model>;
  SCOPED_TRACE(Model::name);
  const auto ind = Trait::indicators();
  EXPECT_EQ(static_cast<int>(ind.size()), Trait::indicator_count);
  EXPECT_LE(Trait::indicator_count, registry::kMaxIndicators);
  std::set<std::string> names;
  for (const auto& i : ind) {
    EXPECT_TRUE(names.insert(i.name).second) << "duplicate indicator " << i.name;
    EXPECT_GT(i.threshold, 0) << i.name;
  }
  EXPECT_TRUE(names.count("sigma_rel")) << "every model watches the generic sigma_rel";
  for (int a : Trait::abs_indicators) EXPECT_LT(a, Trait::indicator_count);
  // |s| of the signed forms equals the indicator (the root functions rely on it).
  const Model model{};
  models::Vec<double, Model::n> x = model.nominal_state();
  for (int i = 0; i < Model::n; ++i) x(i) += 0.1 * (i + 1) / Model::n;
  models::Vec<double, Model::m> u = models::Vec<double, Model::m>::Constant(1.0);
  std::array<double, registry::kMaxIndicators> v{}, s{};
  Trait::indicator_values(model, x, u, 1.0, v.data());
  Trait::abs_indicator_signed(model, x, u, s.data());
  for (std::size_t j = 0; j < Trait::abs_indicators.size(); ++j)
    EXPECT_DOUBLE_EQ(std::abs(s[j]), v[static_cast<std::size_t>(Trait::abs_indicators[j])]) << ind[Trait::abs_indicators[j]].name;
  // The jet order is what the QSFA needs for the default output.
  const qsf::Structure S = qsf::analyze(model);
  ASSERT_TRUE(S.supported) << S.diagnostic;
  EXPECT_EQ(Trait::jet_order, S.required_jet_order());
  EXPECT_EQ(static_cast<int>(Trait::chain_bounds(S.orders).size()), Model::m);
  // Outputs, names and built-in scenarios.
  ASSERT_FALSE(Trait::outputs().empty());
  EXPECT_EQ(Trait::output_name(model), Trait::outputs().front());
  EXPECT_EQ(static_cast<int>(Trait::state_names().size()), Model::n);
  EXPECT_EQ(static_cast<int>(Trait::input_names().size()), Model::m);
  ASSERT_FALSE(Trait::default_scenarios().empty());
  for (const auto& sc : Trait::default_scenarios()) {
    const verify::Scenario parsed = verify::builtin_scenario(Model::name, sc);
    EXPECT_EQ(parsed.model, Model::name);
    EXPECT_EQ(parsed.output, Trait::outputs().front());
  }
  // Every condition domain proves names a placement (place_on throws for unknown names).
  for (const auto& c : Trait::conditions(model)) EXPECT_FALSE(c.name.empty());
}

template <typename... Ms>
void check_all(registry::ModelList<Ms...>) {
  (check_trait<Ms>(), ...);
}

/// The number of models registry/models.cmake lists (qsfv_model(NAME …) lines).
std::size_t models_cmake_entries() {
  std::ifstream in(std::string(QSFV_SOURCE_DIR) + "/registry/models.cmake");
  std::string line;
  std::size_t k = 0;
  while (std::getline(in, line))
    if (line.rfind("qsfv_model(", 0) == 0) ++k;
  return k;
}

// An edit of a built-in scenario must rebuild what embeds it: the configure step reads the files,
// so each must be an input of the configure step (CMAKE_CONFIGURE_DEPENDS) in the build files.
TEST(Registry, EditingABuiltInScenarioRebuilds) {
  const char* dir = std::getenv("QSFV_BUILD_DIR");
  const std::string ninja = qsfv_test::slurp(std::string(dir ? dir : "build") + "/build.ninja");
  ASSERT_FALSE(ninja.empty()) << "build.ninja not found (a Ninja build is what .ci/run and ./qsfv use)";
  const auto rerun = ninja.find("build build.ninja");
  ASSERT_NE(rerun, std::string::npos);
  const std::string inputs = ninja.substr(rerun, ninja.find("\n\n", rerun) - rerun);
  int n = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(std::string(QSFV_SOURCE_DIR) + "/scenarios"))
    if (e.path().extension() == ".json" && e.path().parent_path().filename() != "scenarios") {
      ++n;
      EXPECT_NE(inputs.find(e.path().string()), std::string::npos) << e.path() << " is not an input of the configure step";
    }
  EXPECT_GT(n, 8);
}

TEST(Registry, EveryTraitIsConsistent) { check_all(registry::ShippedModels{}); }

TEST(Registry, NamesAreSortedAndVisitReachesEach) {
  // Derived from registry/models.cmake, so that adding a model changes nothing here.
  const auto names = registry::model_names();
  EXPECT_TRUE(std::is_sorted(names.begin(), names.end()));
  EXPECT_EQ(names.size(), models_cmake_entries());
  for (const char* shipped : {"car", "pvtol", "quadrotor", "sls"})
    EXPECT_NE(std::find(names.begin(), names.end(), shipped), names.end()) << shipped;
  for (const auto& n : names) {
    const int dims = registry::visit_model(n, []<typename M>(std::type_identity<M>) { return M::n * 100 + M::m; });
    const std::string name = registry::visit_model(n, []<typename M>(std::type_identity<M>) { return std::string(M::name); });
    EXPECT_EQ(name, n);
    EXPECT_GT(dims, 0);
  }
  EXPECT_EQ(registry::visit_model("pvtol", []<typename M>(std::type_identity<M>) { return M::n; }), 6);
  EXPECT_EQ(registry::visit_model("quadrotor", []<typename M>(std::type_identity<M>) { return M::n; }), 12);
}

TEST(Registry, UnknownModelIsInputErrorListingTheKnown) {
  try {
    registry::visit_model("plane", []<typename M>(std::type_identity<M>) { return 0; });
    FAIL() << "no error";
  } catch (const core::InputError& e) {
    EXPECT_EQ(std::string(e.what()), "--model: unknown model 'plane' (known: " + registry::known_models() + ")");
  }
  EXPECT_FALSE(registry::is_model("Car"));
  EXPECT_EQ(registry::outputs_text("sls"), "centre, load");
}

}  // namespace
