// qsf/qsfa.hpp — the QSF algorithm's structure analysis (thesis ch. 4, §4.1–4.2), by machine.
//
// analyze(model) works for any control-affine model (models/model_base.hpp). At several
// randomized generic states (which must agree) it
//   1. finds r⟨0⟩ and D⟨0⟩ (4.2): output derivatives along the flow of a constant input, seen
//      as Taylor coefficients; y_i^(k) − y_i^(k)|_{u+e_j} is exactly D⟨0⟩_ij at k = r⟨0⟩_i and
//      exactly zero below (relative-degree structure), so "depends on u" is a relative test;
//   2. ranks D⟨0⟩ by SVD (relative tolerance) and splits rows into independent ỹ⟨0⟩ and dependent
//      ŷ⟨0⟩ (4.4)–(4.6), choosing the rows and pivot inputs best conditioned at the model's nominal
//      state (so that, e.g., the SLS eliminates ū through P₃ as the thesis does, not through P₁);
//   3. eliminates the pivot inputs through ỹ^(r) = v₁(t) for a generic polynomial v₁(t) and finds
//      r⟨1⟩ and D⟨1⟩ for the dependent rows against the free inputs (4.7)–(4.9);
//   4. reports total orders, Σρ vs n (full linearization or the zero-dynamics dimension), or a
//      diagnostic when a row never sees the input, the indices disagree, or more steps are needed.
#pragma once

#include "qsf/flow.hpp"
#include "qsf/structure.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>

namespace qsf {

struct AnalysisOptions {
  int generic_points = 4;     ///< randomized states that must agree
  unsigned seed = 20261212;   ///< for the generic states and v₁ polynomials
  double dependence_tol = 1e-8;  ///< relative size below which a Taylor coefficient difference is zero
  double rank_tol = 1e-9;        ///< relative singular-value tolerance
  double state_box = 0.7;        ///< generic states uniform in [−box, box]^n
};

namespace detail {

/// The number of singular values above tol·σ_max (qsf/qsfa.cpp: compiled once, not in
/// every file that includes this header).
int numeric_rank(const Eigen::MatrixXd& A, double tol);
std::vector<std::vector<double>> to_rows(const Eigen::MatrixXd& A);

/// Is coefficient difference d significant next to values of size a and b?
inline bool significant(double d, double a, double b, double tol) {
  return std::abs(d) > tol * std::max({std::abs(a), std::abs(b), 1e-300}) && d != 0.0;
}

}  // namespace detail

template <typename Model>
class StructureAnalyzer {
 public:
  static constexpr int n = Model::n;
  static constexpr int m = Model::m;
  static constexpr int K = n + 2;  ///< highest derivative examined (relative degrees ≤ n)
  using T = FlowTypes<Model, K>;
  using VecN = models::Vec<double, n>;
  using VecM = models::Vec<double, m>;

  StructureAnalyzer(const Model& model, AnalysisOptions opt) : model_(model), opt_(opt), rng_(opt.seed) {}

