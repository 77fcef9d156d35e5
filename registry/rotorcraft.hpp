// registry/rotorcraft.hpp — what the rotorcraft traits (SLS, quadrotor, hexacopter) share: input
// u = [ū, τ] realized by the trait's rotors() (models/rotor_set.hpp: R rotors and their PX4 mixer)
// through plain mixing, per-rotor clipping or PX4's allocation; judged by the rotor commands'
// range; the inputs figure and gain_opt's default pole box.
#pragma once

#include "models/px4_allocation.hpp"
#include "models/rotor_set.hpp"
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

/// The thesis's Iris (ch. 7): its printed PX4 mixer K_P and scaling S (models/rotors.hpp).
/// Defined in registry/rotor_sets.cpp: building a rotor set instantiates Eigen's inverses and
/// decompositions, which every file including a trait would otherwise compile again.
const models::RotorSet<4>& iris_rotors();

/// How the rotors realize [ū, τ] (verify --actuator): `clip` clips each normalized command Ω̃² to
/// [0, 1] on its own (thesis (3.18)); `px4` is PX4's control allocation with sequential
/// desaturation and its MC_AIRMODE (models/px4_allocation.hpp).
struct RotorAllocation {
  bool px4 = false;
  models::Px4Airmode airmode = models::Px4Airmode::disabled;
};

/// The rotor commands Ω̃² the actuator sends for controller output u, each in [0, 1]; the plain
/// mix K diag(1/S) u itself (bit for bit) when nothing saturates. *saturated: the allocation
/// changed the commands (clip: a command left [0, 1]; px4: a desaturation or the final clip acted).
template <int R>
typename models::RotorSet<R>::Commands allocated_commands(const models::RotorSet<R>& rotors, const Eigen::Vector4d& u,
                                                          const RotorAllocation& a, bool* saturated = nullptr) {
  using C = typename models::RotorSet<R>::Commands;
  if (a.px4) {
    const models::Px4Allocation<R> r = models::px4_sequential_desaturation<R>(rotors.K, rotors.normalized(u), a.airmode);
    if (saturated) *saturated = r.saturated;
    return r.commands;
  }
  const C rc = rotors.commands(u);
  const bool inside = (rc.array() >= 0.0).all() && (rc.array() <= 1.0).all();
  if (saturated) *saturated = !inside;
  return inside ? rc : C(rc.cwiseMax(0.0).cwiseMin(1.0));
}

/// What the rotors deliver for controller output u (3.17)–(3.19): u itself (bit for bit) when the
/// allocation changes nothing, otherwise the wrench W Ω̃² of the allocated commands, in the
/// controller's units. Sets *saturated as allocated_commands does.
template <int R>
Eigen::Vector4d allocated_input(const models::RotorSet<R>& rotors, const Eigen::Vector4d& u, const RotorAllocation& a,
                                bool* saturated = nullptr) {
  bool sat = false;
  const auto c = allocated_commands<R>(rotors, u, a, &sat);
  if (saturated) *saturated = sat;
  return sat ? rotors.delivered(c) : u;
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
