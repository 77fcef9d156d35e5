// registry/hexacopter.hpp — the hexacopter (models/hexacopter.hpp) as the jobs see it: everything
// of the quadrotor's trait (registry/quadrotor.hpp, RigidDroneTrait) but its six rotors, whose PX4
// mixer is built from PX4's hex-x airframe geometry as PX4's control allocator builds it
// (models/rotor_set.hpp: effectiveness, normalized pseudo-inverse).
#pragma once

#include "models/hexacopter.hpp"
#include "models/rotor_set.hpp"
#include "registry/quadrotor.hpp"

namespace registry {

namespace hexacopter {
/// PX4's airframe "Hex X with control allocation" (ROMFS airframes, CA_ROTOR0..5_PX/PY/KM): rotors
/// at radius 0.275 m, 1 and 2 on the lateral axis, 3–6 at ±30° from the longitudinal one; km > 0
/// counter-clockwise. Full thrust 5 N per rotor (the Iris's rotor: C_T C_Ω² = 5e−6 · 1000²), so
/// 30 N in all against the 15.7 N of hover.
models::RotorSet<6> hex_x_rotors();  // registry/rotor_sets.cpp
}  // namespace hexacopter

template <>
struct ModelTrait<models::Hexacopter> : RigidDroneTrait<models::Hexacopter> {
  static constexpr const char* summary =
      "hexacopter (the quadrotor with six rotors, PX4 hex-x): 12 states, u = [thrust, torque], y = [p, psi]";
  /// Six rotors in PX4's hex-x geometry with PX4's normalized pseudo-inverse mixer.
  static const models::RotorSet<6>& rotors() {
    static const models::RotorSet<6> set = hexacopter::hex_x_rotors();
    return set;
  }
};

}  // namespace registry
