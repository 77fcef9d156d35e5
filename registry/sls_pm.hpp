// registry/sls_pm.hpp — the point-mass slung load with force input (models/sls_pm.hpp) as the jobs
// see it: flat output the load position, the singular conditions of its QSF (the load in free
// fall, the rod horizontal, the angle chart), a bound on the thrust force as input realizability,
// its energy balance, domain presets and gain_opt defaults.
#pragma once

#include "models/sls_pm.hpp"
#include "registry/trait.hpp"

#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

namespace registry {

template <>
struct ModelTrait<models::SlungLoadPointMass> {
  using Model = models::SlungLoadPointMass;
  using X = models::Vec<double, Model::n>;
  using U = models::Vec<double, Model::m>;
  static constexpr int jet_order = 4;
  static constexpr const char* summary =
      "slung load, point masses on a rod, thrust force input (the model flown on PX4): 10 states, u = F, y = p_L";
  static constexpr const char* frame = "NED (x north, y east, z down; gravity +g along z)";

  static std::vector<std::string> outputs() { return {"load"}; }
  static Model with_output(const Model& m, const std::string& name) {
    if (name != "load") throw models::ParamError("the sls_pm has one output, the load position y = p_L ('load')");
    return m;
  }
  static std::string output_name(const Model&) { return "load"; }
  static std::vector<Coordinate> states() {
    return {{"pQ1", "m", "drone position north"},
            {"pQ2", "m", "drone position east"},
            {"pQ3", "m", "drone position down (NED: height is -pQ3)"},
            {"alpha", "rad", "rod angle about north: q = [sin b, -sin a cos b, cos a cos b] (q from drone to load)"},
            {"beta", "rad", "rod angle about the rotated east axis (see alpha)"},
            {"vQ1", "m/s", "drone velocity north"},
            {"vQ2", "m/s", "drone velocity east"},
            {"vQ3", "m/s", "drone velocity down"},
            {"alpha_dot", "rad/s", "rate of alpha"},
            {"beta_dot", "rad/s", "rate of beta"}};
  }
  static std::vector<Coordinate> inputs() {
    return {{"F1", "N", "thrust force on the drone, north"},
            {"F2", "N", "thrust force on the drone, east"},
            {"F3", "N", "thrust force on the drone, down (hover: -(m_Q + m_L) g)"}};
  }
  static std::vector<Coordinate> output_coordinates(const Model&) {
    return {{"pL1", "m", "load position north"}, {"pL2", "m", "load position east"}, {"pL3", "m", "load position down"}};
  }
  static std::vector<std::string> state_names() { return names_of(states()); }
  static std::vector<std::string> input_names() { return names_of(inputs()); }
  static std::vector<std::string> default_scenarios() { return {"setpoint", "track"}; }
  /// The drone and the load, for report's 3-D path (NED).
  static std::vector<std::string> body_names() { return {"drone", "load"}; }
  static void body_positions(const Model& model, const X& x, double* out) {
    const Eigen::Vector3d pL = model.h(x);
    for (int i = 0; i < 3; ++i) out[i] = x(i), out[3 + i] = pL(i);
  }

  // ---- verify ----------------------------------------------------------------------------------
  static constexpr int indicator_count = 4;  ///< indicators().size(), sizes the fixed buffers
  static std::vector<IndicatorSpec> indicators() {
    return {
        {"g_minus_acc", "g − p̈_L3 [m/s²] = T q3/m_L: the load in free fall (rod tension T = 0) is singular", 0.5},
        {"cos_alpha", "|q3| = |cos α cos β|: the horizontal rod, where the pivot F3 leaves p̈_L3", 0.1},
        {"cos_beta", "|cos β| (pendulum-angle chart)", 0.1},
        sigma_rel_indicator(),
    };
  }
  static double q3(const X& x) { return std::cos(x(3)) * std::cos(x(4)); }
  static void indicator_values(const Model& model, const X& x, const U& u, double sigma_rel, double* out) {
    out[0] = model.tension(x, u) * q3(x) / model.m_L;
    out[1] = std::abs(q3(x));
    out[2] = std::abs(std::cos(x(4)));
    out[3] = sigma_rel;
  }
  static constexpr std::array<int, 2> abs_indicators{1, 2};
  static void abs_indicator_signed(const Model&, const X& x, const U&, double* out) {
    out[0] = q3(x);
    out[1] = std::cos(x(4));
  }

  static constexpr bool has_energy = true;
  static double energy(const Model& model, const X& x) { return model.energy(x); }
  /// dE/dt = F·v_Q: the rod is rigid and massless, its tension does no net work (models/sls_pm.hpp).
  static double power(const Model&, const X& x, const U& u) { return u.dot(x.segment<3>(5)); }

