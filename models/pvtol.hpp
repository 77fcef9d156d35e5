// models/pvtol.hpp — the planar vertical take-off and landing aircraft with coupling
// (Hauser, Sastry & Meyer 1992; Martin, Devasia & Paden 1996), normalized (unit mass and inertia):
//
//     ẍ = −u1 sin θ + ε u2 cos θ,   z̈ = u1 cos θ + ε u2 sin θ − g,   θ̈ = u2
//
// x horizontal, z up (gravity −g along z), θ the roll angle; u1 the specific thrust [m/s²], u2 the
// angular acceleration [rad/s²], ε [m] the coupling of the rolling moment into the lateral force.
// State x = [x, z, θ, ẋ, ż, θ̇], input u = [u1, u2]. Flat output: the centre of oscillation
//     y = (x − ε sin θ, z + ε cos θ),
// for which the u2 terms cancel in the second derivative:
//     ÿ = (u1 − ε θ̇²) (−sin θ, cos θ) − g e_z.
// So r⟨0⟩ = [2, 2] and D⟨0⟩ = (−sin θ, cos θ)ᵀ [1, 0] has rank 1. At hover the QSFA takes y2
// (z) as the independent row with pivot u1 (D̃ = cos θ); the dependent y1 obeys
// ÿ1 = −(ÿ2 + g) tan θ and first sees u2 at order 4, with coefficient −(ÿ2 + g)/cos² θ: the
// orders are [4, 2], summing to n = 6 (full linearization). Singular: u1 − ε θ̇² = 0 (equivalently
// ÿ2 + g = 0, the output in free fall) and the pivot's chart cos θ = 0 (registry/pvtol.hpp).
// Energy (unit mass and inertia): E = ½(ẋ² + ż² + θ̇²) + g z, dE/dt = u1 (ż cos θ − ẋ sin θ) +
// u2 (θ̇ + ε (ẋ cos θ + ż sin θ)).
#pragma once

#include "core/jet.hpp"
#include "models/model_base.hpp"

#include <cmath>
#include <string>
#include <string_view>

namespace models {

struct Pvtol {
  static constexpr int n = 6;
  static constexpr int m = 2;
  static constexpr const char* name = "pvtol";

  double eps = 0.1;  ///< coupling ε [m] (≥ 0; 0: the uncoupled PVTOL, flat output the centre of mass)
  double g = 9.81;   ///< gravity [m/s²]

  static constexpr std::array<ParamSpec, 2> param_specs{{
      {"eps", "coupling between roll and lateral force", "m", 0.0, 1e3, true},
      {"g", "gravity", "m/s^2", 0.0, 1e3},
  }};
  void validate() const { check_params("pvtol", param_specs, params()); }
  ParamList params() const { return {{"eps", eps}, {"g", g}}; }
  Pvtol with_param(std::string_view pname, double value) const {
    Pvtol p = *this;
    double* slot = pname == "eps" ? &p.eps : pname == "g" ? &p.g : nullptr;
    if (!slot) throw ParamError("unknown pvtol parameter '" + std::string(pname) + "' (known: eps, g)");
    *slot = value;
    p.validate();
    return p;
  }

  template <typename T>
  Vec<T, n> f(const Vec<T, n>& x) const {
    Vec<T, n> dx;
    dx << x(3), x(4), x(5), T(0.0), T(-g), T(0.0);
    return dx;
  }

  template <typename T>
  Mat<T, n, m> G(const Vec<T, n>& x) const {
    using core::sincos;
    T s, c;
    sincos(x(2), &s, &c);
    Mat<T, n, m> Gm = Mat<T, n, m>::Constant(T(0.0));
    Gm(3, 0) = -s;       // ẍ = −u1 sin θ + ε u2 cos θ
    Gm(3, 1) = eps * c;
    Gm(4, 0) = c;        // z̈ = u1 cos θ + ε u2 sin θ − g
    Gm(4, 1) = eps * s;
    Gm(5, 1) = T(1.0);   // θ̈ = u2
    return Gm;
  }

  /// y = (x − ε sin θ, z + ε cos θ), the centre of oscillation.
  template <typename T>
  Vec<T, m> h(const Vec<T, n>& x) const {
    using core::sincos;
    T s, c;
    sincos(x(2), &s, &c);
    Vec<T, m> y;
    y << x(0) - eps * s, x(1) + eps * c;
    return y;
  }

  template <typename T>
  T energy(const Vec<T, n>& x) const {
    return 0.5 * (x(3) * x(3) + x(4) * x(4) + x(5) * x(5)) + g * x(1);
  }

  /// Hover at rest, level.
  Vec<double, n> nominal_state() const { return Vec<double, n>::Zero(); }

  /// The angle θ is global; the model has no chart boundary (the QSF's pivot does: cos θ = 0).
  static constexpr std::array<ChartBound, 0> chart_bounds{{}};
  template <typename T>
  std::array<T, 0> chart_values(const Vec<T, n>& x) const {
    (void)x;
    return {};
  }
  std::optional<std::string> chart_violation(const Vec<double, n>& x) const { return chart_violation_of(*this, x); }
};

}  // namespace models
