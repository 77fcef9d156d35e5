// tests/qsf_evaluator_test.cpp — the exact QSF evaluator (qsf/evaluator.hpp) against truths it
// does not compute itself.
//
//  * Car: u equals the thesis's closed form (5.17), (5.18) (checked in MODEL-NOTES), with every
//    δ computed here by hand from the error recursion and the car's kinematics in closed form.
//  * SLS (centre / load output, m_C > 0 / m_C = 0): the defining property of the QSF at t = 0,
//    checked with a closed-loop Taylor series built in this file (see "Why this check is
//    independent and complete" below), and along whole closed-loop trajectories: integrated
//    numerically, the tracking errors must follow z̃(t) = exp(A_cl t) z̃(0) exactly.
//  * Singular and out-of-chart states give the documented QsfError kinds, never NaN.
//
// Why this check is independent and complete (SLS, t = 0):
//   Along the true closed loop the input u(t) is a function of time, and the evaluator is
//   double-only, so its Taylor coefficients cannot be obtained by evaluating it on jets. What the
//   defining property needs at t = 0 is less than that:
//   (a) the independent outputs' ỹ_i^(r_i)(0) only see u(0): a Taylor step with the *constant*
//       input u(0) from the evaluator must give v₁,i(0) = y_d,i^(r_i) + K_i z̃_i, with z̃_i taken
//       from the drift (derivatives below r_i do not see u) — nothing of the evaluator is reused;
//   (b) the dependent outputs' derivatives ŷ^(k), k < ρ, and ŷ^(ρ)(0) depend on the pivot inputs'
//       Taylor coefficients (which the closed loop fixes through ỹ^(r)(t) ≡ v₁(t), i.e.
//       ỹ^(r+k)(0) = v₁^(k)(0) with v₁^(k) = y_d^(r+k) + K A^k z̃ by the error recursion) and on
//       the free inputs. By the definition of r⟨1⟩, ŷ^(k) for k < ρ does not depend on the free
//       inputs or any of their derivatives, so ŷ^(ρ) sees only their value at t = 0 (each further
//       derivative of w would need one more differentiation). So: hold the free inputs at the
//       evaluator's u(0), solve the pivot coefficients U_0 … U_Ku here (own code: full-order
//       jets, Jacobian by unit perturbation, no truncated stepping, no correction trick), and
//       then z̃ (all chains) and ŷ^(ρ)(0) follow from this closed-loop series. They must equal
//       the evaluator's z̃ and v₂ = y_d^(ρ) + K z̃, and the solved U_0 must equal the evaluator's u.
//       That ŷ^(ρ)(0) indeed ignores the free inputs' derivatives is checked too (random U_1 … U_6
//       of the free inputs leave it unchanged), and a perturbed free input must break the check.
//   The reference series is computed in long double (see below for why), and on top of it the
//   whole QSF is also solved from scratch in long double (free inputs from ŷ^(ρ) = v₂, affine in
//   their values) to compare u itself. States are "moderate flight" (tilts ≤ 0.45 rad, rates
//   ≤ 0.75 rad/s) whose QSF inputs are realizable (see `realizable`: near-free-fall commands are
//   excluded and counted); a separate test measures how accuracy degrades on a wider box, where
//   D° becomes ill-conditioned.
//   The trajectory test covers what the t = 0 argument cannot: along a numerically integrated
//   closed loop (RK4, step checked by halving) the whole error vector — measured outputs and
//   the evaluator's z̃(t) at the integrated states — must follow the linear design exactly. A
//   1e-5 error in one input raises that residual by orders of magnitude (checked).
#include "models/car.hpp"
#include "models/quadrotor.hpp"
#include "models/sls.hpp"
#include "qsf/evaluator.hpp"
#include "qsf/gains.hpp"
#include "qsf/qsfa.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <unsupported/Eigen/MatrixFunctions>

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <limits>
#include <numbers>
#include <optional>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

// Mixed double × Jet<long double> arithmetic inside the models (e.g. `double * Vec<Jet>`), for the
// long-double reference series below.
namespace Eigen {
template <int N, typename Op>
struct ScalarBinaryOpTraits<double, qsf::Jet<long double, N>, Op> {
  using ReturnType = qsf::Jet<long double, N>;
};
template <int N, typename Op>
struct ScalarBinaryOpTraits<qsf::Jet<long double, N>, double, Op> {
  using ReturnType = qsf::Jet<long double, N>;
};
}  // namespace Eigen

