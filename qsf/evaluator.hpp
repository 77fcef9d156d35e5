// qsf/evaluator.hpp — exact evaluation of the quasi-static feedback (QSF) for any model whose
// QSFA structure has one elimination step (thesis ch. 4; car (5.17)–(5.26), SLS (6.14)–(6.17)).
//
// Given the state x, the reference derivatives y_d^(k)(t) and the chain gains, evaluate():
//   1. z̃ of the independent outputs from the drift flow (their derivatives below r⟨0⟩ do not see u);
//   2. v₁ = y_d^(r) + K z̃ and its derivatives by the error recursion ż̃ = A z̃ (5.24)–(5.26), (6.17):
//      v₁^(k) = y_d^(r+k) + K A^k z̃;
//   3. the Taylor series of the constrained flow (qsf/flow.hpp) with the free inputs held at w,
//      for w = 0 and w = e_f: the dependent outputs' top derivatives are exactly affine in w,
//      ŷ^(ρ) = a + B w, B = D⟨1⟩(x, v₁, …);
//   4. v₂ = y_d^(ρ) + K z̃ for the dependent chains (5.22), (6.16) and B w = v₂ − a;
//   5. u(0), affine in w as well, from the same propagations.
// It also returns z̃ (all chains), v₁ and its derivatives, v₂, and σ_min and the condition number of
// D° = [[D̃_p, D̃_f], [0, B]] (pivot, free input columns).
//
// Integral action (a chain's gain vector one longer than its order): the controller state
// ξ_i = ∫ e_i dt joins the chain as its first entry, ζ_i = [ξ_i, e_i, …, e_i^(ρ_i−1)], and the QSF
// makes e_i^(ρ_i) = K_i ζ_i — the same companion recursion one entry longer, so ζ̇ = A_aug ζ exactly.
// ξ is an input of evaluate(); the loop integrates it (verify/loop/closed_loop.hpp).
//
// evaluate() allocates nothing (fixed-size Eigen objects only) and is const, so one evaluator can be
// shared by threads. Outside the model's chart or at a singular D° it throws QsfError naming the
// condition — it never returns NaN or Inf.
#pragma once

#include "qsf/singular_values.hpp"
#include "qsf/compiled.hpp"
#include "qsf/flow.hpp"
#include "qsf/qsfa.hpp"
#include "qsf/structure.hpp"

#include <Eigen/LU>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace qsf {

/// Why the QSF cannot be evaluated at a state.
struct QsfError : std::runtime_error {
  enum class Kind { chart, singular_pivot_block, singular_decoupling, non_finite };
  Kind kind;
  QsfError(Kind k, const std::string& what) : std::runtime_error(what), kind(k) {}
};

template <typename Model, int N>
class QsfEvaluator {
 public:
  static constexpr int n = Model::n;
  static constexpr int m = Model::m;
  static constexpr int kRefCols = 2 * N + 1;  ///< reference derivatives 0 … 2N are accepted
  using Types = FlowTypes<Model, N>;
  using VecN = models::Vec<double, n>;
  using VecM = models::Vec<double, m>;
  /// yd(i, k) = y_d,i^(k)(t), k = 0 … 2N (entries beyond what the structure needs are ignored).
  using RefDerivs = Eigen::Matrix<double, m, kRefCols>;

  struct Result {
    VecM u;                               ///< the QSF input
    VecN z;                               ///< z̃ stacked per output: [e_i, ė_i, …, e_i^(ρ_i−1)]; first nz valid
    int nz = 0;
    VecM xi = VecM::Zero();               ///< the integral states ξ the input was computed with
    Eigen::Matrix<double, m, N + 1> v1;   ///< v1(a, k) = v₁,a^(k) for the independent rows a
    VecM v2;                              ///< v₂ per dependent row (first m − s0 valid)
    models::Mat<double, m, m> D;          ///< D° in (pivot, free) input columns
    double sigma_min = 0, condition = 0;  ///< of D°
    /// Only with evaluate(..., throw_on_singular = false): D° (or its pivot block) is singular to
    /// working precision; u is then zero (not NaN) and must not be used.
    bool singular = false;
  };

