// gain_opt/objective.hpp — what a candidate set of poles costs, measured by full CVODE runs.
//
// For every chosen scenario s and every plant p (the nominal one, plus each --perturb entry)
// the candidate's poles are run through verify::run_scenario (RunOptions.poles, .params) and
// these metrics are taken from the sampled run (trapezoidal rule on the sample grid):
//   ISE       Σ_i w_i ∫ (y_i − y_d,i)² dt              (output_weights w_i, default 1)
//   settling  2 % settling time of ‖z̃(t)‖ (the linearizing error coordinates): the first sample
//             after which ‖z̃‖ ≤ 0.02 ‖z̃(0)‖ for good — the `decay` check's t_2pct. When the run
//             ends before that, it is extrapolated with the designed rate λ (the slowest pole):
//             T + ln(‖z̃(T)‖ / (0.02 ‖z̃(0)‖)) / λ, so the measure stays continuous in the poles.
//   effort    ∫ Σ_j (c_j(t) − c̄_j)² dt, the input activity: c = the PX4 rotor commands for the
//             SLS (dimensionless, shared scale), c = u = [v, γ_φ] for the car; c̄_j is the run's
//             time mean (so hovering, which no gain can avoid, costs nothing).
// Objective of one plant: J_p = Σ_s [w_ise ISE/ISE⁰ + w_settling T₂/T₂⁰ + w_effort E/E⁰], with the
// reference values ⁰ from the scenarios' own (default) poles on the nominal plant when
// `normalize` is true (so the defaults score Σ w per scenario), 1 otherwise. The optimizer
// minimizes the worst plant, J = max_p J_p.
//
// Constraints (c ≤ 0 is satisfied), per scenario, worst over the plants:
//   completed  1 − t_end/T: the run reached its final time (no indicator, chart or QSF failure)
//   margins    for the smallest ratio r = min_t(indicator)/(factor·threshold) over the model's
//              domain indicators: −ln r when r ≥ 1, 1 − r below (continuous, C¹)
//   rotor      SLS: max over t and rotors of max(Ω̃² − (1 − margin), margin − Ω̃²)
//   phi        car: max_t |φ| − φ_max  [rad]
//   verdict    campaign runs (--campaign) instead of rotor/phi: ln(severity), severity the run's
//              worst check value/limit as verify --campaign ranks runs (> 1: the run fails the
//              campaign) — so "feasible" is the campaign's own pass criterion, in all but
//              max_failing of the runs, and the actuator is judged as the campaign judges it
//              (e.g. PX4's desaturation) rather than by the stricter rotor headroom. The nominal
//              plant is not a campaign run and is not judged (−1).
// A run that throws (e.g. the QSF cannot be evaluated at x0 with these gains) counts as failed:
// every constraint of that scenario is set to 1 and its objective to `failure_objective`; an
// incomplete run gets failure_objective·(2 − t_end/T) (its partial metrics would flatter it).
#pragma once

#include "gain_opt/optimizer.hpp"
#include "gain_opt/poles.hpp"
#include "verify/campaign/campaign.hpp"
#include "verify/run/run.hpp"
#include "verify/config/scenario.hpp"

