// tests/sls_model_test.cpp — the slung-load model (models/sls.hpp) against independent truths.
//
// The model was derived by Lagrange (see its header). Each test here checks it against
// something that does not reuse that derivation:
//   * energy balance: dE/dt = 0 without inputs, = −ū (R n3)·v_Q + τ·ω with inputs, with the
//     energy written body by body (drone, rod, load) in this file and also the model's own;
//   * Newton–Euler: drone as a point mass, rod + load as one rigid body pivoting at the drone,
//     solved numerically for p̈_Q, pivot force and q̈, converted to (γ̇_α, γ̇_β) with jets;
//   * the rotation: R(η)ᵀṘ(η) = [ω]× and Euler's equations;
//   * the flat-output property (P̈ − g n3) ∥ q of the centre of oscillation, and its failure
//     for the load point when m_C > 0; the massless-rod limit; parameters; hover.
// Derivatives are exact Taylor coefficients from qsf::Jet (a[k] = x^(k)(0)/k!).
#include "models/sls.hpp"
#include "qsf/jet.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

namespace {

using models::SlungLoad;
using models::SlsOutput;
using X = models::Vec<double, 16>;
using U = models::Vec<double, 4>;
using V3 = Eigen::Vector3d;
template <int N>
using J = qsf::Jet<double, N>;
template <typename T>
using XT = models::Vec<T, 16>;

// ---- random states ----------------------------------------------------------------------
// Angles kept away from the chart singularities cos β = 0 and cos θ = 0 (|β|, |θ| ≤ 1.2 rad).
X random_state(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> pos(-5, 5), ang(-1.2, 1.2), yaw(-3.1, 3.1), vel(-3, 3);
  X x;
  for (int i = 0; i < 3; ++i) x(i) = pos(rng);
  x(3) = ang(rng);
  x(4) = ang(rng);
  x(5) = ang(rng);
  x(6) = ang(rng);
  x(7) = yaw(rng);
  for (int i = 8; i < 16; ++i) x(i) = vel(rng);
  return x;
}
U random_input(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> thrust(0, 30), torque(-1, 1);
  return U(thrust(rng), torque(rng), torque(rng), torque(rng));
}

// ---- jets -------------------------------------------------------------------------------
template <int N>
XT<J<N>> constant_jets(const X& x) {
  XT<J<N>> xj;
  for (int i = 0; i < 16; ++i) xj(i) = J<N>(x(i));
  return xj;
}
/// x(t) = x0 + t·dx (+ t²·ddx) as jets.
template <int N>
XT<J<N>> jet_curve(const X& x0, const X& dx, const X& ddx = X::Zero()) {
  XT<J<N>> xj = constant_jets<N>(x0);
  for (int i = 0; i < 16; ++i) {
    if constexpr (N >= 1) xj(i)[1] = dx(i);
    if constexpr (N >= 2) xj(i)[2] = ddx(i);
  }
  return xj;
}
template <typename T>
models::Vec<T, 4> input_as(const U& u) {
  return models::Vec<T, 4>(T(u(0)), T(u(1)), T(u(2)), T(u(3)));
}
/// Closed-loop vector field with a constant input, in the control-affine form the QSF engine
/// differentiates: F(x) = f(x) + G(x) u. (The fused SlungLoad::rhs, which models::rhs prefers,
/// is checked against it in FusedRhsEqualsControlAffineForm.)
template <typename T>
XT<T> field(const SlungLoad& s, const XT<T>& x, const U& u) {
  return s.f(x) + s.G(x) * input_as<T>(u);
}
X field(const SlungLoad& s, const X& x, const U& u) { return s.f(x) + s.G(x) * u; }

// ---- independent kinematics (written here from MODEL-NOTES, not taken from sls.hpp) ---------
/// Rod direction q = [sβ, −sα cβ, cα cβ].
template <typename T>
models::Vec<T, 3> rod_direction(const T& a, const T& b) {
  using std::cos;
  using std::sin;
  using qsf::cos;
  using qsf::sin;
  models::Vec<T, 3> q;
  q << sin(b), -sin(a) * cos(b), cos(a) * cos(b);
  return q;
}
/// R = R3(ψ) R2(θ) R1(φ) from elementary right-handed rotations.
template <typename T>
models::Mat<T, 3, 3> attitude(const T& phi, const T& theta, const T& psi) {
  using std::cos;
  using std::sin;
  using qsf::cos;
  using qsf::sin;
  const T o(0.0), l(1.0);
  models::Mat<T, 3, 3> R1, R2, R3;
  R1 << l, o, o, o, cos(phi), -sin(phi), o, sin(phi), cos(phi);
  R2 << cos(theta), o, sin(theta), o, l, o, -sin(theta), o, cos(theta);
  R3 << cos(psi), -sin(psi), o, sin(psi), cos(psi), o, o, o, l;
  return R3 * R2 * R1;
}

/// q, its partials q_α, q_β, the rate q̇ and the velocity-squared part c = d²/dt² q(α0+γ_α t,
/// β0+γ_β t), all from jets of rod_direction.
struct RodKinematics {
  V3 q, q_a, q_b, qdot, c;
};
RodKinematics rod_kinematics(const X& x) {
  const double a = x(3), b = x(4), ga = x(11), gb = x(12);
  RodKinematics k;
  k.q = rod_direction(a, b);
  const auto qa = rod_direction(J<1>::variable(a), J<1>(b));
  const auto qb = rod_direction(J<1>(a), J<1>::variable(b));
  J<2> at(a), bt(b);
  at[1] = ga;
  bt[1] = gb;
  const auto qt = rod_direction(at, bt);
  for (int i = 0; i < 3; ++i) {
    k.q_a(i) = qa(i)[1];
    k.q_b(i) = qb(i)[1];
    k.qdot(i) = qt(i)[1];
    k.c(i) = 2.0 * qt(i)[2];
  }
  return k;
}

// ---- the rod + load as bodies -------------------------------------------------------------
// The uniform rod is represented by point masses at the 2-point Gauss–Legendre nodes of
// [0, L] (m_C/2 each): exact for every moment ∫ s^k dm, k ≤ 3, which is all that rigid-body
// linear momentum (k ≤ 1), angular momentum about the pivot (k ≤ 2) and kinetic energy
// (k ≤ 2) need. The load is a point mass at s = L. Nothing uses S1, S2 or M0.
struct Body {
  double mass, s;  ///< mass and distance from the pivot along q
};
std::vector<Body> rod_and_load(const SlungLoad& p) {
  const double d = p.L / (2.0 * std::sqrt(3.0));
  return {{0.5 * p.m_C, 0.5 * p.L - d}, {0.5 * p.m_C, 0.5 * p.L + d}, {p.m_L, p.L}};
}

/// Total energy written body by body: drone translation and rotation, rod elements, load, gravity.
template <typename T>
T body_energy(const SlungLoad& p, const XT<T>& x, const models::Vec<T, 3>& qdot_of_x) {
  const models::Vec<T, 3> q = rod_direction(x(3), x(4));
  const models::Vec<T, 3> pL = x.template head<3>();
  const models::Vec<T, 3> vL = x.template segment<3>(8);
  const models::Vec<T, 3> pQ = pL - p.L * q;
  const models::Vec<T, 3> vQ = vL - p.L * qdot_of_x;
  const models::Vec<T, 3> w = x.template segment<3>(13);
  T E = 0.5 * p.m_Q * vQ.squaredNorm() - p.g * p.m_Q * pQ(2) +
        0.5 * (p.J1 * w(0) * w(0) + p.J2 * w(1) * w(1) + p.J3 * w(2) * w(2));
  for (const Body& b : rod_and_load(p)) {
    const models::Vec<T, 3> vb = vQ + b.s * qdot_of_x;
    const models::Vec<T, 3> pb = pQ + b.s * q;
    E += 0.5 * b.mass * vb.squaredNorm() - p.g * b.mass * pb(2);
  }
  return E;
}
/// q̇ = q_α γ_α + q_β γ_β as a function of the state (templated, so body_energy can be
/// differentiated along the flow); the partials are written by hand and checked against the
/// jet-derived ones of rod_kinematics in EnergyMatchesBodyByBodyEnergy.
template <typename T>
models::Vec<T, 3> rod_rate_of_state(const XT<T>& x) {
  using std::cos;
  using std::sin;
  using qsf::cos;
  using qsf::sin;
  const T &a = x(3), &b = x(4), &ga = x(11), &gb = x(12);
  models::Vec<T, 3> qa, qb;  // ∂q/∂α, ∂q/∂β of q = [sβ, −sα cβ, cα cβ]
  qa << T(0.0), -cos(a) * cos(b), -sin(a) * cos(b);
  qb << cos(b), sin(a) * sin(b), -cos(a) * sin(b);
  return qa * ga + qb * gb;
}

/// dE/dt along ẋ = xdot, and Σ_i |∂E/∂x_i ẋ_i| as the size of the terms that cancel.
template <typename EnergyFn>
std::pair<double, double> power(const X& x, const X& xdot, EnergyFn&& energy) {
  const double total = energy(jet_curve<1>(x, xdot))[1];
  double scale = 0.0;
  for (int i = 0; i < 16; ++i) {
    X e = X::Zero();
    e(i) = xdot(i);
    scale += std::abs(energy(jet_curve<1>(x, e))[1]);
  }
  return {total, scale};
}

// ---- energy -------------------------------------------------------------------------------
TEST(SlsModel, EnergyMatchesBodyByBodyEnergy) {
  std::mt19937_64 rng(1);
  for (const double mC : {0.05, 0.0, 0.7}) {
    const SlungLoad s = SlungLoad{}.with_param("m_C", mC);
    for (int k = 0; k < 200; ++k) {
      const X x = random_state(rng);
      const double Em = s.energy(x), Eb = body_energy(s, x, rod_rate_of_state(x));
      EXPECT_NEAR(Em, Eb, 1e-12 * (1.0 + std::abs(Eb))) << "m_C = " << mC;
    }
  }
  // The hand-written partials agree with the jet-derived ones.
  const X x = random_state(rng);
  EXPECT_LT((rod_rate_of_state(x) - rod_kinematics(x).qdot).norm(), 1e-15);
}

TEST(SlsModel, EnergyConservedWithoutInputs) {
  std::mt19937_64 rng(2);
  double worst_model = 0, worst_body = 0;
  for (const double mC : {0.05, 0.0, 0.7}) {
    const SlungLoad s = SlungLoad{}.with_param("m_C", mC);
    for (int k = 0; k < 1000; ++k) {
      const X x = random_state(rng);
      const X xdot = s.f(x);  // ū = 0, τ = 0
      const auto [dE, scale] = power(x, xdot, [&](const XT<J<1>>& xj) { return s.energy(xj); });
      const auto [dEb, scaleb] =
          power(x, xdot, [&](const XT<J<1>>& xj) { return body_energy(s, xj, rod_rate_of_state(xj)); });
      ASSERT_GT(scale, 0.0);
      worst_model = std::max(worst_model, std::abs(dE) / scale);
      worst_body = std::max(worst_body, std::abs(dEb) / scaleb);
    }
  }
  RecordProperty("worst_rel_dEdt_model_energy", std::to_string(worst_model));
  RecordProperty("worst_rel_dEdt_body_energy", std::to_string(worst_body));
  std::printf("[energy, no input] worst |dE/dt| / Σ|terms|: model energy %.3g, body energy %.3g\n", worst_model,
              worst_body);
  EXPECT_LE(worst_model, 1e-12);
  EXPECT_LE(worst_body, 1e-12);
}

TEST(SlsModel, EnergyBalanceWithInputs) {
  std::mt19937_64 rng(3);
  double worst = 0;
  for (const double mC : {0.05, 0.0, 0.7}) {
    const SlungLoad s = SlungLoad{}.with_param("m_C", mC);
    for (int k = 0; k < 1000; ++k) {
      const X x = random_state(rng);
      const U u = random_input(rng);
      const X xdot = field(s, x, u);
      const auto [dE, scale] =
          power(x, xdot, [&](const XT<J<1>>& xj) { return body_energy(s, xj, rod_rate_of_state(xj)); });
      // Power of the inputs: thrust −ū R n3 at the drone, torque τ on the drone.
      const V3 Rn3 = SlungLoad::thrust_axis(x(5), x(6), x(7));
      const V3 vQ = s.drone_velocity(x);
      const double thrust_power = -u(0) * Rn3.dot(vQ);
      const double torque_power = u.tail<3>().dot(x.segment<3>(13));
      // Independent versions of R n3 and v_Q.
      EXPECT_LT((Rn3 - attitude(x(5), x(6), x(7)).col(2)).norm(), 1e-15);
      EXPECT_LT((vQ - (x.segment<3>(8) - s.L * rod_kinematics(x).qdot)).norm(), 1e-13);
      const double res = dE - thrust_power - torque_power;
      worst = std::max(worst, std::abs(res) / (scale + std::abs(thrust_power) + std::abs(torque_power)));
    }
  }
  RecordProperty("worst_rel_power_balance", std::to_string(worst));
  std::printf("[energy, inputs] worst |dE/dt − P_in| / Σ|terms|: %.3g\n", worst);
  EXPECT_LE(worst, 1e-12);
}

// ---- Newton–Euler ---------------------------------------------------------------------------
/// Accelerations from Newton–Euler: returns [p̈_L, α̈, β̈] (= ẋ components 8..12) and the
/// pivot force. Unknowns z = [p̈_Q, f, q̈] (f: force of the drone on the rod at the pivot).
struct NewtonEuler {
  V3 pL_dd;
  double a_dd, b_dd;
  V3 pivot_force;
  double residual;  ///< ‖A z − b‖ of the overdetermined (consistent) system
};
NewtonEuler newton_euler(const SlungLoad& p, const X& x, const U& u) {
  const RodKinematics rk = rod_kinematics(x);
  const V3 n3(0, 0, 1);
  const V3 thrust = -u(0) * attitude(x(5), x(6), x(7)).col(2);
  Eigen::Matrix3d qx;  // [q]×
  qx << 0, -rk.q(2), rk.q(1), rk.q(2), 0, -rk.q(0), -rk.q(1), rk.q(0), 0;
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();

  Eigen::Matrix<double, 10, 9> A = Eigen::Matrix<double, 10, 9>::Zero();
  Eigen::Matrix<double, 10, 1> b = Eigen::Matrix<double, 10, 1>::Zero();
  // Drone (point mass): m_Q p̈_Q = m_Q g n3 + thrust − f.
  A.block<3, 3>(0, 0) = p.m_Q * I;
  A.block<3, 3>(0, 3) = I;
  b.segment<3>(0) = p.m_Q * p.g * n3 + thrust;
  // Rod + load, linear momentum: Σ m_k (p̈_Q + s_k q̈) = Σ m_k g n3 + f.
  // Angular momentum about the pivot (absolute accelerations, moments about the pivot point;
  // f acts at the pivot and has no moment): Σ m_k s_k q × (p̈_Q + s_k q̈ − g n3) = 0.
  for (const Body& bd : rod_and_load(p)) {
    A.block<3, 3>(3, 0) += bd.mass * I;
    A.block<3, 3>(3, 6) += bd.mass * bd.s * I;
    b.segment<3>(3) += bd.mass * p.g * n3;
    A.block<3, 3>(6, 0) += bd.mass * bd.s * qx;
    A.block<3, 3>(6, 6) += bd.mass * bd.s * bd.s * qx;
    b.segment<3>(6) += bd.mass * bd.s * p.g * (qx * n3);
  }
  A.block<3, 3>(3, 3) = -I;
  // |q| = 1 twice differentiated: q·q̈ = −|q̇|².
  A.block<1, 3>(9, 6) = rk.q.transpose();
  b(9) = -rk.qdot.squaredNorm();

  const Eigen::Matrix<double, 9, 1> z = A.colPivHouseholderQr().solve(b);
  NewtonEuler ne;
  ne.residual = (A * z - b).norm() / (1.0 + b.norm());
  const V3 pQ_dd = z.segment<3>(0);
  ne.pivot_force = z.segment<3>(3);
  const V3 q_dd = z.segment<3>(6);
  ne.pL_dd = pQ_dd + p.L * q_dd;
  // q̈ = q_α α̈ + q_β β̈ + c  ⇒  [q_α q_β] [α̈, β̈]ᵀ = q̈ − c (tangent, so consistent).
  Eigen::Matrix<double, 3, 2> T;
  T << rk.q_a, rk.q_b;
  const Eigen::Vector2d ab = T.colPivHouseholderQr().solve(q_dd - rk.c);
  ne.residual = std::max(ne.residual, (T * ab - (q_dd - rk.c)).norm() / (1.0 + q_dd.norm()));
  ne.a_dd = ab(0);
  ne.b_dd = ab(1);
  return ne;
}

TEST(SlsModel, AgreesWithNewtonEuler) {
  std::mt19937_64 rng(4);
  double worst = 0, worst_res = 0;
  for (const double mC : {0.05, 0.0, 0.7}) {
    const SlungLoad s = SlungLoad{}.with_param("m_C", mC);
    for (int k = 0; k < 300; ++k) {
      const X x = random_state(rng);
      const U u = k < 20 ? U::Zero() : random_input(rng);
      const X xdot = field(s, x, u);
      const NewtonEuler ne = newton_euler(s, x, u);
      worst_res = std::max(worst_res, ne.residual);
      Eigen::Matrix<double, 5, 1> truth;
      truth << ne.pL_dd, ne.a_dd, ne.b_dd;
      for (int i = 0; i < 5; ++i) {
        const double e = std::abs(xdot(8 + i) - truth(i)) / (1.0 + std::abs(truth(i)));
        worst = std::max(worst, e);
        EXPECT_LE(e, 1e-12) << "component " << 8 + i << " m_C = " << mC << " model " << xdot(8 + i)
                            << " Newton–Euler " << truth(i);
      }
    }
  }
  RecordProperty("worst_rel_newton_euler", std::to_string(worst));
  std::printf("[Newton–Euler] worst |model − NE| / (1 + |NE|) over ẋ[8..12]: %.3g (LS residual %.3g)\n", worst,
              worst_res);
  EXPECT_LE(worst_res, 1e-13);
}

// η̇ = W(η)⁻¹ω is checked through Rᵀ Ṙ = [ω]×; ω̇ through Euler's equations J ω̇ + ω × Jω = τ.
TEST(SlsModel, RotationKinematicsAndEulerEquations) {
  std::mt19937_64 rng(5);
  const SlungLoad s;
  const Eigen::Matrix3d Jm = Eigen::Vector3d(s.J1, s.J2, s.J3).asDiagonal();
  double worst = 0;
  for (int k = 0; k < 500; ++k) {
    const X x = random_state(rng);
    const U u = random_input(rng);
    const X xdot = field(s, x, u);
    J<1> phi(x(5)), th(x(6)), ps(x(7));
    phi[1] = xdot(5);
    th[1] = xdot(6);
    ps[1] = xdot(7);
    const auto Rj = attitude(phi, th, ps);
    Eigen::Matrix3d R, Rd;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        R(i, j) = Rj(i, j)[0];
        Rd(i, j) = Rj(i, j)[1];
      }
    const Eigen::Matrix3d W = R.transpose() * Rd;  // = [ω]× in body coordinates
    const V3 w = x.segment<3>(13);
    const V3 w_from_R(W(2, 1), W(0, 2), W(1, 0));
    worst = std::max(worst, (w_from_R - w).norm() / (1.0 + w.norm()));
    EXPECT_LT((W + W.transpose()).norm(), 1e-12);
    const V3 wd = xdot.segment<3>(13);
    worst = std::max(worst, (Jm * wd + w.cross(Jm * w) - u.tail<3>()).norm() / (1.0 + u.tail<3>().norm()));
  }
  std::printf("[rotation] worst residual: %.3g\n", worst);
  EXPECT_LE(worst, 1e-12);
}

