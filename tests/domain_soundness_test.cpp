// Measured soundness (`domain check`): every known condition is approached along a path
// d = 1e−2 … 1e−8 and the exponent of σ_rel ∝ d^p (or κ_rel ∝ d^−q for a pole) is fitted; a
// refusal exactly on a condition is recorded as such, never as σ_rel = 0. And the SLS load
// output's own condition list: the pivot surface κ (Rn3)3 − μ (q·Rn3) q3 = 0 with κ, μ from the
// parameters, a check that passes with the list and fails when one condition is removed, and
// wrong conditions (the centre output's, a surface with the wrong κ) measured as not singular.
//
// Pole model (n = m = 2, driftless, y = x):  ẋ = G(x) u,  G = diag(x0 − 2, 1/cos x1).
// D° = G: a rank drop on x0 = 2 ("a"), a pole on cos x1 = 0 (a chart: the model refuses it),
// and a chart boundary x1 = −1 that the model refuses although D° is regular there.
#include "domain/domain.hpp"
#include "registry/registry.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <random>

namespace {

struct PoleModel {
  static constexpr int n = 2;
  static constexpr int m = 2;
  static constexpr const char* name = "pole";
  double shift = 0.0;  ///< the listed pole is at x1 = π/2 + shift (a planted defect when ≠ 0)

  models::ParamList params() const { return {{"shift", shift}}; }
  PoleModel with_param(std::string_view p, double v) const {
    if (p != "shift") throw models::ParamError("unknown pole-model parameter " + std::string(p));
    PoleModel q = *this;
    q.shift = v;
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
    using qsf::sincos;
    T sn, cs;
    sincos(x(1), &sn, &cs);
    g(1, 1) = 1.0 / cs;
    return g;
  }
  template <typename T>
  models::Vec<T, m> h(const models::Vec<T, n>& x) const {
    return x;
  }
  models::Vec<double, n> nominal_state() const { return models::Vec<double, n>::Zero(); }
  std::optional<std::string> chart_violation(const models::Vec<double, n>& x) const {
    if (std::abs(std::cos(x(1))) < 1e-12) return "cos x1 = 0 (pole)";
    if (std::abs(x(1) + 1.0) < 1e-12) return "x1 = -1 (chart boundary)";
    return std::nullopt;
  }
};

}  // namespace

namespace domain {
template <>
struct ModelTraits<PoleModel> {
  using Model = PoleModel;
  static std::vector<std::string> state_names() { return {"x0", "x1"}; }
  static std::vector<std::pair<std::string, std::string>> aliases() { return {}; }
  static std::string output_name(const Model&) { return "x"; }
  static std::vector<ConditionSpec> conditions() {
    return {{"a", "x0 − 2", "test: rank drop", ConditionKind::rank, 0.1, 0.05, "x0", true},
            {"pole", "cos(x1 − shift)", "test: pole of D°", ConditionKind::chart, 0.1, 0.05, "x1", true},
            {"boundary", "x1 + 1", "test: chart boundary, D° regular", ConditionKind::chart, 0.1, 0.05, "x1", false}};
  }
  template <typename V1>
  static void condition_values(const Model& model, const models::Vec<double, 2>& x, const models::Vec<double, 2>&, const V1&,
                         double* out) {
    out[0] = x(0) - 2.0;
    out[1] = std::cos(x(1) - model.shift);
    out[2] = x(1) + 1.0;
  }
  template <typename Probe>
  static void place_on(const Probe& P, const std::string& name, typename Probe::State& s, std::mt19937_64&) {
    if (name == "a")
      s.x(0) = 2.0;
    else if (name == "pole")
      s.x(1) = std::numbers::pi / 2 + P.model().shift;
    else
      s.x(1) = -1.0;
  }
  static std::vector<std::pair<std::string, double>> reference() { return {}; }
  static SliceSpec default_slice() { return {"x0", "x1", {-1, 3}, {-2, 2}}; }
  static std::vector<std::pair<std::string, Range>> default_box() {
    return {{"x0", {-1, 3}}, {"x1", {-2, 2}}, {"v1_0_0", {-1, 1}}, {"v1_1_0", {-1, 1}}};
  }
};
}  // namespace domain

