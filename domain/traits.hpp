// domain/traits.hpp — what `domain` knows about each shipped model: coordinate names, the known
// singular conditions of the QSF (thesis §6.3 (6.18a–d), §5 (5.17)–(5.18), the charts) with
// their indicators, how to place a generalized state exactly on each, and default slices/boxes.
//
// The indicator values reuse verify/plant_checks.hpp (names, descriptions, thresholds and the
// formulas as functions of (x, u)); here they are kept *signed* (cos φ instead of |cos φ|) so that
// their zero sets can be traced as curves. One condition is added to the thesis's list for the
// SLS: cos α = 0 (q₃ = cos α cos β = 0: the rod is horizontal and P̈₃ = g + μ q₃ does not see ū,
// so the pivot block D̃_p is singular). It was found by `domain check` with the thesis list only
// (`--conditions thesis`) and is marked as such (ConditionSpec::thesis = false).
//
// A model used with `domain` (e.g. a test model) provides the same static members:
//   state_names(), aliases(), output_name(model), conditions(), indicators(model, x, u, v1, out),
//   place_on(probe, name, state, rng), reference(), default_slice(), default_box().
#pragma once

#include "domain/space.hpp"
#include "models/car.hpp"
#include "models/sls.hpp"
#include "verify/plant_checks.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

namespace domain {

/// rank: D° loses rank on the condition (σ_min → 0); chart: the state is outside the model's
/// coordinate chart there and the evaluator refuses it (what D° does on the approach is measured).
enum class ConditionKind { rank, chart };

struct ConditionSpec {
  std::string name;         ///< also the indicator name (verify's margin name where one exists)
  std::string description;
  std::string source;       ///< where the condition comes from (thesis equation, chart, this analysis)
  ConditionKind kind = ConditionKind::rank;
  double threshold = 0;     ///< |indicator| below this explains a near-singular slice point (verify's threshold)
  double eps = 0;           ///< completeness search: every |indicator| ≥ eps (times --eps-scale)
  std::string perturb;      ///< coordinate moved by δ to step "just off" the condition
  bool thesis = true;       ///< listed by the thesis (false: added by this analysis)
};

/// A 2-D slice: x and y coordinate names and ranges.
struct SliceSpec {
  std::string x, y;
  Range xr, yr;
};

template <typename Model>
struct ModelTraits;

namespace detail {
/// verify's indicator spec of the given name (description and threshold are reused).
template <typename Model>
verify::IndicatorSpec plant_indicator(const std::string& name) {
  for (const auto& s : verify::PlantChecks<Model>::indicators())
    if (s.name == name) return s;
  throw std::logic_error("verify::PlantChecks has no indicator " + name);
}
template <typename Model>
ConditionSpec from_plant(const std::string& name, const std::string& source, ConditionKind kind, double eps,
                         const std::string& perturb) {
  const auto s = plant_indicator<Model>(name);
  return {s.name, s.description, source, kind, s.threshold, eps, perturb, true};
}
}  // namespace detail

// ---- SLS ------------------------------------------------------------------------------------
template <>
struct ModelTraits<models::SlungLoad> {
  using Model = models::SlungLoad;

  static std::vector<std::string> state_names() {
    return {"pL1", "pL2", "pL3", "alpha", "beta", "phi", "theta", "psi",
            "vL1", "vL2", "vL3", "gamma_alpha", "gamma_beta", "omega1", "omega2", "omega3"};
  }
  /// alias → canonical coordinate.
  static std::vector<std::pair<std::string, std::string>> aliases() {
    return {{"thrust", "u0"}, {"acc3", "v1_0_0"}, {"psi_dd", "v1_1_0"}};
  }
  static std::string output_name(const Model& model) { return models::to_string(model.output); }

