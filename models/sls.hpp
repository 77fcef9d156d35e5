// models/sls.hpp — multirotor slung-load system (thesis ch. 3), derived from first principles.
//
// Setting (docs/MODEL-NOTES.md): NED frame, n3 points down, gravity +g n3. A drone (point mass m_Q at
// p_Q, attitude R = R3(ψ)R2(θ)R1(φ), body rates ω, inertia J = diag(J1,J2,J3)) carries a thin
// rigid rod (mass m_C, length L, inertia m_C L²/12 about its centre) pivoting at its centre of
// mass; a point load m_L sits at the rod's tip:
//     q = [sβ, −sα cβ, cα cβ],   p_L = p_Q + L q,   thrust force −ū R n3 acting at p_Q.
// State (3.16): x = [p_L, α, β, φ, θ, ψ, v_L, γ_α, γ_β, ω] ∈ R¹⁶, input u = [ū, τ] ∈ R⁴.
//
// Derivation (Lagrange with the constraint |q| = 1). With the mass moments about the pivot
//     M = m_Q + m_L + m_C,   S1 = L (m_L + m_C/2),   S2 = L² (m_L + m_C/3),
// the kinetic and potential energies are
//     T = ½ M |ṗ_Q|² + S1 ṗ_Q·q̇ + ½ S2 |q̇|² + ½ ωᵀJω,   V = −g n3·(M p_Q + S1 q),
// and the Euler–Lagrange equations with the external force F = −ū R n3 read
//     M p̈_Q + S1 q̈ = M g n3 + F,      (I − qqᵀ)(S1 p̈_Q + S2 q̈ − S1 g n3) = 0.
// Eliminating p̈_Q: (I − qqᵀ) q̈ = −k_q (I − qqᵀ) F with k_q = S1 / (M S2 − S1²), and
// q·q̈ = −|q̇|² from |q| = 1. Hence, with c_L = L − S1/M = L M0,
//     q̈   = −|q̇|² q − k_q F⊥,                       F⊥ = F − (q·F) q
//     p̈_L = p̈_Q + L q̈ = g n3 + F/M + c_L q̈
//         = g n3 − |q̇|² L M0 q + F/M − c_L k_q F⊥,    M0 = (2m_Q + m_C) / (2M)   (3.16, corrected)
// and the pendulum angles follow from q̈ through the orthogonal tangent basis q_α, q_β
// (|q_α| = cβ, |q_β| = 1): γ̇_α = (q_α·q̈ − q_α·c)/cβ², γ̇_β = q_β·q̈ − q_β·c, where c is the
// velocity-squared part of q̈; the drift part reduces to the printed γ̇_α = 2γ_αγ_β tβ,
// γ̇_β = −γ_α² cβ sβ. The rotation is decoupled: η̇ = W(η)⁻¹ω, J ω̇ = −ω × Jω + τ.
//
// Rotor drag (parameter rotor_drag = d, default 0): the force F_Q = −d (I − n nᵀ) v_Q on the drone,
// n = R n3, enters f(x) through the same generalized forces as any external force on p_Q
// (external_force_rate); it only depends on the state, so the system stays control affine and the
// QSFA finds the same orders (tests/sls_drag_test.cpp). Its power is F_Q·v_Q = −d |(I − n nᵀ) v_Q|².
//
// Outputs: the centre of oscillation P = p_Q + ℓ* q, ℓ* = S2/S1 = L (m_L + m_C/3)/(m_L + m_C/2),
// with ψ (default; (P̈ − g n3) ∥ q exactly, so the QSF fully linearizes), or the load point
// p_L with ψ (flat only when m_C = 0; docs/MODEL-NOTES.md).
#pragma once

#include "models/attitude.hpp"
#include "models/model_base.hpp"
#include "core/jet.hpp"

#include <cmath>
#include <string>
#include <string_view>

