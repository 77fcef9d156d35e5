// gain_opt/optimizer.hpp — the constrained optimizer core of gain_opt, independent of CVODE.
//
//     minimize f(u)  subject to  c_k(u) <= 0 (k = 1 … nc),   u ∈ [0, 1]^p
//
// f and c come from one callback (an Evaluation per point; one simulation campaign yields both).
// The search runs in two NLopt stages, chosen by an algorithm string "GLOBAL+LOCAL":
//   GLOBAL  isres (GN_ISRES, constraints natively, stochastic: seeded)
//           direct (GN_DIRECT_L), crs (GN_CRS2_LM), esch (GN_ESCH): bound constraints only, so
//           they minimize the exact penalty f + penalty·Σ max(0, c_k)
//           none
//   LOCAL   cobyla (LN_COBYLA, constraints natively)
//           bobyqa (LN_BOBYQA), sbplx (LN_SBPLX), neldermead (LN_NELDERMEAD): inside NLopt's
//           augmented Lagrangian (AUGLAG), which handles the constraints
//           none
// e.g. "isres+cobyla" (default), "direct+bobyqa", "cobyla" (local only), "isres". NLopt names
// ("GN_ISRES+LN_COBYLA") are accepted too. The local stage starts from the best point found so
// far (the best feasible one if there is any). The global stage gets ⌊global_fraction·max_evals⌋
// evaluations, the local stage the rest; max_evals bounds the number of *distinct* points
// evaluated (points are cached, so NLopt asking twice for the same point costs nothing).
//
// Failures never stop the search: an evaluation with ok = false (or non-finite numbers, or a
// callback that throws) is recorded with the objective `failure_objective` and every
// constraint at `failure_constraint` (both large), so every algorithm moves away from it.
// NLopt's own exceptions (roundoff limited, forced stop) end a stage, not the run.
//
// Determinism: NLopt's random generator is seeded (nlopt::srand(seed)) before each stage, and
// the callback is called serially; the same settings and callback give the same history.
#pragma once

#include <functional>
#include <string>
#include <vector>

namespace gain_opt {

/// The outcome of evaluating one candidate.
struct Evaluation {
  double objective = 0;
  std::vector<double> constraints;  ///< c_k, feasible when all <= tolerance
  bool ok = true;                   ///< false: the evaluation failed (treated as infeasible)
  std::string note;                 ///< why it failed, or other remarks
};

using EvalFn = std::function<Evaluation(const std::vector<double>& u)>;

struct OptimizerSettings {
  std::string algorithm = "isres+cobyla";
  int max_evals = 200;          ///< distinct points, including the start point
  unsigned seed = 1;
  double global_fraction = 0.6; ///< share of max_evals for the global stage (when there is one)
  std::vector<double> x0;       ///< start point in the unit box (default: its centre)
  double feasibility_tol = 0.0; ///< c_k ≤ tol counts as satisfied (0: strictly, as `verify` checks)
  double penalty = 100.0;       ///< exact-penalty weight for the bound-only global algorithms
  double failure_objective = 1e3;
  double failure_constraint = 1.0;
  double local_step = 0.1;      ///< initial step of the local stage in the unit box
  double xtol_abs = 1e-5;       ///< local stage: stop when steps are below this
  int population = 0;           ///< ISRES/CRS/ESCH population (0: NLopt's default)
};

struct HistoryEntry {
  std::vector<double> u;
  Evaluation eval;
  bool feasible = false;
  double violation = 0;   ///< Σ max(0, c_k)
  std::string stage;      ///< "start", "global", "local"
};

struct OptimizerResult {
  std::vector<double> u;  ///< best point: feasible with the lowest objective, else least violation
  Evaluation best;
  bool feasible = false;
  int best_index = -1;    ///< into history
  std::vector<HistoryEntry> history;  ///< every distinct evaluation, in order
  std::vector<std::string> stage_messages;  ///< e.g. "global GN_ISRES: MAXEVAL_REACHED after 120 evaluations"
};

/// Parsed algorithm string.
struct AlgorithmChoice {
  std::string global;  ///< "isres" | "direct" | "crs" | "esch" | "" (none)
  std::string local;   ///< "cobyla" | "bobyqa" | "sbplx" | "neldermead" | "" (none)
};
/// Parse "GLOBAL+LOCAL", "GLOBAL", "LOCAL" (case-insensitive, NLopt names accepted).
/// @throws std::invalid_argument naming the unknown part and the known names
AlgorithmChoice parse_algorithm(const std::string& s);

/// Run the search. `dim` ≥ 1 parameters in [0,1], `n_constraints` ≥ 0.
/// @throws std::invalid_argument for a bad algorithm string or settings
OptimizerResult minimize(const EvalFn& f, int dim, int n_constraints, const OptimizerSettings& settings);

/// Σ max(0, c_k), and whether every c_k ≤ tol (and ok).
double violation(const Evaluation& e);
bool is_feasible(const Evaluation& e, double tol);

}  // namespace gain_opt