// ---- flat output ------------------------------------------------------------------------
/// Second derivative of the output position along the flow with input u, by a Taylor step:
/// x1 = F(x0), x2 = F(x0 + x1 t)[1] / 2, then ÿ = 2 · h(x0 + x1 t + x2 t²)[2].
V3 output_acceleration(const SlungLoad& s, const X& x0, const U& u) {
  const X x1 = field(s, x0, u);
  const auto F1 = field(s, jet_curve<2>(x0, x1), u);
  X x2;
  for (int i = 0; i < 16; ++i) x2(i) = F1(i)[1] / 2.0;
  const auto y = s.h(jet_curve<2>(x0, x1, x2));
  return V3(2.0 * y(0)[2], 2.0 * y(1)[2], 2.0 * y(2)[2]);
}

TEST(SlsModel, CentreOfOscillationAccelerationParallelToRod) {
  std::mt19937_64 rng(6);
  const V3 gn3(0, 0, 9.81);
  double worst_centre = 0, least_load = std::numeric_limits<double>::infinity();
  int load_checked = 0;
  const SlungLoad centre;  // default output: centre of oscillation
  const SlungLoad load = centre.with_output(SlsOutput::load);
  EXPECT_NEAR(centre.centre_distance(), 0.954955, 1e-6);  // MODEL-NOTES, Table 7.1
  for (int k = 0; k < 500; ++k) {
    const X x = random_state(rng);
    const U u = random_input(rng);
    const V3 q = rod_direction(x(3), x(4));
    const V3 Pdd = output_acceleration(centre, x, u);
    const V3 a = Pdd - gn3;
    worst_centre = std::max(worst_centre, a.cross(q).norm() / (Pdd.norm() + 9.81));
    // The load point: ∥ fails by the factor (1/M − c_L k_q) F⊥, i.e. whenever the thrust has a
    // component perpendicular to the rod. Judged where that component is not small.
    const V3 F = -u(0) * attitude(x(5), x(6), x(7)).col(2);
    const V3 Fperp = F - q.dot(F) * q;
    if (u(0) > 1.0 && Fperp.norm() > 0.1 * F.norm()) {
      const V3 al = output_acceleration(load, x, u) - gn3;
      least_load = std::min(least_load, al.cross(q).norm() / al.norm());
      ++load_checked;
    }
  }
  std::printf("[flat output] centre: worst |(P̈−g n3)×q| / (|P̈|+g) = %.3g; load: least |(p̈_L−g n3)×q|/|p̈_L−g n3| "
              "= %.3g over %d states\n",
              worst_centre, least_load, load_checked);
  RecordProperty("worst_rel_centre_parallel", std::to_string(worst_centre));
  RecordProperty("least_rel_load_perpendicular", std::to_string(least_load));
  EXPECT_LE(worst_centre, 1e-12);
  ASSERT_GT(load_checked, 100);
  EXPECT_GT(least_load, 1e-3);
  // Cross-check the Taylor step against Newton–Euler for the load output.
  const X x = random_state(rng);
  const U u = random_input(rng);
  EXPECT_LT((output_acceleration(load, x, u) - newton_euler(load, x, u).pL_dd).norm(), 1e-11);
}