namespace {

using models::KinematicCar;
using models::SlsOutput;
using models::SlungLoad;
using CarEval = qsf::QsfEvaluator<KinematicCar, 3>;
using SlsEval = qsf::QsfEvaluator<SlungLoad, 6>;

constexpr double kPi = std::numbers::pi;

/// Chain gains for the given orders from distinct poles −1, −1.35, −1.7, … (a complex pair
/// −1.1 ± 0.6i first for chains of order ≥ 3).
std::vector<Eigen::VectorXd> design_gains(const std::vector<int>& orders, double speed = 1.0) {
  std::vector<Eigen::VectorXd> g;
  for (int r : orders) {
    qsf::ChainPoles p;
    if (r >= 3) {
      p.push_back(speed * std::complex<double>(-1.1, 0.6));
      p.push_back(speed * std::complex<double>(-1.1, -0.6));
    }
    for (int j = 0; static_cast<int>(p.size()) < r; ++j) p.push_back(speed * (-1.0 - 0.35 * j));
    g.push_back(qsf::chain_gains(p));
  }
  return g;
}

std::string rel_str(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3e", x);
  return buf;
}

// ============================================================================================
// Car: closed form (5.17), (5.18)
// ============================================================================================

struct CarTruth {
  double d1, d1dot, d1ddot, d2;  // δ₁, δ̇₁, δ̈₁, δ₂
  double e1, e2, e2dot, e2ddot;
  double v, gphi;
  double gphi_scale;  // Σ |terms| / |denominator| of (5.18)
  double B;           // ∂ y2''' / ∂γ_φ = δ₁² / (l c_θ³ c_φ²)
};

/// Everything by hand: the error recursion of y1 (ė1 = k e1 along the closed loop, ẏ1 = δ₁) and
/// the kinematics ẏ2 = δ₁ tan θ, ÿ2 = δ̇₁ tan θ + δ₁ θ̇ / cos²θ, θ̇ = v tan φ / l.
CarTruth car_truth(double l, const Eigen::Vector4d& x, const CarEval::RefDerivs& yd, double k1, const Eigen::Vector3d& K2) {
  CarTruth c;
  const double th = x(2), ph = x(3);
  const double ct = std::cos(th), st = std::sin(th), cp = std::cos(ph), sp = std::sin(ph);
  c.e1 = x(0) - yd(0, 0);
  c.d1 = yd(0, 1) + k1 * c.e1;
  const double e1dot = c.d1 - yd(0, 1);  // ẏ1 = δ₁
  c.d1dot = yd(0, 2) + k1 * e1dot;
  const double e1ddot = c.d1dot - yd(0, 2);  // ÿ1 = δ̇₁
  c.d1ddot = yd(0, 3) + k1 * e1ddot;
  c.v = c.d1 / ct;
  const double thdot = c.v * std::tan(ph) / l;
  c.e2 = x(1) - yd(1, 0);
  c.e2dot = c.d1 * std::tan(th) - yd(1, 1);
  c.e2ddot = c.d1dot * std::tan(th) + c.d1 * thdot / (ct * ct) - yd(1, 2);
  c.d2 = yd(1, 3) + K2(0) * c.e2 + K2(1) * c.e2dot + K2(2) * c.e2ddot;
  const double d1 = c.d1, d1d = c.d1dot, d1dd = c.d1ddot, d2 = c.d2;
  const double t[5] = {d2 * l * l * cp * cp * std::pow(ct, 5), -d1dd * st * l * l * cp * cp * std::pow(ct, 4),
                       -3 * ct * ct * sp * cp * l * d1 * d1d, 3 * cp * cp * st * d1 * d1 * d1, -3 * d1 * d1 * d1 * st};
  const double den = l * d1 * d1 * ct * ct;
  c.gphi = (t[0] + t[1] + t[2] + t[3] + t[4]) / den;
  c.gphi_scale = (std::abs(t[0]) + std::abs(t[1]) + std::abs(t[2]) + std::abs(t[3]) + std::abs(t[4])) / std::abs(den);
  c.B = d1 * d1 / (l * ct * ct * ct * cp * cp);
  return c;
}

TEST(QsfEvaluatorCar, MatchesThesisClosedForm) {
  std::mt19937_64 rng(2026);
  std::uniform_real_distribution<double> pos(-5, 5), ang(-1.35, 1.35), steer(-1.3, 1.3), ref(-2, 2), gain(-3, -0.2);
  double worst_v = 0, worst_g = 0, worst_g_terms = 0, worst_z = 0, worst_D = 0;
  int checked = 0;
  for (double l : {1.0, 2.5}) {
    const KinematicCar car(l);
    const qsf::Structure S = qsf::analyze(car);
    ASSERT_TRUE(S.supported) << S.diagnostic;
    for (int gset = 0; gset < 4; ++gset) {
      const double k1 = gain(rng);
      const Eigen::Vector3d K2(gain(rng), gain(rng), gain(rng));  // any gains: (5.18) is algebraic in δ₂
      const CarEval ev(car, S, {Eigen::VectorXd::Constant(1, k1), Eigen::VectorXd(K2)});
      for (int trial = 0; trial < 150; ++trial) {
        Eigen::Vector4d x(pos(rng), pos(rng), ang(rng), steer(rng));
        CarEval::RefDerivs yd;
        for (int i = 0; i < 2; ++i)
          for (int k = 0; k < CarEval::kRefCols; ++k) yd(i, k) = ref(rng);
        const CarTruth c = car_truth(l, x, yd, k1, K2);
        if (std::abs(c.d1) < 0.05) continue;  // near the singular set δ₁ = 0: tested separately
        CarEval::Result out;
        ASSERT_NO_THROW(ev.evaluate(x, yd, out)) << "x = " << x.transpose();
        // u against (5.17), (5.18)
        const double ev_ = std::abs(out.u(0) - c.v) / std::abs(c.v);
        const double eg = std::abs(out.u(1) - c.gphi) / std::abs(c.gphi);
        const double eg_terms = std::abs(out.u(1) - c.gphi) / c.gphi_scale;
        worst_v = std::max(worst_v, ev_);
        worst_g = std::max(worst_g, eg);
        worst_g_terms = std::max(worst_g_terms, eg_terms);
        EXPECT_LT(ev_, 1e-10) << "l=" << l << " x=" << x.transpose();
        EXPECT_LT(eg, 1e-10) << "l=" << l << " x=" << x.transpose() << " gphi=" << c.gphi << " got " << out.u(1);
        // z̃ = [e1, e2, ė2, ë2], v₁^(k) = [δ₁, δ̇₁, δ̈₁], v₂ = δ₂
        ASSERT_EQ(out.nz, 4);
        const double zt[4] = {c.e1, c.e2, c.e2dot, c.e2ddot};
        for (int i = 0; i < 4; ++i) {
          const double e = std::abs(out.z(i) - zt[i]) / std::max(1.0, std::abs(zt[i]));
          worst_z = std::max(worst_z, e);
          EXPECT_LT(e, 1e-11) << "z(" << i << ")";
        }
        const double v1t[3] = {c.d1, c.d1dot, c.d1ddot};
        for (int k = 0; k < 3; ++k) EXPECT_NEAR(out.v1(0, k), v1t[k], 1e-12 * std::max(1.0, std::abs(v1t[k])));
        EXPECT_NEAR(out.v2(0), c.d2, 1e-11 * std::max(1.0, std::abs(c.d2)));
        // D° = [[cos θ, 0], [0, δ₁² / (l c_θ³ c_φ²)]] in (pivot v, free γ_φ) columns
        const double eD = std::max({std::abs(out.D(0, 0) - std::cos(x(2))), std::abs(out.D(0, 1)), std::abs(out.D(1, 0)),
                                    std::abs(out.D(1, 1) - c.B) / std::abs(c.B)});
        worst_D = std::max(worst_D, eD);
        EXPECT_LT(eD, 1e-10);
        EXPECT_NEAR(out.sigma_min, std::min(std::abs(std::cos(x(2))), std::abs(c.B)), 1e-10 * std::abs(c.B) + 1e-14);
        ++checked;
      }
    }
  }
  EXPECT_GE(checked, 1000);
  RecordProperty("states_checked", checked);
  RecordProperty("worst_rel_v", rel_str(worst_v));
  RecordProperty("worst_rel_gamma_phi", rel_str(worst_g));
  RecordProperty("worst_gamma_phi_vs_term_size", rel_str(worst_g_terms));
  RecordProperty("worst_rel_z", rel_str(worst_z));
  RecordProperty("worst_D", rel_str(worst_D));
  std::printf("[car closed form] states=%d worst rel: v %.2e, gamma_phi %.2e (vs term size %.2e), z %.2e, D %.2e\n", checked,
              worst_v, worst_g, worst_g_terms, worst_z, worst_D);
}

// ============================================================================================
// The closed-loop Taylor series at t = 0, built independently (see the file comment)
// ============================================================================================
//
// The series is computed in long double: the dependent outputs' 6th derivative is a sum of
// large terms that cancel, and a double-precision reference loses more digits than the
// evaluator under test (measured: up to 5e-4 relative at wild states, against 1e-7 for the
// evaluator). Long double gives the reference three more digits.

using LD = long double;

template <typename Model, int NJ>
struct IndependentSeries {
  static constexpr int n = Model::n, m = Model::m;
  using J = qsf::Jet<LD, NJ>;
  using XJ = models::Vec<J, n>;
  using UJ = models::Vec<J, m>;
  using YJ = models::Vec<J, m>;
  using VecN = models::Vec<double, n>;
  using VecM = models::Vec<double, m>;
  using VecML = models::Vec<LD, m>;

  const Model& model;
  const qsf::Structure& S;
  const std::vector<Eigen::VectorXd>& gains;

  static LD factl(int k) {
    LD f = 1;
    for (int i = 2; i <= k; ++i) f *= i;
    return f;
  }

  /// X_0 = x, X_{j+1} = [f(X) + G(X) U]_j / (j + 1), full-order jets, j < order.
  XJ propagate(const VecN& x, const UJ& U, int order) const {
    XJ X;
    for (int i = 0; i < n; ++i) X(i) = J(static_cast<LD>(x(i)));
    for (int j = 0; j < order; ++j) {
      const XJ dx = model.f(X) + model.G(X) * U;
      for (int i = 0; i < n; ++i) X(i)[j + 1] = dx(i)[j] / static_cast<LD>(j + 1);
    }
    return X;
  }
  UJ constant_input(const VecM& u) const {
    UJ U;
    for (int j = 0; j < m; ++j) U(j) = J(static_cast<LD>(u(j)));
    return U;
  }

  /// Error derivatives e^(j), j = 0 … jmax, of a chain with gains K from e^(0..r−1) = z:
  /// e^(j) = Σ_c K_c e^(j − r + c) for j ≥ r (e^(r) = K z̃ differentiated along the closed loop).
  static std::vector<LD> error_sequence(const Eigen::VectorXd& K, const std::vector<LD>& z, int jmax) {
    const int r = static_cast<int>(K.size());
    std::vector<LD> e(std::max(jmax + 1, r), 0.0L);
    for (int j = 0; j < r; ++j) e[j] = z[j];
    for (int j = r; j <= jmax; ++j) {
      LD s = 0;
      for (int c = 0; c < r; ++c) s += static_cast<LD>(K(c)) * e[j - r + c];
      e[j] = s;
    }
    return e;
  }

