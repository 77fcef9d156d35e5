// verify/run/run_impl.hpp — the templated body of run_scenario() for one model type.
// Instantiated once per registered model in generated/verify/model_<name>.cpp (CMake writes one
// per line of registry/models.cmake; the SLS evaluator is expensive to compile).
#pragma once

#include "core/text.hpp"
#include "registry/compiled.hpp"
#include "registry/registry.hpp"
#include "registry/structure_cache.hpp"
#include "verify/checks/agreement.hpp"
#include "verify/checks/checks.hpp"
#include "verify/config/scenario.hpp"
#include "verify/loop/closed_loop.hpp"
#include "verify/loop/integrate.hpp"
#include "verify/loop/recorder.hpp"
#include "verify/run/run.hpp"
#include "verify/run/setup.hpp"

#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace verify {

/// An external controller that fails at once (status, NaN, crash, hang at t = 0): its reason, and
/// the controller detached so that sample 0 records the exact QSF's input; "" when it works.
template <typename Model, int N>
std::string external_fails_at_start(QsfController<Model, N>& ctrl, const Eigen::Matrix<double, Model::n, 1>& x0) {
  if (!ctrl.has_external()) return "";
  Eigen::Matrix<double, Model::m, 1> u0;
  try {
    ctrl.external_input(0.0, x0, u0);
    return "";
  } catch (const ExternalError& e) {
    ctrl.set_external(nullptr);
    return std::string(e.what()) + " (sample 0 records the exact QSF's input)";
  }
}

[[noreturn]] inline void refuse_stateful_in_continuous_loop(const ExternalLibrary& lib) {
  throw InputError("--controller " + lib.path().substr(0, 200) + ": a stateful controller (ABI version 2) runs in the "
                   "sampled loop, one step per control sample: give --control-rate HZ (the continuous loop's solver "
                   "evaluates the input at trial states and steps back in time)");
}

/// A stateful controller back to its initial state after the start-up probe and the first record
/// stepped it; "" or why the reset failed (the run then stops at t = 0, as for a failed start).
template <typename Model, int N>
std::string reset_after_probe(QsfController<Model, N>& ctrl, const ExternalInput& external) {
  try {
    external.reset();
    return "";
  } catch (const ExternalError& e) {
    ctrl.set_external(nullptr);
    return std::string("qsfv_controller_reset failed: ") + e.what();
  }
}

/// The QSF of the controller's model with the run's gains (the compiled engine when the model has
/// one); the structure must be supported.
template <typename Model>
qsf::QsfEvaluator<Model, registry::ModelTrait<Model>::jet_order> make_evaluator(RunData& run, const Model& controller_model,
                                                                               const Scenario& sc, const RunOptions& opt) {
  using Trait = registry::ModelTrait<Model>;
  const qsf::Structure S = registry::cached_structure(controller_model);
  if (!S.supported) throw InputError(sc.source + ": the QSF structure of this model/output is not supported: " + S.diagnostic);
  const std::vector<Eigen::VectorXd> gains = chain_gains_for(run, S, sc, opt, Model::m, Trait::output_name(controller_model));
  qsf::QsfEvaluator<Model, Trait::jet_order> ev(controller_model, S, gains);
  registry::attach_compiled(ev);
  run.solver.qsf_engine = registry::qsf_engine(ev);
  return ev;
}

/// opt.external bound to the controller model's parameters and the run's gains (rows of run.K).
template <typename Model>
std::optional<ExternalInput> make_external(RunData& run, const Model& controller_model, const RunOptions& opt) {
  using Trait = registry::ModelTrait<Model>;
  if (!opt.external) return std::nullopt;
  if (!run.integral_poles.empty() && !opt.external->stateful())
    throw InputError("--controller: this library is static (ABI version 1: no controller state), so integral "
                     "action (--integral or the scenario's \"integral\") cannot drive it; run without it, or give it a "
                     "state (ABI version 2, qsfv/external_controller.h)");
  opt.external->check(Model::name, Trait::output_name(controller_model), Model::n, Model::m);
  std::vector<double> params, g;
  for (const auto& [k, v] : controller_model.params()) params.push_back(v);
  // Chain after chain; with integral action the augmented chains, ξ_i's gain first.
  for (Eigen::Index i = 0, off = 0; i < run.K.rows(); off += run.chain_length(static_cast<std::size_t>(i)), ++i)
    for (int k = 0; k < run.chain_length(static_cast<std::size_t>(i)); ++k) g.push_back(run.K(i, off + k));
  run.controller = opt.external->describe();
  const int np = static_cast<int>(params.size()), ng = static_cast<int>(g.size());
  try {
    return std::optional<ExternalInput>(std::in_place, *opt.external, std::move(params), std::move(g));
  } catch (const ExternalError& e) {  // ABI 2: init refused this run's parameters or gains
    throw InputError("--controller " + opt.external->path().substr(0, 200) + ": " + e.what() + " (given np = " + std::to_string(np) +
                     " parameters, ng = " + std::to_string(ng) + " gains" + (run.integral_poles.empty() ? ", no integral action" : ", with integral action") + ")");
  }
}