  /// Thresholds for "singular to working precision" (relative to the largest singular value).
  static constexpr double kSingularTol = 1e-13;

  /// gains[i] has size ρ_i (the chain of output i; qsf/gains.hpp), or ρ_i + 1 with integral action
  /// on output i (gains[i](0) multiplies ξ_i; the chain gains of the augmented chain).
  QsfEvaluator(const Model& model, const Structure& S, const std::vector<Eigen::VectorXd>& gains)
      : model_(model), S_(S) {
    if (!S.supported || S.steps > 2)
      throw std::invalid_argument("QSF evaluator: structure not supported: " +
                                  (S.diagnostic.empty() ? std::string("more than one elimination step") : S.diagnostic));
    if (S.m != m || S.n != n) throw std::invalid_argument("QSF evaluator: structure belongs to another model");
    if (S.required_jet_order() > N)
      throw std::invalid_argument("QSF evaluator: structure needs jets of order " + std::to_string(S.required_jet_order()) +
                                  ", compiled with " + std::to_string(N));
    if (static_cast<int>(gains.size()) != m) throw std::invalid_argument("QSF evaluator: need one gain vector per output");
    E_ = StructureAnalyzer<Model>::template make_elimination<m>(S);
    ndep_ = static_cast<int>(S.dependent.size());
    for (int a = 0; a < ndep_; ++a) dep_[a] = S.dependent[a];
    for (int i = 0; i < m; ++i) {
      rho_[i] = S.orders[i];
      const int integral = static_cast<int>(gains[i].size()) - rho_[i];
      if (integral != 0 && integral != 1)
        throw std::invalid_argument("QSF evaluator: output " + std::to_string(i) + " needs " + std::to_string(rho_[i]) +
                                    " gains (or " + std::to_string(rho_[i] + 1) + " with integral action), got " +
                                    std::to_string(gains[i].size()));
      integral_[i] = integral == 1;
      kI_(i) = integral ? gains[i](0) : 0.0;
      K_.row(i).setZero();
      K_.row(i).head(rho_[i]) = gains[i].tail(rho_[i]).transpose();
    }
    ku_ = S.input_coefficients_needed();
    rho_max_ = 0;
    for (int i = 0; i < m; ++i) rho_max_ = std::max(rho_max_, rho_[i]);
  }

  const Structure& structure() const { return S_; }
  const Model& model() const { return model_; }
  /// Gains of output i's chain (size ρ_i; ρ_i + 1, the integral gain first, with integral action).
  Eigen::VectorXd gains(int i) const {
    Eigen::VectorXd g(rho_[i] + integral_[i]);
    if (integral_[i]) g(0) = kI_(i);
    g.tail(rho_[i]) = K_.row(i).head(rho_[i]).transpose();
    return g;
  }
  /// Integral action on output i's chain?
  bool has_integral(int i) const { return integral_[i]; }
  bool has_integral() const {
    for (int i = 0; i < m; ++i)
      if (integral_[i]) return true;
    return false;
  }
  /// ζ of a result: per output [ξ_i (with integral action), e_i, …, e_i^(ρ_i−1)]; out has
  /// Σ ρ_i entries plus one per integral chain. Without integral action this is r.z.
  void error_state(const Result& r, double* out) const {
    for (int i = 0, off = 0; i < m; off += rho_[i], ++i) {
      if (integral_[i]) *out++ = r.xi(i);
      for (int k = 0; k < rho_[i]; ++k) *out++ = r.z(off + k);
    }
  }
  /// e_i = y_i − y_d,i of a result (the rate of ξ_i).
  double tracking_error(const Result& r, int i) const {
    int off = 0;
    for (int j = 0; j < i; ++j) off += rho_[j];
    return r.z(off);
  }

