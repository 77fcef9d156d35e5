// verify/run.hpp — one closed-loop verification run: its data, its checks, its files.
//
// run_scenario() builds the model and the QSF from a Scenario, integrates the closed loop with
// CVODE (verify/closed_loop.hpp), samples it, computes the checks (verify/checks.hpp) and returns
// a RunData. write_run_h5 / run_summary_json write the `qsfv-run/2` file and the JSON summary.
#pragma once

#include "registry/trait.hpp"
#include "verify/scenario.hpp"

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <complex>
#include <memory>
#include <map>
#include <string>
#include <vector>

namespace verify {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct CheckResult {
  std::string name;
  double value = 0;
  double limit = 0;
  std::string relation = "<=";  ///< pass when value <relation> limit
  bool pass = false;
  std::string detail;           ///< human explanation (where/when, per-output values)
  nlohmann::json extra = nlohmann::json::object();  ///< further named numbers for the summary
};

using registry::IndicatorSpec;

struct SolverInfo {
  std::string method;
  double rtol = 0, atol = 0;
  long steps = 0, rhs_evals = 0, err_test_fails = 0, nonlin_iters = 0, root_evals = 0;
  long qsf_evals = 0;  ///< QSF evaluations (RHS, roots and the log, cache hits excluded)
  long qsf_evals_rhs = 0, qsf_evals_roots = 0, qsf_evals_log = 0;  ///< … by the caller that missed the cache
  std::string qsf_engine = "reference";  ///< "compiled" (generated program) or "reference" (generic)
  double wall_s = 0;
};

/// One plant value that differs from the controller's.
struct PlantOverride {
  std::string name;
  double value = 0;       ///< the value; with `relative` the fraction of nominal (+0.2: 20 % above)
  bool relative = false;
  std::string source;     ///< for messages: "--plant-param m_L=+20%", "camp.json: vary.plant.m_L (run 3)"
};

/// "NAME=VALUE" or "NAME=+P%" / "NAME=-P%" (--plant-param). @throws InputError naming the option.
PlantOverride parse_plant_override(const std::string& text);

struct RunOptions {
  std::optional<double> rtol, atol;
  std::optional<std::string> method;
  std::optional<std::vector<std::vector<std::complex<double>>>> poles;  ///< from --gains
  std::string poles_source = "--gains";  ///< where `poles` came from (the gains file), for messages
  std::map<std::string, double> params;  ///< --param overrides (after the scenario's)
  std::optional<std::string> output;     ///< --output override
  /// --control-rate / --control-delay: override the scenario's sampled-data controller.
  std::optional<double> control_rate, control_delay;
  /// --plant-param NAME=VALUE or NAME=+P% / -P%, or a campaign's plant.* draw: the plant only; the
  /// controller keeps the nominal value (model mismatch). Applied after --param, in order.
  std::vector<PlantOverride> plant_params;
  /// --actuator ideal | clip | px4 (rotor models: per-rotor clipping, thesis (3.18), or PX4's
  /// control allocation with sequential desaturation); --airmode 0 | 1 | 2 (px4: MC_AIRMODE).
  std::optional<std::string> actuator;
  std::optional<int> airmode;
  /// --rotor-lag TAU [s]: first-order rotor lag of the px4 actuator (sampled control only).
  std::optional<double> rotor_lag;
  /// --wind, --wind-direction, --gusts, --noise, --disturbance NAME=VALUE: disturbance fields set
  /// over the scenario's (verify/disturbance.hpp; the names of DisturbanceSpec), in order.
  std::vector<std::pair<std::string, double>> disturbance;
  /// --controller LIB: an external implementation (qsfv/external_controller.h) drives the loop;
  /// verify also runs the exact QSF in the same loop and adds the `agreement` check.
  std::shared_ptr<const class ExternalLibrary> external;
  const struct RunData* agreement_reference = nullptr;  ///< internal: the exact loop for `agreement`
  /// For tests of the checks: a controller whose model parameters differ from the plant's.
  std::map<std::string, double> controller_params;
  bool progress = false;  ///< progress bar on stderr
  /// Recorded in every result file: how this run was asked for (command line, gains file path
  /// and content, parameter overrides, output); the scenario text and the version are added.
  nlohmann::json provenance = nlohmann::json::object();
};

struct RunData {
  std::string model, scenario, output, source, description;
  std::vector<std::pair<std::string, double>> params;
  std::vector<int> orders;
  std::vector<std::vector<std::complex<double>>> poles;
  RowMatrix K;    ///< m × nz, row i holds chain i's gains in its columns
  RowMatrix Acl;  ///< nz × nz
  double designed_rate = 0;
  int max_multiplicity = 1;
  SolverInfo solver;

