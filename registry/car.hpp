// registry/car.hpp — the kinematic car (models/car.hpp, thesis ch. 5) as the jobs see it: its one
// flat output, the singular conditions (5.17)–(5.18) and the steering chart, |φ| as the input
// realizability bound, domain presets and gain_opt defaults.
#pragma once

#include "models/car.hpp"
#include "registry/trait.hpp"

#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

namespace registry {

template <>
struct ModelTrait<models::KinematicCar> {
  using Model = models::KinematicCar;
  using X = models::Vec<double, Model::n>;
  using U = models::Vec<double, Model::m>;
  static constexpr int jet_order = 3;
  static constexpr const char* summary = "kinematic car (thesis ch. 5): 4 states, u = [speed, steering rate]";
  static constexpr const char* frame = "planar (y1, y2 ground plane; heading theta from the y1 axis)";

  static std::vector<std::string> outputs() { return {"flat"}; }
  static Model with_output(const Model& m, const std::string& name) {
    if (name != "flat") throw models::ParamError("the car has one output, its flat output y = [y1, y2] ('flat')");
    return m;
  }
  static std::string output_name(const Model&) { return "flat"; }
  static std::vector<Coordinate> states() {
    return {{"y1", "m", "rear-axle position, first plane axis"},
            {"y2", "m", "rear-axle position, second plane axis"},
            {"theta", "rad", "heading, from the y1 axis towards y2"},
            {"phi", "rad", "steering angle (|phi| < pi/2; the inputs check bounds it)"}};
  }
  static std::vector<Coordinate> inputs() {
    return {{"v", "m/s", "speed of the rear axle"}, {"gamma_phi", "rad/s", "steering rate d(phi)/dt"}};
  }
  static std::vector<Coordinate> output_coordinates(const Model&) {
    return {{"y1", "m", "rear-axle position, first plane axis"}, {"y2", "m", "rear-axle position, second plane axis"}};
  }
  static std::vector<std::string> state_names() { return names_of(states()); }
  static std::vector<std::string> input_names() { return names_of(inputs()); }
  /// thesis-circle fails by design (δ1 crosses zero: the thesis's finding); circle-on-track passes.
  static std::vector<std::string> default_scenarios() { return {"thesis-circle", "circle-on-track"}; }

  // ---- verify ----------------------------------------------------------------------------------
  static constexpr int indicator_count = 4;  ///< indicators().size(), sizes the fixed buffers
  static std::vector<IndicatorSpec> indicators() {
    return {
        {"cos_theta", "|cos θ|: v = δ1 / cos θ (5.17)", 0.01},
        {"delta1", "|δ1| = |ẏ1| [m/s]: (5.18) divides by δ1²", 1e-5},
        {"cos_phi", "|cos φ|: steering at ±90°", 0.01},
        sigma_rel_indicator(),
    };
  }
  static void indicator_values(const Model&, const X& x, const U& u, double sigma_rel, double* out) {
    out[0] = std::abs(std::cos(x(2)));
    out[1] = std::abs(u(0) * std::cos(x(2)));  // δ1 = ẏ1 = v cos θ
    out[2] = std::abs(std::cos(x(3)));
    out[3] = sigma_rel;
  }
  /// cos θ, δ1 and cos φ cross zero; their absolute values are the indicators.
  static constexpr std::array<int, 3> abs_indicators{0, 1, 2};
  static void abs_indicator_signed(const Model&, const X& x, const U& u, double* out) {
    out[0] = std::cos(x(2));
    out[1] = u(0) * std::cos(x(2));
    out[2] = std::cos(x(3));
  }
  static constexpr bool has_energy = false;
  static double energy(const Model&, const X&) { return 0; }
  static double power(const Model&, const X&, const U&) { return 0; }

  /// Steering angle: the thesis keeps |φ| below 85° (tan φ grows without bound at 90°).
  static constexpr InputCheckSpec input_check{InputCheckKind::bound, "phi_max", 85.0 * std::numbers::pi / 180.0,
                                              "max |phi| [rad]", "phi_max"};
  static double input_quantity(const Model&, const X& x, const U&) { return std::abs(x(3)); }

  // ---- domain ----------------------------------------------------------------------------------
  static std::vector<std::pair<std::string, std::string>> aliases() { return {{"delta1", "v1_0_0"}, {"v", "u0"}}; }
  static std::vector<ConditionSpec> conditions(const Model&) {
    using K = ConditionKind;
    return {
        condition_from_indicator<Model>("cos_theta", "thesis (5.17)", K::rank, 0.05, "theta"),
        condition_from_indicator<Model>("delta1", "thesis (5.18)", K::rank, 0.05, "delta1"),
        condition_from_indicator<Model>("cos_phi", "steering chart (tan φ)", K::chart, 0.05, "phi"),
    };
  }
  /// Signed versions of verify's |cos θ|, |δ1| = |v cos θ|, |cos φ|.
  template <typename V1>
  static void condition_values(const Model&, const X& x, const U& u, const V1&, double* out) {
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

  // ---- report ---------------------------------------------------------------------------------
  static PlotLayout tracking_plot(const std::string&) {
    return {{{{{0, "e_1 = y_1 − y_{d1}", "e1"}, {1, "e_2 = y_2 − y_{d2}", "e2"}},
              "tracking error of the rear-axle centre", "tracking error [m]"}},
            "Tracking error e_i = y_i − y_di of the flat output (cf. thesis Fig. 5.2).",
            500};
  }
  static PlotLayout states_plot() {
    PlotPanel angles{{{2, "θ (heading)", "theta"}, {3, "φ (steering)", "phi"}}, "heading θ and steering angle φ", "angle [rad]", true};
    return {{{{{0, "y_1", "y1"}, {1, "y_2", "y2"}}, "rear-axle centre y_1, y_2", "position [m]"}, angles},
            "States y_1, y_2, θ, φ (cf. thesis Fig. 5.3); dashed: the steering limit of the inputs check.",
            700};
  }
  static PlotLayout inputs_plot() {
    return {{{{{0, "v", "v"}}, "speed v", "speed [m/s]"},
             {{{1, "γ_φ", "gamma_phi"}}, "steering rate γ_φ", "steering rate [rad/s]"}},
            "Inputs: speed v and steering rate γ_φ (cf. thesis Fig. 5.4).",
            700};
  }

  // ---- gain_opt --------------------------------------------------------------------------------
  static constexpr int gain_opt_max_evals = 150;
  /// y1's pole: |λ1|·0.5 < 1/300 keeps δ1 = ẏ1 away from 0 (docs/MODEL-NOTES.md); the bound lets the
  /// optimizer find that limit rather than building it in.
  static ChainBounds chain_bounds(const std::vector<int>& orders) {
    ChainBounds b;
    for (std::size_t i = 0; i < orders.size(); ++i) b.push_back(i == 0 ? std::pair{1e-4, 0.02} : std::pair{1e-3, 0.2});
    return b;
  }
};

}  // namespace registry