  /// What the drift flow and the probe flows u = e_j give (step 1): y(a, k) = normalized
  /// coefficient k ≤ r_a of independent row a along the drift flow, and D̃ (rows a < s0).
  template <typename S>
  struct DriftValues {
    Eigen::Matrix<S, m, N + 1> y;
    Eigen::Matrix<S, m, m> Dt;
  };
  /// What the constrained flows give (step 3): y(a, k) = coefficient k ≤ ρ of dependent row a
  /// for w = 0, top(a, f) = its coefficient ρ for w = e_f, u(j, 0) = u_j(0) for w = 0 and
  /// u(j, 1 + f) for w = e_f.
  template <typename S>
  struct ConstrainedValues {
    Eigen::Matrix<S, m, N + 1> y;
    Eigen::Matrix<S, m, m> top;
    Eigen::Matrix<S, m, m + 1> u;
  };
  static constexpr int kDriftValues = m * (N + 1) + m * m;
  static constexpr int kConstrainedValues = m * (N + 1) + m * m + m * (m + 1);
  static constexpr int kConstrainedInputs = n + n * m + 2 * m * m + m * (N + 1);

  /// Step 1 on scalars S (double; qsf::trace::Sym when recording the program).
  template <typename S>
  void drift_stage(const models::Vec<S, n>& x, DriftValues<S>& d) const {
    using T = FlowTypes<Model, N, S>;
    typename T::XJ X;
    d.y.setConstant(S(0.0));
    d.Dt.setConstant(S(0.0));
    constant_input_flow<Model, N, S>(model_, x, VecM::Zero(), E_.rmax, X);
    const typename T::YJ Y0 = model_.h(X);
    for (int a = 0; a < E_.s0; ++a)
      for (int k = 0; k <= E_.r[a]; ++k) d.y(a, k) = Y0(E_.rows[a]).a[k];
    for (int j = 0; j < m; ++j) {
      constant_input_flow<Model, N, S>(model_, x, VecM::Unit(j), E_.rmax, X);
      const typename T::YJ Yj = model_.h(X);
      for (int a = 0; a < E_.s0; ++a) {
        const int i = E_.rows[a], r = E_.r[a];
        d.Dt(a, j) = (Yj(i).a[r] - Y0(i).a[r]) * factorial(r);
      }
    }
  }

  /// Step 3 on scalars S. G0 = G(x) (always evaluated in double by the caller, so that the
  /// program and the generic path use the same numbers); `pivot_solve.solve(b)` returns D̃_p⁻¹ b;
  /// v1n(a, k) = v₁,a^(k)/k!.
  template <typename S, typename Solve>
  void constrained_stage(const models::Vec<S, n>& x, const models::Mat<S, n, m>& G0, const Solve& pivot_solve,
                         const Eigen::Matrix<S, m, N + 1>& v1n, ConstrainedValues<S>& c) const {
    using T = FlowTypes<Model, N, S>;
    typename T::XJ X;
    typename T::UJ U;
    c.y.setConstant(S(0.0));
    c.top.setConstant(S(0.0));
    c.u.setConstant(S(0.0));
    VecM w = VecM::Zero();
    constrained_flow<Model, N, S>(model_, E_, x, G0, pivot_solve, v1n, w, ku_, rho_max_, X, U);
    const typename T::YJ Yc = model_.h(X);
    for (int a = 0; a < ndep_; ++a)
      for (int k = 0; k <= rho_[dep_[a]]; ++k) c.y(a, k) = Yc(dep_[a]).a[k];
    for (int j = 0; j < m; ++j) c.u(j, 0) = U(j).a[0];
    for (int f = 0; f < E_.nfree; ++f) {
      w.setZero();
      w(E_.free[f]) = 1.0;
      constrained_flow<Model, N, S>(model_, E_, x, G0, pivot_solve, v1n, w, ku_, rho_max_, X, U);
      const typename T::YJ Yf = model_.h(X);
      for (int a = 0; a < ndep_; ++a) c.top(a, f) = Yf(dep_[a]).a[rho_[dep_[a]]];
      for (int j = 0; j < m; ++j) c.u(j, 1 + f) = U(j).a[0];
    }
  }

