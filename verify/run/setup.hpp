// verify/run/setup.hpp — a run's setup from the scenario and the overrides: parameters, gains from the poles,
// actuator, disturbance, indicators, initial state, solver options, provenance. Checked before any
// integration: everything here throws InputError naming the value that cannot be used.
#pragma once

#include "core/text.hpp"
#include "qsf/structure.hpp"
#include "registry/trait.hpp"
#include "verify/config/scenario.hpp"
#include "verify/loop/closed_loop.hpp"
#include "verify/loop/cvode.hpp"
#include "verify/run/run.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace verify {

template <typename Model>
Model apply_params(Model model, const std::map<std::string, double>& params, const std::string& where) {
  for (const auto& [k, v] : params) {
    try {
      model = model.with_param(k, v);
    } catch (const models::ParamError& e) {
      throw InputError(where + ": " + e.what());
    }
  }
  return model;
}

/// The plant with the overrides applied (relative ones to the nominal value); `applied` gets the
/// absolute values. @throws InputError naming the override's source.
template <typename Model>
Model apply_plant_params(Model plant, const std::vector<PlantOverride>& overrides,
                         std::vector<std::pair<std::string, double>>& applied) {
  for (const PlantOverride& o : overrides) {
    double current = std::numeric_limits<double>::quiet_NaN();
    for (const auto& [k, v] : plant.params())
      if (k == o.name) current = v;
    if (std::isnan(current)) {
      std::string known;
      for (const auto& [k, v] : plant.params()) known += (known.empty() ? "" : ", ") + k;
      throw InputError(o.source + ": unknown parameter of model " + std::string(Model::name) + " (known: " + known + ")");
    }
    const double value = o.relative ? current * (1.0 + o.value) : o.value;
    try {
      plant = plant.with_param(o.name, value);
    } catch (const models::ParamError& e) {
      throw InputError(o.source + ": " + e.what());
    }
    applied.emplace_back(o.name, value);
  }
  return plant;
}

/// "continuous" or "ZOH 50 Hz, delay 1 period", then ", plant m_L = 0.192 (controller 0.16)" per
/// parameter that differs and the rotor allocation of the clip / px4 actuators.
template <typename Model>
std::string describe_loop(double rate, double delay, const std::vector<std::pair<std::string, double>>& mismatch,
                          ActuatorKind actuator, int airmode, const Model& controller) {
  char buf[160];
  if (rate > 0)
    std::snprintf(buf, sizeof buf, "ZOH %g Hz, delay %g period%s", rate, delay, delay == 1 ? "" : "s");
  else
    std::snprintf(buf, sizeof buf, "continuous");
  std::string d = buf;
  for (const auto& [k, v] : mismatch) {
    double nominal = 0;
    for (const auto& [ck, cv] : controller.params())
      if (ck == k) nominal = cv;
    std::snprintf(buf, sizeof buf, ", plant %s = %.6g (controller %.6g)", k.c_str(), v, nominal);
    d += buf;
  }
  if (actuator == ActuatorKind::clip) d += ", rotor commands clipped to [0, 1] (thesis 3.18)";
  if (actuator == ActuatorKind::px4) d += ", PX4 control allocation (sequential desaturation, airmode " + std::to_string(airmode) + ")";
  return d;
}

/// The scenario's disturbance with the command line's fields set over it, checked for the model.
template <typename Model>
DisturbanceSpec effective_disturbance(const Scenario& sc, const RunOptions& opt, double rate) {
  DisturbanceSpec d = sc.disturbance;
  for (const auto& [k, v] : opt.disturbance) set_disturbance_field(d, k, v, "--disturbance " + k.substr(0, 40));
  check_noise_size(d, Model::n, opt.disturbance.empty() ? core::field_where(sc.source, "disturbance") : "--disturbance");
  if (d.aero() && !HasAeroBodies<Model>)
    throw InputError((opt.disturbance.empty() ? core::field_where(sc.source, "disturbance") : std::string("--disturbance")) +
                     ": wind and drag need a model with aerodynamic bodies; " + std::string(Model::name) + " has none");
  if (d.noise() && !(rate > 0))
    throw InputError((opt.disturbance.empty() ? core::field_where(sc.source, "disturbance.noise_std") : std::string("--noise")) +
                     ": measurement noise needs a sampled controller (control.rate or --control-rate)");
  return d;
}

