#include "verify/replay/replay.hpp"

#include "core/files.hpp"
#include "core/text.hpp"
#include "core/h5io.hpp"
#include "registry/compiled.hpp"
#include "registry/registry.hpp"
#include "registry/structure_cache.hpp"
#include "verify/checks/agreement.hpp"
#include "verify/checks/checks.hpp"
#include "verify/run/setup.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <sstream>

namespace verify {

namespace {

FlightLog load_h5(const std::string& path, std::size_t n, std::size_t m) {
  FlightLog log;
  log.path = path;
  try {
    const core::h5::Reader r(path);
    for (const char* d : {"/t", "/x", "/u"})
      if (!r.is_dataset(d)) throw InputError(path + ": dataset " + std::string(d) + " is missing (a log needs /t, /x, /u)");
    // Shapes first: nothing is allocated for a file that declares the wrong or a huge size.
    const std::vector<std::size_t> st = r.shape("/t"), sx = r.shape("/x"), su = r.shape("/u");
    if (st.size() != 1) throw InputError(path + ": /t must be 1-D (N samples), it has rank " + std::to_string(st.size()));
    if (st[0] == 0 || st[0] > static_cast<std::size_t>(kMaxLogSamples))
      throw InputError(path + ": /t has " + std::to_string(st[0]) + " samples (1 to " + std::to_string(kMaxLogSamples) + ")");
    if (sx != std::vector<std::size_t>{st[0], n} || su != std::vector<std::size_t>{st[0], m})
      throw InputError(path + ": /x must be " + std::to_string(st[0]) + " x " + std::to_string(n) + " and /u " +
                       std::to_string(st[0]) + " x " + std::to_string(m) + " (" + std::to_string(n) + " states, " +
                       std::to_string(m) + " inputs)");
    log.t = r.dataset("/t").data;
    log.x = r.matrix("/x");
    log.u = r.matrix("/u");
  } catch (const core::h5::Error& e) {
    throw InputError(path + ": " + e.what());
  }
  const auto N = static_cast<Eigen::Index>(log.t.size());
  if (N == 0 || N > kMaxLogSamples) throw InputError(path + ": /t has " + std::to_string(N) + " samples");
  if (log.x.rows() != N || log.x.cols() != static_cast<Eigen::Index>(n) || log.u.rows() != N ||
      log.u.cols() != static_cast<Eigen::Index>(m))
    throw InputError(path + ": /x must be " + std::to_string(N) + " x " + std::to_string(n) + " and /u " + std::to_string(N) +
                     " x " + std::to_string(m));
  for (Eigen::Index k = 0; k < N; ++k)
    if (!std::isfinite(log.t[static_cast<std::size_t>(k)]) || !log.x.row(k).allFinite() || !log.u.row(k).allFinite() ||
        (k > 0 && !(log.t[static_cast<std::size_t>(k)] > log.t[static_cast<std::size_t>(k - 1)])))
      throw InputError(path + ": sample " + std::to_string(k) + ": non-finite values or t not increasing");
  return log;
}

}  // namespace

FlightLog load_flight_log(const std::string& path, const std::vector<std::string>& xs, const std::vector<std::string>& us,
                          const LogMap& map) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) return load_mapped_log(path, map, xs, us);  // ulog2csv's topics
  if (const std::string why = core::not_a_regular_file(path); !why.empty()) throw InputError(path.substr(0, 200) + ": " + why);
  const std::string ext = std::filesystem::path(path).extension().string();
  const bool mapped = !map.columns.empty() || map.quaternion || !map.time.column.empty() || map.time_unit != "s";
  if (ext == ".h5" || ext == ".hdf5") {
    if (mapped) throw InputError(path + ": --columns and --time-unit apply to CSV logs (an HDF5 log has /t [s], /x, /u)");
    return load_h5(path, xs.size(), us.size());
  }
  if (ext == ".csv") return load_mapped_log(path, map, xs, us);
  throw InputError(path + ": a log is .csv, .h5/.hdf5 or a directory of per-topic CSVs (docs/verify.md, \"Replaying a log\")");
}