  struct Series {
    XJ X;
    UJ U;
    YJ Y;
    std::vector<std::vector<LD>> z;   ///< z̃_i = [e_i … e_i^(ρ_i−1)] from the series
    std::vector<std::vector<LD>> v1;  ///< v₁^(k) per independent row, k = 0 … NJ
    double max_resid = 0;             ///< of ỹ^(r+k) = v₁^(k), relative to the size before the solve

    /// ŷ_i^(k)(0)
    LD deriv(int i, int k) const { return factl(k) * Y(i)[k]; }
    /// v₂ = y_d^(ρ) + K z̃ for output i, and the size Σ|terms| it is built from.
    std::pair<LD, LD> v2(int i, const Eigen::MatrixXd& yd, const Eigen::VectorXd& K) const {
      const int r = static_cast<int>(K.size());
      LD v = yd(i, r), sc = std::abs(static_cast<LD>(yd(i, r)));
      for (int k = 0; k < r; ++k) {
        v += static_cast<LD>(K(k)) * z[i][k];
        sc += std::abs(static_cast<LD>(K(k)) * z[i][k]);
      }
      return {v, sc};
    }
  };

  /// Free inputs: U_f(t) = w_f + Σ_k extra(f, k) t^k (extra for the "derivatives are irrelevant" check).
  Series closed_loop(const VecN& x, const Eigen::MatrixXd& yd, const VecM& w, const Eigen::MatrixXd* free_extra = nullptr) const {
    Series s;
    const int s0 = S.s0;
    int rmax = 0;
    for (int i : S.independent) rmax = std::max(rmax, S.r0[i]);
    const int ku = S.input_coefficients_needed();
    // z̃ of the independent rows from the drift (derivatives below r⟨0⟩ do not see u).
    const YJ Yd = model.h(propagate(x, constant_input(VecM::Zero()), rmax));
    s.v1.assign(s0, {});
    for (int a = 0; a < s0; ++a) {
      const int i = S.independent[a], r = S.r0[i];
      std::vector<LD> z(r);
      for (int k = 0; k < r; ++k) z[k] = factl(k) * Yd(i)[k] - yd(i, k);
      const std::vector<LD> e = error_sequence(gains[i], z, r + NJ);
      s.v1[a].resize(NJ + 1);
      for (int k = 0; k <= NJ; ++k) s.v1[a][k] = yd(i, r + k) + e[r + k];
    }
    // Input series: free inputs fixed, pivot coefficients solved one order at a time.
    UJ U = constant_input(VecM::Zero());
    for (int f : S.free_inputs) {
      U(f)[0] = w(f);
      if (free_extra)
        for (int k = 1; k <= NJ; ++k) U(f)[k] = (*free_extra)(f, k);
    }
    using MatL = Eigen::Matrix<LD, Eigen::Dynamic, Eigen::Dynamic>;
    using VecL = Eigen::Matrix<LD, Eigen::Dynamic, 1>;
    auto residual = [&](const UJ& Ut, int k) {
      const YJ Y = model.h(propagate(x, Ut, std::min(NJ, rmax + k)));
      VecL R(s0);
      for (int a = 0; a < s0; ++a) {
        const int i = S.independent[a], r = S.r0[i];
        R(a) = factl(r + k) * Y(i)[r + k] - s.v1[a][k];
      }
      return R;
    };
    for (int k = 0; k <= ku; ++k) {
      const VecL R0 = residual(U, k);
      MatL Jac(s0, s0);
      for (int b = 0; b < s0; ++b) {
        UJ Ub = U;
        Ub(S.pivot_inputs[b])[k] += 1.0L;
        Jac.col(b) = residual(Ub, k) - R0;  // exact: ỹ^(r+k) is affine in U_k
      }
      const VecL du = Jac.fullPivLu().solve(-R0);
      for (int b = 0; b < s0; ++b) U(S.pivot_inputs[b])[k] += du(b);
      const VecL R1 = residual(U, k);
      for (int a = 0; a < s0; ++a)
        s.max_resid = std::max(s.max_resid, static_cast<double>(std::abs(R1(a)) / std::max({1.0L, std::abs(s.v1[a][k]), std::abs(R0(a))})));
    }
    s.U = U;
    s.X = propagate(x, U, NJ);
    s.Y = model.h(s.X);
    s.z.assign(m, {});
    for (int i = 0; i < m; ++i)
      for (int k = 0; k < S.orders[i]; ++k) s.z[i].push_back(factl(k) * s.Y(i)[k] - yd(i, k));
    return s;
  }

