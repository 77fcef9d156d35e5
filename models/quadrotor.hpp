// models/quadrotor.hpp — a quadrotor (the SLS drone without its load; thesis ch. 3, Table 7.1).
//
// NED frame, n3 down, gravity +g n3. Position p, ZYX Euler angles η = (φ, θ, ψ) with
// R = R3(ψ) R2(θ) R1(φ), velocity v, body rates ω, mass m, inertia J = diag(J1, J2, J3):
//     ṗ = v,   η̇ = W(η)⁻¹ ω,   v̇ = g n3 − (ū/m) R n3,   J ω̇ = −ω × Jω + τ
// State x = [p, η, v, ω] ∈ R¹², input u = [ū, τ] ∈ R⁴ (thrust [N], body torques [N m]), realized
// by the same four rotors and PX4 mixer as the SLS (models/rotors.hpp). Flat output y = [p, ψ]:
// r⟨0⟩ = [2, 2, 2, 2] (p̈ sees ū only, ψ̈ sees τ2, τ3), D⟨0⟩ has rank 2, and the QSFA finds the
// orders [4, 4, 2, 2], which sum to n = 12: full linearization.
// Rotor drag (parameter rotor_drag = d, default 0) adds −(d/m)(I − n nᵀ) v to v̇, n = R n3; it depends
// on the state only, the system stays control affine and the QSFA finds the same orders.
// Energy E = ½ m |v|² + ½ ωᵀJω − m g p3, with dE/dt = −ū (R n3)·v + τ·ω − d |(I − n nᵀ) v|².
#pragma once

#include "models/attitude.hpp"
#include "models/model_base.hpp"

#include <cmath>
#include <string>
#include <string_view>

namespace models {

/// The rigid drone, named by `Frame` (Frame::name): the quadrotor here, the hexacopter (its
/// dynamics with six rotors, models/hexacopter.hpp). How many rotors realize u is the registry
/// trait's business (rotors()), not the dynamics'.
template <typename Frame>
struct RigidDrone {
  static constexpr int n = 12;
  static constexpr int m = 4;
  static constexpr const char* name = Frame::name;

  // Table 7.1 drone values (3DR Iris).
  double mass = 1.6;                       ///< [kg]
  double J1 = 0.03, J2 = 0.03, J3 = 0.05;  ///< principal inertia [kg m²]
  double g = 9.81;                         ///< [m/s²]
  /// d [kg/s]: isotropic rotor drag F = −d (I − n nᵀ) v, n = R n3 (Faessler, Franchi & Scaramuzza,
  /// RA-L 2018, d_x = d_y = d, d_z = 0), air at rest; 0: none.
  double rotor_drag = 0.0;

  static constexpr std::array<ParamSpec, 6> param_specs{{
      {"mass", "mass", "kg", 0.0, 1e4},
      {"J1", "inertia about body x", "kg m^2", 0.0, 1e4},
      {"J2", "inertia about body y", "kg m^2", 0.0, 1e4},
      {"J3", "inertia about body z", "kg m^2", 0.0, 1e4},
      {"g", "gravity", "m/s^2", 0.0, 1e3},
      {"rotor_drag", "rotor drag d (force -d (I - n n^T) v)", "kg/s", 0.0, 100.0, true},
  }};
  void validate() const { check_params(name, param_specs, params()); }
  ParamList params() const {
    return {{"mass", mass}, {"J1", J1}, {"J2", J2}, {"J3", J3}, {"g", g}, {"rotor_drag", rotor_drag}};
  }
  RigidDrone with_param(std::string_view pname, double value) const {
    RigidDrone q = *this;
    double* slot = pname == "mass" ? &q.mass : pname == "J1" ? &q.J1 : pname == "J2" ? &q.J2 : pname == "J3" ? &q.J3
                 : pname == "g"    ? &q.g
                 : pname == "rotor_drag" ? &q.rotor_drag
                                   : nullptr;
    if (!slot)
      throw ParamError("unknown " + std::string(name) + " parameter '" + std::string(pname) +
                       "' (known: mass, J1, J2, J3, g, rotor_drag)");
    *slot = value;
    q.validate();
    return q;
  }