namespace models {

enum class SlsOutput { centre, load };

inline const char* to_string(SlsOutput o) { return o == SlsOutput::centre ? "centre" : "load"; }
inline SlsOutput sls_output_from_string(std::string_view s) {
  if (s == "centre" || s == "center") return SlsOutput::centre;
  if (s == "load") return SlsOutput::load;
  throw ParamError("unknown SLS output '" + std::string(s) + "' (known: centre, load)");
}

struct SlungLoad {
  static constexpr int n = 16;
  static constexpr int m = 4;
  static constexpr const char* name = "sls";

  // Table 7.1 defaults.
  double m_Q = 1.6;   ///< drone mass [kg]
  double m_L = 0.16;  ///< load mass [kg]
  double m_C = 0.05;  ///< rod mass [kg] (0 allowed: massless rod)
  double L = 1.0;     ///< rod length [m]
  double J1 = 0.03, J2 = 0.03, J3 = 0.05;  ///< drone principal inertia [kg m²]
  double g = 9.81;    ///< gravity [m/s²]
  /// d [kg/s]: isotropic rotor drag F_Q = −d (I − n nᵀ) v_Q on the drone, n = R n3 (Faessler,
  /// Franchi & Scaramuzza, RA-L 2018, with d_x = d_y = d, d_z = 0), air at rest; 0: none (thesis).
  double rotor_drag = 0.0;
  SlsOutput output = SlsOutput::centre;

  SlungLoad() = default;

  static constexpr std::array<ParamSpec, 9> param_specs{{
      {"m_Q", "drone mass", "kg", 0.0, 1e4},
      {"m_L", "load mass", "kg", 0.0, 1e4},
      {"m_C", "rod mass", "kg", 0.0, 1e4, true},
      {"L", "rod length", "m", 0.0, 1e3},
      {"J1", "drone inertia about body x", "kg m^2", 0.0, 1e4},
      {"J2", "drone inertia about body y", "kg m^2", 0.0, 1e4},
      {"J3", "drone inertia about body z", "kg m^2", 0.0, 1e4},
      {"g", "gravity", "m/s^2", 0.0, 1e3},
      {"rotor_drag", "rotor drag d on the drone (force -d (I - n n^T) v)", "kg/s", 0.0, 100.0, true},
  }};
  void validate() const { check_params("sls", param_specs, params()); }

  ParamList params() const {
    return {{"m_Q", m_Q}, {"m_L", m_L}, {"m_C", m_C}, {"L", L}, {"J1", J1}, {"J2", J2}, {"J3", J3}, {"g", g}, {"rotor_drag", rotor_drag}};
  }
  SlungLoad with_param(std::string_view pname, double value) const {
    SlungLoad s = *this;
    double* slot = pname == "m_Q"   ? &s.m_Q
                   : pname == "m_L" ? &s.m_L
                   : pname == "m_C" ? &s.m_C
                   : pname == "L"   ? &s.L
                   : pname == "J1"  ? &s.J1
                   : pname == "J2"  ? &s.J2
                   : pname == "J3"  ? &s.J3
                   : pname == "g"   ? &s.g
                   : pname == "rotor_drag" ? &s.rotor_drag
                                    : nullptr;
    if (!slot)
      throw ParamError("unknown sls parameter '" + std::string(pname) +
                       "' (known: m_Q, m_L, m_C, L, J1, J2, J3, g, rotor_drag)");
    *slot = value;
    s.validate();
    return s;
  }
  SlungLoad with_output(SlsOutput o) const {
    SlungLoad s = *this;
    s.output = o;
    return s;
  }

  // ---- derived constants -----------------------------------------------------------
  double total_mass() const { return m_Q + m_L + m_C; }
  double S1() const { return L * (m_L + 0.5 * m_C); }
  double S2() const { return L * L * (m_L + m_C / 3.0); }
  /// ℓ* = S2/S1: distance of the centre of oscillation from the pivot (docs/MODEL-NOTES.md).
  double centre_distance() const { return S2() / S1(); }
  /// M0 = (2 m_Q + m_C) / (2 M), the drift factor of v̇_L (docs/MODEL-NOTES.md, corrected (3.16)).
  double M0() const { return (2.0 * m_Q + m_C) / (2.0 * total_mass()); }
  double k_q() const {
    const double M = total_mass();
    return S1() / (M * S2() - S1() * S1());
  }

