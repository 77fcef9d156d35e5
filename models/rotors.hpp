// models/rotors.hpp — from controller output [ū, τ] to rotor speeds and back (thesis §3.3, ch. 7).
//
// The QSF controller of the slung-load system outputs a total thrust ū [N] and a body torque
// τ = [τ1, τ2, τ3] [N m]. A quadrotor realizes them through four squared rotor speeds. This
// header holds that mapping with the thesis numbers, so that input realizability (does the
// commanded [ū, τ] fit the rotors' range?) can be checked rather than assumed: at hover the SLS
// needs ū = (m_Q + m_L + m_C) g ≈ 17.76 N of the 20 N full-throttle thrust (docs/MODEL-NOTES.md).
//
// ---- Rotor geometry and signs (3.17), (7.1) ---------------------------------------------------
// Body frame FRD (x forward, y right, z down; the body frame of the NED model in sls.hpp). Each
// rotor i produces a thrust f_i = C_T Ω_i² along −z_b and a reaction (drag) torque C_M f_i about
// ±z_b. A thrust −f_i e_z at r_i = (x_i, y_i, 0) has moment r_i × (−f_i e_z) = (−y_i f_i, x_i f_i, 0),
// so the roll row of the mixing matrix holds −y_i and the pitch row holds x_i. Reading these off
// (3.17), with ℓ = [ℓ1, ℓ2, ℓ3, ℓ4]:
//
//     [ū ]        [  1     1     1     1  ] [Ω1²]        rotor 1: front right  (x, y) = ( ℓ2,  ℓ1)
//     [τ1]  = C_T [ −ℓ1    ℓ3    ℓ1   −ℓ3 ] [Ω2²]        rotor 2: rear  left   (x, y) = (−ℓ4, −ℓ3)
//     [τ2]        [  ℓ2   −ℓ4    ℓ2   −ℓ4 ] [Ω3²]        rotor 3: front left   (x, y) = ( ℓ2, −ℓ1)
//     [τ3]        [  C_M   C_M  −C_M  −C_M] [Ω4²]        rotor 4: rear  right  (x, y) = (−ℓ4,  ℓ3)
//                   M(ℓ, C_M)                                                          (3.17)
//
// i.e. ℓ1, ℓ3 are the lateral offsets of the front and rear rotor pairs and ℓ2, ℓ4 their
// longitudinal offsets. This is PX4's "quad x" numbering of the 3DR Iris (whose frame is
// slightly wider at the front: ℓ = [0.22, 0.13, 0.2, 0.13] m, (7.1)). Rotors 1 and 2 spin
// counter-clockwise seen from above; their reaction torque on the body is clockwise seen from
// above, i.e. positive about z_b (down): +C_M. Rotors 3 and 4 spin clockwise: −C_M.
//
// ---- PX4 and Gazebo chain (3.18), (3.19), ch. 7 ----------------------------------------------
// PX4 takes a normalized thrust ũ ∈ [0, 1] and torque τ̃ ∈ [−1, 1]; the thesis scales the
// controller output as [ũ, τ̃] = diag(1/S) [ū, τ], S = [20, 1.8383, 1.8383, 0.9546]. The PX4
// mixer K_P then gives normalized squared rotor-speed commands
//     Ω̃² = K_P diag(1/S) [ū, τ]                 (each must lie in [0, 1], else PX4 saturates)
// and Gazebo spins rotor i at Ω_i = C_Ω Ω̃_i (3.18), C_Ω = 1000 rad/s. Altogether (3.19)
//     [ū_G, τ_G] = C_T C_Ω² M(ℓ, C_M) K_P diag(1/S) [ū, τ],
// and S was chosen so that C_T C_Ω² M K_P diag(1/S) ≈ I: the Gazebo wrench equals the commanded
// one as long as no rotor saturates. The printed 4-digit K_P and S make this hold to ≈1e−4
// (the largest deviation, 8.7e−5, is the pitch entry; tests/rotors_test.cpp).
#pragma once

#include "models/model_base.hpp"

#include <Eigen/Core>
#include <Eigen/LU>

#include <cmath>
#include <optional>
#include <sstream>
#include <string>