TEST(SlsModel, MasslessRodLimit) {
  std::mt19937_64 rng(7);
  const SlungLoad s = SlungLoad{}.with_param("m_C", 0.0);
  const double classical = s.m_Q / (s.m_Q + s.m_L);
  EXPECT_NEAR(s.M0(), classical, 1e-15);
  EXPECT_NEAR(s.centre_distance(), s.L, 1e-15);
  const SlungLoad load = s.with_output(SlsOutput::load);
  double worst_drift = 0, worst_out = 0, worst_par = 0;
  for (int k = 0; k < 300; ++k) {
    const X x = random_state(rng);
    const RodKinematics rk = rod_kinematics(x);
    // v̇_L drift = g n3 − |q̇|² L m_Q/(m_Q + m_L) q (the classical massless-rod pendulum).
    const V3 want = V3(0, 0, s.g) - rk.qdot.squaredNorm() * s.L * classical * rk.q;
    worst_drift = std::max(worst_drift, (s.f(x).segment<3>(8) - want).norm() / (1.0 + want.norm()));
    worst_out = std::max(worst_out, (s.h(x) - load.h(x)).cwiseAbs().maxCoeff() / (1.0 + x.head<3>().norm()));
    // ... and the load point is then a flat output: (p̈_L − g n3) ∥ q.
    const U u = random_input(rng);
    const V3 Pdd = output_acceleration(load, x, u);
    worst_par = std::max(worst_par, (Pdd - V3(0, 0, s.g)).cross(rk.q).norm() / (Pdd.norm() + s.g));
  }
  std::printf("[m_C = 0] drift %.3g, centre vs load output %.3g, load parallel %.3g\n", worst_drift, worst_out,
              worst_par);
  EXPECT_LE(worst_drift, 1e-14);
  EXPECT_LE(worst_out, 1e-15);
  EXPECT_LE(worst_par, 1e-12);
}