  /// The whole QSF in long double, without the evaluator: the dependent top derivatives are
  /// affine in the free inputs' values (free-input derivatives do not matter, see above), so
  /// probing w = 0 and w = e_f gives ŷ^(ρ) = a + B w; solve B w = v₂ − a and read u(0).
  VecML reference_u(const VecN& x, const Eigen::MatrixXd& yd, double* condB = nullptr) const {
    const Series base = closed_loop(x, yd, VecM::Zero());
    const int nd = static_cast<int>(S.dependent.size()), nf = static_cast<int>(S.free_inputs.size());
    VecML u;
    for (int j = 0; j < m; ++j) u(j) = base.U(j)[0];
    if (nd == 0) return u;
    Eigen::Matrix<LD, Eigen::Dynamic, Eigen::Dynamic> B(nd, nf);
    Eigen::Matrix<LD, Eigen::Dynamic, 1> rhs(nd);
    std::vector<Series> probe;
    for (int f = 0; f < nf; ++f) {
      VecM w = VecM::Zero();
      w(S.free_inputs[f]) = 1.0;
      probe.push_back(closed_loop(x, yd, w));
    }
    for (int a = 0; a < nd; ++a) {
      const int i = S.dependent[a], r = S.orders[i];
      rhs(a) = base.v2(i, yd, gains[i]).first - base.deriv(i, r);
      for (int f = 0; f < nf; ++f) B(a, f) = probe[f].deriv(i, r) - base.deriv(i, r);
    }
    const Eigen::Matrix<LD, Eigen::Dynamic, 1> wf = B.fullPivLu().solve(rhs);
    for (int j = 0; j < m; ++j)
      for (int f = 0; f < nf; ++f) u(j) += (probe[f].U(j)[0] - base.U(j)[0]) * wf(f);
    if (condB) {
      const Eigen::JacobiSVD<Eigen::Matrix<LD, Eigen::Dynamic, Eigen::Dynamic>> svd(B);
      *condB = static_cast<double>(svd.singularValues()(0) / svd.singularValues()(nf - 1));
    }
    return u;
  }
};

using SlsX = models::Vec<double, 16>;
using SlsU = models::Vec<double, 4>;

/// Random SLS state; `box` scales angles (except ψ) and rates: box = 1 is up to 0.9 rad tilt and
/// 1.5 rad/s, box = 0.5 is moderate flight (0.45 rad, 0.75 rad/s, load speed up to 1 m/s).
SlsX random_sls_state(std::mt19937_64& rng, double box = 1.0) {
  std::uniform_real_distribution<double> pos(-3, 3), ang(-0.9, 0.9), yaw(-3.1, 3.1), vel(-2, 2), rate(-1.5, 1.5);
  SlsX x;
  for (int i = 0; i < 3; ++i) x(i) = pos(rng);
  for (int i = 3; i < 7; ++i) x(i) = box * ang(rng);
  x(7) = yaw(rng);
  for (int i = 8; i < 11; ++i) x(i) = box * vel(rng);
  for (int i = 11; i < 16; ++i) x(i) = box * rate(rng);
  return x;
}

struct SlsConfig {
  std::string label;
  SlungLoad model;
  std::vector<int> orders;
};
std::vector<SlsConfig> sls_configs() {
  const SlungLoad base{};
  const SlungLoad massless = base.with_param("m_C", 0.0);
  return {{"centre, m_C>0", base.with_output(SlsOutput::centre), {6, 6, 2, 2}},
          {"load, m_C>0", base.with_output(SlsOutput::load), {4, 4, 2, 2}},
          {"centre, m_C=0", massless.with_output(SlsOutput::centre), {6, 6, 2, 2}},
          {"load, m_C=0", massless.with_output(SlsOutput::load), {6, 6, 2, 2}}};
}

/// Inputs a multirotor can produce (with margin): thrust between 0.25 and 4 times the weight,
/// torques up to 10 N m. Random states with random reference values sometimes command nearly
/// free fall (v₁ of P3 ≈ g): thrust → 0 makes D⟨1⟩ ∝ thrust small, the torques explode
/// (hundreds of N m) and the closed-loop series coefficients reach 1e9–1e12, where not even
/// a long-double reference resolves them. Those states are counted and excluded.
bool realizable(const SlungLoad& p, const SlsU& u) {
  const double W = p.total_mass() * p.g;
  return u(0) >= 0.25 * W && u(0) <= 4.0 * W && u.tail<3>().cwiseAbs().maxCoeff() <= 10.0;
}

double rel(LD got, LD want, LD scale = 1.0L) {
  return static_cast<double>(std::abs(got - want) / std::max({1.0L, std::abs(want), scale}));
}

/// The defining property at random states for one model (see the file comment): the evaluator's
/// u, z̃, v₁, v₂ against the closed-loop series solved here, ŷ^(ρ)(0) = v₂, and a planted 1e-6
/// free-input error that must be seen.
template <typename Model, int NJ, typename RandomState, typename Realizable>
void check_defining_property(const Model& model, const std::vector<int>& orders, const std::string& label,
                             RandomState random_state, Realizable realizable_u, std::uint64_t seed) {
  constexpr int m = Model::m;
  using Eval = qsf::QsfEvaluator<Model, NJ>;
  using U = models::Vec<double, m>;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> ref(-1, 1), extra(-1, 1);
  {
    const struct {
      std::string label;
      const Model& model;
      std::vector<int> orders;
    } cfg{label, model, orders};
    SCOPED_TRACE(cfg.label);
    const qsf::Structure S = qsf::analyze(cfg.model);
    ASSERT_TRUE(S.supported) << S.diagnostic;
    ASSERT_EQ(S.orders, cfg.orders);
    const std::vector<Eigen::VectorXd> gains = design_gains(S.orders);
    const Eval ev(cfg.model, S, gains);
    const IndependentSeries<Model, NJ> ind{cfg.model, S, gains};
    double w_a = 0, w_u = 0, w_uref = 0, w_z = 0, w_v1 = 0, w_top = 0, w_top_v2 = 0, w_deriv = 0, w_solve = 0;
    double min_detect = 1e300;
    int ok = 0, singular = 0, unrealizable = 0, tries = 0;
    while (ok < 220 && tries < 2000) {
      ++tries;
      const auto x = random_state(rng);
      typename Eval::RefDerivs yd;
      for (int i = 0; i < m; ++i)
        for (int k = 0; k < Eval::kRefCols; ++k) yd(i, k) = ref(rng) * (k == 0 ? 3.0 : 1.0);
      typename Eval::Result out;
      try {
        ev.evaluate(x, yd, out);
      } catch (const qsf::QsfError& e) {
        ++singular;  // random states may come close to the singular set; counted, not hidden
        continue;
      }
      if (!realizable_u(cfg.model, out.u)) {
        ++unrealizable;
        continue;
      }
      ++ok;
      const Eigen::MatrixXd ydm = yd;
      // (a) constant input u(0): ỹ^(r)(0) = v₁(0), z̃ of the independent rows from the drift.
      {
        const auto Yc = cfg.model.h(ind.propagate(x, ind.constant_input(out.u), 2));
        const auto Yd = cfg.model.h(ind.propagate(x, ind.constant_input(U::Zero()), 2));
        for (int i : S.independent) {
          const LD z0 = Yd(i)[0] - yd(i, 0), z1 = Yd(i)[1] - yd(i, 1);
          const LD v1 = yd(i, 2) + gains[i](0) * z0 + gains[i](1) * z1;
          const double e = rel(2.0L * Yc(i)[2], v1);
          w_a = std::max(w_a, e);
          EXPECT_LT(e, 1e-9) << "output " << i;
        }
      }
      // (b) the closed-loop series with the free inputs held at the evaluator's values.
      const auto s = ind.closed_loop(x, ydm, out.u);
      w_solve = std::max(w_solve, s.max_resid);
      for (int j = 0; j < m; ++j) {
        const double e = rel(out.u(j), s.U(j)[0]);
        w_u = std::max(w_u, e);
        EXPECT_LT(e, 1e-9) << "u(" << j << "): independent " << static_cast<double>(s.U(j)[0]) << " evaluator " << out.u(j);
      }
      int off = 0;
      for (int i = 0; i < m; ++i) {
        for (int k = 0; k < S.orders[i]; ++k) {
          const double e = rel(out.z(off + k), s.z[i][k]);
          w_z = std::max(w_z, e);
          EXPECT_LT(e, 1e-9) << "z of output " << i << " derivative " << k;
        }
        off += S.orders[i];
      }
      for (int a = 0; a < S.s0; ++a)
        for (int k = 0; k <= NJ; ++k) {
          const double e = rel(out.v1(a, k), s.v1[a][k]);
          w_v1 = std::max(w_v1, e);
          EXPECT_LT(e, 1e-9) << "v1 row " << a << " k " << k;
        }
      // The defining property of the dependent rows: ŷ^(ρ)(0) = v₂ = y_d^(ρ) + K z̃ (z̃ from the series).
      for (std::size_t a = 0; a < S.dependent.size(); ++a) {
        const int i = S.dependent[a], r = S.orders[i];
        const auto [v2, v2_scale] = s.v2(i, ydm, gains[i]);
        const double e = rel(s.deriv(i, r), v2, v2_scale);
        w_top = std::max(w_top, e);
        EXPECT_LT(e, 1e-9) << "dependent output " << i << ": y^(rho) = " << static_cast<double>(s.deriv(i, r))
                           << ", v2 = " << static_cast<double>(v2);
        const double e2 = rel(out.v2(a), v2, v2_scale);
        w_top_v2 = std::max(w_top_v2, e2);
        EXPECT_LT(e2, 1e-9);
      }
      // u against the long-double QSF solved from scratch (free inputs too).
      const auto uref = ind.reference_u(x, ydm);
      for (int j = 0; j < m; ++j) {
        const double e = rel(out.u(j), uref(j));
        w_uref = std::max(w_uref, e);
        EXPECT_LT(e, 1e-9) << "u(" << j << ") vs long-double reference";
      }
      if (ok <= 40) {
        // ŷ^(k), k ≤ ρ, ignore the free inputs' derivatives (the argument in the file comment).
        Eigen::MatrixXd ex = Eigen::MatrixXd::Zero(m, NJ + 1);
        for (int f : S.free_inputs)
          for (int k = 1; k <= NJ; ++k) ex(f, k) = extra(rng);
        const auto s2 = ind.closed_loop(x, ydm, out.u, &ex);
        for (int i = 0; i < m; ++i)
          for (int k = 0; k <= S.orders[i]; ++k) {
            const double e = rel(s2.deriv(i, k), s.deriv(i, k));
            w_deriv = std::max(w_deriv, e);
            EXPECT_LT(e, 1e-9) << "output " << i << " derivative " << k << " sees the free inputs' derivatives";
          }
        // Sensitivity: a free input off by 1e-6 (relative) must break the dependent property.
        U wrong = out.u;
        wrong(S.free_inputs[0]) += 1e-6 * std::max(1.0, std::abs(out.u(S.free_inputs[0])));
        const auto s3 = ind.closed_loop(x, ydm, wrong);
        double worst_wrong = 0;
        for (int i : S.dependent) {
          const auto [v2, v2_scale] = s3.v2(i, ydm, gains[i]);
          worst_wrong = std::max(worst_wrong, rel(s3.deriv(i, S.orders[i]), v2, v2_scale));
        }
        min_detect = std::min(min_detect, worst_wrong);
      }
    }
    EXPECT_GE(ok, 200) << "singular: " << singular << ", unrealizable: " << unrealizable << " of " << tries;
    EXPECT_LT(unrealizable, tries / 10);
    EXPECT_LT(w_solve, 1e-12);
    EXPECT_GT(min_detect, 100 * std::max(w_top, 1e-13)) << "the check would not see a 1e-6 error in a free input";
    std::printf(
        "[%s] states=%d (skipped: singular %d, unrealizable input %d) worst rel: (a) %.2e, u vs series %.2e, u vs long-double QSF %.2e, z %.2e, "
        "v1 %.2e, y^(rho)=v2 %.2e, v2 %.2e, free-derivative independence %.2e; a 1e-6 free-input error shows as >= %.2e\n",
        cfg.label.c_str(), ok, singular, unrealizable, w_a, w_u, w_uref, w_z, w_v1, w_top, w_top_v2, w_deriv, min_detect);
    testing::Test::RecordProperty(cfg.label + ": worst y^(rho) - v2", rel_str(w_top));
    testing::Test::RecordProperty(cfg.label + ": worst u", rel_str(std::max(w_u, w_uref)));
    testing::Test::RecordProperty(cfg.label + ": worst z", rel_str(w_z));
  }
}

TEST(QsfEvaluatorSls, DefiningPropertyAtRandomStates) {
  std::uint64_t seed = 77;
  for (const SlsConfig& cfg : sls_configs())
    check_defining_property<SlungLoad, 6>(cfg.model, cfg.orders, "sls " + cfg.label,
                                          [](std::mt19937_64& rng) { return random_sls_state(rng, 0.5); }, realizable,
                                          seed++);
}

// Rotor drag in f(x) (issue 27): the drag-aware QSF keeps the orders and its defining property.
TEST(QsfEvaluatorSls, DefiningPropertyWithRotorDrag) {
  const SlungLoad drag = SlungLoad{}.with_param("rotor_drag", 0.23);
  check_defining_property<SlungLoad, 6>(drag, {6, 6, 2, 2}, "sls centre, rotor_drag 0.23",
                                        [](std::mt19937_64& rng) { return random_sls_state(rng, 0.5); }, realizable, 27);
}

/// Random quadrotor state in moderate flight: tilts ≤ 0.45 rad, rates ≤ 0.75 rad/s, speeds ≤ 1 m/s.
models::Vec<double, 12> random_quadrotor_state(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> pos(-3, 3), ang(-0.45, 0.45), yaw(-3.1, 3.1), vel(-1, 1), rate(-0.75, 0.75);
  models::Vec<double, 12> x;
  for (int i = 0; i < 3; ++i) x(i) = pos(rng);
  x(3) = ang(rng), x(4) = ang(rng), x(5) = yaw(rng);
  for (int i = 6; i < 9; ++i) x(i) = vel(rng);
  for (int i = 9; i < 12; ++i) x(i) = rate(rng);
  return x;
}

// The quadrotor through the same generic machinery: r⟨0⟩ = [2,2,2,2], orders [4,4,2,2].
TEST(QsfEvaluatorQuadrotor, DefiningPropertyAtRandomStates) {
  const models::Quadrotor q{};
  const qsf::Structure S = qsf::analyze(q);
  ASSERT_TRUE(S.supported) << S.diagnostic;
  EXPECT_EQ(S.r0, (std::vector<int>{2, 2, 2, 2}));
  EXPECT_EQ(S.s0, 2);
  EXPECT_TRUE(S.full_linearization);
  auto realizable_q = [](const models::Quadrotor& p, const models::Vec<double, 4>& u) {
    const double W = p.mass * p.g;
    return u(0) >= 0.25 * W && u(0) <= 4.0 * W && u.tail<3>().cwiseAbs().maxCoeff() <= 10.0;
  };
  check_defining_property<models::Quadrotor, 4>(q, {4, 4, 2, 2}, "quadrotor", random_quadrotor_state, realizable_q, 91);
  const models::Quadrotor drag = q.with_param("rotor_drag", 0.23);  // issue 27: same orders with drag
  check_defining_property<models::Quadrotor, 4>(drag, {4, 4, 2, 2}, "quadrotor, rotor_drag 0.23", random_quadrotor_state,
                                                realizable_q, 92);
}

// Accuracy over the wide state box (tilts to 0.9 rad, rates to 1.5 rad/s, random references),
// where D° becomes ill-conditioned: the evaluator's u against the long-double QSF (realizable
// inputs only, as above). The error grows with the condition number of D°; this pins that growth.
TEST(QsfEvaluatorSls, AccuracyTracksConditioningOnWideBox) {
  std::mt19937_64 rng(78);
  std::uniform_real_distribution<double> ref(-1, 1);
  const SlungLoad sls{};
  const qsf::Structure S = qsf::analyze(sls);
  const auto gains = design_gains(S.orders);
  const SlsEval ev(sls, S, gains);
  const IndependentSeries<SlungLoad, 6> ind{sls, S, gains};
  std::vector<double> errs;
  double worst_ratio = 0, worst = 0, worst_cond = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const SlsX x = random_sls_state(rng, 1.0);
    SlsEval::RefDerivs yd;
    for (int i = 0; i < 4; ++i)
      for (int k = 0; k < SlsEval::kRefCols; ++k) yd(i, k) = ref(rng) * (k == 0 ? 3.0 : 1.0);
    SlsEval::Result out;
    try {
      ev.evaluate(x, yd, out);
    } catch (const qsf::QsfError&) {
      continue;
    }
    if (!realizable(sls, out.u)) continue;
    const auto uref = ind.reference_u(x, Eigen::MatrixXd(yd));
    double e = 0;
    for (int j = 0; j < 4; ++j) e = std::max(e, rel(out.u(j), uref(j)));
    errs.push_back(e);
    if (e > worst) {
      worst = e;
      worst_cond = out.condition;
    }
    worst_ratio = std::max(worst_ratio, e / out.condition);
    EXPECT_LT(e, 1e-11 + 1e-11 * out.condition) << "cond " << out.condition << " x = " << x.transpose();
  }
  ASSERT_GE(errs.size(), 150u);
  std::sort(errs.begin(), errs.end());
  std::printf("[sls wide box] states=%zu u error vs long double: median %.2e, p90 %.2e, p99 %.2e, max %.2e (cond %.2e); "
              "max err/cond %.2e\n",
              errs.size(), errs[errs.size() / 2], errs[errs.size() * 9 / 10], errs[errs.size() * 99 / 100], worst, worst_cond,
              worst_ratio);
}

