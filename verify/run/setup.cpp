// verify/run/setup.cpp — the non-template parts of a run's setup (verify/run/setup.hpp).
#include "verify/run/setup.hpp"

#include "core/build_info.hpp"
#include "core/text.hpp"
#include "qsf/gains.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace verify {

std::string describe_disturbance(double rotor_lag, const DisturbanceSpec& d) {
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
    std::snprintf(buf, sizeof buf, ", drag k_Q = %g kg/m, k_L = %g kg/m", d.drag_drone, d.drag_load);
    s += buf;
  }
  if (d.noise()) s += ", measurement noise";
  return s;
}

double planned_airspeed(const Scenario& sc, const DisturbanceSpec& d) {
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

void describe_run(RunData& run, const Scenario& sc, const RunOptions& opt) {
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

void check_solver_overrides(const RunOptions& opt) {
  if (opt.rtol && !(std::isfinite(*opt.rtol) && *opt.rtol > 0))
    throw InputError("--rtol: must be positive and finite, got " + std::to_string(*opt.rtol));
  if (opt.atol && !(std::isfinite(*opt.atol) && *opt.atol > 0))
    throw InputError("--atol: must be positive and finite, got " + std::to_string(*opt.atol));
  if (opt.method && !is_solver_method(*opt.method))
    throw InputError("--method: unknown method '" + *opt.method + "' (known: " + kSolverMethods + ")");
}

namespace {

/// The scenario's poles for `output` with chain orders `orders` (see chain_gains_for); else the
/// entry as given (chain_gains_for then names the mismatch).
const std::vector<std::vector<std::complex<double>>>& scenario_poles(const Scenario& sc, const std::string& output,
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
  throw InputError(core::field_where(sc.source, "poles") + ": none for output '" + output + "' (the scenario gives them for " + given +
                   "): add \"" + output + "\": [[…], …] to its \"poles\" object, or give --gains FILE");
}

}  // namespace

namespace {

/// The run's integral poles: --no-integral, --integral-pole, the gains file's, the scenario's (for
/// this output), else with --integral each chain's slowest pole; empty: no integral action.
std::vector<double> integral_poles_for(const Scenario& sc, const RunOptions& opt, const std::string& output,
                                       const std::vector<std::vector<std::complex<double>>>& poles) {
  if (opt.no_integral) return {};
  if (opt.integral_pole) return std::vector<double>(poles.size(), *opt.integral_pole);
  if (opt.integral_poles) return *opt.integral_poles;
  const auto own = sc.integral_poles_by_output.find(output);
  if (own != sc.integral_poles_by_output.end()) return own->second;
  if (!sc.integral_poles.empty() && (sc.integral_poles_by_output.empty() || output == sc.output)) return sc.integral_poles;
  if (!opt.integral && sc.integral_poles.empty()) return {};
  return qsf::slowest_poles(poles);  // the default
}

}  // namespace

std::vector<Eigen::VectorXd> chain_gains_for(RunData& run, const qsf::Structure& S, const Scenario& sc,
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
    throw InputError(core::field_where(psrc, "poles") + ": expected " + std::to_string(m) + " chains, got " + std::to_string(run.poles.size()));
  for (int i = 0; i < m; ++i)
    if (static_cast<int>(run.poles[i].size()) != S.orders[i])
      throw InputError(core::field_where(psrc, core::indexed("poles", i)) + ": output " + std::to_string(i) + " has order " +
                       std::to_string(S.orders[i]) + " and needs that many poles, got " +
                       std::to_string(run.poles[i].size()) + other_output);
  run.integral_poles = integral_poles_for(sc, opt, output, run.poles);
  if (!run.integral_poles.empty() && static_cast<int>(run.integral_poles.size()) != m)
    throw InputError(core::field_where(opt.integral_poles ? psrc : sc.source, "integral_poles") + ": expected " +
                     std::to_string(m) + " (one per chain), got " + std::to_string(run.integral_poles.size()));
  std::vector<Eigen::VectorXd> gains;
  int nz = 0;
  for (int i = 0; i < m; ++i) {
    if (!run.integral_poles.empty()) run.poles[i].push_back(run.integral_poles[i]);  // (s − p_I) Π (s − p_j)
    try {
      gains.push_back(qsf::chain_gains(run.poles[i]));
    } catch (const std::invalid_argument& e) {
      throw InputError(core::field_where(psrc, core::indexed("poles", i)) + ": " + e.what());
    }
    nz += run.chain_length(static_cast<std::size_t>(i));
  }
  const Eigen::MatrixXd Acl = qsf::closed_loop_matrix(gains);
  if (!qsf::is_hurwitz(Acl) || !Acl.allFinite()) throw InputError(core::field_where(psrc, "poles") + ": the closed-loop matrix is not Hurwitz");
  run.Acl = Acl;
  run.K = RowMatrix::Zero(m, nz);
  for (int i = 0, off = 0; i < m; off += run.chain_length(static_cast<std::size_t>(i)), ++i)
    run.K.row(i).segment(off, gains[i].size()) = gains[i].transpose();
  const auto dd = qsf::designed_decay(run.poles);
  run.designed_rate = dd.rate;
  run.max_multiplicity = dd.max_multiplicity;
  if (!run.integral_poles.empty() && opt.planted_integral_gain_scale != 1.0)
    for (auto& g : gains) g(0) *= opt.planted_integral_gain_scale;  // tests: the claim keeps the design
  return gains;
}

CvodeOptions solver_options(RunData& run, const Scenario& sc, const RunOptions& opt, double control_rate) {
  CvodeOptions co;
  std::string name = opt.method.value_or(sc.method);
  // auto: CVODE Adams for the continuous loop (the QSF in every RHS: few, long, high-order steps),
  // ERK for a sampled loop (restarted at every input change; cvode.hpp Method::erk).
  if (name == "auto") name = control_rate > 0 ? "erk" : "adams";
  co.method = name == "bdf"          ? Method::bdf
              : name == "erk"        ? Method::erk
              : name == "arkode-erk" ? Method::arkode_erk
                                     : Method::adams;
  co.rtol = opt.rtol.value_or(sc.rtol);
  co.atol = opt.atol.value_or(sc.atol);
  co.stop_time = sc.duration;
  run.solver.method = name;
  run.solver.rtol = co.rtol;
  run.solver.atol = co.atol;
  return co;
}

LoopTiming resolve_loop_settings(RunData& run, const Scenario& sc, const RunOptions& opt) {
  const LoopTiming timing{opt.control_rate.value_or(sc.control_rate), opt.control_delay.value_or(sc.control_delay)};
  check_control(timing.rate, timing.delay, sc.duration, opt.control_rate ? "--control-rate" : core::field_where(sc.source, "control.rate"),
                opt.control_delay ? "--control-delay" : core::field_where(sc.source, "control.delay"));
  run.actuator = opt.actuator.value_or(sc.actuator);
  run.airmode = opt.airmode.value_or(sc.airmode);
  check_airmode(run.airmode, run.actuator, opt.airmode ? "--airmode" : core::field_where(sc.source, "airmode"));
  run.rotor_lag = opt.rotor_lag.value_or(sc.rotor_lag);
  check_rotor_lag(run.rotor_lag, run.actuator, timing.rate,
                  opt.rotor_lag ? "--rotor-lag" : core::field_where(sc.source, "rotor_lag"));
  run.control_rate = timing.rate;
  run.control_delay = timing.delay;
  return timing;
}

RunOptions ideal_options(const RunOptions& opt) {
  RunOptions o = opt;
  o.control_rate = 0.0;
  o.control_delay = 0.0;
  o.plant_params.clear();
  o.actuator = ActuatorKind::ideal;
  o.rotor_lag = 0.0;
  o.airmode.reset();
  o.disturbance.clear();
  o.progress = false;
  o.ideal_reference.reset();
  return o;
}

Scenario ideal_scenario(const Scenario& sc) {
  Scenario s = sc;
  s.disturbance = DisturbanceSpec{};
  return s;
}

void check_sample_grid(const Scenario& sc) {
  const double grid = sc.duration * sc.sample_rate;
  if (!(grid >= 1.0 && grid <= static_cast<double>(kMaxSamples)))
    throw InputError(sc.source + ": duration x sample_rate = " + std::to_string(grid) + " is outside [1, " +
                     std::to_string(kMaxSamples) + "]");
}

void record_solver_stats(SolverInfo& info, const CvodeStats& st, long qsf_rhs, long qsf_roots, long qsf_log,
                         std::chrono::steady_clock::time_point wall0) {
  info.steps = st.steps;
  info.rhs_evals = st.rhs_evals;
  info.err_test_fails = st.err_test_fails;
  info.nonlin_iters = st.nonlin_iters;
  info.root_evals = st.root_evals;
  info.qsf_evals_rhs = qsf_rhs;
  info.qsf_evals_roots = qsf_roots;
  info.qsf_evals_log = qsf_log;
  info.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
}

}  // namespace verify
