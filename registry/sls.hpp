// registry/sls.hpp — the multirotor slung-load system (models/sls.hpp) as the jobs see it:
// its outputs, domain indicators (thesis §6.3 (6.18a–d), the charts, and cos α = 0, which
// `domain check` found missing from the thesis's list), rotor realizability through the PX4
// mixer (models/rotors.hpp), the energy balance, domain presets and gain_opt defaults.
#pragma once

#include "models/sls.hpp"
#include "qsf/flow.hpp"
#include "registry/rotorcraft.hpp"
#include "registry/trait.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>
#include <vector>

namespace registry {

template <>
struct ModelTrait<models::SlungLoad> {
  using Model = models::SlungLoad;
  using X = models::Vec<double, Model::n>;
  using U = models::Vec<double, Model::m>;
  static constexpr int jet_order = 6;
  static constexpr const char* summary = "multirotor slung-load system (thesis ch. 3, 6, 7): 16 states, u = [thrust, torque]";
  static constexpr const char* frame = "NED (x north, y east, z down; gravity +g along z)";

  // ---- outputs and names ----------------------------------------------------------------
  static std::vector<std::string> outputs() { return {"centre", "load"}; }
  static Model with_output(const Model& m, const std::string& name) {
    return m.with_output(models::sls_output_from_string(name));
  }
  static std::string output_name(const Model& model) { return models::to_string(model.output); }
  static std::vector<Coordinate> states() {
    return {{"pL1", "m", "load position north"},
            {"pL2", "m", "load position east"},
            {"pL3", "m", "load position down (NED: height is -pL3)"},
            {"alpha", "rad", "rod angle about north: q = [sin b, -sin a cos b, cos a cos b] (q from drone to load)"},
            {"beta", "rad", "rod angle about the rotated east axis (see alpha)"},
            {"phi", "rad", "drone roll (ZYX Euler angles, R = R3(psi) R2(theta) R1(phi))"},
            {"theta", "rad", "drone pitch"},
            {"psi", "rad", "drone yaw"},
            {"vL1", "m/s", "load velocity north"},
            {"vL2", "m/s", "load velocity east"},
            {"vL3", "m/s", "load velocity down"},
            {"gamma_alpha", "rad/s", "rate of alpha, d(alpha)/dt"},
            {"gamma_beta", "rad/s", "rate of beta, d(beta)/dt"},
            {"omega1", "rad/s", "drone body rate about the body x axis"},
            {"omega2", "rad/s", "drone body rate about the body y axis"},
            {"omega3", "rad/s", "drone body rate about the body z axis"}};
  }
  static std::vector<Coordinate> inputs() { return rotorcraft::inputs(); }
  /// centre: P = p_Q + l* q (centre of oscillation) and psi; load: p_L and psi.
  static std::vector<Coordinate> output_coordinates(const Model& model) {
    const bool load = output_name(model) == "load";
    const std::string p = load ? "pL" : "P", what = load ? "load position " : "centre of oscillation ";
    return {{p + "1", "m", what + "north"}, {p + "2", "m", what + "east"}, {p + "3", "m", what + "down"}, {"psi", "rad", "drone yaw"}};
  }
  static std::vector<std::string> state_names() { return names_of(states()); }
  static std::vector<std::string> input_names() { return names_of(inputs()); }
  /// The drone p_Q = p_L − L q and the load p_L (report's 3-D path; the rod joins them).
  static std::vector<std::string> body_names() { return {"drone", "load"}; }
  static void body_positions(const Model& model, const X& x, double* out) {
    const Eigen::Vector3d pL = x.head<3>();
    const Eigen::Vector3d pQ = pL - model.L * Model::pendulum(x(3), x(4)).q;
    for (int i = 0; i < 3; ++i) out[i] = pQ(i), out[3 + i] = pL(i);
  }
  /// Altitude of the lowest body (NED: −z), drone or load: below the scenario's ground_altitude
  /// the run stops (ground contact).
  static double lowest_altitude(const Model& model, const X& x) {
    double p[6];
    body_positions(model, x, p);
    return -std::max(p[2], p[5]);
  }

  static std::vector<std::string> default_scenarios() { return {"stabilize", "figure8"}; }

  // ---- verify: indicators ---------------------------------------------------------------
  static constexpr int indicator_count = 8;  ///< indicators().size(), sizes the fixed buffers
  static std::vector<IndicatorSpec> indicators() {
    return {
        {"cos_phi", "|cos φ| (roll chart of the QSF, (6.18a))", 0.1},
        {"q_dot_Rn3", "q·R n3: rod direction against the thrust axis (6.18b)", 0.1},
        {"thrust", "ū [N]: zero thrust is singular (6.18c)", 0.1},
        {"g_minus_acc", "g − P̈3 [m/s²] (or g − p̈_L3): free fall of the output is singular (6.18d)", 0.5},
        {"cos_theta", "|cos θ| (Euler-angle chart)", 0.1},
        {"cos_beta", "|cos β| (pendulum-angle chart)", 0.1},
        {"cos_alpha", "|cos α|: horizontal rod, ū ∝ 1/cos α (centre output)", 0.1},
        sigma_rel_indicator(),
    };
  }