// The car through the same generic series (a cross-check of the machinery on a second model).
TEST(QsfEvaluatorCar, DefiningPropertyViaIndependentSeries) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> pos(-5, 5), ang(-1.2, 1.2), ref(-2, 2);
  const KinematicCar car(2.5);
  const qsf::Structure S = qsf::analyze(car);
  const auto gains = design_gains(S.orders);
  const CarEval ev(car, S, gains);
  const IndependentSeries<KinematicCar, 3> ind{car, S, gains};
  double worst = 0;
  int ok = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const Eigen::Vector4d x(pos(rng), pos(rng), ang(rng), ang(rng));
    CarEval::RefDerivs yd;
    for (int i = 0; i < 2; ++i)
      for (int k = 0; k < CarEval::kRefCols; ++k) yd(i, k) = ref(rng);
    CarEval::Result out;
    try {
      ev.evaluate(x, yd, out);
    } catch (const qsf::QsfError&) {
      continue;
    }
    if (out.condition > 1e8) continue;
    ++ok;
    const Eigen::MatrixXd ydm = yd;
    const auto s = ind.closed_loop(x, ydm, out.u);
    const auto uref = ind.reference_u(x, ydm);
    for (int j = 0; j < 2; ++j) worst = std::max({worst, rel(out.u(j), s.U(j)[0]), rel(out.u(j), uref(j))});
    const auto [v2, sc] = s.v2(1, ydm, gains[1]);
    worst = std::max(worst, rel(s.deriv(1, 3), v2, sc));
  }
  EXPECT_GE(ok, 300);
  EXPECT_LT(worst, 1e-9);
  std::printf("[car series] states=%d worst %.2e\n", ok, worst);
}

