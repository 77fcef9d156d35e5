// registry/quadrotor.hpp — the quadrotor (models/quadrotor.hpp) as the jobs see it: flat output
// [p, ψ], the singular conditions of its QSF (zero thrust = free fall of p3, the yaw pivot
// cos φ, the Euler-angle chart), rotor realizability through the PX4 mixer, its energy balance,
// domain presets and gain_opt defaults. All of it but the rotors is RigidDroneTrait, shared with
// the hexacopter (registry/hexacopter.hpp).
#pragma once

#include "models/quadrotor.hpp"
#include "registry/rotorcraft.hpp"
#include "registry/trait.hpp"

#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

namespace registry {

/// The trait of a rigid drone (models::RigidDrone<Frame>) without its rotors: the derived
/// ModelTrait adds summary and rotors().
template <typename DroneModel>
struct RigidDroneTrait {
  using Model = DroneModel;
  using X = models::Vec<double, Model::n>;
  using U = models::Vec<double, Model::m>;
  static constexpr int jet_order = 4;
  static constexpr const char* frame = "NED (x north, y east, z down; gravity +g along z)";

  static std::vector<std::string> outputs() { return {"flat"}; }
  static Model with_output(const Model& m, const std::string& name) {
    if (name != "flat")
      throw models::ParamError("the " + std::string(Model::name) + " has one output, its flat output y = [p, psi] ('flat')");
    return m;
  }
  static std::string output_name(const Model&) { return "flat"; }
  static std::vector<Coordinate> states() {
    return {{"px", "m", "position north"},
            {"py", "m", "position east"},
            {"pz", "m", "position down (NED: height is -pz)"},
            {"phi", "rad", "roll (ZYX Euler angles, R = R3(psi) R2(theta) R1(phi))"},
            {"theta", "rad", "pitch"},
            {"psi", "rad", "yaw"},
            {"vx", "m/s", "velocity north"},
            {"vy", "m/s", "velocity east"},
            {"vz", "m/s", "velocity down"},
            {"omega1", "rad/s", "body rate about the body x axis"},
            {"omega2", "rad/s", "body rate about the body y axis"},
            {"omega3", "rad/s", "body rate about the body z axis"}};
  }
  static std::vector<Coordinate> inputs() { return rotorcraft::inputs(); }
  static std::vector<Coordinate> output_coordinates(const Model&) {
    return {{"px", "m", "position north"}, {"py", "m", "position east"}, {"pz", "m", "position down"}, {"psi", "rad", "yaw"}};
  }
  static std::vector<std::string> state_names() { return names_of(states()); }
  static std::vector<std::string> input_names() { return names_of(inputs()); }
  static std::vector<std::string> body_names() { return {"drone"}; }
  static void body_positions(const Model&, const X& x, double* out) {
    for (int i = 0; i < 3; ++i) out[i] = x(i);
  }
  /// Altitude of the drone (NED: −z): below the scenario's ground_altitude the run stops.
  static double lowest_altitude(const Model&, const X& x) { return -x(2); }

  static std::vector<std::string> default_scenarios() { return {"stabilize", "figure8"}; }

  // ---- verify ----------------------------------------------------------------------------------
  static constexpr int indicator_count = 4;  ///< indicators().size(), sizes the fixed buffers
  static std::vector<IndicatorSpec> indicators() {
    return {
        {"cos_phi", "|cos φ|: the yaw pivot τ3 enters ψ'' with cos φ / cos θ", 0.1},
        {"thrust", "ū [N]: zero thrust (= free fall of the output, g − p̈3 = ū cos θ cos φ / m) is singular", 0.1},
        {"cos_theta", "|cos θ| (Euler-angle chart)", 0.1},
        sigma_rel_indicator(),
    };
  }
  static void indicator_values(const Model&, const X& x, const U& u, double sigma_rel, double* out) {
    out[0] = std::abs(std::cos(x(3)));
    out[1] = u(0);
    out[2] = std::abs(std::cos(x(4)));
    out[3] = sigma_rel;
  }
  static constexpr std::array<int, 2> abs_indicators{0, 2};
  static void abs_indicator_signed(const Model&, const X& x, const U&, double* out) {
    out[0] = std::cos(x(3));
    out[1] = std::cos(x(4));
  }

  static constexpr bool has_energy = true;
  static double energy(const Model& model, const X& x) { return model.energy(x); }
  /// dE/dt = −ū (R n3)·v + τ·ω + F_drag·v, F_drag·v = −d |(I − n nᵀ) v|² (rotor drag).
  static double power(const Model& model, const X& x, const U& u) {
    const Eigen::Vector3d v = x.template segment<3>(6);
    double p = -u(0) * models::thrust_axis(x(3), x(4), x(5)).dot(v) + u.template tail<3>().dot(x.template tail<3>());
    if (model.rotor_drag != 0.0) p += model.rotor_drag_force(x).dot(v);  // the ODE right-hand side: skip when absent
    return p;
  }

  /// Wind and drag act on the drone (no load).
  static AeroBodies aero_bodies(const Model& model, const X& x) {
    return {x.template segment<3>(6), models::thrust_axis(x(3), x(4), x(5)), Eigen::Vector3d::Zero(), false,
            model.rotor_drag};
  }
  static X external_force_rate(const Model& model, const X& x, const Eigen::Vector3d& F_drone, const Eigen::Vector3d&) {
    return model.external_force_rate(x, F_drone);
  }