  std::vector<double> t;
  RowMatrix x, u, y, yd, z, z_lin, rotor;  ///< u: what the controller commands; rotor: its Ω̃² (rotor models)
  RowMatrix u_applied;  ///< what the plant gets after the actuator (= u for the ideal one)
  RowMatrix yd_derivatives;  ///< N × m·C: y_d,i^(k) at column i·C + k, what the controller used
  std::vector<double> x0;    ///< the initial state (the scenario's, or computed "on_reference")
  bool x0_on_reference = false;
  RowMatrix bodies;          ///< N × 3B: positions of body_names (models with body_positions)
  std::vector<std::string> body_names;
  std::vector<registry::Coordinate> states, inputs, outputs;  ///< names, units, meanings of x, u, y
  std::vector<IndicatorSpec> indicators;
  std::string frame;                      ///< coordinate frame of x and y (the model's trait)
  registry::InputCheckSpec input_check;   ///< how the inputs check judges realizability (the model's trait)
  std::vector<std::string> input_names;   ///< the model's input names
  std::vector<double> input_quantity;     ///< bound-checked models: the bounded quantity per sample
  std::map<std::string, std::vector<double>> margins;
  std::vector<double> energy_residual;  ///< SLS only

  /// The loop: "continuous" (the ideal loop) or e.g. "ZOH 50 Hz, delay 1 period"; with model mismatch
  /// ", plant m_L = 0.192 (controller 0.16)". linearity and decay are checked only in the ideal loop.
  std::string loop = "continuous";
  bool ideal = true;
  double control_rate = 0, control_delay = 0;
  std::string actuator = "ideal";  ///< "ideal", "clip" or "px4"
  int airmode = 0;                 ///< px4: MC_AIRMODE (0 disabled, 1 roll/pitch, 2 roll/pitch/yaw)
  std::vector<std::pair<std::string, double>> plant_params;  ///< plant values that differ from the controller's
  long control_samples = 0;  ///< QSF evaluations of the sampled controller
  std::string controller = "qsfv exact QSF";  ///< or the external library and its version
  double rotor_lag = 0;      ///< rotor time constant [s] (px4 actuator), 0 = none
  DisturbanceSpec disturbance;  ///< wind, gusts, drag, noise of the run (enabled = false: none)
  double gust_airspeed = 0;     ///< the airspeed [m/s] the Dryden field is flown through (planned_airspeed)

  bool completed = false;    ///< reached the final time
  std::string stop_reason;   ///< why it stopped early (indicator, chart, singularity)
  double t_end = 0;
  std::vector<CheckResult> checks;
  bool pass = false;
  nlohmann::json provenance = nlohmann::json::object();  ///< see RunOptions::provenance
  std::string config_hash;  ///< of everything that determines the run (refuses silent overwrites)
};

/// A hash of everything that determines a run's result: the model, the scenario text, the
/// overrides of RunOptions (poles, parameters, output, tolerances, method, controller model).
/// Two invocations with the same hash produce the same file; `verify` refuses to overwrite a
/// file of another configuration without --force.
std::string config_hash(const Scenario& scenario, const RunOptions& options);

/// Run one scenario end to end. Throws InputError for bad input (exit 2).
RunData run_scenario(const Scenario& scenario, const RunOptions& options);
/// The same for one registered model type (instantiated per model in generated/verify/model_<name>.cpp).
template <typename Model>
RunData run_model(const Scenario& scenario, const RunOptions& options);
/// check_run_setup for one registered model type (instantiated beside run_model).
template <typename Model>
void check_loop_models(const Scenario& scenario, const RunOptions& options);

/// A run's disturbance with units in the keys (summary `loop.disturbance`, HDF5 /loop attribute).
nlohmann::json disturbance_json(const DisturbanceSpec& d);
/// The JSON summary (README "verify summary").
nlohmann::json run_summary_json(const RunData& run);
/// Write the `qsfv-run/2` HDF5 file (temporary name, renamed when complete).
void write_run_h5(const RunData& run, const std::string& path);
/// The plant and controller models a run of `sc` with `opt` would build, without running it:
/// @throws InputError / models::ParamError for a value that cannot be used (e.g. a negative mass).
void check_run_setup(const Scenario& sc, const RunOptions& opt);
/// The bytes write_run_h5 would write to `path` (for core::OutputDir::stage).
std::string run_h5_image(const RunData& run, const std::string& path);

}  // namespace verify