namespace {

/// The replay's checks — agreement with the logged input (as verify --controller's), and
/// tracking_final and margins as verify computes them (verify/checks/) on `run`, which holds the
/// log's times, outputs, references and indicator values — and its JSON summary.
ReplayResult judge_replay(const Agreement& agree, RunData& run, const Scenario& sc, const std::string& path, long not_evaluable,
                          const RunOptions& opt) {
  ReplayResult res;
  res.model = run.model;
  res.scenario = sc.name;
  res.log = path;
  res.samples = static_cast<long>(run.t.size());
  res.not_evaluable = not_evaluable;
  CheckResult a{"agreement", agree.samples ? agree.worst : 1e300, limit_of(sc, run, "agreement"), "<=", false, "", nlohmann::json::object()};
  a.pass = agree.samples > 0 && res.not_evaluable == 0 && a.value <= a.limit;
  const std::string input = agree.samples ? run.input_names[static_cast<std::size_t>(agree.worst_input)] : "-";
  char buf[240];
  std::snprintf(buf, sizeof buf, "max relative |u_log - u_QSF| over %ld samples (%ld where the QSF is not evaluable): %.3g, input %s at t = %.6g s, x = ",
                agree.samples, res.not_evaluable, agree.worst, input.c_str(), agree.worst_t);
  a.detail = std::string(buf).append(agree.worst_state);
  a.extra["max_abs"] = agree.max_abs, a.extra["max_rel"] = agree.max_rel, a.extra["worst_input"] = agree.worst_input;
  a.extra["worst_time"] = agree.worst_t;
  a.extra["rms_abs"] = agree.rms_abs();
  run.checks = {a};
  check_tracking(run, sc);
  check_margins(run);
  res.checks = run.checks;
  run.pass = true;
  for (const auto& c : run.checks) run.pass = run.pass && c.pass;
  res.pass = true;
  for (const auto& c : res.checks) res.pass = res.pass && c.pass;
  nlohmann::json checks = nlohmann::json::object();
  for (const auto& c : res.checks) {
    nlohmann::json cj = {{"value", c.value}, {"limit", c.limit}, {"relation", c.relation}, {"pass", c.pass}, {"detail", c.detail}};
    for (auto it = c.extra.begin(); it != c.extra.end(); ++it) cj[it.key()] = it.value();
    checks[c.name] = cj;
  }
  res.summary = {{"format", "qsfv-replay/2"}, {"model", res.model}, {"scenario", res.scenario}, {"log", path},
                 {"samples", res.samples}, {"not_evaluable", res.not_evaluable}, {"pass", res.pass}, {"checks", checks},
                 {"provenance", opt.provenance}};
  res.run = run;
  return res;
}

/// The run's description: the log's samples, the model's names and units, how it was made.
template <typename Model>
void describe_replay(RunData& run, const Model& model, const Scenario& sc, const FlightLog& log, const RunOptions& opt) {
  using Trait = registry::ModelTrait<Model>;
  describe_run(run, sc, opt);
  run.model = Model::name;
  run.output = Trait::output_name(model);
  run.params = model.params();
  run.input_names = Trait::input_names();
  run.input_check = Trait::input_check;
  run.states = Trait::states();
  run.inputs = Trait::inputs();
  run.outputs = Trait::output_coordinates(model);
  run.frame = Trait::frame;
  run.indicators = indicators_for<Model>(sc);
  run.loop = "replay of " + log.path + " (" + std::to_string(log.t.size()) + " samples)";
  for (const auto& note : log.notes) run.loop += "; " + note;
  run.ideal = false;
  run.controller = "the logged controller (" + log.path + "), judged against the exact QSF";
  run.solver.method = "none (a replayed log)";
  run.completed = true;
  run.t = log.t;
  run.t_end = log.t.back();
  run.x = log.x;
  run.u = log.u;
  run.x0.assign(log.x.row(0).data(), log.x.row(0).data() + log.x.cols());
  const auto K = static_cast<Eigen::Index>(log.t.size());
  run.y.resize(K, Model::m);
  run.yd.resize(K, Model::m);
  run.u_qsf = RowMatrix::Zero(K, Model::m);
  run.z = RowMatrix::Zero(K, run.K.cols());
  for (const auto& i : run.indicators) run.margins[i.name].assign(static_cast<std::size_t>(K), 0.0);
}

/// Sample k's reference, output, bodies and rotor commands (of the logged input).
template <typename Model, int N>
void record_sample(RunData& run, const Model& model, QsfController<Model, N>& ctrl, Eigen::Index k, std::vector<double>& ydds,
                   std::vector<double>& bodies) {
  using Trait = registry::ModelTrait<Model>;
  const Eigen::Matrix<double, Model::n, 1> x = run.x.row(k).transpose();
  typename qsf::QsfEvaluator<Model, N>::RefDerivs yd;
  ctrl.reference(run.t[static_cast<std::size_t>(k)], yd);
  run.y.row(k) = model.h(x).transpose();
  run.yd.row(k) = yd.col(0).transpose();
  for (int i = 0; i < Model::m; ++i)
    for (int c = 0; c < yd.cols(); ++c) ydds.push_back(yd(i, c));
  if constexpr (requires { Trait::body_positions(model, x, nullptr); }) {
    std::array<double, 3 * 8> p{};
    Trait::body_positions(model, x, p.data());
    bodies.insert(bodies.end(), p.begin(), p.begin() + static_cast<long>(3 * Trait::body_names().size()));
  }
  if constexpr (registry::RotorTrait<Trait>) {
    const Eigen::Matrix<double, Model::m, 1> u = run.u.row(k).transpose();
    const auto rc = Trait::rotors().commands(u);
    if (run.rotor.rows() != run.x.rows()) run.rotor.resize(run.x.rows(), rc.size());
    run.rotor.row(k) = rc.transpose();
  }
}

/// The first sample where the QSF was evaluated (u_QSF is exactly zero only where it was not).
Eigen::Index first_evaluable(const RowMatrix& u_qsf, long not_evaluable, Eigen::Index K) {
  if (not_evaluable == 0) return 0;
  for (Eigen::Index k = 0; k < K; ++k)
    if (u_qsf.row(k).cwiseAbs().maxCoeff() > 0) return k;
  return K;
}

/// The logged states and inputs through the QSF of the scenario's design, sample by sample.
template <typename Model>
ReplayResult replay_model(const Scenario& sc, const std::string& path, const RunOptions& opt, const LogMap& map) {
  constexpr int n = Model::n, m = Model::m, N = registry::ModelTrait<Model>::jet_order;
  using Trait = registry::ModelTrait<Model>;
  Model model = apply_params(Model{}, sc.params, core::field_where(sc.source, "params"));
  model = apply_params(model, opt.params, "--param");
  model = Trait::with_output(model, opt.output.value_or(sc.output.empty() ? Trait::outputs().front() : sc.output));
  if (map.quaternion)  // Euler angles only onto the model's angles
    for (const auto& e : map.quaternion->euler)
      for (const auto& c : Trait::states())
        if (c.name == e && c.unit != "rad")
          throw InputError(map.where + ": quaternion.euler_zyx: " + e + " is not an angle of the model (its unit is " + c.unit + ", not rad)");
  const FlightLog log = load_flight_log(path, Trait::state_names(), Trait::input_names(), map);
  RunData run;
  const qsf::Structure S = registry::cached_structure(model);
  const auto gains = chain_gains_for(run, S, sc, opt, m, Trait::output_name(model));
  if (!run.integral_poles.empty())
    throw InputError("--replay: integral action needs the controller's state ξ, which a log of (t, x, u) does not carry; "
                     "replay without --integral (or a scenario without \"integral\")");
  describe_replay(run, model, sc, log, opt);
  qsf::QsfEvaluator<Model, N> ev(model, S, gains);
  registry::attach_compiled(ev);
  QsfController<Model, N> ctrl(ev, sc.reference);
  std::vector<double> scale(m);
  for (int i = 0; i < m; ++i) scale[static_cast<std::size_t>(i)] = std::max(1e-300, 1e-6 * log.u.col(i).cwiseAbs().maxCoeff());
  Agreement agree;
  long not_evaluable = 0;
  bool calibrated = false;
  std::vector<double> ydds, bodies;
  typename qsf::QsfEvaluator<Model, N>::Result r;
  for (Eigen::Index k = 0; k < log.x.rows(); ++k) {
    const double t = log.t[static_cast<std::size_t>(k)];
    const Eigen::Matrix<double, n, 1> x = log.x.row(k).transpose();
    const Eigen::Matrix<double, m, 1> u = log.u.row(k).transpose();
    record_sample(run, model, ctrl, k, ydds, bodies);
    try {
      ctrl.evaluate(t, x, r, QsfCaller::log);
    } catch (const qsf::QsfError&) {
      ++not_evaluable;  // its margins, u_QSF and z stay 0: the log left the QSF's domain there
      continue;
    }
    if (!calibrated) ctrl.calibrate_sigma(r), calibrated = true;
    agree.add(t, x.data(), n, u.data(), r.u.data(), scale);
    run.u_qsf.row(k) = r.u.transpose();
    run.z.row(k) = r.z.head(run.z.cols()).transpose();
    std::array<double, kMaxIndicators> vals{};
    Trait::indicator_values(model, x, u, ctrl.sigma_rel(r), vals.data());
    for (std::size_t i = 0; i < run.indicators.size(); ++i) run.margins[run.indicators[i].name][static_cast<std::size_t>(k)] = vals[i];
  }
  const auto K = log.x.rows();
  run.yd_derivatives = Eigen::Map<const RowMatrix>(ydds.data(), K, static_cast<Eigen::Index>(ydds.size()) / K);
  if constexpr (requires { Trait::body_names(); }) {
    run.body_names = Trait::body_names();
    run.bodies = Eigen::Map<const RowMatrix>(bodies.data(), K, static_cast<Eigen::Index>(bodies.size()) / K);
  }
  const Eigen::Index first = first_evaluable(run.u_qsf, not_evaluable, K);
  run.z_lin = RowMatrix::Zero(K, run.z.cols());
  if (first < K) {  // the designed decay from the first evaluable sample: where the log should go
    std::vector<double> dt(log.t.begin() + first, log.t.end());
    for (double& v : dt) v -= log.t[static_cast<std::size_t>(first)];
    run.z_lin.bottomRows(K - first) = linear_prediction(run.Acl, run.z.row(first).transpose(), dt);
  }
  ReplayResult res = judge_replay(agree, run, sc, path, not_evaluable, opt);
  res.notes = log.notes;
  res.summary["log_notes"] = log.notes;
  return res;
}

}  // namespace

FlightLog load_flight_log(const std::string& path, const std::vector<std::string>& xs, const std::vector<std::string>& us) {
  return load_flight_log(path, xs, us, LogMap());
}

ReplayResult replay_log(const Scenario& sc, const std::string& path, const RunOptions& opt) { return replay_log(sc, path, opt, LogMap()); }

ReplayResult replay_log(const Scenario& sc, const std::string& path, const RunOptions& opt, const LogMap& map) {
  return registry::visit_model(
      sc.model, [&]<typename Model>(std::type_identity<Model>) { return replay_model<Model>(sc, path, opt, map); },
      core::field_where(sc.source, "model"));
}

}  // namespace verify