// ============================================================================================
// Along the closed loop: the error follows exp(A_cl t) z̃(0)
// ============================================================================================

/// y_d(t) = c + a sin(ω t + φ) per output, with exact derivatives of every order.
struct Sinusoid {
  double c, a, w, ph;
  double d(int k, double t) const {
    const double s = a * std::pow(w, k) * std::sin(w * t + ph + k * kPi / 2);
    return k == 0 ? c + s : s;
  }
};
/// A ramp plus a sinusoid (the car's y1 must keep moving: δ₁ ≠ 0).
struct RampSinusoid {
  double slope;
  Sinusoid s;
  double d(int k, double t) const { return s.d(k, t) + (k == 0 ? slope * t : k == 1 ? slope : 0.0); }
};

template <typename Eval, typename Ref>
typename Eval::RefDerivs ref_at(const Ref& ref, double t) {
  typename Eval::RefDerivs yd;
  for (int i = 0; i < Eval::m; ++i)
    for (int k = 0; k < Eval::kRefCols; ++k) yd(i, k) = ref[i].d(k, t);
  return yd;
}

struct LoopCheck {
  bool ok = true;
  std::string why;
  double res_y = 0;  ///< max |e_i(t) − [exp(A t) z̃0]_i| / max(1, max |prediction|)
  double res_z = 0;  ///< same for the evaluator's z̃(t) at the integrated states, all components
  int evaluations = 0;
};

/// RK4 of ẋ = f(x) + G(x)(u_QSF(x, y_d(t)) + bias) over [0, T] in `steps` steps.
template <typename Eval, typename Ref>
LoopCheck closed_loop_check(const Eval& ev, const std::vector<Eigen::VectorXd>& gains, const typename Eval::VecN& x0,
                            const Ref& ref, double T, int steps, const typename Eval::VecM& bias) {
  using VecN = typename Eval::VecN;
  LoopCheck L;
  const auto& model = ev.model();
  typename Eval::Result out;
  auto F = [&](const VecN& x, double t) -> VecN {
    ev.evaluate(x, ref_at<Eval>(ref, t), out);
    ++L.evaluations;
    return models::rhs(model, x, typename Eval::VecM(out.u + bias));
  };
  const Eigen::MatrixXd A = qsf::closed_loop_matrix(gains);
  const int nz = static_cast<int>(A.rows());
  std::vector<int> start;
  {
    int off = 0;
    for (const auto& K : gains) {
      start.push_back(off);
      off += static_cast<int>(K.size());
    }
  }
  try {
    ev.evaluate(x0, ref_at<Eval>(ref, 0.0), out);
    const Eigen::VectorXd z0 = out.z.head(nz);
    std::vector<Eigen::VectorXd> pred, zev;
    std::vector<Eigen::VectorXd> ymeas;
    VecN x = x0;
    const double h = T / steps;
    const int every = std::max(1, steps / 20);
    for (int s = 1; s <= steps; ++s) {
      const double t = (s - 1) * h;
      const VecN k1 = F(x, t);
      const VecN k2 = F(x + 0.5 * h * k1, t + 0.5 * h);
      const VecN k3 = F(x + 0.5 * h * k2, t + 0.5 * h);
      const VecN k4 = F(x + h * k3, t + h);
      x += h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
      if (s % every == 0 || s == steps) {
        const double ts = s * h;
        const Eigen::MatrixXd E = (A * ts).exp();
        pred.push_back(E * z0);
        const auto yd = ref_at<Eval>(ref, ts);
        ev.evaluate(x, yd, out);
        zev.push_back(out.z.head(nz));
        const auto y = model.h(x);
        Eigen::VectorXd e(Eval::m);
        for (int i = 0; i < Eval::m; ++i) e(i) = y(i) - yd(i, 0);
        ymeas.push_back(e);
      }
    }
    // Scales per component over the whole trajectory.
    Eigen::VectorXd scale = Eigen::VectorXd::Ones(nz);
    for (const auto& p : pred) scale = scale.cwiseMax(p.cwiseAbs());
    for (std::size_t q = 0; q < pred.size(); ++q) {
      for (int i = 0; i < Eval::m; ++i)
        L.res_y = std::max(L.res_y, std::abs(ymeas[q](i) - pred[q](start[i])) / scale(start[i]));
      L.res_z = std::max(L.res_z, ((zev[q] - pred[q]).cwiseAbs().cwiseQuotient(scale)).maxCoeff());
    }
  } catch (const qsf::QsfError& e) {
    L.ok = false;
    L.why = std::string(e.what()) + " after " + std::to_string(L.evaluations) + " evaluations";
  }
  return L;
}