  // ---- kinematics ------------------------------------------------------------------
  /// Unit rod direction q(α, β) and its partial derivatives.
  template <typename T>
  struct Pendulum {
    Vec<T, 3> q, q_a, q_b;  ///< q, ∂q/∂α, ∂q/∂β
    T sa, ca, sb, cb;
  };
  template <typename T>
  static Pendulum<T> pendulum(const T& alpha, const T& beta) {
    using core::sincos;
    Pendulum<T> P;
    sincos(alpha, &P.sa, &P.ca);
    sincos(beta, &P.sb, &P.cb);
    P.q << P.sb, -P.sa * P.cb, P.ca * P.cb;
    P.q_a << T(0.0), -P.ca * P.cb, -P.sa * P.cb;
    P.q_b << P.cb, P.sa * P.sb, -P.ca * P.sb;
    return P;
  }

  /// Thrust direction R n3 for R = R3(ψ) R2(θ) R1(φ) (models/attitude.hpp).
  template <typename T>
  static Vec<T, 3> thrust_axis(const T& phi, const T& theta, const T& psi) {
    return models::thrust_axis(phi, theta, psi);
  }

  /// q̇ = q_α γ_α + q_β γ_β.
  template <typename T>
  static Vec<T, 3> rod_rate(const Pendulum<T>& P, const T& ga, const T& gb) {
    return P.q_a * ga + P.q_b * gb;
  }

  // ---- control-affine form ẋ = f(x) + G(x) u -----------------------------------------
  // f, G and the fused rhs share the terms below, so every formula is written once.
  template <typename T>
  struct Terms {
    Pendulum<T> P;
    T sf, cf, st, ct;
  };
  template <typename T>
  static Terms<T> terms(const Vec<T, n>& x) {
    using core::sincos;
    Terms<T> k{pendulum(x(3), x(4)), T(), T(), T(), T()};
    sincos(x(5), &k.sf, &k.cf);
    sincos(x(6), &k.st, &k.ct);
    return k;
  }

  /// Drift f(x).
  template <typename T>
  Vec<T, n> drift(const Vec<T, n>& x, const Terms<T>& k) const {
    const Pendulum<T>& P = k.P;
    const T& ga = x(11);
    const T& gb = x(12);
    const Vec<T, 3> w = x.template segment<3>(13);
    Vec<T, n> dx;
    dx.template segment<3>(0) = x.template segment<3>(8);  // ṗ_L = v_L
    dx(3) = ga;                                            // α̇ = γ_α
    dx(4) = gb;                                            // β̇ = γ_β
    // η̇ = W(η)⁻¹ ω for ZYX Euler angles
    const T tt = k.st / k.ct;
    dx(5) = w(0) + k.sf * tt * w(1) + k.cf * tt * w(2);
    dx(6) = k.cf * w(1) - k.sf * w(2);
    dx(7) = (k.sf * w(1) + k.cf * w(2)) / k.ct;
    // v̇_L = g n3 − |q̇|² L M0 q          (3.16), M0 corrected (docs/MODEL-NOTES.md)
    const T qdot2 = ga * ga * P.cb * P.cb + gb * gb;
    dx.template segment<3>(8) = -(qdot2 * (L * M0())) * P.q;
    dx(10) += T(g);
    // γ̇_α = 2 γ_α γ_β tβ,  γ̇_β = −γ_α² cβ sβ   (3.16)
    dx(11) = 2.0 * ga * gb * P.sb / P.cb;
    dx(12) = -ga * ga * P.cb * P.sb;
    // J ω̇ = −ω × Jω  (Euler's equations, torque-free part)
    dx(13) = (J2 - J3) * w(1) * w(2) / J1;
    dx(14) = (J3 - J1) * w(2) * w(0) / J2;
    dx(15) = (J1 - J2) * w(0) * w(1) / J3;
    if (rotor_drag != 0.0) {
      const Vec<T, 3> none = Vec<T, 3>::Constant(T(0.0));
      dx += force_rate<T>(P, rotor_drag_force(x, P), none);
    }
    return dx;
  }