namespace models {

/// Result of checking normalized rotor commands Ω̃² against PX4's range [0, 1].
struct RotorSaturation {
  bool within_range = true;  ///< all four commands in [0, 1]
  /// Signed distance of each command outside [0, 1]: c − 1 above, c (< 0) below, 0 inside.
  Eigen::Vector4d excess = Eigen::Vector4d::Zero();
  /// 0-based index of the rotor furthest outside the range (rotor `worst_rotor + 1` in the
  /// thesis numbering), −1 when all are within range. Ties go to the lowest index.
  int worst_rotor = -1;
  double worst_excess = 0.0;  ///< excess(worst_rotor): > 0 above 1, < 0 below 0; 0 if none

  std::string describe() const {
    if (within_range) return "all rotor commands within [0, 1]";
    std::ostringstream os;
    os << "rotor " << worst_rotor + 1 << " (thesis numbering) "
       << (worst_excess > 0 ? "above 1 by " : "below 0 by ") << std::abs(worst_excess);
    return os.str();
  }
};

/// Rotor and PX4-mixer parameters of the 3DR Iris as used in the thesis (ch. 7), and the maps
/// between controller output u = [ū, τ1, τ2, τ3], rotor speeds Ω and PX4 commands Ω̃².
struct RotorConfig {
  /// ℓ = [ℓ1, ℓ2, ℓ3, ℓ4] [m]: front lateral, front longitudinal, rear lateral, rear
  /// longitudinal rotor offsets (see the geometry above), (7.1).
  Eigen::Vector4d arm{0.22, 0.13, 0.2, 0.13};
  double C_T = 5e-6;        ///< rotor thrust constant [N s²]: f_i = C_T Ω_i²
  double C_M = 0.05;        ///< torque constant [m]: reaction torque C_M f_i
  double C_Omega = 1000.0;  ///< Ω_i = C_Ω Ω̃_i [rad/s] (3.18)
  /// PX4 mixer K_P: Ω̃² = K_P [ũ, τ̃] (ch. 7, as printed to 4 digits).
  Eigen::Matrix4d K_P = px4_iris_mixer();
  /// Scaling [ũ, τ̃] = [ū/S1, τ1/S2, τ2/S3, τ3/S4] (ch. 7).
  Eigen::Vector4d S{20.0, 1.8383, 1.8383, 0.9546};

  static Eigen::Matrix4d px4_iris_mixer() {
    Eigen::Matrix4d k;
    k << 1, -0.4377, 0.7071, 0.9091,  //
        1, 0.4377, -0.7071, 1,        //
        1, 0.4377, 0.7071, -0.9091,   //
        1, -0.4377, -0.7071, -1;
    return k;
  }

  /// Throws ParamError (naming the parameter) for non-positive or non-finite constants and for
  /// a singular mixing matrix; default parameters are valid.
  void validate() const {
    auto positive = [](const std::string& pname, double v) {
      if (!(v > 0.0) || !std::isfinite(v))
        throw ParamError("rotor parameter " + pname + " must be positive and finite, got " + std::to_string(v));
    };
    for (int i = 0; i < 4; ++i) positive("arm[" + std::to_string(i) + "]", arm(i));
    positive("C_T", C_T);
    positive("C_M", C_M);
    positive("C_Omega", C_Omega);
    for (int i = 0; i < 4; ++i) positive("S[" + std::to_string(i) + "]", S(i));
    if (!K_P.allFinite()) throw ParamError("rotor parameter K_P must be finite");
  }

  // ---- geometry ------------------------------------------------------------------------
  /// Rotor positions (x_i, y_i) in the FRD body frame, columns 0..3 = rotors 1..4.
  Eigen::Matrix<double, 2, 4> rotor_positions() const {
    Eigen::Matrix<double, 2, 4> r;
    r << arm(1), -arm(3), arm(1), -arm(3),  //
        arm(0), -arm(2), -arm(0), arm(2);
    return r;
  }
  /// +1 for rotors whose reaction torque is positive about z_b (counter-clockwise seen from
  /// above: rotors 1, 2), −1 otherwise.
  static Eigen::Vector4d yaw_sign() { return Eigen::Vector4d(1, 1, -1, -1); }

  /// M(ℓ, C_M) of (3.17): maps rotor thrusts f_i (= C_T Ω_i²) to [ū, τ].
  Eigen::Matrix4d mixing_matrix() const {
    Eigen::Matrix4d M;
    M << 1, 1, 1, 1,                        //
        -arm(0), arm(2), arm(0), -arm(2),   //
        arm(1), -arm(3), arm(1), -arm(3),   //
        C_M, C_M, -C_M, -C_M;
    return M;
  }