  /// The stage values as one array (column-major per matrix), the layout of the compiled
  /// program's outputs; unflatten is the inverse.
  template <typename S>
  static void flatten(const DriftValues<S>& d, S* out) {
    out = std::copy(d.y.data(), d.y.data() + d.y.size(), out);
    std::copy(d.Dt.data(), d.Dt.data() + d.Dt.size(), out);
  }
  template <typename S>
  static void flatten(const ConstrainedValues<S>& c, S* out) {
    out = std::copy(c.y.data(), c.y.data() + c.y.size(), out);
    out = std::copy(c.top.data(), c.top.data() + c.top.size(), out);
    std::copy(c.u.data(), c.u.data() + c.u.size(), out);
  }
  static void unflatten(const double* in, DriftValues<double>& d) {
    std::copy(in, in + d.y.size(), d.y.data());
    std::copy(in + d.y.size(), in + d.y.size() + d.Dt.size(), d.Dt.data());
  }
  static void unflatten(const double* in, ConstrainedValues<double>& c) {
    std::copy(in, in + c.y.size(), c.y.data());
    in += c.y.size();
    std::copy(in, in + c.top.size(), c.top.data());
    in += c.top.size();
    std::copy(in, in + c.u.size(), c.u.data());
  }

  /// Use a generated program for the two flow stages. Refused (returns false, the generic path
  /// stays) unless it was generated for this model's dimensions, jet order, parameter values and
  /// structure; the caller (registry::attach_compiled) also checks the output.
  bool use_compiled(const CompiledStages* p) {
    prog_ = nullptr;
    if (!p || p->n != n || p->m != m || p->N != N || p->s0 != E_.s0) return false;
    const models::ParamList params = model_.params();
    if (static_cast<int>(params.size()) != p->nparams) return false;
    for (int k = 0; k < p->nparams; ++k)
      if (params[static_cast<std::size_t>(k)].first != p->param_names[k] ||
          params[static_cast<std::size_t>(k)].second != p->param_values[k])
        return false;
    for (int i = 0; i < m; ++i)
      if (p->orders[i] != rho_[i]) return false;
    for (int a = 0; a < E_.s0; ++a)
      if (p->independent[a] != E_.rows[a] || p->pivots[a] != E_.pivots[a]) return false;
    for (int f = 0; f < E_.nfree; ++f)
      if (p->free_inputs[f] != E_.free[f]) return false;
    prog_ = p;
    return true;
  }
  /// The generated program in use, or nullptr (generic Taylor-mode evaluation).
  const CompiledStages* compiled() const { return prog_; }

  /// G(x), evaluated on jets of order 0: the operations and their order are those of the recorded
  /// programs (scalar, no vectorized Eigen reductions), so the exported C (qsf/export.hpp), which
  /// records G on the same jets, computes bit for bit what the evaluator does.
  models::Mat<double, n, m> g_matrix(const VecN& x) const {
    using J = core::Jet<double, 0>;
    models::Vec<J, n> xj;
    for (int i = 0; i < n; ++i) xj(i) = J(x(i));
    const models::Mat<J, n, m> Gj = model_.G(xj);
    models::Mat<double, n, m> G;
    for (int c = 0; c < m; ++c)
      for (int i = 0; i < n; ++i) G(i, c) = Gj(i, c).a[0];
    return G;
  }

  /// Evaluate the QSF at x. With throw_on_singular = false (domain mapping), a singular D° is
  /// reported through out.singular / out.sigma_min instead of an exception; chart violations
  /// always throw.
  /// xi: the integral states ξ (nullptr: zero; ignored on chains without integral action).
  void evaluate(const VecN& x, const RefDerivs& yd, Result& out, bool throw_on_singular = true,
                const VecM* xi = nullptr) const;

 private:
  static void mark_singular(Result& out) {
    out.singular = true;
    out.u.setZero();
    out.sigma_min = 0;
    out.condition = std::numeric_limits<double>::infinity();
  }

  template <typename LU>
  bool pivot_block_regular(const LU& lu) const {
    const auto& A = lu.matrixLU();
    double dmin = std::numeric_limits<double>::infinity(), dmax = 0;
    for (int a = 0; a < A.rows(); ++a) {
      dmin = std::min(dmin, std::abs(A(a, a)));
      dmax = std::max(dmax, std::abs(A(a, a)));
    }
    return A.rows() == 0 || dmin > kSingularTol * dmax;
  }

