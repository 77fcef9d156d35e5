// `domain check` on a test model with a planted singularity: the completeness search must find it
// when it is not listed, and the check must pass (soundness included) when it is; a listed
// condition that is *not* singular (the circle shifted outwards) must fail the measured soundness.
//
// Planted model (n = m = 2, driftless, y = x):  ẋ = G(x) u,  G = diag(x0 − 2, x0² + x1² − r²).
// D° = D⟨0⟩ = G: singular on the line x0 = 2 (the "known" condition a) and on the circle
// x0² + x1² = r² (the planted one). The listed circle has radius r + shift (shift = 0: correct).
// The evaluator for this model is instantiated here (order 1).
#include "domain/check.hpp"
#include "domain/slice.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace {

struct Planted {
  static constexpr int n = 2;
  static constexpr int m = 2;
  static constexpr const char* name = "planted";
  double r = 0.5;      ///< radius of the planted singular circle
  double shift = 0.0;  ///< the listed circle has radius r + shift (a planted defect when ≠ 0)

  models::ParamList params() const { return {{"r", r}, {"shift", shift}}; }
  Planted with_param(std::string_view p, double v) const {
    Planted q = *this;
    if (p == "r")
      q.r = v;
    else if (p == "shift")
      q.shift = v;
    else
      throw models::ParamError("unknown planted parameter " + std::string(p));
    return q;
  }
  template <typename T>
  models::Vec<T, n> f(const models::Vec<T, n>&) const {
    return models::Vec<T, n>::Constant(T(0.0));
  }
  template <typename T>
  models::Mat<T, n, m> G(const models::Vec<T, n>& x) const {
    models::Mat<T, n, m> g = models::Mat<T, n, m>::Constant(T(0.0));
    g(0, 0) = x(0) - 2.0;
    g(1, 1) = x(0) * x(0) + x(1) * x(1) - r * r;
    return g;
  }
  template <typename T>
  models::Vec<T, m> h(const models::Vec<T, n>& x) const {
    return x;
  }
  models::Vec<double, n> nominal_state() const { return models::Vec<double, n>::Zero(); }
  std::optional<std::string> chart_violation(const models::Vec<double, n>&) const { return std::nullopt; }
};

}  // namespace

namespace domain {
template <>
struct ModelTraits<Planted> {
  using Model = Planted;
  static std::vector<std::string> state_names() { return {"x0", "x1"}; }
  static std::vector<std::pair<std::string, std::string>> aliases() { return {}; }
  static std::string output_name(const Model&) { return "x"; }
  static std::vector<ConditionSpec> conditions() {
    return {{"a", "x0 − 2", "test: listed", ConditionKind::rank, 0.1, 0.05, "x0", true},
            {"circle", "x0² + x1² − (r + shift)²", "test: planted", ConditionKind::rank, 0.1, 0.05, "x1", false}};
  }
  template <typename V1>
  static void condition_values(const Model& model, const models::Vec<double, 2>& x, const models::Vec<double, 2>&, const V1&,
                         double* out) {
    out[0] = x(0) - 2.0;
    const double R = model.r + model.shift;
    out[1] = x(0) * x(0) + x(1) * x(1) - R * R;
  }
  template <typename Probe>
  static void place_on(const Probe& P, const std::string& name, typename Probe::State& s, std::mt19937_64& rng) {
    if (name == "a") {
      s.x(0) = 2.0;
    } else {
      const double t = std::uniform_real_distribution<double>(-std::numbers::pi, std::numbers::pi)(rng);
      const double R = P.model().r + P.model().shift;
      s.x(0) = R * std::cos(t);
      s.x(1) = R * std::sin(t);
    }
  }
  static std::vector<std::pair<std::string, double>> reference() { return {}; }
  static SliceSpec default_slice() { return {"x0", "x1", {-1, 3}, {-1.5, 1.5}}; }
  static std::vector<std::pair<std::string, Range>> default_box() {
    return {{"x0", {-1, 3}}, {"x1", {-1.5, 1.5}}, {"v1_0_0", {-1, 1}}, {"v1_1_0", {-1, 1}}};
  }
};
}  // namespace domain