TEST(SlsModel, FusedRhsEqualsControlAffineForm) {
  std::mt19937_64 rng(9);
  double worst = 0, worst_jet = 0;
  for (const double mC : {0.05, 0.0}) {
    const SlungLoad s = SlungLoad{}.with_param("m_C", mC);
    for (int k = 0; k < 200; ++k) {
      const X x = random_state(rng);
      const U u = random_input(rng);
      const X a = field(s, x, u), b = models::rhs(s, x, u);
      worst = std::max(worst, (a - b).cwiseAbs().maxCoeff() / (1.0 + a.cwiseAbs().maxCoeff()));
      // Also for jets (the path Taylor propagation takes).
      const auto xj = jet_curve<2>(x, field(s, x, u));
      const auto aj = field(s, xj, u);
      const auto bj = models::rhs(s, xj, input_as<J<2>>(u));
      for (int i = 0; i < 16; ++i)
        for (int c = 0; c <= 2; ++c)
          worst_jet = std::max(worst_jet, std::abs(aj(i)[c] - bj(i)[c]) / (1.0 + std::abs(aj(i)[c])));
    }
  }
  std::printf("[fused rhs] worst relative difference: double %.3g, Jet<double,2> %.3g\n", worst, worst_jet);
  EXPECT_LE(worst, 1e-14);
  EXPECT_LE(worst_jet, 1e-14);
}