/// The actuator path (verify/config/actuator.hpp): ideal, or for rotor models the trait's rotors
/// with clipping or PX4's allocation (MC_AIRMODE = airmode), lagged when rotor_lag > 0.
template <typename Model>
std::unique_ptr<Actuator<Model::m>> make_actuator(ActuatorKind kind, int airmode, double rotor_lag,
                                                  const std::string& where) {
  using Trait = registry::ModelTrait<Model>;
  if (!uses_rotors(kind)) return std::make_unique<Actuator<Model::m>>();
  if constexpr (registry::RotorTrait<Trait>) {
    const registry::rotorcraft::RotorAllocation a{kind == ActuatorKind::px4, static_cast<models::Px4Airmode>(airmode)};
    if (rotor_lag > 0) return std::make_unique<LaggedRotorActuator<Model>>(rotor_lag, a);
    return std::make_unique<RotorAllocationActuator<Model>>(a);
  } else {
    throw InputError(where + ": '" + actuator_name(kind) + "' needs a rotor model; " + std::string(Model::name) +
                     " has no rotors");
  }
}

/// The model's indicators with the scenario's threshold overrides.
template <typename Model>
std::vector<IndicatorSpec> indicators_for(const Scenario& sc) {
  std::vector<IndicatorSpec> ind = registry::ModelTrait<Model>::indicators();
  for (const auto& [k, v] : sc.thresholds) {
    bool found = false;
    for (auto& i : ind)
      if (i.name == k) i.threshold = v, found = true;
    if (!found) throw InputError(core::field_where(sc.source, "thresholds." + k) + ": unknown indicator");
  }
  return ind;
}

/// "x0": "on_reference": the state with z̃(0, x) = 0, i.e. y and its derivatives up to each
/// chain's order − 1 equal the reference's — the flat parametrization's state at t = 0, found by
/// Newton's method on z̃ (central-difference Jacobian) from the guess. Needs a full linearization
/// (Σ orders = n), where z̃ ↦ x is a local diffeomorphism.
template <typename Model, int N>
Eigen::Matrix<double, Model::n, 1> state_on_reference(const QsfController<Model, N>& ctrl, Eigen::Matrix<double, Model::n, 1> x,
                                                      const Scenario& sc) {
  constexpr int n = Model::n;
  using X = Eigen::Matrix<double, n, 1>;
  typename qsf::QsfEvaluator<Model, N>::Result r;
  auto ztilde = [&](const X& xs) {
    ctrl.evaluate(0.0, xs, r, QsfCaller::log);
    if (r.nz != n)
      throw InputError(core::field_where(sc.source, "x0") + ": \"on_reference\" needs a full linearization; the chain orders sum to " +
                       std::to_string(r.nz) + " of n = " + std::to_string(n) + " (give x0 as numbers)");
    return X(r.z.head(n));
  };
  try {
    X z = ztilde(x);
    for (int it = 0; it < 60 && z.cwiseAbs().maxCoeff() > 1e-12; ++it) {
      Eigen::Matrix<double, n, n> J;
      for (int j = 0; j < n; ++j) {
        const double h = 1e-6 * std::max(1.0, std::abs(x(j)));
        X xp = x, xm = x;
        xp(j) += h;
        xm(j) -= h;
        J.col(j) = (ztilde(xp) - ztilde(xm)) / (2 * h);
      }
      const X step = J.colPivHouseholderQr().solve(-z);
      double a = 1.0;  // backtracking: accept the first step that reduces |z̃|
      for (; a > 1e-4; a *= 0.5) {
        const X z_try = ztilde(x + a * step);
        if (z_try.norm() < z.norm()) break;
      }
      x += a * step;
      z = ztilde(x);
    }
    if (!(z.cwiseAbs().maxCoeff() <= 1e-9))
      throw InputError(core::field_where(sc.source, "x0") + ": \"on_reference\": Newton's method did not reach the reference from the guess " +
                       "(max |z~| = " + std::to_string(z.cwiseAbs().maxCoeff()) + "); give \"x0_guess\" closer to it");
  } catch (const qsf::QsfError& e) {
    throw InputError(core::field_where(sc.source, "x0") + ": \"on_reference\": the QSF is singular on the way from the guess (" + e.what() +
                     "); give \"x0_guess\" closer to the reference");
  }
  return x;
}

