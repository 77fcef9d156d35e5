// registry/rotorcraft.hpp — what the rotorcraft traits (SLS, quadrotor) share: input u = [ū, τ]
// realized by four rotors through the PX4 mixer (models/rotors.hpp), judged by the rotor
// commands' range, the inputs figure, and gain_opt's default pole box.
#pragma once

#include "models/px4_allocation.hpp"
#include "models/rotors.hpp"
#include "registry/trait.hpp"

#include <Eigen/Core>
#include <Eigen/LU>

#include <string>
#include <vector>

namespace registry::rotorcraft {

/// The input [ū, τ] of the drone (thesis (3.16)).
inline std::vector<Coordinate> inputs() {
  return {{"thrust", "N", "collective thrust u-bar along -R n3"},
          {"tau1", "N m", "body torque about the body x axis"},
          {"tau2", "N m", "body torque about the body y axis"},
          {"tau3", "N m", "body torque about the body z axis"}};
}

inline constexpr InputCheckSpec input_check{InputCheckKind::rotors, "rotor_margin", 0.0,
                                            "PX4 rotor commands outside [0, 1]", "rotor_headroom"};

/// Normalized squared rotor-speed commands Ω̃² = K_P diag(1/S) [ū, τ] (3.18); must lie in [0, 1].
inline Eigen::Vector4d rotor_commands(const Eigen::Vector4d& u) {
  static const models::RotorConfig rotors{};
  return rotors.px4_commands(u);
}

/// The input [ū, τ] that rotor commands Ω̃² produce: (K_P diag(1/S))⁻¹ Ω̃² (3.17)–(3.19).
inline Eigen::Vector4d delivered_input(const Eigen::Vector4d& commands) {
  static const models::RotorConfig rotors{};
  static const Eigen::Matrix4d back = rotors.S.asDiagonal() * rotors.K_P.inverse();
  return back * commands;
}

/// How the rotors realize [ū, τ] (verify --actuator): `clip` clips each normalized command Ω̃² to
/// [0, 1] on its own (thesis (3.18)); `px4` is PX4's control allocation with sequential
/// desaturation and its MC_AIRMODE (models/px4_allocation.hpp).
struct RotorAllocation {
  bool px4 = false;
  models::Px4Airmode airmode = models::Px4Airmode::disabled;
};

/// The rotor commands Ω̃² the actuator sends for controller output u, each in [0, 1]; the plain
/// mix K_P diag(1/S) u itself (bit for bit) when nothing saturates. *saturated: the allocation
/// changed the commands (clip: a command left [0, 1]; px4: a desaturation or the final clip acted).
inline Eigen::Vector4d allocated_commands(const Eigen::Vector4d& u, const RotorAllocation& a, bool* saturated = nullptr) {
  static const models::RotorConfig rotors{};
  if (a.px4) {
    const models::Px4Allocation r = models::px4_sequential_desaturation(rotors.K_P, rotors.normalized_inputs(u), a.airmode);
    if (saturated) *saturated = r.saturated;
    return r.commands;
  }
  const Eigen::Vector4d rc = rotor_commands(u);
  const bool inside = (rc.array() >= 0.0).all() && (rc.array() <= 1.0).all();
  if (saturated) *saturated = !inside;
  return inside ? rc : Eigen::Vector4d(rc.cwiseMax(0.0).cwiseMin(1.0));
}

/// What the rotors deliver for controller output u (3.17)–(3.19): u itself (bit for bit) when the
/// allocation changes nothing, otherwise (K_P diag(1/S))⁻¹ of the allocated commands — the wrench
/// in the controller's units. Sets *saturated as allocated_commands does.
inline Eigen::Vector4d allocated_input(const Eigen::Vector4d& u, const RotorAllocation& a, bool* saturated = nullptr) {
  bool sat = false;
  const Eigen::Vector4d c = allocated_commands(u, a, &sat);
  if (saturated) *saturated = sat;
  return sat ? delivered_input(c) : u;
}

inline PlotLayout inputs_plot(const std::string& caption) {
  return {{{{{0, "ū", "u_bar"}}, "total thrust ū", "thrust [N]"},
           {{{1, "τ_1", "tau1"}, {2, "τ_2", "tau2"}, {3, "τ_3", "tau3"}}, "body torques τ", "torque [N m]"}},
          caption,
          700};
}

/// |λ| ∈ [0.2, 4] for the position chains of order ≥ 4, [0.2, 6] for the order-2 ones.
inline ChainBounds chain_bounds(const std::vector<int>& orders) {
  ChainBounds b;
  for (int r : orders) b.push_back({0.2, r >= 4 ? 4.0 : 6.0});
  return b;
}

}  // namespace registry::rotorcraft