// ---- hover ----------------------------------------------------------------------------------
TEST(SlsModel, HoverEquilibrium) {
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> pos(-5, 5), yaw(-3.1, 3.1);
  for (const double mC : {0.05, 0.0}) {
    const SlungLoad s = SlungLoad{}.with_param("m_C", mC);
    for (int k = 0; k < 20; ++k) {
      X x = X::Zero();
      x.head<3>() = V3(pos(rng), pos(rng), pos(rng));
      x(7) = yaw(rng);
      const U u(s.total_mass() * s.g, 0, 0, 0);
      EXPECT_LT(field(s, x, u).cwiseAbs().maxCoeff(), 1e-12) << field(s, x, u).transpose();
      EXPECT_FALSE(s.chart_violation(x).has_value());
    }
    const U u(s.total_mass() * s.g, 0, 0, 0);
    EXPECT_LT(field(s, s.nominal_state(), u).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT(models::rhs(s, s.nominal_state(), u).cwiseAbs().maxCoeff(), 1e-12);
  }
}

// ---- parameters -----------------------------------------------------------------------------
/// Whether `msg` contains `name` as a whole identifier (so "L" does not match inside "m_L").
bool names(const std::string& msg, const std::string& name) {
  auto ident = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; };
  for (std::size_t pos = msg.find(name); pos != std::string::npos; pos = msg.find(name, pos + 1)) {
    const bool left = pos == 0 || !ident(msg[pos - 1]);
    const bool right = pos + name.size() >= msg.size() || !ident(msg[pos + name.size()]);
    if (left && right) return true;
  }
  return false;
}

