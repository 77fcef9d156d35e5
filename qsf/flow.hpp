// qsf/flow.hpp — Taylor series of a control-affine flow, free or constrained by the QSF.
//
// With X(t) = Σ X_k t^k and U(t) = Σ U_k t^k, ẋ = f(x) + G(x)u gives the recurrence
//     X_{j+1} = [f(X) + G(X) U]_j / (j + 1),
// and coefficient j of the right-hand side only needs X_0 … X_j, U_0 … U_j (so higher,
// still-unknown coefficients may hold anything).
//
// Constrained flow (the heart of the QSF, thesis ch. 4, (5.20)–(5.26), (6.14)–(6.17)):
// the input is chosen, coefficient by coefficient, so that every independent output satisfies
//     y_i^(r_i)(t) = v₁,i(t)                      (ỹ⟨0⟩^(r) = v₁ along t)
// while the free input directions are held at w. Because y_i first sees u at derivative r_i,
// its coefficient [r_i + k] is affine in U_k with slope D̃_i(x₀)·k!/(r_i + k)!, and U_k enters no
// lower coefficient. So each U_k is found from a provisional propagation with the pivot part
// of U_k at zero, one small linear solve with D̃_p(x₀), and an exact linear correction of
// X_{k+1} by G(x₀)δU_k/(k+1) — no iteration, no finite differences.
#pragma once

#include "models/model_base.hpp"
#include "qsf/jet.hpp"

#include <Eigen/LU>

#include <array>
#include <type_traits>
#include <utility>

