#include "verify/checks/checks.hpp"
#include "core/text.hpp"

#include "verify/checks/decay.hpp"

#include <unsupported/Eigen/MatrixFunctions>

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <sstream>

namespace verify {

RowMatrix linear_prediction(const Eigen::MatrixXd& A, const Eigen::VectorXd& z0, const std::vector<double>& t) {
  // z_lin(t_k) = e^{A t_k} z0 by the recurrence z_lin(t_{k+1}) = e^{A (t_{k+1} − t_k)} z_lin(t_k):
  // one matrix exponential per distinct step (uniform samples: one, plus the shorter last step
  // or a root stop), not one per sample. The recurrence adds ~k·eps of rounding, far below the
  // 1e−6 linearity limit and the integrator's own error (checked against per-sample e^{A t_k}
  // in verify_decay_test / checks tests).
  RowMatrix zl(static_cast<Eigen::Index>(t.size()), z0.size());
  if (t.empty()) return zl;
  Eigen::VectorXd z = (t[0] == 0.0) ? z0 : Eigen::VectorXd((A * t[0]).exp() * z0);
  zl.row(0) = z.transpose();
  double h_cached = std::numeric_limits<double>::quiet_NaN();
  Eigen::MatrixXd Phi;
  for (std::size_t k = 1; k < t.size(); ++k) {
    const double h = t[k] - t[k - 1];
    // Sample times are k/f: steps equal to the cached one up to rounding of k/f reuse it.
    if (!(std::abs(h - h_cached) <= 1e-12 * std::max(1.0, std::abs(h)))) {
      Phi = (A * h).exp();
      h_cached = h;
    }
    z = Phi * z;
    zl.row(static_cast<Eigen::Index>(k)) = z.transpose();
  }
  return zl;
}

namespace {

}  // namespace

double limit_of(const Scenario& sc, const RunData& run, const std::string& key) {
  auto it = sc.limits.find(key);
  if (it != sc.limits.end()) return it->second;
  if (key == run.input_check.limit_key) return run.input_check.default_limit;
  // A loop that is not exact by design (sampled, delayed, mismatched, disturbed, saturating) is
  // not held to the exact loop's 1 mm at the end: the final error may be as large as the
  // departure from the ideal loop that `degradation` tolerates.
  if (key == "tracking_final" && !run.ideal) return default_limit(run.model, "degradation");
  return default_limit(run.model, key);
}

double default_limit(const std::string& model, const std::string& key) {
  if (key == "linearity") return 1e-6;
  if (key == "decay") return 0.01;  // relative: a loop 5 % slower than claimed reads 0.05, an exact one <= 2e-4
  if (key == "tracking_final") return 1e-3;
  if (key == "energy") return 1e-6;
  if (key == "tracking_rms") return 1.0;  // robustness runs, in the outputs' units (m, rad)
  if (key == "degradation") return 0.05;  // max |y − y_ideal| [output units: m, rad]
  if (key == "agreement") return 1e-8;    // max relative |u_external − u_QSF|
  if (key == "saturation") return 0.1;    // fraction of the run with the rotor allocation saturated
  throw InputError("no default limit '" + key + "' for model " + model);
}

namespace {

// completion
void check_completed(RunData& run, const Scenario& sc) {
  CheckResult c{"completed", run.t_end, sc.duration, ">=", run.completed, "", nlohmann::json::object()};
  c.detail = run.completed ? "reached t = " + core::fmt_g(run.t_end) + " s" : run.stop_reason;
  run.checks.push_back(c);
}

// linearity
void check_linearity(RunData& run, const Scenario& sc) {
  const Eigen::Index N = static_cast<Eigen::Index>(run.t.size());
  const double z0 = run.z.row(0).cwiseAbs().maxCoeff();
  double worst = 0, tw = 0;
  for (Eigen::Index k = 0; k < N; ++k) {
    const double d = (run.z.row(k) - run.z_lin.row(k)).cwiseAbs().maxCoeff();
    if (d > worst) worst = d, tw = run.t[k];
  }
  const double v = worst / std::max(1.0, z0);
  CheckResult c{"linearity", v, limit_of(sc, run, "linearity"), "<=", false, "", nlohmann::json::object()};
  c.pass = v <= c.limit;
  c.detail = "max |z - exp(Acl t) z0|_inf / max(1, |z0|_inf) at t = " + core::fmt_g(tw) + " s";
  run.checks.push_back(c);
}

// decay: per chain, (a) the closed-loop block's poles against the claimed design and (b) the
// logged decay rate against the claimed envelope's (verify/checks/decay.hpp); the worst chain decides.
// And the time to 2 % of the initial error.
/// The name of coordinate i (0-based), or prefix + (i + 1) when the model gives none.
std::string coordinate_name(const std::vector<registry::Coordinate>& c, int i, const char* prefix) {
  if (i >= 0 && static_cast<std::size_t>(i) < c.size()) return c[static_cast<std::size_t>(i)].name;
  std::string s = prefix;  // (built by append: GCC 12 -Wrestrict false positive on "y" + to_string)
  s.append(std::to_string(i + 1));
  return s;
}

nlohmann::json chain_json(const ChainDecay& ch, const std::vector<registry::Coordinate>& outputs) {
  auto poles_json = [](const std::vector<std::complex<double>>& p) { return poles_to_json({p})[0]; };
  nlohmann::json j = {{"output", ch.output},
                      {"output_name", coordinate_name(outputs, ch.output, "y")},
                      {"order", ch.order},
                      {"designed_poles", poles_json(ch.designed)},
                      {"closed_loop_poles", poles_json(ch.closed_loop)},
                      {"design_deviation", ch.design_deviation},
                      {"slowest_pole", ch.slowest_pole},
                      {"applicable", ch.applicable},
                      {"deviation", ch.deviation},
                      {"noise", ch.noise},
                      {"peak", ch.peak}};
  if (ch.measured) {
    j["claimed_rate"] = ch.claimed_rate;
    j["logged_rate"] = ch.logged_rate;
    j["rate_deviation"] = ch.rate_deviation;
    j["window"] = {{"t_start", ch.t_start}, {"t_end", ch.t_end}, {"samples", ch.samples}};
  } else {
    j["logged_rate"] = nullptr;
  }
  if (!ch.note.empty()) j["note"] = ch.note;
  return j;
}

std::string output_name(const RunData& run, int i) { return coordinate_name(run.outputs, i, "y"); }

void check_decay(RunData& run, const Scenario& sc) {
  const Eigen::Index N = static_cast<Eigen::Index>(run.t.size());
  const std::vector<ChainDecay> chains = decay_of_chains(run.t, run.z, run.z_lin, run.Acl, run.chain_lengths(), run.poles);
  nlohmann::json per = nlohmann::json::array();
  const ChainDecay* worst = nullptr;
  int measured = 0;
  for (const auto& ch : chains) {
    per.push_back(chain_json(ch, run.outputs));
    if (!worst || ch.deviation > worst->deviation) worst = &ch;
    measured += ch.measured ? 1 : 0;
  }
  double t2 = std::numeric_limits<double>::quiet_NaN();
  const double e0 = N > 0 ? run.z.row(0).norm() : 0.0;
  for (Eigen::Index k = N - 1; k >= 0; --k) {
    if (run.z.row(k).norm() > 0.02 * e0) break;
    t2 = run.t[static_cast<std::size_t>(k)];
  }
  CheckResult c{"decay", worst ? worst->deviation : 0.0, limit_of(sc, run, "decay"), "<=", false, "",
                nlohmann::json::object()};
  c.pass = c.value <= c.limit;
  if (worst) {
    const std::string name = output_name(run, worst->output);
    const bool by_rate = worst->measured && worst->rate_deviation >= worst->design_deviation;
    c.detail = "worst chain " + name + ": " +
               (by_rate ? "logged decay rate " + core::fmt_g(worst->logged_rate) + " 1/s vs the claimed design's " +
                              core::fmt_g(worst->claimed_rate) + " 1/s over t = " + core::fmt_g(worst->t_start) + " … " +
                              core::fmt_g(worst->t_end) + " s"
                        : "closed-loop poles deviate by " + core::fmt_g(worst->design_deviation) + " from the claimed ones" +
                              (worst->note.empty() ? "" : " (" + worst->note + ")"));
    c.extra["worst_output"] = worst->output;
    c.extra["worst_output_name"] = name;
    c.extra["logged_rate"] = worst->measured ? nlohmann::json(worst->logged_rate) : nlohmann::json(nullptr);
    c.extra["claimed_rate"] = worst->measured ? nlohmann::json(worst->claimed_rate) : nlohmann::json(nullptr);
  }
  if (measured == 0 && !chains.empty())
    c.detail += "; no chain has an error above the integrator's noise (a start on the reference): the design was "
                "checked algebraically";
  c.extra["chains_measured"] = measured;
  c.extra["t_2pct"] = std::isfinite(t2) && e0 > 0 ? nlohmann::json(t2) : nullptr;
  c.extra["chains"] = per;
  run.checks.push_back(c);
}

// tracking_final: the final error decides; the transient after the designed settling time is
// reported beside it (a loop that converges at the end may still wander on the way).
/// When the designed response ‖e^{A_cl t} z̃(0)‖ (run.z_lin) last exceeds 2 % of its peak: the time
/// after which the design says the error has settled (0 for a start on the reference).
double designed_settling_time(const RunData& run) {
  const Eigen::Index N = run.z_lin.rows();
  double peak = 0;
  for (Eigen::Index k = 0; k < N; ++k) peak = std::max(peak, run.z_lin.row(k).norm());
  for (Eigen::Index k = N - 1; k >= 0; --k)
    if (run.z_lin.row(k).norm() > 0.02 * peak) return run.t[static_cast<std::size_t>(std::min(k + 1, N - 1))];
  return 0.0;
}

}  // namespace

void check_tracking(RunData& run, const Scenario& sc) {
  const Eigen::Index N = static_cast<Eigen::Index>(run.t.size());
  const int m = static_cast<int>(run.orders.size());
  CheckResult c{"tracking_final", 0, limit_of(sc, run, "tracking_final"), "<=", false, "", nlohmann::json::object()};
  nlohmann::json fin = nlohmann::json::array(), rms = nlohmann::json::array();
  for (int i = 0; i < m; ++i) {
    double s = 0;
    for (Eigen::Index k = 0; k < N; ++k) s += std::pow(run.y(k, i) - run.yd(k, i), 2);
    const double f = std::abs(run.y(N - 1, i) - run.yd(N - 1, i));
    fin.push_back(f);
    rms.push_back(std::sqrt(s / static_cast<double>(N)));
    if (f > c.value || i == 0) c.value = std::max(c.value, f), c.extra["worst_output_name"] = output_name(run, i);
  }
  const double ts = designed_settling_time(run);
  double tmax = 0, twhen = 0, tsq = 0, allmax = 0, allwhen = 0;
  long count = 0;
  for (Eigen::Index k = 0; k < N; ++k) {
    const double e = (run.y.row(k) - run.yd.row(k)).cwiseAbs().maxCoeff();
    if (e > allmax) allmax = e, allwhen = run.t[static_cast<std::size_t>(k)];
    if (run.t[static_cast<std::size_t>(k)] < ts) continue;
    tsq += e * e, ++count;
    if (e > tmax) tmax = e, twhen = run.t[static_cast<std::size_t>(k)];
  }
  // A NaN compares false everywhere: without this, a non-finite output would pass with value 0.
  const bool finite = run.y.allFinite() && run.yd.allFinite();
  c.pass = finite && c.value <= c.limit && run.completed;
  if (!finite) c.extra["non_finite"] = true;
  c.extra["final"] = fin;
  c.extra["rms"] = rms;
  c.extra["settling_time"] = ts;
  c.extra["after_settling"] = {{"max", tmax}, {"t_max", twhen}, {"rms", count > 0 ? std::sqrt(tsq / static_cast<double>(count)) : 0.0}};
  c.extra["max"] = allmax;
  c.extra["t_max"] = allwhen;
  c.detail = std::string(finite ? "" : "y or y_d is not finite (NaN or Inf) in places: fails; ") +
             (run.completed ? std::string() : "run incomplete, error at the stop time: ") + "final |y - y_d| of " +
             c.extra["worst_output_name"].get<std::string>() + "; after the designed settling time " +
             core::fmt_g(ts) + " s max " + core::fmt_g(tmax) + " at t = " + core::fmt_g(twhen) + " s, RMS " +
             core::fmt_g(c.extra["after_settling"]["rms"].get<double>()) + "; over the run max " + core::fmt_g(allmax) + " at t = " +
             core::fmt_g(allwhen) + " s";
  run.checks.push_back(c);
}

namespace {

// inputs
/// Per input: its range over the run, as <name>_min / <name>_max (the model's input names).
void add_input_ranges(const RunData& run, CheckResult& c) {
  for (Eigen::Index i = 0; i < run.u.cols(); ++i) {
    std::string name = "u";  // (built by append: GCC 12 -Wrestrict false positive on "u" + to_string)
    if (static_cast<std::size_t>(i) < run.input_names.size())
      name = run.input_names[static_cast<std::size_t>(i)];
    else
      name.append(std::to_string(i));
    c.extra[name + "_min"] = run.u.col(i).minCoeff();
    c.extra[name + "_max"] = run.u.col(i).maxCoeff();
  }
}

/// Per rotor, the logged time its commanded Ω̃² was outside [0, 1] (intervals whose start is).
std::vector<double> rotor_time_outside(const RunData& run) {
  std::vector<double> outside(static_cast<std::size_t>(run.rotor.cols()), 0.0);
  for (Eigen::Index k = 0; k + 1 < run.rotor.rows(); ++k)
    for (Eigen::Index r = 0; r < run.rotor.cols(); ++r)
      if (!(run.rotor(k, r) >= 0.0 && run.rotor(k, r) <= 1.0))
        outside[static_cast<std::size_t>(r)] += run.t[static_cast<std::size_t>(k + 1)] - run.t[static_cast<std::size_t>(k)];
  return outside;
}

/// Rotor models: the PX4 rotor commands must lie in [0, 1] (limit: the tolerated excess).
void check_rotor_inputs(RunData& run, const Scenario& sc) {
  const Eigen::Index N = static_cast<Eigen::Index>(run.t.size());
  CheckResult c{"inputs", 0, limit_of(sc, run, run.input_check.limit_key), "<=", false, "", nlohmann::json::object()};
  double worst = 0, tw = 0, cw = 0;
  Eigen::Index rotor = -1;
  for (Eigen::Index k = 0; k < N; ++k)
    for (Eigen::Index r = 0; r < run.rotor.cols(); ++r) {
      const double cmd = run.rotor(k, r);
      const double ex = std::max(cmd - 1.0, -cmd);
      if (ex > worst) worst = ex, tw = run.t[static_cast<std::size_t>(k)], cw = cmd, rotor = r;
    }
  c.value = std::max(0.0, worst);
  c.pass = worst <= c.limit;
  add_input_ranges(run, c);
  c.extra["rotor_min"] = run.rotor.minCoeff();
  c.extra["rotor_max"] = run.rotor.maxCoeff();
  c.detail = c.pass ? "PX4 rotor commands within [0, 1] (min " + core::fmt_g(run.rotor.minCoeff()) + ", max " +
                          core::fmt_g(run.rotor.maxCoeff()) + ")"
                    : "rotor " + std::to_string(rotor + 1) + " saturates at t = " + core::fmt_g(tw) + " s (command " + core::fmt_g(cw) +
                          ", outside [0, 1] by " + core::fmt_g(worst) + ")";
  c.extra["worst_time"] = tw;
  c.extra["worst_rotor"] = rotor + 1;
  c.extra["saturation_time_s"] = rotor_time_outside(run);
  run.checks.push_back(c);
}

/// Bound models: the model's input quantity (e.g. the car's |φ|) stays at or below its limit.
void check_bounded_inputs(RunData& run, const Scenario& sc) {
  const auto& q = run.input_quantity;
  const auto it = std::max_element(q.begin(), q.end());
  const double value = it == q.end() ? 0.0 : *it;
  const double tw = it == q.end() ? 0.0 : run.t[static_cast<std::size_t>(it - q.begin())];
  CheckResult c{"inputs", value, limit_of(sc, run, run.input_check.limit_key), "<=", false, "", nlohmann::json::object()};
  c.pass = c.value <= c.limit;
  add_input_ranges(run, c);
  c.extra[run.input_check.metric] = c.value;
  c.extra["worst_time"] = tw;
  std::string ranges;
  for (const auto& n : run.input_names)
    ranges += (ranges.empty() ? "" : ", ") + n + " in [" + core::fmt_g(c.extra[n + "_min"]) + ", " + core::fmt_g(c.extra[n + "_max"]) + "]";
  c.detail = std::string(run.input_check.quantity) + ", largest at t = " + core::fmt_g(tw) + " s (" + ranges + ")";
  run.checks.push_back(c);
}

/// Saturating rotor actuators (clip, px4): saturating is the actuator's job, so the verdict is how
/// long it had to — the fraction of the run in which the allocation changed the commands (limit
/// `limits.saturation`, 0.1) — with per rotor the time its command left [0, 1] and, per input, the
/// share of the commanded wrench delivered while saturated: Σ u_applied,j u_j / Σ u_j² over those
/// samples (1 all of it, 0 none, < 0 the opposite of the command).
void check_saturation(RunData& run, const Scenario& sc) {
  const Eigen::Index N = static_cast<Eigen::Index>(run.t.size());
  CheckResult c{"saturation", 0, limit_of(sc, run, "saturation"), "<=", false, "", nlohmann::json::object()};
  Eigen::VectorXd dot = Eigen::VectorXd::Zero(run.u.cols()), sq = Eigen::VectorXd::Zero(run.u.cols());
  double saturated = 0, first = -1;
  for (Eigen::Index k = 0; k + 1 < N; ++k) {
    const double dt = run.t[static_cast<std::size_t>(k + 1)] - run.t[static_cast<std::size_t>(k)];
    if (run.u_applied.row(k) == run.u.row(k)) continue;  // the allocation is the identity while nothing saturates
    saturated += dt;
    if (first < 0) first = run.t[static_cast<std::size_t>(k)];
    dot += run.u_applied.row(k).transpose().cwiseProduct(run.u.row(k).transpose());
    sq += run.u.row(k).transpose().cwiseAbs2();
  }
  const double span = N > 1 ? run.t.back() - run.t.front() : 0.0;
  c.value = span > 0 ? saturated / span : 0.0;
  c.pass = c.value <= c.limit;
  add_input_ranges(run, c);
  c.extra["saturated_s"] = saturated;
  c.extra["saturation_time_s"] = rotor_time_outside(run);
  nlohmann::json frac = nlohmann::json::object();
  for (Eigen::Index i = 0; i < run.u.cols(); ++i)
    frac[coordinate_name(run.inputs, static_cast<int>(i), "u")] = sq(i) > 0 ? nlohmann::json(dot(i) / sq(i)) : nlohmann::json(nullptr);
  c.extra["delivered_fraction_while_saturated"] = frac;
  c.detail = saturated > 0 ? "the " + std::string(actuator_name(run.actuator)) + " allocation saturated " + core::fmt_g(saturated) + " s of " + core::fmt_g(span) +
                                 " s (first at t = " + core::fmt_g(first) + " s); delivered share of the commanded input then: " +
                                 frac.dump()
                           : "the " + std::string(actuator_name(run.actuator)) + " allocation never saturated";
  run.checks.push_back(c);
}

void check_inputs(RunData& run, const Scenario& sc) {
  if (run.input_check.kind == registry::InputCheckKind::rotors && uses_rotors(run.actuator))
    check_saturation(run, sc);
  else if (run.input_check.kind == registry::InputCheckKind::rotors)
    check_rotor_inputs(run, sc);
  else
    check_bounded_inputs(run, sc);
}

}  // namespace

void check_margins(RunData& run) {
  CheckResult c{"margins", std::numeric_limits<double>::infinity(), 1.0, ">=", true, "", nlohmann::json::object()};
  std::string worst;
  for (const auto& ind : run.indicators) {
    const auto& v = run.margins.at(ind.name);
    const auto it = std::min_element(v.begin(), v.end());
    const double mn = *it, tm = run.t[static_cast<std::size_t>(it - v.begin())];
    c.extra[ind.name] = {{"min", mn}, {"t", tm}, {"threshold", ind.threshold}};
    const double ratio = mn / ind.threshold;
    if (ratio < c.value) c.value = ratio, worst = ind.name + " min " + core::fmt_g(mn) + " at t = " + core::fmt_g(tm) + " s";
    if (!(mn > ind.threshold)) c.pass = false;
  }
  if (!run.completed) c.pass = false;
  c.detail = (run.completed ? std::string() : "run incomplete (" + run.stop_reason + "): the margins hold only up to there; ") +
             "smallest (indicator minimum / threshold): " + worst;
  run.checks.push_back(c);
}

namespace {

// energy: the balance E(t) − E(0) − ∫P dt against the energy exchanged — the larger of
// |E(t) − E(0)| and the inputs' work |∫P dt| — or, when less than that is exchanged (a hover from
// the reference exchanges nothing), 1e−6 of the total mechanical energy |E(t)| (kinetic + potential
// about the frame's origin): a scale that exists in every run.
inline constexpr double kEnergyTotalShare = 1e-6;
void check_energy(RunData& run, const Scenario& sc, const std::vector<double>* energy, double energy0) {
  if (!energy) return;
  double scale = 0, worst = 0, tw = 0;
  for (std::size_t k = 0; k < run.t.size(); ++k) {
    const double dE = (*energy)[k], work = dE - run.energy_residual[k];
    scale = std::max({scale, std::abs(dE), std::abs(work), kEnergyTotalShare * std::abs(energy0 + dE)});
    if (std::abs(run.energy_residual[k]) > worst) worst = std::abs(run.energy_residual[k]), tw = run.t[k];
  }
  CheckResult c{"energy", scale > 0 ? worst / scale : worst, limit_of(sc, run, "energy"), "<=", false, "",
                nlohmann::json::object()};
  c.pass = c.value <= c.limit;
  c.extra["scale_J"] = scale;
  c.extra["max_residual_J"] = worst;
  c.detail = "max |E(t) - E(0) - integral of power| = " + core::fmt_g(worst) + " J at t = " + core::fmt_g(tw) +
             " s, relative to the energy exchanged (or 1e-6 |E| when less is exchanged): " + core::fmt_g(scale) + " J";
  run.checks.push_back(c);
}

}  // namespace

namespace {

/// max over outputs |y − y_d| per sample: its RMS over the run, its maximum and when.
struct TrackingStats {
  double rms = 0, max = 0, t_max = 0;
};
TrackingStats tracking_stats(const RunData& run) {
  TrackingStats s;
  const Eigen::Index N = run.y.rows();
  for (Eigen::Index k = 0; k < N; ++k) {
    const double e = (run.y.row(k) - run.yd.row(k)).cwiseAbs().maxCoeff();
    s.rms += e * e;
    if (e > s.max) s.max = e, s.t_max = run.t[static_cast<std::size_t>(k)];
  }
  if (N > 0) s.rms = std::sqrt(s.rms / static_cast<double>(N));
  return s;
}

/// Robustness runs: the tracking error's RMS over the run (limit "tracking_rms", default 1 in the
/// outputs' units), its maximum in the summary.
void check_tracking_rms(RunData& run, const Scenario& sc) {
  const TrackingStats s = tracking_stats(run);
  CheckResult c{"tracking_rms", s.rms, limit_of(sc, run, "tracking_rms"), "<=", false, "", nlohmann::json::object()};
  c.pass = c.value <= c.limit;
  c.extra["max"] = s.max;
  c.extra["max_time"] = s.t_max;
  c.detail = "RMS over the run of max over outputs |y - y_d| (" + run.loop + "); max " + core::fmt_g(s.max) + " at t = " +
             core::fmt_g(s.t_max) + " s";
  run.checks.push_back(c);
}

}  // namespace

void add_degradation_check(RunData& run, const RunData& ideal, const Scenario& sc, const std::string& yardstick) {
  // Both runs are logged at the same sample times; compare the common prefix. A run that stops
  // before the ideal one (or the other way round) fails, whatever the departure up to there.
  const Eigen::Index N = std::min(run.y.rows(), ideal.y.rows());
  double dev = 0, tw = 0;
  Eigen::VectorXd per = Eigen::VectorXd::Zero(run.y.cols());
  for (Eigen::Index k = 0; k < N; ++k) {
    const Eigen::VectorXd d = (run.y.row(k) - ideal.y.row(k)).cwiseAbs().transpose();
    per = per.cwiseMax(d);
    if (d.maxCoeff() > dev) dev = d.maxCoeff(), tw = run.t[static_cast<std::size_t>(k)];
  }
  const bool same_length = run.y.rows() == ideal.y.rows();
  CheckResult c{"degradation", dev, limit_of(sc, run, "degradation"), "<=", false, "", nlohmann::json::object()};
  c.pass = c.value <= c.limit && same_length;
  const TrackingStats mine = tracking_stats(run), base = tracking_stats(ideal);
  c.extra["worst_time"] = tw;
  nlohmann::json by_output = nlohmann::json::object();  // max |y_i − y_ideal,i| per output, by name
  for (Eigen::Index i = 0; i < per.size(); ++i) by_output[coordinate_name(run.outputs, static_cast<int>(i), "y")] = per(i);
  c.extra["per_output"] = by_output;
  c.extra["tracking_rms"] = mine.rms;
  c.extra["ideal_tracking_rms"] = base.rms;
  c.detail = "max |y - y_ideal| = " + core::fmt_g(dev) + " at t = " + core::fmt_g(tw) + " s from " + yardstick + "; tracking RMS " +
             core::fmt_g(mine.rms) + " vs " + core::fmt_g(base.rms) +
             (same_length ? std::string()
                          : "; the two did not reach the same time (ideal: " +
                                (ideal.completed ? std::string("completed") : ideal.stop_reason) + ")");
  run.checks.push_back(c);
  run.pass = true;
  for (const auto& k : run.checks) run.pass = run.pass && k.pass;
}

void compute_checks(RunData& run, const Scenario& sc, const std::vector<double>* energy, double energy0) {
  run.checks.clear();
  check_completed(run, sc);
  // Exact linearization holds by construction only in the ideal loop; elsewhere it is not a
  // property to check, and the tracking error and its degradation take its place.
  if (run.ideal) {
    check_linearity(run, sc);
    check_decay(run, sc);
  }
  check_tracking(run, sc);
  if (!run.ideal) check_tracking_rms(run, sc);
  check_inputs(run, sc);
  check_margins(run);
  check_energy(run, sc, energy, energy0);
  run.pass = true;
  for (const auto& c : run.checks) run.pass = run.pass && c.pass;
}

std::string check_unit(const CheckResult& c, const RunData& run) {
  auto outputs_unit = [&] {
    std::string u;
    for (const auto& o : run.outputs)
      if (u.find(o.unit) == std::string::npos) u += (u.empty() ? "" : " or ") + o.unit;
    return u.empty() ? std::string("-") : u;
  };
  if (c.name == "completed") return "s";
  if (c.name == "tracking_final" && c.extra.contains("worst_output_name")) {
    for (const auto& o : run.outputs)
      if (o.name == c.extra["worst_output_name"].get<std::string>()) return o.unit;
    return outputs_unit();
  }
  if (c.name == "tracking_final" || c.name == "tracking_rms" || c.name == "degradation") return outputs_unit();
  if (c.name == "linearity" || c.name == "decay" || c.name == "energy" || c.name == "agreement") return "rel.";
  if (c.name == "margins") return "ratio";
  if (c.name == "saturation") return "of the run";
  if (c.name == "inputs") {
    if (run.input_check.kind == registry::InputCheckKind::rotors) return "of capacity";
    const std::string q = run.input_check.quantity;  // "max |phi| [rad]"
    const auto lb = q.find('['), rb = q.find(']');
    return lb < rb && rb != std::string::npos ? q.substr(lb + 1, rb - lb - 1) : "-";
  }
  return "-";
}

}  // namespace verify
