// gain_opt/driver.hpp — the `gain_opt` job end to end (README "gain_opt"):
//   scenarios + objective + perturbations → GainProblem → calibrate on the defaults →
//   minimize (gain_opt/optimizer.hpp) → re-evaluate the best → files in the output directory:
//     <model>-gains.json        best poles, `qsfv-gains/1` (accepted by `verify --gains`)
//     <model>-history.h5        every evaluation, `qsfv-gainopt/1` (schema below)
//     <model>-summary.json      defaults vs optimized metrics, settings, timing
//     <model>-convergence.png   objective per evaluation and best feasible so far (gnuplot)
//
// History file `qsfv-gainopt/1`:
//   /                    attrs: format, model, output, scenarios, perturbations, algorithm, seed,
//                               max_evals, evals, feasible, best_index, wall_s, cpu_s, qsfv_version, created,
//                               objective (the resolved objective settings as JSON text)
//   /history/params      (evals × p)  parameter values (λ, ρ, ω, ζ); attr names
//   /history/u           (evals × p)  the same in the optimizer's unit box
//   /history/objective   (evals)      J (worst plant)
//   /history/constraints (evals × c)  c_k (≤ 0 satisfied); attr names "<scenario>.<kind>"
//   /history/feasible    (evals)      1 / 0
//   /history/stage       (evals)      0 start, 1 global, 2 local
//   /history/metrics     (evals × k)  nominal-plant ISE, settling, effort, margin ratio, headroom/φ
//                                     per scenario; attr names
//   /best                attrs: index, objective, feasible, orders; dataset poles (nz × 2: re, im)
// Files are written to temporary names and renamed when complete.
#pragma once

#include "gain_opt/objective.hpp"
#include "gain_opt/optimizer.hpp"

#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

namespace gain_opt {

struct Config {
  std::string model;                   ///< a registered model
  std::vector<std::string> scenarios;  ///< built-in names or FILE.json (empty: the model's defaults)
  std::string objective_file;          ///< optional
  std::string perturb_file;            ///< optional
  std::string campaign_file;           ///< optional: robust gains over a campaign's runs
  /// --runs N with --campaign: the campaign's first N runs only — the same runs as `verify
  /// --campaign FILE --runs N` (each run's draws are seeded by its index, not by the run count).
  std::optional<long> campaign_runs;
  /// --integral: every candidate flies with integral action, each chain's integral pole its slowest
  /// pole (written to the gains file as "integral_poles").
  bool integral = false;
  std::optional<double> percentile, max_failing;  ///< override the objective file's (ObjectiveSpec)
  std::string algorithm = "isres+cobyla";
  int max_evals = 0;                   ///< 0: model default (car 150, sls 120)
  unsigned seed = 1;
  double global_fraction = 0.6;
  std::string out_dir = "qsfv-out/gain_opt";
  bool plot = true;                    ///< the convergence PNG (needs gnuplot)
  bool progress = true;                ///< progress on stderr: a bar on a terminal, else a line every ~5 s
};

struct Outcome {
  std::vector<std::string> scenario_names, plant_labels;
  Poles default_poles, best_poles;
  std::vector<std::string> param_names;
  std::vector<double> best_values;     ///< parameter values of the best point
  double default_objective = 0;        ///< J of the defaults (scenarios' own poles)
  Evaluation default_eval;             ///< objective and constraints of the defaults
  OptimizerResult result;
  std::vector<std::vector<RunMetrics>> default_metrics, best_metrics;  ///< [scenario][plant]
  std::vector<std::string> constraint_names;
  double wall_s = 0;
  double cpu_s = 0;                    ///< process CPU time (all threads), for shared machines
  std::string gains_path, history_path, summary_path, plot_path;  ///< plot_path empty if not drawn
  std::string plot_note;               ///< why there is no plot
  /// verify's verdict on the optimized design: every scenario passes verify's checks (with several
  /// plants: in all but at most max_failing of them). Only such a design is handed over (exit 0).
  bool verify_pass = false;
  std::string verify_failures;         ///< "figure8: decay, inputs" when it does not
};

/// verify's verdict on the runs of one design ([scenario][plant]): each scenario's failing plants
/// at most `max_failing` of them; `failures` names the scenarios and checks that fail.
bool verify_verdict(const std::vector<std::vector<RunMetrics>>& runs, const std::vector<std::string>& scenario_names,
                    double max_failing, std::string& failures);

/// Run the job; writes the files and returns the outcome. Throws verify::InputError for bad input.
Outcome run(const Config& config);

/// The summary table (defaults vs optimized) for stdout.
void print_summary(const Outcome& o, const std::string& model, std::ostream& os);

}  // namespace gain_opt