  /// The thrust force a 1.5 kg drone can give: |F| ≤ 30 N (hover needs (m_Q + m_L) g = 16.7 N).
  static constexpr InputCheckSpec input_check{InputCheckKind::bound, "thrust_max", 30.0, "max |F| [N]", "F_max"};
  static double input_quantity(const Model&, const X&, const U& u) { return u.norm(); }

  // ---- domain ----------------------------------------------------------------------------------
  static std::vector<std::pair<std::string, std::string>> aliases() { return {{"acc3", "v1_0_0"}}; }
  static std::vector<ConditionSpec> conditions(const Model&) {
    using K = ConditionKind;
    return {
        condition_from_indicator<Model>("g_minus_acc", "this analysis (models/sls_pm.hpp): T = 0", K::rank, 0.5, "acc3"),
        condition_from_indicator<Model>("cos_alpha", "pivot of the QSFA's elimination (D~ = q3^2/(m_Q + m_L))", K::rank, 0.05,
                                        "alpha"),
    };
  }
  // The angle chart cos β = 0 is not listed apart: it lies inside the horizontal-rod set
  // q3 = cos α cos β = 0 (cos_alpha), which `domain check` proves and the completeness search
  // keeps away from; verify still watches |cos β| as an indicator.
  template <typename V1>
  static void condition_values(const Model& model, const X& x, const U& u, const V1&, double* out) {
    out[0] = model.tension(x, u) * q3(x) / model.m_L;
    out[1] = q3(x);
  }
  template <typename Probe>
  static void place_on(const Probe& P, const std::string& name, typename Probe::State& s, std::mt19937_64& rng) {
    std::uniform_int_distribution<int> coin(0, 1);
    const double sign = coin(rng) ? 1.0 : -1.0;
    if (name == "cos_alpha") {
      // The branch α = ±π/2 of q3 = 0, with β away from the chart boundary: near cos β = 0 a step
      // in α hardly moves q3 (∂q3/∂α = ∓cos β), and the sample would sit on both sets at once.
      s.x(3) = sign * std::numbers::pi / 2;
      if (std::abs(std::cos(s.x(4))) < 0.3) s.x(4) = std::uniform_real_distribution<double>(-1.2, 1.2)(rng);
    } else if (name == "g_minus_acc") {
      P.set(s, P.find("acc3"), P.model().g);
    } else {
      throw std::logic_error("sls_pm: no placement for condition " + name);
    }
  }
  /// Hover at rest.
  static std::vector<std::pair<std::string, double>> reference() { return {}; }
  static SliceSpec default_slice() {
    constexpr double pi = std::numbers::pi;
    return {"alpha", "beta", {-pi, pi}, {-pi / 2, pi / 2}};
  }
  /// p_Q and v_Q are left out: D° is invariant under translation and does not see v_Q.
  static std::vector<std::pair<std::string, Range>> default_box() {
    constexpr double pi = std::numbers::pi;
    std::vector<std::pair<std::string, Range>> b = {
        {"alpha", {-pi, pi}}, {"beta", {-pi / 2, pi / 2}}, {"alpha_dot", {-3, 3}}, {"beta_dot", {-3, 3}}, {"v1_0_0", {-15, 30}}};
    return b;
  }

  // ---- report ----------------------------------------------------------------------------------
  static PlotLayout tracking_plot(const std::string&) {
    return {{{{{0, "p_{L,x} − p_{L,x}^d", "e_x"}, {1, "p_{L,y} − p_{L,y}^d", "e_y"}, {2, "p_{L,z} − p_{L,z}^d", "e_z"}},
              "load position error p_L − p_L^d", "position error [m]"}},
            "Tracking error y − y_d of the flat output, the load position p_L (NED).",
            500};
  }
  static PlotLayout states_plot() {
    return {{{{{0, "p_{Q,x} (north)", "pQ1"}, {1, "p_{Q,y} (east)", "pQ2"}, {2, "p_{Q,z} (down)", "pQ3"}}, "drone position p_Q (NED)",
              "p_Q [m]"},
             {{{3, "α", "alpha"}, {4, "β", "beta"}}, "rod angles α, β", "angle [rad]"}},
            "States: drone position p_Q and rod angles α, β.",
            600};
  }
  static PlotLayout inputs_plot() {
    return {{{{{0, "F_1 (north)", "F1"}, {1, "F_2 (east)", "F2"}, {2, "F_3 (down)", "F3"}}, "thrust force F on the drone",
              "F [N]"}},
            "Input: the thrust force vector F on the drone (NED).",
            450};
  }

  // ---- gain_opt --------------------------------------------------------------------------------
  static constexpr int gain_opt_max_evals = 120;
  static ChainBounds chain_bounds(const std::vector<int>& orders) {
    ChainBounds b;
    for (int r : orders) b.push_back({0.2, r >= 4 ? 3.0 : 6.0});
    return b;
  }
};

}  // namespace registry