  static std::vector<ConditionSpec> conditions() {
    using detail::from_plant;
    using K = ConditionKind;
    std::vector<ConditionSpec> c = {
        from_plant<Model>("cos_phi", "thesis (6.18a)", K::rank, 0.05, "phi"),
        from_plant<Model>("q_dot_Rn3", "thesis (6.18b)", K::rank, 0.05, "phi"),
        from_plant<Model>("thrust", "thesis (6.18c)", K::rank, 0.5, "thrust"),
        from_plant<Model>("g_minus_acc", "thesis (6.18d)", K::rank, 0.5, "acc3"),
        from_plant<Model>("cos_theta", "Euler-angle chart (thesis §6.3)", K::chart, 0.05, "theta"),
        from_plant<Model>("cos_beta", "pendulum-angle chart (thesis §6.3)", K::chart, 0.05, "beta"),
    };
    c.push_back({"cos_alpha",
                 "cos α (q3 = cos α cos β = 0: rod horizontal, P3'' = g + μ q3 does not see the thrust)",
                 "found by domain check (not in (6.18); (6.6) divides by cos α)", K::rank, 0.1, 0.05, "alpha", false});
    return c;
  }

  /// Signed indicators in conditions() order at state x with input u (pivot inputs implied by v₁;
  /// +∞ where D̃_p is singular) and v1(A, K). g − ÿ3 is g − v1(0, 0): along the QSF the output's
  /// vertical acceleration is the commanded one (verify computes it from the flow with u, which
  /// is the same number wherever u is defined).
  template <typename V1>
  static void indicators(const Model& model, const models::Vec<double, Model::n>& x,
                         const models::Vec<double, Model::m>& u, const V1& v1, double* out) {
    double v[8];
    verify::PlantChecks<Model>::indicator_values(model, x, u, 0.0, v);
    out[0] = std::cos(x(5));      // cos φ (verify stores |cos φ|)
    out[1] = v[1];                // q·R n3
    out[2] = v[2];                // ū
    out[3] = model.g - v1(0, 0);  // g − P3'' (or g − p_L3'')
    out[4] = std::cos(x(6));      // cos θ
    out[5] = std::cos(x(4));      // cos β
    out[6] = std::cos(x(3));      // cos α
  }

  /// Move s exactly onto condition `name` (random branch where there are several).
  template <typename Probe>
  static void place_on(const Probe& P, const std::string& name, typename Probe::State& s, std::mt19937_64& rng) {
    constexpr double half_pi = std::numbers::pi / 2;
    std::uniform_int_distribution<int> coin(0, 1);
    const double sign = coin(rng) ? 1.0 : -1.0;
    if (name == "cos_phi") {
      s.x(5) = sign * half_pi;
    } else if (name == "cos_theta") {
      s.x(6) = sign * half_pi;
    } else if (name == "cos_beta") {
      s.x(4) = sign * half_pi;
    } else if (name == "cos_alpha") {
      s.x(3) = sign * half_pi;
    } else if (name == "thrust") {
      P.set(s, P.find("thrust"), 0.0);
    } else if (name == "g_minus_acc") {
      P.set(s, P.find("acc3"), P.model().g);
    } else if (name == "q_dot_Rn3") {
      // Thrust axis d ⊥ q: d = R3(ψ) [sθ cφ, −sφ, cθ cφ] solved for φ, θ at the given ψ.
      const Eigen::Vector3d q = Model::pendulum(s.x(3), s.x(4)).q;
      Eigen::Vector3d e1 = q.unitOrthogonal(), e2 = q.cross(e1);
      std::uniform_real_distribution<double> ang(-std::numbers::pi, std::numbers::pi);
      const double t = ang(rng);
      const Eigen::Vector3d d = std::cos(t) * e1 + std::sin(t) * e2;
      const double cp = std::cos(s.x(7)), sp = std::sin(s.x(7));
      const Eigen::Vector3d db(cp * d(0) + sp * d(1), -sp * d(0) + cp * d(1), d(2));  // R3(ψ)ᵀ d
      double phi = std::asin(std::clamp(-db(1), -1.0, 1.0));
      if (coin(rng)) phi = (phi >= 0 ? std::numbers::pi : -std::numbers::pi) - phi;  // the other branch
      const double cf = std::cos(phi);
      s.x(5) = phi;
      s.x(6) = std::atan2(db(0) / cf, db(2) / cf);
    } else {
      throw std::logic_error("sls: no placement for condition " + name);
    }
  }

  /// The reference generalized state (normalization σ = 1): hover at rest, P3'' = ψ'' = 0.
  static std::vector<std::pair<std::string, double>> reference() { return {}; }

