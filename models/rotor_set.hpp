// models/rotor_set.hpp — a multirotor's R rotors as PX4 drives them: the mixer K (R × 4), the
// scaling S from the controller's wrench u = [ū, τ] to PX4's normalized control c = diag(1/S) u,
// and the wrench W Ω̃² that rotor commands Ω̃² produce (in the controller's units).
//
// Plain mixing gives the commands Ω̃² = K diag(1/S) u, each of which must lie in [0, 1] (the
// fraction of a rotor's full thrust; PX4 without a thrust curve). Two sources of a rotor set:
//
//  - printed numbers: the thesis's Iris mixer K_P and scaling S (rotors.hpp, ch. 7), with
//    W = diag(S) K_P⁻¹ — RotorSet<4>::from_mixer;
//  - a rotor geometry, as PX4's control allocator builds the mixer (px4_rotor_set): each rotor
//    at (x_i, y_i) in the FRD body frame with thrust axis −z_b and moment ratio km_i (PX4's
//    CA_ROTORi_PX/PY/KM; km > 0 for a counter-clockwise rotor) has the effectiveness column
//        f_max [1, −y_i, x_i, km_i]ᵀ           (ActuatorEffectivenessRotors::computeEffectivenessMatrix:
//                                               thrust ct a, moment ct p × a − ct km a, a = −z_b)
//    with f_max its full thrust [N]; K is the pseudo-inverse of that effectiveness B (matrix::geninv)
//    normalized as ControlAllocationPseudoInverse::updateControlAllocationMatrixScale does: roll
//    and pitch columns by √(max(|k_roll|², |k_pitch|²) / (R/2)), yaw by its largest entry, thrust
//    by the mean of |k_thrust|; then entries below 1e-3 are set to 0. The scales are PX4's
//    normalization of torque and thrust, so S = 1/scale, and W = B (the physical wrench).
//    Applied to the Iris geometry this reproduces the thesis's printed K_P and S to their
//    4 digits (tests/rotor_set_test.cpp).
//
// Simplified: rotors are coplanar with vertical axes (no tilt, PX4's CA_ROTORi_AX/AY/AZ = 0, 0, −1),
// no thrust curve, no trims; double instead of float.
#pragma once

#include "models/px4_allocation.hpp"

#include <Eigen/Core>
#include <Eigen/LU>
#include <Eigen/QR>

#include <cmath>

namespace models {

template <int R>
struct RotorSet {
  static_assert(R >= 4, "a multirotor controlling thrust and three torques needs at least four rotors");
  static constexpr int count = R;
  using Commands = RotorVector<R>;

  RotorMixer<R> K;                     ///< PX4 mixer: Ω̃² = K c, columns [thrust, roll, pitch, yaw]
  Eigen::Vector4d S;                   ///< c = diag(1/S) [ū, τ]
  Eigen::Matrix<double, 4, R> W;       ///< [ū, τ] = W Ω̃²: the wrench commands produce
  Eigen::Matrix<double, 2, R> positions = Eigen::Matrix<double, 2, R>::Zero();  ///< (x, y) FRD [m]
  Commands km = Commands::Zero();      ///< moment ratio per rotor (> 0: counter-clockwise)

  /// The normalized control c = diag(1/S) u that PX4 receives.
  Eigen::Vector4d normalized(const Eigen::Vector4d& u) const { return u.cwiseQuotient(S); }
  /// Plain mixing: Ω̃² = K diag(1/S) u (3.18); each must lie in [0, 1].
  Commands commands(const Eigen::Vector4d& u) const { return K * normalized(u); }
  /// The wrench [ū, τ] commands c produce (3.17)–(3.19).
  Eigen::Vector4d delivered(const Commands& c) const { return W * c; }

  /// A rotor set from a printed mixer and scaling (the thesis's Iris): W = diag(S) K⁻¹.
  static RotorSet from_mixer(const RotorMixer<R>& K, const Eigen::Vector4d& S)
    requires(R == 4)
  {
    RotorSet r{K, S, S.asDiagonal() * K.inverse()};
    return r;
  }
};

/// The rotor set PX4's control allocator builds for coplanar rotors at `positions` (FRD, m) with
/// moment ratios `km` and full thrust `f_max` [N] each (see the header comment).
template <int R>
RotorSet<R> px4_rotor_set(const Eigen::Matrix<double, 2, R>& positions, const RotorVector<R>& km, double f_max) {
  Eigen::Matrix<double, 4, R> B;
  for (int i = 0; i < R; ++i) B.col(i) << 1.0, -positions(1, i), positions(0, i), km(i);
  B *= f_max;
  const RotorMixer<R> mix = B.completeOrthogonalDecomposition().pseudoInverse();  // matrix::geninv
  const double roll_pitch = std::sqrt(std::max(mix.col(1).squaredNorm(), mix.col(2).squaredNorm()) / (R / 2.0));
  const Eigen::Vector4d scale(mix.col(0).cwiseAbs().mean(), roll_pitch, roll_pitch, mix.col(3).maxCoeff());
  RotorSet<R> r;
  r.K = mix * scale.cwiseInverse().asDiagonal();
  r.K = (r.K.array().abs() < 1e-3).select(0.0, r.K);  // normalizeControlAllocationMatrix
  r.S = scale.cwiseInverse();
  r.W = B;
  r.positions = positions;
  r.km = km;
  return r;
}

}  // namespace models
