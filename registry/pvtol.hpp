// registry/pvtol.hpp — the PVTOL aircraft with coupling (models/pvtol.hpp) as the jobs see it:
// flat output the centre of oscillation, the singular conditions of its QSF (effective thrust
// u1 − ε θ̇² = 0 and the pivot's chart cos θ = 0), a tilt bound as input realizability, its
// energy balance, domain presets and gain_opt defaults.
#pragma once

#include "models/pvtol.hpp"
#include "registry/trait.hpp"

#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

namespace registry {

template <>
struct ModelTrait<models::Pvtol> {
  using Model = models::Pvtol;
  using X = models::Vec<double, Model::n>;
  using U = models::Vec<double, Model::m>;
  static constexpr int jet_order = 4;
  static constexpr const char* summary = "planar VTOL with coupling eps (Hauser-Sastry-Meyer): 6 states, y = centre of oscillation";
  static constexpr const char* frame = "planar (x horizontal, z up; gravity -g along z)";

  static std::vector<std::string> outputs() { return {"flat"}; }
  static Model with_output(const Model& m, const std::string& name) {
    if (name != "flat")
      throw models::ParamError("the pvtol has one output, its centre of oscillation y = (x - eps sin(theta), z + eps cos(theta)) ('flat')");
    return m;
  }
  static std::string output_name(const Model&) { return "flat"; }
  static std::vector<Coordinate> states() {
    return {{"x", "m", "horizontal position"},
            {"z", "m", "height (z up, gravity -g along z)"},
            {"theta", "rad", "roll angle"},
            {"x_dot", "m/s", "horizontal velocity"},
            {"z_dot", "m/s", "vertical velocity"},
            {"theta_dot", "rad/s", "roll rate"}};
  }
  static std::vector<Coordinate> inputs() {
    return {{"u1", "m/s^2", "specific thrust (unit mass)"}, {"u2", "rad/s^2", "angular acceleration (unit inertia)"}};
  }
  static std::vector<Coordinate> output_coordinates(const Model&) {
    return {{"y1", "m", "centre of oscillation, horizontal: x - eps sin(theta)"},
            {"y2", "m", "centre of oscillation, height: z + eps cos(theta)"}};
  }
  static std::vector<std::string> state_names() { return names_of(states()); }
  static std::vector<std::string> input_names() { return names_of(inputs()); }
  static std::vector<std::string> default_scenarios() { return {"step", "circle"}; }

  // ---- verify ----------------------------------------------------------------------------------
  static constexpr int indicator_count = 3;  ///< indicators().size(), sizes the fixed buffers
  static std::vector<IndicatorSpec> indicators() {
    return {
        {"thrust_eff", "u1 − ε θ̇² [m/s²] = (ÿ2 + g)/cos θ: the output in free fall is singular", 0.5},
        {"cos_theta", "|cos θ|: the pivot u1 enters ÿ2 with cos θ", 0.1},
        sigma_rel_indicator(),
    };
  }
  static void indicator_values(const Model& model, const X& x, const U& u, double sigma_rel, double* out) {
    out[0] = u(0) - model.eps * x(5) * x(5);
    out[1] = std::abs(std::cos(x(2)));
    out[2] = sigma_rel;
  }
  static constexpr std::array<int, 1> abs_indicators{1};
  static void abs_indicator_signed(const Model&, const X& x, const U&, double* out) { out[0] = std::cos(x(2)); }

  static constexpr bool has_energy = true;
  static double energy(const Model& model, const X& x) { return model.energy(x); }
  /// dE/dt = u1 (ż cos θ − ẋ sin θ) + u2 (θ̇ + ε (ẋ cos θ + ż sin θ)) (models/pvtol.hpp).
  static double power(const Model& model, const X& x, const U& u) {
    const double s = std::sin(x(2)), c = std::cos(x(2));
    return u(0) * (x(4) * c - x(3) * s) + u(1) * (x(5) + model.eps * (x(3) * c + x(4) * s));
  }

  /// Tilt envelope: |θ| ≤ 60°.
  static constexpr InputCheckSpec input_check{InputCheckKind::bound, "theta_max", std::numbers::pi / 3,
                                              "max |theta| [rad]", "theta_max"};
  static double input_quantity(const Model&, const X& x, const U&) { return std::abs(x(2)); }

  // ---- domain ----------------------------------------------------------------------------------
  static std::vector<std::pair<std::string, std::string>> aliases() { return {{"thrust", "u0"}, {"acc2", "v1_0_0"}}; }
  static std::vector<ConditionSpec> conditions(const Model&) {
    using K = ConditionKind;
    return {
        condition_from_indicator<Model>("thrust_eff", "this analysis (models/pvtol.hpp): y'' = (u1 - eps theta_dot^2)(-sin, cos)",
                                        K::rank, 0.5, "thrust"),
        condition_from_indicator<Model>("cos_theta", "pivot chart of the QSFA's elimination (D~ = cos theta)", K::rank, 0.05,
                                        "theta"),
    };
  }
  template <typename V1>
  static void condition_values(const Model& model, const X& x, const U& u, const V1&, double* out) {
    out[0] = u(0) - model.eps * x(5) * x(5);
    out[1] = std::cos(x(2));
  }
  template <typename Probe>
  static void place_on(const Probe& P, const std::string& name, typename Probe::State& s, std::mt19937_64& rng) {
    std::uniform_int_distribution<int> coin(0, 1);
    if (name == "cos_theta")
      s.x(2) = (coin(rng) ? 1.0 : -1.0) * std::numbers::pi / 2;
    else if (name == "thrust_eff")
      P.set(s, P.find("thrust"), P.model().eps * s.x(5) * s.x(5));
    else
      throw std::logic_error("pvtol: no placement for condition " + name);
  }
  /// Hover at rest.
  static std::vector<std::pair<std::string, double>> reference() { return {}; }
  static SliceSpec default_slice() { return {"theta", "thrust", {-std::numbers::pi, std::numbers::pi}, {-5, 20}}; }
  /// x, z, ẋ, ż are left out: D° is invariant under them (translation; the drift does not see the velocities).
  static std::vector<std::pair<std::string, Range>> default_box() {
    return {{"theta", {-std::numbers::pi, std::numbers::pi}},
            {"theta_dot", {-5, 5}},
            {"v1_0_0", {-15, 15}},
            {"v1_0_1", {-10, 10}},
            {"v1_0_2", {-10, 10}}};
  }

  // ---- report ----------------------------------------------------------------------------------
  static PlotLayout tracking_plot(const std::string&) {
    return {{{{{0, "y_1 − y_1^d", "e1"}, {1, "y_2 − y_2^d", "e2"}}, "tracking error of the centre of oscillation",
              "tracking error [m]"}},
            "Tracking error y − y_d of the centre of oscillation (x − ε sin θ, z + ε cos θ).",
            500};
  }
  static PlotLayout states_plot() {
    PlotPanel angle{{{2, "θ", "theta"}}, "roll angle θ", "angle [rad]", true};
    return {{{{{0, "x", "x"}, {1, "z (up)", "z"}}, "position (x, z)", "position [m]"}, angle},
            "States x, z and θ; dashed: the tilt limit of the inputs check.",
            700};
  }
  static PlotLayout inputs_plot() {
    return {{{{{0, "u_1", "u1"}}, "specific thrust u_1", "u_1 [m/s²]"},
             {{{1, "u_2", "u2"}}, "angular acceleration u_2", "u_2 [rad/s²]"}},
            "Inputs: specific thrust u_1 and angular acceleration u_2.",
            700};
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
