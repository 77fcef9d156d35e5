// verify/run_impl.hpp — the templated body of run_scenario() for one model type.
// Instantiated once per registered model in generated/verify/model_<name>.cpp (CMake writes one
// per line of registry/models.cmake; the SLS evaluator is expensive to compile).
#pragma once

#include "core/build_info.hpp"
#include "registry/compiled.hpp"
#include "registry/structure_cache.hpp"
#include "qsf/gains.hpp"
#include "qsf/qsfa.hpp"
#include "verify/checks.hpp"
#include "verify/scenario.hpp"
#include "verify/closed_loop.hpp"
#include "verify/progress.hpp"
#include "registry/registry.hpp"
#include "verify/run.hpp"

#include <algorithm>
#include <cstdio>
#include <deque>
#include <memory>
#include <limits>
#include <chrono>
#include <cmath>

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
                          const std::string& actuator, int airmode, const Model& controller) {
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
  if (actuator == "clip") d += ", rotor commands clipped to [0, 1] (thesis 3.18)";
  if (actuator == "px4") d += ", PX4 control allocation (sequential desaturation, airmode " + std::to_string(airmode) + ")";
  return d;
}

/// ", rotor lag 20 ms", ", wind 2 m/s towards 45 deg, Dryden gusts W20 = 3 m/s, drag, noise".
inline std::string describe_disturbance(double rotor_lag, const DisturbanceSpec& d) {
  char buf[200];
  std::string s;
  if (rotor_lag > 0) {
    std::snprintf(buf, sizeof buf, ", rotor lag %g ms", rotor_lag * 1e3);
    s += buf;
  }
  if (d.aero()) {
    std::snprintf(buf, sizeof buf, ", wind %g m/s towards %g deg", d.wind_speed, d.wind_direction);
    s += buf;
    if (effective_w20(d) > 0) {
      std::snprintf(buf, sizeof buf, ", Dryden gusts W20 = %g m/s (seed %llu)", effective_w20(d),
                    static_cast<unsigned long long>(d.seed));
      s += buf;
    }
    std::snprintf(buf, sizeof buf, ", drag k_Q = %g kg/m, k_L = %g kg/m, rotor %g kg/s", d.drag_drone, d.drag_load,
                  d.rotor_drag);
    s += buf;
  }
  if (d.noise()) s += ", measurement noise";
  return s;
}

/// The scenario's disturbance with the command line's fields set over it, checked for the model.
template <typename Model>
DisturbanceSpec effective_disturbance(const Scenario& sc, const RunOptions& opt, double rate) {
  DisturbanceSpec d = sc.disturbance;
  for (const auto& [k, v] : opt.disturbance) set_disturbance_field(d, k, v, "--disturbance " + k.substr(0, 40));
  check_noise_size(d, Model::n, opt.disturbance.empty() ? sc.source + ": field 'disturbance'" : "--disturbance");
  if (d.aero() && !HasAeroBodies<Model>)
    throw InputError((opt.disturbance.empty() ? sc.source + ": field 'disturbance'" : std::string("--disturbance")) +
                     ": wind and drag need a model with aerodynamic bodies; " + std::string(Model::name) + " has none");
  if (d.noise() && !(rate > 0))
    throw InputError((opt.disturbance.empty() ? sc.source + ": field 'disturbance.noise_std'" : std::string("--noise")) +
                     ": measurement noise needs a sampled controller (control.rate or --control-rate)");
  return d;
}

/// The actuator path: "ideal" (u applied as commanded), "clip" (rotor models: each rotor command
/// clipped to [0, 1], thesis (3.18)) or "px4" (rotor models: PX4's control allocation with
/// sequential desaturation and MC_AIRMODE = airmode).
template <typename Model>
std::unique_ptr<Actuator<Model::m>> make_actuator(const std::string& name, int airmode, double rotor_lag,
                                                  const std::string& where) {
  using Trait = registry::ModelTrait<Model>;
  if (name == "ideal") return std::make_unique<Actuator<Model::m>>();
  if (name == "px4" || name == "clip") {
    if constexpr (requires(const registry::rotorcraft::RotorAllocation& a) {
                    Trait::allocated_commands(Eigen::Matrix<double, Model::m, 1>::Zero().eval(), a);
                  }) {
      const registry::rotorcraft::RotorAllocation a{name == "px4", static_cast<models::Px4Airmode>(airmode)};
      if (rotor_lag > 0) return std::make_unique<LaggedRotorActuator<Model>>(rotor_lag, a);
      return std::make_unique<RotorAllocationActuator<Model>>(a);
    } else {
      throw InputError(where + ": '" + name + "' needs a rotor model; " + std::string(Model::name) + " has no rotors");
    }
  }
  throw InputError(where + ": unknown actuator '" + name.substr(0, 40) + "' (known: ideal, clip, px4)");
}

