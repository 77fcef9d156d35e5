// qsf/structure.hpp — the result of the QSFA structure analysis (thesis §4.1–4.2).
//
// Step 0: characteristic indices r⟨0⟩_i (first output derivative that sees u) and the
// decoupling matrix D⟨0⟩ (4.2) with rank s⁽⁰⁾. Rows are split into independent outputs ỹ⟨0⟩
// and dependent ones ŷ⟨0⟩ (4.4)–(4.6); the independent rows fix s⁽⁰⁾ input directions
// ("pivot" inputs) through ỹ^(r) = v₁, the others ("free" inputs) remain. Step 1: along the
// flow constrained that way, r⟨1⟩_j counts the further derivatives of the dependent output j
// until a free input appears (4.7)–(4.9); D⟨1⟩ collects those rows. When D⟨1⟩ has full rank the
// analysis ends after one elimination step with the total orders ρ and the final D°.
#pragma once

#include <string>
#include <vector>

namespace qsf {

struct Structure {
  int n = 0;  ///< state dimension
  int m = 0;  ///< inputs = outputs

  std::vector<int> r0;            ///< r⟨0⟩_i for every output
  std::vector<std::vector<double>> D0;  ///< D⟨0⟩ (m × m) at the first generic point
  int s0 = 0;                     ///< rank of D⟨0⟩
  std::vector<int> independent;   ///< outputs in ỹ⟨0⟩ (size s0)
  std::vector<int> dependent;     ///< outputs in ŷ⟨0⟩ (size m − s0)
  std::vector<int> pivot_inputs;  ///< inputs solved from the independent rows (size s0)
  std::vector<int> free_inputs;   ///< remaining input directions (size m − s0)

  std::vector<int> r1;            ///< r⟨1⟩_j for every dependent output (same order as `dependent`)
  std::vector<std::vector<double>> D1;  ///< D⟨1⟩ (dependent × free) at the first generic point
  int s1 = 0;                     ///< rank of D⟨1⟩

  int steps = 0;                  ///< elimination steps used (1 for both shipped systems)
  std::vector<int> orders;        ///< total order ρ_i of every output
  int order_sum = 0;              ///< Σ ρ_i
  bool full_linearization = false;  ///< Σ ρ_i = n and D° regular
  int zero_dynamics_dim = 0;      ///< n − Σ ρ_i when D° is regular
  bool supported = false;         ///< the evaluator can realize this structure
  std::string diagnostic;         ///< why not supported / what was found (empty when fine)

  std::vector<std::vector<double>> generic_points;  ///< the states the analysis used

  /// Largest r⟨0⟩ of the independent rows.
  int max_r0_independent() const;
  /// Highest u Taylor coefficient the outputs' top derivatives depend on (K_u).
  int input_coefficients_needed() const;
  /// Jet order the evaluator needs: max(ρ_max, max_i r_i + K_u).
  int required_jet_order() const;
  /// Length of the error vector z̃ = Σ ρ_i.
  int error_dim() const { return order_sum; }
};

}  // namespace qsf