  /// F_Q = −d (I − n nᵀ) v_Q, n = R n3: the rotor drag on the drone in still air (part of f(x)).
  template <typename T>
  Vec<T, 3> rotor_drag_force(const Vec<T, n>& x, const Pendulum<T>& P) const {
    const Vec<T, 3> vQ = x.template segment<3>(8) - L * rod_rate(P, x(11), x(12));
    const Vec<T, 3> nz = thrust_axis(x(5), x(6), x(7));
    return -rotor_drag * (vQ - nz.dot(vQ) * nz);
  }

  /// Response of [v̇_L, γ̇_α, γ̇_β] to one newton of thrust ū (the ū column of G).
  template <typename T>
  struct ThrustColumn {
    Vec<T, 3> vdot;
    T ga_dot, gb_dot;
  };
  template <typename T>
  ThrustColumn<T> thrust_column(const Vec<T, n>& x, const Terms<T>& k) const {
    using core::sincos;
    const Pendulum<T>& P = k.P;
    T sp, cp;
    sincos(x(7), &sp, &cp);
    // F = −R n3 per newton, R = R3(ψ) R2(θ) R1(φ)
    Vec<T, 3> F;
    F << -(cp * k.st * k.cf + sp * k.sf), -(sp * k.st * k.cf - cp * k.sf), -(k.ct * k.cf);
    const Vec<T, 3> Fperp = F - P.q.dot(F) * P.q;
    const Vec<T, 3> qdd = -k_q() * Fperp;  // tangential rod acceleration: (I − qqᵀ) q̈ = −k_q F⊥
    return {F / total_mass() + (L * M0()) * qdd,  // p̈_L = F/M + c_L q̈
            P.q_a.dot(qdd) / (P.cb * P.cb),       // γ̇_α = q_α·q̈ / cβ²
            P.q_b.dot(qdd)};                      // γ̇_β = q_β·q̈
  }

  template <typename T>
  Vec<T, n> f(const Vec<T, n>& x) const {
    return drift(x, terms(x));
  }

  template <typename T>
  Mat<T, n, m> G(const Vec<T, n>& x) const {
    const ThrustColumn<T> c = thrust_column(x, terms(x));
    Mat<T, n, m> Gm = Mat<T, n, m>::Constant(T(0.0));
    Gm.template block<3, 1>(8, 0) = c.vdot;
    Gm(11, 0) = c.ga_dot;
    Gm(12, 0) = c.gb_dot;
    Gm(13, 1) = T(1.0 / J1);  // ω̇ = J⁻¹ τ
    Gm(14, 2) = T(1.0 / J2);
    Gm(15, 3) = T(1.0 / J3);
    return Gm;
  }

  /// f(x) + G(x) u assembled once (the hot path of the QSF evaluator and the simulation).
  template <typename T>
  Vec<T, n> rhs(const Vec<T, n>& x, const Vec<T, m>& u) const {
    const Terms<T> k = terms(x);
    Vec<T, n> dx = drift(x, k);
    const ThrustColumn<T> c = thrust_column(x, k);
    dx.template segment<3>(8) += c.vdot * u(0);
    dx(11) += c.ga_dot * u(0);
    dx(12) += c.gb_dot * u(0);
    dx(13) += u(1) / J1;
    dx(14) += u(2) / J2;
    dx(15) += u(3) / J3;
    return dx;
  }