  Structure run() {
    Structure S;
    S.n = n;
    S.m = m;
    std::vector<VecN> pts = generic_states();
    for (const auto& x : pts) S.generic_points.emplace_back(x.data(), x.data() + n);

    // ---- step 0: r⟨0⟩ and D⟨0⟩ at every point --------------------------------------
    std::vector<Eigen::MatrixXd> D0s;
    for (std::size_t p = 0; p < pts.size(); ++p) {
      std::vector<int> r;
      Eigen::MatrixXd D;
      std::string why;
      if (!step0(pts[p], r, D, why)) {
        S.diagnostic = why;
        return S;
      }
      if (p == 0) {
        S.r0 = r;
      } else if (r != S.r0) {
        S.diagnostic = "characteristic indices r<0> differ between generic points; the analysis cannot decide";
        return S;
      }
      D0s.push_back(D);
    }
    S.D0 = detail::to_rows(D0s[0]);
    S.s0 = detail::numeric_rank(D0s[0], opt_.rank_tol);
    for (const auto& D : D0s)
      if (detail::numeric_rank(D, opt_.rank_tol) != S.s0) {
        S.diagnostic = "rank of D<0> differs between generic points; the analysis cannot decide";
        return S;
      }

    // ---- split rows and inputs, best conditioned at the nominal state ----------------
    choose_elimination(S, D0s[0]);
    S.steps = 1;
    if (S.s0 == m) {  // static feedback linearization: nothing dependent
      S.orders = S.r0;
      finish(S);
      return S;
    }

    // ---- step 1: r⟨1⟩, D⟨1⟩ along the constrained flow --------------------------------
    std::vector<Eigen::MatrixXd> D1s;
    for (std::size_t p = 0; p < pts.size(); ++p) {
      std::vector<int> top;
      Eigen::MatrixXd D1;
      std::string why;
      if (!step1(S, pts[p], top, D1, why)) {
        S.diagnostic = why;
        return S;
      }
      std::vector<int> r1(top.size());
      for (std::size_t a = 0; a < top.size(); ++a) r1[a] = top[a] - S.r0[S.dependent[a]];
      if (p == 0) {
        S.r1 = r1;
      } else if (r1 != S.r1) {
        S.diagnostic = "indices r<1> differ between generic points; the analysis cannot decide";
        return S;
      }
      D1s.push_back(D1);
    }
    S.D1 = detail::to_rows(D1s[0]);
    S.s1 = detail::numeric_rank(D1s[0], opt_.rank_tol);
    S.orders = S.r0;
    for (std::size_t a = 0; a < S.dependent.size(); ++a) S.orders[S.dependent[a]] = S.r0[S.dependent[a]] + S.r1[a];
    S.steps = 2;
    if (S.s1 < static_cast<int>(S.dependent.size())) {
      std::ostringstream os;
      os << "D<1> has rank " << S.s1 << " < " << S.dependent.size()
         << ": dependent rows remain, further elimination steps are needed (thesis, cases after (4.9)); "
            "the evaluator supports one elimination step only";
      S.diagnostic = os.str();
      S.order_sum = 0;
      for (int o : S.orders) S.order_sum += o;
      return S;
    }
    finish(S);
    return S;
  }

 private:
  void finish(Structure& S) const {
    S.order_sum = 0;
    for (int o : S.orders) S.order_sum += o;
    S.full_linearization = S.order_sum == n;
    S.zero_dynamics_dim = n - S.order_sum;
    S.supported = S.order_sum <= n;
    if (S.order_sum > n) S.diagnostic = "total orders exceed the state dimension; the analysis is inconsistent";
  }

  std::vector<VecN> generic_states() {
    std::uniform_real_distribution<double> U(-opt_.state_box, opt_.state_box);
    std::vector<VecN> pts;
    int guard = 0;
    while (static_cast<int>(pts.size()) < opt_.generic_points && guard++ < 1000) {
      VecN x;
      for (int i = 0; i < n; ++i) x(i) = U(rng_);
      if (!model_.chart_violation(x)) pts.push_back(x);
    }
    return pts;
  }

  /// Normalized Taylor coefficients of y along the flow with constant u, to order K.
  typename T::YJ outputs_constant_input(const VecN& x, const VecM& u) const {
    typename T::XJ X;
    constant_input_flow<Model, K>(model_, x, u, K, X);
    return model_.h(X);
  }