#include <nlohmann/json.hpp>

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace gain_opt {

/// The --objective file (`qsfv-objective/1`); every field optional. gain_opt/examples/objective-default.json
/// writes out these defaults.
struct ObjectiveSpec {
  double w_ise = 1.0, w_settling = 0.5, w_effort = 0.1;
  std::vector<double> output_weights;  ///< ISE weight per output (empty: all 1)
  bool normalize = true;
  double rotor_margin = 0.01;          ///< rotor models: commands must stay in [margin, 1 − margin]
                                       ///< (the SLS figure8's feed-forward alone needs 0.984 of capacity)
  double indicator_factor = 1.0;       ///< indicators must stay above factor × threshold
  /// Bound models: the bound on the model's input quantity (e.g. the car's |φ| [rad]); default:
  /// the model's own limit (its trait's input_check).
  std::optional<double> input_bound;
  double failure_objective = 100.0;
  /// Robust gains over many plants (--campaign, --perturb): the objective is this percentile of
  /// the plants' objectives (100: the worst plant) …
  double percentile = 100.0;
  /// … and each constraint must hold in all but this fraction of the plants (0: in every plant).
  double max_failing = 0.0;
  std::vector<ChainSpec> chains;       ///< one per chain, used as given (empty: see chains_json)
  /// The file's "chains": an object applied to every chain or an array with one object per
  /// chain; each object overrides the model default of its chain (default_chain_specs).
  nlohmann::json chains_json;
  std::string source;                  ///< the objective file, for errors about its fields ("" when none)
  std::optional<Poles> initial;        ///< start poles (default: the first scenario's)
};

/// Parse an objective file's JSON; `source` names it in errors. Throws verify::InputError.
ObjectiveSpec parse_objective(const nlohmann::json& j, const std::string& source);
ObjectiveSpec load_objective_file(const std::string& path);
/// Default chain specs of a model: repeated poles, |λ| in the model's chain_bounds (its registry trait).
std::vector<ChainSpec> default_chain_specs(const std::string& model, const std::vector<int>& orders);

/// A perturbed plant: parameter overrides, and whether the controller keeps the nominal model
/// (mismatch, the default: a real plant differs from the model the QSF was built on) or is
/// rebuilt with the perturbed parameters (matched).
struct PlantVariant {
  std::string label;                    ///< "nominal", "m_L=0.192", "run 7", …
  std::map<std::string, double> params; ///< RunOptions.params
  bool matched = false;
  /// A run of a campaign (gain_opt --campaign): its scenario and loop options (sampled control,
  /// actuator, plant parameters, disturbances) replace the scenario's; only the poles are the
  /// candidate's. The optimizer then minimizes the worst run, constraints over every run.
  std::optional<verify::RunSetup> campaign_run;
};
/// One plant per run of a campaign file (`qsfv-campaign-spec/1`), labelled "run I" — its first
/// `runs` runs when given (as verify --campaign FILE --runs N); the campaign's base scenario in
/// `base`. Throws InputError naming the file.
std::vector<PlantVariant> campaign_plants(const std::string& path, const std::string& model, verify::Scenario& base,
                                          std::optional<long> runs = std::nullopt);
/// Parse a --perturb file: {"params": [{"m_L": 0.192}, …], "controller": "nominal" | "matched"}.
std::vector<PlantVariant> load_perturb_file(const std::string& path);

/// Metrics of one run (see the file comment).
struct RunMetrics {
  bool ok = false;         ///< run_scenario returned (no exception)
  bool completed = false;
  std::string error;       ///< exception text or stop reason
  double t_end = 0, duration = 0;
  double ise = 0, settling = 0, effort = 0;
  bool settled = false;    ///< the 2 % level was reached within the run
  double margin_ratio = 0; ///< min over indicators of min_t value / threshold (verify's margins value)
  std::string margin_worst;
  std::map<std::string, double> indicator_min;
  double rotor_min = 0, rotor_max = 0;  ///< rotor models: range of the PX4 rotor commands
  double bound_max = 0;                 ///< bound models: max of the input quantity (car: |φ| [rad])
  bool verify_pass = false;             ///< every verify check passed
  double severity = 0;                  ///< worst check value/limit (verify::check_ratio; > 1 fails)
  std::vector<std::string> failed_checks;
};

/// Metrics of a finished run.
RunMetrics compute_metrics(const verify::RunData& run, const ObjectiveSpec& spec);

/// The optimization problem over a set of scenarios and plants.
class GainProblem {
 public:
  /// All scenarios must be of the same model and have the same chain orders.
  /// @throws verify::InputError when they do not, or when the specs do not fit the orders
  GainProblem(std::vector<verify::Scenario> scenarios, ObjectiveSpec spec, std::vector<PlantVariant> perturbations);

  const std::string& model() const { return model_; }
  /// How the model's inputs are judged (rotors or a bound), and the bound in force.
  const registry::InputCheckSpec& input_check() const { return input_; }
  bool rotors() const { return input_.kind == registry::InputCheckKind::rotors; }
  double input_bound() const { return spec_.input_bound.value_or(input_.default_limit); }
  const std::vector<int>& orders() const { return orders_; }
  const PoleParameterization& parameterization() const { return param_; }
  const std::vector<verify::Scenario>& scenarios() const { return scenarios_; }
  const std::vector<PlantVariant>& plants() const { return plants_; }
  const ObjectiveSpec& spec() const { return spec_; }
  /// Integral action in every run, the integral pole of each chain its slowest pole (gain_opt --integral).
  void set_integral(bool on) { integral_ = on; }
  bool integral() const { return integral_; }
  /// The plants are a campaign's runs: the third constraint is the campaign's verdict.
  bool campaign() const { return campaign_; }
  /// The start point in the unit box (projection of the initial poles).
  std::vector<double> start() const;

  /// Names of the constraints, "<scenario>.<kind>", in Evaluation order.
  std::vector<std::string> constraint_names() const;
  /// Names of the per-evaluation metrics recorded in the history ("<scenario>.ise", …, nominal plant).
  std::vector<std::string> metric_names() const;

  /// Run every scenario × plant with these poles (nullopt: the scenarios' own poles), in
  /// parallel with OpenMP. Index: [scenario][plant]. Never throws for a failing run.
  std::vector<std::vector<RunMetrics>> run_all(const std::optional<Poles>& poles) const;

  /// Set the normalization from the defaults (the scenarios' own poles, nominal plant);
  /// returns their metrics ([scenario][plant]).
  std::vector<std::vector<RunMetrics>> calibrate();

  /// Objective and constraints from run metrics.
  Evaluation assess(const std::vector<std::vector<RunMetrics>>& m) const;
  /// The history metrics (metric_names order) from run metrics.
  std::vector<double> metric_row(const std::vector<std::vector<RunMetrics>>& m) const;

  /// The optimizer callback: poles at u → runs → assess. Keeps the metrics of the last call.
  Evaluation evaluate(const std::vector<double>& u);
  /// Metrics per evaluation, in call order (for the history file).
  const std::vector<std::vector<double>>& metric_rows() const { return metric_rows_; }
  /// Full run metrics per evaluation, in call order ([evaluation][scenario][plant]).
  const std::vector<std::vector<std::vector<RunMetrics>>>& run_metrics() const { return run_metrics_; }

 private:
  bool integral_ = false;
  bool campaign_ = false;
  std::string model_;
  registry::InputCheckSpec input_;
  std::vector<verify::Scenario> scenarios_;
  ObjectiveSpec spec_;
  std::vector<PlantVariant> plants_;
  std::vector<int> orders_;
  PoleParameterization param_;
  std::vector<double> ref_ise_, ref_settling_, ref_effort_;
  std::vector<std::vector<double>> metric_rows_;
  std::vector<std::vector<std::vector<RunMetrics>>> run_metrics_;
};

}  // namespace gain_opt
