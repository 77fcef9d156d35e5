// qsf/compiled.hpp — a QSF program generated in the build, as the evaluator sees it.
//
// The evaluator's two expensive stages — the drift/probe flows (D̃ and the independent rows'
// derivatives) and the constrained flows (the dependent rows, D⟨1⟩, u(0)) — recorded once per
// (model, parameters, output, structure) by qsf/codegen.hpp and compiled as straight-line C.
// Everything else (the linear algebra, z̃ and v, the singularity tests) stays in the evaluator,
// shared with the generic path. A program is only used for the model, parameter values, output
// and structure it was generated for (QsfEvaluator::use_compiled checks); anything else runs the
// generic Taylor-mode evaluator, which is also the reference the program is tested against.
#pragma once

namespace qsf {

struct CompiledStages {
  const char* model;   ///< Model::name
  const char* output;  ///< the output the program computes (registry output name)
  int n, m, N;         ///< state and input dimension, jet order
  int nparams;
  const char* const* param_names;  ///< Model::params() at generation, in that order …
  const double* param_values;      ///< … and their values (compared exactly)
  int s0;                          ///< structure: independent rows …
  const int* orders;               ///< ρ (m entries)
  const int* independent;          ///< (s0)
  const int* pivots;               ///< (s0)
  const int* free_inputs;          ///< (m − s0)
  /// in: x (n) → out: DriftValues flattened (QsfEvaluator::flatten).
  void (*drift)(const double* in, double* out);
  /// in: x (n), G(x) (n × m, column-major, evaluated in double by the caller), the LU factors of D̃_p as Eigen::PartialPivLU has them — P (m × m, 0/1) and the
  /// packed L and U (m × m), column-major — and the v₁ coefficients (m × (N+1), column-major)
  /// → out: ConstrainedValues flattened.
  void (*constrained)(const double* in, double* out);
  int operations;      ///< arithmetic operations in both stages (after elimination)
  int transcendental;  ///< of which sin/cos/sqrt/…
  int recorded;        ///< operations recorded before common-subexpression/dead-code elimination
};

}  // namespace qsf