/// The airspeed the Dryden gusts are flown through at (Taylor's frozen field): the mean over the
/// run of |ṗ_d(t) − w̄|, the speed the reference asks for relative to the mean wind (models with
/// aero bodies have their position as the first three outputs, in the NED frame of the wind).
inline double planned_airspeed(const Scenario& sc, const DisturbanceSpec& d) {
  if (sc.reference.size() < 3) return 0.0;
  const double chi = d.wind_direction * M_PI / 180.0;
  const Eigen::Vector3d wbar = d.wind_speed * Eigen::Vector3d(std::cos(chi), std::sin(chi), 0.0);
  constexpr int K = 200;
  double sum = 0;
  for (int k = 0; k <= K; ++k) {
    const double t = sc.duration * k / K;
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i) {
      double dv[2];
      sc.reference[static_cast<std::size_t>(i)].derivatives<1>(t, dv);
      v(i) = dv[1];
    }
    sum += (v - wbar).norm();
  }
  return sum / (K + 1);
}

/// What the result files say about where a run came from (README "Provenance").
inline void describe_run(RunData& run, const Scenario& sc, const RunOptions& opt) {
  run.scenario = sc.name;
  run.source = sc.source;
  run.description = sc.description;
  run.config_hash = config_hash(sc, opt);
  run.provenance = opt.provenance;
  run.provenance["scenario_source"] = sc.source;
  run.provenance["scenario_json"] = sc.text;
  run.provenance["qsfv_version"] = QSFV_VERSION;
  run.provenance["git_describe"] = core::git_describe();
}

/// Overrides from the command line / API (a scenario file's values are validated by the parser).
inline void check_solver_overrides(const RunOptions& opt) {
  if (opt.rtol && !(std::isfinite(*opt.rtol) && *opt.rtol > 0))
    throw InputError("--rtol: must be positive and finite, got " + std::to_string(*opt.rtol));
  if (opt.atol && !(std::isfinite(*opt.atol) && *opt.atol > 0))
    throw InputError("--atol: must be positive and finite, got " + std::to_string(*opt.atol));
  if (opt.method && *opt.method != "adams" && *opt.method != "bdf")
    throw InputError("--method: unknown method '" + *opt.method + "' (known: adams, bdf)");
}

/// Chain gains from the poles (the gains file's or the scenario's; errors blame that source),
/// and the closed-loop matrix, gain matrix and designed rate in `run`.
/// The scenario's poles for `output` with chain orders `orders`: its "poles" object's entry for the
/// output when the chain lengths fit; else another of its sets that fits (the orders can depend on
/// the parameters: the SLS load output with m_C = 0 has the centre's orders), named in `note`;
/// else the entry as given (chain_gains_for then names the mismatch). An array: as given.
inline const std::vector<std::vector<std::complex<double>>>& scenario_poles(const Scenario& sc, const std::string& output,
                                                                          const std::vector<int>& orders, std::string& note) {
  if (sc.poles_by_output.empty()) return sc.poles;
  auto fits = [&](const std::vector<std::vector<std::complex<double>>>& set) {
    if (set.size() != orders.size()) return false;
    for (std::size_t i = 0; i < set.size(); ++i)
      if (static_cast<int>(set[i].size()) != orders[i]) return false;
    return true;
  };
  const auto own = sc.poles_by_output.find(output);
  if (own != sc.poles_by_output.end() && fits(own->second)) return own->second;
  for (const auto& [name, set] : sc.poles_by_output)
    if (fits(set)) {
      note = "the scenario's '" + name + "' poles: their chain lengths fit output " + output + " here";
      return set;
    }
  if (own != sc.poles_by_output.end()) return own->second;
  std::string given;
  for (const auto& [k, v] : sc.poles_by_output) given += (given.empty() ? "" : ", ") + k;
  throw InputError(sc.source + ": poles: none for output '" + output + "' (the scenario gives them for " + given +
                   "): add \"" + output + "\": [[…], …] to its \"poles\" object, or give --gains FILE");
}

inline std::vector<Eigen::VectorXd> chain_gains_for(RunData& run, const qsf::Structure& S, const Scenario& sc,
                                                    const RunOptions& opt, int m, const std::string& output) {
  run.orders = S.orders;
  std::string note;
  run.poles = opt.poles ? *opt.poles : scenario_poles(sc, output, S.orders, note);
  if (!note.empty()) run.provenance["poles_set"] = note;
  const std::string psrc = opt.poles ? opt.poles_source : sc.source;
  // Poles written for another output of the model rarely fit this one's chain orders.
  const std::string other_output =
      !opt.poles && sc.poles_by_output.empty() && output != sc.output
          ? std::string(" (the scenario's poles are for output '").append(sc.output).append("'; give them per output, \"poles\": {\"")
                .append(sc.output).append("\": […], \"").append(output).append("\": […]}, or --gains FILE)")
          : std::string();
  if (static_cast<int>(run.poles.size()) != m)
    throw InputError(psrc + ": poles: expected " + std::to_string(m) + " chains, got " + std::to_string(run.poles.size()));
  std::vector<Eigen::VectorXd> gains;
  int nz = 0;
  for (int i = 0; i < m; ++i) {
    if (static_cast<int>(run.poles[i].size()) != S.orders[i])
      throw InputError(psrc + ": poles[" + std::to_string(i) + "]: output " + std::to_string(i) + " has order " +
                       std::to_string(S.orders[i]) + " and needs that many poles, got " +
                       std::to_string(run.poles[i].size()) + other_output);
    try {
      gains.push_back(qsf::chain_gains(run.poles[i]));
    } catch (const std::invalid_argument& e) {
      throw InputError(psrc + ": poles[" + std::to_string(i) + "]: " + e.what());
    }
    nz += S.orders[i];
  }
  const Eigen::MatrixXd Acl = qsf::closed_loop_matrix(gains);
  if (!qsf::is_hurwitz(Acl) || !Acl.allFinite()) throw InputError(psrc + ": poles: the closed-loop matrix is not Hurwitz");
  run.Acl = Acl;
  run.K = RowMatrix::Zero(m, nz);
  for (int i = 0, off = 0; i < m; off += S.orders[i], ++i) run.K.row(i).segment(off, S.orders[i]) = gains[i].transpose();
  const auto dd = qsf::designed_decay(run.poles);
  run.designed_rate = dd.rate;
  run.max_multiplicity = dd.max_multiplicity;
  return gains;
}