  bool step0(const VecN& x, std::vector<int>& r, Eigen::MatrixXd& D, std::string& why) {
    std::normal_distribution<double> N01;
    VecM u0;
    for (int j = 0; j < m; ++j) u0(j) = N01(rng_);
    const typename T::YJ Y0 = outputs_constant_input(x, u0);
    std::vector<typename T::YJ> Yj(m);
    for (int j = 0; j < m; ++j) Yj[j] = outputs_constant_input(x, u0 + VecM::Unit(j));
    r.assign(m, -1);
    D = Eigen::MatrixXd::Zero(m, m);
    for (int i = 0; i < m; ++i) {
      for (int k = 1; k <= K && r[i] < 0; ++k) {
        for (int j = 0; j < m; ++j)
          if (detail::significant(Yj[j](i).a[k] - Y0(i).a[k], Y0(i).a[k], Yj[j](i).a[k], opt_.dependence_tol)) r[i] = k;
      }
      if (r[i] < 0) {
        why = "output " + std::to_string(i) + " does not depend on the input up to derivative " + std::to_string(K) +
              " (structurally zero row of D<0>): it is not a valid output for the QSF";
        return false;
      }
      for (int j = 0; j < m; ++j) D(i, j) = (Yj[j](i).a[r[i]] - Y0(i).a[r[i]]) * factorial(r[i]);
    }
    return true;
  }

  /// Rows and pivot columns by greedy rank increase, ordered by size at the nominal state.
  void choose_elimination(Structure& S, const Eigen::MatrixXd& Dgeneric) {
    Eigen::MatrixXd Dnom = Dgeneric;
    const VecN xn = model_.nominal_state();
    if (!model_.chart_violation(xn)) {
      std::vector<int> r;
      Eigen::MatrixXd D;
      std::string why;
      if (step0(xn, r, D, why) && r == S.r0) Dnom = D;
    }
    auto order_by = [](const Eigen::VectorXd& score) {
      std::vector<int> idx(score.size());
      for (int i = 0; i < score.size(); ++i) idx[i] = i;
      std::stable_sort(idx.begin(), idx.end(), [&](int a, int b) { return score(a) > score(b); });
      return idx;
    };
    // Independent rows.
    Eigen::VectorXd rown(m);
    for (int i = 0; i < m; ++i) rown(i) = Dnom.row(i).norm();
    S.independent.clear();
    for (int i : order_by(rown)) {
      if (static_cast<int>(S.independent.size()) == S.s0) break;
      std::vector<int> trial = S.independent;
      trial.push_back(i);
      Eigen::MatrixXd sub(trial.size(), m), subn(trial.size(), m);
      for (std::size_t a = 0; a < trial.size(); ++a) {
        sub.row(a) = Dgeneric.row(trial[a]);
        subn.row(a) = Dnom.row(trial[a]);
      }
      if (detail::numeric_rank(sub, opt_.rank_tol) == static_cast<int>(trial.size())) S.independent = trial;
    }
    std::sort(S.independent.begin(), S.independent.end());
    S.dependent.clear();
    for (int i = 0; i < m; ++i)
      if (std::find(S.independent.begin(), S.independent.end(), i) == S.independent.end()) S.dependent.push_back(i);
    // Pivot inputs among the columns of D̃ (independent rows).
    Eigen::MatrixXd Dt(S.s0, m), Dtn(S.s0, m);
    for (int a = 0; a < S.s0; ++a) {
      Dt.row(a) = Dgeneric.row(S.independent[a]);
      Dtn.row(a) = Dnom.row(S.independent[a]);
    }
    Eigen::VectorXd coln(m);
    for (int j = 0; j < m; ++j) coln(j) = Dtn.col(j).norm();
    S.pivot_inputs.clear();
    for (int j : order_by(coln)) {
      if (static_cast<int>(S.pivot_inputs.size()) == S.s0) break;
      std::vector<int> trial = S.pivot_inputs;
      trial.push_back(j);
      Eigen::MatrixXd sub(S.s0, trial.size());
      for (std::size_t b = 0; b < trial.size(); ++b) sub.col(b) = Dt.col(trial[b]);
      if (detail::numeric_rank(sub, opt_.rank_tol) == static_cast<int>(trial.size())) S.pivot_inputs = trial;
    }
    std::sort(S.pivot_inputs.begin(), S.pivot_inputs.end());
    S.free_inputs.clear();
    for (int j = 0; j < m; ++j)
      if (std::find(S.pivot_inputs.begin(), S.pivot_inputs.end(), j) == S.pivot_inputs.end()) S.free_inputs.push_back(j);
  }