/// After the integration: the record as matrices, the names and units of the model, the checks.
template <typename Model, int N>
void judge_run(RunData& run, const RunRecorder<Model, N>& rec, const Model& plant, const Scenario& sc) {
  using Trait = registry::ModelTrait<Model>;
  run.t_end = rec.t.back();
  // Completed means: the time actually reached is the final time (not just "no stop reported").
  run.completed = run.completed && run.t_end >= sc.duration * (1.0 - 1e-12);
  if (!run.completed && run.stop_reason.empty())
    run.stop_reason = "stopped at t = " + std::to_string(run.t_end) + " s before the final time";
  rec.assemble(run);
  run.z_lin = linear_prediction(run.Acl, run.z.row(0).transpose(), run.t);
  run.input_check = Trait::input_check;
  run.frame = Trait::frame;
  run.input_names = Trait::input_names();
  run.states = Trait::states();
  run.inputs = Trait::inputs();
  run.outputs = Trait::output_coordinates(plant);
  compute_checks(run, sc, Trait::has_energy ? &rec.E : nullptr, rec.E0);
}

/// One closed loop of `plant` driven by the QSF of `controller_model` (or an external controller),
/// integrated with CVODE to the final time or to where it stops, recorded and judged.
template <typename Model>
RunData run_closed_loop(const Model& plant, const Model& controller_model, const Scenario& sc, const RunOptions& opt,
                        const std::vector<std::pair<std::string, double>>& mismatch) {
  constexpr int n = Model::n, m = Model::m;
  constexpr int N = registry::ModelTrait<Model>::jet_order;
  using Trait = registry::ModelTrait<Model>;
  RunData run;
  run.model = Model::name;
  describe_run(run, sc, opt);
  run.params = plant.params();
  check_solver_overrides(opt);
  qsf::QsfEvaluator<Model, N> ev = make_evaluator(run, controller_model, sc, opt);
  QsfController<Model, N> ctrl(ev, sc.reference);
  std::optional<ExternalInput> external = make_external(run, controller_model, opt);
  if (external) ctrl.set_external(&*external);
  const LoopTiming timing = resolve_loop_settings(run, sc, opt);
  if (external && external->stateful() && timing.rate == 0) refuse_stateful_in_continuous_loop(*opt.external);
  const std::unique_ptr<Actuator<m>> actuator =
      make_actuator<Model>(run.actuator, run.airmode, run.rotor_lag, opt.actuator ? "--actuator" : core::field_where(sc.source, "actuator"));
  run.indicators = indicators_for<Model>(sc);
  ClosedLoopSystem<Model, N> sys(plant, ctrl, *actuator, run.indicators);
  ctrl.set_integral_in_ode(timing.rate == 0);  // continuous: ξ integrated with the plant
  run.disturbance = effective_disturbance<Model>(sc, opt, timing.rate);
  std::optional<AeroDisturbance<Model>> aero;
  if (run.disturbance.aero()) {
    if constexpr (HasAeroBodies<Model>) run.gust_airspeed = planned_airspeed(sc, run.disturbance);
    aero.emplace(run.disturbance, sc.duration, run.gust_airspeed);
    sys.set_disturbance(&*aero);
  }
  std::optional<MeasurementNoise> noise;
  if (run.disturbance.noise()) noise.emplace(run.disturbance, n);
  const Eigen::Matrix<double, n, 1> x0 = initial_state(plant, ctrl, run, sc);
  const CvodeOptions co = solver_options(run, sc, opt, timing.rate);
  check_sample_grid(sc);
  RunRecorder<Model, N> rec(plant, ctrl, *actuator, run.indicators, static_cast<int>(run.K.cols()), Trait::energy(plant, x0));
  rec.crash.ground = sc.ground_altitude;
  rec.crash.limit = sc.full_saturation_limit;
  rec.reserve(static_cast<std::size_t>(std::ceil(sc.duration * sc.sample_rate - 1e-9)) + 2);  // the log grid (+ a root)
  run.x0.assign(x0.data(), x0.data() + n);
  run.x0_on_reference = sc.x0_on_reference;
  std::vector<double> y(x0.data(), x0.data() + n);
  y.push_back(0.0);  // ∫ power dt, the energy balance's work term
  if (ctrl.integral_in_ode()) y.resize(y.size() + m, 0.0);  // ξ(0) = 0
  core::Progress progress(opt.progress, Model::name + std::string("/") + sc.name, sc.duration);
  const auto wall0 = std::chrono::steady_clock::now();
  run.plant_params = mismatch;
  run.ideal = timing.rate == 0 && mismatch.empty() && run.actuator == ActuatorKind::ideal && !run.disturbance.enabled;
  Cvode cv(sys, 0.0, y.data(), co);
  run.loop = describe_loop(timing.rate, timing.delay, mismatch, run.actuator, run.airmode, controller_model) +
             describe_disturbance(run.rotor_lag, run.disturbance);
  std::string failed_at_start = external_fails_at_start(ctrl, x0);
  rec.record(0.0, y.data());
  if (external) ctrl.set_external(&*external);
  if (external && failed_at_start.empty()) failed_at_start = reset_after_probe(ctrl, *external);
  CvodeStats st;
  if (!failed_at_start.empty()) {
    run.completed = false;  // the run stops at t = 0 with the reason; checks and files as for any stop
    run.stop_reason = failed_at_start;
  } else if (timing.rate > 0) {
    st = integrate_sampled_loop(cv, sys, ctrl, rec, y, run, sc, timing.rate, timing.delay, noise ? &*noise : nullptr, progress);
  } else {
    integrate_continuous_loop(cv, sys, rec, y, run, sc, progress);
    st = cv.stats();
  }
  record_solver_stats(run.solver, st, ctrl.evaluations_by(QsfCaller::rhs), ctrl.evaluations_by(QsfCaller::roots),
                      ctrl.evaluations_by(QsfCaller::log), wall0);
  run.solver.qsf_evals = ctrl.evaluations();
  judge_run(run, rec, plant, sc);
  if (external && opt.agreement_reference) {
    if (external->stateful()) add_agreement_along_check(run, sc, failed_at_start, n, m);
    else add_agreement_check(run, ctrl, *opt.agreement_reference, sc, failed_at_start);
  }
  return run;
}