  /// ẋ caused by external forces F_Q on the drone and F_L on the load (NED, N): wind and drag
  /// (verify disturbances). In the Lagrangian of the header the generalized forces are F = F_Q + F_L
  /// on p_Q and L F_L on q, so (I − qqᵀ) q̈ = k_q ((M L / S1) F_L − F)⊥ and p̈_L = F/M + c_L q̈
  /// (F_L = 0, F_Q = −ū R n3 gives the thrust column). The power it adds is F_Q·v_Q + F_L·v_L.
  Vec<double, n> external_force_rate(const Vec<double, n>& x, const Vec<double, 3>& F_Q,
                                     const Vec<double, 3>& F_L) const {
    return force_rate(pendulum(x(3), x(4)), F_Q, F_L);
  }
  /// The same with the rod's pendulum terms at hand, on any scalar (the drift's rotor drag).
  template <typename T>
  Vec<T, n> force_rate(const Pendulum<T>& P, const Vec<T, 3>& F_Q, const Vec<T, 3>& F_L) const {
    const Vec<T, 3> F = F_Q + F_L;
    const Vec<T, 3> G = (total_mass() * L / S1()) * F_L - F;
    const Vec<T, 3> qdd = k_q() * (G - P.q.dot(G) * P.q);
    Vec<T, n> dx = Vec<T, n>::Constant(T(0.0));
    dx.template segment<3>(8) = F / total_mass() + (L * M0()) * qdd;
    dx(11) = P.q_a.dot(qdd) / (P.cb * P.cb);
    dx(12) = P.q_b.dot(qdd);
    return dx;
  }

  /// y = [P, ψ] (centre of oscillation) or [p_L, ψ] (load point).
  template <typename T>
  Vec<T, m> h(const Vec<T, n>& x) const {
    Vec<T, m> y;
    if (output == SlsOutput::centre) {
      const Pendulum<T> P = pendulum(x(3), x(4));
      y.template head<3>() = x.template head<3>() - (L - centre_distance()) * P.q;
    } else {
      y.template head<3>() = x.template head<3>();
    }
    y(3) = x(7);
    return y;
  }

  // ---- derived quantities used by checks and tests ---------------------------------
  template <typename T>
  Vec<T, 3> drone_velocity(const Vec<T, n>& x) const {
    const Pendulum<T> P = pendulum(x(3), x(4));
    return x.template segment<3>(8) - L * rod_rate(P, x(11), x(12));
  }

  /// Total mechanical energy (kinetic of drone, rod, load and drone rotation; gravity).
  template <typename T>
  T energy(const Vec<T, n>& x) const {
    const Pendulum<T> P = pendulum(x(3), x(4));
    const Vec<T, 3> qd = rod_rate(P, x(11), x(12));
    const Vec<T, 3> pQ = x.template head<3>() - L * P.q;
    const Vec<T, 3> vQ = x.template segment<3>(8) - L * qd;
    const Vec<T, 3> w = x.template segment<3>(13);
    const double M = total_mass();
    T kin = 0.5 * M * vQ.squaredNorm() + S1() * vQ.dot(qd) + 0.5 * S2() * qd.squaredNorm() +
            0.5 * (J1 * w(0) * w(0) + J2 * w(1) * w(1) + J3 * w(2) * w(2));
    T pot = -g * (M * pQ(2) + S1() * P.q(2));
    return kin + pot;
  }

  /// Hover at rest with the load hanging straight down: where the QSFA picks its elimination.
  Vec<double, n> nominal_state() const { return Vec<double, n>::Zero(); }

  /// Euler-angle and pendulum-angle charts: cos θ = 0 and cos β = 0 are coordinate singularities.
  static constexpr std::array<ChartBound, 2> chart_bounds{{{1e-9, "cos θ = 0 (pitch ±90°): Euler-angle chart singular"}, {1e-9, "cos β = 0 (rod angle β ±90°): pendulum chart singular"}}};
  template <typename T>
  std::array<T, 2> chart_values(const Vec<T, n>& x) const {
    using std::cos;
    return {cos(x(6)), cos(x(4))};
  }
  std::optional<std::string> chart_violation(const Vec<double, n>& x) const { return chart_violation_of(*this, x); }
};

}  // namespace models