TEST(QsfEvaluatorSls, ClosedLoopErrorFollowsLinearDesign) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> small(-0.25, 0.25), vel(-0.5, 0.5), yaw(-1, 1);
  const std::array<Sinusoid, 4> ref = {Sinusoid{0.1, 0.4, 0.8, 0.2}, Sinusoid{-0.2, 0.3, 0.6, 1.1},
                                       Sinusoid{-1.0, 0.2, 1.0, 0.0}, Sinusoid{0.1, 0.3, 0.5, 0.4}};
  for (const SlsConfig& cfg : sls_configs()) {
    SCOPED_TRACE(cfg.label);
    const qsf::Structure S = qsf::analyze(cfg.model);
    ASSERT_TRUE(S.supported);
    const auto gains = design_gains(S.orders, 1.5);
    const SlsEval ev(cfg.model, S, gains);
    double worst_y = 0, worst_z = 0, worst_y_half = 0, min_bias_z = 1e300, min_bias_y = 1e300;
    int trajectories = 0;
    for (int trial = 0; trial < 6; ++trial) {
      // Near the reference: the initial errors are O(0.25) in positions and angles.
      SlsX x = SlsX::Zero();
      for (int i = 0; i < 3; ++i) x(i) = ref[i].d(0, 0) + small(rng);
      for (int i = 3; i < 7; ++i) x(i) = small(rng);
      x(7) = ref[3].d(0, 0) + small(rng);
      for (int i = 8; i < 16; ++i) x(i) = vel(rng);
      // The load output with a massive rod is not flat: its 4-dimensional zero dynamics are
      // unstable and fast (from such states the pitch runs to ±90° within ~0.2 s and the pivot
      // block becomes singular — see ZeroDynamicsOfLoadOutputRunAway), so its horizon is short.
      const bool zero_dynamics = S.zero_dynamics_dim > 0;
      const double T = zero_dynamics ? 0.1 : 0.6;
      const int steps = zero_dynamics ? 80 : 240;
      const LoopCheck a = closed_loop_check(ev, gains, x, ref, T, steps, SlsU::Zero());
      ASSERT_TRUE(a.ok) << a.why << " x0 = " << x.transpose();
      const LoopCheck b = closed_loop_check(ev, gains, x, ref, T, 2 * steps, SlsU::Zero());
      ASSERT_TRUE(b.ok) << b.why;
      worst_y = std::max(worst_y, a.res_y);
      worst_z = std::max(worst_z, a.res_z);
      worst_y_half = std::max({worst_y_half, b.res_y, b.res_z});
      EXPECT_LT(a.res_y, 1e-8);
      EXPECT_LT(a.res_z, 1e-7);
      EXPECT_LT(b.res_y, 1e-8);
      EXPECT_LT(b.res_z, 1e-7);
      // A 1e-5 N m error in τ1 (a free input) must be visible far above the residual.
      if (trial < 2) {
        SlsU bias = SlsU::Zero();
        bias(1) = 1e-5;
        const LoopCheck c = closed_loop_check(ev, gains, x, ref, T, steps, bias);
        ASSERT_TRUE(c.ok) << c.why;
        min_bias_z = std::min(min_bias_z, c.res_z);
        min_bias_y = std::min(min_bias_y, c.res_y);
        EXPECT_GT(c.res_z, 100 * a.res_z);
      }
      ++trajectories;
    }
    std::printf(
        "[sls %s closed loop] trajectories=%d: worst output residual %.2e, z residual %.2e (halved step: %.2e); "
        "with a 1e-5 N m bias in tau1: output %.2e, z %.2e\n",
        cfg.label.c_str(), trajectories, worst_y, worst_z, worst_y_half, min_bias_y, min_bias_z);
    RecordProperty(cfg.label + ": closed-loop z residual", rel_str(worst_z));
  }
}

// The load point with m_C > 0 (orders [4,4,2,2]): the outputs track exactly, but the internal
// (zero) dynamics leave: starting near hover with small errors the tilt grows until the QSF is
// singular. Characterized here, not a defect of the evaluator (the defining property holds up to
// the end: the tracking error follows the design while the attitude diverges).
TEST(QsfEvaluatorSls, ZeroDynamicsOfLoadOutputRunAway) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> small(-0.25, 0.25), vel(-0.5, 0.5);
  const std::array<Sinusoid, 4> ref = {Sinusoid{0.1, 0.4, 0.8, 0.2}, Sinusoid{-0.2, 0.3, 0.6, 1.1},
                                       Sinusoid{-1.0, 0.2, 1.0, 0.0}, Sinusoid{0.1, 0.3, 0.5, 0.4}};
  const SlungLoad load = SlungLoad{}.with_output(SlsOutput::load);
  const qsf::Structure S = qsf::analyze(load);
  ASSERT_EQ(S.zero_dynamics_dim, 4);
  const auto gains = design_gains(S.orders, 1.5);
  const SlsEval ev(load, S, gains);
  const SlungLoad centre = SlungLoad{};
  const qsf::Structure Sc = qsf::analyze(centre);
  const auto gains_c = design_gains(Sc.orders, 1.5);
  const SlsEval evc(centre, Sc, gains_c);
  int diverged = 0;
  double tilt_load = 0, tilt_centre = 0;
  for (int trial = 0; trial < 6; ++trial) {
    SlsX x0 = SlsX::Zero();
    for (int i = 0; i < 3; ++i) x0(i) = ref[i].d(0, 0) + small(rng);
    for (int i = 3; i < 7; ++i) x0(i) = small(rng);
    x0(7) = ref[3].d(0, 0) + small(rng);
    for (int i = 8; i < 16; ++i) x0(i) = vel(rng);
    // Plain RK4 with the same step for both outputs; record the largest roll/pitch reached in 0.6 s.
    auto run = [&](const SlsEval& e, double& tilt) {
      SlsX x = x0;
      SlsEval::Result out;
      const double h = 0.6 / 240;
      auto F = [&](const SlsX& xx, double t) {
        e.evaluate(xx, ref_at<SlsEval>(ref, t), out);
        return models::Vec<double, 16>(models::rhs(e.model(), xx, out.u));
      };
      try {
        for (int s = 0; s < 240; ++s) {
          const double t = s * h;
          const SlsX k1 = F(x, t), k2 = F(x + 0.5 * h * k1, t + 0.5 * h), k3 = F(x + 0.5 * h * k2, t + 0.5 * h),
                     k4 = F(x + h * k3, t + h);
          x += h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
          tilt = std::max({tilt, std::abs(x(5)), std::abs(x(6))});
        }
      } catch (const qsf::QsfError&) {
        return false;
      }
      return true;
    };
    double tl = 0, tc = 0;
    if (!run(ev, tl)) ++diverged;
    EXPECT_TRUE(run(evc, tc)) << "the flat centre output must stay regular from the same state";
    tilt_load = std::max(tilt_load, tl);
    tilt_centre = std::max(tilt_centre, tc);
  }
  std::printf("[sls load output, m_C>0] %d of 6 closed loops became singular within 0.6 s (max tilt %.2f rad); "
              "centre output from the same states: max tilt %.2f rad\n",
              diverged, tilt_load, tilt_centre);
  RecordProperty("load_output_singular_runs", diverged);
  EXPECT_LT(tilt_centre, 1.0);
}

TEST(QsfEvaluatorCar, ClosedLoopErrorFollowsLinearDesign) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> err(-0.3, 0.3), ang(-0.4, 0.4);
  const std::array<RampSinusoid, 2> ref = {RampSinusoid{0.8, Sinusoid{0.0, 0.2, 0.7, 0.0}},
                                           RampSinusoid{0.0, Sinusoid{0.2, 0.5, 0.9, 0.3}}};
  for (double l : {1.0, 2.5}) {
    const KinematicCar car(l);
    const qsf::Structure S = qsf::analyze(car);
    const auto gains = design_gains(S.orders);
    const CarEval ev(car, S, gains);
    double worst_y = 0, worst_z = 0, bias_z = 1e300;
    for (int trial = 0; trial < 10; ++trial) {
      const Eigen::Vector4d x(ref[0].d(0, 0) + err(rng), ref[1].d(0, 0) + err(rng), ang(rng), ang(rng));
      const LoopCheck a = closed_loop_check(ev, gains, x, ref, 1.0, 400, Eigen::Vector2d::Zero());
      ASSERT_TRUE(a.ok) << a.why << " x0 = " << x.transpose();
      worst_y = std::max(worst_y, a.res_y);
      worst_z = std::max(worst_z, a.res_z);
      EXPECT_LT(a.res_y, 1e-9);
      EXPECT_LT(a.res_z, 1e-8);
      if (trial < 2) {
        const LoopCheck c = closed_loop_check(ev, gains, x, ref, 1.0, 400, Eigen::Vector2d(0.0, 1e-5));
        ASSERT_TRUE(c.ok);
        bias_z = std::min(bias_z, c.res_z);
        EXPECT_GT(c.res_z, 100 * a.res_z);
      }
    }
    std::printf("[car l=%.1f closed loop] worst output residual %.2e, z residual %.2e; 1e-5 bias in gamma_phi: z %.2e\n", l,
                worst_y, worst_z, bias_z);
  }
}

// ============================================================================================
// Singular and out-of-chart states
// ============================================================================================

