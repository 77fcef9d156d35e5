// models/px4_allocation.hpp — PX4's multicopter control allocation with sequential desaturation.
//
// Reimplements ControlAllocationSequentialDesaturation of PX4-Autopilot
// (src/modules/control_allocator/ControlAllocation/ControlAllocationSequentialDesaturation.cpp)
// for any R-rotor mixer K (R × 4; the thesis's K_P of rotors.hpp, or a mixer built from a PX4
// rotor geometry by rotor_set.hpp), plus the final clip that ControlAllocator::Run applies
// afterwards (ControlAllocation::clipActuatorSetpoint). In the qsfv convention the normalized
// control is c = [T, r, p, y] = diag(1/S) u and plain mixing gives Ω̃² = K_P c, with the columns
// of K_P the [thrust, roll, pitch, yaw] effectiveness and each command to lie in [0, 1].
//
// Algorithm (allocate() switches on MC_AIRMODE). A desaturation along a mixer column d shifts all
// commands by g d, i.e. changes one control axis by g (desaturateActuators): g is
// computeDesaturationGain, the sum k_min + k_max of the most negative and most positive shift
// that would bring each out-of-range command back to its bound (entries |d_i| < threshold are
// skipped), and is then followed by a second pass with half the gain recomputed on the result.
// With increase_only the step is skipped when the first gain is negative (the second pass is
// not sign-checked). PX4's thrust axis is THRUST_Z (negative up), so its "increase_only along
// thrust_z" means "only reduce thrust": here the direction is −K_P.col(0), applied when g ≥ 0.
//   disabled (0), mixAirmodeDisabled: mix thrust + roll + pitch; reduce-only thrust; roll; pitch;
//                 then mixYaw.
//   roll_pitch (1), mixAirmodeRP: mix thrust + roll + pitch; thrust (either sign); then mixYaw.
//   roll_pitch_yaw (2), mixAirmodeRPY: mix all four; thrust (either sign); yaw.
//   mixYaw: add yaw; desaturate along yaw with the upper bound raised by 15 % of the range
//           (1.15) to leave some yaw authority at full thrust; then reduce-only thrust in [0, 1].
// Finally every command is clipped to [0, 1].
//
// Simplifications: double instead of PX4's float; no thrust curve (THR_MDL_FAC), trims 0, no
// slew-rate limit, no THRUST_X/Y axes; for the thesis's Iris the mixer is its printed K_P (PX4 would
// use the normalized pseudo-inverse of its effectiveness matrix, which rotor_set.hpp builds for
// other frames and which reproduces K_P to its 4 printed digits). The skip threshold defaults to FLT_EPSILON, as
// in the first PX4 versions with airmode; the stored current PX4 version (commit 1bdcb161) skips
// |d_i| < 0.2 instead. Both give the same result for K_P (every entry has magnitude ≥ 0.4377).
//
// Not "identity while nothing saturates" in airmodes 0 and 1: PX4 desaturates the yaw-free mix
// before yaw is added, so when K_P c is in [0, 1] but thrust + roll + pitch alone is not, PX4
// still changes the commands (tests/px4_allocation_test.cpp, IdentityFailsInAirmode0And1).
// When PX4 provably changes nothing, the exact product K_P * c is returned, so the result is
// then bit-identical to plain mixing (PX4's own sum order could differ in the last bit).
#pragma once

#include <Eigen/Core>

#include <cmath>

