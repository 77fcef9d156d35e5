// `domain check`: measured soundness of every known condition of both shipped models (≥ 100
// random generalized states on each, approached from 1e−2 to 1e−8 with the exponent of σ_rel or
// κ_rel fitted), what changes with the load-point output, the invariances
// that let the search box leave coordinates out, and determinism across thread counts.
#include "domain/domain.hpp"
#include "registry/registry.hpp"

#include <gtest/gtest.h>

#include <omp.h>

#include <cmath>
#include <limits>
#include <map>
#include <random>

namespace {

domain::CheckOptions soundness_only(int samples = 100) {
  domain::CheckOptions o;
  o.samples = samples;
  o.completeness = false;
  return o;
}

/// Bitwise the same numbers (NaN equal to NaN).
bool same(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (!(a[i] == b[i] || (std::isnan(a[i]) && std::isnan(b[i])))) return false;
  return true;
}

std::map<std::string, domain::SoundnessRow> rows(const domain::CheckResult& r) {
  std::map<std::string, domain::SoundnessRow> m;
  for (const auto& s : r.soundness) m[s.name] = s;
  return m;
}

// A distance no sample reached reads "none" in the soundness detail (it read "QSF accepts to nan");
// planted beside it: a reached one is printed.
TEST(DomainCheck, UnreachedDistanceIsNoneNotNan) {
  domain::SoundnessRow row;  // (soundness_detail: domain/check.hpp, namespace detail)
  row.samples = 4;
  row.min_distance = 1e-6;
  row.min_resolved = std::numeric_limits<double>::quiet_NaN();
  row.min_accepted = std::numeric_limits<double>::quiet_NaN();
  row.statement = "rank drop";
  const std::string s = domain::detail::soundness_detail(row, true, domain::CheckOptions{});
  EXPECT_EQ(s.find("nan"), std::string::npos) << s;
  EXPECT_EQ(s.find("inf"), std::string::npos) << s;
  EXPECT_NE(s.find("p median none min none"), std::string::npos) << s;
  EXPECT_NE(s.find("resolved to none, QSF accepts to none"), std::string::npos) << s;
  EXPECT_NE(s.find("evaluable to 1.0e-06"), std::string::npos) << s;
}

TEST(DomainCheck, SlsCentreEveryKnownConditionIsSound) {
  const auto r = domain::check_model({"sls", "centre", {}}, soundness_only());
  ASSERT_EQ(r.soundness.size(), 7u);
  for (const auto& s : r.soundness) {
    EXPECT_TRUE(s.pass) << s.name << ": " << s.detail;
    EXPECT_EQ(s.samples, 100);
    EXPECT_EQ(s.sound_samples, 100) << s.name;
    EXPECT_EQ(s.off_regular, 100) << s.name;
    EXPECT_EQ(s.fitted, 100) << s.name;
    // Measured along the whole path 1e−2 … 1e−8.
    EXPECT_DOUBLE_EQ(s.min_distance, 1e-8) << s.name;
    if (s.kind == "rank") {
      // On the condition: either measured (σ_rel ≤ on_tol) or refused by the evaluator —
      // counted apart, never recorded as σ_rel = 0.
      EXPECT_EQ(s.on_singular + s.on_refused, 100) << s.name;
      EXPECT_EQ(s.on_measured + s.on_refused, 100) << s.name;
      if (s.on_measured > 0) {
        EXPECT_LE(s.on_max, 1e-8) << s.name;
        EXPECT_GE(s.on_strict, s.on_measured * 95 / 100) << s.name << ": σ_rel ≤ 1e−10 for almost all samples";
      }
      EXPECT_NEAR(s.order, 1.0, 0.05) << s.name << ": D° vanishes linearly";
      EXPECT_NEAR(s.exponent, 1.0, 0.02) << s.name << ": σ_rel ∝ d";
      // The worst of the 100 fits includes the noise-limited end of the path (below d ≈ 3e−7 for
      // cos φ): it moves with the last bits of D° (cos φ: 0.68 since the sin/cos jets and the pivot
      // solve multiply by reciprocals instead of dividing), well above the soundness threshold 0.5.
      EXPECT_GT(s.exponent_min, 0.6) << s.name;
      EXPECT_EQ(s.statement, "rank drop") << s.name;
    } else {
      EXPECT_EQ(s.on_refused, 100) << s.name;  // outside the chart
    }
  }
  const auto m = rows(r);
  // The pivot block D̃_p is singular exactly on q·Rn3 = 0 and cos α = 0: the evaluator refuses
  // every sample there (formerly recorded as σ_rel := 0); the approach measures σ_rel ∝ d.
  for (const char* c : {"q_dot_Rn3", "cos_alpha"}) {
    EXPECT_EQ(m.at(c).on_refused, 100) << c;
    EXPECT_EQ(m.at(c).on_measured, 0) << c;
    EXPECT_TRUE(std::isnan(m.at(c).on_max)) << c;
    EXPECT_GT(m.at(c).exponent_min, 0.95) << c;
  }
  // ū = 0 and g − P̈3 = 0 vanish through B: D° is formed on them and σ_rel measured there.
  for (const char* c : {"thrust", "g_minus_acc"}) EXPECT_EQ(m.at(c).on_measured, 100) << c;
  // cos θ = 0 is only a chart/pole: σ_rel stays O(0.1) next to it while κ_rel ∝ 1/d.
  EXPECT_GT(m.at("cos_theta").approach_sigma, 1e-2);
  EXPECT_GT(m.at("cos_theta").approach_cond, 1e5);
  EXPECT_EQ(m.at("cos_theta").statement, "pole");
  EXPECT_NEAR(m.at("cos_theta").exponent, 0.0, 0.02);
  EXPECT_NEAR(m.at("cos_theta").cond_exponent, 1.0, 0.02);
  EXPECT_GT(m.at("cos_theta").cond_exponent_min, 0.5);
  // cos β = 0 also drops the rank (q3 = cos α cos β → 0).
  EXPECT_LT(m.at("cos_beta").approach_sigma, 1e-4);
  EXPECT_EQ(m.at("cos_beta").statement, "rank drop");
  EXPECT_NEAR(m.at("cos_beta").exponent, 1.0, 0.02);
  EXPECT_TRUE(r.soundness_pass);
}

TEST(DomainCheck, CarEveryKnownConditionIsSound) {
  const auto r = domain::check_model({"car", "", {}}, soundness_only());
  ASSERT_EQ(r.soundness.size(), 3u);
  const auto m = rows(r);
  for (const auto& s : r.soundness) {
    EXPECT_TRUE(s.pass) << s.name << ": " << s.detail;
    EXPECT_DOUBLE_EQ(s.min_distance, 1e-8) << s.name;
  }
  EXPECT_NEAR(m.at("cos_theta").order, 1.0, 0.05);
  EXPECT_NEAR(m.at("delta1").order, 2.0, 0.05);  // B = δ1² / (l cos²φ cos³θ)
  EXPECT_NEAR(m.at("cos_theta").exponent, 1.0, 0.02);
  EXPECT_NEAR(m.at("delta1").exponent, 2.0, 0.05);
  EXPECT_GT(m.at("delta1").exponent_min, 1.5);
  // cos φ = 0: B → ∞, a pole of D° (the chart refuses it), no rank drop: κ_rel ∝ 1/cos²φ.
  EXPECT_GT(m.at("cos_phi").approach_sigma, 0.1);
  EXPECT_GT(m.at("cos_phi").approach_cond, 1e10);
  EXPECT_EQ(m.at("cos_phi").statement, "pole");
  EXPECT_NEAR(m.at("cos_phi").exponent, 0.0, 0.02);
  EXPECT_NEAR(m.at("cos_phi").cond_exponent, 2.0, 0.02);
}

TEST(DomainCheck, SlsLoadOutputWithMassiveRodHasItsOwnList) {
  const auto r = domain::check_model({"sls", "load", {}}, soundness_only(30));
  EXPECT_EQ(r.header.orders, (std::vector<int>{4, 4, 2, 2}));
  EXPECT_EQ(r.header.zero_dynamics_dim, 4);
  // Not the centre output's list (q·Rn3, g − p̈3 and cos α are not singular for y = [p_L, ψ],
  // and cos β is only a chart boundary: domain_soundness_test), but the pivot surface.
  EXPECT_EQ(r.known, (std::vector<std::string>{"cos_phi", "thrust", "cos_theta", "load_surface"}));
  for (const auto& s : r.soundness) EXPECT_TRUE(s.pass) << s.name << ": " << s.detail;
  EXPECT_TRUE(r.soundness_pass);
  // With a massless rod the load point is the centre of oscillation again: the centre's list.
  const auto r0 = domain::check_model({"sls", "load", {{"m_C", 0.0}}}, soundness_only(30));
  EXPECT_EQ(r0.header.orders, (std::vector<int>{6, 6, 2, 2}));
  EXPECT_EQ(r0.known.size(), 7u);
  EXPECT_TRUE(r0.soundness_pass);
}

TEST(DomainCheck, ThesisListMissesTheHorizontalRod) {
  domain::CheckOptions o;
  o.soundness = false;
  o.thesis_only = true;
  o.starts = 4;
  o.global_evals = 2000;
  o.local_evals = 500;
  const auto r = domain::check_model({"sls", "", {}}, o);
  EXPECT_TRUE(r.unlisted);
  double alpha = 0;
  for (const auto& [k, v] : r.witness)
    if (k == "alpha") alpha = v;
  EXPECT_NEAR(std::cos(alpha), 0.0, 1e-6) << "witness alpha = " << alpha;
}

TEST(DomainCheck, BoxLeavesOutCoordinatesDoesNotDependOn) {
  // D° is invariant under p_L and v_L (SLS) and under y1, y2 (car): the default boxes omit them.
  using SlsProbe = domain::Probe<models::SlungLoad, registry::ModelTrait<models::SlungLoad>::jet_order>;
  const models::SlungLoad sls;
  const SlsProbe P(sls, qsf::analyze(sls));
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> U(-0.8, 0.8);
  for (int t = 0; t < 10; ++t) {
    auto s = P.reference();
    for (int i = 3; i < 16; ++i) s.x(i) = U(rng);
    for (int k = 0; k <= 4; ++k) s.v1(0, k) = 3 * U(rng), s.v1(1, k) = U(rng);
    const auto a = P.evaluate(s);
    for (int i : {0, 1, 2, 8, 9, 10}) s.x(i) += 5 * U(rng);
    const auto b = P.evaluate(s);
    EXPECT_NEAR(a.sigma, b.sigma, 1e-9 * a.sigma);
  }
  using CarProbe = domain::Probe<models::KinematicCar, registry::ModelTrait<models::KinematicCar>::jet_order>;
  const models::KinematicCar car;
  const CarProbe C(car, qsf::analyze(car));
  auto s = C.reference();
  s.x << 0, 0, 0.3, -0.2;
  const double a = C.evaluate(s).sigma;
  s.x(0) = 7, s.x(1) = -3;
  EXPECT_DOUBLE_EQ(C.evaluate(s).sigma, a);
}

TEST(DomainCheck, SameResultWithOneAndTwoThreads) {
  domain::CheckOptions o;
  o.samples = 20;
  o.starts = 6;
  o.global_evals = 1500;
  o.local_evals = 400;
  o.seed = 42;
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  const auto a = domain::check_model({"sls", "", {}}, o);
  const auto ca = domain::check_model({"car", "", {}}, o);
  omp_set_num_threads(2);
  const auto b = domain::check_model({"sls", "", {}}, o);
  const auto cb = domain::check_model({"car", "", {}}, o);
  omp_set_num_threads(saved);
  for (const auto* p : {&a, &ca}) {
    const auto& x = *p;
    const auto& y = p == &a ? b : cb;
    ASSERT_EQ(x.starts.size(), y.starts.size());
    for (std::size_t s = 0; s < x.starts.size(); ++s) {
      EXPECT_EQ(x.starts[s].sigma, y.starts[s].sigma) << "start " << s;
      EXPECT_EQ(x.starts[s].evals, y.starts[s].evals) << "start " << s;
      EXPECT_EQ(x.starts[s].z, y.starts[s].z) << "start " << s;
    }
    EXPECT_EQ(x.best, y.best);
    EXPECT_EQ(x.evals, y.evals);
    ASSERT_EQ(x.soundness.size(), y.soundness.size());
    for (std::size_t c = 0; c < x.soundness.size(); ++c) {
      EXPECT_EQ(std::isnan(x.soundness[c].on_max), std::isnan(y.soundness[c].on_max));
      if (!std::isnan(x.soundness[c].on_max)) {
        EXPECT_EQ(x.soundness[c].on_max, y.soundness[c].on_max);
      }
      EXPECT_EQ(x.soundness[c].off_min, y.soundness[c].off_min);
      EXPECT_EQ(x.soundness[c].draws, y.soundness[c].draws);
      EXPECT_TRUE(same(x.soundness[c].sample_exponent, y.soundness[c].sample_exponent)) << x.soundness[c].name;
      EXPECT_TRUE(same(x.soundness[c].path_sigma, y.soundness[c].path_sigma)) << x.soundness[c].name;
    }
  }
  // A different seed gives a different search.
  o.seed = 43;
  const auto c = domain::check_model({"car", "", {}}, o);
  EXPECT_NE(c.starts[0].z, ca.starts[0].z);
}

TEST(DomainCheck, SliceIsTheSameWithOneAndTwoThreads) {
  domain::SliceOptions o;
  o.resolution = 12;
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  const auto a = domain::slice_model({"sls", "", {}}, o);
  omp_set_num_threads(2);
  const auto b = domain::slice_model({"sls", "", {}}, o);
  omp_set_num_threads(saved);
  EXPECT_EQ(a.sigma, b.sigma);
  EXPECT_EQ(a.explained, b.explained);
  ASSERT_EQ(a.curves.size(), b.curves.size());
  for (std::size_t c = 0; c < a.curves.size(); ++c) EXPECT_EQ(a.curves[c].size(), b.curves[c].size());
}

TEST(DomainCheck, BadInput) {
  domain::CheckOptions o = soundness_only(5);
  o.box = {{"alpha", {1.0, 1.0}}};
  EXPECT_THROW(domain::check_model({"sls", "", {}}, o), domain::InputError);  // no interior
  o.box = {{"nonsense", {0.0, 1.0}}};
  EXPECT_THROW(domain::check_model({"sls", "", {}}, o), domain::InputError);
  o.box = {{"alpha", {0.0, 1.0}}};
  o.set = {{"alpha", 0.5}};
  EXPECT_THROW(domain::check_model({"sls", "", {}}, o), domain::InputError);  // both searched and fixed
  o = soundness_only(0);
  EXPECT_THROW(domain::check_model({"car", "", {}}, o), domain::InputError);
  EXPECT_THROW(domain::parse_box_entry("alpha=2:1", "--box"), domain::InputError);
  EXPECT_THROW(domain::parse_box_entry("alpha", "--box"), domain::InputError);
  // A user range for thrust replaces the default P̈3 range it would clash with.
  o = soundness_only(5);
  o.box = {{"thrust", {1.0, 30.0}}};
  const auto r = domain::check_model({"sls", "", {}}, o);
  EXPECT_EQ(std::count(r.box_names.begin(), r.box_names.end(), "v1_0_0"), 0);
  EXPECT_EQ(std::count(r.box_names.begin(), r.box_names.end(), "u0"), 1);
}

}  // namespace
