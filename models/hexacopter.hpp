// models/hexacopter.hpp — a hexacopter: the quadrotor's rigid-body dynamics (models/quadrotor.hpp,
// the same Iris mass and inertia, u = [ū, τ], flat output [p, ψ]) with its wrench realized by six
// rotors in PX4's hex-x geometry instead of four (registry/hexacopter.hpp). The rotors do not enter
// ẋ = f(x) + G(x) u: how many realize u matters only for the input check and the actuators.
#pragma once

#include "models/quadrotor.hpp"

namespace models {

struct HexacopterFrame {
  static constexpr const char* name = "hexacopter";
};
using Hexacopter = RigidDrone<HexacopterFrame>;

}  // namespace models