namespace {

// Jet order 2 (the structure needs 1): with N = 1, GCC 12 reports false -Warray-bounds in the
// evaluator (its z̃ buffer has size N = 1).
using PlantedProbe = domain::Probe<Planted, 2>;

const PlantedProbe& probe() {
  static const Planted model{};
  static const PlantedProbe P(model, qsf::analyze(model));
  return P;
}

domain::CheckOptions fast_options() {
  domain::CheckOptions o;
  o.starts = 8;
  o.global_evals = 1500;
  o.local_evals = 500;
  o.samples = 100;
  return o;
}

TEST(DomainPlanted, StructureAndNormalization) {
  const auto& S = probe().structure();
  ASSERT_TRUE(S.supported) << S.diagnostic;
  EXPECT_EQ(S.s0, 2);
  EXPECT_EQ(S.orders, (std::vector<int>{1, 1}));
  EXPECT_DOUBLE_EQ(probe().sigma_ref(), 1.0);  // S D_ref = diag(−1, −1)
  // σ_rel = min(|x0 − 2| / 2, |x0² + x1² − r²| / r²) for this diagonal D°.
  auto s = probe().reference();
  s.x << 0.3, -0.2;
  const auto smp = probe().evaluate(s);
  EXPECT_NEAR(smp.sigma, std::min(1.7 / 2, std::abs(0.09 + 0.04 - 0.25) / 0.25), 1e-14);
}

TEST(DomainPlanted, SearchFindsThePlantedCircleWhenItIsNotListed) {
  auto o = fast_options();
  o.thesis_only = true;  // known list: only "a"
  const auto r = domain::run_check(probe(), o);
  ASSERT_EQ(r.known, (std::vector<std::string>{"a"}));
  ASSERT_EQ(r.soundness.size(), 1u);
  EXPECT_TRUE(r.soundness[0].pass) << r.soundness[0].detail;
  EXPECT_TRUE(r.unlisted);
  EXPECT_FALSE(r.pass);
  EXPECT_LE(r.best_sigma, o.tol);
  EXPECT_LE(r.confirm_sigma, 1e-10);
  double x0 = 0, x1 = 0;
  for (const auto& [k, v] : r.witness) {
    if (k == "x0") x0 = v;
    if (k == "x1") x1 = v;
  }
  EXPECT_NEAR(x0 * x0 + x1 * x1, 0.25, 1e-9) << "witness (" << x0 << ", " << x1 << ") is not on the planted circle";
  EXPECT_GE(std::abs(x0 - 2.0), 0.05);  // and it respects the known condition's ε
  EXPECT_GT(r.evals, 8 * 1500);
}

TEST(DomainPlanted, CheckPassesWhenThePlantedConditionIsListed) {
  const auto o = fast_options();
  const auto r = domain::run_check(probe(), o);
  ASSERT_EQ(r.soundness.size(), 2u);
  for (const auto& s : r.soundness) {
    EXPECT_TRUE(s.pass) << s.name << ": " << s.detail;
    EXPECT_EQ(s.sound_samples, 100) << s.name;
    // D° = D̃_p here: exactly on either curve the evaluator refuses the pivot block. That is
    // recorded as such, never as σ_rel = 0; soundness rests on the measured approach.
    EXPECT_EQ(s.on_refused, 100) << s.name;
    EXPECT_EQ(s.on_measured, 0) << s.name;
    EXPECT_TRUE(std::isnan(s.on_max)) << s.name;
    EXPECT_NEAR(s.order, 1.0, 0.05) << s.name;  // simple zeros
    // σ_rel ∝ d¹ along the whole path 1e−2 … 1e−8, evaluable to its end.
    EXPECT_NEAR(s.exponent, 1.0, 0.02) << s.name;
    EXPECT_GT(s.exponent_min, 0.9) << s.name;
    EXPECT_EQ(s.fitted, 100) << s.name;
    EXPECT_DOUBLE_EQ(s.min_distance, 1e-8) << s.name;
    EXPECT_EQ(s.statement, "rank drop") << s.name;
  }
  EXPECT_FALSE(r.unlisted);
  EXPECT_TRUE(r.pass);
  // The best minimum lies on an ε boundary: σ_rel = ε/2 (line, scale 2) or ε/r² · … (circle).
  EXPECT_GT(r.best_sigma, 1e-3);
  EXPECT_LT(r.best_sigma, 0.05);
}

// Planted defect: the listed circle has radius r + 0.1 = 0.6, where D° is regular
// (σ_rel = |0.36 − 0.25| / 0.25 = 0.44 exactly on it). Measured: σ_rel does not vanish on the
// approach (exponent ≈ 0), so the condition is unsound and the check fails.
TEST(DomainPlanted, ShiftedCircleFailsTheMeasuredSoundness) {
  static const Planted model = Planted{}.with_param("shift", 0.1);
  static const PlantedProbe P(model, qsf::analyze(model));
  auto o = fast_options();
  o.samples = 40;
  o.completeness = false;
  const auto r = domain::run_check(P, o);
  ASSERT_EQ(r.soundness.size(), 2u);
  const auto& line = r.soundness[0];
  const auto& circle = r.soundness[1];
  EXPECT_TRUE(line.pass) << line.detail;
  EXPECT_NEAR(line.exponent, 1.0, 0.02);
  EXPECT_FALSE(circle.pass) << circle.detail;
  EXPECT_FALSE(r.soundness_pass);
  EXPECT_FALSE(r.pass);
  EXPECT_EQ(circle.sound_samples, 0);
  EXPECT_NEAR(circle.exponent, 0.0, 0.01) << circle.detail;
  EXPECT_LT(std::abs(circle.exponent_min), 0.05);
  EXPECT_EQ(circle.statement, "regular");
  EXPECT_EQ(circle.on_measured, 40);  // D° is formed (and regular) on the wrong circle
  EXPECT_EQ(circle.on_singular, 0);
  EXPECT_NEAR(circle.on_max, 0.44, 1e-9);
  EXPECT_DOUBLE_EQ(circle.min_distance, 1e-8);
  // The true circle is still found by the search when the wrong one is the only one listed.
  o.completeness = true;
  o.soundness = false;
  const auto s = domain::run_check(P, o);
  EXPECT_TRUE(s.unlisted);
}

TEST(DomainPlanted, SliceTracesBothCurves) {
  domain::SliceOptions o;
  o.resolution = 41;
  const auto r = domain::run_slice(probe(), o);
  ASSERT_EQ(r.curves.size(), 2u);
  ASSERT_FALSE(r.curves[0].empty());
  ASSERT_FALSE(r.curves[1].empty());
  for (const auto& s : r.curves[0]) EXPECT_NEAR(s.x0, 2.0, 1e-12);  // a is linear in x0
  for (const auto& s : r.curves[1]) EXPECT_NEAR(std::hypot(s.x0, s.y0), 0.5, 0.01);
}

}  // namespace