namespace qsf {

/// Runtime description of the elimination used by the constrained flow (from a Structure),
/// stored in fixed arrays so that hot paths never allocate.
template <int M>
struct Elimination {
  int s0 = 0;                      ///< number of independent rows = pivot inputs
  std::array<int, M> rows{};       ///< independent outputs
  std::array<int, M> r{};          ///< r⟨0⟩ of each independent row
  std::array<int, M> pivots{};     ///< pivot inputs
  int nfree = 0;
  std::array<int, M> free{};       ///< free inputs
  int rmax = 0;                    ///< max r over the independent rows
};

/// Factorials 0! … 40! as doubles.
inline double factorial(int k) {
  double f = 1.0;
  for (int i = 2; i <= k; ++i) f *= i;
  return f;
}

/// S is the coefficient scalar: double for evaluation, qsf::trace::Sym when the QSF program is
/// recorded for code generation (qsf/trace.hpp).
template <typename Model, int N, typename S = double>
struct FlowTypes {
  static constexpr int n = Model::n;
  static constexpr int m = Model::m;
  using J = Jet<S, N>;
  using XJ = models::Vec<J, n>;
  using UJ = models::Vec<J, m>;
  using YJ = models::Vec<J, m>;
};

/// X_{j+1} = [f(X) + G(X)U]_j / (j+1), evaluated on jets truncated to order j: coefficient j
/// needs nothing higher, and a Jet<double, j> product costs (j+1)(j+2)/2 instead of (N+1)(N+2)/2.
template <typename Model, int N, int J, typename S>
void taylor_step_truncated(const Model& model, typename FlowTypes<Model, N, S>::XJ& X,
                           const typename FlowTypes<Model, N, S>::UJ& U) {
  using T = FlowTypes<Model, N, S>;
  using JJ = Jet<S, J>;
  models::Vec<JJ, T::n> Xt;
  models::Vec<JJ, T::m> Ut;
  for (int i = 0; i < T::n; ++i)
    for (int k = 0; k <= J; ++k) Xt(i).a[k] = X(i).a[k];
  for (int i = 0; i < T::m; ++i)
    for (int k = 0; k <= J; ++k) Ut(i).a[k] = U(i).a[k];
  const models::Vec<JJ, T::n> dx = models::rhs(model, Xt, Ut);
  constexpr double inv = 1.0 / static_cast<double>(J + 1);
  for (int i = 0; i < T::n; ++i) X(i).a[J + 1] = dx(i).a[J] * inv;
}

/// Calls f(std::integral_constant<int, J>{}) for the runtime order j ∈ [0, Max].
template <int Max, int J = 0, typename F>
void dispatch_order(int j, F&& f) {
  if constexpr (J <= Max) {
    if (j == J) return f(std::integral_constant<int, J>{});
    return dispatch_order<Max, J + 1>(j, std::forward<F>(f));
  }
}

/// Output coefficients Y_0 … Y_J of y = h(X), computed on jets truncated to order J (coefficients
/// above J in Y are left unchanged).
template <typename Model, int N, typename S = double>
void output_coefficients(const Model& model, const typename FlowTypes<Model, N, S>::XJ& X, int order,
                         typename FlowTypes<Model, N, S>::YJ& Y) {
  using T = FlowTypes<Model, N, S>;
  if constexpr (N > 8) {
    Y = model.h(X);
  } else {
    dispatch_order<N>(order, [&](auto Jc) {
      constexpr int J = decltype(Jc)::value;
      models::Vec<Jet<S, J>, T::n> Xt;
      for (int i = 0; i < T::n; ++i)
        for (int k = 0; k <= J; ++k) Xt(i).a[k] = X(i).a[k];
      const models::Vec<Jet<S, J>, T::m> yt = model.h(Xt);
      for (int i = 0; i < T::m; ++i)
        for (int k = 0; k <= J; ++k) Y(i).a[k] = yt(i).a[k];
    });
  }
}

/// X_{j+1} = [f(X) + G(X)U]_j / (j+1), 0 ≤ j < N.
template <typename Model, int N, typename S = double>
void taylor_step(const Model& model, typename FlowTypes<Model, N, S>::XJ& X,
                 const typename FlowTypes<Model, N, S>::UJ& U, int j) {
  if constexpr (N <= 8) {
    dispatch_order<N - 1>(j, [&](auto Jc) { taylor_step_truncated<Model, N, decltype(Jc)::value, S>(model, X, U); });
  } else {  // high orders (structure analysis only): one instantiation, full-order jets
    using T = FlowTypes<Model, N, S>;
    const typename T::XJ dx = models::rhs(model, X, U);
    const double inv = 1.0 / static_cast<double>(j + 1);
    for (int i = 0; i < T::n; ++i) X(i).a[j + 1] = dx(i).a[j] * inv;
  }
}

/// Set X to the constant x0 (all higher coefficients zero).
template <typename Model, int N, typename S>
void seed_state(const models::Vec<S, Model::n>& x0, typename FlowTypes<Model, N, S>::XJ& X) {
  for (int i = 0; i < Model::n; ++i) X(i) = Jet<S, N>(x0(i));
}

/// Free flow with a constant input u: fills X_0 … X_{order}.
template <typename Model, int N, typename S>
void constant_input_flow(const Model& model, const models::Vec<S, Model::n>& x0,
                         const models::Vec<double, Model::m>& u, int order,
                         typename FlowTypes<Model, N, S>::XJ& X) {
  using T = FlowTypes<Model, N, S>;
  seed_state<Model, N, S>(x0, X);
  typename T::UJ U;
  for (int i = 0; i < T::m; ++i) U(i) = Jet<S, N>(S(u(i)));
  for (int j = 0; j < order; ++j) taylor_step<Model, N, S>(model, X, U, j);
}

/// The substitutions of an LU solve, in place on the permuted right-hand side b: unit-lower, then
/// upper by multiplying with inv(i) = 1/U(i, i). One body for the evaluator (PivotSolve) and the
/// recorded program (qsf/codegen.hpp, LuSolve), so that both perform the same operations in the same
/// order and round alike.
template <typename Mat, typename Inv, typename Vec>
void lu_substitute(const Mat& LU, int s0, Inv&& inv, Vec& b) {
  for (int i = 0; i < s0; ++i)
    for (int r = i + 1; r < s0; ++r) b(r) -= b(i) * LU(r, i);
  for (int i = s0 - 1; i >= 0; --i) {
    b(i) *= inv(i);
    for (int r = 0; r < i; ++r) b(r) -= b(i) * LU(r, i);
  }
}

/// D̃_p⁻¹ b from Eigen::PartialPivLU's factors (P D̃_p = L U): the permutation, unit-lower then upper
/// substitution in Eigen's order, but multiplying by the reciprocals of U's diagonal, taken once
/// per evaluation — the constrained flow solves once per Taylor order, each solve on its longest
/// dependency chain, and a division there costs four multiplications' latency.
template <int M>
struct PivotSolve {
  using Mat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, M, M>;
  using Vec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, M, 1>;
  const Mat& LU;
  std::array<int, M> perm{};
  std::array<double, M> inv{};
  explicit PivotSolve(const Eigen::PartialPivLU<Mat>& lu) : LU(lu.matrixLU()) {
    for (int a = 0; a < LU.rows(); ++a) perm[a] = lu.permutationP().indices()(a), inv[a] = 1.0 / LU(a, a);
  }
  Vec solve(const Vec& rhs) const {
    const int s0 = static_cast<int>(LU.rows());
    Vec b(s0);
    for (int a = 0; a < s0; ++a) b(perm[a]) = rhs(a);  // (P rhs)(perm(a)) = rhs(a)
    lu_substitute(LU, s0, [&](int i) { return inv[static_cast<std::size_t>(i)]; }, b);
    return b;
  }
};

/// Constrained flow. Inputs: x0, G0 = G(x0), the LU factors of D̃_p(x0) (s0 × s0, rows in
/// elimination order, columns the pivot inputs), v1(i, k) = k-th normalized coefficient of v₁,i(t)
/// (i over independent rows), the free input values w (held constant), ku = highest U coefficient
/// to determine, and `order` = highest X coefficient to fill. Outputs X and U (U_k = 0 for k > ku
/// apart from the constant free part).
template <typename Model, int N, typename S, typename LU, typename V1>
void constrained_flow(const Model& model, const Elimination<Model::m>& E, const models::Vec<S, Model::n>& x0,
                      const models::Mat<S, Model::n, Model::m>& G0, const LU& Dp_lu, const V1& v1,
                      const models::Vec<double, Model::m>& w, int ku, int order,
                      typename FlowTypes<Model, N, S>::XJ& X, typename FlowTypes<Model, N, S>::UJ& U) {
  using T = FlowTypes<Model, N, S>;
  constexpr int m = T::m;
  seed_state<Model, N, S>(x0, X);
  for (int i = 0; i < m; ++i) U(i) = Jet<S, N>(S(0.0));
  for (int f = 0; f < E.nfree; ++f) U(E.free[f]).a[0] = S(w(E.free[f]));

  using SmallVec = Eigen::Matrix<S, Eigen::Dynamic, 1, 0, m, 1>;
  SmallVec rhs(E.s0), du(E.s0);
  int filled = 0;  // X_0 … X_filled are final
  for (int k = 0; k <= ku; ++k) {
    // Provisional propagation with the pivot part of U_k at zero, far enough to see it.
    const int reach = std::min(k + E.rmax, N);
    for (int j = k; j < reach; ++j) taylor_step<Model, N, S>(model, X, U, j);
    typename T::YJ Y;
    output_coefficients<Model, N, S>(model, X, reach, Y);
    for (int a = 0; a < E.s0; ++a) {
      const int i = E.rows[a], r = E.r[a];
      // (r+k)!/k! · y_[r+k] must equal v₁_[k]; slope in U_k is D̃ (exactly).
      const double scale = factorial(r + k) / factorial(k);
      rhs(a) = v1(a, k) - scale * Y(i).a[r + k];
    }
    du = Dp_lu.solve(rhs);
    const double inv = 1.0 / static_cast<double>(k + 1);
    for (int a = 0; a < E.s0; ++a) {
      const int p = E.pivots[a];
      U(p).a[k] = du(a);
      for (int i = 0; i < T::n; ++i) X(i).a[k + 1] += G0(i, p) * du(a) * inv;  // exact correction
    }
    filled = k + 1;
  }
  // Remaining coefficients with the inputs now fixed.
  for (int j = filled; j < order; ++j) taylor_step<Model, N, S>(model, X, U, j);
}

}  // namespace qsf