TEST(SlsModel, ParameterValidationNamesTheParameter) {
  const SlungLoad s;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  struct Case {
    std::string name;
    std::vector<double> bad;
  };
  const std::vector<Case> cases = {{"m_Q", {0.0, -1.0, nan}}, {"m_L", {0.0, -0.1, nan}}, {"L", {0.0, -1.0, nan}},
                                   {"J1", {0.0, -0.03, nan}}, {"J2", {0.0, -0.03}},      {"J3", {0.0, -0.05}},
                                   {"m_C", {-0.01, nan}}};
  for (const Case& c : cases)
    for (double v : c.bad) {
      try {
        (void)s.with_param(c.name, v);
        ADD_FAILURE() << c.name << " = " << v << " accepted";
      } catch (const models::ParamError& e) {
        EXPECT_TRUE(names(e.what(), c.name)) << "message does not name " << c.name << ": " << e.what();
        for (const Case& other : cases) {
          if (other.name != c.name) {
            EXPECT_FALSE(names(e.what(), other.name)) << e.what();
          }
        }
      }
    }
  EXPECT_NO_THROW((void)s.with_param("m_C", 0.0));
  try {
    (void)s.with_param("mass", 1.0);
    ADD_FAILURE() << "unknown parameter accepted";
  } catch (const models::ParamError& e) {
    EXPECT_TRUE(names(e.what(), "mass")) << e.what();
  }
  EXPECT_THROW((void)models::sls_output_from_string("pivot"), models::ParamError);
}