/// Either a QsfError (kind returned) or a finite u; anything else fails the test.
template <typename Eval>
std::optional<qsf::QsfError::Kind> evaluate_kind(const Eval& ev, const typename Eval::VecN& x,
                                                 const typename Eval::RefDerivs& yd, std::string* what = nullptr) {
  typename Eval::Result out;
  try {
    ev.evaluate(x, yd, out);
  } catch (const qsf::QsfError& e) {
    if (what) *what = e.what();
    return e.kind;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "evaluate threw a non-QsfError: " << e.what() << " at x = " << x.transpose();
    return std::nullopt;
  }
  for (int j = 0; j < Eval::m; ++j) EXPECT_TRUE(std::isfinite(out.u(j))) << "u(" << j << ") = " << out.u(j) << " at x = " << x.transpose();
  EXPECT_TRUE(std::isfinite(out.sigma_min));
  return std::nullopt;
}

bool is_singular(std::optional<qsf::QsfError::Kind> k) {
  return k && (*k == qsf::QsfError::Kind::singular_pivot_block || *k == qsf::QsfError::Kind::singular_decoupling);
}

TEST(QsfEvaluatorErrors, SlsChartAndSingularities) {
  const SlungLoad sls{};
  const qsf::Structure S = qsf::analyze(sls);
  const SlsEval ev(sls, S, design_gains(S.orders));
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> ref(-1, 1);
  for (int trial = 0; trial < 20; ++trial) {
    SlsX x = random_sls_state(rng);
    SlsEval::RefDerivs yd;
    for (int i = 0; i < 4; ++i)
      for (int k = 0; k < SlsEval::kRefCols; ++k) yd(i, k) = ref(rng);
    for (double sgn : {1.0, -1.0}) {
      std::string what;
      SlsX xt = x;
      xt(6) = sgn * kPi / 2;  // cos θ = 0
      auto k = evaluate_kind(ev, xt, yd, &what);
      ASSERT_TRUE(k.has_value());
      EXPECT_EQ(*k, qsf::QsfError::Kind::chart);
      EXPECT_NE(what.find("cos θ = 0"), std::string::npos) << what;
      SlsX xb = x;
      xb(4) = sgn * kPi / 2;  // cos β = 0
      k = evaluate_kind(ev, xb, yd, &what);
      ASSERT_TRUE(k.has_value());
      EXPECT_EQ(*k, qsf::QsfError::Kind::chart);
      EXPECT_NE(what.find("cos β = 0"), std::string::npos) << what;
      SlsX xf = x;
      xf(5) = sgn * kPi / 2;  // φ = ±π/2: ψ no longer sees τ3, thrust horizontal
      k = evaluate_kind(ev, xf, yd, &what);
      EXPECT_TRUE(is_singular(k)) << "phi = pi/2 gave " << (k ? static_cast<int>(*k) : -1) << " " << what;
    }
  }
}

TEST(QsfEvaluatorErrors, CarSingularities) {
  for (double l : {1.0, 2.5}) {
    const KinematicCar car(l);
    const qsf::Structure S = qsf::analyze(car);
    const CarEval ev(car, S, design_gains(S.orders));
    std::mt19937_64 rng(4);
    std::uniform_real_distribution<double> pos(-3, 3), ang(-1.2, 1.2), ref(-1, 1);
    for (int trial = 0; trial < 50; ++trial) {
      Eigen::Vector4d x(pos(rng), pos(rng), ang(rng), ang(rng));
      CarEval::RefDerivs yd;
      for (int i = 0; i < 2; ++i)
        for (int k = 0; k < CarEval::kRefCols; ++k) yd(i, k) = ref(rng);
      // δ₁ = ẏ_d1 + k (y1 − y_d1) = 0 with ẏ_d1 = 0 and y1 = y_d1: the car stands still.
      CarEval::RefDerivs y0 = yd;
      y0(0, 1) = 0.0;
      y0(0, 0) = x(0);
      std::string what;
      auto k = evaluate_kind(ev, x, y0, &what);
      ASSERT_TRUE(k.has_value()) << "delta_1 = 0 was not reported";
      EXPECT_EQ(*k, qsf::QsfError::Kind::singular_decoupling) << what;
      // cos φ = 0: outside the chart (tan φ).
      Eigen::Vector4d xp = x;
      xp(3) = (trial % 2 ? 1 : -1) * kPi / 2;
      k = evaluate_kind(ev, xp, yd, &what);
      ASSERT_TRUE(k.has_value());
      EXPECT_EQ(*k, qsf::QsfError::Kind::chart);
      // cos θ = 0: v = δ₁ / cos θ has no solution.
      Eigen::Vector4d xt = x;
      xt(2) = (trial % 2 ? 1 : -1) * kPi / 2;
      k = evaluate_kind(ev, xt, yd, &what);
      EXPECT_TRUE(k.has_value()) << "cos theta = 0 was not reported";
      EXPECT_NE(k.value_or(qsf::QsfError::Kind::chart), qsf::QsfError::Kind::chart);
    }
  }
}

TEST(QsfEvaluatorErrors, NeverNonFiniteNearSingularSets) {
  // Approach every singular set; each evaluation must either throw a QsfError or give a finite u.
  const std::vector<double> eps = {0.0, 1e-15, -1e-15, 1e-12, -1e-12, 1e-9, -1e-9, 1e-6, -1e-6, 1e-3, -1e-3};
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> ref(-1, 1);
  int thrown = 0, finite = 0;
  {
    const SlungLoad sls{};
    const qsf::Structure S = qsf::analyze(sls);
    const SlsEval ev(sls, S, design_gains(S.orders));
    for (int trial = 0; trial < 6; ++trial) {
      const SlsX x = random_sls_state(rng);
      SlsEval::RefDerivs yd;
      for (int i = 0; i < 4; ++i)
        for (int k = 0; k < SlsEval::kRefCols; ++k) yd(i, k) = ref(rng);
      for (int idx : {4, 5, 6})
        for (double e : eps) {
          SlsX xs = x;
          xs(idx) = kPi / 2 + e;
          (evaluate_kind(ev, xs, yd) ? thrown : finite)++;
        }
      // Free fall: v₁ of P3 equal to g removes the thrust (the rod carries no tension).
      SlsEval::RefDerivs yf = yd;
      SlsEval::Result out;
      try {
        ev.evaluate(x, yd, out);
      } catch (const qsf::QsfError&) {
        continue;
      }
      ASSERT_EQ(S.independent.at(0), 2);  // row 0 of v₁ is P3
      for (double e : eps) {
        // P3 chain: v₁ = y_d3'' + K z̃ → shift y_d3'' so that v₁ = g + e
        yf(2, 2) = yd(2, 2) + (sls.g + e - out.v1(0, 0));
        (evaluate_kind(ev, x, yf) ? thrown : finite)++;
      }
    }
  }
  {
    const KinematicCar car(1.0);
    const qsf::Structure S = qsf::analyze(car);
    const CarEval ev(car, S, design_gains(S.orders));
    for (int trial = 0; trial < 20; ++trial) {
      const Eigen::Vector4d x(ref(rng), ref(rng), ref(rng), ref(rng));
      CarEval::RefDerivs yd;
      for (int i = 0; i < 2; ++i)
        for (int k = 0; k < CarEval::kRefCols; ++k) yd(i, k) = ref(rng);
      for (double e : eps) {
        for (int idx : {2, 3}) {
          Eigen::Vector4d xs = x;
          xs(idx) = kPi / 2 + e;
          (evaluate_kind(ev, xs, yd) ? thrown : finite)++;
        }
        CarEval::RefDerivs y0 = yd;  // δ₁ = e
        y0(0, 1) = e;
        y0(0, 0) = x(0);
        (evaluate_kind(ev, x, y0) ? thrown : finite)++;
      }
    }
  }
  std::printf("[near singular] thrown=%d finite=%d\n", thrown, finite);
  EXPECT_GT(thrown, 0);
  EXPECT_GT(finite, 0);
}

}  // namespace