  Model model_;
  Structure S_;
  Elimination<m> E_;
  int ndep_ = 0;
  int dep_[m] = {};
  int rho_[m] = {};
  int rho_max_ = 0;
  int ku_ = 0;
  Eigen::Matrix<double, m, N> K_;
  VecM kI_ = VecM::Zero();  ///< integral gains (0 on chains without integral action)
  bool integral_[m] = {};
  const CompiledStages* prog_ = nullptr;
};

// Out of the class, so that `extern template class QsfEvaluator<…>` (generated/registry/shipped.hpp)
// keeps every file that includes this header from instantiating the Taylor-mode flows again: the
// registered models' evaluators are compiled once, in generated/registry/model_<name>.cpp.
template <typename Model, int N>
void QsfEvaluator<Model, N>::evaluate(const VecN& x, const RefDerivs& yd, Result& out, bool throw_on_singular,
                                      const VecM* xi) const {
  out.singular = false;
  out.xi = xi ? *xi : VecM::Zero();
  if (auto why = model_.chart_violation(x)) throw QsfError(QsfError::Kind::chart, "state outside the chart: " + *why);

  // 1. Drift flow (u = 0) and probes u = e_j: derivatives below r, ã, D̃ = [D̃_p D̃_f].
  DriftValues<double> dv;
  if (prog_) {
    double buf[kDriftValues];
    prog_->drift(x.data(), buf);
    unflatten(buf, dv);
    // A pole inside the program (x/0) gives Inf/NaN there; the generic path names it.
    if (!dv.y.allFinite() || !dv.Dt.allFinite()) drift_stage<double>(x, dv);
  } else {
    drift_stage<double>(x, dv);
  }
  const auto& Dt = dv.Dt;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, m, m> Dp(E_.s0, E_.s0);
  for (int a = 0; a < E_.s0; ++a)
    for (int b = 0; b < E_.s0; ++b) Dp(a, b) = Dt(a, E_.pivots[b]);
  const Eigen::PartialPivLU<decltype(Dp)> lu(Dp);
  if (!pivot_block_regular(lu)) {
    if (throw_on_singular)
      throw QsfError(QsfError::Kind::singular_pivot_block,
                     "decoupling block of the independent outputs (D~ on the pivot inputs) singular to working precision");
    mark_singular(out);
    return;
  }

  // 2. z̃ of the independent rows and v₁^(k) by the error recursion; stored normalized in v1n.
  int zoff[m];
  {
    int off = 0;
    for (int i = 0; i < m; ++i) {
      zoff[i] = off;
      off += rho_[i];
    }
    out.nz = off;
  }
  Eigen::Matrix<double, m, N + 1> v1n = Eigen::Matrix<double, m, N + 1>::Zero();
  for (int a = 0; a < E_.s0; ++a) {
    const int i = E_.rows[a], r = E_.r[a];
    Eigen::Matrix<double, N, 1> z = Eigen::Matrix<double, N, 1>::Zero();
    for (int k = 0; k < r; ++k) z(k) = dv.y(a, k) * factorial(k) - yd(i, k);
    out.z.segment(zoff[i], r) = z.head(r);
    double xk = out.xi(i);  // ξ^(k) along the closed loop: ξ̇ = e, so ξ^(k+1) = e^(k)
    for (int k = 0; k <= N; ++k) {
      double ez = kI_(i) * xk;  // e^(r) = K z̃ + k_I ξ along the closed loop (a plain loop: GCC cannot bound r for a vectorized dot)
      for (int c = 0; c < r; ++c) ez += K_(i, c) * z(c);
      out.v1(a, k) = yd(i, r + k) + ez;
      v1n(a, k) = out.v1(a, k) / factorial(k);
      // ζ̇ = A ζ (companion): shift, last entry e^(r)
      xk = z(0);
      for (int c = 0; c + 1 < r; ++c) z(c) = z(c + 1);
      z(r - 1) = ez;
    }
  }

  // 3. Constrained flow for w = 0 and w = e_f.
  ConstrainedValues<double> cv;
  const models::Mat<double, n, m> G0 = g_matrix(x);
  if (prog_) {
    double in[kConstrainedInputs], buf[kConstrainedValues];
    Eigen::Map<VecN> xin(in);
    Eigen::Map<models::Mat<double, n, m>> Gin(in + n);
    Eigen::Map<models::Mat<double, m, m>> P(in + n + n * m), LU(in + n + n * m + m * m);
    Eigen::Map<Eigen::Matrix<double, m, N + 1>> v1in(in + n + n * m + 2 * m * m);
    xin = x;
    Gin = G0;
    P.setZero();
    LU.setZero();
    const auto& perm = lu.permutationP().indices();
    for (int a = 0; a < E_.s0; ++a) P(perm(a), a) = 1.0;  // (P b)(perm(a)) = b(a)
    LU.topLeftCorner(E_.s0, E_.s0) = lu.matrixLU();
    v1in = v1n;
    prog_->constrained(in, buf);
    unflatten(buf, cv);
    if (!cv.y.allFinite() || !cv.top.allFinite() || !cv.u.allFinite())
      constrained_stage<double>(x, G0, PivotSolve<m>(lu), v1n, cv);
  } else {
    constrained_stage<double>(x, G0, PivotSolve<m>(lu), v1n, cv);
  }
  const VecM u0 = cv.u.col(0);
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, m, m> B(ndep_, E_.nfree);
  models::Mat<double, m, m> du;  // du.col(f) = ∂u(0)/∂w_f (exact: u(0) is affine in w)
  for (int f = 0; f < E_.nfree; ++f) {
    for (int a = 0; a < ndep_; ++a) {
      const int r = rho_[dep_[a]];
      B(a, f) = (cv.top(a, f) - cv.y(a, r)) * factorial(r);
    }
    for (int j = 0; j < m; ++j) du(j, f) = cv.u(j, 1 + f) - u0(j);
  }

  // 4. Dependent chains: z̃, v₂ = y_d^(ρ) + K z̃, and B w = v₂ − a.
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, m, 1> rhs(ndep_);
  for (int a = 0; a < ndep_; ++a) {
    const int i = dep_[a], r = rho_[i];
    for (int k = 0; k < r; ++k) out.z(zoff[i] + k) = cv.y(a, k) * factorial(k) - yd(i, k);
    double kz = 0;  // a plain loop (not Eigen's vectorized dot): the exported C repeats this order exactly
    for (int c = 0; c < r; ++c) kz += K_(i, c) * out.z(zoff[i] + c);
    out.v2(a) = yd(i, r) + kz + kI_(i) * out.xi(i);
    rhs(a) = out.v2(a) - cv.y(a, r) * factorial(r);
  }

  // D° in (pivot, free) columns and its conditioning.
  out.D.setZero();
  for (int a = 0; a < E_.s0; ++a) {
    for (int b = 0; b < E_.s0; ++b) out.D(a, b) = Dt(a, E_.pivots[b]);
    for (int f = 0; f < E_.nfree; ++f) out.D(a, E_.s0 + f) = Dt(a, E_.free[f]);
  }
  for (int a = 0; a < ndep_; ++a)
    for (int f = 0; f < E_.nfree; ++f) out.D(E_.s0 + a, E_.s0 + f) = B(a, f);
  const SingularExtremes sv = singular_extremes<m>(out.D);
  out.sigma_min = sv.min;
  out.condition = sv.min > 0 ? sv.max / sv.min : std::numeric_limits<double>::infinity();
  if (!(sv.min > kSingularTol * sv.max)) {
    if (!throw_on_singular) {
      mark_singular(out);
      out.sigma_min = sv.min;
      return;
    }
    throw QsfError(QsfError::Kind::singular_decoupling,
                   "decoupling matrix D° singular to working precision (sigma_min/sigma_max = " +
                       std::to_string(sv.max > 0 ? sv.min / sv.max : 0.0) + ")");
  }

  // 5. Free inputs and u(0).
  out.u = u0;
  if (ndep_ > 0) {
    const Eigen::PartialPivLU<decltype(B)> blu(B);
    const auto wf = blu.solve(rhs).eval();
    for (int f = 0; f < E_.nfree; ++f) out.u += du.col(f) * wf(f);
  }
  for (int j = 0; j < m; ++j)
    if (!std::isfinite(out.u(j))) throw QsfError(QsfError::Kind::non_finite, "QSF input is not finite");
}

}  // namespace qsf
