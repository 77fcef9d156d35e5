// models/sls_pm.hpp — the reduced slung-load model flown on PX4 (point masses, force input): a
// drone of mass m_Q at p_Q and a load of mass m_L at p_L = p_Q + L q on a rigid massless rod of
// length L, the thrust *force vector* F ∈ R³ on the drone as the input (the attitude loop assumed
// fast), NED (z down, gravity +g e3). Rod direction from the drone to the load
//     q = [sin β, −sin α cos β, cos α cos β]        (models/sls.hpp's pendulum angles)
// State x = [p_Q (3), α, β, v_Q (3), α̇, β̇] ∈ R¹⁰, input u = F [N], flat output y = p_L.
//
// Derivation (docs/models.md, "sls_pm"). Newton for both masses with the rod tension T along q,
//     m_L p̈_L = m_L g e3 − T q,     m_Q p̈_Q = F + m_Q g e3 + T q,     p̈_L = p̈_Q + L q̈.
// With q_α ⊥ q_β ⊥ q, |q_α| = cos β, |q_β| = 1 and q·q̈ = −|q̇|², |q̇|² = cos²β α̇² + β̇²:
//   along q:      T = m_L (g q3 − q·p̈_Q + L |q̇|²)
//   drone:        (m_Q I + m_L q qᵀ) p̈_Q = F + m_Q g e3 + m_L (g q3 + L |q̇|²) q, inverted by
//                 Sherman–Morrison (|q| = 1), μ = m_L / (m_Q + m_L):
//                     p̈_Q = g e3 + (I − μ q qᵀ) F / m_Q + μ L |q̇|² q
//   tangential:   L diag(cos²β, 1) [α̈, β̈]ᵀ = −[q_α, q_β]ᵀ F / m_Q − L [q_α, q_β]ᵀ q̈_drift,
//                 q_α·q̈_drift = −2 α̇ β̇ sin β cos β,  q_β·q̈_drift = α̇² sin β cos β:
//                     α̈ = −q_α·F / (m_Q L cos²β) + 2 α̇ β̇ tan β,   β̈ = −q_β·F / (m_Q L) − α̇² sin β cos β.
// The output: p̈_L = g e3 − (T/m_L) q with T = (m_L/(m_Q + m_L)) (−q·F + m_Q L |q̇|²), so
// ∂p̈_L/∂F = q qᵀ/(m_Q + m_L): r⟨0⟩ = [2, 2, 2] and D⟨0⟩ has rank 1 (only the tension acts on the
// load). The QSFA takes p_L3 as the independent row (pivot F3, D̃ = q3²/(m_Q + m_L)) and finds
// the orders [4, 4, 2], summing to n = 10: full linearization. Singular: the load in free fall,
// T = 0 ⇔ g − p̈_L3 = T q3/m_L = 0; the rod horizontal, q3 = cos α cos β = 0 (the pivot); the
// angle chart cos β = 0 (registry/sls_pm.hpp). Energy E = ½ m_Q |v_Q|² + ½ m_L |v_L|² −
// g (m_Q p_Q3 + m_L p_L3), v_L = v_Q + L q̇, dE/dt = F·v_Q (the rod does no work).
#pragma once

#include "core/jet.hpp"
#include "models/model_base.hpp"

#include <cmath>
#include <optional>
#include <string>
#include <string_view>

namespace models {

struct SlungLoadPointMass {
  static constexpr int n = 10;
  static constexpr int m = 3;
  static constexpr const char* name = "sls_pm";

  // The values a lab flew on PX4.
  double m_Q = 1.5;  ///< drone mass [kg]
  double m_L = 0.2;  ///< load mass [kg]
  double L = 1.0;    ///< rod length [m]
  double g = 9.8;    ///< gravity [m/s²]

  static constexpr std::array<ParamSpec, 4> param_specs{{
      {"m_Q", "drone mass", "kg", 0.0, 1e4},
      {"m_L", "load mass", "kg", 0.0, 1e4},
      {"L", "rod length", "m", 0.0, 1e3},
      {"g", "gravity", "m/s^2", 0.0, 1e3},
  }};
  void validate() const { check_params("sls_pm", param_specs, params()); }
  ParamList params() const { return {{"m_Q", m_Q}, {"m_L", m_L}, {"L", L}, {"g", g}}; }
  SlungLoadPointMass with_param(std::string_view pname, double value) const {
    SlungLoadPointMass p = *this;
    double* slot = pname == "m_Q" ? &p.m_Q : pname == "m_L" ? &p.m_L : pname == "L" ? &p.L : pname == "g" ? &p.g : nullptr;
    if (!slot) throw ParamError("unknown sls_pm parameter '" + std::string(pname) + "' (known: m_Q, m_L, L, g)");
    *slot = value;
    p.validate();
    return p;
  }

  /// q and its tangent basis q_α = ∂q/∂α, q_β = ∂q/∂β.
  template <typename T>
  struct Rod {
    Vec<T, 3> q, q_a, q_b;
    T sb, cb;
  };
  template <typename T>
  static Rod<T> rod(const T& alpha, const T& beta) {
    using core::sincos;
    T sa, ca;
    Rod<T> r;
    sincos(alpha, &sa, &ca);
    sincos(beta, &r.sb, &r.cb);
    r.q << r.sb, -sa * r.cb, ca * r.cb;
    r.q_a << T(0.0), -ca * r.cb, -sa * r.cb;
    r.q_b << r.cb, sa * r.sb, -ca * r.sb;
    return r;
  }

  double mu() const { return m_L / (m_Q + m_L); }

