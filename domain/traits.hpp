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
//   state_names(), aliases(), output_name(model), conditions() — or conditions(model) when the
//   list depends on the parameters or the output (SLS) —, indicators(model, x, u, v1, out),
//   place_on(probe, name, state, rng), reference(), default_slice(), default_box().
//
// The SLS load-point output with a massive rod has its own list (conditions(model)): cos φ, ū,
// cos θ and the pivot surface κ (Rn3)3 − μ (q·Rn3) q3 = 0 with κ, μ from the parameters.
#pragma once

#include "domain/space.hpp"
#include "models/car.hpp"
#include "models/sls.hpp"
#include "verify/plant_checks.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <cstdio>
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
  /// Coordinate moved by d to approach the condition / step just off it; a comma-separated list
  /// when one coordinate can be tangent to the condition (per sample, `check` moves the one the
  /// indicator is most sensitive to).
  std::string perturb;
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

  /// The known conditions of the centre-of-oscillation output (and of the load output with a
  /// massless rod, where the load point is the centre of oscillation).
  static std::vector<ConditionSpec> conditions() {
    using detail::from_plant;
    using K = ConditionKind;
    std::vector<ConditionSpec> c = {
        from_plant<Model>("cos_phi", "thesis (6.18a)", K::rank, 0.05, "phi"),
        from_plant<Model>("q_dot_Rn3", "thesis (6.18b)", K::rank, 0.05, "phi,theta"),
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

  /// The load-point output y = [p_L, ψ] with a massive rod (m_C > 0) has its own list: the
  /// structure is r⟨0⟩ = [2,2,2,2], ỹ = [p_L3, ψ], pivots ū, τ3, orders [4,4,2,2]. Measured by
  /// `domain check` (domain/README.md, domain_soundness_test): q·Rn3 = 0, g − p̈_L3 = 0 and
  /// cos α = 0 are *not* singular for this output (σ_rel does not vanish on the approach,
  /// exponent ≈ 0); the pivot entry D̃(p_L3, ū) vanishes on a surface instead (exponent 1).
  /// Of the charts, cos θ = 0 is a pole of D° (κ_rel ∝ 1/d) and is listed; cos β = 0 is not:
  /// D° stays regular up to it (σ_rel and κ_rel both tend to constants, exponents 0), so it is a
  /// boundary of the angle chart only — the evaluator refuses exactly cos β = 0, which the
  /// completeness search sees as "outside the chart", not as a small σ_rel.
  static bool load_list(const Model& model) { return model.output == models::SlsOutput::load && model.m_C > 0; }

  /// κ, μ of the load output's pivot entry D̃(p_L3, ū) = κ (Rn3)3 − μ (q·Rn3) q3.
  /// Derivation (models/sls.hpp, thrust_column): per newton of thrust, F = −Rn3 and
  ///     p̈_L = F/M + c_L q̈,   q̈ = −k_q F⊥ = −k_q (F − (q·F) q),   c_L = L M0,
  /// so the ū column of p̈_L is (1/M − c_L k_q) F + c_L k_q (q·F) q
  ///                         = (c_L k_q − 1/M) Rn3 − c_L k_q (q·Rn3) q, and its third entry gives
  ///     κ = c_L k_q − 1/M = L M0 k_q − 1/M,   μ = c_L k_q = L M0 k_q,
  /// with M = m_Q + m_L + m_C, M0 = (2 m_Q + m_C)/(2M), k_q = S1/(M S2 − S1²),
  /// S1 = L (m_L + m_C/2), S2 = L² (m_L + m_C/3). Table 7.1: κ = 0.029184, μ = 0.581670
  /// (domain_soundness_test checks both numbers and that D̃ computed by the probe's jets equals
  /// κ (Rn3)3 − μ (q·Rn3) q3). For m_C = 0, k_q = 1/(L m_Q) and c_L = L m_Q/M, so κ = 0 and
  /// the surface degenerates into q·Rn3 = 0 ∪ q3 = 0: the centre output's conditions.
  struct LoadPivot {
    double kappa, mu;
  };
  static LoadPivot load_pivot(const Model& model) {
    const double cL = model.L * model.M0();
    const double mu = cL * model.k_q();
    return {mu - 1.0 / model.total_mass(), mu};
  }
  /// The load-surface indicator M (μ (q·Rn3) q3 − κ (Rn3)3) = −M D̃(p_L3, ū): 1 at hover, like
  /// q·Rn3 · q3 = −M D̃(P3, ū) for the centre output.
  static double load_surface(const Model& model, const models::Vec<double, Model::n>& x) {
    const auto [kappa, mu] = load_pivot(model);
    const Eigen::Vector3d q = Model::pendulum(x(3), x(4)).q;
    const Eigen::Vector3d d = Model::thrust_axis(x(5), x(6), x(7));
    return model.total_mass() * (mu * q.dot(d) * q(2) - kappa * d(2));
  }

  static std::vector<ConditionSpec> conditions(const Model& model) {
    if (!load_list(model)) return conditions();
    using detail::from_plant;
    using K = ConditionKind;
    const auto [kappa, mu] = load_pivot(model);
    char desc[200];
    std::snprintf(desc, sizeof desc,
                  "M (mu (q.Rn3) q3 - kappa (Rn3)3) = -M D~(pL3, thrust), kappa = %.6g, mu = %.6g (load output)", kappa,
                  mu);
    return {
        from_plant<Model>("cos_phi", "thesis (6.18a)", K::rank, 0.05, "phi"),
        from_plant<Model>("thrust", "thesis (6.18c)", K::rank, 0.5, "thrust"),
        from_plant<Model>("cos_theta", "Euler-angle chart (thesis §6.3)", K::chart, 0.05, "theta"),
        {"load_surface", desc,
         "load-output pivot entry D~(pL3, thrust) = kappa (Rn3)3 - mu (q.Rn3) q3 (domain/traits.hpp; found by domain "
         "check)",
         K::rank, 0.1, 0.05, "phi,theta", false},
    };
  }

  /// Signed indicators in conditions(model) order at state x with input u (pivot inputs implied
  /// by v₁; +∞ where D̃_p is singular) and v1(A, K). g − ÿ3 is g − v1(0, 0): along the QSF the
  /// output's vertical acceleration is the commanded one (verify computes it from the flow with
  /// u, which is the same number wherever u is defined).
  template <typename V1>
  static void indicators(const Model& model, const models::Vec<double, Model::n>& x,
                         const models::Vec<double, Model::m>& u, const V1& v1, double* out) {
    if (load_list(model)) {
      out[0] = std::cos(x(5));  // cos φ
      out[1] = u(0);            // ū
      out[2] = std::cos(x(6));  // cos θ
      out[3] = load_surface(model, x);
      return;
    }
    const Eigen::Vector3d q = Model::pendulum(x(3), x(4)).q;
    out[0] = std::cos(x(5));                                  // cos φ (verify stores |cos φ|)
    out[1] = q.dot(Model::thrust_axis(x(5), x(6), x(7)));     // q·R n3 (verify's q_dot_Rn3)
    out[2] = u(0);                                            // ū
    out[3] = model.g - v1(0, 0);                              // g − P3'' (or g − p_L3'')
    out[4] = std::cos(x(6));                                  // cos θ
    out[5] = std::cos(x(4));                                  // cos β
    out[6] = std::cos(x(3));                                  // cos α
  }

  /// Thrust axis d = R n3 ⊥ w (w ≠ 0): a random unit d ⊥ w, then φ, θ solved at the given ψ from
  /// d = R3(ψ) [sθ cφ, −sφ, cθ cφ] (random branch of φ).
  template <typename State>
  static void place_thrust_axis_perpendicular(const Eigen::Vector3d& w, State& s, std::mt19937_64& rng) {
    std::uniform_int_distribution<int> coin(0, 1);
    const Eigen::Vector3d wn = w.normalized();
    Eigen::Vector3d e1 = wn.unitOrthogonal(), e2 = wn.cross(e1);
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
    } else if (name == "q_dot_Rn3") {  // thrust axis ⊥ q
      place_thrust_axis_perpendicular(Model::pendulum(s.x(3), s.x(4)).q, s, rng);
    } else if (name == "load_surface") {
      // κ d3 − μ (q·d) q3 = d·w = 0 with w = κ n3 − μ q3 q: thrust axis ⊥ w. w = 0 only when κ = 0
      // and q3 = 0; then every d is on the surface.
      const auto [kappa, mu] = load_pivot(P.model());
      const Eigen::Vector3d q = Model::pendulum(s.x(3), s.x(4)).q;
      const Eigen::Vector3d w = kappa * Eigen::Vector3d::UnitZ() - mu * q(2) * q;
      if (w.norm() > 1e-12) place_thrust_axis_perpendicular(w, s, rng);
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