namespace {

using PoleProbe = domain::Probe<PoleModel, 2>;
using SlsProbe = domain::Probe<models::SlungLoad, registry::ModelTrait<models::SlungLoad>::jet_order>;
using SlsTraits = domain::ModelTraits<models::SlungLoad>;

domain::CheckOptions soundness_only(int samples) {
  domain::CheckOptions o;
  o.samples = samples;
  o.completeness = false;
  return o;
}

std::map<std::string, domain::SoundnessRow> rows(const domain::CheckResult& r) {
  std::map<std::string, domain::SoundnessRow> m;
  for (const auto& s : r.soundness) m[s.name] = s;
  return m;
}

const models::SlungLoad& load_model() {
  static const models::SlungLoad m = models::SlungLoad{}.with_output(models::SlsOutput::load);
  return m;
}
const SlsProbe& load_probe() {
  static const SlsProbe P(load_model(), qsf::analyze(load_model()));
  return P;
}

// ---- the fit itself ---------------------------------------------------------------------------

TEST(DomainSoundness, LogLogFitRecoversPowerLaws) {
  domain::CheckOptions o;
  const auto d = domain::detail::path_distances(o);
  ASSERT_EQ(d.size(), 13u);  // 1e−2 … 1e−8, two per decade
  EXPECT_DOUBLE_EQ(d.front(), 1e-2);
  EXPECT_NEAR(d.back(), 1e-8, 1e-22);
  std::vector<double> y1, y2, y0;
  for (double x : d) y1.push_back(3 * x), y2.push_back(0.1 * x * x), y0.push_back(0.44);
  const std::vector<char> all(d.size(), 1);
  EXPECT_NEAR(domain::detail::loglog_fit(d, y1, all, 3).slope, 1.0, 1e-12);
  EXPECT_NEAR(domain::detail::loglog_fit(d, y2, all, 3).slope, 2.0, 1e-12);
  EXPECT_NEAR(domain::detail::loglog_fit(d, y0, all, 3).slope, 0.0, 1e-12);
  std::vector<char> two(d.size(), 0);
  two[0] = two[1] = 1;
  EXPECT_TRUE(std::isnan(domain::detail::loglog_fit(d, y1, two, 3).slope));  // too few points
  // The asymptotic window: the smallest 3 decades of the usable points (7 of 13), or at least 3.
  const auto w = domain::detail::tail_window(d, all, 3);
  EXPECT_EQ(std::count(w.begin(), w.end(), 1), 7);
  EXPECT_EQ(w.back(), 1);
  EXPECT_EQ(w.front(), 0);
  const auto w2 = domain::detail::tail_window(d, two, 3);
  EXPECT_EQ(std::count(w2.begin(), w2.end(), 1), 2);  // only two usable: the fit then has too few
  // A hockey stick (flat, then ∝ d⁻¹ below 1e−5, like κ_rel next to SLS cos θ = 0): the
  // asymptotic exponent is 1, a fit over the whole path would say ≈ 0.4.
  std::vector<double> hs;
  for (double x : d) hs.push_back(std::max(1.0, 1e-5 / x));
  EXPECT_NEAR(domain::detail::loglog_fit(d, hs, domain::detail::tail_window(d, all, 3), 3).slope, -1.0, 1e-9);
  EXPECT_GT(domain::detail::loglog_fit(d, hs, all, 3).slope, -0.6);
  auto bad = soundness_only(2);
  bad.path_min = 5e-3;  // 2 distances only: rejected
  EXPECT_THROW(domain::check_model({"car", "", {}}, bad), domain::InputError);
  bad = soundness_only(2);
  bad.omit = {"nonsense"};
  EXPECT_THROW(domain::check_model({"car", "", {}}, bad), domain::InputError);
}

// ---- chart conditions: a pole is measured through κ_rel, a bare chart boundary fails -----------

const PoleProbe& pole_probe(double shift) {
  static const PoleModel m0{}, m1 = PoleModel{}.with_param("shift", 0.1);
  static const PoleProbe P0(m0, qsf::analyze(m0)), P1(m1, qsf::analyze(m1));
  return shift == 0 ? P0 : P1;
}

TEST(DomainSoundness, PoleIsMeasuredThroughTheConditionNumber) {
  auto o = soundness_only(30);
  o.omit = {"boundary"};
  const auto r = domain::run_check(pole_probe(0), o);
  ASSERT_EQ(r.soundness.size(), 2u);
  const auto m = rows(r);
  const auto& a = m.at("a");
  EXPECT_TRUE(a.pass) << a.detail;
  EXPECT_NEAR(a.exponent, 1.0, 0.01);
  EXPECT_EQ(a.on_refused, 30);  // D̃_p singular exactly on x0 = 2: refused, not σ_rel = 0
  // cos x1 → 0: S D° = diag((x0 − 2)/2, 1/cos x1), σ_rel = |x0 − 2|/2 stays put, κ_rel ∝ 1/d.
  const auto& p = m.at("pole");
  EXPECT_TRUE(p.pass) << p.detail;
  EXPECT_EQ(p.statement, "pole");
  EXPECT_NEAR(p.exponent, 0.0, 0.01);
  EXPECT_NEAR(p.cond_exponent, 1.0, 0.01);
  EXPECT_GT(p.cond_exponent_min, 0.99);
  EXPECT_EQ(p.on_refused, 30);
  EXPECT_DOUBLE_EQ(p.min_distance, 1e-8);
  EXPECT_TRUE(r.soundness_pass);
}

TEST(DomainSoundness, ChartBoundaryWithoutDegenerationFails) {
  const auto r = domain::run_check(pole_probe(0), soundness_only(20));
  const auto b = rows(r).at("boundary");
  EXPECT_FALSE(b.pass) << b.detail;
  EXPECT_EQ(b.statement, "regular");
  EXPECT_EQ(b.on_refused, 20);  // the model refuses x1 = −1 …
  EXPECT_NEAR(b.exponent, 0.0, 0.01);  // … but D° is regular next to it
  EXPECT_NEAR(b.cond_exponent, 0.0, 0.01);
  EXPECT_FALSE(r.soundness_pass);
}

TEST(DomainSoundness, ShiftedPoleFails) {
  auto o = soundness_only(20);
  o.omit = {"boundary"};
  const auto r = domain::run_check(pole_probe(0.1), o);
  const auto p = rows(r).at("pole");
  EXPECT_FALSE(p.pass) << p.detail;
  EXPECT_EQ(p.on_refused, 0);  // x1 = π/2 + 0.1 is inside the chart
  EXPECT_EQ(p.on_singular, 0);
  EXPECT_NEAR(p.cond_exponent, 0.0, 0.01);  // κ_rel ≈ const at distance 0.1 from the pole
  EXPECT_EQ(p.statement, "regular");
}

// ---- SLS load output: κ, μ from the parameters ------------------------------------------------

TEST(DomainSoundness, LoadPivotCoefficientsFromTheParameters) {
  const auto [kappa, mu] = SlsTraits::load_pivot(load_model());
  EXPECT_NEAR(kappa, 0.029184, 5e-7);
  EXPECT_NEAR(mu, 0.58167, 5e-6);
  // Massless rod: κ = 0 (the surface degenerates into q·Rn3 = 0 ∪ q3 = 0, the centre list).
  const auto m0 = load_model().with_param("m_C", 0.0);
  EXPECT_NEAR(SlsTraits::load_pivot(m0).kappa, 0.0, 1e-15);
  EXPECT_EQ(SlsTraits::conditions(m0).size(), SlsTraits::centre_conditions().size());
  EXPECT_FALSE(SlsTraits::load_list(models::SlungLoad{}));
  EXPECT_TRUE(SlsTraits::load_list(load_model()));

  // D̃(p_L3, ū) as the probe's jets see it: ū responds to the commanded p̈_L3 = v1_0_0 with
  // gain 1/D̃. It equals κ (Rn3)3 − μ (q·Rn3) q3 = −(load_surface indicator)/M on random states,
  // and the model's ū column of v̇_L3.
  const auto& P = load_probe();
  const int ls = P.condition_index("load_surface");
  ASSERT_GE(ls, 0);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> U(-1.2, 1.2);
  const double M = load_model().total_mass();
  for (int t = 0; t < 50; ++t) {
    auto s = P.reference();
    for (int i = 3; i < 16; ++i) s.x(i) = U(rng);
    P.set(s, P.find("acc3"), 0.0);
    const double u0 = P.inputs(s)(0);
    P.set(s, P.find("acc3"), 1.0);
    const double u1 = P.inputs(s)(0);
    const double Dt = 1.0 / (u1 - u0);
    double ind[SlsProbe::kMaxConditions];
    P.indicators(s, ind);
    EXPECT_NEAR(Dt, -ind[ls] / M, 1e-12 * (1 + std::abs(Dt))) << "state " << t;
    EXPECT_NEAR(Dt, load_model().G(s.x)(10, 0), 1e-12 * (1 + std::abs(Dt))) << "state " << t;
  }
}

// ---- SLS load output: its own list is sound, and removing a condition fails the check --------

TEST(DomainSoundness, SlsLoadListIsSoundWithMeasuredExponents) {
  const auto r = domain::check_model({"sls", "load", {}}, soundness_only(30));
  EXPECT_EQ(r.known, (std::vector<std::string>{"cos_phi", "thrust", "cos_theta", "load_surface"}));
  const auto m = rows(r);
  for (const auto& s : r.soundness) {
    EXPECT_TRUE(s.pass) << s.name << ": " << s.detail;
    EXPECT_DOUBLE_EQ(s.min_distance, 1e-8) << s.name;
  }
  for (const char* c : {"cos_phi", "thrust", "load_surface"}) {
    EXPECT_NEAR(m.at(c).exponent, 1.0, 0.05) << c;
    EXPECT_GT(m.at(c).exponent_min, 0.8) << c;
  }
  EXPECT_EQ(m.at("load_surface").on_refused, 30);  // D̃_p singular on the surface
  EXPECT_EQ(m.at("cos_theta").statement, "pole");
  EXPECT_TRUE(r.soundness_pass);
}

/// σ_rel along the approach of a hand-placed (possibly wrong) condition on the load output.
domain::detail::Approach approach_load(const std::string& place, const std::string& perturb, std::mt19937_64& rng,
                                       double kappa_factor = 1.0) {
  const auto& P = load_probe();
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  auto s = P.reference();
  for (int i = 3; i < 16; ++i) s.x(i) = U(rng);
  P.set(s, P.find("acc3"), 3 * U(rng));
  if (place == "wrong_kappa") {
    const auto [kappa, mu] = SlsTraits::load_pivot(P.model());
    const Eigen::Vector3d q = models::SlungLoad::pendulum(s.x(3), s.x(4)).q;
    SlsTraits::place_thrust_axis_perpendicular(kappa_factor * kappa * Eigen::Vector3d::UnitZ() - mu * q(2) * q, s, rng);
  } else {
    SlsTraits::place_on(P, place, s, rng);
  }
  domain::CheckOptions o;
  const domain::Coordinate& co = perturb.find(',') == std::string::npos
                                     ? P.find(perturb)
                                     : domain::detail::choose_perturbation(P, s, P.condition_index("load_surface"), perturb);
  return domain::detail::approach(P, s, co, domain::detail::path_distances(o), 0.0);
}

TEST(DomainSoundness, CentreConditionsAndAWrongSurfaceAreNotSingularForTheLoadOutput) {
  // Planted defects: the centre output's q·Rn3 = 0, g − p̈3 = 0, cos α = 0, and the surface with
  // κ 50 % too large, approached on the load output: σ_rel does not vanish (exponent ≈ 0).
  std::mt19937_64 rng(11);
  for (const auto& [place, perturb] : std::vector<std::pair<std::string, std::string>>{
           {"q_dot_Rn3", "phi"}, {"g_minus_acc", "acc3"}, {"cos_alpha", "alpha"}, {"wrong_kappa", "phi,theta"}}) {
    std::vector<double> p;
    for (int t = 0; t < 10; ++t) {
      const auto a = approach_load(place, perturb, rng, 1.5);
      ASSERT_TRUE(std::isfinite(a.p)) << place;
      EXPECT_DOUBLE_EQ(a.min_distance, 1e-8) << place;
      p.push_back(a.p);
    }
    for (double e : p) EXPECT_LT(std::abs(e), 0.1) << place;
  }
  // The correct surface, same procedure: exponent 1.
  for (int t = 0; t < 10; ++t) EXPECT_NEAR(approach_load("wrong_kappa", "phi,theta", rng, 1.0).p, 1.0, 0.1);
}

TEST(DomainSoundness, CosBetaIsOnlyAChartBoundaryForTheLoadOutput) {
  // Why cos β = 0 is not in the load output's list: approaching it, σ_rel and κ_rel tend to
  // constants (exponents 0) — D° stays regular; for the centre output it is a rank drop (q3 → 0).
  std::mt19937_64 rng(5);
  for (int t = 0; t < 10; ++t) {
    const auto a = approach_load("cos_beta", "beta", rng);
    EXPECT_NEAR(a.p, 0.0, 0.05);
    EXPECT_NEAR(a.p_cond, 0.0, 0.05);
    EXPECT_DOUBLE_EQ(a.min_distance, 1e-8);
  }
  const auto r = domain::check_model({"sls", "centre", {}}, [] {
    auto o = soundness_only(20);
    o.omit = {"cos_phi", "q_dot_Rn3", "thrust", "g_minus_acc", "cos_theta", "cos_alpha"};
    return o;
  }());
  ASSERT_EQ(r.soundness.size(), 1u);
  EXPECT_EQ(r.soundness[0].name, "cos_beta");
  EXPECT_EQ(r.soundness[0].statement, "rank drop");
  EXPECT_NEAR(r.soundness[0].exponent, 1.0, 0.05);
}

TEST(DomainSoundness, SlsLoadCheckFailsWhenAConditionIsRemoved) {
  domain::CheckOptions o;
  o.soundness = false;
  o.starts = 4;
  o.global_evals = 2000;
  o.local_evals = 500;
  // Planted defect: each rank condition of the load list left out in turn (without the pivot
  // surface it is the thesis list): the search finds a witness on exactly that condition, with
  // every remaining indicator at least its ε.
  for (const char* removed : {"load_surface", "thrust", "cos_phi"}) {
    o.omit = {removed};
    const auto r = domain::check_model({"sls", "load", {}}, o);
    EXPECT_TRUE(r.unlisted) << removed;
    EXPECT_FALSE(r.pass) << removed;
    EXPECT_LE(r.confirm_sigma, o.on_tol) << removed;
    std::map<std::string, double> ind(r.witness_indicators.begin(), r.witness_indicators.end());
    EXPECT_LT(std::abs(ind.at(removed)), 1e-6) << removed << ": witness not on the removed condition";
    for (const auto& [k, v] : ind) {
      if (k != removed) {
        EXPECT_GE(std::abs(v), 0.05) << removed << ": " << k;
      }
    }
  }
}

}  // namespace