  template <typename T>
  Vec<T, n> f(const Vec<T, n>& x) const {
    const Vec<T, 3> w = x.template segment<3>(9);
    Vec<T, n> dx;
    dx.template segment<3>(0) = x.template segment<3>(6);       // ṗ = v
    dx.template segment<3>(3) = euler_rates(x(3), x(4), w);     // η̇ = W⁻¹ ω
    dx.template segment<3>(6) = Vec<T, 3>(T(0.0), T(0.0), T(g));  // v̇ = g n3 (drift)
    dx(9) = (J2 - J3) * w(1) * w(2) / J1;                        // J ω̇ = −ω × Jω
    dx(10) = (J3 - J1) * w(2) * w(0) / J2;
    dx(11) = (J1 - J2) * w(0) * w(1) / J3;
    if (rotor_drag != 0.0) dx.template segment<3>(6) += rotor_drag_force(x) / mass;
    return dx;
  }

  /// F = −d (I − n nᵀ) v, n = R n3: the rotor drag in still air (part of f(x)).
  template <typename T>
  Vec<T, 3> rotor_drag_force(const Vec<T, n>& x) const {
    const Vec<T, 3> v = x.template segment<3>(6);
    const Vec<T, 3> nz = thrust_axis(x(3), x(4), x(5));
    return -rotor_drag * (v - nz.dot(v) * nz);
  }

  template <typename T>
  Mat<T, n, m> G(const Vec<T, n>& x) const {
    Mat<T, n, m> Gm = Mat<T, n, m>::Constant(T(0.0));
    Gm.template block<3, 1>(6, 0) = thrust_axis(x(3), x(4), x(5)) * T(-1.0 / mass);  // −(ū/m) R n3
    Gm(9, 1) = T(1.0 / J1);  // ω̇ = J⁻¹ τ
    Gm(10, 2) = T(1.0 / J2);
    Gm(11, 3) = T(1.0 / J3);
    return Gm;
  }

  /// ẋ caused by an external force F on the drone (NED, N): v̇ = F/m (verify disturbances).
  Vec<double, n> external_force_rate(const Vec<double, n>&, const Vec<double, 3>& F) const {
    Vec<double, n> dx = Vec<double, n>::Zero();
    dx.template segment<3>(6) = F / mass;
    return dx;
  }

  /// y = [p, ψ].
  template <typename T>
  Vec<T, m> h(const Vec<T, n>& x) const {
    Vec<T, m> y;
    y << x(0), x(1), x(2), x(5);
    return y;
  }

  template <typename T>
  T energy(const Vec<T, n>& x) const {
    const Vec<T, 3> v = x.template segment<3>(6), w = x.template segment<3>(9);
    return 0.5 * mass * v.squaredNorm() + 0.5 * (J1 * w(0) * w(0) + J2 * w(1) * w(1) + J3 * w(2) * w(2)) -
           mass * g * x(2);
  }

  /// Hover at rest, level: where the QSFA picks its elimination.
  Vec<double, n> nominal_state() const { return Vec<double, n>::Zero(); }

  static constexpr std::array<ChartBound, 1> chart_bounds{{{1e-9, "cos θ = 0 (pitch ±90°): Euler-angle chart singular"}}};
  template <typename T>
  std::array<T, 1> chart_values(const Vec<T, n>& x) const {
    using std::cos;
    return {cos(x(4))};
  }
  std::optional<std::string> chart_violation(const Vec<double, n>& x) const { return chart_violation_of(*this, x); }
};

struct QuadrotorFrame {
  static constexpr const char* name = "quadrotor";
};
using Quadrotor = RigidDrone<QuadrotorFrame>;

}  // namespace models