/// x0 from the scenario (or on its reference), inside the chart, the QSF evaluable there and every
/// indicator above its threshold; fixes the σ_rel scaling from the evaluation at x0.
template <typename Model, int N>
Eigen::Matrix<double, Model::n, 1> initial_state(const Model& plant, QsfController<Model, N>& ctrl,
                                                 const RunData& run, const Scenario& sc) {
  Eigen::Matrix<double, Model::n, 1> x0;
  for (int i = 0; i < Model::n; ++i) x0(i) = sc.x0[i];
  if (sc.x0_on_reference) x0 = state_on_reference(ctrl, x0, sc);
  if (auto why = plant.chart_violation(x0)) throw InputError(core::field_where(sc.source, "x0") + ": outside the chart: " + *why);
  typename qsf::QsfEvaluator<Model, N>::Result r0;
  try {
    ctrl.evaluate(0.0, x0, r0);
  } catch (const qsf::QsfError& e) {
    throw InputError(core::field_where(sc.source, "x0") + ": the QSF cannot be evaluated at the initial state: " + e.what());
  }
  ctrl.calibrate_sigma(r0);
  std::array<double, kMaxIndicators> vals{};
  Eigen::Matrix<double, Model::m, 1> u0 = r0.u;
  registry::ModelTrait<Model>::indicator_values(plant, x0, u0, ctrl.sigma_rel(r0), vals.data());
  for (std::size_t i = 0; i < run.indicators.size(); ++i)
    if (!(vals[i] > run.indicators[i].threshold))
      throw InputError(core::field_where(sc.source, "x0") + ": indicator " + run.indicators[i].name + " = " + std::to_string(vals[i]) +
                       " starts below its threshold " + std::to_string(run.indicators[i].threshold));
  return x0;
}

/// ", rotor lag 20 ms", ", wind 2 m/s towards 45 deg, Dryden gusts W20 = 3 m/s, drag, noise".
std::string describe_disturbance(double rotor_lag, const DisturbanceSpec& d);

/// The airspeed the Dryden gusts are flown through at (Taylor's frozen field): the mean over the
/// run of |ṗ_d(t) − w̄|, the speed the reference asks for relative to the mean wind (models with
/// aero bodies have their position as the first three outputs, in the NED frame of the wind).
double planned_airspeed(const Scenario& sc, const DisturbanceSpec& d);

/// What the result files say about where a run came from (README "Provenance").
void describe_run(RunData& run, const Scenario& sc, const RunOptions& opt);

/// Overrides from the command line / API (a scenario file's values are validated by the parser).
void check_solver_overrides(const RunOptions& opt);

/// Chain gains from the poles (the gains file's or the scenario's; errors blame that source),
/// and the closed-loop matrix, gain matrix and designed rate in `run`. The scenario's poles for
/// `output` are its "poles" object's entry for the output when the chain lengths fit; else another
/// of its sets that fits (the orders can depend on the parameters: the SLS load output with m_C = 0
/// has the centre's orders), named in provenance "poles_set"; an array: as given.
std::vector<Eigen::VectorXd> chain_gains_for(RunData& run, const qsf::Structure& S, const Scenario& sc,
                                             const RunOptions& opt, int m, const std::string& output);

/// The sampled-data controller's rate [Hz] and delay [periods] of a run (0, 0: continuous).
struct LoopTiming {
  double rate = 0, delay = 0;
};

/// The loop's settings, the command line's over the scenario's, checked together (each error
/// names the option or field it came from): control rate and delay, actuator, airmode and rotor
/// lag (in `run`).
LoopTiming resolve_loop_settings(RunData& run, const Scenario& sc, const RunOptions& opt);

/// duration × sample_rate within [1, kMaxSamples] (the log's size is bounded before any integration).
void check_sample_grid(const Scenario& sc);

/// The integrator's statistics (summed over re-initialisations), the QSF evaluations by caller and
/// the wall time since `wall0`, in `info`.
void record_solver_stats(SolverInfo& info, const CvodeStats& st, long qsf_rhs, long qsf_roots, long qsf_log,
                         std::chrono::steady_clock::time_point wall0);

CvodeOptions solver_options(RunData& run, const Scenario& sc, const RunOptions& opt, double control_rate);
/// The ideal loop of a run (the `degradation` yardstick): continuous, nominal plant, ideal
/// actuator, no disturbance; everything else (gains, parameters, output, tolerances) as the run's.
RunOptions ideal_options(const RunOptions& opt);
Scenario ideal_scenario(const Scenario& sc);

}  // namespace verify