TEST(SlsModel, WithParamRoundTrip) {
  const SlungLoad s;
  const models::ParamList p0 = s.params();
  ASSERT_EQ(p0.size(), 9u);  // m_Q, m_L, m_C, L, J1, J2, J3, g, rotor_drag (issue 27)
  for (std::size_t i = 0; i < p0.size(); ++i) {
    const double v = p0[i].second * 1.25 + 0.01;
    const SlungLoad t = s.with_param(p0[i].first, v);
    const models::ParamList p1 = t.params();
    ASSERT_EQ(p1.size(), p0.size());
    for (std::size_t j = 0; j < p0.size(); ++j) {
      EXPECT_EQ(p1[j].first, p0[j].first);
      EXPECT_EQ(p1[j].second, i == j ? v : p0[j].second) << p0[j].first;
    }
    // And back.
    const models::ParamList p2 = t.with_param(p0[i].first, p0[i].second).params();
    for (std::size_t j = 0; j < p0.size(); ++j) EXPECT_EQ(p2[j].second, p0[j].second);
  }
  EXPECT_EQ(s.with_output(SlsOutput::load).with_param("m_L", 0.2).output, SlsOutput::load);
}

TEST(SlsModel, DefaultsAreTable71) {
  const SlungLoad s;
  EXPECT_EQ(s.m_Q, 1.6);
  EXPECT_EQ(s.m_L, 0.16);
  EXPECT_EQ(s.m_C, 0.05);
  EXPECT_EQ(s.L, 1.0);
  EXPECT_EQ(s.J1, 0.03);
  EXPECT_EQ(s.J2, 0.03);
  EXPECT_EQ(s.J3, 0.05);
  EXPECT_EQ(s.g, 9.81);
  EXPECT_EQ(s.output, SlsOutput::centre);
  EXPECT_NO_THROW(s.validate());
  // Corrected M0 (docs/MODEL-NOTES.md): (2 m_Q + m_C) / (2 (m_Q + m_L + m_C)).
  EXPECT_NEAR(s.M0(), (2 * 1.6 + 0.05) / (2 * 1.81), 1e-15);
}

}  // namespace