  static SliceSpec default_slice() {
    constexpr double pi = std::numbers::pi;
    return {"phi", "alpha", {-pi, pi}, {-pi, pi}};
  }

  /// Completeness-search box. Left out, because D° is invariant under them: p_L (translation) and
  /// v_L (the drift does not depend on it; Galilean invariance) — see domain_check_test.
  static std::vector<std::pair<std::string, Range>> default_box() {
    constexpr double pi = std::numbers::pi;
    std::vector<std::pair<std::string, Range>> b = {
        {"alpha", {-pi, pi}},         {"beta", {-pi / 2, pi / 2}},  {"phi", {-pi, pi}},
        {"theta", {-pi / 2, pi / 2}}, {"psi", {-pi, pi}},           {"gamma_alpha", {-3, 3}},
        {"gamma_beta", {-3, 3}},      {"omega1", {-3, 3}},          {"omega2", {-3, 3}},
        {"omega3", {-3, 3}},          {"v1_0_0", {-15, 30}},        {"v1_1_0", {-5, 5}},
    };
    for (int k = 1; k <= 4; ++k)
      for (int a = 0; a < 2; ++a) b.push_back({"v1_" + std::to_string(a) + "_" + std::to_string(k), {-10, 10}});
    return b;
  }
};

// ---- kinematic car ----------------------------------------------------------------------------
template <>
struct ModelTraits<models::KinematicCar> {
  using Model = models::KinematicCar;

  static std::vector<std::string> state_names() { return {"y1", "y2", "theta", "phi"}; }
  static std::vector<std::pair<std::string, std::string>> aliases() { return {{"delta1", "v1_0_0"}, {"v", "u0"}}; }
  static std::string output_name(const Model&) { return "flat"; }

  static std::vector<ConditionSpec> conditions() {
    using detail::from_plant;
    using K = ConditionKind;
    return {
        from_plant<Model>("cos_theta", "thesis (5.17)", K::rank, 0.05, "theta"),
        from_plant<Model>("delta1", "thesis (5.18)", K::rank, 0.05, "delta1"),
        from_plant<Model>("cos_phi", "steering chart (tan φ)", K::chart, 0.05, "phi"),
    };
  }

  /// Signed versions of verify's |cos θ|, |δ1| = |v cos θ|, |cos φ|.
  template <typename V1>
  static void indicators(const Model&, const models::Vec<double, Model::n>& x, const models::Vec<double, Model::m>& u,
                         const V1&, double* out) {
    out[0] = std::cos(x(2));         // cos θ
    out[1] = u(0) * std::cos(x(2));  // δ1 = ẏ1 = v cos θ
    out[2] = std::cos(x(3));         // cos φ
  }

  template <typename Probe>
  static void place_on(const Probe& P, const std::string& name, typename Probe::State& s, std::mt19937_64& rng) {
    std::uniform_int_distribution<int> coin(0, 1);
    const double sign = coin(rng) ? 1.0 : -1.0;
    if (name == "cos_theta")
      s.x(2) = sign * std::numbers::pi / 2;
    else if (name == "cos_phi")
      s.x(3) = sign * std::numbers::pi / 2;
    else if (name == "delta1")
      P.set(s, P.find("delta1"), 0.0);
    else
      throw std::logic_error("car: no placement for condition " + name);
  }

  /// Reference: at the origin heading along y1, driving at δ1 = ẏ1 = 1 m/s.
  static std::vector<std::pair<std::string, double>> reference() { return {{"delta1", 1.0}}; }

  static SliceSpec default_slice() { return {"theta", "delta1", {-std::numbers::pi, std::numbers::pi}, {-2, 2}}; }

  /// y1, y2 are left out: D° is invariant under translation.
  static std::vector<std::pair<std::string, Range>> default_box() {
    return {{"theta", {-std::numbers::pi, std::numbers::pi}},
            {"phi", {-std::numbers::pi / 2, std::numbers::pi / 2}},
            {"v1_0_0", {-3, 3}},
            {"v1_0_1", {-3, 3}},
            {"v1_0_2", {-3, 3}}};
  }
};

}  // namespace domain