  /// Indicator values at x with input u and σ_rel (see kSigmaRelDescription).
  static void indicator_values(const Model& model, const X& x, const U& u, double sigma_rel, double* out) {
    const auto P = Model::pendulum(x(3), x(4));
    const Eigen::Vector3d Rn3 = Model::thrust_axis(x(5), x(6), x(7));
    // ÿ3 along the flow with this input (Taylor step of order 2): the output's vertical acceleration.
    typename qsf::FlowTypes<Model, 2>::XJ XJ;
    qsf::constant_input_flow<Model, 2>(model, x, u, 2, XJ);
    const double acc3 = model.h(XJ)(2).derivative(2);
    out[0] = std::abs(std::cos(x(5)));
    out[1] = P.q.dot(Rn3);
    out[2] = u(0);
    out[3] = model.g - acc3;
    out[4] = std::abs(std::cos(x(6)));
    out[5] = std::abs(std::cos(x(4)));
    out[6] = std::abs(std::cos(x(3)));
    out[7] = sigma_rel;
  }

  /// Indicators that are |s| of a signed quantity s (indices into indicators()), and those s.
  /// The root functions watch s − threshold and s + threshold: |s| − threshold has a V-shaped
  /// minimum at s = 0 that one integrator step can jump over without a sign change.
  static constexpr std::array<int, 4> abs_indicators{0, 4, 5, 6};
  static void abs_indicator_signed(const Model&, const X& x, const U&, double* out) {
    out[0] = std::cos(x(5));
    out[1] = std::cos(x(6));
    out[2] = std::cos(x(4));
    out[3] = std::cos(x(3));
  }

  // ---- verify: energy and inputs ----------------------------------------------------------
  static constexpr bool has_energy = true;
  static double energy(const Model& model, const X& x) { return model.energy(x); }
  /// dE/dt = −ū (R n3)·v_Q + τ·ω (docs/MODEL-NOTES.md) + F_drag·v_Q = −d |(I − n nᵀ) v_Q|² (rotor drag).
  static double power(const Model& model, const X& x, const U& u) {
    const Eigen::Vector3d Rn3 = Model::thrust_axis(x(5), x(6), x(7));
    const Eigen::Vector3d vQ = model.drone_velocity(x);
    double p = -u(0) * Rn3.dot(vQ) + u.tail<3>().dot(x.tail<3>());
    if (model.rotor_drag != 0.0) p += model.rotor_drag_force(x, Model::pendulum(x(3), x(4))).dot(vQ);
    return p;
  }

  /// Wind and drag act on the drone and on the load (verify disturbances).
  static AeroBodies aero_bodies(const Model& model, const X& x) {
    return {model.drone_velocity(x), Model::thrust_axis(x(5), x(6), x(7)), x.segment<3>(8), true, model.rotor_drag};
  }
  static X external_force_rate(const Model& model, const X& x, const Eigen::Vector3d& F_drone,
                               const Eigen::Vector3d& F_load) {
    return model.external_force_rate(x, F_drone, F_load);
  }

  static constexpr InputCheckSpec input_check = rotorcraft::input_check;
  /// The Iris's four rotors and its printed PX4 mixer (thesis ch. 7, models/rotors.hpp).
  static const models::RotorSet<4>& rotors() { return rotorcraft::iris_rotors(); }

  // ---- domain -------------------------------------------------------------------------------
  /// alias → canonical coordinate (domain/space.hpp).
  static std::vector<std::pair<std::string, std::string>> aliases() {
    return {{"thrust", "u0"}, {"acc3", "v1_0_0"}, {"psi_dd", "v1_1_0"}};
  }