namespace models {

/// PX4 parameter MC_AIRMODE.
enum class Px4Airmode { disabled = 0, roll_pitch = 1, roll_pitch_yaw = 2 };

/// The commands of R rotors.
template <int R>
using RotorVector = Eigen::Matrix<double, R, 1>;
/// A multirotor mixer: Ω̃² = K c for the normalized control c = [T, r, p, y].
template <int R>
using RotorMixer = Eigen::Matrix<double, R, 4>;

template <int R>
struct Px4Allocation {
  RotorVector<R> commands;   ///< final Ω̃² after desaturation and the final clip, each in [0, 1]
  RotorVector<R> unclipped;  ///< before the final clip
  bool saturated = false;    ///< a desaturation gain was non-zero or the final clip acted
};

/// FLT_EPSILON as a double: PX4's skip threshold for weak mixer entries (computeDesaturationGain).
inline constexpr double kPx4FltEpsilon = 1.1920929e-7;

namespace px4_detail {

inline constexpr double kYawHeadroom = 0.15;  // mixYaw raises actuator_max by 15 % of the range

template <int R>
bool in_unit_range(const RotorVector<R>& a) {
  return (a.array() >= 0.0).all() && (a.array() <= 1.0).all();  // NaN fails both
}

/// computeDesaturationGain: k_min + k_max of the shifts along d that bring each command back
/// into [0, hi]; a mixed upper/lower saturation thus gets a compromise.
template <int R>
double desaturation_gain(const RotorVector<R>& d, const RotorVector<R>& a, double hi, double skip) {
  double k_min = 0.0, k_max = 0.0;
  auto note = [&](double k) {
    if (k < k_min) k_min = k;
    if (k > k_max) k_max = k;
  };
  for (int i = 0; i < R; ++i) {
    if (std::abs(d(i)) < skip) continue;  // a weak entry would need a huge gain
    if (a(i) < 0.0) note((0.0 - a(i)) / d(i));
    if (a(i) > hi) note((hi - a(i)) / d(i));
  }
  return k_min + k_max;
}

/// desaturateActuators: full gain, then half of the gain recomputed on the result. Returns
/// whether anything changed.
template <int R>
bool desaturate(RotorVector<R>& a, const RotorVector<R>& d, double hi, double skip, bool increase_only = false) {
  const double g1 = desaturation_gain<R>(d, a, hi, skip);
  if (increase_only && g1 < 0.0) return false;
  a += g1 * d;
  const double g2 = 0.5 * desaturation_gain<R>(d, a, hi, skip);
  a += g2 * d;
  return g1 != 0.0 || g2 != 0.0;
}

/// mixYaw: add yaw, trade yaw against the raised upper bound, then only reduce thrust.
template <int R>
bool mix_yaw(RotorVector<R>& a, const RotorMixer<R>& K, double yaw, double skip) {
  a += K.col(3) * yaw;
  bool changed = desaturate<R>(a, K.col(3), 1.0 + kYawHeadroom, skip);
  changed |= desaturate<R>(a, -K.col(0), 1.0, skip, true);
  return changed;
}

}  // namespace px4_detail

/// PX4's sequential desaturation of K c for airmode `mode`, then the final clip to [0, 1].
/// `c` = [T, r, p, y] normalized; inputs must be finite. `skip` is PX4's threshold below which
/// a mixer entry is not used to desaturate (FLT_EPSILON; 0.2 in current PX4, see above).
template <int R>
Px4Allocation<R> px4_sequential_desaturation(const RotorMixer<R>& K, const Eigen::Vector4d& c, Px4Airmode mode,
                                             double skip = kPx4FltEpsilon) {
  using namespace px4_detail;
  using V = RotorVector<R>;
  const V plain = K * c;
  // mixAirmodeDisabled / mixAirmodeRP mix yaw last; mixAirmodeRPY mixes everything at once.
  V a = mode == Px4Airmode::roll_pitch_yaw ? plain : V(K.template leftCols<3>() * c.head<3>());
  // Every gain is exactly 0 when both mixes are in range: return the exact product.
  if (in_unit_range<R>(plain) && in_unit_range<R>(a)) return {plain, plain, false};

  const V thrust_down = -K.col(0);  // PX4's THRUST_Z column
  bool changed = false;
  switch (mode) {
    case Px4Airmode::roll_pitch_yaw:  // mixAirmodeRPY
      changed |= desaturate<R>(a, thrust_down, 1.0, skip);
      changed |= desaturate<R>(a, K.col(3), 1.0, skip);
      break;
    case Px4Airmode::roll_pitch:  // mixAirmodeRP
      changed |= desaturate<R>(a, thrust_down, 1.0, skip);
      changed |= mix_yaw<R>(a, K, c(3), skip);
      break;
    default:  // mixAirmodeDisabled: never raise thrust to unsaturate a motor
      changed |= desaturate<R>(a, thrust_down, 1.0, skip, true);
      changed |= desaturate<R>(a, K.col(1), 1.0, skip);
      changed |= desaturate<R>(a, K.col(2), 1.0, skip);
      changed |= mix_yaw<R>(a, K, c(3), skip);
      break;
  }
  const V clipped = a.cwiseMax(0.0).cwiseMin(1.0);  // clipActuatorSetpoint
  return {clipped, a, changed || clipped != a};
}

}  // namespace models
