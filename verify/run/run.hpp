// verify/run/run.hpp — one closed-loop verification run: its data, its checks, its files.
//
// run_scenario() builds the model and the QSF from a Scenario, integrates the closed loop with
// CVODE (verify/loop/closed_loop.hpp), samples it, computes the checks (verify/checks/checks.hpp) and returns
// a RunData. write_run_h5 / run_summary_json write the `qsfv-run/2` file and the JSON summary.
#pragma once

#include "registry/trait.hpp"
#include "verify/config/scenario.hpp"
#include "verify/loop/run_data.hpp"

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <complex>
#include <memory>
#include <map>
#include <string>
#include <vector>

namespace verify {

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
  /// --integral: integral action on every chain, with the scenario's "integral" poles or, when it
  /// has none, the default (each chain's slowest pole, kDefaultIntegralPole). A scenario with
  /// "integral" has it without the flag.
  bool integral = false;
  /// --no-integral: none, even where the scenario or the gains file asks for it (wins over the others).
  bool no_integral = false;
  /// Integral poles from --gains (one per chain; turn integral action on).
  std::optional<std::vector<double>> integral_poles;
  /// --integral-pole P: P on every chain (wins over the others).
  std::optional<double> integral_pole;
  /// For tests of the checks: the integral gains the controller applies, scaled (−1: a sign
  /// error); A_cl keeps the designed ones.
  double planted_integral_gain_scale = 1.0;
  std::map<std::string, double> params;  ///< --param overrides (after the scenario's)
  std::optional<std::string> output;     ///< --output override
  /// --control-rate / --control-delay: override the scenario's sampled-data controller.
  std::optional<double> control_rate, control_delay;
  /// --plant-param NAME=VALUE or NAME=+P% / -P%, or a campaign's plant.* draw: the plant only; the
  /// controller keeps the nominal value (model mismatch). Applied after --param, in order.
  std::vector<PlantOverride> plant_params;
  /// --actuator ideal | clip | px4 (rotor models: per-rotor clipping, thesis (3.18), or PX4's
  /// control allocation with sequential desaturation); --airmode 0 | 1 | 2 (px4: MC_AIRMODE).
  std::optional<ActuatorKind> actuator;
  std::optional<int> airmode;
  /// --rotor-lag TAU [s]: first-order rotor lag of the px4 actuator (sampled control only).
  std::optional<double> rotor_lag;
  /// --wind, --wind-direction, --gusts, --noise, --disturbance NAME=VALUE: disturbance fields set
  /// over the scenario's (verify/robust/disturbance.hpp; the names of DisturbanceSpec), in order.
  std::vector<std::pair<std::string, double>> disturbance;
  /// --controller LIB: an external implementation (qsfv/external_controller.h) drives the loop;
  /// verify also runs the exact QSF in the same loop and adds the `agreement` check.
  std::shared_ptr<const class ExternalLibrary> external;
  const struct RunData* agreement_reference = nullptr;  ///< internal: the exact loop for `agreement`
  /// The ideal loop of this run (run_ideal_loop), computed once by a caller with many runs that
  /// share it (a campaign: the draws change only what the ideal loop ignores); null: computed here.
  std::shared_ptr<const struct RunData> ideal_reference;
  /// For tests of the checks: a controller whose model parameters differ from the plant's.
  std::map<std::string, double> controller_params;
  bool progress = false;  ///< progress bar on stderr
  /// Recorded in every result file: how this run was asked for (command line, gains file path
  /// and content, parameter overrides, output); the scenario text and the version are added.
  nlohmann::json provenance = nlohmann::json::object();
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
/// The ideal loop a non-ideal run of `scenario` with `options` is judged against (`degradation`):
/// continuous, nominal plant, ideal actuator, no disturbance. Runs whose scenario and options
/// differ from these only in plant parameters, actuator, control timing, disturbances or limits
/// share it (RunOptions::ideal_reference); x0, gains, parameters, output or tolerances change it.
RunData run_ideal_loop(const Scenario& scenario, const RunOptions& options);
template <typename Model>
RunData run_ideal_model(const Scenario& scenario, const RunOptions& options);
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
