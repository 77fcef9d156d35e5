// verify/config/actuator.hpp — which actuator path a run uses (verify --actuator, scenario and
// campaign field "actuator"), parsed once from its name:
//   ideal  u applied as commanded
//   clip   rotor models: each rotor command Ω̃² clipped to [0, 1] on its own (thesis (3.18))
//   px4    rotor models: PX4's control allocation, sequential desaturation with MC_AIRMODE
//          (models/px4_allocation.hpp)
#pragma once

#include "core/errors.hpp"
#include "core/text.hpp"

#include <optional>
#include <string>
#include <string_view>

namespace verify {

enum class ActuatorKind { ideal, clip, px4 };

inline constexpr const char* kActuatorChoices = "ideal, clip, px4";

inline const char* actuator_name(ActuatorKind k) {
  switch (k) {
    case ActuatorKind::clip: return "clip";
    case ActuatorKind::px4: return "px4";
    default: return "ideal";
  }
}

inline std::optional<ActuatorKind> actuator_kind(std::string_view name) {
  for (ActuatorKind k : {ActuatorKind::ideal, ActuatorKind::clip, ActuatorKind::px4})
    if (name == actuator_name(k)) return k;
  return std::nullopt;
}

/// The kind called `name`; core::InputError "WHERE: unknown actuator 'x' (known: …)" otherwise.
inline ActuatorKind parse_actuator(std::string_view name, const std::string& where) {
  if (const auto k = actuator_kind(name)) return *k;
  throw core::InputError(where + ": unknown actuator " + core::printable(std::string(name.substr(0, 40))) +
                         " (known: " + kActuatorChoices + ")");
}

/// clip and px4 realize the input through the model's rotors.
inline bool uses_rotors(ActuatorKind k) { return k != ActuatorKind::ideal; }

}  // namespace verify