/// The model's indicators with the scenario's threshold overrides.
template <typename Model>
std::vector<IndicatorSpec> indicators_for(const Scenario& sc) {
  std::vector<IndicatorSpec> ind = registry::ModelTrait<Model>::indicators();
  for (const auto& [k, v] : sc.thresholds) {
    bool found = false;
    for (auto& i : ind)
      if (i.name == k) i.threshold = v, found = true;
    if (!found) throw InputError(sc.source + ": thresholds." + k + ": unknown indicator");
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
      throw InputError(sc.source + ": x0: \"on_reference\" needs a full linearization; the chain orders sum to " +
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
      throw InputError(sc.source + ": x0: \"on_reference\": Newton's method did not reach the reference from the guess " +
                       "(max |z~| = " + std::to_string(z.cwiseAbs().maxCoeff()) + "); give \"x0_guess\" closer to it");
  } catch (const qsf::QsfError& e) {
    throw InputError(sc.source + ": x0: \"on_reference\": the QSF is singular on the way from the guess (" + e.what() +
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
  if (auto why = plant.chart_violation(x0)) throw InputError(sc.source + ": x0 outside the chart: " + *why);
  typename qsf::QsfEvaluator<Model, N>::Result r0;
  try {
    ctrl.evaluate(0.0, x0, r0);
  } catch (const qsf::QsfError& e) {
    throw InputError(sc.source + ": x0: the QSF cannot be evaluated at the initial state: " + e.what());
  }
  ctrl.calibrate_sigma(r0);
  std::array<double, kMaxIndicators> vals{};
  Eigen::Matrix<double, Model::m, 1> u0 = r0.u;
  registry::ModelTrait<Model>::indicator_values(plant, x0, u0, ctrl.sigma_rel(r0), vals.data());
  for (std::size_t i = 0; i < run.indicators.size(); ++i)
    if (!(vals[i] > run.indicators[i].threshold))
      throw InputError(sc.source + ": x0: indicator " + run.indicators[i].name + " = " + std::to_string(vals[i]) +
                       " starts below its threshold " + std::to_string(run.indicators[i].threshold));
  return x0;
}

inline CvodeOptions solver_options(RunData& run, const Scenario& sc, const RunOptions& opt) {
  CvodeOptions co;
  co.method = (opt.method.value_or(sc.method) == "bdf") ? Method::bdf : Method::adams;
  co.rtol = opt.rtol.value_or(sc.rtol);
  co.atol = opt.atol.value_or(sc.atol);
  co.stop_time = sc.duration;
  run.solver.method = co.method == Method::bdf ? "bdf" : "adams";
  run.solver.rtol = co.rtol;
  run.solver.atol = co.atol;
  return co;
}

/// Stops a rotor model's run that has crashed: a body below the ground, or every rotor
/// command outside [0, 1] for longer than the scenario's full_saturation_limit. Judged at the log
/// samples; `reason` is set once.
template <typename Model>
struct CrashMonitor {
  using Trait = registry::ModelTrait<Model>;
  double ground = 0, limit = 2.0;
  double full_since = -1;  ///< start of the current stretch of full saturation, −1 when none
  std::string reason;
  void check(const Model& plant, double t, const Eigen::Matrix<double, Model::n, 1>& x, const Eigen::Vector4d* rc) {
    if (!reason.empty()) return;
    char buf[200];
    if constexpr (requires { Trait::lowest_altitude(plant, x); }) {
      const double alt = Trait::lowest_altitude(plant, x);
      if (alt < ground) {
        std::snprintf(buf, sizeof buf, "ground: a body reached altitude %.4g m, below the ground at %.4g m, at t = %.6g s",
                      alt, ground, t);
        reason = buf;
        return;
      }
    }
    if (!rc) return;
    const bool full = ((rc->array() < 0.0) || (rc->array() > 1.0)).all();
    if (!full) {
      full_since = -1;
      return;
    }
    if (full_since < 0) full_since = t;
    if (t - full_since >= limit) {
      std::snprintf(buf, sizeof buf,
                    "saturated: every rotor command outside [0, 1] from t = %.6g s to %.6g s (limit %.4g s): no rotor can follow",
                    full_since, t, limit);
      reason = buf;
    }
  }
};

/// The sampled record of a run: one row per sample of state, commanded and applied input, output,
/// reference, z̃, input-check quantity and indicators (of the applied input, as the root functions
/// see them), and the energy balance terms.
template <typename Model, int N>
struct RunRecorder {
  static constexpr int n = Model::n, m = Model::m;
  using Trait = registry::ModelTrait<Model>;
  static constexpr bool rotors = Trait::input_check.kind == registry::InputCheckKind::rotors;

  RunRecorder(const Model& p, QsfController<Model, N>& c, Actuator<m>& a, const std::vector<IndicatorSpec>& ind, int nz_,
              double E0_)
      : plant(p), ctrl(c), act(a), indicators(ind), nz(nz_), E0(E0_) {}

  const Model& plant;
  QsfController<Model, N>& ctrl;
  Actuator<m>& act;
  const std::vector<IndicatorSpec>& indicators;
  int nz;
  double E0;
  CrashMonitor<Model> crash;
  std::vector<double> t, xs, us, uas, ys, yds, ydds, zs, rot, quantity, E, W, bodies;
  std::map<std::string, std::vector<double>> margins;

  /// One sample at time tt of the integrator state yv = [x, ∫power].
  void record(double tt, const double* yv) {
    Eigen::Matrix<double, n, 1> x;
    for (int i = 0; i < n; ++i) x(i) = yv[i];
    const auto& r = ctrl.at(tt, x);  // cached: a root located at this point was just evaluated
    Eigen::Matrix<double, m, 1> u, ua;  // what the controller asks for (held, external or the QSF's), what the plant gets
    ctrl.input_for(tt, x, u, QsfCaller::log);
    act.apply(tt, u, ua);
    typename qsf::QsfEvaluator<Model, N>::RefDerivs yd;
    ctrl.reference(tt, yd);
    const auto y = plant.h(x);
    t.push_back(tt);
    for (int i = 0; i < n; ++i) xs.push_back(x(i));
    for (int i = 0; i < m; ++i) us.push_back(u(i)), uas.push_back(ua(i)), ys.push_back(y(i)), yds.push_back(yd(i, 0));
    for (int i = 0; i < m; ++i)
      for (int k = 0; k < yd.cols(); ++k) ydds.push_back(yd(i, k));
    if constexpr (requires { Trait::body_positions(plant, x, nullptr); }) {
      std::array<double, 3 * 8> p{};
      Trait::body_positions(plant, x, p.data());
      bodies.insert(bodies.end(), p.begin(), p.begin() + static_cast<long>(3 * Trait::body_names().size()));
    }
    for (int i = 0; i < nz; ++i) zs.push_back(r.z(i));
    if constexpr (rotors) {
      const Eigen::Vector4d rc = Trait::rotor_commands(u);
      for (int i = 0; i < 4; ++i) rot.push_back(rc(i));
      crash.check(plant, tt, x, &rc);
    } else {
      quantity.push_back(Trait::input_quantity(plant, x, u));
      crash.check(plant, tt, x, nullptr);
    }
    std::array<double, kMaxIndicators> vals{};
    Trait::indicator_values(plant, x, ua, ctrl.sigma_rel(r), vals.data());
    for (std::size_t i = 0; i < indicators.size(); ++i) margins[indicators[i].name].push_back(vals[i]);
    E.push_back(Trait::energy(plant, x) - E0);
    W.push_back(yv[n]);
  }

  /// The samples as matrices in `run`.
  void assemble(RunData& run) const {
    const Eigen::Index N_ = static_cast<Eigen::Index>(t.size());
    run.t = t;
    run.x = Eigen::Map<const RowMatrix>(xs.data(), N_, n);
    run.u = Eigen::Map<const RowMatrix>(us.data(), N_, m);
    run.u_applied = Eigen::Map<const RowMatrix>(uas.data(), N_, m);
    run.y = Eigen::Map<const RowMatrix>(ys.data(), N_, m);
    run.yd = Eigen::Map<const RowMatrix>(yds.data(), N_, m);
    const Eigen::Index C = static_cast<Eigen::Index>(ydds.size()) / std::max<Eigen::Index>(1, N_ * m);
    run.yd_derivatives = Eigen::Map<const RowMatrix>(ydds.data(), N_, m * C);
    if constexpr (requires { Trait::body_names(); }) {
      run.body_names = Trait::body_names();
      run.bodies = Eigen::Map<const RowMatrix>(bodies.data(), N_, static_cast<Eigen::Index>(bodies.size()) / N_);
    }
    run.z = Eigen::Map<const RowMatrix>(zs.data(), N_, nz);
    if constexpr (rotors) run.rotor = Eigen::Map<const RowMatrix>(rot.data(), N_, 4);
    run.input_quantity = quantity;
    run.margins = margins;
    if (Trait::has_energy) {
      run.energy_residual.resize(t.size());
      for (std::size_t k = 0; k < t.size(); ++k) run.energy_residual[k] = E[k] - W[k];
    }
  }
};

/// Integrator statistics summed over re-initialisations (Cvode::stats() restarts at reinit).
inline void accumulate(CvodeStats& a, const CvodeStats& b) {
  a.steps += b.steps, a.rhs_evals += b.rhs_evals, a.err_test_fails += b.err_test_fails;
  a.nonlin_iters += b.nonlin_iters, a.root_evals += b.root_evals;
}

/// A root stopped the run: name the indicators (each once) and the time.
template <typename Model, int N>
void stop_at_root(RunData& run, const ClosedLoopSystem<Model, N>& sys, const StepResult& res) {
  std::string which;
  std::vector<int> seen;
  for (const auto& rc : res.roots) {
    const int i = sys.indicator_of_root(rc.index);
    if (std::find(seen.begin(), seen.end(), i) != seen.end()) continue;
    seen.push_back(i);
    which += (which.empty() ? "" : ", ") + run.indicators[static_cast<std::size_t>(i)].name;
  }
  run.completed = false;
  run.stop_reason = "domain indicator " + which + " fell below its threshold at t = " + std::to_string(res.t);
}

/// The QSF or the integrator gave up: the run stops there, saying why and when.
inline void stop_on_error(RunData& run, const char* what, const std::exception& e, double t) {
  run.completed = false;
  run.stop_reason = std::string(what) + e.what() + " near t = " + std::to_string(t);
}

/// The crash monitor stopped the run at the last sample (ground contact, sustained full saturation).
template <typename Model, int N>
bool crashed(RunData& run, const RunRecorder<Model, N>& rec) {
  if (rec.crash.reason.empty()) return false;
  run.completed = false;
  run.stop_reason = rec.crash.reason;
  return true;
}

/// Integrate from y (= [x0, 0]) sample by sample to the final time, recording every sample and
/// the point where an indicator root stops the run; sets completed / stop_reason.
template <typename Model, int N>
void integrate_samples(Cvode& cv, ClosedLoopSystem<Model, N>& sys, RunRecorder<Model, N>& rec, std::vector<double>& y,
                       RunData& run, const Scenario& sc, Progress& progress) {
  // t_k = k / rate, and the final time is always a sample (the last step may be shorter). The
  // scenario parser bounds duration × rate (kMaxSamples).
  const double grid = sc.duration * sc.sample_rate;
  const long nsamp = static_cast<long>(std::ceil(grid - 1e-9)) + 1;
  run.completed = true;
  for (long k = 1; k < nsamp; ++k) {
    const double tout = std::min(sc.duration, static_cast<double>(k) / sc.sample_rate);
    try {
      const StepResult res = cv.advance_to(tout, y.data());
      if (res.root_found()) {
        rec.record(res.t, y.data());
        stop_at_root(run, sys, res);
        break;
      }
      rec.record(tout, y.data());
      if (crashed(run, rec)) break;
    } catch (const qsf::QsfError& e) {
      stop_on_error(run, "QSF not evaluable: ", e, cv.t());
      break;
    } catch (const ExternalError& e) {
      stop_on_error(run, "", e, cv.t());
      break;
    } catch (const CvodeError& e) {
      stop_on_error(run, "integration failed: ", e, cv.t());
      break;
    }
    progress.update(tout);
  }
  progress.finish();
}

/// Sampled-data controller (zero-order hold with delay): the QSF is evaluated at t_k = k / rate on
/// x(t_k) and its input applied from a_k = t_k + delay / rate until a_{k+1}; before a_0 the input
/// of x(0) is applied (as if the controller had run before t = 0). Between input changes CVODE
/// integrates the plant with the held input and is re-initialised at each change (the input is
/// discontinuous there; it is never interpolated). Log samples, control instants and application
/// instants are visited in time order; at one instant: log, then sample, then apply. Returns the
/// integrator statistics summed over the re-initialisations.
template <typename Model, int N>
CvodeStats integrate_sampled(Cvode& cv, ClosedLoopSystem<Model, N>& sys, QsfController<Model, N>& ctrl,
                       RunRecorder<Model, N>& rec, std::vector<double>& y, RunData& run, const Scenario& sc,
                       double rate, double delay, MeasurementNoise* noise, Progress& progress) {
  constexpr int n = Model::n;
  using Result = typename qsf::QsfEvaluator<Model, N>::Result;
  const double T = sc.duration, eps = 1e-12 * std::max(1.0, T);
  const long nlog = static_cast<long>(std::ceil(T * sc.sample_rate - 1e-9)) + 1;
  std::deque<std::pair<double, Result>> pending;  // (application time, QSF result)
  long k = 0, j = 1;                              // next control sample, next log sample
  auto sample_at = [&](double t) {
    Eigen::Matrix<double, n, 1> x;
    for (int i = 0; i < n; ++i) x(i) = y[static_cast<std::size_t>(i)];
    if (noise) noise->corrupt(x.data(), n);  // the controller sees a noisy state
    Result r;
    ctrl.evaluate(t, x, r, QsfCaller::rhs);  // the evaluations that drive the plant: one per sample
    if (ctrl.has_external()) ctrl.external_input(t, x, r.u);
    ++run.control_samples;
    pending.emplace_back((static_cast<double>(k) + delay) / rate, r);
    ++k;
  };
  CvodeStats acc{};
  auto apply_due = [&](double t) {
    bool changed = false;
    while (!pending.empty() && pending.front().first <= t + eps) {
      ctrl.hold(pending.front().second);
      sys.actuator().on_input_change(t, pending.front().second.u);
      pending.pop_front();
      changed = true;
    }
    if (changed && t < T - eps) {
      accumulate(acc, cv.stats());
      cv.reinit(t, std::span<const double>(y.data(), y.size()));
    }
  };
  sample_at(0.0);
  ctrl.hold(pending.front().second);  // before the first application: the input of x(0)
  sys.actuator().on_input_change(0.0, pending.front().second.u);
  apply_due(0.0);
  run.completed = true;
  double t = 0;
  while (t < T - eps) {
    const double t_log = j < nlog ? std::min(T, static_cast<double>(j) / sc.sample_rate) : T;
    const double t_ctl = static_cast<double>(k) / rate;
    const double t_app = pending.empty() ? T : pending.front().first;
    const double tn = std::min({t_log, t_ctl, t_app, T});
    try {
      const StepResult res = cv.advance_to(tn, y.data());
      if (res.root_found()) {
        rec.record(res.t, y.data());
        stop_at_root(run, sys, res);
        break;
      }
      t = tn;
      if (std::abs(t - t_log) <= eps) {
        rec.record(t, y.data());
        ++j;
        if (crashed(run, rec)) break;
      }
      if (std::abs(t - t_ctl) <= eps && t < T - eps) sample_at(t);
      apply_due(t);
    } catch (const qsf::QsfError& e) {
      stop_on_error(run, "QSF not evaluable: ", e, cv.t());
      break;
    } catch (const ExternalError& e) {
      stop_on_error(run, "", e, cv.t());
      break;
    } catch (const CvodeError& e) {
      stop_on_error(run, "integration failed: ", e, cv.t());
      break;
    }
    progress.update(t);
  }
  progress.finish();
  accumulate(acc, cv.stats());
  return acc;
}

/// Per input: the largest absolute and relative difference and the RMS of the absolute one; the
/// worst relative difference over all inputs with where it happened.
struct Agreement {
  std::vector<double> max_abs, max_rel, sum_sq;
  long samples = 0;
  double worst = 0, worst_t = 0;
  int worst_input = 0;
  std::string worst_state, failure;
  void add(double t, const double* x, int n, const double* ue, const double* uq, const std::vector<double>& scale) {
    const std::size_t m = scale.size();
    if (max_abs.empty()) max_abs.assign(m, 0.0), max_rel.assign(m, 0.0), sum_sq.assign(m, 0.0);
    ++samples;
    for (std::size_t i = 0; i < m; ++i) {
      const double d = std::abs(ue[i] - uq[i]), r = d / std::max(std::abs(uq[i]), scale[i]);
      max_abs[i] = std::max(max_abs[i], d), max_rel[i] = std::max(max_rel[i], r), sum_sq[i] += d * d;
      if (r > worst) {
        worst = r, worst_t = t, worst_input = static_cast<int>(i);
        worst_state.clear();
        for (int j = 0; j < n; ++j) worst_state.append(j ? ", " : "[").append(std::to_string(x[j]));
        worst_state += "]";
      }
    }
  }
};

/// `agreement` (verify --controller): the external implementation against the exact QSF at every
/// sample of the exact closed loop and at 1000 seeded states scattered around it (5 % of each
/// state's range along the run, random times). Relative differences are per input, against
/// max(|u_QSF|, 1e−6 × the input's range along the run). A failing call fails the check.
template <typename Model, int N>
void add_agreement_check(RunData& run, const QsfController<Model, N>& ctrl, const RunData& exact, const Scenario& sc,
                         const std::string& failed_at_start) {
  constexpr int n = Model::n, m = Model::m;
  using X = Eigen::Matrix<double, n, 1>;
  using U = Eigen::Matrix<double, m, 1>;
  std::vector<double> scale(m);
  for (int i = 0; i < m; ++i) scale[static_cast<std::size_t>(i)] = std::max(1e-300, 1e-6 * exact.u.col(i).cwiseAbs().maxCoeff());
  Agreement along, around;
  auto compare = [&](Agreement& a, double t, const X& x, const U& uq) {
    U ue;
    ctrl.external_input(t, x, ue);
    a.add(t, x.data(), n, ue.data(), uq.data(), scale);
  };
  try {
    // A library that failed its first call is not called again (a hang would cost another timeout).
    if (!failed_at_start.empty()) throw ExternalError(failed_at_start);
    for (Eigen::Index k = 0; k < exact.x.rows(); ++k)
      compare(along, exact.t[static_cast<std::size_t>(k)], exact.x.row(k).transpose(), exact.u.row(k).transpose());
    core::RandomStream rng(1);
    const X lo = exact.x.colwise().minCoeff().transpose(), hi = exact.x.colwise().maxCoeff().transpose();
    typename qsf::QsfEvaluator<Model, N>::Result r;
    for (int trial = 0, kept = 0; kept < 1000 && trial < 20000; ++trial) {
      const Eigen::Index k = static_cast<Eigen::Index>(rng.uniform01() * static_cast<double>(exact.x.rows() - 1));
      X x = exact.x.row(k).transpose();
      for (int j = 0; j < n; ++j) x(j) += (0.05 * (hi(j) - lo(j)) + 1e-3) * rng.normal();
      const double t = rng.uniform01() * sc.duration;
      try {
        ctrl.evaluate(t, x, r, QsfCaller::log);
      } catch (const qsf::QsfError&) {
        continue;  // outside the QSF's domain: nothing to agree with
      }
      compare(around, t, x, r.u);
      ++kept;
    }
  } catch (const ExternalError& e) {
    along.failure = e.what();
  }
  const double worst = std::max(along.worst, around.worst);
  // A failed call fails the check; its value stays the worst difference before the failure.
  CheckResult c{"agreement", worst, limit_of(sc, run, "agreement"), "<=", false, "",
                nlohmann::json::object()};
  c.pass = along.failure.empty() && c.value <= c.limit;
  const Agreement& w = along.worst >= around.worst ? along : around;
  auto rms = [](const Agreement& a) {
    std::vector<double> v;
    for (double s2 : a.sum_sq) v.push_back(std::sqrt(s2 / static_cast<double>(std::max(1L, a.samples))));
    return v;
  };
  c.extra["along_run"] = {{"samples", along.samples}, {"max_abs", along.max_abs}, {"max_rel", along.max_rel}, {"rms_abs", rms(along)}};
  c.extra["around_run"] = {{"samples", around.samples}, {"max_abs", around.max_abs}, {"max_rel", around.max_rel}, {"rms_abs", rms(around)}};
  c.extra["worst_input"] = w.worst_input;
  c.extra["worst_time"] = w.worst_t;
  const std::string input = run.input_names.empty() ? std::to_string(w.worst_input) : run.input_names[static_cast<std::size_t>(w.worst_input)];
  char buf[200];
  std::snprintf(buf, sizeof buf, "max relative |u_ext - u_QSF| over %ld samples of the exact loop and %ld states around it: %.3g, input %s at t = %.6g s, x = ",
                along.samples, around.samples, worst, input.c_str(), w.worst_t);
  c.detail = along.failure.empty() ? std::string(buf).append(w.worst_state)
                                   : std::string("the external controller failed: ").append(along.failure);
  run.checks.push_back(c);
  run.pass = true;
  for (const auto& k : run.checks) run.pass = run.pass && k.pass;
}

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

  const qsf::Structure S = registry::cached_structure(controller_model);
  if (!S.supported) throw InputError(sc.source + ": the QSF structure of this model/output is not supported: " + S.diagnostic);
  const std::vector<Eigen::VectorXd> gains = chain_gains_for(run, S, sc, opt, m, Trait::output_name(controller_model));
  qsf::QsfEvaluator<Model, N> ev(controller_model, S, gains);
  registry::attach_compiled(ev);
  run.solver.qsf_engine = registry::qsf_engine(ev);
  QsfController<Model, N> ctrl(ev, sc.reference);
  std::optional<ExternalInput> external;
  if (opt.external) {
    opt.external->check(Model::name, Trait::output_name(controller_model), n, m);
    std::vector<double> params, g;
    for (const auto& [k, v] : controller_model.params()) params.push_back(v);
    for (const auto& gi : gains) g.insert(g.end(), gi.data(), gi.data() + gi.size());
    external.emplace(*opt.external, std::move(params), std::move(g));
    ctrl.set_external(&*external);
    run.controller = opt.external->describe();
  }
  const double rate = opt.control_rate.value_or(sc.control_rate), delay = opt.control_delay.value_or(sc.control_delay);
  check_control(rate, delay, sc.duration, opt.control_rate ? "--control-rate" : sc.source + ": field 'control.rate'",
                opt.control_delay ? "--control-delay" : sc.source + ": field 'control.delay'");
  run.actuator = opt.actuator.value_or(sc.actuator);
  run.airmode = opt.airmode.value_or(sc.airmode);
  check_airmode(run.airmode, run.actuator, opt.airmode ? "--airmode" : sc.source + ": field 'airmode'");
  run.rotor_lag = opt.rotor_lag.value_or(sc.rotor_lag);
  check_rotor_lag(run.rotor_lag, run.actuator, rate, opt.rotor_lag ? "--rotor-lag" : sc.source + ": field 'rotor_lag'");
  const std::unique_ptr<Actuator<m>> actuator =
      make_actuator<Model>(run.actuator, run.airmode, run.rotor_lag, opt.actuator ? "--actuator" : sc.source + ": field 'actuator'");
  run.indicators = indicators_for<Model>(sc);
  ClosedLoopSystem<Model, N> sys(plant, ctrl, *actuator, run.indicators);
  run.disturbance = effective_disturbance<Model>(sc, opt, rate);
  std::optional<AeroDisturbance<Model>> aero;
  if (run.disturbance.aero()) {
    if constexpr (HasAeroBodies<Model>) run.gust_airspeed = planned_airspeed(sc, run.disturbance);
    aero.emplace(run.disturbance, sc.duration, run.gust_airspeed);
    sys.set_disturbance(&*aero);
  }
  std::optional<MeasurementNoise> noise;
  if (run.disturbance.noise()) noise.emplace(run.disturbance, n);
  const Eigen::Matrix<double, n, 1> x0 = initial_state(plant, ctrl, run, sc);
  const CvodeOptions co = solver_options(run, sc, opt);

  const double grid = sc.duration * sc.sample_rate;
  if (!(grid >= 1.0 && grid <= static_cast<double>(kMaxSamples)))
    throw InputError(sc.source + ": duration x sample_rate = " + std::to_string(grid) + " is outside [1, " +
                     std::to_string(kMaxSamples) + "]");
  RunRecorder<Model, N> rec(plant, ctrl, *actuator, run.indicators, static_cast<int>(run.K.cols()), Trait::energy(plant, x0));
  rec.crash.ground = sc.ground_altitude;
  rec.crash.limit = sc.full_saturation_limit;
  run.x0.assign(x0.data(), x0.data() + n);
  run.x0_on_reference = sc.x0_on_reference;
  std::vector<double> y(n + 1);
  for (int i = 0; i < n; ++i) y[i] = x0(i);
  y[n] = 0.0;
  Progress progress(opt.progress, Model::name + std::string("/") + sc.name, sc.duration);
  const auto wall0 = std::chrono::steady_clock::now();
  run.control_rate = rate;
  run.control_delay = delay;
  run.plant_params = mismatch;
  run.ideal = rate == 0 && mismatch.empty() && run.actuator == "ideal" && !run.disturbance.enabled;
  Cvode cv(sys, 0.0, y.data(), co);
  run.loop = describe_loop(rate, delay, mismatch, run.actuator, run.airmode, controller_model) +
             describe_disturbance(run.rotor_lag, run.disturbance);
  const std::string failed_at_start = external_fails_at_start(ctrl, x0);
  rec.record(0.0, y.data());
  if (external) ctrl.set_external(&*external);
  CvodeStats st;
  if (!failed_at_start.empty()) {
    run.completed = false;  // the run stops at t = 0 with the reason; checks and files as for any stop
    run.stop_reason = failed_at_start;
  } else if (rate > 0) {
    st = integrate_sampled(cv, sys, ctrl, rec, y, run, sc, rate, delay, noise ? &*noise : nullptr, progress);
  } else {
    integrate_samples(cv, sys, rec, y, run, sc, progress);
    st = cv.stats();
  }
  run.solver.steps = st.steps;
  run.solver.rhs_evals = st.rhs_evals;
  run.solver.err_test_fails = st.err_test_fails;
  run.solver.nonlin_iters = st.nonlin_iters;
  run.solver.root_evals = st.root_evals;
  run.solver.qsf_evals = ctrl.evaluations();
  run.solver.qsf_evals_rhs = ctrl.evaluations_by(QsfCaller::rhs);
  run.solver.qsf_evals_roots = ctrl.evaluations_by(QsfCaller::roots);
  run.solver.qsf_evals_log = ctrl.evaluations_by(QsfCaller::log);
  run.solver.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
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
  if (external && opt.agreement_reference) add_agreement_check(run, ctrl, *opt.agreement_reference, sc, failed_at_start);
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
  Model plant = apply_params(Model{}, sc.params, sc.source + ": params");
  plant = apply_params(plant, opt.params, "--param");
  const std::string out = opt.output.value_or(sc.output.empty() ? Trait::outputs().front() : sc.output);
  try {
    plant = Trait::with_output(plant, out);
  } catch (const models::ParamError& e) {
    throw InputError(std::string(opt.output ? "--output" : sc.source + ": output") + ": " + e.what());
  }
  const Model controller = apply_params(plant, opt.controller_params, "controller params");
  std::vector<std::pair<std::string, double>> mismatch;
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
    // The same scenario in the ideal loop (continuous, nominal plant): the yardstick of `degradation`.
    RunOptions ideal_opt = opt;
    ideal_opt.control_rate = 0.0;
    ideal_opt.control_delay = 0.0;
    ideal_opt.plant_params.clear();
    ideal_opt.actuator = std::string("ideal");
    ideal_opt.rotor_lag = 0.0;
    ideal_opt.airmode.reset();
    ideal_opt.disturbance.clear();
    ideal_opt.progress = false;
    Scenario ideal_sc = sc;
    ideal_sc.disturbance = DisturbanceSpec{};
    const RunData ideal = run_closed_loop<Model>(controller, controller, ideal_sc, ideal_opt, {});
    add_degradation_check(run, ideal, sc);
  }
  return run;
}

}  // namespace verify