  /// The known conditions of the centre-of-oscillation output (and of the load output with a
  /// massless rod, where the load point is the centre of oscillation).
  static std::vector<ConditionSpec> centre_conditions() {
    using K = ConditionKind;
    std::vector<ConditionSpec> c = {
        condition_from_indicator<Model>("cos_phi", "thesis (6.18a)", K::rank, 0.05, "phi"),
        condition_from_indicator<Model>("q_dot_Rn3", "thesis (6.18b)", K::rank, 0.05, "phi,theta"),
        condition_from_indicator<Model>("thrust", "thesis (6.18c)", K::rank, 0.5, "thrust"),
        condition_from_indicator<Model>("g_minus_acc", "thesis (6.18d)", K::rank, 0.5, "acc3"),
        condition_from_indicator<Model>("cos_theta", "Euler-angle chart (thesis §6.3)", K::chart, 0.05, "theta"),
        condition_from_indicator<Model>("cos_beta", "pendulum-angle chart (thesis §6.3)", K::chart, 0.05, "beta"),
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
  static double load_surface(const Model& model, const X& x) {
    const auto [kappa, mu] = load_pivot(model);
    const Eigen::Vector3d q = Model::pendulum(x(3), x(4)).q;
    const Eigen::Vector3d d = Model::thrust_axis(x(5), x(6), x(7));
    return model.total_mass() * (mu * q.dot(d) * q(2) - kappa * d(2));
  }

  static std::vector<ConditionSpec> conditions(const Model& model) {
    if (!load_list(model)) return centre_conditions();
    using K = ConditionKind;
    const auto [kappa, mu] = load_pivot(model);
    char desc[200];
    std::snprintf(desc, sizeof desc,
                  "M (mu (q.Rn3) q3 - kappa (Rn3)3) = -M D~(pL3, thrust), kappa = %.6g, mu = %.6g (load output)", kappa,
                  mu);
    return {
        condition_from_indicator<Model>("cos_phi", "thesis (6.18a)", K::rank, 0.05, "phi"),
        condition_from_indicator<Model>("thrust", "thesis (6.18c)", K::rank, 0.5, "thrust"),
        condition_from_indicator<Model>("cos_theta", "Euler-angle chart (thesis §6.3)", K::chart, 0.05, "theta"),
        {"load_surface", desc,
         "load-output pivot entry D~(pL3, thrust) = kappa (Rn3)3 - mu (q.Rn3) q3 (registry/sls.hpp; found by domain "
         "check)",
         K::rank, 0.1, 0.05, "phi,theta", false},
    };
  }

  /// Signed indicators in conditions(model) order at state x with input u (pivot inputs implied
  /// by v₁; +∞ where D̃_p is singular) and v1(A, K). g − ÿ3 is g − v1(0, 0): along the QSF the
  /// output's vertical acceleration is the commanded one (verify computes it from the flow with
  /// u, which is the same number wherever u is defined).
  template <typename V1>
  static void condition_values(const Model& model, const X& x, const U& u, const V1& v1, double* out) {
    if (load_list(model)) {
      out[0] = std::cos(x(5));  // cos φ
      out[1] = u(0);            // ū
      out[2] = std::cos(x(6));  // cos θ
      out[3] = load_surface(model, x);
      return;
    }
    const Eigen::Vector3d q = Model::pendulum(x(3), x(4)).q;
    out[0] = std::cos(x(5));                               // cos φ (verify stores |cos φ|)
    out[1] = q.dot(Model::thrust_axis(x(5), x(6), x(7)));  // q·R n3 (verify's q_dot_Rn3)
    out[2] = u(0);                                         // ū
    out[3] = model.g - v1(0, 0);                           // g − P3'' (or g − p_L3'')
    out[4] = std::cos(x(6));                               // cos θ
    out[5] = std::cos(x(4));                               // cos β
    out[6] = std::cos(x(3));                               // cos α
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

  // ---- report -------------------------------------------------------------------------------
  static PlotLayout tracking_plot(const std::string& output) {
    const bool load = output == "load";
    const std::string P = load ? "p_{L," : "P_{";
    auto name = [&](const char* ax) { return P + ax + "}"; };
    auto err = [&](const char* ax) { return name(ax) + " − " + name(ax) + "^d"; };
    return {{{{{0, err("x"), "e_x"}, {1, err("y"), "e_y"}, {2, err("z"), "e_z"}},
              load ? "load position error p_L − p_L^d" : "position error of the centre of oscillation P − P^d",
              "position error [m]"},
             {{{3, "ψ − ψ^d", "e_psi"}}, "yaw error ψ − ψ^d", "yaw error [rad]"}},
            "Tracking error y − y_d of the outputs (" + std::string(load ? "load point p_L" : "centre of oscillation P") +
                ", yaw ψ) (cf. thesis Fig. 7.4).",
            750};
  }
  static PlotLayout states_plot() {
    return {{{{{0, "p_{L,x} (north)", "pLx"}, {1, "p_{L,y} (east)", "pLy"}, {2, "p_{L,z} (down)", "pLz"}},
              "load position p_L (NED)", "p_L [m]"},
             {{{3, "α", "alpha"}, {4, "β", "beta"}}, "rod angles α, β", "angle [rad]"},
             {{{5, "φ (roll)", "phi"}, {6, "θ (pitch)", "theta"}, {7, "ψ (yaw)", "psi"}}, "drone attitude η = (φ, θ, ψ)",
              "angle [rad]"}},
            "States: load position p_L, rod angles α, β and attitude η = (φ, θ, ψ) (cf. thesis Fig. 7.2 / 7.5).",
            950};
  }
  static PlotLayout inputs_plot() {
    return rotorcraft::inputs_plot("Inputs: thrust ū and body torques τ (cf. thesis Fig. 7.3 / 7.6).");
  }

  // ---- gain_opt -----------------------------------------------------------------------------
  static constexpr int gain_opt_max_evals = 120;
  static ChainBounds chain_bounds(const std::vector<int>& orders) { return rotorcraft::chain_bounds(orders); }
};

}  // namespace registry