  static constexpr InputCheckSpec input_check = rotorcraft::input_check;

  // ---- domain ----------------------------------------------------------------------------------
  static std::vector<std::pair<std::string, std::string>> aliases() {
    return {{"thrust", "u0"}, {"acc3", "v1_0_0"}, {"psi_dd", "v1_1_0"}};
  }
  static std::vector<ConditionSpec> conditions(const Model&) {
    using K = ConditionKind;
    return {
        condition_from_indicator<Model>("cos_phi", "yaw pivot (cf. thesis (6.18a))", K::rank, 0.05, "phi"),
        // ū = 0 is also where the output falls freely (g − p̈3 = ū cos θ cos φ / m), so thesis
        // (6.18c) and (6.18d) coincide for the quadrotor: one condition. D̃_p stays regular there;
        // the torques' column of the horizontal positions' 4th derivatives (∝ ū) vanishes.
        condition_from_indicator<Model>("thrust", "zero thrust (cf. thesis (6.18c), (6.18d))", K::rank, 0.5, "thrust"),
        condition_from_indicator<Model>("cos_theta", "Euler-angle chart", K::chart, 0.05, "theta"),
    };
  }
  /// Signed indicators in conditions() order.
  template <typename V1>
  static void condition_values(const Model&, const X& x, const U& u, const V1&, double* out) {
    out[0] = std::cos(x(3));
    out[1] = u(0);
    out[2] = std::cos(x(4));
  }
  template <typename Probe>
  static void place_on(const Probe& P, const std::string& name, typename Probe::State& s, std::mt19937_64& rng) {
    std::uniform_int_distribution<int> coin(0, 1);
    const double sign = coin(rng) ? 1.0 : -1.0;
    if (name == "cos_phi")
      s.x(3) = sign * std::numbers::pi / 2;
    else if (name == "cos_theta")
      s.x(4) = sign * std::numbers::pi / 2;
    else if (name == "thrust")
      P.set(s, P.find("thrust"), 0.0);
    else
      throw std::logic_error(std::string(Model::name) + ": no placement for condition " + name);
  }
  /// Hover at rest.
  static std::vector<std::pair<std::string, double>> reference() { return {}; }
  static SliceSpec default_slice() {
    constexpr double pi = std::numbers::pi;
    return {"phi", "theta", {-pi, pi}, {-pi / 2, pi / 2}};
  }
  /// p and v are left out: D° is invariant under translation and (no drag) under v.
  static std::vector<std::pair<std::string, Range>> default_box() {
    constexpr double pi = std::numbers::pi;
    std::vector<std::pair<std::string, Range>> b = {
        {"phi", {-pi, pi}},   {"theta", {-pi / 2, pi / 2}}, {"psi", {-pi, pi}},   {"omega1", {-3, 3}},
        {"omega2", {-3, 3}},  {"omega3", {-3, 3}},          {"v1_0_0", {-15, 30}}, {"v1_1_0", {-5, 5}},
    };
    for (int k = 1; k <= 2; ++k)
      for (int a = 0; a < 2; ++a) b.push_back({"v1_" + std::to_string(a) + "_" + std::to_string(k), {-10, 10}});
    return b;
  }

  // ---- report ----------------------------------------------------------------------------------
  static PlotLayout tracking_plot(const std::string&) {
    return {{{{{0, "p_x − p_x^d", "e_x"}, {1, "p_y − p_y^d", "e_y"}, {2, "p_z − p_z^d", "e_z"}}, "position error p − p^d",
              "position error [m]"},
             {{{3, "ψ − ψ^d", "e_psi"}}, "yaw error ψ − ψ^d", "yaw error [rad]"}},
            "Tracking error y − y_d of the flat output (position p, yaw ψ).",
            750};
  }
  static PlotLayout states_plot() {
    return {{{{{0, "p_x (north)", "px"}, {1, "p_y (east)", "py"}, {2, "p_z (down)", "pz"}}, "position p (NED)", "p [m]"},
             {{{3, "φ (roll)", "phi"}, {4, "θ (pitch)", "theta"}, {5, "ψ (yaw)", "psi"}}, "attitude η = (φ, θ, ψ)",
              "angle [rad]"}},
            "States: position p and attitude η = (φ, θ, ψ).",
            700};
  }
  static PlotLayout inputs_plot() {
    return rotorcraft::inputs_plot("Inputs: thrust ū and body torques τ.");
  }

  // ---- gain_opt --------------------------------------------------------------------------------
  static constexpr int gain_opt_max_evals = 120;
  static ChainBounds chain_bounds(const std::vector<int>& orders) { return rotorcraft::chain_bounds(orders); }
};

template <>
struct ModelTrait<models::Quadrotor> : RigidDroneTrait<models::Quadrotor> {
  static constexpr const char* summary = "quadrotor (the SLS drone alone): 12 states, u = [thrust, torque], y = [p, psi]";
  /// The Iris's four rotors and its printed PX4 mixer (thesis ch. 7, models/rotors.hpp).
  static const models::RotorSet<4>& rotors() { return rotorcraft::iris_rotors(); }
};

}  // namespace registry