  bool step1(const Structure& S, const VecN& x, std::vector<int>& top, Eigen::MatrixXd& D1, std::string& why) {
    const Elimination<m> E = make_elimination<m>(S);
    const auto G0 = model_.G(x);
    // D̃_p(x) from step 0 at this point.
    std::vector<int> r;
    Eigen::MatrixXd D;
    if (!step0(x, r, D, why)) return false;
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, m, m> Dp(E.s0, E.s0);
    for (int a = 0; a < E.s0; ++a)
      for (int b = 0; b < E.s0; ++b) Dp(a, b) = D(E.rows[a], E.pivots[b]);
    Eigen::PartialPivLU<decltype(Dp)> lu(Dp);
    // A generic polynomial v₁(t) and generic free inputs.
    std::normal_distribution<double> N01;
    Eigen::Matrix<double, m, K + 1> v1;
    for (int a = 0; a < m; ++a)
      for (int k = 0; k <= K; ++k) v1(a, k) = N01(rng_) / factorial(k);
    VecM w = VecM::Zero();
    for (int f = 0; f < E.nfree; ++f) w(E.free[f]) = N01(rng_);
    const int ku = K - E.rmax;
    typename T::XJ X;
    typename T::UJ U;
    constrained_flow<Model, K>(model_, E, x, G0, lu, v1, w, ku, K, X, U);
    const typename T::YJ Y0 = model_.h(X);
    std::vector<typename T::YJ> Yl(E.nfree);
    for (int f = 0; f < E.nfree; ++f) {
      VecM wl = w;
      wl(E.free[f]) += 1.0;
      constrained_flow<Model, K>(model_, E, x, G0, lu, v1, wl, ku, K, X, U);
      Yl[f] = model_.h(X);
    }
    const int ndep = static_cast<int>(S.dependent.size());
    top.assign(ndep, -1);
    D1 = Eigen::MatrixXd::Zero(ndep, E.nfree);
    // Outputs are exact up to coefficient ku + min r⟨0⟩ (U beyond ku is held at zero).
    int rmin = K;
    for (int i = 0; i < m; ++i) rmin = std::min(rmin, S.r0[i]);
    const int exact_to = std::min(K, ku + rmin);
    for (int a = 0; a < ndep; ++a) {
      const int i = S.dependent[a];
      for (int k = S.r0[i]; k <= exact_to && top[a] < 0; ++k)
        for (int f = 0; f < E.nfree; ++f)
          if (detail::significant(Yl[f](i).a[k] - Y0(i).a[k], Y0(i).a[k], Yl[f](i).a[k], opt_.dependence_tol)) top[a] = k;
      if (top[a] < 0) {
        why = "dependent output " + std::to_string(i) + " does not see the free inputs up to derivative " +
              std::to_string(exact_to) + " after eliminating the independent rows: not decidable at this order";
        return false;
      }
      for (int f = 0; f < E.nfree; ++f) D1(a, f) = (Yl[f](i).a[top[a]] - Y0(i).a[top[a]]) * factorial(top[a]);
    }
    return true;
  }

 public:
  template <int M>
  static Elimination<M> make_elimination(const Structure& S) {
    Elimination<M> E;
    E.s0 = S.s0;
    for (int a = 0; a < S.s0; ++a) {
      E.rows[a] = S.independent[a];
      E.r[a] = S.r0[S.independent[a]];
      E.pivots[a] = S.pivot_inputs[a];
      E.rmax = std::max(E.rmax, E.r[a]);
    }
    E.nfree = static_cast<int>(S.free_inputs.size());
    for (int f = 0; f < E.nfree; ++f) E.free[f] = S.free_inputs[f];
    return E;
  }

 private:
  const Model& model_;
  AnalysisOptions opt_;
  std::mt19937 rng_;
};

/// Structure analysis of any control-affine model (see the file comment).
template <typename Model>
Structure analyze(const Model& model, AnalysisOptions opt = {}) {
  return StructureAnalyzer<Model>(model, opt).run();
}

}  // namespace qsf