  template <typename T>
  Vec<T, n> f(const Vec<T, n>& x) const {
    const Rod<T> r = rod(x(3), x(4));
    const T ad = x(8), bd = x(9);
    const T qdot2 = r.cb * r.cb * ad * ad + bd * bd;  // |q̇|²
    Vec<T, n> dx;
    dx.template segment<3>(0) = x.template segment<3>(5);
    dx(3) = ad, dx(4) = bd;
    dx.template segment<3>(5) = r.q * (mu() * L * qdot2);  // + g e3 below
    dx(7) += T(g);
    dx(8) = T(2.0) * ad * bd * r.sb / r.cb;  // 2 α̇ β̇ tan β
    dx(9) = -ad * ad * r.sb * r.cb;
    return dx;
  }

  template <typename T>
  Mat<T, n, m> G(const Vec<T, n>& x) const {
    const Rod<T> r = rod(x(3), x(4));
    Mat<T, n, m> Gm = Mat<T, n, m>::Constant(T(0.0));
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) Gm(5 + i, j) = (T(i == j ? 1.0 : 0.0) - mu() * r.q(i) * r.q(j)) / m_Q;  // (I − μ q qᵀ)/m_Q
    for (int j = 0; j < 3; ++j) {
      Gm(8, j) = -r.q_a(j) / (m_Q * L * r.cb * r.cb);
      Gm(9, j) = -r.q_b(j) / (m_Q * L);
    }
    return Gm;
  }

  /// ẋ = f(x) + G(x) F in one pass (models::rhs uses it): the formulas of f and G above with G·F
  /// through three projections, q·F, q_β·F and c₂ = −q_α·F / cos β, instead of the 3 × 3 product
  /// (I − μ q qᵀ) F — half the jet products in the QSF's Taylor flows (the exported QSF's speed).
  ///   p̈_Q = g e3 + F/m_Q + μ (L |q̇|² − q·F/m_Q) q,
  ///   α̈ = (c₂/(m_Q L) + 2 α̇ β̇ sin β) / cos β,   β̈ = −q_β·F/(m_Q L) − α̇² sin β cos β.
  template <typename T>
  Vec<T, n> rhs(const Vec<T, n>& x, const Vec<T, m>& F) const {
    using core::sincos;
    T sa, ca, sb, cb;
    sincos(x(3), &sa, &ca);
    sincos(x(4), &sb, &cb);
    const T ad = x(8), bd = x(9);
    const T c1 = ca * F(2) - sa * F(1);  // so that q·F = sin β F1 + cos β c₁, q_β·F = cos β F1 − sin β c₁
    const T c2 = ca * F(1) + sa * F(2);
    const T qF = sb * F(0) + cb * c1;
    const T qbF = cb * F(0) - sb * c1;
    const T ad2 = ad * ad;
    const T s = (cb * cb * ad2 + bd * bd) * (mu() * L) - qF * (mu() / m_Q);
    const T scb = s * cb;
    const double inv_mQ = 1.0 / m_Q, inv_mQL = 1.0 / (m_Q * L);
    Vec<T, n> dx;
    dx.template segment<3>(0) = x.template segment<3>(5);
    dx(3) = ad, dx(4) = bd;
    dx(5) = F(0) * inv_mQ + s * sb;
    dx(6) = F(1) * inv_mQ - sa * scb;
    dx(7) = F(2) * inv_mQ + ca * scb + T(g);
    dx(8) = (c2 * inv_mQL + T(2.0) * ad * bd * sb) / cb;
    dx(9) = -(qbF * inv_mQL) - ad2 * sb * cb;
    return dx;
  }

  /// y = p_L = p_Q + L q.
  template <typename T>
  Vec<T, m> h(const Vec<T, n>& x) const {
    const Rod<T> r = rod(x(3), x(4));
    return x.template segment<3>(0) + r.q * T(L);
  }

  /// v_L = v_Q + L (q_α α̇ + q_β β̇).
  Vec<double, 3> load_velocity(const Vec<double, n>& x) const {
    const Rod<double> r = rod(x(3), x(4));
    return x.segment<3>(5) + L * (r.q_a * x(8) + r.q_b * x(9));
  }

  double energy(const Vec<double, n>& x) const {
    const Vec<double, 3> vL = load_velocity(x);
    return 0.5 * m_Q * x.segment<3>(5).squaredNorm() + 0.5 * m_L * vL.squaredNorm() - g * (m_Q * x(2) + m_L * h(x)(2));
  }

  /// The rod tension T [N] at (x, F): positive while the rod pulls the load up.
  double tension(const Vec<double, n>& x, const Vec<double, m>& F) const {
    const Rod<double> r = rod(x(3), x(4));
    const double qdot2 = r.cb * r.cb * x(8) * x(8) + x(9) * x(9);
    return m_L / (m_Q + m_L) * (-r.q.dot(F) + m_Q * L * qdot2);
  }

  /// Hover at rest, load below the drone.
  Vec<double, n> nominal_state() const { return Vec<double, n>::Zero(); }

  /// The angles are a chart of the sphere that breaks at cos β = 0 (α̈ divides by cos²β).
  static constexpr std::array<ChartBound, 1> chart_bounds{{{1e-9, "cos beta = 0 (rod along the north axis): pendulum-angle chart singular"}}};
  template <typename T>
  std::array<T, 1> chart_values(const Vec<T, n>& x) const {
    using std::cos;
    return {cos(x(4))};
  }
  std::optional<std::string> chart_violation(const Vec<double, n>& x) const { return chart_violation_of(*this, x); }
};

}  // namespace models
