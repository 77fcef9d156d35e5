// registry/rotorcraft.hpp — what the rotorcraft traits (SLS, quadrotor) share: input u = [ū, τ]
// realized by four rotors through the PX4 mixer (models/rotors.hpp), judged by the rotor
// commands' range, the inputs figure, and gain_opt's default pole box.
#pragma once

#include "models/rotors.hpp"
#include "registry/trait.hpp"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace registry::rotorcraft {

inline std::vector<std::string> input_names() { return {"thrust", "tau1", "tau2", "tau3"}; }

inline constexpr InputCheckSpec input_check{InputCheckKind::rotors, "rotor_margin", 0.0,
                                            "PX4 rotor commands outside [0, 1]", "rotor_headroom"};

/// Normalized squared rotor-speed commands Ω̃² = K_P diag(1/S) [ū, τ] (3.18); must lie in [0, 1].
inline Eigen::Vector4d rotor_commands(const Eigen::Vector4d& u) {
  static const models::RotorConfig rotors{};
  return rotors.px4_commands(u);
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