template <typename Model>
struct LoopModels {
  Model plant, controller;
  std::vector<std::pair<std::string, double>> mismatch;  ///< the plant's values that differ from the controller's
};

/// The plant and the controller's model from the scenario and the overrides. @throws InputError /
/// models::ParamError naming the value that cannot be used (before any integration).
template <typename Model>
LoopModels<Model> loop_models(const Scenario& sc, const RunOptions& opt) {
  using Trait = registry::ModelTrait<Model>;
  Model plant = apply_params(Model{}, sc.params, core::field_where(sc.source, "params"));
  plant = apply_params(plant, opt.params, "--param");
  const std::string out = opt.output.value_or(sc.output.empty() ? Trait::outputs().front() : sc.output);
  try {
    plant = Trait::with_output(plant, out);
  } catch (const models::ParamError& e) {
    throw InputError(std::string(opt.output ? "--output" : core::field_where(sc.source, "output")) + ": " + e.what());
  }
  const Model controller = apply_params(plant, opt.controller_params, "controller params");
  std::vector<std::pair<std::string, double>> mismatch;
  std::vector<PlantOverride> from_file;
  for (const auto& [k, v] : sc.plant_params) from_file.push_back({k, v, false, core::field_where(sc.source, "plant." + k)});
  plant = apply_plant_params(plant, from_file, mismatch);
  plant = apply_plant_params(plant, opt.plant_params, mismatch);
  return {plant, controller, mismatch};
}

template <typename Model>
void check_loop_models(const Scenario& sc, const RunOptions& opt) {
  (void)loop_models<Model>(sc, opt);
}

/// Plant and controller model from the scenario and the overrides, then the closed loop.
template <typename Model>
RunData run_model(const Scenario& sc, const RunOptions& opt) {
  using Trait = registry::ModelTrait<Model>;
  const auto [plant, controller, mismatch] = loop_models<Model>(sc, opt);
  if (opt.external) {
    // The same loop driven by qsfv's exact QSF: the yardstick of `agreement` and `degradation`.
    RunOptions exact_opt = opt;
    exact_opt.external.reset();
    exact_opt.progress = false;
    RunData exact = run_closed_loop<Model>(plant, controller, sc, exact_opt, mismatch);
    RunOptions ext_opt = opt;
    ext_opt.agreement_reference = &exact;
    RunData run = run_closed_loop<Model>(plant, controller, sc, ext_opt, mismatch);
    run.output = Trait::output_name(plant);
    add_degradation_check(run, exact, sc, "the same loop driven by qsfv's exact QSF");
    return run;
  }
  RunData run = run_closed_loop<Model>(plant, controller, sc, opt, mismatch);
  run.output = Trait::output_name(plant);
  if (!run.ideal) {
    // The same scenario in the ideal loop (continuous, nominal plant): the yardstick of `degradation`,
    // unless the caller computed it once for many runs (a campaign).
    if (opt.ideal_reference) {
      add_degradation_check(run, *opt.ideal_reference, sc);
    } else {
      const RunData ideal = run_closed_loop<Model>(controller, controller, ideal_scenario(sc), ideal_options(opt), {});
      add_degradation_check(run, ideal, sc);
    }
  }
  return run;
}

/// The yardstick run_model would compute for a run of sc with opt (run.hpp run_ideal_loop).
template <typename Model>
RunData run_ideal_model(const Scenario& sc, const RunOptions& opt) {
  const Model controller = loop_models<Model>(sc, opt).controller;
  return run_closed_loop<Model>(controller, controller, ideal_scenario(sc), ideal_options(opt), {});
}

}  // namespace verify
