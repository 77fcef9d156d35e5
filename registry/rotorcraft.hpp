// registry/rotorcraft.hpp — what the rotorcraft traits (SLS, quadrotor) share: input u = [ū, τ]
// realized by four rotors through the PX4 mixer (models/rotors.hpp), judged by the rotor
// commands' range, the inputs figure, and gain_opt's default pole box.
#pragma once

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

/// What the rotors deliver for controller output u through the PX4 chain (3.17)–(3.19) when PX4
/// clips each command Ω̃² to [0, 1]: u itself (bit for bit) when no command leaves [0, 1],
/// otherwise (K_P diag(1/S))⁻¹ clip(Ω̃²) — the wrench of the clipped commands in the controller's
/// units. Sets *clipped to whether any command was clipped.
inline Eigen::Vector4d clipped_input(const Eigen::Vector4d& u, bool* clipped = nullptr) {
  const Eigen::Vector4d rc = rotor_commands(u);
  const bool inside = (rc.array() >= 0.0).all() && (rc.array() <= 1.0).all();
  if (clipped) *clipped = !inside;
  if (inside) return u;
  return delivered_input(rc.cwiseMax(0.0).cwiseMin(1.0));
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
