// qsf/codegen.hpp — generate the compiled QSF program of a model.
//
// Runs the evaluator's two flow stages once on recorded scalars (qsf/trace.hpp) and writes
// them as straight-line C functions plus the qsf::CompiledStages descriptor that ties them to
// the model's name, parameter values, output and structure. Called in the build by the
// generated qsfv_codegen_<model> programs (registry/models.cmake); never edited by hand.
#pragma once

#include "qsf/evaluator.hpp"
#include "qsf/trace.hpp"

#include <Eigen/Core>

#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

namespace qsf {

struct GeneratedProgram {
  std::string source;            ///< a C++ translation unit defining `const qsf::CompiledStages <symbol>`
  trace::Emitted drift, constrained;
};

namespace codegen_detail {

/// D̃_p⁻¹ b from the runtime's LU factors of D̃_p (P D̃_p = L U, Eigen::PartialPivLU), given as
/// recorded inputs and applied as qsf::PivotSolve does (the permutation, then the same
/// lu_substitute), so that the program rounds exactly like the generic evaluator. The permutation enters as a 0/1 matrix: its products and sums are exact.
template <int M>
struct LuSolve {
  Eigen::Matrix<trace::Sym, M, M> P, LU;
  int s0 = 0;
  Eigen::Matrix<trace::Sym, Eigen::Dynamic, 1, 0, M, 1> solve(
      const Eigen::Matrix<trace::Sym, Eigen::Dynamic, 1, 0, M, 1>& rhs) const {
    Eigen::Matrix<trace::Sym, Eigen::Dynamic, 1, 0, M, 1> b(s0);
    for (int a = 0; a < s0; ++a) {
      trace::Sym v(0.0);
      for (int c = 0; c < s0; ++c) v += P(a, c) * rhs(c);
      b(a) = v;
    }
    // 1/U(i, i) recorded where it is first used (and shared after), as PivotSolve takes it once.
    lu_substitute(LU, s0, [&](int i) { return trace::Sym(1.0) / LU(i, i); }, b);
    return b;
  }
};

inline std::string int_array(const std::vector<int>& v) {
  std::string s = "{";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + std::to_string(v[i]);
  return s + (v.empty() ? "0}" : "}");
}

}  // namespace codegen_detail

/// The recording point: a generic state of the analysis (values matter only for branches).
template <int n>
models::Vec<double, n> recording_point(const Structure& S) {
  models::Vec<double, n> x0;
  for (int i = 0; i < n; ++i) x0(i) = S.generic_points.empty() ? 0.0 : S.generic_points[0][static_cast<std::size_t>(i)];
  return x0;
}

/// The evaluator's two flow stages recorded at x0 (the tapes stay at their address while recording).
struct StageTapes {
  trace::Tape drift_tape, constrained_tape;
  std::vector<trace::Sym> drift, constrained;
};

/// Records ev's drift stage (in: x) and constrained stage (in: x, G(x), P, LU, v₁ coefficients in the
/// layout of qsf::CompiledStages::constrained) into `st`.
template <typename Model, int N>
void record_stages(const QsfEvaluator<Model, N>& ev, const models::Vec<double, Model::n>& x0, StageTapes& st) {
  using Eval = QsfEvaluator<Model, N>;
  constexpr int n = Model::n, m = Model::m;
  {
    trace::Recording rec(st.drift_tape);
    models::Vec<trace::Sym, n> x;
    for (int i = 0; i < n; ++i) x(i) = trace::Sym::input(i, x0(i));
    typename Eval::template DriftValues<trace::Sym> d;
    ev.drift_stage(x, d);
    st.drift.resize(Eval::kDriftValues);
    Eval::flatten(d, st.drift.data());
  }
  trace::Recording rec(st.constrained_tape);
  models::Vec<trace::Sym, n> x;
  for (int i = 0; i < n; ++i) x(i) = trace::Sym::input(i, x0(i));
  // G(x) enters as inputs (the runtime evaluates it in double, as the generic path does), except
  // its entries that are constants for every x (structural zeros, 1/J, …): those fold.
  const models::Mat<double, n, m> G0v = ev.model().G(x0);
  const models::Mat<trace::Sym, n, m> Gsym = ev.model().G(x);
  models::Mat<trace::Sym, n, m> G0;
  int next = n;
  for (int c = 0; c < m; ++c)
    for (int i = 0; i < n; ++i, ++next)
      G0(i, c) = Gsym(i, c).is_constant() ? Gsym(i, c) : trace::Sym::input(next, G0v(i, c));
  codegen_detail::LuSolve<m> solve;
  solve.s0 = ev.structure().s0;
  // The permutation as recorded inputs; with one pivot it is always [1], a constant (the Taylor
  // flow solves once per order, and this product would sit on the program's longest chain).
  for (int c = 0; c < m; ++c)
    for (int a = 0; a < m; ++a, ++next)
      solve.P(a, c) = solve.s0 == 1 && a == 0 && c == 0 ? trace::Sym(1.0) : trace::Sym::input(next, a == c ? 1.0 : 0.0);
  for (int c = 0; c < m; ++c)
    for (int a = 0; a < m; ++a) solve.LU(a, c) = trace::Sym::input(next++, a == c ? 1.0 : 0.0);
  Eigen::Matrix<trace::Sym, m, N + 1> v1n;
  for (int k = 0; k <= N; ++k)
    for (int a = 0; a < m; ++a) v1n(a, k) = trace::Sym::input(next++, 0.0);
  typename Eval::template ConstrainedValues<trace::Sym> c;
  ev.constrained_stage(x, G0, solve, v1n, c);
  st.constrained.resize(Eval::kConstrainedValues);
  Eval::flatten(c, st.constrained.data());
}

/// An evaluator for recording the stages (the gains do not enter them).
template <typename Model, int N>
QsfEvaluator<Model, N> stage_evaluator(const Model& model, const Structure& S) {
  std::vector<Eigen::VectorXd> gains;
  for (int r : S.orders) gains.push_back(Eigen::VectorXd::Ones(r));
  return QsfEvaluator<Model, N>(model, S, gains);
}

/// The program of `model` with output `output_name` and structure S, as C++ source defining
/// `extern const qsf::CompiledStages <symbol>`.
template <typename Model, int N>
GeneratedProgram generate_program(const Model& model, const Structure& S, const std::string& output_name,
                                  const std::string& symbol, const std::string& provenance) {
  constexpr int n = Model::n, m = Model::m;
  const QsfEvaluator<Model, N> ev = stage_evaluator<Model, N>(model, S);
  StageTapes st;
  record_stages(ev, recording_point<n>(S), st);
  GeneratedProgram g;
  g.drift = trace::emit_c_function(st.drift_tape, st.drift, symbol + "_drift");
  g.constrained = trace::emit_c_function(st.constrained_tape, st.constrained, symbol + "_constrained");

  const models::ParamList params = model.params();
  std::ostringstream os;
  os.precision(17);
  os << "// " << provenance << " — do not edit.\n"
     << "// The QSF flow stages of model '" << Model::name << "' (output " << output_name << ", orders";
  for (int r : S.orders) os << ' ' << r;
  os << ", jet order " << N << ") as straight-line code: drift stage " << g.drift.operations << " operations ("
     << g.drift.transcendental << " transcendental), constrained stage " << g.constrained.operations << " ("
     << g.constrained.transcendental << "); recorded before elimination: " << g.drift.recorded + g.constrained.recorded
     << ".\n#include \"qsf/compiled.hpp\"\n\n#include <math.h>\n\n";
  os << g.drift.code << "\n" << g.constrained.code << "\n";
  os << "static const char* const " << symbol << "_param_names[] = {";
  for (std::size_t k = 0; k < params.size(); ++k) os << (k ? ", " : "") << '"' << params[k].first << '"';
  os << (params.empty() ? "nullptr" : "") << "};\nstatic const double " << symbol << "_param_values[] = {";
  for (std::size_t k = 0; k < params.size(); ++k) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.17g", params[k].second);
    os << (k ? ", " : "") << buf;
  }
  os << (params.empty() ? "0" : "") << "};\n";
  using codegen_detail::int_array;
  os << "static const int " << symbol << "_orders[] = " << int_array(S.orders) << ";\n"
     << "static const int " << symbol << "_independent[] = " << int_array(S.independent) << ";\n"
     << "static const int " << symbol << "_pivots[] = " << int_array(S.pivot_inputs) << ";\n"
     << "static const int " << symbol << "_free[] = " << int_array(S.free_inputs) << ";\n\n"
     << "extern const qsf::CompiledStages " << symbol << ";\n"
     << "const qsf::CompiledStages " << symbol << " = {\"" << Model::name << "\", \"" << output_name << "\", " << n
     << ", " << m << ", " << N << ", " << params.size() << ", " << symbol << "_param_names, " << symbol
     << "_param_values, " << S.s0 << ", " << symbol << "_orders, " << symbol << "_independent, " << symbol
     << "_pivots, " << symbol << "_free, " << symbol << "_drift, " << symbol << "_constrained, "
     << g.drift.operations + g.constrained.operations << ", "
     << g.drift.transcendental + g.constrained.transcendental << ", " << g.drift.recorded + g.constrained.recorded
     << "};\n";
  g.source = os.str();
  return g;
}

}  // namespace qsf