  // ---- physical rotor model: rotor speeds <-> wrench (3.17) -------------------------------
  /// [ū, τ] = C_T M Ω² from squared rotor speeds Ω² [rad²/s²].
  Eigen::Vector4d wrench_from_squared_speeds(const Eigen::Vector4d& omega_sq) const {
    return C_T * (mixing_matrix() * omega_sq);
  }
  /// [ū, τ] from rotor speeds Ω [rad/s] (sign of Ω irrelevant: thrust ∝ Ω²).
  Eigen::Vector4d wrench_from_speeds(const Eigen::Vector4d& omega) const {
    return wrench_from_squared_speeds(omega.cwiseAbs2());
  }
  /// Inverse of (3.17): the squared rotor speeds that produce u = [ū, τ]. A negative entry
  /// means u is not realizable by any rotor speeds (a rotor would have to push down).
  Eigen::Vector4d squared_speeds_for_wrench(const Eigen::Vector4d& u) const {
    return mixing_matrix().partialPivLu().solve(u) / C_T;
  }
  /// Rotor speeds Ω ≥ 0 for u, or nullopt when some squared speed would be negative.
  std::optional<Eigen::Vector4d> speeds_for_wrench(const Eigen::Vector4d& u) const {
    const Eigen::Vector4d sq = squared_speeds_for_wrench(u);
    if ((sq.array() < 0.0).any()) return std::nullopt;
    return Eigen::Vector4d(sq.cwiseSqrt());
  }

  // ---- PX4 / Gazebo chain (3.18), (3.19) --------------------------------------------------
  /// [ũ, τ̃] = diag(1/S) [ū, τ]: what the thesis sends to PX4.
  Eigen::Vector4d normalized_inputs(const Eigen::Vector4d& u) const { return u.cwiseQuotient(S); }
  /// Normalized squared rotor-speed commands Ω̃² = K_P diag(1/S) [ū, τ]; PX4 needs each in [0, 1].
  Eigen::Vector4d px4_commands(const Eigen::Vector4d& u) const { return K_P * normalized_inputs(u); }
  /// Rotor speeds Gazebo applies for commands Ω̃² (3.18): Ω_i = C_Ω √Ω̃²_i, after PX4's clipping
  /// of each command to [0, 1].
  Eigen::Vector4d gazebo_speeds(const Eigen::Vector4d& commands) const {
    return C_Omega * commands.cwiseMax(0.0).cwiseMin(1.0).cwiseSqrt();
  }
  /// The linear end-to-end map of (3.19): C_T C_Ω² M(ℓ, C_M) K_P diag(1/S) (≈ I by design of S).
  Eigen::Matrix4d end_to_end_matrix() const {
    return C_T * C_Omega * C_Omega * mixing_matrix() * K_P * S.cwiseInverse().asDiagonal();
  }
  /// [ū_G, τ_G] actually produced in Gazebo for controller output u, including saturation of
  /// the rotor commands (equals end_to_end_matrix() u when nothing saturates).
  Eigen::Vector4d applied_wrench(const Eigen::Vector4d& u) const {
    return wrench_from_speeds(gazebo_speeds(px4_commands(u)));
  }

  /// Checks commands Ω̃² against [0, 1]: whether all fit, which rotor is worst, by how much.
  static RotorSaturation saturation(const Eigen::Vector4d& commands) {
    RotorSaturation s;
    for (int i = 0; i < 4; ++i) {
      const double c = commands(i);
      s.excess(i) = c > 1.0 ? c - 1.0 : (c < 0.0 ? c : 0.0);
      if (!(c >= 0.0 && c <= 1.0)) s.within_range = false;  // NaN counts as out of range
    }
    if (!s.within_range) {
      int worst = 0;
      for (int i = 1; i < 4; ++i)
        if (std::abs(s.excess(i)) > std::abs(s.excess(worst))) worst = i;
      for (int i = 0; i < 4; ++i)  // a NaN command is the worst of all
        if (std::isnan(commands(i))) {
          s.excess(i) = commands(i);
          worst = i;
          break;
        }
      s.worst_rotor = worst;
      s.worst_excess = s.excess(worst);
    }
    return s;
  }
  /// Saturation check of the PX4 commands for controller output u.
  RotorSaturation saturation_for(const Eigen::Vector4d& u) const { return saturation(px4_commands(u)); }
};

}  // namespace models
